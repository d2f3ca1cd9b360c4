"""Export of an S-CMC mesh as a steel-glass gridshell: STEP, DXF cut sheets, schedule, previews.

``export_gridshell`` checks the orthotropic edge offset (:mod:`fabrication.offsets`), builds the
gridshell model (:mod:`fabrication.gridshell`: one prism per beam, node connector and glass
panel), writes it with the writers of :mod:`fabrication.writers` (STEP by the direct writer or
the slower cadquery route giving the same parts, glTF, DXF sheets, schedule CSV, offset report,
preview), checks every solid's B-rep (:mod:`fabrication.brep`) with ``BRepCheck_Analyzer``, and
does all of it in a fresh folder next to the target, renamed into place only once everything
has succeeded (:func:`scmc.staging.staged_folder`).

Outputs in ``out_dir``: ``gridshell.step``, ``gridshell.glb``, ``panels/P<face>.dxf``,
``schedule.csv``, ``offset-check.json``, ``preview.png``.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from scmc.errors import CheckFailed, SCMCError
from scmc.model import METRES_PER_UNIT, SCMCMesh
from scmc.progress import Progress
from scmc.staging import staged_folder

from .geometry import Sizes, oriented
from .gridshell import Gridshell, build_gridshell, gridshell_parts
from .offsets import OffsetReport, check_offsets
from .panels import DEFAULT_JOINT_M
from .processes import Forked, fork_call

DEFAULTS_M = {"beam_height": 0.12, "beam_width": 0.06, "joint": DEFAULT_JOINT_M, "glass_thickness": 0.012,
              "glass_gap": 0.005}
# Sizes below this fraction of the mean edge length make degenerate solids that OCCT refuses.
MIN_SIZE_FRACTION = 1e-6
STAGES = 6  # progress lines of one export
CHECKERS = 2  # processes running BRepCheck_Analyzer
STEP_WRITERS = ("direct", "cadquery")

# (name, kind, base, offset) of one prism, base counter-clockwise about the offset
PrismItem = tuple[str, str, np.ndarray, np.ndarray]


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

    def check(self) -> None:
        """Refuse a tolerance or STEP writer that is not one of the accepted values."""
        if not (isinstance(self.tol, (int, float)) and self.tol > 0):
            raise SCMCError(f"tolerance must be a positive number, got {self.tol}")
        if self.step_writer not in STEP_WRITERS:
            raise SCMCError(f"step writer must be 'direct' or 'cadquery', got {self.step_writer!r}")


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


class _Stages:
    """Progress lines and the wall time of each stage, under its key in ``timings``."""

    def __init__(self, progress: Progress) -> None:
        self.progress = progress
        self.timings: dict[str, float] = {}

    @contextmanager
    def stage(self, key: str, label: str) -> Iterator[None]:
        clock = time.perf_counter()
        with self.progress.stage(label):
            yield
        self.timings[key] = time.perf_counter() - clock


def export_gridshell(mesh: SCMCMesh, out_dir: str | os.PathLike, options: ExportOptions = ExportOptions(),
                     progress: Progress | None = None) -> ExportResult:
    """Check, build and write the gridshell of ``mesh`` into ``out_dir`` (see module docstring).

    Raises :class:`CheckFailed` when the offset check fails (unless ``options.force``) and
    :class:`SCMCError` for bad sizes or an unwritable folder; nothing is left behind then.
    """
    stages = _Stages(progress or Progress(STAGES, enabled=False))
    out_dir = Path(out_dir)
    sizes_in = options.resolved(mesh.units)
    check_size_scale(mesh, sizes_in)
    options.check()
    with stages.stage("check_s", "offset check on every node"):
        report = check_offsets(mesh, sizes_in["beam_height"], tol=options.tol, side=-1)
        if not report.ok and not options.force:
            raise CheckFailed(report.summary() + "; use --force to export anyway")
    with stages.stage("geometry_s", "beam, node and panel geometry"):
        shell = build_gridshell(mesh, sizes_in, force=options.force)
    with staged_folder(out_dir) as tmp:
        _write_all(mesh, shell, sizes_in, report, tmp, options, stages)
    n = mesh.n_edges + mesh.n_vertices + mesh.n_faces
    counts = {"beams": mesh.n_edges, "nodes": mesh.n_vertices, "panels": mesh.n_faces,
              "solids": n, "dxf": mesh.n_faces}
    return ExportResult(out_dir=out_dir, counts=counts, timings=stages.timings, sizes=shell.sizes,
                        glass_setback=shell.glass_setback, offsets=report)


def prism_items(mesh: SCMCMesh, shell: Gridshell) -> list[PrismItem]:
    """Every part's prism with its base oriented counter-clockwise about its offset."""
    return [(name, kind, oriented(base, off), off) for name, kind, base, off in gridshell_parts(mesh, shell)]


