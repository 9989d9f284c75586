"""Every notebook runs top to bottom at small sizes, and is committed without bulky outputs.

Running them is slow (a kernel each): marked ``slow`` and ``notebooks``, so
``pytest -m notebooks`` runs just them.
"""

import json
import os
import shutil
from pathlib import Path

import pytest
from conftest import optional

ROOT = Path(__file__).parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def test_the_notebooks_are_there():
    assert [p.stem for p in NOTEBOOKS] == [
        "01_nets_and_shells", "02_fill_and_mass_consistency", "03_kernels_and_h", "04_export",
        "05_dam_break", "06_mesh_part",
    ]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_committed_without_bulky_outputs(path):
    # The file's own JSON (nbformat's import alone takes seconds); version 4, as nbformat reads it.
    notebook = json.loads(path.read_text(encoding="utf-8"))
    assert notebook["nbformat"] == 4, f"{path.name} is nbformat {notebook['nbformat']}"
    size = sum(len(str(cell.get("outputs", ""))) for cell in notebook["cells"])
    assert size < 50_000, f"{path.name} carries {size} characters of outputs"


@pytest.mark.slow
@pytest.mark.notebooks
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path, monkeypatch):
    nbformat = optional("nbformat")
    nbclient = optional("nbclient")
    optional("ipykernel")
    optional("matplotlib")
    monkeypatch.setenv("ASE_SPH_NOTEBOOK_SMALL", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    # The kernel imports this checkout's ase_sph, whatever the environment has installed.
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]))
    # The notebooks read their data as "data/..." beside them; they run in tmp_path.
    if (ROOT / "notebooks" / "data").is_dir():
        shutil.copytree(ROOT / "notebooks" / "data", tmp_path / "data")
    notebook = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(notebook, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()  # raises CellExecutionError, naming the cell, if one fails
    errors = [o for c in notebook.cells for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors
