"""The whole-film route past its wires (scmc.net.reach) on a coarse square window, against
figures recomputed here without the route's own helpers: the wire's vertical gap to the S-CMC
by a point-in-quad test of this file, the covered area by shapely, the nodes' distance to the
film by trimesh; the S-CMC's independence of the input's numbering; the command line's wire
options.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely

from conftest import run_cli
from scmc.checks import check_mesh
from scmc.codec import read_scmc_mesh
from scmc.film.io import write_mesh
from scmc.film.solve import solve_film
from scmc.film.wires import boundary_from_json_dict
from scmc.net.reach import grown_cells
from scmc.net.trisurface import TriSurface, surface_from_arrays
from scmc.routes import MeshSpec, generate

SQUARE = [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]
CELL = 0.1


def _square_film(edge: float = 0.08) -> TriSurface:
    b = boundary_from_json_dict({"format": "scmc-boundary", "version": 1, "units": "m",
                                 "curves": [SQUARE]})
    f = solve_film(b, volume=1.0, edge_length=edge)
    return surface_from_arrays(f.x, f.faces, units="m", source="square")


@pytest.fixture(scope="module")
def square():
    surf = _square_film()
    return surf, generate(MeshSpec(surf, edge_length=CELL))


def _boundary_loop(surf: TriSurface) -> np.ndarray:
    """The film's boundary vertices in order, from its boundary edges alone."""
    F = surf.faces
    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    key = {tuple(e) for e in E.tolist()}
    nxt = {a: b for a, b in E.tolist() if (b, a) not in key}
    start = min(nxt)
    loop, v = [start], nxt[start]
    while v != start:
        loop.append(v)
        v = nxt[v]
    return np.asarray(loop)


def _face_planes(X: np.ndarray, quads: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(unit normals, centroids) of the quads' best planes (SVD of their four corners)."""
    P = X[quads]
    c = P.mean(axis=1)
    n = np.linalg.svd(P - c[:, None], full_matrices=False)[2][:, 2]
    return n, c


def _vertical_gaps(X: np.ndarray, quads: np.ndarray, S: np.ndarray) -> np.ndarray:
    """(N,) per point z − z of the plane of a quad over it in plan (of several, the nearest
    plane), NaN where no quad is over it."""
    n, c = _face_planes(X, quads)
    Q = X[quads][:, :, :2]                                      # (F, 4, 2)
    e = np.roll(Q, -1, axis=1) - Q
    r = S[:, None, None, :2] - Q[None]                          # (N, F, 4, 2)
    cross = e[None, ..., 0] * r[..., 1] - e[None, ..., 1] * r[..., 0]
    eps = 1e-12 * np.max(np.abs(Q))
    inside = (cross >= -eps).all(axis=2) | (cross <= eps).all(axis=2)
    d = S[:, None, :] - c[None]
    gap = d[..., 2] + (n[None, :, 0] * d[..., 0] + n[None, :, 1] * d[..., 1]) / n[None, :, 2]
    gap = np.where(inside, gap, np.inf)
    best = np.argmin(np.abs(gap), axis=1)
    out = gap[np.arange(len(S)), best]
    return np.where(np.isfinite(out), out, np.nan)


def _dense(P: np.ndarray, per_edge: int) -> np.ndarray:
    """The closed polyline P with per_edge points on each side, its vertices included."""
    t = np.arange(per_edge)[:, None, None] / per_edge
    return (P[None] + t * (np.roll(P, -1, axis=0) - P)[None]).transpose(1, 0, 2).reshape(-1, 3)


def test_the_wire_is_the_films_boundary_and_lies_on_the_faces(square):
    surf, res = square
    mesh = res.mesh
    wires = mesh.meta["wires"]["wires"]
    assert len(wires) == 1 and wires[0]["closed"]
    W = np.asarray(wires[0]["points"])
    B = surf.vertices[_boundary_loop(surf)]
    assert len(W) == len(B)
    # the same points, in some order: each wire point's nearest boundary vertex is distinct
    d = np.linalg.norm(W[:, None] - B[None], axis=2)
    assert d.min(axis=1).max() < 1e-12 and len(set(d.argmin(axis=1))) == len(B)
    fit = mesh.meta["net"]["wire_fit"]
    assert fit["fitted"] and fit["wires"][0]["uncovered_samples"] == 0
    gap = _vertical_gaps(mesh.vertices, mesh.faces, _dense(W, 40))
    assert not np.isnan(gap).any()                  # every point of the wire under a face
    mine = float(np.abs(gap).max())
    reported = fit["wires"][0]["after_max"]
    # the route samples at a quarter cell, here forty points a side: its max is ours or a bit less
    assert reported <= mine * (1 + 1e-9) and mine <= 1.05 * reported, (mine, reported)
    assert mine <= fit["tolerance_over_span"] * fit["span"]
    assert fit["wires"][0]["before_max"] > reported         # the fit closed some of the gap


def test_the_covered_area_is_the_faces_cut_at_the_wire(square):
    surf, res = square
    mesh = res.mesh
    X, quads = mesh.vertices, mesh.faces
    outline = shapely.Polygon(surf.vertices[_boundary_loop(surf)][:, :2])
    n, _ = _face_planes(X, quads)
    plan = [shapely.Polygon(X[q][:, :2]) for q in quads]
    cut_plan = np.array([p.intersection(outline).area for p in plan])
    cut = cut_plan / np.abs(n[:, 2])
    T = surf.vertices[surf.faces]
    film_area = 0.5 * np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1).sum()
    # covered: in plan (the walls are vertical), against the film's plan, the outline's area
    covered = 1 - mesh.meta["net"]["uncovered_fraction"]
    assert covered == pytest.approx(min(1.0, cut_plan.sum() / outline.area), abs=1e-9)
    assert mesh.meta["net"]["area_over_film"] == pytest.approx(cut.sum() / film_area, rel=1e-6)
    # faces beyond the wire are kept: the S-CMC's plan reaches past the outline
    whole = shapely.union_all(plan)
    assert whole.area > outline.area and whole.difference(outline).area > 0.01 * outline.area
    assert covered > 0.95


