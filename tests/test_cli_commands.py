import json

import ase.io
import pytest

from ase_sph import __version__
from ase_sph.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_fcc_shells_as_the_issue_asks(capsys):
    code, out, err = run(capsys, "shells", "--lattice", "fcc", "--spacing", "1", "--n-shells", "5")
    assert code == 0 and err == ""
    rows = [line.split() for line in out.splitlines()[3:]]
    assert [r[-2] for r in rows] == ["12", "6", "24", "12", "24"]
    assert [r[-1] for r in rows] == ["12", "18", "42", "54", "78"]


def test_support_counts(capsys):
    code, out, _ = run(capsys, "shells", "--lattice", "cubic", "--n-shells", "2", "--support", "3")
    assert code == 0
    assert "within 3: 122 neighbours inclusive, 92 strictly inside" in out


def test_json_shells(capsys):
    code, out, _ = run(capsys, "shells", "--lattice", "fcc", "--json", "--support", "2")
    data = json.loads(out)
    assert data["support"] == {"radius": 2.0, "inclusive": 54, "strict": 42}
    assert data["shells"]["count_at"] == [[12, 6, 24, 12, 24]]


def test_symmetry(capsys):
    code, out, _ = run(capsys, "symmetry", "--lattice", "hcp", "--spacing", "0.001")
    assert code == 0 and out.startswith("P6_3/mmc (No. 194)")
    code, out, _ = run(capsys, "symmetry", "--lattice", "bcc", "--json")
    assert json.loads(out)["number"] == 229


def test_structure_file(capsys, tmp_path):
    path = tmp_path / "diamond.cif"
    ase.io.write(path, ase.build.bulk("Si", "diamond", a=5.43))
    code, out, _ = run(capsys, "shells", "--structure", str(path), "--n-shells", "2")
    assert code == 0
    assert [line.split()[-2] for line in out.splitlines()[3:]] == ["4", "12"]


def test_version(capsys):
    code, out, _ = run(capsys, "--version")
    assert code == 0 and out.strip() == f"ase-sph {__version__}"


def test_help_exits_zero(capsys):
    code, out, _ = run(capsys, "shells", "--help")
    assert code == 0 and "example: ase-sph shells" in out


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["shells", "--lattice", "diamond"], "unknown net 'diamond'"),
        (["shells", "--spacing", "nan"], "spacing must be a positive"),
        (["shells", "--spacing", "-1"], "spacing must be a positive"),
        (["shells", "--spacing", "abc"], "invalid float value"),
        (["shells", "--n-shells", "0"], "n_shells"),
        (["shells", "--r-max", "-2"], "r_max"),
        (["shells", "--support", "inf"], "--support"),
        (["shells", "--r-max", "2", "--n-shells", "3"], "not allowed with"),
        (["shells", "--lattice", "fcc", "--structure", "x.cif"], "not allowed with"),
        (["shells", "--structure", "/no/such/file.cif"], "cannot read structure file"),
        (["symmetry", "--symprec", "0"], "symprec"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, fragment):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1
    assert err.startswith("ase-sph: error: ") and fragment in err
    assert "Traceback" not in err


def test_non_periodic_structure_file(capsys, tmp_path):
    path = tmp_path / "molecule.xyz"
    ase.io.write(path, ase.Atoms("H2", positions=[[0, 0, 0], [0, 0, 0.74]]))
    code, _, err = run(capsys, "shells", "--structure", str(path))
    assert code == 2 and "periodic in all three directions" in err


def _perovskite(path):
    """SrTiO3: three kinds of site (Sr, Ti, the three O), each with its own shells."""
    from ase.spacegroup import crystal

    atoms = crystal(["Sr", "Ti", "O"], [(0, 0, 0), (0.5, 0.5, 0.5), (0.5, 0.5, 0)],
                    spacegroup=221, cellpar=[3.9, 3.9, 3.9, 90, 90, 90])
    ase.io.write(path, atoms)
    return ase.io.read(path)


def test_support_on_a_net_whose_sites_differ_counts_per_site(capsys, tmp_path):
    from brute import brute_force_shells

    atoms = _perovskite(tmp_path / "srtio3.cif")
    code, out, err = run(capsys, "shells", "--structure", str(tmp_path / "srtio3.cif"),
                         "--support", "3.9")
    assert code == 0 and err == ""
    # Human wording, no Python attribute names.
    assert ".counts" not in out and "mean_count_at" not in out
    lines = [line.strip() for line in out.splitlines() if line.strip().startswith("around site")]
    assert len(lines) == 3
    # Each site's counts, inclusive and strict, by brute force.
    shells = brute_force_shells(atoms, 3.9 * 1.001)
    expected = [(sum(c for d, c in site if d <= 3.9 * (1 + 1e-9)),
                 sum(c for d, c in site if d < 3.9 * (1 - 1e-9))) for site in shells]
    assert expected[0][0] != expected[0][1]  # a shell at 3.9: the two counts differ
    for line in lines:
        sites = [int(s) for s in line.split(":")[0].replace("around sites", "")
                 .replace("around site", "").split(",")]
        for site in sites:
            inclusive, strict = expected[site]
            assert line.endswith(f"{inclusive} neighbours inclusive, {strict} strictly inside")
    code, out, _ = run(capsys, "shells", "--structure", str(tmp_path / "srtio3.cif"),
                       "--support", "3.9", "--json")
    support = json.loads(out)["support"]
    assert support["inclusive"] is None and support["strict"] is None
    assert [e["sites"] for e in support["environments"]] == [[0], [1], [2, 3, 4]]
    for row in support["environments"]:
        assert {expected[site] for site in row["sites"]} == {(row["inclusive"], row["strict"])}


def test_a_question_with_no_single_answer_is_worded_for_people(tmp_path):
    from ase_sph.errors import ShellError
    from ase_sph.lattice.shells import neighbour_shells

    table = neighbour_shells(_perovskite(tmp_path / "srtio3.cif"), n_shells=3)
    for ask in (lambda: table.count_at, lambda: table.count_within_radius(3.0)):
        with pytest.raises(ShellError) as info:
            ask()
        message = str(info.value)
        assert "3 different environments" in message and "basis sites [0], [1], [2, 3, 4]" in message
        assert not any(word in message for word in (".counts", ".mean_count_at", "count_at",
                                                    "count_within_radius", "_"))
