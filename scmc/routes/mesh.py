"""From a triangulated CMC to its S-CMC mesh (Tellier et al., AAG 2018, Steps 1–3).

Curvature and the CMC test → isothermic chart w → integer grid of step ε → the core: Gauss map
at the net's nodes from the mesh normals, boundary angles, t² = 1 + ε² (w is normalised by the
Hopf constant), ODCP, layout, M+; then M+ is placed on the input by the best similarity and
scaled back to the input's units.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .. import __version__
from ..errors import SCMCError
from ..scmc_mesh import SCMCMesh
from ..reconstruct import solve_net
from ..progress import Progress
from ..solution import Solution
from ..stages import Stages
from ..surfaces.curvature_net import CurvatureNet
from ..net import DEFAULT_MAX_H_SPREAD, MAX_NET_CELLS
from ..net.curvature import MINIMAL_LEVEL, SPREAD_QUANTILE, CMCReport, Curvature, cmc_report, curvature
from ..net.cones import ConeChart, cone_chart
from ..net.boundary_fit import FIT_STEPS, BoundaryFit, fit_boundary_lengths
from ..net.distance import distance_to_surface
from ..odcp import ODCPResult
from ..net.isothermic import IsothermicChart, isothermic_chart, round_sides, signed_areas
from ..net.planar import snap_planar_sides
from ..net.quadnet import GridNet, grid_net
from ..film.solve import FilmResult
from ..net.trisurface import TriSurface, local_surface, read_surface
from ..net.trace import cone_grid
from ..net.umbilics import Umbilic, find_umbilics
from ..net.reach import WireReach, placement, wire_fit_summary
from .options import Options
from .steps import check_step_choice, choose_step, net_step  # noqa: F401 (choose_step: public here)

UMBILIC_LEVEL = 0.02           # |κ1 − κ2|/2 below this fraction of H almost everywhere: a sphere


STAGES = 8                  # read, curvature, umbilics, chart, grid, ODCP, layout, M+


@dataclass(frozen=True)
class MeshSpec:
    """A triangulated CMC (a PLY, OBJ, STL or OFF file, a :class:`TriSurface` or a film from
    :func:`scmc.film.solve_film`) and the size
    of its net: exactly one of ``cells`` (about that many), ``edge_length`` (in the input's
    units) or ``step`` (ε in the isothermic parameter).

    ``units``: the input's unit when the file does not say. ``max_h_spread`` the CMC test's
    tolerance. ``hopf_fit``: the check route for a film with an n-fold rotational symmetry
    (its synclastic core only). ``core_only``: on the whole-film route, the synclastic cells
    alone. ``max_cells`` refuses a larger net before it is traced. ``fit_boundary``: on the
    whole-film route, the boundary's chord targets fitted to the film
    (:mod:`scmc.net.boundary_fit`). ``reach_wires``: the net is traced one row past the fixed
    wires (:mod:`scmc.net.band`) and its boundary fitted so that the wires lie on the S-CMC,
    which the file records for clipping (:mod:`scmc.clipping`); a fit that leaves a wire
    farther than ``wire_tol`` × the span from the S-CMC is refused unless ``allow_unfitted``
    (by default 0.2 % of the span, or 8 % of a cell on a coarse net, whose planar
    faces cannot follow a curved wire closer: a cell's sagitta).
    """

    surface: str | os.PathLike | TriSurface | FilmResult
    cells: int | None = None
    edge_length: float | None = None
    step: float | None = None
    max_h_spread: float = DEFAULT_MAX_H_SPREAD
    units: str | None = None
    hopf_fit: bool = False
    core_only: bool = False
    max_cells: int = MAX_NET_CELLS
    fit_boundary: bool = True
    reach_wires: bool = True
    wire_tol: float | None = None
    allow_unfitted: bool = False


@dataclass
class MeshDiagnostics:
    """Every stage's result of the mesh route, for scripts, previews and tests."""

    surface: TriSurface
    curvature: Curvature
    cmc: CMCReport
    umbilics: list[Umbilic]
    chart: IsothermicChart | ConeChart
    grid: GridNet
    unplaced: Solution              # the S-CMC at H = 1 before it is placed on the input
    distance: np.ndarray            # per-vertex distance of the placed mesh to the input
    similarity: dict[str, Any] = field(default_factory=dict)
    whole: GridNet | None = None            # the whole-film route: the net over the whole film
    whole_chart: Any = None                 # and its chart (scmc.net.cone_net.WholeFilmChart)


@dataclass
class Route:
    """What every stage after the curvature reads: the surface, its curvature and CMC report,
    the spec, the options and the stage recorder (started at ``start``)."""

    surf: TriSurface
    curv: Curvature
    cmc: CMCReport
    spec: MeshSpec
    options: Options
    stages: Stages
    start: float

    def step(self, area_w: float) -> float:
        """ε for a chart of area ``area_w`` (:func:`net_step` on the spec's size)."""
        sp = self.spec
        return net_step(self.surf, area_w, sp.cells, sp.edge_length, sp.step, sp.max_cells)

    @property
    def units(self) -> str:
        return self.spec.units or self.surf.units or "m"


def place_mesh(mesh: SCMCMesh, s: float, rot: np.ndarray, tr: np.ndarray, units: str) -> SCMCMesh:
    """The similarity X ↦ s·rot·X + tr applied to an S-CMC mesh: G rotates, ρ and the scale
    (1/H) grow by s; every invariant is kept."""
    return SCMCMesh(vertices=mesh.vertices @ rot.T * s + tr, faces=mesh.faces, edges=mesh.edges,
                    family=mesh.family, gauss=mesh.gauss @ rot.T,
                    sphere_radius=mesh.sphere_radius * s, curvature_sign=mesh.curvature_sign,
                    t=mesh.t, scale=mesh.scale * s, units=units, meta=mesh.meta)


def node_edge_lengths(mesh, points: np.ndarray) -> np.ndarray:
    """(V,) per node the sum of the lengths of its edges between the net's points on the input
    (at H = 1): what the S-CMC's edges at a boundary node are made to add up to."""
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    L = np.linalg.norm(points[a] - points[b], axis=1)
    return np.bincount(a, L, minlength=mesh.n_vertices) + np.bincount(b, L, minlength=mesh.n_vertices)


def generate(spec: MeshSpec, options: Options = Options(), progress: Progress | None = None) -> Solution:
    """The S-CMC mesh M+ of a triangulated CMC, placed on it, in its units (``options.t``
    and ``options.odcp`` apply; the placement decides the scale).

    A surface that is anticlastic somewhere takes the whole-film route
    (:mod:`scmc.net.whole_film`): no symmetry is assumed, and the S-CMC covers the whole film
    through its folds (``spec.core_only``: its synclastic cells alone). With ``spec.hopf_fit``
    the surface must have an n-fold rotational symmetry (n ≥ 3, read off its boundary): the
    Hopf differential is fitted as a symmetric holomorphic polynomial in a conformal parameter
    (:mod:`scmc.net.hopf`), and the net covers the synclastic core around the centre (the
    cells beyond it are cut away and reported)."""
    stages = Stages(progress)
    start = time.perf_counter()
    surf = spec.surface
    if isinstance(surf, FilmResult):
        surf = local_surface(surf.x, surf.faces, spec.units or surf.units, "film")
    elif not isinstance(surf, TriSurface):
        surf = stages.run(None, f"read {surf}", read_surface, surf, spec.units)
    curv = stages.run("curvature_s", f"curvature of {surf.n_faces} triangles", curvature, surf)
    cmc = cmc_report(surf, curv)
    _refuse_non_cmc(surf, curv, cmc, spec.max_h_spread)
    route = Route(surf, curv, cmc, spec, options, stages, start)
    if spec.hopf_fit:
        from .hopf_fit import generate_hopf_fit
        return generate_hopf_fit(route, _finish)
    check_step_choice(spec.cells, spec.edge_length, spec.step)
    K = curv.H_face ** 2 - np.abs(curv.hopf) ** 2
    if np.min(K) < -UMBILIC_LEVEL * cmc.H_mean ** 2:
        from ..net.whole_film import generate_whole_film
        return generate_whole_film(route, _finish)
    return _generate_synclastic(route)


def _refuse_non_cmc(surf: TriSurface, curv: Curvature, cmc: CMCReport, max_h_spread: float) -> None:
    """One line for a surface the route cannot take: minimal, not CMC, or a sphere piece."""
    src = surf.source
    if cmc.minimal:
        raise SCMCError(f"{src}: not a CMC with H ≠ 0: its mean curvature {cmc.H_disc:.3g} is "
                        f"below {MINIMAL_LEVEL:g} × its principal curvatures (a minimal surface?)")
    if not (cmc.spread <= max_h_spread):
        x, y, z = surf.vertices[cmc.worst_vertex] + surf.info.get("origin", 0.0)
        raise SCMCError(f"{src}: not a CMC: H (averaged over discs of radius {cmc.radius:.3g}) "
                        f"varies by {100 * cmc.spread:.3g} % of its median {cmc.H_disc:.6g} on "
                        f"{100 * SPREAD_QUANTILE:g} % of the area, by {100 * cmc.spread_max:.3g} % "
                        f"at vertex {cmc.worst_vertex} ({x:.4g}, {y:.4g}, {z:.4g}); allowed "
                        f"{100 * max_h_spread:.3g} % (--max-h-spread)")
    level = np.abs(curv.hopf) / cmc.H_mean
    if np.quantile(level, 0.9) < UMBILIC_LEVEL:
        raise SCMCError(f"{src}: the surface is totally umbilic (a piece of a sphere: "
                        f"|κ1 − κ2|/2H < {UMBILIC_LEVEL:g} on 90 % of it): it has no curvature lines")


def _generate_synclastic(route: Route) -> Solution:
    """A synclastic film: its umbilics as cone points of the chart (or none), the grid traced
    or rounded onto the curvature-line sides."""
    surf, curv, cmc, stages = route.surf, route.curv, route.cmc, route.stages
    src, H, max_cells = surf.source, cmc.H_mean, route.spec.max_cells
    umb = stages.run("umbilics_s", "umbilics", find_umbilics, surf, curv)
    if umb:
        chart = stages.run("chart_s", f"isothermic coordinates with {len(umb)} cone points",
                           cone_chart, surf, umb, H, route.step)
        eps = chart.step
        grid = stages.run("round_s", f"trace the grid of step {eps:.6g}", cone_grid, surf, chart)
        on, on_curv = chart.surf, chart.curv
    else:
        chart = stages.run("chart_s", "isothermic coordinates", isothermic_chart, surf, curv, H)
        if chart.flipped_faces:
            raise SCMCError(f"{src}: the isothermic chart folds over ({chart.flipped_faces} "
                            "triangles reversed); the curvature estimate is too noisy for this mesh")
        eps = route.step(float(signed_areas(chart.w, surf.faces).sum()))
        chart = stages.run("round_s", f"grid of step {eps:.6g}", round_sides, surf, chart, eps)
        if chart.flipped_faces:
            raise SCMCError(f"no grid cell of step {eps:.4g} fits between the curvature-line "
                            "sides (rounding them to whole steps folds the chart); choose a "
                            "smaller step or more cells")
        grid = grid_net(surf, chart)
        on, on_curv = surf, curv
    if grid.mesh.n_faces > max_cells:
        raise SCMCError(f"the net would have {grid.mesh.n_faces} cells (at most {max_cells}; "
                        "--max-cells raises the limit)")
    return _finish(route, umb, chart, grid, on, on_curv, eps, {})


def _finish(route: Route, umb: list[Umbilic], chart, grid: GridNet, on: TriSurface, on_curv: Curvature,
            eps: float, net_extra: dict[str, Any], phi_fn=None, start_fn=None,
            reach: WireReach | None = None) -> Solution:
    """From the traced grid on ``on`` to the placed M+ and its metadata; ``phi_fn(mesh,
    points, normals)`` gives the boundary angles when the normals' own are not used,
    ``start_fn(mesh, points, normals)`` the signed small radii to start from, with the
    boundary vertices' held instead of their angles; ``reach``: the net goes past the fixed
    wires, is fitted to them and placed by its nodes on the film, and its wires' gaps are
    recorded (``meta.net.wire_fit``; the caller refuses a wire left above its goal)."""
    surf, curv, cmc, units = route.surf, route.curv, route.cmc, route.units
    H, src = cmc.H_mean, surf.source
    points = grid.interpolate(on, on.vertices) * H
    normals = grid.interpolate(on, on_curv.normals)
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    # planar curvature-line sides (mirrors among them): their Gauss image made exact
    normals, planar = snap_planar_sides(grid.mesh, points, normals)
    net = CurvatureNet(mesh=grid.mesh, points=points, normals=normals, step=eps, hopf=1.0,
                       params={"surface": "mesh", "source": os.path.basename(src),
                               "triangles": surf.n_faces, "step": eps,
                               "cells": grid.mesh.n_faces})
    phi = None if phi_fn is None else phi_fn(grid.mesh, points, normals)
    held = None if start_fn is None else start_fn(grid.mesh, points, normals)
    lengths = None if held is None else node_edge_lengths(grid.mesh, points)
    fits: list[BoundaryFit] = []

    def fit(odcp: ODCPResult, acceptable) -> ODCPResult:
        fits.append(fit_boundary_lengths(grid.mesh, odcp.packing.t, normals, points / H, surf, odcp,
                                         lengths, phi, route.options.odcp,
                                         route.stages.progress.bar(FIT_STEPS, "fit steps"), acceptable,
                                         reach))
        route.stages.add("boundary_fit_s", "boundary fit", fits[-1].seconds)
        return fits[-1].odcp

    sol = solve_net(net, scale=1.0, units=units, t=route.options.t, options=route.options.odcp,
                    stages=route.stages, boundary_phi=phi, held_start=held, boundary_lengths=lengths,
                    fit_lengths=fit if route.spec.fit_boundary else None)
    if fits:
        net_extra = {**net_extra, "boundary_fit": fits[-1].info}
    on_film = np.ones(grid.mesh.n_vertices, bool) if reach is None else reach.on_film
    s, rot, tr = placement(sol.mesh.vertices, points / H, on_film, reach, normals, grid.mesh.faces)
    mesh = place_mesh(sol.mesh, s, rot, tr, units)
    dist, _ = distance_to_surface(surf, mesh.vertices)
    inside = np.ones(len(dist), bool) if reach is None else reach.inside(mesh.vertices)
    dist[~inside] = 0.0                  # nodes past a wire are cut away at its wall
    if reach is not None:
        net_extra = {**net_extra, "wire_fit": wire_fit_summary(
            reach, mesh.vertices, grid.mesh.faces, surf.span, fits[-1].info if fits else None)}
    origin = np.asarray(surf.info.get("origin", np.zeros(3)), float)   # the input's local origin
    mesh = place_mesh(mesh, 1.0, np.eye(3), origin, mesh.units)
    if reach is not None:
        mesh.meta["wires"] = reach.wires.shifted(origin).as_meta()
    route.stages.add("total_s", "total", time.perf_counter() - route.start)
    sim = {"scale": s, "scale_over_input": s * H, "rotation_angle_deg":
           float(np.degrees(np.arccos(np.clip((np.trace(rot) - 1) / 2, -1, 1))))}
    mesh.meta.update(_meta(route, net, grid, umb, eps, planar, origin, sim, dist[inside], net_extra))
    diagnostics = MeshDiagnostics(surface=surf, curvature=curv, cmc=cmc, umbilics=umb, chart=chart,
                                  grid=grid, unplaced=sol, distance=dist, similarity=sim)
    return replace(sol, mesh=mesh, spec=route.spec, route=diagnostics)


def _meta(route: Route, net: CurvatureNet, grid: GridNet, umb: list[Umbilic], eps: float,
          planar: list, origin: np.ndarray, sim: dict, dist: np.ndarray,
          net_extra: dict[str, Any]) -> dict[str, Any]:
    """The mesh route's entries of ``meta``: the input, the net, the placement, the distance."""
    surf, curv, cmc = route.surf, route.curv, route.cmc
    H, span = cmc.H_mean, surf.span
    return {
        "software": f"scmc-fab {__version__}",
        "source": net.params,
        "input": {"triangles": surf.n_faces, "vertices": surf.n_vertices, "H": H,
                  "H_disc": cmc.H_disc, "H_spread": cmc.spread, "H_spread_max": cmc.spread_max,
                  "H_spread_rms": cmc.spread_rms, "H_disc_radius": cmc.radius,
                  "reoriented": bool(curv.flipped or surf.info.get("reoriented_faces"))},
        "net": {"step": eps, "cells": grid.mesh.n_faces, "vertices": grid.mesh.n_vertices,
                "rows": grid.info["rows"], "columns": grid.info["columns"],
                "cut_cells": grid.info["cut_cells"],
                "uncovered_fraction": grid.info["uncovered_fraction"],
                "valences": {str(k): int(v) for k, v in zip(*np.unique(
                    grid.mesh.valence[~grid.mesh.is_boundary_vertex], return_counts=True))},
                "planar_sides": len(planar), "mirror_sides": sum(p["mirror"] for p in planar),
                "umbilics": [u.as_dict(origin) for u in umb], **net_extra},
        "placement": sim,
        "distance_to_input": {"max": float(dist.max()), "rms": float(np.sqrt(np.mean(dist ** 2))),
                              "max_over_span": float(dist.max() / span), "span": span},
        "timings_s": dict(route.stages.timings),
    }


def write_preview(sol: Solution, path: str | os.PathLike) -> None:
    from ..net.figure import write_mesh_net_preview

    write_mesh_net_preview(sol, path)
