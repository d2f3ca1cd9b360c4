"""The isothermic chart of a whole film from its fitted Hopf differential.

w = ∫ √Q̃ dz over the whole film (:mod:`scmc.net.holomorphic`), with a cone point of angle
(m + 2)π at every zero of order m, wherever the film puts it: synclastic and anticlastic parts
alike, since the principal line field is defined on the whole film except at the zeros.

1. each zero becomes a mesh vertex: its triangle is split at the zero (Lawson flips restore
   the Delaunay fans), or the vertex is used when the zero lies on one (a vertex exactly on a
   symmetry axis; moving a vertex onto a zero nearby would skew its fan, whose angles the
   chart multiplies); the fan around it is refined until every angle is below
   CONE_FAN × 2π/(m + 2), because the chart multiplies the angles there by (m + 2)/2;
2. z is carried along (linear on every new edge), so the fitted Q̃ is evaluated on the new
   triangles as on the old ones;
3. :func:`scmc.net.cones.cone_chart` integrates the frame field of Q̃ on the mesh cut open
   from the odd-order zeros to the boundary, rounds the zeros onto grid nodes and the
   curvature-line sides (mirror planes, sliding edges) onto grid lines (MIQ-style greedy
   rounding), and :func:`scmc.net.trace.cone_grid` traces the integer grid.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ..errors import SCMCError
from .cones import ConeChart, cone_chart
from .curvature import Curvature
from .conformal import conformal_map, insert_vertex, refine_fan
from .holomorphic import WholeHopf, continued_sqrt, whole_hopf
from .band import BAND_CELLS, Band, extend_past_wires, map_vertices
from .trisurface import TriSurface, surface_from_arrays
from .umbilics import Umbilic

ON_VERTEX = 1e-3      # a zero this close (barycentric) to a vertex is that vertex (an axis vertex)
CONE_FAN = 0.5        # fan angles at a cone below this × 2π/(m + 2): the discrete conformal map's
                      # angles differ from the surface's on a coarse fan, and the chart multiplies them
ON_MIRROR = 1e-4      # of the span: a band vertex this close to a sliding side's plane is on it
CONE_DISC = 1.0       # cells: the disc around a cone translated as a whole when it is rounded


@dataclass
class WholeFilmChart:
    """The chart of the whole film and the fit it comes from."""

    chart: ConeChart
    hopf: WholeHopf
    z: np.ndarray                     # (V,) centred conformal parameter of the input surface
    umbilics: list[Umbilic]
    step: float
    info: dict = field(default_factory=dict)
    band: Band | None = None          # the film extended past its fixed wires (the chart's surface)


def locate_z(surf: TriSurface, z: np.ndarray, zk: complex) -> tuple[int, np.ndarray]:
    """The triangle of the z-image containing zk and its barycentric coordinates."""
    from matplotlib.tri import Triangulation

    tri = Triangulation(z.real, z.imag, surf.faces)
    f = int(tri.get_trifinder()(zk.real, zk.imag))
    if f < 0:
        raise SCMCError(f"{surf.source}: a zero of the Hopf differential lies outside the film")
    t = z[surf.faces[f]]
    T = np.array([[(t[1] - t[0]).real, (t[2] - t[0]).real], [(t[1] - t[0]).imag, (t[2] - t[0]).imag]])
    lam = np.linalg.solve(T, [(zk - t[0]).real, (zk - t[0]).imag])
    return f, np.r_[1 - lam.sum(), lam]


def _new_vertex_z(X: np.ndarray, F: np.ndarray, z: np.ndarray, first: int) -> np.ndarray:
    """z of the vertices refine_fan added (each on the segment between two older vertices,
    among its neighbours), linear along that segment."""
    z = np.r_[z, np.zeros(len(X) - len(z), complex)]
    for p in range(first, len(X)):
        nb = np.unique(F[(F == p).any(axis=1)])
        nb = nb[nb < p]
        best, val = np.inf, 0j
        for i, a in enumerate(nb):
            for b in nb[i + 1:]:
                ab = np.linalg.norm(X[b] - X[a])
                gap = np.linalg.norm(X[p] - X[a]) + np.linalg.norm(X[p] - X[b]) - ab
                if gap < best:
                    s = np.linalg.norm(X[p] - X[a]) / ab
                    best, val = gap, z[a] + s * (z[b] - z[a])
        z[p] = val
    return z


def insert_zeros(surf: TriSurface, z: np.ndarray, hopf: WholeHopf
                 ) -> tuple[TriSurface, np.ndarray, list[int], list[Umbilic]]:
    """The surface with every zero as a vertex (fans refined), z on it, the cone vertices and
    the zeros as :class:`Umbilic` records on the input surface."""
    X, F, zz = surf.vertices.copy(), surf.faces.copy(), z.astype(complex).copy()
    cones: list[np.ndarray] = []
    umbilics = []
    for zero in hopf.zeros:
        f, bary = locate_z(surf, z, zero.z)
        p = bary @ surf.vertices[surf.faces[f]]
        umbilics.append(Umbilic(order=zero.order, position=p, face=f, index_vertices=(),
                                vertex=int(surf.faces[f][np.argmax(bary)])))
        fc, bc = locate_z(TriSurface(X, F, source=surf.source), zz, zero.z)
        if bc.max() > 1 - ON_VERTEX:               # on a vertex: use it
            v = int(F[fc][np.argmax(bc)])
            zz[v] = zero.z
        else:
            X, F, v = insert_vertex(X, F, fc, bc @ X[F[fc]])
            zz = np.r_[zz, zero.z]
        n0 = len(X)
        X, F = refine_fan(X, F, v, CONE_FAN * 2 * np.pi / (zero.order + 2))
        zz = _new_vertex_z(X, F, zz, n0)
        cones.append(X[v].copy())
    out = surface_from_arrays(X, F, units=surf.units, source=surf.source)
    # surface_from_arrays renumbers the vertices: carry z and the cones over by position
    _, j = cKDTree(X).query(out.vertices)
    cone_ids = [int(cKDTree(out.vertices).query(c)[1]) for c in cones]
    return out, zz[j], cone_ids, umbilics


def whole_film_chart(surf: TriSurface, curv: Curvature, H: float, step_fn,
                     past_wires: bool = False, band_cells: float = BAND_CELLS) -> WholeFilmChart:
    """The rounded chart of the whole film: fit, zeros, cones, integration and rounding;
    with ``past_wires`` on the film and a band ``band_cells`` cells wide beyond its fixed
    wires (:mod:`scmc.net.band`)."""
    if len(surf.boundary_loops) != 1:
        raise SCMCError(f"{surf.source}: the film has {len(surf.boundary_loops)} boundary "
                        "loops; the whole-film chart needs a disc (cut a hole open along a mirror)")
    z0 = conformal_map(surf)
    hopf, z, area_w = whole_hopf(surf, curv, z0, H, step_fn)
    step = hopf.info["step"]
    full, zf, cone_ids, umbilics = insert_zeros(surf, z, hopf)
    band, sides = None, None
    if past_wires:
        band = _band(surf, curv, full, zf, hopf, H, step, band_cells)
        sides = _side_vertices(band, full.n_vertices, surf.span)
        full, zf = band.surf, band.z

    def fitted(s: TriSurface, c: Curvature) -> np.ndarray:
        return hopf.field(s, zf)

    chart = cone_chart_on(full, cone_ids, [zr.order for zr in hopf.zeros], H, lambda a: step, fitted,
                          side_vertices=sides)
    exact_cone_fans(chart, hopf, zf, H, step)
    return WholeFilmChart(chart=chart, hopf=hopf, z=z, umbilics=umbilics, step=step,
                          info={"chart_area": area_w, **hopf.info}, band=band)


def _side_vertices(band: Band, n_film: int, span: float) -> np.ndarray:
    """(V,) bool: the vertices of the film and the band's vertices on a sliding side's plane
    (the band continues a mirror side past its corner), the only ones a curvature-line side
    of the chart may run through."""
    V = band.surf.vertices
    out = np.arange(len(V)) < n_film
    for a, o in band.mirrors:
        out |= np.abs(V @ a - o) <= ON_MIRROR * span
    return out


def _band(surf: TriSurface, curv: Curvature, full: TriSurface, zf: np.ndarray, hopf: WholeHopf,
          H: float, step: float, band_cells: float) -> Band:
    """The film with the zeros inserted (``full``, its z ``zf``) extended past its fixed
    wires; the cell's length at each vertex from the fitted field, ε / √(H |q|)."""
    near = map_vertices(surf.vertices, full.vertices)
    q = np.abs(hopf.field(full, zf))
    qv = np.bincount(full.faces.ravel(), np.repeat(q * full.face_areas, 3), minlength=full.n_vertices)
    qv /= np.bincount(full.faces.ravel(), np.repeat(full.face_areas, 3), minlength=full.n_vertices)
    cell = step / np.sqrt(H * np.maximum(qv, 1e-6 * H))
    return extend_past_wires(full, zf, curv.normals[near], curv.shape[near], cell, band_cells)


