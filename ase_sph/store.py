"""Particle sets larger than memory: a Zarr v3 store written chunk by chunk on Dask.

:func:`fill_to_store` makes the particles of :func:`ase_sph.fill` chunk by
chunk (:mod:`ase_sph.generate.plan`) on a dask.distributed cluster (a
local one of two workers when no client is given) and writes them into a
Zarr v3 store; :func:`open_store` reads it back as a :class:`StoredSet`,
whose columns are dask arrays. The lattice-aware statistics
(:func:`~ase_sph.sph.neighbours.neighbour_counts`,
:func:`~ase_sph.sph.sums.summation_density`, :func:`~ase_sph.sph.sums.consistency`)
run on a stored set chunk by chunk, and :func:`write_h5part` converts one
to ``sph-h5part`` without loading it whole.

Layout of a store (a directory)::

    zarr.json        group; attributes: the set's metadata (``sph_*`` keys,
                     as ParticleSet.metadata() gives them), ``sph_count``,
                     ``sph_chunk_particles``, ``sph_store`` and, written
                     last, the completion marker ``sph_complete: true``
    positions/       (n, 3) float64, chunks of (chunk_particles, 3)
    cell_index/      (n, 3) int32
    site/            (n,) int8
    masses/ h/ rho/ volume/
                     (n,) float64 of one value each: the array's fill value,
                     so that no chunk is stored
    numbers/         (n,) int8 atomic numbers, for a net with species: a
                     fill value where every site has the same species

A store is written under a hidden temporary name beside the target and
renamed at the end, after the marker: an interrupted write (an exception,
a signal, a killed process) leaves no store that :func:`open_store`
accepts, only a hidden ``.<name>.<random>.tmp`` directory (removed on an
exception or SIGTERM; a killed process cannot remove it).

Units: as the set's (lengths of the net and the domain, masses of the density).
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Callable, Iterator, Mapping

import numpy as np

from .particles.metadata import CELL_KEY, CHUNK_PARTICLES_KEY, COLUMNS_KEY, COMPLETE_KEY, COUNT_KEY, PROVENANCE_KEY, STORE_KEY, UNIFORM_KEY
from .domains import describe
from .errors import EmptyDomainError, FileExistsInputError, FormatError, InputError
from .errors import validate_positive, validate_positive_int
from .extras import require
from .io.atomic import signal_guard
from .generate.plan import DEFAULT_CHUNK_PARTICLES, ChunkTask, plan_from_setup, prepare
from .generate.fill import (_masses, _smoothing_length, _validate_mass_rule, default_h_factor,
                            varying_species)
from .sph.neighbours import lattice_neighbourhood
from .particles import ParticleSet, uniform
from .particles.metadata import decode_json
from .particles.provenance import Body, Provenance
from .particles.schema import flat_names
from .lattice.shells import DEFAULT_TOL

__all__ = ["STORE_FORMAT", "StoredSet", "fill_to_store", "open_store", "write_h5part"]

#: Value of the ``sph_store`` attribute: the layout's name and version.
STORE_FORMAT = "ase_sph-zarr-1"

_COMPLETE = COMPLETE_KEY
_KEY_COLUMNS = ("positions", "cell_index", "site")
_UNIFORM_COLUMNS = ("masses", "h", "rho", "volume")


# --- writing -----------------------------------------------------------------


def _hidden_beside(target: Path, kind: str) -> Path:
    return target.with_name(f".{target.name}.{secrets.token_hex(4)}.{kind}")


@contextlib.contextmanager
def _signals_as_exceptions() -> Iterator[None]:
    """Turn SIGTERM and SIGHUP into an exception while the block runs (main thread only).

    The one guard of :func:`ase_sph.io.atomic.signal_guard`, armed for the
    whole block: the clean-up of the temporary store runs, and the signal
    is delivered again afterwards, so that the process dies of it as it
    would have. A handler someone else chose is left in place.
    """
    note = "while writing a store, whose temporary directory was removed"
    with signal_guard() as guard, guard.interruptible(note):
        yield


def _metadata_set(columns_first: Mapping[str, np.ndarray], cell, provenance: Provenance) -> ParticleSet:
    """A one-particle set with the store's columns, whose metadata() describes the store."""
    return ParticleSet._adopt(dict(columns_first), cell=cell, provenance=provenance)


