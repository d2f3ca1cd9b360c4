"""Multi-sheet nesting with the sparrow strip-packing solver (through spyrrow).

sparrow packs items into a strip of fixed height and minimises its length; a stock sheet is
a strip cut at a fixed length. Sheets are therefore filled one after the other from the
parts left: the largest part left anchors each sheet, the others follow in a seeded random
order so that each sheet gets a mix of sizes. A sheet is a bracket search on density: a
candidate set (the largest set known to fit, topped up in pool order with every part that
keeps it under a target density, so small parts fill the room that large ones cannot) is
packed into the strip; if it ends inside the sheet the target rises, otherwise it falls, and
the parts lying wholly inside the sheet are kept as a feasible fallback. Up to two
candidates are solved side by side per round. With free rotation the first round pits
quarter turns against any angle and the denser strategy runs the later rounds. The best
layout becomes the sheet.

Finally the parts of the last sheet are offered to the sheets with the most free room, each
re-solved with its new parts; a part whose move fails is swapped for small parts of a
receiving sheet, which later rounds move in turn. The last sheet goes when they all find a
place; swapped-out parts still left are laid out anew (or the swaps undone, should that
need more than one sheet).

The strip is the usable sheet widened by the spacing on every side, because sparrow keeps
its separation from the strip walls too, while parts may touch the trimmed border.
"""

from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from datetime import timedelta
from typing import Iterable, Sequence

import numpy as np


from .baseline import FlatBox, flat_boxes, shelf_nest, shelf_pack
from .geometry import area_lower_bound, check_parts_fit, index_parts, rotation_angles
from .model import NestingOptions, NestingResult, Part, Placement, Sheet, SheetLayout

# Extra separation (mm) asked of the solver so that rounding never brings parts under spacing.
_SEPARATION_PAD = 0.05
# Solver evaluations per part and solve when the job is small enough (≈ 3 s for 35 parts).
_EVALS_PER_PART = 40_000
# Single-thread evaluation rate (measured on quads, ~20 % margin) that sizes the budgets of
# large jobs; a slower machine meets the time cap instead and says so in the diagnostics.
_EVALS_PER_SECOND = 450_000
# Rounds of solves per sheet (grow / shrink the candidate set) and solves run side by side
# in each round; fixed, not taken from the machine, so that every machine gives one layout.
_ROUNDS = 4
_PARALLEL = 2
# Rounds a sheet takes on average, with some headroom (measured on the dome: 2.5).
_PLANNED_ROUNDS = 3
# Step of the target density between the candidates of a round (fraction of the sheet), and
# the bracket width at which a sheet stops (at least the smallest part left).
_TARGET_STEP = 0.04
_BRACKET_TOL = 0.01
# No candidate asks for more than this density (a set as large as the sheet cannot fit).
_MAX_TARGET = 0.98
# Rounds spent moving the parts of the last sheet onto the others.
_ABSORB_ROUNDS = 8
# Those solves are few and must beat a full sheet's density: they get a larger budget.
_ABSORB_BOOST = 2.0
# A swap gives back small parts worth at least this share of the part it takes.
_SWAP_SHARE = 0.6
# Density asked of the first sheet before any has been packed.
_FIRST_DENSITY = 0.84


@dataclass
class _Frame:
    """The solver's strip: ``height`` across, parts must end before ``limit`` along it.

    ``swap`` turns the layout a quarter turn onto the sheet, so that the strip runs along the
    sheet's long side (its ragged end, where area is lost, is then the short one).
    """

    height: float
    limit: float
    margin: float
    swap: bool
    sheet: Sheet
    boxes: dict[str, FlatBox] | None = None  # the parts' shelf boxes, computed once

    @property
    def along(self) -> float:
        return self.limit - self.margin

    @property
    def across(self) -> float:
        return self.height - 2 * self.margin

    @classmethod
    def of(cls, sheet: Sheet, options: NestingOptions) -> "_Frame":
        swap = sheet.usable_height > sheet.usable_length and options.rotations != "none"
        across, along = sorted((sheet.usable_length, sheet.usable_height)) if swap else \
            (sheet.usable_height, sheet.usable_length)
        s = options.spacing
        return cls(height=across + 2 * s, limit=along + s, margin=s, swap=swap, sheet=sheet)

    @property
    def usable_area(self) -> float:
        return self.sheet.usable_area

    def to_sheet(self, name: str, sheet_index: int, rotation: float, reflected: bool,
                 offset: np.ndarray) -> Placement:
        """Turn a frame placement (offset of the outline's own origin) into a sheet one."""
        q = offset - self.margin
        if self.swap:
            q = np.array([-q[1] + self.sheet.usable_length, q[0]])
            rotation += 90.0
        q = q + self.sheet.trim
        return Placement(name, sheet_index, float(rotation % 360.0), bool(reflected),
                         float(q[0]), float(q[1]))


