"""Optional dependencies: one check, one error that names the extra and the pip command.

``import ase_sph`` stays light (ASE imports it on every ``import ase.io``),
so every optional package is imported where it is used, through
:func:`require`.
"""

from __future__ import annotations

import importlib
import importlib.util
from types import ModuleType

from .errors import InputError

__all__ = ["EXTRAS", "MissingExtraError", "require"]

#: The extra of ``pip install "ase_sph[extra]"`` that brings each optional package.
EXTRAS = {"meshio": "vtk", "h5py": "hdf5", "matplotlib": "plot", "lammps": "lammps",
          "swiftsimio": "swift", "sarracen": "phantom", "sklearn": "phantom",
          "pysph": "pysph", "trimesh": "mesh", "igl": "mesh", "embreex": "mesh",
          "zarr": "scale", "dask": "scale", "distributed": "scale"}


class MissingExtraError(ImportError, InputError):
    """An optional package is not installed; the message names the extra to install.

    An ImportError, as Python's own; an InputError too, because the store
    reported a missing package as one before there was one check.
    """


def require(module: str, purpose: str, *, extra: str | None = None) -> ModuleType:
    """Import ``module``, or raise MissingExtraError naming the extra that brings it.

    Parameters
    ----------
    module : str
        The dotted name to import (``"h5py"``, ``"scipy.ndimage"``).
    purpose : str
        What needs it, to start the message (``"writing sph-vtu"``).
    extra : str, optional
        The extra to name; by default :data:`EXTRAS`' entry for the
        module's top-level package, else the package itself.

    Raises
    ------
    MissingExtraError
        If the module cannot be found.
    """
    top = module.partition(".")[0]
    if extra is None:
        extra = EXTRAS.get(top, top)
    if importlib.util.find_spec(top) is None or importlib.util.find_spec(module) is None:
        raise MissingExtraError(f'{purpose} needs {module}: pip install "ase_sph[{extra}]"',
                                name=module)
    return importlib.import_module(module)
