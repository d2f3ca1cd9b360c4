"""The round trip inflate → generate mesh → check → export → nest on the bundled window boundaries.

    python examples/round_trip.py [--out out/round_trip]

For each boundary: the film (``scmc-fab inflate``), what the mesh route measures on it (H spread,
umbilics with order and position, the share of the film with K < 0), then ``generate mesh``
(``--hopf-fit`` for the windows with rotational symmetry), ``check``, ``export`` and ``nest``
as far as the chain goes; a stage that refuses ends the row with its one-line reason. Prints
two Markdown tables (the films; the chain with its figures and CPU times) and writes
round_trip.png (the films from above coloured by the sign of K, the net of M+ drawn on them,
umbilics as stars). With SCMC_EXAMPLES_SMALL=1 only the square window, its film and net
about twice as coarse, the panels exported as DXF only (a quick run).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from scmc.net.curvature import cmc_report, curvature
from scmc.net.trisurface import read_surface
from scmc.net.umbilics import find_umbilics

BOUNDARIES = Path(__file__).resolve().parent / "boundaries"

# A 2 m window: beams and nodes sized for it (the export defaults are for a building).
SMALL_BEAMS = ["--beam-height", "0.015", "--beam-width", "0.0075"]
# name: (boundary, inflate options, generate mesh options, export options)
CASES = {
    "square window": ("window.json", ["--volume", "1.0", "--edge-length", "0.05"],
                      ["--edge-length", "0.05", "--hopf-fit"], SMALL_BEAMS),
    "triangle window": ("triangle.json", ["--volume", "0.3", "--edge-length", "0.05"],
                        ["--edge-length", "0.05", "--hopf-fit"], SMALL_BEAMS),
    "courtyard quarter (sliding edges)": ("courtyard-quarter.json", ["--height", "8", "--edge-length", "1.0"],
                                          ["--edge-length", "4"], []),
}
SMALL_CASES = {"square window": ("window.json", ["--volume", "1.0", "--edge-length", "0.1"],
                                 ["--edge-length", "0.12", "--hopf-fit"], SMALL_BEAMS + ["--formats", "dxf"])}


def cli(*args: str) -> tuple[subprocess.CompletedProcess, float]:
    """Run scmc-fab; the CPU time (user + sys) it took."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run([sys.executable, "-m", "scmc.cli", *args], capture_output=True, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return proc, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def worst_invariant(stdout: str) -> float:
    """The largest max residual in the table printed by ``check``."""
    worst = 0.0
    for line in stdout.splitlines():
        parts = line.split()
        if parts and parts[-1] in ("PASS", "FAIL"):
            nums = [p for p in parts if p[:1].isdigit() and "e" in p]
            if nums:
                worst = max(worst, float(nums[0]))
    return worst


def reason(proc: subprocess.CompletedProcess) -> str:
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("scmc-fab: error:")]
    return lines[-1].split(": error: ", 1)[1].split(": ", 1)[-1] if lines else f"exit {proc.returncode}"


