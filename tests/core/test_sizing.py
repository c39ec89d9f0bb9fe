"""The sizing model (core.sizing) and the counts it lets the mapped faces take
(core.mesher.solve_segments) on hand-made models: no BREP, no Gmsh session."""

import types

import numpy as np

from freecad_shipmesh.core import mesher
from freecad_shipmesh.core import sizing

FINE, COARSE = 60.0, 90.0


def deck_beside_a_narrow_strip():
    """A 4000 x 1500 deck panel (curves 1-4) whose side 1 is the long side of a 20 mm web strip
    (curves 1, 5, 6, 7), and a second panel (curves 3, 8, 9, 10) beyond it: the strip asks 58
    mm elements along its length, the panels 90 mm."""
    length = {1: 4000.0, 2: 1500.0, 3: 4000.0, 4: 1500.0, 5: 20.0, 6: 4000.0, 7: 20.0,
              8: 1500.0, 9: 4000.0, 10: 1500.0}
    straight = {c: True for c in length}
    model = types.SimpleNamespace(length=length, curves=np.array(sorted(length)))
    candidates = {1: ([1, 2, 3, 4], [[1], [2], [3], [4]]),
                  2: ([5, 6, 7, 8], [[1], [5], [6], [7]]),
                  3: ([9, 10, 11, 12], [[3], [8], [9], [10]])}
    sizes = sizing.curve_sizes(model.curves, straight, None, FINE, COARSE)
    return model, candidates, sizes


def test_a_narrow_strip_sizes_its_own_long_sides_to_the_aspect_limit():
    model, candidates, sizes = deck_beside_a_narrow_strip()
    lowered = sizing.narrow_faces(sizes, model.length, candidates)
    assert lowered == {2}
    assert sizes(1) == sizes(6) == sizing.MAX_ASPECT * 20.0
    assert sizes.rule[1] == "narrow face" and sizes.rule[3] == "coarse"
    assert sizes.counts() == {"coarse": 8, "narrow face": 2}


def test_the_strip_spacing_stops_at_the_first_panel_the_chain_would_refine():
    """Carried across the first panel, 58 mm would refine its far side (and the second panel)
    under the floor of their 90 mm: the first panel is meshed free, the second keeps 90 mm."""
    model, candidates, sizes = deck_beside_a_narrow_strip()
    sizing.narrow_faces(sizes, model.length, candidates)
    reasons = {}
    seg, active = mesher.solve_segments(model, candidates, sizes, None, (), reasons)
    assert reasons == {1: "chain"} and set(active) == {2, 3}
    assert seg[1] == seg[6] == 69  # 4000 / 58
    assert seg[3] == seg[9] == 44  # 4000 / 90
    assert model.length[3] / seg[3] >= sizes.floor(3)


def test_a_chain_within_the_grading_carries_on():
    """A neighbour asking 70 mm of a 90 mm curve (within GRADING) is followed: no face breaks."""
    model, candidates, sizes = deck_beside_a_narrow_strip()
    model.length[5] = model.length[7] = 70.0 / sizing.MAX_ASPECT
    sizing.narrow_faces(sizes, model.length, candidates)
    reasons = {}
    seg, active = mesher.solve_segments(model, candidates, sizes, None, (), reasons)
    assert reasons == {} and set(active) == {1, 2, 3}
    assert seg[1] == seg[3] == seg[9] and 4000.0 / seg[1] <= 70.0 < 4000.0 / (seg[1] - 1)


def test_a_face_narrower_than_the_sliver_width_is_meshed_free_and_sizes_nothing():
    model, candidates, sizes = deck_beside_a_narrow_strip()
    model.length[5] = model.length[7] = 0.5 * sizing.SLIVER_WIDTH * FINE
    assert sizing.narrow_faces(sizes, model.length, candidates) == set()
    reasons = {}
    seg, active = mesher.solve_segments(model, candidates, sizes, None, (), reasons)
    assert reasons == {2: "sliver"} and set(active) == {1, 3}
    assert seg[1] == round(4000 / COARSE)


def test_openings_take_the_fine_size_or_a_set_share_of_their_circle():
    length = {1: 1000.0, 2: 300.0, 3: 3000.0}
    straight = {1: True, 2: False, 3: False}
    radius = {2: 30.0, 3: 2000.0}.get
    sizes = sizing.curve_sizes(sorted(length), straight, radius, FINE, COARSE, strip_curves=[1],
                               opening_segments=8)
    assert sizes(1) == FINE and sizes.rule[1] == "strip"
    assert abs(sizes(2) - 2.0 * np.pi * 30.0 / 8) < 1e-9 and sizes.rule[2] == "opening"
    assert sizes(3) == FINE


