"""The film extended past its fixed wires, so that the net's cells which a wire crosses are kept.

A film ends at its wires, and so does its isothermic chart: a cell of the integer grid with a
corner beyond a wire has no node there and is lost, leaving a strip half a cell wide between the
gridshell and the wire. The gridshell must reach the wire, so the chart is integrated on the film
*and* a band of triangles beyond each fixed wire, about :data:`BAND_CELLS` cells wide; the
grid traced on it has every cell that a wire crosses, and the S-CMC is later cut at the wire's
wall (:mod:`scmc.clipping`).

The band continues the film to second order: from each boundary point b, along the outward
conormal d (tangent to the film, normal to the wire), the point at distance s is
b + s d + ½ s² κ_d n with κ_d = dᵀ S d the film's normal curvature in that direction; the
conformal parameter continues to first order, z_b + s ∇z · d, so the fitted Hopf differential
Q(z), a polynomial, is evaluated on the band as on the film. At a convex corner of a wire the
band is a fan between the two sides' conormals; at a reflex one a single spoke along the
bisector. Sliding edges (the film's sides on mirror planes: planar, with the film's normals in
the plane) get no band: they are grid lines of the net.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ..film.polygon import polygon_area_2d
from .trisurface import TriSurface

WIDE_BAND_CELLS = 3.2   # the band when a fitted S-CMC's edge fell inside a wire all the same
BAND_CELLS = 2.2        # the band's width in cells: a cell kept half a cell beyond the wire
                        # (scmc.net.reach) has its far corner up to 0.5 + √2 cells beyond it
CORNER_DEG = 15.0       # a boundary turning more than this at a vertex has a corner there
FAN_DEG = 20.0          # spokes of a corner's fan at most this far apart
SLIDING_PLANARITY = 1e-3   # a sliding edge: within this × its length of a plane ...
SLIDING_NORMAL = 0.03      # ... and the film's normals within this (|n · a|) of the plane


@dataclass
class Band:
    """The film with its band: ``surf`` (the film's faces first, then the band's), ``z`` on it,
    the number of the film's own faces, its boundary loop in plan order, which of its edges
    are fixed (edge k joins ``loop[k]`` and ``loop[k + 1]``) and the planes of the sliding
    sides (unit normal a, offset a · x)."""

    surf: TriSurface
    z: np.ndarray
    film_faces: int
    loop: np.ndarray
    fixed: np.ndarray
    mirrors: list[tuple[np.ndarray, float]] = field(default_factory=list)  # sliding sides' planes
    cells: float = BAND_CELLS           # its width, in cells

    def wire_runs(self) -> list[tuple[np.ndarray, bool]]:
        """The fixed runs of the boundary as (vertex indices in order, closed)."""
        return fixed_runs(self.loop, self.fixed)


def fixed_runs(loop: np.ndarray, fixed: np.ndarray) -> list[tuple[np.ndarray, bool]]:
    """Maximal runs of fixed edges of a closed loop: (their vertices in order, closed)."""
    n = len(loop)
    if fixed.all():
        return [(loop.copy(), True)]
    start = int(np.argmax(~fixed))          # a sliding edge: runs begin after one
    runs, cur = [], []
    for j in range(1, n + 1):
        k = (start + j) % n
        if fixed[k]:
            if not cur:
                cur = [loop[k]]
            cur.append(loop[(k + 1) % n])
        elif cur:
            runs.append((np.array(cur, np.int64), False))
            cur = []
    if cur:
        runs.append((np.array(cur, np.int64), False))
    return runs


def plan_loop(surf: TriSurface) -> np.ndarray:
    """The film's single boundary loop, anticlockwise seen from +z, from its vertex of least
    (x, y, z)."""
    loop = surf.boundary_loops[0]
    P = surf.vertices[loop]
    loop = loop if polygon_area_2d(P[:, :2]) >= 0 else loop[::-1].copy()
    # from its lowest-left vertex, so that nothing depends on how the input numbers them
    first = int(np.lexsort(surf.vertices[loop].T[::-1])[0])
    return np.roll(loop, -first)


def sliding_edges(P: np.ndarray, N: np.ndarray) -> tuple[np.ndarray, list[tuple[np.ndarray, float]]]:
    """(n,) bool per edge (k, k + 1) of the closed polyline P with film normals N: on a run
    between corners that is planar with the normals in its plane (a mirror or sliding edge);
    and each such run's plane (unit normal a, offset a · x)."""
    n = len(P)
    e = np.roll(P, -1, axis=0) - P
    u = e / np.linalg.norm(e, axis=1)[:, None]
    turn = np.degrees(np.arccos(np.clip(np.sum(np.roll(u, 1, axis=0) * u, axis=1), -1, 1)))
    corners = np.nonzero(turn > CORNER_DEG)[0]
    out = np.zeros(n, bool)
    planes: list[tuple[np.ndarray, float]] = []
    for a, b in zip(corners, np.r_[corners[1:], corners[0] + n]):
        idx = np.arange(a, b + 1) % n               # the run's vertices, corner to corner
        if len(idx) < 3:
            continue
        Q = P[idx]
        length = float(np.sum(np.linalg.norm(np.diff(Q, axis=0), axis=1)))
        c = Q.mean(axis=0)
        _, sv, Vt = np.linalg.svd((Q - c) / length, full_matrices=False)
        if sv[1] < 10 * SLIDING_PLANARITY:      # a straight run: the plane that holds the normals too
            _, _, Vt = np.linalg.svd(np.vstack([(Q - c) / length, N[idx]]), full_matrices=False)
        a_n = Vt[2]
        if (np.max(np.abs((Q - c) @ a_n)) <= SLIDING_PLANARITY * length
                and np.max(np.abs(N[idx] @ a_n)) <= SLIDING_NORMAL):
            out[idx[:-1]] = True
            planes.append((a_n, float(a_n @ c)))
    return out, planes


