"""The README's Python quick start runs as printed, and the README stays a front door."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

from oracles import faces_inside_outline, faces_over_outline, panel_faces
from scmc.checks import check_mesh
from scmc.codec import read_scmc_mesh

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_python_quick_start_runs_the_whole_chain(tmp_path):
    code = re.search(r"## Python.*?```python\n(.*?)```", README, re.S).group(1)
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    (tmp_path / "quick.py").write_text(code, encoding="utf-8")
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, "quick.py"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    mesh = read_scmc_mesh(tmp_path / "window.json")     # re-read, re-checked independently
    report = check_mesh(mesh)
    assert report.ok, report.summary()
    assert (tmp_path / "window.png").stat().st_size > 0
    # the gridshell is cut at its wire: glass for every face inside it, none beyond it; slivers
    # along the wire narrower than the joint have none (the edge beam covers them)
    outline = mesh.meta["wires"]["outline"]
    over = set(np.flatnonzero(faces_over_outline(mesh.vertices, mesh.faces, outline)).tolist())
    inside = set(np.flatnonzero(faces_inside_outline(mesh.vertices, mesh.faces, outline)).tolist())
    glass = panel_faces(tmp_path / "fab")
    assert inside <= glass <= over and len(over) < mesh.n_faces
    assert f"{len(glass)} panels on " in proc.stdout
    assert (tmp_path / "nesting" / "nesting.csv").is_file()


def test_readme_is_a_front_door():
    lines = README.splitlines()
    assert len(lines) <= 200
    for link in re.findall(r"\]\(([^)#]+)", README):     # every relative link resolves
        if not link.startswith("http"):
            assert (ROOT / link).exists(), link
