import math

import numpy as np
import pytest

from conftest import optional
from ase_sph import Box, FormatError, InputError, LammpsExportError, Sphere, fill, net
from ase_sph.io import registry
from ase_sph.io.lammps import MAX_TYPES, UNIT_STYLES, input_path, run_lammps
from ase_sph.particles import ParticleSet
from ase_sph.sph.sums import summation_density


def test_data_file_layout(tmp_path):
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=2.0)
    target = tmp_path / "block.lmp"
    ps.write(target)
    text = target.read_text().splitlines()
    assert "27 atoms" in text and "1 atom types" in text
    atoms_at = text.index("Atoms # sph")
    first = text[atoms_at + 2].split()
    assert first[:5] == ["1", "1", "2", "0", "1"]  # id type rho esph cv
    np.testing.assert_allclose([float(x) for x in first[5:]], ps.positions[0])
    script = input_path(target).read_text()
    assert "pair_style      sph/rhosum 1" in script
    # The cut-off is LAMMPS's h, the support radius 2h = 2 * 1.5 c.
    assert "pair_coeff      1 1 3\n" in script
    assert "boundary        f f f" in script


def test_one_type_per_mass_and_h(tmp_path):
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=2.0)
    masses = np.where(ps.positions[:, 0] < 1.5, 1.0, 3.0)
    h = np.where(ps.positions[:, 2] < 1.5, 1.5, 1.6)
    mixed = ParticleSet({"positions": ps.positions, "masses": masses, "h": h,
                         "rho": np.full(len(ps), 2.0)})
    target = tmp_path / "mixed.lmp"
    mixed.write(target)
    assert "4 atom types" in target.read_text()
    script = input_path(target).read_text()
    assert script.count("pair_coeff") == 10
    back = ParticleSet.read(target)
    np.testing.assert_array_equal(back.masses, masses)
    np.testing.assert_array_equal(back.h, h)


def test_too_many_types_is_refused(tmp_path):
    n = MAX_TYPES + 1
    ps = ParticleSet({"positions": np.arange(3 * n, dtype=float).reshape(n, 3),
                      "masses": np.arange(1, n + 1, dtype=float), "h": np.ones(n),
                      "rho": np.ones(n)})
    with pytest.raises(InputError, match=f"{n} distinct \\(type, mass, h\\) triples"):
        ps.write(tmp_path / "x.lmp")


