"""The curvature-line chart of a film with one hole (an annulus), measured: how far it closes.

A film spanned between an outer wire and an inner one (a courtyard roof around a drum) is an
annulus, not a disc, so the disc route (:mod:`scmc.net.cone_net`) refuses it. What closing
the S-CMC around the hole asks for, and what this module measures:

1. **Q on the annulus.** z is the discrete conformal map (LSCM) of the annulus; its image is
   a doubly connected planar domain, and Q dz² is holomorphic on it but not at the hole, so Q
   is fitted as a *Laurent* polynomial Σ_{|k|≤K} c_k (z − z_h)^k about the hole's centre z_h
   (the same area-weighted least squares as :func:`scmc.net.holomorphic.fit_whole`, powers
   taken in the order 0, −1, 1, −2, 2, … and the number of terms by the same plateau rule).
2. **The branch of √Q around the hole.** √Q dz is single-valued along a loop around the hole
   exactly when the winding of Q along it is even (the parity does not depend on the
   conformal parameter: changing it multiplies Q by a square). The zeros inside the annulus
   are the roots of z^K Q there; by the argument principle their number is the winding along
   the outer loop minus that along the inner one.
3. **The period** P = ∮ √Q dz along the hole's loop (Gauss–Legendre on each segment, √Q
   continued along the loop): the curvature-line coordinate w = ∫ √Q dz comes back as w + P
   (even winding) or −w + P (odd winding). The grid closes around the hole when √H P is a
   vector of the grid εZ² (√H w is the chart the net is traced in, ε its step): the rounded
   vector and |√H P/ε − round| are reported. P is a conformal invariant (the same for any
   conformal parameter), so the catenoid and the Delaunay unduloid give it in closed form.
4. **A periodic net.** :func:`cylinder_net` is the combinatorics of a grid identified by a
   period (a cylinder of quads), on which :func:`scmc.odcp.solve_odcp` runs unchanged, and
   :func:`ring_periods` measures what the ODCP does not impose: the holonomy of the packing's
   layout on the sphere around the hole (a rotation, three conditions) and the period of the
   Combescure 1-form dM around it (a 3-vector, three more). :func:`unduloid_ring` is the one
   such net known in closed form; :func:`through_path` is the cut that opens the film's
   annulus into a disc for the chart, whose net :mod:`scmc.net.annulus_net` traces and closes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable

import numpy as np

from ..errors import SCMCError
from ..mesh import QuadMesh
from .curvature import Curvature
from .conformal import dz_dzeta
from ..film.polygon import polygon_area_2d
from .holomorphic import continued_sqrt, nested_fit
from .trisurface import TriSurface

if TYPE_CHECKING:
    from ..odcp import Packing

MAX_ORDER = 12              # Laurent terms up to (z − z_h)^{±MAX_ORDER}
LOOP_NODES = 16             # Gauss–Legendre nodes per loop segment
WINDING_SAMPLES = 8         # samples of Q per loop segment for the argument principle


def laurent_powers(n_terms: int) -> np.ndarray:
    """The powers 0, −1, 1, −2, 2, … of the first n_terms terms (nested fits)."""
    k = np.arange(n_terms)
    return np.where(k % 2 == 1, -(k + 1) // 2, k // 2)


@dataclass
class LaurentHopf:
    """Q(z) = Σ c_k ((z − centre)/scale_k)^k with scale_k the outer radius for k ≥ 0 and the
    inner one for k < 0 (every basis function at most 1 in modulus on the film)."""

    coef: np.ndarray
    powers: np.ndarray
    centre: complex
    r_out: float
    r_in: float
    residual_rms: float
    residuals_tried: list[float] = field(default_factory=list)

    def basis(self, z: np.ndarray) -> np.ndarray:
        return _laurent_basis(np.asarray(z, complex), self.powers, self.centre, self.r_out, self.r_in)

    def Q(self, z: np.ndarray) -> np.ndarray:
        z = np.asarray(z, complex)
        return (self.basis(z.ravel()) @ self.coef).reshape(z.shape)

    def roots(self) -> np.ndarray:
        """Every root of Q in C \\ {centre}: the roots of the polynomial (z − z_h)^K Q(z)."""
        K = int(max(0, -self.powers.min()))
        top = int(self.powers.max()) + K
        poly = np.zeros(top + 1, complex)             # coefficients of u^j, u = z − z_h
        for c, k in zip(self.coef, self.powers):
            s = self.r_out if k >= 0 else self.r_in
            poly[k + K] += c * float(s) ** (-k)
        while len(poly) > 1 and poly[0] == 0:         # a zero at the centre is not on the film
            poly = poly[1:]
        return self.centre + np.roots(poly[::-1]) if len(poly) > 1 else np.zeros(0, complex)


def _laurent_basis(z: np.ndarray, powers: np.ndarray, centre: complex, r_out: float,
                   r_in: float) -> np.ndarray:
    u = z - centre
    scale = np.where(powers >= 0, r_out, r_in)
    return (u[:, None] / scale[None, :]) ** powers[None, :]


def polygon_centroid(loop: np.ndarray) -> complex:
    """Area centroid of a closed polygon given as complex points (the shoelace formula)."""
    a, b = loop, np.roll(loop, -1)
    cross = (np.conj(a) * b).imag
    area = cross.sum() / 2
    return complex(np.sum((a + b) * cross) / (6 * area))


def fit_laurent(surf: TriSurface, curv: Curvature, z: np.ndarray, inner: np.ndarray,
                max_order: int = MAX_ORDER) -> LaurentHopf:
    """The Laurent fit of conj(q_f) = Q(z_f)(∂z/∂ζ)² about the centroid of the hole's image
    ``z[inner]``; the number of terms by the plateau rule of :func:`nested_fit`."""
    zf = z[surf.faces].mean(axis=1)
    centre = polygon_centroid(z[inner])
    r_out = float(np.max(np.abs(zf - centre)))
    r_in = float(np.min(np.abs(z[inner] - centre)))
    powers = laurent_powers(2 * max_order + 1)
    dz = dz_dzeta(surf, z)
    sw = np.sqrt(surf.face_areas)
    A = _laurent_basis(zf, powers, centre, r_out, r_in) * (dz ** 2 * sw)[:, None]
    coef, res = nested_fit(A, np.conj(curv.hopf) * sw)
    n = len(coef)
    return LaurentHopf(coef=coef, powers=powers[:n], centre=centre, r_out=r_out, r_in=r_in,
                       residual_rms=res[n - 1], residuals_tried=res)


def loop_winding(Q: Callable[[np.ndarray], np.ndarray], loop: np.ndarray, samples: int = WINDING_SAMPLES) -> int:
    """The winding number of Q along the closed polygon ``loop`` (argument principle)."""
    pts = _loop_samples(loop, np.linspace(0, 1, samples, endpoint=False))
    v = Q(pts)
    v = np.r_[v, v[:1]]
    return int(round(np.sum(np.angle(v[1:] / v[:-1])) / (2 * np.pi)))


def _loop_samples(loop: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points a + s (b − a) on every segment of the closed polygon, segment by segment."""
    a, b = loop, np.roll(loop, -1)
    return (a[:, None] + s[None, :] * (b - a)[:, None]).ravel()


