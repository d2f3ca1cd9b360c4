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

from dataclasses import replace

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..errors import SCMCError
from .hopf import restrict_grid
from .quadnet import GridNet
from .rounding import commensurate_factor, rounding_offset
from .trace import cone_grid
from .cone_net import WholeFilmChart, whole_film_chart
from .band import BAND_CELLS, WIDE_BAND_CELLS
from .reach import cell_length, kept_cells, refuse_unfitted, wire_reach

CORE_K = 0.05            # kept cells: fitted K ≥ this × H² at their four corners (core only)
ROUNDING_HINT = 0.2      # cells: a net whose umbilics and sides rounding moves farther is told
                         # the largest edge length under which it moves them less
# (band width in cells, rings of cells added around the kept ones): tried in turn while the
# fitted S-CMC leaves a piece of a wire uncovered
REACH_ATTEMPTS = ((BAND_CELLS, 0), (BAND_CELLS, 1), (WIDE_BAND_CELLS, 1))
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


def kept_grid(wc: WholeFilmChart, whole: GridNet, H: float, core_only: bool, source: str,
              rings: int = 0) -> GridNet:
    """The traced grid's cells the S-CMC is made of: its synclastic cells (``core_only``), the
    cells that reach the film (past its wires, and ``rings`` rings more) or all, as one
    connected set of cells."""
    grid = whole
    if core_only:
        keep = synclastic_cells(wc, whole, H)
        if not keep.any():
            raise SCMCError(f"{source}: no cell of step {wc.step:.4g} has K > 0 at its four corners")
        grid = restrict_grid(whole, keep)
    elif wc.band is not None:
        pts = whole.interpolate(wc.chart.surf, wc.chart.surf.vertices)
        grid = restrict_grid(grid, kept_cells(whole, pts, wc.band, cell_length(whole, wc.chart.surf), rings))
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
    past = route.spec.reach_wires and not route.spec.core_only
    wc, whole = _chart_and_grid(route, past, BAND_CELLS)
    if wc.band is not None:
        return _past_wires(route, finish, wc, whole)
    grid = kept_grid(wc, whole, route.cmc.H_mean, route.spec.core_only, route.surf.source)
    out = finish(route, wc.umbilics, wc.chart, grid, wc.chart.surf, wc.chart.curv, wc.step,
                 _net_extra(route, wc, whole), start_fn=_start(wc, grid, route.cmc.H_mean),
                 phi_fn=mirror_angles)
    out.mesh.meta["net"].update(coverage(out.mesh, route.surf, False))
    return _recorded(out, wc, whole, grid)


def _chart_and_grid(route, past: bool, band_cells: float) -> tuple[WholeFilmChart, GridNet]:
    """The whole film's chart (past its fixed wires, with a band ``band_cells`` wide) and its
    traced grid, as two stages."""
    wc = route.stages.run("chart_s", "Hopf differential of the whole film and its isothermic chart"
                          + (", past its fixed wires" if past else ""), whole_film_chart,
                          route.surf, route.curv, route.cmc.H_mean, route.step, past, band_cells)
    whole = route.stages.run("round_s", f"trace the whole film's grid of step {wc.step:.6g}",
                             cone_grid, wc.chart.surf, wc.chart)
    return wc, whole


def _start(wc: WholeFilmChart, grid: GridNet, H: float):
    """``start_fn`` of the mesh route's last stage: the signed small radii of the fitted field
    on ``grid`` (:func:`signed_start`), with the curvature signs of the net's nodes."""
    from ..folds import curvature_signs

    return lambda mesh, points, normals: signed_start(wc, grid, H, curvature_signs(mesh, points, normals)[2])


def _net_extra(route, wc: WholeFilmChart, whole: GridNet) -> dict:
    """The route's entries of ``meta.net``: the Hopf fit, the grid's rounding, the whole net."""
    K_node = 1.0 - node_hopf(wc, whole, route.cmc.H_mean) ** 2
    return {"route": "whole-film" + (" (synclastic core)" if route.spec.core_only else ""),
            "hopf_fit": {"terms": wc.hopf.info["terms"], "residual_rms": wc.hopf.info["residual_rms"],
                         "zeros": [{"order": zr.order, "z": [zr.z.real, zr.z.imag],
                                    "merged_roots": len(zr.roots)} for zr in wc.hopf.zeros],
                         "winding": wc.hopf.info.get("winding", [])},
            "grid_rounding": grid_rounding(wc.chart.info["separations"], route.spec.edge_length)[0],
            "whole_net": {"cells": whole.mesh.n_faces, "vertices": whole.mesh.n_vertices,
                          "negative_K_nodes": int(np.sum(K_node < 0))}}


def _recorded(out, wc: WholeFilmChart, whole: GridNet, grid: GridNet):
    """``out`` with the cells the net lost to the wires in its meta and the chart in its route."""
    estimate = wc.info["chart_area"] / wc.step ** 2
    out.mesh.meta["net"]["cut_cells"] = max(0, int(round(estimate)) - grid.mesh.n_faces)
    out.route.whole = whole
    out.route.whole_chart = wc
    return out


def _past_wires(route, finish, wc: WholeFilmChart, whole: GridNet):
    """``finish`` on the cells kept past the fixed wires, fitted to them and cut at their
    walls. When the fitted S-CMC leaves a piece of a wire uncovered (the fit moved its edge
    inside the wire: at a sharp corner, or by more than the kept margin), it is made again
    with a ring of cells more, then on a band WIDE_BAND_CELLS wide (``meta.net.reach``). A
    wire left above its goal is refused in one line unless the spec allows it."""
    spec, H = route.spec, route.cmc.H_mean
    lenient = replace(route, spec=replace(spec, allow_unfitted=True))
    progress, uncovered, done = route.stages.progress, None, 0
    for band_cells, rings in REACH_ATTEMPTS:
        if uncovered is not None:       # said, and the stages to come counted
            wider = band_cells != wc.band.cells
            progress.again(done + 2 * wider, f"{uncovered}; again " + (
                f"on a band {band_cells:g} cells wide" if wider else f"with {rings} ring(s) of cells more"))
            if wider:
                wc, whole = _chart_and_grid(route, True, band_cells)
        start = progress.count
        grid = kept_grid(wc, whole, H, False, route.surf.source, rings)
        reach = wire_reach(wc.band, grid, cell_length(grid, wc.chart.surf), spec.wire_tol, route.surf.span)
        out = finish(lenient, wc.umbilics, wc.chart, grid, wc.chart.surf, wc.chart.curv, wc.step,
                     _net_extra(route, wc, whole), start_fn=_start(wc, grid, H), reach=reach,
                     phi_fn=lambda mesh, points, normals, reach=reach: reach.mirror_phi(mesh))
        done = progress.count - start
        try:
            covered, uncovered = coverage(out.mesh, route.surf, True), None
            break
        except SCMCError as exc:        # the clipping found a piece of wire over no face
            uncovered = exc
    net = out.mesh.meta["net"]
    if spec.fit_boundary and not spec.allow_unfitted:
        refuse_unfitted(net["wire_fit"], grid_rounding(wc.chart.info["separations"], spec.edge_length)[1])
    if uncovered is not None:
        raise uncovered
    net.update(covered)
    net["reach"] = {"band_cells": band_cells, "rings": rings}
    return _recorded(replace(out, spec=spec), wc, whole, grid)
