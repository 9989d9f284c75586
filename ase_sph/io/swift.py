"""SWIFT and GADGET-4 HDF5 initial conditions, in one layout both codes read.

What the codes' readers ask for (SWIFT ``src/single_io.c`` ``read_ic_single``
and ``src/common_io.c``; GADGET-4 ``src/io/snap_io.cc``
``read_header_fields`` and ``src/io/hdf5_util.cc`` ``my_H5Aread``;
swiftsimio ``metadata/objects.py`` and ``metadata/field/attr_reader.py``):

``/Header``
    ``NumPart_ThisFile`` (6 counts, the full 64-bit numbers: GADGET-4 stops
    unless it has exactly NTYPES = 6 entries, and takes the counts from it
    when ``NumFilesPerSnapshot`` is 1), ``NumPart_Total`` and
    ``NumPart_Total_HighWord`` (6 each, the low and high 32 bits: SWIFT
    adds ``HighWord << 32``), ``MassTable`` (6 zeros: every particle's mass
    is in ``Masses``), ``Time`` and ``Redshift`` (one-element arrays, 0;
    swiftsimio reads element ``[0]``), ``BoxSize``, ``NumFilesPerSnapshot``
    = 1, ``Flag_Entropy_ICs`` (6 zeros: ``InternalEnergy`` is an energy, not
    an entropy; SWIFT reads element 0) and ``Dimension`` = [3] ([2] for a
    two-dimensional set: SWIFT refuses ICs of another dimension). GADGET-4
    checks the size of every attribute it reads (6 for the tables, 1 for
    the rest) and stops at a mismatch.
``BoxSize``
    One number for a cubic box, as GADGET-4 writes and reads it (a 3-vector
    makes it stop). SWIFT also reads a 3-vector, for a box that is not
    cubic: written (by default) for a periodic cell that is not cubic, and
    refused with ``gadget4=True``. A finite set always gets a cube.
``/Units``
    ``Unit length in cgs (U_L)``, ``Unit mass in cgs (U_M)``, ``Unit time in
    cgs (U_t)``, ``Unit current in cgs (U_I)``, ``Unit temperature in cgs
    (U_T)``, each a one-element array (SWIFT converts the ICs from them;
    swiftsimio reads element ``[0]``). GADGET-4 reads no units from the
    file: set ``UnitLength_in_cm`` ... in its parameter file to these.
``/PartType<k>``
    ``Coordinates`` (n, 3) inside ``[0, BoxSize)``, ``Velocities`` (n, 3;
    zeros if the set has none), ``Masses``, ``SmoothingLength``,
    ``InternalEnergy`` (zeros if the set has none) and ``ParticleIDs``
    (>= 1: the ``ids`` column, else 1..n): the fields SWIFT's hydro schemes
    read as compulsory (``src/hydro/*/hydro_io.h``); ``Density`` (optional
    there) holds ``rho``. GADGET-4 reads the same names (``Masses`` because
    ``MassTable`` is 0). Every dataset carries swiftsimio's unit attributes
    (``U_L exponent`` ... ``U_T exponent``, ``a-scale exponent``, ...), so
    that ``swiftsimio.load`` gives arrays with units.

Positions: a periodic set is shifted by its cell's lower corner (the fill
box's, when known) into ``[0, L)``; a finite set by its lower bounds less a
margin of ``2 max(h)`` (the cubic spline's support), in a cube that holds it
with that margin on every side (SWIFT needs every particle inside the box
even when it is not periodic). The shift is recorded (``sph_swift_shift``)
and ase_sph's reader adds it back; where ``x - shift + shift`` would not
give ``x`` back to the last bit, the exact positions are kept as well
(``ase_sph_positions``), and they win unless ``Coordinates`` was edited.
Neither code takes the periodicity from the file: set SWIFT's
``InitialConditions:periodic`` (and GADGET-4's ``PERIODIC``) yourself.

Smoothing lengths are ase_sph's ``h`` as they are (support ``2 h`` for the
cubic spline). SWIFT's ``h`` is the support over its ``kernel_gamma``
(1.825742 for the cubic spline) and GADGET-4's ``SmoothingLength`` is the
support itself; both codes iterate ``h`` from the density before the first
step, so the file's value is a starting guess for them.

Bodies: every particle is in ``PartType0`` (gas) unless ``part_types=``
names a part type for a body type. SWIFT's boundary particles (built with
``--with-forcing=boundary-particles``) are those with ID at most
``BoundaryParticles:boundary_particle_max_id``; ``boundary_types=`` gives
the particles of those body types the lowest IDs and records the largest
(``sph_swift_boundary_particle_max_id``) for the parameter file. GADGET-4
has no boundary-particle convention.

Everything else a set holds travels with it: ``volume``, ``type``,
``normal``, ``site``, ``cell_index`` and user columns as ``ase_sph_<name>``
datasets beside SWIFT's (the codes skip what they do not know), the rows'
order as ``ase_sph_index`` when part types reorder them, and ase_sph's
metadata as attributes of the root group.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

import numpy as np

from ..particles.metadata import CELL_KEY, COLUMNS_KEY, COUNT_KEY, SWIFT_BOUNDARY_KEY, SWIFT_SHIFT_KEY
from ..domains.protocol import AxisBoxDomain
from ..errors import FormatError, InputError, validate_positive
from ..particles import ParticleSet
from ..particles.schema import COLUMNS, REQUIRED
from ._columns import build_set, check_count, checked_metadata, column_layout, file_metadata
from .registry import FORMATS

# The table's row: the extra a missing package is reported with.
_FORMAT = FORMATS["swift-ic"]

__all__ = ["NTYPES", "UNIT_SYSTEMS", "UnitSystem", "files", "read", "unit_system"]

#: Particle types in GADGET-4's header arrays (its NTYPES, and the length it checks).
NTYPES = 6
#: Named unit systems: the set's length, mass and time units in metres, kilograms, seconds.
UNIT_SYSTEMS: dict[str, dict[str, float]] = {
    "si": {"length": 1.0, "mass": 1.0, "time": 1.0},
    "cgs": {"length": 0.01, "mass": 0.001, "time": 1.0},
}
_UNIT_KEYS = ("length", "mass", "time", "current", "temperature")
#: The cubic spline's support in h: the margin around a finite set.
_MARGIN_IN_H = 2.0
#: SWIFT's names for the columns it reads, and the unit each column has.
_SWIFT_NAMES = {"positions": "Coordinates", "velocity": "Velocities", "masses": "Masses",
                "h": "SmoothingLength", "internal_energy": "InternalEnergy",
                "ids": "ParticleIDs", "rho": "Density"}
_EXTRA = "ase_sph_"
_INDEX, _EXACT = _EXTRA + "index", _EXTRA + "positions"
_SHIFT_KEY, _BOUNDARY_KEY = SWIFT_SHIFT_KEY, SWIFT_BOUNDARY_KEY
# U_L, U_M, U_t, U_I, U_T: the order of SWIFT's base units.
_BASE = {"length": "L", "mass": "M", "time": "t", "current": "I", "temperature": "T"}
_CGS_SYMBOL = {"L": "cm", "M": "g", "t": "s", "I": "A", "T": "K"}


# --- units ----------------------------------------------------------------

@dataclass(frozen=True)
class UnitSystem:
    """A unit system in CGS, as SWIFT's ``/Units`` and Phantom's header record it.

    Attributes
    ----------
    length_cm, mass_g, time_s : float
        The length unit in cm, the mass unit in g, the time unit in s.
    current_A, temperature_K : float
        The current unit in A and the temperature unit in K (1 unless given).
    """

    length_cm: float
    mass_g: float
    time_s: float
    current_A: float = 1.0
    temperature_K: float = 1.0


def unit_system(units: str | Mapping[str, float]) -> UnitSystem:
    """The units a set's numbers are in, in CGS.

    Parameters
    ----------
    units : str or mapping
        ``"si"`` (metre, kilogram, second), ``"cgs"``, or
        ``{"length": m, "mass": kg, "time": s}``: the units in metres,
        kilograms and seconds (``"current"`` in A and ``"temperature"`` in K
        may be added).

    Raises
    ------
    InputError
        For an unknown name, a missing or unknown key, or a value that is not
        a positive finite number.
    """
    if isinstance(units, str):
        if units not in UNIT_SYSTEMS:
            raise InputError(f"units must be one of {', '.join(UNIT_SYSTEMS)} or a mapping "
                             f"{{'length': m, 'mass': kg, 'time': s}}; got {units!r}")
        units = UNIT_SYSTEMS[units]
    if not isinstance(units, Mapping):
        raise InputError(f"units must be a name or a mapping, got {type(units).__name__}")
    unknown = sorted(set(units) - set(_UNIT_KEYS))
    missing = [key for key in _UNIT_KEYS[:3] if key not in units]
    if unknown or missing:
        raise InputError(f"units takes the keys {list(_UNIT_KEYS)} (the first three needed); "
                         f"got unknown {unknown}, missing {missing}")
    value = {key: validate_positive(f"units[{key!r}]", units.get(key, 1.0)) for key in _UNIT_KEYS}
    return UnitSystem(value["length"] * 100.0, value["mass"] * 1000.0, value["time"],
                      value["current"], value["temperature"])


def _exponents(unit: str) -> dict[str, float]:
    """Powers of the base units in a schema unit string (``'mass/length^3'``)."""
    powers = dict.fromkeys(_BASE.values(), 0.0)
    for sign, part in zip((1.0, -1.0), (unit.split("/", 1) + [""])[:2]):
        for factor in part.split("*"):
            base, _, power = factor.strip().partition("^")
            if base in _BASE:
                powers[_BASE[base]] += sign * float(power or 1)
    return powers


def _unit_attributes(unit: str, system: UnitSystem, description: str) -> dict[str, Any]:
    """swiftsimio's per-dataset attributes for a dataset in ``unit``."""
    powers = _exponents(unit)
    base = {"L": system.length_cm, "M": system.mass_g, "t": system.time_s,
            "I": system.current_A, "T": system.temperature_K}
    factor = math.prod(base[key] ** power for key, power in powers.items())
    expression = " ".join(f"{_CGS_SYMBOL[key]}^{power:g}"
                          for key, power in powers.items() if power) or "[ - ] "
    attributes: dict[str, Any] = {f"U_{key} exponent": np.array([power])
                                  for key, power in powers.items()}
    attributes.update({
        "a-scale exponent": np.array([0.0]), "h-scale exponent": np.array([0.0]),
        "Conversion factor to CGS (not including cosmological corrections)": np.array([factor]),
        "Conversion factor to physical CGS (including cosmological corrections)":
            np.array([factor]),
        "Expression for physical CGS units": expression,
        "Description": description, "Value stored as physical": np.array([1]),
        "Property can be converted to comoving": np.array([0]), "Is Compressed": False,
    })
    return attributes


