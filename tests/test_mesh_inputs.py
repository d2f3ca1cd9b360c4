"""Meshes from other tools through the mesh route: Delaunay corners, Surface Evolver films,
coincident vertices, site coordinates, millimetres and large films, against closed forms and
an independent solver."""

import json
import subprocess
import sys

import numpy as np
import pytest
import trimesh
from scipy.spatial import Delaunay, cKDTree

from scmc.routes import MeshSpec, generate
from scmc.checks import check_mesh
from scmc.errors import SCMCError
from scmc.film.io import ply_bytes
from scmc.net import curvature as curvature_module
from scmc.net.curvature import cmc_report, curvature, two_ring
from scmc.routes.mesh import place_mesh
from scmc.net.samples import unduloid_triangulation
from scmc.net.trisurface import read_surface, surface_from_arrays
from scmc.net.umbilics import find_umbilics
from scmc.surfaces.unduloid import Unduloid

from conftest import run_cli
from evolver_support import evolver, square_window_film

NECK, HALF = 0.3, 0.64


def delaunay_patch(n_inner: int, n_side: int, seed: int):
    """A plain Delaunay mesh of the unduloid bulge: random points inside, ``n_side`` segments
    a side, so the corners lie in single triangles whose two rings hold 4 vertices."""
    rng = np.random.default_rng(seed)
    s = np.linspace(-HALF, HALF, n_side + 1)
    lo, hi = np.full_like(s, -HALF), np.full_like(s, HALF)
    side = np.concatenate([np.c_[s, lo], np.c_[s, hi], np.c_[lo, s][1:-1], np.c_[hi, s][1:-1]])
    P = np.vstack([side, rng.uniform(-HALF, HALF, (n_inner, 2))])
    tri = Delaunay(P).simplices
    X = Unduloid(NECK).point(P[:, 0], P[:, 1])
    surf = surface_from_arrays(X, tri, source="delaunay")
    _, i = cKDTree(X).query(surf.vertices)
    return surf, P[i]


def write_ply(path, X, T):
    """Double-precision PLY, as ``inflate`` writes it."""
    path.write_bytes(ply_bytes(np.asarray(X, float), np.asarray(T), np.zeros_like(X)))
    return path


# --------------------------------------------------------------------------- Delaunay corners
def test_delaunay_corners_in_single_triangles_get_curvature_like_the_closed_form():
    surf, uv = delaunay_patch(2000, 100, seed=2)
    single = np.bincount(surf.faces.ravel()) == 1
    _, mask = two_ring(surf)
    assert single.sum() >= 2 and mask.sum(axis=1).min() < 5     # what used to be refused
    curv = curvature(surf)
    und = Unduloid(NECK)
    n = und.normal(uv[:, 0], uv[:, 1])
    err = np.linalg.norm(curv.normals - n, axis=1)
    assert err.max() < 1e-3 and err[single].max() < 3e-4       # measured 3.0e-4, 1.0e-4
    assert np.abs(curv.H_vertex - 1.0).max() < 0.02              # measured 0.0084
    assert np.abs(curv.H_vertex[single] - 1.0).max() < 0.01      # measured 0.0056
    rep = cmc_report(surf, curv)
    assert rep.H_disc == pytest.approx(1.0, abs=5e-3) and rep.spread < 0.02


def test_delaunay_patch_to_a_checked_scmc():
    surf, _ = delaunay_patch(2000, 100, seed=2)
    res = generate(MeshSpec(surf, edge_length=0.08))
    assert check_mesh(res.mesh, tol=1e-9).ok
    assert res.mesh.meta["distance_to_input"]["max_over_span"] < 2e-3
    assert abs(res.route.grid.info["rows"] - 16) <= 5 and abs(res.route.grid.info["columns"] - 16) <= 5


