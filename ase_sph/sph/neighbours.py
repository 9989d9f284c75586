"""Per-particle neighbour counts of a finite (or periodic) particle set.

Particles near a frontier of the domain have fewer neighbours than the
infinite net's shell table promises; these functions measure by how much.
Lengths in the set's unit.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Iterator

import numpy as np
from ase import Atoms
from scipy.spatial import cKDTree

from ..lattice.translations import MAX_TRANSLATIONS, periodic_images, repeats
from ..domains import AxisBoxDomain, DistanceDomain
from ..errors import AseSphError, InputError, MemoryLimitError, validate_bool, validate_positive
from ..errors import validate_tol
from ..domains.protocol import ExactDistanceDomain
from ..generate.bounds import rounding_margin
from ..generate.plan import plan_fill
from ..kernels import Kernel, get_kernel
from .membership import fill_membership
from ..particles import ParticleSet, is_uniform
from ..particles.metadata import array_key
from ..lattice.shells import DEFAULT_TOL, neighbour_shells

__all__ = ["LatticeNeighbourhood", "NeighbourStatistics", "SiteOffsets", "lattice_neighbourhood",
           "neighbour_counts", "neighbour_statistics", "site_offsets"]

#: How a statistic is computed: ``'auto'`` (lattice-aware where the set is
#: a complete fill of a known net, domain and origin, else the k-d tree),
#: ``'tree'`` or ``'lattice'`` (refused, naming why, where it cannot serve).
METHODS = ("auto", "tree", "lattice")


def validate_method(method: object) -> str:
    if not isinstance(method, str) or method not in METHODS:
        raise InputError(f"method must be one of {', '.join(map(repr, METHODS))}, got {method!r}")
    return method


# --- lattice-aware neighbourhoods ------------------------------------------------
#
# A set that is exactly the fill of a known net, domain and origin needs no
# tree: a particle deeper than the support inside the domain has the infinite
# net's neighbours, and a particle near the boundary has the neighbours
# (cell_index + offset, site') that the fill holds, which the fill's own
# membership rule (kept per row) answers exactly from the integer keys.


@dataclass(frozen=True, eq=False)
class SiteOffsets:
    """The neighbours of one basis site of a net within a radius, as integer key offsets.

    Attributes
    ----------
    cell_offset : (k, 3) int64
        ``cell_index`` of the neighbour minus that of the particle.
    site : (k,) int8
        Basis site of the neighbour.
    separation : (k, 3) float64
        ``x_j - x_i`` (length unit), from the lattice.
    distance : (k,) float64
        ``|x_j - x_i|`` (length unit).
    """

    cell_offset: np.ndarray
    site: np.ndarray
    separation: np.ndarray
    distance: np.ndarray

    def __len__(self) -> int:
        return int(self.distance.size)


def site_offsets(cell: np.ndarray, fractions: np.ndarray, radius: float,
                 periodic: object = None) -> tuple[SiteOffsets, ...]:
    """Every neighbour key offset within ``radius`` of each basis site, the site itself left out.

    Parameters
    ----------
    cell : (3, 3) float64
        Cell vectors as rows (length unit).
    fractions : (s, 3) float64
        Basis sites' fractional coordinates, in [0, 1).
    radius : float
        Neighbours at most this far (length unit), inclusive.
    periodic : (3,) bool, optional
        Which cell vectors repeat (default all; a 2D net's third does not).

    Raises
    ------
    MemoryLimitError
        If the radius spans more lattice translations than a lattice sum may.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        reach = radius * np.linalg.norm(np.linalg.inv(cell), axis=0)
        reach = np.where(repeats(periodic), reach, -1.0)
        size = float(np.prod(2.0 * (np.ceil(reach) + 1.0) + 1.0)) * len(fractions)
    if not np.isfinite(size) or size > MAX_TRANSLATIONS:
        raise MemoryLimitError(f"neighbour offsets to r = {radius:.6g} over this cell need about "
                               f"{size:.3g} candidates, more than {MAX_TRANSLATIONS:,}")
    nmax = np.ceil(reach).astype(np.int64) + 1
    nmax[reach < 0] = 0
    grid = np.stack(np.meshgrid(*[np.arange(-n, n + 1) for n in nmax], indexing="ij"),
                    axis=-1).reshape(-1, 3)
    out = []
    for b, f in enumerate(fractions):
        offsets, sites, vectors = [], [], []
        for target, g in enumerate(fractions):
            dx = (grid + (g - f)) @ cell
            r = np.sqrt((dx * dx).sum(axis=1))
            keep = r <= radius
            if target == b:
                keep &= (grid != 0).any(axis=1)
            offsets.append(grid[keep])
            sites.append(np.full(int(keep.sum()), target, dtype=np.int8))
            vectors.append(dx[keep])
        separation = np.concatenate(vectors)
        distance = np.sqrt((separation * separation).sum(axis=1))
        order = np.argsort(distance, kind="stable")
        out.append(SiteOffsets(np.concatenate(offsets)[order], np.concatenate(sites)[order],
                               separation[order], distance[order]))
    return tuple(out)


@dataclass(frozen=True, eq=False)
class _RowGroups:
    """A site's neighbour offsets grouped by the lattice row they fall on.

    The offsets of one group share (dn0, dn1, site') and run over
    ``dn2 = low .. low + length - 1``; ``entry[g, j]`` is the offset's
    index in :class:`SiteOffsets` (-1: none, as for the particle itself).
    """

    row_offset: np.ndarray  # (g, 3) int64 (dn0, dn1, site')
    low: np.ndarray  # (g,) int64
    length: np.ndarray  # (g,) int64
    entry: np.ndarray  # (g, j) int64

    @classmethod
    def of(cls, offsets: SiteOffsets) -> "_RowGroups":
        key = np.column_stack([offsets.cell_offset[:, :2], offsets.site.astype(np.int64)])
        if key.shape[0] == 0:
            empty = np.zeros((0, 3), dtype=np.int64)
            return cls(empty, np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 1), np.int64))
        groups, owner = np.unique(key, axis=0, return_inverse=True)
        owner = np.asarray(owner).reshape(-1)
        dn2 = offsets.cell_offset[:, 2]
        low = np.full(len(groups), np.iinfo(np.int64).max)
        high = np.full(len(groups), np.iinfo(np.int64).min)
        np.minimum.at(low, owner, dn2)
        np.maximum.at(high, owner, dn2)
        length = high - low + 1
        entry = np.full((len(groups), int(length.max())), -1, dtype=np.int64)
        entry[owner, dn2 - low[owner]] = np.arange(len(dn2))
        return cls(groups, low, length, entry)

    def table(self, weights: np.ndarray) -> np.ndarray:
        """(g, j + 1, c) running sums of per-offset ``weights`` (k, c) along each group."""
        values = np.zeros((*self.entry.shape, weights.shape[1]), dtype=weights.dtype)
        held = self.entry >= 0
        values[held] = weights[self.entry[held]]
        out = np.zeros((self.entry.shape[0], self.entry.shape[1] + 1, weights.shape[1]),
                       dtype=weights.dtype)
        np.cumsum(values, axis=1, out=out[:, 1:])
        return out


