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

from scmc.scmc_mesh import METRES_PER_UNIT

from ..style import GLASS_ALPHA, kind_style
from ..tessellation import kind_triangles

if TYPE_CHECKING:
    import trimesh

    from scmc.scmc_mesh import SCMCMesh

    from ..gridshell import Gridshell

# mesh +Z up to glTF +Y up: (x, y, z) -> (x, z, -y)
Z_UP_TO_Y_UP = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """glTF colour factors are linear; the STEP colours are sRGB."""
    c = np.asarray(c, dtype=float)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _material(kind: str):
    from trimesh.visual.material import PBRMaterial

    rgb = srgb_to_linear(kind_style(kind).rgb).tolist()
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
        name = kind_style(kind).mesh_name
        scene.add_geometry(part, node_name=name, geom_name=name, transform=matrix)
    return scene


def write_glb(mesh: SCMCMesh, shell: Gridshell, path: str | os.PathLike) -> int:
    """Write ``gridshell.glb``; returns the number of triangles."""
    scene = gridshell_scene(mesh, shell)
    data = scene.export(file_type="glb")
    with open(path, "wb") as fh:
        fh.write(data)
    return int(sum(len(g.faces) for g in scene.geometry.values()))
