"""Member sizes and part masses of a gridshell cut at its wires from its export's
``schedule.csv`` (:mod:`fabrication.schedule`): the beam rows (``B<edge>-F<family>``, the beams
the export kept: a cut beam too short to clear its connector has none), the edge-beam rows
(``EB<run>``, one per straight run of an edge beam, :func:`fabrication.cut.straight_runs`), the
glass panels' rows (``P<face>``, in the clipping's order, without the panels the setback
consumes) and the connectors' rows (``N<node>``, the nodes inside the walls)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scmc.clipping import Clipping
from scmc.errors import SCMCError
from scmc.scmc_mesh import SCMCMesh

from ..cut import straight_runs
from ..style import panel_name
from .exported import schedule

BEAM_ID = re.compile(r"B(\d+)-F([12])")
NODE_ID = re.compile(r"N(\d+)")


@dataclass(frozen=True)
class CutExport:
    """The rows of a cut export: per beam row its edge and section (m); per edge-beam run its
    section (m); the glass rows' masses (kg) in order; per connector row its node and mass."""

    path: Path
    edges: np.ndarray
    height: np.ndarray
    width: np.ndarray
    run_height: np.ndarray
    run_width: np.ndarray
    glass: np.ndarray
    glass_faces: np.ndarray
    nodes: np.ndarray
    connectors: np.ndarray

    def refuse(self, what: str) -> SCMCError:
        return SCMCError(f"{self.path}: {what}: not this mesh's export")


def _floats(rows: list[dict], key: str, path: Path) -> np.ndarray:
    try:
        out = np.array([float(r[key]) for r in rows])
    except (KeyError, ValueError, TypeError) as exc:
        raise SCMCError(f"{path}: no readable {key} for every part ({exc})") from None
    if not (np.isfinite(out).all() and (out >= 0).all()):
        raise SCMCError(f"{path}: a {key} that is not a finite non-negative number")
    return out


def _ids(rows: list[dict], pattern: re.Pattern, path: Path, kind: str) -> list[tuple[int, ...]]:
    out = []
    for r in rows:
        hit = pattern.fullmatch(str(r.get("id", "")))
        if hit is None:
            raise SCMCError(f"{path}: {kind} row {r.get('id')!r} is not named as the export names them")
        out.append(tuple(int(g) for g in hit.groups()))
    return out


def read_cut_export(folder: Path, mesh: SCMCMesh, clipping: Clipping) -> CutExport:
    """The schedule of ``folder``: its rows must be the beams, nodes, glass and edge-beam runs
    of ``mesh`` cut at its wires (``clipping``)."""
    path, rows = schedule(folder)
    kinds = {k: [r for r in rows if r.get("kind") == k] for k in ("beam", "node", "panel", "edge-beam")}
    if not kinds["edge-beam"]:
        raise SCMCError(f"{path} lists no edge beam: not the export of this mesh cut at its wires")
    beams = _ids(kinds["beam"], BEAM_ID, path, "beam")
    nodes = np.array([i[0] for i in _ids(kinds["node"], NODE_ID, path, "node")], int)
    out = CutExport(path=path, edges=np.array([e for e, _ in beams], int),
                    height=_floats(kinds["beam"], "height_m", path), width=_floats(kinds["beam"], "width_m", path),
                    run_height=_floats(kinds["edge-beam"], "height_m", path),
                    run_width=_floats(kinds["edge-beam"], "width_m", path),
                    glass=_floats(kinds["panel"], "mass_kg", path),
                    glass_faces=np.array([str(r.get("id")) for r in kinds["panel"]]),
                    nodes=nodes, connectors=_floats(kinds["node"], "mass_kg", path))
    kept = np.isfinite(np.asarray(clipping.edge_parts, float)).all(axis=(1, 2))
    if len(out.edges) and (out.edges.max() >= mesh.n_edges or not kept[out.edges].all()
                           or (mesh.family[out.edges] != [f for _, f in beams]).any()):
        raise out.refuse("a beam row names an edge the wires cut away")
    inside = np.asarray(clipping.node_inside, bool)
    if len(nodes) and (nodes.max() >= mesh.n_vertices or not inside[nodes].all()):
        raise out.refuse("a node row names a node outside the wires' walls")
    return out


def glass_masses(export: CutExport, clipping: Clipping, has_glass: np.ndarray) -> np.ndarray:
    """(P,) the glass mass of every panel of the clipping: the schedule's panel rows in order,
    on the panels with glass (``has_glass``)."""
    names = [panel_name(p.face) for p, g in zip(clipping.panels, has_glass) if g]
    if names != export.glass_faces.tolist():
        raise export.refuse(f"its {len(export.glass)} glass panels are not the clipping's "
                            f"{len(names)} panels with glass")
    out = np.zeros(len(clipping.panels))
    out[np.flatnonzero(has_glass)] = export.glass
    return out


def straight_run_ends(clipping: Clipping) -> tuple[np.ndarray, ...]:
    """Wire, face, start and end of every straight run of the edge beams, in the order of
    the export's edge-beam rows (:func:`fabrication.cut.edge_beam_prisms`)."""
    runs = [(np.zeros(0, int), np.zeros(0, int), np.zeros((0, 3)), np.zeros((0, 3)))]
    for b in clipping.edge_beams:
        pts = np.asarray(b.points, float)
        closed = len(pts) > 2 and bool(np.array_equal(pts[0], pts[-1]))
        a, c, f = straight_runs(pts, np.asarray(b.faces, int), closed)
        runs.append((np.full(len(a), b.wire), f, a, c))
    return tuple(np.concatenate(x) for x in zip(*runs))


def segment_runs(clipping: Clipping, segments: np.ndarray, export: CutExport) -> np.ndarray:
    """(S,) the edge-beam row (straight run) of every edge-beam segment (``segments`` (S, 3):
    wire, index along its edge beam, face): the run of its wire and face that holds it."""
    wire, face, a, c = straight_run_ends(clipping)
    if len(wire) != len(export.run_height):
        raise export.refuse(f"its {len(export.run_height)} edge-beam rows are not the {len(wire)} "
                            "straight runs of the edge beams")
    pts = {int(b.wire): np.asarray(b.points, float) for b in clipping.edge_beams}
    P = np.array([pts[w][j:j + 2].mean(axis=0) for w, j, _ in segments.tolist()]).reshape(-1, 3)
    d = c - a
    t = np.clip(np.einsum("sri,ri->sr", P[:, None] - a[None], d) / np.einsum("ri,ri->r", d, d), 0, 1)
    gap = np.linalg.norm(a[None] + t[..., None] * d[None] - P[:, None], axis=2)
    gap[(wire[None] != segments[:, :1]) | (face[None] != segments[:, 2:])] = np.inf
    return np.argmin(gap, axis=1)
