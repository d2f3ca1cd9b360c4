"""The 3-D frame model: rigid nodes with 6 degrees of freedom, one beam element per member.

Degrees of freedom of node i: u_x, u_y, u_z, θ_x, θ_y, θ_z at 6i … 6i + 5 (global axes).
Supports and symmetry planes are linear constraints: at a restrained node the displacement
lies in the orthogonal complement of the restrained directions, so the free coordinates q
map to the nodal ones by u = T q with T orthonormal column by column (T is sparse, one block
per node). Every solver works on Tᵀ K T, the same matrix whatever the engine.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from scmc.errors import SCMCError

from .sections import E_STEEL, G_STEEL, SHEAR_FACTOR, Sections

DOF = 6
AXES = ("ux", "uy", "uz", "rx", "ry", "rz")


@dataclass(frozen=True)
class Restraint:
    """Restrained unit directions at one node: translations (k, 3) and rotations (j, 3)."""

    translations: np.ndarray
    rotations: np.ndarray


@dataclass(frozen=True)
class FrameModel:
    """Nodes (N, 3) and members (M, 2) in metres, sections, orientation, restraints."""

    nodes: np.ndarray
    members: np.ndarray
    vxy: np.ndarray           # (M, 3) a vector of each element's x-y plane (the beam plane)
    sections: Sections
    restraints: dict[int, Restraint]
    E: float = E_STEEL
    G: float = G_STEEL
    shear_factor: float = SHEAR_FACTOR   # G_12 = G_13 = k G in the Timoshenko elements
    labels: dict = field(default_factory=dict)   # names for messages (e.g. the mesh's node ids)

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    @property
    def n_dof(self) -> int:
        return DOF * self.n_nodes

    def lengths(self) -> np.ndarray:
        return np.linalg.norm(self.nodes[self.members[:, 1]] - self.nodes[self.members[:, 0]], axis=1)


def element_axes(model: FrameModel) -> np.ndarray:
    """Rotation matrices (M, 3, 3) whose columns are the element axes x, y, z in global axes:
    x from node 1 to node 2, z = x × v_xy normalised, y = z × x (the convention of pyfe3d)."""
    a, b = model.members[:, 0], model.members[:, 1]
    x = model.nodes[b] - model.nodes[a]
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    z = np.cross(x, model.vxy)
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=2)


def check_model(model: FrameModel) -> None:
    """Refuse what no solver can carry: a zero-length member, an orientation vector along its
    member, a node no member reaches."""
    L = model.lengths()
    scale = float(L.max(initial=0.0))
    if len(L) == 0:
        raise SCMCError("the frame has no members")
    short = np.flatnonzero(L <= 1e-9 * scale)
    if short.size:
        m = int(short[0])
        raise SCMCError(f"member {m} (nodes {model.members[m, 0]}, {model.members[m, 1]}) has "
                        "zero length")
    d = (model.nodes[model.members[:, 1]] - model.nodes[model.members[:, 0]]) / L[:, None]
    v = model.vxy / np.linalg.norm(model.vxy, axis=1, keepdims=True)
    along = np.flatnonzero(np.linalg.norm(np.cross(d, v), axis=1) < 1e-9)
    if along.size:
        raise SCMCError(f"member {int(along[0])}: its beam plane is undefined (the node axis "
                        "runs along the member)")
    reached = np.zeros(model.n_nodes, bool)
    reached[model.members.ravel()] = True
    if not reached.all():
        raise SCMCError(f"node {int(np.flatnonzero(~reached)[0])} belongs to no member")


def _complement(directions: np.ndarray) -> np.ndarray:
    """Orthonormal basis (3, 3 − r) of the complement of the span of ``directions`` (k, 3)."""
    if len(directions) == 0:
        return np.eye(3)
    u, s, _ = np.linalg.svd(np.asarray(directions, float).T)
    rank = int(np.sum(s > 1e-9 * s.max()))
    return u[:, rank:]


def constraint_basis(model: FrameModel) -> sp.csc_matrix:
    """T (6N, n): u = T q maps the free coordinates to the nodal displacements."""
    rows, cols, vals = [], [], []
    counts = np.full(model.n_nodes, DOF)
    blocks: dict[int, list[np.ndarray]] = {}
    for node, r in model.restraints.items():
        blocks[node] = [_complement(r.translations), _complement(r.rotations)]
        counts[node] = blocks[node][0].shape[1] + blocks[node][1].shape[1]
    start = np.concatenate([[0], np.cumsum(counts)])
    plain = np.array([v for v in range(model.n_nodes) if v not in blocks], dtype=int)
    dof = (DOF * plain[:, None] + np.arange(DOF)).ravel()
    rows.append(dof)
    cols.append((start[plain][:, None] + np.arange(DOF)).ravel())
    vals.append(np.ones(dof.size))
    for node, (bt, br) in blocks.items():
        col = start[node]
        for offset, basis in ((0, bt), (3, br)):
            k = basis.shape[1]
            r_idx, c_idx = np.meshgrid(np.arange(3), np.arange(k), indexing="ij")
            rows.append(DOF * node + offset + r_idx.ravel())
            cols.append(col + c_idx.ravel())
            vals.append(basis.ravel())
            col += k
    n = int(start[-1])
    return sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(model.n_dof, n))


def dof_name(model: FrameModel, dof: int) -> str:
    """'node 12 uz' for a global degree of freedom."""
    return f"node {dof // DOF} {AXES[dof % DOF]}"


def uniform_member_load(model: FrameModel, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nodal loads (6N,) equivalent to a uniform load w (M, 3) N/m along every member, and the
    same per member (M, 12) in element axes: the fixed-end forces of a fixed-fixed beam, w L/2
    and ± w L²/12 (exact for the Timoshenko element, whose nodal displacements are then
    exact); the element's end forces are k u − these."""
    R = element_axes(model)
    L = model.lengths()
    wl = np.einsum("mji,mj->mi", R, w)   # local components
    m = wl * L[:, None] ** 2 / 12
    half = wl * L[:, None] / 2
    zero = np.zeros_like(L)
    end1 = np.stack([*half.T, zero, -m[:, 2], m[:, 1]], 1)
    end2 = np.stack([*half.T, zero, m[:, 2], -m[:, 1]], 1)
    local = np.hstack([end1, end2])
    glob = np.einsum("mij,mkj->mki", R, local.reshape(-1, 4, 3)).reshape(-1, 2, DOF)
    f = np.zeros((model.n_nodes, DOF))
    np.add.at(f, model.members[:, 0], glob[:, 0])
    np.add.at(f, model.members[:, 1], glob[:, 1])
    return f.ravel(), local
