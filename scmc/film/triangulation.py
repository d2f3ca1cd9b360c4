"""Triangulated films: the initial mesh spanned by a boundary, and quality remeshing.

Two spanning domains: a *planar* one (the curves projected on their least-squares plane, one
outer curve and holes inside it, triangulated by Shewchuk's ``triangle`` as a constrained
quality Delaunay mesh, then lifted by the harmonic extension of the boundary) and a *tube*
(two closed curves around a common axis, e.g. coaxial rings: a structured lattice between
them).  Remeshing keeps the vertex set and the wires: tangential smoothing (interior vertices
in their tangent plane, sliding vertices along their edge) and intrinsic Delaunay edge flips.

Kept as one module: both spanning domains and the remeshing keep the same record of which
vertex lies on which wire or sliding plane.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .wires import Boundary, BoundaryError, best_fit_plane, cap_centre
from .polygon import curves_cross, polygon_area_2d, self_intersection

FREE, FIXED, PLANE, LINE = 0, 1, 2, 3


@dataclass
class FilmMesh:
    """Vertices, counter-clockwise faces (normals on the film's positive side) and per-vertex
    constraints: ``kind`` (FREE, FIXED, PLANE or LINE) with up to two plane indices."""

    x: np.ndarray
    faces: np.ndarray
    kind: np.ndarray
    plane_a: np.ndarray
    plane_b: np.ndarray
    curve: np.ndarray              # curve index of boundary vertices, -1 inside
    centres: np.ndarray            # cone apex closing each curve (volume)
    domain: str                    # "planar" or "tube"

    @property
    def n(self) -> int:
        return len(self.x)

    def boundary_edges(self) -> np.ndarray:
        """Directed boundary edges ``(a, b)`` as the faces traverse them."""
        he = np.concatenate([self.faces[:, [0, 1]], self.faces[:, [1, 2]], self.faces[:, [2, 0]]])
        key = he.min(axis=1) * self.n + he.max(axis=1)
        uniq, count = np.unique(key, return_counts=True)
        return he[np.isin(key, uniq[count == 1])]

    def cap_faces(self) -> np.ndarray:
        """Triangles ``(centre, b, a)`` closing each curve; centres are indexed after the film's
        vertices.  Film plus caps is a closed cycle, so the volume is reference-independent."""
        e = self.boundary_edges()
        k = self.curve[e[:, 0]]
        return np.column_stack([self.n + k, e[:, 1], e[:, 0]])


def _subdivide(pts: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split segment ``i`` of a closed polyline into ``counts[i]`` pieces: points, the segment
    each point starts, and whether it is an original point."""
    out, seg, orig = [], [], []
    nxt = np.roll(pts, -1, axis=0)
    for i, m in enumerate(counts):
        t = np.arange(m)[:, None] / m
        out.append(pts[i] + t * (nxt[i] - pts[i]))
        seg.append(np.full(m, i))
        orig.append(np.arange(m) == 0)
    return np.concatenate(out), np.concatenate(seg), np.concatenate(orig)


def _segment_counts(pts: np.ndarray, h: float, total: int | None = None) -> np.ndarray:
    length = np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1)
    counts = np.maximum(1, np.ceil(length / h - 1e-9)).astype(int)
    if total is not None and counts.sum() < total:
        # distribute the remaining subdivisions to the longest pieces
        for _ in range(total - counts.sum()):
            counts[np.argmax(length / counts)] += 1
    return counts


def _constraints(b: Boundary, k: int, seg: np.ndarray, orig: np.ndarray):
    """Kind and planes of each subdivided boundary point of curve ``k``."""
    planes = b.segment_planes(k)
    n_orig = len(b.curves[k])
    kind = np.full(len(seg), FIXED)
    pa = np.full(len(seg), -1)
    pb = np.full(len(seg), -1)
    for i, s in enumerate(seg):
        here = planes[s]
        before = here if not orig[i] else planes[(s - 1) % n_orig]
        ids = sorted({p for p in (here, before) if p is not None})
        if len(ids) == 1 and here is not None and before is not None:
            kind[i], pa[i] = PLANE, ids[0]
        elif len(ids) == 2:
            kind[i], pa[i], pb[i] = LINE, ids[0], ids[1]
    return kind, pa, pb


