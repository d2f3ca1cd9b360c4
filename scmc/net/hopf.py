"""The Hopf differential fitted as a holomorphic polynomial in a conformal parameter.

On a CMC the Hopf differential Q(z) dz² is holomorphic in any conformal parameter z (Hopf
1951), so instead of reading the principal directions off a noisy per-face estimate, the whole
field is fitted by one polynomial:

1. z: a discrete conformal map of the disc (least-squares conformal map, Lévy et al. 2002:
   min Σ_f A_f |∂z/∂ζ̄|² with two boundary vertices pinned), translated so that z = 0 at the
   centre of the film's rotational symmetry;
2. per face, the estimated Hopf field q_f = ((κ1 − κ2)/2) e^{2iθ} in the face frame ζ satisfies
   conj(q_f) dζ² = Q dz², i.e. conj(q_f) = Q(z_f) (∂z/∂ζ)²: a linear least-squares problem for
   the coefficients of Q, weighted by the face areas;
3. n-fold rotational symmetry about the centre (z ↦ e^{2πi/n} z) leaves Q dz² invariant, so
   only the powers z^k with k ≡ −2 (mod n) appear: Q(z) = z^m P(z^n), m the least such k ≥ 0
   (2 for the square, 1 for the equilateral triangle). The umbilic at the centre is then an
   exact zero of order m, and the fitted field has the symmetry exactly;
4. the isothermic coordinate w = ∫₀^z √Q dζ is evaluated in closed form along the ray
   (Gauss–Legendre): with √Q = ζ^{m/2} √P(ζ^n), w(z) = z^{(m+2)/2} ∫₀¹ t^{m/2} √P((tz)^n) dt,
   single-valued up to the sign of z^{(m+2)/2}, which is the chart's transition w ↦ −w.
   Since w(e^{2πi/n} z) = ±w(z), the grid εZ² centred at the umbilic gives a net with the
   film's symmetry.

The synclastic core: where K = H² − |q|² > 0. A film spanned by straight wires contains them,
so K ≤ 0 along them and in a band near the corners; M+ exists only where K > 0, so the net is
restricted to a disc |z| < R (symmetric in z) on which the fitted K stays above CORE_MARGIN·H²,
and to whole orbits of cells under the rotation.

Boundary angles: at the core's rim the Gauss image is about ten times thinner across than
along, and the measured normals' noise turns its corner angles by tens of degrees; the steps
of the Gauss image along the net's boundary are taken from the fitted shape operator instead.

Kept as one module: the ``--hopf-fit`` check route (symmetry, symmetric fit, core chart,
symmetric cells, fitted boundary angles) reads as one argument from the symmetry to the net.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from ..errors import SCMCError
from .curvature import Curvature
from .trisurface import TriSurface
from .conformal import conformal_map, dz_dzeta, insert_vertex, refine_fan, sub_curvature, sub_surface

if TYPE_CHECKING:
    from .cones import ConeChart

SYMMETRY_TOL = 2e-3         # rotated boundary within this × span of the boundary: symmetric
MAX_SYMMETRY = 12
GAUSS_NODES = 48            # Gauss–Legendre nodes for w = ∫ √Q along a ray
FAN_ANGLE = 0.8            # fan angles at the cone below this × 2π/(m + 2)
CORE_MARGIN = 0.3           # the core keeps K ≥ this × H² (fitted K): κ2/κ1 ≥ 0.09 there


@dataclass
class Symmetry:
    """An n-fold rotation of the boundary about an axis through ``centre``."""

    order: int
    centre: np.ndarray          # (3,) a point of the axis (the boundary's centroid)
    axis: np.ndarray            # (3,) unit

    @property
    def umbilic_order(self) -> int:
        """The least m ≥ 0 with m ≡ −2 (mod n): the order of the Hopf zero on the axis."""
        return (-2) % self.order


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    a = axis / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def boundary_symmetry(surf: TriSurface) -> Symmetry | None:
    """The largest n ≥ 3 such that the rotation by 2π/n about the boundary's axis maps the
    boundary onto itself (to SYMMETRY_TOL of the span); None if there is none. The axis goes
    through the length-weighted centroid of the boundary along the normal of its best plane."""
    if len(surf.boundary_loops) != 1:
        return None
    X = surf.vertices
    loop = surf.boundary_loops[0]
    a, b = X[loop], X[np.roll(loop, -1)]
    length = np.linalg.norm(b - a, axis=1)
    centre = np.sum(0.5 * (a + b) * length[:, None], axis=0) / length.sum()
    _, _, Vt = np.linalg.svd(a - centre, full_matrices=False)
    axis = Vt[2]
    # the boundary polyline, densely sampled
    s = np.linspace(0, 1, 16, endpoint=False)
    dense = (a[:, None, :] + s[None, :, None] * (b - a)[:, None, :]).reshape(-1, 3)
    tree = cKDTree(dense)
    span = surf.span
    h = float(length.max())
    for n in range(MAX_SYMMETRY, 2, -1):
        R = _rotation(axis, 2 * np.pi / n)
        d, _ = tree.query((a - centre) @ R.T + centre)
        # the sampled polyline is within h/32 of every point of it
        if np.max(d) <= SYMMETRY_TOL * span + h / 32:
            return Symmetry(order=n, centre=centre, axis=axis)
    return None


def axis_point(surf: TriSurface, sym: Symmetry) -> tuple[int, np.ndarray]:
    """The triangle pierced by the symmetry axis and the piercing point (nearest to the
    boundary's centroid if the axis meets the surface more than once)."""
    X, F = surf.vertices, surf.faces
    e1 = np.cross(sym.axis, [1.0, 0, 0] if abs(sym.axis[0]) < 0.9 else [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(sym.axis, e1)
    P = np.stack([(X - sym.centre) @ e1, (X - sym.centre) @ e2], axis=1)
    t = P[F]
    T = np.stack([t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]], axis=2)
    det = np.linalg.det(T)
    ok = np.abs(det) > 1e-300
    lam = np.full((len(F), 2), -1.0)
    lam[ok] = np.linalg.solve(T[ok], -t[ok, 0][..., None])[..., 0]
    bary = np.column_stack([1 - lam.sum(1), lam])
    hit = np.nonzero(bary.min(1) >= -1e-12)[0]
    if len(hit) == 0:
        raise SCMCError(f"{surf.source}: the symmetry axis does not meet the surface")
    pts = np.einsum("fk,fkc->fc", bary[hit], X[F[hit]])
    k = int(np.argmin(np.abs((pts - sym.centre) @ sym.axis)))
    return int(hit[k]), pts[k]


@dataclass
class HopfFit:
    """Q(z) = Σ_k c_k z^{m + n k} fitted to a surface's Hopf field."""

    m: int
    n: int
    coef: np.ndarray              # complex, for the powers m + n k of z / scale
    scale: float                  # z is divided by this in the basis (conditioning)
    residual_rms: float           # rms |conj q − Q (∂z/∂ζ)²| / rms |q|
    info: dict = field(default_factory=dict)

    def powers(self) -> np.ndarray:
        return self.m + self.n * np.arange(len(self.coef))

    def Q(self, z: np.ndarray) -> np.ndarray:
        zs = np.asarray(z) / self.scale
        return np.sum(self.coef * zs[..., None] ** self.powers(), axis=-1) / self.scale ** 2

    def P(self, u: np.ndarray) -> np.ndarray:
        """P(u) with Q(z) = z^m P(z^n) (in the scaled variable)."""
        return np.sum(self.coef * np.asarray(u)[..., None] ** np.arange(len(self.coef)), axis=-1)

    def w(self, z: np.ndarray) -> np.ndarray:
        """w = ∫₀^z √Q dζ, the principal branch of z^{(m+2)/2}; √P continued along the ray."""
        z = np.asarray(z, complex)
        x, wt = np.polynomial.legendre.leggauss(GAUSS_NODES)
        t = 0.5 * (x + 1)
        wt = 0.5 * wt
        if self.m % 2:            # t = s²: t^{m/2} dt = 2 s^{m+1} ds, a smooth integrand
            wt = 2 * t * wt
            t = t ** 2
        zs = z / self.scale
        Pt = self.P((t[None, :] * zs[:, None]) ** self.n)          # (N, G)
        # √P continued from t = 0 along the ray (no zero of P inside: checked by the caller)
        ph = np.unwrap(np.angle(np.concatenate([np.broadcast_to(self.P(0.0), (len(z), 1)), Pt],
                                                axis=1)), axis=1)[:, 1:]
        sqrtP = np.sqrt(np.abs(Pt)) * np.exp(0.5j * ph)
        J = np.sum(wt * t ** (self.m / 2) * sqrtP, axis=1)
        # in unscaled units: √Q dζ = (1/scale) √(coef-poly) · scale dζs
        return zs ** ((self.m + 2) / 2) * J


def fit_hopf(surf: TriSurface, curv: Curvature, z: np.ndarray, m: int, n: int,
             terms: int, faces: np.ndarray | None = None, dz: np.ndarray | None = None) -> HopfFit:
    """Least-squares Q(z) = Σ_{k<terms} c_k z^{m+nk} to conj(q_f) = Q(z_f)(∂z/∂ζ)², weights A_f
    (``dz``: ∂z/∂ζ per face, if already known)."""
    if faces is None:
        faces = np.arange(surf.n_faces)
    zf = z[surf.faces[faces]].mean(axis=1)
    d = (dz_dzeta(surf, z) if dz is None else dz)[faces]
    scale = float(np.max(np.abs(zf)))
    pw = m + n * np.arange(terms)
    Bm = (zf[:, None] / scale) ** pw[None, :] * (d ** 2)[:, None] / scale ** 2
    sw = np.sqrt(surf.face_areas[faces])
    target = np.conj(curv.hopf[faces])
    coef, *_ = np.linalg.lstsq(Bm * sw[:, None], target * sw, rcond=None)
    res = Bm @ coef - target
    rms = float(np.sqrt(np.sum(surf.face_areas[faces] * np.abs(res) ** 2)
                        / np.sum(surf.face_areas[faces] * np.abs(target) ** 2)))
    return HopfFit(m=m, n=n, coef=coef, scale=scale, residual_rms=rms)


def choose_terms(surf: TriSurface, curv: Curvature, z: np.ndarray, m: int, n: int,
                 max_terms: int = 10, gain: float = 0.02, dz: np.ndarray | None = None) -> HopfFit:
    """The fit with the fewest terms after which one more term lowers the residual by less
    than ``gain`` (relative): the smooth part of the field, not the estimator's noise."""
    dz = dz_dzeta(surf, z) if dz is None else dz
    best = fit_hopf(surf, curv, z, m, n, 1, dz=dz)
    for terms in range(2, max_terms + 1):
        nxt = fit_hopf(surf, curv, z, m, n, terms, dz=dz)
        if nxt.residual_rms > (1 - gain) * best.residual_rms:
            break
        best = nxt
    return best


def sqrt_branch_signs(faces: np.ndarray, z: np.ndarray, cone: int) -> np.ndarray:
    """(V,) signs σ_v making σ_v·√z_v (principal root) continuous over the edges of a mesh cut
    open from the cone (z = 0) to the boundary: breadth-first from one vertex, each neighbour
    takes the root nearer to its parent's."""
    from collections import deque

    V = len(z)
    e = np.r_[faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]
    e = e[(e[:, 0] != cone) & (e[:, 1] != cone)]
    A = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(V, V))
    A = (A + A.T).tocsr()
    r = np.sqrt(z.astype(complex))
    sign = np.zeros(V, np.int8)
    sign[cone] = 1
    for root in range(V):
        if sign[root]:
            continue
        sign[root] = 1
        queue = deque([root])
        while queue:
            v = queue.popleft()
            rv = sign[v] * r[v]
            for u in A.indices[A.indptr[v]:A.indptr[v + 1]]:
                if not sign[u]:
                    sign[u] = 1 if abs(r[u] - rv) <= abs(r[u] + rv) else -1
                    queue.append(u)
    return sign.astype(float)


@dataclass
class HopfNetResult:
    """The chart of the synclastic core built from the fitted Hopf differential."""

    chart: "ConeChart"           # on the core (cone at the centre)
    fit: HopfFit
    symmetry: Symmetry
    full: TriSurface             # the input with the axis point inserted
    z: np.ndarray                # (V,) conformal parameter of ``full``, 0 at the centre
    core_radius: float
    core_faces: np.ndarray       # faces of ``full`` in the core
    umbilic: np.ndarray          # (3,) the centre
    other_zeros: list[tuple[int, np.ndarray]]   # (order, z) zeros of Q off the centre, in the film
    info: dict = field(default_factory=dict)


def fitted_hopf_field(surf: TriSurface, z: np.ndarray, fit: HopfFit,
                      dz: np.ndarray | None = None) -> np.ndarray:
    """(F,) the face-frame Hopf field of the fitted Q: q_f = conj(Q(z_f) (∂z/∂ζ)²);
    ``dz`` is :func:`dz_dzeta` when the caller has it already."""
    zf = z[surf.faces].mean(axis=1)
    return np.conj(fit.Q(zf) * (dz_dzeta(surf, z) if dz is None else dz) ** 2)


def _inside(poly: np.ndarray, pts: np.ndarray) -> np.ndarray:
    from matplotlib.path import Path

    return Path(np.column_stack([poly.real, poly.imag])).contains_points(
        np.column_stack([pts.real, pts.imag]))


def zeros_off_centre(fit: HopfFit, boundary_z: np.ndarray) -> list[tuple[int, np.ndarray]]:
    """Zeros of P(z^n) inside the film's image in z: each root u of P gives the n-orbit
    z = u^{1/n} e^{2πik/n}, simple zeros of Q (order 1 each)."""
    if len(fit.coef) < 2:
        return []
    roots = np.roots(fit.coef[::-1])
    out = []
    for u in roots:
        zs = np.abs(u) ** (1 / fit.n) * np.exp(1j * (np.angle(u) + 2 * np.pi * np.arange(fit.n)) / fit.n)
        zz = zs * fit.scale
        keep = _inside(boundary_z, zz)
        out += [(1, zk) for zk in zz[keep]]
    return out


def hopf_core_chart(surf0: TriSurface, sym: Symmetry, H: float) -> HopfNetResult:
    """The isothermic chart w = ∫√Q dz of the synclastic core around the symmetry centre,
    with the centre as the cone point (w = 0 there), normalised to H = 1."""
    from .curvature import curvature
    from .isothermic import signed_areas
    from .trisurface import surface_from_arrays

    f, p = axis_point(surf0, sym)
    X, F, v = insert_vertex(surf0.vertices, surf0.faces, f, p)
    # the chart multiplies the angles at the cone by (m + 2)/2; each must stay below π
    X, F = refine_fan(X, F, v, FAN_ANGLE * 2 * np.pi / (sym.umbilic_order + 2))
    full = surface_from_arrays(X, F, units=surf0.units, source=surf0.source)
    cone = int(np.argmin(np.linalg.norm(full.vertices - p, axis=1)))
    curv = curvature(full)
    if curv.flipped:                  # keep the input's convention: H > 0 on its normal side
        H = abs(H)
    z = conformal_map(full)
    z = z - z[cone]
    m, n = sym.umbilic_order, sym.order
    dz = dz_dzeta(full, z)
    fit = choose_terms(full, curv, z, m, n, dz=dz)
    # the order is imposed by the symmetry; the fit with every power says whether the data
    # agree: its coefficients below z^m, relative to that of z^m
    free = fit_hopf(full, curv, z, 0, 1, m + n + 1, dz=dz)
    order_check = float(np.max(np.abs(free.coef[:m])) / np.abs(free.coef[m])) if m else 0.0
    q_fit = fitted_hopf_field(full, z, fit, dz=dz)
    K_fit = H ** 2 - np.abs(q_fit) ** 2
    zf = np.abs(z[full.faces].mean(axis=1))
    loop = full.boundary_loops[0]
    R_b = float(np.min(np.abs(z[loop])))
    bad = K_fit < CORE_MARGIN * H ** 2
    R_K = float(np.min(zf[bad])) if bad.any() else np.inf
    others = zeros_off_centre(fit, z[loop])
    R_z = min([abs(zk) for _, zk in others], default=np.inf)
    R = min(R_b, R_K, R_z)
    core_faces = _core_faces(full, z, cone, R, surf0.source)
    core, used = sub_surface(full, core_faces)
    chart = _core_chart(core, sub_curvature(curv, used, core_faces), int(np.nonzero(used == cone)[0][0]),
                        z[used], fit, m, H)
    W, Fc = chart.w, chart.faces
    # the whole film's chart area (for the cut-away count), from the fitted field
    A_w_full = float(np.sum(full.face_areas * np.abs(q_fit)) * H)
    return HopfNetResult(chart=chart, fit=fit, symmetry=sym, full=full, z=z, core_radius=R,
                         core_faces=core_faces, umbilic=full.vertices[cone], other_zeros=others,
                         info={"core_vertices": used, "R_boundary": R_b, "R_K": R_K, "R_zeros": R_z,
                               "terms": len(fit.coef), "order_check": order_check,
                               "free_coefficients": np.abs(free.coef).tolist(), "fit_residual_rms": fit.residual_rms,
                               "chart_area_film": A_w_full,
                               "chart_area_core": float(signed_areas(W, Fc).sum()),
                               "core_area_fraction": float(full.face_areas[core_faces].sum()
                                                           / full.face_areas.sum()),
                               "K_negative_fraction_fit": float(full.face_areas[K_fit < 0].sum()
                                                                / full.face_areas.sum())})



def _core_faces(full: TriSurface, z: np.ndarray, cone: int, R: float, source: str) -> np.ndarray:
    """The faces inside |z| < R connected to the cone: the core around the centre."""
    from scipy.sparse.csgraph import connected_components

    cand = np.nonzero(np.abs(z[full.faces]).max(axis=1) < R)[0]
    if not np.any(full.faces[cand] == cone):
        raise SCMCError(f"{source}: the film has no synclastic core around its centre")
    fa = full.faces[cand]
    e = np.r_[fa[:, [0, 1]], fa[:, [1, 2]], fa[:, [2, 0]]]
    Vn = full.n_vertices
    A = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(Vn, Vn))
    _, lab = connected_components(A, directed=False)
    return cand[lab[fa[:, 0]] == lab[cone]]