def regular_grid(kind: str, n: int):
    """A regular (θ, φ) grid of n × n cells, two triangles each, of the unit sphere or the
    cylinder of radius 1 (a quarter radian either way of the equator / the x axis)."""
    s, t = np.meshgrid(np.linspace(-0.5, 0.5, n + 1), np.linspace(-0.5, 0.5, n + 1), indexing="ij")
    if kind == "sphere":
        th = 0.5 * np.pi + s
        X = np.stack([np.sin(th) * np.cos(t), np.sin(th) * np.sin(t), np.cos(th)], -1)
    else:
        X = np.stack([np.cos(s), np.sin(s), t], -1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    T = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return surface_from_arrays(X.reshape(-1, 3), T)


@pytest.mark.parametrize("kind, H", [("sphere", 1.0), ("cylinder", 0.5)])
def test_regular_meshes_keep_second_order_accuracy_up_to_the_corners(kind, H):
    """H against 1/R (sphere) and 1/(2r) (cylinder) at every vertex, corners included, and
    the normals against the radial direction: the error falls 4× when the edges halve."""
    err = []
    for n in (20, 40):
        surf = regular_grid(kind, n)
        curv = curvature(surf)
        e = np.abs(np.abs(curv.H_vertex) - H) / H
        err.append(e.max())
        assert e[~surf.is_boundary_vertex].max() < 1.0 / n ** 2     # measured 0.94 / n²
        radial = surf.vertices * ([1, 1, 1] if kind == "sphere" else [1, 1, 0])
        radial /= np.linalg.norm(radial, axis=1)[:, None]
        assert np.abs(np.abs(np.einsum("ij,ij->i", curv.normals, radial)) - 1).max() < 1e-6
    assert err[1] < 0.3 * err[0] and err[1] < 5e-3                   # measured 0.25, 3.4e-3


# --------------------------------------------------------------------------- Surface Evolver
@pytest.fixture(scope="module")
def evolver_film(tmp_path_factory):
    program, why = evolver()
    if program is None:
        pytest.skip(why)
    return square_window_film(program, tmp_path_factory.mktemp("evolver"), refinements=6)


@pytest.mark.parametrize("export", ["obj", "off"])
def test_evolver_film_curvature_cmc_test_and_umbilic(evolver_film, export):
    """Evolver's film of the square window (32768 triangles, a vertex on the axis) read from
    our OBJ and from Evolver's own OFF: H from the CMC test equals Evolver's pressure / 2,
    the enclosed volume 1, and one umbilic of order 2 (valence 8) on the axis."""
    film = evolver_film
    assert film.triangles == 32768 and film.volume == pytest.approx(1.0, abs=1e-9)
    surf = read_surface(getattr(film, export))
    assert surf.n_faces == 32768
    X = surf.vertices + surf.info["origin"]
    assert np.min(np.hypot(X[:, 0], X[:, 1])) < 1e-12           # the vertex on the axis
    F = surf.faces
    vol = np.sum(np.einsum("ij,ij->i", X[F[:, 0]], np.cross(X[F[:, 1]], X[F[:, 2]]))) / 6
    assert abs(vol) == pytest.approx(1.0, abs=1e-4)              # OFF keeps 6 decimals
    curv = curvature(surf)
    rep = cmc_report(surf, curv)
    assert rep.H_disc == pytest.approx(film.pressure / 2, rel=1e-4)
    assert rep.spread < 1e-3 and not rep.minimal
    umb = find_umbilics(surf, curv)
    assert [u.order for u in umb] == [2]
    pos = umb[0].position + surf.info["origin"]
    assert np.hypot(pos[0], pos[1]) < 2.0 / 128                  # within a cell of the axis


def test_a_point_inserted_on_a_vertex_collapses_back_to_the_film(evolver_film):
    """The 1 → 3 split of a triangle at its corner (a point on the axis, where a vertex
    already is), exactly and 1e-17 off: the coincident vertices merge, the two collapsed
    triangles are dropped, the film is what it was."""
    surf = read_surface(evolver_film.obj)
    X, F = surf.vertices, surf.faces
    centre = int(np.argmin(np.hypot(*(X + surf.info["origin"])[:, :2].T)))
    f = int(np.nonzero((F == centre).any(axis=1))[0][0])
    a, b, c = F[f]
    for offset in (0.0, 1e-17):
        p = X[centre] + offset
        v = len(X)
        F2 = np.vstack([np.delete(F, f, axis=0), [[a, b, v], [b, c, v], [c, a, v]]])
        out = surface_from_arrays(np.vstack([X, p]), F2, source="inserted")
        assert (out.n_vertices, out.n_faces) == (surf.n_vertices, surf.n_faces)
        assert out.info["collapsed_triangles"] == 2
        assert cmc_report(out, curvature(out)).H_disc == pytest.approx(evolver_film.pressure / 2,
                                                                        rel=1e-4)


def test_a_zero_area_triangle_of_distinct_vertices_is_named():
    X = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [1, 1, 0], [1, -1, 0.1]], float)
    T = np.array([[0, 1, 3], [1, 2, 3], [0, 2, 1], [0, 4, 2]])
    with pytest.raises(SCMCError, match=r"triangle \d+ \(vertices .*\) has zero area"):
        surface_from_arrays(X, T)


