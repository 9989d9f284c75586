"""A fill in chunks: the same points as :func:`ase_sph.fill`, a bounded part at a time.

A fill walks a *path* (:mod:`ase_sph.generate.paths`): an ordered list
of segments (an i0 plane of one site, a lattice row, a block of columns),
each of which makes its points from its own integer keys alone. Chunk ``k``
is the particles ``k * chunk_particles`` .. ``(k + 1) * chunk_particles - 1``
of that walk, so that the chunks joined are the in-memory fill bit for bit
(positions, ``cell_index``, ``site`` and order), whoever makes them and in
whatever order they are made.

:func:`count` gives the exact number of particles without making them:
per-axis products for an axis-aligned box; for an exact convex shape
(a ChordDomain: Box, Sphere, Cylinder) the fill's own rule on a few candidates at each end
of every lattice row; for any other domain the rule on every candidate, in
bounded slabs.

Units: lengths in any consistent unit (that of the net and the domain).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Iterator

import numpy as np
from ase import Atoms

from ..domains import AxisBoxDomain, RowDomain, domain_dim, validate_domain
from ..domains.protocol import vector3
from ..errors import DomainError, InputError, MemoryLimitError, validate_positive_int
from ..errors import validate_tol
from ..lattice.nets import as_atoms
from ..particles.provenance import Net
from ..lattice.shells import DEFAULT_TOL
from . import budget
from .budget import BYTES_PER_PARTICLE, check_count, check_rows, estimate_count
from .origin import check_commensurate, default_origin
from .paths import Path, _is_axis_aligned, make_path
from .points import LatticePoints, index_ranges, rebatch

__all__ = ["Chunk", "FillPlan", "FillSetup", "check_chunk_particles", "count", "iter_chunks",
           "plan_fill", "prepare"]

#: Particles per chunk unless told otherwise: 37 MB of positions and keys.
DEFAULT_CHUNK_PARTICLES = 1_000_000


# --- checking what a fill is asked ------------------------------------------


def check_chunk_particles(chunk_particles: object, total: int) -> int:
    """``chunk_particles`` clamped to the ``total`` count, refused if a chunk outgrows memory.

    A chunk is made whole in one process (37 bytes a particle, and a Zarr
    chunk of the same rows): larger than the set it would only allocate
    rows that do not exist.

    Raises
    ------
    InputError
        If ``chunk_particles`` is not a whole number of at least 1.
    MemoryLimitError
        If a chunk of the clamped size would take more than 0.8 of this
        machine's memory; names the size.
    """
    chunk = min(validate_positive_int("chunk_particles", chunk_particles), max(int(total), 1))
    memory = budget._physical_memory()
    if memory is not None and chunk * BYTES_PER_PARTICLE > 0.8 * memory:
        raise MemoryLimitError(
            f"chunk_particles={chunk_particles!r} makes chunks of {chunk} particles "
            f"({chunk * BYTES_PER_PARTICLE / 2**30:.3g} GiB each), more than this machine's "
            f"memory ({memory / 2**30:.3g} GiB) can hold; pass a smaller chunk_particles")
    return chunk


# Digits a float64 holds, and how many must be left between neighbours.
_FLOAT_DIGITS = 15.95
_MIN_DIGITS = 8.0
_REFUSE_DIGITS = 4.0


def check_precision(lo: np.ndarray, hi: np.ndarray, origin: np.ndarray, spacing: float,
                    *, stacklevel: int = 3) -> None:
    """Refuse, or warn, when coordinates are too large for the spacing.

    A coordinate of size X holds float64 positions to about X * 1e-16; with
    spacing s, log10(X / s) of the 16 digits are spent on the offset.
    """
    largest = float(np.abs(np.concatenate([lo, hi, origin])).max())
    if largest == 0.0:
        return
    left = _FLOAT_DIGITS - math.log10(largest / spacing)
    message = (f"coordinates up to {largest:.3g} at spacing {spacing:.3g} leave {left:.1f} "
               "significant digits between neighbours")
    if left < _REFUSE_DIGITS:
        raise InputError(message + "; particles would coincide: move the domain near the origin")
    if left < _MIN_DIGITS:
        warnings.warn(message + " (fewer than 8): shells at exactly 2h become coin tosses; "
                      "move the domain near the origin", stacklevel=stacklevel)


@dataclass(frozen=True, eq=False)
class FillSetup:
    """A checked fill request: what every way of making its points shares.

    Attributes
    ----------
    atoms : ase.Atoms
        The net, validated.
    net : Net
        Its value (cell, basis, spacing).
    domain : object
        The domain, validated.
    volume : float
        The domain's volume (length unit cubed).
    lo, hi : (3,) float64
        The domain's bounds (length unit).
    origin : (3,) float64
        Where the net's cell origin goes (length unit).
    tol : float
        The boundary rule's tolerance, relative to the spacing.
    periodic : bool
        One cell of a periodic system (an axis-aligned box).
    cell : (3, 3) float64 or None
        The periodic cell of a periodic fill.
    max_particles : int or None
        The budget of a fill that holds its set (None for none): the plan
        refuses it as soon as it finds that many particles surely kept.
    """

    atoms: Atoms
    net: Net
    domain: object
    volume: float
    lo: np.ndarray
    hi: np.ndarray
    origin: np.ndarray
    tol: float
    periodic: bool
    cell: np.ndarray | None = None
    max_particles: int | None = None

    @property
    def eps(self) -> float:
        """Points within this distance of the boundary are inside (length unit)."""
        return self.tol * self.net.spacing

    @property
    def what(self) -> str:
        return f"filling {self.domain!r} at spacing {self.net.spacing:.6g}"


def check_same_dim(domain: object, net: Net) -> None:
    """Refuse a two-dimensional net in a solid, or a three-dimensional one in a plane.

    Raises
    ------
    DomainError
        Naming both dimensions.
    """
    dim = domain_dim(domain)
    if dim != net.dim:
        hint = ("use a two-dimensional domain (Rectangle, Disc, Polygon)" if net.dim == 2
                else "use a two-dimensional net ('hexagonal', 'square')")
        raise DomainError(
            f"a {net.dim}-dimensional {net.name} net cannot fill the {dim}-dimensional "
            f"domain {domain!r}; {hint}"
        )


def prepare(domain: object, net: object, *, origin: object = None, periodic: bool = False,
            tol: float = DEFAULT_TOL, max_particles: int | None = None,
            net_value: Net | None = None, stacklevel: int = 4) -> FillSetup:
    """Check a fill request (domain, net, origin, periodic, tol) as :func:`ase_sph.fill` does.

    Parameters
    ----------
    max_particles : int, optional
        Refuse at once a domain whose volume holds more particles.
    net_value : Net, optional
        ``Net.from_atoms(net)`` when the caller has it already.

    Raises
    ------
    DomainError, NetError, InputError
        For a bad domain, net, origin or tol, or a periodic request that is
        not an axis-aligned box spanning whole lattice vectors.
    MemoryLimitError
        If the domain's volume holds more than ``max_particles``.
    """
    atoms = as_atoms(net)
    if net_value is None:
        net_value = Net.from_atoms(atoms)
    volume, lo, hi = validate_domain(domain)
    check_same_dim(domain, net_value)
    cell = None
    if periodic:
        if not isinstance(domain, AxisBoxDomain):
            raise InputError(f"periodic=True needs an axis-aligned box, got {type(domain).__name__}")
        check_commensurate(atoms, domain)
        box_lo, box_hi = (np.asarray(v, dtype=np.float64) for v in domain.axis_box())
        cell = np.diag(box_hi - box_lo)
        if net_value.dim == 2:
            # A plane repeats in x and y; its cell keeps the net's third vector.
            cell[2] = net_value.cell[2]
    tol = validate_tol(tol)
    if max_particles is not None:
        # A quick refusal from the volume; the lattice rows bound the real count later.
        check_count(estimate_count(volume, net_value.volume_per_particle), max_particles,
                    f"filling {domain!r} at spacing {net_value.spacing:.6g}", exact=False)
    origin_vector = default_origin(domain, atoms) if origin is None else vector3("origin", origin)
    check_precision(lo, hi, origin_vector, net_value.spacing, stacklevel=stacklevel)
    return FillSetup(atoms, net_value, domain, volume, lo, hi, origin_vector, tol,
                     bool(periodic), cell, max_particles)


# --- the plan of a fill --------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Chunk:
    """A chunk of a fill: consecutive particles, in the fill's order.

    Attributes
    ----------
    positions : (m, 3) float64
        Particle positions (length unit).
    cell_index : (m, 3) int32
        Integer lattice cell of each particle.
    site : (m,) int8
        Basis site of each particle.
    start : int
        Index of the first particle in the whole fill.
    """

    positions: np.ndarray
    cell_index: np.ndarray
    site: np.ndarray
    start: int

    def __len__(self) -> int:
        return int(self.site.shape[0])

    @property
    def stop(self) -> int:
        """Index after the last particle in the whole fill."""
        return self.start + len(self)


@dataclass(frozen=True, eq=False)
class FillPlan:
    """The segments of a fill, with their exact counts once asked for.

    A plan is cheap to make (the lattice rows meeting the domain, not its
    points) and pickles small parts of itself for workers (:meth:`task`).

    Attributes
    ----------
    setup : FillSetup
        The checked request.
    path : Path
        The segments and how to make their points.
    """

    setup: FillSetup
    path: Path
    _counts: list = field(default_factory=list, repr=False)

    def segment_counts(self) -> np.ndarray:
        """Exact points of every segment, (k,) int64 (computed once)."""
        if not self._counts:
            counts = np.asarray(self.path.segment_counts(), dtype=np.int64)
            counts.flags.writeable = False
            self._counts.append(counts)
        return self._counts[0]

    @property
    def total(self) -> int:
        """Exact number of particles of the fill."""
        return int(self.segment_counts().sum())

    def n_chunks(self, chunk_particles: int) -> int:
        return -(-self.total // chunk_particles)

    def chunks(self, chunk_particles: int = DEFAULT_CHUNK_PARTICLES) -> Iterator[Chunk]:
        """Every chunk in order, made one after the other (no count needed first)."""
        start = 0
        for piece in rebatch(self.path.pieces(), chunk_particles):
            yield Chunk(piece.positions, piece.cell_index, piece.site, start=start)
            start += len(piece.site)

    def task(self, k: int, chunk_particles: int) -> "ChunkTask":
        """What a worker needs to make chunk ``k`` alone: the segments it spans."""
        counts = self.segment_counts()
        ends = np.cumsum(counts)
        begin, end = k * chunk_particles, min((k + 1) * chunk_particles, int(ends[-1]))
        if not 0 <= begin < end:
            raise InputError(f"chunk {k} is outside this fill of {self.total} particles "
                             f"in chunks of {chunk_particles}")
        first = int(np.searchsorted(ends, begin, "right"))
        last = int(np.searchsorted(ends, end, "left")) + 1
        before = int(ends[first - 1]) if first else 0
        return ChunkTask(self.path.part(first, last), begin - before, end - begin, begin)

    def tasks(self, chunk_particles: int) -> Iterator["ChunkTask"]:
        """:meth:`task` of every chunk in order (the segments' running counts found once)."""
        ends = np.cumsum(self.segment_counts())
        total = int(ends[-1]) if ends.size else 0
        for begin in range(0, total, chunk_particles):
            end = min(begin + chunk_particles, total)
            first = int(np.searchsorted(ends, begin, "right"))
            last = int(np.searchsorted(ends, end, "left")) + 1
            before = int(ends[first - 1]) if first else 0
            yield ChunkTask(self.path.part(first, last), begin - before, end - begin, begin)

    def chunk(self, k: int, chunk_particles: int = DEFAULT_CHUNK_PARTICLES) -> Chunk:
        """Chunk ``k`` made on its own (the same as the k-th of :meth:`chunks`)."""
        return self.task(k, chunk_particles).run()


@dataclass(frozen=True, eq=False)
class ChunkTask:
    """Chunk ``start // chunk_particles`` of a fill as a small picklable task.

    Attributes
    ----------
    path : Path
        The segments the chunk spans, alone.
    skip : int
        Points of the first segment that belong to the chunk before.
    size : int
        Points of the chunk.
    start : int
        Index of its first particle in the whole fill.
    """

    path: Path
    skip: int
    size: int
    start: int

    def run(self) -> Chunk:
        pieces, held = [], 0
        for piece in self.path.pieces():
            pieces.append(piece)
            held += len(piece.site)
            if held >= self.skip + self.size:
                break
        points = LatticePoints.join(pieces).select(slice(self.skip, self.skip + self.size))
        if len(points.site) != self.size:
            raise RuntimeError(f"chunk at {self.start} made {len(points.site)} points, "
                               f"its plan counted {self.size}")
        return Chunk(np.ascontiguousarray(points.positions), np.ascontiguousarray(points.cell_index),
                     np.ascontiguousarray(points.site), start=self.start)


def plan_fill(domain: object, net: object, *, origin: object = None, periodic: bool = False,
              tol: float = DEFAULT_TOL) -> FillPlan:
    """The plan of ``fill(domain, net, origin=origin, periodic=periodic, tol=tol)``.

    Raises
    ------
    DomainError, NetError, InputError
        As :func:`ase_sph.fill` does for a bad request.
    """
    setup = prepare(domain, net, origin=origin, periodic=periodic, tol=tol, stacklevel=5)
    return plan_from_setup(setup)


def check_plan_memory(setup: FillSetup) -> None:
    """Refuse, before making it, a plan whose rows would not fit in memory.

    A row path (a domain walked row by row along the net's third vector)
    holds every lattice row that meets the domain: about ``n**(2/3)``
    rows for a ball of ``n`` particles (0.9 GB at 5.9e9). Their number is
    bounded above by the rows of the domain's bounding box, found without
    making any (:data:`~.budget.PLAN_BYTES_PER_ROW` each; the row path
    bounds its own rows again before making them, from those that may
    meet the domain). An aligned box or a filtered domain holds no such
    table.

    Raises
    ------
    MemoryLimitError
        If those rows would take more than 0.8 of this machine's memory;
        names the estimated count of particles and rows.
    """
    cell = np.asarray(setup.atoms.cell[:], dtype=np.float64)
    if not (isinstance(setup.domain, RowDomain) and setup.atoms.pbc[2]):
        return
    if isinstance(setup.domain, AxisBoxDomain) and _is_axis_aligned(cell):
        return  # make_path's own test: an aligned path
    low, high = index_ranges(cell, setup.origin, setup.lo, setup.hi)
    rows = float(len(setup.atoms)) * float(high[0] - low[0]) * float(high[1] - low[1])
    estimate = estimate_count(setup.volume, setup.net.volume_per_particle)
    check_rows(rows, f"{setup.what} (about {estimate:.3g} particles)", upper=True,
               plan="a chunk plan")


def plan_from_setup(setup: FillSetup) -> FillPlan:
    """The plan of a checked request; its memory bounded first (:func:`check_plan_memory`).

    With ``setup.max_particles``, a row path refuses the request while it
    makes its rows, as soon as the particles they surely keep outnumber
    the budget (:func:`~ase_sph.generate.paths.rows.row_stretches`).

    Raises
    ------
    MemoryLimitError
        If the plan's rows would not fit in memory, or its rows surely
        keep more than ``setup.max_particles`` particles.
    """
    check_plan_memory(setup)
    cut_hi = None
    if setup.periodic:
        cut_hi = np.array(getattr(setup.domain, "axis_box")()[1], dtype=np.float64)
        if setup.net.dim == 2:
            cut_hi[2] = np.inf  # the plane has no upper face along z to leave out
    path = make_path(setup.atoms, setup.domain, setup.origin, setup.lo, setup.hi,
                     eps=setup.eps, cut_hi=cut_hi, max_particles=setup.max_particles,
                     what=setup.what)
    return FillPlan(setup, path)


def iter_chunks(
    domain: object,
    net: object,
    *,
    origin: object = None,
    chunk_particles: int = DEFAULT_CHUNK_PARTICLES,
    tol: float = DEFAULT_TOL,
    periodic: bool = False,
) -> Iterator[Chunk]:
    """Yield the particles of ``fill(domain, net, ...)`` chunk by chunk, in its order.

    Parameters
    ----------
    domain : Domain
        As for :func:`ase_sph.fill`.
    net : ase.Atoms or Net
        As for :func:`ase_sph.fill`.
    origin : (3,) float, optional
        Where the net's cell origin goes (length unit); default as for fill.
    chunk_particles : int
        Particles per chunk; every chunk but the last holds exactly this many.
    tol : float
        The boundary rule of :func:`ase_sph.fill`, relative to the spacing.
    periodic : bool
        As for :func:`ase_sph.fill`: leave out the upper faces of a periodic box.

    Yields
    ------
    Chunk
        ``positions`` (m, 3) float64, ``cell_index`` (m, 3) int32, ``site``
        (m,) int8 and ``start``, the index of its first particle in the
        whole fill. Joined, the chunks are the in-memory fill bit for bit.

    Raises
    ------
    DomainError, NetError, InputError
        As :func:`ase_sph.fill` does, before the first chunk.
    """
    chunk_particles = validate_positive_int("chunk_particles", chunk_particles)
    plan = plan_fill(domain, net, origin=origin, periodic=periodic, tol=tol)
    return plan.chunks(chunk_particles)


def count(domain: object, net: object, *, origin: object = None, tol: float = DEFAULT_TOL,
          periodic: bool = False) -> int:
    """The exact number of particles ``fill(domain, net, ...)`` makes, without making them.

    Equal to ``len(fill(domain, net, origin=origin, tol=tol, periodic=periodic))``
    for every domain: for an axis-aligned box a product of per-axis counts;
    for a Box, Sphere or Cylinder filled row by row the fill's rule on the
    candidates at both ends of each row (a row is tested whole where its
    ends do not settle it); for any other domain the rule on every candidate.

    Raises
    ------
    DomainError, NetError, InputError
        As :func:`ase_sph.fill` does.
    """
    return plan_fill(domain, net, origin=origin, periodic=periodic, tol=tol).total
