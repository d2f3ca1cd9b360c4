"""Export and nesting of a real S-CMC cut at a fixed wire, checked with independent readers.

The S-CMC of the window film (README's quick start) gets a closed square wire of half-side
0.7 m drawn on its faces (each sample lifted onto the plane of the face over it), so that the
wall cuts through its cells. It is exported twice: with the clipping of :mod:`scmc.clipping`
and with an independent clipping of the square's half-planes (``wire_support``); every
assertion holds for both. The parts are re-read from STEP (OpenCASCADE), IFC (ifcopenshell),
3dm (rhino3dm), glTF (trimesh) and the DXF sheets (ezdxf), and compared with the clipping, the
mesh and shapely.
"""

from __future__ import annotations

import csv
import dataclasses

import numpy as np
import pytest
from wire_support import convex_clipping, square_wires

from fabrication.export import ExportOptions, export_gridshell
from scmc.clipping import Clipping, clip_at_wires, wires_from_meta

HALF = 0.7
SQUARE = HALF * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
OPTIONS = dict(beam_height=0.03, beam_width=0.015)
REL = 1e-9


@pytest.fixture(scope="module")
def wired(window_net):
    mesh = dataclasses.replace(window_net, meta=dict(window_net.meta))   # the session's untouched
    wires = square_wires(mesh.vertices, mesh.faces, HALF, 0.02)
    mesh.meta["wires"] = wires.as_meta()    # the drawn wire instead of the film's, and so no fit
    mesh.meta["net"] = {k: v for k, v in mesh.meta["net"].items() if k != "wire_fit"}
    return mesh


def _independent(vertices, faces, edges, wires) -> Clipping:
    return convex_clipping(vertices, faces, edges, wires, SQUARE)


@pytest.fixture(scope="module", params=["scmc", "independent"])
def exported(request, wired, tmp_path_factory):
    """(export folder, clipping, schedule rows by id) for each clipping."""
    wires = wires_from_meta(wired.meta)
    with pytest.MonkeyPatch.context() as mp:
        if request.param == "independent":
            mp.setattr("fabrication.gridshell.clip_at_wires", _independent)
            clip = _independent(wired.vertices, wired.faces, wired.edges, wires)
        else:
            try:
                clip = clip_at_wires(wired.vertices, wired.faces, wired.edges, wires)
            except NotImplementedError:
                pytest.skip("scmc.clipping.clip_at_wires is not implemented yet")
        out = tmp_path_factory.mktemp(request.param) / "fab"
        export_gridshell(wired, out, ExportOptions(**OPTIONS))
    with open(out / "schedule.csv", encoding="utf-8") as fh:
        rows = {r["id"]: r for r in csv.DictReader(fh)}
    return out, clip, rows