def _create_arrays(zarr, root, n: int, chunk: int, uniform_values: Mapping[str, float],
                   numbers_fill: int | None = None) -> None:
    root.create_array("positions", shape=(n, 3), dtype="float64", chunks=(chunk, 3))
    root.create_array("cell_index", shape=(n, 3), dtype="int32", chunks=(chunk, 3))
    root.create_array("site", shape=(n,), dtype="int8", chunks=(chunk,))
    for name, value in uniform_values.items():
        # One value: the fill value stands for every particle, no chunk is written.
        root.create_array(name, shape=(n,), dtype="float64", chunks=(chunk,), fill_value=value)
    if numbers_fill is not None:
        # One species: a fill value again; several: written chunk by chunk from the sites.
        root.create_array("numbers", shape=(n,), dtype="int8", chunks=(chunk,),
                          fill_value=numbers_fill)


def _write_chunk(path: str, task: ChunkTask,
                 species: np.ndarray | None = None) -> tuple[int, int]:
    """Make one chunk of a fill and write it at its place; (start, size).

    ``species`` (the atomic number of each site) is given where the sites'
    species differ: the chunk's ``numbers`` are then written too.
    """
    import zarr

    chunk = task.run()
    stop = chunk.start + len(chunk)
    for name in _KEY_COLUMNS:
        array = zarr.open_array(f"{path}/{name}", mode="r+")
        array[chunk.start : stop] = getattr(chunk, name)
    if species is not None:
        zarr.open_array(f"{path}/numbers", mode="r+")[chunk.start : stop] = species[chunk.site]
    return chunk.start, len(chunk)


@contextlib.contextmanager
def _cluster(client: Any) -> Iterator[Any]:
    """A dask.distributed client: the one given, one to an address, or a local cluster of 2."""
    distributed = require("distributed", "fill_to_store", extra="scale")
    if isinstance(client, distributed.Client):
        yield client
        return
    if isinstance(client, str):
        with distributed.Client(client) as connected:
            yield connected
        return
    if client is not None:
        raise InputError(f"client must be a dask.distributed Client, a scheduler address "
                         f"or None, got {type(client).__name__}")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as local:
        yield local


# Chunk tasks submitted in one graph.
_SUBMIT = 16


def _run_tasks(client: Any, path: str, tasks: list[ChunkTask], n: int,
               species: np.ndarray | None = None) -> None:
    """Every chunk written by the workers; refused unless they wrote exactly n particles."""
    distributed = require("distributed", "fill_to_store", extra="scale")
    # Submitted a few at a time: each task carries the rows it spans, and one
    # graph of them all would be large.
    futures = []
    for first in range(0, len(tasks), _SUBMIT):
        part = tasks[first : first + _SUBMIT]
        futures += client.map(_write_chunk, [path] * len(part), part, [species] * len(part),
                              pure=False)
    written = 0
    try:
        for future in distributed.as_completed(futures):
            _, size = future.result()
            written += size
    except BaseException:
        client.cancel(futures)
        _wait_until_idle(client, {f.key for f in futures})
        raise
    if written != n:
        raise RuntimeError(f"the workers wrote {written} particles, the plan counted {n}")


# How long a failed write waits for the chunks still running to end (s).
_IDLE_TIMEOUT = 120.0


def _running(keys: set, dask_worker: Any = None) -> int:
    """On a worker: how many of ``keys`` still run there (cancelled ones finish their write)."""
    tasks = dask_worker.state.tasks
    return sum(1 for key in keys
               if key in tasks and tasks[key].state in ("executing", "long-running", "cancelled",
                                                       "resumed"))


def _wait_until_idle(client: Any, keys: set) -> None:
    """Wait until no worker runs one of ``keys``: a late chunk would write into a removed store."""
    import time

    deadline = time.monotonic() + _IDLE_TIMEOUT
    while time.monotonic() < deadline:
        try:
            if not sum(client.run(_running, keys).values()):
                return
        except Exception:  # a worker gone: nothing of ours runs there
            return
        time.sleep(0.05)


