"""The lattice floor: nets, their translations, shells, symmetry, orientation.

Nothing here knows of domains, particle sets or files: a net is an
:class:`ase.Atoms` and the answers are about the infinite lattice it spans.

- :mod:`.translations`: lattice sums over a periodic cell's translations.
- :mod:`.basis`: a net's basis in fractions of its cell.
- :mod:`.nets`: the named nets (cubic, fcc, bcc, hcp, 2D) and their spacing.
- :mod:`.basis`: a net's basis in fractions of its cell.
- :mod:`.shells`: exact neighbour shells of a net.
- :mod:`.symmetry`: space groups, through spglib.
- :mod:`.orientation`: nets turned to a crystal direction.
"""
