"""Point groups of finite particle sets, and of the domains they fill.

A set cut from a net keeps, about its centre, those operations of the net's
point group that map every particle onto a particle of the same mass and
type. :func:`point_group` finds them by trying every operation on the
positions; :func:`expected_point_group` gives the operations that the
domain alone allows, so that the two can be compared.

Operations are orthogonal (3, 3) matrices acting on Cartesian column
vectors about a centre ``c``: ``x' = c + R (x - c)``. Lengths are in the
set's unit. Symbols are Hermann-Mauguin point-group symbols (``'m-3m'``,
``'4/mmm'``, ``'-6m2'``), identified by spglib from the operations kept.

Besides :mod:`ase_sph.lattice.symmetry` (whose dataset it reuses), this is the one
module that calls spglib: for the table of a space group's rotations and to
name a point group.
"""

from __future__ import annotations

import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import spglib
from ase import Atoms
from scipy.spatial import cKDTree

from ..domains import AxisBoxDomain, CentredDomain, DescribedDomain, validate_domain
from ..errors import InputError, SymmetryError, validate_positive, validate_positive_int
from ..errors import validate_tol
from ..lattice.nets import as_atoms
from ..particles import ParticleSet, is_uniform
from ..particles.provenance import Net
from ..lattice.symmetry import _dataset
from ..lattice.symmetry import spglib_errors as _spglib_errors

__all__ = ["PointGroupReport", "expected_point_group", "point_group"]

#: Default tolerance of a particle's image, relative to the net's spacing.
DEFAULT_TOL = 1e-6
#: Masses agree when they differ by at most this, relative.
MASS_RTOL = 1e-12
#: Relative tolerance of the exact shape tests (sphere, cylinder, box).
SHAPE_RTOL = 1e-9
#: Sample points of the test of a domain that only offers ``contains``.
DEFAULT_SAMPLES = 20_000

# Grid cells of the matcher: a cell's diagonal stays below the spacing, so
# that two particles a spacing apart never share one.
_CELL = 0.99 / math.sqrt(3.0)
# Offset of the grid, in cells, so that lattice planes do not lie on cell faces.
_GRID_SHIFT = np.array([math.sqrt(2.0) - 1.0, math.sqrt(3.0) - 1.0, math.sqrt(5.0) - 2.0])
# The grid is used up to this many cells (4 bytes each) per particle: a ball
# of fcc takes about 7, a box about 4.
_MAX_CELLS_PER_PARTICLE = 16
# Operations tested at once, each over chunks of this many particles (so
# that the temporaries stay a few tens of MB whatever the set's size).
_THREADS = min(4, os.cpu_count() or 1)
_CHUNK = 1 << 19


# --- the report ---------------------------------------------------------------


def _readonly(array: np.ndarray, dtype: Any = np.float64) -> np.ndarray:
    array = np.array(array, dtype=dtype)
    array.flags.writeable = False
    return array


