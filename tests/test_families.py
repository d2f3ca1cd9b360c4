"""Part families: congruence types of panels, beams and nodes, checked by an independent alignment."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fabrication.families import gridshell_families, part_types, prism_corners

TOL_MM = 0.1


def _best_fit(ref: np.ndarray, part: np.ndarray, sided: bool, reflect: bool = False) -> float:
    """Smallest largest-corner distance of ``part`` from ``ref`` over the prism's corner
    relabellings, the rotation from scipy's quaternion fit (not the SVD of the code under test);
    ``reflect`` mirrors ``part`` first."""
    n = len(ref) // 2
    if reflect:
        part = part * np.array([-1.0, 1.0, 1.0])
    a = ref - ref.mean(axis=0)
    best = np.inf
    loops = [np.roll(np.arange(n), -k) for k in range(n)]
    loops += [lp[::-1] for lp in loops]
    for loop in loops:
        for swap in ((False,) if sided else (False, True)):
            idx = np.concatenate([loop + n, loop] if swap else [loop, loop + n])
            b = part[idx] - part[idx].mean(axis=0)
            rot, _ = Rotation.align_vectors(a, b)
            best = min(best, float(np.linalg.norm(rot.apply(b) - a, axis=1).max()))
    return best


@pytest.fixture(scope="module")
def families(dome):
    mesh, shell = dome
    return gridshell_families(mesh, shell, TOL_MM)


def _corners(dome, kind: str):
    mesh, shell = dome
    if kind == "panel":
        return prism_corners(shell.glass_base, shell.glass_offset)
    if kind == "node":
        return [prism_corners(b, o) for b, o in zip(shell.nodes.base, shell.nodes.offset)]
    return prism_corners(shell.beams.base, shell.beams.offset)


def test_dome_panels_three_rotations_three_mirrors(families):
    panels = families.kinds["panel"]
    assert panels.n_parts == 384
    # the dome's dihedral symmetry of order 6: 3 rotations give a type, mirrors pair the types
    assert panels.n_types == 128 and set(panels.counts.tolist()) == {3}
    assert panels.n_mirror_classes == 64
    assert all(len(panels.mirror_partners(t)) == 1 for t in range(panels.n_types))


@pytest.mark.parametrize("kind", ["panel", "beam-1", "beam-2", "node"])
def test_members_congruent_within_tolerance(dome, families, kind):
    types = families.kinds[kind]
    corners = _corners(dome, kind)
    tol = TOL_MM * 1e-3  # the dome is in metres
    worst = 0.0
    for t in range(types.n_types):
        members = types.members(t)
        ref = corners[members[0]]
        for i in members[1:]:
            worst = max(worst, _best_fit(ref, corners[i], sided=kind == "panel"))
    assert worst <= tol
    # the families are kept apart, and symmetric copies are exact, not merely within tolerance
    if kind.startswith("beam"):
        assert set(types.index.tolist()) == set(np.flatnonzero(dome[0].family == int(kind[-1])))
    if kind != "node":
        assert worst < 1e-9


def test_mirror_pairs_apart_but_mirror_congruent(dome, families):
    panels = families.kinds["panel"]
    corners = _corners(dome, "panel")
    for t in range(0, panels.n_types, 7):
        (u,) = panels.mirror_partners(t)
        a, b = corners[panels.members(t)[0]], corners[panels.members(u)[0]]
        assert _best_fit(a, b, sided=True) > TOL_MM * 1e-3  # not one type...
        assert _best_fit(a, b, sided=True, reflect=True) < 1e-9   # ...but mirror images


def test_mirror_option_merges_mirror_images(dome):
    panels = gridshell_families(*dome, TOL_MM, mirror=True).kinds["panel"]
    assert panels.n_types == 64 and set(panels.counts.tolist()) == {6}


def test_types_are_distinct(dome, families):
    """No two types are congruent: representatives differ by more than the tolerance."""
    panels = families.kinds["panel"]
    corners = _corners(dome, "panel")
    reps = corners[panels.representative]
    inv = [np.sort(np.linalg.norm(r[:, None] - r[None], axis=-1).ravel()) for r in reps]
    for i in range(len(reps)):
        for j in range(i + 1, len(reps)):
            if np.abs(inv[i] - inv[j]).max() <= 2 * TOL_MM * 1e-3:
                assert _best_fit(reps[i], reps[j], sided=True) > TOL_MM * 1e-3


def _box(rng, size=(1.0, 0.5, 0.1)):
    """A random convex quad prism (corners base then top) with a right extrusion."""
    q = np.array([[0, 0], [size[0], 0.1], [size[0] * 0.9, size[1]], [0.1, size[1] * 1.1]])
    q = q + rng.normal(scale=0.02, size=q.shape)
    base = np.c_[q, np.zeros(4)]
    return prism_corners(base, np.array([0, 0, size[2]]))


def test_synthetic_tolerance_and_handedness():
    rng = np.random.default_rng(3)
    p = _box(rng)
    moved = Rotation.random(random_state=1).apply(p) + [3.0, -2.0, 5.0]
    relabel = moved[[1, 2, 3, 0, 5, 6, 7, 4]]
    near = p + rng.normal(scale=1e-5, size=p.shape)   # ≤ ~0.04 mm
    far = p.copy()
    far[2] += [5e-4, 0, 0]                           # 0.5 mm off at one corner
    mirror = p * [-1.0, 1.0, 1.0]
    parts = [p, moved, relabel, near, far, mirror, p[[4, 5, 6, 7, 0, 1, 2, 3]]]
    sided = part_types("panel", parts, 1e-4, sided=True)
    assert sided.type_of.tolist() == [0, 0, 0, 0, 1, 2, 2]  # turned over = mirrored
    assert sided.mirror_class[0] == sided.mirror_class[2] != sided.mirror_class[1]
    plain = part_types("panel", parts, 1e-4)  # turning it over makes the mirror image
    assert plain.type_of.tolist() == [0, 0, 0, 0, 1, 0, 0]