def loop_period(Q: Callable[[np.ndarray], np.ndarray], loop: np.ndarray, nodes: int = LOOP_NODES) -> tuple[complex, int]:
    """P = ∮ √Q dz along the closed polygon (√Q continued along it from the principal root
    at the first node) and the monodromy: +1 when the continued root comes back to itself,
    −1 when it comes back as its negative (an odd winding of Q)."""
    x, wt = np.polynomial.legendre.leggauss(nodes)
    s = 0.5 * (x + 1)
    pts = _loop_samples(loop, s)
    root = continued_sqrt(Q(np.r_[pts, pts[:1]]))
    d = (np.roll(loop, -1) - loop)
    P = complex(np.sum(0.5 * wt[None, :] * root[:-1].reshape(len(loop), nodes) * d[:, None]))
    back = root[-1]
    sign = 1 if abs(back - root[0]) < abs(back + root[0]) else -1
    return P, sign


def grid_vector(P: complex, step: float) -> tuple[tuple[int, int], float]:
    """The grid vector (a, b) ∈ Z² nearest to P/ε and |P/ε − (a + ib)| in cells."""
    c = P / step
    a, b = int(np.rint(c.real)), int(np.rint(c.imag))
    return (a, b), float(abs(c - complex(a, b)))


def zeros_in_annulus(hopf: LaurentHopf, outer: np.ndarray, inner: np.ndarray) -> np.ndarray:
    """The roots of Q inside the outer polygon and outside the inner one (the film's image)."""
    from .hopf import _inside

    r = hopf.roots()
    keep = _inside(outer, r) & ~_inside(inner, r) if len(r) else np.zeros(0, bool)
    return r[keep]


