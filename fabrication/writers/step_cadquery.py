"""STEP AP214 assembly with named, coloured parts, built as a ``cadquery.Assembly``.

Tree: ``gridshell`` → ``beams`` / ``nodes`` / ``panels`` → one product per part named
``B<edge>-F<family>``, ``N<vertex>``, ``P<face>``, coloured per kind. cadquery turns the
assembly into an OCCT XCAF document (``toCAF``: tree, names, colours), which is written with
the settings of cadquery's ``exportAssembly`` and two additions it cannot make: the instances
of the sub-assemblies get their names (``toCAF`` leaves them unnamed, so they re-import as
"4", "5", "6"), and the header carries a fixed time stamp, so the file is deterministic.
Lengths are written in the mesh's units, so a re-import in the same unit gives the same numbers.
This is the reference writer; :mod:`fabrication.writers.step_direct` writes the same parts much faster.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Iterable

import build123d as bd
from OCP.IFSelect import IFSelect_RetDone
from OCP.Interface import Interface_Static
from OCP.Message import Message, Message_Gravity
from OCP.TCollection import TCollection_ExtendedString
from OCP.TDataStd import TDataStd_Name
from OCP.TDocStd import TDocStd_Document
from OCP.XCAFDoc import XCAFDoc_DocumentTool

from scmc.errors import SCMCError
from scmc.scmc_mesh import METRES_PER_UNIT

from ..style import GROUPS, KINDS, kind_style

STEP_UNIT = {"m": "M", "mm": "MM"}
TIME_STAMP = "2000-01-01T00:00:00"  # the direct writer's, so both files are reproducible


@dataclass(frozen=True)
class NamedSolid:
    """One leaf of the assembly: its part name, its kind (a key of :data:`style.KINDS`) and
    its B-rep."""

    name: str
    kind: str
    solid: bd.Solid


def quiet_occt() -> None:
    """Keep OCCT's translator statistics off stdout (they would mix with CLI output)."""
    printers = Message.DefaultMessenger_s().Printers()
    for i in range(1, printers.Length() + 1):
        printers.Value(i).SetTraceLevel(Message_Gravity.Message_Fail)


def gridshell_assembly(parts: Iterable[NamedSolid]):
    """``cadquery.Assembly`` ``gridshell`` → beams / nodes / panels → one coloured leaf per part."""
    import cadquery as cq

    colours = {kind: cq.Color(*style.rgb) for kind, style in KINDS.items()}
    groups = {g: cq.Assembly(name=g) for g in GROUPS}
    for part in parts:
        style = kind_style(part.kind)     # the edge beam's group and colour join when it comes
        colour = colours.setdefault(part.kind, cq.Color(*style.rgb))
        # the same TopoDS_Solid: build123d and cadquery share one OCP
        groups.setdefault(style.group, cq.Assembly(name=style.group)).add(
            cq.Solid(part.solid.wrapped), name=part.name, color=colour)
    root = cq.Assembly(name="gridshell")
    for group in groups.values():
        root.add(group)  # copies the group once, after it is complete
    return root


def write_step(parts: Iterable[NamedSolid], path: str | os.PathLike, units: str) -> int:
    """Write ``parts`` as one assembly; returns the number of parts written."""
    from cadquery.occ_impl.assembly import toCAF
    from OCP.STEPCAFControl import STEPCAFControl_Writer
    from OCP.STEPControl import STEPControl_AsIs
    from OCP.XSControl import XSControl_WorkSession

    quiet_occt()
    assembly = gridshell_assembly(parts)
    count = sum(len(group.children) for group in assembly.children)
    _, doc = toCAF(assembly, coloredSTEP=True)
    XCAFDoc_DocumentTool.SetLengthUnit_s(doc, METRES_PER_UNIT[units])
    _name_instances(doc)
    writer = STEPCAFControl_Writer(XSControl_WorkSession(), False)
    writer.SetColorMode(True)
    writer.SetLayerMode(True)
    writer.SetNameMode(True)
    # as cadquery.occ_impl.exporters.assembly.exportAssembly, without p-curves (planar faces)
    Interface_Static.SetIVal_s("write.surfacecurve.mode", 0)
    Interface_Static.SetIVal_s("write.precision.mode", 0)
    Interface_Static.SetCVal_s("xstep.cascade.unit", STEP_UNIT[units])
    Interface_Static.SetCVal_s("write.step.unit", STEP_UNIT[units])
    if not writer.Transfer(doc, STEPControl_AsIs):
        raise SCMCError(f"STEP translation failed for {path}")
    _fixed_header(writer, os.path.basename(str(path)))
    if writer.Write(str(path)) != IFSelect_RetDone:
        raise SCMCError(f"cannot write {path}")
    return count


