"""Fabrication geometry of an S-CMC gridshell, as plain numpy prisms.

Every part is a right prism over a planar polygon: a beam is its trimmed beam quad thickened
symmetrically about the beam plane, a node connector is a star-shaped plate prism along the
node axis, a glass panel is the set-back face polygon thickened along the face normal. A prism
is stored as its base polygon (n, 3), counter-clockwise about the extrusion vector, and that
vector (3,); the B-rep is built from it without any boolean (``brep.py``).

Geometry after ``docs/method.md``, "Orthotropic edge offset": M + σhG is parallel to M and the edge lines
lie at distance h (family 1) or t·h (family 2), so the beam of edge (v, w) is the planar quad
(M_v, M_w, M_w + σhG_w, M_v + σhG_v) and every beam plane at v contains the node axis through
M_v and M_v + σhG_v. σ = −1 puts the beams inside, between M and M − hG, with the glass outside
(G points to the convex side of M+).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from scmc.errors import SCMCError
from scmc.scmc_mesh import SCMCMesh


def unit(x: np.ndarray) -> np.ndarray:
    """Row-wise unit vectors."""
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def rowdot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products."""
    return np.einsum("...i,...i->...", a, b)


@dataclass(frozen=True)
class Sizes:
    """Member sizes in mesh units, derived once per mesh (see :func:`connector_sizes`)."""

    height: float          # h: family-1 beam height; family 2 gets t·h
    width: float           # beam width b, symmetric about the beam plane
    side: int              # σ: beams between M and M + σhG (−1: inside, glass outside)
    fin_thickness: float   # connector fin plate thickness
    hub_radius: float      # distance of the fin roots from the node axis
    clearance: float       # beams end this far from the node axis (in the beam plane)
    fin_gap: float         # gap between a fin tip and its beam end


@dataclass(frozen=True)
class BeamSet:
    """One prism per edge: ``base`` (E, 4, 3) at −b/2 off the beam plane, ``offset`` (E, 3) = b·n."""

    base: np.ndarray
    offset: np.ndarray
    normal: np.ndarray        # beam-plane unit normals n_e (E, 3)
    section_height: np.ndarray  # distance between the two edge lines (E,) ≈ h or t·h
    length_top: np.ndarray    # trimmed length on the M side (E,)
    length_bottom: np.ndarray  # trimmed length on the M + σhG side (E,)

    @property
    def volume(self) -> np.ndarray:
        """Exact prism volumes b·H·(L_top + L_bottom)/2."""
        width = np.linalg.norm(self.offset, axis=1)
        return width * self.section_height * 0.5 * (self.length_top + self.length_bottom)


@dataclass(frozen=True)
class NodeSet:
    """One star prism per vertex: ``base[v]`` (n_v, 3) at M_v, ``offset`` (V, 3) = σhG_v."""

    base: list[np.ndarray]
    offset: np.ndarray
    valence: np.ndarray

    @property
    def axis_length(self) -> np.ndarray:
        return np.linalg.norm(self.offset, axis=1)

    @property
    def volume(self) -> np.ndarray:
        return np.array([prism_volume(b, o) for b, o in zip(self.base, self.offset)])


def polygon_area_vector(poly: np.ndarray) -> np.ndarray:
    """Newell vector area of a closed 3D polygon (n, 3) or a batch (..., n, 3)."""
    return 0.5 * np.cross(poly, np.roll(poly, -1, axis=-2)).sum(axis=-2)


def signed_area(xy: np.ndarray) -> np.ndarray:
    """Signed areas of 2D polygons (n, 2) or a batch (..., n, 2); positive when counter-clockwise."""
    x, y = xy[..., 0], xy[..., 1]
    return 0.5 * (x * np.roll(y, -1, -1) - np.roll(x, -1, -1) * y).sum(-1)


def ccw_2d(points: np.ndarray) -> np.ndarray:
    """A 2D polygon (n, 2) in counter-clockwise vertex order (reversed when clockwise)."""
    return points if signed_area(points) > 0 else points[::-1]


def prism_volume(base: np.ndarray, offset: np.ndarray) -> float:
    """Volume of the right or oblique prism over a planar polygon."""
    return float(abs(rowdot(polygon_area_vector(base), offset)))


@lru_cache(maxsize=None)
def prism_loops(n: int) -> tuple[tuple[int, ...], ...]:
    """Face loops of a prism with base vertices 0..n−1 (CCW about the offset) and top n..2n−1,
    each counter-clockwise seen from outside: bottom (reversed base), top, then the n sides."""
    bottom = tuple(range(n - 1, -1, -1))
    top = tuple(range(n, 2 * n))
    sides = tuple((i, (i + 1) % n, n + (i + 1) % n, n + i) for i in range(n))
    return (bottom, top) + sides


