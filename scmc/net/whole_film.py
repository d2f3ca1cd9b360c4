"""The mesh route for a film of either curvature sign, with no symmetry assumed.

1. the Hopf differential of the whole film as one holomorphic polynomial, its zeros (the
   umbilics) with their orders (:mod:`scmc.net.holomorphic`);
2. the isothermic chart of the whole film with cones at the zeros and its traced integer grid,
   curvature lines straight through the anticlastic parts (:mod:`scmc.net.cone_net`);
3. the S-CMC through the folds (Sec. 6): the sign of every node and face is the sign of the
   fitted K = H² − |q|², the start the small radii of a regular isothermic grid of the fitted
   field (:func:`grid_small_radii`), and the small radii of the boundary vertices are held
   there (:func:`scmc.dirichlet.solve_signed_odcp_fixed_boundary`) instead of angles read off the
   measured normals: where a parabolic line meets a wire the Gauss image's step across the
   boundary vanishes and its direction is noise, and with angles alone Newton reaches the
   packing without folds, another solution of the same equations. From that packing a second
   Newton makes the boundary vertices' edges as long as the film's chords between the same
   nodes (:func:`scmc.dirichlet.solve_signed_odcp_edge_lengths`, through
   :func:`scmc.reconstruct.solve_net`).

``core_only`` keeps only the synclastic cells (the largest connected set whose four nodes have
fitted K ≥ CORE_K · H²), solved without folds.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..errors import SCMCError
from .hopf import restrict_grid
from .quadnet import GridNet
from .rounding import commensurate_factor, rounding_offset
from .trace import cone_grid
from .cone_net import WholeFilmChart, whole_film_chart
from .reach import cell_length, kept_cells, wire_reach

CORE_K = 0.05            # kept cells: fitted K ≥ this × H² at their four corners (core only)
ROUNDING_HINT = 0.2      # cells: a net whose umbilics and sides rounding moves farther is told
                         # the largest edge length under which it moves them less
MIRROR_NODES = 5         # a mirror side this long keeps Φ = π
CONE_Q = 0.3             # |q| below this × H: next to a cone, start from the measured half-arcs


def node_hopf(wc: WholeFilmChart, grid: GridNet, H: float) -> np.ndarray:
    """(V,) |q|/H of the fitted field at the net's nodes: per vertex the area-weighted mean of
    its triangles' values, interpolated linearly (a triangle's value alone is off by its
    gradient times the edge length, which matters where |q| ≈ H and the small radii vanish)."""
    surf = wc.chart.surf
    A = surf.face_areas * np.abs(wc.chart.curv.hopf)
    num = np.bincount(surf.faces.ravel(), np.repeat(A, 3), minlength=surf.n_vertices)
    den = np.bincount(surf.faces.ravel(), np.repeat(surf.face_areas, 3), minlength=surf.n_vertices)
    return grid.interpolate(surf, num / den) / H


def largest_cell_component(grid: GridNet, keep: np.ndarray) -> np.ndarray:
    """``keep`` reduced to its largest set of cells connected through shared sides."""
    q = grid.mesh.faces
    idx = np.nonzero(keep)[0]
    if len(idx) == 0:
        return keep
    sides = np.sort(np.stack([q[idx], np.roll(q[idx], -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
    cell = np.repeat(np.arange(len(idx)), 4)
    key = sides[:, 0] * grid.mesh.n_vertices + sides[:, 1]
    order = np.argsort(key, kind="stable")
    same = key[order][1:] == key[order][:-1]
    a, b = cell[order][:-1][same], cell[order][1:][same]
    A = sp.coo_matrix((np.ones(len(a)), (a, b)), shape=(len(idx), len(idx)))
    _, lab = connected_components(A, directed=False)
    big = np.argmax(np.bincount(lab))
    out = np.zeros_like(keep)
    out[idx[lab == big]] = True
    return out


def synclastic_cells(wc: WholeFilmChart, grid: GridNet, H: float) -> np.ndarray:
    """(cells,) bool: the largest connected set of cells with fitted K ≥ CORE_K H² at every corner."""
    qn = node_hopf(wc, grid, H)
    ok = (1.0 - qn ** 2) >= CORE_K
    return largest_cell_component(grid, ok[grid.mesh.faces].all(axis=1))


def grid_small_radii(qn: np.ndarray, step: float) -> np.ndarray:
    """Small radii r = |1 − |q|| ε / (2 √|q|) of a regular isothermic grid of step ε (H = 1):
    half the Gauss image's step along the lower curvature, |κ2| · ε/√|q|."""
    qn = np.maximum(qn, 1e-12)
    return np.abs(1.0 - qn) * step / (2.0 * np.sqrt(qn))


