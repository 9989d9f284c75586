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

import re
from dataclasses import replace
from typing import Any

import numpy as np

from ..errors import InputError, validate_positive
from ..particles import ParticleSet, concat

__all__ = ["bodies", "hydrostatic", "with_fields"]

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def bodies(**named: ParticleSet) -> ParticleSet:
    """Join one-body sets into one set with a ``type`` column and named bodies.

    Parameters
    ----------
    **named : ParticleSet
        ``name=set`` pairs (``fluid=``, ``wall=``, ``solid=``, any name); the
        k-th gets type k. Each keeps its own masses (per-body mass rules:
        each body's consistent mass is its own volume over its own count).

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
    values = value(positions) if callable(value) else value
    array = np.broadcast_to(np.asarray(values, dtype=np.float64),
                            (len(positions), width) if width > 1 else (len(positions),))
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
        Specific internal energy (length^2/time^2), or ``f(positions) -> (n,)``.
    body : str, optional
        Only this body's particles change (others keep their values, 0 where
        the column is new).
    """
    mask = _body_mask(ps, body)
    changed: dict[str, np.ndarray] = {}
    for name, value, width in (("velocity", velocity, 3), ("internal_energy", internal_energy, 1)):
        if value is None:
            continue
        column = np.array(ps.columns[name]) if name in ps.columns else np.zeros(
            (len(ps), width) if width > 1 else len(ps))
        column[mask] = _field(name, value, ps.positions[mask], width)
        changed[name] = column
    return ps.with_columns(**changed)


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
    """
    c0, g, gamma = (validate_positive(k, v) for k, v in (("c0", c0), ("g", g), ("gamma", gamma)))
    if axis not in (0, 1, 2):
        raise InputError(f"axis must be 0, 1 or 2, got {axis!r}")
    mask = _body_mask(ps, body)
    base = np.asarray(ps.density)[mask]
    reference = validate_positive("rho0", rho0) if rho0 is not None else base
    height = float(surface) - ps.positions[mask, axis]
    pressure = np.asarray(reference) * g * height
    stiffness = np.asarray(reference) * c0**2 / gamma
    ratio = 1.0 + pressure / stiffness
    if (ratio <= 0).any():
        raise InputError(f"the fluid reaches above surface={surface!r} far enough for a "
                         "negative Tait density; raise surface or c0")
    rho = np.array(ps.density, dtype=np.float64)
    rho[mask] = reference * ratio ** (1.0 / gamma)
    column = np.array(ps.columns["pressure"]) if "pressure" in ps.columns else np.zeros(len(ps))
    column[mask] = pressure
    return ps.with_columns(rho=rho, volume=np.asarray(ps.masses) / rho, pressure=column)

