"""Fine-mesh zones: the command line's text, both file formats, sizes from the plates, and what
the report counts in a zone (core.zones)."""

import json
import math

import numpy as np
import pytest

from freecad_shipmesh.core import dictionary as dm
from freecad_shipmesh.core import formats
from freecad_shipmesh.core import quality
from freecad_shipmesh.core import report
from freecad_shipmesh.core import zones
from freecad_shipmesh.core.mesh import ShellMesh
from freecad_shipmesh.core.zones import FineZone


# --- the command line ----------------------------------------------------------------------------


@pytest.mark.parametrize("text, zone", [
    ("100,200,-300", FineZone((100.0, 200.0, -300.0), 50.0, None)),
    ("1.5, 2, 3, 25", FineZone((1.5, 2.0, 3.0), 25.0, None)),
    ("0,0,0,t", FineZone((0.0, 0.0, 0.0), None, None)),
    ("0,0,0,T,400", FineZone((0.0, 0.0, 0.0), None, 400.0)),
    ("0,0,0,50,600", FineZone((0.0, 0.0, 0.0), 50.0, 600.0)),
    ("0,0,0,50,50", FineZone((0.0, 0.0, 0.0), 50.0, 50.0))])
def test_the_command_line_text_gives_the_zone_with_its_defaults(text, zone):
    assert zones.parse_cli(text) == zone


@pytest.mark.parametrize("text, message", [
    ("1,2", "1,2' is not X,Y,Z[,SIZE[,RADIUS]]: 2 values"),
    ("1,2,3,4,5,6", "6 values"),
    ("1,x,3", "Y 'x' is not a number"),
    ("1,2,3,thick", "SIZE 'thick' is not a number or \"t\""),
    ("1,2,3,50,t", "RADIUS 't' is not a number"),
    ("1,2,3,-5", "size -5 is not positive"),
    ("1,2,3,0", "size 0 is not positive"),
    ("1,2,3,50,20", "radius 20 is below the size 50"),
    ("1,2,3,t,-1", "radius -1 is not positive"),
    ("1,nan,3", "at (1, nan, 3) is not finite"),
    ("1,2,3,inf", "size inf is not finite"),
    ("", "1 value (3 to 5 expected)")])
def test_bad_command_line_text_says_what_is_wrong(text, message):
    with pytest.raises(ValueError) as caught:
        zones.parse_cli(text)
    assert message in str(caught.value)


# --- the file formats ----------------------------------------------------------------------------


def two_plates(thickness_b=12.0):
    """Plate A (x 0 to 1000, t 10) and plate B (x 2000 to 3000, t 12), both in z = 0."""
    d = dm.ElementDictionary(name="two")
    for k, (x, y) in enumerate([(0, 0), (1000, 0), (1000, 1000), (0, 1000), (2000, 0),
                                (3000, 0), (3000, 1000), (2000, 1000)]):
        d.points[str(k)] = np.array([x, y, 0.0])
    d.plates["A"] = dm.Plate("A", ["0", "1", "2", "3"], thickness=10.0)
    d.plates["B"] = dm.Plate("B", ["4", "5", "6", "7"], thickness=thickness_b)
    return d


ZONES = [FineZone((2500.0, 500.0, 0.0)),
         FineZone((2100.0, 100.0, 0.0), None, None, "toe B"),
         FineZone((500.0, 500.0, 0.0), None, 300.0),
         FineZone((900.0, 900.0, 0.0), 12.5, 130.0, "corner A")]


@pytest.mark.parametrize("native", [True, False])
def test_both_formats_keep_the_zones_exactly(native, tmp_path):
    d = two_plates()
    d.fine_zones = list(ZONES)
    path = tmp_path / "d.json"
    formats.dump(d, path, native=native)
    data = json.loads(path.read_text())
    key = "fine_zones" if native else "FineZones"
    assert data[key][1] == {"at": [2100.0, 100.0, 0.0], "size": "t", "name": "toe B"}
    assert data[key][0] == {"at": [2500.0, 500.0, 0.0], "size": 50.0}
    back = formats.load(path)
    assert back.fine_zones == ZONES
    formats.dump(back, tmp_path / "again.json", native=native)
    assert (tmp_path / "again.json").read_text() == path.read_text()