def oriented(base: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """Base polygon (n, 3) or batch (K, n, 3) reordered, where needed, to run counter-clockwise
    about ``offset`` (3,) or (K, 3)."""
    flip = rowdot(polygon_area_vector(base), offset) <= 0
    if base.ndim == 2:
        return base[::-1] if flip else base
    out = base.copy()
    out[flip] = base[flip, ::-1]
    return out


def incident(mesh: SCMCMesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Half-edges out of every vertex: (vertex, edge, other end), sorted by vertex."""
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    e = np.arange(mesh.n_edges)
    vert = np.concatenate([a, b])
    edge = np.concatenate([e, e])
    other = np.concatenate([b, a])
    order = np.argsort(vert, kind="stable")
    return vert[order], edge[order], other[order]


def node_frames(mesh: SCMCMesh, side: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Axis unit vector a_v = σG_v/|G_v| and a right-handed cross-section basis (e1, e2)."""
    axis = unit(side * mesh.gauss)
    trial = np.where(np.abs(axis[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    e1 = unit(np.cross(axis, trial))
    e2 = np.cross(axis, e1)
    return axis, e1, e2


def fin_angles(mesh: SCMCMesh, side: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per half-edge: (vertex, edge, in-plane direction d ⟂ axis, angle of d about the axis)."""
    vert, edge, other = incident(mesh)
    axis, e1, e2 = node_frames(mesh, side)
    out = mesh.vertices[other] - mesh.vertices[vert]
    a = axis[vert]
    d = unit(out - rowdot(out, a)[:, None] * a)
    ang = np.arctan2(rowdot(d, e2[vert]), rowdot(d, e1[vert]))
    order = np.lexsort((ang, vert))
    return vert[order], edge[order], d[order], ang[order]


def min_fin_gap(mesh: SCMCMesh, side: int) -> float:
    """Smallest angle between consecutive beams around any node axis (radians)."""
    vert, _, _, ang = fin_angles(mesh, side)
    best = math.pi
    starts = np.flatnonzero(np.r_[True, vert[1:] != vert[:-1]])
    ends = np.r_[starts[1:], len(vert)]
    for s, e in zip(starts, ends):
        if e - s < 2:
            continue
        th = ang[s:e]
        gaps = np.diff(np.r_[th, th[0] + 2 * math.pi])
        best = min(best, float(gaps.min()))
    return best


def connector_sizes(mesh: SCMCMesh, height: float, width: float, side: int = -1) -> Sizes:
    """Fin, hub and clearance sizes from the beam section and the tightest node angle.

    Two plates of half-thickness τ through a common axis at angle α stop overlapping at
    distance τ / tan(α/2) from the axis; beams (τ = b/2) must start, and fin roots (τ = t_f/2)
    must sit, beyond that distance at every node (with a 20 % margin).
    """
    alpha = min_fin_gap(mesh, side)
    if alpha < math.radians(5):
        raise SCMCError(f"two beams meet at {math.degrees(alpha):.2f}° around a node axis; "
                        "cannot place connectors")
    fin_t = width / 3.0
    hub_r = max(0.75 * width, 1.2 * (fin_t / 2) / math.tan(alpha / 2))
    fin_gap = 0.05 * width
    clearance = max(hub_r + width + fin_gap, 1.2 * (width / 2) / math.tan(alpha / 2))
    return Sizes(height=height, width=width, side=side, fin_thickness=fin_t, hub_radius=hub_r,
                 clearance=clearance, fin_gap=fin_gap)


def beam_prisms(mesh: SCMCMesh, sizes: Sizes, connected: np.ndarray | None = None) -> BeamSet:
    """Trimmed, thickened beam quads (``docs/method.md``, "Orthotropic edge offset").

    In the beam plane (coordinates s along the edge, q towards M + σhG) the beam lies between
    the edge line q = 0 and the offset edge line q = H; each end is the node axis line shifted
    by the clearance c perpendicular to itself, so end faces are parallel to the node axes.
    ``connected`` (E,) bool: the beams that run between two connectors; only those are
    refused when too short for the clearance at both ends (the others end at a wire's wall,
    :func:`fabrication.cut.cut_beams`, or lie beyond it and are dropped).
    """
    V, G, s_ = mesh.vertices, mesh.gauss, sizes.side
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    d = V[b] - V[a]
    L = np.linalg.norm(d, axis=1)
    u = d / L[:, None]
    gv, gw = s_ * G[a], s_ * G[b]
    n = unit(np.cross(u, gv + gw))
    p = np.cross(n, u)
    h = sizes.height
    H = 0.5 * h * (rowdot(gv, p) + rowdot(gw, p))
    c = sizes.clearance
    s_v0, s_vH = _end_line(rowdot(gv, u), rowdot(gv, p), c, H, +1.0)
    s_w0, s_wH = _end_line(rowdot(gw, u), rowdot(gw, p), c, H, -1.0)
    top0, top1, bot0, bot1 = s_v0, L + s_w0, s_vH, L + s_wH
    short = np.minimum(top1 - top0, bot1 - bot0)
    if connected is not None:       # beams cut at a wall, or beyond it, end there instead
        short = np.where(connected, short, np.inf)
    if np.any(short <= 0.05 * c):
        e = int(np.argmin(short))
        raise SCMCError(f"edge {e} (length {L[e]:.4g}) is too short for connectors of clearance "
                        f"{c:.4g} at both ends; use a smaller --beam-width or --beam-height")
    s2 = np.stack([top0, top1, bot1, bot0], axis=1)
    q2 = np.stack([np.zeros_like(H), np.zeros_like(H), H, H], axis=1)
    base = (V[a][:, None, :] + s2[..., None] * u[:, None, :] + q2[..., None] * p[:, None, :]
            - 0.5 * sizes.width * n[:, None, :])
    return BeamSet(base=base, offset=sizes.width * n, normal=n, section_height=H,
                   length_top=top1 - top0, length_bottom=bot1 - bot0)


def _end_line(a_s: np.ndarray, a_q: np.ndarray, c: float, H: np.ndarray,
              direction: float) -> tuple[np.ndarray, np.ndarray]:
    """s-coordinates where the axis line, shifted by c towards ``direction``·s, meets q = 0 and q = H.

    The axis through the node (origin of (s, q)) has in-plane direction (a_s, a_q) with a_q > 0;
    its unit normal with s-component of sign ``direction`` is direction·(a_q, −a_s)/|a|.
    """
    norm = np.hypot(a_s, a_q)
    o_s, o_q = direction * c * a_q / norm, -direction * c * a_s / norm
    s0 = o_s + (0.0 - o_q) / a_q * a_s
    sH = o_s + (H - o_q) / a_q * a_s
    return s0, sH


def node_prisms(mesh: SCMCMesh, sizes: Sizes) -> NodeSet:
    """Torsion-free connectors: a hub along the node axis with one fin per beam, in its plane.

    The cross-section perpendicular to the axis is a star polygon: for each incident beam a fin
    strip of thickness t_f along the beam direction, from the hub radius to the beam end minus
    a gap, joined by hub sides; wide angular gaps (boundary nodes) get extra hub corners so the
    hub stays round. The prism runs along the axis from M_v to M_v + σhG_v, so each fin lies in
    its beam's plane (which contains the axis) and never reaches a beam (which starts at c).
    """
    vert, _, _, ang = fin_angles(mesh, sizes.side)
    axis, e1, e2 = node_frames(mesh, sizes.side)
    tf2 = sizes.fin_thickness / 2
    r_root, r_tip = sizes.hub_radius, sizes.clearance - sizes.fin_gap
    rho_r, d_r = math.hypot(r_root, tf2), math.atan2(tf2, r_root)
    rho_t, d_t = math.hypot(r_tip, tf2), math.atan2(tf2, r_tip)
    starts = np.searchsorted(vert, np.arange(mesh.n_vertices))
    ends = np.searchsorted(vert, np.arange(mesh.n_vertices), side="right")
    bases = []
    for v in range(mesh.n_vertices):
        th = ang[starts[v]:ends[v]]
        phi, rad = _star(th, rho_r, d_r, rho_t, d_t, v)
        pts = (mesh.vertices[v] + rad[:, None] * (np.cos(phi)[:, None] * e1[v]
                                                  + np.sin(phi)[:, None] * e2[v]))
        bases.append(pts)
    offset = sizes.side * sizes.height * mesh.gauss
    return NodeSet(base=bases, offset=offset, valence=ends - starts)


def _star(th: np.ndarray, rho_r: float, d_r: float, rho_t: float, d_t: float,
          v: int) -> tuple[np.ndarray, np.ndarray]:
    """Polar vertices (angle, radius), increasing in angle, of one node's star cross-section."""
    phi: list[float] = []
    rad: list[float] = []
    k = len(th)
    for i in range(k):
        t0 = th[i]
        phi += [t0 - d_r, t0 - d_t, t0 + d_t, t0 + d_r]
        rad += [rho_r, rho_t, rho_t, rho_r]
        nxt = th[(i + 1) % k] + (2 * math.pi if i == k - 1 else 0.0)
        gap = nxt - t0
        if k > 1 and gap <= 2 * d_r * 1.05:
            raise SCMCError(f"node {v}: fins collide (beams {math.degrees(gap):.1f}° apart)")
        lo, hi = t0 + d_r, nxt - d_r
        m = int(math.ceil((hi - lo) / (math.pi / 2))) - 1
        for j in range(1, m + 1):
            phi.append(lo + (hi - lo) * j / (m + 1))
            rad.append(rho_r)
    return np.array(phi), np.array(rad)


def vertex_solid_points(beams: BeamSet, nodes: NodeSet, mesh: SCMCMesh) -> list[np.ndarray]:
    """All prism corners attached to each vertex: its node and every incident beam."""
    vert, edge, _ = incident(mesh)
    corners = np.concatenate([beams.base, beams.base + beams.offset[:, None, :]], axis=1)
    out = []
    starts = np.searchsorted(vert, np.arange(mesh.n_vertices))
    ends = np.searchsorted(vert, np.arange(mesh.n_vertices), side="right")
    for v in range(mesh.n_vertices):
        nb = nodes.base[v]
        pts = [nb, nb + nodes.offset[v]] + [corners[e] for e in edge[starts[v]:ends[v]]]
        out.append(np.concatenate(pts, axis=0))
    return out
