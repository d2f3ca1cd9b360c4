"""The report's section on the fixed wires of a gridshell cut at them.

Per wire: its distance to the gridshell before and after the fit of the S-CMC to the wires
(``meta["net"]["wire_fit"]``, written by the mesh route when it fits the wires), or, without a
fit, the distance the clipping measures (:attr:`scmc.clipping.Clipping.wire_distance`); then
the cut itself: clipped and dropped panels, cut and dropped beams, the edge-beam segments and
their length, from the schedule rows.
"""

from __future__ import annotations

import html
from typing import TYPE_CHECKING, Any

import numpy as np

from ..schedule import EdgeBeamRow

if TYPE_CHECKING:
    from ..cut import WireCut
    from ..schedule import ScheduleRow


def _number(value: Any) -> str:
    try:
        x = float(value)
    except (TypeError, ValueError):
        return "-"
    return f"{x:.4g}" if np.isfinite(x) else "-"


def _rows_html(head: tuple[str, ...], rows: list[tuple[str, ...]]) -> str:
    out = ["<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"]
    out += ["<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in rows]
    return "\n".join(out) + "</table>"


def wire_names(cut: WireCut, meta: dict[str, Any]) -> list[str]:
    """The wires' names as ``meta["wires"]`` gives them (``W<k>`` where one has none)."""
    wires = (meta.get("wires") or {}).get("wires", [])
    return [str(w.get("name") or f"W{k}") for k, w in enumerate(wires)] or \
        [f"W{k}" for k in range(len(cut.clipping.wire_distance))]


def distance_table(cut: WireCut, meta: dict[str, Any], units: str) -> str:
    """Per wire, the distance to the gridshell: the fit's before/after figures when the mesh
    records a wire fit, else the clipping's own measurement."""
    fit = (meta.get("net") or {}).get("wire_fit")
    if isinstance(fit, dict) and fit.get("wires"):
        rows = [(str(w.get("name", "")), _number(w.get("before_max")), _number(w.get("after_max")),
                 _number(w.get("after_rms"))) for w in fit["wires"]]
        tail = (f"<p class=muted>Fit over a span of {_number(fit.get('span'))} {units} in "
                f"{html.escape(str(fit.get('steps', '-')))} steps.</p>")
        return (_rows_html(("wire", f"max distance before the fit [{units}]",
                            f"max distance after [{units}]", f"rms after [{units}]"), rows) + tail)
    names = wire_names(cut, meta)
    rows = [(names[k] if k < len(names) else f"W{k}", _number(d.get("max")), _number(d.get("rms")))
            for k, d in enumerate(cut.clipping.wire_distance)]
    return ("<p class=muted>The mesh records no wire fit: the distance of each wire to the "
            "gridshell as the clipping measures it.</p>"
            + _rows_html(("wire", f"max distance [{units}]", f"rms distance [{units}]"), rows))


def wire_section(cut: WireCut, meta: dict[str, Any], rows: list[ScheduleRow], units: str) -> str:
    """The ``<h2>`` section on the wires and the cut."""
    edge = [r for r in rows if isinstance(r, EdgeBeamRow)]
    names = wire_names(cut, meta)
    per_wire = [(names[w] if w < len(names) else f"W{w}", str(sum(1 for r in edge if r.wire == w)),
                 _number(sum(r.length_m for r in edge if r.wire == w)),
                 _number(sum(r.mass_kg for r in edge if r.wire == w)))
                for w in sorted({r.wire for r in edge})]
    clipped = int(np.count_nonzero(cut.panel_clipped))
    total = sum(r.length_m for r in edge)
    lost = cut.dropped.get("panels", 0)
    lost_text = f", {lost} clipped face(s) too small for glass" if lost else ""
    near = cut.dropped.get("near", 0)
    near_text = (f" ({near} within the clearance of an edge beam: their fins may reach into it)"
                 if near else "")
    counts = (f"<p>{len(cut.panel_faces)} glass panels, {clipped} of them clipped at a wall{lost_text}; "
              f"{int(np.count_nonzero(cut.beam_kept))} beams ({cut.dropped.get('beams', 0)} cut too "
              f"short to clear a connector, dropped); {int(np.count_nonzero(cut.node_kept))} node "
              f"connectors inside the walls{near_text}; {len(edge)} edge-beam segments, total "
              f"length {total:.6g} m.</p>")
    return ("<h2>Wires and edge beam</h2>"
            "<p>The S-CMC is cut at the vertical wall of each fixed wire: faces outside are "
            "dropped, faces across a wall become clipped polygons, beams end at the wall and "
            "the edge beam follows the wire, one straight segment in each face's plane.</p>"
            + distance_table(cut, meta, units) + counts
            + _rows_html(("wire", "edge-beam segments", "length [m]", "mass [kg]"), per_wire))
