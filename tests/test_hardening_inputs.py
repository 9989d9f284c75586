"""Issue 24, second hardening round: each audit case reproduced, and answered.

Each test runs the audit's input. The library answers with an ase_sph error
that names the bad value; the command line with one line on stderr, exit 2
(130 for an interrupt), and no output file.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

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


# --- weak row: bodies(), with_fields(), hydrostatic() ---

@pytest.fixture(scope="module")
def water():
    return ase_sph.fill(ase_sph.Box([0, 0, 0], [1, 1, 1]), ase_sph.net("fcc", spacing=0.1),
                        density=1000.0)


@pytest.mark.parametrize("name", ["my body", "", "1st", "n\u00e9v", "a-b"])
def test_bodies_applies_its_name_pattern(water, name):
    with pytest.raises(InputError, match="a body name must be a letter"):
        ase_sph.bodies(**{name: water})


def test_bodies_still_takes_identifiers(water):
    joined = ase_sph.bodies(fluid=water, wall_2=water)
    assert [b.name for b in joined.provenance.bodies] == ["fluid", "wall_2"]


@pytest.mark.parametrize("fields, fragment", [
    ({"velocity": (1.0, 2.0)}, r"velocity: the value has shape \(2,\), expected \(3,\) or"),
    ({"velocity": lambda p: p[:, :2]}, r"velocity: f\(positions\) has shape \(\d+, 2\)"),
    ({"internal_energy": np.ones(5)}, r"internal_energy: the value has shape \(5,\)"),
    ({"velocity": (True, False, True)}, "velocity must be numbers"),
    ({"velocity": [1, [2, 3]]}, "velocity must be numbers"),
    ({"internal_energy": lambda p: None}, "internal_energy must be numbers"),
])
def test_with_fields_refuses_shapes_by_name(water, fields, fragment):
    with pytest.raises(InputError, match=fragment):
        ase_sph.with_fields(water, **fields)


@pytest.mark.parametrize("energy", [-1.0, lambda p: 0.5 - p[:, 0]])
def test_with_fields_refuses_negative_internal_energy(water, energy):
    with pytest.raises(InputError, match="internal_energy must be at least 0"):
        ase_sph.with_fields(water, internal_energy=energy)


def test_with_fields_still_takes_constants_and_per_particle_values(water):
    moved = ase_sph.with_fields(water, velocity=np.tile([1.0, 0.0, 0.0], (len(water), 1)),
                                internal_energy=0.0)
    np.testing.assert_array_equal(moved.columns["velocity"][:, 0], 1.0)
    np.testing.assert_array_equal(moved.columns["internal_energy"], 0.0)


def test_hydrostatic_refuses_a_density_ratio_beyond_its_bound(water):
    from ase_sph.generate.bodies import MAX_DENSITY_CHANGE

    # The audit's case: rho = 8.5 rho0 at the bottom of the column.
    g, gamma, height = 9.81, 7.0, 1.0
    c0 = math.sqrt(gamma * g * height / (8.5**gamma - 1.0))
    with pytest.raises(InputError, match=r"rho / rho0 = [0-9.]+ at .* below the surface"):
        ase_sph.hydrostatic(water, c0=c0, surface=height, body=None)
    # Just inside and just outside the bound, from the Tait equation for the deepest particle.
    deepest = height - float(water.positions[:, 2].min())
    at_bound = math.sqrt(gamma * g * deepest / ((1 + MAX_DENSITY_CHANGE) ** gamma - 1.0))
    still = ase_sph.hydrostatic(water, c0=at_bound * 1.001, surface=height, body=None)
    assert still.density.max() / 1000.0 <= 1 + MAX_DENSITY_CHANGE
    with pytest.raises(InputError, match="within 10% of rho0"):
        ase_sph.hydrostatic(water, c0=at_bound * 0.999, surface=height, body=None)
    # A surface far below the fluid: tension beyond the bound above it.
    with pytest.raises(InputError, match="above the surface"):
        ase_sph.hydrostatic(water, c0=20.0, surface=-3.0, body=None)


@pytest.mark.parametrize("kwargs, fragment", [
    ({"surface": float("nan")}, "surface must be a finite number"),
    ({"surface": 1.0, "axis": True}, "axis must be 0, 1 or 2"),
])
def test_hydrostatic_refuses_bad_surface_and_axis(water, kwargs, fragment):
    with pytest.raises(InputError, match=fragment):
        ase_sph.hydrostatic(water, c0=20.0, body=None, **kwargs)


# --- weak rows: case files name the key of a fill-time refusal; polygons in case files ---

def _run_case(tmp_path, capsys, text, fragment):
    path = tmp_path / "case.toml"
    path.write_text(text)
    out = tmp_path / "out.extxyz"
    code = main(["case", str(path), "-o", str(out)])
    err = _one_error_line(capsys, code, fragment)
    assert not out.exists()
    return err


def test_case_body_name_refused_at_load_with_its_key(tmp_path, capsys):
    _run_case(tmp_path, capsys, NET + "[bodies.my-water]\nbox = [0, 0, 0, 1, 1, 1]\ndensity = 1\n",
              "[bodies.my-water]: a body name must be a letter")


@pytest.mark.parametrize("particles, domain, fragment", [
    ("max_particles = 10", "box = [0, 0, 0, 1, 1, 1]", "above max_particles=10"),
    ("", "box = [0, 0, 0, 0.01, 0.01, 0.01]", "holds no particle"),
    ("periodic = true", "sphere = [0, 0, 0, 1]", "periodic=True needs"),
])
def test_one_domain_case_fill_refusal_names_the_file_and_key(tmp_path, capsys, particles, domain,
                                                              fragment):
    text = f"{NET}[particles]\n{particles}\n[domain]\n{domain}\n[material]\ndensity = 1\n"
    err = _run_case(tmp_path, capsys, text, fragment)
    kind = domain.split()[0]
    assert f"case.toml': filling [domain] {kind}: " in err


def test_polygon_in_a_case_file(tmp_path, capsys):
    from ase_sph.case import load_case

    path = tmp_path / "poly.toml"
    path.write_text('[net]\nlattice = "hexagonal"\nspacing = 0.1\n[material]\ndensity = 1\n'
                    "[domain]\npolygon = { vertices = [[0, 0], [1, 0], [0, 1]] }\n")
    ps = load_case(path).fill()
    expected = ase_sph.fill(ase_sph.Polygon([[0, 0], [1, 0], [0, 1]]),
                            ase_sph.net("hexagonal", spacing=0.1), density=1.0)
    np.testing.assert_array_equal(ps.positions, expected.positions)
    assert main(["case", str(path)]) == 0
    capsys.readouterr()
    path.write_text(path.read_text().replace("vertices", "points"))
    with pytest.raises(CaseError, match=r"unknown keys in \[domain\] polygon: \['points'\]; "
                                         r"known: \['vertices'\]"):
        load_case(path)


# --- weak row: the pytest helpers answer bad arguments with InputError ---

@pytest.fixture(scope="module")
def ball():
    return ase_sph.fill(ase_sph.Sphere([0, 0, 0], 3.0), ase_sph.net("fcc", spacing=1.0),
                        density=1.0)


@pytest.mark.parametrize("value", [None, ase_sph.net("fcc", spacing=1.0)])
def test_assert_mass_consistent_refuses_what_is_not_a_set(value):
    from ase_sph.testing import assert_mass_consistent

    # Was AttributeError: 'Atoms' object has no attribute 'provenance'.
    with pytest.raises(InputError, match="assert_mass_consistent takes a ParticleSet, got"):
        assert_mass_consistent(value)


@pytest.mark.parametrize("order", [0, -3, 5, 96])
def test_assert_point_group_refuses_orders_no_group_has(ball, order):
    from ase_sph.testing import assert_point_group

    # Was an AssertionError, as if the set had lost symmetry.
    with pytest.raises(InputError, match=f"expected order {order} is no point group's"):
        assert_point_group(ball, order)


def test_assert_point_group_refuses_atoms_by_its_own_name():
    from ase_sph.testing import assert_point_group

    with pytest.raises(InputError, match="assert_point_group takes a ParticleSet, got Atoms"):
        assert_point_group(ase_sph.net("fcc", spacing=1.0), 48)


def test_assert_neighbour_shells_refuses_counts_below_one():
    from ase_sph.testing import assert_neighbour_shells

    with pytest.raises(InputError, match="whole numbers of at least 1"):
        assert_neighbour_shells(ase_sph.net("fcc", spacing=1.0), [-12, 6])


def test_helpers_take_numpy_integers(ball):
    from ase_sph.testing import assert_point_group, assert_space_group

    assert assert_space_group(ase_sph.net("fcc", spacing=1.0), np.int64(225)).number == 225
    assert assert_point_group(ball, np.int64(48)).order == 48
    with pytest.raises(AssertionError, match="expected point group order 24"):
        assert_point_group(ball, 24)


# --- weak rows: smoothing lengths without a kernel normalisation ---

@pytest.mark.parametrize("name", ase_sph.kernel_names())
@pytest.mark.parametrize("h", [1e-200, 1e308])
def test_kernel_refuses_h_without_normalisation(name, h):
    kernel = ase_sph.get_kernel(name)
    # W(0.5, 1e-200) was NaN (h**3 underflows: inf * 0); W(0.5, 1e308) was 0.
    with pytest.raises(InputError, match=re.escape(f"h={h!r} has no kernel normalisation")):
        kernel.W(0.5, h)
    with pytest.raises(InputError, match=re.escape(f"h={h!r} has no kernel normalisation")):
        kernel.dW_dr(0.5, [1.0, h])


def test_kernel_still_evaluates_small_h_it_can_normalise():
    kernel = ase_sph.get_kernel("cubic_spline")
    assert kernel.W(0.0, 1e-100) == pytest.approx(kernel.sigma[2] * 1e300, rel=1e-12)
    assert kernel.W(0.5, 1e-100) == 0.0


@pytest.mark.parametrize("kwargs, fragment", [
    ({"h": 1e308}, r"h = 1e\+308 has no kernel normalisation"),
    ({"h": 1e-78}, r"h = 1e-78 has no kernel normalisation"),
    ({"h_factor": 1e300}, r"h = h_factor \* spacing = 1e\+300 \* 1.0 = 1e\+300 has no"),
])
def test_fill_refuses_h_without_normalisation(kwargs, fragment):
    net = ase_sph.net("fcc", spacing=1.0)
    with pytest.raises(InputError, match=fragment):
        ase_sph.fill(ase_sph.Box([0, 0, 0], [3, 3, 3]), net, density=1.0, **kwargs)


def test_fill_h_bound_is_where_one_over_h4_stops_being_a_normal_float():
    from ase_sph.kernels import MAX_H_POWER

    net = ase_sph.net("fcc", spacing=1.0)
    tiny = np.finfo(np.float64).tiny
    largest = float(tiny ** (-1.0 / MAX_H_POWER)) * 0.99
    ps = ase_sph.fill(ase_sph.Box([0, 0, 0], [3, 3, 3]), net, density=1.0, h=largest)
    assert ps.h[0] == largest
    with pytest.raises(InputError, match="no kernel normalisation"):
        ase_sph.fill(ase_sph.Box([0, 0, 0], [3, 3, 3]), net, density=1.0, h=largest * 1.03)


def test_cli_and_case_refuse_h_without_normalisation(tmp_path, capsys):
    code = main(["fill", "--lattice", "fcc", "--spacing", "1", "--box", "0", "0", "0", "3", "3",
                 "3", "--density", "1", "--h", "1e308"])
    _one_error_line(capsys, code, "h = 1e+308 has no kernel normalisation")
    # In a whole case, the refusal names the body's key.
    _run_case(tmp_path, capsys, NET + "[bodies.water]\nbox = [0, 0, 0, 1, 1, 1]\ndensity = 1\n"
              "h = 1e308\n", "[bodies.water]: h = 1e+308 has no kernel normalisation")


# --- weak row: neighbour_counts given what is not a set ---

@pytest.mark.parametrize("function", ["neighbour_counts", "neighbour_statistics"])
def test_neighbour_counts_of_atoms_says_how_to_make_a_set(function):
    count = getattr(ase_sph, function)
    net = ase_sph.net("fcc", spacing=1.0)
    # Was AttributeError: 'Atoms' object has no attribute 'support_radius'.
    with pytest.raises(InputError, match=f"{function} takes a ParticleSet or a StoredSet, got "
                                         "Atoms; make a set with ase_sph.particles_from_atoms"):
        count(net)
    ps = ase_sph.fill(ase_sph.Box([0, 0, 0], [3, 3, 3]), net, density=1.0)
    with pytest.raises(InputError, match=r"got Atoms; read it with ParticleSet.from_atoms"):
        count(ps.to_atoms())
    with pytest.raises(InputError, match="got ndarray"):
        count(ps.positions)


# --- weak row: Ctrl-C at start-up ---

def test_sigint_that_an_import_turns_into_import_error_is_an_interrupt(monkeypatch, capsys):
    import os
    import signal
    import time

    import ase_sph.cli as cli

    def run(argv):
        # What numpy's C initialisation does with a Ctrl-C: an ImportError.
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)
        except KeyboardInterrupt:
            raise ImportError('PyCapsule_Import could not import module "datetime"') from None
        return 0

    monkeypatch.setattr(cli, "_run", run)
    code = main(["shells"])
    _one_error_line(capsys, code, "ase-sph: interrupted", exit_code=130)
    # The handler is main's only while it runs.
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


_INTERRUPT_IMPORT = """
import runpy, sys, time

