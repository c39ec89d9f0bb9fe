"""The Fine-mesh zone command in a real FreeCAD: a zone per picked vertex or edge, made in one
transaction the panel commits (OK) or aborts (Cancel), drawn as a translucent sphere, edited by
double-click, saved and reopened with its view, and read into the mesher's input."""

import pathlib

import FreeCAD
import FreeCADGui

from conftest import process_events
from conftest import pixel
from conftest import view_image
from conftest import wait_for
from conftest import window_screenshot
from freecad_shipmesh.app import fine_zone
from freecad_shipmesh.gui import commands
from freecad_shipmesh.gui import task_fine_zone
from freecad_shipmesh.gui import task_mesh
from freecad_shipmesh.gui.view_fine_zone import ViewProviderFineZone


def _deck(doc):
    import Part

    deck = doc.addObject("Part::Feature", "Deck")
    deck.Shape = Part.makePlane(3000, 2000)
    doc.recompute()
    return deck


def _run_on(obj, *subs):
    FreeCADGui.Selection.clearSelection()
    for sub in subs:
        FreeCADGui.Selection.addSelection(obj, sub)
    FreeCADGui.runCommand("ShipMesh_FineZone")
    process_events(0.1)
    return task_fine_zone.active_panel()


def test_a_vertex_makes_a_zone_there_and_ok_keeps_it(new_doc):
    deck = _deck(new_doc)
    vertex = deck.Shape.Vertexes[2].Point
    undo_before = new_doc.UndoCount
    panel = _run_on(deck, "Vertex3")
    assert panel is not None, "no zone panel"
    (zone,) = fine_zone.find_fine_zones(new_doc)
    assert zone.Center == vertex and zone.Label == "FineZone Deck.Vertex3"
    assert isinstance(zone.ViewObject.Proxy, ViewProviderFineZone)
    panel.form.sb_size.setValue(25.0)
    assert zone.Size.Value == 25.0
    assert zone.ViewObject.Proxy.sphere.radius.getValue() == 250.0
    panel.form.sb_radius.setValue(400.0)
    assert zone.ViewObject.Proxy.sphere.radius.getValue() == 400.0
    window_screenshot("fine_zone_panel", panel_width=300)
    assert panel.accept() is True
    process_events(0.1)
    assert not FreeCADGui.Control.activeDialog()
    assert fine_zone.find_fine_zones(new_doc) == [zone]
    assert (zone.Size.Value, zone.Radius.Value) == (25.0, 400.0)
    assert new_doc.UndoCount == undo_before + 1
    new_doc.undo()
    assert fine_zone.find_fine_zones(new_doc) == []


def test_cancel_removes_the_new_zones(new_doc):
    deck = _deck(new_doc)
    panel = _run_on(deck, "Vertex1", "Vertex2")
    assert len(fine_zone.find_fine_zones(new_doc)) == 2
    assert panel.form.l_zones.text().startswith("2 zones")
    panel.form.ck_thickness.setChecked(True)
    assert all(z.UseThickness for z in fine_zone.find_fine_zones(new_doc))
    assert not panel.form.sb_size.isEnabled()
    assert panel.reject() is True
    process_events(0.1)
    assert fine_zone.find_fine_zones(new_doc) == []
    assert not FreeCADGui.Control.activeDialog()
    assert [o.Name for o in new_doc.Objects] == [deck.Name]


def test_an_edge_gives_its_middle(new_doc):
    deck = _deck(new_doc)
    edge = deck.Shape.Edges[0]
    panel = _run_on(deck, "Edge1")
    (zone,) = fine_zone.find_fine_zones(new_doc)
    assert (zone.Center - edge.CenterOfMass).Length < 1e-9
    panel.accept()


def test_an_empty_selection_makes_nothing(new_doc, monkeypatch):
    _deck(new_doc)
    said = []
    monkeypatch.setattr(commands, "_warn", said.append)
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.runCommand("ShipMesh_FineZone")
    process_events(0.1)
    assert fine_zone.find_fine_zones(new_doc) == []
    assert not FreeCADGui.Control.activeDialog()
    assert len(said) == 1 and "select the vertices, edges or faces" in said[0]


def test_double_click_edits_and_cancel_restores(new_doc):
    deck = _deck(new_doc)
    _run_on(deck, "Vertex1").accept()
    (zone,) = fine_zone.find_fine_zones(new_doc)
    process_events(0.1)
    assert zone.ViewObject.Proxy.doubleClicked(zone.ViewObject)
    panel = task_fine_zone.active_panel()
    assert panel is not None and panel.zones == [zone]
    panel.form.sb_radius.setValue(900.0)
    assert zone.Radius.Value == 900.0
    panel.reject()
    process_events(0.1)
    assert zone.Radius.Value == 0.0 and not FreeCADGui.Control.activeDialog()
    assert FreeCADGui.ActiveDocument.getInEdit() is None
    zone.ViewObject.Proxy.doubleClicked(zone.ViewObject)
    task_fine_zone.active_panel().form.sb_size.setValue(30.0)
    task_fine_zone.active_panel().accept()
    process_events(0.1)
    assert zone.Size.Value == 30.0 and FreeCADGui.ActiveDocument.getInEdit() is None