def _write_all(mesh: SCMCMesh, shell: Gridshell, sizes_in: dict[str, float], report: OffsetReport,
               tmp: Path, options: ExportOptions, stages: _Stages) -> None:
    """Write every output into the fresh folder ``tmp``.

    Forked processes share the work: this one writes the STEP text, ``CHECKERS`` others rebuild
    every solid as a B-rep and run BRepCheck_Analyzer on it, one more writes the DXF sheets and
    the previews (none of them needs the others' results until the end)."""
    items = prism_items(mesh, shell)
    side = fork_call(_side_outputs, mesh, shell, str(tmp), options.preview, options.glb)
    checkers: list[Forked] = []
    try:
        # imported once here, after the side process left, so the checkers inherit build123d
        from . import brep  # noqa: F401

        if options.step_writer == "direct":
            # two checkers: the B-rep check is the longest task and this leaves no core idle
            checkers = [fork_call(_invalid_solids, items[k::CHECKERS]) for k in range(CHECKERS)]
        _write_step(items, tmp / "gridshell.step", mesh.units, options.step_writer, stages)
        with stages.stage("files_s", "schedule and offset report"):
            _write_tables(mesh, shell, sizes_in, report, tmp)
        with stages.stage("validity_s", f"validity of {len(items)} solids (BRepCheck_Analyzer)"):
            bad = sorted(name for c in checkers for name in c.result("checking the solids"))
            _refuse_invalid(bad)
        with stages.stage("dxf_s", f"{mesh.n_faces} DXF cut sheets and previews"):
            side.result("writing the DXF sheets or the previews")
    finally:
        for proc in [side] + checkers:
            proc.stop()


def _write_step(items: list[PrismItem], path: Path, units: str, writer: str, stages: _Stages) -> None:
    """``gridshell.step`` by the direct writer, or by cadquery from checked B-rep solids."""
    if writer == "direct":
        from .writers.step_direct import iter_records, write_step_direct

        with stages.stage("step_s", f"STEP assembly of {len(items)} solids"):
            write_step_direct(iter_records(items), path, units)
    else:
        from .writers.step_cadquery import write_step

        with stages.stage("step_s", f"STEP assembly of {len(items)} solids (cadquery)"):
            write_step(_checked_solids(items), path, units)


def _write_tables(mesh: SCMCMesh, shell: Gridshell, sizes_in: dict[str, float], report: OffsetReport,
                  folder: Path) -> None:
    from .schedule import schedule_rows
    from .writers.offset_report import write_offset_report
    from .writers.schedule_csv import write_schedule_csv

    write_schedule_csv(schedule_rows(mesh, shell, sizes_in), folder / "schedule.csv")
    write_offset_report(report, folder / "offset-check.json")


def _side_outputs(mesh: SCMCMesh, shell: Gridshell, folder: str, preview: bool, glb: bool) -> None:
    """DXF sheets, PNG and glTF previews: numpy/ezdxf/matplotlib/trimesh only, no OCCT, so
    it can run in a forked process."""
    from .writers.dxf import write_panel_dxfs

    write_panel_dxfs(shell.outlines, os.path.join(folder, "panels"))
    if glb:
        from .writers.glb import write_glb

        write_glb(mesh, shell, os.path.join(folder, "gridshell.glb"))
    if preview:
        from .writers.preview import write_preview

        write_preview(mesh, shell.panel_polys, os.path.join(folder, "preview.png"))


def _refuse_invalid(bad: list[str]) -> None:
    if bad:
        raise SCMCError(f"{len(bad)} invalid solid(s), first {', '.join(bad[:5])}")


def _invalid_solids(items: list[PrismItem]) -> list[str]:
    """Names of the parts whose B-rep fails BRepCheck_Analyzer."""
    from .brep import is_valid, prism_solid

    return [name for name, _, base, off in items if not is_valid(prism_solid(base, off))]


def _checked_solids(items: list[PrismItem]) -> list[Any]:
    """A :class:`~fabrication.writers.step_cadquery.NamedSolid` (build123d solid) per item,
    each checked with BRepCheck_Analyzer."""
    from .brep import is_valid, prism_solid
    from .writers.step_cadquery import NamedSolid

    parts = [NamedSolid(name, kind, prism_solid(base, off)) for name, kind, base, off in items]
    _refuse_invalid([p.name for p in parts if not is_valid(p.solid)])
    return parts
