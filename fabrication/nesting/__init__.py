"""Glass-panel nesting: panel outlines onto as few stock sheets as possible.

``nest_panels(parts, sheet, options)`` runs the sparrow strip-packing solver sheet by sheet;
``shelf_nest`` is the bounding-rectangle baseline; ``layout_problems`` checks any layout;
``read_parts`` / ``read_panel_folder`` / ``read_outline_csv`` / ``parts_from_mesh`` build
parts; ``write_nesting`` writes the sheet DXFs, the CSV and the PNG atomically.

Names are resolved on first use so that ``scmc-fab --help`` does not import numpy or shapely.
"""

from __future__ import annotations

from scmc.lazy import lazy_exports

_EXPORTS = {
    "NestingOptions": "model", "NestingResult": "model", "Part": "model",
    "Placement": "model", "Sheet": "model", "SheetLayout": "model",
    "area_lower_bound": "geometry", "make_part": "geometry",
    "nest_panels": "solver", "shelf_nest": "baseline", "layout_problems": "validate",
    "read_parts": "inputs", "read_panel_folder": "inputs", "read_outline_csv": "inputs",
    "read_outline_dxf": "inputs", "parts_from_mesh": "inputs",
    "write_nesting": "outputs", "nesting_csv": "outputs",
}

__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
