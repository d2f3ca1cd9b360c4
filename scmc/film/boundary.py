"""The boundary of a film: fixed wires (closed polylines) and free edges sliding on planes.

A boundary is one or more closed curves.  Each curve is a fixed wire, except for *free runs*:
consecutive points ``start, start+1, ..., end`` (cyclic) that lie in a plane; the segments of
a run are free edges of the film that slide on that plane.  The natural boundary condition of
area at fixed volume makes the film meet the plane at a right angle there, so the edge is a
planar curvature line (Joachimsthal) and the film can be reflected in the plane.  A point shared
by two runs on different planes slides on their line of intersection; any other run end point
stays on the wire.  Readers: :func:`read_boundary_json` (``scmc-boundary`` JSON, see
``docs/boundary-format.md``) and :func:`read_boundary_dxf` (closed LWPOLYLINE / 3-D POLYLINE).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SCMCError
from ..validation import parse_json, read_text, regular_file

UNITS = ("m", "mm")
# $INSUNITS codes read from a DXF: kept as m / mm, anything else converted to metres
_DXF_UNITS = {0: ("m", 1.0), 1: ("m", 0.0254), 2: ("m", 0.3048), 4: ("mm", 1.0), 5: ("m", 0.01),
              6: ("m", 1.0)}


class BoundaryError(SCMCError):
    """A boundary file or curve set that cannot bound a film (the message says where)."""


@dataclass(frozen=True)
class Plane:
    point: np.ndarray
    normal: np.ndarray          # unit

    def distance(self, p: np.ndarray) -> np.ndarray:
        return (np.asarray(p) - self.point) @ self.normal


@dataclass(frozen=True)
class FreeRun:
    """Points ``start .. end`` (cyclic, inclusive) of one curve slide on ``planes[plane]``."""

    start: int
    end: int
    plane: int


@dataclass
class Boundary:
    """Closed curves (``(n_k, 3)`` arrays, last point not repeated) with their free runs."""

    curves: list[np.ndarray]
    planes: list[Plane] = field(default_factory=list)
    free: list[list[FreeRun]] = field(default_factory=list)
    units: str = "m"
    source: str = "boundary"

    def __post_init__(self) -> None:
        if not self.free:
            self.free = [[] for _ in self.curves]

    @property
    def points(self) -> np.ndarray:
        return np.concatenate(self.curves)

    @property
    def size(self) -> float:
        """Diagonal of the bounding box (the length scale of tolerances)."""
        p = self.points
        return float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))

    @property
    def has_free_edges(self) -> bool:
        return any(self.free)

    def segment_planes(self, k: int) -> list[int | None]:
        """For each segment ``(i, i+1)`` of curve ``k``: the plane it slides on, or None."""
        n = len(self.curves[k])
        out: list[int | None] = [None] * n
        for run in self.free[k]:
            i = run.start
            while i != run.end:
                out[i] = run.plane
                i = (i + 1) % n
        return out


def _fail(source: str, message: str) -> BoundaryError:
    return BoundaryError(f"{source}: {message}")


def _vector(value: Any, where: str, source: str) -> np.ndarray:
    if (not isinstance(value, list) or len(value) != 3
            or not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in value)):
        raise _fail(source, f"{where} must be a list of three numbers")
    v = np.array(value, dtype=float)
    if not np.all(np.isfinite(v)):
        raise _fail(source, f"{where} is not finite")
    return v


def _index(value: Any, where: str, n: int, source: str) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value < n:
        raise _fail(source, f"{where} must be a point index in 0..{n - 1}")
    return value


def boundary_from_json_dict(data: Any, source: str = "boundary") -> Boundary:
    """Parse an ``scmc-boundary`` JSON document (already decoded) and validate it."""
    if not isinstance(data, dict) or data.get("format") != "scmc-boundary":
        raise _fail(source, "not an scmc-boundary file (field 'format' must be 'scmc-boundary')")
    if data.get("version") != 1:
        raise _fail(source, "field 'version' must be 1")
    units = data.get("units", "m")
    if units not in UNITS:
        raise _fail(source, f"field 'units' must be one of {', '.join(UNITS)}")
    planes = []
    raw_planes = data.get("planes", [])
    if not isinstance(raw_planes, list):
        raise _fail(source, "field 'planes' must be a list")
    for p, item in enumerate(raw_planes):
        if not isinstance(item, dict):
            raise _fail(source, f"planes[{p}] must be an object with 'point' and 'normal'")
        point = _vector(item.get("point"), f"planes[{p}].point", source)
        normal = _vector(item.get("normal"), f"planes[{p}].normal", source)
        length = np.linalg.norm(normal)
        if length == 0:
            raise _fail(source, f"planes[{p}].normal is zero")
        planes.append(Plane(point, normal / length))
    curves_raw = data.get("curves")
    if not isinstance(curves_raw, list) or not curves_raw:
        raise _fail(source, "field 'curves' must be a non-empty list of closed polylines")
    curves, free = [], []
    for k, item in enumerate(curves_raw):
        where = f"curves[{k}]"
        runs_raw: Any = []
        if isinstance(item, dict):
            if item.get("closed", True) is not True:
                raise _fail(source, f"{where} is open ('closed' is false): a film needs closed wires")
            runs_raw = item.get("free", [])
            item = item.get("points")
        if not isinstance(item, list) or len(item) < 3:
            raise _fail(source, f"{where} must be a list of at least three [x, y, z] points")
        pts = np.array([_vector(q, f"{where}[{i}]", source) for i, q in enumerate(item)])
        if not isinstance(runs_raw, list):
            raise _fail(source, f"{where}.free must be a list")
        runs = []
        for r, run in enumerate(runs_raw):
            if not isinstance(run, dict):
                raise _fail(source, f"{where}.free[{r}] must be an object with 'from', 'to', 'plane'")
            runs.append(FreeRun(_index(run.get("from"), f"{where}.free[{r}].from", len(pts), source),
                                _index(run.get("to"), f"{where}.free[{r}].to", len(pts), source),
                                _index(run.get("plane"), f"{where}.free[{r}].plane", len(planes),
                                       source)))
        curves.append(pts)
        free.append(runs)
    boundary = Boundary(curves, planes, free, units, source)
    validate_boundary(boundary)
    return boundary


def read_boundary_json(path: str | os.PathLike) -> Boundary:
    """A boundary file (``docs/boundary-format.md``), read through the shared input rules of
    :mod:`scmc.validation`: a regular file only (a FIFO would block), UTF-8, JSON without
    NaN, Infinity or integers too long to convert."""
    text = read_text(path, "boundary file", BoundaryError)
    data = parse_json(text, str(path), BoundaryError)
    return boundary_from_json_dict(data, source=str(path))


def read_boundary_dxf(path: str | os.PathLike) -> Boundary:
    """Closed LWPOLYLINEs (at their elevation) and 3-D POLYLINEs of a DXF's model space, as
    drawn in Rhino or AutoCAD; units from ``$INSUNITS``.  Free edges are not expressed in DXF."""
    import ezdxf

    path = regular_file(path, "boundary DXF", BoundaryError)
    try:
        doc = ezdxf.readfile(path)
    except (OSError, ezdxf.DXFError, UnicodeDecodeError, ValueError) as exc:
        raise BoundaryError(f"cannot read {path} as DXF: {exc}") from None
    code = doc.header.get("$INSUNITS", 0)
    if code not in _DXF_UNITS:
        raise BoundaryError(f"{path}: unsupported $INSUNITS {code} (use mm, cm, m, in or ft)")
    units, scale = _DXF_UNITS[code]
    curves = []
    for entity in doc.modelspace():
        kind = entity.dxftype()
        handle = entity.dxf.get("handle", "?")
        if kind == "LWPOLYLINE":
            z = float(entity.dxf.get("elevation", 0.0))
            pts = np.array([[p[0], p[1], z] for p in entity.get_points("xy")], dtype=float)
            closed = bool(entity.closed)
        elif kind == "POLYLINE":
            pts = np.array([list(v.dxf.location) for v in entity.vertices], dtype=float)
            closed = bool(entity.is_closed)
        else:
            continue
        if len(pts) >= 2 and np.allclose(pts[0], pts[-1], rtol=0, atol=1e-12 * (1 + abs(pts).max())):
            pts, closed = pts[:-1], True    # closed by repeating the first point
        if not closed:
            raise BoundaryError(f"{path}: {kind} {handle} is open: a film needs closed wires")
        curves.append(pts * scale)
    if not curves:
        raise BoundaryError(f"{path}: no closed LWPOLYLINE or POLYLINE in model space")
    boundary = Boundary(curves, units=units, source=str(path))
    validate_boundary(boundary)
    return boundary


def read_boundary(path: str | os.PathLike) -> Boundary:
    """A boundary from ``.json`` or ``.dxf`` (chosen by extension)."""
    if str(path).lower().endswith(".dxf"):
        return read_boundary_dxf(path)
    return read_boundary_json(path)


def best_fit_plane(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroid and an orthonormal frame ``(u, v, n)`` (rows) of the least-squares plane."""
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c)
    frame = vt.copy()
    if np.linalg.det(frame) < 0:
        frame[1] *= -1
    return c, frame


