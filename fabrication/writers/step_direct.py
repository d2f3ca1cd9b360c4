"""Direct STEP AP214 writer for planar polyhedral solids (ISO 10303-21 text, no OCCT).

Same product tree, names, colours and units as :func:`fabrication.writers.step_cadquery.write_step` (cadquery's Assembly), but
the entities are formatted straight from the prism arrays: OCCT's translator's cost per
hexahedron dominates an export of 16,000 parts, while formatting the ~130 entities of a
hexahedron takes a small fraction of it (docs/benchmarks.md). Each solid is a MANIFOLD_SOLID_BREP whose faces are
PLANEs bounded by EDGE_LOOPs of LINE-based EDGE_CURVEs shared between neighbouring faces.
The output is deterministic (fixed time stamp, fixed entity order).
"""

from __future__ import annotations

import operator
import os
from typing import Iterable, Iterator, Sequence

import numpy as np

from ..geometry import prism_loops
from ..part21 import EntityWriter as _Writer, header, real as _r, reals as _reals, string as _s
from ..style import GROUPS, KINDS, kind_style

HEADER = header("S-CMC steel-glass gridshell", "AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }")
SI_LENGTH = {"m": "SI_UNIT($,.METRE.)", "mm": "SI_UNIT(.MILLI.,.METRE.)"}


