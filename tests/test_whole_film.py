"""The whole-film mesh route (scmc.net.holomorphic, scmc.net.cone_net, scmc.net.whole_film).

Answers the code does not produce: a Hopf field built from a known polynomial (its zeros
and orders), the symmetry of the wires (the umbilic of a square or triangle window lies on its
axis; those of a rectangle are mirror pairs) — which the route never assumes — and every
S-CMC invariant re-verified by :func:`scmc.checks.check_mesh` at 1e-9.
"""

import numpy as np
import pytest
from scipy.spatial import Delaunay

from scmc.routes import MeshSpec, generate
from scmc.checks import check_mesh
from scmc.errors import SCMCError
from scmc.film.wires import boundary_from_json_dict
from scmc.film.solve import solve_film
from scmc.net import holomorphic
from scmc.net.curvature import Curvature
from scmc.net.conformal import conformal_map, dz_dzeta
from scmc.net.trisurface import surface_from_arrays
from scmc.net.cone_net import locate_z

CELL = 0.05         # net cells of the films below (m); the films are 2 m wide


def _film(corners, volume, edge=0.04):
    b = boundary_from_json_dict({"format": "scmc-boundary", "version": 1, "units": "m",
                                 "curves": [corners]})
    f = solve_film(b, volume=volume, edge_length=edge)
    return surface_from_arrays(f.x, f.faces, units="m", source="film")


@pytest.fixture(scope="module")
def square():
    return _film([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], 1.0)


@pytest.fixture(scope="module")
def triangle():
    r = 2 / np.sqrt(3)
    return _film([[r * np.cos(a), r * np.sin(a), 0] for a in np.pi / 2 + 2 * np.pi / 3 * np.arange(3)], 0.3)


@pytest.fixture(scope="module")
def rectangle():
    return _film([[-1, -0.5, 0], [1, -0.5, 0], [1, 0.5, 0], [-1, 0.5, 0]], 0.3, edge=0.03)


# --- the holomorphic fit on a field of known zeros ----------------------------------------

def _flat_disc(n=40, seed=3):
    rng = np.random.default_rng(seed)
    ang = np.linspace(0, 2 * np.pi, 4 * n, endpoint=False)
    rim = np.column_stack([np.cos(ang), np.sin(ang)])
    inner = rng.uniform(-1, 1, (4000, 2))
    inner = inner[np.linalg.norm(inner, axis=1) < 0.97]
    P = np.r_[rim, inner]
    X = np.column_stack([P, np.zeros(len(P))])
    return surface_from_arrays(X, Delaunay(P).simplices)


def test_fit_finds_the_zeros_and_orders_of_a_known_field():
    """q = conj(Q(ξ) e^{2iα}) in each face frame (α: the frame's angle in the plane) for
    Q(ξ) = (ξ − a)² (ξ − b)(ξ − c), c outside the disc: one double zero at a, one simple at b,
    recovered at their positions on the surface with their orders, from the argument
    principle too."""
    surf = _flat_disc()
    a, b, c = 0.3 + 0.2j, -0.4 - 0.1j, 1.6 + 0.3j
    X, F = surf.vertices, surf.faces
    e1 = X[F[:, 1]] - X[F[:, 0]]
    alpha = np.arctan2(e1[:, 1], e1[:, 0])
    assert np.all(surf.face_normals[:, 2] > 0)          # face frames (b1, n × b1) as in the xy-plane
    xi = X[F].mean(axis=1)[:, :2] @ np.array([1, 1j])
    q = np.conj((xi - a) ** 2 * (xi - b) * (xi - c) * np.exp(2j * alpha))
    curv = Curvature(normals=np.tile([0, 0, 1.0], (len(X), 1)), shape=np.zeros((len(X), 3, 3)),
                     H_vertex=np.ones(len(X)), face_frame=np.zeros((len(F), 2, 3)), hopf=q,
                     H_face=np.ones(len(F)), flipped=False)
    whole, z, _ = holomorphic.whole_hopf(surf, curv, conformal_map(surf), 1.0, lambda area: 0.05)
    orders = sorted(zr.order for zr in whole.zeros)
    assert orders == [1, 2]
    for zr in whole.zeros:
        f, bary = locate_z(surf, z, zr.z)
        p = bary @ X[F[f], :2]
        expect = a if zr.order == 2 else b
        assert abs(complex(*p) - expect) < 2e-3
    assert sorted(whole.info["winding"]) == [1, 2]


def test_relative_period_of_a_monomial_is_its_closed_form():
    """∫_0^x √(ζ²) dζ = x²/2 for Q = ζ²."""
    assert holomorphic.relative_period(lambda z: z ** 2, 0j, 0.7 + 0j) == pytest.approx(0.245, rel=1e-12)


# --- whole films from inflate -------------------------------------------------------------

