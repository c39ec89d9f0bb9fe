"""A corpus of synthetic ship sections, one per seed, so that the mesher's rules are checked on
many models nobody tuned them for (the reference files and the sample are four models).

One seed draws a stiffened grillage as real sections are built (x forward, y to port, z up, mm):

- a deck over [0, L] x [0, B], transverse web frames below it at x_1 .. x_n, longitudinal
  girders at y_0 = 0 .. y_m = B (both deck edges included) and a bulkhead at x = 0 of depth D;
- longitudinals at odd offsets between the girders: small webs ending on the frames (T-junctions
  off the frames' corner grid) or stiffener rods on the deck;
- web heights drawn per member, longitudinals the smallest and girders the deepest (80 to
  1,500 mm in one model in about a third of the seeds; strips down to 20 mm). Webs are given as
  4 strips each, as the reference files give them (a web with openings also whole, over its
  strips; hints in strip_widths), or whole, as the sample gives them (hints in web_heights);
- flanges of 50 to 200 mm on the webs' free edges, as one plate or as two halves;
- brackets: triangles joining a girder to the bulkhead, a frame to a deck-edge girder, and
  tripping brackets joining a girder to the deck between two frames;
- in some seeds the last girder bay knuckled (sloped 10 to 45 degrees, its frames and flanges
  knuckled with it) and the last frame bay warped (its 4-corner deck plates tens of mm off
  their plane);
- openings of every parametric kind (circles, slots both ways, rounded and plain rectangles,
  rotated 0, +-90 or an odd angle) in webs, deck and bulkhead, some a few mm from an edge;
- stiffeners on the deck, the bulkhead and the deep frames, some ending a few mm (within the
  model's tolerance) short of the plate they end on.

Every model is a valid structure: where two members meet, the shallower ends on the deeper one's
face or the two share points; crossing frames and girders differ in height by HEIGHT_CLEARANCE
at least, so that their flanges never lie in one plane; openings keep clear of every junction
line. The hints are the reference rule's: mean strip width the minimum size, 1.5 times that the
maximum (DOMAIN.md).
"""

import dataclasses
import math

import numpy as np

from .dictionary import ElementDictionary
from .dictionary import MeshHints
from .dictionary import ParametricOpening
from .dictionary import Plate
from .dictionary import Rod
from .dictionary import frame_of
from .dictionary import rotated_half_extents

STRIPS_PER_WEB = 4  # strips a web is given as, as in the reference files
DEFAULT_PLATES = 60  # plates of a model when the size is not given
FULL_HEIGHTS = (80.0, 1500.0)  # mm: the web heights a model spans in about a third of the seeds
HEIGHT_CLEARANCE = 60.0  # mm: least height difference of a frame and a girder that cross
FLANGE_WIDTHS = (50.0, 200.0)  # mm, whole flange
KNUCKLE_ANGLES = (10.0, 45.0)  # degrees between the knuckled bay and the flat deck
WARP_RISE = (20.0, 120.0)  # mm: the warped bay's rise at the deck's far corner
SPACING_SCALE = (0.45, 1000.0)  # frame and girder spacings scale with the deepest web (mm)
# over this, down to this factor: 80 to 400 mm webs go with closer frames, as on superstructures
TOLERANCES = (2.0, 5.0)  # mm: the model's fuzzy tolerance
SHORT_BY = (0.3, 0.8)  # stiffener ends short of their plate by this part of the tolerance
LINE_CLEARANCE = (40.0, 120.0)  # mm: openings from junction lines
NEAR_EDGE = (8.0, 40.0)  # mm: an opening near a plate edge (at least 2 tolerances + 2 mm)
OPENING_KINDS = ("circle", "slot", "upright slot", "rounded", "rectangle")
ODD_ANGLES = (12.0, 17.5, 30.0, -25.0, 45.0, -60.0)
PORT, STARBOARD, AFT = (0.0, 1.0, 0.0), (0.0, -1.0, 0.0), (-1.0, 0.0, 0.0)  # inward directions


@dataclasses.dataclass
class Layout:
    """What one seed drew (lengths in mm); `build` turns it into an ElementDictionary."""

    seed: int
    strips: bool  # webs given as 4 strips (reference style), else whole (sample style)
    deck_split: str  # "bays" (a plate per frame and girder bay), "strakes" or "whole"
    xs: list  # frame positions; xs[0] = 0 is the bulkhead
    ys: list  # girder lines; ys[0] = 0 and ys[-1] = B are the deck edges
    longis: list  # y of the longitudinals in each girder bay
    longi_webs: bool  # longitudinals as small webs, else as rods on the deck
    longi_height: float
    frame_heights: list  # one per frame (xs[1:])
    girder_heights: list  # one per girder line
    flanges: dict  # member ("longi", "frame", "girder", "bracket") -> whole width, 0: none
    flange_halves: bool  # flanges given as two halves meeting at the web (as G1 does)
    knuckle: float  # degrees the last girder bay slopes down, 0: flat
    warp: float  # mm the last frame bay rises at the far corner, 0: plane
    depth: float  # bulkhead depth
    tolerance: float
    edges: bool  # the deck outline also given as rods of kind "edge"
    continuous_longis: bool  # deck rods run through the frames, else end short of them
    hole_chance: float  # chance of an opening in a free cell of a web, deck or bulkhead
    line_clearance: float

    @property
    def length(self):
        return self.xs[-1]

    @property
    def breadth(self):
        return self.ys[-1]


def _rounded(value, step=10.0):
    return float(step * round(value / step))


