"""Phantom dumps, written and read through sarracen, with ase_sph's metadata beside them.

A full, tagged dump (``FT:Phantom``) as Phantom reads it
(``src/main/readwrite_dumps.f90`` ``read_phantom_arrays`` and
``readwrite_dumps_common.f90``): the header holds ``nparttot``, ``ntypes``,
``npartoftype`` and ``massoftype`` per particle type, ``hfact``, ``time``
(0), the units ``udist``, ``umass``, ``utime`` (CGS) and ``umagfd``, and for
a periodic set the box ``xmin`` ... ``zmax``; the arrays ``x y z h``,
``vx vy vz`` (zeros if the set has no velocity), ``u`` (zeros if it has no
internal energy), ``itype`` and ``iorig`` (the ids, else 1..n).

Particle types: Phantom's ``itype`` (1 gas, 3 boundary, 4 star, 5 dark
matter, 7 dust ... in ``src/main/part.F90``) comes from the body types
through ``itypes={type: itype}``: every body is gas (1) unless named there
(a wall of boundary particles, which Phantom holds fixed, is
``itypes={1: 3}``); the body types themselves travel too (``sph.type``). Phantom holds one mass per
type (``massoftype``): a set whose masses differ within one itype is
refused. ``hfact`` is the median of ``h / (m / rho)^(1/3)`` (Phantom's
``h = hfact (m / rho)^(1/3)``, from which it iterates h and rho). Phantom's
cubic spline has support ``2 h``, as ase_sph's.

Units: ``units=`` names the units the set's numbers are in (see
:func:`ase_sph.io.swift.unit_system`; default SI), written as ``udist``,
``umass`` and ``utime`` in cm, g and s, with ``umagfd`` derived as Phantom
does (``src/main/units.f90``).

What Phantom has no field for travels as extra arrays tagged ``sph.<name>``
(``rho``, ``volume``, ``type``, ``site``, ``cell_i`` ..., user columns;
Phantom skips arrays it does not know, and sarracen reads them as columns),
and ase_sph's metadata, for which a dump has no room (its header holds
numbers only), in ``<dump>.sph.json`` beside it. Without that file, ase_sph
still reads a dump: positions, h, masses (from ``massoftype``), rho (from
``hfact``), velocity, internal energy, ids and types.

Needs the ``phantom`` extra (sarracen, which imports scikit-learn).
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ..particles.metadata import COLUMNS_KEY, PHANTOM_HFACT_KEY, PHANTOM_ITYPES_KEY
from ..errors import FormatError, InputError
from ..particles import ParticleSet
from ..particles.schema import REQUIRED, flat_names
from ._columns import build_set, check_count, checked_metadata, column_layout, file_metadata
from .registry import FORMATS
from ._text import metadata_from_json, metadata_to_json
from .inputs import read_small_text
from .swift import _cell_lengths, _periodic_origin, unit_system

# The table's row: the extra a missing package is reported with.
_FORMAT = FORMATS["phantom"]

__all__ = ["IGAS", "IBOUNDARY", "files", "metadata_path", "read"]

#: Phantom's gas and boundary particle types (src/main/part.F90).
IGAS, IBOUNDARY = 1, 3
#: Phantom counts at least this many types in its header (sarracen's default too).
_MIN_NTYPES = 8
_TAG_LENGTH = 16
_EXTRA = "sph."
_FILE_ID = "FT:Phantom:ase_sph"
# The metadata beside a dump: a few kB of JSON (a mesh's description included).
_SIDECAR_BYTES = 1 << 26
_ITYPES_KEY, _HFACT_KEY = PHANTOM_ITYPES_KEY, PHANTOM_HFACT_KEY
#: Phantom's arrays for ase_sph's columns.
_NATIVE = {"positions": ("x", "y", "z"), "h": ("h",), "velocity": ("vx", "vy", "vz"),
           "internal_energy": ("u",), "ids": ("iorig",)}
#: Column dtypes sarracen writes as they are; others become the first that holds them.
_WRITTEN = ("int8", "int16", "int32", "int64", "float32", "float64")
_WIDER = {"bool": "int8", "uint8": "int16", "uint16": "int32", "uint32": "int64",
          "uint64": "int64", "float16": "float32"}
# CGS permeability of the vacuum: Phantom's cgsmu0.
_CGS_MU0 = 4.0 * math.pi


def metadata_path(target: str | os.PathLike) -> Path:
    """ase_sph's metadata beside a dump: ``<dump>.sph.json``."""
    target = Path(target)
    return target.with_name(target.name + ".sph.json")


