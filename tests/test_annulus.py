"""The chart of a film with a hole and the periodic net (scmc.net.annulus).

Independent answers: the period of w = ∫ √Q dz around a Delaunay unduloid (and its limit, the
round cylinder of radius ½) is 2π√q with q = a − a² its Hopf constant, real because the loop
is a curvature line of the larger curvature, with √Q single-valued (Q winds −2 times, no
zeros); a Laurent polynomial with known roots and winding; the Euler characteristic of a
cylinder of quads; and the closed ring's packing against the exact rotational relation of
docs/method.md (R = arcsin(sin θ sin(π/n)) at the polar angle θ of a centre).
"""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from scmc.errors import SCMCError
from scmc.gauss_map import boundary_angles, initial_radii
from scmc.layout import layout_on_sphere
from scmc.discrete import discrete_gauss_map, scmc_mesh
from scmc.odcp import solve_odcp
from scmc.net import annulus as an
from scmc.net.curvature import curvature
from scmc.net.trisurface import surface_from_arrays
from scmc.surfaces.unduloid import Unduloid


def _unduloid_annulus(neck: float, around: int = 96, along: int = 40, length: float = 1.6):
    """A triangulated ring of the unduloid about its bulge, u ∈ [−length/2, length/2], v around,
    and the conformal parameter z = exp(u − iv) of its vertices (Kenmotsu's u − iv is, in the
    orientation of these faces, so z is too, and single-valued around the axis)."""
    s = Unduloid(neck)
    u = np.linspace(-length / 2, length / 2, along + 1)
    v = 2 * np.pi * np.arange(around) / around
    uu, vv = np.meshgrid(u, v, indexing="ij")
    X = s.point(uu, vv).reshape(-1, 3)
    idx = np.arange(len(X)).reshape(along + 1, around)
    a, b = idx[:-1], np.roll(idx, -1, axis=1)[:-1]
    c, d = np.roll(idx, -1, axis=1)[1:], idx[1:]
    F = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    surf = surface_from_arrays(X, F, source="unduloid")
    near = cKDTree(X).query(surf.vertices)[1]           # the surface renumbers its vertices
    return surf, np.exp(uu - 1j * vv).ravel()[near], s.hopf


@pytest.mark.parametrize("neck", [0.3, 0.499999])
def test_period_around_an_unduloid_is_two_pi_root_q(neck):
    surf, z, q = _unduloid_annulus(neck)
    curv = curvature(surf)
    outer, inner = an.hole_loops(surf, z)
    fit = an.fit_laurent(surf, curv, z, inner)
    assert len(an.zeros_in_annulus(fit, z[outer], z[inner])) == 0
    loop = an.level_loop(surf, z, inner, 10)
    assert an.loop_winding(fit.Q, z[loop]) == -2
    P, sign = an.loop_period(fit.Q, z[loop])
    assert sign == 1
    assert abs(abs(P) - 2 * np.pi * np.sqrt(q)) < 5e-3 * 2 * np.pi * np.sqrt(q)
    assert abs(P.imag) < 5e-3 * abs(P)


def test_laurent_roots_winding_and_period_of_a_known_field():
    # Q = (z − 1.5)(z + 2i)/z³ on 1 < |z| < 3: two zeros inside, winding −3 on |z| = 1.2
    fit = an.LaurentHopf(coef=np.array([0, 1, 0, -1.5 + 2j, -3j], complex),
                         powers=np.array([0, -1, 1, -2, -3]), centre=0j, r_out=1.0, r_in=1.0,
                         residual_rms=0.0)
    ring = lambda r, n=400: r * np.exp(2j * np.pi * np.arange(n) / n)
    zs = an.zeros_in_annulus(fit, ring(3.0), ring(1.0))
    assert np.allclose(sorted(zs, key=lambda x: x.real), [-2j, 1.5], atol=1e-12)
    assert an.loop_winding(fit.Q, ring(1.2)) == -3
    assert an.loop_winding(fit.Q, ring(2.5)) == -1
    # √Q around |z| = 1.2 comes back with its sign reversed (odd winding)
    assert an.loop_period(fit.Q, ring(1.2))[1] == -1


def test_period_of_c_over_z_squared_is_two_pi_i_root_c():
    c = 0.7 - 0.2j
    fit = an.LaurentHopf(coef=np.array([c]), powers=np.array([-2]), centre=0.3j, r_out=1.0,
                         r_in=1.0, residual_rms=0.0)
    loop = 0.3j + 0.8 * np.exp(2j * np.pi * np.arange(64) / 64) * (1 + 0.2 * np.cos(3 * np.arange(64)))
    P, sign = an.loop_period(fit.Q, loop)
    assert sign == 1
    assert min(abs(P - 2j * np.pi * np.sqrt(c)), abs(P + 2j * np.pi * np.sqrt(c))) < 1e-6


def test_grid_vector_rounds_the_period():
    (a, b), rest = an.grid_vector(3.3 - 0.04j, 0.1)
    assert (a, b) == (33, 0) and abs(rest - 0.4) < 1e-9


@pytest.mark.parametrize("twist", [0, 1, -2])
def test_cylinder_net_is_an_annulus_of_quads(twist):
    cyl = an.cylinder_net(12, 5, twist)
    m = cyl.mesh
    assert m.n_vertices - m.n_edges + m.n_faces == 0           # Euler characteristic of a cylinder
    assert len(m.boundary_loops) == 2
    assert cyl.cut.n_vertices - cyl.cut.n_edges + cyl.cut.n_faces == 1   # cut open: a disc
    assert m.n_faces == 12 * 5 - abs(twist)                     # the seam faces whose corners exist
    with pytest.raises(SCMCError):
        an.cylinder_net(2, 5)


