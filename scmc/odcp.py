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
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .errors import ConvergenceError, SCMCError
from .mesh import QuadMesh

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

    @property
    def r_all(self) -> np.ndarray:
        """Small radii, vertices then faces (the order of the unknowns), in float64."""
        return np.concatenate([self.r_vertex, self.r_face]).astype(np.float64)

    def tiled(self, copies: int) -> Packing:
        """The packing of ``copies`` copies of the net, copy after copy (float64)."""
        return Packing(*(np.tile(np.asarray(a, float), copies)
                         for a in (self.r_vertex, self.R_vertex, self.r_face, self.R_face)), t=self.t)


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
    n = V + mesh.n_faces
    # Sums by reduceat over the CCW stars (and the 4 corners of each face) rather than
    # bincount, which would round extended-precision terms to float64.
    indptr, star = mesh.vertex_star
    F = np.concatenate([np.add.reduceat((A + B)[star], indptr[:-1]) - target,
                        (C + D).reshape(-1, 4).sum(axis=1) - two_pi(gamma.dtype)])
    if not jacobian:
        return F, None
    Aa, Ab = theta_partials(Rv, rf)
    Ba, Bb = theta_partials(rv, Rf)
    Ca, Cb = theta_partials(rf, Rv)
    Da, Db = theta_partials(Rf, rv)
    drv, dRv, drf, dRf = dr[cv], dR[cv], dr[cf], dR[cf]
    rows = np.concatenate([cv, cv, cf, cf])
    cols = np.concatenate([cv, cf, cf, cv])
    vals = np.concatenate([
        Aa * dRv + Ba * drv,    # ∂F_v/∂γ_v
        Ab * drf + Bb * dRf,    # ∂F_v/∂γ_f
        Ca * drf + Da * dRf,    # ∂F_f/∂γ_f
        Cb * dRv + Db * drv,    # ∂F_f/∂γ_v
    ])
    J = sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
    return F, J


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


def solve_odcp(mesh: QuadMesh, t: float, boundary_angles: np.ndarray | None,
               r_start: np.ndarray, options: ODCPOptions = ODCPOptions()) -> ODCPResult:
    """Solve the ODCP radii by damped Newton on γ = log tan(r/2) (Sec. 4.2).

    ``r_start`` (V + F,) gives the small radii to start from (vertices, then faces), e.g.
    from :func:`scmc.gauss_map.initial_radii`. A failed solve (radii collapsing, t beyond the
    feasible range, stalled line search) is returned with ``success`` False and the reason
    in ``message``; call :meth:`ODCPResult.require` to raise it. Bad input (t < 1, boundary
    angles) raises :class:`SCMCError` at once.
    """
    if not (t >= 1.0 and np.isfinite(t)):
        raise SCMCError(f"t must be a finite number ≥ 1, got {t}")
    start = time.perf_counter()
    target = angle_targets(mesh, boundary_angles)
    gamma = gamma_from_radius(np.clip(r_start, 1e-6, np.pi / 2 - 1e-6))
    newton = _newton(gamma, mesh, target, t, options)
    gamma, failure = newton.gamma, newton.failure
    if failure is None and options.polish:
        gamma = _polish(gamma, newton.jacobian, mesh, target, t, newton.history)
    r, R, _, _ = radii_from_gamma(gamma, np.longdouble(t) if options.polish else t)
    if failure is None and r.min() < options.min_radius:
        failure = _failure_reason(gamma, t, newton.history[-1], newton.iterations, options)
    V = mesh.n_vertices
    packing = Packing(r_vertex=r[:V], R_vertex=R[:V], r_face=r[V:], R_face=R[V:], t=float(t))
    message = failure or (f"converged in {newton.iterations} iterations, "
                          f"‖F‖∞ = {newton.history[-1]:.2e}")
    return ODCPResult(packing=packing, success=failure is None, iterations=newton.iterations,
                      residual_history=newton.history, step_history=newton.steps,
                      time_s=time.perf_counter() - start, message=message)


@dataclass
class _Newton:
    """Where the float64 Newton iteration stopped, and why if it failed."""

    gamma: np.ndarray
    jacobian: sp.csr_matrix
    history: list[float]
    steps: list[float]
    iterations: int
    failure: str | None


def _newton(gamma: np.ndarray, mesh: QuadMesh, target: np.ndarray, t: float,
            options: ODCPOptions) -> _Newton:
    """Damped Newton with an Armijo line search until ‖F‖∞ ≤ tol or a failure."""
    F, J = residual_and_jacobian(gamma, mesh, target, t)
    history = [float(np.max(np.abs(F)))]
    steps: list[float] = []
    it = 0
    while history[-1] > options.tol and it < options.max_iter:
        it += 1
        try:
            dx = spla.splu(J.tocsc(), permc_spec="COLAMD").solve(-F)
        except RuntimeError:
            reason = "singular Jacobian: " + _failure_reason(gamma, t, history[-1], it, options)
            return _Newton(gamma, J, history, steps, it, reason)
        f0 = 0.5 * float(F @ F)
        lam = 1.0
        while True:
            g_new = gamma + lam * dx
            F_new, _ = residual_and_jacobian(g_new, mesh, target, t, jacobian=False)
            if np.all(np.isfinite(F_new)) and 0.5 * float(F_new @ F_new) <= (1 - 2 * options.armijo * lam) * f0:
                break
            lam *= 0.5
            if lam < options.min_step:
                return _Newton(gamma, J, history, steps, it,
                               _failure_reason(gamma, t, history[-1], it, options))
        gamma = g_new
        F, J = residual_and_jacobian(gamma, mesh, target, t)
        history.append(float(np.max(np.abs(F))))
        steps.append(lam)
    failure = None if history[-1] <= options.tol else _failure_reason(gamma, t, history[-1], it, options)
    return _Newton(gamma, J, history, steps, it, failure)


def _polish(gamma: np.ndarray, J: sp.csr_matrix, mesh: QuadMesh, target: np.ndarray, t: float,
            history: list[float]) -> np.ndarray:
    """Newton refinement with residuals in extended precision (float64 Jacobian).

    A float64 residual has a round-off floor of a few 1e-15 rad; summed over the loops of a
    large net that floor becomes the layout's closure error. Two refinement steps in long
    double bring the angle defects to ~1e-18, so a 200 × 200 net still closes to ~1e-14.
    """
    ld = np.longdouble
    g = gamma.astype(ld)
    tl, tgt = ld(t), target.astype(ld)
    tgt[~mesh.is_boundary_vertex] = two_pi(ld)
    lu = spla.splu(J.tocsc(), permc_spec="COLAMD")
    for _ in range(2):
        F, _ = residual_and_jacobian(g, mesh, tgt, tl, jacobian=False)
        g = g - lu.solve(F.astype(np.float64)).astype(ld)
    F, _ = residual_and_jacobian(g, mesh, tgt, tl, jacobian=False)
    history.append(float(np.max(np.abs(F))))
    return g


def _failure_reason(gamma: np.ndarray, t: float, res: float, it: int, options: ODCPOptions) -> str:
    r = 2.0 * np.arctan(np.exp(gamma))
    if r.min() < 1e-4 or not np.all(np.isfinite(gamma)):
        return (f"ODCP radii collapsing (min r = {r.min():.2e} after {it} iterations): t = {t:.8g} "
                "is beyond the feasible range for this net; use a smaller step or t closer to 1")
    return (f"ODCP Newton did not converge after {it} iterations (‖F‖∞ = {res:.2e} > {options.tol:g}): "
            "the boundary angles are inconsistent with the net or t is too large")
