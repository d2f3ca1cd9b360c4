"""``scmc-fab generate``: solve an S-CMC mesh for an analytic CMC surface (unduloid, n-noids)
or a triangulated one (``mesh``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from .args import Parser, number, positive_float, positive_int


ORDER = 10   # its place in --help


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``generate`` and its surfaces (``unduloid``, ``trinoid``, ``noid``, ``mesh``)."""
    gen = subparsers.add_parser("generate", help="solve an S-CMC mesh for a CMC surface",
                         description="Solve the orthogonal double circle packing of a CMC's "
                                     "Gauss map and write the S-CMC mesh (scmc-mesh JSON + PNG).")
    kinds = gen.add_subparsers(dest="surface", metavar="SURFACE", parser_class=Parser)
    kinds.required = True
    und = kinds.add_parser("unduloid", help="patch of a Delaunay unduloid (bulge, neck or between)",
                           description="Patch of M x N cells of step E (conformal curvature-line "
                                       "coordinates) on the Delaunay unduloid of mean curvature 1, "
                                       "axis z, centred on a bulge (or --centre); scaled by S. A "
                                       "patch may cross the parabolic lines into the saddle-shaped "
                                       "neck: the mesh then folds there (per-vertex curvature signs).")
    und.add_argument("--neck", type=float, required=True, metavar="A",
                     help="neck radius a of the unduloid at H = 1, in (0, 0.5)")
    und.add_argument("--cells", type=positive_int, nargs=2, required=True, metavar=("M", "N"),
                     help="cells along the axis (M) and around it (N)")
    und.add_argument("--step", type=positive_float, required=True, metavar="E",
                     help="cell size ε in conformal coordinates (radians around the axis)")
    und.add_argument("--scale", type=positive_float, default=1.0, metavar="S",
                     help="scale factor s to real units: mean curvature becomes 1/s (default 1)")
    und.add_argument("--units", choices=("m", "mm"), default="m", help="length unit (default m)")
    und.add_argument("--t", type=float, default=None, metavar="T", dest="t",
                     help="ODCP constant t >= 1 (default sqrt(1 + q step^2), q = a - a^2, which "
                          "matches the smooth unduloid)")
    und.add_argument("--centre", type=_centre, default="bulge", metavar="WHERE",
                     help="centre of the patch: 'bulge' (u = 0, default), 'neck' (the neck next "
                          "to it) or a number u (conformal coordinate along the axis)")
    und.add_argument("--sheet", choices=("plus", "minus"), default="plus",
                     help="which S-CMC mesh to write: the one following the surface (plus, "
                          "default: M+ on a bulge) or the other sheet of the same Gauss map "
                          "(minus: M-, every curvature sign reversed)")
    output_options(und)
    und.set_defaults(func=run_unduloid)
    tri = kinds.add_parser("trinoid", help="S-CMC trinoid with three planar ends (the paper's Fig. 1)",
                           description="S-CMC trinoid: a fundamental piece between two symmetry "
                                       "planes with one planar end is solved and reflected into the "
                                       "whole surface (two valence-6 umbilics on the 3-fold axis).")
    _noid_options(tri)
    tri.set_defaults(func=run_noid, ends=3)
    noid = kinds.add_parser("noid", help="S-CMC n-noid with n planar ends (valence-2n umbilics)",
                            description="Like 'trinoid' for any number of ends n >= 2 (n = 4: "
                                        "valence-8 umbilics).")
    noid.add_argument("--ends", type=positive_int, default=4, metavar="N",
                      help="number of ends n >= 2 (default 4)")
    _noid_options(noid)
    noid.set_defaults(func=run_noid)
    _add_mesh(kinds)


def _add_mesh(kinds: argparse._SubParsersAction) -> None:
    from scmc.net import DEFAULT_MAX_H_SPREAD, MAX_NET_CELLS

    mesh = kinds.add_parser(
        "mesh", help="any triangulated CMC (PLY, OBJ, STL, OFF): its curvature-line net",
        description="The isothermic curvature-line net of a triangulated CMC (a soap film from "
                    "inflate, Kangaroo2, Surface Evolver or a modeller), with its singular nodes "
                    "on the umbilics, then the S-CMC mesh M+ of that net, placed on the input. "
                    "A film that is anticlastic somewhere (along straight wires, in corners) is "
                    "netted whole: the Hopf differential is fitted as one holomorphic polynomial "
                    "(no symmetry assumed), its zeros are the umbilics, and the S-CMC folds "
                    "where the curvature changes sign.")
    mesh.add_argument("surface", metavar="SURFACE", help="the triangle mesh: .ply, .obj, .stl or .off")
    size = mesh.add_mutually_exclusive_group(required=True)
    size.add_argument("--cells", type=positive_int, metavar="N",
                      help="about N cells in the net")
    size.add_argument("--edge-length", type=positive_float, metavar="L",
                      help="mean edge length L of the net, in the surface's units")
    size.add_argument("--step", type=positive_float, metavar="E",
                      help="grid step ε in the isothermic coordinates normalised by the Hopf "
                           "constant (t = sqrt(1 + ε²))")
    mesh.add_argument("--t", type=float, default=None, metavar="T", dest="t",
                      help="ODCP constant t >= 1 (default sqrt(1 + step^2), which matches the input)")
    mesh.add_argument("--max-h-spread", type=positive_float, default=DEFAULT_MAX_H_SPREAD,
                      metavar="X", help="refuse a surface whose mean curvature, averaged over discs "
                           "of a quarter of the radius of curvature (from the discrete area and "
                           "volume gradients: exact on a discrete CMC such as an inflate film), "
                           "varies by more than X times its median on 90 %% of the area "
                           f"(default {DEFAULT_MAX_H_SPREAD:g})")
    mesh.add_argument("--units", choices=("m", "mm"), default=None,
                      help="length unit of the surface (default: from the file, else m)")
    mesh.add_argument("--hopf-fit", action="store_true",
                      help="fit the Hopf differential as a holomorphic polynomial with the "
                           "boundary's n-fold rotational symmetry (a window film): the umbilic "
                           "at the centre gets its exact order, and the net covers the "
                           "synclastic core (cells beyond it are cut away and reported)")
    mesh.add_argument("--max-cells", type=positive_int, default=MAX_NET_CELLS, metavar="N",
                      help=f"refuse, before tracing it, a net of more than N cells (default {MAX_NET_CELLS})")
    mesh.add_argument("--synclastic-core", action="store_true",
                      help="a film that is anticlastic somewhere: keep only its synclastic cells "
                           "(no folds) instead of the whole film")
    mesh.add_argument("--no-boundary-fit", action="store_true",
                      help="a whole film: keep the boundary edges as long as the film's chords "
                           "instead of fitting them so that the S-CMC lies on the film")
    mesh.add_argument("--inside-wires", action="store_true",
                      help="a whole film: keep only the cells inside the fixed wires (the net "
                           "stops short of them) instead of solving one row past them, fitting "
                           "the wires onto the S-CMC and recording them for clipping")
    mesh.add_argument("--wire-tol", type=positive_float, default=None, metavar="FRACTION",
                      help="the largest distance of a fixed wire to the fitted S-CMC, as a "
                           "fraction of the span (default 0.002, or 8 %% of a cell on a "
                           "coarse net if that is larger)")
    mesh.add_argument("--allow-unfitted", action="store_true",
                      help="write the S-CMC even when a wire stays farther than --wire-tol")
    output_options(mesh)
    mesh.set_defaults(func=run_mesh)


