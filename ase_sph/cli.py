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
from .io.formats import read as read_set
from .io.formats import write as write_set
from .nets import net, net_names, validate_net
from .neighbours import neighbour_statistics
from .particles import DEFAULT_MAX_PARTICLES, ParticleSet, fill
from .shells import neighbour_shells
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
    import ase.io

    try:
        atoms = ase.io.read(args.structure)
    except Exception as exc:  # ASE raises many types for unreadable files
        raise InputError(f"cannot read structure file {args.structure!r}: {exc}") from None
    if isinstance(atoms, list):
        atoms = atoms[-1]
    return validate_net(atoms)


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


def _run_fill(args: argparse.Namespace) -> int:
    output = fmt = writer = None
    if args.output is not None:
        output = Path(args.output)
        fmt, writer = _output_writer(args.output, args.format)
        if output.exists() and not args.force:
            raise InputError(f"{args.output!r} exists; pass --force to replace it")
    ps = fill(
        _domain_from_args(args),
        _net_from_args(args),
        density=args.density,
        mass=args.mass,
        h=args.h,
        h_factor=args.h_factor,
        origin=args.origin,
        periodic=args.periodic,
        max_particles=args.max_particles,
    )
    if writer is not None:
        writer(ps, args.force)
    summary = ps.summary()
    if args.json:
        _print_json({"summary": summary.as_dict(), "output": args.output})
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
        import ase.io

        try:
            atoms = ase.io.read(path, format=fmt)
        except Exception as exc:  # ASE raises many types for unreadable files
            raise InputError(f"cannot read {path!r}: {exc}") from None
        if isinstance(atoms, list):
            atoms = atoms[-1]
        try:
            return ParticleSet.from_atoms(atoms)
        except ValueError as exc:
            raise InputError(f"{path!r}: {exc}") from None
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
        epilog="example: ase-sph fill --lattice fcc --spacing 0.001 "
        "--box 0 0 0 0.02 0.01 0.01 --density 7850 -o block.extxyz",
    )
    _add_net_arguments(fill_cmd, spacing_default=None)
    shape = fill_cmd.add_argument_group("domain (one of)").add_mutually_exclusive_group(required=True)
    shape.add_argument("--box", type=float, nargs=6, metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
                       help="axis-aligned box between two corners")
    shape.add_argument("--sphere", type=float, nargs=4, metavar=("CX", "CY", "CZ", "R"),
                       help="sphere of centre C and radius R")
    shape.add_argument("--cylinder", type=float, nargs=8,
                       metavar=("CX", "CY", "CZ", "AX", "AY", "AZ", "R", "L"),
                       help="cylinder of mid-axis point C, axis A, radius R, length L")
    fill_cmd.add_argument("--density", type=float, required=True,
                          help="material density, mass / length^3 (e.g. 7850 kg/m^3)")
    fill_cmd.add_argument("--mass", choices=("consistent", "nominal"), default="consistent",
                          help="consistent: rho V / n (default); nominal: rho V_p")
    fill_cmd.add_argument("--h", type=float, help="smoothing length (wins over --h-factor)")
    fill_cmd.add_argument("--h-factor", type=float,
                          help="smoothing length over the nearest-neighbour distance")
    fill_cmd.add_argument("--origin", type=float, nargs=3, metavar=("X", "Y", "Z"),
                          help="where the net's cell origin goes (default: centred placement)")
    fill_cmd.add_argument("--periodic", action="store_true",
                          help="make a periodic set (box spanning whole lattice vectors)")
    fill_cmd.add_argument("--max-particles", type=int, default=DEFAULT_MAX_PARTICLES,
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
    except (_UsageError, ValueError, OSError) as exc:
        # One line, whatever the message: some libraries' messages span several.
        print(f"ase-sph: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("ase-sph: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
