"""``scmc-fab check``: verify every invariant of an scmc-mesh file (and the beam offset)."""

from __future__ import annotations

import argparse
import sys

from .args import positive_float


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``check`` sub-command."""
    chk = subparsers.add_parser("check", help="verify every invariant of an scmc-mesh file",
                                description="Recompute from the file alone every invariant of the "
                                            "scmc-mesh format and the discrete mean curvature; print a "
                                            "table; exit 1 if a property fails.")
    chk.add_argument("mesh", metavar="MESH.json")
    chk.add_argument("--tol", type=positive_float, default=1e-9,
                     help="relative tolerance (default 1e-9)")
    chk.add_argument("--beam-height", type=positive_float, default=None, metavar="H",
                     help="also run the orthotropic edge-offset check for beams of height H")
    chk.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the invariant table (and the offset table); 1 when a property fails."""
    from scmc.checks import check_mesh
    from scmc.codec import read_scmc_mesh

    mesh = read_scmc_mesh(args.mesh)
    if args.beam_height is not None:
        from fabrication.export import check_size_scale

        check_size_scale(mesh, {"beam_height": args.beam_height})   # the rule of export
    report = check_mesh(mesh, tol=args.tol)
    print(report.table())
    ok = report.ok
    if args.beam_height is not None:
        from fabrication.offsets import check_offsets

        oreport = check_offsets(mesh, args.beam_height, tol=args.tol)
        print(oreport.table())
        ok = ok and oreport.ok
    if not ok:
        why = report.summary() if not report.ok else oreport.summary()
        print(f"scmc-fab: check failed: {why}", file=sys.stderr)
        return 1
    return 0
