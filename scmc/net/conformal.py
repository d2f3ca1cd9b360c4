"""Conformal parameters of a triangulated disc and the local edits that put a point on a vertex.

- :func:`conformal_map`: the least-squares conformal map (LSCM, Lévy, Petitjean, Ray,
  Maillot 2002) of a disc-like surface, z per vertex;
- :func:`dz_dzeta`: the derivative of z in each face's own frame, which turns a per-face
  Hopf field into Q(z) (conj(q) dζ² = Q dz²);
- :func:`insert_vertex`, :func:`refine_fan`: a point (an umbilic) made a vertex with a fan of
  small angles around it, the mesh kept Delaunay;
- :func:`sub_surface`, :func:`sub_curvature`: a face subset as a surface of its own.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import SCMCError
from .curvature import Curvature
from .trisurface import TriSurface


def insert_vertex(X: np.ndarray, F: np.ndarray, f: int, p: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, int]:
    """Split triangle f at p (1 → 3) and restore the local Delaunay property by edge flips
    (Lawson), so that the new vertex has no obtuse-angled fan: the chart w ~ z^{(m+2)/2}
    multiplies the angles at a cone vertex by (m + 2)/2, and each must stay below π."""
    v = len(X)
    X = np.vstack([X, p])
    a, b, c = F[f]
    F = np.vstack([np.delete(F, f, axis=0), [[a, b, v], [b, c, v], [c, a, v]]])
    he = {}
    for i, tri in enumerate(F.tolist()):
        for k in range(3):
            he[(tri[k], tri[(k + 1) % 3])] = i
    stack = [(a, b), (b, c), (c, a)]
    while stack:
        x, y = stack.pop()
        i = he.get((x, y))
        j = he.get((y, x))
        if i is None or j is None:
            continue
        d = [u for u in F[j].tolist() if u not in (x, y)][0]

        def angle(o, p1, p2):
            u, w = X[p1] - X[o], X[p2] - X[o]
            return np.arctan2(np.linalg.norm(np.cross(u, w)), u @ w)

        if angle(v, x, y) + angle(d, y, x) <= np.pi + 1e-12:
            continue
        for tri in (F[i].tolist(), F[j].tolist()):
            for k in range(3):
                he.pop((tri[k], tri[(k + 1) % 3]), None)
        F[i] = [x, d, v]
        F[j] = [d, y, v]
        for ii in (i, j):
            tri = F[ii].tolist()
            for k in range(3):
                he[(tri[k], tri[(k + 1) % 3])] = ii
        stack += [(x, d), (d, y)]
    return X, F, v


def refine_fan(X: np.ndarray, F: np.ndarray, v: int, max_angle: float
               ) -> tuple[np.ndarray, np.ndarray]:
    """Split the edges opposite vertex v (at the foot of the angle bisector; the triangle
    beyond is split too) until every angle of v's fan is below ``max_angle``. The surface is
    unchanged (new vertices lie on its edges)."""
    X, F = X.copy(), F.copy()
    for _ in range(64):
        fan = np.nonzero((F == v).any(axis=1))[0]
        worst, f_worst = 0.0, -1
        for f in fan:
            t = F[f].tolist()
            k = t.index(v)
            a, b = X[t[(k + 1) % 3]] - X[v], X[t[(k + 2) % 3]] - X[v]
            ang = float(np.arctan2(np.linalg.norm(np.cross(a, b)), a @ b))
            if ang > worst:
                worst, f_worst = ang, int(f)
        if worst < max_angle:
            return X, F
        t = F[f_worst].tolist()
        k = t.index(v)
        x, y = t[(k + 1) % 3], t[(k + 2) % 3]
        lx, ly = np.linalg.norm(X[x] - X[v]), np.linalg.norm(X[y] - X[v])
        p = len(X)
        X = np.vstack([X, X[x] + lx / (lx + ly) * (X[y] - X[x])])   # bisector foot
        other = np.nonzero(((F == y) | (F == x)).sum(axis=1) == 2)[0]
        other = [g for g in other if g != f_worst and v not in F[g]]
        new = [[v, x, p], [v, p, y]]
        drop = [f_worst]
        for g in other:                                # (y, x, d) CCW beyond the edge
            tg = F[g].tolist()
            j = tg.index(y)
            d = tg[(j + 2) % 3]
            new += [[y, p, d], [p, x, d]]
            drop.append(int(g))
        F = np.vstack([np.delete(F, drop, axis=0), np.array(new)])
    raise SCMCError("cannot refine the triangles around the symmetry centre")


def conformal_map(surf: TriSurface) -> np.ndarray:
    """(V,) complex z of a discrete conformal map (LSCM) of a disc-like surface: minimises
    Σ_f A_f |∂z/∂ζ̄|² with the two boundary vertices farthest apart pinned to ±1."""
    Gx, Gy = _face_frame_derivatives(surf)
    X = surf.vertices
    w = sp.diags(np.sqrt(surf.face_areas))
    M = (w @ (Gx + 1j * Gy)).tocsc()                      # 2 ∂/∂ζ̄, per face
    bd = np.unique(surf.boundary_edges)
    Xb = X[bd]
    i = _farthest(Xb, np.linalg.norm(Xb - Xb.mean(0), axis=1))
    j = _farthest(Xb, np.linalg.norm(Xb - Xb[i], axis=1))
    pins = np.array([bd[i], bd[j]])
    vals = np.array([-1.0 + 0j, 1.0 + 0j])
    free = np.setdiff1d(np.arange(surf.n_vertices), pins)
    Mf, Mp = M[:, free], M[:, pins]
    A = (Mf.conj().T @ Mf).tocsc()
    rhs = -(Mf.conj().T @ (Mp @ vals))
    z = np.zeros(surf.n_vertices, complex)
    z[pins] = vals
    z[free] = spla.splu(A).solve(rhs)
    return z


def _farthest(P: np.ndarray, d: np.ndarray) -> int:
    """The index of the largest ``d``; of points within 1e-9 of the span of it (a symmetric
    boundary's corners, equal but for rounding), the least in (x, y, z), so that the pins do
    not depend on how the input numbers its vertices."""
    near = np.nonzero(d >= d.max() - 1e-9 * np.ptp(P, axis=0).max())[0]
    return int(near[np.lexsort(P[near].T[::-1])[0]])


def _face_frame_derivatives(surf: TriSurface) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """(F, V) derivatives ∂/∂x, ∂/∂y in each face's frame (b1 along its first edge, b2 = n × b1)."""
    G = surf.gradient_operator()
    X = surf.vertices
    b1 = X[surf.faces[:, 1]] - X[surf.faces[:, 0]]
    b1 /= np.linalg.norm(b1, axis=1)[:, None]
    b2 = np.cross(surf.face_normals, b1)
    return _project(G, b1, surf.n_faces), _project(G, b2, surf.n_faces)


def _project(G: sp.csr_matrix, d: np.ndarray, F: int) -> sp.csr_matrix:
    """(F, V) directional derivative along the per-face unit vector d of the (3F, V) gradient."""
    P = sp.csr_matrix((d.ravel(), (np.repeat(np.arange(F), 3), np.arange(3 * F))), shape=(F, 3 * F))
    return (P @ G).tocsr()


def dz_dzeta(surf: TriSurface, z: np.ndarray) -> np.ndarray:
    """(F,) complex ∂z/∂ζ per face, ζ = x + iy in the face frame (b1 along the first edge)."""
    Gx, Gy = _face_frame_derivatives(surf)
    return 0.5 * (Gx @ z - 1j * (Gy @ z))


def sub_surface(surf: TriSurface, faces: np.ndarray) -> tuple[TriSurface, np.ndarray]:
    """The surface made of the given faces (their vertices renumbered) and the old index of
    each new vertex."""
    from .trisurface import validate_surface

    used = np.unique(surf.faces[faces])
    remap = np.full(surf.n_vertices, -1, np.int64)
    remap[used] = np.arange(len(used))
    sub = TriSurface(surf.vertices[used], remap[surf.faces[faces]], units=surf.units,
                     source=surf.source)
    validate_surface(sub)
    return sub, used


def sub_curvature(curv: Curvature, vertices: np.ndarray, faces: np.ndarray) -> Curvature:
    return Curvature(normals=curv.normals[vertices], shape=curv.shape[vertices],
                     H_vertex=curv.H_vertex[vertices], face_frame=curv.face_frame[faces],
                     hopf=curv.hopf[faces], H_face=curv.H_face[faces], flipped=curv.flipped)
