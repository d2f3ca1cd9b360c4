"""The schedule of the gridshell: one row per beam, node and panel, in SI units.

A row is a frozen dataclass per part kind (:class:`BeamRow`, :class:`NodeRow`,
:class:`PanelRow`: their fields differ); ``to_dict`` gives the CSV writers and the user texts
their columns in a fixed order.

Lengths in metres, volumes in cubic metres, masses in kilograms (steel and glass densities
below); :mod:`fabrication.writers.schedule_csv` writes the rows as ``schedule.csv``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import ClassVar, Union

import numpy as np

from scmc.scmc_mesh import METRES_PER_UNIT, SCMCMesh

from .cut import EdgeBeamSet
from .families import Families
from .gridshell import Gridshell, SectionSizes
from .style import beam_name, node_name

STEEL_DENSITY = 7850.0   # kg/m³
GLASS_DENSITY = 2500.0   # kg/m³


@dataclass(frozen=True, kw_only=True)
class _Row:
    """What every schedule row has: the part's name and its type label (``None`` when the
    part types were not asked for); ``kind`` is the part kind of the row's class."""

    kind: ClassVar[str]
    id: str
    type: str | None = None

    def to_dict(self) -> dict[str, object]:
        """The row as the CSV writers and user texts take it: ``kind``, ``id``, ``type`` (when
        known), then the row's own fields in their order."""
        out: dict[str, object] = {"kind": self.kind, "id": self.id}
        if self.type is not None:
            out["type"] = self.type
        out.update((f.name, getattr(self, f.name)) for f in fields(self) if f.name not in ("id", "type"))
        return out


@dataclass(frozen=True, kw_only=True)
class BeamRow(_Row):
    kind: ClassVar[str] = "beam"
    family: int
    length_m: float
    height_m: float
    width_m: float
    volume_m3: float
    mass_kg: float


@dataclass(frozen=True, kw_only=True)
class NodeRow(_Row):
    kind: ClassVar[str] = "node"
    valence: int
    axis_length_m: float
    volume_m3: float
    mass_kg: float


@dataclass(frozen=True, kw_only=True)
class PanelRow(_Row):
    kind: ClassVar[str] = "panel"
    area_m2: float
    perimeter_m: float
    incircle_radius_m: float
    bbox_x_m: float
    bbox_y_m: float
    thickness_m: float
    volume_m3: float
    mass_kg: float


@dataclass(frozen=True, kw_only=True)
class EdgeBeamRow(_Row):
    """One straight solid of the edge beam along fixed wire ``wire``, in the plane of ``face``."""

    kind: ClassVar[str] = "edge-beam"
    wire: int
    face: int
    length_m: float
    height_m: float
    width_m: float
    volume_m3: float
    mass_kg: float


ScheduleRow = Union[BeamRow, NodeRow, PanelRow, EdgeBeamRow]


def schedule_rows(mesh: SCMCMesh, shell: Gridshell, sizes: SectionSizes,
                  families: Families | None = None) -> list[ScheduleRow]:
    """One row per beam, node and panel, lengths in metres and masses in kilograms, and the
    part type (:mod:`fabrication.families`) when ``families`` are given."""
    rows = _part_rows(mesh, shell, sizes)
    if families is not None:
        labels = families.labels_by_name()
        rows = [replace(r, type=labels[r.id]) for r in rows]
    return rows


def _part_rows(mesh: SCMCMesh, shell: Gridshell, sizes: SectionSizes) -> list[ScheduleRow]:
    m = METRES_PER_UNIT[mesh.units]
    b = shell.beams
    rows: list[ScheduleRow] = []
    beam_len = 0.5 * (b.length_top + b.length_bottom)
    beam_vol = b.volume
    cut = shell.cut
    for e in (range(mesh.n_edges) if cut is None else np.flatnonzero(cut.beam_kept).tolist()):
        fam = int(mesh.family[e])
        rows.append(BeamRow(id=beam_name(e, fam), family=fam, length_m=beam_len[e] * m,
                            height_m=b.section_height[e] * m, width_m=shell.sizes.width * m,
                            volume_m3=beam_vol[e] * m ** 3,
                            mass_kg=beam_vol[e] * m ** 3 * STEEL_DENSITY))
    node_vol = shell.nodes.volume
    for v in (range(mesh.n_vertices) if cut is None else np.flatnonzero(cut.node_kept).tolist()):
        rows.append(NodeRow(id=node_name(v), valence=int(shell.nodes.valence[v]),
                            axis_length_m=shell.nodes.axis_length[v] * m,
                            volume_m3=node_vol[v] * m ** 3,
                            mass_kg=node_vol[v] * m ** 3 * STEEL_DENSITY))
    thickness = sizes.glass_thickness
    for p in shell.outlines:
        area = p.area_mm2 * 1e-6
        w, h = p.size_mm
        rows.append(PanelRow(id=p.name, area_m2=area, perimeter_m=p.perimeter_mm * 1e-3,
                             incircle_radius_m=p.inradius_mm * 1e-3, bbox_x_m=w * 1e-3,
                             bbox_y_m=h * 1e-3, thickness_m=thickness * m,
                             volume_m3=area * thickness * m,
                             mass_kg=area * thickness * m * GLASS_DENSITY))
    if cut is not None:
        rows += edge_beam_rows(cut.edge_beams, m)
    return rows


def edge_beam_rows(eb: EdgeBeamSet, m: float) -> list[EdgeBeamRow]:
    """One row per edge-beam segment (``m``: metres per mesh unit)."""
    vol = eb.volume
    return [EdgeBeamRow(id=name, wire=int(eb.wire[j]), face=int(eb.face[j]), length_m=eb.length[j] * m,
                        height_m=eb.height * m, width_m=eb.width * m, volume_m3=vol[j] * m ** 3,
                        mass_kg=vol[j] * m ** 3 * STEEL_DENSITY)
            for j, name in enumerate(eb.names)]


SCHEDULE_COLUMNS = ("kind", "id", "type", "family", "valence", "length_m", "height_m", "width_m",
                    "axis_length_m", "area_m2", "perimeter_m", "incircle_radius_m", "bbox_x_m",
                    "bbox_y_m", "thickness_m", "volume_m3", "mass_kg")
EDGE_BEAM_COLUMNS = ("wire", "face")   # after "family", only when the rows have edge beams


def schedule_columns(rows: list[ScheduleRow]) -> tuple[str, ...]:
    """The CSV columns of ``rows``: :data:`SCHEDULE_COLUMNS`, with the edge beam's wire and face
    after the family when there are edge beams."""
    if not any(isinstance(r, EdgeBeamRow) for r in rows):
        return SCHEDULE_COLUMNS
    at = SCHEDULE_COLUMNS.index("family") + 1
    return SCHEDULE_COLUMNS[:at] + EDGE_BEAM_COLUMNS + SCHEDULE_COLUMNS[at:]