@pytest.mark.parametrize("native", [True, False])
def test_a_dictionary_without_zones_is_written_as_before(native):
    data = (formats.write_native if native else formats.write_reference)(two_plates())
    assert "fine_zones" not in data and "FineZones" not in data
    assert formats.loads(json.dumps(data)).fine_zones == []


def test_the_size_and_radius_may_be_left_out_and_are_read_as_the_defaults():
    text = json.dumps({"Points": {}, "FineZones": [{"at": [1, 2, 3]},
                                                   {"at": [4, 5, 6], "radius": 700}]})
    assert formats.loads(text).fine_zones == [FineZone((1.0, 2.0, 3.0), 50.0, None),
                                              FineZone((4.0, 5.0, 6.0), 50.0, 700.0)]


GOOD = '{"at": [1, 2, 3]}'


@pytest.mark.parametrize("entry, message", [
    ('{"at": [1, 2, 3], "size": -5}', "fine zone 2: size -5 is not positive"),
    ('{"at": [1, 2]}', "fine zone 2: at needs 3 numbers"),
    ('{"at": "here"}', "fine zone 2: at needs 3 numbers"),
    ('{"at": [1, "y", 3]}', "fine zone 2: at 'y' is not a number"),
    ('{"size": 50}', "fine zone 2: missing at"),
    ('{"at": [1, 2, 3], "size": 50, "radius": 20}', "fine zone 2: radius 20 is below the size"),
    ('{"at": [1, 2, 3], "size": "t", "radius": 0}', "fine zone 2: radius 0 is not positive"),
    ('{"at": [1, NaN, 3]}', "fine zone 2: at (1, nan, 3) is not finite"),
    ('{"at": [1, 2, 3], "size": Infinity}', "fine zone 2: size inf is not finite"),
    ('{"at": [1, 2, 3], "radius": -Infinity}', "fine zone 2: radius -inf is not finite"),
    ('{"at": [1, 2, 3], "size": 1e999}', "fine zone 2: size inf is not finite"),
    ('{"at": [1, 2, 3], "size": 1' + "0" * 400 + "}", "fine zone 2: size of 401 digits"),
    ('{"at": [1, 2, 3], "grading": 1.2}', "fine zone 2: unknown key 'grading'"),
    ('{"at": [1, 2, 3], "size": "thick"}', "fine zone 2: size 'thick' is not a number or \"t\""),
    ('{"at": [1, 2, 3], "size": true}', "fine zone 2: size True is not a number"),
    ('{"at": [1, 2, 3], "size": null}', "fine zone 2: size None is not a number"),
    ('{"at": [1, 2, 3], "name": 7}', "fine zone 2: name 7 is not a string"),
    ("[1, 2, 3]", "fine zone 2: expected an object"),
    ('{"at": [1, 2, 3], "size": 5, "size": 6}', "fine zone 2: duplicate key 'size'")])
@pytest.mark.parametrize("native", [True, False])
def test_a_bad_zone_is_refused_naming_it(entry, message, native):
    if native:
        text = '{"format": "freecad-shipmesh", "version": 1, "fine_zones": [%s, %s]}' % (
            GOOD, entry)
    else:
        text = '{"Points": {}, "FineZones": [%s, %s]}' % (GOOD, entry)
    with pytest.raises(dm.DictionaryError) as caught:
        formats.loads(text)
    assert message in str(caught.value)


@pytest.mark.parametrize("text, message", [
    ('{"Points": {}, "FineZones": {"at": [1, 2, 3]}}', "FineZones: expected a list of zones"),
    ('{"format": "freecad-shipmesh", "version": 1, "fine_zones": 5}',
     "fine_zones: expected a list of zones")])
