"""Constructive solid geometry: unions, intersections and differences of domains.

``Union(a, b)``, ``Intersection(a, b)`` and ``Difference(a, b)`` (also
``a | b``, ``a & b`` and ``a - b`` where ``a`` or ``b`` is one of them, and
:func:`union`, :func:`intersection`, :func:`difference`) combine any
domains. Every combination is closed, like its parts: a point on the
boundary of the subtrahend belongs to a difference.

Capabilities follow the parts: a combination has ``intervals`` when every
part has (the rows' stretches combine per row, vectorised; a difference
takes away its subtrahends' interiors, see
:class:`~ase_sph.domains.protocol.InteriorRowDomain`, so that a row in a
subtrahend's surface keeps its points), a
``signed_distance`` when every part has, and a ``spec()`` when every part
has. The signed distance of a combination is ``min(a, b)``, ``max(a, b)``
and ``max(a, -b)``: its sign is exact, its magnitude a lower bound of the
distance to the combination's boundary (exact where one part's surface is
the nearest boundary, for instance outside a union or inside an
intersection), which is all the fill's boundary rule needs. A combination
says whether it is ``convex``: an intersection of convex parts is.

Volumes are exact where they follow from the parts (parts whose bounding
boxes are disjoint, a subtrahend inside a convex minuend, boxes: the parts'
:class:`~ase_sph.domains.protocol.ConvexityDomain` and
:class:`~ase_sph.domains.AxisBoxDomain` say which); otherwise
the overlap is integrated by randomised quasi-Monte Carlo (scrambled Sobol
points, 16 replicates of 4096 in the box where the parts overlap), and
:attr:`volume_rel_error` gives the relative standard error, with the parts'
own errors added.

Two-dimensional domains (``dim = 2``, regions of the plane z = 0) combine
the same way with each other, never with three-dimensional ones: a
combination's ``dim`` is its parts', its ``volume`` an area, and boxes,
overlaps and the quasi-Monte Carlo estimate work over the first ``dim``
axes (x and y; the Sobol points are drawn in the plane z = 0).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from ..errors import DomainError, MemoryLimitError
from .intervals import combine_intervals, merge_intervals
from .protocol import (AxisBoxDomain, DescribedDomain, DistanceDomain, InteriorRowDomain,
                       RowDomain, distance_reach, domain_dim, is_convex, validate_domain)

__all__ = [
    "CSGOperators",
    "Difference",
    "Intersection",
    "Union",
    "difference",
    "intersection",
    "union",
]

# A point within this fraction of the minuend's extent of its boundary and of a
# subtrahend's is on both (Difference decides it by probes): far above the
# rounding of a lattice point put on a face, below any spacing a fill uses.
_SHARED_BOUNDARY = 1e-9
# The probes' steps, as fractions of the minuend's extent: the first decides
# membership; the others bound the distance of a point that is not a member.
_PROBE_STEPS = np.array([1e-6, 1e-5, 1e-4, 1e-3, 1e-2])


def _unit_directions(dim: int) -> FloatArray:
    steps = np.array([v for v in itertools.product((-1.0, 0.0, 1.0), repeat=dim) if any(v)])
    steps = np.hstack([steps, np.zeros((len(steps), 3 - dim))])
    return steps / np.linalg.norm(steps, axis=1)[:, None]


_PROBE_DIRECTIONS = {2: _unit_directions(2), 3: _unit_directions(3)}

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Quasi-Monte Carlo: replicates (for the standard error) and points in each.
QMC_REPLICATES = 16
QMC_POINTS = 4096


# --- volumes -------------------------------------------------------------------


def _bounds(domain: object) -> tuple[FloatArray, FloatArray]:
    lo, hi = getattr(domain, "bounds")
    return np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)


def _box_overlap(boxes: Sequence[tuple[FloatArray, FloatArray]],
                 dim: int = 3) -> tuple[FloatArray, FloatArray] | None:
    """The common box of ``boxes``, or None where it has no extent along one of the first ``dim`` axes."""
    lo = np.max([b[0] for b in boxes], axis=0)
    hi = np.min([b[1] for b in boxes], axis=0)
    return (lo, hi) if (hi[:dim] > lo[:dim]).all() else None


def _measure(lo: FloatArray, hi: FloatArray, dim: int) -> float:
    """Volume (dim 3) or area (dim 2, the x-y extent) of the box [lo, hi]."""
    return float(np.prod(hi[:dim] - lo[:dim]))


def _exact_box(domain: object) -> tuple[FloatArray, FloatArray] | None:
    """The box a domain exactly is (AxisBoxDomain), else None."""
    if not isinstance(domain, AxisBoxDomain):
        return None
    lo, hi = domain.axis_box()
    return np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)


def _hull_points(domain: object) -> FloatArray:
    """Points whose convex hull holds the domain: a mesh's vertices, a polygon's
    (with z = 0), else its bounds' corners."""
    vertices = getattr(domain, "vertices", None)
    if isinstance(vertices, np.ndarray) and vertices.ndim == 2 and vertices.shape[1] == 3:
        return vertices
    if (isinstance(vertices, np.ndarray) and vertices.ndim == 2 and vertices.shape[1] == 2
            and domain_dim(domain) == 2):
        return np.column_stack([vertices, np.zeros(len(vertices))])
    lo, hi = _bounds(domain)
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])


