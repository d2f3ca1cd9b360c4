"""IFC4 writer: ifcopenshell's validator finds no error; the re-read model has every element,
name, quantity, material and the schedule's steel mass."""

from __future__ import annotations

import uuid

import numpy as np
import pytest
from oracles import measured_t

from fabrication.export import ExportOptions
from fabrication.families import gridshell_families, prism_corners
from fabrication.schedule import schedule_rows
from fabrication.writers.ifc import NAMESPACE, guid, write_ifc
from scmc.routes import Options, UnduloidSpec, generate

ifcopenshell = pytest.importorskip("ifcopenshell", reason="ifcopenshell (IFC reader/validator) not installed")


def _write(mesh, shell, path, families=True):
    rows = schedule_rows(mesh, shell, ExportOptions().resolved(mesh.units))
    write_ifc(mesh, shell, rows, path, gridshell_families(mesh, shell) if families else None)
    return rows


@pytest.fixture(scope="module")
def dome_ifc(dome, tmp_path_factory):
    path = tmp_path_factory.mktemp("ifc") / "gridshell.ifc"
    rows = _write(*dome, path)
    return ifcopenshell.open(str(path)), rows, path


def _errors(model, express_rules: bool) -> list:
    import ifcopenshell.validate

    log = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(model, log, express_rules=express_rules)
    return log.statements


def test_dome_validates(dome_ifc):
    assert dome_ifc[0].schema == "IFC4"
    assert _errors(dome_ifc[0], express_rules=False) == []


def test_where_rules_hold_on_a_small_mesh(tmp_path):
    """The EXPRESS WHERE rules too (slow, so on a small unduloid in millimetres)."""
    from fabrication.gridshell import build_gridshell

    mesh = generate(UnduloidSpec(0.3, (8, 6), 0.1), Options(scale=10000, units="mm")).mesh
    shell = build_gridshell(mesh, ExportOptions().resolved(mesh.units))
    _write(mesh, shell, tmp_path / "g.ifc")
    model = ifcopenshell.open(str(tmp_path / "g.ifc"))
    assert _errors(model, express_rules=True) == []
    # millimetre meshes are written in metres: a panel corner is where the mesh puts it / 1000
    plate = model.by_type("IfcPlate")[0]
    pts = {p.Coordinates for face in plate.Representation.Representations[0].Items[0].Outer.CfsFaces
           for p in face.Bounds[0].Bound.Polygon}
    want = prism_corners(shell.glass_base[0], shell.glass_offset[0]) / 1000
    assert np.abs(np.array(sorted(pts)) - want[np.lexsort(want.T[::-1])]).max() < 1e-12


def test_spatial_structure_and_counts(dome, dome_ifc):
    mesh, _ = dome
    model = dome_ifc[0]
    (project,) = model.by_type("IfcProject")
    (site,) = project.IsDecomposedBy[0].RelatedObjects
    (building,) = site.IsDecomposedBy[0].RelatedObjects
    (storey,) = building.IsDecomposedBy[0].RelatedObjects
    assert storey.is_a("IfcBuildingStorey")
    contained = {e.id() for rel in storey.ContainsElements for e in rel.RelatedElements}
    counts = {t: len(model.by_type(t)) for t in ("IfcMember", "IfcDiscreteAccessory", "IfcPlate")}
    assert counts == {"IfcMember": mesh.n_edges, "IfcDiscreteAccessory": mesh.n_vertices,
                      "IfcPlate": mesh.n_faces}
    assert len(contained) == sum(counts.values())
    assert {e.Name for e in model.by_type("IfcMember")} == {f"B{e}-F{f}" for e, f in enumerate(mesh.family)}
    assert {e.Name for e in model.by_type("IfcPlate")} == {f"P{f}" for f in range(mesh.n_faces)}
    assert all(e.PredefinedType == "USERDEFINED" and e.ObjectType == "NODE_CONNECTOR"
               for e in model.by_type("IfcDiscreteAccessory"))
    ids = [e.GlobalId for e in model.by_type("IfcRoot")]
    assert len(ids) == len(set(ids))


def _beam_heights(mesh, model) -> dict[int, np.ndarray]:
    """Per family, each re-read IfcMember's height: the farthest corner of its brep from the
    M edge, across the edge in the beam plane (through the edge, containing G_v + G_w)."""
    X, G = mesh.vertices, mesh.gauss
    heights: dict[int, list[float]] = {1: [], 2: []}
    for element in model.by_type("IfcMember"):
        e = int(element.Name[1:].split("-")[0])
        v, w = mesh.edges[e]
        brep = element.Representation.Representations[0].Items[0]
        pts = np.array([p.Coordinates for face in brep.Outer.CfsFaces for p in face.Bounds[0].Bound.Polygon])
        u = (X[w] - X[v]) / np.linalg.norm(X[w] - X[v])
        across = G[v] + G[w] - np.dot(G[v] + G[w], u) * u
        heights[int(mesh.family[e])].append(np.abs((pts - X[v]) @ across).max() / np.linalg.norm(across))
    return {f: np.array(h) for f, h in heights.items()}