def test_too_many_combinations_of_few_masses_and_h_are_refused(tmp_path):
    # 11 masses and 10 h, every pair: 110 triples, though each column has at most 11 values.
    n = 110
    k = np.arange(n)
    ps = ParticleSet({"positions": np.arange(3 * n, dtype=float).reshape(n, 3),
                      "masses": 1.0 + k % 11, "h": 1.0 + (k // 11) * 0.1, "rho": np.ones(n)})
    with pytest.raises(InputError, match="110 distinct \\(type, mass, h\\) triples"):
        ps.write(tmp_path / "x.lmp")


def _reference_types(ps):
    """Atom types as np.unique of the (type, mass, h) rows numbers them."""
    kinds = np.asarray(ps.columns["type"]) if "type" in ps.columns else np.zeros(len(ps))
    rows = np.column_stack([kinds, ps.masses, ps.h])
    unique, inverse = np.unique(rows, axis=0, return_inverse=True)
    return unique, np.asarray(inverse).reshape(-1) + 1


def test_atom_types_are_numbered_as_the_sorted_triples():
    from ase_sph.io.lammps import _types

    rng = np.random.default_rng(7)
    n = 500
    ps = ParticleSet({"positions": rng.random((n, 3)), "masses": rng.choice([3.0, 1.0, 2.5], n),
                      "h": rng.choice([0.2, 0.1], n), "rho": np.ones(n),
                      "type": rng.choice([4, 0, 2], n)})
    unique, types = _types(ps)
    expected_unique, expected_types = _reference_types(ps)
    assert len(expected_unique) == 18
    np.testing.assert_array_equal(unique, expected_unique)
    np.testing.assert_array_equal(types, expected_types)


def test_a_fill_needs_no_sort_for_its_atom_types(tmp_path, monkeypatch):
    from ase_sph.io import lammps

    ps = fill(Box([0, 0, 0], [6, 6, 6]), net("cubic", spacing=1.0), density=2.0)

    def refuse(*args, **kwargs):
        raise AssertionError("np.unique sorted a column of one value")

    # Uniform masses and h (one value, stored once) and no type column: one atom type.
    monkeypatch.setattr(lammps.np, "unique", refuse)
    unique, types = lammps._types(ps)
    monkeypatch.undo()
    np.testing.assert_array_equal(unique, [[0.0, ps.masses[0], ps.h[0]]])
    assert types.shape == (len(ps),) and (types == 1).all()


def test_non_orthogonal_periodic_cell_is_refused(tmp_path):
    from ase.build import bulk

    from ase_sph import particles_from_atoms

    ps = particles_from_atoms(bulk("Cu", "fcc", a=3.6), density=1.0)
    assert int(ps.columns["numbers"][0]) == 29  # a data file carries the species
    with pytest.raises(InputError, match="orthogonal, axis-aligned cells only"):
        ps.write(tmp_path / "x.lmp")


def test_data_file_must_not_end_in_in(tmp_path):
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=2.0)
    with pytest.raises(InputError, match="must not end in .in"):
        registry.write(tmp_path / "x.in", ps, format="lammps-sph")


def test_missing_input_script_is_named(tmp_path):
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=2.0)
    target = tmp_path / "x.lmp"
    ps.write(target)
    input_path(target).unlink()
    with pytest.raises(InputError, match="input script .*x.in.* is missing"):
        ParticleSet.read(target)


@pytest.mark.parametrize("periodic", [False, True])
def test_lammps_reads_it_and_sums_the_same_density(tmp_path, periodic):
    optional("lammps")
    atoms = net("fcc", spacing=1e-3)
    if periodic:
        a = math.sqrt(2) * 1e-3
        ps = fill(Box([0, 0, 0], [4 * a, 3 * a, 3 * a]), atoms, density=7850.0, periodic=True)
    else:
        ps = fill(Sphere([0, 0, 0], 0.0045), atoms, density=7850.0)
    target = tmp_path / "set.lmp"
    ps.write(target)
    result = run_lammps(target)
    assert result.n == len(ps)
    assert result.total_mass == pytest.approx(ps.total_mass, rel=1e-13)
    np.testing.assert_array_equal(result.ids, np.arange(1, len(ps) + 1))
    ours = summation_density(ps, kernel="lammps_quadric")
    np.testing.assert_allclose(result.rho, ours, rtol=1e-12)
    # LAMMPS's sph/rhosum does not sum Lucy's kernel: the two differ.
    lucy = summation_density(ps, kernel="lucy")
    assert np.abs(result.rho / lucy - 1).max() > 3e-4


# --- periodic sets away from the origin (defect 13) ---------------------

_A = math.sqrt(2) * 1e-3  # fcc cube edge at spacing 1 mm


def _periodic_away(lo=(3.0, -2.0, 0.5)):
    lo = np.asarray(lo)
    return fill(Box(lo, lo + [4 * _A, 3 * _A, 3 * _A]), net("fcc", spacing=1e-3),
                density=7850.0, periodic=True)


def _box_bounds(target):
    lines = target.read_text().splitlines()
    bounds = [line.split() for line in lines if line.split()[2:3] in (["xlo"], ["ylo"], ["zlo"])]
    return np.array([[float(a), float(b)] for a, b, *_ in bounds])


def test_a_periodic_set_away_from_the_origin_is_not_moved(tmp_path):
    ps = _periodic_away()
    target = tmp_path / "away.lmp"
    ps.write(target)
    bounds = _box_bounds(target)
    # The box is the set's own cell: the fill box's lo, one cell length on.
    np.testing.assert_array_equal(bounds[:, 0], [3.0, -2.0, 0.5])
    np.testing.assert_array_equal(bounds[:, 1], bounds[:, 0] + np.diag(ps.cell))
    back = ParticleSet.read(target)
    np.testing.assert_array_equal(back.positions, ps.positions)
    np.testing.assert_array_equal(back.cell, ps.cell)
    assert list(back.columns) == list(ps.columns)


def test_lammps_sums_the_same_density_away_from_the_origin(tmp_path):
    optional("lammps")
    ps = _periodic_away()
    target = tmp_path / "away.lmp"
    ps.write(target)
    result = run_lammps(target)
    assert result.n == len(ps)
    np.testing.assert_allclose(result.rho, summation_density(ps, kernel="lammps_quadric"),
                               rtol=1e-12)


def test_a_periodic_set_without_a_domain_keeps_its_positions(tmp_path):
    rng = np.random.default_rng(0)
    positions = rng.uniform(0.0, 1.0, (20, 3)) + [3.0, -7.0, 0.25]
    ps = ParticleSet({"positions": positions, "masses": np.ones(20), "h": np.full(20, 0.3),
                      "rho": np.ones(20)}, cell=np.eye(3) * 1.5)
    target = tmp_path / "bare.lmp"
    ps.write(target)
    bounds = _box_bounds(target)
    assert (bounds[:, 0] <= positions.min(axis=0)).all()
    assert (positions.max(axis=0) < bounds[:, 1]).all()
    np.testing.assert_array_equal(bounds[:, 1] - bounds[:, 0], [1.5, 1.5, 1.5])
    back = ParticleSet.read(target)
    np.testing.assert_array_equal(back.positions, positions)
    np.testing.assert_array_equal(back.cell, ps.cell)


def test_a_periodic_set_wider_than_its_cell_is_refused(tmp_path):
    positions = np.array([[0.0, 0, 0], [1.2, 0.5, 0.5]])
    ps = ParticleSet({"positions": positions, "masses": np.ones(2), "h": np.ones(2),
                      "rho": np.ones(2)}, cell=np.eye(3))
    with pytest.raises(LammpsExportError, match="spans 1.2 along x, more than its cell"):
        ps.write(tmp_path / "wide.lmp")
    assert not (tmp_path / "wide.lmp").exists()


# --- h, support and columns on reading (defect 14) -----------------------


def test_quintic_spline_reads_back_the_exact_h(tmp_path):
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=2.0, h=0.1)
    assert (3.0 * 0.1) / 3.0 != 0.1  # H / support alone would not give h back
    target = tmp_path / "quintic.lmp"
    ps.write(target, kernel="quintic_spline")
    script = input_path(target).read_text()
    assert f"pair_coeff      1 1 {3.0 * 0.1!r}\n" in script  # the cut-off is 3h
    assert "neighbor        0.030000000000000006 bin" in script
    back = ParticleSet.read(target)
    np.testing.assert_array_equal(back.h, ps.h)
    assert back.h.dtype == np.float64


