"""The output formats of ``scmc-fab export --formats``: one :class:`Format` entry each.

Every format is written by its own module of :mod:`fabrication.writers` over the gridshell
model, through a writer here that takes one :class:`WriteContext`: ``step`` (``step_direct``,
with the B-rep check of every solid, :mod:`fabrication.brep`; or ``step_cadquery``), ``dxf``
(``dxf``, one cut sheet per panel), ``glb`` (``glb``), ``3dm`` (``rhino``), ``ifc`` (``ifc``)
and ``report`` (``render`` pictures and ``report``). A format names the forked process it is
written in (formats sharing one share the process; the preview joins the DXF sheets'), or
none: it is then written by the exporting process in a progress stage of its own. The
schedule, the part types and the offset check are written whatever the choice. Adding a
format is adding one entry to :data:`FORMATS`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from scmc.errors import SCMCError
from scmc.interrupts import deferred_signals

if TYPE_CHECKING:
    import numpy as np

    from scmc.checks import CheckReport
    from scmc.scmc_mesh import SCMCMesh
    from scmc.progress import Progress

    from .families import Families
    from .gridshell import Gridshell, PrismItem
    from .offsets import OffsetReport
    from .schedule import ScheduleRow

# the forked process of the DXF sheets, the glTF and the PNG preview (numpy, ezdxf,
# matplotlib, trimesh: no OCCT)
SIDE = "DXF sheets and previews"


class WriterOptions(Protocol):
    """What the writers read of the export's options (:class:`fabrication.export.ExportOptions`)."""

    step_writer: str      # "direct" or "cadquery"
    type_tol_mm: float    # congruence tolerance of the part types, shown in the report


@dataclass(frozen=True)
class WriteContext:
    """Everything a format's writer reads: the mesh (about its site ``origin``), its gridshell,
    the schedule rows, the part types, the staging folder written into and the export options;
    with the prisms of every part, the offset check and the invariants (``reports``), the
    nesting and analysis folders the report shows, and the export's progress (only a writer
    run by the exporting process may use it)."""

    mesh: SCMCMesh
    shell: Gridshell
    rows: list[ScheduleRow]
    families: Families
    folder: Path
    options: WriterOptions
    items: list[PrismItem]
    reports: tuple[OffsetReport, CheckReport]
    origin: np.ndarray | None = None
    nesting: Path | None = None
    analysis: Path | None = None
    progress: Progress | None = None


@dataclass(frozen=True)
class Format:
    """One output format: its name in ``--formats``, the files it writes, the Python packages
    it needs, a one-line description, its writer, and the forked process it is written in
    (``None``: by the exporting process, in a stage labelled ``label(context)``)."""

    name: str
    files: str
    packages: tuple[str, ...]
    description: str
    write: Callable[[WriteContext], None]
    process: str | None = None
    label: Callable[[WriteContext], str] | None = None


def refuse_invalid(bad: list[str]) -> None:
    """Refuse the export when any part's B-rep failed BRepCheck_Analyzer (``bad``: their names)."""
    if bad:
        raise SCMCError(f"{len(bad)} invalid solid(s), first {', '.join(bad[:5])}")


def counted(items: Iterable[Any], ctx: WriteContext, total: int, unit: str) -> Iterator[Any]:
    """``items`` one by one, each counted on a bar of the running stage when the export shows
    progress."""
    bar = ctx.progress.bar(total, unit) if ctx.progress is not None else None
    for item in items:
        yield item
        if bar is not None:
            bar.advance()


def _step_label(ctx: WriteContext) -> str:
    tail = " (cadquery)" if ctx.options.step_writer == "cadquery" else ""
    return f"STEP assembly of {len(ctx.items)} solids{tail}"


def _write_step(ctx: WriteContext) -> None:
    """``gridshell.step`` by the direct writer, or by cadquery from checked B-rep solids."""
    path = ctx.folder / "gridshell.step"
    if ctx.options.step_writer == "direct":
        from .writers.step_direct import iter_records, write_step_direct

        write_step_direct(counted(iter_records(ctx.items), ctx, len(ctx.items), "solids written"),
                          path, ctx.mesh.units)
    else:
        from .writers.step_cadquery import write_step

        write_step(_checked_solids(ctx), path, ctx.mesh.units)


def _checked_solids(ctx: WriteContext) -> list[Any]:
    """A :class:`~fabrication.writers.step_cadquery.NamedSolid` (build123d solid) per item,
    each checked with BRepCheck_Analyzer."""
    from .brep import is_valid, prism_solid
    from .writers.step_cadquery import NamedSolid

    n = len(ctx.items)
    parts = [NamedSolid(name, kind, prism_solid(base, off))
             for name, kind, base, off in counted(ctx.items, ctx, n, "solids built")]
    refuse_invalid([p.name for p in counted(parts, ctx, n, "solids checked") if not is_valid(p.solid)])
    return parts


