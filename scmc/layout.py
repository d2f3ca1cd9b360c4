"""Layout of the ODCP on S² by frame propagation (Sec. 4.2), aligned to the smooth normals.

Each centre (vertex pair or face pair) carries a position P on S² and a unit tangent e: the
direction at local angle α is cos α e + sin α (P × e). Around a centre the right triangles of
its incidences follow each other counter-clockwise, so the local angle of each neighbour is a
running sum of exact triangle angles. A neighbour is placed by walking the geodesic of exact
length d (cos d = cos R_v cos r_f) and its frame is the *parallel transport* of the parent's
— never re-derived from placed points, which amplifies round-off (``docs/method.md``,
"Layout on the sphere").
The remaining incidences, not used by the breadth-first tree, give the closure mismatch.

Through folds (Sec. 6) the triangle angles are signed by the curvature sign of the pair whose
small circle is a leg (:mod:`scmc.odcp`), so the fans around reversed centres turn clockwise
and the same running sums place the folded pattern.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .mesh import QuadMesh
from .odcp import Packing, theta


@dataclass(frozen=True)
class SphereLayout:
    """The circle centres of a packing placed on S² (vertices, faces), and how well the
    placement closes: the ODCP *layout* of the paper (Sec. 4.2)."""

    vertex_centres: np.ndarray
    face_centres: np.ndarray
    closure: float          # max position mismatch over incidences not in the tree
    frame_closure: float    # max frame mismatch over the same incidences
    alignment_rms: float    # rms |P_v − n_v| after the rotation to the smooth normals
    # Folded packings only: per edge, the unit tangent e of G at the touching point of the
    # small vertex circles (family 2; NaN on family 1), oriented so that G_b − G_a =
    # (s_a + s_b) e with s = σ t tan r. Across a type-A edge s_a + s_b → 0 and the
    # difference of the two apexes loses its direction; this one does not.
    edge_tangents: np.ndarray | None = None


def corner_angles(mesh: QuadMesh, packing: Packing) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per corner: local angle of the face at its vertex, of the vertex at its face, and the
    centre distance d(v, f)."""
    alpha, beta, dist, _ = _corner_angles(mesh, packing)
    return alpha, beta, dist


def _corner_angles(mesh: QuadMesh, packing: Packing) -> tuple[np.ndarray, ...]:
    """:func:`corner_angles` and the signed angle at each vertex from the ray to the touching
    point on its leaving side to the face centre."""
    cv = mesh.he_origin
    cf = np.arange(mesh.n_corners) // 4
    rv, Rv = packing.r_vertex[cv], packing.R_vertex[cv]
    rf, Rf = packing.r_face[cf], packing.R_face[cf]
    fam1_next = mesh.corner_family_next == 1
    # The four right-triangle angles of each incidence, once (long-double trig is the cost).
    A, B = theta(Rv, rf), theta(rv, Rf)      # at the vertex, beside its family-1 / 2 side
    C, D = theta(rf, Rv), theta(Rf, rv)      # at the face, beside the family-1 / 2 side
    if packing.folded:  # family-1 triangles oriented by σ_f, family-2 ones by σ_v (Sec. 6)
        sv, sf = packing.signs()
        sv, sf = sv[cv].astype(rv.dtype), sf[cf].astype(rv.dtype)
        A, C, B, D = sf * A, sf * C, sv * B, sv * D
    # Vertex side: from the ray to the touching point on the leaving side, to P_f, to the
    # touching point on the entering side.
    th_v_next = np.where(fam1_next, A, B)
    th_v_prev = np.where(fam1_next, B, A)
    indptr, star = mesh.vertex_star
    wedge = (th_v_next + th_v_prev)[star]
    cum = np.cumsum(wedge)
    start = np.repeat(cum[indptr[:-1]] - wedge[indptr[:-1]], np.diff(indptr))
    alpha = np.empty(mesh.n_corners, dtype=wedge.dtype)    # keep extended precision
    alpha[star] = cum - wedge - start + th_v_next[star]
    # Face side: around the face from P_{f0}, ray to the touching point of side (f0, f1) then
    # P_{f1}, …; the triangle beside side k at vertex f[k] then at vertex f[k+1].
    th_f_next = np.where(fam1_next, C, D)                                  # side leaving f[k]
    th_f_prev = np.where(fam1_next[mesh.corner_prev], C, D)                # side entering f[k]
    step = (th_f_next.reshape(-1, 4) + th_f_prev[mesh.corner_next].reshape(-1, 4))
    beta = np.concatenate([np.zeros((mesh.n_faces, 1)), np.cumsum(step[:, :3], axis=1)], axis=1).ravel()
    # cos d = cos R_v cos r_f, in the half-angle form that stays accurate for small arcs:
    # sin²(d/2) = sin²(R_v/2) + cos R_v sin²(r_f/2).
    dist = 2.0 * np.arcsin(np.sqrt(np.sin(Rv / 2) ** 2 + np.cos(Rv) * np.sin(rf / 2) ** 2))
    return alpha, beta, dist, th_v_next


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a × b of (n, 3) arrays with np.cross's products and differences term for term
    (the same bits in every dtype), without its axis handling: on the few rows of one tree
    level that handling, not the arithmetic, was most of the layout's time."""
    out = np.empty((len(a), 3), dtype=np.promote_types(a.dtype, b.dtype))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _trig(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cos, sin) of ``angles`` as columns (N, 1), to scale rows of (N, 3)."""
    return np.cos(angles)[:, None], np.sin(angles)[:, None]


def _transfer(P: np.ndarray, e: np.ndarray, a_out: np.ndarray, d: np.ndarray,
              a_back: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Walk from (P, e) along local angle a_out for arc d; return the child position and the
    frame in which the way back has local angle a_back (parallel transport, exact)."""
    return _walk(P, e, _trig(a_out), _trig(d), _trig(a_back))