def output_options(p: argparse.ArgumentParser) -> None:
    """-o MESH.json, --no-preview, -q: the output options of every generator."""
    p.add_argument("-o", "--output", required=True, metavar="MESH.json",
                   help="output scmc-mesh file; a PNG preview is written next to it")
    p.add_argument("--no-preview", action="store_true", help="do not write the PNG preview")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")


def _noid_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--cells", type=positive_int, nargs=2, default=[8, 16], metavar=("M", "K"),
                   help="cells of the fundamental piece: M from the umbilic to the end, K around "
                        "the end from the top to the bottom umbilic (default 8 16)")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--end-angle", type=float, default=None, metavar="DEG",
                      help="angular radius of each end in the Gauss image, i.e. the angle between "
                           "the end plane and the surface normals along the end (default 30); "
                           "t is then solved for")
    size.add_argument("--t", type=float, default=None, metavar="T", dest="t",
                      help="ODCP constant t > 1 instead of the end angle, which is then solved for")
    p.add_argument("--scale", type=positive_float, default=1.0, metavar="S",
                   help="scale factor s to real units: mean curvature becomes 1/s (default 1)")
    p.add_argument("--units", choices=("m", "mm"), default="m", help="length unit (default m)")
    p.add_argument("--half", action="store_true",
                   help="keep the part above the equator: a dome on the plane z = 0 with one "
                        "umbilic node at its top (K must be even)")
    p.add_argument("--folds", action="store_true",
                   help="follow the family through the curvature sign change (t solved): end "
                        "angles beyond the synclastic range give legs with anticlastic necks, larger ones "
                        "an anticlastic waist between the legs (end angle up to 120)")
    output_options(p)


def _centre(text: str) -> str | float:
    """'bulge', 'neck' or a number u."""
    return text if text in ("bulge", "neck") else number(text)


def _write(spec, options, args: argparse.Namespace) -> None:
    from scmc.routes import generate_file, stage_count
    from scmc.progress import Progress

    preview = not args.no_preview
    generate_file(spec, args.output, options, preview,
                  Progress(stage_count(spec, preview), enabled=not args.quiet))


def run_noid(args: argparse.Namespace) -> int:
    """Solve and write an n-noid (trinoid for 3 ends)."""
    from scmc.routes import NoidSpec, Options

    spec = NoidSpec(ends=args.ends, cells=tuple(args.cells), end_angle=args.end_angle,
                    half=args.half, folds=args.folds)
    _write(spec, Options(scale=args.scale, units=args.units, t=args.t), args)
    return 0


def run_unduloid(args: argparse.Namespace) -> int:
    """Solve and write an unduloid patch."""
    from scmc.routes import Options, UnduloidSpec

    spec = UnduloidSpec(neck=args.neck, cells=tuple(args.cells), step=args.step, centre=args.centre)
    _write(spec, Options(scale=args.scale, units=args.units, sheet=args.sheet, t=args.t), args)
    return 0


def run_mesh(args: argparse.Namespace) -> int:
    """Net and S-CMC mesh of a triangulated CMC."""
    from scmc.routes import MeshSpec, Options
    from scmc.staging import refuse_inputs

    outputs = [args.output] + ([] if args.no_preview else [str(Path(args.output).with_suffix(".png"))])
    refuse_inputs(outputs, [args.surface], "the surface")   # before the work it would undo
    spec = MeshSpec(args.surface, cells=args.cells, edge_length=args.edge_length, step=args.step,
                    max_h_spread=args.max_h_spread, units=args.units, hopf_fit=args.hopf_fit,
                    core_only=args.synclastic_core, max_cells=args.max_cells,
                    fit_boundary=not args.no_boundary_fit, reach_wires=not args.inside_wires,
                    wire_tol=args.wire_tol, allow_unfitted=args.allow_unfitted)
    _write(spec, Options(t=args.t), args)
    return 0
