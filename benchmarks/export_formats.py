"""Export time of the 8,064-edge unduloid per choice of formats, baseline side by side.

Runs ``scmc-fab export`` in a fresh interpreter for each format set: the baseline is the set
the export wrote before the trade formats (STEP, DXF, glTF), then every format. CPU s sums the
export and the processes it forks (``wait4``), a figure that depends little on other load; wall
s does, so the load average is printed with it. Usage:
``python benchmarks/export_formats.py [--cells M] [--repeat K]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from publish import publish, recording  # benchmarks/publish.py, beside this script

SETS = (("step,dxf,glb (baseline)", "step,dxf,glb"), ("all six", "step,dxf,glb,3dm,ifc,report"),
        ("3dm,ifc,report", "3dm,ifc,report"))


def run(mesh: str, formats: str, out: str) -> tuple[float, float, float]:
    """(wall s, CPU s, load average at the start) of one export."""
    load = os.getloadavg()[0]
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "scmc.cli", "export", mesh, "--out", out, "-q",
                             "--formats", formats], stderr=subprocess.PIPE, text=True)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"export --formats {formats} failed: {proc.stderr.read().strip()}")
    return wall, usage.ru_utime + usage.ru_stime, load


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=63)
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        mesh = os.path.join(folder, "mesh.json")
        subprocess.run([sys.executable, "-m", "scmc.cli", "generate", "unduloid", "--neck", "0.3",
                        "--cells", str(args.cells), str(args.cells), "--step", "0.03", "--scale", "40",
                        "-o", mesh, "--no-preview"], check=True, capture_output=True)
        print(f"{'formats':<26} {'wall s':>7} {'CPU s':>7} {'load':>5}")
        for label, formats in SETS:
            for k in range(args.repeat):
                wall, cpu, load = run(mesh, formats, os.path.join(folder, f"out{k}"))
                print(f"{label:<26} {wall:7.1f} {cpu:7.1f} {load:5.1f}", flush=True)
    return 0


if __name__ == "__main__":
    with recording() as printed:
        code = main(sys.argv[1:])
    publish("export_formats", printed.getvalue())
    sys.exit(code)
