"""The element dictionary: the structure as plain data that every stage of the pipeline speaks.

Points are named positions (mm). Plates are planar (or warped 4-corner) polygons over point ids,
with a kind, a thickness and openings. Rods are straight stiffeners or free edges between two
point ids. Response points are positions that must become mesh nodes. See DOMAIN.md.
"""

import dataclasses
import math

import numpy as np

PLATE_KINDS = ("plate", "web", "flange")
ROD_KINDS = ("stiffener", "edge")
BEAM_KINDS = ("stiffener",)  # rods that become beam elements; an edge is a mesh line only
DEFAULT_TOLERANCE = 1.0  # mm: fuzzy value of the Boolean refinement
DEFAULT_WEB_RATIO = 4.0  # long side / short side above which a plate is a web
WARP_TOLERANCE = 1e-6  # relative out-of-plane distance above which 4 corners are warped
RELATIVE_EPS = 1e-9  # relative: a length up to this fraction of its model's size is zero
POINT_EPS = 1e-7  # mm: two points closer than this are one (OpenCASCADE's Precision::Confusion)


class DictionaryError(ValueError):
    """Bad input: one or more problems, each naming the element at fault."""

    def __init__(self, problems):
        self.problems = list(problems) if not isinstance(problems, str) else [problems]
        super().__init__("; ".join(self.problems))


@dataclasses.dataclass(frozen=True)
class Segment:
    """One piece of an exact opening outline: a line (2 points) or a circular arc (start, a
    point on the arc, end), in global coordinates."""

    kind: str  # "line" | "arc"
    points: tuple  # tuple of (x, y, z) tuples

    def length(self):
        p = np.asarray(self.points, dtype=float)
        if self.kind == "line":
            return float(np.linalg.norm(p[1] - p[0]))
        centre, radius, sweep = arc_geometry(p[0], p[1], p[2])
        return radius * sweep


def length_tolerance(size):
    """The length (mm) up to which a length is zero in a model (or frame) of this size: what
    round-off leaves of a zero, never geometry."""
    return max(RELATIVE_EPS * float(size), POINT_EPS)


def _vec(v):
    return tuple(float(c) for c in v)


def _sub(p, q):
    return (p[0] - q[0], p[1] - q[1], p[2] - q[2])


def _dot(p, q):
    return p[0] * q[0] + p[1] * q[1] + p[2] * q[2]


def _cross(p, q):
    return (p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0])


def arc_geometry(start, through, end):
    """Centre, radius and swept angle (radians) of the arc start -> through -> end.

    Plain float arithmetic on the three points (numpy's overhead on 3-vectors dominated the
    validation of models with thousands of openings)."""
    a, b, c = _vec(start), _vec(through), _vec(end)
    ab, ac = _sub(b, a), _sub(c, a)
    normal = _cross(ab, ac)
    nn = _dot(normal, normal)
    k1, k2 = _dot(ac, ac), _dot(ab, ab)
    if nn <= RELATIVE_EPS**2 * k1 * k2:  # sin(b - a, c - a) of 1e-9 or less: one line
        raise ValueError("arc through collinear points")
    t1, t2 = _cross(normal, ab), _cross(ac, normal)
    centre = tuple(a[i] + (k1 * t1[i] + k2 * t2[i]) / (2.0 * nn) for i in range(3))
    u = _sub(a, centre)
    radius = math.sqrt(_dot(u, u))
    norm = math.sqrt(nn)
    unit = (normal[0] / norm, normal[1] / norm, normal[2] / norm)
    w = _cross(unit, u)
    d = _sub(c, centre)
    sweep = math.atan2(_dot(d, w), _dot(d, u)) % (2 * math.pi)
    if sweep == 0.0:
        sweep = 2 * math.pi
    return np.array(centre), radius, sweep


