"""Beam, connector and panel prisms: torsion-free planes, heights, clearances, glass setback."""

from __future__ import annotations

import numpy as np
import pytest

from fabrication.export import ExportOptions
from fabrication.gridshell import build_gridshell
from fabrication.geometry import incident, polygon_area_vector
from scmc.routes import Options, UnduloidSpec, generate

H, W = 0.12, 0.06


@pytest.fixture(scope="module", params=["plus", "minus"])
def case(request):

    mesh = generate(UnduloidSpec(0.3, (12, 8), 0.1), Options(scale=10, sheet=request.param)).mesh
    return mesh, build_gridshell(mesh, ExportOptions(beam_height=H, beam_width=W).resolved("m"))


def mid_plane(beams, e):
    """Point and unit normal of the plane halfway through beam e's thickness."""
    n = beams.offset[e] / np.linalg.norm(beams.offset[e])
    return beams.base[e, 0] + 0.5 * beams.offset[e], n


def test_node_axes_lie_in_beam_mid_planes(case):
    """Torsion-free: both node axes M_v → M_v − hG_v of every beam lie in its mid-plane."""
    mesh, shell = case
    for e, (v, w) in enumerate(mesh.edges):
        p, n = mid_plane(shell.beams, e)
        for x in (v, w):
            for q in (mesh.vertices[x], mesh.vertices[x] - H * mesh.gauss[x]):
                assert abs((q - p) @ n) < 1e-9 * H


def test_beam_heights_and_width(case):
    mesh, shell = case
    b = shell.beams
    h_f = np.where(mesh.family == 1, H, mesh.t * H)
    assert np.allclose(b.section_height, h_f, rtol=1e-9, atol=0)
    assert np.allclose(np.linalg.norm(b.offset, axis=1), W, rtol=1e-12)
    # top edge of every beam is on the M edge line, bottom on the M − hG edge line
    a, c = mesh.edges.T
    u = mesh.vertices[c] - mesh.vertices[a]
    u /= np.linalg.norm(u, axis=1)[:, None]
    top = b.base[:, 0] + 0.5 * b.offset - mesh.vertices[a]
    assert np.abs(np.linalg.norm(np.cross(top, u), axis=1)).max() < 1e-9 * H


def test_beams_stop_at_clearance_from_axes(case):
    """Every beam corner is at least the clearance away from both node axes of its edge."""
    mesh, shell = case
    c = shell.sizes.clearance
    corners = np.concatenate([shell.beams.base, shell.beams.base + shell.beams.offset[:, None]], axis=1)
    for e, (v, w) in enumerate(mesh.edges):
        for x in (v, w):
            g = mesh.gauss[x] / np.linalg.norm(mesh.gauss[x])
            r = corners[e] - mesh.vertices[x]
            dist = np.linalg.norm(r - (r @ g)[:, None] * g, axis=1)
            assert dist.min() >= c * (1 - 1e-9)


def test_fins_in_beam_planes_and_short_of_beams(case):
    """Each connector has one fin per beam, centred on that beam's plane, ending before it."""
    mesh, shell = case
    vert, edge, _ = incident(mesh)
    s = shell.sizes
    for v in range(0, mesh.n_vertices, 5):
        base = shell.nodes.base[v]
        g = mesh.gauss[v] / np.linalg.norm(mesh.gauss[v])
        r = base - mesh.vertices[v]
        radius = np.linalg.norm(r - (r @ g)[:, None] * g, axis=1)
        assert radius.max() < s.clearance  # nothing of the node reaches a beam end
        tips = base[np.isclose(radius, np.hypot(s.clearance - s.fin_gap, s.fin_thickness / 2))]
        assert len(tips) == 2 * shell.nodes.valence[v]
        for e in edge[vert == v]:
            p, n = mid_plane(shell.beams, e)
            d = (tips - p) @ n
            pair = tips[np.abs(np.abs(d) - s.fin_thickness / 2) < 1e-9]
            # the two tip corners of this beam's fin straddle its plane symmetrically
            near = pair[np.linalg.norm(pair - shell.beams.base[e].mean(0), axis=1).argsort()[:2]]
            assert np.isclose(((near - p) @ n).sum(), 0, atol=1e-9)
        assert np.allclose(shell.nodes.offset[v], -H * mesh.gauss[v])


def assert_glass_clears_steel(mesh, shell, gap: float) -> None:
    """Per face: the glass underside is at least ``gap`` above every point of the steel solids
    of its edges and corners, measured along the face normal."""
    edge_of = {frozenset(map(int, e)): i for i, e in enumerate(mesh.edges)}
    beam_pts = np.concatenate([shell.beams.base, shell.beams.base + shell.beams.offset[:, None]], 1)
    for f, loop in enumerate(shell.planes.loops):
        n, origin = shell.planes.normal[f], mesh.vertices[loop[0]]
        edges = [edge_of[frozenset((int(a), int(b)))] for a, b in zip(loop, np.roll(loop, -1))]
        steel = [beam_pts[edges].reshape(-1, 3)]
        steel += [np.concatenate([shell.nodes.base[v], shell.nodes.base[v] + shell.nodes.offset[v]])
                  for v in loop]
        top = max(float(((pts - origin) @ n).max()) for pts in steel)
        underside = float(((shell.glass_base[f] - origin) @ n).min())
        assert underside - top >= gap - 1e-9, (f, underside, top)


def test_glass_above_all_steel_and_set_back(case):
    mesh, shell = case
    n = shell.planes.normal
    for f, loop in enumerate(shell.planes.loops):
        assert np.allclose(shell.glass_offset[f] @ n[f], 0.012)
        lift = (shell.glass_base[f] - mesh.vertices[loop[0]]) @ n[f]
        assert np.allclose(lift, shell.glass_setback, atol=1e-9)
    assert_glass_clears_steel(mesh, shell, gap=0.005)
    area = np.linalg.norm(polygon_area_vector(shell.panel_polys), axis=1)
    face_area = np.linalg.norm(polygon_area_vector(mesh.vertices[shell.planes.loops]), axis=1)
    k = (shell.planes.inradius - 0.01) / shell.planes.inradius
    assert np.allclose(area, k ** 2 * face_area, rtol=1e-9)


def test_a_crossed_face_is_refused_by_its_panel_name():
    """A fold face that comes out crossed (corners turning both ways) has no glass panel: the
    panels refuse it by name rather than cut a bow tie."""
    from dataclasses import replace

    from fabrication.panels import panel_outlines
    from scmc.errors import SCMCError

    mesh = generate(UnduloidSpec(0.3, (6, 4), 0.1), Options(scale=10)).mesh
    assert len(panel_outlines(mesh)) == mesh.n_faces            # every face convex as solved
    faces = mesh.faces.copy()
    faces[5] = faces[5][[0, 2, 1, 3]]                            # the same four corners, crossed
    with pytest.raises(SCMCError, match=r"panel P5 is not convex"):
        panel_outlines(replace(mesh, faces=faces))
