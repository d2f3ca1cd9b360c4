"""The solver's strip: a stock sheet seen as a strip of fixed height cut at a fixed length."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..baseline import FlatBox
from ..model import NestingOptions, Placement, Sheet


@dataclass
class Frame:
    """The solver's strip: ``height`` across, parts must end before ``limit`` along it.

    The strip is the usable sheet widened by the spacing on every side, because sparrow keeps
    its separation from the strip walls too, while parts may touch the trimmed border.
    ``swap`` turns the layout a quarter turn onto the sheet, so that the strip runs along the
    sheet's long side (its ragged end, where area is lost, is then the short one).
    """

    height: float
    limit: float
    margin: float
    swap: bool
    sheet: Sheet
    boxes: dict[str, FlatBox] | None = None  # the parts' shelf boxes, computed once

    @property
    def along(self) -> float:
        return self.limit - self.margin

    @property
    def across(self) -> float:
        return self.height - 2 * self.margin

    @classmethod
    def of(cls, sheet: Sheet, options: NestingOptions) -> "Frame":
        swap = sheet.usable_height > sheet.usable_length and options.rotations != "none"
        across, along = sorted((sheet.usable_length, sheet.usable_height)) if swap else \
            (sheet.usable_height, sheet.usable_length)
        s = options.spacing
        return cls(height=across + 2 * s, limit=along + s, margin=s, swap=swap, sheet=sheet)

    @property
    def usable_area(self) -> float:
        return self.sheet.usable_area

    def to_sheet(self, name: str, sheet_index: int, rotation: float, reflected: bool,
                 offset: np.ndarray) -> Placement:
        """Turn a frame placement (offset of the outline's own origin) into a sheet one."""
        q = offset - self.margin
        if self.swap:
            q = np.array([-q[1] + self.sheet.usable_length, q[0]])
            rotation += 90.0
        q = q + self.sheet.trim
        return Placement(name, sheet_index, float(rotation % 360.0), bool(reflected),
                         float(q[0]), float(q[1]))