def _publish(temporary: Path, target: Path, force: bool) -> None:
    """Rename the finished store to its name; an old store is replaced only with ``force``."""
    if not os.path.lexists(target):
        os.rename(temporary, target)
        return
    if not force:
        raise FileExistsInputError(f"{str(target)!r} exists; pass force=True to replace it")
    if not (target / "zarr.json").is_file() and target.is_dir() and any(target.iterdir()):
        raise FileExistsInputError(f"{str(target)!r} is a directory that is not a store; "
                                   "not replacing it")
    old = _hidden_beside(target, "old")
    os.rename(target, old)
    try:
        os.rename(temporary, target)
    except BaseException:
        os.rename(old, target)
        raise
    shutil.rmtree(old, ignore_errors=True)


def fill_to_store(
    domain: object,
    net: object,
    path: str | os.PathLike,
    *,
    density: float,
    client: Any = None,
    chunk_particles: int = DEFAULT_CHUNK_PARTICLES,
    mass: str = "consistent",
    h: float | None = None,
    h_factor: float | None = None,
    origin: object = None,
    periodic: bool = False,
    tol: float = DEFAULT_TOL,
    force: bool = False,
) -> "StoredSet":
    """Fill a domain with a net into a Zarr v3 store, chunk by chunk on a Dask cluster.

    The particles are those of :func:`ase_sph.fill` with the same
    arguments, bit for bit and in the same order; no process holds more
    than a chunk of them.

    Parameters
    ----------
    domain, net, density, mass, h, h_factor, origin, periodic, tol
        As for :func:`ase_sph.fill`. The consistent mass ``rho * V / n``
        takes the exact count n, found before any particle is made.
    path : str or path-like
        The store (a directory) to make.
    client : distributed.Client or str, optional
        The cluster to run on: a client, or a scheduler's address such as
        ``'tcp://host:8786'``. Default: a local cluster of 2 worker
        processes, closed at the end. The workers must reach ``path``.
    chunk_particles : int
        Particles per chunk (and per Zarr chunk): 37 bytes each in memory.
    force : bool
        Replace an existing store at ``path``.

    Returns
    -------
    StoredSet
        The store, opened.

    Raises
    ------
    InputError, DomainError, NetError
        As :func:`ase_sph.fill` does, before anything is written.
    EmptyDomainError
        If no lattice point lies in the domain.
    FileExistsInputError
        If ``path`` exists and ``force`` is False.
    """
    zarr = require("zarr", "fill_to_store")
    from .lattice.nets import as_atoms
    from .particles.provenance import Net

    target = Path(os.fspath(path))
    if os.path.lexists(target) and not force:
        raise FileExistsInputError(f"{str(target)!r} exists; pass force=True to replace it")
    chunk = validate_positive_int("chunk_particles", chunk_particles)
    atoms = as_atoms(net)
    net_value = Net.from_atoms(atoms)
    density = validate_positive("density", density)
    mass = _validate_mass_rule(mass)
    h_value = _smoothing_length(net_value.spacing, default_h_factor(net_value), h, h_factor)
    setup = prepare(domain, atoms, origin=origin, periodic=periodic, tol=tol, net_value=net_value)
    plan = plan_from_setup(setup)
    n = plan.total
    if n == 0:
        raise EmptyDomainError(f"{domain!r} holds no particle of the {net_value.name} net at "
                               f"spacing {net_value.spacing:.6g}")
    nominal, consistent = _masses(density, setup.volume, net_value.volume_per_particle, n)
    chosen = consistent if mass == "consistent" else nominal
    body = Body(net=net_value, domain=domain, domain_spec=describe(domain),
                domain_text=repr(domain), domain_volume=setup.volume, origin=setup.origin,
                density=density, mass_rule=mass, nominal_mass=nominal,
                consistent_mass=consistent)
    values = {"masses": chosen, "h": h_value, "rho": density, "volume": chosen / density}
    first = {"positions": np.zeros((1, 3)), **{k: uniform(v, 1) for k, v in values.items()},
             "site": np.zeros(1, np.int8), "cell_index": np.zeros((1, 3), np.int32)}
    # The species of the sites, as fill() gives them: none for ASE's placeholder X.
    species = np.asarray(atoms.numbers, dtype=np.int8)
    varying = species if varying_species(species) else None
    numbers_fill = None if not species.any() else 0 if varying is not None else int(species[0])
    if numbers_fill is not None:
        first["numbers"] = species[:1].copy()
    metadata = _metadata_set(first, setup.cell, Provenance((body,))).metadata()
    attributes = {key: (value.tolist() if isinstance(value, np.ndarray) else value)
                  for key, value in metadata.items()}
    attributes.update({STORE_KEY: STORE_FORMAT, COUNT_KEY: n, CHUNK_PARTICLES_KEY: chunk})
    temporary = _hidden_beside(target, "tmp")
    tasks = list(plan.tasks(chunk))
    # The clean-up runs inside the signal guard: a SIGTERM removes the
    # temporary first, and only then kills the process.
    with _signals_as_exceptions():
        try:
            root = zarr.open_group(str(temporary), mode="w-", zarr_format=3)
            _create_arrays(zarr, root, n, chunk, values, numbers_fill)
            with _cluster(client) as running:
                _run_tasks(running, str(temporary), tasks, n, varying)
            root.attrs.update(attributes)
            # The marker last: only now is the store whole.
            root.attrs[_COMPLETE] = True
            _publish(temporary, target, force)
        except BaseException:
            shutil.rmtree(temporary, ignore_errors=True)
            raise
    return open_store(target)


