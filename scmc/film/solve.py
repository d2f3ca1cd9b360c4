"""Discrete CMC films: critical points of area at fixed enclosed volume, by continuation and
Newton on the constrained system.

A film is discrete CMC when the normal part of its area gradient is ``lambda`` times the volume
gradient at every movable vertex (Pinkall & Polthier 1993; the survey in Brakke 1992 calls
``lambda`` the *pressure*); its mean curvature is ``H = lambda / 2`` (unit surface tension,
pressure ``2H``), positive when the film bulges toward its normals (a sphere cap with outward
normals has ``H = 1/R``).

Enclosed volume: the film plus, for every curve, the cone from the curve's centre
(:func:`~scmc.film.wires.cap_centre`) over the curve bound a closed cycle; ``V`` is the
signed volume it encloses (positive on the film's normal side).  For a planar curve the cone
is the flat region it bounds, so for a planar boundary ``V`` is the volume between the film and
the boundary's plane; a curve with free edges has its centre on their planes, which then bound
the volume there.

Unknowns (Surface Evolver's ``hessian_normal``): one displacement per movable vertex along its
direction: the unit area-weighted normal inside (the direction of the volume gradient there),
its projection on the plane for a vertex sliding on a plane, the line for a vertex sliding on
two planes.  The directions are taken from the current geometry at every Newton iterate of the
final solve (within one continuation step they stay fixed); tangential positions are set by the
remeshing between continuation steps.  The reported residual is

    rho = || D^T (grad A - lambda grad V) ||_2 / || grad A ||_2,

with ``D`` the unit directions of the film as written (one column per movable vertex) and the
denominator over all vertices, wires included (their tension never vanishes, so rho is defined
for minimal films).
"""

from __future__ import annotations

import time
from contextlib import nullcontext
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import ConvergenceError, SCMCError
from . import energy
from .wires import Boundary, best_fit_plane
from .limits import DEFAULT_MAX_TRIANGLES, check_edge_length
from .triangulation import FIXED, FREE, LINE, PLANE, FilmMesh, delaunay_flips, initial_mesh, min_angle_deg, \
    tangential_smoothing, vertex_normals

MODES = ("volume", "mean_curvature", "height")


class NoSolution(SCMCError):
    """The prescribed volume, mean curvature or height has no film on this boundary."""


class FilmNotConverged(ConvergenceError):
    """The continuation or the final Newton solve did not converge (a failed check: exit 1)."""

    exit_code = 1


@dataclass
class FilmResult:
    """A converged discrete CMC film and every figure of its solve."""

    x: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    mesh: FilmMesh
    mode: str
    target: float
    mean_curvature: float
    volume: float
    area: float
    apex_height: float | None
    residual_history: list[float]
    continuation_steps: int
    flow_iterations: int
    newton_iterations: int
    min_angle_deg: float
    flips: int
    timings: dict[str, float]
    units: str = "m"
    continuation: list[dict] = field(default_factory=list)
    gradient_angle_deg: float | None = None
    edge_length: float = 0.0

    def translated(self, offset: np.ndarray) -> "FilmResult":
        """The film moved by ``offset`` (its figures do not change)."""
        self.x = self.x + offset
        self.mesh.x = self.mesh.x + offset
        self.mesh.centres = self.mesh.centres + offset
        return self

    @property
    def pressure(self) -> float:
        return 2.0 * self.mean_curvature

    @property
    def mean_edge_length(self) -> float:
        """Mean edge length of the film (inflation stretches it beyond the requested one)."""
        e = np.concatenate([self.faces[:, [0, 1]], self.faces[:, [1, 2]], self.faces[:, [2, 0]]])
        e = np.unique(np.sort(e, axis=1), axis=0)
        return float(np.linalg.norm(self.x[e[:, 0]] - self.x[e[:, 1]], axis=1).mean())

    @property
    def residual(self) -> float:
        return self.residual_history[-1]

    def figures(self) -> dict:
        """Every figure, JSON-ready."""
        return {
            "mode": self.mode, "target": self.target, "units": self.units,
            "mean_curvature": self.mean_curvature, "pressure": self.pressure,
            "volume": self.volume, "area": self.area, "apex_height": self.apex_height,
            "vertices": int(len(self.x)), "triangles": int(len(self.faces)),
            "min_angle_deg": self.min_angle_deg, "edge_flips": self.flips,
            "edge_length_requested": self.edge_length,
            "edge_length_mean": self.mean_edge_length,
            "continuation_steps": self.continuation_steps,
            "flow_iterations": self.flow_iterations, "newton_iterations": self.newton_iterations,
            "residual": self.residual, "residual_history": self.residual_history,
            "residual_definition": "||D^T (grad A - lambda grad V)|| / ||grad A||, D = unit "
                                   "normal directions of the movable vertices of the written film "
                                   "(area-weighted normals, projected on their planes where "
                                   "they slide); grad A over all vertices",
            "normals": "unit area-weighted vertex normals: the direction of the volume gradient "
                       "and of the normal part of the area gradient",
            "area_gradient_angle_max_deg": self.gradient_angle_deg,
            "continuation": self.continuation,
            "timings_s": self.timings,
        }


