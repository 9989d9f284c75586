"""Plots of shells, neighbour counts, slices and h scans (matplotlib, extra ``plot``).

Each function draws on the ``ax`` it is given, or on a new figure, and
returns ``(figure, axes)``. Lengths are shown in the set's own unit.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .errors import InputError
from .extras import require

__all__ = ["COLOR_BY", "plot_3d", "plot_h_scan", "plot_neighbour_histogram", "plot_shells",
           "plot_slice"]


def _axes(ax):
    require("matplotlib", "plotting")
    if ax is not None:
        return ax.figure, ax
    import matplotlib.pyplot as plt

    return plt.subplots(figsize=(6.4, 4.0))


def _legend_outside(ax) -> None:
    """The legend beside the axes, where it can hide no data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
              fontsize="small", frameon=False)


def plot_shells(table, *, ax=None):
    """Bars of the particles at each shell distance, a line of the running total.

    Parameters
    ----------
    table : ShellTable
        A uniform table (see :func:`ase_sph.neighbour_shells`).
    """
    fig, ax = _axes(ax)
    ratios = table.ratios
    width = 0.6 * float(np.min(np.diff(ratios))) if len(ratios) > 1 else 0.1
    ax.bar(ratios, table.count_at, width=width, label="particles at distance d")
    ax.plot(ratios, table.count_within, "o-", color="C1", label="particles within distance d")
    ax.set_xticks(ratios)
    ax.set_xticklabels(table.distance_labels(), rotation=45, ha="right")
    ax.set_xlabel(f"distance d (in {table.symbol} = {table.nn_distance:.6g} length units)")
    ax.set_ylabel("particles (count)")
    ax.set_title(f"neighbour shells of the {table.lattice} net")
    _legend_outside(ax)
    fig.tight_layout()
    return fig, ax


def plot_neighbour_histogram(counts, *, expected: int | None = None, ax=None):
    """Bar chart: how many particles have each neighbour count.

    Parameters
    ----------
    counts : (n,) int array or NeighbourStatistics
        Per-particle counts; a statistics object brings the net's count.
    expected : int, optional
        The infinite net's count, marked by a vertical line.
    """
    if hasattr(counts, "counts"):
        expected = counts.expected if expected is None else expected
        counts = counts.counts
    counts = np.asarray(counts)
    if counts.size == 0:
        raise InputError("plot_neighbour_histogram needs at least one count")
    values, frequencies = np.unique(counts, return_counts=True)
    fig, ax = _axes(ax)
    ax.bar(values, frequencies, width=0.8, label="particles")
    if expected is not None:
        ax.axvline(expected, color="C3", linestyle="--", label=f"infinite net: {expected}")
    ax.set_xlabel("neighbours within the support (count)")
    ax.set_ylabel("particles (count)")
    ax.set_title("neighbour counts of a particle set")
    _legend_outside(ax)
    fig.tight_layout()
    return fig, ax


def _neighbours(ps):
    from .sph.neighbours import neighbour_counts

    return neighbour_counts(ps)


def _summation_density(ps):
    from .sph.sums import summation_density

    return summation_density(ps)


#: What plot_slice can colour particles by.
COLOR_BY: dict[str, tuple[str, Callable]] = {
    "neighbours": ("neighbours within the support (cubic spline, 2h)", _neighbours),
    "mass": ("mass", lambda ps: np.asarray(ps.masses)),
    "h": ("smoothing length h", lambda ps: np.asarray(ps.h)),
    "type": ("body type", lambda ps: np.asarray(ps.columns["type"]) if "type" in ps.columns
             else np.zeros(len(ps))),
    "density": ("density", lambda ps: np.asarray(ps.density)),
    "summation_density": ("summation density (cubic spline)", _summation_density),
}
_AXES = {"x": 0, "y": 1, "z": 2}


