"""Structured rings round web openings (an O-grid), laid out in the web's own frame.

A class expert meshes round an opening in a web with a box of four mapped blocks: the box's sides
are lines the web has anyway (its edges, its strip lines, its ends, the plates crossing it) or
virtual stiffeners, and four diagonals join the box's corners to the opening's outline. Every
block then has four corners, and the free mesher's irregular ring (lambda 60 on the bundled
sample's web) is gone. docs/SIZING.md section 7 states the rules and what they measure (an
option, off by default: MeshOptions.opening_rings).

The layout is plain 2D geometry in the web frame (u along the web, v across it): no FreeCAD here.
The refinement (app.refine.WebSplit) turns it into lines; the mesher finds the blocks by their two
diagonals (edge role ``ring``).

Why the diagonals leave the box corners at 45 degrees: a box corner's 90 degrees is shared by two
blocks, and both corner elements stay within the class limit (45 degrees) only if the diagonal
halves it. Each diagonal is that 45 degree ray cast from its corner to the outline; it must meet
the outline near square (MAX_INCIDENCE) on the corner of the opening it faces.
"""

import dataclasses
import math

RING_MIN_DEPTH = 0.15  # of the strip width: a strip line nearer the opening than this is cut
# round the box and the next line (or the web's edge) bounds it. The bundled sample's 240 mm hole
# leaves 30 mm (0.2) to its 150 mm strips' lines: its box is the two inner strips, as the paper
# asks. At 0.5 the box took the whole web height there: 68 elements against 156 on its web, but
# lambda 90.6 against 97.4 and xi 4 against 56 (long diagonals, trapezoids, no mapped strips);
# with a band of quads following the outline inside such boxes (a third of their depth): 188
# elements, lambda 87.8, and on the corpus CI seeds -0.9 to +0.2 against no band: not kept
RING_MARGIN = 0.25  # of the strip width: a box side is on a line (a web end, a crossing plate, a
# neighbour's box) or this far from it at least: no sliver column beside a box
MAX_INCIDENCE = 35.0  # degrees between a diagonal and the outline's normal where they meet
ALIGNED = 1e-3  # degrees: an opening whose axes are this close to the web's is axis-aligned


@dataclasses.dataclass
class RingOpening:
    """An opening in the web frame: centre (cu, cv), the half lengths of its straight sides along
    u and v (ia, ib) and its corner radius r (a circle: ia = ib = 0; a rectangle: r = 0)."""

    cu: float
    cv: float
    ia: float
    ib: float
    r: float

    @property
    def hu(self):
        return self.ia + self.r

    @property
    def hv(self):
        return self.ib + self.r

    def hit(self, start, direction, su, sv, tol):
        """Where the ray from `start` along unit `direction` first meets the outline in the
        quadrant (su, sv) it faces, and the outline's outward normal there; None if it meets
        none there."""
        best = None
        cu, cv = self.cu + su * self.ia, self.cv + sv * self.ib  # that corner arc's centre
        if self.r > 0.0:
            fu, fv = start[0] - cu, start[1] - cv
            b = fu * direction[0] + fv * direction[1]
            disc = b * b - (fu * fu + fv * fv - self.r * self.r)
            if disc >= 0.0:
                t = -b - math.sqrt(disc)
                pu, pv = start[0] + t * direction[0], start[1] + t * direction[1]
                if t > 0.0 and su * (pu - cu) >= -tol and sv * (pv - cv) >= -tol:
                    best = (t, (pu, pv), ((pu - cu) / self.r, (pv - cv) / self.r))
        for axis in (0, 1):  # the straight sides of this quadrant: v = cv + sv hv, u = ...
            if abs(direction[1 - axis]) < 1e-12:
                continue
            if axis == 0:
                line, t = self.cv + sv * self.hv, None
                t = (line - start[1]) / direction[1]
                along, lo, hi = start[0] + t * direction[0], self.cu - self.ia, self.cu + self.ia
                normal = (0.0, float(sv))
                point = (along, line)
                inside = su * (along - self.cu) >= -tol
            else:
                line = self.cu + su * self.hu
                t = (line - start[0]) / direction[0]
                along, lo, hi = start[1] + t * direction[1], self.cv - self.ib, self.cv + self.ib
                normal = (float(su), 0.0)
                point = (line, along)
                inside = sv * (along - self.cv) >= -tol
            if t > 0.0 and lo - tol <= along <= hi + tol and inside and (
                    best is None or t < best[0]):
                best = (t, point, normal)
        return None if best is None else (best[1], best[2])


@dataclasses.dataclass
class Ring:
    """One opening's box (u0, u1, v0, v1) and its four diagonals ((K_u, K_v), (P_u, P_v)) from
    box corner to outline, corners in the order (-,-), (+,-), (+,+), (-,+)."""

    opening: RingOpening
    box: tuple
    diagonals: list

    @property
    def depth(self):
        """The least distance from the outline to the box (the ring's depth)."""
        o = self.opening
        u0, u1, v0, v1 = self.box
        return min(o.cu - o.hu - u0, u1 - o.cu - o.hu, o.cv - o.hv - v0, v1 - o.cv - o.hv)


