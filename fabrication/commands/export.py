"""``scmc-fab export``: a thin command-line layer over :func:`fabrication.export.export_gridshell`."""

from __future__ import annotations

import argparse

from scmc.cli.args import output_folder_name, positive_float


# The member sizes: positive numbers in the mesh's units, defaults given in metres.
SIZE_OPTIONS = (
    ("--beam-height", "H", "beam height h of family-1 beams; family-2 beams get t*h (default 0.12 m)"),
    ("--beam-width", "W", "beam width, symmetric about the beam plane; also sizes the node "
                          "connectors (hub radius, fin plates, clearance) (default 0.06 m)"),
    ("--joint", "J", "joint width between neighbouring glass panels; each panel is set back by "
                     "J/2 from every edge (default 0.02 m)"),
    ("--glass-thickness", "T", "glass thickness in the STEP model and the schedule (default 0.012 m)"),
    ("--edge-beam-height", "H", "section height of the edge beam along a fixed wire (a mesh whose "
                                "file records wires is cut at them), along the face normal "
                                "(default the beam height)"),
    ("--edge-beam-width", "W", "section width of the edge beam, in the face plane, outward from "
                               "the wire (default the beam width)"),
)


ORDER = 30   # its place in scmc-fab --help


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``export`` sub-command."""
    exp = subparsers.add_parser(
        "export", help="write STEP, glTF, DXF cut sheets, schedule and preview of the gridshell",
        description="Check the orthotropic edge offset on every node, then build one solid per "
                    "beam (planar beam quad M, M - hG thickened symmetrically), one torsion-free "
                    "connector per node (hub along the node axis, one fin per beam in its plane) "
                    "and one flat glass panel per face (set back by half the joint from every "
                    "edge), and write gridshell.step, gridshell.glb, panels/P<face>.dxf, "
                    "gridshell.3dm, gridshell.ifc, report.html, schedule.csv, types.csv, "
                    "offset-check.json and preview.png into DIR (see --formats). A mesh whose "
                    "file records its fixed wires (meta.wires) is cut at their vertical walls: "
                    "beams end at the walls, connectors only inside, clipped glass panels, and "
                    "an edge beam along each wire (see --edge-beam-height). Sizes are in the "
                    "mesh's units; defaults are given in metres and converted for a mesh in "
                    "millimetres.")
    exp.add_argument("mesh", metavar="MESH.json", help="scmc-mesh file (from 'scmc-fab generate')")
    exp.add_argument("--out", required=True, metavar="DIR", type=output_folder_name,
                     help="output folder; written next to DIR first and renamed into place, "
                          "an existing DIR is replaced only after everything succeeded, and "
                          "only if scmc-fab wrote it (or with --force); never a folder holding "
                          "the mesh")
    for flag, metavar, text in SIZE_OPTIONS:
        exp.add_argument(flag, type=positive_float, default=None, metavar=metavar, help=text)
    exp.add_argument("--force", action="store_true",
                     help="export even if the mesh's invariants or the offset check fail; "
                          "offset-check.json then records the failing residuals (without it, a "
                          "failed check writes nothing and exits with status 1); also replaces "
                          "an existing --out folder that scmc-fab did not write")
    exp.add_argument("--step-writer", choices=("direct", "cadquery"), default="direct",
                     help="'direct' formats the STEP entities itself (fast, default); 'cadquery' "
                          "builds a cadquery Assembly and writes it through OpenCASCADE's "
                          "translator (several times slower, same parts, names and colours)")
    exp.add_argument("--formats", default=None, metavar="LIST",
                     help="comma-separated outputs among step, dxf, glb, 3dm, ifc, report "
                          "(default: every one whose Python package is installed); schedule.csv, "
                          "types.csv, offset-check.json and preview.png are always written")
    exp.add_argument("--type-tol", type=positive_float, default=0.1, metavar="MM",
                     help="parts congruent by a rigid motion within MM millimetres share a part "
                          "type (types.csv, DXF and schedule labels; default 0.1)")
    exp.add_argument("--analysis", default=None, metavar="DIR",
                     help="structural analysis folder ('scmc-fab analyse' output) shown in report.html")
    exp.add_argument("--nesting", default=None, metavar="DIR",
                     help="nesting folder ('scmc-fab nest' output) summarised in report.html "
                          "(default: a 'nesting' folder beside --out, if it fits the mesh)")
    exp.add_argument("--no-glb", action="store_true",
                     help="do not write gridshell.glb (the binary glTF preview)")
    exp.add_argument("--no-preview", action="store_true", help="do not render preview.png")
    exp.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    exp.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Check, build and write the gridshell; one summary line unless quiet."""
    from scmc.codec import read_scmc_mesh
    from scmc.progress import Progress

    from fabrication.export import STAGES, ExportOptions, export_gridshell

    mesh = read_scmc_mesh(args.mesh)
    options = ExportOptions(beam_height=args.beam_height, beam_width=args.beam_width,
                            joint=args.joint, glass_thickness=args.glass_thickness,
                            force=args.force, preview=not args.no_preview,
                            glb=not args.no_glb, step_writer=args.step_writer,
                            formats=args.formats, type_tol_mm=args.type_tol, nesting=args.nesting,
                            analysis=args.analysis, edge_beam_height=args.edge_beam_height,
                            edge_beam_width=args.edge_beam_width)
    progress = Progress(STAGES, enabled=not args.quiet)
    result = export_gridshell(mesh, args.out, options, progress=progress, inputs=(args.mesh,))
    if not args.quiet:
        c = result.counts
        total = sum(result.timings.values())
        edge = f", {c['edge_beams']} edge-beam segments" if "edge_beams" in c else ""
        print(f"wrote {result.out_dir}: {c['beams']} beams, {c['nodes']} nodes, {c['panels']} panels"
              f"{edge} ({c['solids']} solids, {c['types']} distinct parts) in {total:.1f} s")
        origin = result.extra.get("site_origin")
        if origin and any(origin):
            print(f"coordinates are relative to the site origin ({', '.join(f'{v:.10g}' for v in origin)}) "
                  f"{mesh.units}, recorded in offset-check.json")
    return 0
