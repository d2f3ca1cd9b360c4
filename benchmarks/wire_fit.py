"""The gridshell reaching its wires: the wire fit of `generate mesh` on the six films of
benchmarks/whole_film.py, with the cut at the wires and, with ``--export``, the export and
the nesting of the gridshell cut there.

For each film the whole-film route is run with its boundary fit (the default) and without
(``fit_boundary=False``), both with ``allow_unfitted`` so that a wire left beyond its goal is
measured rather than refused: cells, covered area in plan and the 3-D area ratio, per wire the
largest gap to the S-CMC's faces over the span (unfitted → fitted, and the fitted one in mm),
the largest node distance to the film and its node, the fit's steps and seconds, the sliding
sides' largest offset from their planes, ``check --wires`` at 1e-9 and the clipped panels
(:func:`scmc.clipping.clip_at_wires`: count, largest planarity residual, convexity). With
``--export`` the mesh is written, read back and exported (beams 8 × 4 mm and edge beams
10 × 5 mm with a 5 mm joint on the 2 m windows, the defaults on the courtyard) and nested on
the default 6000 × 3210 mm sheet; the edge beams are re-read from STEP (OpenCASCADE: a box's
volume over its section) and IFC (ifcopenshell: its quantity and its faceted B-rep's hull
volume over its section) and compared with the schedule's lengths.

A film whose wire stays above its goal is run once more at the edge length its refusal names
(``meta.net.grid_rounding.factor_under_hint``: the step whose rounding moves its umbilics
under a fifth of a cell), as a row of its own, its window sizes scaled with its cells.

    python benchmarks/wire_fit.py [--export] [--cases N [N ...]]

Times depend on the machine and its load; the published section says the load at the end.
"""

from __future__ import annotations

import argparse
import csv
import json
import tempfile
import time
from pathlib import Path

import numpy as np
from publish import publish, recording  # benchmarks/publish.py, beside this script
from whole_film import CASES, film      # the six films, made by inflate's library call

from scmc.checks import check_mesh
from scmc.clip_checks import panel_planarity, panel_turn
from scmc.clipping import clip_at_wires, wires_from_meta
from scmc.errors import SCMCError
from scmc.routes import MeshSpec, generate

CONVEX_TOL = 1e-9      # the check's tolerance on a clipped panel's −sin(worst turn)
# docs/whole-films.md's 8 mm beams and 5 mm joint on the 2 m windows, the edge beam a size
# larger: the nets' shortest edges (18 mm on the square) leave no room for the connectors'
# clearance at both ends with 15 mm beams
WINDOW_SIZES = dict(beam_height=0.008, beam_width=0.004, edge_beam_height=0.01,
                    edge_beam_width=0.005, joint=0.005)


def solve(surf, cell: float, **kw):
    """(result, seconds) of the whole-film route, or (error text, seconds) when it refuses."""
    t0 = time.perf_counter()
    try:
        res = generate(MeshSpec(surf, edge_length=cell, allow_unfitted=True, **kw))
    except SCMCError as exc:
        return str(exc)[:80], time.perf_counter() - t0
    return res, time.perf_counter() - t0


def worst_node(res) -> str:
    """The node farthest from the film: its position, and 'boundary' on the net's boundary."""
    d = res.route.distance
    i = int(np.argmax(d))
    x = res.mesh.vertices[i]
    edge = " boundary" if res.mesh.combinatorics.is_boundary_vertex[i] else ""
    return f"({x[0]:.3g}, {x[1]:.3g}, {x[2]:.3g}){edge}"


def check_summary(mesh) -> dict:
    """``check --wires`` at 1e-9: all rows pass, and the row nearest its tolerance."""
    rows = check_mesh(mesh, tol=1e-9, wires=True).rows
    worst = max(rows, key=lambda r: r.residual / r.tol if r.tol > 0 else np.inf)
    return {"passed": all(r.ok for r in rows), "rows": len(rows), "worst": worst.name,
            "worst_residual": float(worst.residual), "worst_tol": float(worst.tol),
            "failed": [r.name for r in rows if not r.ok]}


