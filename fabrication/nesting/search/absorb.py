"""Emptying the last sheet: its parts moved into the free room of the others.

Each receiving sheet is re-solved with its new parts. A part whose move has failed is
swapped instead: a sheet with room takes it and gives back small parts worth most of its
area, which later rounds move more easily (an ejection chain). When the parts go to fewer
sheets than solves can run side by side, a second plan offers them to other sheets in the
same round; the first plan wins where both succeed. Parts that find no place end on a last
sheet again.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..model import Part
from .budget import ABSORB_BOOST, ABSORB_ROUNDS
from .context import PARALLEL, Search
from .sheets import FIRST_DENSITY, Group, fill_pool, restricted

# A swap gives back small parts worth at least this share of the part it takes.
SWAP_SHARE = 0.6


@dataclass
class Move:
    """One absorb solve: sheet ``sheet`` takes ``add`` and, in a swap, gives up ``give``."""

    sheet: int
    add: list[Part]
    give: list[Part]


@dataclass
class _Absorb:
    """The state of the absorb rounds: parts still to place, sheets that failed, parts whose
    plain move failed (they are swapped)."""

    pending: list[Part]
    failures: dict[int, int] = field(default_factory=dict)
    missed: set[str] = field(default_factory=set)

    def barred(self) -> set[int]:
        """Sheets that failed twice: they are not offered parts again."""
        return {j for j, n in self.failures.items() if n >= 2}


def absorb_last(groups: list[Group], search: Search) -> None:
    """Move the last sheet's parts into the other sheets (``groups`` is updated); drops the
    last sheet when it empties, and never leaves more sheets than before."""
    if len(groups) < 2:
        return
    last = groups.pop()
    before = list(groups)  # groups are replaced, never changed in place: a shallow copy
    state = _Absorb(list(last.parts))
    for attempt in range(ABSORB_ROUNDS):
        if not state.pending or search.out_of_time(f"absorb rounds {attempt + 1}+ skipped"):
            break
        search.placed(0, f"emptying the last sheet, round {attempt + 1}")
        if not _absorb_round(groups, state, search, attempt):
            break
    names = {p.name for p in state.pending}
    if names <= {p.name for p in last.parts}:  # what is left still has its old places
        if state.pending:
            groups.append(restricted(last, names))
        return
    # Swapped-out parts are left: lay them out anew, unless that costs more than the one
    # sheet it replaces (the time may be up), in which case the swaps are undone.
    more = fill_pool(state.pending, search, len(groups))
    if len(more) > 1:
        groups[:] = before + [last]
    else:
        groups += more


def _absorb_round(groups: list[Group], state: _Absorb, search: Search, attempt: int) -> bool:
    """One round of moves solved side by side; ``False`` when no move can be planned."""
    usable = search.frame.usable_area
    barred = state.barred()
    plans = [plan_moves(groups, state.pending, barred, state.missed, usable)]
    if plans[0] and len(plans[0]) < PARALLEL:
        plans.append(plan_moves(groups, state.pending, barred | {m.sheet for m in plans[0]},
                                state.missed, usable))
    moves = [m for plan in plans for m in plan]
    if not moves:
        return False
    options = search.options
    seeds = [options.seed + 7919 * (attempt + 1) + m.sheet for m in moves]
    # Quarter turns first; a retry mixes in any-angle solves, so it is a different solve.
    quarter = [options.rotations == "free" and (attempt % 2 == 0 or k % 2 == 0)
               for k in range(len(moves))]
    subsets = [kept(groups[m.sheet].parts, m.give) + m.add for m in moves]
    labels = [f"absorb round {attempt + 1} into S{m.sheet + 1:02d}" for m in moves]
    runs = search.run(subsets, seeds, quarter, labels, ABSORB_BOOST)
    moved: set[str] = set()
    given: list[Part] = []
    for m, subset, run in zip(moves, subsets, runs):
        names = {p.name for p in m.add}
        if run.trial is not None and run.trial.complete and not names & moved:
            groups[m.sheet] = Group(subset, run.trial)
            moved |= names
            given += m.give
        elif run.trial is None or not run.trial.complete:
            state.failures[m.sheet] = state.failures.get(m.sheet, 0) + 1
            state.missed |= names
    state.pending = [p for p in state.pending if p.name not in moved] + given
    return True


def plan_moves(groups: list[Group], pending: list[Part], barred: set[int],
               missed: set[str], usable: float) -> list[Move]:
    """Assign the pending parts (largest first) to the sheets with the most free room,
    counting as free what separates a sheet from the best density reached (at least the
    density asked of a first sheet); ``[]`` when the room cannot hold them all (moving only
    some would not save the sheet). A part in ``missed`` goes to a sheet of its own as a
    swap, when that sheet has small parts to give; parts left over once every sheet holds a
    swap wait for a later round.
    """
    reach = max(max(g.trial.area for g in groups) * 1.02, FIRST_DENSITY * usable)
    free = {j: reach - g.trial.area for j, g in enumerate(groups) if j not in barred}
    if sum(max(f, 0.0) for f in free.values()) < sum(p.area for p in pending):
        return []
    moves: dict[int, Move] = {}
    for part in sorted(pending, key=lambda p: (-p.area, p.name)):
        open_ = [j for j in free if j not in moves or not moves[j].give]
        if not open_:
            break
        j = max(open_, key=lambda k: (free[k], -k))
        give = ejecta(groups[j].parts, part) if part.name in missed and j not in moves else []
        moves.setdefault(j, Move(j, [], give)).add.append(part)
        free[j] -= part.area - sum(p.area for p in give)
    return [moves[j] for j in sorted(moves)]


def ejecta(parts: list[Part], incoming: Part) -> list[Part]:
    """The smallest parts of a sheet, each at most half the incoming part, worth between
    ``SWAP_SHARE`` of its area and all of it (so the parts left never grow); ``[]`` when
    the sheet has not enough of them."""
    small = sorted((p for p in parts if p.area <= incoming.area / 2),
                   key=lambda p: (p.area, p.name))
    give, area = [], 0.0
    for p in small:
        if area + p.area > incoming.area:
            break
        give.append(p)
        area += p.area
        if area >= SWAP_SHARE * incoming.area:
            return give
    return []


def kept(parts: list[Part], give: list[Part]) -> list[Part]:
    """``parts`` without those in ``give``, in their order."""
    out = {p.name for p in give}
    return [p for p in parts if p.name not in out]