# --- the box --------------------------------------------------------------

def _cell_lengths(ps: ParticleSet, codes: str = "SWIFT and GADGET-4") -> np.ndarray:
    """Edge lengths (3,) of the set's orthogonal, axis-aligned cell."""
    cell = np.asarray(ps.cell)
    lengths = np.diag(cell).copy()
    if (np.abs(cell - np.diag(lengths)).max() > 1e-12 * np.abs(cell).max()
            or (lengths <= 0).any()):
        raise InputError(f"{codes} periodic boxes are orthogonal and axis-aligned; this "
                         f"set's cell is {cell.tolist()}")
    return lengths


def _periodic_origin(ps: ParticleSet, lengths: np.ndarray) -> np.ndarray:
    """The cell's lower corner (3,): the fill box's, a whole number of cells, or the lowest."""
    positions = np.asarray(ps.positions)
    low, high = positions.min(axis=0), positions.max(axis=0)
    candidates = [np.floor(low / lengths) * lengths, low]
    if isinstance(ps.domain, AxisBoxDomain):
        candidates.insert(0, np.asarray(ps.domain.axis_box()[0], dtype=np.float64))
    corners = np.array(candidates)
    fits = (corners <= low) & (high < corners + lengths)
    if not fits.any(axis=0).all():
        axis = int(np.argmin(fits.any(axis=0)))
        raise InputError(f"this periodic set spans {high[axis] - low[axis]:.6g} along "
                         f"{'xyz'[axis]}, more than its cell ({lengths[axis]:.6g}); wrap the "
                         "positions into one cell first")
    return corners[np.argmax(fits, axis=0), np.arange(3)]


