"""Distance from points to a triangulated surface (exact point–triangle distances over the
triangles whose centroids are nearest; the mesh is fine next to the points it is asked about)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .trisurface import TriSurface


def point_triangle_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray
                            ) -> tuple[np.ndarray, np.ndarray]:
    """(distance, closest point) from points p to triangles (a, b, c), all (..., 3)
    (Ericson, Real-Time Collision Detection, 5.1.5: Voronoi regions of the triangle)."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = np.sum(ab * ap, -1), np.sum(ac * ap, -1)
    bp = p - b
    d3, d4 = np.sum(ab * bp, -1), np.sum(ac * bp, -1)
    cp = p - c
    d5, d6 = np.sum(ab * cp, -1), np.sum(ac * cp, -1)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = 1.0 / (va + vb + vc)
        v_in, w_in = vb * denom, vc * denom
        out = a + ab * v_in[..., None] + ac * w_in[..., None]
        # edges
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    cand = [
        ((d1 <= 0) & (d2 <= 0), a),
        ((d3 >= 0) & (d4 <= d3), b),
        ((d6 >= 0) & (d5 <= d6), c),
        ((vc <= 0) & (d1 >= 0) & (d3 <= 0), a + ab * t_ab[..., None]),
        ((vb <= 0) & (d2 >= 0) & (d6 <= 0), a + ac * t_ac[..., None]),
        ((va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0), b + (c - b) * t_bc[..., None]),
    ]
    done = np.zeros(d1.shape, bool)
    for mask, q in cand:
        use = mask & ~done
        out = np.where(use[..., None], np.broadcast_to(q, out.shape), out)
        done |= use
    return np.linalg.norm(p - out, axis=-1), out


def distance_to_surface(surf: TriSurface, points: np.ndarray, k: int = 12
                        ) -> tuple[np.ndarray, np.ndarray]:
    """(distance, closest point) from points (n, 3) to the surface."""
    X, F = surf.vertices, surf.faces
    cen = X[F].mean(axis=1)
    k = min(k, len(F))
    _, idx = cKDTree(cen).query(points, k=k)
    idx = idx.reshape(len(points), k)
    tri = X[F[idx]]                                    # (n, k, 3, 3)
    d, foot = point_triangle_distance(points[:, None, :], tri[:, :, 0], tri[:, :, 1], tri[:, :, 2])
    best = np.argmin(d, axis=1)
    r = np.arange(len(points))
    return d[r, best], foot[r, best]


def similarity_fit(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(s, rotation, translation) minimising Σ |s·rot·src + tr − dst|² (Umeyama 1991)."""
    mu_s, mu_d = src.mean(0), dst.mean(0)
    a, b = src - mu_s, dst - mu_d
    U, S, Vt = np.linalg.svd(b.T @ a)
    d = np.sign(np.linalg.det(U @ Vt))
    D = np.diag([1.0, 1.0, d])
    rot = U @ D @ Vt
    s = float(np.trace(np.diag(S) @ D) / np.sum(a * a))
    return s, rot, mu_d - s * rot @ mu_s