def _inside(inner: object, outer: object) -> bool:
    """True when ``inner`` certainly lies in ``outer`` (a convex outer holds inner's hull)."""
    return is_convex(outer) and bool(np.all(getattr(outer, "contains")(_hull_points(inner))))


def _rel_error(domain: object) -> float:
    return float(getattr(domain, "volume_rel_error", 0.0))


def _qmc(indicator: Callable[[FloatArray], FloatArray], lo: FloatArray, hi: FloatArray,
         seed: int, dim: int = 3) -> tuple[float, float]:
    """Integral of ``indicator`` over the box [lo, hi] and its standard error.

    For ``dim = 2`` the integral is over the x-y rectangle of the box, with
    points in its plane ``z = lo[2]``: an area.
    """
    from scipy.stats import qmc

    box = _measure(lo, hi, dim)
    estimates = np.empty(QMC_REPLICATES)
    for k in range(QMC_REPLICATES):
        sampler = qmc.Sobol(d=dim, scramble=True, seed=seed + k)
        points = np.empty((QMC_POINTS, 3))
        points[:, dim:] = lo[dim:]
        points[:, :dim] = lo[:dim] + sampler.random(QMC_POINTS) * (hi[:dim] - lo[:dim])
        estimates[k] = box * float(np.mean(indicator(points)))
    return float(estimates.mean()), float(estimates.std(ddof=1) / math.sqrt(QMC_REPLICATES))


def _pair_intersection(a: object, b: object) -> float | None:
    """Exact volume (area for dim 2) of a ∩ b where it follows from the parts, else None."""
    dim = domain_dim(a)
    overlap = _box_overlap([_bounds(a), _bounds(b)], dim)
    if overlap is None:
        return 0.0
    box_a, box_b = _exact_box(a), _exact_box(b)
    if box_a is not None and box_b is not None:
        both = _box_overlap([box_a, box_b], dim)
        return 0.0 if both is None else _measure(both[0], both[1], dim)
    if _inside(b, a):
        return float(getattr(b, "volume"))
    if _inside(a, b):
        return float(getattr(a, "volume"))
    return None


def _member(domain: object, points: FloatArray) -> NDArray[np.bool_]:
    return np.asarray(getattr(domain, "contains")(points), dtype=bool)


def _strictly_inside(domain: object, points: FloatArray) -> NDArray[np.bool_]:
    """Points in the open interior: signed distance < 0 where known, else contains."""
    if isinstance(domain, DistanceDomain):
        return np.asarray(domain.signed_distance(points)) < 0.0
    return _member(domain, points)


# --- the combinations ----------------------------------------------------------


class CSGOperators:
    """Mixin giving a domain ``|`` (union), ``&`` (intersection) and ``-`` (difference)."""

    def __or__(self, other: object) -> "Union":
        return Union(self, other)

    def __ror__(self, other: object) -> "Union":
        return Union(other, self)

    def __and__(self, other: object) -> "Intersection":
        return Intersection(self, other)

    def __rand__(self, other: object) -> "Intersection":
        return Intersection(other, self)

    def __sub__(self, other: object) -> "Difference":
        return Difference(self, other)

    def __rsub__(self, other: object) -> "Difference":
        return Difference(other, self)


