"""Outline checks and the orientation geometry shared by the solver and the baseline."""

from __future__ import annotations

import math
from typing import Iterable, Sequence

import numpy as np
from shapely.geometry import Polygon

from scmc.errors import SCMCError

from .model import Part, Rotations, Sheet

# Relative size below which consecutive vertices count as one (outlines from CAD repeat points).
_DUP_TOL = 1e-9
# Largest outline coordinate (mm): 1,000 km, far beyond any sheet, with areas far from overflow.
MAX_COORDINATE_MM = 1e9
OUTLINE_DECIMALS = 6        # outlines in mm are rounded to 1e-6 mm before nesting


def make_part(name: str, points: Sequence[Sequence[float]] | np.ndarray, where: str = "") -> Part:
    """A validated :class:`Part`: finite, simple, non-degenerate, turned counter-clockwise.

    ``where`` names the source (file, row) for the one-line error on a malformed outline.
    """
    at = f" ({where})" if where else ""
    try:
        pts = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise SCMCError(f"panel {name}{at}: outline is not a list of (x, y) points") from None
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise SCMCError(f"panel {name}{at}: outline must be (x, y) points, got shape {pts.shape}")
    if not np.isfinite(pts).all():
        raise SCMCError(f"panel {name}{at}: outline has non-finite coordinates")
    if np.abs(pts).max(initial=0) > MAX_COORDINATE_MM:   # squares and areas must stay finite
        raise SCMCError(f"panel {name}{at}: outline coordinates beyond {MAX_COORDINATE_MM:g} mm")
    # To the nanometre: the outlines come from solves whose last bits depend on the machine's
    # BLAS kernels, and the layout search follows every bit; rounded, one outline is one input
    # on every machine, so the layout is too.
    pts = _drop_repeats(np.round(pts, OUTLINE_DECIMALS))
    if len(pts) < 3:
        raise SCMCError(f"panel {name}{at}: outline has fewer than 3 distinct vertices")
    # All vertices on one line (smallest singular value ~ 0) is a degenerate, not a crossing.
    spread = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
    if spread[-1] <= 1e-9 * spread[0]:
        raise SCMCError(f"panel {name}{at}: outline has zero area")
    if not Polygon(pts).is_valid:
        raise SCMCError(f"panel {name}{at}: outline is self-intersecting")
    part = Part(name, pts)
    # Reversing the vertex order is a relabelling, not a mirror: the glass is not flipped.
    return part if part.area > 0 else Part(name, pts[::-1].copy())


def index_parts(parts: Iterable[Part]) -> dict[str, Part]:
    """Parts by name, each re-validated (parts built by hand may be clockwise or broken);
    rejects duplicate names and an empty list."""
    by_name: dict[str, Part] = {}
    for part in parts:
        if part.name in by_name:
            raise SCMCError(f"panel name {part.name} appears twice")
        by_name[part.name] = make_part(part.name, part.outline)
    if not by_name:
        raise SCMCError("no panels to nest")
    return by_name


def _drop_repeats(pts: np.ndarray) -> np.ndarray:
    """Remove consecutive duplicates and a closing point equal to the first."""
    scale = max(float(np.ptp(pts, axis=0).max()), 1.0)
    step = np.linalg.norm(np.diff(pts, axis=0, append=pts[:1]), axis=1)
    return pts[step > _DUP_TOL * scale]


def rotation_angles(rotations: Rotations) -> list[float] | None:
    """Allowed angles in degrees, or ``None`` for free rotation."""
    return {"free": None, "90": [0.0, 90.0, 180.0, 270.0], "none": [0.0]}[rotations]


def probe_angles(outline: np.ndarray, rotations: Rotations) -> np.ndarray:
    """Angles worth testing for a part's bounding box: the allowed ones, or, when free, every
    hull-edge direction (the minimum-area and minimum-width boxes are flush with a hull edge)
    plus a fine regular sweep."""
    fixed = rotation_angles(rotations)
    if fixed is not None:
        return np.array(fixed)
    edges = np.diff(outline, axis=0, append=outline[:1])
    hull_dirs = -np.degrees(np.arctan2(edges[:, 1], edges[:, 0]))
    base = np.concatenate([hull_dirs, np.arange(0.0, 180.0, 0.5)])
    return np.concatenate([base, base + 90.0]) % 360.0


def rotated_extents(outline: np.ndarray, angles_deg: np.ndarray) -> np.ndarray:
    """Bounding-box ``(width, height)`` of the outline rotated by each angle, shape (k, 2)."""
    a = np.radians(angles_deg)[:, None]
    x, y = outline[:, 0][None, :], outline[:, 1][None, :]
    rx = x * np.cos(a) - y * np.sin(a)
    ry = x * np.sin(a) + y * np.cos(a)
    return np.stack([np.ptp(rx, axis=1), np.ptp(ry, axis=1)], axis=1)


def fitting_angle(part: Part, length: float, height: float, rotations: Rotations) -> float | None:
    """An allowed angle (degrees) at which the part's bounding box fits ``length × height``,
    preferring the smallest box area; ``None`` when no tested angle fits."""
    angles = probe_angles(part.outline, rotations)
    ext = rotated_extents(part.outline, angles)
    ok = (ext[:, 0] <= length) & (ext[:, 1] <= height)
    if not ok.any():
        return None
    area = np.where(ok, ext[:, 0] * ext[:, 1], np.inf)
    return float(angles[int(np.argmin(area))])


def check_parts_fit(parts: Iterable[Part], sheet: Sheet, rotations: Rotations) -> None:
    """Raise naming the first part that cannot lie inside the usable sheet."""
    for part in parts:
        if fitting_angle(part, sheet.usable_length, sheet.usable_height, rotations) is None:
            w, h = np.ptp(part.outline, axis=0)
            raise SCMCError(f"panel {part.name} ({w:.0f}x{h:.0f} mm) does not fit the "
                            f"{sheet.usable_length:g}x{sheet.usable_height:g} mm usable sheet "
                            f"(rotations: {rotations})")


def area_lower_bound(parts: Iterable[Part], sheet: Sheet) -> int:
    """Sheets needed if parts could be cut into any shape: total area / usable area, rounded up."""
    total = sum(p.area for p in parts)
    return max(1, math.ceil(total / sheet.usable_area - 1e-12)) if total > 0 else 0
