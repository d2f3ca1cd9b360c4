"""``scmc-fab check``: verify every invariant of an scmc-mesh file (and what extensions add).

An extension adds its own checks of the same file through entry points of group
:data:`~scmc.cli.plugins.CHECK_GROUP`: a module with ``add_arguments(parser)`` (its options,
listed after ``--tol``) and ``run(mesh, args) -> CheckOutcome | None`` (``None``: not asked for),
called after the mesh has been read and before (``prepare``) and after the core's table.
"""

from __future__ import annotations

import argparse
import sys

from .args import positive_float
from .plugins import CHECK_GROUP, extensions

ORDER = 20   # its place in --help


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``check`` sub-command."""
    chk = subparsers.add_parser("check", help="verify every invariant of an scmc-mesh file",
                                description="Recompute from the file alone every invariant of the "
                                            "scmc-mesh format and the discrete mean curvature; print a "
                                            "table; exit 1 if a property fails.")
    chk.add_argument("mesh", metavar="MESH.json")
    chk.add_argument("--tol", type=positive_float, default=1e-9,
                     help="relative tolerance (default 1e-9)")
    chk.add_argument("--wire-tol", type=positive_float, default=None, metavar="LENGTH",
                     help="a mesh with its wires (meta.wires): the largest vertical distance "
                          "of a wire to the gridshell, in the mesh's units (default 0.2%% of "
                          "the outline's larger plan side)")
    for extension in extensions(CHECK_GROUP):
        extension.add_arguments(chk)
    chk.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the invariant table (and each extension's table); 1 when a property fails."""
    from scmc.checks import check_mesh
    from scmc.codec import read_scmc_mesh

    mesh = read_scmc_mesh(args.mesh)
    checks = extensions(CHECK_GROUP)
    for extension in checks:
        extension.prepare(mesh, args)      # refuse what it cannot check before any table
    report = check_mesh(mesh, tol=args.tol, wires=True, wire_tol=args.wire_tol)
    print(report.table())
    why = None if report.ok else report.summary()
    for extension in checks:
        outcome = extension.run(mesh, args)
        if outcome is None:
            continue
        print(outcome.table())
        if why is None and not outcome.ok:
            why = outcome.summary()
    if why is not None:
        print(f"scmc-fab: check failed: {why}", file=sys.stderr)
        return 1
    return 0
