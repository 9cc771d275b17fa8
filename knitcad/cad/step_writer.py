"""STEP AP214 written straight from the tube geometry, one course at a time.

OpenCascade's STEP writer builds the whole model in memory (about 1 GB above
the solids for a 32 x 32 fabric) and writes a new CARTESIAN_POINT for every
pole of every curve and surface (over three quarters of the file). This
writer streams the same entities that ``STEPCAFControl_Writer`` writes for a
named, coloured solid per course, from the poles alone, and writes each
distinct pole once: a surface's closing row (u = 1 is u = 0), the boundary
row two neighbouring faces share, and the section circles, seams and
vertices all reference the surface's own points.

Per course: one PRODUCT named ``course_NN``, an ADVANCED_BREP_SHAPE_REPRESENTATION
of a MANIFOLD_SOLID_BREP whose CLOSED_SHELL holds one ADVANCED_FACE per
Bezier segment (a rational B_SPLINE_SURFACE, degree 3 x 3), the shared
section circles (rational B_SPLINE_CURVE, one VERTEX each), one seam per
face, and two PLANE caps; its colour as a STYLED_ITEM. Reals are written
with :data:`DIGITS` decimals and always a decimal point (ISO 10303-21).
"""

from __future__ import annotations

import datetime
from collections.abc import Sequence
from typing import TextIO

import numpy as np

from .._types import FloatArray
from ..geometry.tube import CIRCLE_WEIGHTS, Tube
from ..io.palette import RGB

#: Decimals of every coordinate written: 1e-7 mm, far below the surface tolerance.
DIGITS = 7
_U_KNOTS = "(4,2,2,2,4),(0.,0.25,0.5,0.75,1.)"


class _Entities:
    """Numbers entities and buffers their lines."""

    def __init__(self, fh: TextIO) -> None:
        self.fh = fh
        self.n = 0
        self.lines: list[str] = []
        self.fmt = f"%.{DIGITS}f"

    def add(self, text: str) -> int:
        self.n += 1
        self.lines.append(f"#{self.n}={text};\n")
        return self.n

    def reals(self, values: FloatArray | Sequence[float]) -> list[str]:
        f = self.fmt
        return [(f % x).rstrip("0") for x in np.asarray(values, dtype=float).ravel().tolist()]

    def points(self, xyz: FloatArray) -> list[int]:
        """CARTESIAN_POINTs of xyz (m, 3); their ids."""
        r = self.reals(xyz)
        first = self.n + 1
        for i in range(0, len(r), 3):
            self.n += 1
            self.lines.append(f"#{self.n}=CARTESIAN_POINT('',({r[i]},{r[i + 1]},{r[i + 2]}));\n")
        return list(range(first, self.n + 1))

    def flush(self) -> None:
        self.fh.write("".join(self.lines))
        self.lines = []


def _refs(ids: Sequence[int]) -> str:
    return ",".join(f"#{i}" for i in ids)


