"""The subcommands of ``ase-sph``: one small function ``run_<name>(args) -> int`` each.

They raise ase_sph's errors for bad input; :func:`ase_sph.cli.main` turns
those into one line and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from ase import Atoms

from ..case import Case, load_case
from ..io.inputs import regular_input
from .usage import UsageError
from ..domains import from_flat
from ..errors import InputError, validate_positive
from ..generate.fill import DEFAULT_MAX_PARTICLES, fill
from ..io.atomic import atomic_write, check_replaceable
from ..io.registry import read as read_set
from ..io.registry import writer_for
from ..lattice.nets import net, read_net
from ..sph.neighbours import neighbour_statistics
from ..particles import ParticleSet
from ..progress import progress_bar
from ..lattice.shells import neighbour_shells
from ..lattice.symmetry import symmetry


def _net_from_args(args: argparse.Namespace) -> Atoms:
    if args.structure is None:
        spacing = args.named_spacing if args.spacing is None else args.spacing
        if spacing is None:
            raise UsageError("--spacing is required with a named net (--lattice)")
        return _oriented(net(args.lattice or "fcc", spacing=spacing), args)
    # Scaled to --spacing where one is given; else the structure's own size.
    structure = regular_input(args.structure, "structure file")  # a FIFO would block the read
    return _oriented(net(read_net(structure), spacing=args.spacing), args)


def _oriented(atoms: Atoms, args: argparse.Namespace) -> Atoms:
    direction = getattr(args, "orient", None)
    across = getattr(args, "orient_x", None)
    if direction is None:
        if across is not None:
            raise UsageError("--orient-x goes with --orient (the direction turned to z)")
        return atoms
    from ..lattice.orientation import orient

    return orient(atoms, z=tuple(direction), x=None if across is None else tuple(across))


def _plain(value: Any) -> Any:
    """JSON has no NaN or inf: an unknown number is null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _print_json(payload: Any) -> None:
    print(json.dumps(_plain(payload), indent=2, allow_nan=False))


def run_shells(args: argparse.Namespace) -> int:
    atoms = _net_from_args(args)
    table = neighbour_shells(atoms, r_max=args.r_max, n_shells=args.n_shells)
    support: dict[str, Any] | None = None
    environments: list[dict[str, Any]] = []
    if args.support is not None:
        radius = validate_positive("--support", args.support)
        # The printed table may stop short of the support; count on one that reaches it.
        reach = table if radius <= table.r_max else neighbour_shells(atoms, r_max=radius)
        # One count per environment: a net whose sites differ has no single count.
        environments = [
            {"sites": list(sites), "inclusive": reach.count_within_radius(radius, environment=g),
             "strict": reach.count_within_radius(radius, inclusive=False, environment=g)}
            for g, sites in enumerate(reach.environments)]
        if reach.uniform:
            support = {"radius": radius, "inclusive": environments[0]["inclusive"],
                       "strict": environments[0]["strict"]}
        else:
            support = {"radius": radius, "inclusive": None, "strict": None,
                       "environments": environments}
    if args.json:
        _print_json({"shells": table.as_dict(), "support": support})
        return 0
    print(f"neighbour shells of the {table.lattice} net, nearest-neighbour distance "
          f"{table.nn_distance:.6g}")
    print(table.to_markdown() if args.markdown else table.to_text())
    if support is not None and len(environments) == 1:
        print(
            f"within {args.support:g}: {support['inclusive']} neighbours inclusive, "
            f"{support['strict']} strictly inside"
        )
    elif support is not None:
        print(f"within {args.support:g}: the net's basis sites have different neighbours")
        for row in environments:
            sites = ", ".join(map(str, row["sites"]))
            print(f"  around site{'s' if len(row['sites']) > 1 else ''} {sites}: "
                  f"{row['inclusive']} neighbours inclusive, {row['strict']} strictly inside")
    return 0


def run_symmetry(args: argparse.Namespace) -> int:
    if args.file is not None:
        return _run_point_group(args)
    given = ["--expected"] if args.expected else []
    given += [flag for flag, value in (("--center", args.center), ("--tol", args.tol),
                                       ("--format", args.format)) if value is not None]
    if given:
        raise UsageError(f"{', '.join(given)} {'needs' if len(given) == 1 else 'need'} a "
                         "SET_FILE (the point group of a set)")
    report = symmetry(_net_from_args(args), symprec=args.symprec)
    if args.json:
        _print_json(report.as_dict())
    else:
        print(report)
    return 0


