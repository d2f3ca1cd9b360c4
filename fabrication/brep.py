"""B-rep solids straight from planar faces, as ``build123d.Solid``, without any boolean operation.

A prism over an n-gon becomes n + 2 planar faces sewn by construction: the 2n vertices and
3n edges are created once and shared by the faces that meet there (OCP ``BRep_Builder``), so
the shell is closed and watertight without ``BRepBuilderAPI_Sewing``. build123d's own route
(``Face(Wire.make_polygon(...))`` per face, then ``Shell(faces)``) sews the faces, several times
slower per hexahedron (docs/benchmarks.md). Each face is the plane (``Geom_Plane`` through the loop's first
corner, its outward normal) with the loop's wire added by the builder: the loops are outward
and counter-clockwise by construction, so ``BRepBuilderAPI_MakeFace``'s classification of the
wire against the plane (which would silently reverse a clockwise loop) is not needed; it took
half of the building time, and a wrongly oriented loop is now left for BRepCheck_Analyzer to
refuse. So the topology is assembled with OCP and the finished
``TopoDS_Solid`` is wrapped in a ``build123d.Solid`` (a cheap wrapper); volume and bounding boxes
are build123d's. The B-rep check of an export needs OCP alone (``prism_shape``, ``is_valid``):
build123d, whose import pulls in scikit-learn and ezdxf (seconds), is imported only when a
``build123d.Solid`` is asked for.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from OCP.BRep import BRep_Builder
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeVertex
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.Geom import Geom_Plane
from OCP.gp import gp_Dir, gp_Pnt
from OCP.Precision import Precision
from OCP.TopoDS import TopoDS_Face, TopoDS_Shape, TopoDS_Shell, TopoDS_Solid, TopoDS_Wire

from .geometry import polygon_area_vector, prism_loops

if TYPE_CHECKING:
    import build123d as bd


def polyhedron_shape(points: np.ndarray, loops: list[list[int]], normals: np.ndarray) -> TopoDS_Solid:
    """``TopoDS_Solid`` bounded by planar polygons ``loops`` (outward CCW) over shared
    ``points`` (m, 3), with one outward ``normals`` row per loop."""
    builder = BRep_Builder()
    verts = [BRepBuilderAPI_MakeVertex(gp_Pnt(*p)).Vertex() for p in points.tolist()]
    edges: dict[tuple[int, int], object] = {}
    shell = TopoDS_Shell()
    builder.MakeShell(shell)
    pts = points.tolist()
    tolerance = Precision.Confusion_s()   # that of BRepBuilderAPI_MakeFace
    for loop, normal in zip(loops, normals.tolist()):
        wire = TopoDS_Wire()
        builder.MakeWire(wire)
        for i, a in enumerate(loop):
            b = loop[(i + 1) % len(loop)]
            key = (a, b) if a < b else (b, a)
            edge = edges.get(key)
            if edge is None:
                edge = BRepBuilderAPI_MakeEdge(verts[key[0]], verts[key[1]]).Edge()
                edges[key] = edge
            builder.Add(wire, edge if a < b else edge.Reversed())
        wire.Closed(True)
        face = TopoDS_Face()
        builder.MakeFace(face, Geom_Plane(gp_Pnt(*pts[loop[0]]), gp_Dir(*normal)), tolerance)
        builder.Add(face, wire)
        builder.Add(shell, face)
    shell.Closed(True)
    solid = TopoDS_Solid()
    builder.MakeSolid(solid)
    builder.Add(solid, shell)
    return solid


def polyhedron_solid(points: np.ndarray, loops: list[list[int]], normals: np.ndarray) -> bd.Solid:
    """:func:`polyhedron_shape` as a ``build123d.Solid``."""
    import build123d as bd

    return bd.Solid(polyhedron_shape(points, loops, normals))


def prism_shape(base: np.ndarray, offset: np.ndarray) -> TopoDS_Solid:
    """Prism over the planar polygon ``base`` (n, 3), CCW about ``offset`` (3,), as a
    ``TopoDS_Solid``."""
    points = np.concatenate([base, base + offset], axis=0)
    cap = polygon_area_vector(base)
    sides = np.cross(np.roll(base, -1, axis=0) - base, offset)
    normals = np.concatenate([-cap[None], cap[None], sides], axis=0)
    return polyhedron_shape(points, prism_loops(len(base)), normals)


def prism_solid(base: np.ndarray, offset: np.ndarray) -> bd.Solid:
    """:func:`prism_shape` as a ``build123d.Solid``."""
    import build123d as bd

    return bd.Solid(prism_shape(base, offset))


def is_valid(solid: bd.Solid | TopoDS_Shape) -> bool:
    """``BRepCheck_Analyzer`` verdict on the solid (a ``build123d.Solid`` or an OCP shape) and
    all its sub-shapes.

    The analyzer is called directly: ``Solid.is_valid`` turns on its parallel mode, whose
    thread hand-offs cost 10-20 % more CPU on these few-face prisms (measured), and the
    export already runs one checking process per core."""
    return bool(BRepCheck_Analyzer(getattr(solid, "wrapped", solid)).IsValid())


def volume(solid: bd.Solid) -> float:
    return float(solid.volume)


def bounds(solid: bd.Solid) -> tuple[np.ndarray, np.ndarray]:
    """Corners (min, max) of the solid's tight axis-aligned bounding box."""
    box = solid.bounding_box()
    return np.array(tuple(box.min)), np.array(tuple(box.max))
