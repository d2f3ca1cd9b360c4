"""``scmc-fab``: the command line, a thin layer above the library.

One module per sub-command, each with ``register(subparsers)`` that adds its parser and sets
``func`` to its ``run(args) -> int``, and ``ORDER``, its place in ``--help``. The core's own
commands (``generate``, ``check``, ``inflate``) live here; an installed extension adds its
commands through the package entry points of group :data:`COMMAND_GROUP` (each names such a
module) and its checks of ``scmc-fab check`` through :data:`CHECK_GROUP` (see
:mod:`scmc.cli.check`): the core never names its extensions. Every user error is an :class:`~scmc.errors.SCMCError`,
printed as one line ``scmc-fab: error: …`` with its exit code (2 for bad input, 1 for a failed
check). Heavy imports (OCCT, matplotlib, shapely) happen inside ``run`` so ``--help`` is fast.
"""

from __future__ import annotations

import _signal   # the C module Python's start-up has loaded: nothing to import, nothing to wait for
import sys

# First of all, in the command's own process (the ``scmc-fab`` script, or ``python -m``, whose
# package import runs with argv[0] == "-m"): SIGINT and SIGTERM are recorded from here on and
# answered by main() with one line; a signal inside the imports below would otherwise be a
# KeyboardInterrupt traceback. A program merely importing this module keeps its handlers.
_COMMAND = bool(sys.argv) and (sys.argv[0] == "-m" or sys.argv[0].rsplit("/", 1)[-1] == "scmc-fab")
_EARLY: list[int] = []
if _COMMAND:
    for _sig in (_signal.SIGINT, _signal.SIGTERM):
        _signal.signal(_sig, lambda signum, frame: _EARLY.append(signum))

from scmc.interrupts import hold_from_start  # noqa: E402

if _COMMAND:
    hold_from_start(_EARLY)   # the held state takes over what arrived in the lines above

import argparse  # noqa: E402
import logging  # noqa: E402
from typing import Sequence  # noqa: E402

from scmc import __version__  # noqa: E402
from scmc.errors import SCMCError  # noqa: E402
from scmc.interrupts import (Interrupted, handle_termination, last_signal, release_start,  # noqa: E402
                             restore_handlers)

from . import check, generate, inflate  # noqa: E402
from .args import Parser  # noqa: E402
from .plugins import COMMAND_GROUP, CHECK_GROUP, extensions  # noqa: E402,F401

CORE_COMMANDS = (generate, check, inflate)


def commands() -> list:
    """Every sub-command module, the core's and the installed extensions', in ``--help`` order."""
    return sorted((*CORE_COMMANDS, *extensions(COMMAND_GROUP)), key=lambda module: module.ORDER)


def build_parser() -> argparse.ArgumentParser:
    """The ``scmc-fab`` parser with every sub-command."""
    parser = Parser(prog="scmc-fab",
                    description="Discrete CMC (S-CMC) gridshells: from a CMC surface to an exact "
                                "circle-packing mesh and its fabrication files.")
    parser.add_argument("--version", action="version", version=f"scmc-fab {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for command in commands():
        command.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` (default: the process arguments), run the command, return its exit code.

    SIGINT and SIGTERM end the command with one line ``scmc-fab: interrupted`` and exit code
    130 or 143, after every clean-up ran."""
    previous = handle_termination()
    quiet_libraries()
    try:
        release_start()   # a signal held since the start is answered here
        parser = build_parser()
        args = parser.parse_args(argv)
        return int(args.func(args) or 0)
    except SCMCError as exc:
        end_progress_line()
        print(f"scmc-fab: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt as exc:
        end_progress_line()
        print("scmc-fab: interrupted", file=sys.stderr)
        return exc.exit_code if isinstance(exc, Interrupted) else 130
    except ImportError:
        if last_signal() is None:
            raise
        end_progress_line()
        print("scmc-fab: interrupted", file=sys.stderr)   # cut inside a C extension's import
        return 128 + last_signal()
    finally:
        restore_handlers(previous)   # main() called in-process leaves the caller's handlers


def unreadable_homes() -> None:
    """ezdxf looks for its configuration and its font cache under ``$XDG_CONFIG_HOME`` and
    ``$XDG_CACHE_HOME`` (default ``~/.config``, ``~/.cache``) when it is imported, and for
    fonts under ``~/.fonts`` and ``~/.local/share``; a HOME the user may not search (a command
    run as another user) makes that a PermissionError traceback, or lines on stdout. Such a
    location (HOME itself, or either folder) is replaced by the null device, where nothing is
    found and nothing written: the libraries run on their defaults."""
    import os

    def searchable(folder: str) -> bool:
        try:
            os.stat(os.path.join(folder, "ezdxf"))
        except PermissionError:
            return False
        except (OSError, ValueError):   # absent (the ordinary case) or not a path at all
            pass
        return True

    if not searchable(os.path.expanduser("~")):
        os.environ["HOME"] = os.devnull
    for var, default in (("XDG_CONFIG_HOME", ".config"), ("XDG_CACHE_HOME", ".cache")):
        base = os.environ.get(var) or os.path.join(os.path.expanduser("~"), default)
        if not searchable(base):
            os.environ[var] = os.devnull


def end_progress_line() -> None:
    """The error line starts a line of its own, even after a stage line a signal left open."""
    progress = sys.modules.get("scmc.progress")   # no stage line without it: nothing to import
    if progress is not None:
        progress.end_open_line()


def quiet_libraries() -> None:
    """Libraries' own log lines (ezdxf complains on stderr when it cannot create its font
    cache under HOME) never reach the terminal: the command's own line is the only one; and
    a HOME the command may not read does not stop them (:func:`unreadable_homes`)."""
    unreadable_homes()
    for name in ("ezdxf", "matplotlib", "trimesh"):
        logger = logging.getLogger(name)
        logger.addHandler(logging.NullHandler())
        logger.propagate = False
