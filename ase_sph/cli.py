"""The ``ase-sph`` command line.

Every subcommand is a small function ``_run_<name>(args) -> int``; bad input
becomes one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Callable, Sequence

from ase import Atoms

from . import __version__
from .errors import InputError, validate_positive
from .nets import net, net_names, validate_net
from .shells import neighbour_shells
from .symmetry import symmetry

__all__ = ["main"]

EXIT_USAGE = 2


class _UsageError(Exception):
    """Raised instead of argparse's own exit, so that main() decides."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(message)


def _add_net_arguments(parser: argparse.ArgumentParser) -> None:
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
        default=1.0,
        help="nearest-neighbour distance of a named net, length unit (default: 1)",
    )


def _net_from_args(args: argparse.Namespace) -> Atoms:
    if args.structure is None:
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


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``ase-sph``."""
    parser = _Parser(
        prog="ase-sph",
        description="Build SPH particle nets with ASE: neighbour shells and symmetry.",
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
        print(f"ase-sph: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("ase-sph: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
