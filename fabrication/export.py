"""Export of an S-CMC mesh as a steel-glass gridshell: STEP, DXF, glTF, 3dm, IFC, report, schedule.

``export_gridshell`` checks the orthotropic edge offset (:mod:`fabrication.offsets`), builds the
gridshell model (:mod:`fabrication.gridshell`: one prism per beam, node connector and glass
panel), finds its part types (:mod:`fabrication.families`), writes it in every chosen format
(:data:`fabrication.formats.FORMATS`, each over its writers of :mod:`fabrication.writers`: STEP
by the direct writer or the slower cadquery route giving the same parts, glTF, DXF sheets,
Rhino 3dm, IFC4, the report page with its rendered pictures) with the schedule and types CSV,
offset report and preview, checks every solid's B-rep (:mod:`fabrication.brep`) with
``BRepCheck_Analyzer``, and does all of it in a fresh folder next to the target, renamed into
place only once everything has succeeded (:func:`scmc.staging.staged_folder`).

Outputs in ``out_dir`` per chosen format (:mod:`fabrication.formats`; default every installed
one): ``gridshell.step``, ``panels/P<face>.dxf``, ``gridshell.glb``, ``gridshell.3dm``,
``gridshell.ifc``, ``report.html`` with ``render.png`` and ``node.png``; always ``schedule.csv``,
``types.csv``, ``offset-check.json`` and ``preview.png`` (unless no preview is asked for).
"""

from __future__ import annotations

import math
import multiprocessing
import os
from collections.abc import Callable, Mapping, MutableSequence, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from multiprocessing.connection import wait
from pathlib import Path

import numpy as np

from scmc.checks import check_mesh
from scmc.clipping import wires_from_meta
from scmc.errors import CheckFailed, SCMCError
from scmc.interrupts import deferred_signals
from scmc.scmc_mesh import METRES_PER_UNIT, SCMCMesh
from scmc.progress import Progress
from scmc.stages import Stages
from scmc.staging import output_folder, staged_folder
from scmc.validation import length_for_mesh

from .families import DEFAULT_TOL_MM, Families, gridshell_families
from .formats import FORMATS, SIDE, Format, WriteContext, refuse_invalid, resolve_formats
from .geometry import Sizes
from .gridshell import Gridshell, PrismItem, SectionSizes, exported_gridshell, prism_items
from .offsets import OffsetReport, check_offsets
from .panels import DEFAULT_JOINT_M
from .processes import Forked, fork_call
from .schedule import ScheduleRow, schedule_rows
from .site import local_mesh

DEFAULTS_M = {"beam_height": 0.12, "beam_width": 0.06, "joint": DEFAULT_JOINT_M, "glass_thickness": 0.012,
              "glass_gap": 0.005}
STAGES = 7  # progress lines of one export
CHECKERS = 2  # processes running BRepCheck_Analyzer
CHECK_POLL = 0.2  # s between two looks at the checkers' counts


class StepWriter(StrEnum):
    """How gridshell.step is written: the fast text writer of the prisms, or cadquery's Assembly."""

    DIRECT = "direct"
    CADQUERY = "cadquery"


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
    step_writer: StepWriter = StepWriter.DIRECT
    formats: str | None = None           # comma-separated (formats.py); None: all installed
    type_tol_mm: float = DEFAULT_TOL_MM  # congruence tolerance of the part types
    nesting: str | None = None           # nesting folder summarised in report.html
    analysis: str | None = None          # 'scmc-fab analyse' folder shown in report.html
    edge_beam_height: float | None = None  # edge beam along a fixed wire; default the beam height h
    edge_beam_width: float | None = None   # default the beam width b

    def resolved(self, units: str) -> SectionSizes:
        """All sizes in ``units``, validated (positive and finite)."""
        out = {}
        for name, default in DEFAULTS_M.items():
            value = getattr(self, name)
            value = default / METRES_PER_UNIT[units] if value is None else value
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value <= 0:
                raise SCMCError(f"{name.replace('_', '-')} must be a positive number, got {value}")
            out[name] = float(value)
        return SectionSizes(**out)

    def edge_beam_sizes(self, sizes: SectionSizes) -> tuple[float, float]:
        """(height, width) of the edge beam in the mesh's units, validated; the beam section
        (h, b) by default."""
        out = []
        for name, default in (("edge_beam_height", sizes.beam_height), ("edge_beam_width", sizes.beam_width)):
            value = getattr(self, name)
            value = default if value is None else value
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value <= 0:
                raise SCMCError(f"{name.replace('_', '-')} must be a positive number, got {value}")
            out.append(float(value))
        return out[0], out[1]

    def check(self) -> None:
        """Refuse a tolerance or STEP writer that is not one of the accepted values."""
        if not (isinstance(self.tol, (int, float)) and self.tol > 0):
            raise SCMCError(f"tolerance must be a positive number, got {self.tol}")
        if self.step_writer not in tuple(StepWriter):
            raise SCMCError(f"step writer must be 'direct' or 'cadquery', got {self.step_writer!r}")
        if not (isinstance(self.type_tol_mm, (int, float)) and self.type_tol_mm > 0):
            raise SCMCError(f"type tolerance must be a positive number of mm, got {self.type_tol_mm}")

    def chosen_formats(self) -> tuple[str, ...]:
        """The formats to write (:func:`fabrication.formats.resolve_formats`), glTF dropped
        when ``glb`` is off."""
        chosen = resolve_formats(self.formats)
        if not self.glb and self.formats is not None and "glb" in chosen:
            raise SCMCError("--formats asks for glb and --no-glb refuses it: give one of them")
        return tuple(f for f in chosen if f != "glb" or self.glb)


