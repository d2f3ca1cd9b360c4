"""Flat cut sheets, one DXF R2010 per glass panel, in millimetres (ezdxf).

Layers: ``CUT`` (the closed outline, one LWPOLYLINE), ``LABEL`` (panel name), ``ETCH``
(incircle centre mark: the homothety centre used for the joint setback) and, when part types
are given, ``TYPE`` (the panel's type label, ``families.py``, below the centre mark).

Writing a document through ezdxf is slow, mostly for its fixed tables and objects, which are
the same for every sheet (docs/benchmarks.md). ``write_panel_dxfs`` therefore lets ezdxf write one sheet whose
numbers are unique sentinel values, once per vertex count, and fills each panel's numbers into
that text, formatted exactly as ezdxf formats them (``str(float)``): every sheet is
byte-identical to what ezdxf itself would write for the panel (a test compares both).
"""

from __future__ import annotations

import io
import os
import re
from contextlib import contextmanager
from typing import Iterator

import ezdxf

from ..panels import PanelOutline

LAYERS = (("CUT", 1), ("LABEL", 3), ("ETCH", 5))
TYPE_LAYER = ("TYPE", 6)
_NAME_SENTINEL = "QZXNAMEQZX"
_TYPE_SENTINEL = "QZXTYPEQZX"


def sheet_values(panel: PanelOutline, typed: bool = False) -> list[float]:
    """Every number drawn on the sheet: outline x, y pairs, then text height and position,
    the two etch lines' end points, the etch circle centre and radius; when ``typed``, the
    type label's height and position."""
    cx, cy = (float(c) for c in panel.centre_mm)
    size = max(min(panel.inradius_mm / 6.0, 60.0), 2.0)
    mark = size / 2
    return ([float(v) for v in panel.outline_mm.ravel()]
            + [size, cx, cy + size, cx - mark, cy, cx + mark, cy, cx, cy - mark, cx, cy + mark,
               cx, cy, mark / 2] + ([0.8 * size, cx, cy - 1.5 * size] if typed else []))


def new_mm_doc(layers: tuple[tuple[str, int], ...]) -> ezdxf.document.Drawing:
    """An empty R2010 document in millimetres with ``layers`` (name, AutoCAD colour index)."""
    with _fixed_metadata():  # ezdxf stamps its marker at creation, not only at saving
        doc = ezdxf.new("R2010", setup=False)
    doc.header["$INSUNITS"] = 4
    doc.header["$MEASUREMENT"] = 1
    for layer, colour in layers:
        doc.layers.add(layer, color=colour)
    return doc


def save_fixed(doc: ezdxf.document.Drawing, path: str | os.PathLike) -> None:
    """Save ``doc`` with fixed dates and GUIDs, so the same drawing gives the same bytes."""
    _stable_classes(doc)
    with _fixed_metadata():
        doc.saveas(str(path))


def _stable_classes(doc: ezdxf.document.Drawing) -> None:
    """Register the CLASS entries now and sort them: ezdxf adds one per entity type in use in
    set order, which changes from process to process with the string hash seed."""
    doc.classes.add_required_classes(doc.dxfversion)
    table = doc.classes.classes
    for key in sorted(table):
        table.move_to_end(key)


def _draw(n: int, values: list[float], name: str, type_label: str | None = None):
    """The ezdxf document of one sheet with ``n`` outline vertices and the numbers ``values``."""
    doc = new_mm_doc(LAYERS + ((TYPE_LAYER,) if type_label is not None else ()))
    msp = doc.modelspace()
    pts = [(values[2 * i], values[2 * i + 1]) for i in range(n)]
    msp.add_lwpolyline(pts, close=True, dxfattribs={"layer": "CUT"})
    size, tx, ty, *rest = values[2 * n:]
    msp.add_text(name, height=size, dxfattribs={"layer": "LABEL"}).set_placement(
        (tx, ty), align=ezdxf.enums.TextEntityAlignment.MIDDLE_CENTER)
    x0, y0, x1, y1, x2, y2, x3, y3, ccx, ccy, radius = rest[:11]
    msp.add_line((x0, y0), (x1, y1), dxfattribs={"layer": "ETCH"})
    msp.add_line((x2, y2), (x3, y3), dxfattribs={"layer": "ETCH"})
    msp.add_circle((ccx, ccy), radius, dxfattribs={"layer": "ETCH"})
    if type_label is not None:
        t_size, t_x, t_y = rest[11:]
        msp.add_text(type_label, height=t_size, dxfattribs={"layer": "TYPE"}).set_placement(
            (t_x, t_y), align=ezdxf.enums.TextEntityAlignment.MIDDLE_CENTER)
    return doc


def write_panel_dxf(panel: PanelOutline, path: str | os.PathLike, type_label: str | None = None) -> None:
    """One sheet for ``panel`` written by ezdxf; $INSUNITS = 4 (millimetres)."""
    values = sheet_values(panel, type_label is not None)
    save_fixed(_draw(len(panel.outline_mm), values, panel.name, type_label), path)


class _Template:
    """A sheet's DXF text split at the places where the panel's numbers and name go."""

    def __init__(self, n: int, typed: bool = False) -> None:
        count = 2 * n + 14 + (3 if typed else 0)
        sentinels = [987000.0 + k + 0.3125 for k in range(count)]
        buf = io.StringIO()
        doc = _draw(n, sentinels, _NAME_SENTINEL, _TYPE_SENTINEL if typed else None)
        _stable_classes(doc)
        with _fixed_metadata():
            doc.write(buf)
        text = buf.getvalue()
        index = {f"\n{s!s}\n": k for k, s in enumerate(sentinels)}
        index[f"\n{_NAME_SENTINEL}\n"] = -1
        if typed:
            index[f"\n{_TYPE_SENTINEL}\n"] = -2
        pieces = re.split("(" + "|".join(re.escape(k) for k in index) + ")", text)
        self.chunks = pieces[0::2]
        self.slots = [index[p] for p in pieces[1::2]]
        if sorted(set(self.slots)) != ([-2] if typed else []) + [-1] + list(range(count)):
            raise RuntimeError("DXF template does not hold every value exactly as written")

    def render(self, values: list[float], name: str, type_label: str | None = None) -> str:
        out = [self.chunks[0]]
        for slot, chunk in zip(self.slots, self.chunks[1:]):
            text = name if slot == -1 else type_label if slot == -2 else f"{values[slot]!s}"
            out.append(f"\n{text}\n")
            out.append(chunk)
        return "".join(out)


def write_panel_dxfs(panels: list[PanelOutline], folder: str | os.PathLike,
                     types: dict[str, str] | None = None) -> int:
    """Write ``P<face>.dxf`` for every panel into ``folder``, with its type label from
    ``types`` (panel name -> label) when given; returns the count."""
    os.makedirs(folder, exist_ok=True)
    templates: dict[tuple[int, bool], _Template] = {}
    typed = types is not None
    for p in panels:
        key = (len(p.outline_mm), typed)
        if key not in templates:
            templates[key] = _Template(*key)
        text = templates[key].render(sheet_values(p, typed), p.name, types[p.name] if typed else None)
        with open(os.path.join(folder, f"{p.name}.dxf"), "w", encoding="utf-8") as fh:
            fh.write(text)
    return len(panels)


@contextmanager
def _fixed_metadata() -> Iterator[None]:
    """Fixed dates and GUIDs in the header: the same panel always gives the same file."""
    before = ezdxf.options.write_fixed_meta_data_for_testing
    ezdxf.options.write_fixed_meta_data_for_testing = True
    try:
        yield
    finally:
        ezdxf.options.write_fixed_meta_data_for_testing = before