def test_the_mesh_checks_with_its_wires(square):
    _, res = square
    report = check_mesh(res.mesh, tol=1e-9, wires=True)
    assert report.ok, report.summary()
    assert any("wire" in r.name for r in report.rows)


def _point_triangle_distance(P: np.ndarray, T: np.ndarray) -> np.ndarray:
    """(N,) the distance of each point to the nearest of the triangles T (F, 3, 3), by brute
    force: the nearest point of each triangle (inside, on a side or a corner)."""
    a, b, c = T[:, 0], T[:, 1], T[:, 2]
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1)[:, None]
    out = np.empty(len(P))
    for k, p in enumerate(P):
        h = np.sum((p - a) * n, axis=1)
        q = p - h[:, None] * n                                  # foot on each plane
        inside = np.ones(len(T), bool)
        for u, v in ((a, b), (b, c), (c, a)):
            inside &= np.sum(np.cross(v - u, q - u) * n, axis=1) >= 0
        best = np.where(inside, np.abs(h), np.inf)
        for u, v in ((a, b), (b, c), (c, a)):
            t = np.clip(np.sum((p - u) * (v - u), axis=1) / np.sum((v - u) ** 2, axis=1), 0, 1)
            best = np.minimum(best, np.linalg.norm(u + t[:, None] * (v - u) - p, axis=1))
        out[k] = best.min()
    return out


def test_the_node_distance_is_over_the_nodes_inside_the_wire(square):
    surf, res = square
    X = res.mesh.vertices - np.asarray(surf.info.get("origin", np.zeros(3)))
    outline = surf.vertices[_boundary_loop(surf)]
    inside = shapely.contains_xy(shapely.Polygon(outline[:, :2]), X[:, 0], X[:, 1])
    assert 0 < inside.sum() < len(X)                    # nodes past the wire exist
    T = surf.vertices[surf.faces]
    d = _point_triangle_distance(X[inside], T)
    dist = res.mesh.meta["distance_to_input"]
    assert dist["max"] == pytest.approx(float(d.max()), rel=1e-6)
    # the nodes past the wire are farther from the film: had they been counted, the max
    # would be theirs
    assert _point_triangle_distance(X[~inside], T).max() > d.max()


def test_the_node_distance_rms_is_over_the_nodes_inside_the_wire(square):
    surf, res = square
    X = res.mesh.vertices - np.asarray(surf.info.get("origin", np.zeros(3)))
    outline = shapely.Polygon(surf.vertices[_boundary_loop(surf)][:, :2])
    d = _point_triangle_distance(X[shapely.contains_xy(outline, X[:, 0], X[:, 1])],
                                 surf.vertices[surf.faces])
    assert res.mesh.meta["distance_to_input"]["rms"] == pytest.approx(
        float(np.sqrt(np.mean(d ** 2))), rel=1e-6)


def _renumbered(surf: TriSurface) -> TriSurface:
    """The same film with its vertices and triangles in another order, each triangle from
    another corner (the orientation kept)."""
    rng = np.random.default_rng(11)
    perm = rng.permutation(surf.n_vertices)             # new vertex k is old vertex perm[k]
    new_of_old = np.empty_like(perm)
    new_of_old[perm] = np.arange(len(perm))
    F = np.roll(new_of_old[surf.faces][rng.permutation(surf.n_faces)], 1, axis=1)
    return TriSurface(surf.vertices[perm], F, units="m", source="square")


def _sorted_nodes(X: np.ndarray) -> np.ndarray:
    return X[np.lexsort(X.T[::-1].round(6))]