def _vertex_gradient_z(surf: TriSurface, z: np.ndarray, verts: np.ndarray) -> np.ndarray:
    """(n, 3) complex ∇z at the given vertices: the area-weighted mean of their faces'."""
    G = surf.gradient_operator()
    gf = (G @ z).reshape(-1, 3)                             # (F, 3) complex
    wgt = np.repeat(surf.face_areas, 3)
    num = np.zeros((surf.n_vertices, 3), complex)
    np.add.at(num, surf.faces.ravel(), np.repeat(gf, 3, axis=0) * wgt[:, None])
    den = np.bincount(surf.faces.ravel(), wgt, minlength=surf.n_vertices)
    return num[verts] / den[verts, None]


def _spokes(P: np.ndarray, Nf: np.ndarray, fixed: np.ndarray, k: int, width: float
            ) -> list[np.ndarray]:
    """The unit directions of the band's spokes at loop vertex k (face-orientation normals Nf,
    the film to the left of the loop): a fan at a convex corner, one spoke otherwise."""
    n = len(P)
    prev_fixed, next_fixed = fixed[(k - 1) % n], fixed[k]
    t_in = P[k] - P[(k - 1) % n]
    t_out = P[(k + 1) % n] - P[k]
    t_in, t_out = t_in / np.linalg.norm(t_in), t_out / np.linalg.norm(t_out)
    nk = Nf[k]

    def conormal(t):
        d = np.cross(t, nk)
        return d / np.linalg.norm(d)

    if not prev_fixed:              # a sliding edge arrives: continue it straight past the wire
        return [_tangent(t_in, nk)]
    if not next_fixed:              # one leaves: continue it backwards
        return [_tangent(-t_out, nk)]
    c_in, c_out = conormal(t_in), conormal(t_out)
    angle = np.degrees(np.arccos(np.clip(c_in @ c_out, -1, 1)))
    convex = float(np.cross(t_in, t_out) @ nk) > 0
    if angle <= CORNER_DEG or not convex:
        c = c_in + c_out
        c = c / np.linalg.norm(c)
        return [c / max(float(c @ c_in), 0.5)] if not convex else [c]
    m = int(np.ceil(angle / FAN_DEG))
    return [_slerp(c_in, c_out, j / m) for j in range(m + 1)]


def _loop_normals(surf: TriSurface, loop: np.ndarray) -> np.ndarray:
    """(n, 3) unit normals at the loop's vertices, on the side from which the film lies to the
    left of the loop (n × t points into the film)."""
    N = surf.area_normals[loop]
    t = np.roll(surf.vertices[loop], -1, axis=0) - surf.vertices[loop]
    inward = surf.vertices[_third_vertices(surf, loop)] - surf.vertices[loop]
    side = np.sum(np.cross(N, t) * inward, axis=1)
    return N if np.sum(side > 0) >= np.sum(side < 0) else -N


def _third_vertices(surf: TriSurface, loop: np.ndarray) -> np.ndarray:
    """(n,) per boundary edge (loop[k], loop[k + 1]) the third vertex of its triangle."""
    _, he_edge = surf.edges
    h = np.flatnonzero(np.bincount(he_edge)[he_edge] == 1)       # the boundary half-edges
    f, k = h // 3, h % 3
    a, b, c = surf.faces[f, k], surf.faces[f, (k + 1) % 3], surf.faces[f, (k + 2) % 3]
    key = {**dict(zip(zip(a.tolist(), b.tolist()), c.tolist())),
           **dict(zip(zip(b.tolist(), a.tolist()), c.tolist()))}
    return np.array([key[(int(u), int(v))] for u, v in zip(loop, np.roll(loop, -1))], np.int64)


