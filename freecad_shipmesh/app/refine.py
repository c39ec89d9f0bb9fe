"""Geometry refinement in FreeCAD's OpenCASCADE: one fuzzy general fuse of all plates, rods, web
strip lines, virtual stiffeners and response points, so that every intersection, stiffener and
response point becomes a shared vertex or edge of a conforming compound (DOMAIN.md).

Provenance comes from the fuse's own history (the pieces of each input), never from geometry
guesses: each result face knows its plate, each result edge its rod or its role.
"""

import math
import time

import numpy as np

from ..freecad_path import ensure_freecad

ensure_freecad()

import FreeCAD  # noqa: E402
import Part  # noqa: E402

from ..core import bounds  # noqa: E402
from ..core import corners  # noqa: E402
from ..core import forked  # noqa: E402
from ..core import junctions  # noqa: E402
from ..core import rings  # noqa: E402
from ..core import zone_boxes  # noqa: E402
from ..core import zones  # noqa: E402
from ..core.dictionary import DictionaryError  # noqa: E402
from ..core.dictionary import ParametricOpening  # noqa: E402
from ..core.dictionary import arc_geometry  # noqa: E402
from ..core.dictionary import frame_of  # noqa: E402
from ..core.options import MeshOptions  # noqa: E402
from ..core.refined import RefinedStructure  # noqa: E402
from . import fuse  # noqa: E402
from . import shapes  # noqa: E402

CONFLICT_FRACTION = 0.5  # a strip line closer than this many strip widths to an opening is
# cut round it: the band beside the opening then keeps room for a ring of elements
MERGE_FRACTION = 0.5  # virtual stiffeners closer than this many strip widths are merged
ALIGN_GAP_FRACTION = 0.3  # T-junctions closer than this many min sizes count as aligned
ALIGN_ANGLE_TOLERANCE = 25.0  # degrees off 90 a face's corner may be to be aligned
MAX_ALIGN_ROUNDS = 4
DANGLING_REACH = 1.0  # of the min size: a junction ending closer than this to its face's
# boundary is carried on to it (see dangling_junctions)
FACES_APART_FROM = 500  # plates: from this many the plate faces are built by a forked copy
FORKED_FACE_SHARE = 0.75  # of the plate faces' cost (1 + 2 per opening) the copy takes: this
# process splits the webs meanwhile (130k sample, 3 runs each: the copy building all faces
# 3.9-4.0 s, three quarters 3.0-3.2 s, 0.7 of them 2.9-3.2 s)
MEASURES_APART_FROM = 2000  # result faces: from this many a forked copy measures them
MEASURE_COSTS = (2.9e-4, 8.5e-6, 2.5e-5)  # s: a face's area and centroid, an edge's centroid
# and length, an edge's share of the BREP export (130k sample: 6,838 faces 2.0 s, 37,598 edges
# 0.32 s, the export 0.94 s); they share the faces' measures out between the two processes
JOIN_TOLERANCE_FLOOR = 1e-5  # mm: a fused vertex with a larger tolerance bridged a gap
SURE_INSIDE = 1.0 - 1e-9  # of the tolerance: a distance this far inside it is no rounding
OUTLINE_SAMPLES = 32  # points per segment of a web opening's outline (its box, its ring fit)


def _vec(p):
    return FreeCAD.Vector(float(p[0]), float(p[1]), float(p[2]))


def _key(shape):
    return shape.hashCode()


