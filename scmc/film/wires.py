"""The boundary of a film: fixed wires (closed polylines) and free edges sliding on planes.

A boundary is one or more closed curves.  Each curve is a fixed wire, except for *free runs*:
consecutive points ``start, start+1, ..., end`` (cyclic) that lie in a plane; the segments of
a run are free edges of the film that slide on that plane.  The natural boundary condition of
area at fixed volume makes the film meet the plane at a right angle there, so the edge is a
planar curvature line (Joachimsthal) and the film can be reflected in the plane.  A point shared
by two runs on different planes slides on their line of intersection; any other run end point
stays on the wire.  Readers: :func:`read_boundary_json` (``scmc-boundary`` JSON, see
``docs/boundary-format.md``) and :func:`scmc.film.drawing.read_boundary_dxf` (closed curves of a
drawing, through ezdxf's path machinery).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SCMCError
from ..validation import MAX_MAGNITUDE, magnitude_problem, parse_json, read_text
from .polygon import gap_between, nearest_pair, polygon_area_2d, self_intersection

UNITS = ("m", "mm")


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

    def translated(self, offset: np.ndarray) -> "Boundary":
        """The same boundary moved by ``offset`` (curves and planes)."""
        return Boundary([c + offset for c in self.curves],
                        [Plane(p.point + offset, p.normal) for p in self.planes],
                        self.free, self.units, self.source)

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


def best_fit_plane(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroid and an orthonormal frame ``(u, v, n)`` (rows) of the least-squares plane."""
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c, full_matrices=False)   # U would be n x n
    frame = vt.copy()
    if np.linalg.det(frame) < 0:
        frame[1] *= -1
    return c, frame


def validate_boundary(b: Boundary) -> None:
    """Refuse coordinates out of range, repeated points, degenerate or self-intersecting
    curves and free runs off their plane, each with a message naming the curve and point.

    Every test is a distance against ``1e-9`` of the boundary's size, measured about the
    centroid: neither the drawing's scale nor where it sits (site coordinates) changes the
    answer, and each is O(n log n) in the points (k-d tree, R-tree)."""
    _check_range(b)
    size = b.size
    if not size > 0:
        raise _fail(b.source, "all boundary points coincide")
    tol = 1e-9 * size
    origin = b.points.mean(axis=0)
    for k, pts in enumerate(b.curves):
        i, j, d = nearest_pair(pts - origin)
        if d <= tol:
            raise _fail(b.source, f"curve {k}: points {i} and {j} are repeated "
                                  f"(the closing point is implied, do not repeat it)")
        c, frame = best_fit_plane(pts)
        q = (pts - c) @ frame[:2].T
        if np.linalg.svd(pts - c, compute_uv=False)[1] <= 1e-9 * size:
            raise _fail(b.source, f"curve {k} encloses no area (its points are collinear)")
        hit = self_intersection(q, tol)
        if hit is not None:
            raise _fail(b.source, f"curve {k} intersects itself (segments {hit[0]} and {hit[1]})")
        _check_runs(b, k, size)
    for k in range(len(b.curves)):
        for m in range(k + 1, len(b.curves)):
            if gap_between(b.curves[k] - origin, b.curves[m] - origin) <= tol:
                raise _fail(b.source, f"curves {k} and {m} touch")


def _check_range(b: Boundary) -> None:
    """Coordinates finite and at most 1e30 in size, and a boundary at least 1e-30 across (the
    band of every reader, as for meshes): beyond it squared distances overflow or vanish.
    Coordinates near zero are ordinary (a curve through the origin)."""
    for k, pts in enumerate(b.curves):
        bad = ~np.isfinite(pts).all(axis=1)
        if bad.any():
            raise _fail(b.source, f"curve {k} point {int(np.argmax(bad))} is not finite")
        big = (np.abs(pts) > MAX_MAGNITUDE).any(axis=1)
        if big.any():
            i = int(np.argmax(big))
            raise _fail(b.source, f"curve {k} point {i}: coordinate "
                                  f"{magnitude_problem(pts[i])}")
    size = b.size
    if 0 < size < 1 / MAX_MAGNITUDE:
        raise _fail(b.source, f"the boundary is {size:.3g} across, below {1 / MAX_MAGNITUDE:g}")


def _check_runs(b: Boundary, k: int, size: float) -> None:
    pts = b.curves[k]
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


__all__ = ["Boundary", "BoundaryError", "FreeRun", "Plane", "read_boundary_json",
           "boundary_from_json_dict", "validate_boundary", "cap_centre",
           "best_fit_plane", "polygon_area_2d", "polyline_length"]
