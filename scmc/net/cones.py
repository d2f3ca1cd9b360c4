"""Isothermic charts with umbilics as cone points, and the net traced through them.

At an umbilic of order m the flat metric |κ1 − κ2|·g has a cone of angle (m + 2)π; its
holonomy is a rotation by mπ, so the principal directions come back as ±e1 and the chart's
transitions are w ↦ ±w + c, never a quarter turn (films-and-nets §3.4, F3). Here:

1. each umbilic becomes a mesh vertex (its triangle is split at the located position, or the
   nearest vertex is used when the position is next to one);
2. umbilics of odd order are joined to the boundary by shortest edge paths, and the mesh is
   cut open along them (duplicated vertices on the right side); the combed e1 flips across;
   an annulus is also cut from one boundary loop to the other (its transition is a period);
3. w is the constrained least-squares integral of the scaled frame (a KKT system): across every
   cut w_right = σ w_left + c with one unknown c per cut, curvature-line sides constant; then
   the umbilics are rounded to grid nodes and the sides to grid lines, greedily (MIQ-style);
4. the net is traced in the developing map: from every grid node the walk along ±ε in u and
   v crosses triangles (and cuts, with their transition) to the next node; a 4-cycle u, v, −u,
   −v is a cell. Around an order-m umbilic the walk finds 4 + 2m directions: the singular node.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csg
import scipy.sparse.linalg as spla
from scipy.spatial import cKDTree

from ..errors import SCMCError
from .curvature import Curvature, curvature, smooth_hopf
from .isothermic import boundary_sides, comb, face_graph, principal_directions, signed_areas
from .rounding import grid_separations
from .trisurface import TriSurface
from .umbilics import Umbilic

SNAP_BARY = 0.08            # a position this close (barycentric) to a vertex uses the vertex
HOPF_SMOOTHING = 0.1        # data weight of smooth_hopf: about three rings of smoothing


@dataclass
class ConeChart:
    """A chart on the mesh cut open at the odd-order umbilics."""

    surf: TriSurface                 # the mesh with the umbilics as vertices
    curv: Curvature
    faces: np.ndarray                # (F, 3) faces of the cut mesh (duplicated vertex ids)
    original: np.ndarray             # (Vc,) original vertex of each cut-mesh vertex
    w: np.ndarray                    # (Vc, 2)
    cone_vertices: list[int]
    orders: list[int]
    step: float | None = None
    origin: np.ndarray = field(default_factory=lambda: np.zeros(2))
    info: dict = field(default_factory=dict)


def insert_umbilics(surf: TriSurface, umbilics: list[Umbilic]) -> tuple[TriSurface, list[int]]:
    """The surface with each umbilic as a vertex (a 1→3 split of its triangle)."""
    from .trisurface import surface_from_arrays

    X, F = surf.vertices.copy(), surf.faces.copy()
    cones = []
    extra_X, extra_F, drop = [], [], []
    for um in umbilics:
        f = um.face
        tri = X[F[f]]
        T = np.stack([tri[1] - tri[0], tri[2] - tri[0]], axis=1)
        lam, *_ = np.linalg.lstsq(T, um.position - tri[0], rcond=None)
        bary = np.r_[1 - lam.sum(), lam]
        if bary.min() < SNAP_BARY or f in drop:
            cones.append(int(F[f, np.argmax(bary)]) if f not in drop else um.vertex)
            continue
        v = len(X) + len(extra_X)
        extra_X.append(um.position)
        a, b, c = F[f]
        extra_F += [[a, b, v], [b, c, v], [c, a, v]]
        drop.append(f)
        cones.append(v)
    if extra_X:
        keep = np.setdiff1d(np.arange(len(F)), drop)
        X = np.concatenate([X, np.array(extra_X)])
        F = np.concatenate([F[keep], np.array(extra_F)])
        out = surface_from_arrays(X, F, units=surf.units, source=surf.source)
        # surface_from_arrays sorts vertices: find the cones again
        tree = cKDTree(out.vertices)
        all_pos = np.concatenate([surf.vertices, np.array(extra_X)])
        cones = [int(tree.query(all_pos[c])[1]) for c in cones]
        return out, cones
    return surf, cones


def _cut_paths(surf: TriSurface, cones: list[int], odd: list[bool]) -> list[np.ndarray]:
    """Shortest edge paths from each odd cone to the boundary, disjoint, through the interior."""
    e, _ = surf.edges
    X = surf.vertices
    length = np.linalg.norm(X[e[:, 0]] - X[e[:, 1]], axis=1)
    blocked = np.zeros(surf.n_vertices, bool)
    blocked[cones] = True
    paths = []
    for c, is_odd in zip(cones, odd):
        if not is_odd:
            continue
        ok = ~blocked[e[:, 0]] | (e[:, 0] == c)
        ok &= ~blocked[e[:, 1]] | (e[:, 1] == c)
        # no travelling along the boundary: only the last vertex may be a boundary vertex
        bd = surf.is_boundary_vertex
        ok &= ~(bd[e[:, 0]] & bd[e[:, 1]])
        G = sp.coo_matrix((length[ok], (e[ok, 0], e[ok, 1])), shape=(surf.n_vertices,) * 2)
        dist, pred = csg.dijkstra(G, directed=False, indices=c, return_predecessors=True)
        cand = np.nonzero(bd & np.isfinite(dist))[0]
        if len(cand) == 0:
            raise SCMCError(f"{surf.source}: no cut from the umbilic at vertex {c} to the boundary")
        end = int(cand[np.argmin(dist[cand])])
        path = [end]
        while path[-1] != c:
            path.append(int(pred[path[-1]]))
        path = np.array(path[::-1], np.int64)
        blocked[path] = True
        paths.append(path)
    return paths


def cut_open(surf: TriSurface, paths: list[np.ndarray], n_through: int = 0
             ) -> tuple[np.ndarray, np.ndarray, list[list[tuple[int, int]]]]:
    """(faces of the cut mesh, original vertex per cut vertex, per path its (vertex,
    duplicate) pairs). Faces on the right of a path (holding its half-edges backwards) get
    duplicates of the path's vertices after the cone; the last ``n_through`` paths run from
    one boundary loop to another (the cut that opens an annulus into a disc) and are
    duplicated along their whole length, their first vertex included."""
    F = surf.faces.copy()
    V = surf.n_vertices
    original = list(range(V))
    he_face: dict[tuple[int, int], int] = {}
    for f, (a, b, c) in enumerate(surf.faces.tolist()):
        he_face[(a, b)] = f
        he_face[(b, c)] = f
        he_face[(c, a)] = f
    pairs_per_path = []
    for n, path in enumerate(paths):
        pv = path.tolist()
        split = pv if n >= len(paths) - n_through else pv[1:]
        on_path = set(split)
        dup = {v: len(original) + k for k, v in enumerate(split)}
        original += split
        pairs_per_path.append(list(dup.items()))
        path_edges = {tuple(sorted(p)) for p in zip(pv[:-1], pv[1:])}
        seeds = [he_face[(b, a)] for a, b in zip(pv[:-1], pv[1:]) if (b, a) in he_face]
        right: set[int] = set(seeds)
        queue = deque(seeds)
        while queue:                  # rotate around the path's vertices, never across it
            f = queue.popleft()
            tri = surf.faces[f].tolist()
            for k in range(3):
                a, b = tri[k], tri[(k + 1) % 3]
                if tuple(sorted((a, b))) in path_edges or (a not in on_path and b not in on_path):
                    continue
                g = he_face.get((b, a))
                if g is not None and g not in right:
                    right.add(g)
                    queue.append(g)
        for f in right:
            F[f] = [dup.get(v, v) for v in F[f].tolist()]
    return F, np.array(original, np.int64), pairs_per_path


def _constrained_lsq(K: sp.csr_matrix, b: np.ndarray, rows: list[dict[int, float]],
                     rhs: list[float], n_extra: int) -> np.ndarray:
    """min ½ xᵀKx − bᵀx over x (K padded with ``n_extra`` free unknowns) s.t. rows·x = rhs."""
    n = K.shape[0] + n_extra
    Kp = sp.block_diag([K, sp.csr_matrix((n_extra, n_extra))]) if n_extra else K
    r, c, v = [], [], []
    for i, row in enumerate(rows):
        for j, val in row.items():
            r.append(i)
            c.append(j)
            v.append(val)
    C = sp.csr_matrix((v, (r, c)), shape=(len(rows), n))
    A = sp.bmat([[Kp, C.T], [C, None]]).tocsc()
    sol = spla.splu(A).solve(np.r_[b, np.zeros(n_extra), rhs])
    return sol[:n]


def _disc_values(w: np.ndarray, cone: int, shift: float, disc: float | None, eps: float,
                 axis: int, n_uncut: int, cones: list[int]) -> dict[int, float]:
    """Vertex → value on ``axis``: the cone (and with ``disc`` every vertex within disc · ε of
    it in w, and within a third of the way to the nearest other cone, so that two discs never
    meet) translated by ``shift``. Duplicates made by the cuts (ids from ``n_uncut`` on) are
    left to the cut's transition rows, which would otherwise repeat the constraint."""
    if disc is None:
        return {int(cone): float(w[cone, axis] + shift)}
    others = [np.linalg.norm(w[c] - w[cone]) for c in cones if c != cone]
    radius = min([disc * eps] + [d / 3 for d in others])
    near = np.nonzero(np.linalg.norm(w[:n_uncut] - w[cone], axis=1) < radius)[0]
    return {int(v): float(w[v, axis] + shift) for v in near}


