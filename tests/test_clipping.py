"""The S-CMC of the square window cut at wires drawn on it (scmc.clipping.clip_at_wires).

The answers come from elsewhere: plan areas from the shoelace formula and from shapely's union of
the faces' plans, planes from the SVD of each face's nodes, wires put on the gridshell by this
file's own lift (shapely's crossings with the mesh edges, z along those edges).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, MultiLineString, Point, Polygon, box

from conftest import run_cli
from scmc.checks import check_mesh
from scmc.clipping import Wire, WireSet, clip_at_wires
from scmc.codec import read_scmc_mesh, write_scmc_mesh
from scmc.errors import SCMCError

SQUARE = np.array([[-0.7, -0.7], [0.7, -0.7], [0.7, 0.7], [-0.7, 0.7]])
QUAD = np.array([[-0.7, -0.5], [0.65, -0.7], [0.55, 0.6], [-0.45, 0.7]])   # convex, irregular
U_WIRE = np.array([[-0.7, 0.3], [-0.7, -0.7], [0.7, -0.7], [0.7, 0.3]])   # + a sliding side on top


@pytest.fixture(scope="module")
def mesh(window_net):
    return window_net.vertices, window_net.faces, window_net.edges


def best_plane(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c = P.mean(axis=0)
    return c, np.linalg.svd(P - c)[2][-1]


def on_gridshell(mesh, plan: np.ndarray, closed: bool, offset: float = 0.0) -> np.ndarray:
    """The plan polyline with its crossings with every mesh edge, each point on the gridshell:
    crossings at their height along the edge, the corners on the SVD plane of the face under
    them; then raised by ``offset``."""
    X, F, E = mesh
    ring = np.vstack([plan, plan[:1]]) if closed else plan
    edges = MultiLineString([X[e][:, :2] for e in E])
    quads = [Polygon(X[f][:, :2]) for f in F]
    out = []
    for a, b in zip(ring[:-1], ring[1:]):
        f = next(i for i, q in enumerate(quads) if q.covers(Point(a)))
        c, n = best_plane(X[F[f]])
        out.append([*a, c[2] - (n[0] * (a[0] - c[0]) + n[1] * (a[1] - c[1])) / n[2]])
        seg = LineString([a, b])
        hits = []
        for e in E:
            p = seg.intersection(LineString(X[e][:, :2]))
            if isinstance(p, Point) and p.distance(Point(a)) > 1e-9 and p.distance(Point(b)) > 1e-9:
                A, B = X[e]
                s = np.dot(np.array(p.coords[0]) - A[:2], B[:2] - A[:2]) / np.sum((B[:2] - A[:2]) ** 2)
                hits.append((seg.project(p), A + s * (B - A)))
        out.extend(h[1] for h in sorted(hits, key=lambda h: h[0]))
    if not closed:
        b = ring[-1]
        f = next(i for i, q in enumerate(quads) if q.covers(Point(b)))
        c, n = best_plane(X[F[f]])
        out.append([*b, c[2] - (n[0] * (b[0] - c[0]) + n[1] * (b[1] - c[1])) / n[2]])
    return np.asarray(out, float) + [0.0, 0.0, offset]


def closed_wire(mesh, plan, offset=0.0) -> WireSet:
    W = on_gridshell(mesh, plan, True, offset)
    return WireSet(wires=(Wire(W, True, "window"),), outline=W)


def plan_area(clip) -> float:
    return sum(abs(Polygon(p.polygon[:, :2]).area) for p in clip.panels)


def union_of_faces(mesh):
    X, F, _ = mesh
    return shapely.union_all([Polygon(X[f][:, :2]) for f in F])


@pytest.mark.parametrize("plan", [SQUARE, QUAD], ids=["square", "quadrilateral"])
def test_kept_area_is_the_wire_polygon_on_the_mesh(mesh, plan):
    clip = clip_at_wires(*mesh, closed_wire(mesh, plan))
    x, y = plan[:, 0], plan[:, 1]
    shoelace = 0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    assert union_of_faces(mesh).covers(Polygon(plan))          # the mesh reaches the wire
    assert plan_area(clip) == pytest.approx(shoelace, rel=1e-9)
    assert plan_area(clip) == pytest.approx(union_of_faces(mesh).intersection(Polygon(plan)).area, rel=1e-9)
    info = clip.info
    assert info["faces kept"] + info["faces clipped"] + info["faces dropped"] == len(mesh[1])
    assert info["faces clipped"] > 0 and info["faces kept"] > 0 and info["faces dropped"] > 0


@pytest.mark.parametrize("plan", [SQUARE, QUAD], ids=["square", "quadrilateral"])
def test_clipped_panels_planar_and_convex(mesh, plan):
    X, F, _ = mesh
    clip = clip_at_wires(*mesh, closed_wire(mesh, plan))
    clipped = [p for p in clip.panels if p.clipped]
    assert clipped
    for p in clipped:
        P = p.polygon
        size = float(np.ptp(P, axis=0).max())
        c, n = best_plane(P)
        assert np.abs((P - c) @ n).max() <= 1e-12 * size
        cf, nf = best_plane(X[F[p.face]])                       # in the face's own plane
        assert np.abs((P - cf) @ nf).max() <= 1e-12 * size
        turn = np.cross(np.roll(P, -1, axis=0) - P, np.roll(P, -2, axis=0) - np.roll(P, -1, axis=0)) @ nf
        assert np.all(np.sign(turn) * np.sign(turn.sum()) >= -1e-12 * size ** 2)
        assert Polygon(X[F[p.face]][:, :2]).buffer(1e-12).covers(Polygon(P[:, :2]))


def test_edge_beam_on_its_faces_and_on_the_wire(mesh):
    X, F, E = mesh
    clip = clip_at_wires(*mesh, closed_wire(mesh, QUAD))
    (beam,) = clip.edge_beams
    P = beam.points
    assert np.array_equal(P[0], P[-1]) and len(beam.faces) == len(P) - 1
    for k, f in enumerate(beam.faces):                          # both ends on the segment's face
        c, n = best_plane(X[F[f]])
        assert np.abs((P[k:k + 2] - c) @ n).max() <= 1e-12
    ring = LineString(np.vstack([QUAD, QUAD[:1]]))
    assert max(ring.distance(Point(p[:2])) for p in P) <= 1e-12
    length_plan = np.linalg.norm(np.diff(P[:, :2], axis=0), axis=1).sum()
    assert length_plan == pytest.approx(ring.length, rel=1e-12)


def test_edge_beam_is_the_lift_of_the_wire_plan(mesh):
    """The beam is the plan polygon lifted onto the faces: longer than the chords between its
    lifted corners, and the limit of ever denser lifted samples of the plan polygon (from below)."""
    X, F, _ = mesh
    W = np.column_stack([SQUARE, np.zeros(4)])
    quads = [Polygon(X[f][:, :2]) for f in F]

    def lift(Q):
        out = []
        for q in Q:
            f = next(i for i, g in enumerate(quads) if g.covers(Point(q[:2])))
            c, n = best_plane(X[F[f]])
            out.append([q[0], q[1], c[2] - (n[0] * (q[0] - c[0]) + n[1] * (q[1] - c[1])) / n[2]])
        return np.array(out)

    corners = lift(W)
    ws = WireSet(wires=(Wire(corners, True, "corners"),), outline=corners)
    beam = clip_at_wires(*mesh, ws).edge_beams[0].points
    length = np.linalg.norm(np.diff(beam, axis=0), axis=1).sum()
    chords = np.linalg.norm(np.diff(np.vstack([corners, corners[:1]]), axis=0), axis=1).sum()
    assert length > chords
    errors = []
    for n in (20, 80, 320):
        t = np.linspace(0, 4, 4 * n, endpoint=False)
        k, s = np.floor(t).astype(int), (t - np.floor(t))[:, None]
        S = lift(np.column_stack([W[k] + s * (W[(k + 1) % 4] - W[k])]))
        dense = np.linalg.norm(np.diff(np.vstack([S, S[:1]]), axis=0), axis=1).sum()
        assert dense <= length + 1e-12
        errors.append(length - dense)
    assert errors[0] > errors[1] > errors[2] and errors[2] < 1e-4 * length


@pytest.mark.parametrize("offset", [0.0, 0.05, -0.03])
def test_wire_distance_is_the_offset(mesh, offset):
    clip = clip_at_wires(*mesh, closed_wire(mesh, QUAD, offset))
    (d,) = clip.wire_distance
    assert d["max"] == pytest.approx(abs(offset), abs=1e-12)
    assert d["rms"] == pytest.approx(abs(offset), abs=1e-12)


def test_edge_parts_and_nodes(mesh):
    X, F, E = mesh
    clip = clip_at_wires(*mesh, closed_wire(mesh, SQUARE))
    inside = (np.abs(X[:, 0]) < 0.7) & (np.abs(X[:, 1]) < 0.7)
    assert np.array_equal(clip.node_inside, inside)
    parts = clip.edge_parts
    both, none = inside[E].all(axis=1), ~inside[E].any(axis=1)
    assert np.array_equal(parts[both], X[E[both]])
    assert np.isnan(parts[none]).all()                       # a convex wire: no edge goes in and out
    cut = ~both & ~none
    assert clip.info["edges cut"] == cut.sum() > 0
    square = LineString(np.vstack([SQUARE, SQUARE[:1]]))
    for e, (p, q) in zip(E[cut], parts[cut]):
        i = e[0] if inside[e[0]] else e[1]
        assert np.array_equal(p, X[i]) or np.array_equal(q, X[i])
        end = q if np.array_equal(p, X[i]) else p
        assert square.distance(Point(end[:2])) <= 1e-12
        A, B = X[e]                                            # the crossing is on the edge
        assert np.linalg.norm(np.cross(end - A, B - A)) / np.linalg.norm(B - A) <= 1e-12


def test_open_wire_with_a_sliding_side(mesh):
    """A U of wire closed by a sliding side along y = 0.3: the faces over the side are whole,
    past it the cut follows the U's mirror image, x = ±0.7 as far as the mesh goes (y < 1.3)."""
    X, F, _ = mesh
    W = on_gridshell(mesh, U_WIRE, False)
    ws = WireSet(wires=(Wire(W, False, "U"),), outline=W)
    clip = clip_at_wires(*mesh, ws)
    expected = union_of_faces(mesh).intersection(box(-0.7, -0.7, 0.7, 10.0)).area
    assert plan_area(clip) == pytest.approx(expected, rel=1e-9)
    panels = {p.face: p for p in clip.panels}
    plan = X[F][:, :, :2]
    over_side = (plan[:, :, 1].min(axis=1) < 0.3) & (plan[:, :, 1].max(axis=1) > 0.3) \
        & (np.abs(plan[:, :, 0]).max(axis=1) < 0.7)
    assert over_side.any()
    assert all(not panels[f].clipped for f in np.flatnonzero(over_side))
    beam = clip.edge_beams[0].points
    assert np.allclose(beam[0], W[0], rtol=0, atol=1e-12) and np.allclose(beam[-1], W[-1], rtol=0, atol=1e-12)


