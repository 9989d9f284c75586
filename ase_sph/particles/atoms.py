"""The Atoms adapter: a particle set as an ``ase.Atoms`` and back.

``positions`` are the Atoms' positions, ``masses`` its masses and
``numbers`` (the species, where the set has them) its atomic numbers, so
that ``get_chemical_symbols()`` names them; a set without ``numbers`` is
ASE's placeholder ``X``. Every other column ``name`` is the array
``sph_<name>`` (so ``sph_h``, ``sph_rho``, ``sph_volume``, ``sph_type``, ...),
and :meth:`ParticleSet.metadata` goes to ``Atoms.info``. The periodic cell
is the Atoms' cell with ``pbc`` set.

The adapter knows columns and metadata only, not the set:
:meth:`ParticleSet.to_atoms` and :meth:`ParticleSet.from_atoms` call it,
so that it sits below the set and nothing here imports upwards.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np
from ase import Atoms

from ..errors import InputError
from .metadata import CELL_KEY, array_key, column_of, lists_column
from .metadata import restore_uniform

__all__ = ["atoms_from_columns", "columns_from_atoms"]

#: Columns that are ASE's own arrays rather than ``sph_<name>``.
_OWN = ("positions", "masses", "numbers")

def atoms_from_columns(columns: Mapping[str, np.ndarray], *, pbc: tuple[bool, bool, bool],
                       cell: np.ndarray | None, metadata: Mapping[str, Any]) -> Atoms:
    """Return an ``ase.Atoms`` holding the columns (every column, every bit).

    Parameters
    ----------
    columns : mapping of str to array
        A set's columns; ``positions`` (n, 3) float64 in length units and
        ``masses`` (n,) float64 in mass units are required.
    pbc : (3,) bool
        Which cell vectors repeat.
    cell : (3, 3) float64 or None
        The periodic cell (length units), or None for a set that does not repeat.
    metadata : mapping
        :meth:`ParticleSet.metadata`; it goes to ``Atoms.info`` (but for
        the cell, which the Atoms' own cell carries).

    The ``numbers`` column, where there is one, gives the Atoms' atomic
    numbers (its species); without it every particle is ``X``.
    """
    numbers = columns.get("numbers")
    n = len(columns["positions"])
    atoms = Atoms(
        numbers=np.zeros(n, dtype=int) if numbers is None else np.array(numbers, dtype=int),
        positions=np.array(columns["positions"]),
        pbc=pbc,
        cell=cell,
    )
    atoms.set_masses(np.array(columns["masses"]))
    for name, array in columns.items():
        if name not in _OWN:
            atoms.set_array(array_key(name), np.array(array))
    info = dict(metadata)
    info.pop(CELL_KEY, None)  # the Atoms' own cell and pbc carry it
    atoms.info.update(info)
    return atoms


def columns_from_atoms(atoms: Atoms, *, rounded_by: str | None = None
                       ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The columns and metadata of Atoms made by :func:`atoms_from_columns`.

    Returns ``(columns, metadata)`` for :meth:`ParticleSet.from_metadata`
    (which :meth:`ParticleSet.from_atoms` calls, naming ``'Atoms.info'``).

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
        name = column_of(key)
        if name is not None:
            columns[name] = np.array(array)
    info = {k: v for k, v in atoms.info.items() if k != CELL_KEY}
    if atoms.numbers.any() or lists_column(info, "numbers"):
        columns["numbers"] = np.array(atoms.numbers)
    if atoms.pbc.any():  # a plane is periodic in x and y only
        info[CELL_KEY] = np.array(atoms.cell[:]).reshape(-1)
    if rounded_by is not None:
        columns = restore_uniform(columns, info, rounded_by, "Atoms.info")
    return columns, info
