"""Curvature of a triangulated CMC: normals, shape operators, H, and the discrete Hopf field.

Per vertex, a height function z = a x² + b xy + c y² + d x + e y over the tangent plane is
fitted by least squares to the 2-ring (Panozzo, Puppo, Rocca 2010; refitted once in the frame
of the fitted normal, so the linear terms vanish to second order), grown by rings where it
holds fewer than MIN_NEIGHBOURS vertices (a Delaunay corner in a single triangle). It gives a normal accurate to
O(h²) also on boundary vertices, where the area-weighted normal is one-sided and only O(h), and
the shape operator S = dn (positive on the convex side). Per face, the three vertex operators
are projected into the face frame and averaged; the traceless part written as a complex number,

    q_f = (S11 − S22)/2 + i S12 = ((κ1 − κ2)/2) e^{2iθ_f},

is the discrete Hopf field (θ_f the angle of the κ1 direction from the face's first edge). On a
CMC it is conj(Q)·e^{−2ω} in a conformal chart, Q dz² the holomorphic Hopf differential, so its
zeros are isolated umbilics of finite order (Hopf 1951).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from ..errors import SCMCError
from .trisurface import TriSurface


@dataclass
class Curvature:
    """Vertex normals and shape operators, face frames and the Hopf field (at the input scale)."""

    normals: np.ndarray        # (V, 3) unit, on the side where H > 0
    shape: np.ndarray          # (V, 3, 3) shape operator as a tangent 3x3 tensor
    H_vertex: np.ndarray       # (V,) mean curvature
    face_frame: np.ndarray     # (F, 2, 3) orthonormal (b1, b2) with b1 × b2 = face normal
    hopf: np.ndarray           # (F,) complex q_f in the face frame
    H_face: np.ndarray         # (F,)
    flipped: bool              # True when the input orientation had H < 0 and was reversed


def _tangent_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal tangent vectors (t1, t2) with t1 × t2 = n, rows."""
    helper = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    t1 = np.cross(helper, n)
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    return t1, np.cross(n, t1)


MIN_NEIGHBOURS = 12     # a 5-term quadric fitted to at least this many points (2.4 × overdetermined)
MAX_RINGS = 6           # grown up to this many rings (a corner vertex in a single triangle)
FIT_CHUNK = 20_000      # vertices fitted at once: bounds the (chunk, K, 5) work arrays


def two_ring(surf: TriSurface) -> tuple[np.ndarray, np.ndarray]:
    """Padded (V, K) neighbour indices of the 2-ring (without the vertex) and their mask."""
    A = surf.adjacency
    A2 = (A + A @ A).tocsr()
    A2.setdiag(0)
    A2.eliminate_zeros()
    return _padded(A2)


def _padded(R: sp.csr_matrix) -> tuple[np.ndarray, np.ndarray]:
    """The rows of a sparse pattern as padded (n, K) column indices and their mask."""
    counts = np.diff(R.indptr)
    K = max(int(counts.max()), 1)
    idx = np.zeros((R.shape[0], K), np.int64)
    mask = np.arange(K)[None, :] < counts[:, None]
    idx[mask] = R.indices
    return idx, mask


def fit_neighbourhoods(surf: TriSurface) -> sp.csr_matrix:
    """(V, V) pattern of every vertex's fitting neighbourhood, the vertex itself excluded: its
    2-ring, grown ring by ring (up to MAX_RINGS) while it holds fewer than MIN_NEIGHBOURS
    vertices. A regular mesh keeps the 2-ring but at its corners; a Delaunay mesh whose corner
    vertex lies in a single triangle (a 2-ring of 4) gets the rings it needs. Rings, not the
    nearest points in space: they never reach across to another sheet of a folded film."""
    V = surf.n_vertices
    step = (surf.adjacency + sp.identity(V, format="csr")).tocsr()
    step.data[:] = 1.0
    R = (step @ step).tocsr()
    for _ in range(MAX_RINGS - 2):
        short = np.diff(R.indptr) <= MIN_NEIGHBOURS          # the row holds v itself
        if not short.any():
            break
        R = (sp.diags((~short).astype(float)) @ R
             + sp.diags(short.astype(float)) @ R @ step).tocsr()
        R.data[:] = 1.0
    R.setdiag(0)
    R.eliminate_zeros()
    R.sort_indices()
    return R


