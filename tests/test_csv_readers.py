"""The csv is read by pandas.read_csv and sarracen.read_csv with their default arguments.

ase_sph's own reader still gets back every column, its dtype and the
provenance from the same file, and reads files of the old commented layout.
"""

import numpy as np
import pytest

import ase_sph
from ase_sph import ParticleSet, Sphere, fill, net
from ase_sph.io._columns import file_metadata, flatten
from ase_sph.io._text import metadata_to_json
from conftest import optional

FLAT = ["x", "y", "z", "mass", "h", "rho", "volume", "site", "cell_i", "cell_j", "cell_k"]


@pytest.fixture
def ps():
    return fill(Sphere([0, 0, 0], 0.004), net("fcc", spacing=1e-3), density=7850.0)


@pytest.fixture
def written(ps, tmp_path):
    target = tmp_path / "set.csv"
    ps.write(target)
    return target


def _check_values(frame, ps):
    # pandas' default float parser may be an ulp off 17 digits; ase_sph's own reader is not.
    np.testing.assert_allclose(frame[["x", "y", "z"]].to_numpy(), ps.positions, rtol=1e-15, atol=0)
    np.testing.assert_allclose(frame["mass"].to_numpy(), ps.masses, rtol=1e-15, atol=0)
    np.testing.assert_allclose(frame["h"].to_numpy(), ps.h, rtol=1e-15, atol=0)
    np.testing.assert_array_equal(frame["rho"].to_numpy(), ps.density)
    np.testing.assert_array_equal(frame["site"].to_numpy(), ps.columns["site"])
    np.testing.assert_array_equal(frame[["cell_i", "cell_j", "cell_k"]].to_numpy(),
                                  ps.columns["cell_index"])


def test_pandas_reads_it_with_default_arguments(ps, written):
    pandas = optional("pandas")
    frame = pandas.read_csv(written)
    assert len(frame) == len(ps)
    assert list(frame.columns[:-1]) == FLAT
    # Every particle column is numbers; the metadata column has no values.
    assert all(frame[name].dtype.kind in "if" for name in FLAT)
    assert frame.columns[-1].startswith("sph_metadata:")
    assert frame[frame.columns[-1]].isna().all()
    _check_values(frame, ps)


def test_sarracen_reads_it_and_finds_the_sph_columns(ps, written):
    sarracen = optional("sarracen")
    frame = sarracen.read_csv(written)
    assert len(frame) == len(ps)
    found = (frame.xcol, frame.ycol, frame.zcol, frame.hcol, frame.mcol, frame.rhocol)
    assert found == ("x", "y", "z", "h", "mass", "rho")
    _check_values(frame, ps)


def test_ase_sph_still_reads_metadata_and_provenance(ps, written):
    back = ParticleSet.read(written)
    assert list(back.columns) == list(ps.columns)
    for name, column in ps.columns.items():
        assert back.columns[name].dtype == column.dtype, name
        np.testing.assert_array_equal(back.columns[name], column, err_msg=name)
    assert back.provenance.single.domain_text == ps.provenance.single.domain_text
    assert back.lattice == "fcc" and back.spacing == ps.spacing
    assert back.consistent_mass == ps.consistent_mass


def test_an_empty_set_is_a_header_pandas_reads(ps, tmp_path):
    pandas = optional("pandas")
    empty = ps[ps.positions[:, 0] > 1.0]
    target = tmp_path / "empty.csv"
    empty.write(target)
    frame = pandas.read_csv(target)
    assert len(frame) == 0 and list(frame.columns[:-1]) == FLAT
    back = ParticleSet.read(target)
    assert len(back) == 0 and back.provenance.single.domain_text == ps.provenance.single.domain_text


def test_vector_user_columns_and_species_reach_pandas(ps, tmp_path):
    pandas = optional("pandas")
    n = len(ps)
    rich = ps.with_columns(velocity=np.outer(np.arange(n), [1.0, -2.0, 0.5]),
                           tracer=np.arange(n) * 0.25, numbers=np.where(np.arange(n) % 2, 8, 1))
    target = tmp_path / "rich.csv"
    rich.write(target)
    frame = pandas.read_csv(target)
    np.testing.assert_array_equal(frame["vy"].to_numpy(), -2.0 * np.arange(n))
    np.testing.assert_array_equal(frame["tracer"].to_numpy(), np.arange(n) * 0.25)
    np.testing.assert_array_equal(frame["numbers"].to_numpy(), np.where(np.arange(n) % 2, 8, 1))
    back = ParticleSet.read(target)
    assert back.to_atoms().get_chemical_symbols()[:2] == ["H", "O"]


def test_a_file_of_the_old_commented_layout_is_still_read(ps, tmp_path):
    flat = flatten(ps)
    rows = np.column_stack([np.asarray(a, dtype=np.float64) for a in flat.values()])
    lines = ["# ase_sph particle set " + metadata_to_json(file_metadata(ps)),
             "# units: any consistent system; x/y/z: length",
             ",".join(flat)]
    lines += [",".join("%.17g" % value for value in row) for row in rows]
    target = tmp_path / "old.csv"
    target.write_text("\n".join(lines) + "\n")
    back = ase_sph.io.read(target)
    for name, column in ps.columns.items():
        np.testing.assert_array_equal(back.columns[name], column, err_msg=name)
    assert back.provenance.single.domain_text == ps.provenance.single.domain_text
