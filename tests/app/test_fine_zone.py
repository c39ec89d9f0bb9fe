"""Fine-mesh zone objects (app.fine_zone) with real FreeCAD: saved and reopened, read into the
dictionary's fine_zones by app.shapes.dictionary_from_document and never taken for a shape; the
result of a run keeps its zones (app.result.FineZones) through save and reopen."""

import contextlib
import io
import json

import numpy as np
import pytest

from freecad_shipmesh.freecad_path import ensure_freecad

ensure_freecad()

import FreeCAD  # noqa: E402
import Part  # noqa: E402

from freecad_shipmesh.app import fine_zone  # noqa: E402
from freecad_shipmesh.app import pipeline  # noqa: E402
from freecad_shipmesh.app import result as app_result  # noqa: E402
from freecad_shipmesh.app import shapes  # noqa: E402
from freecad_shipmesh.core import zones  # noqa: E402
from freecad_shipmesh.core.dictionary import DictionaryError  # noqa: E402
from freecad_shipmesh.core.options import MeshOptions  # noqa: E402


@pytest.fixture
def doc():
    document = FreeCAD.newDocument("FineZoneTest")
    name = document.Name
    yield document
    if name in FreeCAD.listDocuments():
        FreeCAD.closeDocument(name)


@contextlib.contextmanager
def _reopened(doc, path, name):
    """Object `name` of `doc` once the document is saved to `path`, closed and opened again;
    the reopened document is closed afterwards."""
    doc.saveAs(str(path))
    FreeCAD.closeDocument(doc.Name)
    again = FreeCAD.openDocument(str(path))
    try:
        yield again.getObject(name)
    finally:
        FreeCAD.closeDocument(again.Name)


def _deck(doc):
    """A 2000 x 1000 mm deck face at z = 500, from a Part box's top face."""
    deck = doc.addObject("Part::Feature", "Deck")
    deck.Shape = Part.makeBox(2000, 1000, 500).Faces[5]
    doc.recompute()
    return deck


def test_a_zone_has_its_properties_and_no_shape(doc):
    obj = fine_zone.make_fine_zone(doc, (100.0, 200.0, 300.0))
    assert fine_zone.is_fine_zone(obj) and obj.Proxy.Type == fine_zone.TYPE
    assert tuple(obj.Center) == (100.0, 200.0, 300.0)
    assert obj.Size.Value == zones.DEFAULT_SIZE and not obj.UseThickness
    assert obj.Radius.Value == 0.0
    assert obj.getGroupOfProperty("Size") == fine_zone.GROUP
    assert not shapes.has_shape(obj)
    assert fine_zone.zone_of(obj) == zones.FineZone(at=(100.0, 200.0, 300.0), size=50.0,
                                                    radius=None, name=obj.Label)
    assert fine_zone.shown_radius(obj) == 500.0


def test_properties_survive_save_and_reopen(doc, tmp_path):
    obj = fine_zone.make_fine_zone(doc, (1.5, -2.0, 3.25), size=12.0, use_thickness=True,
                                   radius=240.0, name="Toe")
    obj.Label = "Bracket toe"
    with _reopened(doc, tmp_path / "zone.FCStd", "Toe") as obj:
        assert fine_zone.is_fine_zone(obj)
        assert isinstance(obj.Proxy, fine_zone.ShipMeshFineZone)
        assert tuple(obj.Center) == (1.5, -2.0, 3.25)
        assert obj.Size.Value == 12.0 and obj.UseThickness and obj.Radius.Value == 240.0
        assert fine_zone.zone_of(obj) == zones.FineZone(at=(1.5, -2.0, 3.25), size=None,
                                                        radius=240.0, name="Bracket toe")


def test_the_reader_puts_the_zone_in_fine_zones_and_meshes_the_face(doc):
    deck = _deck(doc)
    fine_zone.make_fine_zone(doc, (2000.0, 1000.0, 500.0), size=40.0, radius=300.0,
                             name="Corner")
    d = shapes.dictionary_from_document(doc, warnings=[])
    assert len(d.plates) == 1 and not d.rods and not d.response_points
    assert d.fine_zones == [zones.FineZone(at=(2000.0, 1000.0, 500.0), size=40.0, radius=300.0,
                                           name="Corner")]
    assert shapes.dictionary_from_document([deck], warnings=[]).fine_zones == d.fine_zones


def test_a_zone_beside_plates_not_selected_is_left_out_with_a_warning(doc):
    """Zones of the document apply whether selected or not, but one reaching none of the
    plates read (here 600 mm off the deck with a 300 mm radius) is left out, and said."""
    deck = _deck(doc)
    fine_zone.make_fine_zone(doc, (2000.0, 1000.0, 1100.0), size=30.0, radius=300.0,
                             name="Far")
    fine_zone.make_fine_zone(doc, (1000.0, 500.0, 700.0), size=30.0, radius=300.0,
                             name="Near")  # 200 mm above the deck: reaches it
    warnings = []
    d = shapes.dictionary_from_document([deck], warnings=warnings)
    assert [z.name for z in d.fine_zones] == ["Near"]
    assert any("Far" in w and "reaches no plate" in w for w in warnings)


def test_use_thickness_gives_size_none(doc):
    _deck(doc)
    fine_zone.make_fine_zone(doc, (0.0, 0.0, 500.0), use_thickness=True)
    (zone,) = shapes.dictionary_from_document(doc, warnings=[]).fine_zones
    assert zone.size is None and zone.radius is None and zone.name == "FineZone"


