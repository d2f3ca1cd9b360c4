"""Site coordinates: the gridshell is built and written about a round origin near the model.

Architects' models sit in site coordinates (a national grid puts a dome 5,400 km from the
origin), where float64 resolves 1e-9 m and OpenCASCADE's tolerances (1e-7) no longer hold
against coordinates of 1e6: the solids come out invalid.  The export therefore moves the mesh
by a *site origin*, the centroid rounded to a whole multiple of a power of ten at least a
hundred times the model's extent, and writes every file in those local coordinates; the origin
is recorded (``offset-check.json``, the command's summary line).  A model within a hundred
extents of the origin has the site origin 0: it is written exactly as before.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from scmc.scmc_mesh import SCMCMesh


def site_origin(vertices: np.ndarray) -> np.ndarray:
    """The centroid of ``vertices`` rounded, per axis, to a multiple of
    ``10 ** ceil(log10(100 * extent))`` (0 for a model near the origin)."""
    extent = float(np.linalg.norm(np.ptp(vertices, axis=0))) if len(vertices) else 0.0
    if not extent > 0:
        return np.zeros(3)
    grid = 10.0 ** math.ceil(math.log10(100.0 * extent))
    return np.round(vertices.mean(axis=0) / grid) * grid + 0.0     # + 0.0: no -0.0


def local_mesh(mesh: SCMCMesh) -> tuple[SCMCMesh, np.ndarray]:
    """``mesh`` moved by minus its site origin, and the origin (the mesh itself when 0)."""
    origin = site_origin(mesh.vertices)
    if not origin.any():
        return mesh, origin
    return dataclasses.replace(mesh, vertices=mesh.vertices - origin), origin
