"""The ``ase-sph`` command line.

Every subcommand is a small function ``_run_<name>(args) -> int``; bad input
becomes one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Callable, Sequence

from ase import Atoms

from . import __version__
from .domains import Box, Cylinder, Sphere
from .errors import InputError, validate_positive
from .io.atomic import atomic_write
from .io.formats import format_names, resolve_format
from .io.extxyz import read_with_ase
from .io.formats import read as read_set
from .io.formats import write as write_set
from .nets import net, net_names, read_net
from .neighbours import neighbour_statistics
from .particles import DEFAULT_MAX_PARTICLES, ParticleSet, fill
from .shells import neighbour_shells
from .case import load_case
from .progress import progress_bar
from .spacegroup import symmetry

__all__ = ["main"]

EXIT_USAGE = 2


class _UsageError(Exception):
    """Raised instead of argparse's own exit, so that main() decides."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(message)


def _add_net_arguments(parser: argparse.ArgumentParser, *, spacing_default: float | None = 1.0) -> None:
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
        default=spacing_default,
        help="nearest-neighbour distance of a named net, length unit"
        + (f" (default: {spacing_default:g})" if spacing_default is not None else " (required)"),
    )


def _net_from_args(args: argparse.Namespace) -> Atoms:
    if args.structure is None:
        if args.spacing is None:
            raise _UsageError("--spacing is required with a named net (--lattice)")
        return net(args.lattice or "fcc", spacing=args.spacing)
    return read_net(args.structure)


def _print_json(payload: dict) -> None:
    print(json.dumps(payload, indent=2))


def _run_shells(args: argparse.Namespace) -> int:
    atoms = _net_from_args(args)
    table = neighbour_shells(atoms, r_max=args.r_max, n_shells=args.n_shells)
    support = None
    if args.support is not None:
        radius = validate_positive("--support", args.support)
        # The printed table may stop short of the support; count on one that reaches it.
        reach = table if radius <= table.r_max else neighbour_shells(atoms, r_max=radius)
        support = {
            "radius": radius,
            "inclusive": reach.count_within_radius(radius, inclusive=True),
            "strict": reach.count_within_radius(radius, inclusive=False),
        }
    if args.json:
        _print_json({"shells": table.as_dict(), "support": support})
        return 0
    print(f"neighbour shells of the {table.lattice} net, nearest-neighbour distance "
          f"{table.nn_distance:.6g}")
    print(table.to_markdown() if args.markdown else table.to_text())
    if support is not None:
        print(
            f"within {args.support:g}: {support['inclusive']} neighbours inclusive, "
            f"{support['strict']} strictly inside"
        )
    return 0


def _run_symmetry(args: argparse.Namespace) -> int:
    report = symmetry(_net_from_args(args), symprec=args.symprec)
    if args.json:
        _print_json(report.as_dict())
    else:
        print(report)
    return 0


def _domain_from_args(args: argparse.Namespace):
    if args.box is not None:
        return Box(args.box[:3], args.box[3:])
    if args.sphere is not None:
        return Sphere(args.sphere[:3], args.sphere[3])
    return Cylinder(args.cylinder[:3], args.cylinder[3:6], args.cylinder[6], args.cylinder[7])


def _output_writer(path: str, fmt: str | None) -> tuple[str, Callable[[ParticleSet, bool], None]]:
    """Resolve the output format before any work is done: ours, else ASE's."""
    try:
        ours = resolve_format(path, fmt)
    except InputError:
        ours = None
    if ours is not None:
        return ours.name, lambda ps, force: write_set(ps, path, format=ours.name, force=force)
    from ase.io.formats import filetype, ioformats

    if fmt is None:
        try:
            fmt = filetype(path, read=False)
        except Exception:  # ASE's UnknownFileTypeError and friends
            raise InputError(f"cannot tell the format of {path!r} from its name; pass --format") from None
    if fmt not in ioformats or not ioformats[fmt].can_write:
        raise InputError(
            f"cannot write format {fmt!r} (output {path!r}); ase_sph's formats: "
            f"{', '.join(format_names())}, or any format ASE writes"
        )

    def write_with_ase(ps: ParticleSet, force: bool) -> None:
        import ase.io

        atoms = ps.to_atoms()
        atomic_write(path, lambda tmp: ase.io.write(tmp, atoms, format=fmt), force=force)

    return fmt, write_with_ase


_CASE_EXCLUSIVE = ("lattice", "structure", "spacing", "box", "sphere", "cylinder", "density",
                   "mass", "h", "h_factor", "origin", "max_particles")