# ----------------------------------------------------------------------------- the system

class _Film:
    """Film mesh with its constraint planes; evaluates area and volume with derivatives."""

    def __init__(self, mesh: FilmMesh, boundary: Boundary) -> None:
        self.mesh = mesh
        self.normals_p = np.array([p.normal for p in boundary.planes]).reshape(-1, 3)
        self.ref = boundary.points.mean(axis=0)
        self.size = boundary.size
        self.cap = mesh.cap_faces()

    def _all(self, x):
        return np.vstack([x, self.mesh.centres]), np.vstack([self.mesh.faces, self.cap])

    def values(self, x):
        xa, fa = self._all(x)
        return energy.area(x, self.mesh.faces), energy.volume(xa, fa, self.ref)

    def gradients(self, x):
        xa, fa = self._all(x)
        return energy.area_gradient(x, self.mesh.faces), energy.volume_gradient(xa, fa, self.ref)[:len(x)]

    def hessians(self, x):
        n3 = 3 * len(x)
        xa, fa = self._all(x)
        ha = energy.area_hessian(x, self.mesh.faces)
        hv = energy.volume_hessian(xa, fa, self.ref)[:n3, :n3]
        return ha, hv

    def reduced_hessian(self, x, lam: float, D: sp.csr_matrix) -> sp.csc_matrix:
        """``D^T (d2A - lam d2V) D`` assembled from nine scalars per triangle."""
        n = len(x)
        d = np.zeros((n + len(self.mesh.centres), 3))
        d[:n] = np.asarray(D.sum(axis=1)).reshape(n, 3)    # one column per movable vertex
        dof = np.full(len(d), -1)
        movable = np.nonzero(self.mesh.kind != FIXED)[0]
        dof[movable] = np.arange(len(movable))
        xa, fa = self._all(x)
        ka = energy.area_hessian_along(x, self.mesh.faces, d[:n])
        kv = energy.volume_hessian_along(xa, fa, self.ref, d)
        K = energy.assemble_scalar(self.mesh.faces, ka, dof, len(movable))
        if lam != 0.0:
            K = K - lam * energy.assemble_scalar(fa, kv, dof, len(movable))
        return K.tocsc()

    def directions(self, x) -> sp.csr_matrix:
        """``D``: one unit direction column per movable vertex (see the module docstring)."""
        m = self.mesh
        nrm = vertex_normals(x, m.faces)
        movable = np.nonzero(m.kind != FIXED)[0]
        d = nrm[movable].copy()
        kind = m.kind[movable]
        pl = kind == PLANE
        if pl.any():
            np_ = self.normals_p[m.plane_a[movable[pl]]]
            d[pl] -= np.einsum("ij,ij->i", d[pl], np_)[:, None] * np_
        ln = kind == LINE
        if ln.any():
            t = np.cross(self.normals_p[m.plane_a[movable[ln]]], self.normals_p[m.plane_b[movable[ln]]])
            d[ln] = t * np.sign(np.einsum("ij,ij->i", t, nrm[movable[ln]]) + 1e-300)[:, None]
        d /= np.linalg.norm(d, axis=1)[:, None]
        rows = (3 * movable[:, None] + np.arange(3)).ravel()
        cols = np.repeat(np.arange(len(movable)), 3)
        return sp.csr_matrix((d.ravel(), (rows, cols)), shape=(3 * len(x), len(movable)))


