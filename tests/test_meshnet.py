"""The mesh route on triangulated surfaces whose curvature lines and umbilics are known."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from scmc.routes import MeshSpec, NoidSpec, Options, generate
from scmc.checks import check_mesh
from scmc.errors import SCMCError
from scmc.net import DEFAULT_MAX_H_SPREAD
from scmc.net.curvature import cmc_report, curvature
from scmc.net.isothermic import isothermic_chart
from scmc.net.samples import jittered_rectangle, unduloid_triangulation
from scmc.net.trisurface import surface_from_arrays
from scmc.net.umbilics import find_umbilics, line_field_index
from scmc.reconstruct import solve_net
from scmc.surfaces.unduloid import Unduloid, unduloid_patch

NECK, CELLS, STEP = 0.3, 16, 0.08          # the analytic net: 16 x 16 cells of step 0.08
HALF = CELLS * STEP / 2


@pytest.fixture(scope="module")
def bulge():
    """~25k irregular triangles of the bulge patch |u|, |v| ≤ 0.64 (sides: curvature lines)."""
    X, T, P = unduloid_triangulation(NECK, (-HALF, HALF), (-HALF, HALF), 25_000, seed=3)
    surf = surface_from_arrays(X, T, source="bulge")
    _, i = cKDTree(X).query(surf.vertices)
    return surf, P[i]


@pytest.fixture(scope="module")
def bulge_scmc(bulge):
    surf, _ = bulge
    q = Unduloid(NECK).hopf
    return generate(MeshSpec(surf, step=np.sqrt(q) * STEP))


def test_mesh_curvature_against_the_unduloid(bulge):
    surf, uv = bulge
    assert 24_000 < surf.n_faces < 26_000
    curv = curvature(surf)
    und = Unduloid(NECK)
    n = und.normal(uv[:, 0], uv[:, 1])
    assert np.max(np.linalg.norm(curv.normals - n, axis=1)) < 1e-4   # boundary included
    rep = cmc_report(surf, curv)
    assert rep.H_mean == pytest.approx(1.0, abs=1e-3)
    assert rep.spread < 5e-3
    kp, km = und.principal_curvatures(uv[surf.faces].mean(axis=1)[:, 0])
    assert np.max(np.abs(np.abs(curv.hopf) - (kp - km) / 2)) < 1e-2


def test_isothermic_chart_is_the_conformal_curvature_line_chart(bulge):
    """w = ±√q (v, u) + c: the analytic coordinates up to scale (fixed by the Hopf constant),
    order and translation."""
    surf, uv = bulge
    curv = curvature(surf)
    chart = isothermic_chart(surf, curv, cmc_report(surf, curv).H_mean)
    assert chart.flipped_faces == 0
    assert len(chart.sides) == 4
    q = Unduloid(NECK).hopf
    A = np.column_stack([uv, np.ones(len(uv))])
    for k, analytic in ((0, 1), (1, 0)):                 # u follows the angle v, v the axis u
        coef, *_ = np.linalg.lstsq(A, chart.w[:, k], rcond=None)
        assert abs(coef[analytic]) == pytest.approx(np.sqrt(q), rel=1e-3)
        assert abs(coef[1 - analytic]) < 1e-5
        assert np.max(np.abs(A @ coef - chart.w[:, k])) < 1e-4 * np.ptp(chart.w[:, k])


def test_bulge_patch_acceptance(bulge_scmc):
    """The S-CMC from the triangulation: checked at 1e-9, within 1e-3 of the span from the
    smooth unduloid, the analytic net's combinatorics and t for the same step."""
    res = bulge_scmc
    ref = solve_net(unduloid_patch(NECK, (CELLS, CELLS), STEP))
    mesh = res.mesh
    report = check_mesh(mesh, tol=1e-9)
    assert report.ok, report.summary()
    info = res.route.grid.info
    assert abs(info["rows"] - CELLS) <= 1 and abs(info["columns"] - CELLS) <= 1
    assert info["cut_cells"] == 0                    # curvature-line sides: whole cells
    assert abs(mesh.n_faces - ref.mesh.n_faces) <= 2 * CELLS + 1
    assert mesh.t == pytest.approx(ref.mesh.t, abs=1e-9)
    valence = np.bincount(mesh.edges.ravel())
    assert valence.max() == 4
    d, _ = Unduloid(NECK).closest(mesh.vertices)          # the input's units: H = 1
    span = float(np.ptp(ref.net.points, axis=0).max())
    assert d.max() / span < 1e-3
    assert mesh.meta["distance_to_input"]["max_over_span"] < 1e-3
    assert mesh.scale == pytest.approx(1.0, abs=2e-3)          # H = 1 input, placed at H ≈ 1
    assert res.route.umbilics == []
    # the two parallels are planar curvature lines, the two meridians mirror planes
    assert mesh.meta["net"]["planar_sides"] == 4 and mesh.meta["net"]["mirror_sides"] == 2


