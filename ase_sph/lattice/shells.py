"""Neighbour shells of an infinite net.

A shell is the set of particles at one distance from a given particle. The
table is computed by a lattice sum over the translations of the periodic
cell, so it is exact and needs no supercell. Lengths are in the unit of the
net (any consistent unit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
from ase import Atoms

from .translations import site_distances
from ..errors import InputError, ShellError, validate_bool, validate_positive, validate_positive_int
from ..errors import validate_tol
from .nets import nearest_neighbour_distance, net_name, spacing_symbol, validate_net

__all__ = ["ShellTable", "neighbour_shells", "DEFAULT_TOL"]

#: Relative tolerance (of the nearest-neighbour distance) within which two
#: distances are one shell, and within which a distance sits *on* a cut-off.
DEFAULT_TOL = 1e-6


def _readonly(array: np.ndarray) -> np.ndarray:
    array = np.array(array)
    array.flags.writeable = False
    return array


@dataclass(frozen=True, eq=False)
class ShellTable:
    """Neighbour shells of every particle of an infinite periodic net.

    Particles of the basis whose shells agree share an *environment*; in the
    named nets all particles do. Where they differ (a two-species or distorted
    cell, a cell whose sites are not equivalent) the table keeps one row of
    counts per environment instead of averaging them.

    Attributes
    ----------
    distances : (k,) float64
        Shell distances, ascending (length unit).
    counts : (e, k) int64
        ``counts[g, s]``: particles at ``distances[s]`` from a particle of
        environment ``g``.
    environments : tuple of tuple of int
        Indices of the basis particles in each environment.
    nn_distance : float
        Nearest-neighbour distance (length unit).
    r_max : float
        The table lists every shell up to this distance.
    tol : float
        Relative tolerance of shell membership and of cut-offs.
    lattice : str
        Registry name of the net, or ``'custom'``.
    symbol : str
        Symbol of the spacing in renderings (``'h0'``, ``'c'``, ``'d_nn'``).
    """

    distances: np.ndarray
    counts: np.ndarray
    environments: tuple[tuple[int, ...], ...]
    nn_distance: float
    r_max: float
    tol: float = DEFAULT_TOL
    lattice: str = "custom"
    symbol: str = field(default="d_nn")

    def __post_init__(self) -> None:
        object.__setattr__(self, "distances", _readonly(self.distances))
        object.__setattr__(self, "counts", _readonly(self.counts))

    def __len__(self) -> int:
        return int(self.distances.size)

    @property
    def uniform(self) -> bool:
        """True when every basis particle has the same shells."""
        return len(self.environments) == 1

    @property
    def ratios(self) -> np.ndarray:
        """Shell distances over the nearest-neighbour distance, (k,) float64."""
        return self.distances / self.nn_distance

    @property
    def count_at(self) -> np.ndarray:
        """Particles at each shell distance, (k,) int64.

        Raises
        ------
        ShellError
            If the basis particles have different environments; use
            :attr:`counts` (one row per environment) or :attr:`mean_count_at`.
        """
        self._require_uniform("count of neighbours per shell")
        return self.counts[0]

    @property
    def count_within(self) -> np.ndarray:
        """Particles within each shell distance, inclusive, (k,) int64."""
        return np.cumsum(self.count_at)

    @property
    def mean_count_at(self) -> np.ndarray:
        """Counts averaged over all basis particles, (k,) float64."""
        weights = np.array([len(e) for e in self.environments], dtype=np.float64)
        return weights @ self.counts / weights.sum()

    def _require_uniform(self, what: str) -> None:
        if not self.uniform:
            raise ShellError(
                f"this net has no single {what}: its particles sit in "
                f"{len(self.environments)} different environments "
                f"(basis sites {', '.join(map(str, map(list, self.environments)))}), "
                "each with its own neighbour counts; ask for the counts of one "
                "environment, or for their average over all particles"
            )

    def count_within_radius(
        self, radius: float, *, inclusive: bool = True, environment: int | None = None
    ) -> int:
        """Return how many neighbours lie within ``radius`` of a particle.

        Parameters
        ----------
        radius : float
            Cut-off (length unit), for example the kernel support ``2 h``.
        inclusive : bool
            Count the neighbours *at* ``radius`` (within the relative
            tolerance) too, as the source's "within the distance 2h" does.
            With ``False`` only those strictly inside, where a kernel that
            vanishes at its support gives a non-zero weight.
        environment : int, optional
            Which environment's particles; needed only when the table is not
            :attr:`uniform`.

        Raises
        ------
        InputError
            If ``radius`` is not positive and finite.
        ShellError
            If ``radius`` lies beyond :attr:`r_max`, or the environment is
            ambiguous or out of range.
        """
        radius = validate_positive("radius", radius)
        inclusive = validate_bool("inclusive", inclusive)
        if radius > self.r_max * (1.0 + self.tol):
            raise ShellError(
                f"radius {radius!r} lies beyond this table's r_max {self.r_max!r}; "
                "build the table with a larger r_max"
            )
        if environment is None:
            self._require_uniform("count of neighbours within a radius")
            environment = 0
        if not 0 <= environment < len(self.environments):
            raise ShellError(
                f"environment must be in 0..{len(self.environments) - 1}, got {environment!r}"
            )
        margin = self.tol * self.nn_distance
        if inclusive:
            selected = self.distances <= radius + margin
        else:
            selected = self.distances < radius - margin
        return int(self.counts[environment][selected].sum())

    def distance_labels(self) -> list[str]:
        """Return each shell distance as the source writes it, e.g. ``'sqrt(2) h0'``."""
        return [_symbolic(r, self.symbol) for r in self.ratios]

    def _columns(self) -> tuple[list[str], list[list[str]]]:
        header = ["distance d", "d", "particles at distance d", "particles within distance d"]
        if not self.uniform:
            header = header[:2]
            for env in self.environments:
                sites = ",".join(map(str, env))
                header += [f"at d (sites {sites})", f"within d (sites {sites})"]
        rows = []
        for s, (label, dist) in enumerate(zip(self.distance_labels(), self.distances)):
            row = [label, f"{dist:.6g}"]
            for g in range(len(self.environments)):
                row += [str(self.counts[g, s]), str(self.counts[g, : s + 1].sum())]
            rows.append(row)
        return header, rows

    def to_text(self) -> str:
        """Render the table as aligned plain text, in the layout of the source."""
        header, rows = self._columns()
        widths = [max(len(x) for x in col) for col in zip(header, *rows)]
        lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths)).rstrip()]
        lines.append("  ".join("-" * w for w in widths))
        for row in rows:
            lines.append("  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip())
        return "\n".join(lines)

    def to_markdown(self) -> str:
        """Render the table as a GitHub-flavoured markdown table."""
        header, rows = self._columns()
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        lines += ["| " + " | ".join(row) + " |" for row in rows]
        return "\n".join(lines)

    _repr_markdown_ = to_markdown

    def __repr__(self) -> str:
        head = (
            f"ShellTable(lattice={self.lattice!r}, nn_distance={self.nn_distance:.6g}, "
            f"shells={len(self)}, r_max={self.r_max:.6g}, "
            f"environments={len(self.environments)})"
        )
        return head + "\n" + self.to_text()

    def as_dict(self) -> dict:
        """Return the table as plain Python types, ready for JSON."""
        return {
            "lattice": self.lattice,
            "nn_distance": self.nn_distance,
            "r_max": self.r_max,
            "tol": self.tol,
            "distances": self.distances.tolist(),
            "ratios": self.ratios.tolist(),
            "labels": self.distance_labels(),
            "environments": [list(e) for e in self.environments],
            "count_at": self.counts.tolist(),
            "count_within": np.cumsum(self.counts, axis=1).tolist(),
        }


def _symbolic(ratio: float, symbol: str) -> str:
    """Write ``ratio * symbol`` as ``k sqrt(m) symbol`` when ratio**2 is a small rational."""
    square = ratio * ratio
    frac = Fraction(square).limit_denominator(12)
    if abs(float(frac) - square) > 1e-7 * square:
        return f"{ratio:.6g} {symbol}"
    if frac.denominator != 1:
        return f"sqrt({frac.numerator}/{frac.denominator}) {symbol}"
    whole, rest = 1, frac.numerator
    for k in range(int(math.isqrt(rest)), 1, -1):
        if rest % (k * k) == 0:
            whole, rest = k, rest // (k * k)
            break
    parts = ([str(whole)] if whole != 1 else []) + ([f"sqrt({rest})"] if rest != 1 else [])
    return " ".join(parts + [symbol])


def _group(distances: list[np.ndarray], gap: float) -> tuple[np.ndarray, np.ndarray]:
    """Group the sites' distances into shells; return shell distances and counts."""
    values = np.concatenate(distances)
    sites = np.repeat(np.arange(len(distances)), [d.size for d in distances])
    order = np.argsort(values, kind="stable")
    values, sites = values[order], sites[order]
    shell = np.concatenate(([0], np.cumsum(np.diff(values) > gap)))
    n_shells = int(shell[-1]) + 1 if values.size else 0
    # Mean distance of each shell. Not divided in place: numpy's stubs type
    # every bincount as integer, even the weighted (float64) sum.
    shell_sums = np.bincount(shell, weights=values, minlength=n_shells)
    shell_distances = shell_sums / np.maximum(np.bincount(shell, minlength=n_shells), 1)
    counts = np.zeros((len(distances), n_shells), dtype=np.int64)
    np.add.at(counts, (sites, shell), 1)
    return shell_distances, counts