class WebSplit:
    """The lines that split one web: strip lines along its length and virtual stiffeners across
    it beside each opening. Built in the web's own frame (u along its length, v across)."""

    def __init__(self, dictionary, plate, strips, covered_by=(), points=None, rings=False,
                 outlines=None):
        """`points`: the dictionary's points as one (N, 3) array, when the caller has it (one
        array for every web, not one a web). `rings`: lay structured rings round its
        openings where they fit (MeshOptions.opening_rings). `outlines`: the openings' points
        (opening_points), when the caller sampled every web's at once."""
        corners = dictionary.corner_array(plate)
        frame = frame_of(corners)  # dictionary.plate_frame: the openings' frame
        origin, ex, ey = frame
        uv = np.column_stack(((corners - origin) @ ex, (corners - origin) @ ey))
        if np.ptp(uv[:, 1]) > np.ptp(uv[:, 0]):
            ex, ey = ey, ex
            uv = uv[:, ::-1]
        self.origin, self.ex, self.ey = origin, ex, ey
        self.normal = np.cross(ex, ey)
        self.u0, self.v0 = uv.min(axis=0)
        self.u1, self.v1 = uv.max(axis=0)
        self.height = self.v1 - self.v0
        self.strip_width = self.height / strips
        self.rectangular = self._is_box(uv)
        self.corner_uv = uv
        if outlines is None:
            outlines = opening_points([(o, frame) for o in plate.openings])
        outlines = [self._outline_uv(p) for p in outlines]
        self.opening_boxes = [(p[:, 0].min(), p[:, 0].max(), p[:, 1].min(), p[:, 1].max())
                              for p in outlines]
        self.tolerance = max(dictionary.tolerance, 1e-6 * (self.u1 - self.u0))
        self.ring_openings = ([self._ring_opening(frame, o, p)
                               for o, p in zip(plate.openings, outlines)] if rings else [])
        self.levels = [self.v0 + k * self.strip_width for k in range(1, strips)]
        self.crossings, self.crossing_points = self._crossings(dictionary, points)
        self.plate_id = plate.id
        self.end_levels = ({}, {})  # level -> v where its strip line meets the end u0 / u1
        self.replaced = []
        if covered_by:
            self._take_levels(dictionary, covered_by)

    def _crossings(self, dictionary, points=None):
        """u of the points of the model that lie inside this web, off its own corners: where
        other plates or stiffeners meet it, lines across it exist already; and those points'
        (u, v) (a ring's box must not hold one: core.rings.layout)."""
        xyz = points if points is not None else np.array(
            list(dictionary.points.values()), dtype=float).reshape(-1, 3)
        tol = self.tolerance
        rel = xyz - self.origin
        off = np.abs(rel @ self.normal) <= tol
        u = rel @ self.ex
        v = rel @ self.ey
        inside = off & (u > self.u0 + tol) & (u < self.u1 - tol) & (v >= self.v0 - tol) & (
            v <= self.v1 + tol)
        return sorted(set(np.round(u[inside], 6))), np.column_stack((u[inside], v[inside]))

    def covering(self, corners, tol):
        """For plates of equal corner counts, their corners as one (P, K, 3) array: which lie
        in this web's plane and inside its outline box (every strip tested at once)."""
        rel = corners - self.origin
        u, v = rel @ self.ex, rel @ self.ey
        inside = (np.abs(rel @ self.normal) <= tol) & (u > self.u0 - tol) & (u < self.u1 + tol) & (
            v > self.v0 - tol) & (v < self.v1 + tol)
        return np.all(inside, axis=1)

    def _take_levels(self, dictionary, strips):
        """Strip lines where the dictionary's own strips of this web put them: each long side
        of a strip, carried to the web's ends. In a tapered web (strips of proportional
        widths) they slant: their level is their mean v, their ends are in end_levels."""
        span = self.v1 - self.v0
        tol = 1e-3 * span
        ends = self._long_lines(self.corner_uv, tol)
        lines = {}
        for other in strips:
            c = dictionary.corner_array(other)
            uv = np.column_stack(((c - self.origin) @ self.ex, (c - self.origin) @ self.ey))
            for v0, v1 in self._long_lines(uv, tol):
                if any(abs(v0 - e0) <= tol and abs(v1 - e1) <= tol for e0, e1 in ends):
                    continue  # the web's own edge
                lines.setdefault((round(v0 / tol), round(v1 / tol)), (v0, v1))
        if lines:
            levels = []
            for v0, v1 in sorted(lines.values(), key=lambda v: v[0] + v[1]):
                level = round(0.5 * (v0 + v1), 6)
                levels.append(level)
                if abs(v0 - v1) > tol:
                    self.end_levels[0][level], self.end_levels[1][level] = v0, v1
            self.levels = levels
            self.strip_width = span / (len(levels) + 1)
        self.replaced = [other.id for other in strips]

    def _long_lines(self, uv, tol):
        """(v at u0, v at u1) of each long side (more along u than across) of the polygon uv,
        carried to the web's ends."""
        out = []
        for (ua, va), (ub, vb) in zip(uv, np.roll(uv, -1, axis=0)):
            if abs(ub - ua) <= 3.0 * abs(vb - va) or abs(ub - ua) <= tol:
                continue
            slope = (vb - va) / (ub - ua)
            out.append((float(va + slope * (self.u0 - ua)), float(va + slope * (self.u1 - ua))))
        return out

    def v_at(self, level, u):
        """v of strip line `level` at u: straight between its ends (end_levels)."""
        va = self.end_levels[0].get(level, level)
        vb = self.end_levels[1].get(level, level)
        if va == vb:
            return va
        return va + (vb - va) * (u - self.u0) / (self.u1 - self.u0)

    def _is_box(self, uv):
        tol = 1e-6 * max(self.u1 - self.u0, self.v1 - self.v0)
        on_u = np.isclose(uv[:, :1], (self.u0, self.u1), atol=tol).any(axis=1)
        on_v = np.isclose(uv[:, 1:], (self.v0, self.v1), atol=tol).any(axis=1)
        return len(uv) == 4 and bool(np.all(on_u & on_v))

    def _outline_uv(self, points):
        """(N, 2): an opening's points (opening_points) in this web's frame."""
        pts = points - self.origin
        return np.column_stack((pts @ self.ex, pts @ self.ey))

    def _ring_opening(self, frame, opening, outline):
        """core.rings.RingOpening of an opening in this web's frame: a parametric one from its
        parameters, an outline (a FreeCAD face's hole) by fitting its points (`outline`, in
        this frame), else None."""
        if not isinstance(opening, ParametricOpening):
            try:
                radii = [arc_geometry(*s.points)[1] for s in opening.segments(frame)
                         if s.kind == "arc"]
            except ValueError:
                return None
            return rings.fitted_opening([tuple(p) for p in outline], radii, self.tolerance)
        origin, fx, fy = frame
        a, b, r = opening.sides()
        phi = math.radians(opening.phi)
        centre = origin + opening.x * fx + opening.y * fy - self.origin
        axis = math.cos(phi) * fx + math.sin(phi) * fy
        return rings.ring_opening((float(centre @ self.ex), float(centre @ self.ey)),
                                  (float(axis @ self.ex), float(axis @ self.ey)), a, b, r)

    @property
    def rings(self):
        """core.rings.Ring per opening when every opening of this web takes a structured ring
        (a rectangular web, strip lines straight), else None: the web is then cut round its
        openings by the band rule (virtual stiffeners one strip width beside)."""
        if "_rings" not in self.__dict__:
            self._rings = None
            if self.ring_openings and self.rectangular and not any(self.end_levels):
                self._rings = rings.layout(
                    self.ring_openings, (self.u0, self.u1, self.v0, self.v1), self.levels,
                    self.crossing_points, self.strip_width, self.tolerance)
        return self._rings

    def forget_layout(self):
        """Drop what was worked out from the strip lines (they moved)."""
        for key in ("_rings", "_intervals", "_segments"):
            self.__dict__.pop(key, None)

    def virtual_positions(self):
        """u of each virtual stiffener: one strip width beside each opening, merged when close,
        dropped where it would cross another opening or lie on the web's end, and left out
        where a line across the web exists already (a crossing plate) close by. A web whose
        openings take rings has its box sides instead (ring_lines)."""
        if self.rings is not None:
            return []
        return [u for u, existing in self._band_edges() if not existing]

    def ring_lines(self):
        """(role, (start, end) in (u, v)) of the rings' box sides, tops and diagonals."""
        if self.rings is None:
            return []
        return rings.box_lines(self.rings, (self.u0, self.u1, self.v0, self.v1), self.levels,
                               self.tolerance)

    def _band_edges(self):
        """(u, exists already) of every line across the web that bounds an opening's band
        (worked out once: every strip line's intervals ask, and moved strip lines leave them
        as they are)."""
        if "_band" not in self.__dict__:
            self._band = self._find_band_edges()
        return self._band

    def _find_band_edges(self):
        margin = self.strip_width
        raw = []
        for umin, umax, _, _ in self.opening_boxes:
            raw += [umin - margin, umax + margin]
        raw.sort()
        merged = []
        for u in raw:
            if merged and u - merged[-1][-1] < MERGE_FRACTION * margin:
                merged[-1].append(u)
            else:
                merged.append([u])
        out = []
        for group in merged:
            u = float(np.mean(group))
            if u - self.u0 < MERGE_FRACTION * margin or self.u1 - u < MERGE_FRACTION * margin:
                continue
            clear = CONFLICT_FRACTION * margin
            if any(umin - clear < u < umax + clear for umin, umax, _, _ in self.opening_boxes):
                continue
            near = [e for e in self.crossings if abs(e - u) < MERGE_FRACTION * margin
                    and not any(umin - clear < e < umax + clear
                                for umin, umax, _, _ in self.opening_boxes)]
            if near:
                out.append((min(near, key=lambda e: abs(e - u)), True))
            else:
                out.append((u, False))
        return out

    def strip_intervals(self, level):
        """u intervals of a strip line at v = level, cut where it would meet an opening."""
        cache = self.__dict__.setdefault("_intervals", {})
        if level not in cache:
            cache[level] = self._strip_intervals(level)
        return cache[level]

    def _strip_intervals(self, level):
        if self.rings is not None:
            return self._cut(level, rings.cut_levels(self.rings, [level], self.tolerance)
                             .get(level, []))
        clear = CONFLICT_FRACTION * self.strip_width
        edges = sorted(u for u, _ in self._band_edges())
        blocked = []
        for umin, umax, vmin, vmax in self.opening_boxes:
            if vmin - clear < level < vmax + clear:
                left = max([u for u in edges if u <= umin] or [self.u0])
                right = min([u for u in edges if u >= umax] or [self.u1])
                blocked.append((left, right))
        return self._cut(level, blocked)

    def _cut(self, level, blocked):
        """u intervals of the web's length less the `blocked` ones."""
        blocked = sorted(blocked)
        intervals, start = [], self.u0
        for b0, b1 in blocked:
            if b0 > start:
                intervals.append((start, b0))
            start = max(start, b1)
        if start < self.u1:
            intervals.append((start, self.u1))
        return [(a, b) for a, b in intervals if b - a > 1e-6 * (self.u1 - self.u0)]

    def point(self, u, v):
        return _vec(self.origin + u * self.ex + v * self.ey)

    def lines(self, face):
        """(role, edge) for every split line, clipped to the web's face."""
        out = []
        for level in self.levels:
            for a, b in self.strip_intervals(level):
                out.append(("strip", Part.LineSegment(self.point(a, self.v_at(level, a)),
                                                      self.point(b, self.v_at(level, b)))
                            .toShape()))
        for u in self.virtual_positions():
            out.append(("virtual", Part.LineSegment(self.point(u, self.v0),
                                                    self.point(u, self.v1)).toShape()))
        for role, (a, b) in self.ring_lines():
            out.append((role, Part.LineSegment(self.point(*a), self.point(*b)).toShape()))
        if self.rectangular:
            return out
        clipped = []
        for role, edge in out:
            for piece in edge.common(face).Edges:
                clipped.append((role, piece))
        return clipped


