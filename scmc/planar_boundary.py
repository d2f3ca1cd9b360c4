"""Planar (non-mirror) boundaries: boundary angles solved together with the packing.

A boundary polyline of M lies in a plane of normal a exactly when the matching vertices of
the discrete Gauss map satisfy G_v · a = c (M and G are edgewise parallel), i.e.
P_v · a / cos R_v = c — a condition on the *layout*, not on one angle sum (``docs/method.md``,
"Planar boundaries"; the smooth analogue is Joachimsthal's theorem: a planar curvature line meets
its plane at a constant angle, so its Gauss image lies on the circle n · a = c). The Φ_v along
such a boundary become unknowns. Extra global conditions (e.g. that a symmetric piece closes
up) may free t as well.

The solve is an outer Newton loop on y = (Φ_planar, [t]) around the ODCP Newton. Its
Jacobian is exact in the packing — dγ/dy = −J⁻¹ ∂F/∂y with the ODCP's own sparse LU — and
central differences through the layout, which is cheap; the inner solves are warm-started.

Through folds (``signed``, Sec. 6) the inner solve runs on the signed small radii ϱ = σ r of
:mod:`scmc.odcp` and the outer Jacobian differentiates that system: its right-hand side
σ_v (Φ'_v − k π/2) moves with Φ_v at unit rate on either sign (Φ' = Φ or 2π − Φ), so
∂F_v/∂Φ_v = −1 as in the unsigned system.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .discrete import discrete_gauss_map
from .errors import ConvergenceError, SCMCError
from .layout import SphereLayout, layout_on_sphere
from .mesh import QuadMesh
from .odcp import (ODCPOptions, ODCPResult, Packing, angles_from_signed_targets,
                   gamma_from_radius, radii_from_gamma, radii_from_signed, residual_and_jacobian,
                   signed_residual_and_jacobian, signed_targets as signed_targets_of, solve_odcp,
                   solve_signed_odcp)


@dataclass(frozen=True)
class PlanarBoundary:
    """Boundary vertices whose Gauss-map points satisfy G_v · normal = offset."""

    vertices: np.ndarray
    normal: np.ndarray
    offset: float


@dataclass
class BoundaryResult:
    odcp: ODCPResult
    layout: SphereLayout
    boundary_angles: np.ndarray
    t: float
    offsets: np.ndarray
    outer_iterations: int
    outer_residual_history: list[float] = field(default_factory=list)
    inner_iterations: list[int] = field(default_factory=list)
    time_s: float = 0.0
    # Through folds: the vertex right-hand sides σ_v (Φ'_v − k π/2) solved for, which stay
    # continuous where Φ itself turns over (see :func:`scmc.odcp.solve_signed_odcp`).
    signed_targets: np.ndarray | None = None
    # A solve that followed a family of pieces records its path here (steps, iterations).
    continuation: dict | None = None


# Through folds the layout's round-off floor may lie above 1e-13 on large nets (small radii
# near the parabolic line enlarge the apexes' sensitivity to round-off): below SIGNED_FLOOR
# the outer loop stops once a step no longer halves the residual, far below the 1e-9 that
# the file's check asks.
SIGNED_FLOOR = 1e-11


def _at_floor(history: list[float]) -> bool:
    """The outer residual is at its round-off floor: small, and the last step gained little."""
    return len(history) > 1 and history[-1] <= SIGNED_FLOOR and history[-1] > 0.5 * history[-2]

ExtraConditions = Callable[[SphereLayout, Packing], np.ndarray]


def _unknowns_of(packing: Packing, signed: bool) -> np.ndarray:
    """The ODCP unknowns of a packing: γ = log tan(r/2), or ϱ = σ r through folds."""
    return packing.signed_all() if signed else gamma_from_radius(packing.r_all)


def _conditions(mesh: QuadMesh, packing: Packing, root: int, planar: list[PlanarBoundary],
                offsets: np.ndarray, extra: ExtraConditions | None) -> tuple[np.ndarray, SphereLayout]:
    layout = layout_on_sphere(mesh, packing, None, root=root)
    G = discrete_gauss_map(layout.vertex_centres, packing.R_vertex)
    parts = [G[b.vertices] @ np.asarray(b.normal, G.dtype) - c for b, c in zip(planar, offsets)]
    if extra is not None:
        parts.append(extra(layout, packing))
    return np.concatenate(parts).astype(np.float64), layout


def _packing_at(mesh: QuadMesh, x: np.ndarray, t: float, signed: bool) -> Packing:
    """The packing of ODCP unknowns x (γ, or ϱ through folds) at t."""
    V = mesh.n_vertices
    if not signed:
        r, R, _, _ = radii_from_gamma(x, t)
        return Packing(r[:V], R[:V], r[V:], R[V:], t)
    R, _ = radii_from_signed(x, t)
    r, sign = np.abs(x), np.where(x < 0, -1, 1)
    return Packing(r[:V], R[:V], r[V:], R[V:], t, sigma_vertex=sign[:V], sigma_face=sign[V:])


def solve_planar_boundaries(mesh: QuadMesh, t: float, phi: np.ndarray, planar: list[PlanarBoundary],
                            r_start: np.ndarray, root: int, extra: ExtraConditions | None = None,
                            n_extra: int = 0, free_t: bool = False, free_offsets: bool = False,
                            tol: float = 1e-13, max_outer: int = 30,
                            options: ODCPOptions = ODCPOptions(), signed: bool = False,
                            signed_targets: np.ndarray | None = None) -> BoundaryResult:
    """Solve the ODCP with the Φ of ``planar`` boundary vertices as unknowns — and t if
    ``free_t``, the planes' offsets c if ``free_offsets`` — so that every planar condition and
    every ``extra`` condition vanishes.

    ``phi`` holds the fixed boundary angles and a start value for the unknown ones; ``t`` and
    the offsets are start values when free; ``extra`` returns ``n_extra`` further conditions. The layout is left in canonical position
    (``root`` at the north pole, see :func:`scmc.layout.layout_on_sphere`), which the
    conditions refer to.

    ``signed``: solve through folds (Sec. 6), with ``r_start`` holding the signed small radii
    ϱ = σ r (see :func:`scmc.odcp.solve_odcp`). The unknowns along the planar boundaries are
    then the right-hand sides σ_v (Φ'_v − k π/2) of their vertex sums, from ``phi`` under the
    start's signs or given as ``signed_targets`` (a previous result's, to follow a family).
    """
    start = time.perf_counter()
    free = np.unique(np.concatenate([b.vertices for b in planar]))
    if np.any(~mesh.is_boundary_vertex[free]):
        raise SCMCError("a planar boundary condition names an interior vertex")
    phi = np.array(phi, float)
    if signed:      # from here on ``phi`` holds the signed right-hand sides
        sigma0 = np.where(np.asarray(r_start)[:mesh.n_vertices] < 0, -1, 1)
        phi = (signed_targets_of(mesh, phi, sigma0) if signed_targets is None
               else np.array(signed_targets, float))
    offsets = np.array([b.offset for b in planar], float)
    unknowns = _Unknowns(len(free), free_t, len(planar) if free_offsets else 0)
    y = unknowns.pack(phi[free], t, offsets)
    n_cond = sum(len(b.vertices) for b in planar) + (n_extra if extra is not None else 0)
    if n_cond != len(y):
        raise SCMCError(f"boundary conditions are not square: {n_cond} conditions for "
                        f"{len(y)} unknowns")
    res = _inner_solve(mesh, t, phi, r_start, options, signed)
    inner = [res.iterations]
    g, layout = _conditions(mesh, res.packing, root, planar, offsets, extra)
    if len(g) != n_cond:
        raise SCMCError(f"the extra conditions gave {len(g) - n_cond + n_extra} values, not {n_extra}")
    history = [float(np.max(np.abs(g)))]
    it = 0
    while history[-1] > tol and not (signed and _at_floor(history)):
        it += 1
        if it > max_outer:
            raise ConvergenceError(
                f"planar boundary conditions not met after {max_outer} outer iterations "
                f"(max residual {history[-1]:.2e}); the end plane may be infeasible for this net")
        Jg = _outer_jacobian(mesh, res.packing, unknowns, free, root, planar, offsets, extra,
                             signed=signed)
        try:
            dy = np.linalg.solve(Jg, -g)
        except np.linalg.LinAlgError:
            raise ConvergenceError("singular planar-boundary Jacobian: the conditions do not "
                                   "determine the boundary angles") from None
        lam = 1.0
        while True:
            y_new = y + lam * dy
            phi_new = phi.copy()
            phi_new[free], t_new, off_new = unknowns.unpack(y_new, t, offsets)
            try:
                warm = res.packing.signed_all() if signed else res.packing.r_all
                res_new = _inner_solve(mesh, t_new, phi_new, warm, options, signed)
                g_new, layout_new = _conditions(mesh, res_new.packing, root, planar, off_new, extra)
                if np.max(np.abs(g_new)) < history[-1] or lam < 1 / 64:
                    break
            except SCMCError:
                if lam < 1 / 64:
                    raise
            lam /= 2
        y, phi, t, offsets, res, g, layout = y_new, phi_new, t_new, off_new, res_new, g_new, layout_new
        inner.append(res.iterations)
        history.append(float(np.max(np.abs(g))))
    rhs = phi if signed else None
    if signed:
        phi = angles_from_signed_targets(mesh, rhs, res.packing.sigma_vertex)
    return BoundaryResult(odcp=res, layout=layout, boundary_angles=phi, t=t, offsets=offsets,
                          outer_iterations=it, outer_residual_history=history,
                          inner_iterations=inner, time_s=time.perf_counter() - start,
                          signed_targets=rhs)


def _inner_solve(mesh: QuadMesh, t: float, phi: np.ndarray, start: np.ndarray,
                 options: ODCPOptions, signed: bool) -> ODCPResult:
    """The ODCP at fixed boundary data: Φ (unsigned) or the signed right-hand sides."""
    if signed:
        return solve_signed_odcp(mesh, t, phi, start, options).require()
    return solve_odcp(mesh, t, phi, start, options).require()


@dataclass(frozen=True)
class _Unknowns:
    """Order of the outer unknown vector y = (Φ_free, [t], [offsets])."""

    n_phi: int
    free_t: bool
    n_off: int

    def pack(self, phi: np.ndarray, t: float, off: np.ndarray) -> np.ndarray:
        return np.concatenate([phi, [t] if self.free_t else [], off[:self.n_off]])

    def unpack(self, y: np.ndarray, t: float, off: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        k = self.n_phi
        t_new = float(y[k]) if self.free_t else t
        k += int(self.free_t)
        off_new = y[k:k + self.n_off] if self.n_off else off
        return y[:self.n_phi], t_new, np.array(off_new, float)

    @property
    def t_index(self) -> int:
        return self.n_phi if self.free_t else -1

    @property
    def size(self) -> int:
        return self.n_phi + int(self.free_t) + self.n_off


def _outer_jacobian(mesh: QuadMesh, packing: Packing, unk: _Unknowns, free: np.ndarray, root: int,
                    planar: list[PlanarBoundary], offsets: np.ndarray,
                    extra: ExtraConditions | None, h: float = 1e-7, signed: bool = False) -> np.ndarray:
    """∂(conditions)/∂y: the packing moves by dx = −J⁻¹ ∂F/∂y_k (exact, linearised), the
    layout is differentiated by central differences along that direction; the offsets enter
    the planar conditions linearly. ``signed``: x = ϱ and the signed system (module doc)."""
    t = packing.t
    x = _unknowns_of(packing, signed)
    J, dF_dt = _packing_sensitivities(mesh, x, t, unk.free_t, h, signed)
    lu = spla.splu(J.tocsc(), permc_spec="COLAMD")
    n_packing = unk.n_phi + int(unk.free_t)
    rhs = np.zeros((len(x), n_packing))
    rhs[free, np.arange(len(free))] = 1.0          # F_v = Σ θ − Φ_v  ⇒  ∂F_v/∂Φ_v = −1
    if unk.free_t:
        rhs[:, -1] = -dF_dt
    dx = lu.solve(rhs)
    cols = []
    for k in range(n_packing):
        dt = h if k == unk.t_index else 0.0
        gp, _ = _conditions(mesh, _packing_at(mesh, x + h * dx[:, k], t + dt, signed), root,
                            planar, offsets, extra)
        gm, _ = _conditions(mesh, _packing_at(mesh, x - h * dx[:, k], t - dt, signed), root,
                            planar, offsets, extra)
        cols.append((gp - gm) / (2 * h))
    rows = np.cumsum([0] + [len(b.vertices) for b in planar])
    for b in range(unk.n_off):
        col = np.zeros(len(cols[0]))
        col[rows[b]:rows[b + 1]] = -1.0
        cols.append(col)
    return np.stack(cols, axis=1)


def _packing_sensitivities(mesh: QuadMesh, x: np.ndarray, t: float, free_t: bool, h: float,
                           signed: bool) -> tuple[sp.csr_matrix, np.ndarray | None]:
    """The ODCP Jacobian ∂F/∂x at x and (if ``free_t``) ∂F/∂t by a central difference.

    Neither depends on the vertex targets (they only shift F), so zeros stand in for them."""
    target = np.zeros(mesh.n_vertices)
    system = signed_residual_and_jacobian if signed else residual_and_jacobian
    _, J = system(x, mesh, target, t)
    if not free_t:
        return J, None
    Fp, _ = system(x, mesh, target, t + h, jacobian=False)
    Fm, _ = system(x, mesh, target, t - h, jacobian=False)
    return J, (Fp - Fm) / (2 * h)
