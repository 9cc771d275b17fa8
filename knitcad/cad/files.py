"""STEP (AP214, named and coloured) and IGES (solids mode) export, and reading them back.

Both files carry the solids the interference check examined
(:func:`~knitcad.cad.solids.make_yarn_solids`), and both go through the package's
one atomic writer (:func:`knitcad.io.atomic.atomic_write`): a reader never sees
a half-written file and a failed export leaves no file behind.

STEP: one top-level product per course, named ``course_00`` ..., coloured per
course (:mod:`knitcad.io.palette`, the preview's colours). By default
(:attr:`StepWriter.DIRECT`) the file is streamed from the tubes' poles by
:mod:`knitcad.cad.step_writer`, the same entities OpenCascade writes for these
B-reps but each distinct pole written once (a third of the size, and no
model held in memory); :attr:`StepWriter.OCCT` writes the solids through
``STEPCAFControl_Writer`` with name and colour modes on (needed for solids
that carry no tube, such as :attr:`~knitcad.cad.solids.SolidMethod.PIPE_SHELL`
sweeps).

IGES: ``write.iges.brep.mode = 1`` writes each course as an MSBO solid
(entity 186) over one closed shell (514) of B-rep faces (510) with loops
(508), edge lists (504) and vertex lists (502); for the cubic NURBS solids
every surface (128) is degree 3 x 3 and every curve (126) degree 3, the
end caps planes (190). The default mode 0 would write loose trimmed surfaces
that read back as no solid at all. The README says how ABAQUS, FreeCAD and
gmsh import both.
"""

from __future__ import annotations

import os
from collections import Counter
from collections.abc import Callable, Sequence
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import cadquery

from OCP.IFSelect import IFSelect_ReturnStatus
from OCP.IGESControl import IGESControl_Controller, IGESControl_Reader, IGESControl_Writer
from OCP.Interface import Interface_Static
from OCP.Quantity import Quantity_Color, Quantity_TypeOfColor
from OCP.Standard import Standard_Failure
from OCP.STEPCAFControl import STEPCAFControl_Reader, STEPCAFControl_Writer
from OCP.STEPControl import STEPControl_StepModelType
from OCP.TCollection import TCollection_ExtendedString
from OCP.TDataStd import TDataStd_Name
from OCP.TDF import TDF_Label, TDF_LabelSequence
from OCP.TDocStd import TDocStd_Document
from OCP.TopoDS import TopoDS_Shape
from OCP.XCAFApp import XCAFApp_Application
from OCP.XCAFDoc import XCAFDoc_ColorType, XCAFDoc_DocumentTool, XCAFDoc_ShapeTool

from ..errors import CadError
from ..io.atomic import atomic_write
from ..io.palette import RGB, course_colours
from . import _occ
from .solids import YarnSolid
from .step_writer import write_step_text

__all__ = [
    "StepWriter",
    "to_assembly",
    "write_step",
    "write_iges",
    "read_step",
    "read_iges",
    "iges_entity_counts",
    "iges_spline_degrees",
]


class StepWriter(Enum):
    """Which writer makes the STEP file (see the module notes)."""

    DIRECT = "direct"
    OCCT = "occt"


def to_assembly(solids: Sequence[YarnSolid], name: str = "knitcad_fabric") -> cadquery.Assembly:
    """A ``cadquery.Assembly`` with one named, coloured part per course.

    Same names and colours as :func:`write_step`.
    """
    import cadquery as cq

    check_solids(solids)
    asm = cq.Assembly(name=name)
    for s, rgb in zip(solids, course_colours(len(solids))):
        asm.add(cq.Solid(s.shape), name=s.name, color=cq.Color(*rgb))
    return asm


def write_file(path: str | os.PathLike[str], suffix: str, write: Callable[[str], None]) -> Path:
    """Run ``write(tmp_name)`` atomically onto ``path``; OSError becomes :class:`CadError`."""
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise CadError(f"cannot write {target}: directory {directory} does not exist")
    try:
        return atomic_write(target, lambda tmp: write(str(tmp)), suffix=suffix)
    except OSError as exc:
        raise CadError(f"cannot write {target}: {exc}") from exc


