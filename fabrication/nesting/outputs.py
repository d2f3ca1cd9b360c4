"""Writing a layout: ``sheets/S<nn>.dxf``, ``nesting.csv`` and ``nesting.png``.

Everything is written into a temporary folder next to the target, which is renamed into
place at the end, so a failed run never leaves half a set of files.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path

import numpy as np

from scmc.errors import SCMCError
from scmc.staging import staged_folder

from ..geometry import ccw_2d
from .model import NestingResult, Placement

# Layers of a sheet DXF and their colours (AutoCAD colour index).
LAYERS = (("SHEET", 7), ("TRIM", 8), ("CUT", 1), ("LABEL", 3))
CSV_COLUMNS = ("panel", "sheet", "x_mm", "y_mm", "rotation_deg", "mirrored",
               "centre_x_mm", "centre_y_mm", "area_mm2")


def sheet_name(index: int) -> str:
    """``S01``, ``S02``, … (0-based index in, 1-based name out)."""
    return f"S{index + 1:02d}"


def write_nesting(result: NestingResult, out_dir: str | os.PathLike,
                  preview: bool = True) -> Path:
    """Write all outputs of ``result`` into ``out_dir`` (replaced as a whole); returns it."""
    out = Path(out_dir)
    if out.is_dir() and any(out.iterdir()) and not (out / "nesting.csv").exists():
        raise SCMCError(f"cannot write {out}: it is a non-empty folder without nesting.csv")
    with staged_folder(out) as tmp:
        (tmp / "sheets").mkdir()
        for layout in result.sheets:
            write_sheet_dxf(result, layout.index, tmp / "sheets" / f"{sheet_name(layout.index)}.dxf")
        (tmp / "nesting.csv").write_text(nesting_csv(result), encoding="utf-8")
        if preview:
            draw_nesting(result, tmp / "nesting.png")
    return out


def write_sheet_dxf(result: NestingResult, index: int, path: str | os.PathLike) -> None:
    """One sheet: border on ``SHEET``, usable area on ``TRIM``, outlines on ``CUT``, names on
    ``LABEL``; R2010, millimetres."""
    import ezdxf

    from fabrication.writers.dxf import new_mm_doc, save_fixed

    doc = new_mm_doc(LAYERS)
    msp = doc.modelspace()
    sh = result.sheet
    msp.add_lwpolyline(_rect(0.0, 0.0, sh.length, sh.height), close=True,
                       dxfattribs={"layer": "SHEET"})
    msp.add_lwpolyline(_rect(sh.trim, sh.trim, sh.length - sh.trim, sh.height - sh.trim),
                       close=True, dxfattribs={"layer": "TRIM"})
    for p in result.sheets[index].placements:
        pts = ccw_2d(result.placed_outline(p))  # a mirrored placement comes out clockwise
        msp.add_lwpolyline(pts.tolist(), close=True, dxfattribs={"layer": "CUT"})
        x, y, height = _label_spot(pts)
        msp.add_text(p.part, height=height, dxfattribs={"layer": "LABEL"}).set_placement(
            (x, y), align=ezdxf.enums.TextEntityAlignment.MIDDLE_CENTER)
    save_fixed(doc, path)


def _rect(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def _label_spot(points: np.ndarray) -> tuple[float, float, float]:
    """A point well inside the outline and a text height that fits there."""
    from shapely.ops import polylabel
    from shapely.geometry import Polygon

    poly = Polygon(points)
    spot = polylabel(poly, tolerance=1.0)
    room = poly.exterior.distance(spot)
    return spot.x, spot.y, float(np.clip(0.4 * room, 5.0, 80.0))


def nesting_csv(result: NestingResult) -> str:
    """One row per panel: its sheet and the placement ``q = R(rotation)·M·p + (x, y)``."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for p in sorted(result.placements, key=lambda q: (q.sheet, q.part)):
        writer.writerow(_csv_row(result, p))
    return buf.getvalue()


def _csv_row(result: NestingResult, p: Placement) -> list[str]:
    part = result.parts[p.part]
    centre = result.placed_outline(p).mean(axis=0)
    return [p.part, sheet_name(p.sheet), f"{p.x:.4f}", f"{p.y:.4f}", f"{p.rotation:.6f}",
            "yes" if p.mirrored else "no", f"{centre[0]:.3f}", f"{centre[1]:.3f}",
            f"{part.area:.1f}"]


def draw_nesting(result: NestingResult, path: str | os.PathLike) -> None:
    """All sheets in a grid, parts filled, utilisation in each title."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon as Patch, Rectangle

    n = max(result.n_sheets, 1)
    cols = min(n, 3 if n <= 9 else int(np.ceil(np.sqrt(n))))
    rows = int(np.ceil(n / cols))
    sh = result.sheet
    width = 4.5 * cols
    fig, axes = plt.subplots(rows, cols, squeeze=False,
                             figsize=(width, width / cols * rows * sh.height / sh.length + rows))
    labels = sum(len(s.placements) for s in result.sheets) <= 400
    for ax, layout in zip(axes.flat, result.sheets):
        ax.add_patch(Rectangle((0, 0), sh.length, sh.height, fc="#f4f4f4", ec="black", lw=0.8))
        ax.add_patch(Rectangle((sh.trim, sh.trim), sh.usable_length, sh.usable_height,
                               fc="none", ec="grey", lw=0.4, ls="--"))
        for p in layout.placements:
            pts = result.placed_outline(p)
            ax.add_patch(Patch(pts, closed=True, fc="#9cc3e6", ec="#1f4e79", lw=0.4))
            if labels:
                c = pts.mean(axis=0)
                ax.text(c[0], c[1], p.part, fontsize=3.5, ha="center", va="center")
        ax.set_title(f"{sheet_name(layout.index)}: {len(layout.placements)} panels, "
                     f"{layout.utilisation:.1%}", fontsize=8)
    for ax in axes.flat:
        ax.set_xlim(-50, sh.length + 50)
        ax.set_ylim(-50, sh.height + 50)
        ax.set_aspect("equal")
        ax.axis("off")
    fig.suptitle(f"{result.n_sheets} sheets, utilisation {result.utilisation:.1%}, "
                 f"area lower bound {result.lower_bound}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
