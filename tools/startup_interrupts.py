"""SIGINT in the first milliseconds of ``scmc-fab``: how often does it still give a traceback?

    python tools/startup_interrupts.py [--runs 20] [--delays 0,1,2,5,10,20,50] [--timeline N]

Spawns the console script ``scmc-fab check MESH`` (the one beside this interpreter, with this
checkout first on ``PYTHONPATH``), sends SIGINT ``d`` ms after the spawn and counts, per delay:
tracebacks (with a frame in this checkout's code, or only in Python's own start-up), the one-line
``scmc-fab: interrupted`` with exit 130, runs killed by the signal
before Python had a handler (exit -2: no output at all), runs that finished first, and
anything else. ``--timeline N`` also runs ``strace`` N times (seccomp filter: only ``execve`` and
``rt_sigaction`` are stopped) and prints when, after ``execve``, Python installs its own SIGINT
handler and when the command's handler replaces it: between the two, a SIGINT is Python's
``KeyboardInterrupt`` with a traceback.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = Path(sys.executable).with_name("scmc-fab")
ODD: list[str] = []   # runs that neither failed as expected nor printed a traceback


def env() -> dict[str, str]:
    e = dict(os.environ, PYTHONPATH=str(ROOT))
    e.pop("PYTHONWARNINGS", None)
    return e


def make_mesh(folder: Path) -> Path:
    subprocess.run([sys.executable, "-m", "scmc.cli", "generate", "unduloid", "--neck", "0.3",
                    "--cells", "6", "6", "--step", "0.1", "-o", "m.json", "--no-preview", "-q"],
                   cwd=folder, env=env(), check=True)
    return folder / "m.json"


def one(mesh: Path, delay_ms: float) -> str:
    """Outcome of one run interrupted ``delay_ms`` after its spawn."""
    proc = subprocess.Popen([str(SCRIPT), "check", str(mesh)], env=env(), stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.perf_counter() + delay_ms / 1000
    while time.perf_counter() < deadline:   # busy wait: sleep() overshoots by ~1 ms or more
        pass
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    if "Traceback" in err:   # in the tool's code when a frame names a file of this checkout
        return "traceback (our code)" if f'File "{ROOT}' in err else "traceback (Python's start)"
    if proc.returncode == 130 and lines == ["scmc-fab: interrupted"]:
        return "one line, 130"
    if proc.returncode == -signal.SIGINT and not lines:
        return "killed before Python's handler (-2)"
    ODD.append(f"{delay_ms:g} ms: exit {proc.returncode}, stderr {err[-200:]!r}")
    if proc.returncode in (0, 1) and "interrupted" not in err:
        return "finished first"
    return f"other: exit {proc.returncode}, {len(lines)} lines"


def handler_times() -> tuple[float, float] | None:
    """ms after execve at which Python installs its SIGINT handler and at which the command's
    replaces it (one strace run of ``scmc-fab --version``)."""
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "trace"
        subprocess.run([shutil.which("strace"), "--seccomp-bpf", "-f", "-ttt", "-e",
                        "trace=execve,rt_sigaction", "-o", str(log), str(SCRIPT), "--version"],
                       env=env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
        text = log.read_text()
    stamps = [float(m.group(1)) for m in re.finditer(r"^\d+\s+(\d+\.\d+) execve\(", text, re.M)]
    sigint = [float(m.group(1)) for m in re.finditer(
        r"^\d+\s+(\d+\.\d+) rt_sigaction\(SIGINT, \{sa_handler=0x", text, re.M)]
    if not stamps or len(sigint) < 2:
        return None
    return 1000 * (sigint[0] - stamps[-1]), 1000 * (sigint[1] - stamps[-1])


def timeline(runs: int) -> str:
    if not shutil.which("strace"):
        return "strace not found"
    times = sorted((t for t in (handler_times() for _ in range(runs)) if t), key=lambda t: t[1] - t[0])
    if not times:
        return "no SIGINT handlers seen in the traces"
    py, ours = (statistics.median(t[i] for t in times) for i in (0, 1))
    gaps = [b - a for a, b in times]
    return (f"over {len(times)} strace runs (median): Python's SIGINT handler at {py:.1f} ms after "
            f"execve, the command's at {ours:.1f} ms; window of a KeyboardInterrupt traceback "
            f"{statistics.median(gaps):.1f} ms (min {gaps[0]:.1f}, max {gaps[-1]:.1f})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=20, help="runs per delay (default 20)")
    ap.add_argument("--delays", default="0,1,2,5,10,20,50", help="ms after spawn, comma-separated")
    ap.add_argument("--timeline", type=int, default=0, metavar="N",
                    help="also time the handlers with N strace runs")
    args = ap.parse_args()
    delays = [float(d) for d in args.delays.split(",")]
    with tempfile.TemporaryDirectory(prefix="startup-") as tmp:
        mesh = make_mesh(Path(tmp))
        results = {d: Counter(one(mesh, d) for _ in range(args.runs)) for d in delays}
    kinds = sorted({k for c in results.values() for k in c})
    print("| delay (ms) | " + " | ".join(kinds) + " |")
    print("|---|" + "---|" * len(kinds))
    for d, c in results.items():
        print(f"| {d:g} | " + " | ".join(str(c[k]) for k in kinds) + " |")
    total = sum(n for c in results.values() for k, n in c.items() if k.startswith("traceback"))
    print(f"tracebacks: {total} of {args.runs * len(delays)} runs")
    for line in ODD[:5]:
        print("unexpected:", line)
    if args.timeline:
        print(timeline(args.timeline))


if __name__ == "__main__":
    main()
