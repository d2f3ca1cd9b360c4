"""The whole search: sheets filled in turn, then the last one emptied into the others."""

from __future__ import annotations

from ..model import Part, SheetLayout
from .absorb import absorb_last
from .context import Search
from .sheets import Group, fill_pool


def fill_sheets(order: list[Part], search: Search) -> list[Group]:
    """Fill sheets in turn until every part is placed, then try to empty the last sheet into
    the others."""
    groups = fill_pool(order, search, 0, count=True)
    absorb_last(groups, search)
    return groups


def sheet_layouts(groups: list[Group], search: Search) -> list[SheetLayout]:
    """The groups as sheet layouts, placements in sheet coordinates."""
    frame = search.frame
    layouts = []
    for index, g in enumerate(groups):
        placements = [frame.to_sheet(g.parts[i].name, index, rot, refl, off)
                      for i, rot, refl, off in g.trial.items]
        layouts.append(SheetLayout(index, placements, g.trial.area,
                                   g.trial.area / frame.usable_area))
    return layouts
