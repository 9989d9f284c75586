"""The command line over a table of bad invocations: one line, exit 2, no file left."""

import os
import subprocess
import sys

import pytest

from ase_sph.cli import main

BOX = ["--box", "0", "0", "0", "0.01", "0.01", "0.01"]
FILL = ["fill", "--spacing", "0.001", "--density", "1000"]


def _case(tmp_path, text, binary=False):
    path = tmp_path / "case.toml"
    if binary:
        path.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe")
    else:
        path.write_text(text)
    return str(path)


GOOD_CASE = """[net]
lattice = "fcc"
spacing = 0.001
[domain]
box = [0, 0, 0, 0.01, 0.01, 0.01]
[material]
density = {density}
"""

BAD = [
    (FILL + ["--box", "0", "0", "0", "1", "1", "1", "--max-particles", "2000000000000000"],
     "machine's memory"),
    (FILL + ["--sphere", "0", "0", "0", "1e200"], "no finite"),
    (FILL + ["--box", "0", "0", "0", "1e100", "1e100", "1e100"], "max_particles"),
    (["fill", "--spacing", "1e308", "--density", "1", *BOX], "spacing 1e+308"),
    (["fill", "--spacing", "5e-324", "--density", "1", *BOX], "spacing 5e-324"),
    (FILL + ["--cylinder", "0", "0", "0", "0", "0", "0", "0.004", "0.01"], "axis must be a non-zero"),
    (FILL + BOX + ["--origin", "1e13", "1e13", "1e13"], "coincide"),
    (FILL + BOX + ["-o", "{tmp}/x.data", "--format", "lammps-data"], "'lammps-data'"),
    (FILL + BOX + ["-o", "{tmp}/x.vasp"], "vasp"),
    (FILL + BOX + ["-o", "{tmp}/x.traj"], "would drop the columns"),
    (FILL + BOX + ["--h", "-1"], "h must be a positive"),
    (["shells", "--lattice", "fcc", "--spacing", "0.001", "--r-max", "0.4"], "lattice translations"),
    (["plot", "shells", "--lattice", "fcc", "--dpi", "100000", "-o", "{tmp}/s.png"], "--dpi"),
    (["plot", "h-scan", "--lattice", "fcc", "--h-max", "inf", "-o", "{tmp}/s.png"], "--h-max"),
    (["plot", "h-scan", "--lattice", "fcc", "--h-min", "nan", "-o", "{tmp}/s.png"], "--h-min"),
    (["fill", "--case", "{binary_case}"], "not UTF-8"),
    (["fill", "--case", "{negative_case}"], "[material] density must be a positive"),
    (["info", "{tmp}/none.extxyz"], "no such file"),
    (["symmetry", "--lattice", "nope"], "unknown net"),
]


@pytest.mark.parametrize("argv, fragment", BAD, ids=[" ".join(a[:4]) for a, _ in BAD])
def test_bad_invocation(tmp_path, capsys, argv, fragment):
    words = {"tmp": str(tmp_path),
             "binary_case": _case(tmp_path, "", binary=True),
             "negative_case": _case(tmp_path / "..", GOOD_CASE.format(density=-1))}
    before = set(os.listdir(tmp_path))
    code = main([w.format(**words) for w in argv])
    out, err = capsys.readouterr()
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("ase-sph: error: "), err
    assert fragment in err
    assert "Traceback" not in err + out
    assert set(os.listdir(tmp_path)) == before  # no output file, no temporary


def test_a_failing_fill_writes_nothing(tmp_path, capsys):
    target = tmp_path / "out.extxyz"
    code = main(FILL + ["--box", "0", "0", "0", "0.0002", "0.0002", "0.0002", "-o", str(target)])
    assert code == 2 and "holds no particle" in capsys.readouterr().err
    assert not target.exists()


def test_an_existing_output_is_kept(tmp_path, capsys):
    target = tmp_path / "out.extxyz"
    target.write_text("precious")
    assert main(FILL + BOX + ["-o", str(target)]) == 2
    assert "exists" in capsys.readouterr().err
    assert target.read_text() == "precious"


def test_json_has_null_not_nan(tmp_path, capsys):
    import json

    assert main(["fill", "--spacing", "0.001", "--density", "1", *BOX, "--json"]) == 0
    text = capsys.readouterr().out
    assert "NaN" not in text
    json.loads(text)
    cluster = tmp_path / "c.extxyz"
    from ase import Atoms

    import ase_sph

    ps = ase_sph.particles_from_atoms(Atoms("X2", positions=[[0, 0, 0], [0, 0, 1]]), density=1.0,
                                      volume=1.0)
    ase_sph.write(cluster, ps)
    assert main(["info", str(cluster), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["summary"]["relative_mass_difference"] is None


def test_warnings_are_one_line_each_after_success(capsys):
    code = main(FILL + ["--box", "1e6", "1e6", "1e6", "1000000.01", "1000000.01", "1000000.01"])
    err = capsys.readouterr().err
    assert code == 0
    assert err.startswith("ase-sph: warning: coordinates up to") and err.count("\n") == 1


@pytest.mark.packaging
def test_the_installed_command_prints_one_line(tmp_path):
    # The real entry point, in a fresh interpreter: no numpy RuntimeWarning
    # or traceback before the one line.
    result = subprocess.run(
        [sys.executable, "-m", "ase_sph", "fill", "--spacing", "1e308", "--density", "1", *BOX],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "spacing 1e+308" in result.stderr


def test_bare_command_lists_the_commands(capsys):
    assert main([]) == 0
    out = capsys.readouterr().out
    for command in ("shells", "symmetry", "fill", "case", "info", "plot"):
        assert f"    {command}" in out
