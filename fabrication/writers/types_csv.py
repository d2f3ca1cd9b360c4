"""``types.csv``: the part types (:mod:`fabrication.families`), one row per type."""

from __future__ import annotations

import csv
import io
import os

from ..families import Families, part_name
from ..schedule import ScheduleRow

TYPES_COLUMNS = ("kind", "type", "count", "mirror_types", "max_deviation_mm", "length_m", "height_m",
                 "valence", "axis_length_m", "area_m2", "bbox_x_m", "bbox_y_m", "mass_kg", "members")
_DIMENSIONS = ("length_m", "height_m", "valence", "axis_length_m", "area_m2", "bbox_x_m", "bbox_y_m",
               "mass_kg")


def types_csv(families: Families, rows: list[ScheduleRow], mm_per_unit: float) -> str:
    """``types.csv``: one row per part type (beams per family, nodes, panels) with its count,
    mirror-image types, the largest deviation of a member from the first, the first member's
    dimensions from the schedule ``rows`` and every member's name."""
    by_id = {row.id: row for row in rows}
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=TYPES_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for kind, types in families.kinds.items():
        counts = types.counts
        for t in range(types.n_types):
            members = [part_name(kind, int(i)) for i in types.members(t)]
            first = by_id[members[0]].to_dict()
            dev = float(types.deviation[types.type_of == t].max()) * mm_per_unit
            row = {"kind": kind, "type": types.label(t), "count": int(counts[t]),
                   "mirror_types": " ".join(types.label(u) for u in types.mirror_partners(t)),
                   "max_deviation_mm": f"{dev:.3g}", "members": " ".join(members)}
            row.update({k: (f"{first[k]:.10g}" if isinstance(first[k], float) else first[k])
                        for k in _DIMENSIONS if k in first})
            writer.writerow(row)
    return buf.getvalue()


def write_types_csv(families: Families, rows: list[ScheduleRow], mm_per_unit: float,
                    path: str | os.PathLike) -> None:
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(types_csv(families, rows, mm_per_unit))