def test_clipping_twice_is_identical(mesh):
    ws = closed_wire(mesh, QUAD)
    a, b = clip_at_wires(*mesh, ws), clip_at_wires(*mesh, ws)

    def dump(c):
        return b"".join([c.node_inside.tobytes(), c.edge_parts.tobytes(), repr(c.info).encode(),
                         repr(c.wire_distance).encode()]
                        + [p.polygon.tobytes() + bytes([p.clipped]) for p in c.panels]
                        + [e.points.tobytes() + e.faces.tobytes() for e in c.edge_beams])
    assert dump(a) == dump(b)


def test_bad_wires(mesh):
    def fails(W, closed=True, outline=None):
        W = np.asarray(W, float)
        with pytest.raises(SCMCError) as err:
            clip_at_wires(*mesh, WireSet(wires=(Wire(W, closed, "w"),),
                                         outline=W if outline is None else outline))
        assert "\n" not in str(err.value)
        return str(err.value)

    far = np.column_stack([SQUARE + 5.0, np.zeros(4)])
    assert "does not cross the S-CMC" in fails(far)
    big = np.column_stack([np.where(SQUARE > 0.6, 1.3, SQUARE), np.zeros(4)])   # a corner off
    msg = fails(big)
    assert "does not reach" in msg and "samples have no face under them, the first at" in msg
    sq = np.column_stack([SQUARE, np.full(4, 0.3)])
    assert "anticlockwise" in fails(sq[::-1])
    assert "at least 3" in fails(sq[:2])
    assert "finite" in fails(np.where(np.arange(12).reshape(4, 3) == 4, np.nan, sq))
    assert "repeats a point" in fails(np.vstack([sq[:2], sq[1:]]))
    assert "without its first point again" in fails(np.vstack([sq, sq[:1]]))
    U = np.column_stack([U_WIRE, np.full(4, 0.3)])
    assert "not on the outline" in fails(U, closed=False, outline=sq)