def cone_chart_on(surf: TriSurface, cone_ids: list[int], orders: list[int], H: float, step_fn,
                  field_fn, side_vertices: np.ndarray | None = None) -> ConeChart:
    """:func:`cone_chart` on a surface whose cones are already vertices."""
    umb = [Umbilic(order=m, position=surf.vertices[c], vertex=c, face=int(np.nonzero(
        (surf.faces == c).any(axis=1))[0][0]), index_vertices=()) for c, m in zip(cone_ids, orders)]
    return cone_chart(surf, umb, H, step_fn, field=field_fn, inserted=cone_ids, cone_disc=CONE_DISC,
                      side_vertices=side_vertices)


def cone_factor(hopf: WholeHopf, k: int):
    """R(ζ) with Q̃(ζ) = (ζ − z_k)^m R(ζ) for the k-th zero: the fitted Q deflated by its merged
    roots (:meth:`~scmc.net.laurent.LaurentFit.deflated`) times the other zeros' factors."""
    zero = hopf.zeros[k]
    deflated = hopf.fit.deflated(zero.roots)

    def R(zz):
        zz = np.asarray(zz, complex)
        out = deflated(zz)
        for other in hopf.zeros:
            if other is not zero:
                for r in other.roots:
                    out = out * (zz - other.z) / (zz - r)
        return out
    return R


