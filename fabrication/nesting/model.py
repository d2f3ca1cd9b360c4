"""Data types of the nesting stage: parts, stock sheets, options, placements and results.

Lengths are millimetres throughout. A placement maps a part's outline, as given, onto its
sheet by ``q = R(rotation) · M · p + (x, y)``, where ``M`` is the mirror ``(x, y) → (x, −y)``
when ``mirrored`` and the identity otherwise; sheet coordinates have their origin at the
lower-left corner of the untrimmed sheet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np

from scmc.errors import SCMCError

from ..geometry import signed_area
from .limits import DEFAULT_TIME_LIMIT, MAX_EVALUATIONS, MAX_SEED, MAX_TIME_LIMIT

Rotations = Literal["free", "90", "none"]
ROTATIONS: tuple[str, ...] = ("free", "90", "none")


@dataclass(frozen=True)
class Part:
    """One panel outline: a simple polygon, counter-clockwise, without a repeated end point."""

    name: str
    outline: np.ndarray

    @cached_property  # the search sums areas of candidate sets thousands of times
    def area(self) -> float:
        """Signed polygon area in mm² (positive: counter-clockwise)."""
        return float(signed_area(self.outline))


@dataclass(frozen=True)
class Sheet:
    """A stock sheet ``length × height`` with a trimmed (unusable) border of width ``trim``."""

    length: float
    height: float
    trim: float = 20.0

    @property
    def usable_length(self) -> float:
        return self.length - 2.0 * self.trim

    @property
    def usable_height(self) -> float:
        return self.height - 2.0 * self.trim

    @property
    def usable_area(self) -> float:
        return self.usable_length * self.usable_height

    def check(self) -> None:
        """Reject sizes and trims that leave no usable area (one-line :class:`SCMCError`)."""
        if not (math.isfinite(self.length) and math.isfinite(self.height)) or \
                self.length <= 0 or self.height <= 0:
            raise SCMCError(f"sheet size must be positive, got {self.length:g}x{self.height:g} mm")
        if not math.isfinite(self.trim) or self.trim < 0:
            raise SCMCError(f"trim must be a non-negative length, got {self.trim:g} mm")
        if self.usable_length <= 0 or self.usable_height <= 0:
            raise SCMCError(f"trim {self.trim:g} mm leaves no usable area on a "
                            f"{self.length:g}x{self.height:g} mm sheet")


def _short(number: int) -> str:
    """An integer for a message: in full, or its size when it is huge."""
    text = str(number) if abs(number) < 10**30 else f"a {len(str(abs(number)))}-digit number"
    return text


@dataclass(frozen=True)
class NestingOptions:
    """How to nest.

    ``spacing``: minimum gap between parts (mm); parts may touch the trimmed border.
    ``rotations``: ``"free"`` (any angle), ``"90"`` (quarter turns) or ``"none"``.
    ``allow_mirror``: let the solver flip parts; off by default because coated glass has a side.
    ``time_limit``: wall-clock safety cap (s) for :func:`nest_panels` (reading and writing
    files come on top); a default job ends far before it, one that reaches it is marked
    non-reproducible. ``seed``: solver seed.
    ``evaluations``: solver evaluations per part and solve, the budget that fixes the
    layout; ``None`` sizes it from the job alone (never from the clock).
    """

    spacing: float = 10.0
    rotations: Rotations = "free"
    allow_mirror: bool = False
    time_limit: float = DEFAULT_TIME_LIMIT
    seed: int = 0
    evaluations: int | None = None

    def check(self, sheet: Sheet) -> None:
        """Reject options that cannot be honoured on ``sheet``."""
        if not math.isfinite(self.spacing) or self.spacing < 0:
            raise SCMCError(f"spacing must be a non-negative length, got {self.spacing:g} mm")
        if self.spacing >= min(sheet.usable_length, sheet.usable_height):
            raise SCMCError(f"spacing {self.spacing:g} mm leaves no room on the "
                            f"{sheet.usable_length:g}x{sheet.usable_height:g} mm usable sheet")
        if self.rotations not in ROTATIONS:
            raise SCMCError(f"rotations must be one of {', '.join(ROTATIONS)}, "
                            f"got {self.rotations!r}")
        if not 0 < self.time_limit <= MAX_TIME_LIMIT:
            raise SCMCError(f"time limit must be a number of seconds in (0, "
                            f"{MAX_TIME_LIMIT:g}], got {self.time_limit:g}")
        if not 0 <= self.seed <= MAX_SEED:
            raise SCMCError(f"seed must be a whole number from 0 to {MAX_SEED}, "
                            f"got {_short(self.seed)}")
        if self.evaluations is not None and not 0 < self.evaluations <= MAX_EVALUATIONS:
            raise SCMCError(f"evaluations must be a whole number from 1 to "
                            f"{MAX_EVALUATIONS}, got {_short(self.evaluations)}")


@dataclass(frozen=True)
class Placement:
    """Where one part lies: sheet index (0-based), rotation (degrees, CCW), mirror, offset."""

    part: str
    sheet: int
    rotation: float
    mirrored: bool
    x: float
    y: float

    @property
    def matrix(self) -> np.ndarray:
        """The 2×2 linear part ``R · M`` of the placement."""
        c, s = math.cos(math.radians(self.rotation)), math.sin(math.radians(self.rotation))
        rot = np.array([[c, -s], [s, c]])
        return rot @ np.diag([1.0, -1.0]) if self.mirrored else rot

    def apply(self, outline: np.ndarray) -> np.ndarray:
        """The outline moved onto the sheet (vertex order kept, so a mirror turns it CW)."""
        return outline @ self.matrix.T + np.array([self.x, self.y])


@dataclass
class SheetLayout:
    """The parts on one sheet and the fraction of its usable area they cover."""

    index: int
    placements: list[Placement]
    part_area: float
    utilisation: float


@dataclass
class NestingResult:
    """A complete layout plus the figures a report needs (nothing is printed)."""

    sheet: Sheet
    options: NestingOptions
    parts: dict[str, Part]
    sheets: list[SheetLayout]
    lower_bound: int
    elapsed: float
    method: str
    solves: int = 0
    evaluations: int = 0  # solver evaluations given to the solves (sparrow)
    diagnostics: list[str] = field(default_factory=list)
    cut: list[str] = field(default_factory=list)  # solves the time limit cut or skipped

    @property
    def reproducible(self) -> bool:
        """Whether the layout depends only on the inputs and options (no solve was cut)."""
        return not self.cut

    @property
    def n_sheets(self) -> int:
        return len(self.sheets)

    @property
    def placements(self) -> list[Placement]:
        return [p for s in self.sheets for p in s.placements]

    @property
    def total_area(self) -> float:
        return sum(p.area for p in self.parts.values())

    @property
    def utilisation(self) -> float:
        """Total part area over the usable area of the sheets used."""
        return self.total_area / (self.n_sheets * self.sheet.usable_area) if self.sheets else 0.0

    def placed_outline(self, placement: Placement) -> np.ndarray:
        return placement.apply(self.parts[placement.part].outline)

    def summary(self) -> str:
        """One line: sheets used, utilisation, area lower bound, time."""
        per = " ".join(f"{s.utilisation:.0%}" for s in self.sheets)
        work = f"{self.evaluations / 1e6:.1f} M evaluations, " if self.evaluations else ""
        cut = "" if self.reproducible else f"; NOT reproducible ({len(self.cut)} solve(s) cut)"
        return (f"{len(self.parts)} panels on {self.n_sheets} sheet(s) of "
                f"{self.sheet.length:g}x{self.sheet.height:g} mm; utilisation "
                f"{self.utilisation:.1%} ({per}); area lower bound {self.lower_bound} sheet(s); "
                f"{self.method}, {work}{self.elapsed:.1f} s{cut}")
