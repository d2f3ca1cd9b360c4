"""The stages of one job: each run under its progress line, its wall time recorded by key.

Every route to an S-CMC (:mod:`scmc.routes`), the film's inflation and the fabrication
export time their stages through one :class:`Stages`; the times end up in the outputs'
``timings_s`` and nowhere decide a result.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, TypeVar

from .progress import Progress

T = TypeVar("T")


@dataclass(frozen=True)
class Stage:
    """One finished stage: its key in ``timings``, its progress label and its wall time."""

    key: str
    label: str
    seconds: float


class Stages:
    """Runs stages under a :class:`~scmc.progress.Progress` (silent by default) and records
    them; :attr:`timings` maps each key to its seconds, in the order the stages ran."""

    def __init__(self, progress: Progress | None = None, total: int = 0) -> None:
        self.progress = progress or Progress(total, enabled=False)
        self.records: list[Stage] = []
        self.timings: dict[str, float] = {}

    @contextmanager
    def stage(self, key: str | None, label: str) -> Iterator[None]:
        """Time the block under ``label``; ``key`` None: a progress line, no record."""
        clock = time.perf_counter()
        with self.progress.stage(label):
            yield
        if key is not None:
            self.add(key, label, time.perf_counter() - clock)

    @contextmanager
    def total(self, key: str = "total_s") -> Iterator[None]:
        """Time the whole job (no progress line of its own), recorded last under ``key``."""
        clock = time.perf_counter()
        yield
        self.add(key, "total", time.perf_counter() - clock)

    def run(self, key: str | None, label: str, fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
        """``fn(*args, **kwargs)`` as one stage; returns its result."""
        with self.stage(key, label):
            return fn(*args, **kwargs)

    def add(self, key: str, label: str, seconds: float) -> None:
        """Record a stage timed elsewhere (a sub-job with its own recorder)."""
        self.records.append(Stage(key, label, seconds))
        self.timings[key] = seconds
