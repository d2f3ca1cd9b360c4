"""The S-CMC seen in plan (along the vertical walls of its wires): the face over a point, a
point's vertical gap to a face's plane, the distance beside the faces, samples of a polyline."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def plan_faces(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) the face whose plan (projection along z) contains each point's plan, −1 where none
    does. Faces are convex quads (the S-CMC's); of several faces over one point (a film steeper
    than vertical somewhere), the one whose plane is nearest the point."""
    X = np.asarray(vertices, float)
    P = np.asarray(points, float)
    Q = X[faces][:, :, :2]                                          # (F, 4, 2)
    centre = Q.mean(axis=1)
    reach = np.linalg.norm(Q - centre[:, None], axis=2).max(axis=1)
    tree = cKDTree(centre)
    k = min(len(faces), 12)
    _, cand = tree.query(P[:, :2], k=k)
    cand = cand.reshape(len(P), k)
    out = np.full(len(P), -1, np.int64)
    best = np.full(len(P), np.inf)
    for j in range(k):
        f = cand[:, j]
        q = Q[f]                                                    # (N, 4, 2)
        e = np.roll(q, -1, axis=1) - q
        r = P[:, None, :2] - q
        cross = e[..., 0] * r[..., 1] - e[..., 1] * r[..., 0]       # (N, 4)
        scale = np.linalg.norm(e, axis=2).max(axis=1) * reach[f]
        tol = 1e-12 * scale
        inside = (cross >= -tol[:, None]).all(axis=1) | (cross <= tol[:, None]).all(axis=1)
        # the gap only where the candidate lies over the point (about one in k): row by row
        # the same arithmetic as over all points, so the same faces
        at = np.flatnonzero(inside)
        gap = np.abs(plane_gap(X, faces[f[at]], P[at]))
        nearer = gap < best[at]
        take = at[nearer]
        out[take], best[take] = f[take], gap[nearer]
    return out


def plan_distance(X: np.ndarray, quads: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) the distance in plan of each point to the nearest side of the faces near it."""
    if not len(points):
        return np.zeros(0)
    Q = np.asarray(X, float)[quads][:, :, :2]
    k = min(len(quads), 8)
    _, cand = cKDTree(Q.mean(axis=1)).query(np.asarray(points)[:, :2], k=k)
    a = Q[cand.reshape(len(points), k)]                          # (N, k, 4, 2)
    b = np.roll(a, -1, axis=2)
    p = np.asarray(points)[:, None, None, :2]
    t = np.clip(np.sum((p - a) * (b - a), axis=3) / np.maximum(np.sum((b - a) ** 2, axis=3), 1e-300), 0, 1)
    d = np.linalg.norm(a + t[..., None] * (b - a) - p, axis=3)
    return d.reshape(len(points), -1).min(axis=1)


def plane_gap(vertices: np.ndarray, quads: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) the vertical signed distance of each point above the plane of its quad (N, 4):
    z − z_plane(x, y), the plane through the quad's centroid with its mean normal."""
    X = np.asarray(vertices, float)[quads]
    c = X.mean(axis=1)
    n = np.cross(X[:, 2] - X[:, 0], X[:, 3] - X[:, 1])
    d = np.asarray(points, float) - c
    nz = np.where(np.abs(n[:, 2]) > 1e-300, n[:, 2], 1e-300)
    return d[:, 2] + (n[:, 0] * d[:, 0] + n[:, 1] * d[:, 1]) / nz


def sample_polyline(points: np.ndarray, closed: bool, spacing: float) -> np.ndarray:
    """(N, 3) the polyline's vertices and points between them at most ``spacing`` apart."""
    P = np.asarray(points, float)
    if closed:
        P = np.vstack([P, P[:1]])
    out = []
    for a, b in zip(P[:-1], P[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing)))
        out.append(a + np.linspace(0.0, 1.0, n, endpoint=False)[:, None] * (b - a))
    if not closed:
        out.append(P[-1:])
    return np.vstack(out)
