"""Issue 24, files: sets that read back anywhere, writes that stay where they belong.

Each test reproduces an audit case. No test replaces or reads a device for
real: special files are FIFOs made in ``tmp_path`` (a write that opened one
would block, so the refusal is checked by ``stat`` before any open), and the
loaders that must not run are replaced by ones that fail the test.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from ase_sph.cli import main
from ase_sph.errors import FileExistsInputError
from ase_sph.io.atomic import atomic_write

BOX = ["--box", "0", "0", "0", "0.004", "0.004", "0.004"]
FILL = ["fill", "--spacing", "0.001", "--density", "1000", *BOX]


def _writing(text: str):
    return lambda temporary: Path(temporary).write_text(text)


def _fifo(tmp_path: Path, name: str = "pipe") -> Path:
    path = tmp_path / name
    os.mkfifo(path)
    return path


def _one_error_line(capsys) -> str:
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ase-sph: error: "), captured.err
    return lines[0]


# --------------------------------------------------------------------------
# Cause 5: force replaced any non-directory, FIFOs and device nodes included


@pytest.mark.parametrize("force", [True, False])
@pytest.mark.parametrize("through_link", [False, True])
def test_atomic_write_refuses_a_fifo_force_or_not(tmp_path, force, through_link):
    fifo = _fifo(tmp_path)
    target = fifo
    if through_link:
        target = tmp_path / "link.txt"
        target.symlink_to(fifo)
    written = []
    with pytest.raises(FileExistsInputError, match="FIFO") as caught:
        atomic_write(target, lambda tmp: written.append(tmp), force=force)
    assert str(target) in str(caught.value)
    assert not written  # refused before anything was written
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert os.path.islink(target) == through_link
    assert sorted(os.listdir(tmp_path)) == sorted({"pipe", target.name})


def test_atomic_write_refuses_a_device_without_touching_it(tmp_path, monkeypatch):
    # /dev/full itself stays out of reach: a link to it, and os.replace and
    # os.link made to fail the test if the publication were ever reached.
    link = tmp_path / "full.txt"
    link.symlink_to("/dev/full")

    def never(*args, **kwargs):
        raise AssertionError("a device was about to be replaced")

    monkeypatch.setattr(os, "replace", never)
    monkeypatch.setattr(os, "link", never)
    with pytest.raises(FileExistsInputError, match="character device"):
        atomic_write(link, _writing("x"), force=True)
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_atomic_write_refuses_a_special_file_appearing_before_publication(tmp_path):
    # The check at publication too: a FIFO made while the writer ran.
    target = tmp_path / "out.txt"

    def write(temporary):
        Path(temporary).write_text("new")
        os.mkfifo(target)

    with pytest.raises(FileExistsInputError, match="FIFO"):
        atomic_write(target, write, force=True)
    assert stat.S_ISFIFO(os.lstat(target).st_mode)
    assert os.listdir(tmp_path) == ["out.txt"]


def test_cli_fill_with_force_onto_a_fifo_is_one_line_and_exit_2(tmp_path, capsys):
    fifo = _fifo(tmp_path, "set.extxyz")
    assert main([*FILL, "-o", str(fifo), "--force"]) == 2
    line = _one_error_line(capsys)
    assert "FIFO" in line and str(fifo) in line
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert os.listdir(tmp_path) == ["set.extxyz"]


# --------------------------------------------------------------------------
# Weak rows of io/atomic.py


def test_force_keeps_the_replaced_files_mode(tmp_path):
    target = tmp_path / "private.txt"
    target.write_text("old")
    os.chmod(target, 0o600)
    atomic_write(target, _writing("new"), force=True)
    assert target.read_text() == "new"
    assert stat.S_IMODE(os.stat(target).st_mode) == 0o600


def test_a_name_near_name_max_has_a_temporary(tmp_path):
    limit = os.pathconf(tmp_path, "PC_NAME_MAX")
    target = tmp_path / ("n" * (limit - 10 - len(".txt")) + ".txt")
    assert len(target.name) == limit - 10
    atomic_write(target, _writing("first"))
    seen = []

    def write(temporary):
        seen.append(Path(temporary))
        Path(temporary).write_text("second")

    atomic_write(target, write, force=True)
    assert target.read_text() == "second"
    assert seen[0].parent == tmp_path and seen[0].suffix == ".txt"
    assert os.listdir(tmp_path) == [target.name]
