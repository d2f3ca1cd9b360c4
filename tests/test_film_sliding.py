"""Free edges sliding on planes: the edge stays in its plane, and the film meets the plane at a
right angle in the discrete sense — reflected in the plane it continues as one discrete CMC
(the force balance holds at the seam) — and it is the exact half / quarter of the whole film."""

from __future__ import annotations

import numpy as np
import pytest

from scmc.film import energy
from scmc.film.wires import boundary_from_json_dict
from scmc.film.triangulation import LINE, PLANE, vertex_normals
from scmc.film.solve import solve_film

H_CAP = 0.5
R_CAP = 1.25
V_CAP = np.pi * H_CAP * (3 + H_CAP ** 2) / 6


def half_circle(n: int):
    t = np.pi * np.arange(n + 1) / n
    arc = np.column_stack([np.cos(t), np.sin(t), np.zeros(n + 1)]).tolist()
    return boundary_from_json_dict({
        "format": "scmc-boundary", "version": 1,
        "planes": [{"point": [0, 0, 0], "normal": [0, -1, 0]}],
        "curves": [{"points": arc, "free": [{"from": n, "to": 0, "plane": 0}]}]})


def quarter_window():
    return boundary_from_json_dict({
        "format": "scmc-boundary", "version": 1,
        "planes": [{"point": [0, 0, 0], "normal": [-1, 0, 0]},
                   {"point": [0, 0, 0], "normal": [0, -1, 0]}],
        "curves": [{"points": [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]],
                    "free": [{"from": 3, "to": 0, "plane": 0}, {"from": 0, "to": 1, "plane": 1}]}]})


def reflect(x, faces, normal):
    """The film and its mirror image in the plane through 0 with ``normal``, seam welded."""
    m = np.eye(3) - 2 * np.outer(normal, normal)
    on = np.abs(x @ normal) <= 1e-12
    index = np.arange(len(x))
    new = np.nonzero(~on)[0]
    index[new] = len(x) + np.arange(len(new))
    xx = np.vstack([x, x[new] @ m.T])
    ff = np.vstack([faces, index[faces][:, ::-1]])
    return xx, ff, on


def seam_residual(x, faces, fixed, lam):
    """Force balance of a film over the plane z = 0 (reference point on it, no caps needed):
    ||n . (grad A - lam grad V)|| over the movable vertices / ||grad A||."""
    ga = energy.area_gradient(x, faces)
    gv = energy.volume_gradient(x, faces, np.zeros(3))
    n = vertex_normals(x, faces)
    r = np.einsum("ij,ij->i", ga - lam * gv, n)[~fixed]
    return np.linalg.norm(r) / np.linalg.norm(ga)


@pytest.fixture(scope="module")
def half_cap():
    return solve_film(half_circle(126), volume=V_CAP / 2, edge_length=0.025)


def test_half_cap_is_half_the_spherical_cap(half_cap):
    res = half_cap
    assert res.residual <= 1e-10 and res.newton_iterations <= 10
    assert abs(res.mean_curvature - 1 / R_CAP) <= 1e-3
    d = np.abs(np.linalg.norm(res.x - [0, 0, H_CAP - R_CAP], axis=1) - R_CAP)
    assert d.max() <= 1e-3 * R_CAP
    assert res.min_angle_deg >= 20.0


def test_free_edge_stays_in_its_plane_and_meets_it_at_right_angles(half_cap):
    res = half_cap
    sliding = res.mesh.kind == PLANE
    assert sliding.sum() > 40
    assert np.abs(res.x[sliding, 1]).max() <= 1e-12
    # the reflected film is one discrete CMC: the force balance holds on the seam too
    xx, ff, on = reflect(res.x, res.faces, np.array([0.0, 1.0, 0.0]))
    fixed = np.abs(np.hypot(xx[:, 0], xx[:, 1]) - 1) <= 1e-12
    fixed &= np.abs(xx[:, 2]) <= 1e-12
    assert seam_residual(xx, ff, fixed, res.pressure) <= 1e-9
    assert abs(energy.volume(xx, ff, np.zeros(3)) - 2 * res.volume) <= 1e-12
    # and the seam's discrete normals lie in the plane (the film meets it at 90 degrees)
    n = vertex_normals(xx, ff)[:len(res.x)][on & ~fixed[:len(res.x)]]
    assert np.abs(n[:, 1]).max() <= 1e-9


def test_quarter_window_with_a_corner_sliding_on_the_line_of_two_planes():
    quarter = solve_film(quarter_window(), volume=0.25, edge_length=0.05)
    assert quarter.residual <= 1e-10
    corner = np.nonzero(quarter.mesh.kind == LINE)[0]
    assert len(corner) == 1 and np.abs(quarter.x[corner[0], :2]).max() <= 1e-12
    assert quarter.x[corner[0], 2] > 0.3          # it rose along the z axis
    xx, ff, _ = reflect(quarter.x, quarter.faces, np.array([1.0, 0.0, 0.0]))
    xx, ff, _ = reflect(xx, ff, np.array([0.0, 1.0, 0.0]))
    wire = ((np.abs(np.abs(xx[:, 0]) - 1) <= 1e-12) | (np.abs(np.abs(xx[:, 1]) - 1) <= 1e-12))
    assert seam_residual(xx, ff, wire, quarter.pressure) <= 1e-9
    assert abs(energy.volume(xx, ff, np.zeros(3)) - 1.0) <= 1e-12
    # the whole window solved directly has the same H up to the discretisation
    sq = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]]
    whole = solve_film(boundary_from_json_dict({"format": "scmc-boundary", "version": 1,
                                                "curves": [sq]}), volume=1.0, edge_length=0.05)
    assert abs(whole.mean_curvature - quarter.mean_curvature) <= 1e-3 * whole.mean_curvature


def test_free_run_off_its_plane_is_refused():
    from scmc.film.wires import BoundaryError
    with pytest.raises(BoundaryError, match="off plane 0"):
        boundary_from_json_dict({
            "format": "scmc-boundary", "version": 1,
            "planes": [{"point": [0, 0, 0], "normal": [0, 1, 0]}],
            "curves": [{"points": [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]],
                        "free": [{"from": 1, "to": 2, "plane": 0}]}]})


def test_courtyard_and_its_quarter_on_the_symmetry_planes():
    """The courtyard (rectangle 73 x 97 m around a drum of radius 22 m) at an apex height of
    8 m is a valid mesh, and its quarter with edges sliding on the symmetry planes is the same
    film: the same H, a quarter of the volume."""
    import json
    from pathlib import Path

    from scmc.film.triangulation import corner_angles

    here = Path(__file__).resolve().parents[1] / "examples" / "boundaries"
    whole = solve_film(boundary_from_json_dict(json.loads((here / "courtyard.json").read_text())),
                       height=8.0, edge_length=2.5)
    quarter = solve_film(boundary_from_json_dict(
        json.loads((here / "courtyard-quarter.json").read_text())), height=8.0, edge_length=2.5)
    for res in (whole, quarter):
        assert res.residual <= 1e-10 and res.newton_iterations <= 10
        assert abs(res.apex_height - 8.0) <= 1e-9
        assert res.min_angle_deg >= 20.0
        m = energy.face_normals(res.x, res.faces)
        assert (m[:, 2] > 0).all()                     # no flipped triangle
        assert corner_angles(res.x, res.faces).max() < np.radians(120)
    assert abs(quarter.mean_curvature - whole.mean_curvature) <= 2e-3 * whole.mean_curvature
    assert abs(4 * quarter.volume - whole.volume) <= 2e-3 * whole.volume
