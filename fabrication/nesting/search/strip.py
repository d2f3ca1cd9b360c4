"""One solve: a set of parts packed into the strip by sparrow, or by the shelf baseline."""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Callable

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
                shapes: Shapes | None = None, *, abandon: bool = False) -> StripRun:
    """Pack ``subset`` into the strip; keep the parts that end inside the sheet.

    The result is sparrow's first feasible layout with every part inside the sheet (the set
    fits, and the rest of the solve would only shorten a strip that is cut at the sheet's
    length anyway), else its final layout. ``abandon`` returns at that first layout while
    the solver's thread runs on, which only a process that ends right after may do (a forked
    solve); the result is the same either way.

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
    placer = _Placer(subset, kinds, centres, _turns(subset, kinds, shapes))
    # sparrow keeps its separation from the strip's end too: a wider strip has a part outside
    reach = frame.limit + config.min_items_separation

    def inside(solution) -> bool:
        return solution.width <= reach and \
            max(far for *_, far in placer.items(solution)) <= frame.limit

    began = time.perf_counter()
    try:
        solution, early = first_inside(spyrrow.StripPackingInstance("sheet", frame.height, items),
                                       config, inside, abandon)
    except (ValueError, RuntimeError):
        return StripRun(None, math.inf, False, config.max_evaluations)
    hit = not early and time.perf_counter() - began >= 0.95 * (
        config.exploration_time + config.compression_time).total_seconds()
    kept: list[Item] = []
    area, end = 0.0, 0.0
    for i, rotation, reflected, offset, far in placer.items(solution):
        end = max(end, far)
        if far <= frame.limit:
            kept.append((i, rotation, reflected, offset))
            area += subset[i].area
    return StripRun(Trial(kept, area, len(kept) == len(subset)), end, hit,
                    config.max_evaluations)


# How often (s) a solve that may be abandoned looks at the layouts sparrow reported.
POLL_SECONDS = 0.004


def first_inside(instance, config, inside: Callable[[object], bool], abandon: bool
                 ) -> tuple[object, bool]:
    """Solve ``instance``: the first feasible layout sparrow reports that is ``inside``, and
    ``True``; else the final layout and ``False``. sparrow's reports come in the same order
    on every run (its work is a function of the seed and the evaluation budget), so the one
    found does not depend on when they are read. With ``abandon`` the solver's thread is
    left running once it is found."""
    import spyrrow

    feasible = (spyrrow.ReportType.ExplFeas, spyrrow.ReportType.CmprFeas)
    queue = spyrrow.ProgressQueue()
    outcome: dict[str, object] = {}  # what the solver's thread ends with

    def solve() -> None:
        try:
            outcome["final"] = instance.solve(config, progress=queue)
        except BaseException as exc:  # re-raised in the caller's thread
            outcome["error"] = exc

    thread = threading.Thread(target=solve, name="sparrow", daemon=True)
    thread.start()
    while True:
        # without ``abandon`` this waits for the end; with it a thread still running is left
        thread.join(POLL_SECONDS if abandon else None)
        ended = not thread.is_alive()   # before the last look, so that no report is missed
        for report, solution in queue.drain():
            if report in feasible and inside(solution):
                return solution, True
        if ended:
            break
    if "error" in outcome:
        raise outcome["error"]
    return outcome["final"], False


@dataclass
class _Placer:
    """Where sparrow's placed items put the parts of ``subset``: the item of a kind is its
    first part, part ``i`` is it turned by ``turn[i]`` about its centre; congruent parts take
    the kind's placements in their order."""

    subset: list[Part]
    kinds: list[list[int]]
    centres: list[np.ndarray]
    turn: list[float]

    def items(self, solution) -> list[tuple[int, float, bool, np.ndarray, float]]:
        """Per placed part: its index, rotation, reflection, offset of its outline's own
        origin, and its far end along the strip."""
        queues = [list(m) for m in self.kinds]
        out = []
        for placed in solution.placed_items:
            i = queues[int(placed.id)].pop(0)
            turn = self.turn[i]
            rotation = placed.rotation - turn if placed.reflected else placed.rotation + turn
            lin = Placement("", 0, rotation, placed.reflected, 0.0, 0.0).matrix
            offset = np.asarray(placed.translation) - lin @ self.centres[i]
            far = float((self.subset[i].outline @ lin.T)[:, 0].max() + offset[0])
            out.append((i, rotation, placed.reflected, offset, far))
        return out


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
