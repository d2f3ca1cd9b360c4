"""An independent frame assembly with numpy and scipy, the check of the engine.

Element: the two-node Timoshenko beam of Przemieniecki (*Theory of Matrix Structural Analysis*,
1968, §5.6), exact for a prismatic member loaded at its ends, with the shear parameter
Φ = 12 E I/(k G A L²) of each bending plane; Saint-Venant torsion G J/L. The geometric stiffness
is the Hessian of ½ ∫ N (v'² + w'²) dx at the axial force N of the linear solution, integrated
by Gauss–Legendre quadrature over the element's own shape functions (the homogeneous solutions
of the Timoshenko equations, Luo 2008). All elements at once: (M, 12, 12) arrays, rotated to
global axes and summed into one sparse matrix.

Linear buckling solves (K + λ K_G) φ = 0 for the smallest positive λ, as the largest positive
eigenvalues μ = 1/λ of −K_G φ = μ K φ (K positive definite once supported).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from scmc.errors import SCMCError

from .model import DOF, FrameModel, constraint_basis, dof_name, element_axes

_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(3)   # exact for the quartic integrand


def shear_parameters(model: FrameModel) -> tuple[np.ndarray, np.ndarray]:
    """Φ_y = 12 E I_zz/(k G A L²) (bending in x-y) and Φ_z = 12 E I_yy/(k G A L²)."""
    s, L = model.sections, model.lengths()
    kga = model.shear_factor * model.G * s.area * L ** 2
    return 12 * model.E * s.izz / kga, 12 * model.E * s.iyy / kga


def _bending_block(EI: np.ndarray, L: np.ndarray, phi: np.ndarray, sign: float) -> np.ndarray:
    """(M, 4, 4) Timoshenko bending stiffness on (v1, θ1, v2, θ2); ``sign`` −1 for the x-z plane
    where θ_y = −w' (right-handed axes)."""
    c = EI / ((1 + phi) * L ** 3)
    s6 = sign * 6 * L
    k = np.empty((len(L), 4, 4))
    k[:, 0] = np.stack([12 + 0 * L, s6, -12 + 0 * L, s6], -1)
    k[:, 1] = np.stack([s6, (4 + phi) * L ** 2, -s6, (2 - phi) * L ** 2], -1)
    k[:, 2] = -k[:, 0]
    k[:, 3] = np.stack([s6, (2 - phi) * L ** 2, -s6, (4 + phi) * L ** 2], -1)
    return c[:, None, None] * k


def local_stiffness(model: FrameModel) -> np.ndarray:
    """Element stiffness matrices (M, 12, 12) in element axes."""
    s, L = model.sections, model.lengths()
    phi_y, phi_z = shear_parameters(model)
    k = np.zeros((len(L), 12, 12))
    ea, gj = model.E * s.area / L, model.G * s.torsion / L
    for (i, j), sign in (((0, 6), 1.0), ((3, 9), 1.0)):
        val = ea if i == 0 else gj
        k[:, i, i] = k[:, j, j] = val
        k[:, i, j] = k[:, j, i] = -val
    iv = np.array([1, 5, 7, 11])     # v1, θz1, v2, θz2
    iw = np.array([2, 4, 8, 10])     # w1, θy1, w2, θy2
    k[:, iv[:, None], iv] = _bending_block(model.E * s.izz, L, phi_y, 1.0)
    k[:, iw[:, None], iw] = _bending_block(model.E * s.iyy, L, phi_z, -1.0)
    return k


def _slopes(L: np.ndarray, phi: np.ndarray, xi: float) -> np.ndarray:
    """(M, 4) slopes dv/dx of the four Timoshenko shape functions at ξ = x/L (α = −Φ)."""
    a = -phi
    b = 1 / (1 - a)
    return np.stack([b * (6 * xi ** 2 - 6 * xi + a) / L,
                     b * (3 * xi ** 2 + (a - 4) * xi + 1 - a / 2),
                     b * (-6 * xi ** 2 + 6 * xi - a) / L,
                     b * (3 * xi ** 2 - (a + 2) * xi + a / 2)], -1)


def local_geometric(model: FrameModel, axial: np.ndarray) -> np.ndarray:
    """Element geometric stiffness (M, 12, 12) in element axes for axial forces N (M,)."""
    L = model.lengths()
    phi_y, phi_z = shear_parameters(model)
    kg = np.zeros((len(L), 12, 12))
    iv = np.array([1, 5, 7, 11])
    iw = np.array([2, 4, 8, 10])
    flip = np.array([1.0, -1.0, 1.0, -1.0])   # w uses the v functions with θz → −θy
    for x, w in zip(0.5 * (_GAUSS_X + 1), 0.5 * _GAUSS_W):
        sv, sw = _slopes(L, phi_y, x), _slopes(L, phi_z, x) * flip
        f = (w * axial * L)[:, None, None]
        kg[:, iv[:, None], iv] += f * sv[:, :, None] * sv[:, None, :]
        kg[:, iw[:, None], iw] += f * sw[:, :, None] * sw[:, None, :]
    return kg


def _block_rotation(R: np.ndarray) -> np.ndarray:
    """(M, 12, 12) block diagonal of four copies of R (columns: element axes)."""
    T = np.zeros((len(R), 12, 12))
    for i in range(4):
        T[:, 3 * i:3 * i + 3, 3 * i:3 * i + 3] = R
    return T


