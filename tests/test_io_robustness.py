"""Robustness of ase_sph's own flat formats: csv, extxyz, H5Part and VTU.

Truncated, corrupted, non-finite and malformed files are refused with a
FormatError that names the file; unusual metadata text and the empty set
round-trip (or, for VTU, are refused before anything is written).
"""

import base64
import json
import re

import numpy as np
import pytest

import ase_sph
from ase_sph import ColumnError, FormatError, InputError, ParticleSet
from ase_sph.io import registry
from conftest import optional

FORMATS = ("sph-csv", "extxyz", "sph-h5part", "sph-vtu")
TEXT_FORMATS = ("sph-csv", "extxyz")
NEEDS = {"sph-vtu": "meshio", "sph-h5part": "h5py"}
CSV_FIELD = "sph_metadata:"
VTU_MAGIC = b"<!--ase_sph particle set "

#: A domain text with every character that has broken a header: a newline,
#: quotes, a backslash, an equals sign and a non-ASCII letter.
ODD_TEXT = 'Odd(line one\nline two "quoted" \'single\' back\\slash a=b µm T)'


class OddDomain:
    """A user's cube [0, 2]^3 whose repr is hard to carry in a file header."""

    dim = 3
    volume = 8.0

    def __init__(self, text=ODD_TEXT):
        self.text = text

    @property
    def bounds(self):
        return np.zeros(3), np.full(3, 2.0)

    def contains(self, points):
        points = np.asarray(points)
        return np.all((points >= 0.0) & (points <= 2.0), axis=1)

    def __repr__(self):
        return self.text


def _odd_set(text=ODD_TEXT):
    return ase_sph.fill(OddDomain(text), ase_sph.net("cubic", spacing=1.0), density=1.0)


@pytest.fixture
def odd():
    return _odd_set()


@pytest.fixture
def rich(odd):
    # A last column of long floats, so that a cut inside the last number
    # leaves a shorter number that still parses.
    return odd.with_columns(tracer=np.linspace(1.0, 2.0, len(odd)) / 3.0)


def _target(tmp_path, name, stem="set"):
    if name in NEEDS:
        optional(NEEDS[name])
    return tmp_path / f"{stem}.{registry.FORMATS[name].extensions[0]}"


def _written(ps, tmp_path, name, stem="set"):
    target = _target(tmp_path, name, stem)
    registry.write(target, ps, format=name)
    return target


def _refused(target, name, *extra):
    """Read ``target``; assert a FormatError naming it (and the ``extra`` texts)."""
    with pytest.raises(FormatError, match=re.escape(str(target))) as caught:
        registry.read(target, format=name)
    for text in extra:
        assert text in str(caught.value)
    return caught.value


def _same_columns(a, b):
    assert list(a.columns) == list(b.columns)
    for column, array in a.columns.items():
        assert b.columns[column].dtype == array.dtype, column
        assert b.columns[column].shape == array.shape, column
        np.testing.assert_array_equal(b.columns[column], array, err_msg=column)


# --- editing written files ------------------------------------------------

def _lines(target):
    return target.read_text(encoding="ascii").split("\n")


def _write_lines(target, lines):
    target.write_bytes("\n".join(lines).encode("utf-8"))


def _extxyz_field(target, flat):
    """Index in a row of the field ``flat`` (``pos``, ``masses``, ``sph_h`` ...)."""
    from ase.io.extxyz import key_val_str_to_dict

    spec = key_val_str_to_dict(_lines(target)[1])["Properties"].split(":")
    index = 0
    for key, _, width in zip(spec[::3], spec[1::3], spec[2::3]):
        if key == flat:
            return index
        index += int(width)
    raise KeyError(flat)


def _csv_metadata(header):
    """The metadata of a csv header line (its last field, base64 JSON)."""
    field = header.split(",")[-1]
    assert field.startswith(CSV_FIELD), field[:40]
    return json.loads(base64.b64decode(field[len(CSV_FIELD):]))


