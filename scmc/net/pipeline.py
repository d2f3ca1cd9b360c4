"""From a triangulated CMC to its S-CMC mesh (Tellier et al., AAG 2018, Steps 1–3).

Curvature and the CMC test → isothermic chart w → integer grid of step ε → the core: Gauss map
at the net's nodes from the mesh normals, boundary angles, t² = 1 + ε² (w is normalised by the
Hopf constant), ODCP, layout, M+; then M+ is placed on the input by the best similarity and
scaled back to the input's units.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import __version__
from ..errors import SCMCError
from ..model import SCMCMesh
from ..odcp import ODCPOptions
from ..pipeline import checked_output, solve_net, write_mesh_outputs
from ..progress import Progress
from ..solution import Solution
from ..surfaces.net import CurvatureNet
from . import DEFAULT_MAX_H_SPREAD, MAX_NET_CELLS
from .curvature import MINIMAL_LEVEL, SPREAD_QUANTILE, CMCReport, Curvature, cmc_report, curvature
from .cones import ConeChart, cone_chart
from .distance import distance_to_surface
from .isothermic import IsothermicChart, isothermic_chart, round_sides, signed_areas
from .planar import snap_planar_sides
from .quadnet import GridNet, grid_net
from .surface import TriSurface, read_surface
from .trace import cone_grid
from .umbilics import Umbilic, find_umbilics

UMBILIC_LEVEL = 0.02           # |κ1 − κ2|/2 below this fraction of H almost everywhere: a sphere


@dataclass
class MeshNetSolution:
    """Every stage's result, for scripts, previews and tests."""

    surface: TriSurface
    curvature: Curvature
    cmc: CMCReport
    umbilics: list[Umbilic]
    chart: IsothermicChart | ConeChart
    grid: GridNet
    net: CurvatureNet
    solution: Solution
    mesh: SCMCMesh                  # placed on the input, in its units
    distance: np.ndarray            # per-vertex distance of mesh to the input surface
    similarity: dict[str, Any] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    whole: GridNet | None = None            # the whole-film route: the net over the whole film
    whole_chart: Any = None                 # and its chart (scmc.net.wholefilm.WholeFilmChart)


