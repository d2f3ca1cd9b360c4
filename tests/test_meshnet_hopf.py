"""The Hopf differential fitted as a holomorphic polynomial (scmc.net.hopf), on inputs whose
conformal map, Hopf differential or symmetry is known in closed form."""

import numpy as np
import pytest
from scipy.spatial import Delaunay, cKDTree

from scmc.net import conformal, hopf
from scmc.net.curvature import cmc_report, curvature
from scmc.net.samples import unduloid_triangulation
from scmc.net.trisurface import surface_from_arrays
from scmc.surfaces.unduloid import Unduloid

NECK, HALF = 0.3, 0.64


def _disc(n_sides: int, rings: int = 12, seed: int = 0, radius: float = 1.0):
    """A planar Delaunay disc bounded by a regular n-gon, interior points jittered."""
    rng = np.random.default_rng(seed)
    corners = radius * np.exp(2j * np.pi * np.arange(n_sides) / n_sides)
    pts = [corners[k] + (corners[(k + 1) % n_sides] - corners[k]) * s
           for k in range(n_sides) for s in np.linspace(0, 1, rings, endpoint=False)]
    inner = []
    h = radius / rings
    for x in np.arange(-radius, radius, h):
        for y in np.arange(-radius, radius, h):
            p = complex(x, y) + h * 0.3 * complex(*rng.uniform(-1, 1, 2))
            # inside the polygon with a margin
            if all(((p - corners[k]) * np.conj(corners[(k + 1) % n_sides] - corners[k])).imag
                   < -0.4 * h * abs(corners[1] - corners[0]) for k in range(n_sides)):
                inner.append(p)
    P = np.array(pts + inner)
    P2 = np.column_stack([P.real, P.imag])
    tri = Delaunay(P2).simplices
    return P2, tri


def test_conformal_map_of_a_plane_piece_is_a_similarity():
    P, tri = _disc(5)
    X = np.column_stack([P, np.zeros(len(P))])
    surf = surface_from_arrays(X, tri)
    z = conformal.conformal_map(surf)
    zeta = surf.vertices[:, 0] + 1j * surf.vertices[:, 1]
    A = np.column_stack([zeta, np.ones(len(zeta))])
    coef, *_ = np.linalg.lstsq(A, z, rcond=None)
    assert np.max(np.abs(A @ coef - z)) < 1e-10 * np.ptp(z.real)


@pytest.mark.parametrize("n", [3, 4, 5, 6])
def test_boundary_symmetry_finds_the_order_of_a_regular_polygon(n):
    P, tri = _disc(n, rings=8)
    X = np.column_stack([P, 0.1 * (1 - np.sum(P ** 2, axis=1))])     # a bump over the polygon
    sym = hopf.boundary_symmetry(surface_from_arrays(X, tri))
    assert sym is not None and sym.order == n
    assert sym.umbilic_order == (n - 2)
    assert np.linalg.norm(sym.centre[:2]) < 1e-9
    assert abs(abs(sym.axis[2]) - 1) < 1e-12


def test_a_rectangle_has_no_symmetry_of_order_three_or_more():
    P = np.array([[x, y] for x in np.linspace(0, 2, 11) for y in np.linspace(0, 1, 6)])
    X = np.column_stack([P, np.zeros(len(P))])
    assert hopf.boundary_symmetry(surface_from_arrays(X, Delaunay(P).simplices)) is None


def test_inserted_vertex_has_a_delaunay_fan():
    P, tri = _disc(4, rings=10, seed=2)
    X = np.column_stack([P, np.zeros(len(P))])
    f = int(np.argmin(np.linalg.norm(P[tri].mean(axis=1) - [0.013, -0.021], axis=1)))
    p = np.r_[X[tri[f]].mean(axis=0)]
    X2, F2, v = conformal.insert_vertex(X, tri, f, p)
    surf = surface_from_arrays(X2, F2)               # still a valid manifold triangulation
    assert surf.n_faces == len(tri) + 2
    # every edge at the new vertex is locally Delaunay: opposite angles sum to at most π
    fan = [tuple(t) for t in F2.tolist() if v in t]
    assert len(fan) >= 3
    he = {}
    for t in F2.tolist():
        for k in range(3):
            he[(t[k], t[(k + 1) % 3])] = t
    for t in fan:
        k = t.index(v)
        x, y = t[(k + 1) % 3], t[(k + 2) % 3]
        other = he.get((y, x))
        if other is None:
            continue
        d = [u for u in other if u not in (x, y)][0]

        def ang(o, a, b):
            u, w = X2[a] - X2[o], X2[b] - X2[o]
            return np.arctan2(np.linalg.norm(np.cross(u, w)), u @ w)

        assert ang(v, x, y) + ang(d, y, x) <= np.pi + 1e-9


