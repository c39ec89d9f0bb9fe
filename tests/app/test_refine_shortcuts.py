"""The refinement's shortcuts agree with what they stand in for, on random inputs: a plate face
shapes._surely_valid certifies (OCC's isValid then left out) is valid to OCC and of its exact
area; refine._opening_reach holds every opening's sampled outline box."""

import numpy as np
import pytest

from freecad_shipmesh.freecad_path import ensure_freecad

ensure_freecad()

import Part  # noqa: E402

from freecad_shipmesh.app import refine  # noqa: E402
from freecad_shipmesh.app import shapes  # noqa: E402
from freecad_shipmesh.core import dictionary as core  # noqa: E402
from freecad_shipmesh.core.dictionary import ParametricOpening  # noqa: E402


def _random_sides(rng, scale):
    """(a, b, r) of a random opening: a rectangle, a circle, a slot or a rounded rectangle."""
    a, b, r = rng.random(3) * scale
    kind = rng.integers(0, 4)
    if kind == 0:
        r = 0.0
    if kind == 1:
        a = b = 0.0
    if kind == 2:
        b = 0.0
    return a, b, r


def _random_opening(rng, centre, size):
    a, b, r = _random_sides(rng, size * 10 ** rng.uniform(-1.2, -0.4))
    if rng.random() < 0.05:
        r = 1e-4
    return ParametricOpening(x=centre[0] + rng.normal() * size * 0.4,
                             y=centre[1] + rng.normal() * size * 0.4,
                             phi=rng.uniform(-180, 180), a=a, b=b, r=r)


@pytest.mark.parametrize("seed", [11, 12])
def test_every_face_certified_without_occ_is_valid_to_occ(seed):
    """Random convex plates (3 to 6 corners, 10 mm to 10 m, placed anywhere up to 3e6 mm from
    the origin at any angle) with up to 4 random openings (near the edges, overlapping)."""
    rng = np.random.default_rng(seed)
    certified = 0
    for _ in range(400):
        n = int(rng.integers(3, 7))
        angles = np.sort(rng.uniform(0, 2 * np.pi, n))
        if rng.random() < 0.5 and n == 4:
            angles = np.array([0.0, 0.5, 1.0, 1.5]) * np.pi + np.pi / 4
        size = 10 ** rng.uniform(1, 4)
        uv = np.column_stack((np.cos(angles) * size * rng.uniform(0.5, 2),
                              np.sin(angles) * size))
        if rng.random() < 0.3:
            uv = uv[::-1]
        axes, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        shift = rng.normal(size=3) * 10 ** rng.uniform(0, 6.5)
        corners = shift + uv[:, :1] * axes[0] + uv[:, 1:] * axes[1]
        frame = core.frame_of(corners)
        outer_sense = shapes._signed_polygon_area(corners, frame)
        rel = corners - frame[0]
        centre = np.column_stack((rel @ frame[1], rel @ frame[2])).mean(axis=0)
        openings = [o for o in (_random_opening(rng, centre, size)
                                for _ in range(int(rng.integers(0, 5)))) if not o.problem()]
        if not shapes._surely_valid(corners, frame, outer_sense, openings):
            continue
        certified += 1
        inner = []
        for o in openings:
            wire = Part.Wire([shapes._segment_edge(s) for s in o.segments(frame)])
            if outer_sense > 0:
                wire.reverse()
            inner.append(wire)
        face = shapes._on_plane(frame, outer_sense > 0, [shapes._polygon_wire(corners)] + inner)
        area = abs(outer_sense) - sum(core.opening_area(o, frame) for o in openings)
        assert face.isValid()
        assert abs(face.Area - area) <= shapes.AREA_TOLERANCE * abs(area) + 1e-9
    assert certified >= 50  # the shortcut is taken, so the test checks something


def test_an_openings_reach_holds_its_outline():
    rng = np.random.default_rng(5)
    openings, frames = [], []
    for _ in range(3000):
        corners = (rng.normal(size=(3, 3)) * 10 ** rng.uniform(0, 4)
                   + rng.normal(size=3) * 10 ** rng.uniform(0, 6))
        frames.append(core.frame_of(np.vstack([corners, corners[2] + corners[0] - corners[1]])))
        a, b, r = _random_sides(rng, 10 ** rng.uniform(-1, 3))
        openings.append(ParametricOpening(x=rng.normal() * 1e3, y=rng.normal() * 1e3,
                                          phi=rng.uniform(-360, 360), a=a, b=b, r=r))
    lo, hi = refine._opening_reach(openings, frames)
    for o, f, low, high in zip(openings, frames, lo, hi):
        box_lo, box_hi = refine._outline_box(o.segments(f))
        assert np.all(low <= box_lo) and np.all(high >= box_hi)
