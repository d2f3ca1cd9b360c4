"""Fuzzing film boundaries: scmc-boundary documents, polygons against an independent
simplicity test, and DXF drawings (bulges, circles, blocks, extrusions, broken files).

Properties: a reader returns a boundary or raises :class:`SCMCError` with a one-line
message, without a warning and within a bound; a polygon on an integer grid is accepted
exactly when GEOS calls it simple (``shapely``'s ``LinearRing.is_simple``, an algorithm of
its own) and its points are distinct; the verdict does not change when the polygon is
scaled or moved to site coordinates; the triangle count checked before meshing is that of
the mesh made.
"""

from __future__ import annotations

import io
import math

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

from fuzz_support import examples, nasty_scalar, nasty_value
from scmc.errors import SCMCError
from scmc.film import read_boundary
from scmc.film.wires import Boundary, BoundaryError, boundary_from_json_dict
from test_fuzz_readers import assert_reader_contract, fresh_file

# --- scmc-boundary documents ---------------------------------------------------------------
point = st.one_of(st.lists(st.one_of(st.floats(-10, 10), nasty_scalar), min_size=3, max_size=3),
                  nasty_value)


@st.composite
def boundary_documents(draw):
    n = draw(st.integers(3, 12))
    t = 2 * np.pi * np.arange(n) / n
    pts = np.column_stack([np.cos(t), np.sin(t), np.zeros(n)]) * draw(st.sampled_from([1e-9, 1, 1e6]))
    pts = (pts + draw(st.sampled_from([0.0, 5e6, 1e29]))).tolist()
    for _ in range(draw(st.integers(0, 3))):
        pts[draw(st.integers(0, n - 1))] = draw(point)
    curve = draw(st.sampled_from(["list", "object"]))
    item = pts if curve == "list" else {"points": pts, "closed": draw(st.sampled_from([True, False, 1])),
                                        "free": draw(st.one_of(st.just([]), nasty_value))}
    doc = {"format": "scmc-boundary", "version": 1, "units": draw(st.sampled_from(["m", "mm", "ft"])),
           "curves": [item] * draw(st.integers(1, 2)),
           "planes": draw(st.one_of(st.just([]), st.just([{"point": [0, 0, 0], "normal": [0, 0, 1]}]),
                                    nasty_value))}
    if draw(st.booleans()):
        doc[draw(st.sampled_from(list(doc)))] = draw(nasty_value)
    return doc


@examples(default=80, long=4000)
@given(doc=boundary_documents())
def test_boundary_documents(doc):
    assert_reader_contract(boundary_from_json_dict, doc, bound=10.0)


# --- simplicity against GEOS -----------------------------------------------------------------
@st.composite
def grid_polygons(draw):
    n = draw(st.integers(3, 14))
    return np.array(draw(st.lists(st.tuples(st.integers(0, 20), st.integers(0, 20)),
                                  min_size=n, max_size=n)), dtype=float)


def verdict(q2: np.ndarray, scale: float = 1.0, shift=(0.0, 0.0, 0.0)) -> str:
    pts = np.column_stack([q2, np.zeros(len(q2))]) * scale + np.asarray(shift)
    try:
        from scmc.film.wires import validate_boundary

        validate_boundary(Boundary([pts]))
        return "accepted"
    except BoundaryError as exc:
        return str(exc).split(": ", 1)[1]


@examples(default=150, long=6000)
@given(q=grid_polygons(), scale=st.sampled_from([1e-6, 1e-3, 1.0, 1e3]),
       shift=st.sampled_from([(0.0, 0.0, 0.0), (450e3, 5400e3, 120.0), (-3e6, 1e6, 0.0)]))
def test_simplicity_is_geos_simplicity_at_any_scale_and_place(q, scale, shift):
    from shapely.geometry import LinearRing

    distinct = len(np.unique(q, axis=0)) == len(q)
    assume(distinct)
    ring = LinearRing(q)
    area = abs(0.5 * float(np.dot(q[:, 0], np.roll(q[:, 1], -1)) - np.dot(q[:, 1], np.roll(q[:, 0], -1))))
    here = verdict(q)
    if "collinear" in here:
        assert area == 0
        return
    assume(area > 0)
    assert (here == "accepted") == ring.is_simple, (here, q.tolist())
    # the same verdict wherever float64 still resolves the grid a million times over
    if scale > 1e6 * np.finfo(float).eps * max(abs(c) for c in shift):
        assert verdict(q, scale, shift) == here