def _harmonic_lift(q2: np.ndarray, faces: np.ndarray, xb: np.ndarray, nb: int) -> np.ndarray:
    """Interior positions harmonic (cotan weights of the flat domain) with boundary ``xb``."""
    L = cotan_laplacian(np.column_stack([q2, np.zeros(len(q2))]), faces)
    inner = np.arange(nb, len(q2))
    x = np.zeros((len(q2), 3))
    x[:nb] = xb
    if len(inner):
        A = L[inner][:, inner].tocsc()
        rhs = -L[inner][:, :nb] @ xb
        x[inner] = spla.splu(A).solve(np.asarray(rhs))
    return x


def cotan_laplacian(x: np.ndarray, faces: np.ndarray) -> sp.csr_matrix:
    """The PSD cotan stiffness matrix ``L`` with ``L @ x`` the area gradient (Pinkall-Polthier)."""
    p = x[faces]
    rows, cols, vals = [], [], []
    for a in range(3):
        i, j, k = faces[:, a], faces[:, (a + 1) % 3], faces[:, (a + 2) % 3]
        u, v = p[:, (a + 1) % 3] - p[:, a], p[:, (a + 2) % 3] - p[:, a]
        cot = np.einsum("fi,fi->f", u, v) / np.linalg.norm(np.cross(u, v), axis=1)
        w = 0.5 * cot
        rows += [j, k, j, k]
        cols += [k, j, j, k]
        vals += [-w, -w, w, w]
    n = len(x)
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(n, n))


def _planar_layout(b: Boundary):
    """Projected curves on the least-squares plane, or None if they do not form one outer curve
    with disjoint holes inside it."""
    c, frame = best_fit_plane(b.points)
    q = [(pts - c) @ frame[:2].T for pts in b.curves]
    tol = 1e-9 * b.size      # a length, as in validate_boundary
    for k in range(len(q)):
        if self_intersection(q[k], tol) is not None:
            return None
        for m in range(k + 1, len(q)):
            if curves_cross(q[k], q[m], tol):
                return None
    areas = np.array([polygon_area_2d(qk) for qk in q])
    outer = int(np.argmax(np.abs(areas)))
    from matplotlib.path import Path as MPath
    outer_path = MPath(q[outer])
    for k in range(len(q)):
        if k != outer and not outer_path.contains_points(q[k][:1])[0]:
            raise BoundaryError(f"{b.source}: curves {outer} and {k} lie side by side: no single "
                                f"film spans them (a hole must lie inside the outer curve)")
        for m in range(len(q)):
            if k not in (outer, m) and m != outer and MPath(q[m]).contains_points(q[k][:1])[0]:
                raise BoundaryError(f"{b.source}: curve {k} lies inside hole {m}: islands are not "
                                    f"supported")
    return c, frame, outer, areas


def _interior_point(q: np.ndarray) -> np.ndarray:
    """A point strictly inside a simple polygon (for triangle's hole markers)."""
    import triangle
    t = triangle.triangulate({"vertices": q, "segments": _ring(len(q))}, "p")
    f = t["triangles"]
    p = t["vertices"][f]
    u, v = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area = np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    return p[np.argmax(area)].mean(axis=0)


def _ring(n: int, start: int = 0) -> np.ndarray:
    i = np.arange(n)
    return np.column_stack([start + i, start + (i + 1) % n])


def _boundary_points(b: Boundary, h: float, totals=None):
    pts, kinds, pa, pb, curve = [], [], [], [], []
    for k, c in enumerate(b.curves):
        counts = _segment_counts(c, h, None if totals is None else totals[k])
        p, seg, orig = _subdivide(c, counts)
        kd, a, bb = _constraints(b, k, seg, orig)
        pts.append(p), kinds.append(kd), pa.append(a), pb.append(bb), curve.append(np.full(len(p), k))
    return pts, kinds, pa, pb, curve