def _walk(P: np.ndarray, e: np.ndarray, out: tuple[np.ndarray, np.ndarray],
          d: tuple[np.ndarray, np.ndarray],
          back_angle: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_transfer` from the (cos, sin) columns of its three angles."""
    b = _cross(P, e)
    u = out[0] * e + out[1] * b
    cd, sd = d
    Q = cd * P + sd * u
    back = sd * P - cd * u                 # −(transported u)
    nb = _cross(Q, back)
    eq = back_angle[0] * back - back_angle[1] * nb
    return Q, eq


def layout_on_sphere(mesh: QuadMesh, packing: Packing, normals: np.ndarray | None,
                     root: int | None = None) -> SphereLayout:
    """Place every circle centre on S² and rotate the pattern onto the smooth normals.

    Without ``normals`` the pattern is left in its canonical position: the ``root`` vertex
    at (0, 0, 1) and the ray to the touching point on the side leaving its first star corner
    (a boundary side for a boundary vertex) along +x.
    """
    if root is None and normals is None:
        raise ValueError("layout_on_sphere needs normals or a root vertex")
    V, F = mesh.n_vertices, mesh.n_faces
    alpha, beta, dist, th_next = _corner_angles(mesh, packing)
    cv = mesh.he_origin
    cf = np.arange(mesh.n_corners) // 4 + V
    n = V + F
    tree = mesh.incidence_tree(root if root is not None else
                               int(np.argmin(np.linalg.norm(normals - normals.mean(axis=0), axis=1))))
    P = np.zeros((n, 3), dtype=dist.dtype)
    E = np.zeros((n, 3), dtype=dist.dtype)
    P[tree.root] = [0.0, 0.0, 1.0]
    E[tree.root] = [1.0, 0.0, 0.0]
    # The angles of every tree link, their cosines and sines at once: a level is a few rows,
    # on which the calls, not the arithmetic, were the cost (cos and sin are computed value by
    # value, so the same bits as level by level).
    from_vertex = tree.parent < V
    a_out = _trig(np.where(from_vertex, alpha[tree.link], beta[tree.link]))
    a_back = _trig(np.where(from_vertex, beta[tree.link], alpha[tree.link]))
    d = _trig(dist[tree.link])
    for lo, hi in zip(tree.bounds[:-1].tolist(), tree.bounds[1:].tolist()):
        ch, pa, at = tree.child[lo:hi], tree.parent[lo:hi], slice(lo, hi)
        P[ch], E[ch] = _walk(P[pa], E[pa], (a_out[0][at], a_out[1][at]), (d[0][at], d[1][at]),
                             (a_back[0][at], a_back[1][at]))
    # Closure: predict every face centre from each of its vertices.
    Qp, Qe = _transfer(P[cv], E[cv], alpha, dist, beta)
    closure = float(np.max(np.linalg.norm(Qp - P[cf], axis=1)))
    frame_closure = float(np.max(np.linalg.norm(Qe - E[cf], axis=1)))
    rms = 0.0
    if normals is not None:
        rot = _proper_rotation(P[:V], normals)
        P = P @ rot.T
        E = E @ rot.T
        rms = float(np.sqrt(np.mean(np.sum((P[:V] - normals) ** 2, axis=1))))
    tangents = _edge_tangents(mesh, packing, P[:V], E[:V], alpha - th_next) if packing.folded else None
    return SphereLayout(vertex_centres=P[:V], face_centres=P[V:], closure=closure,
                  frame_closure=frame_closure, alignment_rms=rms, edge_tangents=tangents)


def _edge_tangents(mesh: QuadMesh, packing: Packing, P: np.ndarray, E: np.ndarray,
                   leaving: np.ndarray) -> np.ndarray:
    """G's family-2 edge directions from the touching points (see :class:`SphereLayout`).

    From P_v the touching point T lies at arc r_v along the unit tangent d (local angle
    ``leaving`` of a corner whose leaving side is that edge); the G edge is tangent to tS²
    at tT, along the transported d: e = σ_v (cos r_v d − sin r_v P_v), for the edge run from v.
    """
    c = np.nonzero(mesh.corner_family_next == 2)[0]
    v = mesh.he_origin[c]
    a = leaving[c]
    d = np.cos(a)[:, None] * E[v] + np.sin(a)[:, None] * np.cross(P[v], E[v])
    r = packing.r_vertex[v]
    sv, _ = packing.signs()
    e = sv[v].astype(r.dtype)[:, None] * (np.cos(r)[:, None] * d - np.sin(r)[:, None] * P[v])
    edge = mesh.corner_edge[c]
    out = np.full((mesh.n_edges, 3), np.nan, dtype=e.dtype)
    out[edge] = np.where((mesh.edges[edge, 0] == v)[:, None], e, -e)
    return out


def _proper_rotation(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Kabsch: the rotation (det +1) minimising Σ |rot·src − dst|² about the origin.

    Found in float64, then rebuilt from its unit quaternion in the dtype of ``src`` so that
    it is orthogonal to that precision (it must not distort the extended-precision layout).
    """
    H = src.astype(np.float64).T @ dst
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.T @ U.T))
    rot = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    w = np.sqrt(max(1.0 + np.trace(rot), 1e-300)) / 2
    if w > 0.1:
        q = np.array([w, (rot[2, 1] - rot[1, 2]) / (4 * w), (rot[0, 2] - rot[2, 0]) / (4 * w),
                      (rot[1, 0] - rot[0, 1]) / (4 * w)])
    else:  # near a half-turn: use the eigenvector of the rotation axis
        vals, vecs = np.linalg.eigh(rot + rot.T)
        axis = vecs[:, np.argmax(vals)]
        ang = np.arctan2(np.dot(axis, [rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0],
                                        rot[1, 0] - rot[0, 1]]) / 2, (np.trace(rot) - 1) / 2)
        q = np.concatenate([[np.cos(ang / 2)], np.sin(ang / 2) * axis])
    q = q.astype(src.dtype)
    q = q / np.sqrt(np.sum(q * q))
    a, b, c, e = q
    return np.array([[a*a + b*b - c*c - e*e, 2*(b*c - a*e), 2*(b*e + a*c)],
                     [2*(b*c + a*e), a*a - b*b + c*c - e*e, 2*(c*e - a*b)],
                     [2*(b*e - a*c), 2*(c*e + a*b), a*a - b*b - c*c + e*e]], dtype=src.dtype)
