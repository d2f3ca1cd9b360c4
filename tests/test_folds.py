"""Folds (Sec. 6): the exact rotational pattern through a parabolic line, signs, face types.

The oracle is a ring pattern with n-fold symmetry built by scalar root finding alone (no
Newton, no sign rules): node rows at colatitude θ_j on the meridians 2πk/n, face rows at
θ_f on the meridians 2π(k + ½)/n. The large circles touch on the mirror between two
meridians, so R(θ) = arcsin(sin θ sin(π/n)) and r = arccos(t cos R); a node and a face
are orthogonal (cos d = t cos R_v cos R_f) and each row is the *other* root of that relation
with the previous row. The orbit runs to the tip of the Gauss image and back: the fold.
"""

from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import brentq

from scmc.routes import Options, UnduloidSpec, generate
from scmc.checks import check_mesh
from scmc.errors import SCMCError
from scmc.folds import FACE_TYPES, curvature_signs, face_type_counts, face_types, signed_boundary_angles
from scmc.scmc_mesh import SCMCMesh
from scmc.odcp import signed_residual_and_jacobian, signed_targets, solve_odcp
from scmc.gauss_map import boundary_angles, initial_radii
from scmc.reconstruct import _refuse_coincident_rows
from scmc.surfaces.unduloid import Unduloid, _grid_mesh, unduloid_patch
from conftest import central_differences, run_cli

SIGN_ROW = "sphere radius = s(tan R + sign t tan r)/2"


class RingOrbit:
    """Rows of the rotational ODCP with constant t and azimuth step 2·half between
    meridians (n-fold: half = π/n), from the equator (θ = π/2)."""

    def __init__(self, half: float, t: float, rows: int):
        self.t = t
        self.s, self.c = np.sin(half), np.cos(half)
        self.theta_max = np.pi - np.arcsin(np.sqrt(t * t - 1) / t / self.s)   # r = 0 there
        node, face = [np.pi / 2], []
        face.append(max(self._roots(node[0])))
        while len(node) <= rows:
            node.append(self._other(face[-1], node[-1]))
            if len(face) < rows:
                face.append(self._other(node[-1], face[-1]))
        self.node, self.face = np.array(node), np.array(face)

    def cos_R(self, th):
        return np.sqrt(1 - self.s ** 2 * np.sin(th) ** 2)

    def R(self, th):
        return np.arcsin(self.s * np.sin(th))

    def r(self, th):
        return np.arccos(self.t * self.cos_R(th))

    def orth(self, x, y):
        return np.cos(x) * np.cos(y) + np.sin(x) * np.sin(y) * self.c - self.t * self.cos_R(x) * self.cos_R(y)

    def _roots(self, x, deflate=None):
        """Roots z of orth(x, z) = 0 on a grid up to θ_max; with ``deflate`` = a known root y,
        those of orth(x, z)/(z − y), so that a root next to y is not lost between grid points."""
        f = (lambda z: self.orth(x, z)) if deflate is None else (
            lambda z: self.orth(x, z) / (z - deflate))
        g = np.linspace(np.pi / 2 - 1.0, self.theta_max, 40000)
        v = f(g)
        idx = np.nonzero(np.sign(v[:-1]) != np.sign(v[1:]))[0]
        return [brentq(f, g[i], g[i + 1], xtol=1e-15) for i in idx]

    def _other(self, x, y):
        return min(self._roots(x, deflate=y), key=lambda z: abs(z - y))

    def touch_node(self, j):
        """Colatitude where the small circles of node rows j, j + 1 touch (on a meridian)."""
        return np.arccos(np.cos(self.face[j]) / self.cos_R(self.face[j]))


@pytest.fixture(scope="module")
def orbit():
    return RingOrbit(np.pi / 24, 1.002, 17)


