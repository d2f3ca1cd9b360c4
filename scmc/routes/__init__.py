"""Every route to an S-CMC behind one interface: ``generate(spec, options) -> Solution``.

The route is chosen by the type of ``spec``:

- :class:`UnduloidSpec`: a patch of a Delaunay unduloid (:mod:`scmc.routes.unduloid`);
- :class:`NoidSpec`: an n-noid from its symmetric fundamental piece (:mod:`scmc.routes.noid`);
- :class:`MeshSpec`: any triangulated CMC, a film from :mod:`scmc.film` among them, through
  its curvature-line net (:mod:`scmc.routes.mesh`).

:class:`Options` holds what the routes share; :func:`write_solution` writes the scmc-mesh file
and its preview, and :func:`generate_file` does both as ``scmc-fab generate`` does.
"""

from __future__ import annotations

import os
from pathlib import Path
from types import ModuleType

from ..progress import Progress
from ..solution import Solution
from . import mesh, noid, unduloid
from .mesh import MeshDiagnostics, MeshSpec
from .noid import NoidDiagnostics, NoidSpec
from .options import Options, Sheet, Units
from .output import WRITING_STAGES, checked_output, write_mesh_outputs
from .unduloid import Centre, UnduloidSpec

__all__ = ["Centre", "MeshDiagnostics", "MeshSpec", "NoidDiagnostics", "NoidSpec", "Options",
           "Sheet", "UnduloidSpec", "Units", "generate", "generate_file", "stage_count",
           "write_solution"]

Spec = UnduloidSpec | NoidSpec | MeshSpec
ROUTES: dict[type, ModuleType] = {UnduloidSpec: unduloid, NoidSpec: noid, MeshSpec: mesh}


def route_of(spec: Spec) -> ModuleType:
    """The module of the route that takes ``spec`` (``generate``, ``write_preview``, ``STAGES``)."""
    try:
        return ROUTES[type(spec)]
    except KeyError:
        raise TypeError(f"no route takes a {type(spec).__name__}; give one of "
                        f"{', '.join(t.__name__ for t in ROUTES)}") from None


def generate(spec: Spec, options: Options = Options(), progress: Progress | None = None) -> Solution:
    """The S-CMC of ``spec`` by its route; ``progress`` shows the stages (silent by default)."""
    return route_of(spec).generate(spec, options, progress)


def write_solution(sol: Solution, output: str | os.PathLike, preview: bool = True,
                   progress: Progress | None = None) -> Path:
    """The scmc-mesh file (and its PNG preview beside it, NAME.png), after the invariants are
    verified; both staged, so either both appear or neither. Returns the file's path."""
    out = checked_output(output)
    writer = route_of(sol.spec).write_preview if preview else None
    write_mesh_outputs(sol.mesh, out, progress or Progress(0, enabled=False),
                       (lambda path: writer(sol, path)) if writer else None)
    return out


def stage_count(spec: Spec, preview: bool = True) -> int:
    """How many stages :func:`generate_file` shows: the route's, then the writing's."""
    return route_of(spec).STAGES + WRITING_STAGES + bool(preview)


def generate_file(spec: Spec, output: str | os.PathLike, options: Options = Options(),
                  preview: bool = True, progress: Progress | None = None) -> Solution:
    """:func:`generate`, then :func:`write_solution`, with the output path checked before
    the work (``progress``: e.g. ``Progress(stage_count(spec, preview))``)."""
    checked_output(output)
    sol = generate(spec, options, progress)
    write_solution(sol, output, preview, progress)
    return sol
