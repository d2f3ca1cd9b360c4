"""What ``check`` measures of an S-CMC cut at its wires (:func:`scmc.clipping.clip_at_wires`):
the clipped panels' planarity and convexity, the edge beam on its faces' planes and the wires'
distance to the gridshell. Lengths are returned as they are; :mod:`scmc.checks` makes them
relative to the mean edge (all but the wire's distance, which is a site tolerance).
"""

from __future__ import annotations

import numpy as np

from .clipping import Clipping

WIRE_TOL_OF_SPAN = 0.002    # default wire tolerance: 0.2 % of the outline's larger plan side


def _best_normal(P: np.ndarray) -> np.ndarray:
    return np.linalg.svd(P - P.mean(axis=0))[2][-1]


def panel_planarity(clip: Clipping) -> tuple[np.ndarray, np.ndarray]:
    """Per clipped panel: the largest distance of its vertices to their best (least-squares)
    plane, and the panel's face."""
    cut = [p for p in clip.panels if p.clipped]
    out = np.array([np.abs((p.polygon - p.polygon.mean(axis=0)) @ _best_normal(p.polygon)).max()
                    for p in cut])
    return out, np.array([p.face for p in cut], np.int64)


def panel_turn(clip: Clipping) -> tuple[np.ndarray, np.ndarray]:
    """Per clipped panel: the sine of its worst turn, signed against the polygon's own
    orientation (its Newell normal), negated, so a convex panel gives ≤ 0 and a reflex corner
    a positive value; and the panel's face."""
    cut = [p for p in clip.panels if p.clipped]
    worst = np.empty(len(cut))
    for i, p in enumerate(cut):
        P = p.polygon
        N = np.cross(P, np.roll(P, -1, axis=0)).sum(axis=0)
        e = np.roll(P, -1, axis=0) - P
        e = e / np.linalg.norm(e, axis=1, keepdims=True)
        sin = np.cross(e, np.roll(e, -1, axis=0)) @ (N / np.linalg.norm(N))
        worst[i] = -sin.min()
    return worst, np.array([p.face for p in cut], np.int64)


def beam_plane_distance(vertices: np.ndarray, faces: np.ndarray, clip: Clipping) -> np.ndarray:
    """Per edge-beam segment (all wires in turn): the larger distance of its two ends to the
    plane of its face (the plane through the face's centroid normal to its diagonals' cross)."""
    out = []
    for beam in clip.edge_beams:
        Q = vertices[faces[beam.faces]]                              # (S, 4, 3)
        n = np.cross(Q[:, 2] - Q[:, 0], Q[:, 3] - Q[:, 1])
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        c = Q.mean(axis=1)
        d0 = np.abs(np.sum((beam.points[:-1] - c) * n, axis=1))
        d1 = np.abs(np.sum((beam.points[1:] - c) * n, axis=1))
        out.append(np.maximum(d0, d1))
    return np.concatenate(out) if out else np.zeros(0)


def default_wire_tol(outline: np.ndarray) -> float:
    """0.2 % of the outline's larger plan side: 4 mm for a 2 m window, 10 cm for a 50 m court."""
    return WIRE_TOL_OF_SPAN * float(np.ptp(np.asarray(outline, float)[:, :2], axis=0).max())
