"""Campaign categories for films, drawings, site coordinates and output rules (used by
``tools/reliability_campaign.py``).

Each case runs in a fresh campaign folder with its input under ``in/`` (which the judge
protects); ``codes`` is what a correct command line answers: 0 for valid input that must be
accepted (a square with collinear points, a dome in site coordinates), 2 for bad input that
must be refused in one line.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

FILM_CATEGORIES = ("boundaries", "drawings", "site", "rules")


def boundary_json(curves) -> str:
    return json.dumps({"format": "scmc-boundary", "version": 1, "units": "m",
                       "curves": [np.asarray(c, float).tolist() for c in curves]})


def square(per_side: int, side: float = 2.0, shift=(0.0, 0.0, 0.0)) -> np.ndarray:
    t = np.arange(per_side) / per_side * side
    z, s = np.zeros(per_side), np.full(per_side, side)
    pts = np.concatenate([np.column_stack([t, z, z]), np.column_stack([s, t, z]),
                          np.column_stack([side - t, s, z]), np.column_stack([z, side - t, z])])
    return pts + np.asarray(shift)


def circle(n: int, r: float = 1.0) -> np.ndarray:
    t = 2 * np.pi * np.arange(n) / n
    return np.column_stack([r * np.cos(t), r * np.sin(t), np.zeros(n)])


def write_to(name: str, text: str):
    def prepare(folder: Path, argv):
        (folder / "in" / name).write_text(text)
    return prepare


def boundaries(c) -> None:
    """inflate on valid and hostile scmc-boundary files."""
    inflate = ["inflate", "in/b.json", "-o", "out.ply", "-q", "--no-preview"]
    valid = [square(8), square(64), circle(600, 1.0), circle(600, 10.0), square(4, shift=(5e6, 5e6, 30)),
             circle(5000)]
    for pts in valid:
        c.case("boundaries", inflate + ["--volume", "1"], write_to("b.json", boundary_json([pts])), codes=(0,))
    bad = {"bow tie": [[0, 0, 0], [1, 1, 0], [1, 0, 0], [0, 1, 0]],
           "1e200": [[0, 0, 0], [1, 0, 0], [0, 1e200, 0]], "1e300": [[0, 0, 0], [1e300, 0, 0], [0, 1, 0]],
           "close points": square(1).tolist()[:1] + [[1e-7, 0, 0]] + square(1).tolist()[1:]}
    for pts in bad.values():
        c.case("boundaries", inflate + ["--volume", "1"], write_to("b.json", boundary_json([pts])), codes=(2,))
    window = boundary_json([square(1)])
    for extra in (["--volume", "1", "--edge-length", "1e-3"], ["--volume", "1", "--edge-length", "1e-6"],
                  ["--volume", "1", "--edge-length", "10"], ["--volume", "-inf"], ["--volume", "nan"],
                  ["--volume", "1", "--max-triangles", "10"]):
        c.case("boundaries", inflate + extra, write_to("b.json", window), codes=(2,), timeout=20)
    # the figures sidecar of in/b.ply is in/b.json: the boundary itself
    c.case("boundaries", ["inflate", "in/b.json", "--volume", "1", "-o", "in/b.ply", "-q"],
           write_to("b.json", window), codes=(2,))


def drawing(kind: str) -> str:
    import io

    import ezdxf

    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = 6
    msp = doc.modelspace()
    if kind == "bulges":
        msp.add_lwpolyline([(1, 0, 1), (-1, 0, 1)], format="xyb", close=True)
    elif kind == "mirrored":
        msp.add_lwpolyline([(0, 0), (2, 0), (2, 2), (0, 2)], close=True, dxfattribs={"extrusion": (0, 0, -1)})
    elif kind == "vertical":
        msp.add_lwpolyline([(0, 0), (2, 0), (2, 2), (0, 2)], close=True, dxfattribs={"extrusion": (1, 0, 0)})
    elif kind in ("circle hole", "block hole"):
        msp.add_lwpolyline([(-2, -2), (2, -2), (2, 2), (-2, 2)], close=True)
        if kind == "circle hole":
            msp.add_circle((0, 0), 0.5)
        else:
            doc.blocks.new("H").add_circle((0, 0), 0.5)
            msp.add_blockref("H", (0.5, 0, 0))
    elif kind == "collinear":
        msp.add_lwpolyline(square(8)[:, :2].tolist(), close=True)
    elif kind == "polyface":
        msp.add_polyface().append_face([(0, 0, 0), (1, 0, 0), (1, 1, 0)])
    buf = io.StringIO()
    doc.write(buf)
    return buf.getvalue()


def drawings(c) -> None:
    """inflate on DXF drawings as CAD programs write them, and broken ones."""
    inflate = ["inflate", "in/b.dxf", "--volume", "0.5", "-o", "out.ply", "-q", "--no-preview"]
    for kind in ("bulges", "mirrored", "vertical", "circle hole", "block hole", "collinear"):
        c.case("drawings", inflate, write_to("b.dxf", drawing(kind)), codes=(0,))
    c.case("drawings", inflate, write_to("b.dxf", drawing("polyface")), codes=(2,))
    text = drawing("bulges")
    for cut in (0.3, 0.6, 0.95):
        c.case("drawings", inflate, write_to("b.dxf", text[:int(cut * len(text))]), codes=(2,))
    for value in ("1e200", "1e300", "nan"):
        head, sep, tail = text.partition("AcDbPolyline")
        bad = head + sep + tail.replace("\n 10\n1.0\n", f"\n 10\n{value}\n", 1)
        c.case("drawings", inflate, write_to("b.dxf", bad), codes=(2,))


def site(c, base: dict) -> None:
    """The campaign's mesh moved to site coordinates: check and export must accept it."""
    data = json.loads(json.dumps(base))
    data["vertices"] = (np.array(data["vertices"]) + (450e3, 5400e3, 120.0)).tolist()
    text = json.dumps(data)
    c.case("site", ["check", "in/s.json", "--beam-height", "0.12"], write_to("s.json", text), codes=(0,))
    c.case("site", ["export", "in/s.json", "--out", "sfab", "-q", "--no-preview", "--no-glb"],
           write_to("s.json", text), codes=(0,), timeout=300)
    c.case("site", ["nest", "in/s.json", "--out", "sn", "-q", "--no-preview", "--method", "shelf"],
           write_to("s.json", text), codes=(0,))


