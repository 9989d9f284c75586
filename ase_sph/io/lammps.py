"""LAMMPS data files for ``atom_style sph``, with an input file beside them.

The data file holds ``Atoms # sph`` lines ``id type rho esph cv x y z``
(esph = 0, cv = 1), box bounds and one atom type per distinct (type, mass, h)
triple (and species, for a set with a ``numbers`` column). A periodic set's box is its own cell, placed where the set is (the
fill box's lower corner, when known): no particle is moved. A finite set's box
is its bounds padded by the largest support radius, with ``boundary f f f``.
The input file ``<stem>.in`` reads it (naming it in quotes) and sums the
density with ``pair_style sph/rhosum``.

Conventions: LAMMPS's SPH "h" is the kernel's support radius, here
``kernel.support * h`` (``2 h`` for the default cubic spline; the kernel and
its support are recorded in the header). ``pair_style sph/rhosum`` sums the
*quadric* kernel ``(1 - r^2/H^2)^4`` in 2d and 3d (ase_sph's
``lammps_quadric``), not Lucy's kernel, which the SPH package uses for forces.

Units: any consistent system; ``units=`` names the LAMMPS unit style the
numbers are in (default ``si``). It is written to the input script and
recorded in the header; the set itself has no units, so reading checks the
two agree and keeps nothing.

What a data file holds: positions, masses and h (per atom type), rho, ids
(the atom IDs), the ``type`` column and the species, ``numbers`` (through
the atom types: a Masses line names its species in a comment). ``volume``
is ``mass / rho``; ``site`` and ``cell_index`` are found again from the
positions and the net. A set with other columns, or a volume that is not
``mass / rho``, is refused rather than written short; a file holding more
than that (a non-zero esph, another section) is refused rather than read short.
"""

from __future__ import annotations

import ctypes
import glob
import math
import os
import sys
import warnings
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np
from ase.data import chemical_symbols

from ..particles.metadata import CELL_KEY, COLUMNS_KEY, DIM_KEY, KERNEL_KEY, KERNEL_SUPPORT_KEY, LAMMPS_NUMBERS_KEY, LAMMPS_TYPES_KEY, LAMMPS_UNITS_KEY
from ..domains.protocol import AxisBoxDomain
from ..errors import FormatError, InputError, LammpsExportError
from ..kernels import get_kernel
from ..particles import ParticleSet
from ..progress import report
from ..particles.metadata import decode_json
from ._text import FLOAT, metadata_from_json, metadata_to_json, write_rows

__all__ = ["MAX_TYPES", "UNIT_STYLES", "LammpsExportError", "LammpsResult", "files",
           "input_path", "read", "run_lammps"]

#: More (type, mass, h) triples than this cannot sensibly become atom types.
MAX_TYPES = 100
#: LAMMPS unit styles an SPH set can be in. ``electron`` (Hartree atomic
#: units, for electron force fields) is left out: it has no use in SPH.
UNIT_STYLES = ("si", "cgs", "metal", "real", "lj", "micro", "nano")
_MAGIC = "ase_sph particle set "
#: Header key of the atomic number of each atom type (a set with a ``numbers`` column).
_NUMBERS_KEY = LAMMPS_NUMBERS_KEY
#: Columns a data file holds, or that are found again on reading.
_CARRIED = ("positions", "masses", "h", "rho", "volume", "ids", "type", "site", "numbers",
            "cell_index")
#: The Atoms columns of ``atom_style sph``.
_ATOM_COLUMNS = ("id", "type", "rho", "esph", "cv", "x", "y", "z")
#: Header lines a data file from :func:`files` has: keyword and number of values.
_HEADER_KEYWORDS = {"atoms": 1, "atom types": 1, "xlo xhi": 2, "ylo yhi": 2, "zlo zhi": 2}
#: The header, the Masses section (at most MAX_TYPES lines) and the Atoms keyword fit in this.
_HEAD_LINES = MAX_TYPES + 64
#: The unit style of files written before ``units=`` existed, and LAMMPS's own default.
_UNITS_BEFORE_OPTION, _LAMMPS_DEFAULT_UNITS = "si", "lj"


def input_path(target: str | os.PathLike) -> Path:
    """The input script written beside a data file: ``<stem>.in``."""
    target = Path(target)
    if target.suffix == ".in":
        raise InputError(f"{str(target)!r}: a LAMMPS data file must not end in .in (the input script does)")
    return target.with_suffix(".in")


# --- writing -------------------------------------------------------------


