"""The frame of an S-CMC gridshell: its beams, its supports and its loads, in SI units.

Geometry after ``docs/method.md``, "Orthotropic edge offset": the beam of edge (v, w) fills the
planar quad between M and M − hG, its edge lines at distance H = h (family 1) or t·h (family 2).
The offset M − (h/2)G is parallel to M and its edge lines lie at H/2 from those of M, so its
edges are the beams' centroidal axes: the frame's nodes are the mid-points of the node axes,
M_v − (h/2)G_v, and every element's x-y plane is its beam plane (it contains G_v + G_w).

Loads (N): steel self-weight ρ g A per metre along every member (its fixed-end forces at the
nodes, its span bending in the members' end forces); as nodal forces, glass ρ_g g d A_p per
panel (set-back outline area A_p, :func:`fabrication.panels.panel_outlines`), a quarter to each
corner; snow s per square metre of plan, a quarter of each face's plan area to each corner.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scmc.errors import SCMCError
from scmc.scmc_mesh import METRES_PER_UNIT, SCMCMesh
from scmc.validation import length_for_mesh, read_text

from ..geometry import polygon_area_vector
from ..panels import panel_outlines
from ..schedule import GLASS_DENSITY
from .model import DOF, FrameModel, Restraint, uniform_member_load
from .sections import GRAVITY, RHO_STEEL, rectangles

SUPPORT_KINDS = ("wires", "planes")
PINNED = Restraint(np.eye(3), np.zeros((0, 3)))


@dataclass(frozen=True)
class GridshellSizes:
    """Member and glass sizes in metres."""

    height: float = 0.12          # h: family-1 beams; family 2 gets t·h
    width: float = 0.06           # b
    glass_thickness: float = 0.012
    joint: float = 0.02
    edge_beam_height: float | None = None   # the edge beam along a fixed wire; None: height
    edge_beam_width: float | None = None    # None: width


def check_sizes(mesh: SCMCMesh, sizes: GridshellSizes) -> None:
    """Sizes the mesh can carry (:func:`scmc.validation.length_for_mesh`, as for the export)."""
    m = METRES_PER_UNIT[mesh.units]
    for name in ("height", "width", "glass_thickness", "edge_beam_height", "edge_beam_width"):
        option = "--" + name.replace("_", "-") if name.startswith("edge") else \
            "--beam-" + name if name != "glass_thickness" else "--glass-thickness"
        if getattr(sizes, name) is not None:
            length_for_mesh(getattr(sizes, name) / m, option, mesh.vertices, mesh.edges, mesh.units)


def gridshell_frame(mesh: SCMCMesh, sizes: GridshellSizes, supports: str = "wires") -> FrameModel:
    """The frame model of ``mesh`` (any units) in metres, with the named supports."""
    check_sizes(mesh, sizes)
    m = METRES_PER_UNIT[mesh.units]
    h = sizes.height
    H = np.where(mesh.family == 1, h, mesh.t * h)
    nodes = mesh.vertices * m - 0.5 * h * mesh.gauss
    a, b = mesh.edges[:, 0], mesh.edges[:, 1]
    planes = mirror_planes(mesh)
    on = [on_plane(mesh.vertices, n, d, plane_tol(mesh)) for n, d in planes]
    share = np.prod([np.where(o[a] & o[b], 0.5, 1.0) for o in on], axis=0) if on else 1.0
    restraints = support_restraints(mesh, supports, cut_nodes(mesh, on))
    restraints = mirror_restraints(restraints, planes, on)
    return FrameModel(nodes=nodes, members=np.asarray(mesh.edges), vxy=mesh.gauss[a] + mesh.gauss[b],
                      sections=rectangles(H, sizes.width, share), restraints=restraints)


def plane_tol(mesh: SCMCMesh) -> float:
    """How far from a plane (1e-6 of the mesh's extent) a node still lies on it."""
    return 1e-6 * float(np.ptp(mesh.vertices, axis=0).max())


def mirror_planes(mesh: SCMCMesh) -> list[tuple[np.ndarray, float]]:
    """Unit normal and offset of each plane in ``meta.mirror_planes`` ({normal, offset})."""
    out = []
    for k, plane in enumerate(mesh.meta.get("mirror_planes", [])):
        try:
            n = np.asarray(plane["normal"], float).reshape(3)
            d = float(plane["offset"])
        except (KeyError, TypeError, ValueError):
            raise SCMCError(f"meta.mirror_planes[{k}] is not {{normal: [x, y, z], offset: d}}") from None
        if not (np.all(np.isfinite(n)) and np.linalg.norm(n) > 0 and np.isfinite(d)):
            raise SCMCError(f"meta.mirror_planes[{k}] has no direction")
        out.append((n / np.linalg.norm(n), d))
    return out


def cut_nodes(mesh: SCMCMesh, on: list[np.ndarray]) -> np.ndarray:
    """Boundary nodes that lie on a mirror plane where the mesh was cut: all their boundary
    edges run in that plane, so they continue into the mirrored part and carry no support."""
    cut = np.zeros(mesh.n_vertices, bool)
    q = mesh.combinatorics
    e = mesh.edges[np.asarray(q.is_boundary_edge)]
    for o in on:
        leaves = np.zeros(mesh.n_vertices, bool)
        out = ~(o[e[:, 0]] & o[e[:, 1]])
        leaves[e[out].ravel()] = True
        cut |= o & np.asarray(q.is_boundary_vertex) & ~leaves
    return cut


def on_plane(X: np.ndarray, normal: np.ndarray, offset: float, tol: float) -> np.ndarray:
    return np.abs(X @ normal - offset) <= tol


def support_restraints(mesh: SCMCMesh, supports: str, cut: np.ndarray) -> dict[int, Restraint]:
    """``wires``: every boundary node pinned. ``planes``: boundary nodes on the lowest horizontal
    plane (the ground) pinned, those on an end plane of the mesh (``meta.end_planes``) sliding in
    it. ``nodes:FILE``: the nodes and directions a CSV file lists (see :func:`read_support_file`).
    Nodes of a mirror cut (``cut``) are left to the symmetry conditions."""
    if supports.startswith("nodes:"):
        if not supports[6:]:
            raise SCMCError("--supports nodes:FILE needs the supports file after 'nodes:'")
        return read_support_file(Path(supports[6:]), mesh.n_vertices)
    if supports not in SUPPORT_KINDS:
        raise SCMCError(f"unknown supports {supports!r}: expected wires, planes or nodes:FILE")
    boundary = np.flatnonzero(np.asarray(mesh.combinatorics.is_boundary_vertex) & ~cut)
    if boundary.size == 0:
        raise SCMCError("the mesh has no boundary: give the supports with --supports nodes:FILE")
    if supports == "wires":
        return {int(v): PINNED for v in boundary}
    X, tol = mesh.vertices, plane_tol(mesh)
    ground = boundary[np.abs(X[boundary, 2] - X[boundary, 2].min()) <= tol]
    out = {int(v): PINNED for v in ground}
    for plane in mesh.meta.get("end_planes", []):
        n = np.asarray(plane["normal"], float)
        n /= np.linalg.norm(n)
        for v in boundary[on_plane(X[boundary], n, float(plane["offset"]), tol)]:
            out.setdefault(int(v), Restraint(n[None, :], np.zeros((0, 3))))
    return out


def mirror_restraints(restraints: dict[int, Restraint], planes: list[tuple[np.ndarray, float]],
                      on: list[np.ndarray]) -> dict[int, Restraint]:
    """Symmetry about each mirror plane: a node on it keeps u·n = 0 and turns only about n
    (under the reflection a displacement's normal part and a rotation's tangential part change
    sign, so in a symmetric state they vanish on the plane)."""
    out = dict(restraints)
    for (n, _), o in zip(planes, on):
        tangent = np.linalg.svd(n[None, :])[2][1:]
        for v in np.flatnonzero(o):
            old = out.get(int(v), Restraint(np.zeros((0, 3)), np.zeros((0, 3))))
            out[int(v)] = Restraint(np.vstack([old.translations, n]), np.vstack([old.rotations, tangent]))
    return out


def read_support_file(path: Path, n_nodes: int) -> dict[int, Restraint]:
    """CSV lines ``node,DIRS`` (a header line ``node,...`` is skipped); DIRS is ``pinned``
    (translations), ``fixed`` (all six) or letters among ``xyz`` (translations) and ``XYZ``
    (rotations), e.g. ``12,xyz`` or ``40,zXY``."""
    lines = read_text(path, "supports file").splitlines()
    eye, out = np.eye(3), {}
    for k, line in enumerate(lines, 1):
        cells = [c.strip() for c in line.split(",")]
        if not line.strip() or (k == 1 and cells[0].lower() == "node"):
            continue
        dirs = {"pinned": "xyz", "fixed": "xyzXYZ"}.get(cells[-1].lower(), cells[-1])
        if len(cells) != 2 or not cells[0].isdigit() or not dirs or set(dirs) - set("xyzXYZ"):
            raise SCMCError(f"{path}:{k}: expected 'node,DIRS' (DIRS: pinned, fixed or letters "
                            f"of xyzXYZ), got {line.strip()!r}")
        node = int(cells[0])
        if node >= n_nodes:
            raise SCMCError(f"{path}:{k}: node {node} is not in the mesh ({n_nodes} nodes)")
        out[node] = Restraint(eye[["xyz".index(c) for c in dirs if c in "xyz"]],
                              eye[["XYZ".index(c) for c in dirs if c in "XYZ"]])
    if not out:
        raise SCMCError(f"supports file {path} names no node")
    return out


def steel_weight(model: FrameModel) -> tuple[np.ndarray, np.ndarray]:
    """The beams' own weight ρ g A per metre along each member: nodal loads (6N,) and the
    members' fixed-end forces (M, 12) (:func:`.model.uniform_member_load`)."""
    w = np.zeros((len(model.members), 3))
    w[:, 2] = -RHO_STEEL * GRAVITY * model.sections.area
    return uniform_member_load(model, w)


def _to_corners(mesh: SCMCMesh, per_face: np.ndarray) -> np.ndarray:
    """Vertical nodal loads (6N,): a quarter of each face's downward force to each corner."""
    f = np.zeros((mesh.n_vertices, DOF))
    np.add.at(f[:, 2], mesh.faces.ravel(), -np.repeat(per_face / 4, 4))
    return f.ravel()


def glass_weight(mesh: SCMCMesh, sizes: GridshellSizes) -> np.ndarray:
    """Nodal loads (6N,) of the glass panels' weight."""
    m = METRES_PER_UNIT[mesh.units]
    outlines = panel_outlines(mesh, sizes.joint / m)
    area = np.array([p.area_mm2 for p in outlines]) * 1e-6
    return _to_corners(mesh, GLASS_DENSITY * GRAVITY * sizes.glass_thickness * area)


def plan_areas(mesh: SCMCMesh) -> np.ndarray:
    """Plan (horizontal projection) area of every face in m²."""
    m = METRES_PER_UNIT[mesh.units]
    return np.abs(polygon_area_vector(mesh.vertices[mesh.faces] * m)[:, 2])


def snow_load(mesh: SCMCMesh, s_kn: float, half: bool = False) -> np.ndarray:
    """Nodal loads (6N,) of snow s (kN/m² of plan) on every face, or, with ``half``, on the
    faces whose centroid lies on the side x ≥ x̄ of the plan (x̄ the middle of its extent)."""
    area = plan_areas(mesh)
    if half:
        cx = mesh.vertices[mesh.faces][:, :, 0].mean(axis=1)
        x = mesh.vertices[:, 0]
        area = np.where(cx >= 0.5 * (x.min() + x.max()), area, 0.0)
    return _to_corners(mesh, 1e3 * s_kn * area)
