"""PNG preview of the mesh route: the net on the input with its umbilics, and the S-CMC
coloured by its distance to the input (matplotlib, Agg)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from ..preview import equal_axes_3d

MAX_TRIANGLES = 30000       # the input is drawn from a subsample above this


def write_mesh_net_preview(res: Any, path: str | os.PathLike) -> None:
    """Two panels from a mesh route's :class:`~scmc.solution.Solution` ``res``."""
    if res.route.whole_chart is not None:
        return write_whole_film_preview(res, path)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    surf, mesh = res.route.surface, res.mesh
    H = res.route.cmc.H_mean
    units = mesh.units
    fig = plt.figure(figsize=(13, 6.2))
    light_dir = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])

    ax = fig.add_subplot(1, 2, 1, projection="3d")
    F = surf.faces if surf.n_faces <= MAX_TRIANGLES else \
        surf.faces[:: int(np.ceil(surf.n_faces / MAX_TRIANGLES))]
    P = surf.vertices[F]
    nrm = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    shade = plt.cm.Greys(0.15 + 0.35 * np.clip(nrm @ light_dir, 0, 1))
    ax.add_collection3d(Poly3DCollection(P, facecolors=shade, edgecolors="none", alpha=0.6))
    pts = res.net.points / H
    qm = res.route.grid.mesh
    for fam, col in ((1, "tab:red"), (2, "black")):
        ax.add_collection3d(Line3DCollection(pts[qm.edges[qm.family == fam]], colors=col,
                                             linewidths=0.7))
    for um in res.route.umbilics:
        ax.scatter(*um.position, color="magenta", s=60, marker="*", depthshade=False)
    sing = np.nonzero(~qm.is_boundary_vertex & (qm.valence != 4))[0]
    if len(sing):
        ax.scatter(*pts[sing].T, facecolors="none", edgecolors="tab:green", s=90, depthshade=False)
    view = nrm.mean(axis=0)
    view3d = (30.0, float(np.degrees(np.arctan2(view[1], view[0]))) - 35)
    ax.view_init(*view3d)
    equal_axes_3d(ax, surf.vertices)
    umb = ", ".join(f"order {u.order}" for u in res.route.umbilics) or "none"
    ax.set_title(f"net on the input ({surf.n_faces} triangles): {qm.n_faces} cells, "
                 f"step {res.route.grid.step:.4g}\nred family 1, black family 2; umbilics (magenta "
                 f"stars): {umb}; singular nodes circled", fontsize=9)

    ax2 = fig.add_subplot(1, 2, 2, projection="3d")
    X = mesh.vertices
    Q = X[mesh.faces]
    dev = res.route.distance[mesh.faces].mean(axis=1)
    norm = matplotlib.colors.Normalize(0.0, float(max(res.route.distance.max(), 1e-300)))
    ax2.add_collection3d(Poly3DCollection(Q, facecolors=plt.cm.viridis(norm(dev)),
                                          edgecolors="k", linewidths=0.2))
    fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap="viridis"), ax=ax2, shrink=0.6, pad=0.1,
                 label=f"distance to the input surface [{units}]")
    ax2.view_init(*view3d)
    equal_axes_3d(ax2, X)
    d = mesh.meta["distance_to_input"]
    ax2.set_title(f"S-CMC M+ (t = {mesh.t:.7g}), placed by similarity\nmax distance "
                  f"{d['max']:.3g} {units} = {100 * d['max_over_span']:.3g} % of the span",
                  fontsize=9)
    for a in (ax, ax2):
        a.set_xlabel(f"x [{units}]")
        a.set_ylabel(f"y [{units}]")
        a.set_zlabel(f"z [{units}]")
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")   # the caller stages the file
    plt.close(fig)