def _check_carried(ps: ParticleSet) -> None:
    if len(ps) == 0:
        # LAMMPS reads a data file of 0 atoms, but there is no h for a cut-off
        # and no box to put around nothing.
        raise LammpsExportError("this set has no particles; a LAMMPS data file needs at least one")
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


def _unit_style(units: object) -> str:
    """``units`` if it is one of :data:`UNIT_STYLES`."""
    if not isinstance(units, str) or units not in UNIT_STYLES:
        raise InputError(f"units must be a LAMMPS unit style for SPH, one of "
                         f"{', '.join(UNIT_STYLES)}; got {units!r}")
    return units


def _quoted_name(name: str) -> str:
    """The data file's name quoted for a LAMMPS input script.

    Quotes keep spaces, ``#`` and ``$`` in the name from splitting it, starting
    a comment or naming a variable.
    """
    if not name.isascii():
        # LAMMPS swaps the UTF-8 it knows for ASCII look-alikes and mangles the
        # rest, so read_data would look for another file.
        raise LammpsExportError(f"LAMMPS cannot read a data file with a non-ASCII name, got "
                                f"{name!r}; choose an ASCII name")
    # A tab inside quotes is kept; a newline or other control character ends or breaks the line.
    if not name.replace("\t", " ").isprintable():
        raise LammpsExportError(f"a LAMMPS input script cannot name a data file with a control "
                                f"character (newline ...), got {name!r}")
    if '"' not in name:
        return f'"{name}"'
    if "'" not in name:
        return f"'{name}'"
    raise LammpsExportError(f"a LAMMPS input script cannot quote a name with both single and "
                            f"double quotes, got {name!r}; rename the data file")