def test_orbit_turns_at_the_fold_with_positive_radii(orbit):
    """No degeneracy under exact rotational symmetry: the rows go out to the tip of the
    Gauss image and come back, every small radius stays positive, and exactly one pair of
    node rows touches internally (type A) — next to the turn."""
    th = orbit.node
    turn = int(np.argmax(th))
    assert 0 < turn < len(th) - 1 and th[turn] < orbit.theta_max
    assert np.all(np.diff(th[:turn + 1]) > 0) and np.all(np.diff(th[turn:]) < 0)
    assert min(orbit.r(th).min(), orbit.r(orbit.face).min()) > 1e-3
    B = np.array([orbit.touch_node(j) for j in range(len(orbit.face))])
    d0, d1 = th[:-1] - B, th[1:] - B
    # both node circles pass through the touching point (tangency), to round-off
    assert np.max(np.abs(np.abs(d0) - orbit.r(th[:-1]))) < 1e-13
    assert np.max(np.abs(np.abs(d1) - orbit.r(th[1:]))) < 1e-13
    internal = np.nonzero(d0 * d1 > 0)[0]
    assert internal.tolist() == [turn]


def test_face_types_of_simple_sign_patterns():
    mesh = _grid_mesh(3, 2)                       # 4 rows of 3 vertices, family 1 along rows
    rows = np.repeat(np.arange(4), 3)
    assert face_type_counts(face_types(mesh, np.where(rows < 2, 1, -1))) == "synclastic 2, anticlastic 2, A 2"
    cols = np.tile(np.arange(3), 4)
    assert face_type_counts(face_types(mesh, np.where(cols == 1, -1, 1))) == "B 6"
    one = np.ones(12, int)
    one[4] = -1
    assert face_type_counts(face_types(mesh, one)) == "synclastic 2, D 4"
    alt = np.where((rows + cols) % 2 == 0, 1, -1)
    assert set(face_types(mesh, alt).tolist()) == {FACE_TYPES.index("C")}


def test_curvature_signs_follow_the_sign_of_K():
    """σ from the smooth Gauss image matches the sign of K = κ1 κ2 of the unduloid at the
    vertices and at the face centres, away from the parabolic line."""
    surf, step = Unduloid(0.3), 0.08
    M, N = 60, 4
    u = (np.arange(M + 1) - M / 2) * step + 0.013          # no row on the parabolic line
    v = (np.arange(N + 1) - N / 2) * step
    uu, vv = np.meshgrid(u, v, indexing="ij")
    mesh = _grid_mesh(M, N)
    sv, sf, rho = curvature_signs(mesh, surf.point(uu, vv).reshape(-1, 3),
                                  surf.normal(uu, vv).reshape(-1, 3))
    kp, km = surf.principal_curvatures(u)
    kpf, kmf = surf.principal_curvatures(u[:-1] + step / 2)
    assert np.array_equal(sv, np.repeat(np.sign(kp * km), N + 1).astype(int))
    assert np.array_equal(sf, np.repeat(np.sign(kpf * kmf), N).astype(int))
    assert (sv < 0).any() and (sv > 0).any()
    assert np.array_equal(np.sign(rho), np.concatenate([sv, sf]))


def _ring_mesh(orbit: RingOrbit, columns: int, sign_rows: np.ndarray) -> SCMCMesh:
    """G and M of the ring orbit (rows × columns of the n-fold pattern) built by hand from
    the formulas of Sec. 6: G_v = P_v / cos R_v, ρ = (tan R + σ t tan r)/2, family-2 edges
    (ρ_v + ρ_w)(G_w − G_v)/(s_v + s_w) with s = σ t tan r; family 1 (ρ_v + ρ_w) û."""
    J = len(orbit.node) - 1
    mesh = _grid_mesh(J, columns)
    ii, kk = np.meshgrid(np.arange(J + 1), np.arange(columns + 1), indexing="ij")
    th, ph = orbit.node[ii.ravel()], 2 * np.arcsin(orbit.s) * kk.ravel()
    P = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=1)
    R, r = orbit.R(th), orbit.r(th)
    sigma = sign_rows[ii.ravel()].astype(float)
    G = P / np.cos(R)[:, None]
    rho = 0.5 * (np.tan(R) + sigma * orbit.t * np.tan(r))
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    sgn = sigma * orbit.t * np.tan(r)
    length = np.where(mesh.family == 1, np.tan(R[a]) + np.tan(R[b]), sgn[a] + sgn[b])
    vec = (rho[a] + rho[b])[:, None] * (G[b] - G[a]) / length[:, None]
    X = np.zeros_like(G)
    for i in range(J + 1):          # integrate along the grid: first column, then the rows
        v0 = i * (columns + 1)
        if i:
            e = np.nonzero((a == v0 - columns - 1) & (b == v0))[0][0]
            X[v0] = X[v0 - columns - 1] + vec[e]
        for k in range(columns):
            e = np.nonzero((a == v0 + k) & (b == v0 + k + 1))[0][0]
            X[v0 + k + 1] = X[v0 + k] + vec[e]
    return SCMCMesh(vertices=X, faces=mesh.faces, edges=mesh.edges, family=mesh.family, gauss=G,
                    sphere_radius=rho, curvature_sign=sign_rows[ii.ravel()].astype(np.int64),
                    t=orbit.t, scale=1.0, units="m")