class Finder:
    def find_spec(self, name, path=None, target=None):
        if name == {module!r}:
            {action}
        return None

sys.meta_path.insert(0, Finder())
sys.argv = ["ase-sph", "shells", "--lattice", "fcc"]
runpy.run_module("ase_sph", run_name="__main__", alter_sys=True)
"""


def _interrupted_run(module, action, *, signal_when_ready=False):
    import os
    import signal
    import subprocess

    code = _INTERRUPT_IMPORT.format(module=module, action=action)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(Path(ase_sph.__file__).parents[1]), os.environ.get("PYTHONPATH", "")])}
    process = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, env=env)
    if signal_when_ready:
        assert process.stdout.readline() == "ready\n"
        process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=60)
    return process.returncode, out, err


def test_interrupt_while_the_cli_itself_is_imported_is_one_line():
    # Before main() runs: python -m ase_sph importing ase_sph.cli.
    code, out, err = _interrupted_run("ase_sph.cli", "raise KeyboardInterrupt")
    assert (code, out, err) == (130, "", "ase-sph: interrupted\n")


def test_sigint_during_an_import_in_main_is_one_line():
    code, out, err = _interrupted_run(
        "ase_sph.cli.commands", "print('ready', flush=True); time.sleep(30)",
        signal_when_ready=True)
    assert (code, out, err) == (130, "", "ase-sph: interrupted\n")


# --- weak row: ase-sph info of a Zarr store ---

def test_info_of_a_path_that_is_no_store_says_so(tmp_path, capsys):
    optional("zarr")
    empty = tmp_path / "x.zarr"
    empty.mkdir()
    # Was: "cannot read ... as bundletrajectory" (ASE's guess for a directory).
    _one_error_line(capsys, main(["info", str(empty)]), "is not a complete ase_sph store")
    _one_error_line(capsys, main(["info", str(tmp_path / "none.zarr")]), "no such directory")
    _one_error_line(capsys, main(["info", str(empty), "--format", "extxyz"]),
                    "is a Zarr store, which takes no --format")


def test_info_of_a_store_is_the_summary_of_its_set(tmp_path, capsys):
    distributed = optional("distributed")
    optional("zarr")
    import json

    from ase_sph.store import fill_to_store

    domain, net = ase_sph.Sphere([0, 0, 0], 3.0), ase_sph.net("fcc", spacing=1.0)
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=1,
                            dashboard_address=":0") as client:
        fill_to_store(domain, net, tmp_path / "ball.zarr", density=2.0, client=client,
                      chunk_particles=50)
    capsys.readouterr()
    assert main(["info", str(tmp_path / "ball.zarr"), "--json", "--neighbours"]) == 0
    out, err = capsys.readouterr()
    expected = ase_sph.fill(domain, net, density=2.0)
    payload = json.loads(out)
    assert payload["summary"] == json.loads(json.dumps(expected.summary().as_dict()))
    assert payload["neighbours"]["radius"] == pytest.approx(2.0 * float(expected.h[0]))
