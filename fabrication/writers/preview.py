"""PNG preview of the gridshell: beams coloured by family, glass panels translucent (Agg)."""

from __future__ import annotations

import os

import numpy as np

from scmc.scmc_mesh import SCMCMesh

from ..style import GLASS_ALPHA, KINDS, beam_kind


def write_preview(mesh: SCMCMesh, panels: np.ndarray | list[np.ndarray], path: str | os.PathLike,
                  lines: np.ndarray | None = None) -> None:
    """Render the M edges (beam lines) by family and the panel polygons ``panels`` (F, n, 3,
    or a list of (n, 3)); ``lines`` (E, 2, 3) replace the edges when given (the kept parts
    of a gridshell cut at its wires, NaN where none)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    from scmc.preview import equal_axes_3d

    V = mesh.vertices
    fig = plt.figure(figsize=(8, 6), dpi=120)
    ax = fig.add_subplot(projection="3d")
    ax.add_collection3d(Poly3DCollection(panels, facecolors=KINDS["panel"].preview, edgecolors="none",
                                         alpha=GLASS_ALPHA))
    for fam in (1, 2):
        colour = KINDS[beam_kind(fam)].preview
        segments = V[mesh.edges] if lines is None else lines
        sel = segments[(mesh.family == fam) & np.isfinite(segments).all(axis=(1, 2))]
        ax.add_collection3d(Line3DCollection(sel, colors=colour, linewidths=1.2,
                                             label=f"family {fam} beams"))
    equal_axes_3d(ax, V)
    # look at the glass side (G points outwards), a little from above
    g = mesh.gauss.mean(axis=0)
    ax.view_init(elev=25, azim=float(np.degrees(np.arctan2(g[1], g[0]))) - 35)
    ax.set_xlabel(f"x [{mesh.units}]")
    ax.set_ylabel(f"y [{mesh.units}]")
    ax.set_zlabel(f"z [{mesh.units}]")
    ax.legend(loc="upper left")
    if lines is None:
        ax.set_title(f"S-CMC gridshell: {mesh.n_edges} beams, {mesh.n_vertices} nodes, "
                     f"{mesh.n_faces} panels")
    else:
        ax.set_title(f"S-CMC gridshell cut at its wires: {len(panels)} panels")
    fig.savefig(path)
    plt.close(fig)
