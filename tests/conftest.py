import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scmc.routes import NoidSpec, Options, UnduloidSpec, generate

ROOT = Path(__file__).resolve().parents[1]


def run_cli(*args: str, cwd: str | os.PathLike | None = None) -> subprocess.CompletedProcess:
    """Run ``scmc-fab`` as a user would (a fresh interpreter), capturing output; the one way
    the tests start the command line."""
    return subprocess.run([sys.executable, "-m", "scmc.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=600)


def central_differences(residual, x, h: float):
    """Dense Jacobian of ``residual(x)`` by central differences of step h, column by column."""
    fd = np.empty((len(residual(x)), len(x)))
    for k in range(len(x)):
        e = np.zeros_like(x)
        e[k] = h
        fd[:, k] = (residual(x + e) - residual(x - e)) / (2 * h)
    return fd


@pytest.fixture(scope="session")
def unduloid_16():

    sol = generate(UnduloidSpec(0.3, (16, 16), 0.08))
    return sol.mesh, sol


@pytest.fixture(scope="session")
def small_export(tmp_path_factory) -> Path:
    """A folder holding ``m.json`` (reliability_support's small unduloid mesh) and ``fab``, its
    export by the command line with ``-q --no-preview --no-glb``: the earlier output of this
    tool that the folder-rule and fuzz tests start from. Read-only: a test copies it first
    (an export's files do not depend on the paths of its mesh or its folder)."""
    from reliability_support import run_cli as run_reliably
    from reliability_support import assert_contract, write_small_mesh

    root = tmp_path_factory.mktemp("small-export")
    mesh = write_small_mesh(root / "m.json")
    assert_contract(run_reliably("export", str(mesh), "--out", str(root / "fab"), "-q",
                                 "--no-preview", "--no-glb"), 0)
    return root


@pytest.fixture(scope="session")
def window_net():
    """The S-CMC of the window film (examples/boundaries/window.json at V = 1 m³, 0.1 m
    triangles) at 0.2 m cells, cut at the film's wire: the mesh the clipping and wire-export
    tests draw their own wires on. Shared: a test changes a copy (``dataclasses.replace``)."""
    from scmc import MeshSpec, read_boundary, solve_film

    film = solve_film(read_boundary(ROOT / "examples" / "boundaries" / "window.json"), volume=1.0,
                      edge_length=0.1)
    return generate(MeshSpec(film, edge_length=0.2)).mesh


@pytest.fixture(scope="session")
def dome():
    """The half trinoid dome (scale 8 m, 384 panels) and its gridshell at the default sizes."""
    from fabrication.export import ExportOptions
    from fabrication.gridshell import build_gridshell

    mesh = generate(NoidSpec(half=True), Options(scale=8.0)).mesh
    return mesh, build_gridshell(mesh, ExportOptions().resolved(mesh.units))
