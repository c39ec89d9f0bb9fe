"""Dictionary <-> FreeCAD shapes and documents, with real FreeCAD (headless /usr/bin/python3)."""

import importlib.util
import math
import pathlib

import numpy as np
import pytest

from freecad_shipmesh.freecad_path import ensure_freecad

ensure_freecad()

import FreeCAD  # noqa: E402
import Part  # noqa: E402

from freecad_shipmesh.app import shapes  # noqa: E402
from freecad_shipmesh.core import formats  # noqa: E402
from freecad_shipmesh.core import validation  # noqa: E402
from freecad_shipmesh.core.dictionary import DictionaryError  # noqa: E402
from freecad_shipmesh.core.dictionary import ElementDictionary  # noqa: E402
from freecad_shipmesh.core.dictionary import OutlineOpening  # noqa: E402
from freecad_shipmesh.core.dictionary import ParametricOpening  # noqa: E402
from freecad_shipmesh.core.dictionary import Plate  # noqa: E402
from freecad_shipmesh.core.dictionary import Rod  # noqa: E402
from freecad_shipmesh.core.dictionary import Segment  # noqa: E402

AREA_RTOL = 1e-6
COORD_ATOL = 1e-6


def reference_path(key):
    """tests/conftest.py's reference_path, imported by file: FreeCAD puts its Mod folders first
    on sys.path, so `tests.conftest` may be another checkout's."""
    path = pathlib.Path(__file__).resolve().parents[1] / "conftest.py"
    spec = importlib.util.spec_from_file_location("shipmesh_tests_conftest", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.reference_path(key)


@pytest.fixture
def close_docs():
    """Close every document a test opened, so tests do not see each other's objects."""
    before = set(FreeCAD.listDocuments())
    yield
    for name in set(FreeCAD.listDocuments()) - before:
        FreeCAD.closeDocument(name)


# --- made-up models (no reference file needed) -------------------------------------------------

def synthetic_dictionary(nx=4, ny=3, panel=(2800.0, 700.0), web_height=400.0):
    """A stiffened deck on longitudinal girders: deck panels, each girder web split into 4
    strips per panel, circles and slots in the inner strips, a stiffener along every panel,
    response points; nx * ny * (1 + 4) + 4 * nx plates."""
    d = ElementDictionary(name="synthetic")
    index = {}

    def point(x, y, z):
        key = (round(x, 6), round(y, 6), round(z, 6))
        if key not in index:
            index[key] = str(len(index) + 1)
            d.points[index[key]] = np.array(key, dtype=float)
        return index[key]

    length, width = panel
    strip = web_height / 4.0
    for i in range(nx):
        for j in range(ny):
            x0, x1, y0, y1 = i * length, (i + 1) * length, j * width, (j + 1) * width
            pid = "deck{}_{}".format(i, j)
            d.plates[pid] = Plate(pid, [point(x0, y0, 0), point(x1, y0, 0), point(x1, y1, 0),
                                        point(x0, y1, 0)], kind="plate", thickness=8.0)
            rid = "stiff{}_{}".format(i, j)
            d.rods[rid] = Rod(rid, (point(x0, 0.5 * (y0 + y1), 0),
                                    point(x1, 0.5 * (y0 + y1), 0)))
        for j in range(ny + 1):
            y = j * width
            for k in range(4):
                z0, z1 = -k * strip, -(k + 1) * strip
                pid = "web{}_{}_{}".format(i, j, k)
                openings = []
                if k == 1 and (i + j) % 2 == 0:
                    openings = [ParametricOpening(x=0.5 * length, y=0.5 * strip, r=0.3 * strip)]
                elif k == 2 and (i + j) % 3 == 0:
                    openings = [ParametricOpening(x=0.5 * length, y=0.5 * strip, a=2 * strip,
                                                  r=0.25 * strip)]
                d.plates[pid] = Plate(pid, [point(i * length, y, z0), point((i + 1) * length, y,
                                                                            z0),
                                            point((i + 1) * length, y, z1),
                                            point(i * length, y, z1)],
                                      kind="web", thickness=12.0, openings=openings)
        pid = "bottom{}".format(i)
        z = -web_height
        d.plates[pid] = Plate(pid, [point(i * length, 0, z), point((i + 1) * length, 0, z),
                                    point((i + 1) * length, ny * width, z),
                                    point(i * length, ny * width, z)], kind="flange")
        d.rods["edge{}".format(i)] = Rod("edge{}".format(i), (point(i * length, 0, 0),
                                                             point(i * length, 0, z)),
                                         kind="edge")
    d.response_points["r1"] = np.array([0.5 * length, 0.5 * width, 0.0])
    d.response_points["r2"] = np.array([nx * length - 10.0, 0.25 * width, 0.0])
    return d


def special_dictionary():
    """One of each awkward case: every parametric opening shape, an outline opening, a rotated
    plate off the axes, a triangle, a pentagon, a warped plate."""
    d = ElementDictionary(name="special")
    rotation = FreeCAD.Rotation(FreeCAD.Vector(1, 2, 3), 37.0)

    def put(pid, xyz):
        v = rotation.multVec(FreeCAD.Vector(*xyz)) + FreeCAD.Vector(100.0, -50.0, 30.0)
        d.points[pid] = np.array([v.x, v.y, v.z])

    for pid, xyz in {"a": (0, 0, 0), "b": (3000, 0, 0), "c": (3000, 1500, 0), "d": (0, 1500, 0),
                     "e": (4000, 700, 0), "f": (3000, 3000, 0), "g": (1500, 4000, 0),
                     "h": (0, 3000, 0), "w1": (0, 0, -1000), "w2": (1000, 0, -1000),
                     "w3": (1000, 800, -950), "w4": (0, 800, -1000)}.items():
        put(pid, xyz)
    d.plates["holes"] = Plate("holes", ["a", "b", "c", "d"], thickness=10.0, openings=[
        ParametricOpening(x=400, y=400, r=150),  # circle
        ParametricOpening(x=1200, y=400, a=300, r=100, phi=30),  # slot
        ParametricOpening(x=2200, y=500, a=400, b=300, phi=-20),  # rectangle
        ParametricOpening(x=1500, y=1100, a=600, b=200, r=80, phi=10),  # rounded rectangle
    ])
    frame = d.plate_frame(d.plates["holes"])
    origin, ex, ey = frame

    def glob(u, v):
        return tuple(origin + u * ex + v * ey)

    outline = [
        Segment("line", (glob(2500, 1200), glob(2800, 1200))),
        Segment("arc", (glob(2800, 1200), glob(2800 + 150 * math.sqrt(0.5),
                                               1350 - 150 * math.sqrt(0.5)),
                        glob(2950, 1350))),  # quarter circle about (2800, 1350)
        Segment("line", (glob(2950, 1350), glob(2500, 1350))),
        Segment("line", (glob(2500, 1350), glob(2500, 1200))),
    ]
    d.plates["holes"].openings.append(OutlineOpening(outline))
    d.plates["tri"] = Plate("tri", ["b", "e", "c"], kind="flange", thickness=6.0)
    d.plates["penta"] = Plate("penta", ["d", "c", "f", "g", "h"])
    d.plates["warped"] = Plate("warped", ["w1", "w2", "w3", "w4"], thickness=5.0)
    d.rods["s1"] = Rod("s1", ("a", "d"))
    d.rods["e1"] = Rod("e1", ("w1", "w2"), kind="edge")
    d.response_points["p1"] = d.points["g"].copy()
    return d


# --- helpers -----------------------------------------------------------------------------------

def distinct_used_points(d, tol=shapes.POINT_TOLERANCE):
    """Points a document can carry: those plates and rods use, coincident ones counted once
    (the reference files hold unused points and duplicate ids at one position)."""
    used = {c for p in d.plates.values() for c in p.corners}
    used |= {e for r in d.rods.values() for e in r.ends}
    kept = []
    for pid in used:
        xyz = d.points[pid]
        if not any(np.linalg.norm(xyz - k) <= tol for k in kept):
            kept.append(xyz)
    return len(kept)


def same_cycle(a, b, atol=COORD_ATOL):
    """Equal polygons up to the starting corner and the orientation."""
    if a.shape != b.shape:
        return False
    n = len(a)
    for candidate in (b, b[::-1]):
        for shift in range(n):
            if np.allclose(a, np.roll(candidate, shift, axis=0), atol=atol):
                return True
    return False


def opening_areas(d, plate):
    frame = d.plate_frame(plate)
    return sorted(o.area() if isinstance(o, ParametricOpening) else o.area(frame)
                  for o in plate.openings)


def assert_same_dictionary(d, d2, kinds=True):
    counts, counts2 = d.counts(), d2.counts()
    counts["points"] = distinct_used_points(d)
    assert counts2 == counts
    for pid, plate in d.plates.items():
        other = d2.plates[pid]
        assert same_cycle(d.corner_array(plate), d2.corner_array(other)), pid
        assert np.allclose(opening_areas(d, plate), opening_areas(d2, other), rtol=1e-9), pid
        assert d2.plate_area(other) == pytest.approx(d.plate_area(plate), rel=1e-9), pid
        if kinds:
            assert other.kind == plate.kind, pid
            assert other.thickness == plate.thickness, pid
    for rid, rod in d.rods.items():
        other = d2.rods[rid]
        assert same_cycle(d.rod_array(rod), d2.rod_array(other)), rid
        if kinds:
            assert other.kind == rod.kind, rid
    for pid, xyz in d.response_points.items():
        assert np.allclose(d2.response_points[pid], xyz, atol=COORD_ATOL), pid


def check_faces(d):
    """Each face valid, of the analytic area, with exact circles where the dictionary has arcs."""
    faces = dict(shapes.plate_faces(d))
    assert set(faces) == set(d.plates)
    for pid, plate in d.plates.items():
        face = faces[pid]
        assert face.ShapeType == "Face" and face.isValid(), pid
        if d.is_warped(plate):
            # The analytic plate_area is projected on the mean plane; the patch is curved.
            assert face.Area >= d.plate_area(plate) * (1 - 1e-9), pid
            continue
        assert face.Area == pytest.approx(d.plate_area(plate), rel=AREA_RTOL), pid
        frame = d.plate_frame(plate)
        expected_arcs = sum(1 for o in plate.openings for s in o.segments(frame)
                            if s.kind == "arc")
        inner = [w for w in face.Wires if not w.isSame(face.OuterWire)]
        assert len(inner) == len(plate.openings), pid
        circles = [e for w in inner for e in w.Edges if isinstance(e.Curve, Part.Circle)]
        others = [e for w in inner for e in w.Edges
                  if not isinstance(e.Curve, (Part.Circle, Part.Line))]
        assert len(circles) == expected_arcs and not others, pid
        for o in plate.openings:
            for s in o.segments(frame):
                if s.kind == "arc":
                    _, radius, _ = shapes.core.arc_geometry(*map(np.array, s.points))
                    assert any(abs(e.Curve.Radius - radius) < 1e-9 for e in circles), pid
        outer = face.OuterWire.OrderedVertexes
        assert len(outer) == len(plate.corners), pid


# --- made-up dictionaries: always run ----------------------------------------------------------

def test_synthetic_round_trip(close_docs):
    d = synthetic_dictionary()
    assert validation.check(d) == []
    check_faces(d)
    doc = shapes.build_document(d)
    warnings = []
    d2 = shapes.dictionary_from_document(doc, warnings=warnings)
    assert warnings == []
    assert_same_dictionary(d, d2)
    # Shapes made without a document: the same corners, start and orientation included.
    for pid, face in shapes.plate_faces(d):
        corners = np.array([v.Point for v in face.OuterWire.OrderedVertexes])
        assert np.allclose(corners, d.corner_array(d.plates[pid]), atol=COORD_ATOL)
    groups = {o.Label: o for o in doc.Objects if o.TypeId == "App::DocumentObjectGroup"}
    assert len(groups["Plates"].Group) == len(d.plates)
    assert len(groups["Stiffeners"].Group) == len(d.rods)
    assert len(groups["Points"].Group) == len(d.response_points)


def test_special_cases(close_docs):
    d = special_dictionary()
    warnings = validation.check(d)
    assert any("warped" in w for w in warnings)
    check_faces(d)
    faces = dict(shapes.plate_faces(d))
    warped = faces["warped"]
    assert not isinstance(warped.Surface, Part.Plane)
    for corner in d.corner_array(d.plates["warped"]):
        assert warped.distToShape(Part.Vertex(*corner))[0] < 1e-7
    doc = shapes.build_document(d)
    assert_same_dictionary(d, shapes.dictionary_from_document(doc, warnings=[]))
    # A second round (outline openings in, outline openings out) changes nothing.
    d2 = shapes.dictionary_from_document(doc, warnings=[])
    doc2 = shapes.build_document(d2)
    assert_same_dictionary(d2, shapes.dictionary_from_document(doc2, warnings=[]))


def test_properties_survive_save_and_reopen(tmp_path, close_docs):
    d = special_dictionary()
    doc = shapes.build_document(d)
    path = str(tmp_path / "model.FCStd")
    doc.saveAs(path)
    expected = {o.Name: (o.ShipMeshId, o.ShipMeshKind, o.ShipMeshThickness)
                for o in doc.Objects if hasattr(o, "ShipMeshId")}
    FreeCAD.closeDocument(doc.Name)
    doc = FreeCAD.openDocument(path)
    found = {o.Name: (o.ShipMeshId, o.ShipMeshKind, o.ShipMeshThickness)
             for o in doc.Objects if hasattr(o, "ShipMeshId")}
    assert found == expected
    assert found["Plate_holes"] == ("holes", "plate", 10.0)
    assert found["Plate_penta"] == ("penta", "plate", 0.0)
    assert found["Rod_e1"] == ("e1", "edge", 0.0)
    assert found["Response_p1"] == ("p1", "response", 0.0)
    assert_same_dictionary(d, shapes.dictionary_from_document(doc, warnings=[]))
    FreeCAD.closeDocument(doc.Name)
    # The file itself is a valid source (opened and closed again).
    assert_same_dictionary(d, shapes.dictionary_from_document(path, warnings=[]))
    assert not any(x.FileName == path for x in FreeCAD.listDocuments().values())


def test_build_is_one_undoable_transaction(close_docs):
    doc = FreeCAD.newDocument("UndoTest")
    doc.UndoMode = 1
    shapes.build_document(synthetic_dictionary(2, 1), doc=doc)
    assert any(o.TypeId == "Part::Feature" for o in doc.Objects)
    assert doc.UndoCount == 1
    doc.undo()
    assert doc.Objects == []


def test_bad_dictionary_leaves_document_untouched(close_docs):
    d = synthetic_dictionary(1, 1)
    d.plates["deck0_0"].openings = [ParametricOpening(x=1400, y=350, r=100),
                                    ParametricOpening(x=1450, y=350, r=100)]  # overlapping
    doc = FreeCAD.newDocument("Untouched")
    with pytest.raises(DictionaryError, match="plate deck0_0"):
        shapes.build_document(d, doc=doc)
    assert doc.Objects == []
    d.plates["deck0_0"].openings = []
    d.plates["deck0_0"].corners[1] = "nope"
    with pytest.raises(DictionaryError, match="plate deck0_0"):
        shapes.plate_face(d, d.plates["deck0_0"])


def _square(x0, y0, size, z=0.0):
    v = FreeCAD.Vector
    pts = [v(x0, y0, z), v(x0 + size, y0, z), v(x0 + size, y0 + size, z), v(x0, y0 + size, z)]
    return Part.Face(Part.makePolygon(pts + pts[:1]))


def test_plain_shapes_compounds_and_defaults(close_docs):
    a, b = _square(0, 0, 1000), _square(1000, 0, 1000)
    narrow = Part.Face(Part.makePolygon([FreeCAD.Vector(*p) for p in
                                         ((0, 0, 0), (0, 0, -500), (5000, 0, -500),
                                          (5000, 0, 0), (0, 0, 0))]))
    line = Part.LineSegment(FreeCAD.Vector(0, 500, 0), FreeCAD.Vector(2000, 500, 0)).toShape()
    dot = Part.Vertex(FreeCAD.Vector(10, 20, 0))
    d = shapes.dictionary_from_document([Part.Shell([a, b]), Part.Compound([narrow, line, dot])],
                                        default_thickness=7.0, warnings=[])
    counts = d.counts()
    assert (counts["plates"], counts["webs"], counts["rods"], counts["response_points"]) == (
        3, 1, 1, 1)
    assert counts["points"] == 6 + 3 + 2  # the squares share 2 corners, the web 1
    assert all(p.thickness == 7.0 for p in d.plates.values())
    # A document object: its Label names its faces, its ShipMeshKind overrides the ratio.
    doc = FreeCAD.newDocument("Plain")
    obj = doc.addObject("Part::Feature", "Deck")
    obj.Label = "Main deck"
    obj.Shape = Part.Compound([a, b, narrow])
    obj.addProperty("App::PropertyString", "ShipMeshKind", "ShipMesh", "")
    obj.ShipMeshKind = "flange"
    d = shapes.dictionary_from_document(obj, warnings=[])
    assert sorted(d.plates) == ["Main deck.1", "Main deck.2", "Main deck.3"]
    assert {p.kind for p in d.plates.values()} == {"flange"}
    # A group is expanded; a placement is applied.
    group = doc.addObject("App::DocumentObjectGroup", "Group")
    moved = doc.addObject("Part::Feature", "Moved")
    moved.Shape = _square(0, 0, 100)
    moved.Placement.Base = FreeCAD.Vector(0, 0, 250)
    group.Group = [moved]
    doc.recompute()
    d = shapes.dictionary_from_document([group], warnings=[])
    assert list(d.plates) == ["Moved"]
    assert np.allclose(d.corner_array(d.plates["Moved"])[:, 2], 250.0)


def test_containers_and_consumed_objects(close_docs):
    doc = FreeCAD.newDocument("Containers")
    part = doc.addObject("App::Part", "Assembly")
    part.Placement.Base = FreeCAD.Vector(0, 0, 1000)
    inner = doc.addObject("Part::Feature", "Inner")
    inner.Shape = _square(0, 0, 100)
    inner.Placement.Base = FreeCAD.Vector(5, 0, 0)
    part.addObject(inner)
    a = doc.addObject("Part::Feature", "A")
    a.Shape = _square(0, 0, 10)
    b = doc.addObject("Part::Feature", "B")
    b.Shape = _square(10, 0, 10)
    both = doc.addObject("Part::Compound", "Both")
    both.Links = [a, b]
    doc.recompute()
    d = shapes.dictionary_from_document(doc, warnings=[])
    # A and B are inside the compound: counted once, through it.
    assert sorted(d.plates) == ["Both.1", "Both.2", "Inner"]
    # The App::Part's placement applies on top of the object's own.
    corners = d.corner_array(d.plates["Inner"])
    assert np.allclose(corners[:, 2], 1000.0) and np.allclose(corners[:, 0].min(), 5.0)
    assert np.allclose(shapes.dictionary_from_document([part], warnings=[]).corner_array(
        d.plates["Inner"]), corners)


def test_points_merge_within_the_tolerance():
    tol = shapes.POINT_TOLERANCE
    for offset, shared in ((0.4 * tol, 2), (3.0 * tol, 0)):
        right = _square(1000 + offset, offset, 1000)
        d = shapes.dictionary_from_document([_square(0, 0, 1000), right], warnings=[])
        assert len(d.points) == 8 - shared
        assert len(set(d.plates["shape 1"].corners) & set(d.plates["shape 2"].corners)) == shared


def test_curved_opening_edges_are_discretised_with_a_warning():
    outer = _square(0, 0, 1000).OuterWire
    ellipse = Part.Ellipse(FreeCAD.Vector(500, 500, 0), 200, 100)
    inner = Part.Wire([ellipse.toShape()])
    face = Part.Face([outer, inner], "Part::FaceMakerBullseye")
    warnings = []
    d = shapes.dictionary_from_document(face, warnings=warnings)
    assert any("discretised" in w for w in warnings)
    plate = next(iter(d.plates.values()))
    assert d.plate_area(plate) == pytest.approx(face.Area, rel=1e-3)


def test_empty_selection_is_an_error(close_docs):
    with pytest.raises(DictionaryError, match="nothing meshable selected"):
        shapes.dictionary_from_document([])
    doc = FreeCAD.newDocument("Empty")
    doc.addObject("App::DocumentObjectGroup", "Nothing")
    with pytest.raises(DictionaryError, match="nothing meshable selected"):
        shapes.dictionary_from_document(doc)


def test_non_planar_five_sided_face_names_the_object(close_docs):
    v = FreeCAD.Vector
    pts = [v(0, 0, 0), v(1000, 0, 0), v(1300, 700, 200), v(500, 1200, -150), v(-300, 700, 0)]
    bent = Part.makeFilledFace(Part.makePolygon(pts + pts[:1]).Edges)
    assert not isinstance(bent.Surface, Part.Plane)
    doc = FreeCAD.newDocument("Bent")
    obj = doc.addObject("Part::Feature", "Bent")
    obj.Label = "Bent pentagon"
    obj.Shape = bent
    with pytest.raises(DictionaryError, match="Bent pentagon"):
        shapes.dictionary_from_document(doc)
    with pytest.raises(DictionaryError, match="Bent pentagon"):
        shapes.dictionary_from_document([obj, _square(0, 0, 10)])


def test_step_round_trip_synthetic(tmp_path):
    d = synthetic_dictionary()
    _step_round_trip(d, tmp_path)


# --- the reference dictionaries (skip where ../shared is absent) -------------------------------

def _step_round_trip(d, tmp_path):
    faces = [f for _, f in shapes.plate_faces(d)]
    edges = [e for _, e in shapes.rod_edges(d)]
    vertices = [v for _, v in shapes.response_vertices(d)]
    path = str(tmp_path / "model.step")
    Part.Compound(faces + edges + vertices).exportStep(path)
    warnings = []
    d2 = shapes.dictionary_from_document(path, warnings=warnings)
    assert warnings == []
    assert len(d2.plates) == len(d.plates)
    assert len(d2.rods) == len(d.rods)
    assert len(d2.response_points) == len(d.response_points)
    expected = sorted(d.plate_area(p) for p in d.plates.values() if not d.is_warped(p))
    found = sorted(d2.plate_area(p) for p in d2.plates.values() if not d2.is_warped(p))
    assert np.allclose(found, expected, rtol=AREA_RTOL)
    assert sum(len(p.openings) for p in d2.plates.values()) == d.counts()["openings"]
    warped = sorted(len(p.corners) for p in d.plates.values() if d.is_warped(p))
    assert sorted(len(p.corners) for p in d2.plates.values() if d2.is_warped(p)) == warped


def test_reference_round_trip(reference, close_docs):
    doc = shapes.build_document(reference)
    warnings = []
    d2 = shapes.dictionary_from_document(doc, warnings=warnings)
    assert warnings == []
    assert_same_dictionary(reference, d2)
    assert d2.counts()["webs"] == reference.counts()["webs"]


def test_reference_faces(reference):
    check_faces(reference)


def test_reference_warped_plates():
    d = formats.load(reference_path("W1"))
    warped = [p for p in d.plates.values() if d.is_warped(p)]
    assert len(warped) == 9
    for plate in warped:
        face = shapes.plate_face(d, plate)
        assert not isinstance(face.Surface, Part.Plane)
        assert not face.Surface.isPlanar(1e-6)
        corners = d.corner_array(plate)
        for corner in corners:
            assert face.distToShape(Part.Vertex(*corner))[0] < 1e-7
        # An exact bilinear patch passes through the mean of its corners.
        assert face.distToShape(Part.Vertex(*corners.mean(axis=0)))[0] < 1e-6


def test_reference_step_round_trip(reference, tmp_path):
    _step_round_trip(reference, tmp_path)
