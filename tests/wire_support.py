"""Wires drawn on a real S-CMC for the fabrication tests, and an independent clipping of a
mesh by the vertical walls of one convex wire (half-planes in plan), built here from first
principles: Sutherland-Hodgman for the faces, Liang-Barsky for the edges, the wire's crossings
with the edges' plans for the edge beam."""

from __future__ import annotations

import numpy as np

from scmc.clipping import (Clipping, ClippedPanel, EdgeBeam, Wire, WireSet, plan_faces, plane_gap,
                           sample_polyline, wire_gaps)


def lifted(vertices: np.ndarray, faces: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Plan points (N, 2) lifted onto the plane of the face over each (z from plane_gap)."""
    P = np.column_stack([xy, np.zeros(len(xy))])
    f = plan_faces(vertices, faces, P)
    assert (f >= 0).all(), "a wire point lies outside the S-CMC's plan"
    P[:, 2] = -plane_gap(vertices, faces[f], P)
    return P


def square_wires(vertices: np.ndarray, faces: np.ndarray, half: float, spacing: float) -> WireSet:
    """A closed anticlockwise square wire of half-side ``half`` about the origin, sampled at most
    ``spacing`` apart and lying on the S-CMC's faces; its outline is the same polyline."""
    corners = half * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    xy = sample_polyline(np.column_stack([corners, np.zeros(4)]), True, spacing)[:, :2]
    P = lifted(vertices, faces, xy)
    return WireSet(wires=(Wire(points=P, closed=True, name="square"),), outline=P)


def _inside(xy: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """(N, K) signed distances of plan points to the K sides of the anticlockwise convex polygon
    ``poly`` (K, 2): all >= 0 inside."""
    a, b = poly, np.roll(poly, -1, axis=0)
    d = b - a
    n = np.stack([-d[:, 1], d[:, 0]], 1) / np.linalg.norm(d, axis=1)[:, None]
    return np.einsum("nkj,kj->nk", xy[:, None, :] - a[None], n)


def clip_polygon(P: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Sutherland-Hodgman: the 3D polygon P (k, 3) cut by the vertical walls of ``poly``."""
    for k in range(len(poly)):
        if len(P) == 0:
            break
        s = _inside(P[:, :2], poly)[:, k]
        out = []
        for i in range(len(P)):
            j = (i + 1) % len(P)
            if s[i] >= 0:
                out.append(P[i])
            if (s[i] >= 0) != (s[j] >= 0):
                t = s[i] / (s[i] - s[j])
                out.append(P[i] + t * (P[j] - P[i]))
        P = np.array(out).reshape(-1, 3)
    return P


def clip_segment(a: np.ndarray, b: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Liang-Barsky: the part (2, 3) of segment a-b inside the walls, NaN when none."""
    sa, sb = _inside(np.stack([a[:2], b[:2]]), poly)
    lo, hi = 0.0, 1.0
    for u, v in zip(sa, sb):
        if u < 0 and v < 0:
            return np.full((2, 3), np.nan)
        if (u < 0) != (v < 0):
            t = u / (u - v)
            lo, hi = (max(lo, t), hi) if u < 0 else (lo, min(hi, t))
    if hi <= lo:
        return np.full((2, 3), np.nan)
    return np.stack([a + lo * (b - a), a + hi * (b - a)])


def edge_beam(vertices: np.ndarray, faces: np.ndarray, edges: np.ndarray, poly: np.ndarray
              ) -> EdgeBeam:
    """The closed wire ``poly`` as an edge beam: its corners lifted onto their faces and its
    crossings with every mesh edge's plan (points on the 3D edge, so in both faces' planes),
    in order along the wire, each segment with the face over its midpoint."""
    X = np.asarray(vertices, float)
    pts, ts = [], []
    for k in range(len(poly)):
        p, q = poly[k], poly[(k + 1) % len(poly)]
        A, B = X[edges[:, 0]], X[edges[:, 1]]
        d, e = q - p, B[:, :2] - A[:, :2]
        den = d[0] * e[:, 1] - d[1] * e[:, 0]
        ok = np.abs(den) > 1e-15
        r = A[:, :2] - p
        t = np.where(ok, (r[:, 0] * e[:, 1] - r[:, 1] * e[:, 0]) / np.where(ok, den, 1), -1)
        s = np.where(ok, (r[:, 0] * d[1] - r[:, 1] * d[0]) / np.where(ok, den, 1), -1)
        hit = ok & (t >= 0) & (t < 1) & (s >= 0) & (s <= 1)
        corner = lifted(X, faces, p[None])[0]
        pts += [corner] + list(A[hit] + s[hit, None] * (B[hit] - A[hit]))
        ts += [k] + list(k + t[hit])
    order = np.argsort(ts, kind="stable")
    P = np.array(pts)[order]
    P = np.vstack([P, P[:1]])
    mid = 0.5 * (P[1:] + P[:-1])
    f = plan_faces(X, faces, mid)
    return EdgeBeam(wire=0, points=P, faces=f)


def convex_clipping(vertices: np.ndarray, faces: np.ndarray, edges: np.ndarray, wires: WireSet,
                    poly: np.ndarray) -> Clipping:
    """The clipping of the mesh by the vertical walls over the convex anticlockwise plan
    polygon ``poly`` (K, 2) of the single closed wire of ``wires``."""
    X = np.asarray(vertices, float)
    panels = []
    for f, quad in enumerate(faces):
        P = clip_polygon(X[quad], poly)
        if len(P) >= 3:
            same = len(P) == 4 and np.allclose(P, X[quad], rtol=0, atol=0)
            panels.append(ClippedPanel(face=f, polygon=P, clipped=not same))
    node_inside = (_inside(X[:, :2], poly) >= 0).all(axis=1)
    parts = np.stack([clip_segment(X[a], X[b], poly) for a, b in edges])
    spacing = 0.01 * float(np.ptp(X[:, 0]))
    distance = []
    for S, fs, gap in wire_gaps(X, faces, wires, spacing):
        g = np.abs(gap[np.isfinite(gap)])
        distance.append({"max": float(g.max()), "rms": float(np.sqrt(np.mean(g ** 2)))})
    return Clipping(panels=panels, node_inside=node_inside, edge_parts=parts,
                    edge_beams=[edge_beam(X, faces, edges, poly)], wire_distance=distance)
