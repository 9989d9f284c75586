"""SPH particle sets: named columns, a periodic cell, and how they were made.

Units: any consistent system (SI in the examples): lengths in m, densities
in kg/m^3, masses in kg, volumes in m^3.

The kernel owns its support: every count "within the support" takes a
``kernel=`` (default ``'cubic_spline'``, support ``2 h``) and uses
``kernel.support * h``.
"""

from __future__ import annotations

import importlib
import os
import warnings
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np
from ase import Atoms

from .deferred import ColumnMap, DeferredColumn
from ..errors import ColumnError, InputError, MemoryLimitError
from . import metadata as _metadata
from .provenance import Body, Provenance
from .atoms import atoms_from_columns, columns_from_atoms
from .schema import (COLUMNS, REQUIRED, as_dtype, dtypes, is_uniform, ordered, uniform,
                     validate_column)
from .summary import Summary

if TYPE_CHECKING:
    from ..kernels import Kernel

__all__ = ["ParticleSet", "is_uniform", "uniform"]

def _columns_mapping(columns: Mapping[str, object], copy: bool, check_values: bool) -> ColumnMap:
    missing = [name for name in REQUIRED if name not in columns and name != "volume"]
    if missing:
        raise ColumnError(f"a particle set needs the columns {list(REQUIRED)}; missing {missing}")
    positions = np.asarray(columns["positions"])
    if positions.ndim != 2 or positions.shape[1] != 3:
        raise ColumnError(f"positions must be (n, 3), got shape {positions.shape}")
    n = positions.shape[0]
    checked = {name: _checked_column(name, _stored(columns, name), n, copy, check_values)
               for name in columns}
    if "volume" not in checked:
        # The volume a particle stands for is m / rho unless said otherwise.
        masses, rho = checked["masses"], checked["rho"]
        volume = (uniform(masses[0] / rho[0], n) if is_uniform(masses) and is_uniform(rho)
                  and masses.strides == rho.strides == (0,) else masses / rho)
        checked["volume"] = validate_column("volume", volume, n, copy=False)
    return ColumnMap({name: checked[name] for name in ordered(checked)})


def _stored(columns: Mapping[str, object], name: str) -> object:
    """A column as its mapping holds it: deferred columns of a ColumnMap stay deferred."""
    return columns.stored(name) if isinstance(columns, ColumnMap) else columns[name]


def _checked_column(name: str, value: object, n: int, copy: bool, check_values: bool):
    if isinstance(value, DeferredColumn) and not copy and not check_values:
        # ase_sph's own deferred keys: their dtype and shape are declared.
        spec = COLUMNS[name]
        if value.shape != (n, *spec.shape) or value.dtype != np.dtype(spec.dtype):
            raise ColumnError(f"column {name!r} must be {np.dtype(spec.dtype)} of shape "
                              f"{(n, *spec.shape)}, got {value.dtype} {value.shape}")
        return value
    return validate_column(name, value, n, copy=copy, check_values=check_values)


