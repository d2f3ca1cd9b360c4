"""Binary glTF (``gridshell.glb``) of the gridshell, built with trimesh from the prism corners.

One named mesh per kind: ``beams-F1`` and ``beams-F2`` (one colour per beam family), ``nodes``
and ``panels`` (translucent glass). Every part is a closed prism whose planar faces are
triangulated directly: quads (beams, panels) along an inner diagonal, the star-shaped node
sections as a fan from the node axis, which every corner of the star sees. No OCCT
tessellation is involved, so the triangles are exact up to the file's 32-bit floats.

glTF is metres and +Y up: the vertices are stored in metres relative to the centre of the
gridshell's bounding box (so the 32-bit floats keep ~1e-7 of the span), and each mesh node's
4 × 4 matrix (JSON, full double precision) moves them back and turns the mesh's +Z up into +Y.
No normals are written: viewers then shade every triangle flat, as the planar faces are.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import numpy as np

from scmc.model import METRES_PER_UNIT

from ..geometry import oriented, polygon_area_vector, prism_loops, rowdot
from ..style import GLASS_ALPHA, KINDS

if TYPE_CHECKING:
    import trimesh

    from scmc.model import SCMCMesh

    from ..gridshell import Gridshell

# mesh +Z up to glTF +Y up: (x, y, z) -> (x, z, -y)
Z_UP_TO_Y_UP = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])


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
    """(vertices, triangles) per kind (a key of :data:`style.KINDS`), in the mesh's units and frame."""
    out = {}
    beams = shell.beams
    for fam in (1, 2):
        sel = mesh.family == fam
        if sel.any():
            out[f"beam-{fam}"] = quad_prisms(beams.base[sel], beams.offset[sel])
    nodes = shell.nodes
    sizes = np.array([len(b) for b in nodes.base])
    groups = []
    for n in np.unique(sizes):
        sel = np.flatnonzero(sizes == n)
        stack = np.stack([nodes.base[v] for v in sel])
        groups.append(star_prisms(stack, nodes.offset[sel], mesh.vertices[sel]))
    out["node"] = _merge(groups)
    out["panel"] = quad_prisms(shell.glass_base, shell.glass_offset)
    return out


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """glTF colour factors are linear; the STEP colours are sRGB."""
    c = np.asarray(c, dtype=float)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _material(kind: str):
    from trimesh.visual.material import PBRMaterial

    rgb = srgb_to_linear(KINDS[kind].rgb).tolist()
    if kind == "panel":
        return PBRMaterial(name="glass", baseColorFactor=rgb + [GLASS_ALPHA], metallicFactor=0.0,
                           roughnessFactor=0.1, alphaMode="BLEND", doubleSided=True)
    return PBRMaterial(name=f"steel-{kind}", baseColorFactor=rgb + [1.0], metallicFactor=0.3,
                       roughnessFactor=0.6)


def gridshell_scene(mesh: SCMCMesh, shell: Gridshell) -> trimesh.Scene:
    """trimesh Scene: one mesh node per kind, vertices in metres about the gridshell's centre."""
    import trimesh
    from trimesh.visual import TextureVisuals

    scale = METRES_PER_UNIT[mesh.units]
    kinds = kind_triangles(mesh, shell)
    lo = np.min([v.min(axis=0) for v, _ in kinds.values()], axis=0)
    hi = np.max([v.max(axis=0) for v, _ in kinds.values()], axis=0)
    centre = 0.5 * (lo + hi) * scale
    matrix = np.eye(4)
    matrix[:3, :3] = Z_UP_TO_Y_UP
    matrix[:3, 3] = Z_UP_TO_Y_UP @ centre
    scene = trimesh.Scene()
    for kind, (verts, tris) in kinds.items():
        part = trimesh.Trimesh(verts * scale - centre, tris, process=False, validate=False,
                               visual=TextureVisuals(material=_material(kind)))
        name = KINDS[kind].mesh_name
        scene.add_geometry(part, node_name=name, geom_name=name, transform=matrix)
    return scene


def write_glb(mesh: SCMCMesh, shell: Gridshell, path: str | os.PathLike) -> int:
    """Write ``gridshell.glb``; returns the number of triangles."""
    scene = gridshell_scene(mesh, shell)
    data = scene.export(file_type="glb")
    with open(path, "wb") as fh:
        fh.write(data)
    return int(sum(len(g.faces) for g in scene.geometry.values()))