def check_size_scale(mesh: SCMCMesh, sizes: SectionSizes | Mapping[str, float]) -> None:
    """Refuse a mesh with zero-length edges (no solid can be built on it, even with
    ``--force``), sizes so small against the mesh that the solids would degenerate, and sizes
    larger than the whole mesh (whose prisms would overflow the geometry); ``sizes`` may name
    only some sizes (those a command takes)."""
    edges = mesh.vertices[mesh.edges]
    lengths = np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1)
    if not lengths.min() > 0:
        e = int(np.argmin(lengths))
        raise SCMCError(f"edge {e} (nodes {mesh.edges[e, 0]}, {mesh.edges[e, 1]}) has zero length: "
                        "the mesh is degenerate")
    # |G_v| = 1/cos R_v >= 1 on every S-CMC mesh; a zero G leaves the node axis undefined
    g = np.linalg.norm(mesh.gauss, axis=1)
    if not g.min() > 0:
        v = int(np.argmin(g))
        raise SCMCError(f"node {v} has a zero Gauss vector: its node axis and beam planes are "
                        "undefined, no solid can be built")
    for name, value in sizes.items():
        length_for_mesh(value, f"--{name.replace('_', '-')}", mesh.vertices, mesh.edges, mesh.units)


def verify_mesh(mesh: SCMCMesh, tol: float, force: bool = False):
    """The verification of ``scmc-fab check``: a mesh it rejects is not exported (unless
    ``force``); returns its report."""
    report = check_mesh(mesh, tol=tol)
    if not report.ok and not force:
        raise CheckFailed(f"check failed: {report.summary()}; use --force to export anyway")
    return report


@dataclass
class ExportResult:
    out_dir: Path
    counts: dict[str, int]
    timings: dict[str, float]
    sizes: Sizes
    glass_setback: float
    offsets: OffsetReport
    extra: dict = field(default_factory=dict)


