"""The loads of a gridshell cut at its fixed wires (:mod:`.cutframe`), in SI units.

Each panel of the clipping (``Clipping.panels``: whole faces and faces cut by a wall) carries
its glass, 2,500 kg/m³ × thickness × the area of its set-back polygon as the export cuts the
glass (:func:`fabrication.cut.clipped_panels`: the clipped polygon set back by half the joint
from every side, the cut side included; an uncut face keeps the quad's homothety about its
incircle; a polygon the setback consumes has no glass), and snow on its plan area (the
clipped polygon's horizontal projection). Each panel's load is shared equally by its polygon's
distinct vertices, every one of which is a frame node (a mesh node inside, a crossing or a wire
corner). The steel's weight runs along every member, the edge beam's included.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from scmc.clipping import Clipping
from scmc.errors import SCMCError
from scmc.film.polygon import polygon_area_2d
from scmc.scmc_mesh import METRES_PER_UNIT, SCMCMesh
from scmc.validation import length_for_mesh

from ..cut import clipped_panels
from ..panels import face_planes, outlines_from, setback_polygons
from ..schedule import GLASS_DENSITY
from .cutexport import CutExport, glass_masses, read_cut_export, segment_runs, straight_run_ends
from .cutframe import SAME_POINT, CutFrame, cut_frame
from .gridshell import steel_weight
from .model import DOF, FrameModel, check_model
from .run import Load
from .sections import GRAVITY, Sections, rectangles

# a panel corner this close (× the mesh's extent) to a frame node is that node: the corners are
# the clipping's points lifted onto the face planes, the nodes the same points taken on the
# edges (4.6e-16 apart on the window at 0.2 m cells)
PANEL_CORNER = SAME_POINT


def panel_nodes(frame: CutFrame, mesh: SCMCMesh) -> list[np.ndarray]:
    """The distinct frame nodes at the corners of every panel of the clipping."""
    tree = cKDTree(frame.surface)
    scale = float(np.ptp(mesh.vertices, axis=0).max())
    out = []
    for p in frame.clipping.panels:
        d, i = tree.query(np.asarray(p.polygon, float))
        if d.max() > PANEL_CORNER * scale:
            x, y, z = np.asarray(p.polygon)[int(np.argmax(d))]
            raise SCMCError(f"a corner of panel P{p.face} at ({x:.6g}, {y:.6g}, {z:.6g}) is no node "
                            "of the cut frame")
        out.append(np.unique(i))
    return out


def glass_areas(mesh: SCMCMesh, clipping: Clipping, joint_m: float) -> np.ndarray:
    """(P,) the glass area (m²) of every panel of the clipping, set back as the export cuts
    it; 0 where the setback consumes the panel."""
    m = METRES_PER_UNIT[mesh.units]
    joint = length_for_mesh(joint_m / m, "joint width", mesh.vertices, mesh.edges, mesh.units)
    planes = face_planes(mesh)
    polys = setback_polygons(mesh, planes, joint / 2)
    uncut = (polys, outlines_from(mesh, planes, polys, joint))
    faces, _, _, lines, _ = clipped_panels(mesh, planes, clipping, joint, uncut)
    out, j = np.zeros(len(clipping.panels)), 0
    for k, p in enumerate(clipping.panels):       # the kept ones, in the clipping's order
        if j < len(faces) and faces[j] == int(p.face):
            out[k], j = lines[j].area_mm2 * 1e-6, j + 1
    return out


def plan_areas(mesh: SCMCMesh, clipping: Clipping) -> np.ndarray:
    """(P,) the plan area (m²) of every panel's clipped polygon."""
    m = METRES_PER_UNIT[mesh.units]
    return np.array([abs(polygon_area_2d(np.asarray(p.polygon, float)[:, :2])) for p in clipping.panels]) * m * m


