"""IFC4 ``gridshell.ifc`` of the gridshell, for BIM, façade and structural engineers.

Spatial structure (all entities of IFC4 ADD2 TC1): one ``IfcProject`` → ``IfcSite`` → ``IfcBuilding`` → ``IfcBuildingStorey``
("gridshell roof") that contains every part. Beams are ``IfcMember`` (MEMBER), glass panels
``IfcPlate`` (CURTAIN_PANEL). The node connectors are ``IfcDiscreteAccessory`` (USERDEFINED,
object type NODE_CONNECTOR), not ``IfcMechanicalFastener``: IFC4 reserves the fastener for
bolts, nails, rivets, screws and the like that join parts, while a connector is a fabricated
steel part of its own (a hub with one fin plate per beam, the torsion-free node of Tellier et al.,
AAG 2018, Fig. 4) to which the beams are then fastened, which is what IFC4 calls a discrete
accessory (its enumeration has brackets and anchor plates, hence USERDEFINED).

Geometry is exact: every part is an ``IfcFacetedBrep`` with the prism's planar faces (``geometry.py``),
corner coordinates in metres with full double precision, all placed in one shared
``IfcLocalPlacement`` of the storey. Materials: structural steel S355 and float glass, each with
``Pset_MaterialCommon.MassDensity``. Quantities: ``Qto_MemberBaseQuantities`` (Length, NetVolume,
NetWeight), ``Qto_PlateBaseQuantities`` (Width = thickness, Perimeter, NetArea, NetVolume,
NetWeight), and for connectors, which have no standard set, ``SCMC_ConnectorQuantities``
(Length of the axis, NetVolume, NetWeight); all figures are the schedule's. The property set
``SCMC_Gridshell`` carries t, h, the family and the part type. Part types (congruence families)
become ``IfcMemberType``/``IfcPlateType``/``IfcDiscreteAccessoryType`` objects related to their
members. GlobalIds are derived from the part names (UUID 5), so the file is deterministic.

The ISO 10303-21 text is formatted here, as the STEP writer does (``writers/step_direct.py``), without
ifcopenshell: building the same entities through its Python API costs far more per entity than
formatting them, and the 8,064-edge unduloid has some 700,000 of them (docs/benchmarks.md).
Only the tests use ifcopenshell: they read the file back and run its schema validator (types,
cardinalities and the EXPRESS WHERE rules) on it.
"""

from __future__ import annotations

import base64
import hashlib
import os
import uuid
from typing import TYPE_CHECKING, Iterable

import numpy as np

from scmc.scmc_mesh import METRES_PER_UNIT

from ..geometry import prism_loops
from ..gridshell import prism_items
from ..part21 import EntityWriter as _Writer, header, real as _r, reals as _reals, string as _s
from ..schedule import GLASS_DENSITY, STEEL_DENSITY, BeamRow, EdgeBeamRow, NodeRow, ScheduleRow
from ..style import EDGE_BEAM, KINDS, kind_style

if TYPE_CHECKING:
    from scmc.scmc_mesh import SCMCMesh

    from ..families import Families
    from ..gridshell import Gridshell