def test_a_boundary_that_is_no_curvature_line_keeps_whole_cells():
    """A disk |(u, v)| ≤ 0.6 on the bulge: no side is a curvature line, the cells cut by the
    boundary are dropped and counted, the rest gives a checked S-CMC close to the unduloid."""
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(0)
    g = np.linspace(-0.6, 0.6, 90)
    P = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2) + rng.uniform(-0.004, 0.004, (8100, 2))
    P = P[np.hypot(P[:, 0], P[:, 1]) < 0.594]
    ang = np.linspace(0, 2 * np.pi, 300, endpoint=False)
    P = np.r_[P, 0.6 * np.column_stack([np.cos(ang), np.sin(ang)])]
    surf = surface_from_arrays(Unduloid(NECK).point(P[:, 0], P[:, 1]), Delaunay(P).simplices)
    res = generate(MeshSpec(surf, step=np.sqrt(Unduloid(NECK).hopf) * STEP))
    assert res.route.chart.sides == []
    info = res.route.grid.info
    assert info["cut_cells"] > 0 and 0.05 < info["uncovered_fraction"] < 0.3
    # whole cells of the inscribed staircase: at most the disk's area in cells
    assert info["cells"] <= np.pi * 0.6 ** 2 / STEP ** 2
    assert check_mesh(res.mesh).ok
    d, _ = Unduloid(NECK).closest(res.mesh.vertices)
    assert d.max() < 1e-3 * surf.span


def test_mesh_route_is_scale_and_orientation_free(bulge, bulge_scmc):
    """The same surface ×3 with reversed triangles: the same net, M scaled by 3 (against the
    module's S-CMC of the surface itself, at the same step)."""
    surf, _ = bulge
    big = surface_from_arrays(3.0 * surf.vertices, surf.faces[:, ::-1].copy())
    q = Unduloid(NECK).hopf
    a = bulge_scmc
    b = generate(MeshSpec(big, step=np.sqrt(q) * STEP))
    assert b.mesh.n_faces == a.mesh.n_faces
    assert b.mesh.t == pytest.approx(a.mesh.t, abs=1e-12)
    assert b.mesh.scale == pytest.approx(3 * a.mesh.scale, rel=1e-6)
    assert check_mesh(b.mesh).ok


def test_cells_and_edge_length_choose_the_step(bulge):
    surf, _ = bulge
    res = generate(MeshSpec(surface_from_arrays(surf.vertices, surf.faces.copy()), cells=100))
    assert res.route.grid.info["rows"] == 10 and res.route.grid.info["columns"] == 10
    L = np.sqrt(np.sum(surf.face_areas) / 64)
    res = generate(MeshSpec(surface_from_arrays(surf.vertices, surf.faces.copy()), edge_length=L))
    assert res.route.grid.info["rows"] == 8 and res.route.grid.info["columns"] == 8


# --------------------------------------------------------------------------- umbilics
def _graph(n: int, z0: complex, points: np.ndarray, tri: np.ndarray, amp: float = 0.3):
    """z = amp·Re((x + iy − z0)^n): an umbilic of order n − 2 at z0 (its Hessian vanishes,
    q = −amp·conj(n(n−1)(z − z0)^{n−2}) to first order)."""
    z = points[:, 0] + 1j * points[:, 1]
    X = np.column_stack([points, amp * np.real((z - z0) ** n)])
    return surface_from_arrays(X, tri)