# --- reading -------------------------------------------------------------------


def _bad_store(path: str, why: str) -> FormatError:
    return FormatError(f"{path!r} is not a complete ase_sph store: {why}")


def open_store(path: str | os.PathLike) -> "StoredSet":
    """Open a store that :func:`fill_to_store` wrote, as a :class:`StoredSet`.

    Raises
    ------
    FormatError
        If ``path`` is not a Zarr v3 group, lacks the completion marker (an
        interrupted or unfinished write), or its arrays disagree with its
        count; names the path.
    """
    zarr = require("zarr", "open_store")
    da = require("dask.array", "open_store")
    name = os.fspath(path)
    if not os.path.isdir(name):
        raise _bad_store(name, "no such directory")
    try:
        root = zarr.open_group(name, mode="r", zarr_format=3)
        attributes = dict(root.attrs)
    except Exception as exc:  # zarr raises many kinds for a non-store
        raise _bad_store(name, f"not a Zarr v3 group ({type(exc).__name__}: {exc})") from None
    if attributes.get(STORE_KEY) != STORE_FORMAT:
        raise _bad_store(name, f"sph_store is {attributes.get(STORE_KEY)!r}, "
                               f"not {STORE_FORMAT!r}")
    if attributes.get(_COMPLETE) is not True:
        raise _bad_store(name, "no completion marker (the write was interrupted or is "
                               "still running)")
    n = attributes.get(COUNT_KEY)
    if not isinstance(n, int) or isinstance(n, bool) or n < 0:
        raise _bad_store(name, f"sph_count is {n!r}")
    kinds = decode_json(str(attributes[COLUMNS_KEY]), name)
    columns = {}
    for column, (dtype, width) in kinds.items():
        try:
            array = root[column]
        except KeyError:
            raise _bad_store(name, f"column {column!r} is missing") from None
        shape = (n,) if width == 1 else (n, width)
        if tuple(array.shape) != shape or np.dtype(str(array.dtype)) != np.dtype(dtype):
            raise _bad_store(name, f"column {column!r} has shape {tuple(array.shape)} dtype "
                                   f"{array.dtype}, expected {shape} {dtype}")
        columns[column] = da.from_zarr(array)
    provenance = Provenance.from_dict(decode_json(str(attributes[PROVENANCE_KEY]), name))
    cell = attributes.get(CELL_KEY)
    return StoredSet(
        path=name, columns=MappingProxyType(columns), provenance=provenance,
        cell=None if cell is None else np.reshape(np.asarray(cell, dtype=np.float64), (3, 3)),
        attributes=MappingProxyType(attributes),
    )