NAMESPACE = uuid.UUID("5f0c3c4e-7d39-4c1e-9a51-3d2f0e1b6a70")
STEEL = ("S355 structural steel", "steel", STEEL_DENSITY)
GLASS = ("float glass", "glass", GLASS_DENSITY)
ELEMENTS = {  # kind -> (entity, predefined type, object type, material, quantity set)
    "beam": ("IFCMEMBER", "MEMBER", None, STEEL, "Qto_MemberBaseQuantities"),
    "node": ("IFCDISCRETEACCESSORY", "USERDEFINED", "NODE_CONNECTOR", STEEL, "SCMC_ConnectorQuantities"),
    "panel": ("IFCPLATE", "CURTAIN_PANEL", None, GLASS, "Qto_PlateBaseQuantities"),
    # IFC4's IfcMemberTypeEnum has no edge beam: USERDEFINED with its object (element) type
    EDGE_BEAM: ("IFCMEMBER", "USERDEFINED", "EDGE_BEAM", STEEL, "Qto_MemberBaseQuantities"),
}
QUANTITIES = {  # kind -> (entity, quantity name, schedule column)
    "beam": (("IFCQUANTITYLENGTH", "Length", "length_m"), ("IFCQUANTITYVOLUME", "NetVolume", "volume_m3"),
             ("IFCQUANTITYWEIGHT", "NetWeight", "mass_kg")),
    "node": (("IFCQUANTITYLENGTH", "Length", "axis_length_m"), ("IFCQUANTITYVOLUME", "NetVolume", "volume_m3"),
             ("IFCQUANTITYWEIGHT", "NetWeight", "mass_kg")),
    EDGE_BEAM: (("IFCQUANTITYLENGTH", "Length", "length_m"), ("IFCQUANTITYVOLUME", "NetVolume", "volume_m3"),
                ("IFCQUANTITYWEIGHT", "NetWeight", "mass_kg")),
    "panel": (("IFCQUANTITYLENGTH", "Width", "thickness_m"), ("IFCQUANTITYLENGTH", "Perimeter", "perimeter_m"),
              ("IFCQUANTITYAREA", "NetArea", "area_m2"), ("IFCQUANTITYVOLUME", "NetVolume", "volume_m3"),
              ("IFCQUANTITYWEIGHT", "NetWeight", "mass_kg")),
}
GLASS_TRANSPARENCY = 0.65
HEADER = header("ViewDefinition [DesignTransferView]", "IFC4")
# IFC's base 64 digits in the order of the standard ones (A-Z, a-z, 0-9, +, /)
_TO_IFC_DIGITS = bytes.maketrans(
    b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/",
    b"0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_$")


def guid(text: str) -> str:
    """Deterministic IFC GlobalId of ``text`` (quoted): its UUID 5 written as IFC's 22 base-64
    digits, most significant first. The 128 bits, padded to 18 bytes, are 24 standard base-64
    digits whose first two are zero; the other 22, mapped to IFC's digits, are the GlobalId."""
    digest = hashlib.sha1(NAMESPACE.bytes + text.encode()).digest()[:16]
    n = int.from_bytes(digest, "big") & ~(0xF000 << 64) | (0x5000 << 64)  # version 5
    n = n & ~(0xC000 << 48) | (0x8000 << 48)                               # RFC 4122 variant
    return "'" + base64.b64encode(n.to_bytes(18, "big"))[2:].translate(_TO_IFC_DIGITS).decode() + "'"


def _refs(ids: Iterable[int]) -> str:
    return "(" + ",".join(f"#{i}" for i in ids) + ")"


def _context(w: _Writer, name: str) -> dict[str, int]:
    """Units, representation context, project → site → building → storey, materials, styles."""
    ctx: dict[str, int] = {}
    units = [w.add(f"IFCSIUNIT(*,.{kind}.,{prefix},.{unit}.)") for kind, prefix, unit in (
        ("LENGTHUNIT", "$", "METRE"), ("AREAUNIT", "$", "SQUARE_METRE"),
        ("VOLUMEUNIT", "$", "CUBIC_METRE"), ("MASSUNIT", ".KILO.", "GRAM"),
        ("PLANEANGLEUNIT", "$", "RADIAN"))]
    mass = w.add(f"IFCDERIVEDUNITELEMENT(#{units[3]},1)")
    length = w.add(f"IFCDERIVEDUNITELEMENT(#{units[0]},-3)")
    units.append(w.add(f"IFCDERIVEDUNIT((#{mass},#{length}),.MASSDENSITYUNIT.,$)"))
    assignment = w.add(f"IFCUNITASSIGNMENT({_refs(units)})")
    origin = w.add("IFCCARTESIANPOINT((0.,0.,0.))")
    axes = w.add(f"IFCAXIS2PLACEMENT3D(#{origin},$,$)")
    model = ctx["model"] = w.add(f"IFCGEOMETRICREPRESENTATIONCONTEXT($,'Model',3,1.E-09,#{axes},$)")
    ctx["body"] = w.add(f"IFCGEOMETRICREPRESENTATIONSUBCONTEXT('Body','Model',*,*,*,*,#{model},$,"
                        ".MODEL_VIEW.,$)")
    parent = w.add(f"IFCPROJECT({guid('project')},$,{_s(name)},'S-CMC steel-glass gridshell',$,$,$,"
                   f"(#{model}),#{assignment})")
    placement = "$"
    for entity, label, tail in (("IFCSITE", "site", ",$,$,$,$,$"), ("IFCBUILDING", "building", ",$,$,$"),
                                ("IFCBUILDINGSTOREY", "gridshell roof", ",$")):
        placement = f"#{w.add(f'IFCLOCALPLACEMENT({placement},#{axes})')}"
        node = w.add(f"{entity}({guid(label)},$,{_s(label)},$,$,{placement},$,$,.ELEMENT.{tail})")
        w.add(f"IFCRELAGGREGATES({guid('aggregates ' + label)},$,$,$,#{parent},(#{node}))")
        parent = node
    ctx["storey"] = parent
    ctx["placement"] = w.add(f"IFCLOCALPLACEMENT({placement},#{axes})")
    for mat_name, category, density in (STEEL, GLASS):
        mat = ctx[mat_name] = w.add(f"IFCMATERIAL({_s(mat_name)},$,{_s(category)})")
        prop = w.add(f"IFCPROPERTYSINGLEVALUE('MassDensity',$,IFCMASSDENSITYMEASURE({_r(density)}),$)")
        w.add(f"IFCMATERIALPROPERTIES('Pset_MaterialCommon',$,(#{prop}),#{mat})")
    for kind in KINDS:
        ctx["style " + kind] = _surface_style(w, kind)
    return ctx