# --------------------------------------------------------------------------- site coordinates
@pytest.fixture(scope="module")
def bulge6k():
    X, T, _ = unduloid_triangulation(NECK, (-HALF, HALF), (-HALF, HALF), 6000, seed=7)
    return X, T


@pytest.mark.parametrize("shift", [(1000.0, -500.0, 30.0), (450e3, 5.4e6, 120.0)])
def test_a_film_in_site_coordinates_gives_the_same_net(tmp_path, bulge6k, shift):
    X, T = bulge6k
    ref = generate(MeshSpec(read_surface(write_ply(tmp_path / "a.ply", X, T)), edge_length=0.08))
    far = generate(MeshSpec(read_surface(write_ply(tmp_path / "b.ply", X + shift, T)), edge_length=0.08))
    a, b = ref.mesh, far.mesh
    assert np.array_equal(a.faces, b.faces) and np.array_equal(a.edges, b.edges)
    # the input is itself rounded to u = ulp(|shift|) (1e-13 m at 1 km, 1e-9 m at 5,400 km):
    # the net may differ by what that does to second differences over an edge h, not more
    # (before the local origin: t differed by 1e-6 and M by 2e-4 m at 1 km)
    h = float(np.mean(np.linalg.norm(np.diff(X[T][:, [0, 1]], axis=1)[:, 0], axis=1)))
    rel = 100 * np.spacing(max(np.abs(shift))) / h                # 6e-10 and 5e-6
    span = ref.route.surface.span
    assert np.max(np.abs(b.vertices - np.array(shift) - a.vertices)) < rel * span
    assert abs(b.t - a.t) < rel and abs(b.scale / a.scale - 1) < rel
    # the S-CMC before placement passes the check; placed at 5,400 km its coordinates are
    # rounded to 1e-9 m, so only a check relative to the local size can pass it there
    assert check_mesh(far.route.unplaced.mesh, tol=1e-9).ok
    if max(np.abs(shift)) < 1e4:
        assert check_mesh(place_mesh(b, 1.0, np.eye(3), -np.array(shift), b.units), tol=1e-9).ok


def test_single_precision_site_coordinates_are_refused_in_one_line(tmp_path, bulge6k):
    X, T = bulge6k
    path = tmp_path / "site.stl"                                    # binary STL: float32
    trimesh.Trimesh(X + (450e3, 5.4e6, 120.0), T, process=False).export(path)
    proc = run_cli("generate", "mesh", str(path), "--edge-length", "0.08", "-o",
                   str(tmp_path / "m.json"), "--no-preview", "-q")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "single precision" in lines[0], proc.stderr


def test_a_film_in_millimetres_gives_the_same_net_scaled(tmp_path, bulge6k):
    X, T = bulge6k
    m = generate(MeshSpec(read_surface(write_ply(tmp_path / "m.ply", X, T), "m"), edge_length=0.08))
    mm = generate(MeshSpec(read_surface(write_ply(tmp_path / "mm.ply", 1000 * X, T), "mm"), edge_length=80.0))
    assert mm.mesh.units == "mm" and np.array_equal(m.mesh.faces, mm.mesh.faces)
    assert np.max(np.abs(mm.mesh.vertices - 1000 * m.mesh.vertices)) < 1e-6 * 1000 * m.route.surface.span
    assert mm.mesh.t == pytest.approx(m.mesh.t, abs=1e-9)
    assert check_mesh(mm.mesh, tol=1e-9).ok


