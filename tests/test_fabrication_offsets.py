"""Orthotropic edge-offset check (docs/method.md): exact on generated meshes, failing on a perturbed one."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fabrication.offsets import PROPERTIES, check_offsets
from scmc.routes import Options, UnduloidSpec, generate
from scmc.errors import SCMCError


@pytest.fixture(scope="module")
def acceptance_mesh():

    return generate(UnduloidSpec(0.3, (12, 8), 0.1), Options(scale=10)).mesh


@pytest.fixture(scope="module")
def minus_mesh():

    return generate(UnduloidSpec(0.3, (10, 10), 0.08), Options(scale=5, sheet="minus")).mesh


def perturbed(mesh, vertex: int, amount: float):
    V = mesh.vertices.copy()
    V[vertex] += amount * np.array([0.3, -0.5, 0.8])
    return dataclasses.replace(mesh, vertices=V)


@pytest.mark.parametrize("h", [0.05, 0.12, 0.5])
def test_residuals_exact_on_generated_mesh(acceptance_mesh, h):
    report = check_offsets(acceptance_mesh, h, tol=1e-9)
    assert report.ok, report.table()
    for key, value in report.maxima.items():
        assert value <= 1e-9, key
    assert len(report.node_worst()) == acceptance_mesh.n_vertices


def test_both_sides_and_minus_branch(minus_mesh):
    for side in (-1, 1):
        report = check_offsets(minus_mesh, 0.1, tol=1e-9, side=side)
        assert report.ok, report.table()


def test_distances_are_h_and_th(acceptance_mesh):
    """The offset edge lines sit at h (family 1) and t·h (family 2): recomputed here directly."""
    m, h = acceptance_mesh, 0.12
    a, b = m.edges.T
    u = m.vertices[b] - m.vertices[a]
    u /= np.linalg.norm(u, axis=1)[:, None]
    off = -h * m.gauss[a]
    d = np.linalg.norm(off - (off * u).sum(1)[:, None] * u, axis=1)
    assert np.allclose(d[m.family == 1], h, rtol=1e-12, atol=0)
    assert np.allclose(d[m.family == 2], m.t * h, rtol=1e-12, atol=0)
    assert m.t > 1.0005  # the two heights really differ


def test_perturbed_vertex_fails_and_is_named(acceptance_mesh):
    edge = np.linalg.norm(np.diff(acceptance_mesh.vertices[acceptance_mesh.edges], axis=1), axis=2).mean()
    bad = perturbed(acceptance_mesh, 50, 1e-5 * edge)
    report = check_offsets(bad, 0.12, tol=1e-9)
    assert not report.ok
    worst = report.worst(5)
    assert worst[0][2] > 1e-7
    neighbours = set(acceptance_mesh.edges[(acceptance_mesh.edges == 50).any(axis=1)].ravel())
    assert {v for v, _, _ in worst[:3]} <= neighbours
    assert "FAIL" in report.table()
    # vertex 50 carries the largest residual of all its edges, so it ranks first or second
    assert 50 in {v for v, _, _ in worst[:2]} and "node 50 " in report.summary()
    stack = np.stack(list(report.edge_residuals.values()))
    failing = np.flatnonzero((stack > report.tol).any(axis=0))
    own = np.flatnonzero((acceptance_mesh.edges == 50).any(axis=1))
    assert set(failing) == set(own)  # exactly the perturbed vertex's edges fail
    # only the perturbed vertex's own edges are affected
    others = np.setdiff1d(np.arange(bad.n_vertices), list(neighbours))
    assert report.node_worst()[others].max() <= 1e-9


def test_table_and_json(acceptance_mesh):
    report = check_offsets(acceptance_mesh, 0.12)
    lines = report.table().splitlines()
    assert len(lines) == 2 + len(PROPERTIES)
    assert all(line.endswith("PASS") for line in lines[2:])
    data = report.to_json_dict()
    assert data["ok"] is True and len(data["nodes"]) == acceptance_mesh.n_vertices
    assert set(data["maxima"]) == {key for _, key in PROPERTIES}


@pytest.mark.parametrize("h", [0.0, -0.1, float("nan")])
def test_bad_height(acceptance_mesh, h):
    with pytest.raises(SCMCError):
        check_offsets(acceptance_mesh, h)


def test_check_cli_with_beam_height(acceptance_mesh, tmp_path):
    """``scmc-fab check --beam-height`` prints the offset table and passes on a generated mesh."""
    from conftest import run_cli
    from scmc.codec import write_scmc_mesh

    path = tmp_path / "mesh.json"
    write_scmc_mesh(acceptance_mesh, path)
    proc = run_cli("check", str(path), "--beam-height", "0.12")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "edge-line distance" in proc.stdout and "FAIL" not in proc.stdout
    bad = perturbed(acceptance_mesh, 50, 1e-3)
    write_scmc_mesh(bad, path)
    proc = run_cli("check", str(path), "--beam-height", "0.12")
    assert proc.returncode == 1
