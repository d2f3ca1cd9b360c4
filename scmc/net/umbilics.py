"""Umbilics: the zeros of the discrete Hopf field, their order and sub-triangle position.

Index. Around an interior vertex v the faces follow each other counter-clockwise; across each
inner edge the field q (spin 2) is compared with its Levi-Civita transport, and the jumps
d = arg q_g − arg(e^{2iρ} q_f) ∈ (−π, π] are summed. The line field arg(q)/2 then has index

    ind(v) = Σ d / 4π + K_v / 2π        (K_v the angle defect),

which is a multiple of ½ and sums to the Euler characteristic over a closed mesh
(Poincaré–Hopf). On a CMC an interior umbilic of order m (a zero of the holomorphic Q)
has index −m/2 and becomes a net node of valence 4 + 2m. Estimator noise can create
± pairs, and an order-2 zero on an unsymmetric mesh splits into two simple ones a few edges
apart; indices are therefore summed over clusters of non-zero vertices up to three rings apart
(the argument principle on a larger loop), and clusters of total index 0 dropped. A cluster of
positive index (no zero of a holomorphic Q has one: the estimator's error outweighs q there)
is grown until the index it encloses is ≤ 0.

Position. In the tangent plane of the cluster's centre, conj(q) ≈ e^{−2ω} Q(z) is fitted by a
polynomial of degree m over the faces within three rings; its roots (m near-coincident ones
for an order-m zero) have the mean −c_{m−1}/(m c_m), which is the umbilic to sub-triangle
accuracy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .curvature import Curvature, _tangent_basis
from .trisurface import TriSurface

FIT_RINGS = 3
CLUSTER_RINGS = 3      # index-carrying vertices this many rings apart form one cluster
GROW_RINGS = 12        # how far a cluster of positive index (estimator error) is grown


@dataclass(frozen=True)
class Umbilic:
    """An umbilic of order m (line-field index −m/2, net valence 4 + 2m)."""

    order: int
    position: np.ndarray        # (3,) on the input surface
    vertex: int                 # nearest mesh vertex
    face: int                   # the triangle containing the position
    index_vertices: tuple[int, ...]

    @property
    def valence(self) -> int:
        return 4 + 2 * self.order

    def as_dict(self, origin: np.ndarray | None = None) -> dict:
        """The umbilic for the mesh's metadata; ``origin`` added to the position (the local
        origin the surface was read relative to)."""
        pos = self.position if origin is None else self.position + origin
        return {"order": self.order, "valence": self.valence,
                "position": [float(x) for x in pos], "face": self.face}


def _angle_defect(surf: TriSurface) -> np.ndarray:
    X, F = surf.vertices, surf.faces
    total = np.zeros(surf.n_vertices)
    for k in range(3):
        a = X[F[:, (k + 1) % 3]] - X[F[:, k]]
        b = X[F[:, (k + 2) % 3]] - X[F[:, k]]
        ang = np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b))
        np.add.at(total, F[:, k], ang)
    return 2 * np.pi - total


def line_field_index(surf: TriSurface, curv: Curvature) -> np.ndarray:
    """(V,) index of the principal line field around each interior vertex (NaN on the
    boundary), a multiple of ½."""
    F, V = surf.faces, surf.n_vertices
    a = F.ravel()
    b = np.roll(F, -1, axis=1).ravel()
    key = a * V + b
    order = np.argsort(key)
    twin_pos = np.searchsorted(key[order], b * V + a)
    twin_pos = np.minimum(twin_pos, len(key) - 1)
    has = key[order][twin_pos] == b * V + a
    h = np.nonzero(has & (a < b))[0]           # one half-edge a→b per inner edge
    t = order[twin_pos[h]]                      # its twin b→a
    f_ab, f_ba = h // 3, t // 3
    frame = curv.face_frame
    d = surf.vertices[b[h]] - surf.vertices[a[h]]

    def angle_in(f):
        return np.arctan2(np.einsum("ij,ij->i", d, frame[f, 1]), np.einsum("ij,ij->i", d, frame[f, 0]))

    rho = angle_in(f_ab) - angle_in(f_ba)       # transport f_ba → f_ab
    q = curv.hopf
    jump = np.angle(q[f_ab] * np.conj(q[f_ba] * np.exp(2j * rho)))
    # CCW around a: from f_ba to f_ab (+jump); around b: from f_ab to f_ba (−jump)
    total = np.bincount(a[h], jump, V) - np.bincount(b[h], jump, V)
    ind = total / (4 * np.pi) + _angle_defect(surf) / (2 * np.pi)
    ind = np.round(2 * ind) / 2
    ind[surf.is_boundary_vertex] = np.nan
    return ind


def find_umbilics(surf: TriSurface, curv: Curvature) -> list[Umbilic]:
    """Interior umbilics (clusters of total index −m/2, m ≥ 1), sorted by position."""
    ind = line_field_index(surf, curv)
    nz = np.nonzero(np.nan_to_num(ind) != 0)[0]
    if len(nz) == 0:
        return []
    A = surf.adjacency
    reach = sp.identity(surf.n_vertices, format="csr") + A
    Ak = reach
    for _ in range(CLUSTER_RINGS - 1):
        Ak = Ak @ reach
    sub = (Ak[nz][:, nz] > 0).astype(np.int8)
    n_comp, label = sp.csgraph.connected_components(sub, directed=False)
    label = _absorb_positive(surf, ind, nz, label)
    out = []
    for c in np.unique(label):
        members = nz[label == c]
        total = float(np.sum(ind[members]))
        m = int(round(-2 * total))
        if m < 1:
            continue
        out.append(_locate(surf, curv, members, m))
    out.sort(key=lambda u: tuple(np.round(u.position, 9)))
    return out


def _absorb_positive(surf: TriSurface, ind: np.ndarray, nz: np.ndarray, label: np.ndarray
                     ) -> np.ndarray:
    """Cluster labels after every cluster of positive total index has been grown ring by ring
    (up to GROW_RINGS), absorbing the clusters it meets, until the index inside is ≤ 0.

    A holomorphic Q has no poles: every zero has index −m/2 ≤ 0. A positive cluster is the
    estimator's error outweighing q where q is small, next to an umbilic (on a refined regular
    mesh whose valence-8 vertex sits on the umbilic, the error's own pattern has index +1 and
    a ring of simple zeros appears where it balances the true −1); the argument principle on
    the smallest loop around that region gives the umbilic's order."""
    A = surf.adjacency
    where = np.full(surf.n_vertices, -1, np.int64)
    label = label.copy()
    done: set[int] = set()
    while True:
        where[nz] = label
        totals = np.bincount(label, ind[nz])
        pos = [c for c in np.nonzero(totals > 0)[0].tolist() if c not in done]
        if not pos:
            return label
        c = pos[0]
        done.add(c)
        region = where == c
        hit = np.array([c])
        for _ in range(GROW_RINGS):
            region |= (A @ region.astype(float)) > 0
            hit = np.unique(where[region & (where >= 0)])
            if totals[hit].sum() <= 0:
                break
        label[np.isin(label, hit)] = c


