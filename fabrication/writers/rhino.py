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

The file is byte-reproducible: openNURBS would record the path it writes to and the time of
writing (the revision history's creation and last-edit times). The archive is therefore
encoded in memory (``File3dm.Encode``, which records no path), both times are set to
2000-01-01 00:00:00 UTC, the fixed time stamp of the STEP and IFC headers, with the chunk's
CRC recomputed, and the bytes are written by Python.
"""

from __future__ import annotations

import base64
import math
import os
import struct
import uuid
import zlib
from typing import TYPE_CHECKING

import numpy as np

from ..gridshell import prism_items
from ..style import EDGE_BEAM, EDGE_BEAM_STYLE, KINDS

if TYPE_CHECKING:
    from scmc.scmc_mesh import SCMCMesh

    from ..families import Families
    from ..gridshell import Gridshell
    from ..schedule import ScheduleRow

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
              "panel": "panels", EDGE_BEAM: "edge beams"}
# the layer of the edge beams, added only to a gridshell cut at its wires
EDGE_BEAM_LAYER = ("edge beams", EDGE_BEAM_STYLE.rgb)
USER_TEXT_SKIP = ("kind", "id")
# openNURBS archive layout (opennurbs_3dm.h): a 32-byte start, then chunks of a 4-byte type code
# and an 8-byte length (or value, for short chunks); the revision history sits in the
# properties table, its payload ends with a CRC-32 of the rest.
START_BYTES = 32
TCODE_SHORT = 0x80000000
TCODE_PROPERTIES_TABLE = 0x10000014
TCODE_PROPERTIES_REVISIONHISTORY = 0x20008021
# struct tm of 2000-01-01 00:00:00 UTC, as openNURBS writes it: sec, min, hour, mday, mon,
# year - 1900, wday (a Saturday), yday (ON_BinaryArchive::WriteTime writes these 8 ints)
FIXED_TIME = (0, 0, 0, 1, 0, 100, 6, 0)


def _layers(model, edge_beams: bool = False) -> dict[str, int]:
    """Add :data:`LAYERS` (parents first), and the edge beams' when there are some, to
    ``model``; full path -> layer index."""
    import rhino3dm

    index: dict[str, int] = {}
    for path, rgb in LAYERS + ((EDGE_BEAM_LAYER,) if edge_beams else ()):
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


def _extrusion(base: list, height: float):
    """Capped extrusion of the planar polygon ``base`` (n corners, as lists), counter-clockwise
    about the extrusion direction: openNURBS extrudes along the profile's plane normal, which
    follows the loop's orientation."""
    import rhino3dm

    curve = rhino3dm.PolylineCurve([rhino3dm.Point3d(*p) for p in base + base[:1]])
    return rhino3dm.Extrusion.Create(curve, height, True)


def _line(a: list, b: list):
    import rhino3dm

    return rhino3dm.LineCurve(rhino3dm.Point3d(*a), rhino3dm.Point3d(*b))


def gridshell_model(mesh: SCMCMesh, shell: Gridshell, rows: list[ScheduleRow],
                    families: Families | None = None, prisms: list | None = None):
    """The ``rhino3dm.File3dm`` of the gridshell; ``rows`` are the schedule rows (one per part,
    beams, then nodes, then panels, as :func:`schedule.schedule_rows` gives them), ``prisms``
    those of :func:`gridshell.prism_items` when already at hand."""
    import rhino3dm

    model = rhino3dm.File3dm()
    model.Settings.ModelUnitSystem = getattr(rhino3dm.UnitSystem, UNIT_SYSTEMS[mesh.units])
    prisms = prisms or prism_items(mesh, shell)
    layer = _layers(model, shell.cut is not None)
    labels = families.labels_by_name() if families is not None else {}
    for row, (name, kind, base, offset) in zip(rows, prisms):
        text = {k: v for k, v in row.to_dict().items() if k not in USER_TEXT_SKIP}
        text["kind"] = row.kind
        if name in labels:
            text["type"] = labels[name]
        height = math.sqrt(float(offset.dot(offset)))   # the bits of np.linalg.norm(offset)
        model.Objects.AddExtrusion(_extrusion(base.tolist(), height),
                                   _attributes(row.id, layer[KIND_LAYER[kind]], text))
    _net_lines(model, mesh, shell, layer)
    return model


def _net_lines(model, mesh: SCMCMesh, shell: Gridshell, layer: dict[str, int]) -> None:
    """The S-CMC edges (their kept parts, cut at the wires) and the axes of the nodes that
    have a connector."""
    V = mesh.vertices.tolist()
    family = mesh.family.tolist()
    ends = [(V[a], V[b]) for a, b in mesh.edges.tolist()]
    nodes = range(mesh.n_vertices)
    if shell.cut is not None:
        parts = shell.cut.clipping.edge_parts
        ends = [(p[0].tolist(), p[1].tolist()) if np.isfinite(p).all() else None for p in parts]
        nodes = np.flatnonzero(shell.cut.node_kept).tolist()
    for e, (a, b) in enumerate(mesh.edges.tolist()):
        if ends[e] is not None:
            model.Objects.AddCurve(_line(*ends[e]), _attributes(
                f"E{e}", layer["net"], {"family": family[e], "vertices": f"{a} {b}"}))
    tip = (mesh.vertices + shell.nodes.offset).tolist()
    axis_length = shell.nodes.axis_length.tolist()
    for v in nodes:
        model.Objects.AddCurve(_line(V[v], tip[v]), _attributes(
            f"A{v}", layer["axes"], {"node": f"N{v}", "axis_length": axis_length[v]}))


def write_3dm(mesh: SCMCMesh, shell: Gridshell, rows: list[ScheduleRow], path: str | os.PathLike,
              families: Families | None = None, prisms: list | None = None) -> int:
    """Write ``gridshell.3dm`` (openNURBS version 8 archive, byte-reproducible: see the module
    docstring); returns the number of objects."""
    import rhino3dm

    model = gridshell_model(mesh, shell, rows, families, prisms)
    options = rhino3dm.File3dmWriteOptions()
    options.Version = 8
    encoded = model.Encode(options)
    if not encoded:
        raise OSError(f"rhino3dm could not write {path}")
    with open(path, "wb") as fh:
        fh.write(fixed_revision_times(base64.b64decode(encoded)))
    return len(model.Objects)


def fixed_revision_times(archive: bytes) -> bytes:
    """``archive`` with the creation and last-edit times of its revision history set to
    :data:`FIXED_TIME` and the chunk's CRC-32 recomputed; ``ValueError`` if the archive is not
    laid out as openNURBS 8 writes it."""
    start, length = _chunk(archive, START_BYTES, len(archive), TCODE_PROPERTIES_TABLE)
    start, length = _chunk(archive, start, start + length, TCODE_PROPERTIES_REVISIONHISTORY)
    payload, crc = archive[start:start + length - 4], archive[start + length - 4:start + length]
    if struct.unpack("<I", crc)[0] != zlib.crc32(payload) or payload[:1] != b"\x10":
        raise ValueError("unexpected 3dm revision history (not openNURBS version 1.0 with a CRC)")
    # version byte, created-by string, creation time, last-edited-by string, last-edit time,
    # revision count
    out, pos, times = bytearray(payload), 1, []
    for _ in range(2):
        (n,) = struct.unpack_from("<I", payload, pos)
        pos += 4 + 2 * n                                   # UTF-16 characters
        times.append(pos)
        pos += 32
    if pos + 4 != len(payload):
        raise ValueError("unexpected 3dm revision history length")
    for at in times:
        out[at:at + 32] = struct.pack("<8i", *FIXED_TIME)
    return (archive[:start] + bytes(out) + struct.pack("<I", zlib.crc32(out))
            + archive[start + length:])


def _chunk(archive: bytes, pos: int, end: int, tcode: int) -> tuple[int, int]:
    """(payload offset, payload length) of the first chunk of type ``tcode`` among the chunks
    from ``pos`` to ``end``."""
    while pos + 12 <= end:
        code, value = struct.unpack_from("<Iq", archive, pos)
        if code == tcode:
            return pos + 12, value
        pos += 12 + (0 if code & TCODE_SHORT else value)
    raise ValueError(f"no 3dm chunk {tcode:#010x} where openNURBS 8 writes it")
