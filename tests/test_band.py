"""The film's band past its fixed wires (scmc.net.band) against closed forms and the boundary
file's own word.

A spherical cap of radius R over a square in plan, triangulated at two resolutions, is
extended with its exact normals and shape operators: on a sphere the second-order continuation
b + s d + ½ s² κ_d n (κ_d = 1/R, n towards the centre) lies at sqrt(R² + s⁴/4R²) − R ≈ s⁴/8R³
from the sphere, whatever the triangulation, so the band's distance to the sphere has a known
order and size. Combinatorics are counted from the faces alone.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import Delaunay

from scmc.film import read_boundary
from scmc.film.solve import solve_film
from scmc.net.band import BAND_CELLS, extend_past_wires, plan_loop, sliding_edges
from scmc.net.curvature import curvature
from scmc.net.trisurface import surface_from_arrays

ROOT = Path(__file__).resolve().parent.parent
R = 2.0             # the cap's sphere
HALF = 0.6          # the cap's half side in plan


def _cap(n: int):
    """The sphere |x| = R over the square [−HALF, HALF]² in plan, n × n cells of two triangles."""
    u = np.linspace(-HALF, HALF, n + 1)
    xy = np.stack(np.meshgrid(u, u), axis=-1).reshape(-1, 2)
    X = np.c_[xy, np.sqrt(R ** 2 - np.sum(xy ** 2, axis=1))]
    return surface_from_arrays(X, Delaunay(xy).simplices, units="m", source="cap")


def _band(n: int, cell: float):
    surf = _cap(n)
    X = surf.vertices
    n_in = -X / R                                   # H = 1/R > 0 on the side of the centre
    shape = (np.eye(3)[None] - n_in[:, :, None] * n_in[:, None, :]) / R
    z = X[:, 0] + 1j * X[:, 1]
    return surf, extend_past_wires(surf, z, n_in, shape, np.full(len(X), cell))


def _sphere_error(surf, band) -> float:
    Y = band.surf.vertices[surf.n_vertices:]
    return float(np.max(np.abs(np.linalg.norm(Y, axis=1) - R)))


def _directed_edges(F: np.ndarray) -> np.ndarray:
    return np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])


@pytest.mark.parametrize("n", [12, 24])
def test_the_band_continues_a_sphere_to_second_order(n):
    cells = np.array([0.2, 0.1, 0.05])
    err = np.array([_sphere_error(*_band(n, c)) for c in cells])
    order = np.log2(err[:-1] / err[1:])
    s = BAND_CELLS * cells                          # the band's width: its outermost row
    closed = np.sqrt(R ** 2 + s ** 4 / (4 * R ** 2)) - R
    # third order or better (a sphere's symmetry gives the fourth); a first-order
    # conormal error (a band leaving the film at an angle) or a wrong κ would give 1 or 2
    assert np.all(order > 2.9), (err, order)
    np.testing.assert_allclose(err, closed, rtol=0.05)


def test_the_band_does_not_depend_on_the_films_resolution():
    coarse, fine = (_sphere_error(*_band(n, 0.1)) for n in (12, 36))
    assert abs(coarse - fine) < 0.05 * fine, (coarse, fine)


def test_the_band_is_oriented_like_the_film_and_closes_round_its_corners():
    surf, band = _band(16, 0.1)
    F = band.surf.faces
    E = _directed_edges(F)
    # consistent orientation: no directed edge twice, and every undirected edge used at most
    # twice (once each way)
    assert len(np.unique(E, axis=0)) == len(E)
    und, count = np.unique(np.sort(E, axis=1), axis=0, return_counts=True)
    assert count.max() == 2
    # each of the film's boundary edges (all fixed on a cap) is a side of exactly one band
    # triangle, the film's own triangle being the other
    band_E = np.sort(_directed_edges(F[band.film_faces:]), axis=1)
    key = band_E[:, 0] * band.surf.n_vertices + band_E[:, 1]
    fb = np.sort(surf.boundary_edges, axis=1)
    hits = np.array([np.sum(key == a * band.surf.n_vertices + b) for a, b in fb])
    assert len(fb) == 4 * 16 and np.all(hits == 1)
    # the fans fill the four convex corners: the extended surface has one boundary loop,
    # outside the film's (every film vertex interior), and is a disc (χ = 1)
    loops = band.surf.boundary_loops
    assert len(loops) == 1
    assert not np.isin(loops[0], np.arange(surf.n_vertices)).any()
    V, Fn = band.surf.n_vertices, len(F)
    assert V - len(und) + Fn == 1
    # the outer loop runs round the square's corners at the band's width (the corners reached)
    P = band.surf.vertices[loops[0]]
    corner = np.array([HALF, HALF])
    reach = np.max(np.linalg.norm(P[:, :2] - corner, axis=1) * (np.all(P[:, :2] > HALF, axis=1)))
    assert reach > 0.8 * BAND_CELLS * 0.1


@pytest.fixture(scope="module")
def courtyard():
    path = ROOT / "examples" / "boundaries" / "courtyard-quarter.json"
    f = solve_film(read_boundary(path), height=8.0, edge_length=2.0)
    return path, surface_from_arrays(f.x, f.faces, units="m", source="courtyard")


def _free_planes(path: Path) -> list[tuple[np.ndarray, np.ndarray]]:
    """The planes (point, unit normal) the boundary file's free runs slide on, read from its JSON."""
    import json

    d = json.loads(path.read_text())
    planes = [(np.asarray(p["point"], float), np.asarray(p["normal"], float) / np.linalg.norm(p["normal"]))
              for p in d["planes"]]
    return [planes[fr["plane"]] for fr in d["curves"][0]["free"]]


def test_sliding_edges_are_the_courtyards_free_runs(courtyard):
    path, surf = courtyard
    loop = plan_loop(surf)
    P = surf.vertices[loop]
    slide, found = sliding_edges(P, curvature(surf).normals[loop])
    Q = np.roll(P, -1, axis=0)
    free = np.zeros(len(P), bool)
    planes = _free_planes(path)
    for a, n in planes:                 # an edge slides when both its ends lie on a free plane
        free |= (np.abs((P - a) @ n) < 1e-9 * surf.span) & (np.abs((Q - a) @ n) < 1e-9 * surf.span)
    assert len(planes) == 2 and free.sum() > 10 and (~free).sum() > 10
    np.testing.assert_array_equal(slide, free)
    # the two free planes are x = 0 and y = 0, and both are used
    normals = sorted(tuple(np.abs(n).round(12)) for _, n in planes)
    assert normals == [(0.0, 1.0, 0.0), (1.0, 0.0, 0.0)]
    # and the planes found from the film are those planes (normal and offset)
    assert len(found) == 2
    for a, off in found:
        n_file = min(planes, key=lambda p: 1 - abs(p[1] @ a))[1]
        assert abs(abs(a @ n_file) - 1) < 1e-9 and abs(off) < 1e-9 * surf.span
    mid = 0.5 * (P + Q)[slide]
    assert np.any(np.abs(mid[:, 0]) < 1e-9) and np.any(np.abs(mid[:, 1]) < 1e-9)


def test_a_square_windows_edges_are_all_fixed():
    from scmc.film.wires import boundary_from_json_dict

    b = boundary_from_json_dict({"format": "scmc-boundary", "version": 1, "units": "m",
                                 "curves": [[[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]]})
    f = solve_film(b, volume=1.0, edge_length=0.1)
    surf = surface_from_arrays(f.x, f.faces, units="m", source="square")
    loop = plan_loop(surf)
    assert not sliding_edges(surf.vertices[loop], curvature(surf).normals[loop])[0].any()