def export_gridshell(mesh: SCMCMesh, out_dir: str | os.PathLike, options: ExportOptions = ExportOptions(),
                     progress: Progress | None = None,
                     inputs: Sequence[str | os.PathLike] = ()) -> ExportResult:
    """Check, build and write the gridshell of ``mesh`` into ``out_dir`` (see module docstring).

    Raises :class:`CheckFailed` when the mesh fails its invariants or the offset check (unless
    ``options.force``) and :class:`SCMCError` for bad sizes or an output folder that may not
    be replaced (:func:`scmc.staging.output_folder`: ``inputs`` are the files it must not
    hold); nothing is left behind then.
    """
    stages = Stages(progress or Progress(STAGES, enabled=False))
    out_dir = Path(out_dir)
    output_folder(out_dir, options.force, inputs)   # refused before the work, not after
    sizes = options.resolved(mesh.units)
    check_size_scale(mesh, sizes)
    options.check()
    formats = options.chosen_formats()
    nesting = nesting_folder(out_dir, options.nesting, mesh.n_faces) if "report" in formats else None
    with stages.stage("check_s", "invariants and offset check on every node"):
        invariants = verify_mesh(mesh, options.tol, options.force)
        report = check_offsets(mesh, sizes.beam_height, tol=options.tol, side=-1)
        if not report.ok and not options.force:
            raise CheckFailed(report.summary() + "; use --force to export anyway")
    # checked where it sits (with its coordinates' resolution), built about its site origin
    mesh, origin = local_mesh(mesh)
    wires = wires_from_meta(mesh.meta)
    edge_sizes = options.edge_beam_sizes(sizes)   # refused even where no wire needs them
    with stages.stage("geometry_s", "beam, node and panel geometry"):
        shell = exported_gridshell(mesh, sizes, wires, origin, edge_sizes, options.force)
        if wires is not None and options.nesting is None and "report" in formats:
            nesting = nesting_folder(out_dir, None, len(shell.cut.panel_faces))
    with staged_folder(out_dir, "export", options.force, inputs) as tmp:
        families = _write_all(mesh, shell, sizes, (report, invariants), tmp, options, formats,
                              nesting, stages, origin)
    counts = part_counts(mesh, shell, formats)
    counts["types"] = families.n_types
    extra = {"formats": formats, "families": families.summary(), "site_origin": origin.tolist()}
    if shell.cut is not None:
        extra["clipping"] = {**shell.cut.clipping.info, "dropped": shell.cut.dropped}
    return ExportResult(out_dir=out_dir, counts=counts, timings=stages.timings, sizes=shell.sizes,
                        glass_setback=shell.glass_setback, offsets=report, extra=extra)


def part_counts(mesh: SCMCMesh, shell: Gridshell, formats: tuple[str, ...]) -> dict[str, int]:
    """Beams, nodes, panels (and edge-beam segments when cut at wires), solids and DXF sheets."""
    cut = shell.cut
    if cut is None:
        n = mesh.n_edges + mesh.n_vertices + mesh.n_faces
        return {"beams": mesh.n_edges, "nodes": mesh.n_vertices, "panels": mesh.n_faces,
                "solids": n, "dxf": mesh.n_faces if "dxf" in formats else 0}
    counts = cut.counts()
    return {**counts, "solids": sum(counts.values()), "dxf": counts["panels"] if "dxf" in formats else 0}


def analysis_folder(given: str | None) -> Path | None:
    """The analysis folder for the report (``scmc-fab analyse`` output), checked to hold its
    ``analysis.json``."""
    if given is None:
        return None
    folder = Path(given)
    if not (folder / "analysis.json").is_file():
        raise SCMCError(f"--analysis {given}: no analysis.json in that folder")
    return folder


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


def _write_all(mesh: SCMCMesh, shell: Gridshell, sizes: SectionSizes, reports: tuple,
               tmp: Path, options: ExportOptions, formats: tuple[str, ...], nesting: Path | None,
               stages: Stages, origin: np.ndarray | None = None) -> Families:
    """Write every output into the fresh folder ``tmp``; returns the part types.

    Forked processes share the work: ``CHECKERS`` of them rebuild every solid as a B-rep and
    run BRepCheck_Analyzer on it (they start first, needing nothing else); then this process
    finds the part types, which the DXF labels, the schedule and the trade formats carry, and
    forks one process per writing process of the chosen formats (:data:`FORMATS`: the DXF
    sheets with the previews, the 3dm, the IFC, the report), while it writes the STEP text
    and the tables itself (none of them needs the others' results until the end).
    ``reports`` are the offset check and the invariants, verified where the mesh sits
    (``mesh`` is about its site ``origin``)."""
    report, invariants = reports
    items = prism_items(mesh, shell)
    forked: list[Forked] = []
    checkers: list[Forked] = []
    checked: Sequence[int] = ()    # solids each checker has checked so far (shared memory)
    try:
        if "step" in formats:
            # imported before forking, so the checkers inherit OCP (not build123d, which the
            # direct writer does not need); an interrupt inside OCCT's initialisation would
            # surface as ImportError: defer it
            with deferred_signals():
                from . import brep  # noqa: F401

            if options.step_writer == "direct":
                # two checkers: the B-rep check is the longest task and this leaves no core idle
                checked = multiprocessing.get_context("fork").RawArray("q", CHECKERS)
                checkers = [fork_call(_invalid_solids, items[k::CHECKERS], checked, k)
                            for k in range(CHECKERS)]
                forked += checkers
        with stages.stage("types_s", f"part types of {len(items)} parts "
                                     f"(tolerance {options.type_tol_mm:g} mm)"):
            families = gridshell_families(mesh, shell, options.type_tol_mm)
            rows = schedule_rows(mesh, shell, sizes, families)
        ctx = WriteContext(mesh, shell, rows, families, tmp, options, items, reports, origin, nesting,
                           analysis_folder(options.analysis) if "report" in formats else None,
                           stages.progress)
        chosen = [FORMATS[name] for name in formats]
        writers = {label: fork_call(_write_formats, ctx, group)
                   for label, group in _processes(chosen, options.preview).items()}
        forked += writers.values()
        inline = [f for f in chosen if f.process is None]
        for fmt in inline:
            with stages.stage(f"{fmt.name}_s", fmt.label(ctx) if fmt.label else fmt.description):
                fmt.write(ctx)
        if "step" not in formats:
            with stages.stage("step_s", "no STEP (not among the formats)"):
                pass
        with stages.stage("files_s", "schedule, part types and offset report"):
            _write_tables(mesh, families, rows, report, tmp, origin)
        with stages.stage("validity_s", f"validity of {len(items)} solids (BRepCheck_Analyzer)"):
            if checkers and stages.progress.enabled:
                _count_checks(checkers, checked, len(items), stages.progress)
            bad = sorted(name for c in checkers for name in c.result("checking the solids"))
            refuse_invalid(bad)
        with stages.stage("writers_s", ", ".join(writers)):
            for what, proc in writers.items():
                proc.result(f"writing the {what}")
    finally:
        for proc in forked:
            proc.stop()
    return families


