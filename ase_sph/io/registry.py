"""The registry of particle-set formats, and ``read`` / ``write`` by name.

=============== ============== ======== =============================================
name            extensions     extra    what
=============== ============== ======== =============================================
extxyz          .extxyz .xyz            extended XYZ at full precision (ase.io reads it)
lammps-sph      .lmp .data              LAMMPS data file for atom_style sph + input .in
sph-vtu         .vtu           vtk      VTK XML points for ParaView (meshio)
sph-h5part      .h5part        hdf5     H5Part / HDF5 for ParaView (h5py)
sph-csv         .csv                    comma-separated columns with a commented header
swift-ic        .hdf5          hdf5     SWIFT / GADGET-4 HDF5 initial conditions (h5py)
phantom         .phantom       phantom  Phantom dump (sarracen) + ``<dump>.sph.json``
pysph-hdf5      .pysph-hdf5    hdf5     PySPH HDF5 output, one particle array a body
=============== ============== ======== =============================================

The table is :data:`FORMATS`, one :class:`Format` a row; it also holds what
ASE's ``ase.ioformats`` entry points declare (:mod:`ase_sph.io.ase_formats`
builds them from it). ASE imports that module on every ``import ase.io``,
so this one imports nothing at its top but the standard library and
:mod:`ase_sph.errors`; what reading and writing need is imported where it
is used. Running LAMMPS on a ``lammps-sph`` file needs the ``lammps`` extra.

Any other format ASE reads or writes works too, through the Atoms adapter
(:mod:`ase_sph.particles.atoms`). Every write is atomic (temporary files, then
renames) and refuses to replace an existing file unless ``force=True``.
"""

from __future__ import annotations

import importlib
import inspect
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Callable

from ..errors import FormatError, InputError
from .inputs import regular_input

if TYPE_CHECKING:
    from ..particles import ParticleSet

__all__ = ["FORMATS", "AseEntry", "Format", "format_names", "read", "resolve_format", "write",
           "writer_for"]


@dataclass(frozen=True)
class AseEntry:
    """A format as ASE's ``ase.ioformats`` entry point declares it.

    The fields of ``ase.utils.plugins.ExternalIOFormat``.

    Attributes
    ----------
    description : str
        What ``ase info --formats`` shows.
    code : str
        ASE's code: one image or many (``1``/``+``), a name or a file
        object (``S``/``F``) ...
    extensions : tuple of str
        The extensions ASE gives the format: none that ASE already owns
        (``.vtu``, ``.data``), which then need ``format=``.
    module : str
        The module holding ASE's ``read_<name>`` and ``write_<name>``.
    """

    description: str
    code: str = "1S"
    extensions: tuple[str, ...] = ()
    module: str = "ase_sph.io.ase_plugin"


@dataclass(frozen=True)
class Format:
    """A particle-set format: the module that writes and reads it, and what it needs.

    Attributes
    ----------
    name : str
        The format's name (``format=``).
    module : str
        Its module in :mod:`ase_sph.io`, with ``files(ps, target, **options)``
        and ``read(path)``.
    extensions : tuple of str
        The extensions that name it, without the dot.
    description : str
        One line.
    extra : str, optional
        The extra (``pip install "ase_sph[extra]"``) bringing the optional
        packages it needs; None if it needs none.
    ase : AseEntry, optional
        Its ``ase.ioformats`` entry point, if it has one.
    """

    name: str
    module: str
    extensions: tuple[str, ...]
    description: str
    extra: str | None = None
    ase: AseEntry | None = None

    @property
    def entry_point(self) -> str:
        """The attribute of :mod:`ase_sph.io.ase_formats` (and pyproject's entry point)."""
        return self.name.replace("-", "_")

    def require(self, module: str, purpose: str) -> ModuleType:
        """Import an optional package the format needs, or raise naming its extra.

        Raises
        ------
        MissingExtraError
            If ``module`` is missing; the message names :attr:`extra`.
        """
        # Here, not at the top: this module must stay light (see above).
        from ..extras import require

        return require(module, purpose, extra=self.extra)

    def _module(self):
        return importlib.import_module(f"ase_sph.io.{self.module}")

    def files(self, ps: ParticleSet, target: Path, **options):
        """``{path: write(temporary)}`` of every file the format writes for ``target``.

        Raises
        ------
        InputError
            For an option the format does not take.
        """
        files = self._module().files
        accepted = [p.name for p in inspect.signature(files).parameters.values()
                    if p.kind is inspect.Parameter.KEYWORD_ONLY]
        unknown = sorted(set(options) - set(accepted))
        if unknown:
            raise InputError(f"format {self.name!r} takes no options {unknown}"
                             + (f"; it takes {accepted}" if accepted else ""))
        return files(ps, target, **options)

    def read(self, path) -> ParticleSet:
        return self._module().read(path)


