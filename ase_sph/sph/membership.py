"""Which lattice keys a fill holds, answered from the keys alone (for lattice statistics).

A fill whose path keeps a range of each cell index per site (an aligned
box) or one stretch of n2 per lattice row (a row fill of a convex shape)
has an exact *membership*: whether a key ``(n, b)`` is a point of the fill,
and its place in the fill's order, without the positions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..generate.paths import AlignedPath, RowPath
from ..generate.plan import FillPlan

__all__ = ["BoxMembership", "RowMembership", "fill_membership", "row_membership"]

@dataclass(frozen=True, eq=False)
class RowMembership:
    """Which lattice keys a row fill holds: one stretch of n2 per (n0, n1, site).

    Attributes
    ----------
    start : (2,) int64
        The (n0, n1) of ``first[0, 0]``.
    first, last : (m0, m1, s) int64
        First and last n2 kept on each row (first > last: none).
    """

    start: np.ndarray
    first: np.ndarray
    last: np.ndarray

    def row_range(self, n0: np.ndarray, n1: np.ndarray,
                  site: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """First and last n2 the fill keeps on rows (n0, n1, site) (broadcast; none: 1, 0)."""
        i0 = n0 - self.start[0]
        i1 = n1 - self.start[1]
        shape = self.first.shape
        valid = (i0 >= 0) & (i0 < shape[0]) & (i1 >= 0) & (i1 < shape[1])
        flat = np.where(valid, (i0 * shape[1] + i1) * shape[2] + site, 0)
        return (np.where(valid, self.first.reshape(-1)[flat], 1),
                np.where(valid, self.last.reshape(-1)[flat], 0))

    def contains(self, cell_index: np.ndarray, site: np.ndarray) -> np.ndarray:
        """(m,) bool: whether each key ``(cell_index[i], site[i])`` is a point of the fill."""
        first, last = self.row_range(cell_index[..., 0].astype(np.int64),
                                     cell_index[..., 1].astype(np.int64), site)
        n2 = cell_index[..., 2]
        return (n2 >= first) & (n2 <= last)

    @property
    def count(self) -> int:
        return int(np.maximum(self.last - self.first + 1, 0).sum())

    def order_key(self, cell_index: np.ndarray, site: np.ndarray) -> np.ndarray | None:
        """(m,) int64 that increases strictly along the fill's order (n0, n1, site, n2).

        For keys the fill holds (see :meth:`contains`); None if the keys'
        range does not fit in 63 bits.
        """
        return self.held_keys(cell_index, site)[1]

    def held_keys(self, cell_index: np.ndarray,
                  site: np.ndarray) -> tuple[bool, np.ndarray | None]:
        """Whether the fill holds every key, and their order keys (see :meth:`order_key`)."""
        held = self.last >= self.first
        if not held.any():
            return len(site) == 0, np.zeros(len(site), dtype=np.int64)
        low, high = int(self.first[held].min()), int(self.last[held].max())
        m0, m1, s = self.first.shape
        m2 = high - low + 1
        i0 = cell_index[:, 0].astype(np.int64)
        i0 -= self.start[0]
        i1 = cell_index[:, 1].astype(np.int64)
        i1 -= self.start[1]
        valid = (i0 >= 0) & (i0 < m0) & (i1 >= 0) & (i1 < m1)
        if not valid.all():
            return False, None
        flat = i0
        flat *= m1
        flat += i1
        flat *= s
        flat += site
        n2 = cell_index[:, 2].astype(np.int64)
        if not ((n2 >= self.first.reshape(-1)[flat]) & (n2 <= self.last.reshape(-1)[flat])).all():
            return False, None
        if m0 * m1 * s * m2 >= 2**62:
            return True, None
        flat *= m2
        n2 -= low
        flat += n2
        return True, flat


@dataclass(frozen=True, eq=False)
class BoxMembership:
    """Which lattice keys an aligned box fill holds: per site, a range of each index.

    Attributes
    ----------
    ranges : (s, 3, 2) int64
        Per site and axis, the first and last cell index kept.
    """

    ranges: np.ndarray

    def row_range(self, n0: np.ndarray, n1: np.ndarray,
                  site: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """First and last n2 the fill keeps on rows (n0, n1, site) (broadcast; none: 1, 0)."""
        r = self.ranges[site]
        valid = ((n0 >= r[..., 0, 0]) & (n0 <= r[..., 0, 1])
                 & (n1 >= r[..., 1, 0]) & (n1 <= r[..., 1, 1]))
        return np.where(valid, r[..., 2, 0], 1), np.where(valid, r[..., 2, 1], 0)

    def contains(self, cell_index: np.ndarray, site: np.ndarray) -> np.ndarray:
        """(m,) bool: whether each key ``(cell_index[i], site[i])`` is a point of the fill."""
        r = self.ranges[site]
        return ((cell_index >= r[..., 0]) & (cell_index <= r[..., 1])).all(axis=-1)

    @property
    def count(self) -> int:
        sizes = np.maximum(self.ranges[..., 1] - self.ranges[..., 0] + 1, 0)
        return int(np.prod(sizes, axis=1).sum())

    def order_key(self, cell_index: np.ndarray, site: np.ndarray) -> np.ndarray | None:
        """(m,) int64 that increases strictly along the fill's order (site, n0, n1, n2).

        For keys the fill holds (see :meth:`contains`); None if the keys'
        range does not fit in 63 bits.
        """
        held = (self.ranges[..., 1] >= self.ranges[..., 0]).all(axis=1)
        if not held.any():
            return np.zeros(len(site), dtype=np.int64)
        low = self.ranges[held, :, 0].min(axis=0)
        size = self.ranges[held, :, 1].max(axis=0) - low + 1
        if int(np.prod(size.astype(object))) * len(self.ranges) >= 2**62:
            return None
        i = cell_index.astype(np.int64) - low
        return ((site.astype(np.int64) * size[0] + i[:, 0]) * size[1] + i[:, 1]) * size[2] + i[:, 2]

    def held_keys(self, cell_index: np.ndarray,
                  site: np.ndarray) -> tuple[bool, np.ndarray | None]:
        """Whether the fill holds every key, and their order keys (see :meth:`order_key`)."""
        if not self.contains(cell_index, site).all():
            return False, None
        return True, self.order_key(cell_index, site)


def row_membership(path: RowPath) -> RowMembership | None:
    """Exact membership of lattice keys in a row fill, where each row keeps one stretch."""
    ranges = path.inside_ranges()
    if not ranges.single.all():
        return None
    keys = np.asarray(path.rows.keys)
    if keys.size and np.unique(keys, axis=0).shape[0] != keys.shape[0]:
        return None  # several stretches of one row: not one range per row
    shape = (int(path.stop[0] - path.start[0] + 1), int(path.stop[1] - path.start[1] + 1),
             path.n_sites)
    first = np.ones(shape, dtype=np.int64)
    last = np.zeros(shape, dtype=np.int64)
    index = (keys[:, 0] - path.start[0], keys[:, 1] - path.start[1], keys[:, 2])
    first[index], last[index] = ranges.first_in, ranges.last_in
    return RowMembership(path.start[:2].copy(), first, last)


def fill_membership(plan: FillPlan) -> BoxMembership | RowMembership | None:
    """Exact membership of lattice keys in a planned fill, where its path has one.

    An aligned box keeps a range of each index per site; a row fill of a
    convex shape with an exact signed distance keeps one stretch of each
    row. None otherwise.
    """
    if isinstance(plan.path, AlignedPath):
        return BoxMembership(plan.path.ranges())
    if isinstance(plan.path, RowPath):
        return row_membership(plan.path)
    return None
