"""The pytest plugin ase_sph.testing: each helper passing and failing, and the fixtures.

Each case runs in a pytest of its own (pytester), with the plugin loaded by
``-p ase_sph.testing`` as a user would: in this process by default, and in a
new interpreter (as a user's pytest starts) under ``slow``.
"""

import pytest

pytest_plugins = ["pytester"]

PLUGIN = ("-p", "ase_sph.testing")


def lines(*patterns):
    """fnmatch patterns whose brackets are literal ('*' stays a wildcard)."""
    return [pattern.replace("[", "[[]") for pattern in patterns]


@pytest.fixture(scope="module")
def helpers_imported():
    """Each helper used once before any run in this process.

    A run in this process drops the modules first imported during it, and
    numpy's and scipy's compiled modules cannot be imported twice in one
    process: what the helpers import lazily is imported here first.
    """
    from ase_sph import fill, net
    from ase_sph.domains import Sphere
    from ase_sph.testing import (assert_mass_consistent, assert_neighbour_shells,
                                 assert_point_group, assert_space_group)

    fcc = net("fcc", spacing=1.0)
    assert_space_group(fcc, 225)
    assert_neighbour_shells(fcc, [12, 6], n_shells=2)
    ball = fill(Sphere([0, 0, 0], 2.0), fcc, density=1.0)
    assert_point_group(ball, "m-3m")
    assert_mass_consistent(ball)


@pytest.fixture(params=["in-process", pytest.param("subprocess", marks=pytest.mark.slow)])
def run(request, helpers_imported, pytester):
    """Run ``source`` as a test file in a pytest of its own; its result."""
    def run(source):
        pytester.makepyfile(source)
        runpytest = (pytester.runpytest_subprocess if request.param == "subprocess"
                     else pytester.runpytest_inprocess)
        return runpytest(*PLUGIN, "-q", "-p", "no:cacheprovider")

    return run


def test_fixtures_are_the_named_nets_at_spacing_1(run):
    result = run("""
        from ase_sph import nearest_neighbour_distance

        def test_nets(fcc, hcp, cubic, bcc):
            for atoms, size in ((fcc, 4), (hcp, 4), (cubic, 1), (bcc, 2)):
                assert len(atoms) == size
                assert abs(nearest_neighbour_distance(atoms) - 1.0) < 1e-12

        def test_fresh_per_test(fcc):
            fcc.positions += 1.0  # must not leak into other tests

        def test_after(fcc):
            assert abs(fcc.positions).min() < 1e-12
    """)
    result.assert_outcomes(passed=3)


def test_assert_space_group(run):
    result = run("""
        from ase_sph.testing import assert_space_group

        def test_pass(fcc, hcp):
            assert assert_space_group(fcc, 225).international == "Fm-3m"
            assert_space_group(hcp, "P6_3/mmc")
            assert_space_group(hcp, "P 63/m m c")

        def test_fail(bcc):
            assert_space_group(bcc, "Fm-3m")
    """)
    result.assert_outcomes(passed=1, failed=1)
    result.stdout.fnmatch_lines(lines(
        "*AssertionError: expected space group 'Fm-3m', found Im-3m (No. 229) at symprec 1e-05*"))


def test_assert_space_group_refuses_a_bad_expectation(run):
    result = run("""
        import pytest
        from ase_sph import InputError
        from ase_sph.testing import assert_space_group

        @pytest.mark.parametrize("expected", [0, 231, "Xx-9", True, 2.5])
        def test_bad(fcc, expected):
            with pytest.raises(InputError, match="expected"):
                assert_space_group(fcc, expected)
    """)
    result.assert_outcomes(passed=5)


def test_assert_neighbour_shells(run):
    result = run("""
        from ase_sph.testing import assert_neighbour_shells

        def test_pass(fcc, bcc, cubic):
            assert_neighbour_shells(fcc, [12, 6, 24, 12, 24])
            assert_neighbour_shells(bcc, [8, 6, 12])
            assert_neighbour_shells(cubic, [6, 12, 8], r_max=3 ** 0.5)
            assert len(assert_neighbour_shells(fcc, [12, 6], n_shells=2)) == 2

        def test_fail_counts(hcp):
            assert_neighbour_shells(hcp, [12, 6, 24])

        def test_fail_length(cubic):
            assert_neighbour_shells(cubic, [6, 12], r_max=3 ** 0.5)
    """)
    result.assert_outcomes(passed=1, failed=2)
    result.stdout.fnmatch_lines(lines(
        "*AssertionError: expected neighbour shells [12, 6, 24], found [12, 6, 2] at distances "
        "h0, sqrt(2) h0, sqrt(8/3) h0 (hcp net, nearest-neighbour distance 1)",
        "*AssertionError: expected neighbour shells [6, 12], found [6, 12, 8] at distances "
        "c, sqrt(2) c, sqrt(3) c*",
    ))


