"""benchmarks/court_table.py: a half model's parts mirrored into the whole court, counted and
typed, on hand-made prisms whose congruences are known by construction."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("court_table", ROOT / "benchmarks" / "court_table.py")
court = importlib.util.module_from_spec(_spec)
sys.modules["court_table"] = court
_spec.loader.exec_module(court)

TOL = 1e-4          # 0.1 mm in metres


def rotation(axis, angle: float) -> np.ndarray:
    """Rodrigues' rotation matrix."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def glass(quad_xy, rot: np.ndarray, shift) -> np.ndarray:
    """A 12 mm glass prism over a plane quad, turned by ``rot`` and moved to ``shift``."""
    base = np.column_stack([np.asarray(quad_xy, float), np.zeros(4)])
    corners = np.concatenate([base, base + [0, 0, 0.012]])
    return corners @ rot.T + shift


# a quad with no mirror symmetry (a kite would have one), and an isosceles trapezoid
SCALENE = [[0, 0], [1.3, 0.1], [1.1, 0.9], [0.2, 1.2]]
OTHER = [[0, 0], [1.0, 0.0], [1.2, 1.1], [-0.1, 0.8]]
TRAPEZOID = [[0, 0], [1.4, 0], [1.1, 0.9], [0.3, 0.9]]


def half_model() -> list[np.ndarray]:
    """Four panels on the x > 0 side of x = 0: the scalene quad twice (moved rigidly), another
    scalene quad, the symmetric trapezoid."""
    r1, r2 = rotation([1, 2, 3], 0.7), rotation([0, 1, 1], -1.1)
    return [glass(SCALENE, r1, [5, 1, 2]), glass(SCALENE, r2, [9, -3, 1]),
            glass(OTHER, rotation([2, -1, 1], 0.4), [4, 6, 0]),
            glass(TRAPEZOID, rotation([1, 0, 0], 0.3), [7, 2, 3])]


X0 = court.mirrors([[0, 0, 0]], [[-2, 0, 0]])


def test_mirror_images_of_coated_glass_are_their_own_types_unless_symmetric() -> None:
    parts = half_model()
    on = np.zeros((4, 1), dtype=bool)
    half = court.part_types("panel", parts, TOL, sided=True)
    full = court.court_types("panel", parts, on, X0, TOL, sided=True)
    assert half.n_types == 3                  # the two scalene copies are one type
    # each scalene type and its mirror image are two types, the trapezoid's image is itself
    assert full.n_parts == 8 and full.n_types == 5
    assert full.n_mirror_classes == 3
    counts = sorted(full.counts.tolist())
    assert counts == [1, 1, 2, 2, 2]


def test_parts_on_the_plane_appear_once_and_others_twice() -> None:
    # a beam's two nodes on x = 0 (within 0.1 mm), a beam beside it with one node off
    on_nodes = [np.array([[0.0, 0, 0], [5e-5, 1, 0.2]]), np.array([[0.0, 0, 0], [0.3, 1, 0]])]
    on = court.on_planes(on_nodes, X0, TOL)
    assert on[:, 0].tolist() == [True, False]
    assert court.multiplicity(on).tolist() == [1, 2]
    beam = np.array([[-0.03, 0, 0], [-0.03, 1, 0], [0.03, 1, 0], [0.03, 0, 0]], float)
    prism = np.concatenate([beam, beam - [0, 0, 0.18]])
    images, source = court.orbit([prism, prism + [1, 0, 0]], on, X0)
    assert source.tolist() == [0, 1, 1]
    assert np.allclose(images[2][:, 0], -(prism[:, 0] + 1))


def test_two_perpendicular_planes_give_four_copies_and_a_half_turn() -> None:
    m = court.mirrors([[0, 0, 0], [0, 0, 0]], [[1, 0, 0], [0, 1, 0]])
    on = np.array([[False, False], [True, False], [True, True]])
    assert m.copies == 4 and court.multiplicity(on).tolist() == [4, 2, 1]
    p = half_model()[0]
    images, _ = court.orbit([p], on[:1], m)
    # the product of the two reflections is the half turn about z: a proper motion
    assert np.allclose(images[3], p @ np.diag([-1.0, -1.0, 1.0]))
    full = court.court_types("panel", [p], on[:1], m, TOL, sided=True)
    assert full.n_types == 2 and sorted(full.counts.tolist()) == [2, 2]


def test_a_panel_across_the_plane_is_found() -> None:
    pts = [np.array([[0.5, 0, 0], [-0.2, 1, 0], [0.3, 1, 0]]), np.array([[0.5, 0, 0], [5e-5, 1, 0]])]
    assert court.across_planes(pts, X0, TOL).tolist() == [True, False]


def test_oblique_planes_are_refused_in_one_line() -> None:
    with pytest.raises(ValueError, match="mutually perpendicular"):
        court.mirrors([[0, 0, 0], [0, 0, 0]], [[1, 0, 0], [1, 1, 0]])


def test_the_boundaries_mirror_planes() -> None:
    half = court.boundary_mirrors(ROOT / "examples" / "boundaries" / "great-court.json")
    quarter = court.boundary_mirrors(ROOT / "examples" / "boundaries" / "courtyard-quarter.json")
    assert half.copies == 2 and np.allclose(np.abs(half.normal), [[1, 0, 0]])
    assert quarter.copies == 4


def test_welding_the_copies_counts_a_seam_path_once() -> None:
    # a path of 5 nodes along x = 0 (within 1 mm of it) and one node off it, joined by 5 edges
    pts = np.array([[0.001 * (i % 2), float(i), 0.0] for i in range(5)] + [[1.0, 2.0, 0.0]])
    edges = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [2, 5]])
    nodes, beams = court.welded_counts(pts, np.arange(6), edges, X0, 0.01)
    assert (nodes, beams) == (5 + 2, 4 + 2)
    on = court.on_planes([pts[[i]] for i in range(6)], X0, 0.001)
    assert court.multiplicity(on).sum() == nodes
