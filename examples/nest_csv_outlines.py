"""Nest your own panel list given as a CSV of outlines (columns panel,x_mm,y_mm; one row per
vertex, in order around the panel).

    python examples/nest_csv_outlines.py my_panels.csv --out out/my_nesting
    python examples/nest_csv_outlines.py            # writes and nests a sample CSV of 60 panels
    SCMC_EXAMPLES_SMALL=1 python examples/nest_csv_outlines.py   # a sample of 12 panels

The same job from the command line: ``scmc-fab nest my_panels.csv --out out/my_nesting``.
"""

from __future__ import annotations

import argparse
import os
import csv
import sys
from pathlib import Path

import numpy as np

from fabrication.nesting import (NestingOptions, Sheet, layout_problems, nest_panels,
                                 read_outline_csv, shelf_nest, write_nesting)
from scmc.errors import SCMCError


def write_sample_csv(path: Path, n: int = 60, seed: int = 1) -> None:
    """A sample: n irregular convex pentagons and quads, about 0.6–1.1 m across."""
    rng = np.random.default_rng(seed)
    with open(path, "w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(["panel", "x_mm", "y_mm"])
        for i in range(n):
            corners = 4 + i % 2
            angles = np.sort(rng.uniform(0, 2 * np.pi, corners))
            radius = rng.uniform(350, 550)
            for a in angles:
                out.writerow([f"G{i + 1}", f"{radius * np.cos(a):.2f}", f"{radius * np.sin(a):.2f}"])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv", nargs="?", help="outline CSV (default: a generated sample)")
    ap.add_argument("--out", default="out/nest_csv", help="output folder")
    ap.add_argument("--sheet", default="6000x3210", help="sheet LENGTHxHEIGHT in mm")
    ap.add_argument("--time-limit", type=float, default=NestingOptions().time_limit,
                    help="safety cap in seconds; the layout comes from the job alone")
    args = ap.parse_args()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    source = Path(args.csv) if args.csv else out.parent / "sample_outlines.csv"
    if not args.csv:
        write_sample_csv(source, n=12 if os.environ.get("SCMC_EXAMPLES_SMALL") == "1" else 60)
    try:
        parts = read_outline_csv(source)
        length, height = (float(v) for v in args.sheet.lower().split("x"))
        sheet = Sheet(length, height, trim=20.0)
        options = NestingOptions(spacing=10.0, rotations="free", time_limit=args.time_limit)
        result = nest_panels(parts, sheet, options)
        assert not layout_problems(result)
        write_nesting(result, out)
    except SCMCError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(result.summary())
    print(f"shelf baseline: {shelf_nest(parts, sheet, options).n_sheets} sheet(s)")
    for layout in result.sheets:
        names = ", ".join(p.part for p in layout.placements)
        print(f"  sheet {layout.index + 1} ({layout.utilisation:.0%}): {names}")
    print(f"wrote {out}/sheets/S*.dxf, nesting.csv, nesting.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
