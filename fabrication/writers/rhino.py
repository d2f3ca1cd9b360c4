"""Rhino ``gridshell.3dm`` (rhino3dm / openNURBS) of the gridshell, for Rhino and Grasshopper users.

Layers: ``beams`` with the sub-layers ``family 1`` and ``family 2`` (Rhino full paths
``beams::family 1`` …), ``nodes``, ``panels``, ``net`` (the S-CMC edges of M as line curves
``E<edge>``) and ``axes`` (every node axis M_v → M_v + σhG_v as a line ``A<v>``), each with its
colour. Every part is named as in the STEP (``B<edge>-F<family>``, ``N<vertex>``, ``P<face>``)
and carries user text (the schedule's figures in metres and kilograms, its part type when
families are given).

Solids are Rhino extrusions: every part is a right prism over a planar polygon (beam quad,
star-shaped connector section, set-back glass outline), which is exactly what an openNURBS
extrusion with both caps is (a closed, light-weight solid that Rhino turns into a Brep on
demand). The profile keeps the double-precision corners, so nothing is tessellated. Model
units are the mesh's.
"""

from __future__ import annotations

import os
import uuid
from typing import TYPE_CHECKING

import numpy as np

from ..gridshell import prism_items
from ..style import KINDS

if TYPE_CHECKING:
    from scmc.model import SCMCMesh

    from ..families import Families
    from ..gridshell import Gridshell

NAMESPACE = uuid.UUID("9b7f3e0a-51c4-4d8e-a2f1-6c0d3b8e7a14")
UNIT_SYSTEMS = {"m": "Meters", "mm": "Millimeters"}
LAYERS = (  # (full path, colour 0-1 RGB)
    ("beams", KINDS["beam-1"].rgb),
    ("beams::family 1", KINDS["beam-1"].rgb),
    ("beams::family 2", KINDS["beam-2"].rgb),
    ("nodes", KINDS["node"].rgb),
    ("panels", KINDS["panel"].rgb),
    ("net", (0.10, 0.10, 0.10)),
    ("axes", (0.75, 0.10, 0.10)),
)
KIND_LAYER = {"beam-1": "beams::family 1", "beam-2": "beams::family 2", "node": "nodes",
              "panel": "panels"}
USER_TEXT_SKIP = ("kind", "id")


def _layers(model) -> dict[str, int]:
    """Add :data:`LAYERS` (parents first) to ``model``; full path -> layer index."""
    import rhino3dm

    index: dict[str, int] = {}
    for path, rgb in LAYERS:
        parent, _, name = path.rpartition("::")
        layer = rhino3dm.Layer()
        layer.Id = object_id("layer " + path)
        layer.Name = name
        layer.Color = tuple(int(round(255 * c)) for c in rgb) + (255,)
        if parent:
            layer.ParentLayerId = model.Layers.FindIndex(index[parent]).Id
        index[path] = model.Layers.Add(layer)
    return index


def object_id(name: str) -> uuid.UUID:
    """Deterministic object (or layer) id: UUID 5 of the name (openNURBS would draw random ones)."""
    return uuid.uuid5(NAMESPACE, name)


def _attributes(name: str, layer: int, text: dict[str, object]):
    import rhino3dm

    attr = rhino3dm.ObjectAttributes()
    attr.Id = object_id(name)
    attr.Name = name
    attr.LayerIndex = layer
    for key, value in text.items():
        attr.SetUserString(key, f"{value:.10g}" if isinstance(value, float) else str(value))
    return attr


def _extrusion(base: np.ndarray, offset: np.ndarray):
    """Capped extrusion of the planar polygon ``base`` (n, 3), counter-clockwise about ``offset``
    (3,), a normal of its plane: openNURBS extrudes along the profile's plane normal, which
    follows the loop's orientation."""
    import rhino3dm

    loop = base.tolist()
    curve = rhino3dm.PolylineCurve([rhino3dm.Point3d(*p) for p in loop + loop[:1]])
    return rhino3dm.Extrusion.Create(curve, float(np.linalg.norm(offset)), True)


def _line(a: np.ndarray, b: np.ndarray):
    import rhino3dm

    return rhino3dm.LineCurve(rhino3dm.Point3d(*a.tolist()), rhino3dm.Point3d(*b.tolist()))


def gridshell_model(mesh: SCMCMesh, shell: Gridshell, rows: list[dict],
                    families: Families | None = None, prisms: list | None = None):
    """The ``rhino3dm.File3dm`` of the gridshell; ``rows`` are the schedule rows (one per part,
    beams, then nodes, then panels, as :func:`schedule.schedule_rows` gives them), ``prisms``
    those of :func:`gridshell.prism_items` when already at hand."""
    import rhino3dm

    model = rhino3dm.File3dm()
    model.Settings.ModelUnitSystem = getattr(rhino3dm.UnitSystem, UNIT_SYSTEMS[mesh.units])
    layer = _layers(model)
    labels = families.labels_by_name() if families is not None else {}
    for row, (name, kind, base, offset) in zip(rows, prisms or prism_items(mesh, shell)):
        text = {k: v for k, v in row.items() if k not in USER_TEXT_SKIP}
        text["kind"] = row["kind"]
        if name in labels:
            text["type"] = labels[name]
        model.Objects.AddExtrusion(_extrusion(base, offset),
                                   _attributes(row["id"], layer[KIND_LAYER[kind]], text))
    V = mesh.vertices
    for e, (a, b) in enumerate(mesh.edges):
        model.Objects.AddCurve(_line(V[a], V[b]), _attributes(
            f"E{e}", layer["net"], {"family": int(mesh.family[e]), "vertices": f"{a} {b}"}))
    tip = V + shell.nodes.offset
    for v in range(mesh.n_vertices):
        model.Objects.AddCurve(_line(V[v], tip[v]), _attributes(
            f"A{v}", layer["axes"], {"node": f"N{v}", "axis_length": float(shell.nodes.axis_length[v])}))
    return model


def write_3dm(mesh: SCMCMesh, shell: Gridshell, rows: list[dict], path: str | os.PathLike,
              families: Families | None = None, prisms: list | None = None) -> int:
    """Write ``gridshell.3dm`` (openNURBS version 8 archive); returns the number of objects."""
    model = gridshell_model(mesh, shell, rows, families, prisms)
    if not model.Write(str(path), 8):
        raise OSError(f"rhino3dm could not write {path}")
    return len(model.Objects)
