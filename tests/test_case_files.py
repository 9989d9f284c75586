import json

import pytest

from ase_sph import fill, net
from ase_sph.case import CaseError, load_case
from ase_sph.cli import main
from ase_sph.domains import Sphere
from ase_sph.particles import ParticleSet

GOOD = """
[net]
lattice = "hcp"
spacing = 0.5

[domain]
sphere = [0, 0, 0, 2.0]

[material]
density = 1000

[particles]
mass = "nominal"
h_factor = 1.3

[output]
path = "ball.csv"
"""


def write(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_case_fill_equals_the_same_fill_by_hand(tmp_path):
    case = load_case(write(tmp_path, GOOD))
    ps = case.fill()
    by_hand = fill(Sphere([0, 0, 0], 2.0), net("hcp", spacing=0.5), density=1000.0,
                   mass="nominal", h_factor=1.3)
    assert ps.summary() == by_hand.summary()
    assert case.output == tmp_path / "ball.csv"


def test_cli_case_writes_beside_the_case_file(tmp_path, capsys):
    path = write(tmp_path, GOOD)
    assert main(["fill", "--case", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["summary"]["mass_rule"] == "nominal"
    assert ParticleSet.read(tmp_path / "ball.csv").n == out["summary"]["n"]
    # Again: the output exists, and the case does not say force.
    assert main(["fill", "--case", str(path)]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["fill", "--case", str(path), "--force"]) == 0


def test_structure_relative_to_the_case(tmp_path):
    import ase.io
    from ase.build import bulk

    ase.io.write(tmp_path / "si.cif", bulk("Si", "diamond", a=5.43))
    path = write(tmp_path, '[net]\nstructure = "si.cif"\n[domain]\nbox = [0, 0, 0, 11, 11, 11]\n'
                           '[material]\ndensity = 2330\n')
    ps = load_case(path).fill()
    assert ps.lattice == "custom" and len(ps) > 0


@pytest.mark.parametrize("text, message", [
    ("[net\n", "not valid TOML"),
    ("[nets]\n", r"unknown sections \['nets'\]"),
    (GOOD.replace("h_factor", "hfactor"), r"unknown keys in \[particles\]: \['hfactor'\]"),
    (GOOD.replace("density = 1000", "density = \"heavy\""), r"\[material\] density must be a finite number"),
    (GOOD.replace("sphere = [0, 0, 0, 2.0]", "sphere = [0, 0, 2.0]"), r"\[domain\] sphere must be a list of 4"),
    (GOOD.replace("sphere = [0, 0, 0, 2.0]", ""), r"\[domain\] needs exactly one of box, sphere, cylinder"),
    (GOOD.replace("sphere = [0, 0, 0, 2.0]", "sphere = [0, 0, 0, 2.0]\nbox = [0, 0, 0, 1, 1, 1]"),
     "exactly one of"),
    (GOOD.replace("[material]\ndensity = 1000\n", ""), r"missing section \[material\]"),
    (GOOD.replace("spacing = 0.5\n", ""), r"missing key \[net\] spacing"),
    (GOOD.replace('lattice = "hcp"', 'lattice = "hcp"\nstructure = "x.cif"'), "not both"),
    (GOOD.replace('mass = "nominal"', "mass = 3"), r"\[particles\] mass must be .consistent. or .nominal."),
    (GOOD.replace('mass = "nominal"', "periodic = 1"), r"\[particles\] periodic must be true or false"),
    (GOOD.replace("spacing = 0.5", "spacing = nan"), r"\[net\] spacing must be a finite number"),
])
def test_invalid_case_files_name_the_key(tmp_path, text, message):
    with pytest.raises(CaseError, match=message):
        load_case(write(tmp_path, text))


def test_values_are_checked_at_load_and_named(tmp_path):
    with pytest.raises(CaseError, match=r"\[material\] density must be a positive"):
        load_case(write(tmp_path, GOOD.replace("density = 1000", "density = -1")))


def test_cli_bad_case(tmp_path, capsys):
    assert main(["fill", "--case", str(tmp_path / "none.toml")]) == 2
    err = capsys.readouterr().err
    assert "cannot read case file" in err and len(err.strip().splitlines()) == 1
    path = write(tmp_path, GOOD)
    assert main(["fill", "--case", str(path), "--spacing", "1"]) == 2
    assert "--case describes the whole fill; drop --spacing" in capsys.readouterr().err
