"""LAMMPS data files for ``atom_style sph``, with an input file beside them.

The data file holds ``Atoms # sph`` lines ``id type rho esph cv x y z``
(esph = 0, cv = 1), box bounds (the periodic cell, or the set's bounds padded
by the largest support radius with ``boundary f f f``) and one atom type per
distinct (type, mass, h) triple. The input file ``<stem>.in`` reads it and
sums the density with ``pair_style sph/rhosum``.

Conventions: LAMMPS's SPH "h" is the kernel's support radius, here
``kernel.support * h`` (``2 h`` for the default cubic spline; the kernel is
recorded in the header). ``pair_style sph/rhosum`` sums the *quadric*
kernel ``(1 - r^2/H^2)^4`` in 2d and 3d (ase_sph's ``lammps_quadric``), not
Lucy's kernel, which the SPH package uses for forces.

What a data file holds: positions, masses and h (per atom type), rho, ids
(the atom IDs) and the ``type`` column (through the atom types). ``volume``
is ``mass / rho``; ``site`` and ``cell_index`` are found again from the
positions and the net. A set with other columns, or a volume that is not
``mass / rho``, is refused rather than written short.
"""

from __future__ import annotations

import ctypes
import glob
import os
import sys
from pathlib import Path

import numpy as np

from ..errors import FormatError, InputError, LammpsExportError
from ..kernels import get_kernel
from ..particles import ParticleSet
from ._text import FLOAT, metadata_from_json, metadata_to_json, write_rows

__all__ = ["MAX_TYPES", "LammpsExportError", "LammpsResult", "files", "input_path", "read",
           "run_lammps"]

#: More (type, mass, h) triples than this cannot sensibly become atom types.
MAX_TYPES = 100
_MAGIC = "ase_sph particle set "
#: Columns a data file holds, or that are found again on reading.
_CARRIED = ("positions", "masses", "h", "rho", "volume", "ids", "type", "site", "cell_index")


def input_path(target: str | os.PathLike) -> Path:
    """The input script written beside a data file: ``<stem>.in``."""
    target = Path(target)
    if target.suffix == ".in":
        raise InputError(f"{str(target)!r}: a LAMMPS data file must not end in .in (the input script does)")
    return target.with_suffix(".in")


def _check_carried(ps: ParticleSet) -> None:
    extra = [name for name in ps.columns if name not in _CARRIED]
    if extra:
        raise LammpsExportError(
            f"a LAMMPS sph data file cannot hold the columns {extra}; write another format "
            f"or drop them with ps.without_columns({', '.join(map(repr, extra))})"
        )
    derived = np.asarray(ps.masses) / np.asarray(ps.density)
    if not np.array_equal(derived, np.asarray(ps.volumes)):
        raise LammpsExportError(
            "a LAMMPS sph data file holds no volume: this set's volume column is not "
            "mass / rho, and would be lost; write another format"
        )


def _types(ps: ParticleSet):
    body_type = ps.columns.get("type")
    kinds = np.zeros(len(ps)) if body_type is None else np.asarray(body_type, dtype=np.float64)
    triples = np.column_stack([kinds, np.asarray(ps.masses), np.asarray(ps.h)])
    unique, inverse = np.unique(triples, axis=0, return_inverse=True)
    if len(unique) > MAX_TYPES:
        raise LammpsExportError(
            f"LAMMPS's SPH package takes mass and h per atom type; this set has "
            f"{len(unique)} distinct (type, mass, h) triples, more than {MAX_TYPES} types"
        )
    return unique, np.asarray(inverse).reshape(-1) + 1


def _box(ps: ParticleSet, support: float):
    if ps.periodic:
        cell = np.asarray(ps.cell)
        if np.abs(cell - np.diag(np.diag(cell))).max() > 1e-12 * np.abs(cell).max():
            raise LammpsExportError(
                "ase_sph writes periodic LAMMPS boxes for orthogonal, axis-aligned cells only; "
                f"this cell is {cell.tolist()}"
            )
        lengths = np.diag(cell)
        positions = np.mod(np.asarray(ps.positions), lengths)
        return np.zeros(3), lengths, positions, "p p p"
    positions = np.asarray(ps.positions)
    return positions.min(axis=0) - support, positions.max(axis=0) + support, positions, "f f f"


