"""S-CMC n-noids: singular vertices, mirror seams, planar ends, symmetry (the paper's Fig. 1)."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from conftest import run_cli
from oracles import measured_scale, measured_t
from scmc.routes import NoidSpec, Options, generate
from scmc.planar_boundary import PlanarBoundary, solve_planar_boundaries
from scmc.checks import check_mesh
from scmc.errors import SCMCError
from scmc.gauss_map import initial_radii
from scmc.codec import read_scmc_mesh
from scmc.surfaces.noid_piece import noid_piece


@pytest.fixture(scope="module")
def trinoid():
    sol = generate(NoidSpec())
    return sol.mesh, sol


def rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def symmetry_error(X: np.ndarray, g: np.ndarray) -> float:
    """Largest distance from a mapped vertex to the nearest vertex, relative to the span."""
    d, _ = cKDTree(X).query(X @ g.T)
    return float(d.max() / np.ptp(X, axis=0).max())


def plane_residual(P: np.ndarray) -> float:
    c = P - P.mean(axis=0)
    return float(np.linalg.svd(c, compute_uv=False)[-1] / np.sqrt(len(P)))


def test_invariants_valences_and_boundaries(trinoid):
    mesh, sol = trinoid
    report = check_mesh(mesh)
    assert report.ok, report.table()
    q = mesh.combinatorics
    val = q.valence[~q.is_boundary_vertex]
    assert np.sum(val == 6) == 2 and np.all((val == 4) | (val == 6))
    six = np.nonzero((q.valence == 6) & ~q.is_boundary_vertex)[0]
    assert np.allclose(mesh.vertices[six, :2], 0, atol=1e-12 * np.ptp(mesh.vertices))  # on the axis
    assert len(q.boundary_loops) == 3
    span = np.ptp(mesh.vertices, axis=0).max()
    for loop in q.boundary_loops:
        P = mesh.vertices[loop]
        # Max distance to the best plane, relative to the span.
        c = P - P.mean(axis=0)
        n = np.linalg.svd(c)[2][-1]
        assert np.abs(c @ n).max() / span < 1e-9
        assert abs(abs(n[2])) < 1e-9                        # vertical ends at zero tilt
    assert sol.route.boundary.outer_residual_history[-1] < 1e-13
    assert mesh.meta["solver"]["seam_mismatch"] < 1e-12 * span


def test_symmetry_group(trinoid):
    mesh, _ = trinoid
    X = mesh.vertices
    assert symmetry_error(X, rot_z(2 * np.pi / 3)) < 1e-9
    assert symmetry_error(X, np.diag([1.0, -1.0, 1.0])) < 1e-9          # vertical mirror
    assert symmetry_error(X, np.diag([1.0, 1.0, -1.0])) < 1e-9          # equator (tilt 0)
    assert symmetry_error(X, rot_z(np.pi / 3)) > 1e-3                   # not 6-fold
    # The Gauss map has the same symmetry, vertex by vertex.
    d, idx = cKDTree(X).query(X @ rot_z(2 * np.pi / 3).T)
    assert np.abs(mesh.gauss[idx] - mesh.gauss @ rot_z(2 * np.pi / 3).T).max() < 1e-12


@pytest.mark.parametrize("t, cells", [(1.0001, (8, 16)), (1.0006, (8, 16)), (1.0005, (8, 24)),
                                      (1.004, (4, 12))])
def test_morphologies_pass_the_same_checks(t, cells):
    sol = generate(NoidSpec(cells=cells), Options(t=t))
    mesh = sol.mesh
    assert check_mesh(mesh).ok
    q = mesh.combinatorics
    span = np.ptp(mesh.vertices, axis=0).max()
    for loop in q.boundary_loops:
        P = mesh.vertices[loop] - mesh.vertices[loop].mean(axis=0)
        assert np.abs(P @ np.linalg.svd(P)[2][-1]).max() / span < 1e-9
    assert symmetry_error(mesh.vertices, rot_z(2 * np.pi / 3)) < 1e-9
    assert measured_t(mesh) == pytest.approx(t, rel=0, abs=1e-12)


def test_tilted_ends_only_close_as_a_cut_sphere():
    """Grid combinatorics are symmetric top/bottom: with tilted ends the two halves of the
    azimuth-0 mirror only become coplanar at t = 1, where M+ is a translate of G (a discrete
    unit sphere cut by three tilted planes)."""
    mesh = generate(NoidSpec(ends=3, cells=(8, 16), end_tilt=10.0)).mesh
    assert check_mesh(mesh).ok
    assert mesh.t == pytest.approx(1.0, abs=1e-12)
    M = mesh.vertices - mesh.vertices.mean(axis=0)
    assert np.abs(np.linalg.norm(mesh.gauss, axis=1) - 1).max() < 0.1     # |G| = 1/cos R
    assert np.abs(M - (mesh.gauss - mesh.gauss.mean(axis=0))).max() < 1e-9


def test_four_noid_has_valence_eight_umbilics():
    mesh = generate(NoidSpec(ends=4, cells=(8, 16)), Options(t=1.0005)).mesh
    assert check_mesh(mesh).ok
    q = mesh.combinatorics
    val = q.valence[~q.is_boundary_vertex]
    assert np.sum(val == 8) == 2 and np.all((val == 4) | (val == 8))
    assert symmetry_error(mesh.vertices, rot_z(np.pi / 2)) < 1e-9


def test_planar_condition_on_an_interior_vertex_is_rejected():
    piece = noid_piece(3, (4, 8), np.radians(30))
    phi = np.full(piece.mesh.n_vertices, np.pi)
    with pytest.raises(SCMCError, match="interior vertex"):
        solve_planar_boundaries(piece.mesh, 1.001, phi, [PlanarBoundary(np.array([11]), np.array([1.0, 0, 0]), 0.8)],
                                initial_radii(piece.mesh, piece.start_normals), root=0)


def test_non_square_conditions_are_rejected():
    piece = noid_piece(3, (4, 8), np.radians(30))
    phi = np.full(piece.mesh.n_vertices, np.pi)
    phi[[piece.corners["U_top"], piece.corners["U_bot"]]] = np.pi / 3
    with pytest.raises(SCMCError, match="not square"):
        solve_planar_boundaries(piece.mesh, 1.001, phi, [PlanarBoundary(piece.sides["end"], piece.end_normal, 0.8)],
                                initial_radii(piece.mesh, piece.start_normals), root=0,
                                extra=lambda lay, od: np.zeros(2), free_t=True)


def test_infeasible_parameters_are_reported():
    with pytest.raises(SCMCError, match="no S-CMC 3-noid"):
        generate(NoidSpec(ends=3, cells=(16, 16)), Options(t=1.0005))


def test_cli_generate_trinoid(tmp_path):
    out = tmp_path / "tri.json"
    proc = run_cli("generate", "trinoid", "-o", str(out), "--scale", "8")
    assert proc.returncode == 0, proc.stderr
    assert out.with_suffix(".png").exists()
    mesh = read_scmc_mesh(out)
    # a trinoid read back from the file: three planar ends, the 3-fold symmetry, two
    # valence-6 umbilics; its t measured on G, its scale as 1/|H| of every face
    span = np.ptp(mesh.vertices, axis=0).max()
    q = mesh.combinatorics
    assert len(q.boundary_loops) == 3 and all(plane_residual(mesh.vertices[loop]) / span < 1e-9
                                              for loop in q.boundary_loops)
    assert symmetry_error(mesh.vertices, rot_z(2 * np.pi / 3)) < 1e-9
    assert np.sum(q.valence[~q.is_boundary_vertex] == 6) == 2
    assert measured_t(mesh) == pytest.approx(mesh.t, abs=1e-12)
    assert np.abs(measured_scale(mesh) - 8.0).max() < 1e-9 * 8.0
    assert run_cli("check", str(out)).returncode == 0
    for bad, needle in ((["--end-angle", "70"], "end angle"), (["--cells", "1", "4"], "cells"),
                        (["--t", "0.5"], "t"), (["--end-angle", "30", "--t", "1.001"], "not allowed")):
        p = run_cli("generate", "trinoid", *bad, "-o", str(tmp_path / "bad.json"))
        assert p.returncode == 2 and needle in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "bad.json").exists()
