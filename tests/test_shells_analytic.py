"""Shell tables against integer-vector counts and the source's claims."""

import math

import pytest

from ase_sph import InputError, ShellError, bcc_net, cubic_net, fcc_net, neighbour_shells
from brute import integer_shells

# FCC points in units of a/2 are the integer vectors with even coordinate sum;
# |v|^2 = 2 m means a distance sqrt(m) h0 (h0 = a / sqrt 2).
FCC = integer_shells(lambda v: sum(v) % 2 == 0, 2 * 10)
# Simple cubic points are all integer vectors, in units of c.
CUBIC = integer_shells(lambda v: True, 12)
# BCC points in units of a/2: all coordinates even or all odd; h0 = sqrt(3) a/2.
BCC = integer_shells(lambda v: len({x % 2 for x in v}) == 1, 3 * 8)


@pytest.mark.parametrize("h0", [1.0, 1e-3])
def test_fcc_against_integer_counts(h0):
    table = neighbour_shells(fcc_net(h0=h0), r_max=math.sqrt(10) * h0)
    expected = sorted((math.sqrt(n / 2), c) for n, c in FCC.items())
    assert [round(r * r, 9) for r in table.ratios] == [round(d * d, 9) for d, _ in expected]
    assert table.count_at.tolist() == [c for _, c in expected]


def test_cubic_against_integer_counts():
    table = neighbour_shells(cubic_net(c=1.0), r_max=math.sqrt(12))
    expected = sorted(CUBIC.items())
    assert [round(r * r, 9) for r in table.ratios] == [float(n) for n, _ in expected]
    assert table.count_at.tolist() == [c for _, c in expected]


def test_bcc_against_integer_counts():
    table = neighbour_shells(bcc_net(h0=1.0), r_max=math.sqrt(8))
    expected = sorted(BCC.items())
    assert [round(r * r * 3, 9) for r in table.ratios] == [float(n) for n, _ in expected]
    assert table.count_at.tolist() == [c for _, c in expected]


def test_fcc_matches_source_table_1():
    # The source's Table 1: all five rows are right.
    table = neighbour_shells(fcc_net(h0=1.0), n_shells=5)
    assert table.count_at.tolist() == [12, 6, 24, 12, 24]
    assert table.count_within.tolist() == [12, 18, 42, 54, 78]
    assert table.distance_labels() == ["h0", "sqrt(2) h0", "sqrt(3) h0", "2 h0", "sqrt(5) h0"]


def test_cubic_shell_at_3c_holds_30_not_6():
    # 9 = 3^2 + 0 + 0 (6 vectors) = 2^2 + 2^2 + 1^2 (24 vectors): the source's
    # Table 2 counts only the first kind.
    assert CUBIC[9] == 30
    table = neighbour_shells(cubic_net(c=1.0), r_max=3.0)
    assert table.count_at[-1] == 30
    assert table.count_within.tolist() == [6, 18, 26, 32, 56, 80, 92, 122]
    assert table.count_within_radius(3.0) == 122
    assert table.count_within_radius(3.0, inclusive=False) == 92


@pytest.mark.parametrize(
    "radius, inclusive, expected",
    [
        (2.0, True, 54),
        (2.0, False, 42),
        (2.0 * (1 + 1e-9), False, 42),  # within tol of the shell: on it, not past it
        (2.0 * (1 - 1e-9), True, 54),
        (1.9, True, 42),
        (1.0, False, 0),
    ],
)
def test_support_counts_are_tolerant_on_the_cut(radius, inclusive, expected):
    table = neighbour_shells(fcc_net(h0=1.0), r_max=2.5)
    assert table.count_within_radius(radius, inclusive=inclusive) == expected


def test_n_shells_and_r_max_together_stop_at_the_first():
    table = neighbour_shells(fcc_net(h0=1.0), r_max=10.0, n_shells=3)
    assert len(table) == 3
    table = neighbour_shells(fcc_net(h0=1.0), r_max=1.5, n_shells=10)
    assert len(table) == 2


def test_default_is_five_shells():
    assert len(neighbour_shells(fcc_net(h0=1.0))) == 5


def test_radius_beyond_table_is_refused():
    table = neighbour_shells(fcc_net(h0=1.0), n_shells=2)
    with pytest.raises(ShellError, match="beyond this table's r_max"):
        table.count_within_radius(2.0)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"r_max": 0.0}, "r_max"),
        ({"r_max": float("nan")}, "r_max"),
        ({"n_shells": 0}, "n_shells"),
        ({"n_shells": 2.5}, "n_shells"),
        ({"tol": 0.0}, "tol"),
        ({"tol": 0.5}, "tol"),
    ],
)
def test_bad_arguments_are_named(kwargs, message):
    with pytest.raises(InputError, match=message):
        neighbour_shells(fcc_net(h0=1.0), **kwargs)


def test_bad_support_radius_is_named():
    table = neighbour_shells(fcc_net(h0=1.0))
    with pytest.raises(InputError, match="radius"):
        table.count_within_radius(-1.0)
