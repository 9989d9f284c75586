"""Plots of shells, neighbour counts, slices and h scans (matplotlib, extra ``plot``).

Each function draws on the ``ax`` it is given, or on a new figure, and
returns ``(figure, axes)``. Lengths are shown in the set's own unit.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .errors import InputError
from .io._optional import require

__all__ = ["COLOR_BY", "plot_h_scan", "plot_neighbour_histogram", "plot_shells", "plot_slice"]


def _axes(ax):
    require("matplotlib", "plotting")
    if ax is not None:
        return ax.figure, ax
    import matplotlib.pyplot as plt

    return plt.subplots(figsize=(6.4, 4.0))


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
    ax.set_xlabel(f"distance d ({table.symbol} = {table.nn_distance:.6g})")
    ax.set_ylabel("particles")
    ax.set_title(f"neighbour shells of the {table.lattice} net")
    ax.legend()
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
    ax.set_xlabel("neighbours within the support")
    ax.set_ylabel("particles")
    ax.legend()
    fig.tight_layout()
    return fig, ax


def _neighbours(ps):
    from .neighbours import neighbour_counts

    return neighbour_counts(ps)


def _summation_density(ps):
    from .sums import summation_density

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
    ax.set_xlabel("xyz"[u])
    ax.set_ylabel("xyz"[v])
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
    ax.set_xlabel("h / spacing")
    ax.set_ylabel("consistency error")
    twin = ax.twinx()
    twin.step(x, scan.strict, where="mid", color="C2", alpha=0.6, label="neighbours (strict)")
    twin.set_ylabel("neighbours in the support")
    for label, value in (marks or {}).items():
        ax.axvline(value, color="C3", linestyle=":", label=label)
    lines, labels = ax.get_legend_handles_labels()
    more, more_labels = twin.get_legend_handles_labels()
    ax.legend(lines + more, labels + more_labels, fontsize="small")
    ax.set_title(f"{scan.lattice} net, {scan.kernel}")
    fig.tight_layout()
    return fig, ax
