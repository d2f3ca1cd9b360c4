"""S-CMC n-noids (the trinoid of the paper's Figure 1) from a symmetric fundamental piece.

The piece (:mod:`scmc.surfaces.noid_piece`) is solved with planar-end boundary conditions
(:mod:`scmc.planar_boundary`), turned into M+ (Sec. 5) and reflected by its symmetry group
(:mod:`scmc.symmetry`) into the whole surface.

Kept as one module: the synclastic solve and the path through the folds close the same piece
with the same conditions, and the route's figures describe both.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..planar_boundary import BoundaryResult, ExtraConditions, PlanarBoundary, solve_planar_boundaries
from ..discrete import discrete_gauss_map, scmc_mesh
from ..errors import SCMCError
from ..folds import face_type_counts, face_types
from ..gauss_map import boundary_angles, initial_radii
from ..layout import SphereLayout
from ..scmc_mesh import SCMCMesh
from ..odcp import Packing, check_t
from ..progress import Progress
from ..solution import Solution
from ..stages import Stages
from ..surfaces.noid_piece import MIN_END_ANGLE, NoidPiece, noid_piece
from ..symmetry import Assembled, assemble, dihedral_group
from .options import Options


STAGES = 2                  # the piece's ODCP, the whole surface


@dataclass(frozen=True)
class NoidSpec:
    """An n-noid of ``ends`` ends (a trinoid for 3) on a fundamental piece of ``cells`` =
    (M, K) cells, M along the leg and K around the end.

    ``end_angle`` ψ (degrees) of the planar ends, or None: 30° unless ``Options.t`` is given
    (then ψ is solved for) or the ends are tilted by ``end_tilt`` (degrees; both solved for).
    ``half`` keeps the part above the equator (untilted ends): a dome standing on z = 0 with
    one valence-2n node at its top. ``folds``: follow the family of pieces (t solved) from
    the synclastic one near t = 1 to the given end angle on signed radii (Sec. 6,
    :func:`solve_noid_through_folds`): past the synclastic range the legs cross a parabolic
    line and the ends lie in anticlastic necks.
    """

    ends: int = 3
    cells: tuple[int, int] = (8, 16)
    end_angle: float | None = None
    end_tilt: float = 0.0
    half: bool = False
    folds: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "cells", tuple(self.cells))


@dataclass
class NoidDiagnostics:
    """What the n-noid route keeps besides the mesh."""

    boundary: BoundaryResult               # the planar-boundary solve of the piece
    piece: NoidPiece                       # the fundamental piece
    piece_vertices: np.ndarray             # M of the piece at H = 1
    symmetry: list[np.ndarray]             # the copies of the piece (the dihedral group)


def generate(spec: NoidSpec, options: Options = Options(), progress: Progress | None = None) -> Solution:
    """S-CMC n-noid assembled from its fundamental piece (always M+).

    The piece (see :mod:`scmc.surfaces.noid_piece`) has mirror sides at azimuths 0 and π/n and
    one planar end. Unknowns beyond the radii: the boundary angles along the end (planarity,
    G · a = cos ψ) and one more, which closes the piece (the far umbilic must land on the
    south pole so that the two mirror planes generate the dihedral group): t when the end
    angle ψ is given, ψ when t is given.
    """
    n_ends, cells, end_tilt, t, half, folds = (spec.ends, spec.cells, spec.end_tilt, options.t,
                                               spec.half, spec.folds)
    end_angle = spec.end_angle
    if end_angle is None and t is None and end_tilt == 0.0:
        end_angle = 30.0        # the default end angle (tilted ends solve for theirs)
    _check_options(cells, end_angle, end_tilt, t, half)
    if folds:
        _check_fold_options(n_ends, end_angle, end_tilt, t)
    stages = Stages(progress)
    with stages.total():
        piece = noid_piece(n_ends, cells, np.radians(_start_angle(n_ends) if folds else
                                                      30.0 if end_angle is None else end_angle),
                           np.radians(end_tilt))
        phi = _mirror_boundary_angles(piece)
        tilted = end_tilt != 0.0
        if tilted and (end_angle is not None or t is not None):
            raise SCMCError("with tilted ends both t and the end angle are solved for; give neither")
        mesh = piece.mesh
        with stages.stage("odcp_s", f"ODCP with planar ends ({mesh.n_vertices + mesh.n_faces} "
                                    f"unknowns + {len(piece.sides['end']) + 1} boundary unknowns"
                                    f"{', through folds' if folds else ''})"):
            closes = _closing_conditions(piece, tilted)
            br = (solve_noid_through_folds(piece, phi, closes, np.radians(end_angle)) if folds else
                  _solve_noid_piece(piece, phi, closes, t, tilted))
        with stages.stage("assemble_s", f"M+ and {2 * n_ends} symmetric copies"):
            X, G, rho, mismatch = _piece_surface(piece, br.odcp.packing, br.layout)
            full = _whole_surface(piece, X, G, rho, options.scale, half)
    out = SCMCMesh(vertices=full.vertices, faces=full.faces, edges=full.edges, family=full.family,
                   gauss=full.gauss, sphere_radius=full.sphere_radius,
                   curvature_sign=_assembled_signs(br.odcp.packing, full), t=br.t,
                   scale=float(options.scale), units=options.units.value)
    solver = _solver_figures(br, mismatch, full.seam_mismatch)
    if folds:
        solver["folds"] = _fold_figures(piece, br, out)
    sol = Solution(mesh=out, odcp=br.odcp, layout=br.layout,
                   source=_source(piece, br, end_tilt, t, half, folds),
                   branch="plus", t=br.t, timings=stages.timings, spec=spec,
                   route=NoidDiagnostics(boundary=br, piece=piece, piece_vertices=X,
                                         symmetry=dihedral_group(n_ends)),
                   diagnostics={"solver": solver, "end_planes": _end_planes(piece, full, half)})
    sol.record_meta()
    return sol


def _check_options(cells: tuple[int, int], end_angle: float | None, end_tilt: float, t: float | None,
                   half: bool) -> None:
    if half and (end_tilt != 0.0 or cells[1] % 2):
        raise SCMCError("--half needs untilted ends and an even number of cells K around the ends")
    if end_tilt == 0.0 and (end_angle is None) == (t is None):
        raise SCMCError("give exactly one of the end angle and t (the other is solved for)")
    if t is not None:
        check_t(t)


# Through folds: the family of pieces is followed from t = FOLD_START_T (near the orthogonal
# circle pattern, where Newton from the harmonic start converges) in steps of the end angle of at
# most FOLD_STEP_DEG (halved where a step fails, down to FOLD_MIN_STEP_DEG), each warm-started
# by a secant predictor on (targets, t, ϱ).
FOLD_START_T = 1.0001
FOLD_STEP_DEG = 2.0
FOLD_MIN_STEP_DEG = 0.25
MAX_FOLD_END_ANGLE_DEG = 120.0


def _start_angle(n_ends: int) -> float:
    """Start value (degrees) of the end angle for the synclastic solve that begins a fold path."""
    return min(30.0, 90.0 / n_ends)


def _check_fold_options(n_ends: int, end_angle: float | None, end_tilt: float, t: float | None) -> None:
    if end_tilt != 0.0 or t is not None or end_angle is None:
        raise SCMCError("through folds the end angle is given and t is solved for: give --end-angle, "
                        "not --t, and no tilt")
    if not (np.degrees(MIN_END_ANGLE) <= end_angle <= MAX_FOLD_END_ANGLE_DEG):
        raise SCMCError(f"end angle through folds must lie in [{np.degrees(MIN_END_ANGLE):g}, "
                        f"{MAX_FOLD_END_ANGLE_DEG:g}] degrees, got {end_angle:.4g}")


def solve_noid_through_folds(piece: NoidPiece, phi: np.ndarray, closes: ExtraConditions,
                             end_angle: float) -> BoundaryResult:
    """The piece with end angle ψ (radians) and t solved, on signed radii (Sec. 6).

    No smooth n-noid is known in closed form, so the signs cannot come from a smooth Gauss
    image: the path starts at t = FOLD_START_T (ψ solved) from the harmonic start, all signs
    +1, and follows the one-parameter family in ψ. Where the packing reaches a
    parabolic line a small radius passes through zero and changes sign (an output of Newton,
    :mod:`scmc.odcp`); the end vertices' unknowns are the signed right-hand sides, which stay
    continuous where a corner's Φ turns over (:func:`scmc.odcp.solve_signed_odcp`).
    """
    try:
        first = solve_planar_boundaries(piece.mesh, FOLD_START_T, phi, _end_plane(piece, piece.end_offset),
                                        initial_radii(piece.mesh, piece.start_normals),
                                        root=piece.corners["U_top"], extra=closes, n_extra=1,
                                        free_offsets=True, signed=True)
    except SCMCError as exc:
        raise _no_noid(piece, f"t = {FOLD_START_T:g} through folds", exc,
                       "try other cells") from None
    psi0 = float(np.arccos(np.clip(first.offsets[0], -1.0, 1.0)))
    path = [(psi0, first.signed_targets, first.t, first.odcp.packing.signed_all())]
    outer, inner = first.outer_iterations, list(first.inner_iterations)
    # Equal steps of at most FOLD_STEP_DEG; a failed step is retried at half the length.
    full = (end_angle - psi0) / max(1, int(np.ceil(abs(np.degrees(end_angle - psi0)) / FOLD_STEP_DEG)))
    step, steps, br = full, 0, first
    while path[-1][0] != end_angle:
        psi = end_angle if abs(end_angle - path[-1][0]) <= abs(step) * (1 + 1e-9) else path[-1][0] + step
        rhs, t, x = _predicted(path, psi)
        try:
            br = solve_planar_boundaries(piece.mesh, t, phi, _end_plane(piece, float(np.cos(psi))), x,
                                         root=piece.corners["U_top"], extra=closes, n_extra=1,
                                         free_t=True, signed=True, signed_targets=rhs)
        except SCMCError as exc:
            # Where a fold line crosses a row of nodes the family bends sharply: halve the
            # step (the secant predictor is then closer), down to FOLD_MIN_STEP_DEG.
            if abs(step) > np.radians(FOLD_MIN_STEP_DEG) * 1.5:
                step /= 2
                continue
            raise _no_noid(piece, f"end angle {np.degrees(end_angle):.4g}° through folds", exc,
                           f"the family was followed from {np.degrees(psi0):.4g}° to "
                           f"{np.degrees(path[-1][0]):.4g}°; try an end angle in that range or "
                           "other cells") from None
        path.append((float(psi), br.signed_targets, br.t, br.odcp.packing.signed_all()))
        outer += br.outer_iterations
        inner += br.inner_iterations
        steps += 1
        step = np.sign(full) * min(abs(full), 2 * abs(step))
    br.continuation = {"steps": steps, "start_end_angle_deg": float(np.degrees(psi0)),
                       "outer_iterations": outer, "inner_iterations": inner}
    return br


def _predicted(path: list[tuple], psi: float) -> tuple[np.ndarray, float, np.ndarray]:
    """Secant predictor of (signed targets, t, ϱ) at ψ from the last two points of the path."""
    if len(path) < 2:
        return path[-1][1], path[-1][2], path[-1][3]
    (p1, rhs1, t1, x1), (p0, rhs0, t0, x0) = path[-1], path[-2]
    w = (psi - p1) / (p1 - p0)
    return rhs1 + w * (rhs1 - rhs0), t1 + w * (t1 - t0), x1 + w * (x1 - x0)


def _assembled_signs(packing: Packing, full: Assembled) -> np.ndarray:
    """curvature_sign of the assembled surface: each copy carries the piece's σ (the group's
    maps are isometries, so they keep the sign of K)."""
    sign = np.ones(len(full.vertices), np.int64)
    if packing.folded:
        for copy in full.copy_of_vertex:
            kept = copy >= 0
            sign[copy[kept]] = packing.sigma_vertex[kept]
    return sign


def _fold_figures(piece: NoidPiece, br: BoundaryResult, mesh: SCMCMesh) -> dict[str, Any]:
    """Where the family put the folds: face types of the piece and the assembled surface,
    the smallest small radii, and the continuation's cost."""
    p = br.odcp.packing
    return {"face_types_piece": face_type_counts(face_types(piece.mesh, p.sigma_vertex)),
            "face_types": face_type_counts(face_types(mesh.combinatorics, mesh.curvature_sign)),
            "anticlastic_vertices_piece": int(np.sum(p.sigma_vertex < 0)),
            "min_r_vertex": float(np.min(p.r_vertex)), "min_r_face": float(np.min(p.r_face)),
            **(br.continuation or {})}


