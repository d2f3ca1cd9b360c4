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

The system and its Newton solver: :mod:`scmc.film.system`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from ..errors import ConvergenceError, SCMCError
from ..progress import Progress
from ..stages import Stages
from .system import Constraint, FilmSystem, State, faces_flipped, newton, sensitivity
from .wires import Boundary, best_fit_plane
from .limits import DEFAULT_MAX_TRIANGLES, check_edge_length
from .triangulation import FREE, FilmMesh, delaunay_flips, initial_mesh, min_angle_deg, tangential_smoothing, \
    vertex_normals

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
    mode: "Target"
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


def _remesh(film: FilmSystem) -> int:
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


class Target(StrEnum):
    """What the film is inflated to: its enclosed volume, its mean curvature or its apex height."""

    VOLUME = "volume"
    MEAN_CURVATURE = "mean_curvature"
    HEIGHT = "height"

    @property
    def label(self) -> str:
        return self.value.replace("_", " ")


def solve_film(boundary: Boundary, *, volume: float | None = None,
               mean_curvature: float | None = None, height: float | None = None,
               edge_length: float | None = None, tol: float = 1e-10, max_newton: int = 12,
               max_steps: int = 200, progress: Progress | None = None,
               max_triangles: int = DEFAULT_MAX_TRIANGLES) -> FilmResult:
    """Inflate the film spanned by ``boundary`` to a prescribed volume, mean curvature or apex
    height (exactly one), and converge Newton to the relative residual ``tol``.

    The edge length is checked against the boundary first (:mod:`scmc.film.limits`: at
    most ``max_triangles``); the film is solved about the boundary's centroid and moved back,
    so a boundary in site coordinates converges as it does at the origin. ``progress`` shows
    the stages (meshing, continuation, Newton) and the continuation's steps."""
    h = edge_length if edge_length is not None else boundary.size / 40
    check_edge_length(boundary, h, max_triangles)
    origin = boundary.points.mean(axis=0)
    mode, target = _target(volume, mean_curvature, height)
    result = _solve_local(boundary.translated(-origin), mode, target, h=h, tol=tol,
                          max_newton=max_newton, max_steps=max_steps, stages=Stages(progress))
    return result.translated(origin)


def _target(volume: float | None, mean_curvature: float | None,
            height: float | None) -> tuple[Target, float]:
    given = [v is not None for v in (volume, mean_curvature, height)]
    if sum(given) != 1:
        raise SCMCError("give exactly one of volume, mean curvature, height")
    mode = list(Target)[given.index(True)]
    target = float([volume, mean_curvature, height][given.index(True)])
    if not np.isfinite(target):
        raise SCMCError(f"the {mode.label} must be finite")
    return mode, target


@dataclass
class _Continued:
    """Where the continuation in volume ended, and what it took."""

    state: State
    steps: int
    flow_iterations: int
    flips: int
    log: list[dict]


def _solve_local(boundary: Boundary, mode: Target, target: float, *, h: float, tol: float,
                 max_newton: int, max_steps: int, stages: Stages) -> FilmResult:
    if mode is Target.MEAN_CURVATURE:
        _flux_bound(boundary, target)
    with stages.total("total"):
        mesh = stages.run("mesh", f"meshing the boundary (edge length {h:.4g})", initial_mesh, boundary, h)
        film = FilmSystem(mesh, boundary)
        if mode is Target.VOLUME and mesh.domain == "tube" and target <= 0:
            raise NoSolution(f"{boundary.source}: no film with volume {target:g}: a tube between "
                             f"two curves encloses a positive volume")
        plane = _plane_of(boundary, mesh) if mode is Target.HEIGHT else None
        if mode is Target.HEIGHT and target < 0:
            raise NoSolution(f"apex height {target:g} is negative: the apex is the highest point "
                             f"above the boundary plane")
        run = stages.run("continuation", "inflating: continuation in volume with remeshing",
                         _continue, film, boundary, mode, target, plane, max_steps, stages.progress)
        final, history = stages.run("newton", f"Newton to the residual {tol:g}", _converge,
                                    film, boundary, run.state, mode, target, plane, tol, max_newton)
    mesh.x = final.x
    A, Vf = film.values(final.x)
    normals = vertex_normals(final.x, mesh.faces)
    return FilmResult(
        x=final.x, faces=mesh.faces.copy(), normals=normals, mesh=mesh,
        mode=mode, target=target, mean_curvature=final.lam / 2, volume=Vf, area=A,
        apex_height=_apex(final.x, *plane)[1] if plane else None,
        residual_history=history, continuation_steps=run.steps, flow_iterations=run.flow_iterations,
        newton_iterations=len(history) - 1, min_angle_deg=min_angle_deg(final.x, mesh.faces),
        flips=run.flips, timings=stages.timings, units=boundary.units, continuation=run.log,
        gradient_angle_deg=_gradient_angle(film, final, normals), edge_length=h)