def test_zones_in_groups_and_selected_zones_are_read_once(doc):
    deck = _deck(doc)
    group = doc.addObject("App::DocumentObjectGroup", "HotSpots")
    first = fine_zone.make_fine_zone(doc, (0.0, 0.0, 500.0), name="A")
    second = fine_zone.make_fine_zone(doc, (2000.0, 0.0, 500.0), name="B")
    group.Group = [first, second]
    doc.recompute()
    for source in (doc, [deck, group], [group, deck, first], [deck]):
        d = shapes.dictionary_from_document(source, warnings=[])
        assert len(d.plates) == 1, source
        assert sorted(z.name for z in d.fine_zones) == ["A", "B"], source


def test_a_zone_alone_is_nothing_to_mesh(doc):
    obj = fine_zone.make_fine_zone(doc, (0.0, 0.0, 0.0))
    with pytest.raises(DictionaryError, match="nothing meshable"):
        shapes.dictionary_from_document([obj], warnings=[])


def test_a_zone_in_a_part_container_is_placed_with_it(doc):
    part = doc.addObject("App::Part", "Section")
    part.Placement.Base = FreeCAD.Vector(1000.0, 0.0, 0.0)
    deck = _deck(doc)
    zone = fine_zone.make_fine_zone(doc, (10.0, 20.0, 30.0))
    part.addObject(deck)
    part.addObject(zone)
    doc.recompute()
    (found,) = shapes.dictionary_from_document([part], warnings=[]).fine_zones
    assert found.at == (1010.0, 20.0, 30.0)


def test_hot_spots_of_picked_shapes():
    box = Part.makeBox(100, 60, 40)
    vertex = box.Vertexes[1]
    assert fine_zone.hot_spot(vertex) == vertex.Point
    edge = box.Edges[0]
    assert (fine_zone.hot_spot(edge) - edge.CenterOfMass).Length < 1e-9
    face = box.Faces[0]
    assert (fine_zone.hot_spot(face) - face.CenterOfMass).Length < 1e-9
    arc = Part.makeCircle(50.0, FreeCAD.Vector(), FreeCAD.Vector(0, 0, 1), 0, 90)
    middle = fine_zone.hot_spot(arc)  # on the arc, where its centre of mass is not
    assert abs(middle.Length - 50.0) < 1e-9 and abs(middle.x - middle.y) < 1e-9
    holed = Part.Face(Part.Wire(Part.makePolygon([FreeCAD.Vector(x, y, 0) for x, y in (
        (0, 0), (400, 0), (400, 400), (0, 400), (0, 0))])))
    holed = holed.cut(Part.makeCylinder(100, 10, FreeCAD.Vector(200, 200, -5)))
    point = fine_zone.hot_spot(holed.Faces[0])  # the centre of mass is in the hole
    assert abs((point - FreeCAD.Vector(200, 200, 0)).Length - 100.0) < 1e-6
    assert (fine_zone.hot_spot(box) - FreeCAD.Vector(50, 30, 20)).Length < 1e-9


def _meshed_deck(doc, tmp_path):
    """The deck with a zone in its middle, meshed headless; (result object, report.json)."""
    _deck(doc)
    fine_zone.make_fine_zone(doc, (1000.0, 500.0, 500.0), size=50.0, radius=250.0, name="Mid")
    d = shapes.dictionary_from_document(doc, warnings=[])
    out = str(tmp_path / "out")
    pipeline.run(str(tmp_path / "input.json"), out, MeshOptions(render=False),
                 pipeline.Progress(stream=io.StringIO()), dictionary=d)
    obj = app_result.create(doc)
    app_result.apply_run(obj, out)
    with open(str(tmp_path / "out" / "report.json")) as handle:
        return obj, json.load(handle)


def test_the_result_keeps_its_zones_through_save_and_reopen(doc, tmp_path):
    obj, data = _meshed_deck(doc, tmp_path)
    (row,) = data["fine_zones"]
    assert json.loads(obj.FineZones) == data["fine_zones"]
    assert [r["name"] for r in app_result.fine_zones(obj)] == ["Mid"]
    inside, meets = app_result.zone_flags(obj)
    assert np.count_nonzero(inside) == row["elements"] > 50
    assert np.count_nonzero(meets) == row["elements"]  # 50 mm quads, all square
    summary = "fine-mesh zones: {} elements, 0 outside the rule".format(row["elements"])
    assert app_result.zone_summary(obj) == summary
    with _reopened(doc, tmp_path / "result.FCStd", obj.Name) as obj:
        assert json.loads(obj.FineZones) == data["fine_zones"]
        assert app_result.fine_zones(obj)[0]["at"] == [1000.0, 500.0, 500.0]
        assert app_result.zone_summary(obj) == summary


def test_a_result_without_zones_has_none_and_an_older_file_opens(doc, tmp_path):
    obj, data = _meshed_deck(doc, tmp_path)
    obj.removeProperty("FineZones")  # as a result saved before the property existed
    with _reopened(doc, tmp_path / "old.FCStd", obj.Name) as obj:
        assert "FineZones" in obj.PropertiesList and obj.FineZones == ""
        # its report.json has them: read from there
        assert [r["name"] for r in app_result.fine_zones(obj)] == ["Mid"]
        with open(str(tmp_path / "out" / "report.json"), "w") as handle:
            json.dump(dict(data, fine_zones=None), handle)
        app_result.apply_run(obj, str(tmp_path / "out"))
        assert obj.FineZones == "" and app_result.fine_zones(obj) == []
        assert app_result.zone_summary(obj) == ""
        inside, meets = app_result.zone_flags(obj)
        assert not inside.any() and not meets.any()
