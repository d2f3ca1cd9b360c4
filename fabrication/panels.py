"""Flat glass panels: every face polygon set back uniformly from its edges.

Every face of an S-CMC mesh is tangential (it has an incircle touching its four edges,
``docs/method.md``, "The S-CMC meshes M±"), so a uniform setback s from all edges is exactly the homothety
about the incircle centre I by (ρ_in − s)/ρ_in (``docs/method.md``, "Glass panels"). With s = half the
joint width, neighbouring panels leave a joint of the full width along every edge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scmc.errors import SCMCError
from scmc.scmc_mesh import METRES_PER_UNIT, SCMCMesh
from scmc.validation import length_for_mesh

from .geometry import polygon_area_vector, rowdot, signed_area, unit

DEFAULT_JOINT_M = 0.02  # glass joint width in metres
# A face whose shortest edge, or whose area, is below this fraction of its longest edge (or of
# its square) is lost to rounding once its corners are expressed in its own plane: one corner
# 1e18 away from the other three leaves their edges at length zero there.
MIN_FACE_RATIO = 1e-8


@dataclass(frozen=True)
class FacePlanes:
    """Per face: unit normal towards the glass side, incircle centre and radius, fit residual."""

    loops: np.ndarray       # (F, 4) vertex indices, counter-clockwise about ``normal``
    normal: np.ndarray      # (F, 3)
    centre: np.ndarray      # (F, 3) incircle centre, in the face plane
    inradius: np.ndarray    # (F,)
    residual: np.ndarray    # (F,) incircle misfit relative to the mean edge length


@dataclass(frozen=True)
class PanelOutline:
    """Flat cut outline of one panel in millimetres, counter-clockwise, seen from outside."""

    name: str
    face: int
    outline_mm: np.ndarray   # (n, 2)
    area_mm2: float
    centre_mm: np.ndarray    # (2,) incircle centre in the outline's coordinates
    inradius_mm: float       # incircle radius of the outline (ρ_in − s)

    @property
    def perimeter_mm(self) -> float:
        return float(np.linalg.norm(np.roll(self.outline_mm, -1, 0) - self.outline_mm, axis=1).sum())

    @property
    def size_mm(self) -> tuple[float, float]:
        ext = self.outline_mm.max(0) - self.outline_mm.min(0)
        return float(ext[0]), float(ext[1])


def face_planes(mesh: SCMCMesh, glass_side: int = 1) -> FacePlanes:
    """Face normals oriented to the glass side (+G for ``glass_side`` = 1) and face incircles.

    The incircle centre I and radius r solve m_i · (I − M_i) = r for the inward edge normals m_i
    of the four edges (least squares in the face plane); the misfit measures tangentiality.
    """
    check_face_shapes(mesh)
    V = mesh.vertices
    loops = mesh.faces.copy()
    P = V[loops]
    area_vec = polygon_area_vector(P)
    towards = glass_side * mesh.gauss[loops].mean(axis=1)
    flip = rowdot(area_vec, towards) < 0
    loops[flip] = loops[flip][:, ::-1]
    P = V[loops]
    N = unit(np.where(flip[:, None], -area_vec, area_vec))
    e1 = unit(P[:, 1] - P[:, 0] - rowdot(P[:, 1] - P[:, 0], N)[:, None] * N)
    e2 = np.cross(N, e1)
    origin = P.mean(axis=1)
    x = np.stack([rowdot(P - origin[:, None], e1[:, None]), rowdot(P - origin[:, None], e2[:, None])], -1)
    dx = np.roll(x, -1, axis=1) - x
    lengths = np.linalg.norm(dx, axis=2)
    inward = np.stack([-dx[..., 1], dx[..., 0]], -1) / lengths[..., None]  # CCW: left normal
    A = np.concatenate([inward, -np.ones(inward.shape[:2] + (1,))], axis=2)
    rhs = rowdot(inward, x)
    sol = np.linalg.solve(np.einsum("fki,fkj->fij", A, A), np.einsum("fki,fk->fi", A, rhs)[..., None])[..., 0]
    resid = np.abs(np.einsum("fki,fi->fk", A, sol) - rhs).max(axis=1) / lengths.mean(axis=1)
    centre = origin + sol[:, :1] * e1 + sol[:, 1:2] * e2
    return FacePlanes(loops=loops, normal=N, centre=centre, inradius=sol[:, 2], residual=resid)


def check_face_shapes(mesh: SCMCMesh) -> None:
    """Refuse, before any plane or incircle is computed, a face too thin or too uneven for
    float64 to carry (a collapsed edge, a corner far away from the others, a flat sliver):
    its plane and incircle would be NaN. Compared without dividing, so no warning can arise.
    Refuse too a face that is not convex (a crossed fold face), by its panel's name."""
    P = mesh.vertices[mesh.faces]
    lengths = np.linalg.norm(np.roll(P, -1, axis=1) - P, axis=2)
    longest = lengths.max(axis=1)
    area = np.linalg.norm(polygon_area_vector(P), axis=1)
    short = lengths.min(axis=1) <= MIN_FACE_RATIO * longest
    # a fold face may come out crossed (a "candy wrapper", type B): its corners turn both ways
    # about the face's best-fit normal, by angles no rounding explains; no glass panel has its shape
    centred = P - P.mean(axis=1, keepdims=True)
    normal = np.linalg.svd(centred)[2][:, -1]
    edges = np.roll(P, -1, axis=1) - P
    turn = np.einsum("fki,fi->fk", np.cross(edges, np.roll(edges, -1, axis=1)), normal)
    crossed = ~short & (turn.min(axis=1) < 0) & (turn.max(axis=1) > 0) \
        & (np.abs(turn).max(axis=1) > MIN_FACE_RATIO * longest ** 2)
    flat = ~crossed & (area <= MIN_FACE_RATIO * longest ** 2)
    if np.any(short | flat):
        f = int(np.flatnonzero(short | flat)[0])
        what = (f"its edges range from {lengths[f].min():.3g} to {longest[f]:.3g} {mesh.units}"
                if short[f] else f"its area {area[f]:.3g} {mesh.units}² is nil against its "
                                 f"longest edge {longest[f]:.3g} {mesh.units}")
        raise SCMCError(f"face {f} is degenerate ({what}): no panel plane can be computed")
    if crossed.any():
        f = int(np.flatnonzero(crossed)[0])
        raise SCMCError(f"panel P{f} is not convex (its corners turn both ways, as a crossed fold "
                        f"face does; {int(crossed.sum())} such face(s)): no glass panel can be cut "
                        "to it")


