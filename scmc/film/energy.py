"""Area and enclosed volume of a triangulated film: values, exact gradients, exact Hessians.

Everything is assembled per triangle and vectorised; Hessians are returned as sparse
``3n x 3n`` matrices in the vertex-major layout ``(x0, y0, z0, x1, ...)``.

Area (Pinkall & Polthier 1993): for a triangle with corner ``a`` and opposite edge
``e_a = x_prev(a) - x_next(a)`` (cyclic order ``i -> j -> k``, e.g. ``e_i = x_k - x_j``) and
``m = (x_j - x_i) x (x_k - x_i)`` (``|m| = 2A``), the gradient is ``dA/dx_a = 1/2 m^ x e_a``
(the cotan formula) and the Hessian block is

    d2A/dx_a dx_b = 1/2 s_ab [m^]_x  -  [e_a]_x (I - m^ m^T) [e_b]_x / (2 |m|),

with ``s_ab = +1`` if ``b = prev(a)``, ``-1`` if ``b = next(a)``, 0 if ``a = b``.

Volume: the signed volume of the cone from a reference point ``c`` over each triangle,
``V_f = det(y_i, y_j, y_k) / 6`` with ``y = x - c``; gradient ``y_j x y_k / 6``, Hessian blocks
``d2V/dy_i dy_j = -[y_k]_x / 6`` for cyclic ``(i, j, k)``.  The film is closed by fixed cap
triangles (see :mod:`scmc.film.solve`), which makes the total independent of ``c``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

_NEXT = np.array([1, 2, 0])
_PREV = np.array([2, 0, 1])


def _cross_matrices(v: np.ndarray) -> np.ndarray:
    """``[v]_x`` for a stack of vectors, shape ``(..., 3, 3)``: ``[v]_x w = v x w``."""
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def face_normals(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Un-normalised face normals ``(x_j - x_i) x (x_k - x_i)`` (length = twice the area)."""
    p = x[faces]
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


def area(x: np.ndarray, faces: np.ndarray) -> float:
    return 0.5 * float(np.linalg.norm(face_normals(x, faces), axis=1).sum())