def test_the_support_comes_from_the_header(tmp_path):
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=2.0, h=0.1)
    target = tmp_path / "quintic.lmp"
    ps.write(target, kernel="quintic_spline")
    # Without the recorded types only the cut-off and the header's support give h.
    _edit_header(target, lambda header: header.pop("sph_lammps_types"),
                 columns=lambda columns: columns.pop("type", None))
    back = ParticleSet.read(target)
    np.testing.assert_allclose(back.h, 0.1, rtol=1e-15)


def test_an_edited_cut_off_wins_over_the_recorded_h(tmp_path):
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=2.0)
    target = tmp_path / "edited.lmp"
    ps.write(target)
    script = input_path(target)
    script.write_text(script.read_text().replace("pair_coeff      1 1 3\n",
                                                 "pair_coeff      1 1 4\n"))
    np.testing.assert_array_equal(ParticleSet.read(target).h, 2.0)


def _edit_header(target, edit, *, columns=None):
    import json

    from ase_sph.particles.metadata import decode_json, encode_json

    lines = target.read_text().split("\n")
    magic = "ase_sph particle set "
    header = json.loads(lines[0][len(magic):])
    edit(header)
    if columns is not None:
        listed = decode_json(header["sph_columns"])
        columns(listed)
        header["sph_columns"] = encode_json(listed)
    lines[0] = magic + json.dumps(header, separators=(",", ":"))
    target.write_text("\n".join(lines))


