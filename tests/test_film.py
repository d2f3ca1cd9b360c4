"""Films on fixed wires against exact answers: the spherical cap on the unit circle (H, shape,
second-order convergence), mode agreement, Newton's quadratic convergence, exact derivatives."""

from __future__ import annotations

import numpy as np
import pytest

from scmc.film import energy
from scmc.film.wires import boundary_from_json_dict
from scmc.film.triangulation import min_angle_deg
from scmc.film.solve import FilmNotConverged, NoSolution, solve_film
from scmc.film.system import FilmSystem

H_CAP = 0.5                                   # cap height on the unit circle
R_CAP = (1 + H_CAP ** 2) / (2 * H_CAP)        # 1.25
V_CAP = np.pi * H_CAP * (3 + H_CAP ** 2) / 6


def circle_boundary(n: int = 128, radius: float = 1.0) -> object:
    t = 2 * np.pi * np.arange(n) / n
    pts = np.column_stack([radius * np.cos(t), radius * np.sin(t), np.zeros(n)])
    return boundary_from_json_dict({"format": "scmc-boundary", "version": 1, "curves": [pts.tolist()]})


def sphere_distance(x: np.ndarray) -> np.ndarray:
    centre = np.array([0.0, 0.0, H_CAP - R_CAP])
    return np.abs(np.linalg.norm(x - centre, axis=1) - R_CAP)


@pytest.fixture(scope="module")
def caps():
    """The cap at three edge lengths (the boundary polygon refined with the mesh)."""
    out = {}
    for h in (0.1, 0.05, 0.025):
        n = int(np.ceil(2 * np.pi / h))
        out[h] = solve_film(circle_boundary(n), volume=V_CAP, edge_length=h)
    return out


def test_cap_mean_curvature_and_sphere_distance(caps):
    fine = caps[0.025]
    assert len(fine.faces) <= 20000
    assert abs(fine.mean_curvature - 1 / R_CAP) <= 1e-3
    assert sphere_distance(fine.x).max() <= 1e-3 * R_CAP
    assert abs(fine.volume - V_CAP) <= 1e-12
    assert fine.min_angle_deg >= 20.0


def test_cap_converges_at_second_order(caps):
    hs = sorted(caps)
    err_h = [abs(caps[h].mean_curvature - 1 / R_CAP) for h in hs]
    err_x = [sphere_distance(caps[h].x).max() for h in hs]
    for err in (err_h, err_x):
        orders = np.diff(np.log(err)) / np.diff(np.log(hs))
        assert np.all((orders > 1.8) & (orders < 2.3)), orders


def test_newton_converges_quadratically(caps):
    for res in caps.values():
        hist = res.residual_history
        assert hist[-1] <= 1e-10 and res.newton_iterations <= 10
        # each step about squares the residual (log b / log a >= 1.6) until round-off
        for a, b in zip(hist, hist[1:]):
            if a < 1e-2 and b > 1e-13:
                assert np.log(b) / np.log(a) >= 1.6, hist


def test_residual_is_the_normal_force_balance(caps):
    """Recompute the reported residual from the written geometry alone."""
    res = caps[0.05]
    film = FilmSystem(res.mesh, circle_boundary(int(np.ceil(2 * np.pi / 0.05))))
    ga, gv = film.gradients(res.x)
    inner = res.mesh.kind == 0
    n = res.normals[inner]
    f = np.einsum("ij,ij->i", ga[inner] - res.pressure * gv[inner], n)
    assert np.linalg.norm(f) / np.linalg.norm(ga) <= 2e-10
    # H = lambda / 2: the normal part of the area gradient is 2H times the volume gradient
    ratio = np.einsum("ij,ij->i", ga[inner], n) / np.einsum("ij,ij->i", gv[inner], n)
    assert np.ptp(ratio) / 2 <= 1e-8 and abs(ratio.mean() / 2 - res.mean_curvature) <= 1e-8


def test_volume_mean_curvature_and_height_modes_agree(caps):
    ref = caps[0.05]
    b = circle_boundary(int(np.ceil(2 * np.pi / 0.05)))
    by_h = solve_film(b, mean_curvature=ref.mean_curvature, edge_length=0.05)
    assert abs(by_h.volume - ref.volume) <= 2e-4 * ref.volume
    by_z = solve_film(b, height=H_CAP, edge_length=0.05)
    assert abs(by_z.apex_height - H_CAP) <= 1e-10
    assert abs(by_z.mean_curvature - 1 / R_CAP) <= 2e-3
    assert abs(by_z.volume - V_CAP) <= 2e-3 * V_CAP


def test_exact_hessians_against_finite_differences():
    rng = np.random.default_rng(7)
    x = rng.normal(size=(6, 3))
    faces = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 2], [3, 2, 5]])
    ref = rng.normal(size=3)
    eps = 1e-6
    for value, grad, hess in ((energy.area, energy.area_gradient, energy.area_hessian),
                              (lambda x, f: energy.volume(x, f, ref),
                               lambda x, f: energy.volume_gradient(x, f, ref),
                               lambda x, f: energy.volume_hessian(x, f, ref))):
        g, H = grad(x, faces).ravel(), hess(x, faces).toarray()
        for i in range(18):
            d = np.zeros(18)
            d[i] = eps
            d = d.reshape(6, 3)
            assert abs((value(x + d, faces) - value(x - d, faces)) / (2 * eps) - g[i]) < 1e-8
            col = (grad(x + d, faces) - grad(x - d, faces)).ravel() / (2 * eps)
            assert np.abs(col - H[:, i]).max() < 1e-7
        assert np.abs(H - H.T).max() < 1e-14


