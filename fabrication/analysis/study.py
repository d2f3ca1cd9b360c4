"""One structural analysis of a gridshell, from the mesh (or an export folder) to the folder of
results: the frame, its loads, the engine's solution, the independent check, the files.
"""

from __future__ import annotations

import csv
import io
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from scmc.errors import SCMCError
from scmc.model import METRES_PER_UNIT, SCMCMesh
from scmc.staging import staged_folder
from scmc.validation import length_for_mesh, read_text

from . import outputs
from .engine import Pyfe3dSolver
from .gridshell import GridshellSizes, glass_weight, gridshell_frame, snow_load, steel_weight
from .model import DOF, FrameModel, check_model
from .reference import ReferenceSolver
from .run import GAMMA_G, GAMMA_Q, Load, Result, analyse
from .sections import E_STEEL, G_STEEL, GRAVITY, rectangles, yield_strength

STAGES = 7
CODE = (f"Combinations EN 1990 Eq. 6.10 (STR): ULS {GAMMA_G} G + {GAMMA_Q} S, SLS characteristic "
        f"G + S. Member check EN 1993-1-1 6.2.1(7), linear interaction |N|/(A f_y) + "
        f"|M_y|/(W_y f_y) + |M_z|/(W_z f_y) ≤ 1, elastic sections, γ_M0 = 1.0; no shear, member "
        f"or lateral-torsional buckling check: global stability by linear buckling (λ₁).")
METHOD = (f"3-D frame, rigid nodes at mid-height of the node axes, one Timoshenko beam per edge "
          f"(pyfe3d BeamC), solid rectangular sections h / t·h × b in the beam plane, steel E = "
          f"{E_STEEL / 1e9:g} GPa, G = {G_STEEL / 1e9:.1f} GPa, 7850 kg/m³; the steel's weight "
          f"along the members, glass and snow at the nodes, g = {GRAVITY} m/s².")


@dataclass(frozen=True)
class AnalysisOptions:
    loads: dict[str, float]                  # case -> value (snow in kN/m²)
    supports: str = "wires"
    steel: str = "S355"
    sizes: GridshellSizes = field(default_factory=GridshellSizes)
    export: str | None = None                # export folder whose schedule gives the sizes
    check: bool = True                       # also solve with the independent assembly
    modes: int = 2
    pictures: bool = True
    force: bool = False                      # replace an output folder scmc-fab did not write


