"""What every route to an S-CMC takes besides its own surface: :class:`Options`."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

from ..odcp import ODCPOptions
from ..validation import check_scale


class Sheet(StrEnum):
    """Which of the two S-CMC sheets over one Gauss map is built (Sec. 4): M+ or M−."""

    PLUS = "plus"
    MINUS = "minus"


class Units(StrEnum):
    """Length unit of the written mesh."""

    M = "m"
    MM = "mm"


@dataclass(frozen=True)
class Options:
    """Options shared by the routes.

    ``scale`` maps H = 1 to real units (the mean curvature becomes 1/scale); ``t`` is the ODCP
    constant (None: the value matching the smooth surface, or solved for where the route
    closes on it); ``odcp`` the Newton solver's options. The mesh route places its S-CMC on
    the input, in the input's units, and ignores ``scale`` and ``sheet`` (always M+).
    """

    scale: float = 1.0
    units: Units = Units.M
    sheet: Sheet = Sheet.PLUS
    t: float | None = None
    odcp: ODCPOptions = field(default_factory=ODCPOptions)

    def __post_init__(self) -> None:
        object.__setattr__(self, "sheet", Sheet(self.sheet))
        object.__setattr__(self, "units", Units(self.units))
        check_scale(self.scale)