def _check_parts(kind: str, parts: tuple[object, ...], least: int) -> tuple[object, ...]:
    if len(parts) < least:
        raise DomainError(f"a {kind} needs at least {least} domains, got {len(parts)}")
    for k, part in enumerate(parts):
        try:
            validate_domain(part)
        except DomainError as exc:
            raise DomainError(f"{kind} part {k} ({type(part).__name__}): {exc}") from None
    dims = [domain_dim(p) for p in parts]
    if len(set(dims)) > 1:
        listed = ", ".join(f"part {k} {p!r} has dim {d}" for k, (p, d) in enumerate(zip(parts, dims)))
        raise DomainError(f"a {kind} cannot mix two- and three-dimensional domains: {listed}")
    return parts


# What a combination offers when every part does: the method's name and its protocol.
_CAPABILITIES = {"intervals": RowDomain, "inner_intervals": InteriorRowDomain,
                 "signed_distance": DistanceDomain, "spec": DescribedDomain}


class _Combination(CSGOperators):
    """What the three combinations share: capabilities present when every part has them."""

    parts: tuple[object, ...]
    kind = ""
    symbol = ""

    @property
    def dim(self) -> int:
        """Space dimensions of the parts (all the same): 3, or 2 for regions of the plane z = 0."""
        return domain_dim(self.parts[0])

    @property
    def convex(self) -> bool:
        """Whether the combination is known to be convex (see ConvexityDomain): a union or a
        difference is not taken to be."""
        return False

    def _offer_capabilities(self) -> None:
        """Offer each capability that every part has, as an attribute of the instance.

        Capabilities are offered only when every part has them, so that
        isinstance(x, RowDomain) and friends tell the truth. They go into the
        instance's own attributes, not through ``__getattr__``: from Python
        3.12 on, a protocol's isinstance looks attributes up statically
        (``inspect.getattr_static``) and never calls ``__getattr__``.
        """
        for name, protocol in _CAPABILITIES.items():
            if all(isinstance(p, protocol) for p in self.parts):
                object.__setattr__(self, name, getattr(self, f"_{name}"))

    def __getattr__(self, name: str) -> Any:
        # Reached only for what the instance does not offer: say which part lacks it.
        if name in _CAPABILITIES and "parts" in self.__dict__:
            protocol = _CAPABILITIES[name]
            missing = next((type(p).__name__ for p in self.parts if not isinstance(p, protocol)),
                           None)
            if missing is not None:
                raise AttributeError(f"{type(self).__name__} has no {name}(): part {missing} "
                                     "lacks it")
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __getstate__(self) -> dict[str, Any]:
        # The offered capabilities are bound methods: made again on unpickling.
        return {k: v for k, v in self.__dict__.items() if k not in _CAPABILITIES}

    def __setstate__(self, state: dict[str, Any]) -> None:
        for key, value in state.items():
            object.__setattr__(self, key, value)
        self._offer_capabilities()

    @property
    def distance_reach(self) -> float:
        """How far from the boundary the signed distance is measured: the parts' least
        (see BandedDistanceDomain; ``inf`` where no part clips its distance)."""
        return min(distance_reach(p) for p in self.parts)

    @property
    def volume(self) -> float:
        """Volume (length unit cubed; an area for dim 2): exact where it follows, else
        estimated; see volume_rel_error."""
        return self._volume_and_error[0]

    @property
    def volume_rel_error(self) -> float:
        """Relative standard error of :attr:`volume` (0 when exact)."""
        return self._volume_and_error[1]

    @property
    def _volume_and_error(self) -> tuple[float, float]:
        cached = self.__dict__.get("_volume_cache")
        if cached is None:
            volume, error = self._compute_volume()
            if not (math.isfinite(volume) and volume > 0.0):
                raise DomainError(f"{self!r} has no volume ({volume!r}): the combination is empty")
            cached = (volume, error / volume)
            object.__setattr__(self, "_volume_cache", cached)
        return cached

    def _compute_volume(self) -> tuple[float, float]:
        raise NotImplementedError  # pragma: no cover - each combination has its own

    def _parts_error(self) -> float:
        """Absolute standard error the parts' own volume estimates bring."""
        return math.sqrt(sum((float(getattr(p, "volume")) * _rel_error(p)) ** 2 for p in self.parts))

    def _spec(self) -> dict[str, Any]:
        return {"kind": self.kind, "domains": [getattr(p, "spec")() for p in self.parts]}

    def __repr__(self) -> str:
        return f"({f' {self.symbol} '.join(repr(p) for p in self.parts)})"


