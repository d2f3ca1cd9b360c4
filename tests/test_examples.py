"""Every script in ``examples/`` run as a user runs it, at its small size (SCMC_EXAMPLES_SMALL=1),
its outputs re-read by independent readers (trimesh, ezdxf, shapely, PIL) and held to closed
forms where the geometry has one."""

from __future__ import annotations

import csv
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from oracles import film_balance, measured_scale, quad_flatness, sphere_gaps
from scipy.optimize import brentq

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
PNG = b"\x89PNG\r\n\x1a\n"


def run_example(name: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    """``python examples/NAME.py ARGS`` in a fresh interpreter at the small size."""
    env = {**os.environ, "SCMC_EXAMPLES_SMALL": "1", "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, str(EXAMPLES / f"{name}.py"), *args], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    assert "Traceback" not in proc.stderr
    return proc


def assert_picture(path: Path) -> None:
    """A PNG that shows something: not one flat colour."""
    from PIL import Image

    assert path.read_bytes()[:8] == PNG, path
    img = np.asarray(Image.open(path).convert("RGB")).astype(float)
    assert min(img.shape[:2]) >= 200 and img.std() > 10, path


def test_examples_are_all_run_here():
    """A new script in examples/ gets its test below."""
    tested = {m.group(1) for m in re.finditer(r'run_example\("(\w+)"', Path(__file__).read_text())}
    assert {p.stem for p in EXAMPLES.glob("*.py")} == tested


def test_film_boundaries_rebuild_the_bundled_files(tmp_path):
    proc = run_example("film_boundaries", str(tmp_path / "b"), cwd=tmp_path)
    written = sorted((tmp_path / "b").iterdir())
    assert [p.name for p in written] == sorted(["circle.json", "window.json", "courtyard.json",
                                                "rings.json", "half-circle.json", "courtyard-quarter.json"])
    assert len(proc.stdout.splitlines()) == len(written)
    for path in written:
        assert path.read_bytes() == (EXAMPLES / "boundaries" / path.name).read_bytes(), path.name
        doc = json.loads(path.read_text())
        assert doc["format"] == "scmc-boundary" and doc["units"] == "m"
    circle = np.array(json.loads((tmp_path / "b" / "circle.json").read_text())["curves"][0])
    assert np.abs(np.linalg.norm(circle, axis=1) - 1).max() < 1e-12 and len(circle) == 128


def catenoid_area(radius: float, half_gap: float) -> tuple[float, float]:
    """The stable catenoid r = c cosh(z/c) between two coaxial rings (radius, ±half_gap): c
    from c cosh(half_gap/c) = radius on the branch of the larger neck, and its area
    π c (2 half_gap + c sinh(2 half_gap/c))."""
    f = lambda c: c * math.cosh(half_gap / c) - radius  # noqa: E731
    # c cosh(h/c) has its minimum where tanh(h/c) = c/h, i.e. h/c ≈ 1.19968
    c_min = half_gap / 1.19967864
    c = brentq(f, c_min, radius)
    return c, math.pi * c * (2 * half_gap + c * math.sinh(2 * half_gap / c))


def test_films(tmp_path):
    import trimesh

    out = tmp_path / "films"
    run_example("films", "--out", str(out), cwd=tmp_path)
    films = {}
    for name in ("cap", "window", "courtyard", "courtyard-quarter", "rings", "catenoid", "half-cap"):
        figures = json.loads((out / f"{name}.json").read_text())
        mesh = trimesh.load(out / f"{name}.ply", process=False)
        X, F = np.asarray(mesh.vertices), np.asarray(mesh.faces)
        lam, rho, volume = film_balance(X, F)
        # every film balances area against volume with the multiplier it reports, as re-read
        assert rho <= 1e-10, name
        assert lam == pytest.approx(figures["pressure"], rel=1e-9, abs=1e-9), name
        assert abs(mesh.area - figures["area"]) <= 1e-9 * figures["area"], name
        assert_picture(out / f"{name}.png")
        films[name] = (figures, X, lam, volume)
    # spherical cap on the unit circle, height 0.5: R = 1.25, H = 0.8, area 2πRh
    for name, share in (("cap", 1.0), ("half-cap", 0.5)):
        figures, X, lam, volume = films[name]
        assert lam / 2 == pytest.approx(0.8, rel=0.01), name
        assert figures["area"] == pytest.approx(share * 2 * math.pi * 1.25 * 0.5, rel=0.01), name
        assert np.abs(X[:, 2]).max() == pytest.approx(0.5, rel=0.01), name
    assert films["cap"][3] == pytest.approx(math.pi * 0.5 * (3 + 0.25) / 6, rel=1e-12)
    assert films["window"][3] == pytest.approx(1.0, rel=1e-12)      # the window lies on z = 0
    for name in ("courtyard", "courtyard-quarter"):
        assert films[name][1][:, 2].max() == pytest.approx(8.0, rel=1e-9), name
    # the quarter reflected twice is the courtyard: the same pressure, up to the meshing
    assert films["courtyard-quarter"][2] == pytest.approx(films["courtyard"][2], rel=0.01)
    assert films["rings"][2] == pytest.approx(1.6, rel=1e-9)         # --mean-curvature 0.8
    # the catenoid between the rings: H = 0, its neck and its area from the closed form
    figures, X, lam, _ = films["catenoid"]
    assert abs(lam) < 1e-9
    c, area = catenoid_area(1.0, 0.5)
    assert figures["area"] == pytest.approx(area, rel=0.01)
    assert np.linalg.norm(X[:, :2], axis=1).min() == pytest.approx(c, rel=0.01)


def _cut_polygons(folder: Path):
    """The CUT outlines of every sheet DXF, as shapely polygons, and each sheet's TRIM frame."""
    import ezdxf
    from shapely.geometry import Polygon

    sheets = {}
    for path in sorted((folder / "sheets").glob("S*.dxf")):
        doc = ezdxf.readfile(path)
        assert doc.header["$INSUNITS"] == 4                     # millimetres
        msp = doc.modelspace()
        cuts = [Polygon(np.asarray(e.get_points("xy"))) for e in msp.query("LWPOLYLINE[layer=='CUT']")]
        (trim,) = [Polygon(np.asarray(e.get_points("xy"))) for e in msp.query("LWPOLYLINE[layer=='TRIM']")]
        sheets[path.stem] = (cuts, trim)
    return sheets


def assert_valid_layout(folder: Path, areas: dict[str, float], spacing: float) -> list:
    """nesting.csv places every panel once; on the sheets the CUT outlines are the panels
    (rigid motions keep areas), lie inside the trim, and keep the spacing between them."""
    rows = list(csv.DictReader((folder / "nesting.csv").open()))
    assert sorted(r["panel"] for r in rows) == sorted(areas)
    sheets = _cut_polygons(folder)
    assert {r["sheet"] for r in rows} == set(sheets)
    placed = []
    for name, (cuts, trim) in sheets.items():
        assert len(cuts) == sum(r["sheet"] == name for r in rows)
        for k, p in enumerate(cuts):
            assert p.is_valid and trim.buffer(1e-6).contains(p), name
            for q in cuts[k + 1:]:
                assert p.distance(q) >= spacing - 1e-6, name
        placed += cuts
    got = np.sort([p.area for p in placed])
    assert np.allclose(got, np.sort(list(areas.values())), rtol=1e-9, atol=0)
    assert_picture(folder / "nesting.png")
    return placed


def _shoelace(P: np.ndarray) -> float:
    x, y = P[:, 0], P[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def test_nest_csv_outlines(tmp_path):
    proc = run_example("nest_csv_outlines", "--out", str(tmp_path / "nest"), cwd=tmp_path)
    outlines: dict[str, list] = {}
    with open(tmp_path / "sample_outlines.csv") as fh:
        for row in csv.DictReader(fh):
            outlines.setdefault(row["panel"], []).append((float(row["x_mm"]), float(row["y_mm"])))
    assert len(outlines) == 12
    assert_valid_layout(tmp_path / "nest", {k: _shoelace(np.array(v)) for k, v in outlines.items()},
                        spacing=10.0)
    assert proc.stdout.startswith("12 panels on ")


def test_nest_dxf_folder(tmp_path):
    import ezdxf

    run_example("nest_dxf_folder", "--out", str(tmp_path / "nest"), cwd=tmp_path)
    areas = {}
    for path in sorted((tmp_path / "sample_export" / "panels").glob("P*.dxf")):
        (e,) = ezdxf.readfile(path).modelspace().query("LWPOLYLINE")
        areas[path.stem] = _shoelace(np.asarray(e.get_points("xy")))
    assert len(areas) == 8
    placed = assert_valid_layout(tmp_path / "nest", areas, spacing=8.0)
    # quarter turns only: the trapezoids' two parallel sides stay on the sheet's axes
    for p in placed:
        d = np.diff(np.asarray(p.exterior.coords), axis=0)
        assert np.sum(np.min(np.abs(d), axis=1) < 1e-6 * np.abs(d).max()) >= 2
    rotations = {float(r["rotation_deg"]) for r in csv.DictReader((tmp_path / "nest" / "nesting.csv").open())}
    assert rotations <= {0.0, 90.0, 180.0, 270.0}


def _table(stdout: str, first: str) -> list[list[str]]:
    lines = stdout.splitlines()
    head = next(i for i, line in enumerate(lines) if line.split()[:1] == [first])
    return [line.split() for line in lines[head + 1:] if line.strip()]


def test_trinoid_morphologies(tmp_path):
    proc = run_example("trinoid_morphologies", str(tmp_path / "m"), cwd=tmp_path)
    rows = _table(proc.stdout, "t")
    assert [r[0] for r in rows] == ["1.0001", "1.0012"]
    angles = [float(r[1].rstrip("°")) for r in rows]
    assert 0 < angles[0] < angles[1] < 90          # the end planes turn as t grows
    for r in rows:
        assert max(float(r[4]), float(r[5]), float(r[6])) < 1e-9, r   # invariant, ends, symmetry
    for t in ("1.0001", "1.0012"):
        assert_picture(tmp_path / "m" / f"trinoid-t{t}.png")


def test_noid_folds(tmp_path):
    proc = run_example("noid_folds", str(tmp_path / "f"), cwd=tmp_path)
    (row,) = _table(proc.stdout, "n")
    assert row[:3] == ["4", "8x16", "40°"] and float(row[3]) > 1       # n, cells, end angle; t
    assert float(row[7]) < 1e-9 and float(row[8]) < 1e-9            # invariant, symmetry group
    counts = dict(re.findall(r"(synclastic|anticlastic|A|B|C|D) (\d+)", proc.stdout.splitlines()[1]))
    assert int(counts["synclastic"]) > 0 and int(counts["anticlastic"]) > 0 and "A" in counts
    assert_picture(tmp_path / "f" / "noid-folds.png")


def test_round_trip(tmp_path):
    import ezdxf

    from scmc.checks import check_mesh
    from scmc.codec import read_scmc_mesh

    out = tmp_path / "rt"
    proc = run_example("round_trip", "--out", str(out), cwd=tmp_path)
    assert "| square window |" in proc.stdout and proc.stdout.count("— (complete)") == 1
    mesh = read_scmc_mesh(out / "window-mesh.json")
    assert check_mesh(mesh).ok
    span = np.ptp(mesh.vertices, axis=0).max()
    L = np.linalg.norm(np.diff(mesh.vertices[mesh.edges], axis=1), axis=2).mean()
    assert quad_flatness(mesh.vertices, mesh.faces).max() < 1e-9 * L
    assert sphere_gaps(mesh).max() < 1e-9 * L
    assert np.abs(measured_scale(mesh) / mesh.scale - 1).max() < 1e-9
    assert np.abs(mesh.vertices[:, :2]).max() <= 1.0 + 1e-9 * span     # inside the 2 m window
    panels = sorted((out / "window-export" / "panels").glob("P*.dxf"))
    assert len(panels) == mesh.n_faces
    for path in panels[::17]:
        (cut,) = ezdxf.readfile(path).modelspace().query("LWPOLYLINE[layer=='CUT']")
        assert len(cut) == 4 and cut.closed
    rows = list(csv.DictReader((out / "window-nest" / "nesting.csv").open()))
    assert sorted(r["panel"] for r in rows) == sorted(p.stem for p in panels)
    assert_picture(out / "round_trip.png")
