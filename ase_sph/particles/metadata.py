"""The file-metadata contract: every ``sph_*`` key, and how its value is written and read.

A set's metadata travels with it in every file: extxyz header keys, HDF5
attributes, a CSV header field, a LAMMPS comment, ``Atoms.info``, a zarr
store's attributes. This module is its one owner: the key names (no other
module spells an ``sph_`` string), their encoding (numbers and one-line
JSON, see :func:`encode_json`) and the decoding of what a reader found.
Checking the *types* of values read from an edited file is the readers'
part (:func:`ase_sph.io._columns.checked_metadata`); they name the keys
from here.

========================= ===================================================
key                       value
========================= ===================================================
``sph_format``            layout version, int (:data:`METADATA_VERSION`)
``sph_provenance``        JSON ``{"bodies": [...]}`` (nets, domains, masses)
``sph_columns``           JSON ``{name: [dtype, width]}`` of every column
``sph_uniform``           JSON ``{name: value}`` of every uniform float column
``sph_cell``              (9,) float64, the periodic cell (length units), flat
``sph_dim``               2 or 3
``sph_count``             number of particles the file was written with
``sph_<column>``          an ``Atoms.arrays`` column (:func:`array_key`)
========================= ===================================================

Format 1 (ase_sph 0.1) wrote one body as flat keys (``sph_lattice``,
``sph_net_cell``, ...); :func:`decode_provenance` reads them still. The
formats' own keys (``sph_lammps_*``, ``sph_swift_*``, ...) are named here too.
"""

from __future__ import annotations

import base64
import json
from typing import Any, Mapping

import numpy as np

from ..errors import FormatError
from .provenance import Body, Net, Provenance
from .schema import dtypes, is_uniform, uniform

__all__ = [
    "CELL_KEY", "COLUMNS_KEY", "COUNT_KEY", "DIM_KEY", "FORMAT_KEY", "METADATA_VERSION",
    "PREFIX", "PROVENANCE_KEY", "UNIFORM_KEY",
    "array_key", "atoms_key", "column_of", "decode_cell", "decode_dim", "decode_json",
    "decode_kinds", "decode_provenance", "encode", "encode_json", "restore_uniform",
]

#: Version of the metadata layout that files carry (``sph_format``).
METADATA_VERSION = 2

#: What every key of the contract (and every column array of an Atoms) starts with.
PREFIX = "sph_"

FORMAT_KEY = PREFIX + "format"
PROVENANCE_KEY = PREFIX + "provenance"
COLUMNS_KEY = PREFIX + "columns"
UNIFORM_KEY = PREFIX + "uniform"
CELL_KEY = PREFIX + "cell"
DIM_KEY = PREFIX + "dim"
#: Number of particles a file was written with: tells a cut file from a smaller set.
COUNT_KEY = PREFIX + "count"

# Format 1: one body as flat keys.
LATTICE_KEY = PREFIX + "lattice"
NET_CELL_KEY = PREFIX + "net_cell"
NET_BASIS_KEY = PREFIX + "net_basis"
SPACING_KEY = PREFIX + "spacing"
DOMAIN_KEY = PREFIX + "domain"
DOMAIN_VOLUME_KEY = PREFIX + "domain_volume"
MASS_RULE_KEY = PREFIX + "mass_rule"
NOMINAL_MASS_KEY = PREFIX + "nominal_mass"
CONSISTENT_MASS_KEY = PREFIX + "consistent_mass"

# The formats' own keys.
#: extxyz: written at full precision by ase_sph (not rounded by ASE's writer).
DIGITS_KEY = PREFIX + "digits"
#: extxyz: a throw-away key that tests whether ASE's header parser keeps a value.
PROBE_KEY = PREFIX + "probe"
#: sph-csv: the header field that carries the metadata (base64 JSON follows).
CSV_FIELD = PREFIX + "metadata:"
#: sph-csv: the unit of every column.
UNITS_KEY = PREFIX + "units"
#: lammps-sph: the kernel whose support is the pair cut-off.
KERNEL_KEY = PREFIX + "kernel"
KERNEL_SUPPORT_KEY = PREFIX + "kernel_support"
LAMMPS_TYPES_KEY = PREFIX + "lammps_types"
LAMMPS_UNITS_KEY = PREFIX + "lammps_units"
LAMMPS_NUMBERS_KEY = PREFIX + "lammps_numbers"
#: phantom: itype of every body, and hfact.
PHANTOM_ITYPES_KEY = PREFIX + "phantom_itypes"
PHANTOM_HFACT_KEY = PREFIX + "phantom_hfact"
#: swift-ic: the shift that puts a set in the box, and the largest boundary id.
SWIFT_SHIFT_KEY = PREFIX + "swift_shift"
SWIFT_BOUNDARY_KEY = PREFIX + "swift_boundary_particle_max_id"
#: zarr store: layout, chunk size and the completion marker written last.
STORE_KEY = PREFIX + "store"
CHUNK_PARTICLES_KEY = PREFIX + "chunk_particles"
COMPLETE_KEY = PREFIX + "complete"

