"""Export of an S-CMC mesh as a steel-glass gridshell: STEP, DXF cut sheets, schedule, previews.

``export_gridshell`` checks the orthotropic edge offset (``offsets.py``), builds one prism per
beam, node connector and glass panel (``geometry.py``, ``panels.py``), writes them as one STEP
assembly (``step_direct.py``; ``step.py`` is the slower cadquery route giving the same parts),
checks every solid's B-rep (``brep.py``, build123d solids) with ``BRepCheck_Analyzer``, writes
a glTF preview with trimesh (``glb.py``) and writes everything into a fresh folder next to the
target, renamed into place only once all of it has succeeded.

Outputs in ``out_dir`` per chosen format (``formats.py``; default every installed one):
``gridshell.step``, ``panels/P<face>.dxf``, ``gridshell.glb``, ``gridshell.3dm``, ``gridshell.ifc``,
``report.html`` with ``render.png`` and ``node.png``; always ``schedule.csv``, ``types.csv`` (part
types, ``families.py``), ``offset-check.json`` and ``preview.png``.

Side convention (METHOD.md, last paragraph): G points to the convex side of M+, so the glass
goes on the +G side and the beams inside, between M and M − hG; the edge-line distances are the
same h and t·h as for M + hG.
"""

from __future__ import annotations

import csv
import io
import json
import math
import multiprocessing
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from scmc.errors import CheckFailed, SCMCError
from scmc.io import METRES_PER_UNIT, SCMCMesh, staged_folder
from scmc.progress import Progress

from .geometry import (BeamSet, NodeSet, Sizes, beam_prisms, connector_sizes, node_prisms, oriented,
                       rowdot, vertex_solid_points)
from .families import DEFAULT_TOL_MM, Families, gridshell_families, types_csv
from .offsets import OffsetReport, check_offsets
from .panels import DEFAULT_JOINT_M, FacePlanes, PanelOutline, face_planes, outlines_from, setback_polygons

STEEL_DENSITY = 7850.0   # kg/m³
GLASS_DENSITY = 2500.0   # kg/m³
DEFAULTS_M = {"beam_height": 0.12, "beam_width": 0.06, "joint": DEFAULT_JOINT_M, "glass_thickness": 0.012,
              "glass_gap": 0.005}
# Sizes below this fraction of the mean edge length make degenerate solids that OCCT refuses.
MIN_SIZE_FRACTION = 1e-6
STAGES = 7  # progress lines of one export
CHECKERS = 2  # processes running BRepCheck_Analyzer
STEP_WRITERS = ("direct", "cadquery")


@dataclass(frozen=True)
class ExportOptions:
    """Sizes in the mesh's units; ``None`` takes the default (given in metres, converted)."""

    beam_height: float | None = None     # h, family-1 beams (family 2: t·h); default 0.12 m
    beam_width: float | None = None      # b; default 0.06 m
    joint: float | None = None           # glass joint width; default 0.02 m
    glass_thickness: float | None = None  # default 0.012 m
    glass_gap: float | None = None       # clear gap between steel and glass; default 0.005 m
    force: bool = False                  # export even if the offset check fails
    tol: float = 1e-9                    # relative tolerance of the offset check
    preview: bool = True                 # preview.png
    glb: bool = True                     # gridshell.glb
    step_writer: str = "direct"          # "direct" (fast text writer) or "cadquery" (Assembly)
    formats: str | None = None           # comma-separated (formats.py); None: all installed
    type_tol_mm: float = DEFAULT_TOL_MM  # congruence tolerance of the part types
    nesting: str | None = None           # nesting folder summarised in report.html

    def resolved(self, units: str) -> dict[str, float]:
        """All sizes in ``units``, validated (positive and finite)."""
        out = {}
        for name, default in DEFAULTS_M.items():
            value = getattr(self, name)
            value = default / METRES_PER_UNIT[units] if value is None else value
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value <= 0:
                raise SCMCError(f"{name.replace('_', '-')} must be a positive number, got {value}")
            out[name] = float(value)
        return out


