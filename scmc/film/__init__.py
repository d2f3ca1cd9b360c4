"""CMC soap films with volume on a designer's boundary (the first step of the S-CMC workflow).

:func:`solve_film` spans the boundary, inflates it by continuation in volume with remeshing and
finishes with Newton on the constrained system; :func:`inflate_file` reads a boundary file and
writes the film (PLY/OBJ), its figures (JSON) and its picture (PNG).
"""

from __future__ import annotations

import os

from .wires import Boundary, BoundaryError, read_boundary_json
from .limits import DEFAULT_MAX_TRIANGLES
from .drawing import read_boundary_dxf
from ..progress import Progress
from .solve import FilmResult, NoSolution, Target, solve_film

INFLATE_STAGES = 4          # meshing, continuation, Newton, writing

__all__ = ["INFLATE_STAGES", "Boundary", "BoundaryError", "FilmResult", "NoSolution", "Target",
           "inflate_file", "read_boundary", "read_boundary_dxf", "read_boundary_json", "solve_film"]


def read_boundary(path: str | os.PathLike, edge_length: float | None = None) -> Boundary:
    """A boundary from ``.json`` or ``.dxf`` (chosen by extension); a DXF's arcs are
    flattened to ``edge_length`` (default: the film's, a 40th of the drawing's size)."""
    if str(path).lower().endswith(".dxf"):
        return read_boundary_dxf(path, edge_length=edge_length)
    return read_boundary_json(path)


def inflate_file(boundary_path: str | os.PathLike, output: str | os.PathLike, *,
                 volume: float | None = None, mean_curvature: float | None = None,
                 height: float | None = None, edge_length: float | None = None,
                 preview: bool = True, progress: Progress | None = None,
                 max_triangles: int = DEFAULT_MAX_TRIANGLES) -> FilmResult:
    """Read ``boundary_path`` (JSON or DXF), solve, write ``output`` (.ply/.obj) with the
    ``.json`` figures and ``.png`` picture beside it; nothing is written if anything fails,
    and no output may be the boundary file itself (``window.json`` as the figures of
    ``window.ply``). ``progress``: e.g. ``Progress(INFLATE_STAGES)``, silent by default."""
    from ..staging import output_path, refuse_inputs
    from .io import film_outputs, mesh_kind, write_film

    mesh_kind(output)
    outputs = film_outputs(output)[: 3 if preview else 2]
    for p in outputs:
        output_path(p)            # refuse unwritable targets before the solve
    refuse_inputs(outputs, [boundary_path], "the boundary")
    boundary = read_boundary(boundary_path, edge_length)   # instant; its errors come alone
    progress = progress or Progress(INFLATE_STAGES, enabled=False)
    result = solve_film(boundary, volume=volume, mean_curvature=mean_curvature, height=height,
                        edge_length=edge_length, progress=progress, max_triangles=max_triangles)
    with progress.stage(f"writing {output}"):
        write_film(result, output, boundary.curves, preview=preview)
    return result
