"""The film's side of its fixed wires in plan, the lines that cut the S-CMC and where the mesh
edges cross them (the plan geometry of :func:`scmc.clipping.clip_at_wires`).

The film lies to the left of every wire; its outline (wires and sliding sides, anticlockwise
seen from +z) bounds it. A sliding side never cuts: the region goes on past it, between the
straight extensions of the two wires that end on it (the cut a mirrored film would make), as far
as the box around the mesh. So a face across a mirror plane is kept whole, and one past both the
mirror and a wire's extension is cut by that extension. A closed wire is the whole outline.

Wires are passed as ``(points (N, 3), closed)`` pairs so this module needs none of the
dataclasses of :mod:`scmc.clipping`.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import shapely
from shapely.geometry import Polygon, box as shapely_box

from .errors import SCMCError

WireLike = tuple[np.ndarray, bool]


def signed_area(P: np.ndarray) -> float:
    """Shoelace area of the closed plan polygon P (N, 2): positive when anticlockwise."""
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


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
                 ) -> list[tuple[int, int, np.ndarray, np.ndarray]]:
    """Per sliding side between two open wires: the outline indices where it starts (the end of
    one wire) and ends (the start of the next), and those wires' end and start directions."""
    ends = []
    for k, (P, closed) in enumerate(wires):
        if closed:
            raise SCMCError(f"wire {k} is closed but the outline has other wires or sliding sides")
        ends.append((_outline_index(outline, P[0], tol, f"the start of wire {k}"),
                     _outline_index(outline, P[-1], tol, f"the end of wire {k}"),
                     P[-1, :2] - P[-2, :2], P[1, :2] - P[0, :2]))
    ends.sort(key=lambda e: e[0])
    runs = []
    for j, (_, stop, d_last, _) in enumerate(ends):
        start_next, d_first = ends[(j + 1) % len(ends)][0], ends[(j + 1) % len(ends)][3]
        if stop != start_next:                 # wires meeting at a corner leave no sliding side
            runs.append((stop, start_next, d_last, d_first))
    return runs


def film_region(outline: np.ndarray, wires: Sequence[WireLike], bounds: np.ndarray):
    """The film's side of every wire in plan (a shapely geometry), within the box ``bounds``
    ((2, 2): min and max corner, which must hold the mesh's plan)."""
    O = np.asarray(outline, float)[:, :2]
    if len(O) < 3 or not np.isfinite(O).all() or signed_area(O) <= 0:
        raise SCMCError("the wires' outline must be at least 3 finite points running "
                        "anticlockwise seen from +z")
    span = float(np.linalg.norm(bounds[1] - bounds[0]) + np.ptp(O, axis=0).max())
    if len(wires) == 1 and wires[0][1]:
        return shapely.make_valid(Polygon(np.asarray(wires[0][0], float)[:, :2]))
    pieces = [shapely.make_valid(Polygon(O))]
    box = shapely_box(*(bounds[0] - span), *(bounds[1] + span))
    for i, j, d_last, d_first in sliding_runs(O, wires, 1e-9 * span):
        run = O[np.arange(i, i + (j - i) % len(O) + 1) % len(O)]
        chord = O[j] - O[i]
        band = box.intersection(_left_of(O[i], -chord, 2 * span)).intersection(
            _left_of(O[i], d_last, 2 * span)).intersection(_left_of(O[j], d_first, 2 * span))
        pieces.append(band)
        if len(run) > 2:                       # a bent sliding side: the part inside its chord
            pieces.append(shapely.make_valid(Polygon(run)))
    return shapely.union_all(pieces)


def cut_lines(wires: Sequence[WireLike], bounds: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plan segments (S, 2, 2) that cut the S-CMC, with the wire (−1: the straight
    extension of an open wire past its end) and the wire segment each one is."""
    span = 2.0 * float(np.linalg.norm(bounds[1] - bounds[0]))
    segs, wire_of, seg_of = [], [], []
    for k, (P, closed) in enumerate(wires):
        Q = np.asarray(P, float)[:, :2]
        if closed:
            Q = np.vstack([Q, Q[:1]])
        segs.append(np.stack([Q[:-1], Q[1:]], axis=1))
        wire_of.append(np.full(len(Q) - 1, k))
        seg_of.append(np.arange(len(Q) - 1))
        if not closed:
            d0, d1 = _unit(Q[1] - Q[0]), _unit(Q[-1] - Q[-2])
            segs.append(np.array([[Q[0] - span * d0, Q[0]], [Q[-1], Q[-1] + span * d1]]))
            wire_of.append(np.array([-1, -1]))
            seg_of.append(np.array([-1, -1]))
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
