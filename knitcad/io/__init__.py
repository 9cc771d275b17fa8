"""Files written and read: atomic writes, the unit-cell cache, yarns.json, report.json, preview.png.

May import: :mod:`knitcad.solve`, :mod:`knitcad.knit`, :mod:`knitcad.geometry`,
:mod:`knitcad.params`, :mod:`knitcad.errors`. :mod:`knitcad.io.atomic` is the
one atomic writer of the package (the CAD and FEA layers use it too).
"""