FORMATS: dict[str, Format] = {
    f.name: f
    for f in (
        Format("extxyz", "extxyz", ("extxyz", "xyz"), "extended XYZ, full precision"),
        Format("lammps-sph", "lammps", ("lmp", "data"), "LAMMPS data file, atom_style sph",
               ase=AseEntry("LAMMPS data file, atom_style sph (ase_sph)", extensions=("lmp",))),
        Format("sph-vtu", "vtu", ("vtu",), "VTK XML unstructured grid for ParaView",
               extra="vtk", ase=AseEntry("SPH particles as VTK XML points (ase_sph)")),
        Format("sph-h5part", "h5part", ("h5part",), "H5Part / HDF5 for ParaView",
               extra="hdf5", ase=AseEntry("SPH particles as H5Part / HDF5 (ase_sph)",
                                          extensions=("h5part",))),
        Format("sph-csv", "csvfile", ("csv",), "comma-separated columns",
               ase=AseEntry("SPH particles as comma-separated columns (ase_sph)")),
        # No extension in ASE: .hdf5 is HDF5 of any kind there.
        Format("swift-ic", "swift", ("hdf5",), "SWIFT / GADGET-4 HDF5 initial conditions",
               extra="hdf5", ase=AseEntry("SWIFT / GADGET-4 HDF5 initial conditions (ase_sph)")),
        Format("phantom", "phantom", ("phantom",), "Phantom dump (sarracen) + metadata",
               extra="phantom",
               ase=AseEntry("Phantom dump through sarracen, metadata beside it (ase_sph)",
                            extensions=("phantom",))),
        Format("pysph-hdf5", "pysph", ("pysph-hdf5",), "PySPH HDF5 output, one array a body",
               extra="hdf5",
               ase=AseEntry("PySPH HDF5 output, one particle array a body (ase_sph)",
                            extensions=("pysph-hdf5",))),
    )
}


def format_names() -> tuple[str, ...]:
    """Names of ase_sph's own formats."""
    return tuple(FORMATS)


def resolve_format(path: str | os.PathLike, format: str | None = None) -> Format:
    """The format named, or the one the file's extension names.

    Raises
    ------
    InputError
        For an unknown name, or an extension that names no format.
    """
    if format is not None:
        if format not in FORMATS:
            raise InputError(f"unknown format {format!r}; known formats: {', '.join(FORMATS)}")
        return FORMATS[format]
    suffix = Path(path).suffix.lower().lstrip(".")
    for fmt in FORMATS.values():
        if suffix in fmt.extensions:
            return fmt
    raise InputError(
        f"cannot tell the format of {str(path)!r} from its extension; pass format= "
        f"(one of {', '.join(FORMATS)})"
    )


def _ours(path: str | os.PathLike, format: str | None) -> Format | None:
    try:
        return resolve_format(path, format)
    except InputError:
        return None


def _ase_format(path: str | os.PathLike, format: str | None, *, for_writing: bool) -> str:
    from ase.io.formats import filetype, ioformats

    if format is None:
        try:
            format = filetype(os.fspath(path), read=not for_writing)
        except Exception:  # ASE's UnknownFileTypeError and friends
            raise InputError(
                f"cannot tell the format of {str(path)!r} from its name; pass format= "
                f"({', '.join(FORMATS)}, or any format ASE knows)"
            ) from None
    able = format in ioformats and (ioformats[format].can_write if for_writing
                                    else ioformats[format].can_read)
    if not able:
        verb = "write" if for_writing else "read"
        raise InputError(
            f"cannot {verb} format {format!r} ({str(path)!r}); ase_sph's formats: "
            f"{', '.join(FORMATS)}, or any format ASE can {verb}"
        )
    return str(format)


