"""The film's side of its fixed wires in plan, the lines that cut the S-CMC and where the mesh
edges cross them (the plan geometry of :func:`scmc.clipping.clip_at_wires`).

The film lies to the left of every wire; its outline (wires and sliding sides, anticlockwise
seen from +z) bounds it. A sliding side never cuts: it is a mirror (the film meets its plane at
a right angle and may be reflected in it), so past it the region is the outline's mirror image,
bounded by the mirror images of the two wires that end on it. A face across a mirror is then
kept whole, and one past both the mirror and a mirrored wire is cut by that wire's image. The
corner past two mirrors (the image of an image) is not part of the film. A closed wire is the
whole outline.

Wires are passed as ``(points (N, 3), closed)`` pairs so this module needs none of the
dataclasses of :mod:`scmc.clipping`.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import shapely
from shapely.geometry import Polygon

from .errors import SCMCError
from .film.polygon import polygon_area_2d

WireLike = tuple[np.ndarray, bool]


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _left_of(p: np.ndarray, d: np.ndarray, reach: float) -> Polygon:
    """The half-plane to the left of the line through p along d, as a square of side 2 reach."""
    d = _unit(d)
    n = np.array([-d[1], d[0]])
    a, b = p - reach * d, p + reach * d
    return Polygon([a, b, b + 2 * reach * n, a + 2 * reach * n])


def _outline_index(outline: np.ndarray, point: np.ndarray, tol: float, what: str) -> int:
    d = np.linalg.norm(outline - point[:2], axis=1)
    i = int(np.argmin(d))
    if d[i] > tol:
        raise SCMCError(f"{what} is not on the outline (nearest outline point {d[i]:.3g} away)")
    return i


def sliding_runs(outline: np.ndarray, wires: Sequence[WireLike], tol: float
                 ) -> list[tuple[int, int, int, int]]:
    """Per sliding side between two open wires: the outline indices where it starts (the end of
    one wire) and ends (the start of the next), and those two wires."""
    ends = []
    for k, (P, closed) in enumerate(wires):
        if closed:
            raise SCMCError(f"wire {k} is closed but the outline has other wires or sliding sides")
        ends.append((_outline_index(outline, P[0], tol, f"the start of wire {k}"),
                     _outline_index(outline, P[-1], tol, f"the end of wire {k}"), k))
    ends.sort()
    runs = []
    for j, (_, stop, k) in enumerate(ends):
        start_next, _, k_next = ends[(j + 1) % len(ends)]
        if stop != start_next:                 # wires meeting at a corner leave no sliding side
            runs.append((stop, start_next, k, k_next))
    return runs


def reflect(P: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The plan points P (N, 2) mirrored in the line through p and q."""
    d = _unit(q - p)
    r = P - p
    return p + 2.0 * (r @ d)[:, None] * d - r


Mirror = tuple[np.ndarray, np.ndarray, int, int]     # line p → q, the wires ending on it


def film_region(outline: np.ndarray, wires: Sequence[WireLike], bounds: np.ndarray):
    """The film's side of every wire in plan (a shapely geometry) and the mirrors (one per
    sliding side: its chord p → q and the wires that end and start on it). ``bounds`` ((2, 2):
    min and max corner of the mesh's plan) sets the matching tolerance."""
    O = np.asarray(outline, float)[:, :2]
    if len(O) < 3 or not np.isfinite(O).all() or polygon_area_2d(O) <= 0:
        raise SCMCError("the wires' outline must be at least 3 finite points running "
                        "anticlockwise seen from +z")
    span = float(np.linalg.norm(bounds[1] - bounds[0]) + np.ptp(O, axis=0).max())
    if len(wires) == 1 and wires[0][1]:
        return shapely.make_valid(Polygon(np.asarray(wires[0][0], float)[:, :2])), []
    pieces = [shapely.make_valid(Polygon(O))]
    mirrors: list[Mirror] = []
    for i, j, k, k_next in sliding_runs(O, wires, 1e-9 * span):
        p, q = O[i], O[j]
        image = shapely.make_valid(Polygon(reflect(O, p, q)))
        pieces.append(image.intersection(_left_of(p, p - q, 2 * span)))   # past the mirror
        run = O[np.arange(i, i + (j - i) % len(O) + 1) % len(O)]
        if len(run) > 2:                       # a bent sliding side: the part inside its chord
            pieces.append(shapely.make_valid(Polygon(run)))
        mirrors.append((p, q, k, k_next))
    return shapely.union_all(pieces), mirrors


def cut_lines(wires: Sequence[WireLike], mirrors: Sequence[Mirror]
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plan segments (S, 2, 2) that cut the S-CMC, with the wire (−1: a wire's mirror image
    past a sliding side) and the wire segment each one is."""
    segs, wire_of, seg_of = [], [], []
    for k, (P, closed) in enumerate(wires):
        Q = np.asarray(P, float)[:, :2]
        if closed:
            Q = np.vstack([Q, Q[:1]])
        segs.append(np.stack([Q[:-1], Q[1:]], axis=1))
        wire_of.append(np.full(len(Q) - 1, k))
        seg_of.append(np.arange(len(Q) - 1))
    for p, q, *ends in mirrors:
        for k in sorted(set(ends)):
            R = reflect(np.asarray(wires[k][0], float)[:, :2], p, q)
            segs.append(np.stack([R[:-1], R[1:]], axis=1))
            wire_of.append(np.full(len(R) - 1, -1))
            seg_of.append(np.full(len(R) - 1, -1))
    return np.concatenate(segs), np.concatenate(wire_of), np.concatenate(seg_of)


def edge_crossings(a: np.ndarray, b: np.ndarray, segs: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Where the plan edges a → b ((E, 2) each) cross the segments (S, 2, 2): edge, segment,
    parameter t along the edge and u along the segment, sorted by edge then t; a crossing
    through a vertex shared by two segments counted once."""
    tree = shapely.STRtree(shapely.linestrings(segs))
    ie, js = tree.query(shapely.linestrings(np.stack([a, b], axis=1)), predicate="intersects")
    r, s = b[ie] - a[ie], segs[js, 1] - segs[js, 0]
    w = segs[js, 0] - a[ie]
    den = r[:, 0] * s[:, 1] - r[:, 1] * s[:, 0]
    ok = np.abs(den) > 1e-14 * np.linalg.norm(r, axis=1) * np.linalg.norm(s, axis=1)
    safe = np.where(ok, den, 1.0)
    t = (w[:, 0] * s[:, 1] - w[:, 1] * s[:, 0]) / safe
    u = (w[:, 0] * r[:, 1] - w[:, 1] * r[:, 0]) / safe
    eps = 1e-12
    ok &= (t >= -eps) & (t <= 1 + eps) & (u >= -eps) & (u <= 1 + eps)
    ie, js, t, u = ie[ok], js[ok], np.clip(t[ok], 0, 1), np.clip(u[ok], 0, 1)
    order = np.lexsort((js, t, ie))
    ie, js, t, u = ie[order], js[order], t[order], u[order]
    keep = np.ones(len(ie), bool)
    keep[1:] = (ie[1:] != ie[:-1]) | (t[1:] - t[:-1] > 1e-12)
    return ie[keep], js[keep], t[keep], u[keep]
