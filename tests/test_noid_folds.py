"""n-noids through folds (Sec. 6): the family of pieces followed past the synclastic range.

The piece's packing is solved on signed radii with planar ends; the legs cross a parabolic
line and the ends lie in anticlastic necks. Checked from the files' own invariants, the
symmetry group (vertex by vertex, with the Gauss map and the signs), the valence-2n nodes,
and the outer Jacobian of the signed planar-boundary solve against finite differences of
complete re-solves.
"""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from conftest import central_differences, run_cli
from scmc.routes import NoidSpec, Options, generate
from scmc.planar_boundary import _Unknowns, _conditions, _outer_jacobian
from scmc.checks import check_mesh
from scmc.codec import read_scmc_mesh
from scmc.errors import SCMCError
from scmc.folds import FACE_TYPES, face_types
from scmc.routes.noid import _end_plane
from scmc.odcp import (angles_from_signed_targets, signed_residual_and_jacobian, signed_targets,
                       solve_signed_odcp)


@pytest.fixture(scope="module")
def four_noid():
    sol = generate(NoidSpec(ends=4, cells=(8, 16), end_angle=30.0, folds=True))
    return sol.mesh, sol


def rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def mirror(normal: np.ndarray) -> np.ndarray:
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    return np.eye(3) - 2 * np.outer(n, n)


def symmetry_errors(mesh, g: np.ndarray) -> tuple[float, float, bool]:
    """Max distance from a mapped vertex to its nearest vertex / span, the Gauss map's error
    on the same correspondence, and whether the signs correspond."""
    X = mesh.vertices
    d, idx = cKDTree(X).query(X @ g.T)
    gauss = float(np.abs(mesh.gauss[idx] - mesh.gauss @ g.T).max())
    return float(d.max() / np.ptp(X, axis=0).max()), gauss, bool(
        np.array_equal(mesh.curvature_sign[idx], mesh.curvature_sign))


def _group(n: int) -> list[np.ndarray]:
    s = np.pi / n
    return [rot_z(2 * np.pi / n), mirror([0, 1, 0]), mirror([-np.sin(s), np.cos(s), 0]),
            mirror([0, 0, 1])]


def test_four_noid_through_folds_is_an_scmc_with_both_signs(four_noid):
    mesh, sol = four_noid
    report = check_mesh(mesh)
    assert report.ok, report.table()
    assert max(r.residual for r in report.rows) < 1e-11
    assert (mesh.curvature_sign < 0).any() and (mesh.curvature_sign > 0).any()
    q = mesh.combinatorics
    inner = ~q.is_boundary_vertex
    assert np.sum(q.valence[inner] == 8) == 2 and np.all(np.isin(q.valence[inner], (4, 8)))
    eight = np.nonzero(inner & (q.valence == 8))[0]
    assert np.all(mesh.curvature_sign[eight] == 1)           # the umbilics stay synclastic
    types = face_types(q, mesh.curvature_sign)
    assert (types == FACE_TYPES.index("A")).sum() > 0
    assert report.info["face types"] == sol.diagnostics["solver"]["folds"]["face_types"]
    # t is solved: beyond the synclastic range of this net (t ≤ 1.0008 at 8 × 16)
    assert 1.001 < mesh.t < 1.002


def test_four_noid_through_folds_is_symmetric(four_noid):
    mesh, _ = four_noid
    for g in _group(4):
        pos, gauss, signs = symmetry_errors(mesh, g)
        assert pos < 1e-12 and gauss < 1e-12 and signs
    assert symmetry_errors(mesh, rot_z(np.pi / 4))[0] > 1e-3        # not 8-fold


def test_ends_stay_planar_in_the_necks(four_noid):
    mesh, _ = four_noid
    span = np.ptp(mesh.vertices, axis=0).max()
    q = mesh.combinatorics
    for loop in q.boundary_loops:
        P = mesh.vertices[loop] - mesh.vertices[loop].mean(axis=0)
        assert np.abs(P @ np.linalg.svd(P)[2][-1]).max() / span < 1e-12
        assert np.all(mesh.curvature_sign[loop] == -1)              # the end lies in the neck


