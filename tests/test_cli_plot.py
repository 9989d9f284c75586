import pytest

from conftest import optional
from ase_sph.cli import build_parser, main

optional("matplotlib")


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("argv", [
    ["shells", "--lattice", "cubic", "--r-max", "3"],
    ["h-scan", "--lattice", "fcc", "--steps", "3"],
])
def test_plot_net_figures(capsys, tmp_path, argv):
    path = tmp_path / "f.png"
    code, out, err = run(capsys, "plot", *argv, "-o", str(path))
    assert code == 0, err
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code, _, err = run(capsys, "plot", *argv, "-o", str(path))
    assert code == 2 and "exists" in err


@pytest.mark.parametrize("figure", ["histogram", "slice"])
def test_plot_set_figures(capsys, tmp_path, figure):
    data = tmp_path / "s.extxyz"
    assert main(["fill", "--lattice", "cubic", "--spacing", "1", "--box", "0", "0", "0", "4", "4", "4",
                 "--density", "1", "-o", str(data)]) == 0
    capsys.readouterr()
    path = tmp_path / "f.svg"
    code, _, err = run(capsys, "plot", figure, str(data), "-o", str(path))
    assert code == 0, err
    assert path.read_text().lstrip().startswith("<?xml")


@pytest.mark.parametrize("argv, fragment", [
    (["plot", "shells", "-o", "x.nope"], "cannot save a figure as 'x.nope'"),
    (["plot", "h-scan", "--h-min", "2", "--h-max", "1", "-o", "x.png"], "--h-min <= --h-max"),
    (["plot", "h-scan", "--kernel", "gauss", "-o", "x.png"], "unknown kernel 'gauss'"),
    (["plot", "slice", "/no/file.extxyz", "-o", "x.png"], "cannot read"),
    (["plot", "nothing", "-o", "x.png"], "invalid choice"),
])
def test_plot_bad_input(capsys, tmp_path, monkeypatch, argv, fragment):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, *argv)
    assert code == 2 and fragment in err and len(err.strip().splitlines()) == 1


def _subparsers(parser):
    import argparse

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield name, sub
                yield from ((f"{name} {n}", s) for n, s in _subparsers(sub))


def test_every_subcommand_help_ends_with_an_example():
    names = []
    for name, sub in _subparsers(build_parser()):
        names.append(name)
        assert "example" in (sub.epilog or ""), name
        assert sub.epilog.strip().splitlines()[-1].strip().startswith("ase-sph") or \
            sub.epilog.strip().startswith("example: ase-sph"), name
    assert {"shells", "symmetry", "fill", "info", "plot", "plot shells", "plot slice"} <= set(names)


def test_missing_matplotlib_is_one_line(capsys, monkeypatch, tmp_path):
    import importlib.util

    from ase_sph import extras as _optional

    real = importlib.util.find_spec
    monkeypatch.setattr(_optional.importlib.util, "find_spec",
                        lambda name, *a: None if name == "matplotlib" else real(name, *a))
    code, _, err = run(capsys, "plot", "shells", "-o", str(tmp_path / "x.png"))
    assert code == 2 and 'pip install "ase_sph[plot]"' in err and len(err.strip().splitlines()) == 1
