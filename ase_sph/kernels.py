"""SPH smoothing kernels with one signature.

Every kernel is ``W(r, h) = sigma_d / h**d * w(r / h)`` with a dimensionless
shape ``w(q)`` that vanishes for ``q >= support``. ``h`` is always the
smoothing length in the kernel's own convention below, and ``support * h``
the radius beyond which W is zero:

============== ========= ==========================================
kernel          support   convention and source
============== ========= ==========================================
cubic_spline    2h        M4 B-spline, Monaghan & Lattanzio (1985),
                          Monaghan (1992); ase_sph's default (2h)
quintic_spline  3h        M6 B-spline, Morris (1996); support 3h
wendland_c2     2h        Wendland (1995); Dehnen & Aly (2012) write
wendland_c4     2h        it with the support radius H = 2h: the
wendland_c6     2h        constants there are divided by 2**d here
lucy            2h        Lucy (1977) quartic; LAMMPS's SPH package
                          calls the support radius itself "h":
                          h_lammps = 2 h (see :meth:`Kernel.to_lammps_h`)
lammps_quadric  2h        (1 - (r/H)^2)^4, H = 2h: the kernel LAMMPS's
                          ``pair_style sph/rhosum`` actually sums in 2d
                          and 3d (its Lucy lines are commented out in
                          src/SPH/pair_sph_rhosum.cpp)
============== ========= ==========================================

The Wendland shapes are the 3-dimensional ones (positive definite in 1, 2
and 3 dimensions) in every dimension, with the 1- and 2-dimensional
normalisation computed for them. Lengths in any consistent unit; W in
1 / length**d.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike

from .errors import InputError, validate_positive

__all__ = ["Kernel", "MAX_H_POWER", "get_kernel", "kernel_names", "KERNELS",
           "validate_smoothing_length"]

Shape = Callable[[np.ndarray], np.ndarray]

#: The highest power of h a kernel divides by: dW/dr in three dimensions, 1 / h**4.
MAX_H_POWER = 4


def _normalisation(sigma: float, h: np.ndarray, power: int) -> np.ndarray:
    """``sigma / h**power``, with float64's overflow and underflow left to the caller."""
    with np.errstate(over="ignore", under="ignore", divide="ignore"):
        return sigma / h**power


def _validate_h(h: object, sigma: float, power: int) -> np.ndarray:
    """h as float64 if positive, finite, and ``sigma / h**power`` finite and positive.

    An h of 1e-200 made h**3 underflow to 0 (W = inf * 0 = NaN), one of 1e308
    overflow to inf (W = 0 everywhere): neither has a normalisation.
    """
    values = np.asarray(h, dtype=np.float64)
    if not (np.isfinite(values).all() and (values > 0).all()):
        raise InputError(f"h must be positive finite numbers, got {h!r:.80}")
    norm = _normalisation(sigma, values, power)
    bad = ~(np.isfinite(norm) & (norm > 0))
    if bad.any():
        first = float(values[bad].reshape(-1)[0])
        raise InputError(f"h={first!r} has no kernel normalisation in float64: sigma / h**{power} "
                         f"= {float(norm[bad].reshape(-1)[0]):g}; give h in a unit near the "
                         "particle spacing")
    return values


def validate_smoothing_length(name: str, h: object) -> float:
    """Return ``h`` (length unit) if every kernel can be evaluated with it.

    Parameters
    ----------
    name : str
        How the caller's parameter is named in the message (``"h"``, or
        ``"h = h_factor * spacing"``).
    h : float
        The smoothing length.

    Raises
    ------
    InputError
        If h is not positive and finite, or ``1 / h**MAX_H_POWER`` (the
        normalisation of dW/dr in 3 dimensions, up to the kernel's constant)
        overflows or underflows float64: about h < 1e-77 or h > 1e77.
    """
    value = validate_positive(name, h)
    norm = float(_normalisation(1.0, np.asarray(value, dtype=np.float64), MAX_H_POWER))
    # Normal, not just positive: a subnormal 1 / h**4 has lost its precision.
    if not (math.isfinite(norm) and norm >= np.finfo(np.float64).tiny):
        raise InputError(f"{name} = {value!r} has no kernel normalisation in float64: "
                         f"1 / h**{MAX_H_POWER} = {norm:g}; give lengths in a unit near "
                         "the particle spacing")
    return value


def _validate_q(q: ArrayLike) -> np.ndarray:
    values = np.asarray(q, dtype=np.float64)
    if np.isnan(values).any() or (values < 0).any():
        raise InputError("r and q = r / h must be non-negative numbers (distances), got "
                         f"{values[np.isnan(values) | (values < 0)].reshape(-1)[:3].tolist()}")
    return values


def _validate_dim(dim: object) -> int:
    if dim not in (1, 2, 3) or isinstance(dim, bool):
        raise InputError(f"dim must be 1, 2 or 3, got {dim!r}")
    return int(dim)