def _core_chart(core: TriSurface, ccurv: Curvature, c: int, zc: np.ndarray, fit: HopfFit, m: int,
                H: float) -> "ConeChart":
    """The chart w = √H ∫√Q dz on the core, cut open from the cone when its order is odd."""
    from .cones import ConeChart, _cut_paths, cut_open
    from .isothermic import signed_areas

    w_principal = fit.w(zc)
    if m % 2:
        paths = _cut_paths(core, [c], [True])
        Fc, original, _ = cut_open(core, paths)
        w = sqrt_branch_signs(Fc, zc[original], c) * w_principal[original]
    else:
        paths = []
        Fc, original = core.faces.copy(), np.arange(core.n_vertices)
        w = w_principal
    w = np.sqrt(H) * w
    W = np.column_stack([w.real, w.imag])
    chart = ConeChart(surf=core, curv=ccurv, faces=Fc, original=original, w=W,
                      cone_vertices=[c], orders=[m], origin=np.zeros(2),
                      info={"paths": [pp.tolist() for pp in paths], "sides": 0,
                            "transitions": [-1] * len(paths)})
    chart.info["flipped_faces"] = int(np.sum(signed_areas(W, Fc) <= 0))
    return chart

def net_symmetry(points: np.ndarray, quads: np.ndarray, sym: Symmetry) -> dict:
    """Does the rotation by 2π/n map the net onto itself? Nodes are matched to the nearest
    rotated node; the result says whether the matching is a bijection that maps cells to
    cells, and the largest node displacement over the mean edge."""
    R = _rotation(sym.axis, 2 * np.pi / sym.order)
    rot = (points - sym.centre) @ R.T + sym.centre
    d, j = cKDTree(points).query(rot)
    edge = float(np.mean(np.linalg.norm(points[quads] - points[np.roll(quads, -1, axis=1)], axis=2)))
    bijective = len(np.unique(j)) == len(points)
    cells = {tuple(sorted(q)) for q in quads.tolist()}
    mapped = {tuple(sorted(j[q])) for q in quads.tolist()}
    return {"order": sym.order, "bijective": bool(bijective), "cells_to_cells": bool(cells == mapped),
            "max_displacement_over_edge": float(d.max() / edge)}


