"""Inflate the bundled film boundaries with ``scmc-fab inflate``.

    python examples/films.py [NAME ...] [--out out/films]

NAME is one of the recipes below (default: all). Each writes NAME.ply, NAME.json and NAME.png.
The boundaries are made by ``examples/film_boundaries.py``. With SCMC_EXAMPLES_SMALL=1 every
film is meshed four times coarser (a quick run; the figures are then coarse too).
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
from pathlib import Path

BOUNDARIES = Path(__file__).resolve().parent / "boundaries"

# name: (boundary file, inflate options)
RECIPES = {
    # spherical cap on the unit circle: h = 0.5, so R = 1.25 and H = 0.8
    "cap": ("circle.json", ["--volume", repr(math.pi * 0.5 * (3 + 0.25) / 6), "--edge-length", "0.025"]),
    # a square window bubble of 1 m^3 (the benchmark's case)
    "window": ("window.json", ["--volume", "1.0", "--edge-length", "0.03"]),
    # the courtyard roof between a 73 x 97 m rectangle and a drum of radius 22 m, 8 m high
    "courtyard": ("courtyard.json", ["--height", "8", "--edge-length", "1.0"]),
    # its quarter, with the straight edges sliding on the symmetry planes x = 0 and y = 0
    "courtyard-quarter": ("courtyard-quarter.json", ["--height", "8", "--edge-length", "1.0"]),
    # a Delaunay piece (unduloid bulge) between two coaxial rings, and the catenoid (H = 0)
    "rings": ("rings.json", ["--mean-curvature", "0.8", "--edge-length", "0.04"]),
    "catenoid": ("rings.json", ["--mean-curvature", "0", "--edge-length", "0.04"]),
    # half of the spherical cap: the diameter slides on the plane y = 0 and meets it at 90 deg
    "half-cap": ("half-circle.json", ["--volume", repr(math.pi * 0.5 * (3 + 0.25) / 12),
                                      "--edge-length", "0.025"]),
}


def coarse(options: list[str], factor: float) -> list[str]:
    """The inflate options with the edge length multiplied by ``factor``."""
    at = options.index("--edge-length") + 1
    return options[:at] + [repr(factor * float(options[at]))] + options[at + 1:]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", choices=[[]] + sorted(RECIPES), metavar="NAME")
    ap.add_argument("--out", default="out/films")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    factor = 4.0 if os.environ.get("SCMC_EXAMPLES_SMALL") == "1" else 1.0
    for name in args.names or list(RECIPES):
        boundary, options = RECIPES[name]
        options = coarse(options, factor) if factor != 1.0 else options
        cmd = [sys.executable, "-m", "scmc.cli", "inflate", str(BOUNDARIES / boundary), *options,
               "-o", str(out / f"{name}.ply")]
        print("$", " ".join(cmd[1:]), flush=True)
        if subprocess.run(cmd).returncode:
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
