"""``scmc-fab analyse`` on the demo dome (half trinoid, scale 8 m): equilibrium, the two
solvers' agreement, the frame's geometry against the beam solids, the command's files and its
one-line refusals."""

from __future__ import annotations

import csv
import json
import shutil

import numpy as np
import pytest

from conftest import run_cli
from fabrication.analysis.engine import Pyfe3dSolver
from fabrication.analysis.gridshell import GridshellSizes, glass_weight, steel_weight
from fabrication.analysis.model import element_axes
from fabrication.analysis.reference import ReferenceSolver
from fabrication.analysis.run import analyse
from fabrication.analysis.sections import GRAVITY
from fabrication.analysis.outputs import report_section
from fabrication.analysis.study import AnalysisOptions, build
from scmc.codec import read_scmc_mesh

LOADS = {"self": 1.0, "snow": 0.8, "snow-half": 0.8}


def table_cells(page: str) -> list[list[str]]:
    """Rows of cell texts of every table in an HTML page, read with the standard parser."""
    from html.parser import HTMLParser

    class Cells(HTMLParser):
        def __init__(self):
            super().__init__()
            self.rows, self.inside = [], False

        def handle_starttag(self, tag, attrs):
            if tag == "tr":
                self.rows.append([])
            self.inside = tag in ("td", "th")

        def handle_endtag(self, tag):
            self.inside = False

        def handle_data(self, data):
            if self.inside and self.rows:
                self.rows[-1].append(data)

    parser = Cells()
    parser.feed(page)
    return parser.rows


@pytest.fixture(scope="module")
def dome_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("dome") / "d.json"
    done = run_cli("generate", "trinoid", "--half", "--scale", "8", "-o", str(path), "--no-preview")
    assert done.returncode == 0, done.stderr
    return path


@pytest.fixture(scope="module")
def analysed(dome_file, tmp_path_factory):
    """``scmc-fab analyse`` of the dome at its defaults (pictures too): the folder two tests
    read (the same command line gives the same files)."""
    out = tmp_path_factory.mktemp("analysed") / "ana"
    done = run_cli("analyse", str(dome_file), "-o", str(out), "-q")
    assert done.returncode == 0, done.stderr
    return out


@pytest.fixture(scope="module")
def dxf_export(dome_file, tmp_path_factory):
    """``scmc-fab export --formats dxf`` of the dome: the export folder (schedule.csv) that
    ``analyse --export`` reads. Read-only: a test that edits it edits a copy."""
    fab = tmp_path_factory.mktemp("export") / "fab"
    assert run_cli("export", str(dome_file), "--out", str(fab), "--formats", "dxf", "-q",
                   "--no-preview").returncode == 0
    return fab


@pytest.fixture(scope="module")
def solved(dome_file):
    mesh = read_scmc_mesh(dome_file)
    model, loads = build(mesh, AnalysisOptions(loads=LOADS))
    return mesh, model, {S.name: analyse(model, loads, 355e6, S(model))[0] for S in (Pyfe3dSolver, ReferenceSolver)}


def test_equilibrium(solved):
    """Reactions balance the applied load (1e-9 relative) and appear at supports only."""
    mesh, model, results = solved
    supported = np.zeros(model.n_nodes, bool)
    supported[list(model.restraints)] = True
    for r in results["pyfe3d"]:
        assert r.equilibrium() < 1e-9, r.name
        scale = np.abs(r.load).max()
        assert np.abs(r.reactions[~supported]).max() < 1e-9 * scale, r.name


def test_engines_agree(solved):
    """pyfe3d and the independent assembly: displacements and λ₁ within 1e-4."""
    _, _, results = solved
    for a, b in zip(results["pyfe3d"], results["scipy"]):
        assert np.abs(a.u - b.u).max() < 1e-4 * np.abs(b.u).max(), a.name
        if b.kind != "SLS":
            assert a.buckling[0] == pytest.approx(b.buckling[0], rel=1e-4), a.name
            assert a.buckling[0] > 1


