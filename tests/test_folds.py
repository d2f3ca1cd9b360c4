"""Folds (Sec. 6): the exact rotational pattern through a parabolic line, signs, face types.

The oracle is a ring pattern with n-fold symmetry built by scalar root finding alone (no
Newton, no sign rules): node rows at colatitude θ_j on the meridians 2πk/n, face rows at
θ_f on the meridians 2π(k + ½)/n. The large circles touch on the mirror between two
meridians, so R(θ) = arcsin(sin θ sin(π/n)) and r = arccos(t cos R); a node and a face
are orthogonal (cos d = t cos R_v cos R_f) and each row is the *other* root of that relation
with the previous row. The orbit runs to the tip of the Gauss image and back: the fold.
"""

import numpy as np
import pytest
from scipy.optimize import brentq

from scmc.folds import FACE_TYPES, curvature_signs, face_type_counts, face_types
from scmc.surfaces.unduloid import Unduloid, _grid_mesh


class RingOrbit:
    """Rows of the n-fold rotational ODCP with constant t, from the equator (θ = π/2)."""

    def __init__(self, n: int, t: float, rows: int):
        self.n, self.t = n, t
        self.s, self.c = np.sin(np.pi / n), np.cos(np.pi / n)
        self.theta_max = np.pi - np.arcsin(np.sqrt(t * t - 1) / t / self.s)   # r = 0 there
        node, face = [np.pi / 2], []
        face.append(self._roots(node[0])[-1])
        while len(node) <= rows:
            node.append(self._other(face[-1], node[-1]))
            if len(face) < rows:
                face.append(self._other(node[-1], face[-1]))
        self.node, self.face = np.array(node), np.array(face)

    def cos_R(self, th):
        return np.sqrt(1 - self.s ** 2 * np.sin(th) ** 2)

    def R(self, th):
        return np.arcsin(self.s * np.sin(th))

    def r(self, th):
        return np.arccos(self.t * self.cos_R(th))

    def orth(self, x, y):
        return np.cos(x) * np.cos(y) + np.sin(x) * np.sin(y) * self.c - self.t * self.cos_R(x) * self.cos_R(y)

    def _roots(self, x):
        g = np.linspace(np.pi / 2 - 1.0, self.theta_max, 40001)
        v = self.orth(x, g)
        idx = np.nonzero(np.sign(v[:-1]) != np.sign(v[1:]))[0]
        return [brentq(lambda z: self.orth(x, z), g[i], g[i + 1], xtol=1e-15) for i in idx]

    def _other(self, x, y):
        return min((z for z in self._roots(x) if abs(z - y) > 1e-9), key=lambda z: abs(z - y))

    def touch_node(self, j):
        """Colatitude where the small circles of node rows j, j + 1 touch (on a meridian)."""
        return np.arccos(np.cos(self.face[j]) / self.cos_R(self.face[j]))


@pytest.fixture(scope="module")
def orbit():
    return RingOrbit(24, 1.002, 17)


def test_orbit_turns_at_the_fold_with_positive_radii(orbit):
    """No degeneracy under exact rotational symmetry: the rows go out to the tip of the
    Gauss image and come back, every small radius stays positive, and exactly one pair of
    node rows touches internally (type A) — next to the turn."""
    th = orbit.node
    turn = int(np.argmax(th))
    assert 0 < turn < len(th) - 1 and th[turn] < orbit.theta_max
    assert np.all(np.diff(th[:turn + 1]) > 0) and np.all(np.diff(th[turn:]) < 0)
    assert min(orbit.r(th).min(), orbit.r(orbit.face).min()) > 1e-3
    B = np.array([orbit.touch_node(j) for j in range(len(orbit.face))])
    d0, d1 = th[:-1] - B, th[1:] - B
    # both node circles pass through the touching point (tangency), to round-off
    assert np.max(np.abs(np.abs(d0) - orbit.r(th[:-1]))) < 1e-13
    assert np.max(np.abs(np.abs(d1) - orbit.r(th[1:]))) < 1e-13
    internal = np.nonzero(d0 * d1 > 0)[0]
    assert internal.tolist() == [turn]


def test_face_types_of_simple_sign_patterns():
    mesh = _grid_mesh(3, 2)                       # 4 rows of 3 vertices, family 1 along rows
    rows = np.repeat(np.arange(4), 3)
    assert face_type_counts(face_types(mesh, np.where(rows < 2, 1, -1))) == "synclastic 2, anticlastic 2, A 2"
    cols = np.tile(np.arange(3), 4)
    assert face_type_counts(face_types(mesh, np.where(cols == 1, -1, 1))) == "B 6"
    one = np.ones(12, int)
    one[4] = -1
    assert face_type_counts(face_types(mesh, one)) == "synclastic 2, D 4"
    alt = np.where((rows + cols) % 2 == 0, 1, -1)
    assert set(face_types(mesh, alt).tolist()) == {FACE_TYPES.index("C")}


def test_curvature_signs_follow_the_sign_of_K():
    """σ from the smooth Gauss image matches the sign of K = κ1 κ2 of the unduloid at the
    vertices and at the face centres, away from the parabolic line."""
    surf, step = Unduloid(0.3), 0.08
    M, N = 60, 4
    u = (np.arange(M + 1) - M / 2) * step + 0.013          # no row on the parabolic line
    v = (np.arange(N + 1) - N / 2) * step
    uu, vv = np.meshgrid(u, v, indexing="ij")
    mesh = _grid_mesh(M, N)
    sv, sf, rho = curvature_signs(mesh, surf.point(uu, vv).reshape(-1, 3),
                                  surf.normal(uu, vv).reshape(-1, 3))
    kp, km = surf.principal_curvatures(u)
    kpf, kmf = surf.principal_curvatures(u[:-1] + step / 2)
    assert np.array_equal(sv, np.repeat(np.sign(kp * km), N + 1).astype(int))
    assert np.array_equal(sf, np.repeat(np.sign(kpf * kmf), N).astype(int))
    assert (sv < 0).any() and (sv > 0).any()
    assert np.array_equal(np.sign(rho), np.concatenate([sv, sf]))