def _mirror_boundary_angles(piece: NoidPiece) -> np.ndarray:
    """Φ of the start, with Φ = π along the mirror sides and π/n at the two umbilic corners
    (two mirrors meeting at π/n); the end's angles are unknowns of the boundary solve."""
    phi = boundary_angles(piece.mesh, piece.start_normals)
    for side in ("mirror0_top", "mirror0_bottom", "mirror1"):
        phi[piece.sides[side][1:-1]] = np.pi
    phi[[piece.corners["U_top"], piece.corners["U_bot"]]] = np.pi / piece.n_ends
    return phi


def _closing_conditions(piece: NoidPiece, tilted: bool) -> ExtraConditions:
    """The conditions that close the piece into the symmetric surface (one, two if tilted)."""
    n_ends = piece.n_ends
    h = np.array([np.cos(np.pi / n_ends), np.sin(np.pi / n_ends), 0.0])
    U_bot, U_top = piece.corners["U_bot"], piece.corners["U_top"]

    def closes(layout: SphereLayout, packing: Packing) -> np.ndarray:
        # U_bot runs down the mirror at azimuth π/n; its horizontal offset vanishes at the pole.
        out = [layout.vertex_centres[U_bot] @ h.astype(layout.vertex_centres.dtype)]
        if tilted:
            # Without the equator's symmetry the two halves of the azimuth-0 mirror side need
            # not lie in one plane of M: require it (y of both umbilics equal).
            G = discrete_gauss_map(layout.vertex_centres, packing.R_vertex)
            X, _, _ = scmc_mesh(piece.mesh, G, packing, "plus")
            out.append(X[U_bot, 1] - X[U_top, 1])
        return np.array(out)

    return closes