def _fill_from_args(args: argparse.Namespace) -> tuple[ParticleSet, str | None, str | None, bool]:
    """The set, output path, format and force of a fill, from a case file or options."""
    if args.case is not None:
        given = [f"--{k.replace('_', '-')}" for k in _CASE_EXCLUSIVE if getattr(args, k) is not None]
        given += ["--periodic"] if args.periodic else []
        if given:
            raise _UsageError(f"--case describes the whole fill; drop {', '.join(given)}")
        case = load_case(args.case)
        output = args.output or (None if case.output is None else str(case.output))
        fmt = args.format or case.get("output", "format")
        force = args.force or case.get("output", "force", False)
        return case, output, fmt, force
    if args.box is None and args.sphere is None and args.cylinder is None:
        raise _UsageError("one of the arguments --box --sphere --cylinder is required (or --case)")
    if args.density is None:
        raise _UsageError("the following arguments are required: --density (or --case)")
    return None, args.output, args.format, args.force


def _run_fill(args: argparse.Namespace) -> int:
    case, output, fmt, force = _fill_from_args(args)
    writer = None
    if output is not None:
        fmt, writer = _output_writer(output, fmt)
        if Path(output).exists() and not force:
            raise InputError(f"{output!r} exists; pass --force to replace it")
    with progress_bar():
        if case is not None:
            ps = case.fill()
        else:
            ps = fill(
                _domain_from_args(args),
                _net_from_args(args),
                density=args.density,
                mass=args.mass or "consistent",
                h=args.h,
                h_factor=args.h_factor,
                origin=args.origin,
                periodic=args.periodic,
                max_particles=(DEFAULT_MAX_PARTICLES if args.max_particles is None
                               else args.max_particles),
            )
        if writer is not None:
            writer(ps, force)
    summary = ps.summary()
    if args.json:
        _print_json({"summary": summary.as_dict(), "output": output})
    else:
        print(summary)
        if output is not None:
            print(f"written              {output} ({fmt})")
    return 0


def _read_set(path: str, fmt: str | None) -> ParticleSet:
    """Read with ase_sph's formats, else with ASE (an Atoms from to_atoms())."""
    try:
        resolve_format(path, fmt)
    except InputError:
        return read_with_ase(path, fmt)
    return read_set(path, format=fmt)


def _run_info(args: argparse.Namespace) -> int:
    ps = _read_set(args.file, args.format)
    summary = ps.summary()
    stats = neighbour_statistics(ps) if args.neighbours else None
    if args.json:
        _print_json({"summary": summary.as_dict(),
                     "neighbours": None if stats is None else stats.as_dict()})
    else:
        print(summary)
        if stats is not None:
            print(stats)
    return 0


def _figure_format(path: str) -> str:
    """The image format of ``path``, checked before any work is done."""
    from .io._optional import require

    require("matplotlib", "plotting")
    import matplotlib

    matplotlib.use("Agg")  # a file, never a window
    from matplotlib.figure import Figure

    suffix = Path(path).suffix.lower().lstrip(".")
    supported = Figure().canvas.get_supported_filetypes()
    if suffix not in supported:
        raise InputError(f"cannot save a figure as {path!r}; use one of .{', .'.join(sorted(supported))}")
    return suffix


def _run_plot(args: argparse.Namespace) -> int:
    from . import plot

    image_format = _figure_format(args.output)
    if Path(args.output).exists() and not args.force:
        raise InputError(f"{args.output!r} exists; pass --force to replace it")
    if args.plot == "shells":
        table = neighbour_shells(_net_from_args(args), r_max=args.r_max, n_shells=args.n_shells)
        fig, _ = plot.plot_shells(table)
    elif args.plot == "h-scan":
        from .sums import scan_h

        if not (args.h_min > 0 and args.h_max >= args.h_min and args.steps >= 1):
            raise InputError(
                f"need 0 < --h-min <= --h-max and --steps >= 1, got {args.h_min}, {args.h_max}, {args.steps}"
            )
        import numpy as np

        scan = scan_h(_net_from_args(args), kernel=args.kernel,
                      h_over_spacing=np.linspace(args.h_min, args.h_max, args.steps))
        fig, _ = plot.plot_h_scan(scan)
    else:
        ps = _read_set(args.file, args.format)
        if args.plot == "histogram":
            fig, _ = plot.plot_neighbour_histogram(neighbour_statistics(ps))
        else:
            fig, _ = plot.plot_slice(ps, axis=args.axis, at=args.at, thickness=args.thickness,
                                     color_by=args.color_by)
    atomic_write(args.output, lambda tmp: fig.savefig(tmp, format=image_format, dpi=args.dpi),
                 force=args.force)
    import matplotlib.pyplot as plt

    plt.close(fig)
    print(f"written {args.output}")
    return 0


