"""`generate mesh` refuses oversized nets before tracing them, and a flat mesh by name.

Before, the 250,000-cell limit was checked after the grid had been traced: `--cells 1e9`,
`--edge-length 1e-6` or `--step 1e-9` ran for minutes in "trace the grid" with growing memory;
and a planar mesh (H = 0, K = 0) gave RuntimeWarnings and a message about combing the line field.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
import trimesh
from conftest import run_cli
from scipy.spatial import Delaunay

from scmc.film.wires import boundary_from_json_dict
from scmc.film.io import ply_bytes
from scmc.film.solve import solve_film
from scmc.net.samples import unduloid_triangulation


@pytest.fixture(scope="module")
def films(tmp_path_factory):
    """A window film (the whole-film route) and an unduloid patch with curvature-line sides
    (the route without umbilics), as PLY files."""
    folder = tmp_path_factory.mktemp("films")
    b = boundary_from_json_dict({"format": "scmc-boundary", "version": 1, "units": "m",
                                 "curves": [[[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]]})
    f = solve_film(b, volume=1.0, edge_length=0.1)
    window = folder / "window.ply"
    window.write_bytes(ply_bytes(f.x, f.faces, f.normals))
    X, T, _ = unduloid_triangulation(0.3, (-0.6, 0.6), (0.0, 1.0), 3000)
    patch = folder / "patch.ply"
    trimesh.Trimesh(X, T, process=False).export(patch)
    return {"window": window, "patch": patch}


@pytest.mark.parametrize("film", ["window", "patch"])
@pytest.mark.parametrize("size", [["--cells", "1000000000"], ["--edge-length", "1e-6"], ["--step", "1e-9"]])
def test_an_oversized_net_is_refused_before_it_is_traced(tmp_path, films, film, size):
    out = tmp_path / "mesh.json"
    start = time.perf_counter()
    proc = run_cli("generate", "mesh", str(films[film]), *size, "-o", str(out), "--no-preview", "-q")
    seconds = time.perf_counter() - start
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "cells (at most 250000; --max-cells raises the limit)" in lines[0]
    assert seconds < 15 and not out.exists()


def test_the_cell_limit_is_the_users(tmp_path, films):
    """A net of about 90 cells passes by default and is refused under --max-cells 50,
    with the estimate within a factor of two of the cells traced."""
    out = tmp_path / "mesh.json"
    proc = run_cli("generate", "mesh", str(films["patch"]), "--edge-length", "0.08", "-o", str(out),
                   "--no-preview", "-q")
    assert proc.returncode == 0, proc.stderr
    cells = json.loads(out.read_text())["meta"]["net"]["cells"]
    assert cells > 60
    proc = run_cli("generate", "mesh", str(films["patch"]), "--edge-length", "0.08", "--max-cells", "50",
                   "-o", str(tmp_path / "small.json"), "--no-preview", "-q")
    assert proc.returncode == 2 and "at most 50" in proc.stderr
    estimate = float(proc.stderr.split("about ")[1].split(" cells")[0])
    assert 0.5 * cells < estimate < 2 * cells


def test_a_planar_mesh_is_refused_as_a_minimal_surface_in_one_line(tmp_path):
    P = np.random.default_rng(1).uniform(-1, 1, (400, 2))
    plane = tmp_path / "plane.ply"
    trimesh.Trimesh(np.column_stack([P, np.zeros(len(P))]), Delaunay(P).simplices).export(plane)
    proc = run_cli("generate", "mesh", str(plane), "--edge-length", "0.2", "-o", str(tmp_path / "m.json"),
                   "--no-preview", "-q")
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "minimal surface" in proc.stderr
    assert "Warning" not in proc.stderr