def _codes(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct values of a column, sorted, and each entry's index into them.

    ``np.unique`` sorts every entry; a fill's columns are mostly one value
    (stored once, stride 0) or few small integers, which take a look or a
    count instead: 5e6 particles in milliseconds, not seconds.
    """
    values = np.asarray(values)
    n = values.shape[0]
    if n and (values.strides[0] == 0 or bool((values == values[0]).all())):
        return values[:1].copy(), np.broadcast_to(np.intp(0), (n,))
    if n and values.dtype.kind in "iub":
        low = int(values.min())
        shifted = values.astype(np.int64) - low
        if int(shifted.max()) < 1 << 20:
            present = np.bincount(shifted) > 0
            rank = np.cumsum(present) - 1
            return np.flatnonzero(present) + low, rank[shifted]
    unique, inverse = np.unique(values, return_inverse=True)
    return unique, np.asarray(inverse).reshape(-1)


def _types(ps: ParticleSet) -> tuple[np.ndarray, np.ndarray]:
    """The distinct (type, mass, h[, species]) of the set (k, 3 or 4), each particle's atom type.

    The atom types 1..k are in the order of ``np.unique(..., axis=0)`` of
    the rows (type, mass, h[, numbers]), made column by column.
    """
    n = len(ps)
    body_type = ps.columns.get("type")
    columns = [np.broadcast_to(np.int16(0), (n,)) if body_type is None else body_type,
               ps.masses, ps.h]
    if "numbers" in ps.columns:
        columns.append(ps.columns["numbers"])
    codes = [_codes(column) for column in columns]
    if any(len(unique) > MAX_TYPES for unique, _ in codes):
        # More distinct values of one column than types: the triples are more still.
        count = len(np.unique(np.column_stack(columns).astype(np.float64), axis=0))
        raise LammpsExportError(
            f"LAMMPS's SPH package takes mass and h per atom type; this set has "
            f"{count} distinct (type, mass, h) triples, more than {MAX_TYPES} types"
        )
    # One integer per particle, ordered as the rows are: at most MAX_TYPES**4.
    combined: np.ndarray = np.broadcast_to(np.int64(0), (n,))
    for unique, inverse in codes:
        combined = combined * len(unique) + inverse
    kinds, inverse = _codes(combined)
    if len(kinds) > MAX_TYPES:
        raise LammpsExportError(
            f"LAMMPS's SPH package takes mass and h per atom type; this set has "
            f"{len(kinds)} distinct (type, mass, h) triples, more than {MAX_TYPES} types"
        )
    rows = np.empty((len(kinds), len(codes)))
    rest = np.asarray(kinds, dtype=np.int64)
    for k in range(len(codes) - 1, -1, -1):
        unique = codes[k][0]
        rows[:, k] = unique[rest % len(unique)]
        rest = rest // len(unique)
    return rows, inverse + 1


def _cell_lengths(ps: ParticleSet) -> np.ndarray:
    """Edge lengths (3,) of an orthogonal, axis-aligned cell (length unit)."""
    cell = np.asarray(ps.cell)
    lengths = np.diag(cell)
    if (np.abs(cell - np.diag(lengths)).max() > 1e-12 * np.abs(cell).max()
            or (lengths <= 0).any()):
        raise LammpsExportError(
            "ase_sph writes periodic LAMMPS boxes for orthogonal, axis-aligned cells only; "
            f"this cell is {cell.tolist()}"
        )
    return lengths


def _periodic_origin(ps: ParticleSet, lengths: np.ndarray) -> np.ndarray:
    """The cell's lower corner (3,): every position in ``[lo, lo + L)``, none moved.

    Candidates per axis, first that fits: the fill box's lower corner (the
    cell the set was made as), a whole number of cell lengths, the lowest
    position.
    """
    positions = np.asarray(ps.positions)
    low, high = positions.min(axis=0), positions.max(axis=0)
    candidates = [np.floor(low / lengths) * lengths, low]
    domain = ps.domain
    if isinstance(domain, AxisBoxDomain):
        candidates.insert(0, np.asarray(domain.axis_box()[0], dtype=np.float64))
    los = np.array(candidates)
    # Compare with hi as it is written: the rounded lo + L.
    fits = (los <= low) & (high < los + lengths)
    wide = ~fits.any(axis=0)
    if wide.any():
        axis = int(np.argmax(wide))
        raise LammpsExportError(
            f"this periodic set spans {high[axis] - low[axis]:.6g} along {'xyz'[axis]}, more than "
            f"its cell ({lengths[axis]:.6g}): no box holds it without moving particles; wrap "
            "the positions into one cell first"
        )
    return los[np.argmax(fits, axis=0), np.arange(3)]


def _box(ps: ParticleSet, support: float) -> tuple[np.ndarray, np.ndarray, str]:
    """Box bounds ``lo``, ``hi`` (3,) (length unit) and the LAMMPS boundary.

    A two-dimensional set (``dimension 2``) gets the z range LAMMPS asks of
    one: periodic and straddling z = 0 (here ``-support .. support``).
    """
    if ps.dim == 2:
        if ps.periodic:
            cell_lengths = _cell_lengths(ps)
            lengths, lo = cell_lengths[:2], _periodic_origin(ps, cell_lengths)[:2]
            boundary = "p p p"
        else:
            positions = np.asarray(ps.positions)[:, :2]
            lo, lengths = positions.min(axis=0) - support, np.ptp(positions, axis=0) + 2 * support
            boundary = "f f p"
        return (np.array([lo[0], lo[1], -support]),
                np.array([lo[0] + lengths[0], lo[1] + lengths[1], support]), boundary)
    if ps.periodic:
        lengths = _cell_lengths(ps)
        lo = _periodic_origin(ps, lengths)
        return lo, lo + lengths, "p p p"
    positions = np.asarray(ps.positions)
    return positions.min(axis=0) - support, positions.max(axis=0) + support, "f f f"


def files(ps: ParticleSet, target: str | os.PathLike, *, kernel: str = "cubic_spline",
          units: str = "si") -> dict[Path, Callable[[str], None]]:
    """The data file and its input script: ``{target: write, target.in: write}``.

    Parameters
    ----------
    ps : ParticleSet
        The set; it must have particles and no column a data file cannot hold.
    target : path-like
        The data file; the input script is :func:`input_path` of it.
    kernel : str
        Sets LAMMPS's cut-off, ``kernel.support * h`` (length unit).
    units : str
        The LAMMPS unit style the set's numbers are in, one of
        :data:`UNIT_STYLES`.

    Raises
    ------
    LammpsExportError
        For an empty set, a column or cell a data file cannot hold, too many
        atom types, or a file name LAMMPS cannot read.
    InputError
        For an unknown kernel or unit style.
    """
    _check_carried(ps)
    # The bar's clock starts here, before the atom types and the box are found.
    report("writing", 0, len(ps))
    kern = get_kernel(kernel)
    units = _unit_style(units)
    target = Path(target)
    script = input_path(target)
    quoted = _quoted_name(target.name)
    kinds, types = _types(ps)
    unique = kinds[:, :3]  # (type, mass, h) of each atom type
    species = kinds[:, 3].astype(int) if kinds.shape[1] == 4 else None
    support = kern.support * float(np.max(ps.h))
    lo, hi, boundary = _box(ps, support)
    ids = ps.columns.get("ids")
    atom_ids = np.arange(1, len(ps) + 1) if ids is None else np.asarray(ids)
    header = {**ps.metadata(), KERNEL_KEY: kern.name, KERNEL_SUPPORT_KEY: kern.support,
              LAMMPS_TYPES_KEY: unique.tolist(), LAMMPS_UNITS_KEY: units}
    if species is not None:
        header[_NUMBERS_KEY] = species.tolist()

    def write_data(temporary: str) -> None:
        with open(temporary, "w", encoding="utf-8") as handle:
            # LAMMPS ignores the first line: it carries the metadata.
            handle.write(_MAGIC + metadata_to_json(header) + "\n\n")
            handle.write(f"{len(ps)} atoms\n{len(unique)} atom types\n\n")
            for axis, a, b in zip("xyz", lo, hi):
                handle.write(f"{FLOAT % a} {FLOAT % b} {axis}lo {axis}hi\n")
            handle.write("\nMasses\n\n")
            for t, (_, mass, _) in enumerate(unique, start=1):
                named = "" if species is None else f" # {chemical_symbols[species[t - 1]]}"
                handle.write(f"{t} {FLOAT % mass}{named}\n")
            handle.write("\nAtoms # sph\n\n")
            # The columns go to text a block at a time: no (n, 8) table is made.
            n = len(ps)
            columns = [atom_ids, types, ps.density, np.broadcast_to(0.0, (n,)),
                       np.broadcast_to(1.0, (n,)), ps.positions]
            write_rows(handle, columns, "%d %d " + " ".join([FLOAT] * 6) + "\n")

    def write_input(temporary: str) -> None:
        lines = [
            # No file name in the comments: a comment cannot quote one.
            "# LAMMPS input written by ase_sph: summation density of the data file below.",
            f"# LAMMPS's SPH 'h' is the kernel support radius, {kern.support:g}h in ase_sph "
            f"({kern.name}).",
            "# sph/rhosum sums the quadric kernel (ase_sph kernel 'lammps_quadric').",
            f"units           {units}",
            f"dimension       {ps.dim}",
            f"boundary        {boundary}",
            "atom_style      sph",
            f"read_data       {quoted}",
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
        with open(temporary, "w", encoding="utf-8") as handle:
            handle.write("\n".join(lines) + "\n")

    return {target: write_data, script: write_input}


# --- reading the data file ------------------------------------------------


def _content(line: str) -> str:
    """A line without its comment and surrounding blanks."""
    return line.split("#", 1)[0].strip()


def _number(text: str, what: str, path: str) -> float:
    """``text`` as a finite float; a FormatError naming ``path`` and ``what`` if not."""
    try:
        value = float(text)
    except ValueError:
        raise FormatError(f"{path!r}: {what} must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise FormatError(f"{path!r}: {what} must be finite, got {text!r}")
    return value


def _whole(text: str, what: str, path: str) -> int:
    """``text`` as a whole number; a FormatError naming ``path`` and ``what`` if not."""
    value = _number(text, what, path)
    if value != round(value):
        raise FormatError(f"{path!r}: {what} must be a whole number, got {text!r}")
    return int(value)


def _check_ends_with_newline(path: str | os.PathLike, name: str) -> None:
    """Refuse a file cut short: ase_sph ends both files with a newline.

    A file cut inside its last line can still parse, one number shorter
    (``2.5`` read as ``2.``); the missing newline gives it away.
    """
    with open(path, "rb") as handle:
        last = b""
        if handle.seek(0, os.SEEK_END) > 0:
            handle.seek(-1, os.SEEK_END)
            last = handle.read(1)
    if last != b"\n":
        raise FormatError(f"{name!r}: does not end with a newline, so it was cut short "
                          "(or edited by a tool that dropped the last newline)")


def _head(path: str | os.PathLike, name: str) -> list[str]:
    """The data file's lines up to and including the ``Atoms`` keyword."""
    head: list[str] = []
    with open(path, encoding="utf-8", errors="replace") as handle:
        for line in handle:
            head.append(line)
            # The first line is a title that LAMMPS skips, whatever it says.
            if len(head) > 1 and _content(line) == "Atoms":
                return head
            if len(head) >= _HEAD_LINES:
                raise FormatError(f"{name!r}: no Atoms section in its first {_HEAD_LINES} "
                                  "lines (header and Masses)")
    raise FormatError(f"{name!r}: no Atoms section")