def opening_points(openings):
    """[(N, 3) array] per (opening, its plate's frame): 32 points along each segment of its
    outline (a web's opening boxes and ring fits come from them). All sampled at once: a
    call per segment cost the 130k sample's 2,808 openings 0.75 s."""
    from ..core.validation import _sample_outline

    segments = [o.segments(frame) for o, frame in openings]
    if not segments:
        return []
    points = _sample_outline([s for group in segments for s in group], OUTLINE_SAMPLES)
    ends = np.cumsum([OUTLINE_SAMPLES * len(group) for group in segments])
    return np.split(points, ends[:-1])


def snap_strip_ends(splits, fraction, tol, given=None):
    """Where a web ends on another web (a corner, or a T on its face) whose strip lines meet
    that end within `fraction` of a strip width of its own strip line, its line ends there
    instead (slanting by as much over its length): the slivers between two webs' levels
    (400 and 450 mm webs: 12.5 to 37.5 mm) go, as core.junctions does for webs given as
    strips. `given`: (a, b, normal) of the strip lines of webs given as strips and of the
    plates' sides (core.junctions.snap_targets: a flange's line 15 mm from a strip line), met
    the same way. Webs in the order given; a line already meeting another's end is left as it
    is. Returns one repair entry per moved line end."""
    given = given if given is not None else (np.zeros((0, 3)),) * 3
    if not fraction or fraction <= 0 or not splits or len(splits) + len(given[0]) < 2:
        return []
    boxes = np.array([[w.origin + u * w.ex + v * w.ey for u in (w.u0, w.u1) for v in (w.v0, w.v1)]
                      for w in splits]).reshape(-1, 4, 3)
    lo, hi = boxes.min(axis=1) - tol, boxes.max(axis=1) + tol
    moved = []
    for i, web in enumerate(splits):
        if not web.rectangular:
            continue
        own = web.normal
        wants = ({}, {})  # end -> {level: v it would end at}
        for end, u in enumerate((web.u0, web.u1)):
            p0 = web.origin + u * web.ex + web.v0 * web.ey
            p1 = p0 + (web.v1 - web.v0) * web.ey
            near = np.flatnonzero(np.all((np.minimum(p0, p1) <= hi)
                                         & (np.maximum(p0, p1) >= lo), axis=1))
            lines = [_strip_segments(splits[k]) for k in near if k != i] + [given]
            a, b, normal = (np.concatenate([x[j] for x in lines]) for j in range(3))
            _, t = junctions.crossings(p0, web.ey, -tol, web.v1 - web.v0 + tol, a, b, normal,
                                       own, tol)
            if not len(t):
                continue
            meets = np.unique(np.round(web.v0 + t, 6))  # v where another web's line crosses
            for level in web.levels:
                k = int(np.argmin(np.abs(meets - level)))
                if abs(meets[k] - level) <= tol:
                    wants[end][level] = level  # meets another's line already: holds
                elif abs(meets[k] - level) < fraction * web.strip_width:
                    wants[end][level] = float(meets[k])
        shifted = []
        for level in web.levels:
            v0, v1 = wants[0].get(level), wants[1].get(level)
            if v0 is not None and v1 is not None and abs(v0 - v1) > tol:
                web.end_levels[0][level], web.end_levels[1][level] = v0, v1  # slanted
                shifted.append(level)
                _note(moved, web, level, ((0, v0), (1, v1)))
            else:  # one end asks, or both the same: the whole line moves, straight
                v = v0 if v0 is not None else v1
                shifted.append(level if v is None else v)
                if v is not None and abs(v - level) > tol:
                    _note(moved, web, level, ((0, v), (1, v)))
        web.end_levels = tuple({shifted[web.levels.index(k)]: v for k, v in ends.items()}
                               for ends in web.end_levels)
        web.levels = shifted
        web.forget_layout()
    return moved


def _note(moved, web, level, ends):
    """One repair entry per strip line end that moved."""
    for end, v in ends:
        if abs(v - level) > 1e-9:
            u = web.u0 if end == 0 else web.u1
            moved.append({"kind": "strip line end moved", "web": web.plate_id,
                          "by": round(float(abs(v - level)), 6),
                          "at": [round(float(c), 3) for c in (web.origin + u * web.ex
                                                              + v * web.ey)]})


def _strip_segments(web):
    """(a, b, normal): the 3D ends of every strip line piece of `web` as it stands (snapped
    ends included) and its plane's normal, kept on the web until snap_strip_ends moves its
    lines."""
    cached = web.__dict__.get("_segments")
    if cached is None:
        uv = []
        for level in web.levels:
            for lo, hi in web.strip_intervals(level):
                uv.append((lo, web.v_at(level, lo), hi, web.v_at(level, hi)))
        uv = np.array(uv, dtype=float).reshape(-1, 4)
        a = web.origin + uv[:, :1] * web.ex + uv[:, 1:2] * web.ey
        b = web.origin + uv[:, 2:3] * web.ex + uv[:, 3:] * web.ey
        normal = np.tile(web.normal, (len(uv), 1))
        cached = web._segments = (a, b, normal)
    return cached


def _is_strip(plate):
    return plate.strip_of is not None


def sizing(dictionary, webs, options):
    """Element size bounds of DOMAIN.md: the mean strip width is the minimum size
    (core.bounds.min_size, from the strips of the webs split here), 1.5 times that the
    maximum."""
    min_size = bounds.min_size(dictionary, options, [s.strip_width for s in webs.values()])
    max_size = (options.max_size or 1.5 * min_size / options.size_factor) * options.size_factor
    return float(min_size), float(max(max_size, min_size))


def _report_overlaps(face_plates, faces):
    pairs = {}
    for plates, face in zip(face_plates, faces):
        if len(plates) > 1:
            key = tuple(plates)
            pairs[key] = pairs.get(key, 0.0) + face.Area
    return [{"plates": list(k), "area": round(v, 3), "meshed_as": k[0]}
            for k, v in sorted(pairs.items(), key=lambda kv: -kv[1])]


class FuseInputs:
    """The shapes the refinement fuses and what each one stands for, in the fuse's argument
    order: plate faces, split lines, rods, response points, opening faces (shapes())."""

    def __init__(self, tolerance):
        self.tolerance = tolerance
        self.plate_ids = []
        self.faces = []
        self.face_areas = None  # the plate faces' areas where known (measured before BREP)
        self.webs = {}  # web plate id -> WebSplit
        self.snapped_ends = []  # repairs: strip line ends moved onto another web's lines
        self.lines = []  # (web plate id or None, role, edge)
        self.replaced = set()
        self.holes = []  # (name, face)
        self.holes_alone = 0  # opening faces left out: nothing but their plate comes near
        self.rod_ids = []
        self.rods = []
        self.point_ids = []
        self.vertices = []
        self.zones = []  # core.zone_boxes.ZoneBox of each fine-mesh zone

    def input_area(self):
        """Sum of the plate faces' areas."""
        areas = self.face_areas if self.face_areas is not None else [f.Area for f in self.faces]
        return float(sum(areas))

    def shapes(self):
        return (self.faces + [e for _, _, e in self.lines] + self.rods + self.vertices
                + [f for _, f in self.holes])

    def first(self, kind):
        """Index of the first input of kind "lines", "rods", "points" or "holes"."""
        counts = {"lines": len(self.faces), "rods": len(self.lines), "points": len(self.rods),
                  "holes": len(self.vertices)}
        out = 0
        for name in ("lines", "rods", "points", "holes"):
            out += counts[name]
            if name == kind:
                return out
        raise KeyError(kind)


