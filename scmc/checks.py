"""Verification of an scmc-mesh from the file alone (every invariant of ``docs/scmc-mesh.md``).

All residuals are relative: lengths to the mean edge length of M (or of G for G's own
properties), directions as unit-vector differences, the mean curvature to 1/s. The discrete
mean curvature uses the oriented mixed area of each face (``docs/method.md``, "Mean
curvature"): H_f = −A(M_f, G_f)/A(M_f), which equals ±1/s on every face of M+ and M−.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .model import SCMCMesh
from .mesh import QuadMesh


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


def check_mesh(mesh: SCMCMesh, tol: float = 1e-9) -> CheckReport:
    """Recompute every scmc-mesh invariant and the discrete mean curvature (see module doc).

    Raises :class:`~scmc.errors.CombinatoricsError` when the combinatorics are inconsistent
    (orientation, non-manifold, families not alternating).
    """
    qm = mesh.combinatorics
    with np.errstate(all="ignore"):       # degenerate input shows as NaN residuals, i.e. FAIL
        return _check(mesh, qm, tol)


def _check(mesh: SCMCMesh, qm: QuadMesh, tol: float) -> CheckReport:
    X, G, rho, s, t = mesh.vertices, mesh.gauss, mesh.sphere_radius, mesh.scale, mesh.t
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    fam1 = mesh.family == 1
    dM, dG = X[b] - X[a], G[b] - G[a]
    L = float(np.linalg.norm(dM, axis=1).mean())
    LG = float(np.linalg.norm(dG, axis=1).mean())
    rows: list[CheckRow] = []

    def add(name: str, values: np.ndarray, where: str) -> None:
        r, i = _max(values)
        rows.append(CheckRow(name, r, tol, i, where))

    add("M faces planar", face_planarity(X, mesh.faces) / L, "face")
    add("G faces planar", face_planarity(G, mesh.faces) / LG, "face")
    # On family 1, M and G edges point the same way; on family 2 too for M+ (sign +1) and
    # opposite for M− (sign −1). At a fold (mixed signs) only parallelism is required.
    sa, sb = mesh.curvature_sign[a], mesh.curvature_sign[b]
    uM, uG = _unit(dM), _unit(dG)
    sigma = np.where(fam1, 1.0, np.where(sa == sb, sa, 0.0))
    par = np.where(sigma != 0, np.linalg.norm(uM - sigma[:, None] * uG, axis=1),
                   np.linalg.norm(np.cross(uM, uG), axis=1))
    add("M, G edgewise parallel", par, "edge")
    add("|M_a - M_b| = |rho_a + rho_b|",
        np.abs(np.linalg.norm(dM, axis=1) - np.abs(rho[a] + rho[b])) / L, "edge")
    dist = line_distance_to_origin(G[a], G[b])
    add("G family-1 lines at distance 1", np.where(fam1, np.abs(dist - 1.0), 0.0), "edge")
    add("G family-2 lines at distance t", np.where(~fam1, np.abs(dist - t) / t, 0.0), "edge")
    add("incircle touching at |rho|", incircle_residual(X, rho, mesh.faces) / L, "face")
    Xd = X - s * G
    rho_d = s ** 2 * (t - 1.0) * (t + 1.0) / (4.0 * rho)   # (t − 1)(t + 1): no cancellation
    dMd = Xd[b] - Xd[a]
    lens_d = np.linalg.norm(dMd, axis=1)
    # Parallelism of the dual as the component of its edge across M's edge direction, relative
    # to the mean edge: near t = 1 the dual edges shrink to round-off and their own direction
    # means nothing, while this stays a length measured against the mesh's scale.
    add("dual M - sG edgewise parallel", np.linalg.norm(np.cross(dMd, uM), axis=1) / L, "edge")
    add("dual spheres touch (s^2(t^2-1)/4rho)", np.abs(lens_d - np.abs(rho_d[a] + rho_d[b])) / L, "edge")
    N = face_normals(X, mesh.faces)
    PM, PG = X[mesh.faces], G[mesh.faces]
    h = -s * mixed_area(PM, PG, N) / mixed_area(PM, PM, N)
    sign = 1.0 if np.median(h) >= 0 else -1.0
    add(f"mean curvature H_f = {'+' if sign > 0 else '-'}1/s", np.abs(h - sign), "face")
    info = {"vertices": mesh.n_vertices, "faces": mesh.n_faces, "edges": mesh.n_edges,
            "boundary loops": len(qm.boundary_loops), "t": f"{t:.10g}", "scale": f"{s:g} {mesh.units}",
            "mean edge": f"{L:.4g} {mesh.units}"}
    return CheckReport(rows=rows, info=info)
