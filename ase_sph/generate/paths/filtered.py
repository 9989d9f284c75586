"""The filtered path: candidates block by block, kept where the domain holds them."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Iterator

import numpy as np

from ...progress import report
from ..answers import inside_by_rule
from ..points import SLAB_POINTS, LatticePoints, index_ranges

__all__ = ["FilteredPath"]

@dataclass(frozen=True, eq=False)
class FilteredPath:
    """General fill: candidates block by block, kept where the domain holds them.

    Blocks of (n0, n1) pairs, each with its whole n2 range, bound the
    temporaries whatever the bounding box. A segment is one block.
    """

    cell: np.ndarray
    origin: np.ndarray
    domain: object
    lo: np.ndarray
    hi: np.ndarray
    eps: float
    cut_hi: np.ndarray | None
    column: np.ndarray  # (m, 3) points of one (n0, n1) = (0, 0) column, relative
    column_keys: np.ndarray  # (m, 2) int64 (n2, site)
    pairs_n0: np.ndarray
    pairs_n1: np.ndarray
    per_block: int
    first_block: int
    blocks: int

    @classmethod
    def make(cls, cell, fractions, origin, domain, lo, hi, eps, cut_hi) -> "FilteredPath":
        start, stop = index_ranges(cell, origin, lo, hi)
        n2 = np.arange(start[2], stop[2] + 1)
        sites = np.arange(len(fractions))
        basis = fractions @ cell
        column = (n2[:, None, None] * cell[2] + basis[None, :, :]).reshape(-1, 3)
        column_keys = np.stack(np.meshgrid(n2, sites, indexing="ij"), axis=-1).reshape(-1, 2)
        if cell[0, 2] == 0.0 and cell[1, 2] == 0.0:
            # Every column then sits at the same heights (a plane's net: one
            # layer): heights the box's cut always refuses are left out.
            z = column[:, 2] + origin[2]
            level = np.flatnonzero((z >= lo[2] - eps) & (z <= hi[2] + eps))
            column, column_keys = column[level], column_keys[level]
        pairs_n0 = np.arange(start[0], stop[0] + 1)
        pairs_n1 = np.arange(start[1], stop[1] + 1)
        # No height left (a plane's net whose layer the cut refuses): an empty path.
        per_block = max(1, SLAB_POINTS // max(1, column.shape[0]))
        n_pairs = pairs_n0.size * pairs_n1.size if column.shape[0] else 0
        return cls(cell, origin, domain, lo, hi, eps, cut_hi, column, column_keys, pairs_n0,
                   pairs_n1, per_block, 0, -(-n_pairs // per_block))

    @property
    def upper(self) -> None:
        return None

    def part(self, start: int, stop: int) -> "FilteredPath":
        return replace(self, first_block=self.first_block + start, blocks=stop - start)

    def _n_pairs(self) -> int:
        return self.pairs_n0.size * self.pairs_n1.size

    def pieces(self) -> Iterator[LatticePoints]:
        n_pairs = self._n_pairs()
        for block in range(self.first_block, self.first_block + self.blocks):
            first = block * self.per_block
            pair = np.arange(first, min(first + self.per_block, n_pairs))
            yield self._block(pair)
            report("filling", int(pair[-1]) + 1, n_pairs)

    def _block(self, pair: np.ndarray) -> LatticePoints:
        """The kept candidates of the (n0, n1) pairs ``pair``, pair by pair, in column order.

        Candidate (p, j) is ``((k0 c0 + k1 c1) + origin) + column[j]``, computed
        one component at a time as (m, p) arrays (long loops over the pairs).
        """
        cell, column, eps = self.cell, self.column, self.eps
        m = column.shape[0]
        k0 = self.pairs_n0[pair // self.pairs_n1.size]
        k1 = self.pairs_n1[pair % self.pairs_n1.size]
        components = np.empty((3, m, pair.size))
        near = np.ones((m, pair.size), dtype=bool)
        for k in range(3):
            shift = k0 * cell[0, k] + k1 * cell[1, k] + self.origin[k]
            np.add(shift[None, :], column[:, k, None], out=components[k])
            # A cheap bounding-box cut first: contains() may be costly for user shapes.
            near &= components[k] >= self.lo[k] - eps
            near &= components[k] <= self.hi[k] + eps
        # Candidates near the box in the pair-major order: index p * m + j.
        owner, in_column = np.divmod(np.flatnonzero(near.T), m)
        flat = in_column * pair.size + owner
        points = np.empty((3, flat.size))
        for k in range(3):
            np.take(components[k].reshape(-1), flat, out=points[k])
        keep = inside_by_rule(self.domain, points.T, eps)
        if self.cut_hi is not None:
            keep &= (points < (self.cut_hi - eps)[:, None]).all(axis=0)
        owner, in_column = owner[keep], in_column[keep]
        positions = np.ascontiguousarray(points[:, keep].T)
        keys = np.empty((owner.size, 3), dtype=np.int32)
        keys[:, 0], keys[:, 1] = k0[owner], k1[owner]
        keys[:, 2] = self.column_keys[in_column, 0]
        return LatticePoints(positions, keys, self.column_keys[in_column, 1].astype(np.int8))

    def segment_counts(self) -> np.ndarray:
        """Exact points of each block: the membership test on every candidate."""
        return np.array([len(piece.site) for piece in self.pieces()], dtype=np.int64)
