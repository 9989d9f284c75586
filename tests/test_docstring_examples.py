"""The Examples sections of the docstrings run, and say what they print."""

import doctest
import importlib

import pytest

MODULES = ["ase_sph.lattice.nets", "ase_sph.lattice.shells", "ase_sph.generate.fill", "ase_sph.lattice.symmetry"]


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # spglib's, inside its calls
@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.attempted > 0, f"{name} has no examples to run"
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} failed"
