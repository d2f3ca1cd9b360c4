"""The gridshell cut at its fixed wires: cut beams, clipped glass panels and the edge beam.

An S-CMC solved one row of cells past its film's fixed wires is cut by each wire's vertical
wall (:func:`scmc.clipping.clip_at_wires`). This module turns that clipping into parts:

- a beam whose edge crosses a wall keeps its edge's kept part (``Clipping.edge_parts``); its
  end at the wall is cut square (perpendicular to the edge, in the beam plane) where its
  farthest corner meets the wall (:func:`wall_normals`), so that no part of it passes the wall
  into the edge beam beyond (an end where the wall's direction is not known, at a mirror
  plane's image, is cut at the kept part's end); the end at a node keeps its clearance from
  the node axis. A beam whose kept part is too short to clear its connector is dropped;
- a node outside the walls (``Clipping.node_inside``) has no connector;
- a face cut by a wall is a polygon in its plane (convex unless a wire turns inwards inside
  it); its glass is that polygon, without its straight corners, set back by half the joint
  from every side, the cut side included (for an uncut tangential quad this is the homothety
  about the incircle of :mod:`fabrication.panels`, which uncut faces keep); a side the setback
  consumes disappears, a polygon it consumes whole has no glass; its cut sheet marks the
  largest inscribed circle (the Chebyshev centre);
- the edge beam is one straight prism per straight run of ``Clipping.edge_beams`` (consecutive
  segments of one face that run straight on): in its face's plane, its inner top edge on the
  wire, its width outward (away from the film, so it butts against the cut beam ends and the
  glass without overlapping them), its height along the face normal on the steel side (−N, as
  every beam lies between M and M − hG).

Faces wholly outside are not in the clipping and so have no panel. Everything is in the mesh's
units; a mesh without wires never reaches this module.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from scmc.clipping import Clipping
from scmc.scmc_mesh import METRES_PER_UNIT, SCMCMesh

from .geometry import BeamSet, oriented, rowdot, signed_area, unit
from .panels import FacePlanes, PanelOutline
from .style import edge_beam_name, panel_name

# a kept part's end within this fraction of its edge's length from a node ends at that node
AT_NODE = 1e-9
# corners of a clipped polygon closer than this fraction of its longest side are one corner
SAME_CORNER = 1e-9
# sides turning by less than this angle (rad) run straight on
STRAIGHT = 1e-9
# edge-beam segments whose joint lies off the chord of the two by less than this fraction of
# the polyline's extent run straight on: a distance, not an angle, since a model in site
# coordinates resolves its points to ~1e-9 m only, and short segments there turn by 1e-6 rad
STRAIGHT_GAP = 1e-6


@dataclass(frozen=True)
class EdgeBeamSet:
    """One prism per straight run of the edge beams: ``base`` (S, 4, 3) in its face plane (the
    run and its outward offset by the width), ``offset`` (S, 3) = −height·N of the face."""

    wire: np.ndarray       # (S,) wire index
    face: np.ndarray       # (S,) face whose plane holds the segment
    base: np.ndarray       # (S, 4, 3)
    offset: np.ndarray     # (S, 3)
    length: np.ndarray     # (S,) run length
    ends: np.ndarray       # (S, 2, 3) the run on the wire: the prism's inner top edge
    height: float
    width: float

    @property
    def names(self) -> list[str]:
        return [edge_beam_name(j) for j in range(len(self.length))]

    @property
    def volume(self) -> np.ndarray:
        return self.length * self.height * self.width


@dataclass(frozen=True)
class WireCut:
    """The parts of a gridshell cut at its wires (indices into the mesh's edges, nodes, faces)."""

    clipping: Clipping
    beam_kept: np.ndarray        # (E,) bool: the edge has a beam
    node_kept: np.ndarray        # (V,) bool: the node has a connector
    panel_faces: np.ndarray      # (P,) face of every glass panel
    panel_clipped: np.ndarray    # (P,) bool: a wall cut it
    glass_base: list[np.ndarray]  # (k, 3) per panel, underside of the glass
    glass_offset: np.ndarray     # (P, 3)
    panel_polys: list[np.ndarray]  # (k, 3) per panel, set-back polygon in the face plane
    outlines: list[PanelOutline]
    edge_beams: EdgeBeamSet
    dropped: dict[str, int] = field(default_factory=dict)

    def counts(self) -> dict[str, int]:
        """Beams, connectors, glass panels and edge-beam solids of the cut gridshell."""
        return {"beams": int(self.beam_kept.sum()), "nodes": int(self.node_kept.sum()),
                "panels": len(self.panel_faces), "edge_beams": len(self.edge_beams.length)}


def cut_beams(mesh: SCMCMesh, beams: BeamSet, clearance: float, parts: np.ndarray,
              walls: np.ndarray | None = None) -> tuple[BeamSet, np.ndarray]:
    """The beams ending at the walls: each prism's corners slid along its edge to the kept
    part's ends that are not nodes (a square cut), and with ``walls`` (E, 2, 3), the outward
    horizontal normal of the wall at each of the two points of ``parts`` (NaN: none known,
    :func:`wall_normals`), further back until no corner of the end passes the wall; (beams,
    kept (E,) bool)."""
    V = mesh.vertices
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    d = V[b] - V[a]
    L = np.linalg.norm(d, axis=1)
    u = d / L[:, None]
    finite = np.isfinite(parts).all(axis=(1, 2))
    P = np.where(finite[:, None, None], parts, V[a][:, None])
    along = rowdot(P - V[a][:, None], u[:, None])
    order = np.argsort(along, axis=1)
    s = np.take_along_axis(along, order, axis=1)                           # (E, 2) kept span
    s_old = rowdot(beams.base - V[a][:, None], u[:, None])                  # (E, 4) corners
    # corners 0, 3 end at v (top, bottom), 1, 2 at w (geometry.beam_prisms)
    cut_v = s[:, 0] > AT_NODE * L
    cut_w = s[:, 1] < (1 - AT_NODE) * L
    s_new = s_old.copy()
    s_new[cut_v[:, None] & np.array([True, False, False, True])] = np.repeat(s[cut_v, 0], 2)
    s_new[cut_w[:, None] & np.array([False, True, True, False])] = np.repeat(s[cut_w, 1], 2)
    if walls is not None:
        walls = np.take_along_axis(walls, order[..., None], axis=1)      # towards v, towards w
        for end, corners, sign, cut in ((0, [0, 3], 1.0, cut_v), (1, [1, 2], -1.0, cut_w)):
            ends = beams.base[:, corners] + (s_new - s_old)[:, corners, None] * u[:, None]
            corner_pts = np.concatenate([ends, ends + beams.offset[:, None]], axis=1)
            s_new[:, corners] += sign * _past_wall(V[a] + s[:, end, None] * u, -sign * u, walls[:, end],
                                                   corner_pts, cut)[:, None]
    base = beams.base + (s_new - s_old)[..., None] * u[:, None]
    top, bottom = s_new[:, 1] - s_new[:, 0], s_new[:, 2] - s_new[:, 3]
    kept = finite & (np.minimum(top, bottom) > 0.05 * clearance)
    return replace(beams, base=base, length_top=top, length_bottom=bottom), kept


def _past_wall(at: np.ndarray, out: np.ndarray, wall: np.ndarray, corners: np.ndarray,
               cut: np.ndarray) -> np.ndarray:
    """(E,) how far to move a square end (through ``at`` on the wall, its edge leaving the film
    along ``out``) back along its edge so that its ``corners`` (E, 4, 3) lie on the film's side
    of the wall of outward normal ``wall``: the farthest corner's distance past it over the
    edge's rate towards it. Zero where the end is not ``cut``, the wall unknown, or the edge
    runs along it."""
    w = np.nan_to_num(wall)[:, :2]
    past = np.max(np.einsum("eki,ei->ek", (corners - at[:, None])[..., :2], w), axis=1)
    rate = rowdot(out[:, :2], w)
    ok = cut & np.isfinite(wall).all(axis=1) & (rate > 1e-6) & (past > 0)
    return np.where(ok, past / np.where(ok, rate, 1.0), 0.0)


def wall_normals(mesh: SCMCMesh, clipping: Clipping) -> np.ndarray:
    """(E, 2, 3) the outward horizontal normal of the wall at each of the two points of every
    edge's kept part (``Clipping.edge_parts``) that is a point of an edge beam: the wire's
    direction there in plan, the film on its left; NaN elsewhere."""
    from scipy.spatial import cKDTree

    pts, normals = [], []
    for beam in clipping.edge_beams:
        P = np.asarray(beam.points, float)[:, :2]
        if len(P) < 2:
            continue
        # the segment from each point to the next (the last: from the one before): a crossing
        # and its neighbours, crossings or the wire's corners, lie on one straight piece
        t = np.diff(P, axis=0)
        t = np.vstack([t, t[-1:]])
        n = np.column_stack([t[:, 1], -t[:, 0], np.zeros(len(P))])
        pts.append(P)
        normals.append(n / np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None])
    parts = np.asarray(clipping.edge_parts, float)
    out = np.full(parts.shape, np.nan)
    ok = np.isfinite(parts).all(axis=(1, 2))
    if not pts or not ok.any():
        return out
    dist, at = cKDTree(np.vstack(pts)).query(parts[ok][..., :2].reshape(-1, 2))
    m = np.vstack(normals)[at]
    m[dist > 1e-9 * float(np.ptp(mesh.vertices, axis=0).max())] = np.nan
    out[ok] = m.reshape(-1, 2, 3)
    return out


