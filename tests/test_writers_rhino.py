"""Rhino 3dm writer: re-read with rhino3dm, every object, name, layer, user text and solid."""

from __future__ import annotations

import base64

import numpy as np
import pytest

from fabrication.export import ExportOptions
from fabrication.families import gridshell_families, prism_corners
from fabrication.schedule import schedule_rows
from fabrication.writers.rhino import write_3dm

rhino3dm = pytest.importorskip("rhino3dm", reason="rhino3dm (optional 3dm writer) not installed")


@pytest.fixture(scope="module")
def reread(dome, tmp_path_factory):
    mesh, shell = dome
    rows = schedule_rows(mesh, shell, ExportOptions().resolved(mesh.units))
    path = tmp_path_factory.mktemp("rhino") / "gridshell.3dm"
    n = write_3dm(mesh, shell, rows, path, gridshell_families(mesh, shell))
    model = rhino3dm.File3dm.Read(str(path))
    return model, rows, n


def _by_name(model):
    return {o.Attributes.Name: o for o in model.Objects}


def test_every_object_named_on_its_layer(dome, reread):
    mesh, _ = dome
    model, rows, n = reread
    objects = _by_name(model)
    assert len(model.Objects) == n == len(objects)  # names are unique
    assert n == len(rows) + mesh.n_edges + mesh.n_vertices
    paths = [layer.FullPath for layer in model.Layers]
    assert sorted(paths) == sorted(["beams", "beams::family 1", "beams::family 2", "nodes",
                                    "panels", "net", "axes"])
    layer_of = {name: model.Layers[o.Attributes.LayerIndex].FullPath for name, o in objects.items()}
    for e, fam in enumerate(mesh.family):
        assert layer_of[f"B{e}-F{fam}"] == f"beams::family {fam}"
        assert layer_of[f"E{e}"] == "net"
    assert all(layer_of[f"N{v}"] == "nodes" and layer_of[f"A{v}"] == "axes"
               for v in range(mesh.n_vertices))
    assert all(layer_of[f"P{f}"] == "panels" for f in range(mesh.n_faces))
    assert model.Settings.ModelUnitSystem == rhino3dm.UnitSystem.Meters
    colours = {layer.FullPath: tuple(layer.Color) for layer in model.Layers}
    parts = ("beams::family 1", "beams::family 2", "nodes", "panels")
    assert len({colours[p] for p in parts}) == len(parts), colours   # pairwise different


def test_user_text_matches_schedule(reread):
    model, rows, _ = reread
    objects = _by_name(model)
    for row in rows:
        text = dict(objects[row.id].Attributes.GetUserStrings())
        assert text["kind"] == row.kind
        for key, value in row.to_dict().items():
            if key in ("kind", "id"):
                continue
            if isinstance(value, float):
                assert float(text[key]) == pytest.approx(value, rel=1e-9, abs=0)
            else:
                assert text[key] == str(value)
        assert text["type"][0] == row.id[0] and text["type"][1] == "T"
    first = {row.kind: row.id for row in reversed(rows)}
    assert {"length_m", "height_m", "mass_kg"} <= set(dict(objects[first["beam"]].Attributes.GetUserStrings()))
    assert {"valence", "mass_kg"} <= set(dict(objects["N0"].Attributes.GetUserStrings()))
    assert {"area_m2", "mass_kg"} <= set(dict(objects["P0"].Attributes.GetUserStrings()))


def _brep_corners(obj) -> np.ndarray:
    brep = obj.Geometry.ToBrep(False)
    return np.array([[v.Location.X, v.Location.Y, v.Location.Z] for v in brep.Vertices])


def test_solids_are_the_exact_prisms(dome, reread):
    """Every part is a closed solid whose corners are the prism's, to double precision."""
    mesh, shell = dome
    objects = _by_name(reread[0])
    cases = [(f"B{e}-F{mesh.family[e]}", prism_corners(shell.beams.base[e], shell.beams.offset[e]))
             for e in range(0, mesh.n_edges, 7)]
    cases += [(f"N{v}", prism_corners(shell.nodes.base[v], shell.nodes.offset[v]))
              for v in range(0, mesh.n_vertices, 5)]
    cases += [(f"P{f}", prism_corners(shell.glass_base[f], shell.glass_offset[f]))
              for f in range(0, mesh.n_faces, 5)]
    worst = 0.0
    for name, corners in cases:
        obj = objects[name]
        assert obj.Geometry.IsSolid
        got = _brep_corners(obj)
        assert len(got) == len(corners)
        d = np.linalg.norm(got[:, None] - corners[None], axis=-1)
        worst = max(worst, float(d.min(axis=1).max()), float(d.min(axis=0).max()))
    assert worst < 1e-12 * 10


def test_net_and_axes_are_the_mesh_lines(dome, reread):
    mesh, shell = dome
    objects = _by_name(reread[0])
    for e in range(0, mesh.n_edges, 11):
        line = objects[f"E{e}"].Geometry
        a, b = (np.array([p.X, p.Y, p.Z]) for p in (line.PointAtStart, line.PointAtEnd))
        assert np.allclose([a, b], mesh.vertices[mesh.edges[e]], atol=1e-12, rtol=0)
    for v in range(0, mesh.n_vertices, 13):
        line = objects[f"A{v}"].Geometry
        b = np.array([line.PointAtEnd.X, line.PointAtEnd.Y, line.PointAtEnd.Z])
        assert np.allclose(b, mesh.vertices[v] + shell.nodes.offset[v], atol=1e-12, rtol=0)


def test_file_is_byte_reproducible_and_names_no_folder(dome, tmp_path, monkeypatch):
    """Two writes a second apart into folders of different depth give the same bytes: no path,
    no time of writing; the revision history re-reads as the fixed 2000-01-01 time stamp."""
    import time

    mesh, shell = dome
    rows = schedule_rows(mesh, shell, ExportOptions().resolved(mesh.units))
    first, second = tmp_path / "a" / "gridshell.3dm", tmp_path / "b" / "deeper" / "gridshell.3dm"
    second.parent.mkdir(parents=True)
    first.parent.mkdir()
    write_3dm(mesh, shell, rows, first)
    time.sleep(1.1)   # the time of writing is kept to the second
    monkeypatch.chdir(second.parent)
    write_3dm(mesh, shell, rows, "gridshell.3dm")
    data = first.read_bytes()
    assert data == second.read_bytes()
    assert str(tmp_path).encode("utf-16-le") not in data and b"gridshell" not in data
    assert "gridshell".encode("utf-16-le") not in data
    model = rhino3dm.File3dm.Read(str(first))
    assert len(model.Objects) == len(rows) + mesh.n_edges + mesh.n_vertices
    assert str(model.Created) == str(model.LastEdited) == "2000-01-01 00:00:00"


def test_unexpected_archive_layout_is_refused():
    """The time stamps are patched only where openNURBS 8 puts them; anything else is an error,
    not a silently altered file."""
    from fabrication.writers.rhino import fixed_revision_times

    archive = bytearray(base64.b64decode(rhino3dm.File3dm().Encode()))
    assert rhino3dm.File3dm.FromByteArray(bytes(fixed_revision_times(bytes(archive)))) is not None
    with pytest.raises(ValueError, match="no 3dm chunk"):
        fixed_revision_times(bytes(archive[:40]))
    at = bytes(archive).index(b"\x21\x80\x00\x20") + 12   # the revision history's payload
    archive[at + 6] ^= 1                                      # its CRC no longer holds
    with pytest.raises(ValueError, match="CRC"):
        fixed_revision_times(bytes(archive))
