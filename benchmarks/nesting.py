"""Nesting benchmark: sheets used and utilisation of ``nest_panels`` against the area lower
bound and the bounding-rectangle shelf baseline, for the default gridshell (the trinoid dome
of ``make demo``) and larger ones. ``kept`` says whether the sparrow layout or, when it
needed more sheets, the shelf layout was returned.

``--strip`` adds a relaxation that shows what the parts allow: all of them packed into one
endless strip as high as the usable sheet (sparrow, both cores, the same time limit). Any
layout on N sheets, laid end to end, is such a strip of length N·(usable length + spacing),
so ``strip`` (that length in sheet lengths) estimates from below the sheets any layout
needs; it is a heuristic figure, not a proof, since the strip solve is not exact.

    python benchmarks/nesting.py                 # default and larger gridshell
    python benchmarks/nesting.py --strip         # plus the strip relaxation
    python benchmarks/nesting.py --all           # plus the full trinoid and ~1,000-panel jobs
    python benchmarks/nesting.py --time-limit 60 --seed 3
"""

from __future__ import annotations

import argparse
import time

# name, ("noid", half, scale) or ("unduloid", neck, cells, step, scale)
CASES = [
    ("default dome", ("noid", True, 8.0)),
    ("unduloid 24x16", ("unduloid", 0.3, (24, 16), 0.1, 10.0)),
]
BIG_CASES = [
    ("trinoid", ("noid", False, 8.0)),
    ("1000 small 40x25", ("unduloid", 0.3, (40, 25), 0.06, 10.0)),
    ("1024 32x32", ("unduloid", 0.3, (32, 32), 0.05, 20.0)),
]


def gridshell_parts(kind: str, *spec) -> list:
    """Panel outlines of a gridshell (joint 20 mm): a trinoid (dome with ``half``) with the
    default combinatorics, or an unduloid patch."""
    from fabrication.nesting import make_part
    from fabrication.panels import panel_outlines
    from scmc.noid import generate_noid
    from scmc.pipeline import generate_unduloid

    if kind == "noid":
        half, scale = spec
        mesh, _ = generate_noid(half=half, scale=scale)
    else:
        neck, cells, step, scale = spec
        mesh, _ = generate_unduloid(neck, cells, step, scale=scale)
    return [make_part(p.name, p.outline_mm) for p in panel_outlines(mesh, joint=0.02)]


def strip_relaxation(parts: list, sheet, options, seconds: float) -> float:
    """Length, in usable sheet lengths plus spacing, of one strip holding every part."""
    from datetime import timedelta

    import spyrrow

    from fabrication.nesting.geometry import rotation_angles

    # Quarter turns under free rotation: on these near-rectangular panels they pack denser
    # than sampled angles (89 % against 87 % on the dome in 120 s).
    angles = rotation_angles("90" if options.rotations == "free" else options.rotations)
    items = [spyrrow.Item(str(i), [tuple(v) for v in p.outline - p.outline.mean(axis=0)], 1,
                          angles) for i, p in enumerate(parts)]
    config = spyrrow.StripPackingConfig(min_items_separation=options.spacing + 0.05,
                                        total_computation_time=None, exploration_time=1,
                                        compression_time=1, num_workers=2, seed=options.seed)
    config.exploration_time = timedelta(seconds=0.8 * seconds)
    config.compression_time = timedelta(seconds=0.2 * seconds)
    height = sheet.usable_height + 2 * options.spacing
    solution = spyrrow.StripPackingInstance("strip", height, items).solve(config)
    return (solution.width - options.spacing) / (sheet.usable_length + options.spacing)


def run_case(name: str, spec: tuple, options, sheet, strip: bool) -> dict:
    """Nest one case both ways (and in one strip) and check both layouts."""
    from fabrication.nesting import layout_problems, nest_panels, shelf_nest

    parts = gridshell_parts(*spec)
    base = shelf_nest(parts, sheet, options)
    start = time.perf_counter()
    best = nest_panels(parts, sheet, options)
    wall = time.perf_counter() - start
    bad = layout_problems(best) + layout_problems(base)
    return {"case": name, "panels": len(parts), "bound": best.lower_bound,
            "shelf": base.n_sheets, "shelf_util": base.utilisation,
            "sparrow": best.n_sheets, "sparrow_util": best.utilisation,
            "kept": "shelf" if best.method.startswith("shelf") else "sparrow",
            "per_sheet": " ".join(f"{s.utilisation:.0%}" for s in best.sheets),
            "solves": best.solves, "seconds": wall, "valid": not bad,
            "strip": strip_relaxation(parts, sheet, options, options.time_limit) if strip
            else float("nan")}


def table(rows: list[dict]) -> str:
    head = (f"{'case':<18} {'panels':>6} {'bound':>5} {'strip':>6} {'shelf':>5} {'util':>6} "
            f"{'nest':>5} {'util':>6} {'kept':>7} {'solves':>6} {'time s':>7} {'valid':>5}")
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['case']:<18} {r['panels']:>6} {r['bound']:>5} {r['strip']:>6.2f} "
                     f"{r['shelf']:>5} "
                     f"{r['shelf_util']:>6.1%} {r['sparrow']:>5} {r['sparrow_util']:>6.1%} {r['kept']:>7} "
                     f"{r['solves']:>6} {r['seconds']:>7.1f} {str(r['valid']):>5}")
    return "\n".join(lines)


def main() -> None:
    from fabrication.nesting import NestingOptions, Sheet

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--all", action="store_true",
                    help="also run the full trinoid and the ~1,000-panel jobs")
    ap.add_argument("--strip", action="store_true", help="also run the strip relaxation")
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sheet", default="6000x3210")
    args = ap.parse_args()
    length, height = map(float, args.sheet.lower().split("x"))
    sheet = Sheet(length, height, 20.0)
    options = NestingOptions(spacing=10.0, time_limit=args.time_limit, seed=args.seed)
    rows = []
    for name, spec in CASES + (BIG_CASES if args.all else []):
        rows.append(run_case(name, spec, options, sheet, args.strip))
        print(f"{name}: sparrow per sheet {rows[-1]['per_sheet']}", flush=True)
    print(f"sheet {args.sheet} mm, trim 20, spacing 10, free rotation, no mirror, "
          f"time limit {args.time_limit:g} s, seed {args.seed}")
    print(table(rows))


if __name__ == "__main__":
    main()
