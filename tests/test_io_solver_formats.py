"""Solver formats: SWIFT / GADGET-4 initial conditions, Phantom dumps and PySPH output.

Each file is checked with the code's own reader where it is installed
(swiftsimio.load, sarracen.read_phantom, pysph.solver.utils.load; CI sets
ASE_SPH_REQUIRE_OPTIONAL=1 so that a missing one fails), against the
GADGET-4 header rules with h5py, and back through ase_sph's own reader.
"""

import json
import math
from importlib.metadata import EntryPoint

import numpy as np
import pytest

from conftest import optional
from ase_sph import (Box, FormatError, InputError, ParticleSet, Sphere, bodies, concat, fill,
                     net)
from ase_sph.io import phantom, registry, swift

SPACING = 1e-3
L = 4 * math.sqrt(2) * SPACING  # four fcc cells
FORMATS = ("swift-ic", "phantom", "pysph-hdf5")
NEEDS = {"swift-ic": "h5py", "phantom": "sarracen", "pysph-hdf5": "h5py"}
#: Options a two-body set needs: Phantom holds one mass per itype.
TWO_BODY_OPTIONS = {"phantom": {"itypes": {1: phantom.IBOUNDARY}}}


def _target(tmp_path, name, stem="set"):
    optional(NEEDS[name])
    return tmp_path / f"{stem}.{registry.FORMATS[name].extensions[0]}"


@pytest.fixture
def box():
    """A periodic fcc box, L a multiple of sqrt(2) * spacing."""
    return fill(Box([0, 0, 0], [L] * 3), net("fcc", spacing=SPACING), density=1000.0,
                periodic=True)


def _fluid_and_wall():
    fluid = fill(Box([0, 0, 0], [L] * 3), net("fcc", spacing=SPACING), density=1000.0)
    wall = fill(Box([0, 0, -3.5 * SPACING], [L, L, -0.5 * SPACING]),
                net("cubic", spacing=SPACING), density=2500.0)
    return fluid, wall


@pytest.fixture
def two_bodies():
    """``concat`` of a fluid (type 0) and a wall (type 1), as the issue writes it."""
    fluid, wall = _fluid_and_wall()
    return concat(fluid.with_columns(type=0), wall.with_columns(type=1))


@pytest.fixture
def named():
    """The same two bodies, named ``fluid`` and ``wall`` by ``bodies``, with fields."""
    fluid, wall = _fluid_and_wall()
    ps = bodies(fluid=fluid, wall=wall)
    n = len(ps)
    return ps.with_columns(velocity=np.outer(np.arange(n), [0.5, -1.0, 0.25]),
                           internal_energy=np.linspace(1.0, 2.0, n),
                           ids=np.arange(100, 100 + n))


def _assert_same(a: ParticleSet, b: ParticleSet):
    assert list(a.columns) == list(b.columns)
    for name, column in a.columns.items():
        assert column.dtype == b.columns[name].dtype, name
        np.testing.assert_array_equal(column, b.columns[name], err_msg=name)
    if a.cell is None:
        assert b.cell is None
    else:
        np.testing.assert_array_equal(a.cell, b.cell)
    assert [(x.name, x.type, x.domain_text) for x in a.provenance.bodies] == \
        [(x.name, x.type, x.domain_text) for x in b.provenance.bodies]


# --- back through ase_sph's own reader ---------------------------------------

@pytest.mark.parametrize("name", FORMATS)
def test_periodic_fcc_box_round_trips_exactly(box, tmp_path, name):
    target = _target(tmp_path, name)
    registry.write(target, box, format=name)
    _assert_same(box, registry.read(target))


@pytest.mark.parametrize("name", FORMATS)
def test_two_body_set_round_trips_exactly(two_bodies, tmp_path, name):
    target = _target(tmp_path, name)
    registry.write(target, two_bodies, **TWO_BODY_OPTIONS.get(name, {}))
    _assert_same(two_bodies, registry.read(target))


@pytest.mark.parametrize("name", FORMATS)
def test_named_bodies_with_fields_round_trip_exactly(named, tmp_path, name):
    target = _target(tmp_path, name)
    registry.write(target, named, **TWO_BODY_OPTIONS.get(name, {}))
    _assert_same(named, registry.read(target))