L_WIRE = np.array([[-0.7, -0.7], [0.7, -0.7], [0.7, 0.05], [0.05, 0.05], [0.05, 0.7], [-0.7, 0.7]])


def test_reflex_wire(mesh):
    """An L-shaped wire: its reflex corner lies inside a face, whose clipped panel follows the
    chord between the wire's entry and exit there (convex glass, a straight edge beam): the
    kept area is the L's and the triangle between that chord and the corner."""
    clip = clip_at_wires(*mesh, closed_wire(mesh, L_WIRE))
    x, y = L_WIRE[:, 0], L_WIRE[:, 1]
    L_area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    X, F, _ = mesh
    face = next(f for f in range(len(F)) if shapely.Polygon(X[F[f]][:, :2]).contains(shapely.Point(0.05, 0.05)))
    ring = shapely.Polygon(X[F[face]][:, :2]).exterior
    entry_exit = shapely.get_coordinates(shapely.intersection(ring, shapely.LineString(np.vstack([L_WIRE, L_WIRE[:1]]))))
    assert len(entry_exit) == 2
    a, b = entry_exit
    tri = 0.5 * abs((a[0] - 0.05) * (b[1] - 0.05) - (a[1] - 0.05) * (b[0] - 0.05))
    assert plan_area(clip) == pytest.approx(L_area + tri, rel=1e-9)
    [corner] = [p for p in clip.panels if p.face == face]
    d = np.roll(corner.polygon[:, :2], -1, axis=0) - corner.polygon[:, :2]
    turns = d[:, 0] * np.roll(d[:, 1], -1) - d[:, 1] * np.roll(d[:, 0], -1)
    assert (turns > 0).all() or (turns < 0).all()          # convex
    beam = clip.edge_beams[0]
    assert not np.any(np.linalg.norm(beam.points[:, :2] - [0.05, 0.05], axis=1) < 1e-9)