def chain(name: str, out: Path) -> dict:
    boundary, inflate_opts, mesh_opts, export_opts = cases()[name]
    stem = out / Path(boundary).stem
    row: dict = {"case": name}
    proc, dt = cli("inflate", str(BOUNDARIES / boundary), *inflate_opts, "-o", f"{stem}.ply", "--no-preview", "-q")
    if proc.returncode:
        return {**row, "stops at": f"inflate: {reason(proc)}"}
    film = json.loads(Path(f"{stem}.json").read_text())
    surf = read_surface(f"{stem}.ply")
    curv = curvature(surf)
    cmc = cmc_report(surf, curv)
    K = curv.H_face ** 2 - np.abs(curv.hopf) ** 2
    umb = find_umbilics(surf, curv)
    row.update({"triangles": surf.n_faces, "film Newton": film["newton_iterations"], "inflate CPU s": dt,
                "H spread (90 % / max)": f"{cmc.spread:.1e} / {cmc.spread_max:.1e}",
                "K < 0 (area)": f"{100 * surf.face_areas[K < 0].sum() / surf.face_areas.sum():.0f} %",
                "umbilics (order @ x, y)": ", ".join(f"{u.order} @ ({u.position[0]:.3f}, {u.position[1]:.3f})"
                                                    for u in umb) or "none",
                "_surf": surf, "_K": K, "_umb": umb})
    mesh = f"{stem}-mesh.json"
    proc, dt = cli("generate", "mesh", f"{stem}.ply", *mesh_opts, "-o", mesh, "--no-preview", "-q")
    row["generate CPU s"] = dt
    if proc.returncode:
        return {**row, "stops at": f"generate mesh: {reason(proc)}"}
    doc = json.loads(Path(mesh).read_text())
    meta = doc["meta"]
    net = meta["net"]
    row.update({"net cells": net["cells"], "valences": net["valences"], "t": f"{doc['t']:.7f}",
                "cut away (cells / film area)": f"{net['cut_cells']} / {100 * net['uncovered_fraction']:.0f} %",
                "net umbilic": ", ".join(f"{u['order']} @ ({u['position'][0]:.3f}, {u['position'][1]:.3f})"
                                         for u in net["umbilics"]) or "none",
                "distance / span": f"{100 * meta['distance_to_input']['max_over_span']:.2f} %",
                "_mesh": doc})
    proc, dt = cli("check", mesh)
    row.update({"check CPU s": dt, "worst invariant": f"{worst_invariant(proc.stdout):.1e}"})
    if proc.returncode:
        return {**row, "stops at": f"check: {reason(proc)}"}
    proc, dt = cli("export", mesh, "--out", f"{stem}-export", *export_opts, "--no-preview", "-q")
    row["export CPU s"] = dt
    if proc.returncode:
        return {**row, "stops at": f"export: {reason(proc)}"}
    proc, dt = cli("nest", f"{stem}-export", "--out", f"{stem}-nest", "--no-preview", "-q")
    row["nest CPU s"] = dt
    if proc.returncode:
        return {**row, "stops at": f"nest: {reason(proc)}"}
    row["sheets"] = proc.stdout.split(" on ", 1)[1].split(" sheet", 1)[0] if " on " in proc.stdout else "?"
    return {**row, "stops at": "— (complete)"}


def cases() -> dict:
    return SMALL_CASES if os.environ.get("SCMC_EXAMPLES_SMALL") == "1" else CASES


def picture(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in rows if "_surf" in r]
    fig, axes = plt.subplots(1, len(rows), figsize=(5.5 * len(rows), 5.8))
    for ax, r in zip(np.atleast_1d(axes), rows):
        X, F = r["_surf"].vertices, r["_surf"].faces
        ax.tripcolor(X[:, 0], X[:, 1], F, facecolors=np.where(r["_K"] < 0, 0.0, 1.0), cmap="coolwarm_r",
                     vmin=-0.6, vmax=1.6, edgecolors="none")
        title = r["case"]
        if "_mesh" in r:
            P = np.array(r["_mesh"]["vertices"])
            from matplotlib.collections import PolyCollection

            quads = np.array(r["_mesh"]["faces"])
            ax.add_collection(PolyCollection(P[quads][:, :, :2], facecolors="none", edgecolors="k",
                                             linewidths=0.6))
            title += f"\nM+: {r['net cells']} cells kept, cut away {r['cut away (cells / film area)']}"
        else:
            title += f"\nstops at {r['stops at'].split(':')[0]}"
        for u in r["_umb"]:
            ax.plot(*u.position[:2], "*", ms=16, mfc="gold", mec="k")
            ax.annotate(f"order {u.order}", u.position[:2], xytext=(8, -14), textcoords="offset points")
        ax.set_aspect("equal")
        ax.set_title(title + "\nblue K > 0, red K < 0 (quadric fit)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/round_trip")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = [chain(name, out) for name in cases()]
    tables = (["case", "triangles", "film Newton", "H spread (90 % / max)", "K < 0 (area)",
               "umbilics (order @ x, y)"],
              ["case", "net umbilic", "valences", "net cells", "cut away (cells / film area)", "t",
               "worst invariant", "distance / span", "sheets", "generate CPU s", "check CPU s",
               "export CPU s", "nest CPU s", "stops at"])
    for cols in tables:
        print("| " + " | ".join(cols) + " |")
        print("|" + "---|" * len(cols))
        for r in rows:
            print("| " + " | ".join(f"{r[c]:.1f}" if isinstance(r.get(c), float) else str(r.get(c, "—"))
                                    for c in cols) + " |")
        print()
    picture(rows, out / "round_trip.png")
    print(f"picture: {out / 'round_trip.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