def rules(c, base: dict) -> None:
    """Inputs destroyed, contradictory options, broken meshes: refused in one line."""
    def export_copy(folder: Path, argv):
        shutil.copytree(folder / "fab", folder / "in" / "exp")
    c.case("rules", ["nest", "in/exp", "--out", "in/exp/panels", "--force", "-q", "--method", "shelf"],
           export_copy, codes=(2,))
    c.case("rules", ["nest", "in/exp", "--out", "in/exp", "--force", "-q", "--method", "shelf"],
           export_copy, codes=(2,))

    def surface(folder: Path, argv):
        shutil.copy(folder / "m.json", folder / "in" / "s.ply")
    c.case("rules", ["generate", "mesh", "in/s.ply", "--cells", "100", "-o", "in/s.ply"], surface, codes=(2,))
    c.case("rules", ["export", "m.json", "--out", "x", "--formats", "glb", "--no-glb"], codes=(2,))
    zero = json.loads(json.dumps(base))
    zero["gauss"] = [[0.0, 0.0, 0.0]] * len(zero["gauss"])
    c.case("rules", ["export", "in/z.json", "--out", "x", "--force", "-q"], write_to("z.json", json.dumps(zero)),
           codes=(2,))

    def foreign(folder: Path, argv):
        (folder / "in" / "other").mkdir()
        (folder / "in" / "other" / "nesting.csv").write_text("panel,x\nP1,3\n")
    c.case("rules", ["export", "m.json", "--out", "x", "--nesting", "in/other", "--formats", "report", "-q",
                     "--no-preview"], foreign, codes=(2,), timeout=300)
    for spacing in ("2500", "3100"):
        c.case("rules", ["nest", "fab", "--spacing", spacing, "--out", "n", "-q", "--no-preview",
                         "--evaluations", "40", "--time-limit", "600"], codes=(0,), timeout=600)


def run_film_categories(c, base: dict, only: set[str] | None) -> None:
    steps = {"boundaries": lambda: boundaries(c), "drawings": lambda: drawings(c),
             "site": lambda: site(c, base), "rules": lambda: rules(c, base)}
    for name, step in steps.items():
        if only is None or name in only:
            step()


__all__ = ["FILM_CATEGORIES", "run_film_categories"]
