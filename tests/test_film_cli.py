"""``scmc-fab inflate`` as a user runs it: outputs read back by independent readers, bad input
refused in one line with the right exit code and nothing written."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli
from oracles import film_balance

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "boundaries"


def write_boundary(path: Path, curves, **extra) -> Path:
    path.write_text(json.dumps({"format": "scmc-boundary", "version": 1, "units": "m",
                                **extra, "curves": curves}))
    return path


def circle(n=48, r=1.0, z=0.0, cx=0.0):
    t = 2 * np.pi * np.arange(n) / n
    return np.column_stack([cx + r * np.cos(t), r * np.sin(t), np.full(n, z)]).tolist()


def test_window_outputs_read_back(tmp_path):
    import trimesh

    out = tmp_path / "film.ply"
    proc = run_cli("inflate", str(EXAMPLES / "window.json"), "--volume", "1.0",
                   "--edge-length", "0.1", "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "[4/4] writing" in proc.stderr
    figures = json.loads((tmp_path / "film.json").read_text())
    assert figures["residual"] <= 1e-10 and abs(figures["volume"] - 1.0) <= 1e-12
    assert figures["newton_iterations"] <= 10
    assert figures["min_angle_deg"] >= 20.0
    assert (tmp_path / "film.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    mesh = trimesh.load(out, process=False)
    assert len(mesh.faces) == figures["triangles"] and len(mesh.vertices) == figures["vertices"]
    assert abs(mesh.area - figures["area"]) <= 1e-9 * figures["area"]
    # Re-assembled from the written film alone: the volume over the plane z = 0, and the
    # pressure as the Lagrange multiplier of area against volume (Pinkall & Polthier 1993)
    lam, rho, volume = film_balance(np.asarray(mesh.vertices), np.asarray(mesh.faces))
    assert abs(volume - 1.0) <= 1e-12
    assert lam == pytest.approx(figures["pressure"], rel=1e-9)
    assert lam / 2 == pytest.approx(figures["mean_curvature"], rel=1e-9)
    assert rho <= 1e-10 and rho == pytest.approx(figures["residual"], rel=1e-3)
    normals = np.asarray(mesh.vertex_normals)
    assert np.abs(np.linalg.norm(normals, axis=1) - 1).max() <= 1e-12
    # the written normals are the area-weighted normals of the written geometry
    m = np.cross(mesh.vertices[mesh.faces[:, 1]] - mesh.vertices[mesh.faces[:, 0]],
                 mesh.vertices[mesh.faces[:, 2]] - mesh.vertices[mesh.faces[:, 0]])
    acc = np.zeros_like(normals)
    for k in range(3):
        np.add.at(acc, mesh.faces[:, k], m)
    acc /= np.linalg.norm(acc, axis=1)[:, None]
    assert np.abs(acc - normals).max() <= 1e-12
    # OBJ by extension, same geometry (same input, same options: same film)
    proc = run_cli("inflate", str(EXAMPLES / "window.json"), "--volume", "1.0",
                   "--edge-length", "0.1", "-o", str(tmp_path / "film.obj"), "--no-preview", "-q")
    assert proc.returncode == 0, proc.stderr
    obj = trimesh.load(tmp_path / "film.obj", process=False)
    assert np.array_equal(np.asarray(obj.vertices), np.asarray(mesh.vertices))


BAD = {
    "open": ([{"points": circle(), "closed": False}], {}, "is open"),
    "bow-tie": ([[[0, 0, 0], [1, 1, 0], [1, 0, 0], [0, 1, 0]]], {}, "intersects itself"),
    "repeated": ([circle() + [circle()[0]]], {}, "repeated"),
    "collinear": ([[[0, 0, 0], [1, 0, 0], [2, 0, 0]]], {}, "encloses no area"),
    "side-by-side": ([circle(cx=-2), circle(cx=2)], {}, "side by side"),
    "hole-outside": ([circle(r=1), circle(r=0.3, cx=3)], {}, "side by side"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_boundaries_are_refused(tmp_path, name):
    curves, extra, message = BAD[name]
    path = write_boundary(tmp_path / "b.json", curves, **extra)
    proc = run_cli("inflate", str(path), "--volume", "0.5", "-o", str(tmp_path / "film.ply"))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert lines[-1].startswith("scmc-fab: error: ") and message in lines[-1], proc.stderr
    assert "Traceback" not in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.json"]


@pytest.mark.parametrize("args, code, message", [
    (["--mean-curvature", "1.5"], 2, "no film with mean curvature"),
    (["--volume", "nan"], 2, "must be finite"),
    (["--height", "-1"], 2, "must be a positive"),
])
def test_unsolvable_targets(tmp_path, args, code, message):
    path = write_boundary(tmp_path / "b.json", [circle()])
    proc = run_cli("inflate", str(path), *args, "-o", str(tmp_path / "film.ply"))
    assert proc.returncode == code and message in proc.stderr, proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.json"]


def test_tube_with_a_negative_volume_has_no_solution(tmp_path):
    path = write_boundary(tmp_path / "b.json", [circle(z=-0.5), circle(z=0.5)])
    proc = run_cli("inflate", str(path), "--volume", "-1", "-o", str(tmp_path / "film.ply"))
    assert proc.returncode == 2 and "encloses a positive volume" in proc.stderr, proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.json"]


def test_unreadable_inputs(tmp_path):
    bad_dxf = tmp_path / "b.dxf"
    bad_dxf.write_text("this is not a drawing\n")
    for path, message in ((bad_dxf, "cannot read"), (tmp_path / "missing.json", "no such file")):
        proc = run_cli("inflate", str(path), "--volume", "1", "-o", str(tmp_path / "film.ply"))
        assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    proc = run_cli("inflate", str(EXAMPLES / "window.json"), "--volume", "1",
                   "-o", str(tmp_path / "film.stl"))
    assert proc.returncode == 2 and ".ply or .obj" in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.dxf"]


def test_hostile_boundary_files(tmp_path):
    """A FIFO is refused before it is opened (no hang); an integer too long to convert and a
    NaN are one-line input errors."""
    fifo = tmp_path / "fifo.json"
    os.mkfifo(fifo)
    big = tmp_path / "big.json"
    big.write_text('{"format": "scmc-boundary", "version": 1, "units": "m", '
                   '"curves": [[[0, 0, ' + "9" * 5000 + ']]]}')
    nan = tmp_path / "nan.json"
    nan.write_text('{"format": "scmc-boundary", "version": 1, "units": "m", "curves": [[[0, 0, NaN]]]}')
    for path, message in ((fifo, "not a regular file"), (big, "digits"), (nan, "NaN")):
        proc = run_cli("inflate", str(path), "--volume", "1", "-o", str(tmp_path / "film.ply"))
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1 and message in lines[0], proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.json", "fifo.json", "nan.json"]


def test_non_convergence_exits_1_and_writes_nothing(tmp_path, monkeypatch, capsys):
    import functools

    import scmc.film
    from scmc.cli import main

    monkeypatch.setattr(scmc.film, "solve_film", functools.partial(scmc.film.solve_film, max_newton=0))
    code = main(["inflate", str(EXAMPLES / "window.json"), "--volume", "1", "--edge-length", "0.2",
                 "-o", str(tmp_path / "film.ply"), "-q"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and err[-1].startswith("scmc-fab: error: ") and "did not" in err[-1]
    assert list(tmp_path.iterdir()) == []


def test_dxf_boundary_matches_json(tmp_path):
    """A window drawn as a closed LWPOLYLINE at an elevation (mm) and as a 3-D POLYLINE."""
    import ezdxf

    sq = [(-1000.0, -1000.0), (1000.0, -1000.0), (1000.0, 1000.0), (-1000.0, 1000.0)]
    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 4
    doc.modelspace().add_lwpolyline(sq, close=True, dxfattribs={"elevation": 250.0})
    doc.saveas(tmp_path / "lw.dxf")
    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 4
    doc.modelspace().add_polyline3d([(x, y, 250.0) for x, y in sq], close=True)
    doc.saveas(tmp_path / "p3.dxf")
    from scmc.film import read_boundary, solve_film

    for name in ("lw.dxf", "p3.dxf"):
        b = read_boundary(tmp_path / name)
        assert b.units == "mm" and np.allclose(b.curves[0][:, 2], 250.0)
        res = solve_film(b, volume=1e9, edge_length=200.0)
        assert res.residual <= 1e-10 and abs(res.volume - 1e9) <= 1e-3
        assert (res.x[:, 2] >= 250.0 - 1e-9).all()
    doc = ezdxf.new()
    doc.modelspace().add_lwpolyline(sq, close=False)
    doc.saveas(tmp_path / "open.dxf")
    proc = run_cli("inflate", str(tmp_path / "open.dxf"), "--volume", "1",
                   "-o", str(tmp_path / "f.ply"))
    assert proc.returncode == 2 and "is open" in proc.stderr
