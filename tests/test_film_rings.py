"""Films between two coaxial rings against the rotational CMC profile (Delaunay surfaces),
integrated independently with scipy's solve_ivp, and the catenoid at H = 0."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from scmc.film.wires import boundary_from_json_dict
from scmc.film.solve import solve_film

HALF = 0.5          # rings of radius 1 at z = -0.5 and z = +0.5


def rings(n: int) -> object:
    t = 2 * np.pi * np.arange(n) / n
    c = np.column_stack([np.cos(t), np.sin(t), np.zeros(n)])
    return boundary_from_json_dict({"format": "scmc-boundary", "version": 1, "curves": [
        (c + [0, 0, -HALF]).tolist(), (c + [0, 0, HALF]).tolist()]})


def profile(H: float, r0: float):
    """r(z) of the rotational surface of mean curvature H (outward normal) with r(0) = r0,
    r'(0) = 0:  r'' = (1 + r'^2) / r - 2H (1 + r'^2)^(3/2)."""
    def rhs(z, y):
        r, p = y
        return [p, (1 + p * p) / r - 2 * H * (1 + p * p) ** 1.5]
    return solve_ivp(rhs, (0.0, HALF), [r0, 0.0], rtol=1e-12, atol=1e-13, dense_output=True)


def neck_radius(H: float, guess: float) -> float:
    """The r0 whose profile passes through the ring r(0.5) = 1, nearest to ``guess``."""
    return brentq(lambda r0: profile(H, r0).y[0, -1] - 1.0, guess - 0.05, guess + 0.05, xtol=1e-14)


def compare(res, H: float):
    x = res.x
    rad, z = np.hypot(x[:, 0], x[:, 1]), x[:, 2]
    r0 = neck_radius(H, rad[np.argmin(np.abs(z))])
    sol = profile(H, r0)
    exact = sol.sol(np.abs(z))[0]
    zz = np.linspace(0, HALF, 2001)
    rr = sol.sol(zz)[0]
    volume = 2 * np.pi * np.sum((rr[1:] ** 2 + rr[:-1] ** 2) / 2 * np.diff(zz))
    return np.abs(rad - exact).max(), volume


@pytest.fixture(scope="module")
def catenoids():
    return {h: solve_film(rings(int(np.ceil(2 * np.pi / h))), mean_curvature=0.0, edge_length=h)
            for h in (0.1, 0.05)}


def test_catenoid_between_rings(catenoids):
    # a cosh(z / a) through the rings: a cosh(0.5 / a) = 1, the outer (stable) root
    a = brentq(lambda a: a * np.cosh(HALF / a) - 1.0, 0.6, 1.0, xtol=1e-15)
    errs = []
    for h, res in sorted(catenoids.items()):
        assert res.residual <= 1e-10 and res.mean_curvature == 0.0
        x = res.x
        errs.append(np.abs(np.hypot(x[:, 0], x[:, 1]) - a * np.cosh(x[:, 2] / a)).max())
        assert res.min_angle_deg >= 20.0
    exact_v = np.pi * a * a * (HALF + a / 2 * np.sinh(2 * HALF / a))
    fine = catenoids[0.05]
    fine_err, coarse_err = errs          # h = 0.05, then h = 0.1
    assert fine_err <= 2e-4
    assert abs(fine.volume - exact_v) <= 1e-3 * exact_v
    assert np.log(coarse_err / fine_err) / np.log(2) > 1.7


def test_delaunay_piece_matches_the_profile_ode():
    for H in (0.8, 1.2):          # unduloid-like bulge below and above the cylinder's H = 0.5
        res = solve_film(rings(126), mean_curvature=H, edge_length=0.05)
        assert res.residual <= 1e-10 and res.newton_iterations <= 10
        err, volume = compare(res, H)
        assert err <= 2e-3, (H, err)
        # inscribed polyhedron and polygon caps: an O(h^2) volume deficit
        assert abs(res.volume - volume) <= 3e-3 * volume, (H, res.volume, volume)


def test_volume_mode_between_rings_agrees_with_mean_curvature_mode():
    by_h = solve_film(rings(63), mean_curvature=0.8, edge_length=0.1)
    by_v = solve_film(rings(63), volume=by_h.volume, edge_length=0.1)
    assert by_v.residual <= 1e-10 and abs(by_v.volume - by_h.volume) <= 1e-11
    # the two continuations remesh differently: agreement to the discretisation error
    assert abs(by_v.mean_curvature - 0.8) <= 5e-4
