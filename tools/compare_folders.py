#!/usr/bin/env python3
"""Compare two export folders of one model placed in two places: the same files apart from
coordinates.

``python tools/compare_folders.py A B --shift DX DY DZ`` (also ``compare_outputs.py --folders``)
compares every file of A with the same file of B, where B is A's model moved so that its
local coordinates (``fabrication.site``) differ by ``(DX, DY, DZ)``:

- text (STEP, IFC, DXF, CSV, HTML): the same text between numbers, and each pair of numbers
  equal within ``--atol`` (plus ``--rtol`` of their size) or differing by one of the shift's
  components within it — the rounding of a model in site coordinates (1e-9 m at 5,400 km)
  changes the last digits of everything and nothing else; in the HTML report the worst
  element of each residual (a rounding-noise ranking) and the note on the coordinates'
  resolution are set aside, and embedded pictures are compared as the PNG files; B's IFC map
  conversion (its site origin) is set aside;
- JSON: the same structure and numbers as above; keys only B has (``site_origin``, the
  tolerances widened by the coordinates' resolution) and the ranking ``worst`` set aside;
- glTF (``.glb``): the JSON chunk as JSON, the binary chunk as float32 numbers, likewise;
- PNG: the same size and at most ``--pixels`` of the pixels different (antialiasing);
- anything else byte for byte.

Exits 0 when every file matches, 1 otherwise, with one line per difference.
"""

from __future__ import annotations

import argparse
import json
import re
import struct
import sys
from pathlib import Path

import numpy as np

NUMBER = re.compile(rb"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")
PICTURE = re.compile(rb"data:image/png;base64,[A-Za-z0-9+/=]+")
WORST = re.compile(rb"<td>(face|edge|vertex|node) \d+</td>(<td>[a-z]+</td>)?")
RESOLUTION_NOTE = re.compile(rb", coordinates resolved to = [^<]*")
# the site origin of an IFC file: its map conversion, the last two entities
MAP_CONVERSION = re.compile(rb"#\d+=IFCPROJECTEDCRS\([^;]*\);\n#\d+=IFCMAPCONVERSION\([^;]*\);\n")
B_ONLY_KEYS = {"site_origin", "tolerance_with_coordinate_resolution"}
SKIPPED_KEYS = {"worst"}


class Tolerance:
    def __init__(self, shift, atol: float, rtol: float) -> None:
        self.shift = np.asarray([s for s in shift if s != 0.0], dtype=float)
        self.atol, self.rtol = atol, rtol

    def close(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Which pairs are equal within tolerance, or apart by one shift component."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        lim = self.atol + self.rtol * np.maximum(np.abs(a), np.abs(b))
        with np.errstate(invalid="ignore"):
            ok = (np.abs(a - b) <= lim) | (a == b) | (np.isnan(a) & np.isnan(b))
            for s in self.shift:
                ok |= np.abs(b - a - s) <= lim
        return ok


def _text(a: bytes, b: bytes, tol: Tolerance, html: bool) -> str | None:
    if html:
        a, b = (WORST.sub(rb"<td>\1 #</td>", PICTURE.sub(b"<picture>", RESOLUTION_NOTE.sub(b"", x)))
                for x in (a, b))
    ta, tb = NUMBER.split(a), NUMBER.split(b)
    if ta != tb:
        k = next(i for i, (x, y) in enumerate(zip(ta, tb)) if x != y) if len(ta) == len(tb) else 0
        return f"text differs near {ta[k][:60]!r}" if len(ta) == len(tb) else "text differs"
    na = np.array([float(x) for x in NUMBER.findall(a)])
    nb = np.array([float(x) for x in NUMBER.findall(b)])
    bad = np.flatnonzero(~tol.close(na, nb))
    return None if not bad.size else f"{bad.size} number(s) differ, first {na[bad[0]]!r} / {nb[bad[0]]!r}"


def _json(a, b, tol: Tolerance, where: str = "") -> str | None:
    if isinstance(a, dict) and isinstance(b, dict):
        extra = set(b) - set(a) - B_ONLY_KEYS
        if set(a) - set(b) or extra:
            return f"{where}: keys differ ({sorted(set(a) ^ set(b))})"
        for k in a:
            if k in SKIPPED_KEYS:
                continue
            why = _json(a[k], b[k], tol, f"{where}.{k}")
            if why:
                return why
        return None
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{where}: lengths {len(a)} and {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            why = _json(x, y, tol, f"{where}[{i}]")
            if why:
                return why
        return None
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return None if tol.close([a], [b])[0] else f"{where}: {a!r} / {b!r}"
    return None if a == b else f"{where}: {a!r} / {b!r}"


def _glb_chunks(data: bytes) -> tuple[dict, bytes]:
    length = struct.unpack_from("<I", data, 8)[0]
    n_json = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + n_json])
    rest = data[20 + n_json:length]
    return doc, rest[8:] if rest else b""