# --- types and masses -------------------------------------------------------

def _itype_table(types: np.ndarray, itypes: Mapping[int, int] | None) -> dict[int, int]:
    """``{body type: Phantom itype}`` for every type the set has."""
    if itypes is not None and not isinstance(itypes, Mapping):
        raise InputError(f"itypes must be a mapping {{body type: Phantom itype}}, got "
                         f"{type(itypes).__name__}")
    table = dict(itypes) if itypes else {}
    for key, value in table.items():
        for what, number, low in (("body type", key, 0), ("Phantom itype", value, 1)):
            if isinstance(number, bool) or not isinstance(number, (int, np.integer)) \
                    or not low <= number <= 127:
                raise InputError(f"itypes maps body types to Phantom itypes 1..127 (1 gas, "
                                 f"3 boundary, ...); got {what} {number!r}")
    present = sorted(set(np.unique(types).tolist()))
    absent = sorted(set(table) - set(present))
    if absent:
        raise InputError(f"itypes names body types {absent} that this set does not have "
                         f"(its types: {present})")
    return {int(kind): int(table.get(kind, IGAS)) for kind in present}


def _masses_of_types(masses: np.ndarray, itype: np.ndarray) -> dict[int, float]:
    """``{itype: mass}``; each itype's masses must be one value."""
    result = {}
    for kind in np.unique(itype).tolist():
        chosen = masses[itype == kind]
        if chosen.min() != chosen.max():
            raise InputError(f"Phantom holds one mass per particle type (massoftype), but the "
                             f"particles of itype {kind} have masses {chosen.min():.17g} .. "
                             f"{chosen.max():.17g}; give them one mass or separate itypes")
        result[int(kind)] = float(chosen[0])
    return result


def _hfact(ps: ParticleSet) -> float:
    """The median of ``h / (m / rho)^(1/3)``."""
    ratio = np.asarray(ps.h) / np.cbrt(np.asarray(ps.masses) / np.asarray(ps.density))
    return float(np.median(ratio))


# --- the header ------------------------------------------------------------

def _count_params(counts: Mapping[int, int], masses: Mapping[int, float],
                  ntypes: int) -> dict[str, np.generic]:
    """``npartoftype`` (int32 and int64) and ``massoftype`` for types 1..ntypes.

    sarracen names the k-th of a repeated tag ``tag_k``; the int64 counts
    follow the int32 ones (``npartoftype_<ntypes + k>``).
    """
    params: dict[str, np.generic] = {}
    for kind in range(1, ntypes + 1):
        suffix = "" if kind == 1 else f"_{kind}"
        params[f"npartoftype{suffix}"] = np.int32(counts.get(kind, 0))
        params[f"npartoftype_{ntypes + kind}"] = np.int64(counts.get(kind, 0))
        params[f"massoftype{suffix}"] = np.float64(masses.get(kind, 0.0))
    return params


def _unit_params(units: str | Mapping[str, float]) -> dict[str, np.generic]:
    system = unit_system(units)
    charge = math.sqrt(system.mass_g * system.length_cm / _CGS_MU0)
    return {"udist": np.float64(system.length_cm), "umass": np.float64(system.mass_g),
            "utime": np.float64(system.time_s),
            "umagfd": np.float64(system.mass_g / (system.time_s * charge))}


def _box_params(ps: ParticleSet) -> dict[str, np.generic]:
    if not ps.periodic:
        return {}
    lengths = _cell_lengths(ps, "Phantom")
    low = _periodic_origin(ps, lengths)
    params: dict[str, np.generic] = {}
    for axis, lo, length in zip("xyz", low, lengths):
        params[f"{axis}min"] = np.float64(lo)
        params[f"{axis}max"] = np.float64(lo + length)
    return params


# --- the arrays ------------------------------------------------------------

def _tag(flat: str) -> str:
    """The extra array's tag: ``sph.<flat name>``, a ``_<digits>`` ending spelt ``.<digits>``.

    sarracen strips ``_<digits>`` from a tag's end (its mark of a repeated
    tag), so ``tracer_0`` travels as ``sph.tracer.0``.
    """
    tag = _EXTRA + re.sub(r"_(\d+)$", r".\1", flat)
    if len(tag) > _TAG_LENGTH:
        raise InputError(f"Phantom's array tags have {_TAG_LENGTH} characters; column part "
                         f"{flat!r} would need {tag!r}; rename the column")
    return tag


