"""Time of the mesh route (triangulated CMC → checked S-CMC) against the analytic route.

Input: irregular triangulations of the unduloid bulge patch |u|, |v| ≤ 0.64 (neck 0.3, H = 1)
with about 12,500, 25,000 and 50,000 triangles; the net is the analytic one (16 x 16 cells of
step 0.08, i.e. ε = √q·0.08 in the normalised chart). The baseline column is the analytic
route on the same net (``solve_net`` of ``unduloid_patch``), which skips Steps 1–2.
Stage times are wall-clock: on a shared machine they vary with the load.
Usage: ``python benchmarks/mesh_route.py [TRIANGLES ...]``.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from scmc.routes import MeshSpec, generate
from scmc.checks import check_mesh
from scmc.net.samples import unduloid_triangulation
from scmc.net.trisurface import surface_from_arrays
from scmc.reconstruct import solve_net
from scmc.surfaces.unduloid import Unduloid, unduloid_patch
from publish import publish, recording  # benchmarks/publish.py, beside this script


def main(sizes: list[int]) -> None:
    q = Unduloid(0.3).hopf
    t0 = time.perf_counter()
    solve_net(unduloid_patch(0.3, (16, 16), 0.08))
    base = time.perf_counter() - t0
    print(f"{'triangles':>9} {'read+validate':>13} {'curvature':>9} {'chart':>6} {'round':>6} "
          f"{'ODCP..M':>7} {'check':>6} {'total s':>7} {'analytic s':>10} {'cells':>5} "
          f"{'dist/span':>9}")
    for n in sizes:
        X, T, _ = unduloid_triangulation(0.3, (-0.64, 0.64), (-0.64, 0.64), n, seed=1)
        start = time.perf_counter()
        surf = surface_from_arrays(X, T)
        t_read = time.perf_counter() - start
        res = generate(MeshSpec(surf, step=np.sqrt(q) * 0.08))
        t1 = time.perf_counter()
        ok = check_mesh(res.mesh).ok
        t_check = time.perf_counter() - t1
        total = time.perf_counter() - start
        tm = res.timings
        core = sum(res.route.unplaced.timings.get(k, 0.0) for k in ("odcp_s", "layout_s", "mesh_s"))
        print(f"{surf.n_faces:9d} {t_read:13.2f} {tm['curvature_s']:9.2f} {tm['chart_s']:6.2f} "
              f"{tm['round_s']:6.2f} {core:7.2f} {t_check:6.2f} {total:7.2f} {base:10.2f} "
              f"{res.mesh.n_faces:5d} {res.mesh.meta['distance_to_input']['max_over_span']:9.1e}"
              f"{'' if ok else '  CHECK FAILED'}")


if __name__ == "__main__":
    with recording() as printed:
        main([int(a) for a in sys.argv[1:]] or [12_500, 25_000, 50_000])
    publish("mesh_route", printed.getvalue())