def similarity_fit(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(s, rotation, translation) minimising Σ |s·rot·src + tr − dst|² (Umeyama 1991)."""
    mu_s, mu_d = src.mean(0), dst.mean(0)
    a, b = src - mu_s, dst - mu_d
    U, S, Vt = np.linalg.svd(b.T @ a)
    d = np.sign(np.linalg.det(U @ Vt))
    D = np.diag([1.0, 1.0, d])
    rot = U @ D @ Vt
    s = float(np.trace(np.diag(S) @ D) / np.sum(a * a))
    return s, rot, mu_d - s * rot @ mu_s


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


def generate_mesh(surf: TriSurface, cells: int | None = None, edge_length: float | None = None,
                  step: float | None = None, t: float | None = None,
                  max_h_spread: float = DEFAULT_MAX_H_SPREAD, units: str | None = None,
                  options: ODCPOptions = ODCPOptions(), hopf_fit: bool = False,
                  progress: Progress | None = None, core_only: bool = False,
                  max_cells: int = MAX_NET_CELLS) -> MeshNetSolution:
    """The S-CMC mesh M+ of a triangulated CMC, placed on it, in its units.

    With ``hopf_fit`` the surface must have an n-fold rotational symmetry (n ≥ 3, read off its
    boundary): the Hopf differential is fitted as a symmetric holomorphic polynomial in a
    conformal parameter (:mod:`scmc.net.hopf`), and the net covers the synclastic core around
    the centre (the cells beyond it are cut away and reported).

    A surface that is anticlastic somewhere takes the whole-film route
    (:mod:`scmc.net.whole_route`): no symmetry is assumed, and the S-CMC covers the whole film
    through its folds (``core_only``: its synclastic cells alone)."""
    progress = progress or Progress(5, enabled=False)
    timings: dict[str, float] = {}
    start = time.perf_counter()

    def stage(key: str, label: str, fn, *args, **kw):
        t0 = time.perf_counter()
        with progress.stage(label):
            out = fn(*args, **kw)
        timings[key] = time.perf_counter() - t0
        return out

    curv = stage("curvature_s", f"curvature of {surf.n_faces} triangles", curvature, surf)
    cmc = cmc_report(surf, curv)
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
    H = cmc.H_mean
    level = np.abs(curv.hopf) / H
    if np.quantile(level, 0.9) < UMBILIC_LEVEL:
        raise SCMCError(f"{src}: the surface is totally umbilic (a piece of a sphere: "
                        f"|κ1 − κ2|/2H < {UMBILIC_LEVEL:g} on 90 % of it): it has no curvature lines")
    K = curv.H_face ** 2 - np.abs(curv.hopf) ** 2
    if hopf_fit:
        return _generate_hopf(surf, curv, cmc, cells, edge_length, step, t, units, options, max_cells,
                              progress, timings, stage, start)
    check_step_choice(cells, edge_length, step)
    if np.min(K) < -UMBILIC_LEVEL * H ** 2:
        from .whole_route import generate_whole_film
        return generate_whole_film(surf, curv, cmc,
                                   lambda area: net_step(surf, area, cells, edge_length, step, max_cells),
                                   t, units, options, progress, timings, stage, start, _finish,
                                   core_only=core_only)
    umb = stage("umbilics_s", "umbilics", find_umbilics, surf, curv)
    if umb:
        chart = stage("chart_s", f"isothermic coordinates with {len(umb)} cone points",
                      cone_chart, surf, umb, H,
                      lambda area: net_step(surf, area, cells, edge_length, step, max_cells))
        eps = chart.step
        grid = stage("round_s", f"trace the grid of step {eps:.6g}", cone_grid, surf, chart)
        on, on_curv = chart.surf, chart.curv
    else:
        chart = stage("chart_s", "isothermic coordinates", isothermic_chart, surf, curv, H)
        if chart.flipped_faces:
            raise SCMCError(f"{src}: the isothermic chart folds over ({chart.flipped_faces} "
                            "triangles reversed); the curvature estimate is too noisy for this mesh")
        eps = net_step(surf, float(signed_areas(chart.w, surf.faces).sum()), cells, edge_length, step,
                       max_cells)
        chart = stage("round_s", f"grid of step {eps:.6g}", round_sides, surf, chart, eps)
        if chart.flipped_faces:
            raise SCMCError(f"no grid cell of step {eps:.4g} fits between the curvature-line "
                            "sides (rounding them to whole steps folds the chart); choose a "
                            "smaller step or more cells")
        grid = grid_net(surf, chart)
        on, on_curv = surf, curv
    if grid.mesh.n_faces > max_cells:
        raise SCMCError(f"the net would have {grid.mesh.n_faces} cells (at most {max_cells}; "
                        "--max-cells raises the limit)")
    return _finish(surf, curv, cmc, umb, chart, grid, on, on_curv, eps, t, units, options,
                   progress, timings, start, {})


def _finish(surf, curv, cmc, umb, chart, grid, on, on_curv, eps, t, units, options, progress,
            timings, start, net_extra, phi_fn=None, start_fn=None) -> MeshNetSolution:
    """From the traced grid on ``on`` to the placed M+ and its metadata; ``phi_fn(mesh,
    points, normals)`` gives the boundary angles when the normals' own are not used,
    ``start_fn(mesh, points, normals)`` the signed small radii to start from, with the
    boundary vertices' held instead of their angles."""
    H = cmc.H_mean
    src = surf.source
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
    sol = solve_net(net, scale=1.0, units=units or surf.units or "m", t=t, options=options,
                    progress=progress, boundary_phi=phi, held_start=held, boundary_lengths=lengths)
    s, rot, tr = similarity_fit(sol.mesh.vertices, points / H)
    mesh = place_mesh(sol.mesh, s, rot, tr, units or surf.units or "m")
    dist, _ = distance_to_surface(surf, mesh.vertices)
    origin = np.asarray(surf.info.get("origin", np.zeros(3)), float)   # the input's local origin
    mesh = place_mesh(mesh, 1.0, np.eye(3), origin, mesh.units)
    span = surf.span
    timings["total_s"] = time.perf_counter() - start
    sim = {"scale": s, "scale_over_input": s * H, "rotation_angle_deg":
           float(np.degrees(np.arccos(np.clip((np.trace(rot) - 1) / 2, -1, 1))))}
    mesh.meta.update({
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
        "timings_s": {**timings, **sol.timings},
    })
    return MeshNetSolution(surface=surf, curvature=curv, cmc=cmc, umbilics=umb, chart=chart,
                           grid=grid, net=net, solution=sol, mesh=mesh, distance=dist,
                           similarity=sim, timings=timings)


def _generate_hopf(surf, curv, cmc, cells, edge_length, step, t, units, options, max_cells, progress,
                   timings, stage, start) -> MeshNetSolution:
    """The route of :func:`generate_mesh` with the fitted holomorphic Hopf differential."""
    from .whole_route import quad_area
    from .hopf import (boundary_symmetry, fitted_boundary_angles, fitted_shape_operators,
                       hopf_core_chart, restrict_grid, symmetric_core_cells)

    H = cmc.H_mean
    sym = boundary_symmetry(surf)
    if sym is None:
        raise SCMCError(f"{surf.source}: no n-fold rotational symmetry (n >= 3) of the boundary "
                        "found; the Hopf fit needs one to place the umbilic")
    check_step_choice(cells, edge_length, step)
    res = stage("chart_s", f"Hopf differential fitted with {sym.order}-fold symmetry",
                hopf_core_chart, surf, sym, H)
    chart = res.chart
    if chart.info["flipped_faces"]:
        raise SCMCError(f"{surf.source}: the isothermic chart of the fitted Hopf differential "
                        f"folds over ({chart.info['flipped_faces']} triangles reversed)")
    core = chart.surf
    eps = net_step(core, res.info["chart_area_core"], cells, edge_length, step, max_cells)
    chart.step = eps
    grid = stage("round_s", f"trace the grid of step {eps:.6g}", cone_grid, core, chart)
    # the kept cells: a disc in z, on exact node parameters, so the net has Q's symmetry
    traced = grid.mesh.n_faces
    grid = restrict_grid(grid, symmetric_core_cells(res, grid, eps, H))
    m = sym.umbilic_order
    centre = int(chart.cone_vertices[0])
    X0 = surf.vertices
    umb = [Umbilic(order=m, position=res.umbilic, vertex=int(np.argmin(np.linalg.norm(
        X0 - res.umbilic, axis=1))), face=-1, index_vertices=())] if m else []
    umb += [Umbilic(order=o, position=_z_to_point(res, zk), vertex=-1, face=-1,
                    index_vertices=()) for o, zk in res.other_zeros]
    film_cells = res.info["chart_area_film"] / eps ** 2
    extra = {"route": "hopf-fit", "symmetry": sym.order,
             "hopf_fit": {"terms": res.info["terms"], "residual_rms": res.info["fit_residual_rms"],
                          "order_check": res.info["order_check"],
                          "coefficients": [[float(c.real), float(c.imag)] for c in res.fit.coef],
                          "powers": [int(k) for k in res.fit.powers()]},
             "core": {"radius_z": res.core_radius, "area_fraction": res.info["core_area_fraction"],
                      "K_negative_fraction": res.info["K_negative_fraction_fit"],
                      "centre_vertex": centre, "traced_cells": traced}}
    # boundary angles from the fitted shape operator at the nodes (its triangle's)
    shape = fitted_shape_operators(res, H)[grid.face]
    out = _finish(surf, curv, cmc, umb, chart, grid, core, chart.curv, eps, t, units, options,
                  progress, timings, start, extra,
                  phi_fn=lambda mesh, P, N: fitted_boundary_angles(mesh, P, N, shape))
    net = out.mesh.meta["net"]
    net_area = quad_area(out.mesh.vertices, out.mesh.faces)
    net["cut_cells"] = max(0, int(round(film_cells)) - net["cells"])
    net["uncovered_fraction"] = float(max(0.0, 1.0 - net_area / float(surf.face_areas.sum())))
    return out


def _z_to_point(res, zk: complex) -> np.ndarray:
    """The surface point of a conformal parameter value (its triangle in the z-plane)."""
    from matplotlib.tri import Triangulation

    full, z = res.full, res.z
    tri = Triangulation(z.real, z.imag, full.faces)
    f = int(tri.get_trifinder()(zk.real, zk.imag))
    if f < 0:
        return np.full(3, np.nan)
    t = z[full.faces[f]]
    T = np.array([[(t[1] - t[0]).real, (t[2] - t[0]).real], [(t[1] - t[0]).imag, (t[2] - t[0]).imag]])
    lam = np.linalg.solve(T, [(zk - t[0]).real, (zk - t[0]).imag])
    return np.r_[1 - lam.sum(), lam] @ full.vertices[full.faces[f]]


def generate_mesh_file(surface: str | os.PathLike, output: str | os.PathLike,
                       cells: int | None = None, edge_length: float | None = None,
                       step: float | None = None, t: float | None = None,
                       max_h_spread: float = DEFAULT_MAX_H_SPREAD, units: str | None = None,
                       preview: bool = True, progress: bool = True,
                       hopf_fit: bool = False, core_only: bool = False,
                       max_cells: int = MAX_NET_CELLS) -> MeshNetSolution:
    """:func:`generate_mesh` on a surface file, then the scmc-mesh file and its PNG."""
    out = checked_output(output)
    prog = Progress(11 if preview else 10, enabled=progress)
    with prog.stage(f"read {surface}"):
        surf = read_surface(surface, units)
    res = generate_mesh(surf, cells, edge_length, step, t, max_h_spread, units,
                        hopf_fit=hopf_fit, progress=prog, core_only=core_only, max_cells=max_cells)
    writer = None
    if preview:
        from .preview import write_mesh_net_preview

        def writer(path):
            write_mesh_net_preview(res, path)
    write_mesh_outputs(res.mesh, out, prog, writer)
    return res
