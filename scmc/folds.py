"""Curvature sign changes (Sec. 6): signs from the smooth Gauss image, face types, start.

Each vertex and each face of the net carries a sign σ: +1 where the surface is synclastic
(K > 0, the Gauss map keeps the orientation), −1 where it is anticlastic (K < 0, the Gauss
image is reversed). On the sphere the right triangle of a corner (v, f) beside its family-1
side has legs R_v, r_f and is oriented by σ_f; the one beside the family-2 side has legs r_v,
R_f and is oriented by σ_v — the sign of the pair whose *small* circle is a leg. With signed
small radii ϱ = σ r the ODCP angle sums become smooth through a fold (see
:mod:`scmc.odcp`), so σ is an output of the solve; the smooth image only gives the start.

Face types (the paper's Fig. 16) from the vertex signs of a face: A when σ changes across
its family-2 sides (the small vertex circles touch internally there), B across its family-1
sides ("candy wrapper"), D when one vertex differs, C when the signs alternate.
"""

from __future__ import annotations

import numpy as np

from .gauss_map import boundary_angles
from .mesh import QuadMesh

FACE_TYPES = ("synclastic", "anticlastic", "A", "B", "C", "D")


def signed_half_arcs(mesh: QuadMesh, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Per edge: half the turn of the normal along it, positive where the normal turns the
    way the surface goes (synclastic with normals on the convex side), negative where the
    Gauss image runs backwards (the family's principal curvature has changed sign).

    ½ (n_b − n_a)·(x_b − x_a)/|x_b − x_a| ≈ −½ κ |x_b − x_a| is the derivative at the edge
    midpoint, so it passes through zero *linearly* at a parabolic line, where the arc between
    the normals (folded back on itself) would not.
    """
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    dx = points[b] - points[a]
    return 0.5 * np.sum((normals[b] - normals[a]) * dx, axis=1) / np.linalg.norm(dx, axis=1)


def _vertex_mean(mesh: QuadMesh, values: np.ndarray, family: int) -> np.ndarray:
    sel = mesh.family == family
    e = mesh.edges[sel]
    total = np.bincount(e.ravel(), np.repeat(values[sel], 2), minlength=mesh.n_vertices)
    return total / np.maximum(np.bincount(e.ravel(), minlength=mesh.n_vertices), 1)


def _face_mean(mesh: QuadMesh, values: np.ndarray, family: int) -> np.ndarray:
    side = mesh.corner_edge.reshape(-1, 4)
    sel = mesh.family[side] == family
    return np.sum(values[side] * sel, axis=1) / np.maximum(sel.sum(axis=1), 1)


def curvature_signs(mesh: QuadMesh, points: np.ndarray,
                    normals: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """σ per vertex and per face (sign of K from the two families' signed half-arcs) and the
    signed small radii ϱ = σ r to start Newton from (vertices then faces).

    |ϱ| is the mean signed half-arc along family 2, the direction of the small circles,
    evaluated at the vertex or face centre: it goes through zero where the net crosses the
    parabolic line instead of vanishing on a whole row, which keeps the start close to the
    discrete pattern on both sides of a fold.
    """
    h = signed_half_arcs(mesh, points, normals)
    h1v, h2v = _vertex_mean(mesh, h, 1), _vertex_mean(mesh, h, 2)
    h1f, h2f = _face_mean(mesh, h, 1), _face_mean(mesh, h, 2)
    sigma_v = np.where(h1v * h2v < 0, -1, 1)
    sigma_f = np.where(h1f * h2f < 0, -1, 1)
    r = np.abs(np.concatenate([h2v, h2f]))
    return sigma_v, sigma_f, np.concatenate([sigma_v, sigma_f]) * r


def signed_boundary_angles(mesh: QuadMesh, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Φ_v as :func:`scmc.gauss_map.boundary_angles`, except on a mirror boundary (its Gauss
    image on a great circle through the centre), where Φ = π exactly (``docs/method.md``,
    "Boundary angles and the Newton start"). Next to a parabolic line the image of a mirror
    boundary slows down and folds back on itself: the measured angle is then ill-conditioned (the neighbours' normals
    nearly coincide) or, at the cusp, ~0 or ~2π.

    Mirror: the neighbours' normals lie in the plane spanned by n_v and the boundary's chord
    x_b − x_a (the normal plane of a planar curvature line), to 1e-12.
    """
    phi = boundary_angles(mesh, normals)
    first = np.nonzero(mesh.twin == -1)[0]                     # boundary side leaving v
    v, a = mesh.he_origin[first], mesh.he_target[first]
    last = np.nonzero(mesh.twin[mesh.corner_prev] == -1)[0]    # boundary side entering v
    b_of = np.empty(mesh.n_vertices, np.int64)
    b_of[mesh.he_origin[last]] = mesh.he_origin[mesh.corner_prev[last]]
    b = b_of[v]
    m = np.cross(normals[v], points[b] - points[a])
    m /= np.linalg.norm(m, axis=1)[:, None]
    off = np.maximum(np.abs(np.sum(normals[a] * m, axis=1)), np.abs(np.sum(normals[b] * m, axis=1)))
    phi[v[off <= 1e-12]] = np.pi
    return phi


def face_types(mesh: QuadMesh, sign: np.ndarray) -> np.ndarray:
    """Index into :data:`FACE_TYPES` for every face, from the vertex signs (Fig. 16)."""
    s = np.asarray(sign)[mesh.faces]                              # (F, 4)
    changes = s != np.roll(s, -1, axis=1)                          # side k: corner k → k + 1
    fam = mesh.family[mesh.corner_edge].reshape(-1, 4)
    n_minus = np.sum(s < 0, axis=1)
    out = np.where(n_minus == 0, 0, np.where(n_minus == 4, 1, 5))
    two = n_minus == 2
    across2 = np.all(changes == (fam == 2), axis=1)
    across1 = np.all(changes == (fam == 1), axis=1)
    return np.where(two & across2, 2, np.where(two & across1, 3, np.where(two, 4, out)))


def face_type_counts(types: np.ndarray) -> str:
    """'synclastic 320, anticlastic 48, A 16' (types present only)."""
    counts = np.bincount(types, minlength=len(FACE_TYPES))
    return ", ".join(f"{name} {n}" for name, n in zip(FACE_TYPES, counts) if n)
