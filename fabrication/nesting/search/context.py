"""What every solve of one job shares: the strip, the options, the budget, the workers."""

from __future__ import annotations

import time
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Callable, Sequence

from ..model import NestingOptions, Part
from .budget import Budget
from .frame import Frame
from .strip import StripRun, solve_strip

# Solves run side by side in each round; fixed, not taken from the machine, so that every
# machine gives one layout.
PARALLEL = 2


@dataclass
class Tally:
    """Solves run so far, and how many of them (or of the rounds) the clock cut short."""

    solves: int = 0
    capped: int = 0


@dataclass
class Search:
    """The context of one nesting job. ``solve`` is the one-strip solver (replaceable, e.g.
    to make a solve fail on purpose); results come back in the order asked, whatever order
    the workers finish in."""

    frame: Frame
    options: NestingOptions
    budget: Budget
    executor: Executor
    tally: Tally = field(default_factory=Tally)
    solve: Callable[..., StripRun] = solve_strip

    def run(self, subsets: Sequence[list[Part]], seeds: Sequence[int],
            quarter: Sequence[bool], boost: float = 1.0) -> list[StripRun]:
        """Solve the subsets side by side (pairs of ``subsets``/``seeds``/``quarter``)."""
        runs = list(self.executor.map(
            lambda sub, sd, q: self.solve(sub, self.frame, self.options, self.budget, sd, q,
                                          boost),
            subsets, seeds, quarter))
        self.tally.solves += len(runs)
        self.tally.capped += sum(r.hit for r in runs)
        return runs

    def out_of_time(self) -> bool:
        """Whether the job's clock cap has passed (counted: another machine may go further)."""
        if time.perf_counter() >= self.budget.deadline:
            self.tally.capped += 1
            return True
        return False
