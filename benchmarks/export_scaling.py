"""Export time and peak memory of ``export_gridshell`` for about 500, 2,000 and 8,000 edges.

Each size runs in a fresh interpreter (so the peak resident set covers one export and the
processes it forks; CPU s sums them, a figure that does not depend on other load); the mesh is
an unduloid patch of M × M cells, step 1.2/M, scaled by M so edges stay about 0.8 m long.
Usage: ``python benchmarks/export_scaling.py [M ...]``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from publish import publish, recording  # benchmarks/publish.py, beside this script

CHILD = r"""
import json, sys, time
from scmc.routes import Options, UnduloidSpec, generate
from fabrication.export import ExportOptions, export_gridshell
M, out = int(sys.argv[1]), sys.argv[2]
t0 = time.perf_counter()
mesh = generate(UnduloidSpec(0.3, (M, M), 1.2 / M), Options(scale=float(M))).mesh
t1 = time.perf_counter()
res = export_gridshell(mesh, out, ExportOptions())
t2 = time.perf_counter()
print(json.dumps({"edges": mesh.n_edges, "nodes": mesh.n_vertices, "panels": mesh.n_faces,
                  "solids": res.counts["solids"], "generate_s": t1 - t0, "export_s": t2 - t1,
                  "timings": res.timings}))
"""


def run(M: int, folder: str) -> dict:
    out = os.path.join(folder, f"fab{M}")
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(M), out], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    stdout, stderr = proc.stdout.read(), proc.stderr.read()
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"export of {M}x{M} cells failed: {stderr.strip().splitlines()[-1]}")
    row = json.loads(stdout.strip().splitlines()[-1])
    row["wall_s"] = wall
    row["peak_rss_mb"] = usage.ru_maxrss / 1024
    row["cpu_s"] = usage.ru_utime + usage.ru_stime  # this run and the processes it forked
    row["step_mb"] = os.path.getsize(os.path.join(out, "gridshell.step")) / 1e6
    row["glb_mb"] = os.path.getsize(os.path.join(out, "gridshell.glb")) / 1e6
    return row


def main(argv: list[str]) -> int:
    sizes = [int(a) for a in argv] or [16, 32, 63]
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"{'cells':>7} {'edges':>6} {'nodes':>6} {'panels':>6} {'solids':>6} {'export s':>9} "
          f"{'STEP s':>7} {'check s':>8} {'CPU s':>6} {'peak MB':>8} {'STEP MB':>8} {'GLB MB':>7}")
    with tempfile.TemporaryDirectory() as folder:
        for M in sizes:
            r = run(M, folder)
            t = r["timings"]
            print(f"{M:>3}x{M:<3} {r['edges']:>6} {r['nodes']:>6} {r['panels']:>6} {r['solids']:>6} "
                  f"{r['export_s']:>9.2f} {t['step_s']:>7.2f} {t['validity_s']:>8.2f} {r['cpu_s']:>6.1f} "
                  f"{r['peak_rss_mb']:>8.0f} {r['step_mb']:>8.1f} {r['glb_mb']:>7.1f}", flush=True)
    return 0


if __name__ == "__main__":
    with recording() as printed:
        code = main(sys.argv[1:])
    publish("export_scaling", printed.getvalue())
    sys.exit(code)