@dataclass(frozen=True, eq=False)
class PointGroupReport:
    """The point group a particle set (or a domain) keeps about a centre.

    Attributes
    ----------
    symbol : str
        Hermann-Mauguin symbol of the group kept, e.g. ``'m-3m'``. The
        orientation-dependent pairs ``-42m``/``-4m2`` and ``-62m``/``-6m2``
        are spelled relative to the net's conventional cell, as the
        International Tables spell site symmetries.
    order : int
        Number of operations kept.
    operations : (k, 3, 3) float64
        The operations kept (Cartesian, orthogonal), identity included.
    labels : tuple of str
        Each kept operation in words: its kind (``'1'``, ``'-1'``, ``'2'``,
        ``'m'``, ``'3+'``, ``'-4-'``, ...) and its axis (for ``m``, the
        mirror's normal) in the net's conventional cell, e.g. ``'4+ [0 0 1]'``.
    lost_operations : (m, 3, 3) float64
        The operations of the net's point group that are not kept.
    lost_labels : tuple of str
        Each lost operation in words.
    failures : (m,) int64 or None
        For each lost operation, how many particles fail to map onto a
        particle of the same mass and type; None for an expected group
        (:func:`expected_point_group`), which tests no particles.
    center : (3,) float64
        The point the operations act about (length unit).
    net_symbol : str
        Point group of the net itself, whose operations were tried.
    method : str
        How the operations were tested: ``'particles'``, or for an expected
        group ``'sphere'``, ``'cylinder'``, ``'box'`` or ``'sampled'``.
    n : int or None
        Particles tested (None for an expected group).
    tol : float
        Tolerance used: of the particles' images relative to the spacing,
        or of the shape tests relative to the domain's size.
    plane_symbol : str or None
        For a two-dimensional set (or net), the point group of the plane:
        the operations kept that leave z unchanged (``'6mm'`` for a
        hexagonal disc, whose group in space, ``'6/mmm'``, adds the mirror
        of the plane); None in three dimensions.
    """

    symbol: str
    order: int
    operations: np.ndarray
    labels: tuple[str, ...]
    lost_operations: np.ndarray
    lost_labels: tuple[str, ...]
    failures: np.ndarray | None
    center: np.ndarray
    net_symbol: str
    method: str
    n: int | None
    tol: float
    plane_symbol: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "operations", _readonly(self.operations).reshape(-1, 3, 3))
        object.__setattr__(self, "lost_operations",
                           _readonly(self.lost_operations).reshape(-1, 3, 3))
        object.__setattr__(self, "center", _readonly(self.center).reshape(3))
        if self.failures is not None:
            object.__setattr__(self, "failures", _readonly(self.failures, np.int64))

    @property
    def net_order(self) -> int:
        """Number of operations of the net's point group (kept and lost)."""
        return self.order + len(self.lost_labels)

    def __repr__(self) -> str:
        what = "domain" if self.n is None else f"n={self.n}"
        return (f"PointGroupReport({self.symbol!r}, order={self.order}, of the net's "
                f"{self.net_symbol!r} ({self.net_order}), {what}, "
                f"center={self.center.tolist()}, method={self.method!r})")

    def __str__(self) -> str:
        subject = ("the domain" if self.n is None
                   else f"{self.n} particles")
        lines = [
            f"point group {self.symbol} (order {self.order}) of {subject} about "
            f"{_format_point(self.center)}, within the net's {self.net_symbol} "
            f"(order {self.net_order}); {self.method}, tol {self.tol:g}"
        ]
        if self.plane_symbol is not None:
            lines[0] += f"; in the plane: {self.plane_symbol}"
        if self.lost_labels:
            if self.failures is None:
                lost = ", ".join(self.lost_labels)
            else:
                lost = ", ".join(f"{label} ({count})"
                                 for label, count in zip(self.lost_labels, self.failures))
            lines.append(f"lost {len(self.lost_labels)}"
                         + (": " if self.failures is None
                            else " (particles that fail to map): ") + lost)
        return "\n".join(lines)

    def as_dict(self) -> dict[str, Any]:
        """Return the report as plain Python types, ready for JSON."""
        failures = (None if self.failures is None else self.failures.tolist())
        return {
            "symbol": self.symbol,
            "order": self.order,
            "net_symbol": self.net_symbol,
            "net_order": self.net_order,
            "plane_symbol": self.plane_symbol,
            "center": self.center.tolist(),
            "method": self.method,
            "n": self.n,
            "tol": self.tol,
            "kept": [{"label": label, "matrix": matrix.tolist()}
                     for label, matrix in zip(self.labels, self.operations)],
            "lost": [{"label": label, "matrix": matrix.tolist(),
                      "failures": None if failures is None else failures[k]}
                     for k, (label, matrix) in enumerate(zip(self.lost_labels,
                                                             self.lost_operations))],
        }


def _format_point(point: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:.6g}" for x in point) + "]"


# --- spglib ------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _NetGroup:
    """The point group of a net: its operations in two bases."""

    integer: np.ndarray    #: (g, 3, 3) intc, in the conventional basis
    cartesian: np.ndarray  #: (g, 3, 3) float64, orthogonal
    basis: np.ndarray      #: (3, 3) conventional basis vectors as columns (length unit)
    labels: tuple[str, ...]
    symbol: str


# Layers of a plane stacked this many spacings apart: a ratio no in-plane
# distance of a named net shares, so that the stack gains no symmetry the
# plane lacks (a square net stacked at its own side would be cubic).
_STACKING = math.pi


def _solid(net: Atoms) -> Atoms:
    """A two-dimensional net as a stack of its planes (a solid net unchanged).

    spglib's tables list the rotations of space groups; a plane's point
    group, with the mirror of the plane, is that of the stack.
    """
    if net.pbc.all():
        return net
    from ..lattice.nets import nearest_neighbour_distance

    stack = net.copy()
    cell = np.array(stack.cell[:], dtype=np.float64)
    cell[2] = [0.0, 0.0, _STACKING * nearest_neighbour_distance(net)]
    stack.set_cell(cell, scale_atoms=False)
    stack.pbc = True
    return stack


