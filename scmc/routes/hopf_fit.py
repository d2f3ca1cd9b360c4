"""The mesh route's check route for a film with an n-fold rotational symmetry (``--hopf-fit``):
the Hopf differential fitted as a symmetric holomorphic polynomial in a conformal parameter
(:mod:`scmc.net.hopf`), the net over the synclastic core around the centre."""

from __future__ import annotations

import numpy as np

from ..errors import SCMCError
from ..net.trace import cone_grid
from ..net.umbilics import Umbilic
from ..solution import Solution
from .steps import check_step_choice, net_step


def generate_hopf_fit(route, finish) -> Solution:
    """The route of :func:`scmc.routes.mesh.generate` with the fitted symmetric holomorphic Hopf
    differential (``finish``: the mesh route's last stage, passed in as on the whole-film route)."""
    from ..net.whole_film import quad_area
    from ..net.hopf import (boundary_symmetry, fitted_boundary_angles, fitted_shape_operators,
                       hopf_core_chart, restrict_grid, symmetric_core_cells)

    surf, cmc, spec, stage = route.surf, route.cmc, route.spec, route.stages.run
    H = cmc.H_mean
    sym = boundary_symmetry(surf)
    if sym is None:
        raise SCMCError(f"{surf.source}: no n-fold rotational symmetry (n >= 3) of the boundary "
                        "found; the Hopf fit needs one to place the umbilic")
    check_step_choice(spec.cells, spec.edge_length, spec.step)
    res = stage("chart_s", f"Hopf differential fitted with {sym.order}-fold symmetry",
                hopf_core_chart, surf, sym, H)
    chart = res.chart
    if chart.info["flipped_faces"]:
        raise SCMCError(f"{surf.source}: the isothermic chart of the fitted Hopf differential "
                        f"folds over ({chart.info['flipped_faces']} triangles reversed)")
    core = chart.surf
    eps = net_step(core, res.info["chart_area_core"], spec.cells, spec.edge_length, spec.step,
                   spec.max_cells)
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
    out = finish(route, umb, chart, grid, core, chart.curv, eps, extra, phi_fn=lambda mesh, P, N: fitted_boundary_angles(mesh, P, N, shape))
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