def _check_atom_style(keyword_line: str, name: str) -> None:
    """The Atoms keyword's style hint, where given, must be ``sph``."""
    style = keyword_line.partition("#")[2].strip()
    if style and style != "sph":
        raise FormatError(f"{name!r}: its Atoms section is for atom_style {style!r}; "
                          "ase_sph reads atom_style sph")


def _metadata(title: str, name: str) -> dict[str, Any]:
    """The header JSON of the title line; empty for a data file not from ase_sph."""
    return metadata_from_json(title[len(_MAGIC):], name) if title.startswith(_MAGIC) else {}


def _header(head: list[str], name: str) -> tuple[dict[str, list[str]], int]:
    """The header's ``{keyword: values}`` and the index of the first section keyword."""
    found: dict[str, list[str]] = {}
    for k in range(1, len(head)):
        fields = _content(head[k]).split()
        if not fields:
            continue
        keyword = next((key for key, count in _HEADER_KEYWORDS.items()
                        if " ".join(fields[count:]) == key), None)
        if keyword is not None:
            found[keyword] = fields[:_HEADER_KEYWORDS[keyword]]
        elif fields[0][0].isalpha():
            return found, k
        else:
            raise FormatError(f"{name!r}: header line {' '.join(fields)!r} is not one of "
                              f"ase_sph's ({', '.join(_HEADER_KEYWORDS)})")
    raise AssertionError("the head ends with the Atoms keyword")  # pragma: no cover