def clip_summary(mesh) -> dict:
    """The S-CMC cut at its recorded wires: clipped panels, planarity, convexity."""
    clip = clip_at_wires(mesh.vertices, mesh.faces, mesh.edges, wires_from_meta(mesh.meta))
    flat, _ = panel_planarity(clip)
    turn, faces = panel_turn(clip)
    at = mesh.vertices[mesh.faces[faces[np.argmax(turn)]]].mean(axis=0) if len(turn) else np.zeros(3)
    return {"panels": len(clip.panels), "clipped": int(len(flat)),
            "planarity_max": float(flat.max()) if len(flat) else 0.0,
            "turn_max": float(turn.max()) if len(turn) else -1.0,
            "turn_at": f"({at[0]:.3g}, {at[1]:.3g}, {at[2]:.3g})",
            "convex": bool((turn <= CONVEX_TOL).all()), "edge_beams": len(clip.edge_beams),
            "clipped_faces": sorted({p.face for p in clip.panels if p.clipped})}


def wire_rows(fitted: dict, unfitted: dict | None) -> list[dict]:
    """Per wire: its largest gap over the span unfitted and fitted, and fitted in mm."""
    span = fitted["span"]
    plain = {w["name"]: w for w in (unfitted or {}).get("wires", [])}
    return [{"name": w["name"], "unfitted": plain.get(w["name"], {}).get("after_max_over_span"),
             "fitted": w["after_max_over_span"], "fitted_mm": 1000 * w["after_max"],
             "before_fit": None if w["before_max"] is None else w["before_max"] / span,
             "uncovered_samples": w["uncovered_samples"]} for w in fitted["wires"]]


def measure(res, seconds: float, plain, plain_s: float) -> dict:
    """Everything the table shows of one film, from the fitted and the unfitted result."""
    meta, net = res.mesh.meta, res.mesh.meta["net"]
    fit = net["wire_fit"]
    unfit = None if isinstance(plain, str) else plain.mesh.meta["net"]["wire_fit"]
    dist = meta["distance_to_input"]
    return {"cells": net["cells"], "covered": 1 - net["uncovered_fraction"],
            "area_over_film": net.get("area_over_film"), "wires": wire_rows(fit, unfit),
            "tolerance_over_span": fit["tolerance_over_span"], "fitted": fit["fitted"],
            "distance": dist["max_over_span"], "route_distance": float(np.max(res.route.distance)) / dist["span"],
            "unfitted_distance": None if unfit is None else plain.mesh.meta["distance_to_input"]["max_over_span"],
            "worst": worst_node(res), "steps": net.get("boundary_fit", {}).get("steps", fit["steps"]),
            "fit_s": meta["timings_s"].get("boundary_fit_s", 0.0),
            "mirror_offset": fit["mirror_offset_max"], "check": check_summary(res.mesh),
            "clip": clip_summary(res.mesh), "seconds": seconds, "unfitted_seconds": plain_s,
            "unfitted_error": plain if isinstance(plain, str) else None,
            "factor_under_hint": net.get("grid_rounding", {}).get("factor_under_hint")}


def schedule_lengths(folder: Path) -> dict[str, float]:
    """Edge-beam id -> length (m) from the export's schedule.csv."""
    with open(folder / "schedule.csv", encoding="utf-8") as fh:
        return {r["id"]: float(r["length_m"]) for r in csv.DictReader(fh) if r["kind"] == "edge-beam"}


def step_lengths(folder: Path, units: str, section: float) -> dict[str, float]:
    """Edge-beam name -> length re-read by OpenCASCADE: the box solid's volume over its section
    (its ends are square to the run, so volume = length × height × width)."""
    from fabrication.writers.step_cadquery import read_step_parts

    return {name: solid.volume / section for name, solid in read_step_parts(folder / "gridshell.step", units)
            if name.startswith("EB")}


def ifc_lengths(folder: Path, section: float) -> tuple[dict[str, float], dict[str, float]]:
    """(quantity, B-rep) lengths of the IFC's EDGE_BEAM members, re-read by ifcopenshell: the
    ``Qto_MemberBaseQuantities`` length, and the faceted B-rep's convex-hull volume over the
    section (the box is convex)."""
    import ifcopenshell
    import ifcopenshell.util.element as ue
    from scipy.spatial import ConvexHull

    model = ifcopenshell.open(str(folder / "gridshell.ifc"))
    qto, brep = {}, {}
    for m in model.by_type("IfcMember"):
        if m.ObjectType != "EDGE_BEAM":
            continue
        qto[m.Name] = ue.get_psets(m)["Qto_MemberBaseQuantities"]["Length"]
        item = m.Representation.Representations[0].Items[0]
        pts = np.array([p.Coordinates for f in item.Outer.CfsFaces for p in f.Bounds[0].Bound.Polygon])
        brep[m.Name] = ConvexHull(pts).volume / section
    return qto, brep


