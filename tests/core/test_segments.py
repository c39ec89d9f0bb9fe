"""Segment counts of mapped faces (core.mesher.solve_segments, loose_ended) on hand-made
models: no BREP, no Gmsh session."""

import types

import numpy as np

from freecad_shipmesh.core import mesher

SIZE = 150.0


def strips():
    """Two web strips 4000 mm long stacked on curve 4: the upper one 112.5 mm high, its end at
    x = 0 split at 100 mm by a junction of a web of another strip height (curves 2 and 3), the
    lower one plain."""
    length = {1: 4000.0, 2: 100.0, 3: 12.5, 4: 4000.0, 5: 112.5, 6: 112.5, 7: 4000.0, 8: 112.5}
    model = types.SimpleNamespace(length=length, curves=np.array(sorted(length)))
    upper = ([10, 11, 12, 13], [[1], [2, 3], [4], [5]])
    lower = ([12, 14, 15, 13], [[4], [6], [7], [8]])
    return model, {1: upper, 2: lower}


def target(c):
    return SIZE


def test_a_strip_whose_end_carries_a_junction_is_loose_ended_and_keeps_one_element_across():
    model, candidates = strips()
    loose = mesher.loose_ended(model, candidates, target)
    assert set(loose) == {1}
    assert loose[1] == candidates[1]  # its over-constrained pair is (1, 3) already
    seg, active = mesher.solve_segments(model, dict(candidates), target, None, loose)
    assert set(active) == {1, 2}
    assert seg[1] == seg[4] == seg[7] == 27
    assert seg[2] == seg[3] == 1 and seg[5] == 1  # the ends are left to the free mesher
    assert seg[6] == seg[8] == 1


def test_mapped_whole_the_split_end_breaks_the_chain_instead_of_doubling_the_strip():
    """Mapped both ways, the 2 segments of the split end would carry across the whole strip
    (its other end raised to 2 segments of 56 mm, under the floor of its 150 mm target): the
    chain breaks there, that strip is meshed free, the strip below keeps its own counts."""
    model, candidates = strips()
    reasons = {}
    seg, active = mesher.solve_segments(model, dict(candidates), target, None, (), reasons)
    assert set(active) == {2} and reasons == {1: "chain"}
    assert seg[5] == 1 and seg[6] == seg[8] == 1 and seg[4] == seg[7] == 27


def test_loose_ended_turns_the_sides_so_the_loose_pair_is_1_and_3():
    model, candidates = strips()
    corners, sides = candidates[1]
    turned = {1: (corners[1:] + corners[:1], sides[1:] + sides[:1])}  # split end now side 0
    loose_corners, loose_sides = mesher.loose_ended(model, turned, target)[1]
    assert [2, 3] in (loose_sides[1], loose_sides[3])
    assert loose_sides == sides[2:] + sides[:2] and loose_corners == corners[2:] + corners[:2]


def test_a_face_over_constrained_both_ways_stays_mapped_whole():
    model, candidates = strips()
    model.length.update({21: 100.0, 22: 50.0})
    corners, sides = candidates[1]
    both = {1: (corners, [[1], [2, 3], [4], [5]]), 3: (corners, [[21, 22], [2, 3], [21, 22],
                                                               [2, 3]])}
    assert set(mesher.loose_ended(model, both, target)) == {1}


def test_a_short_face_with_a_split_end_stays_mapped_whole():
    """Under LOOSE_MIN_RATIO times as long as its ends, the 2 segments across cost little."""
    model, candidates = strips()
    for c in (1, 4):
        model.length[c] = 600.0
    assert mesher.loose_ended(model, {1: candidates[1]}, target) == {}


def test_a_sliver_is_left_free_instead_of_refining_its_neighbours():
    """A 1 mm wide mapped face beside a 1 m square: its aspect limit would ask 2.9 mm elements
    along the shared side, and so along the square (W1 with --align-junctions: 1.7 million
    elements). It is meshed free instead; the square keeps its size."""
    length = {1: 1000.0, 2: 1000.0, 3: 1000.0, 4: 1000.0, 5: 1.0, 6: 1000.0, 7: 1.0}
    model = types.SimpleNamespace(length=length, curves=np.array(sorted(length)))
    square = ([1, 2, 3, 4], [[1], [2], [3], [4]])
    sliver = ([2, 5, 6, 7], [[2], [5], [6], [7]])
    seg, active = mesher.solve_segments(model, {1: square, 2: sliver}, target, None)
    assert set(active) == {1}
    assert seg[2] == seg[4] == 7


def test_raises_land_on_the_same_bays_of_both_edges_of_a_girder_whichever_way_they_run():
    """A girder web of two strips between a deck edge and a bottom edge, each of four 750 mm
    bays (5 segments at 150 mm), and a strip line that asks 22: both edges take two raises.
    Taken from the middle out (mesher._widest), they land on the same bays of both edges, so the
    strip line's nodes can follow both unsheared; the first curves in side order instead gave
    6, 6, 5, 5 on the deck edge and 5, 5, 6, 6 on the bottom edge, listed from its other end
    (G1's girders 5, 8 and 57: sheared 50 degrees, meshed free)."""
    length = {c: 750.0 for c in (1, 2, 3, 4, 6, 7, 8, 9)}
    length.update({5: 3000.0, 10: 112.5, 11: 112.5, 12: 112.5, 13: 112.5})
    model = types.SimpleNamespace(length=length, curves=np.array(sorted(length)))
    upper = ([20, 21, 22, 23], [[1, 2, 3, 4], [10], [5], [11]])  # deck edge from x = 0
    lower = ([23, 22, 24, 25], [[5], [12], [9, 8, 7, 6], [13]])  # bottom edge from x = 3000

    def asks(c):
        return 3000.0 / 22 if c == 5 else SIZE

    seg, active = mesher.solve_segments(model, {1: upper, 2: lower}, asks, None)
    assert set(active) == {1, 2} and seg[5] == 22
    deck, bottom = [seg[c] for c in (1, 2, 3, 4)], [seg[c] for c in (6, 7, 8, 9)]
    assert sum(deck) == sum(bottom) == 22
    assert deck == bottom == [5, 6, 6, 5]