@dataclass(frozen=True, eq=False)
class ParticleSet:
    """An SPH particle set: named read-only columns, a cell, its provenance.

    Parameters
    ----------
    columns : mapping of str to array_like
        Per-particle arrays (see :mod:`ase_sph.particles.schema`). Required:
        ``positions`` (n, 3) float64 (length), ``masses`` (n,) (mass), ``h``
        (n,) (length), ``rho`` (n,) material density (mass / length**3) and
        ``volume`` (n,) (length**3; default ``masses / rho``). Optional:
        ``type``, ``ids``, ``velocity``, ``internal_energy``, ``normal``,
        ``site``, ``numbers`` (atomic numbers, 0 for ASE's placeholder
        ``X``), ``cell_index`` and columns of the user's own. The arrays
        are copied in, so later changes to the caller's arrays do not change
        the set.
    cell : (3, 3) float64, optional
        Periodic cell of a periodic set (rows are cell vectors); None for a
        finite set.
    provenance : Provenance
        How the set was made (the bodies: net, domain, masses).
    dim : int, optional
        Space dimensions: 3, or 2 for a set in the plane z = 0 (positions
        stay (n, 3) with z = 0; volumes are areas and masses are per unit
        thickness). Default: the dimension of the set's nets, else 3.

    Attributes
    ----------
    columns : mapping of str to ndarray
        Read-only view of the read-only columns. A fill's ``cell_index`` and
        ``site`` are made from the lattice rows it filled when first read
        (:mod:`ase_sph.particles.deferred`), bit for bit what an eager fill writes.
    """

    # array_like in, read-only ndarrays once settled.
    columns: Mapping[str, Any]
    cell: np.ndarray | None = None
    provenance: Provenance = field(default_factory=Provenance)
    # None until settled: the nets' dimension (an int on every settled set).
    dim: int = None  # type: ignore[assignment]
    # The mapping behind ``columns``, deferred columns still deferred.
    _column_map: ColumnMap = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self._settle(copy=True, check_values=True)

    def _settle(self, *, copy: bool, check_values: bool) -> None:
        if not isinstance(self.columns, Mapping):
            raise ColumnError(f"columns must be a mapping of names to arrays, got "
                              f"{type(self.columns).__name__}")
        columns = _columns_mapping(self.columns, copy, check_values)
        object.__setattr__(self, "_column_map", columns)
        object.__setattr__(self, "columns", MappingProxyType(columns))
        if self.cell is not None:
            cell = np.array(self.cell, dtype=np.float64).reshape(3, 3)
            if not np.isfinite(cell).all() or abs(np.linalg.det(cell)) == 0.0:
                raise InputError(f"a periodic cell needs finite vectors and a volume, got {cell.tolist()}")
            cell.flags.writeable = False
            object.__setattr__(self, "cell", cell)
        if not isinstance(self.provenance, Provenance):
            raise InputError(f"provenance must be a Provenance, got {type(self.provenance).__name__}")
        object.__setattr__(self, "dim", _resolve_dim(self.dim, self.provenance))
        if check_values and self.dim == 2:
            _check_planar(self.columns["positions"])

    @property
    def pbc(self) -> tuple[bool, bool, bool]:
        """Periodic directions: none for a finite set; x and y only for a 2D periodic set."""
        periodic = self.cell is not None
        return (periodic, periodic, periodic and self.dim == 3)

    @classmethod
    def _adopt(cls, columns: Mapping[str, Any], *, cell=None,
               provenance: Provenance | None = None, dim: int | None = None) -> "ParticleSet":
        """A set over arrays ase_sph made from checked inputs and hands over.

        No copy and no scan of the values: fill, selection and concat make
        these arrays from columns that were checked already.
        """
        ps = object.__new__(cls)
        object.__setattr__(ps, "columns", columns)
        object.__setattr__(ps, "cell", cell)
        object.__setattr__(ps, "provenance", provenance or Provenance())
        object.__setattr__(ps, "dim", dim)
        ps._settle(copy=False, check_values=False)
        return ps

    def __reduce__(self):
        # The columns are a read-only mapping, which pickle cannot take: the
        # set is rebuilt from its arrays (a uniform column stays one value).
        columns = {name: _packed(array) for name, array in self.columns.items()}
        return _rebuilt, (columns, self.cell, self.provenance, self.dim)

    # --- columns ---------------------------------------------------------

    def __len__(self) -> int:
        return int(self.columns["positions"].shape[0])

    def __getitem__(self, selection: Any) -> "ParticleSet":
        """The particles a boolean mask, a slice or an index array selects, as a set.

        The provenance is kept as it is: it says how the particles were made.
        """
        if isinstance(selection, str):
            raise TypeError(f"select columns with ps.columns[{selection!r}]")
        if isinstance(selection, (int, np.integer)):
            selection = [int(selection)]
        index = np.arange(len(self))[selection]
        columns = {name: _take(array, index) for name, array in self.columns.items()}
        return ParticleSet._adopt(columns, cell=self.cell, provenance=self.provenance,
                                  dim=self.dim)

    def with_columns(self, **columns: object) -> "ParticleSet":
        """A new set with columns added or replaced (validated like any other).

        Raises
        ------
        ColumnError
            For a bad name, shape, dtype or value.
        """
        merged: dict[str, object] = dict(self.columns)
        merged.update(columns)
        return ParticleSet(merged, cell=self.cell, provenance=self.provenance, dim=self.dim)

    def without_columns(self, *names: str) -> "ParticleSet":
        """A new set without the named optional columns."""
        required = [name for name in names if name in REQUIRED]
        if required:
            raise ColumnError(f"cannot drop required columns {required}")
        unknown = [name for name in names if name not in self.columns]
        if unknown:
            raise ColumnError(f"no columns {unknown}; the set has {list(self.columns)}")
        # Deferred columns that are kept stay deferred.
        kept = {k: _stored(self._column_map, k) for k in self.columns if k not in names}
        return ParticleSet._adopt(kept, cell=self.cell, provenance=self.provenance, dim=self.dim)

    @property
    def n(self) -> int:
        """Number of particles."""
        return len(self)

    @property
    def positions(self) -> np.ndarray:
        """(n, 3) float64 positions (length unit)."""
        return self.columns["positions"]

    @property
    def masses(self) -> np.ndarray:
        """(n,) float64 masses (mass unit)."""
        return self.columns["masses"]

    @property
    def h(self) -> np.ndarray:
        """(n,) float64 smoothing lengths (length unit)."""
        return self.columns["h"]

    @property
    def density(self) -> np.ndarray:
        """(n,) float64 material density, the ``rho`` column (mass / length**3)."""
        return self.columns["rho"]

    @property
    def volumes(self) -> np.ndarray:
        """(n,) float64 volumes, the ``volume`` column (length**3)."""
        return self.columns["volume"]

    @property
    def periodic(self) -> bool:
        """True when the set is one cell of a periodic system."""
        return self.cell is not None

    @property
    def total_mass(self) -> float:
        """Sum of the masses (mass unit)."""
        return float(self.masses.sum())

    def support_radius(self, kernel: "str | Kernel" = "cubic_spline") -> np.ndarray:
        """Kernel support radius of each particle, ``kernel.support * h``, (n,) float64."""
        from ..kernels import get_kernel

        return get_kernel(kernel).support * self.h

    # --- provenance, one body at a time ---------------------------------

    def _body(self) -> Body | None:
        return self.provenance.single

    @property
    def lattice(self) -> str:
        """Name of the net that made the set (``'custom'``; ``'atoms'`` without a net)."""
        names = sorted({b.net.name if b.net else "atoms" for b in self.provenance.bodies})
        return "+".join(names) if names else "atoms"

    @property
    def spacing(self) -> float:
        """Nearest-neighbour distance of the net (length unit); nan if unknown or mixed."""
        found = {b.net.spacing if b.net is not None else b.spacing for b in self.provenance.bodies}
        spacings = [s for s in found if s is not None]
        return float(spacings[0]) if len(spacings) == 1 else float("nan")

    @property
    def domain(self) -> object | None:
        """The domain object of a one-body set, where known."""
        body = self._body()
        return None if body is None else body.domain

    def _scalar(self, name: str) -> Any:
        body = self._body()
        return None if body is None else getattr(body, name)

    @property
    def domain_volume(self) -> float | None:
        """Exact volume V of the domain (length**3), where known."""
        return self._scalar("domain_volume")

    @property
    def nominal_mass(self) -> float | None:
        """``rho * V_p`` (mass unit) of a one-body set made from a net."""
        return self._scalar("nominal_mass")

    @property
    def consistent_mass(self) -> float | None:
        """``rho * V / n`` (mass unit) of a one-body set."""
        return self._scalar("consistent_mass")

    @property
    def mass_rule(self) -> str:
        """``'consistent'``, ``'nominal'`` or ``'given'``."""
        rules = {b.mass_rule for b in self.provenance.bodies}
        return rules.pop() if len(rules) == 1 else ("given" if not rules else "mixed")

    @property
    def relative_mass_difference(self) -> float | None:
        """``consistent_mass / nominal_mass - 1``, where both are known."""
        if self.nominal_mass is None or self.consistent_mass is None:
            return None
        return self.consistent_mass / self.nominal_mass - 1.0

    def net(self) -> Atoms | None:
        """The net that made a one-body set, as a periodic ``Atoms``, if known."""
        body = self._body()
        return None if body is None or body.net is None else body.net.to_atoms()

    def summary(self, *, kernel: "str | Kernel" = "cubic_spline") -> Summary:
        """Headline numbers, with the net's neighbour counts within ``kernel.support * h``."""
        from ..kernels import get_kernel
        from ..lattice.shells import neighbour_shells

        kern = get_kernel(kernel)
        net = self.net()
        support = inclusive = strict = None
        note = ""
        if net is not None and len(self) and is_uniform(self.h):
            support = float(kern.support * self.h[0])
            try:
                table = neighbour_shells(net, r_max=support)
            except MemoryLimitError as exc:
                # A summary still reads well for an h far above the spacing.
                note = f"not counted: {exc}"
            else:
                if table.uniform:
                    inclusive = table.count_within_radius(support)
                    strict = table.count_within_radius(support, inclusive=False)
        body = self._body()
        net_value = None if body is None else body.net
        return Summary(
            n=len(self),
            lattice=self.lattice,
            spacing=self.spacing,
            domain=(body.domain_text if body is not None else
                    f"{len(self.provenance.bodies)} bodies" if self.provenance.bodies
                    else "unknown"),
            domain_volume=self.domain_volume,
            density=float(self.density[0]) if is_uniform(self.density) else None,
            mass_rule=self.mass_rule,
            nominal_mass=self.nominal_mass,
            consistent_mass=self.consistent_mass,
            relative_mass_difference=self.relative_mass_difference,
            total_mass=self.total_mass,
            h_min=float(self.h.min()) if len(self) else float("nan"),
            h_max=float(self.h.max()) if len(self) else float("nan"),
            kernel=kern.name,
            kernel_support=kern.support,
            support_radius=support,
            net_neighbours_inclusive=inclusive,
            net_neighbours_strict=strict,
            net_note="" if net_value is None else net_value.note,
            neighbour_note=note,
            bodies=self._body_counts(),
            dim=self.dim,
        )

    def body_table(self) -> list[dict[str, Any]]:
        """One row per body: name, type, count, density, mass rule, both masses, total mass.

        A body's particles are those whose ``type`` is the body's type (all
        particles when the set has no type column).
        """
        types = self.columns.get("type")
        rows = []
        for body in self.provenance.bodies:
            mask = slice(None) if types is None else np.asarray(types) == body.type
            masses = np.asarray(self.masses)[mask]
            rows.append({
                "name": body.name, "type": body.type, "count": int(masses.size),
                "density": body.density, "mass_rule": body.mass_rule,
                "nominal_mass": body.nominal_mass, "consistent_mass": body.consistent_mass,
                "total_mass": float(masses.sum()),
            })
        return rows

    def _body_counts(self) -> tuple[tuple[str, int, int, str, float], ...]:
        return tuple((row["name"], row["type"], row["count"], row["mass_rule"], row["total_mass"])
                     for row in self.body_table())

    def __repr__(self) -> str:
        extra = [c for c in self.columns if c not in REQUIRED]
        return (
            f"ParticleSet(n={len(self)}, lattice={self.lattice!r}, spacing={self.spacing:.6g}, "
            f"mass_rule={self.mass_rule!r}, periodic={self.periodic}"
            + (f", columns+={extra}" if extra else "") + ")"
        )

    # --- metadata for files ---------------------------------------------

    def metadata(self) -> dict[str, Any]:
        """The set's metadata as ``sph_*`` keys holding numbers and JSON strings.

        ``sph_provenance`` (the bodies), ``sph_columns`` (dtype and width of
        every column), ``sph_uniform`` (the full-precision value of every
        uniform float column, for formats that round), ``sph_cell`` (the
        periodic cell, flat), ``sph_dim`` and ``sph_format`` (the layout's
        version); see :mod:`ase_sph.particles.metadata`.
        """
        return _metadata.encode(self.columns, self.provenance, self.cell, self.dim)

    @classmethod
    def from_metadata(cls, columns: Mapping[str, np.ndarray], metadata: Mapping[str, Any],
                      *, path: str = "metadata") -> "ParticleSet":
        """Build a set from a file's columns and the metadata :meth:`metadata` wrote.

        The columns are taken as they are: no value is replaced by the
        metadata (see :func:`ase_sph.particles.metadata.restore_uniform` for
        the one format that needs it). Column dtypes are restored from
        ``sph_columns``; files written before it (format 1) are read too.

        Raises
        ------
        FormatError
            If the metadata is malformed; names ``path``.
        ColumnError
            If a column is bad.
        """
        info = dict(metadata)
        kinds = _metadata.decode_kinds(info, path)
        typed = {}
        for name, array in columns.items():
            dtype = kinds.get(name, [None])[0]
            array = np.asarray(array)
            typed[name] = array if dtype is None else as_dtype(name, array, np.dtype(dtype))
        return cls(
            typed,
            cell=_metadata.decode_cell(info),
            provenance=_metadata.decode_provenance(info, path),
            dim=_metadata.decode_dim(info, path),  # type: ignore[arg-type]  # None: from the nets
        )

    # --- the ASE adapter and I/O facades ---------------------------------

    def to_atoms(self) -> Atoms:
        """Return an ``ase.Atoms`` holding the set; see :mod:`ase_sph.particles.atoms`."""
        return atoms_from_columns(self.columns, pbc=self.pbc,
                                  cell=self.cell if self.periodic else None,
                                  metadata=self.metadata())

    @classmethod
    def from_atoms(cls, atoms: Atoms, *, rounded_by: str | None = None) -> "ParticleSet":
        """Read a set from an ``Atoms`` made by :meth:`to_atoms`; see :mod:`ase_sph.particles.atoms`.

        ``rounded_by`` names the ``%`` format a file printed the columns
        with, for :func:`~ase_sph.particles.atoms.restore_uniform`.
        """
        columns, metadata = columns_from_atoms(atoms, rounded_by=rounded_by)
        return cls.from_metadata(columns, metadata, path="Atoms.info")

    def write(self, path: str | os.PathLike, *, format: str | None = None,
              force: bool = False, **options) -> list:
        """Write the set atomically; see :func:`ase_sph.io.write`."""
        return _formats().write(path, self, format=format, force=force, **options)

    @classmethod
    def read(cls, path: str | os.PathLike, *, format: str | None = None) -> "ParticleSet":
        """Read a set; see :func:`ase_sph.io.read`."""
        return _formats().read(path, format=format)

    @classmethod
    def from_columns(cls, *, positions, masses, h, density, volumes=None,
                     metadata: dict | None = None) -> "ParticleSet":
        """Deprecated: use ``ParticleSet({...})`` or :meth:`from_metadata`."""
        warnings.warn(
            "ParticleSet.from_columns is deprecated; use ParticleSet({'positions': ..., "
            "'masses': ..., 'h': ..., 'rho': ..., 'volume': ...}) or ParticleSet.from_metadata",
            DeprecationWarning, stacklevel=2,
        )
        columns = {"positions": positions, "masses": masses, "h": h, "rho": density}
        if volumes is not None:
            columns["volume"] = volumes
        return cls.from_metadata(columns, metadata or {})


