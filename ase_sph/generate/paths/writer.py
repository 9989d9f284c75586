"""The row writer: kept runs of rows written straight into a fill's arrays.

Bit for bit the points of :func:`~ase_sph.generate.paths.rows.row_points_at`,
made with a few tricks on the bits: a table of ``n2 * cell[2]`` products,
rows along a coordinate axis given only that coordinate's steps, and the
(n0, n1) of a key copied as one int64.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ...progress import report
from .rows import RowKeys

__all__ = ["Runs", "axis_of_rows", "write_keys", "write_positions"]

# Points the row writer makes at once: its temporaries stay in the cache.
_WRITE_POINTS = 1 << 13


class Runs(NamedTuple):
    """Kept runs in the fill's order: row r holds ``n2 = first[r] .. first[r] + counts[r] - 1``."""

    bases: np.ndarray  # (k, 3) float64 a point of each run's row
    keys: "np.ndarray | RowKeys"  # (k, 3) int64 (n0, n1, site) of the row, made when read
    first: np.ndarray  # (k,) int64
    counts: np.ndarray  # (k,) int64, >= 0

    @property
    def total(self) -> int:
        return int(self.counts.sum())

    @property
    def span(self) -> tuple[int, int]:
        """Lowest n2 and one past the highest of the runs that hold points (empty runs aside)."""
        live = self.counts > 0
        return int(self.first[live].min()), int((self.first + self.counts)[live].max())

    def blocks(self, points: int = _WRITE_POINTS):
        """(row, stop, begin, end, index): blocks of whole rows of about ``points`` points.

        ``index`` is the (m,) int64 offset of each point's n2 from the
        lowest n2 of the runs, so ``n2 = index + low``.
        """
        if self.total == 0:
            return
        counts = self.counts
        ends = np.cumsum(counts)
        starts = ends - counts
        offsets = np.arange(points + int(counts.max()), dtype=np.int64)
        cuts = np.searchsorted(ends, np.arange(points, int(ends[-1]), points), "left") + 1
        cuts = np.unique(np.concatenate(([0], np.minimum(cuts, counts.size), [counts.size])))
        begins, stops = starts[cuts[:-1]], ends[cuts[1:] - 1]
        # Point j of the block that holds run r is n2 = j + shift[r] + low: the
        # block's first point is taken out once here, not block by block.
        shift = self.first - starts - self.span[0]
        shift += np.repeat(begins, np.diff(cuts))
        for row, stop, begin, end in zip(cuts[:-1].tolist(), cuts[1:].tolist(),
                                         begins.tolist(), stops.tolist()):
            index = np.repeat(shift[row:stop], counts[row:stop])
            index += offsets[: end - begin]
            yield row, stop, begin, end, index


def axis_of_rows(cell: np.ndarray, bases: np.ndarray) -> int | None:
    """The one coordinate that changes along the rows, where adding ``n2 * cell[2]`` to a
    base changes no other coordinate's bits; None elsewhere.

    ``cell[2]`` must be zero but in one component. ``n2 * 0.0`` is a zero,
    and a base coordinate plus a zero is that coordinate, but for a base of
    -0.0 (to which +0.0 adds +0.0): a net's rows along a coordinate axis
    (every named net as built) then need only that coordinate written.
    """
    moving = np.flatnonzero(cell[2] != 0.0)
    if moving.size != 1:
        return None
    axis = int(moving[0])
    for k in range(3):
        if k != axis and bool((np.signbit(bases[:, k]) & (bases[:, k] == 0.0)).any()):
            return None
    return axis


def write_positions(cell: np.ndarray, runs: Runs, positions: np.ndarray,
                     task: str | None = "filling") -> None:
    """The runs' points, rows in order, into ``positions`` (exactly ``runs.total`` rows).

    Bit for bit :func:`row_points_at`: each coordinate is
    ``bases[r, k] + float(n2) * cell[2, k]``, the product read from a table
    of the n2 the runs span. The points are written a few thousand at a
    time straight into ``positions``, so that the output is touched once,
    front to back, and the temporaries stay in the cache. Where the rows
    run along a coordinate axis (:func:`axis_of_rows`), the other two
    coordinates are the bases' as they are: each row's base is repeated
    and only that coordinate gets its steps (a tenth less time).
    """
    if runs.total == 0:
        return
    low, high = runs.span
    steps = np.arange(low, high, dtype=np.int64).astype(np.float64)
    axis = axis_of_rows(cell, runs.bases)
    table = steps[:, None] * cell[2] if axis is None else steps * cell[2, axis]
    total = runs.total
    # Progress is told about 16 times.
    every = max(1, total // 16)
    told = 0
    for row, stop, begin, end, index in runs.blocks():
        out = positions[begin:end]
        repeated = np.repeat(runs.bases[row:stop], runs.counts[row:stop], axis=0)
        if axis is None:
            np.take(table, index, axis=0, out=out, mode="clip")
            out += repeated
        else:
            out[...] = repeated
            np.add(out[:, axis], np.take(table, index, mode="clip"), out=out[:, axis])
        if task is not None and (end - told >= every or end == total):
            report(task, end, total)
            told = end


def write_keys(runs: Runs, cell_index: np.ndarray, site: np.ndarray) -> None:
    """The runs' lattice keys, in the order of :func:`write_positions`."""
    if runs.total == 0:
        return
    low = runs.span[0]
    keys = np.asarray(runs.keys)
    n0n1 = np.ascontiguousarray(keys[:, :2], dtype=np.int32).view(np.int64).ravel()
    sites = keys[:, 2].astype(np.int8)
    # (n0, n1) of a row of cell_index as one int64: one 8-byte copy a point, not two.
    pairs = np.ndarray((cell_index.shape[0],), dtype=np.int64, buffer=cell_index,
                       strides=(cell_index.strides[0],))
    for row, stop, begin, end, index in runs.blocks():
        per_row = runs.counts[row:stop]
        pairs[begin:end] = np.repeat(n0n1[row:stop], per_row)
        np.add(index, low, out=cell_index[begin:end, 2], casting="unsafe")
        site[begin:end] = np.repeat(sites[row:stop], per_row)