def _processes(chosen: list[Format], preview: bool) -> dict[str, list[Callable[[WriteContext], None]]]:
    """The writers of each forked process, processes in the order of their first format; the
    DXF sheets' process always runs (the preview is written there, when asked for)."""
    processes: dict[str, list[Callable[[WriteContext], None]]] = {SIDE: []}
    for fmt in chosen:
        if fmt.process is not None:
            processes.setdefault(fmt.process, []).append(fmt.write)
    if preview:
        processes[SIDE].append(_write_preview)
    return processes


def _write_formats(ctx: WriteContext, writers: list[Callable[[WriteContext], None]]) -> None:
    """The writers of one forked process, in turn."""
    for write in writers:
        write(ctx)


def _write_preview(ctx: WriteContext) -> None:
    from .writers.preview import write_preview

    cut = ctx.shell.cut
    if cut is None:
        write_preview(ctx.mesh, ctx.shell.panel_polys, ctx.folder / "preview.png")
    else:
        write_preview(ctx.mesh, cut.panel_polys, ctx.folder / "preview.png", cut.clipping.edge_parts)


def _write_tables(mesh: SCMCMesh, families: Families, rows: list[ScheduleRow], report: OffsetReport,
                  folder: Path, origin: np.ndarray | None = None) -> None:
    from .writers.offset_report import write_offset_report
    from .writers.schedule_csv import write_schedule_csv
    from .writers.types_csv import write_types_csv

    write_schedule_csv(rows, folder / "schedule.csv")
    write_types_csv(families, rows, METRES_PER_UNIT[mesh.units] / METRES_PER_UNIT["mm"],
                    folder / "types.csv")
    write_offset_report(report, folder / "offset-check.json", origin)


def _invalid_solids(items: list[PrismItem], checked: MutableSequence[int], k: int) -> list[str]:
    """Names of the parts whose B-rep fails BRepCheck_Analyzer; ``checked[k]`` counts the
    parts checked so far, for the parent's progress bar."""
    from .brep import is_valid, prism_shape

    bad = []
    for i, (name, _, base, off) in enumerate(items, 1):
        if not is_valid(prism_shape(base, off)):
            bad.append(name)
        checked[k] = i
    return bad


def _count_checks(checkers: list[Forked], checked: Sequence[int], total: int,
                  progress: Progress) -> None:
    """Wait for the checkers, counting the solids they have checked on a bar of the running
    stage (read from their shared counters every ``CHECK_POLL`` seconds)."""
    bar = progress.bar(total, "solids checked")
    pending = [c.pipe for c in checkers]
    while pending:
        ready = wait(pending, timeout=CHECK_POLL)
        pending = [p for p in pending if p not in ready]
        bar.advance(sum(checked) - bar.done)
