"""scmc-mesh files and the CLI: round trips, bad input, exit codes, one-line errors."""

import argparse
import json
from dataclasses import replace

import numpy as np
import pytest

from conftest import run_cli
from scmc.cli import build_parser
from scmc.codec import mesh_to_json_dict, read_scmc_mesh, write_scmc_mesh


def test_round_trip_is_exact(tmp_path, unduloid_16):
    mesh, _ = unduloid_16
    path = tmp_path / "m.json"
    write_scmc_mesh(mesh, path)
    back = read_scmc_mesh(path)
    for name in ("vertices", "faces", "edges", "family", "gauss", "sphere_radius", "curvature_sign"):
        assert np.array_equal(getattr(back, name), getattr(mesh, name)), name
    assert back.t == mesh.t and back.scale == mesh.scale and back.units == mesh.units
    assert back.meta["solver"]["iterations"] == mesh.meta["solver"]["iterations"]
    assert not [p for p in tmp_path.iterdir() if p.name != "m.json"]   # no temporary left


def _corrupt(data: dict, what: str) -> dict:
    d = json.loads(json.dumps(data))
    if what == "missing":
        del d["gauss"]
    elif what == "length":
        d["sphere_radius"] = d["sphere_radius"][:-1]
    elif what == "nan":
        d["vertices"][3][1] = float("nan")
    elif what == "triangle":
        d["faces"][5] = d["faces"][5][:3]
    elif what == "family":
        d["edges"] = d["edges"][1:]
    elif what == "badfamily":
        d["edges"][0][2] = 3
    elif what == "orientation":
        d["faces"][0] = d["faces"][0][::-1]
    elif what == "format":
        d["format"] = "obj"
    elif what == "string":
        d["faces"][2][1] = "7"
    elif what == "bool":
        d["curvature_sign"][4] = True
    elif what == "version":
        d["version"] = True
    elif what == "huge":
        d["t"] = 10 ** 400
    elif what == "unused":
        d["vertices"].append([0.0, 0.0, 0.0])
        d["gauss"].append([0.0, 0.0, 1.0])
        d["sphere_radius"].append(1.0)
        d["curvature_sign"].append(1)
    elif what == "twice":
        d["faces"].append(d["faces"][0])
    return d


CASES = {"missing": "'gauss' is missing", "length": "'sphere_radius' has", "nan": "holds NaN",
         "triangle": "'faces' row 5", "family": "lacks face side", "badfamily": "family must be 1 or 2",
         "orientation": "oriented", "format": "'format'", "string": "'faces' row 2 must hold only integers",
         "bool": "'curvature_sign' row 4", "version": "'version'", "huge": "integer of 401 digits",
         "unused": "belongs to no face", "twice": "occurs twice"}


@pytest.mark.parametrize("what", sorted(CASES))
def test_check_rejects_malformed_files(tmp_path, unduloid_16, what):
    mesh, _ = unduloid_16
    data = _corrupt(mesh_to_json_dict(mesh), what)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    proc = run_cli("check", str(path))
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert CASES[what] in lines[0], lines[0]


def test_check_not_json(tmp_path):
    p = tmp_path / "x.json"
    p.write_text("{not json")
    proc = run_cli("check", str(p))
    assert proc.returncode == 2 and "not valid JSON" in proc.stderr
    p.write_text("[" * 100000)
    proc = run_cli("check", str(p))
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1
    assert run_cli("check", str(tmp_path / "none.json")).returncode == 2


