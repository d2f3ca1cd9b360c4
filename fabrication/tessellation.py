"""Exact triangulations of the gridshell's prisms, for the glTF file and the rendered pictures.

Every part is a closed prism whose planar faces are triangulated directly: quads (beams,
panels) along an inner diagonal, the star-shaped node sections as a fan from the node axis,
which every corner of the star sees. No OCCT tessellation is involved.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .geometry import oriented, polygon_area_vector, prism_loops, rowdot
from .style import EDGE_BEAM

if TYPE_CHECKING:
    from scmc.scmc_mesh import SCMCMesh

    from .gridshell import Gridshell


def quad_prisms(bases: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (8K, 3) and outward triangles (12K, 3) of K prisms over planar quads.

    Each cap is split along the diagonal 0–2 unless the quad is reflex at corner 1 or 3,
    then along 1–3: either way both triangles lie inside the quad."""
    k = len(bases)
    bases = oriented(bases, offsets)
    points = np.concatenate([bases, bases + offsets[:, None, :]], axis=1)  # (K, 8, 3)
    up = polygon_area_vector(bases)
    d02 = bases[:, 2] - bases[:, 0]
    inside = ((rowdot(np.cross(bases[:, 1] - bases[:, 0], d02), up) > 0)
              & (rowdot(np.cross(d02, bases[:, 3] - bases[:, 0]), up) > 0))
    caps02 = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7]])
    caps13 = np.array([[1, 3, 2], [1, 0, 3], [5, 6, 7], [5, 7, 4]])
    caps = np.where(inside[:, None, None], caps02, caps13)  # (K, 4, 3)
    tris = np.concatenate([caps, np.broadcast_to(_side_triangles(4), (k, 8, 3))], axis=1)
    tris = tris + 8 * np.arange(k)[:, None, None]
    return points.reshape(-1, 3), tris.reshape(-1, 3)


def star_prisms(bases: np.ndarray, offsets: np.ndarray,
                centres: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (K(2n + 2), 3) and outward triangles (4nK, 3) of K prisms over n-gons that are
    star-shaped about ``centres`` (K, 3), a point of each base plane."""
    k, n = bases.shape[:2]
    bases = oriented(bases, offsets)
    top = bases + offsets[:, None, :]
    points = np.concatenate([bases, top, centres[:, None, :], (centres + offsets)[:, None, :]],
                            axis=1)  # (K, 2n + 2, 3)
    i = np.arange(n)
    j = (i + 1) % n
    c0, c1 = np.full(n, 2 * n), np.full(n, 2 * n + 1)
    caps = np.concatenate([np.stack([c0, j, i], 1), np.stack([c1, n + i, n + j], 1)])
    tris = np.concatenate([caps, _side_triangles(n)])
    tris = tris[None] + (2 * n + 2) * np.arange(k)[:, None, None]
    return points.reshape(-1, 3), tris.reshape(-1, 3)


def _side_triangles(n: int) -> np.ndarray:
    """Two outward triangles per side quad (i, i+1, n+i+1, n+i) of a prism loop (prism_loops)."""
    sides = np.array(prism_loops(n)[2:])
    return np.stack([sides[:, [0, 1, 2]], sides[:, [0, 2, 3]]], axis=1).reshape(-1, 3)


def _merge(parts: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """One vertex and triangle array from several, triangle indices shifted accordingly."""
    verts, tris, start = [], [], 0
    for v, t in parts:
        verts.append(v)
        tris.append(t + start)
        start += len(v)
    return np.concatenate(verts), np.concatenate(tris)


def kind_triangles(mesh: SCMCMesh, shell: Gridshell) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(vertices, triangles) per kind (a key of :data:`style.KINDS`, and the edge beam's when
    the gridshell is cut at its wires), in the mesh's units and frame."""
    cut = shell.cut
    out = {}
    beams = shell.beams
    for fam in (1, 2):
        sel = (mesh.family == fam) if cut is None else (mesh.family == fam) & cut.beam_kept
        if sel.any():
            out[f"beam-{fam}"] = quad_prisms(beams.base[sel], beams.offset[sel])
    nodes = shell.nodes
    kept = np.arange(mesh.n_vertices) if cut is None else np.flatnonzero(cut.node_kept)
    out["node"] = polygon_prisms([nodes.base[v] for v in kept], nodes.offset[kept], mesh.vertices[kept])
    if cut is None:
        out["panel"] = quad_prisms(shell.glass_base, shell.glass_offset)
        return out
    # clipped panels are convex: star-shaped about their corners' mean
    out["panel"] = polygon_prisms(cut.glass_base, cut.glass_offset,
                                  np.array([b.mean(axis=0) for b in cut.glass_base]).reshape(-1, 3))
    if len(cut.edge_beams.base):
        out[EDGE_BEAM] = quad_prisms(cut.edge_beams.base, cut.edge_beams.offset)
    return out


def polygon_prisms(bases: list[np.ndarray], offsets: np.ndarray, centres: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`star_prisms` of polygons of any corner counts, batched by count."""
    sizes = np.array([len(b) for b in bases])
    groups = []
    for n in np.unique(sizes):
        sel = np.flatnonzero(sizes == n)
        stack = np.stack([bases[v] for v in sel])
        groups.append(star_prisms(stack, offsets[sel], centres[sel]))
    if not groups:
        return np.zeros((0, 3)), np.zeros((0, 3), int)
    return _merge(groups)