def _surface_style(w: _Writer, kind: str) -> int:
    """The surface style of one kind of part (the glass translucent)."""
    colour = w.add(f"IFCCOLOURRGB($,{','.join(_r(float(c)) for c in kind_style(kind).rgb)})")
    transparency = GLASS_TRANSPARENCY if kind == "panel" else 0.0
    shading = w.add(f"IFCSURFACESTYLESHADING(#{colour},{_r(transparency)})")
    return w.add(f"IFCSURFACESTYLE({_s(kind)},.BOTH.,(#{shading}))")


def _brep(w: _Writer, base: np.ndarray, offset: np.ndarray, scale: float) -> int:
    """``IfcFacetedBrep`` of the prism over ``base`` (n, 3, counter-clockwise about ``offset``
    (3,)), in metres."""
    xyz = _reals((np.concatenate([base, base + offset]) * scale).ravel())
    pts = [w.add(f"IFCCARTESIANPOINT(({xyz[3 * i]},{xyz[3 * i + 1]},{xyz[3 * i + 2]}))")
           for i in range(2 * len(base))]
    faces = []
    for loop in prism_loops(len(base)):
        poly = w.add(f"IFCPOLYLOOP({_refs(pts[i] for i in loop)})")
        bound = w.add(f"IFCFACEOUTERBOUND(#{poly},.T.)")
        faces.append(w.add(f"IFCFACE((#{bound}))"))
    return w.add(f"IFCFACETEDBREP(#{w.add(f'IFCCLOSEDSHELL({_refs(faces)})')})")


def _element(w: _Writer, ctx: dict[str, int], name: str, kind: str, row: ScheduleRow, brep: int,
             label: str | None, common: list[str]) -> int:
    """The element of one part, with its shape, quantities and property set."""
    entity, predefined, object_type, _, qto = ELEMENTS[row.kind]
    if "style " + kind not in ctx:      # the edge beam's, declared when the first one comes
        ctx["style " + kind] = _surface_style(w, kind)
    w.add(f"IFCSTYLEDITEM(#{brep},(#{ctx['style ' + kind]}),$)")
    rep = w.add(f"IFCSHAPEREPRESENTATION(#{ctx['body']},'Body','Brep',(#{brep}))")
    shape = w.add(f"IFCPRODUCTDEFINITIONSHAPE($,$,(#{rep}))")
    tag = _s(label) if label else "$"
    otype = _s(object_type) if object_type else "$"
    element = w.add(f"{entity}({guid(name)},$,{_s(name)},$,{otype},#{ctx['placement']},#{shape},"
                    f"{tag},.{predefined}.)")
    specs = QUANTITIES[row.kind]
    values = _reals(np.array([getattr(row, col) for _, _, col in specs], dtype=float))
    quantities = [w.add(f"{q}('{qname}',$,$,{v},$)") for (q, qname, _), v in zip(specs, values)]
    qset = w.add(f"IFCELEMENTQUANTITY({guid(name + ' qto')},$,'{qto}',$,'scmc-fab schedule',"
                 f"{_refs(quantities)})")
    w.add(f"IFCRELDEFINESBYPROPERTIES({guid(name + ' quantities')},$,$,$,(#{element}),#{qset})")
    props = list(common)
    if isinstance(row, BeamRow):
        props += [f"'family',$,IFCINTEGER({int(row.family)})",
                  f"'section height',$,IFCPOSITIVELENGTHMEASURE({_r(float(row.height_m))})"]
    if isinstance(row, EdgeBeamRow):
        props += [f"'wire',$,IFCINTEGER({int(row.wire)})", f"'face',$,IFCINTEGER({int(row.face)})",
                  f"'section height',$,IFCPOSITIVELENGTHMEASURE({_r(float(row.height_m))})"]
    if isinstance(row, NodeRow):
        props.append(f"'valence',$,IFCINTEGER({int(row.valence)})")
    if label:
        props.append(f"'part type',$,IFCLABEL({_s(label)})")
    pids = [w.add(f"IFCPROPERTYSINGLEVALUE({p},$)") for p in props]
    pset = w.add(f"IFCPROPERTYSET({guid(name + ' pset')},$,'SCMC_Gridshell',$,{_refs(pids)})")
    w.add(f"IFCRELDEFINESBYPROPERTIES({guid(name + ' properties')},$,$,$,(#{element}),#{pset})")
    return element


