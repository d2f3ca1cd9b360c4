"""``scmc-fab check --beam-height H``: the orthotropic edge-offset check on every node, added
to the core's ``check`` (:mod:`scmc.cli.check`) through the entry point group
``scmc_fab.checks``."""

from __future__ import annotations

import argparse

from scmc.cli.args import positive_float


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--beam-height", type=positive_float, default=None, metavar="H",
                        help="also run the orthotropic edge-offset check for beams of height H")


def prepare(mesh, args: argparse.Namespace) -> None:
    """Refuse, as ``export`` does, a beam height the mesh cannot carry."""
    if args.beam_height is not None:
        from fabrication.export import check_size_scale

        check_size_scale(mesh, {"beam_height": args.beam_height})


def run(mesh, args: argparse.Namespace):
    """The offset report (its ``table()``, ``ok`` and ``summary()``), or None when not asked."""
    if args.beam_height is None:
        return None
    from fabrication.offsets import check_offsets

    return check_offsets(mesh, args.beam_height, tol=args.tol)
