"""``offset-check.json``: the per-node residuals of the orthotropic offset check and their maxima."""

from __future__ import annotations

import json
import os

from ..offsets import OffsetReport


def offset_report_json(report: OffsetReport) -> str:
    """The report as indented JSON text (no NaN: undefined residuals are ``null``)."""
    return json.dumps(report.to_json_dict(), indent=1, allow_nan=False) + "\n"


def write_offset_report(report: OffsetReport, path: str | os.PathLike) -> None:
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(offset_report_json(report))
