"""Sheets filled one after the other from the parts left, each built round the largest."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import numpy as np

from ..model import Part
from .bracket import fill_sheet
from .context import Search
from .strip import Trial

# Density asked of the first sheet before any has been packed.
FIRST_DENSITY = 0.84


@dataclass
class Group:
    """The parts of one sheet and their feasible layout (indices into ``parts``)."""

    parts: list[Part]
    trial: Trial


def pool_order(parts: Iterable[Part], seed: int) -> list[Part]:
    """Parts in a seeded random order: every sheet then draws a representative mix of sizes,
    which packs denser than largest-first when each sheet is solved on its own."""
    order = sorted(parts, key=lambda p: p.name)
    rng = np.random.default_rng(seed)
    return [order[i] for i in rng.permutation(len(order))]


def anchored(pool: list[Part]) -> list[Part]:
    """The pool with its largest part moved to the front, the others in their order.

    Every sheet is then built round the largest part left while small parts remain to fill
    its gaps; top-ups skip parts too large for the room, so without an anchor the largest
    parts drift to the last sheets, which then pack poorly.
    """
    big = max(range(len(pool)), key=lambda i: (pool[i].area, pool[i].name))
    return [pool[big]] + pool[:big] + pool[big + 1:]


def fill_pool(pool: list[Part], search: Search, first: int, count: bool = False) -> list[Group]:
    """Sheets filled one after the other from ``pool`` (``first`` numbers the first one, for
    its seed); with ``count`` their parts are counted as placed (:meth:`Search.placed`)."""
    groups: list[Group] = []
    density = FIRST_DENSITY
    while pool:
        pool = anchored(pool)
        index = first + len(groups)
        search.placed(0, f"filling S{index + 1:02d}")
        fill = fill_sheet(pool, search, density, search.options.seed + 1000 * index,
                          f"S{index + 1:02d}")
        chosen = [i for i, *_ in fill.trial.items]
        groups.append(Group([pool[i] for i in chosen], reindex(fill.trial, chosen)))
        if count:
            search.placed(len(chosen), f"S{index + 1:02d} filled")
        if len(chosen) < len(pool) and fill.reached > 0:
            density = min(max(fill.reached, 0.3), 0.95)  # the next sheet's first guess
        taken = set(chosen)
        pool = [p for i, p in enumerate(pool) if i not in taken]
    return groups


def reindex(trial: Trial, chosen: list[int]) -> Trial:
    """The trial with item indices renumbered to positions in ``chosen``."""
    where = {i: k for k, i in enumerate(chosen)}
    return Trial([(where[i], r, f, o) for i, r, f, o in trial.items], trial.area, True)


def restricted(group: Group, names: set[str]) -> Group:
    """The sheet with only the parts named, each where it was."""
    keep = [k for k, p in enumerate(group.parts) if p.name in names]
    kept = set(keep)
    items = [it for it in group.trial.items if it[0] in kept]
    trial = Trial(items, sum(group.parts[i].area for i, *_ in items), True)
    return Group([group.parts[k] for k in keep], reindex(trial, keep))