def test_folded_ring_is_an_scmc_and_check_sees_each_sign(orbit):
    """The fold formulas on the exact pattern: with σ = +1 up to the turn row and −1 after it,
    every invariant holds to round-off (one type-A face row); flipping the sign of one interior
    vertex is caught by the per-vertex sign row, at that vertex, on both sides of the fold."""
    turn = int(np.argmax(orbit.node))
    rows = np.where(np.arange(len(orbit.node)) <= turn, 1, -1)
    mesh = _ring_mesh(orbit, 6, rows)
    report = check_mesh(mesh)
    assert report.ok, report.table()
    assert max(r.residual for r in report.rows) < 1e-10
    assert report.info["face types"] == "synclastic 48, anticlastic 48, A 6"
    for row in (3, turn + 4):
        flipped = mesh.curvature_sign.copy()
        flipped[row * 7 + 3] *= -1
        bad = check_mesh(replace(mesh, curvature_sign=flipped))
        assert not bad.row(SIGN_ROW).ok
        assert bad.row(SIGN_ROW).worst == row * 7 + 3 and bad.row(SIGN_ROW).residual > 0.1


def test_check_catches_a_flipped_sign_on_a_synclastic_mesh(unduloid_16):
    mesh, _ = unduloid_16
    assert check_mesh(mesh).row(SIGN_ROW).residual < 1e-12
    flipped = mesh.curvature_sign.copy()
    flipped[8 * 17 + 8] = -1                                   # an interior vertex
    report = check_mesh(replace(mesh, curvature_sign=flipped))
    assert not report.ok and not report.row(SIGN_ROW).ok and report.row(SIGN_ROW).worst == 8 * 17 + 8


def _folded_net(cells=(48, 4), step=0.08):
    net = unduloid_patch(0.3, cells, step)
    sv, sf, rho0 = curvature_signs(net.mesh, net.points, net.normals)
    return net, sv, sf, rho0


def test_signed_jacobian_matches_finite_differences():
    """The exact Jacobian of the signed sums against central differences, at a point where
    some signed radii are near zero or negative (both sides of a fold)."""
    net, sv, sf, rho0 = _folded_net((46, 3), 0.08)
    rng = np.random.default_rng(2)
    x = rho0 * (1 + 0.1 * rng.standard_normal(len(rho0))) + 1e-3 * rng.standard_normal(len(rho0))
    assert (x < 0).any() and (np.abs(x) < 2e-3).any()
    rhs = signed_targets(net.mesh, signed_boundary_angles(net.mesh, net.points, net.normals), sv)
    _, J = signed_residual_and_jacobian(x, net.mesh, rhs, net.t)
    J = J.toarray()
    fd = central_differences(
        lambda y: signed_residual_and_jacobian(y, net.mesh, rhs, net.t, jacobian=False)[0], x, 1e-7)
    assert np.max(np.abs(fd - J)) < 1e-6 * np.max(np.abs(J))
    assert np.count_nonzero(J) <= 4 * 4 * net.mesh.n_faces