def test_quantities_and_steel_mass_match_schedule(dome, dome_ifc):
    import ifcopenshell.util.element as ue

    mesh, _ = dome
    model, rows, _ = dome_ifc
    # t measured on G (its family-2 edge lines lie at distance t from the centre), h and t·h
    # measured on the re-read solids: the property set must carry those, not other numbers
    t_measured = measured_t(mesh)
    heights = _beam_heights(mesh, model)
    h_measured = heights[1].mean()
    assert np.ptp(heights[1]) < 1e-12 and np.ptp(heights[2]) < 1e-12
    assert heights[2].mean() / h_measured == pytest.approx(t_measured, abs=1e-12)
    by_name = {row.id: row.to_dict() for row in rows}
    steel = 0.0
    columns = {"Length": ("length_m", "axis_length_m"), "NetVolume": ("volume_m3",),
               "NetWeight": ("mass_kg",), "NetArea": ("area_m2",), "Perimeter": ("perimeter_m",),
               "Width": ("thickness_m",)}
    for element in model.by_type("IfcElement"):
        (qto,) = ue.get_psets(element, qtos_only=True).values()
        row = by_name[element.Name]
        for q, value in qto.items():
            if q == "id":
                continue
            (col,) = [c for c in columns[q] if c in row]
            assert value == row[col]  # the same double, not just close
        pset = ue.get_psets(element, psets_only=True)["SCMC_Gridshell"]
        assert pset["t"] == pytest.approx(t_measured, abs=1e-12)
        assert pset["h"] == pytest.approx(h_measured, abs=1e-12)
        assert pset["part type"] == element.Tag
        if row["kind"] == "beam":
            assert pset["family"] == row["family"]
        if row["kind"] != "panel":
            steel += qto["NetWeight"]
    schedule = sum(r.mass_kg for r in rows if r.kind != "panel")
    assert abs(steel - schedule) <= 1e-9 * schedule


def test_materials_geometry_and_types(dome, dome_ifc):
    import ifcopenshell.util.element as ue

    mesh, shell = dome
    model = dome_ifc[0]
    densities = {}
    for mat in model.by_type("IfcMaterial"):
        (props,) = [p for p in mat.HasProperties if p.Name == "Pset_MaterialCommon"]
        densities[mat.Category] = props.Properties[0].NominalValue.wrappedValue
    assert densities == {"steel": 7850.0, "glass": 2500.0}
    assert ue.get_material(model.by_type("IfcPlate")[0]).Category == "glass"
    assert ue.get_material(model.by_type("IfcDiscreteAccessory")[0]).Category == "steel"
    for element in model.by_type("IfcMember")[::37]:
        e = int(element.Name[1:].split("-")[0])
        brep = element.Representation.Representations[0].Items[0]
        assert brep.is_a("IfcFacetedBrep") and len(brep.Outer.CfsFaces) == 6
        pts = np.array(sorted({p.Coordinates for face in brep.Outer.CfsFaces
                               for p in face.Bounds[0].Bound.Polygon}))
        want = prism_corners(shell.beams.base[e], shell.beams.offset[e])
        assert np.array_equal(pts, want[np.lexsort(want.T[::-1])])
    families = gridshell_families(mesh, shell)
    n_types = len(model.by_type("IfcMemberType")) + len(model.by_type("IfcPlateType")) \
        + len(model.by_type("IfcDiscreteAccessoryType"))
    assert n_types == families.n_types
    (plate_type,) = [t for t in model.by_type("IfcPlateType") if t.Name == "PT1"]
    assert len(plate_type.Types[0].RelatedObjects) == 3


def test_deterministic_ids(dome, tmp_path):
    for sub in "ab":
        (tmp_path / sub).mkdir()
        _write(*dome, tmp_path / sub / "gridshell.ifc", families=False)
    assert (tmp_path / "a/gridshell.ifc").read_bytes() == (tmp_path / "b/gridshell.ifc").read_bytes()
    assert guid("B5-F1") == "'" + ifcopenshell.guid.compress(uuid.uuid5(NAMESPACE, "B5-F1").hex) + "'"