@dataclass
class _Budget:
    """Deterministic per-solve evaluation budget plus a wall-clock cap for the whole job."""

    evals_per_part: int
    planned_seconds: float
    deadline: float

    def config(self, n_items: int, options: NestingOptions, seed: int, boost: float = 1.0):
        import spyrrow

        left = max(self.deadline - time.perf_counter(), 0.05)
        cap = min(max(3.0 * boost * self.planned_seconds, 0.5), left)
        config = spyrrow.StripPackingConfig(
            min_items_separation=options.spacing + _SEPARATION_PAD,
            total_computation_time=None, exploration_time=1, compression_time=1,
            max_evaluations=int(boost * self.evals_per_part * n_items),
            num_workers=1,  # one worker: the same seed and budget give the same layout
            seed=seed)
        # The constructor takes whole seconds; the properties take sub-second durations.
        config.exploration_time = timedelta(seconds=0.8 * cap)
        config.compression_time = timedelta(seconds=0.2 * cap)
        return config


@dataclass
class _Trial:
    """A feasible sheet layout from one solve: frame placements and the area they cover."""

    items: list[tuple[int, float, bool, np.ndarray]]  # (pool index, rotation, reflected, offset)
    area: float
    complete: bool


def nest_panels(parts: Sequence[Part], sheet: Sheet,
                options: NestingOptions = NestingOptions()) -> NestingResult:
    """Place every part on as few sheets as possible; raises :class:`SCMCError` on bad input.

    Deterministic for given parts, sheet and options unless the time limit cuts solves short
    (then ``diagnostics`` says so).
    """
    start = time.perf_counter()
    sheet.check()
    options.check(sheet)
    by_name = index_parts(parts)
    check_parts_fit(by_name.values(), sheet, options.rotations)
    frame = _Frame.of(sheet, options)
    frame.boxes = flat_boxes(list(by_name.values()), frame.along, frame.across,
                             options.rotations)
    order = _pool_order(by_name.values(), options.seed)
    budget = _plan_budget(order, sheet, options, start)
    layouts, solves, capped = _fill_sheets(order, frame, options, budget)
    result = NestingResult(sheet=sheet, options=options, parts=by_name, sheets=layouts,
                           lower_bound=area_lower_bound(order, sheet),
                           elapsed=time.perf_counter() - start, method="sparrow", solves=solves)
    # Rows of near-identical rectangles can beat short solves on large jobs; never return
    # more sheets than the plain shelf layout of all the parts.
    shelf = shelf_nest(list(by_name.values()), sheet, options,
                       boxes=None if frame.swap else frame.boxes)
    if shelf.n_sheets < result.n_sheets:
        result.diagnostics.append(f"the shelf layout needs {shelf.n_sheets} sheets, the "
                                  f"sparrow one {result.n_sheets}: shelf layout kept")
        result.sheets, result.method = shelf.sheets, "shelf (fewer sheets than sparrow)"
    result.elapsed = time.perf_counter() - start
    if capped:
        result.diagnostics.append(f"{capped} solve(s) hit the time limit; the layout may "
                                  f"differ between runs")
    return result


def _pool_order(parts: Iterable[Part], seed: int) -> list[Part]:
    """Parts in a seeded random order: every sheet then draws a representative mix of sizes,
    which packs denser than largest-first when each sheet is solved on its own."""
    order = sorted(parts, key=lambda p: p.name)
    rng = np.random.default_rng(seed)
    return [order[i] for i in rng.permutation(len(order))]