def cone_chart(surf0: TriSurface, umbilics: list[Umbilic], H: float, step_fn,
               field=None, inserted: list[int] | None = None,
               cone_disc: float | None = None, side_vertices: np.ndarray | None = None,
               through=None) -> ConeChart:
    """The rounded chart of a surface with umbilics; ``step_fn(chart_area)`` gives ε.
    ``field(surf, curv)``, when given, is the Hopf field per face of the surface with the
    umbilics inserted (a fitted holomorphic one); otherwise the measured field is smoothed.
    ``inserted``: the umbilics are already these vertices of ``surf0``. ``cone_disc``: a cone
    is rounded by translating the whole disc |w − w_cone| < cone_disc · ε around it (so the
    fan at the cone keeps the exact chart's shape, and the correction is spread over the
    annulus beyond), instead of moving the cone vertex alone, whose fan is tiny in w
    (w ~ z^{(m+2)/2}) and folds under a shift of a fraction of a cell. ``side_vertices``: (V,)
    bool, the only vertices a curvature-line side may run through (a band past the wires
    ends where it ends, not along a curvature line). ``through(surf, blocked)``: the surface
    is an annulus, opened by one more cut between its boundary loops avoiding the ``blocked``
    vertices (:func:`scmc.net.annulus.through_path`); its transition w ↦ σw + c is rounded to
    a grid map like the cones, so the grid closes around the hole (``info["through"]``)."""
    surf, cones = (surf0, list(inserted)) if inserted is not None else insert_umbilics(surf0, umbilics)
    curv = _cone_curvature(surf, field)
    orders = [u.order for u in umbilics]
    paths = _cut_paths(surf, cones, [m % 2 == 1 for m in orders])
    if through is not None:
        paths.append(through(surf, np.unique(np.concatenate([np.asarray(cones, np.int64), *paths]))))
    system = _ChartSystem.build(surf, curv, H, paths, int(through is not None))
    pin = {int(cones[0]): 0.0} if cones else {0: 0.0}
    w = np.stack([system.solve(a, dict(pin), {})[0] for a in (0, 1)], axis=1)
    original, cut_pairs = system.original, system.cut_pairs
    ok = np.ones(surf.n_vertices, bool) if side_vertices is None else side_vertices
    found = boundary_sides(system.cut, w, skip=lambda x, y: not (ok[original[x]] and ok[original[y]])
                           or tuple(sorted((int(original[x]), int(original[y])))) in cut_pairs)
    system.sides += [(sd.axis, sd.vertices) for sd in found]
    sol = [system.solve(a, dict(pin), {}) for a in (0, 1)]
    w = np.stack([sol[0][0], sol[1][0]], axis=1)
    eps = step_fn(float(signed_areas(w, system.faces).sum()))
    separations = [sep.tolist() for sep in grid_separations(w, sol, system.sides, cones, eps)]
    w, origin = _round_chart(system, w, sol, cones, eps, cone_disc, surf.n_vertices, pin)
    info = {"paths": [p.tolist() for p in paths], "sides": len(system.sides), "separations": separations,
            "transitions": [t[0] for t in system.trans], "through": system.through.tolist(),
            "flipped_faces": int(np.sum(signed_areas(w, system.faces) <= 0))}
    return ConeChart(surf=surf, curv=curv, faces=system.faces, original=original, w=w,
                     cone_vertices=cones, orders=orders, step=eps, origin=origin, info=info)


