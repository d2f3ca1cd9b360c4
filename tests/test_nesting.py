"""Nesting: valid layouts (no overlap, inside the trim, each panel once, congruent, unflipped),
file outputs that re-read to the same parts, bad input, and nothing half-written."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import ezdxf
import numpy as np
import pytest
from shapely.geometry import Polygon

from conftest import run_cli
from scmc.routes import NoidSpec, Options, UnduloidSpec, generate
from scmc.errors import SCMCError
from fabrication.nesting import (NestingOptions, Sheet, layout_problems, make_part,
                                 nest_panels, read_outline_csv, read_panel_folder,
                                 shelf_nest, write_nesting)
from fabrication.nesting.model import Placement

SHEET = Sheet(6000.0, 3210.0, 20.0)
FAST = dict(time_limit=20.0, evaluations=1500)


def convex_quads(n: int, seed: int = 0, lo: float = 600.0, hi: float = 1100.0) -> list:
    """Random convex quads, lo..hi mm across (stand-ins for gridshell panels)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        w, h = rng.uniform(lo, hi, 2)
        p = np.array([[0, 0], [w, 0], [w, h], [0, h]]) + rng.uniform(-0.15, 0.15, (4, 2)) * [w, h]
        poly = Polygon(p)
        if poly.is_valid and abs(poly.convex_hull.area - poly.area) < 1e-6 * poly.area:
            out.append(p + rng.uniform(-5000, 5000, 2))  # outlines come in their own frames
    return out


@pytest.fixture(scope="module")
def parts():
    return [make_part(f"P{i}", q) for i, q in enumerate(convex_quads(40))]


@pytest.fixture(scope="module")
def nested(parts):
    return nest_panels(parts, SHEET, NestingOptions(**FAST))


# ---------------------------------------------------------------- independent layout checks

def edge_lengths(pts: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1)


