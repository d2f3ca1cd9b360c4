"""``schedule.csv``: the schedule rows (:mod:`fabrication.schedule`) as CSV, one column set
for every kind of part (empty where a column does not apply)."""

from __future__ import annotations

import csv
import io
import os

from ..schedule import ScheduleRow, schedule_columns


def schedule_csv(rows: list[ScheduleRow]) -> str:
    """The rows as CSV text: the columns above (``type`` only when the rows have part types),
    floats to 10 significant digits."""
    typed = bool(rows) and rows[0].type is not None
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=[c for c in schedule_columns(rows) if c != "type" or typed],
                            lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.10g}" if isinstance(v, float) else v) for k, v in row.to_dict().items()})
    return buf.getvalue()


def write_schedule_csv(rows: list[ScheduleRow], path: str | os.PathLike) -> None:
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(schedule_csv(rows))
