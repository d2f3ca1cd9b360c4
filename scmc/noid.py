"""S-CMC n-noids (the trinoid of the paper's Figure 1) from a symmetric fundamental piece.

The piece (:mod:`scmc.surfaces.noid`) is solved with planar-end boundary conditions
(:mod:`scmc.boundary`), turned into M+ (Sec. 5) and reflected by its symmetry group
(:mod:`scmc.symmetry`) into the whole surface.
"""

from __future__ import annotations

import os
import time
from dataclasses import replace
from typing import Any

import numpy as np

from .boundary import BoundaryResult, ExtraConditions, PlanarBoundary, solve_planar_boundaries
from .discrete import discrete_gauss_map, scmc_mesh
from .errors import SCMCError
from .gauss_map import boundary_angles, initial_radii
from .layout import SphereLayout
from .model import SCMCMesh
from .odcp import Packing
from .pipeline import check_scale, checked_output, write_mesh_outputs
from .progress import Progress
from .solution import Solution
from .surfaces.noid import NoidPiece, noid_piece
from .symmetry import Assembled, assemble, dihedral_group


def generate_noid(n_ends: int = 3, cells: tuple[int, int] = (8, 16), end_angle: float | None = 30.0,
                  end_tilt: float = 0.0, t: float | None = None, scale: float = 1.0, units: str = "m",
                  half: bool = False, progress: Progress | None = None) -> tuple[SCMCMesh, Solution]:
    """S-CMC n-noid (trinoid for n = 3) assembled from its fundamental piece.

    The piece (see :mod:`scmc.surfaces.noid`) has mirror sides at azimuths 0 and π/n and one
    planar end. Unknowns beyond the radii: the boundary angles along the end (planarity,
    G · a = cos ψ) and one more, which closes the piece (the far umbilic must land on the
    south pole so that the two mirror planes generate the dihedral group): t when the end
    angle ψ is given, ψ when t is given (exactly one of ``end_angle`` and ``t``). Degrees.
    ``half`` keeps the part above the equator (a mirror plane for untilted ends): a dome
    standing on the plane z = 0 with one valence-2n node at its top.
    """
    _check_options(cells, end_angle, end_tilt, t, scale, half)
    progress = progress or Progress(3, enabled=False)
    timings: dict[str, float] = {}
    start = time.perf_counter()
    if end_tilt != 0.0 and end_angle == 30.0 and t is None:
        end_angle = None        # the default end angle does not apply to tilted ends
    piece = noid_piece(n_ends, cells, np.radians(30.0 if end_angle is None else end_angle),
                       np.radians(end_tilt))
    phi = _mirror_boundary_angles(piece)
    tilted = end_tilt != 0.0
    if tilted and (end_angle is not None or t is not None):
        raise SCMCError("with tilted ends both t and the end angle are solved for; give neither")
    mesh = piece.mesh
    with progress.stage(f"ODCP with planar ends ({mesh.n_vertices + mesh.n_faces} unknowns + "
                        f"{len(piece.sides['end']) + 1} boundary unknowns)"):
        t0 = time.perf_counter()
        br = _solve_noid_piece(piece, phi, _closing_conditions(piece, tilted), t, tilted)
        timings["odcp_s"] = time.perf_counter() - t0
    with progress.stage(f"M+ and {2 * n_ends} symmetric copies"):
        t0 = time.perf_counter()
        X, G, rho, mismatch = _piece_surface(piece, br.odcp.packing, br.layout)
        full = _whole_surface(piece, X, G, rho, scale, half)
        timings["assemble_s"] = time.perf_counter() - t0
    timings["total_s"] = time.perf_counter() - start
    out = SCMCMesh(vertices=full.vertices, faces=full.faces, edges=full.edges, family=full.family,
                   gauss=full.gauss, sphere_radius=full.sphere_radius,
                   curvature_sign=np.ones(len(full.vertices), np.int64), t=br.t, scale=float(scale),
                   units=units)
    sol = Solution(mesh=out, odcp=br.odcp, layout=br.layout, source=_source(piece, br, end_tilt, t, half),
                   branch="plus", t=br.t, timings=timings, boundary=br, piece=piece, piece_vertices=X,
                   symmetry=dihedral_group(n_ends),
                   diagnostics={"solver": _solver_figures(br, mismatch, full.seam_mismatch),
                                "end_planes": _end_planes(piece, full, half)})
    return sol.record_meta(), sol


def _check_options(cells: tuple[int, int], end_angle: float | None, end_tilt: float, t: float | None,
                   scale: float, half: bool) -> None:
    if half and (end_tilt != 0.0 or cells[1] % 2):
        raise SCMCError("--half needs untilted ends and an even number of cells K around the ends")
    if end_tilt == 0.0 and (end_angle is None) == (t is None):
        raise SCMCError("give exactly one of the end angle and t (the other is solved for)")
    check_scale(scale)
    if t is not None and not (np.isfinite(t) and t >= 1.0):
        raise SCMCError(f"t must be a finite number ≥ 1, got {t}")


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
    X, rho, mismatch = scmc_mesh(piece.mesh, G, packing, "plus")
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
            half: bool) -> dict[str, Any]:
    n_ends, mesh = piece.n_ends, piece.mesh
    return {"surface": "trinoid" if n_ends == 3 else f"{n_ends}-noid", "n_ends": n_ends,
            "cells": list(piece.cells), "end_tilt_deg": end_tilt,
            "end_angle_deg": float(np.degrees(np.arccos(np.clip(br.offsets[0], -1, 1)))),
            "solved_for": ("t and end_angle" if end_tilt else "t" if t is None else "end_angle"),
            "half": half,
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


def write_noid_preview(sol: Solution, path: str | os.PathLike) -> None:
    """The assembled n-noid and its whole circle packing (the piece's, mapped by the group)."""
    from .preview import write_mesh_preview

    group, lay, br = sol.symmetry, sol.layout, sol.boundary
    whole = replace(lay, vertex_centres=np.concatenate([lay.vertex_centres.astype(float) @ g.T for g in group]),
                    face_centres=np.concatenate([lay.face_centres.astype(float) @ g.T for g in group]))
    write_mesh_preview(sol.mesh, whole, sol.odcp.packing.tiled(len(group)), path,
                       view=np.array([0.45, 0.35, 0.82]), view3d=(22.0, 35.0),
                       packing_note=f" ({len(group)} copies of the piece)",
                       solver_note=f"Newton {br.inner_iterations[0]} it., {br.outer_iterations} "
                                   "boundary it.")


def generate_noid_file(output: str | os.PathLike, n_ends: int = 3, cells: tuple[int, int] = (8, 16),
                       end_angle: float | None = 30.0, end_tilt: float = 0.0, t: float | None = None,
                       scale: float = 1.0, units: str = "m", half: bool = False, preview: bool = True,
                       progress: bool = True) -> Solution:
    """:func:`generate_noid`, then write the scmc-mesh file and its PNG preview."""
    out = checked_output(output)
    prog = Progress(5 if preview else 4, enabled=progress)
    mesh, sol = generate_noid(n_ends, cells, end_angle, end_tilt, t, scale, units, half=half,
                              progress=prog)
    write_mesh_outputs(mesh, out, prog, (lambda path: write_noid_preview(sol, path)) if preview else None)
    return sol