def segments(clip: Clipping) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The straight pieces of the clipping's edge beams: consecutive segments in one face that
    run on without turning (1e-6 rad) are one piece; ends (S, 2, 3), face, wire."""
    ends, faces, wires = [], [], []
    for beam in clip.edge_beams:
        P = np.asarray(beam.points, float)
        for i, f in enumerate(np.asarray(beam.faces)):
            a, b = P[i], P[i + 1]
            if not np.linalg.norm(b - a) > 0:
                continue
            if ends and faces[-1] == f and wires[-1] == beam.wire:
                d0 = ends[-1][1] - ends[-1][0]
                d1 = b - a
                if np.linalg.norm(np.cross(d0, d1)) <= 1e-6 * np.linalg.norm(d0) * np.linalg.norm(d1):
                    ends[-1] = np.stack([ends[-1][0], b])
                    continue
            ends.append(np.stack([a, b]))
            faces.append(int(f))
            wires.append(beam.wire)
    return np.array(ends), np.array(faces), np.array(wires)


def polyline_length(clip: Clipping) -> float:
    return float(sum(np.linalg.norm(np.diff(np.asarray(b.points, float), axis=0), axis=1).sum()
                     for b in clip.edge_beams))


def extent_along(points: np.ndarray, d: np.ndarray) -> float:
    u = d / np.linalg.norm(d)
    s = points @ u
    return float(s.max() - s.min())


def face_plane(mesh, f: int) -> tuple[np.ndarray, np.ndarray]:
    """(centroid, unit normal) of face ``f`` by an SVD fit of its four nodes."""
    X = mesh.vertices[mesh.faces[f]]
    c = X.mean(axis=0)
    return c, np.linalg.svd(X - c)[2][-1]


def step_solids(folder, units: str) -> dict[str, np.ndarray]:
    """Name -> vertices (n, 3) of every solid re-read by OpenCASCADE."""
    from fabrication.writers.step_cadquery import read_step_parts

    return {name: np.array([(v.X, v.Y, v.Z) for v in solid.vertices()])
            for name, solid in read_step_parts(folder / "gridshell.step", units)}


@pytest.fixture(scope="module")
def step(exported, wired):
    return step_solids(exported[0], wired.units)


def test_edge_beam_solids_through_opencascade(exported, step, wired):
    """One solid per segment, its length the schedule's and the segment's, lying in its face's
    plane (top at the plane, bottom the edge-beam height below it); the total is the polyline's."""
    _, clip, rows = exported
    ends, faces, _ = segments(clip)
    names = sorted((n for n in step if n.startswith("EB")), key=lambda n: int(n[2:]))
    assert len(names) == len(ends) == sum(1 for r in rows.values() if r["kind"] == "edge-beam") > 8
    h = OPTIONS["beam_height"]
    for j, name in enumerate(names):
        d = ends[j, 1] - ends[j, 0]
        length = extent_along(step[name], d)
        assert abs(length - np.linalg.norm(d)) <= REL * length
        assert abs(length - float(rows[name]["length_m"])) <= 1e-9 * length + 1e-10   # 10 digits
        assert int(rows[name]["face"]) == faces[j]
        c, n = face_plane(wired, int(faces[j]))
        n = n if n @ wired.gauss[wired.faces[faces[j]]].mean(axis=0) > 0 else -n   # to the glass
        depth = np.sort((step[name] - c) @ n)        # below the plane: the steel's side, −G
        assert np.abs(depth[4:]).max() < 1e-9 and np.abs(depth[:4] + h).max() < 1e-9
    total = sum(float(rows[n]["length_m"]) for n in names)
    polyline = polyline_length(clip)
    assert abs(total - polyline) <= 1e-9 * polyline


def test_edge_beams_through_ifcopenshell(exported):
    """IfcMember USERDEFINED 'EDGE_BEAM', typed by IfcMemberTypes of that element type, with the
    schedule's length as quantity and as the extent of its faceted B-rep; the file validates
    (schema and WHERE rules)."""
    ifcopenshell = pytest.importorskip("ifcopenshell")
    import ifcopenshell.util.element as ue
    import ifcopenshell.validate

    out, clip, rows = exported
    model = ifcopenshell.open(str(out / "gridshell.ifc"))
    log = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(model, log, express_rules=True)   # the WHERE rules too
    assert log.statements == []
    edge = {m.Name: m for m in model.by_type("IfcMember") if m.ObjectType == "EDGE_BEAM"}
    ends, _, _ = segments(clip)
    assert len(edge) == len(ends)
    for j, d in enumerate(ends[:, 1] - ends[:, 0]):
        member = edge[f"EB{j}"]
        assert member.PredefinedType == "USERDEFINED"
        typ = ue.get_type(member)
        assert typ.is_a("IfcMemberType") and typ.ElementType == "EDGE_BEAM"
        length = ue.get_psets(member)["Qto_MemberBaseQuantities"]["Length"]
        row = float(rows[f"EB{j}"]["length_m"])
        assert abs(length - row) <= 1e-9 * row + 1e-10
        brep = member.Representation.Representations[0].Items[0]
        pts = np.array([p.Coordinates for face in brep.Outer.CfsFaces
                        for p in face.Bounds[0].Bound.Polygon])
        assert abs(extent_along(pts, d) - np.linalg.norm(d)) <= REL * np.linalg.norm(d)
    # the other parts keep their kinds: beams MEMBER, panels and connectors as before
    members = [m for m in model.by_type("IfcMember") if m.ObjectType != "EDGE_BEAM"]
    assert {m.PredefinedType for m in members} == {"MEMBER"}
    assert len(members) == sum(1 for r in rows.values() if r["kind"] == "beam")
    assert len(model.by_type("IfcPlate")) == sum(1 for r in rows.values() if r["kind"] == "panel")