@pytest.mark.parametrize("name", FORMATS)
def test_interleaved_types_come_back_in_their_order(two_bodies, tmp_path, name):
    order = np.argsort(np.arange(len(two_bodies)) % 5, kind="stable")
    mixed = two_bodies[order]
    target = _target(tmp_path, name)
    options = {"swift-ic": {"part_types": {1: 2}}, **TWO_BODY_OPTIONS}.get(name, {})
    registry.write(target, mixed, **options)
    _assert_same(mixed, registry.read(target))


@pytest.mark.parametrize("name", FORMATS)
def test_a_shifted_periodic_box_round_trips_exactly(tmp_path, name):
    lo = np.array([0.1, -0.37, 2.9])
    ps = fill(Box(lo, lo + L), net("fcc", spacing=SPACING), density=1000.0, periodic=True)
    target = _target(tmp_path, name)
    registry.write(target, ps, format=name)
    _assert_same(ps, registry.read(target))


@pytest.mark.parametrize("name", FORMATS)
def test_vector_and_boolean_user_columns_round_trip(box, tmp_path, name):
    n = len(box)
    rich = box.with_columns(tracer=np.column_stack([np.arange(n) * 0.5, -np.arange(n)]),
                            flag=np.arange(n) % 3 == 0, level=np.arange(n, dtype=np.uint16))
    target = _target(tmp_path, name)
    registry.write(target, rich)
    _assert_same(rich, registry.read(target))


# --- SWIFT and GADGET-4 -----------------------------------------------------

def test_swiftsimio_reads_the_initial_conditions(box, tmp_path):
    swiftsimio = optional("swiftsimio")
    target = tmp_path / "ics.hdf5"
    registry.write(target, box)
    data = swiftsimio.load(str(target))
    gas = data.gas
    np.testing.assert_array_equal(gas.coordinates.to_value("m"), box.positions)
    np.testing.assert_array_equal(gas.masses.to_value("kg"), box.masses)
    np.testing.assert_array_equal(gas.smoothing_length.to_value("m"), box.h)
    np.testing.assert_array_equal(gas.density.to_value("kg/m**3"), box.density)
    np.testing.assert_array_equal(gas.particle_ids.to_value(""), np.arange(1, len(box) + 1))
    assert float(data.metadata.boxsize.to_value("m")) == L
    assert data.metadata.n_gas == len(box)
    units = data.metadata.units
    assert float(units.length.to_value("m")) == 1.0
    assert float(units.mass.to_value("kg")) == 1.0
    assert float(units.time.to_value("s")) == 1.0
    assert str(gas.internal_energy.units) == "m**2/s**2"


def test_swiftsimio_reads_the_bodies_in_their_part_types_with_units(named, tmp_path):
    swiftsimio = optional("swiftsimio")
    target = tmp_path / "ics.hdf5"
    registry.write(target, named, part_types={1: 1}, units="cgs")
    data = swiftsimio.load(str(target))
    fluid, wall = (named.columns["type"] == 0), (named.columns["type"] == 1)
    assert (data.metadata.n_gas, data.metadata.n_dark_matter) == (fluid.sum(), wall.sum())
    shift = h5_attribute(target, "/", "sph_swift_shift")
    np.testing.assert_array_equal(data.dark_matter.coordinates.to_value("cm"),
                                  named.positions[wall] - shift)
    np.testing.assert_array_equal(data.gas.masses.to_value("g"), named.masses[fluid])
    np.testing.assert_array_equal(data.gas.smoothing_length.to_value("cm"), named.h[fluid])
    np.testing.assert_array_equal(data.dark_matter.particle_ids.to_value(""),
                                  named.columns["ids"][wall])
    np.testing.assert_array_equal(data.gas.velocities.to_value("cm/s"),
                                  named.columns["velocity"][fluid])
    assert float(data.metadata.units.length.to_value("cm")) == 1.0


def h5_attribute(path, group, key):
    import h5py

    with h5py.File(path, "r") as handle:
        return np.asarray(handle[group].attrs[key])


