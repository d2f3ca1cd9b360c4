"""The Great Court gridshell beside the built roof: film → generate mesh → check → export (every
format) → nest, then one markdown table.

The model is the east half of the British Museum's Great Court (``great-court.json``: 36.5 ×
97 m, the drum Ø 44 m raised 4 m, the mirror plane x = 0 a sliding edge), or the courtyard
quarter (``--case quarter``: 36.5 × 48.5 m, drum at the court's centre at z = 0, mirror planes
x = 0 and y = 0), which is *not* the court. The chain is run through the command line into
``--out`` (or taken from ``--from DIR``, every step whose output is there kept), and the
figures are read from what it wrote: ``schedule.csv``, ``types.csv``, ``offset-check.json``, the
mesh's ``meta``, ``check.txt`` and the nest's summary line (``nest.txt``) with ``nesting.csv``.

The whole court is the model's orbit under its mirrors (``benchmarks/court_table.py``): counts
and masses are summed with each part's multiplicity (2 per mirror, 1 for a part on a mirror),
and the whole court's part types are found by the export's own congruence test over the
mirrored prisms, rebuilt with the export's library calls.

    python benchmarks/great_court.py [--case court|quarter] [--out DIR | --from DIR] [--verify] [--png PNG]

``--verify`` re-reads the glass area of every cut sheet (ezdxf, shapely) and the volume of every
steel solid of the STEP (OpenCASCADE) against the schedule; ``--png`` puts the film with its
net and the S-CMC cut at the wires (generate mesh's picture) beside the export's render.

The built roof (Foster + Partners, Buro Happold, Waagner-Biro, 2000) after C. J. K. Williams,
"The analytic and numerical definition of the geometry of the British Museum Great Court Roof"
(2001): 4,878 steel members, 1,566 nodes, 3,312 triangular glass panes, each a different shape,
about 6,100 m² of glazing over the 73 × 97 m court, the drum Ø 44 m, 3 m north of the centre.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import re
import subprocess
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import court_table as ct   # benchmarks/court_table.py, beside this script

from scmc.scmc_mesh import METRES_PER_UNIT

ROOT = Path(__file__).resolve().parent.parent
BOUNDARIES = ROOT / "examples" / "boundaries"
TRIM_MM = 20.0     # the nest's unusable border along every sheet edge (its default), in mm


@dataclass(frozen=True)
class Case:
    boundary: Path
    inflate: tuple[str, ...]    # how the film is inflated
    film_edge: float            # the film's triangles (m)
    cell: float                 # the net's edge length (m)
    title: str
    whole: str                  # the header of the mirrored column


CASES = {
    # 1.25 m: an isothermic net's cells grow towards its umbilics (the largest panel is about
    # three mean cells across), and at 1.5 m and more a dozen panes are over the 3.21 m
    # width of a float glass sheet
    "court": Case(BOUNDARIES / "great-court.json", ("--volume", "8000"), 1.0, 1.25,
                  "Great Court, east half (mirror x = 0)", "whole court: the half and its mirror image"),
    "quarter": Case(BOUNDARIES / "courtyard-quarter.json", ("--height", "8"), 1.0, 1.0,
                    "courtyard quarter (mirrors x = 0, y = 0): NOT the Great Court",
                    "the quarter mirrored to a whole courtyard: NOT the Great Court"),
}
BUILT = {"glazing": "≈ 6,100", "panels": "3,312 triangles (flat)", "members": "4,878",
         "nodes": "1,566", "panel_types": "3,312 (every pane different)", "plan": "73 × 97 m, drum Ø 44 m, 3 m N"}


def cli(args: list[str], log: Path) -> tuple[int, str]:
    """One ``scmc-fab`` command in this interpreter (the checkout on PYTHONPATH): exit status
    and its output, also kept in ``log``."""
    run = subprocess.run([sys.executable, "-m", "scmc.cli", *args], capture_output=True, text=True,
                         env=os.environ | {"PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])})
    log.write_text(run.stdout + run.stderr, encoding="utf-8")
    return run.returncode, (run.stdout + run.stderr).strip()


def chain(case: Case, work: Path, reuse: bool, a: argparse.Namespace) -> str | None:
    """Run every step whose output is missing (all of them unless ``reuse``); the first refusal
    as '<step>: <its last line>', or None."""
    size = ["--beam-height", str(a.beam_height), "--beam-width", str(a.beam_width)]
    steps = [("inflate", "film.ply", ["inflate", str(case.boundary), *case.inflate, "--edge-length",
                                      str(case.film_edge), "-o", "film.ply", "-q"]),
             ("generate mesh", "mesh.json", ["generate", "mesh", "film.ply", "--edge-length", str(case.cell),
                                             "-o", "mesh.json", "-q"]),
             ("check", "check.txt", ["check", "mesh.json", "--beam-height", str(a.beam_height)]),
             ("export", "fab", ["export", "mesh.json", "--out", "fab", *size, "-q"]),
             ("nest", "nest.txt", ["nest", "fab", "--out", "nesting", "--sheet", a.sheet, "--trim", str(TRIM_MM), "-q"])]
    cwd = Path.cwd()
    os.chdir(work)
    try:
        for name, output, args in steps:
            if reuse and Path(output).exists():
                continue
            code, text = cli(args, Path(f"{name.replace(' ', '-')}.log"))
            if name in ("check", "nest") and code in (0, 1):
                Path(output).write_text(text + "\n", encoding="utf-8")
            if code != 0:
                return f"{name}: {text.splitlines()[-1] if text else f'exit {code}'}"
    finally:
        os.chdir(cwd)
    return None


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def rebuild(work: Path, h: float, b_m: float, m: ct.Mirrors):
    """The export's parts, rebuilt by its own library calls for its beam height ``h`` (mesh
    units) and width ``b_m`` (metres), in the frame it builds them in (about the site origin),
    and the mirrors moved into that frame."""
    from fabrication.export import ExportOptions
    from fabrication.gridshell import exported_gridshell
    from fabrication.site import local_mesh
    from scmc.clipping import wires_from_meta
    from scmc.codec import read_scmc_mesh

    mesh, origin = local_mesh(read_scmc_mesh(work / "mesh.json"))
    opts = ExportOptions(beam_height=h, beam_width=b_m / METRES_PER_UNIT[mesh.units])
    sizes = opts.resolved(mesh.units)
    shell = exported_gridshell(mesh, sizes, wires_from_meta(mesh.meta), origin, opts.edge_beam_sizes(sizes))
    return mesh, shell, ct.Mirrors(m.point - origin, m.normal)


def mirrored(parts: dict[str, ct.Parts], m: ct.Mirrors, seam_tol: float, type_tol: float) -> dict:
    """Per kind: each part's multiplicity by name, the parts on a mirror, the half model's and
    the whole court's part types (and mirror classes), the panels across a mirror."""
    out = {}
    for kind, p in parts.items():
        on = ct.on_planes(p.nodes, m, seam_tol) & p.seam_ok[:, None]
        sided = kind == "panel"
        half = ct.court_types(kind, p.corners, on[:, :0], ct.Mirrors(m.point[:0], m.normal[:0]), type_tol, sided)
        full = ct.court_types(kind, p.corners, on, m, type_tol, sided)
        out[kind] = {"mult": dict(zip(p.names, ct.multiplicity(on).tolist())), "seam": int(on.any(axis=1).sum()),
                     "half_types": half.n_types, "types": full.n_types, "classes": full.n_mirror_classes,
                     "across": int(ct.across_planes(p.nodes, m, seam_tol).sum()) if kind == "panel" else 0}
    return out


