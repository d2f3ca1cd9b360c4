"""CMC soap films with volume on a designer's boundary (the first step of the S-CMC workflow).

:func:`solve_film` spans the boundary, inflates it by continuation in volume with remeshing and
finishes with Newton on the constrained system; :func:`inflate_file` reads a boundary file and
writes the film (PLY/OBJ), its figures (JSON) and its picture (PNG).
"""

from __future__ import annotations

import os

from .boundary import Boundary, BoundaryError, read_boundary
from .solve import FilmResult, NoSolution, solve_film

__all__ = ["Boundary", "BoundaryError", "FilmResult", "NoSolution", "inflate_file", "read_boundary",
           "solve_film"]


def inflate_file(boundary_path: str | os.PathLike, output: str | os.PathLike, *,
                 volume: float | None = None, mean_curvature: float | None = None,
                 height: float | None = None, edge_length: float | None = None,
                 preview: bool = True, progress: bool = True) -> FilmResult:
    """Read ``boundary_path`` (JSON or DXF), solve, write ``output`` (.ply/.obj) with the
    ``.json`` figures and ``.png`` picture beside it; nothing is written if anything fails."""
    from ..staging import output_path
    from ..progress import Progress
    from .io import film_outputs, mesh_kind, write_film

    mesh_kind(output)
    for p in film_outputs(output)[: 3 if preview else 2]:
        output_path(p)            # refuse unwritable targets before the solve
    boundary = read_boundary(boundary_path)      # instant; its errors come alone on stderr
    stages = Progress(4, enabled=progress)
    result = solve_film(boundary, volume=volume, mean_curvature=mean_curvature, height=height,
                        edge_length=edge_length, progress=stages)
    with stages.stage(f"writing {output}"):
        write_film(result, output, boundary.curves, preview=preview)
    return result
