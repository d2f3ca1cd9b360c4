"""The boundary of a whole film's S-CMC fitted to the film: an outer least-squares problem on
the chord targets of the boundary nodes.

The whole-film route solves the ODCP with its boundary nodes' edges as long as the film's chords
(:func:`scmc.dirichlet.solve_signed_odcp_edge_lengths`). That is exact for the packing but only
a guess for the shape: where a parabolic line meets a wire, the S-CMC's corner cells bend away
from the film by more than 1 % of the span. The targets are therefore the unknowns of a fit:

- **unknowns** c (K,): L = L₀ + s · B c, B hat functions along each boundary loop (about
  :data:`FIT_BASIS` in all, by the loops' lengths), s the median target: the fit bends the
  boundary, it does not move single nodes;
- **residual**: per node, the distance of the S-CMC, placed by the best similarity onto the
  net's points, to the film; minimised in the :data:`FIT_NORM`-norm, close to the largest
  distance and smooth enough for Gauss–Newton;
- **sensitivities**: the packing's exactly, by the implicit function theorem on the ODCP's own
  Jacobian at the solution (dx/dL = J⁻¹ on the length rows: one sparse LU per step, K solves);
  the layout and the placed S-CMC of x + h dx/dc_k, which are explicit in x, by a forward
  difference, projected on the direction from each node's closest point on the film;
- **steps**: Levenberg–Marquardt, a step kept only if it lowers the norm (with the packing
  solved again exactly at the new targets), at most :data:`FIT_STEPS` of them, stopping when a
  step gains less than :data:`FIT_GAIN` (:data:`FIT_GAIN_ABOVE` while a wire is above its
  goal). The positions' derivative is kept from step to step
  (the directions from the film are taken anew) and taken again only when no step succeeds
  with it.

The interior stays exact: every packing the fit keeps is a converged ODCP, whatever its targets.
Tellier et al. (AAG 2018, Sec. 7) name this outer loop as the way to reach boundaries that are
not planar curvature lines.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import scipy.sparse.linalg as spla

from ..dirichlet import edge_length_system, solve_signed_odcp_edge_lengths
from ..discrete import discrete_gauss_map, scmc_mesh
from ..layout import layout_on_sphere
from ..mesh import QuadMesh
from ..odcp import ODCPOptions, ODCPResult, Packing, packing_from_signed
from .distance import distance_to_surface
from .reach import NODE_GOAL, WireReach, place_on  # NODE_GOAL: a wire's gap is weighted by
# NODE_GOAL / its own goal, so the norm weighs each residual against what it is allowed
from .trisurface import TriSurface

FIT_BASIS = 64          # hat functions along the boundary, in all
FIT_NORM = 8            # the p of the p-norm of the distances that is minimised
FIT_STEPS = 80          # Levenberg–Marquardt steps at most
FIT_GAIN = 0.002        # a step gaining less (relative, in the norm) ends the fit ...
FIT_GAIN_ABOVE = 2e-4   # ... or this little, while a wire is still above its goal: the fits of
                        # nets past the wires creep (the norm's largest residual changes hands)
FIT_FD = 1e-6           # forward-difference step in c for the layout and the S-CMC
FIT_TRIES = 8           # damping increases before a step is given up


@dataclass
class BoundaryFit:
    """The fitted chord targets and how the fit went (``info`` as written to ``meta``; its wall
    time apart, in ``seconds``, so that the file does not depend on the machine)."""

    lengths: np.ndarray                 # (V,) the fitted targets L
    odcp: ODCPResult                    # the packing solved at them
    info: dict[str, Any] = field(default_factory=dict)
    seconds: float = 0.0


@dataclass
class _Measure:
    """The placed S-CMC of one packing: its nodes X, the residuals d over the span (the
    distances to the film of the nodes on it, then the wire samples' gaps to the S-CMC's
    faces), per such node the unit vector u from its closest point on the film to it (the
    film's normal where the node lies on the film): the gradient of its distance; per wire
    sample the face over it and the sign of its gap."""

    X: np.ndarray
    d: np.ndarray
    u: np.ndarray
    nodes: np.ndarray | None = None     # (V,) bool: the nodes whose distances d begins with
    wire_faces: np.ndarray | None = None
    wire_sign: np.ndarray | None = None


@dataclass
class _Problem:
    mesh: QuadMesh
    t: float
    normals: np.ndarray
    target: np.ndarray                  # the net's points on the film: where the S-CMC is placed
    film: TriSurface
    phi: np.ndarray | None
    options: ODCPOptions
    span: float
    acceptable: Callable[[Packing], bool] | None
    reach: WireReach | None = None

    @property
    def wire_weight(self) -> float:
        return NODE_GOAL / self.reach.tol if self.reach is not None else 1.0

    @property
    def on_film(self) -> np.ndarray:
        return np.ones(self.mesh.n_vertices, bool) if self.reach is None else self.reach.on_film

    def placed(self, x: np.ndarray) -> np.ndarray:
        """(V, 3) the S-CMC of the signed radii x, placed as the route places it (the best
        similarity onto the net's points on the film), in the film's units."""
        packing = packing_from_signed(x, self.mesh.n_vertices, self.t, False)
        lay = layout_on_sphere(self.mesh, packing, self.normals)
        G = discrete_gauss_map(lay.vertex_centres, packing.R_vertex)
        X = np.asarray(scmc_mesh(self.mesh, G, packing, "plus", lay.edge_tangents)[0], float)
        return place_on(X, self.target, self.on_film, self.reach, self.normals, self.mesh.faces)

    def measure(self, x: np.ndarray) -> _Measure:
        """The placed S-CMC of x, its residuals and their gradients."""
        X = self.placed(x)
        on = self.on_film if self.reach is None else self.reach.inside(X)
        d, foot = distance_to_surface(self.film, X[on])
        u = X[on] - foot
        at = d <= 1e-12 * self.span
        u[at] = self.normals[on][at]
        m = _Measure(X, d / self.span, u / np.linalg.norm(u, axis=1)[:, None], nodes=on)
        if self.reach is not None:
            r, faces = self.reach.residuals(X, self.mesh.faces)
            m.d = np.r_[m.d, self.wire_weight * np.abs(r) / self.span]
            m.wire_faces, m.wire_sign = faces, np.where(r < 0, -1.0, 1.0)
        return m

    def jacobian(self, P: np.ndarray, m: _Measure) -> np.ndarray:
        """(rows of d, K) ∂d/∂c from the positions' derivative P (V, 3, K)."""
        A = np.einsum("vik,vi->vk", P[m.nodes], m.u) / self.span
        if self.reach is None:
            return A
        quads, f = self.mesh.faces, m.wire_faces
        tau = 1e-6 * self.span / max(float(np.abs(P).max()), 1e-300)
        r0 = self.reach.residuals(m.X, quads, f)[0]
        Aw = np.stack([(self.reach.residuals(m.X + tau * P[:, :, k], quads, f)[0] - r0) / tau
                       for k in range(P.shape[2])], axis=1)
        return np.vstack([A, self.wire_weight * Aw * m.wire_sign[:, None] / self.span])

    def per_wire(self, m: _Measure) -> list[float]:
        """Per wire its largest gap over the span."""
        if self.reach is None:
            return []
        n = int(m.nodes.sum())
        g = m.d[n:n + len(self.reach.samples)] / self.wire_weight
        return [float(g[self.reach.sample_wire == k].max()) for k in range(len(self.reach.wires.wires))]

    def within_goal(self, m: _Measure) -> bool:
        """The nodes within NODE_GOAL of the span and the wires and mirrors within their goal."""
        node, wire = self.split(m)
        return node <= NODE_GOAL and wire <= self.reach.tol

    def split(self, m: _Measure) -> tuple[float, float]:
        """The largest node distance and the largest wire gap or mirror offset, over the span."""
        n = int(m.nodes.sum())
        return float(m.d[:n].max()), float(m.d[n:].max()) / self.wire_weight if len(m.d) > n else 0.0

    def solve(self, x0: np.ndarray, lengths: np.ndarray) -> ODCPResult:
        return solve_signed_odcp_edge_lengths(self.mesh, self.t, x0, lengths, self.options, self.phi)


def fit_boundary_lengths(mesh: QuadMesh, t: float, normals: np.ndarray, target: np.ndarray,
                         film: TriSurface, odcp: ODCPResult, lengths: np.ndarray,
                         phi: np.ndarray | None = None,
                         options: ODCPOptions = ODCPOptions(), bar=None,
                         acceptable: Callable[[Packing], bool] | None = None,
                         reach: WireReach | None = None) -> BoundaryFit:
    """Fit the chord targets ``lengths`` (V,) of the edge-length solve ``odcp`` so that its
    S-CMC lies on ``film`` (see the module docstring). ``target`` are the net's points on the
    film (where the S-CMC is placed by a similarity), ``phi`` the boundary angles the solve
    keeps; ``bar`` (a :class:`scmc.progress.Bar`) counts the steps; ``acceptable(packing)``
    refuses a step whose packing folds where the surface does not. With ``reach`` (a net past
    the fixed wires) the residuals are the distances of the nodes on the film and the gaps
    of the wires to the S-CMC's faces."""
    clock = time.perf_counter()
    pb = _Problem(mesh, t, normals, target, film, phi, replace(options, polish=False), film.span,
                  acceptable, reach)
    x = odcp.packing.signed_all()
    V = mesh.n_vertices
    _, rows, verts = edge_length_system(mesh, t, np.where(x[:V] < 0, -1, 1), lengths, phi)
    B = _hat_basis(mesh, verts, target)
    scale = float(np.median(lengths[verts]))
    c = np.zeros(B.shape[1])
    m = pb.measure(x)
    before, f = pb.split(m), _norm(m.d)
    wire_before = pb.per_wire(m)
    mu, steps, kept, P, fresh = 1e-2, 0, odcp, None, False
    while steps < FIT_STEPS:
        if P is None:        # the positions' derivative, kept while the steps succeed with it
            P, fresh = _position_sensitivity(pb, x, m.X, lengths + scale * (B @ c), rows, verts,
                                             B * scale), True
        A = pb.jacobian(P, m)
        trial = _damped_step(pb, x, lengths, scale, B, c, m.d, f, A, mu)
        if trial is None:
            if fresh:
                break
            P = None         # taken where the packing was: taken again here
            continue
        fresh = False
        c_new, res, m, f_new, mu = trial
        gain = (f - f_new) / f
        c, kept, x, f, steps = c_new, res, res.packing.signed_all(), f_new, steps + 1
        if bar is not None:
            node, wire = pb.split(m)
            bar.advance(note=f"largest distance {100 * node:.3g} % of the span"
                        + (f", wire {100 * wire:.3g} %" if reach is not None else ""))
        if gain < (FIT_GAIN if reach is None or pb.within_goal(m) else FIT_GAIN_ABOVE):
            break
    fitted = lengths.copy()
    fitted[verts] = (lengths + scale * (B @ c))[verts]
    if steps:   # the fit's packings skip the polish; the kept one is solved with the caller's options
        kept = solve_signed_odcp_edge_lengths(mesh, t, x, fitted, options, phi).require()
    after = pb.split(m)
    return BoundaryFit(lengths=fitted, odcp=kept, info={
        "unknowns": int(B.shape[1]), "steps": steps, "norm": FIT_NORM,
        "max_over_span_before": before[0], "max_over_span_after": after[0],
        **({"wire_over_span_before": before[1], "wire_over_span_after": after[1],
            "wire_before_per_wire": wire_before} if reach else {}),
        "largest_change": float(np.abs(scale * (B @ c))[verts].max() / scale) if len(verts) else 0.0},
        seconds=time.perf_counter() - clock)


def _norm(d: np.ndarray) -> float:
    return float(np.sum(d ** FIT_NORM) ** (1.0 / FIT_NORM))


def _hat_basis(mesh: QuadMesh, verts: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(V, K) hat functions along each boundary loop, on the vertices with a length row; each
    loop from its node of least (x, y, z) at ``points``, so that the basis does not depend on
    how the net's nodes are numbered."""
    loops = [np.roll(lp, -int(np.lexsort(points[lp].T[::-1])[0]))
             for lp in (np.asarray(lp) for lp in mesh.boundary_loops)]
    total = sum(len(lp) for lp in loops)
    columns = []
    for lp in loops:
        n = len(lp)
        k = max(4, int(round(FIT_BASIS * n / total)))
        pos = np.arange(n)
        for centre in np.linspace(0.0, n, k, endpoint=False):
            hat = np.zeros(mesh.n_vertices)
            gap = np.abs(((pos - centre + n / 2) % n) - n / 2)
            hat[lp] = np.clip(1.0 - gap / (n / k), 0.0, None)
            columns.append(hat)
    B = np.stack(columns, axis=1)
    keep = np.zeros(mesh.n_vertices, bool)
    keep[verts] = True
    B[~keep] = 0.0
    return B[:, np.abs(B).sum(axis=0) > 0]


def _position_sensitivity(pb: _Problem, x: np.ndarray, X: np.ndarray, lengths: np.ndarray,
                          rows: np.ndarray, verts: np.ndarray, dL: np.ndarray) -> np.ndarray:
    """(V, 3, K) ∂(placed S-CMC)/∂c: the packing's derivative by the implicit function theorem
    (F = 0 at x; ∂F/∂L = −I on the length rows), the layout's and the placement's by a forward
    difference along it from X, the placed S-CMC of x. The distances' derivative is its
    projection on the directions from the film (:class:`_Measure`)."""
    system, _, _ = edge_length_system(pb.mesh, pb.t, np.where(x[:pb.mesh.n_vertices] < 0, -1, 1),
                                      lengths, pb.phi)
    _, J = system(x, True)
    lu = spla.splu(J.tocsc())
    P = np.zeros(X.shape + (dL.shape[1],))
    for k in range(dL.shape[1]):
        rhs = np.zeros(J.shape[0])
        rhs[rows] = dL[verts, k]
        P[:, :, k] = (pb.placed(x + FIT_FD * lu.solve(rhs)) - X) / FIT_FD
    return P


def _damped_step(pb: _Problem, x: np.ndarray, lengths: np.ndarray, scale: float, B: np.ndarray,
                 c: np.ndarray, d: np.ndarray, f: float, A: np.ndarray, mu: float):
    """A Levenberg–Marquardt step on the p-norm (Gauss–Newton on d^(p/2)), its damping raised
    until the solved packing lowers the norm; None when none does."""
    w = (d / max(d.max(), 1e-300)) ** (FIT_NORM / 2 - 1)
    Aw = A * w[:, None]
    g = Aw.T @ (w * d)
    M = Aw.T @ Aw
    K = len(c)
    for _ in range(FIT_TRIES):
        dc = -np.linalg.solve(M + mu * np.trace(M) / K * np.eye(K), g)
        res = pb.solve(x, lengths + scale * (B @ (c + dc)))
        # a kept packing folds only where the surface does: the fit bends the boundary, it
        # does not move a parabolic line away from the film's
        ok = res.success and (pb.acceptable is None or pb.acceptable(res.packing))
        if ok:
            m = pb.measure(res.packing.signed_all())
            f_new = _norm(m.d)
            if f_new < f:
                return c + dc, res, m, f_new, max(mu / 3, 1e-6)
        mu *= 4
    return None
