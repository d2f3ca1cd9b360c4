"""The constrained system of a discrete CMC film and its Newton solver.

A film is discrete CMC when the normal part of its area gradient is ``lambda`` times the volume
gradient at every movable vertex (Pinkall & Polthier 1993); :mod:`scmc.film.solve` follows it
from the spanning film to its target by continuation in volume and finishes with
:func:`newton` here.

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

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import energy
from .triangulation import FIXED, LINE, PLANE, FilmMesh, vertex_normals
from .wires import Boundary


class FilmSystem:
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
class State:
    x: np.ndarray
    lam: float


@dataclass
class Constraint:
    """What closes the system besides the force balance: ``volume`` (V = target), ``height``
    (apex vertex at a height above the boundary plane) or ``mean_curvature`` (lambda fixed)."""

    kind: str
    target: float
    apex: int = -1
    plane_point: np.ndarray | None = None
    plane_normal: np.ndarray | None = None

    def value(self, film: FilmSystem, x: np.ndarray) -> float:
        if self.kind == "volume":
            return film.values(x)[1] - self.target
        if self.kind == "height":
            return float((x[self.apex] - self.plane_point) @ self.plane_normal) - self.target
        return 0.0

    def gradient(self, film: FilmSystem, x: np.ndarray, gv: np.ndarray) -> np.ndarray:
        if self.kind == "volume":
            return gv.ravel()
        g = np.zeros(x.size)
        g[3 * self.apex:3 * self.apex + 3] = self.plane_normal
        return g


def relative_residual(r: np.ndarray, ga: np.ndarray) -> float:
    return float(np.linalg.norm(r) / np.linalg.norm(ga))


def faces_flipped(x0, x1, faces) -> bool:
    m0 = energy.face_normals(x0, faces)
    m1 = energy.face_normals(x1, faces)
    return bool((np.einsum("ij,ij->i", m0, m1) <= 0).any())


def newton(film: FilmSystem, state: State, con: Constraint, tol: float, max_iter: int,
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
        rho = relative_residual(r, ga)
        history.append(rho)
        if rho <= tol and abs(c) <= ctol:
            return State(x, lam), history, True, (D, last)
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
            if not faces_flipped(x, xt, film.mesh.faces):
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
    return State(x, lam), history, False, (D, last)


def sensitivity(film: FilmSystem, state: State, factor=None):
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
