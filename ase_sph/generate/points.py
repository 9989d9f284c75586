"""Points of a net with their integer keys, and the bounded pieces they come in.

Lattice points are ``origin + (n + f_b) @ cell`` for integer vectors ``n``
(the *cell index*) and the net's basis particles ``b`` (the *site*) at
fractional coordinates ``f_b`` in [0, 1). Every point comes with its integer
key ``(n, b)``, so that later work can reason on the lattice exactly.
"""

from __future__ import annotations

from typing import Iterable, Iterator, NamedTuple

import numpy as np

from ..errors import DomainError

__all__ = ["SLAB_POINTS", "LatticePoints", "empty_keys", "index_ranges", "rebatch"]

# Candidates generated at once: bounds the temporaries.
SLAB_POINTS = 262_144


class LatticePoints(NamedTuple):
    """Points of a net with their integer keys."""

    positions: np.ndarray  #: (n, 3) float64, length unit
    cell_index: np.ndarray  #: (n, 3) int32
    site: np.ndarray  #: (n,) int8

    @classmethod
    def empty(cls) -> "LatticePoints":
        return cls(np.empty((0, 3)), np.empty((0, 3), np.int32), np.empty(0, np.int8))

    @classmethod
    def join(cls, parts: list["LatticePoints"]) -> "LatticePoints":
        if not parts:
            return cls.empty()
        return cls(*(np.concatenate([p[k] for p in parts]) for k in range(3)))

    def select(self, keep: np.ndarray | slice) -> "LatticePoints":
        return LatticePoints(*(a[keep] for a in self))


def empty_keys(total: int) -> tuple[np.ndarray, np.ndarray]:
    return np.empty((total, 3), np.int32), np.empty(total, np.int8)


def index_ranges(cell: np.ndarray, origin: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """Integer ranges of ``n`` whose cells can meet the box [lo, hi]."""
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    fractions = np.linalg.solve(cell.T, (corners - origin).T).T
    # f_b lies in [0, 1), so a cell n holds points with fractions in [n, n + 1).
    low, high = np.floor(fractions.min(axis=0)) - 1, np.ceil(fractions.max(axis=0)) + 1
    if not (np.isfinite(low).all() and np.isfinite(high).all()) or np.abs(
            np.concatenate([low, high])).max() > np.iinfo(np.int32).max:
        raise DomainError(
            "the domain spans more lattice cells than 32-bit cell indices hold "
            f"(cell index range {low.tolist()} .. {high.tolist()}); use a larger spacing"
        )
    return low.astype(np.int64), high.astype(np.int64)


def rebatch(pieces: Iterable[LatticePoints], size: int) -> Iterator[LatticePoints]:
    """The points of ``pieces`` in the same order, cut again into pieces of exactly ``size`` (the last less)."""
    held: list[LatticePoints] = []
    count = 0
    for piece in pieces:
        while len(piece.site):
            take = min(size - count, len(piece.site))
            held.append(piece.select(slice(0, take)) if take < len(piece.site) else piece)
            piece = piece.select(slice(take, None)) if take < len(piece.site) else LatticePoints.empty()
            count += take
            if count == size:
                yield LatticePoints.join(held)
                held, count = [], 0
    if count:
        yield LatticePoints.join(held)
