"""One contract every kernel must meet; each kernel's tests subclass it."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from ase_sph import InputError
from ase_sph.kernels import KERNELS, Kernel, get_kernel, kernel_names

MEASURE = {1: lambda q: 2.0, 2: lambda q: 2.0 * math.pi * q, 3: lambda q: 4.0 * math.pi * q * q}


class KernelContract:
    """Subclasses set ``name``, ``support``, ``w0`` (the shape at q = 0) and
    ``breakpoints`` (q where the piecewise polynomial changes)."""

    name: str
    support: float
    w0: float
    breakpoints: tuple[float, ...] = ()

    @pytest.fixture
    def kernel(self) -> Kernel:
        return get_kernel(self.name)

    def test_support(self, kernel):
        assert kernel.support == self.support
        assert kernel.support_radius(0.5) == pytest.approx(0.5 * self.support)
        assert kernel.h_for_support(2.0) == pytest.approx(2.0 / self.support)

    @pytest.mark.parametrize("dim", [1, 2, 3])
    @pytest.mark.parametrize("h", [1.0, 0.37])
    def test_normalised(self, kernel, dim, h):
        # Integrate W(r, h) over r in d dimensions with scipy's adaptive quadrature.
        points = [b * h for b in self.breakpoints]
        value, error = quad(
            lambda r: float(kernel.W(r, h, dim)) * MEASURE[dim](r),
            0.0, self.support * h, points=points or None, epsabs=1e-13, epsrel=1e-12,
        )
        assert value == pytest.approx(1.0, rel=1e-9)

    def test_compact_support(self, kernel):
        q = np.linspace(0, self.support * 1.5, 1501)
        w = kernel.w(q)
        assert (w[q >= self.support] == 0).all()
        assert (w[q < self.support * (1 - 1e-9)] > 0).all()
        assert (kernel.dw(q)[q >= self.support] == 0).all()

    def test_w0_is_the_analytic_value(self, kernel):
        assert kernel.w(0.0) == pytest.approx(self.w0, rel=1e-14)
        for dim in (1, 2, 3):
            assert kernel.W0(0.5, dim) == pytest.approx(kernel.sigma[dim - 1] * self.w0 / 0.5**dim)

    def test_continuous_with_continuous_derivative(self, kernel):
        # Either side of each breakpoint, 2e-11 apart: a jump would show at
        # any size above the slope's (and curvature's) share of the gap.
        eps, scale = 1e-11, max(1.0, self.w0)
        for b in (*self.breakpoints, self.support):
            left, right = b - eps, b + eps
            assert abs(kernel.w(left) - kernel.w(right)) < 1e-8 * scale
            assert abs(kernel.dw(left) - kernel.dw(right)) < 1e-7 * scale

    def test_derivative_against_finite_differences(self, kernel):
        q = np.linspace(0.01, self.support - 0.01, 400)
        step = 1e-6
        fd = (kernel.w(q + step) - kernel.w(q - step)) / (2 * step)
        np.testing.assert_allclose(kernel.dw(q), fd, atol=1e-6 * max(1.0, self.w0))
        r, h = q * 0.7, 0.7
        fd_r = (kernel.W(r + step, h) - kernel.W(r - step, h)) / (2 * step)
        np.testing.assert_allclose(kernel.dW_dr(r, h), fd_r, rtol=1e-6, atol=1e-9)

    def test_gradient_against_finite_differences(self, kernel):
        rng = np.random.default_rng(5)
        h = 0.8
        dx = rng.uniform(-1, 1, size=(50, 3)) * self.support * h / math.sqrt(3)
        step = 1e-6
        numeric = np.empty_like(dx)
        for a in range(3):
            shift = np.zeros(3)
            shift[a] = step
            r_plus = np.linalg.norm(dx + shift, axis=1)
            r_minus = np.linalg.norm(dx - shift, axis=1)
            numeric[:, a] = (kernel.W(r_plus, h) - kernel.W(r_minus, h)) / (2 * step)
        np.testing.assert_allclose(kernel.gradient(dx, h), numeric, rtol=1e-5, atol=1e-8)
        assert (kernel.gradient(np.zeros((1, 3)), h) == 0).all()

    def test_monotone_decreasing(self, kernel):
        q = np.linspace(0, self.support, 1000)
        assert (np.diff(kernel.w(q)) <= 1e-15).all()


class TestCubicSpline(KernelContract):
    name, support, w0, breakpoints = "cubic_spline", 2.0, 1.0, (1.0,)


class TestQuinticSpline(KernelContract):
    name, support, w0, breakpoints = "quintic_spline", 3.0, 66.0, (1.0, 2.0)


class TestWendlandC2(KernelContract):
    name, support, w0 = "wendland_c2", 2.0, 1.0


class TestWendlandC4(KernelContract):
    name, support, w0 = "wendland_c4", 2.0, 1.0


class TestWendlandC6(KernelContract):
    name, support, w0 = "wendland_c6", 2.0, 1.0


class TestLucy(KernelContract):
    name, support, w0 = "lucy", 2.0, 1.0

    def test_lammps_convention(self, kernel):
        # LAMMPS: W = 105 / (16 pi H^3) (1 + 3 r/H)(1 - r/H)^3, H its "h".
        big_h = kernel.to_lammps_h(0.5)
        assert big_h == 1.0
        r = np.linspace(0, big_h, 50)
        s = r / big_h
        lammps = 105 / (16 * math.pi * big_h**3) * (1 + 3 * s) * (1 - s) ** 3
        np.testing.assert_allclose(kernel.W(r, 0.5), lammps, rtol=1e-13, atol=1e-15)


class TestLammpsQuadric(KernelContract):
    name, support, w0 = "lammps_quadric", 2.0, 1.0

    def test_lammps_constants(self, kernel):
        # The constants in LAMMPS's pair_sph_rhosum.cpp, for its cutoff H = 2h.
        big_h = 1.0
        assert kernel.W(0.0, 0.5, 3) == pytest.approx(2.1541870227086614782 / big_h**3, rel=1e-15)
        assert kernel.W(0.0, 0.5, 2) == pytest.approx(1.5915494309189533576 / big_h**2, rel=1e-15)
        r = np.linspace(0, 1, 11)
        np.testing.assert_allclose(kernel.W(r, 0.5), 2.1541870227086614782 * (1 - r**2) ** 4,
                                   rtol=1e-13)


def test_every_registered_kernel_has_a_contract_test():
    tested = {cls.name for cls in KernelContract.__subclasses__()}
    assert tested == set(kernel_names()) == set(KERNELS)


def test_unknown_kernel_lists_the_names():
    with pytest.raises(InputError, match=r"unknown kernel 'gauss'.*'cubic_spline'.*'lucy'"):
        get_kernel("gauss")


@pytest.mark.parametrize("dim", [0, 4, 2.5, True])
def test_bad_dimension(dim):
    with pytest.raises(InputError, match="dim must be 1, 2 or 3"):
        get_kernel("cubic_spline").W(0.5, 1.0, dim)
