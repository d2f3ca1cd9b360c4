"""Orthogonal double circle packing (ODCP) on the unit sphere: radii by Newton (Sec. 4.2).

Every vertex v and face f of the net carries two concentric spherical circles of radii r < R
with cos r / cos R = t (one global t ≥ 1, an *input*). Where v ∈ f the small circle of each is
orthogonal to the large circle of the other, which splits the incidence into two right
spherical triangles: one beside the family-1 side of the corner (legs R_v at P_v, r_f at P_f)
and one beside the family-2 side (legs r_v, R_f). With θ(a, b) = atan2(tan b, sin a) the angle
at the centre whose leg is a (the paper's Napier form arctan e^{γb−γa} + arctan e^{γb+γa}):

    vertex v:  Σ_{f ∋ v} θ(R_v, r_f) + θ(r_v, R_f) = 2π  (interior)  or  Φ_v  (boundary)
    face f:    Σ_{v ∈ f} θ(r_f, R_v) + θ(R_f, r_v) = 2π

Unknowns are γ = log tan(r/2), one per pair (V + F unknowns, V + F equations); R follows from
R = arccos(cos r / t). The Jacobian is analytic and sparse: each equation touches its own
pair and the pairs incident to it.

Folds (Sec. 6). Where the curvature changes sign the Gauss image is reversed, and each right
triangle is oriented by the sign σ of the pair whose *small* circle is one of its legs: σ_f
for the family-1 triangle (legs R_v, r_f), σ_v for the family-2 one (legs r_v, R_f); the
angle sums around a vertex or a face are 2π σ (winding number σ). In signed small radii
ϱ = σ r these sums are smooth through ϱ = 0: with σ θ(r, R) = σ π/2 − arctan(sin ϱ / tan R)
and σ_f θ(R_v, r_f) = θ(R_v, ϱ_f), an interior vertex of valence k and every face read

    vertex v:  Σ_{f ∋ v} θ(R_v, ϱ_f) − arctan(sin ϱ_v / tan R_f) = σ_v (2π − k π/2)   (0 for k = 4)
    face f:    Σ_{v ∈ f} θ(R_f, ϱ_v) − arctan(sin ϱ_f / tan R_v) = 0

(boundary: σ_v (Φ_v − k π/2), Φ_v measured in the orientation of the Gauss image there). So
the signs are an *output* of Newton on ϱ: a row of the net passing the parabolic line only
moves through ϱ = 0, and the smooth Gauss image is needed for the start alone. For one sign
everywhere this is the system above (multiplied by σ).

Kept as one module: the unsigned and the signed systems, their exact Jacobians and the Newton
solver share one layout of the unknowns (vertex radii, then face radii) and its index maps.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .errors import ConvergenceError, SCMCError
from .mesh import QuadMesh

MAX_T = 1e3   # largest ODCP constant accepted

TWO_PI = 2.0 * np.pi


def two_pi(dtype: np.dtype) -> np.floating:
    """2π correctly rounded in ``dtype`` (float64's 2π is 2.4e-16 short in long double)."""
    return 8 * np.arctan(np.ones((), dtype))


@dataclass(frozen=True)
class ODCPOptions:
    """Newton solver options (explicit, scipy-style)."""

    tol: float = 1e-12          # stop when ‖F‖∞ ≤ tol (radians)
    max_iter: int = 30
    min_step: float = 1e-6      # smallest line-search step before giving up
    armijo: float = 1e-4
    min_radius: float = 1e-9    # r below this is a collapse
    polish: bool = True         # refine in extended precision after convergence


@dataclass(frozen=True)
class Packing:
    """The radii of an ODCP: a concentric pair (r < R, cos r / cos R = t) per vertex and face.

    The one packing value type: a solve returns it inside :class:`ODCPResult`, the layout,
    the discrete Gauss map and the previews read it, the boundary solve perturbs it.
    """

    r_vertex: np.ndarray
    R_vertex: np.ndarray
    r_face: np.ndarray
    R_face: np.ndarray
    t: float
    # Curvature sign σ of every vertex and face pair (Sec. 6): None for a packing of one
    # orientation (all +1), the unsigned solve; ±1 arrays for a solve through folds.
    sigma_vertex: np.ndarray | None = None
    sigma_face: np.ndarray | None = None

    @property
    def folded(self) -> bool:
        """Whether the packing carries per-pair curvature signs (a signed solve)."""
        return self.sigma_vertex is not None

    def signs(self) -> tuple[np.ndarray, np.ndarray]:
        """(σ_vertex, σ_face) as float arrays, all +1 for an unsigned packing."""
        if self.sigma_vertex is None or self.sigma_face is None:
            return np.ones(len(self.r_vertex)), np.ones(len(self.r_face))
        return self.sigma_vertex.astype(float), self.sigma_face.astype(float)

    def signed_all(self) -> np.ndarray:
        """Signed small radii ϱ = σ r, vertices then faces (the unknowns through folds), float64."""
        sv, sf = self.signs()
        return np.concatenate([sv * self.r_vertex.astype(np.float64), sf * self.r_face.astype(np.float64)])

    @property
    def r_all(self) -> np.ndarray:
        """Small radii, vertices then faces (the order of the unknowns), in float64."""
        return np.concatenate([self.r_vertex, self.r_face]).astype(np.float64)

    def tiled(self, copies: int) -> Packing:
        """The packing of ``copies`` copies of the net, copy after copy (float64)."""
        sv, sf = (None, None) if not self.folded else (np.tile(self.sigma_vertex, copies),
                                                        np.tile(self.sigma_face, copies))
        return Packing(*(np.tile(np.asarray(a, float), copies)
                         for a in (self.r_vertex, self.R_vertex, self.r_face, self.R_face)), t=self.t,
                       sigma_vertex=sv, sigma_face=sf)


@dataclass(frozen=True)
class ODCPResult:
    """Outcome of :func:`solve_odcp`, in the manner of scipy's ``OptimizeResult``: the packing
    reached, whether it is a solution (``success``), why not (``message``) and the Newton
    history. Returned, never printed; :meth:`require` turns a failure into an error."""

    packing: Packing
    success: bool
    iterations: int
    residual_history: list[float] = field(default_factory=list)  # float64 Newton, then polish
    step_history: list[float] = field(default_factory=list)
    time_s: float = 0.0
    message: str = ""

    @property
    def residual(self) -> float:
        return self.residual_history[-1]

    def require(self) -> ODCPResult:
        """``self`` when the solve succeeded; otherwise raise :class:`ODCPFailed` carrying it."""
        if not self.success:
            raise ODCPFailed(self.message, self)
        return self


class ODCPFailed(ConvergenceError):
    """The ODCP solve failed; ``result`` holds the last packing and the Newton history."""

    def __init__(self, message: str, result: ODCPResult) -> None:
        super().__init__(message)
        self.result = result


def theta(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle at the centre of a right spherical triangle with legs a (at that centre) and b."""
    return np.arctan2(np.tan(b), np.sin(a))


def theta_partials(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(∂θ/∂a, ∂θ/∂b) of :func:`theta`, in a form free of tan-overflow."""
    sa, ca, sb, cb = np.sin(a), np.cos(a), np.sin(b), np.cos(b)
    den = sa ** 2 * cb ** 2 + sb ** 2
    return -sb * cb * ca / den, sa / den


def radii_from_gamma(gamma: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """r, R and their γ-derivatives for γ = log tan(r/2), R = arccos(cos r / t)."""
    with np.errstate(over="ignore", invalid="ignore"):  # a wild trial step is rejected later
        return _radii(gamma, t)


def _radii(gamma: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    r = 2.0 * np.arctan(np.exp(gamma))
    # arccos(cos r / t) loses half the digits for small radii; the half-angle form
    # sin²(R/2) = ((t − 1) + 2 sin²(r/2)) / 2t keeps full relative precision.
    e2 = np.exp(2.0 * gamma)
    s2 = e2 / (1.0 + e2)                                  # sin²(r/2)
    R = 2.0 * np.arcsin(np.sqrt(((t - 1.0) + 2.0 * s2) / (2.0 * t)))
    dr = np.sin(r)
    # dR/dr = sin r / (t sin R); at t = 1 (R = r) this is 1.
    dR = dr * np.sin(r) / (t * np.sin(R))
    return r, R, dr, dR


def gamma_from_radius(r: np.ndarray) -> np.ndarray:
    return np.log(np.tan(np.asarray(r, float) / 2.0))


def residual_and_jacobian(gamma: np.ndarray, mesh: QuadMesh, target: np.ndarray, t: float,
                          jacobian: bool = True) -> tuple[np.ndarray, sp.csr_matrix | None]:
    """F(γ) of the ODCP angle sums and its exact sparse Jacobian.

    ``gamma`` stacks the V vertex unknowns then the F face unknowns; ``target`` (V,) holds
    2π at interior vertices and Φ_v on the boundary.
    """
    V = mesh.n_vertices
    cv = mesh.he_origin                     # vertex of each corner
    cf = np.arange(mesh.n_corners) // 4 + V  # face unknown of each corner
    r, R, dr, dR = radii_from_gamma(gamma, t)
    rv, Rv, rf, Rf = r[cv], R[cv], r[cf], R[cf]
    A, B = theta(Rv, rf), theta(rv, Rf)     # at the vertex: family-1 / family-2 triangle
    C, D = theta(rf, Rv), theta(Rf, rv)     # at the face
    at_vertex, at_face = _angle_sums(mesh, A + B, C + D)
    F = np.concatenate([at_vertex - target, at_face - two_pi(gamma.dtype)])
    if not jacobian:
        return F, None
    Aa, Ab = theta_partials(Rv, rf)
    Ba, Bb = theta_partials(rv, Rf)
    Ca, Cb = theta_partials(rf, Rv)
    Da, Db = theta_partials(Rf, rv)
    drv, dRv, drf, dRf = dr[cv], dR[cv], dr[cf], dR[cf]
    return F, _corner_jacobian(mesh, Aa * dRv + Ba * drv,    # ∂F_v/∂γ_v
                               Ab * drf + Bb * dRf,          # ∂F_v/∂γ_f
                               Ca * drf + Da * dRf,          # ∂F_f/∂γ_f
                               Cb * dRv + Db * drv)          # ∂F_f/∂γ_v


def _angle_sums(mesh: QuadMesh, at_vertex: np.ndarray, at_face: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-corner angles summed around every vertex and every face.

    Sums by reduceat over the CCW stars (and the 4 corners of each face) rather than
    bincount, which would round extended-precision terms to float64.
    """
    indptr, star = mesh.vertex_star
    return np.add.reduceat(at_vertex[star], indptr[:-1]), at_face.reshape(-1, 4).sum(axis=1)


def _corner_jacobian(mesh: QuadMesh, vv: np.ndarray, vf: np.ndarray, ff: np.ndarray,
                     fv: np.ndarray) -> sp.csr_matrix:
    """The sparse Jacobian from per-corner partials ∂F_v/∂x_v, ∂F_v/∂x_f, ∂F_f/∂x_f, ∂F_f/∂x_v
    (vertex unknowns first, then faces; duplicates summed)."""
    V = mesh.n_vertices
    cv = mesh.he_origin
    cf = np.arange(mesh.n_corners) // 4 + V
    n = V + mesh.n_faces
    rows = np.concatenate([cv, cv, cf, cf])
    cols = np.concatenate([cv, cf, cf, cv])
    return sp.csr_matrix((np.concatenate([vv, vf, ff, fv]), (rows, cols)), shape=(n, n))


def angle_targets(mesh: QuadMesh, boundary_angles: np.ndarray | None) -> np.ndarray:
    """Per-vertex angle sums: 2π inside, Φ_v on the boundary (validated)."""
    target = np.full(mesh.n_vertices, TWO_PI)
    bd = mesh.is_boundary_vertex
    if bd.any():
        if boundary_angles is None:
            raise SCMCError("the net has a boundary but no boundary angles were given")
        phi = np.asarray(boundary_angles, float)
        if phi.shape != (mesh.n_vertices,):
            raise SCMCError(f"boundary angles must have one entry per vertex ({mesh.n_vertices})")
        bad = bd & ~((phi > 0) & (phi < TWO_PI))
        if bad.any():
            v = int(np.argmax(bad))
            raise SCMCError(f"inconsistent boundary angle Φ = {phi[v]:.6g} at vertex {v} "
                            "(must lie in (0, 2π))")
        target[bd] = phi[bd]
    return target


def check_t(t: float) -> None:
    """Refuse t outside [1, MAX_T]: beyond it cos r = t cos R leaves float range long before
    any packing could exist (family-2 beams t times as high as family-1 beams)."""
    if not (1.0 <= t <= MAX_T):
        raise SCMCError(f"t must be a number in [1, {MAX_T:g}], got {t}")


def radii_from_signed(rho: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """R and dR/dϱ for signed small radii ϱ = σ r (R is even in ϱ, smooth for t > 1)."""
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        R = 2.0 * np.arcsin(np.sqrt(((t - 1.0) + 2.0 * np.sin(rho / 2.0) ** 2) / (2.0 * t)))
        return R, np.sin(rho) / (t * np.sin(R))


def _arctan_ratio_partials(y: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(∂/∂y, ∂/∂R) of arctan(sin y / tan R)."""
    sy, cy, sR, cR = np.sin(y), np.cos(y), np.sin(R), np.cos(R)
    den = sR ** 2 + sy ** 2 * cR ** 2
    return cy * sR * cR / den, -sy / den


def signed_residual_and_jacobian(rho: np.ndarray, mesh: QuadMesh, rhs: np.ndarray, t: float,
                                 jacobian: bool = True) -> tuple[np.ndarray, sp.csr_matrix | None]:
    """F(ϱ) of the signed angle sums through folds (module doc) and its exact Jacobian.

    ``rho`` stacks the signed small radii of the V vertices then the F faces; ``rhs`` (V,)
    is :func:`signed_targets` (0 at interior vertices of valence 4).
    """
    V = mesh.n_vertices
    cv = mesh.he_origin
    cf = np.arange(mesh.n_corners) // 4 + V
    R, dR = radii_from_signed(rho, t)
    qv, Rv, qf, Rf = rho[cv], R[cv], rho[cf], R[cf]
    A = theta(Rv, qf)                       # σ_f θ(R_v, r_f): family-1 triangle at the vertex
    B = np.arctan(np.sin(qv) / np.tan(Rf))  # σ_v (π/2 − θ(r_v, R_f)): family-2 triangle
    D = theta(Rf, qv)                       # σ_v θ(R_f, r_v): family-2 triangle at the face
    C = np.arctan(np.sin(qf) / np.tan(Rv))  # σ_f (π/2 − θ(r_f, R_v)): family-1 triangle
    at_vertex, at_face = _angle_sums(mesh, A - B, D - C)
    F = np.concatenate([at_vertex - rhs, at_face])
    if not jacobian:
        return F, None
    AR, Aq = theta_partials(Rv, qf)
    DR, Dq = theta_partials(Rf, qv)
    Bq, BR = _arctan_ratio_partials(qv, Rf)
    Cq, CR = _arctan_ratio_partials(qf, Rv)
    dRv, dRf = dR[cv], dR[cf]
    return F, _corner_jacobian(mesh, AR * dRv - Bq,          # ∂F_v/∂ϱ_v
                               Aq - BR * dRf,                # ∂F_v/∂ϱ_f
                               DR * dRf - Cq,                # ∂F_f/∂ϱ_f
                               Dq - CR * dRv)                # ∂F_f/∂ϱ_v


def signed_targets(mesh: QuadMesh, boundary_angles: np.ndarray | None,
                   sigma_vertex: np.ndarray) -> np.ndarray:
    """Right-hand sides σ_v (Φ'_v − k π/2) of the signed vertex sums (k faces at v, Φ' = 2π
    inside; on the boundary Φ'_v = Φ_v where σ_v = +1 and 2π − Φ_v, the interior angle in the
    reversed orientation, where σ_v = −1)."""
    target = angle_targets(mesh, boundary_angles)
    sigma = np.asarray(sigma_vertex, float)
    inner = np.where(sigma > 0, target, TWO_PI - target)
    inner[~mesh.is_boundary_vertex] = TWO_PI
    k = np.diff(mesh.vertex_star[0])
    return sigma * (inner - k * np.pi / 2)


def solve_odcp(mesh: QuadMesh, t: float, boundary_angles: np.ndarray | None,
               r_start: np.ndarray, options: ODCPOptions = ODCPOptions(),
               signed: bool = False) -> ODCPResult:
    """Solve the ODCP radii by damped Newton on γ = log tan(r/2) (Sec. 4.2).

    ``r_start`` (V + F,) gives the small radii to start from (vertices, then faces), e.g.
    from :func:`scmc.gauss_map.initial_radii`. A failed solve (radii collapsing, t beyond the
    feasible range, stalled line search) is returned with ``success`` False and the reason
    in ``message``; call :meth:`ODCPResult.require` to raise it. Bad input (t < 1, boundary
    angles) raises :class:`SCMCError` at once.

    ``signed``: solve through folds (Sec. 6) on signed small radii ϱ = σ r, with ``r_start``
    holding ϱ (signs from the smooth Gauss image, :func:`scmc.folds.curvature_signs`); the
    packing then carries the curvature signs reached, which may differ from the start's on a
    row next to the parabolic line.
    """
    check_t(t)
    if signed:
        return _solve_signed(mesh, t, boundary_angles, np.asarray(r_start, float), options)
    start = time.perf_counter()
    target = angle_targets(mesh, boundary_angles)
    gamma = gamma_from_radius(np.clip(r_start, 1e-6, np.pi / 2 - 1e-6))
    newton = _newton(gamma, lambda g, jac: residual_and_jacobian(g, mesh, target, t, jacobian=jac),
                     lambda g, res, it: _failure_reason(g, t, res, it, options), options)
    gamma, failure = newton.x, newton.failure
    if failure is None and options.polish:
        ld = np.longdouble
        tl, tgt = ld(t), target.astype(ld)
        tgt[~mesh.is_boundary_vertex] = two_pi(ld)
        gamma = _polish(gamma, newton.jacobian,
                        lambda g: residual_and_jacobian(g, mesh, tgt, tl, jacobian=False)[0],
                        newton.history)
    r, R, _, _ = radii_from_gamma(gamma, np.longdouble(t) if options.polish else t)
    if failure is None and r.min() < options.min_radius:
        failure = _failure_reason(gamma, t, newton.history[-1], newton.iterations, options)
    V = mesh.n_vertices
    packing = Packing(r_vertex=r[:V], R_vertex=R[:V], r_face=r[V:], R_face=R[V:], t=float(t))
    return newton_result(packing, newton, failure, start, "")


def _solve_signed(mesh: QuadMesh, t: float, boundary_angles: np.ndarray | None,
                  rho_start: np.ndarray, options: ODCPOptions) -> ODCPResult:
    """Newton on ϱ (module doc). The right-hand side depends on σ only at boundary vertices
    with Φ ≠ k π/2 and at interior vertices of valence ≠ 4; if the solve ends with another
    sign there than it started from, it is repeated with the signs reached."""
    start = time.perf_counter()
    V = mesh.n_vertices
    sigma_v = np.where(rho_start[:V] < 0, -1, 1)   # t is checked by solve_signed_odcp
    depends = np.abs(signed_targets(mesh, boundary_angles, np.ones(V))) > 1e-12
    for _ in range(3):
        result = solve_signed_odcp(mesh, t, signed_targets(mesh, boundary_angles, sigma_v),
                                   np.concatenate([sigma_v, np.where(rho_start[V:] < 0, -1, 1)])
                                   * np.abs(rho_start), options, _started=start)
        reached = result.packing.sigma_vertex
        if not result.success or np.array_equal(reached[depends], sigma_v[depends]):
            break
        sigma_v = reached
    return result


def solve_signed_odcp(mesh: QuadMesh, t: float, rhs: np.ndarray, rho_start: np.ndarray,
                      options: ODCPOptions = ODCPOptions(), _started: float | None = None) -> ODCPResult:
    """Newton on the signed small radii ϱ with the vertex right-hand sides ``rhs`` held fixed
    (:func:`signed_targets`; 0 at interior vertices of valence 4).

    Where a boundary vertex's rhs depends on its sign (a corner, Φ ≠ k π/2) the angle Φ itself
    jumps by π when ϱ_v passes through zero — the ray to the touching point on its family-2
    side turns over — while the rhs stays continuous: a solve that follows a family of
    packings through such a vertex (the planar-boundary solve) holds the rhs, not Φ."""
    start = time.perf_counter() if _started is None else _started
    check_t(t)
    if t <= 1.0:
        raise SCMCError("a packing through folds needs t > 1 (at t = 1 no small radius can vanish)")
    V = mesh.n_vertices
    rho_start = np.asarray(rho_start, float)
    x0 = np.where(rho_start < 0, -1.0, 1.0) * np.clip(np.abs(rho_start), 1e-6, np.pi / 2 - 1e-6)
    newton = _newton(x0, lambda x, jac: _bounded(signed_residual_and_jacobian, x, mesh, rhs, t, jac),
                     lambda x, res, it: _signed_failure_reason(t, res, it, options), options)
    x, failure = newton.x, newton.failure
    if failure is None and options.polish:
        ld = np.longdouble
        x = _polish(x, newton.jacobian, lambda y: signed_residual_and_jacobian(
            y, mesh, np.asarray(rhs).astype(ld), ld(t), jacobian=False)[0], newton.history)
    packing = packing_from_signed(x, V, t, options.polish)
    return newton_result(packing, newton, failure, start, " through the folds")


def newton_result(packing: Packing, newton: "_Newton", failure: str | None, start: float,
                  how: str) -> ODCPResult:
    """The :class:`ODCPResult` of a Newton solve that reached ``packing``; ``how`` completes the
    success message ("converged in N iterations{how}, ‖F‖∞ = …")."""
    message = failure or (f"converged in {newton.iterations} iterations{how}, "
                          f"‖F‖∞ = {newton.history[-1]:.2e}")
    return ODCPResult(packing=packing, success=failure is None, iterations=newton.iterations,
                      residual_history=newton.history, step_history=newton.steps,
                      time_s=time.perf_counter() - start, message=message)


def packing_from_signed(x: np.ndarray, V: int, t: float, polished: bool) -> Packing:
    """The packing of signed small radii ϱ (V vertices then the faces); R in long double
    after a polish."""
    R, _ = radii_from_signed(x, np.longdouble(t) if polished else t)
    r = np.abs(x)
    return Packing(r_vertex=r[:V], R_vertex=R[:V], r_face=r[V:], R_face=R[V:], t=float(t),
                   sigma_vertex=np.where(x[:V] < 0, -1, 1), sigma_face=np.where(x[V:] < 0, -1, 1))


def angles_from_signed_targets(mesh: QuadMesh, rhs: np.ndarray, sigma_vertex: np.ndarray) -> np.ndarray:
    """The boundary angles Φ whose :func:`signed_targets` under ``sigma_vertex`` are ``rhs``
    (Φ' = k π/2 + σ rhs, Φ = Φ' where σ = +1 and 2π − Φ' where σ = −1); 2π inside."""
    sigma = np.asarray(sigma_vertex, float)
    k = np.diff(mesh.vertex_star[0])
    inner = k * np.pi / 2 + sigma * np.asarray(rhs, float)
    phi = np.where(sigma > 0, inner, TWO_PI - inner)
    phi[~mesh.is_boundary_vertex] = TWO_PI
    return phi


def _bounded(system, x: np.ndarray, *args) -> tuple[np.ndarray, sp.csr_matrix | None]:
    """The signed system, undefined (NaN, so the line search backs off) once |ϱ| ≥ π/2."""
    if np.all(np.abs(x) < np.pi / 2):
        return system(x, *args)
    return np.full(len(x), np.nan), None


@dataclass
class _Newton:
    """Where the float64 Newton iteration stopped, and why if it failed."""

    x: np.ndarray
    jacobian: sp.csr_matrix
    history: list[float]
    steps: list[float]
    iterations: int
    failure: str | None


def _newton(x: np.ndarray, system, why, options: ODCPOptions) -> _Newton:
    """Damped Newton with an Armijo line search until ‖F‖∞ ≤ tol or a failure.

    ``system(x, jacobian)`` gives (F, J); ``why(x, ‖F‖∞, iterations)`` the failure message.
    """
    F, J = system(x, True)
    history = [float(np.max(np.abs(F)))]
    steps: list[float] = []
    it = 0
    while history[-1] > options.tol and it < options.max_iter:
        it += 1
        try:
            dx = spla.splu(J.tocsc(), permc_spec="COLAMD").solve(-F)
        except RuntimeError:
            return _Newton(x, J, history, steps, it, "singular Jacobian: " + why(x, history[-1], it))
        f0 = 0.5 * float(F @ F)
        lam = 1.0
        while True:
            x_new = x + lam * dx
            F_new, _ = system(x_new, False)
            if np.all(np.isfinite(F_new)) and 0.5 * float(F_new @ F_new) <= (1 - 2 * options.armijo * lam) * f0:
                break
            lam *= 0.5
            if lam < options.min_step:
                return _Newton(x, J, history, steps, it, why(x, history[-1], it))
        x = x_new
        F, J = system(x, True)
        history.append(float(np.max(np.abs(F))))
        steps.append(lam)
    failure = None if history[-1] <= options.tol else why(x, history[-1], it)
    return _Newton(x, J, history, steps, it, failure)


def _polish(x: np.ndarray, J: sp.csr_matrix, residual_ld, history: list[float]) -> np.ndarray:
    """Newton refinement with residuals in extended precision (float64 Jacobian).

    A float64 residual has a round-off floor of a few 1e-15 rad; summed over the loops of a
    large net that floor becomes the layout's closure error. Two refinement steps in long
    double bring the angle defects to ~1e-18, so a 200 × 200 net still closes to ~1e-14.
    ``residual_ld(x)`` evaluates F in long double.
    """
    g = x.astype(np.longdouble)
    lu = spla.splu(J.tocsc(), permc_spec="COLAMD")
    for _ in range(2):
        g = g - lu.solve(residual_ld(g).astype(np.float64)).astype(np.longdouble)
    history.append(float(np.max(np.abs(residual_ld(g)))))
    return g


def _signed_failure_reason(t: float, res: float, it: int, options: ODCPOptions) -> str:
    return (f"ODCP Newton through the folds did not converge after {it} iterations "
            f"(‖F‖∞ = {res:.2e} > {options.tol:g}): t = {t:.8g} is beyond the feasible range for "
            "this net or the patch is too far from the smooth pattern near a parabolic line; "
            "use a smaller step or t closer to 1")


def _failure_reason(gamma: np.ndarray, t: float, res: float, it: int, options: ODCPOptions) -> str:
    r = 2.0 * np.arctan(np.exp(gamma))
    if r.min() < 1e-4 or not np.all(np.isfinite(gamma)):
        return (f"ODCP radii collapsing (min r = {r.min():.2e} after {it} iterations): t = {t:.8g} "
                "is beyond the feasible range for this net; use a smaller step or t closer to 1")
    return (f"ODCP Newton did not converge after {it} iterations (‖F‖∞ = {res:.2e} > {options.tol:g}): "
            "the boundary angles are inconsistent with the net or t is too large")

