"""One solve: a set of parts packed into the strip by sparrow, or by the shelf baseline."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..baseline import shelf_pack
from ..geometry import rotation_angles
from ..model import NestingOptions, Part, Placement
from .budget import Budget
from .frame import Frame

# (index into the solved parts, rotation, reflected, offset of the outline's own origin)
Item = tuple[int, float, bool, np.ndarray]


@dataclass
class Trial:
    """A feasible sheet layout from one solve: frame placements and the area they cover."""

    items: list[Item]
    area: float
    complete: bool


@dataclass
class StripRun:
    """What one solve gave: the parts ending inside the sheet (``None`` if the solver failed),
    the far end of all the parts along the strip, and whether the clock cut it short."""

    trial: Trial | None
    end: float
    hit: bool


def solve_strip(subset: list[Part], frame: Frame, options: NestingOptions, budget: Budget,
                seed: int, quarter: bool = False, boost: float = 1.0) -> StripRun:
    """Pack ``subset`` into the strip; keep the parts that end inside the sheet.

    ``quarter`` restricts free rotation to quarter turns: panels cut from a quad net are
    nearly rectangular and often pack denser edge to edge than at sampled angles.
    """
    import spyrrow

    centres = [p.outline.mean(axis=0) for p in subset]
    items = [spyrrow.Item(str(i), [tuple(v) for v in (p.outline - c)], 1,
                          rotation_angles("90" if quarter else options.rotations),
                          reflection_axis=0.0 if options.allow_mirror else None)
             for i, (p, c) in enumerate(zip(subset, centres))]
    config = budget.config(len(items), options, seed, boost)
    began = time.perf_counter()
    try:
        solution = spyrrow.StripPackingInstance("sheet", frame.height, items).solve(config)
    except (ValueError, RuntimeError):
        return StripRun(None, math.inf, False)
    hit = time.perf_counter() - began >= 0.95 * (config.exploration_time +
                                                 config.compression_time).total_seconds()
    kept: list[Item] = []
    area, end = 0.0, 0.0
    for placed in solution.placed_items:
        i = int(placed.id)
        outline = subset[i].outline
        lin = Placement("", 0, placed.rotation, placed.reflected, 0.0, 0.0).matrix
        offset = np.asarray(placed.translation) - lin @ centres[i]
        far = float((outline @ lin.T)[:, 0].max() + offset[0])
        end = max(end, far)
        if far <= frame.limit:
            kept.append((i, placed.rotation, placed.reflected, offset))
            area += subset[i].area
    return StripRun(Trial(kept, area, len(kept) == len(subset)), end, hit)


def shelf_trial(pool: list[Part], frame: Frame, options: NestingOptions) -> Trial:
    """One sheet of the shelf baseline over the remaining parts, in frame coordinates."""
    spots = shelf_pack(pool, frame.along, frame.across, options.spacing, options.rotations,
                       max_bins=1, boxes=frame.boxes)
    items = [(sp.index, sp.angle, False, sp.offset + frame.margin) for sp in spots]
    area = sum(pool[sp.index].area for sp in spots)
    return Trial(items, area, len(items) == len(pool))
