"""The bundled sample section: valid, well connected, growing with its parameters, and sized
by sample_for_elements."""

import json
import math

import numpy as np
import pytest

from freecad_shipmesh.core import formats
from freecad_shipmesh.core import sample
from freecad_shipmesh.core import validation

TARGETS = (2000, 20000, 130000, 200000)


@pytest.fixture(scope="module")
def default():
    return sample.build_sample()


@pytest.fixture(scope="module", params=TARGETS)
def sized(request):
    return request.param, sample.sample_for_elements(request.param)


def local_uv(d, plate, xyz):
    origin, ex, ey = d.plate_frame(plate)
    rel = np.atleast_2d(xyz) - origin
    return np.column_stack((rel @ ex, rel @ ey)), rel @ np.cross(ex, ey)


def inside_or_on(poly, uv, eps=1e-6):
    """Point in polygon, the boundary included (within eps)."""
    out = []
    for p in uv:
        a, b = poly, np.roll(poly, -1, axis=0)
        ab = b - a
        t = np.clip(np.sum((p - a) * ab, axis=1) / np.sum(ab * ab, axis=1), 0, 1)
        if np.min(np.linalg.norm(a + t[:, None] * ab - p, axis=1)) <= eps:
            out.append(True)
            continue
        crosses = 0
        for (x0, y0), (x1, y1) in zip(a, b):
            if (y0 > p[1]) != (y1 > p[1]) and p[0] < x0 + (p[1] - y0) * (x1 - x0) / (y1 - y0):
                crosses += 1
        out.append(crosses % 2 == 1)
    return np.array(out)


class PlateIndex:
    """The plates of a dictionary with their bounding boxes, to find quickly which plates hold
    given points (in their plane and inside or on their outline)."""

    def __init__(self, d):
        self.d = d
        self.plates = list(d.plates.values())
        boxes = [d.corner_array(p) for p in self.plates]
        self.lo = np.array([b.min(axis=0) for b in boxes])
        self.hi = np.array([b.max(axis=0) for b in boxes])
        self.polys = [local_uv(d, p, d.corner_array(p))[0] for p in self.plates]

    def holding(self, xyz_points, tol=1e-6):
        pts = np.atleast_2d(xyz_points)
        near = np.all((self.lo - tol <= pts.min(axis=0)) & (pts.max(axis=0) <= self.hi + tol),
                      axis=1)
        found = []
        for k in np.flatnonzero(near):
            uv, off = local_uv(self.d, self.plates[k], pts)
            if np.max(np.abs(off)) <= tol and np.all(inside_or_on(self.polys[k], uv)):
                found.append(self.plates[k].id)
        return found


def plates_holding(d, xyz_points, tol=1e-6):
    """Ids of the plates whose plane and outline hold all the given points."""
    return PlateIndex(d).holding(xyz_points, tol)


def web_height(d, plate):
    poly, _ = local_uv(d, plate, d.corner_array(plate))
    return float(np.ptp(poly[:, 1])), float(np.ptp(poly[:, 0]))


def test_default_is_valid(default):
    assert validation.check(default) == []


@pytest.mark.parametrize("overrides", [
    {},
    {"bays": 1, "girder_bays": 1},
    {"longitudinals": 0},
    {"longitudinals": 5, "stiffener_spacing": 600.0},
    {"web_height": 400.0},
    {"web_height": 800.0, "bulkhead_depth": 3000.0},
    {"frame_holes": False, "girder_holes": False},
    {"frame_spacing": 2100.0, "bays": 7},
])
def test_valid_for_various_parameters(overrides):
    d = sample.build_sample(**overrides)
    assert validation.check(d) == []
    p = sample.SampleParameters(**overrides)
    assert sample.estimate_elements(d) == pytest.approx(sample.estimate_for(p), rel=1e-9)


def test_bad_parameters_are_refused():
    for overrides in ({"bays": 0}, {"girder_bays": 1.5}, {"web_height": -1.0},
                      {"bulkhead_depth": 500.0}, {"longitudinals": -1}):
        with pytest.raises(ValueError):
            sample.build_sample(**overrides)


def test_counts_grow_with_the_parameters(default):
    base = sample.sample_summary(default)
    for overrides in ({"bays": 5}, {"girder_bays": 3}, {"longitudinals": 4}):
        grown = sample.sample_summary(sample.build_sample(**overrides))
        assert grown["points"] > base["points"], overrides
        assert grown["rods"] > base["rods"], overrides
        assert grown["openings"] > base["openings"], overrides
        assert grown["area"] > base["area"], overrides
        if "longitudinals" not in overrides:
            assert grown["plates"] > base["plates"] and grown["webs"] > base["webs"]


def test_counts_follow_the_layout():
    p = sample.SampleParameters(bays=3, girder_bays=2, longitudinals=3)
    s = sample.sample_summary(sample.build_sample(p))
    frames = p.bays * p.girder_bays
    girders = (p.girder_bays + 1) * p.bays
    assert s["plates_by_kind"] == {"plate": p.bays * p.girder_bays + 2 * p.girder_bays,
                                   "web": frames + girders}
    longis = p.girder_bays * p.longitudinals
    assert s["stiffeners"] == longis * p.bays + 2 * longis
    assert s["openings"] == frames * (p.longitudinals + 1) + girders * 4
    assert s["response_points"] == 2


def test_summary(default):
    s = sample.sample_summary(default)
    for key in ("points", "plates", "webs", "openings", "rods", "stiffeners", "response_points",
                "area", "element_size", "estimated_elements", "web_heights"):
        assert key in s
    assert s["element_size"] == pytest.approx(150.0)
    json.dumps(s)


