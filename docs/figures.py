"""The figures the README and the docs show, made from the package itself.

Run ``python docs/figures.py DIR`` (the docs build and a test do): writes
``dambreak.png``, a slice of the dam-break case coloured by body type.
"""

from __future__ import annotations

import sys
from pathlib import Path


def dambreak(folder: Path, *, spacing: float = 0.002) -> Path:
    """A slice through the dam break of notebook 05: water (0) and tank walls (1)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ase_sph import Box, bodies, fill, hydrostatic, net, walls
    from ase_sph.generate.origin import default_origin

    fcc = net("fcc", spacing=spacing)
    tank, water = Box([0, 0, 0], [0.10, 0.02, 0.06]), Box([0, 0, 0], [0.04, 0.02, 0.03])
    fluid = fill(water, fcc, density=1000.0, origin=default_origin(tank, fcc))
    wall = walls(tank, fcc, density=1000.0, open_sides=("+z",))
    case = hydrostatic(bodies(fluid=fluid, wall=wall), c0=20.0, surface=0.03)
    y = case.positions[:, 1]
    middle = y[abs(y - 0.01).argmin()]
    slab = abs(y - middle) < 0.25 * spacing
    is_wall = slab & (case.columns["type"] == 1)
    is_water = slab & (case.columns["type"] == 0)
    below = case.positions[is_wall & (case.positions[:, 2] < 0), 2]
    layers = len(set(below.round(9)))
    fig, ax = plt.subplots(figsize=(7.0, 3.4))
    ax.scatter(case.positions[is_wall, 0], case.positions[is_wall, 2], s=9, c="0.55",
               label=f"wall (type 1), {layers} layers below the water")
    points = ax.scatter(case.positions[is_water, 0], case.positions[is_water, 2], s=9,
                        c=case.density[is_water] - 1000.0, cmap="viridis",
                        label="water (type 0)")
    fig.colorbar(points, ax=ax, label="water density - 1000 (kg/m$^3$)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(f"Dam break on one fcc lattice (spacing {spacing * 1e3:g} mm), slice y = "
                 f"{middle * 1e3:.1f} mm", fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.18), ncol=2, fontsize=8, frameon=False)
    fig.tight_layout()
    target = Path(folder) / "dambreak.png"
    fig.savefig(target, dpi=110)
    plt.close(fig)
    return target


if __name__ == "__main__":
    print(dambreak(Path(sys.argv[1] if len(sys.argv) > 1 else ".")))