def test_assert_point_group(run):
    result = run("""
        from ase_sph import fill
        from ase_sph.domains import Sphere
        from ase_sph.sph.pointgroup import expected_point_group
        from ase_sph.testing import assert_point_group

        def test_pass(fcc, hcp):
            ball = Sphere([0, 0, 0], 3.0)
            assert_point_group(fill(ball, fcc, density=1.0), "m-3m")
            assert_point_group(fill(ball, fcc, density=1.0), 48)
            assert_point_group(fill(ball, fcc, density=1.0), expected_point_group(ball, fcc))
            assert assert_point_group(fill(ball, hcp, density=1.0), "-6m2").order == 12

        def test_fail_symbol(fcc):
            assert_point_group(fill(Sphere([0, 0, 0], 3.0), fcc, density=1.0,
                                    origin=[0.25, 0, 0]), "m-3m")

        def test_fail_against_the_domain(hcp):
            ball = Sphere([0, 0, 0], 3.0)
            assert_point_group(fill(ball, hcp, density=1.0), expected_point_group(ball, hcp))
    """)
    result.assert_outcomes(passed=1, failed=2)
    result.stdout.fnmatch_lines(lines(
        "*AssertionError: expected point group 'm-3m', found 4mm (order 8) about *, "
        "within the net's m-3m; lost -1, 2 *",
        "*AssertionError: expected point group 6/mmm (order 24), found -6m2 (order 12)*",
    ))


def test_assert_mass_consistent(run):
    result = run("""
        from dataclasses import replace

        import numpy as np
        from ase_sph import ParticleSet, Provenance, concat, fill
        from ase_sph.domains import Box, Sphere
        from ase_sph.testing import assert_mass_consistent

        def two_bodies(fcc, bcc, spoil=1.0):
            a = fill(Box([0, 0, 0], [3, 3, 3]), fcc, density=1000.0)
            b = fill(Box([5, 0, 0], [8, 3, 3]), bcc, density=2.0)
            columns = dict(concat(a, b).columns)
            columns["type"] = np.r_[np.zeros(len(a), int), np.ones(len(b), int)]
            columns["masses"] = np.r_[a.masses, b.masses * spoil]
            bodies = (replace(a.provenance.single, name="block", type=0),
                      replace(b.provenance.single, name="wall", type=1))
            return ParticleSet(columns, provenance=Provenance(bodies))

        def test_pass(fcc, bcc):
            assert_mass_consistent(fill(Sphere([0, 0, 0], 3.0), fcc, density=7850.0))
            assert_mass_consistent(two_bodies(fcc, bcc))

        def test_fail_second_body(fcc, bcc):
            assert_mass_consistent(two_bodies(fcc, bcc, spoil=1.001))

        def test_fail_nominal(fcc):
            assert_mass_consistent(fill(Sphere([0, 0, 0], 3.0), fcc, density=7850.0,
                                        mass="nominal"))

        def test_fail_subset(fcc):
            ps = fill(Sphere([0, 0, 0], 3.0), fcc, density=1.0)
            assert_mass_consistent(ps[:10])
    """)
    result.assert_outcomes(passed=1, failed=3)
    result.stdout.fnmatch_lines(lines(
        "*AssertionError: body 'wall': expected rho * V = 2 * 27 = 54; found n * m = 35 * "
        "1.5444 = 54.05* (relative difference 1.000e-03, rtol 1e-12; mass rule 'consistent')",
        "*AssertionError: body 'body': expected rho * V = 7850 * 113.097335529232* = *; "
        "found n * m = 177 * * (relative difference *, rtol 1e-12; mass rule 'nominal')",
        "*AssertionError: body 'body': expected rho * V = 1 * *; found n * m = 10 * *",
    ))


def test_helpers_work_without_the_plugin():
    from ase_sph import fill, net
    from ase_sph.domains import Sphere
    from ase_sph.testing import assert_mass_consistent, assert_point_group

    ps = fill(Sphere([0, 0, 0], 2.0), net("cubic", spacing=1.0), density=3.0)
    assert_mass_consistent(ps)
    with pytest.raises(AssertionError, match=r"expected point group order 24, found m-3m"):
        assert_point_group(ps, 24)