@dataclass(frozen=True)
class Kernel:
    """An SPH kernel: shape, derivative, normalisation and support.

    Attributes
    ----------
    name : str
        Registry name.
    support : float
        Support radius over h: W(r, h) = 0 for r >= support * h.
    sigma : tuple of float
        Normalisation in 1, 2 and 3 dimensions (``sigma[d - 1]``).
    shape : callable
        ``w(q)`` for q >= 0 (zero beyond the support).
    shape_derivative : callable
        ``dw/dq``.
    reference : str
        Where the kernel and its constants come from.
    """

    name: str
    support: float
    sigma: tuple[float, float, float]
    shape: Shape
    shape_derivative: Shape
    reference: str

    def w(self, q: ArrayLike) -> np.ndarray:
        """Dimensionless shape w(q), q = r / h >= 0.

        Raises
        ------
        InputError
            If some q is negative or NaN.
        """
        return self.shape(_validate_q(q))

    def dw(self, q: ArrayLike) -> np.ndarray:
        """Derivative dw/dq of the shape (q >= 0, as for :meth:`w`)."""
        return self.shape_derivative(_validate_q(q))

    def W(self, r: ArrayLike, h: float | np.ndarray, dim: int = 3) -> np.ndarray:
        """Kernel value ``sigma_d / h**d * w(r / h)`` (1 / length**d).

        Raises
        ------
        InputError
            If some h is not positive and finite, or gives no finite positive
            ``sigma / h**dim`` (h = 1e-200: h**3 underflows), or some r is negative.
        """
        dim = _validate_dim(dim)
        h = _validate_h(h, self.sigma[dim - 1], dim)
        return self.sigma[dim - 1] / h**dim * self.w(np.asarray(r, dtype=np.float64) / h)

    def dW_dr(self, r: ArrayLike, h: float | np.ndarray, dim: int = 3) -> np.ndarray:
        """Radial derivative ``sigma_d / h**(d+1) * w'(r / h)`` (1 / length**(d+1))."""
        dim = _validate_dim(dim)
        h = _validate_h(h, self.sigma[dim - 1], dim + 1)
        return self.sigma[dim - 1] / h ** (dim + 1) * self.dw(np.asarray(r, dtype=np.float64) / h)

    def gradient(self, dx: ArrayLike, h: float | np.ndarray, dim: int = 3) -> np.ndarray:
        """Gradient of W with respect to x_i, for separations ``dx = x_i - x_j``.

        Parameters
        ----------
        dx : (..., dim) float64
            Separation vectors x_i - x_j (length unit).
        h : float or (...,) float64
            Smoothing lengths.

        Returns
        -------
        (..., dim) float64
            ``dW/dr * dx / r``; zero at r = 0.
        """
        dx = np.asarray(dx, dtype=np.float64)
        r = np.linalg.norm(dx, axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            factor = np.where(r > 0, self.dW_dr(r, h, dim) / r, 0.0)
        return factor[..., None] * dx

    def support_radius(self, h: float) -> float:
        """Radius beyond which W vanishes, ``support * h`` (length unit)."""
        return self.support * validate_positive("h", h)

    def h_for_support(self, radius: float) -> float:
        """Smoothing length whose support radius is ``radius``."""
        return validate_positive("radius", radius) / self.support

    def to_lammps_h(self, h: float) -> float:
        """LAMMPS's SPH "h" (the support radius of its kernels) for this h."""
        return self.support_radius(h)

    def W0(self, h: float, dim: int = 3) -> float:
        """W(0, h), the self contribution."""
        return float(self.W(0.0, h, dim))

    def __repr__(self) -> str:
        return f"Kernel({self.name!r}, support={self.support:g}h)"


def _piece(q, lo, hi, value):
    return np.where((q >= lo) & (q < hi), value, 0.0)


# --- M4 cubic spline --------------------------------------------------------
def _m4(q):
    a = np.clip(1.0 - q, 0.0, None)
    b = np.clip(2.0 - q, 0.0, None)
    return 0.25 * b**3 - a**3


def _m4_d(q):
    a = np.clip(1.0 - q, 0.0, None)
    b = np.clip(2.0 - q, 0.0, None)
    return -0.75 * b**2 + 3.0 * a**2


# --- M6 quintic spline ------------------------------------------------------
def _m6(q):
    a, b, c = (np.clip(k - q, 0.0, None) for k in (1.0, 2.0, 3.0))
    return c**5 - 6.0 * b**5 + 15.0 * a**5


def _m6_d(q):
    a, b, c = (np.clip(k - q, 0.0, None) for k in (1.0, 2.0, 3.0))
    return -5.0 * c**4 + 30.0 * b**4 - 75.0 * a**4


# --- Wendland, written with s = q / 2 in [0, 1] ------------------------------
# The return type is spelled out as a pair: KERNELS unpacks it into Kernel's
# shape and shape_derivative, and only a fixed-length tuple lets mypy match
# the arguments that follow it.
def _wendland(poly: Shape, dpoly: Shape, power: int) -> tuple[Shape, Shape]:
    """Shape ``(1 - s)**power * poly(s)`` and its derivative in q, s = q / 2."""

    def shape(q: np.ndarray) -> np.ndarray:
        s = np.clip(q / 2.0, 0.0, 1.0)
        return (1.0 - s) ** power * poly(s)

    def derivative(q: np.ndarray) -> np.ndarray:
        s = np.clip(q / 2.0, 0.0, 1.0)
        ds = -power * (1.0 - s) ** (power - 1) * poly(s) + (1.0 - s) ** power * dpoly(s)
        return 0.5 * ds

    return shape, derivative


_wc2 = _wendland(lambda s: 1.0 + 4.0 * s, lambda s: 4.0 + 0.0 * s, 4)
_wc4 = _wendland(lambda s: 1.0 + 6.0 * s + 35.0 / 3.0 * s**2, lambda s: 6.0 + 70.0 / 3.0 * s, 6)
_wc6 = _wendland(
    lambda s: 1.0 + 8.0 * s + 25.0 * s**2 + 32.0 * s**3,
    lambda s: 8.0 + 50.0 * s + 96.0 * s**2,
    8,
)
# Lucy (1977): (1 + 3s)(1 - s)^3, s = r / H, H = 2h the support radius.
_lucy = _wendland(lambda s: 1.0 + 3.0 * s, lambda s: 3.0 + 0.0 * s, 3)


def _quadric(q):
    s2 = np.clip(q / 2.0, 0.0, 1.0) ** 2
    return (1.0 - s2) ** 4


def _quadric_d(q):
    s = np.clip(q / 2.0, 0.0, 1.0)
    # d/dq (1 - s^2)^4 with s = q / 2.
    return 0.5 * -8.0 * s * (1.0 - s * s) ** 3


def _support_form(sigma_h: tuple[float, float, float]) -> tuple[float, float, float]:
    """Constants given for W = sigma / H**d f(r / H), H = 2h, rewritten for h."""
    return tuple(s / 2.0**d for d, s in zip((1, 2, 3), sigma_h))  # type: ignore[return-value]


KERNELS: dict[str, Kernel] = {
    k.name: k
    for k in (
        Kernel("cubic_spline", 2.0, (2.0 / 3.0, 10.0 / (7.0 * math.pi), 1.0 / math.pi),
               _m4, _m4_d, "Monaghan & Lattanzio (1985), A&A 149, 135; Monaghan (1992)"),
        Kernel("quintic_spline", 3.0,
               (1.0 / 120.0, 7.0 / (478.0 * math.pi), 1.0 / (120.0 * math.pi)),
               _m6, _m6_d, "Morris, Fox & Zhu (1997), J. Comput. Phys. 136, 214"),
        Kernel("wendland_c2", 2.0,
               _support_form((3.0 / 2.0, 7.0 / math.pi, 21.0 / (2.0 * math.pi))),
               *_wc2, "Wendland (1995); Dehnen & Aly (2012), MNRAS 425, 1068, table 1"),
        Kernel("wendland_c4", 2.0,
               _support_form((27.0 / 16.0, 9.0 / math.pi, 495.0 / (32.0 * math.pi))),
               *_wc4, "Wendland (1995); Dehnen & Aly (2012), MNRAS 425, 1068, table 1"),
        Kernel("wendland_c6", 2.0,
               _support_form((15.0 / 8.0, 78.0 / (7.0 * math.pi), 1365.0 / (64.0 * math.pi))),
               *_wc6, "Wendland (1995); Dehnen & Aly (2012), MNRAS 425, 1068, table 1"),
        Kernel("lucy", 2.0,
               _support_form((5.0 / 4.0, 5.0 / math.pi, 105.0 / (16.0 * math.pi))),
               *_lucy, "Lucy (1977), AJ 82, 1013; the LAMMPS SPH package's force kernel"),
        # 3d: 1 / (4 pi * 128/3465) = 3465 / (512 pi) = 2.1541870227...,
        # LAMMPS's own constant; 2d: 5 / pi; 1d: 315 / 256.
        Kernel("lammps_quadric", 2.0,
               _support_form((315.0 / 256.0, 5.0 / math.pi, 3465.0 / (512.0 * math.pi))),
               _quadric, _quadric_d, "LAMMPS src/SPH/pair_sph_rhosum.cpp (quadric kernel)"),
    )
}


def kernel_names() -> tuple[str, ...]:
    """Names accepted by :func:`get_kernel`."""
    return tuple(KERNELS)


def get_kernel(kernel: str | Kernel) -> Kernel:
    """Return a kernel by name (a :class:`Kernel` passes through).

    Raises
    ------
    InputError
        If the name is unknown; the message lists the known names.
    """
    if isinstance(kernel, Kernel):
        return kernel
    try:
        return KERNELS[kernel]
    except (KeyError, TypeError):
        known = ", ".join(repr(k) for k in KERNELS)
        raise InputError(f"unknown kernel {kernel!r}; known kernels: {known}") from None