#: Columns that are ASE's own ``Atoms`` arrays rather than ``sph_<name>``.
_OWN = {"positions": "positions", "masses": "masses", "numbers": "numbers"}


def array_key(name: str) -> str:
    """The ``Atoms.arrays`` key of a column other than positions, masses and numbers."""
    return PREFIX + name


def atoms_key(name: str) -> str:
    """The ``Atoms.arrays`` key that holds column ``name`` (``numbers`` for the species)."""
    return _OWN.get(name, array_key(name))


def column_of(key: str) -> str | None:
    """The column an ``Atoms.arrays`` key ``sph_<name>`` holds, or None for another key."""
    return key[len(PREFIX):] if key.startswith(PREFIX) else None


# --- writing ----------------------------------------------------------------


def encode(columns: Mapping[str, np.ndarray], provenance: Provenance,
           cell: np.ndarray | None, dim: int | None) -> dict[str, Any]:
    """A set's metadata as ``sph_*`` keys holding numbers and JSON strings.

    Parameters
    ----------
    columns : mapping of str to array
        The set's columns (dtype and width of each go to ``sph_columns``;
        the value of each uniform float column to ``sph_uniform``, for
        formats that round).
    provenance : Provenance
        The bodies (``sph_provenance``).
    cell : (3, 3) float64 or None
        The periodic cell, length units (``sph_cell``, flat).
    dim : int or None
        2 or 3 (``sph_dim``; None is 3).
    """
    uniform_values = {
        name: float(array.flat[0])
        for name, array in columns.items()
        if array.dtype.kind == "f" and array.ndim == 1 and is_uniform(array)
    }
    info: dict[str, Any] = {
        FORMAT_KEY: METADATA_VERSION,
        PROVENANCE_KEY: encode_json(provenance.as_dict()),
        COLUMNS_KEY: encode_json(dtypes(columns)),
        UNIFORM_KEY: encode_json(uniform_values),
    }
    if cell is not None:
        info[CELL_KEY] = cell.reshape(-1)
    info[DIM_KEY] = int(dim or 3)
    return info


# --- reading ----------------------------------------------------------------


def decode_kinds(info: Mapping[str, Any], path: str) -> dict[str, list]:
    """``{name: [dtype, width]}`` from ``sph_columns`` (empty for files without it).

    Raises
    ------
    FormatError
        If it is not JSON of an object; names ``path``.
    """
    kinds = decode_json(info[COLUMNS_KEY], path) if COLUMNS_KEY in info else {}
    if not isinstance(kinds, dict):
        raise FormatError(f"{path!r}: {COLUMNS_KEY} must be a JSON object, got {kinds!r:.60}")
    return kinds


def lists_column(info: Mapping[str, Any], name: str) -> bool:
    """True when ``sph_columns`` is readable JSON that lists column ``name``."""
    text = info.get(COLUMNS_KEY)
    if not isinstance(text, str):
        return False
    # The reader decodes it again, and names the file if it is not JSON.
    try:
        kinds = decode_json(text, "metadata")
    except ValueError:
        return False
    return isinstance(kinds, dict) and name in kinds


def decode_cell(info: Mapping[str, Any]) -> np.ndarray | None:
    """The periodic cell, (3, 3) float64 in length units, or None."""
    cell = info.get(CELL_KEY)
    return None if cell is None else np.reshape(np.asarray(cell, dtype=float), (3, 3))