@dataclass(frozen=True, eq=False, repr=False)
class Union(_Combination):
    """Points in any of the domains.

    Parameters
    ----------
    *parts : Domain
        Two or more domains; nested unions are flattened.
    """

    parts: tuple[object, ...]
    kind = "union"
    symbol = "|"

    def __init__(self, *parts: object) -> None:
        flat: list[object] = []
        for part in parts:
            flat.extend(part.parts if isinstance(part, Union) else (part,))
        object.__setattr__(self, "parts", _check_parts("union", tuple(flat), 2))
        self._offer_capabilities()

    @property
    def bounds(self) -> tuple[FloatArray, FloatArray]:
        boxes = [_bounds(p) for p in self.parts]
        return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)

    def contains(self, points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, dtype=np.float64)
        inside = _member(self.parts[0], points)
        for part in self.parts[1:]:
            inside |= _member(part, points)
        return inside

    def _signed_distance(self, points: np.ndarray) -> np.ndarray:
        return np.min([np.asarray(getattr(p, "signed_distance")(points)) for p in self.parts],
                      axis=0)

    def _intervals(self, origins: np.ndarray, direction: np.ndarray, pad: float = 0.0):
        parts = [getattr(p, "intervals")(origins, direction, pad) for p in self.parts]
        return merge_intervals(*(np.concatenate([p[k] for p in parts]) for k in range(3)))

    def _inner_intervals(self, origins: np.ndarray, direction: np.ndarray, pad: float):
        # The parts' interiors: within the union's (a face two parts share is
        # lost, so a difference removes less; its candidates are tested).
        parts = [getattr(p, "inner_intervals")(origins, direction, pad) for p in self.parts]
        return merge_intervals(*(np.concatenate([p[k] for p in parts]) for k in range(3)))

    def _compute_volume(self) -> tuple[float, float]:
        boxes = [_exact_box(p) for p in self.parts]
        if all(b is not None for b in boxes):
            # Boxes first: exact whether they overlap or not, and no pair loop.
            return _union_of_boxes(boxes, self.dim), 0.0  # type: ignore[arg-type]
        total = sum(float(getattr(p, "volume")) for p in self.parts)
        pairs = list(itertools.combinations(range(len(self.parts)), 2))
        exact = [_pair_intersection(self.parts[i], self.parts[j]) for i, j in pairs]
        if all(v == 0.0 for v in exact):
            return total, self._parts_error()
        if len(self.parts) == 2 and exact[0] is not None:
            return total - exact[0], self._parts_error()
        # Integrate the excess cover (count - 1 where several parts hold x)
        # over the box that holds every pairwise overlap.
        overlaps = [_box_overlap([_bounds(self.parts[i]), _bounds(self.parts[j])], self.dim)
                    for i, j in pairs]
        found = [o for o in overlaps if o is not None]
        lo = np.min([o[0] for o in found], axis=0)
        hi = np.max([o[1] for o in found], axis=0)

        def excess(points: FloatArray) -> FloatArray:
            count = sum(_member(p, points).astype(np.int64) for p in self.parts)
            return np.maximum(count - 1, 0).astype(float)

        overlap, error = _qmc(excess, lo, hi, seed=1, dim=self.dim)
        return total - overlap, math.hypot(error, self._parts_error())


#: Cells of the union-of-boxes grid counted at once (int32: 16 MiB).
UNION_GRID_CELLS = 1 << 22


