"""docs/mesh-inputs.png: meshes from other tools through the curvature and umbilic stages.

Left, a Surface Evolver film of the square window (32768 triangles, a vertex on the axis), the
centre seen from above: |κ1 − κ2|/2H on a log scale, the vertices where the principal line
field has an index (+1 red, −½ blue) and the one umbilic of order 2 they close to. Right, a
plain Delaunay mesh of the unduloid bulge whose corners lie in single triangles: the error of
the fitted H against the closed form H = 1, the single-triangle corners circled.

Needs Surface Evolver (``apt-get install evolver-nox``); run from the repository root:
``python tools/mesh_inputs_figure.py``.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402
from matplotlib.tri import Triangulation  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from evolver_support import evolver, square_window_film  # noqa: E402
from scmc.net.curvature import curvature  # noqa: E402
from scmc.net.trisurface import read_surface  # noqa: E402
from scmc.net.umbilics import find_umbilics, line_field_index  # noqa: E402
from test_mesh_inputs import delaunay_patch  # noqa: E402


def evolver_panel(ax) -> None:
    program, why = evolver()
    if program is None:
        raise SystemExit(why)
    with tempfile.TemporaryDirectory() as tmp:
        film = square_window_film(program, Path(tmp), refinements=6)
        surf = read_surface(film.obj)
    curv = curvature(surf)
    X = surf.vertices + surf.info["origin"]
    H = float(np.median(curv.H_vertex))
    level = np.abs(curv.hopf) / H
    tri = Triangulation(X[:, 0], X[:, 1], surf.faces)
    pc = ax.tripcolor(tri, facecolors=level, norm=LogNorm(1e-3, 1.0), cmap="viridis")
    for u in find_umbilics(surf, curv):
        p = u.position + surf.info["origin"]
        ax.plot(p[0], p[1], "*", ms=26, mfc="orange", mec="black", zorder=3,
                label=f"umbilic of order {u.order} (valence {u.valence})")
    ind = line_field_index(surf, curv)
    for value, colour in ((1.0, "red"), (-0.5, "royalblue")):
        v = np.nonzero(ind == value)[0]
        ax.plot(X[v, 0], X[v, 1], "o", ms=6, mfc=colour, mec="white", zorder=4,
                label=f"line-field index {value:+g} ({len(v)} {'vertex' if len(v) == 1 else 'vertices'})")
    ax.set_xlim(-0.2, 0.2)
    ax.set_ylim(-0.2, 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Surface Evolver film, square window: centre")
    ax.legend(loc="lower left", fontsize=8, framealpha=0.9)
    plt.colorbar(pc, ax=ax, shrink=0.8, label="|κ1 − κ2| / 2H")


def delaunay_panel(ax) -> None:
    surf, uv = delaunay_patch(2000, 100, seed=2)
    curv = curvature(surf)
    err = np.abs(curv.H_vertex - 1.0)
    tri = Triangulation(uv[:, 0], uv[:, 1], surf.faces)
    pc = ax.tripcolor(tri, err, norm=LogNorm(1e-5, 1e-1), cmap="magma", shading="gouraud")
    ax.triplot(tri, lw=0.15, color="white", alpha=0.5)
    single = np.nonzero(np.bincount(surf.faces.ravel()) == 1)[0]
    ax.plot(uv[single, 0], uv[single, 1], "o", ms=14, mfc="none", mec="cyan", mew=2,
            label=f"{len(single)} corners in a single triangle")
    ax.set_aspect("equal")
    ax.set_xlabel("u (along the axis)")
    ax.set_ylabel("v (angle)")
    ax.set_title(f"Delaunay unduloid patch: |H − 1|, max {err.max():.2g}")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=8)
    plt.colorbar(pc, ax=ax, shrink=0.8, label="|H_fit − 1|")


def main() -> None:
    fig, axes = plt.subplots(1, 2, figsize=(13, 6))
    evolver_panel(axes[0])
    delaunay_panel(axes[1])
    fig.tight_layout()
    out = ROOT / "docs" / "mesh-inputs.png"
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == "__main__":
    main()
