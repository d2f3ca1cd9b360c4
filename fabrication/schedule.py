"""The schedule of the gridshell: one row per beam, node and panel, in SI units.

Lengths in metres, volumes in cubic metres, masses in kilograms (steel and glass densities
below); :mod:`fabrication.writers.schedule_csv` writes the rows as ``schedule.csv``.
"""

from __future__ import annotations

from scmc.scmc_mesh import METRES_PER_UNIT, SCMCMesh

from .families import Families
from .gridshell import Gridshell
from .style import beam_name, node_name

STEEL_DENSITY = 7850.0   # kg/m³
GLASS_DENSITY = 2500.0   # kg/m³


def schedule_rows(mesh: SCMCMesh, shell: Gridshell, sizes_in: dict[str, float],
                  families: Families | None = None) -> list[dict]:
    """One row per beam, node and panel, lengths in metres and masses in kilograms, and the
    part type (:mod:`fabrication.families`) when ``families`` are given."""
    rows = _part_rows(mesh, shell, sizes_in)
    if families is not None:
        labels = families.labels_by_name()
        rows = [{"kind": r["kind"], "id": r["id"], "type": labels[r["id"]], **r} for r in rows]
    return rows


def _part_rows(mesh: SCMCMesh, shell: Gridshell, sizes_in: dict[str, float]) -> list[dict]:
    m = METRES_PER_UNIT[mesh.units]
    b = shell.beams
    rows: list[dict] = []
    beam_len = 0.5 * (b.length_top + b.length_bottom)
    beam_vol = b.volume
    for e in range(mesh.n_edges):
        fam = int(mesh.family[e])
        rows.append({"kind": "beam", "id": beam_name(e, fam), "family": fam,
                     "length_m": beam_len[e] * m, "height_m": b.section_height[e] * m,
                     "width_m": shell.sizes.width * m, "volume_m3": beam_vol[e] * m ** 3,
                     "mass_kg": beam_vol[e] * m ** 3 * STEEL_DENSITY})
    node_vol = shell.nodes.volume
    for v in range(mesh.n_vertices):
        rows.append({"kind": "node", "id": node_name(v), "valence": int(shell.nodes.valence[v]),
                     "axis_length_m": shell.nodes.axis_length[v] * m, "volume_m3": node_vol[v] * m ** 3,
                     "mass_kg": node_vol[v] * m ** 3 * STEEL_DENSITY})
    thickness = sizes_in["glass_thickness"]
    for p in shell.outlines:
        area = p.area_mm2 * 1e-6
        w, h = p.size_mm
        rows.append({"kind": "panel", "id": p.name, "area_m2": area,
                     "perimeter_m": p.perimeter_mm * 1e-3, "incircle_radius_m": p.inradius_mm * 1e-3,
                     "bbox_x_m": w * 1e-3, "bbox_y_m": h * 1e-3, "thickness_m": thickness * m,
                     "volume_m3": area * thickness * m, "mass_kg": area * thickness * m * GLASS_DENSITY})
    return rows


SCHEDULE_COLUMNS = ("kind", "id", "type", "family", "valence", "length_m", "height_m", "width_m",
                    "axis_length_m", "area_m2", "perimeter_m", "incircle_radius_m", "bbox_x_m",
                    "bbox_y_m", "thickness_m", "volume_m3", "mass_kg")
