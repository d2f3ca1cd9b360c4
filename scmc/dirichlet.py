"""The ODCP with the boundary's small radii held (a Dirichlet condition) instead of its angles.

The ODCP of :mod:`scmc.odcp` prescribes the angle sum Φ_v at every boundary vertex. On a net
traced on a measured film those angles are read off neighbouring normals, and where a
parabolic line meets a wire the Gauss image's step across the boundary vanishes: its
direction, and Φ with it, is noise. Here the boundary vertices' small radii are prescribed
instead (from the fitted Hopf field, :mod:`scmc.net.whole_film`); the interior vertex and the
face sums are the equations. The system stays square, and every S-CMC invariant, being local
to faces and interior vertices, holds exactly; the boundary angles become outputs.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from .errors import SCMCError
from .mesh import QuadMesh
from .odcp import (TWO_PI, ODCPOptions, ODCPResult, Packing, newton_result, _failure_reason, _newton, _polish,
                   _signed_failure_reason, check_t, gamma_from_radius, packing_from_signed, radii_from_signed,
                   radii_from_gamma, residual_and_jacobian, signed_residual_and_jacobian,
                   signed_targets)


def solve_odcp_fixed_boundary(mesh: QuadMesh, t: float, r_start: np.ndarray,
                              options: ODCPOptions = ODCPOptions(),
                              boundary_angles: np.ndarray | None = None) -> ODCPResult:
    """The ODCP with the small radii of the boundary vertices held at ``r_start`` (a Dirichlet
    condition) instead of their angle sums Φ: the interior vertex and every face sum equal 2π,
    the boundary vertices' sums are outputs.

    Still square (the boundary's V_b unknowns and V_b equations leave together), and every
    S-CMC invariant is local to faces and interior vertices, so it holds exactly. On a net
    traced on a measured film the boundary radii come from the fitted Hopf field, which is
    smooth, where angles Φ read off neighbouring normals are not (near K = 0 the Gauss image
    step across the boundary vanishes and its direction is noise). Boundary vertices with a
    finite ``boundary_angles`` entry (a mirror side: Φ = π) keep their angle condition instead.
    """
    check_t(t)
    start = time.perf_counter()
    V = mesh.n_vertices
    by_angle = _angle_vertices(mesh, boundary_angles)
    free = np.r_[~mesh.is_boundary_vertex | by_angle, np.ones(mesh.n_faces, bool)]
    target = np.full(V, TWO_PI)
    target[by_angle] = np.asarray(boundary_angles, float)[by_angle]
    gamma0 = gamma_from_radius(np.clip(np.asarray(r_start, float), 1e-6, np.pi / 2 - 1e-6))

    def full(x):
        g = gamma0.astype(x.dtype)
        g[free] = x
        return g

    def system(x, jac):
        F, J = residual_and_jacobian(full(x), mesh, target.astype(x.dtype), t if x.dtype == np.float64
                                     else np.longdouble(t), jacobian=jac)
        return F[free], (J[free][:, free].tocsr() if jac else None)

    newton = _newton(gamma0[free], system,
                     lambda x, res, it: _failure_reason(full(x), t, res, it, options), options)
    x, failure = newton.x, newton.failure
    if failure is None and options.polish:
        x = _polish(x, newton.jacobian, lambda y: system(y, False)[0], newton.history)
    r, R, _, _ = radii_from_gamma(full(x), np.longdouble(t) if options.polish else t)
    if failure is None and r.min() < options.min_radius:
        failure = _failure_reason(full(np.asarray(x, float)), t, newton.history[-1], newton.iterations, options)
    packing = Packing(r_vertex=r[:V], R_vertex=R[:V], r_face=r[V:], R_face=R[V:], t=float(t))
    return newton_result(packing, newton, failure, start, " with the boundary radii held")


def solve_signed_odcp_fixed_boundary(mesh: QuadMesh, t: float, rho_start: np.ndarray,
                                     options: ODCPOptions = ODCPOptions(),
                                     boundary_angles: np.ndarray | None = None) -> ODCPResult:
    """:func:`solve_odcp_fixed_boundary` through folds: Newton on the signed small radii ϱ of
    the interior vertices and of every face, those of the boundary vertices held at
    ``rho_start`` (signs included). Interior right-hand sides σ_v (2π − k π/2) take σ_v from
    the start (they are non-zero at cones only, which are umbilics: K = H² > 0 there).

    The signs of the boundary fix the orientation of each region the parabolic lines cut
    off the boundary, so Newton cannot reach the fold-free packing of the same net (the
    angle sums are odd in ϱ: a packing without folds and all signs reversed is a solution
    too, and from boundary angles alone it is the nearer one). Boundary vertices with a finite
    ``boundary_angles`` entry keep their angle condition (:func:`signed_targets`).
    """
    check_t(t)
    if t <= 1.0:
        raise SCMCError("a packing through folds needs t > 1 (at t = 1 no small radius can vanish)")
    start = time.perf_counter()
    V = mesh.n_vertices
    by_angle = _angle_vertices(mesh, boundary_angles)
    free = np.r_[~mesh.is_boundary_vertex | by_angle, np.ones(mesh.n_faces, bool)]
    x0 = np.asarray(rho_start, float)
    x0 = np.where(x0 < 0, -1.0, 1.0) * np.clip(np.abs(x0), 1e-6, np.pi / 2 - 1e-6)
    phi = np.where(by_angle, np.nan_to_num(np.asarray(boundary_angles, float) if boundary_angles
                                           is not None else 0.0, nan=np.pi), np.pi)
    rhs = signed_targets(mesh, phi, np.where(x0[:V] < 0, -1, 1))
    rhs[mesh.is_boundary_vertex & ~by_angle] = 0.0

    def full(x):
        y = x0.astype(x.dtype)
        y[free] = x
        return y

    def system(x, jac):
        ld = x.dtype != np.float64
        F, J = signed_residual_and_jacobian(full(x), mesh, rhs.astype(x.dtype),
                                            np.longdouble(t) if ld else t, jacobian=jac)
        return F[free], (J[free][:, free].tocsr() if jac else None)

    def bounded(x, jac):
        if np.all(np.abs(x) < np.pi / 2):
            return system(x, jac)
        return np.full(int(free.sum()), np.nan), None

    newton = _newton(x0[free], bounded, lambda x, res, it: _signed_failure_reason(t, res, it, options),
                     options)
    x, failure = newton.x, newton.failure
    if failure is None and options.polish:
        x = _polish(x, newton.jacobian, lambda y: system(y, False)[0], newton.history)
    packing = packing_from_signed(full(x), V, t, options.polish)
    return newton_result(packing, newton, failure, start,
                         " through the folds with the boundary radii held")


def _angle_vertices(mesh: QuadMesh, boundary_angles: np.ndarray | None) -> np.ndarray:
    """(V,) bool: boundary vertices whose angle Φ is given (finite) rather than their radius."""
    if boundary_angles is None:
        return np.zeros(mesh.n_vertices, bool)
    phi = np.asarray(boundary_angles, float)
    return mesh.is_boundary_vertex & np.isfinite(phi)


def sphere_radius_signed(rho: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """ρ = (tan R + t tan ϱ)/2, the vertex sphere radius of M+ through folds (H = 1), and dρ/dϱ."""
    R, dR = radii_from_signed(rho, t)
    return 0.5 * (np.tan(R) + t * np.tan(rho)), 0.5 * (dR / np.cos(R) ** 2 + t / np.cos(rho) ** 2)


def boundary_length_rows(mesh: QuadMesh, y: np.ndarray, t: float, lengths: np.ndarray,
                         jacobian: bool) -> tuple[np.ndarray, sp.csr_matrix | None]:
    """Per boundary vertex v: Σ_{w ~ v} (ρ_v + ρ_w) − L_v, the S-CMC's edge lengths at v
    (|M_w − M_v| = ρ_v + ρ_w on M+) against the film's chords L_v; rows (V_b,) and their
    Jacobian in all V + F unknowns."""
    V = mesh.n_vertices
    rho, drho = sphere_radius_signed(y[:V], t)
    bd = np.nonzero(mesh.is_boundary_vertex)[0]
    row = np.full(V, -1)
    row[bd] = np.arange(len(bd))
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    s = rho[a] + rho[b]
    total = np.zeros(V, dtype=s.dtype)          # np.bincount has no long double
    np.add.at(total, a, s)
    np.add.at(total, b, s)
    F = (total - lengths)[bd]
    if not jacobian:
        return F, None
    deg = np.bincount(np.r_[a, b], minlength=V)
    r_, c_, v_ = [bd], [bd], [deg[bd] * drho[bd]]
    for x, w in ((a, b), (b, a)):            # ∂/∂ϱ_w of v's row, for each edge (v, w)
        on = row[x] >= 0
        r_.append(x[on]); c_.append(w[on]); v_.append(drho[w[on]])
    J = sp.csr_matrix((np.concatenate(v_), (row[np.concatenate(r_)], np.concatenate(c_))),
                      shape=(len(bd), V + mesh.n_faces))
    return F, J


def edge_length_system(mesh: QuadMesh, t: float, signs: np.ndarray, lengths: np.ndarray,
                       boundary_angles: np.ndarray | None = None):
    """``system(x, jacobian) -> (F, J)`` of :func:`solve_signed_odcp_edge_lengths` (square: V + F
    rows and unknowns), the rows (indices into F) of its length conditions and the boundary
    vertices they belong to (those without an angle), in the same order;
    ``signs`` (V,) the vertices' σ. ∂F/∂L_v is −1 on v's length row and 0 elsewhere."""
    bd = mesh.is_boundary_vertex
    by_angle = _angle_vertices(mesh, boundary_angles)
    phi = np.where(by_angle, np.nan_to_num(np.asarray(boundary_angles, float) if boundary_angles
                                           is not None else 0.0, nan=np.pi), np.pi)
    rhs = signed_targets(mesh, phi, signs)
    rhs[bd & ~by_angle] = 0.0
    angle_rows = np.r_[~bd | by_angle, np.ones(mesh.n_faces, bool)]
    length_rows = (bd & ~by_angle)[bd]

    def system(x, jac):
        ld = x.dtype != np.float64
        tt = np.longdouble(t) if ld else t
        F, J = signed_residual_and_jacobian(x, mesh, rhs.astype(x.dtype), tt, jacobian=jac)
        G, JG = boundary_length_rows(mesh, x, tt, np.asarray(lengths).astype(x.dtype), jac)
        F = np.concatenate([F[angle_rows], G[length_rows]])
        if not jac:
            return F, None
        return F, sp.vstack([J[angle_rows], JG[length_rows]]).tocsr()

    n_angle = int(angle_rows.sum())
    return system, n_angle + np.arange(int(length_rows.sum())), np.nonzero(bd & ~by_angle)[0]


def solve_signed_odcp_edge_lengths(mesh: QuadMesh, t: float, rho_start: np.ndarray,
                                   lengths: np.ndarray, options: ODCPOptions = ODCPOptions(),
                                   boundary_angles: np.ndarray | None = None) -> ODCPResult:
    """The ODCP through folds whose boundary vertices satisfy, instead of an angle or a held
    radius, Σ_{w ~ v} |M_w − M_v| = L_v: the S-CMC's edges at each boundary vertex as long as
    the film's chords between the same nodes (``lengths`` (V,), at H = 1). Boundary vertices
    with a finite ``boundary_angles`` entry keep their angle condition."""
    check_t(t)
    start = time.perf_counter()
    V = mesh.n_vertices
    x0 = np.asarray(rho_start, float)
    x0 = np.where(x0 < 0, -1.0, 1.0) * np.clip(np.abs(x0), 1e-6, np.pi / 2 - 1e-6)
    system, _, _ = edge_length_system(mesh, t, np.where(x0[:V] < 0, -1, 1), lengths, boundary_angles)

    def bounded(x, jac):
        if np.all(np.abs(x) < np.pi / 2):
            return system(x, jac)
        return np.full(len(x), np.nan), None

    newton = _newton(x0, bounded, lambda x, res, it: _signed_failure_reason(t, res, it, options), options)
    x, failure = newton.x, newton.failure
    if failure is None and options.polish:
        x = _polish(x, newton.jacobian, lambda y: system(y, False)[0], newton.history)
    packing = packing_from_signed(x, V, t, options.polish)
    return newton_result(packing, newton, failure, start,
                         " through the folds with the boundary edges as long as the film's")
