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
                     so that no chunk is stored (it must equal the value
                     ``sph_uniform`` gives: a disagreement is refused)
    numbers/         (n,) int8 atomic numbers, for a net with species: a
                     fill value where every site has the same species
    chunk_record/    (chunks, 1 + k) int64, written after every chunk: the
                     particles of each chunk and the CRC-32 of each of its
                     k written columns (named by its ``columns`` attribute)

Every chunk of a written column is stored, an all-zero one too: a chunk
missing from the store is an error, never the fill value. :func:`open_store`
refuses a store whose chunks are not those of its count and record, and
every read of a chunk checks its checksum (a lost, altered or corrupt chunk
raises :class:`~ase_sph.errors.FormatError` naming the store and the chunk).

A store is written under a hidden temporary name beside the target and
renamed at the end, after the marker: an interrupted write (an exception,
a signal, a killed process) leaves no store that :func:`open_store`
accepts, only a hidden ``.<name>.<random>.tmp`` directory (removed on an
exception or SIGTERM; a killed process cannot remove it).

Units: as the set's (lengths of the net and the domain, masses of the density).
"""

from __future__ import annotations

import contextlib
import json
import os
import zlib
import secrets
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Callable, Iterator, Mapping

import numpy as np

from .particles.metadata import CELL_KEY, CHUNK_PARTICLES_KEY, COLUMNS_KEY, COMPLETE_KEY, COUNT_KEY, PROVENANCE_KEY, STORE_KEY, UNIFORM_KEY
from .particles.metadata import FORMAT_KEY, METADATA_VERSION
from .errors import EmptyDomainError, FileExistsInputError, FormatError, InputError
from .errors import validate_positive_int
from .extras import require
from .io.atomic import check_replaceable, signal_guard
from .generate.plan import DEFAULT_CHUNK_PARTICLES, ChunkTask, check_chunk_particles, plan_from_setup
from .generate.fill import varying_species
from .generate.request import fill_request
from .sph.neighbours import lattice_neighbourhood
from .particles import ParticleSet, uniform
from .particles.metadata import decode_json, decode_provenance
from .particles.provenance import Provenance
from .particles.schema import flat_names
from .lattice.shells import DEFAULT_TOL

__all__ = ["STORE_FORMAT", "StoredSet", "fill_to_store", "open_store", "write_h5part"]

#: Value of the ``sph_store`` attribute: the layout's name and version.
#: Version 2 added the chunk record; a version-1 store cannot be checked whole.
STORE_FORMAT = "ase_sph-zarr-2"

# A store's group metadata is a few kB; a larger zarr.json is not ours to parse.
_GROUP_BYTES = 1 << 24

#: The array of each chunk's count and checksums, written after every chunk.
_RECORD = "chunk_record"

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


def _checksum(block: np.ndarray) -> int:
    """CRC-32 of a block's values, little-endian and C-ordered (the same on every machine)."""
    ordered = np.ascontiguousarray(block, dtype=block.dtype.newbyteorder("<"))
    return zlib.crc32(ordered.reshape(-1).view(np.uint8).data)


#: Every chunk written, an all-zero one too (zarr skips those by default):
#: a chunk missing from the store is then always a loss.
_EVERY_CHUNK: Any = {"write_empty_chunks": True}  # zarr.ArrayConfigLike


def _create_arrays(zarr, root, n: int, chunk: int, uniform_values: Mapping[str, float],
                   numbers_fill: int | None = None) -> None:
    every = _EVERY_CHUNK
    root.create_array("positions", shape=(n, 3), dtype="float64", chunks=(chunk, 3), config=every)
    root.create_array("cell_index", shape=(n, 3), dtype="int32", chunks=(chunk, 3), config=every)
    root.create_array("site", shape=(n,), dtype="int8", chunks=(chunk,), config=every)
    for name, value in uniform_values.items():
        # One value: the fill value stands for every particle, no chunk is written.
        root.create_array(name, shape=(n,), dtype="float64", chunks=(chunk,), fill_value=value)
    if numbers_fill is not None:
        # One species: a fill value again; several: written chunk by chunk from the sites.
        root.create_array("numbers", shape=(n,), dtype="int8", chunks=(chunk,),
                          fill_value=numbers_fill, config=every)


