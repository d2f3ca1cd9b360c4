"""Fundamental pieces of S-CMC n-noids (trinoid for n = 3): combinatorics and a start.

The piece is the part of an n-noid between two neighbouring vertical symmetry planes, at
azimuths 0 and π/n: a grid of m × k cells, vertex (i, j) at index i(k + 1) + j, with

- corner U_top = (0, 0) and U_bot = (0, k): the umbilics on the n-fold axis (Gauss map at the
  poles); reflected 2n times they become interior vertices of valence 2n (6 for the trinoid,
  4 + 2m with m = n − 2, see ``docs/method.md``, "n-noids");
- side j = 0 (U_top → T_top) and j = k (U_bot → T_bot) on the mirror at azimuth 0 (the top and
  bottom lines of one end), side i = 0 on the mirror at azimuth π/n (the gap between two ends);
- side i = m: the end boundary, planar with unit normal a = (cos τ, 0, sin τ) and
  G · a = cos ψ: in the Gauss image the end is the circle of angular radius ψ about a.

Edges along i (the ends' length direction) are family 2; edges along j, around the ends,
are family 1. The Gauss image of the piece is the lune between azimuths 0 and π/n minus the
end cap, and the surface is synclastic (M+). The start is a discrete harmonic map of the grid
onto that region; the packing itself only depends on the combinatorics and boundary data.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import SCMCError
from ..mesh import QuadMesh

# The boundary solve differentiates the layout once per end vertex: O(K · V) per iteration.
MAX_PIECE_CELLS = 20_000
MIN_END_ANGLE = np.radians(0.01)   # below it the end circles degenerate (sin of the angle underflows)


@dataclass
class NoidPiece:
    mesh: QuadMesh
    n_ends: int
    cells: tuple[int, int]
    end_normal: np.ndarray       # a
    end_offset: float            # c = cos ψ
    sides: dict[str, np.ndarray]  # vertex indices of each side, in boundary order
    corners: dict[str, int]
    start_normals: np.ndarray    # harmonic start on S²

    @property
    def mirror_normals(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit normals of the two mirror planes (azimuth 0 and azimuth π/n)."""
        s = np.pi / self.n_ends
        return np.array([0.0, 1.0, 0.0]), np.array([-np.sin(s), np.cos(s), 0.0])


def noid_piece(n_ends: int, cells: tuple[int, int], end_angle: float, end_tilt: float = 0.0) -> NoidPiece:
    """Combinatorics, boundary data and start of the fundamental piece (angles in radians)."""
    m, k = (int(c) for c in cells)
    if n_ends < 2:
        raise SCMCError(f"an n-noid needs at least 2 ends, got {n_ends}")
    if m < 2 or k < 2:
        raise SCMCError(f"cells must be at least 2 x 2, got {m} x {k}")
    if m * k > MAX_PIECE_CELLS:
        raise SCMCError(f"at most {MAX_PIECE_CELLS} cells in the fundamental piece "
                        f"(got {m} x {k} = {m * k})")
    lune = np.pi / n_ends
    if not (MIN_END_ANGLE <= end_angle < lune):
        raise SCMCError(f"end angle must lie in [{np.degrees(MIN_END_ANGLE):g}, "
                        f"{np.degrees(lune):.4g}) degrees for "
                        f"{n_ends} ends, got {np.degrees(end_angle):.4g}")
    if not (abs(end_tilt) + end_angle < np.pi / 2):
        raise SCMCError(f"end tilt {np.degrees(end_tilt):.4g} + end angle "
                        f"{np.degrees(end_angle):.4g} degrees must stay below 90")
    idx = np.arange((m + 1) * (k + 1)).reshape(m + 1, k + 1)
    faces = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], axis=-1).reshape(-1, 4)
    e_i = np.stack([idx[:-1, :], idx[1:, :]], axis=-1).reshape(-1, 2)
    e_j = np.stack([idx[:, :-1], idx[:, 1:]], axis=-1).reshape(-1, 2)
    mesh = QuadMesh((m + 1) * (k + 1), faces, np.concatenate([e_i, e_j]),
                    np.concatenate([np.full(len(e_i), 2), np.ones(len(e_j), np.int64)]))
    a = np.array([np.cos(end_tilt), 0.0, np.sin(end_tilt)])
    sides = {"mirror0_top": idx[:, 0], "mirror0_bottom": idx[:, k], "mirror1": idx[0, :],
             "end": idx[m, :]}
    corners = {"U_top": int(idx[0, 0]), "U_bot": int(idx[0, k]), "T_top": int(idx[m, 0]),
               "T_bot": int(idx[m, k])}
    start = _harmonic_start(idx, m, k, lune, a, end_angle)
    return NoidPiece(mesh=mesh, n_ends=n_ends, cells=(m, k), end_normal=a,
                     end_offset=float(np.cos(end_angle)), sides=sides, corners=corners,
                     start_normals=start)


def _slerp_path(points: list[np.ndarray], count: int) -> np.ndarray:
    """``count`` points evenly spaced by arclength along great-circle arcs through ``points``."""
    dense = []
    for p, q in zip(points[:-1], points[1:]):
        ang = np.arccos(np.clip(p @ q, -1, 1))
        s = np.linspace(0, 1, 16, endpoint=False)[:, None]
        dense.append((np.sin((1 - s) * ang) * p + np.sin(s * ang) * q) / np.sin(ang))
    dense.append(points[-1][None])
    dense = np.concatenate(dense)
    arc = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
    target = np.linspace(0, arc[-1], count)
    out = np.stack([np.interp(target, arc, dense[:, d]) for d in range(3)], axis=1)
    return out / np.linalg.norm(out, axis=1)[:, None]


def _harmonic_start(idx: np.ndarray, m: int, k: int, lune: float, a: np.ndarray,
                    psi: float) -> np.ndarray:
    """Boundary of the Gauss image sampled evenly, interior by a discrete harmonic map."""
    north, south = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])
    b = np.array([0.0, 1.0, 0.0])
    axis_perp = np.cross(a, b)                     # in the y = 0 plane, ⟂ a, upwards
    t_top = np.cos(psi) * a + np.sin(psi) * axis_perp
    t_bot = np.cos(psi) * a - np.sin(psi) * axis_perp
    ring = [np.cos(psi) * a + np.sin(psi) * (np.cos(s) * axis_perp + np.sin(s) * b)
            for s in np.linspace(0, np.pi, 361)]
    X = np.zeros(((m + 1) * (k + 1), 3))
    fixed = np.zeros(len(X), bool)
    mid = np.array([np.cos(lune), np.sin(lune), 0.0])
    for ids, path in ((idx[:, 0], [north, t_top]), (idx[:, k], [south, t_bot]),
                      (idx[0, :], [north, mid, south]), (idx[m, :], ring)):
        X[ids] = _slerp_path(path, len(ids))
        fixed[ids] = True
    e = np.concatenate([np.stack([idx[:-1, :], idx[1:, :]], -1).reshape(-1, 2),
                        np.stack([idx[:, :-1], idx[:, 1:]], -1).reshape(-1, 2)])
    n = len(X)
    W = sp.coo_matrix((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])),
                      shape=(n, n)).tocsr()
    L = sp.diags(np.asarray(W.sum(axis=1)).ravel()) - W
    free = ~fixed
    A = L[free][:, free].tocsc()
    B = -L[free][:, fixed] @ X[fixed]
    X[free] = spla.spsolve(A, B)
    return X / np.linalg.norm(X, axis=1)[:, None]