@dataclass(frozen=True)
class _Box:
    shift: np.ndarray    # (3,) subtracted from the positions
    lengths: np.ndarray  # (3,) edge lengths of the box
    periodic: bool

    @property
    def cubic(self) -> bool:
        return bool((self.lengths == self.lengths[0]).all())

    def box_size(self) -> np.float64 | np.ndarray:
        """``BoxSize``: one number for a cube, else the three lengths."""
        return np.float64(self.lengths[0]) if self.cubic else self.lengths.copy()


def _box(ps: ParticleSet, gadget4: bool) -> _Box:
    if ps.periodic:
        lengths = _cell_lengths(ps)
        box = _Box(_periodic_origin(ps, lengths), lengths, True)
        if gadget4 and not box.cubic:
            raise InputError("gadget4=True: GADGET-4 reads BoxSize as one number, a cubic "
                             f"box, but this set's cell has edges {lengths.tolist()}; write it "
                             "with gadget4=False for SWIFT, which reads three")
        return box
    positions = np.asarray(ps.positions)
    margin = _MARGIN_IN_H * float(np.max(ps.h))
    low, high = positions.min(axis=0), positions.max(axis=0)
    side = float(np.max(high - low)) + 2.0 * margin
    return _Box(low - margin, np.full(3, side), False)