def plane_frame(n: np.ndarray) -> np.ndarray:
    """(2, 3) an orthonormal basis of the plane normal to ``n``."""
    e1 = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(n, e1)])


def cyclic_sides(xy: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.roll(xy, -1, axis=0) - xy, axis=1)


def corners(xy: np.ndarray) -> np.ndarray:
    """``xy`` without its straight corners (turning by under 1e-9 rad)."""
    d = np.roll(xy, -1, axis=0) - xy
    d /= np.linalg.norm(d, axis=1)[:, None]
    prev = np.roll(d, 1, axis=0)
    return xy[np.abs(prev[:, 0] * d[:, 1] - prev[:, 1] * d[:, 0]) > 1e-9]


def same_cycle(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest max difference between two cyclic sequences over rotations and reversal."""
    if len(a) != len(b):
        return np.inf
    return min(np.abs(np.roll(s, k) - b).max() for s in (a, a[::-1]) for k in range(len(a)))


def half_plane_setback(xy: np.ndarray, setback: float):
    """The convex polygon ``xy`` with every side moved ``setback`` inwards: the intersection of
    the moved sides' half-planes (each a large shapely rectangle). Not shapely's negative
    buffer, which first simplifies its input by about 1 % of the distance: a clipped polygon
    whose wall passes 0.1 mm from a node has a 0.1 mm side, dropped there, and its buffer
    is then off by 0.08 mm."""
    from shapely.geometry import Polygon

    ccw = np.dot(xy[:, 0], np.roll(xy[:, 1], -1)) - np.dot(np.roll(xy[:, 0], -1), xy[:, 1]) > 0
    xy = xy if ccw else xy[::-1]
    big = 10 * float(np.ptp(xy, axis=0).max()) + 10 * setback
    out = Polygon(xy)
    for a, b in zip(xy, np.roll(xy, -1, axis=0)):
        t = (b - a) / np.linalg.norm(b - a)
        n = np.array([-t[1], t[0]])                       # inward, left of a CCW side
        p = a + setback * n
        out = out.intersection(Polygon([p - big * t, p + big * t, p + big * t + big * n,
                                        p - big * t + big * n]))
    return out


def test_clipped_cut_sheets_through_ezdxf(exported, step, wired):
    """Each clipped panel's DXF outline has the sides of its glass in 3D (the STEP solid's base)
    and those of the clipping's polygon set back by half the joint (an exact half-plane
    intersection, :func:`half_plane_setback`)."""
    import ezdxf

    out, clip, rows = exported
    joint_mm = 20.0                       # the default joint, 0.02 m
    clipped = [p for p in clip.panels if p.clipped]
    kept = 0
    for panel in clipped:
        name = f"P{panel.face}"
        c, n = face_plane(wired, panel.face)
        frame = plane_frame(n)
        ring = half_plane_setback((np.asarray(panel.polygon) - c) @ frame.T * 1000, joint_mm / 2)
        if ring.is_empty or ring.area < 1e-9:                 # a sliver the setback consumes: no glass
            assert name not in rows and not (out / "panels" / f"{name}.dxf").exists()
            continue
        kept += 1
        doc = ezdxf.readfile(out / "panels" / f"{name}.dxf")
        (poly,) = doc.modelspace().query('LWPOLYLINE[layer=="CUT"]')
        xy = np.array([(x, y) for x, y, *_ in poly.get_points("xy")])
        sides = cyclic_sides(xy)
        glass = step[name] * 1000
        low = glass[np.argsort(glass @ n)][: len(glass) // 2]
        ordered = low[np.argsort(np.arctan2(*((low - low.mean(axis=0)) @ frame.T).T[::-1]))]
        assert same_cycle(cyclic_sides(ordered), sides) < 1e-6
        oracle = corners(np.array(ring.exterior.coords)[:-1])
        assert same_cycle(cyclic_sides(oracle), sides) < 1e-6
        area = 0.5 * abs(float(np.dot(xy[:, 0], np.roll(xy[:, 1], -1)) - np.dot(np.roll(xy[:, 0], -1), xy[:, 1])))
        assert abs(ring.area - area) < 1e-9 * ring.area
    assert kept > 10


def test_no_connector_outside_the_wall(exported, step, wired):
    """The connectors are those of the nodes inside the square, every one of them."""
    _, clip, _ = exported
    X = wired.vertices
    inside = (np.abs(X[:, :2]) <= HALF).all(axis=1)
    assert np.array_equal(np.asarray(clip.node_inside, bool), inside)
    nodes = {int(n[1:]) for n in step if n.startswith("N")}
    assert nodes == set(np.flatnonzero(inside).tolist()) and 0 < len(nodes) < wired.n_vertices


def test_cut_beams_end_at_the_wall(exported, step, wired):
    """A beam across a wall runs, along its edge, from its node's clearance towards the edge's
    kept part's end at the wall, cut square where its farthest corner meets the wall: every
    corner of every beam solid re-read from STEP lies inside the square |x|, |y| ≤ HALF, and
    each cut beam touches it; beams of edges wholly outside are gone; an uncut beam is the one
    of the whole gridshell."""
    from fabrication.gridshell import build_gridshell

    _, clip, rows = exported
    full = build_gridshell(wired, ExportOptions(**OPTIONS).resolved(wired.units)).beams
    X, E = wired.vertices, wired.edges
    parts = np.asarray(clip.edge_parts, float)
    beams = {int(n[1:].split("-")[0]): n for n in step if n.startswith("B")}
    assert set(beams) <= set(np.flatnonzero(np.isfinite(parts).all(axis=(1, 2))).tolist())
    cut = 0
    for e, name in beams.items():
        a, b = X[E[e, 0]], X[E[e, 1]]
        u = (b - a) / np.linalg.norm(b - a)
        s = np.sort((parts[e] - a) @ u)
        solid = (step[name] - a) @ u
        whole = (full.base[e] - a) @ u
        L = np.linalg.norm(b - a)
        reach = np.abs(step[name][:, :2]).max()
        assert reach <= HALF * (1 + 1e-9)
        cut_v, cut_w = s[0] > 1e-9 * L, s[1] < (1 - 1e-9) * L
        lo = s[0] if cut_v else whole.min()
        hi = s[1] if cut_w else whole.max()
        assert (lo - 1e-9 * L <= solid.min()) and (solid.max() <= hi + 1e-9 * L)
        assert cut_v or abs(solid.min() - lo) <= 1e-9 * L
        assert cut_w or abs(solid.max() - hi) <= 1e-9 * L
        if cut_v or cut_w:
            assert reach >= HALF * (1 - 1e-9)          # its farthest corner on the wall
            cut += 1
            # the M-side edge line (top) of the beam is the kept part from the clearance on
            top = float(rows[name]["length_m"])
            assert 0 < top < s[1] - s[0]
    assert cut >= 8


def test_nesting_places_every_clipped_panel(exported):
    """The nesting reads the clipped panels from the DXF sheets as it reads quads and places all."""
    from fabrication import NestingOptions, Sheet, nest_panels, read_parts

    out, clip, rows = exported
    parts = read_parts(out)
    assert sorted(p.name for p in parts) == sorted(k for k, r in rows.items() if r["kind"] == "panel")
    corners = {len(p.outline) for p in parts}
    assert 4 in corners and corners - {4}          # clipped ones are triangles, pentagons …
    layout = nest_panels(parts, Sheet(3210, 6000), NestingOptions(time_limit=20.0, evaluations=1500))
    placed = [p.part for s in layout.sheets for p in s.placements]
    assert sorted(placed) == sorted(p.name for p in parts)


def test_mesh_route_of_the_nesting_cuts_at_the_wires(exported, wired, tmp_path):
    """``scmc-fab nest mesh.json`` takes the same clipped outlines as the export's sheets."""
    from fabrication import read_parts
    from scmc.codec import write_scmc_mesh

    out, clip, _ = exported
    path = tmp_path / "mesh.json"
    write_scmc_mesh(wired, path)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("scmc.clipping.clip_at_wires", lambda *a: clip)
        from_mesh = {p.name: p.outline for p in read_parts(path)}
    from_dxf = {p.name: p.outline for p in read_parts(out)}
    assert sorted(from_mesh) == sorted(from_dxf)
    for name, xy in from_dxf.items():
        assert same_cycle(cyclic_sides(from_mesh[name]), cyclic_sides(xy)) < 1e-6