def _run_point_group(args: argparse.Namespace) -> int:
    """``ase-sph symmetry SET_FILE``: the point group of a set, and what its domain allows."""
    from ..sph.pointgroup import DEFAULT_TOL, expected_point_group, point_group

    net_flags = [flag for flag, value in (("--lattice", args.lattice),
                                          ("--structure", args.structure),
                                          ("--spacing", args.spacing)) if value is not None]
    if net_flags:
        raise UsageError(f"a SET_FILE carries its own net; drop {', '.join(net_flags)}")
    ps = read_set(args.file, format=args.format)
    report = point_group(ps, center=args.center, tol=DEFAULT_TOL if args.tol is None else args.tol,
                         symprec=args.symprec)
    expected = None
    if args.expected:
        net_value = ps.net()
        if ps.domain is None or net_value is None:
            raise InputError(f"{args.file!r} does not record the one domain and net it was cut "
                             "from; drop --expected")
        expected = expected_point_group(ps.domain, net_value, center=report.center,
                                        symprec=args.symprec)
    if args.json:
        _print_json({"file": args.file, "point_group": report.as_dict(),
                     "expected": None if expected is None else expected.as_dict()})
        return 0
    print(report)
    if expected is not None:
        agrees = "the set keeps all of it" if expected.order == report.order and \
            expected.symbol == report.symbol else "the set keeps less"
        print(f"expected from the domain {expected.symbol} (order {expected.order}, "
              f"{expected.method} test): {agrees}")
    return 0


#: The shapes the command line takes as flat lists of numbers (see domains.from_flat).
FLAT_SHAPES = ("box", "sphere", "cylinder", "rectangle", "disc")
_SHAPE_FLAGS = " ".join(f"--{kind}" for kind in FLAT_SHAPES) + " --mesh"


def _domain_from_args(args: argparse.Namespace):
    for kind in FLAT_SHAPES:
        values = getattr(args, kind)
        if values is not None:
            return from_flat(kind, values)
    if getattr(args, "mesh", None) is not None:
        from ..domains import Mesh

        scale = validate_positive("--unit-scale", args.unit_scale)
        return Mesh.from_file(regular_input(args.mesh, "mesh file"), unit_scale=scale)
    raise UsageError(f"one of the arguments {_SHAPE_FLAGS} is required (or --case)")


_CASE_EXCLUSIVE = ("lattice", "structure", "spacing", *FLAT_SHAPES, "mesh", "orient",
                   "orient_x", "density",
                   "mass", "h", "h_factor", "origin", "max_particles")


def _fill_from_args(args: argparse.Namespace) -> tuple[Case | None, str | None, str | None, bool]:
    """The set, output path, format and force of a fill, from a case file or options."""
    if args.case is not None:
        given = [f"--{k.replace('_', '-')}" for k in _CASE_EXCLUSIVE if getattr(args, k) is not None]
        given += ["--periodic"] if args.periodic else []
        if given:
            raise UsageError(f"--case describes the whole fill; drop {', '.join(given)}")
        case = load_case(args.case)
        output = args.output or (None if case.output is None else str(case.output))
        fmt = args.format or case.get("output", "format")
        force = args.force or case.get("output", "force", False)
        return case, output, fmt, force
    if all(getattr(args, kind) is None for kind in FLAT_SHAPES) and args.mesh is None:
        raise UsageError(f"one of the arguments {_SHAPE_FLAGS} is required (or --case)")
    if args.density is None:
        raise UsageError("the following arguments are required: --density (or --case)")
    return None, args.output, args.format, args.force


def fmt_takes_no_kernel(output: str, fmt: str | None) -> bool:
    """Whether the output format has no use for ``--kernel`` (only LAMMPS's cut-off does)."""
    try:
        from ..io.registry import resolve_format

        return resolve_format(output, fmt).name != "lammps-sph"
    except InputError:
        return True


