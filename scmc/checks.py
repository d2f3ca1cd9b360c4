"""Verification of an scmc-mesh from the file alone (every invariant of ``docs/scmc-mesh.md``).

All residuals are relative: lengths to the mean edge length of M (or of G for G's own
properties), directions as unit-vector differences, the mean curvature to 1/s. The discrete
mean curvature uses the oriented mixed area of each face (``docs/method.md``, "Mean
curvature"): H_f = −A(M_f, G_f)/A(M_f), which equals ±1/s on every face of M+ and M−.

Each vertex's ``curvature_sign`` σ is verified on its own: |G_v| = 1/cos R_v gives R_v,
cos r_v = t cos R_v gives r_v, and the sphere radius must be s (tan R_v + σ_v t tan r_v)/2.
Through folds (mixed signs, Sec. 6) a family-2 edge joining opposite signs has G edge
(s_a + s_b) û with s = σ t tan r: its length may vanish, so its parallelism is measured as a
length against the mean G edge, and ``info`` reports the face types (A, B, C, D).

Where the mesh sits does not change the verdict: M is taken about its centroid (a mesh in
site coordinates, 5,400 km from the origin, loses no digits to the subtraction of far-apart
coordinates), and every tolerance on M is widened by what float64 resolves of the stored
coordinates themselves, ``delta = 2 eps max|x|`` (1.2e-9 m at 5,400 km; 4e-15 m for a dome
at the origin, where the tolerances stay as given).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .folds import face_type_counts, face_types
from .scmc_mesh import SCMCMesh
from .mesh import QuadMesh

if TYPE_CHECKING:
    from .clipping import WireSet


@dataclass(frozen=True)
class CheckRow:
    name: str
    residual: float
    tol: float
    worst: int          # index of the worst element (face, edge or vertex), -1 if none
    where: str          # "face", "edge", "vertex"

    @property
    def ok(self) -> bool:
        return bool(np.isfinite(self.residual) and self.residual <= self.tol)


@dataclass
class CheckReport:
    """Per-property residuals; ``ok`` when every row holds."""

    rows: list[CheckRow]
    info: dict[str, object] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return all(r.ok for r in self.rows)

    def row(self, name: str) -> CheckRow:
        return next(r for r in self.rows if r.name == name)

    def table(self) -> str:
        head = ", ".join(f"{k} = {v}" for k, v in self.info.items())
        w = max(len(r.name) for r in self.rows)
        lines = [head, f"{'property':<{w}}  {'max residual':>12}  {'tolerance':>9}  {'worst':>12}  status"]
        for r in self.rows:
            worst = f"{r.where} {r.worst}" if r.worst >= 0 else "-"
            lines.append(f"{r.name:<{w}}  {r.residual:12.3e}  {r.tol:9.1e}  {worst:>12}  "
                         f"{'PASS' if r.ok else 'FAIL'}")
        return "\n".join(lines)

    def summary(self) -> str:
        bad = [r for r in self.rows if not r.ok]
        if not bad:
            return "all properties hold"
        return "; ".join(f"{r.name}: {r.residual:.3e} > {r.tol:.1e} at {r.where} {r.worst}" for r in bad)


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def _max(values: np.ndarray) -> tuple[float, int]:
    if values.size == 0:
        return 0.0, -1
    bad = ~np.isfinite(values)
    if bad.any():
        return float("nan"), int(np.argmax(bad))
    i = int(np.argmax(values))
    return float(values[i]), i


def face_planarity(X: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Distance between the two diagonals of each quad (0 for a planar quad)."""
    a, b, c, d = (X[faces[:, k]] for k in range(4))
    n = np.cross(c - a, d - b)
    nn = np.linalg.norm(n, axis=1)
    return np.abs(np.sum(n * (b - a), axis=1)) / np.where(nn > 0, nn, np.inf)


def face_normals(X: np.ndarray, faces: np.ndarray) -> np.ndarray:
    a, b, c, d = (X[faces[:, k]] for k in range(4))
    return _unit(np.cross(c - a, d - b))


