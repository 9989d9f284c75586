"""The open core: named columns copied in, selection, concat, provenance, net identity."""

import math

import numpy as np
import pytest
from ase.build import bulk

import ase_sph
from ase_sph import (
    Box,
    ColumnError,
    InputError,
    ParticleSet,
    Sphere,
    concat,
    fill,
    net,
    neighbour_counts,
    neighbour_shells,
    neighbour_statistics,
    scan_h,
)
from ase_sph.lattice.nets import net_name


def _columns(n=4):
    return {
        "positions": np.arange(3.0 * n).reshape(n, 3),
        "masses": np.full(n, 2.0),
        "h": np.full(n, 1.5),
        "rho": np.full(n, 4.0),
    }


def test_arrays_are_copied_in():
    columns = _columns()
    ps = ParticleSet(columns)
    columns["positions"][0, 0] = 99.0
    columns["masses"][:] = 7.0
    assert ps.positions[0, 0] == 0.0 and (ps.masses == 2.0).all()
    with pytest.raises(ValueError, match="read-only"):
        ps.positions[0, 0] = 1.0


def test_volume_defaults_to_mass_over_rho():
    ps = ParticleSet(_columns())
    np.testing.assert_array_equal(ps.volumes, 0.5)


def test_equality_does_not_raise():
    ps = ParticleSet(_columns())
    table = neighbour_shells(net("fcc", spacing=1.0))
    filled = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=1.0)
    stats = neighbour_statistics(filled)
    scan = scan_h(net("fcc", spacing=1.0), h_over_spacing=[1.0, 1.2])
    report = ase_sph.consistency(filled)
    for value in (ps, table, stats, scan, report, filled.provenance.single.net):
        assert value == value
        assert (value == object()) is False


@pytest.mark.parametrize("name, value, match", [
    ("positions", np.zeros((3, 2)), "positions must be"),
    ("masses", [1.0, 2.0], "must have shape"),
    ("masses", [1.0, np.nan, 1.0, 1.0], "finite"),
    ("h", [1.0, 0.0, 1.0, 1.0], "positive"),
    ("ids", [1, 2, 2, 3], "unique"),
    ("ids", [0, 1, 2, 3], ">= 1"),
    ("type", [0, -1, 0, 0], ">= 0"),
    ("type", [0.5, 1, 0, 0], "whole numbers"),
    ("x", [1, 2, 3, 4], "taken"),
    ("my column", [1, 2, 3, 4], "identifier"),
    ("label", np.array(["a", "b", "c", "d"]), "numbers or booleans"),
])
def test_bad_columns_are_named(name, value, match):
    with pytest.raises(ColumnError, match=match):
        ParticleSet({**_columns(), name: value})


def test_missing_required_column_is_named():
    columns = _columns()
    del columns["h"]
    with pytest.raises(ColumnError, match=r"missing \['h'\]"):
        ParticleSet(columns)


def test_known_and_user_columns_keep_their_dtype():
    ps = ParticleSet({**_columns(), "type": [0, 1, 1, 0], "velocity": np.ones((4, 3)),
                      "flag": np.array([True, False, True, True]), "tracer": np.arange(4.0)})
    assert ps.columns["type"].dtype == np.int16
    assert ps.columns["velocity"].shape == (4, 3)
    assert ps.columns["flag"].dtype == bool
    assert list(ps.columns)[:5] == ["positions", "masses", "h", "rho", "volume"]


def test_selection_returns_sets():
    ps = fill(Box([0, 0, 0], [4, 4, 4]), net("cubic", spacing=1.0), density=1.0)
    mask = ps.positions[:, 2] < 1.0
    low = ps[mask]
    assert isinstance(low, ParticleSet) and len(low) == 16
    assert len(ps[:10]) == 10 and len(ps[3]) == 1
    # A uniform column stays one 8-byte value after selection.
    assert low.masses.strides == (0,)
    np.testing.assert_array_equal(low.columns["cell_index"], ps.columns["cell_index"][mask])
    assert low.provenance is ps.provenance


def test_with_columns_adds_and_replaces():
    ps = ParticleSet(_columns())
    moved = ps.with_columns(velocity=np.ones((4, 3)), masses=[1.0, 2.0, 3.0, 4.0])
    assert "velocity" in moved.columns and "velocity" not in ps.columns
    np.testing.assert_array_equal(moved.masses, [1, 2, 3, 4])
    # Only what was given is replaced: the volume stays as it was.
    np.testing.assert_array_equal(moved.volumes, ps.volumes)
    with pytest.raises(ColumnError, match="required"):
        moved.without_columns("h")
    assert "velocity" not in moved.without_columns("velocity").columns


def test_concat_keeps_types_and_makes_ids_unique():
    fluid = fill(Box([0, 0, 0], [2, 2, 2]), net("cubic", spacing=1.0), density=1.0)
    wall = fill(Box([0, 0, 3], [2, 2, 4]), net("cubic", spacing=1.0), density=2.0)
    fluid = fluid.with_columns(type=0, ids=np.arange(1, len(fluid) + 1))
    wall = wall.with_columns(type=1, ids=np.arange(1, len(wall) + 1))
    both = concat(fluid, wall)
    assert len(both) == len(fluid) + len(wall)
    np.testing.assert_array_equal(np.bincount(both.columns["type"]), [len(fluid), len(wall)])
    ids = both.columns["ids"]
    assert np.unique(ids).size == ids.size and ids.min() >= 1
    assert len(both.provenance.bodies) == 2
    assert both.mass_rule == "consistent" and both.nominal_mass is None
    # A part without ids gets 1..n before renumbering.
    third = fill(Box([5, 5, 5], [6, 6, 6]), net("cubic", spacing=1.0), density=1.0)
    ids = concat(both, third).columns["ids"]
    assert np.unique(ids).size == ids.size


