"""``report.html``: one self-contained page with the figures a reviewer asks for.

Sections: the mesh, its geometry checks (the ``check`` table: planarity, incircles, Gauss map,
mean curvature …), the orthotropic offset check on every node, quantities and masses, part
families (congruence types, ``families.py``), the nesting summary with its sheets when a
nesting folder is given, and the pictures (rendered views, the node close-up, the nesting
sheets). Images are embedded as ``data:`` URIs and the page has no script; its content
security policy forbids any other source, so a browser that opens it offline loads nothing
else (a stray external reference would show as a console error, which the tests look for).
"""

from __future__ import annotations

import base64
import csv
import html
import os
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING, Iterable, Sequence

import numpy as np

from ..offsets import PROPERTIES
from ..schedule import BeamRow, PanelRow, ScheduleRow

if TYPE_CHECKING:
    from scmc.checks import CheckReport
    from scmc.scmc_mesh import SCMCMesh

    from ..families import Families
    from ..offsets import OffsetReport

CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"
STYLE = """
body { font: 15px/1.45 system-ui, sans-serif; margin: 2em auto; max-width: 70em; color: #1d2733;
       padding: 0 1em; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { margin-top: 1.6em; border-bottom: 1px solid #ccd; }
table { border-collapse: collapse; margin: 0.6em 0; }
th, td { padding: 0.2em 0.7em; border-bottom: 1px solid #e3e6ea; text-align: right; }
th { background: #eef2f6; } td:first-child, th:first-child { text-align: left; }
.pass { color: #17803d; font-weight: 600; } .fail { color: #b3261e; font-weight: 600; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ccd; }
figcaption { color: #555; font-size: 0.9em; } .muted { color: #666; }
"""


def _table(head: Sequence[str], rows: Iterable[Sequence[object]]) -> str:
    out = ["<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"]
    for row in rows:
        out.append("<tr>" + "".join(f"<td>{_cell(c)}</td>" for c in row) + "</tr>")
    return "\n".join(out) + "</table>"


def _cell(value: object) -> str:
    if isinstance(value, _Status):
        return f'<span class="{"pass" if value.ok else "fail"}">{"PASS" if value.ok else "FAIL"}</span>'
    if isinstance(value, float):
        return f"{value:.6g}" if 1e-3 <= abs(value) < 1e6 or value == 0 else f"{value:.3e}"
    return html.escape(str(value))


class _Status:
    def __init__(self, ok: bool) -> None:
        self.ok = bool(ok)