def _coordinates(positions: np.ndarray, box: _Box) -> tuple[np.ndarray, bool]:
    """Positions less the shift, inside ``[0, L)``, and whether adding it back is exact."""
    coordinates = positions - box.shift
    if box.periodic:  # a rounding onto L (or below 0) wraps, as the codes would
        coordinates = np.where(coordinates >= box.lengths, coordinates - box.lengths, coordinates)
        coordinates = np.where(coordinates < 0.0, coordinates + box.lengths, coordinates)
        # -tiny + L can round to L itself: such a particle is at 0, as SWIFT puts it.
        coordinates = np.where(coordinates >= box.lengths, 0.0, coordinates)
    return coordinates, bool(np.array_equal(coordinates + box.shift, positions))


# --- part types, boundary particles and ids -------------------------------

def _types(ps: ParticleSet) -> np.ndarray:
    column = ps.columns.get("type")
    return np.zeros(len(ps), dtype=np.int64) if column is None else np.asarray(column, np.int64)


def _checked_types(option: str, values: Iterable[object], present: np.ndarray) -> list[int]:
    """Body types an option names; each must be a whole number the set has."""
    types = []
    for value in values:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise InputError(f"{option} names body types (whole numbers), got {value!r}")
        types.append(int(value))
    absent = sorted(set(types) - set(present.tolist()))
    if absent:
        raise InputError(f"{option} names body types {absent} that this set does not have "
                         f"(its types: {sorted(set(present.tolist()))})")
    return types


