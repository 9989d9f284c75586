"""Lattice rows and their stretches: what a row path walks, before any point is kept.

See :mod:`ase_sph.generate.paths` for the nouns (row, stretch, core, group,
block).
"""

from __future__ import annotations

import math
from typing import Any, Callable, NamedTuple

import numpy as np

from ...domains.mesh.crossings import frame_across
from ..answers import SLACK, checked_intervals, checked_sure, checked_triple, has_cores, missed_points
from ..bounds import cell_reach, is_exact_convex
from ..budget import check_count, check_rows
from ..points import SLAB_POINTS

__all__ = ["BoxKeys", "RaggedKeys", "RowBlocks", "RowKeys", "Stretches", "check_row_ends",
           "n1_ranges", "pair_bases", "ragged_rows", "row_bases", "row_candidates", "row_keys",
           "row_points_at", "row_stretches", "stretch_groups"]

def _merge_row_intervals(row, first, last, sure, span):
    """Clip each interval to start after the previous one of its row ends.

    The slack on each side could make two stretches of a non-convex row
    overlap; a point must be made once. Returns also which interval starts
    are a true edge of the domain (not joined to the stretch before), and
    ``sure`` in the new order.
    """
    order = np.lexsort((first, row))
    row, first, last, sure = row[order], first[order], last[order], sure[order]
    width = int(span) + 4 * SLACK + 8
    base = last.min() - 1
    key = row * width + (last - base)
    running = np.maximum.accumulate(key) - row * width + base
    same_row = np.concatenate(([False], row[1:] == row[:-1]))
    previous_end = np.concatenate(([0], running[:-1]))
    joined = same_row & (first <= previous_end + 1)
    first = np.where(same_row, np.maximum(first, previous_end + 1), first)
    return row, first, last, ~joined, sure


def row_bases(cell, fractions, origin, n0, n1):
    """One point of every lattice row along cell[2], rows in (n0, n1, site) order.

    ``n1`` is a run of consecutive indices: the box's rows are the ragged
    rows (:func:`ragged_rows`) of one width.
    """
    return ragged_rows(cell, fractions, origin, n0, np.full(n0.size, n1[0]),
                        np.full(n0.size, n1.size))[0]


def row_keys(n0, n1, n_sites: int, rows: np.ndarray) -> np.ndarray:
    """(n0, n1, site), int64, of the rows numbered as :func:`row_bases` numbers them."""
    # A gather from the grid of every row's key: integer division is slower.
    grid = np.empty((n0.size, n1.size, n_sites, 3), dtype=np.int64)
    grid[..., 0] = n0[:, None, None]
    grid[..., 1] = n1[None, :, None]
    grid[..., 2] = np.arange(n_sites)
    return grid.reshape(-1, 3)[rows]


class RowKeys:
    """The (k, 3) int64 keys (n0, n1, site) of numbered rows, made when read as an array.

    Selecting rows (a slice, an index or a mask) makes no key: a fill whose
    keys are never read never makes its rows' keys. ``np.asarray`` makes them.
    """

    __slots__ = ("_make", "_rows")

    def __init__(self, make: Callable[[np.ndarray], np.ndarray], rows: np.ndarray):
        self._make, self._rows = make, rows

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self._rows.size), 3)

    def __len__(self) -> int:
        return int(self._rows.size)

    def __getitem__(self, selection: slice | np.ndarray) -> "RowKeys":
        return RowKeys(self._make, self._rows[selection])

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        keys = self._make(self._rows)
        return keys if dtype is None else keys.astype(dtype)