def _csv_header(header, metadata):
    """The header line with its metadata field replaced by ``metadata``."""
    fields = header.split(",")
    fields[-1] = CSV_FIELD + base64.b64encode(json.dumps(metadata).encode()).decode()
    return ",".join(fields)


def _csv_header_edit(edit):
    """A corruption that replaces the csv's metadata field by ``edit(field)``."""
    def rewrite(data):
        header, rest = data.decode().split("\n", 1)
        fields = header.split(",")
        fields[-1] = edit(fields[-1])
        return (",".join(fields) + "\n" + rest).encode()

    return rewrite


def _vtu_rewrite(target, edit_mesh):
    """Rewrite a VTU through meshio after ``edit_mesh(mesh)``, keeping its metadata comment."""
    import meshio

    comment = target.read_bytes().split(b"\n")[1]
    assert comment.startswith(VTU_MAGIC)
    mesh = meshio.vtu.read(str(target))
    edit_mesh(mesh)
    meshio.write(str(target), mesh, file_format="vtu", binary=True)
    declaration, rest = target.read_bytes().split(b"\n", 1)
    target.write_bytes(declaration + b"\n" + comment + b"\n" + rest)


def _set_metadata(target, name, key, value):
    """Put ``key = value`` into the metadata of a written file, as the format spells it."""
    if name == "sph-csv":
        lines = _lines(target)
        metadata = _csv_metadata(lines[0])
        metadata[key] = value
        lines[0] = _csv_header(lines[0], metadata)
        _write_lines(target, lines)
    elif name == "extxyz":
        from ase.io.extxyz import key_val_dict_to_str

        if key == "sph_cell":  # extxyz spells the cell Lattice
            key, value = "Lattice", " ".join(map(str, value)) if isinstance(value, list) else value
        lines = _lines(target)
        lines[1] += " " + key_val_dict_to_str({key: value})  # a later key wins
        _write_lines(target, lines)
    elif name == "sph-h5part":
        import h5py

        with h5py.File(target, "r+") as handle:
            handle.attrs[key] = value
    else:
        data = target.read_bytes()
        declaration, comment, rest = data.split(b"\n", 2)
        metadata = json.loads(base64.b64decode(comment[len(VTU_MAGIC):-3]))
        metadata[key] = value
        comment = VTU_MAGIC + base64.b64encode(json.dumps(metadata).encode()) + b"-->"
        target.write_bytes(b"\n".join([declaration, comment, rest]))


def _set_value(target, name, flat, row, value):
    """Put ``value`` (text for text formats) into flat column ``flat`` at ``row``."""
    if name == "sph-csv":
        lines = _lines(target)
        fields = lines[1 + row].split(",")
        fields[lines[0].split(",").index(flat)] = value
        lines[1 + row] = ",".join(fields)
        _write_lines(target, lines)
    elif name == "extxyz":
        key = {"x": "pos", "mass": "masses"}.get(flat, f"sph_{flat}")
        index = 1 + _extxyz_field(target, key)
        lines = _lines(target)
        fields = lines[2 + row].split(" ")
        fields[index] = value
        lines[2 + row] = " ".join(fields)
        _write_lines(target, lines)
    elif name == "sph-h5part":
        import h5py

        with h5py.File(target, "r+") as handle:
            dataset = handle["Step#0"][flat]
            values = dataset[()]
            values[row] = float(value)
            dataset[...] = values
    else:
        def edit(mesh):
            if flat == "x":
                mesh.points[row, 0] = float(value)
            else:
                mesh.point_data[flat][row] = float(value)

        _vtu_rewrite(target, edit)


# --- 17: truncation and the particle count --------------------------------

@pytest.mark.parametrize("name", TEXT_FORMATS)
def test_text_file_cut_at_a_line_boundary_is_refused_with_both_counts(odd, tmp_path, name):
    target = _written(odd, tmp_path, name)
    lines = _lines(target)  # the last entry is "" after the final newline
    _write_lines(target, lines[:-3] + [""])
    _refused(target, name, str(len(odd)), str(len(odd) - 2))