def _course(o: _Entities, name: str, tube: Tube, rgb: RGB, context: int, origin: int, font: int, pc: int,
            pdc: int, weights: str) -> int:  # fmt: skip
    """Write one course; return its PRODUCT's id."""
    patches = tube.patches
    # Pole ids: grid[k] (10, n_k + 3); row 9 is row 0 (closed circle), column 0 of
    # face k is the last column of face k - 1.
    grids = []
    previous = None
    for p in patches:
        nv = p.poles.shape[1]
        grid = np.empty((10, nv), dtype=np.int64)
        grid[:9, 0] = o.points(p.poles[:9, 0]) if previous is None else previous
        grid[:9, 1:] = np.array(o.points(p.poles[:9, 1:].reshape(-1, 3))).reshape(9, nv - 1)
        grid[9] = grid[0]
        previous = grid[:9, -1].copy()
        grids.append(grid)
    columns = [grids[0][:, 0]] + [g[:, -1] for g in grids]
    vertices, circles = [], []
    for col in columns:
        vertices.append(o.add(f"VERTEX_POINT('',#{int(col[0])})"))
        curve = o.add(
            f"(BOUNDED_CURVE()B_SPLINE_CURVE(3,({_refs(col.tolist())}),.UNSPECIFIED.,.T.,.F.)"
            f"B_SPLINE_CURVE_WITH_KNOTS({_U_KNOTS},.UNSPECIFIED.)CURVE()GEOMETRIC_REPRESENTATION_ITEM()"
            f"RATIONAL_B_SPLINE_CURVE(({weights}))REPRESENTATION_ITEM(''))"
        )
        circles.append(o.add(f"EDGE_CURVE('',#{vertices[-1]},#{vertices[-1]},#{curve},.T.)"))
    faces = []
    for k, (p, grid) in enumerate(zip(patches, grids, strict=True)):
        nv = p.poles.shape[1]
        v_mults = "(4," + "1," * (p.spans - 1) + "4)"
        v_knots = "(" + ",".join(o.reals(np.linspace(0.0, 1.0, p.spans + 1))) + ")"
        seam_curve = o.add(
            f"B_SPLINE_CURVE_WITH_KNOTS('',3,({_refs(grid[0].tolist())}),.UNSPECIFIED.,.F.,.F.,"
            f"{v_mults},{v_knots},.UNSPECIFIED.)"
        )
        seam = o.add(f"EDGE_CURVE('',#{vertices[k]},#{vertices[k + 1]},#{seam_curve},.T.)")
        rows = ",".join("(" + _refs(grid[i].tolist()) + ")" for i in range(10))
        w = ",".join("(" + ",".join([wi] * nv) + ")" for wi in o.reals(CIRCLE_WEIGHTS))
        surface = o.add(
            f"(BOUNDED_SURFACE()B_SPLINE_SURFACE(3,3,({rows}),.UNSPECIFIED.,.T.,.F.,.F.)"
            f"B_SPLINE_SURFACE_WITH_KNOTS((4,2,2,2,4),{v_mults},(0.,0.25,0.5,0.75,1.),{v_knots},.UNSPECIFIED.)"
            f"GEOMETRIC_REPRESENTATION_ITEM()RATIONAL_B_SPLINE_SURFACE(({w}))REPRESENTATION_ITEM('')SURFACE())"
        )
        edges = [
            o.add(f"ORIENTED_EDGE('',*,*,#{circles[k]},.T.)"),
            o.add(f"ORIENTED_EDGE('',*,*,#{seam},.T.)"),
            o.add(f"ORIENTED_EDGE('',*,*,#{circles[k + 1]},.F.)"),
            o.add(f"ORIENTED_EDGE('',*,*,#{seam},.F.)"),
        ]
        loop = o.add(f"EDGE_LOOP('',({_refs(edges)}))")
        bound = o.add(f"FACE_BOUND('',#{loop},.T.)")
        faces.append(o.add(f"ADVANCED_FACE('',(#{bound}),#{surface},.T.)"))
    for j, sign in ((0, -1.0), (len(patches), 1.0)):
        T, N = tube.frames[j][0], tube.frames[j][1]
        centre = o.points(tube.centres[j][None])[0]
        normal = o.add("DIRECTION('',(" + ",".join(o.reals(sign * T)) + "))")
        ref = o.add("DIRECTION('',(" + ",".join(o.reals(N)) + "))")
        axis = o.add(f"AXIS2_PLACEMENT_3D('',#{centre},#{normal},#{ref})")
        plane = o.add(f"PLANE('',#{axis})")
        edge = o.add(f"ORIENTED_EDGE('',*,*,#{circles[j]},{'.T.' if sign > 0 else '.F.'})")
        loop = o.add(f"EDGE_LOOP('',(#{edge}))")
        bound = o.add(f"FACE_BOUND('',#{loop},.T.)")
        faces.append(o.add(f"ADVANCED_FACE('',(#{bound}),#{plane},.T.)"))
    shell = o.add(f"CLOSED_SHELL('',({_refs(faces)}))")
    brep = o.add(f"MANIFOLD_SOLID_BREP('{name}',#{shell})")
    rep = o.add(f"ADVANCED_BREP_SHAPE_REPRESENTATION('{name}',(#{origin},#{brep}),#{context})")
    product = o.add(f"PRODUCT('{name}','{name}','',(#{pc}))")
    formation = o.add(f"PRODUCT_DEFINITION_FORMATION('','',#{product})")
    definition = o.add(f"PRODUCT_DEFINITION('design','',#{formation},#{pdc})")
    shape = o.add(f"PRODUCT_DEFINITION_SHAPE('','',#{definition})")
    o.add(f"SHAPE_DEFINITION_REPRESENTATION(#{shape},#{rep})")
    colour = o.add("COLOUR_RGB(''," + ",".join(o.reals(rgb)) + ")")
    fill = o.add(f"FILL_AREA_STYLE_COLOUR('',#{colour})")
    area = o.add(f"FILL_AREA_STYLE('',(#{fill}))")
    fill_area = o.add(f"SURFACE_STYLE_FILL_AREA(#{area})")
    side = o.add(f"SURFACE_SIDE_STYLE('',(#{fill_area}))")
    usage = o.add(f"SURFACE_STYLE_USAGE(.BOTH.,#{side})")
    curve_style = o.add(f"CURVE_STYLE('',#{font},POSITIVE_LENGTH_MEASURE(0.1),#{colour})")
    style = o.add(f"PRESENTATION_STYLE_ASSIGNMENT((#{usage},#{curve_style}))")
    styled = o.add(f"STYLED_ITEM('color',(#{style}),#{brep})")
    o.add(f"MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_REPRESENTATION('',(#{styled}),#{context})")
    o.flush()
    return product