def to_panel_nodes(n_nodes: int, nodes: list[np.ndarray], force: np.ndarray) -> np.ndarray:
    """Nodal loads (6N,): each panel's downward ``force`` (P,) shared equally by its nodes."""
    f = np.zeros((n_nodes, DOF))
    idx = np.concatenate(nodes)
    share = np.repeat(force / np.array([len(n) for n in nodes]), [len(n) for n in nodes])
    np.add.at(f[:, 2], idx, -share)
    return f.ravel()


def cut_snow(frame: CutFrame, mesh: SCMCMesh, nodes: list[np.ndarray], s_kn: float,
             half: bool = False) -> np.ndarray:
    """Nodal loads (6N,) of snow s (kN/m² of plan) on every panel or, with ``half``, on those
    whose polygon's mean corner lies on the side x ≥ x̄ of the frame's plan."""
    area = plan_areas(mesh, frame.clipping)
    if half:
        cx = np.array([np.asarray(p.polygon, float)[:, 0].mean() for p in frame.clipping.panels])
        x = frame.surface[:, 0]
        area = np.where(cx >= 0.5 * (x.min() + x.max()), area, 0.0)
    return to_panel_nodes(frame.model.n_nodes, nodes, 1e3 * s_kn * area)


def cut_sections(frame: CutFrame, export: CutExport) -> Sections:
    """The sections of the export's schedule: its beam rows' and edge-beam runs' rows."""
    row = np.full(int(frame.member_edge.max(initial=-1)) + 1, -1)
    row[export.edges] = np.arange(len(export.edges))
    beams = row[frame.member_edge[frame.member_edge >= 0]]
    runs = segment_runs(frame.clipping, frame.segments, export)
    H = np.concatenate([export.height[beams], export.run_height[runs]])
    b = np.concatenate([export.width[beams], export.run_width[runs]])
    return rectangles(H, b, frame.model.sections.share)


def edge_cut(mesh: SCMCMesh, clipping: Clipping) -> np.ndarray:
    """(E,) bool: a wall cuts the edge's kept part off one of its nodes."""
    P = np.asarray(clipping.edge_parts, float)
    X = mesh.vertices
    return ~((P[:, 0] == X[mesh.edges[:, 0]]).all(axis=1) & (P[:, 1] == X[mesh.edges[:, 1]]).all(axis=1))


def build_cut(mesh: SCMCMesh, clipping: Clipping, options) -> tuple[FrameModel, dict[str, Load]]:
    """The cut frame (:func:`.cutframe.cut_frame`) and its load cases (``options``: the
    :class:`.study.AnalysisOptions`); with an export, its schedule's sections and masses."""
    export = None if options.export is None else read_cut_export(Path(options.export), mesh, clipping)
    keep = None
    if export is not None:
        keep = np.zeros(mesh.n_edges, bool)
        keep[export.edges] = True
    frame = cut_frame(mesh, options.sizes, clipping, options.supports, keep)
    model = frame.model if export is None else replace(frame.model, sections=cut_sections(frame, export))
    nodes = panel_nodes(frame, mesh)
    area = glass_areas(mesh, clipping, options.sizes.joint)
    glass = GLASS_DENSITY * options.sizes.glass_thickness * area
    if export is not None:
        glass = glass_masses(export, clipping, area > 0)
    weight = to_panel_nodes(model.n_nodes, nodes, GRAVITY * glass)
    if export is not None:
        np.add.at(weight.reshape(-1, DOF)[:, 2], frame.vertex_node[export.nodes], -GRAVITY * export.connectors)
    names, what = frame.member_labels(mesh.family, edge_cut(mesh, clipping))
    counts = {**frame.counts, "edge-beam solids": len(straight_run_ends(clipping)[0]),
              "panels": len(clipping.panels), "glass panels": int((area > 0).sum())}
    model = replace(model, labels={"frame": "cut at the wires", "counts": counts, "members": names,
                                   "member_what": what, "node_what": frame.node_labels()})
    check_model(model)
    loads = {}
    for name, value in options.loads.items():
        if name == "self":
            nodal, member = steel_weight(model)
            loads[name] = Load(nodal + weight, member)
        else:
            loads[name] = Load(cut_snow(frame, mesh, nodes, value, half=name == "snow-half"))
    return model, loads
