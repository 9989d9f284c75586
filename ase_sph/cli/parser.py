"""The argument parser of ``ase-sph``: every subcommand, its options and an example."""

from __future__ import annotations

import argparse

from .. import __version__
from ..generate.fill import DEFAULT_MAX_PARTICLES
from ..io.registry import format_names
from ..kernels import kernel_names
from ..lattice.nets import net_names
from .usage import UsageError

__all__ = ["build_parser"]


class Parser(argparse.ArgumentParser):
    """An argument parser that raises instead of exiting, so that main() decides."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(message)


def add_net_arguments(parser: argparse.ArgumentParser, *, spacing_default: float | None = 1.0) -> None:
    group = parser.add_argument_group("net")
    source = group.add_mutually_exclusive_group()
    source.add_argument(
        "--lattice",
        default=None,
        metavar="NAME",
        help=f"named net: {', '.join(net_names())} (default: fcc)",
    )
    source.add_argument(
        "--structure",
        metavar="FILE",
        help="any periodic structure file ASE can read, used as the net",
    )
    group.add_argument(
        "--spacing",
        type=float,
        default=None,
        help="nearest-neighbour distance, length unit"
        + (f" (named net default: {spacing_default:g})" if spacing_default is not None
           else " (required for a named net)")
        + "; a --structure is scaled to it, or keeps its own size without it",
    )
    parser.set_defaults(named_spacing=spacing_default)


def _add_plot_parsers(commands) -> None:

    plot_cmd = commands.add_parser(
        "plot", help="draw shells, neighbour histograms, slices or h scans (needs matplotlib)",
        description="Draw a figure to a file (png, pdf, svg, ...); needs the plot extra.",
        epilog="example: ase-sph plot shells --lattice fcc --n-shells 8 -o shells.png",
    )
    plots = plot_cmd.add_subparsers(dest="plot", metavar="FIGURE", required=True)

    def figure(name, help_, example):
        sub = plots.add_parser(name, help=help_, description=help_ + ".", epilog=f"example: {example}",
                               formatter_class=argparse.RawDescriptionHelpFormatter)
        sub.add_argument("-o", "--output", required=True, metavar="FILE", help="image file to write")
        sub.add_argument("--dpi", type=float, default=120, help="resolution (default: 120)")
        sub.add_argument("--force", action="store_true", help="replace an existing image")
        sub.set_defaults(command="plot")
        return sub

    shells = figure("shells", "bar chart of the neighbour shells of a net",
                    "ase-sph plot shells --lattice cubic --r-max 3 -o cubic_shells.png")
    add_net_arguments(shells)
    limit = shells.add_mutually_exclusive_group()
    limit.add_argument("--r-max", type=float, metavar="R", help="shells up to distance R")
    limit.add_argument("--n-shells", type=int, metavar="K", help="the first K shells (default: 5)")

    scan = figure("h-scan", "consistency errors and neighbour counts against h",
                  "ase-sph plot h-scan --lattice fcc --kernel wendland_c2 -o scan.png")
    add_net_arguments(scan)
    scan.add_argument("--kernel", default="cubic_spline",
                      help=f"one of {', '.join(kernel_names())} (default: cubic_spline)")
    scan.add_argument("--h-min", type=float, default=1.0, help="smallest h / spacing (default: 1)")
    scan.add_argument("--h-max", type=float, default=1.6, help="largest h / spacing (default: 1.6)")
    scan.add_argument("--steps", type=int, default=13, help="number of h values (default: 13)")

    for name, help_, example in (
        ("histogram", "histogram of the neighbour counts of a written set",
         "ase-sph plot histogram block.extxyz -o histogram.png"),
        ("slice", "a slab of a written set, coloured by a quantity",
         "ase-sph plot slice block.extxyz --axis z --color-by neighbours -o slice.png"),
    ):
        sub = figure(name, help_, example)
        sub.add_argument("file", help="a particle set file")
        sub.add_argument("--kernel", default="cubic_spline", choices=kernel_names(), metavar="NAME",
                         help="kernel whose support counts neighbours (default: cubic_spline)")
        sub.add_argument("--format", help="input format (default: from the extension)")
        if name == "slice":
            sub.add_argument("--axis", choices=("x", "y", "z"), default="z", help="slab normal")
            sub.add_argument("--at", type=float, help="slab centre (default: the middle layer)")
            sub.add_argument("--thickness", type=float, help="slab thickness (default: spacing / 2)")
            sub.add_argument("--color-by", default="neighbours",
                             choices=("neighbours", "mass", "h", "density", "summation_density",
                                      "type"))


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``ase-sph``."""
    parser = Parser(
        prog="ase-sph",
        description="SPH particle sets from crystal lattices built with ASE.",
    )
    parser.add_argument("--version", action="version", version=f"ase-sph {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="show the traceback of an internal error")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    shells = commands.add_parser(
        "shells",
        help="neighbour shells of an infinite net",
        description="Print the neighbour shells of an infinite net.",
        epilog="example: ase-sph shells --lattice fcc --spacing 1 --n-shells 5 --support 2",
    )
    add_net_arguments(shells)
    limit = shells.add_mutually_exclusive_group()
    limit.add_argument("--r-max", type=float, metavar="R",
                       help="list every shell up to distance R")
    limit.add_argument("--n-shells", type=int, metavar="K",
                       help="list the first K shells (default: 5)")
    shells.add_argument("--support", type=float, metavar="R",
                        help="also count neighbours within R, inclusive and strict "
                             "(R = 2h for the usual kernels)")
    shells.add_argument("--markdown", action="store_true", help="print a markdown table")
    shells.add_argument("--json", action="store_true", help="print JSON")
    shells.set_defaults(command="shells")

    sym = commands.add_parser(
        "symmetry",
        help="space group of a net (spglib), or point group of a particle set",
        description="Print the space group of a net, found by spglib; or, given a particle\n"
        "set file, the point group the set keeps about its centre: the operations of\n"
        "its net's point group that map every particle onto one of equal mass and type.",
        epilog="examples:\n  ase-sph symmetry --lattice hcp --spacing 0.001\n"
        "  ase-sph symmetry ball.extxyz --expected",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sym.add_argument("file", nargs="?", metavar="SET_FILE",
                     help="a particle set file: report its point group instead")
    add_net_arguments(sym)
    sym.add_argument("--symprec", type=float, default=1e-5,
                     help="tolerance relative to the nearest-neighbour distance (default: 1e-5)")
    point = sym.add_argument_group("point group of a SET_FILE")
    point.add_argument("--format", help="input format (default: from the extension)")
    point.add_argument("--expected", action="store_true",
                       help="also print the group the set's domain allows")
    point.add_argument("--center", type=float, nargs=3, metavar=("X", "Y", "Z"),
                       help="centre of the operations (default: the domain's centre, else "
                            "the centre of mass)")
    point.add_argument("--tol", type=float, default=None,
                       help="distance within which an image meets a particle, relative to "
                            "the spacing (default: 1e-6)")
    sym.add_argument("--json", action="store_true", help="print JSON")
    sym.set_defaults(command="symmetry")

    fill_cmd = commands.add_parser(
        "fill",
        help="fill a domain with SPH particles",
        description="Fill a box, sphere, cylinder or mesh with the particles of a net and\n"
        "print the summary; with -o, write the set (atomically). Unions, intersections\n"
        "and differences of domains are written in a case file (--case).",
        epilog="examples:\n  ase-sph fill --lattice fcc --spacing 0.001 "
        "--box 0 0 0 0.02 0.01 0.01 --density 7850 -o block.extxyz\n"
        "  ase-sph fill --mesh part.stl --unit-scale 0.001 --spacing 0.0005 --density 2700\n"
        "  ase-sph fill --case examples/plate.toml   (a CSG domain on a turned net)\n"
        "  ase-sph fill --lattice hexagonal --spacing 0.001 --rectangle 0 0 0.04 0.02 "
        "--density 1000   (2D: masses per unit thickness)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_net_arguments(fill_cmd, spacing_default=None)
    fill_cmd.add_argument("--case", metavar="FILE",
                          help="a TOML case file describing net, domain, density, h and output")
    shape = fill_cmd.add_argument_group("domain (one of)").add_mutually_exclusive_group()
    shape.add_argument("--box", type=float, nargs=6, metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
                       help="axis-aligned box between two corners")
    shape.add_argument("--sphere", type=float, nargs=4, metavar=("CX", "CY", "CZ", "R"),
                       help="sphere of centre C and radius R")
    shape.add_argument("--cylinder", type=float, nargs=8,
                       metavar=("CX", "CY", "CZ", "AX", "AY", "AZ", "R", "L"),
                       help="cylinder of mid-axis point C, axis A, radius R, length L")
    shape.add_argument("--rectangle", type=float, nargs=4, metavar=("X0", "Y0", "X1", "Y1"),
                       help="rectangle of the plane z = 0, for a 2D net (hexagonal, square)")
    shape.add_argument("--disc", type=float, nargs=3, metavar=("CX", "CY", "R"),
                       help="disc of the plane z = 0, for a 2D net (hexagonal, square)")
    shape.add_argument("--mesh", metavar="FILE",
                       help="a closed triangle mesh (STL, OBJ, PLY); needs the mesh extra")
    fill_cmd.add_argument("--unit-scale", type=float, default=1.0, metavar="S",
                          help="multiply the mesh's coordinates by S (e.g. 0.001 for mm to m)")
    fill_cmd.add_argument("--orient", type=int, nargs=3, metavar=("U", "V", "W"),
                          help="turn the net so that its [UVW] direction is along z "
                               "(1 1 1: fcc's close-packed planes normal to z)")
    fill_cmd.add_argument("--orient-x", type=int, nargs=3, metavar=("U", "V", "W"),
                          help="with --orient, the direction perpendicular to it turned to x "
                               "(default: the shortest lattice vector perpendicular)")
    fill_cmd.add_argument("--density", type=float,
                          help="material density, mass / length^3 (e.g. 7850 kg/m^3)")
    fill_cmd.add_argument("--mass", choices=("consistent", "nominal"), default=None,
                          help="consistent: rho V / n (default); nominal: rho V_p")
    fill_cmd.add_argument("--h", type=float, help="smoothing length (wins over --h-factor)")
    fill_cmd.add_argument("--h-factor", type=float,
                          help="smoothing length over the nearest-neighbour distance")
    fill_cmd.add_argument("--origin", type=float, nargs=3, metavar=("X", "Y", "Z"),
                          help="where the net's cell origin goes (default: centred placement)")
    fill_cmd.add_argument("--periodic", action="store_true",
                          help="make a periodic set (box spanning whole lattice vectors)")
    fill_cmd.add_argument("--max-particles", type=int, default=None,
                          help=f"refuse larger fills (default: {DEFAULT_MAX_PARTICLES})")
    fill_cmd.add_argument("-o", "--output", metavar="FILE", help="write the set here")
    fill_cmd.add_argument("--format", help="output format: " + ", ".join(format_names())
                          + " or any format ASE writes (default: from the extension)")
    fill_cmd.add_argument("--force", action="store_true", help="replace an existing output")
    fill_cmd.add_argument("--kernel", default=None, choices=kernel_names(), metavar="NAME",
                          help="kernel whose support the summary counts in, and LAMMPS's "
                               "cut-off (default: cubic_spline)")
    scale = fill_cmd.add_argument_group("out of core (needs the scale extra)")
    scale.add_argument("--store", metavar="DIR",
                       help="write a Zarr store chunk by chunk on Dask instead of a file")
    scale.add_argument("--scheduler", metavar="ADDRESS",
                       help="dask scheduler, e.g. tcp://host:8786 (default: 2 local workers)")
    scale.add_argument("--chunk-particles", type=int, default=1_000_000, metavar="N",
                       help="particles per chunk (default: 1000000)")
    fill_cmd.add_argument("--json", action="store_true", help="print JSON")
    fill_cmd.set_defaults(command="fill")

    case_cmd = commands.add_parser(
        "case",
        help="make a case (one domain, or fluid, walls, bodies) from a TOML file",
        description="Make the set a TOML case file describes: one [domain] (a box, sphere,\n"
        "cylinder, mesh, or a union, intersection or difference of them), or every body\n"
        "of [bodies.fluid], [bodies.wall], ... on one lattice; print the summary and,\n"
        "with -o or the file's [output], write the set (atomically).",
        epilog="examples:\n  ase-sph case examples/dambreak.toml -o dambreak.lmp --drop normal pressure\n"
        "  ase-sph case examples/pipe.toml -o pipe.vtu\n"
        "  ase-sph case examples/plate.toml   (a CSG domain on a turned net)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    case_cmd.add_argument("file", help="a TOML case file")
    case_cmd.add_argument("-o", "--output", metavar="FILE", help="write the set here")
    case_cmd.add_argument("--format", help="output format (default: from the extension)")
    case_cmd.add_argument("--force", action="store_true", help="replace an existing output")
    case_cmd.add_argument("--kernel", default=None, choices=kernel_names(), metavar="NAME",
                          help="kernel whose support the summary counts in, and LAMMPS's "
                               "cut-off (default: cubic_spline)")
    case_cmd.add_argument("--drop", nargs="+", metavar="COLUMN",
                          help="leave these optional columns out of the output "
                               "(a LAMMPS data file holds no normal or pressure)")
    case_cmd.add_argument("--json", action="store_true", help="print JSON")
    case_cmd.set_defaults(command="case")

    info = commands.add_parser(
        "info",
        help="summary of a written particle set",
        description="Print the summary of a particle set written by ase-sph fill.",
        epilog="example: ase-sph info block.extxyz --neighbours",
    )
    info.add_argument("file", help="a particle set file in any of ase_sph's formats, or a "
                                   "Zarr store written by fill --store")
    info.add_argument("--format", help="input format (default: from the extension)")
    info.add_argument("--neighbours", action="store_true",
                      help="also count every particle's neighbours within the kernel support")
    info.add_argument("--kernel", default="cubic_spline", choices=kernel_names(), metavar="NAME",
                      help="kernel whose support (kernel.support * h) counts neighbours "
                           "(default: cubic_spline, 2h)")
    info.add_argument("--json", action="store_true", help="print JSON")
    info.set_defaults(command="info")
    _add_plot_parsers(commands)
    return parser


