"""Fine-mesh zones through the real pipeline (core.zone_boxes, app.refine.fine_zone_lines,
core.mesher.fine_zone_sizes): the zone is quads of its size, the transition grades, the rest
of the mesh stays as it was, on a hand-built deck, a corpus model's bracket toe and G1."""

import io

import numpy as np
import pytest

from freecad_shipmesh.app import pipeline
from freecad_shipmesh.core import corpus
from freecad_shipmesh.core import formats
from freecad_shipmesh.core import quality
from freecad_shipmesh.core import zones
from freecad_shipmesh.core.dictionary import ElementDictionary
from freecad_shipmesh.core.dictionary import ParametricOpening
from freecad_shipmesh.core.dictionary import Plate
from freecad_shipmesh.core.dictionary import Rod
from freecad_shipmesh.core.options import MeshOptions
from freecad_shipmesh.core.zones import FineZone
from conftest import reference_path


def deck_with_opening():
    """A 4 x 3 m deck, 10 mm, with two longitudinals and a 1000 x 600 mm opening with sharp
    corners (r = 0) between them; the corner (1500, 1200) is the hot spot."""
    d = ElementDictionary(name="deck with opening")
    for name, xyz in {"1": (0, 0, 0), "2": (4000, 0, 0), "3": (4000, 3000, 0),
                      "4": (0, 3000, 0), "5": (0, 750, 0), "6": (4000, 750, 0),
                      "7": (0, 2250, 0), "8": (4000, 2250, 0)}.items():
        d.points[name] = np.array(xyz, dtype=float)
    d.plates["deck"] = Plate("deck", ["1", "2", "3", "4"], thickness=10.0, openings=[
        ParametricOpening(x=2000.0, y=1500.0, a=1000.0, b=600.0, r=0.0)])
    d.rods["L1"] = Rod("L1", ("5", "6"))
    d.rods["L2"] = Rod("L2", ("7", "8"))
    d.hints.min_size, d.hints.max_size = 150.0, 250.0
    return d


def mesh_of(d, *zone_list):
    d.fine_zones = list(zone_list)
    progress = pipeline.Progress(stream=io.StringIO())
    mesh, result, refined = pipeline.mesh_dictionary(d, MeshOptions(render=False), progress)
    return mesh, result, refined


def near(mesh, at, radius):
    """(quad centroid mask, triangle centroid mask) of elements within radius of at."""
    at = np.asarray(at, dtype=float)
    return tuple(np.linalg.norm(mesh.nodes[conn].mean(axis=1) - at, axis=1) <= radius
                 for conn in (mesh.quads, mesh.triangles))


def angles_and_edges(mesh, quads):
    angle, length, _, _ = quality.quad_metrics(mesh.nodes, mesh.quads[quads])
    return angle, length


def assert_zone_holds(mesh, result, at, size, radius):
    """The issue's acceptance: within radius - size of the point, only quads, none longer
    than 1.15 sizes, 95 % with every angle within 60 to 120 degrees; every check passes."""
    quads, triangles = near(mesh, at, radius - size)
    assert np.count_nonzero(triangles) == 0
    assert np.count_nonzero(quads) >= 0.5 * np.pi * (radius - size) ** 2 / size ** 2
    angle, length = angles_and_edges(mesh, quads)
    assert length.max() <= 1.15 * size
    square = np.all((angle >= 60.0) & (angle <= 120.0), axis=1)
    assert np.mean(square) >= 0.95
    assert all(check["passed"] for check in result["checks"].values())


@pytest.fixture(scope="module")
def deck_meshes():
    base = mesh_of(deck_with_opening())
    zoned = mesh_of(deck_with_opening(), FineZone(at=(1500.0, 1200.0, 0.0), size=50.0,
                                                  radius=400.0))
    return base, zoned


def test_the_zone_at_an_opening_corner_is_square_quads_of_its_size(deck_meshes):
    _, (mesh, result, refined) = deck_meshes
    assert_zone_holds(mesh, result, (1500.0, 1200.0, 0.0), 50.0, 400.0)
    rules = result["mesher"]["face_rules"]["faces"]
    assert rules.get("zone transition", 0) >= 2  # the faces round the box are graded free
    assert result["mesher"]["curve_sizes"].get("zone", 0) >= 8
    box = refined.fine_zones[0]
    assert box.inner == ((1100.0, 800.0, -400.0), (1900.0, 1600.0, 400.0))


def test_the_rest_of_the_deck_keeps_its_mesh(deck_meshes):
    """Beyond the transition box the mesh is the coarse one: about as many elements as
    without the zone (the faces there are the same rectangles, cut once more at most)."""
    (base, _, _), (mesh, _, refined) = deck_meshes
    lo, hi = (np.asarray(b) for b in refined.fine_zones[0].outer)

    def outside(m):
        c = m.nodes[m.quads].mean(axis=1)
        return int(np.count_nonzero(~np.all((c >= lo) & (c <= hi), axis=1)))

    assert abs(outside(mesh) - outside(base)) <= 0.1 * outside(base)