def _oriented_like(faces: np.ndarray, X: np.ndarray, N: np.ndarray, loop: np.ndarray
                   ) -> np.ndarray:
    """The band's triangles reversed if their normals point against the film's face
    orientation (N (n, 3): the film's area normals on the loop), by a vote of all of them."""
    if not len(faces):
        return faces
    n = np.cross(X[faces[:, 1]] - X[faces[:, 0]], X[faces[:, 2]] - X[faces[:, 0]])
    near = cKDTree(X[loop]).query(X[faces].mean(axis=1))[1]
    return faces if np.sum(np.sum(n * N[near], axis=1)) >= 0 else faces[:, ::-1].copy()


def _tangent(d: np.ndarray, n: np.ndarray) -> np.ndarray:
    d = d - (d @ n) * n
    return d / np.linalg.norm(d)


def _slerp(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    c = (1 - s) * a + s * b
    return c / np.linalg.norm(c)


def extend_past_wires(surf: TriSurface, z: np.ndarray, normals: np.ndarray, shape: np.ndarray,
                      cell: np.ndarray, cells: float = BAND_CELLS) -> Band:
    """The film ``surf`` (one boundary loop) with a band beyond its fixed wires.

    ``normals`` (V, 3) and ``shape`` (V, 3, 3): the film's normals (on the side where H > 0)
    and shape operators; ``cell`` (V,) the net's cell size in length at each vertex (used on
    the boundary). The band is ``cells`` cells wide, in rows about one boundary edge apart."""
    X = surf.vertices
    loop = plan_loop(surf)
    P = X[loop]
    Nf = _loop_normals(surf, loop)
    # the conormals from the film's normals (the area-weighted ones are one-sided on the
    # boundary, off by O(h): the band would leave the film at that angle), on Nf's side
    Nf = normals[loop] * (1.0 if np.sum(normals[loop] * Nf) >= 0 else -1.0)
    sliding, mirrors = sliding_edges(P, normals[loop])
    fixed = ~sliding
    if not fixed.all():             # start after a sliding edge: no band run wraps around the end
        r = int(np.argmax(~fixed)) + 1
        loop, P, Nf, fixed = (np.roll(a, -r, axis=0) for a in (loop, P, Nf, fixed))
    gz = _vertex_gradient_z(surf, z, loop)
    h = float(np.median(np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)))
    width = cells * np.clip(cell[loop], 0.5 * np.median(cell[loop]), 2.0 * np.median(cell[loop]))
    rows = int(np.clip(np.ceil(np.max(width) / h), 2, 8))
    new_X, new_z, spokes = [], [], []          # spokes: (loop position, [vertex ids by row])
    base = surf.n_vertices
    on_band = fixed | np.roll(fixed, 1)
    for k in np.nonzero(on_band)[0]:
        v = int(loop[k])
        nH = normals[v]
        for d in _spokes(P, Nf, fixed, k, width[k]):
            s = width[k] * np.arange(1, rows + 1) / rows
            kappa = float(d @ shape[v] @ d)
            pts = X[v] + s[:, None] * d + 0.5 * (s ** 2 * kappa)[:, None] * nH
            ids = [v] + list(range(base + len(new_X), base + len(new_X) + rows))
            new_X.extend(pts)
            new_z.extend(z[v] + s * complex(gz[k] @ d))
            spokes.append((k, ids))
    faces = _band_faces(spokes, fixed, len(loop), rows)
    Xe = np.vstack([X, np.asarray(new_X).reshape(-1, 3)])
    faces = _oriented_like(faces, Xe, surf.area_normals[loop], loop)
    Fe = np.vstack([surf.faces, faces])
    out = TriSurface(Xe, Fe, units=surf.units, source=surf.source)
    return Band(surf=out, z=np.r_[z, np.asarray(new_z, complex)], film_faces=surf.n_faces,
                loop=loop, fixed=fixed, mirrors=mirrors, cells=cells)


def _band_faces(spokes: list, fixed: np.ndarray, n: int, rows: int) -> np.ndarray:
    """Triangles between consecutive spokes (same vertex: a fan; across a fixed edge: a strip),
    oriented like the film (the loop runs anticlockwise in plan, the film on its left, so
    a band triangle runs clockwise seen from the film's side)."""
    tris = []
    closed = bool(fixed.all())
    pairs = list(zip(spokes[:-1], spokes[1:])) + ([(spokes[-1], spokes[0])] if closed else [])
    for (ka, A), (kb, B) in pairs:
        if ka != kb and not fixed[ka]:
            continue                # consecutive spokes across a sliding edge
        for r in range(rows):
            if r == 0 and A[0] == B[0]:
                tris.append([A[0], A[1], B[1]])
                continue
            tris.append([A[r], A[r + 1], B[r + 1]])
            tris.append([A[r], B[r + 1], B[r]])
    return np.asarray(tris, np.int64).reshape(-1, 3)


def map_vertices(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(len(b),) the index in ``a`` of each point of ``b`` (the same points, renumbered)."""
    return cKDTree(a).query(b)[1]