def _interior_valences(res):
    m = res.route.grid.mesh
    return m.valence[~m.is_boundary_vertex]


def _check(res, span=2.0):
    rep = check_mesh(res.mesh, tol=1e-9)
    assert all(r.residual <= r.tol for r in rep.rows), [(r.name, r.residual) for r in rep.rows]
    meta = res.mesh.meta
    assert meta["distance_to_input"]["max"] <= 0.01 * span * 1.0 + 1e-12
    assert 1 - meta["net"]["uncovered_fraction"] >= 0.90
    # both signs: the corners along the wires are anticlastic, the centre synclastic
    sign = res.mesh.curvature_sign
    assert (sign < 0).sum() > 0.1 * len(sign) and (sign > 0).sum() > 0.1 * len(sign)


def test_square_window_is_one_s_cmc_with_a_valence_eight_umbilic_on_its_axis(square):
    res = generate(MeshSpec(square, edge_length=CELL))
    _check(res)
    v = _interior_valences(res)
    assert sorted(set(v.tolist())) == [4, 8] and (v == 8).sum() == 1
    [u] = res.route.umbilics
    assert u.order == 2 and np.linalg.norm(u.position[:2]) < 0.25 * CELL


def test_triangle_window_has_a_valence_six_umbilic_on_its_axis(triangle):
    res = generate(MeshSpec(triangle, edge_length=CELL))
    _check(res)
    v = _interior_valences(res)
    assert (v == 6).sum() == 1 and set(v.tolist()) <= {4, 6}
    [u] = res.route.umbilics
    assert u.order == 1 and np.linalg.norm(u.position[:2]) < 0.25 * CELL


def test_rectangle_umbilics_are_a_mirror_pair_stable_under_refinement(rectangle):
    """Two simple zeros on the long axis, symmetric under x ↦ −x, y ↦ −y (never assumed),
    at the same place on a coarser film."""
    res = generate(MeshSpec(rectangle, edge_length=CELL))
    _check(res)
    p = np.array(sorted([u.position for u in res.route.umbilics], key=lambda x: x[0]))
    assert [u.order for u in res.route.umbilics] == [1, 1]
    assert np.abs(p[0, :2] + p[1, :2]).max() < 0.1 * CELL      # mirror images of each other
    assert np.abs(p[:, 1]).max() < 0.1 * CELL                  # on the long axis
    coarse = generate(MeshSpec(_film([[-1, -0.5, 0], [1, -0.5, 0], [1, 0.5, 0], [-1, 0.5, 0]], 0.3,
                                 edge=0.05), edge_length=2 * CELL))
    q = np.array(sorted([u.position for u in coarse.route.umbilics], key=lambda x: x[0]))
    assert np.linalg.norm(q - p, axis=1).max() < CELL


def test_the_boundary_fit_brings_the_rectangles_corners_onto_the_film(rectangle):
    """Where a parabolic line meets a wire, the edge-length boundary alone leaves the corner
    cells more than 1 % of the span off the film; the fitted chord targets bring them within."""
    plain = generate(MeshSpec(rectangle, edge_length=CELL, fit_boundary=False, reach_wires=False))
    fitted = generate(MeshSpec(rectangle, edge_length=CELL, reach_wires=False))
    before = plain.mesh.meta["distance_to_input"]["max_over_span"]
    after = fitted.mesh.meta["distance_to_input"]["max_over_span"]
    assert before > 0.01 and after < 0.01 and after < 0.6 * before
    fit = fitted.mesh.meta["net"]["boundary_fit"]
    assert fit["max_over_span_before"] == pytest.approx(before, rel=1e-9)
    assert fitted.mesh.n_faces == plain.mesh.n_faces            # the same net, another boundary


def test_a_sphere_piece_and_a_minimal_surface_are_still_refused():
    t = np.linspace(0, 0.6, 12)
    P = np.array([[r * np.cos(a), r * np.sin(a)] for r in t[1:] for a in np.linspace(0, 2 * np.pi, 24, endpoint=False)])
    P = np.r_[[[0, 0]], P]
    X = np.column_stack([P, np.sqrt(1 - np.sum(P ** 2, axis=1))])
    with pytest.raises(SCMCError, match="umbilic"):
        generate(MeshSpec(surface_from_arrays(X, Delaunay(P).simplices), edge_length=0.1))
    u, v = P[:, 0] * 1.3, P[:, 1] * 1.3                                 # Enneper's surface: H = 0
    Xe = np.column_stack([u - u ** 3 / 3 + u * v ** 2, v - v ** 3 / 3 + v * u ** 2, u ** 2 - v ** 2])
    with pytest.raises(SCMCError, match="minimal"):
        generate(MeshSpec(surface_from_arrays(Xe, Delaunay(P).simplices), edge_length=0.1))


