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
