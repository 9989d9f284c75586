"""Paths: the ways a fill walks the lattice points of a net inside a domain.

Each way is a *path*: an ordered list of segments that yields its points
piece by piece in one deterministic order. A fill, a chunked fill and a
store all walk the same path, so they make the same points, bit for bit, in
the same order: every coordinate is computed from its own segment alone.

- :class:`~.aligned.AlignedPath`: an axis-aligned cell in an axis-aligned
  box; per-axis ranges, nothing tested.
- :class:`~.row_path.RowPath`: a row domain; each lattice row keeps the
  stretches its intervals allow. A convex shape with an exact signed
  distance is counted exactly first (the rule on a few candidates at each
  end of every row), then allocated once and written in place, row after
  row, with no candidate arrays at all (:mod:`.writer`). A watertight Mesh
  is counted the same way: the cores it names are kept whole, the
  candidates outside them tested.
- :class:`~.filtered.FilteredPath`: any domain; candidates block by block,
  kept where the domain holds them.

Memory: candidates are made in blocks of about 2**18 points, so a fill
takes memory in proportion to the particles it makes. No Python loop runs
over particles: loops run over the basis, over groups of rows, or over
blocks of candidates.

Glossary (one meaning a noun, in every module of the walk)
----------------------------------------------------------
path
    The whole ordered walk of one fill: a sequence of segments.
segment
    The unit a path is counted and cut by (:meth:`PathLike.segment_counts`,
    :meth:`PathLike.part`): an i0 plane of one site (aligned), one stretch
    (rows), one block of (n0, n1) pairs (filtered).
part
    A path of some consecutive segments of another (``path.part(a, b)``),
    which a worker walks alone to make one chunk.
piece
    The points a path yields at a time (:meth:`PathLike.pieces`), a
    :class:`~ase_sph.generate.points.LatticePoints` of bounded size.
chunk
    ``chunk_particles`` consecutive particles of the whole walk
    (:mod:`ase_sph.generate.plan`), cut from the pieces whatever their sizes.
block
    Points or candidates made together in one numpy pass, bounded so that
    the temporaries stay small: planes of one site (aligned), (n0, n1)
    pairs (filtered), rows made a few thousand at a time
    (:class:`~.rows.RowBlocks`), whole rows of a few thousand points (the
    writer).
row
    The lattice points of one (n0, n1, site), along ``cell[2]``, numbered
    by n2.
candidate
    A lattice point that a test by the membership rule decides.
stretch
    The candidates of one row between the ends of one interval the domain
    gives, widened by ``SLACK`` steps each side unless sure
    (:class:`~.rows.Stretches`).
core
    The n2 of a stretch that are surely inside, kept untested.
group
    Consecutive stretches with about ``SLAB_POINTS`` candidates, tested or
    written together; a row path yields one piece a group.
run
    Consecutive n2 of one row that the fill keeps (:class:`~.writer.Runs`,
    :class:`~.row_path.KeptRuns`).
window
    The few candidates tested at each end of a long stretch of a convex
    shape, which settle where the row enters and leaves it.
"""
from __future__ import annotations

from typing import Iterator, Protocol, Union, runtime_checkable

import numpy as np
from ase import Atoms

from ...domains import AxisBoxDomain, RowDomain
from ...lattice.basis import basis_fractions
from ..points import LatticePoints
from .aligned import AlignedPath, aligned_axes
from .filtered import FilteredPath
from .row_path import RowPath

__all__ = ["AlignedPath", "FilteredPath", "Path", "PathLike", "RowPath", "make_path"]

@runtime_checkable
class PathLike(Protocol):
    """What every path offers: its segments, counted, cut and walked.

    A path is frozen: :meth:`part` and the iterations make new objects.
    """

    @property
    def upper(self) -> int | None:
        """A bound on the points, when the path knows one without testing (else None)."""
        ...

    def segment_counts(self) -> np.ndarray:
        """Exact points of each segment, (k,) int64."""
        ...

    def part(self, start: int, stop: int) -> "PathLike":
        """The path of segments ``start .. stop - 1`` alone."""
        ...

    def pieces(self) -> Iterator[LatticePoints]:
        """The points, piece by piece, in the path's order."""
        ...


#: The paths the engine makes (:func:`make_path`); each is a :class:`PathLike`.
Path = Union[AlignedPath, RowPath, FilteredPath]


def _is_axis_aligned(cell: np.ndarray) -> bool:
    off_diagonal = cell - np.diag(np.diag(cell))
    return bool(np.abs(off_diagonal).max() <= 1e-14 * np.abs(cell).max()) and bool(
        (np.diag(cell) > 0).all()
    )


def make_path(net: Atoms, domain: object, origin: np.ndarray, lo: np.ndarray, hi: np.ndarray,
              *, eps: float = 0.0, cut_hi: np.ndarray | None = None,
              max_particles: int | None = None, what: str = "this fill") -> Path:
    """The way the lattice points of ``net`` inside ``domain`` are made, segment by segment.

    Parameters are those of :func:`lattice_points`; ``cut_hi`` (3,) leaves
    out the points within ``eps`` of it or beyond (the upper faces of a
    periodic box, which are images of the lower ones). A row path refuses
    ``max_particles`` while it makes its rows (:meth:`RowPath.make`);
    ``what`` names the fill in the refusal.

    Raises
    ------
    MemoryLimitError
        If a row path's rows would not fit in memory, or surely keep more
        than ``max_particles`` particles.
    """
    cell = np.asarray(net.cell[:], dtype=np.float64)
    fractions = basis_fractions(net)
    if isinstance(domain, AxisBoxDomain) and _is_axis_aligned(cell):
        box_lo, box_hi = (np.asarray(v, dtype=np.float64) for v in domain.axis_box())
        return AlignedPath.make(*aligned_axes(cell, fractions, origin, box_lo, box_hi, eps,
                                                cut_hi))
    # Rows run along the cell's third vector: a plane's rows would hold one
    # point each, so a plane is filtered slab by slab instead.
    if isinstance(domain, RowDomain) and net.pbc[2]:
        return RowPath.make(cell, fractions, origin, domain, lo, hi, eps, cut_hi,
                            max_particles=max_particles, what=what)
    return FilteredPath.make(cell, fractions, origin, domain, lo, hi, eps, cut_hi)
