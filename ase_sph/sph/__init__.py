"""The SPH floor: the sums and statistics of particle sets.

The kernels themselves are a floor lower (:mod:`ase_sph.kernels`): a set
and a wall need a kernel's support before any sum is taken.

- :mod:`.neighbours`: neighbour counts and statistics, lattice-aware where exact.
- :mod:`.sums`: kernel sums (summation density, consistency, h scans).
- :mod:`.pointgroup`: the point group of a filled set.
"""
