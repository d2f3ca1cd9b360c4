"""Films on hostile and large boundaries: validation in O(n log n), the edge length bounded
before meshing, the boundary file never overwritten, site coordinates as at the origin."""

from __future__ import annotations

import json
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from reliability_support import assert_one_line_error, run_cli
from scmc.film.wires import Boundary, BoundaryError, validate_boundary
from scmc.film.limits import estimated_triangles
from scmc.film.triangulation import initial_mesh
from scmc.film.solve import solve_film


def write_boundary(path: Path, *curves) -> Path:
    path.write_text(json.dumps({"format": "scmc-boundary", "version": 1, "units": "m",
                                "curves": [np.asarray(c, float).tolist() for c in curves]}))
    return path


def circle(n: int, r: float = 1.0, centre=(0.0, 0.0, 0.0)) -> np.ndarray:
    t = 2 * np.pi * np.arange(n) / n
    return np.column_stack([r * np.cos(t), r * np.sin(t), np.zeros(n)]) + np.asarray(centre)


def square(per_side: int, side: float = 2.0) -> np.ndarray:
    """A square with ``per_side`` points on each side: runs of collinear points, as CAD draws."""
    t = np.arange(per_side) / per_side * side
    z, s = np.zeros(per_side), np.full(per_side, side)
    return np.concatenate([np.column_stack([t, z, z]), np.column_stack([s, t, z]),
                           np.column_stack([side - t, s, z]), np.column_stack([z, side - t, z])])


WINDOW = square(1)


# --- valid input accepted --------------------------------------------------------------------

@pytest.mark.parametrize("per_side", [2, 8, 64])
def test_collinear_points_are_a_simple_curve(per_side):
    validate_boundary(Boundary([square(per_side)]))


def test_a_saddle_straight_in_plan_is_accepted():
    pts = square(8)
    pts[:, 2] = 0.3 * np.sin(np.pi * pts[:, 0]) * np.sin(np.pi * pts[:, 1] / 2 + np.pi / 4)
    validate_boundary(Boundary([pts]))


@pytest.mark.parametrize("r", [1e-3, 1.0, 10.0, 1e4])
def test_fine_circles_are_accepted_at_every_scale(r):
    validate_boundary(Boundary([circle(600, r)]))


@pytest.mark.parametrize("curve, pair", [
    (np.array([[0, 0, 0], [1, 1, 0], [1, 0, 0], [0, 1, 0.0]]), (0, 2)),       # bow tie
    (np.array([[0, 0, 0], [2, 0, 0], [1, 0, 0], [1, 1, 0.0]]), (0, 1)),       # folds back
    (np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [1, 0, 0], [0, 1, 0.0]]), (0, 2)),  # touches
])
def test_self_intersections_are_still_refused(curve, pair):
    with pytest.raises(BoundaryError, match=f"segments {pair[0]} and {pair[1]}"):
        validate_boundary(Boundary([curve]))


def test_touch_is_measured_against_the_size_not_the_units():
    """A point 1e-10 of the size from a segment touches it; 1e-8 does not: at any scale."""
    for scale in (1e-3, 1.0, 1e3):
        for gap, touches in ((1e-10, True), (1e-8, False)):
            c = np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [1, gap * 2.24, 0], [0, 1, 0.0]]) * scale
            if touches:
                with pytest.raises(BoundaryError, match="intersects itself"):
                    validate_boundary(Boundary([c]))
            else:
                validate_boundary(Boundary([c]))


# --- bounded work ----------------------------------------------------------------------------

def test_a_20k_point_wire_is_validated_in_seconds_and_megabytes():
    pts = circle(20_000)
    tracemalloc.start()
    start = time.perf_counter()
    validate_boundary(Boundary([pts]))
    seconds = time.perf_counter() - start
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert seconds < 5.0 and peak < 100e6, (seconds, peak)


def test_best_fit_plane_of_many_points_needs_no_square_matrix():
    from scmc.film.wires import best_fit_plane

    pts = circle(20_000, centre=(3.0, 4.0, 5.0))
    tracemalloc.start()
    c, frame = best_fit_plane(pts)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 50e6 and np.allclose(c, (3, 4, 5)) and abs(abs(frame[2, 2]) - 1) < 1e-12


@pytest.mark.parametrize("h", [0.05, 0.1, 0.2])
def test_triangle_estimate_is_within_a_third_of_the_mesh(h):
    """The count checked before meshing against the count of the mesh triangle makes."""
    b = Boundary([square(1)])
    made = len(initial_mesh(b, h).faces)
    assert 0.75 * made <= estimated_triangles(b, h) <= 1.5 * made


def test_tiny_edge_length_refused_before_meshing(tmp_path):
    path = write_boundary(tmp_path / "w.json", WINDOW)
    run = run_cli("inflate", str(path), "--volume", "1", "--edge-length", "1e-6",
                  "-o", str(tmp_path / "f.ply"), timeout=60)
    assert_one_line_error(run, 2, "--max-triangles", "--edge-length")
    assert run.seconds < 15