def run_fill(args: argparse.Namespace) -> int:
    case, output, fmt, force = _fill_from_args(args)
    if args.store is not None:
        return _fill_store(args, case)
    if args.scheduler is not None:
        # Without --store nothing runs on dask: a silently ignored address misleads.
        raise UsageError("--scheduler goes with --store (a fill to a file runs here)")

    def make() -> ParticleSet:
        if case is not None:
            return case.fill()
        return fill(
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

    return _make_and_write(make, output, fmt, force, args)


def _scheduler_address(address: str) -> str:
    """``--scheduler``, checked by dask's own address parser before any work is done.

    Raises
    ------
    InputError
        If dask knows no such scheme, or the address has no valid host and port.
    """
    from ..extras import require

    require("distributed", "fill --store", extra="scale")
    from distributed.comm.addressing import parse_address
    from distributed.comm.registry import backends

    scheme, location = parse_address(address)  # no scheme: dask's default (tcp)
    if scheme not in backends:
        raise InputError(f"--scheduler {address!r}: unknown address scheme {scheme!r}; "
                         f"dask knows {', '.join(sorted(backends))}")
    try:
        # A scheme may be registered and still unusable (dask keeps 'ucx' as a
        # stub that cannot connect): a connector is what Client needs first.
        backends[scheme].get_connector()
    except Exception as exc:  # whatever the backend raises, the address is refused
        raise InputError(f"--scheduler {address!r}: dask cannot connect over {scheme} here "
                         f"({type(exc).__name__}: {exc})") from None
    try:
        _, port = backends[scheme].get_address_host_port(location)
    except NotImplementedError:  # a scheme without host and port (inproc)
        return address
    except ValueError as exc:
        raise InputError(f"--scheduler {address!r} is not a dask address: {exc}") from None
    if not 0 < port < 65536:
        raise InputError(f"--scheduler {address!r}: port must be 1 to 65535, got {port}")
    return address


def _fill_store(args: argparse.Namespace, case: Case | None) -> int:
    """fill --store: the same particles, written chunk by chunk on a Dask cluster."""
    if case is not None or args.output is not None:
        raise UsageError("--store writes the set itself: drop --case and -o")
    from ..store import fill_to_store

    scheduler = None if args.scheduler is None else _scheduler_address(args.scheduler)
    stored = fill_to_store(
        _domain_from_args(args), _net_from_args(args), args.store, density=args.density,
        mass=args.mass or "consistent", h=args.h, h_factor=args.h_factor, origin=args.origin,
        periodic=args.periodic, client=scheduler, chunk_particles=args.chunk_particles,
        force=args.force,
    )
    payload = {"store": args.store, "particles": len(stored)}
    if args.json:
        _print_json(payload)
    else:
        print(f"particles            {len(stored)}\nwritten              {args.store} (zarr store)")
    return 0


def run_case(args: argparse.Namespace) -> int:
    case = load_case(args.file)
    output = args.output or (None if case.output is None else str(case.output))
    fmt = args.format or case.get("output", "format")
    force = args.force or case.get("output", "force", False)
    return _make_and_write(case.fill, output, fmt, force, args)


def _make_and_write(make, output: str | None, fmt: str | None, force: bool,
                    args: argparse.Namespace) -> int:
    """Resolve the output, make the set, summarise it, then (only then) write it."""
    writer = None
    if output is not None:
        options = {} if args.kernel is None or fmt_takes_no_kernel(output, fmt) else {
            "kernel": args.kernel}
        fmt, writer = writer_for(output, fmt, **options)
        check_replaceable(output)  # a FIFO or a device: refused before the work, not after
        if Path(output).exists() and not force:
            raise InputError(f"{output!r} exists; pass --force to replace it")
    with progress_bar():
        ps = make()
        drop = getattr(args, "drop", None)
        if drop:
            ps = ps.without_columns(*drop)
        # Everything is computed before anything is written: a failure leaves no file.
        summary = ps.summary(kernel=args.kernel or "cubic_spline")
        if writer is not None:
            writer(ps, force)
    if args.json:
        _print_json({"summary": summary.as_dict(), "output": output})
    else:
        print(summary)
        if output is not None:
            print(f"written              {output} ({fmt})")
    return 0


def _is_store(path: str) -> bool:
    """Whether ``path`` names a Zarr store (fill --store's), which no file reader takes."""
    target = Path(path)
    return target.suffix.lower() == ".zarr" or (target.is_dir() and (target / "zarr.json").is_file())


def _store_for_info(args: argparse.Namespace) -> ParticleSet:
    """The set of a store, in memory for its summary (refused if the machine cannot hold it)."""
    if args.format is not None:
        raise UsageError(f"{args.file!r} is a Zarr store, which takes no --format")
    from ..generate.budget import check_count
    from ..store import open_store

    stored = open_store(args.file)
    # The summary is a set's: in memory, at a fill's cost per particle (uniform
    # columns stay views). A store has no max_particles, only the machine's memory.
    check_count(len(stored), len(stored), f"summarising the store {args.file!r} in memory",
                exact=True)
    return stored.compute()


def run_info(args: argparse.Namespace) -> int:
    ps = _store_for_info(args) if _is_store(args.file) else read_set(args.file, format=args.format)
    summary = ps.summary(kernel=args.kernel)
    stats = neighbour_statistics(ps, kernel=args.kernel) if args.neighbours else None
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
    from ..extras import require

    require("matplotlib", "plotting")
    import matplotlib

    matplotlib.use("Agg")  # a file, never a window
    from matplotlib.figure import Figure

    suffix = Path(path).suffix.lower().lstrip(".")
    supported = Figure().canvas.get_supported_filetypes()
    if suffix not in supported:
        raise InputError(f"cannot save a figure as {path!r}; use one of .{', .'.join(sorted(supported))}")
    return suffix


#: A figure of 6.4 x 4 inches at this resolution is about 100 megapixels.
MAX_DPI = 2400


def _check_dpi(dpi: float) -> None:
    validate_positive("--dpi", dpi)
    if dpi > MAX_DPI:
        raise InputError(f"--dpi must be at most {MAX_DPI} (a figure of about "
                         f"{6.4 * 4.0 * dpi * dpi / 1e6:.3g} megapixels was asked for), got {dpi:g}")


def run_plot(args: argparse.Namespace) -> int:
    from .. import plot

    image_format = _figure_format(args.output)
    _check_dpi(args.dpi)
    check_replaceable(args.output)
    if Path(args.output).exists() and not args.force:
        raise InputError(f"{args.output!r} exists; pass --force to replace it")
    if args.plot == "shells":
        table = neighbour_shells(_net_from_args(args), r_max=args.r_max, n_shells=args.n_shells)
        fig, _ = plot.plot_shells(table)
    elif args.plot == "h-scan":
        from ..sph.sums import scan_h

        validate_positive("--h-min", args.h_min)
        validate_positive("--h-max", args.h_max)
        if not (args.h_max >= args.h_min and 1 <= args.steps <= 10_000):
            raise InputError(
                f"need --h-min <= --h-max and 1 <= --steps <= 10000, got {args.h_min}, "
                f"{args.h_max}, {args.steps}"
            )
        import numpy as np

        scan = scan_h(_net_from_args(args), kernel=args.kernel,
                      h_over_spacing=np.linspace(args.h_min, args.h_max, args.steps))
        fig, _ = plot.plot_h_scan(scan)
    else:
        ps = read_set(args.file, format=args.format)
        if args.plot == "histogram":
            fig, _ = plot.plot_neighbour_histogram(neighbour_statistics(ps, kernel=args.kernel))
        else:
            if args.thickness is not None:
                validate_positive("--thickness", args.thickness)
            fig, _ = plot.plot_slice(ps, axis=args.axis, at=args.at, thickness=args.thickness,
                                     color_by=args.color_by)
    atomic_write(args.output, lambda tmp: fig.savefig(tmp, format=image_format, dpi=args.dpi),
                 force=args.force)
    import matplotlib.pyplot as plt

    plt.close(fig)
    print(f"written {args.output}")
    return 0




#: What each subcommand runs: the parser names the command (``command=``),
#: this table turns the name into the function, so that the parser needs
#: nothing of the commands (and the commands nothing of the parser).
COMMANDS = {
    "shells": run_shells,
    "symmetry": run_symmetry,
    "fill": run_fill,
    "case": run_case,
    "info": run_info,
    "plot": run_plot,
}
