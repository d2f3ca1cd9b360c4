"""Discrete Gauss map G (Sec. 4.3) and the S-CMC meshes M+ / M− (Sec. 5).

G_v = P_v / cos R_v is the apex of the cone tangent to S² along the large circle of v: its
family-1 edges are tangent to S² and its family-2 edges to tS². With Rs = tan R, rs = t tan r
and û the unit G-edge direction, M+ has vertex spheres ρ+ = (Rs + rs)/2 and edges
(ρ+_v + ρ+_w) û; M− has ρ− = (Rs − rs)/2 and edges ±(ρ−_v + ρ−_w) û (− on family 2).
Every face of M± closes, is planar and tangential (Combescure transformation of G).

Through folds (Sec. 6) each vertex takes the radius of its own sign σ_v: ρ = (tan R + σ t tan r)/2
(the other branch uses −σ). With signed tangent lengths s = σ t tan r the family-2 G edge
is (s_v + s_w) e (internal tangency where σ changes: the tS² touching point lies outside the
segment) and the M edge (ρ_v + ρ_w) e; family 1 is unchanged.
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
    """Vertex sphere radii ρ± = (tan R ± t tan r)/2 of M± at H = 1 (Sec. 5); through folds
    ρ = (tan R + σ t tan r)/2 with σ the vertex sign (−σ for the minus branch)."""
    Rs, rs = np.tan(packing.R_vertex), packing.t * np.tan(packing.r_vertex)
    if packing.folded:
        return 0.5 * (Rs + _branch_signs(packing, branch) * rs)
    return 0.5 * (Rs + rs) if branch == "plus" else 0.5 * (Rs - rs)


def _branch_signs(packing: Packing, branch: Branch) -> np.ndarray:
    sv, _ = packing.signs()
    return sv if branch == "plus" else -sv


def edge_vectors(mesh: QuadMesh, gauss: np.ndarray, rho: np.ndarray, branch: Branch,
                 tangents: np.ndarray | None = None, packing: Packing | None = None) -> np.ndarray:
    """M_w − M_v on every edge (v, w): (ρ_v + ρ_w) û, reversed on family 2 for M−.

    Through folds (``tangents`` from :class:`scmc.layout.SphereLayout`, ``packing`` folded)
    the family-2 edges follow the G tangent e at the touching point, (ρ_v + ρ_w) e, reversed
    for the minus branch (its signed tangent lengths are −s).
    """
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    d = gauss[b] - gauss[a]
    u = d / np.linalg.norm(d, axis=1)[:, None]
    if tangents is not None and packing is not None and packing.folded:
        fam2 = mesh.family == 2
        u[fam2] = (1.0 if branch == "plus" else -1.0) * tangents[fam2]
        return (rho[a] + rho[b])[:, None] * u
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
              branch: Branch = "plus",
              tangents: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """M± at H = 1 (vertices, ρ, edge closure mismatch), up to a translation (Sec. 5);
    ``tangents`` (:attr:`scmc.layout.SphereLayout.edge_tangents`) for a folded packing."""
    rho = sphere_radii(packing, branch)
    X, mismatch = integrate_edges(mesh, edge_vectors(mesh, gauss, rho, branch, tangents, packing))
    return X, rho, mismatch
