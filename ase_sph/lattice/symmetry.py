"""Symmetry of nets, found by spglib.

This module and :mod:`ase_sph.sph.pointgroup` (the point group a filled set
keeps, from the net's space-group operations) are the ones that import
spglib.
"""

from __future__ import annotations

import contextlib
import functools
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Iterator, cast

import numpy as np
import spglib
from ase import Atoms

from ..errors import SymmetryError, validate_positive
from .nets import nearest_neighbour_distance, net_dim, validate_net

if TYPE_CHECKING:
    from spglib.spg import SpgCell, SpglibDataset

__all__ = ["SymmetryReport", "check_symmetry", "symmetry", "spglib_version"]

# Upper space-group number of each crystal system (International Tables).
_CRYSTAL_SYSTEMS = (
    (2, "triclinic"),
    (15, "monoclinic"),
    (74, "orthorhombic"),
    (142, "tetragonal"),
    (167, "trigonal"),
    (194, "hexagonal"),
    (230, "cubic"),
)


def spglib_version() -> str:
    """Return the version of the spglib in use."""
    return str(spglib.__version__)


# Upper layer-group number of each two-dimensional crystal system.
_LAYER_SYSTEMS = ((7, "oblique"), (48, "rectangular"), (64, "square"), (80, "hexagonal"))

#: Group numbers of each kind: space groups of a solid, layer groups of a plane.
_GROUP_COUNT = {"space": 230, "layer": 80}


def _crystal_system(number: int, group: str = "space") -> str:
    for upper, name in _LAYER_SYSTEMS if group == "layer" else _CRYSTAL_SYSTEMS:
        if number <= upper:
            return name
    raise SymmetryError(f"spglib returned {group}-group number {number}, "
                        f"outside 1..{_GROUP_COUNT[group]}")


@dataclass(frozen=True)
class SymmetryReport:
    """Space group of a net (layer group of a two-dimensional net), as spglib finds it.

    Attributes
    ----------
    number : int
        International space-group number, 1..230; for a two-dimensional
        net its layer-group number, 1..80 (spglib's layer groups: the
        plane group of the net with the mirror of its own plane).
    international : str
        Hermann-Mauguin symbol, e.g. ``'Fm-3m'`` (``'p6/mmm'`` for a layer).
    hall_number : int
        spglib's Hall number, 1..530 (0 for a layer group).
    crystal_system : str
        ``'cubic'``, ``'hexagonal'``, ...; for a layer ``'oblique'``,
        ``'rectangular'``, ``'square'`` or ``'hexagonal'``.
    n_operations : int
        Symmetry operations of the cell given (rotations with translations).
    pointgroup : str
        Point-group symbol.
    symprec : float
        Distance tolerance used, relative to the nearest-neighbour distance.
    group : str
        ``'space'`` for a three-dimensional net, ``'layer'`` for a plane.
    """

    number: int
    international: str
    hall_number: int
    crystal_system: str
    n_operations: int
    pointgroup: str
    symprec: float
    group: str = "space"

    def __str__(self) -> str:
        kind = "layer group " if self.group == "layer" else ""
        hall = f"Hall number {self.hall_number}, " if self.group == "space" else ""
        return (
            f"{self.international} ({kind}No. {self.number}), {self.crystal_system}, "
            f"point group {self.pointgroup}, {hall}"
            f"{self.n_operations} operations (symprec {self.symprec:g})"
        )

    def as_dict(self) -> dict:
        """Return the report as plain Python types, ready for JSON."""
        return {
            "number": self.number,
            "international": self.international,
            "hall_number": self.hall_number,
            "crystal_system": self.crystal_system,
            "n_operations": self.n_operations,
            "pointgroup": self.pointgroup,
            "symprec": self.symprec,
            "group": self.group,
        }