def test_every_face_rule_is_described():
    assert {"mapped", "chain", "sliver", "loose-ended", "not rectangular"} <= set(
        sizing.FACE_RULES)
    assert all(text for text in sizing.FACE_RULES.values())


def test_a_face_within_the_neighbourhood_follows_the_fine_spacing():
    """A 50 mm flange half beside the 20 mm strip (sharing curve 6) is narrower than the coarse
    size: it takes the strip's 58 mm along its far side too (curve 11), below that curve's
    floor, instead of breaking into a free mesh; the 1500 mm panel still breaks."""
    model, candidates, sizes = deck_beside_a_narrow_strip()
    model.length.update({11: 4000.0, 12: 50.0, 13: 50.0})
    candidates[4] = ([13, 14, 15, 16], [[6], [12], [11], [13]])
    sizes = sizing.curve_sizes(sorted(model.length), {c: True for c in model.length}, None,
                               FINE, COARSE)
    model.curves = np.array(sorted(model.length))
    sizing.narrow_faces(sizes, model.length, candidates)
    reasons = {}
    seg, active = mesher.solve_segments(model, candidates, sizes, None, (), reasons)
    assert reasons == {1: "chain"} and set(active) == {2, 3, 4}
    assert seg[11] == seg[6] == 69 and model.length[11] / seg[11] < sizes.floor(11)


def test_a_narrow_strip_cannot_take_fewer_elements_than_its_aspect_allows():
    """A 20 mm web strip 3 m long: one element across, none longer than 3 x 20 mm along: 50
    elements however coarse the model (its area alone would ask 1)."""
    assert sizing.element_floor(20.0 * 3000.0, [3000.0, 20.0, 3000.0, 20.0], 300.0) == 50
    assert sizing.element_floor(20.0 * 3000.0, [20.0, 3000.0, 20.0, 3000.0], 300.0) == 50


def test_a_wide_panel_and_a_face_of_other_shape_take_their_area_at_the_coarse_size():
    assert sizing.element_floor(1.0e6, [1000.0, 1000.0, 1000.0, 1000.0], 250.0) == 16
    assert sizing.element_floor(1.0e6, None, 250.0) == 16
    # 1100 mm at 250 mm: 5 elements each way at least, though the area alone asks 19.4
    assert sizing.element_floor(1100.0 ** 2, [1100.0] * 4, 250.0) == 25


def test_the_density_warning_names_the_plates_beyond_their_floor_not_the_small_webs():
    """Plate 1 is a small web at its floor (400 elements where its area asks 100), plate 2 a
    deck meshed at twice its share: the warning names the deck and says what the rules force."""
    summary = {"area": 2.0e6, "elements": 400 + 200,
               "plates": {"1": {"area": 1.0e6, "elements": 400},
                          "2": {"area": 1.0e6, "elements": 200}}}
    out = sizing.element_density(summary, 100.0, {"1": 400.0, "2": 100.0})
    assert out["element_density"] == 3.0
    assert out["density_floor"] == 2.5
    assert [p["plate"] for p in out["density_plates"]] == ["2"]
    assert "the class rules force 2.50 here" in out["density_warning"]
    assert sizing.element_density(summary, 100.0)["density_floor"] is None


def strip_with_a_split_end(beyond=None):
    """A 169 x 1194 mm web strip (face 1) whose end at x = 0 a junction splits into 87.5 +
    81.5 mm (curves 41, 42) and whose other end (curve 2) is the end of `beyond` (None: a free
    face; "strip": a second 169 mm strip, curves 5-7; "panel": a 1194 x 1000 panel whose
    side holds curve 2 and an 831 mm curve 9). The ends need 2 segments one side and hold 1
    at their floor (155.6 mm) the other."""
    length = {1: 1194.0, 2: 169.0, 3: 1194.0, 41: 87.5, 42: 81.5,
              5: 1194.0, 6: 169.0 if beyond == "strip" else 1000.0, 7: 1194.0, 9: 831.0}
    model = types.SimpleNamespace(length=length, curves=np.array(sorted(length)))
    candidates = {1: ([1, 2, 3, 4], [[1], [2], [3], [41, 42]])}
    if beyond is not None:
        candidates[2] = ([5, 6, 7, 8], [[5], [6], [7], [2] if beyond == "strip" else [2, 9]])
    sizes = sizing.curve_sizes(model.curves, {c: True for c in length}, None, 155.625,
                               233.4375)
    return model, candidates, sizes


def test_a_strip_whose_end_a_junction_splits_stays_mapped_with_two_rows():
    """Corpus seed 4's web 5: the strip's single end takes the split end's 2 segments (84.5 mm,
    under its floor but no finer than the 81.5 mm piece opposite, nor 1.5 times coarser), since
    no other mapped face shares it; broken into a free strip before (4 of web 5's faces; 154 of
    the 21 CI seeds' 334 chain breaks were such ends)."""
    model, candidates, sizes = strip_with_a_split_end()
    reasons = {}
    seg, active = mesher.solve_segments(model, candidates, sizes, None, (), reasons)
    assert reasons == {} and set(active) == {1}
    assert seg[2] == seg[41] + seg[42] == 2


