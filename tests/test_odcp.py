"""ODCP Newton: exact Jacobian, convergence from the Gauss-image start, clear failures."""

import numpy as np
import pytest

from scmc.errors import ConvergenceError
from scmc.gauss_map import boundary_angles, initial_radii
from scmc.odcp import angle_targets, gamma_from_radius, residual_and_jacobian, solve_odcp, theta
from scmc.surfaces.unduloid import unduloid_patch
from conftest import central_differences


def test_theta_is_napier_form():
    a, b = np.array([0.05, 0.3, 1.0]), np.array([0.07, 0.2, 0.4])
    g = lambda x: np.log(np.tan(x / 2))
    napier = np.arctan(np.exp(g(b) - g(a))) + np.arctan(np.exp(g(b) + g(a)))
    assert np.allclose(theta(a, b), napier, rtol=0, atol=1e-14)


def test_jacobian_matches_finite_differences():
    net = unduloid_patch(0.3, (6, 5), 0.15)
    phi = boundary_angles(net.mesh, net.normals)
    rng = np.random.default_rng(1)
    g = gamma_from_radius(initial_radii(net.mesh, net.normals)) + 0.05 * rng.standard_normal(
        net.mesh.n_vertices + net.mesh.n_faces)
    tgt = angle_targets(net.mesh, phi)
    _, J = residual_and_jacobian(g, net.mesh, tgt, net.t)
    J = J.toarray()
    fd = central_differences(lambda x: residual_and_jacobian(x, net.mesh, tgt, net.t, jacobian=False)[0],
                             g, 1e-6)
    assert np.max(np.abs(fd - J)) < 1e-8 * np.max(np.abs(J))
    assert np.count_nonzero(J) <= 4 * 4 * net.mesh.n_faces       # sparse: local couplings only


@pytest.mark.parametrize("neck,cells,step", [(0.3, (16, 16), 0.08), (0.3, (12, 8), 0.1),
                                             (0.2, (30, 10), 0.05), (0.45, (10, 40), 0.05),
                                             (0.3, (64, 64), 0.02)])
def test_newton_converges_fast(neck, cells, step):
    net = unduloid_patch(neck, cells, step)
    res = solve_odcp(net.mesh, net.t, boundary_angles(net.mesh, net.normals),
                     initial_radii(net.mesh, net.normals))
    assert res.success and res.iterations <= 8
    assert res.residual_history[res.iterations] <= 1e-12
    assert res.residual <= 1e-16                                    # extended-precision polish
    p = res.packing
    assert np.all(p.R_vertex > p.r_vertex)
    assert np.allclose(np.cos(p.r_face) / np.cos(p.R_face), net.t, rtol=1e-15)


def test_t_beyond_feasible_range_is_reported_with_its_history():
    net = unduloid_patch(0.3, (16, 16), 0.08)
    res = solve_odcp(net.mesh, 1.05, boundary_angles(net.mesh, net.normals),
                     initial_radii(net.mesh, net.normals))
    assert not res.success and "collapsing" in res.message
    # the history up to the failed step: the last accepted iterate, still far from a solution
    assert res.iterations >= 1 and len(res.residual_history) >= res.iterations
    assert res.residual_history[-1] > 1e-3
    assert res.packing.r_vertex.shape == (net.mesh.n_vertices,)
    with pytest.raises(ConvergenceError, match="collapsing") as info:
        res.require()
    assert info.value.result is res


def test_inconsistent_boundary_angles_are_reported():
    net = unduloid_patch(0.3, (8, 8), 0.08)
    phi = boundary_angles(net.mesh, net.normals)
    phi[net.mesh.is_boundary_vertex] *= 1.8      # far from any packing of this net
    res = solve_odcp(net.mesh, net.t, phi, initial_radii(net.mesh, net.normals))
    # the line search stalls far from a solution: Newton's failure, naming the boundary angles
    assert not res.success and res.residual > 1.0
    with pytest.raises(ConvergenceError, match="did not converge .* the boundary angles are inconsistent"):
        res.require()