def _continue(film: FilmSystem, boundary: Boundary, mode: Target, target: float, plane,
              max_steps: int, progress: Progress) -> _Continued:
    """From the spanning film, inflated in steps of volume (predictor from the exact
    sensitivity, Newton, remeshing) until the target quantity is reached."""
    mesh = film.mesh
    V_init = film.values(mesh.x)[1]
    factor = None
    state, hist, ok, _ = newton(film, State(mesh.x, 0.0), Constraint("volume", V_init),
                                1e-8, 20, max_step=0.2 * film.size)
    if not ok:
        raise FilmNotConverged(f"{boundary.source}: the initial film did not converge "
                               f"(residual {hist[-1]:.3g})")
    mesh.x = state.x
    run = _Continued(state, 0, len(hist) - 1, 0, [])
    V = V_init

    def monitor(st):
        if mode is Target.VOLUME:
            return V          # the continuation parameter (remeshing moves the film's volume)
        if mode is Target.MEAN_CURVATURE:
            return st.lam / 2
        return _apex(st.x, *plane)[1]

    q = monitor(state)
    scale_q = {Target.VOLUME: film.size ** 3, Target.MEAN_CURVATURE: 1.0 / film.size,
               Target.HEIGHT: film.size}[mode]
    fold_sign = None
    shrink = 1.0
    bar = progress.bar(None, "steps")
    while abs(q - target) > (1e-12 if mode is Target.VOLUME else 1e-3) * scale_q:
        if run.steps >= max_steps:
            raise FilmNotConverged(f"{boundary.source}: continuation did not reach the "
                                   f"{mode.label} {target:g} in {max_steps} steps (at {q:.6g})")
        dlam_dV, dx_dV = sensitivity(film, state, factor)
        dq = {Target.VOLUME: 1.0, Target.MEAN_CURVATURE: 0.5 * dlam_dV,
              Target.HEIGHT: float(dx_dV[_apex(state.x, *plane, dx_dV)[0]] @ plane[1]) if plane else 0.0}[mode]
        if fold_sign is not None and np.sign(dq) != fold_sign and np.sign(target - q) * fold_sign > 0 \
                and mode is not Target.VOLUME:
            raise NoSolution(f"{boundary.source}: no film with {mode.label} {target:g}: "
                             f"along the inflation it peaks at about {q:.6g}")
        fold_sign = np.sign(dq) if dq != 0 else fold_sign
        if dq == 0:
            raise NoSolution(f"{boundary.source}: the {mode.label} does not change with the volume here")
        dV_max = 0.12 * film.size / max(np.abs(dx_dV).max(), 1e-300) * shrink
        dV = float(np.clip((target - q) / dq, -dV_max, dV_max))
        trial_V = V + dV
        pred = State(state.x + dx_dV * dV, state.lam + dlam_dV * dV)
        if faces_flipped(state.x, pred.x, mesh.faces):
            pred = State(state.x, state.lam)
        st, hist, ok, (_, last) = newton(film, pred, Constraint("volume", trial_V), 1e-7, 10,
                                         max_step=0.1 * film.size)
        run.flow_iterations += len(hist) - 1
        run.steps += 1
        if not ok:
            shrink *= 0.5
            if shrink < 1e-4:
                raise FilmNotConverged(f"{boundary.source}: continuation stalled at volume {V:.6g} "
                                       f"(residual {hist[-1]:.3g}); the film folds or the "
                                       f"{mode.label} is out of reach")
            continue
        shrink = min(1.0, shrink * 2)
        factor = last if last is not None else None
        state, V = st, trial_V
        mesh.x = state.x
        run.flips += _remesh(film)
        state = State(mesh.x, state.lam)
        q = monitor(state)
        bar.advance(note=f"{mode.label} {q:.6g} towards {target:g}")
        run.log.append({"volume": V, "mean_curvature": state.lam / 2, "newton": len(hist) - 1})
    run.state = state
    return run


def _converge(film: FilmSystem, boundary: Boundary, state: State, mode: Target, target: float,
              plane, tol: float, max_newton: int) -> tuple[State, list[float]]:
    """Newton on the target's own constraint to the residual ``tol`` (for the apex height,
    again while another vertex becomes the highest)."""
    if mode is Target.VOLUME:
        con = Constraint("volume", target)
    elif mode is Target.MEAN_CURVATURE:
        state = State(state.x, 2 * target)
        con = Constraint("mean_curvature", target)
    else:
        con = Constraint("height", target, _apex(state.x, *plane)[0], *plane)
    for _ in range(4):
        final, history, ok, D = newton(film, state, con, tol, max_newton, refresh=True)
        if not ok:
            raise FilmNotConverged(f"{boundary.source}: Newton did not reach the residual {tol:g} "
                                   f"in {max_newton} iterations (residual {history[-1]:.3g})")
        if mode is not Target.HEIGHT or _apex(final.x, *plane)[0] == con.apex:
            break
        con.apex = _apex(final.x, *plane)[0]     # another vertex became the highest
        state = final
    return final, history


def _gradient_angle(film: FilmSystem, final: State, normals: np.ndarray) -> float | None:
    """How far the full area gradient (the paper's mesh Gauss map) is from the normals."""
    inner = film.mesh.kind == FREE
    if final.lam == 0 or not inner.any():
        return None
    ga = film.gradients(final.x)[0][inner] * np.sign(final.lam)
    cos = np.einsum("ij,ij->i", ga, normals[inner]) / np.linalg.norm(ga, axis=1)
    return float(np.degrees(np.arccos(np.clip(cos, -1, 1))).max())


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