def test_the_band_and_net_do_not_depend_on_the_films_numbering(square):
    """Without the boundary fit, the whole route (chart, band, kept cells, placement on the
    wires) gives the same S-CMC from a renumbered film."""
    surf, _ = square
    a = generate(MeshSpec(surf, edge_length=CELL, fit_boundary=False))
    b = generate(MeshSpec(_renumbered(surf), edge_length=CELL, fit_boundary=False))
    Ba, Bb = a.route.whole_chart.band.surf.vertices, b.route.whole_chart.band.surf.vertices
    assert Ba.shape == Bb.shape
    assert np.abs(_sorted_nodes(Ba) - _sorted_nodes(Bb)).max() <= 1e-9 * surf.span
    A, B = a.mesh.vertices, b.mesh.vertices
    assert A.shape == B.shape
    assert np.abs(_sorted_nodes(A) - _sorted_nodes(B)).max() <= 1e-9 * surf.span


def test_the_fitted_s_cmc_does_not_depend_on_the_films_numbering(square):
    surf, res = square
    other = generate(MeshSpec(_renumbered(surf), edge_length=CELL)).mesh
    A, B = res.mesh.vertices, other.vertices
    assert A.shape == B.shape
    # the same fit (same steps, same refusals): the nets agree to the Newton solves' rounding
    assert np.abs(_sorted_nodes(A) - _sorted_nodes(B)).max() <= 1e-6 * surf.span
    assert other.meta["net"]["boundary_fit"]["steps"] == res.mesh.meta["net"]["boundary_fit"]["steps"]


@pytest.fixture(scope="module")
def square_ply(tmp_path_factory, square):
    surf, _ = square
    path = tmp_path_factory.mktemp("film") / "square.ply"
    write_mesh(path, "ply", surf.vertices, surf.faces, np.zeros_like(surf.vertices))
    return path


def test_a_tight_wire_goal_is_refused_in_one_line(square_ply, tmp_path):
    out = tmp_path / "net.json"
    args = ("generate", "mesh", str(square_ply), "--edge-length", str(CELL), "--wire-tol", "1e-6",
            "-o", str(out), "--no-preview", "-q")
    proc = run_cli(*args)
    assert proc.returncode == 2 and not out.exists()
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "wire 0" in lines[0], proc.stderr
    gap = float(lines[0].split(" it lies ")[1].split()[0])
    assert 1e-4 < gap < 0.01
    proc = run_cli(*args, "--allow-unfitted")
    assert proc.returncode == 0, proc.stderr
    fit = json.loads(out.read_text())["meta"]["net"]["wire_fit"]
    assert fit["fitted"] is False
    assert fit["wires"][0]["after_max"] == pytest.approx(gap, rel=1e-3)


def test_inside_wires_keeps_the_net_within_the_wire(square_ply, square, tmp_path):
    surf, _ = square
    out = tmp_path / "inside.json"
    proc = run_cli("generate", "mesh", str(square_ply), "--edge-length", str(CELL),
                   "--inside-wires", "-o", str(out), "--no-preview", "-q")
    assert proc.returncode == 0, proc.stderr
    mesh = read_scmc_mesh(out)
    assert "wires" not in mesh.meta
    outline = shapely.Polygon(surf.vertices[_boundary_loop(surf)][:, :2])
    X = mesh.vertices
    # the cells are those on the film; placed on it, the nodes next to the wire stray past it
    # in plan by no more than their distance to the film (the node goal), not by a cell
    out = ~shapely.contains_xy(outline, X[:, 0], X[:, 1])
    stray = shapely.distance(shapely.points(X[out][:, :2]), outline.exterior)
    assert stray.max(initial=0.0) <= mesh.meta["distance_to_input"]["max"]
    assert stray.max(initial=0.0) < 0.25 * CELL
    plan = [shapely.Polygon(X[q][:, :2]) for q in mesh.faces]
    beyond = sum(p.difference(outline).area for p in plan)
    assert beyond < 1e-3 * outline.area, beyond


@pytest.mark.parametrize("rings", [0, 1, 3])
def test_grown_cells_add_rings_of_neighbours(rings):
    """On a 9 × 9 grid of cells, one kept cell at the centre grows to the (2r + 1)² block
    around it after r rings of cells sharing a node, and a kept corner cell to (r + 1)²."""
    n = 9
    F = np.array([[(n + 1) * j + i, (n + 1) * j + i + 1, (n + 1) * (j + 1) + i + 1, (n + 1) * (j + 1) + i]
                  for j in range(n) for i in range(n)])
    centre = np.zeros(n * n, bool)
    centre[4 * n + 4] = True
    corner = np.zeros(n * n, bool)
    corner[0] = True
    assert grown_cells(F, centre, rings).sum() == (2 * rings + 1) ** 2
    assert grown_cells(F, corner, rings).sum() == (rings + 1) ** 2
    i, j = np.divmod(np.flatnonzero(grown_cells(F, centre, rings)), n)
    assert np.abs(i - 4).max() == rings and np.abs(j - 4).max() == rings
