"""The S-CMC mesh as exchanged between the core and the fabrication stage (the model only).

Its JSON form is :mod:`scmc.codec`; the format is described in ``docs/scmc-mesh.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from .mesh import FaceEdgeCounts, QuadMesh

UNITS = ("m", "mm")
METRES_PER_UNIT = {"m": 1.0, "mm": 0.001}


@dataclass(frozen=True)
class SCMCMesh(FaceEdgeCounts):
    """An S-CMC mesh as exchanged between the core and the fabrication stage.

    Arrays: ``vertices`` (V, 3), ``faces`` (F, 4) int, ``edges`` (E, 2) int,
    ``family`` (E,) in {1, 2}, ``gauss`` (V, 3), ``sphere_radius`` (V,),
    ``curvature_sign`` (V,) in {+1, -1}. The arrays are not to be modified in place:
    :attr:`combinatorics` is derived from them once and cached.
    """

    vertices: np.ndarray
    faces: np.ndarray
    edges: np.ndarray
    family: np.ndarray
    gauss: np.ndarray
    sphere_radius: np.ndarray
    curvature_sign: np.ndarray
    t: float
    scale: float = 1.0
    units: str = "m"
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @cached_property
    def combinatorics(self) -> QuadMesh:
        """The quad-mesh combinatorics (half-edges, stars, boundary loops), built and
        validated once per mesh; raises :class:`~scmc.errors.CombinatoricsError`."""
        return QuadMesh(self.n_vertices, self.faces, self.edges, self.family)