def straight_runs(points: np.ndarray, faces: np.ndarray, closed: bool
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The segments of one edge-beam polyline (``points`` (M, 3), segment ``faces`` (M − 1,))
    merged where consecutive segments lie in one face and run straight on (their joint within
    STRAIGHT_GAP of the extent off their chord; a wire sampled densely has a corner at every
    sample, a beam one only where the wire turns):
    (starts (S, 3), ends (S, 3), faces (S,)); zero-length segments are dropped. A closed
    polyline (``closed``, last point the first) whose first and last runs join is joined there."""
    a, b = points[:-1], points[1:]
    length = np.linalg.norm(b - a, axis=1)
    a, b, f = a[length > 0], b[length > 0], np.asarray(faces)[length > 0]
    if not len(a):
        return a, b, f
    length = np.linalg.norm(b - a, axis=1)
    d = (b - a) / length[:, None]
    nxt, l_next = np.roll(d, -1, axis=0), np.roll(length, -1)
    # the joint's distance from the chord of its two segments (their sine times the harmonic
    # half of their lengths)
    gap = np.linalg.norm(np.cross(d, nxt), axis=1) * length * l_next / (length + l_next)
    extent = float(np.ptp(points, axis=0).max())
    joins = (f == np.roll(f, -1)) & (gap <= STRAIGHT_GAP * extent) & (rowdot(d, nxt) > 0)
    joins[-1] = joins[-1] and closed and len(a) > 1 and not joins.all()
    start = np.flatnonzero(~np.roll(joins, 1))           # a run starts after a non-joining end
    end = np.roll(start, -1) - 1                         # the last run may wrap to the first
    return a[start], b[end % len(a)], f[start]


def edge_beam_prisms(planes: FacePlanes, clipping: Clipping, height: float, width: float
                     ) -> EdgeBeamSet:
    """One prism per straight run of every edge beam (:func:`straight_runs`; see the module
    docstring)."""
    p0, p1, wire, face = [np.zeros((0, 3))], [np.zeros((0, 3))], [np.zeros(0, int)], [np.zeros(0, int)]
    for beam in clipping.edge_beams:
        pts = np.asarray(beam.points, float)
        closed = len(pts) > 2 and bool(np.array_equal(pts[0], pts[-1]))
        a, b, f = straight_runs(pts, np.asarray(beam.faces, int), closed)
        p0.append(a)
        p1.append(b)
        wire.append(np.full(len(a), int(beam.wire)))
        face.append(f)
    a, b = np.concatenate(p0), np.concatenate(p1)
    wire_, face_ = np.concatenate(wire).astype(int), np.concatenate(face).astype(int)
    d = b - a
    N = planes.normal[face_]
    out = unit(np.cross(d, N))
    # the film lies left of its wire in plan: outward is to the right, (d_y, −d_x)
    right = np.stack([d[:, 1], -d[:, 0], np.zeros(len(d))], axis=1)
    out = np.where((rowdot(out, right) < 0)[:, None], -out, out)
    base = np.stack([a, b, b + width * out, a + width * out], axis=1)
    offset = -height * N
    return EdgeBeamSet(wire=wire_, face=face_, base=oriented(base, offset) if len(base) else base,
                       offset=offset, length=np.linalg.norm(d, axis=1), ends=np.stack([a, b], axis=1),
                       height=float(height), width=float(width))


def inward_offset(poly: np.ndarray, normal: np.ndarray, setback: float) -> np.ndarray | None:
    """The polygon ``poly`` (k, 3), counter-clockwise about ``normal``, without straight or
    repeated corners (:func:`clean_polygon`), with every side moved ``setback`` inwards in its
    plane; None when nothing is left. A convex polygon is the intersection of the moved sides'
    half-planes, cut out of ``poly`` one at a time (Sutherland-Hodgman), so that a side the
    setback consumes simply disappears; a polygon with a reflex corner (a wire turning inside
    the face) has every corner moved along its bisector to where its moved sides meet, and
    None when a side would turn round."""
    side = np.roll(poly, -1, axis=0) - poly
    inward = unit(np.cross(normal, side))           # left of each side about N
    turn = rowdot(np.cross(np.roll(side, 1, axis=0), side), normal)
    if np.any(turn < 0):
        prev = np.roll(inward, 1, axis=0)
        out = poly + setback * (inward + prev) / (1 + rowdot(inward, prev))[:, None]
        moved = np.roll(out, -1, axis=0) - out
        return None if np.any(rowdot(moved, side) <= 0) else out
    out = poly
    for k in range(len(poly)):
        dist = (out - poly[k]) @ inward[k] - setback
        keep = []
        for i in range(len(out)):
            a, b = dist[i], dist[(i + 1) % len(out)]
            if a >= 0:
                keep.append(out[i])
            if (a >= 0) != (b >= 0):
                keep.append(out[i] + a / (a - b) * (out[(i + 1) % len(out)] - out[i]))
        out = np.array(keep).reshape(-1, 3)
        if len(out) < 3:
            return None
    out = clean_polygon(out, normal)
    area = float(np.linalg.norm(0.5 * np.cross(out, np.roll(out, -1, axis=0)).sum(axis=0)))
    return out if len(out) >= 3 and area > SAME_CORNER * float(np.ptp(poly, axis=0).max()) ** 2 else None


def clean_polygon(poly: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """``poly`` without repeated corners (a wall through a node gives one twice) and without
    corners where it runs straight on (every sample of a densely sampled straight wire)."""
    side = np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1)
    poly = poly[side > SAME_CORNER * side.max()]
    d = unit(np.roll(poly, -1, axis=0) - poly)
    prev = np.roll(d, 1, axis=0)
    straight = (np.abs(rowdot(np.cross(prev, d), normal)) <= STRAIGHT) & (rowdot(prev, d) > 0)
    return poly[~straight]


def chebyshev_circle(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre (2,) and radius of the largest circle inside the convex counter-clockwise polygon
    ``xy`` (k, 2) (inside every side's half-plane, for one with reflex corners): max r subject to mᵢ·(c − pᵢ) ≥ r for the inward side normals mᵢ (a linear
    programme; for a tangential quad, its incircle)."""
    from scipy.optimize import linprog

    side = np.roll(xy, -1, axis=0) - xy
    m = np.stack([-side[:, 1], side[:, 0]], axis=1) / np.linalg.norm(side, axis=1)[:, None]
    A = np.hstack([-m, np.ones((len(m), 1))])
    res = linprog([0.0, 0.0, -1.0], A_ub=A, b_ub=-rowdot(m, xy), bounds=[(None, None)] * 3,
                  method="highs")
    if not res.success:        # a polygon with reflex corners whose sides' half-planes never meet
        return xy.mean(axis=0), 0.0
    return res.x[:2], float(res.x[2])


def clipped_outline(f: int, poly: np.ndarray, normal: np.ndarray, factor: float) -> PanelOutline:
    """The flat cut outline (mm) of set-back polygon ``poly`` of face ``f``, as
    :func:`fabrication.panels.flat_outlines` lays a quad out: first side along +x, bounding box
    at the origin."""
    e1 = unit(poly[1] - poly[0])
    e2 = np.cross(normal, e1)
    rel = poly - poly[0]
    xy = np.stack([rel @ e1, rel @ e2], axis=1) * factor
    xy = xy - xy.min(axis=0)
    centre, radius = chebyshev_circle(xy)
    return PanelOutline(name=panel_name(f), face=f, outline_mm=xy, area_mm2=float(signed_area(xy)),
                        centre_mm=centre, inradius_mm=radius)


def clipped_panels(mesh: SCMCMesh, planes: FacePlanes, clipping: Clipping, joint: float,
                   uncut: tuple[np.ndarray, list[PanelOutline]]
                   ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray], list[PanelOutline], int]:
    """Faces, clipped flags, set-back polygons and outlines of the clipping's panels, and the
    number of clipped faces the setback consumes. Uncut faces keep the quads of the whole
    gridshell (``uncut``: its set-back polygons (F, 4, 3) and outlines)."""
    polys, outlines = uncut
    factor = METRES_PER_UNIT[mesh.units] / METRES_PER_UNIT["mm"]
    faces, flags, out_polys, out_lines, lost = [], [], [], [], 0
    for panel in clipping.panels:
        f = int(panel.face)
        if not panel.clipped:
            poly, line = polys[f], outlines[f]
        else:
            N = planes.normal[f]
            P = np.asarray(panel.polygon, float)
            P = P - ((P - planes.centre[f]) @ N)[:, None] * N        # onto the plane, exactly
            poly = inward_offset(clean_polygon(oriented(P, N), N), N, joint / 2)
            if poly is None:
                lost += 1
                continue
            line = clipped_outline(f, poly, N, factor)
        faces.append(f)
        flags.append(bool(panel.clipped))
        out_polys.append(poly)
        out_lines.append(line)
    return np.array(faces, int), np.array(flags, bool), out_polys, out_lines, lost