def test_the_two_rows_run_on_along_a_band_of_strips():
    """The end is shared with a second strip of the same height: both take 2 rows."""
    model, candidates, sizes = strip_with_a_split_end("strip")
    reasons = {}
    seg, active = mesher.solve_segments(model, candidates, sizes, None, (), reasons)
    assert reasons == {} and set(active) == {1, 2}
    assert seg[2] == seg[6] == 2


def test_a_short_end_shared_with_a_wider_face_still_breaks_the_chain():
    """Shared with a panel (curve 2 is a piece of its 1000 mm side), the raise would give the
    panel a row more and carry it on across the model: the floor holds and the split strip
    breaks as before."""
    model, candidates, sizes = strip_with_a_split_end("panel")
    reasons = {}
    seg, active = mesher.solve_segments(model, candidates, sizes, None, (), reasons)
    assert reasons == {1: "chain"} and set(active) == {2}
    assert seg[2] == 1


def test_a_narrow_face_piece_rounds_up_only_where_rounding_would_break_the_class_aspect():
    """Rule 4 gives a 30 mm flange's long sides 2.9 x 30 = 87 mm. Rounded to nearest, a
    1,000 mm piece between two junctions takes 11 segments of 90.9 mm: 3.03 times the width,
    red for certain. It takes 12; a 3,000 mm curve at 34 segments of 88.2 mm (2.94 times) keeps
    its count, and a curve of another rule rounds as always."""
    size = sizing.MAX_ASPECT * 30.0
    assert sizing.segment_count(1000.0, size, "narrow face") == 12
    assert sizing.segment_count(1000.0, size, "coarse") == 11
    assert sizing.segment_count(3000.0, size, "narrow face") == 34
    assert sizing.segment_count(10.0, size, "narrow face") == 1


def test_a_flange_split_by_junctions_keeps_every_piece_within_the_class_aspect():
    """A 30 mm flange 3,000 mm long, one long side whole, the other in three 1,000 mm pieces
    (plates meeting its edge): every piece's spacing stays within 3 x 30 mm after the solve
    (rounded to nearest: 12, 11, 11 segments against the whole side's 34, two pieces red)."""
    length = {1: 3000.0, 2: 30.0, 3: 1000.0, 4: 1000.0, 5: 1000.0, 6: 30.0}
    straight = {c: True for c in length}
    model = types.SimpleNamespace(length=length, curves=np.array(sorted(length)))
    candidates = {1: ([1, 2, 3, 4], [[1], [2], [3, 4, 5], [6]])}
    sizes = sizing.curve_sizes(model.curves, straight, None, 150.0, 225.0)
    assert sizing.narrow_faces(sizes, model.length, candidates) == {1}
    seg, active = mesher.solve_segments(model, dict(candidates), sizes, None)
    assert set(active) == {1}
    assert seg[1] == seg[3] + seg[4] + seg[5]
    assert max(length[c] / seg[c] for c in (1, 3, 4, 5)) <= sizing.CLASS_ASPECT * 30.0


def test_the_grading_grows_by_half_its_distance_from_the_nearest_fine_curve_to_the_coarse():
    """Rule 6's law: h + 0.5 d from each source point, the least of them, at most coarse."""
    sources = np.array([[0.0, 0.0, 0.0], [1000.0, 0.0, 0.0]])
    points = np.array([[0.0, 0.0, 0.0], [40.0, 0.0, 0.0], [900.0, 0.0, 0.0], [0.0, 5000.0, 0.0]])
    sizes = sizing.graded_sizes(points, sources, np.array([20.0, 60.0]), COARSE)
    assert np.allclose(sizes, [20.0, 40.0, min(60.0 + 50.0, COARSE), COARSE])
    assert sizing.GRADED_RATE == sizing.GRADING - 1.0  # an element h, then one of 1.5 h


def test_a_bump_asks_ends_finer_than_its_middle_the_finer_the_lower_its_coefficient():
    """Gmsh's Bump law as bump_coefficient reads it: a curve graded from 20 mm at both ends to
    90 mm in its middle takes a coefficient below one, lower than for ends of 45 mm."""
    fine_ends = sizing.bump_coefficient([20.0, 55.0, 90.0, 55.0, 20.0])
    coarser_ends = sizing.bump_coefficient([45.0, 70.0, 90.0, 70.0, 45.0])
    assert 0.05 <= fine_ends < coarser_ends < 1.0
    assert sizing.bump_coefficient([90.0] * 5) == 1.0
