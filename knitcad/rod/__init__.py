"""The rod model: yarn mechanics of a periodic cell to large strain (``knitcad stretch``).

Each yarn an elastic rod (stretching, bending) with frictionless yarn-yarn
contact, on the periodic cell with its lattice as unknowns; quasi-static
continuation to an imposed macroscopic strain, each equilibrium reached by
the optimizer's minimizer (:mod:`knitcad.solve.minimize`).

May import: :mod:`knitcad.io`, :mod:`knitcad.solve`, :mod:`knitcad.knit`,
:mod:`knitcad.geometry`, :mod:`knitcad.params`, :mod:`knitcad.sizing`,
:mod:`knitcad.errors`, :mod:`knitcad._types`. Never the CAD kernel or gmsh;
numba only in :mod:`knitcad.rod.kernels`.
"""