def test_zones_not_in_a_list_are_refused(text, message):
    with pytest.raises(dm.DictionaryError, match=message):
        formats.loads(text)


# --- sizes and radii from the plates -------------------------------------------------------------


def test_resolving_gives_numbers_names_and_the_thickness_of_the_plate_at_the_point():
    got = zones.resolved(ZONES, two_plates())
    assert got == [FineZone((2500.0, 500.0, 0.0), 50.0, 500.0, "zone 1"),
                   FineZone((2100.0, 100.0, 0.0), 12.0, 120.0, "toe B"),
                   FineZone((500.0, 500.0, 0.0), 10.0, 300.0, "zone 3"),
                   FineZone((900.0, 900.0, 0.0), 12.5, 130.0, "corner A")]
    assert ZONES[1].size is None, "the zones given are left as they were"


def test_t_takes_the_nearest_plate_also_off_the_plate_and_the_thinner_where_two_are_as_near():
    d = two_plates()
    above_b = zones.resolved([FineZone((2500.0, 500.0, 200.0), None)], d)[0]
    assert (above_b.size, above_b.radius) == (12.0, 120.0)
    beside_b = zones.resolved([FineZone((1700.0, 500.0, 0.0), None)], d)[0]
    assert beside_b.size == 12.0  # 300 mm from B, 700 mm from A
    between = zones.resolved([FineZone((1500.0, 500.0, 0.0), None, 600.0)], d)[0]
    assert (between.size, between.radius) == (10.0, 600.0)


def test_plate_distances_are_3d_and_see_a_notch():
    d = two_plates()
    for k, (x, y) in enumerate([(0, 3000), (1000, 3000), (1000, 3500), (400, 3500),
                                (400, 4000), (0, 4000)]):
        d.points["L{}".format(k)] = np.array([x, y, 0.0])
    d.plates["L"] = dm.Plate("L", ["L{}".format(k) for k in range(6)], thickness=8.0)
    ids, distances = zones.plate_distances(d, (700.0, 3800.0, 40.0))  # above the L's notch
    got = dict(zip(ids, distances))
    assert got["L"] == pytest.approx(math.hypot(300.0, 40.0))
    assert got["A"] == pytest.approx(math.hypot(2800.0, 40.0))
    assert got["B"] == pytest.approx(math.sqrt(1300.0**2 + 2800.0**2 + 40.0**2))
    _, on_l = zones.plate_distances(d, (200.0, 3900.0, -25.0))
    assert dict(zip(ids, on_l))["L"] == pytest.approx(25.0)


@pytest.mark.parametrize("zone, message", [
    (FineZone((500.0, 500.0, 5000.0), None),
     "fine zone 1: no plate within 500 mm of (500, 500, 5000) (the nearest, plate A, is "
     "5000.0 mm away)"),
    (FineZone((500.0, 500.0, 801.0), 80.0, name="far"),
     "fine zone 1 (far): no plate within 800 mm"),
    (FineZone((500.0, 500.0, 0.0), None, 8.0), "fine zone 1: radius 8 is below the size t = 10"),
    (FineZone((500.0, 500.0), 50.0), "fine zone 1: at needs 3 numbers"),
    (FineZone((500.0, 500.0, 0.0), -1.0), "fine zone 1: size -1 is not positive")])
def test_a_zone_that_cannot_be_resolved_is_refused_naming_it(zone, message):
    with pytest.raises(dm.DictionaryError) as caught:
        zones.resolved([zone], two_plates())
    assert message in str(caught.value)


def test_t_on_a_plate_without_thickness_is_refused_and_every_bad_zone_is_named():
    d = two_plates(thickness_b=None)
    with pytest.raises(dm.DictionaryError) as caught:
        zones.resolved([FineZone((0.0, 0.0, 0.0), None), FineZone((2500.0, 500.0, 0.0), None),
                        FineZone((0.0, 0.0, 9000.0))], d)
    assert caught.value.problems == [
        'fine zone 2: size "t", but plate B at (2500, 500, 0) has no thickness; give the size '
        "in mm",
        "fine zone 3: no plate within 500 mm of (0, 0, 9000) (the nearest, plate A, is 9000.0 "
        "mm away)"]


