"""``offset-check.json``: the per-node residuals of the orthotropic offset check and their maxima,
and the site origin every file of the export is written about (when it is not 0)."""

from __future__ import annotations

import json
import os

from ..offsets import OffsetReport


def offset_report_json(report: OffsetReport, origin=None) -> str:
    """The report as indented JSON text (no NaN: undefined residuals are ``null``)."""
    data = report.to_json_dict()
    if origin is not None and any(origin):
        data = {"site_origin": [float(c) for c in origin], **data}
    return json.dumps(data, indent=1, allow_nan=False) + "\n"


def write_offset_report(report: OffsetReport, path: str | os.PathLike, origin=None) -> None:
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(offset_report_json(report, origin))
