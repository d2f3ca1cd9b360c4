"""build123d and cadquery must run on one and the same OCP (cadquery-ocp 7.9.3.1.x)."""

from __future__ import annotations

import math
import subprocess
import sys
import tomllib
from importlib.metadata import files, version
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.specifiers import SpecifierSet


def test_both_import_one_ocp():
    import build123d
    import cadquery
    import OCP

    from OCP.TopoDS import TopoDS_Solid

    # the very same class object: one OCP extension module serves both libraries
    assert type(build123d.Solid.make_box(1, 1, 1).wrapped) is TopoDS_Solid
    assert type(cadquery.Solid.makeBox(1, 1, 1).wrapped) is TopoDS_Solid
    assert ocp_file_loaded_by("build123d") == ocp_file_loaded_by("cadquery") == OCP.__file__
    owned = {str(f.locate()) for f in files("cadquery-ocp") if f.name == "__init__.py"}
    assert OCP.__file__ in owned  # the OCP the libraries load is cadquery-ocp's
    assert version("cadquery-ocp") in pinned_range("cadquery-ocp")


def ocp_file_loaded_by(library: str) -> str:
    """``OCP.__file__`` as loaded by ``library`` alone, in a fresh interpreter."""
    code = f"import sys, {library}; print(sys.modules['OCP'].__file__)"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                          check=False)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip()


def pinned_range(dist: str) -> SpecifierSet:
    """The version specifier of ``dist`` in the project's dependencies."""
    data = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    reqs = [Requirement(r) for r in data["project"]["dependencies"]]
    (spec,) = [r.specifier for r in reqs if r.name == dist]
    return spec


def test_exchange_shapes_both_ways():
    import build123d as bd
    import cadquery as cq

    part = (bd.Box(2, 3, 4) - bd.Cylinder(0.5, 4)).solid()
    as_cq = cq.Shape.cast(part.wrapped)
    assert isinstance(as_cq, cq.Solid) and as_cq.isValid()
    assert math.isclose(as_cq.Volume(), part.volume, rel_tol=1e-12)

    wp = cq.Workplane("XY").box(1, 2, 3).faces(">Z").hole(0.4)
    back = bd.Solid(wp.val().wrapped)
    assert back.is_valid
    assert math.isclose(back.volume, wp.val().Volume(), rel_tol=1e-12)
    assert math.isclose(back.volume, 6 - math.pi * 0.2 ** 2 * 3, rel_tol=1e-6)


def test_prism_solid_usable_by_both():
    """fabrication.brep builds the topology with raw OCP and hands out a build123d.Solid whose
    TopoDS_Solid is a first-class shape in cadquery too."""
    import build123d as bd
    import numpy as np
    import cadquery as cq

    from fabrication.brep import bounds, prism_solid

    base = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    solid = prism_solid(base, np.array([0, 0, 2.0]))
    assert isinstance(solid, bd.Solid) and solid.is_valid
    assert math.isclose(solid.volume, 2.0, rel_tol=1e-12)
    assert np.array_equal(np.concatenate(bounds(solid)), [0, 0, 0, 1, 1, 2])
    assert math.isclose(cq.Shape.cast(solid.wrapped).Volume(), 2.0, rel_tol=1e-12)
