"""Room for the connectors on a gridshell cut at its wires: only the beams that run between two
connectors inside the walls must be long enough for the clearance at both ends; the beams past
a wire are dropped and those it cuts end at its wall (fabrication.cut). Lengths are measured
here from the mesh and the clipping, not taken from the export."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from fabrication.export import ExportOptions, export_gridshell
from fabrication.geometry import beam_prisms, connector_sizes
from scmc import MeshSpec, generate, read_boundary, solve_film
from scmc.clipping import clip_at_wires, wires_from_meta
from scmc.errors import SCMCError


@pytest.fixture(scope="module")
def window():
    """The drawn window's S-CMC at 0.2 m cells, past its wire, and which edges run between two
    nodes inside the wire."""
    film = solve_film(read_boundary("examples/boundaries/window.json"), volume=1.0, edge_length=0.04)
    mesh = generate(MeshSpec(film, edge_length=0.2)).mesh
    clip = clip_at_wires(mesh.vertices, mesh.faces, mesh.edges, wires_from_meta(mesh.meta))
    return mesh, clip.node_inside[mesh.edges].all(axis=1)


def edge_named(exc: pytest.ExceptionInfo) -> int:
    return int(str(exc.value).split("edge ")[1].split(" ")[0])


def test_the_refusal_names_a_beam_between_two_connectors(window):
    """With a clearance no edge has room for, the whole net is refused at an edge past the wire
    and the cut gridshell at an edge inside it; the mask changes which edges count, no more."""
    mesh, connected = window
    sizes = connector_sizes(mesh, 0.2, 0.1, side=-1)
    with pytest.raises(SCMCError, match="too short for connectors") as every:
        beam_prisms(mesh, sizes)
    with pytest.raises(SCMCError, match="too short for connectors") as inside:
        beam_prisms(mesh, sizes, connected)
    assert not connected[edge_named(every)] and connected[edge_named(inside)]
    assert np.array_equal(beam_prisms(mesh, connector_sizes(mesh, 0.02, 0.01, side=-1), connected).base,
                          beam_prisms(mesh, connector_sizes(mesh, 0.02, 0.01, side=-1)).base)


def test_an_edge_past_the_wire_does_not_refuse_the_export(window, tmp_path):
    """Sizes whose clearance the shortest edge of the whole net lacks but every edge inside the
    wire has: the export goes through, and its schedule lists a beam for every edge between
    two nodes inside the wire and none for an edge the clipping drops whole."""
    mesh, connected = window
    clip = clip_at_wires(mesh.vertices, mesh.faces, mesh.edges, wires_from_meta(mesh.meta))
    has_part = np.isfinite(clip.edge_parts).all(axis=(1, 2))
    L = np.linalg.norm(mesh.vertices[mesh.edges[:, 1]] - mesh.vertices[mesh.edges[:, 0]], axis=1)
    assert L.min() < L[connected].min()          # the shortest edges lie past the wire
    def room(width: float, mask) -> bool:
        try:
            beam_prisms(mesh, connector_sizes(mesh, 2 * width, width, side=-1), mask)
        except SCMCError:
            return False
        return True

    widths = [w for w in np.arange(0.005, 0.05, 0.0025) if room(w, connected) and not room(w, None)]
    assert widths                                # sizes the whole net refuses, the cut one takes
    for width in (widths[0], widths[-1]):
        out = tmp_path / f"fab{width:.4f}"
        export_gridshell(mesh, out, ExportOptions(beam_height=2 * width, beam_width=width,
                                                  formats="dxf"))
        with open(out / "schedule.csv", encoding="utf-8") as fh:
            built = {int(r["id"][1:].split("-")[0]) for r in csv.DictReader(fh) if r["kind"] == "beam"}
        assert set(np.flatnonzero(connected)) <= built <= set(np.flatnonzero(has_part))
