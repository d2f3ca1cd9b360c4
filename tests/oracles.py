"""Independent measurements on an S-CMC mesh, for tests: each reads a property off the
vertices of M and G alone, by another formula than :mod:`scmc.checks` uses."""

from __future__ import annotations

import numpy as np


def g_line_distances(mesh) -> np.ndarray:
    """Per edge, the distance from the centre to the line of its G edge: family-1 edges of G
    touch the unit sphere, family-2 edges the sphere of radius t (the ODCP laid out on S²)."""
    G, (a, b) = mesh.gauss, mesh.edges.T
    return np.linalg.norm(np.cross(G[a], G[b] - G[a]), axis=1) / np.linalg.norm(G[b] - G[a], axis=1)


def measured_t(mesh, tol: float = 1e-12) -> float:
    """t read off the geometry of G, whatever t the mesh states: the family-2 lines' distance
    (checked to be one number, and family 1 at distance 1, within ``tol``)."""
    d = g_line_distances(mesh)
    fam2 = mesh.family == 2
    assert np.ptp(d[fam2]) < tol and np.abs(d[~fam2] - 1).max() < tol, (np.ptp(d[fam2]), d[~fam2])
    return float(d[fam2].mean())


def _area(P: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Signed area of polygons (F, k, 3) about unit normals n (the shoelace sum)."""
    return 0.5 * np.sum(np.cross(P, np.roll(P, -1, axis=1)).sum(axis=1) * n, axis=1)


def measured_scale(mesh) -> np.ndarray:
    """Per face, 1/|H_f| from the Steiner polynomial of the parallel faces M + εG: the area
    A(M + εG) = A(M) + 2ε A(M, G) + ε² A(G), so A(M, G) = (A(M + G) − A(M − G)) / 4 and
    H_f = −A(M, G) / A(M) (Bobenko, Pottmann & Wallner 2010)."""
    X, G, F = mesh.vertices, mesh.gauss, mesh.faces
    n = np.cross(X[F[:, 2]] - X[F[:, 0]], X[F[:, 3]] - X[F[:, 1]])
    n /= np.linalg.norm(n, axis=1)[:, None]
    mixed = (_area(X[F] + G[F], n) - _area(X[F] - G[F], n)) / 4
    return np.abs(_area(X[F], n) / mixed)


def quad_flatness(X: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Per quad, the largest distance of a corner to the best plane through the four (the
    last singular vector of the centred corners)."""
    P = X[faces] - X[faces].mean(axis=1, keepdims=True)
    normal = np.linalg.svd(P)[2][:, -1]
    return np.abs(np.einsum("fki,fi->fk", P, normal)).max(axis=1)


def sphere_gaps(mesh) -> np.ndarray:
    """Per edge, | |M_a − M_b| − |ρ_a + ρ_b| |: the vertex spheres of M touch along edges."""
    X, rho, (a, b) = mesh.vertices, mesh.sphere_radius, mesh.edges.T
    return np.abs(np.linalg.norm(X[b] - X[a], axis=1) - np.abs(rho[a] + rho[b]))


def film_balance(X: np.ndarray, F: np.ndarray) -> tuple[float, float, float]:
    """The discrete CMC condition re-assembled from a film's triangles (Pinkall & Polthier
    1993): area gradient dA/dx_a = 1/2 m^ x e_a, volume gradient x_j x x_k / 6 (the cone from
    the origin; the volume it gives is the film's when the boundary is flat in a plane through
    the origin). At the interior vertices, along the volume gradient, least squares gives the
    multiplier lambda = 2H; returns lambda, the relative residual
    ||n.(grad A - lambda grad V)|| / ||grad A|| and the volume."""
    corners = [X[F[:, k]] for k in range(3)]
    m = np.cross(corners[1] - corners[0], corners[2] - corners[0])
    m_hat = m / np.linalg.norm(m, axis=1)[:, None]
    grad_a, grad_v = np.zeros_like(X), np.zeros_like(X)
    for k in range(3):
        nxt, prv = corners[(k + 1) % 3], corners[(k + 2) % 3]
        np.add.at(grad_a, F[:, k], 0.5 * np.cross(m_hat, prv - nxt))
        np.add.at(grad_v, F[:, k], np.cross(nxt, prv) / 6)
    edges = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    unique, count = np.unique(edges, axis=0, return_counts=True)
    inner = np.setdiff1d(np.arange(len(X)), unique[count == 1])
    n = grad_v[inner] / np.linalg.norm(grad_v[inner], axis=1)[:, None]
    a_n, v_n = np.sum(grad_a[inner] * n, axis=1), np.sum(grad_v[inner] * n, axis=1)
    lam = float(a_n @ v_n / (v_n @ v_n))
    rho = float(np.linalg.norm(a_n - lam * v_n) / np.linalg.norm(grad_a))
    volume = float(np.sum(corners[0] * np.cross(corners[1], corners[2])) / 6)
    return lam, rho, volume


def faces_over_outline(vertices: np.ndarray, faces: np.ndarray, outline: np.ndarray,
                       min_fraction: float = 1e-9) -> np.ndarray:
    """(F,) bool: the face's plan overlaps the plan of the film's outline (shapely, not the
    clipping's own region): the faces a gridshell cut at vertical walls keeps."""
    import shapely

    region = shapely.Polygon(np.asarray(outline, float)[:, :2])
    plans = shapely.polygons(np.asarray(vertices, float)[np.asarray(faces)][:, :, :2])
    return shapely.area(shapely.intersection(plans, region)) > min_fraction * region.area


def faces_inside_outline(vertices: np.ndarray, faces: np.ndarray, outline: np.ndarray) -> np.ndarray:
    """(F,) bool: the face's plan lies wholly inside the plan of the film's outline."""
    import shapely

    region = shapely.Polygon(np.asarray(outline, float)[:, :2])
    plans = shapely.polygons(np.asarray(vertices, float)[np.asarray(faces)][:, :, :2])
    return shapely.contains(region, plans)


def panel_faces(folder) -> set[int]:
    """The face numbers of the glass cut sheets P{f}.dxf an export wrote."""
    from pathlib import Path

    return {int(p.stem[1:]) for p in (Path(folder) / "panels").glob("P*.dxf")}