def polygon_area_2d(q: np.ndarray) -> float:
    """Signed (counter-clockwise positive) area of a closed 2-D polygon."""
    x, y = q[:, 0], q[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _segments_cross(a0, a1, b0, b1, tol: float) -> np.ndarray:
    """Which 2-D segment pairs (broadcast) properly cross or touch, within ``tol``."""
    def orient(p, q, r):
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])
    d1, d2 = orient(b0, b1, a0), orient(b0, b1, a1)
    d3, d4 = orient(a0, a1, b0), orient(a0, a1, b1)
    return (d1 * d2 <= tol) & (d3 * d4 <= tol)


def self_intersection(q: np.ndarray, tol: float) -> tuple[int, int] | None:
    """First pair of non-adjacent segments of a closed 2-D polygon that meet, or None."""
    n = len(q)
    a0, a1 = q, np.roll(q, -1, axis=0)
    hit = _segments_cross(a0[:, None], a1[:, None], a0[None], a1[None], tol)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    gap = (j - i) % n
    hit &= (gap > 1) & (gap < n - 1) & (i < j)
    where = np.argwhere(hit)
    return (int(where[0, 0]), int(where[0, 1])) if len(where) else None


def curves_cross(p: np.ndarray, q: np.ndarray, tol: float) -> bool:
    a0, a1 = p, np.roll(p, -1, axis=0)
    b0, b1 = q, np.roll(q, -1, axis=0)
    return bool(_segments_cross(a0[:, None], a1[:, None], b0[None], b1[None], tol).any())