def _part_numbers(types: np.ndarray, part_types: Mapping[int, int] | None,
                  max_part: int = NTYPES - 1) -> np.ndarray:
    """Each particle's part type (0 unless ``part_types`` names its body type)."""
    if part_types is None:
        return np.zeros(len(types), dtype=np.int64)
    if not isinstance(part_types, Mapping):
        raise InputError(f"part_types must be a mapping {{body type: part type}}, got "
                         f"{type(part_types).__name__}")
    keys = _checked_types("part_types", part_types, types)
    parts = [value for value in part_types.values()
             if not isinstance(value, bool) and isinstance(value, (int, np.integer))
             and 0 <= value <= max_part]
    if len(parts) != len(keys):
        raise InputError(f"part_types maps body types to part types 0..{max_part} (the "
                         f"{NTYPES} of GADGET-4's header), got {dict(part_types)!r}")
    table = np.zeros(int(types.max()) + 1, dtype=np.int64)
    table[keys] = parts
    return table[types]


def _ids(ps: ParticleSet, types: np.ndarray,
         boundary_types: Iterable[object]) -> tuple[np.ndarray, int]:
    """ParticleIDs, and the largest boundary particle's ID (0 for none)."""
    boundary = np.isin(types, _checked_types("boundary_types", boundary_types, types))
    ids = ps.columns.get("ids")
    if ids is None:
        # Boundary particles first, each group in row order.
        ids = np.empty(len(ps), dtype=np.int64)
        order = np.concatenate([np.flatnonzero(boundary), np.flatnonzero(~boundary)])
        ids[order] = np.arange(1, len(ps) + 1)
    ids = np.asarray(ids, dtype=np.int64)
    if not boundary.any():
        return ids, 0
    largest = int(ids[boundary].max())
    if (~boundary).any() and largest >= int(ids[~boundary].min()):
        raise InputError(
            "SWIFT takes the particles with ID <= boundary_particle_max_id as boundary "
            f"particles, but this set's ids put a non-boundary particle (ID "
            f"{int(ids[~boundary].min())}) below a boundary one (ID {largest}); drop the ids "
            "column (ps.without_columns('ids')) to let ase_sph number the boundary first"
        )
    return ids, largest


# --- writing --------------------------------------------------------------

def _unit_of(column: str) -> str:
    spec = COLUMNS.get(column)
    return "1" if spec is None else spec.unit


def _datasets(ps: ParticleSet, coordinates: np.ndarray, ids: np.ndarray,
              exact: bool) -> dict[str, tuple[np.ndarray, str, str]]:
    """``{dataset: (values, unit, description)}`` for every row of the set."""
    n = len(ps)
    columns = ps.columns
    data = {
        "Coordinates": (coordinates, "length", "Co-moving position of the particles"),
        "Velocities": (np.asarray(columns.get("velocity", np.zeros((n, 3)))),
                       "length/time", "Peculiar velocities of the particles"),
        "Masses": (np.asarray(ps.masses), "mass", "Masses of the particles"),
        "SmoothingLength": (np.asarray(ps.h), "length",
                            "Smoothing lengths (ase_sph's h: kernel support 2 h)"),
        "InternalEnergy": (np.asarray(columns.get("internal_energy", np.zeros(n))),
                           "length^2/time^2", "Specific internal energies of the particles"),
        "ParticleIDs": (ids.astype(np.uint64), "1", "Unique IDs of the particles"),
        "Density": (np.asarray(ps.density), "mass/length^3", "Material densities (ase_sph rho)"),
    }
    for name, values in columns.items():
        if name not in _SWIFT_NAMES:
            array = np.asarray(values)
            if array.dtype == np.bool_:
                array = array.astype(np.int8)  # HDF5 has no boolean type; sph_columns restores it
            data[_EXTRA + name] = (array, _unit_of(name), f"ase_sph column {name!r}")
    if not exact:
        data[_EXACT] = (np.asarray(ps.positions), "length",
                        "Exact positions (Coordinates + sph_swift_shift, to the last bit)")
    return data


