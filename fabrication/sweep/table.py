"""The results of a sweep: one row per variant in ``results.parquet`` and ``results.csv``.

Columns: ``index`` (the variant's place in the SPEC's product), ``variant`` (its folder
name), one column per axis (``inflate.volume``…), ``status`` (ok, failed, lost, pending),
``stage`` and ``error`` of a failure, the metrics kept, the wall time of each stage
(``time_<stage>_s``) and of the whole variant, the worker and its peak memory. Both files are
staged and renamed into place (:func:`scmc.staging.staged_outputs`).
"""

from __future__ import annotations

import csv
import io
import math
from typing import Any

from scmc.staging import staged_outputs

from .spec import SweepSpec

INT_METRICS = {"film_triangles", "nodes", "quads", "check_ok", "panels", "panel_types",
               "beam_types", "node_types", "sheets"}


def columns(spec: SweepSpec) -> list[str]:
    times = [f"time_{s}_s" for s in spec.stages] + ["time_total_s"]
    return ["index", "variant", *spec.axes, "status", "stage", "error", *spec.metrics, *times,
            "worker", "rss_mb"]


def flat_row(spec: SweepSpec, index: int, row: dict[str, Any]) -> dict[str, Any]:
    """One table row from a variant's ``result.json``."""
    flat: dict[str, Any] = {"index": index, "variant": row["variant"]}
    for axis in spec.axes:
        value = row["params"].get(axis)
        flat[axis] = value if not isinstance(value, list) else "x".join(map(str, value))
    flat.update(status=row["status"], stage=row.get("stage"), error=row.get("error"))
    for name in spec.metrics:
        flat[name] = row.get("metrics", {}).get(name)
    times = row.get("times", {})
    for stage in (*spec.stages, "total"):
        flat[f"time_{stage}_s"] = times.get(stage)
    flat["worker"] = row.get("worker")
    flat["rss_mb"] = row.get("rss_mb")
    return flat


def table_rows(spec: SweepSpec, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [flat_row(spec, k, r) for k, r in enumerate(rows)]


def _schema(spec: SweepSpec, flat: list[dict[str, Any]]):
    """Column types from the SPEC, not from the values: an all-failed column keeps its type."""
    import pyarrow as pa

    def kind(name: str):
        if name in ("index",) or name in INT_METRICS:
            return pa.int64()
        if name in ("variant", "status", "stage", "error", "worker"):
            return pa.string()
        if name in spec.axes:
            values = [r[name] for r in flat if r[name] is not None]
            if all(isinstance(v, bool) for v in values):
                return pa.bool_()
            if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
                return pa.int64()
            if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
                return pa.float64()
            return pa.string()
        return pa.float64()

    return pa.schema([(name, kind(name)) for name in columns(spec)])


def write_tables(spec: SweepSpec, rows: list[dict[str, Any]], out) -> None:
    """``results.parquet`` and ``results.csv`` in ``out``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    flat = table_rows(spec, rows)
    schema = _schema(spec, flat)
    for r in flat:   # NaN (a metric a stage cannot give, e.g. no input to measure against) as null
        for k, v in r.items():
            if isinstance(v, float) and math.isnan(v):
                r[k] = None
    table = pa.Table.from_pylist(flat, schema=schema)
    with staged_outputs(out / "results.parquet", out / "results.csv") as (parquet, text):
        pq.write_table(table, parquet)
        text.write_text(csv_text(flat, columns(spec)), encoding="utf-8")


def csv_text(flat: list[dict[str, Any]], names: list[str]) -> str:
    """The table as CSV: floats by ``repr`` (they read back exactly), empty for null."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(names)
    for r in flat:
        writer.writerow(["" if r[n] is None else repr(r[n]) if isinstance(r[n], float) else r[n]
                         for n in names])
    return buf.getvalue()


def write_outputs(spec: SweepSpec, outcome) -> None:
    """Tables, plots and the HTML summary of ``outcome`` (a :class:`.driver.SweepOutcome`)."""
    write_tables(spec, outcome.rows, outcome.out)
    from .plots import write_plots

    write_plots(spec, table_rows(spec, outcome.rows), outcome)
