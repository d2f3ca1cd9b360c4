"""Generate-and-solve scaling of the S-CMC core on unduloid patches (prints a table).

Each size runs in a fresh interpreter so that its peak resident memory is its own. The patch
spans 1.28 × 1.28 in conformal coordinates around a bulge (neck 0.3): the step shrinks as the
cells grow. Usage: python benchmarks/odcp_scaling.py [CELLS ...]
"""

from __future__ import annotations

import json
import subprocess
import sys
from publish import publish, recording  # benchmarks/publish.py, beside this script

SPAN = 1.28

CHILD = r"""
import json, resource, sys, time
from scmc.routes import Options, UnduloidSpec, generate
from scmc.checks import check_mesh
M = int(sys.argv[1]); span = float(sys.argv[2])
t0 = time.perf_counter()
sol = generate(UnduloidSpec(0.3, (M, M), span / M))
mesh = sol.mesh
total = time.perf_counter() - t0
rep = check_mesh(mesh)
print(json.dumps({"cells": M, "unknowns": mesh.n_vertices + mesh.n_faces, "t": mesh.t,
    "iterations": sol.odcp.iterations, "residual": sol.odcp.residual_history[-2],
    "odcp_s": sol.timings["odcp_s"], "layout_s": sol.timings["layout_s"], "total_s": total,
    "closure": sol.layout.closure, "worst_invariant": max(r.residual for r in rep.rows),
    "deviation": mesh.meta["deviation"]["max_over_span"],
    "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def main(sizes: list[int]) -> None:
    rows = []
    for M in sizes:
        out = subprocess.run([sys.executable, "-c", CHILD, str(M), str(SPAN)], check=True,
                             capture_output=True, text=True).stdout
        rows.append(json.loads(out.strip().splitlines()[-1]))
    print(f"{'cells':>9} {'unknowns':>9} {'t':>12} {'Newton':>6} {'|F|inf':>9} {'ODCP s':>7} "
          f"{'layout s':>8} {'total s':>7} {'closure':>9} {'invariant':>9} {'dev/span':>9} {'peak MB':>8}")
    for r in rows:
        print(f"{r['cells']:>4}x{r['cells']:<4} {r['unknowns']:>9} {r['t']:>12.9f} {r['iterations']:>6} "
              f"{r['residual']:>9.1e} {r['odcp_s']:>7.2f} {r['layout_s']:>8.2f} {r['total_s']:>7.2f} "
              f"{r['closure']:>9.1e} {r['worst_invariant']:>9.1e} {r['deviation']:>9.1e} {r['peak_mb']:>8.0f}")
    by = {r["cells"]: r for r in rows}
    if 100 in by and 200 in by:
        print(f"time ratio 200² / 100²: {by[200]['total_s'] / by[100]['total_s']:.2f} "
              "(4x the unknowns; N^1.5 would be 8)")


if __name__ == "__main__":
    with recording() as printed:
        main([int(a) for a in sys.argv[1:]] or [25, 50, 100, 200])
    publish("odcp_scaling", printed.getvalue())
