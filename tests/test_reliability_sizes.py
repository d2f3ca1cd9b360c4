"""Library entry points refuse sizes and faces the arithmetic cannot carry, in-process.

The command line refuses a beam height of 1e300 before any work; the library functions behind
it (offset check, gridshell build, panel outlines) must refuse it too, as one clear
:class:`InputRangeError` and without a single numpy warning reaching the caller.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest

from fabrication.export import ExportOptions
from fabrication.gridshell import build_gridshell
from fabrication.offsets import check_offsets
from fabrication.panels import panel_outlines
from reliability_support import small_mesh_dict
from scmc.codec import mesh_from_json_dict
from scmc.errors import InputRangeError, SCMCError


@pytest.fixture(scope="module")
def mesh():
    return mesh_from_json_dict(small_mesh_dict())


@pytest.fixture(autouse=True)
def warnings_are_errors():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


def test_input_range_error_is_a_value_error_the_cli_maps():
    assert issubclass(InputRangeError, ValueError) and issubclass(InputRangeError, SCMCError)
    assert InputRangeError.exit_code == 2


@pytest.mark.parametrize("h, words", [(1e300, "larger than the whole mesh"),
                                      (1e200, "larger than the whole mesh"),
                                      (1e-300, "too small for this mesh"),
                                      (np.inf, "positive finite"), (-0.1, "positive finite")])
def test_offset_check_refuses_absurd_heights(mesh, h, words):
    with pytest.raises(InputRangeError, match=words) as info:
        check_offsets(mesh, h)
    assert "beam height" in str(info.value) and "\n" not in str(info.value)


def test_offset_check_bounds_are_the_mesh_extent(mesh):
    """The largest height accepted is the mesh's diagonal extent, recomputed here."""
    span = float(np.linalg.norm(mesh.vertices.max(0) - mesh.vertices.min(0)))
    assert check_offsets(mesh, 0.12).ok
    check_offsets(mesh, 0.999 * span)   # accepted (the offsets are then far off, but finite)
    with pytest.raises(InputRangeError):
        check_offsets(mesh, 1.001 * span)


@pytest.mark.parametrize("name", ["beam_height", "beam_width", "joint", "glass_thickness", "glass_gap"])
def test_gridshell_build_refuses_absurd_sizes(mesh, name):
    sizes = replace(ExportOptions().resolved(mesh.units), **{name: 1e300})
    with pytest.raises(InputRangeError, match=name.replace("_", " ")):
        build_gridshell(mesh, sizes)


@pytest.mark.parametrize("joint", [1e300, 1e-300])
def test_panel_outlines_refuse_absurd_joints(mesh, joint):
    with pytest.raises(InputRangeError, match="joint width"):
        panel_outlines(mesh, joint=joint)
    assert len(panel_outlines(mesh, joint=0.02)) == len(mesh.faces)


@pytest.mark.parametrize("corner", [2.0 ** 63, 1e18])
def test_panels_refuse_a_face_with_a_far_corner(corner):
    """One coordinate of 2^63 among coordinates of about 10 m (a mutant that ``nest`` once
    answered with 'invalid value encountered in divide' and a NaN incircle)."""
    data = small_mesh_dict()
    data["vertices"][0][0] = corner
    with pytest.raises(SCMCError, match="face 0 is degenerate"):
        panel_outlines(mesh_from_json_dict(data))


def test_panels_refuse_a_flat_face():
    """A face whose four corners lie on one line has edges but no plane."""
    data = small_mesh_dict()
    a, b, c, d = data["faces"][0]
    pa, pb = np.array(data["vertices"][a]), np.array(data["vertices"][b])
    data["vertices"][c] = (pb + (pb - pa)).tolist()
    data["vertices"][d] = (pa - (pb - pa)).tolist()
    with pytest.raises(SCMCError, match="face 0 is degenerate"):
        panel_outlines(mesh_from_json_dict(data))