@pytest.mark.parametrize("n", [3, 4, 5])
def test_umbilic_order_and_sub_triangle_position(n):
    P, T = jittered_rectangle((-1, -1), (1, 1), 8000, seed=n)
    z0 = 0.0123 - 0.0071j                     # not on a vertex
    surf = _graph(n, z0, P, T)
    h = np.sqrt(np.mean(surf.face_areas) * 2)
    umb = find_umbilics(surf, curvature(surf))
    assert len(umb) == 1
    assert umb[0].order == n - 2 and umb[0].valence == 2 * n
    err = abs(complex(*umb[0].position[:2]) - z0)
    assert err < 0.1 * h                      # well inside one triangle
    assert umb[0].face in _faces_near(surf, z0, h)


def _faces_near(surf, z0, h):
    c = surf.vertices[surf.faces].mean(axis=1)
    return set(np.nonzero(np.abs(c[:, 0] + 1j * c[:, 1] - z0) < 2 * h)[0].tolist())


def _symmetric_disk(n: int, rings: int = 30, seed: int = 0):
    """Points of a disk with exact n-fold rotational symmetry about 0, Delaunay-triangulated."""
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(seed)
    pts = [np.zeros((1, 2))]
    for k in range(1, rings + 1):
        r = k / rings
        m = max(1, int(round(2 * np.pi * k / n)))
        ang = (np.arange(m) + rng.uniform(-0.3, 0.3, m) * (k < rings)) * (2 * np.pi / n) / m
        rr = r + rng.uniform(-0.3, 0.3, m) / rings * (k < rings)
        sector = np.column_stack([rr * np.cos(ang), rr * np.sin(ang)])
        for j in range(n):
            c, s = np.cos(2 * np.pi * j / n), np.sin(2 * np.pi * j / n)
            pts.append(sector @ np.array([[c, s], [-s, c]]))
    P = np.concatenate(pts)
    tri = Delaunay(P).simplices
    a, b, c = P[tri[:, 0]], P[tri[:, 1]], P[tri[:, 2]]
    cross = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    return P, np.where((cross < 0)[:, None], tri[:, ::-1], tri)


@pytest.mark.parametrize("n", [3, 4])
def test_rotational_symmetry_forces_the_order(n):
    """Q(ζz)ζ² = Q(z) under a rotation by ζ = e^{2πi/n} leaves only z^{n−2+kn}: the centre is
    an umbilic of order n − 2, found exactly there on a symmetric triangulation."""
    P, T = _symmetric_disk(n)
    surf = _graph(n, 0j, P, T)
    curv = curvature(surf)
    umb = find_umbilics(surf, curv)
    assert [u.order for u in umb] == [n - 2]
    # symmetric to round-off amplified by the curvature fits (h = 1/30 here)
    assert np.linalg.norm(umb[0].position) < 1e-5 / 30
    ind = line_field_index(surf, curv)
    assert np.nansum(ind) == -(n - 2) / 2


def test_symmetric_input_gives_symmetric_umbilics():
    """F = (z² − a²)³/3 has F'' = (z² − a²)(10z² − 2a²): four simple umbilics in two orbits
    of the half-turn z ↦ −z, which the triangulation shares: found in the same orbits."""
    P, T = _symmetric_disk(2, rings=36, seed=4)
    z = P[:, 0] + 1j * P[:, 1]
    a = 0.31 + 0.12j
    X = np.column_stack([P, 0.3 * np.real((z * z - a * a) ** 3 / 3)])
    surf = surface_from_arrays(X, T)
    umb = find_umbilics(surf, curvature(surf))
    assert [u.order for u in umb] == [1, 1, 1, 1]
    pos = np.array([complex(*u.position[:2]) for u in umb])
    for p in pos:
        assert np.min(np.abs(pos + p)) < 1e-5 / 36              # −p is found too
    assert np.min(np.abs(pos - a)) < 0.5 / 36                  # within half a mesh spacing


