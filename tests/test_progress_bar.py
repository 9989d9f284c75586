import io

from ase_sph import Sphere, fill, net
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