def test_csv_states_its_particle_count(odd, tmp_path):
    target = _written(odd, tmp_path, "sph-csv")
    metadata = _csv_metadata(_lines(target)[0])
    assert metadata["sph_count"] == len(odd)


@pytest.mark.parametrize("name", TEXT_FORMATS)
def test_text_file_cut_inside_its_last_number_is_refused(rich, tmp_path, name):
    target = _written(rich, tmp_path, name)
    data = target.read_bytes()
    assert data.endswith(b"\n") and data[-3:-1].isdigit()
    target.write_bytes(data[:-2])  # the newline and the last digit
    _refused(target, name, "truncated")


def test_h5part_with_fewer_particles_than_its_count_is_refused(odd, tmp_path):
    h5py = optional("h5py")
    target = _written(odd, tmp_path, "sph-h5part")
    with h5py.File(target, "r+") as handle:
        step = handle["Step#0"]
        for key in list(step):
            values = step[key][()]
            del step[key]
            step.create_dataset(key, data=values[:-2])
    _refused(target, "sph-h5part", str(len(odd)), str(len(odd) - 2))


def test_vtu_with_fewer_points_than_its_count_is_refused(odd, tmp_path):
    optional("meshio")
    target = _written(odd, tmp_path, "sph-vtu")
    shorter = _written(odd[: len(odd) - 2], tmp_path, "sph-vtu", stem="shorter")
    # The shorter file's points under the whole set's metadata.
    comment = target.read_bytes().split(b"\n")[1]
    declaration, _, rest = shorter.read_bytes().split(b"\n", 2)
    shorter.write_bytes(b"\n".join([declaration, comment, rest]))
    _refused(shorter, "sph-vtu", str(len(odd)), str(len(odd) - 2))


# --- 18: unusual metadata text, malformed metadata values ------------------

# Three lengths: the base64 of the provenance ends with no, one and two "=";
# in an extxyz header a value ending with "=" swallowed the next key
# (sph_columns), and with it the dtype of a user column.
@pytest.mark.parametrize("text", [ODD_TEXT, ODD_TEXT + "x", ODD_TEXT + "xy"])
@pytest.mark.parametrize("name", FORMATS)
def test_a_domain_text_with_newline_quotes_backslash_and_micro_round_trips(tmp_path, name, text):
    ps = _odd_set(text)
    ps = ps.with_columns(flag=np.arange(len(ps)) % 2 == 0)
    assert ps.provenance.single.domain_text == text
    back = registry.read(_written(ps, tmp_path, name), format=name)
    assert back.provenance.single.domain_text == text
    _same_columns(ps, back)


@pytest.mark.parametrize("name", FORMATS)
def test_metadata_text_that_is_not_base64_round_trips(odd, tmp_path, name, monkeypatch):
    # encode_json hides such text in base64; the formats must carry it without that help.
    real = ParticleSet.metadata

    def plain(self):
        info = real(self)
        info["sph_provenance"] = json.dumps(self.provenance.as_dict(), ensure_ascii=False)
        return info

    monkeypatch.setattr(ParticleSet, "metadata", plain)
    back = registry.read(_written(odd, tmp_path, name), format=name)
    assert back.provenance.single.domain_text == ODD_TEXT


HEADER_TEXTS = ["T", "F", "true", "1", "1 2", "2.5", "a b", "", " x", "x\ny", 'q"uote',
                "back\\slash", "µ", "a=b", "ends with =", "_JSON [1]", "base64:!!"]