def _glb(a: bytes, b: bytes, tol: Tolerance) -> str | None:
    (ja, ba), (jb, bb) = _glb_chunks(a), _glb_chunks(b)
    why = _json(ja, jb, tol, "json")
    if why or len(ba) != len(bb):
        return why or "binary chunks differ in length"
    fa, fb = np.frombuffer(ba, "<f4").astype(float), np.frombuffer(bb, "<f4").astype(float)
    same_bits = np.frombuffer(ba, "<u4") == np.frombuffer(bb, "<u4")
    f32 = Tolerance(tol.shift, 1e-5, 1e-6)           # float32 resolves 1e-7 of its size
    bad = np.flatnonzero(~(same_bits | f32.close(fa, fb)))
    return None if not bad.size else f"{bad.size} float32 value(s) differ"


def _rhino(a: Path, b: Path, tol: Tolerance) -> str | None:
    """Objects in order: their names, layers and bounding boxes (through rhino3dm)."""
    try:
        import rhino3dm
    except ImportError:
        return "bytes differ (rhino3dm is not installed to compare them)"
    fa, fb = rhino3dm.File3dm.Read(str(a)), rhino3dm.File3dm.Read(str(b))
    if len(fa.Objects) != len(fb.Objects):
        return f"{len(fa.Objects)} and {len(fb.Objects)} objects"
    for i, (x, y) in enumerate(zip(fa.Objects, fb.Objects)):
        if (x.Attributes.Name, x.Attributes.LayerIndex) != (y.Attributes.Name, y.Attributes.LayerIndex):
            return f"object {i}: name or layer differs"
        bx, by = x.Geometry.GetBoundingBox(), y.Geometry.GetBoundingBox()
        ca = [c for p in (bx.Min, bx.Max) for c in (p.X, p.Y, p.Z)]
        cb = [c for p in (by.Min, by.Max) for c in (p.X, p.Y, p.Z)]
        if not tol.close(ca, cb).all():
            return f"object {i} ({x.Attributes.Name}): bounding box differs"
    return None


def _png(a: Path, b: Path, share: float) -> str | None:
    import matplotlib.image as mpimg

    pa, pb = mpimg.imread(a), mpimg.imread(b)
    if pa.shape != pb.shape:
        return f"picture sizes {pa.shape} and {pb.shape}"
    diff = float((np.abs(pa - pb).reshape(pa.shape[0], pa.shape[1], -1).max(axis=2) > 0).mean())
    return None if diff <= share else f"{diff:.2%} of the pixels differ"


def compare_folders(a: Path, b: Path, shift=(0.0, 0.0, 0.0), atol: float = 1e-5,
                    rtol: float = 1e-9, pixels: float = 0.02) -> list[str]:
    """Differences between export folders ``a`` and ``b``, one line each (empty: the same)."""
    tol = Tolerance(shift, atol, rtol)
    files_a = {p.relative_to(a) for p in a.rglob("*") if p.is_file()}
    files_b = {p.relative_to(b) for p in b.rglob("*") if p.is_file()}
    problems = [f"only in {a}: {r}" for r in sorted(files_a - files_b)]
    problems += [f"only in {b}: {r}" for r in sorted(files_b - files_a)]
    for rel in sorted(files_a & files_b):
        pa, pb = a / rel, b / rel
        da, db = pa.read_bytes(), pb.read_bytes()
        if da == db:
            continue
        suffix = rel.suffix.lower()
        if suffix == ".png":
            why = _png(pa, pb, pixels)
        elif suffix == ".glb":
            why = _glb(da, db, tol)
        elif suffix == ".json":
            why = _json(json.loads(da), json.loads(db), tol)
        elif suffix == ".3dm":
            why = _rhino(pa, pb, tol)
        elif suffix in (".step", ".ifc", ".dxf", ".csv", ".html", ".txt"):
            if suffix == ".ifc":
                db = MAP_CONVERSION.sub(b"", db)
            why = _text(da, db, tol, html=suffix == ".html")
        else:
            why = "bytes differ"
        if why:
            problems.append(f"differs: {rel}: {why}")
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("a", type=Path)
    parser.add_argument("b", type=Path)
    parser.add_argument("--shift", type=float, nargs=3, default=(0.0, 0.0, 0.0), metavar=("DX", "DY", "DZ"),
                        help="difference of B's local coordinates from A's")
    parser.add_argument("--atol", type=float, default=1e-5,
                        help="absolute tolerance on numbers, in each file's units (default 1e-5)")
    parser.add_argument("--rtol", type=float, default=1e-9, help="relative tolerance on numbers")
    parser.add_argument("--pixels", type=float, default=0.02, help="share of pixels that may differ")
    args = parser.parse_args(argv)
    problems = compare_folders(args.a, args.b, args.shift, args.atol, args.rtol, args.pixels)
    for line in problems:
        print(line)
    n = sum(1 for p in args.a.rglob("*") if p.is_file())
    print(f"{n} files: " + ("the same apart from coordinates" if not problems else f"{len(problems)} difference(s)"))
    return 0 if not problems else 1


if __name__ == "__main__":
    sys.exit(main())
