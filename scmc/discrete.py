"""Discrete Gauss map G (Sec. 4.3) and the S-CMC meshes M+ / M− (Sec. 5).

G_v = P_v / cos R_v is the apex of the cone tangent to S² along the large circle of v: its
family-1 edges are tangent to S² and its family-2 edges to tS². With Rs = tan R, rs = t tan r
and û the unit G-edge direction, M+ has vertex spheres ρ+ = (Rs + rs)/2 and edges
(ρ+_v + ρ+_w) û; M− has ρ− = (Rs − rs)/2 and edges ±(ρ−_v + ρ−_w) û (− on family 2).
Every face of M± closes, is planar and tangential (Combescure transformation of G).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from .graph import bfs_tree
from .mesh import QuadMesh
from .odcp import Packing

# Which of the two S-CMC meshes built from one Gauss map (Sec. 5): M+ (mean curvature +1,
# vertex spheres ρ+ = (tan R + t tan r)/2) or M− (ρ− = (tan R − t tan r)/2).
Branch = Literal["plus", "minus"]


def discrete_gauss_map(vertex_centres: np.ndarray, R_vertex: np.ndarray) -> np.ndarray:
    """Cone apexes Q_v = P_v / cos R_v (Sec. 4.3)."""
    return vertex_centres / np.cos(R_vertex)[:, None]


def sphere_radii(packing: Packing, branch: Branch) -> np.ndarray:
    """Vertex sphere radii ρ± = (tan R ± t tan r)/2 of M± at H = 1 (Sec. 5)."""
    Rs, rs = np.tan(packing.R_vertex), packing.t * np.tan(packing.r_vertex)
    return 0.5 * (Rs + rs) if branch == "plus" else 0.5 * (Rs - rs)


def edge_vectors(mesh: QuadMesh, gauss: np.ndarray, rho: np.ndarray, branch: Branch) -> np.ndarray:
    """M_w − M_v on every edge (v, w): (ρ_v + ρ_w) û, reversed on family 2 for M−."""
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    d = gauss[b] - gauss[a]
    u = d / np.linalg.norm(d, axis=1)[:, None]
    sign = np.where((mesh.family == 2) & (branch == "minus"), -1.0, 1.0)
    return (sign * (rho[a] + rho[b]))[:, None] * u


def integrate_edges(mesh: QuadMesh, vectors: np.ndarray, root: int = 0) -> tuple[np.ndarray, float]:
    """Vertex positions from edge vectors along a breadth-first tree; returns them and the
    largest closure mismatch over all edges (every face closes exactly in theory)."""
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    tree = bfs_tree(mesh.n_vertices, a, b, root)
    X = np.zeros((mesh.n_vertices, 3), dtype=vectors.dtype)
    for ch, pa, e in tree.levels():
        sgn = np.where(a[e] == pa, 1.0, -1.0)[:, None]
        X[ch] = X[pa] + sgn * vectors[e]
    mismatch = float(np.max(np.linalg.norm(X[b] - X[a] - vectors, axis=1)))
    return X, mismatch


def scmc_mesh(mesh: QuadMesh, gauss: np.ndarray, packing: Packing,
              branch: Branch = "plus") -> tuple[np.ndarray, np.ndarray, float]:
    """M± at H = 1 (vertices, ρ, edge closure mismatch), up to a translation (Sec. 5)."""
    rho = sphere_radii(packing, branch)
    X, mismatch = integrate_edges(mesh, edge_vectors(mesh, gauss, rho, branch))
    return X, rho, mismatch
