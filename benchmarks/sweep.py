"""Design sweeps on Dask against the same variants run one after the other, side by side.

1. The square window (2 x 2 m), volume x net edge length, 4 x 8 = 32 variants through
   ``inflate``, ``generate mesh --hopf-fit``, ``check`` and the DXF export: once in this
   process without Dask (``serial``), once on a ``LocalCluster`` of two single-threaded worker
   processes. Both must give the same variant folders, the same files (the film's and the
   mesh's JSON compared less the wall times they record) and the same metrics; the table
   gives both wall times and the speed-up.
2. A cheap stage many times: 1,000 small unduloids (``generate`` + ``check``, 8 x 8 cells) on
   the same cluster. The scheduler's overhead per task is what the workers' wall time holds
   beyond the tasks' own: (workers x run wall - sum of task times) / tasks. Also the peak
   memory of each worker process and the time ``--resume`` takes to find all 1,000 done.

Usage: ``python benchmarks/sweep.py [--workers 2] [--repeat 2] [--skip-window] [--skip-cheap]``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from publish import publish, recording  # benchmarks/publish.py, beside this script

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

WINDOW = f"""
stages = ["inflate", "generate", "check", "export"]
keep = ["inflate", "generate", "export"]
pareto = ["panel_types", "distance_over_span"]
[inflate]
boundary = "{ROOT / 'examples' / 'boundaries' / 'window.json'}"
volume = 0.5
edge_length = 0.1
[generate]
surface = "mesh"
edge_length = 0.25
hopf_fit = true
[export]
formats = "dxf"
beam_height = 0.03
beam_width = 0.015
[axes]
"inflate.volume" = [0.4, 0.6, 0.8, 1.0]
"generate.edge_length" = {{ start = 0.2, stop = 0.34, step = 0.02 }}
"""

CHEAP = """
stages = ["generate", "check"]
metrics = ["nodes", "t", "check_ok", "check_worst"]
[generate]
surface = "unduloid"
neck = 0.3
cells = [8, 8]
step = 0.1
[axes]
"generate.neck" = { start = 0.2, stop = 0.4, num = 40 }
"generate.step" = { start = 0.05, stop = 0.12, num = 25 }
"""


def untimed(value):
    if isinstance(value, dict):
        return {k: untimed(v) for k, v in value.items() if k != "timings_s"}
    return [untimed(v) for v in value] if isinstance(value, list) else value


def tree(folder: Path) -> dict[str, str]:
    out = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file() and p.name not in (".scmc-fab", "result.json"):
            data = p.read_bytes()
            if p.name in ("film.json", "mesh.json"):
                data = json.dumps(untimed(json.loads(data)), sort_keys=True).encode()
            out[str(p.relative_to(folder))] = hashlib.sha256(data).hexdigest()
    return out


def compare(a, b) -> tuple[int, int]:
    """Variants whose metrics and files agree between the two outcomes, and the variants."""
    same = 0
    for ra, rb in zip(a.rows, b.rows):
        files_a = tree(a.out / "variants" / ra["variant"])
        files_b = tree(b.out / "variants" / rb["variant"])
        same += (ra["variant"] == rb["variant"] and ra["status"] == rb["status"]
                 and ra["metrics"] == rb["metrics"] and ra.get("error") == rb.get("error")
                 and files_a == files_b)
    return same, len(a.rows)


def spec_of(text: str, folder: Path, name: str):
    from fabrication.sweep import read_spec

    path = folder / name
    path.write_text(text, encoding="utf-8")
    return read_spec(path)


@contextmanager
def real_cluster(folder: Path, workers: int) -> Iterator[str]:
    """A scheduler and ``workers`` single-threaded workers as separate processes on
    127.0.0.1; yields the scheduler's address, stops them all on leaving."""
    from distributed import Client

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    file = folder / "scheduler.json"
    log = open(folder / "cluster.log", "wb")
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1",
                               "--port", "0", "--no-dashboard", "--scheduler-file", str(file)],
                              env=env, stdout=log, stderr=subprocess.STDOUT)]
    try:
        while not file.is_file():
            time.sleep(0.1)
        address = json.loads(file.read_text())["address"]
        for _ in range(workers):
            procs.append(subprocess.Popen([sys.executable, "-m", "dask", "worker", address, "--host",
                                           "127.0.0.1", "--nthreads", "1", "--no-nanny",
                                           "--no-dashboard"], env=env, stdout=log,
                                          stderr=subprocess.STDOUT))
        with Client(address, timeout=60) as client:
            client.wait_for_workers(workers, timeout=120)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
            p.wait(timeout=30)
        log.close()


