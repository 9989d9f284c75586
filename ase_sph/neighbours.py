"""Per-particle neighbour counts of a finite (or periodic) particle set.

Particles near a frontier of the domain have fewer neighbours than the
infinite net's shell table promises; these functions measure by how much.
Lengths in the set's unit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ._lattice import periodic_images
from .errors import InputError, validate_bool, validate_positive
from .kernels import Kernel, get_kernel
from .particles import ParticleSet, is_uniform
from .shells import DEFAULT_TOL, neighbour_shells

__all__ = ["NeighbourStatistics", "neighbour_counts", "neighbour_statistics"]


def _radii(ps: ParticleSet, radius: float | None, kernel: str | Kernel) -> np.ndarray | float:
    if radius is not None:
        return validate_positive("radius", radius)
    support = np.asarray(ps.support_radius(kernel))
    return float(support[0]) if is_uniform(support) else support


def _length_scale(ps: ParticleSet, tree: cKDTree) -> float:
    """The nearest-neighbour distance that ``tol`` is relative to.

    The net's spacing where the set has one net; else the set's smallest
    pair distance.
    """
    if np.isfinite(ps.spacing):
        return float(ps.spacing)
    if len(ps) < 2:
        return 1.0
    distances, _ = tree.query(np.asarray(ps.positions), k=2)
    return float(distances[:, 1].min())


def neighbour_counts(
    ps: ParticleSet,
    *,
    kernel: str | Kernel = "cubic_spline",
    radius: float | None = None,
    inclusive: bool = True,
    tol: float = DEFAULT_TOL,
    workers: int = -1,
) -> np.ndarray:
    """Count each particle's neighbours within the kernel's support, or a radius.

    Parameters
    ----------
    ps : ParticleSet
        The set; periodic sets count periodic images too.
    kernel : str or Kernel
        Its support ``kernel.support * h`` is each particle's cut-off
        (``2 h`` for the default cubic spline, ``3 h`` for the quintic).
    radius : float, optional
        One cut-off for every particle (length unit), instead of the support.
    inclusive : bool
        Count neighbours at the cut-off (within ``tol`` of it) as well;
        ``False`` counts only those strictly inside.
    tol : float
        Tolerance relative to the nearest-neighbour distance (the net's
        spacing), as in the shell tables: a neighbour within
        ``tol * spacing`` of the cut-off is *at* it.
    workers : int
        Threads for scipy's tree query (-1: all cores).

    Returns
    -------
    (n,) int64
        Neighbours of each particle, itself not counted.

    Raises
    ------
    InputError
        If ``radius`` or ``tol`` is out of range.
    """
    tol = validate_positive("tol", tol)
    inclusive = validate_bool("inclusive", inclusive)
    radii = _radii(ps, radius, kernel)
    own_tree = cKDTree(ps.positions)
    margin = tol * _length_scale(ps, own_tree)
    query_radii = np.asarray(radii) + (margin if inclusive else -margin)
    if ps.periodic:
        points, _ = periodic_images(np.asarray(ps.positions), np.asarray(ps.cell),
                                    float(np.max(query_radii)))
        tree = cKDTree(points)
    else:
        tree = own_tree
    counts = tree.query_ball_point(
        ps.positions, query_radii, return_length=True, workers=workers
    )
    # The particle itself is always within any positive radius.
    return np.asarray(counts, dtype=np.int64) - 1


@dataclass(frozen=True, eq=False)
class NeighbourStatistics:
    """Neighbour counts of a set, against the infinite net's count.

    Attributes
    ----------
    counts : (n,) int64
        Neighbours of each particle.
    expected : int or None
        The infinite net's count within the same radius, where known.
    values, frequencies : (k,) int64
        Histogram: how many particles have each count.
    radius : float or None
        The cut-off, when one radius served every particle.
    inclusive : bool
        Whether neighbours at the cut-off were counted.
    """

    counts: np.ndarray
    expected: int | None
    values: np.ndarray
    frequencies: np.ndarray
    radius: float | None
    inclusive: bool

    @property
    def min(self) -> int:
        return int(self.counts.min())

    @property
    def max(self) -> int:
        return int(self.counts.max())

    @property
    def mean(self) -> float:
        return float(self.counts.mean())

    @property
    def interior(self) -> np.ndarray:
        """(n,) bool: particles with the infinite net's count."""
        if self.expected is None:
            raise InputError("the set carries no net, so the infinite count is unknown")
        return self.counts == self.expected

    @property
    def interior_fraction(self) -> float:
        """Fraction of particles with the infinite net's count."""
        return float(self.interior.mean())

    @property
    def frontier_fraction(self) -> float:
        """Fraction of particles with fewer neighbours than the infinite net."""
        return float((self.counts < self.expected).mean()) if self.expected is not None else float("nan")

    def as_dict(self) -> dict:
        return {
            "n": int(self.counts.size),
            "min": self.min,
            "mean": self.mean,
            "max": self.max,
            "expected": self.expected,
            "interior_fraction": self.interior_fraction if self.expected is not None else None,
            "frontier_fraction": self.frontier_fraction if self.expected is not None else None,
            "histogram": dict(zip(self.values.tolist(), self.frequencies.tolist())),
            "radius": self.radius,
            "inclusive": self.inclusive,
        }

    def __str__(self) -> str:
        expected = "unknown" if self.expected is None else str(self.expected)
        lines = [
            f"neighbours per particle: min {self.min}, mean {self.mean:.3f}, max {self.max}; "
            f"infinite net: {expected}"
        ]
        if self.expected is not None:
            lines.append(
                f"interior {self.interior_fraction:.2%}, frontier {self.frontier_fraction:.2%}"
            )
        lines += [f"  {v:4d}: {f}" for v, f in zip(self.values, self.frequencies)]
        return "\n".join(lines)


def neighbour_statistics(
    ps: ParticleSet,
    *,
    kernel: str | Kernel = "cubic_spline",
    radius: float | None = None,
    inclusive: bool = True,
    tol: float = DEFAULT_TOL,
) -> NeighbourStatistics:
    """Neighbour counts of a set with their histogram and the infinite net's count.

    Parameters are those of :func:`neighbour_counts`.
    """
    get_kernel(kernel)
    counts = neighbour_counts(ps, kernel=kernel, radius=radius, inclusive=inclusive, tol=tol)
    radii = _radii(ps, radius, kernel)
    single = float(radii) if np.ndim(radii) == 0 else None
    expected = None
    net = ps.net()
    if net is not None and single is not None:
        table = neighbour_shells(net, r_max=single, tol=tol)
        if table.uniform:
            expected = table.count_within_radius(single, inclusive=inclusive)
    values, frequencies = np.unique(counts, return_counts=True)
    counts.flags.writeable = False
    return NeighbourStatistics(
        counts=counts,
        expected=expected,
        values=values,
        frequencies=frequencies,
        radius=single,
        inclusive=inclusive,
    )
