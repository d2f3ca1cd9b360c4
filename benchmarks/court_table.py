"""A half (or quarter) model's parts mirrored into the whole court: multiplicities and part types.

A model that ends on mirror planes (its sliding sides, the boundary's ``planes``) stands for
its orbit under the group of reflections in those planes. For k mutually perpendicular planes
the reflections commute and the group has 2**k elements, one per subset of the planes (x = 0
alone: the model and its mirror image; x = 0 and y = 0: four copies, the two reflections' product
a half turn about z). A part that lies on some of the planes is mapped onto itself by their
reflections, so the whole court holds it 2**(k − j) times for j planes it lies on: a node or a
beam on the mirror side is one part of the court, not two. A panel never lies on a plane; a
panel *across* one (corners on both sides) would overlap its own image, and
:func:`across_planes` counts them so that the table can say there are none.

Part types of the whole court are :func:`fabrication.families.part_types` over the orbit: each
part's prism reflected by every group element that does not fix it. A reflection of coated
glass keeps its coating outside (the underside maps to the underside), so a panel and its
mirror image are one type only if the panel is itself mirror-symmetric within the tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fabrication.families import PartTypes, part_types

PERPENDICULAR_TOL = 1e-9    # |n_i · n_j| of two mirror planes' unit normals


@dataclass(frozen=True)
class Mirrors:
    """k mutually perpendicular mirror planes: a point (k, 3) and a unit normal (k, 3) each."""

    point: np.ndarray
    normal: np.ndarray

    def __post_init__(self) -> None:
        n = self.normal
        if n.shape != self.point.shape or n.ndim != 2 or n.shape[1] != 3:
            raise ValueError(f"mirror planes need (k, 3) points and normals, got {n.shape}")
        gram = np.abs(n @ n.T - np.eye(len(n)))
        if gram.size and gram.max() > PERPENDICULAR_TOL:
            raise ValueError(f"mirror planes must be unit-normal and mutually perpendicular "
                             f"(|n_i . n_j| up to {gram.max():.3g})")

    @property
    def k(self) -> int:
        return len(self.normal)

    @property
    def copies(self) -> int:
        """Elements of the reflection group: copies of the model in the whole court."""
        return 2 ** self.k


def mirrors(point, normal) -> Mirrors:
    """:class:`Mirrors` from points and normals of any non-zero length."""
    n = np.asarray(normal, dtype=float).reshape(-1, 3)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    if np.any(length == 0):
        raise ValueError("a mirror plane has a zero normal")
    return Mirrors(np.asarray(point, dtype=float).reshape(-1, 3), n / length)


def boundary_mirrors(path: str | Path) -> Mirrors:
    """The planes that a boundary file's free runs slide on (the model's mirror planes), as
    the boundary reader (:func:`scmc.read_boundary`) validates them."""
    from scmc import read_boundary

    b = read_boundary(path)
    planes = [b.planes[i] for i in sorted({run.plane for runs in b.free for run in runs})]
    return mirrors([p.point for p in planes], [p.normal for p in planes])


def signed_distance(points: np.ndarray, m: Mirrors) -> np.ndarray:
    """(..., k) signed distance of ``points`` (..., 3) to every plane."""
    return np.einsum("...kj,kj->...k", points[..., None, :] - m.point, m.normal)


def reflect(points: np.ndarray, m: Mirrors, mask: int) -> np.ndarray:
    """``points`` (..., 3) reflected in every plane whose bit is set in ``mask`` (the
    reflections commute, so their order does not matter)."""
    out = np.array(points, dtype=float)
    for i in range(m.k):
        if mask >> i & 1:
            d = (out - m.point[i]) @ m.normal[i]
            out = out - 2 * d[..., None] * m.normal[i]
    return out


def on_planes(parts: list[np.ndarray], m: Mirrors, tol: float) -> np.ndarray:
    """(K, k) bool: every point of part i (its mesh nodes) lies within ``tol`` of plane j."""
    if not parts:
        return np.zeros((0, m.k), dtype=bool)
    return np.array([(np.abs(signed_distance(np.asarray(p, float), m)) <= tol).all(axis=0)
                     for p in parts]).reshape(len(parts), m.k)


def across_planes(parts: list[np.ndarray], m: Mirrors, tol: float) -> np.ndarray:
    """(K,) bool: part i has points more than ``tol`` on both sides of some plane."""
    if not parts:
        return np.zeros(0, dtype=bool)
    out = []
    for p in parts:
        d = signed_distance(np.asarray(p, float), m)
        out.append(bool(((d > tol).any(axis=0) & (d < -tol).any(axis=0)).any()))
    return np.array(out)


def multiplicity(on: np.ndarray) -> np.ndarray:
    """(K,) copies of each part in the whole court: 2**(k − planes it lies on)."""
    on = np.asarray(on, dtype=bool)
    return 2 ** (on.shape[1] - on.sum(axis=1))


def bits(on_row: np.ndarray) -> int:
    """The planes a part lies on as a bit mask."""
    return int(sum(1 << i for i, b in enumerate(on_row) if b))


def orbit(corners: list[np.ndarray], on: np.ndarray, m: Mirrors) -> tuple[list[np.ndarray], np.ndarray]:
    """Every copy of the parts' prisms (``corners``: (2n, 3) each) in the whole court, and the
    part each copy comes from: the group elements whose planes fix the part are left out, one
    copy per coset (the identity always first)."""
    images, source = [], []
    fixed = [bits(row) for row in np.asarray(on, dtype=bool)]
    for g in range(m.copies):
        for i, c in enumerate(corners):
            if g & fixed[i] == 0:
                images.append(reflect(c, m, g))
                source.append(i)
    return images, np.array(source, dtype=int)


def court_types(kind: str, corners: list[np.ndarray], on: np.ndarray, m: Mirrors, tol: float,
                sided: bool = False) -> PartTypes:
    """Part types of the whole court's copies of ``corners`` (same tolerance rules as the
    export's: proper motions only, caps never exchanged when ``sided``)."""
    images, _ = orbit(corners, on, m)
    return part_types(kind, images, tol, sided=sided)


