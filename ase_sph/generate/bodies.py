"""Whole cases: named bodies joined into one set, and initial fields.

``bodies(fluid=..., wall=...)`` joins one-body sets into one
:class:`~ase_sph.ParticleSet` with a ``type`` column (0, 1, ... in the order
given) and a body table in its provenance; ``with_fields`` sets velocity
and internal energy per body from constants or functions of position;
``hydrostatic`` gives a free-surface fluid the density of the Tait equation
under gravity.

Units: any consistent system (SI in the examples): velocities in
length/time, specific internal energy in length^2/time^2, g in
length/time^2, c0 in length/time.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from ..errors import InputError, validate_finite, validate_identifier, validate_positive
from ..particles import ParticleSet, concat

__all__ = ["MAX_DENSITY_CHANGE", "bodies", "hydrostatic", "with_fields"]


def bodies(**named: ParticleSet) -> ParticleSet:
    """Join one-body sets into one set with a ``type`` column and named bodies.

    Parameters
    ----------
    **named : ParticleSet
        ``name=set`` pairs (``fluid=``, ``wall=``, ``solid=``); the k-th gets
        type k. A name is a letter followed by letters, digits or ``_``
        (:data:`ase_sph.errors.IDENTIFIER`), so that every format writes it
        as it is. Each keeps its own masses (per-body mass rules: each
        body's consistent mass is its own volume over its own count).

    Returns
    -------
    ParticleSet

    Raises
    ------
    InputError
        For no bodies, a set that is not one body, or a bad name.
    """
    if not named:
        raise InputError("bodies() needs at least one name=set")
    parts = []
    for kind, (name, ps) in enumerate(named.items()):
        validate_identifier("a body name", name)
        if not isinstance(ps, ParticleSet):
            raise InputError(f"body {name!r} must be a ParticleSet, got {type(ps).__name__}")
        if len(ps.provenance.bodies) > 1:
            raise InputError(f"body {name!r} is already {len(ps.provenance.bodies)} bodies; "
                             "join single bodies")
        body = ps.provenance.single
        renamed = (replace(body, name=name, type=kind),) if body is not None else ()
        parts.append(ParticleSet._adopt(
            {**ps.columns, "type": np.full(len(ps), kind, dtype=np.int16)}, cell=ps.cell,
            provenance=type(ps.provenance)(renamed)))
    return concat(*parts)


def _body_mask(ps: ParticleSet, body: str | None) -> np.ndarray:
    if body is None:
        return np.ones(len(ps), dtype=bool)
    found = [b for b in ps.provenance.bodies if b.name == body]
    if not found:
        names = [b.name for b in ps.provenance.bodies]
        raise InputError(f"no body named {body!r}; the set has {names}")
    types = ps.columns.get("type")
    if types is None:
        return np.ones(len(ps), dtype=bool)
    return np.asarray(types) == found[0].type


def _field(name: str, value: Any, positions: np.ndarray, width: int) -> np.ndarray:
    """One field's values on ``positions`` (n, 3): a constant or ``f(positions)``, checked.

    A constant is one value, (width,) or (), or one per particle; a function
    gives one per particle. Any other shape is refused by name here, not by
    numpy's broadcasting.
    """
    one = (width,) if width > 1 else ()
    each = (len(positions), *one)
    values = value(positions) if callable(value) else value
    given = "f(positions)" if callable(value) else "the value"
    try:
        array = np.asarray(values)
    except (TypeError, ValueError):  # ragged lists
        array = np.asarray(values, dtype=object)
    # bool and str are no physical values; float() would take True and "1".
    if array.dtype.kind not in "iuf":
        shown = repr(values) if array.size <= 6 else f"an array of {array.dtype}"
        raise InputError(f"{name} must be numbers, got {shown}")
    allowed = [each] if callable(value) else [one, each]
    if array.shape not in allowed:
        shapes = " or ".join(str(shape) for shape in allowed)
        raise InputError(f"{name}: {given} has shape {array.shape}, expected {shapes}")
    array = np.broadcast_to(array.astype(np.float64), each)
    if not np.isfinite(array).all():
        raise InputError(f"{name} must give finite numbers")
    return array


def with_fields(ps: ParticleSet, *, velocity: Any = None, internal_energy: Any = None,
                body: str | None = None) -> ParticleSet:
    """Set initial fields, constants or functions of the (n, 3) positions, on one body or all.

    Parameters
    ----------
    ps : ParticleSet
    velocity : (3,) float or callable, optional
        Velocity (length/time), or ``f(positions) -> (n, 3)``.
    internal_energy : float or callable, optional
        Specific internal energy (length^2/time^2), at least 0, or
        ``f(positions) -> (n,)``.
    body : str, optional
        Only this body's particles change (others keep their values, 0 where
        the column is new).

    Returns
    -------
    ParticleSet
        A copy with the ``velocity`` (n, 3) and ``internal_energy`` (n,) columns set.

    Raises
    ------
    InputError
        For a value or function result of the wrong shape (a constant is
        (3,) or (), or one per particle of the body), for non-numbers,
        non-finite numbers or a negative internal energy, and for an
        unknown body.
    """
    mask = _body_mask(ps, body)
    changed: dict[str, np.ndarray] = {}
    for name, value, width in (("velocity", velocity, 3), ("internal_energy", internal_energy, 1)):
        if value is None:
            continue
        column = np.array(ps.columns[name]) if name in ps.columns else np.zeros(
            (len(ps), width) if width > 1 else len(ps))
        values = _field(name, value, ps.positions[mask], width)
        # A specific internal energy is kinetic energy of thermal motion per mass.
        if name == "internal_energy" and (values < 0).any():
            raise InputError(f"internal_energy must be at least 0 (length^2/time^2), got "
                             f"{float(values.min()):g}")
        column[mask] = values
        changed[name] = column
    return ps.with_columns(**changed)


#: The largest |rho / rho0 - 1| :func:`hydrostatic` makes. A column of height H
#: has rho / rho0 - 1 ~ g H / c0^2 = Ma^2 / 2 for the speed sqrt(2 g H) it
#: reaches when it falls: weakly compressible SPH picks c0 >= 10 u_max to keep
#: this near 1 %, and at 10 % (Ma ~ 0.45) the fluid is no longer weakly
#: compressible, so the start would not be the hydrostatic state of any such
#: solver: a c0 too small, or a surface far above or below the fluid.
MAX_DENSITY_CHANGE = 0.1


def hydrostatic(ps: ParticleSet, *, c0: float, surface: float, g: float = 9.81,
                gamma: float = 7.0, axis: int = 2, body: str | None = "fluid",
                rho0: float | None = None) -> ParticleSet:
    """The Tait-equation density of a fluid at rest under gravity.

    ``p(z) = rho0 g (surface - z)`` and ``p = B ((rho / rho0)^gamma - 1)``
    with ``B = rho0 c0^2 / gamma`` give
    ``rho(z) = rho0 (1 + p(z) / B)^(1 / gamma)``, as the dam breaks of
    DualSPHysics and PySPH start. Masses stay as they were (``rho0 V``);
    ``rho`` becomes rho(z), ``volume`` m / rho(z), and a ``pressure`` column
    holds p(z) (mass / (length time^2)).

    Parameters
    ----------
    ps : ParticleSet
    c0 : float
        Speed of sound of the weakly compressible fluid (length/time).
    surface : float
        Height of the free surface along ``axis`` (length unit).
    g : float
        Gravity (length/time^2), pointing to -axis.
    gamma : float
        Tait exponent (7 for water).
    axis : int
        0, 1 or 2: the vertical axis.
    body : str or None
        The fluid body's name; None for every particle of the set.
    rho0 : float, optional
        Reference density (default: the body's material density).

    Returns
    -------
    ParticleSet
        A copy with ``rho``, ``volume`` and ``pressure`` set on the body.

    Raises
    ------
    InputError
        For a non-positive c0, g, gamma or rho0, a non-finite surface, an
        axis other than 0, 1, 2, an unknown body, or parameters that make
        some ``|rho / rho0 - 1|`` exceed :data:`MAX_DENSITY_CHANGE` (c0 too
        small for the column's height, or the surface far from the fluid).
    """
    c0, g, gamma = (validate_positive(k, v) for k, v in (("c0", c0), ("g", g), ("gamma", gamma)))
    surface = validate_finite("surface", surface)
    # True == 1: a bool would pass for axis y.
    if isinstance(axis, bool) or axis not in (0, 1, 2):
        raise InputError(f"axis must be 0, 1 or 2, got {axis!r}")
    mask = _body_mask(ps, body)
    base = np.asarray(ps.density)[mask]
    reference = validate_positive("rho0", rho0) if rho0 is not None else base
    height = surface - ps.positions[mask, axis]
    pressure = np.asarray(reference) * g * height
    stiffness = np.asarray(reference) * c0**2 / gamma
    with np.errstate(over="ignore", invalid="ignore"):
        # NaN where the Tait base 1 + p / B is negative (far above the surface).
        factor = (1.0 + pressure / stiffness) ** (1.0 / gamma)
    change = np.where(np.isnan(factor), np.inf, np.abs(factor - 1.0))
    if change.size and not change.max() <= MAX_DENSITY_CHANGE:
        worst = int(np.argmax(change))
        depth = "below" if height[worst] > 0 else "above"
        raise InputError(
            f"c0={c0:g}, g={g:g}, gamma={gamma:g} and surface={surface:g} give rho / rho0 = "
            f"{factor[worst]:.6g} at {abs(height[worst]):.6g} {depth} the surface; a weakly "
            f"compressible start stays within {MAX_DENSITY_CHANGE:.0%} of rho0 (raise c0, "
            "or put the surface at the fluid's top)")
    rho = np.array(ps.density, dtype=np.float64)
    rho[mask] = reference * factor
    column = np.array(ps.columns["pressure"]) if "pressure" in ps.columns else np.zeros(len(ps))
    column[mask] = pressure
    return ps.with_columns(rho=rho, volume=np.asarray(ps.masses) / rho, pressure=column)

