"""Independent reference computations for the tests.

Nothing here calls ase_sph's lattice sums: shells come from ASE's own
``Atoms.repeat`` and plain distances, or from counting integer vectors.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from ase import Atoms


def brute_force_shells(atoms: Atoms, radius: float, rel: float = 1e-6):
    """Return, per basis site, [(distance, count), ...] of shells within radius.

    Builds a supercell with ``Atoms.repeat`` whose central copy of the cell
    lies at least ``radius`` inside every face, measures every distance, and
    splits the sorted distances where they jump by more than ``rel * radius``.
    """
    cell = np.asarray(atoms.cell[:])
    recip = np.linalg.norm(np.linalg.inv(cell), axis=0)
    reps = [2 * math.ceil(radius * r) + 3 for r in recip]
    big = atoms.repeat(reps)
    centre_shift = np.array([r // 2 for r in reps]) @ cell
    result = []
    for site in atoms.positions + centre_shift:
        d = np.sort(np.linalg.norm(big.positions - site, axis=1))
        d = d[(d > 1e-9 * radius) & (d <= radius * (1 + rel))]
        shells: list[list[float]] = []
        for value in d:
            if shells and value - shells[-1][-1] <= rel * radius:
                shells[-1].append(value)
            else:
                shells.append([value])
        result.append([(float(np.mean(s)), len(s)) for s in shells])
    return result


def integer_shells(members, max_norm: int):
    """Count integer vectors v != 0 with |v|^2 <= max_norm that satisfy members(v).

    Returns a dict {|v|^2: count}.
    """
    bound = math.isqrt(max_norm)
    counts: dict[int, int] = {}
    for v in itertools.product(range(-bound, bound + 1), repeat=3):
        norm = v[0] ** 2 + v[1] ** 2 + v[2] ** 2
        if 0 < norm <= max_norm and members(v):
            counts[norm] = counts.get(norm, 0) + 1
    return counts


class UserBall:
    """A user's ball: contains, volume and bounds only (no dim, no intervals).

    The shape a user would write, so fills take the filtering path.
    """

    def __init__(self, center, radius):
        self.c, self.r = np.asarray(center, dtype=float), float(radius)

    @property
    def volume(self):
        return 4.0 / 3.0 * math.pi * self.r**3

    @property
    def bounds(self):
        return self.c - self.r, self.c + self.r

    def contains(self, points):
        return ((np.asarray(points) - self.c) ** 2).sum(axis=1) <= self.r**2



def separated_faces(faces, count):
    """Indices of ``count`` faces no two of which share a vertex (holes to punch in a mesh)."""
    used, chosen = set(), []
    for k, face in enumerate(faces):
        if not used & set(face.tolist()):
            chosen.append(k)
            used |= set(face.tolist())
        if len(chosen) == count:
            break
    return np.array(chosen)


def lattice_candidates(domain, atoms: Atoms, origin):
    """Keys (n0, n1, n2, site) and positions of every lattice point around ``domain``.

    Every cell of the net placed at ``origin`` within three cells of the
    domain's bounds is enumerated.
    """
    from ase_sph.lattice.basis import basis_fractions

    cell = np.asarray(atoms.cell[:], dtype=np.float64)
    origin = np.asarray(origin, dtype=np.float64)
    lo, hi = (np.asarray(v, dtype=np.float64) for v in domain.bounds)
    corners = np.array(list(itertools.product(*zip(lo, hi))))
    f = np.linalg.solve(cell.T, (corners - origin).T).T
    ranges = [np.arange(math.floor(f[:, k].min()) - 3, math.ceil(f[:, k].max()) + 4)
              for k in range(3)]
    n = np.stack(np.meshgrid(*ranges, indexing="ij"), axis=-1).reshape(-1, 3)
    fractions = basis_fractions(atoms)
    keys = np.concatenate([np.column_stack([n, np.full(len(n), b)]) for b in range(len(fractions))])
    points = np.concatenate([origin + (n + fb) @ cell for fb in fractions])
    return keys, points


def kept_lattice_points(domain, atoms: Atoms, origin, reach: float):
    """Keys (n0, n1, n2, site) and positions of every lattice point within ``reach`` of ``domain``.

    A candidate (:func:`lattice_candidates`) is kept when its signed
    distance is at most ``reach`` (the fill's boundary rule, reach = tol *
    spacing).
    """
    keys, points = lattice_candidates(domain, atoms, origin)
    keep = np.asarray(domain.signed_distance(points)) <= reach
    return keys[keep], points[keep]


def rotated_net(name: str, spacing: float = 1.0) -> Atoms:
    """A named net turned 23 degrees about (1, 2, 3), cell and all: axis-aligned no more."""
    import ase_sph

    atoms = ase_sph.net(name, spacing=spacing).copy()
    atoms.rotate(23.0, (1, 2, 3), rotate_cell=True)
    return atoms


def named_nets() -> dict:
    """Builders of the nets the fill tests cover, spacing 1: the named nets and a turned fcc."""
    import ase_sph

    nets = {name: (lambda name=name: ase_sph.net(name, spacing=1.0))
            for name in ("fcc", "hcp", "cubic", "bcc")}
    nets["rotated-fcc"] = lambda: rotated_net("fcc")
    return nets
