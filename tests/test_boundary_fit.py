"""The boundary fit of the whole-film route (scmc.net.boundary_fit): its packing sensitivity is
the derivative of the exact solve, and the fit brings the S-CMC onto the film."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from scmc.checks import check_mesh
from scmc.dirichlet import edge_length_system, solve_signed_odcp_edge_lengths
from scmc.film.solve import solve_film
from scmc.film.wires import boundary_from_json_dict
from scmc.net.boundary_fit import fit_boundary_lengths
from scmc.net.distance import distance_to_surface
from scmc.net.trisurface import surface_from_arrays
from scmc.net.whole_film import mirror_angles
from scmc.odcp import ODCPOptions
from scmc.routes import MeshSpec, generate
from scmc.routes.mesh import node_edge_lengths

R3 = 2 / np.sqrt(3)


@pytest.fixture(scope="module")
def triangle():
    corners = [[R3 * np.cos(a), R3 * np.sin(a), 0] for a in np.pi / 2 + 2 * np.pi / 3 * np.arange(3)]
    b = boundary_from_json_dict({"format": "scmc-boundary", "version": 1, "units": "m",
                                 "curves": [corners]})
    f = solve_film(b, volume=0.3, edge_length=0.06)
    surf = surface_from_arrays(f.x, f.faces, units="m", source="film")
    sol = generate(MeshSpec(surf, edge_length=0.1, fit_boundary=False, reach_wires=False))
    return surf, sol


def test_the_packing_sensitivity_is_the_derivative_of_the_solve(triangle):
    """dx/dL by the implicit function theorem (one LU of the ODCP's Jacobian) against central
    differences of two full Newton solves at L ± h e."""
    _, sol = triangle
    net, mesh, t = sol.net, sol.net.mesh, sol.t
    phi = mirror_angles(mesh, net.points, net.normals)
    L = node_edge_lengths(mesh, net.points)
    x = sol.odcp.packing.signed_all()
    system, rows, verts = edge_length_system(mesh, t, np.where(x[:mesh.n_vertices] < 0, -1, 1), L, phi)
    F, J = system(x, True)
    assert np.abs(F).max() < 1e-12            # the route's packing solves this very system
    v = verts[len(verts) // 3]
    rhs = np.zeros(J.shape[0])
    rhs[rows[list(verts).index(v)]] = 1.0
    ift = spla.splu(J.tocsc()).solve(rhs)
    h = 1e-5 * L[v]
    opts = ODCPOptions()
    up, down = L.copy(), L.copy()
    up[v] += h
    down[v] -= h
    xu = solve_signed_odcp_edge_lengths(mesh, t, x, up, opts, phi).require().packing.signed_all()
    xd = solve_signed_odcp_edge_lengths(mesh, t, x, down, opts, phi).require().packing.signed_all()
    fd = (xu - xd) / (2 * h)
    assert np.abs(ift - fd).max() < 1e-6 * np.abs(fd).max()


def test_the_fit_lowers_the_distance_and_keeps_the_packing_exact(triangle):
    surf, sol = triangle
    net, mesh = sol.net, sol.net.mesh
    H = sol.route.cmc.H_mean
    phi = mirror_angles(mesh, net.points, net.normals)
    L = node_edge_lengths(mesh, net.points)
    fit = fit_boundary_lengths(mesh, sol.t, net.normals, net.points / H, surf, sol.odcp, L, phi)
    info = fit.info
    assert info["steps"] >= 1 and info["max_over_span_after"] < info["max_over_span_before"]
    assert fit.odcp.success and fit.odcp.residual_history[-1] < 1e-12
    # the figure the fit reports is the route's own measure, recomputed here independently
    fitted = generate(MeshSpec(surf, edge_length=0.1, reach_wires=False))
    d, _ = distance_to_surface(surf, fitted.mesh.vertices - surf.info.get("origin", np.zeros(3)))
    assert d.max() / surf.span == pytest.approx(info["max_over_span_after"], rel=1e-6)
    assert fitted.mesh.meta["net"]["boundary_fit"]["max_over_span_after"] == pytest.approx(
        info["max_over_span_after"], rel=1e-9)
    report = check_mesh(fitted.mesh, tol=1e-9)
    assert report.ok, report.summary()


def test_the_command_line_can_keep_the_chord_lengths(tmp_path, triangle):
    """``generate mesh --no-boundary-fit`` is the library's fit_boundary=False, byte for byte in
    its geometry; without the flag the file records the fit."""
    import json

    from scmc.film.io import write_mesh
    from conftest import run_cli

    surf, plain = triangle
    ply = tmp_path / "film.ply"
    write_mesh(ply, "ply", surf.vertices, surf.faces, np.zeros_like(surf.vertices))
    out = tmp_path / "net.json"
    proc = run_cli("generate", "mesh", str(ply), "--edge-length", "0.1", "--no-boundary-fit",
                   "--inside-wires", "-o", str(out), "--no-preview", "-q")
    assert proc.returncode == 0, proc.stderr
    meta = json.loads(out.read_text())["meta"]
    assert "boundary_fit" not in meta["net"]
    assert meta["distance_to_input"]["max_over_span"] == pytest.approx(
        plain.mesh.meta["distance_to_input"]["max_over_span"], rel=1e-9)
