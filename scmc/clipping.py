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
from scipy.spatial import cKDTree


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
    wires = tuple(Wire(points=np.asarray(w["points"], float), closed=bool(w["closed"]),
                       name=str(w.get("name", ""))) for w in d["wires"])
    return WireSet(wires=wires, outline=np.asarray(d["outline"], float), wall=Wall(d.get("wall", "vertical")))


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


def plan_faces(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) the face whose plan (projection along z) contains each point's plan, −1 where none
    does. Faces are convex quads (the S-CMC's); of several faces over one point (a film steeper
    than vertical somewhere), the one whose plane is nearest the point."""
    X = np.asarray(vertices, float)
    P = np.asarray(points, float)
    Q = X[faces][:, :, :2]                                          # (F, 4, 2)
    centre = Q.mean(axis=1)
    reach = np.linalg.norm(Q - centre[:, None], axis=2).max(axis=1)
    tree = cKDTree(centre)
    k = min(len(faces), 12)
    _, cand = tree.query(P[:, :2], k=k)
    cand = cand.reshape(len(P), k)
    out = np.full(len(P), -1, np.int64)
    best = np.full(len(P), np.inf)
    for j in range(k):
        f = cand[:, j]
        q = Q[f]                                                    # (N, 4, 2)
        e = np.roll(q, -1, axis=1) - q
        r = P[:, None, :2] - q
        cross = e[..., 0] * r[..., 1] - e[..., 1] * r[..., 0]       # (N, 4)
        scale = np.linalg.norm(e, axis=2).max(axis=1) * reach[f]
        tol = 1e-12 * scale
        inside = (cross >= -tol[:, None]).all(axis=1) | (cross <= tol[:, None]).all(axis=1)
        gap = np.abs(plane_gap(X, faces[f], P))
        take = inside & (gap < best)
        out[take], best[take] = f[take], gap[take]
    return out


def plane_gap(vertices: np.ndarray, quads: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) the vertical signed distance of each point above the plane of its quad (N, 4):
    z − z_plane(x, y), the plane through the quad's centroid with its mean normal."""
    X = np.asarray(vertices, float)[quads]
    c = X.mean(axis=1)
    n = np.cross(X[:, 2] - X[:, 0], X[:, 3] - X[:, 1])
    d = np.asarray(points, float) - c
    nz = np.where(np.abs(n[:, 2]) > 1e-300, n[:, 2], 1e-300)
    return d[:, 2] + (n[:, 0] * d[:, 0] + n[:, 1] * d[:, 1]) / nz


def sample_polyline(points: np.ndarray, closed: bool, spacing: float) -> np.ndarray:
    """(N, 3) the polyline's vertices and points between them at most ``spacing`` apart."""
    P = np.asarray(points, float)
    if closed:
        P = np.vstack([P, P[:1]])
    out = []
    for a, b in zip(P[:-1], P[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing)))
        out.append(a + np.linspace(0.0, 1.0, n, endpoint=False)[:, None] * (b - a))
    if not closed:
        out.append(P[-1:])
    return np.vstack(out)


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


def clip_at_wires(vertices: np.ndarray, faces: np.ndarray, edges: np.ndarray, wires: WireSet
                  ) -> Clipping:
    """The S-CMC (``vertices`` (V, 3), quad ``faces`` (F, 4), ``edges`` (E, 2)) cut by the walls
    of its fixed wires."""
    raise NotImplementedError
