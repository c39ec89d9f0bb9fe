"""The Fine zones colour mode (issue 18): a deck meshed with one zone through the Mesh for class
panel and the real worker; the zone's elements green where they keep its rule (quads, angles 60
to 120 degrees, edges at most 1.15 sizes), red where not, the rest grey; a result without zones
all grey, saying so; an older file's list of colour modes grows the new one."""

import dataclasses
import json

import numpy as np

import FreeCAD

from conftest import pixel
from conftest import synthetic_run
from conftest import view_image
from conftest import wait_for
from freecad_shipmesh.app import result as app_result
from freecad_shipmesh.gui import preferences
from freecad_shipmesh.gui import task_mesh
from freecad_shipmesh.gui import view_provider
from freecad_shipmesh.gui.view_fine_zone import make_zone
from test_mesh_for_class import needs_cli
from test_mesh_for_class import run_to_end

AT = np.array([1500.0, 1000.0, 0.0])
SIZE, RADIUS = 50.0, 300.0
OLD_MODES = ["Conformity", "Eta", "Plate"]  # the list files saved before "Fine zones"


def _zoned_deck(doc):
    """A 3000 x 2000 mm deck with one zone in its middle, meshed through the panel."""
    import Part

    deck = doc.addObject("Part::Feature", "Deck")
    deck.Shape = Part.makePlane(3000, 2000)
    zone = make_zone(doc, tuple(AT), size=SIZE, radius=RADIUS, name="Hot")
    zone.Label = "Hot spot"
    doc.recompute()
    panel = task_mesh.open_panel(doc, [deck])
    assert run_to_end(panel, 120) == "ok", panel.message
    zone.ViewObject.Visibility = False  # the sphere would tint the colours under it
    return panel, panel.result


def _centroids(shell):
    return np.concatenate([shell.nodes[shell.quads].mean(axis=1),
                           shell.nodes[shell.triangles].mean(axis=1)])


def _near(shell):
    return np.linalg.norm(_centroids(shell) - AT, axis=1) <= RADIUS


def _is(rgb, colour):
    return np.all(np.abs(rgb - np.asarray(colour)) < 1e-3, axis=1)


def _spoilt(shell):
    """The mesh with two elements near the zone's point made to break its rule: a corner of the
    quad nearest the point moved 60 % of the way to its centre (136 degrees there), and a quad
    150 mm away split into two triangles (last). Returns (mesh, the moved node, the bent
    quad's corners)."""
    centroids = _centroids(shell)[:len(shell.quads)]
    bent = int(np.argmin(np.linalg.norm(centroids - AT, axis=1)))
    node = int(shell.quads[bent, 0])
    nodes = shell.nodes.copy()
    nodes[node] += 0.6 * (centroids[bent] - nodes[node])
    apart = ~np.any(shell.quads == node, axis=1)
    split = int(np.flatnonzero(apart)[np.argmin(np.linalg.norm(
        centroids[apart] - (AT + [150.0, 0.0, 0.0]), axis=1))])
    a, b, c, d = shell.quads[split]
    keep = np.arange(len(shell.quads)) != split
    spoilt = dataclasses.replace(
        shell, nodes=nodes, quads=shell.quads[keep], quad_plate=shell.quad_plate[keep],
        triangles=np.vstack([shell.triangles, [[a, b, c], [a, c, d]]]),
        triangle_plate=np.concatenate([shell.triangle_plate, shell.quad_plate[[split] * 2]]),
        quad_sicn=None, triangle_sicn=None)
    return spoilt, node, shell.quads[bent]