def test_the_header_is_one_gadget4_reads(box, tmp_path):
    h5py = optional("h5py")
    target = tmp_path / "ics.hdf5"
    registry.write(target, box, gadget4=True)
    with h5py.File(target, "r") as handle:
        header = handle["Header"].attrs
        for key in ("NumPart_ThisFile", "NumPart_Total", "NumPart_Total_HighWord", "MassTable",
                    "Flag_Entropy_ICs"):
            assert np.asarray(header[key]).shape == (6,), key  # GADGET-4: NTYPES = 6
        assert np.asarray(header["NumPart_ThisFile"]).tolist() == [len(box), 0, 0, 0, 0, 0]
        assert np.asarray(header["NumPart_Total"]).tolist() == [len(box), 0, 0, 0, 0, 0]
        assert not np.asarray(header["NumPart_Total_HighWord"]).any()
        assert not np.asarray(header["MassTable"]).any()  # masses are in Masses
        for key in ("Time", "Redshift"):
            assert np.asarray(header[key]).shape == (1,), key
        assert np.asarray(header["BoxSize"]).shape == ()  # one number: a cubic box
        assert float(header["BoxSize"]) == L
        assert int(header["NumFilesPerSnapshot"]) == 1
        # GADGET-4's my_H5Aread stops unless each attribute has the size it expects.
        assert all(np.asarray(header[key]).size == 1
                   for key in ("Time", "Redshift", "BoxSize", "NumFilesPerSnapshot"))
        assert np.asarray(header["Dimension"]).tolist() == [3]
        units = handle["Units"].attrs
        assert float(units["Unit length in cgs (U_L)"][0]) == 100.0
        assert float(units["Unit mass in cgs (U_M)"][0]) == 1000.0
        assert float(units["Unit time in cgs (U_t)"][0]) == 1.0
        gas = handle["PartType0"]
        for key in ("Coordinates", "Velocities", "Masses", "SmoothingLength", "InternalEnergy",
                    "ParticleIDs"):  # SWIFT's compulsory fields
            assert gas[key].shape[0] == len(box), key
        coordinates = np.asarray(gas["Coordinates"])
        assert coordinates.min() >= 0.0 and coordinates.max() < L
        assert np.asarray(gas["ParticleIDs"]).min() >= 1
        assert not np.asarray(gas["Velocities"]).any()
        assert not np.asarray(gas["InternalEnergy"]).any()
        assert gas["Masses"].attrs["U_M exponent"][0] == 1.0


def test_a_non_cubic_box_is_swift_only(tmp_path):
    h5py = optional("h5py")
    a = math.sqrt(2) * SPACING
    ps = fill(Box([0, 0, 0], [2 * a, 3 * a, 2 * a]), net("fcc", spacing=SPACING),
              density=1000.0, periodic=True)
    with pytest.raises(InputError, match="GADGET-4 reads BoxSize as one number"):
        registry.write(tmp_path / "g.hdf5", ps, gadget4=True)
    assert not (tmp_path / "g.hdf5").exists()
    registry.write(tmp_path / "s.hdf5", ps)  # SWIFT reads three lengths
    with h5py.File(tmp_path / "s.hdf5", "r") as handle:
        np.testing.assert_array_equal(handle["Header"].attrs["BoxSize"], [2 * a, 3 * a, 2 * a])


def test_a_finite_set_sits_inside_a_cubic_box_with_a_margin(two_bodies, tmp_path):
    h5py = optional("h5py")
    target = tmp_path / "ics.hdf5"
    registry.write(target, two_bodies, gadget4=True)
    with h5py.File(target, "r") as handle:
        side = float(handle["Header"].attrs["BoxSize"])
        coordinates = np.asarray(handle["PartType0/Coordinates"])
    margin = 2 * float(two_bodies.h.max())
    assert coordinates.min() >= margin * (1 - 1e-12)
    assert coordinates.max() <= side - margin * (1 - 1e-12)


def test_boundary_particles_get_the_lowest_ids(two_bodies, tmp_path):
    h5py = optional("h5py")
    target = tmp_path / "ics.hdf5"
    registry.write(target, two_bodies, boundary_types=[1])
    wall = two_bodies.columns["type"] == 1
    with h5py.File(target, "r") as handle:
        ids = np.asarray(handle["PartType0/ParticleIDs"])
        largest = int(handle.attrs["sph_swift_boundary_particle_max_id"])
    assert largest == wall.sum()
    assert ids[wall].max() == largest < ids[~wall].min()
    assert sorted(ids.tolist()) == list(range(1, len(two_bodies) + 1))
    assert "ids" not in registry.read(target).columns  # numbered by the writer, not a column