def _header(counts: np.ndarray, box: _Box, dim: int = 3) -> dict[str, Any]:
    return {
        "NumPart_ThisFile": counts.astype(np.uint64),
        "NumPart_Total": (counts & 0xFFFFFFFF).astype(np.uint32),
        "NumPart_Total_HighWord": (counts >> 32).astype(np.uint32),
        "MassTable": np.zeros(NTYPES),
        "Time": np.array([0.0]),
        "Redshift": np.array([0.0]),
        "BoxSize": box.box_size(),
        "NumFilesPerSnapshot": np.int32(1),
        "Flag_Entropy_ICs": np.zeros(NTYPES, dtype=np.int32),
        # SWIFT refuses ICs whose Dimension is not the one it was built for.
        "Dimension": np.array([dim], dtype=np.int32),
    }


def _units_group(system: UnitSystem) -> dict[str, np.ndarray]:
    return {
        "Unit length in cgs (U_L)": np.array([system.length_cm]),
        "Unit mass in cgs (U_M)": np.array([system.mass_g]),
        "Unit time in cgs (U_t)": np.array([system.time_s]),
        "Unit current in cgs (U_I)": np.array([system.current_A]),
        "Unit temperature in cgs (U_T)": np.array([system.temperature_K]),
    }


def files(ps: ParticleSet, target: str | os.PathLike, *, units: str | Mapping[str, float] = "si",
          part_types: Mapping[int, int] | None = None, boundary_types: Iterable[int] = (),
          gadget4: bool = False) -> dict[Path, Callable[[str], None]]:
    """The one file this format writes: ``{target: write}``.

    Parameters
    ----------
    ps : ParticleSet
        The set; it must have particles.
    target : path-like
        The file. GADGET-4 reads ``<InitCondFile>.hdf5``: name it so.
    units : str or mapping
        The units the set's numbers are in (see :func:`unit_system`;
        default SI: metre, kilogram, second), written to ``/Units``.
    part_types : mapping of int to int, optional
        ``{body type: part type 0..5}``; body types not named go to
        ``PartType0`` (gas).
    boundary_types : iterable of int
        Body types whose particles are SWIFT's boundary particles: they get
        the lowest IDs (see the module's notes).
    gadget4 : bool
        Refuse what GADGET-4 cannot read: a periodic cell that is not cubic.

    Raises
    ------
    InputError
        For an empty set, a cell that is not orthogonal (or not cubic with
        ``gadget4=True``), bad units, part types or boundary types, or ids
        that put a boundary particle above another.
    """
    if len(ps) == 0:
        raise InputError("this set has no particles; SWIFT and GADGET-4 initial conditions "
                         "need at least one")
    h5py = _FORMAT.require("h5py", "writing swift-ic")
    system = unit_system(units)
    box = _box(ps, bool(gadget4))
    types = _types(ps)
    parts = _part_numbers(types, part_types)
    ids, boundary_max = _ids(ps, types, boundary_types)
    coordinates, exact = _coordinates(np.asarray(ps.positions), box)
    data = _datasets(ps, coordinates, ids, exact)
    order = np.argsort(parts, kind="stable")
    counts = np.bincount(parts, minlength=NTYPES).astype(np.int64)
    if not np.array_equal(order, np.arange(len(ps))):
        data[_INDEX] = (order.astype(np.int64), "1", "Row of each particle in the ase_sph set")
        data = {key: ((values[order], unit, text) if key != _INDEX else (values, unit, text))
                for key, (values, unit, text) in data.items()}
    root = {**file_metadata(ps), _SHIFT_KEY: box.shift, _BOUNDARY_KEY: np.int64(boundary_max)}

    def write(temporary: str) -> None:
        with h5py.File(temporary, "w") as handle:
            handle.attrs.update(root)
            handle.create_group("Header").attrs.update(_header(counts, box, ps.dim))
            handle.create_group("Units").attrs.update(_units_group(system))
            starts = np.concatenate([[0], np.cumsum(counts)])
            for part in np.flatnonzero(counts):
                group = handle.create_group(f"PartType{part}")
                rows = slice(int(starts[part]), int(starts[part + 1]))
                for key, (values, unit, text) in data.items():
                    dataset = group.create_dataset(key, data=np.ascontiguousarray(values[rows]))
                    dataset.attrs.update(_unit_attributes(unit, system, text))

    return {Path(target): write}


