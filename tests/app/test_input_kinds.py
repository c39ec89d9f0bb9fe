"""Every kind of input a FreeCAD user brings reads as the plates it shows (issue 13): links and
link placements, sketch-based faces (here), PartDesign bodies, Draft faces, IGES and BREP files
(in freecadcmd, where those workbenches load)."""

import json
import pathlib
import shutil
import subprocess

import numpy as np
import pytest

from freecad_shipmesh.freecad_path import ensure_freecad

ensure_freecad()

import FreeCAD  # noqa: E402
import Part  # noqa: E402

from freecad_shipmesh.app import shapes  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture
def doc():
    document = FreeCAD.newDocument("InputKinds")
    yield document
    FreeCAD.closeDocument(document.Name)


def _deck(doc, name="Deck"):
    obj = doc.addObject("Part::Feature", name)
    obj.Shape = Part.makePlane(3000.0, 2000.0)
    return obj


def test_a_link_is_a_plate_at_its_own_place_beside_what_it_links(doc):
    deck = _deck(doc)
    link = doc.addObject("App::Link", "Upper")
    link.LinkedObject = deck
    link.Placement = FreeCAD.Placement(FreeCAD.Vector(0.0, 0.0, 2500.0), FreeCAD.Rotation())
    doc.recompute()
    d = shapes.dictionary_from_document(doc, default_thickness=10.0, warnings=[])
    assert len(d.plates) == 2  # the deck is not consumed by the link that copies it
    heights = sorted(float(np.mean(d.corner_array(p)[:, 2])) for p in d.plates.values())
    assert heights == pytest.approx([0.0, 2500.0])
    alone = shapes.dictionary_from_document([link], default_thickness=10.0, warnings=[])
    (plate,) = alone.plates.values()
    assert np.allclose(alone.corner_array(plate)[:, 2], 2500.0)


def test_a_link_takes_what_it_links_kind_and_thickness_never_its_id(doc):
    deck = _deck(doc)
    for name, value in ((shapes.ID_PROPERTY, "D1"), (shapes.KIND_PROPERTY, "plate"),
                        (shapes.THICKNESS_PROPERTY, 12.0)):
        kind = "App::PropertyFloat" if isinstance(value, float) else "App::PropertyString"
        deck.addProperty(kind, name, "ShipMesh", "")
        setattr(deck, name, value)
    link = doc.addObject("App::Link", "Copy")
    link.LinkedObject = deck
    link.Placement.Base = FreeCAD.Vector(0.0, 0.0, 2500.0)
    doc.recompute()
    d = shapes.dictionary_from_document(doc, warnings=[])
    assert "D1" in d.plates and len(d.plates) == 2  # one id each
    assert {p.thickness for p in d.plates.values()} == {12.0}


def test_a_face_from_a_sketch_is_a_plate(doc):
    sketch = doc.addObject("Sketcher::SketchObject", "Outline")
    corners = [FreeCAD.Vector(x, y, 0) for x, y in ((0, 0), (3000, 0), (3000, 2000), (0, 2000))]
    for k in range(4):
        sketch.addGeometry(Part.LineSegment(corners[k], corners[(k + 1) % 4]))
    face = doc.addObject("Part::Face", "Deck")
    face.Sources = [sketch]
    doc.recompute()
    d = shapes.dictionary_from_document(doc, default_thickness=10.0, warnings=[])
    assert len(d.plates) == 1  # the sketch is consumed by its face
    assert d.plate_area(next(iter(d.plates.values()))) == pytest.approx(6e6)


SCRIPT = """
import json, sys
sys.path.insert(0, {root!r})
import FreeCAD, Part, Sketcher
from freecad_shipmesh.app import shapes
out = {{}}
doc = FreeCAD.newDocument("Kinds")
corners = [FreeCAD.Vector(x, y, 0) for x, y in ((0, 0), (3000, 0), (3000, 2000), (0, 2000))]
try:
    body = doc.addObject("PartDesign::Body", "Body")
    sketch = body.newObject("Sketcher::SketchObject", "Sketch")
    for k in range(4):
        sketch.addGeometry(Part.LineSegment(corners[k], corners[(k + 1) % 4]))
    pad = body.newObject("PartDesign::Pad", "Pad")
    pad.Profile = sketch
    pad.Length = 10.0
    doc.recompute()
    d = shapes.dictionary_from_document([body], warnings=[])
    out["body"] = [len(d.plates), [p.thickness for p in d.plates.values()]]
except Exception as exc:
    out["body"] = repr(exc)
try:
    import Draft
    rect = Draft.make_rectangle(3000.0, 2000.0, face=True)
    doc.recompute()
    d = shapes.dictionary_from_document([rect], default_thickness=8.0, warnings=[])
    out["draft"] = [len(d.plates), d.plate_area(next(iter(d.plates.values())))]
except Exception as exc:
    out["draft"] = repr(exc)
deck = Part.makePlane(3000.0, 2000.0)
for ext in ("igs", "brep"):
    path = {work!r} + "/deck." + ext
    deck.exportIges(path) if ext == "igs" else deck.exportBrep(path)
    d = shapes.dictionary_from_document(path, default_thickness=8.0, warnings=[])
    out[ext] = [len(d.plates), d.plate_area(next(iter(d.plates.values())))]
json.dump(out, open({result!r}, "w"))
"""


def test_partdesign_bodies_draft_faces_iges_and_brep_read_as_plates(tmp_path):
    if shutil.which("freecadcmd") is None:
        pytest.skip("freecadcmd not found on PATH")
    script, result = tmp_path / "kinds.py", tmp_path / "kinds.json"
    script.write_text(SCRIPT.format(root=str(ROOT), work=str(tmp_path), result=str(result)))
    done = subprocess.run(["freecadcmd", str(script)], capture_output=True, text=True,
                          timeout=300, cwd=str(tmp_path))
    assert result.exists(), done.stdout[-3000:] + done.stderr[-3000:]
    got = json.loads(result.read_text())
    assert got["body"] == [1, [pytest.approx(10.0)]]  # a padded sketch: a thin solid's plate
    assert got["draft"] == [1, pytest.approx(6e6)]
    assert got["igs"] == [1, pytest.approx(6e6)] and got["brep"] == [1, pytest.approx(6e6)]
