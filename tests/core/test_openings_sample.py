"""The openings test of issue 15 (core.openings_sample): one opening of every parametric kind
at every rotation, each inside its plate with room round it, and a dictionary the validation
accepts."""

import itertools

from freecad_shipmesh.core import openings_sample
from freecad_shipmesh.core import validation
from freecad_shipmesh.core.dictionary import opening_area

KINDS = {"circle", "slot", "upright slot", "rounded", "rectangle"}


def _opening_kind(o):
    if o.r == 0.0:
        return "rectangle"
    if o.a == 0.0 and o.b == 0.0:
        return "circle"
    if o.b == 0.0:
        return "slot"
    return "upright slot" if o.a == 0.0 else "rounded"


def test_the_deck_holds_every_kind_at_every_rotation():
    d = openings_sample.model()
    deck = d.plates["1"]
    held = {(_opening_kind(o), o.phi) for o in deck.openings}
    assert held == set(itertools.product(KINDS, openings_sample.ROTATIONS))


def test_the_web_holds_every_kind_inside_its_two_inner_strips():
    d = openings_sample.model()
    web = d.plates["2"]
    assert web.kind == "web"
    assert {_opening_kind(o) for o in web.openings} == KINDS
    depth = openings_sample.WEB[1]
    frame = d.plate_frame(web)
    for o in web.openings:
        box = validation._sample_outline(o.segments(frame), 32)
        along = (box - frame[0]) @ frame[2]  # down the web: 0 at the deck
        assert 0.25 * depth < along.min() and along.max() < 0.75 * depth


def test_the_dictionary_is_valid_and_every_opening_cuts_area():
    d = openings_sample.model()
    validation.check(d)  # raises DictionaryError naming what is wrong
    for plate in d.plates.values():
        frame = d.plate_frame(plate)
        assert all(opening_area(o, frame) > openings_sample.ELEMENT ** 2 for o in plate.openings)
    deck_area = openings_sample.DECK[0] * openings_sample.DECK[1]
    assert 0.2 * deck_area < deck_area - d.plate_area(d.plates["1"]) < 0.6 * deck_area
