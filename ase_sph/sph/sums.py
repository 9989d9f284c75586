"""Kernel sums over particle pairs: summation density, consistency, h scans.

For a finite (or periodic) particle set the pairs come from a k-d tree; for
an infinite net the sums are exact lattice sums over the periodic cell.
Units: any consistent system; densities in mass / length**3.

Conventions
-----------
- Separations: ``dx_ij = x_j - x_i``; ``grad_i W_ij = dW/dr (x_i - x_j) / r``.
- Zeroth moment ``M0_i = sum_j V_j W_ij`` (self term included): ideal 1.
- First moment ``M1_i = sum_j V_j (x_j - x_i) W_ij``: ideal 0.
- Gradient matrix ``B_i = sum_j V_j (x_j - x_i) (x) grad_i W_ij``: ideal the
  identity (``+I`` with the signs above).
- A pair with different smoothing lengths uses ``h_ij = (h_i + h_j) / 2``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterator

import numpy as np
from ase import Atoms
from scipy.spatial import cKDTree

from ..lattice.translations import periodic_images, site_separations
from ..errors import InputError, validate_positive
from ..kernels import Kernel, get_kernel
from ..lattice.nets import nearest_neighbour_distance, net_dim, net_name, validate_net
from ..lattice.nets import volume_per_particle
from ..generate.request import default_h_factor
from .neighbours import LatticeNeighbourhood, _is_stored, lattice_for_set, validate_method
from ..particles import ParticleSet, is_uniform
from ..particles.provenance import Net
from ..lattice.shells import neighbour_shells

__all__ = ["ConsistencyReport", "HScan", "consistency", "scan_h", "summation_density"]

# Directed pairs handled at once: bounds the (m, 3) temporaries.
_PAIR_CHUNK = 4_000_000


@dataclass(frozen=True, eq=False)
class _PairChunk:
    """Pairs ``(i, j)`` with separations ``dx = x_j - x_i`` as three columns.

    ``symmetric``: each pair stands for both (i, j) and (j, i), so that a
    sum gets the pair's term once for i and once, mirrored, for j.
    """

    i: np.ndarray
    j: np.ndarray
    dx: tuple[np.ndarray, np.ndarray, np.ndarray]
    symmetric: bool

    @property
    def r(self) -> np.ndarray:
        x, y, z = self.dx
        return np.sqrt(x * x + y * y + z * z)


def _pairs(ps: ParticleSet, radius: float, periodic: bool) -> Iterator[_PairChunk]:
    """Yield the pairs of particles closer than ``radius``, in chunks.

    A finite set yields each unordered pair once (``symmetric``); a periodic
    set yields ordered pairs of a particle and an image (of another particle
    or of itself), ``j`` naming the image's particle.
    """
    positions = np.asarray(ps.positions)
    # Columns, so that gathers and differences run over long 1-d arrays.
    columns = [np.ascontiguousarray(positions[:, k]) for k in range(3)]
    if not periodic:
        pairs = cKDTree(positions).query_pairs(radius, output_type="ndarray")
        for start in range(0, len(pairs), _PAIR_CHUNK):
            i = pairs[start : start + _PAIR_CHUNK, 0]
            j = pairs[start : start + _PAIR_CHUNK, 1]
            dx = tuple(c[j] - c[i] for c in columns)
            yield _PairChunk(i, j, dx, symmetric=True)  # type: ignore[arg-type]
        return
    images, owner = periodic_images(positions, np.asarray(ps.cell), radius, ps.pbc)
    matrix = cKDTree(positions).sparse_distance_matrix(
        cKDTree(images), radius, output_type="ndarray"
    )
    i, k = matrix["i"], matrix["j"]
    not_self = k != i  # image k < n is particle k itself
    i, k = i[not_self], k[not_self]
    for start in range(0, len(i), _PAIR_CHUNK):
        ii, kk = i[start : start + _PAIR_CHUNK], k[start : start + _PAIR_CHUNK]
        dx = tuple(images[kk, a] - columns[a][ii] for a in range(3))
        yield _PairChunk(ii, owner[kk], dx, symmetric=False)  # type: ignore[arg-type]


def _accumulate(chunk: _PairChunk, for_i: np.ndarray, for_j: np.ndarray | None, n: int) -> np.ndarray:
    """Sum pair terms onto particles: ``for_i`` onto i and, if symmetric, ``for_j`` onto j."""
    total = np.bincount(chunk.i, weights=for_i, minlength=n)
    if chunk.symmetric:
        total += np.bincount(chunk.j, weights=for_j, minlength=n)
    return total


def _resolve_periodic(ps: ParticleSet, periodic: bool | None) -> bool:
    if periodic is None:
        return ps.periodic
    if periodic and not ps.periodic:
        raise InputError("periodic=True needs a periodic set (one with a cell)")
    return bool(periodic)


# --- lattice-aware sums -----------------------------------------------------
#
# A set that is exactly the fill of a known net, domain and origin sums its
# interior particles' kernels over the net's neighbour offsets once per site
# (the lattice sum), and its frontier particles' over the offsets whose keys
# the fill holds (:class:`~ase_sph.sph.neighbours.LatticeNeighbourhood`).


def _one_value(array: Any) -> float | None:
    """The value of a uniform column, else None."""
    array = np.asarray(array)
    return float(array.flat[0]) if is_uniform(array) else None


def _uniform_lattice(ps: ParticleSet, kern: Kernel, weights: Any, h: Any, periodic: bool,
                     names: str) -> tuple[LatticeNeighbourhood | None, float, float, str]:
    """The lattice path of a set with one weight (mass or volume) and one h.

    Returns the neighbourhood (None where the lattice cannot serve), the
    weight, h and, for None, the reason.
    """
    value, h_value = _one_value(weights), _one_value(h)
    if value is None or h_value is None:
        return None, 0.0, 0.0, f"{names} differ between particles"
    lattice, reason = _lattice_sums_for(ps, kern.support * h_value, periodic)
    return lattice, value, h_value, reason


def _lattice_sums_for(ps: ParticleSet, radius: float,
                      periodic: bool) -> tuple[LatticeNeighbourhood | None, str]:
    if radius <= 0 or not np.isfinite(radius):
        return None, "no positive support"
    return lattice_for_set(ps, radius, images=periodic)


def _density_weights(lattice: LatticeNeighbourhood, kern: Kernel, mass: float,
                     h: float, dim: int) -> list[np.ndarray]:
    return [(mass * kern.W(o.distance, h, dim))[:, None] for o in lattice.offsets]


def _density_block(lattice: LatticeNeighbourhood, positions, cell_index, site, *,
                   weights: list[np.ndarray], self_term: float) -> np.ndarray:
    return self_term + lattice.sums(positions, cell_index, site, weights)[:, 0]


# The (a, b) entries of the symmetric gradient matrix, in the order of the sums.
_PAIRS = [(a, b) for a in range(3) for b in range(a, 3)]


def _moment_weights(lattice: LatticeNeighbourhood, kern: Kernel, volume: float,
                    h: float, dim: int) -> list[np.ndarray]:
    """Per site (k, 10): V W, V W dx (3), V g dx_a dx_b (6), g = -dW/dr / r."""
    out = []
    for o in lattice.offsets:
        r, dx = o.distance, o.separation
        w = kern.W(r, h, dim)
        with np.errstate(invalid="ignore", divide="ignore"):
            g = np.where(r > 0, -kern.dW_dr(r, h, dim) / r, 0.0)
        columns = [volume * w] + [volume * w * dx[:, a] for a in range(3)]
        columns += [volume * g * dx[:, a] * dx[:, b] for a, b in _PAIRS]
        out.append(np.column_stack(columns) if len(r) else np.zeros((0, 10)))
    return out


def _moments_block(lattice: LatticeNeighbourhood, positions, cell_index, site, *,
                   weights: list[np.ndarray], self_term: float) -> np.ndarray:
    sums = lattice.sums(positions, cell_index, site, weights)
    sums[:, 0] += self_term
    return sums


def _report_from_sums(sums, h: float, kernel: str, dim: int = 3) -> "ConsistencyReport":
    """The report from (n, 10) moment sums (numpy or dask)."""
    zeroth, first = sums[:, 0], sums[:, 1:4]
    columns = {}
    for c, (a, b) in enumerate(_PAIRS):
        columns[a, b] = columns[b, a] = sums[:, 4 + c]
    stack = np.stack if isinstance(sums, np.ndarray) else _dask_stack
    gradient = stack([stack([columns[a, b] for b in range(3)], axis=1) for a in range(3)], axis=1)
    return ConsistencyReport(zeroth=zeroth, first=first, gradient=gradient, h=h, kernel=kernel,
                             source="set", dim=dim)


def _dask_stack(arrays, axis):
    import dask.array as da

    return da.stack(arrays, axis=axis)


def _stored_uniform(stored: Any, name: str) -> float:
    value = stored.uniform_value(name)
    if value is None:
        raise InputError(f"lattice-aware sums on a stored set need a uniform {name} column")
    return value


def summation_density(
    ps: ParticleSet,
    *,
    kernel: str | Kernel = "cubic_spline",
    periodic: bool | None = None,
    method: str = "auto",
) -> np.ndarray:
    """SPH summation density ``rho_i = sum_j m_j W(r_ij, h_ij)``, self term included.

    Parameters
    ----------
    ps : ParticleSet
        The set; its ``h`` is the kernel's h (support ``kernel.support * h``).
    kernel : str or Kernel
        Kernel name (see :func:`ase_sph.kernels.kernel_names`).
    periodic : bool, optional
        Sum over periodic images (all within the support; the minimum image
        when the cell is wider than twice the support). Default: whether
        the set is periodic.
    method : {'auto', 'tree', 'lattice'}
        ``'lattice'``: from the integer keys of a set that is exactly the
        fill of its net, domain and origin, with one mass and one h: the
        lattice sum for interior particles, the neighbours the fill holds
        for frontier ones (see :func:`ase_sph.sph.neighbours.neighbour_counts`).
        ``'tree'``: pairs from a k-d tree. ``'auto'``: the lattice where it
        serves, else the tree.

    Returns
    -------
    (n,) float64
        Densities (mass / length**3). For a
        :class:`~ase_sph.store.StoredSet`, a dask array computed chunk by
        chunk (lattice-aware only).

    Raises
    ------
    InputError
        For a bad kernel, periodic or method, or ``method='lattice'`` where
        it cannot serve (the message says why).
    """
    kern = get_kernel(kernel)
    method = validate_method(method)
    if _is_stored(ps):
        return _stored_density(ps, kern, periodic)
    periodic = _resolve_periodic(ps, periodic)
    dim = ps.dim
    masses, h = np.asarray(ps.masses), np.asarray(ps.h)
    if method != "tree":
        lattice, mass, h_value, reason = _uniform_lattice(ps, kern, masses, h, periodic,
                                                          "masses or h")
        if lattice is not None:
            weights = _density_weights(lattice, kern, mass, h_value, dim)
            return _density_block(lattice, ps.positions, ps.columns["cell_index"],
                                  ps.columns["site"], weights=weights,
                                  self_term=float(mass * kern.W(0.0, h_value, dim)))
        if method == "lattice":
            raise InputError(f"method='lattice' cannot sum over this set: {reason}")
    n = len(ps)
    rho = masses * kern.W(0.0, h, dim)
    uniform_h = is_uniform(h)
    for chunk in _pairs(ps, kern.support * float(h.max()), periodic):
        h_ij = h[0] if uniform_h else 0.5 * (h[chunk.i] + h[chunk.j])
        w = kern.W(chunk.r, h_ij, dim)
        rho += _accumulate(chunk, masses[chunk.j] * w, masses[chunk.i] * w, n)
    return rho


def _stored_density(stored: Any, kern: Kernel, periodic: bool | None):
    images = stored.periodic if periodic is None else bool(periodic)
    if images and not stored.periodic:
        raise InputError("periodic=True needs a periodic set (one with a cell)")
    mass, h = _stored_uniform(stored, "masses"), _stored_uniform(stored, "h")
    dim = stored.dim

    def block(lattice: LatticeNeighbourhood, *arrays) -> np.ndarray:
        return _density_block(lattice, *arrays,
                              weights=_density_weights(lattice, kern, mass, h, dim),
                              self_term=float(mass * kern.W(0.0, h, dim)))

    return stored.lattice_map(block, kern.support * h, images=images, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class ConsistencyReport:
    """Kernel moments per particle (or per basis site of an infinite net).

    Attributes
    ----------
    zeroth : (n,) float64
        ``sum_j V_j W_ij``; ideal 1.
    first : (n, 3) float64
        ``sum_j V_j (x_j - x_i) W_ij`` (length unit); ideal 0.
    gradient : (n, 3, 3) float64
        ``sum_j V_j (x_j - x_i) (x) grad_i W_ij``; ideal the identity (in
        two dimensions the identity of the plane: its zz entry is 0).
    h : float
        Smoothing length (the largest, where it varies).
    kernel : str
        Kernel name.
    source : str
        ``'net'`` (exact lattice sum) or ``'set'`` (finite set).
    """

    zeroth: np.ndarray
    first: np.ndarray
    gradient: np.ndarray
    h: float
    kernel: str
    source: str
    dim: int = 3

    @property
    def ideal_gradient(self) -> np.ndarray:
        """The gradient matrix a consistent sum gives: the identity of the set's space."""
        return np.diag([1.0] * self.dim + [0.0] * (3 - self.dim))

    @property
    def zeroth_error(self) -> np.ndarray:
        """``|M0 - 1|`` per particle."""
        return np.abs(self.zeroth - 1.0)

    @property
    def first_error(self) -> np.ndarray:
        """``|M1| / h`` per particle (dimensionless)."""
        return np.linalg.norm(self.first, axis=1) / self.h

    @property
    def gradient_error(self) -> np.ndarray:
        """Largest entry of ``|B - I|`` per particle."""
        return np.abs(self.gradient - self.ideal_gradient).max(axis=(1, 2))

    def summary(self) -> dict:
        """Worst and mean errors, as plain Python types."""
        return {
            "kernel": self.kernel,
            "h": self.h,
            "source": self.source,
            "n": int(self.zeroth.size),
            "zeroth_min": float(self.zeroth.min()),
            "zeroth_max": float(self.zeroth.max()),
            "zeroth_error_max": float(self.zeroth_error.max()),
            "first_error_max": float(self.first_error.max()),
            "gradient_error_max": float(self.gradient_error.max()),
            "gradient_error_mean": float(self.gradient_error.mean()),
        }

    def __str__(self) -> str:
        s = self.summary()
        return (
            f"{s['kernel']} at h = {s['h']:.6g} ({s['source']}, {s['n']} particles): "
            f"sum V W in [{s['zeroth_min']:.6f}, {s['zeroth_max']:.6f}], "
            f"max |sum V dx W| / h = {s['first_error_max']:.2e}, "
            f"max |B - I| = {s['gradient_error_max']:.4f}"
        )


