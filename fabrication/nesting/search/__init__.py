"""The multi-sheet search of the sparrow nesting, one concept per module.

``frame``: the sheet as sparrow's strip; ``budget``: the work a solve may do; ``strip``: one
solve; ``context``: what the solves of one job share; ``bracket``: one sheet by a bracket
search on density; ``sheets``: sheets in turn, each round its largest part; ``absorb``: the
last sheet emptied into the others; ``layout``: the whole search; ``ahead``: solving ahead
while a round waits for its slowest solve, in processes forked by a ``zygote``.
"""

from .absorb import SWAP_SHARE, Move, absorb_last, ejecta, plan_moves
from .bracket import (MAX_TARGET, Bracket, SheetFill, fill_sheet, first_strategies,
                      next_targets, top_up)
from .budget import Budget, plan_budget
from .context import PARALLEL, Search, Tally, critical_path
from .frame import Frame
from .layout import fill_sheets, sheet_layouts
from .sheets import Group, anchored, fill_pool, pool_order
from .strip import StripRun, Trial, shelf_trial, solve_strip

__all__ = ["MAX_TARGET", "PARALLEL", "SWAP_SHARE", "Bracket", "Budget", "Frame", "Group",
           "Move", "Search", "SheetFill", "StripRun", "Tally", "Trial", "absorb_last",
           "anchored", "critical_path", "ejecta", "fill_pool", "fill_sheet", "fill_sheets",
           "first_strategies", "next_targets", "plan_budget", "plan_moves", "pool_order",
           "sheet_layouts", "shelf_trial", "solve_strip", "top_up"]
