"""The periodic net of a film with a hole, its ODCP and the closing of its layout around it.

The chart of :mod:`scmc.net.annulus` goes on here to the net and the packing:

1. the zeros of the Laurent fit become cone vertices (:func:`scmc.net.cone_net.insert_zeros`)
   and :func:`scmc.net.cones.cone_chart` integrates the fitted field on the film cut open
   from every odd cone to a wire *and* from the drum to the outer wire
   (:func:`scmc.net.annulus.through_path`); that cut's transition w ↦ σw + c is rounded to a
   grid map like the cones, so the traced grid (:func:`scmc.net.trace.cone_grid`) closes
   around the hole: a net with a period;
2. the packing is the whole-film route's first solve (:mod:`scmc.dirichlet`): signed radii
   through the folds, the boundary's held at the start of a regular isothermic grid;
3. what that packing leaves open around the hole is measured on one fixed incidence and one
   fixed edge that close a loop around it (:func:`seam_residual`): the rotation by which the
   layout on the sphere comes back (three conditions) and the period of the Combescure
   1-form dM (three more; both vanish for an S-CMC of the annulus);
4. :func:`close_seam` fits t and the boundary's chord targets (smooth modes along each wire)
   to those six conditions by Gauss–Newton, every step an exactly converged ODCP;
5. :func:`fit_closed` then moves the closed packing towards the film with the seam kept
   closed (least squares within the linearised conditions, projected back onto them).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import TYPE_CHECKING, Callable

import numpy as np

from ..errors import SCMCError
from ..mesh import QuadMesh
from .annulus import LaurentHopf, chart_step, fit_laurent, hole_loops, through_path, zeros_in_annulus
from .conformal import conformal_map, dz_dzeta
from .curvature import Curvature
from .trisurface import TriSurface

if TYPE_CHECKING:
    from ..odcp import Packing
    from ..scmc_mesh import SCMCMesh
    from .cones import ConeChart

CONE_Q = 0.3                # |q| < this × H: next to a cone, the start takes the measured half-arcs
FD_STEP = 1e-6              # relative step of the finite differences of the seam residual
ORDER = 6                   # boundary modes up to cos/sin 2π·ORDER·s along each wire
REREAD = 1e-6               # holonomy (rad) below which the period's edge is chosen again


@dataclass
class AnnulusNet:
    """The traced periodic net of a film with a hole and the start of its packing."""

    mesh: QuadMesh
    points: np.ndarray
    normals: np.ndarray
    rho_start: np.ndarray         # (V + F,) signed small radii (H = 1)
    t: float
    step: float
    fit: LaurentHopf
    info: dict = field(default_factory=dict)


def annulus_chart(surf: TriSurface, curv: Curvature, H: float, edge_length: float
                  ) -> tuple[ConeChart, LaurentHopf, float]:
    """(the rounded cone chart with its through cut, the Laurent fit, ε)."""
    from .cone_net import CONE_DISC, insert_zeros
    from .cones import cone_chart
    from .holomorphic import HopfZero
    from .umbilics import Umbilic

    z = conformal_map(surf)
    outer, inner = hole_loops(surf, z)
    fit = fit_laurent(surf, curv, z, inner)
    roots = zeros_in_annulus(fit, z[outer], z[inner])
    # simple zeros only: a Laurent fit has no symmetry that would merge roots into higher orders
    zeros = SimpleNamespace(zeros=[HopfZero(order=1, z=complex(r), roots=(complex(r),)) for r in roots])
    full, zf, cones, _ = insert_zeros(surf, z, zeros)
    eps = chart_step(surf, fit, z, H, edge_length)

    def field(s: TriSurface, c: Curvature) -> np.ndarray:
        return np.conj(fit.Q(zf[s.faces].mean(axis=1)) * dz_dzeta(s, zf) ** 2)

    umb = [Umbilic(order=1, position=full.vertices[c], vertex=c, index_vertices=(),
                   face=int(np.nonzero((full.faces == c).any(axis=1))[0][0])) for c in cones]
    chart = cone_chart(full, umb, H, lambda area: eps, field=field, inserted=cones,
                       cone_disc=CONE_DISC, through=through_path)
    return chart, fit, eps


def annulus_net(surf: TriSurface, curv: Curvature, H: float, edge_length: float) -> AnnulusNet:
    """The film's periodic net and the signed start of its packing (as the whole-film route)."""
    from ..folds import curvature_signs
    from .trace import cone_grid
    from .whole_film import grid_small_radii

    chart, fit, eps = annulus_chart(surf, curv, H, edge_length)
    grid = cone_grid(chart.surf, chart)
    m, cs = grid.mesh, chart.surf
    P = grid.interpolate(cs, cs.vertices)
    N = grid.interpolate(cs, chart.curv.normals)
    N /= np.linalg.norm(N, axis=1)[:, None]
    area_q = cs.face_areas * np.abs(chart.curv.hopf)
    num = np.bincount(cs.faces.ravel(), np.repeat(area_q, 3), minlength=cs.n_vertices)
    den = np.bincount(cs.faces.ravel(), np.repeat(cs.face_areas, 3), minlength=cs.n_vertices)
    qv = grid.interpolate(cs, num / den) / H
    q = np.r_[qv, qv[m.faces].mean(axis=1)]
    measured = curvature_signs(m, P, N)[2]
    r = np.where(q < CONE_Q, np.abs(measured), grid_small_radii(q, eps))
    rho = np.where(1.0 - q ** 2 < 0, -1.0, 1.0) * np.maximum(r, 1e-6)
    info = {"through": chart.info["through"], "transitions": chart.info["transitions"],
            "flipped_faces": chart.info["flipped_faces"], "cones": len(chart.cone_vertices)}
    return AnnulusNet(mesh=m, points=P, normals=N, rho_start=rho, t=float(np.sqrt(1 + eps ** 2)),
                      step=eps, fit=fit, info=info)