def test_boundary_ids_of_the_set_must_come_first(two_bodies, tmp_path):
    optional("h5py")
    with pytest.raises(InputError, match="boundary_particle_max_id"):
        registry.write(tmp_path / "ics.hdf5", two_bodies.with_columns(ids=np.arange(
            1, len(two_bodies) + 1)), boundary_types=[1])


def test_edited_coordinates_win_over_the_exact_copy(tmp_path):
    h5py = optional("h5py")
    # A sphere about the origin: shifted into the box, its positions do not all
    # come back to the last bit, so the exact ones are kept beside them.
    ps = fill(Sphere([0, 0, 0], 4 * SPACING), net("fcc", spacing=SPACING), density=1000.0)
    target = tmp_path / "ics.hdf5"
    registry.write(target, ps)
    with h5py.File(target, "r+") as handle:
        assert "ase_sph_positions" in handle["PartType0"]
        handle["PartType0/Coordinates"][0, 0] += 0.25 * SPACING
    back = registry.read(target)
    assert back.positions[0, 0] == pytest.approx(ps.positions[0, 0] + 0.25 * SPACING)
    np.testing.assert_array_equal(back.positions[1:], ps.positions[1:])


def test_initial_conditions_without_density_are_refused(box, tmp_path):
    h5py = optional("h5py")
    target = tmp_path / "ics.hdf5"
    registry.write(target, box)
    with h5py.File(target, "r+") as handle:
        del handle["PartType0/Density"]
    with pytest.raises(FormatError, match="no Density dataset"):
        registry.read(target)


def test_swift_reader_points_pysph_output_to_its_format(box, tmp_path):
    optional("h5py")
    target = tmp_path / "run_0.hdf5"
    registry.write(target, box, format="pysph-hdf5")
    with pytest.raises(FormatError, match="format='pysph-hdf5'"):
        registry.read(target)
    _assert_same(box, registry.read(target, format="pysph-hdf5"))


# --- Phantom ------------------------------------------------------------------

def test_sarracen_reads_the_dump(box, tmp_path):
    sarracen = optional("sarracen")
    target = tmp_path / "box_00000.phantom"
    registry.write(target, box)
    sdf = sarracen.read_phantom(str(target))
    np.testing.assert_array_equal(sdf[["x", "y", "z"]].to_numpy(), box.positions)
    np.testing.assert_array_equal(sdf["h"].to_numpy(), box.h)
    np.testing.assert_array_equal(sdf["iorig"].to_numpy(), np.arange(1, len(box) + 1))
    params = sdf.params
    assert params["mass"] == params["massoftype"] == box.masses[0]
    assert params["nparttot"] == len(box)
    assert (params["xmin"], params["xmax"], params["zmin"], params["zmax"]) == (0.0, L, 0.0, L)
    assert (params["udist"], params["umass"], params["utime"]) == (100.0, 1000.0, 1.0)
    # h = hfact (m / rho)^(1/3)
    np.testing.assert_allclose(params["hfact"] * np.cbrt(box.masses / box.density), box.h,
                               rtol=1e-12)
    assert params["file_identifier"].startswith("FT:Phantom")


def test_sarracen_reads_itypes_and_masses_per_type(named, tmp_path):
    sarracen = optional("sarracen")
    target = tmp_path / "tank_00000.phantom"
    registry.write(target, named, itypes={1: phantom.IBOUNDARY}, units="cgs")
    sdf = sarracen.read_phantom(str(target))
    wall = named.columns["type"] == 1
    np.testing.assert_array_equal(sdf["itype"].to_numpy(), np.where(wall, 3, 1))
    np.testing.assert_array_equal(sdf["mass"].to_numpy(), named.masses)
    np.testing.assert_array_equal(sdf["iorig"].to_numpy(), named.columns["ids"])
    np.testing.assert_array_equal(sdf[["vx", "vy", "vz"]].to_numpy(), named.columns["velocity"])
    np.testing.assert_array_equal(sdf["u"].to_numpy(), named.columns["internal_energy"])
    assert sdf.params["npartoftype"] == (~wall).sum()
    assert sdf.params["npartoftype_3"] == wall.sum()
    assert sdf.params["massoftype_3"] == named.masses[wall][0]
    assert (sdf.params["udist"], sdf.params["umass"]) == (1.0, 1.0)
    assert "xmin" not in sdf.params  # a finite set: no periodic box


