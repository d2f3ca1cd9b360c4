"""The metrics a sweep can keep, each read back from the files its stage wrote.

Every figure comes from a stage's own output (the film's JSON, the scmc-mesh file, the
schedule and part-type tables of the export, the nesting table), never from the solver's
memory, so a variant folder re-read later gives the same row.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

from scmc.errors import SCMCError

# name -> (stage, what it is); the order is the column order of the results table
METRICS: dict[str, tuple[str, str]] = {
    "film_mean_curvature": ("inflate", "mean curvature H of the film (1/length)"),
    "film_volume": ("inflate", "enclosed volume of the film"),
    "film_area": ("inflate", "area of the film"),
    "film_triangles": ("inflate", "triangles of the film"),
    "nodes": ("generate", "vertices of the S-CMC mesh"),
    "quads": ("generate", "faces (planar quads) of the S-CMC mesh"),
    "t": ("generate", "ODCP constant t (family-2 beams are t times higher)"),
    "distance_over_span": ("generate", "largest distance of the mesh to the film over the span"),
    "uncovered_fraction": ("generate", "part of the film's area outside the mesh"),
    "check_ok": ("check", "every scmc-mesh invariant holds (1) or not (0)"),
    "check_worst": ("check", "largest invariant residual over its tolerance"),
    "panels": ("export", "glass panels"),
    "panel_types": ("export", "distinct panel types (congruent within the type tolerance)"),
    "beam_types": ("export", "distinct beam types"),
    "node_types": ("export", "distinct node types"),
    "largest_panel_m2": ("export", "area of the largest panel (m²)"),
    "glass_area_m2": ("export", "total glass area (m²)"),
    "steel_mass_kg": ("export", "mass of the beams and nodes (kg)"),
    "glass_mass_kg": ("export", "mass of the glass (kg)"),
    "sheets": ("nest", "stock glass sheets used"),
    "utilisation": ("nest", "panel area over the usable area of the sheets used"),
}


def check_metrics(path: Path, value: Any, stages: tuple[str, ...]) -> tuple[str, ...]:
    """The metrics named in the SPEC (default: every metric of the stages run)."""
    if value is None:
        return tuple(m for m, (stage, _) in METRICS.items() if stage in stages)
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise SCMCError(f"{path}: metrics: expected a list of metric names")
    for name in value:
        if name not in METRICS:
            raise SCMCError(f"{path}: metrics: unknown metric {name!r} (expected one of "
                            f"{', '.join(METRICS)})")
        if METRICS[name][0] not in stages:
            raise SCMCError(f"{path}: metrics: {name!r} needs the stage '{METRICS[name][0]}'")
    return tuple(m for m in METRICS if m in value)


def film_metrics(film_json: Path) -> dict[str, float]:
    """From the FILM.json that ``inflate`` writes beside the film."""
    data = json.loads(film_json.read_text(encoding="utf-8"))
    return {"film_mean_curvature": data["mean_curvature"], "film_volume": data["volume"],
            "film_area": data["area"], "film_triangles": data["triangles"]}


def mesh_metrics(mesh_json: Path) -> dict[str, float]:
    """From the scmc-mesh file: its size, t, and (mesh route) its distance to the input."""
    from scmc.codec import read_scmc_mesh

    mesh = read_scmc_mesh(mesh_json)
    distance = mesh.meta.get("distance_to_input", {})
    return {"nodes": mesh.n_vertices, "quads": mesh.n_faces, "t": float(mesh.t),
            "distance_over_span": distance.get("max_over_span", float("nan")),
            "uncovered_fraction": mesh.meta.get("net", {}).get("uncovered_fraction", float("nan"))}


def check_metrics_of(report) -> dict[str, float]:
    """From a :class:`scmc.checks.CheckReport`."""
    worst = max(r.residual / r.tol for r in report.rows)
    return {"check_ok": int(report.ok), "check_worst": float(worst)}


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def export_metrics(folder: Path) -> dict[str, float]:
    """From the export's ``schedule.csv`` (one row per part) and ``types.csv``."""
    rows = _rows(folder / "schedule.csv")
    kind = np.array([r["kind"] for r in rows])
    mass = np.array([float(r["mass_kg"]) for r in rows])
    panel = kind == "panel"
    area = np.array([float(r["area_m2"]) for r, p in zip(rows, panel) if p])
    types = [r["kind"] for r in _rows(folder / "types.csv")]
    return {"panels": int(panel.sum()), "panel_types": types.count("panel"),
            "beam_types": sum(t.startswith("beam") for t in types), "node_types": types.count("node"),
            "largest_panel_m2": float(area.max()) if len(area) else 0.0,
            "glass_area_m2": float(area.sum()), "steel_mass_kg": float(mass[~panel].sum()),
            "glass_mass_kg": float(mass[panel].sum())}


def nest_metrics(folder: Path, usable_area_mm2: float) -> dict[str, float]:
    """From ``nesting.csv``: the sheets used, and the panels' area over theirs."""
    rows = _rows(folder / "nesting.csv")
    sheets = len({r["sheet"] for r in rows})
    area = sum(float(r["area_mm2"]) for r in rows)
    return {"sheets": sheets, "utilisation": area / (sheets * usable_area_mm2) if sheets else 0.0}
