"""Web strips snapped together where webs of other strip heights meet (core.junctions)."""

import numpy as np

from conftest import two_webs
from freecad_shipmesh.core import dictionary as dm
from freecad_shipmesh.core import junctions


def test_strip_corners_near_another_webs_strip_lines_move_onto_them():
    d = two_webs()
    before = {k: v.copy() for k, v in d.points.items()}
    snapped, moves = junctions.snap_strip_corners(d, 0.35)
    assert sorted(m["by"] for m in moves) == [12.5, 25.0, 37.5]
    for k, v in before.items():  # the user's dictionary is untouched
        assert np.array_equal(d.points[k], v)
    for a, b in (("a0_1", "b0_1"), ("a0_2", "b0_2"), ("a0_3", "b0_3")):
        assert np.allclose(snapped.points[a], snapped.points[b]), (a, b)
    moved = {m["point"] for m in moves}
    assert "a0_3" in moved  # 37.5 mm: more than 0.35 of B's 100 mm strips, so A's corner moves
    for q in moved:  # along its own web's end: still on the line x = y = 0
        assert np.allclose(snapped.points[q][:2], 0.0)
    for p in snapped.plates.values():  # every strip still a plane quad
        xyz = snapped.corner_array(p)
        n = np.cross(xyz[1] - xyz[0], xyz[3] - xyz[0])
        assert abs((xyz[2] - xyz[0]) @ n) < 1e-6 * np.linalg.norm(n) * 2000.0


def test_a_smaller_fraction_moves_only_the_nearer_corners():
    _, moves = junctions.snap_strip_corners(two_webs(), 0.2)
    assert sorted(m["by"] for m in moves) == [12.5]


def test_a_corner_a_rod_ends_on_stays():
    d = two_webs(rod_on="a0_1")
    snapped, moves = junctions.snap_strip_corners(d, 0.35)
    assert np.array_equal(snapped.points["a0_1"], d.points["a0_1"])
    assert np.allclose(snapped.points["b0_1"], d.points["a0_1"])  # the other web's moves
    assert "b0_1" in {m["point"] for m in moves}


def test_off_leaves_the_dictionary_as_it_is():
    d = two_webs()
    assert junctions.snap_strip_corners(d, 0.0) == (d, [])


def _web_on_a_plate(strips):
    """Web A (x from 0 to 2000, y = 0) 400 mm high, given as 4 strips of 100 mm or whole,
    ending on plate B (the plane x = 0, y from -1000 to 1000) 315 mm high: B's lower edge
    crosses A's end 15 mm below A's lowest strip line."""
    d = dm.ElementDictionary(name="web on a plate")
    levels = [0.0, -100.0, -200.0, -300.0, -400.0] if strips else [0.0, -400.0]
    for k, z in enumerate(levels):
        d.points["a0_%d" % k] = np.array([0.0, 0.0, z])
        d.points["a1_%d" % k] = np.array([2000.0, 0.0, z])
    for k in range(len(levels) - 1):
        d.plates["A%d" % k] = dm.Plate("A%d" % k, ["a0_%d" % k, "a1_%d" % k, "a1_%d" % (k + 1),
                                                   "a0_%d" % (k + 1)], kind="web",
                                       strip_of="" if strips else None)
    for name, xyz in (("b0", (0, -1000, 0)), ("b1", (0, 1000, 0)), ("b2", (0, 1000, -315)),
                      ("b3", (0, -1000, -315))):
        d.points[name] = np.array(xyz, dtype=float)
    d.plates["B"] = dm.Plate("B", ["b0", "b1", "b2", "b3"], kind="plate")
    return d


def test_a_strip_corner_near_a_plate_s_edge_crossing_its_end_moves_onto_it():
    """Not only another web's strip lines: B's edge, 15 mm from A's strip corner at its end,
    takes the corner (one repair naming B); A's far end and its other corners stay."""
    d = _web_on_a_plate(strips=True)
    snapped, moves = junctions.snap_strip_corners(d, 0.35)
    assert [(m["point"], m["by"], m["onto"], m["strips"]) for m in moves] == [
        ("a0_3", 15.0, ["B"], ["A2", "A3"])]
    assert np.allclose(snapped.points["a0_3"], [0.0, 0.0, -315.0])
    for k, v in d.points.items():
        if k != "a0_3":
            assert np.array_equal(snapped.points[k], v), k


def test_the_snap_targets_are_strip_lines_and_the_plates_sides():
    """snap_targets: the strip lines (3 of A's), then every side of every plane plate once per
    plate, with its normal; a strip a web given whole covers gives none (the refinement draws
    and snaps that web's lines)."""
    a, b, normal = junctions.snap_targets(_web_on_a_plate(strips=True))
    assert len(a) == 3 + (4 * 4 - 2 * 3) + 4  # A's strips share 3 sides, met as strip lines
    assert np.allclose(np.abs(normal[-4:]), [1.0, 0.0, 0.0])
    d = _web_on_a_plate(strips=True)
    d.points["w0"], d.points["w1"] = np.array([0.0, 0, 0]), np.array([2000.0, 0, 0])
    d.points["w2"], d.points["w3"] = np.array([2000.0, 0, -400]), np.array([0.0, 0, -400])
    d.plates["W"] = dm.Plate("W", ["w0", "w1", "w2", "w3"], kind="web")
    assert len(junctions.snap_targets(d)[0]) == 4 + 4  # W and B; A's strips are W's