def initial_mesh(b: Boundary, edge_length: float) -> FilmMesh:
    """Span the boundary with a flat (planar domain) or lofted (tube) quality mesh."""
    layout = _planar_layout(b)
    if layout is not None:
        return _planar_mesh(b, edge_length, layout)
    if len(b.curves) == 2:
        return _tube_mesh(b, edge_length)
    raise BoundaryError(f"{b.source}: the curves bound no surface this mesher can span (their "
                        f"projections on the best-fit plane cross; a tube needs exactly two curves)")


def _planar_mesh(b: Boundary, h: float, layout) -> FilmMesh:
    import triangle

    c, frame, outer, areas = layout
    pts, kinds, pa, pb, curve = _boundary_points(b, h)
    q2 = [(p - c) @ frame[:2].T for p in pts]
    seg, start = [], 0
    for qk in q2:
        seg.append(_ring(len(qk), start))
        start += len(qk)
    holes = [_interior_point(q2[k]) for k in range(len(q2)) if k != outer]
    data = {"vertices": np.concatenate(q2), "segments": np.concatenate(seg)}
    if holes:
        data["holes"] = np.array(holes)
    max_area = np.sqrt(3) / 4 * h * h
    t = triangle.triangulate(data, f"pq30a{max_area:.20f}Y")   # no exponent: triangle reads "e" as a switch
    nb = start
    v2, faces = t["vertices"], t["triangles"].astype(np.int64)
    if len(v2) < nb or not np.allclose(v2[:nb], data["vertices"]):
        raise BoundaryError(f"{b.source}: the boundary could not be meshed (triangle moved it)")
    x = _harmonic_lift(v2, faces, np.concatenate(pts), nb)
    # the film's positive side: +z when the boundary plane is not vertical, else the right-hand
    # normal of the outer curve as given
    normal = frame[2]
    up = normal[2] if abs(normal[2]) > 1e-9 else np.sign(areas[outer]) * 1.0
    if up < 0:
        faces = faces[:, ::-1].copy()
    nin = len(x) - nb
    return FilmMesh(x, faces, np.concatenate(kinds + [np.full(nin, FREE)]),
                    np.concatenate(pa + [np.full(nin, -1)]), np.concatenate(pb + [np.full(nin, -1)]),
                    np.concatenate(curve + [np.full(nin, -1)]),
                    np.array([cap_centre(b, k) for k in range(len(b.curves))]), "planar")


