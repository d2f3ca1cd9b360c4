"""Solving ahead: while a round waits for its slowest solve, the free core solves what the
search will most likely ask for next.

The two solves of a round differ up to 2.7x in time (sparrow checks its evaluation budget
only after each separation), so one core used to wait a fifth of the time. The search is a
deterministic function of its solves' results; what it asks for next, given a guess of the
solves still running (a set fits when it is about as dense as the sets that fitted so far),
is found by replaying it from the start with the results known so far (a replay solves
nothing: every solve is looked up, and the first one not known is the one to solve ahead).
That solve runs in a forked process, stopped as soon as the search asks for something else.

A result solved ahead is used only when the search asks for exactly that solve (the same
parts in the same order, seed, rotation strategy and budget), and a solve's result depends
on nothing else: the layout is the one the search gives without solving ahead, whatever the
guesses and the timing.
"""

from __future__ import annotations

import math
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Callable, Iterable, Iterator, Mapping

import numpy as np

from ..model import Part
from .strip import StripRun, Trial
from .zygote import Zygote

# One solve as the search asks for it: the parts, seed, quarter turns only, budget boost.
Request = tuple[list[Part], int, bool, float]
Key = tuple[tuple[str, ...], int, bool, float]
# What a replay assumes of a solve still running when it is not expected to fit.
OVERFLOW = StripRun(None, math.inf, False)


def key_of(subset: list[Part], seed: int, quarter: bool, boost: float) -> Key:
    """What identifies a solve's result: the parts in their order, seed, strategy, budget."""
    return tuple(p.name for p in subset), int(seed), bool(quarter), float(boost)


class InlineExecutor(Executor):
    """Runs every call in the calling thread, in order (a replay's lookups)."""

    def map(self, fn: Callable, *iterables: Iterable, timeout=None, chunksize=1) -> Iterator:
        return iter([fn(*args) for args in zip(*iterables)])


class _Unknown(Exception):
    """Raised by a replay's lookup at the first solve whose result is not known."""

    def __init__(self, request: Request) -> None:
        super().__init__("solve not known")
        self.request = request


def next_request(replay: Callable[[Callable[..., StripRun]], object],
                 known: Mapping[Key, StripRun]) -> Request | None:
    """The first solve the search asks for whose result ``known`` lacks, found by running
    ``replay`` (the search from its start, given its solve function) with the known results
    looked up; ``None`` when the search ends without one."""
    def lookup(subset, frame, options, budget, seed, quarter=False, boost=1.0, shapes=None):
        run = known.get(key_of(subset, seed, quarter, boost))
        if run is None:
            raise _Unknown((list(subset), seed, quarter, boost))
        return run

    try:
        replay(lookup)
    except _Unknown as unknown:
        return unknown.request
    return None


@dataclass
class AheadPool:
    """Solves in forked processes, ``workers`` at a time; a worker that would wait solves
    ahead instead (``replay``, see :func:`next_request`, finds what).

    Each solve runs in a process forked by ``zygote`` (see :mod:`.zygote`), which has been
    told the job and which its owner ends. Every result is kept (a replay looks up the whole
    history); ``ahead`` counts the solves started ahead and ``wasted`` those stopped or
    never asked for.
    """

    workers: int
    zygote: Zygote
    replay: Callable[[Callable[..., StripRun]], object] | None = None
    usable: float = 1.0  # the sheet's usable area and the strip length a fitting set may
    limit: float = 0.0   # reach: what a guess that a set fits assumes
    done: dict[Key, StripRun] = field(default_factory=dict)
    shares: dict[Key, float] = field(default_factory=dict)  # of the usable area, per solve
    running: dict[Key, int] = field(default_factory=dict)  # → its id in the zygote
    keys: dict[int, Key] = field(default_factory=dict)  # every solve started, by its id
    guessed: set[Key] = field(default_factory=set)  # running or done, not asked for yet
    ahead: int = 0
    wasted: int = 0

    def solve_all(self, requests: list[Request]) -> list[StripRun]:
        """The results of ``requests``, in their order."""
        keys = [key_of(*r) for r in requests]
        asked = set(keys)
        for k in [k for k in self.guessed if k not in asked]:  # wrong guesses
            self.guessed.discard(k)
            self.wasted += 1
            if k in self.running:
                self._stop(k)
        self.guessed -= asked
        queue = {k: r for k, r in zip(keys, requests)
                 if k not in self.done and k not in self.running}
        while any(k not in self.done for k in keys):
            while queue and len(self.running) < self.workers:
                k, request = next(iter(queue.items()))
                del queue[k]
                self._start(k, request)
            if not queue:
                self._solve_ahead()
            self._collect()
        return [self.done[k] for k in keys]

    def _start(self, key: Key, request: Request) -> None:
        self.shares[key] = sum(p.area for p in request[0]) / self.usable
        ident = len(self.keys)
        self.keys[ident] = key
        self.zygote.solve(ident, request)
        self.running[key] = ident

    def guess(self, key: Key) -> StripRun:
        """What a replay assumes of a running solve: that it packs every part when they
        cover less of the sheet than midway between the typical (median) shares of the sets
        that fitted and of those that did not, so far; otherwise that it finds no layout.
        Only speed depends on it: a wrong guess costs the solve started on it."""
        fitted = sorted(self.shares[k] for k, r in self.done.items()
                        if r.trial is not None and r.trial.complete)
        failed = sorted(self.shares[k] for k, r in self.done.items()
                        if r.trial is None or not r.trial.complete)
        if not fitted or not failed:
            return OVERFLOW
        cut = (fitted[len(fitted) // 2] + failed[len(failed) // 2]) / 2
        if self.shares[key] >= cut:
            return OVERFLOW
        n = len(key[0])
        items = [(i, 0.0, False, np.zeros(2)) for i in range(n)]
        return StripRun(Trial(items, self.shares[key] * self.usable, True), self.limit, False)

    def _solve_ahead(self) -> None:
        """Fill the free workers with the solves the search will ask for next if the solves
        still running end as :meth:`guess` says."""
        while self.replay is not None and len(self.running) < self.workers:
            known = {**self.done, **{k: self.guess(k) for k in self.running}}
            request = next_request(self.replay, known)
            if request is None:
                return
            key = key_of(*request)
            self._start(key, request)
            self.guessed.add(key)
            self.ahead += 1

    def _collect(self) -> None:
        """Wait for a solve to end and keep its result (one stopped too late is kept too:
        its result is as good as any)."""
        ident, run = self.zygote.result()
        key = self.keys[ident]
        self.done[key] = run
        if self.running.get(key) == ident:
            del self.running[key]

    def _stop(self, key: Key) -> None:
        self.zygote.stop(self.running.pop(key))
