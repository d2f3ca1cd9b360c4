"""``scmc-fab``: the whole command line, a thin layer above :mod:`scmc` and :mod:`fabrication`.

One module per sub-command, each with ``register(subparsers)`` that adds its parser and sets
``func`` to its ``run(args) -> int``. Every user error is an :class:`~scmc.errors.SCMCError`,
printed as one line ``scmc-fab: error: …`` with its exit code (2 for bad input, 1 for a failed
check). Heavy imports (OCCT, matplotlib, shapely) happen inside ``run`` so ``--help`` is fast.
"""

from __future__ import annotations

import argparse
import sys
from typing import Sequence

from scmc import __version__
from scmc.errors import SCMCError

from . import check, export, generate, nest
from .args import Parser

# Sub-commands in the order ``--help`` lists them.
COMMANDS = (generate, check, export, nest)


def build_parser() -> argparse.ArgumentParser:
    """The ``scmc-fab`` parser with every sub-command."""
    parser = Parser(prog="scmc-fab",
                    description="Discrete CMC (S-CMC) gridshells: from a CMC surface to an exact "
                                "circle-packing mesh and its fabrication files.")
    parser.add_argument("--version", action="version", version=f"scmc-fab {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for command in COMMANDS:
        command.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` (default: the process arguments), run the command, return its exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except SCMCError as exc:
        print(f"scmc-fab: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("scmc-fab: interrupted", file=sys.stderr)
        return 130
