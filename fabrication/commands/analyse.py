"""``scmc-fab analyse``: a thin command-line layer over :func:`fabrication.analysis.study.analyse_gridshell`."""

from __future__ import annotations

import argparse
from pathlib import Path

from scmc.cli.args import output_folder_name, positive_float, positive_int

MAX_MODES = 12


def mode_count(text: str) -> int:
    """A whole number of buckling modes, 1 … MAX_MODES."""
    value = positive_int(text)
    if value > MAX_MODES:
        raise argparse.ArgumentTypeError(f"at most {MAX_MODES} modes, got {value}")
    return value


ORDER = 60   # its place in scmc-fab --help


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``analyse`` sub-command."""
    ana = subparsers.add_parser(
        "analyse", help="structural analysis: deflection, member utilisation and buckling",
        description="Model the gridshell as a 3-D frame (one Timoshenko beam per edge with its "
                    "rectangular section h or t*h by b in its beam plane, rigid nodes), load it "
                    "with the steel and glass weight and snow on plan, combine the cases after "
                    "EN 1990 (1.35 G + 1.5 S; SLS G + S), solve with pyfe3d and check the "
                    "solution with an independent assembly; write analysis.json, members.csv, "
                    "nodes.csv, report.html, deformed.png, utilisation.png and buckling.png into DIR. "
                    "A mesh whose file records its fixed wires (meta.wires) is analysed as the "
                    "export cuts it: beams cut at the walls, the edge beam along each wire (pinned), "
                    "glass and snow on the clipped panels.")
    ana.add_argument("mesh", metavar="MESH.json", help="scmc-mesh file (from 'scmc-fab generate')")
    ana.add_argument("-o", "--out", required=True, metavar="DIR", type=output_folder_name,
                     help="output folder (staged, renamed into place; an existing folder only "
                          "if scmc-fab wrote it, or with --force)")
    ana.add_argument("--export", metavar="DIR", default=None,
                     help="export folder of this mesh ('scmc-fab export'): its schedule.csv "
                          "gives every beam's height and width and every panel's glass mass")
    ana.add_argument("--loads", default="self,snow:0.8,snow-half:0.8", metavar="LIST",
                     help="load cases: self (steel and glass), snow:S and snow-half:S with S "
                          "in kN/m² of plan (default self,snow:0.8,snow-half:0.8)")
    ana.add_argument("--supports", default="wires", metavar="KIND",
                     help="wires: every boundary node pinned, or on a mesh cut at its wires "
                          "every node of its edge beams (default); planes: nodes on the "
                          "ground pinned, nodes on an end plane of the mesh sliding in it; "
                          "nodes:FILE: a CSV of 'node,DIRS' (pinned, fixed, or letters of "
                          "xyzXYZ). Mirror planes of the mesh's meta are symmetry conditions")
    ana.add_argument("--steel", default="S355", metavar="GRADE",
                     help="steel grade for f_y: S235, S275, S355 (default), S420, S460")
    ana.add_argument("--beam-height", type=positive_float, default=0.12, metavar="H",
                     help="beam height h of family-1 beams in metres; family 2 gets t*h (default 0.12)")
    ana.add_argument("--beam-width", type=positive_float, default=0.06, metavar="W",
                     help="beam width in metres (default 0.06)")
    ana.add_argument("--edge-beam-height", type=positive_float, default=None, metavar="H",
                     help="section height of the edge beam along a fixed wire, along the face "
                          "normal (a mesh whose file records wires is analysed cut at them; "
                          "default the beam height)")
    ana.add_argument("--edge-beam-width", type=positive_float, default=None, metavar="W",
                     help="section width of the edge beam, in the face plane (default the beam width)")
    ana.add_argument("--glass-thickness", type=positive_float, default=0.012, metavar="T",
                     help="glass thickness in metres (default 0.012)")
    ana.add_argument("--modes", type=mode_count, default=2, metavar="K",
                     help="buckling load factors computed per case and ULS combination, 1 to "
                          f"{MAX_MODES} (default 2)")
    ana.add_argument("--no-check", action="store_true",
                     help="skip the independent scipy assembly that checks the engine")
    ana.add_argument("--no-pictures", action="store_true", help="no PNG pictures")
    ana.add_argument("--force", action="store_true",
                     help="replace an existing --out folder that scmc-fab did not write")
    ana.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    ana.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Analyse and write; one summary line unless quiet."""
    from scmc.codec import read_scmc_mesh
    from scmc.progress import Progress

    from fabrication.analysis.gridshell import GridshellSizes
    from fabrication.analysis.run import parse_loads
    from fabrication.analysis.study import STAGES, AnalysisOptions, analyse_gridshell

    loads = parse_loads(args.loads)
    mesh = read_scmc_mesh(args.mesh)
    sizes = GridshellSizes(height=args.beam_height, width=args.beam_width,
                           glass_thickness=args.glass_thickness, edge_beam_height=args.edge_beam_height,
                           edge_beam_width=args.edge_beam_width)
    options = AnalysisOptions(loads=loads, supports=args.supports, steel=args.steel, sizes=sizes,
                              export=args.export, check=not args.no_check, modes=args.modes,
                              pictures=not args.no_pictures, force=args.force)
    inputs = (args.mesh,) + ((args.export,) if args.export else ())
    data = analyse_gridshell(mesh, args.out, options, Progress(STAGES, enabled=not args.quiet),
                             inputs=inputs)
    if not args.quiet:
        uls = [r for r in data["results"] if r["kind"] == "ULS"]
        worst = max(uls, key=lambda r: r["max_utilisation"]) if uls else data["results"][0]
        lam = min((r["buckling_factors"][0] for r in uls if r["buckling_factors"]), default=None)
        d = max(r["max_displacement_m"] for r in data["results"] if r["kind"] != "ULS")
        cut = " (cut at the wires)" if "frame" in data else ""
        print(f"wrote {Path(args.out)}: {data['model']['members']} beams{cut}; max deflection "
              f"{d * 1e3:.2f} mm, utilisation {worst['max_utilisation']:.3f} ({worst['name']}), "
              + (f"lowest buckling factor {lam:.3g}" if lam is not None
                 else "no buckling (no member in compression)"))
    return 0
