"""The analytic input: Kenmotsu unduloid, cross-checked against the profile ODE."""

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from scmc.errors import SCMCError
from scmc.surfaces.unduloid import Unduloid, unduloid_patch


@pytest.mark.parametrize("neck", [0.1, 0.3, 0.45])
def test_conformal_cmc_and_hopf_constant(neck):
    s = Unduloid(neck)
    u = np.linspace(-4, 4, 101)
    x, y, xu, yu, *_ = s.profile(u)
    assert np.max(np.abs(xu ** 2 + yu ** 2 - y ** 2)) < 1e-14      # metric y²(du² + dv²)
    kp, km = s.principal_curvatures(u)
    assert np.max(np.abs(kp + km - 2.0)) < 1e-12                   # H = 1
    assert np.max(np.abs((kp - km) / 2 * y ** 2 - (neck - neck ** 2))) < 1e-13
    assert s.R * np.sqrt(1 - s.m) == pytest.approx(neck, rel=1e-14)      # y at the neck
    assert y.max() == pytest.approx(1 - neck, rel=1e-12)                  # bulge at u = 0


def test_profile_matches_ode_integration():
    """Profile ODE in arclength: dx/ds = cos ψ, dy/ds = sin ψ, dψ/ds = cos ψ / y − 2H."""
    s = Unduloid(0.3)
    us = np.linspace(0.0, 3.0, 13)
    arclen = [quad(lambda u: float(s.profile(u)[1]), 0.0, u1, epsabs=1e-13, epsrel=1e-13)[0] for u1 in us]
    sol = solve_ivp(lambda _, z: [np.cos(z[2]), np.sin(z[2]), np.cos(z[2]) / z[1] - 2.0],
                    (0.0, arclen[-1]), [0.0, 1 - 0.3, 0.0], t_eval=arclen, rtol=1e-12, atol=1e-13)
    x, y, *_ = s.profile(us)
    assert np.max(np.abs(sol.y[0] - x)) < 1e-9
    assert np.max(np.abs(sol.y[1] - y)) < 1e-9


def test_normal_and_distance():
    s = Unduloid(0.3)
    u, v = np.array([0.3, -0.7]), np.array([0.2, 1.0])
    p, n = s.point(u, v), s.normal(u, v)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    assert np.allclose(s.distance(p + 0.01 * n), 0.01, atol=1e-12)


@pytest.mark.parametrize("neck", [0.0, 0.5, -0.1, 0.7])
def test_rejects_bad_neck(neck):
    with pytest.raises(SCMCError, match="neck"):
        Unduloid(neck)


def test_patch_may_cross_the_parabolic_line_and_be_centred_on_the_neck():
    surf = Unduloid(0.3)
    u_star = surf.inflection_u()
    kp, km = surf.principal_curvatures(np.array([u_star]))
    assert abs(km[0]) < 1e-13 and 0 < u_star < surf.u_neck        # K = 0 between bulge and neck
    net = unduloid_patch(0.3, (40, 8), 0.1)                          # |u| up to 2 > u*
    assert net.params["u"] == [-2.0, 2.0] and "centre_u" not in net.params
    neck = unduloid_patch(0.3, (4, 4), 0.1, centre="neck")
    assert neck.params["centre_u"] == surf.u_neck
    _, y, *_ = surf.profile(np.array([surf.u_neck]))
    assert np.hypot(*neck.points[2 * 5 + 2, :2]) == pytest.approx(0.3, rel=1e-12)   # on the neck
    assert y[0] == pytest.approx(0.3, rel=1e-12)
    with pytest.raises(SCMCError, match="patch centre"):
        unduloid_patch(0.3, (4, 4), 0.1, centre=float("nan"))


def test_family_one_is_the_larger_curvature():
    net = unduloid_patch(0.3, (6, 4), 0.1)
    u = np.array(net.params["u"])
    kp, km = Unduloid(0.3).principal_curvatures(u)
    assert np.all(kp > km)        # parallels (v-edges, family 1) curve more
    fam1 = net.mesh.edges[net.mesh.family == 1]
    assert np.all(fam1[:, 1] - fam1[:, 0] == 1)   # v-neighbours are consecutive indices
