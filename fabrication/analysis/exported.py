"""Member sizes and part masses from an export folder's ``schedule.csv``
(:mod:`fabrication.schedule`): the frame then carries exactly what the export drew."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scmc.errors import SCMCError
from scmc.scmc_mesh import METRES_PER_UNIT, SCMCMesh
from scmc.validation import length_for_mesh, read_text

from ..style import beam_name, node_name, panel_name
from .model import DOF
from .sections import GRAVITY


@dataclass(frozen=True)
class ExportSizes:
    """Per beam: section height and width (m); per panel: glass mass; per node: connector
    mass (kg)."""

    height: np.ndarray
    width: np.ndarray
    glass: np.ndarray
    connectors: np.ndarray

    def weights(self, mesh: SCMCMesh) -> np.ndarray:
        """Nodal loads (6N,): each panel's weight a quarter to each corner, each connector's
        at its node."""
        f = np.zeros((mesh.n_vertices, DOF))
        np.add.at(f[:, 2], mesh.faces.ravel(), -np.repeat(self.glass * GRAVITY / 4, 4))
        f[:, 2] -= self.connectors * GRAVITY
        return f.ravel()


def _column(rows: dict[str, dict], names: list[str], key: str, path: Path) -> np.ndarray:
    try:
        return np.array([float(rows[n][key]) for n in names])
    except (KeyError, ValueError, TypeError) as exc:
        raise SCMCError(f"{path}: no readable {key} for every part ({exc})") from None


def schedule(folder: Path) -> tuple[Path, list[dict]]:
    """The path and the rows of an export folder's ``schedule.csv``."""
    path = folder / "schedule.csv"
    if not folder.is_dir():
        raise SCMCError(f"--export {str(folder)!r}: not an export folder (no such folder)")
    if not path.exists():
        raise SCMCError(f"--export {str(folder)!r}: not an export folder (no schedule.csv in it)")
    return path, list(csv.DictReader(io.StringIO(read_text(path, "schedule"))))


def read_export(folder: Path, mesh: SCMCMesh) -> ExportSizes:
    """The schedule of ``folder``, which must list every beam, node and panel of ``mesh``."""
    path, rows = schedule(folder)
    kinds = {k: {r["id"]: r for r in rows if r.get("kind") == k} for k in ("beam", "node", "panel")}
    counts = (mesh.n_edges, mesh.n_vertices, mesh.n_faces)
    if tuple(len(kinds[k]) for k in ("beam", "node", "panel")) != counts:
        raise SCMCError(f"{path} lists {len(kinds['beam'])} beams, {len(kinds['node'])} nodes and "
                        f"{len(kinds['panel'])} panels, the mesh has {counts[0]} edges, {counts[1]} "
                        f"vertices and {counts[2]} faces: not this mesh's export")
    beams = [beam_name(e, int(mesh.family[e])) for e in range(mesh.n_edges)]
    H = _column(kinds["beam"], beams, "height_m", path)
    b = _column(kinds["beam"], beams, "width_m", path)
    glass = _column(kinds["panel"], [panel_name(f) for f in range(mesh.n_faces)], "mass_kg", path)
    nodes = _column(kinds["node"], [node_name(v) for v in range(mesh.n_vertices)], "mass_kg", path)
    m = METRES_PER_UNIT[mesh.units]
    for name, values in (("height_m", H), ("width_m", b)):
        bad = np.flatnonzero(~(values > 0))
        if bad.size:   # named as the member it is, with the schedule as the culprit
            e = int(bad[0])
            raise SCMCError(f"member {e} has a zero section in {path} ({name} {values[e]:g})")
        for e in (int(np.argmin(values)), int(np.argmax(values))):
            length_for_mesh(float(values[e]) / m, f"{path.name} {name} of {beams[e]}",
                            mesh.vertices, mesh.edges, mesh.units)
    for what, mass in (("panel P", glass), ("node N", nodes)):
        bad = np.flatnonzero(~(np.isfinite(mass) & (mass >= 0) & (mass < 1e9)))
        if bad.size:
            raise SCMCError(f"{path}: {what}{int(bad[0])} has mass {mass[bad[0]]:g} kg")
    return ExportSizes(height=H, width=b, glass=glass, connectors=nodes)
