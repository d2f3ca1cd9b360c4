"""One combinatorics, several S-CMC trinoids: the end planes move as t varies.

Prints, for each morphology, t, the solved end angle, the solver iterations, the worst
scmc-mesh invariant, the planarity of the three ends and the 3-fold symmetry error, and writes
a PNG per morphology. Usage: python examples/trinoid_morphologies.py [OUT_DIR]
With SCMC_EXAMPLES_SMALL=1 only the two extreme morphologies (a quick run).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from scmc.routes import NoidSpec, Options, generate
from scmc.checks import check_mesh
from scmc.routes.noid import write_preview as write_noid_preview


T_VALUES = (1.0001, 1.0006, 1.0012)


def end_planarity(mesh) -> float:
    """Worst distance of a boundary vertex to its end's best plane, relative to the span."""
    q = mesh.combinatorics
    span = np.ptp(mesh.vertices, axis=0).max()
    worst = 0.0
    for loop in q.boundary_loops:
        P = mesh.vertices[loop] - mesh.vertices[loop].mean(axis=0)
        worst = max(worst, float(np.abs(P @ np.linalg.svd(P)[2][-1]).max() / span))
    return worst


def rotation_error(X: np.ndarray, angle: float) -> float:
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    return float(cKDTree(X).query(X @ rot.T)[0].max() / np.ptp(X, axis=0).max())


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    print(f"{'t':>8} {'end angle':>9} {'Newton':>6} {'boundary':>8} {'invariant':>9} "
          f"{'end planes':>10} {'120° sym.':>9} {'faces':>5}")
    small = os.environ.get("SCMC_EXAMPLES_SMALL") == "1"
    for t in (T_VALUES[0], T_VALUES[-1]) if small else T_VALUES:
        sol = generate(NoidSpec(ends=3, cells=(8, 16)), Options(t=t, scale=8.0))
        mesh = sol.mesh
        rep = check_mesh(mesh)
        assert rep.ok, rep.table()
        s = mesh.meta["solver"]
        print(f"{t:>8} {mesh.meta['source']['end_angle_deg']:>8.2f}° {s['iterations']:>6} "
              f"{s['outer_iterations']:>8} {max(r.residual for r in rep.rows):>9.1e} "
              f"{end_planarity(mesh):>10.1e} {rotation_error(mesh.vertices, 2 * np.pi / 3):>9.1e} "
              f"{mesh.n_faces:>5}")
        write_noid_preview(sol, out / f"trinoid-t{t}.png")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "out/morphologies"))
