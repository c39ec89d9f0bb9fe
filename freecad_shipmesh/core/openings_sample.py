"""The openings test of issue 15: a deck and a web holding one opening of every parametric kind
at every rotation the format's users draw, meshed at 250 mm elements.

- a deck of 6 x 3 m at z = 0 (x along its length, y across) with 20 openings in a 5 x 4 grid of
  cells: the five kinds (circle, slot, upright slot, rounded and plain rectangle) along x, the
  four rotations (0, 30, 90, -90 degrees) along y;
- a web of 4 x 1 m hanging below the deck's edge y = 3000 (the girder of a deck edge), holding
  the five kinds in a row at its mid-height, rotated 0, 30, 90, -90, 0 in turn and inside its
  two inner strips (as the paper keeps web openings).

Every opening is about as large as the room round it allows (its cell less one element), so
the ligament between two openings, or an opening and the plate's edge, is about one element:
the case where a free mesher lays irregular rings and a class expert draws a structured one.
"""

import numpy as np

from .dictionary import ElementDictionary
from .dictionary import MeshHints
from .dictionary import ParametricOpening
from .dictionary import Plate
from .dictionary import rotated_half_extents

KINDS = ("circle", "slot", "upright slot", "rounded", "rectangle")
ROTATIONS = (0.0, 30.0, 90.0, -90.0)
ELEMENT = 250.0  # mm: the coarse size the hints ask for
DECK = (6000.0, 3000.0)
WEB = (4000.0, 1000.0)  # length along x, height below the deck
WEB_X0 = 1000.0


def _shape(kind):
    """(a, b, r) of an opening of `kind` about 1 across and 0.6 high (before rotation)."""
    if kind == "circle":
        return 0.0, 0.0, 0.3
    if kind == "slot":
        return 0.4, 0.0, 0.3
    if kind == "upright slot":
        return 0.0, 0.4, 0.3
    if kind == "rounded":
        return 0.6, 0.3, 0.15
    return 0.9, 0.55, 0.0


def fitted(kind, phi, x, y, width, height):
    """The ParametricOpening of `kind` rotated by phi centred at (x, y), scaled to fill
    width x height (its rotated bounding box)."""
    a, b, r = _shape(kind)
    half_w, half_h = rotated_half_extents(phi, a, b, r)
    scale = min(width / (2 * half_w), height / (2 * half_h))
    return ParametricOpening(x, y, phi, round(a * scale, 1), round(b * scale, 1),
                             round(r * scale, 1))


def model():
    """The element dictionary of the openings test."""
    d = ElementDictionary(name="openings test")
    length, breadth = DECK
    web_length, depth = WEB

    def point(pid, xyz):
        d.points[pid] = np.array(xyz, dtype=float)
        return pid

    deck_corners = [point("1", (0.0, 0.0, 0.0)), point("2", (length, 0.0, 0.0)),
                    point("3", (length, breadth, 0.0)), point("4", (0.0, breadth, 0.0))]
    web_corners = [point("5", (WEB_X0, breadth, 0.0)), point("6", (WEB_X0 + web_length,
                                                                   breadth, 0.0)),
                   point("7", (WEB_X0 + web_length, breadth, -depth)),
                   point("8", (WEB_X0, breadth, -depth))]
    cell_x, cell_y = length / len(KINDS), breadth / len(ROTATIONS)
    deck_openings = [fitted(kind, phi, (i + 0.5) * cell_x, (j + 0.5) * cell_y,
                            cell_x - ELEMENT, cell_y - ELEMENT)
                     for i, kind in enumerate(KINDS) for j, phi in enumerate(ROTATIONS)]
    d.plates["1"] = Plate("1", deck_corners, kind="plate", thickness=10.0,
                          openings=deck_openings)
    # the web's frame: x from corner 5 towards 6 (along the deck edge), y from 5 towards 8
    # (down); openings at mid-height inside the two inner strips
    cell = web_length / len(KINDS)
    web_openings = [fitted(kind, ROTATIONS[k % len(ROTATIONS)], (k + 0.5) * cell, 0.5 * depth,
                           cell - ELEMENT, 0.5 * depth - 0.4 * ELEMENT)
                    for k, kind in enumerate(KINDS)]
    d.plates["2"] = Plate("2", web_corners, kind="web", thickness=8.0, openings=web_openings)
    d.hints = MeshHints(min_size=ELEMENT / 1.5, max_size=ELEMENT, web_heights=[depth])
    return d
