"""The Atoms adapter: a particle set as an ``ase.Atoms`` and back.

``positions`` are the Atoms' positions, ``masses`` its masses and
``numbers`` (the species, where the set has them) its atomic numbers, so
that ``get_chemical_symbols()`` names them; a set without ``numbers`` is
ASE's placeholder ``X``. Every other column ``name`` is the array
``sph_<name>`` (so ``sph_h``, ``sph_rho``, ``sph_volume``, ``sph_type``, ...),
and :meth:`ParticleSet.metadata` goes to ``Atoms.info``. The periodic cell
is the Atoms' cell with ``pbc`` set.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np
from ase import Atoms

from ..errors import InputError
from ..particles import ParticleSet, uniform
from ..particles.provenance import decode_json

__all__ = ["ASE_FLOAT_FORMAT", "array_key", "atoms_key", "from_atoms", "restore_uniform",
           "to_atoms"]

#: How ASE's own extxyz writer prints every float of a per-particle array.
ASE_FLOAT_FORMAT = "%16.8f"
_PREFIX = "sph_"
#: Columns that are ASE's own arrays rather than ``sph_<name>``.
_OWN = {"positions": "positions", "masses": "masses", "numbers": "numbers"}


def array_key(name: str) -> str:
    """The ``Atoms.arrays`` key of a column other than positions, masses and numbers."""
    return _PREFIX + name


def atoms_key(name: str) -> str:
    """The ``Atoms.arrays`` key that holds column ``name`` (``numbers`` for the species)."""
    return _OWN.get(name, array_key(name))


def to_atoms(ps: ParticleSet) -> Atoms:
    """Return an ``ase.Atoms`` holding the set (every column, every bit).

    The ``numbers`` column, where the set has one, gives the Atoms' atomic
    numbers (its species); without it every particle is ``X``.
    """
    numbers = ps.columns.get("numbers")
    atoms = Atoms(
        numbers=np.zeros(len(ps), dtype=int) if numbers is None else np.array(numbers, dtype=int),
        positions=np.array(ps.positions),
        pbc=ps.pbc,
        cell=ps.cell if ps.periodic else None,
    )
    atoms.set_masses(np.array(ps.masses))
    for name, array in ps.columns.items():
        if name not in _OWN:
            atoms.set_array(array_key(name), np.array(array))
    info = ps.metadata()
    info.pop("sph_cell", None)  # the Atoms' own cell and pbc carry it
    atoms.info.update(info)
    return atoms


def from_atoms(atoms: Atoms, *, rounded_by: str | None = None) -> ParticleSet:
    """Read a set written by :func:`to_atoms` (directly or through a file).

    The columns are taken as they are; nothing in ``info`` replaces them,
    unless ``rounded_by`` names the ``%`` format a file printed them with
    (see :func:`restore_uniform`). The atomic numbers become the
    ``numbers`` column where any is not 0 (``X``), or where ``sph_columns``
    lists it.

    Raises
    ------
    InputError
        If ``atoms`` lacks the SPH arrays ``sph_h`` and ``sph_rho``.
    ColumnError
        If a column is not finite or has the wrong shape.
    """
    if not isinstance(atoms, Atoms):
        raise InputError(f"from_atoms needs an ase.Atoms, got {type(atoms).__name__}")
    missing = [key for key in (array_key("h"), array_key("rho")) if key not in atoms.arrays]
    if missing:
        raise InputError(
            f"these Atoms are not an ase_sph particle set: missing arrays {missing}"
        )
    columns: dict[str, np.ndarray] = {
        "positions": np.array(atoms.positions, dtype=np.float64),
        "masses": np.array(atoms.get_masses(), dtype=np.float64),
    }
    for key, array in atoms.arrays.items():
        if key.startswith(_PREFIX):
            columns[key[len(_PREFIX):]] = np.array(array)
    info = {k: v for k, v in atoms.info.items() if k != "sph_cell"}
    if atoms.numbers.any() or _lists_numbers(info):
        columns["numbers"] = np.array(atoms.numbers)
    if atoms.pbc.any():  # a plane is periodic in x and y only
        info["sph_cell"] = np.array(atoms.cell[:]).reshape(-1)
    if rounded_by is not None:
        columns = restore_uniform(columns, info, rounded_by, "Atoms.info")
    return ParticleSet.from_metadata(columns, info, path="Atoms.info")


def _lists_numbers(info: Mapping[str, Any]) -> bool:
    """True when ``sph_columns`` lists a ``numbers`` column (a set of X written on purpose)."""
    text = info.get("sph_columns")
    if not isinstance(text, str):
        return False
    # from_metadata decodes it again, and names the file if it is not JSON.
    try:
        kinds = decode_json(text, "Atoms.info")
    except ValueError:
        return False
    return isinstance(kinds, dict) and "numbers" in kinds


def restore_uniform(columns: dict[str, np.ndarray], metadata: Mapping[str, Any],
                    float_format: str, path: str) -> dict[str, np.ndarray]:
    """Undo a format's rounding of uniform columns, and nothing else.

    A column gets back the full-precision uniform value from ``sph_uniform``
    only where *every* entry equals that value as ``float_format`` prints
    it: the file then cannot have held anything else. A column of which a
    single entry differs is left exactly as read.
    """
    if "sph_uniform" not in metadata:
        return columns
    values = decode_json(str(metadata["sph_uniform"]), path)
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

