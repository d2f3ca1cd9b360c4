"""The whole-film preview (scmc.net.figure) of a film hung on fixed wires.

Answers the figure does not produce: a 2 m square window (its wire the square |x|, |y| = 1 in
plan), closed-form cuts of segments by a square and a notched outline, point-in-polygon tests
by matplotlib's Path (not shapely, which the figure cuts with), and the lengths of the net's
lines, which cutting must not change.
"""

from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.collections import LineCollection
from matplotlib.path import Path

from scmc.clipping import clip_at_wires, wires_from_meta
from scmc.film.solve import solve_film
from scmc.film.wires import boundary_from_json_dict
from scmc.net import figure
from scmc.net.trisurface import surface_from_arrays
from scmc.routes import MeshSpec, generate

SQUARE = np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]])
# the figure widens an outline by 1e-9 of its size: lengths below agree to 1e-8


def _length(parts) -> float:
    return float(sum(np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p in parts))


def test_a_segment_is_cut_where_it_crosses_the_outline():
    seg = np.array([[[0.5, 0.5], [1.5, 0.5]], [[2.0, 2.0], [3.0, 2.0]]])
    inside, beyond = figure._split_at(seg, SQUARE)
    assert len(inside) == 1 and np.allclose(inside[0], [[0.5, 0.5], [1.0, 0.5]], atol=1e-8)
    assert _length(beyond) == pytest.approx(0.5 + 1.0, abs=1e-8)
    assert not any(np.allclose(p, seg[1]) for p in inside)


def test_a_line_along_a_side_counts_as_inside():
    # a net line on a sliding side, a rounding error either side of it
    seg = np.array([[[0.2, -1e-13], [0.8, 1e-13]], [[1 + 1e-13, 0.1], [1 - 1e-13, 0.9]]])
    inside, beyond = figure._split_at(seg, SQUARE)
    assert _length(inside) == pytest.approx(0.6 + 0.8, abs=1e-8) and _length(beyond) < 1e-8


def test_a_segment_across_a_notch_keeps_both_parts():
    U = np.array([[0.0, 0], [3, 0], [3, 2], [2, 2], [2, 1], [1, 1], [1, 2], [0, 2]])
    inside, beyond = figure._split_at(np.array([[[0.5, 1.5], [2.5, 1.5]]]), U)
    assert sorted(_length([p]) for p in inside) == pytest.approx([0.5, 0.5], abs=1e-8)
    assert _length(beyond) == pytest.approx(1.0, abs=1e-8)


def test_cutting_random_segments_keeps_their_length_and_sides():
    rng = np.random.default_rng(7)
    a = np.linspace(0, 2 * np.pi, 9, endpoint=False)
    star = np.column_stack([np.cos(a), np.sin(a)]) * np.where(np.arange(9) % 2, 0.5, 1.0)[:, None]
    seg = rng.uniform(-1.2, 1.2, (300, 2, 2))
    inside, beyond = figure._split_at(seg, star)
    assert _length(inside) + _length(beyond) == pytest.approx(_length(seg), rel=1e-9)
    path = Path(star)
    mid_in = np.array([0.5 * (p[0] + p[1]) for p in inside])
    mid_out = np.array([0.5 * (p[0] + p[1]) for p in beyond])
    assert path.contains_points(mid_in, radius=1e-9).all()
    assert not path.contains_points(mid_out, radius=-1e-9).any()


def test_no_outline_leaves_the_segments_whole():
    seg = np.zeros((3, 2, 2))
    inside, beyond = figure._split_at(seg, None)
    assert inside is seg and beyond == []


def _meta_mesh(units, before):
    fit = {"span": 2.0, "tolerance_over_span": 0.002, "steps": 5, "fitted": True,
           "wires": [{"name": "wire 0", "before_max": before, "after_max": 0.00138, "after_rms": 3e-4}]}
    return SimpleNamespace(units=units, meta={"net": {"uncovered_fraction": 0.0052, "wire_fit": fit}})