# Frontier (particle, row group) pairs handled at once: bounds the temporaries.
_FRONTIER_PAIRS = 1_000_000


@dataclass(frozen=True, eq=False)
class LatticeNeighbourhood:
    """Neighbours within a radius of the particles of a complete lattice fill.

    Made by :func:`lattice_neighbourhood`, which checks that the set is the
    fill of its net, domain and origin; :meth:`check` checks the particles
    themselves (whole or chunk by chunk).

    Attributes
    ----------
    membership : BoxMembership or RowMembership
        Which keys the fill holds (exactly the fill's own rule), row by row.
    domain : DistanceDomain
        The domain; its exact signed distance finds the frontier.
    cell : (3, 3) float64
        The net's cell (length unit).
    fractions : (s, 3) float64
        The net's basis, fractional.
    origin : (3,) float64
        The net's origin (length unit).
    offsets : tuple of SiteOffsets
        Neighbour offsets of each basis site within the radius.
    radius : float
        The radius (length unit), inclusive.
    images : bool
        Periodic images count: the set is the infinite net, no particle is
        on a frontier.
    threshold : float
        Particles whose signed distance is at least this are on the frontier.
    position_tolerance : float
        How far (length unit) a position may lie from its key's lattice point.
    n : int
        Particles of the fill.
    """

    membership: Any
    domain: Any
    cell: np.ndarray
    fractions: np.ndarray
    origin: np.ndarray
    offsets: tuple[SiteOffsets, ...]
    radius: float
    images: bool
    threshold: float
    position_tolerance: float
    n: int

    @property
    def groups(self) -> tuple[_RowGroups, ...]:
        cached = self.__dict__.get("_groups")
        if cached is None:
            cached = tuple(_RowGroups.of(o) for o in self.offsets)
            object.__setattr__(self, "_groups", cached)
        return cached

    def interior(self, weights: list[np.ndarray]) -> list[np.ndarray]:
        """Per site, the sum of ``weights[b]`` (k_b, c) over all its neighbours, (c,)."""
        return [w.sum(axis=0) for w in weights]

    def check(self, positions: np.ndarray, cell_index: np.ndarray,
              site: np.ndarray) -> tuple[str | None, tuple[int, int] | None]:
        """Whether these particles are the fill's own, unmoved: (reason or None, key span).

        The key span is the (first, last) order key when the particles are in
        the fill's order (strictly increasing keys), else None.
        """
        if len(site) == 0:
            return None, None
        cell_index = np.asarray(cell_index)
        site = np.asarray(site)
        if int(site.min()) < 0 or int(site.max()) >= len(self.fractions):
            return "a site is not a basis site of the net", None
        held, keys = self.membership.held_keys(cell_index, site)
        if not held:
            return "a particle's key is not a point of the fill", None
        if not self._on_lattice(np.asarray(positions), cell_index, site):
            return "a particle is off its lattice point (the positions were edited)", None
        if keys is None:
            return "the keys span more than 63 bits", None
        if keys.size > 1 and not bool((keys[1:] > keys[:-1]).all()):
            if np.unique(keys).size != keys.size:
                return "two particles share a key", None
            return None, None
        return None, (int(keys[0]), int(keys[-1]))

    def _on_lattice(self, positions: np.ndarray, cell_index: np.ndarray, site: np.ndarray) -> bool:
        """Every position within the tolerance of ``origin + (n + f_site) @ cell``."""
        fractions = [self.fractions[:, j][site] + cell_index[:, j] for j in range(3)]
        for k in range(3):
            x = fractions[0] * self.cell[0, k]
            x += fractions[1] * self.cell[1, k]
            x += fractions[2] * self.cell[2, k]
            x += self.origin[k]
            x -= positions[:, k]
            if float(np.abs(x).max()) > self.position_tolerance:
                return False
        return True

    def frontier(self, positions: np.ndarray) -> np.ndarray:
        """Indices of the particles whose neighbourhood the boundary may cut."""
        if self.images:
            return np.empty(0, dtype=np.int64)
        distance = np.asarray(self.domain.signed_distance(np.asarray(positions)))
        return np.flatnonzero(distance >= self.threshold)

    def sums(self, positions: np.ndarray, cell_index: np.ndarray, site: np.ndarray,
             weights: list[np.ndarray]) -> np.ndarray:
        """(m, c): for each particle, ``weights[b][k]`` summed over the neighbours it has.

        Parameters
        ----------
        weights : list of (k_b, c) arrays
            One value (or vector) per neighbour offset of each site b.
        """
        site = np.asarray(site)
        columns = weights[0].shape[1]
        out = np.empty((len(site), columns), dtype=weights[0].dtype)
        for b, total in enumerate(self.interior(weights)):
            out[site == b] = total
        frontier = self.frontier(positions)
        if frontier.size == 0:
            return out
        on_site = site[frontier]
        cell_index = np.asarray(cell_index)
        for b, groups in enumerate(self.groups):
            which = frontier[on_site == b]
            if which.size == 0:
                continue
            if groups.low.size == 0:
                out[which] = 0
                continue
            table = groups.table(weights[b])
            batch = max(1, _FRONTIER_PAIRS // groups.low.size)
            for start in range(0, which.size, batch):
                part = which[start : start + batch]
                out[part] = self._frontier_sums(cell_index[part], groups, table)
        return out

    def _frontier_sums(self, keys: np.ndarray, groups: _RowGroups, table: np.ndarray) -> np.ndarray:
        """Sums over the neighbours the fill holds, row group by row group."""
        keys = keys.astype(np.int64)
        offset = groups.row_offset
        first, last = self.membership.row_range(keys[:, :1] + offset[:, 0], keys[:, 1:2] + offset[:, 1],
                                                offset[:, 2])
        # Offsets j of each group whose dn2 lands in the row's kept stretch.
        shift = keys[:, 2:3] + groups.low
        lo = np.clip(first - shift, 0, groups.length)
        hi = np.clip(last - shift + 1, 0, groups.length)
        np.maximum(hi, lo, out=hi)
        g = np.arange(groups.low.size)
        return (table[g, hi] - table[g, lo]).sum(axis=1)

    def counts(self, positions: np.ndarray, cell_index: np.ndarray, site: np.ndarray) -> np.ndarray:
        """(m,) int64 neighbours of each particle within the radius, itself not counted."""
        ones = [np.ones((len(o), 1), dtype=np.int64) for o in self.offsets]
        return self.sums(positions, cell_index, site, ones)[:, 0]


def _signed_distance_is_exact(domain: object) -> bool:
    """A domain whose signed distance is the true distance to its boundary.

    The :class:`~ase_sph.domains.protocol.ExactDistanceDomain` capability:
    the shipped Box, Sphere and Cylinder, and a user's domain that says so
    with a ``signed_distance_is_exact = True`` attribute.
    """
    return isinstance(domain, ExactDistanceDomain) and domain.signed_distance_is_exact is True


def lattice_neighbourhood(source: Any, radius: float, *,
                          images: bool) -> tuple[LatticeNeighbourhood | None, str]:
    """The lattice-aware neighbourhood of a set, or None and why it cannot have one.

    Parameters
    ----------
    source : ParticleSet or StoredSet
        The set: it needs one body with a net, a domain with an exact signed
        distance and an origin, ``site`` and ``cell_index`` columns, and
        exactly the fill's number of particles (a selection is refused).
    radius : float
        Neighbours within this distance (length unit), inclusive.
    images : bool
        Count periodic images (a periodic set only).

    Returns
    -------
    (LatticeNeighbourhood or None, str)
        The neighbourhood (the particles themselves still to be checked with
        :meth:`LatticeNeighbourhood.check`), or None and the reason.
    """
    body = source.provenance.single
    if body is None:
        return None, "the set has no single body"
    if body.net is None or body.domain is None or body.origin is None:
        return None, "the set's provenance lacks its net, domain or origin"
    if "site" not in source.columns or "cell_index" not in source.columns:
        return None, "the set has no site and cell_index columns"
    domain = body.domain
    periodic = source.cell is not None
    if periodic:
        if not isinstance(domain, AxisBoxDomain):
            return None, "a periodic set whose domain is not an axis-aligned box"
        box_lo, box_hi = (np.asarray(v, dtype=np.float64) for v in domain.axis_box())
        planes = 2 if source.dim == 2 else 3  # a plane's cell keeps the net's third vector
        if not np.array_equal(np.asarray(source.cell)[:planes],
                              np.diag(box_hi - box_lo)[:planes]):
            return None, "the periodic cell is not the domain's box"
    if not images and not _signed_distance_is_exact(domain):
        return None, f"{type(domain).__name__} has no exact signed distance"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            plan = plan_fill(domain, body.net.to_atoms(), origin=body.origin, periodic=periodic)
            membership = fill_membership(plan)
            offsets = site_offsets(np.asarray(body.net.cell), np.asarray(body.net.basis), radius,
                                   body.net.periodic)
    except AseSphError as exc:
        return None, f"the fill cannot be planned again ({exc})"
    if membership is None:
        return None, "the fill keeps no single stretch per lattice row"
    if membership.count != len(source):
        return None, (f"the set holds {len(source)} particles, its fill {membership.count} "
                      "(a selection or an edited set)")
    setup = plan.setup
    cell = np.asarray(body.net.cell, dtype=np.float64)
    margin = rounding_margin(domain, cell, setup.origin, setup.lo, setup.hi)
    extent = float(np.abs(np.concatenate([setup.lo, setup.hi, setup.origin])).max()
                   + (setup.hi - setup.lo).max() + np.linalg.norm(cell, axis=1).sum())
    return LatticeNeighbourhood(
        membership=membership, domain=domain, cell=cell,
        fractions=np.asarray(body.net.basis, dtype=np.float64), origin=setup.origin,
        offsets=offsets, radius=float(radius), images=bool(images and periodic),
        threshold=-(float(radius) + 4.0 * setup.eps + margin),
        position_tolerance=1e-13 * extent + 1e-12 * body.net.spacing, n=len(source),
    ), ""


def lattice_for_set(ps: ParticleSet, radius: float, *,
                    images: bool) -> tuple[LatticeNeighbourhood | None, str]:
    """:func:`lattice_neighbourhood` with the particles of an in-memory set checked too."""
    lattice, reason = lattice_neighbourhood(ps, radius, images=images)
    if lattice is None:
        return None, reason
    problem, _ = lattice.check(ps.positions, ps.columns["cell_index"], ps.columns["site"])
    if problem is not None:
        return None, problem
    return lattice, ""


def _radii(ps: ParticleSet, radius: float | None, kernel: str | Kernel) -> np.ndarray | float:
    if radius is not None:
        return validate_positive("radius", radius)
    support = np.asarray(ps.support_radius(kernel))
    return float(support[0]) if is_uniform(support) else support


def _length_scale(ps: ParticleSet, tree: cKDTree) -> float:
    """The nearest-neighbour distance that ``tol`` is relative to.

    The net's spacing where the set has one net; else the set's smallest
    pair distance.
    """
    if np.isfinite(ps.spacing):
        return float(ps.spacing)
    if len(ps) < 2:
        return 1.0
    distances, _ = tree.query(np.asarray(ps.positions), k=2)
    return float(distances[:, 1].min())


def neighbour_counts(
    ps: ParticleSet,
    *,
    kernel: str | Kernel = "cubic_spline",
    radius: float | None = None,
    inclusive: bool = True,
    tol: float = DEFAULT_TOL,
    workers: int = -1,
    method: str = "auto",
) -> np.ndarray:
    """Count each particle's neighbours within the kernel's support, or a radius.

    Parameters
    ----------
    ps : ParticleSet
        The set; periodic sets count periodic images too.
    kernel : str or Kernel
        Its support ``kernel.support * h`` is each particle's cut-off
        (``2 h`` for the default cubic spline, ``3 h`` for the quintic).
    radius : float, optional
        One cut-off for every particle (length unit), instead of the support.
    inclusive : bool
        Count neighbours at the cut-off (within ``tol`` of it) as well;
        ``False`` counts only those strictly inside.
    tol : float
        Tolerance relative to the nearest-neighbour distance (the net's
        spacing), as in the shell tables: a neighbour within
        ``tol * spacing`` of the cut-off is *at* it.
    workers : int
        Threads for scipy's tree query (-1: all cores).
    method : {'auto', 'tree', 'lattice'}
        ``'lattice'``: from the integer keys of a set that is exactly the
        fill of its net, domain and origin (one body, ``site`` and
        ``cell_index`` columns, unmoved, one radius): interior particles get
        the infinite net's count, frontier particles count the neighbour
        keys the fill holds. Equal to the tree's counts, at a fraction of
        the cost. ``'tree'``: a k-d tree of the positions, for any set.
        ``'auto'``: the lattice where it serves, else the tree.

    Returns
    -------
    (n,) int64
        Neighbours of each particle, itself not counted. For a
        :class:`~ase_sph.store.StoredSet`, a dask array computed chunk by
        chunk (lattice-aware only).

    Raises
    ------
    InputError
        If ``ps`` is not a set (an ``ase.Atoms``: make one with
        :meth:`ParticleSet.from_atoms <ase_sph.ParticleSet.from_atoms>`), if
        ``radius``, ``tol`` or ``method`` is out of range, or
        ``method='lattice'`` cannot serve the set (the message says why).
    """
    _check_set(ps, "neighbour_counts")
    tol = validate_tol(tol)
    inclusive = validate_bool("inclusive", inclusive)
    method = validate_method(method)
    if _is_stored(ps):
        return _stored_counts(ps, kernel=kernel, radius=radius, inclusive=inclusive, tol=tol)
    radii = _radii(ps, radius, kernel)
    if method != "tree":
        lattice, reason = _lattice_for_counts(ps, radii, inclusive, tol)
        if lattice is not None:
            return lattice.counts(ps.positions, ps.columns["cell_index"], ps.columns["site"])
        if method == "lattice":
            raise InputError(f"method='lattice' cannot count this set: {reason}")
    own_tree = cKDTree(ps.positions)
    margin = tol * _length_scale(ps, own_tree)
    query_radii = np.asarray(radii) + (margin if inclusive else -margin)
    if ps.periodic:
        points, _ = periodic_images(np.asarray(ps.positions), np.asarray(ps.cell),
                                    float(np.max(query_radii)), ps.pbc)
        tree = cKDTree(points)
    else:
        tree = own_tree
    counts = tree.query_ball_point(
        ps.positions, query_radii, return_length=True, workers=workers
    )
    # The particle itself is always within any positive radius.
    return np.asarray(counts, dtype=np.int64) - 1


def _query_radius(ps: Any, radius: float, inclusive: bool, tol: float) -> float:
    """The cut-off with the tolerance: ``radius +- tol * spacing`` (the net's spacing)."""
    margin = tol * float(ps.spacing)
    return radius + (margin if inclusive else -margin)


def _lattice_for_counts(ps: ParticleSet, radii, inclusive: bool,
                        tol: float) -> tuple[LatticeNeighbourhood | None, str]:
    if np.ndim(radii) != 0:
        return None, "the particles' supports differ (h is not uniform)"
    if not np.isfinite(ps.spacing):
        return None, "the set has no single spacing"
    query = _query_radius(ps, float(radii), inclusive, tol)
    if query <= 0:
        return None, "the radius less the tolerance is not positive"
    return lattice_for_set(ps, query, images=ps.periodic)


def _is_stored(ps: object) -> bool:
    return not isinstance(ps, ParticleSet) and hasattr(ps, "lattice_map")


def _check_set(ps: object, what: str) -> None:
    """Refuse what is neither a set nor a store, before its missing attributes do."""
    if isinstance(ps, ParticleSet) or _is_stored(ps):
        return
    hint = ""
    if isinstance(ps, Atoms):
        # Atoms written by ParticleSet.to_atoms carry the set's columns; others are a structure.
        hint = ("; read it with ParticleSet.from_atoms(atoms)" if array_key("h") in ps.arrays else
                "; make a set with ase_sph.particles_from_atoms(atoms, density=...), or fill a "
                "domain with ase_sph.fill (ParticleSet.from_atoms reads Atoms of to_atoms)")
    raise InputError(f"{what} takes a ParticleSet or a StoredSet, got "
                     f"{type(ps).__name__}{hint}")


def _stored_radius(stored: Any, radius: float | None, kernel: str | Kernel) -> float:
    if radius is not None:
        return validate_positive("radius", radius)
    h = stored.uniform_value("h")
    if h is None:
        raise InputError("a stored set needs one h (a uniform h column) or radius=")
    return get_kernel(kernel).support * h


def _stored_counts(stored: Any, *, kernel, radius, inclusive: bool, tol: float):
    query = _query_radius(stored, _stored_radius(stored, radius, kernel), inclusive, tol)
    return stored.lattice_map(_counts_block, query, images=stored.periodic, dtype=np.int64)


def _counts_block(lattice: LatticeNeighbourhood, positions, cell_index, site) -> np.ndarray:
    return lattice.counts(positions, cell_index, site)


@dataclass(frozen=True, eq=False)
class NeighbourStatistics:
    """Neighbour counts of a set, against the infinite net's count.

    Attributes
    ----------
    counts : (n,) int64
        Neighbours of each particle.
    expected : int or None
        The infinite net's count within the same radius, where known.
    values, frequencies : (k,) int64
        Histogram: how many particles have each count.
    radius : float or None
        The cut-off, when one radius served every particle.
    inclusive : bool
        Whether neighbours at the cut-off were counted.
    """

    counts: np.ndarray
    expected: int | None
    values: np.ndarray
    frequencies: np.ndarray
    radius: float | None
    inclusive: bool

    @property
    def min(self) -> int:
        return int(self.counts.min())

    @property
    def max(self) -> int:
        return int(self.counts.max())

    @property
    def mean(self) -> float:
        return float(self.counts.mean())

    @property
    def interior(self) -> np.ndarray:
        """(n,) bool: particles with the infinite net's count."""
        if self.expected is None:
            raise InputError("the set carries no net, so the infinite count is unknown")
        return self.counts == self.expected

    @property
    def interior_fraction(self) -> float:
        """Fraction of particles with the infinite net's count."""
        return float(self.interior.mean())

    @property
    def frontier_fraction(self) -> float:
        """Fraction of particles with fewer neighbours than the infinite net."""
        return float((self.counts < self.expected).mean()) if self.expected is not None else float("nan")

    def as_dict(self) -> dict:
        return {
            "n": int(self.counts.size),
            "min": self.min,
            "mean": self.mean,
            "max": self.max,
            "expected": self.expected,
            "interior_fraction": self.interior_fraction if self.expected is not None else None,
            "frontier_fraction": self.frontier_fraction if self.expected is not None else None,
            "histogram": dict(zip(self.values.tolist(), self.frequencies.tolist())),
            "radius": self.radius,
            "inclusive": self.inclusive,
        }

    def __str__(self) -> str:
        expected = "unknown" if self.expected is None else str(self.expected)
        lines = [
            f"neighbours per particle: min {self.min}, mean {self.mean:.3f}, max {self.max}; "
            f"infinite net: {expected}"
        ]
        if self.expected is not None:
            lines.append(
                f"interior {self.interior_fraction:.2%}, frontier {self.frontier_fraction:.2%}"
            )
        lines += [f"  {v:4d}: {f}" for v, f in zip(self.values, self.frequencies)]
        return "\n".join(lines)


def neighbour_statistics(
    ps: ParticleSet,
    *,
    kernel: str | Kernel = "cubic_spline",
    radius: float | None = None,
    inclusive: bool = True,
    tol: float = DEFAULT_TOL,
    method: str = "auto",
) -> NeighbourStatistics:
    """Neighbour counts of a set with their histogram and the infinite net's count.

    Parameters are those of :func:`neighbour_counts`. For a
    :class:`~ase_sph.store.StoredSet` the counts stay a dask array and the
    histogram is computed chunk by chunk.
    """
    _check_set(ps, "neighbour_statistics")
    get_kernel(kernel)
    counts = neighbour_counts(ps, kernel=kernel, radius=radius, inclusive=inclusive, tol=tol,
                              method=method)
    if _is_stored(ps):
        return _stored_statistics(ps, counts, kernel=kernel, radius=radius, inclusive=inclusive,
                                  tol=tol)
    radii = _radii(ps, radius, kernel)
    single = float(radii) if np.ndim(radii) == 0 else None
    expected = None
    net = ps.net()
    if net is not None and single is not None:
        table = neighbour_shells(net, r_max=single, tol=tol)
        if table.uniform:
            expected = table.count_within_radius(single, inclusive=inclusive)
    values, frequencies = np.unique(counts, return_counts=True)
    counts.flags.writeable = False
    return NeighbourStatistics(
        counts=counts,
        expected=expected,
        values=values,
        frequencies=frequencies,
        radius=single,
        inclusive=inclusive,
    )


def _stored_statistics(stored: Any, counts, *, kernel, radius, inclusive: bool,
                       tol: float) -> NeighbourStatistics:
    import dask.array as da

    single = _stored_radius(stored, radius, kernel)
    values, frequencies = (np.asarray(a) for a in da.compute(*da.unique(counts, return_counts=True)))
    expected = None
    net = stored.net()
    if net is not None:
        table = neighbour_shells(net, r_max=single, tol=tol)
        if table.uniform:
            expected = table.count_within_radius(single, inclusive=inclusive)
    return NeighbourStatistics(counts=counts, expected=expected, values=values,
                               frequencies=frequencies, radius=single, inclusive=inclusive)