def _name_instances(doc: TDocStd_Document) -> None:
    """Give every unnamed component label the name of the shape it places."""
    from OCP.TDF import TDF_Label, TDF_LabelSequence

    shapes = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    labels = TDF_LabelSequence()
    shapes.GetShapes(labels)
    for i in range(1, labels.Length() + 1):
        if not shapes.IsAssembly_s(labels.Value(i)):
            continue
        comps = TDF_LabelSequence()
        shapes.GetComponents_s(labels.Value(i), comps, False)
        for j in range(1, comps.Length() + 1):
            comp, ref = comps.Value(j), TDF_Label()
            if _label_name(comp) or not shapes.GetReferredShape_s(comp, ref):
                continue
            TDataStd_Name.Set_s(comp, TCollection_ExtendedString(_label_name(ref)))


def _fixed_header(writer, name: str) -> None:
    """FILE_NAME with the file's name and a fixed time stamp instead of the current time."""
    from OCP.APIHeaderSection import APIHeaderSection_MakeHeader
    from OCP.TCollection import TCollection_HAsciiString

    model = writer.ChangeWriter().Model()
    header = APIHeaderSection_MakeHeader(model)
    header.SetName(TCollection_HAsciiString(name))
    header.SetTimeStamp(TCollection_HAsciiString(TIME_STAMP))
    header.Apply(model)


def _label_name(label) -> str:
    # FindAttribute crashes (OCP 7.9) on a label without the attribute: ask IsAttribute first
    if not label.IsAttribute(TDataStd_Name.GetID_s()):
        return ""
    attr = TDataStd_Name()
    label.FindAttribute(TDataStd_Name.GetID_s(), attr)
    return attr.Get().ToExtString()


def read_step_parts(path: str | os.PathLike, units: str) -> list[tuple[str, bd.Solid]]:
    """Re-import a STEP assembly: (name, solid) for every leaf part, lengths in ``units``."""
    from OCP.STEPCAFControl import STEPCAFControl_Reader
    from OCP.TDF import TDF_LabelSequence
    from OCP.TopAbs import TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer

    quiet_occt()
    doc = TDocStd_Document(TCollection_ExtendedString("XmlXCAF"))
    reader = STEPCAFControl_Reader()
    Interface_Static.SetCVal_s("xstep.cascade.unit", STEP_UNIT[units])
    reader.SetNameMode(True)
    reader.SetColorMode(True)
    if reader.ReadFile(str(path)) != IFSelect_RetDone or not reader.Transfer(doc):
        raise SCMCError(f"cannot read STEP file {path}")
    shapes = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    labels = TDF_LabelSequence()
    shapes.GetShapes(labels)
    out = []
    for i in range(1, labels.Length() + 1):
        label = labels.Value(i)
        if shapes.IsAssembly_s(label) or not shapes.IsSimpleShape_s(label):
            continue
        # cadquery stores each part as a compound holding the solid
        exp = TopExp_Explorer(shapes.GetShape_s(label), TopAbs_SOLID)
        while exp.More():
            out.append((_label_name(label), bd.Solid(exp.Current())))
            exp.Next()
    return out