def check_size_scale(mesh: SCMCMesh, sizes_in: dict[str, float]) -> None:
    """Refuse sizes so small against the mesh that the solids would degenerate."""
    edges = mesh.vertices[mesh.edges]
    mean_edge = float(np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1).mean())
    least = MIN_SIZE_FRACTION * mean_edge
    for name, value in sizes_in.items():
        if value < least:
            raise SCMCError(f"--{name.replace('_', '-')} {value:g} {mesh.units} is too small "
                            f"for this mesh (minimum {least:.3g} {mesh.units}, 1e-6 of the "
                            f"mean edge length)")


@dataclass
class ExportResult:
    out_dir: Path
    counts: dict[str, int]
    timings: dict[str, float]
    sizes: Sizes
    glass_setback: float
    offsets: OffsetReport
    extra: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Gridshell:
    """All parts as prisms (mesh units), before any B-rep is made."""

    sizes: Sizes
    beams: BeamSet
    nodes: NodeSet
    planes: FacePlanes
    panel_polys: np.ndarray     # (F, 4, 3) set-back outlines in the face planes
    glass_base: np.ndarray      # (F, 4, 3) underside of the glass
    glass_offset: np.ndarray    # (F, 3)
    glass_setback: float        # distance of the glass underside from the face planes
    outlines: list[PanelOutline]


def build_gridshell(mesh: SCMCMesh, sizes_in: dict[str, float], force: bool = False) -> Gridshell:
    """Every beam, node and panel prism for the resolved sizes (mesh units).

    Faces must be tangential (S-CMC); with ``force`` a misfit is tolerated and the panels use
    the least-squares incircle."""
    sizes = connector_sizes(mesh, sizes_in["beam_height"], sizes_in["beam_width"], side=-1)
    beams = beam_prisms(mesh, sizes)
    nodes = node_prisms(mesh, sizes)
    planes = face_planes(mesh, glass_side=-sizes.side)
    if not force and np.any(planes.residual > 1e-6):
        f = int(np.argmax(planes.residual))
        raise SCMCError(f"face {f} has no incircle (misfit {planes.residual[f]:.2e} of its edge "
                        "length): not an S-CMC mesh")
    joint = sizes_in["joint"]
    polys = setback_polygons(mesh, planes, joint / 2)
    setback = glass_setback(mesh, planes, vertex_solid_points(beams, nodes, mesh)) + sizes_in["glass_gap"]
    thick = sizes_in["glass_thickness"]
    check_glass_joints(mesh, planes, setback + thick, joint / 2)
    base = polys + setback * planes.normal[:, None]
    return Gridshell(sizes=sizes, beams=beams, nodes=nodes, planes=planes, panel_polys=polys,
                     glass_base=base, glass_offset=thick * planes.normal, glass_setback=setback,
                     outlines=outlines_from(mesh, planes, polys, joint))


def glass_setback(mesh: SCMCMesh, planes: FacePlanes, vertex_points: list[np.ndarray]) -> float:
    """Largest height, over all faces, of any steel corner at a face's nodes above its plane.

    Beams and connectors are convex prisms (or star prisms whose corners bound them), so the
    glass underside clears all steel attached to a face once it lies above every such corner.
    """
    worst = 0.0
    for f, loop in enumerate(planes.loops):
        pts = np.concatenate([vertex_points[v] for v in loop])
        h = (pts - mesh.vertices[loop[0]]) @ planes.normal[f]
        worst = max(worst, float(h.max()))
    return worst


