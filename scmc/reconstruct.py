"""The S-CMC of a smooth curvature-line net: ODCP → layout on S² → G → M± (Tellier et al.,
AAG 2018, Sec. 4–6), the reconstruction every route of :mod:`scmc.routes` ends in.

Each stage is a function of its own module; this module only chains them and records the
diagnostics in ``meta``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp

from .discrete import Branch, discrete_gauss_map, scmc_mesh
from .errors import SCMCError
from .folds import curvature_signs, face_type_counts, face_types, signed_boundary_angles
from .gauss_map import boundary_angles, initial_radii
from .layout import SphereLayout, layout_on_sphere
from .scmc_mesh import SCMCMesh
from .dirichlet import (solve_odcp_fixed_boundary, solve_signed_odcp_edge_lengths,
                        solve_signed_odcp_fixed_boundary)
from .odcp import ODCPOptions, ODCPResult, Packing, solve_odcp
from .solution import Solution
from .stages import Stages
from .surfaces import CurvatureNet
from .validation import check_scale


def solve_net(net: CurvatureNet, scale: float = 1.0, units: str = "m", branch: Branch = "plus",
              t: float | None = None, options: ODCPOptions = ODCPOptions(),
              stages: Stages | None = None,
              boundary_phi: np.ndarray | None = None,
              held_start: np.ndarray | None = None,
              boundary_lengths: np.ndarray | None = None,
              fit_lengths: Callable[[ODCPResult, Callable[[Packing], bool]], ODCPResult] | None = None
              ) -> Solution:
    """Run the S-CMC construction on a smooth curvature-line net.

    ``t`` defaults to sqrt(1 + q ε²) from the net's Hopf constant. The S-CMC mesh is
    translated so that its centroid is the centroid of the scaled smooth net.
    ``boundary_phi`` replaces the boundary angles read off the net's normals (a net on a
    measured surface may know them better from a fitted shape operator). ``held_start``
    (V + F,) signed small radii ϱ = σ r to start from, whose boundary vertices' values are
    held instead of their angles (:func:`scmc.dirichlet.solve_odcp_fixed_boundary`, and
    :func:`scmc.dirichlet.solve_signed_odcp_fixed_boundary` where a sign is negative) except
    where ``boundary_phi`` is finite; its signs replace those of the smooth Gauss image.
    ``stages`` records the stages' times (and shows their progress); the solution's
    ``timings`` are its record. ``boundary_lengths`` (V,), with a folded ``held_start``: that
    solve is followed by one whose boundary vertices match these sums of their edges' lengths
    instead of holding their radii (:func:`scmc.dirichlet.solve_signed_odcp_edge_lengths`);
    ``fit_lengths(odcp, acceptable)``, when given, then returns the packing of fitted targets
    (:func:`scmc.net.boundary_fit.fit_boundary_lengths`), in the same stage; ``acceptable``
    tells which packings fold only where the surface does.
    """
    check_scale(scale)
    stages = stages or Stages()
    timed = stages.run
    t = net.t if t is None else float(t)
    odcp, sigma_v, sigma_f = _solve_packing(net, t, options, stages, boundary_phi, held_start,
                                            boundary_lengths, fit_lengths)
    packing = odcp.packing
    folded = bool((sigma_v < 0).any() or (sigma_f < 0).any())
    layout = timed("layout_s", "layout on the sphere", layout_on_sphere, net.mesh, packing, net.normals)
    gauss = discrete_gauss_map(layout.vertex_centres, packing.R_vertex)
    if folded:
        _refuse_coincident_rows(net, gauss)
    X, rho, mismatch = timed("mesh_s", f"discrete Gauss map and M{'+' if branch == 'plus' else '-'}",
                             scmc_mesh, net.mesh, gauss, packing, branch, layout.edge_tangents)
    X, deviation = _placed(net, np.asarray(X, float) * scale, scale, branch)
    solver = _solver_figures(odcp, layout, mismatch, options.polish)
    if folded:
        solver["folds"] = _fold_summary(net, packing, sigma_v, sigma_f, _vertex_signs(packing, branch))
    mesh = SCMCMesh(vertices=X, faces=net.mesh.faces.copy(), edges=net.mesh.edges.copy(),
                    family=net.mesh.family.copy(), gauss=np.asarray(gauss, float),
                    sphere_radius=np.asarray(rho, float) * scale,
                    curvature_sign=_vertex_signs(packing, branch),
                    t=t, scale=float(scale), units=units)
    sol = Solution(mesh=mesh, odcp=odcp, layout=layout, source=net.params, branch=branch, t=t,
                   diagnostics={"hopf_q": net.hopf, "solver": solver}, timings=stages.timings, net=net,
                   deviation=None if deviation is None else deviation["per_vertex"],
                   deviation_summary=None if deviation is None else
                   {k: v for k, v in deviation.items() if k not in ("per_vertex", "shift")})
    sol.record_meta()
    return sol


def _solve_packing(net: CurvatureNet, t: float, options: ODCPOptions, stages: Stages,
                   boundary_phi: np.ndarray | None, held_start: np.ndarray | None,
                   boundary_lengths: np.ndarray | None,
                   fit_lengths=None) -> tuple[ODCPResult, np.ndarray, np.ndarray]:
    """The ODCP of the net (see :func:`solve_net` for the boundary conditions) and the node and
    face signs it was solved with; a folded packing whose signs are not the film's is refused."""
    if held_start is not None:
        held_start = np.asarray(held_start, float)
        V = net.mesh.n_vertices
        sigma_v, sigma_f = np.where(held_start[:V] < 0, -1, 1), np.where(held_start[V:] < 0, -1, 1)
    else:
        # Curvature signs from the smooth Gauss image: one sign everywhere keeps the unsigned
        # solve; a patch reaching K < 0 is solved on signed radii through its folds (Sec. 6).
        sigma_v, sigma_f, rho_start = curvature_signs(net.mesh, net.points, net.normals)
    folded = bool((sigma_v < 0).any() or (sigma_f < 0).any())
    label = f"ODCP Newton ({net.mesh.n_vertices + net.mesh.n_faces} unknowns, t = {t:.8g}"
    label += ", through folds" if folded else ""
    if held_start is not None:
        solve = solve_signed_odcp_fixed_boundary if folded else solve_odcp_fixed_boundary
        x0 = held_start if folded else np.abs(held_start)
        odcp = stages.run("odcp_s", label + ", boundary radii held)",
                          lambda: solve(net.mesh, t, x0, options, boundary_phi).require())
        if folded and boundary_lengths is not None:
            held = odcp.packing.signed_all()

            fixed = _fixed_signs(net, sigma_v, np.abs(held_start[:net.mesh.n_vertices]))

            def acceptable(packing: Packing) -> bool:
                return not ((packing.sigma_vertex != sigma_v) & fixed).any()

            def lengths_solve() -> ODCPResult:
                res = solve_signed_odcp_edge_lengths(net.mesh, t, held, boundary_lengths, options,
                                                     boundary_phi).require()
                return res if fit_lengths is None else fit_lengths(res, acceptable)

            odcp = stages.run("odcp_lengths_s", "ODCP with the boundary edges as long as the film's"
                              + (", fitted to the film" if fit_lengths is not None else ""),
                              lengths_solve)
        if folded:
            _refuse_distant_sign_changes(net, odcp.packing, sigma_v, t,
                                         np.abs(held_start[:net.mesh.n_vertices]))
        return odcp, sigma_v, sigma_f
    if folded:
        phi, r_start = signed_boundary_angles(net.mesh, net.points, net.normals), rho_start
    else:
        phi = boundary_angles(net.mesh, net.normals) if boundary_phi is None else boundary_phi
        r_start = initial_radii(net.mesh, net.normals)
    odcp = stages.run("odcp_s", label + ")",
                      lambda: solve_odcp(net.mesh, t, phi, r_start, options, signed=folded).require())
    if folded:
        _refuse_spurious_folds(net, odcp.packing, sigma_v, sigma_f, t)
    return odcp, sigma_v, sigma_f