@dataclass
class _State:
    x: np.ndarray
    lam: float


@dataclass
class _Constraint:
    """What closes the system besides the force balance: ``volume`` (V = target), ``height``
    (apex vertex at a height above the boundary plane) or ``mean_curvature`` (lambda fixed)."""

    kind: str
    target: float
    apex: int = -1
    plane_point: np.ndarray | None = None
    plane_normal: np.ndarray | None = None

    def value(self, film: _Film, x: np.ndarray) -> float:
        if self.kind == "volume":
            return film.values(x)[1] - self.target
        if self.kind == "height":
            return float((x[self.apex] - self.plane_point) @ self.plane_normal) - self.target
        return 0.0

    def gradient(self, film: _Film, x: np.ndarray, gv: np.ndarray) -> np.ndarray:
        if self.kind == "volume":
            return gv.ravel()
        g = np.zeros(x.size)
        g[3 * self.apex:3 * self.apex + 3] = self.plane_normal
        return g


def _relative_residual(r: np.ndarray, ga: np.ndarray) -> float:
    return float(np.linalg.norm(r) / np.linalg.norm(ga))


def _faces_flipped(x0, x1, faces) -> bool:
    m0 = energy.face_normals(x0, faces)
    m1 = energy.face_normals(x1, faces)
    return bool((np.einsum("ij,ij->i", m0, m1) <= 0).any())


def newton(film: _Film, state: _State, con: _Constraint, tol: float, max_iter: int,
           D: sp.csr_matrix | None = None, max_step: float | None = None, refresh: bool = False):
    """Newton on the normal-offset system with the exact sparse Hessian (bordered by the
    constraint, solved by one sparse LU and two back-solves); backtracking keeps every triangle
    oriented and the merit decreasing.  Returns (state, residual history, converged, K-solver)."""
    x, lam = state.x, state.lam
    if D is None:
        D = film.directions(x)
    history: list[float] = []
    A0 = film.values(x)[0]
    lin_scale = 1.0 / max(A0, 1e-300) if con.kind == "volume" else 1.0

    def evaluate(x, lam):
        ga, gv = film.gradients(x)
        r = D.T @ (ga - lam * gv).ravel()
        c = con.value(film, x)
        return ga, gv, r, c

    ga, gv, r, c = evaluate(x, lam)
    last = None                       # the last factorisation, reused for the sensitivity
    ctol = tol * (film.size ** 3 if con.kind == "volume" else film.size)
    for it in range(max_iter + 1):
        rho = _relative_residual(r, ga)
        history.append(rho)
        if rho <= tol and abs(c) <= ctol:
            return _State(x, lam), history, True, (D, last)
        if it == max_iter:
            break
        K = film.reduced_hessian(x, lam, D)
        try:
            lu = spla.splu(K)
        except RuntimeError:
            break
        last = (lu, D)
        b = D.T @ gv.ravel()
        u = lu.solve(r)
        if con.kind == "mean_curvature":
            dphi, dlam = -u, 0.0
        else:
            a = D.T @ con.gradient(film, x, gv)
            w = lu.solve(b)
            aw = a @ w
            if aw == 0 or not np.isfinite(aw):
                break
            dlam = (a @ u - c) / aw
            dphi = -u + w * dlam
        if not np.all(np.isfinite(dphi)):
            break
        alpha = 1.0
        if max_step is not None and np.abs(dphi).max() > max_step:
            alpha = max_step / np.abs(dphi).max()
        merit = np.hypot(np.linalg.norm(r), c * lin_scale)
        while alpha > 1e-4:
            xt = x + alpha * (D @ dphi).reshape(-1, 3)
            lt = lam + alpha * dlam
            if not _faces_flipped(x, xt, film.mesh.faces):
                gat, gvt, rt, ct = evaluate(xt, lt)
                if np.hypot(np.linalg.norm(rt), ct * lin_scale) < merit or alpha == 1.0 and rho < 1e-6:
                    break
            alpha *= 0.5
        else:
            break
        x, lam, ga, gv, r, c = xt, lt, gat, gvt, rt, ct
        if refresh:
            D = film.directions(x)
            ga, gv, r, c = evaluate(x, lam)
    return _State(x, lam), history, False, (D, last)


