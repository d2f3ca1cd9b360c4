"""The Delaunay unduloid at H = 1 in conformal curvature-line coordinates (Kenmotsu form).

With B ∈ (0, 1), R = (1 + B)/2, m = 4B/(1 + B)², w = (1 + B)u/2 the profile is
y = R dn(w|m) (distance to the axis) and x = R[(1 − B)u/2 + E(am(w|m)|m)] (along the axis);
the metric is y²(du² + dv²) with v the rotation angle. The neck radius is a = (1 − B)/2 and
the bulge radius 1 − a; the Hopf constant is q = a − a² (``docs/method.md``, "The unduloid input net"). The axis is z and u = 0
is a bulge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipeinc, ellipj, ellipk

from ..errors import SCMCError
from ..mesh import QuadMesh
from .curvature_net import CurvatureNet

MIN_STEP = 1e-5          # below it the circle radii approach the solver's collapse threshold
MAX_CELLS = 250_000      # 500 x 500: about 0.5 M unknowns, a few GB for the sparse LU
MIN_NECK = 1e-6          # below it the elliptic parameter rounds to 1: no unduloid left to sample


@dataclass(frozen=True)
class Unduloid:
    """Delaunay unduloid of mean curvature 1 and neck radius ``neck`` ∈ (0, 1/2)."""

    neck: float

    def __post_init__(self) -> None:
        if not (MIN_NECK <= self.neck < 0.5):
            raise SCMCError(f"neck radius must lie in [{MIN_NECK:g}, 0.5) at H = 1, got {self.neck}")

    @property
    def B(self) -> float:
        return 1.0 - 2.0 * self.neck

    @property
    def R(self) -> float:
        return (1.0 + self.B) / 2.0

    @property
    def m(self) -> float:
        return 4.0 * self.B / (1.0 + self.B) ** 2

    @property
    def hopf(self) -> float:
        """Hopf constant q = e^{2ω}|κ1 − κ2|/2 = a − a²."""
        return self.neck - self.neck ** 2

    def profile(self, u: np.ndarray) -> tuple[np.ndarray, ...]:
        """Axial x, radius y and their first and second u-derivatives at u."""
        u = np.asarray(u, float)
        B, R, m = self.B, self.R, self.m
        k = (1.0 + B) / 2.0
        sn, cn, dn, am = ellipj(k * u, m)
        x = R * ((1.0 - B) * u / 2.0 + ellipeinc(am, m))
        y = R * dn
        xu = R * ((1.0 - B) / 2.0 + k * dn ** 2)
        yu = -R * m * k * sn * cn
        xuu = -2.0 * R * m * k ** 2 * dn * sn * cn
        yuu = -R * m * k ** 2 * dn * (cn ** 2 - sn ** 2)
        return x, y, xu, yu, xuu, yuu

    @property
    def u_neck(self) -> float:
        """u of the neck next to the bulge at u = 0 (half a period)."""
        return float(2.0 * ellipk(self.m) / (1.0 + self.B))

    @property
    def neck_axial(self) -> float:
        """Axial position of the neck next to the bulge at u = 0 (half a period along z)."""
        return float(self.profile(np.array([self.u_neck]))[0][0])

    def inflection_u(self) -> float:
        """u of the parabolic line (K = 0) between the bulge at u = 0 and its neck."""
        return float(brentq(lambda u: float(self.principal_curvatures(np.array([u]))[1][0]),
                            0.0, self.u_neck, xtol=1e-15))

    def point(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        x, y, *_ = self.profile(u)
        return np.stack([y * np.cos(v), y * np.sin(v), x * np.ones_like(v)], axis=-1)

    def normal(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Outward unit normal (the convex side on the bulge): (x' cos v, x' sin v, −y')/y."""
        _, y, xu, yu, *_ = self.profile(u)
        return np.stack([xu * np.cos(v), xu * np.sin(v), -yu * np.ones_like(v)], axis=-1) / y[..., None]

    def principal_curvatures(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(κ_parallel, κ_meridian) w.r.t. the inward normal; they sum to 2H = 2."""
        _, y, xu, yu, xuu, yuu = self.profile(u)
        k_par = xu / y ** 2
        k_mer = -(xu * yuu - yu * xuu) / y ** 3
        return k_par, k_mer

    def closest(self, p: np.ndarray, iterations: int = 8) -> tuple[np.ndarray, np.ndarray]:
        """Distance from points p (n, 3) to the surface and the closest surface points.

        Newton on d/du |(x(u), y(u)) − (z, ϱ)|² = 0 in the meridian plane of each point,
        started from a tabulated profile; converged to round-off in a few steps.
        """
        rad = np.hypot(p[:, 0], p[:, 1])
        z = p[:, 2]
        ug = np.linspace(-8.0, 8.0, 4001)
        xg, *_ = self.profile(ug)
        u = ug[np.clip(np.searchsorted(xg, z), 0, len(ug) - 1)]
        for _ in range(iterations):
            x, y, xu, yu, xuu, yuu = self.profile(u)
            dx, dy = x - z, y - rad
            g = dx * xu + dy * yu
            gp = xu ** 2 + yu ** 2 + dx * xuu + dy * yuu
            u = u - g / np.where(np.abs(gp) > 1e-300, gp, 1e-300)
        x, y, *_ = self.profile(u)
        scale = np.divide(y, rad, out=np.ones_like(rad), where=rad > 0)
        foot = np.stack([p[:, 0] * scale, p[:, 1] * scale, x], axis=1)
        return np.hypot(x - z, y - rad), foot

    def distance(self, p: np.ndarray) -> np.ndarray:
        """Unsigned distance from points p (n, 3) to the surface."""
        return self.closest(p)[0]


def unduloid_patch(neck: float, cells: tuple[int, int], step: float,
                   centre: float | str = "bulge") -> CurvatureNet:
    """Patch of M × N square cells of step ε centred on a bulge (u along the axis, v around it).

    Vertex (i, j) sits at u = u_c + (i − M/2)ε, v = (j − N/2)ε, index i(N + 1) + j, with u_c
    the patch centre: ``"bulge"`` (u = 0), ``"neck"`` (the neck at u = half a period) or a
    number. Faces are oriented CCW around the outward normal; edges along v (parallels) have
    the larger |principal curvature| everywhere and form family 1. A patch may cross the
    parabolic lines (K = 0) into the anticlastic neck region: the solve goes through the
    folds (Sec. 6).
    """
    M, N = (int(c) for c in cells)
    if M <= 0 or N <= 0:
        raise SCMCError(f"cells must be positive, got {M} x {N}")
    if not (MIN_STEP <= step and np.isfinite(step)):
        raise SCMCError(f"step must be a number ≥ {MIN_STEP:g}, got {step}")
    if M * N > MAX_CELLS:
        raise SCMCError(f"at most {MAX_CELLS} cells per patch (got {M} x {N} = {M * N})")
    surf = Unduloid(neck)
    if N * step >= 2 * np.pi:
        raise SCMCError(f"the patch wraps around the axis (N·step = {N * step:.4g} ≥ 2π); "
                        "closed rings are not supported yet")
    u_c = patch_centre(surf, centre)
    u = (np.arange(M + 1) - M / 2.0) * step + u_c
    v = (np.arange(N + 1) - N / 2.0) * step
    uu, vv = np.meshgrid(u, v, indexing="ij")
    points = surf.point(uu, vv).reshape(-1, 3)
    normals = surf.normal(uu, vv).reshape(-1, 3)
    mesh = _grid_mesh(M, N)
    params = {"surface": "unduloid", "neck": float(neck), "cells": [M, N], "step": float(step),
              "u": [float(u[0]), float(u[-1])], "v": [float(v[0]), float(v[-1])]}
    if u_c != 0.0:
        params["centre_u"] = u_c
    return CurvatureNet(mesh=mesh, points=points, normals=normals, step=float(step),
                        hopf=surf.hopf, params=params, closest=surf.closest,
                        minus_points=-(points - normals) + np.array([0.0, 0.0, surf.neck_axial]))


def patch_centre(surf: Unduloid, centre: float | str) -> float:
    """u of a patch centre given as ``"bulge"``, ``"neck"`` or a finite number."""
    if centre == "bulge":
        return 0.0
    if centre == "neck":
        return surf.u_neck
    if isinstance(centre, str) or not np.isfinite(centre):
        raise SCMCError(f"the patch centre must be 'bulge', 'neck' or a number u, got {centre!r}")
    if abs(centre) > 1e3:
        raise SCMCError(f"the patch centre u = {centre:g} is beyond |u| ≤ 1000 (the unduloid is "
                        f"periodic: a period is {2 * surf.u_neck:.6g})")
    return float(centre)


def _grid_mesh(M: int, N: int) -> QuadMesh:
    """(M+1) × (N+1) grid; faces (i,j),(i,j+1),(i+1,j+1),(i+1,j); v-edges family 1."""
    idx = np.arange((M + 1) * (N + 1)).reshape(M + 1, N + 1)
    faces = np.stack([idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]], axis=-1).reshape(-1, 4)
    e_v = np.stack([idx[:, :-1], idx[:, 1:]], axis=-1).reshape(-1, 2)
    e_u = np.stack([idx[:-1, :], idx[1:, :]], axis=-1).reshape(-1, 2)
    edges = np.concatenate([e_v, e_u])
    family = np.concatenate([np.ones(len(e_v), np.int64), np.full(len(e_u), 2, np.int64)])
    return QuadMesh((M + 1) * (N + 1), faces, edges, family)