@needs_cli
def test_zone_elements_are_green_a_broken_one_red_the_rest_grey(new_doc, clean_env, tmp_path):
    panel, obj = _zoned_deck(new_doc)
    green, red = preferences.color("ColorRegular"), preferences.color("ColorNonConforming")
    (row,) = app_result.report(obj)["fine_zones"]
    assert json.loads(obj.FineZones) == [row] and row["name"] == "Hot spot"
    line = "fine-mesh zones: {} elements, 0 outside the rule".format(row["elements"])
    assert line in panel.log_lines and line[1:] in panel.message
    vp = obj.ViewObject.Proxy
    obj.ViewObject.ColorMode = "Fine zones"
    shell = app_result.mesh(obj)
    near = _near(shell)
    assert np.count_nonzero(near) == row["elements"] > 100
    assert _is(vp.face_rgb[near], green).all(), "an element of the zone is not green"
    assert _is(vp.face_rgb[~near], view_provider.FADED).all(), "an element away is not grey"
    assert shell.n_shells > 2 * row["elements"] and len(shell.triangles) > 0  # far: grey too

    spoilt, node, corners = _spoilt(shell)
    (tmp_path / "spoilt").mkdir()
    path = tmp_path / "spoilt" / "mesh.npz"
    spoilt.save_npz(str(path))
    obj.Mesh = str(path)
    assert wait_for(lambda: len(vp.face_rgb) == shell.n_shells + 1, 10)
    near = _near(spoilt)
    is_red = _is(vp.face_rgb, red)
    bent = np.flatnonzero(np.all(spoilt.quads == corners, axis=1))
    assert len(bent) == 1 and is_red[bent].all(), "the quad with a 136 degree corner is not red"
    assert is_red[-2:].all(), "the triangles in the zone are not red"
    touching = np.concatenate([np.any(spoilt.quads == node, axis=1),
                               np.zeros(len(spoilt.triangles), dtype=bool)])
    touching[-2:] = True
    assert not (is_red & ~touching).any(), "red where nothing was spoilt"
    assert _is(vp.face_rgb[near & ~is_red], green).all()
    assert _is(vp.face_rgb[~near], view_provider.FADED).all()
    outside = int(np.count_nonzero(is_red))
    assert view_provider.say_zones(obj) == "fine-mesh zones: {} elements, {} outside the " \
        "rule".format(row["elements"] + 1, outside)
    assert row["elements"] + 1 == np.count_nonzero(near) and 3 <= outside <= 6

    image, view = view_image("fine_zone_colours", "viewTop")
    centroids = _centroids(spoilt)
    sample = {"green": centroids[np.flatnonzero(near & ~is_red)[0]],
              "red": centroids[bent[0]], "grey": np.array([300.0, 300.0, 0.0])}
    sample["grey"] = centroids[np.argmin(np.linalg.norm(centroids - sample["grey"], axis=1))]
    r, g, b = pixel(image, view, sample["green"])
    assert g > r + 60 and g > b + 60, "no green in the zone: {}".format((r, g, b))
    r, g, b = pixel(image, view, sample["red"])
    assert r > g + 100 and r > b + 100, "the broken quad is not red: {}".format((r, g, b))
    grey = pixel(image, view, sample["grey"])
    assert max(grey) - min(grey) < 30 and min(grey) > 120, "not grey away: {}".format(grey)


def _synthetic_result(doc, outdir):
    synthetic_run(outdir)
    obj = view_provider.make_result(doc)
    app_result.apply_run(obj, str(outdir))
    doc.recompute()
    return obj


def test_without_zones_every_element_is_grey_and_the_view_says_so(new_doc, tmp_path,
                                                                   monkeypatch):
    obj = _synthetic_result(new_doc, tmp_path / "run")
    assert obj.FineZones == "" and app_result.fine_zones(obj) == []
    said = []
    monkeypatch.setattr(view_provider, "say_zones", lambda o: said.append(o.Name))
    obj.ViewObject.ColorMode = "Fine zones"
    assert said == [obj.Name]
    vp = obj.ViewObject.Proxy
    assert len(vp.face_rgb) == obj.Elements
    assert _is(vp.face_rgb, view_provider.FADED).all()  # the degenerate one too
    assert vp.degenerate_lines.coordIndex.getNum() > 0  # still outlined
    monkeypatch.undo()
    assert view_provider.say_zones(obj) == "{} has no fine-mesh zones: every element is " \
        "grey".format(obj.Label)


def test_the_context_menu_offers_the_mode(new_doc, tmp_path):
    from freecad_shipmesh.gui.qt import QtWidgets

    obj = _synthetic_result(new_doc, tmp_path / "run")
    menu = QtWidgets.QMenu()
    obj.ViewObject.Proxy.setupContextMenu(obj.ViewObject, menu)
    actions = {a.text(): a for a in menu.actions()}
    assert "Colour by fine zones" in actions
    actions["Colour by fine zones"].trigger()
    assert obj.ViewObject.ColorMode == "Fine zones"
    actions["Colour by conformity"].trigger()
    assert obj.ViewObject.ColorMode == "Conformity"


def test_a_file_saved_with_the_old_modes_gets_the_new_one(new_doc, tmp_path):
    obj = _synthetic_result(new_doc, tmp_path / "run")
    vobj = obj.ViewObject
    vobj.ColorMode = OLD_MODES
    vobj.ColorMode = "Plate"
    assert vobj.getEnumerationsOfProperty("ColorMode") == OLD_MODES
    path = str(tmp_path / "old_modes.FCStd")
    name = obj.Name
    new_doc.saveCopy(path)
    doc = FreeCAD.openDocument(path)
    try:
        assert doc is not new_doc
        vobj = doc.getObject(name).ViewObject
        assert vobj.getEnumerationsOfProperty("ColorMode") == view_provider.COLOR_MODES
        assert vobj.ColorMode == "Plate"
        vobj.ColorMode = "Fine zones"
        assert vobj.ColorMode == "Fine zones"
    finally:
        FreeCAD.closeDocument(doc.Name)