@dataclasses.dataclass
class ParametricOpening:
    """The reference files' opening, in its plate's local frame: a rounded rectangle with
    straight lengths a (along the rotated x) and b, corner radius r, centre (x, y), rotation phi
    in degrees. a = b = 0 is a circle of radius r, r = 0 an a x b rectangle, a = 0 or b = 0 a
    slot (upright or lying)."""

    x: float
    y: float
    phi: float = 0.0
    a: float = 0.0
    b: float = 0.0
    r: float = 0.0

    def sides(self):
        """(a, b, r) with each length within round-off of zero set to 0. The tolerance is
        relative to the opening's reach in its plate frame (|x| + |y| + a + b + 2 r), where its
        outline is computed: a side of 1e-13 mm is no side, not a line OCC cannot build."""
        values = (self.a, self.b, self.r)
        eps = length_tolerance(abs(self.x) + abs(self.y) + sum(abs(v) for v in values))
        return tuple(0.0 if abs(v) <= eps else float(v) for v in values)

    def problem(self):
        """Why the format does not allow this opening (None where it does): a negative length,
        or r = 0 with a or b = 0 (a line or a point, no area)."""
        a, b, r = self.sides()
        negative = ["{} = {:g}".format(k, v) for k, v in zip("abr", (a, b, r)) if v < 0]
        if negative:
            return "negative size {}".format(", ".join(negative))
        if r == 0.0 and (a == 0.0 or b == 0.0):
            zero = " and ".join(k for k, v in zip("ab", (a, b)) if v == 0.0)
            return ("zero area: r = 0 with {} = 0 (a rectangle needs a > 0 and b > 0, a slot "
                    "or a circle r > 0)".format(zero))
        return None

    def area(self):
        a, b, r = self.sides()
        return a * b + 2.0 * r * (a + b) + math.pi * r**2

    def half_extents(self):
        """(half width, half height) of the box round the outline in the plate frame."""
        return rotated_half_extents(self.phi, self.a, self.b, self.r)

    def local_outline(self):
        """Exact outline in the plate frame (2D): list of (kind, [(x, y), ...]),
        counter-clockwise. Consecutive segments share their end points exactly (the same
        tuples), and a straight side is there only where its length (a or b) is not zero."""
        a, b, r = self.sides()
        a2, b2 = a / 2.0, b / 2.0
        cos, sin = math.cos(math.radians(self.phi)), math.sin(math.radians(self.phi))

        def place(u, v):
            return (self.x + cos * u - sin * v, self.y + sin * u + cos * v)

        if r == 0.0:
            corners = [place(u, v) for u, v in ((-a2, -b2), (a2, -b2), (a2, b2), (-a2, b2))]
            return [("line", [corners[i], corners[(i + 1) % 4]]) for i in range(4)]
        half = r * math.sqrt(0.5)
        if a == 0.0 and b == 0.0:
            east, west = place(r, 0.0), place(-r, 0.0)
            return [("arc", [east, place(half, half), west]),
                    ("arc", [west, place(-half, -half), east])]
        # Corner i: an arc about centres[i] from directions[i] to directions[i + 1], then the
        # straight side to corner i + 1 (right, top, left, bottom: lengths b, a, b, a).
        centres = [(a2, -b2), (a2, b2), (-a2, b2), (-a2, -b2)]
        directions = [(0.0, -1.0), (1.0, 0.0), (0.0, 1.0), (-1.0, 0.0)]
        straight = [b, a, b, a]
        first = place(centres[0][0], centres[0][1] - r)
        start, segments = first, []
        for i, (cx, cy) in enumerate(centres):
            (u0, v0), (u1, v1) = directions[i], directions[(i + 1) % 4]
            mid = place(cx + half * (u0 + u1), cy + half * (v0 + v1))
            nxt_x, nxt_y = centres[(i + 1) % 4]
            nxt = first if i == 3 else place(nxt_x + r * u1, nxt_y + r * v1)
            if straight[i] > 0.0:
                end = place(cx + r * u1, cy + r * v1)
                segments.append(("arc", [start, mid, end]))
                segments.append(("line", [end, nxt]))
            else:
                segments.append(("arc", [start, mid, nxt]))
            start = nxt
        return segments

    def segments(self, frame):
        """Exact outline in global coordinates, given the plate frame (origin, ex, ey)."""
        origin, ex, ey = frame
        out = []
        for kind, pts in self.local_outline():
            out.append(
                Segment(kind, tuple(tuple(origin + u * ex + v * ey) for u, v in pts))
            )
        return out


