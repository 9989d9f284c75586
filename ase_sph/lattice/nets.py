"""Periodic nets of SPH particles, built with ASE's crystal builders.

A *net* is any periodic :class:`ase.Atoms` unit cell: its lattice points are
the particle positions. The named nets below are conveniences; every function
of ase_sph that takes a net accepts any periodic ``Atoms`` as well.

Lengths are in any consistent unit (SI metres in the examples).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Callable

import numpy as np
from ase import Atoms
from ase.build import bulk

from .translations import site_distances
from ..errors import InputError, NetError, validate_positive

__all__ = [
    "NetSpec",
    "bcc_net",
    "cubic_net",
    "fcc_net",
    "hcp_net",
    "hexagonal_net",
    "net",
    "net_dim",
    "net_name",
    "net_names",
    "net_spec",
    "read_net",
    "as_atoms",
    "nearest_neighbour_distance",
    "spacing_symbol",
    "square_net",
    "validate_net",
    "volume_per_particle",
]

#: ``Atoms.info`` key holding the registry name of a named net.
NET_KEY = "ase_sph_net"
#: ``Atoms.info`` key holding the spacing a named net was built with.
SPACING_KEY = "ase_sph_spacing"
#: ``Atoms.info`` key saying how a user's structure was sized.
NOTE_KEY = "ase_sph_note"

# ASE's placeholder element: a net is geometry, its particles carry no species.
_ELEMENT = "X"


def _quiet_overflow():
    # An absurd spacing overflows inside ASE; _label refuses it by name instead.
    return np.errstate(over="ignore", under="ignore", invalid="ignore")


def _label(atoms: Atoms, name: str, spacing: float) -> Atoms:
    _check_finite_cell(atoms, f"spacing {spacing!r}")
    atoms.info[NET_KEY] = name
    atoms.info[SPACING_KEY] = spacing
    return atoms


def fcc_net(*, h0: float) -> Atoms:
    """Face-centred cubic net: the source's *hexagonal compact* net.

    Parameters
    ----------
    h0 : float
        Nearest-neighbour distance (length unit). The conventional cubic
        cell has side ``a = sqrt(2) * h0`` and holds 4 particles, so each
        particle owns ``h0**3 / sqrt(2)``.

    Returns
    -------
    ase.Atoms
        Periodic conventional cell, 4 particles.

    Raises
    ------
    InputError
        If ``h0`` is not a positive finite number.
    """
    h0 = validate_positive("h0", h0)
    with _quiet_overflow():
        return _label(bulk(_ELEMENT, "fcc", a=math.sqrt(2.0) * h0, cubic=True), "fcc", h0)


def hcp_net(*, h0: float) -> Atoms:
    """Hexagonal close-packed net (ABAB stacking) with the ideal ``c/a``.

    Parameters
    ----------
    h0 : float
        Nearest-neighbour distance (length unit): ``a = h0`` and
        ``c = sqrt(8/3) * h0``, so that every particle has 12 neighbours at
        ``h0`` and owns ``h0**3 / sqrt(2)``, as in FCC.

    Returns
    -------
    ase.Atoms
        Periodic orthorhombic cell ``a x sqrt(3) a x c`` with 4 particles, so
        that the net can fill boxes.

    Raises
    ------
    InputError
        If ``h0`` is not a positive finite number.
    """
    h0 = validate_positive("h0", h0)
    with _quiet_overflow():
        atoms = bulk(_ELEMENT, "hcp", a=h0, c=math.sqrt(8.0 / 3.0) * h0, orthorhombic=True)
        return _label(atoms, "hcp", h0)


def cubic_net(*, c: float) -> Atoms:
    """Simple cubic net of side ``c``.

    Parameters
    ----------
    c : float
        Side of the elementary cube, equal to the nearest-neighbour distance
        (length unit); each particle owns ``c**3``.

    Returns
    -------
    ase.Atoms
        Periodic cubic cell with 1 particle.

    Raises
    ------
    InputError
        If ``c`` is not a positive finite number.
    """
    c = validate_positive("c", c)
    with _quiet_overflow():
        return _label(bulk(_ELEMENT, "sc", a=c), "cubic", c)


def bcc_net(*, h0: float) -> Atoms:
    """Body-centred cubic net.

    Parameters
    ----------
    h0 : float
        Nearest-neighbour distance (length unit): the conventional cube has
        side ``a = 2 * h0 / sqrt(3)`` and holds 2 particles.

    Returns
    -------
    ase.Atoms
        Periodic conventional cell, 2 particles.

    Raises
    ------
    InputError
        If ``h0`` is not a positive finite number.
    """
    h0 = validate_positive("h0", h0)
    with _quiet_overflow():
        atoms = bulk(_ELEMENT, "bcc", a=2.0 * h0 / math.sqrt(3.0), cubic=True)
        return _label(atoms, "bcc", h0)


#: ``pbc`` of a two-dimensional net: periodic in its plane (x, y), not along z.
PLANE_PBC = (True, True, False)


def _plane_net(cell: list[list[float]], positions: list[list[float]], name: str,
               spacing: float) -> Atoms:
    with _quiet_overflow():
        atoms = Atoms(_ELEMENT * len(positions), positions=positions, cell=cell, pbc=PLANE_PBC)
        return _label(atoms, name, spacing)


def hexagonal_net(*, h0: float) -> Atoms:
    """Two-dimensional hexagonal (triangular) net: the close packing of the plane.

    Parameters
    ----------
    h0 : float
        Nearest-neighbour distance (length unit). Every particle has 6
        neighbours at ``h0`` and owns the area ``sqrt(3) / 2 * h0**2``.

    Returns
    -------
    ase.Atoms
        Rectangular cell ``h0 x sqrt(3) h0`` in the plane z = 0 with 2
        particles, ``pbc = (True, True, False)``, so that the net fills
        rectangles. The third cell vector ``(0, 0, h0)`` only completes the
        cell: the net does not repeat along it.

    Raises
    ------
    InputError
        If ``h0`` is not a positive finite number.

    Examples
    --------
    >>> import ase_sph
    >>> plane = hexagonal_net(h0=1.0)
    >>> plane.pbc.tolist()
    [True, True, False]
    >>> ase_sph.neighbour_shells(plane, n_shells=4).counts[0].tolist()
    [6, 6, 6, 12]
    """
    h0 = validate_positive("h0", h0)
    with _quiet_overflow():
        width = math.sqrt(3.0) * h0
        return _plane_net([[h0, 0.0, 0.0], [0.0, width, 0.0], [0.0, 0.0, h0]],
                          [[0.0, 0.0, 0.0], [0.5 * h0, 0.5 * width, 0.0]], "hexagonal", h0)


def square_net(*, c: float) -> Atoms:
    """Two-dimensional square net of side ``c``.

    Parameters
    ----------
    c : float
        Side of the square, equal to the nearest-neighbour distance (length
        unit); each particle owns the area ``c**2``.

    Returns
    -------
    ase.Atoms
        Square cell in the plane z = 0 with 1 particle,
        ``pbc = (True, True, False)``.

    Raises
    ------
    InputError
        If ``c`` is not a positive finite number.
    """
    c = validate_positive("c", c)
    return _plane_net([[c, 0.0, 0.0], [0.0, c, 0.0], [0.0, 0.0, c]], [[0.0, 0.0, 0.0]],
                      "square", c)


@dataclass(frozen=True)
class NetSpec:
    """What the registry knows about a named net.

    Attributes
    ----------
    name : str
        Registry name.
    build : callable
        ``build(spacing) -> Atoms``, spacing the nearest-neighbour distance.
    symbol : str
        The spacing's symbol in the source text (``"h0"`` or ``"c"``).
    h_factor : float
        Default smoothing length over the nearest-neighbour distance.
    space_group : int
        International space-group number of the ideal net; for a
        two-dimensional net its layer-group number (1..80), the group
        spglib finds for a layer.
    description : str
        One line for listings.
    dim : int
        Space dimensions the net fills (2 or 3).
    """

    name: str
    build: Callable[[float], Atoms]
    symbol: str
    h_factor: float
    space_group: int
    description: str
    dim: int = 3


_NETS: dict[str, NetSpec] = {
    spec.name: spec
    for spec in (
        NetSpec("fcc", lambda s: fcc_net(h0=s), "h0", 1.0, 225,
                "face-centred cubic, the source's hexagonal compact net"),
        NetSpec("hcp", lambda s: hcp_net(h0=s), "h0", 1.0, 194,
                "hexagonal close packing, ABAB, ideal c/a"),
        NetSpec("cubic", lambda s: cubic_net(c=s), "c", 1.5, 221,
                "simple cubic of side c"),
        NetSpec("bcc", lambda s: bcc_net(h0=s), "h0", 1.2, 229,
                "body-centred cubic"),
        # Layer groups p6/mmm (80) and p4/mmm (61): a flat layer's plane
        # groups p6mm and p4mm with the mirror of its own plane.
        NetSpec("hexagonal", lambda s: hexagonal_net(h0=s), "h0", 1.0, 80,
                "two-dimensional hexagonal (triangular) net, the close packing of the plane",
                dim=2),
        NetSpec("square", lambda s: square_net(c=s), "c", 1.5, 61,
                "two-dimensional square net of side c", dim=2),
    )
}
_ALIASES = {"hexagonal-compact": "fcc", "sc": "cubic", "triangular": "hexagonal"}

#: Smoothing length over nearest-neighbour distance for a net not named here.
CUSTOM_H_FACTOR = 1.2


def net_names() -> tuple[str, ...]:
    """Return the registry names and aliases accepted by :func:`net`."""
    return tuple(_NETS) + tuple(_ALIASES)


def net_spec(name: str) -> NetSpec:
    """Return the registry entry of a named net (aliases accepted).

    Raises
    ------
    InputError
        If ``name`` is not a known net; the message lists the known names.
    """
    key = _ALIASES.get(name, name) if isinstance(name, str) else name
    try:
        return _NETS[key]
    except (KeyError, TypeError):
        known = ", ".join(repr(n) for n in net_names())
        raise InputError(f"unknown net {name!r}; known nets: {known}") from None


def net(name: str | Atoms, *, spacing: float | None = None) -> Atoms:
    """Build a named net, or size a user's structure.

    Parameters
    ----------
    name : str or ase.Atoms
        ``'fcc'`` (alias ``'hexagonal-compact'``), ``'hcp'``, ``'cubic'``
        (alias ``'sc'``) or ``'bcc'``; the two-dimensional ``'hexagonal'``
        (alias ``'triangular'``) or ``'square'``; or any periodic ``Atoms`` (a
        CIF read with ASE, say), used as the net.
    spacing : float
        Nearest-neighbour distance (length unit). Required for a named net.
        A structure is scaled uniformly (cell and positions) so that its
        nearest-neighbour distance is ``spacing``; without it the structure
        keeps its own size (Angstrom for most structure files) and says so
        in ``info`` and in every summary made from it.

    Returns
    -------
    ase.Atoms
        The periodic unit cell (a new object; the input is not changed).

    Raises
    ------
    InputError
        If the name is unknown, a named net has no spacing, or the spacing
        is not positive and finite.
    NetError
        If a structure is not a valid periodic net.

    Examples
    --------
    >>> import ase_sph
    >>> fcc = ase_sph.net("fcc", spacing=1e-3)      # the conventional cube, h0 = 1 mm
    >>> len(fcc), fcc.pbc.tolist()
    (4, [True, True, True])
    >>> round(ase_sph.lattice.nets.volume_per_particle(fcc) / 1e-9, 6)   # h0^3 / sqrt(2), in mm^3
    0.707107
    >>> from ase.build import bulk
    >>> ase_sph.lattice.nets.net_name(ase_sph.net(bulk("Cu", "fcc", a=3.6), spacing=1e-3))
    'fcc'
    """
    if isinstance(name, Atoms):
        return _sized_structure(name, spacing)
    spec = net_spec(name)
    return spec.build(validate_positive("spacing", spacing))


def _check_finite_cell(atoms: Atoms, given: str) -> None:
    """Refuse a net whose cell or volume per particle overflows or underflows."""
    cell = np.asarray(atoms.cell[:], dtype=np.float64)
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        volume = float(abs(np.linalg.det(cell))) / len(atoms)
    if not (np.isfinite(cell).all() and math.isfinite(volume) and volume > 0.0):
        raise InputError(
            f"{given} gives a net whose cell or volume per particle ({volume!r}) is not a "
            "positive finite number"
        )


def _sized_structure(atoms: Atoms, spacing: float | None) -> Atoms:
    structure = validate_net(atoms).copy()
    own = nearest_neighbour_distance(structure)
    if spacing is None:
        structure.info[NOTE_KEY] = f"structure at its own size (spacing {own:.6g})"
        return structure
    spacing = validate_positive("spacing", spacing)
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        structure.set_cell(np.asarray(structure.cell[:]) * (spacing / own), scale_atoms=True)
    _check_finite_cell(structure, f"spacing={spacing!r}")
    structure.info[NOTE_KEY] = f"structure scaled by {spacing / own:.6g} to spacing {spacing:.6g}"
    return structure


def as_atoms(value: object) -> Atoms:
    """A net given as ``Atoms`` or as a :class:`~ase_sph.particles.provenance.Net` value, as ``Atoms``."""
    to_atoms = getattr(value, "to_atoms", None)
    if not isinstance(value, Atoms) and callable(to_atoms) and hasattr(value, "basis"):
        value = to_atoms()
    return validate_net(value)


def validate_net(atoms: object) -> Atoms:
    """Check that ``atoms`` can serve as a periodic net and return it.

    A net is periodic in all three directions, or it is two-dimensional:
    ``pbc = (True, True, False)``, its first two cell vectors in the plane
    z = const, the third along z, and every particle in that plane.

    Raises
    ------
    NetError
        If ``atoms`` is not an ``ase.Atoms``, holds no particle, is neither
        periodic in all three directions nor a flat two-dimensional net, has
        a degenerate cell or non-finite positions.
    """
    if not isinstance(atoms, Atoms):
        raise NetError(f"a net must be an ase.Atoms, got {type(atoms).__name__}")
    if len(atoms) == 0:
        raise NetError("a net must hold at least one particle, got an empty Atoms")
    pbc = tuple(bool(p) for p in atoms.pbc)
    if pbc not in ((True, True, True), PLANE_PBC):
        raise NetError(
            "a net must be periodic in all three directions, or in x and y only for a "
            f"two-dimensional net, got pbc={list(pbc)}"
        )
    cell = np.asarray(atoms.cell[:], dtype=np.float64)
    if not np.isfinite(cell).all() or abs(np.linalg.det(cell)) <= 1e-12 * np.abs(cell).max() ** 3:
        raise NetError(f"a net needs a cell of non-zero volume, got cell {cell.tolist()}")
    if not np.isfinite(atoms.positions).all():
        raise NetError("a net's positions must be finite numbers")
    if pbc == PLANE_PBC:
        _check_flat(cell, np.asarray(atoms.positions, dtype=np.float64))
    return atoms


def _check_flat(cell: np.ndarray, positions: np.ndarray) -> None:
    """Refuse a two-dimensional net that does not lie in one plane z = const."""
    scale = float(np.abs(cell).max())
    off_plane = np.abs(cell[:2, 2]).max() > 1e-12 * scale or np.abs(cell[2, :2]).max() > 1e-12 * scale
    if off_plane:
        raise NetError(
            "a two-dimensional net (pbc (True, True, False)) needs its first two cell vectors "
            f"in the x-y plane and the third along z, got cell {cell.tolist()}"
        )
    heights = positions[:, 2]
    if np.ptp(heights) > 1e-12 * scale:
        raise NetError(
            "a two-dimensional net needs every particle in one plane z = const, got z from "
            f"{heights.min():.6g} to {heights.max():.6g}"
        )


def net_dim(atoms: Atoms) -> int:
    """Space dimensions of a net: 2 for ``pbc = (True, True, False)``, else 3."""
    return 2 if tuple(bool(p) for p in atoms.pbc) == PLANE_PBC else 3


def read_net(path: str | os.PathLike) -> Atoms:
    """Read a periodic structure file (any format ASE reads) to use as a net.

    Raises
    ------
    InputError
        If ASE cannot read the file; the message names it.
    NetError
        If the structure is not a valid periodic net.
    """
    import ase.io

    try:
        atoms = ase.io.read(os.fspath(path))
    except Exception as exc:  # ASE raises many types for unreadable files
        raise InputError(f"cannot read structure file {str(path)!r}: {exc}") from None
    return validate_net(atoms[-1] if isinstance(atoms, list) else atoms)


def net_name(atoms: Atoms) -> str:
    """Return the registry name of a named net, or ``'custom'``.

    The name is the geometry's, not a label's: the label that a builder
    leaves in ``atoms.info`` is tried first and counts only while the
    geometry fits it (spacing, volume per particle and every site's
    neighbour distances); otherwise a one-species cell is compared with
    each named net at its own nearest-neighbour distance. So ASE's own
    ``bulk("Cu", "fcc", cubic=True)`` is ``'fcc'`` (and gets fcc's h = h0),
    a rotated or repeated fcc net is still ``'fcc'``, an hcp cell labelled
    fcc is ``'hcp'``, and a perturbed cell or a two-species one (rock salt:
    its points form a cubic net, its species do not) is ``'custom'``.
    """
    name = atoms.info.get(NET_KEY)
    spacing = atoms.info.get(SPACING_KEY)
    labelled = isinstance(name, str) and name in _NETS and isinstance(spacing, float)
    one_species = len(set(np.asarray(atoms.numbers).tolist())) == 1
    if not (labelled or one_species):
        return "custom"
    own = nearest_neighbour_distance(atoms)
    if labelled and _fits(atoms, own, name, spacing):
        return name
    if not one_species:
        return "custom"
    dim = net_dim(atoms)
    for candidate, spec in _NETS.items():
        if spec.dim == dim and _fits(atoms, own, candidate, own):
            return candidate
    return "custom"


def _fits(atoms: Atoms, own: float, name: str, spacing: float) -> bool:
    """Whether ``atoms`` (nearest-neighbour distance ``own``) is the named net at ``spacing``.

    Up to rotation and repetition: spacing, volume per particle and every
    site's neighbour distances agree.
    """
    reference = _NETS[name].build(spacing)
    fits = math.isclose(own, spacing, rel_tol=1e-9) and math.isclose(
        volume_per_particle(atoms), volume_per_particle(reference), rel_tol=1e-9)
    return fits and _same_environments(atoms, reference, spacing)


# Far enough to tell the named nets apart (fcc and hcp first differ at
# sqrt(8/3) h0), clear of every one of their shells.
_FINGERPRINT_REACH = 2.2


def _same_environments(atoms: Atoms, reference: Atoms, spacing: float) -> bool:
    """Whether every particle of ``atoms`` sees the reference net's neighbours.

    Two scalars (spacing and volume per particle) cannot tell fcc from hcp;
    the sorted neighbour distances of every site can. The named nets have
    one environment, so each site is compared with the reference's first.
    """
    radius = _FINGERPRINT_REACH * spacing
    if net_dim(atoms) != net_dim(reference):
        return False
    wanted = site_distances(np.asarray(reference.cell[:]), reference.positions, radius,
                            reference.pbc)[0]
    for found in site_distances(np.asarray(atoms.cell[:]), atoms.positions, radius, atoms.pbc):
        if found.shape != wanted.shape or not np.allclose(found, wanted, rtol=1e-9, atol=0):
            return False
    return True


def spacing_symbol(atoms: Atoms) -> str:
    """Return the source's symbol for the spacing (``'h0'``, ``'c'`` or ``'d_nn'``)."""
    name = net_name(atoms)
    return _NETS[name].symbol if name in _NETS else "d_nn"


def nearest_neighbour_distance(atoms: Atoms) -> float:
    """Return the smallest distance between two particles of the net.

    Computed from the cell and basis by a lattice sum, not read from
    metadata.

    Parameters
    ----------
    atoms : ase.Atoms
        A periodic net.

    Returns
    -------
    float
        Nearest-neighbour distance (length unit of ``atoms``).

    Raises
    ------
    NetError
        If ``atoms`` is not a valid net.
    """
    validate_net(atoms)
    cell = np.asarray(atoms.cell[:], dtype=np.float64)
    # Each particle has images at every periodic cell vector, so the
    # shortest one bounds the nearest-neighbour distance from above.
    periodic = np.asarray(atoms.pbc, dtype=bool)
    radius = float(np.linalg.norm(cell[periodic], axis=1).min()) * (1.0 + 1e-9)
    distances = site_distances(cell, atoms.positions, radius, periodic)
    return float(min(d[0] for d in distances))


def volume_per_particle(atoms: Atoms) -> float:
    """Return the volume each particle owns: cell volume over particle count.

    For a two-dimensional net, the *area* each particle owns (cell area in
    the plane over particle count).

    Returns
    -------
    float
        Volume (length unit cubed); ``h0**3 / sqrt(2)`` for fcc and hcp,
        ``c**3`` for the cubic net. Area (length unit squared) for a
        two-dimensional net: ``sqrt(3) / 2 * h0**2`` for the hexagonal net,
        ``c**2`` for the square one.

    Raises
    ------
    NetError
        If ``atoms`` is not a valid net.
    """
    validate_net(atoms)
    return cell_measure(np.asarray(atoms.cell[:], dtype=np.float64), net_dim(atoms)) / len(atoms)


def cell_measure(cell: np.ndarray, dim: int) -> float:
    """Volume of a cell, or for ``dim = 2`` the area its first two vectors span."""
    if dim == 2:
        return float(abs(cell[0, 0] * cell[1, 1] - cell[0, 1] * cell[1, 0]))
    return float(abs(np.linalg.det(cell)))