def _fit(d: np.ndarray, n0: np.ndarray, mask: np.ndarray
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One quadric fit per vertex in the frame of n0, ``d`` (n, K, 3) the neighbours relative
    to the vertex: (normal, t1, t2, Hessian (n, 2, 2))."""
    t1, t2 = _tangent_basis(n0)
    x = np.einsum("vkc,vc->vk", d, t1)
    y = np.einsum("vkc,vc->vk", d, t2)
    z = np.einsum("vkc,vc->vk", d, n0)
    # scale-free weights: down-weight the outer ring smoothly
    r2 = x ** 2 + y ** 2
    h2 = np.sum(r2 * mask, axis=1) / np.maximum(mask.sum(axis=1), 1)
    w = mask * np.exp(-r2 / (2.0 * h2[:, None]))
    A = np.stack([x * x, x * y, y * y, x, y], axis=-1)          # (n, K, 5)
    Aw = A * w[..., None]
    N = np.einsum("vki,vkj->vij", Aw, A)
    rhs = np.einsum("vki,vk->vi", Aw, z)
    N += 1e-14 * np.trace(N, axis1=1, axis2=2)[:, None, None] * np.eye(5)
    c = np.linalg.solve(N, rhs[..., None])[..., 0]
    a, b, cc, dx, dy = c.T
    n = (-dx[:, None] * t1 - dy[:, None] * t2 + n0)
    n /= np.linalg.norm(n, axis=1)[:, None]
    hess = np.stack([np.stack([2 * a, b], -1), np.stack([b, 2 * cc], -1)], -2)
    return n, t1, t2, hess


def vertex_curvature(surf: TriSurface) -> tuple[np.ndarray, np.ndarray]:
    """Normals (V, 3) oriented like the faces and shape operators (V, 3, 3), S = dn.

    Fitted in chunks of vertices with similar neighbourhood sizes (sorted by size, so the
    padding stays small and memory is bounded by FIT_CHUNK rows, whatever the mesh size)."""
    if surf.n_vertices < 6:
        raise SCMCError(f"{surf.source}: too few vertices ({surf.n_vertices}) to estimate curvature")
    R = fit_neighbourhoods(surf)
    counts = np.diff(R.indptr)
    if counts.min() < 5:
        v = int(np.argmin(counts))
        raise SCMCError(f"{surf.source}: vertex {v} has {counts[v]} vertices within "
                        f"{MAX_RINGS} rings (at least 5 fit its curvature); the mesh is too coarse")
    X = surf.vertices
    n = surf.area_normals.copy()
    S = np.zeros((surf.n_vertices, 3, 3))
    order = np.argsort(counts, kind="stable")
    for lo in range(0, len(order), FIT_CHUNK):
        rows = order[lo:lo + FIT_CHUNK]
        idx, mask = _padded(R[rows])
        d = (X[idx] - X[rows][:, None, :]) * mask[..., None]   # relative: no absolute origin
        m = n[rows]
        for _ in range(2):                                      # refit in the fitted frame
            m, t1, t2, hess = _fit(d, m, mask)
        # graph z = f(x, y) with ∇f ≈ 0 at the vertex: S = dn = −Hess f (normal side z > 0)
        B = np.stack([t1, t2], axis=1)                          # (n, 2, 3)
        S[rows] = -np.einsum("vai,vab,vbj->vij", B, hess, B)
        n[rows] = m
    return n, S


def face_frames(surf: TriSurface) -> np.ndarray:
    """(F, 2, 3): b1 along the first edge, b2 = N × b1."""
    X, f = surf.vertices, surf.faces
    b1 = X[f[:, 1]] - X[f[:, 0]]
    b1 /= np.linalg.norm(b1, axis=1)[:, None]
    return np.stack([b1, np.cross(surf.face_normals, b1)], axis=1)


def curvature(surf: TriSurface) -> Curvature:
    """Normals, H and the Hopf field of a surface; orientation chosen so that mean H > 0."""
    n, S = vertex_curvature(surf)
    H = 0.5 * np.trace(S, axis1=1, axis2=2)
    interior = ~surf.is_boundary_vertex
    ref = H[interior] if interior.any() else H
    flipped = bool(np.median(ref) < 0)
    if flipped:                      # the film's convex side is the other one
        surf.faces[:] = surf.faces[:, ::-1]
        for key in ("edges", "edge_faces", "boundary_edges", "boundary_loops",
                    "face_normals_unnormalised", "face_normals", "area_normals"):
            surf.__dict__.pop(key, None)
        n, S, H = -n, -S, -H
    frame = face_frames(surf)
    Sf = np.einsum("fai,fkij,fbj->fab", frame, S[surf.faces], frame) / 3.0
    q = 0.5 * (Sf[:, 0, 0] - Sf[:, 1, 1]) + 1j * 0.5 * (Sf[:, 0, 1] + Sf[:, 1, 0])
    return Curvature(normals=n, shape=S, H_vertex=H, face_frame=frame, hopf=q,
                     H_face=0.5 * (Sf[:, 0, 0] + Sf[:, 1, 1]), flipped=flipped)


@dataclass(frozen=True)
class CMCReport:
    """Is the input a CMC? H from the discrete CMC condition averaged over discs (see
    :func:`cmc_report`), its relative spread, and where it is largest."""

    H_mean: float           # median of the fitted vertex H (the scale of the input)
    H_disc: float           # median of the disc-averaged H
    spread: float           # area-weighted SPREAD_QUANTILE of |H_ρ − H_disc| / H_disc
    spread_max: float       # its maximum, at worst_vertex
    spread_rms: float
    worst_vertex: int
    radius: float           # ρ, the discs' radius
    minimal: bool           # |H_disc| below MINIMAL_LEVEL × the curvature scale: H ≈ 0


DISC_RADIUS = 0.25          # ρ ≥ this / κ̄ (κ̄² = H² + |q|², a radius of curvature's fraction)
DISC_EDGES = 4.0            # ρ ≥ this × the mean edge: the disc's sums converge like h/ρ
SPREAD_QUANTILE = 0.9       # the spread on 90 % of the area: an isolated defect is not a shape
FLAT_LEVEL = 1e-6          # κ̄ · span below this: the surface is flat
MINIMAL_LEVEL = 0.05        # |H| < this × κ̄: a minimal surface (H = 0), not a CMC with H ≠ 0
DISC_PAIRS = 20_000_000     # (centre, vertex) pairs summed at most: beyond, the centres are sampled
DISC_CHUNK = 2_000_000      # pairs held at once


def area_volume_gradients(X: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per vertex ∇A (the cotan formula, ½ n̂_f × opposite edge) and ∇V (Σ_f m_f / 6, m_f the
    face's doubled area vector): the discrete CMC condition is ∇A = 2H ∇V."""
    a, b, c = X[F[:, 0]], X[F[:, 1]], X[F[:, 2]]
    m = np.cross(b - a, c - a)
    mhat = m / np.linalg.norm(m, axis=1)[:, None]
    V = len(X)
    gA = np.zeros((V, 3))
    for i, (p, q) in enumerate(((b, c), (c, a), (a, b))):
        e = 0.5 * np.cross(mhat, q - p)
        for k in range(3):
            gA[:, k] += np.bincount(F[:, i], e[:, k], minlength=V)
    gV = np.stack([np.bincount(F.ravel(), np.repeat(m[:, k], 3), minlength=V) for k in range(3)],
                  axis=1) / 6.0
    return gA, gV


def cmc_report(surf: TriSurface, curv: Curvature) -> CMCReport:
    """H averaged over a disc of radius ρ about every vertex, from the discrete CMC condition:

        H_ρ(v) = ⟨Σ ∇A, Σ ∇V⟩ / (2 |Σ ∇V|²), sums over the interior vertices within ρ of v.

    Σ_{u∈Ω} ∇_u A is the derivative of the area when Ω is translated, so only the triangles
    across Ω's rim contribute: a conormal integral along the rim, = ∫_Ω 2H n dA, for any mesh
    whose vertices lie on a smooth surface, however irregular (a per-vertex estimate is not:
    the 2-ring quadric fit varies by 11–19 % on films that are discrete CMCs to 1e-13); Σ ∇V
    is ∫_Ω n dA. On a discrete CMC (a film from ``inflate``, Surface Evolver) ∇A = 2H ∇V at
    every interior vertex, so H_ρ = H exactly for any ρ. ρ = max(DISC_RADIUS/κ̄, DISC_EDGES·h̄):
    a fixed fraction of the radius of curvature, and enough edges for the rim sums to converge.
    Only interior vertices enter the sums (a film's boundary vertices are fixed, not in
    equilibrium); discs cut by the boundary are still regions with a rim. The spread is the
    area-weighted SPREAD_QUANTILE of |H_ρ − H̄|/H̄ over the interior vertices, H̄ their median
    (over a sample of them on large films: :func:`disc_centres`)."""
    X, F = surf.vertices, surf.faces
    interior = ~surf.is_boundary_vertex
    # the scale: the fitted H's median two rings inside (the one-sided fits on the boundary
    # are an order less accurate)
    ref = interior.copy()
    for _ in range(2):
        ref &= ~((surf.adjacency @ (~ref).astype(float)) > 0)
    if not ref.any():
        ref = interior if interior.any() else np.ones(surf.n_vertices, bool)
    H_fit = float(np.median(curv.H_vertex[ref]))
    kappa = float(np.median(np.hypot(curv.H_face, np.abs(curv.hopf))))
    e = surf.edges[0]
    h = float(np.mean(np.linalg.norm(X[e[:, 1]] - X[e[:, 0]], axis=1)))
    rho = disc_radius(kappa, h)
    area_v = np.bincount(F.ravel(), np.repeat(surf.face_areas, 3), minlength=surf.n_vertices)
    centres, weight = disc_centres(X, interior, area_v, rho)
    Hr = disc_mean_curvatures(X, F, interior, centres, rho)
    ok = np.isfinite(Hr)
    if not ok.any():
        raise SCMCError(f"{surf.source}: no interior vertex to estimate the mean curvature at")
    centres, weight, Hr = centres[ok], weight[ok], Hr[ok]
    Hd = float(np.median(Hr))
    # a flat piece (κ̄ below FLAT_LEVEL / span) has H = 0 as well: a minimal surface, not a CMC
    span = float(np.ptp(X, axis=0).max())
    minimal = not abs(Hd) >= MINIMAL_LEVEL * kappa or kappa * span < FLAT_LEVEL
    dev = np.abs(Hr - Hd) / max(abs(Hd), 1e-300)
    order = np.argsort(dev)
    cum = np.cumsum(weight[order])
    q = dev[order][min(int(np.searchsorted(cum, SPREAD_QUANTILE * cum[-1])), len(cum) - 1)]
    worst = int(np.argmax(dev))
    return CMCReport(H_mean=H_fit, H_disc=Hd, spread=float(q), spread_max=float(dev[worst]),
                     spread_rms=float(np.sqrt(np.mean(dev ** 2))), worst_vertex=int(centres[worst]),
                     radius=float(rho), minimal=bool(minimal))


def disc_radius(kappa: float, h: float) -> float:
    """ρ = max(DISC_RADIUS/κ̄, DISC_EDGES·h̄): a fixed fraction of the radius of curvature, and
    enough edges (mean length h̄) for the rim sums to converge."""
    return max(DISC_RADIUS / kappa, DISC_EDGES * h) if kappa > 0 else DISC_EDGES * h


def disc_mean_curvatures(X: np.ndarray, F: np.ndarray, interior: np.ndarray, centres: np.ndarray,
                         rho: float) -> np.ndarray:
    """(len(centres),) H_ρ = ⟨Σ ∇A, Σ ∇V⟩ / (2 |Σ ∇V|²) over the interior vertices within ρ of
    each centre (see :func:`cmc_report`); NaN where the disc holds no volume gradient."""
    gA, gV = area_volume_gradients(X, F)
    a, b = disc_sums(X, interior, centres, rho, np.hstack([gA, gV]))
    bb = np.einsum("ij,ij->i", b, b)
    ok = bb > 0
    Hr = np.full(len(centres), np.nan)
    Hr[ok] = np.einsum("ij,ij->i", a[ok], b[ok]) / (2.0 * bb[ok])
    return Hr


def disc_centres(X: np.ndarray, interior: np.ndarray, area_v: np.ndarray, rho: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The discs' centres and their area weights: every interior vertex while the discs hold
    at most DISC_PAIRS (centre, vertex) pairs in all; beyond, one vertex per cube of a grid
    (the first in the input's order) fine enough for DISC_PAIRS, weighted by the interior
    area in its cube. H_ρ is an average over ρ, so it varies on that scale: the cubes, much
    smaller than ρ on any film this is needed for, sample it without missing a defect (every
    disc containing one sees it)."""
    inner = np.nonzero(interior)[0]
    total = float(area_v[inner].sum())
    per_disc = len(inner) * min(1.0, np.pi * rho ** 2 / max(total, 1e-300))
    if len(inner) * per_disc <= DISC_PAIRS:
        return inner, area_v[inner]
    n_centres = max(DISC_PAIRS / max(per_disc, 1.0), 1.0)
    cube = np.sqrt(total / n_centres)
    P = X[inner] - X[inner].min(axis=0)
    key = np.floor(P / cube).astype(np.int64)
    _, first, label = np.unique(key, axis=0, return_index=True, return_inverse=True)
    weight = np.bincount(label.ravel(), area_v[inner], minlength=len(first))
    return inner[first], weight


def disc_sums(X: np.ndarray, interior: np.ndarray, centres: np.ndarray, rho: float,
              g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Σ g over the interior vertices within ρ of every centre, for g = [∇A | ∇V] (V, 6):
    (Σ ∇A, Σ ∇V) per centre. In chunks of centres holding about DISC_CHUNK pairs, so the
    memory does not grow with the film (one all-pairs distance matrix of a 400k-triangle
    film is tens of GB)."""
    tree = cKDTree(X)
    sample = centres[:: max(1, len(centres) // 64)]
    probe = tree.query_ball_point(X[sample], rho, return_length=True)
    chunk = max(1, int(DISC_CHUNK / max(float(np.mean(probe)), 1.0)))
    out = np.zeros((len(centres), g.shape[1]))
    gi = g * interior[:, None]
    for lo in range(0, len(centres), chunk):
        c = centres[lo:lo + chunk]
        D = cKDTree(X[c]).sparse_distance_matrix(tree, rho, output_type="coo_matrix")
        # the centre itself once (distance 0 may be dropped as an implicit zero)
        rows = np.r_[D.row, np.arange(len(c))]
        cols = np.r_[D.col, c]
        M = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(c), len(X)))
        M.data[:] = 1.0
        out[lo:lo + len(c)] = M @ gi
    return out[:, :3], out[:, 3:]


def face_adjacency_transport(surf: TriSurface, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inner edges' face pairs (f, g) and the Levi-Civita transport e^{iρ}: a tangent vector
    at angle α in f's frame has angle α + ρ in g's frame (unfolding across the shared edge)."""
    ef = surf.edge_faces
    inner = ef[:, 1] >= 0
    e = surf.edges[0][inner]
    f, g = ef[inner, 0], ef[inner, 1]
    d = surf.vertices[e[:, 1]] - surf.vertices[e[:, 0]]
    ang_f = np.arctan2(np.einsum("ij,ij->i", d, frame[f, 1]), np.einsum("ij,ij->i", d, frame[f, 0]))
    ang_g = np.arctan2(np.einsum("ij,ij->i", d, frame[g, 1]), np.einsum("ij,ij->i", d, frame[g, 0]))
    return np.stack([f, g], axis=1), ang_g - ang_f


def smooth_hopf(surf: TriSurface, curv: Curvature, weight: float = 1.0) -> np.ndarray:
    """The Hopf field after one connection-aware Hermitian smoothing step (Knöppel, Crane,
    Pinkall, Schröder 2013): min Σ_e |q_g − e^{2iρ} q_f|² + weight·Σ_f |q_f − q_f⁰|²,
    area-normalised; removes the estimator's face-to-face noise, keeps the zeros."""
    pairs, rho = face_adjacency_transport(surf, curv.face_frame)
    F = surf.n_faces
    r = np.exp(2j * rho)
    f, g = pairs[:, 0], pairs[:, 1]
    # Σ |q_g − r q_f|²: Hermitian Laplacian
    rows = np.r_[f, g, f, g]
    cols = np.r_[f, g, g, f]
    vals = np.r_[np.ones(len(f)), np.ones(len(f)), -np.conj(r), -r]
    L = sp.coo_matrix((vals, (rows, cols)), shape=(F, F)).tocsc()
    M = L + weight * sp.identity(F, format="csc")
    return sp.linalg.spsolve(M, weight * curv.hopf)
