"""The shapes ase_sph knows: Box, Sphere, Cylinder.

Each offers every capability of :mod:`ase_sph.domains.protocol`: row
intervals, an exact signed distance, convexity, its grown self for walls
and a description for files. Lengths in any consistent unit (SI in the
examples); volumes in that unit cubed.

A new shape is a class here (a frozen dataclass on :class:`_Shape`, with
``volume``, ``bounds``, ``contains``, ``_chords``, ``support``,
``signed_distance``, ``spec`` and, for walls with an exact volume,
``wall_sides`` and ``grown``) and a kind in :mod:`.spec`'s table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import DomainError, validate_positive
from ._geometry import (ball_chords, box_distance, capped_distance, chord_roots,
                        intervals_from_chord, points_array, slab)
from .csg import CSGOperators
from .growth import box_sides, checked_open_sides, checked_thickness, grown_box, grown_offset
from .protocol import Grown, vector3

__all__ = ["Box", "Cylinder", "Sphere"]


def _finite_volume(shape: str, volume: float, values: str) -> None:
    """Refuse a shape whose volume overflows or underflows float64."""
    if not (math.isfinite(volume) and volume > 0.0):
        raise DomainError(f"a {shape} with {values} has no finite, non-zero volume ({volume!r})")


def _float_power(base: float, exponent: int) -> float:
    # float ** int raises OverflowError; numpy gives inf, which is refused by name.
    with np.errstate(over="ignore", under="ignore"):
        return float(np.float64(base) ** exponent)


#: Kept under its old name for the modules that import it from here.
_vector = vector3


class _Shape(CSGOperators):
    """What every shape shares: the dimension, convexity and the interval capability."""

    dim = 3

    @property
    def convex(self) -> bool:
        """Every shape here is convex (see ConvexityDomain)."""
        return True

    def chord(self, points: np.ndarray, direction: np.ndarray, pad: float = 0.0):
        """Interval of t for which ``points + t * direction`` lies in the shape grown by ``pad``.

        Parameters
        ----------
        points : (n, 3) float64
            A point of each line (length unit).
        direction : (3,) float64
            The lines' common direction (any length).
        pad : float
            Growth of the shape (length unit); negative shrinks it.

        Returns
        -------
        t_lo, t_hi : (n,) float64
            The interval, in units of ``direction``; ``t_lo > t_hi`` where
            the line misses the shape.
        """
        return self._chords(np.asarray(points, float), np.asarray(direction, float), (pad,))[0]

    def _chords(self, points: np.ndarray, direction: np.ndarray, pads: tuple[float, ...]):
        """:meth:`chord` for several pads at once, the terms they share computed once.

        The chord of each pad is bit for bit the one :meth:`chord` gives.
        """
        raise NotImplementedError  # pragma: no cover - every shape has its own

    def intervals(self, origins: np.ndarray, direction: np.ndarray, pad: float = 0.0):
        """Inside stretch of each row ``origins[i] + t * direction`` (see RowDomain)."""
        return intervals_from_chord(*self.chord(np.asarray(origins, float),
                                                 np.asarray(direction, float), pad))

    def inner_intervals(self, origins: np.ndarray, direction: np.ndarray, pad: float):
        """Stretches of the rows inside the shape by more than ``pad >= 0`` (see
        InteriorRowDomain): its chords shrunk by ``pad``."""
        origins = np.asarray(origins, float)
        direction = np.asarray(direction, float)
        row, t_lo, t_hi = intervals_from_chord(*self.chord(origins, direction, -float(pad)))
        # A shape thinner than 2 pad has no interior left; the chord formulas
        # (a ball's radius - pad squared) do not say so. A convex shape's
        # shrunk chord has its midpoint in the shrunk shape.
        middle = origins[row] + (0.5 * (t_lo + t_hi))[:, None] * direction
        deep = np.asarray(getattr(self, "signed_distance")(middle)) < -float(pad)
        return row[deep], t_lo[deep], t_hi[deep]

    # --- the ChordDomain capability (domains.protocol): the fill's fast rows ---

    #: The signed distance is the exact distance to the boundary.
    signed_distance_is_exact = True

    def chords(self, origins: np.ndarray, direction: np.ndarray, pads: tuple[float, ...]):
        """:meth:`chord` for several pads at once: per pad, (t_lo, t_hi), (n,) float64 each."""
        return self._chords(origins, direction, pads)

    def distance_rounding(self, reach: float) -> float:
        """The formula's own rounding of the signed distance: none beyond the coordinates'."""
        return 0.0

    def chord_rounding(self, extent: float) -> float:
        """Error of a computed chord end beyond ``1e-13 * extent``: none for flat faces."""
        return 0.0


# Dot products of offsets are summed component by component, in a fixed
# order: einsum and matmul may sum in another order for another memory
# layout, and a point on the boundary must get the same answer whatever the
# layout (and long loops over one component beat (n, 3) broadcasts).


def _offsets(points: np.ndarray, center: np.ndarray) -> list[np.ndarray]:
    """The components of ``points - center``, as three (n,) arrays."""
    return [np.subtract(points[:, k], center[k]) for k in range(3)]


def _norm2(o: list[np.ndarray]) -> np.ndarray:
    """``o0*o0 + o1*o1 + o2*o2``, summed in that order."""
    total = o[0] * o[0]
    for k in (1, 2):
        total += o[k] * o[k]
    return total


def _along(o: list[np.ndarray], axis: np.ndarray) -> np.ndarray:
    """``o0*a0 + o1*a1 + o2*a2``, summed in that order."""
    total = o[0] * axis[0]
    for k in (1, 2):
        total += o[k] * axis[k]
    return total


@dataclass(frozen=True, eq=False)
class Box(_Shape):
    """Axis-aligned box ``lo <= x <= hi`` (closed: faces belong to the box).

    Parameters
    ----------
    lo, hi : (3,) float
        Opposite corners (length unit), ``hi > lo`` in every direction.
    """

    lo: np.ndarray
    hi: np.ndarray

    def __post_init__(self) -> None:
        lo, hi = _vector("lo", self.lo), _vector("hi", self.hi)
        if not (hi > lo).all():
            raise DomainError(
                f"a Box needs hi > lo in every direction, got lo={lo.tolist()}, hi={hi.tolist()}"
            )
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)
        with np.errstate(over="ignore"):
            _finite_volume("Box", float(np.prod(hi - lo)), f"lo={lo.tolist()}, hi={hi.tolist()}")

    @property
    def volume(self) -> float:
        return float(np.prod(self.hi - self.lo))

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.lo, self.hi

    def contains(self, points: np.ndarray) -> np.ndarray:
        points = points_array(points)
        return np.asarray(((points >= self.lo) & (points <= self.hi)).all(axis=1))

    def _chords(self, points: np.ndarray, direction: np.ndarray, pads: tuple[float, ...]):
        chords = []
        for pad in pads:
            t_lo, t_hi = np.full(len(points), -np.inf), np.full(len(points), np.inf)
            for k in range(3):
                a, b = slab(points[:, k], float(direction[k]), self.lo[k] - pad,
                             self.hi[k] + pad)
                t_lo, t_hi = np.maximum(t_lo, a), np.minimum(t_hi, b)
            chords.append((t_lo, t_hi))
        return chords

    def axis_box(self) -> tuple[np.ndarray, np.ndarray]:
        """The box itself: ``contains`` is exactly ``lo <= x <= hi``."""
        return self.lo, self.hi

    def support(self, normal: np.ndarray) -> float:
        """The largest ``dot(x, normal)`` over the box, ``normal`` a unit vector (length unit)."""
        normal = np.asarray(normal, dtype=np.float64)
        return float(np.maximum(self.lo * normal, self.hi * normal).sum())

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Exact distance to the box's surface, negative inside, (n,) float64."""
        return box_distance(points_array(points), self.lo, self.hi, 3)

    @property
    def wall_sides(self) -> tuple[str, ...]:
        """The faces a wall may leave open: ``'-x'``, ``'+x'``, ... ``'+z'`` (see GrowableDomain)."""
        return box_sides(3)

    def grown(self, thickness: float, open_sides: tuple[str, ...] = ()) -> Grown:
        """The box grown by ``thickness`` (length unit) at every face not in ``open_sides``.

        Square-edged; its signed distance and the shell's volume are exact
        (see GrowableDomain).
        """
        return grown_box(self.lo, self.hi, 3, thickness, checked_open_sides(self, open_sides))

    def spec(self) -> dict[str, Any]:
        return {"kind": "box", "lo": self.lo.tolist(), "hi": self.hi.tolist()}

    def __repr__(self) -> str:
        return f"Box(lo={self.lo.tolist()}, hi={self.hi.tolist()})"


