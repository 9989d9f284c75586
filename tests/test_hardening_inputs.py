"""Issue 24, second hardening round: each audit case reproduced, and answered.

Each test runs the audit's input. The library answers with an ase_sph error
that names the bad value; the command line with one line on stderr, exit 2
(130 for an interrupt), and no output file.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

import ase_sph
from ase_sph.cli import main
from ase_sph.errors import CaseError, InputError

from conftest import optional

NET = '[net]\nlattice = "fcc"\nspacing = 0.1\n'


def _one_error_line(capsys, code, fragment, exit_code=2):
    out, err = capsys.readouterr()
    assert code == exit_code, err
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("ase-sph: "), err
    assert "internal error" not in err and "Traceback" not in err, err
    assert fragment in err, err
    return err


# --- cause 11: recursion and dependencies' errors escaping as internal errors ---

def _nested_by_headers(levels: int) -> str:
    """A union inside a union, ``levels`` deep, written with [[...]] headers.

    tomllib reads headers without recursing, so any depth parses; only the
    case's own checks could recurse.
    """
    lines = [NET, "[material]\ndensity = 1"]
    prefix = "domain"
    for _ in range(levels):
        lines += [f"[[{prefix}.union.domains]]", "box = [0, 0, 0, 1, 1, 1]",
                  f"[[{prefix}.union.domains]]"]
        prefix += ".union.domains"
    lines.append("box = [0, 0, 0, 1, 1, 1]")
    return "\n".join(lines) + "\n"


def _nested_inline(levels: int) -> str:
    """The same nesting in inline tables: tomllib's own parser recurses on it."""
    inner = "{ box = [0, 0, 0, 1, 1, 1] }"
    for _ in range(levels):
        inner = f"{{ union = {{ domains = [{{ box = [0, 0, 0, 1, 1, 1] }}, {inner}] }} }}"
    return f"{NET}[material]\ndensity = 1\n[domain]\nunion = {{ domains = [{inner}] }}\n"


def test_deep_case_by_headers_names_depth_and_key(tmp_path, capsys):
    from ase_sph.case import MAX_DEPTH

    path = tmp_path / "deep.toml"
    path.write_text(_nested_by_headers(400))
    code = main(["case", str(path)])
    err = _one_error_line(capsys, code, f"nested {MAX_DEPTH + 1} tables or arrays deep")
    assert "domain.union.domains[1].union.domains[1]" in err
    assert f"at most {MAX_DEPTH}" in err


def test_deep_inline_case_refused_as_case_error(tmp_path, capsys):
    path = tmp_path / "deep.toml"
    path.write_text(_nested_inline(1000))  # 3000 levels
    # Python's default limit: other tests' tools may have raised it, and then
    # tomllib would parse the file (and the depth check refuse it instead).
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(1000)
    try:
        code = main(["case", str(path)])
    finally:
        sys.setrecursionlimit(limit)
    _one_error_line(capsys, code, "nests inline arrays or tables too deeply")


def test_case_depth_bound_is_the_stated_one(tmp_path):
    """Ten combinations deep load (the innermost box at level 3 * 10 + 2 = MAX_DEPTH); eleven not."""
    from ase_sph.case import MAX_DEPTH, load_case

    assert MAX_DEPTH == 3 * 10 + 2
    ok = tmp_path / "ok.toml"
    ok.write_text(_nested_by_headers(10))
    load_case(ok)
    bad = tmp_path / "bad.toml"
    bad.write_text(_nested_by_headers(11))
    with pytest.raises(CaseError, match=f"nested {MAX_DEPTH + 1} tables"):
        load_case(bad)


FILL_STORE = ["fill", "--lattice", "fcc", "--spacing", "0.1", "--density", "1",
              "--box", "0", "0", "0", "1", "1", "1"]


@pytest.mark.parametrize("address, fragment", [
    ("bogus://x", "unknown address scheme 'bogus'"),
    ("tcp://host:port", "is not a dask address"),
    ("tcp://", "is not a dask address"),
    ("host:99999", "port must be 1 to 65535"),
    ("ucx://host:1", "dask cannot connect over ucx"),
])
def test_bad_scheduler_is_one_line(tmp_path, capsys, address, fragment):
    optional("distributed")
    store = tmp_path / "s.zarr"
    code = main(FILL_STORE + ["--store", str(store), "--scheduler", address])
    err = _one_error_line(capsys, code, fragment)
    assert "--scheduler" in err
    assert not store.exists()


def test_scheduler_without_store_is_a_usage_error(tmp_path, capsys):
    out = tmp_path / "x.extxyz"
    code = main(FILL_STORE + ["-o", str(out), "--scheduler", "tcp://host:8786"])
    _one_error_line(capsys, code, "--scheduler goes with --store")
    assert not out.exists()


# --- weak row: orient's Miller indices ---

@pytest.mark.parametrize("z", [(True, False, True), [True, 1, 1], np.array([True, False, False]),
                               ("1", "1", "1")])
def test_orient_refuses_booleans_and_strings_as_indices(z):
    net = ase_sph.net("fcc", spacing=1.0)
    with pytest.raises(InputError, match=r"z must be three numbers"):
        ase_sph.orient(net, z=z)
    with pytest.raises(InputError, match=r"x must be three numbers"):
        ase_sph.orient(net, z=(0, 0, 1), x=z)


@pytest.mark.parametrize("z", [(1e308,) * 3, (1e154, 1e154, 0.0), (1e-160, 0.0, 0.0)])
def test_orient_refuses_indices_without_a_float64_direction(z):
    # (1e308,) * 3 gave a turned cell of zero volume.
    net = ase_sph.net("fcc", spacing=1.0)
    with pytest.raises(InputError, match=r"z=\[.*\] has no direction in float64"):
        ase_sph.orient(net, z=z)
    with pytest.raises(InputError, match=r"x=\[.*\] has no direction in float64"):
        ase_sph.orient(net, z=(0, 0, 1), x=z)


def test_orient_still_takes_large_and_numpy_indices():
    net = ase_sph.net("fcc", spacing=1.0)
    turned = ase_sph.orient(net, z=(1e150, 1e150, 1e150))
    reference = ase_sph.orient(net, z=np.array([1, 1, 1]))
    np.testing.assert_allclose(turned.cell[:], reference.cell[:], atol=1e-12)
    assert turned.get_volume() == pytest.approx(net.get_volume(), rel=1e-12)