def check_glass_joints(mesh: SCMCMesh, planes: FacePlanes, top: float, half_joint: float) -> None:
    """Neighbouring panels must not touch where the surface folds towards the glass.

    Two panels lifted to height ``top`` over faces folding by φ towards the glass side come
    top·tan(φ/2) closer to the shared edge; that must stay below the half joint.
    """
    keys = np.sort(np.stack([planes.loops, np.roll(planes.loops, -1, axis=1)], -1), -1).reshape(-1, 2)
    face_of = np.repeat(np.arange(mesh.n_faces), 4)
    order = np.lexsort((keys[:, 1], keys[:, 0]))
    k, fo = keys[order], face_of[order]
    same = np.all(k[1:] == k[:-1], axis=1)
    fa, fb = fo[:-1][same], fo[1:][same]
    na, nb = planes.normal[fa], planes.normal[fb]
    rise = rowdot(mesh.vertices[mesh.faces[fb]].mean(axis=1) - mesh.vertices[k[:-1][same][:, 0]], na)
    phi = np.arccos(np.clip(rowdot(na, nb), -1, 1))
    need = np.where(rise > 0, top * np.tan(phi / 2), 0.0)
    if need.size and need.max() >= half_joint:
        i = int(np.argmax(need))
        raise SCMCError(f"glass panels P{fa[i]} and P{fb[i]} would touch over their shared edge "
                        f"(fold {math.degrees(phi[i]):.1f}°); use a wider --joint")


def part_prisms(mesh: SCMCMesh, shell: Gridshell) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
    """(name, kind, base, offset) of every part, beams first, then nodes, then panels, each base
    counter-clockwise about its offset (oriented in batches: per part it costs more than the
    writers that use it)."""
    b = shell.beams
    beams = oriented(b.base, b.offset)
    panels = oriented(shell.glass_base, shell.glass_offset)
    nodes: list[np.ndarray] = list(shell.nodes.base)
    sizes = np.array([len(x) for x in nodes])
    for n in np.unique(sizes):
        sel = np.flatnonzero(sizes == n)
        for v, base in zip(sel, oriented(np.stack([nodes[v] for v in sel]), shell.nodes.offset[sel])):
            nodes[v] = base
    out = [(f"B{e}-F{int(mesh.family[e])}", f"beam-{int(mesh.family[e])}", beams[e], b.offset[e])
           for e in range(mesh.n_edges)]
    out += [(f"N{v}", "node", nodes[v], shell.nodes.offset[v]) for v in range(mesh.n_vertices)]
    out += [(f"P{f}", "panel", panels[f], shell.glass_offset[f]) for f in range(mesh.n_faces)]
    return out


def schedule_rows(mesh: SCMCMesh, shell: Gridshell, sizes_in: dict[str, float],
                  families: Families | None = None) -> list[dict]:
    """One row per beam, node and panel, lengths in metres and masses in kilograms (and the
    part type when ``families`` are given)."""
    rows = _schedule_rows(mesh, shell, sizes_in)
    if families is not None:
        labels = families.labels_by_name()
        rows = [{"kind": r["kind"], "id": r["id"], "type": labels[r["id"]], **r} for r in rows]
    return rows


def _schedule_rows(mesh: SCMCMesh, shell: Gridshell, sizes_in: dict[str, float]) -> list[dict]:
    m = METRES_PER_UNIT[mesh.units]
    b = shell.beams
    rows: list[dict] = []
    beam_len = 0.5 * (b.length_top + b.length_bottom)
    beam_vol = b.volume
    for e in range(mesh.n_edges):
        rows.append({"kind": "beam", "id": f"B{e}-F{int(mesh.family[e])}", "family": int(mesh.family[e]),
                     "length_m": beam_len[e] * m, "height_m": b.section_height[e] * m,
                     "width_m": shell.sizes.width * m, "volume_m3": beam_vol[e] * m ** 3,
                     "mass_kg": beam_vol[e] * m ** 3 * STEEL_DENSITY})
    node_vol = shell.nodes.volume
    for v in range(mesh.n_vertices):
        rows.append({"kind": "node", "id": f"N{v}", "valence": int(shell.nodes.valence[v]),
                     "axis_length_m": shell.nodes.axis_length[v] * m, "volume_m3": node_vol[v] * m ** 3,
                     "mass_kg": node_vol[v] * m ** 3 * STEEL_DENSITY})
    t = sizes_in["glass_thickness"]
    for p in shell.outlines:
        area = p.area_mm2 * 1e-6
        w, h = p.size_mm
        rows.append({"kind": "panel", "id": p.name, "area_m2": area,
                     "perimeter_m": p.perimeter_mm * 1e-3, "incircle_radius_m": p.inradius_mm * 1e-3,
                     "bbox_x_m": w * 1e-3, "bbox_y_m": h * 1e-3, "thickness_m": t * m,
                     "volume_m3": area * t * m, "mass_kg": area * t * m * GLASS_DENSITY})
    return rows