def _xcaf_document() -> TDocStd_Document:
    """Return a new, empty XCAF document (what the STEP writer and reader work on)."""
    app = XCAFApp_Application.GetApplication_s()
    doc = TDocStd_Document(TCollection_ExtendedString("XmlOcaf"))
    app.InitDocument(doc)
    return doc


def check_solids(solids: Sequence[YarnSolid]) -> None:
    """Refuse an empty list of solids, or two solids of one name (every writer's precondition)."""
    if not solids:
        raise CadError("nothing to export: no solids given")
    dup = [n for n, c in Counter(s.name for s in solids).items() if c > 1]
    if dup:
        raise CadError(f"duplicate solid names: {', '.join(dup)}")


def write_step(
    solids: Sequence[YarnSolid],
    path: str | os.PathLike[str],
    colors: Sequence[RGB] | None = None,
    *,
    writer: StepWriter = StepWriter.DIRECT,
) -> Path:
    """Write one named, coloured solid per course to a STEP AP214 file.

    Parameters
    ----------
    solids : sequence of YarnSolid
        The solids, in file order.
    path : str or Path
        The file to write (replaced atomically).
    colors : sequence of (r, g, b), optional
        One RGB triple in [0, 1] per solid (default
        :func:`knitcad.io.palette.course_colours`).
    writer : StepWriter
        The streaming writer (default; needs the solids' tubes) or OpenCascade's.

    Returns
    -------
    Path
        The path written. Units are millimetres.

    Raises
    ------
    CadError
        On any failure (the target is left untouched).
    """
    check_solids(solids)
    cols = list(colors) if colors is not None else course_colours(len(solids))
    if len(cols) != len(solids):
        raise CadError(f"got {len(cols)} colours for {len(solids)} solids")
    for solid, rgb in zip(solids, cols, strict=True):
        if len(rgb) != 3 or not all(0.0 <= float(c) <= 1.0 for c in rgb):
            raise CadError(f"{solid.name}: colour components must be in [0, 1], got {rgb!r}")
    if StepWriter(writer) is StepWriter.DIRECT:
        tubes = [s.tube for s in solids]
        if any(t is None for t in tubes):
            raise CadError("the direct STEP writer needs the solids' tubes (SolidMethod.NURBS); use StepWriter.OCCT")

        def write_direct(tmp: str) -> None:
            with open(tmp, "w", encoding="ascii", newline="\n") as fh:
                write_step_text(fh, [s.name for s in solids], tubes, cols)  # type: ignore[arg-type]

        return write_file(path, ".step", write_direct)
    return _write_step_occt(solids, path, cols)


def _write_step_occt(solids: Sequence[YarnSolid], path: str | os.PathLike[str], cols: Sequence[RGB]) -> Path:
    doc = _xcaf_document()
    shape_tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    XCAFDoc_ShapeTool.SetAutoNaming_s(False)
    color_tool = XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    for solid, rgb in zip(solids, cols):
        label = shape_tool.AddShape(solid.shape, False)
        TDataStd_Name.Set_s(label, TCollection_ExtendedString(solid.name))
        r, g, b = (float(c) for c in rgb)
        qc = Quantity_Color(r, g, b, Quantity_TypeOfColor.Quantity_TOC_RGB)
        color_tool.SetColor(label, qc, XCAFDoc_ColorType.XCAFDoc_ColorGen)
        color_tool.SetColor(label, qc, XCAFDoc_ColorType.XCAFDoc_ColorSurf)

    def write(tmp: str) -> None:
        with _occ.quiet_occt():
            _write_step(tmp)

    def _write_step(tmp: str) -> None:
        Interface_Static.SetCVal_s("write.step.schema", "AP214IS")
        Interface_Static.SetCVal_s("write.step.unit", "MM")
        Interface_Static.SetCVal_s("xstep.cascade.unit", "MM")
        writer = STEPCAFControl_Writer()
        writer.SetNameMode(True)
        writer.SetColorMode(True)
        try:
            if not writer.Transfer(doc, STEPControl_StepModelType.STEPControl_AsIs):
                raise CadError("STEPCAFControl_Writer.Transfer failed")
            status = writer.Write(tmp)
        except Standard_Failure as exc:
            raise CadError(f"STEP writer raised: {exc}") from exc
        if status != IFSelect_ReturnStatus.IFSelect_RetDone:
            raise CadError(f"STEP writer returned {status}")

    return write_file(path, ".step", write)


