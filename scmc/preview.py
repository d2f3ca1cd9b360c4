"""PNG previews: the S-CMC mesh and its circle packing on the sphere (matplotlib, Agg)."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .layout import SphereLayout
    from .scmc_mesh import SCMCMesh
    from .odcp import Packing
    from .solution import Solution

MAX_CIRCLE_PAIRS = 4000     # above this only the central part of the packing is drawn
MAX_FACES_3D = 6000         # above this the 3-D view shows every k-th row of faces


def equal_axes_3d(ax, X: np.ndarray) -> None:
    """One scale on all three axes of a 3-D plot, centred on the points X (matplotlib would
    stretch each axis to its own range and distort the gridshell)."""
    lo, hi = X.min(axis=0), X.max(axis=0)
    mid, half = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1, 1, 1))


def _view_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = normal / np.linalg.norm(normal)
    helper = np.array([0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(helper, n)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def circle_polylines(centres: np.ndarray, radii: np.ndarray, samples: int = 48) -> np.ndarray:
    """Points (n, samples, 3) of the spherical circles of given centres and radii."""
    c = centres / np.linalg.norm(centres, axis=1)[:, None]
    helper = np.where(np.abs(c[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    e1 = np.cross(helper, c)
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(c, e1)
    phi = np.linspace(0, 2 * np.pi, samples)
    cr, sr = np.cos(radii)[:, None, None], np.sin(radii)[:, None, None]
    ring = np.cos(phi)[None, :, None] * e1[:, None, :] + np.sin(phi)[None, :, None] * e2[:, None, :]
    return cr * c[:, None, :] + sr * ring


def write_preview(sol: Solution, path: str | os.PathLike) -> None:
    """Two panels: M (a deviation map where the smooth surface is known) and the ODCP."""
    write_mesh_preview(sol.mesh, sol.layout, sol.odcp.packing, path, deviation=sol.deviation,
                       solver_note=f"Newton {sol.odcp.iterations} it.")


def write_mesh_preview(mesh: SCMCMesh, lay: SphereLayout, od: Packing, path: str | os.PathLike,
                       solver_note: str, deviation: np.ndarray | None = None, packing_note: str = "",
                       view: np.ndarray | None = None,
                       view3d: tuple[float, float] | None = None) -> None:
    """Two panels: M with family-coloured edges, and the circle packing ``od`` laid out as
    ``lay``; ``solver_note`` says how it was solved (in the packing panel's title)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(13, 6.2))
    _mesh_panel(fig, mesh, deviation, view3d)
    _packing_panel(fig.add_subplot(1, 2, 2), lay, od, view, packing_note,
                   f"{solver_note}, closure {lay.closure:.1e}")
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")   # the caller stages the file (scmc.staging)
    plt.close(fig)


def _shown_faces(faces: np.ndarray) -> np.ndarray:
    """All faces, or every k-th row of them above :data:`MAX_FACES_3D`."""
    return faces if len(faces) <= MAX_FACES_3D else faces[:: int(np.ceil(len(faces) / MAX_FACES_3D))]


def _mesh_panel(fig, mesh: SCMCMesh, deviation: np.ndarray | None,
                view3d: tuple[float, float] | None) -> None:
    """Left panel: the faces of M (a deviation map where the smooth surface is known, shaded
    otherwise) and its edges by family, on equal axes."""
    import matplotlib
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    X = np.asarray(mesh.vertices)
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    P = X[_shown_faces(mesh.faces)]
    nrm = np.cross(P[:, 2] - P[:, 0], P[:, 3] - P[:, 1])
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    view_dir = nrm.mean(axis=0)
    if deviation is not None:
        # Deviation map: distance of M to the smooth surface, averaged on each face.
        dev = np.asarray(deviation)[_shown_faces(mesh.faces)].mean(axis=1)
        norm = matplotlib.colors.Normalize(0.0, float(np.max(deviation)))
        colours = plt.cm.viridis(norm(dev))
        sm = plt.cm.ScalarMappable(norm=norm, cmap="viridis")
        fig.colorbar(sm, ax=ax, shrink=0.6, pad=0.1,
                     label=f"distance to the smooth surface [{mesh.units}]")
    else:
        light = np.clip(nrm @ np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8]), 0, 1)
        colours = plt.cm.Blues(0.35 + 0.5 * light)
    ax.add_collection3d(Poly3DCollection(P, facecolors=colours, edgecolors="none", alpha=0.95))
    if view3d is None:
        view3d = (20.0, float(np.degrees(np.arctan2(view_dir[1], view_dir[0]))) - 35)
    ax.view_init(elev=view3d[0], azim=view3d[1])
    if len(mesh.edges) <= 4 * MAX_FACES_3D:
        for fam, col in ((1, "tab:red"), (2, "black")):
            seg = X[mesh.edges[mesh.family == fam]]
            ax.add_collection3d(Line3DCollection(seg, colors=col, linewidths=0.6))
    equal_axes_3d(ax, X)
    src = mesh.meta.get("source", {})
    ax.set_title(f"S-CMC mesh ({src.get('surface', 'surface')}), {mesh.n_faces} faces, "
                 f"t = {mesh.t:.6g}\nedges: red family 1, black family 2", fontsize=9)
    ax.set_xlabel(f"x [{mesh.units}]")
    ax.set_ylabel(f"y [{mesh.units}]")
    ax.set_zlabel(f"z [{mesh.units}]")