SCHEDULE_COLUMNS = ("kind", "id", "type", "family", "valence", "length_m", "height_m", "width_m",
                    "axis_length_m", "area_m2", "perimeter_m", "incircle_radius_m", "bbox_x_m",
                    "bbox_y_m", "thickness_m", "volume_m3", "mass_kg")


def schedule_csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    columns = [c for c in SCHEDULE_COLUMNS if c != "type" or (rows and "type" in rows[0])]
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.10g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()


def _side_outputs(mesh: SCMCMesh, shell: Gridshell, folder: str, formats: tuple[str, ...],
                  preview: bool, types: dict[str, str] | None) -> None:
    """DXF sheets, PNG and glTF previews: numpy/ezdxf/matplotlib/trimesh only, no OCCT, so
    it can run in a forked process."""
    if "dxf" in formats:
        from .dxf import write_panel_dxfs

        write_panel_dxfs(shell.outlines, os.path.join(folder, "panels"), types)
    if "glb" in formats:
        from .glb import write_glb

        write_glb(mesh, shell, os.path.join(folder, "gridshell.glb"))
    if preview:
        from .preview import write_preview

        write_preview(mesh, shell.panel_polys, os.path.join(folder, "preview.png"))


def _write_3dm(mesh: SCMCMesh, shell: Gridshell, rows: list[dict], families: Families, folder: str,
               prisms: list) -> None:
    from .writers.rhino import write_3dm

    write_3dm(mesh, shell, rows, os.path.join(folder, "gridshell.3dm"), families, prisms)


def _write_ifc(mesh: SCMCMesh, shell: Gridshell, rows: list[dict], families: Families, folder: str,
               prisms: list) -> None:
    from .writers.ifc import write_ifc

    write_ifc(mesh, shell, rows, os.path.join(folder, "gridshell.ifc"), families, prisms)


def _write_report(mesh: SCMCMesh, shell: Gridshell, rows: list[dict], families: Families,
                  report: OffsetReport, folder: str, options: ExportOptions,
                  nesting: Path | None) -> None:
    """``render.png``, ``node.png`` and ``report.html`` (which embeds them)."""
    from scmc.checks import check_mesh

    from .writers.render import render_gridshell, render_node
    from .writers.report import write_report

    out = Path(folder)
    render_gridshell(mesh, shell, out / "render.png")
    v = render_node(mesh, shell, out / "node.png")
    pictures = [((out / "render.png").read_bytes(), "the gridshell: beams per family, node connectors, "
                 "glass (translucent)"),
                ((out / "node.png").read_bytes(), f"node N{v} from inside: the torsion-free connector, "
                 "its fins in the beam planes, the beams and the glass above")]
    write_report(out / "report.html", mesh, rows, report, check_mesh(mesh), families,
                 tol_mm=options.type_tol_mm, pictures=pictures, nesting=nesting)


def nesting_folder(out_dir: Path, given: str | None, n_faces: int) -> Path | None:
    """The nesting folder for the report: ``given``, or a ``nesting`` folder beside ``out_dir``
    that holds a ``nesting.csv`` of as many panels as the mesh has faces."""
    if given is not None:
        folder = Path(given)
        if not (folder / "nesting.csv").is_file():
            raise SCMCError(f"--nesting {given}: no nesting.csv in that folder")
        return folder
    folder = out_dir.parent / "nesting"
    try:
        with open(folder / "nesting.csv", encoding="utf-8") as fh:
            return folder if sum(1 for _ in fh) - 1 == n_faces else None
    except OSError:
        return None