def largest_relative(read: dict[str, float], schedule: dict[str, float]) -> float:
    """The largest |read − schedule| / schedule; inf when the two name different beams."""
    if sorted(read) != sorted(schedule):
        return float("inf")
    return max((abs(read[k] - schedule[k]) / schedule[k] for k in schedule), default=0.0)


def export_and_nest(mesh, window: bool, clipped_faces: list[int], scale: float = 1.0) -> dict:
    """Write the mesh, read it back, export and nest it in a temporary folder; the edge beams
    re-read from STEP and IFC against the schedule. ``scale``: the window sizes scaled with
    the cells (a net of smaller cells has shorter edges for the connectors)."""
    from fabrication import ExportOptions, NestingOptions, Sheet, export_gridshell, nest_panels, read_parts
    from fabrication.nesting import layout_problems
    from scmc.codec import read_scmc_mesh, write_scmc_mesh

    with tempfile.TemporaryDirectory(prefix="wire_fit_") as tmp:
        tmp = Path(tmp)
        write_scmc_mesh(mesh, tmp / "mesh.json")
        again = read_scmc_mesh(tmp / "mesh.json")
        opts = ExportOptions(**{k: scale * v for k, v in WINDOW_SIZES.items()}) if window else ExportOptions()
        t0 = time.perf_counter()
        export_gridshell(again, tmp / "fab", opts)
        export_s = time.perf_counter() - t0
        height, width = opts.edge_beam_sizes(opts.resolved(again.units))
        section = height * width
        sched = schedule_lengths(tmp / "fab")
        step = step_lengths(tmp / "fab", again.units, section)
        qto, brep = ifc_lengths(tmp / "fab", section)
        t0 = time.perf_counter()
        parts = read_parts(tmp / "fab")
        layout = nest_panels(parts, Sheet(6000.0, 3210.0), NestingOptions())
        nest_s = time.perf_counter() - t0
    names = {f"P{f}" for f in clipped_faces}
    wires = wires_from_meta(mesh.meta).wires
    wire_m = sum(float(np.linalg.norm(np.diff(np.vstack([w.points, w.points[:1]]) if w.closed else w.points,
                                              axis=0), axis=1).sum()) for w in wires)
    return {"edge_beams": len(sched), "step_rel": largest_relative(step, sched),
            "ifc_qto_rel": largest_relative(qto, sched), "ifc_brep_rel": largest_relative(brep, sched),
            "edge_beam_total_m": sum(sched.values()), "wire_length_m": wire_m, "parts": len(parts),
            "clipped_nested": sum(p.name in names for p in parts),
            "placed": sum(len(s.placements) for s in layout.sheets), "sheets": layout.n_sheets,
            "valid": not layout_problems(layout), "reproducible": layout.reproducible,
            "export_s": export_s, "nest_s": nest_s}


def pct(x: float | None, digits: int = 3) -> str:
    return "–" if x is None else f"{100 * x:.{digits}g} %"


def wire_cell(r: dict) -> str:
    """Per wire: unfitted → fitted gap over the span (fitted in mm); '!' past the goal."""
    return "; ".join(f"{w['name']}: {pct(w['unfitted'])} → {pct(w['fitted'])} ({w['fitted_mm']:.3g} mm)"
                     + (f", {w['uncovered_samples']} samples uncovered" if w["uncovered_samples"] else "")
                     for w in r["wires"]) + ("" if r["fitted"] else f" (above {pct(r['tolerance_over_span'])})")


