"""The S-CMC cut at its fixed wires: clipped edge panels, the edge beam and the wire's distance
to the gridshell.

A film hangs on its fixed wires; its S-CMC is solved one row of cells past them and then cut by
each wire's *wall* (:class:`Wall`): the vertical surface through the wire. A planar quad cut by
a wall is a planar polygon (the face's own plane, clipped); a beam that crosses the wall ends
there; the **edge beam** follows the wire through the crossing points, one straight segment per
face, in that face's plane (so edge beam and panels meet without a gap). Sliding edges (the
film's sides on mirror planes) are curvature lines of the net and never clip.

Everything here is a function of the placed S-CMC and its wires, which the mesh file carries
(``meta.wires``, :func:`wires_from_meta`), so ``check`` and the fabrication stage compute the
same clipping from the file alone.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np
import shapely

from .clip_region import cut_lines, edge_crossings, film_region
from .film.polygon import polygon_area_2d
from .errors import SCMCError
from .plan import plan_distance, plan_faces, plane_gap, sample_polyline  # noqa: F401 (the clipping's API)


class Wall(StrEnum):
    """The surface through a wire along which the S-CMC is cut."""

    VERTICAL = "vertical"      # the vertical cylinder over the wire's plan


@dataclass(frozen=True)
class Wire:
    """A fixed wire as the S-CMC's clipping sees it: a polyline (N, 3), oriented so that the
    film lies to its left in plan (its outline, :attr:`WireSet.outline`, runs anticlockwise
    seen from +z); ``closed`` when the whole boundary loop is this wire."""

    points: np.ndarray
    closed: bool
    name: str = ""


@dataclass(frozen=True)
class WireSet:
    """The fixed wires of a film, the film's whole boundary loop in plan order (``outline``,
    (M, 3), closed implicitly, anticlockwise seen from +z: wires and sliding sides together)
    and the wall that cuts the S-CMC."""

    wires: tuple[Wire, ...]
    outline: np.ndarray
    wall: Wall = Wall.VERTICAL

    def shifted(self, offset: np.ndarray) -> "WireSet":
        """The same wires translated by ``offset`` (3,)."""
        o = np.asarray(offset, float)
        return WireSet(wires=tuple(Wire(w.points + o, w.closed, w.name) for w in self.wires),
                       outline=self.outline + o, wall=self.wall)

    def as_meta(self) -> dict[str, Any]:
        return {"wall": str(self.wall), "outline": np.asarray(self.outline, float).tolist(),
                "wires": [{"name": w.name, "closed": bool(w.closed),
                           "points": np.asarray(w.points, float).tolist()} for w in self.wires]}


def wires_from_meta(meta: dict[str, Any]) -> WireSet | None:
    """The :class:`WireSet` a mesh file records in ``meta.wires``; None when it has none."""
    d = meta.get("wires")
    if not d:
        return None
    try:
        wires = tuple(Wire(points=np.asarray(w["points"], float), closed=bool(w["closed"]),
                           name=str(w.get("name", ""))) for w in d["wires"])
        return WireSet(wires=wires, outline=np.asarray(d["outline"], float),
                       wall=Wall(d.get("wall", "vertical")))
    except (KeyError, TypeError, ValueError, AttributeError) as err:   # a file's word: say what
        raise SCMCError(f"meta.wires is not a set of wires ({type(err).__name__}: {err})") from None


@dataclass
class ClippedPanel:
    """A face of the S-CMC inside the wires: its polygon (k, 3) in the face's plane, in the
    face's vertex order; ``clipped`` when a wall cut it (else the face's four nodes)."""

    face: int
    polygon: np.ndarray
    clipped: bool


@dataclass
class EdgeBeam:
    """The edge beam along one wire: ``points`` (M, 3) on the S-CMC (where the wire's wall
    crosses the mesh edges, and the wire's own corners lifted onto the face they lie in), and
    per segment the face whose plane holds it (``faces`` (M − 1,))."""

    wire: int
    points: np.ndarray
    faces: np.ndarray


@dataclass
class Clipping:
    """The S-CMC cut at its wires (:func:`clip_at_wires`)."""

    panels: list[ClippedPanel]               # faces inside or cut; faces wholly outside dropped
    node_inside: np.ndarray                  # (V,) bool: the node is on the film's side of every wall
    edge_parts: np.ndarray                   # (E, 2, 3) the kept part of every mesh edge (NaN: none)
    edge_beams: list[EdgeBeam]
    wire_distance: list[dict[str, float]]    # per wire: max and rms distance to the S-CMC, worst point
    info: dict[str, Any] = field(default_factory=dict)


def wire_gaps(vertices: np.ndarray, faces: np.ndarray, wires: WireSet, spacing: float
              ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per wire its samples (N, 3) at most ``spacing`` apart, the face each lies over (−1: none,
    the S-CMC does not reach it) and their vertical gaps to that face's plane (NaN where none):
    the wire lies on the gridshell where the gaps vanish."""
    out = []
    for w in wires.wires:
        S = sample_polyline(w.points, w.closed, spacing)
        f = plan_faces(vertices, faces, S)
        gap = np.full(len(S), np.nan)
        ok = f >= 0
        gap[ok] = plane_gap(vertices, np.asarray(faces)[f[ok]], S[ok])
        out.append((S, f, gap))
    return out


def clip_at_wires(vertices: np.ndarray, faces: np.ndarray, edges: np.ndarray, wires: WireSet,
                  spacing: float | None = None) -> Clipping:
    """The S-CMC (``vertices`` (V, 3), quad ``faces`` (F, 4), ``edges`` (E, 2)) cut by the walls
    of its fixed wires; the wires' distance to it from samples at most ``spacing`` apart
    (default: a quarter of the mean edge's plan length).

    The film's side of the wires in plan (:func:`scmc.clip_region.film_region`: the outline, and
    its mirror image past each sliding side) keeps a face whole when it covers the face's plan,
    clips it when it meets it (the piece's points that are not the face's nodes lifted onto the
    face's plane, :func:`lift_to_plane`; where a wire turns inside the face the piece follows
    entry, corner, exit), and drops it otherwise. Edges are cut where they cross a wire (or its
    image); the edge beam runs through those crossings, taken on the edges, and the wire's own
    corners, lifted onto the face under each.

    Raises :class:`~scmc.errors.SCMCError` for a wire the S-CMC does not reach (or a bad one).
    """
    X = np.asarray(vertices, float)
    F, Ed = np.asarray(faces, np.int64), np.asarray(edges, np.int64)
    pairs = [(np.asarray(w.points, float), bool(w.closed)) for w in wires.wires]
    _check_wires(wires, pairs)
    plan = X[:, :2]
    if spacing is None:
        spacing = 0.25 * float(np.linalg.norm(plan[Ed[:, 1]] - plan[Ed[:, 0]], axis=1).mean())
    if not (np.isfinite(spacing) and spacing > 0):
        raise SCMCError(f"the wires' sample spacing must be a positive length, not {spacing}")
    gaps = _check_reach(wires, wire_gaps(X, F, wires, spacing), X, F)
    bounds = np.array([plan.min(axis=0), plan.max(axis=0)])
    region, mirrors = film_region(wires.outline, pairs, bounds)
    segs, wire_of, seg_of = cut_lines(pairs, mirrors)
    ie, js, t, u = edge_crossings(plan[Ed[:, 0]], plan[Ed[:, 1]], segs)
    node_inside = shapely.intersects_xy(region, plan[:, 0], plan[:, 1])
    parts, n_cut = _edge_parts(X, Ed, region, node_inside, ie, t)
    panels, counts = _panels(X, F, region)
    if not panels:
        raise SCMCError("no face of the S-CMC lies on the film's side of the wires")
    crossing = X[Ed[ie, 0]] + t[:, None] * (X[Ed[ie, 1]] - X[Ed[ie, 0]])
    beams = [_edge_beam(k, p, X, F, crossing[wire_of[js] == k], seg_of[js[wire_of[js] == k]],
                        u[wire_of[js] == k]) for k, p in enumerate(pairs)]
    info = {**counts, "edges cut": n_cut, "edges dropped": int(np.isnan(parts[:, 0, 0]).sum()),
            "nodes inside": int(node_inside.sum())}
    return Clipping(panels=panels, node_inside=node_inside, edge_parts=parts, edge_beams=beams,
                    wire_distance=[_distance(*g) for g in gaps], info=info)


def _check_wires(wires: WireSet, pairs: list[tuple[np.ndarray, bool]]) -> None:
    if not pairs:
        raise SCMCError("no wire to cut the S-CMC at")
    for k, (P, closed) in enumerate(pairs):
        name, least = wires.wires[k].name or str(k), 3 if closed else 2
        if P.ndim != 2 or P.shape[1] != 3 or len(P) < least or not np.isfinite(P).all():
            raise SCMCError(f"wire {name!r} must be at least {least} finite (x, y, z) points")
        Q = np.vstack([P, P[:1]]) if closed else P          # a closed wire: its closing side too
        step = np.linalg.norm(np.diff(Q[:, :2], axis=0), axis=1)
        if (step <= 1e-12 * max(float(np.ptp(P[:, :2], axis=0).max()), 1e-300)).any():
            again = "; a closed wire is given without its first point again" if closed else ""
            raise SCMCError(f"wire {name!r} repeats a point in plan "
                            f"(point {int(np.argmin(step)) + 1}{again})")
        if closed and polygon_area_2d(P[:, :2]) <= 0:
            raise SCMCError(f"closed wire {name!r} must run anticlockwise seen from +z "
                            f"(the film on its left)")


SLIVER = 1e-6           # a piece of a face smaller than this × the face is no panel
REACH_TOL = 2e-3        # a wire sample this far (× the outline's plan extent) beside the S-CMC
                        # in plan still counts as reached: the end of a wire on a mirror plane,
                        # which the S-CMC's mirror side meets only as closely as its fit


def _check_reach(wires: WireSet, gaps: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
                 X: np.ndarray, F: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Every wire sample over a face of the S-CMC, or beside it within REACH_TOL (those are
    left out of the gaps), or a one-line error."""
    extent = float(np.ptp(np.asarray(wires.outline, float)[:, :2], axis=0).max())
    out = []
    for k, (w, (S, f, gap)) in enumerate(zip(wires.wires, gaps)):
        miss = np.flatnonzero(f < 0)
        if len(miss) < len(S):
            near = plan_distance(X, F, S[miss]) <= REACH_TOL * extent
            keep = np.ones(len(S), bool)
            keep[miss[near]] = False
            S, f, gap = S[keep], f[keep], gap[keep]
            miss = np.flatnonzero(f < 0)        # indices into the samples kept
        out.append((S, f, gap))
        name = w.name or str(k)
        if len(miss) == len(S):
            raise SCMCError(f"wire {name!r} does not cross the S-CMC: none of its {len(S)} samples "
                            f"has a face under it")
        if len(miss):
            x, y, z = S[miss[0]]
            raise SCMCError(f"the S-CMC does not reach wire {name!r}: {len(miss)} of its {len(S)} "
                            f"samples have no face under them, the first at ({x:.6g}, {y:.6g}, {z:.6g})")
    return out


def _edge_parts(X: np.ndarray, edges: np.ndarray, region, inside: np.ndarray, ie: np.ndarray,
                t: np.ndarray) -> tuple[np.ndarray, int]:
    """(E, 2, 3) the kept part of every edge: an uncut edge whole when both its nodes are
    inside, a cut one from its start to the first crossing or else between its first two
    crossings, whichever lies on the film's side (its midpoint in the region); NaN: none."""
    E = len(edges)
    A, B = X[edges[:, 0]], X[edges[:, 1]]
    n = np.bincount(ie, minlength=E)
    first = np.minimum(np.searchsorted(ie, np.arange(E)), max(len(t) - 1, 0))
    t1 = np.where(n > 0, t[first] if len(t) else 1.0, 1.0)
    t2 = np.where(n > 1, t[np.minimum(first + 1, max(len(t) - 1, 0))] if len(t) else 1.0, 1.0)

    def on_film(s: np.ndarray) -> np.ndarray:
        P = A + s[:, None] * (B - A)
        return shapely.intersects_xy(region, P[:, 0], P[:, 1])

    head = on_film(0.5 * t1) & (t1 > 0)
    lo = np.where(head, 0.0, t1)
    hi = np.where(head, t1, t2)
    keep = np.where(n > 0, (hi > lo) & (head | on_film(0.5 * (t1 + t2))),
                    inside[edges[:, 0]] & inside[edges[:, 1]])
    start = np.where((lo == 0.0)[:, None], A, A + lo[:, None] * (B - A))   # nodes as they are
    stop = np.where((hi == 1.0)[:, None], B, A + hi[:, None] * (B - A))
    parts = np.stack([start, stop], axis=1)
    parts[~keep] = np.nan
    return parts, int((keep & (n > 0)).sum())


def _panels(X: np.ndarray, faces: np.ndarray, region) -> tuple[list[ClippedPanel], dict[str, int]]:
    """The faces on the film's side: whole (covered by the region) or clipped by it in plan,
    every clipped piece lifted onto its face's plane. A piece is its convex hull: where a wire
    turns away from the film inside a face (a drum seen from the roof) the panel and the edge
    beam follow the chord between its entry and exit (:func:`_chords`), a sagitta off the wire,
    and the glass stays convex; where it turns towards the film the piece is convex already."""
    quads = shapely.polygons(X[faces][:, :, :2])
    whole = shapely.covered_by(quads, region)
    cut = np.flatnonzero(~whole & shapely.intersects(quads, region))
    pieces = shapely.intersection(quads[cut], region)
    panels = {int(f): [ClippedPanel(int(f), X[faces[f]], False)] for f in np.flatnonzero(whole)}
    area = np.abs(shapely.area(quads))
    for f, geom in zip(cut, pieces):
        parts = [g for g in shapely.get_parts(geom)
                 if isinstance(g, shapely.Polygon) and g.area > SLIVER * area[f]]
        if parts:           # where the wire turns away from the film inside the face, its chord
            panels[int(f)] = [ClippedPanel(int(f), _lift_ring(X, faces[f], shapely.convex_hull(g)), True)
                              for g in parts]
    out = [p for f in sorted(panels) for p in panels[f]]
    n_clipped = sum(p.clipped for p in out)
    return out, {"faces kept": int(whole.sum()), "faces clipped": n_clipped,
                 "faces dropped": len(faces) - len(panels)}


def _lift_ring(X: np.ndarray, quad: np.ndarray, piece) -> np.ndarray:
    """The piece's ring (k, 3) in the face's orientation, from its first node of the face, the
    face's own nodes as they are and every other point lifted onto the face's plane."""
    Q = X[quad]
    ring = shapely.get_coordinates(piece.exterior)[:-1]
    if np.sign(polygon_area_2d(ring)) != np.sign(polygon_area_2d(Q[:, :2])):
        ring = ring[::-1]
    scale = float(np.ptp(Q[:, :2], axis=0).max())
    d = np.linalg.norm(ring[:, None, :] - Q[None, :, :2], axis=2)       # (k, 4)
    node = np.where(d.min(axis=1) <= 1e-12 * scale, d.argmin(axis=1), -1)
    short = np.linalg.norm(ring - np.roll(ring, -1, axis=0), axis=1) > 1e-12 * scale
    ring, node = ring[short], node[short]
    if (node >= 0).any():
        start = int(np.argmin(np.where(node >= 0, node, 4)))
        ring, node = np.roll(ring, -start, axis=0), np.roll(node, -start)
    out = lift_to_plane(X, np.broadcast_to(quad, (len(ring), 4)), ring)
    out[node >= 0] = Q[node[node >= 0]]
    return out


def lift_to_plane(X: np.ndarray, quads: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """(N, 3) the plan points ``xy`` (N, 2) on the planes of their quads (N, 4): the planes
    :func:`plane_gap` measures against, so the lifted points have no gap."""
    P = np.column_stack([xy, np.zeros(len(xy))])
    P[:, 2] = -plane_gap(X, quads, P)
    return P


def _edge_beam(k: int, wire: tuple[np.ndarray, bool], X: np.ndarray, faces: np.ndarray,
               crossing: np.ndarray, seg: np.ndarray, u: np.ndarray) -> EdgeBeam:
    """The beam along wire k: its crossings with the mesh edges (on the edges) and its own
    corners (lifted onto the face under them) in wire order, one face per segment."""
    W, closed = wire
    f = plan_faces(X, faces, W)
    on = f >= 0                 # an open wire's end on a mirror plane may lie just beside the S-CMC
    corners = lift_to_plane(X, faces[f[on]], W[on, :2])
    pts = np.vstack([corners, crossing])
    key_seg = np.concatenate([np.arange(len(W))[on], seg])
    key_u = np.concatenate([np.zeros(int(on.sum())), u])
    is_corner = np.concatenate([np.ones(int(on.sum()), bool), np.zeros(len(seg), bool)])
    order = np.lexsort((~is_corner, key_u, key_seg))      # at one place the corner first
    pts, is_corner = pts[order], is_corner[order]
    scale = float(np.ptp(W[:, :2], axis=0).max())
    nxt = np.linalg.norm(np.diff(pts[:, :2], axis=0), axis=1) <= 1e-12 * scale
    dup = np.zeros(len(pts), bool)                        # a corner on an edge: the edge's point
    dup[:-1] |= nxt & is_corner[:-1]
    dup[1:] |= nxt & is_corner[1:] & ~dup[:-1]
    pts = pts[~dup]
    if closed:
        pts = np.vstack([pts, pts[:1]])
    mid = 0.5 * (pts[1:] + pts[:-1])
    seg_faces = plan_faces(X, faces, mid)
    if not closed and len(seg_faces):   # the end pieces beside the S-CMC (a mirror plane's side)
        inside = np.flatnonzero(seg_faces >= 0)
        if len(inside):
            a, b = inside[0], inside[-1]
            pts, seg_faces, mid = pts[a:b + 2], seg_faces[a:b + 1], mid[a:b + 1]
    pts, seg_faces = _chords(pts, seg_faces)
    if (seg_faces < 0).any() or not len(seg_faces):
        i = int(np.argmax(seg_faces < 0))               # the segments after the chord rule
        at = 0.5 * (pts[i] + pts[i + 1]) if len(seg_faces) else W[0]
        raise SCMCError(f"the edge beam of wire {k} leaves the S-CMC near ({at[0]:.6g}, {at[1]:.6g})")
    return EdgeBeam(wire=k, points=pts, faces=seg_faces)


def _chords(pts: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The edge beam without its corners inside a face where the wire turns away from the film
    (to the right in plan: the film lies on the wire's left), so that it runs along the chord
    the clipped panel follows; the segments either side are in one face's plane."""
    while len(faces) > 1:
        a, b, c = pts[:-2, :2], pts[1:-1, :2], pts[2:, :2]
        turn = (b[:, 0] - a[:, 0]) * (c[:, 1] - b[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - b[:, 0])
        drop = np.flatnonzero((faces[:-1] == faces[1:]) & (turn < 0))
        if not len(drop):
            break
        k = int(drop[0]) + 1                        # one at a time: the next turn changes
        pts, faces = np.delete(pts, k, axis=0), np.delete(faces, k)
    return pts, faces


def _distance(samples: np.ndarray, face: np.ndarray, gap: np.ndarray) -> dict[str, float]:
    """The wire's vertical distance to the gridshell: max and rms of the gaps, the worst."""
    i = int(np.argmax(np.abs(gap)))
    return {"max": float(np.abs(gap[i])), "rms": float(np.sqrt(np.mean(gap ** 2))),
            "worst_gap": float(gap[i]), "worst_x": float(samples[i, 0]),
            "worst_y": float(samples[i, 1]), "worst_z": float(samples[i, 2]),
            "samples": float(len(samples))}