def write_step_text(fh: TextIO, names: Sequence[str], tubes: Sequence[Tube], colours: Sequence[RGB]) -> None:
    """Stream a STEP AP214 file of one named, coloured solid per tube to ``fh``.

    Parameters
    ----------
    fh : text file
        Open for writing.
    names : sequence of str
        Solid (product) names, ``course_00`` ...
    tubes : sequence of Tube
        Their geometry (:func:`knitcad.geometry.tube.tubes`).
    colours : sequence of (float, float, float)
        RGB in [0, 1], one per solid.
    """
    now = datetime.datetime.now().strftime("%Y-%m-%dT%H:%M:%S")
    fh.write(
        "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('knitcad fabric'),'2;1');\n"
        f"FILE_NAME('fabric','{now}',(''),(''),'knitcad','knitcad','');\n"
        "FILE_SCHEMA(('AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }'));\nENDSEC;\nDATA;\n"
    )
    o = _Entities(fh)
    weights = ",".join(o.reals(CIRCLE_WEIGHTS))
    app = o.add("APPLICATION_CONTEXT('core data for automotive mechanical design processes')")
    o.add(f"APPLICATION_PROTOCOL_DEFINITION('international standard','automotive_design',2000,#{app})")
    pc = o.add(f"PRODUCT_CONTEXT('',#{app},'mechanical')")
    pdc = o.add(f"PRODUCT_DEFINITION_CONTEXT('part definition',#{app},'design')")
    length = o.add("(LENGTH_UNIT()NAMED_UNIT(*)SI_UNIT(.MILLI.,.METRE.))")
    angle = o.add("(NAMED_UNIT(*)PLANE_ANGLE_UNIT()SI_UNIT($,.RADIAN.))")
    solid_angle = o.add("(NAMED_UNIT(*)SI_UNIT($,.STERADIAN.)SOLID_ANGLE_UNIT())")
    uncertainty = o.add(
        f"UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE(1.E-07),#{length},'distance_accuracy_value','confusion accuracy')"
    )
    context = o.add(
        f"(GEOMETRIC_REPRESENTATION_CONTEXT(3)GLOBAL_UNCERTAINTY_ASSIGNED_CONTEXT((#{uncertainty}))"
        f"GLOBAL_UNIT_ASSIGNED_CONTEXT((#{length},#{angle},#{solid_angle}))"
        "REPRESENTATION_CONTEXT('Context #1','3D Context with UNIT and UNCERTAINTY'))"
    )
    origin_point = o.points(np.zeros((1, 3)))[0]
    z = o.add("DIRECTION('',(0.,0.,1.))")
    x = o.add("DIRECTION('',(1.,0.,0.))")
    origin = o.add(f"AXIS2_PLACEMENT_3D('',#{origin_point},#{z},#{x})")
    font = o.add("DRAUGHTING_PRE_DEFINED_CURVE_FONT('continuous')")
    products = [
        _course(o, name, tube, rgb, context, origin, font, pc, pdc, weights)
        for name, tube, rgb in zip(names, tubes, colours, strict=True)
    ]
    o.add(f"PRODUCT_RELATED_PRODUCT_CATEGORY('part',$,({_refs(products)}))")
    o.flush()
    fh.write("ENDSEC;\nEND-ISO-10303-21;\n")