def cone_integral(hopf: WholeHopf, k: int, z: np.ndarray, H: float) -> np.ndarray:
    """√H ∫_{z_k}^{z} √Q̃ dζ along the segments, = √H d^{(m+2)/2} ∫_0^1 t^{m/2} √R(z_k + t d) dt
    (d = z − z_k; Gauss–Legendre, with t = s² for odd m), √R continued along each segment from
    one value at the zero: single-valued for even m, and up to the sheet (a sign) for odd m."""
    zero = hopf.zeros[k]
    m = zero.order
    R = cone_factor(hopf, k)
    x, wt = np.polynomial.legendre.leggauss(32)
    t = 0.5 * (x + 1)
    wt = 0.5 * wt
    if m % 2:
        wt, t = 2 * t * wt, t ** 2
    d = np.asarray(z, complex) - zero.z
    # √R continued along each segment from its value at z_k
    root = continued_sqrt(R(zero.z + t[None, :] * d[:, None]), np.sqrt(R(np.array([zero.z])))[0])
    J = np.sum(wt * t ** (m / 2) * root, axis=1)
    return np.sqrt(H) * d ** ((m + 2) / 2) * J


def exact_cone_fans(chart: ConeChart, hopf: WholeHopf, z: np.ndarray, H: float, step: float) -> None:
    """Replace the least-squares chart near each cone by the exact integral of √Q̃ (in place).

    Where the field vanishes its per-face directions turn fast and the least-squares
    integral of them can fold the fan of the cone; w − w_cone = ±β √H ∫√Q̃ exactly, β ∈ {1, i}
    (the chart's choice of axes) per cone and the sign (the branch) per vertex, each the one
    nearest to the least-squares values. Inside half the rounding disc the exact values are
    used, blended linearly into the least-squares chart out to the disc's edge, which the
    rounding translated rigidly, so the cone stays on its grid node."""
    from .isothermic import signed_areas

    w = chart.w
    dup = np.nonzero(chart.original != np.arange(len(w)))[0]
    cut_vertices = np.r_[dup, chart.original[dup]]       # both banks of every cut
    for k, (c, zero) in enumerate(zip(chart.cone_vertices, hopf.zeros)):
        rel = w - w[c]
        dist = np.linalg.norm(rel, axis=1)
        radius = min([CONE_DISC * step] + [np.linalg.norm(w[o] - w[c]) / 3
                                           for o in chart.cone_vertices if o != c])
        near = np.nonzero(dist < radius)[0]
        exact = cone_integral(hopf, k, z[chart.original[near]], H)
        lsq = rel[near] @ np.array([1, 1j])
        outer = dist[near] > 0.5 * radius
        best = _aligned(exact, lsq, outer, zero.order % 2 == 1, chart.faces, near,
                        np.sqrt(z[chart.original[near]] - zero.z))
        phi = np.clip(2.0 - 2.0 * dist[near] / radius, 0.0, 1.0)
        blend = phi * best + (1 - phi) * lsq
        # the banks of the cuts keep their transitions exactly: only vertices off every cut
        # and this cone's own left bank take the exact values; its right bank follows
        own = next((p for p in chart.info["paths"] if p[0] == c), [])
        keep = ~np.isin(near, cut_vertices) | np.isin(near, own[1:])
        w[near[keep]] = w[c] + np.column_stack([blend.real, blend.imag])[keep]
        if len(own) > 1:
            sigma = chart.info["transitions"][chart.info["paths"].index(own)]
            bank = np.nonzero(np.isin(chart.original, own[1:]) & (np.arange(len(w)) != chart.original))[0]
            w[bank] = sigma * w[chart.original[bank]] + (1 - sigma) * w[c]
    chart.info["flipped_faces"] = int(np.sum(signed_areas(w, chart.faces) <= 0))