# --- the mesh in a zone --------------------------------------------------------------------------


def grid_and_triangle():
    """A 10 x 10 grid of 50 mm quads (x, y from 0 to 500, z = 0) and a triangle standing on the
    line y = 250: base 100 mm from x = 200 to 300, apex 50 mm up (edges 100, 70.7, 70.7)."""
    x, y = np.meshgrid(np.arange(11) * 50.0, np.arange(11) * 50.0, indexing="ij")
    nodes = np.stack([x.ravel(), y.ravel(), np.zeros(121)], axis=1)
    i, j = np.meshgrid(np.arange(10), np.arange(10), indexing="ij")
    n00 = (i * 11 + j).ravel()
    quads = np.stack([n00, n00 + 11, n00 + 12, n00 + 1], axis=1)
    nodes = np.vstack([nodes, [[250.0, 250.0, 50.0]]])
    triangles = np.array([[4 * 11 + 5, 6 * 11 + 5, 121]])
    return ShellMesh(nodes=nodes, quads=quads, triangles=triangles, beams=np.zeros((0, 2)),
                     quad_plate=np.zeros(100), triangle_plate=[1], beam_rod=[],
                     plate_ids=["deck", "web"], plate_kind=["plate", "web"],
                     plate_thickness=[10.0, 8.0], rod_ids=[], rod_kind=[])


def test_zone_rows_count_the_elements_within_the_radius():
    mesh = grid_and_triangle()
    resolved = [FineZone((250.0, 250.0, 0.0), 50.0, 200.0, "centre"),
                FineZone((100.0, 100.0, 0.0), 25.0, 60.0, "node")]
    for element_quality in (None, quality.element_quality(mesh)):
        centre, node = zones.zone_rows(mesh, resolved, element_quality)
        # quad centres at 25 + 50 i: 13 pairs of offsets (25..175) within 200, in 4 quadrants
        assert centre == {"name": "centre", "at": [250.0, 250.0, 0.0], "size": 50.0,
                          "radius": 200.0, "elements": 53, "quads": 52, "triangles": 1,
                          "edge_min": 50.0, "edge_max": 100.0,
                          "share_60_120": pytest.approx(100.0 * 52 / 53),
                          "area": pytest.approx(53 * 2500.0), "needs": 53}
        assert (node["elements"], node["quads"], node["triangles"]) == (4, 4, 0)
        assert (node["edge_min"], node["edge_max"], node["share_60_120"]) == (50.0, 50.0, 100.0)
        assert node["needs"] == 16  # 4 x 50 x 50 mm2 over 25 x 25


def quad_with_angles(at_a, at_b, d, c, x0):
    """The quad A B C D with A = (x0, 0, 0), B 50 mm along x, the corner angles ``at_a`` and
    ``at_b`` (degrees) and the sides AD = d, BC = c."""
    a, b = math.radians(at_a), math.radians(180.0 - at_b)
    return [[x0, 0, 0], [x0 + 50.0, 0, 0], [x0 + 50.0 + c * math.cos(b), c * math.sin(b), 0],
            [x0 + d * math.cos(a), d * math.sin(a), 0]]