def ring_opening(centre_uv, axis_uv, a, b, r):
    """RingOpening of a parametric opening (straight lengths a, b, corner radius r) whose centre
    is centre_uv and whose local x axis points along axis_uv in the web frame; None where it is
    not axis-aligned with the web (a circle always is)."""
    if a == 0.0 and b == 0.0:
        return RingOpening(centre_uv[0], centre_uv[1], 0.0, 0.0, r)
    angle = math.degrees(math.atan2(axis_uv[1], axis_uv[0])) % 90.0
    if min(angle, 90.0 - angle) > ALIGNED:
        return None
    along_u = abs(axis_uv[0]) >= abs(axis_uv[1])
    ia, ib = (a / 2.0, b / 2.0) if along_u else (b / 2.0, a / 2.0)
    return RingOpening(centre_uv[0], centre_uv[1], ia, ib, r)


def fitted_opening(points, radii, tol):
    """RingOpening of an opening given by its outline (a FreeCAD face's hole): `points` (N, 2)
    along it in the web frame, `radii` those of its arcs. It is the rounded rectangle of its
    box with corner radius the arcs' (0 without arcs) where every point lies within `tol` of
    that outline, else None (a rotated slot, an odd shape)."""
    if len(points) < 4 or (radii and max(radii) - min(radii) > tol):
        return None
    r = sum(radii) / len(radii) if radii else 0.0
    us, vs = [p[0] for p in points], [p[1] for p in points]
    cu, cv = 0.5 * (min(us) + max(us)), 0.5 * (min(vs) + max(vs))
    ia, ib = 0.5 * (max(us) - min(us)) - r, 0.5 * (max(vs) - min(vs)) - r
    if ia < -tol or ib < -tol:
        return None
    ia, ib = max(ia, 0.0), max(ib, 0.0)
    for u, v in points:
        x, y = abs(u - cu) - ia, abs(v - cv) - ib
        if abs(math.hypot(max(x, 0.0), max(y, 0.0)) + min(max(x, y), 0.0) - r) > tol:
            return None
    return RingOpening(cu, cv, ia, ib, r)


def layout(openings, extent, levels, points, strip_width, tol):
    """The rings of one web's openings, or None when one of them cannot take a ring (the web is
    then split round its openings as before).

    openings: RingOpening per opening (None: not axis-aligned). extent: the web's (u0, u1, v0,
    v1). levels: v of its strip lines. points: (u, v) of the model's points inside the web (where
    other plates and stiffeners meet it). The box's top and bottom are the nearest strip lines
    or web edges at RING_MIN_DEPTH strip widths or more from the opening; its sides stand off
    the opening by the mean of those two gaps (so the diagonals run near the corner arcs'
    centres), each moved onto a web end or a point between the box's top and bottom it would
    come within RING_MARGIN strip widths of (or kept that far), and shared with a neighbour's
    box, at the middle between the two openings, where the two would come that close. A point
    above or below the opening (a stiffener's end, a bracket's corner) brings the box's top or
    bottom onto it, as points on the box's top and bottom are vertices of its blocks' sides; one
    nearer the opening than RING_MIN_DEPTH strip widths leaves it without a ring."""
    if not openings or any(o is None for o in openings):
        return None
    u0, u1, v0, v1 = extent
    least = RING_MIN_DEPTH * strip_width
    margin = RING_MARGIN * strip_width
    points = [tuple(p) for p in points]
    order = sorted(range(len(openings)), key=lambda k: openings[k].cu)
    items = [openings[k] for k in order]
    boxes = []
    for o in items:
        top = _bound(o.cv + o.hv, 1.0, list(levels), v1, least, tol)
        bottom = _bound(o.cv - o.hv, -1.0, list(levels), v0, least, tol)
        if top is None or bottom is None:
            return None
        over = [v for u, v in points if o.cu - o.hu - tol <= u <= o.cu + o.hu + tol]
        top = min([v for v in over if o.cv + o.hv + tol < v < top - tol] + [top])
        bottom = max([v for v in over if bottom + tol < v < o.cv - o.hv - tol] + [bottom])
        if top - (o.cv + o.hv) < least - tol or (o.cv - o.hv) - bottom < least - tol:
            return None  # something meets the web right above or below the opening
        between = [u for u, v in points if bottom + tol < v < top - tol]
        stand_off = 0.5 * ((top - o.cv - o.hv) + (o.cv - o.hv - bottom))
        left = _side(o.cu - o.hu, -1.0, stand_off, [u0] + between, margin, tol, least)
        right = _side(o.cu + o.hu, 1.0, stand_off, [u1] + between, margin, tol, least)
        if left is None or right is None:
            return None
        boxes.append([left, right, bottom, top])
    for k in range(len(items) - 1):
        a, b = items[k], items[k + 1]
        gap = (b.cu - b.hu) - (a.cu + a.hu)
        if gap < 2.0 * tol:
            return None
        apart = boxes[k + 1][0] - boxes[k][1]
        if apart < margin - tol and abs(apart) > tol:
            shared = 0.5 * ((a.cu + a.hu) + (b.cu - b.hu))
            boxes[k][1] = boxes[k + 1][0] = shared
    rings = [None] * len(openings)
    for k, o, box in zip(order, items, boxes):
        ring = _ring(o, tuple(box), tol)
        if ring is None:  # the box is much taller than wide: bring its top and bottom in
            ring = _ring(o, _lowered(o, box, levels, (v0, v1), least, margin, tol), tol)
        if ring is None or ring.depth < least - tol:
            return None
        rings[k] = ring
    return rings