def test_a_header_listing_a_column_the_file_cannot_hold_is_refused(tmp_path):
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=2.0)
    target = tmp_path / "listed.lmp"
    ps.write(target)
    _edit_header(target, lambda header: None,
                 columns=lambda columns: columns.update(velocity=["float64", 3]))
    with pytest.raises(FormatError, match=r"lists the columns \['velocity'\]"):
        ParticleSet.read(target)


def test_non_zero_esph_is_refused_not_dropped(tmp_path):
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=2.0)
    target = tmp_path / "esph.lmp"
    ps.write(target)
    lines = target.read_text().split("\n")
    row = lines.index("Atoms # sph") + 2
    fields = lines[row].split()
    fields[3] = "5.5"
    lines[row] = " ".join(fields)
    target.write_text("\n".join(lines))
    with pytest.raises(FormatError, match="esph"):
        ParticleSet.read(target)


# --- input scripts, atom types and ids, names, units (defect 20) ---------


def _written(tmp_path, name="x.lmp", **options):
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=2.0)
    target = tmp_path / name
    ps.write(target, **options)
    return ps, target


@pytest.mark.parametrize("old, new, message", [
    ("pair_coeff      1 1 3", "pair_coeff      * * 3", r"'\*'"),
    ("pair_coeff      1 1 3", "pair_coeff      1 1 3\npair_coeff      2 2 3", "type '2'"),
    ("pair_coeff      1 1 3", "pair_coeff      1 1 three", "'three'"),
    ("pair_coeff      1 1 3", "pair_coeff      1 1 nan", "'nan'"),
    ("pair_coeff      1 1 3", "pair_coeff      1 1", "pair_coeff"),
    ("units           si", "units           electron", "'electron'"),
    ("units           si", "units           cgs", "'cgs'"),
    ("units           si\n", "", "'lj'"),
])
def test_a_bad_input_script_is_a_format_error_naming_it(tmp_path, old, new, message):
    _, target = _written(tmp_path)
    script = input_path(target)
    text = script.read_text()
    assert old in text
    script.write_text(text.replace(old, new))
    with pytest.raises(FormatError, match=message) as caught:
        ParticleSet.read(target)
    assert str(script) in str(caught.value)


def _edit_atoms(target, column, value, row=0):
    lines = target.read_text().split("\n")
    at = lines.index("Atoms # sph") + 2 + row
    fields = lines[at].split()
    fields[column] = value
    lines[at] = " ".join(fields)
    target.write_text("\n".join(lines))


@pytest.mark.parametrize("column, value, message", [
    (1, "0", "type 0"),
    (1, "-1", "type -1"),
    (1, "2", "type 2"),
    (1, "1.5", "type 1.5"),
    (0, "2", "duplicate atom id 2"),
    (0, "0", "atom id 0"),
])
def test_bad_atom_types_and_ids_are_refused(tmp_path, column, value, message):
    _, target = _written(tmp_path)
    _edit_atoms(target, column, value)
    with pytest.raises(FormatError, match=message) as caught:
        ParticleSet.read(target)
    assert str(target) in str(caught.value)


@pytest.mark.parametrize("name", ["with space #1 $x.lmp", "tab\tand&.lmp"])
def test_the_data_file_name_is_quoted_and_lammps_reads_it(tmp_path, name):
    optional("lammps")
    ps, target = _written(tmp_path, name)
    assert f'read_data       "{name}"\n' in input_path(target).read_text()
    result = run_lammps(target)
    assert result.n == len(ps)
    assert result.total_mass == pytest.approx(ps.total_mass, rel=1e-13)
    np.testing.assert_array_equal(ParticleSet.read(target).positions, ps.positions)