def test_3dm_and_glb_carry_the_edge_beams(exported):
    """rhino3dm: the edge beams on their own layer with their names and schedule figures;
    trimesh: one 'edge-beams' mesh whose volume is the schedule's."""
    rhino3dm = pytest.importorskip("rhino3dm")
    import trimesh

    out, clip, rows = exported
    model = rhino3dm.File3dm.Read(str(out / "gridshell.3dm"))
    layers = {layer.Index: layer.FullPath for layer in model.Layers}
    edge = {o.Attributes.Name: o for o in model.Objects if layers[o.Attributes.LayerIndex] == "edge beams"}
    assert sorted(edge) == sorted(k for k, r in rows.items() if r["kind"] == "edge-beam")
    for name, obj in edge.items():
        assert obj.Attributes.GetUserString("length_m") == rows[name]["length_m"]
    scene = trimesh.load(out / "gridshell.glb")
    mesh = scene.geometry["edge-beams"]
    volume = sum(float(r["volume_m3"]) for r in rows.values() if r["kind"] == "edge-beam")
    assert mesh.is_watertight and abs(mesh.volume - volume) < 1e-5 * volume


def test_report_shows_the_wires(exported):
    """report.html's wire section: the clipping's distance (no wire fit in this mesh), the
    counts and the total edge-beam length of the schedule."""
    out, clip, rows = exported
    text = (out / "report.html").read_text(encoding="utf-8")
    assert "<h2>Wires and edge beam</h2>" in text and "records no wire fit" in text
    edge = [r for r in rows.values() if r["kind"] == "edge-beam"]
    total = sum(float(r["length_m"]) for r in edge)
    clipped = sum(1 for k, r in rows.items() if r["kind"] == "panel"
                  and any(p.clipped and f"P{p.face}" == k for p in clip.panels))
    assert f"{len(edge)} edge-beam segments, total length {total:.6g} m" in text
    assert f"{clipped} of them clipped at a wall" in text