def test_no_umbilic_on_the_unduloid(bulge):
    surf, _ = bulge
    assert find_umbilics(surf, curvature(surf)) == []


# --------------------------------------------------------------------------- bad input
def _tetra_fan():
    X = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0, -1, 0.2]], float)
    return X


def test_rejects_non_manifold_edge():
    X = _tetra_fan()
    T = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    with pytest.raises(SCMCError, match="non-manifold edge"):
        surface_from_arrays(X, T)


def test_rejects_non_orientable_band():
    """A Möbius band of 10 triangles."""
    k = 5
    ang = np.linspace(0, 2 * np.pi, k, endpoint=False)
    top = np.column_stack([np.cos(ang), np.sin(ang), 0.2 * np.cos(ang / 2)])
    bot = np.column_stack([np.cos(ang), np.sin(ang), -0.2 * np.cos(ang / 2)])
    X = np.concatenate([top, bot])
    T = []
    for i in range(k):
        j = (i + 1) % k
        a, b = i, k + i
        c, d = (j, k + j) if j else (k + j, j)          # the half-twist closes the band
        T += [[a, b, c], [b, d, c]]
    with pytest.raises(SCMCError, match="not orientable"):
        surface_from_arrays(X, np.array(T))


def test_rejects_empty_and_nan():
    with pytest.raises(SCMCError, match="no triangles"):
        surface_from_arrays(np.zeros((3, 3)), np.zeros((0, 3), int))
    X = _tetra_fan()
    X[2, 1] = np.nan
    with pytest.raises(SCMCError, match="non-finite"):
        surface_from_arrays(X, np.array([[0, 1, 2], [0, 2, 3]]))


def test_reorients_an_inconsistent_but_orientable_mesh(bulge):
    surf, _ = bulge
    F = surf.faces.copy()
    F[::7] = F[::7, ::-1]
    fixed = surface_from_arrays(surf.vertices, F)
    assert fixed.info["reoriented_faces"] > 0
    n = fixed.face_normals
    assert np.all(np.einsum("ij,ij->i", n, surf.face_normals) * np.sign(
        np.einsum("ij,ij->i", n[:1], surf.face_normals[:1])) > 0)


def test_refuses_what_is_not_a_cmc(bulge):
    surf, uv = bulge
    bump = np.exp(-((uv[:, 0] - 0.1) ** 2 + uv[:, 1] ** 2) / 0.05)
    X = surf.vertices + 0.02 * bump[:, None] * curvature(surf).normals
    with pytest.raises(SCMCError, match=r"not a CMC: H \(averaged over discs of radius"):
        generate(MeshSpec(surface_from_arrays(X, surf.faces.copy()), cells=50))


def _piece(kind: str) -> tuple[np.ndarray, np.ndarray]:
    """Irregular triangulations of surfaces that are not CMCs with H ≠ 0 (closed forms)."""
    P, T = jittered_rectangle((-1, -1), (1, 1), 4000, seed=5)
    x, y = P.T
    if kind == "ellipsoid":            # axes 2, 1, 1: H from 1 to 0.63 over the cap
        return np.c_[1.4 * x, 0.7 * y, np.sqrt(1 - (0.7 * x) ** 2 - (0.7 * y) ** 2)], T
    if kind == "paraboloid":           # z = r²/2: H = (2 + r²)/(2 (1 + r²)^{3/2}), 1 to 0.46
        return np.c_[x, y, 0.5 * (x ** 2 + y ** 2)], T
    if kind == "torus":                # R = 2, r = 1: H = (2 + 2 cos θ)/(2 (2 + cos θ)), |θ| ≤ 2
        th, ph = 2.0 * x, 0.6 * y
        return np.c_[(2 + np.cos(th)) * np.cos(ph), (2 + np.cos(th)) * np.sin(ph), np.sin(th)], T
    u, v = 0.6 * x, 0.6 * y
    if kind == "enneper":
        return np.c_[u - u ** 3 / 3 + u * v ** 2, v - v ** 3 / 3 + v * u ** 2, u ** 2 - v ** 2], T
    return np.c_[np.cosh(0.8 * x) * np.cos(1.5 * y), np.cosh(0.8 * x) * np.sin(1.5 * y), 0.8 * x], T


