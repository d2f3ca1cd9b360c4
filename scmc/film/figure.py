"""Film picture, on equal axes, of what is true of the film: its mean curvature averaged over
discs, the sign of its Gauss curvature K, and the principal-curvature difference |k1 - k2|
(where the curvature lines of the S-CMC net crowd; zero at the umbilics).

The disc-averaged H is the one the mesh route's CMC test reads (:func:`scmc.net.curvature.
cmc_report`): ⟨Σ ∇A, Σ ∇V⟩ / (2 |Σ ∇V|²) over the interior vertices within ρ of each vertex,
exact on a discrete CMC for any ρ. A pointwise estimate is not: the per-face shape operators
fitted to the vertex normals (Rusinkiewicz 2004) vary by tens of percent on a film that is
CMC to 1e-12, so they give only the sign of K = H² − (k1 − k2)²/4 and |k1 − k2|, whose scale
is the curvature itself.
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


def disc_mean_curvature(x: np.ndarray, faces: np.ndarray, H: np.ndarray, D: np.ndarray
                        ) -> tuple[np.ndarray, float]:
    """(V,) H averaged over the disc of radius ρ about every interior vertex (NaN on the
    boundary) from the discrete CMC condition, and ρ (as the CMC test chooses it)."""
    from ..net.curvature import disc_mean_curvatures, disc_radius

    he = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    edges, count = np.unique(he, axis=0, return_counts=True)
    interior = np.ones(len(x), dtype=bool)
    interior[edges[count == 1].ravel()] = False
    kappa = float(np.median(np.hypot(H, D / 2)[interior])) if interior.any() else 0.0
    h = float(np.mean(np.linalg.norm(x[edges[:, 1]] - x[edges[:, 0]], axis=1)))
    rho = disc_radius(kappa, h)
    centres = np.nonzero(interior)[0]
    out = np.full(len(x), np.nan)
    if len(centres):
        out[centres] = disc_mean_curvatures(x, faces, interior, centres, rho)
    return out, rho


def film_png(path, x: np.ndarray, faces: np.ndarray, boundary_curves, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import cm, colors
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    H, D = principal_curvatures(x, faces)
    Hd, rho = disc_mean_curvature(x, faces, H, D)
    known = np.isfinite(Hd)
    mid_H = float(np.median(Hd[known])) if known.any() else 0.0
    spread = float(np.max(np.abs(Hd[known] - mid_H))) if known.any() else 0.0
    # the colour range is ±1 % of H, so a film that is CMC to 1e-12 reads as one colour
    band = 0.01 * max(abs(mid_H), 1e-300)
    K = np.sign(H ** 2 - D ** 2 / 4)
    fig = plt.figure(figsize=(18, 6), dpi=100)
    light = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    m = np.cross(x[faces[:, 1]] - x[faces[:, 0]], x[faces[:, 2]] - x[faces[:, 0]])
    shade = 0.55 + 0.45 * np.abs(m @ light) / np.linalg.norm(m, axis=1)
    span = np.ptp(x, axis=0).max()
    mid = 0.5 * (x.max(axis=0) + x.min(axis=0))
    dmax = float(np.percentile(D, 99)) or 1.0
    within = f"{100 * spread / abs(mid_H):.2g} %" if mid_H else f"{spread:.1e}"
    panels = ((np.where(known, Hd, mid_H), f"H averaged over discs of radius {rho:.3g}:\n"
               f"{mid_H:.6g}, within {within} everywhere (colours: ±1 %)", "plasma",
               colors.Normalize(mid_H - band, mid_H + band)),
              (K, "sign of K: red K > 0 (synclastic), blue K < 0", "coolwarm",
               colors.Normalize(-1.5, 1.5)),
              (D, "|k1 - k2| (0 at the umbilics)", "viridis", colors.Normalize(0.0, dmax)))
    for i, (field, label, cmap, norm) in enumerate(panels):
        ax = fig.add_subplot(1, 3, i + 1, projection="3d")
        vals = field[faces].mean(axis=1)
        rgb = plt.get_cmap(cmap)(norm(vals))[:, :3] * shade[:, None]
        ax.add_collection3d(Poly3DCollection(x[faces], facecolors=rgb, edgecolors="none"))
        for c in boundary_curves:
            loop = np.vstack([c, c[:1]])
            ax.plot(loop[:, 0], loop[:, 1], loop[:, 2], color="k", lw=1.5)
        for k in range(3):
            getattr(ax, f"set_{'xyz'[k]}lim")(mid[k] - span / 2, mid[k] + span / 2)
        ax.set_box_aspect((1, 1, 1))
        ax.set_title(label, fontsize=10)
        if i != 1:
            fig.colorbar(cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax, shrink=0.6)
    fig.suptitle(title)
    fig.savefig(path, format="png")
    plt.close(fig)
