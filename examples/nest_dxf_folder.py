"""Nest a folder of panel DXFs (each file one closed LWPOLYLINE on layer CUT, millimetres),
e.g. the ``panels/`` folder of ``scmc-fab export``, with quarter-turn rotations only.

    python examples/nest_dxf_folder.py path/to/export --out out/nest_dxf
    python examples/nest_dxf_folder.py            # builds a sample folder of 24 DXFs first
    SCMC_EXAMPLES_SMALL=1 python examples/nest_dxf_folder.py   # a sample folder of 8 DXFs

From the command line: ``scmc-fab nest path/to/export --rotations 90``.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

from fabrication.nesting import (NestingOptions, Sheet, nest_panels, read_panel_folder,
                                 write_nesting)
from scmc.errors import SCMCError


def write_sample_folder(folder: Path, n: int = 24, seed: int = 2) -> None:
    """Sample panels/P<i>.dxf: trapezoids 600–900 mm, as a gridshell strip would give."""
    import ezdxf

    rng = np.random.default_rng(seed)
    (folder / "panels").mkdir(parents=True, exist_ok=True)
    for i in range(n):
        w, h, skew = rng.uniform(600, 900), rng.uniform(600, 900), rng.uniform(-80, 80)
        doc = ezdxf.new("R2010")
        doc.header["$INSUNITS"] = 4
        pts = [(0, 0), (w, 0), (w - 60 + skew, h), (60 + skew, h)]
        doc.modelspace().add_lwpolyline(pts, close=True, dxfattribs={"layer": "CUT"})
        doc.saveas(folder / "panels" / f"P{i}.dxf")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", help="export folder or folder of P*.dxf")
    ap.add_argument("--out", default="out/nest_dxf", help="output folder")
    ap.add_argument("--time-limit", type=float, default=NestingOptions().time_limit,
                    help="safety cap in seconds; the layout comes from the job alone")
    args = ap.parse_args()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    folder = Path(args.folder) if args.folder else out.parent / "sample_export"
    if not args.folder:
        write_sample_folder(folder, n=8 if os.environ.get("SCMC_EXAMPLES_SMALL") == "1" else 24)
    try:
        parts = read_panel_folder(folder)
        sheet = Sheet(3210.0, 2250.0, trim=15.0)   # a split jumbo sheet
        options = NestingOptions(spacing=8.0, rotations="90", time_limit=args.time_limit)
        result = nest_panels(parts, sheet, options)
        write_nesting(result, out)
    except SCMCError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(result.summary())
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