def fuse_inputs(dictionary, options=None, say=None, workers=None):
    """FuseInputs of a dictionary: plate faces (less the strips a split web replaces), the
    webs' strip lines and virtual stiffeners, rods, response points and opening faces.
    From FACES_APART_FROM plates on, a forked copy of this process builds the faces of the
    first plates (FORKED_FACE_SHARE of their estimated cost) while this one splits the webs and
    builds the others' (workers: processes, None: fuse.default_workers()); the copy's faces
    come through BREP text whichever process built them, so the inputs do not depend on that."""
    options = options or MeshOptions()
    tol = dictionary.tolerance if options.tolerance is None else options.tolerance
    say = say or (lambda fraction, message: None)
    out = FuseInputs(tol)
    out.plate_ids = list(dictionary.plates)
    apart = len(out.plate_ids) >= FACES_APART_FROM
    cost = np.cumsum([1 + 2 * len(dictionary.plates[pid].openings) for pid in out.plate_ids])
    first = int(np.searchsorted(cost, FORKED_FACE_SHARE * cost[-1])) if apart else 0
    here_ids = out.plate_ids[first:]

    def build(task):
        """Task 1: the first plates' faces as BREP text; task 0: the web splits and the
        other plates' faces."""
        if task == 1:
            return _faces_as_brep(dictionary, out.plate_ids[:first]) if first else None
        _split_webs(dictionary, options, out)
        return [shapes.plate_face(dictionary, dictionary.plates[pid]) for pid in here_ids]

    workers = fuse.default_workers() if workers is None else workers
    done, _ = forked.run_tasks(build, workers=workers if apart else 1, shares=[[0], [1]])
    out.faces = done[0]
    if first:
        faces, areas = _faces_from_brep(*done[1])
        out.faces = faces + out.faces
        out.face_areas = areas + [f.Area for f in done[0]]
    say(0.15, "{} plate faces built".format(len(out.faces)))
    for pid, face in zip(out.plate_ids, out.faces):
        split = out.webs.get(pid)
        if split is None:
            continue
        for role, edge in split.lines(face):
            if role == "virtual" and not options.virtual_stiffeners:
                continue
            out.lines.append((pid, role, edge))
    if out.webs:
        reach = DANGLING_REACH * sizing(dictionary, out.webs, options)[0]
        out.lines += [(None, "virtual", edge)
                      for edge in dangling_junctions(dictionary, out.webs, tol, reach)]
    if out.replaced:
        keep = [k for k, pid in enumerate(out.plate_ids) if pid not in out.replaced]
        out.plate_ids = [out.plate_ids[k] for k in keep]
        out.faces = [out.faces[k] for k in keep]
        if out.face_areas is not None:
            out.face_areas = [out.face_areas[k] for k in keep]
    if dictionary.fine_zones:
        coarse = sizing(dictionary, out.webs, options)[1]
        out.zones, zone_lines = fine_zone_lines(dictionary, out, coarse)
        out.lines += zone_lines
    out.rod_ids = list(dictionary.rods)
    out.rods = [shapes.rod_edge(dictionary, dictionary.rods[rid]) for rid in out.rod_ids]
    out.point_ids = list(dictionary.response_points)
    out.vertices = [Part.Vertex(_vec(dictionary.response_points[p])) for p in out.point_ids]
    _opening_faces(dictionary, out)
    return out


def dangling_junctions(dictionary, webs, tol, reach):
    """Lines that carry each junction ending inside a web on to the web's next strip line or
    edge: where a plate's side lies on a web and ends inside one of its strips (an 80 mm
    longitudinal on a frame's 123 mm strip), the fuse would leave the junction as a dangling
    edge inside the strip's face, round whose end the free mesher fans degenerate triangles
    (and left hanging nodes). The line runs on along the side's direction when the strip line
    or edge it meets is within `reach` (farther, it would cross a panel and shear its grid).
    Worked out on the dictionary before the fuse, in each web's own frame; webs cut by
    openings near the end are left alone (an opening's band is meshed free anyway)."""
    ends, dirs = [], []
    for plate in dictionary.plates.values():
        c = dictionary.corner_array(plate)
        for k in range(len(c)):
            for p, q in ((c[k], c[k - 1]), (c[k], c[(k + 1) % len(c)])):
                ends.append(p)
                dirs.append(p - q)
    if not ends or not webs:
        return []
    ends, dirs = np.array(ends, dtype=float), np.array(dirs, dtype=float)
    length = np.linalg.norm(dirs, axis=1)
    keep = length > tol
    ends, dirs = ends[keep], dirs[keep] / length[keep, None]
    lines, seen = [], set()
    for web in webs.values():
        normal = web.normal
        rel = ends - web.origin
        u, v = rel @ web.ex, rel @ web.ey
        outline = web.corner_uv
        on = (np.abs(rel @ normal) <= tol) & (np.abs(dirs @ normal) <= 1e-6)
        # The outline test for the ends in the web's plane only (for all: 5.4 s at 130k).
        near = np.flatnonzero(on)
        on[near] = _inside(outline, u[near], v[near], tol)
        for i in np.flatnonzero(on):
            du, dv = float(dirs[i] @ web.ex), float(dirs[i] @ web.ey)
            hits = _ray_hits(outline, u[i], v[i], du, dv)
            if abs(dv) > 1e-9:
                for level in web.levels:
                    if any(a - tol <= u[i] <= b + tol for a, b in web.strip_intervals(level)):
                        hits.append((web.v_at(level, u[i]) - v[i]) / dv)
            ahead = [t for t in hits if t > -tol]
            t = min(ahead, default=None)
            if t is None or t <= tol or t >= reach:
                continue  # on a line already, or too far: nothing dangles, or left so
            if any(umin - tol <= u[i] + s * du <= umax + tol
                   and vmin - tol <= v[i] + s * dv <= vmax + tol
                   for umin, umax, vmin, vmax in web.opening_boxes for s in (0.0, t)):
                continue
            key = tuple(np.round(np.concatenate([ends[i], dirs[i]]) / tol).astype(int))
            if key in seen:
                continue
            seen.add(key)
            lines.append(Part.LineSegment(_vec(ends[i]), _vec(ends[i] + t * dirs[i]))
                         .toShape())
    return lines


def _inside(polygon, u, v, tol):
    """Points (u, v) strictly inside a simple polygon, farther than tol from its sides."""
    from ..core import validation

    pts = np.column_stack((u, v))
    if not len(pts):
        return np.zeros(0, dtype=bool)
    return validation._inside(polygon, pts) & (
        validation._distance_to_outline(polygon, pts, tol) > tol)


def _ray_hits(polygon, u, v, du, dv):
    """Parameters t where the ray (u, v) + t (du, dv) crosses the polygon's sides."""
    hits = []
    for (ua, va), (ub, vb) in zip(polygon, np.roll(polygon, -1, axis=0)):
        ex, ey = ub - ua, vb - va
        det = du * (-ey) + ex * dv
        if abs(det) < 1e-12:
            continue
        t = ((ua - u) * (-ey) + ex * (va - v)) / det
        s = (du * (va - v) - dv * (ua - u)) / det
        if -1e-9 <= s <= 1.0 + 1e-9:
            hits.append(t)
    return hits