#: The floor that reads and writes files, named by string as ASE's ``ioformats``
#: table names its format modules: the formats build on the sets, so an import
#: statement here (even in a method) would be an import cycle.
_FORMATS_PACKAGE = "ase_sph.io"


def _formats() -> Any:
    """:mod:`ase_sph.io`, loaded on the first ``write`` or ``read`` of a set."""
    return importlib.import_module(_FORMATS_PACKAGE)


def _packed(array: np.ndarray) -> object:
    if array.ndim and array.strides[0] == 0:
        return ("uniform", np.array(array[:1]), array.shape)
    return array


def _rebuilt(columns: Mapping[str, object], cell, provenance: Provenance, dim: int) -> ParticleSet:
    """A pickled set, rebuilt (see ``ParticleSet.__reduce__``)."""
    unpacked: dict[str, np.ndarray] = {}
    for name, value in columns.items():
        if isinstance(value, tuple):
            _, first, shape = value
            array = np.broadcast_to(first[0], shape)
        else:
            array = np.asarray(value)
            array.flags.writeable = False
        unpacked[name] = array
    return ParticleSet._adopt(unpacked, cell=cell, provenance=provenance, dim=dim)


def _take(array: np.ndarray, index: np.ndarray) -> np.ndarray:
    if array.ndim and array.strides[0] == 0:
        # A uniform column stays one value, whatever the selection.
        return np.broadcast_to(array[:1], (index.size, *array.shape[1:]))
    return array[index]


def _resolve_dim(dim: object, provenance: Provenance) -> int:
    """The set's dimension: as given, else its nets', else 3; given and nets' must agree."""
    nets = provenance.net_dims
    if dim is None:
        if len(nets) > 1:
            raise InputError(f"a set's bodies have nets of different dimensions {sorted(nets)}")
        return next(iter(nets), 3)
    if dim not in (2, 3) or isinstance(dim, bool):
        raise InputError(f"dim must be 2 or 3, got {dim!r}")
    if nets and nets != {dim}:
        raise InputError(f"dim={dim!r} disagrees with the set's nets (dim {sorted(nets)})")
    return int(dim)  # type: ignore[call-overload]


def _check_planar(positions: np.ndarray) -> None:
    """Refuse a two-dimensional set whose particles leave the plane z = 0."""
    if positions.shape[0] and np.abs(positions[:, 2]).max() > 0.0:
        worst = int(np.argmax(np.abs(positions[:, 2])))
        raise InputError(
            f"a two-dimensional set lies in the plane z = 0, but particle {worst} has "
            f"z = {positions[worst, 2]!r}"
        )