def _flat_of(tag: str) -> str:
    return re.sub(r"\.(\d+)$", r"_\1", tag[len(_EXTRA):])


def _written(name: str, array: np.ndarray) -> np.ndarray:
    """``array`` in a dtype sarracen writes (int8 ... float64)."""
    dtype = array.dtype.name
    if dtype in _WRITTEN:
        return array
    wider = _WIDER.get(dtype)
    if wider is None or (dtype == "uint64" and array.size
                         and array.max() > np.iinfo(np.int64).max):
        raise InputError(f"a Phantom dump cannot hold column {name!r} of dtype {dtype}")
    return array.astype(wider)


def _arrays(ps: ParticleSet, itype: np.ndarray) -> dict[str, np.ndarray]:
    """``{tag: (n,) array}`` in the order written."""
    n = len(ps)
    columns = dict(ps.columns)
    columns.setdefault("velocity", np.zeros((n, 3)))
    columns.setdefault("internal_energy", np.zeros(n))
    columns.setdefault("ids", np.arange(1, n + 1, dtype=np.int64))
    arrays: dict[str, np.ndarray] = {}
    for name, values in columns.items():
        if name == "masses":
            continue  # massoftype
        array = _written(name, np.asarray(values)).reshape(n, -1)
        tags = _NATIVE.get(name) or tuple(_tag(flat) for flat in flat_names(name, array.shape[1]))
        for tag, part in zip(tags, array.T):
            arrays[tag] = np.ascontiguousarray(part)
    arrays["itype"] = itype.astype(np.int8)
    arrays["iorig"] = arrays["iorig"].astype(np.int64)
    return arrays


def files(ps: ParticleSet, target: str | os.PathLike, *, units: str | Mapping[str, float] = "si",
          itypes: Mapping[int, int] | None = None) -> dict[Path, Callable[[str], None]]:
    """The dump and its metadata: ``{target: write, <target>.sph.json: write}``.

    Parameters
    ----------
    ps : ParticleSet
        The set; it must have particles, one mass per Phantom itype, and an
        orthogonal, axis-aligned cell if periodic.
    target : path-like
        The dump (Phantom takes any name; ``name_00000`` is its habit).
    units : str or mapping
        The units the set's numbers are in (default SI).
    itypes : mapping of int to int, optional
        ``{body type: Phantom itype}``; body types not named are gas (1).

    Raises
    ------
    InputError
        For an empty set, itypes naming a type the set lacks, masses that differ
        within one itype, a cell Phantom cannot hold, bad units, or a
        column whose tag or dtype a dump cannot hold.
    """
    if len(ps) == 0:
        raise InputError("this set has no particles; a Phantom dump needs at least one")
    _FORMAT.require("sklearn", "writing phantom (sarracen imports it)")
    sarracen = _FORMAT.require("sarracen", "writing phantom")
    unit_params = _unit_params(units)
    column = ps.columns.get("type")
    types = np.zeros(len(ps), dtype=np.int64) if column is None else np.asarray(column, np.int64)
    table = _itype_table(types, itypes)
    lookup = np.zeros(max(table) + 1, dtype=np.int64)
    lookup[list(table)] = list(table.values())
    itype = lookup[types]
    masses = _masses_of_types(np.asarray(ps.masses), itype)
    ntypes = max(_MIN_NTYPES, int(itype.max()))
    counts = {int(k): int(c) for k, c in zip(*np.unique(itype, return_counts=True))}
    hfact = _hfact(ps)
    params: dict[str, Any] = {
        "file_identifier": _FILE_ID, "nparttot": np.int32(len(ps)), "nparttot_2": np.int64(len(ps)),
        "ntypes": np.int32(ntypes), "ntypes_2": np.int64(ntypes), "nblocks": np.int32(1),
        **_count_params(counts, masses, ntypes), "time": np.float64(0.0),
        "hfact": np.float64(hfact), **unit_params, **_box_params(ps),
    }
    arrays = _arrays(ps, itype)
    sidecar = {**file_metadata(ps), _ITYPES_KEY: {str(k): v for k, v in table.items()},
               _HFACT_KEY: hfact}
    target = Path(target)

    def write_dump(temporary: str) -> None:
        import pandas as pd

        frame = sarracen.SarracenDataFrame(pd.DataFrame(arrays), params=dict(params))
        sarracen.write_phantom(temporary, frame)

    def write_metadata(temporary: str) -> None:
        with open(temporary, "w", encoding="utf-8") as handle:
            handle.write(metadata_to_json(sidecar) + "\n")

    return {target: write_dump, metadata_path(target): write_metadata}