def decode_provenance(info: Mapping[str, Any], path: str) -> Provenance:
    """The bodies from ``sph_provenance``, or from format 1's flat keys.

    Raises
    ------
    FormatError
        If ``sph_provenance`` is malformed; names ``path``.
    """
    if PROVENANCE_KEY in info:
        try:
            return Provenance.from_dict(decode_json(str(info[PROVENANCE_KEY]), path))
        except (AttributeError, KeyError, TypeError, ValueError) as exc:
            raise FormatError(f"{path!r}: bad {PROVENANCE_KEY} ({exc})") from None
    if LATTICE_KEY in info:
        return Provenance((_format1_body(info),))
    return Provenance()


def _format1_body(info: Mapping[str, Any]) -> Body:
    """The one body of a file written by ase_sph 0.1 (flat ``sph_*`` keys)."""
    def number(key: str) -> float | None:
        return None if info.get(key) is None else float(info[key])

    net = None
    if info.get(NET_CELL_KEY) is not None and info.get(NET_BASIS_KEY) is not None:
        net = Net(name=str(info[LATTICE_KEY]), cell=np.reshape(info[NET_CELL_KEY], (3, 3)),
                  basis=np.reshape(info[NET_BASIS_KEY], (-1, 3)),
                  spacing=float(info.get(SPACING_KEY, float("nan"))))
    return Body(net=net, domain_text=str(info.get(DOMAIN_KEY, "unknown")),
                domain_volume=number(DOMAIN_VOLUME_KEY),
                mass_rule=str(info.get(MASS_RULE_KEY, "given")),
                nominal_mass=number(NOMINAL_MASS_KEY),
                consistent_mass=number(CONSISTENT_MASS_KEY))


def decode_dim(info: Mapping[str, Any], path: str) -> int | None:
    """``sph_dim`` (2 or 3), or None where the file does not say.

    Raises
    ------
    FormatError
        If it is anything but 2 or 3; names ``path``.
    """
    value = info.get(DIM_KEY)
    if value is None:
        return None
    try:
        dim = int(np.asarray(value).reshape(-1)[0])
    except (TypeError, ValueError, IndexError):
        dim = -1
    if dim not in (2, 3):
        raise FormatError(f"{path!r}: {DIM_KEY} must be 2 or 3, got {value!r}")
    return dim


def restore_uniform(columns: dict[str, np.ndarray], metadata: Mapping[str, Any],
                    float_format: str, path: str) -> dict[str, np.ndarray]:
    """Undo a format's rounding of uniform columns, and nothing else.

    A column gets back the full-precision uniform value from ``sph_uniform``
    only where *every* entry equals that value as ``float_format`` prints
    it: the file then cannot have held anything else. A column of which a
    single entry differs is left exactly as read.
    """
    if UNIFORM_KEY not in metadata:
        return columns
    values = decode_json(str(metadata[UNIFORM_KEY]), path)
    if not isinstance(values, dict):
        return columns
    restored = dict(columns)
    for name, value in values.items():
        array = restored.get(name)
        if array is None or np.ndim(array) != 1 or not isinstance(value, (int, float)):
            continue
        printed = float(float_format % value)
        if len(array) and bool((np.asarray(array) == printed).all()):
            restored[name] = uniform(float(value), len(array))
    return restored


# --- JSON in file headers ---------------------------------------------------

_BASE64 = "base64:"


def encode_json(value: object) -> str:
    """One line of JSON; base64 where it holds a backslash.

    ASE's extxyz header parser mangles escaped quotes inside strings, so a
    value that needs escapes travels as base64.
    """
    text = json.dumps(value, separators=(",", ":"), allow_nan=False, default=_plain)
    if "\\" in text:
        data = text.encode()
        # Spaces to a multiple of 3 bytes: no '=' padding, which ASE's extxyz
        # header parser would take for a key-value separator.
        data += b" " * (-len(data) % 3)
        return _BASE64 + base64.b64encode(data).decode("ascii")
    return text


def decode_json(text: str, path: str = "metadata") -> Any:
    """Read what :func:`encode_json` wrote.

    Raises
    ------
    FormatError
        If ``text`` is not valid JSON (or base64 JSON); names ``path``.
    """
    try:
        if text.startswith(_BASE64):
            text = base64.b64decode(text[len(_BASE64):]).decode()
        return json.loads(text)
    except (ValueError, UnicodeDecodeError) as exc:
        raise FormatError(f"{path!r}: its metadata is not valid JSON ({exc})") from None


def _plain(value: object) -> object:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot write {type(value).__name__} as JSON")