def _orthogonal(matrices: np.ndarray) -> np.ndarray:
    """The nearest orthogonal matrices (polar decomposition), (g, 3, 3)."""
    u, _, vt = np.linalg.svd(matrices)
    return u @ vt


def _net_group(net: Atoms, symprec: float) -> _NetGroup:
    """The point group of a net, from spglib's tables of its space group.

    ``spglib.get_symmetry`` gives only those rotations that are integer
    matrices in the cell as given (8 of hcp's 24 in its orthorhombic cell),
    so the rotations come from the table of the space group in its
    conventional setting and are taken to Cartesian coordinates through
    spglib's transformation ``(a_s b_s c_s) = (a b c) P^-1`` of the cell as
    given (no idealising rotation): ``R = A_s W A_s^-1``.
    """
    data = _dataset(net, symprec)
    with _spglib_errors("the operations of the space group"):
        table = spglib.get_symmetry_from_database(int(data.hall_number))
    if table is None:
        raise SymmetryError(f"spglib has no table for Hall number {data.hall_number}")
    rotations = np.asarray(table["rotations"], dtype=np.intc).reshape(-1, 9)
    integer = np.unique(rotations, axis=0).reshape(-1, 3, 3).astype(np.intc)
    cell = np.asarray(net.cell[:], dtype=np.float64)
    basis = cell.T @ np.linalg.inv(np.asarray(data.transformation_matrix, dtype=np.float64))
    cartesian = _orthogonal(basis @ integer @ np.linalg.inv(basis))
    labels = [_label(r, basis) for r in cartesian]
    # Identity first, then by kind (-1, 2, m, 3, -3, ...) and axis.
    order = sorted(range(len(labels)), key=lambda k: (_kind(cartesian[k])[1],
                                                      -_kind(cartesian[k])[0], labels[k]))
    return _NetGroup(integer=integer[order], cartesian=cartesian[order], basis=basis,
                     labels=tuple(labels[k] for k in order),
                     symbol=str(data.pointgroup).strip())


def _spglib_symbol(integer: np.ndarray) -> str:
    with _spglib_errors("the point group"):
        found = spglib.get_pointgroup(np.ascontiguousarray(integer, dtype=np.intc))
    if found is None or not str(found[0]).strip():
        raise SymmetryError(f"spglib cannot name the point group of {len(integer)} operations")
    return str(found[0]).strip()


# --- operations in words ----------------------------------------------------------

# Trace of the proper part -> rotation order.
_ORDER_OF_TRACE = {3: 1, -1: 2, 0: 3, 1: 4, 2: 6}


def _kind(rotation: np.ndarray) -> tuple[int, int]:
    """(det, order of the proper part) of an orthogonal matrix."""
    det = 1 if np.linalg.det(rotation) > 0 else -1
    return det, _ORDER_OF_TRACE[int(round(float(np.trace(det * rotation))))]


def _axis(rotation: np.ndarray) -> np.ndarray:
    """Unit axis of the proper part of a rotation of order > 1."""
    det, _ = _kind(rotation)
    values, vectors = np.linalg.eig(det * rotation)
    axis = np.real(vectors[:, int(np.argmin(np.abs(values - 1.0)))])
    return axis / np.linalg.norm(axis)


