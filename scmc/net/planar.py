"""Planar curvature-line sides of a net: their Gauss image made exact.

A curvature line in a plane meets it at a constant angle (Joachimsthal), so along a planar
side of the net the normals satisfy n · a = c for the plane's normal a: the Gauss image is a
circle of S², a great circle (Φ = π) for a mirror plane (c = 0). Normals read from a mesh
carry its estimation error, which the ODCP turns into boundary angles that are off by the
error over the arc between nodes; projecting the side's normals onto their circle removes it.
Corner nodes of two such sides get the normal on both circles nearest to the estimate.
"""

from __future__ import annotations

import numpy as np

from ..mesh import QuadMesh

PLANARITY = 1e-3        # a side within this × its length of a plane is planar
CONSTANT_ANGLE = 2e-2   # and its n · a varies by less than this: a planar curvature line
MIRROR = 5e-3           # |c| below this is a mirror plane (c = 0)


def boundary_sides(mesh: QuadMesh) -> list[np.ndarray]:
    """Boundary node runs between corners (nodes in one face, or in three)."""
    indptr, _ = mesh.vertex_star
    faces_at = np.diff(indptr)
    sides = []
    for loop in mesh.boundary_loops:
        corner = faces_at[loop] != 2
        if not corner.any():
            sides.append(loop)
            continue
        start = int(np.argmax(corner))
        lp = np.roll(loop, -start)
        cs = np.nonzero(corner[np.roll(np.arange(len(loop)), -start)])[0].tolist() + [len(lp)]
        for a, b in zip(cs[:-1], cs[1:]):
            sides.append(np.r_[lp[a:b], lp[b % len(lp)]])
    return sides


def snap_planar_sides(mesh: QuadMesh, points: np.ndarray, normals: np.ndarray
                      ) -> tuple[np.ndarray, list[dict]]:
    """Normals with those of planar constant-angle sides projected onto their circle; and a
    description of each such side (plane normal, c, mirror or not, nodes)."""
    out = normals.copy()
    circles: dict[int, list[tuple[np.ndarray, float]]] = {}
    found = []
    for side in boundary_sides(mesh):
        if len(side) < 3:
            continue
        P = points[side]
        length = float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1)))
        centre = P.mean(axis=0)
        _, sv, Vt = np.linalg.svd(P - centre, full_matrices=False)
        a = Vt[2]
        if np.max(np.abs((P - centre) @ a)) > PLANARITY * length:
            continue
        c = normals[side] @ a
        if np.ptp(c) > CONSTANT_ANGLE:
            continue
        cm = float(np.mean(c))
        mirror = abs(cm) < MIRROR
        if mirror:
            cm = 0.0
        if cm < 0:
            a, cm = -a, -cm
        found.append({"normal": a, "c": cm, "mirror": mirror, "nodes": side})
        for v in side.tolist():
            circles.setdefault(v, []).append((a, cm))
    for v, cons in circles.items():
        out[v] = _on_circles(normals[v], cons)
    return out, found


def _on_circles(n: np.ndarray, cons: list[tuple[np.ndarray, float]]) -> np.ndarray:
    """The unit vector nearest to n with n · a_k = c_k (one or two circles)."""
    if len(cons) == 1:
        a, c = cons[0]
        t = n - (n @ a) * a
        t /= np.linalg.norm(t)
        return c * a + np.sqrt(max(1.0 - c * c, 0.0)) * t
    (a1, c1), (a2, c2) = cons[:2]
    A = np.array([a1, a2])
    base, *_ = np.linalg.lstsq(A, np.array([c1, c2]), rcond=None)   # in span(a1, a2)
    d = np.cross(a1, a2)
    dn = np.linalg.norm(d)
    if dn < 1e-9 or base @ base > 1.0:
        return n
    d /= dn
    h = np.sqrt(1.0 - base @ base)
    cands = [base + h * d, base - h * d]
    return max(cands, key=lambda m: float(m @ n))