def wired_mesh(m, tmp_path, plan, offset):
    # the film's own wire and its fit taken out: "plain" has no wires, "wired" the drawn one
    net = {k: v for k, v in m.meta["net"].items() if k != "wire_fit"}
    m = dataclasses.replace(m, meta={**{k: v for k, v in m.meta.items() if k != "wires"}, "net": net})
    plain, wired = tmp_path / "plain.json", tmp_path / "wired.json"
    write_scmc_mesh(m, plain)
    ws = closed_wire((m.vertices, m.faces, m.edges), plan, offset)
    write_scmc_mesh(dataclasses.replace(m, meta={**m.meta, "wires": ws.as_meta()}), wired)
    return plain, wired


WIRE_ROWS = ("clipped panels planar", "clipped panels convex (-sin worst turn)",
             "edge beam on its faces' planes", "wire distance to gridshell (m)")


def rows_of(stdout: str) -> dict[str, list[str]]:
    return {name: line[len(name):].split() for line in stdout.splitlines()
            for name in WIRE_ROWS if line.startswith(name)}


def test_check_cuts_a_mesh_at_its_wires(window_net, tmp_path):
    plain, wired = wired_mesh(window_net, tmp_path, QUAD, 0.0)
    out = run_cli("check", str(wired))
    assert out.returncode == 0, out.stderr
    rows = rows_of(out.stdout)
    assert sorted(rows) == sorted(WIRE_ROWS) and all(r[-1] == "PASS" for r in rows.values())
    assert float(rows["wire distance to gridshell (m)"][0]) <= 1e-12
    assert float(rows["clipped panels convex (-sin worst turn)"][0]) < 0     # strictly convex
    assert "wires = 1, cut faces = 1 kept, " in out.stdout.splitlines()[0]
    # the file without wires prints the invariants' table as before
    before = run_cli("check", str(plain))
    assert before.returncode == 0
    assert before.stdout == check_mesh(read_scmc_mesh(plain)).table() + "\n"
    assert check_mesh(read_scmc_mesh(wired)).table() == check_mesh(read_scmc_mesh(plain)).table()
    assert out.stdout.splitlines()[2:13] == before.stdout.splitlines()[2:13]