# --- reading --------------------------------------------------------------

def _text(value: Any, key: str, name: str) -> Any:
    if isinstance(value, bytes):
        try:
            return value.decode()
        except UnicodeDecodeError:
            raise FormatError(f"{name!r}: attribute {key} is not UTF-8 text") from None
    return value


def _counts(header, name: str) -> np.ndarray:
    counts = np.asarray(header.attrs.get("NumPart_ThisFile", []))
    if counts.ndim != 1 or counts.size not in (NTYPES, NTYPES + 1) or counts.dtype.kind not in "iu":
        raise FormatError(f"{name!r}: /Header NumPart_ThisFile must be {NTYPES} counts, got "
                          f"{counts.tolist()!r}")
    return counts.astype(np.int64)


def _group_data(group, h5py, count: int, name: str) -> dict[str, np.ndarray]:
    data = {}
    for key, item in group.items():
        if not isinstance(item, h5py.Dataset) or item.dtype.kind not in "biuf":
            raise FormatError(f"{name!r}: {group.name}/{key} must be a dataset of numbers")
        if item.shape[:1] != (count,):
            raise FormatError(f"{name!r}: {group.name}/{key} has shape {item.shape}, but "
                              f"/Header NumPart_ThisFile says {count} particles")
        data[key] = np.asarray(item)
    return data


def _file_contents(path, h5py, name: str) -> tuple[dict[str, Any], dict[str, np.ndarray], Any]:
    """Root metadata, every dataset (the part types joined in order) and ``BoxSize``."""
    with h5py.File(path, "r") as handle:
        if "Header" not in handle:
            hint = ("; it looks like PySPH output: read it with format='pysph-hdf5'"
                    if "particles" in handle and "solver_data" in handle else "")
            raise FormatError(f"{name!r}: no /Header group; not SWIFT or GADGET initial "
                              f"conditions{hint}")
        metadata = checked_metadata({k: _text(v, k, name) for k, v in handle.attrs.items()}, name)
        header = handle["Header"]
        counts = _counts(header, name)
        parts = []
        for part in np.flatnonzero(counts):
            key = f"PartType{part}"
            if key not in handle or not isinstance(handle[key], h5py.Group):
                raise FormatError(f"{name!r}: /Header counts {counts[part]} particles of type "
                                  f"{part}, but there is no group /{key}")
            parts.append(_group_data(handle[key], h5py, int(counts[part]), name))
        box_size = header.attrs.get("BoxSize")
    keys = set.intersection(*(set(p) for p in parts)) if parts else set()
    joined = {key: np.concatenate([p[key] for p in parts]) for key in sorted(keys)}
    return metadata, joined, box_size


def _dataset(data: Mapping[str, np.ndarray], key: str, name: str, width: int = 1) -> np.ndarray:
    if key not in data:
        raise FormatError(f"{name!r}: no {key} dataset in every part type")
    values = data[key]
    shape = (len(values),) if width == 1 else (len(values), width)
    if values.shape != shape:
        raise FormatError(f"{name!r}: {key} must have shape {shape}, got {values.shape}")
    return values


