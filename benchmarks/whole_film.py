"""Whole films through `generate mesh`: the six windows of docs/whole-films.md, one table.

For each film (made here by `inflate`'s library call) the default route is run at 0.05 m cells
(1 m on the 48.5 m courtyard quarter) and, side by side, the same without the boundary fit
(``fit_boundary=False``), the synclastic core alone (``core_only``, no folds) and, where the
boundary has an n-fold rotation, the `--hopf-fit` route of the symmetric core: covered area,
distance to the film and its worst node, umbilics, fold faces, time.

    python benchmarks/whole_film.py [--quick]

Times depend on the machine and its load; say whether it was idle when quoting them.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from publish import publish, recording  # benchmarks/publish.py, beside this script

import numpy as np

from scmc.routes import MeshSpec, generate
from scmc.checks import check_mesh
from scmc.errors import SCMCError
from scmc.film import read_boundary
from scmc.film.wires import boundary_from_json_dict
from scmc.film.solve import solve_film
from scmc.folds import face_type_counts, face_types
from scmc.net.trisurface import surface_from_arrays

ROOT = Path(__file__).resolve().parent.parent
R3 = 2 / np.sqrt(3)
CASES = {
    "square 2 x 2, V = 1": ([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], {"volume": 1.0}, 0.04, 0.05),
    "triangle side 2, V = 0.3": ([[R3 * np.cos(a), R3 * np.sin(a), 0] for a in np.pi / 2 + 2 * np.pi / 3 * np.arange(3)],
                                 {"volume": 0.3}, 0.04, 0.05),
    "rectangle 2 x 1, V = 0.3": ([[-1, -0.5, 0], [1, -0.5, 0], [1, 0.5, 0], [-1, 0.5, 0]], {"volume": 0.3}, 0.03, 0.05),
    "quadrilateral, V = 0.6": ([[-1, -0.8, 0], [1.1, -1, 0], [0.8, 0.9, 0], [-0.9, 0.7, 0]], {"volume": 0.6}, 0.04, 0.05),
    "saddle wire +-0.3, V = 0.5": ([[-1, -1, 0.3], [1, -1, -0.3], [1, 1, 0.3], [-1, 1, -0.3]], {"volume": 0.5}, 0.04, 0.05),
    "courtyard quarter, rise 8": (None, {"height": 8.0}, 1.0, 1.0),
}


def film(corners, how, edge):
    if corners is None:
        b = read_boundary(ROOT / "examples" / "boundaries" / "courtyard-quarter.json")
    else:
        b = boundary_from_json_dict({"format": "scmc-boundary", "version": 1, "units": "m",
                                     "curves": [corners]})
    f = solve_film(b, edge_length=edge, **how)
    return surface_from_arrays(f.x, f.faces, units="m", source="film")


def run(surf, cell, **kw) -> dict:
    t0 = time.perf_counter()
    try:
        res = generate(MeshSpec(surf, edge_length=cell, **kw))
    except SCMCError as exc:
        return {"error": str(exc)[:60]}
    seconds = time.perf_counter() - t0
    rep = check_mesh(res.mesh, tol=1e-9)
    net = res.mesh.meta["net"]
    d = res.route.distance
    worst = res.mesh.vertices[int(np.argmax(d))]
    types = face_types(res.route.grid.mesh, res.mesh.curvature_sign)
    return {"covered": 1 - net["uncovered_fraction"],
            "distance": res.mesh.meta["distance_to_input"]["max_over_span"],
            "checked": all(r.residual <= r.tol for r in rep.rows),
            "worst": f"({worst[0]:.3g}, {worst[1]:.3g}, {worst[2]:.3g})"
                     + (" boundary" if res.mesh.combinatorics.is_boundary_vertex[int(np.argmax(d))] else ""),
            "cells": net["cells"],
            "umbilics": " ".join(f"{u.order}@({u.position[0]:.3g},{u.position[1]:.3g})" for u in res.route.umbilics),
            "folds": face_type_counts(types).replace("synclastic", "syn").replace("anticlastic", "anti"),
            "seconds": seconds}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the square and the triangle only")
    args = ap.parse_args()
    cases = list(CASES.items())[:2] if args.quick else list(CASES.items())
    rows = []
    for name, (corners, how, edge, cell) in cases:
        surf = film(corners, how, edge)
        whole = run(surf, cell)
        plain = run(surf, cell, fit_boundary=False)
        core = run(surf, cell, core_only=True)
        sym = run(surf, cell, hopf_fit=True)
        rows.append((name, surf.n_faces, whole, plain, core, sym))
        print(json.dumps({"case": name, "whole": whole, "unfitted": plain, "core": core,
                          "hopf_fit": sym}), flush=True)
    with recording() as printed:
        print()
        print("| film | triangles | cells | covered (whole / core / --hopf-fit) | max distance / span "
              "(fitted / unfitted) | worst node | checked 1e-9 | umbilics (order@position) | "
              "face types | s (whole / unfitted / core) |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for name, n, w, u, c, s in rows:
            def pct(r):
                return f"{100 * r['covered']:.1f} %" if "covered" in r else "refused"
            if "error" in w:
                print(f"| {name} | {n} | – | refused: {w['error']} | | | | | | |")
                continue
            print(f"| {name} | {n} | {w['cells']} | {pct(w)} / {pct(c)} / {pct(s)} | "
                  f"{100 * w['distance']:.2f} % / {100 * u.get('distance', float('nan')):.2f} % | "
                  f"{w['worst']} | {'yes' if w['checked'] else 'NO'} | {w['umbilics']} | "
                  f"{w['folds']} | {w['seconds']:.1f} / {u.get('seconds', float('nan')):.1f} / "
                  f"{c.get('seconds', float('nan')):.1f} |")
    publish("whole_film", printed.getvalue())


if __name__ == "__main__":
    main()