# --------------------------------------------------------------------------- large films
def test_sampled_disc_centres_agree_with_every_vertex(monkeypatch, bulge6k):
    """Beyond DISC_PAIRS the CMC test samples its disc centres: on a film small enough for
    every vertex, forcing the sample gives the same H and spread."""
    X, T = bulge6k
    surf = surface_from_arrays(X, T)
    curv = curvature(surf)
    full = cmc_report(surf, curv)
    monkeypatch.setattr(curvature_module, "DISC_PAIRS", 100_000)
    monkeypatch.setattr(curvature_module, "DISC_CHUNK", 20_000)
    sampled = cmc_report(surf, curv)
    assert sampled.H_disc == pytest.approx(full.H_disc, rel=1e-4)
    assert sampled.spread == pytest.approx(full.spread, rel=0.3, abs=1e-4)
    assert sampled.spread_max <= full.spread_max + 1e-12


LARGE = """
import resource, sys, time
from scmc.net.samples import unduloid_triangulation
from scmc.net.trisurface import surface_from_arrays
from scmc.net.curvature import curvature, cmc_report
X, T, _ = unduloid_triangulation(0.3, (-0.64, 0.64), (-0.64, 0.64), 400_000, seed=3)
surf = surface_from_arrays(X, T)
rep = cmc_report(surf, curvature(surf))
print(surf.n_faces, rep.H_disc, rep.spread, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def test_a_400k_triangle_film_through_curvature_and_the_cmc_test_in_bounded_memory():
    proc = subprocess.run([sys.executable, "-c", LARGE], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    faces, H, spread, rss_kb = proc.stdout.split()
    assert int(faces) > 390_000
    assert float(H) == pytest.approx(1.0, abs=1e-4) and float(spread) < 1e-3
    assert int(rss_kb) < 2_000_000                                  # measured 0.7 GB


def test_evolver_film_through_the_symmetric_route_with_its_axis_vertex(evolver_film, tmp_path):
    """The symmetric route inserts the axis point as a cone vertex; on the Evolver film a
    vertex is already there (1e-17 off), and its collapsed fan used to stop the command with
    'triangle 32766 has zero area'. Now: one valence-8 node on the axis, and check passes."""
    out = tmp_path / "evolver-mesh.json"
    proc = run_cli("generate", "mesh", str(evolver_film.obj), "--edge-length", "0.1",
                   "--hopf-fit", "-o", str(out), "--no-preview", "-q")
    assert proc.returncode == 0, proc.stderr
    net = json.loads(out.read_text())["meta"]["net"]
    assert net["valences"]["8"] == 1 and set(net["valences"]) == {"4", "8"}
    assert [u["order"] for u in net["umbilics"]] == [2]
    assert np.hypot(*net["umbilics"][0]["position"][:2]) < 1e-9
    proc = run_cli("check", str(out))
    assert proc.returncode == 0 and "FAIL" not in proc.stdout, proc.stdout + proc.stderr


def test_evolver_film_by_default_is_one_folded_scmc_with_its_umbilic_on_the_axis(evolver_film):
    """The whole-film route on Evolver's film (never told the film is symmetric): one zero of
    order 2 on the axis, where the square's symmetry puts it, both curvature signs, check at
    1e-9, more than 90 % of the film covered and, at 0.05 m cells, within 1 % of it."""
    surf = read_surface(evolver_film.obj)
    res = generate(MeshSpec(surf, edge_length=0.05))     # the acceptance's cells
    net = res.mesh.meta["net"]
    assert net["route"] == "whole-film"
    [u] = net["umbilics"]
    assert u["order"] == 2 and np.hypot(*u["position"][:2]) < 0.01
    assert net["valences"] == {"4": net["valences"]["4"], "8": 1}
    sign = res.mesh.curvature_sign
    assert (sign < 0).any() and (sign > 0).any()
    assert all(r.residual <= r.tol for r in check_mesh(res.mesh, tol=1e-9).rows)
    assert 1 - net["uncovered_fraction"] > 0.9
    assert res.mesh.meta["distance_to_input"]["max_over_span"] <= 0.01