def _height_range(rng, strip_range):
    """(lowest, highest) web height of a model: FULL_HEIGHTS in about a third of the seeds,
    else drawn inside it; a strip range (mm) fixes it to 4 times that range."""
    full = rng.random() < 0.35
    lo = float(rng.choice([80.0, 100.0, 120.0, 150.0, 200.0]))
    hi = _rounded(rng.uniform(max(4.0 * lo, 500.0), FULL_HEIGHTS[1]))
    if strip_range is not None:
        return STRIPS_PER_WEB * float(strip_range[0]), STRIPS_PER_WEB * float(strip_range[1])
    return FULL_HEIGHTS if full else (lo, hi)


def _spacings(rng, count, mean, spread=0.1):
    return [_rounded(mean * rng.uniform(1.0 - spread, 1.0 + spread)) for _ in range(count)]


def _positions(spacings):
    return [0.0] + list(np.cumsum(spacings).astype(float))


def _clear_of(height, others, lo, hi):
    """The height nearest `height` within [lo, hi] that differs from every one of `others` by
    HEIGHT_CLEARANCE or more (None where there is none)."""
    candidates = np.arange(lo, hi + 1e-9, 10.0)
    good = [c for c in candidates if all(abs(c - o) >= HEIGHT_CLEARANCE for o in others)]
    if not good:
        return None
    return float(min(good, key=lambda c: abs(c - height)))


def _estimate_per_bay(ny, longis_per_bay, strips, longi_webs, halves, deck_split):
    webs = ny + (ny + 1) + (ny * longis_per_bay if longi_webs else 0)
    per_web = STRIPS_PER_WEB if strips else 1
    flanges = webs * (1.6 if halves else 0.8)
    deck = ny if deck_split == "bays" else (1 if deck_split == "strakes" else 0.2)
    return webs * per_web + flanges + deck + 0.3 * webs  # the last: whole webs with openings


def draw(seed, plates=DEFAULT_PLATES, strips=None, strip_range=None, bays=None):
    """The Layout of a seed: about `plates` plates (from an estimate; bays: the number of frame
    bays instead); strips True / False gives the webs as strips or whole (None: drawn);
    strip_range (lo, hi) in mm fixes the web heights to 4 lo .. 4 hi."""
    rng = np.random.default_rng(seed)
    drawn_strips = bool(rng.random() < 0.5)
    strips = drawn_strips if strips is None else bool(strips)
    lo, hi = _height_range(rng, strip_range)
    deck_split = str(rng.choice(["bays", "strakes", "whole"]))
    longi_webs = bool(rng.random() < 0.5 or lo <= 150.0)  # the smallest webs exist
    per_bay_longis = int(rng.integers(1, 4))
    halves = bool(rng.random() < 0.5)
    ny = int(np.clip(round(math.sqrt(max(plates, 1) / 25.0) + rng.uniform(-0.5, 0.5)), 1, 12))
    per_bay = _estimate_per_bay(ny, per_bay_longis, strips, longi_webs, halves, deck_split)
    fixed = 2 * ny + 2
    nx = bays or max(1, int(round((plates - fixed) / per_bay)))
    scale = min(1.0, max(SPACING_SCALE[0], hi / SPACING_SCALE[1]))
    frame_spacing = _rounded(scale * rng.uniform(1800.0, 3600.0))
    girder_spacing = _rounded(scale * rng.uniform(1600.0, 3600.0))
    knuckle_roll, knuckle, knuckle_width = rng.random(), rng.uniform(*KNUCKLE_ANGLES), \
        rng.uniform(0.3, 0.6)
    knuckle = float(knuckle) if ny >= 2 and knuckle_roll < 0.4 else 0.0
    warp_roll, warp = rng.random(), float(rng.uniform(*WARP_RISE))
    warp = warp if nx >= 2 and warp_roll < 0.35 else 0.0
    girder_bays = _spacings(rng, ny, girder_spacing)
    if knuckle:
        girder_bays[-1] = _rounded(girder_bays[-1] * knuckle_width)
    # the frame spacings come from a stream of their own: a model drawn again with another
    # number of bays keeps everything else
    xs = _positions(_spacings(np.random.default_rng([seed, 1]), nx, frame_spacing))
    ys = _positions(girder_bays)

    girder_heights, frame_heights = _heights(rng, lo, hi, len(ys), nx)
    longis = _longitudinals(rng, ys, per_bay_longis, 1200.0 * scale)
    flanges = _flanges(rng)
    depth = _rounded(max(girder_heights + frame_heights) + _knuckle_drop(knuckle, ys)
                     + rng.uniform(900.0, 2200.0))
    tolerance = float(0.5 * round(2.0 * rng.uniform(*TOLERANCES)))
    return Layout(
        seed=int(seed), strips=strips, deck_split=deck_split, xs=xs, ys=ys, longis=longis,
        longi_webs=longi_webs, longi_height=lo, frame_heights=frame_heights,
        girder_heights=girder_heights, flanges=flanges, flange_halves=halves, knuckle=knuckle,
        warp=warp, depth=depth, tolerance=tolerance, edges=bool(rng.random() < 0.5),
        continuous_longis=bool(rng.random() < 0.5), hole_chance=float(rng.uniform(0.3, 0.8)),
        line_clearance=float(rng.uniform(*LINE_CLEARANCE)))