def test_check_fails_with_exit_1_on_a_perturbed_mesh(tmp_path, unduloid_16):
    mesh, _ = unduloid_16
    X = mesh.vertices.copy()
    X[100, 2] += 1e-5
    write_scmc_mesh(replace(mesh, vertices=X), tmp_path / "p.json")
    proc = run_cli("check", str(tmp_path / "p.json"))
    assert proc.returncode == 1
    assert "FAIL" in proc.stdout and "check failed" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_generate_writes_mesh_and_preview(tmp_path):
    out = tmp_path / "u.json"
    proc = run_cli("generate", "unduloid", "--neck", "0.3", "--cells", "16", "16", "--step", "0.08",
                   "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    assert out.exists() and out.with_suffix(".png").stat().st_size > 10000
    mesh = read_scmc_mesh(out)
    meta = mesh.meta
    assert meta["source"]["neck"] == 0.3 and meta["source"]["cells"] == [16, 16]
    assert meta["solver"]["iterations"] <= 8 and meta["solver"]["residual"] <= 1e-12
    assert meta["deviation"]["max_over_span"] < 1e-3
    assert set(meta["timings_s"]) >= {"odcp_s", "layout_s", "total_s"}
    check = run_cli("check", str(out))
    assert check.returncode == 0 and "FAIL" not in check.stdout


@pytest.mark.parametrize("args,needle", [
    (["--neck", "0.5"], "neck"), (["--neck", "0"], "neck"), (["--neck", "-1"], "neck"),
    (["--cells", "0", "8"], "must be positive"), (["--cells", "-3", "8"], "must be positive"),
    (["--step", "0"], "positive"), (["--step", "-0.1"], "positive"), (["--step", "nan"], "positive"),
    (["--cells", "40", "8", "--t", "1.05"], "t = 1.05 "),
    (["--centre", "middle"], "expected a number"), (["--frobnicate"], "unrecognized"),
    (["--cells", "12", "80"], "wraps around"), (["--scale", "0"], "positive"),
    (["--scale", "1e308"], "scale must lie"), (["--cells", "1000", "1000"], "at most"),
    (["--step", "1e-300"], "step must be"), (["--neck", "0.4999999"], "fails its invariants"),
    (["--t", "1", "--sheet", "minus"], "fails its invariants"), (["--t", "inf"], "t must be")])
def test_generate_bad_input(tmp_path, args, needle):
    base = {"--neck": "0.3", "--cells": ["12", "8"], "--step": "0.1"}
    argv = ["generate", "unduloid"]
    keys = {a for a in args if a.startswith("--")}
    for k, v in base.items():
        if k not in keys:
            argv += [k, *(v if isinstance(v, list) else [v])]
    out = tmp_path / "o.json"
    proc = run_cli(*argv, *args, "-o", str(out))
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr and needle in proc.stderr
    assert len([ln for ln in proc.stderr.splitlines() if "error" in ln]) == 1
    assert list(tmp_path.iterdir()) == []


def test_refuses_special_and_clashing_outputs(tmp_path):
    base = ["generate", "unduloid", "--neck", "0.3", "--cells", "4", "4", "--step", "0.08", "-q"]
    p = run_cli(*base, "-o", "/dev/null")
    assert p.returncode == 2 and "not a regular file" in p.stderr
    p = run_cli(*base, "-o", str(tmp_path / "m.png"))
    assert p.returncode == 2 and ".png" in p.stderr
    (tmp_path / "m.png").mkdir()
    p = run_cli(*base, "-o", str(tmp_path / "m.json"))
    assert p.returncode == 2 and "not a regular file" in p.stderr
    assert [q.name for q in tmp_path.iterdir()] == ["m.png"]


def test_check_survives_degenerate_geometry(tmp_path, unduloid_16):
    mesh, _ = unduloid_16
    write_scmc_mesh(replace(mesh, vertices=np.zeros_like(mesh.vertices)), tmp_path / "z.json")
    p = run_cli("check", str(tmp_path / "z.json"))
    assert p.returncode == 1 and "Traceback" not in p.stderr and "Warning" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1


def test_help_and_version():
    proc = run_cli("--help")
    assert proc.returncode == 0 and "generate" in proc.stdout and "check" in proc.stdout
    assert run_cli("--version").stdout.startswith("scmc-fab ")
    for sub in (["generate", "--help"], ["generate", "unduloid", "--help"], ["generate", "trinoid", "--help"],
                ["generate", "noid", "--help"], ["generate", "mesh", "--help"], ["check", "--help"]):
        p = run_cli(*sub)
        assert p.returncode == 0 and "usage:" in p.stdout


def _sub_parsers(parser: argparse.ArgumentParser,
                 prog: str = "scmc-fab") -> list[tuple[str, argparse.ArgumentParser]]:
    """Every sub-command's parser below ``parser``, depth first, with its command line."""
    found = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                found += [(f"{prog} {name}", sub), *_sub_parsers(sub, f"{prog} {name}")]
    return found


def test_every_help_page_formats():
    # argparse expands "%" in help texts only when the page is printed: a bare "8 % of" is a
    # TypeError at --help time alone, so every page is formatted here, extensions' included
    pages = _sub_parsers(build_parser())
    names = {name for name, _ in pages}
    assert {"scmc-fab generate mesh", "scmc-fab inflate", "scmc-fab export", "scmc-fab nest"} <= names
    for name, sub in pages:
        assert sub.format_help().startswith("usage: " + name), name
