"""The ring layout round web openings (core.rings): boxes and diagonals in the web frame, checked
against the geometry they must have (45 degree diagonals meeting the outline near square, box
sides on lines or clear of them). No FreeCAD, no Gmsh."""

import math

import pytest

from freecad_shipmesh.core import rings

WEB = (0.0, 2800.0, 0.0, 600.0)  # the bundled sample's web: 2800 x 600, 4 strips of 150
LEVELS = [150.0, 300.0, 450.0]
STRIP = 150.0
TOL = 1e-6


def circle(cu, r=120.0, cv=300.0):
    return rings.RingOpening(cu, cv, 0.0, 0.0, r)


def on_outline(opening, point):
    """Distance from `point` to the opening's outline (a rounded rectangle)."""
    du = max(abs(point[0] - opening.cu) - opening.ia, 0.0)
    dv = max(abs(point[1] - opening.cv) - opening.ib, 0.0)
    return abs(math.hypot(du, dv) - opening.r)


def test_a_centred_hole_takes_the_two_inner_strips_as_its_box():
    """The sample's 240 mm hole leaves 30 mm to its strip lines (0.2 strip widths): they bound
    its box, which stands off the hole by as much on its sides, so the diagonals pass the
    circle's centre; the middle strip line stops at the box."""
    (ring,) = rings.layout([circle(1050.0)], WEB, LEVELS, [], STRIP, TOL)
    assert ring.box == pytest.approx((900.0, 1200.0, 150.0, 450.0))
    assert ring.depth == pytest.approx(30.0)
    assert rings.cut_levels([ring], LEVELS, TOL) == {300.0: [pytest.approx((900.0, 1200.0))]}
    lines = rings.box_lines([ring], WEB, LEVELS, TOL)
    assert sorted(role for role, _ in lines) == ["ring"] * 4 + ["virtual"] * 2


def test_a_strip_line_too_near_gives_way_to_the_next():
    hole = circle(1050.0, r=140.0)  # 10 mm to the lines at 150 and 450: the web's edges
    (ring,) = rings.layout([hole], WEB, LEVELS, [], STRIP, TOL)
    assert ring.box[2:] == pytest.approx((0.0, 600.0))
    assert set(rings.cut_levels([ring], LEVELS, TOL)) == set(LEVELS)


@pytest.mark.parametrize("opening", [
    rings.RingOpening(1050.0, 300.0, 0.0, 0.0, 120.0),  # circle
    rings.RingOpening(1050.0, 300.0, 55.0, 0.0, 120.0),  # slot along the web
    rings.RingOpening(1050.0, 300.0, 0.0, 40.0, 100.0),  # upright slot
    rings.RingOpening(1050.0, 300.0, 115.0, 60.0, 60.0),  # rounded rectangle
])
def test_every_diagonal_halves_its_box_corner_and_meets_the_outline(opening):
    (ring,) = rings.layout([opening], WEB, LEVELS, [], STRIP, TOL)
    for (ku, kv), (pu, pv) in ring.diagonals:
        assert abs(abs(ku - pu) - abs(kv - pv)) < 1e-9  # 45 degrees: both corner elements conform
        assert on_outline(opening, (pu, pv)) < 1e-9
        assert (pu - opening.cu) * (ku - opening.cu) > 0  # on the corner it faces
        assert (pv - opening.cv) * (kv - opening.cv) > 0


def test_neighbours_too_close_for_two_boxes_share_a_side_midway():
    a, b = circle(1000.0), circle(1300.0)  # 60 mm between the holes, 30 mm to the lines
    ra, rb = rings.layout([a, b], WEB, LEVELS, [], STRIP, TOL)
    assert ra.box[1] == pytest.approx(1150.0) and rb.box[0] == pytest.approx(1150.0)
    lines = rings.box_lines([ra, rb], WEB, LEVELS, TOL)
    assert sum(role == "virtual" for role, _ in lines) == 3  # the shared side once


def test_a_box_side_near_a_web_end_goes_onto_it():
    (ring,) = rings.layout([circle(160.0)], WEB, LEVELS, [], STRIP, TOL)  # 40 mm room
    assert ring.box[0] == pytest.approx(WEB[0])
    (ring,) = rings.layout([circle(300.0)], WEB, LEVELS, [], STRIP, TOL)  # 180 mm room
    assert ring.box[0] - WEB[0] >= rings.RING_MARGIN * STRIP


def test_boxes_too_narrow_for_their_height_take_no_ring():
    """10 mm between two 280 mm holes 10 mm from the lines: boxes 5 mm wide beside the hole
    and 160 mm above it meet the circles far off square (MAX_INCIDENCE 35)."""
    big = [circle(1000.0, r=140.0), circle(1290.0, r=140.0)]
    assert rings.layout(big, WEB, LEVELS, [], STRIP, TOL) is None


