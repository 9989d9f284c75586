"""Where the net goes: the default origin of a fill, and commensurate periodic boxes.

Glossary
--------
layer
    The lattice points of one value of a Cartesian coordinate: a net whose
    cell vectors' components along an axis are commensurate has evenly
    spaced layers normal to it (:func:`_layer_period`).
centring
    The shift that puts the widest gap between layers astride a face.
"""

from __future__ import annotations

import numpy as np
from ase import Atoms

from ..domains import AxisBoxDomain, CentredDomain
from ..errors import InputError
from ..lattice.basis import basis_fractions

__all__ = ["check_commensurate", "default_origin"]


def _largest_gap_shift(layers: np.ndarray, period: float) -> float:
    """Shift that puts the widest cyclic gap between layers astride 0 and ``period``."""
    layers = np.unique(np.round(np.mod(layers, period) / period, 12)) * period
    gaps = np.diff(np.concatenate((layers, [layers[0] + period])))
    widest = int(np.argmax(gaps))
    after = layers[(widest + 1) % layers.size]
    return 0.5 * gaps[widest] - after


def _layer_period(values: np.ndarray, scale: float) -> float | None:
    """Spacing d of the 1-d lattice the numbers ``values`` generate, if it is discrete.

    The x_k coordinates of the lattice points are sums of integer multiples
    of ``cell[:, k]``; they form evenly spaced layers only when those numbers
    are commensurate, with d their greatest common divisor.
    """
    nonzero = np.abs(values[np.abs(values) > 1e-12 * scale])
    if nonzero.size == 0:
        return None
    smallest = float(nonzero.min())
    for denominator in range(1, 25):
        d = smallest / denominator
        ratios = nonzero / d
        if np.allclose(ratios, np.round(ratios), rtol=0, atol=1e-9 * ratios.max()):
            return d
    return None


def _cartesian_centring(cell: np.ndarray, fractions: np.ndarray) -> np.ndarray | None:
    """Cartesian shift that centres the net's layers normal to each axis, if it has them."""
    scale = float(np.abs(cell).max())
    basis = fractions @ cell
    shift = np.empty(3)
    for k in range(3):
        period = _layer_period(cell[:, k], scale)
        if period is None:
            return None
        shift[k] = _largest_gap_shift(basis[:, k], period)
    return shift


def _centring_shift(fractions: np.ndarray) -> np.ndarray:
    """Fractional shift that centres the basis layers along each cell axis."""
    return np.array([_largest_gap_shift(fractions[:, axis], 1.0) for axis in range(3)])


def default_origin(domain: object, net: Atoms) -> np.ndarray:
    """Return where the net's cell origin goes when the caller gives none.

    - A domain with a ``center`` (Sphere, Cylinder): a particle sits at the
      centre, so that the set keeps the site symmetry of the net.
    - Any other domain (Box, a user's shape): the cell starts at the
      domain's lower bound, shifted so that the net's layers normal to each
      Cartesian axis sit half a layer spacing inside the lower faces (for
      any cell whose layers are normal to the axes, primitive cells too);
      for a box whose sides are whole multiples of the layer period the
      particles' cells then tile the box exactly (``n * V_p == V``). A net
      without such layers (a rotated cell) is centred along its own cell
      axes instead.
    """
    cell = np.asarray(net.cell[:], dtype=np.float64)
    fractions = basis_fractions(net)
    if isinstance(domain, CentredDomain):
        return np.asarray(domain.center, dtype=np.float64) - fractions[0] @ cell
    lo = np.asarray(getattr(domain, "bounds")[0], dtype=np.float64)
    shift = _cartesian_centring(cell, fractions)
    origin = lo + (shift if shift is not None else _centring_shift(fractions) @ cell)
    if not net.pbc[2]:
        # A two-dimensional net is one layer: it goes into the domain's plane.
        origin[2] = lo[2] - (fractions[0] @ cell)[2]
    return origin


def check_commensurate(net: Atoms, box: AxisBoxDomain) -> None:
    """Raise unless the box's edges are whole numbers of the net's lattice vectors.

    The tolerance is relative: the edges ``hi - lo`` carry the rounding of
    the corners, which grows with their distance from the origin.

    Raises
    ------
    InputError
        If a periodic box would break the lattice at its faces.
    """
    cell = np.asarray(net.cell[:], dtype=np.float64)
    lo, hi = (np.asarray(v, dtype=np.float64) for v in box.axis_box())
    edges = np.diag(hi - lo)
    multiples = np.linalg.solve(cell.T, edges.T).T
    rounding = 8 * np.finfo(float).eps * float(np.abs(np.concatenate([lo, hi])).max())
    tolerance = 1e-9 + rounding / float(np.linalg.norm(cell, axis=1).min())
    deviation = float(np.abs(multiples - np.round(multiples)).max())
    if deviation > tolerance:
        raise InputError(
            "a periodic box must span whole lattice vectors of the net; box edges "
            f"{(hi - lo).tolist()} are {np.round(multiples, 6).tolist()} cells, "
            f"{deviation:.3g} cells off a whole number"
        )
