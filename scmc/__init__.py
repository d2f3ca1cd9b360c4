"""scmc: discrete CMC surfaces from orthogonal double circle packings (S-CMC).

Tellier, Hauswirth, Douthe, Baverel, *Discrete CMC surfaces for doubly-curved building
envelopes*, AAG 2018. A CMC (a film on a designer's wires, an unduloid, an n-noid) → its
curvature-line net → the ODCP of its Gauss map → layout on S² → discrete Gauss map → the
S-CMC mesh by a parallel transformation → its invariants checked.

The public API (names are imported on first use, so that the command line starts fast)::

    from scmc import read_boundary, solve_film, MeshSpec, generate, write_solution
    film = solve_film(read_boundary("window.json"), volume=1.0, edge_length=0.05)
    sol = generate(MeshSpec(film, edge_length=0.05))
    write_solution(sol, "window.json")
"""

from __future__ import annotations

from .lazy import lazy_exports

__version__ = "0.1.0"

_EXPORTS = {
    # the routes to an S-CMC
    "generate": "routes", "generate_file": "routes", "write_solution": "routes",
    "Options": "routes", "Sheet": "routes", "Units": "routes", "Centre": "routes",
    "UnduloidSpec": "routes", "NoidSpec": "routes", "MeshSpec": "routes",
    "Solution": "solution",
    # films on wires
    "read_boundary": "film", "solve_film": "film", "FilmResult": "film", "Boundary": "film",
    # the exchange format and its checks
    "SCMCMesh": "scmc_mesh", "read_scmc_mesh": "codec", "write_scmc_mesh": "codec",
    "check_mesh": "checks", "read_surface": "net.trisurface",
    # errors and progress
    "SCMCError": "errors", "Progress": "progress",
}

__all__ = sorted(_EXPORTS) + ["__version__"]

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