@dataclass(frozen=True, eq=False)
class Sphere(_Shape):
    """Closed ball ``|x - center| <= radius``.

    Parameters
    ----------
    center : (3,) float
        Centre (length unit).
    radius : float
        Radius (length unit).
    """

    center: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vector("center", self.center))
        object.__setattr__(self, "radius", validate_positive("radius", self.radius))
        _finite_volume("Sphere", self.volume, f"radius={self.radius!r}")

    @property
    def volume(self) -> float:
        return 4.0 / 3.0 * math.pi * _float_power(self.radius, 3)

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.center - self.radius, self.center + self.radius

    def contains(self, points: np.ndarray) -> np.ndarray:
        return _norm2(_offsets(points_array(points), self.center)) <= self.radius**2

    def support(self, normal: np.ndarray) -> float:
        """The largest ``dot(x, normal)`` over the ball, ``normal`` a unit vector (length unit)."""
        return float(self.center @ np.asarray(normal, dtype=np.float64)) + self.radius

    def _chords(self, points: np.ndarray, direction: np.ndarray, pads: tuple[float, ...]):
        return ball_chords(points - self.center, direction,
                            tuple(self.radius + pad for pad in pads))

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Exact distance to the sphere, negative inside, (n,) float64."""
        # sqrt(|x - c|^2) - r, one component at a time.
        distance = _norm2(_offsets(points_array(points), self.center))
        np.sqrt(distance, out=distance)
        distance -= self.radius
        return distance

    def chord_rounding(self, extent: float) -> float:
        """Error of a computed chord end from the ball's quadratic: ``1e-13 extent**2 / radius``."""
        return 1e-13 * extent**2 / float(self.radius)

    @property
    def wall_sides(self) -> tuple[str, ...]:
        """None: a wall around a sphere is closed (see GrowableDomain)."""
        return ()

    def grown(self, thickness: float, open_sides: tuple[str, ...] = ()) -> Grown:
        """The points within ``thickness`` (length unit) of the ball: its signed distance less
        the thickness, and the spherical shell's exact volume (see GrowableDomain)."""
        thickness = checked_thickness(thickness)
        checked_open_sides(self, open_sides)
        shell = 4.0 / 3.0 * math.pi * ((self.radius + thickness) ** 3 - self.radius**3)
        return grown_offset(self, thickness, shell)

    def spec(self) -> dict[str, Any]:
        return {"kind": "sphere", "center": self.center.tolist(), "radius": self.radius}

    def __repr__(self) -> str:
        return f"Sphere(center={self.center.tolist()}, radius={self.radius!r})"