def _heights(rng, lo, hi, girders, frames):
    """(girder heights, frame heights): the centre girder is the deepest member (hi), the
    others between the mean and hi; ordinary frames lower, every 2nd to 4th a deep web frame;
    every frame HEIGHT_CLEARANCE or more off every girder it crosses, and 100 mm or more over
    the longitudinals (lo) that end on it."""
    girder_heights = [_rounded(rng.uniform(0.5 * (lo + hi), hi)) for _ in range(girders)]
    girder_heights[girders // 2] = hi
    frame_low = max(lo + 100.0, lo + 0.25 * (hi - lo))
    frame_height = _rounded(rng.uniform(frame_low, max(frame_low, 0.5 * (lo + hi))))
    deep_height = _rounded(rng.uniform(frame_height, hi))
    deep_every = int(rng.integers(2, 5))
    frame_heights = []
    for i in range(frames):
        wanted = deep_height if (i + 1) % deep_every == 0 else frame_height
        height = _clear_of(wanted, girder_heights, frame_low, hi)
        if height is None:  # no room between the girders' heights: make room in the girders
            height = wanted
            girder_heights = [g if abs(g - height) >= HEIGHT_CLEARANCE
                              else height + HEIGHT_CLEARANCE for g in girder_heights]
        frame_heights.append(height)
    return girder_heights, frame_heights


def _longitudinals(rng, ys, count, least_bay):
    """y of the longitudinals in each girder bay at least least_bay wide: `count` of them,
    each up to 15 % of their pitch off the even spacing (odd offsets on the frames)."""
    rows = []
    for y0, y1 in zip(ys, ys[1:]):
        n = count if y1 - y0 >= least_bay else 0
        pitch = (y1 - y0) / (n + 1)
        rows.append([_rounded(y0 + (k + 1 + rng.uniform(-0.15, 0.15)) * pitch, 1.0)
                     for k in range(n)])
    return rows


def _flanges(rng):
    """Flange width per member (0: a flat bar): bracket flanges no wider than the girders',
    the longitudinals' 100 mm at most."""
    flanges = {}
    for member, chance in (("longi", 0.6), ("frame", 0.7), ("girder", 0.8), ("bracket", 0.5)):
        width = _rounded(rng.uniform(*FLANGE_WIDTHS), 5.0)
        flanges[member] = width if rng.random() < chance else 0.0
    if flanges["girder"]:
        flanges["bracket"] = min(flanges["bracket"], flanges["girder"])
    if flanges["longi"]:
        flanges["longi"] = min(flanges["longi"], 100.0)
    return flanges


def _knuckle_drop(knuckle, ys):
    return (ys[-1] - ys[-2]) * math.tan(math.radians(knuckle)) if knuckle else 0.0


def model(seed, plates=DEFAULT_PLATES, strips=None, strip_range=None):
    """The corpus model of a seed as an ElementDictionary, of about `plates` plates (10 to 15
    at least; see draw for the other parameters): drawn once from the estimate, then once more
    with the number of frame bays corrected by the plates the first draw gave."""
    layout = draw(seed, plates, strips, strip_range)
    d = build(layout)
    bays = len(layout.xs) - 1
    better = max(1, int(round(bays * plates / len(d.plates))))
    if better == bays:
        return d
    return build(draw(seed, plates, strips, strip_range, bays=better))


def build(layout):
    """The ElementDictionary of a Layout; its details (openings, brackets, short ends) are drawn
    from the layout's seed too, so one layout always gives one model."""
    return _Section(layout).build()


class _Section:
    """Builds one model: points shared by position, plates and rods numbered in order."""

    def __init__(self, layout):
        self.lay = layout
        self.rng = np.random.default_rng([layout.seed, 7])
        self.d = ElementDictionary(name="corpus_{}_{}".format(layout.seed, len(layout.xs) - 1))
        self.d.tolerance = layout.tolerance
        self._ids = {}
        self.deck_lines_x = {}  # x of a line across the deck -> (y0, y1) it spans
        self.trips = []  # (x, girder index, side, reach) of tripping brackets

    # --- numbering ---------------------------------------------------------------------------

    def point(self, xyz):
        key = tuple(round(float(c), 6) for c in xyz)
        pid = self._ids.get(key)
        if pid is None:
            pid = str(len(self._ids) + 1)
            self._ids[key] = pid
            self.d.points[pid] = np.array(key, dtype=float)
        return pid

    def plate(self, corners, kind, thickness, openings=(), strip_of=None):
        pid = str(len(self.d.plates) + 1)
        self.d.plates[pid] = Plate(pid, [self.point(c) for c in corners], kind=kind,
                                   thickness=float(thickness), openings=list(openings),
                                   strip_of=strip_of)
        return pid

    def rod(self, start, end, kind="stiffener"):
        rid = str(len(self.d.rods) + 1)
        self.d.rods[rid] = Rod(rid, (self.point(start), self.point(end)), kind=kind)
        return rid

    # --- the deck surface --------------------------------------------------------------------

    def z(self, x, y):
        """Deck height: 0, minus the knuckled bay's slope, plus the warped bay's rise (bilinear
        in every deck cell, so lines along x or y on it are straight)."""
        lay = self.lay
        z = 0.0
        if lay.knuckle and y > lay.ys[-2]:
            z -= (y - lay.ys[-2]) * math.tan(math.radians(lay.knuckle))
        if lay.warp and x > lay.xs[-2]:
            z += lay.warp * (x - lay.xs[-2]) / (lay.xs[-1] - lay.xs[-2]) * y / lay.breadth
        return z

    def on_deck(self, x, y):
        return np.array([x, y, self.z(x, y)])

    def flat_bay(self, i):
        return not (self.lay.warp and i == len(self.lay.xs) - 2)

    def flat_girder_bay(self, j):
        return not (self.lay.knuckle and j == len(self.lay.ys) - 2)

    # --- the whole model ---------------------------------------------------------------------

    def build(self):
        self.plan_trips()
        self.frames()
        self.girders()
        self.longitudinals()
        self.bulkhead()
        self.brackets()
        self.deck()
        self.edges()
        self.hints()
        return self.d

    def plan_trips(self):
        """Tripping brackets: on some girders, between two flat frames at an odd offset."""
        lay = self.lay
        for j, y in enumerate(lay.ys):
            for i in range(len(lay.xs) - 1):
                if not self.flat_bay(i) or self.rng.random() > 0.3:
                    continue
                side = 1.0 if j == 0 else (-1.0 if j == len(lay.ys) - 1 else
                                           float(self.rng.choice([-1.0, 1.0])))
                bay = j if side > 0 else j - 1
                if not self.flat_girder_bay(bay):
                    continue
                lines = [lay.ys[bay], lay.ys[bay + 1]] + lay.longis[bay]
                room = min(abs(v - y) for v in lines if abs(v - y) > 1e-6)
                reach = _rounded(min(0.6 * room, 0.8 * lay.girder_heights[j]))
                x0, x1 = lay.xs[i], lay.xs[i + 1]
                x = _rounded(x0 + self.rng.uniform(0.3, 0.7) * (x1 - x0), 1.0)
                if reach >= 150.0:
                    self.trips.append((x, j, side, reach))

    def web(self, top0, top1, height, thickness, holes_at=None, flange=0.0, toward=None):
        """A web hanging `height` below its top edge top0 -> top1, as strips or whole, with
        openings in the intervals holes_at (model coordinates along the web, between its
        junctions) and its flange (toward: see flange)."""
        down = np.array([0.0, 0.0, -height])
        corners = [top0, top1, top1 + down, top0 + down]
        openings = self.web_openings(corners, height, holes_at) if holes_at is not None else []
        if self.lay.strips:
            if openings:
                self.plate(corners, "web", thickness, openings)
            for k in range(STRIPS_PER_WEB):
                a, b = down * k / STRIPS_PER_WEB, down * (k + 1) / STRIPS_PER_WEB
                self.plate([top0 + a, top1 + a, top1 + b, top0 + b], "web", thickness,
                           strip_of="")
        else:
            self.plate(corners, "web", thickness, openings)
        if flange:
            self.flange(top0 + down, top1 + down, flange, toward, thickness + 2.0)

    def flange(self, b0, b1, width, toward, thickness):
        """A flange on the free edge b0 -> b1 of a vertical plate: centred on it, or all on the
        side `toward` (a horizontal unit vector: the model's inside, at its edges); two halves
        if the layout says so."""
        if toward is not None:
            out = width * np.asarray(toward, dtype=float)
            self.plate([b0, b1, b1 + out, b0 + out], "flange", thickness)
            return
        normal = np.cross(b1 - b0, [0.0, 0.0, 1.0])
        normal = normal / np.linalg.norm(normal)
        if self.lay.flange_halves:
            half = 0.5 * width * normal
            self.plate([b0, b1, b1 + half, b0 + half], "flange", thickness)
            self.plate([b0 - half, b1 - half, b1, b0], "flange", thickness)
        else:
            half = 0.5 * width * normal
            self.plate([b0 - half, b1 - half, b1 + half, b0 + half], "flange", thickness)

    # --- members -----------------------------------------------------------------------------

    def frames(self):
        lay = self.lay
        last = len(lay.xs) - 1
        for i, (x, height) in enumerate(zip(lay.xs[1:], lay.frame_heights), start=1):
            toward = AFT if i == last else None
            for j, (y0, y1) in enumerate(zip(lay.ys, lay.ys[1:])):
                plain = self.flat_girder_bay(j) and (i < last or not lay.warp)
                holes = _free_intervals(y0, y1, lay.longis[j]) if plain else None
                self.web(self.on_deck(x, y0), self.on_deck(x, y1), height, 10.0, holes,
                         lay.flanges["frame"], toward)
                if height >= 600.0:
                    self.web_stiffeners(x, j, height)

    def web_stiffeners(self, x, j, height):
        """Vertical stiffeners on a deep frame in line with the longitudinals, some ending a
        few mm short of the flange."""
        lay = self.lay
        for y in lay.longis[j]:
            top = self.z(x, y)
            start = top - (lay.longi_height if lay.longi_webs else 0.0)
            end = top - height + self.short()
            self.rod([x, y, start], [x, y, end])

    def short(self):
        """How far a stiffener end stops short of its plate: 0, or a few mm within the
        tolerance."""
        if self.rng.random() < 0.5:
            return 0.0
        return float(np.round(self.lay.tolerance * self.rng.uniform(*SHORT_BY), 2))

    def girders(self):
        lay = self.lay
        for j, (y, height) in enumerate(zip(lay.ys, lay.girder_heights)):
            toward = self.inward(j)
            for i, (x0, x1) in enumerate(zip(lay.xs, lay.xs[1:])):
                trips = [t[0] for t in self.trips if t[1] == j and x0 < t[0] < x1]
                holes = _free_intervals(x0, x1, trips) if self.flat_bay(i) else None
                self.web(self.on_deck(x0, y), self.on_deck(x1, y), height, 12.0, holes,
                         lay.flanges["girder"], toward)

    def inward(self, j):
        """The model's inside seen from girder line j: +y, -y, or None inside the deck."""
        return PORT if j == 0 else (STARBOARD if j == len(self.lay.ys) - 1 else None)

    def longitudinals(self):
        lay = self.lay
        for row in lay.longis:
            for y in row:
                for x0, x1 in zip(lay.xs, lay.xs[1:]):
                    if lay.longi_webs:
                        self.web(self.on_deck(x0, y), self.on_deck(x1, y), lay.longi_height, 8.0,
                                 None, lay.flanges["longi"])
                        continue
                    start = 0.0 if lay.continuous_longis else self.short()
                    end = 0.0 if lay.continuous_longis else self.short()
                    self.rod(self.on_deck(x0 + start, y), self.on_deck(x1 - end, y))

    def bulkhead(self):
        """The bulkhead at x = 0, a plate per girder bay, with vertical stiffeners in line with
        the longitudinals (below the longitudinal webs that end on it), some ending short of
        the deck."""
        lay = self.lay
        top_free = lay.longi_height if lay.longi_webs else 0.0
        for j, (y0, y1) in enumerate(zip(lay.ys, lay.ys[1:])):
            t0, t1 = self.on_deck(0.0, y0), self.on_deck(0.0, y1)
            corners = [t0, t1, [0.0, y1, -lay.depth], [0.0, y0, -lay.depth]]
            openings = []
            if self.flat_girder_bay(j):
                for u0, u1 in _free_intervals(y0, y1, lay.longis[j]):
                    if self.rng.random() > 0.5 * lay.hole_chance:
                        continue
                    box = (u0 - y0, u1 - y0, top_free, lay.depth)
                    opening = self.opening(box, (False, False, False, True))
                    if opening is not None:
                        openings.append(opening)
            self.plate(corners, "plate", 9.0, openings)
            for y in lay.longis[j]:
                top = self.z(0.0, y) - (top_free or self.short())
                bottom = -lay.depth + self.short()
                self.rod([0.0, y, bottom], [0.0, y, top])

    def brackets(self):
        lay = self.lay
        width = lay.flanges["bracket"]
        for j, (y, height) in enumerate(zip(lay.ys, lay.girder_heights)):  # girder - bulkhead
            room = lay.depth + self.z(0.0, y) - height - 100.0
            if room < 200.0 or self.rng.random() > 0.6:
                continue
            drop = _rounded(self.rng.uniform(0.4, 0.9) * min(room, 1.2 * height))
            toe = _rounded(min(self.rng.uniform(0.6, 1.2) * drop, 0.4 * lay.xs[1]))
            top = self.on_deck(0.0, y)[2] - height
            toe_z = self.on_deck(toe, y)[2] - height
            corners = [[0.0, y, top], [toe, y, toe_z], [0.0, y, top - drop]]
            self.plate(corners, "plate", 11.0)
            if width:
                self.flange(np.array(corners[1]), np.array(corners[2]), width, self.inward(j),
                            12.0)
        for j in (0, len(lay.ys) - 1):  # frame - deck-edge girder
            inward = 1.0 if j == 0 else -1.0
            bay = 0 if j == 0 else len(lay.ys) - 2
            for x, height in zip(lay.xs[1:], lay.frame_heights):
                room = lay.girder_heights[j] - height - 100.0
                if room < 150.0 or self.rng.random() > 0.5 or x == lay.xs[-1]:
                    continue
                y = lay.ys[j]
                drop = _rounded(self.rng.uniform(0.5, 1.0) * room)
                reach = abs(lay.ys[bay + 1] - lay.ys[bay])
                toe_y = y + inward * _rounded(min(self.rng.uniform(0.8, 1.5) * drop, 0.4 * reach))
                self.plate([self.on_deck(x, y) + [0, 0, -height],
                            self.on_deck(x, toe_y) + [0, 0, -height],
                            self.on_deck(x, y) + [0, 0, -height - drop]], "plate", 10.0)
        for x, j, side, reach in self.trips:  # tripping brackets: girder - deck
            y = lay.ys[j]
            drop = _rounded(reach * self.rng.uniform(0.8, 1.2))
            drop = min(drop, 0.8 * lay.girder_heights[j])
            self.plate([self.on_deck(x, y), self.on_deck(x, y + side * reach),
                        self.on_deck(x, y) + [0.0, 0.0, -drop]], "plate", 10.0)
            lo, hi = sorted((y, y + side * reach))
            self.deck_lines_x.setdefault(x, []).append((lo, hi))

    def deck(self):
        """Deck plates over the frame and girder bays, merged as the layout's split says (warped
        bay cells stay single, the knuckled bay is a strake of its own), with openings in the
        cells between junction lines and 1 to 3 response points in cells without any."""
        lay = self.lay
        nx, ny = len(lay.xs) - 1, len(lay.ys) - 1
        flat_x = nx - 1 if lay.warp else nx
        flat_y = ny - 1 if lay.knuckle else ny
        groups = []
        for j in range(ny):
            for i in range(flat_x, nx):
                groups.append((i, i + 1, j, j + 1))
        if lay.deck_split == "bays":
            groups += [(i, i + 1, j, j + 1) for i in range(flat_x) for j in range(ny)]
        elif lay.deck_split == "strakes" or flat_y == 0:
            groups += [(0, flat_x, j, j + 1) for j in range(ny)]
        else:
            groups.append((0, flat_x, 0, flat_y))
            groups += [(0, flat_x, j, j + 1) for j in range(flat_y, ny)]
        free_cells = []
        for i0, i1, j0, j1 in groups:
            if i0 >= i1:
                continue
            x0, x1, y0, y1 = lay.xs[i0], lay.xs[i1], lay.ys[j0], lay.ys[j1]
            corners = [self.on_deck(x0, y0), self.on_deck(x1, y0), self.on_deck(x1, y1),
                       self.on_deck(x0, y1)]
            openings = []
            if i1 <= flat_x:
                cells = self.deck_cells(x0, x1, y0, y1)
                frame = frame_of(np.array(corners))
                openings, empty = self.deck_openings(cells, frame, (x0, x1, y0, y1))
                free_cells += empty
            self.plate(corners, "plate", 11.0, openings)
        for k in range(min(len(free_cells), int(self.rng.integers(1, 4)))):
            cx0, cx1, cy0, cy1 = free_cells[int(self.rng.integers(len(free_cells)))]
            x = cx0 + (cx1 - cx0) * self.rng.uniform(0.3, 0.7)
            y = cy0 + (cy1 - cy0) * self.rng.uniform(0.3, 0.7)
            self.d.response_points[str(k + 1)] = self.on_deck(_rounded(x, 1.0),
                                                              _rounded(y, 1.0))

    def deck_cells(self, x0, x1, y0, y1):
        """(x0, x1, y0, y1, which sides are the plate's outline) of the deck between the lines
        on it: frames, girders, longitudinals and tripping brackets."""
        lay = self.lay
        xl = sorted({x for x in lay.xs if x0 < x < x1}
                    | {x for x, spans in self.deck_lines_x.items() if x0 < x < x1
                       and any(lo < y1 and hi > y0 for lo, hi in spans)})
        yl = sorted({y for y in lay.ys if y0 < y < y1}
                    | {y for row in lay.longis for y in row if y0 < y < y1})
        xb, yb = [x0] + xl + [x1], [y0] + yl + [y1]
        cells = []
        for a, b in zip(xb, xb[1:]):
            for c, e in zip(yb, yb[1:]):
                cells.append((a, b, c, e, (a == x0, b == x1, c == y0, e == y1)))
        return cells

    def deck_openings(self, cells, frame, extent):
        """Openings in some deck cells (a cell's box in the plate frame, clear of its lines);
        returns (openings, the cells left without one)."""
        openings, empty = [], []
        for cx0, cx1, cy0, cy1, outline in cells:
            lo = _local(frame, self.on_deck(cx0, cy0))
            hi = _local(frame, self.on_deck(cx1, cy1))
            opening = None
            if self.rng.random() < 0.4 * self.lay.hole_chance:
                opening = self.opening((lo[0], hi[0], lo[1], hi[1]), outline, deck=True)
            if opening is None:
                empty.append((cx0, cx1, cy0, cy1))
            else:
                openings.append(opening)
        return openings, empty

    def web_openings(self, corners, height, intervals):
        """Lightening holes inside a web's inner half height, one style along the web, in the
        intervals along it clear of junctions (long intervals hold several)."""
        frame = frame_of(np.array(corners, dtype=float))
        if height < 250.0:
            return []
        start = _local(frame, corners[0])[0]
        end = _local(frame, corners[1])[0]
        origin_u = corners[0]
        style = self.style(deck=False)
        openings = []
        for a, b in intervals:
            ua = _local(frame, _along(origin_u, corners[1], a))[0]
            ub = _local(frame, _along(origin_u, corners[1], b))[0]
            ua, ub = sorted((ua, ub))
            pieces = max(1, int((ub - ua) // (1.6 * height)))
            step = (ub - ua) / pieces
            for k in range(pieces):
                if self.rng.random() > self.lay.hole_chance:
                    continue
                u0, u1 = ua + k * step, ua + (k + 1) * step
                outline = (abs(u0 - start) < 1e-6, abs(u1 - end) < 1e-6, False, False)
                opening = self.opening((u0, u1, 0.2 * height, 0.8 * height), outline,
                                       style=style, band=True)
                if opening is not None:
                    openings.append(opening)
        return openings

    def style(self, deck):
        """(kind, phi) of an opening: every kind, rotated 0, +-90 or an odd angle (decks turn
        more of theirs than webs)."""
        kind = str(self.rng.choice(OPENING_KINDS))
        roll = self.rng.random()
        if roll < (0.4 if deck else 0.6):
            phi = 0.0
        elif roll < (0.7 if deck else 0.85):
            phi = float(self.rng.choice([90.0, -90.0]))
        else:
            phi = float(self.rng.choice(ODD_ANGLES))
        return kind, phi

    def opening(self, box, outline, style=None, deck=False, band=False):
        """A ParametricOpening inside box (u0, u1, v0, v1) of its plate's frame, clear of the
        box's sides by the layout's line clearance (band: a web's hole band, the opening
        centred in it and clear of its ends only); now and then a few mm from a side that is
        the plate's outline (outline: flags for u0, u1, v0, v1). None if it does not fit."""
        kind, phi = style or self.style(deck)
        c = self.lay.line_clearance
        clear = [c, c, 0.0, 0.0] if band else [c] * 4
        near = None
        sides = [k for k in range(4) if outline[k]]
        if sides and self.rng.random() < 0.3:
            near = int(self.rng.choice(sides))
            clear[near] = max(2.0 * self.lay.tolerance + 2.0, self.rng.uniform(*NEAR_EDGE))
        u0, u1, v0, v1 = box
        width, height = u1 - u0 - clear[0] - clear[1], v1 - v0 - clear[2] - clear[3]
        if width < 60.0 or height < 60.0:
            return None
        a, b, r = _shape(kind, self.rng)
        half_w, half_h = rotated_half_extents(phi, a, b, r)
        scale = self.rng.uniform(0.45, 0.95) * min(width / (2 * half_w), height / (2 * half_h))
        a, b, r = (round(a * scale, 1), round(b * scale, 1), round(r * scale, 1))
        if max(a, b) + 2 * r < 40.0 or (r and r < 10.0):
            return None
        half_w, half_h = rotated_half_extents(phi, a, b, r)
        lo_u, hi_u = u0 + clear[0] + half_w, u1 - clear[1] - half_w
        lo_v, hi_v = v0 + clear[2] + half_h, v1 - clear[3] - half_h
        x = {0: lo_u, 1: hi_u}.get(near, self.rng.uniform(lo_u, hi_u))
        y = {2: lo_v, 3: hi_v}.get(near, self.rng.uniform(lo_v, hi_v))
        if band:
            y = 0.5 * (v0 + v1)  # lightening holes sit at the web's mid-height
        return ParametricOpening(round(x, 1), round(y, 1), phi, a, b, r)

    def edges(self):
        """The deck outline as rods of kind "edge" (as G1 gives it), one per cell side."""
        lay = self.lay
        if not lay.edges:
            return
        for xs, y in ((lay.xs, 0.0), (lay.xs, lay.breadth)):
            for x0, x1 in zip(xs, xs[1:]):
                self.rod(self.on_deck(x0, y), self.on_deck(x1, y), kind="edge")
        for ys, x in ((lay.ys, 0.0), (lay.ys, lay.length)):
            for y0, y1 in zip(ys, ys[1:]):
                self.rod(self.on_deck(x, y0), self.on_deck(x, y1), kind="edge")

    def hints(self):
        """Hints as the reference reader fills them: strip widths (one per web line) when the
        webs are strips, web heights when whole; min / max by the reference rule."""
        lay = self.lay
        heights = list(lay.frame_heights) + list(lay.girder_heights)
        if lay.longi_webs:
            heights += [lay.longi_height] * sum(len(row) for row in lay.longis)
        widths = [h / STRIPS_PER_WEB for h in heights]
        min_size = 0.5 * (min(widths) + max(widths))
        self.d.hints = MeshHints(min_size=min_size, max_size=1.5 * min_size)
        if lay.strips:
            self.d.hints.strip_widths = widths
        else:
            self.d.hints.web_heights = [float(h) for h in heights]


def _shape(kind, rng):
    """(a, b, r) of an opening of `kind` at an arbitrary scale (about 1 across)."""
    q = rng.uniform(0.25, 0.6)
    if kind == "circle":
        return 0.0, 0.0, 0.5
    if kind == "slot":
        return 1.0 - q, 0.0, 0.5 * q
    if kind == "upright slot":
        return 0.0, 1.0 - q, 0.5 * q
    if kind == "rounded":
        r = rng.uniform(0.1, 0.3) * q
        return 1.0 - 2 * r, q + 0.3 - 2 * r, r
    return 1.0, q + 0.3, 0.0


def _free_intervals(lo, hi, junctions):
    """The intervals of [lo, hi] between the junction positions inside it."""
    cuts = [lo] + sorted(j for j in junctions if lo < j < hi) + [hi]
    return list(zip(cuts, cuts[1:]))


def _along(a, b, u):
    """The point at coordinate u of the line a -> b, where u runs like the model's axis that
    the line follows (x for girders, y for frames)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    axis = int(np.argmax(np.abs(b - a)[:2]))
    t = (u - a[axis]) / (b[axis] - a[axis])
    return a + t * (b - a)


def _local(frame, xyz):
    origin, ex, ey = frame
    rel = np.asarray(xyz, dtype=float) - origin
    return float(rel @ ex), float(rel @ ey)


# --- what a model holds ----------------------------------------------------------------------


def describe(d):
    """What a dictionary holds, measured on its geometry (any dictionary, not only the
    corpus's): counts by kind, web heights and strip widths (a strip is a quarter of its web),
    flange widths, brackets (3-corner plates), knuckles (angles between plates sharing an edge,
    other than flat or square), warped plates, openings by kind and rotation and how close they
    come to their plate's outline, T-junctions (plate corners on another plate's edge, off its
    corners) and rod ends short of a plate edge (within the tolerance, not on it)."""
    whole, strips, flanges = [], [], []
    for plate in d.plates.values():
        if plate.kind in ("web", "flange"):
            short = _short_side(d, plate)
            if plate.kind == "flange":
                flanges.append(short)
            elif plate.strip_of is not None:
                strips.append(short)
            else:
                whole.append(short)
    heights = whole + [STRIPS_PER_WEB * w for w in strips]
    segments, owners = _edge_segments(d)
    openings = [(plate, o) for plate in d.plates.values() for o in plate.openings
                if isinstance(o, ParametricOpening)]
    return {
        "name": d.name,
        "plates": len(d.plates),
        "plates_by_kind": _count(p.kind for p in d.plates.values()),
        "rods_by_kind": _count(r.kind for r in d.rods.values()),
        "points": len(d.points),
        "response_points": len(d.response_points),
        "webs_as_strips": len(strips),
        "whole_webs": len(whole),
        "web_heights": _span(heights),
        "strip_widths": _span(strips),
        "flange_widths": _span(flanges),
        "brackets": sum(1 for p in d.plates.values() if len(p.corners) == 3),
        "knuckle_angles": _span(_knuckles(d)),
        "warped_plates": sum(1 for p in d.plates.values() if d.is_warped(p)),
        "openings": len(openings),
        "opening_kinds": _count(_opening_kind(o) for _, o in openings),
        "opening_rotations": _count(_rotation(o.phi) for _, o in openings),
        "opening_least_clearance": _span([_clearance(d, p, o) for p, o in openings]),
        "t_junctions": _t_junctions(d, segments, owners),
        "short_rod_ends": _short_ends(d, segments),
        "tolerance": d.tolerance,
        "min_size": d.hints.min_size,
        "max_size": d.hints.max_size,
        "area": float(sum(d.plate_area(p) for p in d.plates.values())),
    }


def _count(values):
    out = {}
    for value in values:
        out[value] = out.get(value, 0) + 1
    return dict(sorted(out.items()))


def _span(values):
    values = [float(v) for v in values]
    return [min(values), max(values)] if values else None


def _short_side(d, plate):
    corners = d.corner_array(plate)
    lengths = np.linalg.norm(np.roll(corners, -1, axis=0) - corners, axis=1)
    return float(np.min(lengths))


def _normal(d, plate):
    c = d.corner_array(plate)
    n = np.cross(c[1] - c[0], c[-1] - c[0])
    return n / np.linalg.norm(n)


def _knuckles(d):
    """Angles (degrees, 2 to 80) between the planes of plates sharing an edge."""
    by_edge = {}
    for plate in d.plates.values():
        if d.is_warped(plate):
            continue
        n = len(plate.corners)
        for k in range(n):
            key = frozenset((plate.corners[k], plate.corners[(k + 1) % n]))
            by_edge.setdefault(key, []).append(plate)
    angles = set()
    for plates in by_edge.values():
        for i in range(len(plates)):
            for j in range(i + 1, len(plates)):
                cos = abs(float(_normal(d, plates[i]) @ _normal(d, plates[j])))
                angle = math.degrees(math.acos(min(1.0, cos)))
                if 2.0 < angle < 80.0:
                    angles.add(round(angle, 3))
    return sorted(angles)


def _opening_kind(o):
    if o.r == 0.0:
        return "rectangle"
    if o.a == 0.0 and o.b == 0.0:
        return "circle"
    if o.a == 0.0 or o.b == 0.0:
        return "slot"
    return "rounded"


def _rotation(phi):
    phi = (phi + 180.0) % 360.0 - 180.0
    if phi == 0.0:
        return "0"
    if abs(phi) == 90.0:
        return "+-90"
    return "odd"


def _clearance(d, plate, opening):
    """Least distance (mm) from an opening's outline to its plate's outline, in the plate frame
    (by the rotated bounding box of a rounded rectangle, exact for the plate's straight sides
    along the frame's axes)."""
    frame = d.plate_frame(plate)
    uv = np.array([_local(frame, c) for c in d.corner_array(plate)])
    half_w, half_h = opening.half_extents()
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    return float(min(opening.x - half_w - lo[0], hi[0] - opening.x - half_w,
                     opening.y - half_h - lo[1], hi[1] - opening.y - half_h))


def _edge_segments(d):
    a, b, owners = [], [], []
    for plate in d.plates.values():
        c = d.corner_array(plate)
        a.append(c)
        b.append(np.roll(c, -1, axis=0))
        owners += [plate.id] * len(c)
    if not a:
        return (np.zeros((0, 3)), np.zeros((0, 3))), []
    return (np.vstack(a), np.vstack(b)), owners


def _distances(points, segments):
    """(distance, parameter t) of every point (P, 3) to every segment (S): (P, S) arrays."""
    a, b = segments
    ab = b - a
    length2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    rel = points[:, None, :] - a[None, :, :]
    t = np.einsum("psk,sk->ps", rel, ab) / length2
    closest = a[None, :, :] + np.clip(t, 0.0, 1.0)[:, :, None] * ab[None, :, :]
    return np.linalg.norm(points[:, None, :] - closest, axis=2), t


def _chunks(count, size=256):
    return [slice(k, min(k + size, count)) for k in range(0, count, size)]


def _t_junctions(d, segments, owners):
    """Plate corners lying on another plate's edge strictly between its ends."""
    ids = sorted({c for p in d.plates.values() for c in p.corners})
    if not ids or not owners:
        return 0
    xyz = np.array([d.points[i] for i in ids])
    a, b = segments
    length = np.linalg.norm(b - a, axis=1)
    eps = 1e-6 * max(float(np.ptp(xyz)), 1.0)
    found = 0
    for part in _chunks(len(ids)):
        dist, t = _distances(xyz[part], segments)
        inner = (dist <= eps) & (t * length > eps) & ((1.0 - t) * length > eps)
        found += int(np.count_nonzero(inner.any(axis=1)))
    return found


def _short_ends(d, segments):
    """Rod ends within the tolerance of a plate edge but not on it (nor on a plate corner)."""
    ends = np.array([d.points[e] for r in d.rods.values() for e in r.ends]).reshape(-1, 3)
    if not len(ends) or not len(segments[0]):
        return 0
    eps = 1e-6 * max(float(np.ptp(ends)), 1.0)
    found = 0
    for part in _chunks(len(ends)):
        dist, _ = _distances(ends[part], segments)
        least = dist.min(axis=1)
        found += int(np.count_nonzero((least > eps) & (least <= d.tolerance)))
    return found


# --- the invariants every corpus model's mesh must meet ----------------------------------------

DENSITY_LIMIT = 1.0  # elements x min_size**2 / meshed area
LAMBDA_FLOOR = 95.0  # % cs-conforming elements


def element_density(report, mesh=None):
    """elements x min_size**2 / meshed area: report.json's "element_density" where it has one,
    else computed from the report's element count and minimum size and the mesh's area."""
    if report.get("element_density") is not None:
        return float(report["element_density"])
    if mesh is None:
        return None
    min_size = report.get("refinement", {}).get("min_size")
    area = shell_area(mesh)
    if not min_size or not area:
        return None
    return float(report["elements"]) * float(min_size) ** 2 / area


def shell_area(mesh):
    """Total area (mm2) of a ShellMesh's quads (two triangles each) and triangles."""
    nodes = np.asarray(mesh.nodes, dtype=float)
    total = 0.0
    quads = np.asarray(mesh.quads, dtype=int).reshape(-1, 4)
    triangles = np.asarray(mesh.triangles, dtype=int).reshape(-1, 3)
    for tri in (quads[:, [0, 1, 2]], quads[:, [0, 2, 3]], triangles):
        if len(tri):
            p = nodes[tri]
            total += 0.5 * float(np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]),
                                                axis=1).sum())
    return total


def failed_invariants(report, mesh=None):
    """The invariants a corpus model's mesh fails (empty: all hold): every conformity check
    passing, element_density <= DENSITY_LIMIT, lambda >= LAMBDA_FLOOR."""
    failed = ["check {}".format(name) for name, entry in sorted(report.get("checks", {}).items())
              if not entry.get("passed")]
    density = element_density(report, mesh)
    if density is None or density > DENSITY_LIMIT:
        failed.append("element_density {}".format("unknown" if density is None
                                                  else "{:.2f} > {:g}".format(density,
                                                                             DENSITY_LIMIT)))
    if report.get("lambda") is None:
        failed.append("lambda unknown")
    elif report["lambda"] < LAMBDA_FLOOR:
        failed.append("lambda {:.1f} < {:g}".format(report["lambda"], LAMBDA_FLOOR))
    return failed