def files(ps: ParticleSet, target, *, kernel: str = "cubic_spline"):
    """The data file and its input script: ``{target: write, target.in: write}``.

    ``kernel`` sets LAMMPS's cut-off, ``kernel.support * h``.
    """
    _check_carried(ps)
    kern = get_kernel(kernel)
    target = Path(target)
    script = input_path(target)
    unique, types = _types(ps)
    support = kern.support * float(np.max(ps.h))
    lo, hi, positions, boundary = _box(ps, support)
    ids = ps.columns.get("ids")
    atom_ids = np.arange(1, len(ps) + 1) if ids is None else np.asarray(ids)
    header = {**ps.metadata(), "sph_kernel": kern.name, "sph_kernel_support": kern.support,
              "sph_lammps_types": unique.tolist()}

    def write_data(temporary: str) -> None:
        with open(temporary, "w", encoding="ascii") as handle:
            # LAMMPS ignores the first line: it carries the metadata.
            handle.write(_MAGIC + metadata_to_json(header) + "\n\n")
            handle.write(f"{len(ps)} atoms\n{len(unique)} atom types\n\n")
            for axis, a, b in zip("xyz", lo, hi):
                handle.write(f"{FLOAT % a} {FLOAT % b} {axis}lo {axis}hi\n")
            handle.write("\nMasses\n\n")
            for t, (_, mass, _) in enumerate(unique, start=1):
                handle.write(f"{t} {FLOAT % mass}\n")
            handle.write("\nAtoms # sph\n\n")
            table = np.column_stack([
                atom_ids, types, np.asarray(ps.density),
                np.zeros(len(ps)), np.ones(len(ps)), positions,
            ])
            write_rows(handle, table, "%d %d " + " ".join([FLOAT] * 6) + "\n")

    def write_input(temporary: str) -> None:
        lines = [
            f"# LAMMPS input written by ase_sph for {target.name}: summation density.",
            f"# LAMMPS's SPH 'h' is the kernel support radius, {kern.support:g}h in ase_sph "
            f"({kern.name}).",
            "# sph/rhosum sums the quadric kernel (ase_sph kernel 'lammps_quadric').",
            "units           si",
            "dimension       3",
            f"boundary        {boundary}",
            "atom_style      sph",
            f"read_data       {target.name}",
            "pair_style      sph/rhosum 1",
        ]
        for i in range(len(unique)):
            for j in range(i, len(unique)):
                cut = kern.support * 0.5 * (unique[i, 2] + unique[j, 2])
                lines.append(f"pair_coeff      {i + 1} {j + 1} {FLOAT % cut}")
        lines += [
            f"neighbor        {FLOAT % (0.1 * support)} bin",
            "compute         rho all sph/rho/atom",
            "run             0",
        ]
        with open(temporary, "w", encoding="ascii") as handle:
            handle.write("\n".join(lines) + "\n")

    return {target: write_data, script: write_input}


def _section(lines: list[str], name: str, path: str) -> int:
    for k, line in enumerate(lines):
        if line.split("#")[0].strip() == name:
            return k
    raise FormatError(f"{path!r}: no {name} section")


def read(path) -> ParticleSet:
    """Read a data file written by :func:`files`, with h from its input script."""
    name = str(path)
    with open(path, encoding="ascii", errors="replace") as handle:
        head = [next(handle, "") for _ in range(MAX_TYPES + 40)]
    metadata = metadata_from_json(head[0][len(_MAGIC):], name) if head[0].startswith(_MAGIC) else {}
    try:
        n = int(next(line.split()[0] for line in head if line.strip().endswith(" atoms")))
        n_types = int(next(line.split()[0] for line in head if line.strip().endswith("atom types")))
    except (StopIteration, ValueError):
        raise FormatError(f"{name!r}: no 'atoms' and 'atom types' counts in the header") from None
    masses_at = _section(head, "Masses", name)
    type_mass = {}
    for line in head[masses_at + 2 : masses_at + 2 + n_types]:
        fields = line.split()
        if len(fields) < 2:
            raise FormatError(f"{name!r}: the Masses section is truncated")
        type_mass[int(fields[0])] = float(fields[1])
    atoms_at = _section(head, "Atoms", name)
    try:
        table = np.loadtxt(path, skiprows=atoms_at + 2, max_rows=n, ndmin=2)
    except ValueError as exc:
        raise FormatError(f"{name!r}: malformed Atoms line ({exc})") from None
    if table.shape != (n, 8):
        raise FormatError(f"{name!r}: expected {n} Atoms lines of 8 columns, got shape {table.shape}")
    types = table[:, 1].astype(int)
    support = float(metadata.get("sph_kernel_support", 2.0))
    h_of_type = _type_h(input_path(path), n_types, name, support)
    recorded = np.asarray(metadata.get("sph_lammps_types", []), dtype=np.float64)
    if recorded.shape == (n_types, 3):
        # The header's JSON keeps every bit of h; H / support may not.
        h_of_type = recorded[:, 2]
    try:
        masses = np.array([type_mass[t] for t in range(1, n_types + 1)])[types - 1]
        h = h_of_type[types - 1]
    except (KeyError, IndexError):
        raise FormatError(f"{name!r}: an atom has a type without a mass or an h") from None
    columns = {"positions": table[:, 5:8], "masses": masses, "h": h, "rho": table[:, 2]}
    listed = metadata.get("sph_columns", "")
    if '"ids"' in listed:
        columns["ids"] = table[:, 0].astype(np.int64)
    if '"type"' in listed and "sph_lammps_types" in metadata:
        body_types = np.asarray(metadata["sph_lammps_types"], dtype=np.float64)[:, 0]
        columns["type"] = body_types[types - 1].astype(np.int64)
    ps = ParticleSet.from_metadata(columns, metadata, path=name)
    if '"site"' in listed or '"cell_index"' in listed:
        from ..generate.placement import with_lattice_keys

        ps = with_lattice_keys(ps)
    return ps