def _write_dxf(ctx: WriteContext) -> None:
    from .writers.dxf import write_panel_dxfs

    write_panel_dxfs(ctx.shell.outlines, ctx.folder / "panels", ctx.families.labels_by_name())


def _write_glb(ctx: WriteContext) -> None:
    from .writers.glb import write_glb

    write_glb(ctx.mesh, ctx.shell, ctx.folder / "gridshell.glb")


def _write_3dm(ctx: WriteContext) -> None:
    from .writers.rhino import write_3dm

    write_3dm(ctx.mesh, ctx.shell, ctx.rows, ctx.folder / "gridshell.3dm", ctx.families, ctx.items)


def _write_ifc(ctx: WriteContext) -> None:
    from .writers.ifc import write_ifc

    write_ifc(ctx.mesh, ctx.shell, ctx.rows, ctx.folder / "gridshell.ifc", ctx.families, ctx.items,
              ctx.origin)


def _write_report(ctx: WriteContext) -> None:
    """``render.png``, ``node.png`` and ``report.html``, which embeds them."""
    from .writers.render import render_gridshell, render_node
    from .writers.report import write_report

    folder, mesh, shell = ctx.folder, ctx.mesh, ctx.shell
    render_gridshell(mesh, shell, folder / "render.png")
    v = render_node(mesh, shell, folder / "node.png")
    pictures = [((folder / "render.png").read_bytes(),
                 "the gridshell: beams per family, node connectors, glass (translucent)"),
                ((folder / "node.png").read_bytes(),
                 f"node N{v} from inside: the torsion-free connector, its fins in the beam planes, "
                 "the beams and the glass above")]
    sections = [] if ctx.analysis is None else [_analysis_section(ctx.analysis)]
    if shell.cut is not None:
        from .writers.wires import wire_section

        sections.insert(0, wire_section(shell.cut, mesh.meta, ctx.rows, mesh.units))
    write_report(folder / "report.html", mesh, ctx.rows, ctx.reports[0], ctx.reports[1],
                 ctx.families, tol_mm=ctx.options.type_tol_mm, pictures=pictures,
                 nesting=ctx.nesting, sections=sections)


def _analysis_section(folder: Path) -> str:
    from .analysis.outputs import report_section

    return report_section(folder)


# in the canonical order: the order of --formats' help, of the stages and of the processes
FORMATS: dict[str, Format] = {f.name: f for f in (
    Format("step", "gridshell.step", ("OCP",), "STEP AP214 assembly of every solid", _write_step,
           label=_step_label),
    Format("dxf", "panels/P<face>.dxf", ("ezdxf",), "one cut sheet per glass panel", _write_dxf,
           process=SIDE),
    Format("glb", "gridshell.glb", ("trimesh",), "binary glTF preview", _write_glb, process=SIDE),
    Format("3dm", "gridshell.3dm", ("rhino3dm",), "Rhino model with the schedule as user text",
           _write_3dm, process="3dm"),
    Format("ifc", "gridshell.ifc", (), "IFC4 building elements with quantities", _write_ifc,
           process="IFC"),
    Format("report", "report.html, render.png, node.png", ("vtk",),
           "report page with rendered pictures", _write_report, process="report"),
)}

PIP_NAMES = {"OCP": "cadquery-ocp"}
# the module that stands for a package in the check: the one its writer imports, where the
# package's top level would import far more (``import vtk`` loads every VTK module, several
# times the CPU of the OpenGL renderer the pictures use; docs/benchmarks.md)
PROBES = {"vtk": "vtkmodules.vtkRenderingOpenGL2"}


def missing_package(name: str) -> str | None:
    """The first package format ``name`` needs that cannot be imported, else ``None``.

    The imports run with SIGINT/SIGTERM deferred: an interrupt inside a C extension's
    initialisation (OCCT, VTK) would otherwise surface as ``ImportError`` and be taken for a
    missing package, and the command would go on without that format."""
    with deferred_signals():
        for package in FORMATS[name].packages:
            try:
                importlib.import_module(PROBES.get(package, package))
            except ImportError:
                return package
    return None


def resolve_formats(text: str | None) -> tuple[str, ...]:
    """Formats from a comma-separated list (``None``: every format whose packages are
    installed), in the canonical order; an unknown name or a missing package is an error."""
    if text is None:
        return tuple(name for name in FORMATS if missing_package(name) is None)
    names = [part.strip().lower() for part in text.split(",") if part.strip()]
    if not names:
        raise SCMCError("--formats needs at least one of " + ", ".join(FORMATS))
    for name in names:
        if name not in FORMATS:
            raise SCMCError(f"unknown format {name!r} in --formats (choose from {', '.join(FORMATS)})")
        package = missing_package(name)
        if package is not None:
            raise SCMCError(f"format {name} needs the Python package {package}, which is not "
                            f"installed (pip install {PIP_NAMES.get(package, package)})")
    return tuple(name for name in FORMATS if name in names)
