"""Film picture: the shaded film coloured by pointwise mean curvature, boundary drawn, and the
principal-curvature difference |k1 - k2| (where the curvature lines of the S-CMC net crowd).

Pointwise curvatures are the per-face shape operators fitted to the vertex normals
(Rusinkiewicz 2004, "Estimating curvatures and their derivatives on triangle meshes"),
averaged to the vertices with area weights.
"""

from __future__ import annotations

import numpy as np

from .triangulation import vertex_normals


def principal_curvatures(x: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-vertex (H, |k1 - k2|) from per-face least-squares second fundamental forms."""
    n = vertex_normals(x, faces)
    p, q = x[faces], n[faces]
    e = np.roll(p, -1, axis=1) - p                     # edges (F, 3, 3)
    dn = np.roll(q, -1, axis=1) - q
    m = np.cross(e[:, 0], -e[:, 2])
    area = 0.5 * np.linalg.norm(m, axis=1)
    nf = m / (2 * area)[:, None]
    u = e[:, 0] / np.linalg.norm(e[:, 0], axis=1)[:, None]
    v = np.cross(nf, u)
    eu, ev = np.einsum("fki,fi->fk", e, u), np.einsum("fki,fi->fk", e, v)
    du, dv = np.einsum("fki,fi->fk", dn, u), np.einsum("fki,fi->fk", dn, v)
    # unknowns (a, b, c): [du dv] = [[a b], [b c]] [eu ev]
    M = np.zeros((len(faces), 6, 3))
    M[:, 0:3, 0], M[:, 0:3, 1] = eu, ev
    M[:, 3:6, 1], M[:, 3:6, 2] = eu, ev
    rhs = np.concatenate([du, dv], axis=1)
    sol = np.linalg.solve(np.einsum("fki,fkj->fij", M, M), np.einsum("fki,fk->fi", M, rhs)[..., None])[..., 0]
    a, b, c = sol.T
    Hf = 0.5 * (a + c)
    Df = np.sqrt((a - c) ** 2 + 4 * b * b)
    w = np.zeros(len(x))
    H = np.zeros(len(x))
    D = np.zeros(len(x))
    for k in range(3):
        np.add.at(w, faces[:, k], area)
        np.add.at(H, faces[:, k], area * Hf)
        np.add.at(D, faces[:, k], area * Df)
    return H / w, D / w


def film_png(path, x: np.ndarray, faces: np.ndarray, boundary_curves, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import cm, colors
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    H, D = principal_curvatures(x, faces)
    # colour limits from the interior: the one-sided estimate on the boundary is biased
    he = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    edges, count = np.unique(he, axis=0, return_counts=True)
    inner = np.ones(len(x), dtype=bool)
    inner[edges[count == 1].ravel()] = False
    fig = plt.figure(figsize=(13, 6), dpi=110)
    light = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    m = np.cross(x[faces[:, 1]] - x[faces[:, 0]], x[faces[:, 2]] - x[faces[:, 0]])
    shade = 0.55 + 0.45 * np.abs(m @ light) / np.linalg.norm(m, axis=1)
    span = np.ptp(x, axis=0).max()
    mid = 0.5 * (x.max(axis=0) + x.min(axis=0))
    for i, (field, label, cmap) in enumerate(((H, "mean curvature H", "coolwarm"),
                                              (D, "|k1 - k2|", "viridis"))):
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        vals = field[faces].mean(axis=1)
        lo, hi = np.percentile(field[inner] if inner.any() else field, [1, 99])
        if hi - lo < 1e-12 * max(1.0, abs(hi)):
            lo, hi = lo - 1e-6 * max(1.0, abs(lo)), hi + 1e-6 * max(1.0, abs(hi))
        norm = colors.Normalize(lo, hi)
        rgb = plt.get_cmap(cmap)(norm(vals))[:, :3] * shade[:, None]
        ax.add_collection3d(Poly3DCollection(x[faces], facecolors=rgb, edgecolors="none"))
        for c in boundary_curves:
            loop = np.vstack([c, c[:1]])
            ax.plot(loop[:, 0], loop[:, 1], loop[:, 2], color="k", lw=1.5)
        for k in range(3):
            getattr(ax, f"set_{'xyz'[k]}lim")(mid[k] - span / 2, mid[k] + span / 2)
        ax.set_box_aspect((1, 1, 1))
        ax.set_title(label)
        fig.colorbar(cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax, shrink=0.6)
    fig.suptitle(title)
    fig.savefig(path, format="png")
    plt.close(fig)