def _sensitivity(film: _Film, state: _State, factor=None):
    """Rates of lambda and of the normal offsets per unit volume at a converged state (from
    the last Newton factorisation when given: a predictor and step control need no more)."""
    ga, gv = film.gradients(state.x)
    if factor is None:
        D = film.directions(state.x)
        lu = spla.splu(film.reduced_hessian(state.x, state.lam, D))
    else:
        lu, D = factor
    b = D.T @ gv.ravel()
    w = lu.solve(b)
    bw = b @ w
    return 1.0 / bw, (D @ (w / bw)).reshape(-1, 3)


def _remesh(film: _Film) -> int:
    tangential_smoothing(film.mesh, iterations=2)
    return delaunay_flips(film.mesh)


def _plane_of(boundary: Boundary, mesh: FilmMesh):
    """Point and unit normal (film side) of a planar boundary, for heights."""
    c, frame = best_fit_plane(boundary.points)
    off = np.abs((boundary.points - c) @ frame[2]).max()
    if off > 1e-6 * boundary.size:
        raise NoSolution(f"{boundary.source}: --height needs a planar boundary (points are up "
                         f"to {off:.3g} off their best-fit plane)")
    n = frame[2]
    if (vertex_normals(mesh.x, mesh.faces) @ n).sum() < 0:
        n = -n
    return c, n


def _apex(x, p0, n, rate=None):
    """The highest vertex and its height; ties (a flat film) go to the fastest rising one."""
    h = (x - p0) @ n
    if rate is not None:
        h = h + 1e-9 * (rate @ n) * max(np.abs(h).max(), 1e-300) if np.ptp(h) > 0 else rate @ n
    i = int(np.argmax(h))
    return i, float((x[i] - p0) @ n)


def solve_film(boundary: Boundary, *, volume: float | None = None,
               mean_curvature: float | None = None, height: float | None = None,
               edge_length: float | None = None, tol: float = 1e-10, max_newton: int = 12,
               max_steps: int = 200, progress=None,
               max_triangles: int = DEFAULT_MAX_TRIANGLES) -> FilmResult:
    """Inflate the film spanned by ``boundary`` to a prescribed volume, mean curvature or apex
    height (exactly one), and converge Newton to the relative residual ``tol``.

    The edge length is checked against the boundary first (:mod:`scmc.film.limits`: at
    most ``max_triangles``); the film is solved about the boundary's centroid and moved back,
    so a boundary in site coordinates converges as it does at the origin."""
    h = edge_length if edge_length is not None else boundary.size / 40
    check_edge_length(boundary, h, max_triangles)
    origin = boundary.points.mean(axis=0)
    result = _solve_local(boundary.translated(-origin), volume=volume, mean_curvature=mean_curvature,
                          height=height, h=h, tol=tol, max_newton=max_newton, max_steps=max_steps,
                          progress=progress)
    return result.translated(origin)


