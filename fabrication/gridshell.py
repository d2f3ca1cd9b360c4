"""The gridshell model: every beam, node connector and glass panel of an S-CMC mesh as a prism.

``build_gridshell`` derives the member sizes (:mod:`fabrication.geometry`), the beam and node
prisms and the glass panels (:mod:`fabrication.panels`) lifted clear of all steel; the writers
(:mod:`fabrication.writers`) read this model, never each other.

Side convention (``docs/method.md``, "Orthotropic edge offset"): G points to the convex side of
M+, so the glass goes on the +G side and the beams inside, between M and M − hG; the edge-line
distances are the same h and t·h as for M + hG.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, fields, replace

import numpy as np

from scmc.clipping import Clipping, WireSet, clip_at_wires
from scmc.errors import SCMCError
from scmc.scmc_mesh import SCMCMesh
from scmc.validation import length_for_mesh

from .cut import WireCut, wire_cut
from .geometry import (BeamSet, NodeSet, Sizes, beam_prisms, connector_sizes, node_prisms, oriented,
                       rowdot, vertex_solid_points)
from .panels import FacePlanes, PanelOutline, face_planes, outlines_from, setback_polygons
from .style import EDGE_BEAM, beam_kind, beam_name, node_name, panel_name


@dataclass(frozen=True)
class SectionSizes:
    """The sizes an export is built for, in the mesh's units: beam section height h (family 2
    takes t·h) and width b, the glass joint, the glass thickness and the clear gap between
    steel and glass."""

    beam_height: float
    beam_width: float
    joint: float
    glass_thickness: float
    glass_gap: float

    def items(self) -> list[tuple[str, float]]:
        """(name, size) of every size, in the order above."""
        return [(f.name, getattr(self, f.name)) for f in fields(self)]


@dataclass(frozen=True)
class Gridshell:
    """All parts as prisms (mesh units), before any B-rep is made; for a mesh cut at its
    fixed wires, ``cut`` says which parts are kept and holds the clipped panels and the edge
    beams (the arrays below keep one entry per edge, node and face; the beams' are cut)."""

    sizes: Sizes
    beams: BeamSet
    nodes: NodeSet
    planes: FacePlanes
    panel_polys: np.ndarray     # (F, 4, 3) set-back outlines in the face planes
    glass_base: np.ndarray      # (F, 4, 3) underside of the glass
    glass_offset: np.ndarray    # (F, 3)
    glass_setback: float        # distance of the glass underside from the face planes
    outlines: list[PanelOutline]
    cut: WireCut | None = None  # the parts cut at the fixed wires (None: a mesh without wires)


def build_gridshell(mesh: SCMCMesh, sizes: SectionSizes, force: bool = False,
                    connected: np.ndarray | None = None) -> Gridshell:
    """Every beam, node and panel prism for the resolved sizes (mesh units); ``connected``:
    the edges whose beams run between two connectors (:func:`fabrication.geometry.beam_prisms`).

    Faces must be tangential (S-CMC); with ``force`` a misfit is tolerated and the panels use
    the least-squares incircle. Sizes the mesh cannot carry (beyond its extent, below 1e-6
    of its edges) are refused before any prism is formed."""
    given = replace(sizes, **{k: length_for_mesh(v, k.replace("_", " "), mesh.vertices, mesh.edges,
                                                  mesh.units) for k, v in sizes.items()})
    connector = connector_sizes(mesh, given.beam_height, given.beam_width, side=-1)
    beams = beam_prisms(mesh, connector, connected)
    nodes = node_prisms(mesh, connector)
    planes = face_planes(mesh, glass_side=-connector.side)
    if not force and np.any(planes.residual > 1e-6):
        f = int(np.argmax(planes.residual))
        raise SCMCError(f"face {f} has no incircle (misfit {planes.residual[f]:.2e} of its edge "
                        "length): not an S-CMC mesh")
    joint = given.joint
    polys = setback_polygons(mesh, planes, joint / 2)
    setback = glass_setback(mesh, planes, vertex_solid_points(beams, nodes, mesh)) + given.glass_gap
    thick = given.glass_thickness
    check_glass_joints(mesh, planes, setback + thick, joint / 2)
    base = polys + setback * planes.normal[:, None]
    return Gridshell(sizes=connector, beams=beams, nodes=nodes, planes=planes, panel_polys=polys,
                     glass_base=base, glass_offset=thick * planes.normal, glass_setback=setback,
                     outlines=outlines_from(mesh, planes, polys, joint))


def glass_setback(mesh: SCMCMesh, planes: FacePlanes, vertex_points: list[np.ndarray]) -> float:
    """Largest height, over all faces, of any steel corner at a face's nodes above its plane.

    Beams and connectors are convex prisms (or star prisms whose corners bound them), so the
    glass underside clears all steel attached to a face once it lies above every such corner.
    """
    worst = 0.0
    for f, loop in enumerate(planes.loops):
        pts = np.concatenate([vertex_points[v] for v in loop])
        h = (pts - mesh.vertices[loop[0]]) @ planes.normal[f]
        worst = max(worst, float(h.max()))
    return worst


def check_glass_joints(mesh: SCMCMesh, planes: FacePlanes, top: float, half_joint: float) -> None:
    """Neighbouring panels must not touch where the surface folds towards the glass.

    Two panels lifted to height ``top`` over faces folding by φ towards the glass side come
    top·tan(φ/2) closer to the shared edge; that must stay below the half joint.
    """
    keys = np.sort(np.stack([planes.loops, np.roll(planes.loops, -1, axis=1)], -1), -1).reshape(-1, 2)
    face_of = np.repeat(np.arange(mesh.n_faces), 4)
    order = np.lexsort((keys[:, 1], keys[:, 0]))
    k, fo = keys[order], face_of[order]
    same = np.all(k[1:] == k[:-1], axis=1)
    fa, fb = fo[:-1][same], fo[1:][same]
    na, nb = planes.normal[fa], planes.normal[fb]
    rise = rowdot(mesh.vertices[mesh.faces[fb]].mean(axis=1) - mesh.vertices[k[:-1][same][:, 0]], na)
    phi = np.arccos(np.clip(rowdot(na, nb), -1, 1))
    need = np.where(rise > 0, top * np.tan(phi / 2), 0.0)
    if need.size and need.max() >= half_joint:
        i = int(np.argmax(need))
        raise SCMCError(f"glass panels P{fa[i]} and P{fb[i]} would touch over their shared edge "
                        f"(fold {math.degrees(phi[i]):.1f}°); use a wider --joint")


def cut_gridshell(mesh: SCMCMesh, shell: Gridshell, clipping: Clipping, joint: float, edge_height: float,
                  edge_width: float) -> Gridshell:
    """``shell`` cut at the walls of its wires (``clipping``, :func:`scmc.clipping.clip_at_wires`
    of ``mesh``): beams cut at the walls, panels clipped, the edge beam added
    (:mod:`fabrication.cut`); ``outlines`` become the clipped panels' cut outlines."""
    beams, cut = wire_cut(mesh, shell.beams, shell.sizes.clearance, shell.planes,
                          (shell.glass_offset, shell.glass_setback), (shell.panel_polys, shell.outlines),
                          clipping, (joint, edge_height, edge_width))
    return replace(shell, beams=beams, outlines=cut.outlines, cut=cut)


def gridshell_parts(mesh: SCMCMesh, shell: Gridshell) -> Iterator[tuple[str, str, np.ndarray, np.ndarray]]:
    """(name, kind, base, offset) of every part, beams first, then nodes, then panels."""
    b = shell.beams
    for e in range(mesh.n_edges):
        fam = int(mesh.family[e])
        yield beam_name(e, fam), beam_kind(fam), b.base[e], b.offset[e]
    for v in range(mesh.n_vertices):
        yield node_name(v), "node", shell.nodes.base[v], shell.nodes.offset[v]
    for f in range(mesh.n_faces):
        yield panel_name(f), "panel", shell.glass_base[f], shell.glass_offset[f]


# (name, kind, base, offset) of one prism, base counter-clockwise about the offset
PrismItem = tuple[str, str, np.ndarray, np.ndarray]


def prism_items(mesh: SCMCMesh, shell: Gridshell) -> list[PrismItem]:
    """Every part's prism (:func:`gridshell_parts` order) with its base oriented
    counter-clockwise about its offset, oriented in batches of one size (per part, the
    orientation would cost more than the writers that use it)."""
    if shell.cut is not None:
        return cut_prism_items(mesh, shell)
    b = shell.beams
    beams = oriented(b.base, b.offset)
    panels = oriented(shell.glass_base, shell.glass_offset)
    nodes = oriented_nodes(shell)
    out: list[PrismItem] = []
    for e in range(mesh.n_edges):
        fam = int(mesh.family[e])
        out.append((beam_name(e, fam), beam_kind(fam), beams[e], b.offset[e]))
    out += [(node_name(v), "node", nodes[v], shell.nodes.offset[v]) for v in range(mesh.n_vertices)]
    out += [(panel_name(f), "panel", panels[f], shell.glass_offset[f]) for f in range(mesh.n_faces)]
    return out


def oriented_nodes(shell: Gridshell) -> list[np.ndarray]:
    """Every node's star base, counter-clockwise about its axis (batched by corner count)."""
    nodes: list[np.ndarray] = list(shell.nodes.base)
    sizes = np.array([len(x) for x in nodes])
    for n in np.unique(sizes):
        sel = np.flatnonzero(sizes == n)
        for v, base in zip(sel, oriented(np.stack([nodes[v] for v in sel]), shell.nodes.offset[sel])):
            nodes[v] = base
    return nodes


def cut_prism_items(mesh: SCMCMesh, shell: Gridshell) -> list[PrismItem]:
    """The prisms of a gridshell cut at its wires: the kept beams, the connectors of the nodes
    inside, the glass panels of the clipping, then the edge-beam segments (``EB<segment>``)."""
    cut, b = shell.cut, shell.beams
    beams = oriented(b.base, b.offset)
    nodes = oriented_nodes(shell)
    out: list[PrismItem] = []
    for e in np.flatnonzero(cut.beam_kept):
        fam = int(mesh.family[e])
        out.append((beam_name(int(e), fam), beam_kind(fam), beams[e], b.offset[e]))
    out += [(node_name(int(v)), "node", nodes[v], shell.nodes.offset[v])
            for v in np.flatnonzero(cut.node_kept)]
    out += [(panel_name(int(f)), "panel", oriented(base, off), off)
            for f, base, off in zip(cut.panel_faces, cut.glass_base, cut.glass_offset)]
    eb = cut.edge_beams
    out += [(name, EDGE_BEAM, base, off) for name, base, off in zip(eb.names, eb.base, eb.offset)]
    return out


def exported_gridshell(mesh: SCMCMesh, sizes: SectionSizes, wires: WireSet | None, origin: np.ndarray,
                       edge_sizes: tuple[float, float], force: bool = False) -> Gridshell:
    """The gridshell the export writes: every prism (:func:`build_gridshell`), cut at the walls
    of the mesh's fixed ``wires`` when it has any (:func:`clip_at`, :func:`cut_gridshell`);
    only the beams between two connectors inside the walls need room for both."""
    clipping = None if wires is None else clip_at(mesh, wires, origin, edge_sizes)
    connected = None if clipping is None else clipping.node_inside[mesh.edges].all(axis=1)
    shell = build_gridshell(mesh, sizes, force=force, connected=connected)
    return shell if clipping is None else cut_gridshell(mesh, shell, clipping, sizes.joint, *edge_sizes)


def clip_at(mesh: SCMCMesh, wires: WireSet, origin: np.ndarray, edge_sizes: tuple[float, float]) -> Clipping:
    """The mesh cut at the walls of its fixed ``wires`` (given where the mesh sat before it was
    moved by its site ``origin``); edge-beam sizes the mesh cannot carry and a wall that leaves
    nothing are refused."""
    moved = wires.shifted(-np.asarray(origin, float))
    for name, value in zip(("--edge-beam-height", "--edge-beam-width"), edge_sizes):
        length_for_mesh(value, name, mesh.vertices, mesh.edges, mesh.units)
    clipping = clip_at_wires(mesh.vertices, mesh.faces, mesh.edges, moved)
    if not clipping.panels:
        raise SCMCError("the mesh's wires leave no face of the gridshell inside their walls")
    return clipping