@dataclass(frozen=True, eq=False)
class StoredSet:
    """A particle set in a store: columns as dask arrays, read chunk by chunk.

    Attributes
    ----------
    path : str
        The store.
    columns : mapping of str to dask.array.Array
        Every column, as in a :class:`~ase_sph.ParticleSet`.
    provenance : Provenance
        How the set was made.
    cell : (3, 3) float64 or None
        The periodic cell of a periodic set.
    attributes : mapping
        The store's attributes (the set's metadata, ``sph_count`` ...).
    """

    path: str
    columns: Mapping[str, Any]
    provenance: Provenance
    cell: np.ndarray | None
    attributes: Mapping[str, Any]
    _cache: dict = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return int(self.attributes[COUNT_KEY])

    def __repr__(self) -> str:
        return (f"StoredSet({self.path!r}, n={len(self)}, lattice={self.lattice!r}, "
                f"chunks of {self.chunk_particles})")

    @property
    def n(self) -> int:
        return len(self)

    @property
    def chunk_particles(self) -> int:
        return int(self.attributes[CHUNK_PARTICLES_KEY])

    @property
    def periodic(self) -> bool:
        return self.cell is not None

    @property
    def dim(self) -> int:
        """Space dimensions: those of the store's nets (3 where none says)."""
        nets = self.provenance.net_dims
        return next(iter(nets)) if len(nets) == 1 else 3

    @property
    def positions(self) -> Any:
        """(n, 3) dask array of positions (length unit)."""
        return self.columns["positions"]

    @property
    def masses(self) -> Any:
        """(n,) float64 dask array of masses (mass unit)."""
        return self.columns["masses"]

    @property
    def h(self) -> Any:
        """(n,) float64 dask array of smoothing lengths (length unit)."""
        return self.columns["h"]

    @property
    def density(self) -> Any:
        """(n,) float64 dask array of material density, the ``rho`` column (mass / length**3)."""
        return self.columns["rho"]

    @property
    def volumes(self) -> Any:
        """(n,) float64 dask array of volumes, the ``volume`` column (length**3)."""
        return self.columns["volume"]

    @property
    def pbc(self) -> tuple[bool, bool, bool]:
        """Which cell vectors repeat, as :attr:`ParticleSet.pbc`."""
        if self.cell is None:
            return (False, False, False)
        return (True, True, self.dim == 3)

    @property
    def lattice(self) -> str:
        body = self.provenance.single
        return "atoms" if body is None or body.net is None else body.net.name

    @property
    def spacing(self) -> float:
        body = self.provenance.single
        return float("nan") if body is None or body.net is None else float(body.net.spacing)

    def net(self):
        """The net that made the set, as a periodic ``Atoms``, if known."""
        body = self.provenance.single
        return None if body is None or body.net is None else body.net.to_atoms()

    def metadata(self) -> dict[str, Any]:
        """The set's ``sph_*`` metadata, as :meth:`ParticleSet.metadata` gives it."""
        skip = {STORE_KEY, COUNT_KEY, CHUNK_PARTICLES_KEY, _COMPLETE}
        info = {k: v for k, v in self.attributes.items() if k not in skip}
        if CELL_KEY in info:
            info[CELL_KEY] = np.asarray(info[CELL_KEY], dtype=np.float64)
        return info

    def uniform_value(self, name: str) -> float | None:
        """The one value of a uniform float column, else None."""
        values = decode_json(str(self.attributes.get(UNIFORM_KEY, "{}")), self.path)
        value = values.get(name)
        return None if value is None else float(value)

    # --- chunk by chunk -------------------------------------------------

    def blocks(self, names: tuple[str, ...] | None = None) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
        """Yield ``(start, {column: numpy block})`` chunk by chunk, in order.

        Uniform columns come as read-only broadcast views of their value.
        """
        import zarr

        names = tuple(self.columns) if names is None else names
        root = zarr.open_group(self.path, mode="r", zarr_format=3)
        chunk, n = self.chunk_particles, len(self)
        for start in range(0, n, chunk):
            stop = min(start + chunk, n)
            out = {}
            for name in names:
                value = self.uniform_value(name)
                out[name] = (uniform(value, stop - start) if value is not None
                             else np.asarray(root[name][start:stop]))  # type: ignore[index]
            yield start, out

    def compute(self) -> ParticleSet:
        """The whole set in memory, as a :class:`~ase_sph.ParticleSet`.

        Raises
        ------
        FormatError
            If a column holds values a set refuses (NaN, a bad mass).
        """
        columns = {}
        for name, array in self.columns.items():
            value = self.uniform_value(name)
            columns[name] = uniform(value, len(self)) if value is not None else np.asarray(array)
        try:
            return ParticleSet.from_metadata(columns, self.metadata(), path=self.path)
        except FormatError:
            raise
        except ValueError as exc:
            raise FormatError(f"{self.path!r}: {exc}") from exc

    def _checked_lattice(self, radius: float, images: bool):
        """The lattice neighbourhood, once every chunk is checked to be the fill's own."""
        lattice, reason = lattice_neighbourhood(self, radius, images=images)
        if lattice is None:
            raise InputError(f"lattice-aware statistics cannot serve {self.path!r}: {reason}")
        if not self._cache.get("checked"):
            last = None
            for start, block in self.blocks(_KEY_COLUMNS):
                problem, span = lattice.check(block["positions"], block["cell_index"], block["site"])
                if problem is None and span is None and len(block["site"]):
                    problem = "a chunk is not in the fill's order"
                if problem is None and span is not None and last is not None and span[0] <= last:
                    problem = "chunks overlap or are out of order"
                if problem is not None:
                    raise InputError(f"lattice-aware statistics cannot serve {self.path!r}: "
                                     f"particles from {start}: {problem}")
                last = span[1] if span is not None else last
            self._cache["checked"] = True
        return lattice

    def lattice_map(self, function: Callable[..., np.ndarray], radius: float, *, images: bool,
                    dtype: Any, tail: tuple[int, ...] = ()) -> Any:
        """A dask array of ``function(lattice, positions, cell_index, site)`` chunk by chunk.

        The set is checked first (once) to be exactly the fill of its net,
        domain and origin: each chunk's frontier then depends only on the
        domain, and ``function`` sees one chunk at a time.

        Raises
        ------
        InputError
            If the set is not a complete, unmoved fill (the message says why).
        """
        import dask
        import dask.array as da

        lattice = dask.delayed(self._checked_lattice(radius, images), pure=True)
        keys = [self.columns[name].to_delayed().reshape(-1) for name in _KEY_COLUMNS]
        sizes = self.columns["site"].chunks[0]
        parts = [da.from_delayed(dask.delayed(function)(lattice, p, c, s),
                                 shape=(size, *tail), dtype=dtype)
                 for p, c, s, size in zip(*keys, sizes)]
        return da.concatenate(parts, axis=0)


