"""The Hopf differential of a whole film, fitted as one holomorphic function, and its zeros.

On a CMC the Hopf differential Q(z) dz² is holomorphic in any conformal parameter z (Hopf
1951). The measured per-face field q_f (:mod:`scmc.net.curvature`) is noisy, worst where it is
small, so it never decides the net; instead

1. z is a discrete conformal map of the film (least-squares conformal map, Lévy et al. 2002),
   centred at its area-weighted centroid;
2. Q(z) = Σ_{k<N} c_k z^k with every power (no symmetry assumed), plus powers of ρ/(z − a)
   for a pole a in each pocket of a chart that is not convex (:mod:`scmc.net.laurent`), is
   fitted to conj(q_f) = Q(z_f)(∂z/∂ζ)² by area-weighted least squares; N is the first number of terms
   after which four more lower the residual by less than ``GAIN`` (relative): the smooth part
   of the field, not the estimator's noise. Powers come in pairs on symmetric films (odd
   powers vanish on a square), hence the look-ahead of four;
3. the umbilics are the roots of Q inside the film's image in z. An order-m zero of a film
   with symmetry comes out of the least-squares fit as m simple roots very close together;
   roots whose relative period |∫√Q dz| (the distance they are apart in the isothermic
   coordinate w, in cells) is below ``MERGE_CELLS`` of a cell are one zero of order m at their
   mean, and Q is replaced by Q̃ = Q · Π (z − z̄)/(z − r_i): the same field with that zero
   exact. The order of each zero is then the argument principle's winding of Q̃ around it.

Symmetry is not assumed anywhere; :func:`mirror_check` measures it afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .curvature import Curvature
from .conformal import dz_dzeta
from .hopf import _inside
from .laurent import (LaurentFit, Pole, basis_columns, basis_order, pocket_poles,
                      split_coefficients)
from .trisurface import TriSurface

MAX_TERMS = 40          # no convex film here has needed more than 19; the court's drum 30
GAIN = 0.02
LOOK_AHEAD = 4
MERGE_CELLS = 0.5
PERIOD_NODES = 64


@dataclass(frozen=True)
class HopfZero:
    """A zero of Q: its order m (net valence 4 + 2m) and its conformal parameter."""

    order: int
    z: complex
    roots: tuple[complex, ...]          # the simple roots of the fitted polynomial merged here


@dataclass
class WholeHopf:
    """Q̃(z): the fitted polynomial with its close roots merged into exact higher-order zeros."""

    fit: LaurentFit
    zeros: list[HopfZero]
    centre: complex                     # z was translated by −centre before the fit
    info: dict = field(default_factory=dict)

    def Q(self, z: np.ndarray) -> np.ndarray:
        z = np.asarray(z, complex)
        out = self.fit.Q(z)
        for zero in self.zeros:
            for r in zero.roots:
                out = out * (z - zero.z) / (z - r)
        return out

    def field(self, surf: TriSurface, z: np.ndarray) -> np.ndarray:
        """(F,) the face-frame Hopf field conj(Q̃(z_f) (∂z/∂ζ)²) on a surface with parameter z."""
        zf = z[surf.faces].mean(axis=1)
        return np.conj(self.Q(zf) * dz_dzeta(surf, z) ** 2)


def centred_parameter(surf: TriSurface, z: np.ndarray) -> tuple[np.ndarray, complex]:
    """z − its area-weighted centroid (the polynomial basis is best conditioned about it)."""
    zf = z[surf.faces].mean(axis=1)
    c = complex(np.sum(surf.face_areas * zf) / surf.face_areas.sum())
    return z - c, c


def nested_fit(A: np.ndarray, target: np.ndarray, gain: float = GAIN
               ) -> tuple[np.ndarray, list[float]]:
    """The least-squares coefficients of ``target`` on the first n columns of ``A`` (weighted),
    n by the plateau rule of the module docstring, and the relative residual of every n.

    One QR factorisation gives every nested fit: with A = QR, the first k coefficients solve
    R[:k, :k] c = (Qᴴ b)[:k] and the residual is |b|² − |(Qᴴ b)[:k]|²."""
    from scipy.linalg import solve_triangular

    Qm, R = np.linalg.qr(A)
    qb = Qm.conj().T @ target
    total = float(np.sum(np.abs(target) ** 2))
    res = [float(np.sqrt(max(total - np.sum(np.abs(qb[:k]) ** 2), 0.0) / total))
           for k in range(1, A.shape[1] + 1)]
    n = len(res)
    for i in range(len(res)):
        ahead = res[i + 1:i + 1 + LOOK_AHEAD]
        if len(ahead) == LOOK_AHEAD and all(r > (1 - gain) * res[i] for r in ahead):
            n = i + 1
            break
    return solve_triangular(R[:n, :n], qb[:n]), res


def fit_whole(surf: TriSurface, curv: Curvature, z: np.ndarray, dz: np.ndarray,
              max_terms: int = MAX_TERMS, gain: float = GAIN,
              poles: list[Pole] | None = None) -> tuple[LaurentFit, list[float]]:
    """The fit on the basis of :mod:`scmc.net.laurent` (powers of z, and of ρ/(z − a) for each
    pole, in :func:`~scmc.net.laurent.basis_order`), its number of terms by
    :func:`nested_fit`; also the residual of every number of terms tried (the same least
    squares as :func:`fit_hopf`)."""
    poles = poles or []
    zf = z[surf.faces].mean(axis=1)
    scale = float(np.max(np.abs(zf)))
    order = basis_order(max_terms, len(poles))
    basis = basis_columns(zf, order, poles, scale) * (dz ** 2)[:, None] / scale ** 2
    sw = np.sqrt(surf.face_areas)
    coef, res = nested_fit(basis * sw[:, None], np.conj(curv.hopf) * sw, gain)
    mono, per = split_coefficients(coef, order, len(poles))
    return LaurentFit(coef=mono, poles=tuple(poles), pole_coef=per, scale=scale,
                      residual_rms=res[len(coef) - 1]), res


def relative_period(Q, a: complex, b: complex) -> float:
    """|∫_a^b √Q dz| along the segment (Gauss–Legendre, √Q continued along it)."""
    x, wt = np.polynomial.legendre.leggauss(PERIOD_NODES)
    s = 0.5 * (x + 1)
    r = continued_sqrt(Q(a + s * (b - a)))
    return float(abs(0.5 * np.sum(wt * r) * (b - a)))


def continued_sqrt(values: np.ndarray, start: np.ndarray | complex | None = None) -> np.ndarray:
    """√ of ``values`` (…, G) continued along the last axis: each root takes the sign nearer to
    the previous one, the first the sign nearer to ``start`` (if given)."""
    root = np.sqrt(np.asarray(values, complex))
    prev = None if start is None else np.asarray(start, complex)
    for k in range(root.shape[-1]):
        if prev is not None:
            col = root[..., k]
            root[..., k] = np.where(np.abs(col + prev) < np.abs(col - prev), -col, col)
        prev = root[..., k]
    return root


def merged_zeros(fit: LaurentFit, boundary_z: np.ndarray, H: float, step: float) -> list[HopfZero]:
    """The roots of the fitted Q inside the film, close ones merged (greedily, the closest pair
    in w first) while their relative period is below MERGE_CELLS × the step ε."""
    roots = fit.roots()
    roots = roots[_inside(boundary_z, roots)]
    groups = [[complex(r)] for r in sorted(roots, key=lambda r: (r.real, r.imag))]
    while len(groups) > 1:
        best, pair = np.inf, None
        for i in range(len(groups)):
            for j in range(i + 1, len(groups)):
                d = np.sqrt(H) * relative_period(fit.Q, np.mean(groups[i]), np.mean(groups[j]))
                if d < best:
                    best, pair = d, (i, j)
        if best >= MERGE_CELLS * step:
            break
        i, j = pair
        groups[i] += groups.pop(j)
    return [HopfZero(order=len(g), z=complex(np.mean(g)), roots=tuple(g)) for g in groups]


def winding(Q, centre: complex, radius: float, samples: int = 256) -> int:
    """The argument principle: the number of zeros of Q (with multiplicity) inside the circle."""
    phi = np.linspace(0, 2 * np.pi, samples + 1)
    v = Q(centre + radius * np.exp(1j * phi))
    return int(round(np.sum(np.angle(v[1:] / v[:-1])) / (2 * np.pi)))


def whole_hopf(surf: TriSurface, curv: Curvature, z: np.ndarray, H: float, step_fn
               ) -> tuple[WholeHopf, np.ndarray, float]:
    """Q̃ of the whole film, the centred z it is a function of, and ε from ``step_fn(area_w)``
    (the chart's area H Σ A_f |q_f| of the fitted field)."""
    z, c = centred_parameter(surf, z)
    dz = dz_dzeta(surf, z)
    loop = surf.boundary_loops[0]
    fit, tried = fit_whole(surf, curv, z, dz, poles=pocket_poles(z[loop]))
    q = np.conj(fit.Q(z[surf.faces].mean(axis=1)) * dz ** 2)
    area_w = float(H * np.sum(surf.face_areas * np.abs(q)))
    step = float(step_fn(area_w))
    zeros = merged_zeros(fit, z[loop], H, step)
    whole = WholeHopf(fit=fit, zeros=zeros, centre=c,
                      info={"terms": fit.n_terms, "poles": [[p.a.real, p.a.imag] for p in fit.poles],
                            "residual_rms": fit.residual_rms,
                            "residuals_tried": tried, "chart_area": area_w, "step": step})
    # the orders again from the argument principle on a circle of a fraction of the distance
    # to the next zero or root
    for zr in zeros:
        near = np.abs(np.r_[[x.z for x in zeros if x is not zr]] - zr.z) if len(zeros) > 1 else []
        spread = max([abs(r - zr.z) for r in zr.roots] + [0.0])
        rad = 0.5 * min(list(near) + [np.ptp(z.real) / 8])
        rad = max(rad, 4 * spread)
        whole.info.setdefault("winding", []).append(winding(whole.Q, zr.z, rad))
    return whole, z, area_w


def mirror_check(points: np.ndarray, reference: np.ndarray) -> dict:
    """The best mirror plane through the boundary's centroid that maps ``reference`` (the
    boundary) onto itself, and how far the mirrored ``points`` (the umbilics) land from the
    nearest point of the set: a measurement afterwards, never an assumption."""
    from scipy.spatial import cKDTree

    c = reference.mean(axis=0)
    _, _, Vt = np.linalg.svd(reference - c, full_matrices=False)
    axis = Vt[2]
    tree = cKDTree(reference)
    best = (np.inf, None)
    for ang in np.linspace(0, np.pi, 360, endpoint=False):
        u = np.cos(ang) * Vt[0] + np.sin(ang) * Vt[1]
        nrm = np.cross(axis, u)
        ref = reference - 2 * ((reference - c) @ nrm)[:, None] * nrm
        d = float(np.max(tree.query(ref)[0]))
        if d < best[0]:
            best = (d, nrm)
    d_b, nrm = best
    out = {"boundary_mismatch": d_b, "normal": nrm.tolist()}
    if len(points):
        mp = points - 2 * ((points - c) @ nrm)[:, None] * nrm
        out["umbilic_mismatch"] = float(np.max(cKDTree(points).query(mp)[0]))
    return out
