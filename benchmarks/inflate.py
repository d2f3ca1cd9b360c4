"""Benchmark of ``scmc-fab inflate`` on the square window (2 x 2 m, V = 1 m^3).

Prints three tables:
1. scaling: triangles, wall time (mesh + continuation + Newton), continuation steps, Newton
   iterations after the continuation and the final relative residual, for 5k-100k triangles;
2. against a Kangaroo2-style first-order scheme on the same initial mesh: every triangle
   proposes the move -dA_T/dx_i for its corners (SoapFilm), a Volume goal proposes
   (V_target - V) / A_total along each vertex normal, weighted by the vertex area, a
   TangentialSmooth goal keeps the triangles, and every vertex takes the weighted average of
   the moves proposed to it (a projective/Jacobi sweep, as the Kangaroo2 solver does); run
   until the same residual as Newton or a time cap;
3. against Surface Evolver (Brakke 1992; Debian package ``evolver-nox``, installed here with
   apt-get if missing, skipped with the reason otherwise): pressure and wall time on the same
   boundary and volume at a similar triangle count.

Timings are wall clock on a shared machine: read them as loaded.
Usage:  nice -n 10 python benchmarks/inflate.py [--sizes 5000 10000 ...] [--k2-cap SECONDS]
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from scmc.film import energy
from scmc.film.wires import boundary_from_json_dict
from scmc.film.triangulation import FIXED, initial_mesh, vertex_normals
from scmc.film.solve import solve_film
from scmc.film.system import FilmSystem
from publish import publish, recording  # benchmarks/publish.py, beside this script

SQUARE = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]]
VOLUME = 1.0


def window():
    return boundary_from_json_dict({"format": "scmc-boundary", "version": 1, "curves": [SQUARE]})


def edge_for(triangles: int) -> float:
    """Edge length giving about ``triangles`` near-equilateral triangles on the 2 x 2 window
    (measured: the quality mesher makes ~45 % more than the area / equilateral count)."""
    return float(np.sqrt(4.0 * 4.0 / (np.sqrt(3.0) * triangles)) * 1.25)


def scaling(sizes):
    print("\n1. Newton solver (continuation + remeshing + Newton), square window, V = 1")
    print(f"{'triangles':>10} {'time s':>8} {'mesh':>6} {'contin.':>8} {'newton':>7} "
          f"{'steps':>5} {'its':>4} {'residual':>9}  {'H':>14}  residual history")
    out = {}
    for n in sizes:
        b = window()
        t0 = time.perf_counter()
        res = solve_film(b, volume=VOLUME, edge_length=edge_for(n))
        wall = time.perf_counter() - t0
        t = res.timings
        hist = " ".join(f"{r:.1e}" for r in res.residual_history)
        print(f"{len(res.faces):>10} {wall:>8.2f} {t['mesh']:>6.2f} {t['continuation']:>8.2f} "
              f"{t['newton']:>7.2f} {res.continuation_steps:>5} {res.newton_iterations:>4} "
              f"{res.residual:>9.1e}  {res.mean_curvature:>14.10f}  {hist}", flush=True)
        out[n] = (res, wall)
    return out


def kangaroo_style(edge: float, target: float, cap_s: float, volume_weight: float = 50.0,
                   smooth_weight: float = 6.0):
    """First-order Kangaroo2-style relaxation from the flat mesh; returns (time, sweeps,
    residual, H, volume, triangles) when the residual reaches ``target`` or the time cap.

    Goals, each proposing moves that every vertex averages with the goals' weights: SoapFilm
    (per triangle, -dA_T/dx_i, weight 1), Volume ((V_target - V) / A_total along the vertex
    normal, weight ``volume_weight`` times the vertex area over the mean vertex area; it is a
    soft goal, so V ends slightly off target) and TangentialSmooth (toward the neighbours' mean
    in the tangent plane, weight ``smooth_weight``: without it the triangles degenerate and the
    scheme never settles)."""
    import scipy.sparse as sp

    b = window()
    mesh = initial_mesh(b, edge)
    film = FilmSystem(mesh, b)
    x = mesh.x.copy()
    f = mesh.faces
    movable = mesh.kind != FIXED
    count = np.bincount(f.ravel(), minlength=len(x)).astype(float)
    rows = np.concatenate([f[:, 0], f[:, 1], f[:, 2], f[:, 1], f[:, 2], f[:, 0]])
    cols = np.concatenate([f[:, 1], f[:, 2], f[:, 0], f[:, 0], f[:, 1], f[:, 2]])
    adj = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(x), len(x)))
    adj.data[:] = 1.0
    deg = np.asarray(adj.sum(axis=1)).ravel()
    t0 = time.perf_counter()
    sweeps = 0
    res = np.inf
    lam = 0.0
    while True:
        ga, gv = film.gradients(x)
        a_v = np.linalg.norm(gv, axis=1)                  # vertex area (|grad V|)
        n = gv / np.maximum(a_v, 1e-300)[:, None]
        if sweeps % 50 == 0:
            # the residual Newton reports, with the best-fitting pressure
            nn = vertex_normals(x, f)[movable]
            fa = np.einsum("ij,ij->i", ga[movable], nn)
            fv = np.einsum("ij,ij->i", gv[movable], nn)
            lam = float(fa @ fv / (fv @ fv))
            res = np.linalg.norm(fa - lam * fv) / np.linalg.norm(ga)
            if (res <= target and sweeps > 0) or time.perf_counter() - t0 > cap_s:
                break
        A_tot = energy.area(x, f)
        V = film.values(x)[1]
        w_v = volume_weight * a_v / a_v[movable].mean()
        smooth = adj @ x / deg[:, None] - x
        smooth -= np.einsum("ij,ij->i", smooth, n)[:, None] * n
        move = -ga + (w_v * (VOLUME - V) / A_tot)[:, None] * n + smooth_weight * smooth
        step = move / (count + w_v + smooth_weight)[:, None]
        step[~movable] = 0.0
        x = x + step
        sweeps += 1
    return time.perf_counter() - t0, sweeps, res, lam / 2, film.values(x)[1], len(f)


def evolver_datafile(volume: float) -> str:
    return (
        "// square window 2 x 2, body volume between the film and z = 0\n"
        "vertices\n1 -1 -1 0 fixed\n2 1 -1 0 fixed\n3 1 1 0 fixed\n4 -1 1 0 fixed\n"
        "edges\n1 1 2 fixed\n2 2 3 fixed\n3 3 4 fixed\n4 4 1 fixed\n"
        "faces\n1 1 2 3 4\n"
        f"bodies\n1 1 volume {volume!r}\n")


EVOLVER_SCRIPT = """r
g 30
r
g 30
r
g 30
r
g 50
u
r
g 100
u
V
u
r
u
V
u
g 200
hessian
hessian
hessian
hessian
print sprintf "PRESSURE %.15g", body[1].pressure
print sprintf "VOLUME %.15g", body[1].volume
print sprintf "AREA %.15g", total_area
print sprintf "FACETS %d", facet_count
q
q
"""


def evolver_binary() -> tuple[str | None, str]:
    exe = shutil.which("evolver") or shutil.which("evolver-nox")
    if exe:
        return exe, ""
    try:
        subprocess.run(["apt-get", "install", "-y", "-qq", "evolver-nox"], check=True,
                       capture_output=True, timeout=600)
    except (OSError, subprocess.SubprocessError) as exc:
        return None, f"evolver-nox is not installed and apt-get failed ({exc})"
    exe = shutil.which("evolver") or shutil.which("evolver-nox")
    return (exe, "") if exe else (None, "apt-get installed evolver-nox but no evolver binary found")


def run_evolver(exe: str):
    with tempfile.TemporaryDirectory() as tmp:
        fe = Path(tmp) / "window.fe"
        fe.write_text(evolver_datafile(VOLUME))
        t0 = time.perf_counter()
        proc = subprocess.run([exe, "-p1", str(fe)], input=EVOLVER_SCRIPT, capture_output=True,
                              text=True, timeout=3600)
        wall = time.perf_counter() - t0
    found = dict(re.findall(r"^(PRESSURE|VOLUME|AREA|FACETS) (\S+)", proc.stdout, re.M))
    if "PRESSURE" not in found:
        raise RuntimeError("Surface Evolver gave no pressure:\n" + proc.stdout[-2000:] + proc.stderr[-2000:])
    return wall, float(found["PRESSURE"]), float(found["VOLUME"]), float(found["AREA"]), int(found["FACETS"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[5000, 10000, 25000, 50000, 100000])
    ap.add_argument("--k2-sizes", type=int, nargs="*", default=[1000, 5000],
                    help="meshes for the first-order comparison (none: skip it)")
    ap.add_argument("--k2-cap", type=float, default=600.0, help="time cap of the first-order run (s)")
    ap.add_argument("--no-evolver", action="store_true")
    args = ap.parse_args()
    ours = scaling(args.sizes)

    print("\n2. Kangaroo2-style first-order scheme on the same initial mesh, to the same residual")
    print(f"{'triangles':>10} {'newton s':>9} {'residual':>9} {'first-order s':>14} {'sweeps':>8} "
          f"{'residual':>9} {'ratio':>8}  {'H newton':>12} {'H first-order':>14} {'V first-order':>14}")
    for n in args.k2_sizes:
        res, wall = ours[n] if n in ours else (lambda r: (r, r.timings["total"]))(
            solve_film(window(), volume=VOLUME, edge_length=edge_for(n)))
        target = max(res.residual, 1e-10)
        t, sweeps, r, H, V, tri = kangaroo_style(edge_for(n), target, args.k2_cap)
        reached = r <= target
        ratio = f"{t / wall:.0f}x" if reached else f">{t / wall:.0f}x"
        print(f"{tri:>10} {wall:>9.2f} {res.residual:>9.1e} {t:>14.1f} {sweeps:>8} {r:>9.1e} "
              f"{ratio:>8}  {res.mean_curvature:>12.8f} {H:>14.8f} {V:>14.10f}"
              + ("" if reached else "  (time cap: not reached)"), flush=True)

    print("\n3. Surface Evolver on the same boundary and volume")
    if args.no_evolver:
        print("skipped (--no-evolver)")
        return
    exe, why = evolver_binary()
    if exe is None:
        print(f"skipped: {why}")
        return
    wall_e, p_e, v_e, a_e, facets = run_evolver(exe)
    res = solve_film(window(), volume=VOLUME, edge_length=edge_for(facets))
    t = res.timings["total"]
    print(f"{'solver':>16} {'triangles':>10} {'time s':>8} {'pressure':>16} {'volume':>14} {'area':>14}")
    print(f"{'Surface Evolver':>16} {facets:>10} {wall_e:>8.2f} {p_e:>16.10f} {v_e:>14.10f} {a_e:>14.10f}")
    print(f"{'scmc-fab':>16} {len(res.faces):>10} {t:>8.2f} {res.pressure:>16.10f} {res.volume:>14.10f} "
          f"{res.area:>14.10f}")
    print(f"pressure difference {abs(res.pressure - p_e):.2e} ({abs(res.pressure - p_e) / p_e:.2e} "
          f"relative); time ratio Evolver / scmc-fab = {wall_e / t:.2f}")


if __name__ == "__main__":
    with recording() as printed:
        main()
    publish("inflate", printed.getvalue())