# ---------------------------------------------------------------- the pieces, on their own

def test_setback_of_a_clipped_polygon_is_shapelys():
    """inward_offset of convex polygons (a consumed side disappears) against shapely's mitred
    negative buffer; a tangential quad's Chebyshev circle is its incircle."""
    from shapely.geometry import Polygon

    from fabrication.cut import chebyshev_circle, inward_offset

    rng = np.random.default_rng(3)
    n = np.array([0.0, 0.0, 1.0])
    for k in (3, 4, 5, 6, 7):
        for _ in range(20):
            ang = np.sort(rng.uniform(0, 2 * np.pi, k))
            xy = np.column_stack([np.cos(ang), np.sin(ang)]) * rng.uniform(0.5, 1.5)
            poly = np.column_stack([xy, np.zeros(k)])
            s = rng.uniform(0.01, 0.4)
            got = inward_offset(poly, n, s)
            want = Polygon(xy).buffer(-s, join_style=2, mitre_limit=1e6)
            if want.is_empty or want.area < 1e-12:
                assert got is None
                continue
            area = 0.5 * abs(float(np.dot(got[:, 0], np.roll(got[:, 1], -1))
                                   - np.dot(np.roll(got[:, 0], -1), got[:, 1])))
            assert abs(area - want.area) < 1e-12 and Polygon(got[:, :2]).symmetric_difference(want).area < 1e-12
    # a kite (tangential): incircle of a rhombus of side 1 and angle 60°: r = sin(60°)/2
    kite = np.array([[0, 0], [1, 0], [1.5, np.sqrt(3) / 2], [0.5, np.sqrt(3) / 2]])
    centre, r = chebyshev_circle(kite)
    assert abs(r - np.sqrt(3) / 4) < 1e-12 and np.abs(centre - [0.75, np.sqrt(3) / 4]).max() < 1e-12