def _counts(found: Mapping[str, list[str]], name: str) -> tuple[int, int]:
    """The number of atoms and of atom types, each at least 1."""
    counts = []
    for keyword in ("atoms", "atom types"):
        if keyword not in found:
            raise FormatError(f"{name!r}: no '{keyword}' count in the header")
        count = _whole(found[keyword][0], f"the '{keyword}' count", name)
        if count < 1:
            what = "no particles" if keyword == "atoms" else "no atom types"
            raise FormatError(f"{name!r}: holds {what} ({count} {keyword})")
        counts.append(count)
    return counts[0], counts[1]


def _box_bounds(found: Mapping[str, list[str]], name: str) -> np.ndarray:
    """The box bounds (3, 2) ``[[xlo, xhi], ...]`` (length unit)."""
    bounds = np.empty((3, 2))
    for axis, keyword in enumerate(("xlo xhi", "ylo yhi", "zlo zhi")):
        if keyword not in found:
            raise FormatError(f"{name!r}: no '{keyword}' box bounds in the header")
        bounds[axis] = [_number(value, f"'{keyword}'", name) for value in found[keyword]]
        if bounds[axis, 0] >= bounds[axis, 1]:
            raise FormatError(f"{name!r}: '{keyword}' bounds {found[keyword]} enclose nothing")
    return bounds


def _masses(head: list[str], start: int, n_types: int, name: str) -> np.ndarray:
    """The mass of each atom type 1..n_types from the Masses section (mass unit)."""
    body = [text for text in map(_content, head[start:-1]) if text]
    if not body:
        raise FormatError(f"{name!r}: no Masses section before Atoms")
    # A line starting with a letter is a section keyword (numbers start the others).
    other = next((text for text in body if text[0].isalpha() and text != "Masses"), None)
    if body[0] != "Masses" or other is not None:
        raise FormatError(f"{name!r}: a {other or body[0]!r} section, which ase_sph does not "
                          "read; it reads Masses and Atoms only")
    rows = body[1:]
    if len(rows) != n_types:
        raise FormatError(f"{name!r}: the Masses section has {len(rows)} lines for "
                          f"{n_types} atom types")
    masses = np.full(n_types, np.nan)
    for row in rows:  # one line per atom type, not per particle
        fields = row.split()
        if len(fields) != 2:
            raise FormatError(f"{name!r}: Masses line {row!r} is not 'type mass'")
        t = _whole(fields[0], "a Masses type", name)
        if not 1 <= t <= n_types or not np.isnan(masses[t - 1]):
            raise FormatError(f"{name!r}: Masses lists type {fields[0]!r}; it needs each of "
                              f"1..{n_types} once")
        masses[t - 1] = _number(fields[1], f"the mass of type {t}", name)
        if masses[t - 1] <= 0:
            raise FormatError(f"{name!r}: the mass of type {t} must be positive, got "
                              f"{fields[1]!r}")
    return masses