def _split_webs(dictionary, options, out):
    """out.webs: the WebSplit of each web (its lines come once the faces exist); out.replaced:
    the strip plates a split web takes the place of."""
    if options.web_strips <= 1:
        return
    strips = [p for p in dictionary.plates.values() if p.kind == "web" and _is_strip(p)]
    by_count = {}  # corner count -> (strips, their corners as one array)
    for p in strips:
        by_count.setdefault(len(p.corners), []).append(p)
    by_count = {n: (group, np.array([dictionary.corner_array(p) for p in group]))
                for n, group in by_count.items()}
    points = np.array(list(dictionary.points.values()), dtype=float).reshape(-1, 3)
    webs = [(pid, dictionary.plates[pid]) for pid in out.plate_ids]
    webs = [(pid, p) for pid, p in webs
            if p.kind == "web" and not _is_strip(p) and not dictionary.is_warped(p)]
    outlines = iter(opening_points([(o, dictionary.plate_frame(p)) for _, p in webs
                                    for o in p.openings]))
    for pid, plate in webs:
        own = [next(outlines) for _ in plate.openings]
        split = WebSplit(dictionary, plate, options.web_strips, points=points,
                         rings=options.opening_rings, outlines=own)
        found = {p.id for group, corners in by_count.values()
                 for p, inside in zip(group, split.covering(corners, out.tolerance)) if inside}
        covered = [p for p in strips if p.id in found and p.id not in out.replaced]
        if covered:
            split = WebSplit(dictionary, plate, options.web_strips, covered_by=covered,
                             rings=options.opening_rings, points=points, outlines=own)
            out.replaced.update(split.replaced)
        out.webs[pid] = split
    out.snapped_ends = snap_strip_ends(list(out.webs.values()), options.snap_strip_corners,
                                       out.tolerance, junctions.snap_targets(dictionary))


def _structure_segments(dictionary, out):
    """(K, 2, 3): every straight line of the structure a zone's box may snap onto: plate
    sides, rods, openings' straight sides, web strip lines and virtual stiffeners."""
    pairs = []
    for plate in dictionary.plates.values():
        corners = dictionary.corner_array(plate)
        pairs.extend(zip(corners, np.roll(corners, -1, axis=0)))
        frame = dictionary.plate_frame(plate)
        for opening in plate.openings:
            pairs.extend((s.points[0], s.points[-1]) for s in opening.segments(frame)
                         if s.kind == "line")
    pairs.extend(dictionary.rod_array(r) for r in dictionary.rods.values())
    for _, _, edge in out.lines:
        pairs.append((shapes._xyz(edge.Vertexes[0].Point),
                      shapes._xyz(edge.Vertexes[-1].Point)))
    return np.array(pairs, dtype=float).reshape(-1, 2, 3)


def _cut_lines(face, outline, axis, value, lo, hi, tol):
    """The edges along which the rectangle of a zone_boxes.ZoneBox.cut_planes cuts a plate
    face, less those on the face's own outline (`outline`, a compound of its edges: an
    opening's side the box runs along). A face lying in the rectangle's plane is not cut by it
    (its section would be the overlap's whole outline)."""
    box = face.BoundBox
    extent = ((box.XMin, box.XMax), (box.YMin, box.YMax), (box.ZMin, box.ZMax))[axis]
    if extent[1] - extent[0] <= tol and abs(extent[0] - value) <= tol:
        return []
    corners = [list(lo) for _ in range(4)]
    u, v = [k for k in range(3) if k != axis]
    corners[1][u], corners[2][u], corners[2][v], corners[3][v] = hi[u], hi[u], hi[v], hi[v]
    rectangle = Part.Face(Part.makePolygon([_vec(c) for c in corners + corners[:1]]))
    out = []
    for edge in face.section(rectangle).Edges:
        middle = edge.valueAt(0.5 * (edge.FirstParameter + edge.LastParameter))
        if Part.Vertex(middle).distToShape(outline)[0] > tol:
            out.append(edge)
    return out


def fine_zone_lines(dictionary, out, coarse):
    """(ZoneBox of each fine-mesh zone, the lines that cut the plates along the zones'
    boxes): core.zone_boxes lays each box out; every plate face through the inner or the
    transition cube is cut along it, and each straight corner of an opening and each line
    ending inside the plate within the inner cube are carried out to it
    (zone_boxes.corner_extensions, end_extensions)."""
    tol = out.tolerance
    segments = _structure_segments(dictionary, out)
    boxes = [zone_boxes.zone_box(z.label(k), z.at, z.size, z.radius, coarse, segments, tol)
             for k, z in enumerate(zones.resolved(dictionary.fine_zones, dictionary))]
    lines = []
    for k, pid in enumerate(out.plate_ids):
        face = out.faces[k]
        bb = face.BoundBox
        f_lo, f_hi = (bb.XMin, bb.YMin, bb.ZMin), (bb.XMax, bb.YMax, bb.ZMax)
        plate = dictionary.plates[pid]
        if plate.surface is not None or dictionary.is_warped(plate):
            continue  # not cut: its sections would be splines, which cost the fuzzy fuse 10x
            # its time (W1: 0.6 -> 6 s); meshed free on the zone's field (core.mesher)
        outline = None
        for box in boxes:
            lo, hi = box.outer
            if any(f_hi[a] < lo[a] - tol or f_lo[a] > hi[a] + tol for a in range(3)):
                continue
            if outline is None:
                outline = Part.Compound(face.Edges)
            for axis, value, r_lo, r_hi in box.cut_planes():
                if f_hi[axis] < value - tol or f_lo[axis] > value + tol:
                    continue
                lines += [(pid, "zone", e) for e in _cut_lines(face, outline, axis, value,
                                                                r_lo, r_hi, tol)]
            origin, ex, ey = dictionary.plate_frame(plate)
            rays = [zone_boxes.corner_extensions(
                [s.points for s in opening.segments((origin, ex, ey)) if s.kind == "line"],
                box, tol) for opening in plate.openings]
            ends = zone_boxes.end_extensions(segments, origin, np.cross(ex, ey), box, tol)
            rays.append([(a, b) for a, b in ends
                         if Part.Vertex(_vec(a)).distToShape(outline)[0] > tol
                         and face.isInside(_vec(a), tol, True)])
            for a, b in (ray for group in rays for ray in group):
                edge = Part.LineSegment(_vec(a), _vec(b)).toShape()
                lines += [(pid, "zone", e) for e in face.common(edge).Edges if e.Length > tol]
    return boxes, lines


