"""Opening corners too tight for the mesh, idealised as sharp (core.corners)."""

import math

import numpy as np
import pytest

from freecad_shipmesh.core import corners
from freecad_shipmesh.core.dictionary import ElementDictionary
from freecad_shipmesh.core.dictionary import OutlineOpening
from freecad_shipmesh.core.dictionary import ParametricOpening
from freecad_shipmesh.core.dictionary import Plate
from freecad_shipmesh.core.dictionary import outline_area


def web(*openings):
    """A 3000 x 800 mm plate in the plane z = 0 holding the given openings."""
    d = ElementDictionary(name="web")
    for k, xyz in enumerate(((0, 0, 0), (3000, 0, 0), (3000, 800, 0), (0, 800, 0))):
        d.points[str(k)] = np.array(xyz, dtype=float)
    d.plates["W"] = Plate("W", ["0", "1", "2", "3"], kind="web", openings=list(openings))
    return d


def test_a_rounded_rectangle_with_tight_corners_keeps_its_box_with_sharp_ones():
    d = web(ParametricOpening(800.0, 400.0, 30.0, 400.0, 200.0, 20.0),
            ParametricOpening(2000.0, 400.0, 0.0, 400.0, 200.0, 60.0))
    out, repairs = corners.sharpen_corners(d, corners.SHARP_CORNER, 150.0)
    assert out.plates["W"].openings[0] == ParametricOpening(800.0, 400.0, 30.0, 440.0, 240.0,
                                                            0.0)
    assert out.plates["W"].openings[1] is d.plates["W"].openings[1]  # 60 mm >= 35.4 mm
    assert [(r["plate"], r["opening"], r["radius"]) for r in repairs] == [("W", 0, 20.0)]
    assert repairs[0]["limit"] == pytest.approx(150.0 / (3.0 * math.sqrt(2.0)), abs=1e-5)
    assert repairs[0]["at"] == [800.0, 400.0, 0.0]
    assert d.plates["W"].openings[0].r == 20.0  # the user's dictionary is left as it is


@pytest.mark.parametrize("opening", [ParametricOpening(800.0, 400.0, 0.0, 0.0, 0.0, 20.0),
                                     ParametricOpening(800.0, 400.0, 0.0, 300.0, 0.0, 20.0),
                                     ParametricOpening(800.0, 400.0, 0.0, 0.0, 300.0, 20.0),
                                     ParametricOpening(800.0, 400.0, 0.0, 300.0, 200.0, 0.0)])
def test_circles_slots_and_rectangles_stay(opening):
    d = web(opening)
    assert corners.sharpen_corners(d, corners.SHARP_CORNER, 150.0) == (d, [])


def test_off_leaves_the_dictionary_as_it_is():
    d = web(ParametricOpening(800.0, 400.0, 0.0, 400.0, 200.0, 20.0))
    assert corners.sharpen_corners(d, 0.0, 150.0) == (d, [])


def test_an_outline_s_fillets_become_the_corner_its_lines_meet_at():
    """A FreeCAD face's hole (lines and arcs, as app.shapes reads it) is sharpened as the
    parametric opening is: its four lines carried on to the corners of its box, in either
    direction the lines run."""
    rounded = ParametricOpening(800.0, 400.0, 30.0, 400.0, 200.0, 20.0)
    frame = web().plate_frame(web().plates["W"])
    outline = rounded.segments(frame)
    assert [s.kind for s in outline] == ["arc", "line"] * 4
    outline[3] = type(outline[3])("line", tuple(reversed(outline[3].points)))
    d = web(OutlineOpening(outline))
    out, repairs = corners.sharpen_corners(d, corners.SHARP_CORNER, 150.0)
    sharp = out.plates["W"].openings[0].outline
    assert [s.kind for s in sharp] == ["line"] * 4
    expected = ParametricOpening(800.0, 400.0, 30.0, 440.0, 240.0, 0.0).segments(frame)
    assert sorted(np.round(np.array([p for s in sharp for p in s.points]), 6).tolist()) == (
        sorted(np.round(np.array([p for s in expected for p in s.points]), 6).tolist()))
    assert [(r["plate"], r["opening"]) for r in repairs] == [("W", 0)]
    assert repairs[0]["radius"] == pytest.approx(20.0)
    in_order = corners.sharpen_corners(web(OutlineOpening(rounded.segments(frame))),
                                       corners.SHARP_CORNER, 150.0)[0]
    assert outline_area(in_order.plates["W"].openings[0].outline, frame) == pytest.approx(
        440.0 * 240.0)


def test_an_outline_without_lines_between_its_arcs_stays():
    """A slot drawn as two half circles and two lines, and a circle: no corner to sharpen."""
    frame = web().plate_frame(web().plates["W"])
    for opening in (ParametricOpening(800.0, 400.0, 0.0, 300.0, 0.0, 20.0),
                    ParametricOpening(800.0, 400.0, 0.0, 0.0, 0.0, 20.0)):
        d = web(OutlineOpening(opening.segments(frame)))
        assert corners.sharpen_corners(d, corners.SHARP_CORNER, 150.0) == (d, [])