def wire_cut(mesh: SCMCMesh, beams: BeamSet, clearance: float, planes: FacePlanes,
             glass: tuple[np.ndarray, float], uncut: tuple[np.ndarray, list[PanelOutline]],
             clipping: Clipping, sizes: tuple[float, float, float]) -> tuple[BeamSet, WireCut]:
    """The cut beams and the :class:`WireCut` of a gridshell: ``glass`` its glass offsets
    (F, 3) (thickness along the face normals) and the glass setback above the face planes,
    ``uncut`` its set-back quads and outlines, ``sizes`` (joint, edge-beam height, edge-beam
    width)."""
    joint, height, width = sizes
    glass_offset, setback = glass[0], glass[1]
    cut, kept = cut_beams(mesh, beams, clearance, np.asarray(clipping.edge_parts, float),
                          wall_normals(mesh, clipping))
    faces, flags, polys, outlines, lost = clipped_panels(mesh, planes, clipping, joint, uncut)
    base = [p + setback * planes.normal[f] for f, p in zip(faces, polys)]
    edge = edge_beam_prisms(planes, clipping, height, width)
    inside = np.asarray(clipping.node_inside, bool)
    dropped = {"beams": int(np.isfinite(clipping.edge_parts).all(axis=(1, 2)).sum() - kept.sum()),
               "panels": lost, "near": near_edge_beam(mesh.vertices[inside], edge, clearance)}
    return cut, WireCut(clipping=clipping, beam_kept=kept, node_kept=inside,
                        panel_faces=faces, panel_clipped=flags, glass_base=base,
                        glass_offset=glass_offset[faces] if len(faces) else np.zeros((0, 3)),
                        panel_polys=polys, outlines=outlines, edge_beams=edge, dropped=dropped)