def test_points_on_the_box_edge_are_harmless_and_beside_it_the_box_makes_room():
    # a stiffener ending on the web's top edge over the hole (the box's top is a strip line
    # at 450 here, the point at 600 outside), and one on the strip line itself
    (ring,) = rings.layout([circle(1050.0)], WEB, LEVELS, [(1050.0, 600.0), (1000.0, 450.0)],
                           STRIP, TOL)
    assert ring.box == pytest.approx((900.0, 1200.0, 150.0, 450.0))
    # a plate meeting the web 40 mm beside the hole: the box's side goes onto it; 20 mm
    # (less than RING_MIN_DEPTH strip widths) leaves no room for a ring
    (ring,) = rings.layout([circle(1050.0)], WEB, LEVELS, [(1210.0, 300.0)], STRIP, TOL)
    assert ring.box[1] == pytest.approx(1210.0)
    assert rings.layout([circle(1050.0)], WEB, LEVELS, [(1190.0, 300.0)], STRIP, TOL) is None


def test_a_hole_crossed_by_a_plate_or_at_the_web_edge_takes_no_ring():
    assert rings.layout([circle(1050.0)], WEB, LEVELS, [(1050.0, 440.0)], STRIP, TOL) is None
    # a stiffener ending 60 mm over a hole whose box would reach the web's edge: its top
    (ring,) = rings.layout([circle(1050.0, r=140.0)], WEB, LEVELS, [(1000.0, 500.0)], STRIP, TOL)
    assert ring.box[3] == pytest.approx(500.0)
    assert rings.layout([circle(1050.0, cv=130.0)], WEB, LEVELS, [], STRIP, TOL) is None
    assert rings.layout([circle(1050.0), None], WEB, LEVELS, [], STRIP, TOL) is None


def test_a_rectangle_takes_a_ring_only_where_its_corners_meet_the_diagonals():
    square = rings.RingOpening(1050.0, 300.0, 100.0, 100.0, 0.0)  # 50 mm to both lines
    (ring,) = rings.layout([square], WEB, LEVELS, [], STRIP, TOL)
    assert [p for _, p in ring.diagonals][2] == pytest.approx((1150.0, 400.0))
    wide = rings.RingOpening(1050.0, 300.0, 200.0, 90.0, 0.0)
    ring = rings.layout([wide], WEB, LEVELS, [], STRIP, TOL)
    assert ring is None or all(on_outline(wide, p) < 1e-9 for _, p in ring[0].diagonals)


def test_a_rotated_opening_is_not_aligned_but_a_circle_always_is():
    assert rings.ring_opening((0.0, 0.0), (math.cos(0.3), math.sin(0.3)), 100.0, 0.0, 50.0) is None
    assert rings.ring_opening((0.0, 0.0), (math.cos(0.3), math.sin(0.3)), 0.0, 0.0, 50.0)
    upright = rings.ring_opening((5.0, 7.0), (0.0, 1.0), 100.0, 0.0, 50.0)
    assert (upright.ia, upright.ib) == (0.0, 50.0)


def outline_points(opening, count=64, angle=0.0):
    """Points along a rounded rectangle's outline (rotated by `angle` about its centre)."""
    pts = []
    for k in range(count):
        t = 2.0 * math.pi * k / count
        x, y = math.cos(t), math.sin(t)  # a direction; its point on the outline:
        qx, qy = math.copysign(opening.ia, x), math.copysign(opening.ib, y)
        px, py = qx + opening.r * x, qy + opening.r * y
        c, s = math.cos(angle), math.sin(angle)
        pts.append((opening.cu + c * px - s * py, opening.cv + s * px + c * py))
    return pts


@pytest.mark.parametrize("shape", [
    rings.RingOpening(1050.0, 300.0, 0.0, 0.0, 120.0),
    rings.RingOpening(1050.0, 300.0, 55.0, 0.0, 120.0),
    rings.RingOpening(1050.0, 300.0, 115.0, 60.0, 60.0),
    rings.RingOpening(1050.0, 300.0, 150.0, 100.0, 0.0),
])
def test_a_freecad_hole_is_fitted_as_the_rounded_rectangle_it_is(shape):
    radii = [shape.r] * 4 if shape.r else []
    fitted = rings.fitted_opening(outline_points(shape), radii, 1e-6)
    assert fitted == pytest.approx(shape)


def test_a_rotated_slot_or_an_odd_hole_is_not_fitted():
    slot = rings.RingOpening(1050.0, 300.0, 55.0, 0.0, 120.0)
    assert rings.fitted_opening(outline_points(slot, angle=0.3), [120.0, 120.0], 1e-3) is None
    assert rings.fitted_opening(outline_points(slot), [120.0, 90.0], 1e-3) is None
    triangle = [(0.0, 0.0), (100.0, 0.0), (50.0, 80.0), (25.0, 40.0)]
    assert rings.fitted_opening(triangle, [], 1e-3) is None