def plot_slice(ps, *, axis: str = "z", at: float | None = None, thickness: float | None = None,
               color_by: str = "neighbours", ax=None):
    """Scatter of the particles in a slab across ``axis``, coloured by a quantity.

    Parameters
    ----------
    ps : ParticleSet
    axis : {'x', 'y', 'z'}
        Normal of the slab.
    at : float, optional
        Centre of the slab along ``axis`` (default: the middle of the set).
    thickness : float, optional
        Slab thickness (default: half the net's spacing, one layer of the
        named nets).
    color_by : str
        One of :data:`COLOR_BY`.
    """
    if axis not in _AXES:
        raise InputError(f"axis must be 'x', 'y' or 'z', got {axis!r}")
    if color_by not in COLOR_BY:
        raise InputError(f"color_by must be one of {', '.join(map(repr, COLOR_BY))}, got {color_by!r}")
    positions = np.asarray(ps.positions)
    k = _AXES[axis]
    if at is None:
        # The middle layer itself, not the gap between two layers.
        middle = 0.5 * (positions[:, k].min() + positions[:, k].max())
        at = float(positions[np.argmin(np.abs(positions[:, k] - middle)), k])
    if thickness is None:
        thickness = 0.5 * ps.spacing if np.isfinite(ps.spacing) else 0.0
    selected = np.abs(positions[:, k] - at) <= 0.5 * thickness + 1e-12 * abs(at)
    if not selected.any():
        raise InputError(f"no particle within {thickness / 2:g} of {axis} = {at:g}")
    label, quantity = COLOR_BY[color_by]
    values = np.asarray(quantity(ps))[selected]
    u, v = [j for j in range(3) if j != k]
    fig, ax = _axes(ax)
    points = ax.scatter(positions[selected, u], positions[selected, v], c=values, s=12, cmap="viridis")
    fig.colorbar(points, ax=ax, label=label)
    ax.set_aspect("equal")
    ax.set_xlabel(f"{'xyz'[u]} (length unit)")
    ax.set_ylabel(f"{'xyz'[v]} (length unit)")
    ax.set_title(f"slice {axis} = {at:.6g} ({int(selected.sum())} particles)")
    fig.tight_layout()
    return fig, ax


def plot_h_scan(scan, *, ax=None, marks: dict[str, float] | None = None):
    """Consistency errors and neighbour counts against h / spacing.

    Parameters
    ----------
    scan : HScan
        From :func:`ase_sph.scan_h`.
    marks : dict, optional
        ``{label: h / spacing}`` drawn as vertical lines (e.g. the source's
        recommendations).
    """
    fig, ax = _axes(ax)
    x = scan.h_over_spacing
    ax.plot(x, scan.zeroth_error, "o-", label="|sum V W - 1|")
    ax.plot(x, scan.gradient_error, "s-", label="max |B - I|")
    ax.set_yscale("log")
    ax.set_xlabel("h / spacing (1)")
    ax.set_ylabel("consistency error (1)")
    twin = ax.twinx()
    twin.step(x, scan.strict, where="mid", color="C2", alpha=0.6, label="neighbours (strict)")
    twin.set_ylabel("neighbours in the support (count)")
    for label, value in (marks or {}).items():
        ax.axvline(value, color="C3", linestyle=":", label=label)
    lines, labels = ax.get_legend_handles_labels()
    more, more_labels = twin.get_legend_handles_labels()
    ax.legend(lines + more, labels + more_labels, fontsize="small", frameon=False,
              loc="upper left", bbox_to_anchor=(0.0, -0.18), ncol=2)
    ax.set_title(f"{scan.lattice} net, {scan.kernel}")
    fig.tight_layout()
    return fig, ax


#: plot_3d draws at most this many particles (an even subsample beyond).
MAX_3D_POINTS = 200_000


def plot_3d(ps, *, color_by: str = "type", max_points: int = MAX_3D_POINTS, ax=None):
    """A 3D view of a set (matplotlib's mplot3d): works in a notebook and writes PNGs headless.

    Parameters
    ----------
    ps : ParticleSet
    color_by : str
        One of :data:`COLOR_BY`.
    max_points : int
        Draw an even subsample of a larger set (every k-th particle).
    ax : Axes3D, optional
        Draw here (``fig.add_subplot(projection="3d")``).
    """
    if color_by not in COLOR_BY:
        raise InputError(f"color_by must be one of {', '.join(map(repr, COLOR_BY))}, got {color_by!r}")
    require("matplotlib", "plotting")
    import matplotlib.pyplot as plt

    if ax is None:
        fig = plt.figure(figsize=(6.4, 5.0))
        ax = fig.add_subplot(projection="3d")
    fig = ax.figure
    step = max(1, -(-len(ps) // int(max_points)))
    positions = np.asarray(ps.positions)[::step]
    label, quantity = COLOR_BY[color_by]
    values = np.asarray(quantity(ps))[::step]
    points = ax.scatter(positions[:, 0], positions[:, 1], positions[:, 2], c=values, s=4,
                        cmap="viridis", depthshade=True)
    fig.colorbar(points, ax=ax, label=label, shrink=0.7, pad=0.12)
    for axis, name in zip((ax.set_xlabel, ax.set_ylabel, ax.set_zlabel), "xyz"):
        axis(f"{name} (length unit)")
    ax.set_box_aspect(np.ptp(positions, axis=0) + 1e-300)
    shown = "" if step == 1 else f", every {step}th shown"
    ax.set_title(f"{len(ps)} particles{shown}")
    return fig, ax

