"""The frame of a gridshell cut at its fixed wires (``meta.wires``): the structure the export
builds (:mod:`fabrication.cut`), not the net it was solved on, one row of cells past the wires.

**Nodes**: the mesh nodes inside the walls (``Clipping.node_inside``), one node per crossing of
a wall with a mesh edge and one per wire corner on the edge beam (``EdgeBeam.points``). Every
node lies on its beam's axis line, as in :mod:`.gridshell`: a mesh node at M − (h/2)G, a
crossing at parameter s of edge (a, b) at (1 − s)(M_a − (h/2)G_a) + s(M_b − (h/2)G_b) (the
offset edge is straight), a wire corner P in face f at P − (h/2)Ḡ_f, Ḡ_f the mean of the face's
four G: the offset face M − (h/2)G is planar and parallel to f (G·N is one number at its four
corners), so the corner lies in that offset plane with the crossings of f.

**Members**: every edge wholly inside (its section, its beam plane G_a + G_b), the kept part of
every cut edge (the same section and beam plane, from its inside node to its crossing), and one
member per edge-beam segment with the edge beam's own rectangle: height along the normal N of
the face that holds the segment (``EdgeBeam.faces``; the element's x-y plane contains N), width
in that face's plane, as :func:`fabrication.cut.edge_beam_prisms` draws it. The edge beam runs
through the crossings' nodes: its centroid's offset from them (half its height below, half its
width outside the wire) and the connectors' eccentricities at the wall are not modelled.

**Supports** (``wires``): the edge beam's nodes pinned, the wire being the supporting structure.
``nodes:FILE`` names mesh nodes, which must lie inside the walls; ``planes`` (the uncut net's
boundary) has no meaning here and is refused.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from scmc.clipping import Clipping, clip_at_wires, wires_from_meta
from scmc.errors import SCMCError
from scmc.scmc_mesh import METRES_PER_UNIT, SCMCMesh

from ..style import beam_name
from .gridshell import (PINNED, GridshellSizes, check_sizes, mirror_planes, on_plane, plane_tol,
                        mirror_restraints, read_support_file)
from .model import FrameModel, Restraint
from .sections import rectangles

SAME_POINT = 1e-9     # points closer than this × the mesh's extent are one frame node
VERTEX, CROSSING, CORNER = 0, 1, 2
KIND_NAMES = ("mesh node", "crossing of edge", "corner of wire")


@dataclass(frozen=True)
class FramePoints:
    """Candidate frame points: kind (VERTEX, CROSSING, CORNER), the mesh node, edge or wire it
    belongs to, its point on the mesh (mesh units) and on the beam axis (metres)."""

    kind: np.ndarray
    ref: np.ndarray
    surface: np.ndarray
    axis: np.ndarray


@dataclass(frozen=True)
class CutFrame:
    """The cut gridshell's frame and what each of its nodes and members is."""

    model: FrameModel
    clipping: Clipping
    surface: np.ndarray          # (N, 3) each frame node's point on the mesh, mesh units
    node_kind: np.ndarray        # (N,) VERTEX, CROSSING or CORNER
    node_ref: np.ndarray         # (N,) its mesh node, edge or wire
    member_edge: np.ndarray      # (M,) the mesh edge of each member, −1 for edge-beam segments
    segments: np.ndarray         # (S, 3) wire, segment index and face of each edge-beam member
    edge_nodes: np.ndarray       # frame nodes on an edge beam (the supports of ``wires``)
    vertex_node: np.ndarray      # (V,) the frame node of each mesh node, −1 for those cut away
    counts: dict

    def node_labels(self) -> list[str]:
        """"mesh node v", "crossing of edge e" or "corner of wire w" for every node."""
        return [f"{KIND_NAMES[k]} {r}" for k, r in zip(self.node_kind.tolist(), self.node_ref.tolist())]

    def member_labels(self, family: np.ndarray, cut: np.ndarray) -> tuple[list[str], list[str]]:
        """(names, descriptions): ``B<e>-F<f>`` and "edge e" / "cut edge e" for the beams,
        ``W<w>-S<j>`` and "edge beam w segment j" for the edge beam."""
        edges = self.member_edge[self.member_edge >= 0].tolist()
        names = [beam_name(e, int(family[e])) for e in edges]
        what = [("cut edge " if cut[e] else "edge ") + str(e) for e in edges]
        names += [f"W{w}-S{j}" for w, j, _ in self.segments.tolist()]
        what += [f"edge beam {w} segment {j}" for w, j, _ in self.segments.tolist()]
        return names, what