def _flat_notched_disc(n=48, seed=5):
    """The half annulus 0.5 < |ξ| < 1.5, Re ξ > 0: a chart with a pocket (the inner half disc)."""
    rng = np.random.default_rng(seed)
    outer = 1.5 * np.exp(1j * np.linspace(-np.pi / 2, np.pi / 2, 3 * n))
    inner = 0.5 * np.exp(1j * np.linspace(np.pi / 2, -np.pi / 2, n))[1:-1]
    axis = np.r_[np.linspace(1.5j, 0.5j, n // 2, endpoint=False)[1:], np.linspace(-0.5j, -1.5j, n // 2, endpoint=False)[1:]]
    inside = rng.uniform(-1.5, 1.5, (6000, 2)) @ np.array([1, 1j])
    inside = inside[(inside.real > 0.02) & (np.abs(inside) > 0.52) & (np.abs(inside) < 1.48)]
    pts = np.r_[outer, inner, axis, inside]
    P = np.column_stack([pts.real, pts.imag])
    tri = Delaunay(P).simplices
    c = P[tri].mean(axis=1) @ np.array([1, 1j])
    tri = tri[(np.abs(c) > 0.5) & (c.real > 0)]
    u, v = P[tri[:, 1]] - P[tri[:, 0]], P[tri[:, 2]] - P[tri[:, 0]]
    tri = tri[u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0] > 0]
    return surface_from_arrays(np.column_stack([P, np.zeros(len(P))]), tri)


def test_a_chart_with_a_pocket_gets_a_pole_and_its_laurent_series():
    """Q(ξ) = (ξ − b) exp(0.4/ξ) on the half annulus: holomorphic on the film, singular at the
    centre of its pocket. A polynomial converges slowly there; with the pole the pocket gets
    (at its point farthest from the film, ξ = 0) the fit is close to exact and finds the zero
    b where it is."""
    surf = _flat_notched_disc()
    assert len(surf.boundary_loops) == 1
    b = 0.9 + 0.3j
    X, F = surf.vertices, surf.faces
    e1 = X[F[:, 1]] - X[F[:, 0]]
    alpha = np.arctan2(e1[:, 1], e1[:, 0])
    xi = X[F].mean(axis=1)[:, :2] @ np.array([1, 1j])
    q = np.conj((xi - b) * np.exp(0.4 / xi) * np.exp(2j * alpha))
    curv = Curvature(normals=np.tile([0, 0, 1.0], (len(X), 1)), shape=np.zeros((len(X), 3, 3)),
                     H_vertex=np.ones(len(X)), face_frame=np.zeros((len(F), 2, 3)), hopf=q,
                     H_face=np.ones(len(F)), flipped=False)
    whole, z, _ = holomorphic.whole_hopf(surf, curv, conformal_map(surf), 1.0, lambda area: 0.05)
    fit = whole.fit
    assert len(fit.poles) == 1
    pole = fit.poles[0].a
    # the pole is where ξ = 0 lands in the chart: the point of the pocket farthest from the film
    ends = [int(np.argmin(np.abs(xi_v - (X[:, 0] + 1j * X[:, 1])))) for xi_v in (0.5j, -0.5j)]
    assert abs(pole - 0.5 * (z[ends[0]] + z[ends[1]])) < 0.05 * abs(z[ends[0]] - z[ends[1]])
    assert fit.residual_rms < 1e-6
    # the plain polynomial: still a 1 % residual at 40 terms (the pole needs under 20)
    plain, res = holomorphic.fit_whole(surf, curv, z, dz_dzeta(surf, z), poles=None)
    assert fit.n_terms < 20 and min(res) > 1e-3
    (zero,) = whole.zeros
    f, bary = locate_z(surf, z, zero.z)
    assert zero.order == 1 and abs(complex(*(bary @ X[F[f], :2])) - b) < 1e-3


def test_rounding_offsets_and_the_step_that_moves_umbilics_least():
    """Two umbilics half a cell apart across the curvature lines: rounding moves them half a
    cell; the largest step under which they move at most 0.2 of a cell is 0.5/0.8 = 0.625 of
    it (0.5/f within 0.2 of a whole number: f ≤ 0.625 or f ≥ 2.5)."""
    from scmc.net.rounding import commensurate_factor, rounding_offset
    from scmc.net.whole_film import grid_rounding

    seps = [np.array([0.5]), np.array([-3.0])]
    assert rounding_offset(seps) == pytest.approx(0.5)
    assert commensurate_factor(seps, 0.2) == pytest.approx(0.625, abs=2e-3)   # the scan's resolution
    assert rounding_offset(seps, 0.625) == pytest.approx(0.2)
    info, hint = grid_rounding(seps, 0.05)
    assert "--edge-length 0.0312" in hint and info["largest_offset_cells"] == pytest.approx(0.5)
    assert grid_rounding([np.array([2.0]), np.zeros(0)], 0.05)[1] == ""