def _opening_faces(dictionary, out):
    """out.holes: a face filling each opening of the kept plates that something else than its
    own plate comes near; out.holes_alone: how many openings needed none. The plate face has
    the opening cut already: an opening face is there to split whatever else crosses the
    opening (then dropped with it). On the sample at 130k elements no opening needs one:
    1,596 faces (1-1.7 s) not built, a quarter of the fuse's inputs (fuse 9 -> 5 s) saved.
    An opening is first tested by a box sure to hold its outline's (_opening_reach), and its
    outline is sampled only where that box touches something (at 130k: none of 2,808)."""
    openings = [(k, pid, j, opening, frame) for k, pid in enumerate(out.plate_ids)
                for plate in (dictionary.plates[pid],) if plate.openings
                for frame in (dictionary.plate_frame(plate),)
                for j, opening in enumerate(plate.openings)]
    if not openings:
        return
    margin = 2.0 * out.tolerance
    others = out.faces + [e for _, _, e in out.lines] + out.rods + out.vertices
    lo, hi = fuse.boxes(others, margin)
    skip = np.array([o[0] for o in openings])
    reach_lo, reach_hi = _opening_reach([o[3] for o in openings], [o[4] for o in openings])
    keep = fuse.touching_boxes(reach_lo - margin, reach_hi + margin, lo, hi, skip=skip)
    near = np.flatnonzero(keep)
    segments = {i: openings[i][3].segments(openings[i][4]) for i in near}
    boxes = np.array([_outline_box(segments[i]) for i in near]).reshape(-1, 2, 3)
    keep[near] = fuse.touching_boxes(boxes[:, 0] - margin, boxes[:, 1] + margin, lo, hi,
                                     skip=skip[near])
    out.holes_alone = int(np.count_nonzero(~keep))
    for i in np.flatnonzero(keep):
        _, pid, j, _, frame = openings[i]
        wire = Part.Wire([shapes._segment_edge(seg) for seg in segments[i]])
        out.holes.append(("{} opening {}".format(pid, j + 1),
                          shapes.opening_face(wire, segments[i], frame)))


def _outline_box(segments):
    """(lo, hi) of an opening's outline: its lines' ends and 8 points an arc, the box then
    enlarged by what an arc may bulge between them."""
    from ..core.validation import _sample

    pts = np.vstack([np.asarray(s.points, dtype=float) if s.kind == "line"
                     else _sample(s, 8) for s in segments])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    if any(s.kind != "line" for s in segments):  # 8 points an arc (at most a full
        bulge = 0.08 * 0.5 * np.linalg.norm(hi - lo)  # circle): r (1 - cos(pi / 8))
        lo, hi = lo - bulge, hi + bulge  # at most between two of them
    return lo, hi


def _opening_reach(openings, frames):
    """(lo, hi) arrays of boxes that hold each opening's _outline_box for sure: a parametric
    opening's from its parameters, all at once (the rotated rectangle round its outline, its
    arcs' bulge allowance, which is at most 0.08 of that rectangle's half diagonal, and a
    margin far above round-off); any other opening's is its _outline_box."""
    lo, hi = np.empty((len(openings), 3)), np.empty((len(openings), 3))
    given = [i for i, o in enumerate(openings) if isinstance(o, ParametricOpening)]
    for i in sorted(set(range(len(openings))) - set(given)):
        lo[i], hi[i] = _outline_box(openings[i].segments(frames[i]))
    if given:
        a, b, r = np.array([openings[i].sides() for i in given]).T
        x, y, phi = np.array([(openings[i].x, openings[i].y, openings[i].phi)
                              for i in given]).T
        origin, ex, ey = (np.array([frames[i][k] for i in given]) for k in range(3))
        cos, sin = np.cos(np.radians(phi))[:, None], np.sin(np.radians(phi))[:, None]
        centre = origin + x[:, None] * ex + y[:, None] * ey
        half = ((0.5 * a + r)[:, None] * np.abs(cos * ex + sin * ey)
                + (0.5 * b + r)[:, None] * np.abs(cos * ey - sin * ex))
        diagonal = np.linalg.norm(half, axis=1)
        slack = 0.1 * diagonal + 1e-6 * (np.abs(centre).max(axis=1) + diagonal + 1.0)
        lo[given] = centre - half - slack[:, None]
        hi[given] = centre + half + slack[:, None]
    return lo, hi


def _faces_as_brep(dictionary, plate_ids):
    """(BREP text of a compound of the plates' faces, their areas)."""
    faces = [shapes.plate_face(dictionary, dictionary.plates[pid]) for pid in plate_ids]
    return Part.Compound(faces).exportBrepToString(), [f.Area for f in faces]


def _faces_from_brep(text, areas):
    compound = Part.Shape()
    compound.importBrepFromString(text, False)
    faces = compound.childShapes()
    if len(faces) != len(areas):
        raise DictionaryError("{} plate faces came back as {}".format(len(areas), len(faces)))
    return faces, list(areas)


def fuse_all(inputs, options, min_size, say=None):
    """(result, pieces, alignment rounds): the general fuse of the inputs, repeated with the
    lines that align T-junctions (options.align_junctions) added to inputs.lines."""
    say = say or (lambda fraction, message: None)
    align_rounds = 0
    while True:
        try:
            result, pieces = fuse.general_fuse(inputs.shapes(), inputs.tolerance)
        except Part.OCCError as exc:
            raise DictionaryError("the general fuse failed: {}".format(exc)) from None
        if not options.align_junctions or align_rounds >= MAX_ALIGN_ROUNDS:
            return result, pieces, align_rounds
        first_hole = inputs.first("holes")
        hole_keys = {_key(f) for k in range(len(inputs.holes))
                     for piece in pieces[first_hole + k] for f in piece.Faces}
        new = junction_lines([f for f in result.Faces if _key(f) not in hole_keys],
                             ALIGN_GAP_FRACTION * min_size)
        if not new:
            return result, pieces, align_rounds
        inputs.lines += [(None, "align", edge) for edge in new]
        align_rounds += 1
        say(0.3 + 0.1 * align_rounds, "round {}: {} lines align T-junctions across "
            "rectangular faces".format(align_rounds, len(new)))