class _BrepTemplate:
    """The entities of every solid with one face-loop topology, as one %-format string.

    Slots are entity ids relative to the solid's first id, numbers from the solid's value pool
    (vertex coordinates, edge directions and lengths, face normals), and the solid's name; the
    entity order is fixed by the topology, so only the numbers change from solid to solid.
    """

    def __init__(self, loops: Sequence[Sequence[int]], n_points: int) -> None:
        self.n_points = n_points
        edges: dict[tuple[int, int], int] = {}
        for loop in loops:
            for k, a in enumerate(loop):
                b = loop[(k + 1) % len(loop)]
                edges.setdefault((a, b) if a < b else (b, a), len(edges))
        self.edges = np.array(list(edges), dtype=np.int64).reshape(-1, 2)
        n_e, n_f = len(edges), len(loops)
        f_dir, f_len, f_nrm = 3 * n_points, 3 * n_points + 3 * n_e, 3 * n_points + 4 * n_e
        self.pool_size = f_nrm + 3 * n_f
        lines: list[str] = []
        slots: list[tuple[int, int]] = []  # (0, relative id) | (1, pool index) | (2, name)

        def ref(rel: int) -> str:
            slots.append((0, rel))
            return "#%s"

        def num(j: int) -> str:
            slots.append((1, j))
            return "%s"

        def xyz(j: int) -> str:
            return "(" + ",".join(num(j + c) for c in range(3)) + ")"

        def add(body_fn) -> int:
            rel = len(lines)
            lines.append(ref(rel) + "=" + body_fn() + ";\n")
            return rel

        cp = [add(lambda i=i: f"CARTESIAN_POINT('',{xyz(3 * i)})") for i in range(n_points)]
        vp = [add(lambda i=i: f"VERTEX_POINT('',{ref(cp[i])})") for i in range(n_points)]
        done: dict[int, tuple[int, int]] = {}
        faces = []
        for f, loop in enumerate(loops):
            oriented = []
            first_dir = 0
            for k, a in enumerate(loop):
                b = loop[(k + 1) % len(loop)]
                e = edges[(a, b) if a < b else (b, a)]
                if e not in done:
                    lo, hi = self.edges[e]
                    di = add(lambda: f"DIRECTION('',{xyz(f_dir + 3 * e)})")
                    ve = add(lambda: f"VECTOR('',{ref(di)},{num(f_len + e)})")
                    li = add(lambda: f"LINE('',{ref(cp[lo])},{ref(ve)})")
                    done[e] = (add(lambda: f"EDGE_CURVE('',{ref(vp[lo])},{ref(vp[hi])},{ref(li)},.T.)"), di)
                ec, di = done[e]
                if k == 0:
                    first_dir = di
                sense = ".T." if a < b else ".F."
                oriented.append(add(lambda: f"ORIENTED_EDGE('',*,*,{ref(ec)},{sense})"))
            el = add(lambda: "EDGE_LOOP('',(" + ",".join(ref(o) for o in oriented) + "))")
            fob = add(lambda: f"FACE_OUTER_BOUND('',{ref(el)},.T.)")
            nd = add(lambda: f"DIRECTION('',{xyz(f_nrm + 3 * f)})")
            ax = add(lambda: f"AXIS2_PLACEMENT_3D('',{ref(cp[loop[0]])},{ref(nd)},{ref(first_dir)})")
            pl = add(lambda: f"PLANE('',{ref(ax)})")
            faces.append(add(lambda: f"ADVANCED_FACE('',({ref(fob)}),{ref(pl)},.T.)"))
        shell = add(lambda: "CLOSED_SHELL('',(" + ",".join(ref(f) for f in faces) + "))")

        def msb() -> str:
            slots.append((2, 0))
            return f"MANIFOLD_SOLID_BREP(%s,{ref(shell)})"

        self.last = add(msb)
        self.count = len(lines)
        self.text = "".join(lines)
        self.slots = slots
        self._pick = None

    def pool(self, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """Vertex coordinates, unit edge directions, edge lengths and unit face normals."""
        d = points[self.edges[:, 1]] - points[self.edges[:, 0]]
        length = np.sqrt((d * d).sum(axis=1))
        n = normals / np.sqrt((normals * normals).sum(axis=1))[:, None]
        return np.concatenate([points.ravel(), (d / length[:, None]).ravel(), length, n.ravel()])

    def render(self, first_id: int, pool: np.ndarray, name: str) -> str:
        if self._pick is None:
            # slot -> index into [entity ids..., numbers..., name]
            index = [k if t == 0 else self.count + k if t == 1 else self.count + self.pool_size
                     for t, k in self.slots]
            self._pick = operator.itemgetter(*index)
        ids = list(map(str, range(first_id, first_id + self.count)))
        return self.text % self._pick(ids + _reals(pool) + [_s(name)])


def _brep(w: _Writer, name: str, points: np.ndarray, loops: Sequence[Sequence[int]], normals: np.ndarray,
          cache: dict) -> int:
    """Entities of one closed polyhedral solid; returns the MANIFOLD_SOLID_BREP id."""
    key = (len(points), tuple(map(tuple, loops)))
    template = cache.get(key)
    if template is None:
        template = cache[key] = _BrepTemplate(loops, len(points))
    first = w.next
    w.lines.append(template.render(first, template.pool(points, normals), name))
    w.next += template.count
    return first + template.last


def _product(w: _Writer, name: str, ctx: dict[str, int], items: list[int], brep: bool) -> tuple[int, int]:
    """PRODUCT … SHAPE_DEFINITION_REPRESENTATION; returns (product definition, representation)."""
    prod = w.add(f"PRODUCT({_s(name)},{_s(name)},'',(#{ctx['pc']}))")
    pdf = w.add(f"PRODUCT_DEFINITION_FORMATION('','',#{prod})")
    pd = w.add(f"PRODUCT_DEFINITION('design','',#{pdf},#{ctx['pdc']})")
    pds = w.add(f"PRODUCT_DEFINITION_SHAPE('','',#{pd})")
    kind = "ADVANCED_BREP_SHAPE_REPRESENTATION" if brep else "SHAPE_REPRESENTATION"
    rep = w.add(f"{kind}('',(" + ",".join(f"#{i}" for i in [ctx["ax"]] + items) + f"),#{ctx['geo']})")
    w.add(f"SHAPE_DEFINITION_REPRESENTATION(#{pds},#{rep})")
    w.add(f"PRODUCT_RELATED_PRODUCT_CATEGORY('part',$,(#{prod}))")
    return pd, rep


def _link(w: _Writer, ctx: dict[str, int], serial: int, name: str, parent: tuple[int, int],
          child: tuple[int, int]) -> None:
    """Place ``child`` in ``parent`` with the identity transformation."""
    nauo = w.add(f"NEXT_ASSEMBLY_USAGE_OCCURRENCE('{serial}',{_s(name)},'',#{parent[0]},#{child[0]},$)")
    pds = w.add(f"PRODUCT_DEFINITION_SHAPE('Placement','Placement of an item',#{nauo})")
    idt = w.add(f"ITEM_DEFINED_TRANSFORMATION('','',#{ctx['ax']},#{ctx['ax']})")
    rel = w.add(f"( REPRESENTATION_RELATIONSHIP('','',#{child[1]},#{parent[1]}) "
                f"REPRESENTATION_RELATIONSHIP_WITH_TRANSFORMATION(#{idt}) "
                "SHAPE_REPRESENTATION_RELATIONSHIP() )")
    w.add(f"CONTEXT_DEPENDENT_SHAPE_REPRESENTATION(#{rel},#{pds})")


def _context(w: _Writer, units: str) -> dict[str, int]:
    ctx = {}
    ac = w.add("APPLICATION_CONTEXT('core data for automotive mechanical design processes')")
    w.add(f"APPLICATION_PROTOCOL_DEFINITION('international standard','automotive_design',2000,#{ac})")
    ctx["pc"] = w.add(f"PRODUCT_CONTEXT('',#{ac},'mechanical')")
    ctx["pdc"] = w.add(f"PRODUCT_DEFINITION_CONTEXT('part definition',#{ac},'design')")
    lu = w.add(f"( LENGTH_UNIT() NAMED_UNIT(*) {SI_LENGTH[units]} )")
    au = w.add("( NAMED_UNIT(*) PLANE_ANGLE_UNIT() SI_UNIT($,.RADIAN.) )")
    su = w.add("( NAMED_UNIT(*) SI_UNIT($,.STERADIAN.) SOLID_ANGLE_UNIT() )")
    tol = 1e-7 if units == "m" else 1e-4
    un = w.add(f"UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE({_r(tol)}),#{lu},"
               "'distance_accuracy_value','confusion accuracy')")
    ctx["geo"] = w.add(f"( GEOMETRIC_REPRESENTATION_CONTEXT(3) GLOBAL_UNCERTAINTY_ASSIGNED_CONTEXT((#{un})) "
                       f"GLOBAL_UNIT_ASSIGNED_CONTEXT((#{lu},#{au},#{su})) "
                       "REPRESENTATION_CONTEXT('Context #1','3D Context with UNIT and UNCERTAINTY') )")
    o = w.add("CARTESIAN_POINT('',(0.,0.,0.))")
    z = w.add("DIRECTION('',(0.,0.,1.))")
    x = w.add("DIRECTION('',(1.,0.,0.))")
    ctx["ax"] = w.add(f"AXIS2_PLACEMENT_3D('',#{o},#{z},#{x})")
    for kind, style in KINDS.items():
        ctx["style-" + kind] = _style(w, style.rgb)
    return ctx


def _style(w: _Writer, rgb: tuple[float, float, float]) -> int:
    """The presentation style of one colour."""
    col = w.add(f"COLOUR_RGB('',{_r(rgb[0])},{_r(rgb[1])},{_r(rgb[2])})")
    fasc = w.add(f"FILL_AREA_STYLE_COLOUR('',#{col})")
    fas = w.add(f"FILL_AREA_STYLE('',(#{fasc}))")
    ssfa = w.add(f"SURFACE_STYLE_FILL_AREA(#{fas})")
    sss = w.add(f"SURFACE_SIDE_STYLE('',(#{ssfa}))")
    ssu = w.add(f"SURFACE_STYLE_USAGE(.BOTH.,#{sss})")
    return w.add(f"PRESENTATION_STYLE_ASSIGNMENT((#{ssu}))")


def write_step_direct(parts: Iterable[tuple[str, str, np.ndarray, Sequence[Sequence[int]], np.ndarray]],
                      path: str | os.PathLike, units: str) -> int:
    """Write (name, kind, points, outward CCW face loops, face normals) solids as one assembly.

    Tree: ``gridshell`` → ``beams`` / ``nodes`` / ``panels`` → parts; colour per kind.
    Returns the number of parts written.
    """
    w = _Writer()
    ctx = _context(w, units)
    root = _product(w, "gridshell", ctx, [], brep=False)
    groups = {g: _product(w, g, ctx, [], brep=False) for g in GROUPS}
    serial = 0
    for g in GROUPS:
        serial += 1
        _link(w, ctx, serial, g, root, groups[g])
    styled = []
    count = 0
    cache: dict = {}
    for name, kind, points, loops, normals in parts:
        style = kind_style(kind)
        if style.group not in groups:    # the edge beams' group, added when the first comes
            groups[style.group] = _product(w, style.group, ctx, [], brep=False)
            ctx["style-" + kind] = _style(w, style.rgb)
            serial += 1
            _link(w, ctx, serial, style.group, root, groups[style.group])
        brep = _brep(w, name, points, loops, normals, cache)
        styled.append(w.add(f"STYLED_ITEM('color',(#{ctx['style-' + kind]}),#{brep})"))
        part = _product(w, name, ctx, [brep], brep=True)
        serial += 1
        _link(w, ctx, serial, name, groups[style.group], part)
        count += 1
    for chunk in range(0, len(styled), 1000):
        items = ",".join(f"#{s}" for s in styled[chunk:chunk + 1000])
        w.add(f"MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_REPRESENTATION('',({items}),#{ctx['geo']})")
    w.save(path, HEADER)
    return count


def prism_records(name: str, kind: str, base: np.ndarray,
                  offset: np.ndarray) -> tuple[str, str, np.ndarray, Sequence[Sequence[int]], np.ndarray]:
    """(name, kind, points, loops, normals) of the prism over ``base`` (CCW about ``offset``)."""
    n = len(base)
    points = np.concatenate([base, base + offset], axis=0)
    nxt = np.concatenate([base[1:], base[:1]], axis=0)
    x, y, z = base.T
    x1, y1, z1 = nxt.T
    cap = 0.5 * np.array([(y * z1 - z * y1).sum(), (z * x1 - x * z1).sum(), (x * y1 - y * x1).sum()])
    d = nxt - base
    ox, oy, oz = offset
    sides = np.stack([d[:, 1] * oz - d[:, 2] * oy, d[:, 2] * ox - d[:, 0] * oz,
                      d[:, 0] * oy - d[:, 1] * ox], axis=1)
    normals = np.concatenate([-cap[None], cap[None], sides], axis=0)
    return name, kind, points, prism_loops(n), normals


def iter_records(items: Iterable[tuple[str, str, np.ndarray, np.ndarray]]) -> Iterator:
    for name, kind, base, offset in items:
        yield prism_records(name, kind, base, offset)