def scatter_corners(faces: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
    """Sum per-corner vectors ``values[f, a]`` onto the vertices ``faces[f, a]`` (bincount is
    several times faster than ``np.add.at``)."""
    idx = faces.ravel()
    v = values.reshape(-1, values.shape[-1])
    return np.column_stack([np.bincount(idx, weights=v[:, k], minlength=n) for k in range(v.shape[1])])


def _opposite_edges(p: np.ndarray) -> np.ndarray:
    """``e_a = x_prev(a) - x_next(a)`` for the three corners, shape ``(F, 3, 3)``."""
    return p[:, _PREV] - p[:, _NEXT]


def area_gradient(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Exact gradient of the total area (the cotan formula), shape ``(n, 3)``."""
    p = x[faces]
    m = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    mhat = m / np.linalg.norm(m, axis=1)[:, None]
    g = 0.5 * np.cross(mhat[:, None, :], _opposite_edges(p))
    return scatter_corners(faces, g, len(x))


def _assemble(faces: np.ndarray, blocks: np.ndarray, n: int) -> sp.csr_matrix:
    """Sparse ``3n x 3n`` matrix from per-face ``(F, 3, 3, 3, 3)`` blocks ``[f, a, b, :, :]``."""
    dof = 3 * faces[:, :, None] + np.arange(3)            # (F, 3 corners, 3 coords)
    rows = np.broadcast_to(dof[:, :, None, :, None], blocks.shape)
    cols = np.broadcast_to(dof[:, None, :, None, :], blocks.shape)
    return sp.csr_matrix((blocks.ravel(), (rows.ravel(), cols.ravel())), shape=(3 * n, 3 * n))


def area_hessian(x: np.ndarray, faces: np.ndarray) -> sp.csr_matrix:
    """Exact Hessian of the total area, sparse ``3n x 3n``."""
    p = x[faces]
    m = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    norm = np.linalg.norm(m, axis=1)
    mhat = m / norm[:, None]
    e = _cross_matrices(_opposite_edges(p))                # (F, 3, 3, 3)
    proj = np.eye(3) - mhat[:, :, None] * mhat[:, None, :]
    second = -np.einsum("faij,fjk,fbkl->fabil", e, proj, e) / (2.0 * norm)[:, None, None, None, None]
    sign = np.zeros((3, 3))
    sign[np.arange(3), _PREV] = 1.0
    sign[np.arange(3), _NEXT] = -1.0
    first = 0.5 * sign[None, :, :, None, None] * _cross_matrices(mhat)[:, None, None]
    return _assemble(faces, first + second, len(x))


def volume(x: np.ndarray, faces: np.ndarray, ref: np.ndarray) -> float:
    """Signed volume of the cones from ``ref`` over the triangles."""
    y = x[faces] - ref
    return float(np.einsum("fi,fi->", y[:, 0], np.cross(y[:, 1], y[:, 2]))) / 6.0


def volume_gradient(x: np.ndarray, faces: np.ndarray, ref: np.ndarray) -> np.ndarray:
    y = x[faces] - ref
    g = np.cross(y[:, _NEXT], y[:, _PREV]) / 6.0
    return scatter_corners(faces, g, len(x))


def volume_hessian(x: np.ndarray, faces: np.ndarray, ref: np.ndarray) -> sp.csr_matrix:
    y = x[faces] - ref
    blocks = np.zeros((len(faces), 3, 3, 3, 3))
    # d2V / dy_a dy_next(a) = -[y_prev(a)]_x / 6, and its transpose in the other order
    c = _cross_matrices(y) / 6.0
    for a in range(3):
        blocks[:, a, _NEXT[a]] = -c[:, _PREV[a]]
        blocks[:, _NEXT[a], a] = c[:, _PREV[a]]
    return _assemble(faces, blocks, len(x))


# ---------------------------------------------------------------------- along directions
# With one displacement per vertex along a direction d (normal offsets), the Hessians reduce to
# the scalars d_a^T H_ab d_b: nine per triangle instead of 81, from the same block formulas.

def area_hessian_along(x: np.ndarray, faces: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``k[f, a, b] = d_a^T (d2A_f / dx_a dx_b) d_b`` for per-vertex directions ``d``."""
    p = x[faces]
    dd = d[faces]
    m = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    norm = np.linalg.norm(m, axis=1)
    mhat = m / norm[:, None]
    s = np.cross(_opposite_edges(p), dd)                     # e_a x d_a
    s_t = s - np.einsum("fai,fi->fa", s, mhat)[:, :, None] * mhat[:, None, :]
    k = np.einsum("fai,fbi->fab", s_t, s) / (2.0 * norm)[:, None, None]
    for a in range(3):
        for b, sign in ((_PREV[a], 1.0), (_NEXT[a], -1.0)):
            k[:, a, b] += 0.5 * sign * np.einsum("fi,fi->f", mhat, np.cross(dd[:, b], dd[:, a]))
    return k


def volume_hessian_along(x: np.ndarray, faces: np.ndarray, ref: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``k[f, a, b] = d_a^T (d2V_f / dy_a dy_b) d_b``."""
    y = x[faces] - ref
    dd = d[faces]
    k = np.zeros((len(faces), 3, 3))
    for a in range(3):
        b, c = _NEXT[a], _PREV[a]
        val = -np.einsum("fi,fi->f", y[:, c], np.cross(dd[:, b], dd[:, a])) / 6.0
        k[:, a, b] = val
        k[:, b, a] = val
    return k


def assemble_scalar(faces: np.ndarray, k: np.ndarray, dof: np.ndarray, m: int) -> sp.csr_matrix:
    """Sparse ``m x m`` matrix from per-face ``(F, 3, 3)`` scalars; ``dof[v]`` is the unknown of
    vertex ``v`` or -1 for a fixed one (its rows and columns are dropped)."""
    r = np.broadcast_to(dof[faces][:, :, None], k.shape).ravel()
    c = np.broadcast_to(dof[faces][:, None, :], k.shape).ravel()
    keep = (r >= 0) & (c >= 0)
    return sp.csr_matrix((k.ravel()[keep], (r[keep], c[keep])), shape=(m, m))
