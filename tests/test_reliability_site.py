"""Models in site coordinates: the demo dome moved 450 km east and 5,400 km north (a UTM-like
grid) and 120 m up passes ``check`` and exports to the same files apart from coordinates."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from reliability_support import ROOT, assert_contract, run_cli
from fabrication.site import site_origin
from scmc.checks import check_mesh, coordinate_resolution
from scmc.codec import mesh_from_json_dict

SITE = (450e3, 5400e3, 120.0)
sys.path.insert(0, str(ROOT / "tools"))


@pytest.fixture(scope="module")
def domes(tmp_path_factory):
    """The demo dome where ``generate`` puts it and moved to the site (the JSON rounds its
    coordinates there: to 1e-9 m, as any site model's)."""
    folder = tmp_path_factory.mktemp("site")
    near = folder / "dome.json"
    assert_contract(run_cli("generate", "trinoid", "--half", "--scale", "8", "-o", str(near), "-q",
                            "--no-preview"), 0)
    data = json.loads(near.read_text())
    data["vertices"] = (np.array(data["vertices"]) + SITE).tolist()
    far = folder / "dome-site.json"
    far.write_text(json.dumps(data))
    return folder, near, far


def test_site_dome_passes_check(domes):
    _, near, far = domes
    for path in (near, far):
        run = run_cli("check", str(path), "--beam-height", "0.12")
        assert run.returncode == 0, run.stdout + run.stderr
    assert "coordinates resolved to" in run.stdout


def test_the_check_widens_by_the_coordinates_resolution_only(domes):
    """At the origin every tolerance stays as given; at the site it grows by what float64
    resolves there (2 eps 5.4e6 = 2.4e-9 m) over the dome's edges, and no more."""
    _, near, far = domes
    a = check_mesh(mesh_from_json_dict(json.loads(near.read_text())))
    b = check_mesh(mesh_from_json_dict(json.loads(far.read_text())))
    assert all(r.tol == pytest.approx(1e-9, rel=1e-4) for r in a.rows)
    X = np.array(json.loads(far.read_text())["vertices"])
    delta = coordinate_resolution(X)
    assert delta == pytest.approx(2 * np.finfo(float).eps * 5400e3, rel=1e-3)
    edges = np.array(json.loads(far.read_text())["edges"])[:, :2]
    shortest = np.linalg.norm(X[edges[:, 1]] - X[edges[:, 0]], axis=1).min()
    assert max(r.tol for r in b.rows) <= 1e-9 + 10 * delta / shortest
    # the residuals themselves are at the resolution of the stored coordinates, not beyond
    assert max(r.residual for r in b.rows) <= 4 * delta / shortest


def test_a_failing_site_mesh_still_fails(domes):
    """The widened tolerance does not let a broken mesh through: a vertex moved by 1e-6 m."""
    folder, _, far = domes
    data = json.loads(far.read_text())
    data["vertices"][40][2] += 1e-6
    bad = folder / "bad.json"
    bad.write_text(json.dumps(data))
    assert run_cli("check", str(bad)).returncode == 1


def test_site_origin_is_zero_near_the_origin_and_round_far_from_it():
    dome = np.random.default_rng(0).uniform(-10, 10, (50, 3))
    assert not site_origin(dome).any()
    assert not site_origin(dome + (300.0, 0, 0)).any()          # within a hundred extents
    far = site_origin(dome + SITE)
    assert np.array_equal(far, [450e3, 5400e3, 0.0])
    assert np.abs(dome + SITE - far).max() < 200


def test_site_dome_exports_the_same_files(domes):
    from compare_folders import compare_folders

    folder, near, far = domes
    for path, out in ((near, "near"), (far, "far")):
        # the formats that carry coordinates (the report's pictures and the glTF add time only)
        run = run_cli("export", str(path), "--out", str(folder / out), "--formats", "step,dxf,3dm,ifc",
                      "--no-preview", "-q", timeout=600)
        assert run.returncode == 0, run.stderr
    offsets = json.loads((folder / "far" / "offset-check.json").read_text())
    assert offsets["site_origin"] == [450e3, 5400e3, 0.0]
    # local coordinates: the dome's own plus the 120 m not absorbed by the round origin
    assert compare_folders(folder / "near", folder / "far", shift=(0, 0, 120.0)) == []
    # and the comparison sees coordinates: without the shift the solids differ
    assert any("gridshell.step" in p for p in compare_folders(folder / "near", folder / "far"))
    try:
        import ifcopenshell
    except ImportError:
        return      # the IFC's map conversion is read back where ifcopenshell is installed
    (conversion,) = ifcopenshell.open(str(folder / "far" / "gridshell.ifc")).by_type("IfcMapConversion")
    assert (conversion.Eastings, conversion.Northings, conversion.OrthogonalHeight) == (450e3, 5400e3, 0.0)
    assert not ifcopenshell.open(str(folder / "near" / "gridshell.ifc")).by_type("IfcMapConversion")