def _union_of_boxes(boxes: Sequence[tuple[FloatArray, FloatArray]], dim: int = 3) -> float:
    """Exact volume (area for dim 2) of a union of axis boxes, in polynomial time.

    The boxes' distinct edges cut each axis into intervals, and so space into
    at most ``(2 n - 1) ** dim`` cells, each inside a box or outside them all.
    Each box adds one to the cells it covers through a difference array
    (``2 ** dim`` corner updates, summed back with ``cumsum`` along each
    axis); the covered cells' volumes add up to the union's. Slabs of cells
    along the first axis are counted a block at a time, so memory stays
    within :data:`UNION_GRID_CELLS` cells whatever ``n``.

    Raises
    ------
    MemoryLimitError
        Where one slab of cells alone exceeds :data:`UNION_GRID_CELLS`.
    """
    lo = np.array([b[0][:dim] for b in boxes], dtype=np.float64).reshape(-1, dim)
    hi = np.array([b[1][:dim] for b in boxes], dtype=np.float64).reshape(-1, dim)
    keep = (hi > lo).all(axis=1)
    lo, hi = lo[keep], hi[keep]
    if lo.shape[0] == 0:
        return 0.0
    edges = [np.unique(np.concatenate([lo[:, k], hi[:, k]])) for k in range(dim)]
    widths = [np.diff(e) for e in edges]
    first = np.stack([np.searchsorted(edges[k], lo[:, k]) for k in range(dim)], axis=1)
    last = np.stack([np.searchsorted(edges[k], hi[:, k]) for k in range(dim)], axis=1)
    across = [w.size for w in widths[1:]]
    slab_cells = math.prod(c + 1 for c in across)
    if slab_cells > UNION_GRID_CELLS:
        raise MemoryLimitError(
            f"the exact volume of a union of {lo.shape[0]} boxes needs {slab_cells} grid cells "
            f"a slab, more than {UNION_GRID_CELLS}")
    block = max(1, UNION_GRID_CELLS // slab_cells - 1)
    # Cross-section areas of the cells across the first axis, (across...) float64.
    section = np.ones(())
    for w in widths[1:]:
        section = np.multiply.outer(section, w)
    volume = 0.0
    for start in range(0, widths[0].size, block):
        stop = min(start + block, widths[0].size)
        a = np.clip(first[:, 0], start, stop) - start
        b = np.clip(last[:, 0], start, stop) - start
        live = np.flatnonzero(b > a)
        if live.size == 0:
            continue
        count = np.zeros((stop - start + 1, *(c + 1 for c in across)), dtype=np.int32)
        ends = [np.stack([a[live], b[live]])] + [np.stack([first[live, k], last[live, k]])
                                                 for k in range(1, dim)]
        for corner in itertools.product((0, 1), repeat=dim):
            index = tuple(ends[k][corner[k]] for k in range(dim))
            np.add.at(count, index, (-1) ** sum(corner))
        for k in range(dim):
            np.cumsum(count, axis=k, out=count)
        covered = count[(slice(0, stop - start), *(slice(0, c) for c in across))] > 0
        # Per slab, the covered cross-section times the slab's width.
        areas = (covered * section).reshape(stop - start, -1).sum(axis=1)
        volume += float(areas @ widths[0][start:stop])
    return volume


@dataclass(frozen=True, eq=False, repr=False)
class Intersection(_Combination):
    """Points in every one of the domains.

    Parameters
    ----------
    *parts : Domain
        Two or more domains whose bounding boxes overlap; nested
        intersections are flattened.
    """

    parts: tuple[object, ...]
    kind = "intersection"
    symbol = "&"

    def __init__(self, *parts: object) -> None:
        flat: list[object] = []
        for part in parts:
            flat.extend(part.parts if isinstance(part, Intersection) else (part,))
        object.__setattr__(self, "parts", _check_parts("intersection", tuple(flat), 2))
        self._offer_capabilities()
        if _box_overlap([_bounds(p) for p in self.parts], self.dim) is None:
            raise DomainError(f"the intersection {self!r} is empty: the domains' bounds do not overlap")

    @property
    def bounds(self) -> tuple[FloatArray, FloatArray]:
        overlap = _box_overlap([_bounds(p) for p in self.parts], self.dim)
        assert overlap is not None  # checked on construction
        return overlap

    @property
    def convex(self) -> bool:
        """An intersection of convex parts is convex (see ConvexityDomain)."""
        return all(is_convex(p) for p in self.parts)

    def contains(self, points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, dtype=np.float64)
        inside = _member(self.parts[0], points)
        for part in self.parts[1:]:
            inside &= _member(part, points)
        return inside

    def _signed_distance(self, points: np.ndarray) -> np.ndarray:
        return np.max([np.asarray(getattr(p, "signed_distance")(points)) for p in self.parts],
                      axis=0)

    def _intervals(self, origins: np.ndarray, direction: np.ndarray, pad: float = 0.0):
        parts = [getattr(p, "intervals")(origins, direction, pad) for p in self.parts]
        count = len(parts)
        return combine_intervals(parts, lambda cover: cover.sum(axis=1) == count)

    def _inner_intervals(self, origins: np.ndarray, direction: np.ndarray, pad: float):
        # Inside every part by more than pad: inside the intersection by more.
        parts = [getattr(p, "inner_intervals")(origins, direction, pad) for p in self.parts]
        count = len(parts)
        return combine_intervals(parts, lambda cover: cover.sum(axis=1) == count)

    def _compute_volume(self) -> tuple[float, float]:
        boxes = [_exact_box(p) for p in self.parts]
        if all(b is not None for b in boxes):
            lo, hi = self.bounds
            return _measure(lo, hi, self.dim), 0.0
        # One part inside all the others: its volume.
        for k, part in enumerate(self.parts):
            if all(_inside(part, other) for j, other in enumerate(self.parts) if j != k):
                return float(getattr(part, "volume")), float(getattr(part, "volume")) * _rel_error(part)
        if len(self.parts) == 2:
            exact = _pair_intersection(*self.parts)
            if exact is not None:
                return exact, self._parts_error()
        lo, hi = self.bounds
        return _qmc(lambda p: self.contains(p).astype(float), lo, hi, seed=2, dim=self.dim)


@dataclass(frozen=True, eq=False, repr=False)
class Difference(_Combination):
    """Points of the first domain not strictly inside any of the others.

    Parameters
    ----------
    base : Domain
        The minuend.
    *others : Domain
        One or more subtrahends; their boundaries stay in the difference
        (the difference is closed).
    """

    parts: tuple[object, ...]
    kind = "difference"
    symbol = "-"

    def __init__(self, base: object, *others: object) -> None:
        object.__setattr__(self, "parts", _check_parts("difference", (base, *others), 2))
        self._offer_capabilities()

    @property
    def bounds(self) -> tuple[FloatArray, FloatArray]:
        return _bounds(self.parts[0])

    def contains(self, points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, dtype=np.float64)
        inside = _member(self.parts[0], points)
        for part in self.parts[1:]:
            inside &= ~_strictly_inside(part, points)
        shared, away = self._shared_boundary(points)
        inside[shared] = ~np.isfinite(away) | (away <= 0.0)
        return inside

    def _signed_distance(self, points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, dtype=np.float64)
        base_distance = np.asarray(getattr(self.parts[0], "signed_distance")(points), dtype=float)
        distance = base_distance
        for part in self.parts[1:]:
            distance = np.maximum(distance, -np.asarray(getattr(part, "signed_distance")(points)))
        shared, away = self._shared_boundary(points, base_distance)
        distance[shared] = np.where(np.isfinite(away), away, distance[shared])
        return distance

    def _shared_boundary(self, points: FloatArray, base_distance: FloatArray | None = None
                         ) -> tuple[NDArray[np.intp], FloatArray]:
        """Points on the boundaries of the minuend and of a subtrahend at once, decided.

        There ``max(d_base, -d_part)`` is 0 whether or not the difference is
        near: a face the two share (a box less a box flush with its side)
        holds none of the body, while the rim where a pocket opens belongs to
        it. The difference is closed as a solid is (the closure of the base's
        interior less the subtrahends): such a point belongs to it where a
        probe a short step away, in one of the 26 (8 in the plane) directions,
        lies inside the base and outside every subtrahend. Probes at growing
        steps give the others a distance: the step below the first that finds
        the difference (at least the smallest step, so beyond a fill's
        tolerance), or the largest step tried.

        Returns the indices of such points and, for each, 0.0 where it
        belongs, else that distance (length unit). ``base_distance``, the
        minuend's signed distance of ``points`` where the caller has it, is
        not computed again.
        """
        base = self.parts[0]
        empty = (np.empty(0, np.intp), np.empty(0))
        parts = [p for p in self.parts[1:] if isinstance(p, DistanceDomain)]
        if not isinstance(base, DistanceDomain) or not parts or len(points) == 0:
            return empty
        lo, hi = _bounds(base)
        extent = float(np.max(hi - lo))
        on = _SHARED_BOUNDARY * extent
        if base_distance is None:
            base_distance = np.asarray(base.signed_distance(points), dtype=float)
        shared = np.flatnonzero(np.abs(base_distance) <= on)
        if shared.size:
            near = points[shared]
            both = np.zeros(len(shared), dtype=bool)
            for part in parts:
                both |= np.abs(np.asarray(part.signed_distance(near), float)) <= on
            shared = shared[both]
        if shared.size == 0:
            return empty
        directions = _PROBE_DIRECTIONS[domain_dim(self)]
        away = np.full(len(shared), np.inf)
        found = np.zeros(len(shared), dtype=bool)
        previous = 0.0
        for step in _PROBE_STEPS * extent:
            probes = (points[shared][:, None, :] + step * directions[None, :, :]).reshape(-1, 3)
            hit = np.asarray(base.signed_distance(probes), float) < 0.0
            for part in parts:
                hit &= np.asarray(part.signed_distance(probes), float) > 0.0
            hit = hit.reshape(len(shared), -1).any(axis=1) & ~found
            away[hit] = previous
            found |= hit
            previous = step
        away[~found] = previous
        return shared, away

    def _intervals(self, origins: np.ndarray, direction: np.ndarray, pad: float = 0.0):
        # The minuend grown by pad, less the subtrahends' interiors shrunk by
        # pad: a subtrahend's surface belongs to the difference, so a row
        # lying in it (a lattice plane on a box's face) keeps its points.
        parts = [getattr(self.parts[0], "intervals")(origins, direction, pad)]
        parts += [_removed(p, origins, direction, pad) for p in self.parts[1:]]
        return combine_intervals(parts, _outside_subtrahends)

    def _inner_intervals(self, origins: np.ndarray, direction: np.ndarray, pad: float):
        # Inside the minuend by more than pad and beyond every subtrahend by more.
        parts = [getattr(self.parts[0], "inner_intervals")(origins, direction, pad)]
        parts += [getattr(p, "intervals")(origins, direction, pad) for p in self.parts[1:]]
        return combine_intervals(parts, _outside_subtrahends)

    def _compute_volume(self) -> tuple[float, float]:
        base = self.parts[0]
        volume = float(getattr(base, "volume"))
        others = self.parts[1:]
        if len(others) == 1:
            exact = _pair_intersection(base, others[0])
            if exact is not None:
                return volume - exact, self._parts_error()
        removed = [_pair_intersection(base, o) for o in others]
        pairwise = [_pair_intersection(a, b) for a, b in itertools.combinations(others, 2)]
        if all(r is not None for r in removed) and all(p == 0.0 for p in pairwise):
            return volume - sum(removed), self._parts_error()  # type: ignore[arg-type]
        lo, hi = _bounds(base)
        estimate, error = _qmc(lambda p: self.contains(p).astype(float), lo, hi, seed=3,
                               dim=self.dim)
        return estimate, math.hypot(error, self._parts_error())


def _removed(part: object, origins: np.ndarray, direction: np.ndarray, pad: float):
    """The stretches a difference may take away for the subtrahend ``part``.

    Its interior shrunk by ``pad`` where it gives one (InteriorRowDomain);
    else its closed stretches, which lose the rows lying in its surface.
    """
    if isinstance(part, InteriorRowDomain):
        return part.inner_intervals(origins, direction, pad)
    return getattr(part, "intervals")(origins, direction, 0.0)


def _outside_subtrahends(cover: NDArray[np.int64]) -> NDArray[np.bool_]:
    """In the minuend (part 0) and in no subtrahend: the sweep's closed ends stay."""
    return (cover[:, 0] > 0) & (cover[:, 1:].sum(axis=1) == 0)


def union(*domains: object) -> Union:
    """The union of two or more domains (see :class:`Union`)."""
    return Union(*domains)


def intersection(*domains: object) -> Intersection:
    """The intersection of two or more domains (see :class:`Intersection`)."""
    return Intersection(*domains)


def difference(base: object, *others: object) -> Difference:
    """``base`` less the ``others`` (see :class:`Difference`)."""
    return Difference(base, *others)