def export_gridshell(mesh: SCMCMesh, out_dir: str | os.PathLike, options: ExportOptions = ExportOptions(),
                     progress: Progress | None = None) -> ExportResult:
    """Check, build and write the gridshell of ``mesh`` into ``out_dir`` (see module docstring).

    Raises :class:`CheckFailed` when the offset check fails (unless ``options.force``) and
    :class:`SCMCError` for bad sizes or an unwritable folder; nothing is left behind then.
    """
    progress = progress or Progress(STAGES, enabled=False)
    out_dir = Path(out_dir)
    sizes_in = options.resolved(mesh.units)
    check_size_scale(mesh, sizes_in)
    timings: dict[str, float] = {}
    clock = time.perf_counter()

    if not (isinstance(options.tol, (int, float)) and options.tol > 0):
        raise SCMCError(f"tolerance must be a positive number, got {options.tol}")
    if options.step_writer not in STEP_WRITERS:
        raise SCMCError(f"step writer must be 'direct' or 'cadquery', got {options.step_writer!r}")
    from .formats import resolve_formats

    formats = tuple(f for f in resolve_formats(options.formats) if f != "glb" or options.glb)
    if not (isinstance(options.type_tol_mm, (int, float)) and options.type_tol_mm > 0):
        raise SCMCError(f"type tolerance must be a positive number of mm, got {options.type_tol_mm}")
    nesting = nesting_folder(out_dir, options.nesting, mesh.n_faces) if "report" in formats else None
    with progress.stage("offset check on every node"):
        report = check_offsets(mesh, sizes_in["beam_height"], tol=options.tol, side=-1)
        if not report.ok and not options.force:
            raise CheckFailed(report.summary() + "; use --force to export anyway")
    timings["check_s"] = time.perf_counter() - clock

    clock = time.perf_counter()
    with progress.stage("beam, node and panel geometry"):
        shell = build_gridshell(mesh, sizes_in, force=options.force)
    timings["geometry_s"] = time.perf_counter() - clock

    with staged_folder(out_dir) as tmp:
        result = _write_all(mesh, shell, sizes_in, report, tmp, options, formats, nesting, progress,
                            timings)
    result.out_dir = out_dir
    return result