def setback_polygons(mesh: SCMCMesh, planes: FacePlanes, setback: float) -> np.ndarray:
    """Face polygons (F, 4, 3) set back by ``setback`` from every edge, in the face plane."""
    r = planes.inradius
    if np.any(r <= setback):
        f = int(np.argmin(r - setback))
        raise SCMCError(f"joint {2 * setback:.4g} {mesh.units} is wider than the incircle of "
                        f"panel P{f} (diameter {2 * r[f]:.4g} {mesh.units})")
    P = mesh.vertices[planes.loops]
    P = P - rowdot(P - planes.centre[:, None], planes.normal[:, None])[..., None] * planes.normal[:, None]
    k = (r - setback) / r
    return planes.centre[:, None] + k[:, None, None] * (P - planes.centre[:, None])


def flat_outlines(polys: np.ndarray, planes: FacePlanes, factor: float) -> tuple[np.ndarray, np.ndarray]:
    """2D outlines (F, n, 2) scaled by ``factor``, first edge along +x, bounding box at the origin;
    also the incircle centres (F, 2) in the same coordinates."""
    N = planes.normal
    e1 = unit(polys[:, 1] - polys[:, 0])
    e2 = np.cross(N, e1)
    rel = polys - polys[:, :1]
    xy = np.stack([rowdot(rel, e1[:, None]), rowdot(rel, e2[:, None])], -1) * factor
    c = planes.centre - polys[:, 0]
    cxy = np.stack([rowdot(c, e1), rowdot(c, e2)], -1) * factor
    lo = xy.min(axis=1)
    return xy - lo[:, None], cxy - lo


def panel_outlines(mesh: SCMCMesh, joint: float | None = None) -> list[PanelOutline]:
    """Flat panel outlines in millimetres, one per face, named ``P<face>``.

    ``joint`` is the joint width in the mesh's units (``None``: 0.02 m in those units); each
    outline is the face set back by joint/2 from every edge (homothety about the incircle).
    """
    planes = face_planes(mesh)   # first: a degenerate face is the mesh's fault, not the joint's
    joint = default_joint(mesh.units) if joint is None else joint
    joint = length_for_mesh(joint, "joint width", mesh.vertices, mesh.edges, mesh.units)
    polys = setback_polygons(mesh, planes, joint / 2)
    return outlines_from(mesh, planes, polys, joint)


def default_joint(units: str) -> float:
    """The default joint width expressed in ``units``."""
    return DEFAULT_JOINT_M / METRES_PER_UNIT[units]


def outlines_from(mesh: SCMCMesh, planes: FacePlanes, polys: np.ndarray, joint: float) -> list[PanelOutline]:
    """:class:`PanelOutline` records for set-back polygons already computed."""
    factor = METRES_PER_UNIT[mesh.units] / METRES_PER_UNIT["mm"]
    xy, cxy = flat_outlines(polys, planes, factor)
    areas = signed_area(xy)
    r_mm = (planes.inradius - joint / 2) * factor
    return [PanelOutline(name=f"P{f}", face=f, outline_mm=xy[f], area_mm2=float(areas[f]),
                         centre_mm=cxy[f], inradius_mm=float(r_mm[f]))
            for f in range(mesh.n_faces)]