def assemble(model: FrameModel, local: np.ndarray) -> sp.csr_matrix:
    """Global sparse matrix (6N, 6N) of element matrices given in element axes."""
    T = _block_rotation(element_axes(model))
    ke = np.einsum("mij,mjk,mlk->mil", T, local, T)
    dofs = (DOF * model.members[:, :, None] + np.arange(DOF)).reshape(-1, 12)
    rows = np.broadcast_to(dofs[:, :, None], ke.shape).ravel()
    cols = np.broadcast_to(dofs[:, None, :], ke.shape).ravel()
    return sp.csr_matrix((ke.ravel(), (rows, cols)), shape=(model.n_dof, model.n_dof))


def local_displacements(model: FrameModel, u: np.ndarray) -> np.ndarray:
    """Element end displacements (M, 12) in element axes from the nodal ones (6N,)."""
    R = element_axes(model)
    ue = u.reshape(-1, DOF)[model.members].reshape(-1, 4, 3)   # (M, [t1, r1, t2, r2], 3)
    return np.einsum("mji,mkj->mki", R, ue).reshape(-1, 12)


def end_forces(model: FrameModel, u: np.ndarray) -> np.ndarray:
    """Element end forces (M, 12) in element axes: k_e u_e (N, V_y, V_z, T, M_y, M_z per end)."""
    return np.einsum("mij,mj->mi", local_stiffness(model), local_displacements(model, u))


def axial_forces(model: FrameModel, u: np.ndarray) -> np.ndarray:
    """Axial force N = E A (u₂ − u₁)/L, tension positive."""
    ue = local_displacements(model, u)
    s = model.sections
    return model.E * s.area * (ue[:, 6] - ue[:, 0]) / model.lengths()


class ReferenceSolver:
    """Statics and linear buckling of a frame with the assembly above."""

    name = "scipy"

    def __init__(self, model: FrameModel) -> None:
        self.model = model
        self.T = constraint_basis(model)
        self.K = assemble(model, local_stiffness(model))
        self.Kr = (self.T.T @ self.K @ self.T).tocsc()
        self.lu = factorise(model, self.Kr, self.T)

    def solve(self, f: np.ndarray) -> np.ndarray:
        """Nodal displacements (6N,) under nodal loads (6N,)."""
        return self.T @ self.lu.solve(self.T.T @ f)

    def geometric(self, u: np.ndarray) -> sp.csr_matrix:
        return assemble(self.model, local_geometric(self.model, axial_forces(self.model, u)))

    def buckling(self, u: np.ndarray, k: int = 4,
                 load_stiffness: sp.spmatrix | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The k smallest positive load factors λ of the load giving ``u``, and their modes;
        ``load_stiffness`` (6N, 6N), scaled with the load, is added to K_G (a follower load) (6N, k)."""
        KGr = (self.T.T @ with_load_stiffness(self.geometric(u), load_stiffness) @ self.T).tocsc()
        if not np.any(KGr.data):   # no axial force anywhere: nothing to buckle
            return np.zeros(0), np.zeros((self.model.n_dof, 0))
        k = min(k, self.Kr.shape[0] - 2)
        Kinv = spla.LinearOperator(self.Kr.shape, matvec=self.lu.solve, dtype=float)
        mu, vec = spla.eigsh(-KGr, k=k, M=self.Kr, Minv=Kinv, which="LA", tol=1e-10,
                             v0=np.ones(self.Kr.shape[0]))   # deterministic start
        keep = mu > 1e-12 * max(np.abs(mu).max(initial=0.0), 1e-300)
        order = np.argsort(-mu[keep])
        return 1 / mu[keep][order], self.T @ vec[:, keep][:, order]


def factorise(model: FrameModel, Kr: sp.csc_matrix, T: sp.csc_matrix):
    """LU of the supported stiffness; a (near) zero pivot is a mechanism, named by its node."""
    if Kr.shape[0] == 0:
        raise SCMCError("every degree of freedom is restrained: nothing to analyse")
    diag = np.abs(Kr.diagonal())
    zero = np.flatnonzero(diag <= 1e-300)
    if zero.size:
        raise SCMCError(f"supports leave a mechanism: no stiffness at {dof_name(model, _dof_of(T, int(zero[0])))}")
    lu = _splu(Kr)
    if lu is None:   # exactly singular: a slightly shifted matrix shows where
        lu = _splu(Kr + sp.diags(1e-13 * diag).tocsc())
        if lu is None:
            raise SCMCError("supports leave a mechanism: the stiffness matrix is singular")
    original = np.argsort(lu.perm_c)   # column perm_c[i] of the factors is column i of Kr
    piv = np.abs(lu.U.diagonal()) / diag[original]
    if piv.min() < 1e-8:   # a mechanism leaves round-off (1e-11 here), a real frame 1e-4 or more
        j = int(original[np.argmin(piv)])
        raise SCMCError(f"supports leave a mechanism (free motion at {dof_name(model, _dof_of(T, j))}, "
                        f"pivot {piv.min():.1e}): restrain more nodes (or use less slender sections)")
    return lu


def _splu(A: sp.csc_matrix):
    """LU in symmetric mode (pivots on the diagonal, so a pivot measures the stiffness left
    there), or None when SuperLU finds the matrix exactly singular."""
    try:
        return spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                         options={"SymmetricMode": True})
    except RuntimeError:
        return None


def _dof_of(T: sp.csc_matrix, col: int) -> int:
    """The global degree of freedom a free coordinate moves most."""
    c = T[:, col].toarray().ravel()
    return int(np.argmax(np.abs(c)))


def with_load_stiffness(KG: sp.spmatrix, load_stiffness: sp.spmatrix | None) -> sp.spmatrix:
    """K_G plus the load stiffness −∂F/∂u of a follower load, when there is one."""
    return KG if load_stiffness is None else KG + load_stiffness