def _piece_surface(piece: NoidPiece, packing: Packing,
                   layout: SphereLayout) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """M+ of the solved piece at H = 1 placed on the symmetry axis, its G and ρ, and its edge
    closure mismatch."""
    G = discrete_gauss_map(layout.vertex_centres, packing.R_vertex)
    X, rho, mismatch = scmc_mesh(piece.mesh, G, packing, "plus", layout.edge_tangents)
    return _onto_axis(X, piece), G, rho, mismatch


def _whole_surface(piece: NoidPiece, X: np.ndarray, G: np.ndarray, rho: np.ndarray, scale: float,
                   half: bool) -> Assembled:
    """The piece's copies under the dihedral group, seams merged (the upper half if ``half``)."""
    mesh = piece.mesh
    span = float(np.ptp(X.astype(float), axis=0).max())
    faces, edges, family = mesh.faces, mesh.edges, mesh.family
    if half:
        faces, edges, family, _ = _upper_half(piece, X)
    full = assemble(X.astype(float) * scale, G.astype(float), rho.astype(float) * scale, faces,
                    edges, family, dihedral_group(piece.n_ends), tol=1e-7 * span * scale)
    return _compact(full) if half else full   # half: drop the copies' unused lower vertices


def _source(piece: NoidPiece, br: BoundaryResult, end_tilt: float, t: float | None,
            half: bool, folds: bool = False) -> dict[str, Any]:
    n_ends, mesh = piece.n_ends, piece.mesh
    return {"surface": "trinoid" if n_ends == 3 else f"{n_ends}-noid", "n_ends": n_ends,
            "cells": list(piece.cells), "end_tilt_deg": end_tilt,
            "end_angle_deg": float(np.degrees(np.arccos(np.clip(br.offsets[0], -1, 1)))),
            "solved_for": ("t and end_angle" if end_tilt else "t" if t is None else "end_angle"),
            "half": half, **({"through_folds": True} if folds else {}),
            "fundamental_piece": {"vertices": mesh.n_vertices, "faces": mesh.n_faces,
                                  "copies": 2 * n_ends}}