def mesh_clipping(mesh: SCMCMesh) -> Clipping | None:
    """The mesh cut at the wires its file records; None without ``meta.wires``."""
    wires = wires_from_meta(mesh.meta)
    if wires is None:
        return None
    return clip_at_wires(mesh.vertices, mesh.faces, mesh.edges, wires)


def _on_edges(mesh: SCMCMesh, h: float, edge: np.ndarray, s: np.ndarray) -> FramePoints:
    """Points at parameters ``s`` along edges ``edge``: on the mesh and on the offset edge."""
    m = METRES_PER_UNIT[mesh.units]
    a, b = mesh.edges[edge, 0], mesh.edges[edge, 1]
    X, G = mesh.vertices, mesh.gauss
    surface = X[a] + s[:, None] * (X[b] - X[a])
    axis = (1 - s)[:, None] * (X[a] * m - 0.5 * h * G[a]) + s[:, None] * (X[b] * m - 0.5 * h * G[b])
    return FramePoints(np.full(len(edge), CROSSING), edge, surface, axis)


def _join(*parts: FramePoints) -> FramePoints:
    return FramePoints(*(np.concatenate([getattr(p, k) for p in parts])
                         for k in ("kind", "ref", "surface", "axis")))


def face_edges(mesh: SCMCMesh) -> np.ndarray:
    """(F, 4) the edge index of each side of every face."""
    V = mesh.n_vertices
    key = np.sort(mesh.edges, axis=1) @ np.array([V, 1])
    order = np.argsort(key)
    F = mesh.faces
    sides = np.sort(np.stack([F, np.roll(F, -1, axis=1)], axis=2), axis=2) @ np.array([V, 1])
    at = np.clip(np.searchsorted(key[order], sides), 0, len(key) - 1)
    if not np.array_equal(key[order][at], sides):
        raise SCMCError("a side of a face of the mesh is not one of its edges")
    return order[at]


def beam_points(mesh: SCMCMesh, h: float, points: np.ndarray, faces: np.ndarray, wire: int,
                sides: np.ndarray) -> FramePoints:
    """The frame points of one edge beam's ``points`` (K, 3) (segment ``faces`` (K − 1,)): a
    point on a side of a face it touches is a crossing of that edge, any other a corner of the
    wire in the face of its segment."""
    K = len(points)
    before = faces[np.clip(np.arange(K) - 1, 0, K - 2)]
    after = faces[np.clip(np.arange(K), 0, K - 2)]
    cand = np.hstack([sides[before], sides[after]])                       # (K, 8)
    X = mesh.vertices
    A, B = X[mesh.edges[cand, 0]], X[mesh.edges[cand, 1]]
    d = B - A
    s = np.clip(np.einsum("kci,kci->kc", points[:, None] - A, d) / np.einsum("kci,kci->kc", d, d), 0, 1)
    gap = np.linalg.norm(A + s[..., None] * d - points[:, None], axis=2)
    best = np.argmin(gap, axis=1)
    on = gap[np.arange(K), best] <= SAME_POINT * float(np.ptp(X, axis=0).max())
    crossings = _on_edges(mesh, h, cand[np.arange(K), best][on], s[np.arange(K), best][on])
    m = METRES_PER_UNIT[mesh.units]
    f = after[~on]
    corner_axis = points[~on] * m - 0.5 * h * mesh.gauss[mesh.faces[f]].mean(axis=1)
    corners = FramePoints(np.full(len(f), CORNER), np.full(len(f), wire), points[~on], corner_axis)
    merged = _join(crossings, corners)
    order = np.argsort(np.concatenate([np.flatnonzero(on), np.flatnonzero(~on)]), kind="stable")
    return FramePoints(*(getattr(merged, k)[order] for k in ("kind", "ref", "surface", "axis")))