def test_a_dump_without_its_metadata_reads_what_phantom_holds(named, tmp_path):
    optional("sarracen")
    target = tmp_path / "tank_00000.phantom"
    registry.write(target, named, itypes={1: phantom.IBOUNDARY})
    phantom.metadata_path(target).unlink()
    back = registry.read(target)
    np.testing.assert_array_equal(back.positions, named.positions)
    np.testing.assert_array_equal(back.masses, named.masses)
    np.testing.assert_array_equal(back.columns["ids"], named.columns["ids"])
    np.testing.assert_array_equal(back.columns["type"], named.columns["type"])
    np.testing.assert_array_equal(back.density, named.density)  # the sph.rho array


def test_phantom_refuses_two_masses_in_one_itype(two_bodies, tmp_path):
    optional("sarracen")
    with pytest.raises(InputError, match="one mass per particle type"):
        registry.write(tmp_path / "t.phantom", two_bodies)
    assert list(tmp_path.iterdir()) == []


def test_phantom_sidecar_holds_the_metadata(box, tmp_path):
    optional("sarracen")
    target = tmp_path / "box_00000.phantom"
    written = registry.write(target, box)
    assert written == [target, phantom.metadata_path(target)]
    data = json.loads(phantom.metadata_path(target).read_text())
    assert data["sph_count"] == len(box)
    assert json.loads(data["sph_provenance"])["bodies"][0]["name"] == box.provenance.bodies[0].name


# --- PySPH ------------------------------------------------------------------

def test_pysph_load_reads_one_array_per_body(named, tmp_path):
    utils = optional("pysph.solver.utils")
    target = tmp_path / "tank_0.pysph-hdf5"
    registry.write(target, named)
    data = utils.load(str(target))
    assert sorted(data["arrays"]) == ["fluid", "wall"]
    assert set(data["solver_data"]) == {"t", "dt", "count"}
    for kind, array_name in enumerate(("fluid", "wall")):
        array = data["arrays"][array_name]
        rows = named.columns["type"] == kind
        assert array.get_number_of_particles() == rows.sum()
        for prop, values in (("x", named.positions[rows, 0]), ("z", named.positions[rows, 2]),
                             ("m", named.masses[rows]), ("h", named.h[rows]),
                             ("rho", named.density[rows]),
                             ("u", named.columns["velocity"][rows, 0]),
                             ("e", named.columns["internal_energy"][rows]),
                             ("ids", named.columns["ids"][rows])):
            np.testing.assert_array_equal(array.get(prop), values, err_msg=prop)
        np.testing.assert_array_equal(array.get("cell_index").reshape(-1, 3),
                                      named.columns["cell_index"][rows])
        assert not array.get("tag").any() and not array.get("pid").any()
        np.testing.assert_array_equal(array.get("gid"), np.arange(rows.sum()))


def test_pysph_names_types_without_a_body(two_bodies, tmp_path):
    utils = optional("pysph.solver.utils")
    target = tmp_path / "t.pysph-hdf5"
    registry.write(target, two_bodies)
    assert sorted(utils.load(str(target))["arrays"]) == ["body", "type1"]


def test_pysph_refuses_a_column_named_like_its_property(box, tmp_path):
    optional("h5py")
    with pytest.raises(InputError, match="name of a PySPH property"):
        registry.write(tmp_path / "t.pysph-hdf5", box.with_columns(p=np.ones(len(box)),
                                                                    gid=np.ones(len(box))))


# --- bad input ----------------------------------------------------------------

