"""The isothermic chart of a whole film from its fitted Hopf differential.

w = ∫ √Q̃ dz over the whole film (:mod:`scmc.net.holomorphic`), with a cone point of angle
(m + 2)π at every zero of order m, wherever the film puts it: synclastic and anticlastic parts
alike, since the principal line field is defined on the whole film except at the zeros.

1. each zero becomes a mesh vertex: its triangle is split at the zero (Lawson flips restore
   the Delaunay fans), or the nearest vertex is used when the zero is next to one (a vertex
   exactly on a symmetry axis); the fan around it is refined until every angle is below
   FAN_ANGLE × 2π/(m + 2), because the chart multiplies the angles there by (m + 2)/2;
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
from .cones import SNAP_BARY, ConeChart, cone_chart
from .curvature import Curvature
from .hopf import FAN_ANGLE, conformal_map, insert_vertex, refine_fan
from .holomorphic import WholeHopf, whole_hopf
from .surface import TriSurface, surface_from_arrays
from .umbilics import Umbilic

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
        if bc.max() > 1 - SNAP_BARY:               # next to a vertex: use it
            v = int(F[fc][np.argmax(bc)])
            zz[v] = zero.z
        else:
            X, F, v = insert_vertex(X, F, fc, bc @ X[F[fc]])
            zz = np.r_[zz, zero.z]
        n0 = len(X)
        X, F = refine_fan(X, F, v, FAN_ANGLE * 2 * np.pi / (zero.order + 2))
        zz = _new_vertex_z(X, F, zz, n0)
        cones.append(X[v].copy())
    out = surface_from_arrays(X, F, units=surf.units, source=surf.source)
    # surface_from_arrays renumbers the vertices: carry z and the cones over by position
    _, j = cKDTree(X).query(out.vertices)
    cone_ids = [int(cKDTree(out.vertices).query(c)[1]) for c in cones]
    return out, zz[j], cone_ids, umbilics


def whole_film_chart(surf: TriSurface, curv: Curvature, H: float, step_fn) -> WholeFilmChart:
    """The rounded chart of the whole film: fit, zeros, cones, integration and rounding."""
    if len(surf.boundary_loops) != 1:
        raise SCMCError(f"{surf.source}: the film has {len(surf.boundary_loops)} boundary "
                        "loops; the whole-film chart needs a disc (cut a hole open along a mirror)")
    z0 = conformal_map(surf)
    hopf, z, area_w = whole_hopf(surf, curv, z0, H, step_fn)
    step = float(step_fn(area_w))
    full, zf, cone_ids, umbilics = insert_zeros(surf, z, hopf)

    def fitted(s: TriSurface, c: Curvature) -> np.ndarray:
        return hopf.field(s, zf)

    chart = cone_chart_on(full, cone_ids, [zr.order for zr in hopf.zeros], H, lambda a: step, fitted)
    return WholeFilmChart(chart=chart, hopf=hopf, z=z, umbilics=umbilics, step=step,
                          info={"chart_area": area_w, **hopf.info})


def cone_chart_on(surf: TriSurface, cone_ids: list[int], orders: list[int], H: float, step_fn,
                  field_fn) -> ConeChart:
    """:func:`cone_chart` on a surface whose cones are already vertices."""
    umb = [Umbilic(order=m, position=surf.vertices[c], vertex=c, face=int(np.nonzero(
        (surf.faces == c).any(axis=1))[0][0]), index_vertices=()) for c, m in zip(cone_ids, orders)]
    return cone_chart(surf, umb, H, step_fn, field=field_fn, inserted=cone_ids, cone_disc=CONE_DISC)