def hole_loops(surf: TriSurface, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(outer, inner) boundary loops of an annulus, as vertex indices, each ordered
    counter-clockwise in z: the outer one encloses the larger area of the image."""
    loops = surf.boundary_loops
    if len(loops) != 2:
        raise SCMCError(f"{surf.source}: an annulus has 2 boundary loops, this film has {len(loops)}")
    area = [float(_signed_area(z[lp])) for lp in loops]
    order = np.argsort(np.abs(area))[::-1]
    out = []
    for i in order:
        lp = np.asarray(loops[i])
        out.append(lp if area[i] > 0 else lp[::-1])
    return out[0], out[1]


def _signed_area(loop: np.ndarray) -> float:
    return polygon_area_2d(np.column_stack([loop.real, loop.imag]))


def level_loop(surf: TriSurface, z: np.ndarray, inner: np.ndarray, rings: int) -> np.ndarray:
    """The vertex loop ``rings`` edges out from the inner boundary (counter-clockwise in z):
    the outer boundary of the faces whose vertices are all within that graph distance of it.
    A loop around the hole that also encloses the zeros lying next to the inner wire."""
    import scipy.sparse.csgraph as csg
    from .conformal import sub_surface

    d = csg.shortest_path(surf.adjacency, unweighted=True, indices=inner).min(axis=0)
    faces = np.nonzero(d[surf.faces].max(axis=1) <= rings)[0]
    sub, old = sub_surface(surf, faces)
    loops = [old[np.asarray(lp)] for lp in sub.boundary_loops if not np.isin(old[lp], inner).all()]
    loop = max(loops, key=len)
    return loop if _signed_area(z[loop]) > 0 else loop[::-1]


def chart_step(surf: TriSurface, fit: LaurentHopf, z: np.ndarray, H: float,
               edge_length: float) -> float:
    """ε of the net for cells of about ``edge_length`` (as :func:`scmc.routes.steps.choose_step`:
    ε² = the chart's area H Σ A_f |q_f| of the fitted field over the number of cells)."""
    zf = z[surf.faces].mean(axis=1)
    q = np.abs(fit.Q(zf) * dz_dzeta(surf, z) ** 2)
    area_w = float(H * np.sum(surf.face_areas * q))
    cells = float(np.sum(surf.face_areas)) / edge_length ** 2
    return float(np.sqrt(area_w / cells))


@dataclass
class CylinderNet:
    """A grid identified by the period (around, twist): vertex (i, j), 0 ≤ i < around,
    0 ≤ j ≤ along, with (around, j) ≡ (0, j + twist); i-edges are family 1. ``cut`` is the
    same net opened along the seam i = around (its vertices i = around separate), with the
    periodic vertex of each cut vertex in ``original``, faces in the same order."""

    mesh: QuadMesh
    cut: QuadMesh
    original: np.ndarray
    ij: np.ndarray                  # (V_cut, 2) grid coordinates of the cut net's vertices


def cylinder_net(around: int, along: int, twist: int = 0) -> CylinderNet:
    """The periodic combinatorics of a curvature-line net whose period rounds to the grid
    vector (around, twist): the faces of the strip whose four corners exist."""
    if around < 3 or along < 1:
        raise SCMCError(f"a cylinder net needs at least 3 cells around and 1 along, got "
                        f"{around} x {along}")
    i, j = np.meshgrid(np.arange(around + 1), np.arange(along + 1), indexing="ij")
    ij = np.column_stack([i.ravel(), j.ravel()])
    seam = ij[:, 0] == around
    ij = ij[~seam | ((ij[:, 1] + twist >= 0) & (ij[:, 1] + twist <= along))]
    index = {(int(a), int(b)): k for k, (a, b) in enumerate(ij)}
    wrap = np.where(ij[:, 0] == around, 0, ij[:, 0])
    orig_ij = np.column_stack([wrap, ij[:, 1] + np.where(ij[:, 0] == around, twist, 0)])
    periodic = np.nonzero(ij[:, 0] < around)[0]
    slot = {(int(a), int(b)): n for n, (a, b) in enumerate(ij[periodic])}
    original = np.array([slot[(int(a), int(b))] for a, b in orig_ij])
    quads = [(a, b) for a in range(around) for b in range(along)]
    corners = [[(a, b), (a + 1, b), (a + 1, b + 1), (a, b + 1)] for a, b in quads]
    faces = np.array([[index[c] for c in q] for q in corners if all(c in index for c in q)])
    e1 = [(index[(a, b)], index[(a + 1, b)]) for (a, b) in index if (a + 1, b) in index]
    e2 = [(index[(a, b)], index[(a, b + 1)]) for (a, b) in index if (a, b + 1) in index]
    edges = np.array(e1 + e2)
    family = np.r_[np.ones(len(e1), np.int64), np.full(len(e2), 2, np.int64)]
    cut = QuadMesh(len(ij), faces, edges, family)
    # the seam's edges are those of column 0 again in the periodic net
    keep = ij[edges[:, 0], 0] < around
    keep &= (family == 1) | (ij[edges[:, 1], 0] < around)
    mesh = QuadMesh(len(periodic), original[faces], original[edges[keep]], family[keep])
    return CylinderNet(mesh=mesh, cut=cut, original=original, ij=ij)


def cut_packing(cyl: CylinderNet, packing: Packing) -> Packing:
    """The packing of the periodic net carried onto its cut net (seam vertices duplicated)."""
    from ..odcp import Packing

    o = cyl.original
    sv = None if packing.sigma_vertex is None else packing.sigma_vertex[o]
    return Packing(r_vertex=packing.r_vertex[o], R_vertex=packing.R_vertex[o],
                   r_face=packing.r_face, R_face=packing.R_face, t=packing.t,
                   sigma_vertex=sv, sigma_face=packing.sigma_face)


@dataclass(frozen=True)
class RingPeriods:
    """What the ODCP on a periodic net leaves open around the hole.

    ``holonomy``: the rotation vector (axis × angle, rad) taking the layout's column i = 0 onto
    its copy across the seam (zero when the Gauss map closes); ``rigid``: the rms of that fit
    (≈ 0: the seam copy is a rotated copy). ``period``: the mean over the seam of
    M(copy) − M(original), the Combescure 1-form's period (meaningful when the holonomy
    vanishes); ``period_spread``: its largest deviation over the seam; ``span``: the extent of M."""

    holonomy: np.ndarray
    rigid: float
    period: np.ndarray
    period_spread: float
    span: float
    layout_closure: float


def ring_periods(cyl: CylinderNet, packing: Packing, branch: str = "plus") -> RingPeriods:
    """Lay the periodic packing out on its cut net and measure the two periods around the hole."""
    from scipy.spatial.transform import Rotation

    from ..discrete import discrete_gauss_map, scmc_mesh
    from ..layout import layout_on_sphere

    pk = cut_packing(cyl, packing)
    seam = np.nonzero(cyl.ij[:, 0] == cyl.ij[:, 0].max())[0]
    lay = layout_on_sphere(cyl.cut, pk, None, root=int(cyl.original[seam[0]]))
    P = np.asarray(lay.vertex_centres, float)
    src, dst = P[cyl.original[seam]], P[seam]
    rot, rms = Rotation.align_vectors(dst, src)
    G = discrete_gauss_map(lay.vertex_centres, pk.R_vertex)
    X, _, _ = scmc_mesh(cyl.cut, G, pk, branch)
    X = np.asarray(X, float)
    d = X[seam] - X[cyl.original[seam]]
    mean = d.mean(axis=0)
    return RingPeriods(holonomy=rot.as_rotvec(), rigid=float(rms / np.sqrt(len(seam))), period=mean,
                       period_spread=float(np.max(np.linalg.norm(d - mean, axis=1))),
                       span=float(np.linalg.norm(np.ptp(X, axis=0))), layout_closure=lay.closure)


def unduloid_ring(neck: float, around: int, along: int, centre_u: float = 0.0
                  ) -> tuple[CylinderNet, np.ndarray, np.ndarray, float, float]:
    """A closed ring of a Delaunay unduloid as a cylinder net: ``around`` cells of step
    ε = 2π/around around the axis, ``along`` along it about u = centre_u. Returns the net, the
    points and normals of its periodic vertices, ε and the Hopf constant q (t² = 1 + q ε²)."""
    from ..surfaces.unduloid import Unduloid

    surf = Unduloid(neck)
    eps = 2 * np.pi / around
    cyl = cylinder_net(around, along)
    ij = cyl.ij[cyl.ij[:, 0] < around]
    u = centre_u + (ij[:, 1] - along / 2) * eps
    v = ij[:, 0] * eps
    return cyl, surf.point(u, v), surf.normal(u, v), eps, surf.hopf


def close_ring_by_t(cyl: CylinderNet, phi: np.ndarray, r_start: np.ndarray, t0: float,
                    tol: float = 1e-13, max_iter: int = 20) -> tuple[float, list[float]]:
    """t that closes the layout of a rotationally symmetric ring around its axis (secant
    iteration on the holonomy's angle, signed along its axis), and the angles on the way: on
    a ring the angle sums and Φ do not fix how far one turn of cells goes round."""
    from ..odcp import solve_odcp

    def angle(t: float) -> float:
        res = solve_odcp(cyl.mesh, t, phi, r_start).require()
        h = ring_periods(cyl, res.packing).holonomy
        return float(np.linalg.norm(h) * np.sign(h[np.argmax(np.abs(h))]))

    ts, fs = [t0, t0 * (1 + 1e-4)], []
    fs = [angle(ts[0]), angle(ts[1])]
    while abs(fs[-1]) > tol and len(fs) < max_iter:
        t_new = ts[-1] - fs[-1] * (ts[-1] - ts[-2]) / (fs[-1] - fs[-2])
        ts.append(max(t_new, 1.0))
        fs.append(angle(ts[-1]))
    return ts[-1], fs


def through_path(surf: TriSurface, blocked: np.ndarray) -> np.ndarray:
    """The shortest edge path from the first boundary loop to the second through the interior,
    avoiding the ``blocked`` vertices (the cones and their cuts): the cut that opens an
    annulus into a disc."""
    import scipy.sparse as sp
    import scipy.sparse.csgraph as csg

    loops = surf.boundary_loops
    if len(loops) != 2:
        raise SCMCError(f"{surf.source}: a cut through an annulus needs 2 boundary loops, "
                        f"not {len(loops)}")
    e, _ = surf.edges
    length = np.linalg.norm(surf.vertices[e[:, 0]] - surf.vertices[e[:, 1]], axis=1)
    bad = np.zeros(surf.n_vertices, bool)
    bad[np.asarray(blocked, np.int64)] = True
    bd = surf.is_boundary_vertex
    ok = ~bad[e[:, 0]] & ~bad[e[:, 1]] & ~(bd[e[:, 0]] & bd[e[:, 1]])
    n = surf.n_vertices
    src = n                                        # one source joined to the first loop
    start = np.setdiff1d(loops[0], np.nonzero(bad)[0])
    rows = np.r_[e[ok, 0], np.full(len(start), src)]
    cols = np.r_[e[ok, 1], start]
    G = sp.coo_matrix((np.r_[length[ok], np.full(len(start), 1e-12)], (rows, cols)), shape=(n + 1, n + 1))
    dist, pred = csg.dijkstra(G, directed=False, indices=src, return_predecessors=True)
    end_cand = np.setdiff1d(loops[1], np.nonzero(bad)[0])
    end_cand = end_cand[np.isfinite(dist[end_cand])]
    if not len(end_cand):
        raise SCMCError(f"{surf.source}: no cut joins the two boundary loops")
    path = [int(end_cand[np.argmin(dist[end_cand])])]
    while pred[path[-1]] != src:
        path.append(int(pred[path[-1]]))
    return np.array(path[::-1], np.int64)