def refine(dictionary, options=None, progress=None, on_brep=None):
    """Fuse the structure and return a RefinedStructure (BREP plus provenance tables).
    ``on_brep(text)`` is handed the refined BREP as soon as it is final, before the provenance
    tables and repairs are worked out (the mesher's process reads it meanwhile)."""
    options = options or MeshOptions()
    say = progress or (lambda fraction, message: None)
    t0 = time.perf_counter()
    dictionary, snapped = junctions.snap_strip_corners(dictionary, options.snap_strip_corners)
    if snapped:
        say(0.0, "{} web strip corners moved onto other webs' strip lines (up to {:g} mm)"
            .format(len(snapped), max(m["by"] for m in snapped)))
    dictionary, sharpened = corners.sharpen_corners(dictionary, options.sharp_corners,
                                                    bounds.min_size(dictionary, options))
    if sharpened:
        say(0.0, "{} openings meshed with sharp corners (radii up to {:g} mm, below {:g} mm)"
            .format(len(sharpened), max(m["radius"] for m in sharpened),
                    sharpened[0]["limit"]))
    inputs = fuse_inputs(dictionary, options, say)
    tol = inputs.tolerance
    plate_ids, faces, lines, rods = inputs.plate_ids, inputs.faces, inputs.lines, inputs.rods
    rod_ids, point_ids, holes, webs = inputs.rod_ids, inputs.point_ids, inputs.holes, inputs.webs
    if not faces:
        raise DictionaryError("nothing to mesh: the dictionary has no plates")
    min_size, max_size = sizing(dictionary, webs, options)
    say(0.25, "fusing {} plates, {} split lines, {} rods, {} response points (tolerance {} mm)"
        .format(len(faces), len(lines), len(rods), len(inputs.vertices), tol))
    t_fuse = time.perf_counter()
    result, pieces, align_rounds = fuse_all(inputs, options, min_size, say)
    t_fuse = time.perf_counter() - t_fuse
    say(0.8, "fused in {:.2f} s".format(t_fuse))
    n_f, n_l, n_r = len(faces), len(lines), len(rods)
    face_owner = {}
    for i in range(n_f):
        if not pieces[i]:
            raise DictionaryError("plate {}: vanished in the fuse (smaller than the tolerance?)"
                                  .format(plate_ids[i]))
        for piece in pieces[i]:
            for f in piece.Faces:
                face_owner.setdefault(_key(f), []).append(plate_ids[i])
    edge_owner = {}
    for k in range(n_l):
        for piece in pieces[n_f + k]:
            for e in piece.Edges:
                edge_owner.setdefault(_key(e), ("line", lines[k][1]))
    for k in range(n_r):
        for piece in pieces[n_f + n_l + k]:
            for e in piece.Edges:
                edge_owner[_key(e)] = ("rod", rod_ids[k])
    in_opening = set()
    first_hole = n_f + n_l + n_r + len(point_ids)
    for k in range(len(holes)):
        for piece in pieces[first_hole + k]:
            in_opening.update(_key(f) for f in piece.Faces)
    result_faces = [f for f in result.Faces if _key(f) not in in_opening]
    # Always rebuilt, faces first: Gmsh then reads faces and edges in the order of
    # result.Faces / result.Edges, and the mesher's match of its entities is the identity
    # (the general fuse's own compound, read as it is, cost a 21k x 21k nearest match, 34 s).
    result = _compound_without(result, in_opening)
    brep = None
    if on_brep is not None:
        brep = result.exportBrepToString()
        on_brep(brep)
    face_plates = []
    for f in result_faces:
        owners = face_owner.get(_key(f))
        if not owners:
            raise DictionaryError("the general fuse returned a face with no plate (at {})"
                                  .format(tuple(round(c, 1) for c in f.CenterOfMass)))
        face_plates.append(sorted(owners, key=lambda pid: -(dictionary.plates[pid].thickness
                                                             or 0.0)))
    result_edges = result.Edges
    edge_rod, edge_role = [], []
    for e in result_edges:
        owner = edge_owner.get(_key(e))
        if owner is None:
            edge_rod.append(None)
            edge_role.append("boundary")
        elif owner[0] == "rod":
            edge_rod.append(owner[1])
            edge_role.append("rod")
        else:
            edge_rod.append(None)
            edge_role.append(owner[1])
    face_boxes = _boxes(result_faces)
    imprinted = []
    for k, pid in enumerate(point_ids):
        piece_vertices = [v for piece in pieces[n_f + n_l + n_r + k] for v in piece.Vertexes]
        if not _any_shared(piece_vertices, result_faces, face_boxes, result_edges):
            raise DictionaryError("response point {} at {} lies on no plate or rod".format(
                pid, [round(float(c), 3) for c in dictionary.response_points[pid]]))
        moved = piece_vertices[0].Point.distanceToPoint(_vec(dictionary.response_points[pid]))
        imprinted.append({"point": pid, "moved": round(moved, 6)})

    apart = len(result_faces) >= MEASURES_APART_FROM
    face_cost, edge_cost, export_cost = MEASURE_COSTS
    here = len(result_edges) * (edge_cost + (export_cost if brep is None else 0.0))
    cut = (min(len(result_faces), int(0.5 * (len(result_faces) + here / face_cost)))
           if apart else len(result_faces))

    def measures(faces):
        return [f.Area for f in faces], [tuple(f.CenterOfMass) for f in faces]

    def finish(task):
        """Task 1: the first `cut` faces' areas and centroids (OCC integrates each face); task
        0: the other faces' and the rest. From MEASURES_APART_FROM faces on a forked copy does
        task 1 meanwhile, its share of the faces making the two take about as long."""
        if task == 1:
            return measures(result_faces[:cut])
        return (repairs(dictionary, rod_ids, result, result_faces, tol, face_boxes),
                brep if brep is not None else result.exportBrepToString(),
                [tuple(e.CenterOfMass) for e in result_edges], [e.Length for e in result_edges],
                measures(result_faces[cut:]))

    done, _ = forked.run_tasks(finish, workers=fuse.default_workers() if apart else 1,
                               shares=[[0], [1]])
    found, brep, edge_centroids, edge_lengths, rest = done[0]
    face_areas, face_centroids = (first + last for first, last in zip(done[1], rest))
    report = {
        "tolerance": tol,
        "plates": len(faces),
        "faces": len(result_faces),
        "edges": len(result_edges),
        "vertices": len(result.Vertexes),
        "webs_split": len(webs),
        "strip_lines": sum(1 for _, role, _ in lines if role == "strip"),
        "virtual_stiffeners": sum(1 for _, role, _ in lines if role == "virtual"),
        "alignment_lines": sum(1 for _, role, _ in lines if role == "align"),
        "alignment_rounds": align_rounds,
        "strips_replaced": sorted(inputs.replaced),
        "opening_regions_removed": len(in_opening),
        "openings_not_fused": inputs.holes_alone,
        "overlaps": _report_overlaps(face_plates, result_faces),
        "repairs": snapped + sharpened + inputs.snapped_ends + found,
        "imprinted_points": imprinted,
        "area_input": inputs.input_area(),
        "area_refined": float(sum(face_areas)),
        "min_size": min_size,
        "max_size": max_size,
        "time_fuse": t_fuse,
        "time_total": time.perf_counter() - t0,
    }
    say(1.0, "refined: {} faces, {} edges, {} overlaps, {} repairs".format(
        len(result_faces), len(result_edges), len(report["overlaps"]), len(report["repairs"])))
    return RefinedStructure(
        brep=brep,
        face_plate=[owners[0] for owners in face_plates],
        face_centroids=face_centroids,
        face_areas=face_areas,
        edge_rod=edge_rod,
        edge_role=edge_role,
        edge_centroids=edge_centroids,
        edge_lengths=edge_lengths,
        plate_kind={pid: p.kind for pid, p in dictionary.plates.items()},
        plate_thickness={pid: p.thickness for pid, p in dictionary.plates.items()},
        rod_kind={rid: r.kind for rid, r in dictionary.rods.items()},
        response_points={pid: np.asarray(dictionary.response_points[pid], dtype=float)
                         for pid in point_ids},
        min_size=min_size,
        max_size=max_size,
        tolerance=tol,
        report=report,
        plate_normal={pid: _normal(dictionary, p) for pid, p in dictionary.plates.items()},
        split_webs=set(webs),
        fine_zones=inputs.zones,
    )


def _normal(dictionary, plate):
    _, ex, ey = dictionary.plate_frame(plate)
    n = np.cross(ex, ey)
    return n / np.linalg.norm(n)


def _rectangle_sides(face):
    """The 4 sides of a planar face bounded by straight edges meeting near 90 degrees at 4
    corners, each side as the list of its vertex positions from corner to corner; else None."""
    if len(face.Wires) != 1 or not isinstance(face.Surface, Part.Plane):
        return None
    wire = face.OuterWire
    if any(not isinstance(e.Curve, (Part.Line, Part.LineSegment)) for e in wire.Edges):
        return None
    points = np.array([tuple(v.Point) for v in wire.OrderedVertexes])
    n = len(points)
    if n < 4:
        return None
    prev = np.roll(points, 1, axis=0) - points
    nxt = np.roll(points, -1, axis=0) - points
    cos = np.sum(prev * nxt, axis=1) / (np.linalg.norm(prev, axis=1)
                                       * np.linalg.norm(nxt, axis=1))
    angles = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    corners = np.flatnonzero(angles < 170.0)
    if len(corners) != 4 or np.max(np.abs(angles[corners] - 90.0)) > ALIGN_ANGLE_TOLERANCE:
        return None
    sides = []
    for k in range(4):
        i0, i1 = corners[k], corners[(k + 1) % 4]
        sides.append(points[[(i0 + j) % n for j in range((i1 - i0) % n + 1)]])
    return sides