class RaggedKeys:
    """Keys of the ragged rows (:func:`ragged_rows`) by number, from each n0's n1 range.

    Rows (n0[i], n1_first[i] + j, site), j < width[i], numbered in that
    order: a row's (n0, n1) pair is found among the n0s' running widths,
    so that no table of every row's keys is held.
    """

    def __init__(self, n0: np.ndarray, n1_first: np.ndarray, width: np.ndarray, n_sites: int):
        self.n0, self.n1_first, self.n_sites = n0, n1_first, n_sites
        self.ends = np.cumsum(width)  # pairs up to and with each n0's
        self.starts = self.ends - width

    def pairs(self, numbers: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(n0, n1), int64, of the (n0, n1) pairs numbered ``numbers``."""
        # n0s of no pair share their end with the one before: "right" passes them.
        at = np.searchsorted(self.ends, numbers, "right")
        return self.n0[at], self.n1_first[at] + (numbers - self.starts[at])

    def __call__(self, rows: np.ndarray) -> np.ndarray:
        pair, site = np.divmod(rows, self.n_sites)
        n0_r, n1_r = self.pairs(pair)
        # Column writes: faster than column_stack's copies.
        keys = np.empty((rows.size, 3), dtype=np.int64)
        keys[:, 0], keys[:, 1], keys[:, 2] = n0_r, n1_r, site
        return keys


class BoxKeys:
    """Keys of the rows of the bounding box by number, as :func:`row_keys` gives them."""

    def __init__(self, n0: np.ndarray, n1: np.ndarray, n_sites: int):
        self.n0, self.n1, self.n_sites = n0, n1, n_sites

    def __call__(self, rows: np.ndarray) -> np.ndarray:
        return row_keys(self.n0, self.n1, self.n_sites, rows)


class Stretches(NamedTuple):
    """The candidate stretches of the rows that meet a domain."""

    bases: np.ndarray  # (k, 3) a point of each stretch's row
    keys: "np.ndarray | RowKeys"  # (k, 3) int64 (n0, n1, site)
    first: np.ndarray  # (k,) int64 first n2 of the stretch
    lengths: np.ndarray  # (k,) int64
    edge_start: np.ndarray  # (k,) bool: the first candidate must be outside
    edge_end: np.ndarray  # (k,) bool: the last candidate must be outside
    core_first: np.ndarray  # (k,) int64 first n2 surely inside (none: 1)
    core_last: np.ndarray  # (k,) int64 last n2 surely inside (none: 0)

    def select(self, selection) -> "Stretches":
        return Stretches(*(a[selection] for a in self))  # type: ignore[arg-type]


# Rows whose chords an exact convex shape finds at once: its temporaries stay in
# the cache (a Cylinder's chords of 1.2e5 rows twice as fast as in one pass).
# Other domains take SLAB_POINTS rows a call (a mesh casts its rays per call).
_STRETCH_ROWS = 1 << 14


def row_stretches(cell, fractions, origin, domain, start, stop, eps: float,
                   inner_pad: float | None = None, *, max_particles: int | None = None,
                   what: str = "this fill") -> Stretches:
    """Intervals of every row, block by block of rows, so memory follows the rows that meet it.

    With ``inner_pad`` (an exact convex shape, see :func:`inner_pad`), each
    stretch's core is the candidates of its chord at that pad: all of them
    kept by the fill's rule. The rows are counted before any is made
    (:func:`~ase_sph.generate.budget.check_rows`). With ``max_particles``
    (given only where every core is kept: no cut), the cores made so far,
    a lower bound on the count, are checked after each block but the last:
    a fill beyond its budget is refused once the blocks made surely hold
    more than ``max_particles`` points (after about ``max_particles`` rows
    of a disc cut across), not after all its rows.

    Raises
    ------
    MemoryLimitError
        If the rows would not fit in memory, or their cores so far hold
        more than ``max_particles`` points (named "at least").
    """
    blocks = RowBlocks.of(cell, fractions, origin, domain, start, stop, 2.0 * eps, what)
    # Steps are clipped to the bounding box's, widened by the slack.
    steps = (start[2] - SLACK, stop[2] + SLACK)
    fields, bases, surely = [], [], 0
    for block, offset in blocks:
        if inner_pad is not None:
            part = _convex_stretches(domain, block, offset, cell[2], eps, inner_pad, steps)
        else:
            part = _domain_stretches(domain, block, offset, cell[2], eps, steps)
        fields.append(part)
        # The kept rows' bases, gathered from their block (np.take: faster than indexing).
        bases.append(np.take(block, part[0] - offset, axis=0))
        if max_particles is not None:
            surely += int(np.maximum(part[6] - part[5] + 1, 0).sum())
            # Past the last block the rows are all made: the exact count, cheap
            # beside them, is named instead (:func:`~ase_sph.generate.collect.collect`).
            if surely > max_particles and offset + len(block) < blocks.rows:
                check_count(surely, max_particles, what, exact=True, at_least=True)
    if not fields:
        empty, flags = np.empty(0, dtype=np.int64), np.empty(0, dtype=bool)
        return Stretches(np.empty((0, 3)), np.empty((0, 3), dtype=np.int64), empty, empty, flags,
                     flags, empty, empty)
    if len(fields) == 1:
        joined, joined_bases = list(fields[0]), bases[0]
    else:
        joined = [np.concatenate([p[k] for p in fields]) for k in range(7)]
        joined_bases = np.concatenate(bases)
    return Stretches(joined_bases, RowKeys(blocks.keys, joined[0]), *joined[1:])


def _steps(t: np.ndarray, steps: tuple[int, int], rounding: np.ufunc) -> np.ndarray:
    """``rounding(t)`` as int64 steps, ``t`` (a copy, overwritten) clipped to ``steps`` first."""
    with np.errstate(invalid="ignore"):
        np.clip(t, steps[0], steps[1], out=t)
        return rounding(t, out=t).astype(np.int64)


def _convex_stretches(domain, bases, offset: int, direction, eps: float, inner_pad: float,
                      steps: tuple[int, int]) -> tuple[np.ndarray, ...]:
    """The stretch of each row that meets an exact convex shape, and its core.

    The fields of :class:`Stretches` but the bases and keys, row numbers first.
    A row's stretch is its chord at twice the rule's reach and ``SLACK``
    steps each side (so it is never empty); its core, the candidates of its
    chord at ``inner_pad``. No end is sure: each may be tested.
    """
    (t_lo, t_hi), (i_lo, i_hi) = domain.chords(bases, direction, (2.0 * eps, inner_pad))
    row = np.flatnonzero(t_lo <= t_hi)
    first = _steps(t_lo[row], steps, np.ceil) - SLACK
    last = _steps(t_hi[row], steps, np.floor) + SLACK
    edges = np.ones(row.size, dtype=bool)
    return (offset + row, first, last - first + 1, edges, edges.copy(),
            _steps(i_lo[row], steps, np.ceil), _steps(i_hi[row], steps, np.floor))


def _domain_stretches(domain, bases, offset: int, direction, eps: float,
                      steps: tuple[int, int]) -> tuple[np.ndarray, ...]:
    """The stretches of each row, from any row domain's intervals (and cores, if it has them).

    The fields of :class:`Stretches` but the bases and keys, row numbers first,
    rows with no candidate left out.
    """
    cored = has_cores(domain)
    # Twice the boundary rule's reach: a row grazing the boundary is kept.
    if cored:
        result, cores, sure = domain.intervals_and_cores(bases, direction, 2.0 * eps)
        row, t_lo, t_hi = checked_triple(domain, bases, result)
        core_row, core_lo, core_hi = checked_triple(domain, bases, cores)
        sure = checked_sure(domain, sure, row.size)
    else:
        row, t_lo, t_hi = checked_intervals(domain, bases, direction, 2.0 * eps)
        sure = np.zeros(row.size, dtype=bool)
    # A sure stretch holds every point the rule keeps: no slack to test.
    slack = np.where(sure, 0, SLACK)
    first = _steps(np.array(t_lo, dtype=np.float64), steps, np.ceil) - slack
    last = _steps(np.array(t_hi, dtype=np.float64), steps, np.floor) + slack
    edge_end = np.ones(row.size, dtype=bool)
    if row.size > 1 and not bool((row[1:] > row[:-1]).all()):
        # Some row has several stretches (or they come unsorted): merge them.
        row, first, last, edge_start, sure = _merge_row_intervals(
            row, first, last, sure, steps[1] - steps[0] - 2 * SLACK)
        edge_end = np.concatenate((row[1:] != row[:-1], [True])) | (
            np.concatenate((first[1:], [0])) > last + 1)
    else:
        edge_start = np.ones(row.size, dtype=bool)
    edge_start &= ~sure
    edge_end &= ~sure
    lengths = np.maximum(last - first + 1, 0)
    core_first = np.ones(row.size, dtype=np.int64)
    core_last = np.zeros(row.size, dtype=np.int64)
    if cored and core_row.size and row.size:
        _place_cores(row, first, last, sure, core_row, core_lo, core_hi, *steps,
                     core_first, core_last)
    fields: tuple[np.ndarray, ...] = (offset + row, first, lengths, edge_start, edge_end,
                                      core_first, core_last)
    if not bool(lengths.all()):
        keep = np.flatnonzero(lengths)
        fields = tuple(a[keep] for a in fields)
    return fields


class RowBlocks:
    """The rows to cut, in (n0, n1, site) order, made a block of rows at a time.

    Iterating gives ``(bases, offset)``: the bases of a block of rows
    numbered from ``offset``, made when it is reached (no block is kept);
    :attr:`keys` makes the keys of rows by number. An exact convex shape
    tells how far it reaches across the rows (``support``): of each n0's
    rows, only the n1 whose rows can come within ``pad`` of it are made
    (:func:`n1_ranges`), in blocks of ``_STRETCH_ROWS`` (a shape's
    temporaries stay in the cache). Other domains get every row of the
    bounding box, in blocks of whole n0s of about ``SLAB_POINTS`` rows (a
    mesh cuts its rows per call).
    """

    def __init__(self, cell, fractions, origin, n0, n1, ranges=None):
        """``ranges``: (n1_first, width) of each n0's rows; None for the bounding box's."""
        self.cell, self.fractions, self.origin = cell, fractions, origin
        self.n0, self.n1, self.n_sites = n0, n1, len(fractions)
        box = ranges is None
        if box:
            # The bounding box: every n0 has every n1.
            ranges = (np.full(n0.size, n1[0] if n1.size else 0, dtype=np.int64),
                      np.full(n0.size, n1.size, dtype=np.int64))
        # The rows' numbering (their pairs' n0 and n1), kept in place of the rows.
        self.layout = RaggedKeys(n0, ranges[0], ranges[1], self.n_sites)
        self.rows = int(self.layout.ends[-1]) * self.n_sites if n0.size else 0
        self.keys: Callable[[np.ndarray], np.ndarray]
        if box:
            # Blocks of whole n0s; keys from the box's grid (:func:`row_keys`).
            per_n0 = max(1, n1.size * self.n_sites)
            self.block_rows = max(1, SLAB_POINTS // per_n0) * per_n0
            self.keys = BoxKeys(n0, n1, self.n_sites)
        else:
            self.block_rows = _STRETCH_ROWS
            self.keys = self.layout

    @classmethod
    def of(cls, cell, fractions, origin, domain, start, stop, pad: float,
           what: str = "this fill") -> "RowBlocks":
        """The rows of ``domain``'s bounding box that may meet it, counted before any is made.

        Raises
        ------
        MemoryLimitError
            If the rows would not fit in memory (:func:`~ase_sph.generate.budget.check_rows`).
        """
        n0 = np.arange(start[0], stop[0] + 1)
        n1 = np.arange(start[1], stop[1] + 1)
        if not is_exact_convex(domain):
            blocks = cls(cell, fractions, origin, n0, n1)
        else:
            lo, hi = n1_ranges(cell, fractions, origin, domain, n0, n1, pad)
            blocks = cls(cell, fractions, origin, n0, n1, (lo, np.maximum(hi - lo + 1, 0)))
        check_rows(blocks.rows, what)
        return blocks

    def __iter__(self):
        n_sites = self.n_sites
        for offset in range(0, self.rows, self.block_rows):
            end = min(offset + self.block_rows, self.rows)
            # The pairs holding rows offset .. end - 1, then those rows alone.
            first, last = offset // n_sites, -(-end // n_sites)
            n0_r, n1_r = self.layout.pairs(np.arange(first, last, dtype=np.int64))
            bases = pair_bases(self.cell, self.fractions, self.origin, n0_r, n1_r)
            yield bases[offset - first * n_sites : end - first * n_sites], offset


def n1_ranges(cell, fractions, origin, domain, n0, n1, pad: float):
    """Per n0, the n1 range of the rows that may come within ``pad`` of a convex shape.

    A row along cell[2] has one value of ``x . u`` for every unit u across
    it; it can meet the shape grown by ``pad`` only where that value lies
    between ``-support(-u) - pad`` and ``support(u) + pad``. Sixteen such u
    (the shape's projection circumscribed by a 16-gon) bound n1 for each
    n0 and site; the ranges are widened by one row and by the rounding.
    """
    e1, e2 = frame_across(cell[2])
    sites = fractions @ cell + origin
    lo_box, hi_box = float(n1[0]), float(n1[-1])
    size = cell_reach(cell) * float(np.abs(np.concatenate([n0, n1])).max() + 1) + float(
        np.abs(sites).max())
    slop = pad + 1e-9 * size
    angles = np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False)
    directions = np.cos(angles)[:, None] * e1 + np.sin(angles)[:, None] * e2
    h_lo = np.array([-domain.support(-u) for u in directions]) - slop
    h_hi = np.array([domain.support(u) for u in directions]) + slop
    a0, a1 = directions @ cell[0], directions @ cell[1]
    # Directions that n1 does not move the row along bound nothing here.
    moving = np.abs(a1) > 1e-9 * float(np.linalg.norm(cell[1]))
    if not moving.any():
        return np.full(n0.size, n1[0], dtype=np.int64), np.full(n0.size, n1[-1], dtype=np.int64)
    a0, a1, h_lo, h_hi = a0[moving], a1[moving], h_lo[moving], h_hi[moving]
    # value[site, direction, n0] = n0 a0 + site . u: where n1 a1 must bring it into [h_lo, h_hi].
    value = n0[None, None, :] * a0[None, :, None] + (sites @ directions[moving].T)[:, :, None]
    bound_a = (h_lo[None, :, None] - value) / a1[None, :, None]
    bound_b = (h_hi[None, :, None] - value) / a1[None, :, None]
    low = np.maximum(np.ceil(np.minimum(bound_a, bound_b)) - 1.0, lo_box).max(axis=1)
    high = np.minimum(np.floor(np.maximum(bound_a, bound_b)) + 1.0, hi_box).min(axis=1)
    some = low <= high
    lo = np.where(some, low, np.inf).min(axis=0)
    hi = np.where(some, high, -np.inf).max(axis=0)
    empty = ~(lo <= hi)
    lo[empty], hi[empty] = 0.0, -1.0
    return lo.astype(np.int64), hi.astype(np.int64)


def ragged_rows(cell, fractions, origin, n0, n1_first, width):
    """Bases of the rows (n0[i], n1_first[i] + j, site), j < width[i], in that order, and
    the n0 and n1 of each (n0, n1) pair.

    Each coordinate is that of :func:`pair_bases`.
    """
    pairs = int(width.sum())
    n0_r = np.repeat(n0, width)
    n1_r = np.repeat(n1_first - (np.cumsum(width) - width), width) + np.arange(pairs)
    return pair_bases(cell, fractions, origin, n0_r, n1_r), n0_r, n1_r


def pair_bases(cell, fractions, origin, n0_r, n1_r) -> np.ndarray:
    """Bases of the rows (n0_r[p], n1_r[p], site), in that order, (pairs * sites, 3).

    Each coordinate is ``((n0 c0 + n1 c1) + f_b @ cell) + origin``,
    computed one component and one site at a time (long loops over the
    rows): a row's bits do not depend on the rows made with it.
    """
    n_sites = len(fractions)
    sites = fractions @ cell
    bases = np.empty((n0_r.size, n_sites, 3))
    # Indices as floats once; each sum made in a contiguous temporary, then
    # written once into the strided column.
    f0, f1 = n0_r.astype(np.float64), n1_r.astype(np.float64)
    for k in range(3):
        plane = f0 * cell[0, k]
        plane += f1 * cell[1, k]
        for b in range(n_sites):
            np.add(np.add(plane, sites[b, k]), origin[k], out=bases[:, b, k])
    return bases.reshape(-1, 3)


def _place_cores(row, first, last, sure, core_row, core_lo, core_hi, lo_t, hi_t, core_first,
                 core_last) -> None:
    """Give each stretch (sorted by row, first) the longest core inside it, as n2.

    A core's n2 range is the steps within its t range (the domain has
    shrunk it by more than its rounding); unless the stretch is sure, it
    leaves the stretch's first and last candidate to the test (the check
    that the intervals miss nothing). Cores no stretch holds are dropped.
    """
    with np.errstate(invalid="ignore"):
        c_first = np.ceil(np.clip(core_lo, lo_t, hi_t)).astype(np.int64)
        c_last = np.floor(np.clip(core_hi, lo_t, hi_t)).astype(np.int64)
    width = int(hi_t - lo_t) + 4 * SLACK + 8
    base = int(lo_t) - 2 * SLACK - 2
    key = row * width + (first - base)
    # The stretch that holds the core's middle (the core may reach beyond it).
    middle = (c_first + c_last) // 2
    j = np.searchsorted(key, core_row * width + (middle - base), "right") - 1
    valid = j >= 0
    j = np.maximum(j, 0)
    valid &= row[j] == core_row
    tested = np.where(sure[j], 0, 1)
    c_first = np.maximum(c_first, first[j] + tested)
    c_last = np.minimum(c_last, last[j] - tested)
    valid &= c_last >= c_first
    j, c_first, c_last = j[valid], c_first[valid], c_last[valid]
    # The longest core of each stretch: sorted by length, the last one per stretch.
    if not bool((j[1:] > j[:-1]).all()):
        order = np.lexsort((c_last - c_first, j))
        j, c_first, c_last = j[order], c_first[order], c_last[order]
    final = np.concatenate((j[1:] != j[:-1], [True])) if j.size else np.zeros(0, bool)
    core_first[j[final]], core_last[j[final]] = c_first[final], c_last[final]


def stretch_groups(lengths: np.ndarray, points: int = SLAB_POINTS):
    """Slices of rows holding about ``points`` candidates each."""
    ends = np.cumsum(lengths)
    start = 0
    while start < lengths.size:
        stop = int(np.searchsorted(ends, ends[start] - lengths[start] + points, "right"))
        stop = max(stop, start + 1)
        yield slice(start, stop)
        start = stop


def row_candidates(cell, rows: Stretches, group: slice | np.ndarray):
    """Every candidate of the rows ``group``: (3, m) coordinates, (m,) n2, per-row counts."""
    counts = rows.lengths[group]
    total = int(counts.sum())
    steps = np.arange(total, dtype=np.int64) + np.repeat(
        rows.first[group] - (np.cumsum(counts) - counts), counts
    )
    return row_points_at(cell, rows.bases[group], steps, counts), steps, counts


def row_points_at(cell, bases: np.ndarray, steps: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Points ``bases[r] + n2 * cell[2]`` of rows r (``counts[r]`` steps each), as (3, m).

    The one formula of a row's points: a fill and any count or membership
    test that must agree with it bit for bit compute them here.
    """
    fsteps = steps.astype(np.float64)
    # Components as rows of a (3, m) array: numpy runs long inner loops
    # over m instead of millions of loops of length 3.
    columns = np.empty((3, steps.size))
    for k in range(3):
        np.multiply(fsteps, cell[2, k], out=columns[k])
        columns[k] += np.repeat(bases[:, k], counts)
    return columns


def check_row_ends(domain, mask: np.ndarray, counts: np.ndarray, rows: Stretches, group):
    starts = np.cumsum(counts) - counts
    ends = starts + counts - 1
    if (mask[starts] & rows.edge_start[group]).any() or (mask[ends] & rows.edge_end[group]).any():
        raise missed_points(domain)
