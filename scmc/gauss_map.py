"""The smooth Gauss map on the net: boundary angles Φ and the Newton start (Sec. 4.1–4.2)."""

from __future__ import annotations

import numpy as np

from .mesh import QuadMesh


def arc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Great-circle distance between unit vectors (rows), accurate for small arcs."""
    return 2.0 * np.arctan2(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1))


def boundary_angles(mesh: QuadMesh, normals: np.ndarray) -> np.ndarray:
    """Φ_v: angle at n(v) between the geodesics to its two boundary neighbours.

    Measured counter-clockwise through the interior (from the boundary side leaving v to the
    one entering it); NaN at interior vertices.
    """
    phi = np.full(mesh.n_vertices, np.nan)
    first = np.nonzero(mesh.twin == -1)[0]            # boundary side leaving v
    v = mesh.he_origin[first]
    a = mesh.he_target[first]
    last = np.nonzero(mesh.twin[mesh.corner_prev] == -1)[0]  # boundary side entering v
    vb = mesh.he_origin[last]
    b_of = np.empty(mesh.n_vertices, np.int64)
    b_of[vb] = mesh.he_origin[mesh.corner_prev[last]]
    b = b_of[v]
    n = normals[v]
    ta = normals[a] - np.sum(normals[a] * n, axis=1)[:, None] * n
    tb = normals[b] - np.sum(normals[b] * n, axis=1)[:, None] * n
    ang = np.arctan2(np.sum(np.cross(ta, tb) * n, axis=1), np.sum(ta * tb, axis=1))
    phi[v] = np.mod(ang, 2 * np.pi)
    return phi


def initial_radii(mesh: QuadMesh, normals: np.ndarray) -> np.ndarray:
    """Small radii (vertices then faces) from the smooth Gauss image: r ≈ half the arc of n
    along family-2 edges, averaged over the edges at a vertex or on a face (``docs/method.md``,
    "Boundary angles and the Newton start")."""
    half = 0.5 * arc(normals[mesh.edges[:, 0]], normals[mesh.edges[:, 1]])
    fam2 = mesh.family == 2
    e2 = mesh.edges[fam2]
    V = mesh.n_vertices
    sum_v = np.bincount(e2.ravel(), np.repeat(half[fam2], 2), minlength=V)
    cnt_v = np.bincount(e2.ravel(), minlength=V)
    side = mesh.corner_edge.reshape(-1, 4)
    side_fam2 = (mesh.family[side] == 2)
    r_face = np.sum(half[side] * side_fam2, axis=1) / np.maximum(side_fam2.sum(axis=1), 1)
    r_vert = sum_v / np.maximum(cnt_v, 1)
    return np.concatenate([r_vert, r_face])
