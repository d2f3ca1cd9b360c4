"""Boundary curves from a DXF drawing, read as the CAD program drew them.

Every closed curve of model space is a wire: LWPOLYLINE and 2-D/3-D POLYLINE (with their arcs,
the *bulges*), CIRCLE, closed ELLIPSE and SPLINE, also inside blocks placed by INSERT (at the
insert's position, scale and rotation).  Each goes through ezdxf's own machinery: the block
references are exploded by ``ezdxf.disassemble.recursive_decompose`` and each entity becomes a
world-coordinate ``ezdxf.path.Path`` by ``make_path``, which applies the entity's object
coordinate system (its extrusion direction: a curve drawn with extrusion (0, 0, -1) is the
mirror image of its 2-D coordinates, a vertical one stands up).  Arcs and curves are flattened
to pieces no longer than the film's edge length, so the film's boundary follows them as
closely as its own triangles do.  Polyface and polygon meshes are surfaces, not wires: they
are refused by name.  Units come from ``$INSUNITS``.
"""

from __future__ import annotations

import math
import os

import numpy as np

from ..validation import magnitude_problem, regular_file
from .wires import Boundary, BoundaryError, validate_boundary

# $INSUNITS codes: kept as m / mm, inches, feet and centimetres converted to metres
DXF_UNITS = {0: ("m", 1.0), 1: ("m", 0.0254), 2: ("m", 0.3048), 4: ("mm", 1.0), 5: ("m", 0.01),
             6: ("m", 1.0)}
WIRES = ("LWPOLYLINE", "POLYLINE", "CIRCLE", "ELLIPSE", "SPLINE")
# Flattening that would make more points than this is refused before it starts (a film's
# triangle budget is far smaller; see scmc.film.limits).
MAX_FLAT_POINTS = 2_000_000
# Pieces of each Bézier segment used to measure its length before flattening it.
_LENGTH_SAMPLES = 16
# Cubic Béziers per full turn of an arc (ezdxf's make_path ``segments``): a span of 5.6 deg
# departs from the circle by 1.6e-11 of its radius, far below the 1e-9 of every boundary test
# (4 per turn, ezdxf's default, depart by 2.7e-4).
ARC_SEGMENTS = 64


def read_document(path: str | os.PathLike):
    """The ezdxf document of ``path``; a missing, truncated or foreign file is one line."""
    import ezdxf

    path = regular_file(path, "boundary DXF", BoundaryError)
    try:
        return path, ezdxf.readfile(path)
    except OSError as exc:
        if exc.strerror is None:      # ezdxf's own "not a DXF file", not the system's
            raise BoundaryError(f"cannot read {path} as DXF: no DXF header") from None
        raise BoundaryError(f"cannot read {path}: {exc.strerror}") from None
    except Exception as exc:  # noqa: BLE001 - ezdxf's parser fails on broken files with any type
        reason = str(exc).splitlines()[0][:120] if str(exc) else exc.__class__.__name__
        raise BoundaryError(f"cannot read {path} as DXF: {reason}") from None


def read_boundary_dxf(path: str | os.PathLike, edge_length: float | None = None) -> Boundary:
    """Closed curves of a DXF's model space (see the module docstring), arcs flattened to
    ``edge_length`` in the boundary's units (default: a 40th of the drawing's size)."""
    path, doc = read_document(path)
    code = doc.header.get("$INSUNITS", 0)
    if code not in DXF_UNITS:
        raise BoundaryError(f"{path}: unsupported $INSUNITS {code} (use mm, cm, m, in or ft)")
    units, scale = DXF_UNITS[code]
    paths = _closed_paths(doc, path)
    if not paths:
        raise BoundaryError(f"{path}: no closed curve (LWPOLYLINE, POLYLINE, CIRCLE, ELLIPSE, "
                            f"SPLINE) in model space")
    control = [np.array([tuple(v) for v in p.control_vertices()], dtype=float) for _, p in paths]
    everything = np.concatenate(control)
    centre = everything.mean(axis=0)
    size = float(np.linalg.norm(np.ptp(everything, axis=0)))
    h = size / 40 if edge_length is None else edge_length / scale
    if not (math.isfinite(size) and size > 0 and h > 0):
        raise BoundaryError(f"{path}: the curves have no extent")
    reach = sum(float(np.linalg.norm(np.diff(c, axis=0), axis=1).sum()) for c in control) / h
    if not reach <= MAX_FLAT_POINTS:
        raise BoundaryError(f"{path}: flattening the curves to the edge length {h * scale:.3g} "
                            f"{units} would take {reach:.3g} points (at most {MAX_FLAT_POINTS:,}): "
                            f"use a larger --edge-length")
    curves = [(flatten(p, h, centre) + centre) * scale for _, p in paths]
    boundary = Boundary(curves, units=units, source=str(path))
    validate_boundary(boundary)
    return boundary


