"""DXF boundaries read as CAD draws them: bulges as arcs, the extrusion direction (OCS),
CIRCLE holes, blocks placed by INSERT, polyface meshes refused, broken files in one line.

The expected points are computed here from the DXF reference's own definitions (the bulge is
tan(angle/4); the arbitrary axis algorithm maps object coordinates to the world), not by ezdxf.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from reliability_support import assert_one_line_error, run_cli
from scmc.film.wires import BoundaryError
from scmc.film import read_boundary as read_boundary_dxf


def new_doc():
    import ezdxf

    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = 6
    return doc, doc.modelspace()


def arbitrary_axes(extrusion) -> np.ndarray:
    """Rows Ax, Ay, Az of the DXF arbitrary axis algorithm (DXF reference, 'OCS')."""
    az = np.asarray(extrusion, float) / np.linalg.norm(extrusion)
    world = np.array([0, 1.0, 0]) if abs(az[0]) < 1 / 64 and abs(az[1]) < 1 / 64 else np.array([0, 0, 1.0])
    ax = np.cross(world, az)
    ax /= np.linalg.norm(ax)
    return np.array([ax, np.cross(az, ax), az])


def test_bulges_are_arcs_flattened_to_the_edge_length(tmp_path):
    """Two bulges of 1 (half circles) on a diameter of 2: the unit circle."""
    doc, msp = new_doc()
    msp.add_lwpolyline([(1, 0, 1), (-1, 0, 1)], format="xyb", close=True)
    doc.saveas(tmp_path / "c.dxf")
    h = 0.05
    b = read_boundary_dxf(tmp_path / "c.dxf", edge_length=h)
    (pts,) = b.curves
    r = np.linalg.norm(pts[:, :2], axis=1)
    assert np.abs(r - 1).max() <= 1e-9
    pieces = np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1)
    assert pieces.max() <= h * (1 + 1e-9)
    assert len(pts) >= 2 * math.pi / h


def test_a_bulge_of_a_quarter_turn_follows_its_arc(tmp_path):
    """Bulge tan(pi/8) (tan of a quarter of the angle): a 90 deg counter-clockwise arc from (0,0) to (1,0), so below the
    chord, centre (0.5, 0.5), radius sqrt(1/2)."""
    doc, msp = new_doc()
    msp.add_lwpolyline([(0, 0, math.tan(math.pi / 8)), (1, 0, 0), (0.5, -2, 0)], format="xyb", close=True)
    doc.saveas(tmp_path / "a.dxf")
    (pts,) = read_boundary_dxf(tmp_path / "a.dxf", edge_length=0.02).curves
    arc = pts[(pts[:, 1] < -1e-12) & (pts[:, 1] > -0.3)]    # the straight sides add no points
    assert len(arc) >= math.pi / 2 * math.sqrt(0.5) / 0.02 - 1
    assert np.abs(np.linalg.norm(arc[:, :2] - (0.5, 0.5), axis=1) - math.sqrt(0.5)).max() <= 1e-9


@pytest.mark.parametrize("extrusion", [(0, 0, -1), (1, 0, 0), (0.3, -0.4, 0.5)])
def test_the_extrusion_direction_places_the_curve(tmp_path, extrusion):
    ocs = [(1.0, 0.0), (2.0, 0.0), (2.0, 1.5), (1.0, 1.0)]
    doc, msp = new_doc()
    msp.add_lwpolyline(ocs, close=True, dxfattribs={"extrusion": extrusion, "elevation": 3.0})
    doc.saveas(tmp_path / "o.dxf")
    (pts,) = read_boundary_dxf(tmp_path / "o.dxf").curves
    axes = arbitrary_axes(extrusion)
    expected = np.array([[x, y, 3.0] for x, y in ocs]) @ axes
    assert np.abs(pts - expected).max() <= 1e-12


def test_circle_holes_and_blocks_are_curves(tmp_path):
    doc, msp = new_doc()
    msp.add_lwpolyline([(-2, -2), (2, -2), (2, 2), (-2, 2)], close=True)
    msp.add_circle((-1, 0, 0), 0.5)
    block = doc.blocks.new("HOLE")
    block.add_circle((0, 0), 0.4)
    msp.add_blockref("HOLE", (1, 0.5, 0), dxfattribs={"xscale": 0.5, "yscale": 0.5, "zscale": 0.5})
    doc.saveas(tmp_path / "h.dxf")
    b = read_boundary_dxf(tmp_path / "h.dxf")
    assert len(b.curves) == 3
    for pts, centre, radius in ((b.curves[1], (-1, 0), 0.5), (b.curves[2], (1, 0.5), 0.2)):
        assert np.abs(np.linalg.norm(pts[:, :2] - centre, axis=1) - radius).max() <= 1e-9
        assert np.abs(pts[:, 2]).max() == 0


def test_a_film_with_a_circle_hole_spans_around_it(tmp_path):
    doc, msp = new_doc()
    msp.add_lwpolyline([(-2, -2), (2, -2), (2, 2), (-2, 2)], close=True)
    msp.add_circle((0, 0, 0), 0.5)
    doc.saveas(tmp_path / "ring.dxf")
    run = run_cli("inflate", str(tmp_path / "ring.dxf"), "--volume", "2", "-o", str(tmp_path / "f.ply"),
                  "-q", "--no-preview")
    assert run.returncode == 0, run.stderr
    import trimesh

    film = trimesh.load(tmp_path / "f.ply", process=False)
    # flat area of the domain: the square less the hole, polygonised: within a percent
    flat = film.vertices[film.faces][:, :, :2]
    u, v = flat[:, 1] - flat[:, 0], flat[:, 2] - flat[:, 0]
    area = 0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]).sum()
    assert area == pytest.approx(16 - math.pi * 0.25, rel=1e-2)


def test_polyface_meshes_are_refused_by_name(tmp_path):
    doc, msp = new_doc()
    face = msp.add_polyface()
    face.append_face([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)])
    doc.saveas(tmp_path / "pf.dxf")
    with pytest.raises(BoundaryError, match="polyface mesh"):
        read_boundary_dxf(tmp_path / "pf.dxf")


def test_a_truncated_dxf_is_one_line(tmp_path):
    doc, msp = new_doc()
    msp.add_lwpolyline([(0, 0), (1, 0), (1, 1)], close=True)
    doc.saveas(tmp_path / "full.dxf")
    text = (tmp_path / "full.dxf").read_bytes()
    for cut in (97, 1000, len(text) // 3, len(text) // 2, len(text) - 20):   # 97: inside the header
        (tmp_path / "cut.dxf").write_bytes(text[:cut])
        run = run_cli("inflate", str(tmp_path / "cut.dxf"), "--volume", "1", "-o", str(tmp_path / "f.ply"))
        assert_one_line_error(run, 2, "cut.dxf")


@pytest.mark.parametrize("value, words", [("1e200", "exceeds 1e+30"), ("1e300", "exceeds 1e+30"),
                                          ("nan", "not finite")])
def test_absurd_dxf_coordinates_are_named(tmp_path, value, words):
    doc, msp = new_doc()
    msp.add_lwpolyline([(0, 0), (1, 0), (1, 1), (0, 1)], close=True)
    doc.saveas(tmp_path / "ok.dxf")
    text = (tmp_path / "ok.dxf").read_text()
    # the second vertex's x (group code 10 of the LWPOLYLINE) replaced in the file itself
    head, sep, tail = text.partition("AcDbPolyline")
    marker = "\n 10\n1.0\n"
    assert marker in tail
    (tmp_path / "bad.dxf").write_text(head + sep + tail.replace(marker, f"\n 10\n{value}\n", 1))
    run = run_cli("inflate", str(tmp_path / "bad.dxf"), "--volume", "1", "-o", str(tmp_path / "f.ply"))
    assert_one_line_error(run, 2, words)


def test_an_open_polyline_is_refused(tmp_path):
    doc, msp = new_doc()
    msp.add_lwpolyline([(0, 0), (1, 0), (1, 1)])
    doc.saveas(tmp_path / "open.dxf")
    with pytest.raises(BoundaryError, match="is open"):
        read_boundary_dxf(tmp_path / "open.dxf")


def test_arcs_too_fine_for_the_budget_are_refused_before_flattening(tmp_path):
    doc, msp = new_doc()
    msp.add_circle((0, 0, 0), 1.0)
    doc.saveas(tmp_path / "c.dxf")
    with pytest.raises(BoundaryError, match="--edge-length"):
        read_boundary_dxf(tmp_path / "c.dxf", edge_length=1e-9)


def test_a_small_fillet_is_one_chord_not_slivers(tmp_path):
    """A 2 m square with one corner rounded to r = 0.2 mm (a quarter turn, bulge tan(pi/8)):
    at the film's edge length of 7 cm the arc is one chord, and the film is made."""
    r, k = 2e-4, math.tan(math.pi / 8)
    doc, msp = new_doc()
    msp.add_lwpolyline([(0, 0, 0), (2, 0, 0), (2, 2 - r, k), (2 - r, 2, 0), (0, 2, 0)], format="xyb", close=True)
    doc.saveas(tmp_path / "f.dxf")
    (pts,) = read_boundary_dxf(tmp_path / "f.dxf").curves
    assert len(pts) == 5
    run = run_cli("inflate", str(tmp_path / "f.dxf"), "--volume", "1", "-o", str(tmp_path / "f.ply"), "-q",
                  "--no-preview")
    assert run.returncode == 0, run.stderr