def _plan_budget(order: list[Part], sheet: Sheet, options: NestingOptions,
                 start: float) -> _Budget:
    """Size the per-solve budget from the job alone (never from the clock) so runs repeat."""
    total = sum(p.area for p in order)
    est_sheets = max(1, math.ceil(total / (0.75 * sheet.usable_area)))
    per_sheet = max(1, math.ceil(len(order) / est_sheets))
    rounds = _PLANNED_ROUNDS * est_sheets + _ABSORB_BOOST * _ABSORB_ROUNDS
    # Four fifths of the limit shared by the planned rounds; the rest absorbs their spread.
    seconds = 0.8 * options.time_limit / rounds
    evals = options.evaluations or max(500, min(_EVALS_PER_PART,
                                                int(_EVALS_PER_SECOND * seconds / per_sheet)))
    # The final shelf comparison costs about half a millisecond per part.
    reserve = max(0.15 * options.time_limit, 5e-4 * len(order))
    return _Budget(evals, seconds, start + max(options.time_limit - reserve,
                                               0.5 * options.time_limit))


@dataclass
class _Group:
    """The parts of one sheet and their feasible layout (indices into ``parts``)."""

    parts: list[Part]
    trial: _Trial


def _fill_sheets(order: list[Part], frame: _Frame, options: NestingOptions,
                 budget: _Budget) -> tuple[list[SheetLayout], int, int]:
    """Fill sheets in turn until every part is placed, then try to empty the last sheet into
    the others; returns layouts, solves, capped solves."""
    with ThreadPoolExecutor(_PARALLEL) as executor:
        groups, solves, capped = _fill_pool(order, frame, options, budget, executor, 0)
        n, c = _absorb_last(groups, frame, options, budget, executor)
    layouts = []
    for index, g in enumerate(groups):
        placements = [frame.to_sheet(g.parts[i].name, index, rot, refl, off)
                      for i, rot, refl, off in g.trial.items]
        layouts.append(SheetLayout(index, placements, g.trial.area,
                                   g.trial.area / frame.usable_area))
    return layouts, solves + n, capped + c


def _fill_pool(pool: list[Part], frame: _Frame, options: NestingOptions, budget: _Budget,
               executor: ThreadPoolExecutor, first: int) -> tuple[list[_Group], int, int]:
    """Sheets filled one after the other from ``pool`` (``first`` numbers the first one, for
    its seed); returns the sheets, solves, capped solves."""
    groups: list[_Group] = []
    density = _FIRST_DENSITY
    solves = capped = 0
    while pool:
        pool = _anchored(pool)
        trial, n, c, reached = _fill_one(pool, frame, options, budget, density,
                                         options.seed + 1000 * (first + len(groups)), executor)
        solves, capped = solves + n, capped + c
        chosen = [i for i, *_ in trial.items]
        groups.append(_Group([pool[i] for i in chosen], _reindex(trial, chosen)))
        if len(chosen) < len(pool) and reached > 0:
            density = min(max(reached, 0.3), 0.95)  # the next sheet's first guess
        taken = set(chosen)
        pool = [p for i, p in enumerate(pool) if i not in taken]
    return groups, solves, capped


def _anchored(pool: list[Part]) -> list[Part]:
    """The pool with its largest part moved to the front, the others in their order.

    Every sheet is then built round the largest part left while small parts remain to fill
    its gaps; top-ups skip parts too large for the room, so without an anchor the largest
    parts drift to the last sheets, which then pack poorly.
    """
    big = max(range(len(pool)), key=lambda i: (pool[i].area, pool[i].name))
    return [pool[big]] + pool[:big] + pool[big + 1:]


def _reindex(trial: _Trial, chosen: list[int]) -> _Trial:
    """The trial with item indices renumbered to positions in ``chosen``."""
    where = {i: k for k, i in enumerate(chosen)}
    return _Trial([(where[i], r, f, o) for i, r, f, o in trial.items], trial.area, True)


@dataclass
class _Move:
    """One absorb solve: sheet ``sheet`` takes ``add`` and, in a swap, gives up ``give``."""

    sheet: int
    add: list[Part]
    give: list[Part]


