"""The frame analysis by pyfe3d (Castro, https://github.com/saullocastro/pyfe3d).

pyfe3d's :class:`BeamC` is a 3-D Timoshenko beam with consistent shape functions (Luo 2008)
and a geometric stiffness of the same functions; :func:`pyfe3d.solver.linear_buckling` solves
(K + λ K_G) φ = 0 with verified eigenpairs. This module only feeds it the model: one element
per member, its x-y plane through the beam plane, one :class:`BeamProp` per distinct section.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse as sp

from .model import DOF, FrameModel, constraint_basis
from .reference import factorise, with_load_stiffness


def _properties(model: FrameModel) -> tuple[list, np.ndarray]:
    """One BeamProp per distinct (height, width, share), and each member's index into them."""
    from pyfe3d.beamprop import BeamProp

    s = model.sections
    keys, index = np.unique(np.stack([s.height, s.width, s.share], 1), axis=0, return_inverse=True)
    props = []
    for h, b, share in keys:
        one = type(s)(height=np.array([h]), width=np.array([b]), share=np.array([share]))
        p = BeamProp()
        p.A, p.E, p.G = float(one.area[0]), model.E, model.G
        p.Izz, p.Iyy, p.J = float(one.izz[0]), float(one.iyy[0]), float(one.torsion[0])
        p.G12 = p.G13 = model.shear_factor * model.G
        p.GJ = model.G * float(one.torsion[0])
        p.intrho = 0.0   # masses are not used: self-weight is applied as nodal load
        props.append(p)
    return props, index.ravel()


class Pyfe3dSolver:
    """Statics and linear buckling of a frame with pyfe3d's elements and eigen solver."""

    name = "pyfe3d"

    def __init__(self, model: FrameModel) -> None:
        import pyfe3d

        self.model = model
        self.x = np.ascontiguousarray(model.nodes.ravel(), dtype=float)
        self.props, self.pid = _properties(model)
        size = pyfe3d.BeamCData().KC0_SPARSE_SIZE
        n = len(model.members)
        self.rows = np.zeros(size * n, dtype=pyfe3d.INT)
        self.cols = np.zeros(size * n, dtype=pyfe3d.INT)
        values = np.zeros(size * n)
        probe = pyfe3d.BeamCProbe()
        self.elements = []
        for e, ((a, b), v) in enumerate(zip(model.members, model.vxy)):
            beam = pyfe3d.BeamC(probe)
            beam.init_k_KC0 = beam.init_k_KG = size * e
            beam.n1, beam.n2, beam.c1, beam.c2 = int(a), int(b), DOF * int(a), DOF * int(b)
            beam.update_rotation_matrix(float(v[0]), float(v[1]), float(v[2]), self.x)
            beam.update_probe_xe(self.x)
            beam.update_KC0(self.rows, self.cols, values, self.props[self.pid[e]])
            self.elements.append(beam)
        self.K = sp.csr_matrix((values, (self.rows, self.cols)), shape=(model.n_dof, model.n_dof))
        self.T = constraint_basis(model)
        self.Kr = (self.T.T @ self.K @ self.T).tocsc()
        self.lu = factorise(model, self.Kr, self.T)

    def solve(self, f: np.ndarray) -> np.ndarray:
        """Nodal displacements (6N,) under nodal loads (6N,), by pyfe3d's linear static solve."""
        from pyfe3d.solver import linear_static

        _, cs = linear_static(self.Kr, self.T.T @ f)
        return self.T @ cs[0]

    def geometric(self, u: np.ndarray) -> sp.csr_matrix:
        """K_G (6N, 6N) at the axial forces of the displacements ``u``."""
        rows, cols = np.zeros_like(self.rows), np.zeros_like(self.cols)
        values = np.zeros(len(self.rows))
        u = np.ascontiguousarray(u, dtype=float)
        for e, beam in enumerate(self.elements):
            beam.update_probe_ue(u)
            beam.update_KG(rows, cols, values, self.props[self.pid[e]])
        n = self.model.n_dof
        return sp.csr_matrix((values, (rows, cols)), shape=(n, n))

    def buckling(self, u: np.ndarray, k: int = 4,
                 load_stiffness: sp.spmatrix | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The k smallest positive load factors λ of the load giving ``u``, and their modes;
        ``load_stiffness`` (6N, 6N), scaled with the load, is added to K_G (a follower load)."""
        from pyfe3d.solver import linear_buckling

        KGr = (self.T.T @ with_load_stiffness(self.geometric(u), load_stiffness) @ self.T).tocsc()
        if not np.any(KGr.data):   # no axial force anywhere: nothing to buckle
            return np.zeros(0), np.zeros((self.model.n_dof, 0))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")   # a dense fallback is still a verified answer
            lam, vec = linear_buckling(self.Kr, KGr, num_eigvalues=k, symmetric=True)
        lam = np.real(lam)
        keep = np.flatnonzero(np.isfinite(lam) & (lam > 0))
        return lam[keep], self.T @ np.real(vec[:, keep])