def _atoms(path: str | os.PathLike, skip: int, n: int, name: str) -> np.ndarray:
    """The Atoms table (n, 8), which must be the file's last section."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # numpy's "no data": checked below
            # Read to the end: a section after Atoms would be left unread.
            table = np.loadtxt(path, skiprows=skip, ndmin=2, comments="#")
    except ValueError as exc:
        detail = str(exc).split(";")[0]  # numpy's advice on usecols does not apply
        raise FormatError(f"{name!r}: an Atoms line is malformed, or a section follows Atoms "
                          f"(ase_sph reads none after it): {detail}") from None
    if table.shape != (n, len(_ATOM_COLUMNS)):
        raise FormatError(f"{name!r}: expected {n} Atoms lines of {len(_ATOM_COLUMNS)} columns "
                          f"({' '.join(_ATOM_COLUMNS)}), got shape {table.shape}")
    _check_values(table, name)
    return table


def _check_values(table: np.ndarray, name: str) -> None:
    """Every Atoms value finite, every rho positive."""
    bad = ~np.isfinite(table)
    bad[:, 2] |= ~(table[:, 2] > 0)
    if bad.any():
        row, column = np.argwhere(bad)[0]
        value = float(table[row, column])
        need = "finite" if not math.isfinite(value) else "positive"
        raise FormatError(f"{name!r}: atom {row + 1} of the Atoms section has "
                          f"{_ATOM_COLUMNS[column]} = {value!r}; it must be {need}")


def _atom_types(table: np.ndarray, n_types: int, name: str) -> np.ndarray:
    """Each atom's type, 1..n_types."""
    types = table[:, 1]
    bad = (types != np.round(types)) | (types < 1) | (types > n_types)
    if bad.any():
        row = int(np.argmax(bad))
        raise FormatError(f"{name!r}: atom {row + 1} has type {types[row]:g}; the types are "
                          f"1..{n_types}")
    return types.astype(np.int64)


def _atom_ids(table: np.ndarray, name: str) -> np.ndarray:
    """The atom IDs: whole, at least 1 and unique, as LAMMPS needs them."""
    ids = table[:, 0]
    bad = (ids != np.round(ids)) | (ids < 1)
    if bad.any():
        row = int(np.argmax(bad))
        raise FormatError(f"{name!r}: atom {row + 1} has atom id {ids[row]:g}; ids are whole "
                          "numbers of at least 1")
    unique, counts = np.unique(ids, return_counts=True)
    if (counts > 1).any():
        raise FormatError(f"{name!r}: duplicate atom id {unique[np.argmax(counts > 1)]:g}")
    return ids.astype(np.int64)


def _check_esph_cv(table: np.ndarray, name: str) -> None:
    # A set has no column for LAMMPS's esph and cv: refuse rather than drop them.
    altered = (table[:, 3] != 0) | (table[:, 4] != 1)
    if altered.any():
        row = int(np.argmax(altered))
        raise FormatError(f"{name!r}: atom {row + 1} has esph = {table[row, 3]:g}, "
                          f"cv = {table[row, 4]:g}; ase_sph reads esph = 0, cv = 1 only")


# --- reading what the header recorded -------------------------------------