def rotated_half_extents(phi, a, b, r):
    """(half width, half height) along the frame's axes of a rounded rectangle of straight
    lengths a and b and corner radius r rotated by phi degrees (its bounding box's halves)."""
    c, s = abs(math.cos(math.radians(phi))), abs(math.sin(math.radians(phi)))
    return c * a / 2 + s * b / 2 + r, s * a / 2 + c * b / 2 + r


@dataclasses.dataclass
class OutlineOpening:
    """An opening given by its exact outline (lines and arcs in global coordinates), as read from
    a FreeCAD face's inner wire."""

    outline: list  # list of Segment, closed, in order

    def segments(self, frame=None):
        return list(self.outline)

    def area(self, frame):
        return outline_area(self.outline, frame)


def outline_area(segments, frame):
    """Area enclosed by a closed outline of lines and arcs, measured in the plate plane."""
    origin, ex, ey = frame
    total = 0.0
    normal = np.cross(ex, ey)
    for seg in segments:
        p = np.asarray(seg.points, dtype=float)
        u = (p - origin) @ ex
        v = (p - origin) @ ey
        total += 0.5 * (u[0] * v[-1] - u[-1] * v[0])  # chord of the shoelace
        if seg.kind == "arc":
            centre, radius, sweep = arc_geometry(p[0], p[1], p[2])
            segment_area = 0.5 * radius**2 * (sweep - math.sin(sweep))
            turn = np.dot(np.cross(p[1] - p[0], p[2] - p[1]), normal)
            total += segment_area if turn > 0 else -segment_area
    return abs(total)


@dataclasses.dataclass
class Plate:
    """A plate: corners are point ids in order; thickness in mm (None: not given)."""

    id: str
    corners: list
    kind: str = "plate"
    thickness: float = None
    openings: list = dataclasses.field(default_factory=list)
    strip_of: str = None  # a web strip already: the id of its web, "" where unknown
    kind_reason: str = None  # why the reader chose the kind (app.kinds), shown in the report
    surface: str = None  # a curved plate's exact face as BREP text (a bilge radius): its
    # corners are the face's 4 vertices, and it is meshed on this surface, not on a patch


@dataclasses.dataclass
class Rod:
    """A straight stiffener, pillar or free edge between two point ids."""

    id: str
    ends: tuple
    kind: str = "stiffener"
    section: dict = None  # optional: {"area": mm2, "iy": mm4, "iz": mm4, "j": mm4}
    profile: str = None  # optional: a core.profiles string (FB200x10, -L150x90x9); wins over
    # section, and places the beam off the plate's mid-surface


@dataclasses.dataclass
class MeshHints:
    """Size hints: global bounds and the web heights (or strip widths) that drive sizing."""

    min_size: float = None
    max_size: float = None
    web_heights: list = dataclasses.field(default_factory=list)  # whole webs' heights
    strip_widths: list = dataclasses.field(default_factory=list)  # widths of web strips