def _closed_paths(doc, path) -> list[tuple[str, object]]:
    """(label, world-coordinate path) of every closed wire, blocks exploded, in drawing order."""
    from ezdxf import path as dxfpath
    from ezdxf.disassemble import recursive_decompose

    out = []
    for entity in recursive_decompose(doc.modelspace()):
        kind = entity.dxftype()
        if kind not in WIRES:
            continue
        label = f"{kind} {entity.dxf.get('handle', None) or '(in a block)'}"
        if kind == "POLYLINE" and (entity.is_poly_face_mesh or entity.is_polygon_mesh):
            raise BoundaryError(f"{path}: {label} is a {'polyface' if entity.is_poly_face_mesh else 'polygon'} "
                                f"mesh, a surface: draw the boundary as closed polylines")
        try:
            p = dxfpath.make_path(entity, segments=ARC_SEGMENTS)
        except (ValueError, ArithmeticError, TypeError) as exc:   # degenerate arcs, splines
            raise BoundaryError(f"{path}: {label} cannot be used ({exc})") from None
        if len(p) == 0:
            continue
        control = np.array([tuple(v) for v in p.control_vertices()], dtype=float)
        if not np.isfinite(control).all():
            raise BoundaryError(f"{path}: {label} has a coordinate that is not finite")
        problem = magnitude_problem(control[np.abs(control) > 1])   # before any squared length
        if problem is not None:
            raise BoundaryError(f"{path}: {label}: coordinate {problem}")
        ends = control[[0, -1]]
        extent = np.ptp(control, axis=0)
        if np.linalg.norm(ends[1] - ends[0]) > 1e-9 * float(np.linalg.norm(extent)):
            raise BoundaryError(f"{path}: {label} is open: a film needs closed wires")
        out.append((label, p))
    return out


def flatten(p, h: float, centre: np.ndarray) -> np.ndarray:
    """Points of a closed path relative to ``centre`` (closing point not repeated).

    Straight pieces are kept as drawn. Each run of consecutive Bézier pieces (an arc of several
    5.6 deg spans, a spline) is cut at ``n = ceil(S / h)`` points equally spaced along its
    length ``S``, each evaluated on its Bézier: chords of at most ``h``, and a run shorter
    than ``h`` (a small fillet) is one chord, not a cluster of slivers."""
    from ezdxf.math import Bezier3P, Bezier4P, Vec3
    from ezdxf.path import Command

    c = Vec3(*centre)
    here = Vec3(p.start) - c
    out: list[np.ndarray] = [np.array([tuple(here)])]
    run: list = []                      # the Bézier pieces of the current run
    for cmd in p.commands():
        end = Vec3(cmd.end) - c
        if cmd.type == Command.CURVE4_TO:
            run.append(Bezier4P([here, Vec3(cmd.ctrl1) - c, Vec3(cmd.ctrl2) - c, end]))
        elif cmd.type == Command.CURVE3_TO:
            run.append(Bezier3P([here, Vec3(cmd.ctrl) - c, end]))
        else:
            if run:
                out.append(_cut_run(run, h))
                run = []
            out.append(np.array([tuple(end)]))
        here = end
    if run:
        out.append(_cut_run(run, h))
    pts = np.concatenate(out)
    # a closed flag on a polyline that also repeats its first point gives a piece of length 0
    step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    keep = np.concatenate([[True], step > 1e-12 * max(float(np.abs(pts).max()), 1e-300)])
    pts = pts[keep]
    return pts[:-1]      # the path ends where it starts


def _cut_run(run: list, h: float) -> np.ndarray:
    """Points at equal arc length (about ``h`` apart, the run's end included, its start not)
    along consecutive Bézier pieces, each on its curve (arc length from 16 chords a piece)."""
    t = np.linspace(0.0, 1.0, _LENGTH_SAMPLES + 1)
    arcs = []
    for curve in run:
        fine = np.array([tuple(v) for v in curve.approximate(_LENGTH_SAMPLES)], dtype=float)
        arcs.append(np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(fine, axis=0), axis=1))]))
    starts = np.concatenate([[0.0], np.cumsum([a[-1] for a in arcs])])
    total = float(starts[-1])
    n = max(1, math.ceil(total / h - 1e-9))
    points = []
    for target in total * np.arange(1, n + 1) / n:
        k = min(int(np.searchsorted(starts, target, side="right")) - 1, len(run) - 1)
        local = np.interp(target - starts[k], arcs[k], t)
        points.append(tuple(run[k].point(float(local))))
    return np.array(points, dtype=float)
