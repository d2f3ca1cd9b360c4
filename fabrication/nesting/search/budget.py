"""The work each solve may do: an evaluation budget sized from the job, and a clock cap."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from datetime import timedelta

from ..model import NestingOptions, Part, Sheet

# Extra separation (mm) asked of the solver so that rounding never brings parts under spacing.
SEPARATION_PAD = 0.05
# ... and its share of the spacing, for wide ones: sparrow's separation falls short of what it
# is asked by a share of it (measured from 2,500 to 3,100 mm: parts up to 2.1 mm closer than
# asked, 6.9e-4 of it, and up to 0.7 mm into the trimmed border). Below 25 mm the fixed pad
# is the larger, so ordinary spacings give the layouts they always gave.
SEPARATION_SHARE = 2e-3


def separation(spacing: float) -> float:
    """The separation asked of sparrow for a ``spacing`` (mm) the layout must keep."""
    return spacing + max(SEPARATION_PAD, SEPARATION_SHARE * spacing)
# Solver evaluations per part and solve when the job is small enough.
EVALS_PER_PART = 40_000
# The work a job is planned for: what one core does in NOMINAL_SECONDS at the reference
# rate (single-thread evaluations per second, measured on quads). Constants, never the
# clock or the time limit, so that every machine does the same work and gives one layout.
# NOMINAL_SECONDS is the least that keeps the dome on 20 sheets with the short separations
# below (less left a 21st: near 20 sheets it has no slack); figures in docs/nesting.md.
EVALS_PER_SECOND = 450_000
NOMINAL_SECONDS = 76.5
# Rounds a sheet takes on average, with some headroom (docs/nesting.md).
PLANNED_ROUNDS = 3
# Rounds spent moving the parts of the last sheet onto the others.
ABSORB_ROUNDS = 8
# Those solves are few and must beat a full sheet's density: they get a larger budget.
ABSORB_BOOST = 2.0
# Separation iterations without improvement before sparrow counts a strike (its defaults:
# 200 exploring, 100 compressing). Shorter separations leave more of the budget to trying
# narrower strips, which packs the dome's strips shorter for less work; they also overshoot
# the budget less (docs/nesting.md, docs/benchmarks.md).
SEPARATION_PATIENCE = 25


@dataclass
class Budget:
    """Deterministic per-solve evaluation budget plus a wall-clock safety cap for the job.

    Each solve may run until ``deadline``; a solve cut by it (or a round skipped) makes the
    layout depend on the machine's speed, and is reported.
    """

    evals_per_part: int
    deadline: float

    def config(self, n_items: int, options: NestingOptions, seed: int, boost: float = 1.0):
        """The sparrow configuration of one solve of ``n_items`` parts."""
        import spyrrow

        cap = max(self.deadline - time.perf_counter(), 0.05)
        config = spyrrow.StripPackingConfig(
            min_items_separation=separation(options.spacing),
            total_computation_time=None, exploration_time=1, compression_time=1,
            max_evaluations=int(boost * self.evals_per_part * n_items),
            num_workers=1,  # one worker: the same seed and budget give the same layout
            seed=seed, iter_no_imprv_limit=SEPARATION_PATIENCE)
        # The constructor takes whole seconds; the properties take sub-second durations.
        # The evaluations are split between the phases in the same proportion.
        config.exploration_time = timedelta(seconds=0.8 * cap)
        config.compression_time = timedelta(seconds=0.2 * cap)
        return config


def plan_budget(order: list[Part], sheet: Sheet, options: NestingOptions,
                start: float) -> Budget:
    """Size the per-solve budget from the job alone (never from the clock) so runs repeat:
    ``options.evaluations``, or the nominal work shared by the rounds the job is expected
    to take. ``options.time_limit`` only sets the deadline."""
    total = sum(p.area for p in order)
    est_sheets = max(1, math.ceil(total / (0.75 * sheet.usable_area)))
    per_sheet = max(1, math.ceil(len(order) / est_sheets))
    rounds = PLANNED_ROUNDS * est_sheets + ABSORB_BOOST * ABSORB_ROUNDS
    # Four fifths of the nominal time shared by the planned rounds; the rest absorbs their
    # spread.
    seconds = 0.8 * NOMINAL_SECONDS / rounds
    evals = options.evaluations or max(500, min(EVALS_PER_PART,
                                                int(EVALS_PER_SECOND * seconds / per_sheet)))
    # The final shelf comparison costs about half a millisecond per part.
    reserve = max(0.15 * options.time_limit, 5e-4 * len(order))
    return Budget(evals, start + max(options.time_limit - reserve, 0.5 * options.time_limit))
