"""Multi-sheet nesting with the sparrow strip-packing solver (through spyrrow).

sparrow packs items into a strip of fixed height and minimises its length; a stock sheet is
a strip cut at a fixed length. Sheets are therefore filled one after the other from the
parts left: the largest part left anchors each sheet, the others follow in a seeded random
order so that each sheet gets a mix of sizes. A sheet is a bracket search on density: a
candidate set (the largest set known to fit, topped up in pool order with every part that
keeps it under a target density, so small parts fill the room that large ones cannot) is
packed into the strip; if it ends inside the sheet the target rises, otherwise it falls, and
the parts lying wholly inside the sheet are kept as a feasible fallback. The best layout
becomes the sheet.

Finally the parts of the last sheet are offered to the sheets with the most free room, each
re-solved with its new parts; a part whose move fails is swapped for small parts of a
receiving sheet, which later rounds move in turn. The last sheet goes when they all find a
place. The search itself lives in :mod:`fabrication.nesting.search`.
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from typing import Sequence

from scmc.progress import Progress

from .baseline import flat_boxes, shelf_nest
from .congruence import congruent_classes
from .geometry import area_lower_bound, check_parts_fit, index_parts
from .model import NestingOptions, NestingResult, Part, Sheet
from .search import (PARALLEL, Frame, Search, Tally, fill_sheets, plan_budget, pool_order,
                     sheet_layouts)
from .search.ahead import AheadPool, InlineExecutor
from .search.zygote import Zygote


# Solving ahead pays from a few rounds on; below this many sheets of part area, solves run in
# threads (the zygote's start, about half a second, would cost more than waiting saves).
AHEAD_MIN_SHEETS = 2.0


def nest_panels(parts: Sequence[Part], sheet: Sheet,
                options: NestingOptions = NestingOptions(), *, workers: int = PARALLEL,
                rounds: list | None = None, progress: Progress | None = None) -> NestingResult:
    """Place every part on as few sheets as possible; raises :class:`SCMCError` on bad input.

    Deterministic for given parts, sheet and options unless the time limit cuts solves short
    (then ``diagnostics`` says so). ``workers`` solves run at once (the layout is the same
    for any number): with more than one, on a job of more than ``AHEAD_MIN_SHEETS`` sheets,
    they run in forked processes and a worker that would wait solves ahead (see
    :mod:`~fabrication.nesting.search.ahead`). ``rounds``, a
    list, receives the CPU seconds of every solve round by round (see
    :class:`~fabrication.nesting.search.Tally`; solves then run in threads, none ahead):
    with ``workers=1`` they measure the critical path of a run on two idle cores without
    solving ahead, even on a loaded machine. ``progress`` (its stage running) gets a bar of
    the parts placed, sheet by sheet.
    """
    start = time.perf_counter()
    sheet.check()
    options.check(sheet)
    by_name = index_parts(parts)
    check_parts_fit(by_name.values(), sheet, options.rotations)
    # the solves' process starts now, importing sparrow while the job is prepared
    zygote = Zygote() if workers > 1 and rounds is None and \
        sum(p.area for p in by_name.values()) > AHEAD_MIN_SHEETS * sheet.usable_area else None
    try:
        frame = Frame.of(sheet, options)
        frame.boxes = flat_boxes(list(by_name.values()), frame.along, frame.across,
                                 options.rotations)
        # Congruent parts are one item with a demand for the solver. The pool stays in its
        # random order: ordering it by shape, so that sheets take congruent parts together,
        # cost the dome a sheet (21 instead of 20) and twice the time.
        shapes = congruent_classes(sorted(by_name.values(), key=lambda p: p.name),
                                   options.rotations)
        order = pool_order(by_name.values(), options.seed)
        budget = plan_budget(order, sheet, options, start)
        with ThreadPoolExecutor(max(1, workers)) as executor:
            search = Search(frame, options, budget, executor, shapes=shapes,
                            bar=progress.bar(len(order), "panels placed") if progress is not None else None)
            search.tally.rounds = rounds
            if zygote is not None:
                search.ahead = solving_ahead(search, order, workers, zygote)
            layouts = sheet_layouts(fill_sheets(order, search), search)
    finally:
        if zygote is not None:
            zygote.close()
    result = NestingResult(sheet=sheet, options=options, parts=by_name, sheets=layouts,
                           lower_bound=area_lower_bound(order, sheet),
                           elapsed=time.perf_counter() - start, method="sparrow",
                           solves=search.tally.solves,
                           evaluations=search.tally.evaluations)
    # Rows of near-identical rectangles can beat short solves on large jobs; never return
    # more sheets than the plain shelf layout of all the parts.
    shelf = shelf_nest(list(by_name.values()), sheet, options,
                       boxes=None if frame.swap else frame.boxes)
    if shelf.n_sheets < result.n_sheets:
        result.diagnostics.append(f"the shelf layout needs {shelf.n_sheets} sheets, the "
                                  f"sparrow one {result.n_sheets}: shelf layout kept")
        result.sheets, result.method = shelf.sheets, "shelf (fewer sheets than sparrow)"
    result.elapsed = time.perf_counter() - start
    result.cut = list(search.tally.cut)
    if result.cut:
        result.diagnostics.append(_cut_note(result.cut, options.time_limit))
    return result


def solving_ahead(search: Search, order: list[Part], workers: int,
                  zygote: Zygote) -> AheadPool:
    """Solves of ``search`` forked by ``zygote`` (told the job here; the caller ends it), a
    free worker solving ahead what a replay of the search from ``order`` (the same job,
    solves looked up) asks for next."""
    def replay(solve) -> None:
        fill_sheets(order, replace(search, executor=InlineExecutor(), tally=Tally(),
                                   solve=solve, ahead=None, bar=None))
    zygote.job((search.frame, search.options, search.budget, search.shapes))
    return AheadPool(workers, zygote, replay, search.frame.usable_area, search.frame.limit)


def _cut_note(cut: list[str], limit: float) -> str:
    """The note naming what the time limit cut (the first few, then a count)."""
    shown = ", ".join(cut[:8]) + (f" and {len(cut) - 8} more" if len(cut) > 8 else "")
    return (f"the {limit:g} s time limit cut {len(cut)} solve(s) short ({shown}): this layout "
            f"is not reproducible; raise --time-limit for one that is")
