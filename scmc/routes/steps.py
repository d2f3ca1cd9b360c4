"""The net's step ε on the mesh route: from a number of cells, an edge length or ε itself,
refused before anything is traced when the net would be too large."""

from __future__ import annotations

import numpy as np

from ..errors import SCMCError
from ..net import MAX_NET_CELLS
from ..net.trisurface import TriSurface


def check_step_choice(cells: int | None, edge_length: float | None, step: float | None) -> None:
    if sum(x is not None for x in (cells, edge_length, step)) != 1:
        raise SCMCError("give exactly one of cells, edge length or step")


def choose_step(surf: TriSurface, area_w: float, cells: int | None = None,
                edge_length: float | None = None, step: float | None = None) -> float:
    """ε from exactly one of: the step in w (t² = 1 + ε²), a number of cells (ε² = chart
    area / N) or an edge length L in the input's units (N = surface area / L²)."""
    check_step_choice(cells, edge_length, step)
    if step is not None:
        if not (np.isfinite(step) and step > 0):
            raise SCMCError(f"step must be a positive number, got {step}")
        return float(step)
    if cells is not None:
        if cells < 1:
            raise SCMCError(f"cells must be positive, got {cells}")
        return float(np.sqrt(area_w / cells))
    if not (np.isfinite(edge_length) and edge_length > 0):
        raise SCMCError(f"edge length must be a positive number, got {edge_length}")
    n = float(np.sum(surf.face_areas)) / edge_length ** 2
    return float(np.sqrt(area_w / max(n, 1e-300)))


def net_step(surf: TriSurface, area_w: float, cells: int | None, edge_length: float | None,
             step: float | None, max_cells: int = MAX_NET_CELLS) -> float:
    """:func:`choose_step`, refused before anything is traced when the net would have more than
    ``max_cells`` cells (the chart's area over ε²)."""
    eps = choose_step(surf, area_w, cells, edge_length, step)
    n = area_w / eps ** 2
    if not n <= max_cells:
        raise SCMCError(f"the net would have about {n:.3g} cells (at most {max_cells}; "
                        "--max-cells raises the limit)")
    return eps