def longest_side_mm(dxf: Path) -> float:
    """The longest side of a cut sheet's CUT outline, re-read with ezdxf (mm)."""
    import ezdxf

    poly = next(e for e in ezdxf.readfile(dxf).modelspace().query("LWPOLYLINE") if e.dxf.layer == "CUT")
    xy = np.array([(p[0], p[1]) for p in poly.get_points()])
    return float(np.linalg.norm(np.roll(xy, -1, 0) - xy, axis=1).max())


def figures(work: Path, m: ct.Mirrors) -> dict:
    """Everything the table shows, read from the chain's files (and the mirrored counting)."""
    fab = work / "fab"
    rows = read_csv(fab / "schedule.csv")
    meta = json.loads((work / "mesh.json").read_text(encoding="utf-8"))["meta"]
    fit = meta["net"]["wire_fit"]
    seam_tol = 1.001 * (fit.get("mirror_offset_max") or 0.0) + 1e-9 * fit["span"]
    offsets = json.loads((fab / "offset-check.json").read_text(encoding="utf-8"))
    # the sizes the export was run with (a --from folder may have been made with others)
    width = float(next(r["width_m"] for r in rows if r["kind"] == "beam"))
    mesh, shell, local = rebuild(work, offsets["beam_height"], width, m)
    parts = ct.exported_parts(mesh, shell)
    mir = mirrored(parts, local, seam_tol, 0.1e-3)
    clipped = {f"P{f}" for f, c in zip(shell.cut.panel_faces, shell.cut.panel_clipped) if c}
    # the same counts another way: every copy made, a seam node welded to its image (they are
    # at most twice the mirror offset apart; distinct nodes are a good part of a cell apart)
    welded = ct.welded_counts(mesh.vertices, np.flatnonzero(shell.cut.node_kept),
                              mesh.edges[shell.cut.beam_kept], local, 2.02 * seam_tol)
    return {"rows": rows, "meta": meta, "welded": welded, "fit": fit, "seam_tol": seam_tol, "mirror": mir,
            "clipped": clipped, "types_csv": Counter(r["kind"] for r in read_csv(fab / "types.csv")),
            "offsets": offsets, "width": width, "h_m": offsets["beam_height"] * METRES_PER_UNIT[mesh.units],
            "check": (work / "check.txt").read_text(encoding="utf-8"),
            "nest": (work / "nest.txt").read_text(encoding="utf-8").strip().splitlines()[-1],
            "placed": read_csv(work / "nesting" / "nesting.csv"), "fab": fab,
            "film_area": json.loads((work / "film.json").read_text(encoding="utf-8"))["area"],
            "formats": sorted(p.name for p in fab.iterdir() if p.is_file() and not p.name.startswith("."))
            + [f"panels/ ({len(list((fab / 'panels').glob('P*.dxf')))} DXF)"]}