def test_the_triangle_limit_is_the_users(tmp_path):
    path = write_boundary(tmp_path / "w.json", WINDOW)
    base = ("inflate", str(path), "--volume", "1", "--edge-length", "0.05", "-o", str(tmp_path / "f.ply"), "-q")
    assert_one_line_error(run_cli(*base, "--max-triangles", "1000"), 2, "1,000")
    assert run_cli(*base, "--max-triangles", "10000").returncode == 0


def test_edge_length_larger_than_the_window_is_one_line(tmp_path):
    path = write_boundary(tmp_path / "w.json", WINDOW)
    run = run_cli("inflate", str(path), "--volume", "1", "--edge-length", "10", "-o", str(tmp_path / "f.ply"))
    assert_one_line_error(run, 2, "too coarse")
    assert not (tmp_path / "f.ply").exists()


def test_points_far_closer_than_the_edge_length_are_refused(tmp_path):
    pts = np.insert(WINDOW, 1, [1e-7, 0, 0], axis=0)
    path = write_boundary(tmp_path / "w.json", pts)
    run = run_cli("inflate", str(path), "--volume", "1", "-o", str(tmp_path / "f.ply"))
    assert_one_line_error(run, 2, "points 0 and 1", "slivers")


# --- inputs kept -----------------------------------------------------------------------------

@pytest.mark.parametrize("output", ["window.ply", "window.obj", "sub/../window.ply"])
def test_the_figures_never_replace_the_boundary(tmp_path, output):
    path = write_boundary(tmp_path / "window.json", WINDOW)
    (tmp_path / "sub").mkdir()
    before = path.read_bytes()
    run = run_cli("inflate", str(path), "--volume", "1", "-o", str(tmp_path / output))
    assert_one_line_error(run, 2, "boundary")
    assert path.read_bytes() == before and not (tmp_path / "window.ply").exists()


def test_a_linked_boundary_is_recognised(tmp_path):
    path = write_boundary(tmp_path / "real.json", WINDOW)
    (tmp_path / "film.json").symlink_to(path)
    before = path.read_bytes()
    run = run_cli("inflate", str(tmp_path / "film.json"), "--volume", "1", "-o", str(tmp_path / "film.ply"))
    assert_one_line_error(run, 2, "boundary")
    assert path.read_bytes() == before


# --- numbers -----------------------------------------------------------------------------------

@pytest.mark.parametrize("value", ["-inf", "-1e3", "-Infinity"])
def test_negative_numbers_in_every_spelling_are_values(tmp_path, value):
    path = write_boundary(tmp_path / "w.json", WINDOW)
    run = run_cli("inflate", str(path), "--volume", value, "-o", str(tmp_path / "f.ply"), "-q",
                  "--edge-length", "0.2")
    assert "expected one argument" not in run.stderr
    if "inf" in value.lower():
        assert_one_line_error(run, 2, "finite")
    else:
        assert run.returncode in (0, 1, 2) and "Traceback" not in run.stderr


@pytest.mark.parametrize("value, words", [(1e200, "coordinate 1e\\+200 exceeds 1e\\+30"),
                                          (np.nan, "is not finite"), (-np.inf, "is not finite")])
def test_boundary_coordinates_have_the_range_of_meshes(value, words):
    pts = WINDOW.copy()
    pts[2, 1] = value
    with pytest.raises(BoundaryError, match=f"curve 0 point 2:? {words}"):
        validate_boundary(Boundary([pts]))


def test_a_boundary_below_the_range_is_refused():
    with pytest.raises(BoundaryError, match="below 1e-30"):
        validate_boundary(Boundary([WINDOW * 1e-32]))


# --- site coordinates --------------------------------------------------------------------------

@pytest.mark.parametrize("offset", [(5e6, 0.0, 0.0), (450e3, 5400e3, 120.0)])
def test_a_film_in_site_coordinates_is_the_film_at_the_origin(offset):
    """The same boundary solved at the origin and far from it: the same mesh, moved."""
    offset = np.asarray(offset)
    near = solve_film(Boundary([WINDOW]), volume=1.0, edge_length=0.2)
    far = solve_film(Boundary([WINDOW + offset]), volume=1.0, edge_length=0.2)
    assert far.residual <= 1e-10 and len(far.faces) == len(near.faces)
    assert far.mean_curvature == pytest.approx(near.mean_curvature, rel=1e-8)
    resolution = 4 * np.finfo(float).eps * np.abs(offset).max()
    assert np.abs(far.x - offset - near.x).max() <= 1e-8 + 10 * resolution


def test_the_help_states_the_library_limit():
    from scmc.film.limits import DEFAULT_MAX_TRIANGLES

    run = run_cli("inflate", "--help")
    assert f"default {DEFAULT_MAX_TRIANGLES:,})" in " ".join(run.stdout.split())