def _solve_local(boundary: Boundary, *, volume, mean_curvature, height, h: float, tol: float,
                 max_newton: int, max_steps: int, progress) -> FilmResult:
    given = [v is not None for v in (volume, mean_curvature, height)]
    if sum(given) != 1:
        raise SCMCError("give exactly one of volume, mean curvature, height")
    mode = MODES[given.index(True)]
    target = float([volume, mean_curvature, height][given.index(True)])
    if not np.isfinite(target):
        raise SCMCError(f"the {mode.replace('_', ' ')} must be finite")
    if mode == "mean_curvature":
        _flux_bound(boundary, target)
    stage = progress.stage if progress is not None else (lambda label: nullcontext())
    timings = {}
    t0 = time.perf_counter()
    with stage(f"meshing the boundary (edge length {h:.4g})"):
        mesh = initial_mesh(boundary, h)
    film = _Film(mesh, boundary)
    timings["mesh"] = time.perf_counter() - t0
    if mode == "volume" and mesh.domain == "tube" and target <= 0:
        raise NoSolution(f"{boundary.source}: no film with volume {target:g}: a tube between two "
                         f"curves encloses a positive volume")
    plane = _plane_of(boundary, mesh) if mode == "height" else None
    if mode == "height" and target < 0:
        raise NoSolution(f"apex height {target:g} is negative: the apex is the highest point "
                         f"above the boundary plane")

    with stage("inflating: continuation in volume with remeshing"):
        t1 = time.perf_counter()
        V_init = film.values(mesh.x)[1]
        factor = None
        state, hist, ok, _ = newton(film, _State(mesh.x, 0.0), _Constraint("volume", V_init),
                                    1e-8, 20, max_step=0.2 * film.size)
        if not ok:
            raise FilmNotConverged(f"{boundary.source}: the initial film did not converge "
                                   f"(residual {hist[-1]:.3g})")
        mesh.x = state.x
        flow_its = len(hist) - 1
        flips = 0
        log = []
        V = V_init

        def monitor(st):
            if mode == "volume":
                return V          # the continuation parameter (remeshing moves the film's volume)
            if mode == "mean_curvature":
                return st.lam / 2
            return _apex(st.x, *plane)[1]

        q = monitor(state)
        scale_q = {"volume": film.size ** 3, "mean_curvature": 1.0 / film.size, "height": film.size}[mode]
        fold_sign = None
        steps = 0
        shrink = 1.0
        bar = progress.bar(None, "steps") if progress is not None else None
        while True:
            if abs(q - target) <= (1e-12 if mode == "volume" else 1e-3) * scale_q:
                break
            if steps >= max_steps:
                raise FilmNotConverged(f"{boundary.source}: continuation did not reach the "
                                       f"{mode.replace('_', ' ')} {target:g} in {max_steps} steps "
                                       f"(at {q:.6g})")
            dlam_dV, dx_dV = _sensitivity(film, state, factor)
            dq = {"volume": 1.0, "mean_curvature": 0.5 * dlam_dV,
                  "height": float(dx_dV[_apex(state.x, *plane, dx_dV)[0]] @ plane[1]) if plane else 0.0}[mode]
            if fold_sign is not None and np.sign(dq) != fold_sign and np.sign(target - q) * fold_sign > 0 \
                    and mode != "volume":
                raise NoSolution(f"{boundary.source}: no film with {mode.replace('_', ' ')} {target:g}: "
                                 f"along the inflation it peaks at about {q:.6g}")
            fold_sign = np.sign(dq) if dq != 0 else fold_sign
            if dq == 0:
                raise NoSolution(f"{boundary.source}: the {mode.replace('_', ' ')} does not change "
                                 f"with the volume here")
            dV_max = 0.12 * film.size / max(np.abs(dx_dV).max(), 1e-300) * shrink
            dV = float(np.clip((target - q) / dq, -dV_max, dV_max))
            trial_V = V + dV
            pred = _State(state.x + dx_dV * dV, state.lam + dlam_dV * dV)
            if _faces_flipped(state.x, pred.x, mesh.faces):
                pred = _State(state.x, state.lam)
            st, hist, ok, (_, last) = newton(film, pred, _Constraint("volume", trial_V), 1e-7, 10,
                                     max_step=0.1 * film.size)
            flow_its += len(hist) - 1
            steps += 1
            if not ok:
                shrink *= 0.5
                if shrink < 1e-4:
                    raise FilmNotConverged(f"{boundary.source}: continuation stalled at volume {V:.6g} "
                                           f"(residual {hist[-1]:.3g}); the film folds or the "
                                           f"{mode.replace('_', ' ')} is out of reach")
                continue
            shrink = min(1.0, shrink * 2)
            factor = last if last is not None else None
            state, V = st, trial_V
            mesh.x = state.x
            flips += _remesh(film)
            state = _State(mesh.x, state.lam)
            q = monitor(state)
            if bar is not None:
                bar.advance(note=f"{mode.replace('_', ' ')} {q:.6g} towards {target:g}")
            log.append({"volume": V, "mean_curvature": state.lam / 2, "newton": len(hist) - 1})
    timings["continuation"] = time.perf_counter() - t1

    with stage(f"Newton to the residual {tol:g}"):
        t2 = time.perf_counter()
        if mode == "volume":
            con = _Constraint("volume", target)
        elif mode == "mean_curvature":
            state = _State(state.x, 2 * target)
            con = _Constraint("mean_curvature", target)
        else:
            con = _Constraint("height", target, _apex(state.x, *plane)[0], *plane)
        for _ in range(4):
            final, history, ok, D = newton(film, state, con, tol, max_newton, refresh=True)
            if not ok:
                raise FilmNotConverged(f"{boundary.source}: Newton did not reach the residual {tol:g} "
                                       f"in {max_newton} iterations (residual {history[-1]:.3g})")
            if mode != "height" or _apex(final.x, *plane)[0] == con.apex:
                break
            con.apex = _apex(final.x, *plane)[0]     # another vertex became the highest
            state = final
    timings["newton"] = time.perf_counter() - t2
    mesh.x = final.x
    A, Vf = film.values(final.x)
    normals = vertex_normals(final.x, mesh.faces)
    inner = mesh.kind == FREE
    gradient_angle = None
    if final.lam != 0 and inner.any():
        # how far the full area gradient (the paper's mesh Gauss map) is from the normals
        ga = film.gradients(final.x)[0][inner] * np.sign(final.lam)
        cos = np.einsum("ij,ij->i", ga, normals[inner]) / np.linalg.norm(ga, axis=1)
        gradient_angle = float(np.degrees(np.arccos(np.clip(cos, -1, 1))).max())
    timings["total"] = time.perf_counter() - t0
    return FilmResult(
        x=final.x, faces=mesh.faces.copy(), normals=normals, mesh=mesh,
        mode=mode, target=target, mean_curvature=final.lam / 2, volume=Vf, area=A,
        apex_height=_apex(final.x, *plane)[1] if plane else None,
        residual_history=history, continuation_steps=steps, flow_iterations=flow_its,
        newton_iterations=len(history) - 1, min_angle_deg=min_angle_deg(final.x, mesh.faces),
        flips=flips, timings=timings, units=boundary.units, continuation=log,
        gradient_angle_deg=gradient_angle, edge_length=h)


def _flux_bound(boundary: Boundary, H: float) -> None:
    """Refuse ``|H| > L / (2 |S|)`` for a planar boundary of total length L enclosing the signed
    area S: the flux of the film's conormal through the boundary balances 2H S and is at most L."""
    from .wires import polygon_area_2d, polyline_length
    c, frame = best_fit_plane(boundary.points)
    if np.abs((boundary.points - c) @ frame[2]).max() > 1e-6 * boundary.size or boundary.has_free_edges:
        return
    areas = [polygon_area_2d((p - c) @ frame[:2].T) for p in boundary.curves]
    outer = int(np.argmax(np.abs(areas)))
    S = abs(areas[outer]) - sum(abs(a) for k, a in enumerate(areas) if k != outer)
    L = sum(polyline_length(p) for p in boundary.curves)
    if S > 0 and abs(H) > L / (2 * S) * (1 + 1e-12):
        raise NoSolution(f"{boundary.source}: no film with mean curvature {H:g}: a film on this "
                         f"boundary has |H| <= L / (2 S) = {L / (2 * S):.6g} (flux balance)")
