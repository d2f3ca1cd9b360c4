"""The round trip inflate → generate mesh → check → export → nest on the bundled window boundaries.

    python examples/round_trip.py [--out out/round_trip]

For each boundary: the film (``scmc-fab inflate``), what the mesh route measures on it (H spread,
umbilics with order and position, the share of the film with K < 0), then ``generate mesh``,
``check``, ``export`` and ``nest`` as far as the chain goes; a stage that refuses ends the row
with its one-line reason. Prints a Markdown table and writes round_trip.png (the films coloured
by the sign of K, umbilics as stars).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from scmc.net.curvature import cmc_report, curvature
from scmc.net.surface import read_surface
from scmc.net.umbilics import find_umbilics

BOUNDARIES = Path(__file__).resolve().parent / "boundaries"

# name: (boundary, inflate options, generate mesh options)
CASES = {
    "square window": ("window.json", ["--volume", "1.0", "--edge-length", "0.05"], ["--edge-length", "0.2"]),
    "triangle window": ("triangle.json", ["--volume", "0.3", "--edge-length", "0.05"], ["--edge-length", "0.2"]),
    "courtyard quarter (sliding edges)": ("courtyard-quarter.json", ["--height", "8", "--edge-length", "1.0"],
                                          ["--edge-length", "4"]),
}


def cli(*args: str) -> tuple[subprocess.CompletedProcess, float]:
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "fabrication.cli", *args], capture_output=True, text=True)
    return proc, time.perf_counter() - t0


def reason(proc: subprocess.CompletedProcess) -> str:
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("scmc-fab: error:")]
    return lines[-1].split(": error: ", 1)[1].split(": ", 1)[-1] if lines else f"exit {proc.returncode}"


def chain(name: str, out: Path) -> dict:
    boundary, inflate_opts, mesh_opts = CASES[name]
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
    row.update({"triangles": surf.n_faces, "film Newton": film["newton_iterations"], "inflate s": dt,
                "H spread (max / rms)": f"{100 * cmc.spread:.1f} % / {100 * cmc.spread_rms:.1f} %",
                "K < 0 (area)": f"{100 * surf.face_areas[K < 0].sum() / surf.face_areas.sum():.0f} %",
                "umbilics (order @ x, y)": ", ".join(f"{u.order} @ ({u.position[0]:.3f}, {u.position[1]:.3f})"
                                                    for u in umb) or "none",
                "_surf": surf, "_K": K, "_umb": umb})
    mesh = f"{stem}-mesh.json"
    proc, dt = cli("generate", "mesh", f"{stem}.ply", *mesh_opts, "-o", mesh, "--no-preview", "-q")
    if proc.returncode:
        # the default spread bound refuses every film; the row goes on with a loose one to show the next stop
        proc, dt = cli("generate", "mesh", f"{stem}.ply", *mesh_opts, "--max-h-spread", "0.5",
                       "-o", mesh, "--no-preview", "-q")
        if proc.returncode:
            return {**row, "stops at": f"generate mesh: {reason(proc)}"}
    meta = json.loads(Path(mesh).read_text())["meta"]
    row.update({"net cells": meta["net"]["cells"], "valences": meta["net"]["valences"], "t": meta.get("t"),
                "distance/span": meta["distance_to_input"]["max_over_span"]})
    for stage, args in (("check", ["check", mesh]), ("export", ["export", mesh, "-o", f"{stem}-export"]),
                        ("nest", ["nest", f"{stem}-export", "-o", f"{stem}-nest"])):
        proc, dt = cli(*args)
        if proc.returncode:
            return {**row, "stops at": f"{stage}: {reason(proc)}"}
    return {**row, "stops at": "— (complete)"}


def picture(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in rows if "_surf" in r]
    fig, axes = plt.subplots(1, len(rows), figsize=(5 * len(rows), 5))
    for ax, r in zip(np.atleast_1d(axes), rows):
        X, F = r["_surf"].vertices, r["_surf"].faces
        ax.tripcolor(X[:, 0], X[:, 1], F, facecolors=np.where(r["_K"] < 0, 0.0, 1.0), cmap="coolwarm_r",
                     vmin=0, vmax=1, edgecolors="none")
        for u in r["_umb"]:
            ax.plot(*u.position[:2], "*", ms=16, mfc="gold", mec="k")
            ax.annotate(f"order {u.order}", u.position[:2], xytext=(6, 6), textcoords="offset points")
        ax.set_aspect("equal")
        ax.set_title(f"{r['case']}\nblue K > 0 (M+ possible), red K < 0")
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/round_trip")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = [chain(name, out) for name in CASES]
    cols = ["case", "triangles", "film Newton", "H spread (max / rms)", "K < 0 (area)",
            "umbilics (order @ x, y)", "net cells", "valences", "t", "distance/span", "stops at"]
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for r in rows:
        print("| " + " | ".join(str(r.get(c, "—")) for c in cols) + " |")
    picture(rows, out / "round_trip.png")
    print(f"picture: {out / 'round_trip.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