def test_frame_is_the_beams_centroid_lines(solved, dome):
    """Each member lies H/2 from its M edge, parallel to it, in the beam plane of the solid
    (``fabrication.geometry.beam_prisms``): its y axis is normal to the beam-plane normal."""
    mesh, model, _ = solved
    d_mesh, shell = dome
    assert np.array_equal(d_mesh.edges, mesh.edges)
    V, X = mesh.vertices, model.nodes
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    u = (V[b] - V[a]) / np.linalg.norm(V[b] - V[a], axis=1)[:, None]
    off = X[a] - V[a]
    dist = np.linalg.norm(off - (off * u).sum(1)[:, None] * u, axis=1)
    assert dist == pytest.approx(model.sections.height / 2, rel=1e-9)
    R = element_axes(model)
    assert np.abs(np.cross(R[:, :, 0], u)).max() < 1e-9
    n = shell.beams.normal
    assert np.abs((R[:, :, 1] * n).sum(1)).max() < 1e-9
    assert np.abs(np.abs((R[:, :, 2] * n).sum(1)) - 1).max() < 1e-9


def test_self_weight_totals(solved, dome):
    """Steel ρ g Σ A L of the members; glass as the schedule's panel masses (2500 kg/m³)."""
    mesh, model, _ = solved
    _, shell = dome
    steel = -steel_weight(model)[0].reshape(-1, 6)[:, 2].sum()
    s = model.sections
    assert steel == pytest.approx(7850 * GRAVITY * float((s.area * model.lengths()).sum()), rel=1e-12)
    glass = -glass_weight(mesh, GridshellSizes()).reshape(-1, 6)[:, 2].sum()
    areas = sum(p.area_mm2 for p in shell.outlines) * 1e-6
    assert glass == pytest.approx(2500 * GRAVITY * 0.012 * areas, rel=1e-12)


