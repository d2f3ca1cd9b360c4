"""Surface Evolver (Brakke) as an independent film solver: the square window 2 × 2 m with
volume 1 m³, refined to a regular mesh with a vertex on the axis, exported as OBJ and OFF.

Evolver is an oracle for the tests, never a dependency of scmc: :func:`evolver` installs
Debian's ``evolver-nox`` when it is missing and the tests run as root, or says why not.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

WINDOW_FE = Path(__file__).with_name("evolver_window.fe")


def evolver() -> tuple[str | None, str]:
    """(path of the evolver program, or None, and the reason it is missing)."""
    found = shutil.which("evolver") or shutil.which("evolver-nox-d")
    if found:
        return found, ""
    if os.geteuid() != 0 or not shutil.which("apt-get"):
        return None, "Surface Evolver is not installed (apt-get install evolver-nox needs root)"
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    try:
        done = subprocess.run(["apt-get", "install", "-y", "evolver-nox"], capture_output=True,
                              text=True, timeout=600, env=env)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return None, f"apt-get install evolver-nox failed ({exc})"
    found = shutil.which("evolver") or shutil.which("evolver-nox-d")
    if found is None:
        return None, f"apt-get install evolver-nox failed: {done.stderr.strip()[-200:]}"
    return found, ""


@dataclass
class EvolverFilm:
    obj: Path            # our export: every vertex once, 17 significant digits
    off: Path            # Evolver's own OFF output (P 6): 6 decimals, spare vertices
    pressure: float      # the volume constraint's Lagrange multiplier: 2H
    volume: float
    triangles: int


def square_window_film(program: str, folder: Path, refinements: int = 6) -> EvolverFilm:
    """Evolve the window film: gradient steps on the coarse mesh, then ``refinements`` 1→4
    refinements of the 8 triangles, each followed by Newton steps (``hessian``) to
    convergence. 8 · 4**6 = 32768 triangles at 6."""
    folder.mkdir(parents=True, exist_ok=True)
    fe = folder / "window.fe"
    fe.write_text(WINDOW_FE.read_text())
    steps = ["g 20", "r", "g 20", "r", "g 50", "hessian", "hessian"]
    steps += ["r", "hessian", "hessian"] * max(refinements - 2, 0)
    script = "; ".join(steps) + ";\n" + "\n".join([
        'printf "PRESSURE %.17g\\n", body[1].pressure;',
        'printf "VOLUME %.17g\\n", body[1].volume;',
        'printf "FACETS %d\\n", facet_count;',
        'export_obj >>> "film.obj";',
        "P", "6", "film.off", "q", ""])
    (folder / "run.cmd").write_text(script)
    done = subprocess.run([program, "-f", "run.cmd", "window.fe"], cwd=folder, capture_output=True,
                          text=True, timeout=600, stdin=subprocess.DEVNULL)
    values = {}
    for line in done.stdout.splitlines():
        key, _, rest = line.partition(" ")
        if key in ("PRESSURE", "VOLUME", "FACETS"):
            values[key] = float(rest)
    if len(values) != 3 or not (folder / "film.obj").exists():
        raise RuntimeError(f"Surface Evolver did not finish: {done.stdout[-500:]}{done.stderr[-500:]}")
    return EvolverFilm(obj=folder / "film.obj", off=folder / "film.off",
                       pressure=values["PRESSURE"], volume=values["VOLUME"],
                       triangles=int(values["FACETS"]))