def validate_boundary(b: Boundary) -> None:
    """Refuse repeated points, degenerate or self-intersecting curves and free runs off their
    plane, each with a message naming the curve and point."""
    size = b.size
    if not size > 0:
        raise _fail(b.source, "all boundary points coincide")
    tol = 1e-9 * size
    for k, pts in enumerate(b.curves):
        d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
        d[np.diag_indices(len(pts))] = np.inf
        i, j = np.unravel_index(np.argmin(d), d.shape)
        if d[i, j] <= tol:
            i, j = sorted((int(i), int(j)))
            raise _fail(b.source, f"curve {k}: points {i} and {j} are repeated "
                                  f"(the closing point is implied, do not repeat it)")
        c, frame = best_fit_plane(pts)
        q = (pts - c) @ frame[:2].T
        if np.linalg.svd(pts - c, compute_uv=False)[1] <= 1e-9 * size:
            raise _fail(b.source, f"curve {k} encloses no area (its points are collinear)")
        hit = self_intersection(q, 1e-12 * size ** 2)
        if hit is not None:
            raise _fail(b.source, f"curve {k} intersects itself (segments {hit[0]} and {hit[1]})")
        for r, run in enumerate(b.free[k]):
            if run.start == run.end:
                raise _fail(b.source, f"curve {k} free run {r}: 'from' and 'to' are the same point")
            plane = b.planes[run.plane]
            idx = [(run.start + t) % len(pts) for t in range((run.end - run.start) % len(pts) + 1)]
            off = np.abs(plane.distance(pts[idx]))
            if off.max() > 1e-9 * size:
                bad = idx[int(np.argmax(off))]
                raise _fail(b.source, f"curve {k} point {bad} of free run {r} is {off.max():.3g} "
                                      f"off plane {run.plane}")
        if all(p is not None for p in b.segment_planes(k)):
            raise _fail(b.source, f"curve {k} is free all round: a film needs a fixed wire")
    for k in range(len(b.curves)):
        for m in range(k + 1, len(b.curves)):
            gap = np.linalg.norm(b.curves[k][:, None] - b.curves[m][None], axis=2).min()
            if gap <= tol:
                raise _fail(b.source, f"curves {k} and {m} touch")


def cap_centre(b: Boundary, k: int) -> np.ndarray:
    """Apex of the cone that closes curve ``k`` for the volume: its centroid, moved onto every
    plane its free runs slide on (so the enclosure there is bounded by those planes)."""
    pts = b.curves[k]
    c = pts.mean(axis=0)
    ids = sorted({run.plane for run in b.free[k]})
    if not ids:
        return c
    n = np.array([b.planes[i].normal for i in ids])
    d = np.array([b.planes[i].normal @ b.planes[i].point for i in ids])
    # nearest point to c on the intersection of the planes: c + n^T y with n n^T y = d - n c
    y, *_ = np.linalg.lstsq(n @ n.T, d - n @ c, rcond=None)
    p = c + n.T @ y
    if np.abs(n @ p - d).max() > 1e-9 * b.size:
        raise _fail(b.source, f"the planes of curve {k}'s free runs have no common point")
    return p


def polyline_length(pts: np.ndarray) -> float:
    return float(np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1).sum())


def describe(b: Boundary) -> str:
    n = sum(len(c) for c in b.curves)
    return f"{len(b.curves)} curve(s), {n} points, {sum(map(len, b.free))} free run(s)"


__all__ = ["Boundary", "BoundaryError", "FreeRun", "Plane", "read_boundary", "read_boundary_json",
           "read_boundary_dxf", "boundary_from_json_dict", "validate_boundary", "cap_centre",
           "best_fit_plane", "polygon_area_2d", "polyline_length"]