def test_concat_refuses_a_column_in_some_parts_only():
    a = ParticleSet(_columns()).with_columns(tracer=np.zeros(4))
    with pytest.raises(ColumnError, match="tracer"):
        concat(a, ParticleSet(_columns()))
    # A part at rest gets zero velocity.
    moving = ParticleSet(_columns()).with_columns(velocity=np.ones((4, 3)))
    both = concat(moving, ParticleSet(_columns()))
    np.testing.assert_array_equal(both.columns["velocity"][4:], 0.0)


def test_provenance_keeps_the_domain_object_and_the_lattice_keys():
    sphere = Sphere([0.1, 0.2, 0.3], 3.0)
    atoms = net("fcc", spacing=1.0)
    ps = fill(sphere, atoms, density=2.0)
    body = ps.provenance.single
    assert body.domain is sphere and ps.domain is sphere
    assert body.domain_spec == {"kind": "sphere", "center": [0.1, 0.2, 0.3], "radius": 3.0}
    # Each particle is origin + (cell_index + basis[site]) @ cell: the keys are exact.
    fractions = ps.columns["cell_index"] + body.net.basis[ps.columns["site"]]
    np.testing.assert_allclose(body.origin + fractions @ body.net.cell, ps.positions, atol=1e-12)
    # A particle sits at the centre: its key is the origin's cell, site 0.
    at_centre = np.flatnonzero(np.all(np.isclose(ps.positions, sphere.center), axis=1))
    assert at_centre.size == 1
    assert ps.columns["site"][at_centre[0]] == 0
    np.testing.assert_array_equal(ps.columns["cell_index"][at_centre[0]], [0, 0, 0])


def test_hcp_cell_labelled_fcc_is_not_reported_as_fcc():
    hcp = net("hcp", spacing=1.0)
    # The same spacing and volume per particle as fcc: the old two-scalar test passed.
    hcp.info["ase_sph_net"] = "fcc"
    assert net_name(hcp) == "hcp"  # the geometry names it, not the label
    ps = fill(Box([0, 0, 0], [5, 5, 5]), hcp, density=1.0)
    assert ps.lattice == "hcp"
    perturbed = hcp.copy()
    perturbed.positions[1] += [0.01, 0.0, 0.0]
    assert net_name(perturbed) == "custom"
    # Rotated and repeated nets keep their names.
    rotated = net("fcc", spacing=1.0)
    rotated.rotate(17, "x", rotate_cell=True)
    assert net_name(rotated) == "fcc"
    assert net_name(net("hcp", spacing=1.0).repeat((2, 1, 3))) == "hcp"


def test_quintic_spline_counts_within_3h():
    ps = fill(Box([0, 0, 0], [10, 10, 10]), net("cubic", spacing=1.0), density=1.0, h=1.0)
    # An interior particle of the cubic net, counted by brute force.
    centre = np.argmin(np.linalg.norm(ps.positions - 5.0, axis=1))
    distances = np.linalg.norm(ps.positions - ps.positions[centre], axis=1)
    for kernel, support in (("cubic_spline", 2.0), ("quintic_spline", 3.0)):
        counts = neighbour_counts(ps, kernel=kernel)
        assert counts[centre] == np.count_nonzero(distances <= support + 1e-9) - 1
        stats = neighbour_statistics(ps, kernel=kernel)
        assert stats.expected == counts[centre]
    assert neighbour_counts(ps, kernel="quintic_spline")[centre] == 122  # 3c on the cubic net
    assert ps.summary(kernel="quintic_spline").net_neighbours_inclusive == 122
    assert "3h" in str(ps.summary(kernel="quintic_spline"))


def test_structure_is_scaled_to_the_spacing():
    silicon = bulk("Si", "diamond", a=5.43)
    scaled = net(silicon, spacing=0.001)
    assert ase_sph.nearest_neighbour_distance(scaled) == pytest.approx(0.001, rel=1e-12)
    assert ase_sph.nearest_neighbour_distance(silicon) == pytest.approx(5.43 * math.sqrt(3) / 4)
    own = net(silicon)
    assert "own size" in own.info["ase_sph_note"]
    ps = fill(Sphere([0, 0, 0], 0.01), scaled, density=2330.0)
    assert ps.spacing == pytest.approx(0.001, rel=1e-12)
    assert "scaled" in str(ps.summary())


def test_named_net_needs_a_spacing():
    with pytest.raises(InputError, match="spacing must be a positive finite number"):
        net("fcc")


def test_a_set_pickles_and_deep_copies_with_its_columns_and_provenance():
    import copy
    import pickle

    from ase_sph import Sphere, fill, net

    ps = fill(Sphere([0.0, 0.0, 0.0], 2.0), net("fcc", spacing=0.5), density=1000.0)
    ps = ps.with_columns(velocity=np.ones((len(ps), 3)))
    for back in (pickle.loads(pickle.dumps(ps)), copy.deepcopy(ps)):
        assert list(back.columns) == list(ps.columns)
        for name in ps.columns:
            assert np.array_equal(back.columns[name], ps.columns[name])
            assert not back.columns[name].flags.writeable
        # A uniform column stays one value.
        assert back.columns["masses"].strides == (0,)
        assert back.dim == ps.dim and back.provenance.single.net.name == "fcc"
        assert back.summary().as_dict() == ps.summary().as_dict()