def _locate(surf: TriSurface, curv: Curvature, members: np.ndarray, m: int) -> Umbilic:
    """Sub-triangle position of an order-m zero near the vertices ``members``."""
    X = surf.vertices
    centre = int(members[np.argmin(np.linalg.norm(X[members] - X[members].mean(0), axis=1))])
    ring = np.zeros(surf.n_vertices, bool)
    ring[members] = True
    ring[centre] = True
    A = surf.adjacency
    for _ in range(FIT_RINGS):
        ring |= (A @ ring.astype(float)) > 0
    faces = np.nonzero(ring[surf.faces].all(axis=1))[0]
    n = curv.normals[centre]
    t1, t2 = (x[0] for x in _tangent_basis(n[None]))
    p = X[surf.faces[faces]].mean(axis=1) - X[centre]
    z = p @ t1 + 1j * (p @ t2)
    b1 = curv.face_frame[faces, 0]
    beta = np.arctan2(b1 @ t2, b1 @ t1)
    qloc = curv.hopf[faces] * np.exp(2j * beta)
    scale = np.max(np.abs(z))
    zs = z / scale
    Vd = np.stack([zs ** k for k in range(m + 1)], axis=1)
    w = np.sqrt(surf.face_areas[faces])
    coef, *_ = np.linalg.lstsq(Vd * w[:, None], np.conj(qloc) * w, rcond=None)
    z0 = -coef[m - 1] / (m * coef[m]) * scale
    if not np.isfinite(z0) or abs(z0) > scale:
        z0 = 0.0
    guess = X[centre] + z0.real * t1 + z0.imag * t2
    from .distance import distance_to_surface

    _, foot = distance_to_surface(surf, guess[None])
    pos = foot[0]
    cen = X[surf.faces[faces]].mean(axis=1)
    face = int(faces[np.argmin(np.linalg.norm(cen - pos, axis=1))])
    vert = int(np.argmin(np.linalg.norm(X - pos, axis=1)))
    return Umbilic(order=m, position=pos, vertex=vert, face=face,
                   index_vertices=tuple(int(v) for v in members))
