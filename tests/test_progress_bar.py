import io

import pytest

from ase_sph import Box, Sphere, fill, net
from ase_sph.progress import progress_bar, report


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_no_bar_unless_a_terminal():
    stream = io.StringIO()
    with progress_bar(stream):
        report("writing", 5, 10)
        report("writing", 10, 10)
    assert stream.getvalue() == ""


def test_bar_on_a_terminal():
    stream = Terminal()
    with progress_bar(stream):
        report("writing", 10, 10)
    assert "writing" in stream.getvalue() and "100%" in stream.getvalue()
    assert stream.getvalue().endswith("\n")


def test_fill_reports_progress():
    stream = Terminal()
    with progress_bar(stream, force=True):
        fill(Sphere([0, 0, 0], 5.0), net("fcc", spacing=1.0), density=1.0)
    assert "filling" in stream.getvalue() and "100%" in stream.getvalue()


def _recorded(monkeypatch):
    """Install a reporter that records every report; write rows in blocks of 10."""
    from ase_sph import progress
    from ase_sph.io import _text

    calls = []
    monkeypatch.setattr(_text, "_ROWS_PER_CHUNK", 10)
    token = progress._REPORTER.set(lambda task, done, total: calls.append((task, done, total)))
    return calls, lambda: progress._REPORTER.reset(token)


@pytest.mark.parametrize("extension", ["lmp", "csv", "extxyz"])
def test_text_writers_report_from_the_start(tmp_path, monkeypatch, extension):
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=1.0)
    calls, reset = _recorded(monkeypatch)
    try:
        ps.write(tmp_path / f"set.{extension}")
    finally:
        reset()
    writing = [done for task, done, total in calls if task == "writing" and total == 27]
    assert writing[0] == 0
    assert writing[-3:] == [10, 20, 27]
    assert writing == sorted(writing)


def test_lammps_reports_before_it_finds_the_atom_types(tmp_path, monkeypatch):
    from ase_sph.io import lammps

    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=1.0)
    calls, reset = _recorded(monkeypatch)
    real = lammps._types
    monkeypatch.setattr(lammps, "_types", lambda s: (calls.append("types"), real(s))[1])
    try:
        ps.write(tmp_path / "set.lmp")
    finally:
        reset()
    assert calls[:2] == [("writing", 0, 27), "types"]
