"""Isothermic curvature-line coordinates w = u + iv of a triangulated CMC (Sec. 3, Step 1).

On a CMC the Hopf differential Q dz² is holomorphic, so w = ∫√Q dz is a conformal
curvature-line chart, unique up to scale and translation, and the principal coframe scaled by
s = sqrt(|κ1 − κ2|/2) is closed: ∇u = s e1, ∇v = s e2 (e1 the κ1 direction, e2 = n × e1).
With this normalisation the Hopf constant is 1, |dw|² = (|κ1 − κ2|/2)·g, and a grid of step ε
needs the ODCP constant t² = 1 + ε² (``docs/method.md``). There is nothing to choose but ε.

The integration is QuadCover/MIQ-style (Kälberer, Nieser, Polthier 2007; Bommes, Zimmer,
Kobbelt 2009) with a prescribed, non-uniform scale: comb the line field e1 into a vector field
on the faces, solve the area-weighted least squares min Σ_f A_f |∇u − s e1|² + |∇v − s e2|²
(one sparse symmetric solve for both), detect the boundary sides that are curvature lines
(straight, axis-parallel in w), make each of them one unknown so it *is* a grid line, and round
their offsets to whole multiples of ε one at a time, re-solving after each (greedy rounding).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import SCMCError
from .curvature import Curvature, face_adjacency_transport
from .trisurface import TriSurface

SIDE_ANGLE = np.deg2rad(15.0)   # a boundary edge within this of an axis may belong to a side
MIN_SIDE_EDGES = 3              # shorter runs are corners, not sides
SIDE_MIN_FRACTION = 0.35        # a side spans at least this part of its boundary loop's extent
SIDE_STRAIGHTNESS = 0.1         # and its coordinate varies by at most this × its length (an arc
                                # of a circle within ±15° of an axis spans at most 26 % of the
                                # circle's extent; a curvature line spans a whole side, straight
                                # to the integration error: 1e-5 on fine meshes, 0.06 on coarse)


@dataclass
class Side:
    """A boundary run that is a curvature line: ``axis`` 0 (u constant) or 1 (v constant)."""

    axis: int
    vertices: np.ndarray
    value: float = float("nan")
    grid_index: int | None = None      # value = origin + grid_index·ε once rounded


@dataclass
class IsothermicChart:
    """w per vertex (at H = 1, Hopf constant 1) and the diagnostics of the integration."""

    w: np.ndarray                      # (V, 2)
    frame: np.ndarray                  # (F, 2, 3) combed (e1, e2)
    scale: np.ndarray                  # (F,) s_f
    sides: list[Side]
    step: float | None = None
    origin: np.ndarray = field(default_factory=lambda: np.zeros(2))
    residual_rms: float = 0.0          # rms |∇w − s(e1, e2)| / rms s, the closedness defect
    flipped_faces: int = 0             # faces whose image is reversed (0 for a valid chart)
    info: dict = field(default_factory=dict)


def principal_directions(curv: Curvature) -> np.ndarray:
    """(F, 3) unit κ1 directions, arg(q)/2 in each face frame (a line field: sign arbitrary)."""
    theta = 0.5 * np.angle(curv.hopf)
    return np.cos(theta)[:, None] * curv.face_frame[:, 0] + np.sin(theta)[:, None] * curv.face_frame[:, 1]


def comb(e1: np.ndarray, adjacency: sp.csr_matrix) -> np.ndarray:
    """e1 with signs chosen along breadth-first trees of the face ``adjacency`` (CSR) so that
    neighbours in the trees agree."""
    F = len(e1)
    sign = np.zeros(F, np.int8)
    indptr, nbr = adjacency.indptr, adjacency.indices
    for root in range(F):
        if sign[root]:
            continue
        sign[root] = 1
        queue = deque([root])
        while queue:
            f = queue.popleft()
            ef = sign[f] * e1[f]
            for g in nbr[indptr[f]:indptr[f + 1]]:
                if not sign[g]:
                    sign[g] = 1 if float(ef @ e1[g]) >= 0 else -1
                    queue.append(g)
    return e1 * sign[:, None]


def face_graph(pairs: np.ndarray, n_faces: int) -> sp.csr_matrix:
    """Symmetric CSR adjacency of faces from (f, g) pairs."""
    A = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n_faces, n_faces))
    return (A + A.T).tocsr()


def combed_frame(surf: TriSurface, curv: Curvature) -> tuple[np.ndarray, np.ndarray, int]:
    """(F, 2, 3) principal frames (e1, e2 = n × e1) with e1 signs agreeing across every inner
    edge of a breadth-first dual tree; and the scale s_f; and the number of inner edges where
    the combing disagrees (0 unless an odd-order umbilic lies inside)."""
    q = curv.hopf
    pairs, _ = face_adjacency_transport(surf, curv.face_frame)
    e1 = comb(principal_directions(curv), face_graph(pairs, surf.n_faces))
    d = np.einsum("ij,ij->i", e1[pairs[:, 0]], e1[pairs[:, 1]])
    bad = int(np.sum(d < 0))
    e2 = np.cross(surf.face_normals, e1)
    s = np.sqrt(np.abs(q))
    return np.stack([e1, e2], axis=1), s, bad


def boundary_sides(surf: TriSurface, w: np.ndarray, skip=None) -> list[Side]:
    """Runs of boundary edges whose image in w is axis-parallel (curvature lines); edges
    (a, b) with ``skip(a, b)`` true (the two banks of a cut) belong to no side."""
    sides: list[Side] = []
    for loop in surf.boundary_loops:
        d = w[np.roll(loop, -1)] - w[loop]
        ang = np.arctan2(d[:, 1], d[:, 0])
        axis = np.full(len(loop), -1)
        axis[np.abs(np.sin(ang)) < np.sin(SIDE_ANGLE)] = 1          # v constant
        axis[np.abs(np.cos(ang)) < np.sin(SIDE_ANGLE)] = 0          # u constant
        if skip is not None:
            nxt = np.roll(loop, -1)
            axis[[skip(int(a), int(b)) for a, b in zip(loop, nxt)]] = -1
        if np.all(axis == axis[0]):
            if axis[0] >= 0 and _straight(w[loop], int(axis[0]), np.inf):
                sides.append(Side(int(axis[0]), loop.copy()))
            continue
        start = int(np.argmax(axis != np.roll(axis, 1)))            # first edge of a run
        a = np.roll(axis, -start)
        lp = np.roll(loop, -start)
        i = 0
        while i < len(a):
            j = i
            while j + 1 < len(a) and a[j + 1] == a[i]:
                j += 1
            if a[i] >= 0 and j - i + 1 >= MIN_SIDE_EDGES:
                verts = np.r_[lp[i:j + 1], lp[(j + 1) % len(lp)]]
                if _straight(w[verts], int(a[i]), float(np.ptp(w[loop, 1 - a[i]]))):
                    sides.append(Side(int(a[i]), verts))
            i = j + 1
    return sides


def signed_areas(w: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F,) oriented areas of the triangles in the chart w (V, 2): > 0 where it keeps the
    surface's orientation."""
    t = w[faces]
    return 0.5 * ((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
                  - (t[:, 1, 1] - t[:, 0, 1]) * (t[:, 2, 0] - t[:, 0, 0]))


def _straight(wv: np.ndarray, axis: int, extent: float) -> bool:
    """Is the run of chart points a side along ``axis``: long and straight?"""
    length = float(np.ptp(wv[:, 1 - axis]))
    return bool(length >= SIDE_MIN_FRACTION * extent
                and np.ptp(wv[:, axis]) <= SIDE_STRAIGHTNESS * max(length, 1e-300))


class _System:
    """The least-squares Poisson system of one coordinate with merged (side) unknowns."""

    def __init__(self, surf: TriSurface, G: sp.csr_matrix, area: np.ndarray) -> None:
        self.V = surf.n_vertices
        W = sp.diags(np.repeat(area, 3))
        self.K = (G.T @ W @ G).tocsr()
        self.GtW = (G.T @ W).tocsr()

    def solve(self, target: np.ndarray, sides: list[Side], pin: int) -> np.ndarray:
        """Minimise Σ A |∇x − target|² with each side's vertices sharing one value (fixed when
        the side is rounded) and, if no side is fixed, x[pin] = 0 (the translation)."""
        V = self.V
        owner = np.arange(V)
        fixed_val: dict[int, float] = {}
        for k, sd in enumerate(sides):
            owner[sd.vertices] = V + k
            if sd.grid_index is not None:
                fixed_val[V + k] = sd.value
        if not fixed_val:
            fixed_val[int(owner[pin])] = 0.0
        labels, dof = np.unique(owner, return_inverse=True)
        n = len(labels)
        P = sp.csr_matrix((np.ones(V), (np.arange(V), dof)), shape=(V, n))
        rhs = P.T @ (self.GtW @ target)
        Kr = (P.T @ self.K @ P).tocsr()
        fixed = np.array([int(np.searchsorted(labels, lab)) for lab in fixed_val])
        xf = np.array(list(fixed_val.values()))
        free = np.setdiff1d(np.arange(n), fixed)
        x = np.zeros(n)
        x[fixed] = xf
        A = Kr[free][:, free].tocsc()
        b = rhs[free] - Kr[free][:, fixed] @ xf
        x[free] = spla.splu(A).solve(b)
        return P @ x


def isothermic_chart(surf: TriSurface, curv: Curvature, H: float) -> IsothermicChart:
    """Integrate the scaled principal coframe on a surface with no interior umbilic of odd
    order (a disk or an annulus cut nowhere: the combed field must be consistent).

    ``H`` is the surface's mean curvature; w is returned for the surface scaled to H = 1."""
    frame, s_input, bad = combed_frame(surf, curv)
    if bad:
        raise SCMCError(f"{surf.source}: the principal line field cannot be combed "
                        f"({bad} inner edges disagree): an umbilic of odd order lies inside; "
                        "nets with singular nodes are not supported yet")
    # Scaled by H (to H = 1) lengths grow by H and |κ1 − κ2| shrinks by H, so the gradient
    # of the normalised w in the input's own lengths is sqrt(H)·s_input·e.
    target = np.sqrt(H) * s_input
    G = surf.gradient_operator()
    sys = _System(surf, G, surf.face_areas)
    tu = (target[:, None] * frame[:, 0]).ravel()
    tv = (target[:, None] * frame[:, 1]).ravel()
    pin = int(np.argmin(np.linalg.norm(surf.vertices - surf.vertices.mean(0), axis=1)))
    w = np.stack([sys.solve(tu, [], pin), sys.solve(tv, [], pin)], axis=1)
    sides = boundary_sides(surf, w)
    if sides:
        w = np.stack([sys.solve(tu, [sd for sd in sides if sd.axis == 0], pin),
                      sys.solve(tv, [sd for sd in sides if sd.axis == 1], pin)], axis=1)
        for sd in sides:
            sd.value = float(np.mean(w[sd.vertices, sd.axis]))
    chart = IsothermicChart(w=w, frame=frame, scale=target / np.sqrt(H), sides=sides,
                            info={"system": sys, "targets": (tu, tv), "pin": pin, "G": G,
                                  "target": target})
    _diagnostics(surf, chart)
    return chart


def _diagnostics(surf: TriSurface, chart: IsothermicChart) -> None:
    """Closedness defect of the fitted coframe and the number of reversed triangles."""
    F, G, target = surf.n_faces, chart.info["G"], chart.info["target"]
    gu = (G @ chart.w[:, 0]).reshape(F, 3) - target[:, None] * chart.frame[:, 0]
    gv = (G @ chart.w[:, 1]).reshape(F, 3) - target[:, None] * chart.frame[:, 1]
    A = surf.face_areas
    res = np.sum(A * (np.sum(gu ** 2, 1) + np.sum(gv ** 2, 1))) / np.sum(A * 2 * target ** 2)
    chart.residual_rms = float(np.sqrt(res))
    chart.flipped_faces = int(np.sum(signed_areas(chart.w, surf.faces) <= 0))


def round_sides(surf: TriSurface, chart: IsothermicChart, step: float) -> IsothermicChart:
    """Put every curvature-line side on the grid of step ε: the lowest side of each axis fixes
    the grid origin, the others are rounded to whole steps greedily (the smallest rounding
    first) and the chart re-solved after each, so the sides are grid lines exactly."""
    sys, pin = chart.info["system"], chart.info["pin"]
    origin = np.array([np.min(chart.w[:, 0]), np.min(chart.w[:, 1])])
    sides = [Side(sd.axis, sd.vertices, sd.value) for sd in chart.sides]
    coords = [chart.w[:, 0].copy(), chart.w[:, 1].copy()]
    for axis, target in enumerate(chart.info["targets"]):
        mine = [sd for sd in sides if sd.axis == axis]
        if not mine:
            continue
        first = min(mine, key=lambda sd: sd.value)
        origin[axis] = first.value
        first.grid_index = 0
        todo = [sd for sd in mine if sd is not first]
        while todo:
            k = np.array([(sd.value - origin[axis]) / step for sd in todo])
            i = int(np.argmin(np.abs(k - np.round(k))))
            sd = todo.pop(i)
            sd.grid_index = int(round(k[i]))
            sd.value = origin[axis] + sd.grid_index * step
            x = sys.solve(target, mine, pin)
            for other in todo:
                other.value = float(np.mean(x[other.vertices]))
            coords[axis] = x
    out = IsothermicChart(w=np.stack(coords, axis=1), frame=chart.frame, scale=chart.scale,
                          sides=sides, step=float(step), origin=origin, info=chart.info)
    _diagnostics(surf, out)
    return out
