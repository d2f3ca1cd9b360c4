"""One sheet: a bracket search on density over candidate part sets.

A candidate is the largest set known to fit topped up, in pool order, with the parts that
keep its area under a target density (parts too large for the room are skipped, so small
ones fill the gaps; the skipped ones lead the next sheet). Densities that fit bound the
target from below, those that overflow from above; the bracket narrows each round until it
is thinner than about one small part or yields no set not yet solved. Up to two candidates
are solved side by side per round. With free rotation the first round pits quarter turns
against any angle and the denser strategy runs the later rounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..model import NestingOptions, Part
from .context import Search
from .strip import StripRun, Trial, shelf_trial

# Rounds of solves per sheet (grow / shrink the candidate set).
ROUNDS = 4
# Step of the target density between the candidates of a round (fraction of the sheet), and
# the bracket width at which a sheet stops (at least the smallest part left).
TARGET_STEP = 0.04
BRACKET_TOL = 0.01
# No candidate asks for more than this density (a set as large as the sheet cannot fit).
MAX_TARGET = 0.98


@dataclass
class Bracket:
    """Candidate densities known to fit (``lo``, reached by ``base``) and to overflow
    (``hi``); ``at_lo``, ``at_hi`` are the same scaled to the full sheet length."""

    lo: float = 0.0
    hi: float = math.inf
    at_lo: float = 0.0
    at_hi: float = math.inf
    base: list[int] = field(default_factory=list)  # indices into the pool

    def fitted(self, share: float, candidate: list[int], at_length: float) -> None:
        if share > self.lo:
            self.lo, self.base, self.at_lo = share, candidate, at_length

    def overflowed(self, share: float, at_length: float) -> None:
        if share < self.hi:
            self.hi, self.at_hi = share, at_length

    def next_targets(self, tol: float) -> list[float]:
        return next_targets(self.lo, self.hi, tol, self.at_lo, self.at_hi)


@dataclass
class SheetFill:
    """The best layout of one sheet (indices into the pool) and the density that solves
    reached (0 when none did: the shelf layout then fills the sheet)."""

    trial: Trial
    reached: float


@dataclass
class _SheetSearch:
    """The state of one sheet's search across its rounds."""

    pool: list[Part]
    quarter: list[bool]  # rotation strategy of each candidate of the next round
    bracket: Bracket = field(default_factory=Bracket)
    best: Trial | None = None
    solves: int = 0
    solved: set[frozenset[int]] = field(default_factory=set)  # candidate sets already solved

    def fresh(self, candidates: list[list[int]]) -> list[list[int]]:
        """The candidates not solved yet (a narrow bracket can give one set twice)."""
        out = []
        for c in candidates:
            if (key := frozenset(c)) not in self.solved:
                self.solved.add(key)
                out.append(c)
        return out

    def record(self, candidates: list[list[int]], runs: list[StripRun], search: Search
               ) -> dict[bool, float]:
        """Narrow the bracket by the outcomes; returns, per rotation strategy, the density
        over the strip length it used."""
        frame = search.frame
        usable = frame.usable_area
        packing: dict[bool, float] = {}
        for c, q, run in zip(candidates, self.quarter, runs):
            share = sum(self.pool[i].area for i in c) / usable
            if run.trial is None:
                self.bracket.overflowed(share, share)
                continue
            trial = Trial([(c[i], *rest) for i, *rest in run.trial.items], run.trial.area,
                          run.trial.complete)
            if self.best is None or trial.area > self.best.area:
                self.best = trial
            # The candidate's density scaled to the full sheet length: where to look next.
            at_length = share * frame.along / max(run.end - frame.margin, 1e-9)
            packing[q] = max(packing.get(q, 0.0), at_length)
            if trial.complete:
                self.bracket.fitted(share, c, at_length)
            else:
                self.bracket.overflowed(share, at_length)
        return packing


def fill_sheet(pool: list[Part], search: Search, density: float, seed: int,
               name: str = "sheet") -> SheetFill:
    """Best sheet layout over a few rounds of parallel solves of candidate part sets, from a
    first target ``density``; the shelf layout competes and guarantees progress. ``name``
    labels its solves in reports."""
    usable = search.frame.usable_area
    total = sum(p.area for p in pool)
    tol = max(BRACKET_TOL, min(p.area for p in pool) / usable)
    state = _SheetSearch(pool, first_strategies(search.options))
    targets = [density, density + TARGET_STEP]
    shelf = shelf_trial(pool, search.frame, search.options)
    for round_ in range(1, ROUNDS + 1):
        if search.out_of_time(f"{name} rounds {round_}+ skipped"):
            break  # the shelf layout below fills the sheet
        if total <= targets[0] * usable:
            cands = [list(range(len(pool)))]  # everything left may fit on this sheet
        else:
            cands = [top_up(pool, state.bracket.base, t * usable) for t in targets]
        cands = state.fresh(cands)
        if not cands:
            break
        seeds = [seed + state.solves + j for j in range(len(cands))]
        runs = search.run([[pool[i] for i in c] for c in cands], seeds, state.quarter,
                          [f"{name} round {round_}"] * len(cands))
        state.solves += len(cands)
        packing = state.record(cands, runs, search)
        if state.best is not None and len(state.best.items) == len(pool):
            break
        targets = state.bracket.next_targets(tol)
        if not targets:
            break
        # Later rounds use the strategy that packed densest over the length it used (not the
        # one that kept most area: the two first candidates differ in size).
        if packing:
            state.quarter = [max(packing, key=lambda q: (packing[q], q))] * 2
    best = state.best
    reached = best.area / usable if best is not None else 0.0
    # Near-rectangular parts of equal size can fill rows tighter than a short solve manages.
    if best is None or shelf.area > best.area:
        best = shelf
    return SheetFill(best, reached)


def first_strategies(options: NestingOptions) -> list[bool]:
    """Whether each of the first round's two solves uses quarter turns only: with free
    rotation one tries quarter turns and one any angle (the denser strategy then runs the
    later rounds); panels cut from a quad net are nearly rectangular and usually pack denser
    edge to edge than at sampled angles."""
    return [options.rotations == "free", False]


def top_up(pool: list[Part], base: list[int], room: float) -> list[int]:
    """``base`` plus, in pool order, every part that keeps the total area within ``room``."""
    chosen = list(base)
    taken = set(base)
    area = sum(pool[i].area for i in base)
    for i, part in enumerate(pool):
        if i not in taken and area + part.area <= room:
            chosen.append(i)
            area += part.area
    return chosen or [0]


def next_targets(lo: float, hi: float, tol: float, at_lo: float, at_hi: float
                 ) -> list[float]:
    """Target densities for the next round inside the bracket ``(lo, hi)``; ``[]`` once it is
    thinner than ``tol``. ``at_lo`` and ``at_hi`` are the bracket ends' densities scaled by
    the length their strips used to the sheet length: the free length a fitting set left
    says how far to reach, the overflow of one that did not how far to fall back."""
    step = TARGET_STEP
    if hi == math.inf:  # everything fitted: reach into the free length
        first = min(max(lo + step / 2, at_lo), MAX_TARGET)
        return sorted({first, min(first + step / 2, MAX_TARGET)})
    if lo == 0.0:  # everything overflowed: fall back by the overflow
        first = max(min(hi - step / 2, at_hi), step)
        return [max(first - step / 2, step / 2), first]
    if hi - lo < tol:
        return []
    third = (hi - lo) / 3.0
    return [lo + third, lo + 2 * third]