def part_points(mesh: SCMCMesh, h: float, parts: np.ndarray, kept: np.ndarray) -> FramePoints:
    """The two ends of every kept edge part (``parts`` (E, 2, 3), ``kept`` (E,) bool), in edge
    order: a mesh node where the part ends at one (exactly: ``Clipping.edge_parts`` keeps the
    node's coordinates), else a crossing at the end's parameter along the edge."""
    e = np.repeat(np.flatnonzero(kept), 2)
    P = parts[kept].reshape(-1, 3)
    X = mesh.vertices
    a, b = mesh.edges[e, 0], mesh.edges[e, 1]
    d = X[b] - X[a]
    s = np.einsum("ki,ki->k", P - X[a], d) / np.einsum("ki,ki->k", d, d)
    out = _on_edges(mesh, h, e, s)
    at_a, at_b = (P == X[a]).all(axis=1), (P == X[b]).all(axis=1)
    vertex = np.where(at_a, a, b)
    node = at_a | at_b
    m = METRES_PER_UNIT[mesh.units]
    kind = np.where(node, VERTEX, CROSSING)
    ref = np.where(node, vertex, e)
    axis = np.where(node[:, None], X[vertex] * m - 0.5 * h * mesh.gauss[vertex], out.axis)
    return FramePoints(kind, ref, np.where(node[:, None], X[vertex], out.surface), axis)