def kind_of(row: dict[str, str]) -> str:
    """The part kind of a schedule row, as the part types name it."""
    return f"beam-{row['family']}" if row["kind"] == "beam" else row["kind"]


def total(f: dict, kinds: tuple[str, ...], column: str | None = None) -> tuple[float, float]:
    """(model, whole court) sum of ``column`` (or the count) over rows of ``kinds``."""
    half = full = 0.0
    for r in f["rows"]:
        k = kind_of(r)
        if k in kinds:
            v = 1.0 if column is None else float(r[column])
            half += v
            full += v * f["mirror"][k]["mult"][r["id"]]
    return half, full


def n(x: float, digits: int = 0) -> str:
    return f"{x:,.{digits}f}"


def extremes(f: dict) -> tuple[str, str, str]:
    """The largest panel, the smallest and the smallest planar quad (not clipped) by area: area
    and the longest side of its cut sheet."""
    panels = sorted((float(r["area_m2"]), r["id"]) for r in f["rows"] if r["kind"] == "panel")
    quads = [p for p in panels if p[1] not in f["clipped"]]
    cells = []
    for area, name in (panels[-1], panels[0], quads[0]):
        side = longest_side_mm(f["fab"] / "panels" / f"{name}.dxf")
        cells.append(f"{name}: {area:.4g} m², longest side {side:,.0f} mm" + (" (clipped)" if name in f["clipped"] else ""))
    return cells[0], cells[1], cells[2]


