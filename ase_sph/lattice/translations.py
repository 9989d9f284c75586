"""Lattice sums over the translations of a periodic cell.

The one place that enumerates lattice translations, so that the nearest-
neighbour distance, the shell tables and (later) the kernel lattice sums all
see the same, complete set of images.
"""

from __future__ import annotations

import numpy as np

from ..errors import MemoryLimitError, NetError

#: Lattice translations a sum may enumerate: about 1 GiB of temporaries for
#: a small basis. A larger request is refused before anything is allocated.
MAX_TRANSLATIONS = 8_000_000

# Two particles closer than this fraction of the cell's length scale are taken
# to sit on the same point, which no SPH net can hold.
_COINCIDENCE = 1e-9


def translations(cell: np.ndarray, radius: float, periodic: object = None) -> np.ndarray:
    """Return every lattice translation needed to reach ``radius``.

    Parameters
    ----------
    cell : (3, 3) float64
        Cell vectors as rows, in any length unit.
    radius : float
        Largest separation of interest, in the unit of ``cell``.
    periodic : (3,) bool, optional
        Which cell vectors repeat (default all): a two-dimensional net has
        ``(True, True, False)`` and no images along its third vector.

    Returns
    -------
    (m, 3) float64
        Translations ``n @ cell`` for integer ``n``; together with basis
        positions wrapped into the cell they reach every image within
        ``radius`` of every basis particle.
    """
    # A vector of length <= radius has fractional coordinate k bounded by
    # radius * |b_k|, b_k the k-th reciprocal vector (column k of inv(cell)).
    # Wrapped basis differences add less than one cell in each direction.
    with np.errstate(over="ignore", invalid="ignore"):
        reach = radius * np.linalg.norm(np.linalg.inv(cell), axis=0)
        reach = np.where(repeats(periodic), reach, -1.0)
        # Counted in floats: a huge radius must not overflow int64 on the way.
        count = float(np.prod(2.0 * (np.ceil(reach) + 1.0) + 1.0))
    if not np.isfinite(count) or count > MAX_TRANSLATIONS:
        raise MemoryLimitError(
            f"a lattice sum to r = {radius:.6g} over this cell (shortest vector "
            f"{float(np.linalg.norm(cell, axis=1).min()):.6g}) needs about {count:.3g} lattice "
            f"translations, more than {MAX_TRANSLATIONS:,}; use a smaller radius (or h)"
        )
    nmax = np.ceil(reach).astype(np.int64) + 1
    nmax[reach < 0] = 0
    axes = [np.arange(-n, n + 1) for n in nmax]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return grid.astype(np.float64) @ cell


def repeats(periodic: object) -> np.ndarray:
    """``periodic`` as a (3,) bool array; None means periodic along every vector."""
    if periodic is None:
        return np.ones(3, dtype=bool)
    return np.asarray(periodic, dtype=bool).reshape(3)


def wrapped_positions(cell: np.ndarray, positions: np.ndarray,
                      periodic: object = None) -> np.ndarray:
    """Return ``positions`` moved into the cell by whole lattice vectors.

    Only along the periodic vectors: a two-dimensional net keeps its plane.
    """
    fractional = np.linalg.solve(cell.T, positions.T).T
    shift = np.where(repeats(periodic), np.floor(fractional), 0.0)
    return (fractional - shift) @ cell


def site_separations(
    cell: np.ndarray, positions: np.ndarray, radius: float, periodic: object = None
) -> list[np.ndarray]:
    """Return, for each basis particle, its neighbours' separation vectors.

    Parameters
    ----------
    cell : (3, 3) float64
        Cell vectors as rows.
    positions : (s, 3) float64
        Basis particles, in the unit of ``cell``.
    radius : float
        Neighbours farther than this are left out.
    periodic : (3,) bool, optional
        Which cell vectors repeat (default all).

    Returns
    -------
    list of (k_i, 3) float64
        Entry ``i`` holds ``r_j + T - r_i`` for every image within ``radius``
        of basis particle ``i``, the particle itself excluded, sorted by
        length.

    Raises
    ------
    NetError
        If two particles of the net coincide.
    """
    basis = wrapped_positions(cell, positions, periodic)
    shifts = translations(cell, radius, periodic)
    images = (basis[None, :, :] + shifts[:, None, :]).reshape(-1, 3)
    scale = float(np.abs(cell).max())
    result = []
    for i, site in enumerate(basis):
        vectors = images - site
        lengths = np.linalg.norm(vectors, axis=1)
        close = lengths <= radius
        vectors, lengths = vectors[close], lengths[close]
        coincident = lengths <= _COINCIDENCE * scale
        if coincident.sum() > 1:
            raise NetError(
                f"particle {i} of the net coincides with another particle "
                "(or an image of one); a net needs distinct points"
            )
        order = np.argsort(lengths[~coincident], kind="stable")
        result.append(vectors[~coincident][order])
    return result


def site_distances(
    cell: np.ndarray, positions: np.ndarray, radius: float, periodic: object = None
) -> list[np.ndarray]:
    """Return, for each basis particle, the sorted distances to its neighbours.

    See :func:`site_separations`; this keeps only the lengths.
    """
    return [
        np.linalg.norm(v, axis=1)
        for v in site_separations(cell, positions, radius, periodic)
    ]


def periodic_images(
    positions: np.ndarray, cell: np.ndarray, reach: float, periodic: object = None
) -> tuple[np.ndarray, np.ndarray]:
    """Periodic images of a set's particles within ``reach`` of the set.

    Parameters
    ----------
    positions : (n, 3) float64
        The particles of one periodic cell (anywhere in space).
    cell : (3, 3) float64
        The periodic cell, vectors as rows.
    reach : float
        Images farther than this outside the particles' bounding box are
        left out.
    periodic : (3,) bool, optional
        Which cell vectors repeat (default all).

    Returns
    -------
    images : (m, 3) float64
        Image positions; the first n are the particles themselves, unshifted.
    owner : (m,) int64
        The particle each image is a copy of.
    """
    shifts = translations(cell, reach, periodic)
    # The zero shift first, so that image k < n is particle k itself.
    shifts = shifts[np.argsort(np.linalg.norm(shifts, axis=1), kind="stable")]
    images = (positions[None, :, :] + shifts[:, None, :]).reshape(-1, 3)
    owner = np.tile(np.arange(len(positions)), shifts.shape[0])
    lo = positions.min(axis=0) - reach
    hi = positions.max(axis=0) + reach
    near = ((images >= lo) & (images <= hi)).all(axis=1)
    return images[near], owner[near]