def merge_points(points: FramePoints, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Frame node of every candidate point (points within SAME_POINT × ``scale`` are one node,
    represented by the first of them: mesh nodes come first) and the representatives' indices."""
    groups = cKDTree(points.surface).query_ball_point(points.surface, SAME_POINT * scale)
    rep = np.array([min(g) for g in groups])
    firsts, node = np.unique(rep, return_inverse=True)
    return node, firsts


def edge_beam_size(sizes: GridshellSizes) -> tuple[float, float]:
    """(height, width) of the edge beam in metres: the beam's h and b unless given."""
    h = sizes.height if sizes.edge_beam_height is None else sizes.edge_beam_height
    b = sizes.width if sizes.edge_beam_width is None else sizes.edge_beam_width
    return float(h), float(b)


def face_normals(mesh: SCMCMesh, faces: np.ndarray) -> np.ndarray:
    """Unit normals (k, 3) of planar quads, from their diagonals."""
    Q = mesh.vertices[mesh.faces[faces]]
    n = np.cross(Q[:, 2] - Q[:, 0], Q[:, 3] - Q[:, 1])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def frame_points(mesh: SCMCMesh, clipping: Clipping, h: float, kept: np.ndarray
                 ) -> tuple[FramePoints, list[int]]:
    """Every candidate point: the nodes inside, the kept parts' ends (two per kept edge, in
    edge order), then each edge beam's points; and where each of those groups starts."""
    m = METRES_PER_UNIT[mesh.units]
    inside = np.flatnonzero(clipping.node_inside)
    X, G = mesh.vertices, mesh.gauss
    groups = [FramePoints(np.full(len(inside), VERTEX), inside, X[inside], X[inside] * m - 0.5 * h * G[inside]),
              part_points(mesh, h, np.asarray(clipping.edge_parts, float), kept)]
    sides = face_edges(mesh)
    groups += [beam_points(mesh, h, np.asarray(b.points, float), np.asarray(b.faces, int), int(b.wire), sides)
               for b in clipping.edge_beams]
    starts = np.concatenate([[0], np.cumsum([len(g.kind) for g in groups])]).tolist()
    return _join(*groups), starts


def edge_beam_members(clipping: Clipping, node: np.ndarray, starts: list[int]
                      ) -> tuple[np.ndarray, np.ndarray]:
    """(segments (S, 3): wire, index along its edge beam, face; their end nodes (S, 2)) of
    every edge beam (its points are the candidates from ``starts[2]`` on, mapped by ``node``)."""
    segs, ends = [np.zeros((0, 3), int)], [np.zeros((0, 2), int)]
    for k, b in enumerate(clipping.edge_beams):
        idx = node[starts[2 + k]:starts[3 + k]]
        j = np.flatnonzero(idx[:-1] != idx[1:])     # a wire corner on a node: no member
        segs.append(np.column_stack([np.full(len(j), b.wire), j, np.asarray(b.faces, int)[j]]))
        ends.append(np.column_stack([idx[j], idx[j + 1]]))
    return np.vstack(segs).astype(int), np.vstack(ends).astype(int)


def member_sections(mesh: SCMCMesh, sizes: GridshellSizes, edges: np.ndarray, segments: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(v_xy, H, b) of the beams of ``edges`` (beam plane G_a + G_b, h or t·h by b) and of the
    edge-beam ``segments`` (face normal, the edge beam's height by width)."""
    eh, eb = edge_beam_size(sizes)
    h, G, fam = sizes.height, mesh.gauss, mesh.family[edges]
    vxy = np.vstack([G[mesh.edges[edges, 0]] + G[mesh.edges[edges, 1]], face_normals(mesh, segments[:, 2])])
    H = np.concatenate([np.where(fam == 1, h, mesh.t * h), np.full(len(segments), eh)])
    b = np.concatenate([np.full(len(edges), sizes.width), np.full(len(segments), eb)])
    return vxy, H, b


def cut_frame(mesh: SCMCMesh, sizes: GridshellSizes, clipping: Clipping, supports: str = "wires",
              keep: np.ndarray | None = None) -> CutFrame:
    """The frame of ``mesh`` cut at its wires (see the module): the edges with a kept part (and
    in ``keep`` (E,) bool, when given: the beams an export built) and the edge-beam segments."""
    check_sizes(mesh, sizes)
    kept = np.isfinite(np.asarray(clipping.edge_parts, float)).all(axis=(1, 2))
    kept &= True if keep is None else keep
    pts, starts = frame_points(mesh, clipping, sizes.height, kept)
    node, firsts = merge_points(pts, float(np.ptp(mesh.vertices, axis=0).max()))
    segments, seg_ends = edge_beam_members(clipping, node, starts)
    members = np.vstack([node[starts[1]:starts[2]].reshape(-1, 2), seg_ends])
    edges = np.flatnonzero(kept)
    vxy, H, b = member_sections(mesh, sizes, edges, segments)
    kinds, refs, surface = pts.kind[firsts], pts.ref[firsts], pts.surface[firsts]
    edge_nodes = np.unique(node[starts[2]:])
    planes = mirror_planes(mesh)
    on = [on_plane(surface, n, d, plane_tol(mesh)) for n, d in planes]
    share = np.prod([np.where(o[members].all(axis=1), 0.5, 1.0) for o in on], axis=0) if on else 1.0
    vertex_node = np.full(mesh.n_vertices, -1)
    vertex_node[refs[kinds == VERTEX]] = np.flatnonzero(kinds == VERTEX)
    restraints = cut_supports(supports, vertex_node, edge_nodes, mesh.n_vertices)
    model = FrameModel(nodes=pts.axis[firsts], members=members, vxy=vxy, sections=rectangles(H, b, share),
                       restraints=mirror_restraints(restraints, planes, on))
    cut = ~(pts.kind[starts[1]:starts[2]].reshape(-1, 2) == VERTEX).all(axis=1)
    counts = {"mesh nodes": int((kinds == VERTEX).sum()), "crossings": int((kinds == CROSSING).sum()),
              "corners": int((kinds == CORNER).sum()), "edges": int((~cut).sum()),
              "cut edges": int(cut.sum()), "edge-beam segments": len(segments),
              "supported nodes": len(model.restraints)}
    return CutFrame(model=model, clipping=clipping, surface=surface, node_kind=kinds, node_ref=refs,
                    member_edge=np.concatenate([edges, np.full(len(segments), -1)]), segments=segments,
                    edge_nodes=edge_nodes, vertex_node=vertex_node, counts=counts)


def cut_supports(supports: str, vertex_node: np.ndarray, edge_nodes: np.ndarray, n_vertices: int
                 ) -> dict[int, Restraint]:
    """``wires``: the edge beam's nodes pinned; ``nodes:FILE``: the mesh nodes the file names
    (:func:`.gridshell.read_support_file`), each of which must be inside the walls."""
    if supports == "wires":
        return {int(v): PINNED for v in edge_nodes}
    if supports == "planes":
        raise SCMCError("--supports planes holds the uncut net's boundary, which a mesh cut at its "
                        "wires (meta.wires) does not have: use --supports wires or nodes:FILE")
    if not supports.startswith("nodes:"):
        raise SCMCError(f"unknown supports {supports!r}: expected wires, planes or nodes:FILE")
    if not supports[6:]:
        raise SCMCError("--supports nodes:FILE needs the supports file after 'nodes:'")
    out = {}
    for v, r in read_support_file(Path(supports[6:]), n_vertices).items():
        if vertex_node[v] < 0:
            raise SCMCError(f"{supports[6:]}: node {v} lies outside the wires' walls, where the "
                            "gridshell is cut away")
        out[int(vertex_node[v])] = r
    return out