def heights(f: dict) -> str:
    """The beam heights of each family in the schedule, against h and t·h of the offset check."""
    fam = {k: sorted({round(float(r["height_m"]), 9) for r in f["rows"] if r["kind"] == "beam" and r["family"] == k})
           for k in ("1", "2")}
    o = f["offsets"]
    return (f"family 1: {', '.join(f'{1000 * h:.4f}' for h in fam['1'])} mm, family 2: "
            f"{', '.join(f'{1000 * h:.4f}' for h in fam['2'])} mm (h = {1000 * f['h_m']:.4f}, "
            f"t·h = {1000 * f['h_m'] * o['t']:.4f} mm, t = {o['t']:.7f})")


def torsion(f: dict) -> str:
    """The offset check's beam-plane residuals: a beam twisted at a node has its plane off the
    node's axis or out of plane."""
    o = f["offsets"]
    bad = sum(any(v > o["tolerance"] for k, v in node.items() if k != "node") for node in o["nodes"])
    mx = o["maxima"]
    return (f"{bad} of the S-CMC's {len(o['nodes']):,} nodes past {o['tolerance']:.0e}: beam plane ∋ node axis "
            f"{mx['axis']:.1e}, beam quad planarity {mx['planarity']:.1e} (relative)")


def nest_cells(f: dict, copies: int) -> tuple[str, str]:
    """Sheets and yield of the model's nesting, and the whole court's bound from it."""
    line = f["nest"]
    sheets = len({p["sheet"] for p in f["placed"]})
    w, h = (float(v) for v in re.search(r"of (\d+(?:\.\d+)?)x(\d+(?:\.\d+)?) mm", line).groups())
    area = sum(float(p["area_mm2"]) for p in f["placed"])
    util = re.search(r"utilisation ([\d.]+)%", line).group(1)
    trim = 2 * TRIM_MM
    model = (f"{len(f['placed']):,} panels on {sheets} sheets {w:.0f} × {h:.0f} mm, yield "
             f"{100 * area / (sheets * w * h):.1f} % of the sheets, "
             f"{100 * area / (sheets * (w - trim) * (h - trim)):.1f} % inside the trim (nest: {util} %)")
    return model, f"≤ {copies * sheets} sheets ({copies} × the model's layout, mirrored), same yield"