def line_distance_to_origin(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Distance from the origin to the lines through rows of A and B."""
    return np.linalg.norm(np.cross(A, B - A), axis=1) / np.linalg.norm(B - A, axis=1)


def incircle_residual(X: np.ndarray, rho: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Per face: how far the circle touching each side at distance |ρ| from its first vertex
    is from being one circle (perpendicularity of the radii and equality of their lengths)."""
    P = X[faces]                                    # (F, 4, 3)
    e = _unit(np.roll(P, -1, axis=1) - P)           # side directions
    T = P + np.abs(rho[faces])[:, :, None] * e      # touching points
    N = face_normals(X, faces)
    # Least squares for the centre C in the face plane: (C − T_k)·e_k = 0, (C − P̄)·N = 0.
    A = np.concatenate([e, N[:, None, :]], axis=1)                    # (F, 5, 3)
    b = np.concatenate([np.sum(T * e, axis=2), np.sum(P.mean(axis=1) * N, axis=1)[:, None]], axis=1)
    AtA, Atb = np.einsum("fki,fkj->fij", A, A), np.einsum("fki,fk->fi", A, b)[..., None]
    try:
        C = np.linalg.solve(AtA, Atb)[..., 0]
    except np.linalg.LinAlgError:          # degenerate faces: the pseudo-inverse still answers
        C = (np.linalg.pinv(AtA) @ Atb)[..., 0]
    radius = C[:, None, :] - T
    perp = np.abs(np.sum(radius * e, axis=2)).max(axis=1)
    lens = np.linalg.norm(radius, axis=2)
    return np.maximum(perp, (lens - lens.mean(axis=1, keepdims=True)).__abs__().max(axis=1))


def mixed_area(p: np.ndarray, q: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Oriented mixed area ¼ Σ_i (p_i × q_{i+1} + q_i × p_{i+1}) · N_f of quads (F, 4, 3)."""
    p1, q1 = np.roll(p, -1, axis=1), np.roll(q, -1, axis=1)
    s = (np.cross(p, q1) + np.cross(q, p1)).sum(axis=1)
    return 0.25 * np.sum(s * normals, axis=1)


def sign_radii(G: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """tan R, t tan r from |G| = 1/cos R and cos r = t cos R, and the float64 uncertainty of
    tan R + t tan r that rounding |G|² alone causes (it grows where r → 0 at a fold)."""
    g2 = np.sum(G * G, axis=1)
    delta = 4.0 * np.finfo(float).eps * g2
    tanR = np.sqrt(np.maximum(g2 - 1.0, 0.0))
    y2 = np.maximum((g2 - 1.0) - (t - 1.0) * (t + 1.0), 0.0)   # |G|² − t² = t² tan² r
    y = np.sqrt(y2)
    u = delta / (2.0 * np.maximum(tanR, np.sqrt(delta))) + np.minimum(
        delta / (2.0 * np.maximum(y, 1e-300)), np.sqrt(delta))
    return tanR, y, u


def sphere_radius_residual(G: np.ndarray, rho: np.ndarray, sign: np.ndarray, s: float,
                           t: float) -> np.ndarray:
    """|ρ_v − s (tan R_v + σ_v t tan r_v)/2| beyond what float64 G resolves (in lengths)."""
    tanR, y, u = sign_radii(G, t)
    x = 2.0 * rho / s - tanR
    return 0.5 * s * np.maximum(np.abs(x - np.sign(sign) * y) - u, 0.0)


def check_mesh(mesh: SCMCMesh, tol: float = 1e-9, wires: bool = False,
               wire_tol: float | None = None) -> CheckReport:
    """Recompute every scmc-mesh invariant and the discrete mean curvature (see module doc);
    with ``wires``, a mesh that records its wires (``meta.wires``) is also cut at them and the
    cut checked (:func:`wire_rows`).

    Raises :class:`~scmc.errors.CombinatoricsError` when the combinatorics are inconsistent
    (orientation, non-manifold, families not alternating), :class:`~scmc.errors.SCMCError`
    when the S-CMC does not reach a wire.
    """
    qm = mesh.combinatorics
    with np.errstate(all="ignore"):       # degenerate input shows as NaN residuals, i.e. FAIL
        report = _check(mesh, qm, tol)
    if not wires or not mesh.meta.get("wires"):
        return report
    from .clipping import wires_from_meta      # shapely only for a mesh cut at its wires
    ws = wires_from_meta(mesh.meta)
    if ws is not None:
        rows, info = wire_rows(mesh, ws, tol, wire_tol)
        report.rows.extend(rows)
        report.info.update(info)
    return report


def wire_rows(mesh: SCMCMesh, ws: WireSet, tol: float, wire_tol: float | None
              ) -> tuple[list[CheckRow], dict[str, object]]:
    """The S-CMC cut at its wires (:mod:`scmc.clip_checks`): clipped panels planar and convex,
    the edge beam on its faces' planes (relative to the mean edge, widened like the rows on M
    by the coordinates' resolution), and the wires' vertical distance to the gridshell against
    ``wire_tol`` (a length; by default the goal of the generator's wire fit,
    ``meta.net.wire_fit``, else 0.2 % of the outline's larger plan side)."""
    from .clip_checks import beam_plane_distance, default_wire_tol, panel_planarity, panel_turn
    from .clipping import Wire, WireSet, clip_at_wires
    centre = mesh.vertices.mean(axis=0)   # about the centroid, as the rows on M
    X = mesh.vertices - centre
    local = WireSet(wires=tuple(Wire(w.points - centre, w.closed, w.name) for w in ws.wires),
                    outline=ws.outline - centre, wall=ws.wall)
    clip = clip_at_wires(X, mesh.faces, mesh.edges, local)
    L = float(np.linalg.norm(X[mesh.edges[:, 1]] - X[mesh.edges[:, 0]], axis=1).mean())
    floor_L = 4.0 * coordinate_resolution(mesh.vertices) / L
    flat, flat_face = panel_planarity(clip)
    turn, turn_face = panel_turn(clip)
    beam = beam_plane_distance(X, mesh.faces, clip)
    beam_face = np.concatenate([b.faces for b in clip.edge_beams])
    fit = mesh.meta.get("net", {}).get("wire_fit") or {}
    if wire_tol is not None:
        wtol = float(wire_tol)
    elif "tolerance_over_span" in fit:        # the goal the generator fitted the wires to
        wtol = float(fit["tolerance_over_span"]) * float(fit["span"])
    else:
        wtol = default_wire_tol(ws.outline)
    gap = np.array([d["max"] for d in clip.wire_distance])
    rows = []
    for name, values, elements, where, tolerance in (
            ("clipped panels planar", flat / L, flat_face, "face", tol + floor_L),
            ("clipped panels convex (-sin worst turn)", turn, turn_face, "face", tol),
            ("edge beam on its faces' planes", beam / L, beam_face, "face", tol + floor_L),
            (f"wire distance to gridshell ({mesh.units})", gap, np.arange(len(gap)), "wire", wtol)):
        r, i = _max(values)
        rows.append(CheckRow(name, r, tolerance, int(elements[i]) if i >= 0 else -1, where))
    k = int(np.argmax(gap))
    worst = clip.wire_distance[k]
    at = ", ".join(f"{worst[c] + centre[j]:.6g}"
                   for j, c in enumerate(("worst_x", "worst_y", "worst_z")))
    info = {"wires": len(ws.wires),
            "cut faces": f"{clip.info['faces kept']} kept, {clip.info['faces clipped']} clipped, "
                         f"{clip.info['faces dropped']} dropped",
            "wire tolerance": f"{wtol:.3g} {mesh.units}",
            "worst wire point": f"({at}) {mesh.units}, gap {worst['worst_gap']:.3g}"}
    return rows, info


def coordinate_resolution(X: np.ndarray) -> float:
    """``2 eps max|x|``: the length float64 resolves of the stored coordinates ``X``."""
    return 2.0 * float(np.finfo(float).eps) * float(np.abs(X).max()) if X.size else 0.0


def _check(mesh: SCMCMesh, qm: QuadMesh, tol: float) -> CheckReport:
    X, G, rho, s, t = mesh.vertices, mesh.gauss, mesh.sphere_radius, mesh.scale, mesh.t
    delta = coordinate_resolution(X)
    X = X - X.mean(axis=0)        # the local origin: the centroid
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    fam1 = mesh.family == 1
    dM, dG = X[b] - X[a], G[b] - G[a]
    lens = np.linalg.norm(dM, axis=1)
    L = float(lens.mean())
    LG = float(np.linalg.norm(dG, axis=1).mean())
    shortest = float(lens.min()) if lens.size else L
    # the residual a coordinate error of delta can cause, per row: lengths against L, unit
    # directions against the shortest edge (four corners, each off by up to sqrt(3) delta)
    floor_L = 4.0 * delta / L if L > 0 else 0.0          # degenerate meshes fail anyway (NaN)
    floor_dir = 4.0 * delta / shortest if shortest > 0 else 0.0
    rows: list[CheckRow] = []

    def add(name: str, values: np.ndarray, where: str, floor: float = 0.0) -> None:
        r, i = _max(values)
        rows.append(CheckRow(name, r, tol + floor if np.isfinite(floor) else tol, i, where))

    add("M faces planar", face_planarity(X, mesh.faces) / L, "face", floor_L)
    add("G faces planar", face_planarity(G, mesh.faces) / LG, "face")
    # On family 1, M and G edges point the same way; on family 2 too for M+ (sign +1) and
    # opposite for M− (sign −1). At a fold (mixed signs) only parallelism is required.
    sa, sb = mesh.curvature_sign[a], mesh.curvature_sign[b]
    uM, uG = _unit(dM), _unit(dG)
    sigma = np.where(fam1, 1.0, np.where(sa == sb, sa, 0.0))
    par = np.linalg.norm(uM - sigma[:, None] * uG, axis=1)
    fold = sigma == 0
    if fold.any():  # G edge (s_a + s_b) û, s = σ t tan r: direction and sign, as a length
        _, y, _ = sign_radii(G, t)
        lead = np.sign(sa * y[a] + sb * y[b])[fold]
        lenG = np.linalg.norm(dG[fold], axis=1)
        par[fold] = np.linalg.norm(dG[fold] - (lead * lenG)[:, None] * uM[fold], axis=1) / LG
    add("M, G edgewise parallel", par, "edge", floor_dir)
    add("sphere radius = s(tan R + sign t tan r)/2",
        sphere_radius_residual(G, rho, mesh.curvature_sign, s, t) / L, "vertex")
    add("|M_a - M_b| = |rho_a + rho_b|",
        np.abs(lens - np.abs(rho[a] + rho[b])) / L, "edge", floor_L)
    dist = line_distance_to_origin(G[a], G[b])
    add("G family-1 lines at distance 1", np.where(fam1, np.abs(dist - 1.0), 0.0), "edge")
    add("G family-2 lines at distance t", np.where(~fam1, np.abs(dist - t) / t, 0.0), "edge")
    add("incircle touching at |rho|", incircle_residual(X, rho, mesh.faces) / L, "face", floor_L)
    Xd = X - s * G
    rho_d = s ** 2 * (t - 1.0) * (t + 1.0) / (4.0 * rho)   # (t − 1)(t + 1): no cancellation
    dMd = Xd[b] - Xd[a]
    lens_d = np.linalg.norm(dMd, axis=1)
    # Parallelism of the dual as the component of its edge across M's edge direction, relative
    # to the mean edge: near t = 1 the dual edges shrink to round-off and their own direction
    # means nothing, while this stays a length measured against the mesh's scale.
    add("dual M - sG edgewise parallel", np.linalg.norm(np.cross(dMd, uM), axis=1) / L, "edge",
        floor_L + (floor_dir * float(lens_d.max(initial=0.0)) / L if L > 0 else 0.0))
    # next to a node whose sphere nearly vanishes (a fold face by the parabolic line) the dual
    # radii are large and their sum is resolved only to its own float64 rounding: that much of
    # the difference is not a residual of the mesh
    touch = np.abs(lens_d - np.abs(rho_d[a] + rho_d[b]))
    resolved = 8.0 * np.finfo(float).eps * (np.abs(rho_d[a]) + np.abs(rho_d[b]) + lens_d)
    add("dual spheres touch (s^2(t^2-1)/4rho)", np.maximum(touch - resolved, 0.0) / L,
        "edge", floor_L)
    N = face_normals(X, mesh.faces)
    PM, PG = X[mesh.faces], G[mesh.faces]
    h = -s * mixed_area(PM, PG, N) / mixed_area(PM, PM, N)
    sign = 1.0 if np.median(h) >= 0 else -1.0
    add(f"mean curvature H_f = {'+' if sign > 0 else '-'}1/s", np.abs(h - sign), "face", 2 * floor_dir)
    info = {"vertices": mesh.n_vertices, "faces": mesh.n_faces, "edges": mesh.n_edges,
            "boundary loops": len(qm.boundary_loops), "t": f"{t:.10g}", "scale": f"{s:g} {mesh.units}",
            "mean edge": f"{L:.4g} {mesh.units}"}
    if floor_dir > 1e-3 * tol:      # site coordinates: say what widened the tolerances
        info["coordinates resolved to"] = f"{delta:.2g} {mesh.units}"
    if np.unique(np.sign(mesh.curvature_sign)).size > 1:
        info["face types"] = face_type_counts(face_types(qm, mesh.curvature_sign))
    return CheckReport(rows=rows, info=info)
