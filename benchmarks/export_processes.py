"""CPU of every stage and forked process of one export at 8,064 edges, baseline side by side.

The export's own progress lines give wall times, which on a shared machine mostly measure the
other jobs. This runs ``scmc-fab export`` (every format) once per tree with its stages and
``fork_call`` wrapped, and prints for each stage of the main process and each forked process
its CPU seconds (user + system, ``os.times``) and its span on the wall clock, for the code of
a baseline git revision (checked out with ``git worktree add``) and for the working tree. On
two cores a CPU-bound export cannot take less than (serial start + total CPU) / 2. Usage:
``python benchmarks/export_processes.py [--ref main] [--cells 63]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from publish import publish, recording  # benchmarks/publish.py, beside this script

ROOT = Path(__file__).resolve().parent.parent

# Run in the child interpreter: instruments fabrication.export, then runs the command line.
PROBE = r'''
import json, os, sys, time
from contextlib import contextmanager
T0 = time.perf_counter()
LOG = sys.argv.pop(1)

def cpu():
    t = os.times()
    return t.user + t.system

def log(**kw):
    with open(LOG, "a") as fh:
        fh.write(json.dumps(kw) + "\n")

import scmc.cli as cli
from fabrication import export as ex
from scmc.stages import Stages

fork = ex.fork_call
def traced(target, *args):
    start = time.perf_counter() - T0
    def wrapped(*a):
        c0 = cpu()
        value = target(*a)
        log(name=target.__name__.strip("_"), start=start, end=time.perf_counter() - T0, cpu=cpu() - c0)
        return value
    return fork(wrapped, *args)
ex.fork_call = traced

stage = Stages.stage
@contextmanager
def timed(self, key, label):
    c0, w0 = cpu(), time.perf_counter() - T0
    with stage(self, key, label):
        yield
    log(name=key, start=w0, end=time.perf_counter() - T0, cpu=cpu() - c0, at=c0)
Stages.stage = timed

export = ex.export_gridshell
def entered(*a, **k):
    log(name="start-up (imports, reading)", start=0.0, end=time.perf_counter() - T0, cpu=cpu())
    return export(*a, **k)
ex.export_gridshell = entered

code = cli.main(sys.argv[1:])
t = os.times()
log(name="total", start=0.0, end=time.perf_counter() - T0, cpu=cpu() + t.children_user + t.children_system)
sys.exit(code)
'''


def profile(tree: Path, mesh: Path, out: Path, python: str) -> dict[str, dict]:
    """Stage/process name -> {start, end, cpu} of one export with the code of ``tree``."""
    log = out.with_suffix(".jsonl")
    env = dict(os.environ, PYTHONPATH=str(tree))
    code = subprocess.run([python, "-c", "import fabrication; print(fabrication.__file__)"], env=env,
                          cwd=out.parent, capture_output=True, text=True, check=True).stdout.strip()
    assert code.startswith(str(tree)), f"{code} is not the code of {tree}"
    # run from the output's folder: ``-c`` puts the current folder first on sys.path
    subprocess.run([python, "-c", PROBE, str(log), "export", str(mesh), "--out", str(out), "-q"],
                   env=env, check=True, cwd=out.parent)
    rows: dict[str, dict] = {}
    for line in log.read_text().splitlines():
        d = json.loads(line)
        name, k = d.pop("name"), 2
        while name in rows:   # the two B-rep checkers
            name, k = f"{name.split(' #')[0]} #{k}", k + 1
        rows[name] = d
    # serial: the main process's CPU until the checkers are forked (just before the part types)
    rows["total"]["serial"] = rows["types_s"]["at"]
    return rows


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ref", default="main", help="baseline git revision (default main)")
    parser.add_argument("--cells", type=int, default=63)
    parser.add_argument("--python", default=sys.executable)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        base = Path(folder)
        mesh = base / "mesh.json"
        subprocess.run([args.python, "-m", "scmc.cli", "generate", "unduloid", "--neck", "0.3",
                        "--cells", str(args.cells), str(args.cells), "--step", "0.03", "--scale", "40",
                        "-o", str(mesh), "--no-preview", "-q"], check=True, cwd=base,
                       env=dict(os.environ, PYTHONPATH=str(ROOT)))
        checkout = base / "ref"
        subprocess.run(["git", "worktree", "add", "--detach", str(checkout), args.ref], cwd=ROOT,
                       check=True, capture_output=True)
        try:
            load = [os.getloadavg()[0]]
            ref = profile(checkout, mesh, base / "out-ref", args.python)
            load.append(os.getloadavg()[0])
            new = profile(ROOT, mesh, base / "out-new", args.python)
            load.append(os.getloadavg()[0])
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(checkout)], cwd=ROOT,
                           check=False, capture_output=True)
    print(f"{'stage or process':<30} {args.ref + ' CPU s':>12} {'span s':>15}   {'now CPU s':>10} {'span s':>15}")
    for name in list(dict.fromkeys([*ref, *new])):
        cells = []
        for rows in (ref, new):
            r = rows.get(name)
            cells.append(f"{r['cpu']:12.2f} {r['start']:7.1f}-{r['end']:7.1f}" if r else f"{'-':>12} {'':>15}")
        print(f"{name:<30} {cells[0]}   {cells[1][2:]}")
    for label, rows in ((args.ref, ref), ("now", new)):
        t = rows["total"]
        print(f"{label}: {t['cpu']:.1f} CPU s, {t['end']:.1f} s wall, {t['serial']:.1f} CPU s serial "
              f"before the first fork; on 2 idle cores >= {(t['cpu'] + t['serial']) / 2:.1f} s")
    print("load average (1 min) before, between, after: " + ", ".join(f"{x:.1f}" for x in load))
    return 0


if __name__ == "__main__":
    with recording() as printed:
        code = main(sys.argv[1:])
    publish("export_processes", printed.getvalue())
    sys.exit(code)