def test_a_name_with_a_double_quote_is_single_quoted(tmp_path):
    optional("lammps")
    ps, target = _written(tmp_path, 'say "x".lmp')
    assert "read_data       'say \"x\".lmp'\n" in input_path(target).read_text()
    assert run_lammps(target).n == len(ps)


@pytest.mark.parametrize("name, message", [
    ("données.lmp", "non-ASCII"),
    ("both'\".lmp", "both single and double quotes"),
    ("new\nline.lmp", "control character"),
])
def test_a_name_lammps_cannot_read_is_refused(tmp_path, name, message):
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=2.0)
    with pytest.raises(LammpsExportError, match=message):
        ps.write(tmp_path / name)
    assert not list(tmp_path.iterdir())


def test_a_non_ascii_directory_is_fine(tmp_path):
    optional("lammps")
    folder = tmp_path / "données"
    folder.mkdir()
    ps, target = _written(folder)
    assert run_lammps(target).n == len(ps)


@pytest.mark.parametrize("units", UNIT_STYLES)
def test_units_are_written_recorded_and_kept(tmp_path, units):
    ps, target = _written(tmp_path, units=units)
    assert f"units           {units}\n" in input_path(target).read_text()
    assert f'"sph_lammps_units":"{units}"' in target.read_text().splitlines()[0]
    np.testing.assert_array_equal(ParticleSet.read(target).positions, ps.positions)


def test_lammps_runs_in_other_units(tmp_path):
    optional("lammps")
    ps, target = _written(tmp_path, units="metal")
    result = run_lammps(target)
    np.testing.assert_allclose(result.rho, summation_density(ps, kernel="lammps_quadric"),
                               rtol=1e-12)


@pytest.mark.parametrize("units", ["electron", "SI", "mks", 3])
def test_other_units_are_refused(tmp_path, units):
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=2.0)
    with pytest.raises(InputError, match=f"got {units!r}"):
        ps.write(tmp_path / "x.lmp", units=units)


def test_header_and_script_units_must_agree(tmp_path):
    _, target = _written(tmp_path, units="cgs")
    _edit_header(target, lambda header: header.update(sph_lammps_units="si"))
    with pytest.raises(FormatError, match="'cgs'.*'si'"):
        ParticleSet.read(target)


# --- the empty set (defect 21) --------------------------------------------


def test_the_empty_set_is_refused(tmp_path):
    empty = ParticleSet({"positions": np.zeros((0, 3)), "masses": np.zeros(0),
                         "h": np.zeros(0), "rho": np.zeros(0)})
    with pytest.raises(LammpsExportError, match="no particles"):
        empty.write(tmp_path / "empty.lmp")
    assert not list(tmp_path.iterdir())


# --- every read error names the file ---------------------------------------


def _drop_last_atom(text):
    return "\n".join(text.rstrip("\n").split("\n")[:-1]) + "\n"


def _drop_mass_line(text):
    return text.replace("\nMasses\n\n1 1.5\n", "\nMasses\n\n", 1)


def _replace_in_atoms(column, value):
    def corrupt(text):
        lines = text.split("\n")
        at = lines.index("Atoms # sph") + 5
        fields = lines[at].split()
        fields[column] = value
        lines[at] = " ".join(fields)
        return "\n".join(lines)
    return corrupt


