"""ase_sph's formats for ASE's ``ase.ioformats`` entry point.

ASE imports this module on every ``import ase.io``: it imports nothing but
ASE's tiny plugin type and the format table (:mod:`ase_sph.io.registry`,
itself light at import), and makes one ``ExternalIOFormat`` of each row
with an ASE entry, under the name pyproject's entry points give
(``lammps_sph``, ``sph_vtu`` ...). The work is in :mod:`ase_sph.io.ase_plugin`.
"""

from ase.utils.plugins import ExternalIOFormat

from .registry import FORMATS, AseEntry


def _external(entry: AseEntry) -> ExternalIOFormat:
    return ExternalIOFormat(desc=entry.description, code=entry.code, module=entry.module,
                            ext=list(entry.extensions) if entry.extensions else None)


# Set as module attributes, where the entry points name them.
globals().update({fmt.entry_point: _external(fmt.ase) for fmt in FORMATS.values()
                  if fmt.ase is not None})


def __getattr__(name: str):
    # ASE's plugin listing (ase info --formats) looks for read_<format> and
    # write_<format> here, in the entry point's own module; they load on
    # that first use only, so that import ase.io stays light.
    if name.startswith(("read_", "write_")):
        import importlib

        return getattr(importlib.import_module("ase_sph.io.ase_plugin"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
