"""Sphinx configuration of the ase_sph documentation.

Build: ``sphinx-build -W -b html docs docs/_build/html`` (warnings are errors).
"""

from __future__ import annotations

import os
import sys

sys.path.insert(0, os.path.abspath(".."))

import ase_sph  # noqa: E402

# Every figure the docs and the README show is made again by the build.
sys.path.insert(0, os.path.dirname(__file__))
import figures  # noqa: E402

figures.dambreak(os.path.join(os.path.dirname(__file__), "_static"))

project = "ase_sph"
author = "The ase_sph developers"
release = ase_sph.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "myst_parser",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
master_doc = "index"
exclude_patterns = ["_build"]
autosummary_generate = True
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
myst_heading_anchors = 3
html_theme = "alabaster"
html_static_path = ["_static"]
suppress_warnings = ["myst.xref_missing"]