def test_command_writes_its_files(dome_file, analysed, tmp_path):
    out = analysed
    data = json.loads((out / "analysis.json").read_text())
    assert data["check"]["displacement"] < 1e-4 and data["check"]["buckling"] < 1e-4
    names = [r["name"] for r in data["results"]]
    assert "ULS 1.35 G + 1.5 snow-half" in names and "SLS G + snow" in names
    for r in data["results"]:
        assert r["equilibrium"] < 1e-9
        assert np.sum(r["load_kN"]) == pytest.approx(-np.sum(r["reactions_kN"]), rel=1e-9)
    with open(out / "members.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 816 and rows[0]["member"] == "B0-F2"
    worst = max(float(row["U ULS 1.35 G + 1.5 snow"]) for row in rows)
    uls = next(r for r in data["results"] if r["name"] == "ULS 1.35 G + 1.5 snow")
    assert worst == pytest.approx(uls["max_utilisation"], rel=1e-9)
    with open(out / "nodes.csv", newline="") as fh:
        nodes = [row for row in csv.DictReader(fh) if row["result"] == "SLS G + snow-half"]
    assert len(nodes) == 433
    sls = next(r for r in data["results"] if r["name"] == "SLS G + snow-half")
    d = [np.linalg.norm([float(row[k]) for k in ("ux_mm", "uy_mm", "uz_mm")]) for row in nodes]
    assert max(d) == pytest.approx(sls["max_displacement_m"] * 1e3, rel=1e-9)
    assert sum(float(row["Rz_kN"]) for row in nodes) == pytest.approx(-sls["load_kN"][2], rel=1e-9)
    assert all(float(row["Rz_kN"]) == 0 for row in nodes if row["supported"] == "0")
    for name in ("deformed.png", "utilisation.png", "buckling.png", "report.html"):
        assert (out / name).stat().st_size > 10_000
    section = report_section(out)
    cells = table_cells(section)
    uls_row = next(row for row in cells if row and row[0] == "ULS 1.35 G + 1.5 snow")
    assert float(uls_row[3]) == pytest.approx(uls["max_utilisation"], rel=1e-5)
    assert float(uls_row[5]) == pytest.approx(uls["buckling_factors"][0], rel=1e-5)
    assert section.count("<img") == 3
    assert section.split("<h2>Structural analysis</h2>")[1].replace("h3>", "h2>") in \
        (out / "report.html").read_text()
    again = tmp_path / "again"
    assert run_cli("analyse", str(dome_file), "-o", str(again), "-q", "--no-pictures").returncode == 0
    assert (again / "members.csv").read_bytes() == (out / "members.csv").read_bytes()
    second = json.loads((again / "analysis.json").read_text())
    assert second["results"] == data["results"]


def test_export_folder_gives_the_schedules_frame(dome_file, dxf_export, tmp_path):
    """Sizes and masses read from the export's schedule: the beams' sections are the
    schedule's, and the load grows by the node connectors' weight and no more."""
    fab = dxf_export
    runs = {}
    for label, extra in (("mesh", ()), ("export", ("--export", str(fab)))):
        out = tmp_path / label
        done = run_cli("analyse", str(dome_file), "-o", str(out), "-q", "--no-pictures",
                       "--no-check", "--loads", "self", *extra)
        assert done.returncode == 0, done.stderr
        runs[label] = json.loads((out / "analysis.json").read_text())["results"][0]
    with open(fab / "schedule.csv", newline="") as fh:
        schedule = list(csv.DictReader(fh))
    with open(tmp_path / "export" / "members.csv", newline="") as fh:
        members = {row["member"]: row for row in csv.DictReader(fh)}
    for row in (r for r in schedule if r["kind"] == "beam"):
        assert float(members[row["id"]]["height_m"]) == pytest.approx(float(row["height_m"]), rel=1e-9)
    nodes = sum(float(r["mass_kg"]) for r in schedule if r["kind"] == "node")
    grown = runs["mesh"]["load_kN"][2] - runs["export"]["load_kN"][2]
    assert grown == pytest.approx(nodes * GRAVITY / 1e3, rel=1e-6)


def one_line_error(done, pattern: str) -> None:
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("scmc-fab: error: "), done.stderr
    assert pattern in lines[0], lines[0]


def test_refusals(dome_file, dxf_export, tmp_path):
    one = tmp_path / "one.csv"
    one.write_text("node,dirs\n0,pinned\n")
    one_line_error(run_cli("analyse", str(dome_file), "-q", "-o", str(tmp_path / "a"), "--supports",
                           f"nodes:{one}"), "supports leave a mechanism")
    every = tmp_path / "every.csv"
    every.write_text("".join(f"{v},xyz\n" for v in range(433)))
    one_line_error(run_cli("analyse", str(dome_file), "-q", "-o", str(tmp_path / "b"), "--supports",
                           f"nodes:{every}", "--loads", "snow:0.8"), "load case snow loads nothing")
    one_line_error(run_cli("analyse", str(dome_file), "-q", "-o", str(tmp_path / "c"), "--loads",
                           "snow:0"), "puts no load")
    for args, words in ((("--loads", "snow:1e308"), "is not a snow load"),
                        (("--supports", "nodes:"), "needs the supports file"),
                        (("--supports", f"nodes:{tmp_path}"), "is a folder, not a regular file"),
                        (("--export", str(tmp_path)), "not an export folder (no schedule.csv"),
                        (("--steel", "S999"), "unknown steel grade")):
        one_line_error(run_cli("analyse", str(dome_file), "-q", "-o", str(tmp_path / "e"), *args), words)
    fab = shutil.copytree(dxf_export, tmp_path / "fab", symlinks=True)
    text = (fab / "schedule.csv").read_text().splitlines()
    head = text[0].split(",")
    row = text[1].split(",")
    row[head.index("height_m")] = "0"
    (fab / "schedule.csv").write_text("\n".join([text[0], ",".join(row), *text[2:]]) + "\n")
    one_line_error(run_cli("analyse", str(dome_file), "-q", "-o", str(tmp_path / "d"), "--export",
                           str(fab)), "member 0 has a zero section")
    assert not any((tmp_path / x).exists() for x in "abcde")


def half_with_mirror(mesh):
    """The part y ≥ 0 of the dome (symmetric about y = 0), its cut declared a mirror plane."""
    from scmc.scmc_mesh import SCMCMesh

    keep = mesh.vertices[:, 1] >= -1e-9
    index = np.cumsum(keep) - 1
    faces, edges = keep[mesh.faces].all(1), keep[mesh.edges].all(1)
    half = SCMCMesh(vertices=mesh.vertices[keep], faces=index[mesh.faces[faces]],
                    edges=index[mesh.edges[edges]], family=mesh.family[edges],
                    gauss=mesh.gauss[keep], sphere_radius=mesh.sphere_radius[keep],
                    curvature_sign=mesh.curvature_sign[keep], t=mesh.t, scale=mesh.scale,
                    units=mesh.units,
                    meta={**mesh.meta, "mirror_planes": [{"normal": [0, 1, 0], "offset": 0.0}]})
    return half, keep


@pytest.mark.parametrize("supports", ["wires", "planes"])
def test_mirror_plane_gives_the_whole(dome_file, supports):
    """Half the dome with its cut as a mirror plane (members in the plane at half section)
    answers as the whole dome under the symmetric loads: same displacements, half the load,
    and λ₁ of the half is a buckling factor of the whole (its first symmetric mode)."""
    mesh = read_scmc_mesh(dome_file)
    half, keep = half_with_mirror(mesh)
    whole, loads = build(mesh, AnalysisOptions(loads=LOADS, supports=supports))
    part, part_loads = build(half, AnalysisOptions(loads=LOADS, supports=supports))
    full = analyse(whole, loads, 355e6, ReferenceSolver(whole), modes=6)[0]
    for S in (Pyfe3dSolver, ReferenceSolver):
        for a, b in zip(full, analyse(part, part_loads, 355e6, S(part))[0]):
            u = a.u.reshape(-1, 6)[keep].ravel()
            assert np.abs(u - b.u).max() < 1e-9 * np.abs(u).max(), (S.name, a.name)
            assert b.load.sum() == pytest.approx(a.load.sum() / 2, rel=1e-12)
            if b.kind != "SLS":
                assert np.min(np.abs(a.buckling / b.buckling[0] - 1)) < 1e-6, (S.name, a.name)


def test_planes_supports_slide_in_the_end_planes(dome_file):
    """``planes``: ground nodes pinned; a node on an end plane is held normal to it only, so
    its reaction is along the plane's normal."""
    mesh = read_scmc_mesh(dome_file)
    model, loads = build(mesh, AnalysisOptions(loads={"self": 1.0}, supports="planes"))
    r = analyse(model, loads, 355e6, ReferenceSolver(model), modes=1)[0][0]
    ends = [(np.array(p["normal"]), p["offset"]) for p in mesh.meta["end_planes"]]
    sliding = 0
    for v, restraint in model.restraints.items():
        if len(restraint.translations) == 1:
            n = restraint.translations[0]
            assert any(abs(n @ e - 1) < 1e-12 and abs(mesh.vertices[v] @ e - d) < 1e-6 for e, d in ends)
            R = r.reactions[v, :3]
            assert np.linalg.norm(np.cross(R, n)) < 1e-9 * np.abs(r.reactions).max()
            sliding += 1
        else:
            assert abs(mesh.vertices[v, 2] - mesh.vertices[:, 2].min()) < 1e-6
    assert sliding > 0


def test_millimetre_mesh_gives_the_same_answer(dome_file, tmp_path):
    """The same dome written in millimetres: the frame is built in metres either way."""
    path = tmp_path / "mm.json"
    assert run_cli("generate", "trinoid", "--half", "--scale", "8000", "--units", "mm", "-o",
                   str(path), "--no-preview").returncode == 0
    out = {}
    for label, f in (("m", dome_file), ("mm", path)):
        model, loads = build(read_scmc_mesh(f), AnalysisOptions(loads=LOADS))
        out[label] = analyse(model, loads, 355e6, ReferenceSolver(model), modes=1)[0]
    for a, b in zip(out["m"], out["mm"]):
        assert np.abs(a.u - b.u).max() < 1e-9 * np.abs(a.u).max(), a.name
        assert b.utilisation.max() == pytest.approx(a.utilisation.max(), rel=1e-9)
        if a.kind != "SLS":
            assert b.buckling[0] == pytest.approx(a.buckling[0], rel=1e-9)


def test_hostile_values_keep_the_error_contract(tmp_path):
    """Values that once overflowed, underflowed or blocked: one line, no traceback or warning,
    nothing written (the contract of ``tests/reliability_support.py``)."""
    import os

    from reliability_support import assert_contract, write_small_mesh
    from reliability_support import run_cli as run

    mesh = write_small_mesh(tmp_path / "m.json")
    os.mkfifo(tmp_path / "fifo.csv")
    for args in (("--loads", "snow:1e308"), ("--loads", "snow-half:1e-320"), ("--loads", "snow:1e-300"),
                 ("--supports", "nodes:"), ("--supports", "nodes:fifo.csv"), ("--export", ""),
                 ("--beam-width", "1e308"), ("--beam-height", "1e-320"), ("--modes", "100000")):
        done = run("analyse", str(mesh), "-o", "out", *args, cwd=tmp_path, timeout=60)
        assert_contract(done, 2)
        assert not (tmp_path / "out").exists()


def test_supports_file_as_the_wires(dome_file, tmp_path):
    """A supports file pinning every boundary node (``xyz``, ``pinned``) is the ``wires``
    model; clamping them (``fixed``, ``xyzXYZ``) only stiffens it."""
    mesh = read_scmc_mesh(dome_file)
    boundary = np.flatnonzero(mesh.combinatorics.is_boundary_vertex)
    pinned = tmp_path / "pinned.csv"
    pinned.write_text("node,dirs\n" + "".join(f"{v},{'xyz' if k % 2 else 'pinned'}\n"
                                              for k, v in enumerate(boundary)))
    fixed = tmp_path / "fixed.csv"
    fixed.write_text("".join(f"{v},{'xyzXYZ' if k % 2 else 'fixed'}\n" for k, v in enumerate(boundary)))
    runs = {}
    for label, supports in (("wires", "wires"), ("pinned", f"nodes:{pinned}"), ("fixed", f"nodes:{fixed}")):
        model, loads = build(mesh, AnalysisOptions(loads={"self": 1.0}, supports=supports))
        runs[label] = analyse(model, loads, 355e6, ReferenceSolver(model), modes=1)[0][0]
    assert np.abs(runs["pinned"].u - runs["wires"].u).max() < 1e-12 * np.abs(runs["wires"].u).max()
    assert runs["fixed"].deflection.max() < runs["wires"].deflection.max()
    assert runs["fixed"].buckling[0] > runs["wires"].buckling[0]


def test_export_report_shows_the_analysis(dome_file, analysed, tmp_path):
    """`export --analysis DIR` puts the analysis section into report.html: its ULS figures are
    those of analysis.json, read back from the page's table; a folder without analysis.json is
    refused in one line."""
    ana = analysed
    data = json.loads((ana / "analysis.json").read_text())
    uls = next(r for r in data["results"] if r["name"] == "ULS 1.35 G + 1.5 snow")
    fab = tmp_path / "fab"
    done = run_cli("export", str(dome_file), "--out", str(fab), "--formats", "report", "--analysis",
                   str(ana), "--no-preview", "-q")
    assert done.returncode == 0, done.stderr
    page = (fab / "report.html").read_text()
    assert "<h2>Structural analysis</h2>" in page
    row = next(r for r in table_cells(page) if r and r[0] == "ULS 1.35 G + 1.5 snow")
    assert float(row[3]) == pytest.approx(uls["max_utilisation"], rel=1e-5)
    bad = run_cli("export", str(dome_file), "--out", str(tmp_path / "fab2"), "--formats", "report",
                  "--analysis", str(tmp_path), "-q")
    assert bad.returncode == 2 and "no analysis.json" in bad.stderr and bad.stderr.count("\n") == 1