def node_parameters(res: HopfNetResult, grid, eps: float, H: float) -> np.ndarray:
    """(V,) the exact conformal parameter of each net node: the root near its interpolated z of
    w(z)² = w*², w* its grid point (squares: the sign of the branch does not matter)."""
    core = res.chart.surf
    zc = res.z[_core_vertices(res)]
    z0 = np.einsum("vk,vk->v", grid.bary, zc[core.faces[grid.face]])
    g0 = np.sqrt(H) * res.fit.w(z0)
    target = (eps * (np.round(g0.real / eps) + 1j * np.round(g0.imag / eps))) ** 2

    def G(z):
        return H * res.fit.w(z) ** 2

    z = z0.copy()
    for _ in range(8):
        h = 1e-7 * np.maximum(np.abs(z), 1e-3 * res.core_radius)
        dG = (G(z + h) - G(z - h)) / (2 * h)
        ok = np.abs(dG) > 0
        step = np.where(ok, (G(z) - target) / np.where(ok, dG, 1), 0)
        z = z - step
    return z


def _core_vertices(res: HopfNetResult) -> np.ndarray:
    return res.info["core_vertices"]


def restrict_grid(grid, keep: np.ndarray):
    """The grid net made of the cells ``keep`` (bool per cell), without nodes where the kept
    cells touch only at a corner (their cells are dropped, repeatedly): one fan per node."""
    from ..mesh import QuadMesh
    from .quadnet import GridNet

    quads = grid.mesh.faces
    keep = keep.copy()
    while True:
        q = quads[keep]
        # a node is pinched when more than one boundary half-edge leaves it
        he = np.stack([q.ravel(), np.roll(q, -1, axis=1).ravel()], axis=1)
        key = he[:, 0] * grid.mesh.n_vertices + he[:, 1]
        rev = he[:, 1] * grid.mesh.n_vertices + he[:, 0]
        boundary = ~np.isin(key, rev)
        out_deg = np.bincount(he[boundary, 0], minlength=grid.mesh.n_vertices)
        pinched = np.nonzero(out_deg > 1)[0]
        if len(pinched) == 0:
            break
        keep &= ~np.isin(quads, pinched).any(axis=1)
    if not keep.any():
        raise SCMCError("no whole grid cell fits inside the synclastic core; choose a smaller step")
    q = quads[keep]
    used = np.unique(q)
    remap = np.full(grid.mesh.n_vertices, -1, np.int64)
    remap[used] = np.arange(len(used))
    sides = {tuple(sorted(p)) for p in np.stack([q.ravel(), np.roll(q, -1, axis=1).ravel()], 1).tolist()}
    e = grid.mesh.edges
    ek = np.array([tuple(sorted(p)) in sides for p in e.tolist()])
    mesh = QuadMesh(len(used), remap[q], remap[e[ek]], grid.mesh.family[ek])
    out = GridNet(mesh=mesh, ij=grid.ij[used], w=grid.w[used], face=grid.face[used],
                  bary=grid.bary[used], step=grid.step, info=dict(grid.info))
    out.info["cells"] = mesh.n_faces
    return out