def test_the_wire_line_gives_before_after_goal_and_cover():
    text = figure._wire_line(_meta_mesh("m", 0.00124))
    assert "[mm]" in text and "wire 0: 1.24 → 1.38" in text and "(goal 4)" in text
    assert "covered 99.48 %" in text
    text = figure._wire_line(_meta_mesh("ft", None))     # no fit recorded: the gap after only
    assert "[ft]" in text and "wire 0: 0.00138" in text and "→ 0.00138" not in text


@pytest.fixture(scope="module")
def window():
    b = boundary_from_json_dict({"format": "scmc-boundary", "version": 1, "units": "m",
                                 "curves": [[[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]]})
    f = solve_film(b, volume=1.0, edge_length=0.08)
    return surface_from_arrays(f.x, f.faces, units="m", source="film")


@pytest.fixture(scope="module")
def hung(window):
    return generate(MeshSpec(window, edge_length=0.12))


# the left panel's plan is the film's best plane, a hair off the horizontal
TILT = 1e-5


def _plan_lines(ax):
    """(solid, pale) plan segments of the net's line collections."""
    solid, pale = [], []
    for c in ax.collections:
        if not isinstance(c, LineCollection):
            continue
        (pale if c.get_alpha() else solid).extend(c.get_segments())
    return solid, pale


def test_the_left_panel_colours_the_film_only_and_pales_the_net_past_the_wire(hung):
    wc, qm = hung.route.whole_chart, hung.route.grid.mesh
    assert wc.band is not None and wc.band.film_faces < wc.chart.surf.n_faces
    fig, ax = plt.subplots()
    figure._film_in_plan(ax, hung, wires_from_meta(hung.mesh.meta))
    assert len(ax.collections[0].get_paths()) == wc.band.film_faces
    (wire,) = ax.lines
    assert np.abs(np.abs(wire.get_xydata()).max(axis=1) - 1).max() < TILT   # on the square
    solid, pale = _plan_lines(ax)
    mid = lambda parts: np.array([0.5 * (p[0] + p[-1]) for p in parts])
    assert pale and (np.abs(mid(pale)).max(axis=1) > 1 - TILT).all()
    assert (np.abs(mid(solid)).max(axis=1) < 1 + TILT).all()
    P = hung.net.points[qm.edges] / hung.route.cmc.H_mean
    assert _length(solid) + _length(pale) == pytest.approx(_length(P[..., :2]), rel=1e-4)
    plt.close(fig)


def test_the_right_panel_draws_the_cut_panels_and_the_edge_beam(hung, tmp_path):
    mesh = hung.mesh
    clip = clip_at_wires(mesh.vertices, mesh.faces, mesh.edges, wires_from_meta(mesh.meta))
    fig = plt.figure()
    ax2 = fig.add_subplot(projection="3d")
    figure._scmc_by_distance(fig, ax2, hung, clip)
    assert len(ax2.collections[0].get_facecolor()) == len(clip.panels) < mesh.n_faces
    (beam,) = ax2.lines
    x, y, _ = beam.get_data_3d()
    assert np.abs(np.maximum(np.abs(x), np.abs(y)) - 1).max() < 1e-6        # along the wire
    covered = 1 - mesh.meta["net"]["uncovered_fraction"]
    assert f"covered {100 * covered:.2f} %" in ax2.get_title()
    plt.close(fig)
    figure.write_mesh_net_preview(hung, tmp_path / "hung.png")
    assert (tmp_path / "hung.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_without_wires_the_figure_is_the_raw_net_and_quads(window, tmp_path):
    free = generate(MeshSpec(window, edge_length=0.12, reach_wires=False))
    assert "wires" not in free.mesh.meta
    fig = plt.figure()
    ax, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2, projection="3d")
    figure._film_in_plan(ax, free, None)
    figure._scmc_by_distance(fig, ax2, free, None)
    assert len(ax.collections[0].get_paths()) == free.route.whole_chart.chart.surf.n_faces
    assert not ax.lines and not _plan_lines(ax)[1]
    assert len(ax2.collections[0].get_facecolor()) == free.mesh.n_faces and not ax2.lines
    assert "wires" not in ax2.get_title()
    plt.close(fig)
    figure.write_mesh_net_preview(free, tmp_path / "free.png")
    assert (tmp_path / "free.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