def _solver_figures(br: BoundaryResult, mismatch: float, seam_mismatch: float) -> dict[str, Any]:
    return {"outer_iterations": br.outer_iterations,
            "outer_residual_history": br.outer_residual_history,
            "inner_iterations": br.inner_iterations,
            "iterations": br.inner_iterations[0],
            "residual": br.odcp.residual_history[-2], "residual_polished": br.odcp.residual,
            "layout_closure": br.layout.closure, "edge_closure": mismatch,
            "seam_mismatch": seam_mismatch}


def _end_planes(piece: NoidPiece, full: Assembled, half: bool) -> list[dict[str, Any]]:
    """Normal and offset of each end's plane in the assembled surface."""
    a = piece.end_normal
    end_side = piece.sides["end"][: piece.cells[1] // 2 + 1] if half else piece.sides["end"]
    ends = full.copy_of_vertex[:, end_side]
    group = dihedral_group(piece.n_ends)
    return [{"normal": (g @ a).tolist(), "offset": float(np.mean(full.vertices[e] @ (g @ a)))}
            for g, e in zip(group[:piece.n_ends], ends[:piece.n_ends])]


def _solve_noid_piece(piece: NoidPiece, phi: np.ndarray, closes: ExtraConditions, t: float | None,
                      tilted: bool) -> BoundaryResult:
    """Boundary solve of the piece: t and ψ both free (tilted ends), t free (ψ given), or ψ
    free (t given)."""
    if tilted:      # both t and ψ solved: start from the untilted solution's t
        return _solve_with_free_t(piece, phi, closes, 2, True, "this end tilt",
                                  "try a smaller tilt or other cells")
    if t is None:   # ψ given, t solved
        return _solve_with_free_t(piece, phi, closes, 1, False,
                                  f"end angle {np.degrees(np.arccos(piece.end_offset)):.4g}°",
                                  "try --t instead, or change the end angle or the cells")
    return _solve_at_t(piece, phi, closes, t)


def _end_plane(piece: NoidPiece, offset: float) -> list[PlanarBoundary]:
    return [PlanarBoundary(piece.sides["end"], piece.end_normal, offset)]


def _no_noid(piece: NoidPiece, condition: str, reason: Exception | None, hint: str) -> SCMCError:
    return SCMCError(f"no S-CMC {piece.n_ends}-noid with {condition} on {piece.cells[0]} x "
                     f"{piece.cells[1]} cells ({reason}); {hint}")


def _solve_with_free_t(piece: NoidPiece, phi: np.ndarray, closes: ExtraConditions, n_extra: int,
                       free_offsets: bool, condition: str, hint: str) -> BoundaryResult:
    """t solved (and the end plane's offset if ``free_offsets``), starting from t = 1.0005."""
    try:
        return solve_planar_boundaries(piece.mesh, 1.0005, phi, _end_plane(piece, piece.end_offset),
                                       initial_radii(piece.mesh, piece.start_normals),
                                       root=piece.corners["U_top"], extra=closes, n_extra=n_extra,
                                       free_t=True, free_offsets=free_offsets)
    except SCMCError as exc:
        raise _no_noid(piece, condition, exc, hint) from None


def _solve_at_t(piece: NoidPiece, phi: np.ndarray, closes: ExtraConditions, t: float) -> BoundaryResult:
    """ψ solved for the given t; when the direct solve fails, continuation from t ≈ 1 (near
    the orthogonal circle pattern every packing of the net exists)."""
    steps = [t] if t - 1.0 < 2e-4 else [1.0 + (t - 1.0) * f for f in (0.05, 0.25, 0.5, 0.75, 1.0)]
    r0 = initial_radii(piece.mesh, piece.start_normals)
    last: Exception | None = None
    for attempt in ([t], steps):
        phi_k, r_k, off_k = phi, r0, piece.end_offset
        try:
            for t_k in attempt:
                br = solve_planar_boundaries(piece.mesh, t_k, phi_k, _end_plane(piece, off_k), r_k,
                                             root=piece.corners["U_top"], extra=closes, n_extra=1,
                                             free_offsets=True)
                phi_k, off_k = br.boundary_angles, float(br.offsets[0])
                r_k = br.odcp.packing.r_all
            return br
        except SCMCError as exc:
            last = exc
    raise _no_noid(piece, f"t = {t:.8g}", last, "try a t closer to 1 or other cells") from None


def _upper_half(piece: NoidPiece, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Faces and edges of the piece with j ≤ K/2 (above the equator); checks that the
    equator row lies in z = 0, as the z-mirror symmetry of an untilted piece requires."""
    m, k = piece.cells
    j = np.arange((m + 1) * (k + 1)) % (k + 1)
    keep = j <= k // 2
    equator = np.nonzero(j == k // 2)[0]
    span = float(np.ptp(X.astype(float), axis=0).max())
    if np.abs(X[equator, 2].astype(float)).max() > 1e-9 * span:
        raise SCMCError("the equator row of the piece is not in z = 0; cannot cut the half")
    mesh = piece.mesh
    faces = mesh.faces[np.all(keep[mesh.faces], axis=1)]
    emask = np.all(keep[mesh.edges], axis=1)
    return faces, mesh.edges[emask], mesh.family[emask], equator


def _compact(full: Assembled) -> Assembled:
    """Remove vertices that no face uses and renumber."""
    used = np.zeros(len(full.vertices), bool)
    used[full.faces.ravel()] = True
    new = np.cumsum(used) - 1
    full.copy_of_vertex = np.where(used[full.copy_of_vertex], new[full.copy_of_vertex], -1)
    full.vertices, full.gauss = full.vertices[used], full.gauss[used]
    full.sphere_radius = full.sphere_radius[used]
    full.faces, full.edges = new[full.faces], new[full.edges]
    return full


def _onto_axis(X: np.ndarray, piece: NoidPiece) -> np.ndarray:
    """Translate the piece so both mirror planes contain the z-axis and the umbilics are
    symmetric about z = 0."""
    n0, n1 = piece.mirror_normals
    d0 = float(np.mean(X[piece.sides["mirror0_top"]] @ n0.astype(X.dtype)))
    d1 = float(np.mean(X[piece.sides["mirror1"]] @ n1.astype(X.dtype)))
    # Solve n0·δ = −d0, n1·δ = −d1 in the horizontal plane.
    A = np.array([n0[:2], n1[:2]])
    dxy = np.linalg.solve(A, [-d0, -d1])
    z = 0.5 * float(X[piece.corners["U_top"], 2] + X[piece.corners["U_bot"], 2])
    return X + np.array([dxy[0], dxy[1], -z], dtype=X.dtype)


def write_preview(sol: Solution, path: str | os.PathLike) -> None:
    """The assembled n-noid and its whole circle packing (the piece's, mapped by the group)."""
    from ..preview import write_mesh_preview

    group, lay, br = sol.route.symmetry, sol.layout, sol.route.boundary
    whole = replace(lay, vertex_centres=np.concatenate([lay.vertex_centres.astype(float) @ g.T for g in group]),
                    face_centres=np.concatenate([lay.face_centres.astype(float) @ g.T for g in group]))
    write_mesh_preview(sol.mesh, whole, sol.odcp.packing.tiled(len(group)), path,
                       view=np.array([0.45, 0.35, 0.82]), view3d=(22.0, 35.0),
                       packing_note=f" ({len(group)} copies of the piece)",
                       solver_note=f"Newton {br.inner_iterations[0]} it., {br.outer_iterations} "
                                   "boundary it.")