@dataclasses.dataclass
class ElementDictionary:
    points: dict = dataclasses.field(default_factory=dict)  # id -> np.ndarray (3,)
    plates: dict = dataclasses.field(default_factory=dict)  # id -> Plate
    rods: dict = dataclasses.field(default_factory=dict)  # id -> Rod
    response_points: dict = dataclasses.field(default_factory=dict)  # id -> np.ndarray (3,)
    hints: MeshHints = dataclasses.field(default_factory=MeshHints)
    tolerance: float = DEFAULT_TOLERANCE
    units: str = "mm"
    name: str = ""
    fine_zones: list = dataclasses.field(default_factory=list)  # core.zones.FineZone

    def corner_array(self, plate):
        return np.array([self.points[c] for c in plate.corners], dtype=float)

    def rod_array(self, rod):
        return np.array([self.points[e] for e in rod.ends], dtype=float)

    def plate_frame(self, plate):
        """The local frame of DOMAIN.md: origin at corner 0, x to corner 1, y towards the last."""
        return frame_of(self.corner_array(plate))

    def plate_area(self, plate):
        """Analytic area: outline (projected on the plate plane) minus openings."""
        corners = self.corner_array(plate)
        frame = self.plate_frame(plate)
        gross = polygon_area(corners, frame)
        return gross - sum(opening_area(o, frame) for o in plate.openings)

    def is_warped(self, plate):
        return warp_of(self.corner_array(plate)) > WARP_TOLERANCE

    def counts(self):
        webs = [p for p in self.plates.values() if p.kind == "web"]
        return {
            "points": len(self.points),
            "plates": len(self.plates),
            "webs": len(webs),
            "openings": sum(len(p.openings) for p in self.plates.values()),
            "plates_with_openings": sum(1 for p in self.plates.values() if p.openings),
            "rods": len(self.rods),
            "stiffeners": sum(1 for r in self.rods.values() if r.kind == "stiffener"),
            "response_points": len(self.response_points),
        }

    def bounding_box(self):
        xyz = np.array(list(self.points.values()) or [[0.0, 0.0, 0.0]], dtype=float)
        return xyz.min(axis=0), xyz.max(axis=0)

    def length_tolerance(self):
        """Lengths up to this (mm) are zero in this model: length_tolerance of its size, the
        largest extent of its points, non-finite coordinates left out."""
        xyz = np.array([p for p in self.points.values()
                        if np.shape(p) == (3,) and np.all(np.isfinite(p))] or [[0.0] * 3],
                       dtype=float)
        return length_tolerance(float(np.max(np.ptp(xyz, axis=0))))


def frame_of(corners):
    origin = corners[0]
    ex = corners[1] - origin
    ex = ex / np.linalg.norm(ex)
    ey = corners[-1] - origin
    ey = ey - np.dot(ey, ex) * ex
    ey = ey / np.linalg.norm(ey)
    return origin, ex, ey


def polygon_area(corners, frame):
    origin, ex, ey = frame
    u = (corners - origin) @ ex
    v = (corners - origin) @ ey
    return 0.5 * abs(float(np.dot(u, np.roll(v, -1)) - np.dot(v, np.roll(u, -1))))


def opening_area(opening, frame):
    if isinstance(opening, ParametricOpening):
        return opening.area()
    return opening.area(frame)


def warp_of(corners):
    """Largest distance of a corner from the best-fit plane, relative to the plate's size."""
    if len(corners) < 4:
        return 0.0
    centred = corners - corners.mean(axis=0)
    size = float(np.max(np.linalg.norm(centred, axis=1)))
    if size <= POINT_EPS:
        return 0.0
    _, s, vt = np.linalg.svd(centred, full_matrices=False)  # not n x n: n log n plates
    return float(np.max(np.abs(centred @ vt[2]))) / size


def web_ratio(corners):
    """Long side over short side of a plate's bounding rectangle in its own plane."""
    frame = frame_of(corners)
    origin, ex, ey = frame
    u = (corners - origin) @ ex
    v = (corners - origin) @ ey
    width, height = float(np.ptp(u)), float(np.ptp(v))
    short = min(width, height)
    long_ = max(width, height)
    return math.inf if short <= length_tolerance(long_) else long_ / short