def write_iges(solids: Sequence[YarnSolid], path: str | os.PathLike[str]) -> Path:
    """Write the solids to an IGES 5.3 file in solids (MSBO) mode, millimetres.

    The solids are written as given: for the cubic NURBS solids every 126
    curve is of degree 3 and every 128 surface 3 x 3. Returns the path
    written; raises :class:`CadError` on failure. IGES carries no names or
    colours from here (use STEP for those); the solids come out in the order
    given.
    """
    check_solids(solids)

    def write(tmp: str) -> None:
        with _occ.quiet_occt():
            _write_iges(tmp)

    def _write_iges(tmp: str) -> None:
        IGESControl_Controller.Init_s()
        Interface_Static.SetIVal_s("write.iges.brep.mode", 1)
        writer = IGESControl_Writer("MM", 1)
        try:
            for solid in solids:
                if not writer.AddShape(solid.shape):
                    raise CadError(f"{solid.name}: IGES writer refused the shape")
            writer.ComputeModel()
            ok = writer.Write(tmp)
        except Standard_Failure as exc:
            raise CadError(f"IGES writer raised: {exc}") from exc
        if not ok:
            raise CadError("IGES writer failed")

    return write_file(path, ".igs", write)


def _label_name(label: TDF_Label) -> str:
    attr = TDataStd_Name()
    if label.FindAttribute(TDataStd_Name.GetID_s(), attr):
        return str(attr.Get().ToExtString())
    return ""


def _check_readable(path: str | os.PathLike[str]) -> Path:
    p = Path(path)
    if not p.is_file():
        raise CadError(f"{p}: no such file")
    if p.stat().st_size == 0:
        raise CadError(f"{p}: file is empty")
    return p


def read_step(path: str | os.PathLike[str]) -> list[tuple[str, TopoDS_Shape]]:
    """Read a STEP file into ``[(name, solid), ...]`` in file order.

    Names come from the XCAF labels (the product names); assemblies are
    flattened to their leaf parts. Raises :class:`CadError` if the file is
    missing, not STEP, or holds no shapes.
    """
    p = _check_readable(path)
    with open(p, "rb") as fh:
        head = fh.read(64)
    if not head.lstrip().startswith(b"ISO-10303-21"):
        raise CadError(f"{p}: not a STEP file (no ISO-10303-21 header)")
    reader = STEPCAFControl_Reader()
    reader.SetNameMode(True)
    reader.SetColorMode(True)
    try:
        with _occ.quiet_occt():
            status = reader.ReadFile(str(p))
    except Standard_Failure as exc:
        raise CadError(f"{p}: STEP reader raised: {exc}") from exc
    if status != IFSelect_ReturnStatus.IFSelect_RetDone:
        raise CadError(f"{p}: unreadable STEP file ({status})")
    doc = _xcaf_document()
    with _occ.quiet_occt():
        transferred = reader.Transfer(doc)
    if not transferred:
        raise CadError(f"{p}: STEP transfer failed")
    shape_tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    free = TDF_LabelSequence()
    shape_tool.GetFreeShapes(free)

    out: list[tuple[str, TopoDS_Shape]] = []

    def visit(label: TDF_Label, name: str) -> None:
        if XCAFDoc_ShapeTool.IsAssembly_s(label):
            comps = TDF_LabelSequence()
            XCAFDoc_ShapeTool.GetComponents_s(label, comps, False)
            for k in range(1, comps.Length() + 1):
                comp = comps.Value(k)
                ref = TDF_Label()
                target = ref if XCAFDoc_ShapeTool.GetReferredShape_s(comp, ref) else comp
                visit(target, _label_name(target) or _label_name(comp))
            return
        shape = XCAFDoc_ShapeTool.GetShape_s(label)
        for solid in _occ.solids(shape) or [shape]:
            out.append((name, solid))

    for k in range(1, free.Length() + 1):
        lab = free.Value(k)
        visit(lab, _label_name(lab))
    if not out:
        raise CadError(f"{p}: STEP file holds no shapes")
    return out