def quad_area(P: np.ndarray, quads: np.ndarray) -> float:
    """Σ of the quads' areas (two triangles each)."""
    a = np.linalg.norm(np.cross(P[quads[:, 1]] - P[quads[:, 0]], P[quads[:, 2]] - P[quads[:, 0]]), axis=1)
    b = np.linalg.norm(np.cross(P[quads[:, 2]] - P[quads[:, 0]], P[quads[:, 3]] - P[quads[:, 0]]), axis=1)
    return 0.5 * float(np.sum(a + b))


def signed_start(wc: WholeFilmChart, grid: GridNet, H: float, measured: np.ndarray) -> np.ndarray:
    """(V + F,) signed small radii: σ from the fitted K, |ϱ| from :func:`grid_small_radii`,
    except where |q| < CONE_Q H (next to a cone, where the grid is far from regular), which
    take the ``measured`` half-arcs of the normals (:func:`scmc.folds.curvature_signs`)."""
    qv = node_hopf(wc, grid, H)
    qf = qv[grid.mesh.faces].mean(axis=1)
    q = np.r_[qv, qf]
    r = np.where(q < CONE_Q, np.abs(measured), grid_small_radii(q, grid.step))
    sign = np.where(1.0 - q ** 2 < 0, -1.0, 1.0)
    return sign * np.maximum(r, 1e-6)