@pytest.mark.parametrize("ascii_only", [True, False])
@pytest.mark.parametrize("text", HEADER_TEXTS)
def test_an_extxyz_header_value_comes_back_as_written(text, ascii_only):
    # JSON text as encode_json writes it (base64 where it holds a backslash)
    # and as plain JSON, a string or an object holding the string.
    from ase.io.extxyz import key_val_dict_to_str, key_val_str_to_dict

    from ase_sph.io.extxyz import header_value
    from ase_sph.particles.metadata import decode_json, encode_json

    for value in (text, {"domain_text": text, "n": 1}):
        for written in (encode_json(value), json.dumps(value, ensure_ascii=ascii_only)):
            info = {"sph_a": header_value("sph_a", written), "sph_b": header_value("sph_b", "{}")}
            line = key_val_dict_to_str(info)
            assert line.isascii() and "\n" not in line
            back = key_val_str_to_dict(line)
            assert list(back) == ["sph_a", "sph_b"], line
            assert decode_json(back["sph_a"]) == value
            assert decode_json(back["sph_b"]) == {}


def test_ase_reads_every_extxyz_header_value_ase_sph_writes_as_written(odd, tmp_path):
    # No key ase_sph writes is a bare T/F or a number in a string: ASE gives
    # every one back with its type.
    from ase.io.extxyz import key_val_str_to_dict

    from ase_sph.particles.metadata import decode_json

    flagged = odd.with_columns(flag=np.arange(len(odd)) % 2 == 0)
    target = _written(flagged, tmp_path, "extxyz")
    header = key_val_str_to_dict(_lines(target)[1])
    for key, value in flagged.metadata().items():
        if isinstance(value, str):
            assert isinstance(header[key], str), key
            assert decode_json(header[key]) == decode_json(value), key
        elif key != "sph_cell":  # Lattice carries the cell
            assert isinstance(header[key], (int, np.integer)) and header[key] == value, key


MALFORMED = [
    ("sph_columns", 5),
    ("sph_columns", "[1, 2]"),
    ("sph_columns", '{"positions": "f8"}'),
    ("sph_columns", '{"positions": ["nonsense", 3]}'),
    ("sph_columns", '{"positions": ["<U8", 3]}'),
    ("sph_columns", '{"positions": ["<f8", 0]}'),
    ("sph_columns", "not json"),
    ("sph_columns", ["a", "b"]),
    ("sph_cell", [1.0, 2.0, 3.0, 4.0]),
    ("sph_cell", "abc"),
    ("sph_cell", [1.0, 0, 0, 0, 1, 0, 0, 0, 0]),  # no volume
    ("sph_provenance", "[1, 2]"),
    ("sph_provenance", "3"),
    ("sph_provenance", 7),
    ("sph_provenance", ["a", "b"]),
    ("sph_provenance", '{"bodies": "abc"}'),
    ("sph_provenance", '{"bodies": [1]}'),
    ("sph_provenance", '{"bodies": [{"net": "fcc"}]}'),
    ("sph_provenance", '{"bodies": [{"net": {"name": "x"}}]}'),
    ("sph_provenance", '{"bodies": [{"density": "heavy"}]}'),
    ("sph_provenance", '{"bodies": [{"domain": {"kind": "blob"}}]}'),
    ("sph_provenance", "base64:!!"),
    ("sph_uniform", "[]"),
    ("sph_format", "two"),
    ("sph_count", -1),
    ("sph_count", "9"),
    ("sph_count", 7.5),
    ("sph_count", True),
]


@pytest.mark.parametrize("key, value", MALFORMED, ids=[f"{k}={v!r}" for k, v in MALFORMED])
@pytest.mark.parametrize("name", FORMATS)
def test_malformed_metadata_is_a_format_error_naming_the_file(odd, tmp_path, name, key, value):
    periodic = ase_sph.fill(ase_sph.Box([0, 0, 0], [2, 2, 2]), ase_sph.net("cubic", spacing=1.0),
                            density=1.0, periodic=True)
    target = _written(periodic if key == "sph_cell" else odd, tmp_path, name)
    _set_metadata(target, name, key, value)
    _refused(target, name)


def test_h5part_array_where_a_string_belongs_is_a_format_error(odd, tmp_path):
    h5py = optional("h5py")
    target = _written(odd, tmp_path, "sph-h5part")
    with h5py.File(target, "r+") as handle:
        handle.attrs["sph_columns"] = np.array([1.0, 2.0])
    _refused(target, "sph-h5part", "sph_columns", "string")