def test_every_plate_has_a_thickness(default):
    assert all(p.thickness and p.thickness > 0 for p in default.plates.values())


def test_webs_are_whole_and_their_heights_are_the_hints(default):
    p = sample.SampleParameters()
    webs = [pl for pl in default.plates.values() if pl.kind == "web"]
    assert len(webs) == p.bays * p.girder_bays + (p.girder_bays + 1) * p.bays
    heights = set()
    for plate in webs:
        height, length = web_height(default, plate)
        assert height == pytest.approx(p.web_height)  # whole, not a quarter-height strip
        assert length >= 4 * height  # a web: long and narrow
        heights.add(round(height, 6))
    assert sorted(heights) == sorted(default.hints.web_heights)
    assert default.hints.min_size < default.hints.max_size
    assert default.hints.max_size == pytest.approx(1.5 * p.web_height / 4)


def test_every_stiffener_lies_on_a_plate(sized):
    _, d = sized
    index = PlateIndex(d)
    for rod in d.rods.values():
        ends = d.rod_array(rod)
        along = ends[0] + np.linspace(0.0, 1.0, 5)[:, None] * (ends[1] - ends[0])
        assert index.holding(along), "stiffener {} is on no plate".format(rod.id)


def test_response_points_lie_on_plates(default):
    for pid, xyz in default.response_points.items():
        assert plates_holding(default, xyz[None, :]), "response point {}".format(pid)


def test_openings_stay_inside_the_inner_half_of_their_web(sized):
    _, d = sized
    count = 0
    for plate in d.plates.values():
        if not plate.openings:
            continue
        assert plate.kind == "web"
        height, length = web_height(d, plate)
        for opening in plate.openings:
            cos, sin = math.cos(math.radians(opening.phi)), math.sin(math.radians(opening.phi))
            half_v = abs(sin) * opening.a / 2 + abs(cos) * opening.b / 2 + opening.r
            half_u = abs(cos) * opening.a / 2 + abs(sin) * opening.b / 2 + opening.r
            assert opening.y - half_v >= 0.25 * height - 1e-9
            assert opening.y + half_v <= 0.75 * height + 1e-9
            assert 0 < opening.x - half_u and opening.x + half_u < length
            count += 1
    assert count > 0


def test_all_hole_shapes_appear(default):
    shapes = set()
    for plate in default.plates.values():
        for o in plate.openings:
            shapes.add("circle" if o.a == o.b == 0 else "slot" if o.b == 0 else "rounded")
    assert shapes == {"circle", "slot", "rounded"}


def test_plates_meet_on_shared_point_ids(default):
    # no two point ids at one position: where corners coincide they are the same point
    xyz = np.array(list(default.points.values()))
    assert len(np.unique(np.round(xyz, 6), axis=0)) == len(xyz)
    deck_corners = {c for p in default.plates.values()
                    if p.kind == "plate" for c in p.corners}
    for plate in default.plates.values():
        if plate.kind != "web":
            continue
        top = [c for c in plate.corners if default.points[c][2] == 0.0]
        assert len(top) == 2 and set(top) <= deck_corners, plate.id
    # every rod end is a point some plate edge passes through or a plate corner
    corner_ids = {c for p in default.plates.values() for c in p.corners}
    rod_ends = {e for r in default.rods.values() for e in r.ends}
    assert rod_ends - corner_ids  # longitudinals end on the frames' top edges, not corners


def test_web_frames_and_girders_share_their_crossing_edge(default):
    p = sample.SampleParameters()
    x, y = p.frame_spacing, p.girder_spacing  # an interior crossing
    ids = {pid for pid, xyz in default.points.items()
           if xyz[0] == x and xyz[1] == y and xyz[2] in (0.0, -p.web_height)}
    assert len(ids) == 2
    sharing = [pl for pl in default.plates.values() if pl.kind == "web" and ids <= set(pl.corners)]
    assert len(sharing) == 4  # two frame webs and two girder webs


@pytest.mark.parametrize("target", TARGETS)
def test_sample_for_elements_hits_its_target(target):
    d = sample.sample_for_elements(target)
    estimate = sample.estimate_elements(d)
    assert target / 1.5 <= estimate <= target * 1.5
    assert sample.sample_summary(d)["estimated_elements"] == round(estimate)


def test_sized_samples_are_valid(sized):
    _, d = sized
    assert validation.check(d) == []


def test_sample_for_elements_keeps_fixed_parameters():
    p = sample.parameters_for_elements(20000, web_height=800.0, girder_bays=4)
    assert p.web_height == 800.0 and p.girder_bays == 4
    assert 20000 / 1.5 <= sample.estimate_for(p) <= 20000 * 1.5


def test_estimates_grow_with_the_target():
    estimates = [sample.estimate_for(sample.parameters_for_elements(t)) for t in TARGETS]
    assert estimates == sorted(estimates)


def test_sample_survives_both_formats(default, tmp_path):
    for native in (True, False):
        path = tmp_path / "sample_{}.json".format(native)
        formats.dump(default, path, native=native)
        back = formats.load(path)
        assert validation.check(back) == []
        assert back.counts() == default.counts()
        for pid, plate in default.plates.items():
            other = back.plates[pid]
            assert (other.corners, other.kind, other.openings) == (
                plate.corners, plate.kind, plate.openings)
            # the reference format keeps a thickness only on plates with openings
            if native or plate.openings:
                assert other.thickness == plate.thickness
            else:
                assert other.thickness is None
