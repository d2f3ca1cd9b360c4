"""Tracing the integer grid of a chart with cone points on the triangle mesh.

Each cut-mesh triangle carries its own copy of the chart; across an edge the two copies differ
by w ↦ σw + c (σ = ±1; identity off the cuts), read off the edge's two end points. Nodes are
the grid points inside triangles; from each node the walk to w ± ε e_u, w ± ε e_v crosses
triangles along the straight segment of the developing map, and four walks u, v, −u, −v that
close make a cell. Nothing assumes the chart is one-to-one, so a cone of angle (m + 2)π at an
umbilic simply yields 4 + 2m directions at its node.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csg
from scipy.spatial import cKDTree

from ..errors import SCMCError
from ..mesh import QuadMesh
from .cones import ConeChart
from .isothermic import signed_areas
from .quadnet import GridNet
from .trisurface import TriSurface

TOL = 1e-7          # barycentric tolerance: points this close to an edge are on it
MAX_STEPS = 100_000


@dataclass
class TracedNet:
    mesh: QuadMesh
    face: np.ndarray            # (V,) triangle of the (uncut) surface containing each node
    bary: np.ndarray            # (V, 3)
    valence: np.ndarray
    info: dict


class _Walker:
    def __init__(self, chart: ConeChart) -> None:
        self.chart = chart
        self.F = chart.faces
        self.w = (chart.w - chart.origin) / chart.step   # grid units: nodes are integers
        orig = chart.original
        surfF = chart.surf.faces
        # neighbour across local edge k (corners k, k+1) on the uncut surface
        he = {}
        for f, tri in enumerate(surfF.tolist()):
            for k in range(3):
                he[(tri[k], tri[(k + 1) % 3])] = (f, k)
        self.nbr = np.full((len(surfF), 3), -1, np.int64)
        self.nbr_edge = np.full((len(surfF), 3), -1, np.int64)
        for f, tri in enumerate(surfF.tolist()):
            for k in range(3):
                g = he.get((tri[(k + 1) % 3], tri[k]))
                if g is not None:
                    self.nbr[f, k], self.nbr_edge[f, k] = g
        self.W = self.w[self.F]                          # (F, 3, 2)
        self.orig = orig
        # per triangle the inverse of its edge matrix, as Python floats: barycentric
        # coordinates are asked for hundreds of thousands of times, one point at a time
        W = self.W
        e1, e2 = W[:, 1] - W[:, 0], W[:, 2] - W[:, 0]
        det = e1[:, 0] * e2[:, 1] - e2[:, 0] * e1[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.stack([e2[:, 1], -e2[:, 0], -e1[:, 1], e1[:, 0]], axis=1) / det[:, None]
        self._inv = inv.tolist()
        self._a = W[:, 0].tolist()
        self._sigma, self._c = self._transitions()

    def _transitions(self) -> tuple[np.ndarray, np.ndarray]:
        """σ (F, 3) and c (F, 3, 2) of :meth:`transition` for every edge with a neighbour."""
        F = len(self.W)
        f, k = np.nonzero(self.nbr >= 0)
        g, kg = self.nbr[f, k], self.nbr_edge[f, k]
        pf0, pf1 = self.W[f, k], self.W[f, (k + 1) % 3]
        pg1, pg0 = self.W[g, kg], self.W[g, (kg + 1) % 3]
        sig = np.where(np.sum((pf1 - pf0) * (pg1 - pg0), axis=1) >= 0, 1.0, -1.0)
        c = 0.5 * ((pg0 - sig[:, None] * pf0) + (pg1 - sig[:, None] * pf1))
        sigma = np.ones((F, 3))
        cc = np.zeros((F, 3, 2))
        sigma[f, k] = sig
        cc[f, k] = c
        return sigma, cc

    def bary(self, f: int, p: np.ndarray) -> np.ndarray:
        return np.array(self.bary3(f, float(p[0]), float(p[1])))

    def bary3(self, f: int, x: float, y: float) -> tuple[float, float, float]:
        i00, i01, i10, i11 = self._inv[f]
        ax, ay = self._a[f]
        dx, dy = x - ax, y - ay
        l1 = i00 * dx + i01 * dy
        l2 = i10 * dx + i11 * dy
        return 1.0 - l1 - l2, l1, l2

    def barycentric(self, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
        """(N, 3) barycentric coordinates of points (N, 2) in faces (N,), vectorised."""
        inv = np.asarray(self._inv)[faces]
        d = points - self.W[faces, 0]
        l1 = inv[:, 0] * d[:, 0] + inv[:, 1] * d[:, 1]
        l2 = inv[:, 2] * d[:, 0] + inv[:, 3] * d[:, 1]
        return np.stack([1.0 - l1 - l2, l1, l2], axis=1)

    def transition(self, f: int, k: int, g: int, kg: int) -> tuple[float, np.ndarray]:
        """σ, c with w_g = σ w_f + c across local edge k of f (local edge kg of g)."""
        pf0, pf1 = self.W[f, k], self.W[f, (k + 1) % 3]
        pg1, pg0 = self.W[g, kg], self.W[g, (kg + 1) % 3]     # same points, reversed
        sigma = 1.0 if float(np.dot(pf1 - pf0, pg1 - pg0)) >= 0 else -1.0
        c = 0.5 * ((pg0 - sigma * pf0) + (pg1 - sigma * pf1))
        return sigma, c

    def walk(self, f: int, p: np.ndarray, q: np.ndarray) -> tuple[int, np.ndarray] | None:
        """From p in face f to q (chart of f); (face, q in that face's chart) or None."""
        for _ in range(MAX_STEPS):
            lq = self.bary3(f, q[0], q[1])
            if min(lq) >= -TOL:
                return f, q
            lp = self.bary3(f, p[0], p[1])
            s_best, j_best = np.inf, -1
            for j in range(3):
                if lq[j] < -TOL:
                    den = lp[j] - lq[j]
                    s = lp[j] / den if den > 0 else 0.0
                    if s < s_best:
                        s_best, j_best = s, j
            s_best = min(max(s_best, 0.0), 1.0)
            p = p + s_best * (q - p)
            k = (j_best + 1) % 3                         # edge opposite corner j
            g = int(self.nbr[f, k])
            if g < 0:
                return None
            sigma, c = self._sigma[f, k], self._c[f, k]
            p, q = sigma * p + c, sigma * q + c
            f = g
        raise SCMCError("tracing the net did not terminate (a degenerate chart)")


def trace_net(chart: ConeChart) -> TracedNet:
    """Nodes, cells and edge families of the integer grid of the chart."""
    wk = _Walker(chart)
    surf = chart.surf
    occ_f, occ_p, rep, node_of, node_tree = _grid_nodes(wk, chart)
    h = np.sqrt(np.mean(surf.face_areas))
    quads = _grid_cells(wk, occ_f, occ_p, node_tree, h, chart.step)
    used = np.unique(quads)
    face = occ_f[rep[used]]
    bary = np.array([np.clip(wk.bary(f, occ_p[i]), 0, 1) for f, i in zip(face, rep[used])]).reshape(-1, 3)
    bary /= bary.sum(1)[:, None]
    order = _canonical_order(face, bary, surf)
    used, face, bary = used[order], face[order], bary[order]
    remap = np.full(len(rep), -1, np.int64)
    remap[used] = np.arange(len(used))
    quads = remap[quads]
    quads = quads[np.lexsort(np.sort(quads, axis=1).T[::-1])]
    e1 = np.unique(np.sort(np.r_[quads[:, [0, 1]], quads[:, [2, 3]]], axis=1), axis=0)
    e2 = np.unique(np.sort(np.r_[quads[:, [1, 2]], quads[:, [3, 0]]], axis=1), axis=0)
    mesh = QuadMesh(len(used), quads, np.r_[e1, e2],
                    np.r_[np.ones(len(e1), np.int64), np.full(len(e2), 2, np.int64)])
    return TracedNet(mesh=mesh, face=face, bary=bary, valence=mesh.valence,
                     info={"cells": len(quads), "nodes": len(used)})


def _canonical_order(face: np.ndarray, bary: np.ndarray, surf: TriSurface) -> np.ndarray:
    """The order of the nodes (in ``face`` at ``bary``) by their positions (x, then y, then z,
    rounded to 1e-9 of the surface's size): the net does not depend on how the input numbers
    its vertices."""
    X = np.einsum("nk,nkc->nc", bary, surf.vertices[surf.faces[face]])
    key = np.round((X - surf.vertices.min(axis=0)) / max(surf.span, 1e-300) * 1e9)
    return np.lexsort(key.T[::-1])


def _grid_nodes(wk: "_Walker", chart: ConeChart):
    """The integer points of the chart in every triangle (occurrences: face, point) and the
    nodes they are (occurrences at one place on the surface are one node): (faces, points,
    the first occurrence of each node, the node of each occurrence, a tree of the nodes)."""
    surf = chart.surf
    W = wk.W
    lo = np.floor(W.min(axis=1) - 1e-7).astype(np.int64)
    hi = np.ceil(W.max(axis=1) + 1e-7).astype(np.int64)
    # candidate integer points of every triangle's bounding box, tested all at once
    nx, ny = hi[:, 0] - lo[:, 0] + 1, hi[:, 1] - lo[:, 1] + 1
    count = nx * ny
    cf = np.repeat(np.arange(len(W)), count)
    k = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    cand = np.stack([lo[cf, 0] + k // ny[cf], lo[cf, 1] + k % ny[cf]], axis=1).astype(float)
    lam = wk.barycentric(cf, cand)
    inside = np.isfinite(lam).all(axis=1) & (lam.min(axis=1) >= -1e-7)
    occ_f = cf[inside]
    occ_p = list(cand[inside])
    if not len(occ_f):
        raise SCMCError(f"no grid node of step {chart.step:.4g} lies on the surface")
    pos = np.einsum("nk,nkc->nc", lam[inside], surf.vertices[surf.faces[occ_f]])
    h = np.sqrt(np.mean(surf.face_areas))
    pairs = cKDTree(pos).query_pairs(1e-6 * h, output_type="ndarray")
    n = len(pos)
    A = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n)) \
        if len(pairs) else sp.coo_matrix((n, n))
    n_nodes, node_of = csg.connected_components(A, directed=False)
    rep = np.zeros(n_nodes, np.int64)
    rep[node_of[::-1]] = np.arange(n)[::-1]
    return occ_f, occ_p, rep, node_of, cKDTree(pos[rep])


def _grid_cells(wk: "_Walker", occ_f: np.ndarray, occ_p: list, node_tree: cKDTree, h: float,
                step: float) -> np.ndarray:
    """(C, 4) the cells as node indices in the order of their corners.

    A cell is reached through its centre (never a cone): from each node occurrence walk half
    a diagonal, then from the centre to the four corners, in that chart's directions. The
    corners reached are looked up among the nodes all at once afterwards."""
    X, faces = wk.chart.surf.vertices, wk.chart.surf.faces
    corners = [np.array(c) for c in ((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5))]
    reached_f: list[int] = []
    reached_p: list[np.ndarray] = []
    for f0, p0 in zip(occ_f.tolist(), occ_p):
        for diag in corners:
            r = wk.walk(f0, p0, p0 - diag)
            if r is None:
                continue
            fc, c = r
            found = []
            for corner in corners:
                rc = wk.walk(fc, c, c + corner)
                if rc is None:
                    break
                found.append(rc)
            if len(found) == 4:
                reached_f += [g for g, _ in found]
                reached_p += [np.round(q) for _, q in found]
    cells: dict[tuple, tuple] = {}
    if reached_f:
        rf = np.array(reached_f)
        x = np.einsum("nk,nkc->nc", np.clip(wk.barycentric(rf, np.array(reached_p)), 0, 1),
                      X[faces[rf]])
        d, ids = node_tree.query(x)
        if np.max(d) > 1e-5 * h:
            raise SCMCError("a traced grid point is not a node (the chart's transitions are "
                            "not grid maps)")
        for quad in ids.reshape(-1, 4).tolist():
            if len(set(quad)) == 4:
                cells.setdefault(tuple(sorted(quad)), tuple(quad))
    if not cells:
        raise SCMCError(f"no grid cell of step {step:.4g} fits inside the surface")
    return np.array(list(cells.values()), np.int64)


def cone_grid(surf: TriSurface, chart: ConeChart):
    """The traced grid of a rounded cone chart as a :class:`~scmc.net.quadnet.GridNet` on
    ``chart.surf`` (the surface with the umbilics as vertices)."""
    if chart.info["flipped_faces"]:
        raise SCMCError(f"{surf.source}: the isothermic chart folds over "
                        f"({chart.info['flipped_faces']} triangles reversed) around the umbilics")
    tn = trace_net(chart)
    grid = GridNet(mesh=tn.mesh, ij=np.zeros((tn.mesh.n_vertices, 2), np.int64),
                   w=np.zeros((tn.mesh.n_vertices, 2)), face=tn.face, bary=tn.bary,
                   step=float(chart.step))
    # rows and columns are not defined around a cone; cut cells are not counted on this route
    grid.info.update(cells=tn.mesh.n_faces, cut_cells=None, rows=None, columns=None,
                     uncovered_fraction=float(max(0.0, 1.0 - tn.mesh.n_faces * chart.step ** 2
                                                  / signed_areas(chart.w, chart.faces).sum())),
                     cone_paths=len(chart.info["paths"]))
    return grid
