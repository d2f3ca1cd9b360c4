"""S-CMC meshes: every scmc-mesh invariant, the layout quality, and O(ε²) convergence."""

import numpy as np
import pytest
from oracles import measured_scale, measured_t, quad_flatness, sphere_gaps

from scmc.routes import Options, UnduloidSpec, generate
from scmc.checks import check_mesh

PATCHES = [(0.3, (16, 16), 0.08, 1.0), (0.3, (12, 8), 0.1, 10.0), (0.2, (30, 10), 0.05, 1.0),
           (0.45, (10, 40), 0.05, 250.0), (0.3, (100, 100), 0.0128, 1.0)]


@pytest.mark.parametrize("neck,cells,step,scale", PATCHES)
@pytest.mark.parametrize("branch", ["plus", "minus"])
def test_every_invariant_holds(neck, cells, step, scale, branch):
    sol = generate(UnduloidSpec(neck, cells, step), Options(scale=scale, sheet=branch))
    mesh = sol.mesh
    report = check_mesh(mesh, tol=1e-9)
    assert report.ok, report.table()
    # the same invariants measured here by other formulas, against the stated t and scale
    L = np.linalg.norm(np.diff(mesh.vertices[mesh.edges], axis=1), axis=2).mean()
    assert quad_flatness(mesh.vertices, mesh.faces).max() < 1e-9 * L
    assert sphere_gaps(mesh).max() < 1e-9 * L
    assert measured_t(mesh, tol=1e-9) == pytest.approx(mesh.t, abs=1e-9)
    assert np.abs(measured_scale(mesh) / scale - 1).max() < 1e-9
    assert sol.layout.closure < 1e-13 and sol.layout.frame_closure < 1e-13
    rho = mesh.sphere_radius / scale
    if branch == "plus":
        assert np.all(rho > 0)
    # ρ+ ρ− = (t² − 1)/4 at every vertex (Prop. 3), read back from both branches.
    other = generate(UnduloidSpec(neck, cells, step), Options(scale=scale, sheet="minus" if branch == "plus" else "plus")).mesh
    prod = rho * other.sphere_radius / scale
    assert np.allclose(prod, (mesh.t - 1) * (mesh.t + 1) / 4, rtol=1e-12, atol=0)


def test_check_detects_a_moved_vertex(unduloid_16):
    mesh, _ = unduloid_16
    X = mesh.vertices.copy()
    X[140] += 1e-6 * np.array([0.3, -0.2, 0.5])
    from dataclasses import replace

    report = check_mesh(replace(mesh, vertices=X))
    assert not report.ok
    failed = {r.name for r in report.rows if not r.ok}
    assert "M faces planar" in failed and "|M_a - M_b| = |rho_a + rho_b|" in failed
    assert all(r.worst >= 0 for r in report.rows if not r.ok)


def test_written_position_is_the_measured_one(unduloid_16):
    mesh, _ = unduloid_16
    from scmc.surfaces.unduloid import Unduloid

    d = Unduloid(0.3).distance(mesh.vertices)
    assert d.max() == pytest.approx(mesh.meta["deviation"]["max"], rel=1e-9)


def test_gauss_map_is_near_unit_and_tangent_cones(unduloid_16):
    mesh, sol = unduloid_16
    # |G| = 1/cos R ≈ 1 (why H ≈ 1) and G lies on the convex side: G · n > 0.
    g = np.linalg.norm(mesh.gauss, axis=1)
    assert np.all(g >= 1) and np.all(g < 1.01)
    assert np.all(np.sum(mesh.gauss * sol.net.normals, axis=1) > 0.999)


@pytest.mark.parametrize("branch", ["plus", "minus"])
def test_second_order_convergence_to_the_smooth_unduloid(branch):
    """Fixed patch, step halved and cells doubled: the deviation falls as O(ε²). M+ follows
    the bulge; M− the neck (the point reflection of the parallel surface f − n)."""
    errs = []
    for k in range(4):
        mesh = generate(UnduloidSpec(0.3, (16 * 2 ** k, 16 * 2 ** k), 0.08 / 2 ** k), Options(sheet=branch)).mesh
        errs.append(mesh.meta["deviation"]["max_over_span"])
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert errs[0] < 1e-3
    assert np.all(np.abs(orders - 2.0) < 0.1), (errs, orders)


def test_generation_is_deterministic():
    a = generate(UnduloidSpec(0.3, (12, 8), 0.1), Options(scale=10)).mesh
    b = generate(UnduloidSpec(0.3, (12, 8), 0.1), Options(scale=10)).mesh
    for name in ("vertices", "gauss", "sphere_radius", "faces", "edges", "family"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
