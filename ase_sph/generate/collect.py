"""A path's points collected in memory: positions allocated once, keys made when asked."""

from __future__ import annotations

from typing import Callable

import numpy as np
from ase import Atoms

from ..errors import MemoryLimitError
from .budget import check_count
from .paths import Path, make_path
from .paths.aligned import AlignedPath
from .paths.filtered import FilteredPath
from .paths.row_path import RowPath
from .paths.writer import Runs, write_keys, write_positions
from .points import LatticePoints, empty_keys, rebatch

__all__ = ["KeyMaker", "collect", "collect_positions", "filtered_points", "lattice_points"]

# Points written into the result at once by an in-memory fill.
_COLLECT_POINTS = 1 << 20


#: Makes a fill's lattice keys, (cell_index, site), when called.
KeyMaker = Callable[[], tuple[np.ndarray, np.ndarray]]


def _run_keys(runs: Runs) -> KeyMaker:
    def make() -> tuple[np.ndarray, np.ndarray]:
        cell_index, site = empty_keys(runs.total)
        write_keys(runs, cell_index, site)
        return cell_index, site

    return make


def _aligned_keys(path: "AlignedPath", total: int) -> KeyMaker:
    def make() -> tuple[np.ndarray, np.ndarray]:
        cell_index, site = empty_keys(total)
        path.write_into(LatticePoints(None, cell_index, site), (False, True))  # type: ignore[arg-type]
        return cell_index, site

    return make


def _collect(path: Path, bound: Callable[[float], None] | None) -> tuple[np.ndarray, KeyMaker]:
    """The positions of ``path``'s points in one array, in the path's order, and their keys.

    Where the path bounds its count (aligned box: exactly; rows: the
    candidates), the positions are allocated once and written in; the
    slack is given back in place, not by a copy that doubles the peak.
    Where the fill is written from exact rows (an aligned box, convex
    shapes and watertight meshes by rows), the keys are made when the
    returned function is called, from the rows; elsewhere they are made
    with the positions and the function returns them.
    """
    if isinstance(path, RowPath):
        ranges = path.runs()
        if ranges is not None:
            # Counted exactly first, then allocated once and written in place.
            runs = path.kept_runs(ranges)
            if bound is not None:
                bound(runs.total)
            positions = np.empty((runs.total, 3))
            write_positions(path.cell, runs, positions)
            return positions, _run_keys(runs)
    upper = path.upper
    if upper is None:
        pieces, found = [], 0
        for piece in path.pieces():
            pieces.append(piece)
            found += len(piece.site)
            if bound is not None:
                bound(found)
        return _made(LatticePoints.join(pieces))
    if bound is not None:
        try:
            bound(upper)
        except MemoryLimitError:
            # The candidates over-count by the slack: count exactly before refusing.
            bound(int(path.segment_counts().sum()))
    if isinstance(path, AlignedPath):
        positions = np.empty((upper, 3))
        path.write_into(LatticePoints(positions, None, None), (True, False))  # type: ignore[arg-type]
        return positions, _aligned_keys(path, upper)
    out = LatticePoints(np.empty((upper, 3)), *empty_keys(upper))
    filled = 0
    for piece in rebatch(path.pieces(), _COLLECT_POINTS):
        size = len(piece.site)
        for target, source in zip(out, piece):
            target[filled : filled + size] = source
        filled += size
    for array in out:
        array.resize((filled, *array.shape[1:]), refcheck=False)
    return _made(out)


class _MadeKeys:
    """Keys made with the positions: ``made`` holds them, and a call returns them."""

    def __init__(self, cell_index: np.ndarray, site: np.ndarray):
        self.made = (cell_index, site)

    def __call__(self) -> tuple[np.ndarray, np.ndarray]:
        return self.made


def _made(points: LatticePoints) -> tuple[np.ndarray, KeyMaker]:
    return points.positions, _MadeKeys(points.cell_index, points.site)


def lattice_points(
    net: Atoms, domain: object, origin: np.ndarray, lo: np.ndarray, hi: np.ndarray,
    *, eps: float = 0.0, max_particles: int | None = None, what: str = "this fill",
) -> LatticePoints:
    """Return the lattice points of ``net`` inside ``domain`` with their keys.

    Parameters
    ----------
    net : ase.Atoms
        A validated periodic net.
    domain : Domain
        Validated domain; ``lo``, ``hi`` its bounds.
    origin : (3,) float64
        Where the net's cell origin goes (length unit).
    eps : float
        Points within this distance of the boundary are inside (length unit).
    max_particles : int, optional
        Refuse, before allocating the positions, to make more points (a
        row path as soon as its rows surely hold more).
    what : str
        The fill in words, for the refusal.

    Raises
    ------
    MemoryLimitError
        If the count exceeds ``max_particles`` or the machine's memory, or
        the lattice rows to walk would not fit in memory.
    DomainError
        If a user's domain returns something malformed from ``contains``,
        ``signed_distance`` or ``intervals``, or intervals that miss points.
    """
    path = make_path(net, domain, origin, lo, hi, eps=eps, max_particles=max_particles, what=what)
    return collect(path, max_particles, what)


def _collected(path: Path, bound: Callable[[float], None] | None) -> LatticePoints:
    """The points of ``path`` with their keys, all made now."""
    positions, keys = _collect(path, bound)
    return LatticePoints(positions, *keys())


def _count_bound(max_particles: int | None, what: str) -> Callable[[float], None]:
    def bound(count: float) -> None:
        if max_particles is not None:
            check_count(count, max_particles, what, exact=True)

    return bound


def collect(path: Path, max_particles: int | None = None, what: str = "this fill") -> LatticePoints:
    """All the points of ``path`` in memory, refused above ``max_particles`` before allocating."""
    return _collected(path, _count_bound(max_particles, what))


def collect_positions(path: Path, max_particles: int | None = None,
                      what: str = "this fill") -> tuple[np.ndarray, KeyMaker]:
    """The positions of ``path``'s points, and a function that makes their keys.

    The count is refused above ``max_particles`` before anything is
    allocated, keys included (:data:`BYTES_PER_PARTICLE`). The keys
    ``(cell_index, site)`` are those :func:`collect` returns, bit for bit;
    where the path can (an aligned box, rows of an exact convex shape or of
    a watertight mesh), it makes them only when the function is called;
    elsewhere they are made with the positions and the function's ``made``
    attribute holds them.
    """
    return _collect(path, _count_bound(max_particles, what))


def filtered_points(cell, fractions, origin, domain, lo, hi, eps: float = 0.0,
                     bound: Callable[[float], None] | None = None) -> LatticePoints:
    """General fill: candidates block by block, kept where the domain holds them."""
    return _collected(FilteredPath.make(cell, fractions, origin, domain, lo, hi, eps, None),
                      bound)