def test_the_zone_reaches_the_mesher_input_and_survives_reopening(new_doc, tmp_path):
    deck = _deck(new_doc)
    _run_on(deck, "Vertex3").accept()
    (zone,) = fine_zone.find_fine_zones(new_doc)
    zone.Size = 20.0
    new_doc.recompute()
    dictionary = task_mesh.export_input([deck], str(tmp_path / "input.json"), [])
    (found,) = dictionary.fine_zones
    assert found.size == 20.0 and found.name == zone.Label
    path = str(tmp_path / "zone.FCStd")
    new_doc.saveCopy(path)
    name = zone.Name
    doc = FreeCAD.openDocument(path)
    try:
        zone = doc.getObject(name)
        assert doc is not new_doc and fine_zone.is_fine_zone(zone) and zone.Size.Value == 20.0
        proxy = zone.ViewObject.Proxy
        assert isinstance(proxy, ViewProviderFineZone)
        assert proxy.sphere.radius.getValue() == 200.0
        assert proxy.getIcon().endswith("ShipMesh_FineZone.svg")
    finally:
        FreeCAD.closeDocument(doc.Name)


def test_meshing_the_deck_alone_takes_the_zone_along(new_doc, monkeypatch):
    """The zone is not selected, only the deck: the worker's input holds it all the same."""
    from test_mesh_for_class import close_panel

    deck = _deck(new_doc)
    _run_on(deck, "Vertex3").accept()
    fake = pathlib.Path(__file__).with_name("fake_worker.py")
    monkeypatch.setenv(task_mesh.WORKER_ENV, "{} {} badinput".format(
        task_mesh.python_executable(), fake))
    FreeCADGui.Selection.clearSelection()
    panel = task_mesh.open_panel(new_doc, [deck])
    try:
        assert panel.start()
        assert "fine-mesh zones: 1 (FineZone Deck.Vertex3)" in panel.log_lines
        assert wait_for(lambda: panel.outcome is not None, 30)
    finally:
        close_panel(panel)


def _web_on_deck(doc):
    """The deck, and a 600 mm web on it along y = 1000 with a lightening hole of 150 mm."""
    import Part

    deck = _deck(doc)
    corners = [FreeCAD.Vector(x, 1000, z) for x, z in ((0, 0), (3000, 0), (3000, 600), (0, 600))]
    web = doc.addObject("Part::Feature", "Web")
    hole = Part.Face(Part.Wire(Part.makeCircle(150.0, FreeCAD.Vector(1500, 1000, 300),
                                               FreeCAD.Vector(0, 1, 0))))
    web.Shape = Part.Face(Part.makePolygon(corners + corners[:1])).cut(hole).Faces[0]
    for obj, colour in ((deck, (0.66, 0.74, 0.82)), (web, (0.66, 0.74, 0.82))):
        obj.ViewObject.ShapeColor = colour
    doc.recompute()
    return deck, web


def _sub_name(shape, kind, test):
    items = shape.Vertexes if kind == "Vertex" else shape.Edges
    return next("{}{}".format(kind, k + 1) for k, item in enumerate(items) if test(item))


def test_screenshot_shows_translucent_spheres_over_the_plates(new_doc):
    deck, web = _web_on_deck(new_doc)
    toe = _sub_name(web.Shape, "Vertex", lambda v: v.Point == FreeCAD.Vector(3000, 1000, 0))
    arc = _sub_name(web.Shape, "Edge", lambda e: e.Curve.TypeId == "Part::GeomCircle")
    panel = _run_on(web, toe, arc)
    panel.form.sb_radius.setValue(400.0)
    panel.accept()
    zones = fine_zone.find_fine_zones(new_doc)
    assert [z.Label for z in zones] == ["FineZone Web." + toe, "FineZone Web." + arc]
    assert zones[0].Center == FreeCAD.Vector(3000, 1000, 0)
    assert abs((zones[1].Center - FreeCAD.Vector(1500, 1000, 300)).Length - 150.0) < 1e-6
    FreeCADGui.Selection.clearSelection()
    image, view = view_image("fine_zone", "viewIsometric")
    in_zone = pixel(image, view, (2800.0, 850.0, 0.0))  # the deck, inside the toe's sphere
    away = pixel(image, view, (800.0, 300.0, 0.0))  # the deck, far from both zones
    edge = pixel(image, view, (3000.0, 800.0, 0.0))  # the deck's edge, inside the sphere
    assert in_zone[0] > in_zone[2] + 30, "no yellow sphere over the deck: {}".format(in_zone)
    assert away[2] > away[0], "the deck is not in its own colour away from the zones"
    assert sum(edge) < sum(in_zone), "the deck's edge does not show through the sphere"