def row_text(name: str, r: dict, export: bool) -> str:
    """One table row of film ``name``."""
    if "error" in r:
        return f"| {name} | refused: {r['error']} |"
    c, k = r["clip"], r["check"]
    mirror = "–" if r["mirror_offset"] is None else f"{r['mirror_offset']:.2g}"
    check = f"{'yes' if k['passed'] else 'NO'} ({k['worst']} {k['worst_residual']:.2g} / {k['worst_tol']:.2g}" + \
        (f"; {len(k['failed'])} rows fail" if len(k["failed"]) > 1 else "") + ")"
    convex = "convex" if c["convex"] else f"NOT convex at {c['turn_at']}"
    text = (f"| {name} | {r['cells']} | {pct(r['covered'])} / {r['area_over_film']:.4f} | {wire_cell(r)} | "
            f"{pct(r['distance'])} at {r['worst']} | {r['steps']}, {r['fit_s']:.1f} s | {mirror} | {check} | "
            f"{c['clipped']}, {c['planarity_max']:.1e}, {convex} ({c['turn_max']:.1e}) | "
            f"{r['seconds']:.1f} / {r['unfitted_seconds']:.1f} |")
    if export:
        e = r["export"]
        if "error" in e:
            return text + f" export refused: {e['error']} | | | |"
        text += (f" {e['edge_beams']}, {e['edge_beam_total_m']:.5g} / {e['wire_length_m']:.5g} m | {e['step_rel']:.1e} / {e['ifc_qto_rel']:.1e} / {e['ifc_brep_rel']:.1e} | "
                 f"{e['placed']} of {e['parts']} ({e['clipped_nested']} clipped) on {e['sheets']}"
                 f"{'' if e['valid'] else ', INVALID'}{'' if e['reproducible'] else ', cut short'} | "
                 f"{e['export_s']:.1f} / {e['nest_s']:.1f} |")
    return text


def table(rows: list[tuple[str, dict]], export: bool) -> None:
    head = ("| film | cells | covered in plan / area over film | wire gap / span: unfitted → fitted (mm) | "
            "max node distance / span at node | fit steps, s | mirror offset (m) | check --wires 1e-9 "
            "(the row nearest or most past its tol) | clipped panels, planarity (m), convex (−sin worst turn) | s fitted / unfitted |")
    cols = 10
    if export:
        head += (" edge beams, their length / the wires' | edge-beam length vs schedule: STEP / IFC qty / IFC B-rep | panels nested "
                 "(clipped) on sheets | s export / nest |")
        cols += 4
    print()
    print(head)
    print("|" + "---|" * cols)
    for name, r in rows:
        print(row_text(name, r, export))


def run_case(name: str, export: bool, factor: float = 1.0) -> dict:
    """The film ``name`` of whole_film.py at its cell times ``factor``, fitted and unfitted."""
    corners, how, edge, cell = CASES[name]
    cell *= factor
    surf = film(corners, how, edge)
    res, seconds = solve(surf, cell)
    plain, plain_s = solve(surf, cell, fit_boundary=False)
    if isinstance(res, str):
        return {"error": res}
    r = measure(res, seconds, plain, plain_s)
    if export:
        try:
            r["export"] = export_and_nest(res.mesh, corners is not None, r["clip"]["clipped_faces"], factor)
        except SCMCError as exc:
            r["export"] = {"error": str(exc)[:80]}
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--export", action="store_true", help="export and nest each gridshell too")
    ap.add_argument("--cases", type=int, nargs="+", metavar="N",
                    help="only these films (0-5, in whole_film.py's order); not published")
    args = ap.parse_args()
    names = list(CASES)
    chosen = [names[i] for i in args.cases] if args.cases else names
    rows = []
    runs = [(name, 1.0) for name in chosen]
    while runs:
        name, factor = runs.pop(0)
        r = run_case(name, args.export, factor)
        label = name if factor == 1.0 else f"{name}, at {factor * CASES[name][3]:.3g} m (the edge length its refusal names)"
        rows.append((label, r))
        if factor == 1.0 and not r.get("fitted", True) and r.get("factor_under_hint") not in (None, 1.0):
            runs.insert(0, (name, r["factor_under_hint"]))     # the hint the refusal gives, tried
        brief = {k: v for k, v in r.items() if k != "clip"} | {"clip": {k: v for k, v in r.get("clip", {}).items()
                                                                      if k != "clipped_faces"}}
        print(json.dumps({"case": label, **brief}, default=str), flush=True)
    with recording() as printed:
        table(rows, args.export)
    if not args.cases:
        publish("wire_fit", printed.getvalue())


if __name__ == "__main__":
    main()