# --- 19: non-finite values -------------------------------------------------

@pytest.mark.parametrize("flat, text", [("x", "nan"), ("x", "1e999"), ("mass", "-inf"),
                                        ("h", "0"), ("mass", "NaN")])
@pytest.mark.parametrize("name", FORMATS)
def test_a_non_finite_or_non_positive_value_is_a_format_error_naming_the_file(
        odd, tmp_path, name, flat, text):
    target = _written(odd, tmp_path, name)
    _set_value(target, name, flat, 3, text)
    _refused(target, name)


@pytest.mark.parametrize("column, value", [("positions", np.nan), ("positions", np.inf),
                                           ("masses", np.inf), ("masses", -1.0), ("h", 0.0),
                                           ("rho", np.nan), ("volume", 0.0)])
def test_a_set_cannot_hold_values_a_writer_would_have_to_refuse(odd, column, value):
    columns = {name: np.array(array) for name, array in odd.columns.items()}
    columns[column][2] = value
    with pytest.raises(ColumnError, match=column):
        ParticleSet(columns)
    with pytest.raises(ColumnError, match=column):
        odd.with_columns(**{column: columns[column]})


# --- 21: the empty set -----------------------------------------------------

@pytest.mark.parametrize("name", ("sph-csv", "extxyz", "sph-h5part"))
def test_the_empty_set_round_trips(odd, tmp_path, name):
    empty = odd[odd.positions[:, 0] > 1e9]
    assert len(empty) == 0
    back = registry.read(_written(empty, tmp_path, name), format=name)
    _same_columns(empty, back)
    assert back.positions.shape == (0, 3) and back.masses.shape == (0,)
    assert back.provenance.single.domain_text == ODD_TEXT


def test_the_empty_set_is_refused_by_vtu_before_writing(odd, tmp_path):
    target = _target(tmp_path, "sph-vtu")
    with pytest.raises(InputError, match="empty particle set"):
        registry.write(target, odd[[]], format="sph-vtu")
    assert list(tmp_path.iterdir()) == []


def test_an_empty_csv_without_a_count_is_refused(odd, tmp_path):
    target = _written(odd, tmp_path, "sph-csv")
    lines = _lines(target)
    metadata = _csv_metadata(lines[0])
    del metadata["sph_count"]
    _write_lines(target, [_csv_header(lines[0], metadata), ""])
    _refused(target, "sph-csv", "no rows")


# --- every read error names the file ----------------------------------------

PNG = b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\x00\x00\x00\x10" + bytes(range(256))


def _cut(fraction):
    return lambda data: data[: int(len(data) * fraction)]


def _replace(old, new, count=1):
    def edit(data):
        assert old in data, old
        return data.replace(old, new, count)

    return edit


def _csv_row(edit):
    def rewrite(data):
        lines = data.decode().split("\n")
        lines[2] = edit(lines[2].split(","))
        return "\n".join(lines).encode("utf-8", "surrogateescape")

    return rewrite


def _extxyz_row(edit):
    def rewrite(data):
        lines = data.decode().split("\n")
        lines[3] = edit(lines[3].split(" "))
        return "\n".join(lines).encode()

    return rewrite


COMMON = {
    "empty": lambda data: b"",
    "png": lambda data: PNG,
    "text": lambda data: b"this is not a particle set\n1 2 3\n",
    "half": _cut(0.5),
    "three-quarters": _cut(0.75),
    "last-bytes": lambda data: data[:-7],
}