def _lowered(o, box, levels, edges, least, margin, tol):
    """The box with its top and bottom standing off the opening as far as its sides do (on
    average), each on a strip line or web edge it comes near, else a line of its own (the
    strip lines it then holds are cut round it)."""
    left, right = box[0], box[1]
    stand_off = 0.5 * ((o.cu - o.hu - left) + (right - o.cu - o.hu))
    lines = [v for v in list(levels) + list(edges)
             if abs(v - o.cv) - o.hv >= least - tol]
    top = _side(o.cv + o.hv, 1.0, stand_off, lines + [edges[1]], margin, tol)
    bottom = _side(o.cv - o.hv, -1.0, stand_off, lines + [edges[0]], margin, tol)
    if top is None or bottom is None:
        return box
    return (left, right, max(bottom, box[2]), min(top, box[3]))


def _bound(edge, sign, levels, web_edge, least, tol):
    """v of the strip line or web edge that bounds a box on the side `sign` of an opening whose
    outline reaches `edge` there: the nearest at `least` or more."""
    if sign * (web_edge - edge) < least - tol:
        return None
    candidates = [v for v in levels + [web_edge] if sign * (v - edge) >= least - tol]
    return min(candidates, key=lambda v: sign * (v - edge))


def _side(edge, sign, stand_off, lines, margin, tol, least=0.0):
    """u of a box side `stand_off` beyond an opening's `edge` on the side `sign`, moved onto a
    line (web end, crossing) it would come within `margin` of, or back to keep the margin
    where the line is too near to reach; None if even that leaves less than half the stand
    off, or where a line is nearer the opening than `least` (a ring that thin is a fan of
    slivers)."""
    side = edge + sign * stand_off
    ahead = [sign * (e - edge) for e in lines if sign * (e - edge) > -tol]
    if not ahead:
        return side
    room = min(ahead)
    if room < least - tol:
        return None
    if room <= stand_off + margin + tol:
        if room <= 1.5 * stand_off + tol:
            return edge + sign * room  # on the line
        return edge + sign * (room - margin) if room - margin >= 0.5 * stand_off else None
    return side


def _ring(opening, box, tol):
    """The Ring of an opening in `box`: each corner's 45 degree ray cast onto the outline; None
    where a ray misses the corner it faces or meets the outline too obliquely."""
    u0, u1, v0, v1 = box
    diagonals = []
    cos_limit = math.cos(math.radians(MAX_INCIDENCE))
    for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        corner = (u1 if su > 0 else u0, v1 if sv > 0 else v0)
        direction = (-su * math.sqrt(0.5), -sv * math.sqrt(0.5))
        found = opening.hit(corner, direction, su, sv, tol)
        if found is None:
            return None
        point, normal = found
        if opening.r == 0.0:  # a rectangle: the ray must meet its corner, or the corner
            corner_of_opening = (opening.cu + su * opening.hu, opening.cv + sv * opening.hv)
            if math.dist(point, corner_of_opening) > tol:  # would kink a block's side
                return None
        elif -(normal[0] * direction[0] + normal[1] * direction[1]) < cos_limit:
            return None
        diagonals.append((corner, point))
    return Ring(opening, box, diagonals)


def cut_levels(rings, levels, tol):
    """{level: [(u0, u1), ...]}: where each strip line stops at a box it would enter."""
    out = {}
    for ring in rings:
        bu0, bu1, bv0, bv1 = ring.box
        for level in levels:
            if bv0 + tol < level < bv1 - tol:
                out.setdefault(level, []).append((bu0, bu1))
    return out


def box_lines(rings, extent, levels, tol):
    """(role, (start, end)) of every line the rings add: box sides across the whole web
    ("virtual", left out where a web end or another box's side lies), box tops and
    bottoms between the sides ("virtual", left out on a strip line or web edge) and the four
    diagonals ("ring")."""
    u0, u1, v0, v1 = extent
    sides = []
    out = []
    for ring in rings:
        bu0, bu1, bv0, bv1 = ring.box
        for u in (bu0, bu1):
            if any(abs(u - e) <= tol for e in [u0, u1] + sides):
                continue
            sides.append(u)
            out.append(("virtual", ((u, v0), (u, v1))))
        for v in (bv0, bv1):
            if any(abs(v - e) <= tol for e in [v0, v1] + list(levels)):
                continue
            out.append(("virtual", ((bu0, v), (bu1, v))))
        out += [("ring", (k, p)) for k, p in ring.diagonals]
    return out