def test_zone_rows_hold_60_and_120_degrees_and_refuse_59_and_121():
    quads = [quad_with_angles(60.0, 120.0, 50.0, 50.0, 0.0),  # a rhombus: 60, 120, 60, 120
             quad_with_angles(59.0, 120.0, 50.0, 45.0, 100.0),  # 59, 120, 64.8, 116.2
             quad_with_angles(121.0, 80.0, 50.0, 50.0, 200.0)]  # 121, 80, 94.6, 64.4
    nodes = np.array(sum(quads, []), dtype=float)
    mesh = ShellMesh(nodes=nodes, quads=np.arange(12).reshape(3, 4), triangles=np.zeros((0, 3)),
                     beams=np.zeros((0, 2)), quad_plate=[0, 0, 0], triangle_plate=[],
                     beam_rod=[], plate_ids=["p"], plate_kind=["plate"], plate_thickness=[10.0],
                     rod_ids=[], rod_kind=[])
    angles = quality.quad_metrics(mesh.nodes, mesh.quads)[0]
    assert angles.min(axis=1) == pytest.approx([60.0, 59.0, 64.4], abs=0.1)
    assert angles.max(axis=1) == pytest.approx([120.0, 120.0, 121.0], abs=0.1)
    every, first = zones.zone_rows(mesh, [FineZone((150.0, 20.0, 0.0), 50.0, 300.0),
                                          FineZone((40.0, 20.0, 0.0), 50.0, 30.0)])
    assert (every["elements"], every["share_60_120"]) == (3, pytest.approx(100.0 / 3))
    assert (first["elements"], first["share_60_120"], first["name"]) == (1, 100.0, "zone 2")


def test_a_zone_with_no_element_reports_none_and_unresolved_zones_are_refused():
    mesh = grid_and_triangle()
    row, = zones.zone_rows(mesh, [FineZone((5000.0, 0.0, 0.0), 50.0, 100.0)])
    assert (row["elements"], row["edge_min"], row["share_60_120"], row["needs"]) == (
        0, None, None, 0)
    with pytest.raises(ValueError, match="fine zone 1: not resolved"):
        zones.zone_rows(mesh, [FineZone((0.0, 0.0, 0.0), None)])


def test_the_report_carries_the_zones_in_json_and_html(tmp_path):
    mesh = grid_and_triangle()
    elements = quality.element_quality(mesh)
    rows = zones.zone_rows(mesh, [FineZone((250.0, 250.0, 0.0), 50.0, 200.0, "toe <1>")],
                           elements)
    data = report.write_report_json(tmp_path / "report.json", quality.summary(mesh, elements),
                                    extra={"fine_zones": rows})
    assert json.loads((tmp_path / "report.json").read_text())["fine_zones"] == data[
        "fine_zones"]
    assert data["fine_zones"][0]["elements"] == 53
    report.write_report_html(tmp_path / "report.html", mesh, elements, render=False,
                             extra={"fine_zones": rows})
    page = (tmp_path / "report.html").read_text()
    assert "<h2>Fine-mesh zones</h2>" in page
    assert "toe &lt;1&gt;" in page and "50.0 to 100.0" in page and "98.1" in page
    report.write_report_html(tmp_path / "plain.html", mesh, elements, render=False)
    assert "Fine-mesh zones" not in (tmp_path / "plain.html").read_text()


def test_the_run_estimate_counts_each_zone_so_a_tiny_zone_is_refused_before_meshing():
    """core.bounds: a zone adds (2 radius / size)^2 per plate meeting its cube, twice."""
    from freecad_shipmesh.core import bounds
    from freecad_shipmesh.core.options import MeshOptions

    d = two_plates()
    options = MeshOptions()
    without, parts = bounds.estimate_elements(d, options)
    assert "fine_zones" not in parts
    d.fine_zones = [FineZone(at=(500.0, 500.0, 0.0), size=50.0, radius=200.0)]
    with_zone, parts = bounds.estimate_elements(d, options)
    plates = parts["fine_zones"] / (2 * (400.0 / 50.0) ** 2)
    assert plates == int(plates) and 1 <= plates <= len(d.plates)
    assert with_zone == without + parts["fine_zones"]
    d.fine_zones = [FineZone(at=(500.0, 500.0, 0.0), size=0.5, radius=5000.0)]
    with pytest.raises(Exception, match="fine-mesh zones"):
        bounds.check(d, MeshOptions(max_elements=1_000_000), available=1e15)