def test_signed_targets_round_trip(four_noid):
    _, sol = four_noid
    mesh, br = sol.route.piece.mesh, sol.route.boundary
    sigma = br.odcp.packing.sigma_vertex
    rhs = signed_targets(mesh, br.boundary_angles, sigma)
    assert np.max(np.abs(rhs - br.signed_targets)) < 1e-14
    back = angles_from_signed_targets(mesh, rhs, sigma)
    bd = mesh.is_boundary_vertex
    assert np.max(np.abs(back[bd] - br.boundary_angles[bd])) < 1e-14


def test_signed_piece_jacobian_matches_finite_differences(four_noid):
    """The signed system's Jacobian on the piece (corners of valence 1, mirror sides, both
    signs) against central differences."""
    _, sol = four_noid
    mesh, br = sol.route.piece.mesh, sol.route.boundary
    x = br.odcp.packing.signed_all()
    assert (x < 0).any()
    _, J = signed_residual_and_jacobian(x, mesh, br.signed_targets, br.t)
    fd = central_differences(
        lambda y: signed_residual_and_jacobian(y, mesh, br.signed_targets, br.t, jacobian=False)[0],
        x, 1e-7)
    assert np.max(np.abs(fd - J.toarray())) < 1e-6 * np.max(np.abs(J.toarray()))


def test_signed_boundary_jacobian_matches_complete_resolves(four_noid):
    """∂(planar and closing conditions)/∂(end targets, t) of the signed boundary solve against
    central differences in which every point is a complete signed ODCP solve and layout."""
    _, sol = four_noid
    piece, br = sol.route.piece, sol.route.boundary
    mesh, root = piece.mesh, piece.corners["U_top"]
    free = np.unique(piece.sides["end"])
    planar = _end_plane(piece, float(br.offsets[0]))
    from scmc.routes.noid import _closing_conditions
    closes = _closing_conditions(piece, False)
    unk = _Unknowns(len(free), True, 0)
    J = _outer_jacobian(mesh, br.odcp.packing, unk, free, root, planar, br.offsets, closes,
                        signed=True)

    def conditions(y: np.ndarray) -> np.ndarray:
        rhs = br.signed_targets.copy()
        rhs[free] = y[:-1]
        res = solve_signed_odcp(mesh, float(y[-1]), rhs, br.odcp.packing.signed_all()).require()
        return _conditions(mesh, res.packing, root, planar, br.offsets, closes)[0]

    y0 = np.concatenate([br.signed_targets[free], [br.t]])
    fd = central_differences(conditions, y0, 1e-6)
    assert np.max(np.abs(fd - J)) < 1e-5 * np.max(np.abs(J))


