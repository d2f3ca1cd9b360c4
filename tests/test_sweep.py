"""``scmc-fab sweep`` on a local Dask cluster against the same variants run one by one through
the command line (``inflate``, ``generate mesh``, ``export`` in fresh interpreters): the same
files, and metrics that agree with what independent readers find in those files (panel count
from the DXF folder, largest panel by the shoelace area of its DXF outline, masses summed from
the schedule, the film's volume against its constraint)."""

from __future__ import annotations

import csv
import os
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, run_cli
from fabrication.sweep import read_spec, run_sweep

WINDOW = ROOT / "examples" / "boundaries" / "window.json"
EXPORT = {"formats": "dxf", "beam_height": 0.03, "beam_width": 0.015}
SPEC = f"""
stages = ["inflate", "generate", "check", "export"]
keep = ["inflate", "generate", "export"]
pareto = ["panel_types", "max:glass_area_m2"]

[inflate]
boundary = "{WINDOW}"
volume = 0.5
edge_length = 0.1

[generate]
surface = "mesh"
edge_length = 0.25
hopf_fit = true

[export]
formats = "dxf"
beam_height = 0.03
beam_width = 0.015

[axes]
"inflate.volume" = [0.5, 1.0]
"generate.edge_length" = [0.2, 0.3]
"""


def untimed(value):
    """A JSON document without its ``timings_s`` (wall times differ from run to run)."""
    if isinstance(value, dict):
        return {k: untimed(v) for k, v in value.items() if k != "timings_s"}
    return [untimed(v) for v in value] if isinstance(value, list) else value


def tree(folder: Path) -> dict[str, str]:
    """Relative path -> SHA-256 of every file under ``folder`` (the tool's marker aside);
    the film's and the mesh's JSON by their content less the wall times they record."""
    out = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file() and p.name != ".scmc-fab":
            data = p.read_bytes()
            if p.name in ("film.json", "mesh.json"):
                data = json.dumps(untimed(json.loads(data)), sort_keys=True).encode()
            out[str(p.relative_to(folder))] = hashlib.sha256(data).hexdigest()
    return out


def by_cli(tmp: Path, volume: float, edge: float) -> tuple[Path, str | None]:
    """One variant through the command line, as a designer would run it (one film per
    volume, copied into each variant's folder; the export verifies the mesh as ``check``
    does); its folder and the error line of a stage that refuses it."""
    film = tmp.parent / f"film-{volume}"
    if not film.is_dir():
        film.mkdir()
        res = run_cli("inflate", str(WINDOW), "--volume", repr(volume), "--edge-length", "0.1",
                      "-o", str(film / "film.ply"), "--no-preview", "-q")
        assert res.returncode == 0, res.stderr
    tmp.mkdir()
    for name in ("film.ply", "film.json"):
        (tmp / name).write_bytes((film / name).read_bytes())
    for args in (["generate", "mesh", str(tmp / "film.ply"), "--edge-length", repr(edge), "--hopf-fit",
                  "-o", str(tmp / "mesh.json"), "--no-preview", "-q"],
                 ["export", str(tmp / "mesh.json"), "--out", str(tmp / "export"), "--formats", "dxf",
                  "--beam-height", "0.03", "--beam-width", "0.015", "--no-preview", "--no-glb", "-q"]):
        res = run_cli(*args)
        if res.returncode != 0:
            return tmp, res.stderr.strip().removeprefix("scmc-fab: error: ")
    return tmp, None


def shoelace_mm2(path: Path) -> float:
    import ezdxf

    (poly,) = ezdxf.readfile(str(path)).modelspace().query("LWPOLYLINE[layer=='CUT']")
    xy = np.array([p[:2] for p in poly.get_points()])
    return 0.5 * abs(np.dot(xy[:, 0], np.roll(xy[:, 1], -1)) - np.dot(xy[:, 1], np.roll(xy[:, 0], -1)))


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    (tmp / "spec.toml").write_text(SPEC, encoding="utf-8")
    spec = read_spec(tmp / "spec.toml")
    outcome = run_sweep(spec, tmp / "out", workers=2)
    return spec, outcome, tmp