def _aligned(exact: np.ndarray, lsq: np.ndarray, outer: np.ndarray, odd: bool, faces: np.ndarray,
             near: np.ndarray, root: np.ndarray) -> np.ndarray:
    """α · σ · exact nearest to the least-squares values. For odd orders the sheet σ = ±1 is
    that of σ √(z − z_k) (``root``, principal) continued over the cut mesh's edges (the cut
    separates the sheets, the cone is skipped): √ halves the angle a fan triangle spans, so
    neighbours' roots are always less than a right angle apart and the nearer sign is the
    continuous one. Then α ∈ {±1, ±i} (the chart's axes and the branch's sign) is the one
    nearest to the least-squares values on the ``outer`` vertices, where those are reliable."""
    from collections import deque

    val = exact.copy()
    if odd:
        local = {int(v): i for i, v in enumerate(near)}
        nbrs: dict[int, set[int]] = {i: set() for i in range(len(near))}
        for tri in faces.tolist():
            ids = [local.get(v) for v in tri]
            for a in range(3):
                x, y = ids[a], ids[(a + 1) % 3]
                if x is not None and y is not None:
                    nbrs[x].add(y)
                    nbrs[y].add(x)
        cone = np.abs(root) == 0              # the cone's own value carries no sheet
        sign = np.zeros(len(near))
        for seed in np.argsort(-np.abs(exact)):  # every piece of the disc, farthest first
            if sign[seed] or cone[seed]:
                continue
            sign[seed] = 1
            queue = deque([int(seed)])
            while queue:
                x = queue.popleft()
                for y in nbrs[x]:
                    if not sign[y] and not cone[y]:
                        sign[y] = 1 if abs(root[y] - sign[x] * root[x]) <= abs(root[y] + sign[x] * root[x]) else -1
                        queue.append(y)
        val = np.where(sign == 0, 1, sign) * exact
    turns = (1, -1, 1j, -1j)
    return turns[int(np.argmin([np.sum(np.abs(b * val - lsq)[outer]) for b in turns]))] * val