def export_sizes(folder: Path, mesh: SCMCMesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Beam heights and widths (E,) and glass masses (F,) in SI units from an export's
    ``schedule.csv``, which must list every beam and panel of ``mesh``."""
    path = folder / "schedule.csv"
    if not folder.is_dir():
        raise SCMCError(f"--export {str(folder)!r}: not an export folder (no such folder)")
    if not path.exists():
        raise SCMCError(f"--export {str(folder)!r}: not an export folder (no schedule.csv in it)")
    rows = list(csv.DictReader(io.StringIO(read_text(path, "schedule"))))
    beams = {r["id"]: r for r in rows if r.get("kind") == "beam"}
    panels = {r["id"]: r for r in rows if r.get("kind") == "panel"}
    if len(beams) != mesh.n_edges or len(panels) != mesh.n_faces:
        raise SCMCError(f"{path} lists {len(beams)} beams and {len(panels)} panels, the mesh has "
                        f"{mesh.n_edges} edges and {mesh.n_faces} faces: not this mesh's export")
    try:
        H = np.array([float(beams[f"B{e}-F{mesh.family[e]}"]["height_m"]) for e in range(mesh.n_edges)])
        b = np.array([float(beams[f"B{e}-F{mesh.family[e]}"]["width_m"]) for e in range(mesh.n_edges)])
        glass = np.array([float(panels[f"P{f}"]["mass_kg"]) for f in range(mesh.n_faces)])
    except (KeyError, ValueError, TypeError) as exc:
        raise SCMCError(f"{path}: unreadable beam or panel row ({exc})") from None
    m = METRES_PER_UNIT[mesh.units]
    for name, values in (("height_m", H), ("width_m", b)):
        bad = np.flatnonzero(~(values > 0))
        if bad.size:   # named as the member it is, with the schedule as the culprit
            e = int(bad[0])
            raise SCMCError(f"member {e} has a zero section in {path} ({name} {values[e]:g})")
        for e in (int(np.argmin(values)), int(np.argmax(values))):
            length_for_mesh(float(values[e]) / m, f"{path.name} {name} of B{e}", mesh.vertices,
                            mesh.edges, mesh.units)
    if not np.all(np.isfinite(glass) & (glass >= 0)):
        f = int(np.flatnonzero(~(np.isfinite(glass) & (glass >= 0)))[0])
        raise SCMCError(f"{path}: panel P{f} has mass {glass[f]:g} kg")
    return H, b, glass


def build(mesh: SCMCMesh, options: AnalysisOptions) -> tuple[FrameModel, dict[str, Load]]:
    """The frame and the nodal load vector of every case."""
    model = gridshell_frame(mesh, options.sizes, options.supports)
    glass = None
    if options.export is not None:
        if not options.export:
            raise SCMCError("--export needs the export folder (empty path given)")
        H, b, mass = export_sizes(Path(options.export), mesh)
        model = replace(model, sections=rectangles(H, b, model.sections.share))
        f = np.zeros((mesh.n_vertices, DOF))
        np.add.at(f[:, 2], mesh.faces.ravel(), -np.repeat(mass * GRAVITY / 4, 4))
        glass = f.ravel()
    check_model(model)
    loads = {}
    for name, value in options.loads.items():
        if name == "self":
            nodal, member = steel_weight(model)
            glass = glass_weight(mesh, options.sizes) if glass is None else glass
            loads[name] = Load(nodal + glass, member)
        else:
            loads[name] = Load(snow_load(mesh, value, half=name == "snow-half"))
    return model, loads


def agreement(a: list[Result], b: list[Result]) -> dict[str, float]:
    """Largest relative differences of two solvers: displacements (against the largest) and
    first buckling factors."""
    du = max(float(np.abs(x.u - y.u).max() / np.abs(y.u).max()) for x, y in zip(a, b))
    dl = [abs(x.buckling[0] / y.buckling[0] - 1) for x, y in zip(a, b)
          if x.buckling.size and y.buckling.size]
    return {"displacement": du, "buckling": float(max(dl, default=0.0))}


def analyse_gridshell(mesh: SCMCMesh, out_dir: str, options: AnalysisOptions, progress,
                      inputs: tuple = ()) -> dict:
    """Build, solve, check and write; returns the content of ``analysis.json``."""
    timings: dict[str, float] = {}
    fy = yield_strength(options.steel)
    with progress.stage("frame model and loads"):
        t0 = time.perf_counter()
        model, loads = build(mesh, options)
        timings["model"] = time.perf_counter() - t0
    with progress.stage(f"pyfe3d: {len(model.members)} beam elements"):
        t0 = time.perf_counter()
        engine = Pyfe3dSolver(model)
        timings["engine_assembly"] = time.perf_counter() - t0
    results, times = analyse(model, loads, fy, engine, options.modes,
                             stage=lambda label: progress.stage(f"pyfe3d: {label}"))
    timings.update({f"engine_{k}": v for k, v in times.items()})
    check = None
    with progress.stage("check by the independent scipy assembly"):
        if options.check:
            t0 = time.perf_counter()
            ref, _ = analyse(model, loads, fy, ReferenceSolver(model), options.modes)
            timings["check"] = time.perf_counter() - t0
            check = agreement(results, ref)
    data = _data(mesh, model, options, fy, results, check, inputs)
    data["timings_s"] = timings
    with progress.stage("pictures"):
        pictures = _pictures(model, results) if options.pictures else []
    with progress.stage("write"), staged_folder(out_dir, "analysis", options.force, inputs) as tmp:
        outputs.write_json(data, tmp / "analysis.json")
        outputs.write_csv(outputs.member_rows(model, mesh.family, results), tmp / "members.csv")
        outputs.write_csv(outputs.node_rows(model, results), tmp / "nodes.csv")
        for png, caption, name in pictures:
            (tmp / name).write_bytes(png)
        page = outputs.report_page(data, data["results"], [(p, c) for p, c, _ in pictures])
        (tmp / "report.html").write_text(page, encoding="utf-8")
    return data


def _data(mesh: SCMCMesh, model: FrameModel, options: AnalysisOptions, fy: float,
          results: list[Result], check: dict | None, inputs: tuple) -> dict:
    s = model.sections
    mass = float((s.area * model.lengths()).sum() * 7850.0)
    return {"method": METHOD, "code": CODE,
            "inputs": {"mesh": str(inputs[0]) if inputs else None, "export": options.export,
                       "supports": options.supports, "loads": options.loads, "steel": options.steel,
                       "f_y_MPa": fy / 1e6, "beam_height_m": options.sizes.height,
                       "beam_width_m": options.sizes.width,
                       "glass_thickness_m": options.sizes.glass_thickness},
            "model": {"nodes": model.n_nodes, "members": len(model.members),
                      "supported_nodes": len(model.restraints), "steel_mass_kg": mass},
            "results": [outputs.summary(r, mesh.family) for r in results],
            "check": check}


def _pictures(model: FrameModel, results: list[Result]) -> list[tuple[bytes, str, str]]:
    import io

    def png(draw) -> bytes:
        buf = io.BytesIO()
        draw(buf)
        return buf.getvalue()

    sls = [r for r in results if r.kind == "SLS"] or results
    worst = max(sls, key=lambda r: r.deflection.max())
    uls = [r for r in results if r.kind == "ULS"] or results
    gov = max(uls, key=lambda r: r.utilisation.max())
    buck = [r for r in uls if r.buckling.size]
    out = [(png(lambda f: outputs.plot_shape(model, worst.u, f"deformed, {worst.name}", f)),
            f"Deformed shape under {worst.name}, colour: displacement", "deformed.png"),
           (png(lambda f: outputs.plot_utilisation(model, gov.utilisation, f"utilisation, {gov.name}", f)),
            f"Member utilisation under {gov.name}", "utilisation.png")]
    if buck:
        first = min(buck, key=lambda r: r.buckling[0])
        mode = first.mode / np.abs(first.mode.reshape(-1, DOF)[:, :3]).max()
        out.append((png(lambda f: outputs.plot_shape(
            model, mode, f"first buckling mode, {first.name}, λ₁ = {first.buckling[0]:.3g}", f,
            unit=1.0, label="mode amplitude")), f"First buckling mode of {first.name}", "buckling.png"))
    return out