def test_refined_fan_has_small_angles_and_the_same_surface():
    P, tri = _disc(6, rings=6, seed=1)
    X = np.column_stack([P, 0.2 * P[:, 0] ** 2])
    # a vertex next to a boundary edge: the angle facing it is nearly π, and no flip helps
    surf = surface_from_arrays(X, tri)
    a, b = surf.boundary_edges[0]
    f = int(np.nonzero(((surf.faces == a) | (surf.faces == b)).sum(axis=1) == 2)[0][0])
    c = [u for u in surf.faces[f].tolist() if u not in (a, b)][0]
    p = 0.48 * (surf.vertices[a] + surf.vertices[b]) + 0.04 * surf.vertices[c]
    X, tri = surf.vertices, surf.faces
    X2, F2, v = conformal.insert_vertex(X, tri, f, p)
    limit = 0.8 * 2 * np.pi / 4                          # an order-2 cone doubles the angles

    def fan_angles(X, F):
        out = []
        for t in F[(F == v).any(axis=1)].tolist():
            k = t.index(v)
            a, b = X[t[(k + 1) % 3]] - X[v], X[t[(k + 2) % 3]] - X[v]
            out.append(np.arctan2(np.linalg.norm(np.cross(a, b)), a @ b))
        return np.array(out)

    assert fan_angles(X2, F2).max() > limit
    X3, F3 = conformal.refine_fan(X2, F2, v, limit)
    s2, s3 = surface_from_arrays(X2, F2), surface_from_arrays(X3, F3)
    assert s3.face_areas.sum() == pytest.approx(s2.face_areas.sum(), rel=1e-12)
    assert fan_angles(X3, F3).max() < limit


@pytest.fixture(scope="module")
def bulge():
    X, T, P = unduloid_triangulation(NECK, (-HALF, HALF), (-HALF, HALF), 8_000, seed=5)
    surf = surface_from_arrays(X, T, source="bulge")
    _, i = cKDTree(X).query(surf.vertices)
    return surf, P[i]


def test_fitted_hopf_differential_of_the_unduloid_gives_its_analytic_chart(bulge):
    """The LSCM parameter z is one conformal parameter among many (any holomorphic function of
    another), so Q(z) itself is not fixed; w = ∫√Q dz is: the analytic curvature-line chart
    ±√q (v, u) of the unduloid, up to translation."""
    surf, uv = bulge
    curv = curvature(surf)
    H = cmc_report(surf, curv).H_mean
    z = conformal.conformal_map(surf)
    c = int(np.argmin(np.linalg.norm(uv, axis=1)))
    z = z - z[c]
    fit = hopf.fit_hopf(surf, curv, z, 0, 1, 6)
    assert fit.residual_rms < 1e-2
    w = np.sqrt(H) * fit.w(z)
    q = Unduloid(NECK).hopf
    A = np.column_stack([uv, np.ones(len(uv))])
    for part, analytic in ((w.real, 1), (w.imag, 0)):
        coef, *_ = np.linalg.lstsq(A, part, rcond=None)
        assert abs(coef[analytic]) == pytest.approx(np.sqrt(q), rel=2e-3)
        assert abs(coef[1 - analytic]) < 2e-3 * np.sqrt(q)
        assert np.max(np.abs(A @ coef - part)) < 2e-3 * np.ptp(part)


def test_w_of_a_monomial_is_its_closed_form():
    """Q = c z^m: w = √c z^{(m+2)/2} / ((m + 2)/2), principal branch."""
    for m, n in ((2, 4), (1, 3), (0, 1)):
        c = 2.5 - 0.7j
        fit = hopf.HopfFit(m=m, n=n, coef=np.array([c]), scale=1.0, residual_rms=0.0)
        z = np.array([0.3 + 0.1j, -0.2 + 0.4j, 0.05 - 0.6j])
        exact = np.sqrt(c) * z ** ((m + 2) / 2) / ((m + 2) / 2)
        assert np.max(np.abs(fit.w(z) - exact)) < 1e-12