@dataclass(frozen=True, eq=False)
class Cylinder(_Shape):
    """Closed right circular cylinder of any orientation.

    Parameters
    ----------
    center : (3,) float
        Midpoint of the axis (length unit).
    axis : (3,) float
        Direction of the axis, any non-zero length (normalised here).
    radius : float
        Radius (length unit).
    length : float
        Length along the axis (length unit); the end faces lie at
        ``center +- axis * length / 2``.
    """

    center: np.ndarray
    axis: np.ndarray
    radius: float
    length: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vector("center", self.center))
        axis = _vector("axis", self.axis)
        largest = float(np.abs(axis).max())
        if largest == 0.0:
            raise DomainError(f"axis must be a non-zero vector, got {self.axis!r}")
        # Scaled first, so that the norm of a huge (or tiny) axis neither
        # overflows to inf nor underflows to 0.
        scaled = axis / largest
        unit = scaled / float(np.linalg.norm(scaled))
        unit.flags.writeable = False
        object.__setattr__(self, "axis", unit)
        object.__setattr__(self, "radius", validate_positive("radius", self.radius))
        object.__setattr__(self, "length", validate_positive("length", self.length))
        _finite_volume("Cylinder", self.volume, f"radius={self.radius!r}, length={self.length!r}")

    @property
    def volume(self) -> float:
        with np.errstate(over="ignore", under="ignore"):
            return float(math.pi * _float_power(self.radius, 2) * np.float64(self.length))

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        # The end discs' extent along x_k is radius * sqrt(1 - axis_k^2).
        half = 0.5 * self.length * np.abs(self.axis) + self.radius * np.sqrt(
            np.clip(1.0 - self.axis**2, 0.0, None)
        )
        return self.center - half, self.center + half

    def contains(self, points: np.ndarray) -> np.ndarray:
        offset = _offsets(points_array(points), self.center)
        along = _along(offset, self.axis)
        radial = _norm2(offset) - along * along
        return (np.abs(along) <= 0.5 * self.length) & (radial <= self.radius**2)

    def support(self, normal: np.ndarray) -> float:
        """The largest ``dot(x, normal)`` over the cylinder, ``normal`` a unit vector (length unit).

        An end disc's rim reaches ``radius * sqrt(1 - (axis . normal)^2)``
        beyond its centre, which lies ``length / 2 * |axis . normal|`` out.
        """
        normal = np.asarray(normal, dtype=np.float64)
        along = float(self.axis @ normal)
        return (float(self.center @ normal) + 0.5 * self.length * abs(along)
                + self.radius * math.sqrt(max(0.0, 1.0 - along * along)))

    def _chords(self, points: np.ndarray, direction: np.ndarray, pads: tuple[float, ...]):
        offset = points - self.center
        along = offset @ self.axis
        d_along = float(direction @ self.axis)
        # Radial part: components perpendicular to the axis, one at a time
        # (long contiguous loops rather than (n, 3) broadcasts).
        d = direction - d_along * self.axis
        a = float(d @ d)
        radii = tuple(self.radius + pad for pad in pads)
        if a == 0.0:
            radial = ball_chords(offset - along[:, None] * self.axis, d, radii)
        else:
            qq = np.zeros(len(along))
            b = np.zeros(len(along))
            for k in range(3):
                q_k = offset[:, k] - along * self.axis[k]
                qq += q_k * q_k
                b += q_k * d[k]
            radial = [chord_roots(b, qq, a, radius) for radius in radii]
        chords = []
        for pad, (r_lo, r_hi) in zip(pads, radial):
            a_lo, a_hi = slab(along, d_along, -0.5 * self.length - pad,
                               0.5 * self.length + pad)
            chords.append((np.maximum(a_lo, r_lo), np.minimum(a_hi, r_hi)))
        return chords

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Exact distance to the capped cylinder, negative inside, (n,) float64."""
        # One component at a time, in place.
        offset = _offsets(points_array(points), self.center)
        along = _along(offset, self.axis)
        radial = _norm2(offset)
        radial -= along * along
        np.maximum(radial, 0.0, out=radial)
        np.sqrt(radial, out=radial)
        radial -= self.radius
        np.abs(along, out=along)
        along -= 0.5 * self.length
        return capped_distance([radial, along])

    @property
    def wall_sides(self) -> tuple[str, ...]:
        """The end faces a wall may leave open: ``'-axis'``, ``'+axis'`` (see GrowableDomain)."""
        return ("-axis", "+axis")

    def grown(self, thickness: float, open_sides: tuple[str, ...] = ()) -> Grown:
        """The cylinder grown by ``thickness`` (length unit) in radius and at each end not in
        ``open_sides``: a cylinder, square-edged, with the shell's exact volume (see
        GrowableDomain). A pipe leaves both ends open."""
        thickness = checked_thickness(thickness)
        sides = checked_open_sides(self, open_sides)
        minus, plus = ("-axis" not in sides) * thickness, ("+axis" not in sides) * thickness
        outer = Cylinder(self.center + 0.5 * (plus - minus) * self.axis, self.axis,
                         self.radius + thickness, self.length + plus + minus)
        return Grown(outer.signed_distance, *outer.bounds, outer.volume - self.volume)

    def distance_rounding(self, reach: float) -> float:
        """Rounding of the radial distance, a difference of squares of lengths up to the half length."""
        return 1e-12 * (0.5 * float(self.length) + float(self.radius) + reach) ** 2 / float(self.radius)

    def chord_rounding(self, extent: float) -> float:
        """Error of a computed chord end from the side's quadratic: ``1e-13 extent**2 / radius``."""
        return 1e-13 * extent**2 / float(self.radius)

    def spec(self) -> dict[str, Any]:
        return {"kind": "cylinder", "center": self.center.tolist(), "axis": self.axis.tolist(),
                "radius": self.radius, "length": self.length}

    def __repr__(self) -> str:
        return (
            f"Cylinder(center={self.center.tolist()}, axis={self.axis.tolist()}, "
            f"radius={self.radius!r}, length={self.length!r})"
        )