def _type_h(script: Path, n_types: int, name: str, support: float) -> np.ndarray:
    """h of each type from the input script's ``pair_coeff I I H`` (h = H / support)."""
    if not script.exists():
        raise FormatError(f"{name!r}: its input script {str(script)!r}, which holds h, is missing")
    h = np.full(n_types, np.nan)
    for line in script.read_text(encoding="ascii", errors="replace").splitlines():
        fields = line.split()
        if len(fields) == 4 and fields[0] == "pair_coeff" and fields[1] == fields[2]:
            h[int(fields[1]) - 1] = float(fields[3]) / support
    if np.isnan(h).any():
        raise FormatError(f"{str(script)!r}: no pair_coeff I I for every atom type")
    return h


# --- running LAMMPS -----------------------------------------------------


class LammpsResult:
    """What LAMMPS saw: particle count, total mass and per-particle density (by id)."""

    def __init__(self, n: int, total_mass: float, ids: np.ndarray, rho: np.ndarray):
        self.n, self.total_mass, self.ids, self.rho = n, total_mass, ids, rho

    def __repr__(self) -> str:
        return f"LammpsResult(n={self.n}, total_mass={self.total_mass:.6g})"


def _preload_mpi() -> None:
    """Load the MPI library the lammps wheel's MPI extra put in the environment.

    liblammps needs libmpi; the dynamic loader reads LD_LIBRARY_PATH only at
    start-up, so a library loaded here by full path serves instead.
    """
    for candidate in sorted(glob.glob(os.path.join(sys.prefix, "lib", "libmpi.so*"))):
        try:
            ctypes.CDLL(candidate, mode=ctypes.RTLD_GLOBAL)
            return
        except OSError:
            continue


def run_lammps(data_file: str | os.PathLike) -> LammpsResult:
    """Run LAMMPS on a data file and the input script beside it.

    Needs the optional ``lammps`` extra (``pip install "ase_sph[lammps]"``).

    Raises
    ------
    ImportError
        If the lammps package is missing, naming the extra.
    """
    import importlib.util

    if importlib.util.find_spec("lammps") is None:
        raise ImportError('running LAMMPS needs the lammps package: pip install "ase_sph[lammps]"')
    _preload_mpi()
    from lammps import LMP_STYLE_ATOM, LMP_TYPE_VECTOR, lammps

    data_file = Path(data_file).resolve()
    script = input_path(data_file)
    cwd = os.getcwd()
    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    try:
        os.chdir(data_file.parent)  # the script names the data file relative to itself
        lmp.file(str(script))
        n = int(lmp.get_natoms())
        ids = np.array(lmp.numpy.extract_atom("id"), dtype=np.int64)[:n]
        types = np.array(lmp.numpy.extract_atom("type"), dtype=np.int64)[:n]
        type_mass = np.array(lmp.numpy.extract_atom("mass"), dtype=np.float64)
        rho = np.array(lmp.numpy.extract_compute("rho", LMP_STYLE_ATOM, LMP_TYPE_VECTOR))[:n]
    finally:
        os.chdir(cwd)
        lmp.close()
    order = np.argsort(ids)
    return LammpsResult(n, float(type_mass[types].sum()), ids[order], rho[order])