def signed_area(pts: np.ndarray) -> float:
    x, y = pts[:, 0], pts[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def assert_valid(outlines: dict[str, list[tuple[int, np.ndarray]]], originals: dict,
                 sheet: Sheet, spacing: float, mirror_ok: bool = False) -> None:
    """``outlines``: panel → [(sheet, placed points)], checked against ``originals``."""
    assert sorted(outlines) == sorted(originals), "every panel placed"
    per_sheet: dict[int, list[tuple[str, Polygon]]] = {}
    for name, copies in outlines.items():
        assert len(copies) == 1, f"{name} placed {len(copies)} times"
        index, pts = copies[0]
        orig = originals[name]
        assert (pts[:, 0] >= sheet.trim - 1e-3).all() and (pts[:, 1] >= sheet.trim - 1e-3).all()
        assert (pts[:, 0] <= sheet.length - sheet.trim + 1e-3).all()
        assert (pts[:, 1] <= sheet.height - sheet.trim + 1e-3).all()
        assert abs(signed_area(pts)) == pytest.approx(abs(signed_area(orig)), rel=1e-9)
        assert_same_edges(pts, orig, name)
        if not mirror_ok:
            assert signed_area(pts) * signed_area(orig) > 0, f"{name} is mirrored"
        per_sheet.setdefault(index, []).append((name, Polygon(pts)))
    for index, polys in per_sheet.items():
        # Only pairs whose boxes come within the spacing can be too close.
        box = np.array([p.bounds for _, p in polys])
        near = ((box[:, None, 0] <= box[None, :, 2] + spacing) &
                (box[None, :, 0] <= box[:, None, 2] + spacing) &
                (box[:, None, 1] <= box[None, :, 3] + spacing) &
                (box[None, :, 1] <= box[:, None, 3] + spacing))
        for i, j in zip(*np.nonzero(np.triu(near, k=1))):
            (na, a), (nb, b) = polys[i], polys[j]
            assert a.distance(b) >= spacing - 1e-3, f"{na} and {nb} on sheet {index}"


def assert_same_edges(pts: np.ndarray, orig: np.ndarray, name: str) -> None:
    """Same cyclic sequence of edge lengths, read either way round (congruent outline)."""
    a, b = edge_lengths(pts), edge_lengths(orig)
    assert len(a) == len(b), name
    shifts = [np.roll(a, k) for k in range(len(a))]
    back = [np.roll(edge_lengths(pts[::-1]), k) for k in range(len(a))]
    assert any(np.allclose(s, b, atol=1e-6) for s in shifts + back), f"{name} edges differ"


def outlines_of(result) -> dict[str, list[tuple[int, np.ndarray]]]:
    out: dict[str, list] = {}
    for p in result.placements:
        out.setdefault(p.part, []).append((p.sheet, result.placed_outline(p)))
    return out


# ---------------------------------------------------------------- layouts

def test_sparrow_layout_is_valid(parts, nested):
    originals = {p.name: p.outline for p in parts}
    assert_valid(outlines_of(nested), originals, SHEET, 10.0)
    assert layout_problems(nested) == []
    # 1.67 sheets of panels up to 1.2 m²: the area bound (2) would need 84 % on both sheets,
    # the shelf layout takes 3; the fixed budget makes 3 the one outcome on any machine.
    assert (nested.lower_bound, nested.n_sheets) == (2, 3), nested.summary()


def test_baseline_layout_is_valid_and_not_better(parts, nested):
    base = shelf_nest(parts, SHEET, NestingOptions(**FAST))
    assert_valid(outlines_of(base), {p.name: p.outline for p in parts}, SHEET, 10.0)
    assert nested.n_sheets <= base.n_sheets


def test_validator_catches_overlap_outside_and_missing(nested):
    import copy
    bad = copy.deepcopy(nested)
    first, second = bad.sheets[0].placements[:2]
    bad.sheets[0].placements[1] = Placement(second.part, 0, first.rotation, False,
                                            first.x + 3.0, first.y)
    bad.sheets[0].placements.append(Placement(first.part, 0, 0.0, False, -9000.0, 0.0))
    del bad.sheets[-1].placements[-1]
    text = " | ".join(layout_problems(bad, limit=100))
    assert "apart" in text and "leaves the trimmed area" in text
    assert "placed 2 times" in text and "is not placed" in text



@pytest.mark.parametrize("rotations,angle", [("none", 90.0), ("none", 1.0), ("90", 45.0)])
def test_validator_catches_forbidden_rotation(nested, rotations, angle):
    import copy
    from dataclasses import replace

    bad = copy.deepcopy(nested)
    bad.options = replace(bad.options, rotations=rotations)
    for layout in bad.sheets:
        layout.placements = [replace(p, rotation=0.0) for p in layout.placements]
    first = bad.sheets[0].placements[0]
    bad.sheets[0].placements[0] = replace(first, rotation=angle)
    turned = [t for t in layout_problems(bad, limit=1000) if "is turned" in t]
    assert len(turned) == 1 and turned[0].startswith(f"panel {first.part} is turned")


@pytest.mark.parametrize("rotations,step", [("none", 360.0), ("90", 90.0)])
def test_rotation_modes(parts, rotations, step):
    few = parts[:12]
    res = nest_panels(few, SHEET, NestingOptions(rotations=rotations, **FAST))
    assert_valid(outlines_of(res), {p.name: p.outline for p in few}, SHEET, 10.0)
    for p in res.placements:
        r = p.rotation % step
        assert min(r, step - r) < 1e-6, (p.part, p.rotation)


def test_spacing_and_tall_sheet_are_honoured(parts):
    few = parts[:10]
    sheet = Sheet(2500.0, 4000.0, 35.0)   # taller than long: the strip runs along y
    res = nest_panels(few, sheet, NestingOptions(spacing=40.0, **FAST))
    assert_valid(outlines_of(res), {p.name: p.outline for p in few}, sheet, 40.0)


def test_duplicates_rejected_and_clockwise_parts_accepted(parts):
    from fabrication.nesting import Part

    with pytest.raises(SCMCError, match="P0 appears twice"):
        nest_panels([parts[0], parts[1], parts[0]], SHEET, NestingOptions(**FAST))
    cw = [Part(p.name, p.outline[::-1].copy()) for p in parts[:6]]
    res = nest_panels(cw, SHEET, NestingOptions(allow_mirror=True, **FAST))
    assert_valid(outlines_of(res), {p.name: p.outline[::-1] for p in cw}, SHEET, 10.0)
    given = {p.name: p.outline for p in cw}
    for p in res.placements:
        # The placement maps the outline as given (a rigid motion, no flip) onto the sheet.
        assert np.linalg.det(p.matrix) > 0 and not p.mirrored
        assert np.allclose(p.apply(given[p.part])[::-1], res.placed_outline(p))


def test_same_seed_same_layout(parts):
    few = parts[:14]
    opts = NestingOptions(seed=7, time_limit=60.0, evaluations=1000)
    a, b = nest_panels(few, SHEET, opts), nest_panels(few, SHEET, opts)
    key = lambda r: sorted((p.part, p.sheet, round(p.x, 6), round(p.y, 6), round(p.rotation, 6))
                           for p in r.placements)
    assert key(a) == key(b)


def test_default_dome_nests_within_three_of_the_area_bound():
    """The half trinoid dome of ``make demo-dome``, at the default options: 21
    sheets against an area bound of 18 and a shelf baseline of 24 (19 would need 90.6 % on
    every sheet, more than a single strip of all its panels reaches: 89 %, see
    benchmarks/nesting.py --strip). The budget comes from the job alone and the outlines are
    rounded to 1e-6 mm, so this is the layout on any machine, idle or loaded, whatever BLAS
    kernels computed the mesh (the same with OpenBLAS' Zen and SkylakeX ones), as long as the
    time limit does not bind."""
    from fabrication.panels import panel_outlines

    mesh = generate(NoidSpec(half=True), Options(scale=8.0)).mesh
    dome = [make_part(p.name, p.outline_mm) for p in panel_outlines(mesh, joint=0.02)]
    res = nest_panels(dome, SHEET, NestingOptions())
    assert res.reproducible and not res.diagnostics, res.diagnostics
    assert_valid(outlines_of(res), {p.name: p.outline for p in dome}, SHEET, 10.0)
    assert res.lower_bound == 18 and shelf_nest(dome, SHEET).n_sheets == 24
    assert res.n_sheets == 21, res.summary()
    assert res.utilisation > 0.81


def test_outlines_that_differ_in_their_last_bits_nest_the_same():
    """A machine's BLAS kernels change a mesh's last bits; the nesting rounds them away."""
    import fabrication.panels as panels_mod

    mesh = generate(UnduloidSpec(0.3, (6, 4), 0.1), Options(scale=10)).mesh
    outl = [(p.name, np.asarray(p.outline_mm, float)) for p in panels_mod.panel_outlines(mesh, joint=0.02)]
    rng = np.random.default_rng(7)
    opts = NestingOptions(time_limit=30.0, evaluations=4000)
    a = nest_panels([make_part(n, o) for n, o in outl], SHEET, opts)
    b = nest_panels([make_part(n, o * (1 + 2e-16 * rng.standard_normal(o.shape))) for n, o in outl],
                    SHEET, opts)
    assert a.placements == b.placements          # the same sheets, rotations and offsets, bit for bit


def test_unduloid_gridshell_meets_bounds():
    import fabrication.panels as panels_mod

    mesh = generate(UnduloidSpec(0.3, (12, 8), 0.1), Options(scale=10)).mesh
    gparts = [make_part(p.name, p.outline_mm) for p in panels_mod.panel_outlines(mesh, joint=0.02)]
    res = nest_panels(gparts, SHEET, NestingOptions(time_limit=30.0, evaluations=8000))
    base = shelf_nest(gparts, SHEET)
    assert_valid(outlines_of(res), {p.name: p.outline for p in gparts}, SHEET, 10.0)
    assert res.n_sheets == base.n_sheets == res.lower_bound == 3, res.summary()  # the area bound


def test_thousand_panels_within_time_limit():
    """The time limit is a safety cap that holds on a large job."""
    many = [make_part(f"P{i}", q) for i, q in enumerate(convex_quads(1000, seed=3, lo=300, hi=420))]
    limit = 15.0
    res = nest_panels(many, SHEET, NestingOptions(time_limit=limit))
    # The limit bounds the search; what follows it (the running solves stop, shelf layouts for
    # the sheets left, the final shelf comparison) is a few seconds of plain Python, more on
    # a machine shared with other work.
    assert res.elapsed <= 2 * limit, res.elapsed
    # its budget needs about a minute on one idle core: the cap binds and says so
    assert not res.reproducible and "not reproducible" in res.diagnostics[-1]
    assert_valid(outlines_of(res), {p.name: p.outline for p in many}, SHEET, 10.0)
    assert res.n_sheets <= shelf_nest(many, SHEET).n_sheets


def test_cli_on_mesh(tmp_path):
    from scmc.codec import write_scmc_mesh

    mesh = generate(UnduloidSpec(0.3, (6, 4), 0.1), Options(scale=10)).mesh
    write_scmc_mesh(mesh, tmp_path / "m.json")
    res = run_cli("nest", str(tmp_path / "m.json"), "--time-limit", "10", "--rotations", "90")
    assert res.returncode == 0, res.stderr
    rows = list(csv.DictReader(open(tmp_path / "m_nesting" / "nesting.csv")))
    assert sorted(r["panel"] for r in rows) == sorted(f"P{f}" for f in range(len(mesh.faces)))
    assert all(r["mirrored"] == "no" for r in rows)


def test_mesh_in_millimetres_gets_the_metre_joint(tmp_path):
    """The default joint is 0.02 m whatever the mesh's units, not 0.02 mesh units."""
    from dataclasses import replace

    from fabrication.panels import panel_outlines
    from scmc.codec import write_scmc_mesh

    mesh = generate(UnduloidSpec(0.3, (6, 4), 0.1), Options(scale=10)).mesh
    mm = replace(mesh, vertices=mesh.vertices * 1000, scale=mesh.scale * 1000,
                 sphere_radius=mesh.sphere_radius * 1000, units="mm")
    for a, b in zip(panel_outlines(mesh), panel_outlines(mm)):
        assert np.allclose(a.outline_mm, b.outline_mm, atol=1e-6)
    write_scmc_mesh(mm, tmp_path / "mm.json")
    res = run_cli("nest", str(tmp_path / "mm.json"), "--time-limit", "5", "--evaluations", "300",
                  "--method", "shelf", "--no-preview", "-q")
    assert res.returncode == 0, res.stderr
    with open(tmp_path / "mm_nesting" / "nesting.csv", newline="") as fh:
        rows = {r["panel"]: float(r["area_mm2"]) for r in csv.DictReader(fh)}
    assert rows == pytest.approx({p.name: p.area_mm2 for p in panel_outlines(mesh)}, rel=1e-6)


# ---------------------------------------------------------------- files

def read_sheet_dxfs(folder: Path) -> dict[str, list[tuple[int, np.ndarray]]]:
    """Panel → [(sheet, CUT outline)], pairing each outline with the LABEL inside it."""
    out: dict[str, list] = {}
    for f in sorted((folder / "sheets").glob("S*.dxf")):
        doc = ezdxf.readfile(f)
        assert doc.header["$INSUNITS"] == 4 and doc.dxfversion == "AC1024"
        msp = doc.modelspace()
        border = msp.query('LWPOLYLINE[layer=="SHEET"]')
        assert len(border) == 1 and border[0].closed
        cuts = [np.array([(x, y) for x, y, *_ in e.get_points()]) for e in
                msp.query('LWPOLYLINE[layer=="CUT"]') if e.closed]
        labels = msp.query('TEXT[layer=="LABEL"]')
        assert len(cuts) == len(labels) == len(msp.query('LWPOLYLINE[layer=="CUT"]'))
        index = int(f.stem[1:]) - 1
        for t in labels:
            spot = t.dxf.align_point
            inside = [c for c in cuts if Polygon(c).contains(
                Polygon([(spot.x, spot.y), (spot.x + 1e-3, spot.y), (spot.x, spot.y + 1e-3)]))]
            assert len(inside) == 1, t.dxf.text
            out.setdefault(t.dxf.text, []).append((index, inside[0]))
    return out


def test_outputs_reread_to_the_same_parts(tmp_path, parts, nested):
    out = write_nesting(nested, tmp_path / "nest")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["nest"]   # no temporary left
    assert (out / "nesting.png").stat().st_size > 1000
    originals = {p.name: p.outline for p in parts}
    assert_valid(read_sheet_dxfs(out), originals, SHEET, 10.0)
    rows = list(csv.DictReader(open(out / "nesting.csv")))
    assert sorted(r["panel"] for r in rows) == sorted(originals)
    dxf = read_sheet_dxfs(out)
    for r in rows:
        p = Placement(r["panel"], int(r["sheet"][1:]) - 1, float(r["rotation_deg"]),
                      r["mirrored"] == "yes", float(r["x_mm"]), float(r["y_mm"]))
        placed = p.apply(originals[p.part])
        sheet_index, cut = dxf[p.part][0]
        assert sheet_index == p.sheet
        # Same vertex set (the file may start the loop elsewhere).
        d = np.linalg.norm(placed[:, None, :] - cut[None, :, :], axis=2).min(axis=1)
        assert d.max() < 1e-3, p.part


def write_dxf_outline(path: Path, pts, layer: str = "CUT", closed: bool = True) -> None:
    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = 4
    doc.modelspace().add_lwpolyline([tuple(map(float, q)) for q in pts], close=closed,
                                    dxfattribs={"layer": layer})
    doc.saveas(path)


@pytest.fixture
def export_dir(tmp_path, parts):
    folder = tmp_path / "export"
    (folder / "panels").mkdir(parents=True)
    for p in parts[:8]:
        write_dxf_outline(folder / "panels" / f"{p.name}.dxf", p.outline)
    return folder


def test_panel_folder_and_csv_read_back(tmp_path, parts, export_dir):
    got = read_panel_folder(export_dir)
    assert [p.name for p in got] == sorted((p.name for p in parts[:8]), key=lambda n: int(n[1:]))
    for p in got:
        assert np.allclose(p.outline, next(q.outline for q in parts if q.name == p.name))
    csv_path = tmp_path / "outlines.csv"
    with open(csv_path, "w") as fh:
        fh.write("panel,x_mm,y_mm\n")
        for p in parts[:5]:
            fh.writelines(f"{p.name},{x},{y}\n" for x, y in p.outline[::-1])  # clockwise
    back = read_outline_csv(csv_path)
    assert [p.name for p in back] == [p.name for p in parts[:5]]
    assert all(b.area == pytest.approx(p.area) for b, p in zip(back, parts))


def test_large_panel_folder_read_in_two_processes(tmp_path, monkeypatch):
    """From ``SPLIT_READ_FILES`` files on a forked process reads the second half: the parts
    come back in order, and a bad file gives the error a reading in order meets first."""
    from fabrication.nesting import inputs

    quads = convex_quads(70, seed=3)
    folder = tmp_path / "panels"
    folder.mkdir()
    for i, q in enumerate(quads):
        write_dxf_outline(folder / f"P{i}.dxf", q)
    assert len(quads) >= inputs.SPLIT_READ_FILES
    got = read_panel_folder(tmp_path)
    assert [p.name for p in got] == [f"P{i}" for i in range(70)]
    for p, q in zip(got, quads):
        assert p.area == pytest.approx(make_part("q", q).area, rel=1e-12)
    # one bad file in each half: the first half's is named; with the second's alone, it is
    (folder / "P60.dxf").write_text("not a dxf")
    with pytest.raises(SCMCError, match=r"P60\.dxf: not a readable DXF \(no DXF header\)$"):
        read_panel_folder(tmp_path)
    write_dxf_outline(folder / "P10.dxf", quads[10], layer="MARK")
    with pytest.raises(SCMCError, match=r"P10\.dxf: expected one LWPOLYLINE"):
        read_panel_folder(tmp_path)
    monkeypatch.setattr(inputs, "SPLIT_READ_FILES", 10_000)   # one process, in order
    with pytest.raises(SCMCError, match=r"P10\.dxf: expected one LWPOLYLINE"):
        read_panel_folder(tmp_path)


def test_cli_on_export_folder(export_dir):
    res = run_cli("nest", str(export_dir), "--time-limit", "10", "--evaluations", "1500", "-q")
    assert res.returncode == 0, res.stderr
    assert "sheet(s)" in res.stdout and "area lower bound" in res.stdout
    out = export_dir / "nesting"
    assert len(list((out / "sheets").glob("S*.dxf"))) >= 1
    assert len(list(csv.DictReader(open(out / "nesting.csv")))) == 8


def test_cli_sheet_dxfs_are_reproducible(export_dir, tmp_path):
    """Two runs on the same input write the same sheet DXFs byte for byte (no dates, GUIDs)."""
    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        res = run_cli("nest", str(export_dir), "--time-limit", "5", "--evaluations", "300",
                      "--no-preview", "-q", "--out", str(out))
        assert res.returncode == 0, res.stderr
    names = sorted(f.name for f in (outs[0] / "sheets").glob("*.dxf"))
    assert names and names == sorted(f.name for f in (outs[1] / "sheets").glob("*.dxf"))
    for name in names:
        assert (outs[0] / "sheets" / name).read_bytes() == (outs[1] / "sheets" / name).read_bytes()


# ---------------------------------------------------------------- bad input

def test_panel_larger_than_sheet_is_named(parts):
    big = make_part("P999", [(0, 0), (7000, 0), (7000, 3500), (0, 3500)])
    with pytest.raises(SCMCError, match="P999"):
        nest_panels(parts[:3] + [big], SHEET, NestingOptions(**FAST))


@pytest.mark.parametrize("sheet,opts,needle", [
    (Sheet(6000, 3210, 1700), {}, "trim"),
    (Sheet(6000, 3210, -5), {}, "trim"),
    (SHEET, {"spacing": 3200.0}, "spacing"),
    (SHEET, {"spacing": -1.0}, "spacing"),
    (SHEET, {"rotations": "45"}, "rotations"),
])
def test_infeasible_parameters(parts, sheet, opts, needle):
    with pytest.raises(SCMCError, match=needle):
        nest_panels(parts[:3], sheet, NestingOptions(**{**FAST, **opts}))


@pytest.mark.parametrize("pts,needle", [
    ([(0, 0), (100, 0)], "fewer than 3"),
    ([(0, 0), (100, 100), (100, 0), (0, 100)], "self-intersecting"),
    ([(0, 0), (100, 0), (200, 0)], "zero area"),
    ([(0, 0), (100, math.nan), (0, 100)], "non-finite"),
])
def test_malformed_outlines(pts, needle):
    with pytest.raises(SCMCError, match=needle):
        make_part("P5", pts)


def _one_line_error(res, *needles: str) -> None:
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr
    lines = [ln for ln in res.stderr.splitlines() if "error" in ln]
    assert len(lines) == 1 and lines[0].startswith("scmc-fab"), res.stderr
    for n in needles:
        assert n in lines[0], lines[0]


@pytest.mark.parametrize("case", ["open", "selfcross", "layer", "big", "trim", "spacing"])
def test_cli_bad_input_writes_nothing(tmp_path, parts, case):
    folder = tmp_path / "export"
    (folder / "panels").mkdir(parents=True)
    for p in parts[:3]:
        write_dxf_outline(folder / "panels" / f"{p.name}.dxf", p.outline)
    extra: list[str] = []
    needle = "P7"
    bad = folder / "panels" / "P7.dxf"
    if case == "open":
        write_dxf_outline(bad, parts[5].outline, closed=False)
    elif case == "selfcross":
        write_dxf_outline(bad, [(0, 0), (500, 500), (500, 0), (0, 500)])
    elif case == "layer":
        write_dxf_outline(bad, parts[5].outline, layer="0")
    elif case == "big":
        write_dxf_outline(bad, [(0, 0), (8000, 0), (8000, 4000), (0, 4000)])
    elif case == "trim":
        extra, needle = ["--trim", "1700"], "trim"
    else:
        extra, needle = ["--spacing", "5000"], "spacing"
    out = tmp_path / "nest"
    res = run_cli("nest", str(folder), "--out", str(out), "--time-limit", "5", *extra)
    _one_line_error(res, needle)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["export"], "nothing written"


def test_cli_bad_csv_and_sheet(tmp_path):
    bad = tmp_path / "o.csv"
    bad.write_text("panel,x_mm,y_mm\nA,0,0\nA,1,zz\n")
    _one_line_error(run_cli("nest", str(bad)), "o.csv:3")
    _one_line_error(run_cli("nest", str(bad), "--sheet", "6000by3210"), "LENGTHxHEIGHT")
    _one_line_error(run_cli("nest", str(tmp_path / "missing")), "no such file")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.csv"]


def test_failed_write_keeps_old_output(tmp_path, nested, monkeypatch):
    import fabrication.nesting.outputs as outputs

    out = write_nesting(nested, tmp_path / "nest")
    before = (out / "nesting.csv").read_text()

    def boom(*_a, **_k):
        raise SCMCError("disk full")

    monkeypatch.setattr(outputs, "draw_nesting", boom)
    with pytest.raises(SCMCError):
        write_nesting(nested, out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["nest"]
    assert (out / "nesting.csv").read_text() == before


def test_time_limit_that_binds_is_reported(tmp_path, parts):
    """A cap far below the budget's needs: the cut solves are named, the summary and every
    row of nesting.csv say the layout is not reproducible; the layout is still valid. The
    panels are more than a sheet holds: a set that fits at sparrow's first layout is done
    before any cap binds."""
    few = parts[:30]
    res = nest_panels(few, SHEET, NestingOptions(time_limit=0.3, evaluations=10**6))
    assert not res.reproducible and res.cut[0] == "S01 round 1", res.cut
    assert "not reproducible" in res.diagnostics[-1] and "S01 round 1" in res.diagnostics[-1]
    assert "NOT reproducible" in res.summary()
    assert_valid(outlines_of(res), {p.name: p.outline for p in few}, SHEET, 10.0)
    write_nesting(res, tmp_path / "n", preview=False)
    with open(tmp_path / "n" / "nesting.csv", newline="") as fh:
        assert {r["reproducible"] for r in csv.DictReader(fh)} == {"no"}
    ok = nest_panels(few[:4], SHEET, NestingOptions(**FAST))
    assert ok.reproducible and ok.cut == [] and "M evaluations" in ok.summary()
    write_nesting(ok, tmp_path / "m", preview=False)
    with open(tmp_path / "m" / "nesting.csv", newline="") as fh:
        assert {r["reproducible"] for r in csv.DictReader(fh)} == {"yes"}
