"""Interval lists, row by row: the algebra of the rows' inside stretches.

A domain's answer to :meth:`~ase_sph.domains.RowDomain.intervals` is a list
of closed intervals ``(row, t_lo, t_hi)``: row ``row[j]`` is inside for
``t_lo[j] <= t <= t_hi[j]``. These functions join such lists (a union per
row) and combine several of them by a rule on how many of each cover a
point (intersections and differences), vectorised over every row at once.

Glossary
--------
row
    A straight line ``origins[i] + t * direction``, named by its index ``i``.
interval, stretch
    A closed range ``t_lo <= t <= t_hi`` of one row; a list of them is three
    arrays, the rows (int64) and the ends (float64).
merged
    Sorted by row, then t, with overlapping and touching intervals of a
    row joined: disjoint within each row.
cover
    After each start or end event of a row, how many intervals of each
    part hold it (0 or 1 once each part is merged).

``t`` in units of the rows' direction (any length unit).
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["combine_intervals", "merge_intervals"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def merge_intervals(row: IntArray, t_lo: FloatArray, t_hi: FloatArray):
    """Union of intervals per row: sorted, overlapping and touching ones joined.

    Returns ``(row, t_lo, t_hi)`` sorted by row, then t, disjoint within each row.
    """
    keep = np.asarray(t_lo) <= np.asarray(t_hi)
    row = np.asarray(row)[keep].astype(np.int64)
    t_lo = np.asarray(t_lo, dtype=np.float64)[keep]
    t_hi = np.asarray(t_hi, dtype=np.float64)[keep]
    if row.size == 0:
        return row, t_lo, t_hi
    order = np.lexsort((t_lo, row))
    row, t_lo, t_hi = row[order], t_lo[order], t_hi[order]
    same = np.concatenate(([False], row[1:] == row[:-1]))
    first = np.flatnonzero(~same)
    position = np.arange(row.size) - np.repeat(first, np.diff(np.append(first, row.size)))
    # The running end within each row, one rank at a time (rows hold few intervals).
    running = t_hi.copy()
    for rank in range(1, int(position.max()) + 1):
        at = np.flatnonzero(position == rank)
        running[at] = np.maximum(running[at], running[at - 1])
    new = ~same | (t_lo > np.concatenate(([np.inf], running[:-1])))
    starts = np.flatnonzero(new)
    ends = np.append(starts[1:], row.size) - 1
    return row[starts], t_lo[starts], running[ends]


def combine_intervals(parts: Sequence[tuple[IntArray, FloatArray, FloatArray]],
                      rule: Callable[[NDArray[np.int64]], NDArray[np.bool_]]):
    """Intervals where ``rule(cover)`` holds, ``cover`` (events, parts) counting each part.

    Each part's intervals are merged first; then one sweep over the sorted
    start and end events of every row gives, after each event, how many
    intervals of each part cover it (0 or 1). Starts sort before ends at
    the same t, so closed intervals that touch share their end point.
    """
    merged = [merge_intervals(*p) for p in parts]
    rows = np.concatenate([np.concatenate([m[0], m[0]]) for m in merged])
    if rows.size == 0:
        empty = np.empty(0)
        return np.empty(0, np.int64), empty, empty
    t = np.concatenate([np.concatenate([m[1], m[2]]) for m in merged])
    part = np.concatenate([np.full(2 * m[0].size, k) for k, m in enumerate(merged)])
    delta = np.concatenate([np.concatenate([np.ones(m[0].size, np.int64),
                                            -np.ones(m[0].size, np.int64)]) for m in merged])
    order = np.lexsort((-delta, t, rows))
    rows, t, part, delta = rows[order], t[order], part[order], delta[order]
    cover = np.zeros((rows.size, len(parts)), dtype=np.int64)
    cover[np.arange(rows.size), part] = delta
    cover = np.cumsum(cover, axis=0)  # every row's events sum to zero: rows do not leak
    state = rule(cover)
    before = np.concatenate(([False], state[:-1] & (rows[1:] == rows[:-1])))
    after = np.concatenate((state[1:] & (rows[1:] == rows[:-1]), [False]))
    starts = np.flatnonzero(state & ~before)
    ends = np.flatnonzero(state & ~after) + 1
    # A state that holds after event i holds until event i + 1 of the same row.
    return rows[starts], t[starts], t[np.minimum(ends, rows.size - 1)]
