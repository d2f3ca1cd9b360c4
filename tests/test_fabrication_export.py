"""Export of the acceptance unduloid: STEP re-import, overlaps, volumes, glTF, DXF sheets, schedule."""

from __future__ import annotations

import csv
import dataclasses
import json
import math

import numpy as np
import pytest
from ezdxf import recover

from fabrication.export import ExportOptions, export_gridshell
from fabrication.geometry import signed_area
from fabrication.panels import panel_outlines
from scmc.routes import Options, UnduloidSpec, generate

H, W, J, T = 0.12, 0.06, 0.02, 0.012


@pytest.fixture(scope="module")
def mesh():

    return generate(UnduloidSpec(0.3, (12, 8), 0.1), Options(scale=10)).mesh


@pytest.fixture(scope="module")
def exported(mesh, tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "fab"
    result = export_gridshell(mesh, out, ExportOptions(beam_height=H, beam_width=W, joint=J,
                                                        glass_thickness=T))
    return out, result


@pytest.fixture(scope="module")
def step_parts(exported):
    from fabrication.writers.step_cadquery import read_step_parts

    return dict(read_step_parts(exported[0] / "gridshell.step", "m"))


def _volume(shape) -> float:
    from fabrication.brep import volume

    return volume(shape)


def test_outputs_present(exported, mesh):
    out, result = exported
    names = sorted(p.name for p in out.iterdir())
    assert names == [".scmc-fab", "gridshell.3dm", "gridshell.glb", "gridshell.ifc", "gridshell.step",
                     "node.png", "offset-check.json", "panels", "preview.png", "render.png",
                     "report.html", "schedule.csv", "types.csv"]   # .scmc-fab: the marker of an output folder
    assert len(list((out / "panels").glob("P*.dxf"))) == mesh.n_faces
    assert (out / "preview.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]  # no temp folders left
    assert result.counts["solids"] == mesh.n_edges + mesh.n_vertices + mesh.n_faces


def test_step_reimport_counts_names_validity(step_parts, mesh):
    import build123d as bd

    from fabrication.brep import is_valid

    assert len(step_parts) == mesh.n_edges + mesh.n_vertices + mesh.n_faces
    assert all(isinstance(s, bd.Solid) for s in step_parts.values())
    expected = ({f"B{e}-F{f}" for e, f in enumerate(mesh.family)} | {f"N{v}" for v in range(mesh.n_vertices)}
                | {f"P{f}" for f in range(mesh.n_faces)})
    assert set(step_parts) == expected
    assert all(is_valid(s) for s in step_parts.values())


def test_step_colours_and_units(exported):
    text = (exported[0] / "gridshell.step").read_text()
    assert "SI_UNIT($,.METRE.)" in text and ".MILLI." not in text
    assert text.count("COLOUR_RGB") == 4
    assert text.count("STYLED_ITEM") == text.count("MANIFOLD_SOLID_BREP")


def _analytic_beam_volumes(mesh, c: float) -> np.ndarray:
    """b·h_f·L_mid per edge, L_mid = |ΔM − (h/2)ΔG| (edge of the mid-depth parallel mesh) minus
    c/sinθ at each end (end planes parallel to the node axes, c from the axis)."""
    a, b = mesh.edges.T
    dM, dG = mesh.vertices[b] - mesh.vertices[a], mesh.gauss[b] - mesh.gauss[a]
    u = dM / np.linalg.norm(dM, axis=1)[:, None]
    L_mid = np.linalg.norm(dM - 0.5 * H * dG, axis=1)

    def sin_axis(g):
        g = g / np.linalg.norm(g, axis=1)[:, None]
        return np.linalg.norm(np.cross(g, u), axis=1)

    L_mid -= c / sin_axis(mesh.gauss[a]) + c / sin_axis(mesh.gauss[b])
    h_f = np.where(mesh.family == 1, H, mesh.t * H)
    return W * h_f * L_mid


def test_beam_volume_matches_parallel_mesh_formula(step_parts, mesh, exported):
    analytic = float(_analytic_beam_volumes(mesh, exported[1].sizes.clearance).sum())
    step = sum(_volume(s) for n, s in step_parts.items() if n.startswith("B"))
    assert abs(step - analytic) / analytic < 1e-6  # far inside the 1 % requirement


def _common_volume(s1, s2) -> float:
    import build123d as bd
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Common

    # OCCT's boolean directly: build123d's intersect returns None or a list for empty results
    op = BRepAlgoAPI_Common(s1.wrapped, s2.wrapped)
    return bd.Compound(op.Shape()).volume if op.IsDone() else math.inf


def test_no_overlaps_around_sampled_nodes(step_parts, mesh):
    """Boolean common of every pair of solids meeting at sampled nodes (beams, node, panels)."""
    rng = np.random.default_rng(7)
    sample = rng.choice(mesh.n_vertices, 8, replace=False).tolist() + [0, mesh.n_vertices // 2]
    fam = {e: int(f) for e, f in enumerate(mesh.family)}
    worst = 0.0
    pairs = 0
    for v in sample:
        edges = np.flatnonzero((mesh.edges == v).any(axis=1))
        faces = np.flatnonzero((mesh.faces == v).any(axis=1))
        solids = ([step_parts[f"B{e}-F{fam[e]}"] for e in edges] + [step_parts[f"N{v}"]]
                  + [step_parts[f"P{f}"] for f in faces])
        ref = min(_volume(s) for s in solids)
        for i in range(len(solids)):
            for j in range(i + 1, len(solids)):
                worst = max(worst, _common_volume(solids[i], solids[j]) / ref)
                pairs += 1
    assert pairs > 100
    assert worst < 1e-9


def _glb_meshes(path) -> dict:
    """Re-load gridshell.glb with trimesh: name -> (mesh in its local frame, 4x4 node matrix)."""
    import trimesh

    scene = trimesh.load(path, file_type="glb", process=False)
    out = {}
    for node in scene.graph.nodes_geometry:
        matrix, geom = scene.graph[node]
        out[geom] = (scene.geometry[geom], matrix)
    return out


def _z_up_metres(local: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """glTF (+Y up) vertices back in the mesh frame (+Z up), metres."""
    from fabrication.writers.glb import Z_UP_TO_Y_UP

    world = local @ matrix[:3, :3].T + matrix[:3, 3]
    return world @ Z_UP_TO_Y_UP  # the inverse of a rotation is its transpose


def _float32_slack(g) -> float:
    """Largest rounding of a vertex to 32-bit floats: half an ulp per coordinate."""
    return float(np.sqrt(3) * 2.0 ** -24 * np.abs(g.vertices).max())


def test_glb_meshes_triangles_bounds_volumes(exported, mesh, step_parts):
    """One named closed mesh per kind from the prism corners: triangle counts, bounds against the
    build123d bounding boxes of the STEP parts, beam volumes against the analytic formula."""
    from fabrication.brep import bounds
    from fabrication.gridshell import build_gridshell
    from fabrication.writers.glb import Z_UP_TO_Y_UP, kind_triangles, srgb_to_linear
    from fabrication.style import KINDS

    glb = _glb_meshes(exported[0] / "gridshell.glb")
    assert sorted(glb) == ["beams-F1", "beams-F2", "nodes", "panels"]
    shell = build_gridshell(mesh, ExportOptions(beam_height=H, beam_width=W, joint=J,
                                                glass_thickness=T).resolved("m"))
    n_fam = {f: int((mesh.family == f).sum()) for f in (1, 2)}
    star = sum(len(b) for b in shell.nodes.base)
    assert len(glb["beams-F1"][0].faces) == 12 * n_fam[1]
    assert len(glb["beams-F2"][0].faces) == 12 * n_fam[2]
    assert len(glb["nodes"][0].faces) == 4 * star  # n sides and two n-triangle fans per node
    assert len(glb["panels"][0].faces) == 12 * mesh.n_faces
    prefix = {"beams-F1": ("B", "-F1"), "beams-F2": ("B", "-F2"), "nodes": ("N", ""), "panels": ("P", "")}
    for name, (g, matrix) in glb.items():
        assert g.is_watertight and g.is_winding_consistent, name
        first, last = prefix[name]
        boxes = [bounds(s) for n, s in step_parts.items() if n.startswith(first) and n.endswith(last)]
        lo, hi = np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)
        pts = _z_up_metres(g.vertices, matrix)
        slack = _float32_slack(g) + 1e-12
        assert np.abs(pts.min(axis=0) - lo).max() <= slack, name
        assert np.abs(pts.max(axis=0) - hi).max() <= slack, name
    colours = {name: g.visual.material.baseColorFactor for name, (g, _) in glb.items()}
    assert colours["panels"][3] < 255 and colours["nodes"][3] == 255  # translucent glass
    assert np.allclose(colours["beams-F2"][:3] / 255, srgb_to_linear(KINDS["beam-2"].rgb), atol=3e-3)

    analytic = _analytic_beam_volumes(mesh, exported[1].sizes.clearance)
    exact = kind_triangles(mesh, shell)
    for fam in (1, 2):
        ref = float(analytic[mesh.family == fam].sum())
        # the triangulation itself is exact: in double precision it closes every prism
        verts, tris = exact[f"beam-{fam}"]
        a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
        volume64 = float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6)
        assert abs(volume64 - ref) / ref <= 1e-9
        # the file holds exactly that triangulation, rounded once to 32-bit floats about the
        # centre that its node matrix adds back
        g, matrix = glb[f"beams-F{fam}"]
        centre = Z_UP_TO_Y_UP.T @ matrix[:3, 3]
        assert np.array_equal(g.faces, tris)
        assert np.array_equal(g.vertices, (verts - centre).astype(np.float32))
        # moving every vertex by at most δ changes the volume of a closed mesh by at most δ
        # times its area (to first order): the bound for the volume of the file's mesh
        assert abs(g.volume - ref) <= 1.01 * _float32_slack(g) * g.area + 1e-9 * ref


def test_dxf_sheets_match_step_panels(exported, step_parts, mesh):
    out = exported[0]
    for f in range(0, mesh.n_faces, 7):
        doc, auditor = recover.readfile(str(out / "panels" / f"P{f}.dxf"))
        assert not auditor.has_errors
        assert not doc.audit().has_errors
        assert doc.header["$INSUNITS"] == 4 and doc.dxfversion == "AC1024"
        msp = doc.modelspace()
        polys = msp.query("LWPOLYLINE")
        assert len(polys) == 1 and polys[0].closed and polys[0].dxf.layer == "CUT"
        assert len(msp.query("TEXT[layer=='LABEL']")) == 1
        assert len(msp.query("*[layer=='ETCH']")) >= 1
        xy = np.array([p[:2] for p in polys[0].get_points()])
        area_dxf = signed_area(xy)
        lengths_dxf = np.sort(np.linalg.norm(np.roll(xy, -1, 0) - xy, axis=1))
        # largest face of the glass solid = its outline, in mm
        best_face = max(step_parts[f"P{f}"].faces(), key=lambda face: face.area)
        area_3d = best_face.area * 1e6
        lengths_3d = [edge.length * 1e3 for edge in best_face.edges()]
        assert len(lengths_3d) == len(xy)
        assert abs(area_dxf - area_3d) / area_3d < 1e-6
        assert np.allclose(lengths_dxf, np.sort(lengths_3d), rtol=1e-6, atol=0)


def test_panel_edges_set_back_by_half_joint(mesh):
    """Every outline edge is parallel to its face edge at distance J/2 (checked in the plane)."""
    outlines = panel_outlines(mesh, joint=J)
    from fabrication.panels import face_planes, setback_polygons

    planes = face_planes(mesh)
    polys = setback_polygons(mesh, planes, J / 2)
    P = mesh.vertices[planes.loops]
    for f in range(mesh.n_faces):
        for i in range(4):
            a, b = P[f, i], P[f, (i + 1) % 4]
            u = (b - a) / np.linalg.norm(b - a)
            for q in (polys[f, i], polys[f, (i + 1) % 4]):
                r = q - a
                assert abs(np.linalg.norm(r - (r @ u) * u) - J / 2) < 1e-9 * np.linalg.norm(b - a)
        assert outlines[f].name == f"P{f}" and outlines[f].area_mm2 > 0
        assert signed_area(outlines[f].outline_mm) > 0  # counter-clockwise


def test_schedule(exported, mesh):
    rows = list(csv.DictReader((exported[0] / "schedule.csv").open()))
    kinds = [r["kind"] for r in rows]
    assert kinds.count("beam") == mesh.n_edges
    assert kinds.count("node") == mesh.n_vertices
    assert kinds.count("panel") == mesh.n_faces
    beams = [r for r in rows if r["kind"] == "beam"]
    for r in beams:
        assert math.isclose(float(r["mass_kg"]), float(r["volume_m3"]) * 7850, rel_tol=1e-4)
        h = H if r["family"] == "1" else mesh.t * H
        assert math.isclose(float(r["height_m"]), h, abs_tol=1e-6)
    panel = next(r for r in rows if r["kind"] == "panel")
    assert math.isclose(float(panel["mass_kg"]), float(panel["area_m2"]) * T * 2500, rel_tol=1e-4)
    nodes = [r for r in rows if r["kind"] == "node"]
    assert {int(r["valence"]) for r in nodes} == {2, 3, 4}
    assert all(float(r["axis_length_m"]) >= H * (1 - 1e-9) for r in nodes)


def test_offset_report_json(exported, mesh):
    data = json.loads((exported[0] / "offset-check.json").read_text())
    assert data["ok"] is True and data["beam_height"] == H
    assert len(data["nodes"]) == mesh.n_vertices
    assert max(data["maxima"].values()) <= 1e-9


@pytest.fixture(scope="module")
def cadquery_export(mesh, tmp_path_factory):
    """The export by the cadquery STEP writer; only its gridshell.step is compared, so only
    the STEP format is written (the other writers do not depend on the STEP writer)."""
    out = tmp_path_factory.mktemp("cadquery") / "fab"
    export_gridshell(mesh, out, ExportOptions(beam_height=H, beam_width=W, joint=J, glass_thickness=T,
                                              step_writer="cadquery", formats="step", preview=False,
                                              glb=False))
    return out


def test_cadquery_writer_agrees(cadquery_export, exported, step_parts):
    """cadquery's Assembly route gives the same tree, part names, counts, colours and volumes."""
    from fabrication.writers.step_cadquery import read_step_parts

    other = read_step_parts(cadquery_export / "gridshell.step", "m")
    assert len(other) == len(step_parts)
    other = dict(other)
    assert set(other) == set(step_parts)
    worst = max(abs(other[n].volume - s.volume) / s.volume for n, s in step_parts.items())
    assert worst < 1e-9
    assert _xcaf_tree(cadquery_export / "gridshell.step") == _xcaf_tree(exported[0] / "gridshell.step")


@pytest.mark.parametrize("units,si", [("m", "SI_UNIT($,.METRE.)"), ("mm", "SI_UNIT(.MILLI.,.METRE.)")])
def test_cadquery_writer_units(tmp_path, units, si):
    """Lengths are written in the mesh's units and come back unchanged in them."""
    from fabrication.brep import prism_solid
    from fabrication.writers.step_cadquery import NamedSolid, read_step_parts, write_step

    base = np.array([[0, 0, 0], [3, 0, 0], [3, 2, 0], [0, 1, 0]], float)
    parts = [NamedSolid("B0-F1", "beam-1", prism_solid(base, np.array([0, 0, 0.5]))),
             NamedSolid("N0", "node", prism_solid(base + [5, 0, 0], np.array([0.1, 0, 2.0])))]
    assert write_step(parts, tmp_path / "p.step", units) == 2
    text = (tmp_path / "p.step").read_text()
    assert si in text and text.count("LENGTH_UNIT") == text.count(si)
    back = dict(read_step_parts(tmp_path / "p.step", units))
    assert math.isclose(back["B0-F1"].volume, 4.5 * 0.5, rel_tol=1e-12)  # trapezoid area 4.5
    assert math.isclose(back["N0"].volume, 4.5 * 2.0, rel_tol=1e-12)


def test_cadquery_writer_repeatable(mesh, tmp_path):
    """Two runs of ``--step-writer cadquery`` are byte-identical up to the colour section, which
    OCCT's writer emits in a hash-map order keyed by memory addresses; that section holds the
    same colours and as many styled items. (Fresh processes: OCCT numbers the assembly links
    with a counter that runs on within a process.)"""
    from conftest import run_cli
    from scmc.codec import write_scmc_mesh

    write_scmc_mesh(mesh, tmp_path / "mesh.json")
    texts = []
    for k in range(2):
        proc = run_cli("export", str(tmp_path / "mesh.json"), "--out", str(tmp_path / f"fab{k}"),
                       "--step-writer", "cadquery", "--no-preview", "--no-glb", "--formats",
                       "step,dxf", "-q")
        assert proc.returncode == 0, proc.stderr
        assert sorted(p.name for p in (tmp_path / f"fab{k}").iterdir()) == \
            [".scmc-fab", "gridshell.step", "offset-check.json", "panels", "schedule.csv", "types.csv"]
        texts.append((tmp_path / f"fab{k}" / "gridshell.step").read_text())
    a, b = texts
    assert "'2000-01-01T00:00:00'" in a.split("ENDSEC;")[0]
    mark = "MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_REPRESENTATION"
    assert a.split(mark)[0] == b.split(mark)[0]
    assert len(a.splitlines()) == len(b.splitlines())

    def colours(text: str) -> list[str]:
        return sorted(line.split("=", 1)[1] for line in text.splitlines() if "COLOUR_RGB" in line)

    assert colours(a) == colours(b) and a.count("STYLED_ITEM") == b.count("STYLED_ITEM")


def test_deterministic(mesh, exported, tmp_path):
    out = tmp_path / "again"
    export_gridshell(mesh, out, ExportOptions(beam_height=H, beam_width=W, joint=J, glass_thickness=T))
    for name in ("gridshell.step", "gridshell.glb", "schedule.csv", "offset-check.json", "panels/P5.dxf",
                 "types.csv", "gridshell.ifc", "report.html"):
        assert (out / name).read_bytes() == (exported[0] / name).read_bytes(), name


def test_millimetre_mesh(mesh, exported, tmp_path):
    """A mesh in mm gets the defaults converted, a STEP in mm with 1000× the lengths and the
    same glTF (metres)."""
    mm = dataclasses.replace(mesh, vertices=mesh.vertices * 1000,
                             sphere_radius=mesh.sphere_radius * 1000, scale=mesh.scale * 1000,
                             units="mm")
    out = tmp_path / "mm"
    res = export_gridshell(mm, out, ExportOptions(preview=False))
    assert math.isclose(res.sizes.height, 120.0) and math.isclose(res.sizes.width, 60.0)
    text = (out / "gridshell.step").read_text()
    assert "SI_UNIT(.MILLI.,.METRE.)" in text
    # the schedule stays in SI units: every figure equals the metre mesh's (same sizes)
    rows_mm = list(csv.DictReader((out / "schedule.csv").open()))
    rows_m = list(csv.DictReader((exported[0] / "schedule.csv").open()))
    assert [r["id"] for r in rows_mm] == [r["id"] for r in rows_m]
    for r_mm, r_m in zip(rows_mm, rows_m):
        for key, value in r_m.items():
            if key.endswith(("_m", "_m2", "_m3", "_kg")) and value:
                assert math.isclose(float(r_mm[key]), float(value), rel_tol=1e-9), (r_m["id"], key)
    # and a beam is its edge of M measured in metres, shortened at its two node connectors
    edge_m = np.linalg.norm(np.diff(mm.vertices[mm.edges], axis=1)[:, 0], axis=1) / 1000
    beam_m = np.array([float(r["length_m"]) for r in rows_mm if r["kind"] == "beam"])
    assert np.all(beam_m < edge_m) and np.all(beam_m > 0.5 * edge_m)
    glb_m, glb_mm = _glb_meshes(exported[0] / "gridshell.glb"), _glb_meshes(out / "gridshell.glb")
    for name, (g, matrix) in glb_m.items():
        g_mm, matrix_mm = glb_mm[name]
        pts_m, pts_mm = _z_up_metres(g.vertices, matrix), _z_up_metres(g_mm.vertices, matrix_mm)
        assert np.abs(pts_m - pts_mm).max() <= 2 * _float32_slack(g) + 1e-12, name


def test_dxf_sheets_identical_to_ezdxf_documents(exported, mesh, tmp_path):
    """The sheets filled into the ezdxf-written template equal ezdxf's own output byte for byte."""
    from fabrication.writers.dxf import write_panel_dxf

    types = {r["id"]: r["type"] for r in csv.DictReader((exported[0] / "schedule.csv").open())}
    for p in panel_outlines(mesh, joint=J)[::9]:
        write_panel_dxf(p, tmp_path / "ref.dxf", types[p.name])
        assert (tmp_path / "ref.dxf").read_bytes() == (exported[0] / "panels" / f"{p.name}.dxf").read_bytes()
        write_panel_dxf(p, tmp_path / "plain.dxf")
        assert "\nTYPE\n" not in (tmp_path / "plain.dxf").read_text()


def _xcaf_tree(path) -> tuple[str, list[str], dict[str, tuple[float, ...]]]:
    """Re-read with OCCT XCAF: root name, names of its components, sRGB colour of each kind."""
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.Quantity import Quantity_Color, Quantity_TOC_sRGB
    from OCP.STEPCAFControl import STEPCAFControl_Reader
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDF import TDF_LabelSequence
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFDoc import XCAFDoc_ColorSurf, XCAFDoc_DocumentTool

    from fabrication.writers.step_cadquery import _label_name as name

    doc = TDocStd_Document(TCollection_ExtendedString("XmlXCAF"))
    reader = STEPCAFControl_Reader()
    reader.SetNameMode(True)
    reader.SetColorMode(True)
    assert reader.ReadFile(str(path)) == IFSelect_RetDone
    assert reader.Transfer(doc)
    shapes = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    colours = XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    roots = TDF_LabelSequence()
    shapes.GetFreeShapes(roots)
    assert roots.Length() == 1
    groups = TDF_LabelSequence()
    shapes.GetComponents_s(roots.Value(1), groups, False)
    seen = {}
    labels = TDF_LabelSequence()
    shapes.GetShapes(labels)
    for i in range(1, labels.Length() + 1):
        label = labels.Value(i)
        n = name(label)
        kind = ("beam-" + n[-1]) if n.startswith("B") else "node" if n.startswith("N") else \
            "panel" if n.startswith("P") else None
        if kind is None or kind in seen:
            continue
        colour = Quantity_Color()
        shape = shapes.GetShape_s(label)
        assert colours.GetColor(shape, XCAFDoc_ColorSurf, colour) or \
            colours.GetColor(label, XCAFDoc_ColorSurf, colour)
        seen[kind] = tuple(round(c, 3) for c in colour.Values(Quantity_TOC_sRGB))
    return (name(roots.Value(1)), sorted(name(groups.Value(i)) for i in range(1, groups.Length() + 1)),
            seen)


def test_step_assembly_tree_and_colours_through_xcaf(exported):
    """One root 'gridshell' holding beams/nodes/panels, one colour per kind."""
    from fabrication.style import KINDS

    root, groups, colours = _xcaf_tree(exported[0] / "gridshell.step")
    assert root == "gridshell" and groups == ["beams", "nodes", "panels"]
    assert colours == {kind: tuple(round(c, 3) for c in rgb) for kind, rgb in ((k, v.rgb) for k, v in KINDS.items())}


def test_step_names_escaped_and_encoded(tmp_path):
    """Quotes, backslashes and non-ASCII names survive the direct writer and OCCT's reader."""
    from fabrication.writers.step_cadquery import read_step_parts
    from fabrication.writers.step_direct import prism_records, write_step_direct

    base = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    name = "Glasé'\\P€\U0001F600"
    path = tmp_path / "Schäl'e.step"
    write_step_direct([prism_records(name, "panel", base, np.array([0, 0, 0.1]))], path, "m")
    text = path.read_text(encoding="ascii")
    assert "FILE_NAME('Sch\\X2\\00E4\\X0\\l''e.step'," in text
    assert "'Glas\\X2\\00E9\\X0\\''\\\\P\\X2\\20AC\\X0\\\\X4\\0001F600\\X0\\'" in text
    assert [n for n, _ in read_step_parts(path, "m")] == [name]
