"""``export --formats``: the chosen outputs only, one-line errors for unknown formats and missing
packages with nothing written, part types in the schedule, the DXF sheets and types.csv."""

from __future__ import annotations

import csv
import os
import subprocess
import sys

import pytest
from ezdxf import recover

from conftest import ROOT, run_cli
from scmc.routes import Options, UnduloidSpec, generate


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    from scmc.codec import write_scmc_mesh

    path = tmp_path_factory.mktemp("mesh") / "mesh.json"
    write_scmc_mesh(generate(UnduloidSpec(0.3, (8, 6), 0.1), Options(scale=10)).mesh, path)
    return path


def _cli_blocking(package: str, tmp_path, *args: str) -> subprocess.CompletedProcess:
    """The CLI with ``package`` made unimportable (a stand-in that raises ImportError)."""
    block = tmp_path / "blocked"
    (block / package).mkdir(parents=True)
    (block / package / "__init__.py").write_text(f"raise ImportError('{package} blocked')\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(block), str(ROOT)])}
    return subprocess.run([sys.executable, "-m", "scmc.cli", *args], capture_output=True, text=True,
                          env=env, timeout=600)


def test_unknown_format_one_line_nothing_written(small, tmp_path):
    out = tmp_path / "fab"
    proc = run_cli("export", str(small), "--out", str(out), "--formats", "step,dwg")
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "scmc-fab: error: unknown format 'dwg' in --formats (choose from step, dxf, glb, 3dm, ifc, report)"]
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_missing_package_one_line_nothing_written(small, tmp_path):
    out = tmp_path / "fab"
    proc = _cli_blocking("rhino3dm", tmp_path, "export", str(small), "--out", str(out),
                         "--formats", "dxf,3dm")
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "scmc-fab: error: format 3dm needs the Python package rhino3dm, which is not installed "
        "(pip install rhino3dm)"]
    assert not out.exists()


def test_default_skips_a_missing_package(small, tmp_path):
    out = tmp_path / "fab"
    proc = _cli_blocking("rhino3dm", tmp_path, "export", str(small), "--out", str(out), "-q",
                         "--no-preview")
    assert proc.returncode == 0, proc.stderr
    names = sorted(p.name for p in out.iterdir())
    assert "gridshell.3dm" not in names
    assert {"gridshell.step", "gridshell.ifc", "gridshell.glb", "report.html", "panels"} <= set(names)


def test_chosen_formats_only_with_types(small, tmp_path):
    out = tmp_path / "fab"
    proc = run_cli("export", str(small), "--out", str(out), "--formats", "ifc, DXF", "--no-preview")
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == [".scmc-fab", "gridshell.ifc", "offset-check.json",
                                                    "panels", "schedule.csv", "types.csv"]
    schedule = list(csv.DictReader((out / "schedule.csv").open()))
    types = list(csv.DictReader((out / "types.csv").open()))
    assert sum(int(t["count"]) for t in types) == len(schedule)
    member_type = {m: t["type"] for t in types for m in t["members"].split()}
    assert {r["id"]: r["type"] for r in schedule} == member_type
    summary = proc.stdout.strip().splitlines()[-1]
    assert f"{len(types)} distinct parts" in summary
    for row in schedule[-5:]:  # panels come last
        doc, auditor = recover.readfile(str(out / "panels" / f"{row['id']}.dxf"))
        (text,) = doc.modelspace().query("TEXT[layer=='TYPE']")
        assert text.dxf.text == row["type"] and row["type"].startswith("PT")