@dataclass(frozen=True)
class Seam:
    """Where the residual around the hole is read: the layout's root, an incidence (corner)
    and an edge whose fundamental loops in the breadth-first trees go round the hole."""

    root: int
    corner: int
    edge: int


def _sphere_frames(mesh: QuadMesh, packing: Packing, root: int
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The layout of :func:`scmc.layout.layout_on_sphere` (positions and frames of every
    centre along its tree), with every incidence's prediction of its face centre and frame."""
    from ..graph import bfs_tree
    from ..layout import _corner_angles, _transfer

    V = mesh.n_vertices
    alpha, beta, dist, _ = _corner_angles(mesh, packing)
    cv, cf = mesh.he_origin, np.arange(mesh.n_corners) // 4 + V
    tree = bfs_tree(V + mesh.n_faces, cv, cf, root)
    P = np.zeros((V + mesh.n_faces, 3), dtype=dist.dtype)
    E = np.zeros_like(P)
    P[root], E[root] = [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]
    for ch, pa, co in tree.levels():
        fv = pa < V
        P[ch], E[ch] = _transfer(P[pa], E[pa], np.where(fv, alpha[co], beta[co]), dist[co],
                                 np.where(fv, beta[co], alpha[co]))
    Qp, Qe = _transfer(P[cv], E[cv], alpha, dist, beta)
    return P[cf], E[cf], Qp, Qe


def _holonomy(P: np.ndarray, E: np.ndarray, Qp: np.ndarray, Qe: np.ndarray, corner: int) -> np.ndarray:
    """The rotation vector taking the placed frame of the corner's face onto its prediction."""
    from scipy.spatial.transform import Rotation

    placed = np.column_stack([P[corner], E[corner], np.cross(P[corner], E[corner])]).astype(float)
    pred = np.column_stack([Qp[corner], Qe[corner], np.cross(Qp[corner], Qe[corner])]).astype(float)
    return Rotation.from_matrix(pred @ placed.T).as_rotvec()


def _edge_mismatch(mesh: QuadMesh, packing: Packing, root: int) -> tuple[np.ndarray, float]:
    """(E, 3) X_b − X_a − (edge vector) of M+ integrated along its tree from ``root``, and
    the span of M."""
    from ..discrete import discrete_gauss_map, edge_vectors, integrate_edges, sphere_radii
    from ..layout import layout_on_sphere

    lay = layout_on_sphere(mesh, packing, None, root=root)
    G = discrete_gauss_map(lay.vertex_centres, packing.R_vertex)
    vec = edge_vectors(mesh, G, sphere_radii(packing, "plus"), "plus", lay.edge_tangents, packing)
    X, _ = integrate_edges(mesh, vec, root)
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    return np.asarray(X[b] - X[a] - vec, float), float(np.linalg.norm(np.ptp(np.asarray(X, float), axis=0)))


def find_seam(mesh: QuadMesh, packing: Packing, root: int = 0) -> Seam:
    """The incidence and the edge with the largest mismatch of a packing whose layout does
    not close around the hole: their loops are the ones that go round it."""
    P, E, Qp, Qe = _sphere_frames(mesh, packing, root)
    d, _ = _edge_mismatch(mesh, packing, root)
    return Seam(root=root, corner=int(np.argmax(np.linalg.norm(Qp - P, axis=1))),
                edge=int(np.argmax(np.linalg.norm(d, axis=1))))


def seam_residual(mesh: QuadMesh, packing: Packing, seam: Seam) -> np.ndarray:
    """(6,) the holonomy's rotation vector (rad) and the Combescure period over M's span."""
    P, E, Qp, Qe = _sphere_frames(mesh, packing, seam.root)
    d, span = _edge_mismatch(mesh, packing, seam.root)
    return np.r_[_holonomy(P, E, Qp, Qe, seam.corner), d[seam.edge] / span]


def boundary_modes(mesh: QuadMesh, points: np.ndarray, order: int = ORDER) -> np.ndarray:
    """(V, M) smooth modes along each boundary loop: 1, cos 2πks, sin 2πks (k ≤ order) of the
    arclength fraction s, zero off that loop; the held radii move by them, not node by node."""
    cols = []
    for loop in mesh.boundary_loops:
        seg = np.linalg.norm(points[np.roll(loop, -1)] - points[loop], axis=1)
        s = np.r_[0.0, np.cumsum(seg)[:-1]] / seg.sum()
        basis = [np.ones_like(s)] + [f(2 * np.pi * k * s) for k in range(1, order + 1) for f in (np.cos, np.sin)]
        for b in basis:
            col = np.zeros(mesh.n_vertices)
            col[loop] = b
            cols.append(col)
    return np.column_stack(cols)


def boundary_solver(net: AnnulusNet, H: float, lengths: bool, order: int = ORDER
                    ) -> tuple[Callable[[np.ndarray, np.ndarray], Packing], int, list[float]]:
    """(solve, number of unknowns, ODCP residual of every solve): solve(p, warm) is the
    packing for the unknowns p = (log(t² − 1) shift, mode weights), with ``lengths`` the
    boundary's chord targets L₀ · exp(B p) (the whole-film route's second solve, L₀ the
    film's chords), otherwise its held radii ϱ₀ · exp(B p)."""
    from ..dirichlet import solve_signed_odcp_edge_lengths, solve_signed_odcp_fixed_boundary

    m = net.mesh
    B = boundary_modes(m, net.points, order)
    bd = m.is_boundary_vertex
    a, b = m.edges[:, 0], m.edges[:, 1]
    chord = np.linalg.norm(net.points[a] - net.points[b], axis=1) * H
    L0 = np.bincount(a, chord, minlength=m.n_vertices) + np.bincount(b, chord, minlength=m.n_vertices)
    residuals: list[float] = []

    def solve(p: np.ndarray, warm: np.ndarray) -> Packing:
        t = float(np.sqrt(1 + net.step ** 2 * np.exp(p[0])))
        scale = np.exp(B @ p[1:])
        if lengths:
            res = solve_signed_odcp_edge_lengths(m, t, warm, L0 * scale)
        else:
            rho = warm.copy()
            rho[:m.n_vertices][bd] = net.rho_start[:m.n_vertices][bd] * scale[bd]
            res = solve_signed_odcp_fixed_boundary(m, t, rho)
        if not res.success:
            raise SCMCError(f"the packing does not converge while closing the seam: {res.message}")
        residuals.append(float(res.residual))
        return res.packing
    return solve, 1 + B.shape[1], residuals


@dataclass
class SeamFit:
    """The closing of :func:`close_seam`: the residual's norm after every step, the unknowns
    reached (log(t² − 1) shift, mode weights), the packing before and after, where the
    residual was read and its last value, the largest ODCP residual over all solves, their
    number and the t reached."""

    history: list[float]
    unknowns: np.ndarray
    packing: Packing
    first: Packing
    seam: Seam
    residual: np.ndarray
    odcp_residual_max: float
    solves: int
    t: float


def close_seam(net: AnnulusNet, H: float, lengths: bool = True, max_steps: int = 30,
               tol: float = 1e-12, order: int = ORDER) -> SeamFit:
    """Gauss–Newton on the unknowns of :func:`boundary_solver` towards a zero seam residual:
    the minimum-norm step (more unknowns than the six conditions), halved until the residual
    falls."""
    m = net.mesh
    solve, n, residuals = boundary_solver(net, H, lengths, order)
    p = np.zeros(n)
    pk = first = solve(p, net.rho_start)
    seam = find_seam(m, pk)
    f = seam_residual(m, pk, seam)
    history, reread = [float(np.linalg.norm(f))], False
    while history[-1] > tol and len(history) <= max_steps:
        J = np.column_stack([(seam_residual(m, solve(p + FD_STEP * e, pk.signed_all()), seam) - f) / FD_STEP
                             for e in np.eye(len(p))])
        dp = np.linalg.lstsq(J, -f, rcond=None)[0]
        for _ in range(8):
            try:
                trial = solve(p + dp, pk.signed_all())
                ft = seam_residual(m, trial, seam)
            except SCMCError:
                ft = None
            if ft is not None and np.linalg.norm(ft) < history[-1]:
                break
            dp = dp / 2
        else:
            break
        p, pk, f = p + dp, trial, ft
        if not reread and np.linalg.norm(f[:3]) < REREAD:
            # Until the layout closes, the edge vectors come from two sheets of G, and the
            # edge that mismatched most may have closed a loop that does not go round the
            # hole; once it closes only those that do mismatch: the period is read again there
            d, _ = _edge_mismatch(m, pk, seam.root)
            seam = Seam(seam.root, seam.corner, int(np.argmax(np.linalg.norm(d, axis=1))))
            f, reread = seam_residual(m, pk, seam), True
        history.append(float(np.linalg.norm(f)))
    return SeamFit(history=history, unknowns=p, packing=pk, first=first, seam=seam, residual=f,
                   odcp_residual_max=max(residuals), solves=len(residuals),
                   t=float(np.sqrt(1 + net.step ** 2 * np.exp(p[0]))))


def closed_scmc(net: AnnulusNet, packing: Packing, H: float
                ) -> tuple[SCMCMesh, np.ndarray, float, float]:
    """The S-CMC M+ of a packing on the periodic net in the film's units (scale 1/H), moved
    onto the film by the rigid motion that fits its nodes best, and the distance of every
    node to its point of the net on the film. Every edge of the periodic net is integrated,
    so M's closing around the hole is in ``scmc_mesh``'s mismatch (returned third, in the
    film's units), and the layout's in its closure (fourth)."""
    from ..discrete import discrete_gauss_map, scmc_mesh
    from ..layout import layout_on_sphere
    from ..scmc_mesh import SCMCMesh
    from scipy.spatial.transform import Rotation

    m = net.mesh
    lay = layout_on_sphere(m, packing, net.normals)
    G = discrete_gauss_map(lay.vertex_centres, packing.R_vertex)
    X, rho, mismatch = scmc_mesh(m, G, packing, "plus", lay.edge_tangents)
    s = 1.0 / H
    X = np.asarray(X, float) * s
    c_x, c_p = X.mean(axis=0), net.points.mean(axis=0)
    rot, _ = Rotation.align_vectors(net.points - c_p, X - c_x)
    Xp = rot.apply(X - c_x) + c_p
    Gp = rot.apply(np.asarray(G, float))
    sv, _ = packing.signs()
    mesh = SCMCMesh(vertices=Xp, faces=m.faces.copy(), edges=m.edges.copy(), family=m.family.copy(),
                    gauss=Gp, sphere_radius=np.asarray(rho, float) * s,
                    curvature_sign=sv.astype(np.int64), t=float(packing.t), scale=s, units="m")
    return mesh, np.linalg.norm(Xp - net.points, axis=1), float(mismatch) * s, float(lay.closure)


@dataclass
class FilmFit:
    """:func:`fit_closed`: the closed packing nearest the film that it reached, its unknowns,
    and per step the nodes' largest and median distance to the film over its span."""

    packing: Packing
    unknowns: np.ndarray
    history: list[tuple[float, float]]


def fit_closed(net: AnnulusNet, H: float, closed: SeamFit, span: float, order: int = ORDER,
               max_steps: int = 8, gain: float = 0.002, norm: int = 2) -> FilmFit:
    """The closed packing moved towards the film: the whole-film route's boundary fit with the
    seam kept closed. Each step is the Gauss–Newton step (Levenberg–Marquardt damping) of the
    nodes' distances to their points on the film in the ``norm`` (2: the offsets' sum of
    squares; 8, as the whole-film route, close to the largest), within the linearised closing
    conditions (a KKT system), then projected back onto them by minimum-norm Gauss–Newton; it
    is kept when the norm falls, until a step gains less than ``gain``."""
    solve, n, _ = boundary_solver(net, H, True, order)
    m, seam = net.mesh, closed.seam
    scale = [span]

    def evaluate(p: np.ndarray, warm: Packing):
        pk = solve(p, warm.signed_all())
        mesh, dist, _, _ = closed_scmc(net, pk, H)
        # the residual whose sum of squares is the norm: (d/s)^(norm/2) per node
        g = (mesh.vertices - net.points).ravel() / span if norm == 2 else (dist / scale[0]) ** (norm // 2)
        return pk, seam_residual(m, pk, seam), g, dist

    def project(p: np.ndarray, warm: Packing):
        pk, f, r, d = evaluate(p, warm)
        for _ in range(6):
            if np.linalg.norm(f) < 1e-12:
                break
            J = np.column_stack([(evaluate(p + FD_STEP * e, pk)[1] - f) / FD_STEP for e in np.eye(n)])
            p = p + np.linalg.lstsq(J, -f, rcond=None)[0]
            pk, f, r, d = evaluate(p, pk)
        return p, (pk, f, r, d)

    p = closed.unknowns.copy()
    pk, f, r, d = evaluate(p, closed.packing)
    scale[0] = float(d.max())                 # the largest distance is 1 in the 8-norm's terms
    pk, f, r, d = evaluate(p, closed.packing)
    history, mu = [(float(d.max() / span), float(np.median(d) / span))], 1e-3
    for _ in range(max_steps):
        cols = [evaluate(p + FD_STEP * e, pk) for e in np.eye(n)]
        J = np.column_stack([(c[1] - f) / FD_STEP for c in cols])
        D = np.column_stack([(c[2] - r) / FD_STEP for c in cols])
        for _ in range(6):
            K = np.block([[D.T @ D + mu * np.eye(n), J.T], [J, np.zeros((6, 6))]])
            dp = np.linalg.solve(K, np.r_[-D.T @ r, -f])[:n]
            try:
                p2, trial = project(p + dp, pk)
            except SCMCError:
                trial = None
            if trial is not None and np.linalg.norm(trial[1]) < 1e-11 and np.linalg.norm(trial[2]) < np.linalg.norm(r):
                break
            mu *= 10
        else:
            break
        done = 1 - np.linalg.norm(trial[2]) / np.linalg.norm(r) < gain
        p, (pk, f, r, d), mu = p2, trial, max(mu / 10, 1e-6)
        history.append((float(d.max() / span), float(np.median(d) / span)))
        if done:
            break
    return FilmFit(packing=pk, unknowns=p, history=history)