def _written_columns(species: np.ndarray | None) -> tuple[str, ...]:
    """The columns written chunk by chunk (the others are fill values)."""
    return _KEY_COLUMNS + (("numbers",) if species is not None else ())


def _write_chunk(path: str, task: ChunkTask,
                 species: np.ndarray | None = None) -> tuple[int, int, tuple[int, ...]]:
    """Make one chunk of a fill and write it at its place; (start, size, checksums).

    ``species`` (the atomic number of each site) is given where the sites'
    species differ: the chunk's ``numbers`` are then written too. The
    checksums are those of :func:`_written_columns`, in order.
    """
    import zarr

    chunk = task.run()
    stop = chunk.start + len(chunk)
    values = {name: getattr(chunk, name) for name in _KEY_COLUMNS}
    if species is not None:
        values["numbers"] = species[chunk.site]
    for name, block in values.items():
        # write_empty_chunks is not kept in the array's metadata: set on every open.
        array = zarr.open_array(f"{path}/{name}", mode="r+").with_config(_EVERY_CHUNK)
        array[chunk.start : stop] = block
    return chunk.start, len(chunk), tuple(_checksum(block) for block in values.values())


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


def _run_tasks(client: Any, path: str, tasks: list[ChunkTask], n: int, chunk: int,
               species: np.ndarray | None = None) -> np.ndarray:
    """Every chunk written by the workers; refused unless they wrote exactly n particles.

    Returns the chunk record: (chunks, 1 + k) int64 of each chunk's count
    and the checksums of its k written columns.
    """
    distributed = require("distributed", "fill_to_store", extra="scale")
    # Submitted a few at a time: each task carries the rows it spans, and one
    # graph of them all would be large.
    futures = []
    for first in range(0, len(tasks), _SUBMIT):
        part = tasks[first : first + _SUBMIT]
        futures += client.map(_write_chunk, [path] * len(part), part, [species] * len(part),
                              pure=False)
    written = 0
    record = np.full((len(tasks), 1 + len(_written_columns(species))), -1, dtype=np.int64)
    try:
        for future in distributed.as_completed(futures):
            start, size, sums = future.result()
            record[start // chunk] = (size, *sums)
            written += size
    except BaseException:
        client.cancel(futures)
        _wait_until_idle(client, {f.key for f in futures})
        raise
    if written != n or (record[:, 0] < 0).any():
        raise RuntimeError(f"the workers wrote {written} particles, the plan counted {n}")
    return record


def _write_record(root: Any, record: np.ndarray, columns: tuple[str, ...]) -> None:
    rows = max(1, min(len(record), 65536))
    array = root.create_array(_RECORD, shape=record.shape, dtype="int64",
                              chunks=(rows, record.shape[1]), config=_EVERY_CHUNK)
    array[...] = record
    array.attrs["columns"] = list(columns)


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


def _is_a_store(target: Path) -> bool:
    """Whether the folder ``target`` is a store of ase_sph's: its group names a layout.

    A folder with a ``zarr.json`` of someone else's (or a corrupt one) is not:
    force replaces only what ase_sph wrote.
    """
    group = target / "zarr.json"
    try:
        if not group.is_file() or group.stat().st_size > _GROUP_BYTES:
            return False
        attributes = json.loads(group.read_text()).get("attributes", {})
    except (OSError, ValueError, AttributeError):
        return False
    layout = attributes.get(STORE_KEY) if isinstance(attributes, dict) else None
    return isinstance(layout, str) and layout.startswith("ase_sph-zarr-")


def _publish(temporary: Path, target: Path, force: bool) -> None:
    """Rename the finished store to its name; an old store is replaced only with ``force``.

    With ``force`` the old name may hold a store of ase_sph's, an empty folder,
    or a regular file (or a link); never a special file, nor a folder of
    anything else.
    """
    if not os.path.lexists(target):
        os.rename(temporary, target)
        return
    if not force:
        raise FileExistsInputError(f"{str(target)!r} exists; pass force=True to replace it")
    check_replaceable(target)
    folder = target.is_dir() and not target.is_symlink()
    if folder and any(target.iterdir()) and not _is_a_store(target):
        raise FileExistsInputError(f"{str(target)!r} is a directory that is not a store of "
                                   "ase_sph's; not replacing it")
    old = _hidden_beside(target, "old")
    os.rename(target, old)
    try:
        os.rename(temporary, target)
    except BaseException:
        os.rename(old, target)
        raise
    # The old name held a folder or a file (or a link): each goes its own way,
    # so that nothing is left beside the new store.
    if folder:
        shutil.rmtree(old, ignore_errors=True)
    else:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(old)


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
    target = Path(os.fspath(path))
    if os.path.lexists(target) and not force:
        raise FileExistsInputError(f"{str(target)!r} exists; pass force=True to replace it")
    validate_positive_int("chunk_particles", chunk_particles)
    # The checks of fill() in fill()'s order; no budget: no process holds the set.
    request = fill_request(domain, net, density=density, mass=mass, h=h, h_factor=h_factor,
                           origin=origin, periodic=periodic, tol=tol)
    setup, net_value, density, h_value = request.setup, request.net, request.density, request.h
    atoms = request.atoms
    plan = plan_from_setup(setup)
    n = plan.total
    if n == 0:
        raise EmptyDomainError(f"{domain!r} holds no particle of the {net_value.name} net at "
                               f"spacing {net_value.spacing:.6g}")
    # No chunk (nor zarr chunk) larger than the set, nor than a worker can hold.
    chunk = check_chunk_particles(chunk_particles, n)
    nominal, consistent = request.masses(n)
    chosen = request.chosen_mass(nominal, consistent)
    body = request.body(nominal, consistent)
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
                record = _run_tasks(running, str(temporary), tasks, n, chunk, varying)
            # The record after every chunk, the attributes after the record.
            _write_record(root, record, _written_columns(varying))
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


def _stored_chunk_keys(array: Any) -> set[str]:
    """The keys of the chunks of ``array`` that exist in its store (relative to the array)."""
    from zarr.core.sync import sync

    store, prefix = array.store_path.store, array.store_path.path

    async def listed() -> list[str]:
        return [key async for key in store.list_prefix(prefix)]

    return {key[len(prefix):].lstrip("/") for key in sync(listed())}


def _missing_chunks(array: Any) -> list[int]:
    """Row-chunk numbers of ``array`` whose chunk is not in the store."""
    if array.nchunks_initialized == array.nchunks:
        return []
    stored = _stored_chunk_keys(array)
    tail = (0,) * (array.ndim - 1)
    return [k for k in range(array.cdata_shape[0])
            if array.metadata.encode_chunk_key((k, *tail)) not in stored]


class _CheckedColumn:
    """A written column read whole chunks at a time, each checked against the chunk record.

    Zarr serves a missing chunk as its fill value; here a chunk whose
    checksum is not the one written (lost, altered, a grown tail) or that
    cannot be decoded raises FormatError naming the store, the column and
    the chunk. Used as the source of the column's dask array.
    """

    def __init__(self, path: str, name: str, array: Any, chunk: int, sums: np.ndarray) -> None:
        self.path, self.name, self.chunk = path, name, chunk
        self.shape, self.dtype, self.ndim = tuple(array.shape), np.dtype(str(array.dtype)), array.ndim
        self._sums = sums
        self._array = array

    def read_chunk(self, k: int) -> np.ndarray:
        start = k * self.chunk
        stop = min(start + self.chunk, self.shape[0])
        where = f"chunk {k} of column {self.name!r} (particles {start} to {stop - 1})"
        try:
            block = np.asarray(self._array[start:stop])
        except Exception as exc:  # a codec's error on a corrupt chunk
            raise FormatError(f"{self.path!r}: {where} cannot be read "
                              f"({type(exc).__name__}: {exc})") from None
        if _checksum(block) != int(self._sums[k]):
            raise FormatError(f"{self.path!r}: {where} is not the one written (its checksum "
                              "differs: the chunk is lost, altered or the store was grown)")
        return block

    def __getitem__(self, key: Any) -> np.ndarray:
        key = key if isinstance(key, tuple) else (key,)
        rows, rest = key[0], key[1:]
        n = self.shape[0]
        if isinstance(rows, slice):
            first, last, step = rows.indices(n)
            if step != 1:
                return self[slice(first, last)][(slice(None, None, step), *rest)]
            if last <= first:
                return np.empty((0, *self.shape[1:]), self.dtype)[(slice(None), *rest)]
        else:
            index = int(rows) + (n if int(rows) < 0 else 0)
            return self[index : index + 1][(0, *rest)]
        ks = range(first // self.chunk, (last - 1) // self.chunk + 1)
        blocks = [self.read_chunk(k) for k in ks]
        block = blocks[0] if len(blocks) == 1 else np.concatenate(blocks)
        offset = ks[0] * self.chunk
        return block[(slice(first - offset, last - offset), *rest)]


def _attribute(attributes: Mapping[str, Any], key: str, name: str) -> Any:
    if key not in attributes:
        raise _bad_store(name, f"it has no {key} attribute")
    return attributes[key]


def _open_checked_column(zarr, name: str, root: Any, column: str, shape: tuple, dtype: str) -> Any:
    try:
        array = root[column]
    except KeyError:
        raise _bad_store(name, f"column {column!r} is missing") from None
    except Exception as exc:  # a corrupt zarr.json
        raise _bad_store(name, f"column {column!r} cannot be opened "
                               f"({type(exc).__name__}: {exc})") from None
    if not isinstance(array, zarr.Array):
        raise _bad_store(name, f"column {column!r} is not an array")
    if tuple(array.shape) != shape or np.dtype(str(array.dtype)) != np.dtype(dtype):
        raise _bad_store(name, f"column {column!r} has shape {tuple(array.shape)} dtype "
                               f"{array.dtype}, expected {shape} {dtype}")
    return array


def _chunk_record(zarr, name: str, root: Any, n: int, chunk: int) -> tuple[np.ndarray, list]:
    """The record the writer left, checked against the count: (record, its columns)."""
    chunks = -(-n // chunk)
    try:
        array = root[_RECORD]
        record = np.asarray(array[...])
        written = list(array.attrs["columns"])
    except KeyError:
        raise _bad_store(name, f"it has no {_RECORD} (the chunks cannot be checked)") from None
    except Exception as exc:
        raise _bad_store(name, f"its {_RECORD} cannot be read ({type(exc).__name__}: {exc})"
                         ) from None
    if record.dtype != np.int64 or record.shape != (chunks, 1 + len(written)):
        raise _bad_store(name, f"its {_RECORD} has shape {record.shape}, expected "
                               f"{(chunks, 1 + len(written))} for {n} particles in chunks "
                               f"of {chunk}")
    expected = np.full(chunks, chunk, dtype=np.int64)
    if chunks:
        expected[-1] = n - (chunks - 1) * chunk
    wrong = np.flatnonzero(record[:, 0] != expected)
    if wrong.size:
        k = int(wrong[0])
        raise _bad_store(name, f"chunk {k} was written with {int(record[k, 0])} particles, but "
                               f"{COUNT_KEY}={n} in chunks of {chunk} gives it {int(expected[k])} "
                               "(the count or the arrays were edited)")
    return record, written


def open_store(path: str | os.PathLike) -> "StoredSet":
    """Open a store that :func:`fill_to_store` wrote, as a :class:`StoredSet`.

    Only the metadata and the chunk record are read: every chunk of a
    written column must exist, and is checked against its checksum when it
    is read.

    Raises
    ------
    FormatError
        If ``path`` is not a Zarr v3 group, lacks the completion marker (an
        interrupted or unfinished write), is of an unknown layout or
        metadata version, lacks an attribute, a column or a chunk, or its
        arrays, chunk record, count and uniform values disagree; names the
        path (and the chunk).
    """
    zarr = require("zarr", "open_store")
    da = require("dask.array", "open_store")
    from .io._columns import checked_metadata

    name = os.fspath(path)
    if not os.path.isdir(name):
        raise _bad_store(name, "no such directory")
    try:
        root = zarr.open_group(name, mode="r", zarr_format=3)
        attributes = dict(root.attrs)
    except Exception as exc:  # zarr raises many kinds for a non-store
        raise _bad_store(name, f"not a Zarr v3 group ({type(exc).__name__}: {exc})") from None
    layout = attributes.get(STORE_KEY)
    if layout != STORE_FORMAT:
        why = (f"it has no {STORE_KEY} attribute" if layout is None else
               f"layout {layout!r} (before the chunk record) cannot be checked whole; write "
               "it again" if layout == "ase_sph-zarr-1" else
               f"{STORE_KEY} is {layout!r}, an unknown layout (this ase_sph reads {STORE_FORMAT!r})")
        raise _bad_store(name, why)
    if attributes.get(_COMPLETE) is not True:
        raise _bad_store(name, "no completion marker (the write was interrupted or is "
                               "still running)")
    for key in (FORMAT_KEY, COUNT_KEY, CHUNK_PARTICLES_KEY, COLUMNS_KEY, UNIFORM_KEY,
                PROVENANCE_KEY):
        _attribute(attributes, key, name)
    attributes = checked_metadata(attributes, name)
    if attributes[FORMAT_KEY] != METADATA_VERSION:
        raise _bad_store(name, f"{FORMAT_KEY} is {attributes[FORMAT_KEY]!r}, an unknown "
                               f"metadata version (this ase_sph writes {METADATA_VERSION})")
    n = int(attributes[COUNT_KEY])
    chunk = attributes[CHUNK_PARTICLES_KEY]
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise _bad_store(name, f"{CHUNK_PARTICLES_KEY} is {chunk!r}")
    kinds = decode_json(str(attributes[COLUMNS_KEY]), name)
    uniform_values = decode_json(str(attributes[UNIFORM_KEY]), name)
    record, written = _chunk_record(zarr, name, root, n, chunk)
    unknown = sorted(set(written) - set(kinds))
    if unknown:
        raise _bad_store(name, f"its {_RECORD} names columns {unknown} that it does not list")
    columns = {}
    for column, (dtype, width) in kinds.items():
        shape = (n,) if width == 1 else (n, width)
        array = _open_checked_column(zarr, name, root, column, shape, dtype)
        if tuple(array.chunks) != ((chunk,) if width == 1 else (chunk, width)):
            raise _bad_store(name, f"column {column!r} has chunks {tuple(array.chunks)}, "
                                   f"expected {chunk} particles each")
        if column in written:
            missing = _missing_chunks(array)
            if missing:
                k = missing[0]
                raise _bad_store(name, f"chunk {k} of column {column!r} (particles {k * chunk} "
                                       f"to {min((k + 1) * chunk, n) - 1}) is missing"
                                       + (f", and {len(missing) - 1} more" if len(missing) > 1
                                          else ""))
            source = _CheckedColumn(name, column, array, chunk, record[:, 1 + written.index(column)])
            columns[column] = da.from_array(source, chunks=array.chunks, fancy=False,
                                            name=f"stored-{column}-{secrets.token_hex(8)}")
            continue
        # A fill value stands for the column: no chunk may hold anything else, and a
        # uniform column's fill value is the value of sph_uniform (the one source read).
        if array.nchunks_initialized:
            raise _bad_store(name, f"column {column!r} is a fill value but has "
                                   f"{array.nchunks_initialized} stored chunks")
        if column in uniform_values:
            value, fill = float(uniform_values[column]), array.fill_value
            if np.float64(fill).tobytes() != np.float64(value).tobytes():
                raise _bad_store(name, f"column {column!r}: its fill value {float(fill)!r} is "
                                       f"not its {UNIFORM_KEY} value {value!r}")
        elif np.dtype(dtype).kind == "f":
            raise _bad_store(name, f"column {column!r} is neither written nor in {UNIFORM_KEY}")
        columns[column] = da.from_zarr(array)
    stray = sorted(set(uniform_values) - {c for c in kinds if c not in written})
    if stray:
        raise _bad_store(name, f"{UNIFORM_KEY} names {stray}, which are not fill-value columns")
    provenance = decode_provenance(attributes, name)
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
        The others are read here, each chunk checked as the columns' are.

        Raises
        ------
        FormatError
            If a chunk is lost, altered or corrupt; names the store and the chunk.
        """
        names = tuple(self.columns) if names is None else names
        chunk, n = self.chunk_particles, len(self)
        for start in range(0, n, chunk):
            stop = min(start + chunk, n)
            out = {}
            for name in names:
                value = self.uniform_value(name)
                out[name] = (uniform(value, stop - start) if value is not None
                             else np.asarray(self.columns[name][start:stop]
                                             .compute(scheduler="synchronous")))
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