@pytest.mark.parametrize("name", FORMATS)
def test_a_set_with_no_particles_is_refused(box, tmp_path, name):
    target = _target(tmp_path, name)
    with pytest.raises(InputError, match="no particles"):
        registry.write(target, box[np.zeros(len(box), dtype=bool)], format=name)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name, options, message", [
    ("swift-ic", {"part_types": {5: 1}}, r"part_types names body types \[5\]"),
    ("swift-ic", {"part_types": {1: 6}}, r"part types 0..5"),
    ("swift-ic", {"boundary_types": ["wall"]}, r"boundary_types names body types"),
    ("swift-ic", {"units": "imperial"}, r"units must be one of si, cgs"),
    ("swift-ic", {"units": {"length": 1.0, "mass": -1.0, "time": 1.0}}, r"units\['mass'\]"),
    ("phantom", {"itypes": {7: 3}}, r"itypes names body types \[7\]"),
    ("phantom", {"itypes": {1: 0}}, r"Phantom itype 0"),
    ("phantom", {"units": {"length": 1.0}}, r"missing \['mass', 'time'\]"),
    ("pysph-hdf5", {"units": "si"}, r"takes no options \['units'\]"),
])
def test_bad_options_are_refused_naming_the_value(two_bodies, tmp_path, name, options, message):
    target = _target(tmp_path, name)
    with pytest.raises(InputError, match=message):
        registry.write(target, two_bodies, **options)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ("swift-ic", "phantom"))
def test_a_sheared_cell_is_refused(box, tmp_path, name):
    cell = np.array(box.cell)
    cell[1, 0] = 0.3 * L
    sheared = ParticleSet(dict(box.columns), cell=cell, provenance=box.provenance)
    with pytest.raises(InputError, match="orthogonal and axis-aligned"):
        registry.write(_target(tmp_path, name), sheared, format=name)


def test_unit_systems():
    assert swift.unit_system("si") == swift.UnitSystem(100.0, 1000.0, 1.0)
    assert swift.unit_system("cgs") == swift.UnitSystem(1.0, 1.0, 1.0)
    mm = swift.unit_system({"length": 1e-3, "mass": 1e-6, "time": 1e-3, "temperature": 2.0})
    assert (mm.length_cm, mm.mass_g, mm.time_s, mm.temperature_K) == (0.1, 1e-3, 1e-3, 2.0)
    with pytest.raises(InputError, match=r"unknown \['colour'\]"):
        swift.unit_system({"length": 1, "mass": 1, "time": 1, "colour": 1})


@pytest.mark.parametrize("name", FORMATS)
def test_a_file_of_another_kind_names_the_file(box, tmp_path, name):
    target = _target(tmp_path, name)
    registry.write(target, box, format="sph-h5part")
    with pytest.raises(FormatError, match=target.name):
        registry.read(target, format=name)


def test_a_truncated_dump_names_the_file(box, tmp_path):
    optional("sarracen")
    target = tmp_path / "box_00000.phantom"
    registry.write(target, box)
    data = target.read_bytes()
    for size in (len(data) - 8, len(data) * 3 // 4, 100):
        target.write_bytes(data[:size])
        with pytest.raises(FormatError, match=target.name):
            registry.read(target)


def test_missing_sarracen_names_the_extra(monkeypatch, box, tmp_path):
    import importlib.util

    from ase_sph import extras as _optional

    real = importlib.util.find_spec
    monkeypatch.setattr(_optional.importlib.util, "find_spec",
                        lambda name, *a: None if name == "sarracen" else real(name, *a))
    with pytest.raises(ImportError, match=r'pip install "ase_sph\[phantom\]"'):
        registry.write(tmp_path / "x.phantom", box)


# --- through ASE ---------------------------------------------------------------

ASE_FORMATS = {"swift-ic": "swift_ic", "phantom": "phantom", "pysph-hdf5": "pysph_hdf5"}


@pytest.mark.parametrize("name", FORMATS)
def test_ase_io_round_trip(box, tmp_path, name):
    import ase.io
    from ase.io.formats import define_external_io_format, ioformats

    optional(NEEDS[name])
    if name not in ioformats:  # the entry point, as ASE defines it from pyproject.toml
        define_external_io_format(EntryPoint(
            name=name, value=f"ase_sph.io.ase_formats:{ASE_FORMATS[name]}",
            group="ase.ioformats"))
    fmt = ioformats[name]
    assert fmt.module_name == "ase_sph.io.ase_plugin" and fmt.can_read and fmt.can_write
    atoms = box.to_atoms()
    path = tmp_path / f"set.{registry.FORMATS[name].extensions[0]}"
    ase.io.write(path, atoms, format=name)
    back = ase.io.read(path, format=name)
    np.testing.assert_array_equal(back.positions, atoms.positions)
    np.testing.assert_array_equal(back.get_masses(), atoms.get_masses())
    np.testing.assert_array_equal(back.arrays["sph_h"], atoms.arrays["sph_h"])
