"""Readers open only regular files, bounded, and refuse forged counts by name.

The second audit of issue 24: a FIFO given to read() or named as a Phantom
dump's metadata hung the reader; a link to /dev/zero was read until memory
ran out; an extxyz claiming 1e12 atoms in 105 kB ran for minutes; an H5Part
whose x was shorter than y and z ended in numpy's ValueError (exit 1).
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from conftest import optional

import ase_sph
from ase_sph.cli import main
from ase_sph.errors import FormatError, InputError


def _ball():
    return ase_sph.fill(ase_sph.Sphere([0, 0, 0], 2.5), ase_sph.net("fcc", spacing=1.0),
                        density=1.0)


@pytest.mark.parametrize("suffix", [".extxyz", ".csv", ".lmp"])
def test_read_refuses_a_fifo_without_opening_it(tmp_path, suffix):
    fifo = tmp_path / f"p{suffix}"
    os.mkfifo(fifo)  # if read() opened it, the test would block: it must not
    with pytest.raises(InputError, match="is a FIFO"):
        ase_sph.read(fifo)


def test_read_refuses_a_link_to_a_device(tmp_path):
    link = tmp_path / "f.csv"
    link.symlink_to("/dev/zero")
    start = time.perf_counter()
    with pytest.raises(InputError, match="is a character device"):
        ase_sph.read(link)
    assert time.perf_counter() - start < 1.0


def test_cli_info_of_a_fifo_is_one_line_and_exit_2(tmp_path, capsys):
    fifo = tmp_path / "p.extxyz"
    os.mkfifo(fifo)
    assert main(["info", str(fifo)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "FIFO" in err[0]


@pytest.mark.parametrize("target", ["fifo", "/dev/zero"])
def test_a_phantom_dump_s_metadata_must_be_a_regular_file(tmp_path, target):
    optional("sarracen")
    path = tmp_path / "a.phantom"
    ase_sph.write(path, _ball())
    side = next(p for p in tmp_path.iterdir() if p.name != "a.phantom")
    side.unlink()
    if target == "fifo":
        os.mkfifo(side)
    else:
        side.symlink_to(target)
    with pytest.raises(InputError, match="Phantom metadata file .* is a (FIFO|character device)"):
        ase_sph.read(path)


def test_an_extxyz_claiming_more_atoms_than_its_bytes_is_refused_at_once(tmp_path):
    path = tmp_path / "forged.extxyz"
    ase_sph.write(path, _ball())
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("1000000000000\n" + "".join(lines[1:]))
    start = time.perf_counter()
    with pytest.raises(FormatError, match="claims 1000000000000 atoms"):
        ase_sph.read(path)
    assert time.perf_counter() - start < 1.0


def test_an_extxyz_that_is_right_still_reads_bit_for_bit(tmp_path):
    ps = _ball()
    ase_sph.write(tmp_path / "b.extxyz", ps)
    back = ase_sph.read(tmp_path / "b.extxyz")
    assert np.array_equal(back.positions, ps.positions)


def test_an_h5part_whose_coordinates_differ_in_length_is_a_format_error(tmp_path, capsys):
    h5py = optional("h5py")
    path = tmp_path / "f.h5part"
    ase_sph.write(path, _ball())
    with h5py.File(path, "r+") as handle:
        x = handle["Step#0/x"][:]
        del handle["Step#0/x"]
        handle["Step#0/x"] = x[:-1]
    with pytest.raises(FormatError, match=r"f\.h5part.*'positions' has parts of different lengths"):
        ase_sph.read(path)
    assert main(["info", str(path)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