def _environments(counts: np.ndarray) -> tuple[np.ndarray, tuple[tuple[int, ...], ...]]:
    """Merge identical rows; keep the first-seen order of environments."""
    unique, first, inverse = np.unique(counts, axis=0, return_index=True, return_inverse=True)
    inverse = np.asarray(inverse).reshape(-1)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    groups = tuple(
        tuple(int(i) for i in np.flatnonzero(rank[inverse] == g)) for g in range(order.size)
    )
    return unique[order], groups


def neighbour_shells(
    net: Atoms,
    *,
    r_max: float | None = None,
    n_shells: int | None = None,
    tol: float = DEFAULT_TOL,
) -> ShellTable:
    """Compute the neighbour shells of an infinite periodic net.

    Parameters
    ----------
    net : ase.Atoms
        Any periodic net (the named nets or a user's cell).
    r_max : float, optional
        List every shell up to this distance (length unit), inclusive.
    n_shells : int, optional
        List the first ``n_shells`` shells. With ``r_max`` as well, the table
        stops at whichever comes first. With neither, 5 shells.
    tol : float
        Relative tolerance (of the nearest-neighbour distance): distances
        closer than this are one shell, and a shell within it of ``r_max`` is
        included.

    Returns
    -------
    ShellTable

    Raises
    ------
    InputError
        If ``r_max``, ``n_shells`` or ``tol`` is out of range.
    NetError
        If ``net`` is not a valid periodic net.

    Examples
    --------
    The cubic net at 3c: 30 particles at that distance, 122 within it (the
    reference text's table says 98).

    >>> import ase_sph
    >>> table = neighbour_shells(ase_sph.net("cubic", spacing=1.0), r_max=3.0)
    >>> table.counts[0].tolist()
    [6, 12, 8, 6, 24, 24, 12, 30]
    >>> int(table.count_within[-1])
    122
    """
    validate_net(net)
    tol = validate_tol(tol)
    if r_max is not None:
        r_max = validate_positive("r_max", r_max)
    if n_shells is not None:
        n_shells = validate_positive_int("n_shells", n_shells)
    elif r_max is None:
        n_shells = 5

    cell = np.asarray(net.cell[:], dtype=np.float64)
    positions = np.asarray(net.positions, dtype=np.float64)
    nn = nearest_neighbour_distance(net)
    gap = tol * nn

    if r_max is not None:
        radius = r_max + gap
        distances, counts = _group(site_distances(cell, positions, radius, net.pbc), gap)
    else:
        # Without r_max, n_shells was given or defaulted to 5 above.
        assert n_shells is not None
        radius = 2.0 * nn
        while True:
            distances, counts = _group(site_distances(cell, positions, radius, net.pbc), gap)
            # The last wanted shell must lie clear of the enumeration's edge,
            # so that no image in its tolerance window was cut off.
            if distances.size > n_shells or (
                distances.size == n_shells and distances[-1] <= radius - 2 * gap
            ):
                break
            radius *= 1.5
    if n_shells is not None and distances.size > n_shells:
        distances, counts = distances[:n_shells], counts[:, :n_shells]
    if r_max is None:
        r_max = float(distances[-1])
    counts, environments = _environments(counts)
    return ShellTable(
        distances=distances,
        counts=counts,
        environments=environments,
        nn_distance=nn,
        r_max=float(r_max),
        tol=tol,
        lattice=net_name(net),
        symbol=spacing_symbol(net),
    )
