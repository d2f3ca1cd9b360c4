"""Congruent panels: outlines equal up to a rotation and a translation.

A gridshell with rotational symmetry cuts most panels in sets of identical shapes (three on
the trinoid dome). The solver then takes one item with a demand instead of several items.
Mirror images are different parts (coated glass has a side): only proper rotations match,
so a mirror image matches only when the outline is itself mirror-symmetric.
"""

from __future__ import annotations

import bisect
import math
from typing import Sequence

import numpy as np

from .model import Part, Rotations

# Largest vertex deviation (mm) between outlines taken as one shape: far below cutting
# accuracy and below the separation pad, so a layout of one stays valid for the other.
CONGRUENCE_TOL = 0.01


def rigid_match(a: np.ndarray, b: np.ndarray, rotations: Rotations = "free",
                tol: float = CONGRUENCE_TOL) -> float | None:
    """The rotation (degrees) taking outline ``a`` onto outline ``b`` (both counter-clockwise,
    centred on their vertex means) within ``tol`` at every vertex, or ``None``. The rotation
    is one that ``rotations`` allows: any, quarter turns, or none."""
    if len(a) != len(b):
        return None
    a0, b0 = a - a.mean(axis=0), b - b.mean(axis=0)
    best: float | None = None
    for k in range(len(b)):
        bk = np.roll(b0, -k, axis=0)
        # Least-squares rotation (2-D Kabsch, no reflection) of a onto this vertex order.
        theta = math.degrees(math.atan2(float(np.sum(a0[:, 0] * bk[:, 1] - a0[:, 1] * bk[:, 0])),
                                        float(np.sum(a0 * bk))))
        if rotations == "none":
            theta = 0.0
        elif rotations == "90":
            theta = 90.0 * round(theta / 90.0)
        c, s = math.cos(math.radians(theta)), math.sin(math.radians(theta))
        err = float(np.max(np.hypot(c * a0[:, 0] - s * a0[:, 1] - bk[:, 0],
                                    s * a0[:, 0] + c * a0[:, 1] - bk[:, 1])))
        theta = (theta + 180.0) % 360.0 - 180.0  # in [-180, 180): copies in one frame give 0
        if err <= tol and (best is None or abs(theta) < abs(best)):
            best = theta
    return best


def congruent_classes(parts: Sequence[Part], rotations: Rotations = "free",
                      tol: float = CONGRUENCE_TOL) -> dict[str, tuple[str, float]]:
    """Each part's representative (the first congruent part in ``parts``) and the rotation
    taking it onto the representative; a representative maps onto itself at 0."""
    out: dict[str, tuple[str, float]] = {}
    reps: dict[int, list[tuple[float, Part]]] = {}  # vertex count → (area, part), by area
    for part in parts:
        area = part.area
        bucket = reps.setdefault(len(part.outline), [])
        # Congruent outlines have areas within tol × perimeter of each other.
        slack = 2.0 * tol * float(np.sum(np.linalg.norm(
            np.roll(part.outline, -1, axis=0) - part.outline, axis=1)))
        lo = bisect.bisect_left(bucket, area - slack, key=lambda e: e[0])
        match = None
        for _, rep in bucket[lo:]:
            if rep.area > area + slack:
                break
            theta = rigid_match(part.outline, rep.outline, rotations, tol)
            if theta is not None:
                match = (rep.name, theta)
                break
        if match is None:
            bisect.insort(bucket, (area, part), key=lambda e: e[0])
            match = (part.name, 0.0)
        out[part.name] = match
    return out
