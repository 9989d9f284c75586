"""What an installed ase_sph carries and registers: modules, package data, entry points.

Marked ``packaging``: CI runs ``pytest -m packaging`` against the installed
wheel, from outside the source tree, where these tests compare the wheel
with the checkout it was built from. On the source tree (an editable
install) they hold of that install. Those that start a new interpreter are
also marked slow (``-m packaging`` selects them all the same).
"""

import importlib.metadata
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest

import ase_sph

pytestmark = pytest.mark.packaging
pytest_plugins = ["pytester"]

ROOT = Path(__file__).parent.parent
SOURCE = ROOT / "ase_sph"
INSTALLED = Path(ase_sph.__file__).parent


def _files(package: Path) -> set[str]:
    return {p.relative_to(package).as_posix() for p in package.rglob("*")
            if p.is_file() and "__pycache__" not in p.parts}


def _declared_entry_points() -> dict[str, dict[str, str]]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    declared = dict(project["entry-points"])
    declared["console_scripts"] = project["scripts"]
    return declared


def test_every_file_of_the_package_is_installed():
    # Modules of every sub-package, and package data such as py.typed.
    missing = sorted(_files(SOURCE) - _files(INSTALLED))
    assert not missing, f"not in the installed package at {INSTALLED}: {missing}"
    assert (INSTALLED / "py.typed").is_file()


def test_the_distribution_is_this_version():
    assert importlib.metadata.version("ase_sph") == ase_sph.__version__


@pytest.mark.parametrize("group", ["ase.ioformats", "pytest11", "console_scripts"])
def test_entry_points_are_the_declared_ones_and_load(group):
    declared = _declared_entry_points()[group]
    found = {ep.name: ep for ep in importlib.metadata.distribution("ase_sph").entry_points
             if ep.group == group}
    assert {name: ep.value for name, ep in found.items()} == declared
    for ep in found.values():
        assert ep.load() is not None, ep


@pytest.mark.slow  # a new interpreter
def test_the_ase_sph_script_runs():
    scripts = Path(sysconfig.get_path("scripts"))
    script = next((p for p in (scripts / "ase-sph", scripts / "ase-sph.exe") if p.exists()), None)
    assert script is not None, f"no ase-sph script in {scripts}"
    result = subprocess.run([str(script), "--version"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == f"ase-sph {ase_sph.__version__}"


@pytest.mark.slow  # a new interpreter
def test_pytest_loads_the_plugin_by_its_entry_point(pytester):
    # No -p: a new pytest finds ase_sph.testing through the pytest11 entry point.
    pytester.makepyfile("""
        def test_fixture(fcc):
            assert len(fcc) == 4
    """)
    result = pytester.runpytest_subprocess("-q", "-p", "no:cacheprovider")
    result.assert_outcomes(passed=1)


@pytest.mark.slow  # a new interpreter
def test_python_m_ase_sph_runs():
    result = subprocess.run([sys.executable, "-m", "ase_sph", "--version"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == f"ase-sph {ase_sph.__version__}"
