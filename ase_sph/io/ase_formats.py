"""ase_sph's formats for ASE's ``ase.ioformats`` entry point.

ASE imports this module on every ``import ase.io``: it imports nothing but
ASE's tiny plugin type. The work is in :mod:`ase_sph.io.ase_plugin`.
"""

from ase.utils.plugins import ExternalIOFormat

_MODULE = "ase_sph.io.ase_plugin"

# No extension ASE already owns (.vtu, .data): those need format= explicitly.
# swift-ic claims no extension in ASE: .hdf5 is HDF5 of any kind there.
lammps_sph = ExternalIOFormat(desc="LAMMPS data file, atom_style sph (ase_sph)", code="1S",
                              module=_MODULE, ext=["lmp"])
sph_vtu = ExternalIOFormat(desc="SPH particles as VTK XML points (ase_sph)", code="1S",
                           module=_MODULE)
sph_h5part = ExternalIOFormat(desc="SPH particles as H5Part / HDF5 (ase_sph)", code="1S",
                              module=_MODULE, ext=["h5part"])
sph_csv = ExternalIOFormat(desc="SPH particles as comma-separated columns (ase_sph)", code="1S",
                           module=_MODULE)
swift_ic = ExternalIOFormat(desc="SWIFT / GADGET-4 HDF5 initial conditions (ase_sph)",
                            code="1S", module=_MODULE)
phantom = ExternalIOFormat(desc="Phantom dump through sarracen, metadata beside it (ase_sph)",
                           code="1S", module=_MODULE, ext=["phantom"])
pysph_hdf5 = ExternalIOFormat(desc="PySPH HDF5 output, one particle array a body (ase_sph)",
                              code="1S", module=_MODULE, ext=["pysph-hdf5"])


def __getattr__(name: str):
    # ASE's plugin listing (ase info --formats) looks for read_<format> and
    # write_<format> here, in the entry point's own module; they load on
    # that first use only, so that import ase.io stays light.
    if name.startswith(("read_", "write_")):
        import importlib

        return getattr(importlib.import_module(_MODULE), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