def _front_centres(vc: np.ndarray, fc: np.ndarray, view: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the vertex and face centres drawn: the front of the sphere seen from
    ``view`` (unit), and at most about :data:`MAX_CIRCLE_PAIRS` of them around its centre."""
    keep_v = np.nonzero(vc @ view > 0.25)[0]
    keep_f = np.nonzero(fc @ view > 0.25)[0]
    if len(keep_v) + len(keep_f) > MAX_CIRCLE_PAIRS:
        vn, fn = view / np.linalg.norm(view), view / np.linalg.norm(view)
        radius = np.sort(np.arccos(np.clip(vc @ vn, -1, 1)))[MAX_CIRCLE_PAIRS // 2]
        keep_v = np.nonzero(np.arccos(np.clip(vc @ vn, -1, 1)) <= radius)[0]
        keep_f = np.nonzero(np.arccos(np.clip(fc @ fn, -1, 1)) <= radius)[0]
    return keep_v, keep_f


def _packing_panel(ax2, lay: SphereLayout, od: Packing, view: np.ndarray | None, packing_note: str,
                   solver_note: str) -> None:
    """Right panel: both circles of every vertex and face pair, seen from ``view``."""
    from matplotlib.collections import LineCollection

    vc, fc = lay.vertex_centres.astype(float), lay.face_centres.astype(float)
    if view is None:
        view = vc.mean(axis=0)
    view = np.asarray(view, float) / np.linalg.norm(view)
    e1, e2 = _view_basis(view)
    keep_v, keep_f = _front_centres(vc, fc, view)
    for centres, radii, col, lw in (
            (vc[keep_v], od.R_vertex[keep_v], "tab:blue", 0.5), (vc[keep_v], od.r_vertex[keep_v], "tab:blue", 0.3),
            (fc[keep_f], od.R_face[keep_f], "tab:orange", 0.5), (fc[keep_f], od.r_face[keep_f], "tab:orange", 0.3)):
        pts = circle_polylines(centres, np.asarray(radii, float))
        ax2.add_collection(LineCollection(np.stack([pts @ e1, pts @ e2], axis=-1), colors=col, linewidths=lw))
    allp = np.concatenate([vc[keep_v], fc[keep_f]])
    xy = np.stack([allp @ e1, allp @ e2], axis=-1)
    pad = 0.05 * np.ptp(xy, axis=0).max()
    ax2.set_xlim(xy[:, 0].min() - pad, xy[:, 0].max() + pad)
    ax2.set_ylim(xy[:, 1].min() - pad, xy[:, 1].max() + pad)
    ax2.set_aspect("equal")
    ax2.set_xticks([])
    ax2.set_yticks([])
    part = "" if len(keep_v) == len(vc) else f" ({len(keep_v)} of {len(vc)} vertex pairs shown)"
    ax2.set_title(f"orthogonal double circle packing on S²{packing_note}{part}\nblue: vertex pairs (R, r), "
                  f"orange: face pairs; {solver_note}", fontsize=9)
