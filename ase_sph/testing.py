"""A pytest plugin for tests of nets and particle sets: assertion helpers and fixtures.

Load it with ``pytest -p ase_sph.testing``, or with
``pytest_plugins = ["ase_sph.testing"]`` in a project's root ``conftest.py``.

Assertion helpers (usable without the plugin too); each raises
``AssertionError`` saying what was expected and what was found, and returns
what it measured when the check passes. Bad arguments (not a set, an order
no point group has) are no failed assertion: they raise ``InputError``.

- :func:`assert_space_group`: the space group of a net (spglib);
- :func:`assert_neighbour_shells`: the neighbour counts of a net's shells;
- :func:`assert_point_group`: the point group a finite set keeps;
- :func:`assert_mass_consistent`: ``n * m == rho * V`` for every body.

Fixtures: ``fcc``, ``hcp``, ``cubic`` and ``bcc``, the named nets at spacing
1.0 (a new ``ase.Atoms`` for each test).

The module imports nothing of ase_sph until a helper or fixture is used, so
that loading the plugin costs a pytest session nothing.
"""

from __future__ import annotations

from numbers import Integral
from typing import TYPE_CHECKING, Any, TypeGuard

import pytest

if TYPE_CHECKING:
    from ase import Atoms

    from .particles import ParticleSet
    from .sph.pointgroup import PointGroupReport
    from .lattice.shells import ShellTable
    from .lattice.symmetry import SymmetryReport

__all__ = [
    "assert_mass_consistent",
    "assert_neighbour_shells",
    "assert_point_group",
    "assert_space_group",
    "bcc",
    "cubic",
    "fcc",
    "hcp",
]

#: Spellings of the 32 crystallographic point groups that assert_point_group accepts.
POINT_GROUP_SYMBOLS = (
    "1", "-1", "2", "m", "2/m", "222", "mm2", "mmm", "4", "-4", "4/m", "422", "4mm",
    "-42m", "-4m2", "4/mmm", "3", "-3", "32", "3m", "-3m", "6", "-6", "6/m", "622", "6mm",
    "-62m", "-6m2", "6/mmm", "23", "m-3", "432", "-43m", "m-3m",
)


def _net_of(value: object, what: str) -> "Atoms":
    """A net given as ``Atoms``, a ``Net`` value or a particle set made from one."""
    from .errors import InputError
    from .lattice.nets import as_atoms
    from .particles import ParticleSet

    if isinstance(value, ParticleSet):
        net = value.net()
        if net is None:
            raise InputError(f"{what} needs a net; the particle set carries none")
        return net
    return as_atoms(value)


def _set_of(value: object, what: str) -> "ParticleSet":
    """``value`` if it is a particle set; else InputError naming the helper and the type."""
    from .errors import InputError
    from .particles import ParticleSet

    if not isinstance(value, ParticleSet):
        raise InputError(f"{what} takes a ParticleSet, got {type(value).__name__}; make one "
                         "with ase_sph.fill or ParticleSet.from_atoms")
    return value


def _whole(value: object) -> TypeGuard[Integral]:
    # numpy's integers are Integral; True is an int but no count or group number.
    return isinstance(value, Integral) and not isinstance(value, bool)


#: Every crystallographic point group is a subgroup of m-3m (order 48) or
#: 6/mmm (24), so by Lagrange its order divides 48; each divisor occurs.
MAX_POINT_GROUP_ORDER = 48


# --- space group -----------------------------------------------------------------


def assert_space_group(atoms: object, expected: int | str, *,
                       symprec: float = 1e-5) -> "SymmetryReport":
    """Assert that a net has the expected space group.

    Parameters
    ----------
    atoms : ase.Atoms, Net or ParticleSet
        A periodic net (a set: the net it was made from).
    expected : int or str
        Space-group number (``225``) or international symbol (``'Fm-3m'``;
        spaces and underscores are ignored).
    symprec : float
        spglib's tolerance relative to the nearest-neighbour distance.

    Returns
    -------
    SymmetryReport
        When the assertion holds.

    Raises
    ------
    AssertionError
        If the space group differs, naming both.
    InputError
        If ``expected`` is neither a number in 1..230 nor a known symbol.
    """
    from .errors import InputError
    from .lattice.symmetry import _known_symbols, _normalise, symmetry

    report = symmetry(_net_of(atoms, "assert_space_group"), symprec=symprec)
    if _whole(expected):
        if not 1 <= int(expected) <= 230:
            raise InputError(f"expected space-group number must be in 1..230, got {expected!r}")
        matches = report.number == expected
    elif isinstance(expected, str) and _normalise(expected) in _known_symbols():
        matches = _normalise(expected) == _normalise(report.international)
    else:
        raise InputError(
            f"expected must be a space-group number or international symbol (such as 225 or "
            f"'Fm-3m'), got {expected!r}"
        )
    if not matches:
        raise AssertionError(
            f"expected space group {expected!r}, found {report.international} "
            f"(No. {report.number}) at symprec {symprec:g}"
        )
    return report


