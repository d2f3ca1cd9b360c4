"""The quad net: the integer grid of step ε in the isothermic chart w, mapped onto the input.

Grid nodes are located in the chart's triangles (barycentric coordinates, so the nodes lie on
the input triangulation); a grid cell belongs to the net when its four corners and its centre
lie in the chart's image. Curvature-line sides of the boundary are grid lines exactly (they
were rounded in :func:`scmc.net.isothermic.round_sides`), so cells along them are whole; along
other boundaries (fixed wires) the cut cells are dropped and their count and area reported.
Edges along u follow e1, the principal direction of the larger curvature: family 1.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import SCMCError
from ..mesh import QuadMesh
from .isothermic import IsothermicChart, signed_areas
from .trisurface import TriSurface


@dataclass
class GridNet:
    """A net in chart coordinates: quads over grid indices and where its nodes fall."""

    mesh: QuadMesh
    ij: np.ndarray               # (V, 2) integer grid indices
    w: np.ndarray                # (V, 2) chart coordinates origin + ε·ij
    face: np.ndarray             # (V,) input triangle containing each node
    bary: np.ndarray             # (V, 3) barycentric coordinates in it
    step: float
    info: dict = field(default_factory=dict)

    def interpolate(self, surf: TriSurface, values: np.ndarray) -> np.ndarray:
        """Per-vertex ``values`` of the input interpolated at the net's nodes."""
        tri = surf.faces[self.face]
        return np.einsum("vk,vk...->v...", self.bary, values[tri])


def locate(surf: TriSurface, w: np.ndarray, points: np.ndarray, tol: float
           ) -> tuple[np.ndarray, np.ndarray]:
    """Triangle index (−1 outside) and barycentric coordinates of chart points; points within
    ``tol`` of the image's boundary are snapped onto it (nodes on the curvature-line sides)."""
    from matplotlib.tri import Triangulation

    tri = Triangulation(w[:, 0], w[:, 1], surf.faces)
    face = tri.get_trifinder()(points[:, 0], points[:, 1]).astype(np.int64)
    miss = np.nonzero(face < 0)[0]
    if len(miss):
        be = surf.boundary_edges
        a, b = w[be[:, 0]], w[be[:, 1]]
        ab = b - a
        p = points[miss][:, None, :]
        s = np.clip(np.einsum("mbk,bk->mb", p - a[None], ab) / np.sum(ab * ab, 1)[None], 0, 1)
        foot = a[None] + s[..., None] * ab[None]
        d = np.linalg.norm(p - foot, axis=2)
        k = np.argmin(d, axis=1)
        near = d[np.arange(len(miss)), k] <= tol
        # the triangle owning each boundary edge
        key = be[:, 0] * surf.n_vertices + be[:, 1]
        F = surf.faces
        hk = (F.ravel() * surf.n_vertices + np.roll(F, -1, axis=1).ravel())
        order = np.argsort(hk)
        owner = order[np.searchsorted(hk[order], key)] // 3
        face[miss[near]] = owner[k[near]]
        points = points.copy()
        points[miss[near]] = foot[np.arange(len(miss)), k][near]
    bary = np.zeros((len(points), 3))
    ok = face >= 0
    t = w[surf.faces[face[ok]]]
    T = np.stack([t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]], axis=2)      # (n, 2, 2)
    lam = np.linalg.solve(T, (points[ok] - t[:, 0])[..., None])[..., 0]
    bary[ok] = np.column_stack([1 - lam.sum(1), lam])
    bary[ok] = np.clip(bary[ok], 0.0, 1.0)
    bary[ok] /= bary[ok].sum(1)[:, None]
    return face, bary


def grid_net(surf: TriSurface, chart: IsothermicChart) -> GridNet:
    """Cells of the integer grid (step and origin of the rounded chart) inside its image."""
    eps, w = chart.step, chart.w
    if eps is None:
        raise ValueError("round the chart to a step first (round_sides)")
    o = chart.origin
    lo = np.floor((w.min(0) - o) / eps + 1e-9).astype(int)
    hi = np.ceil((w.max(0) - o) / eps - 1e-9).astype(int)
    ni, nj = hi - lo + 1
    if ni * nj > 4_000_000:
        raise SCMCError(f"step {eps:.4g} gives {ni} x {nj} grid lines: too fine for this surface")
    I, J = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1), indexing="ij")
    ij = np.stack([I.ravel(), J.ravel()], axis=1)
    nodes = o + eps * ij
    tol = 1e-7 * eps
    face, bary = locate(surf, w, nodes, tol)
    inside = (face >= 0).reshape(ni, nj)
    centres = o + eps * (np.stack([I[:-1, :-1].ravel(), J[:-1, :-1].ravel()], 1) + 0.5)
    cface, _ = locate(surf, w, centres, tol)
    cell = inside[:-1, :-1] & inside[1:, :-1] & inside[1:, 1:] & inside[:-1, 1:] \
        & (cface >= 0).reshape(ni - 1, nj - 1)
    if not cell.any():
        raise SCMCError(f"no grid cell of step {eps:.4g} fits inside the surface "
                        f"(its chart spans {np.ptp(w[:, 0]):.4g} x {np.ptp(w[:, 1]):.4g}); "
                        "choose a smaller step or more cells")
    idx = np.arange(ni * nj).reshape(ni, nj)
    ci, cj = np.nonzero(cell)
    quads = np.stack([idx[ci, cj], idx[ci + 1, cj], idx[ci + 1, cj + 1], idx[ci, cj + 1]], axis=1)
    used = np.unique(quads)
    remap = np.full(ni * nj, -1, np.int64)
    remap[used] = np.arange(len(used))
    quads = remap[quads]
    e_u = np.unique(np.sort(quads[:, [0, 1]], 1), axis=0)
    e_u = np.unique(np.r_[e_u, np.sort(quads[:, [3, 2]], 1)], axis=0)
    e_v = np.unique(np.r_[np.sort(quads[:, [1, 2]], 1), np.sort(quads[:, [0, 3]], 1)], axis=0)
    edges = np.r_[e_u, e_v]
    family = np.r_[np.ones(len(e_u), np.int64), np.full(len(e_v), 2, np.int64)]
    mesh = QuadMesh(len(used), quads, edges, family)
    net = GridNet(mesh=mesh, ij=ij[used], w=nodes[used], face=face[used], bary=bary[used],
                  step=float(eps))
    # Cells cut by a boundary that is not a curvature line: how many, how much area.
    partial = (inside[:-1, :-1] | inside[1:, :-1] | inside[1:, 1:] | inside[:-1, 1:]) & ~cell
    area_w = float(signed_areas(w, surf.faces).sum())
    net.info.update(cells=int(cell.sum()), cut_cells=int(partial.sum()),
                    chart_area=area_w, net_area=float(cell.sum() * eps ** 2),
                    uncovered_fraction=float(max(0.0, 1.0 - cell.sum() * eps ** 2 / area_w)),
                    rows=int(np.ptp(net.ij[:, 0])), columns=int(np.ptp(net.ij[:, 1])))
    return net