def _absorb_last(groups: list[_Group], frame: _Frame, options: NestingOptions,
                 budget: _Budget, executor: ThreadPoolExecutor) -> tuple[int, int]:
    """Move the last sheet's parts into the free room of the other sheets, re-solving each
    receiving sheet with its new parts; drops the last sheet when it empties.

    A part whose move has failed is swapped instead: a sheet with room takes it and gives
    back small parts worth most of its area, which later rounds move more easily (an
    ejection chain). When the parts go to fewer sheets than solves can run side by side, a
    second plan offers them to other sheets in the same round; the first plan wins where
    both succeed. Parts that find no place end on a last sheet again.
    """
    if len(groups) < 2:
        return 0, 0
    last = groups.pop()
    before = list(groups)  # groups are replaced, never changed in place: a shallow copy
    pending = list(last.parts)
    solves = capped = 0
    failures: dict[int, int] = {}  # a sheet that failed twice is not offered parts again
    missed: set[str] = set()  # parts whose plain move failed: they are swapped
    for attempt in range(_ABSORB_ROUNDS):
        if not pending:
            break
        if time.perf_counter() >= budget.deadline:
            capped += 1  # stopped by the clock: another machine may go further
            break
        barred = {j for j, n in failures.items() if n >= 2}
        plans = [_plan_moves(groups, pending, barred, missed, frame.usable_area)]
        if plans[0] and len(plans[0]) < _PARALLEL:
            plans.append(_plan_moves(groups, pending, barred | {m.sheet for m in plans[0]},
                                     missed, frame.usable_area))
        moves = [m for plan in plans for m in plan]
        if not moves:
            break
        seeds = [options.seed + 7919 * (attempt + 1) + m.sheet for m in moves]
        # Quarter turns first; a retry mixes in any-angle solves, so it is a different solve.
        quarter = [options.rotations == "free" and (attempt % 2 == 0 or k % 2 == 0)
                   for k in range(len(moves))]
        subsets = [_kept(groups[m.sheet].parts, m.give) + m.add for m in moves]
        runs = list(executor.map(
            lambda sub, sd, q: _solve(sub, frame, options, budget, sd, q, _ABSORB_BOOST),
            subsets, seeds, quarter))
        solves += len(moves)
        moved: set[str] = set()
        given: list[Part] = []
        for m, subset, (trial, _, hit) in zip(moves, subsets, runs):
            capped += hit
            names = {p.name for p in m.add}
            if trial is not None and trial.complete and not names & moved:
                groups[m.sheet] = _Group(subset, trial)
                moved |= names
                given += m.give
            elif trial is None or not trial.complete:
                failures[m.sheet] = failures.get(m.sheet, 0) + 1
                missed |= names
        pending = [p for p in pending if p.name not in moved] + given
    names = {p.name for p in pending}
    if names <= {p.name for p in last.parts}:  # what is left still has its old places
        if pending:
            groups.append(_restricted(last, names))
        return solves, capped
    # Swapped-out parts are left: lay them out anew, unless that costs more than the one
    # sheet it replaces (the time may be up), in which case the swaps are undone.
    more, n, c = _fill_pool(pending, frame, options, budget, executor, len(groups))
    solves, capped = solves + n, capped + c
    if len(more) > 1:
        groups[:] = before + [last]
    else:
        groups += more
    return solves, capped


def _plan_moves(groups: list[_Group], pending: list[Part], barred: set[int],
                missed: set[str], usable: float) -> list[_Move]:
    """Assign the pending parts (largest first) to the sheets with the most free room,
    counting as free what separates a sheet from the best density reached (at least the
    density asked of a first sheet); ``[]`` when the room cannot hold them all (moving only
    some would not save the sheet). A part in ``missed`` goes to a sheet of its own as a
    swap, when that sheet has small parts to give; parts left over once every sheet holds a
    swap wait for a later round.
    """
    reach = max(max(g.trial.area for g in groups) * 1.02, _FIRST_DENSITY * usable)
    free = {j: reach - g.trial.area for j, g in enumerate(groups) if j not in barred}
    if sum(max(f, 0.0) for f in free.values()) < sum(p.area for p in pending):
        return []
    moves: dict[int, _Move] = {}
    for part in sorted(pending, key=lambda p: (-p.area, p.name)):
        open_ = [j for j in free if j not in moves or not moves[j].give]
        if not open_:
            break
        j = max(open_, key=lambda k: (free[k], -k))
        give = _ejecta(groups[j].parts, part) if part.name in missed and j not in moves else []
        moves.setdefault(j, _Move(j, [], give)).add.append(part)
        free[j] -= part.area - sum(p.area for p in give)
    return [moves[j] for j in sorted(moves)]