def read_iges(path: str | os.PathLike[str]) -> list[TopoDS_Shape]:
    """Read an IGES file into its list of solids, in file order.

    Raises :class:`CadError` if the file is missing, not IGES, or holds no
    solid (e.g. an IGES written in faces mode 0).
    """
    p = _check_readable(path)
    with open(p, "rb") as fh:
        first = fh.readline()
    if len(first.rstrip(b"\r\n")) != 80 or first[72:73] != b"S":
        raise CadError(f"{p}: not an IGES file (first record is not an 80-column start record)")
    IGESControl_Controller.Init_s()
    reader = IGESControl_Reader()
    try:
        with _occ.quiet_occt():
            status = reader.ReadFile(str(p))
            if status == IFSelect_ReturnStatus.IFSelect_RetDone:
                reader.TransferRoots()
    except Standard_Failure as exc:
        raise CadError(f"{p}: IGES reader raised: {exc}") from exc
    if status != IFSelect_ReturnStatus.IFSelect_RetDone:
        raise CadError(f"{p}: unreadable IGES file ({status})")
    out: list[TopoDS_Shape] = []
    for k in range(1, reader.NbShapes() + 1):
        out.extend(_occ.solids(reader.Shape(k)))
    if not out:
        raise CadError(f"{p}: IGES file holds no solid (written in faces mode?)")
    return out


def iges_entity_counts(path: str | os.PathLike[str]) -> dict[int, int]:
    """Count entity types in an IGES file's directory-entry section.

    Each entity has two 'D' records; the type number is in columns 1-8 of the
    first. E.g. ``{186: 2, 514: 2, 510: 68, 128: 64, ...}``.
    """
    counts: Counter[int] = Counter()
    with open(path, "rb") as fh:
        d_line = 0
        for line in fh:
            if line[72:73] == b"D":
                if d_line % 2 == 0:
                    counts[int(line[0:8])] += 1
                d_line += 1
    return dict(sorted(counts.items()))


def iges_spline_degrees(path: str | os.PathLike[str]) -> dict[tuple[int, ...], int]:
    """Degrees of the rational B-spline entities of an IGES file.

    Keys ``(126, degree)`` for curves and ``(128, u_degree, v_degree)`` for
    surfaces, values the number of entities; read from each entity's
    parameter data (126: ``126,K,M,...``; 128: ``128,K1,K2,M1,M2,...``, M the
    degrees). E.g. ``{(126, 3): 516, (128, 3, 3): 256}``.
    """
    entities: list[int] = []
    params: dict[int, list[str]] = {}
    with open(path, "rb") as fh:
        d_line = 0
        for line in fh:
            kind = line[72:73]
            if kind == b"D":
                if d_line % 2 == 0:
                    entities.append(int(line[0:8]))
                d_line += 1
            elif kind == b"P":
                params.setdefault(int(line[64:72]), []).append(line[:64].decode("ascii", "replace"))
    counts: Counter[tuple[int, ...]] = Counter()
    for k, typ in enumerate(entities):
        if typ not in (126, 128):
            continue
        fields = "".join(params.get(2 * k + 1, [])).replace(";", ",").split(",")
        if typ == 126:
            counts[(126, int(fields[2]))] += 1
        else:
            counts[(128, int(fields[3]), int(fields[4]))] += 1
    return dict(sorted(counts.items()))