# --- converting ------------------------------------------------------------------


def write_h5part(stored: StoredSet, path: str | os.PathLike, *, force: bool = False) -> Path:
    """Write a stored set as ``sph-h5part``, chunk by chunk, atomically.

    The file is the one :func:`ase_sph.write` makes of ``stored.compute()``
    (``Step#0`` with a dataset per flat column and ``id``; the metadata as
    root attributes) and reads back equal with :func:`ase_sph.read`;
    uniform columns are datasets of one fill value, so they take no space.

    Raises
    ------
    FileExistsInputError
        If ``path`` exists and ``force`` is False.
    """
    require("h5py", "write_h5part", extra="scale")
    from .io.atomic import atomic_write
    from .io.h5part import Dataset, writer

    n = len(stored)
    datasets, written = [], []
    for name, array in stored.columns.items():
        width = 1 if len(array.shape) == 1 else int(array.shape[1])
        flat = flat_names(name, width)
        value = stored.uniform_value(name)
        if value is not None and width == 1:
            datasets.append(Dataset(flat[0], array.dtype, fill=value))
            continue
        datasets += [Dataset(f, array.dtype) for f in flat]
        written.append((name, flat))

    def chunks() -> Iterator[tuple[int, dict[str, np.ndarray]]]:
        for start, block in stored.blocks(tuple(name for name, _ in written)):
            yield start, {f: (block[name] if block[name].ndim == 1 else block[name][:, k])
                          for name, flat in written for k, f in enumerate(flat)}

    attributes = {**stored.metadata(), COUNT_KEY: n}
    return atomic_write(path, writer(attributes, n, datasets, chunks()), force=force)