# --- the size checked before meshing ------------------------------------------------------------
@st.composite
def star_polygons(draw):
    n = draw(st.integers(5, 40))
    steps = np.array(draw(st.lists(st.floats(0.5, 1.5), min_size=n, max_size=n)))
    t = 2 * math.pi * np.cumsum(steps) / steps.sum()
    r = np.array(draw(st.lists(st.floats(0.5, 1.5), min_size=n, max_size=n)))
    return np.column_stack([r * np.cos(t), r * np.sin(t), np.zeros(n)])


@examples(default=15, long=300)
@given(pts=star_polygons(), fraction=st.sampled_from([1 / 20, 1 / 40]))
def test_triangle_estimate_bounds_the_mesh(pts, fraction):
    from scmc.film.limits import estimated_triangles
    from scmc.film.triangulation import initial_mesh

    b = Boundary([pts])
    try:
        from scmc.film.wires import validate_boundary

        validate_boundary(b)
    except BoundaryError:
        assume(False)
    h = b.size * fraction
    made = len(initial_mesh(b, h).faces)
    assert 0.5 * made <= estimated_triangles(b, h) <= 2.0 * made


# --- DXF drawings --------------------------------------------------------------------------
coord = st.one_of(st.floats(-1e3, 1e3), st.sampled_from([0.0, 1e-320, 1e200, -1e300, 5e6]))
bulge = st.sampled_from([0.0, 0.0, 0.0, 0.2, 1.0, -0.5, 1e9, -1e-12])
extrusion = st.sampled_from([(0, 0, 1), (0, 0, -1), (1, 0, 0), (0.3, -0.4, 0.5), (0, 0, 0)])


@st.composite
def drawings(draw):
    import ezdxf

    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = draw(st.sampled_from([0, 1, 4, 5, 6, 13]))
    msp = doc.modelspace()
    block = doc.blocks.new("B")
    for _ in range(draw(st.integers(0, 3))):
        target = draw(st.sampled_from([msp, msp, block]))
        kind = draw(st.sampled_from(["lw", "lw", "circle", "poly3d", "polyface", "line"]))
        attribs = {"extrusion": draw(extrusion)} if kind in ("lw", "circle") else {}
        try:
            if kind == "lw":
                pts = draw(st.lists(st.tuples(coord, coord, bulge), max_size=7))
                target.add_lwpolyline(pts, format="xyb", close=draw(st.booleans()), dxfattribs=attribs)
            elif kind == "circle":
                target.add_circle((draw(coord), draw(coord), 0.0), draw(st.sampled_from([1.0, 0.0, -1.0, 1e-9])),
                                  dxfattribs=attribs)
            elif kind == "poly3d":
                target.add_polyline3d(draw(st.lists(st.tuples(coord, coord, coord), max_size=6)),
                                      close=draw(st.booleans()))
            elif kind == "polyface":
                target.add_polyface().append_face([(0, 0, 0), (1, 0, 0), (1, 1, 0)])
            else:
                target.add_line((0, 0), (1, 1))
        except (ValueError, ZeroDivisionError, ezdxf.DXFError):
            continue        # ezdxf refuses to draw it: not a file anyone can have
    if draw(st.booleans()):
        msp.add_blockref("B", (draw(coord), 0, 0), dxfattribs={"xscale": draw(st.sampled_from([1, -1, 0.5, 0]))})
    buf = io.StringIO()
    doc.write(buf)
    text = buf.getvalue()
    how = draw(st.sampled_from(["as is", "as is", "truncate", "line"]))
    pos = draw(st.integers(0, 10 ** 6))
    if how == "truncate":
        text = text[:pos % len(text)]
    elif how == "line":
        lines = text.split("\n")
        lines[pos % len(lines)] = draw(st.sampled_from(["", "-1", "nan", "1e400", "LWPOLYLINE", "EOF"]))
        text = "\n".join(lines)
    return text


@examples(default=60, long=3000)
@given(text=drawings(), edge=st.sampled_from([None, None, 0.05, 1e-9]))
def test_dxf_drawings(tmp_path_factory, text, edge):
    path = fresh_file(tmp_path_factory, "b.dxf", text)
    assert_reader_contract(lambda p: read_boundary(p, edge_length=edge), path, bound=20.0)


def test_the_contract_catches_a_traceback():
    """The property can fail: a reader raising anything but SCMCError breaks it."""
    import pytest

    def broken(_):
        raise StopIteration

    with pytest.raises(StopIteration):
        assert_reader_contract(broken, None)
    assert_reader_contract(lambda _: (_ for _ in ()).throw(SCMCError("one line")), None)
