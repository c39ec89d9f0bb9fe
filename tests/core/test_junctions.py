"""Web strips snapped together where webs of other strip heights meet (core.junctions)."""

import numpy as np

from conftest import two_webs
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
