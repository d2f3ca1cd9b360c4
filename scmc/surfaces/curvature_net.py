"""A sampled curvature-line net of a smooth CMC surface: the input of the S-CMC pipeline."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from ..mesh import QuadMesh


@dataclass
class CurvatureNet:
    """Square cells of step ε in conformal curvature-line coordinates on a CMC with H = 1.

    ``points`` and ``normals`` are the smooth surface and its Gauss map at the net vertices
    (normals on the convex side, faces oriented CCW around them); ``hopf`` is the Hopf
    constant q = e^{2ω}|κ1 − κ2|/2 that fixes t² = 1 + q ε² (``docs/method.md``,
    "The unduloid input net").
    """

    mesh: QuadMesh
    points: np.ndarray
    normals: np.ndarray
    step: float
    hopf: float
    params: dict[str, Any] = field(default_factory=dict)
    # (distance, closest point) of points to the smooth surface at H = 1, when known
    closest: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None
    # Where M− should lie: the point reflection of the parallel CMC f − n (Prop. 3), moved
    # onto the surface when that is a translate of it (for an unduloid: half a period).
    minus_points: np.ndarray | None = None

    @property
    def t(self) -> float:
        """The ODCP constant t = sqrt(1 + q ε²) matching this net (verified on unduloids)."""
        return float(np.sqrt(1.0 + self.hopf * self.step ** 2))
