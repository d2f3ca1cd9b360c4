"""The whole film's Hopf differential as a polynomial plus poles in the pockets of its chart.

A polynomial in z converges slowly to Q on a chart that is not convex: near a concave wire
(the drum of a courtyard, cut open along its mirror) the fit of :mod:`scmc.net.holomorphic`
reaches its cap of terms with a residual five times the estimator's noise, all of it along the
drum. By Runge's theorem a function holomorphic on the film is approximated by rational
functions with poles anywhere outside it, and much faster with the poles where the film wraps
around them: on an annulus about a, Q is a Laurent series in z − a. So each *pocket* of the
chart (a piece of its convex hull that the film's image does not cover, over
:data:`POCKET_AREA` of the hull) gets a pole at the pocket's point farthest from the film, and
the basis is

    Q(z) = ( Σ_k c_k (z/s)^k + Σ_j Σ_{k≥1} d_jk (ρ_j / (z − a_j))^k ) / s²,

with s the chart's radius and ρ_j the pole's distance to the film (every term ≤ 1 on it). A
chart without pockets is the plain polynomial, computed exactly as before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

POCKET_AREA = 0.03        # of the hull: the boundary's discretisation makes pockets of 0.1-0.3 %
POCKET_GRID = 64          # candidates per side for the pocket's farthest point


@dataclass(frozen=True)
class Pole:
    """A pole a of the basis, ρ its distance to the film's chart."""

    a: complex
    rho: float


@dataclass
class LaurentFit:
    """Q(z) of the module docstring: ``coef`` for (z/s)^k, ``pole_coef[j]`` for (ρ_j/(z − a_j))^k,
    k = 1, 2, …"""

    coef: np.ndarray
    poles: tuple[Pole, ...]
    pole_coef: tuple[np.ndarray, ...]
    scale: float
    residual_rms: float

    @property
    def n_terms(self) -> int:
        return len(self.coef) + sum(len(d) for d in self.pole_coef)

    def Q(self, z: np.ndarray) -> np.ndarray:
        zs = np.asarray(z) / self.scale
        out = np.sum(self.coef * zs[..., None] ** np.arange(len(self.coef)), axis=-1)
        for p, d in zip(self.poles, self.pole_coef):
            v = p.rho / (np.asarray(z) - p.a)
            out = out + np.sum(d * v[..., None] ** np.arange(1, len(d) + 1), axis=-1)
        return out / self.scale ** 2

    def numerator(self) -> np.ndarray:
        """N (highest power first) with Q(z) = N(z) / Π_j (z − a_j)^{K_j}."""
        s = self.scale
        poly = self.coef[::-1] / s ** np.arange(len(self.coef))[::-1] / s ** 2
        if not self.poles:
            return poly
        dens = [np.poly(np.full(len(d), p.a)) for p, d in zip(self.poles, self.pole_coef)]
        out = poly
        for den in dens:
            out = np.polymul(out, den)
        for j, (p, d) in enumerate(zip(self.poles, self.pole_coef)):
            others = np.ones(1, complex)
            for i, den in enumerate(dens):
                if i != j:
                    others = np.polymul(others, den)
            for k in range(1, len(d) + 1):
                term = d[k - 1] * p.rho ** k / s ** 2 * np.poly(np.full(len(d) - k, p.a))
                out = np.polyadd(out, np.polymul(term, others))
        return out

    def roots(self) -> np.ndarray:
        """Every zero of Q in the plane (the caller keeps those inside the film)."""
        if not self.poles:
            return (np.roots(self.coef[::-1]) * self.scale if len(self.coef) > 1
                    else np.zeros(0, complex))
        return np.roots(self.numerator())

    def deflated(self, roots) -> callable:
        """R(z) with Q(z) = Π (z − r) R(z) for the given roots of Q (np.polydiv on the numerator,
        so nothing is 0/0 at them)."""
        quot, _ = np.polydiv(self.numerator(), np.poly(np.array(roots)))
        poles = [(p.a, len(d)) for p, d in zip(self.poles, self.pole_coef)]

        def R(z):
            z = np.asarray(z, complex)
            out = np.polyval(quot, z)
            for a, K in poles:
                out = out / (z - a) ** K
            return out
        return R


def pocket_poles(boundary_z: np.ndarray) -> list[Pole]:
    """One pole per pocket of the chart's convex hull (see the module docstring), at the pocket's
    point farthest from the film: a grid search, so the same boundary gives the same pole."""
    import shapely
    from shapely.geometry import Polygon

    film = Polygon(np.c_[boundary_z.real, boundary_z.imag]).buffer(0)
    hull = film.convex_hull
    left = hull.difference(film)
    poles = []
    for piece in sorted(getattr(left, "geoms", [left]), key=lambda g: g.bounds):
        if piece.area < POCKET_AREA * hull.area:
            continue
        x0, y0, x1, y1 = piece.bounds
        gx, gy = np.meshgrid(np.linspace(x0, x1, POCKET_GRID), np.linspace(y0, y1, POCKET_GRID))
        pts = shapely.points(gx.ravel(), gy.ravel())
        inside = shapely.covers(piece, pts)
        dist = np.where(inside, shapely.distance(film, pts), -1.0)
        k = int(np.argmax(dist))
        poles.append(Pole(a=complex(gx.ravel()[k], gy.ravel()[k]), rho=float(dist[k])))
    return poles


def basis_order(n_columns: int, n_poles: int) -> list[tuple[int, int]]:
    """The nested fit's columns, (-1, k) for (z/s)^k and (j, k) for pole j's k-th power:
    interleaved, 1, z, v_1, z², v_1², …, so every prefix uses both kinds."""
    order = [(-1, 0)]
    k = 1
    while len(order) < n_columns:
        order += [(-1, k)] + [(j, k) for j in range(n_poles)]
        k += 1
    return order[:n_columns]


def basis_columns(z: np.ndarray, order: list[tuple[int, int]], poles: list[Pole],
                  scale: float) -> np.ndarray:
    """(F, n) the basis functions of ``order`` at z (each kind's powers at once, as an
    integer array of exponents, so a chart without poles gets the plain polynomial's bits)."""
    out = np.empty((len(z), len(order)), complex)
    for j in range(-1, len(poles)):
        at = [i for i, (jj, _) in enumerate(order) if jj == j]
        if at:
            base = z / scale if j < 0 else poles[j].rho / (z - poles[j].a)
            out[:, at] = base[:, None] ** np.array([order[i][1] for i in at])[None, :]
    return out


def split_coefficients(coef: np.ndarray, order: list[tuple[int, int]], n_poles: int
                       ) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """The fitted coefficients of ``order``'s first len(coef) columns, by kind and power."""
    kept = order[:len(coef)]
    mono = np.array([c for c, (j, _) in zip(coef, kept) if j < 0])
    per = tuple(np.array([c for c, (jj, _) in zip(coef, kept) if jj == j], complex)
                for j in range(n_poles))
    return mono, per
