"""Extensions of the command line, found through package entry points (importlib.metadata).

An entry point of a group names a module; the modules are loaded in the order of their entry
point names, so the result does not depend on the order in which packages were installed.
"""

from __future__ import annotations

from importlib.metadata import entry_points
from types import ModuleType

COMMAND_GROUP = "scmc_fab.commands"   # modules with ORDER, register(subparsers) and run(args)
CHECK_GROUP = "scmc_fab.checks"       # modules with add_arguments(parser) and run(mesh, args)


def extensions(group: str) -> list[ModuleType]:
    """The modules registered under ``group`` by every installed distribution."""
    found = sorted(entry_points(group=group), key=lambda ep: ep.name)
    return [ep.load() for ep in found]