def cpu_seconds() -> float:
    """User + system CPU of this process and of its finished children."""
    import resource

    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def window(folder: Path, workers: int, repeat: int) -> None:
    """The three runs, ``repeat`` times in turn (the machine is shared: the best of each is
    the least disturbed), each into a fresh folder."""
    from fabrication.sweep import run_sweep

    spec = spec_of(WINDOW, folder, "window.toml")
    load = os.getloadavg()[0]
    local, tcp = f"LocalCluster, {workers} workers", f"dask scheduler + {workers} dask workers"
    runs: dict[str, list] = {"serial, this process": [], local: [], tcp: []}
    cpu = []
    with real_cluster(folder, workers) as address:
        for k in range(repeat):
            before = cpu_seconds()
            runs["serial, this process"].append(run_sweep(spec, folder / f"serial-{k}", serial=True))
            cpu.append((cpu_seconds() - before) / runs["serial, this process"][-1].wall_s)
            runs[local].append(run_sweep(spec, folder / f"local-{k}", workers=workers))
            runs[tcp].append(run_sweep(spec, folder / f"tcp-{k}", scheduler=address))
    reference = runs["serial, this process"][0]
    best = {name: min(r.run_s for r in rs) for name, rs in runs.items()}
    n = len(reference.rows)
    print(f"\n32-variant window sweep, {repeat} runs of each in turn (load average {load:.1f} at "
          f"the start, {os.getloadavg()[0]:.1f} at the end)")
    print("| run | ok / failed | identical to serial | run wall s (each) | best | whole call s (best) "
          "| speed-up (best) |")
    print("|---|---:|---:|---|---:|---:|---:|")
    for name, rs in runs.items():
        same = sum(compare(reference, r)[0] for r in rs)
        ok = sum(row["status"] == "ok" for row in rs[0].rows)
        print(f"| {name} | {ok} / {n - ok} | {same} of {n * len(rs)} | "
              f"{', '.join(f'{r.run_s:.1f}' for r in rs)} | {best[name]:.1f} | "
              f"{min(r.wall_s for r in rs):.1f} | {best['serial, this process'] / best[name]:.2f} |")
    print(f"the serial run got {', '.join(f'{c:.2f}' for c in cpu)} cores (CPU s / wall s, its "
          "forked writers included); the machine's other jobs had the rest")
    for e in sorted({r['error'] for r in reference.rows if r['status'] != 'ok'}):
        print(f"  failed: {e}")
    for name, rs in runs.items():
        if name != "serial, this process":
            print(name, end=": ")
            memory(rs[-1])


def memory(outcome) -> None:
    peaks: dict[str, float] = {}
    for r in outcome.rows:
        if r.get("worker"):
            peaks[r["worker"]] = max(peaks.get(r["worker"], 0.0), r["rss_mb"])
    print("peak memory per worker process (MB): "
          + ", ".join(f"{w.rsplit(':', 1)[1]}: {v:.0f}" for w, v in sorted(peaks.items())))


def cheap(folder: Path, workers: int) -> None:
    from fabrication.sweep import run_sweep

    spec = spec_of(CHEAP, folder, "cheap.toml")
    load = os.getloadavg()[0]
    out = run_sweep(spec, folder / "cheap", workers=workers)
    n = len(out.rows)
    tasks = sum(r["times"]["total"] for r in out.rows)
    overhead = (out.workers * out.run_s - tasks) / n
    print(f"\n{n}-variant unduloid sweep, generate + check (load average {load:.1f} at the start)")
    print(f"variants ok: {sum(r['status'] == 'ok' for r in out.rows)}; run wall {out.run_s:.1f} s, "
          f"whole call {out.wall_s:.1f} s on {out.workers} workers")
    print(f"task time: mean {1e3 * tasks / n:.1f} ms; scheduler overhead per task "
          f"{1e3 * overhead:.1f} ms ({100 * overhead / (tasks / n):.0f} % of a task)")
    memory(out)
    clock = time.perf_counter()
    again = run_sweep(spec, folder / "cheap", resume=True, workers=workers)
    print(f"--resume with all {again.reused} done: {time.perf_counter() - clock:.2f} s, "
          f"{again.ran} run")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=2, help="runs of each kind (default 2)")
    parser.add_argument("--skip-window", action="store_true")
    parser.add_argument("--skip-cheap", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="scmc-sweep-bench-") as tmp:
        if not args.skip_window:
            window(Path(tmp), args.workers, args.repeat)
        if not args.skip_cheap:
            cheap(Path(tmp), args.workers)


if __name__ == "__main__":
    with recording() as printed:
        main()
    publish("sweep", printed.getvalue())