@dataclass(frozen=True)
class Parts:
    """One kind of the exported parts: schedule names, prisms, the mesh nodes each stands on."""

    names: list[str]
    corners: list[np.ndarray]     # (2n, 3) prism corners each
    nodes: list[np.ndarray]       # (j, 3) the mesh nodes that place each part
    seam_ok: np.ndarray           # (K,) bool: may lie on a mirror (its nodes on the boundary)


def exported_parts(mesh, shell) -> dict[str, Parts]:
    """The parts the export writes for ``mesh`` cut at its wires (``shell`` from
    :func:`fabrication.gridshell.build_gridshell` and the cut), by part kind."""
    from fabrication.families import prism_corners
    from fabrication.style import EDGE_BEAM, beam_name, node_name, panel_name

    cut, x = shell.cut, mesh.vertices
    rim = mesh.combinatorics.is_boundary_vertex
    out: dict[str, Parts] = {}
    for fam in (1, 2):
        sel = np.flatnonzero((mesh.family == fam) & cut.beam_kept)
        ends = mesh.edges[sel]
        out[f"beam-{fam}"] = Parts([beam_name(int(e), fam) for e in sel],
                                   list(prism_corners(shell.beams.base[sel], shell.beams.offset[sel])),
                                   list(x[ends]), rim[ends].all(axis=1))
    nodes = np.flatnonzero(cut.node_kept)
    out["node"] = Parts([node_name(int(v)) for v in nodes],
                        [prism_corners(shell.nodes.base[v], shell.nodes.offset[v]) for v in nodes],
                        [x[v][None] for v in nodes], rim[nodes])
    faces = cut.panel_faces
    out["panel"] = Parts([panel_name(int(f)) for f in faces],
                         [prism_corners(b, o) for b, o in zip(cut.glass_base, cut.glass_offset)],
                         [x[mesh.faces[f]] for f in faces], np.ones(len(faces), dtype=bool))
    eb = cut.edge_beams
    out[EDGE_BEAM] = Parts(eb.names, list(prism_corners(eb.base, eb.offset)), list(eb.ends),
                           np.zeros(len(eb.names), dtype=bool))   # along a wire, never a mirror
    return out


def welded_counts(points: np.ndarray, nodes: np.ndarray, edges: np.ndarray, m: Mirrors,
                  radius: float) -> tuple[int, int]:
    """(nodes, edges) of the whole court found without the on-plane rule: every copy of
    ``points`` (V, 3) made, copies closer than ``radius`` welded into one node (a seam node and
    its image), then the distinct nodes among the copies of ``nodes`` (indices) and the distinct
    welded end pairs among the copies of ``edges`` (E, 2)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    v = len(points)
    allpts = np.concatenate([reflect(points, m, g) for g in range(m.copies)])
    pairs = cKDTree(allpts).query_pairs(radius, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(allpts),) * 2)
    label = connected_components(graph, directed=False)[1]
    shift = v * np.arange(m.copies)
    node_labels = label[(np.asarray(nodes)[None, :] + shift[:, None]).ravel()]
    ends = label[(np.asarray(edges)[None, :, :] + shift[:, None, None]).reshape(-1, 2)]
    return len(np.unique(node_labels)), len(np.unique(np.sort(ends, axis=1), axis=0))
