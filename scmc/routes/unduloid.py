"""The unduloid route: an S-CMC patch of a Delaunay unduloid from its exact curvature-line net
(:func:`scmc.surfaces.unduloid_patch`), rebuilt by :func:`scmc.reconstruct.solve_net`."""

from __future__ import annotations

import os
from dataclasses import dataclass
from enum import StrEnum

from ..progress import Progress
from ..reconstruct import solve_net
from ..solution import Solution
from ..stages import Stages
from ..surfaces import unduloid_patch
from .options import Options

STAGES = 3                  # ODCP, layout, M±


class Centre(StrEnum):
    """Where the patch is centred along the axis (or give the parameter u as a number)."""

    BULGE = "bulge"
    NECK = "neck"


@dataclass(frozen=True)
class UnduloidSpec:
    """A patch of ``cells`` = (M, N) square cells of step ``step`` in the isothermic parameter
    on the unduloid of neck radius ``neck`` (0 < neck < 0.5 at H = 1), centred on ``centre``."""

    neck: float
    cells: tuple[int, int]
    step: float
    centre: Centre | float = Centre.BULGE

    def __post_init__(self) -> None:
        object.__setattr__(self, "cells", tuple(self.cells))
        if isinstance(self.centre, str):
            object.__setattr__(self, "centre", Centre(self.centre))


def generate(spec: UnduloidSpec, options: Options = Options(),
             progress: Progress | None = None) -> Solution:
    """The S-CMC of the patch. ``options.t`` defaults to sqrt(1 + q ε²), the value matching the
    smooth unduloid; any other t ≥ 1 below the feasibility limit gives another member of the
    one-parameter family."""
    stages = Stages(progress)
    with stages.total():
        net = unduloid_patch(spec.neck, spec.cells, spec.step,
                             spec.centre.value if isinstance(spec.centre, Centre) else spec.centre)
        sol = solve_net(net, scale=options.scale, units=options.units.value,
                        branch=options.sheet.value, t=options.t, options=options.odcp, stages=stages)
    sol.spec = spec
    sol.record_meta()
    return sol


def write_preview(sol: Solution, path: str | os.PathLike) -> None:
    from ..preview import write_preview as write

    write(sol, path)
