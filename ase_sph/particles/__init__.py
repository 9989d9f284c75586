"""SPH particle sets: named columns, a periodic cell, and how they were made.

``set`` holds :class:`ParticleSet`; ``schema`` the one table of columns;
``deferred`` the columns computed on first read; ``provenance`` the bodies
and nets a set was made from; ``summary`` and ``concat`` what a set reports
and how sets join. Nothing here imports :mod:`ase_sph.io`: the formats
build on the sets, never the other way round.
"""

from __future__ import annotations

from .concat import concat
from .set import ParticleSet, is_uniform, uniform
from .summary import Summary

__all__ = ["ParticleSet", "Summary", "concat", "is_uniform", "uniform"]