def test_cluster_matches_one_by_one(swept):
    spec, outcome, tmp = swept
    assert outcome.workers == 2 and outcome.ran == 4 and outcome.dashboard.startswith("http://127.0.0.1:")
    assert [r["params"] for r in outcome.rows] == spec.variants()
    for row in outcome.rows:
        volume, edge = row["params"]["inflate.volume"], row["params"]["generate.edge_length"]
        ref, error = by_cli(tmp / f"cli-{volume}-{edge}", volume, edge)
        folder = outcome.out / "variants" / row["variant"]
        if error is not None:   # refused by a stage: the same one-line error, the sweep went on
            assert (row["status"], row["error"]) == ("failed", error)
            continue
        assert row["status"] == "ok", row["error"]
        mine = tree(folder)
        theirs = tree(ref)
        theirs.pop("export/.scmc-fab", None)
        mine.pop("result.json")
        assert mine == theirs   # film, mesh and every export file (less the wall times)
        met = row["metrics"]
        dxf = sorted((ref / "export" / "panels").glob("P*.dxf"))
        assert met["panels"] == len(dxf) == len(json.loads((ref / "mesh.json").read_text())["faces"])
        assert abs(met["largest_panel_m2"] - max(shoelace_mm2(p) for p in dxf) * 1e-6) \
            <= 1e-7 * met["largest_panel_m2"]
        with open(ref / "export" / "schedule.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
        steel = sum(float(r["mass_kg"]) for r in rows if r["kind"] != "panel")
        assert abs(met["steel_mass_kg"] - steel) <= 1e-9 * steel
        assert abs(met["film_volume"] - volume) <= 1e-8 * volume   # the film's constraint
        assert met["check_ok"] == 1 and met["check_worst"] <= 1.0


def test_tables_read_back(swept):
    """results.parquet through pyarrow and results.csv through csv agree with the rows."""
    import pyarrow.parquet as pq

    spec, outcome, _ = swept
    table = pq.read_table(outcome.out / "results.parquet").to_pylist()
    with open(outcome.out / "results.csv", newline="") as fh:
        text = list(csv.DictReader(fh))
    assert len(table) == len(text) == 4
    for k, (a, b, row) in enumerate(zip(table, text, outcome.rows)):
        assert a["index"] == int(b["index"]) == k
        assert a["variant"] == b["variant"] == row["variant"]
        assert a["inflate.volume"] == float(b["inflate.volume"]) == row["params"]["inflate.volume"]
        assert a["status"] == b["status"] == row["status"]
        for name in spec.metrics:
            value = row["metrics"].get(name)
            if value is None or (isinstance(value, float) and np.isnan(value)):
                assert a[name] is None and b[name] == ""
            else:
                assert a[name] == value and float(b[name]) == value   # repr floats read back exactly


def test_plots_and_summary(swept):
    from PIL import Image

    spec, outcome, _ = swept
    for name in ("pareto", "panels", "steel_mass_kg"):
        with Image.open(outcome.out / "plots" / f"{name}.png") as im:
            assert im.format == "PNG" and im.size[0] > 400
    page = (outcome.out / "summary.html").read_text()
    assert 'src="plots/pareto.png"' in page and page.count("<tr") == 5


def test_resume_reruns_nothing(swept, tmp_path):
    spec, outcome, _ = swept
    stamps = {p: p.stat().st_mtime_ns for p in (outcome.out / "variants").glob("*/result.json")}
    again = run_sweep(spec, outcome.out, resume=True, serial=True)
    assert (again.ran, again.reused) == (0, 4)
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    assert [r["metrics"] for r in again.rows] == [r["metrics"] for r in outcome.rows]


def test_unduloid_t_closed_form(tmp_path):
    """Over neck x step, the kept t is the unduloid's sqrt(1 + (a - a^2) e^2) (the ODCP
    constant matching the smooth surface), and the variants' order is the SPEC's."""
    (tmp_path / "u.toml").write_text("""
stages = ["generate", "check"]
[generate]
surface = "unduloid"
neck = 0.3
cells = [6, 6]
step = 0.1
[axes]
"generate.neck" = [0.15, 0.3, 0.45]
"generate.step" = [0.05, 0.12]
""", encoding="utf-8")
    outcome = run_sweep(read_spec(tmp_path / "u.toml"), tmp_path / "out", serial=True)
    assert [(r["params"]["generate.neck"], r["params"]["generate.step"]) for r in outcome.rows] == \
        [(a, e) for a in (0.15, 0.3, 0.45) for e in (0.05, 0.12)]
    for r in outcome.rows:
        a, e = r["params"]["generate.neck"], r["params"]["generate.step"]
        assert r["status"] == "ok"
        assert abs(r["metrics"]["t"] - np.sqrt(1 + (a - a * a) * e * e)) <= 1e-14
        assert r["metrics"]["nodes"] == 49 and r["metrics"]["quads"] == 36   # (6+1)^2, 6^2


def test_failed_film_and_nest_as_the_command_line(tmp_path):
    """A film the inflation cannot reach fails with the line ``scmc-fab inflate`` prints for
    it and the other variant goes on; the nest stage gives the sheets and the nesting.csv
    that ``scmc-fab nest`` gives for the same export."""
    (tmp_path / "film.toml").write_text(f"""
stages = ["inflate"]
[inflate]
boundary = "{WINDOW}"
edge_length = 0.2
[axes]
"inflate.height" = [0.3, 50.0]
""", encoding="utf-8")
    films = run_sweep(read_spec(tmp_path / "film.toml"), tmp_path / "films", serial=True)
    cli = run_cli("inflate", str(WINDOW), "--height", "50", "--edge-length", "0.2",
                  "-o", str(tmp_path / "f.ply"), "-q")
    assert cli.returncode == 2 and [r["status"] for r in films.rows] == ["ok", "failed"]
    assert films.rows[1]["stage"] == "inflate"
    assert cli.stderr.strip() == f"scmc-fab: error: {films.rows[1]['error']}".replace(
        "window.json", str(WINDOW))
    (tmp_path / "nest.toml").write_text("""
stages = ["generate", "export", "nest"]
keep = ["export", "nest"]
[generate]
surface = "trinoid"
cells = [4, 8]
scale = 4.0
half = true
[export]
formats = "dxf"
[nest]
method = "shelf"
[axes]
"generate.end_angle" = [30.0]
""", encoding="utf-8")
    (row,) = run_sweep(read_spec(tmp_path / "nest.toml"), tmp_path / "nest", serial=True).rows
    assert row["status"] == "ok", row["error"]
    folder = tmp_path / "nest" / "variants" / row["variant"]
    res = run_cli("nest", str(folder / "export"), "--method", "shelf", "--out", str(tmp_path / "ref"),
                  "--no-preview", "-q")
    assert res.returncode == 0, res.stderr
    ref = (tmp_path / "ref" / "nesting.csv").read_text()
    assert (folder / "nesting" / "nesting.csv").read_text() == ref
    assert row["metrics"]["sheets"] == len({line.split(",")[1] for line in ref.splitlines()[1:]})
    assert row["metrics"]["panels"] == len(ref.splitlines()) - 1


def test_table_rewritten_while_running(tmp_path, monkeypatch):
    """With the table due after every variant, each progress line finds the variants before
    it in results.csv (ok) and the rest pending."""
    import fabrication.sweep.driver as driver

    monkeypatch.setattr(driver, "TABLE_EVERY_S", 0.0)
    (tmp_path / "u.toml").write_text(
        'stages = ["generate"]\n[generate]\nsurface = "unduloid"\nneck = 0.3\ncells = [4, 4]\n'
        'step = 0.1\n[axes]\n"generate.neck" = [0.2, 0.3, 0.4]\n', encoding="utf-8")
    seen = []

    def report(line: str) -> None:
        table = tmp_path / "out" / "results.csv"
        with open(table) if table.exists() else open(os.devnull) as fh:
            seen.append([row["status"] for row in csv.DictReader(fh)])

    run_sweep(read_spec(tmp_path / "u.toml"), tmp_path / "out", serial=True, report=report)
    assert seen == [[], ["ok", "pending", "pending"], ["ok", "ok", "pending"]]
