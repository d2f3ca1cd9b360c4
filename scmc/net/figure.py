"""PNG preview of the mesh route: the net on the input with its umbilics, and the S-CMC
coloured by its distance to the input (matplotlib, Agg). A whole film hung on fixed wires is
drawn as it will be built: the film and its net up to the wires, the S-CMC cut at their walls."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

import numpy as np

from ..preview import equal_axes_3d

if TYPE_CHECKING:
    from ..clipping import Clipping, WireSet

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
    to the film, the fold faces (mixed node signs, types A–E) outlined. Equal axes.

    A mesh with fixed wires (``meta.wires``) is solved a row of cells past them: the left panel
    then colours the film's own triangles only (not the band beyond the wires), draws the wires
    in black and the net lighter past them; the right one draws the panels cut at the wires'
    walls (:func:`scmc.clipping.clip_at_wires`), the edge beams in black, and gives the wires'
    distance to the S-CMC before and after the fit and the film's covered fraction."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..clipping import clip_at_wires, wires_from_meta

    mesh = res.mesh
    wires = wires_from_meta(mesh.meta)
    clip = None if wires is None else clip_at_wires(mesh.vertices, mesh.faces, mesh.edges, wires)
    fig = plt.figure(figsize=(14, 6.4))
    _film_in_plan(fig.add_subplot(1, 2, 1), res, wires)
    _scmc_by_distance(fig, fig.add_subplot(1, 2, 2, projection="3d"), res, clip)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(path, dpi=110, format="png")   # the caller stages the file
    plt.close(fig)


def _film_in_plan(ax: Any, res: Any, wires: WireSet | None) -> None:
    """The left panel: the film's triangles by the sign of K, the net, the umbilics, the wires."""
    from matplotlib.collections import LineCollection, PolyCollection

    wc, H, units = res.route.whole_chart, res.route.cmc.H_mean, res.mesh.units
    surf = wc.chart.surf
    film = surf.n_faces if wc.band is None else wc.band.film_faces   # the film's faces come first
    K = (H ** 2 - np.abs(wc.chart.curv.hopf) ** 2)[:film]
    E = np.column_stack(_plan_axes(surf.vertices))
    P = surf.vertices @ E
    colours = np.where(K[:, None] > 0, [[0.98, 0.80, 0.72, 1]], [[0.72, 0.82, 0.98, 1]])
    ax.add_collection(PolyCollection(P[surf.faces[:film]], facecolors=colours, edgecolors="none"))
    pts = (res.net.points / H) @ E
    qm = res.route.grid.mesh
    outline = None if wires is None else (wires.outline - _origin(res)) @ E
    for fam, col in ((1, "tab:red"), (2, "black")):
        inside, beyond = _split_at(pts[qm.edges[qm.family == fam]], outline)
        ax.add_collection(LineCollection(inside, colors=col, linewidths=0.5))
        if len(beyond):
            ax.add_collection(LineCollection(beyond, colors=col, linewidths=0.4, alpha=0.25))
    for w in () if wires is None else wires.wires:
        W = (w.points - _origin(res)) @ E
        ax.plot(*(np.vstack([W, W[:1]]) if w.closed else W).T, color="k", lw=2.5, zorder=4)
    for um in res.route.umbilics:
        p = um.position @ E
        ax.scatter(*p, color="magenta", s=140, marker="*", zorder=5)
        ax.annotate(f"order {um.order}\n(valence {um.valence})", p, xytext=(6, 6),
                    textcoords="offset points", fontsize=8, color="purple")
    ax.set_aspect("equal")
    ax.autoscale()
    A = surf.face_areas[:film]
    n_neg = float(np.sum(A[K < 0]) / A.sum())
    extra = "" if wires is None else "\nK on the film only; fixed wires black, the net past them pale"
    ax.set_title(f"film in plan: fitted K > 0 (red) / K < 0 (blue: {100 * n_neg:.0f} % of the area)\n"
                 f"net of {qm.n_faces} cells (red family 1, black family 2); umbilics: stars{extra}",
                 fontsize=9)
    ax.set_xlabel(f"[{units}]")