def test_check_fails_a_wire_off_the_gridshell(window_net, tmp_path):
    _, wired = wired_mesh(window_net, tmp_path, QUAD, 0.05)
    out = run_cli("check", str(wired))
    assert out.returncode == 1
    assert rows_of(out.stdout)["wire distance to gridshell (m)"][:2] == ["5.000e-02", "2.8e-03"]
    assert rows_of(out.stdout)["wire distance to gridshell (m)"][-1] == "FAIL"
    assert "wire distance to gridshell (m): 5.000e-02 > 2.8e-03 at wire 0" in out.stderr
    assert run_cli("check", str(wired), "--wire-tol", "0.06").returncode == 0


def test_check_passes_the_reflex_corners_chord(window_net, tmp_path):
    """The L's reflex corner inside a face: its panel follows the chord, and is convex."""
    _, wired = wired_mesh(window_net, tmp_path, L_WIRE, 0.0)
    out = run_cli("check", str(wired))
    assert out.returncode == 0, out.stdout
    row = rows_of(out.stdout)["clipped panels convex (-sin worst turn)"]
    assert float(row[0]) <= 1e-9 and row[-1] == "PASS"


def test_two_open_wires_meeting_at_a_corner(mesh):
    """The U as two wires meeting at (0.7, -0.7): the same cut as one wire, one beam each."""
    W = on_gridshell(mesh, U_WIRE, False)
    k = int(np.flatnonzero(np.all(np.abs(W[:, :2] - [0.7, -0.7]) < 1e-15, axis=1))[0])
    one = clip_at_wires(*mesh, WireSet(wires=(Wire(W, False, "U"),), outline=W))
    two = clip_at_wires(*mesh, WireSet(wires=(Wire(W[:k + 1], False, "a"), Wire(W[k:], False, "b")),
                                       outline=W))
    assert np.array_equal(one.edge_parts, two.edge_parts, equal_nan=True)
    assert np.array_equal(one.node_inside, two.node_inside)
    assert plan_area(two) == pytest.approx(plan_area(one), rel=1e-12)
    a, b = two.edge_beams
    assert np.array_equal(np.vstack([a.points, b.points[1:]]), one.edge_beams[0].points)


