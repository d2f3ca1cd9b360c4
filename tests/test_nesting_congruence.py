"""Congruent panels: outlines equal up to a rotation and a translation are one shape for the
solver (one item with a demand); mirror images and near misses are not; the layouts stay
valid for every panel's own outline."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

from fabrication.nesting import NestingOptions, Sheet, layout_problems, make_part, nest_panels
from fabrication.nesting.congruence import CONGRUENCE_TOL, congruent_classes, rigid_match
from scmc.routes import NoidSpec, Options, generate

QUAD = np.array([[0.0, 0.0], [900.0, 40.0], [830.0, 610.0], [60.0, 700.0]])  # no symmetry


def moved(pts: np.ndarray, degrees: float, shift=(1234.5, -678.9), start: int = 0):
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    out = pts @ np.array([[c, -s], [s, c]]).T + np.asarray(shift)
    return np.roll(out, -start, axis=0)  # another first vertex


def mirrored(pts: np.ndarray) -> np.ndarray:
    return (pts * [1.0, -1.0])[::-1]  # reflected, then counter-clockwise again


@pytest.mark.parametrize("degrees", [0.0, 37.0, 120.0, -150.0])
def test_rotated_copy_matches_with_its_angle(degrees):
    theta = rigid_match(QUAD, moved(QUAD, degrees, start=1))
    assert theta is not None and math.isclose(theta, degrees, abs_tol=1e-9)


def test_mirror_image_and_near_miss_do_not_match():
    assert rigid_match(QUAD, mirrored(QUAD)) is None
    bent = QUAD.copy()
    bent[2] += [0.0, 3 * CONGRUENCE_TOL]
    assert rigid_match(QUAD, bent) is None
    nudged = QUAD.copy()
    nudged[2] += [0.0, 0.3 * CONGRUENCE_TOL]
    assert rigid_match(QUAD, moved(nudged, 50.0)) == pytest.approx(50.0, abs=1e-3)


def test_restricted_rotations_match_only_allowed_turns():
    assert rigid_match(QUAD, moved(QUAD, 90.0), "90") == pytest.approx(90.0)
    assert rigid_match(QUAD, moved(QUAD, 30.0), "90") is None
    assert rigid_match(QUAD, moved(QUAD, 90.0), "none") is None
    assert rigid_match(QUAD, moved(QUAD, 0.0), "none") == 0.0


def test_mirror_symmetric_outline_matches_its_mirror_image():
    kite = np.array([[0.0, 0.0], [400.0, -300.0], [1000.0, 0.0], [400.0, 300.0]])
    assert rigid_match(kite, mirrored(kite)) is not None


def test_dome_panels_come_in_threes():
    """The trinoid dome has 3-fold rotational symmetry and no panel on an axis: 384 panels,
    128 shapes of three."""
    from fabrication.panels import panel_outlines

    mesh = generate(NoidSpec(half=True), Options(scale=8.0)).mesh
    dome = [make_part(p.name, p.outline_mm) for p in panel_outlines(mesh, joint=0.02)]
    classes = congruent_classes(dome)
    assert Counter(Counter(rep for rep, _ in classes.values()).values()) == {3: 128}


def test_layout_of_congruent_panels_is_valid_for_each_outline():
    """Twelve panels, three shapes (one of them mirrored) each in four poses: every panel lies
    on the sheet as itself, no overlap, spacing kept."""
    kite = np.array([[0.0, 0.0], [500.0, -350.0], [1100.0, 0.0], [500.0, 350.0]])
    shapes = [QUAD, mirrored(QUAD), kite]
    parts = [make_part(f"P{k}{j}", moved(s, 73.0 * j + 11 * k, (900.0 * j, 500.0 * k), j % 4))
             for k, s in enumerate(shapes) for j in range(4)]
    classes = congruent_classes(parts)
    assert len(set(rep for rep, _ in classes.values())) == 3
    res = nest_panels(parts, Sheet(4000.0, 3000.0, 20.0),
                      NestingOptions(evaluations=2000, time_limit=120.0))
    assert layout_problems(res) == [] and res.reproducible
    for p in res.placements:  # a rigid motion of the panel's own outline, no flip
        assert np.linalg.det(p.matrix) > 0
        placed = res.placed_outline(p)
        assert np.allclose(np.linalg.norm(np.diff(placed, axis=0), axis=1),
                           np.linalg.norm(np.diff(res.parts[p.part].outline, axis=0), axis=1))
