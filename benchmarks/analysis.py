"""Structural analysis: the engine (pyfe3d) against the independent scipy assembly, times.

Meshes: the demo dome (half trinoid, scale 8, 816 edges) and the 8,064-edge unduloid
(neck 0.3, 63 x 63 cells of step 0.03, scale 40) of the export benchmarks, both made by
``scmc-fab generate``; every boundary node pinned, loads self,snow:0.8,snow-half:0.8 and their
EN 1990 combinations. Columns: free degrees of freedom, assembly (stiffness and factorisation),
statics (3 cases), buckling (3 cases and 3 ULS combinations, 2 modes each), for each solver;
the largest relative difference of the displacements and of λ₁ over all results, the lowest
λ₁. Times are wall-clock: on a shared machine they vary with the load.
Usage: ``python benchmarks/analysis.py``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

from fabrication.analysis.engine import Pyfe3dSolver
from fabrication.analysis.reference import ReferenceSolver
from fabrication.analysis.run import analyse
from fabrication.analysis.study import AnalysisOptions, agreement, build
from scmc.codec import read_scmc_mesh
from publish import publish, recording  # benchmarks/publish.py, beside this script

MESHES = (("dome (816 edges)", ["trinoid", "--half", "--scale", "8"]),
          ("unduloid (8,064 edges)", ["unduloid", "--neck", "0.3", "--cells", "63", "63",
                                      "--step", "0.03", "--scale", "40"]))
LOADS = {"self": 1.0, "snow": 0.8, "snow-half": 0.8}


def solve(model, loads, solver_class) -> tuple[list, dict[str, float]]:
    t0 = time.perf_counter()
    solver = solver_class(model)
    assembly = time.perf_counter() - t0
    results, times = analyse(model, loads, 355e6, solver)
    return results, {"assembly": assembly, **times, "dof": solver.Kr.shape[0]}


def main() -> None:
    print(f"{'mesh':<24} {'DOF':>6} {'solver':<7} {'assembly s':>10} {'statics s':>9} "
          f"{'buckling s':>10} {'max Δu/u':>9} {'Δλ₁/λ₁':>9} {'λ₁ min':>8}")
    with tempfile.TemporaryDirectory() as folder:
        for label, generate in MESHES:
            path = os.path.join(folder, "mesh.json")
            subprocess.run([sys.executable, "-m", "scmc.cli", "generate", *generate,
                            "-o", path, "--no-preview"], check=True, capture_output=True)
            mesh = read_scmc_mesh(path)
            model, loads = build(mesh, AnalysisOptions(loads=LOADS))
            runs = {S.name: solve(model, loads, S) for S in (Pyfe3dSolver, ReferenceSolver)}
            diff = agreement(runs["pyfe3d"][0], runs["scipy"][0])
            lam = min(r.buckling[0] for r in runs["pyfe3d"][0] if r.buckling.size)
            for name, (_, t) in runs.items():
                print(f"{label:<24} {t['dof']:>6} {name:<7} {t['assembly']:>10.2f} {t['statics']:>9.2f} "
                      f"{t['buckling']:>10.2f} {diff['displacement']:>9.1e} {diff['buckling']:>9.1e} "
                      f"{lam:>8.2f}", flush=True)


if __name__ == "__main__":
    with recording() as printed:
        main()
    publish("analysis", printed.getvalue())