# --- neighbour shells ----------------------------------------------------------------


def assert_neighbour_shells(
    atoms: object,
    counts: Any,
    *,
    n_shells: int | None = None,
    r_max: float | None = None,
) -> "ShellTable":
    """Assert the neighbour counts of a net's shells, nearest first.

    Parameters
    ----------
    atoms : ase.Atoms, Net or ParticleSet
        A periodic net (a set: the net it was made from).
    counts : (k,) or (e, k) array_like of int
        Particles at each shell distance: one row that every particle of the
        net must have, or one row per environment (see
        :class:`~ase_sph.lattice.shells.ShellTable`).
    n_shells : int, optional
        Shells to compare; default ``k``, the length of ``counts``.
    r_max : float, optional
        Compare every shell up to this distance (length unit) instead; the
        counts must then list them all.

    Returns
    -------
    ShellTable
        When the assertion holds.

    Raises
    ------
    AssertionError
        If the counts differ (or the number of shells does), naming both
        and the shell distances.
    InputError
        If ``counts`` is not one or two rows of whole numbers of at least 1
        (a shell holds at least one neighbour).
    """
    import numpy as np

    from .errors import InputError
    from .lattice.shells import neighbour_shells

    wanted = np.asarray(counts)
    if wanted.ndim not in (1, 2) or wanted.size == 0 or wanted.dtype.kind not in "iu" \
            or (wanted < 1).any():
        raise InputError(
            f"counts must be one row (or one row per environment) of whole numbers of at "
            f"least 1, got {counts!r}"
        )
    if n_shells is None and r_max is None:
        n_shells = int(wanted.shape[-1])
    table = neighbour_shells(_net_of(atoms, "assert_neighbour_shells"),
                             n_shells=n_shells, r_max=r_max)
    found = np.asarray(table.counts)
    rows = np.broadcast_to(wanted, (found.shape[0], wanted.shape[-1])) if wanted.ndim == 1 \
        else wanted
    if rows.shape != found.shape or not np.array_equal(rows, found):
        shown = found[0].tolist() if table.uniform else found.tolist()
        raise AssertionError(
            f"expected neighbour shells {wanted.tolist()}, found {shown} at distances "
            f"{', '.join(table.distance_labels())} ({table.lattice} net, nearest-neighbour "
            f"distance {table.nn_distance:.6g}"
            + ("" if table.uniform else f", {len(table.environments)} environments") + ")"
        )
    return table


# --- point group -----------------------------------------------------------------------


def _plain_symbol(symbol: str) -> str:
    return symbol.replace(" ", "")


def assert_point_group(
    ps: "ParticleSet",
    expected: "int | str | PointGroupReport",
    *,
    center: object = None,
    tol: float = 1e-6,
) -> "PointGroupReport":
    """Assert the point group a finite particle set keeps.

    See :func:`ase_sph.sph.pointgroup.point_group` for how it is found.

    Parameters
    ----------
    ps : ParticleSet
        A finite set made from a net.
    expected : int, str or PointGroupReport
        The group's order (``48``), its Hermann-Mauguin symbol (``'m-3m'``;
        ``-42m``/``-4m2`` and ``-62m``/``-6m2`` are told apart, as the report
        spells them), or a report whose symbol and order must both agree
        (such as :func:`ase_sph.sph.pointgroup.expected_point_group`'s).
    center : (3,) float, optional
        Centre of the operations; default as in ``point_group``.
    tol : float
        Distance within which an image meets a particle, relative to the
        spacing.

    Returns
    -------
    PointGroupReport
        When the assertion holds.

    Raises
    ------
    AssertionError
        If the group differs, naming both and the operations lost.
    InputError
        If ``ps`` is not a particle set, or ``expected`` is not the order of a
        point group (a divisor of 48), a point-group symbol or a report.
    """
    from .errors import InputError
    from .sph.pointgroup import PointGroupReport, point_group

    if _whole(expected) and not (int(expected) >= 1
                                 and MAX_POINT_GROUP_ORDER % int(expected) == 0):
        raise InputError(f"expected order {expected!r} is no point group's: the orders are "
                         f"the divisors of {MAX_POINT_GROUP_ORDER}")
    report = point_group(_set_of(ps, "assert_point_group"), center=center, tol=tol)
    if isinstance(expected, PointGroupReport):
        matches = (expected.symbol, expected.order) == (report.symbol, report.order)
        wanted = f"{expected.symbol} (order {expected.order})"
    elif _whole(expected):
        matches, wanted = report.order == expected, f"order {expected}"
    elif isinstance(expected, str) and _plain_symbol(expected) in POINT_GROUP_SYMBOLS:
        matches, wanted = _plain_symbol(expected) == report.symbol, repr(expected)
    else:
        raise InputError(
            f"expected must be a point group's order, its symbol (one of "
            f"{', '.join(POINT_GROUP_SYMBOLS)}) or a PointGroupReport, got {expected!r}"
        )
    if not matches:
        shown = ", ".join(report.lost_labels[:6]) + (", ..." if len(report.lost_labels) > 6
                                                     else "")
        raise AssertionError(
            f"expected point group {wanted}, found {report.symbol} (order {report.order}) "
            f"about {report.center.tolist()}, within the net's {report.net_symbol}"
            + (f"; lost {shown}" if report.lost_labels else "")
        )
    return report