CORRUPTIONS = {
    "sph-csv": {
        "non-numeric": _csv_row(lambda f: ",".join(f[:2] + ["abc"] + f[3:])),
        "field-missing": _csv_row(lambda f: ",".join(f[:-1])),
        "field-extra": _csv_row(lambda f: ",".join(f + ["1"])),
        "short-header": lambda data: data.replace(b"x,y,z,", b"x,y,", 1),
        "repeated-header": lambda data: data.replace(b"x,y,z,", b"x,x,z,", 1),
        "metadata-not-base64": _csv_header_edit(lambda field: field + "%%"),
        "metadata-not-json": _csv_header_edit(
            lambda field: CSV_FIELD + base64.b64encode(b'{sph_format"').decode()),
        "metadata-not-object": _csv_header_edit(
            lambda field: CSV_FIELD + base64.b64encode(b"[1]").decode()),
        "metadata-twice": lambda data: (b"# ase_sph particle set {}\n" + data),
        "only-header": lambda data: data.split(b"\n", 1)[0] + b"\n",
        "binary-row": _csv_row(lambda f: "\udcff".join(f)),
    },
    "extxyz": {
        "non-numeric": _extxyz_row(lambda f: " ".join(f[:2] + ["abc"] + f[3:])),
        "field-missing": _extxyz_row(lambda f: " ".join(f[:-1])),
        "count-larger": lambda data: b"9" + data[1:],
        "count-smaller": lambda data: b"7" + data[1:],
        "count-not-a-number": lambda data: b"x" + data[1:],
        "no-sph-arrays": _replace(b"sph_h:R:1", b"sph_q:R:1"),
        "properties-short": _replace(b":sph_cell_index:I:3", b""),
    },
    "sph-h5part": {
        "cut-superblock": lambda data: data[:40],
        "zeroed-middle": lambda data: data[:2048] + bytes(len(data) - 4096) + data[-2048:],
    },
    "sph-vtu": {
        "no-h": lambda data: re.sub(rb'<DataArray[^>]*Name="h".*?</DataArray>\n', b"", data,
                                    flags=re.S),
        "bad-array": lambda data: re.sub(rb'(Name="rho" format="binary">\n)(\S{12})',
                                         rb"\1!!!!????####", data),
        "points-count": _replace(b'NumberOfPoints="8"', b'NumberOfPoints="9"'),
        "comment-not-base64": lambda data: data.replace(VTU_MAGIC, VTU_MAGIC + b"%%", 1),
        "comment-not-json": lambda data: re.sub(
            re.escape(VTU_MAGIC) + rb"\S*-->", VTU_MAGIC + base64.b64encode(b"{oops}") + b"-->",
            data, count=1),
        "not-vtk": _replace(b"<VTKFile", b"<VTKFail"),
    },
}

CASES = [(name, label, edit) for name in FORMATS
         for label, edit in {**COMMON, **CORRUPTIONS[name]}.items()]


@pytest.mark.parametrize("name, label, edit", CASES,
                         ids=[f"{name}-{label}" for name, label, _ in CASES])
def test_a_corrupted_file_is_a_format_error_naming_the_file(odd, tmp_path, name, label, edit):
    target = _written(odd, tmp_path, name)
    data = target.read_bytes()
    corrupted = edit(data)
    assert corrupted != data, label
    target.write_bytes(corrupted)
    _refused(target, name)


def test_h5part_structure_errors_name_the_file(odd, tmp_path):
    h5py = optional("h5py")
    edits = {
        "no-h": lambda f: f["Step#0"].__delitem__("h"),
        "no-step": lambda f: f.__delitem__("Step#0"),
        "two-dimensional": lambda f: (f["Step#0"].__delitem__("rho"),
                                      f["Step#0"].create_dataset("rho", data=np.ones((8, 2)))),
        "text-dataset": lambda f: (f["Step#0"].__delitem__("rho"),
                                   f["Step#0"].create_dataset("rho", data=np.array([b"a"] * 8))),
        "group-in-step": lambda f: f["Step#0"].create_group("extra"),
        "step-a-dataset": lambda f: (f.__delitem__("Step#0"),
                                     f.create_dataset("Step#0", data=np.ones(3))),
        "bytes-attribute": lambda f: f.attrs.__setitem__("sph_columns", np.bytes_(b"\xff\xfe")),
    }
    for label, edit in edits.items():
        target = _written(odd, tmp_path, "sph-h5part", stem=label)
        with h5py.File(target, "r+") as handle:
            edit(handle)
        _refused(target, "sph-h5part")