def _image(png: bytes, caption: str) -> str:
    data = base64.b64encode(png).decode("ascii")
    return (f'<figure><img alt="{html.escape(caption)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def check_section(report: CheckReport) -> str:
    rows = [(r.name, r.residual, r.tol, f"{r.where} {r.worst}" if r.worst >= 0 else "-", _Status(r.ok))
            for r in report.rows]
    info = ", ".join(f"{k} = {v}" for k, v in report.info.items())
    return (f"<h2>Geometry checks</h2><p class=muted>{html.escape(info)}</p>"
            + _table(("property", "max residual", "tolerance", "worst", "status"), rows))


def offset_section(report: OffsetReport, units: str) -> str:
    side = "M − hG" if report.side < 0 else "M + hG"
    rows = [(name, report.maxima[key], report.limit(key), _Status(report.maxima[key] <= report.limit(key)))
            for name, key in PROPERTIES]
    worst = [(f"node {v}", key, r) for v, key, r in report.worst(5)]
    return (f"<h2>Orthotropic offset check</h2><p>Beam height h = {report.height:g} {units} "
            f"(family 2: t·h), beams on the {side} side, every node.</p>"
            + _table(("property", "max residual", "tolerance", "status"), rows)
            + "<p class=muted>Worst nodes:</p>" + _table(("node", "property", "residual"), worst))


def quantities_section(rows: list[ScheduleRow]) -> str:
    def of_family(r: ScheduleRow, family: int) -> bool:
        return isinstance(r, BeamRow) and r.family == family

    def total(kind: str, key: str, family: int | None = None) -> float:
        return float(sum(getattr(r, key) for r in rows if r.kind == kind
                         and (family is None or of_family(r, family))))

    beams = [(f"beams, family {f}", sum(1 for r in rows if of_family(r, f)),
              total("beam", "length_m", f), "", total("beam", "volume_m3", f), total("beam", "mass_kg", f))
             for f in (1, 2)]
    nodes = ("node connectors", sum(1 for r in rows if r.kind == "node"), "", "",
             total("node", "volume_m3"), total("node", "mass_kg"))
    glass = ("glass panels", sum(1 for r in rows if r.kind == "panel"), "", total("panel", "area_m2"),
             total("panel", "volume_m3"), total("panel", "mass_kg"))
    steel = total("beam", "mass_kg") + total("node", "mass_kg")
    edge = [("edge beams", sum(1 for r in rows if r.kind == "edge-beam"), total("edge-beam", "length_m"),
             "", total("edge-beam", "volume_m3"), total("edge-beam", "mass_kg"))]
    if not edge[0][1]:    # a gridshell without wires: no edge beam, the table as it always was
        edge = []
    steel += total("edge-beam", "mass_kg")
    table = _table(("parts", "count", "length [m]", "area [m²]", "volume [m³]", "mass [kg]"),
                   beams + edge + [nodes, glass])
    return (f"<h2>Quantities and masses</h2>{table}<p>Steel {steel:.6g} kg, glass "
            f"{total('panel', 'mass_kg'):.6g} kg, total {steel + total('panel', 'mass_kg'):.6g} kg "
            "(steel 7850 kg/m³, float glass 2500 kg/m³; the schedule's figures).</p>")


def families_section(families: Families, rows: list[ScheduleRow], tol_mm: float, mm_per_unit: float,
                     top: int = 12) -> str:
    names = {"beam-1": "beams, family 1", "beam-2": "beams, family 2", "node": "node connectors",
             "panel": "glass panels", "edge-beam": "edge beams"}
    summary = [(names[k], p.n_parts, p.n_types, p.n_mirror_classes,
                float(p.deviation.max(initial=0.0)) * mm_per_unit, "yes" if p.sided else "no")
               for k, p in families.kinds.items()]
    out = [f"<h2>Part families</h2><p>{html.escape(families.summary())}: parts congruent by a "
           f"rigid motion within {tol_mm:g} mm share a type; mirror images are kept apart where "
           "the part has a side (the coated glass).</p>",
           _table(("parts", "count", "types", "types with mirror images together",
                   "largest deviation [mm]", "sided"), summary)]
    panels = families.kinds["panel"]
    by_id = {r.id: r for r in rows if isinstance(r, PanelRow)}
    order = np.argsort(-panels.counts, kind="stable")[:top]
    lines = []
    for t in order:
        first = by_id[f"P{panels.members(t)[0]}"]
        mirror = ", ".join(panels.label(u) for u in panels.mirror_partners(int(t))) or "-"
        lines.append((panels.label(int(t)), int(panels.counts[t]), first.area_m2, first.bbox_x_m,
                      first.bbox_y_m, mirror))
    out.append(f"<p class=muted>The {len(order)} most frequent panel types (of {panels.n_types}):</p>")
    out.append(_table(("type", "count", "area [m²]", "bbox x [m]", "bbox y [m]", "mirror type"), lines))
    return "\n".join(out)


def nesting_section(folder: Path) -> str:
    """Summary of a nesting folder (``nesting.csv`` and ``nesting.png`` of ``scmc-fab nest``)."""
    from scmc.errors import SCMCError

    with open(folder / "nesting.csv", newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        missing = {"sheet", "area_mm2"} - set(reader.fieldnames or [])
        placed = list(reader)
    if missing:   # a folder 'scmc-fab nest' did not write
        raise SCMCError(f"{folder / 'nesting.csv'}: no column {', '.join(sorted(missing))}: not a "
                        f"nesting of 'scmc-fab nest' (give --nesting another folder)")
    per_sheet = Counter(p["sheet"] for p in placed)
    area = Counter()
    for line, p in enumerate(placed, start=2):
        try:
            area[p["sheet"]] += float(p["area_mm2"]) * 1e-6
        except (TypeError, ValueError):
            raise SCMCError(f"{folder / 'nesting.csv'}:{line}: area_mm2 is not a number") from None
    rows = [(s, per_sheet[s], area[s]) for s in sorted(per_sheet)]
    out = [f"<h2>Nesting</h2><p>{len(placed)} panels on {len(per_sheet)} sheets "
           f"({html.escape(folder.name)}).</p>",
           _table(("sheet", "panels", "panel area [m²]"), rows)]
    if (folder / "nesting.png").is_file():
        out.append(_image((folder / "nesting.png").read_bytes(), "nesting sheets"))
    return "\n".join(out)


def report_html(mesh: SCMCMesh, rows: list[ScheduleRow], offsets: OffsetReport, check: CheckReport,
                families: Families | None = None, tol_mm: float = 0.1,
                pictures: Sequence[tuple[bytes, str]] = (), nesting: Path | None = None,
                title: str = "S-CMC gridshell", sections: Sequence[str] = ()) -> str:
    """The whole page as text (``pictures``: (PNG bytes, caption) pairs; ``sections``: more
    ``<h2>`` sections as HTML, e.g. a structural analysis's)."""
    from scmc.scmc_mesh import METRES_PER_UNIT

    source = mesh.meta.get("source", {}) if isinstance(mesh.meta, dict) else {}
    what = ", ".join(f"{k} {v}" for k, v in source.items() if isinstance(v, (str, int, float)))
    parts = [f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
             f'<meta http-equiv="Content-Security-Policy" content="{CSP}">'
             f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>",
             f"<h1>{html.escape(title)}</h1><p>{_part_counts(mesh, rows)}; t = {mesh.t:.10g}, units {mesh.units}"
             f"{'; ' + html.escape(what) if what else ''}.</p>"]
    parts += [_image(png, caption) for png, caption in pictures[:1]]
    parts.append(check_section(check))
    parts.append(offset_section(offsets, mesh.units))
    parts.append(quantities_section(rows))
    if families is not None:
        parts.append(families_section(families, rows, tol_mm,
                                      METRES_PER_UNIT[mesh.units] / METRES_PER_UNIT["mm"]))
    if nesting is not None:
        parts.append(nesting_section(Path(nesting)))
    parts += list(sections)
    if len(pictures) > 1:
        parts.append("<h2>Pictures</h2>")
        parts += [_image(png, caption) for png, caption in pictures[1:]]
    parts.append("</body></html>\n")
    return "\n".join(parts)


def _part_counts(mesh: SCMCMesh, rows: list[ScheduleRow]) -> str:
    """``208 beams, 121 nodes, 88 glass panels``: the mesh's, or the schedule's when the
    gridshell is cut at its wires (it has edge beams then)."""
    count = Counter(r.kind for r in rows)
    if not count["edge-beam"]:
        return f"{mesh.n_edges} beams, {mesh.n_vertices} nodes, {mesh.n_faces} glass panels"
    return (f"{count['beam']} beams, {count['node']} nodes, {count['panel']} glass panels, "
            f"{count['edge-beam']} edge-beam segments (cut at the wires)")


def write_report(path: str | os.PathLike, *args, **kwargs) -> None:
    """Write :func:`report_html` to ``path`` (UTF-8)."""
    Path(path).write_text(report_html(*args, **kwargs), encoding="utf-8")