def mirror_angles(mesh, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(V,) Φ = π on the nodes of mirror sides (sliding edges: planar curvature lines whose
    Gauss image is a great circle), NaN elsewhere: those keep their angle condition, the rest of
    the boundary its radii. Corners and sides of fewer than MIRROR_NODES nodes are held."""
    from .planar import snap_planar_sides

    phi = np.full(mesh.n_vertices, np.nan)
    _, sides = snap_planar_sides(mesh, points, normals)
    for side in sides:
        if side["mirror"] and len(side["nodes"]) >= MIRROR_NODES:
            phi[side["nodes"][1:-1]] = np.pi
    return phi


def clipped_areas(mesh) -> tuple[float, float]:
    """(area, plan area) of the S-CMC's panels cut at its wires (:func:`scmc.clipping.clip_at_wires`)."""
    from ..clipping import clip_at_wires, wires_from_meta

    clip = clip_at_wires(mesh.vertices, mesh.faces, mesh.edges, wires_from_meta(mesh.meta))
    area = plan = 0.0
    for p in clip.panels:
        P = p.polygon - p.polygon.mean(axis=0)
        n = 0.5 * np.sum(np.cross(P, np.roll(P, -1, axis=0)), axis=0)
        area, plan = area + float(np.linalg.norm(n)), plan + abs(float(n[2]))
    return area, plan


def grid_rounding(separations: list, edge_length: float | None) -> tuple[dict, str]:
    """(``meta.net.grid_rounding``, a hint for a refusal): how far the chart's rounding moved
    its umbilics and sides (in cells) and the largest step factor ≤ 1 that would move them
    under ROUNDING_HINT. Two umbilics half a cell apart across the curvature lines are
    moved half a cell apart on every S-CMC at that step: its net bends away from the film's."""
    off = rounding_offset(separations)
    factor = commensurate_factor(separations, ROUNDING_HINT) if off > ROUNDING_HINT else 1.0
    hint = ""
    if off > ROUNDING_HINT and factor is not None:
        size = (f"--edge-length {factor * edge_length:.3g}" if edge_length is not None
                else f"a step {factor:.3g} × this one")
        hint = (f" (its umbilics and sides were moved up to {off:.2f} of a cell onto the grid; "
                f"{size} moves them under {ROUNDING_HINT:g})")
    return {"largest_offset_cells": off, "factor_under_hint": factor}, hint


def kept_grid(wc: WholeFilmChart, whole: GridNet, H: float, core_only: bool, source: str) -> GridNet:
    """The traced grid's cells the S-CMC is made of: its synclastic cells (``core_only``), the
    cells that reach the film (past its wires) or all, as one connected set of cells."""
    grid = whole
    if core_only:
        keep = synclastic_cells(wc, whole, H)
        if not keep.any():
            raise SCMCError(f"{source}: no cell of step {wc.step:.4g} has K > 0 at its four corners")
        grid = restrict_grid(whole, keep)
    elif wc.band is not None:
        pts = whole.interpolate(wc.chart.surf, wc.chart.surf.vertices)
        grid = restrict_grid(grid, kept_cells(whole, pts, wc.band, cell_length(whole, wc.chart.surf)))
    return restrict_grid(grid, largest_cell_component(grid, np.ones(grid.mesh.n_faces, bool)))


def coverage(mesh, surf, clipped: bool) -> dict:
    """``uncovered_fraction``: 1 − the S-CMC's area over the film's; cut at the wires' walls
    (``clipped``) in plan, since the walls are vertical, with the area ratio beside it (the
    faces' slopes make it differ from 1 by a few tenths of a percent at 0.05 m cells)."""
    film_area = float(surf.face_areas.sum())
    if not clipped:
        return {"uncovered_fraction": float(max(0.0, 1.0 - quad_area(mesh.vertices, mesh.faces) / film_area))}
    area, plan = clipped_areas(mesh)
    film_plan = 0.5 * float(np.abs(surf.face_normals_unnormalised[:, 2]).sum())
    return {"uncovered_fraction": float(max(0.0, 1.0 - plan / film_plan)), "area_over_film": area / film_area}


def generate_whole_film(route, finish):
    """The route of :func:`scmc.routes.mesh.generate` for a film with K < 0 somewhere.

    ``route`` is the mesh route's :class:`~scmc.routes.mesh.Route` (the surface, its
    curvature, the spec, the stage recorder; ``route.step(chart area)`` gives ε) and
    ``finish`` its last stage (passed in, so that this module does not import the route that
    calls it)."""
    from ..folds import curvature_signs

    surf, curv, cmc, stage = route.surf, route.curv, route.cmc, route.stages.run
    core_only = route.spec.core_only
    past = route.spec.reach_wires and not core_only
    H = cmc.H_mean
    wc = stage("chart_s", "Hopf differential of the whole film and its isothermic chart"
               + (", past its fixed wires" if past else ""),
               whole_film_chart, surf, curv, H, route.step, past)
    eps = wc.step
    estimate = wc.info["chart_area"] / eps ** 2
    whole = stage("round_s", f"trace the whole film's grid of step {eps:.6g}", cone_grid,
                  wc.chart.surf, wc.chart)
    grid = kept_grid(wc, whole, H, core_only, surf.source)
    reach = None if wc.band is None else wire_reach(wc.band, grid, cell_length(grid, wc.chart.surf),
                                                 route.spec.wire_tol, surf.span)
    rounding, hint = grid_rounding(wc.chart.info["separations"], route.spec.edge_length)
    if reach is not None:
        reach.hint = hint

    def start_fn(mesh, points, normals):
        return signed_start(wc, grid, H, curvature_signs(mesh, points, normals)[2])

    K_node = 1.0 - node_hopf(wc, whole, H) ** 2
    extra = {"route": "whole-film" + (" (synclastic core)" if core_only else ""),
             "hopf_fit": {"terms": wc.hopf.info["terms"], "residual_rms": wc.hopf.info["residual_rms"],
                          "zeros": [{"order": zr.order, "z": [zr.z.real, zr.z.imag],
                                     "merged_roots": len(zr.roots)} for zr in wc.hopf.zeros],
                          "winding": wc.hopf.info.get("winding", [])},
             "grid_rounding": rounding,
             "whole_net": {"cells": whole.mesh.n_faces, "vertices": whole.mesh.n_vertices,
                           "negative_K_nodes": int(np.sum(K_node < 0))}}
    out = finish(route, wc.umbilics, wc.chart, grid, wc.chart.surf, wc.chart.curv, eps, extra,
                 start_fn=start_fn, reach=reach,
                 phi_fn=mirror_angles if reach is None else lambda mesh, P, N: reach.mirror_phi(mesh))
    net = out.mesh.meta["net"]
    net["cut_cells"] = max(0, int(round(estimate)) - grid.mesh.n_faces)
    net.update(coverage(out.mesh, surf, reach is not None))
    out.route.whole = whole
    out.route.whole_chart = wc
    return out