# --- masses ----------------------------------------------------------------------------


def assert_mass_consistent(ps: "ParticleSet", *, rtol: float = 1e-12) -> None:
    """Assert that every body holds its material's mass: ``n * m == rho * V``.

    For each body of the set's provenance, the particles of that body (all
    of them for a one-body set, else those whose ``type`` is the body's)
    must weigh ``rho * V`` together, with rho the body's density and V its
    domain's exact volume (the sum of their masses where they differ).

    Parameters
    ----------
    ps : ParticleSet
        The set.
    rtol : float
        Relative tolerance of the comparison.

    Raises
    ------
    AssertionError
        Naming the body, both sides and their relative difference; also
        when the set records no bodies, or a body no density or volume.
    InputError
        If ``ps`` is not a particle set, or ``rtol`` is not a positive number.
    """
    import numpy as np

    from .errors import validate_positive
    from .particles import is_uniform

    ps = _set_of(ps, "assert_mass_consistent")
    rtol = validate_positive("rtol", rtol)
    bodies = ps.provenance.bodies
    if not bodies:
        raise AssertionError("expected a set that records its bodies; found no provenance")
    masses = np.asarray(ps.masses)
    types = ps.columns.get("type")
    if len(bodies) > 1 and types is None:
        raise AssertionError(
            f"expected a type column telling the set's {len(bodies)} bodies apart; found none"
        )
    for body in bodies:
        if body.density is None or body.domain_volume is None:
            raise AssertionError(
                f"body {body.name!r}: expected a density and a domain volume in its "
                f"provenance, found density={body.density!r}, volume={body.domain_volume!r}"
            )
        mine = masses if len(bodies) == 1 else masses[np.asarray(types) == body.type]
        n = int(mine.size)
        wanted = body.density * body.domain_volume
        if n and is_uniform(mine):
            total = n * float(mine[0])
            found = f"n * m = {n} * {float(mine[0]):.17g} = {total:.17g}"
        else:
            total = float(mine.sum())
            found = f"the masses of its {n} particles add up to {total:.17g}"
        difference = abs(total - wanted) / wanted
        if not difference <= rtol:
            raise AssertionError(
                f"body {body.name!r}: expected rho * V = {body.density:.17g} * "
                f"{body.domain_volume:.17g} = {wanted:.17g}; found {found} (relative "
                f"difference {difference:.3e}, rtol {rtol:g}; mass rule {body.mass_rule!r})"
            )


# --- fixtures --------------------------------------------------------------------------


def _named(name: str) -> "Atoms":
    from .lattice.nets import net

    return net(name, spacing=1.0)


@pytest.fixture
def fcc() -> "Atoms":
    """The fcc net at spacing 1.0 (conventional cube, 4 particles)."""
    return _named("fcc")


@pytest.fixture
def hcp() -> "Atoms":
    """The hcp net at spacing 1.0 (orthorhombic cell, 4 particles, ideal c/a)."""
    return _named("hcp")


@pytest.fixture
def cubic() -> "Atoms":
    """The simple cubic net at spacing 1.0 (1 particle)."""
    return _named("cubic")


@pytest.fixture
def bcc() -> "Atoms":
    """The bcc net at spacing 1.0 (conventional cube, 2 particles)."""
    return _named("bcc")
