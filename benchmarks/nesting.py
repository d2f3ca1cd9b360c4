"""Nesting benchmark: sheets, utilisation, solver evaluations and wall time of the default
``scmc-fab nest`` on the half trinoid dome (the gridshell of ``make demo-dome``) and larger
ones, with a baseline revision side by side, and the same run again with the machine loaded.

Every run is a fresh interpreter nesting one case with the default options of the tree it
imports (this checkout, or ``--baseline REV`` extracted with ``git archive``) and writing the
layout; the table gives the new figures, the baseline's, and the ratio of their times
measured in this run, under the same conditions. The loaded run starts one CPU-burning
process per core beside the nesting; its layout (``nesting.csv`` and every sheet DXF) must
be byte for byte the one of the run without them (column ``same``).

``--profile`` runs each case once more with one solve at a time, timing every solve by the
CPU it takes (the layout must again be the same, column ``same``): ``crit s`` is then the
critical path on two idle cores (every round waits for its slowest solve, plus the work
between solves) and ``idle s`` the estimated wall time there, the larger of it and half the
CPU time. Unlike wall times, both hold on a loaded machine (up to the slower CPU time of a
contended core).

``--strip`` adds a relaxation that shows what the parts allow: all of them packed into one
endless strip as high as the usable sheet (sparrow, both cores, 120 s). Any layout on N
sheets, laid end to end, is such a strip of length N·(usable length + spacing), so ``strip``
(that length in sheet lengths) estimates from below the sheets any layout needs; it is a
heuristic figure, not a proof, since the strip solve is not exact.

    python benchmarks/nesting.py                  # dome and unduloid 24x16
    python benchmarks/nesting.py --all            # plus the full trinoid and ~1,000 panels
    python benchmarks/nesting.py --no-baseline --no-loaded
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path
from publish import publish, recording  # benchmarks/publish.py, beside this script

ROOT = Path(__file__).resolve().parents[1]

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
SHEET = (6000.0, 3210.0, 20.0)


def gridshell_parts(kind: str, *spec) -> list:
    """Panel outlines of a gridshell (joint 20 mm): a trinoid (dome with ``half``) with the
    default combinatorics, or an unduloid patch."""
    from fabrication.nesting import make_part
    from fabrication.panels import panel_outlines
    from scmc.routes import NoidSpec, Options, UnduloidSpec, generate

    if kind == "noid":
        half, scale = spec
        mesh = generate(NoidSpec(half=half), Options(scale=scale)).mesh
    else:
        neck, cells, step, scale = spec
        mesh = generate(UnduloidSpec(neck, tuple(cells), step), Options(scale=scale)).mesh
    return [make_part(p.name, p.outline_mm) for p in panel_outlines(mesh, joint=0.02)]


def nest_case(spec: list, out: str, profile: bool = False) -> dict:
    """One case at the default options of the imported tree; the layout written to ``out``.
    With ``profile`` the solves run one at a time, each timed (the critical path)."""
    from fabrication.nesting import NestingOptions, Sheet, layout_problems, nest_panels
    from fabrication.nesting import shelf_nest, write_nesting

    parts = gridshell_parts(*spec)
    sheet = Sheet(*SHEET)
    rounds: list | None = [] if profile else None
    start, cpu = time.perf_counter(), process_and_children_cpu()
    res = (nest_panels(parts, sheet, NestingOptions(), workers=1, rounds=rounds) if profile
           else nest_panels(parts, sheet, NestingOptions()))
    wall, cpu = time.perf_counter() - start, process_and_children_cpu() - cpu
    write_nesting(res, out, preview=False)
    timing = {}
    if rounds is not None:
        from fabrication.nesting.search import critical_path
        between = cpu - sum(s for _, solves in rounds for s, _ in solves)
        crit = between + critical_path(rounds)
        timing = {"crit": crit, "idle": max(cpu / 2, crit)}
    return {**timing, "panels": len(parts), "bound": res.lower_bound, "sheets": res.n_sheets,
            "util": res.utilisation, "seconds": wall, "cpu": cpu, "solves": res.solves,
            "evaluations": getattr(res, "evaluations", None),
            "shelf": shelf_nest(parts, sheet).n_sheets,
            "kept": "shelf" if res.method.startswith("shelf") else "sparrow",
            "valid": not layout_problems(res), "notes": res.diagnostics}


def process_and_children_cpu() -> float:
    """CPU seconds of this process and of its ended children (the solves run in processes
    of their own: a zygote's forks, counted when the zygote ends)."""
    import resource

    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + kids.ru_utime + kids.ru_stime


def run_worker(tree: Path, spec: tuple, out: Path, profile: bool = False) -> dict:
    """``nest_case`` in a fresh interpreter importing ``tree``."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    proc = subprocess.run([sys.executable, __file__, "--worker", json.dumps(spec), str(out)]
                          + (["--profile"] if profile else []),
                          env=env, capture_output=True, text=True, cwd=tree)
    if proc.returncode != 0:
        raise SystemExit(f"worker failed on {spec}: {proc.stderr.strip().splitlines()[-1:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def same_files(a: Path, b: Path) -> bool:
    """Whether two layout folders hold the same files, byte for byte."""
    files = lambda d: sorted(p.relative_to(d) for p in d.rglob("*") if p.is_file())
    return files(a) == files(b) and all((a / f).read_bytes() == (b / f).read_bytes()
                                        for f in files(a))


def _burn(stop) -> None:
    while not stop.is_set():
        sum(i * i for i in range(10_000))


class Burners:
    """One CPU-burning process per core for the duration of a ``with`` block."""

    def __enter__(self):
        self.stop = multiprocessing.Event()
        self.procs = [multiprocessing.Process(target=_burn, args=(self.stop,), daemon=True)
                      for _ in range(os.cpu_count() or 1)]
        for p in self.procs:
            p.start()
        return self

    def __exit__(self, *exc):
        self.stop.set()
        for p in self.procs:
            p.join(5)
            if p.is_alive():
                p.terminate()


def baseline_tree(rev: str, where: Path) -> Path:
    """The revision ``rev`` of this repository extracted into ``where``."""
    archive = where / "base.tar"
    with open(archive, "wb") as fh:
        subprocess.run(["git", "-C", str(ROOT), "archive", rev], stdout=fh, check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(where / "base", filter="data")
    return where / "base"


def strip_relaxation(parts: list, seconds: float = 120.0) -> float:
    """Length, in usable sheet lengths plus spacing, of one strip holding every part."""
    from datetime import timedelta

    import spyrrow

    length, height, trim = SHEET
    spacing = 10.0
    # Quarter turns: on these near-rectangular panels they pack denser than sampled angles.
    items = [spyrrow.Item(str(i), [tuple(v) for v in p.outline - p.outline.mean(axis=0)], 1,
                          [0.0, 90.0, 180.0, 270.0]) for i, p in enumerate(parts)]
    config = spyrrow.StripPackingConfig(min_items_separation=spacing + 0.05,
                                        total_computation_time=None, exploration_time=1,
                                        compression_time=1, num_workers=2, seed=0)
    config.exploration_time = timedelta(seconds=0.8 * seconds)
    config.compression_time = timedelta(seconds=0.2 * seconds)
    solution = spyrrow.StripPackingInstance("strip", height - 2 * trim + 2 * spacing,
                                            items).solve(config)
    return (solution.width - spacing) / (length - 2 * trim + spacing)


def table(rows: list[dict]) -> str:
    head = (f"{'case':<17} {'panels':>6} {'bound':>5} {'strip':>5} {'shelf':>5} "
            f"{'sheets':>6} {'util':>6} {'evals M':>7} {'time s':>7} {'CPU s':>6} "
            f"{'loaded s':>8} {'same':>4} {'CPU 1w':>6} {'crit s':>6} {'idle s':>6} "
            f"{'same':>4} | {'base':>4} {'util':>6} {'base s':>6} "
            f"{'CPU s':>6} {'ratio':>5} {'valid':>5}")
    lines = [head, "-" * len(head)]
    for r in rows:
        n, b, ld, pr = r["new"], r.get("base"), r.get("loaded"), r.get("profile")
        evals = f"{n['evaluations'] / 1e6:7.1f}" if n["evaluations"] else f"{'-':>7}"
        loaded = (f"{ld['seconds']:8.1f} {'yes' if r['same'] else 'NO':>4}" if ld
                  else f"{'-':>8} {'-':>4}")
        prof = (f"{pr['cpu']:6.1f} {pr['crit']:6.1f} {pr['idle']:6.1f} "
                f"{'yes' if r['same_profile'] else 'NO':>4}" if pr
                else f"{'-':>6} {'-':>6} {'-':>6} {'-':>4}")
        base = (f"{b['sheets']:>4} {b['util']:>6.1%} {b['seconds']:>6.1f} {b['cpu']:>6.1f} "
                f"{n['seconds'] / b['seconds']:>5.2f}" if b else
                f"{'-':>4} {'-':>6} {'-':>6} {'-':>6} {'-':>5}")
        strip = f"{r['strip']:5.2f}" if r.get("strip") else f"{'-':>5}"
        lines.append(f"{r['case']:<17} {n['panels']:>6} {n['bound']:>5} {strip} "
                     f"{n['shelf']:>5} {n['sheets']:>6} {n['util']:>6.1%} {evals} "
                     f"{n['seconds']:>7.1f} {n['cpu']:>6.1f} {loaded} {prof} | {base} "
                     f"{str(n['valid']):>5}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--all", action="store_true",
                    help="also run the full trinoid and the ~1,000-panel jobs")
    ap.add_argument("--baseline", default="86b48dd", metavar="REV",
                    help="revision run side by side (default 86b48dd, before solving ahead)")
    ap.add_argument("--no-baseline", action="store_true", help="skip the baseline runs")
    ap.add_argument("--no-loaded", action="store_true", help="skip the loaded runs")
    ap.add_argument("--profile", action="store_true",
                    help="also run one solve at a time: CPU per solve, critical path")
    ap.add_argument("--strip", action="store_true", help="also run the strip relaxation")
    ap.add_argument("--only", metavar="TEXT", help="only the cases whose name contains TEXT")
    ap.add_argument("--worker", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(nest_case(json.loads(args.worker[0]), args.worker[1], args.profile)))
        return
    rows = []
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        base_tree = None if args.no_baseline else baseline_tree(args.baseline, tmp)
        cases = [c for c in CASES + (BIG_CASES if args.all else [])
                 if args.only is None or args.only in c[0]]
        for k, (name, spec) in enumerate(cases):
            row = {"case": name, "new": run_worker(ROOT, spec, tmp / f"new{k}")}
            if not args.no_loaded:
                with Burners():
                    row["loaded"] = run_worker(ROOT, spec, tmp / f"loaded{k}")
                row["same"] = same_files(tmp / f"new{k}", tmp / f"loaded{k}")
            if args.profile:
                row["profile"] = run_worker(ROOT, spec, tmp / f"profile{k}", profile=True)
                row["same_profile"] = same_files(tmp / f"new{k}", tmp / f"profile{k}")
            if base_tree is not None:
                row["base"] = run_worker(base_tree, spec, tmp / f"base{k}")
            if args.strip:
                row["strip"] = strip_relaxation(gridshell_parts(*spec))
            rows.append(row)
            print(f"{name}: {json.dumps(row)}", flush=True)
    with recording() as printed:
        print(f"sheet {SHEET[0]:g}x{SHEET[1]:g} mm, trim 20, spacing 10, free rotation, no mirror, "
              f"default options of each tree; loaded: {os.cpu_count()} CPU burners; baseline "
              f"{'none' if args.no_baseline else args.baseline}; load average before the runs "
              f"{load_before:.2f}, after {os.getloadavg()[0]:.2f} (1 min)")
        print(table(rows))
    publish("nesting", printed.getvalue())


if __name__ == "__main__":
    main()
