"""The SPH floor: kernels and the sums and statistics of particle sets.

- :mod:`.kernels`: smoothing kernels and their normalisation.
- :mod:`.neighbours`: neighbour counts and statistics, lattice-aware where exact.
- :mod:`.sums`: kernel sums (summation density, consistency, h scans).
- :mod:`.pointgroup`: the point group of a filled set.
"""