def _moments_from_separations(
    separations: list[np.ndarray], volume: float, h: float, kern: Kernel, dim: int = 3
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Moments of each basis site of an infinite net from its neighbour vectors."""
    zeroth, first, gradient = [], [], []
    for dx in separations:  # dx = x_j - x_i, one (k, 3) array per basis site
        r = np.linalg.norm(dx, axis=1)
        w = kern.W(r, h, dim)
        zeroth.append(volume * (kern.W(0.0, h, dim) + w.sum()))
        first.append(volume * (w[:, None] * dx).sum(axis=0))
        grad_i = kern.gradient(-dx, h, dim)  # x_i - x_j = -dx
        gradient.append(volume * np.einsum("ka,kb->ab", dx, grad_i))
    return np.array(zeroth), np.array(first), np.array(gradient)


def _net_h(net: Atoms, h: float | None) -> float:
    if h is not None:
        return validate_positive("h", h)
    return default_h_factor(Net.from_atoms(net)) * nearest_neighbour_distance(net)


def consistency(
    ps_or_net: ParticleSet | Atoms,
    *,
    kernel: str | Kernel = "cubic_spline",
    h: float | None = None,
    periodic: bool | None = None,
    method: str = "auto",
) -> ConsistencyReport:
    """Kernel consistency (moments) of a particle set or an infinite net.

    Parameters
    ----------
    ps_or_net : ParticleSet or ase.Atoms
        A set (finite or periodic; volumes ``V_j`` from the set) or a
        periodic net (an exact lattice sum with ``V_j = V_p``).
    kernel : str or Kernel
        Kernel name.
    h : float, optional
        Smoothing length (length unit). For a set, the set's own ``h`` when
        omitted; for a net, the net's default (h0 for fcc and hcp, 1.5 c for
        cubic, 1.2 x the nearest-neighbour distance otherwise).
    periodic : bool, optional
        For a set: sum over periodic images (default: whether it is periodic).
    method : {'auto', 'tree', 'lattice'}
        For a set: as for :func:`summation_density` (the lattice path needs
        one h and one volume).

    Returns
    -------
    ConsistencyReport
        For a :class:`~ase_sph.store.StoredSet`, one of dask arrays.
    """
    kern = get_kernel(kernel)
    method = validate_method(method)
    if _is_stored(ps_or_net):
        return _stored_consistency(ps_or_net, kern, h, periodic)
    if isinstance(ps_or_net, Atoms):
        net = validate_net(ps_or_net)
        h_value = _net_h(net, h)
        cell = np.asarray(net.cell[:], dtype=np.float64)
        separations = site_separations(cell, net.positions, kern.support * h_value, net.pbc)
        dim = net_dim(net)
        moments = _moments_from_separations(
            separations, volume_per_particle(net), h_value, kern, dim
        )
        return ConsistencyReport(*moments, h=h_value, kernel=kern.name, source="net", dim=dim)
    if not isinstance(ps_or_net, ParticleSet):
        raise InputError(
            f"consistency needs a ParticleSet or a periodic ase.Atoms, got {type(ps_or_net).__name__}"
        )
    ps = ps_or_net
    periodic = _resolve_periodic(ps, periodic)
    dim = ps.dim
    n = len(ps)
    hs = np.full(n, validate_positive("h", h)) if h is not None else np.asarray(ps.h)
    volumes = np.asarray(ps.volumes)
    if method != "tree":
        lattice, volume, one_h, reason = _uniform_lattice(ps, kern, volumes, hs, periodic,
                                                          "volumes or h")
        if lattice is not None:
            sums = _moments_block(lattice, ps.positions, ps.columns["cell_index"],
                                  ps.columns["site"],
                                  weights=_moment_weights(lattice, kern, volume, one_h, dim),
                                  self_term=float(volume * kern.W(0.0, one_h, dim)))
            return _report_from_sums(sums, one_h, kern.name, dim)
        if method == "lattice":
            raise InputError(f"method='lattice' cannot sum over this set: {reason}")
    zeroth = volumes * kern.W(0.0, hs, dim)
    first = np.zeros((n, 3))
    gradient = np.zeros((n, 3, 3))
    uniform_h = is_uniform(hs)
    for chunk in _pairs(ps, kern.support * float(hs.max()), periodic):
        i, j, dx, r = chunk.i, chunk.j, chunk.dx, chunk.r
        h_ij = hs[0] if uniform_h else 0.5 * (hs[i] + hs[j])
        w = kern.W(r, h_ij, dim)
        v_i, v_j = volumes[i], volumes[j]
        zeroth += _accumulate(chunk, v_j * w, v_i * w, n)
        # dx = x_j - x_i points the other way seen from j: the first moment flips.
        for a in range(3):
            first[:, a] += _accumulate(chunk, v_j * w * dx[a], -v_i * w * dx[a], n)
        # (x_j - x_i) (x) grad_i W = -(dW/dr / r) dx (x) dx, the same seen from j.
        with np.errstate(invalid="ignore", divide="ignore"):
            g = np.where(r > 0, -kern.dW_dr(r, h_ij, dim) / r, 0.0)
        for a in range(3):
            for b in range(a, 3):
                term = g * dx[a] * dx[b]
                value = _accumulate(chunk, v_j * term, v_i * term, n)
                gradient[:, a, b] += value
                if b != a:
                    gradient[:, b, a] += value
    return ConsistencyReport(
        zeroth=zeroth, first=first, gradient=gradient,
        h=float(hs.max()) if n else float("nan"), kernel=kern.name, source="set", dim=dim,
    )


def _stored_consistency(stored: Any, kern: Kernel, h: float | None,
                        periodic: bool | None) -> ConsistencyReport:
    images = stored.periodic if periodic is None else bool(periodic)
    if images and not stored.periodic:
        raise InputError("periodic=True needs a periodic set (one with a cell)")
    h_value = validate_positive("h", h) if h is not None else _stored_uniform(stored, "h")
    volume = _stored_uniform(stored, "volume")
    dim = stored.dim

    def block(lattice: LatticeNeighbourhood, *arrays) -> np.ndarray:
        return _moments_block(lattice, *arrays,
                              weights=_moment_weights(lattice, kern, volume, h_value, dim),
                              self_term=float(volume * kern.W(0.0, h_value, dim)))

    sums = stored.lattice_map(block, kern.support * h_value, images=images, dtype=np.float64,
                              tail=(10,))
    return _report_from_sums(sums, h_value, kern.name, dim)


def _markdown_row(cells: list[str]) -> str:
    """One markdown table row; a ``|`` in a cell escaped, as GitHub-flavoured markdown needs."""
    return "| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |"


@dataclass(frozen=True, eq=False)
class HScan:
    """Neighbour counts and consistency errors of an infinite net against h.

    Attributes
    ----------
    lattice, kernel : str
        Net and kernel names.
    spacing : float
        Nearest-neighbour distance (length unit).
    h_over_spacing : (k,) float64
        The h values scanned, over the spacing.
    inclusive, strict : (k,) int64
        Neighbours within the support, counting those on it or not.
    zeroth_error, first_error, gradient_error : (k,) float64
        Worst ``|M0 - 1|``, ``|M1| / h`` and ``|B - I|`` over the basis.
    """

    lattice: str
    kernel: str
    spacing: float
    support: float
    h_over_spacing: np.ndarray
    inclusive: np.ndarray
    strict: np.ndarray
    zeroth: np.ndarray
    zeroth_error: np.ndarray
    first_error: np.ndarray
    gradient_error: np.ndarray

    def _rows(self) -> tuple[list[str], list[list[str]]]:
        header = ["h / spacing", f"support ({self.support:g}h) / spacing", "neighbours (inclusive)",
                  "neighbours (strict)", "sum V W", "max |sum V dx W| / h", "max |B - I|"]
        rows = [
            [f"{x:.3f}", f"{self.support * x:.3f}", str(a), str(b), f"{z:.6f}", f"{f:.1e}",
             f"{g:.4f}"]
            for x, a, b, z, f, g in zip(self.h_over_spacing, self.inclusive, self.strict,
                                        self.zeroth, self.first_error, self.gradient_error)
        ]
        return header, rows

    def to_markdown(self) -> str:
        """Render the scan as a markdown table.

        A ``|`` inside a cell (``max |B - I|``) is escaped as ``\\|``, so that
        it does not split the cell.
        """
        header, rows = self._rows()
        lines = [_markdown_row(header), "|" + "---|" * len(header)]
        lines += [_markdown_row(r) for r in rows]
        return "\n".join(lines)

    def to_text(self) -> str:
        """Render the scan as aligned text."""
        header, rows = self._rows()
        widths = [max(len(x) for x in col) for col in zip(header, *rows)]
        lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths)).rstrip()]
        lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
        return "\n".join(lines)

    _repr_markdown_ = to_markdown

    def __repr__(self) -> str:
        return f"HScan(lattice={self.lattice!r}, kernel={self.kernel!r})\n" + self.to_text()

    def as_dict(self) -> dict:
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self.__dict__.items()}


def scan_h(
    net: Atoms,
    *,
    kernel: str | Kernel = "cubic_spline",
    h_over_spacing: np.ndarray | list[float],
) -> HScan:
    """Scan h for an infinite net: neighbours in the support and consistency errors.

    Parameters
    ----------
    net : ase.Atoms
        A periodic net.
    kernel : str or Kernel
        Kernel name.
    h_over_spacing : sequence of float
        Smoothing lengths over the nearest-neighbour distance.

    Returns
    -------
    HScan
    """
    validate_net(net)
    kern = get_kernel(kernel)
    ratios = np.asarray(h_over_spacing, dtype=np.float64).reshape(-1)
    if ratios.size == 0 or not np.isfinite(ratios).all() or (ratios <= 0).any():
        raise InputError(f"h_over_spacing must be positive finite numbers, got {h_over_spacing!r}")
    spacing = nearest_neighbour_distance(net)
    table = neighbour_shells(net, r_max=kern.support * spacing * float(ratios.max()))
    rows = []
    for ratio in ratios:
        report = consistency(net, kernel=kern, h=ratio * spacing)
        support = kern.support * ratio * spacing
        env = None if table.uniform else 0
        rows.append((
            table.count_within_radius(support, environment=env),
            table.count_within_radius(support, inclusive=False, environment=env),
            float(report.zeroth[np.argmax(report.zeroth_error)]),
            float(report.zeroth_error.max()),
            float(report.first_error.max()),
            float(report.gradient_error.max()),
        ))
    inclusive, strict, zeroth, z_err, f_err, g_err = (np.array(c) for c in zip(*rows))
    return HScan(
        lattice=net_name(net), kernel=kern.name, spacing=spacing, support=kern.support,
        h_over_spacing=ratios, inclusive=inclusive, strict=strict, zeroth=zeroth,
        zeroth_error=z_err, first_error=f_err, gradient_error=g_err,
    )
