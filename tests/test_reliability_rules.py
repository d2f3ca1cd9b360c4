"""Output rules and one-line errors: no input destroyed, wide nesting spacings kept, broken
meshes and contradictory options refused, an unreadable HOME harmless."""

from __future__ import annotations

import json
import os
import textwrap
from pathlib import Path

import numpy as np
import pytest

from reliability_support import (assert_contract, assert_one_line_error, cli_env, run_cli, snapshot,
                                 write_small_mesh)


def panel_folder(folder: Path, n: int = 3) -> Path:
    """An export-like folder with ``panels/P<k>.dxf`` outlines (rectangles on layer CUT)."""
    import ezdxf

    (folder / "panels").mkdir(parents=True)
    for k in range(n):
        doc = ezdxf.new("R2010")
        doc.header["$INSUNITS"] = 4
        doc.modelspace().add_lwpolyline([(0, 0), (400 + 50 * k, 0), (400 + 50 * k, 300), (0, 300)],
                                        close=True, dxfattribs={"layer": "CUT"})
        doc.saveas(folder / "panels" / f"P{k}.dxf")
    return folder


def test_nest_never_replaces_the_panels_it_reads(tmp_path):
    exp = panel_folder(tmp_path / "exp")
    before = snapshot(exp)
    for out in ("exp/panels", "exp"):
        run = run_cli("nest", str(exp), "--out", str(tmp_path / out), "--force", "-q",
                      "--method", "shelf", "--no-preview")
        assert_one_line_error(run, 2, "holds the input")
    assert snapshot(exp) == before


def test_nest_into_the_export_folder_still_works(tmp_path):
    exp = panel_folder(tmp_path / "exp")
    run = run_cli("nest", str(exp), "-q", "--method", "shelf", "--no-preview")
    assert_contract(run, 0)
    assert (exp / "nesting" / "nesting.csv").is_file() and len(list((exp / "panels").iterdir())) == 3


@pytest.mark.parametrize("name", ["s.ply", "s.png"])
def test_generate_mesh_never_writes_over_its_surface(tmp_path, name):
    surface = tmp_path / name
    surface.write_bytes(b"ply\nformat ascii 1.0\nend_header\n")
    before = surface.read_bytes()
    out = tmp_path / "s.json" if name.endswith(".png") else surface
    if name.endswith(".png"):   # the preview of s.json is s.png
        run = run_cli("generate", "mesh", str(surface), "--cells", "100", "-o", str(out))
    else:
        run = run_cli("generate", "mesh", str(surface), "--cells", "100", "-o", str(surface))
    assert_one_line_error(run, 2, "surface")
    assert surface.read_bytes() == before


def test_a_zero_gauss_vector_is_refused_even_forced(tmp_path):
    path = write_small_mesh(tmp_path / "m.json")
    data = json.loads(path.read_text())
    data["gauss"][3] = [0.0, 0.0, 0.0]
    path.write_text(json.dumps(data))
    run = run_cli("export", str(path), "--out", str(tmp_path / "out"), "--force", "-q")
    assert_one_line_error(run, 2, "node 3", "Gauss vector")
    assert not (tmp_path / "out").exists()


def test_glb_asked_and_refused_is_one_line(tmp_path):
    path = write_small_mesh(tmp_path / "m.json")
    run = run_cli("export", str(path), "--out", str(tmp_path / "out"), "--formats", "glb", "--no-glb")
    assert_one_line_error(run, 2, "--no-glb", "glb")
    assert not (tmp_path / "out").exists()


def test_a_foreign_nesting_folder_is_named(tmp_path):
    path = write_small_mesh(tmp_path / "m.json")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "nesting.csv").write_text("panel,x\nP1,3\n")
    run = run_cli("export", str(path), "--out", str(tmp_path / "out"), "--nesting", str(tmp_path / "other"),
                  "--formats", "report", "-q", "--no-preview", timeout=300)
    assert_one_line_error(run, 2, "nesting.csv", "sheet")
    assert "'sheet'" not in run.stderr


SITECUSTOMIZE = textwrap.dedent('''
    # A HOME the process may not search, as for a command run as another user (root, which
    # runs the tests, may search any folder): every stat below it is refused.
    import os
    _stat, _home = os.stat, os.environ["LOCKED_HOME"]
    def _locked(p, *a, **k):
        s = p if isinstance(p, str) else (os.fsdecode(p) if isinstance(p, (bytes, os.PathLike)) else "")
        if s.startswith(_home + "/"):
            raise PermissionError(13, "Permission denied", s)
        return _stat(p, *a, **k)
    os.stat = _locked
''')


@pytest.mark.parametrize("command", ["nest", "export"])
def test_an_unsearchable_home_is_harmless(tmp_path, command):
    (tmp_path / "site").mkdir()
    (tmp_path / "site" / "sitecustomize.py").write_text(SITECUSTOMIZE)
    home = tmp_path / "home"
    home.mkdir()
    env = cli_env(LOCKED_HOME=str(home), HOME=str(home), XDG_CONFIG_HOME="", XDG_CACHE_HOME="")
    env["PYTHONPATH"] = str(tmp_path / "site") + os.pathsep + env["PYTHONPATH"]
    path = write_small_mesh(tmp_path / "m.json")
    if command == "nest":
        args = ("nest", str(path), "--out", str(tmp_path / "n"), "-q", "--no-preview", "--method", "shelf")
    else:
        args = ("export", str(path), "--out", str(tmp_path / "e"), "-q", "--formats", "dxf", "--no-preview")
    run = run_cli(*args, env=env, timeout=300)
    assert_contract(run, 0)
    assert run.stderr == "" and "Permission denied" not in run.stdout


def test_wide_spacings_keep_the_layout_check(tmp_path):
    """24 panels of the unduloid patch at 2,500-3,100 mm apart (beyond the sheet's half
    height): sparrow's layouts pass the independent layout check."""
    from fabrication.nesting import NestingOptions, Sheet, layout_problems, nest_panels
    from fabrication.nesting.inputs import parts_from_mesh

    mesh = tmp_path / "u12.json"
    assert_contract(run_cli("generate", "unduloid", "--neck", "0.3", "--cells", "12", "8", "--step",
                            "0.1", "--scale", "10", "-o", str(mesh), "-q", "--no-preview"), 0)
    parts = parts_from_mesh(mesh)[:24]
    sheet = Sheet(6000, 3210, 20)
    for spacing in (2500.0, 3100.0):
        result = nest_panels(parts, sheet, NestingOptions(spacing=spacing, evaluations=40, time_limit=600),
                             workers=1)
        assert layout_problems(result) == [], spacing


def test_a_strip_without_interior_nodes_gets_its_report(tmp_path):
    """A patch one cell wide has no interior node for the close-up: a boundary node is shown
    (it was 'argmax of an empty sequence')."""
    mesh = tmp_path / "strip.json"
    assert_contract(run_cli("generate", "unduloid", "--neck", "0.3", "--cells", "1", "6", "--step", "0.1",
                            "--scale", "10", "-o", str(mesh), "-q", "--no-preview"), 0)
    run = run_cli("export", str(mesh), "--out", str(tmp_path / "out"), "--formats", "report", "-q",
                  timeout=300)
    assert_contract(run, 0)
    html = (tmp_path / "out" / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 2 and (tmp_path / "out" / "node.png").stat().st_size > 0