@pytest.mark.parametrize("kind", ["ellipsoid", "paraboloid", "torus"])
def test_refuses_surfaces_whose_h_varies(kind):
    """H varies smoothly over these pieces by 30–60 %: refused with the default, with a margin
    of at least 1.5 (the films from inflate are at 1e-3 and below, the coarse domes at 0.06)."""
    surf = surface_from_arrays(*_piece(kind))
    rep = cmc_report(surf, curvature(surf))
    assert rep.spread > 1.5 * DEFAULT_MAX_H_SPREAD
    with pytest.raises(SCMCError, match=r"not a CMC: H .* varies by .* at vertex \d+ \("):
        generate(MeshSpec(surf, cells=50))


@pytest.mark.parametrize("kind", ["enneper", "catenoid"])
def test_refuses_minimal_surfaces(kind):
    with pytest.raises(SCMCError, match=r"not a CMC with H ≠ 0: .*a minimal surface"):
        generate(MeshSpec(surface_from_arrays(*_piece(kind)), cells=50))


def test_disc_averaged_h_of_the_analytic_cmcs(bulge, dome):
    """The jittered unduloid (H = 1) and the S-CMC dome are inside the default."""
    for surf in (bulge[0], dome[1]):
        rep = cmc_report(surf, curvature(surf))
        assert rep.H_disc == pytest.approx(1.0, abs=2e-3)
        assert rep.spread < 0.5 * DEFAULT_MAX_H_SPREAD
    rep = cmc_report(bulge[0], curvature(bulge[0]))
    assert rep.spread_max < 3e-3          # the rim sums converge on any triangulation


def test_refuses_a_spherical_cap():
    P, T = jittered_rectangle((-0.6, -0.6), (0.6, 0.6), 4000, seed=2)
    X = np.column_stack([P, np.sqrt(1.0 - np.sum(P ** 2, axis=1))])
    with pytest.raises(SCMCError, match="totally umbilic.*no curvature lines"):
        generate(MeshSpec(surface_from_arrays(X, T), cells=50))


def test_refuses_a_step_too_coarse(bulge):
    surf, _ = bulge
    with pytest.raises(SCMCError, match="no grid cell of step"):
        generate(MeshSpec(surface_from_arrays(surf.vertices, surf.faces.copy()), step=2.0))


# --------------------------------------------------------------------------- cone points
@pytest.fixture(scope="module")
def dome():
    """The S-CMC trinoid dome (12 x 12 cells per sixth), its quads split into triangles: a
    discrete CMC with one umbilic of order 1 on its 3-fold axis and curvature-line sides."""

    mesh = generate(NoidSpec(ends=3, cells=(12, 24), half=True)).mesh
    Q = mesh.faces
    return mesh, surface_from_arrays(mesh.vertices, np.r_[Q[:, [0, 1, 2]], Q[:, [0, 2, 3]]])