def symmetric_core_cells(res: HopfNetResult, grid, eps: float, H: float) -> np.ndarray:
    """(cells,) bool: the traced cells nearer to the centre (max |z| of their corners, with the
    exact node parameters of :func:`node_parameters`) than the nearest cell whose orbit under
    z ↦ e^{2πi/n} z is not wholly traced. The node set of the fitted Q is invariant under the
    rotation, so the kept cells are a union of whole orbits: the net has the symmetry."""
    zn = node_parameters(res, grid, eps, H)
    res.info["node_z"] = zn
    q = grid.mesh.faces
    rc = np.max(np.abs(zn[q]), axis=1)
    tree = cKDTree(np.column_stack([zn.real, zn.imag]))
    tol = 1e-6 * res.core_radius
    cells = {tuple(sorted(c)) for c in q.tolist()}
    complete = np.ones(len(q), bool)
    n = res.symmetry.order
    for k in range(1, n):
        zr = zn * np.exp(2j * np.pi * k / n)
        d, j = tree.query(np.column_stack([zr.real, zr.imag]))
        for c, quad in enumerate(q.tolist()):
            if complete[c] and (np.any(d[quad] > tol) or tuple(sorted(j[quad])) not in cells):
                complete[c] = False
    R_s = float(np.min(rc[~complete])) if (~complete).any() else np.inf
    res.info["R_symmetric"] = R_s
    return rc < R_s - tol