def test_reduced_hessian_equals_projected_full_hessian():
    res = solve_film(circle_boundary(24), volume=0.3, edge_length=0.3)
    film = FilmSystem(res.mesh, circle_boundary(24))
    rng = np.random.default_rng(3)
    x = res.x + 0.02 * rng.normal(size=res.x.shape) * (res.mesh.kind == 0)[:, None]
    D = film.directions(x)
    ha, hv = film.hessians(x)
    full = (D.T @ (ha - 0.9 * hv) @ D).toarray()
    assert np.abs(full - film.reduced_hessian(x, 0.9, D).toarray()).max() <= 1e-12 * np.abs(full).max()


def test_volume_is_independent_of_the_reference_point(caps):
    res = caps[0.1]
    film = FilmSystem(res.mesh, circle_boundary(int(np.ceil(2 * np.pi / 0.1))))
    xa, fa = film._all(res.x)
    vols = [energy.volume(xa, fa, np.array(c)) for c in ([0, 0, 0], [5, -3, 2], [-40, 7, 100])]
    # round-off grows with the cube of the distance to the reference point
    assert abs(vols[1] - vols[0]) <= 1e-13 and abs(vols[2] - vols[0]) <= 1e-15 * 110 ** 3
    assert abs(vols[0] - res.volume) <= 1e-12


def test_mean_curvature_beyond_the_flux_bound_has_no_solution():
    with pytest.raises(NoSolution, match="L / \\(2 S\\)"):
        solve_film(circle_boundary(64), mean_curvature=1.05, edge_length=0.2)


def test_newton_failure_is_a_failed_check():
    with pytest.raises(FilmNotConverged) as err:
        solve_film(circle_boundary(64), volume=1.0, edge_length=0.1, max_newton=0)
    assert err.value.exit_code == 1


def test_square_window_quality_and_symmetry():
    sq = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]]
    b = boundary_from_json_dict({"format": "scmc-boundary", "version": 1, "curves": [sq]})
    res = solve_film(b, volume=1.0, edge_length=0.08)
    assert res.residual <= 1e-10 and res.newton_iterations <= 10
    assert min_angle_deg(res.x, res.faces) >= 20.0
    # no flipped triangle: every face normal points up-ish on this moderate bubble
    m = energy.face_normals(res.x, res.faces)
    assert (m[:, 2] > 0).all()
    # the apex sits over the centre and the film is a graph bulging up
    top = res.x[np.argmax(res.x[:, 2])]
    assert np.hypot(top[0], top[1]) <= 0.12
    assert (res.x[:, 2] >= -1e-12).all()


def test_mean_curvature_past_the_fold_has_no_solution():
    """On a 2 x 0.5 rectangle the flux bound allows |H| <= 2.5, but H(V) peaks near 2.17 (a
    long window carries at most about the half cylinder's H = 2): the continuation sees the
    fold and refuses, while H = 1.5 below it is solved."""
    rect = [[-1, -0.25, 0], [1, -0.25, 0], [1, 0.25, 0], [-1, 0.25, 0]]
    b = boundary_from_json_dict({"format": "scmc-boundary", "version": 1, "curves": [rect]})
    ok = solve_film(b, mean_curvature=1.5, edge_length=0.05)
    assert ok.residual <= 1e-10 and ok.mean_curvature == 1.5
    with pytest.raises(NoSolution, match="peaks at about 2.1"):
        solve_film(b, mean_curvature=2.3, edge_length=0.05)


def test_past_the_hemisphere_the_remeshed_film_keeps_its_quality():
    res = solve_film(circle_boundary(64), volume=3.0, edge_length=0.1)
    # a cap beyond the hemisphere: the sphere through the unit circle with this volume
    R = 1 / res.mean_curvature
    h = R + np.sqrt(R * R - 1)
    # the film stretched to ~4x its area without edge splits: a coarse (~2 %) discretisation
    assert abs(np.pi * h * h * (3 * R - h) / 3 - 3.0) <= 0.06
    assert res.flips > 0 and res.min_angle_deg >= 20.0
    assert res.residual <= 1e-10


def test_same_input_same_film_bytes():
    from scmc.film.io import ply_bytes

    runs = [solve_film(circle_boundary(48), volume=0.5, edge_length=0.15) for _ in range(2)]
    assert ply_bytes(runs[0].x, runs[0].faces, runs[0].normals) == \
        ply_bytes(runs[1].x, runs[1].faces, runs[1].normals)
    assert runs[0].figures()["residual_history"] == runs[1].figures()["residual_history"]


def test_the_pictures_mean_curvature_is_the_films_own():
    """The film picture colours H averaged over discs: on an inflated window it is the solver's
    H (its Lagrange multiplier / 2) at every interior vertex to a fraction of a percent, where
    the pointwise estimate it replaced strays by tens of percent."""
    from scmc.film.figure import disc_mean_curvature, principal_curvatures
    from scmc.film.wires import boundary_from_json_dict

    b = boundary_from_json_dict({"format": "scmc-boundary", "version": 1, "units": "m",
                                 "curves": [[[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]]})
    res = solve_film(b, volume=1.0, edge_length=0.08)
    H, D = principal_curvatures(res.x, res.faces)
    Hd, rho = disc_mean_curvature(res.x, res.faces, H, D)
    inner = np.isfinite(Hd)
    assert inner.sum() > 0.8 * len(Hd) and rho > 0
    assert np.abs(Hd[inner] / res.mean_curvature - 1).max() < 2e-3
    assert np.abs(H[inner] / res.mean_curvature - 1).max() > 0.05
