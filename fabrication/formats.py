"""The output formats of ``scmc-fab export --formats`` and the Python packages each one needs.

Every format is written by its own module of :mod:`fabrication.writers` over the gridshell
model: ``step`` (``step_direct``, with the B-rep check of every solid, :mod:`fabrication.brep`),
``dxf`` (``dxf``, one cut sheet per panel), ``glb`` (``glb``), ``3dm`` (``rhino``), ``ifc``
(``ifc``) and ``report`` (``render`` pictures and ``report``). The schedule, the part types
and the offset check are written whatever the choice.
"""

from __future__ import annotations

import importlib

from scmc.errors import SCMCError
from scmc.interrupts import deferred_signals

# format -> (Python packages it needs, files it writes)
FORMATS: dict[str, tuple[tuple[str, ...], str]] = {
    "step": (("OCP",), "gridshell.step"),
    "dxf": (("ezdxf",), "panels/P<face>.dxf"),
    "glb": (("trimesh",), "gridshell.glb"),
    "3dm": (("rhino3dm",), "gridshell.3dm"),
    "ifc": ((), "gridshell.ifc"),
    "report": (("vtk",), "report.html, render.png, node.png"),
}

PIP_NAMES = {"OCP": "cadquery-ocp"}
# the module that stands for a package in the check: the one its writer imports, where the
# package's top level would import far more (``import vtk`` loads every VTK module, several
# times the CPU of the OpenGL renderer the pictures use; docs/benchmarks.md)
PROBES = {"vtk": "vtkmodules.vtkRenderingOpenGL2"}


def missing_package(name: str) -> str | None:
    """The first package format ``name`` needs that cannot be imported, else ``None``.

    The imports run with SIGINT/SIGTERM deferred: an interrupt inside a C extension's
    initialisation (OCCT, VTK) would otherwise surface as ``ImportError`` and be taken for a
    missing package, and the command would go on without that format."""
    with deferred_signals():
        for package in FORMATS[name][0]:
            try:
                importlib.import_module(PROBES.get(package, package))
            except ImportError:
                return package
    return None


def resolve_formats(text: str | None) -> tuple[str, ...]:
    """Formats from a comma-separated list (``None``: every format whose packages are
    installed), in the canonical order; an unknown name or a missing package is an error."""
    if text is None:
        return tuple(name for name in FORMATS if missing_package(name) is None)
    names = [part.strip().lower() for part in text.split(",") if part.strip()]
    if not names:
        raise SCMCError("--formats needs at least one of " + ", ".join(FORMATS))
    for name in names:
        if name not in FORMATS:
            raise SCMCError(f"unknown format {name!r} in --formats (choose from {', '.join(FORMATS)})")
        package = missing_package(name)
        if package is not None:
            raise SCMCError(f"format {name} needs the Python package {package}, which is not "
                            f"installed (pip install {PIP_NAMES.get(package, package)})")
    return tuple(name for name in FORMATS if name in names)