# --- reading ---------------------------------------------------------------

def _read_dump(path: str | os.PathLike, name: str) -> tuple[dict[str, np.ndarray], dict]:
    """The dump's arrays and header, through sarracen."""
    _FORMAT.require("sklearn", "reading phantom (sarracen imports it)")
    sarracen = _FORMAT.require("sarracen", "reading phantom")
    try:
        frame = sarracen.read_phantom(str(path), separate_types=None, ignore_inactive=False)
    except (AssertionError, ValueError, IndexError, KeyError, EOFError, OSError,
            UnicodeDecodeError, TypeError, OverflowError, MemoryError) as exc:
        raise FormatError(f"cannot read {name!r} as a Phantom dump: "
                          f"{type(exc).__name__}: {exc}") from None
    params = dict(frame.params or {})
    arrays = {str(key): np.asarray(frame[key]) for key in frame.columns}
    n = len(frame)
    if "nparttot" not in params or int(params["nparttot"]) != n:
        raise FormatError(f"{name!r}: holds {n} particles but its header says "
                          f"{params.get('nparttot')!r} (nparttot); the dump is truncated")
    return arrays, params


def _sidecar(path: str | os.PathLike, name: str) -> dict[str, Any]:
    side = metadata_path(path)
    if not os.path.lexists(side):
        return {}
    # A regular file of metadata, bounded: never a FIFO or a device that the name points at.
    text = read_small_text(side, "Phantom metadata file", max_bytes=_SIDECAR_BYTES)
    return checked_metadata(metadata_from_json(text, str(side)), str(side))


def _mass(arrays: Mapping[str, np.ndarray], params: Mapping[str, Any], n: int,
          name: str) -> np.ndarray:
    if "mass" in arrays:
        return arrays["mass"].astype(np.float64)
    if "mass" not in params and "massoftype" not in params:
        raise FormatError(f"{name!r}: no massoftype in the header")
    return np.full(n, float(params.get("mass", params.get("massoftype"))))


def _layout(metadata: Mapping[str, Any], arrays: Mapping[str, np.ndarray],
            name: str) -> dict[str, int]:
    if COLUMNS_KEY in metadata:
        return column_layout(metadata, name)
    # A dump without ase_sph's metadata: what Phantom holds.
    layout = {key: (3 if key == "positions" else 1) for key in REQUIRED if key != "volume"}
    for column, tags in (("velocity", ("vx", "vy", "vz")), ("internal_energy", ("u",)),
                         ("ids", ("iorig",))):
        if all(tag in arrays for tag in tags):
            layout[column] = len(tags)
    if _tag("type") in arrays or len(np.unique(arrays.get("itype", [1]))) > 1:
        layout["type"] = 1
    return layout


def _column(arrays: Mapping[str, np.ndarray], column: str, width: int, name: str) -> np.ndarray:
    tags = _NATIVE.get(column) or tuple(_tag(flat) for flat in flat_names(column, width))
    missing = [tag for tag in tags if tag not in arrays]
    if missing:
        raise FormatError(f"{name!r}: column {column!r} lacks the arrays {missing}")
    return arrays[tags[0]] if width == 1 else np.column_stack([arrays[tag] for tag in tags])


def read(path: str | os.PathLike) -> ParticleSet:
    """Read a dump written by :func:`files` (its ``.sph.json`` beside it if there).

    Raises
    ------
    FormatError
        If the dump is not a Phantom dump, is truncated, lacks an array, or
        its metadata file is malformed; names the file.
    """
    name = str(path)
    arrays, params = _read_dump(path, name)
    metadata = _sidecar(path, name)
    n = len(arrays.get("x", ()))
    columns: dict[str, np.ndarray] = {"masses": _mass(arrays, params, n, name)}
    for column, width in _layout(metadata, arrays, name).items():
        if column == "masses":
            continue
        if column == "rho" and _tag("rho") not in arrays:
            hfact = float(params.get("hfact", metadata.get(_HFACT_KEY, 1.2)))
            columns["rho"] = columns["masses"] * (hfact / arrays["h"]) ** 3
        elif column == "type" and _tag("type") not in arrays:
            columns["type"] = arrays["itype"]
        elif not (column == "volume" and _tag("volume") not in arrays):
            columns[column] = _column(arrays, column, width, name)
    check_count(metadata, n, name)
    return build_set(columns, metadata, name)
