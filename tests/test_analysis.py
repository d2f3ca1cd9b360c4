"""The frame solvers against closed forms: a cantilever bent about both axes (Timoshenko tip
deflection), an Euler column, a ring under uniform pressure (q_cr = 3EI/R³) and a space truss
(method of joints and virtual work); both the engine (pyfe3d) and the independent assembly."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from fabrication.analysis.engine import Pyfe3dSolver
from fabrication.analysis.model import FrameModel, Restraint, uniform_member_load
from fabrication.analysis.reference import ReferenceSolver, axial_forces, end_forces
from fabrication.analysis.run import check_loaded
from fabrication.analysis.sections import rectangles
from scmc.errors import SCMCError

SOLVERS = (Pyfe3dSolver, ReferenceSolver)
FIXED = Restraint(np.eye(3), np.eye(3))
PINNED = Restraint(np.eye(3), np.zeros((0, 3)))


def cantilever(n: int = 12, length: float = 3.0, h: float = 0.12, b: float = 0.06, **kw) -> FrameModel:
    X = np.zeros((n + 1, 3))
    X[:, 0] = np.linspace(0.0, length, n + 1)
    members = np.stack([np.arange(n), np.arange(1, n + 1)], 1)
    return FrameModel(X, members, np.tile([0.0, 1.0, 0.0], (n, 1)), rectangles(np.full(n, h), b),
                      {0: FIXED}, **kw)


@pytest.mark.parametrize("solver", SOLVERS, ids=lambda s: s.name)
@pytest.mark.parametrize("axis", [1, 2], ids=["strong", "weak"])
def test_cantilever_tip_deflection(solver, axis):
    """δ = P L³/(3 E I) + P L/(k G A), I = b h³/12 (load along the height) or h b³/12."""
    model, P, L = cantilever(), 2.5e3, 3.0
    f = np.zeros(model.n_dof)
    f[6 * 12 + axis] = P
    u = solver(model).solve(f)
    s = model.sections
    inertia = (s.width * s.height ** 3 / 12 if axis == 1 else s.height * s.width ** 3 / 12)[0]
    exact = P * L ** 3 / (3 * model.E * inertia) + P * L / (model.shear_factor * model.G * s.area[0])
    assert u[6 * 12 + axis] == pytest.approx(exact, rel=1e-3)
    # the tip rotation P L²/(2 E I) about the other axis (shear adds none)
    rot = u[6 * 12 + (5 if axis == 1 else 4)]
    assert abs(rot) == pytest.approx(P * L ** 2 / (2 * model.E * inertia), rel=1e-3)


@pytest.mark.parametrize("solver", SOLVERS, ids=lambda s: s.name)
def test_cantilever_under_its_own_weight(solver):
    """Uniform load w along the members (its fixed-end forces at the nodes): tip deflection
    w L⁴/(8 E I) + w L²/(2 k G A), root moment w L²/2 and shear w L from the end forces."""
    model, w, L = cantilever(n=6), 550.0, 3.0
    load = np.zeros((6, 3))
    load[:, 1] = -w
    f, member = uniform_member_load(model, load)
    u = solver(model).solve(f)
    s = model.sections
    exact = w * L ** 4 / (8 * model.E * s.izz[0]) + w * L ** 2 / (2 * model.shear_factor * model.G * s.area[0])
    assert -u[6 * 6 + 1] == pytest.approx(exact, rel=1e-3)
    ends = end_forces(model, u) - member
    assert abs(ends[0, 5]) == pytest.approx(w * L ** 2 / 2, rel=1e-3)
    assert abs(ends[0, 1]) == pytest.approx(w * L, rel=1e-3)
    assert np.abs(ends[-1, 6:]).max() < 1e-6 * w * L   # the free end carries nothing


@pytest.mark.parametrize("solver", SOLVERS, ids=lambda s: s.name)
def test_euler_column(solver):
    """A cantilever column: P_cr = π² E I_min/(4 L²) (shear made negligible)."""
    model = cantilever(n=20, shear_factor=1e9)
    f = np.zeros(model.n_dof)
    f[6 * 20] = -1.0
    s = solver(model)
    lam, modes = s.buckling(s.solve(f), k=2)
    exact = np.pi ** 2 * model.E * model.sections.iyy[0] / (4 * 3.0 ** 2)
    assert lam[0] == pytest.approx(exact, rel=1e-3)
    tip = modes[6 * 20: 6 * 20 + 3, 0]
    assert abs(tip[2]) > 10 * abs(tip[1])   # it buckles about the weak axis: along z


def ring(n: int, R: float = 5.0, h: float = 0.05) -> tuple[FrameModel, np.ndarray, sp.csr_matrix]:
    """A ring of n straight members in the x-y plane, in-plane motion only, statically
    determinate supports; unit external pressure (N/m) and its load stiffness −∂F/∂u."""
    th = 2 * np.pi * np.arange(n) / n
    X = np.stack([R * np.cos(th), R * np.sin(th), 0 * th], 1)
    a = np.arange(n)
    b = (a + 1) % n
    out_of_plane = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    restraints = {i: Restraint(np.array([[0, 0, 1.0]]), out_of_plane) for i in range(n)}
    restraints[0] = restraints[n // 2] = Restraint(np.array([[0, 0, 1.0], [0, 1.0, 0]]), out_of_plane)
    restraints[n // 4] = Restraint(np.array([[0, 0, 1.0], [1.0, 0, 0]]), out_of_plane)
    model = FrameModel(X, np.stack([a, b], 1), np.tile([0, 0, 1.0], (n, 1)),
                       rectangles(np.full(n, h), h), restraints, shear_factor=1e9)
    # pressure q on a chord d = x_b − x_a pushes q J d (J: +90° about z), half to each end
    J = np.array([[0.0, -1.0], [1.0, 0.0]])
    F = np.zeros((n, 6))
    half = 0.5 * (X[b] - X[a])[:, :2] @ J.T
    np.add.at(F[:, :2], a, half)
    np.add.at(F[:, :2], b, half)
    rows, cols, vals = [], [], []
    for i in range(2):
        for j in range(2):
            for node in (a, b):
                for other, sign in ((b, 1.0), (a, -1.0)):
                    rows.append(6 * node + i)
                    cols.append(6 * other + j)
                    vals.append(np.full(n, -sign * 0.5 * J[i, j]))
    KL = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(model.n_dof, model.n_dof))
    return model, F.ravel(), KL


@pytest.mark.parametrize("solver", SOLVERS, ids=lambda s: s.name)
def test_ring_under_pressure(solver):
    """Uniform external pressure on a ring: q_cr = 3 E I/R³ (Timoshenko & Gere §7.2), the
    load staying normal to the ring; fine discretisation (256 members)."""
    model, f, KL = ring(256)
    s = solver(model)
    u = s.solve(f)
    N = axial_forces(model, u)
    assert N == pytest.approx(np.full(256, -5.0), rel=1e-3)   # hoop force q R
    lam, _ = s.buckling(u, k=2, load_stiffness=KL)
    exact = 3 * model.E * model.sections.iyy[0] / 5.0 ** 3
    assert lam[0] == pytest.approx(exact, rel=1e-3)
    assert lam[1] == pytest.approx(exact, rel=1e-3)   # the n = 2 mode, twice (two orientations)


def tripod(height: float = 4.0, radius: float = 3.0, side: float = 0.01) -> FrameModel:
    """Three slender bars from pinned feet on a circle to one apex."""
    th = 2 * np.pi * np.arange(3) / 3
    X = np.vstack([np.stack([radius * np.cos(th), radius * np.sin(th), 0 * th], 1),
                   [[0.0, 0.0, height]]])
    members = np.array([[0, 3], [1, 3], [2, 3]])
    vxy = np.cross(X[3] - X[:3], [0.0, 0.0, 1.0]) + [0.0, 0.0, 1.0]
    return FrameModel(X, members, vxy, rectangles(np.full(3, side), side),
                      {i: PINNED for i in range(3)})


@pytest.mark.parametrize("solver", SOLVERS, ids=lambda s: s.name)
def test_space_truss(solver):
    """Bar forces by the method of joints at the apex (three unknowns, three equations) and
    the apex displacement by virtual work δ_k = Σ N n_k L/(E A): the frame's bending of the
    slender bars is of order (r/L)² ≈ 3e-7 and must not show."""
    model = tripod()
    P = np.array([3.0e3, -1.0e3, -20.0e3])
    f = np.zeros(model.n_dof)
    f[18:21] = P
    s = solver(model)
    u = s.solve(f)
    X = model.nodes
    e = (X[:3] - X[3]) / np.linalg.norm(X[:3] - X[3], axis=1)[:, None]   # apex to feet
    L = np.linalg.norm(X[:3] - X[3], axis=1)
    N = np.linalg.solve(e.T, -P)            # Σ N_i e_i + P = 0, tension positive
    assert axial_forces(model, u) == pytest.approx(N, rel=1e-3)
    EA = model.E * model.sections.area[0]
    unit = np.linalg.solve(e.T, -np.eye(3))   # bar forces of unit apex loads, column k
    delta = (N[:, None] * unit * L[:, None] / EA).sum(axis=0)
    assert u[18:21] == pytest.approx(delta, rel=1e-3)
    # the symmetric closed form: vertical load alone, δ = P L/(3 E A sin²α)
    f[18:21] = [0.0, 0.0, -1.0e4]
    sin = 4.0 / 5.0
    assert s.solve(f)[20] == pytest.approx(-1.0e4 * 5.0 / (3 * EA * sin ** 2), rel=1e-3)


@pytest.mark.parametrize("solver", SOLVERS, ids=lambda s: s.name)
def test_mechanism_is_named(solver):
    """A cantilever with only its end pinned turns about it: refused, naming a node."""
    model = cantilever()
    free_to_turn = FrameModel(model.nodes, model.members, model.vxy, model.sections, {0: PINNED})
    with pytest.raises(SCMCError, match=r"supports leave a mechanism \(free motion at node \d+ [ur][xyz]"):
        solver(free_to_turn)
    with pytest.raises(SCMCError, match="mechanism"):
        solver(FrameModel(model.nodes, model.members, model.vxy, model.sections, {}))


def test_zero_section_and_load_on_nothing():
    with pytest.raises(SCMCError, match="member 2 has a zero section"):
        rectangles(np.array([0.1, 0.1, 0.0]), 0.05)
    model = cantilever()
    s = ReferenceSolver(model)
    f = np.zeros(model.n_dof)
    f[2] = 1e3   # on the clamped node only
    with pytest.raises(SCMCError, match="load case self loads nothing: its load falls on the supports"):
        check_loaded(model, s, "self", f)
    with pytest.raises(SCMCError, match="its load is zero"):
        check_loaded(model, s, "self", np.zeros(model.n_dof))


def test_torsion_constant_of_a_square():
    """J = 0.1406 a⁴ for a square (Timoshenko & Goodier, Theory of Elasticity, §109)."""
    assert rectangles(np.array([0.1]), 0.1).torsion[0] == pytest.approx(0.1406e-4, rel=1e-3)