def test_dome_umbilic_and_its_valence_6_node(dome):
    src, surf = dome
    curv = curvature(surf)
    umb = find_umbilics(surf, curv)
    top = src.vertices[np.argmax(np.bincount(src.edges.ravel()))]      # the valence-6 node
    assert [u.order for u in umb] == [1]
    assert np.linalg.norm(umb[0].position - top) < 1e-9
    res = generate(MeshSpec(surface_from_arrays(surf.vertices, surf.faces.copy()), cells=src.n_faces))
    net = res.route.grid.mesh
    assert net.n_faces == src.n_faces                           # the input's own combinatorics
    inner = ~net.is_boundary_vertex
    assert sorted(np.unique(net.valence[inner]).tolist()) == [4, 6]
    v6 = np.nonzero(inner & (net.valence == 6))[0]
    assert len(v6) == 1
    assert np.linalg.norm(res.net.points[v6[0]] / res.route.cmc.H_mean - top) < 1e-9    # at H = 1
    # the Hopf constant's t for that net is the t the exact S-CMC was built with
    assert np.sqrt(1 + res.route.grid.step ** 2) - 1 == pytest.approx(src.t - 1, rel=0.05)
    # 3-fold symmetric net
    c, s = np.cos(2 * np.pi / 3), np.sin(2 * np.pi / 3)
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    d, _ = cKDTree(res.net.points).query(res.net.points @ rot.T)
    assert d.max() < 1e-4 * np.ptp(res.net.points, axis=0).max()
    assert check_mesh(res.mesh, tol=1e-9).ok
    assert res.mesh.meta["net"]["planar_sides"] == 6 and res.mesh.meta["net"]["mirror_sides"] == 3
    assert res.mesh.meta["distance_to_input"]["max_over_span"] < 0.01


def test_four_noid_dome_gives_a_valence_8_node():
    """The 4-noid dome (an exact S-CMC of 800 quads, valence 8 at the top): an umbilic of
    order 2 there, a net with one valence-8 node, the input's t from the Hopf constant, and
    a checked S-CMC at that t."""

    src = generate(NoidSpec(ends=4, cells=(10, 20), half=True), Options(t=1.0003)).mesh
    Q = src.faces
    surf = surface_from_arrays(src.vertices, np.r_[Q[:, [0, 1, 2]], Q[:, [0, 2, 3]]])
    res = generate(MeshSpec(surf, cells=src.n_faces))
    top = src.vertices[np.argmax(np.bincount(src.edges.ravel()))]
    assert [u.order for u in res.route.umbilics] == [2]
    assert np.linalg.norm(res.route.umbilics[0].position - top) < 1e-9
    net = res.route.grid.mesh
    inner = ~net.is_boundary_vertex
    assert sorted(np.unique(net.valence[inner]).tolist()) == [4, 8]
    assert np.sum(inner & (net.valence == 8)) == 1
    assert abs(net.n_faces - src.n_faces) <= 0.01 * src.n_faces
    assert res.mesh.t - 1 == pytest.approx(src.t - 1, rel=0.05)
    assert check_mesh(res.mesh, tol=1e-9).ok
    assert res.mesh.meta["distance_to_input"]["max_over_span"] < 0.02


# --------------------------------------------------------------------------- files
@pytest.mark.parametrize("ext", ["ply", "obj", "stl", "off"])
def test_surface_files_round_trip_through_trimesh(tmp_path, ext):
    import trimesh

    from scmc.net.trisurface import read_surface

    X, T, _ = unduloid_triangulation(NECK, (-0.3, 0.3), (-0.3, 0.3), 2000, seed=5)
    path = tmp_path / f"film.{ext}"
    trimesh.Trimesh(X, T, process=False).export(path)
    surf = read_surface(path, units="mm")
    assert (surf.n_vertices, surf.n_faces) == (len(X), len(T))      # STL's copies merged
    read = surf.vertices + surf.info["origin"]                        # read relative to it
    _, i = cKDTree(X).query(read)
    assert np.max(np.abs(read - X[i])) < 1e-7                         # float32 in PLY/STL
    assert surf.units == "mm"


@pytest.mark.parametrize("text, match", [
    ("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", "non-finite"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no triangles"),
])
def test_bad_surface_files(tmp_path, text, match):
    from scmc.net.trisurface import read_surface

    path = tmp_path / "bad.obj"
    path.write_text(text)
    with pytest.raises(SCMCError, match=match):
        read_surface(path)


def test_unknown_units_and_format(tmp_path):
    from scmc.net.trisurface import read_surface, unit_name

    assert unit_name("Millimeters") == "mm"
    with pytest.raises(SCMCError, match="units 'inch'"):
        unit_name("inch")
    with pytest.raises(SCMCError, match="unsupported surface format .3mf"):
        read_surface(tmp_path / "x.3mf")