def _ejecta(parts: list[Part], incoming: Part) -> list[Part]:
    """The smallest parts of a sheet, each at most half the incoming part, worth between
    ``_SWAP_SHARE`` of its area and all of it (so the parts left never grow); ``[]`` when
    the sheet has not enough of them."""
    small = sorted((p for p in parts if p.area <= incoming.area / 2),
                   key=lambda p: (p.area, p.name))
    give, area = [], 0.0
    for p in small:
        if area + p.area > incoming.area:
            break
        give.append(p)
        area += p.area
        if area >= _SWAP_SHARE * incoming.area:
            return give
    return []


def _kept(parts: list[Part], give: list[Part]) -> list[Part]:
    """``parts`` without those in ``give``, in their order."""
    out = {p.name for p in give}
    return [p for p in parts if p.name not in out]


def _restricted(group: _Group, names: set[str]) -> _Group:
    """The sheet with only the parts named, each where it was."""
    keep = [k for k, p in enumerate(group.parts) if p.name in names]
    kept = set(keep)
    items = [it for it in group.trial.items if it[0] in kept]
    trial = _Trial(items, sum(group.parts[i].area for i, *_ in items), True)
    return _Group([group.parts[k] for k in keep], _reindex(trial, keep))


def _fill_one(pool: list[Part], frame: _Frame, options: NestingOptions, budget: _Budget,
              density: float, seed: int, executor: ThreadPoolExecutor
              ) -> tuple[_Trial, int, int, float]:
    """Best sheet layout over a few rounds of parallel solves of candidate part sets.

    A candidate is the largest set known to fit topped up, in pool order, with the parts
    that keep its area under a target density (parts too large for the room are skipped,
    so small ones fill the gaps; the skipped ones lead the next sheet). Densities that fit
    bound the target from below, those that overflow from above; the bracket narrows each
    round until it is thinner than about one small part or yields no set not yet solved.
    """
    usable = frame.usable_area
    total = sum(p.area for p in pool)
    tol = max(_BRACKET_TOL, min(p.area for p in pool) / usable)
    base: list[int] = []  # the largest candidate known to fit (indices into pool)
    lo, hi = 0.0, math.inf  # candidate densities known to fit / to overflow
    at_lo, at_hi = 0.0, math.inf  # the same scaled to the full sheet length
    targets = [density, density + _TARGET_STEP]
    quarter = _first_strategies(options)
    shelf = _shelf_trial(pool, frame, options)
    best: _Trial | None = None
    solves = capped = 0
    solved: set[frozenset[int]] = set()  # candidate sets already solved
    for _ in range(_ROUNDS):
        if time.perf_counter() >= budget.deadline:
            capped += 1  # out of time: the shelf layout below fills the sheet
            break
        if total <= targets[0] * usable:
            cands = [list(range(len(pool)))]  # everything left may fit on this sheet
        else:
            cands = [_top_up(pool, base, t * usable) for t in targets]
        # A narrow bracket can give the same set twice, or one already solved: skip those.
        fresh = []
        for c in cands:
            if (key := frozenset(c)) not in solved:
                solved.add(key)
                fresh.append(c)
        if not fresh:
            break
        cands = fresh
        seeds = [seed + solves + j for j in range(len(cands))]
        runs = list(executor.map(
            lambda c, sd, q: _solve([pool[i] for i in c], frame, options, budget, sd, q),
            cands, seeds, quarter))
        solves += len(cands)
        packing: dict[bool, float] = {}  # strategy → density over the strip length it used
        for c, q, (trial, end, hit) in zip(cands, quarter, runs):
            capped += hit
            share = sum(pool[i].area for i in c) / usable
            if trial is None:
                if share < hi:
                    hi, at_hi = share, share
                continue
            trial = _Trial([(c[i], *rest) for i, *rest in trial.items], trial.area,
                           trial.complete)
            if best is None or trial.area > best.area:
                best = trial
            # The candidate's density scaled to the full sheet length: where to look next.
            at_length = share * frame.along / max(end - frame.margin, 1e-9)
            packing[q] = max(packing.get(q, 0.0), at_length)
            if trial.complete and share > lo:
                lo, base, at_lo = share, c, at_length
            elif not trial.complete and share < hi:
                hi, at_hi = share, at_length
        if best is not None and len(best.items) == len(pool):
            break
        targets = _next_targets(lo, hi, tol, at_lo, at_hi)
        if not targets:
            break
        # Later rounds use the strategy that packed densest over the length it used (not the
        # one that kept most area: the two first candidates differ in size).
        if packing:
            quarter = [max(packing, key=lambda q: (packing[q], q))] * 2
    reached = best.area / usable if best is not None else 0.0
    # The shelf layout competes: near-rectangular parts of equal size can fill rows tighter
    # than a short solve manages; it also guarantees progress.
    if best is None or shelf.area > best.area:
        best = shelf
    return best, solves, capped, reached