def _tube_mesh(b: Boundary, h: float) -> FilmMesh:
    """A lattice between two curves winding once around the axis through their centroids."""
    c0, c1 = (cv.mean(axis=0) for cv in b.curves)
    axis = c1 - c0
    sep = np.linalg.norm(axis)
    if sep <= 1e-9 * b.size:
        raise BoundaryError(f"{b.source}: the two curves cross in projection and share a centre: "
                            f"no tube or planar film spans them")
    axis /= sep
    e1 = np.linalg.svd(np.eye(3) - np.outer(axis, axis))[0][:, 0]
    e2 = np.cross(axis, e1)

    def angles(p, centre):
        d = p - centre
        return np.unwrap(np.arctan2(d @ e2, d @ e1))

    for k, cv in enumerate(b.curves):
        th = angles(np.vstack([cv, cv[:1]]), cv.mean(axis=0))
        steps = np.diff(th)
        if not (np.all(steps > 0) or np.all(steps < 0)) or abs(abs(th[-1] - th[0]) - 2 * np.pi) > 1e-6:
            raise BoundaryError(f"{b.source}: curve {k} does not wind once around the axis of the "
                                f"two curves: no tube spans them")
    n_ring = int(max(_segment_counts(cv, h).sum() for cv in b.curves))
    pts, kinds, pa, pb, curve = _boundary_points(b, h, totals=[n_ring, n_ring])
    for k in range(2):
        if len(pts[k]) != n_ring:
            raise BoundaryError(f"{b.source}: curve {k} could not be resampled to {n_ring} points")
    # both rings counter-clockwise about the axis, starting at the smallest angle
    ring = []
    for k in range(2):
        p, extra = pts[k], (kinds[k], pa[k], pb[k], curve[k])
        th = angles(np.vstack([p, p[:1]]), p.mean(axis=0))[:-1]
        order = np.arange(n_ring) if th[-1] > th[0] else np.arange(n_ring)[::-1]
        th = np.mod(np.arctan2((p - p.mean(axis=0)) @ e2, (p - p.mean(axis=0)) @ e1), 2 * np.pi)
        start = order[np.argmin(th[order])]
        order = np.roll(order, -int(np.nonzero(order == start)[0][0]))
        ring.append((p[order],) + tuple(e[order] for e in extra))
    mean_r = np.mean([np.linalg.norm(r[0] - r[0].mean(axis=0), axis=1).mean() for r in ring])
    spacing = 2 * np.pi * mean_r / n_ring
    rows = max(2, int(np.ceil(sep / spacing - 1e-9)))
    t = np.linspace(0.0, 1.0, rows + 1)
    x = ((1 - t)[:, None, None] * ring[0][0][None] + t[:, None, None] * ring[1][0][None]).reshape(-1, 3)
    idx = np.arange((rows + 1) * n_ring).reshape(rows + 1, n_ring)
    a, bq = idx[:-1], np.roll(idx[:-1], -1, axis=1)
    c, d = np.roll(idx[1:], -1, axis=1), idx[1:]
    checker = ((np.arange(rows)[:, None] + np.arange(n_ring)[None]) % 2 == 0)
    f1 = np.where(checker[..., None], np.stack([a, bq, c], -1), np.stack([a, bq, d], -1))
    f2 = np.where(checker[..., None], np.stack([a, c, d], -1), np.stack([bq, c, d], -1))
    faces = np.concatenate([f1.reshape(-1, 3), f2.reshape(-1, 3)])
    n = len(x)
    kind, pa_, pb_, cv = (np.full(n, FREE), np.full(n, -1), np.full(n, -1), np.full(n, -1))
    for k, r in ((0, 0), (1, rows)):
        sl = idx[r]
        kind[sl], pa_[sl], pb_[sl], cv[sl] = ring[k][1], ring[k][2], ring[k][3], ring[k][4]
    mesh = FilmMesh(x, faces, kind, pa_, pb_, cv,
                    np.array([cap_centre(b, k) for k in range(2)]), "tube")
    from .energy import volume
    xa = np.vstack([mesh.x, mesh.centres])
    if volume(xa, np.vstack([mesh.faces, mesh.cap_faces()]), x.mean(axis=0)) < 0:
        mesh.faces = mesh.faces[:, ::-1].copy()
    return mesh


# ---------------------------------------------------------------------------- quality

