"""Optional dependencies, checked with an error that names the extra."""

from __future__ import annotations

import importlib
import importlib.util

EXTRAS = {"meshio": "vtk", "h5py": "hdf5", "matplotlib": "plot", "lammps": "lammps",
          "swiftsimio": "swift", "sarracen": "phantom", "sklearn": "phantom",
          "pysph": "pysph", "trimesh": "mesh", "igl": "mesh"}


def require(module: str, purpose: str):
    """Import ``module`` or raise ImportError naming the extra that brings it."""
    if importlib.util.find_spec(module) is None:
        extra = EXTRAS.get(module, module)
        raise ImportError(f'{purpose} needs {module}: pip install "ase_sph[{extra}]"')
    return importlib.import_module(module)
