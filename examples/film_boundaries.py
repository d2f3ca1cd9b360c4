"""Write the bundled film boundaries (scmc-boundary JSON) into examples/boundaries/.

circle.json      unit circle (a spherical cap when inflated)
window.json      square window 2 x 2 m
courtyard.json   rectangle 73 x 97 m around a drum of radius 22 m, both at z = 0
rings.json       two coaxial rings of radius 1 m, 1 m apart (a Delaunay piece)
half-circle.json half of the unit circle, the diameter a free edge sliding on the plane y = 0
courtyard-quarter.json  a quarter of the courtyard between its two symmetry planes x = 0 and
                 y = 0, on which its straight edges slide (reflected twice it is the courtyard)

Run:  python examples/film_boundaries.py [OUT_DIR]      (default: examples/boundaries/)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent / "boundaries"


def circle(radius: float, n: int, z: float = 0.0, centre=(0.0, 0.0)) -> list:
    t = 2 * np.pi * np.arange(n) / n
    return np.column_stack([centre[0] + radius * np.cos(t), centre[1] + radius * np.sin(t),
                            np.full(n, z)]).round(12).tolist()


def rectangle(a: float, b: float) -> list:
    return [[-a / 2, -b / 2, 0.0], [a / 2, -b / 2, 0.0], [a / 2, b / 2, 0.0], [-a / 2, b / 2, 0.0]]


def document(curves, **extra) -> dict:
    return {"format": "scmc-boundary", "version": 1, "units": "m", **extra, "curves": curves}


def half_circle(n: int) -> dict:
    t = np.pi * np.arange(n + 1) / n
    arc = np.column_stack([np.cos(t), np.sin(t), np.zeros(n + 1)]).round(12).tolist()
    # the arc from (1, 0) to (-1, 0) is the wire; the segment back along y = 0 slides
    return document([{"points": arc, "free": [{"from": n, "to": 0, "plane": 0}]}],
                    planes=[{"point": [0.0, 0.0, 0.0], "normal": [0.0, -1.0, 0.0]}])


def courtyard_quarter(n_arc: int) -> dict:
    a, b, r = 73.0 / 2, 97.0 / 2, 22.0
    t = np.pi / 2 * np.arange(n_arc - 1, 0, -1) / n_arc          # the drum, from y to x axis
    arc = np.column_stack([r * np.cos(t), r * np.sin(t), np.zeros(len(t))]).round(12).tolist()
    pts = [[r, 0.0, 0.0], [a, 0.0, 0.0], [a, b, 0.0], [0.0, b, 0.0], [0.0, r, 0.0]] + arc
    return document([{"points": pts, "free": [{"from": 0, "to": 1, "plane": 1},
                                              {"from": 3, "to": 4, "plane": 0}]}],
                    planes=[{"point": [0.0, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0]},
                            {"point": [0.0, 0.0, 0.0], "normal": [0.0, -1.0, 0.0]}])


def main(out: Path = HERE) -> None:
    out.mkdir(parents=True, exist_ok=True)
    files = {
        "circle.json": document([circle(1.0, 128)]),
        "window.json": document([rectangle(2.0, 2.0)]),
        "courtyard.json": document([rectangle(73.0, 97.0), circle(22.0, 96)]),
        "rings.json": document([circle(1.0, 96, -0.5), circle(1.0, 96, 0.5)]),
        "half-circle.json": half_circle(64),
        "courtyard-quarter.json": courtyard_quarter(24),
    }
    for name, doc in files.items():
        (out / name).write_text(json.dumps(doc) + "\n", encoding="utf-8")
        print(out / name)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
