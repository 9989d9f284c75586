"""Domains grown by a wall: the two ways of making a :class:`~.protocol.Grown`.

Walls (:func:`ase_sph.walls`) fill the shell between a domain and the
domain grown by the wall's thickness. A domain that knows how it grows
offers :class:`~.protocol.GrowableDomain`; these are the rules the shipped
shapes share, and what walls do for any other domain:

- :func:`grown_box`: an axis box grown face by face, square-edged, its open
  faces left where they are (:class:`~ase_sph.domains.Box`,
  :class:`~ase_sph.domains.Rectangle`, and any
  :class:`~ase_sph.domains.AxisBoxDomain`).
- :func:`grown_offset`: the points within the thickness of the domain, by
  its signed distance less the thickness (a sphere, a disc, any
  :class:`~ase_sph.domains.DistanceDomain`), with the shell's volume where
  the caller knows it exactly.
- :func:`checked_open_sides`: the open sides asked for, refused by name
  unless the domain has them.

Glossary
--------
side
    A face a wall may leave open: ``'-x'`` ... ``'+z'`` for a box (``'-x'``
    ... ``'+y'`` in the plane), ``'-axis'`` and ``'+axis'`` for a cylinder.
shell
    The region between the domain and its grown self, where walls go.

Lengths in any consistent unit; volumes in that unit cubed (areas for
``dim = 2``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import DomainError, InputError, validate_positive
from ._geometry import box_distance, points_array
from .protocol import AxisBoxDomain, GrowableDomain, Grown, distance_reach, vector3

__all__ = ["BOX_SIDES", "box_sides", "checked_open_sides", "checked_thickness", "grown_box",
           "grown_offset"]

#: The faces of an axis box, as open sides name them.
BOX_SIDES = ("-x", "+x", "-y", "+y", "-z", "+z")


def box_sides(dim: int) -> tuple[str, ...]:
    """The sides of an axis box of ``dim`` dimensions (x and y only in the plane)."""
    return BOX_SIDES[:4] if dim == 2 else BOX_SIDES


def checked_open_sides(domain: object, open_sides: object) -> tuple[str, ...]:
    """``open_sides`` (a name or several) as a tuple, each a side ``domain`` has.

    A :class:`~.protocol.GrowableDomain` names its sides; any other axis
    box has a box's; other domains have none.

    Raises
    ------
    InputError
        Naming the sides the domain does not have, and those it has.
    """
    sides = (open_sides,) if isinstance(open_sides, str) else tuple(open_sides)  # type: ignore[arg-type]
    known = (tuple(domain.wall_sides) if isinstance(domain, GrowableDomain)
             else box_sides(getattr(domain, "dim", 3)) if isinstance(domain, AxisBoxDomain)
             else ())
    bad = [side for side in sides if side not in known]
    if bad:
        kinds = f"one of {', '.join(known)}" if known else "none for this domain"
        raise InputError(f"open_sides {bad} are not sides of {type(domain).__name__} ({kinds})")
    return sides


def checked_thickness(thickness: float) -> float:
    """``thickness`` as given, once checked to be a positive finite length.

    The value is not converted: a float64 stays one, so that the sums it
    enters round as they always have.

    Raises
    ------
    InputError
        Naming the value.
    """
    validate_positive("thickness", thickness)
    return thickness


def _readonly(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


def grown_box(lo: Any, hi: Any, dim: int, thickness: float, open_sides: tuple[str, ...]) -> Grown:
    """The axis box ``lo <= x <= hi`` grown by ``thickness`` at every face not open.

    Parameters
    ----------
    lo, hi : (3,) float
        The box's corners (length unit); for ``dim = 2`` a rectangle of the
        plane z = 0, whose grown corners have z = 0.
    dim : int
        3, or 2 for a rectangle (only x and y grow; distances in the plane).
    thickness : float
        The wall's thickness (length unit).
    open_sides : tuple of str
        Faces left where they are (see :func:`box_sides`).

    Returns
    -------
    Grown
        The grown box's exact signed distance, its corners and the exact
        volume (area) between the two boxes.

    Raises
    ------
    InputError
        For a thickness that is not a positive finite length.
    DomainError
        If the grown box's corners or volume overflow.
    """
    thickness = checked_thickness(thickness)
    lo, hi = (np.asarray(v, dtype=np.float64) for v in (lo, hi))
    grow_lo = np.array([0.0 if f"-{a}" in open_sides else thickness for a in "xyz"])
    grow_hi = np.array([0.0 if f"+{a}" in open_sides else thickness for a in "xyz"])
    outer_lo, outer_hi = vector3("lo", lo - grow_lo), vector3("hi", hi + grow_hi)
    if dim == 2:
        outer_lo = _readonly(np.array([outer_lo[0], outer_lo[1], 0.0]))
        outer_hi = _readonly(np.array([outer_hi[0], outer_hi[1], 0.0]))
    with np.errstate(over="ignore"):
        outer_volume = float(np.prod((outer_hi - outer_lo)[:dim]))
    if not math.isfinite(outer_volume):
        raise DomainError(f"a box with lo={outer_lo.tolist()}, hi={outer_hi.tolist()} has no "
                          f"finite volume ({outer_volume!r})")

    def signed_distance(points: np.ndarray) -> np.ndarray:
        return box_distance(points_array(points), outer_lo, outer_hi, dim)

    return Grown(signed_distance, outer_lo, outer_hi,
                 outer_volume - float(np.prod((hi - lo)[:dim])))


def grown_offset(domain: Any, thickness: float, shell_volume: float | None = None) -> Grown:
    """The points within ``thickness`` of ``domain``: its signed distance less the thickness.

    Parameters
    ----------
    domain : DistanceDomain
        The domain; its bounds grow by ``thickness`` (in x and y only for
        ``dim = 2``).
    thickness : float
        The wall's thickness (length unit).
    shell_volume : float, optional
        The exact volume between the domain and the offset, where the caller
        knows it (a sphere's, a disc's).

    Raises
    ------
    InputError
        For a thickness that is not a positive finite length.
    DomainError
        Where the domain's signed distance is clipped within the thickness
        (:func:`~.protocol.distance_reach`): beyond its band every point
        would seem to lie within the wall.
    """
    thickness = checked_thickness(thickness)
    reach = distance_reach(domain)
    if not reach > thickness:
        raise DomainError(
            f"a wall of thickness {thickness!r} around {domain!r} reaches beyond "
            f"{reach!r}, the band within which its signed distance is measured; "
            "give the domain a wider band or the wall a smaller thickness")
    lo, hi = (np.asarray(v, dtype=np.float64) for v in getattr(domain, "bounds"))

    def signed_distance(points: np.ndarray) -> np.ndarray:
        return np.asarray(domain.signed_distance(points)) - thickness

    grow = np.array([thickness, thickness, thickness if getattr(domain, "dim", 3) == 3 else 0.0])
    return Grown(signed_distance, lo - grow, hi + grow, shell_volume)

