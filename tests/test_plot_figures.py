"""Figures: check what is drawn, not only that nothing failed."""

import numpy as np
import pytest

from conftest import optional
from ase_sph import Box, InputError, fill, neighbour_shells, neighbour_statistics, net, scan_h

matplotlib = optional("matplotlib")
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ase_sph import plot  # noqa: E402


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def test_shells_bars_and_labels():
    table = neighbour_shells(net("fcc", spacing=1.0), n_shells=5)
    fig, ax = plot.plot_shells(table)
    bars = ax.patches
    assert [round(b.get_height()) for b in bars] == [12, 6, 24, 12, 24]
    np.testing.assert_allclose([b.get_x() + b.get_width() / 2 for b in bars], table.ratios)
    assert [t.get_text() for t in ax.get_xticklabels()] == table.distance_labels()
    line = ax.get_lines()[0]
    assert line.get_ydata().tolist() == [12, 18, 42, 54, 78]
    assert "fcc" in ax.get_title()


def test_histogram_bars_and_expected_line():
    ps = fill(Box([0, 0, 0], [4, 4, 4]), net("cubic", spacing=1.0), density=1.0, h=0.5)
    stats = neighbour_statistics(ps)
    fig, ax = plot.plot_neighbour_histogram(stats)
    heights = {round(b.get_x() + b.get_width() / 2): round(b.get_height()) for b in ax.patches}
    assert heights == {3: 8, 4: 24, 5: 24, 6: 8}
    assert ax.get_lines()[0].get_xdata()[0] == 6
    assert ax.get_xlabel() == "neighbours within the support (count)"


def test_draws_on_a_given_axes():
    fig, ax = plt.subplots()
    table = neighbour_shells(net("cubic", spacing=1.0), n_shells=3)
    fig2, ax2 = plot.plot_shells(table, ax=ax)
    assert ax2 is ax and fig2 is fig


@pytest.mark.parametrize("color_by", list(plot.COLOR_BY))
def test_slice_points(color_by):
    ps = fill(Box([0, 0, 0], [4, 4, 4]), net("cubic", spacing=1.0), density=1.0)
    fig, ax = plot.plot_slice(ps, axis="z", color_by=color_by)
    offsets = ax.collections[0].get_offsets()
    assert len(offsets) == 16  # one layer of the 4 x 4 x 4 block
    assert "16 particles" in ax.get_title()
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x (length unit)", "y (length unit)")


def test_slice_errors():
    ps = fill(Box([0, 0, 0], [4, 4, 4]), net("cubic", spacing=1.0), density=1.0)
    with pytest.raises(InputError, match="axis must be"):
        plot.plot_slice(ps, axis="w")
    with pytest.raises(InputError, match="color_by must be one of"):
        plot.plot_slice(ps, color_by="temperature")
    with pytest.raises(InputError, match="no particle within"):
        plot.plot_slice(ps, at=100.0)


def test_h_scan_lines_and_marks():
    scan = scan_h(net("cubic", spacing=1.0), h_over_spacing=[1.0, 1.25, 1.5])
    fig, ax = plot.plot_h_scan(scan, marks={"1.25c": 1.25, "1.5c": 1.5})
    lines = ax.get_lines()
    np.testing.assert_allclose(lines[0].get_ydata(), scan.zeroth_error)
    np.testing.assert_allclose(lines[1].get_ydata(), scan.gradient_error)
    assert [line.get_xdata()[0] for line in lines[2:]] == [1.25, 1.5]
    assert ax.get_yscale() == "log"


def test_histogram_needs_counts():
    with pytest.raises(InputError, match="at least one count"):
        plot.plot_neighbour_histogram(np.array([], dtype=int))


def _figures():
    ps = fill(Box([0, 0, 0], [4, 4, 4]), net("fcc", spacing=1.0), density=1.0)
    yield "shells", plot.plot_shells(neighbour_shells(net("fcc", spacing=1.0), n_shells=5))
    yield "histogram", plot.plot_neighbour_histogram(neighbour_statistics(ps))
    yield "slice", plot.plot_slice(ps, axis="z")
    yield "h-scan", plot.plot_h_scan(scan_h(net("fcc", spacing=1.0), h_over_spacing=[1.0, 1.2, 1.4]))
    yield "3d", plot.plot_3d(ps, color_by="neighbours")


def test_every_figure_has_units_a_title_and_a_legend_off_the_data():
    import re

    for name, (fig, ax) in _figures():
        fig.canvas.draw()
        labels = [ax.get_xlabel(), ax.get_ylabel()] + (
            [ax.get_zlabel()] if hasattr(ax, "get_zlabel") else [])
        for label in labels:
            assert re.search(r"\(.+\)", label), f"{name}: axis label {label!r} has no unit"
        assert ax.get_title(), f"{name}: no title"
        legend = ax.get_legend()
        if legend is not None:
            box, area = legend.get_window_extent(), ax.get_window_extent()
            overlap = box.overlaps(area) and not (box.x0 >= area.x1 or box.y1 <= area.y0)
            assert not overlap, f"{name}: the legend sits on the data"


def test_3d_view_renders_a_png_headless(tmp_path):
    ps = fill(Box([0, 0, 0], [4, 4, 4]), net("fcc", spacing=1.0), density=1.0)
    fig, ax = plot.plot_3d(ps, max_points=50)
    target = tmp_path / "view.png"
    fig.savefig(target)
    assert target.stat().st_size > 10_000
    assert "every" in ax.get_title()  # the subsample says so
    with pytest.raises(InputError, match="color_by"):
        plot.plot_3d(ps, color_by="colour")