def _first_strategies(options: NestingOptions) -> list[bool]:
    """Whether each of the first round's two solves uses quarter turns only: with free
    rotation one tries quarter turns and one any angle (the denser strategy then runs the
    later rounds); panels cut from a quad net are nearly rectangular and usually pack denser
    edge to edge than at sampled angles."""
    return [options.rotations == "free", False]


def _top_up(pool: list[Part], base: list[int], room: float) -> list[int]:
    """``base`` plus, in pool order, every part that keeps the total area within ``room``."""
    chosen = list(base)
    taken = set(base)
    area = sum(pool[i].area for i in base)
    for i, part in enumerate(pool):
        if i not in taken and area + part.area <= room:
            chosen.append(i)
            area += part.area
    return chosen or [0]


def _next_targets(lo: float, hi: float, tol: float, at_lo: float, at_hi: float
                  ) -> list[float]:
    """Target densities for the next round inside the bracket ``(lo, hi)``; ``[]`` once it is
    thinner than ``tol``. ``at_lo`` and ``at_hi`` are the bracket ends' densities scaled by
    the length their strips used to the sheet length: the free length a fitting set left
    says how far to reach, the overflow of one that did not how far to fall back."""
    step = _TARGET_STEP
    if hi == math.inf:  # everything fitted: reach into the free length
        first = min(max(lo + step / 2, at_lo), _MAX_TARGET)
        return sorted({first, min(first + step / 2, _MAX_TARGET)})
    if lo == 0.0:  # everything overflowed: fall back by the overflow
        first = max(min(hi - step / 2, at_hi), step)
        return [max(first - step / 2, step / 2), first]
    if hi - lo < tol:
        return []
    third = (hi - lo) / 3.0
    return [lo + third, lo + 2 * third]


def _solve(subset: list[Part], frame: _Frame, options: NestingOptions, budget: _Budget,
           seed: int, quarter: bool = False,
           boost: float = 1.0) -> tuple[_Trial | None, float, bool]:
    """Pack ``subset`` into the strip; keep the parts that end inside the sheet.

    ``quarter`` restricts free rotation to quarter turns: panels cut from a quad net are
    nearly rectangular and often pack denser edge to edge than at sampled angles.
    Returns the trial (``None`` if the solver failed), the far end of the parts, and whether
    the solve ran into the wall-clock cap.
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
        return None, math.inf, False
    hit = time.perf_counter() - began >= 0.95 * (config.exploration_time +
                                                 config.compression_time).total_seconds()
    kept: list[tuple[int, float, bool, np.ndarray]] = []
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
    return _Trial(kept, area, len(kept) == len(subset)), end, hit


def _shelf_trial(pool: list[Part], frame: _Frame, options: NestingOptions) -> _Trial:
    """One sheet of the shelf baseline over the remaining parts, in frame coordinates."""
    spots = shelf_pack(pool, frame.along, frame.across, options.spacing, options.rotations,
                       max_bins=1, boxes=frame.boxes)
    items = [(sp.index, sp.angle, False, sp.offset + frame.margin) for sp in spots]
    area = sum(pool[sp.index].area for sp in spots)
    return _Trial(items, area, len(items) == len(pool))