@pytest.mark.parametrize("n,cells,psi,t_min", [(3, (8, 8), 109.0, 1.016), (4, (8, 16), 64.0, 1.003)])
def test_noid_through_folds_with_an_anticlastic_waist(n, cells, psi, t_min):
    """Followed far enough the fold line sweeps from the ends over the legs and crosses the
    mirror between two legs (measured: 4-noid 8 x 16 at ψ ≈ 61°, trinoid 8 x 8 at ≈ 108°):
    the waist is anticlastic, the valence-2n umbilics stay synclastic. Every fold face, of
    types A, B and D, is a planar convex quad and the beam offset holds."""
    from fabrication.offsets import check_offsets

    sol = generate(NoidSpec(ends=n, cells=cells, end_angle=psi, folds=True))
    mesh = sol.mesh
    report = check_mesh(mesh)
    assert report.ok, report.table()
    assert max(r.residual for r in report.rows) < 1e-11
    q = mesh.combinatorics
    umbilics = np.nonzero(~q.is_boundary_vertex & (q.valence == 2 * n))[0]
    assert len(umbilics) == 2 and np.all(mesh.curvature_sign[umbilics] == 1)
    for g in _group(n):
        pos, gauss, signs = symmetry_errors(mesh, g)
        assert pos < 1e-12 and gauss < 2e-12 and signs
    # the waist: the piece's vertex on the mirror at azimuth π/n, on the equator
    m, k = cells
    piece = sol.route.boundary.odcp.packing.sigma_vertex.reshape(m + 1, k + 1)
    assert piece[0, k // 2] == -1 and piece[0, 0] == 1 and np.all(piece[m - 3:] == -1)
    types = face_types(q, mesh.curvature_sign)
    fold = np.isin(types, [FACE_TYPES.index(c) for c in "ABD"])
    P = mesh.vertices[mesh.faces[fold]]
    e = np.roll(P, -1, axis=1) - P
    turn = np.einsum("fkj,fj->fk", np.cross(e, np.roll(e, -1, axis=1)),
                     np.cross(P[:, 2] - P[:, 0], P[:, 3] - P[:, 1]))
    assert fold.sum() > 0 and np.all(turn > 0)
    assert check_offsets(mesh, 0.012, tol=1e-9).ok
    assert sol.source["through_folds"] and sol.source["end_angle_deg"] == pytest.approx(psi, abs=1e-12)
    assert mesh.t > t_min


def test_cli_noid_through_folds(tmp_path):
    out = tmp_path / "q.json"
    proc = run_cli("generate", "noid", "--ends", "4", "--end-angle", "30", "--folds", "-o", str(out),
                   "--no-preview", "-q")
    assert proc.returncode == 0, proc.stderr
    check = run_cli("check", str(out))
    assert check.returncode == 0 and "FAIL" not in check.stdout and " A " in check.stdout
    mesh = read_scmc_mesh(out)
    assert mesh.meta["source"]["through_folds"] is True
    assert "folds" in mesh.meta["solver"]


@pytest.mark.parametrize("args,needle", [(["--t", "1.001"], "give --end-angle, not --t"),
                                         (["--end-angle", "125"], "end angle through folds")])
def test_cli_bad_input_through_folds(tmp_path, args, needle):
    proc = run_cli("generate", "noid", "--ends", "4", "--folds", *args, "-o", str(tmp_path / "q.json"))
    assert proc.returncode == 2 and needle in proc.stderr and "Traceback" not in proc.stderr
    assert len([ln for ln in proc.stderr.splitlines() if "error" in ln]) == 1
    assert list(tmp_path.iterdir()) == []


def test_library_refuses_fold_options():
    with pytest.raises(SCMCError, match="not --t"):
        generate(NoidSpec(ends=4, cells=(8, 16), folds=True), Options(t=1.001))


def test_fabrication_on_a_folded_noid(four_noid):
    """What export checks holds through the folds of an n-noid: the orthotropic offset (beam
    heights h and t·h, torsion-free nodes) at every node, both signs; and the fold faces
    (types A and D) are planar convex quads whose set-back outlines are convex glass panels."""
    from fabrication.offsets import check_offsets
    from fabrication.panels import face_planes, panel_outlines

    mesh, _ = four_noid
    report = check_offsets(mesh, 0.012, tol=1e-9)      # 0.12 m beams at scale 10
    assert report.ok and max(report.maxima.values()) < 1e-11, report.table()
    types = face_types(mesh.combinatorics, mesh.curvature_sign)
    fold = np.isin(types, [FACE_TYPES.index("A"), FACE_TYPES.index("D")])
    assert fold.sum() == 112 + 32
    P = mesh.vertices[mesh.faces[fold]]
    n = np.cross(P[:, 2] - P[:, 0], P[:, 3] - P[:, 1])
    n /= np.linalg.norm(n, axis=1)[:, None]
    e = np.roll(P, -1, axis=1) - P
    off_plane = np.abs(np.einsum("fkj,fj->fk", P - P.mean(axis=1)[:, None], n)).max()
    assert off_plane < 1e-11 * np.linalg.norm(e, axis=2).max()
    turn = np.einsum("fkj,fj->fk", np.cross(e, np.roll(e, -1, axis=1)), n)
    assert np.all(turn > 0)                                   # convex, not self-intersecting
    assert np.all(face_planes(mesh).residual[fold] < 1e-9)    # tangential: a uniform setback exists
    for p in (o for o in panel_outlines(mesh, joint=0.002) if fold[o.face]):   # 0.02 m at scale 10
        xy = p.outline_mm
        d = np.roll(xy, -1, axis=0) - xy
        assert p.area_mm2 > 0 and np.all(d[:, 0] * np.roll(d[:, 1], -1) - d[:, 1] * np.roll(d[:, 0], -1) > 0)
