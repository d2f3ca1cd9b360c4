"""Irregular triangulations of surfaces with known curvature lines, for tests and benchmarks.

Points are jittered in a parameter rectangle (boundary points slide only along their side, so
the rectangle's sides stay curvature lines when the parameters are curvature-line coordinates),
Delaunay-triangulated in the plane, and mapped through the surface.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import Delaunay

from ..surfaces.unduloid import Unduloid


def jittered_rectangle(lo: tuple[float, float], hi: tuple[float, float], n_triangles: int,
                       jitter: float = 0.35, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(P (n, 2), triangles (m, 3)) CCW: about ``n_triangles`` Delaunay triangles of jittered
    grid points in the rectangle [lo, hi]; ``jitter`` is a fraction of the grid spacing."""
    rng = np.random.default_rng(seed)
    w, h = hi[0] - lo[0], hi[1] - lo[1]
    n = max(int(np.sqrt(n_triangles / 2.0 * w / h)), 2)
    m = max(int(round(n * h / w)), 2)
    s, t = np.meshgrid(np.linspace(0.0, 1.0, n + 1), np.linspace(0.0, 1.0, m + 1), indexing="ij")
    ds, dt = 1.0 / n, 1.0 / m
    js = rng.uniform(-jitter, jitter, s.shape) * ds
    jt = rng.uniform(-jitter, jitter, t.shape) * dt
    edge_s = (s == 0) | (s == 1)
    edge_t = (t == 0) | (t == 1)
    js[edge_s] = 0.0                       # stay on the side
    jt[edge_t] = 0.0
    s, t = s + js, t + jt
    P = np.stack([lo[0] + w * s.ravel(), lo[1] + h * t.ravel()], axis=1)
    tri = Delaunay(P).simplices
    a, b, c = P[tri[:, 0]], P[tri[:, 1]], P[tri[:, 2]]
    cross = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    tri = np.where((cross < 0)[:, None], tri[:, ::-1], tri)
    return P, tri.astype(np.int64)


def unduloid_triangulation(neck: float, u: tuple[float, float], v: tuple[float, float],
                           n_triangles: int, jitter: float = 0.35, seed: int = 0
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices, triangles, (u, v) per vertex) of an irregular triangulation of the unduloid
    patch u ∈ [u0, u1] (along the axis), v ∈ [v0, v1] (angle), H = 1; the sides are curvature
    lines. Triangles are CCW around the outward normal."""
    P, tri = jittered_rectangle((u[0], v[0]), (u[1], v[1]), n_triangles, jitter, seed)
    surf = Unduloid(neck)
    X = surf.point(P[:, 0], P[:, 1])
    # orientation: (∂u, ∂v) against the outward normal
    n = surf.normal(P[:, 0], P[:, 1])
    a, b, c = X[tri[:, 0]], X[tri[:, 1]], X[tri[:, 2]]
    if np.mean(np.einsum("ij,ij->i", np.cross(b - a, c - a), n[tri[:, 0]])) < 0:
        tri = tri[:, ::-1].copy()
    return X, tri, P
