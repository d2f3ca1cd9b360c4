"""One structural analysis of a gridshell, from the mesh (or an export folder) to the folder of
results: the frame, its loads, the engine's solution, the independent check, the files.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from scmc.errors import SCMCError
from scmc.scmc_mesh import SCMCMesh
from scmc.staging import staged_folder

from . import outputs
from .engine import Pyfe3dSolver
from .cutframe import mesh_clipping
from .cutloads import build_cut
from .exported import read_export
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

CUT_METHOD = ("Cut at the fixed wires as exported: the edges inside, the kept parts of the cut "
              "edges to their crossings with the walls, one member per edge-beam segment (height "
              "along its face's normal), the edge-beam nodes pinned; glass and snow on the clipped "
              "panels, shared equally by their corners.")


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


def build(mesh: SCMCMesh, options: AnalysisOptions) -> tuple[FrameModel, dict[str, Load]]:
    """The frame and the nodal load vector of every case: of the gridshell cut at its wires
    when the mesh records them (:mod:`.cutloads`), else of every edge of the mesh."""
    clipping = mesh_clipping(mesh)
    if clipping is not None:
        return build_cut(mesh, clipping, options)
    model = gridshell_frame(mesh, options.sizes, options.supports)
    glass = None
    if options.export is not None:
        if not options.export:
            raise SCMCError("--export needs the export folder (empty path given)")
        sizes = read_export(Path(options.export), mesh)
        model = replace(model, sections=rectangles(sizes.height, sizes.width, model.sections.share))
        glass = sizes.weights(mesh)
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
    data["pictures"] = [{"file": name, "caption": caption} for _, caption, name in pictures]
    with progress.stage("write"), staged_folder(out_dir, "analysis", options.force, inputs) as tmp:
        outputs.write_json(data, tmp / "analysis.json")
        outputs.write_csv(outputs.member_rows(model, mesh.family, results), tmp / "members.csv")
        outputs.write_csv(outputs.node_rows(model, results), tmp / "nodes.csv")
        for png, caption, name in pictures:
            (tmp / name).write_bytes(png)
        page = outputs.report_page(data, [(p, c) for p, c, _ in pictures])
        (tmp / "report.html").write_text(page, encoding="utf-8")
    return data


def _data(mesh: SCMCMesh, model: FrameModel, options: AnalysisOptions, fy: float,
          results: list[Result], check: dict | None, inputs: tuple) -> dict:
    s = model.sections
    mass = float((s.area * model.lengths()).sum() * 7850.0)
    out = {"method": METHOD, "code": CODE,
            "inputs": {"mesh": str(inputs[0]) if inputs else None, "export": options.export,
                       "supports": options.supports, "loads": options.loads, "steel": options.steel,
                       "f_y_MPa": fy / 1e6, "beam_height_m": options.sizes.height,
                       "beam_width_m": options.sizes.width,
                       "glass_thickness_m": options.sizes.glass_thickness},
            "model": {"nodes": model.n_nodes, "members": len(model.members),
                      "supported_nodes": len(model.restraints), "steel_mass_kg": mass},
            "results": [outputs.summary(r, mesh.family, model) for r in results],
            "check": check}
    if "frame" in model.labels:       # cut at the wires: what the frame is made of
        out["inputs"].update(edge_beam_height_m=options.sizes.edge_beam_height or options.sizes.height,
                             edge_beam_width_m=options.sizes.edge_beam_width or options.sizes.width)
        out["method"] = f"{METHOD} {CUT_METHOD}"
        out["frame"] = model.labels["frame"]
        out["frame_counts"] = model.labels["counts"]
    return out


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
