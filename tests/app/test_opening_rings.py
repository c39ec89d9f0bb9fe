"""Structured rings round web openings (MeshOptions.opening_rings, core.rings): the bundled
sample's perforated web alone, meshed with and without them."""

import numpy as np
import pytest

from freecad_shipmesh.app import pipeline
from freecad_shipmesh.core.dictionary import ElementDictionary
from freecad_shipmesh.core.dictionary import ParametricOpening
from freecad_shipmesh.core.dictionary import Plate
from freecad_shipmesh.core.options import MeshOptions

OPENINGS = [  # the sample's web 11: a lying slot, a circle, a rounded rectangle, a slot
    dict(x=350.0, y=300.0, a=110.0, b=0.0, r=120.0),
    dict(x=1050.0, y=300.0, a=0.0, b=0.0, r=120.0),
    dict(x=1750.0, y=300.0, a=230.0, b=120.0, r=60.0),
    dict(x=2450.0, y=300.0, a=110.0, b=0.0, r=120.0),
]


def perforated_web():
    """A 2800 x 600 web (4 strips of 150 mm) with the sample's four openings centred in it."""
    d = ElementDictionary(name="perforated web")
    for k, xyz in enumerate([(0, 0, 0), (2800, 0, 0), (2800, 0, -600), (0, 0, -600)]):
        d.points[str(k + 1)] = np.array(xyz, dtype=float)
    d.plates["11"] = Plate("11", ["1", "2", "3", "4"], kind="web", thickness=10.0,
                           openings=[ParametricOpening(**o) for o in OPENINGS])
    d.hints.web_heights = [600.0]
    return d


@pytest.fixture(scope="module")
def meshed():
    out = {}
    for rings in (False, True):
        options = MeshOptions(render=False, opening_rings=rings)
        mesh, result, _ = pipeline.mesh_dictionary(perforated_web(), options)
        out[rings] = mesh, result
    return out


def test_every_ring_block_is_a_mapped_grid_of_quads(meshed):
    mesh, result = meshed[True]
    rules = result["mesher"]["face_rules"]["faces"]
    assert rules.get("ring") == 16  # four blocks round each of the four openings
    assert len(mesh.triangles) == 0
    assert all(result["checks"][name]["passed"] for name in result["checks"])


def test_rings_lift_the_web_out_of_the_free_meshers_irregular_ring(meshed):
    without, with_rings = meshed[False][1]["summary"], meshed[True][1]["summary"]
    assert with_rings["lambda"] >= without["lambda"] + 1.5  # 97.4 against 95.5 (87.1 before
    # session 16's poor faces judged relocated, 81.7 before the poor faces' outline counts,
    # 59.8 before the poor faces' pass)
    assert with_rings["xi"] >= without["xi"] + 20.0  # 56.4 against 18.2
    assert with_rings["elements"] <= 2.3 * without["elements"]  # 156 against 88 (71 and 77
    # before, 97 at 8 segments a circle): the 30 mm deep rings take 87 mm along them, the web
    # 225 mm (docs/SIZING.md section 7)


def test_a_web_drawn_in_freecad_takes_the_same_rings():
    """The web as a plain FreeCAD face with its holes (openings read as outlines, fitted back to
    rounded rectangles by core.rings.fitted_opening): the same 16 ring blocks."""
    import FreeCAD

    from freecad_shipmesh.app import shapes
    from freecad_shipmesh.core.dictionary import OutlineOpening

    d = perforated_web()
    doc = FreeCAD.newDocument("DrawnWeb")
    try:
        obj = doc.addObject("Part::Feature", "Web")
        obj.Shape = shapes.plate_face(d, d.plates["11"])
        obj.addProperty("App::PropertyString", shapes.KIND_PROPERTY, "ShipMesh", "")
        setattr(obj, shapes.KIND_PROPERTY, "web")
        doc.recompute()
        drawn = shapes.dictionary_from_document(doc, default_thickness=10.0, warnings=[])
    finally:
        FreeCAD.closeDocument(doc.Name)
    (plate,) = drawn.plates.values()
    assert len(plate.openings) == 4
    assert all(isinstance(o, OutlineOpening) for o in plate.openings)
    mesh, result, _ = pipeline.mesh_dictionary(drawn, MeshOptions(render=False,
                                                                  opening_rings=True))
    assert result["mesher"]["face_rules"]["faces"].get("ring") == 16
    assert len(mesh.triangles) == 0