def _vertex_signs(packing: Packing, branch: Branch) -> np.ndarray:
    """curvature_sign of the file: the packing's σ (or −σ for the minus branch)."""
    sv = packing.sigma_vertex if packing.folded else np.ones(len(packing.r_vertex), np.int64)
    return np.asarray(sv if branch == "plus" else -sv, dtype=np.int64)


def _fold_summary(net: CurvatureNet, packing: Packing, sigma_v: np.ndarray, sigma_f: np.ndarray,
                  signs: np.ndarray) -> dict[str, Any]:
    """Where the solve put the folds: face types, signs that moved from the smooth image's
    (rows beside the parabolic line), and the smallest small radii reached."""
    return {"face_types": face_type_counts(face_types(net.mesh, signs)),
            "vertex_signs_moved": int(np.sum(packing.sigma_vertex != sigma_v)),
            "face_signs_moved": int(np.sum(packing.sigma_face != sigma_f)),
            "min_r_vertex": float(np.min(packing.r_vertex)),
            "min_r_face": float(np.min(packing.r_face))}


def _fold_count(mesh, sigma_v: np.ndarray, sigma_f: np.ndarray) -> tuple[int, int]:
    """Edges whose two vertices, and edges whose two faces, have opposite signs."""
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    twin = mesh.twin
    inner = np.nonzero(twin >= 0)[0]
    fa, fb = inner // 4, twin[inner] // 4
    return int(np.sum(sigma_v[a] != sigma_v[b])), int(np.sum(sigma_f[fa] != sigma_f[fb]) // 2)


def _refuse_spurious_folds(net: CurvatureNet, packing: Packing, sigma_v: np.ndarray,
                           sigma_f: np.ndarray, t: float) -> None:
    """The signed solve lets a small radius pass through zero, so a t too large for the net
    no longer collapses: the packing folds where the surface does not. A fold may move by a
    row next to a parabolic line, never appear: refuse a packing with more sign changes."""
    smooth = _fold_count(net.mesh, sigma_v, sigma_f)
    solved = _fold_count(net.mesh, packing.sigma_vertex, packing.sigma_face)
    if solved != smooth:
        raise SCMCError(
            f"t = {t:.8g} makes the packing fold where the surface does not ({solved[0]} edges "
            f"with a curvature sign change instead of {smooth[0]}): t is outside the range of "
            f"this net; use t closer to sqrt(1 + q step²) = {net.t:.8g}")


FOLD_RINGS = 2     # a measured net's fold may move by this many rows of nodes
FOLD_SMALL = 0.25  # or anywhere its starting small radius is below this × the median


def _fixed_signs(net: CurvatureNet, sigma_v: np.ndarray, start_radius: np.ndarray) -> np.ndarray:
    """(V,) the nodes whose sign may not change: farther than FOLD_RINGS rows from every node
    of the other starting sign, and with a starting small radius not itself near zero (below
    FOLD_SMALL of the median: a parabolic point touching a wire)."""
    mesh = net.mesh
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    A = sp.coo_matrix((np.ones(len(a)), (a, b)), shape=(mesh.n_vertices,) * 2)
    A = (A + A.T + sp.identity(mesh.n_vertices)).tocsr()
    near = (sigma_v < 0).astype(float)
    far = (sigma_v > 0).astype(float)
    for _ in range(FOLD_RINGS):
        near, far = A @ near, A @ far
    return ~np.where(sigma_v > 0, near > 0, far > 0) & (start_radius > FOLD_SMALL * np.median(start_radius))


def _refuse_distant_sign_changes(net: CurvatureNet, packing: Packing, sigma_v: np.ndarray,
                                 t: float, start_radius: np.ndarray) -> None:
    """On a measured net the start's parabolic line is only known to a row or two, so the
    packing's folds may differ from it there, and their count with them; a sign change of a
    node whose sign is fixed (:func:`_fixed_signs`) is a fold where the surface has none."""
    lone = (packing.sigma_vertex != sigma_v) & _fixed_signs(net, sigma_v, start_radius)
    if lone.any():
        v = int(np.argmax(lone))
        x, y, z = net.points[v]
        raise SCMCError(
            f"t = {t:.8g} makes the packing fold where the surface does not (node {v} at "
            f"({x:.4g}, {y:.4g}, {z:.4g}), {FOLD_RINGS}+ rows from the parabolic line, changed "
            f"its curvature sign): use t closer to sqrt(1 + q step²) = {net.t:.8g}")


# Family-2 G edges shorter than this fraction of the mean G edge make a degenerate fold:
# their direction is known to ~1e-16 / length only, and the invariants hold to 1e-9.
COINCIDENT_ROWS = 1e-8


def _refuse_coincident_rows(net: CurvatureNet, gauss: np.ndarray) -> None:
    """A face row exactly on the parabolic line is the one degenerate fold: the vertex rows
    beside it meet on the sphere (ϱ_f = 0), G's family-2 edges there have no length and the
    file could not be verified. Refuse it, saying where, before M is built."""
    a, b = net.mesh.edges[:, 0], net.mesh.edges[:, 1]
    lens = np.linalg.norm(np.asarray(gauss[b] - gauss[a], float), axis=1)
    fam2 = np.nonzero(net.mesh.family == 2)[0]
    rel = lens[fam2] / lens.mean()
    if rel.min() < COINCIDENT_ROWS:
        e = int(fam2[np.argmin(rel)])
        mid = 0.5 * (net.points[a[e]] + net.points[b[e]])
        raise SCMCError(
            f"a row of faces lies on the parabolic line (K = 0) at ({mid[0]:.4g}, {mid[1]:.4g}, "
            f"{mid[2]:.4g}): the vertex rows beside it coincide on the sphere (G edge "
            f"{rel.min():.1e} of the mean); move the patch by a fraction of a step or change the step")


def _placed(net: CurvatureNet, X: np.ndarray, scale: float,
            branch: Branch) -> tuple[np.ndarray, dict[str, Any] | None]:
    """M moved onto its smooth counterpart, and its deviation from it where that is known.

    The counterpart is the surface itself for M+, and for M− the point reflection of the
    parallel surface f − n (M− is a translate of −(M+ − G), Prop. 3), which for an unduloid is
    the neck region of the same surface. The centroids are matched, then the best translation
    found by :func:`_deviation` is applied: the file is where it fits.
    """
    smooth = net.points if branch == "plus" else net.minus_points
    if smooth is None:
        smooth = -(net.points - net.normals)
    X = X + ((smooth * scale).mean(axis=0) - X.mean(axis=0))
    deviation = _deviation(net, X, scale) if branch == "plus" or net.minus_points is not None else None
    if deviation is not None:
        X += deviation["shift"]
    return X, deviation


def _solver_figures(odcp: ODCPResult, layout: SphereLayout, mismatch: float,
                    polished: bool) -> dict[str, Any]:
    """The ``solver`` entry of ``meta``: Newton history, layout and edge closure."""
    return {"iterations": odcp.iterations, "residual": odcp.residual_history[-2]
            if polished else odcp.residual,
            "residual_polished": odcp.residual if polished else None,
            "residual_history": odcp.residual_history, "line_search_steps": odcp.step_history,
            "layout_closure": layout.closure, "layout_frame_closure": layout.frame_closure,
            "alignment_rms": layout.alignment_rms, "edge_closure": mismatch}


def _deviation(net: CurvatureNet, X: np.ndarray, scale: float) -> dict[str, Any] | None:
    """Distance of the S-CMC vertices to the smooth surface, after the best translation.

    The translation is found by Gauss–Newton on the point-to-surface distances (3 unknowns,
    gradient = unit vector from the closest point), from the centroid match; figures are
    also given relative to the patch span.
    """
    if net.closest is None:
        return None
    P = X / scale
    shift = np.zeros(3)
    for _ in range(4):
        d, foot = net.closest(P + shift)
        grad = (P + shift - foot) / np.maximum(d, 1e-300)[:, None]
        step, *_ = np.linalg.lstsq(grad, -d, rcond=None)
        shift += step
    d, _ = net.closest(P + shift)
    span = float(np.ptp(net.points, axis=0).max())
    return {"max": float(d.max() * scale), "rms": float(np.sqrt(np.mean(d ** 2)) * scale),
            "max_over_span": float(d.max() / span), "span": span * scale,
            "per_vertex": d * scale, "shift": shift * scale}