def _write_all(mesh: SCMCMesh, shell: Gridshell, sizes_in: dict[str, float], report: OffsetReport,
               tmp: Path, options: ExportOptions, formats: tuple[str, ...], nesting: Path | None,
               progress: Progress, timings: dict[str, float]) -> ExportResult:
    """Write every output into the fresh folder ``tmp``.

    Forked processes share the work: ``CHECKERS`` of them rebuild every solid as a B-rep and
    run BRepCheck_Analyzer on it (they start first, needing nothing else); then this process
    finds the part types, which the DXF labels, the schedule and the trade formats carry, and
    forks one process each for the DXF sheets with the previews, the 3dm, the IFC and the
    report, while it writes the STEP text and the tables itself (none of them needs the
    others' results until the end)."""
    items = part_prisms(mesh, shell)
    n = len(items)
    forked: list = []
    check = None
    try:
        if "step" in formats:
            # imported before forking, so the checkers inherit build123d
            from . import brep  # noqa: F401

            if options.step_writer == "direct":
                # two checkers: the B-rep check is the longest task and this leaves no core idle
                check = [_fork(_check_solids, items[k::CHECKERS]) for k in range(CHECKERS)]
                forked += check
        clock = time.perf_counter()
        with progress.stage(f"part types of {n} parts (tolerance {options.type_tol_mm:g} mm)"):
            families = gridshell_families(mesh, shell, options.type_tol_mm)
            rows = schedule_rows(mesh, shell, sizes_in, families)
        timings["types_s"] = time.perf_counter() - clock
        writers = {"dxf/previews": _fork(_side_outputs, mesh, shell, str(tmp), formats, options.preview,
                                         families.labels_by_name())}
        if "3dm" in formats:
            writers["3dm"] = _fork(_write_3dm, mesh, shell, rows, families, str(tmp), items)
        if "ifc" in formats:
            writers["IFC"] = _fork(_write_ifc, mesh, shell, rows, families, str(tmp), items)
        if "report" in formats:
            writers["report"] = _fork(_write_report, mesh, shell, rows, families, report, str(tmp),
                                      options, nesting)
        forked += list(writers.values())
        clock = time.perf_counter()
        if "step" in formats and options.step_writer == "direct":
            with progress.stage(f"STEP assembly of {n} solids"):
                from .step_direct import iter_records, write_step_direct

                write_step_direct(iter_records(items), tmp / "gridshell.step", mesh.units)
        elif "step" in formats:
            with progress.stage(f"STEP assembly of {n} solids (cadquery)"):
                from .step import write_step

                write_step(_checked_parts(items), tmp / "gridshell.step", mesh.units)
        else:
            with progress.stage("STEP not chosen"):
                pass
        timings["step_s"] = time.perf_counter() - clock
        clock = time.perf_counter()
        with progress.stage("schedule, part types and offset report"):
            (tmp / "schedule.csv").write_text(schedule_csv(rows), encoding="utf-8")
            mm = METRES_PER_UNIT[mesh.units] / METRES_PER_UNIT["mm"]
            (tmp / "types.csv").write_text(types_csv(families, rows, mm), encoding="utf-8")
            (tmp / "offset-check.json").write_text(
                json.dumps(report.to_json_dict(), indent=1, allow_nan=False) + "\n", encoding="utf-8")
        timings["files_s"] = time.perf_counter() - clock
        clock = time.perf_counter()
        with progress.stage(f"validity of {n} solids (BRepCheck_Analyzer)"):
            if check is not None:
                bad = sorted(name for c in check for name in _join(c, "checking the solids"))
                if bad:
                    raise SCMCError(f"{len(bad)} invalid solid(s), first {', '.join(bad[:5])}")
        timings["validity_s"] = time.perf_counter() - clock
        clock = time.perf_counter()
        with progress.stage(", ".join(writers)):
            for what, proc in writers.items():
                _join(proc, f"writing the {what}")
        timings["writers_s"] = time.perf_counter() - clock
    finally:
        for proc in forked:
            if proc[0].is_alive():
                proc[0].terminate()
                proc[0].join()
    counts = {"beams": mesh.n_edges, "nodes": mesh.n_vertices, "panels": mesh.n_faces,
              "solids": n, "dxf": mesh.n_faces if "dxf" in formats else 0, "types": families.n_types}
    return ExportResult(out_dir=tmp, counts=counts, timings=timings, sizes=shell.sizes,
                        glass_setback=shell.glass_setback, offsets=report,
                        extra={"formats": formats, "families": families.summary()})


def _fork(target, *args):
    """Run ``target(*args)`` in a forked process; its return value comes back through a pipe."""
    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)

    def run() -> None:
        try:
            send.send(("ok", target(*args)))
        except Exception as exc:  # reported by the parent as one line
            send.send(("error", str(exc) or exc.__class__.__name__))
        send.close()

    proc = ctx.Process(target=run, daemon=True)
    proc.start()
    send.close()
    return proc, recv


def _join(proc_pipe, what: str):
    proc, recv = proc_pipe
    try:
        status, value = recv.recv()
    except EOFError:
        status, value = "error", "the process ended without a result"
    proc.join()
    if status != "ok" or proc.exitcode != 0:
        raise SCMCError(f"{what} failed: {value if status != 'ok' else f'exit code {proc.exitcode}'}")
    return value


def _check_solids(items: list) -> list[str]:
    """Names of the parts whose B-rep fails BRepCheck_Analyzer."""
    from .brep import is_valid, prism_solid

    return [name for name, _, base, off in items if not is_valid(prism_solid(base, off))]


def _checked_parts(items: list) -> list:
    """A :class:`step.Part` (build123d solid) per item, each checked with BRepCheck_Analyzer."""
    from .brep import is_valid, prism_solid
    from .step import Part

    parts = [Part(name, kind, prism_solid(base, off)) for name, kind, base, off in items]
    bad = [p.name for p in parts if not is_valid(p.solid)]
    if bad:
        raise SCMCError(f"{len(bad)} invalid solid(s), first {', '.join(bad[:5])}")
    return parts