def row(cells: list[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def table(case: Case, f: dict, m: ct.Mirrors) -> list[str]:
    """The markdown table: the row, the built roof, the model as exported, the whole court."""
    copies, m0 = m.copies, ct.Mirrors(m.point[:0], m.normal[:0])
    mir, seam = f["mirror"], f["mirror"]["node"]["seam"]
    area = total(f, ("panel",), "area_m2")
    panels = total(f, ("panel",))
    clip_half = sum(1 for r in f["rows"] if r["kind"] == "panel" and r["id"] in f["clipped"])
    b1, b2, eb = total(f, ("beam-1",)), total(f, ("beam-2",)), total(f, ("edge-beam",))
    nodes = total(f, ("node",))
    steel = total(f, ("beam-1", "beam-2", "edge-beam", "node"), "mass_kg")
    big, small, quad = extremes(f)
    nest_model, nest_full = nest_cells(f, copies)
    sb = mir["beam-1"]["seam"] + mir["beam-2"]["seam"]
    tc = f["types_csv"]
    lines = [f"**{case.title}**: the model as exported, and its {copies} mirror copies",
             "", row(["", "built roof (Williams 2001)", "model as exported", f"{case.whole} (× {copies}, parts on a mirror once)"]),
             "|---|---|---|---|",
             row(["glazing area (m²): the panels' glass / the film's area", BUILT["glazing"],
                  f"{n(area[0])} / {n(f['film_area'])}", f"{n(area[1])} / {n(copies * f['film_area'])}"]),
             row(["panels: planar quads / clipped at the walls", BUILT["panels"], f"{n(panels[0] - clip_half)} / {clip_half}",
                  f"{n(panels[1] - copies * clip_half)} / {copies * clip_half}"]),
             row(["members: beams (family 1 + 2) + edge-beam solids", BUILT["members"],
                  f"{n(b1[0])} + {n(b2[0])} + {n(eb[0])} = {n(b1[0] + b2[0] + eb[0])}",
                  f"{n(b1[1])} + {n(b2[1])} + {n(eb[1])} = {n(b1[1] + b2[1] + eb[1])}"]),
             row(["nodes (connectors)", BUILT["nodes"], n(nodes[0]), n(nodes[1])]),
             row(["on a mirror, counted once: nodes / beams; panels across a mirror", "–",
                  f"{seam} / {sb}; {mir['panel']['across']}", f"{seam} / {sb} (once each); {mir['panel']['across']}"]),
             row(["the same, every copy made and seam nodes welded to their images: nodes / beams", "–", "–",
                  f"{f['welded'][0]:,} / {f['welded'][1]:,}"]),
             row(["panel types (0.1 mm, coated side out) / if the glass may turn over", BUILT["panel_types"],
                  f"{tc['panel']:,} (types.csv; {mir['panel']['half_types']:,} from the rebuilt prisms)",
                  f"{mir['panel']['types']:,} / {mir['panel']['classes']:,}"]),
             row(["beam types (family 1 + 2), node types, edge-beam types", "–",
                  f"{tc['beam-1']:,} + {tc['beam-2']:,}, {tc['node']}, {tc['edge-beam']}",
                  f"{mir['beam-1']['types']:,} + {mir['beam-2']['types']:,}, {mir['node']['types']}, {mir['edge-beam']['types']}"]),
             row(["largest panel", "–", big, "the same"]),
             row(["smallest panel / smallest planar quad", "–", f"{small} / {quad}", "the same"]),
             row([f"steel mass, solid {1000 * f['h_m']:.0f} × {1000 * f['width']:.0f} mm (family 2: t·h), 7,850 kg/m³ (t)", "–",
                  f"{steel[0] / 1000:,.1f}", f"{steel[1] / 1000:,.1f}"]),
             row(["beam heights", "–", heights(f), "the same"]),
             row(["twisted members at the nodes", "–", torsion(f), "the same 0 (a torsion-free node's mirror image is torsion-free)"]),
             row(["wire to the gridshell after the fit", "–", wire_cell(f), "–"]),
             row(["sheets and yield (nest)", "–", nest_model, nest_full]),
             row(["court in plan (the outline's extent)", BUILT["plan"], plan_cell(f, m0), plan_cell(f, m)])]
    return lines


def wire_cell(f: dict) -> str:
    fit = f["fit"]
    ws = "; ".join(f"{w['name']} {1000 * w['after_max']:.1f} mm" for w in fit["wires"])
    mirror = fit.get("mirror_offset_max")
    return ws + (f"; mirror sides off their planes ≤ {1000 * mirror:.1f} mm" if mirror else "")


def plan_cell(f: dict, m: ct.Mirrors) -> str:
    """The plan extent of the film's outline and its mirror images."""
    outline = np.asarray(f["meta"]["wires"]["outline"], float)
    copies = np.concatenate([ct.reflect(outline, m, g) for g in range(m.copies)])
    ext = np.ptp(copies[:, :2], axis=0)
    return f"{ext[0]:.1f} × {ext[1]:.1f} m"


def crop(img: np.ndarray, margin: int = 20) -> np.ndarray:
    """``img`` without the rows and columns of bare background (matplotlib's white, VTK's
    vertical gradient: both the same along a row, so a row or column holds the model where it
    varies along it)."""
    rgb = img[..., :3]
    rows = np.flatnonzero(rgb.std(axis=1).max(axis=1) > 0.02)
    cols = np.flatnonzero((rgb - rgb.mean(axis=1, keepdims=True)).std(axis=0).max(axis=1) > 0.02)
    if not len(rows) or not len(cols):
        return img
    return img[max(rows[0] - margin, 0):rows[-1] + margin, max(cols[0] - margin, 0):cols[-1] + margin]


def verify(f: dict, units: str) -> str:
    """The schedule's sums re-read by other readers: the glass area of every cut sheet (ezdxf's
    outline, shapely's area) and the volume of every steel solid of the STEP (OpenCASCADE)."""
    import ezdxf
    from shapely.geometry import Polygon

    from fabrication.writers.step_cadquery import read_step_parts

    glass = {}
    for dxf in (f["fab"] / "panels").glob("P*.dxf"):
        poly = next(e for e in ezdxf.readfile(dxf).modelspace().query("LWPOLYLINE") if e.dxf.layer == "CUT")
        glass[dxf.stem] = Polygon([(p[0], p[1]) for p in poly.get_points()]).area * 1e-6
    steel = {r["id"]: float(r["volume_m3"]) for r in f["rows"] if r["kind"] != "panel"}
    scale = {"m": 1.0, "mm": 1e-9}[units]
    step = {name: solid.volume * scale for name, solid in read_step_parts(f["fab"] / "gridshell.step", units)
            if name in steel}
    panels = {r["id"]: float(r["area_m2"]) for r in f["rows"] if r["kind"] == "panel"}
    area_rel = max(abs(glass[k] - v) / v for k, v in panels.items()) if glass.keys() == panels.keys() else np.inf
    vol_rel = max(abs(step[k] - v) / v for k, v in steel.items()) if step.keys() == steel.keys() else np.inf
    return (f"re-read: {len(glass)} cut sheets (ezdxf + shapely) {sum(glass.values()):,.3f} m² of glass, "
            f"largest difference from the schedule {area_rel:.1e} (relative); {len(step)} steel solids of the "
            f"STEP (OpenCASCADE) {sum(step.values()):.4f} m³, largest difference {vol_rel:.1e}")


def picture(work: Path, title: str, path: Path) -> None:
    """The chain's own pictures side by side: the film with its net and the S-CMC cut at the
    wires (``mesh.png`` of generate mesh), and the export's render of beams, nodes and glass."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    net, render = crop(plt.imread(work / "mesh.png")), crop(plt.imread(work / "fab" / "render.png"))
    aspect = [img.shape[1] / img.shape[0] for img in (net, render)]
    fig, axes = plt.subplots(1, 2, figsize=(16, 16 / sum(aspect) / 0.94), gridspec_kw={"width_ratios": aspect})
    for ax, img in zip(axes, (net, render)):
        ax.imshow(img)
        ax.set_axis_off()
    fig.suptitle(title, fontsize=11)
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.94, wspace=0.01)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=sorted(CASES), default="court")
    where = ap.add_mutually_exclusive_group()
    where.add_argument("--out", type=Path, help="run the whole chain into this folder (default out/great-court-CASE)")
    where.add_argument("--from", dest="reuse", type=Path, metavar="DIR",
                       help="a folder of an earlier run: its film, mesh, fab/, nesting are kept, missing steps run")
    ap.add_argument("--beam-height", type=float, default=0.18, help="h in m (family 2: t·h; default 0.18)")
    ap.add_argument("--beam-width", type=float, default=0.06, help="m (default 0.06: a solid 180 × 60 mm)")
    ap.add_argument("--sheet", default="6000x3210", help="nesting stock sheet LxH in mm")
    ap.add_argument("--verify", action="store_true",
                    help="re-read the glass area from every cut sheet and the steel volumes from the STEP")
    ap.add_argument("--png", type=Path, help="write the film, its net and the render side by side here")
    a = ap.parse_args()
    case = CASES[a.case]
    work = (a.reuse or a.out or ROOT / "out" / f"great-court-{a.case}").resolve()
    if a.reuse is not None and not work.is_dir():
        print(f"great_court: error: --from {work}: no such folder", file=sys.stderr)
        return 2
    work.mkdir(parents=True, exist_ok=True)
    m = ct.boundary_mirrors(case.boundary)
    refused = chain(case, work, a.reuse is not None, a)
    if refused is not None:
        print(f"**{case.title}**: the chain stopped at {refused}")
        return 1
    f = figures(work, m)
    print("\n".join(table(case, f, m)))
    print(f"\nfiles: {', '.join(f['formats'])}; check: "
          f"{'every row PASS' if 'FAIL' not in f['check'] else 'a row FAILS'}; seam tolerance {1000 * f['seam_tol']:.1f} mm")
    if a.verify:
        print(verify(f, json.loads((work / "mesh.json").read_text(encoding="utf-8"))["units"]))
    if a.png:
        picture(work, case.title, a.png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
