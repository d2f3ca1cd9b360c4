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
# part name → (its representative's name, rotation in degrees taking it onto it)
Shapes = dict[str, tuple[str, float]]


@dataclass
class Trial:
    """A feasible sheet layout from one solve: frame placements and the area they cover."""

    items: list[Item]
    area: float
    complete: bool


@dataclass
class StripRun:
    """What one solve gave: the parts ending inside the sheet (``None`` if the solver failed),
    the far end of all the parts along the strip, whether the clock cut it short, and the
    evaluation budget it was given."""

    trial: Trial | None
    end: float
    hit: bool
    evaluations: int = 0


def solve_strip(subset: list[Part], frame: Frame, options: NestingOptions, budget: Budget,
                seed: int, quarter: bool = False, boost: float = 1.0,
                shapes: Shapes | None = None) -> StripRun:
    """Pack ``subset`` into the strip; keep the parts that end inside the sheet.

    ``quarter`` restricts free rotation to quarter turns: panels cut from a quad net are
    nearly rectangular and often pack denser edge to edge than at sampled angles.
    ``shapes`` (part → representative and the rotation onto it, see
    :func:`~fabrication.nesting.congruence.congruent_classes`) makes congruent parts one item
    with a demand; its placements go to the parts in their order in ``subset``.
    """
    import spyrrow

    kinds = _kinds(subset, shapes)
    centres = [p.outline.mean(axis=0) for p in subset]
    items = [spyrrow.Item(str(k), [tuple(v) for v in (subset[m[0]].outline - centres[m[0]])],
                          len(m), rotation_angles("90" if quarter else options.rotations),
                          reflection_axis=0.0 if options.allow_mirror else None)
             for k, m in enumerate(kinds)]
    config = budget.config(len(subset), options, seed, boost)
    began = time.perf_counter()
    try:
        solution = spyrrow.StripPackingInstance("sheet", frame.height, items).solve(config)
    except (ValueError, RuntimeError):
        return StripRun(None, math.inf, False, config.max_evaluations)
    hit = time.perf_counter() - began >= 0.95 * (config.exploration_time +
                                                 config.compression_time).total_seconds()
    turn = _turns(subset, kinds, shapes)
    queues = [list(m) for m in kinds]
    kept: list[Item] = []
    area, end = 0.0, 0.0
    for placed in solution.placed_items:
        i = queues[int(placed.id)].pop(0)
        outline = subset[i].outline
        # The item is the kind's first part; part i is it turned by turn[i] about its centre.
        rotation = placed.rotation - turn[i] if placed.reflected else placed.rotation + turn[i]
        lin = Placement("", 0, rotation, placed.reflected, 0.0, 0.0).matrix
        offset = np.asarray(placed.translation) - lin @ centres[i]
        far = float((outline @ lin.T)[:, 0].max() + offset[0])
        end = max(end, far)
        if far <= frame.limit:
            kept.append((i, rotation, placed.reflected, offset))
            area += subset[i].area
    return StripRun(Trial(kept, area, len(kept) == len(subset)), end, hit,
                    config.max_evaluations)


def _kinds(subset: list[Part], shapes: Shapes | None) -> list[list[int]]:
    """Positions in ``subset`` grouped by shape, in order of first appearance."""
    if shapes is None:
        return [[i] for i in range(len(subset))]
    kinds: dict[str, list[int]] = {}
    for i, p in enumerate(subset):
        kinds.setdefault(shapes[p.name][0], []).append(i)
    return list(kinds.values())


def _turns(subset: list[Part], kinds: list[list[int]], shapes: Shapes | None) -> list[float]:
    """The rotation (degrees) taking each part onto the first part of its kind."""
    turn = [0.0] * len(subset)
    if shapes is not None:
        for members in kinds:
            first = shapes[subset[members[0]].name][1]
            for i in members:
                turn[i] = shapes[subset[i].name][1] - first
    return turn


def shelf_trial(pool: list[Part], frame: Frame, options: NestingOptions) -> Trial:
    """One sheet of the shelf baseline over the remaining parts, in frame coordinates."""
    spots = shelf_pack(pool, frame.along, frame.across, options.spacing, options.rotations,
                       max_bins=1, boxes=frame.boxes)
    items = [(sp.index, sp.angle, False, sp.offset + frame.margin) for sp in spots]
    area = sum(pool[sp.index].area for sp in spots)
    return Trial(items, area, len(items) == len(pool))