def _cone_curvature(surf: TriSurface, field) -> Curvature:
    """The curvature of the surface with its Hopf field: ``field(surf, curv)`` when given, else
    the measured one with the direction of its smoothed version."""
    curv = curvature(surf)
    if field is not None:
        curv.hopf = field(surf, curv)
    else:
        # Near an umbilic the field is small and the estimator's noise is not: its direction is
        # taken from the field smoothed by the connection-aware energy (keeps the zeros, removes
        # folds of the chart); its magnitude, which smoothing would bias low, from the raw field.
        raw = np.abs(curv.hopf)
        smooth = smooth_hopf(surf, curv, HOPF_SMOOTHING)
        curv.hopf = raw * np.exp(1j * np.angle(smooth))
    return curv


@dataclass
class _ChartSystem:
    """The least-squares chart on the surface cut open along ``paths``: ∇w_a matched to
    √(H|q|) e_a, the cut banks related by their transitions w_d = σ w_v + c, and ``sides``
    (axis, vertices) held on one value each; :meth:`solve` adds fixed values."""

    cut: TriSurface
    faces: np.ndarray
    original: np.ndarray
    paths: list[np.ndarray]
    trans: list[tuple[int, list]]
    cut_pairs: set
    K: sp.csr_matrix
    GTW: sp.spmatrix
    targets: list[np.ndarray]
    sides: list[tuple[int, np.ndarray]]
    n_through: int = 0                   # the last paths run between two boundary loops
    transitions: np.ndarray = field(default_factory=lambda: np.zeros(0))  # c_t of the last solve
    through: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # their rounded (c_u, c_v)

    @classmethod
    def build(cls, surf: TriSurface, curv: Curvature, H: float, paths: list[np.ndarray],
              n_through: int = 0) -> "_ChartSystem":
        Fc, original, pairs_per_path = cut_open(surf, paths, n_through)
        # comb e1 over the cut mesh (faces adjacent across uncut edges only)
        he = {}
        for f, tri in enumerate(Fc.tolist()):
            for k in range(3):
                he[(tri[k], tri[(k + 1) % 3])] = f
        pairs = np.array([(f, he[(b, a)]) for (a, b), f in he.items() if (b, a) in he and a < b],
                         np.int64).reshape(-1, 2)
        e1 = comb(principal_directions(curv), face_graph(pairs, surf.n_faces))
        e2 = np.cross(surf.face_normals, e1)
        s = np.sqrt(np.abs(curv.hopf)) * np.sqrt(H)
        cut = TriSurface(surf.vertices[original], Fc, source=surf.source)
        G = cut.gradient_operator()
        W = sp.diags(np.repeat(cut.face_areas, 3))
        # per cut its σ: e1 on the two faces at the cut's first edge, left and right bank
        trans = []
        for path, bank in zip(paths, pairs_per_path):
            a, b = int(path[0]), int(path[1])
            dup = dict(bank)
            fl, fr = he.get((a, b)), he.get((dup.get(b, b), dup.get(a, a)))
            sigma = 1 if fl is None or fr is None or float(e1[fl] @ e1[fr]) >= 0 else -1
            trans.append((sigma, bank))
        cut_pairs = {tuple(sorted((int(x), int(y)))) for p in paths for x, y in zip(p[:-1], p[1:])}
        return cls(cut=cut, faces=Fc, original=original, paths=paths, trans=trans,
                   cut_pairs=cut_pairs, K=(G.T @ W @ G).tocsr(), GTW=G.T @ W,
                   targets=[(s[:, None] * e1).ravel(), (s[:, None] * e2).ravel()], sides=[],
                   n_through=n_through)

    def solve(self, axis: int, fixed_vertices: dict[int, float],
              fixed_sides: dict[int, float],
              fixed_trans: dict[int, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(w_axis per cut vertex, each side's value) with these vertices, sides and the
        transitions of through cuts (``fixed_trans``: cut → c_t) fixed; the transitions
        reached are kept in ``transitions``."""
        Vc, n_trans = len(self.original), len(self.trans)
        rows, rhs = [], []
        for t, (sigma, bank) in enumerate(self.trans):
            for v, d in bank:                    # w_d − σ w_v − c_t = 0
                rows.append({d: 1.0, v: -float(sigma), Vc + t: -1.0})
                rhs.append(0.0)
            if t < n_trans - self.n_through:
                # the cone itself is not duplicated: w_tip = σ w_tip + c_t
                rows.append({Vc + t: 1.0, int(self.paths[t][0]): -(1.0 - sigma)})
                rhs.append(0.0)
            elif fixed_trans and t in fixed_trans:
                rows.append({Vc + t: 1.0})
                rhs.append(fixed_trans[t])
        for k, (ax, verts) in enumerate(self.sides):
            if ax != axis:                       # the other axis' side values: unused here
                rows.append({Vc + n_trans + k: 1.0})
                rhs.append(0.0)
                continue
            for v in verts:
                rows.append({int(v): 1.0, Vc + n_trans + k: -1.0})
                rhs.append(0.0)
            if k in fixed_sides:
                rows.append({Vc + n_trans + k: 1.0})
                rhs.append(fixed_sides[k])
        for v, val in fixed_vertices.items():
            rows.append({v: 1.0})
            rhs.append(val)
        x = _constrained_lsq(self.K, self.GTW @ self.targets[axis], rows, rhs, n_trans + len(self.sides))
        self.transitions = x[Vc:Vc + n_trans]
        return x[:Vc], x[Vc + n_trans:]


def _round_chart(system: _ChartSystem, w: np.ndarray, sol: list, cones: list[int], eps: float,
                 cone_disc: float | None, n_vertices: int,
                 pin: dict[int, float]) -> tuple[np.ndarray, np.ndarray]:
    """The chart with its cones on grid nodes and its sides on grid lines: the first cone is
    the origin; then the other cones and the sides, greedily, nearest to a whole step first."""
    origin = w[cones[0]].copy() if cones else w.min(0)
    fixed_v: list[dict[int, float]] = [{}, {}]
    fixed_s: list[dict[int, float]] = [{}, {}]
    if cones:
        for a in (0, 1):
            fixed_v[a].update(_disc_values(w, cones[0], 0.0, cone_disc, eps, a, n_vertices, cones))
    n_trans = len(system.trans)
    through = []
    for a in (0, 1):
        todo_v = list(cones[1:])
        todo_s = [k for k, (ax, _) in enumerate(system.sides) if ax == a]
        todo_t = list(range(n_trans - system.n_through, n_trans))
        fixed_t: dict[int, float] = {}
        if not cones and todo_s:
            k0 = todo_s.pop(0)
            origin[a] = sol[a][1][k0]
            fixed_s[a][k0] = float(origin[a])
        x, sv = system.solve(a, fixed_v[a] or dict(pin), fixed_s[a], fixed_t)

        def off(value: float, base: float = 0.0) -> float:
            d = (value - base - origin[a]) / eps
            return abs(d - round(d))

        def trans_base(t: int) -> float:
            # w ↦ σw + c maps the grid onto itself when c ∈ (1 − σ)·origin + εZ
            return -system.trans[t][0] * float(origin[a])

        while todo_v or todo_s or todo_t:
            _, kind, item = min([(off(x[c]), "v", c) for c in todo_v] +
                                [(off(sv[k]), "s", k) for k in todo_s] +
                                [(off(system.transitions[t], trans_base(t)), "t", t) for t in todo_t])
            if kind == "t":
                todo_t.remove(item)
                c, base = float(system.transitions[item]), trans_base(item)
                fixed_t[item] = base + origin[a] + round((c - base - origin[a]) / eps) * eps
            elif kind == "v":
                todo_v.remove(item)
                target = float(origin[a] + round((x[item] - origin[a]) / eps) * eps)
                xw = w.copy()
                xw[:, a] = x
                fixed_v[a].update(_disc_values(xw, item, target - x[item], cone_disc, eps, a,
                                               n_vertices, cones))
            else:
                todo_s.remove(item)
                fixed_s[a][item] = float(origin[a] + round((sv[item] - origin[a]) / eps) * eps)
            x, sv = system.solve(a, fixed_v[a] or dict(pin), fixed_s[a], fixed_t)
        w[:, a] = x
        through.append(system.transitions[n_trans - system.n_through:].copy())
    system.through = np.column_stack(through) if through else np.zeros((0, 2))
    return w, origin
