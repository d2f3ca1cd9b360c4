"""``schedule.csv``: the schedule rows (:mod:`fabrication.schedule`) as CSV, one column set
for every kind of part (empty where a column does not apply)."""

from __future__ import annotations

import csv
import io
import os

from ..schedule import SCHEDULE_COLUMNS


def schedule_csv(rows: list[dict]) -> str:
    """The rows as CSV text: the columns above, floats to 10 significant digits."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=SCHEDULE_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.10g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()


def write_schedule_csv(rows: list[dict], path: str | os.PathLike) -> None:
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(schedule_csv(rows))