CORRUPTIONS = {
    "truncated Atoms section": _drop_last_atom,
    "cut inside the last number": lambda text: text[:-2],  # 2.5 would read as 2.
    "missing Masses line": _drop_mass_line,
    "non-numeric mass": lambda text: text.replace("\n1 1.5\n", "\n1 heavy\n", 1),
    "non-numeric Atoms field": _replace_in_atoms(5, "abc"),
    "NaN density": _replace_in_atoms(2, "nan"),
    "1e999 position": _replace_in_atoms(6, "1e999"),
    "-inf position": _replace_in_atoms(7, "-inf"),
    "non-positive density": _replace_in_atoms(2, "-2"),
    "non-positive mass": lambda text: text.replace("\n1 1.5\n", "\n1 -1.5\n", 1),
    "non-ASCII bytes in a field": _replace_in_atoms(5, "1\u00e9"),
    "missing column": lambda text: _replace_in_atoms(7, "")(text),
    "non-numeric count": lambda text: text.replace("\n27 atoms\n", "\nmany atoms\n", 1),
    "wrong count": lambda text: text.replace("\n27 atoms\n", "\n28 atoms\n", 1),
    "no atoms": lambda text: text.replace("\n27 atoms\n", "\n0 atoms\n", 1),
    "no Atoms section": lambda text: text.replace("Atoms # sph", "Atom # sph", 1),
    "an extra section": lambda text: text + "\nVelocities\n\n1 0 0 0\n",
    "a section before Atoms": lambda text: text.replace(
        "\nAtoms # sph", "\nPair Coeffs\n\n1 1\n\nAtoms # sph", 1),
    "another atom style": lambda text: text.replace("Atoms # sph", "Atoms # atomic", 1),
    "broken metadata": lambda text: text.replace('{"sph_format"', '{sph_format"', 1),
    "a non-numeric box": lambda text: text.replace(" xlo xhi", "x xlo xhi", 1),
    "no box": lambda text: "\n".join(line for line in text.split("\n") if "ylo yhi" not in line),
}


@pytest.mark.parametrize("corruption", list(CORRUPTIONS))
def test_every_read_error_is_a_format_error_naming_the_file(tmp_path, corruption):
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=2.0)
    ps = ps.with_columns(masses=np.full(len(ps), 1.5), volume=np.full(len(ps), 0.75))
    target = tmp_path / "bad.lmp"
    ps.write(target)
    text = target.read_text()
    corrupted = CORRUPTIONS[corruption](text)
    assert corrupted != text
    target.write_text(corrupted)
    with pytest.raises(FormatError) as caught:
        ParticleSet.read(target)
    assert str(target) in str(caught.value)


def test_an_input_script_cut_short_is_refused(tmp_path):
    ps, target = _written(tmp_path, kernel="quintic_spline")
    script = input_path(target)
    text = script.read_text()
    # Cut inside the cut-off: pair_coeff 1 1 4.5 would still parse, as 4.
    script.write_text(text[: text.index("pair_coeff") + len("pair_coeff      1 1 4")])
    with pytest.raises(FormatError, match="newline") as caught:
        ParticleSet.read(target)
    assert str(script) in str(caught.value)


def test_a_missing_input_script_is_a_format_error_naming_both_files(tmp_path):
    _, target = _written(tmp_path)
    input_path(target).unlink()
    with pytest.raises(FormatError) as caught:
        ParticleSet.read(target)
    assert str(target) in str(caught.value) and str(input_path(target)) in str(caught.value)


def test_lattice_keys_that_cannot_be_found_again_are_refused(tmp_path):
    ps, target = _written(tmp_path)
    assert "site" in ps.columns
    _edit_atoms(target, 5, repr(float(ps.positions[0, 0]) + 0.1))
    with pytest.raises(FormatError, match=r"lists the columns \['site', 'cell_index'\]"):
        ParticleSet.read(target)


def test_a_periodic_box_that_disagrees_with_the_cell_is_refused(tmp_path):
    a = math.sqrt(2)
    ps = fill(Box([0, 0, 0], [2 * a, 2 * a, 2 * a]), net("fcc", spacing=1.0), density=2.0,
              periodic=True)
    target = tmp_path / "box.lmp"
    ps.write(target)
    lines = target.read_text().split("\n")
    at = next(k for k, line in enumerate(lines) if line.endswith("xlo xhi"))
    lines[at] = "0 5 xlo xhi"
    target.write_text("\n".join(lines))
    with pytest.raises(FormatError, match="cell") as caught:
        ParticleSet.read(target)
    assert str(target) in str(caught.value)