def _scmc_by_distance(fig: Any, ax2: Any, res: Any, clip: Clipping | None) -> None:
    """The right panel: the S-CMC's panels (cut at the wires when ``clip``) by their distance to
    the film, the fold faces outlined, the edge beams."""
    import matplotlib
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from ..folds import FACE_TYPES, face_types

    mesh, units = res.mesh, res.mesh.units
    X = mesh.vertices
    dev = res.route.distance[mesh.faces].mean(axis=1)
    norm = matplotlib.colors.Normalize(0.0, float(max(res.route.distance.max(), 1e-300)))
    types = face_types(res.route.grid.mesh, mesh.curvature_sign)
    fold = types >= 2
    if clip is None:
        polys, face = X[mesh.faces], np.arange(mesh.n_faces)
    else:
        polys, face = [p.polygon for p in clip.panels], np.array([p.face for p in clip.panels])
    ax2.add_collection3d(Poly3DCollection(polys, facecolors=plt.cm.viridis(norm(dev[face])),
                                          edgecolors=np.where(fold[face, None], [[1, 0.1, 0.6, 1]],
                                                              [[0, 0, 0, 0.4]]),
                                          linewidths=np.where(fold[face], 1.2, 0.15)))
    for beam in () if clip is None else clip.edge_beams:
        ax2.plot(*beam.points.T, color="k", lw=2.5)
    fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap="viridis"), ax=ax2, shrink=0.6, pad=0.1,
                 label=f"distance to the film [{units}]")
    equal_axes_3d(ax2, X if clip is None else np.vstack(polys))
    ax2.view_init(35, -60)
    d = mesh.meta["distance_to_input"]
    counts = ", ".join(f"{FACE_TYPES[k]} {int(n)}" for k, n in
                       enumerate(np.bincount(types[face], minlength=6)) if k >= 2 and n)
    ax2.set_title(f"S-CMC (t = {mesh.t:.7g}): max distance {d['max']:.3g} {units} = "
                  f"{100 * d['max_over_span']:.3g} % of the span\nfold faces outlined in magenta: "
                  f"{counts or 'none'}" + ("" if clip is None else _wire_line(mesh)), fontsize=9)
    for a in ("x", "y", "z"):
        getattr(ax2, f"set_{a}label")(f"{a} [{units}]")


def _wire_line(mesh: Any) -> str:
    """The title's lines on the wires: the film's covered fraction and each wire's largest
    distance to the S-CMC before → after the fit (``meta.net.wire_fit``) with the fit's goal."""
    net = mesh.meta["net"]
    fit = net.get("wire_fit") or {}
    scale, unit = (1000.0, "mm") if mesh.units == "m" else (1.0, mesh.units)   # wires sit mm off
    rows = [f"{w['name']}: " + ("" if w["before_max"] is None else f"{scale * w['before_max']:.3g} → ")
            + f"{scale * w['after_max']:.3g}" for w in fit.get("wires", [])]
    goal = f" (goal {scale * fit['tolerance_over_span'] * fit['span']:.3g})" if fit else ""
    covered = 100 * (1 - net["uncovered_fraction"])
    return (f"\npanels cut at the wires, edge beams black; film covered {covered:.2f} %\n"
            f"wires to the S-CMC [{unit}], before → after the fit{goal}: "
            f"{', '.join(rows) or 'not recorded'}")


def _origin(res: Any) -> np.ndarray:
    """The input's local origin: the mesh file (and its wires) are placed back by it, the film
    and its net are not."""
    return np.asarray(res.route.surface.info.get("origin", np.zeros(3)), float)


def _split_at(segments: np.ndarray, outline: np.ndarray | None) -> tuple[list, list]:
    """Plan segments (S, 2, 2) cut by the film's outline (M, 2): the parts inside, the parts
    beyond (all inside when there is no outline)."""
    if outline is None:
        return segments, []
    import shapely

    lines = shapely.linestrings(segments)
    # a hair wider, so that net lines along a sliding side (on the outline) count as inside
    region = shapely.Polygon(outline).buffer(1e-9 * float(np.ptp(outline, axis=0).max()))
    return _segments(shapely.intersection(lines, region)), _segments(shapely.difference(lines, region))


def _segments(geoms: np.ndarray) -> list[np.ndarray]:
    """The polylines of shapely line geometries (empty and multi-part ones included)."""
    import shapely

    parts = shapely.get_parts(geoms)
    parts = parts[shapely.get_type_id(parts) == 1]         # LineStrings: not a touching point
    xy, part = shapely.get_coordinates(parts, return_index=True)
    cuts = np.flatnonzero(np.diff(part)) + 1
    return [] if not len(xy) else np.split(xy, cuts)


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
