"""Fabrication stage: beams, torsion-free nodes and glass panels from an scmc-mesh.

The gridshell model (:mod:`fabrication.gridshell`) is written by :mod:`fabrication.writers`
(:func:`export_gridshell`), nested onto stock glass by :mod:`fabrication.nesting` and analysed
as a frame by :mod:`fabrication.analysis`; :mod:`fabrication.commands` adds ``export``,
``nest``, ``analyse`` and ``sweep`` to the core's ``scmc-fab`` command line. The core
(:mod:`scmc`) never imports this package.

The public API (imported on first use)::

    from fabrication import ExportOptions, export_gridshell, read_parts, nest_panels, Sheet
    export_gridshell(sol.mesh, "fab", ExportOptions(beam_height=0.12))
    layout = nest_panels(read_parts("fab"), Sheet(3.21, 6.0), NestingOptions())
"""

from __future__ import annotations

from scmc.lazy import lazy_exports

_EXPORTS = {
    "export_gridshell": "export", "ExportOptions": "export", "ExportResult": "export",
    "check_offsets": "offsets", "OffsetReport": "offsets",
    "build_gridshell": "gridshell", "Gridshell": "gridshell",
    "nest_panels": "nesting", "shelf_nest": "nesting", "read_parts": "nesting",
    "layout_problems": "nesting", "write_nesting": "nesting", "NestingOptions": "nesting",
    "Sheet": "nesting", "NestingResult": "nesting",
    "analyse_gridshell": "analysis.study", "AnalysisOptions": "analysis.study",
}

__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