def corner_angles(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Interior angles (radians), shape ``(F, 3)``, the angle at corner ``a`` in column ``a``."""
    p = x[faces]
    out = np.empty(faces.shape)
    for a in range(3):
        u, v = p[:, (a + 1) % 3] - p[:, a], p[:, (a + 2) % 3] - p[:, a]
        out[:, a] = np.arctan2(np.linalg.norm(np.cross(u, v), axis=1), np.einsum("fi,fi->f", u, v))
    return out


def min_angle_deg(x: np.ndarray, faces: np.ndarray) -> float:
    return float(np.degrees(corner_angles(x, faces).min()))


def vertex_normals(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit area-weighted vertex normals (the direction of the volume gradient inside)."""
    from .energy import scatter_corners
    m = np.cross(x[faces[:, 1]] - x[faces[:, 0]], x[faces[:, 2]] - x[faces[:, 0]])
    out = scatter_corners(faces, np.repeat(m[:, None, :], 3, axis=1), len(x))
    return out / np.linalg.norm(out, axis=1)[:, None]


def _interior_edges(faces: np.ndarray, n: int):
    he = np.stack([faces, np.roll(faces, -1, axis=1)], axis=-1).reshape(-1, 2)   # (3F, 2)
    key = he.min(axis=1) * n + he.max(axis=1)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    same = np.nonzero(ks[1:] == ks[:-1])[0]
    h1, h2 = order[same], order[same + 1]
    return h1, h2, key


def delaunay_flips(mesh: FilmMesh, max_passes: int = 30) -> int:
    """Flip interior edges whose opposite angles sum beyond pi (intrinsic Delaunay), if the two
    new triangles keep the orientation; returns the number of flips."""
    faces = mesh.faces
    total = 0
    for _ in range(max_passes):
        h1, h2, key = _interior_edges(faces, mesh.n)
        f1, k1, f2, k2 = h1 // 3, h1 % 3, h2 // 3, h2 % 3
        ang = corner_angles(mesh.x, faces)
        excess = ang[f1, (k1 + 2) % 3] + ang[f2, (k2 + 2) % 3] - np.pi
        cand = np.nonzero(excess > 1e-9)[0]
        if not len(cand):
            break
        cand = cand[np.argsort(-excess[cand], kind="stable")]
        existing = set(key.tolist())
        used = np.zeros(len(faces), dtype=bool)
        flipped = 0
        m = np.cross(mesh.x[faces[:, 1]] - mesh.x[faces[:, 0]], mesh.x[faces[:, 2]] - mesh.x[faces[:, 0]])
        for e in cand:
            fa, fb = f1[e], f2[e]
            if used[fa] or used[fb]:
                continue
            a, bb = faces[fa, k1[e]], faces[fa, (k1[e] + 1) % 3]
            c, d = faces[fa, (k1[e] + 2) % 3], faces[fb, (k2[e] + 2) % 3]
            new_key = min(c, d) * mesh.n + max(c, d)
            if c == d or new_key in existing:
                continue
            ref = m[fa] + m[fb]
            t1, t2 = (c, a, d), (d, bb, c)
            ok = True
            for t in (t1, t2):
                nt = np.cross(mesh.x[t[1]] - mesh.x[t[0]], mesh.x[t[2]] - mesh.x[t[0]])
                if nt @ ref <= 0.2 * np.linalg.norm(nt) * np.linalg.norm(ref):
                    ok = False
            if not ok:
                continue
            faces[fa], faces[fb] = t1, t2
            used[fa] = used[fb] = True
            existing.add(new_key)
            flipped += 1
        total += flipped
        if not flipped:
            break
    mesh.faces = faces
    return total


def boundary_neighbours(mesh: FilmMesh) -> tuple[np.ndarray, np.ndarray]:
    """For boundary vertices: the previous and next vertex along the boundary (else -1)."""
    e = mesh.boundary_edges()
    prev = np.full(mesh.n, -1)
    nxt = np.full(mesh.n, -1)
    nxt[e[:, 0]] = e[:, 1]
    prev[e[:, 1]] = e[:, 0]
    return prev, nxt


def tangential_smoothing(mesh: FilmMesh, iterations: int = 3, step: float = 0.5) -> None:
    """Move interior vertices toward their neighbours' mean in the tangent plane, and sliding
    vertices toward their boundary neighbours' midpoint along the edge; wires stay fixed."""
    n = mesh.n
    f = mesh.faces
    rows = np.concatenate([f[:, 0], f[:, 1], f[:, 2], f[:, 1], f[:, 2], f[:, 0]])
    cols = np.concatenate([f[:, 1], f[:, 2], f[:, 0], f[:, 0], f[:, 1], f[:, 2]])
    adj = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    adj.data[:] = 1.0
    deg = np.asarray(adj.sum(axis=1)).ravel()
    free = mesh.kind == FREE
    sliding = mesh.kind == PLANE
    prev, nxt = boundary_neighbours(mesh)
    for _ in range(iterations):
        nrm = vertex_normals(mesh.x, f)
        d = adj @ mesh.x / deg[:, None] - mesh.x
        d -= np.einsum("ij,ij->i", d, nrm)[:, None] * nrm
        if sliding.any():
            s = np.nonzero(sliding)[0]
            t = mesh.x[nxt[s]] - mesh.x[prev[s]]
            t /= np.linalg.norm(t, axis=1)[:, None]
            mid = 0.5 * (mesh.x[nxt[s]] + mesh.x[prev[s]]) - mesh.x[s]
            d[s] = np.einsum("ij,ij->i", mid, t)[:, None] * t
        d[~(free | sliding)] = 0.0
        mesh.x = mesh.x + step * d
