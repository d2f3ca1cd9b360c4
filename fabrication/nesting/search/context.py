"""What every solve of one job shares: the strip, the options, the budget, the workers."""

from __future__ import annotations

import time
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

from ..model import NestingOptions, Part
from .budget import Budget
from .frame import Frame
from .strip import Shapes, StripRun, solve_strip

# Solves run side by side in each round; fixed, not taken from the machine, so that every
# machine gives one layout.
PARALLEL = 2


@dataclass
class Tally:
    """Solves run so far, and those the clock cut short or skipped (named, e.g. ``S03
    round 2``): with any of them the layout depends on the machine's speed.

    ``rounds``, when a list, receives per round (its label, and per solve the CPU seconds
    of the process during it and the parts solved): with one worker those seconds are the
    solve's own, which gives the critical path of a run on two idle cores (see
    :func:`critical_path`).
    """

    solves: int = 0
    evaluations: int = 0  # the solver evaluations the solves were given
    cut: list[str] = field(default_factory=list)
    rounds: list[tuple[str, list[tuple[float, int]]]] | None = None


def critical_path(rounds: Sequence[tuple[str, Sequence[tuple[float, int]]]],
                  workers: int = PARALLEL) -> float:
    """Seconds the solves of ``rounds`` take on ``workers`` otherwise idle cores: each round
    waits for its last solve, and its solves go in order to the first worker free (as
    :meth:`Search.run` hands them out)."""
    total = 0.0
    for _, solves in rounds:
        free = [0.0] * workers
        for seconds, _ in solves:
            k = free.index(min(free))
            free[k] += seconds
        total += max(free)
    return total


@dataclass
class Search:
    """The context of one nesting job. ``solve`` is the one-strip solver (replaceable, e.g.
    to make a solve fail on purpose); results come back in the order asked, whatever order
    the workers finish in, so running them side by side changes no result."""

    frame: Frame
    options: NestingOptions
    budget: Budget
    executor: Executor
    tally: Tally = field(default_factory=Tally)
    solve: Callable[..., StripRun] = solve_strip
    shapes: Shapes | None = None  # congruent parts, solved as one item with a demand
    ahead: Any = None  # an AheadPool (see .ahead) solving in forked processes, or None
    bar: Any = None  # a scmc.progress.Bar counting the parts placed, or None (silent)
    phase: str = ""  # what the solves are for, shown with the count (e.g. "filling S03")

    def run(self, subsets: Sequence[list[Part]], seeds: Sequence[int],
            quarter: Sequence[bool], labels: Sequence[str], boost: float = 1.0
            ) -> list[StripRun]:
        """Solve the subsets side by side (pairs of ``subsets``/``seeds``/``quarter``;
        ``labels`` name the solves in the report of those the clock cut)."""
        def one(sub: list[Part], sd: int, q: bool) -> tuple[StripRun, float]:
            began = time.process_time()
            run = self.solve(sub, self.frame, self.options, self.budget, sd, q, boost,
                             shapes=self.shapes)
            return run, time.process_time() - began

        if self.ahead is not None:  # forked solves, a free worker solving ahead
            timed = [(run, 0.0) for run in self.ahead.solve_all(
                [(list(sub), sd, q, boost) for sub, sd, q in zip(subsets, seeds, quarter)])]
        else:
            timed = list(self.executor.map(one, subsets, seeds, quarter))
        runs = [run for run, _ in timed]
        if self.tally.rounds is not None:
            self.tally.rounds.append((labels[0] if labels else "",
                                      [(cpu, len(sub)) for (_, cpu), sub in zip(timed, subsets)]))
        self.tally.solves += len(runs)
        self.tally.evaluations += sum(r.evaluations for r in runs)
        self.tally.cut += [label for label, r in zip(labels, runs) if r.hit]
        self.placed(0)
        return runs

    def placed(self, parts: int, phase: str | None = None) -> None:
        """Count ``parts`` more placed on the job's bar (if any), with the phase of the
        search and the evaluations given so far."""
        if phase is not None:
            self.phase = phase
        if self.bar is not None:
            given = f"{self.tally.evaluations / 1e6:.1f} M evaluations"
            self.bar.advance(parts, note=f"{self.phase}, {given}" if self.phase else given)

    def out_of_time(self, label: str) -> bool:
        """Whether the job's clock cap has passed (then ``label``, what is skipped, is
        reported: another machine may go further)."""
        if time.perf_counter() >= self.budget.deadline:
            self.tally.cut.append(label)
            return True
        return False
