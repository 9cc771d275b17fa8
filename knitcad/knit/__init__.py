"""Stitch patterns, the eight unit cells and their assembly into courses.

May import: :mod:`knitcad.geometry`, :mod:`knitcad.params`, :mod:`knitcad.errors`,
:mod:`knitcad.input_files`.
Importing this package loads nothing: :mod:`knitcad.knit.pattern` needs only
the standard library.
"""