def _add_plot_parsers(commands) -> None:
    from .kernels import kernel_names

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
        sub.set_defaults(run=_run_plot)
        return sub

    shells = figure("shells", "bar chart of the neighbour shells of a net",
                    "ase-sph plot shells --lattice cubic --r-max 3 -o cubic_shells.png")
    _add_net_arguments(shells)
    limit = shells.add_mutually_exclusive_group()
    limit.add_argument("--r-max", type=float, metavar="R", help="shells up to distance R")
    limit.add_argument("--n-shells", type=int, metavar="K", help="the first K shells (default: 5)")

    scan = figure("h-scan", "consistency errors and neighbour counts against h",
                  "ase-sph plot h-scan --lattice fcc --kernel wendland_c2 -o scan.png")
    _add_net_arguments(scan)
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
        sub.add_argument("--format", help="input format (default: from the extension)")
        if name == "slice":
            sub.add_argument("--axis", choices=("x", "y", "z"), default="z", help="slab normal")
            sub.add_argument("--at", type=float, help="slab centre (default: the middle layer)")
            sub.add_argument("--thickness", type=float, help="slab thickness (default: spacing / 2)")
            sub.add_argument("--color-by", default="neighbours",
                             choices=("neighbours", "mass", "h", "density", "summation_density"))


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``ase-sph``."""
    parser = _Parser(
        prog="ase-sph",
        description="SPH particle sets from crystal lattices built with ASE.",
    )
    parser.add_argument("--version", action="version", version=f"ase-sph {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    shells = commands.add_parser(
        "shells",
        help="neighbour shells of an infinite net",
        description="Print the neighbour shells of an infinite net.",
        epilog="example: ase-sph shells --lattice fcc --spacing 1 --n-shells 5 --support 2",
    )
    _add_net_arguments(shells)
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
    shells.set_defaults(run=_run_shells)

    sym = commands.add_parser(
        "symmetry",
        help="space group of a net (spglib)",
        description="Print the space group of a net, found by spglib.",
        epilog="example: ase-sph symmetry --lattice hcp --spacing 0.001",
    )
    _add_net_arguments(sym)
    sym.add_argument("--symprec", type=float, default=1e-5,
                     help="tolerance relative to the nearest-neighbour distance (default: 1e-5)")
    sym.add_argument("--json", action="store_true", help="print JSON")
    sym.set_defaults(run=_run_symmetry)

    fill_cmd = commands.add_parser(
        "fill",
        help="fill a domain with SPH particles",
        description="Fill a box, sphere or cylinder with the particles of a net and "
        "print the summary; with -o, write the set (atomically).",
        epilog="examples:\n  ase-sph fill --lattice fcc --spacing 0.001 "
        "--box 0 0 0 0.02 0.01 0.01 --density 7850 -o block.extxyz\n"
        "  ase-sph fill --case case.toml",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _add_net_arguments(fill_cmd, spacing_default=None)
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
    fill_cmd.add_argument("--json", action="store_true", help="print JSON")
    fill_cmd.set_defaults(run=_run_fill)

    info = commands.add_parser(
        "info",
        help="summary of a written particle set",
        description="Print the summary of a particle set written by ase-sph fill.",
        epilog="example: ase-sph info block.extxyz --neighbours",
    )
    info.add_argument("file", help="a particle set file in any of ase_sph's formats")
    info.add_argument("--format", help="input format (default: from the extension)")
    info.add_argument("--neighbours", action="store_true",
                      help="also count every particle's neighbours within 2h")
    info.add_argument("--json", action="store_true", help="print JSON")
    info.set_defaults(run=_run_info)
    _add_plot_parsers(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``ase-sph`` with ``argv`` (default: ``sys.argv[1:]``); return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        run: Callable[[argparse.Namespace], int] = args.run
        return run(args)
    except SystemExit as exc:  # --help and --version
        return exc.code if isinstance(exc.code, int) else 0
    except (_UsageError, ValueError, OSError, ImportError) as exc:
        # One line, whatever the message: some libraries' messages span several.
        print(f"ase-sph: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("ase-sph: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
