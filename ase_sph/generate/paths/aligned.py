"""The aligned path: an axis-aligned cell in an axis-aligned box, per-axis ranges, no test."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np

from ..points import SLAB_POINTS, LatticePoints

__all__ = ["AlignedPath", "aligned_axes"]

def aligned_axes(cell, fractions, origin, lo, hi, eps: float, cut_hi: np.ndarray | None):
    """Per site, the coordinates and cell indices along each axis that the box keeps."""
    lengths = np.diag(cell)
    axes, indices = [], []
    for f in fractions:
        site_axes, site_indices = [], []
        for k in range(3):
            first = np.ceil((lo[k] - origin[k]) / lengths[k] - f[k]) - 1
            last = np.floor((hi[k] - origin[k]) / lengths[k] - f[k]) + 1
            n = np.arange(first, last + 1)
            x = origin[k] + (n + f[k]) * lengths[k]
            # The closed box with the boundary rule, on the final values.
            keep = (x >= lo[k] - eps) & (x <= hi[k] + eps)
            if cut_hi is not None:
                # One face of a periodic system: the upper one is the lower one's image.
                keep &= x < cut_hi[k] - eps
            site_axes.append(x[keep])
            site_indices.append(n[keep].astype(np.int32))
        axes.append(tuple(site_axes))
        indices.append(tuple(site_indices))
    return tuple(axes), tuple(indices)


@dataclass(frozen=True, eq=False)
class AlignedPath:
    """An axis-aligned cell in an axis-aligned box: per-axis ranges, no filter.

    Segments are the i0 planes of each site in turn (site-major order);
    ``first_plane`` and ``planes`` select the segments of a part of the path.
    """

    axes: tuple  # per site: three (m_k,) float64 coordinate arrays
    indices: tuple  # per site: three (m_k,) int32 cell index arrays
    first_plane: tuple[int, ...]  # per site: first i0 plane of this (part of the) path
    planes: tuple[int, ...]  # per site: number of i0 planes

    @classmethod
    def make(cls, axes, indices) -> "AlignedPath":
        return cls(axes, indices, (0,) * len(axes), tuple(a[0].size for a in axes))

    def _plane_sizes(self) -> np.ndarray:
        return np.array([a[1].size * a[2].size for a in self.axes], dtype=np.int64)

    def segment_counts(self) -> np.ndarray:
        """Exact points of each segment, (k,) int64."""
        return np.repeat(self._plane_sizes(), self.planes)

    @property
    def upper(self) -> int:
        return int(self.segment_counts().sum())

    def _segments(self, start: int, stop: int):
        """(site, first plane, planes) of the segments start..stop-1."""
        edges = np.concatenate(([0], np.cumsum(self.planes)))
        for b in range(len(self.axes)):
            lo, hi = max(start, int(edges[b])), min(stop, int(edges[b + 1]))
            if lo < hi:
                yield b, self.first_plane[b] + lo - int(edges[b]), hi - lo

    def part(self, start: int, stop: int) -> "AlignedPath":
        """The path of segments start..stop-1 alone."""
        first, planes = list(self.first_plane), [0] * len(self.axes)
        for b, plane, count in self._segments(start, stop):
            first[b], planes[b] = plane, count
        return AlignedPath(self.axes, self.indices, tuple(first), tuple(planes))

    def pieces(self) -> Iterator[LatticePoints]:
        sizes = self._plane_sizes()
        for b, plane, count in self._segments(0, int(sum(self.planes))):
            per_piece = max(1, SLAB_POINTS // max(1, int(sizes[b])))
            for first in range(plane, plane + count, per_piece):
                yield self._block(b, first, min(first + per_piece, plane + count))

    def _block(self, b: int, first: int, stop: int) -> LatticePoints:
        size = int((stop - first) * self.axes[b][1].size * self.axes[b][2].size)
        out = LatticePoints(np.empty((size, 3)), np.empty((size, 3), dtype=np.int32),
                            np.empty(size, dtype=np.int8))
        self._write_block(b, first, stop, out)
        return out

    def _write_block(self, b: int, first: int, stop: int, out: LatticePoints,
                     what: tuple[bool, bool] = (True, True)) -> None:
        """Broadcast the block's coordinates and (or) keys straight into ``out``'s arrays.

        ``what`` says which: (positions, keys).
        """
        axes = (self.axes[b][0][first:stop], self.axes[b][1], self.axes[b][2])
        indices = (self.indices[b][0][first:stop], self.indices[b][1], self.indices[b][2])
        shape = tuple(a.size for a in axes)
        for k in range(3):
            expand: list[slice | None] = [None, None, None]
            expand[k] = slice(None)
            if what[0]:
                out.positions.reshape(*shape, 3)[..., k] = axes[k][tuple(expand)]
            if what[1]:
                out.cell_index.reshape(*shape, 3)[..., k] = indices[k][tuple(expand)]
        if what[1]:
            out.site[:] = b

    def write_into(self, out: LatticePoints, what: tuple[bool, bool] = (True, True)) -> int:
        """Every point, in the order of :meth:`pieces`, written into ``out``; the count.

        The in-memory fill's fast path: no temporary piece, no second copy.
        ``what`` says which arrays of ``out`` to write: (positions, keys);
        the others may be None.
        """
        sizes = self._plane_sizes()
        filled = 0
        for b, plane, count in self._segments(0, int(sum(self.planes))):
            per_piece = max(1, SLAB_POINTS // max(1, int(sizes[b])))
            for first in range(plane, plane + count, per_piece):
                stop = min(first + per_piece, plane + count)
                size = int((stop - first) * sizes[b])
                block = LatticePoints(*(None if a is None else a[filled : filled + size]
                                        for a in out))
                self._write_block(b, first, stop, block, what)
                filled += size
        return filled

    def ranges(self) -> np.ndarray:
        """(s, 3, 2) int64: per site and axis the first and last cell index kept (empty: 1, 0)."""
        out = np.zeros((len(self.axes), 3, 2), dtype=np.int64)
        out[..., 0] = 1
        for b, site_indices in enumerate(self.indices):
            if all(n.size for n in site_indices):
                out[b, :, 0] = [n[0] for n in site_indices]
                out[b, :, 1] = [n[-1] for n in site_indices]
        return out