@contextlib.contextmanager
def spglib_errors(what: str | None = None) -> Iterator[None]:
    """Quiet spglib's deprecation warnings and turn its failures into SymmetryError.

    spglib 2.7-2.x reports failures through exceptions only when asked to
    (``OLD_ERROR_HANDLING = False``); older ones return None. Ask, and restore
    the caller's setting afterwards.
    """
    errors = getattr(spglib, "error", None)
    error_type = getattr(errors, "SpglibError", RuntimeError)
    old_handling = getattr(errors, "OLD_ERROR_HANDLING", None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        # old_handling is None whenever errors is; testing both narrows errors.
        if errors is not None and old_handling is not None:
            errors.OLD_ERROR_HANDLING = False
        try:
            yield
        except error_type as exc:
            found = "" if what is None else f" to find {what}"
            raise SymmetryError(f"spglib failed{found}: {exc}") from exc
        finally:
            if errors is not None and old_handling is not None:
                errors.OLD_ERROR_HANDLING = old_handling


def _dataset(net: Atoms, symprec: float) -> SpglibDataset:
    # spglib's internal tolerances are absolute: a millimetre net in metres
    # fails its space-group search. Symmetry does not depend on scale, so the
    # cell goes to spglib with a nearest-neighbour distance of 1.
    scale = nearest_neighbour_distance(net)
    cell = (
        np.asarray(net.cell[:], dtype=np.float64) / scale,
        net.get_scaled_positions(wrap=True),
        np.asarray(net.numbers, dtype=np.intc),
    )
    # spglib annotates the cell as nested Sequences, but documents and
    # accepts numpy arrays (it converts them itself); an ndarray is not a
    # Sequence to mypy, hence the cast.
    spg_cell = cast("SpgCell", cell)
    with spglib_errors():
        if net_dim(net) == 2:
            # A plane's symmetry is a layer group: z is the aperiodic direction.
            dataset = spglib.get_symmetry_layerdataset(spg_cell, aperiodic_dir=2, symprec=symprec)
        else:
            dataset = spglib.get_symmetry_dataset(spg_cell, symprec=symprec)
        if dataset is None:
            message = spglib.get_error_message() or "no space group found"
            raise SymmetryError(f"spglib failed: {message}")
    return dataset


def symmetry(net: Atoms, *, symprec: float = 1e-5) -> SymmetryReport:
    """Find the space group of a net with spglib.

    Parameters
    ----------
    net : ase.Atoms
        A periodic net. Species are taken from ``net.numbers``, so that a
        two-species cell is analysed as such. A two-dimensional net
        (``pbc = (True, True, False)``) gets its layer group.
    symprec : float
        Distance tolerance *relative to the nearest-neighbour distance*
        (spglib's ``symprec`` for the net scaled to a nearest-neighbour
        distance of 1), so that a net gets the same answer in metres and in
        millimetres.

    Returns
    -------
    SymmetryReport

    Raises
    ------
    InputError
        If ``symprec`` is not positive and finite.
    NetError
        If ``net`` is not a valid periodic net.
    SymmetryError
        If spglib fails; the message carries spglib's.

    Examples
    --------
    >>> import ase_sph
    >>> symmetry(ase_sph.net("hcp", spacing=1e-3)).international
    'P6_3/mmc'
    >>> report = symmetry(ase_sph.net("hexagonal", spacing=1e-3))
    >>> report.group, report.number, report.international
    ('layer', 80, 'p6/mmm')
    """
    validate_net(net)
    symprec = validate_positive("symprec", symprec)
    data = _dataset(net, symprec)
    group = "layer" if net_dim(net) == 2 else "space"
    return SymmetryReport(
        number=int(data.number),
        international=str(data.international),
        hall_number=int(data.hall_number) if group == "space" else 0,
        crystal_system=_crystal_system(int(data.number), group),
        n_operations=int(len(data.rotations)),
        pointgroup=str(data.pointgroup),
        symprec=symprec,
        group=group,
    )


def check_symmetry(
    net: Atoms, expected: int | str, *, symprec: float = 1e-5
) -> SymmetryReport:
    """Check that a net has the expected space group.

    Parameters
    ----------
    net : ase.Atoms
        A periodic net.
    expected : int or str
        Space-group number (``225``) or international symbol (``'Fm-3m'``;
        spaces and underscores are ignored, so ``'P6_3/mmc'`` and
        ``'P 63/m m c'`` are the same); for a two-dimensional net the
        layer-group number (``80``) or symbol (``'p6/mmm'``).
    symprec : float
        Distance tolerance relative to the nearest-neighbour distance, as in
        :func:`symmetry`.

    Returns
    -------
    SymmetryReport
        The report, when the check passes.

    Raises
    ------
    SymmetryError
        If the space group differs, saying what was expected and found.
    InputError
        If ``expected`` is neither a number in 1..230 nor a string.
    """
    report = symmetry(net, symprec=symprec)
    count = _GROUP_COUNT[report.group]
    if isinstance(expected, (int, np.integer)) and not isinstance(expected, bool):
        if not 1 <= int(expected) <= count:
            raise SymmetryError(
                f"expected {report.group}-group number must be in 1..{count}, got {expected!r}"
            )
        matches = report.number == int(expected)
    elif isinstance(expected, str) and expected.strip():
        if report.group == "space" and _normalise(expected) not in _known_symbols():
            raise SymmetryError(
                f"{expected!r} is not an international space-group symbol (such as 'Fm-3m', "
                "'P6_3/mmc', 'Im-3m' or 'Pm-3m')"
            )
        matches = _normalise(expected) == _normalise(report.international)
    else:
        raise SymmetryError(
            f"expected must be a space-group number or symbol, got {expected!r}"
        )
    if not matches:
        raise SymmetryError(
            f"expected {report.group} group {expected!r}, found {report.international} "
            f"(No. {report.number}) at symprec {report.symprec:g}"
        )
    return report


def _normalise(symbol: str) -> str:
    return symbol.replace(" ", "").replace("_", "").lower()


@functools.lru_cache(maxsize=1)
def _known_symbols() -> frozenset[str]:
    """Every short and full international symbol of spglib's 530 Hall settings, normalised."""
    symbols: set[str] = set()
    with warnings.catch_warnings():
        # spglib 2.5+ warns about its error-handling switch on every call.
        warnings.simplefilter("ignore", DeprecationWarning)
        kinds = [spglib.get_spacegroup_type(hall) for hall in range(1, 531)]
    for kind in kinds:
        if kind is not None:
            symbols.update(_normalise(getattr(kind, name)) for name in
                           ("international_short", "international_full", "international"))
    return frozenset(symbols)