def test_edge_beam_sizes_and_their_refusals(wired, tmp_path):
    """--edge-beam-height and --edge-beam-width size the edge beams alone; bad ones are one
    line."""
    from scmc.errors import SCMCError

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("fabrication.gridshell.clip_at_wires", _independent)
        opts = ExportOptions(**OPTIONS, edge_beam_height=0.05, edge_beam_width=0.02, formats="step")
        export_gridshell(wired, tmp_path / "fab", opts)
        for bad in (dict(edge_beam_height=-0.1), dict(edge_beam_width=float("nan")),
                    dict(edge_beam_height=1e6)):
            with pytest.raises(SCMCError, match="edge-beam") as err:
                export_gridshell(wired, tmp_path / "bad", ExportOptions(**OPTIONS, **bad, formats="step"))
            assert "\n" not in str(err.value)
    with open(tmp_path / "fab" / "schedule.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    edge = [r for r in rows if r["kind"] == "edge-beam"]
    beams = [r for r in rows if r["kind"] == "beam"]
    assert edge and {(r["height_m"], r["width_m"]) for r in edge} == {("0.05", "0.02")}
    assert {r["width_m"] for r in beams} == {"0.015"}
    assert {"wire", "face"} <= set(rows[0])


def test_report_section_with_a_wire_fit(exported, wired):
    """With ``meta.net.wire_fit`` the section shows each wire's distance before and after the fit."""
    from fabrication.writers.wires import wire_section
    from fabrication.gridshell import build_gridshell, cut_gridshell

    _, clip, _ = exported
    meta = dict(wired.meta, net={"wire_fit": {"wires": [{"name": "square", "before_max": 0.0123,
                                                         "after_max": 4.5e-5, "after_rms": 1.25e-5}],
                                              "span": 1.4, "steps": 7}})
    sizes = ExportOptions(**OPTIONS).resolved(wired.units)
    shell = cut_gridshell(wired, build_gridshell(wired, sizes), clip, sizes.joint, 0.03, 0.015)
    text = wire_section(shell.cut, meta, [], wired.units)
    assert "<td>square</td><td>0.0123</td><td>4.5e-05</td><td>1.25e-05</td>" in text
    assert "7 steps" in text and "records no wire fit" not in text


def test_command_line_options(wired, tmp_path, capsys):
    """``scmc-fab export`` takes the edge-beam sizes and names the edge beams in its summary."""
    from scmc.cli import main
    from scmc.codec import write_scmc_mesh

    write_scmc_mesh(wired, tmp_path / "mesh.json")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("fabrication.gridshell.clip_at_wires", _independent)
        code = main(["export", str(tmp_path / "mesh.json"), "--out", str(tmp_path / "fab"),
                     "--beam-height", "0.03", "--beam-width", "0.015", "--edge-beam-height", "0.04",
                     "--edge-beam-width", "0.025", "--formats", "dxf"])
    assert code == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    with open(tmp_path / "fab" / "schedule.csv", encoding="utf-8") as fh:
        edge = [r for r in csv.DictReader(fh) if r["kind"] == "edge-beam"]
    assert f"panels, {len(edge)} edge-beam segments (" in line
    assert {(r["height_m"], r["width_m"]) for r in edge} == {("0.04", "0.025")}


def test_straight_runs_of_a_sampled_square():
    """A closed square sampled along its sides, starting half-way along one, is four runs (the
    first and last pieces joined across the start); a change of face splits a run."""
    from fabrication.cut import straight_runs

    c = np.array([[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0]], float)
    pts = np.vstack([np.linspace(c[k], c[(k + 1) % 4], 5)[:-1] for k in range(4)])
    pts = np.roll(pts, -2, axis=0)                        # start at (1, 0), mid-side
    pts = np.vstack([pts, pts[:1]])
    faces = np.zeros(len(pts) - 1, int)
    a, b, f = straight_runs(pts, faces, closed=True)
    got = sorted(map(tuple, np.round(np.hstack([a, b]), 12)))
    want = sorted(map(tuple, np.hstack([c, np.roll(c, -1, axis=0)])))
    assert got == want
    faces[4] = 1                                          # a segment of another face mid-side
    assert len(straight_runs(pts, faces, closed=True)[0]) == 6
    assert len(straight_runs(pts, np.zeros(len(pts) - 1, int), closed=False)[0]) == 5


def test_two_open_wires_and_a_sliding_side(wired, tmp_path):
    """A U of two wires meeting at a corner, closed by a sliding side: an edge beam per wire,
    each as long as its own polyline (so none along the sliding side); the report names both."""
    from scmc.clipping import Wire, WireSet, sample_polyline
    from wire_support import lifted

    X, F = wired.vertices, wired.faces
    corners = np.array([[-0.7, 0.3, 0], [-0.7, -0.7, 0], [0.7, -0.7, 0], [0.7, 0.3, 0]])
    west = lifted(X, F, sample_polyline(corners[:3], False, 0.02)[:, :2])
    east = lifted(X, F, sample_polyline(corners[2:], False, 0.02)[:, :2])
    wires = WireSet(wires=(Wire(west, False, "west and south"), Wire(east, False, "east")),
                    outline=np.vstack([west, east[1:]]))
    mesh = replace_meta(wired, wires)
    try:
        clip = clip_at_wires(X, F, wired.edges, wires)
    except NotImplementedError:
        pytest.skip("scmc.clipping.clip_at_wires is not implemented yet")
    export_gridshell(mesh, tmp_path / "fab", ExportOptions(**OPTIONS, formats="report"))
    with open(tmp_path / "fab" / "schedule.csv", encoding="utf-8") as fh:
        edge = [r for r in csv.DictReader(fh) if r["kind"] == "edge-beam"]
    for k, beam in enumerate(clip.edge_beams):
        want = float(np.linalg.norm(np.diff(beam.points, axis=0), axis=1).sum())
        got = sum(float(r["length_m"]) for r in edge if r["wire"] == str(k))
        assert abs(got - want) <= 1e-9 * want
    assert {r["wire"] for r in edge} == {"0", "1"}
    text = (tmp_path / "fab" / "report.html").read_text(encoding="utf-8")
    assert "<td>west and south</td>" in text and "<td>east</td>" in text


def replace_meta(mesh, wires):
    """``mesh`` with ``meta.wires`` set to ``wires`` (the fixture's mesh untouched)."""
    import dataclasses

    return dataclasses.replace(mesh, meta={**mesh.meta, "wires": wires.as_meta()})


def test_a_model_in_site_coordinates_is_cut_alike(wired, tmp_path):
    """A gridshell far from the origin (built about its site origin) is cut at its wires, moved
    with it, into the same parts: the same schedule rows, their figures to 1e-6."""
    import dataclasses

    shift = np.array([512345.0, 4.1e6, 80.0])
    wires = wires_from_meta(wired.meta)
    moved = shifted_wires(wires, shift)
    far = dataclasses.replace(wired, vertices=wired.vertices + shift,
                              meta={**wired.meta, "wires": moved.as_meta()})
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("fabrication.gridshell.clip_at_wires", _independent_about_origin)
        for name, mesh in (("near", wired), ("far", far)):
            export_gridshell(mesh, tmp_path / name, ExportOptions(**OPTIONS, formats="dxf"))
    near, far_ = (list(csv.DictReader((tmp_path / n / "schedule.csv").open(encoding="utf-8")))
                  for n in ("near", "far"))
    assert [r["id"] for r in near] == [r["id"] for r in far_]
    assert any(r["kind"] == "edge-beam" for r in near)
    for a, b in zip(near, far_):     # float64 resolves 4e6 m to 5e-10 m: a sliver's area
        for key in ("length_m", "area_m2", "mass_kg"):   # to ~1e-10 m² of its size
            if a[key]:
                assert abs(float(a[key]) - float(b[key])) <= 1e-6 * float(a[key]) + 1e-9, (a["id"], key)


def shifted_wires(wires, shift):
    """``wires`` moved by ``shift``."""
    import dataclasses

    return dataclasses.replace(wires, outline=wires.outline + shift, wires=tuple(
        dataclasses.replace(w, points=w.points + shift) for w in wires.wires))


def _independent_about_origin(vertices, faces, edges, wires) -> Clipping:
    """The independent clipping of the square about the plan's centre (the site origin moves
    the mesh, its wires and so the square)."""
    centre = np.round(wires.outline[:, :2].mean(axis=0), 6)
    return convex_clipping(vertices, faces, edges, wires, SQUARE + centre)


def test_connectors_near_an_edge_beam_are_counted():
    """near_edge_beam counts the nodes within the reach of an edge beam's inner edge (the run
    on the wire, whichever way its prism's base runs)."""
    from fabrication.cut import EdgeBeamSet, near_edge_beam

    ends = np.array([[[0.0, 0, 0], [1.0, 0, 0]]])
    base = np.array([[[1.0, 0.2, 0], [0, 0.2, 0], [0, 0, 0], [1.0, 0, 0]]])    # reversed base
    eb = EdgeBeamSet(wire=np.zeros(1, int), face=np.zeros(1, int), base=base,
                     offset=np.array([[0, 0, -0.1]]), length=np.ones(1), ends=ends, height=0.1,
                     width=0.2)
    nodes = np.array([[0.5, -0.04, 0], [1.03, 0, 0], [0.5, -0.06, 0], [-0.1, 0, 0]])
    assert near_edge_beam(nodes, eb, 0.05) == 2


def test_edge_beam_runs_in_site_coordinates(wired):
    """The same gridshell 5,400 km from the origin (its points resolved to ~1e-9 m there) has
    the same straight edge-beam runs, of the same lengths, as at the origin: a run is straight
    by the distance of its joints from their chords, not by an angle that short segments lose
    to the coordinates' resolution."""
    from fabrication.gridshell import exported_gridshell
    from fabrication.site import local_mesh
    from scmc.routes.mesh import place_mesh

    o = np.array([512_000.0, 5_403_000.0, 35.0])
    far = dataclasses.replace(place_mesh(wired, 1.0, np.eye(3), o, wired.units),
                              meta={**wired.meta, "wires": wires_from_meta(wired.meta).shifted(o).as_meta()})
    sizes = ExportOptions(**OPTIONS).resolved(wired.units)
    runs = []
    for mesh in (wired, far):
        local, origin = local_mesh(mesh)
        shell = exported_gridshell(local, sizes, wires_from_meta(local.meta), origin, (0.06, 0.03))
        runs.append(shell.cut.edge_beams.length)
    assert len(runs[1]) == len(runs[0]) > 8
    assert np.abs(runs[1] - runs[0]).max() <= 1e-6 * runs[0].max()
