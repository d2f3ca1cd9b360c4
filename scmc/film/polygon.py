"""Closed polylines in the plane: area, simplicity and crossings in O(n log n).

A boundary of 20,000 points must be validated in a blink: segment pairs are found by an
R-tree (Guttman 1984; shapely's STRtree over GEOS) as those within a distance ``tol`` of each
other, so only the few pairs near each segment are ever looked at, and nearest points come
from a k-d tree.  ``tol`` is a length (the caller takes it relative to the curve's size), so
the answer does not depend on the drawing's scale or on where it sits: callers pass
coordinates relative to a local origin (the centroid).
"""

from __future__ import annotations

import numpy as np


def polygon_area_2d(q: np.ndarray) -> float:
    """Signed (counter-clockwise positive) area of a closed 2-D polygon (shoelace formula),
    taken about the first point so that a polygon far from the origin loses no digits."""
    d = q - q[0]
    x, y = d[:, 0], d[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _segments(q: np.ndarray):
    import shapely

    return shapely.linestrings(np.stack([q, np.roll(q, -1, axis=0)], axis=1))


def _near_pairs(a: np.ndarray, b: np.ndarray | None, tol: float) -> np.ndarray:
    """Index pairs ``(i, j)`` (shape (k, 2)) of segments of the closed polylines ``a`` and ``b``
    (``b`` None: ``a`` with itself) whose distance is at most ``tol``."""
    from shapely import STRtree

    sa = _segments(a)
    sb = sa if b is None else _segments(b)
    pairs = STRtree(sb).query(sa, predicate="dwithin", distance=tol)
    return pairs.T


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances of points ``p`` to segments ``a b`` (row by row, any dimension)."""
    ab = b - a
    len2 = np.einsum("ij,ij->i", ab, ab)
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.where(len2 > 0, len2, 1.0), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def self_intersection(q: np.ndarray, tol: float) -> tuple[int, int] | None:
    """First pair of segments of a closed 2-D polygon that meet (within ``tol``) other than at
    the point two neighbours share, or None.  Collinear runs of points are simple: neighbours
    meet only at their shared point, and non-neighbours are a whole segment apart.  A fold back
    (a neighbour's far end within ``tol`` of the other segment) is reported as that pair."""
    n = len(q)
    nxt = np.roll(q, -1, axis=0)
    nxt2 = np.roll(q, -2, axis=0)
    # segment i = (q_i, q_i+1) and segment i+1 = (q_i+1, q_i+2) fold back when q_i+2 comes
    # back onto segment i or q_i onto segment i+1
    fold = (point_segment_distance(nxt2, q, nxt) <= tol) | (point_segment_distance(q, nxt, nxt2) <= tol)
    if n > 3 and fold.any():
        i = int(np.argmax(fold))
        return tuple(sorted((i, (i + 1) % n)))
    pairs = _near_pairs(q, None, tol)
    gap = (pairs[:, 1] - pairs[:, 0]) % n
    hit = pairs[(pairs[:, 0] < pairs[:, 1]) & (gap > 1) & (gap < n - 1)]
    if not len(hit):
        return None
    first = np.lexsort((hit[:, 1], hit[:, 0]))[0]
    return int(hit[first, 0]), int(hit[first, 1])


def curves_cross(p: np.ndarray, q: np.ndarray, tol: float) -> bool:
    """Whether two closed 2-D polylines come within ``tol`` of each other."""
    return bool(len(_near_pairs(p, q, tol)))


def nearest_pair(points: np.ndarray) -> tuple[int, int, float]:
    """The two closest of ``points`` (any dimension) and their distance, by a k-d tree."""
    from scipy.spatial import cKDTree

    dist, idx = cKDTree(points).query(points, k=2)
    i = int(np.argmin(dist[:, 1]))
    j = int(idx[i, 1])
    return min(i, j), max(i, j), float(dist[i, 1])


def gap_between(p: np.ndarray, q: np.ndarray) -> float:
    """Smallest distance between a point of ``p`` and a point of ``q``."""
    from scipy.spatial import cKDTree

    return float(cKDTree(q).query(p, k=1)[0].min())
