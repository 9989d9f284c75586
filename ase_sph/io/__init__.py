"""Reading and writing particle sets: one spelling, in ASE's order.

``ase_sph.io.write(path, ps, *, format=None, force=False)`` and
``ase_sph.io.read(path, *, format=None)``; ase_sph's own formats are in
:mod:`ase_sph.io.registry`, one module a format beside
them; the Atoms adapter is a floor below, in :mod:`ase_sph.particles.atoms`.

The names load on first use: ASE imports :mod:`ase_sph.io.ase_formats` on
every ``import ase.io``, and that must not pull in numpy-heavy modules.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .registry import FORMATS, format_names, read, write

__all__ = ["FORMATS", "format_names", "read", "write"]


def __getattr__(name: str) -> Any:
    if name not in __all__:
        raise AttributeError(f"module 'ase_sph.io' has no attribute {name!r}")
    value = getattr(importlib.import_module(".registry", __name__), name)
    globals()[name] = value
    return value