def test_the_zone_adds_about_what_it_needs(deck_meshes):
    """The report's rows say what the zone costs; the run adds no more than 1.5 times that."""
    (base, _, _), (mesh, _, refined) = deck_meshes
    d = deck_with_opening()
    d.fine_zones = [FineZone(at=(1500.0, 1200.0, 0.0), size=50.0, radius=400.0)]
    row, = zones.zone_rows(mesh, zones.resolved(d.fine_zones, d), boxes=refined.fine_zones)
    added = (len(mesh.quads) + len(mesh.triangles)) - (len(base.quads) + len(base.triangles))
    assert row["transition"]["added"] > 0
    assert 0 < added <= 1.5 * row["transition"]["added"]
    assert row["triangles"] == 0 and row["share_60_120"] >= 95.0


def test_sizes_grade_out_of_the_zone(deck_meshes):
    """Along the longitudinal through the transition (50 mm below the zone's box), successive
    beam elements differ by ZONE_GRADING-ish steps: never more than 1.5 (the class transition
    rule)."""
    _, (mesh, _, _) = deck_meshes
    xyz = mesh.nodes[mesh.beams]
    on_l1 = np.all(np.abs(xyz[:, :, 1] - 750.0) < 1e-6, axis=1)
    ends = np.sort(xyz[on_l1][:, :, 0], axis=1)
    order = np.argsort(ends[:, 0])
    lengths = np.diff(ends[order], axis=1).ravel()
    ratio = np.maximum(lengths[1:] / lengths[:-1], lengths[:-1] / lengths[1:])
    assert lengths.min() <= 1.5 * 50.0
    assert ratio.max() <= 1.5


def test_a_zone_at_a_bracket_toe_refines_the_bracket_the_web_and_the_plating():
    """Corpus model 0: bracket 45 (a triangle joining a web to a frame) has its toe at
    (3000, 6620, -445); the zone there reaches every plate meeting there."""
    d = corpus.model(0, plates=60)
    bracket = d.plates["45"]
    toe = d.points[bracket.corners[1]]
    assert np.allclose(toe, (3000.0, 6620.0, -445.0))
    mesh, result, _ = mesh_of(d, FineZone(at=tuple(toe), size=50.0, radius=500.0))
    quads, _ = near(mesh, toe, 450.0)
    kinds = {}
    _, length = angles_and_edges(mesh, quads)
    for plate, edges in zip(mesh.quad_plate[quads], length):
        kinds.setdefault(mesh.plate_kind[plate], []).append(edges.max())
    assert {"plate", "web", "flange"} <= set(kinds)
    assert any(len(d.plates[mesh.plate_ids[p]].corners) == 3 for p in mesh.quad_plate[quads])
    for kind, edges in kinds.items():
        assert np.median(edges) <= 1.15 * 50.0, kind
    assert all(check["passed"] for check in result["checks"].values())


def test_g1_with_the_issues_zone():
    """G1 with --fine-zone 750,5250,0,50,500 (the corner of the deck's rectangular
    opening): the issue's acceptance, and lambda >= 97 over the whole model."""
    d = formats.load(reference_path("G1"))
    mesh, result, _ = mesh_of(d, FineZone(at=(750.0, 5250.0, 0.0), size=50.0, radius=500.0))
    assert_zone_holds(mesh, result, (750.0, 5250.0, 0.0), 50.0, 500.0)
    assert result["summary"]["lambda"] >= 97.0


def test_a_zone_on_a_warped_plate_is_meshed_on_its_field_without_cutting_it():
    """A warped plate is not cut along the zone's box (its sections would be splines, which
    cost the fuzzy fuse ten times its time); its face is meshed free on the zone's field."""
    d = ElementDictionary(name="warped plate")
    for name, xyz in {"1": (0, 0, 0), "2": (2000, 0, 0), "3": (2000, 1000, 150),
                      "4": (0, 1000, 0)}.items():
        d.points[name] = np.array(xyz, dtype=float)
    d.plates["W"] = Plate("W", ["1", "2", "3", "4"], thickness=10.0)
    d.hints.min_size, d.hints.max_size = 150.0, 250.0
    assert d.is_warped(d.plates["W"])
    at = (1000.0, 500.0, 37.5)  # on the bilinear surface: z = 150 u v
    mesh, result, refined = mesh_of(d, FineZone(at=at, size=50.0, radius=300.0))
    assert refined.report["faces"] == 1  # not cut
    assert result["mesher"]["face_rules"]["faces"] == {"zone transition": 1}
    quads, _ = near(mesh, at, 250.0)
    _, length = angles_and_edges(mesh, quads)
    assert np.count_nonzero(quads) >= 50
    assert np.median(length.max(axis=1)) <= 1.15 * 50.0 and length.max() <= 1.6 * 50.0
    assert all(check["passed"] for check in result["checks"].values())


def test_w1_warped_faces_in_a_zone_take_the_zones_size():
    """W1, a zone where warped plates meet skewed ones (4000, 3600, 8400): the warped faces
    through it are meshed with Frontal-Delaunay, since Frontal-Delaunay for Quads laid no node
    inside one of them on the field (50 x 427 mm quads). Skewed plates are cut along the
    axis-aligned box into polygons, meshed free: edges up to 1.4 sizes, some triangles."""
    d = formats.load(reference_path("W1"))
    at = (4000.0, 3600.0, 8400.0)
    mesh, result, _ = mesh_of(d, FineZone(at=at, size=50.0, radius=500.0))
    quads, _ = near(mesh, at, 450.0)
    _, length = angles_and_edges(mesh, quads)
    assert length.max() <= 1.6 * 50.0
    assert np.median(length.max(axis=1)) <= 1.15 * 50.0
    assert all(check["passed"] for check in result["checks"].values())