def write_whole_film_preview(res: Any, path: str | os.PathLike) -> None:
    """The whole-film route: (left) the film in plan, coloured by the sign of the fitted
    K = H² − |q|², with the net and its umbilics; (right) the S-CMC coloured by its distance
    to the film, the fold faces (mixed node signs, types A–E) outlined. Equal axes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PolyCollection
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from ..folds import FACE_TYPES, face_types

    wc, mesh = res.route.whole_chart, res.mesh
    H = res.route.cmc.H_mean
    units = mesh.units
    surf = wc.chart.surf
    K = H ** 2 - np.abs(wc.chart.curv.hopf) ** 2
    fig = plt.figure(figsize=(14, 6.4))
    ax = fig.add_subplot(1, 2, 1)
    e1, e2 = _plan_axes(surf.vertices)
    P = surf.vertices @ np.column_stack([e1, e2])
    colours = np.where(K[:, None] > 0, [[0.98, 0.80, 0.72, 1]], [[0.72, 0.82, 0.98, 1]])
    ax.add_collection(PolyCollection(P[surf.faces], facecolors=colours, edgecolors="none"))
    pts = (res.net.points / H) @ np.column_stack([e1, e2])
    qm = res.route.grid.mesh
    for fam, col in ((1, "tab:red"), (2, "black")):
        ax.add_collection(LineCollection(pts[qm.edges[qm.family == fam]], colors=col, linewidths=0.5))
    for um in res.route.umbilics:
        p = um.position @ np.column_stack([e1, e2])
        ax.scatter(*p, color="magenta", s=140, marker="*", zorder=5)
        ax.annotate(f"order {um.order}\n(valence {um.valence})", p, xytext=(6, 6),
                    textcoords="offset points", fontsize=8, color="purple")
    ax.set_aspect("equal")
    ax.autoscale()
    n_neg = float(np.sum(surf.face_areas[K < 0]) / surf.face_areas.sum())
    ax.set_title(f"film in plan: fitted K > 0 (red) / K < 0 (blue: {100 * n_neg:.0f} % of the area)\n"
                 f"net of {qm.n_faces} cells (red family 1, black family 2); umbilics: stars",
                 fontsize=9)
    ax.set_xlabel(f"[{units}]")
    ax2 = fig.add_subplot(1, 2, 2, projection="3d")
    X = mesh.vertices
    dev = res.route.distance[mesh.faces].mean(axis=1)
    norm = matplotlib.colors.Normalize(0.0, float(max(res.route.distance.max(), 1e-300)))
    types = face_types(qm, mesh.curvature_sign)
    fold = types >= 2
    ax2.add_collection3d(Poly3DCollection(X[mesh.faces], facecolors=plt.cm.viridis(norm(dev)),
                                          edgecolors=np.where(fold[:, None], [[1, 0.1, 0.6, 1]],
                                                              [[0, 0, 0, 0.4]]),
                                          linewidths=np.where(fold, 1.2, 0.15)))
    fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap="viridis"), ax=ax2, shrink=0.6, pad=0.1,
                 label=f"distance to the film [{units}]")
    equal_axes_3d(ax2, X)
    ax2.view_init(35, -60)
    d = mesh.meta["distance_to_input"]
    counts = ", ".join(f"{FACE_TYPES[k]} {int(n)}" for k, n in enumerate(np.bincount(types, minlength=6))
                       if k >= 2 and n)
    ax2.set_title(f"S-CMC (t = {mesh.t:.7g}): max distance {d['max']:.3g} {units} = "
                  f"{100 * d['max_over_span']:.3g} % of the span\nfold faces outlined in magenta: "
                  f"{counts or 'none'}", fontsize=9)
    for a in ("x", "y", "z"):
        getattr(ax2, f"set_{a}label")(f"{a} [{units}]")
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(path, dpi=110, format="png")   # the caller stages the file
    plt.close(fig)


def _plan_axes(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two orthonormal axes of the film's best plane (x and y when it is horizontal)."""
    _, _, Vt = np.linalg.svd(X - X.mean(axis=0), full_matrices=False)
    n = Vt[2] if Vt[2][2] >= 0 else -Vt[2]
    if abs(n[2]) > 0.9:
        e1 = np.array([1.0, 0, 0]) - n[0] * n
    else:
        e1 = Vt[0]
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)