def _support(metadata: Mapping[str, Any], name: str) -> float:
    """The kernel support (h units) the cut-offs were written with."""
    value = metadata.get(KERNEL_SUPPORT_KEY)
    if value is None:
        kernel = metadata.get(KERNEL_KEY)
        try:
            # LAMMPS's own convention, H = 2h, for files that record no kernel.
            return 2.0 if kernel is None else get_kernel(kernel).support
        except InputError as exc:
            raise FormatError(f"{name!r}: {exc}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or value <= 0:
        raise FormatError(f"{name!r}: sph_kernel_support must be a positive number, got {value!r}")
    return float(value)


def _recorded_types(metadata: Mapping[str, Any], n_types: int, name: str) -> np.ndarray | None:
    """The header's (type, mass, h) per atom type (n_types, 3), or None if not recorded."""
    if LAMMPS_TYPES_KEY not in metadata:
        return None
    try:
        recorded = np.asarray(metadata[LAMMPS_TYPES_KEY], dtype=np.float64)
    except (TypeError, ValueError):
        recorded = np.empty(0)
    if recorded.shape != (n_types, 3) or not np.isfinite(recorded).all():
        raise FormatError(f"{name!r}: sph_lammps_types must hold (type, mass, h) for each of "
                          f"its {n_types} atom types, got {metadata[LAMMPS_TYPES_KEY]!r}")
    return recorded


def _recorded_numbers(metadata: Mapping[str, Any], n_types: int, name: str) -> np.ndarray:
    """The header's atomic number of each atom type (n_types,), for a set with species."""
    values = metadata.get(_NUMBERS_KEY)
    if (not isinstance(values, list) or len(values) != n_types
            or not all(isinstance(v, int) and not isinstance(v, bool) for v in values)):
        raise FormatError(f"{name!r}: lists a numbers column, so {_NUMBERS_KEY} must hold "
                          f"the atomic number of each of its {n_types} atom types, got "
                          f"{values!r:.80}")
    return np.asarray(values, dtype=np.int64)


def _listed_columns(metadata: Mapping[str, Any], name: str) -> list[str]:
    """The columns the header lists, each one a data file carries."""
    if COLUMNS_KEY not in metadata:
        return []
    text = metadata[COLUMNS_KEY]
    kinds = decode_json(text, name) if isinstance(text, str) else None
    if not isinstance(kinds, dict):
        raise FormatError(f"{name!r}: sph_columns must name the set's columns, got {text!r}")
    listed = list(kinds)
    extra = [column for column in listed if column not in _CARRIED]
    if extra:
        raise FormatError(f"{name!r}: its header lists the columns {extra}, which a LAMMPS data "
                          "file cannot hold; it was not written by ase_sph as it is")
    return listed


def _h_of_type(cut_offs: np.ndarray, support: float, recorded: np.ndarray | None) -> np.ndarray:
    """h of each atom type (length unit) from the cut-offs and the recorded h."""
    from_script = cut_offs / support
    if recorded is None:
        return from_script
    # The header keeps every bit of h; H / support may be an ulp off. A
    # cut-off further off was edited after writing, and the edit wins.
    edited = ~np.isclose(from_script, recorded[:, 2], rtol=1e-14, atol=0.0)
    return np.where(edited, from_script, recorded[:, 2])


def _check_cell(metadata: Mapping[str, Any], bounds: np.ndarray, name: str) -> None:
    """A periodic set's box must be its recorded cell (in the plane, for a 2D set)."""
    if metadata.get(CELL_KEY) is None:
        return
    try:
        cell = np.reshape(np.asarray(metadata[CELL_KEY], dtype=np.float64), (3, 3))
    except (TypeError, ValueError):
        raise FormatError(f"{name!r}: sph_cell must be 9 numbers, got "
                          f"{metadata[CELL_KEY]!r}") from None
    lengths = bounds[:, 1] - bounds[:, 0]
    slack = 4 * np.spacing(np.abs(bounds).max(axis=1))  # hi - lo rounds once or twice
    # A plane's z range is the slab LAMMPS asks of a 2D box, not its cell's third vector.
    axes = slice(0, 2) if str(metadata.get(DIM_KEY)) == "2" else slice(0, 3)
    if (np.abs(lengths - np.diag(cell))[axes] > slack[axes]).any():
        raise FormatError(f"{name!r}: its box edges {lengths.tolist()} are not its periodic "
                          f"cell's {np.diag(cell).tolist()}")


# --- reading the input script ---------------------------------------------


def _script_lines(script: Path, name: str) -> list[list[str]]:
    """The words of each ``units`` and ``pair_coeff`` command of the input script."""
    if not script.exists():
        raise FormatError(f"{name!r}: its input script {str(script)!r}, which holds h, is missing")
    _check_ends_with_newline(script, str(script))
    try:
        text = script.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise FormatError(f"{str(script)!r}: not UTF-8 text ({exc.reason})") from None
    commands = (_content(line).split() for line in text.splitlines())
    return [words for words in commands if words and words[0] in ("units", "pair_coeff")]


def _script_units(commands: list[list[str]], script: str) -> str:
    """The unit style the input script sets (LAMMPS's default ``lj`` if none)."""
    units = _LAMMPS_DEFAULT_UNITS
    for words in commands:
        if words[0] == "units":
            if len(words) != 2 or words[1] not in UNIT_STYLES:
                raise FormatError(f"{script!r}: units {' '.join(words[1:])!r} is not one of "
                                  f"{', '.join(UNIT_STYLES)}")
            units = words[1]
    return units


def _pair_type(word: str, n_types: int, script: str) -> int:
    """An atom type of a pair_coeff command, 1..n_types."""
    try:
        t = int(word)
    except ValueError:
        t = 0
    if not 1 <= t <= n_types:
        raise FormatError(f"{script!r}: pair_coeff names type {word!r}; ase_sph reads explicit "
                          f"types 1..{n_types} (no wildcards)")
    return t


def _cut_offs(commands: list[list[str]], n_types: int, script: str) -> np.ndarray:
    """The cut-off ``H`` of each atom type from ``pair_coeff I I H`` (length unit)."""
    cut = np.full(n_types, np.nan)
    for words in commands:  # one line per pair of atom types, not per particle
        if words[0] != "pair_coeff":
            continue
        if len(words) != 4:
            raise FormatError(f"{script!r}: {' '.join(words)!r} is not 'pair_coeff I J cut-off'")
        i, j = (_pair_type(word, n_types, script) for word in words[1:3])
        value = _number(words[3], f"the cut-off of types {i} {j}", script)
        if value <= 0:
            raise FormatError(f"{script!r}: the cut-off of types {i} {j} must be positive, "
                              f"got {words[3]!r}")
        if i == j:
            cut[i - 1] = value
    missing = (np.flatnonzero(np.isnan(cut)) + 1).tolist()
    if missing:
        raise FormatError(f"{script!r}: no pair_coeff I I for the atom types {missing}")
    return cut


def _check_units(metadata: Mapping[str, Any], units: str, script: str, name: str) -> None:
    recorded = metadata.get(LAMMPS_UNITS_KEY, _UNITS_BEFORE_OPTION if metadata else units)
    if recorded not in UNIT_STYLES:
        raise FormatError(f"{name!r}: sph_lammps_units {recorded!r} is not one of "
                          f"{', '.join(UNIT_STYLES)}")
    if recorded != units:
        raise FormatError(f"{script!r}: sets units {units!r}, but the data file {name!r} was "
                          f"written in {recorded!r}")


# --- reading, all together ------------------------------------------------


def read(path: str | os.PathLike) -> ParticleSet:
    """Read a data file written by :func:`files`, with h from its input script.

    The header's recorded h (full precision) is used where the input
    script's cut-off agrees with it; an edited cut-off wins.

    Raises
    ------
    FormatError
        For a malformed, truncated or inconsistent data file or input script,
        or one holding more than a set can (naming the file).
    """
    name = str(path)
    _check_ends_with_newline(path, name)
    head = _head(path, name)
    _check_atom_style(head[-1], name)
    metadata = _metadata(head[0], name)
    found, sections = _header(head, name)
    n, n_types = _counts(found, name)
    bounds = _box_bounds(found, name)
    _check_cell(metadata, bounds, name)
    type_mass = _masses(head, sections, n_types, name)
    table = _atoms(path, len(head), n, name)
    types = _atom_types(table, n_types, name)
    ids = _atom_ids(table, name)
    _check_esph_cv(table, name)
    listed = _listed_columns(metadata, name)
    recorded = _recorded_types(metadata, n_types, name)

    script = input_path(path)
    commands = _script_lines(script, name)
    _check_units(metadata, _script_units(commands, str(script)), str(script), name)
    h_of_type = _h_of_type(_cut_offs(commands, n_types, str(script)), _support(metadata, name),
                           recorded)

    columns = {"positions": table[:, 5:8], "masses": type_mass[types - 1],
               "h": h_of_type[types - 1], "rho": table[:, 2]}
    if "ids" in listed:
        columns["ids"] = ids
    if "type" in listed:
        if recorded is None:
            raise FormatError(f"{name!r}: lists a type column but records no sph_lammps_types")
        columns["type"] = recorded[types - 1, 0].astype(np.int64)
    if "numbers" in listed:
        columns["numbers"] = _recorded_numbers(metadata, n_types, name)[types - 1]
    return _particle_set(columns, metadata, listed, name)


def _particle_set(columns: dict[str, np.ndarray], metadata: Mapping[str, Any],
                  listed: list[str], name: str) -> ParticleSet:
    """The set, with its lattice keys found again; every error names the file."""
    try:
        ps = ParticleSet.from_metadata(columns, metadata, path=name)
    except FormatError:
        raise
    except (ValueError, TypeError, KeyError) as exc:
        raise FormatError(f"{name!r}: {exc}") from None
    keys = [key for key in ("site", "cell_index") if key in listed]
    if keys:
        from ..generate.keys import with_lattice_keys

        ps = with_lattice_keys(ps)
        if any(key not in ps.columns for key in keys):
            raise FormatError(f"{name!r}: lists the columns {keys}, but its positions are not "
                              "on the recorded net, so they cannot be found again")
    return ps


# --- running LAMMPS -----------------------------------------------------


class LammpsResult:
    """What LAMMPS saw: particle count, total mass, and per particle (by id) density and type."""

    def __init__(self, n: int, total_mass: float, ids: np.ndarray, rho: np.ndarray,
                 types: np.ndarray):
        self.n, self.total_mass, self.ids, self.rho, self.types = n, total_mass, ids, rho, types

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
    MissingExtraError
        If the lammps package is missing, naming the extra (an ImportError).
    """
    from ..extras import require

    # MPI first: importing lammps loads it (see _preload_mpi).
    _preload_mpi()
    module = require("lammps", "running LAMMPS", extra="lammps")
    LMP_STYLE_ATOM, LMP_TYPE_VECTOR, lammps = (module.LMP_STYLE_ATOM, module.LMP_TYPE_VECTOR,
                                               module.lammps)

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
    return LammpsResult(n, float(type_mass[types].sum()), ids[order], rho[order], types[order])