def test_signed_solve_is_the_unsigned_one_for_one_sign():
    """Written in signed radii, a synclastic net gives the same packing as the γ solve."""
    net = unduloid_patch(0.3, (12, 8), 0.1)
    phi = boundary_angles(net.mesh, net.normals)
    plain = solve_odcp(net.mesh, net.t, phi, initial_radii(net.mesh, net.normals)).require()
    signed = solve_odcp(net.mesh, net.t, phi, initial_radii(net.mesh, net.normals), signed=True).require()
    assert np.all(signed.packing.sigma_vertex == 1) and np.all(signed.packing.sigma_face == 1)
    for name in ("r_vertex", "R_vertex", "r_face", "R_face"):
        assert np.max(np.abs(getattr(plain.packing, name) - getattr(signed.packing, name))) < 1e-15


@pytest.fixture(scope="module")
def through_fold():
    sol = generate(UnduloidSpec(0.3, (48, 8), 0.08))
    return sol.mesh, sol


def test_unduloid_through_its_fold_is_the_rotational_orbit(through_fold):
    """The solved patch (2-D Newton with signed radii) is the exact ring orbit (scalar roots,
    no sign rules) through the fold: every row on one circle of latitude, the same azimuth
    step, and the colatitudes of the orbit from the equator's row, node and face rows alike."""
    _, sol = through_fold
    P, Pf = np.asarray(sol.layout.vertex_centres, float), np.asarray(sol.layout.face_centres, float)
    M, N = 48, 8
    rows = P.reshape(M + 1, N + 1, 3)
    axis = np.linalg.svd(rows[M // 2])[2][-1]       # the equator is a great circle: its normal
    axis *= np.sign(axis @ rows[-1].mean(axis=0))                         # pointing to the last row
    colat = np.arccos(np.clip(rows @ axis, -1, 1))
    assert np.max(np.ptp(colat, axis=1)) < 1e-12
    step = np.arccos(np.clip(np.sum(rows[M // 2, 1:] * rows[M // 2, :-1], axis=1), -1, 1))
    orbit = RingOrbit(step.mean() / 2, sol.t, M // 2)
    face_colat = np.arccos(np.clip(Pf.reshape(M, N, 3) @ axis, -1, 1))
    assert np.max(np.ptp(face_colat, axis=1)) < 1e-12
    # the orbit starts on the equator and runs away from it: θ measured from the other pole
    assert np.max(np.abs((np.pi - colat[M // 2:, 0]) - orbit.node)) < 1e-10
    assert np.max(np.abs((np.pi - face_colat[M // 2:, 0]) - orbit.face[:M // 2])) < 1e-10
    assert 0 < int(np.argmax(orbit.node)) < M // 2           # the patch turns with the orbit …
    th = orbit.node
    B = np.array([orbit.touch_node(j) for j in range(M // 2)])
    internal = np.nonzero((th[:-1] - B) * (th[1:] - B) > 0)[0]
    assert len(internal) == 1                     # … where two node rows touch internally,
    sigma = sol.odcp.packing.sigma_vertex.reshape(M + 1, N + 1)[M // 2:, 0]
    assert np.array_equal(sigma, np.where(np.arange(M // 2 + 1) <= internal[0], 1, -1))  # the fold


@pytest.mark.parametrize("neck,centre", [(0.3, "bulge"), (0.2, "neck")])
def test_folded_patch_converges_to_the_smooth_unduloid(neck, centre):
    """Across the parabolic lines the error to the smooth unduloid is O(ε²)."""
    dev, steps = [], (0.08, 0.04, 0.02)
    for k, eps in enumerate(steps):
        sol = generate(UnduloidSpec(neck, (48 * 2 ** k, 8 * 2 ** k), eps, centre=centre))
        mesh = sol.mesh
        assert check_mesh(mesh).ok and sol.odcp.iterations <= 6
        assert (mesh.curvature_sign < 0).any() and (mesh.curvature_sign > 0).any()
        dev.append(sol.deviation_summary["max_over_span"])
    order = np.log2(np.array(dev[:-1]) / np.array(dev[1:]))
    assert dev[0] < 1e-3 and np.all((order > 1.9) & (order < 2.1)), (dev, order)


def test_fold_diagnostics(through_fold):
    mesh, sol = through_fold
    folds = sol.diagnostics["solver"]["folds"]
    assert folds["face_types"] == "synclastic 320, anticlastic 48, A 16"
    assert mesh.meta["solver"]["folds"] == folds
    # the face rows at u = ±1.64 sit on the parabolic line to 1.3e-7: the solve moved them
    assert folds["face_signs_moved"] == 16 and folds["vertex_signs_moved"] == 0
    assert check_mesh(mesh).info["face types"] == folds["face_types"]


def test_coincident_rows_are_refused():
    net = unduloid_patch(0.3, (4, 2), 0.1)
    gauss = net.normals.copy()
    gauss[3:6] = gauss[6:9]                         # rows 1 and 2 meet on the sphere
    with pytest.raises(SCMCError, match="parabolic line"):
        _refuse_coincident_rows(net, gauss)


@pytest.mark.parametrize("args", [["--neck", "0.3", "--cells", "48", "8"],
                                  ["--neck", "0.3", "--cells", "82", "8"],
                                  ["--neck", "0.2", "--cells", "48", "8", "--centre", "neck"]])
def test_cli_generates_patches_through_folds(tmp_path, args):
    out = tmp_path / "u.json"
    proc = run_cli("generate", "unduloid", *args, "--step", "0.08", "-o", str(out), "-q")
    assert proc.returncode == 0, proc.stderr
    check = run_cli("check", str(out))
    assert check.returncode == 0 and "FAIL" not in check.stdout and "A 16" in check.stdout


@pytest.mark.parametrize("args,needle", [
    (["--t", "1.05"], "fold where the surface does not"),
    (["--t", "1.002"], "did not converge"),
    (["--t", "1"], "needs t > 1"),
    (["--centre", "middle"], "expected a number"),
    (["--centre", "inf"], "patch centre")])
def test_cli_bad_input_near_folds(tmp_path, args, needle):
    proc = run_cli("generate", "unduloid", "--neck", "0.3", "--cells", "48", "8", "--step", "0.08",
                   *args, "-o", str(tmp_path / "u.json"))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and needle in proc.stderr
    assert len([ln for ln in proc.stderr.splitlines() if "error" in ln]) == 1
    assert list(tmp_path.iterdir()) == []


def test_fabrication_through_the_fold(through_fold):
    """The orthotropic offset (beam heights h and t·h, torsion-free nodes) holds through the
    fold, and the type-A faces of this unduloid are convex quads: ordinary glass panels."""
    from fabrication.offsets import check_offsets

    mesh, _ = through_fold
    report = check_offsets(mesh, 0.01, tol=1e-9)
    assert report.ok, report.table()
    P = mesh.vertices[mesh.faces]
    e = np.roll(P, -1, axis=1) - P
    n = np.cross(P[:, 2] - P[:, 0], P[:, 3] - P[:, 1])
    turn = np.einsum("fkj,fj->fk", np.cross(e, np.roll(e, -1, axis=1)), n)
    fold = face_types(mesh.combinatorics, mesh.curvature_sign) == FACE_TYPES.index("A")
    assert fold.sum() == 16 and np.all(turn[fold] > 0)


def test_other_branch_of_a_folded_patch(through_fold):
    """--sheet minus on a folded patch: every sign reversed, still an S-CMC (the point
    reflection of M − G), with ρ ρ' = (t² − 1)/4 at every vertex against the plus branch."""
    plus, _ = through_fold
    sol = generate(UnduloidSpec(0.3, (48, 8), 0.08), Options(sheet="minus"))
    minus = sol.mesh
    assert check_mesh(minus).ok
    assert np.array_equal(minus.curvature_sign, -plus.curvature_sign)
    prod = plus.sphere_radius * minus.sphere_radius
    assert np.allclose(prod, (plus.t - 1) * (plus.t + 1) / 4, rtol=1e-12, atol=0)
    assert sol.deviation_summary["max_over_span"] < 1e-3
