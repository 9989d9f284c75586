import sys
from pathlib import Path

# The reference computations in brute.py are a helper module, not a test.
sys.path.insert(0, str(Path(__file__).parent))

from hypothesis import HealthCheck, settings  # noqa: E402

# HYPOTHESIS_PROFILE=thorough for a long hunt; the default keeps CI quick.
settings.register_profile(
    "default", max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile(
    "thorough", max_examples=2000, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(__import__("os").environ.get("HYPOTHESIS_PROFILE", "default"))

#: The extra of pyproject.toml that brings each optional module a test imports.
EXTRAS = {
    "trimesh": "mesh", "igl": "mesh",
    "meshio": "vtk",
    "h5py": "hdf5",
    "lammps": "lammps",
    "matplotlib": "plot",
    "nbformat": "notebooks", "nbclient": "notebooks", "ipykernel": "notebooks",
    "swiftsimio": "swift",
    "sarracen": "phantom", "pandas": "phantom",
    "pysph": "pysph",
    "distributed": "scale", "dask": "scale", "zarr": "scale",
    "markdown_it": "docs",
}


def optional(module: str):
    """Import an optional dependency, or skip naming its extra.

    CI sets ASE_SPH_REQUIRE_OPTIONAL=1 to fail instead of skipping.
    """
    import importlib

    import pytest

    extra = EXTRAS[module.split(".")[0]]  # a module missing here is a test's mistake
    if __import__("os").environ.get("ASE_SPH_REQUIRE_OPTIONAL") == "1":
        return importlib.import_module(module)
    return pytest.importorskip(
        module, reason=f"needs the {extra!r} extra (pip install \"ase_sph[{extra}]\"): "
                       f"{module} is not installed")


import pytest  # noqa: E402


@pytest.fixture
def small_mesh_grid(monkeypatch):
    """Meshes classify far points on a grid of 2**16 voxels, not the shipped 2**22.

    For tests whose subject is not the grid: the grid only decides points far
    from the surface at once, and every answer near it is exact either way;
    a 2**22 grid costs about 0.5 s a mesh.
    """
    voxels = pytest.importorskip("ase_sph.domains.mesh.voxels")
    monkeypatch.setattr(voxels, "GRID_VOXELS", 2**16)