def fitted_shape_operators(res: HopfNetResult, H: float) -> np.ndarray:
    """(F, 3, 3) per core face the shape operator of the fitted field: H on the tangent plane
    plus the traceless part Re q (b1b1ᵀ − b2b2ᵀ) + Im q (b1b2ᵀ + b2b1ᵀ) in the face frame."""
    q = fitted_hopf_field(res.full, res.z, res.fit)[res.core_faces]
    b1, b2 = res.chart.curv.face_frame[:, 0], res.chart.curv.face_frame[:, 1]

    def outer(a, b):
        return np.einsum("fi,fj->fij", a, b)

    return (H * (outer(b1, b1) + outer(b2, b2)) + q.real[:, None, None] * (outer(b1, b1) - outer(b2, b2))
            + q.imag[:, None, None] * (outer(b1, b2) + outer(b2, b1)))


def fitted_boundary_angles(mesh, points: np.ndarray, normals: np.ndarray,
                           shape: np.ndarray) -> np.ndarray:
    """Φ_v as :func:`scmc.gauss_map.boundary_angles` measures it, with the Gauss-image step to
    a boundary neighbour a taken as S̄ (X_a − X_v), S̄ the mean of the two nodes' fitted shape
    operators (``shape``, (V, 3, 3)), instead of n(a) − n(v). Near the core's rim the Gauss
    image is ten times thinner across than along, and the measured normals' noise turns the
    corner angles there by up to 65°; the fitted field is smooth."""
    phi = np.full(mesh.n_vertices, np.nan)
    first = np.nonzero(mesh.twin == -1)[0]
    v = mesh.he_origin[first]
    a = mesh.he_target[first]
    last = np.nonzero(mesh.twin[mesh.corner_prev] == -1)[0]
    b_of = np.empty(mesh.n_vertices, np.int64)
    b_of[mesh.he_origin[last]] = mesh.he_origin[mesh.corner_prev[last]]
    b = b_of[v]
    n = normals[v]

    def step(x):
        g = np.einsum("vij,vj->vi", 0.5 * (shape[v] + shape[x]), points[x] - points[v])
        return g - np.sum(g * n, axis=1)[:, None] * n

    ta, tb = step(a), step(b)
    ang = np.arctan2(np.sum(np.cross(ta, tb) * n, axis=1), np.sum(ta * tb, axis=1))
    phi[v] = np.mod(ang, 2 * np.pi)
    return phi
