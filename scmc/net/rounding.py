"""How far an isothermic chart's rounding moves its cones and curvature-line sides.

A net's umbilics must be grid nodes and its curvature-line sides grid lines, so the chart is
rounded (:func:`scmc.net.cones.cone_chart`): each cone and side is moved to a whole number of
steps from the first, and the chart bends around it. The bend is a real error of the S-CMC,
not of the numerics: two umbilics half a cell apart across the curvature lines are a whole
number of cells apart on every S-CMC of that step. These functions measure the moves and find
the step that makes them small.
"""

from __future__ import annotations

import numpy as np


def grid_separations(w: np.ndarray, sol: list, sides: list, cones: list[int], eps: float
                     ) -> list[np.ndarray]:
    """Per axis of the unrounded chart, its cones and that axis' curvature-line sides from the
    first of them, in steps: the numbers rounding makes whole, each by moving its cone or side
    and bending the chart around it."""
    out = []
    for a in (0, 1):
        vals = [w[c, a] for c in cones] + [sol[a][1][k] for k, (ax, _) in enumerate(sides) if ax == a]
        out.append((np.asarray(vals[1:], float) - vals[0]) / eps if vals else np.zeros(0))
    return out


def rounding_offset(separations: list[np.ndarray], factor: float = 1.0) -> float:
    """The largest move, in cells, that rounding makes on a net whose step is ``factor`` times
    the one the ``separations`` are in."""
    q = np.concatenate([np.zeros(1)] + [np.asarray(s, float) / factor for s in separations])
    return float(np.abs(q - np.round(q)).max())


def commensurate_factor(separations: list[np.ndarray], limit: float, lowest: float = 0.5,
                        samples: int = 501) -> float | None:
    """The largest step factor in [``lowest``, 1] whose rounding moves nothing by more than
    ``limit`` of a cell, on a grid of ``samples`` factors; None if there is none."""
    for f in np.linspace(1.0, lowest, samples):
        if rounding_offset(separations, f) <= limit:
            return float(f)
    return None
