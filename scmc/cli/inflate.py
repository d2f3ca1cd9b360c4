"""``scmc-fab inflate``: a CMC soap film with volume on a designer's boundary."""

from __future__ import annotations

import argparse

from .args import number, positive_float, positive_int


ORDER = 50   # its place in --help


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``inflate`` sub-command."""
    p = subparsers.add_parser(
        "inflate", help="inflate a CMC soap film on boundary curves (volume, H or apex height)",
        description="Span the closed boundary curves (fixed wires, and free edges sliding on "
                    "planes) with a triangulated film and inflate it to a discrete constant mean "
                    "curvature surface: a critical point of area at fixed enclosed volume, "
                    "converged by Newton to a relative residual of 1e-10. Writes the film "
                    "(binary PLY, or OBJ by extension) with per-vertex normals, FILM.json with "
                    "every figure and FILM.png (mean curvature and |k1 - k2|).")
    p.add_argument("boundary", metavar="BOUNDARY",
                   help="scmc-boundary JSON file, or a DXF whose closed curves (LWPOLYLINE and "
                        "POLYLINE with their arcs, CIRCLE, ELLIPSE, SPLINE, also in blocks) are "
                        "the wires")
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--volume", type=number, metavar="V",
                      help="enclosed volume between the film and the surface its boundary spans "
                           "(the boundary's plane when planar); positive bulges to +z")
    mode.add_argument("--mean-curvature", type=number, metavar="H", dest="mean_curvature",
                      help="mean curvature H (pressure 2H at unit surface tension)")
    mode.add_argument("--height", type=positive_float, metavar="Z",
                      help="apex height above a planar boundary's plane (the volume is solved for)")
    p.add_argument("--edge-length", type=positive_float, default=None, metavar="L",
                   help="target edge length (default: the boundary's bounding-box diagonal / 40, "
                        "at most a quarter of it); a DXF's arcs are flattened to it")
    p.add_argument("--max-triangles", type=positive_int, default=None, metavar="N",
                   dest="max_triangles",
                   help="refuse, before meshing, an edge length whose film would have more than "
                        "about N triangles (estimated from the area; default 200,000)")
    p.add_argument("-o", "--output", required=True, metavar="FILM.ply",
                   help="output mesh (.ply or .obj); FILM.json and FILM.png are written beside it")
    p.add_argument("--no-preview", action="store_true", help="do not write the PNG picture")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from scmc.film import INFLATE_STAGES, inflate_file
    from scmc.film.limits import DEFAULT_MAX_TRIANGLES
    from scmc.progress import Progress

    result = inflate_file(args.boundary, args.output, volume=args.volume,
                          mean_curvature=args.mean_curvature, height=args.height,
                          edge_length=args.edge_length, preview=not args.no_preview,
                          progress=Progress(INFLATE_STAGES, enabled=not args.quiet),
                          max_triangles=args.max_triangles or DEFAULT_MAX_TRIANGLES)
    if not args.quiet:
        print(f"film: H = {result.mean_curvature:.10g}, V = {result.volume:.10g}, "
              f"A = {result.area:.10g}, {len(result.faces)} triangles, min angle "
              f"{result.min_angle_deg:.1f} deg, residual {result.residual:.2e} after "
              f"{result.newton_iterations} Newton iterations")
    return 0