def _positions(data: Mapping[str, np.ndarray], metadata: Mapping[str, Any], box_size: Any,
               name: str) -> np.ndarray:
    """``Coordinates`` plus the shift; the exact copy where it agrees with them."""
    shift = np.asarray(metadata.get(_SHIFT_KEY, np.zeros(3)), dtype=np.float64)
    if shift.shape != (3,):
        raise FormatError(f"{name!r}: {_SHIFT_KEY} must be 3 numbers, got {shift.tolist()!r}")
    positions = _dataset(data, "Coordinates", name, 3).astype(np.float64) + shift
    if _EXACT not in data:
        return positions
    exact = _dataset(data, _EXACT, name, 3).astype(np.float64)
    lengths = np.broadcast_to(np.asarray(box_size, dtype=np.float64).reshape(-1), (3,))
    gap = exact - positions
    if metadata.get(CELL_KEY) is not None:  # a wrapped particle differs by a whole cell
        gap -= lengths * np.round(gap / lengths)
    tolerance = 16.0 * np.spacing(np.abs(shift) + lengths)
    agrees: np.ndarray = np.all(np.abs(gap) <= tolerance, axis=1)
    return np.where(agrees.reshape(-1, 1), exact, positions)


def _order(data: Mapping[str, np.ndarray], name: str) -> np.ndarray | None:
    """The rows' places in the set (``ase_sph_index``), checked to be a permutation."""
    if _INDEX not in data:
        return None
    index = _dataset(data, _INDEX, name).astype(np.int64)
    if not np.array_equal(np.sort(index), np.arange(len(index))):
        raise FormatError(f"{name!r}: {_INDEX} is not a permutation of the rows")
    order = np.empty_like(index)
    order[index] = np.arange(len(index))
    return order


def _layout(metadata: Mapping[str, Any], name: str) -> dict[str, int]:
    if COLUMNS_KEY in metadata:
        return column_layout(metadata, name)
    # Initial conditions from elsewhere: what SWIFT's fields hold.
    return {**{key: (3 if key == "positions" else 1) for key in REQUIRED},
            "velocity": 3, "internal_energy": 1, "ids": 1}


def _columns(data: Mapping[str, np.ndarray], layout: Mapping[str, int], name: str) -> dict:
    columns: dict[str, np.ndarray] = {}
    for column, width in layout.items():
        if column == "positions":
            continue
        key = _SWIFT_NAMES.get(column, _EXTRA + column)
        if column == "volume" and key not in data:
            continue  # m / rho
        columns[column] = _dataset(data, key, name, width)
    if "ids" in columns:
        ids = columns["ids"]
        if ids.dtype.kind == "u" and ids.size and ids.max() > np.iinfo(np.int64).max:
            raise FormatError(f"{name!r}: ParticleIDs above {np.iinfo(np.int64).max}")
        columns["ids"] = ids.astype(np.int64)
    return columns


def read(path: str | os.PathLike) -> ParticleSet:
    """Read initial conditions written by :func:`files` (or SWIFT-style ICs with ``Density``).

    Raises
    ------
    FormatError
        If the file is not HDF5, lacks ``/Header`` or a part type's group or
        dataset, holds datasets of the wrong length, fewer particles than
        ``sph_count`` says, a non-finite value or malformed metadata; names
        the file.
    """
    h5py = _FORMAT.require("h5py", "reading swift-ic")
    name = str(path)
    try:
        metadata, data, box_size = _file_contents(path, h5py, name)
    except OSError as exc:  # not HDF5, truncated, or a damaged chunk
        raise FormatError(f"cannot read {name!r} as HDF5: {exc}") from None
    if not data and int(metadata.get(COUNT_KEY, 0)):
        raise FormatError(f"{name!r}: holds no particles")
    order = _order(data, name)
    if order is not None:
        data = {key: values[order] for key, values in data.items()}
    columns = {"positions": _positions(data, metadata, box_size, name),
               **_columns(data, _layout(metadata, name), name)}
    check_count(metadata, len(columns["positions"]), name)
    return build_set(columns, metadata, name)