def test_quarter_with_a_drum(mesh):
    """A courtyard quarter drawn on the window: façade and drum wires between two mirror lines
    (y = -0.2 and x = -0.2); past each mirror the film is the quarter's mirror image."""
    a = np.linspace(0.5 * np.pi, 0.0, 13)
    drum = np.column_stack([-0.2 + 0.3 * np.cos(a), -0.2 + 0.3 * np.sin(a)])   # clockwise
    facade = np.array([[0.7, -0.2], [0.7, 0.7], [-0.2, 0.7]])
    F_, D_ = on_gridshell(mesh, facade, False), on_gridshell(mesh, drum, False)
    outline = np.vstack([F_, D_])
    ws = WireSet(wires=(Wire(F_, False, "facade"), Wire(D_, False, "drum")), outline=outline)
    clip = clip_at_wires(*mesh, ws)
    quarter = np.vstack([facade, drum])
    below = Polygon(quarter * [1, -1] + [0, -0.4]).intersection(box(-10, -10, 10, -0.2))
    left = Polygon(quarter * [-1, 1] + [-0.4, 0]).intersection(box(-10, -10, -0.2, 10))
    film = shapely.union_all([Polygon(quarter), below, left])
    # the drum turns away from the film: in each face it crosses, the glass follows the chord
    # between entry and exit, at most a sagitta past it (chord ≤ a face's diagonal)
    exact = union_of_faces(mesh).intersection(film).area
    X, F, _ = mesh
    diag = max(np.linalg.norm(X[q][2, :2] - X[q][0, :2]) for q in F)
    sagitta = diag ** 2 / (8 * 0.3)
    assert exact <= plan_area(clip) <= exact + sagitta * np.pi / 2 * 0.3 * 1.5
    assert max(d["max"] for d in clip.wire_distance) <= 1e-12
    for p in clip.panels:                                   # every panel on the film's side
        assert film.buffer(sagitta).covers(Polygon(p.polygon[:, :2]))
        d = np.roll(p.polygon[:, :2], -1, axis=0) - p.polygon[:, :2]
        turns = d[:, 0] * np.roll(d[:, 1], -1) - d[:, 1] * np.roll(d[:, 0], -1)
        assert (turns >= -1e-12).all() or (turns <= 1e-12).all()       # convex


def test_check_refuses_wires_off_the_mesh_in_one_line(window_net, tmp_path):
    plain, _ = wired_mesh(window_net, tmp_path, QUAD, 0.0)
    m = read_scmc_mesh(plain)
    off = np.array([[-0.7, -0.7, 0.0], [1.3, -0.7, 0.0], [1.3, 1.3, 0.0], [-0.7, 0.7, 0.0]])
    for name, wires in (("off", WireSet((Wire(off, True, "w"),), off).as_meta()),
                        ("bad", {"outline": [[0, 0, 0]], "wires": [{"points": "x"}]})):
        path = tmp_path / f"{name}.json"
        write_scmc_mesh(dataclasses.replace(m, meta={**m.meta, "wires": wires}), path)
        out = run_cli("check", str(path))
        assert out.returncode == 2 and out.stdout == ""
        assert len(out.stderr.strip().splitlines()) == 1
    assert "does not reach wire 'w'" in run_cli("check", str(tmp_path / "off.json")).stderr
    assert "meta.wires is not a set of wires" in out.stderr


def test_edge_beam_over_a_notch_is_refused_where_it_leaves():
    """A flat 4 × 4 grid without the cell [1, 2] × [0, 1]; the wire runs 1 mm below that cell's
    top (within the reach tolerance of the cell above it) and has a corner the chord rule
    drops (a right turn inside one cell): the edge beam's piece over the notch has no face,
    and the refusal names a point of it (the chord rule shortens the segments it checks)."""
    ij = np.array([(i, j) for j in range(5) for i in range(5)], float)
    X = np.column_stack([ij, np.zeros(len(ij))])
    cells = [(i, j) for j in range(4) for i in range(4) if (i, j) != (1, 0)]
    F = np.array([[5 * j + i, 5 * j + i + 1, 5 * j + i + 6, 5 * j + i + 5] for i, j in cells])
    E = np.unique(np.sort(np.vstack([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 3]], F[:, [3, 0]]]),
                          axis=1), axis=0)
    W = np.array([[0.5, 0.999], [3.5, 0.999], [3.5, 3.5], [2.5, 3.5], [2.3, 3.3], [2.1, 3.5],
                  [0.5, 3.5]])
    W = np.column_stack([W, np.zeros(len(W))])
    with pytest.raises(SCMCError, match="leaves the S-CMC near") as err:
        clip_at_wires(X, F, E, WireSet(wires=(Wire(W, True, "notched"),), outline=W))
    x, y = (float(v) for v in str(err.value).split("near (")[1].rstrip(")").split(", "))
    assert 1.0 < x < 2.0 and abs(y - 0.999) < 1e-9