def writer_for(path: str | os.PathLike, format: str | None = None,
               **options) -> tuple[str, Callable[[ParticleSet, bool], list[Path]]]:
    """The format's name and ``write(ps, force)``, resolved before any work is done.

    ase_sph's formats first; any other format ASE writes goes through
    :meth:`ase_sph.ParticleSet.to_atoms`.

    Raises
    ------
    InputError
        If no format can be told or written.
    """
    from .atomic import atomic_write, atomic_write_files

    ours = _ours(path, format)
    if ours is not None:
        return ours.name, lambda ps, force: atomic_write_files(
            ours.files(ps, Path(path), **options), force=force)
    name = _ase_format(path, format, for_writing=True)
    if options:
        raise InputError(f"ASE's format {name!r} takes no ase_sph options {sorted(options)}")

    def write_with_ase(ps: ParticleSet, force: bool) -> list[Path]:
        atoms = ps.to_atoms()
        return [atomic_write(path, lambda tmp: _write_checked(tmp, atoms, name, ps), force=force)]

    return name, write_with_ase


def _write_checked(temporary: str, atoms, name: str, ps: ParticleSet) -> None:
    """Write with ASE, read the file back, and refuse it if a column was dropped.

    Many of ASE's formats keep positions only; a set written short is worse
    than no file.
    """
    import ase.io
    from ase.io.formats import ioformats

    from ..particles.metadata import atoms_key

    try:
        ase.io.write(temporary, atoms, format=name)
    except Exception as exc:  # ASE's writers raise many types for what they cannot hold
        raise FormatError(f"ASE's {name!r} writer cannot write this set: {exc}") from None
    if not ioformats[name].can_read:
        raise FormatError(f"ASE cannot read {name!r} back, so ase_sph cannot tell what it "
                          f"keeps; write one of {', '.join(FORMATS)}")
    try:
        back = ase.io.read(temporary, format=name)
    except Exception as exc:  # as above, for ASE's readers
        raise FormatError(f"ASE cannot read back the {name!r} file it wrote: {exc}") from None
    back = back[-1] if isinstance(back, list) else back
    dropped = [column for column in ps.columns
               if column not in ("positions", "masses") and atoms_key(column) not in back.arrays]
    if "masses" not in back.arrays:
        dropped.insert(0, "masses")
    if dropped:
        raise FormatError(f"ASE's format {name!r} would drop the columns {dropped}; write one "
                          f"of {', '.join(FORMATS)} (extxyz keeps everything)")


def write(path: str | os.PathLike, ps: ParticleSet, *, format: str | None = None,
          force: bool = False, **options) -> list[Path]:
    """Write a particle set atomically, in ASE's argument order; return the files written.

    Parameters
    ----------
    path : str or path-like
        The target; the format comes from its extension unless ``format``
        names it.
    ps : ParticleSet
        The set.
    format : str, optional
        One of :func:`format_names`, or any format ASE writes.
    force : bool
        Replace existing files; without it nothing existing is touched.
    **options
        Options of the format (``kernel=`` for ``lammps-sph``: its cut-off).

    Raises
    ------
    FileExistsInputError
        If a target exists and ``force`` is false.
    InputError
        If the format cannot be told or cannot hold the set.
    """
    from ..particles import ParticleSet

    if isinstance(path, ParticleSet):
        warnings.warn("write(ps, path) is deprecated; use write(path, ps) (ASE's order)",
                      DeprecationWarning, stacklevel=2)
        path, ps = ps, path  # type: ignore[assignment]
    if not isinstance(ps, ParticleSet):
        raise InputError(f"write needs a ParticleSet, got {type(ps).__name__}")
    return writer_for(path, format, **options)[1](ps, force)


def read(path: str | os.PathLike, *, format: str | None = None) -> ParticleSet:
    """Read a particle set from any of ase_sph's formats, or any that ASE reads.

    Raises
    ------
    FormatError
        If the file is malformed, truncated or not a particle set (names the file).
    InputError
        If the format cannot be told.
    FileNotFoundError
        If the file does not exist.
    """
    if not Path(path).exists():
        raise FileNotFoundError(f"cannot read {str(path)!r}: no such file")
    # Before any reader opens it: a FIFO would block it, a device feed it forever.
    regular_input(path, "particle file")
    ours = _ours(path, format)
    if ours is not None:
        return ours.read(path)
    from .extxyz import read_with_ase

    return read_with_ase(path, _ase_format(path, format, for_writing=False))

