"""``scmc-fab analyse`` on a gridshell cut at its fixed wires: the window (a closed wire, 0.2 m
cells). The frame is the structure the export builds (:mod:`fabrication.analysis.cutframe`):
its counts from ``clip_at_wires`` itself, its supports on the wire, its loads against shapely
areas of the clipping's polygons and of the wire, equilibrium, and the export's schedule."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Polygon

from conftest import ROOT, run_cli
from fabrication.analysis.cutframe import CROSSING, cut_frame, mesh_clipping
from fabrication.analysis.gridshell import GridshellSizes
from fabrication.analysis.reference import ReferenceSolver
from fabrication.analysis.run import analyse
from fabrication.analysis.sections import GRAVITY, RHO_STEEL
from fabrication.analysis.study import AnalysisOptions, build
from fabrication.schedule import GLASS_DENSITY
from scmc.clipping import clip_at_wires, wires_from_meta
from scmc.codec import read_scmc_mesh

SIZES = GridshellSizes(height=0.03, width=0.015, edge_beam_height=0.06, edge_beam_width=0.03)
SNOW = 0.8
LOADS = {"self": 1.0, "snow": SNOW, "snow-half": SNOW}


@pytest.fixture(scope="module")
def window(tmp_path_factory):
    """The window mesh file (S-CMC one row past its wire, ``meta.wires``) and its export."""
    d = tmp_path_factory.mktemp("window")
    film, mesh = d / "film.ply", d / "window.json"
    done = run_cli("inflate", str(ROOT / "examples/boundaries/window.json"), "--volume", "1",
                   "--edge-length", "0.04", "-o", str(film), "-q")
    assert done.returncode == 0, done.stderr
    done = run_cli("generate", "mesh", str(film), "--edge-length", "0.2", "-o", str(mesh), "-q", "--no-preview")
    assert done.returncode == 0, done.stderr
    return mesh


@pytest.fixture(scope="module")
def solved(window):
    mesh = read_scmc_mesh(window)
    model, loads = build(mesh, AnalysisOptions(loads=LOADS, sizes=SIZES))
    results, _ = analyse(model, loads, 355e6, ReferenceSolver(model), modes=1)
    return mesh, model, loads, results


def test_equilibrium_per_case(solved):
    """(a) Σ reactions = Σ loads in every case and combination."""
    _, model, _, results = solved
    assert model.labels["frame"] == "cut at the wires"
    for r in results:
        assert r.equilibrium() < 1e-9, r.name


def _in_plane(P: np.ndarray) -> np.ndarray:
    """A planar polygon (k, 3) in coordinates of its own plane (Newell's normal)."""
    n = np.cross(P, np.roll(P, -1, axis=0)).sum(axis=0)
    n /= np.linalg.norm(n)
    e1 = P[1] - P[0]
    e1 = e1 - (e1 @ n) * n
    e1 /= np.linalg.norm(e1)
    return np.column_stack([(P - P[0]) @ e1, (P - P[0]) @ np.cross(n, e1)])


def test_glass_and_snow_totals(solved):
    """(b) The glass weighs ρ g d × Σ of the clipping's polygons set back by half the joint
    (shapely's mitred inward buffer, in each polygon's plane); the snow is s × the plan area
    inside the wire (shapely, from the wire's polygon)."""
    mesh, model, loads, _ = solved
    wires = wires_from_meta(mesh.meta)
    clipping = clip_at_wires(mesh.vertices, mesh.faces, mesh.edges, wires)
    glass = sum(Polygon(_in_plane(np.asarray(p.polygon))).buffer(-SIZES.joint / 2, join_style="mitre").area
                for p in clipping.panels)
    L = np.linalg.norm(np.diff(model.nodes[model.members], axis=1)[:, 0], axis=1)
    steel = RHO_STEEL * GRAVITY * float((model.sections.height * model.sections.width * L).sum())
    total = -loads["self"].nodal.reshape(-1, 6)[:, 2].sum()
    assert total - steel == pytest.approx(GLASS_DENSITY * GRAVITY * SIZES.glass_thickness * glass, rel=1e-9)
    plan = Polygon(wires.outline[:, :2]).area
    snow = -loads["snow"].nodal.reshape(-1, 6)[:, 2].sum()
    assert snow == pytest.approx(1e3 * SNOW * plan, rel=1e-9)
    assert 0 < -loads["snow-half"].nodal.reshape(-1, 6)[:, 2].sum() < snow


def test_member_count_from_the_clipping(solved):
    """(c) Members = edges inside + cut edges + edge-beam segments of ``clip_at_wires``."""
    mesh, model, _, _ = solved
    c = clip_at_wires(mesh.vertices, mesh.faces, mesh.edges, wires_from_meta(mesh.meta))
    inside = c.node_inside[mesh.edges].all(axis=1)
    kept = np.isfinite(c.edge_parts).all(axis=(1, 2))
    segments = sum(int((np.linalg.norm(np.diff(b.points, axis=0), axis=1) > 0).sum()) for b in c.edge_beams)
    assert len(model.members) == int(inside.sum()) + c.info["edges cut"] + segments
    assert int((kept & ~inside).sum()) == c.info["edges cut"] > 0
    counts = model.labels["counts"]
    assert (counts["edges"], counts["cut edges"], counts["edge-beam segments"]) == \
        (int(inside.sum()), c.info["edges cut"], segments)


@pytest.fixture(scope="module")
def frame(solved):
    mesh = solved[0]
    return mesh, cut_frame(mesh, SIZES, mesh_clipping(mesh))


def test_supports_lie_on_the_wire(frame):
    """(d) Every pinned node is on the wire in plan, and every point of the edge beam is one."""
    mesh, fr = frame
    wire = wires_from_meta(mesh.meta).wires[0]
    line = LineString(np.vstack([wire.points, wire.points[:1]])[:, :2])
    held = np.array(sorted(fr.model.restraints))
    span = float(np.ptp(mesh.vertices[:, :2], axis=0).max())
    assert shapely.distance(line, shapely.points(fr.surface[held, :2])).max() < 1e-9 * span
    edge_points = len(fr.clipping.edge_beams[0].points) - 1      # closed: its first point again
    assert len(held) == edge_points


def test_no_node_outside_the_walls(frame):
    """(e) Every frame node's point on the mesh lies inside the wire in plan; crossings sit on
    their edge's offset line (the beam's axis)."""
    mesh, fr = frame
    region = Polygon(wires_from_meta(mesh.meta).outline[:, :2])
    span = float(np.ptp(mesh.vertices[:, :2], axis=0).max())
    assert shapely.covers(region.buffer(1e-9 * span), shapely.points(fr.surface[:, :2])).all()
    k = np.flatnonzero(fr.node_kind == CROSSING)
    e = fr.node_ref[k]
    a, b = mesh.edges[e, 0], mesh.edges[e, 1]
    A = mesh.vertices[a] - SIZES.height / 2 * mesh.gauss[a]
    B = mesh.vertices[b] - SIZES.height / 2 * mesh.gauss[b]
    off = np.linalg.norm(np.cross(fr.model.nodes[k] - A, B - A), axis=1) / np.linalg.norm(B - A, axis=1)
    assert off.max() < 1e-12 * span


def test_edge_beam_lies_in_the_offset_faces(frame):
    """Every edge-beam member lies in the offset plane M − (h/2)G of the face that holds its
    segment (the offset face is planar and parallel to the face), and its section's height
    runs along that face's normal."""
    mesh, fr = frame
    from fabrication.analysis.model import element_axes

    seg = np.flatnonzero(fr.member_edge < 0)
    f = fr.segments[:, 2]
    Q = mesh.vertices[mesh.faces[f]] - SIZES.height / 2 * mesh.gauss[mesh.faces[f]]   # (S, 4, 3)
    n = np.cross(Q[:, 2] - Q[:, 0], Q[:, 3] - Q[:, 1])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    span = float(np.ptp(mesh.vertices, axis=0).max())
    for end in (0, 1):
        P = fr.model.nodes[fr.model.members[seg, end]]
        assert np.abs(np.einsum("si,si->s", P - Q[:, 0], n)).max() < 1e-12 * span
    y = element_axes(fr.model)[seg][:, :, 1]          # the section's height direction
    assert np.abs(np.abs(np.einsum("si,si->s", y, n)) - 1).max() < 1e-12
    assert (fr.model.sections.height[seg] == SIZES.edge_beam_height).all()


def _schedule(folder) -> dict[str, list[dict]]:
    with open(folder / "schedule.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: [r for r in rows if r["kind"] == k] for k in ("beam", "node", "panel", "edge-beam")}


def test_command_on_the_cut_mesh_and_its_export(window, tmp_path):
    """(f) ``analyse`` on the cut mesh and with ``--export`` of its export: the frame is cut
    and made of the schedule's beams and edge-beam runs."""
    fab = tmp_path / "fab"
    done = run_cli("export", str(window), "--out", str(fab), "--formats", "dxf", "-q", "--no-preview",
                   "--beam-height", "0.03", "--beam-width", "0.015", "--edge-beam-height", "0.06",
                   "--edge-beam-width", "0.03")
    assert done.returncode == 0, done.stderr
    rows = _schedule(fab)
    for label, extra in (("mesh", ("--beam-height", "0.03", "--beam-width", "0.015")),
                         ("export", ("--export", str(fab)))):
        done = run_cli("analyse", str(window), "-o", str(tmp_path / label), "-q", "--no-pictures", *extra)
        assert done.returncode == 0, done.stderr
    data = json.loads((tmp_path / "export" / "analysis.json").read_text())
    counts = data["frame_counts"]
    assert data["frame"] == "cut at the wires"
    assert counts["edges"] + counts["cut edges"] == len(rows["beam"])
    assert counts["edge-beam solids"] == len(rows["edge-beam"])
    assert (counts["glass panels"], counts["mesh nodes"]) == (len(rows["panel"]), len(rows["node"]))
    assert data["model"]["members"] == len(rows["beam"]) + counts["edge-beam segments"]
    with open(tmp_path / "export" / "members.csv", newline="") as fh:
        members = {r["member"]: r for r in csv.DictReader(fh)}
    for r in rows["beam"]:
        assert float(members[r["id"]]["height_m"]) == pytest.approx(float(r["height_m"]), rel=1e-12)
    edge = [m for m in members.values() if m["what"].startswith("edge beam")]
    assert len(edge) == counts["edge-beam segments"]
    assert {(float(m["height_m"]), float(m["width_m"])) for m in edge} == {(0.06, 0.03)}
    mesh_run = json.loads((tmp_path / "mesh" / "analysis.json").read_text())
    assert mesh_run["frame_counts"]["cut edges"] >= counts["cut edges"]   # the export drops short ones
    parts = sum(float(r["mass_kg"]) for r in rows["panel"] + rows["node"])    # glass, connectors
    steel = RHO_STEEL * sum(float(m["height_m"]) * float(m["width_m"]) * float(m["length_m"])
                            for m in members.values())
    load = -data["results"][0]["load_kN"][2]
    assert load == pytest.approx((parts + steel) * GRAVITY / 1e3, rel=1e-9)


def test_refusals_on_a_cut_mesh(window, tmp_path):
    """``planes`` has no meaning on the cut frame; a supports file may name only nodes inside."""
    done = run_cli("analyse", str(window), "-o", str(tmp_path / "a"), "-q", "--supports", "planes")
    assert done.returncode == 2 and "--supports planes" in done.stderr, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    mesh = read_scmc_mesh(window)
    outside = int(np.flatnonzero(~mesh_clipping(mesh).node_inside)[0])
    f = tmp_path / "s.csv"
    f.write_text(f"{outside},pinned\n")
    done = run_cli("analyse", str(window), "-o", str(tmp_path / "b"), "-q", "--supports", f"nodes:{f}")
    assert done.returncode == 2 and f"node {outside} lies outside" in done.stderr, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1


def test_supports_file_on_nodes_inside(solved, tmp_path):
    """A supports file naming mesh nodes inside the walls holds those nodes of the cut frame."""
    mesh = solved[0]
    fr = cut_frame(mesh, SIZES, mesh_clipping(mesh))
    inside = np.flatnonzero(mesh_clipping(mesh).node_inside)
    f = tmp_path / "s.csv"
    f.write_text("".join(f"{v},pinned\n" for v in inside[:: max(1, len(inside) // 6)]))
    held = cut_frame(mesh, SIZES, mesh_clipping(mesh), supports=f"nodes:{f}")
    assert sorted(held.model.restraints) == sorted(int(fr.vertex_node[v]) for v in inside[:: max(1, len(inside) // 6)])