def near_edge_beam(points: np.ndarray, edge: EdgeBeamSet, reach: float) -> int:
    """How many of ``points`` (the connectors' nodes) lie within ``reach`` (the clearance, to
    which their fins extend) of an edge beam's inner edge: their fins may reach into it."""
    if not len(points) or not len(edge.length):
        return 0
    a, b = edge.ends[:, 0], edge.ends[:, 1]
    d = b - a
    t = np.clip(np.einsum("psi,si->ps", points[:, None] - a[None], d) / rowdot(d, d), 0.0, 1.0)
    gap = np.linalg.norm(points[:, None] - (a[None] + t[..., None] * d[None]), axis=2)
    return int(np.count_nonzero(gap.min(axis=1) < reach))


def clipped_panel_outlines(mesh: SCMCMesh, joint: float | None = None) -> list[PanelOutline] | None:
    """The flat outlines (mm) of the glass panels of ``mesh`` cut at its fixed wires, as the
    export cuts them (``joint`` in the mesh's units, ``None``: 0.02 m); None for a mesh whose
    file records no wires."""
    from scmc.clipping import clip_at_wires, wires_from_meta
    from scmc.validation import length_for_mesh

    from .panels import default_joint, face_planes, outlines_from, setback_polygons

    wires = wires_from_meta(mesh.meta)
    if wires is None:
        return None
    planes = face_planes(mesh)
    joint = default_joint(mesh.units) if joint is None else joint
    joint = length_for_mesh(joint, "joint width", mesh.vertices, mesh.edges, mesh.units)
    polys = setback_polygons(mesh, planes, joint / 2)
    clipping = clip_at_wires(mesh.vertices, mesh.faces, mesh.edges, wires)
    uncut = (polys, outlines_from(mesh, planes, polys, joint))
    return clipped_panels(mesh, planes, clipping, joint, uncut)[3]