def _direction(axis: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """Lattice direction [u v w] along a Cartesian axis, smallest integers where it is one."""
    u = np.linalg.solve(basis, axis)
    u = u / np.abs(u).max()
    for multiple in range(1, 13):
        scaled = u * multiple
        if np.allclose(scaled, np.round(scaled), atol=1e-6):
            u = np.round(scaled)
            break
    first = u[np.flatnonzero(np.abs(u) > 1e-9)[0]]
    return u if first > 0 else -u


def _label(rotation: np.ndarray, basis: np.ndarray) -> str:
    det, order = _kind(rotation)
    if order == 1:
        return "1" if det > 0 else "-1"
    direction = _direction(_axis(rotation), basis)
    words = " ".join(f"{int(x)}" if float(x).is_integer() else f"{x:.3f}" for x in direction)
    if order == 2:
        name = "2" if det > 0 else "m"
    else:
        # Sense of the proper part about the axis as written.
        proper = det * rotation
        turn = np.array([proper[2, 1] - proper[1, 2], proper[0, 2] - proper[2, 0],
                         proper[1, 0] - proper[0, 1]])
        sense = "+" if float(turn @ (basis @ direction)) > 0 else "-"
        name = ("" if det > 0 else "-") + f"{order}{sense}"
    return f"{name} [{words}]"


def _symbol(integer: np.ndarray, cartesian: np.ndarray, basis: np.ndarray) -> str:
    """Hermann-Mauguin symbol of a group of operations (spglib's, oriented where it matters)."""
    symbol = _spglib_symbol(integer)
    if symbol not in ("-42m", "-62m"):
        return symbol
    kinds = [_kind(r) for r in cartesian]
    principal = next(_axis(r) for r, (det, order) in zip(cartesian, kinds)
                     if det < 0 and order in (4, 6))
    cells = basis / np.linalg.norm(basis, axis=0)
    for rotation, (det, order) in zip(cartesian, kinds):
        if det > 0 and order == 2:
            axis = _axis(rotation)
            if abs(axis @ principal) < 1e-6 and np.isclose(np.abs(axis @ cells), 1.0).any():
                return symbol  # two-fold axes along the conventional cell's edges
    return symbol[:2] + "m2"


def _report(group: _NetGroup, kept: np.ndarray, failures: np.ndarray | None, *,
            center: np.ndarray, method: str, n: int | None, tol: float,
            plane: bool = False) -> PointGroupReport:
    _check_closed(group.integer[kept], tol)
    lost = ~kept
    plane_symbol = None
    if plane:
        # The plane's own group: the operations kept that leave z alone.
        in_plane = kept & (group.cartesian[:, 2, 2] > 0.5)
        plane_symbol = _spglib_symbol(group.integer[in_plane])
    return PointGroupReport(
        symbol=_symbol(group.integer[kept], group.cartesian[kept], group.basis),
        order=int(kept.sum()),
        operations=group.cartesian[kept],
        labels=tuple(label for label, k in zip(group.labels, kept) if k),
        lost_operations=group.cartesian[lost],
        lost_labels=tuple(label for label, k in zip(group.labels, lost) if k),
        failures=None if failures is None else failures[lost],
        center=center, net_symbol=group.symbol, method=method, n=n, tol=tol,
        plane_symbol=plane_symbol,
    )


def _check_closed(integer: np.ndarray, tol: float) -> None:
    """Refuse a set of operations that is not a group (a tolerance that is too loose)."""
    keys = {m.tobytes() for m in integer}
    products = np.einsum("aij,bjk->abik", integer, integer).astype(np.intc)
    if not all(m.tobytes() in keys for m in products.reshape(-1, 3, 3)):
        raise SymmetryError(
            f"the operations kept at tol={tol:g} do not form a group; particles lie closer "
            "than the tolerance to each other's images: use a smaller tol"
        )


# --- matching a set onto itself -----------------------------------------------------


class _TreeMatcher:
    """The particle nearest each image, by one cKDTree query per operation."""

    def __init__(self, points: np.ndarray, eps: float) -> None:
        self.tree = cKDTree(points.T, balanced_tree=False, compact_nodes=False)
        self.eps = eps

    def partners(self, images: np.ndarray) -> np.ndarray:
        """Index of the particle within ``eps`` of each (3, n) image, -1 where none, (n,)."""
        distance, index = self.tree.query(images.T, distance_upper_bound=2.0 * self.eps,
                                          workers=-1)
        return np.where(distance <= self.eps, index, -1)


class _NoGrid(Exception):
    """The set does not suit the grid matcher (sparse, or particles too close)."""


class _GridMatcher:
    """The particle within ``eps`` of each image, by a grid of cells each holding one.

    Cells of side ``_CELL * spacing`` are indexed by a dense (flat) array, so
    that a lookup is a gather; an image that misses but lies within ``eps``
    of a cell face, whose partner may sit in the next cell, is looked up in
    a cKDTree instead (a few per million). Raises _NoGrid for a set that is
    sparse in its bounding box, or that has two particles in one cell.
    """

    def __init__(self, points: np.ndarray, eps: float, spacing: float) -> None:
        n = points.shape[1]
        self.points, self.eps = points, eps
        size = _CELL * spacing
        self.inverse_size, self.margin = 1.0 / size, eps / size
        self.shift = _GRID_SHIFT[:, None]
        keys = np.floor(points * self.inverse_size + self.shift).astype(np.int64)
        # One empty cell around the particles' cells: an image beyond them
        # is clipped into an empty cell.
        self.lo = keys.min(axis=1) - 1
        self.dims = keys.max(axis=1) - self.lo + 2
        if float(np.prod(self.dims.astype(np.float64))) > _MAX_CELLS_PER_PARTICLE * n + 4096:
            raise _NoGrid("sparse")
        index_type = np.int32 if n < 2**31 - 1 else np.int64
        self.grid = np.full(int(np.prod(self.dims)), -1, dtype=index_type)
        flat = self._flat(keys - self.lo[:, None])
        order = np.arange(n, dtype=index_type)
        self.grid[flat] = order
        if not np.array_equal(self.grid[flat], order):
            raise _NoGrid("two particles in one cell")
        self._tree: _TreeMatcher | None = None
        self._lock = threading.Lock()
        self.injective = self._far_apart()

    def _flat(self, keys: np.ndarray) -> np.ndarray:
        return (keys[0] * self.dims[1] + keys[1]) * self.dims[2] + keys[2]

    def _far_apart(self) -> bool:
        """True when no two particles lie within 2 eps (then matches are one-to-one).

        Two particles in different cells that close both lie within 2 eps
        of a cell face: only those few are compared.
        """
        scaled = self.points * self.inverse_size + self.shift
        fraction = scaled - np.floor(scaled)
        margin = 2.0 * self.margin
        near = np.flatnonzero(((fraction < margin) | (fraction > 1.0 - margin)).any(axis=0))
        if near.size < 2:
            return True
        return not cKDTree(self.points[:, near].T).query_pairs(2.0 * self.eps)

    def partners(self, images: np.ndarray) -> np.ndarray:
        """Index of the particle within ``eps`` of each (3, n) image, -1 where none, (n,)."""
        scaled = images * self.inverse_size
        scaled += self.shift
        floored = np.floor(scaled)
        keys = floored.astype(np.int64)
        keys -= self.lo[:, None]
        np.clip(keys, 0, (self.dims - 1)[:, None], out=keys)
        found = self.grid[self._flat(keys)]
        candidate = np.maximum(found, 0)
        gap = np.zeros(images.shape[1])
        for k in range(3):
            step = images[k] - np.take(self.points[k], candidate)
            gap += step * step
        miss = (found < 0) | (gap > self.eps * self.eps)
        if not miss.any():
            return found
        found[miss] = -1
        # Where in its cell each image lies, 0..1: within margin of 0 or 1 is in doubt.
        scaled -= floored
        scaled -= 0.5
        np.abs(scaled, out=scaled)
        miss &= (scaled > 0.5 - self.margin).any(axis=0)
        doubtful = np.flatnonzero(miss)
        if doubtful.size:
            found[doubtful] = self._fallback().partners(images[:, doubtful])
        return found

    def _fallback(self) -> _TreeMatcher:
        with self._lock:
            if self._tree is None:
                self._tree = _TreeMatcher(self.points, self.eps)
            return self._tree


def _matcher(points: np.ndarray, eps: float, spacing: float) -> _GridMatcher | _TreeMatcher:
    try:
        return _GridMatcher(points, eps, spacing)
    except _NoGrid:
        return _TreeMatcher(points, eps)


def _same_kind(ps: ParticleSet) -> Callable[[np.ndarray, np.ndarray], np.ndarray] | None:
    """A test that particles i and j have equal mass and type; None when all do."""
    masses = np.asarray(ps.masses)
    types = ps.columns.get("type")
    check_masses = not is_uniform(masses)
    check_types = types is not None and not is_uniform(types)
    if not (check_masses or check_types):
        return None

    def same(i: np.ndarray, j: np.ndarray) -> np.ndarray:
        ok = np.ones(i.size, dtype=bool)
        if check_masses:
            mi, mj = masses[i], masses[j]
            ok &= np.abs(mi - mj) <= MASS_RTOL * np.maximum(np.abs(mi), np.abs(mj))
        if check_types:
            assert types is not None
            ok &= types[i] == types[j]
        return ok

    return same


def _failures(group: _NetGroup, points: np.ndarray, matcher: _GridMatcher | _TreeMatcher,
              same: Callable[[np.ndarray, np.ndarray], np.ndarray] | None) -> np.ndarray:
    """Particles that fail to map, for each operation of the net's group, (g,) int64.

    An operation and its inverse fail on as many particles when matches are
    one-to-one (particle i goes onto j under R exactly when j goes onto i
    under R^-1), so each such pair is tested once; the identity is not
    tested. Operations are tested in threads (numpy and cKDTree release the
    GIL), each in chunks of ``_CHUNK`` particles.
    """
    keys = {w.tobytes(): k for k, w in enumerate(group.integer)}
    inverse = [keys[np.round(np.linalg.inv(w)).astype(np.intc).tobytes()] for w in group.integer]
    identity = keys[np.eye(3, dtype=np.intc).tobytes()]
    share = isinstance(matcher, _GridMatcher) and matcher.injective
    tested = [k for k in range(len(inverse))
              if k != identity and (not share or k <= inverse[k])]

    n = points.shape[1]

    def count(k: int) -> int:
        matched = 0
        for start in range(0, n, _CHUNK):
            partner = matcher.partners(group.cartesian[k] @ points[:, start:start + _CHUNK])
            sources = np.flatnonzero(partner >= 0)
            if same is None:
                matched += sources.size
            else:
                matched += int(np.count_nonzero(same(sources + start, partner[sources])))
        return n - matched

    failures = np.zeros(len(inverse), dtype=np.int64)  # the identity fails nowhere
    with ThreadPoolExecutor(max_workers=min(_THREADS, max(1, len(tested)))) as pool:
        for k, value in zip(tested, pool.map(count, tested)):
            failures[k] = value
            if share:
                failures[inverse[k]] = value
    return failures


# --- what a set carries --------------------------------------------------------------


def _set_net(ps: ParticleSet) -> Net:
    """The one net every body of the set was made from."""
    nets = [body.net for body in ps.provenance.bodies]
    if not nets or any(net is None for net in nets):
        raise InputError(
            "the set carries no net (a cluster, or a set whose provenance is unknown): its "
            "candidate operations would be those of O(3); point_group needs a set filled "
            "from a net"
        )
    first = nets[0]
    assert first is not None
    for other in nets[1:]:
        assert other is not None
        if not (np.allclose(other.cell, first.cell) and other.basis.shape == first.basis.shape
                and np.allclose(other.basis, first.basis)):
            raise InputError(
                f"the set's bodies were made from different nets ({first!r}, {other!r}); "
                "point_group needs one net"
            )
    return first


def _validate_center(center: object) -> np.ndarray:
    if isinstance(center, (bool, np.bool_)):
        raise InputError(f"center must be three finite numbers, got {center!r}")
    try:
        array = np.array(center, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"center must be three finite numbers, got {center!r}") from None
    if array.shape != (3,) or not np.isfinite(array).all():
        raise InputError(f"center must be three finite numbers, got {center!r}")
    return array


def _domain_center(domain: object) -> np.ndarray | None:
    """The centre of a CentredDomain, or of an AxisBoxDomain's box; else None."""
    if isinstance(domain, CentredDomain):
        return _validate_center(domain.center)
    if isinstance(domain, AxisBoxDomain):
        lo, hi = domain.axis_box()
        return 0.5 * (_validate_center(lo) + _validate_center(hi))
    return None


def _default_center(ps: ParticleSet) -> np.ndarray:
    center = _domain_center(ps.domain)
    if center is not None:
        return center
    positions, masses = np.asarray(ps.positions), np.asarray(ps.masses)
    if is_uniform(masses):
        return positions.mean(axis=0)
    return (masses @ positions) / masses.sum()


# --- the two public functions ----------------------------------------------------------


def point_group(
    ps: ParticleSet,
    *,
    center: object = None,
    tol: float = DEFAULT_TOL,
    symprec: float = 1e-5,
) -> PointGroupReport:
    """Find the point group a finite particle set keeps about a centre.

    Each operation ``R`` of the net's own point group (from spglib's tables
    of the net's space group) is tried on the positions: it is kept when
    every particle's image ``c + R (x - c)`` lies within ``tol * spacing``
    of a particle of equal mass (to ``MASS_RTOL``) and equal ``type`` (where
    the set has a type column). The images are looked up in a grid of cells
    holding one particle each (a cKDTree for the few images near a cell
    face, and for sets that do not suit a grid); one vectorised lookup per
    operation, the identity and one of each operation-inverse pair skipped.

    Parameters
    ----------
    ps : ParticleSet
        A finite set made from a net (by :func:`ase_sph.fill`, or read from
        a file that records its net); several bodies must share one net.
    center : (3,) float, optional
        Centre of the operations (length unit). Default: the domain's centre
        where it has one (a :class:`~ase_sph.domains.CentredDomain`, or the
        middle of an :class:`~ase_sph.domains.AxisBoxDomain`), else the
        centre of mass.
    tol : float
        Distance within which an image meets a particle, relative to the
        net's spacing; below 0.01.
    symprec : float
        spglib's tolerance for the net's symmetry, relative to its spacing
        (as in :func:`ase_sph.symmetry`).

    Returns
    -------
    PointGroupReport
        The symbol and order of the group kept, the operations kept and lost
        and, for each lost one, how many particles fail to map.

    Raises
    ------
    InputError
        If the set carries no net (a cluster), is periodic or empty, or if
        ``center`` or ``tol`` is bad.
    SymmetryError
        If spglib fails on the net, or the operations kept are not a group
        (``tol`` too loose for the set).

    Notes
    -----
    Time and memory: a million-particle fcc ball takes about 3 s on two
    cores, some 5 times one cKDTree build and query of its positions (33 of
    the 48 operations are looked up, at about 0.06 s each); the grid takes
    4 bytes per cell, 7 cells per particle for a ball (sets that would need
    more than 16 go to one cKDTree query per operation, several times
    slower). See ``benchmarks/bench_pointgroup.py``.
    """
    if not isinstance(ps, ParticleSet):
        raise InputError(f"point_group takes a ParticleSet, got {type(ps).__name__}")
    if ps.periodic:
        raise InputError(
            "point_group analyses finite sets; this set is periodic (one cell of an infinite "
            "system, whose symmetry is the net's space group: see ase_sph.symmetry)"
        )
    if len(ps) == 0:
        raise InputError("point_group needs a set with at least one particle")
    tol = validate_tol(tol)
    symprec = validate_positive("symprec", symprec)
    net = _set_net(ps)
    c = _default_center(ps) if center is None else _validate_center(center)
    group = _net_group(_solid(net.to_atoms()), symprec)
    points = np.ascontiguousarray((np.asarray(ps.positions, dtype=np.float64) - c).T)
    eps = tol * net.spacing
    failures = _failures(group, points, _matcher(points, eps, net.spacing), _same_kind(ps))
    return _report(group, failures == 0, failures, center=c, method="particles",
                   n=len(ps), tol=tol, plane=net.dim == 2)


def expected_point_group(
    domain: object,
    net: object,
    *,
    center: object = None,
    symprec: float = 1e-5,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
) -> PointGroupReport:
    """The operations of a net's point group that map a domain onto itself.

    What a set cut from the domain keeps when the net is placed so that the
    centre is a point of the net's full point symmetry (a site of fcc, bcc
    or cubic). A set keeps a subgroup of it (the net's site symmetry, -6m2
    for an hcp site, or less off a site), unless the domain's asymmetry
    lies between its particles.

    Parameters
    ----------
    domain : Domain
        The domain. Tested exactly where it describes itself (``spec()``)
        as a sphere (``R d = d``, with d the sphere's centre seen from
        ``center``) or a cylinder (as the sphere, and ``R a = +-a`` for its
        axis a), or is an :class:`~ase_sph.domains.AxisBoxDomain` (the box's
        8 corners, seen from ``center``, go onto corners). Any other domain
        is tested by sampling: ``samples`` random points in its bounds
        (seeded by ``seed``), an operation kept when ``contains(c + R (p -
        c)) == contains(p)`` for all of them; asymmetries smaller than
        about ``1 / samples`` of the bounds' volume go unseen.
    net : ase.Atoms or Net
        The periodic net whose point group is tried.
    center : (3,) float, optional
        Centre of the operations. Default: as in :func:`point_group` (the
        domain's centre, the middle of its box), else the middle of its
        bounds.
    symprec : float
        spglib's tolerance for the net's symmetry, relative to its spacing.
    samples : int
        Sample points of the sampled test.
    seed : int
        Seed of the sample points.

    Returns
    -------
    PointGroupReport
        With ``failures`` None and ``n`` None.

    Raises
    ------
    DomainError
        For a bad domain.
    NetError
        If ``net`` is not a periodic net.
    InputError
        For a bad ``center``, ``symprec`` or ``samples``.
    SymmetryError
        If spglib fails on the net.
    """
    volume, lo, hi = validate_domain(domain)
    atoms = as_atoms(net)
    symprec = validate_positive("symprec", symprec)
    samples = validate_positive_int("samples", samples)
    if center is None:
        found = _domain_center(domain)
        c = 0.5 * (lo + hi) if found is None else found
    else:
        c = _validate_center(center)
    group = _net_group(_solid(atoms), symprec)
    size = float(np.abs(hi - lo).max())
    scale = max(size, float(np.abs(c).max()), volume ** (1.0 / 3.0))
    kept, method = _domain_kept(domain, group.cartesian, c, scale, lo, hi, samples, seed)
    return _report(group, kept, None, center=c, method=method, n=None,
                   tol=SHAPE_RTOL if method != "sampled" else 1.0 / samples,
                   plane=not atoms.pbc[2])


def _described(domain: object) -> dict[str, Any]:
    """The domain's description, where it gives a readable one; else {}."""
    if not isinstance(domain, DescribedDomain):
        return {}
    try:
        spec = dict(domain.spec())
    except (TypeError, ValueError):
        return {}
    return spec


def _vector_of(spec: dict[str, Any], key: str) -> np.ndarray | None:
    try:
        vector = np.array(spec[key], dtype=np.float64).reshape(3)
    except (KeyError, TypeError, ValueError):
        return None
    return vector if np.isfinite(vector).all() else None


def _domain_kept(domain: object, rotations: np.ndarray, c: np.ndarray, scale: float,
                 lo: np.ndarray, hi: np.ndarray, samples: int,
                 seed: int) -> tuple[np.ndarray, str]:
    """Which rotations about c map the domain onto itself, and how that was decided.

    A sphere or cylinder is known by its description (``spec()``), a box by
    the AxisBoxDomain capability (or its description); never by its class,
    so that a user's shape that describes itself the same way is tested the
    same way.
    """
    atol = SHAPE_RTOL * scale
    spec = _described(domain)
    kind = spec.get("kind")
    center = _vector_of(spec, "center")
    axis = _vector_of(spec, "axis")
    if kind in ("sphere", "cylinder") and center is not None:
        offset = center - c
        kept = np.all(np.abs(rotations @ offset - offset) <= atol, axis=1)
        if kind == "sphere":
            return kept, "sphere"
        if axis is not None and np.abs(axis).max() > 0:
            axis = axis / np.linalg.norm(axis)
            turned = rotations @ axis
            along = (np.abs(turned - axis) <= SHAPE_RTOL).all(axis=1) | (
                np.abs(turned + axis) <= SHAPE_RTOL).all(axis=1)
            return kept & along, "cylinder"
    box_lo, box_hi = _vector_of(spec, "lo"), _vector_of(spec, "hi")
    if isinstance(domain, AxisBoxDomain):
        box_lo, box_hi = (np.asarray(v, dtype=np.float64) for v in domain.axis_box())
    elif kind != "box":
        box_lo = box_hi = None
    if box_lo is not None and box_hi is not None:
        points = np.array([[x, y, z] for x in (box_lo[0], box_hi[0])
                           for y in (box_lo[1], box_hi[1]) for z in (box_lo[2], box_hi[2])]) - c
        images = np.einsum("gij,cj->gci", rotations, points)
        gaps = np.linalg.norm(images[:, :, None, :] - points[None, None, :, :], axis=-1)
        return (gaps.min(axis=2) <= atol).all(axis=1), "box"
    return _sampled_kept(domain, rotations, c, lo, hi, samples, seed), "sampled"


def _sampled_kept(domain: object, rotations: np.ndarray, c: np.ndarray, lo: np.ndarray,
                  hi: np.ndarray, samples: int, seed: int) -> np.ndarray:
    """Rotations under which ``contains`` gives the same answer at every sample point."""
    contains = getattr(domain, "contains")
    points = lo + np.random.default_rng(seed).random((samples, 3)) * (hi - lo)
    inside = np.asarray(contains(points), dtype=bool)
    return np.array([
        np.array_equal(np.asarray(contains(c + (points - c) @ r.T), dtype=bool), inside)
        for r in rotations
    ])
