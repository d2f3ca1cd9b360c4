"""n-noids through folds: the family of pieces followed past the synclastic range (Sec. 6).

For each case prints t (solved), the end angle, the continuation steps, outer (boundary) and
total inner Newton iterations, the worst scmc-mesh invariant, the face types, the worst
symmetry error over the group's generators, and the CPU time; writes pictures of a folded
4-noid and a folded trinoid, faces coloured by curvature sign, with a close-up of one neck.
Usage: python examples/noid_folds.py [OUT_DIR]
With SCMC_EXAMPLES_SMALL=1 only the folded 4-noid at 40° and its picture (a quick run).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from scmc.routes import NoidSpec, generate
from scmc.checks import check_mesh
from scmc.folds import FACE_TYPES, face_types

CASES = ((4, (8, 16), 30.0), (4, (8, 16), 40.0), (4, (16, 16), 60.0), (3, (8, 16), 40.0),
         (3, (8, 16), 45.0), (3, (8, 8), 70.0), (4, (8, 16), 64.0),
         (3, (8, 8), 109.0))
SMALL_CASES = ((4, (8, 16), 40.0),)
PICTURES = {(4, (8, 16), 40.0): "noid-folds.png", (3, (8, 8), 70.0): "trinoid-folds.png",
            (4, (8, 16), 64.0): "noid-waist.png", (3, (8, 8), 109.0): "trinoid-waist.png"}
COLOURS = {"synclastic": "#9ecae1", "anticlastic": "#fdae6b", "A": "#d62728", "B": "#2ca02c",
           "C": "#000000", "D": "#9467bd"}


def group_error(mesh, n: int) -> float:
    """Worst vertex-to-vertex distance / span under the rotation by 2π/n and the three
    mirrors (azimuth 0, azimuth π/n, equator)."""
    X = mesh.vertices
    s = np.pi / n
    maps = [np.array([[np.cos(2 * s), -np.sin(2 * s), 0], [np.sin(2 * s), np.cos(2 * s), 0], [0, 0, 1]])]
    for normal in ([0, 1, 0], [-np.sin(s), np.cos(s), 0], [0, 0, 1]):
        nv = np.array(normal, float)
        maps.append(np.eye(3) - 2 * np.outer(nv, nv))
    tree, span = cKDTree(X), np.ptp(X, axis=0).max()
    return max(float(tree.query(X @ g.T)[0].max() / span) for g in maps)


def draw(mesh, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from scmc.preview import equal_axes_3d

    types = face_types(mesh.combinatorics, mesh.curvature_sign)
    colours = np.array([COLOURS[FACE_TYPES[k]] for k in types])
    X = mesh.vertices
    fig = plt.figure(figsize=(13, 6.2))
    for i, (zoom, title) in enumerate(((False, "whole surface"), (True, "one end: the neck"))):
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        keep = np.ones(len(mesh.faces), bool)
        if zoom:   # faces near the end at azimuth 0 (+x)
            c = X[mesh.faces].mean(axis=1)
            keep = c[:, 0] > 0.55 * X[:, 0].max()
        P = X[mesh.faces[keep]]
        ax.add_collection3d(Poly3DCollection(P, facecolors=colours[keep], edgecolors="#333333",
                                             linewidths=0.3, alpha=1.0))
        equal_axes_3d(ax, P.reshape(-1, 3))
        ax.view_init(elev=18, azim=20 if zoom else 35)
        ax.set_title(title)
        ax.set_axis_off()
    fig.legend(handles=[Patch(color=COLOURS[k], label=k if len(k) > 1 else f"type {k} fold face")
                        for k in ("synclastic", "anticlastic", "A", "B", "C", "D")
                        if (types == FACE_TYPES.index(k)).any()],
               loc="lower center", ncol=4)
    n = mesh.meta["source"]["n_ends"]
    fig.suptitle(f"S-CMC {'trinoid' if n == 3 else f'{n}-noid'} through folds: t = {mesh.t:.6f}, "
                 f"end angle {mesh.meta['source']['end_angle_deg']:.0f}°, {mesh.n_faces} faces, "
                 f"valence-{2 * n} umbilics on the axis")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def main(out: Path) -> None:
    print(f"{'n':>2} {'cells':>7} {'end angle':>9} {'t':>9} {'steps':>5} {'outer':>5} {'inner':>5} "
          f"{'invariant':>9} {'symmetry':>8} {'CPU s':>6}  face types")
    out.mkdir(parents=True, exist_ok=True)
    for n, cells, psi in SMALL_CASES if os.environ.get("SCMC_EXAMPLES_SMALL") == "1" else CASES:
        cpu = time.process_time()
        sol = generate(NoidSpec(ends=n, cells=cells, end_angle=psi, folds=True))
        mesh = sol.mesh
        cpu = time.process_time() - cpu
        rep = check_mesh(mesh)
        assert rep.ok, rep.table()
        f = mesh.meta["solver"]["folds"]
        print(f"{n:>2} {cells[0]:>3}x{cells[1]:<3} {psi:>8.0f}° {mesh.t:>9.6f} {f['steps']:>5} "
              f"{f['outer_iterations']:>5} {sum(f['inner_iterations']):>5} "
              f"{max(r.residual for r in rep.rows):>9.1e} {group_error(mesh, n):>8.1e} {cpu:>6.1f}  "
              f"{f['face_types']}", flush=True)
        if (n, cells, psi) in PICTURES:
            draw(mesh, out / PICTURES[n, cells, psi])


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "out/folds"))