def write_ifc(mesh: SCMCMesh, shell: Gridshell, rows: list[ScheduleRow], path: str | os.PathLike,
              families: Families | None = None, prisms: list | None = None,
              site_origin=None) -> int:
    """Write ``gridshell.ifc``; ``rows`` are the schedule rows (beams, nodes, panels, as
    :func:`schedule.schedule_rows` gives them), ``prisms`` those of :func:`gridshell.prism_items`
    when already at hand. A ``site_origin`` other than 0 (the mesh's coordinates are then
    relative to it, :mod:`fabrication.site`) is the model's map conversion (IFC4
    ``IfcMapConversion``: eastings, northings, height of the local origin), written last so
    that every other entity keeps its number. Returns the number of building elements."""
    w = _Writer()
    ctx = _context(w, "gridshell")
    scale = METRES_PER_UNIT[mesh.units]
    labels = families.labels_by_name() if families is not None else {}
    common = [f"'t',$,IFCREAL({_r(float(mesh.t))})",
              f"'h',$,IFCPOSITIVELENGTHMEASURE({_r(shell.sizes.height * scale)})"]
    by_material: dict[str, list[int]] = {STEEL[0]: [], GLASS[0]: []}
    by_type: dict[tuple[str, str], list[int]] = {}
    elements = []
    for row, (name, kind, base, offset) in zip(rows, prisms or prism_items(mesh, shell)):
        label = labels.get(name)
        element = _element(w, ctx, name, kind, row, _brep(w, base, offset, scale), label, common)
        elements.append(element)
        by_material[ELEMENTS[row.kind][3][0]].append(element)
        if label:
            by_type.setdefault((row.kind, label), []).append(element)
    w.add(f"IFCRELCONTAINEDINSPATIALSTRUCTURE({guid('contained')},$,$,$,{_refs(elements)},#{ctx['storey']})")
    for mat_name, related in by_material.items():
        if related:
            w.add(f"IFCRELASSOCIATESMATERIAL({guid('material ' + mat_name)},$,$,$,{_refs(related)},"
                  f"#{ctx[mat_name]})")
    for (kind, label), related in by_type.items():
        entity, predefined, object_type, _, _ = ELEMENTS[kind]
        otype = _s(object_type) if object_type else "$"
        typ = w.add(f"{entity}TYPE({guid('type ' + label)},$,{_s(label)},$,$,$,$,$,{otype},.{predefined}.)")
        w.add(f"IFCRELDEFINESBYTYPE({guid('defines ' + label)},$,$,$,{_refs(related)},#{typ})")
    if site_origin is not None and any(site_origin):
        e, n, z = (float(c) * scale for c in site_origin)
        crs = w.add("IFCPROJECTEDCRS('site coordinates of the scmc-mesh',$,$,$,$,$,$)")
        w.add(f"IFCMAPCONVERSION(#{ctx['model']},#{crs},{_r(e)},{_r(n)},{_r(z)},$,$,$)")
    w.save(path, HEADER)
    return len(elements)