def test_odcp_on_a_ring_closes_by_t_and_meets_the_rotational_relation():
    around = 24
    cyl, X, N, eps, q = an.unduloid_ring(0.3, around, 6)
    phi = boundary_angles(cyl.mesh, N)
    r0 = initial_radii(cyl.mesh, N)
    t_smooth = np.sqrt(1 + q * eps ** 2)
    open_ring = an.ring_periods(cyl, solve_odcp(cyl.mesh, t_smooth, phi, r0).require().packing)
    assert np.linalg.norm(open_ring.holonomy) > 1e-3               # the smooth t does not close it
    t, _ = an.close_ring_by_t(cyl, phi, r0, t_smooth)
    pk = solve_odcp(cyl.mesh, t, phi, r0).require().packing
    rp = an.ring_periods(cyl, pk)
    assert np.linalg.norm(rp.holonomy) < 1e-12
    assert np.linalg.norm(rp.period) < 1e-9 * rp.span
    lay = layout_on_sphere(cyl.mesh, pk, N)
    assert lay.closure < 1e-12
    _, _, mismatch = scmc_mesh(cyl.mesh, discrete_gauss_map(lay.vertex_centres, pk.R_vertex), pk)
    assert mismatch < 1e-12
    # the exact rotational relation: R at the polar angle θ of each centre from the ring's axis
    P = np.asarray(lay.vertex_centres, float)
    axis = np.linalg.svd(P[::7] - P[::7].mean(0))[2][2]        # the plane of one row's centres
    theta = np.arccos(np.clip(P @ axis, -1, 1))
    R_exact = np.arcsin(np.sin(theta) * np.sin(np.pi / around))
    assert np.max(np.abs(R_exact - np.asarray(pk.R_vertex, float))) < 1e-10


@pytest.fixture(scope="module")
def court_net():
    """The off-axis drum's film, coarse (2 m triangles, 4 m cells), and its periodic net."""
    from pathlib import Path

    from scmc.film import read_boundary
    from scmc.film.solve import solve_film
    from scmc.net import annulus_net

    root = Path(__file__).resolve().parents[1]
    f = solve_film(read_boundary(root / "examples" / "boundaries" / "annulus-offset.json"),
                   volume=16000.0, edge_length=2.0)
    surf = surface_from_arrays(f.x, f.faces, units="m", source="annulus-offset")
    curv = curvature(surf)
    H = float(np.median(curv.H_vertex))
    return surf, H, annulus_net.annulus_net(surf, curv, H, 4.0)


@pytest.fixture(scope="module")
def closed_seam(court_net):
    """The court net's packing closed round the drum (``annulus_net.close_seam``), which the
    seam, fit and 8-norm tests start from; none of them changes it (the fits copy its unknowns
    and warm-start from new arrays)."""
    from scmc.net import annulus_net

    _, H, net = court_net
    return annulus_net.close_seam(net, H)


def test_the_film_net_closes_round_the_drum(court_net):
    surf, H, net = court_net
    m = net.mesh
    assert m.n_vertices - m.n_edges + m.n_faces == 0 and len(m.boundary_loops) == 2
    c = np.array(net.info["through"][0]) / net.step           # the cut's transition: a grid map
    assert np.max(np.abs(c - np.rint(c))) < 1e-9


def test_closing_the_seam_gives_a_checked_scmc_that_closes(court_net, closed_seam):
    from scmc.checks import check_mesh
    from scmc.net import annulus_net

    surf, H, net = court_net
    out = closed_seam
    first, _, first_mismatch, first_closure = annulus_net.closed_scmc(net, out.first, H)
    assert first_closure > 1e-3                                  # the chords alone do not close it
    mesh, dist, mismatch, closure = annulus_net.closed_scmc(net, out.packing, H)
    assert out.history[-1] < 1e-12
    # the layout's closure over every incidence and M's over every edge, the seam's included,
    # from the library's own layout and integration (not the residual the fit drove to zero)
    assert closure < 1e-12
    assert mismatch < 1e-9 * surf.span
    assert check_mesh(mesh).ok


def test_the_fit_to_the_film_keeps_the_seam_closed(court_net, closed_seam):
    from scmc.checks import check_mesh
    from scmc.net import annulus_net

    surf, H, net = court_net
    closed = closed_seam
    fit = annulus_net.fit_closed(net, H, closed, surf.span, max_steps=2)
    mesh, dist, mismatch, closure = annulus_net.closed_scmc(net, fit.packing, H)
    assert closure < 1e-11 and mismatch < 1e-9 * surf.span
    assert check_mesh(mesh).ok
    _, before, _, _ = annulus_net.closed_scmc(net, closed.packing, H)
    assert np.sqrt(np.mean(dist ** 2)) < np.sqrt(np.mean(before ** 2))   # the step kept lowers the offsets


def test_the_eight_norm_fit_lowers_the_largest_distances(court_net, closed_seam):
    from scmc.net import annulus_net

    surf, H, net = court_net
    closed = closed_seam
    fit = annulus_net.fit_closed(net, H, closed, surf.span, max_steps=1, norm=8)
    _, dist, mismatch, closure = annulus_net.closed_scmc(net, fit.packing, H)
    _, before, _, _ = annulus_net.closed_scmc(net, closed.packing, H)
    assert closure < 1e-11 and mismatch < 1e-9 * surf.span
    assert np.sum(dist ** 8) < np.sum(before ** 8)
