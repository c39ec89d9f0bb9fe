"""The ring layout round web openings (core.rings): boxes, depths and diagonals in the web frame,
checked against the geometry they must have (45 degree diagonals meeting the outline square,
box sides on lines or clear of them). No FreeCAD, no Gmsh."""

import math

import pytest

from freecad_shipmesh.core import rings

WEB = (0.0, 2800.0, 0.0, 600.0)  # the bundled sample's web: 2800 x 600, 4 strips of 150
LEVELS = [150.0, 300.0, 450.0]
STRIP = 150.0
TOL = 1e-6


def circle(cu, r=120.0, cv=300.0):
    return rings.RingOpening(cu, cv, 0.0, 0.0, r)


def test_a_centred_hole_takes_the_two_inner_strips_as_its_box():
    (ring,) = rings.layout([circle(1050.0)], WEB, LEVELS, [], STRIP, TOL)
    assert ring.depth == pytest.approx(30.0)
    assert ring.box == pytest.approx((900.0, 1200.0, 150.0, 450.0))


@pytest.mark.parametrize("opening", [
    rings.RingOpening(1050.0, 300.0, 0.0, 0.0, 120.0),  # circle
    rings.RingOpening(1050.0, 300.0, 55.0, 0.0, 120.0),  # slot along the web
    rings.RingOpening(1050.0, 300.0, 0.0, 40.0, 60.0),  # upright slot
    rings.RingOpening(1050.0, 300.0, 115.0, 60.0, 60.0),  # rounded rectangle
    rings.RingOpening(1050.0, 300.0, 150.0, 100.0, 0.0),  # rectangle
])
def test_every_diagonal_halves_its_box_corner_and_meets_the_outline_square(opening):
    (ring,) = rings.layout([opening], WEB, LEVELS, [], STRIP, TOL)
    for (ku, kv), (pu, pv) in ring.diagonals():
        assert abs(abs(ku - pu) - abs(kv - pv)) < 1e-9  # 45 degrees: both corner elements conform
        # on the outline: the corner arc's centre is on the diagonal, at r from its end
        su, sv = math.copysign(1.0, pu - opening.cu), math.copysign(1.0, pv - opening.cv)
        centre = (opening.cu + su * opening.ia, opening.cv + sv * opening.ib)
        assert math.dist(centre, (pu, pv)) == pytest.approx(opening.r)
        assert abs(abs(centre[0] - ku) - abs(centre[1] - kv)) < 1e-9


def test_neighbours_too_close_for_two_boxes_share_a_side():
    a, b = circle(1000.0), circle(1300.0)  # 60 mm between the holes
    ra, rb = rings.layout([a, b], WEB, LEVELS, [], STRIP, TOL)
    assert ra.box[1] == pytest.approx(rb.box[0])
    assert ra.depth == pytest.approx(30.0) and rb.depth == pytest.approx(30.0)
    lines = rings.box_lines([ra, rb], WEB, LEVELS, [], TOL)
    sides = [a for role, a, b in lines if role == "virtual" and a[0] == b[0]]
    assert len(sides) == 3  # the shared side once


def test_no_sliver_column_beside_a_web_end():
    (ring,) = rings.layout([circle(150.0)], WEB, LEVELS, [], STRIP, TOL)  # 30 mm from the end
    assert ring.box[0] == pytest.approx(WEB[0])  # the box side is the web's end
    (ring,) = rings.layout([circle(300.0)], WEB, LEVELS, [], STRIP, TOL)  # 180 mm
    assert ring.box[0] - WEB[0] >= rings.RING_MARGIN * STRIP
    # 50 mm: the box can neither reach the end (the strip lines hold it at 30 mm) nor keep
    # 75 mm clear of it, so the web keeps the band rule
    assert rings.layout([circle(170.0)], WEB, LEVELS, [], STRIP, TOL) is None


def test_a_hole_crossed_by_a_plate_or_at_the_web_edge_takes_no_ring():
    assert rings.layout([circle(1050.0)], WEB, LEVELS, [1050.0], STRIP, TOL) is None
    assert rings.layout([circle(1050.0, cv=130.0)], WEB, LEVELS, [], STRIP, TOL) is None
    assert rings.layout([circle(1050.0), None], WEB, LEVELS, [], STRIP, TOL) is None


def test_a_rotated_opening_is_not_aligned_but_a_circle_always_is():
    assert rings.ring_opening((0.0, 0.0), (math.cos(0.3), math.sin(0.3)), 100.0, 0.0, 50.0) is None
    assert rings.ring_opening((0.0, 0.0), (math.cos(0.3), math.sin(0.3)), 0.0, 0.0, 50.0)
    upright = rings.ring_opening((5.0, 7.0), (0.0, 1.0), 100.0, 0.0, 50.0)
    assert (upright.ia, upright.ib) == (0.0, 50.0)


def test_strip_lines_stop_at_the_boxes_they_would_enter():
    (ring,) = rings.layout([circle(1050.0)], WEB, LEVELS, [], STRIP, TOL)
    cut = rings.cut_levels([ring], LEVELS, TOL)
    assert cut == {300.0: [pytest.approx((900.0, 1200.0))]}  # 150 and 450 are the box's sides
    lines = rings.box_lines([ring], WEB, LEVELS, [], TOL)
    assert sum(role == "ring" for role, _, _ in lines) == 4
    assert not [a for role, a, b in lines if a[1] == b[1]]  # its top and bottom: strip lines