def junction_lines(faces, min_gap):
    """Lines across rectangular faces from each T-junction on a side to the matching place on
    the opposite side, where that side has no vertex near it. They make opposite sides share
    node positions, so mapped grids need no shear (applied in rounds: a new vertex is a new
    T-junction for the face beyond)."""
    lines = []
    for face in faces:
        sides = _rectangle_sides(face)
        if sides is None:
            continue
        for k in range(4):
            a, b = sides[k], sides[(k + 2) % 4]
            la = np.linalg.norm(a[-1] - a[0])
            lb = np.linalg.norm(b[-1] - b[0])
            if la == 0.0 or lb == 0.0:
                continue
            at = np.linalg.norm(a[1:-1] - a[0], axis=1) / la
            bt = np.linalg.norm(b[1:-1] - b[-1], axis=1) / lb
            for p, t in zip(a[1:-1], at):
                if t * lb < min_gap or (1.0 - t) * lb < min_gap:
                    continue
                if len(bt) and np.min(np.abs(bt - t)) * lb < min_gap:
                    continue
                q = b[-1] + t * (b[0] - b[-1])
                lines.append(Part.LineSegment(_vec(p), _vec(q)).toShape())
    return lines


def _compound_without(result, face_keys):
    """The fused compound less the faces that fill openings (and what only they held)."""
    faces = [f for f in result.Faces if _key(f) not in face_keys]
    kept_edges = {_key(e) for f in faces for e in f.Edges}
    loose = []
    for child in result.childShapes():
        if child.ShapeType in ("Edge", "Wire"):
            loose += [e for e in child.Edges if _key(e) not in kept_edges]
        elif child.ShapeType == "Vertex":
            loose.append(child)
    hole_edges = {_key(e) for f in result.Faces if _key(f) in face_keys for e in f.Edges}
    loose = [s for s in loose if s.ShapeType == "Vertex" or _key(s) not in hole_edges
             or _key(s) in kept_edges]
    return Part.Compound(faces + loose)


def _boxes(faces):
    """(F, 6) array of the faces' bounding boxes: min x, y, z, max x, y, z."""
    return np.array([(b.XMin, b.YMin, b.ZMin, b.XMax, b.YMax, b.ZMax)
                     for b in (f.BoundBox for f in faces)], dtype=float).reshape(-1, 6)


def _any_shared(piece_vertices, faces, face_boxes, edges):
    """True when one of the vertices is a vertex of a result face or edge (not only a loose
    vertex of the compound). Faces are searched where their box holds the vertex, all edges
    only if no face has it."""
    keys = {_key(v) for v in piece_vertices}
    for v in piece_vertices:
        xyz = tuple(v.Point)
        near = np.flatnonzero(np.all((face_boxes[:, :3] <= xyz) & (xyz <= face_boxes[:, 3:]),
                                     axis=1))
        if any(_key(w) in keys for k in near for w in faces[k].Vertexes):
            return True
    return bool(keys) and any(_key(w) in keys for e in edges for w in e.Vertexes)


def repairs(dictionary, rod_ids, result, result_faces, tol, face_boxes=None):
    """Rod ends and plate corners that the fuzzy fuse moved (joined), and rod ends left short of
    a plate by more than the tolerance but less than ten times it (not joined: reported).
    face_boxes: _boxes(result_faces), if known."""
    repairs = []
    vertices = result.Vertexes
    if not vertices:
        return repairs
    reach = 10.0 * max(tol, 1e-3)
    boxes = _boxes(result_faces) if face_boxes is None else face_boxes
    ids = list(dictionary.points)
    xyz_all = np.array([dictionary.points[p] for p in ids]).reshape(-1, 3)
    gaps = np.array([v.Tolerance for v in vertices])
    for i in np.flatnonzero(gaps > JOIN_TOLERANCE_FLOOR):
        xyz = np.array(tuple(vertices[i].Point))
        near = np.flatnonzero(np.linalg.norm(xyz_all - xyz, axis=1) <= gaps[i] * 1.01)
        repairs.append({"kind": "joined", "points": [ids[k] for k in near],
                        "gap": round(float(gaps[i]), 6),
                        "at": [round(float(c), 3) for c in xyz]})
    ends = [(rid, end) for rid in rod_ids for end in dictionary.rods[rid].ends]
    return repairs + _short_ends(dictionary, ends, result_faces, boxes, tol, reach)


def _short_ends(dictionary, ends, faces, boxes, tol, reach):
    """The "not joined" repairs of the rod ends (rod id, point id): each end's gap to the
    faces whose box (enlarged by reach) holds it, where no vertex of the face is within the
    tolerance of it (the face is then no farther: no gap, no distToShape). All ends' boxes
    and vertices tested at once."""
    if not ends:
        return []
    xyz = np.array([dictionary.points[end] for _, end in ends], dtype=float).reshape(-1, 3)
    end_of, face_of = _points_in_boxes(xyz, boxes[:, :3] - reach, boxes[:, 3:] + reach)
    if not len(face_of):
        return []
    corners = {k: np.array([tuple(v.Point) for v in faces[k].Vertexes]).reshape(-1, 3)
               for k in np.unique(face_of).tolist()}
    counts = np.array([len(corners[k]) for k in face_of.tolist()])
    owner = np.repeat(np.arange(len(face_of)), counts)
    flat = np.concatenate([corners[k] for k in face_of.tolist()])
    close = np.sum((flat - xyz[end_of[owner]]) ** 2, axis=1) <= (tol * SURE_INSIDE) ** 2
    measured = np.bincount(owner[close], minlength=len(face_of)) == 0
    gaps = {}  # end -> its gaps, faces in order
    for e, k in zip(end_of[measured].tolist(), face_of[measured].tolist()):
        gaps.setdefault(e, []).append(faces[k].distToShape(Part.Vertex(_vec(xyz[e])))[0])
    out = []
    for e in sorted(gaps):
        found = [g for g in gaps[e] if tol < g <= reach]
        if found:
            rid, end = ends[e]
            out.append({"kind": "not joined", "rod": rid, "point": end,
                        "gap": round(min(found), 6), "tolerance": tol,
                        "at": [round(float(c), 3) for c in xyz[e]]})
    return out


def _points_in_boxes(points, lo, hi):
    """(point index, box index) arrays of every point inside a box (bounds included), by point
    then box. Each box is matched against the points in its slab along the axis where that
    slab holds fewest of them (the points sorted along each axis once), then tested on all
    three: no points x boxes test (at 130k, 2,184 rod ends x 6,838 faces: 0.9 s)."""
    if not len(points) or not len(lo):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    orders = [np.argsort(points[:, axis], kind="stable") for axis in range(3)]
    first = np.empty((len(lo), 3), dtype=np.int64)
    last = np.empty((len(lo), 3), dtype=np.int64)
    for axis, order in enumerate(orders):
        along = points[order, axis]
        first[:, axis] = np.searchsorted(along, lo[:, axis], side="left")
        last[:, axis] = np.searchsorted(along, hi[:, axis], side="right")
    counts = np.maximum(last - first, 0)
    axis = np.argmin(counts, axis=1)
    rows = np.arange(len(lo))
    count = counts[rows, axis]
    box = np.repeat(rows, count)
    offset = np.arange(len(box)) - np.repeat(np.cumsum(count) - count, count)
    point = np.stack(orders)[axis[box], first[box, axis[box]] + offset]
    inside = np.all((lo[box] <= points[point]) & (points[point] <= hi[box]), axis=1)
    point, box = point[inside], box[inside]
    order = np.lexsort((box, point))
    return point[order], box[order]
