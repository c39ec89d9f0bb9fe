"""Structured rings round web openings (an O-grid), laid out in the web's own frame.

A class expert meshes round an opening in a web with a box of four mapped blocks: the box's sides
are the web's strip lines and two virtual stiffeners, and four diagonals join the box's corners to
the opening's outline. Every block then has four corners and the free mesher's irregular ring
(lambda 65 on the bundled sample's webs) is gone. docs/SIZING.md section 7 states the rules and
what they measure (an option, off by default: MeshOptions.opening_rings).

The layout is plain 2D geometry in the web frame (u along the web, v across it): no FreeCAD here.
The refinement (app.refine.WebSplit) turns it into lines; the mesher finds the blocks by their two
diagonals (edge role ``ring``).

Why the box is the outline offset by one depth d all round: a box corner's 90 degrees is shared by
two blocks, and both corner elements stay within the class limit (45 degrees) only if the diagonal
halves it. The diagonal from a box corner at 45 degrees then runs through the centre of the
opening's corner arc and meets the arc square (or meets a rectangle's corner).
"""

import dataclasses
import math

RING_MIN_DEPTH = 0.15  # of the strip width: a ring shallower than this is no ring (the bundled
# sample's 240 mm hole in 150 mm strips leaves 30 mm = 0.2 to its strip lines)
RING_MARGIN = 0.5  # of the strip width: a box side is on a line (a strip line, the web's end, a
# crossing plate, a neighbour's box) or this far from it at least: no sliver column beside a box
ALIGNED = 1e-3  # degrees: an opening whose axes are this close to the web's is axis-aligned
MAX_PASSES = 50  # of the depth solve (each pass only lowers depths, so it ends)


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

    def corner_point(self, su, sv):
        """The outline point a box corner's diagonal meets (su, sv = +-1): the middle of that
        corner's arc, or the rectangle's corner."""
        k = self.r * math.sqrt(0.5)
        return (self.cu + su * (self.ia + k), self.cv + sv * (self.ib + k))


@dataclasses.dataclass
class Ring:
    """One opening's box: depth d all round, the box (u0, u1, v0, v1), the four diagonals as
    ((K_u, K_v), (P_u, P_v)) from box corner to outline."""

    opening: RingOpening
    depth: float

    @property
    def box(self):
        o, d = self.opening, self.depth
        return (o.cu - o.hu - d, o.cu + o.hu + d, o.cv - o.hv - d, o.cv + o.hv + d)

    def diagonals(self):
        u0, u1, v0, v1 = self.box
        out = []
        for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            corner = (u1 if su > 0 else u0, v1 if sv > 0 else v0)
            out.append((corner, self.opening.corner_point(su, sv)))
        return out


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


def layout(openings, extent, levels, crossings, strip_width, tol):
    """The rings of one web's openings, or None when one of them cannot take a ring (the web is
    then split round its openings as before).

    openings: RingOpening per opening (None: not axis-aligned). extent: the web's (u0, u1, v0,
    v1). levels: v of its strip lines. crossings: u of lines across it that exist already (other
    plates meeting it). Each ring's depth is the largest that keeps every box side on a line or
    RING_MARGIN strip widths clear of it: of the strip lines and web edges above and below (the
    nearest at RING_MIN_DEPTH or more; a nearer strip line is cut round the box), of the web's
    ends and crossings beside, and of the neighbouring boxes (which it may share a side with)."""
    if not openings or any(o is None for o in openings):
        return None
    u0, u1, v0, v1 = extent
    least = RING_MIN_DEPTH * strip_width
    margin = RING_MARGIN * strip_width
    order = sorted(range(len(openings)), key=lambda k: openings[k].cu)
    items = [openings[k] for k in order]
    limits = []  # per opening: [(room, kind)] each a line the box side may lie on or keep clear
    for o in items:
        rooms = []
        for edge, sign in ((o.cv + o.hv, 1.0), (o.cv - o.hv, -1.0)):
            lines = sorted(sign * (v - edge) for v in list(levels) + [v0, v1]
                           if sign * (v - edge) > -tol)
            if not lines or lines[-1] < least - tol:
                return None  # too near the web's edge
            if sign * ((v1 if sign > 0 else v0) - edge) < least - tol:
                return None
            rooms.append(next(g for g in lines if g >= least - tol))
        for room in (o.cu - o.hu - u0, u1 - (o.cu + o.hu)):
            rooms.append(room)
        for e in crossings:
            if o.cu - o.hu - tol <= e <= o.cu + o.hu + tol:
                return None  # a plate crosses the opening's span
            rooms.append(e - (o.cu + o.hu) if e > o.cu else (o.cu - o.hu) - e)
        limits.append([r for r in rooms if r > -tol])
    depth = [min(min(rooms), strip_width) for rooms in limits]
    for _ in range(MAX_PASSES):
        changed = False
        for k, rooms in enumerate(limits):
            for room in rooms:
                new = _fit(depth[k], room, margin, tol)
                if new < depth[k] - tol:
                    depth[k], changed = new, True
        for k in range(len(items) - 1):
            a, b = items[k], items[k + 1]
            gap = (b.cu - b.hu) - (a.cu + a.hu)
            if gap <= tol:
                return None
            total = depth[k] + depth[k + 1]
            if abs(total - gap) <= tol or total <= gap - margin + tol:
                continue
            if total > gap:  # share a side at the gap's middle, or as near as the depths allow
                first = min(depth[k], 0.5 * gap)
                second = min(depth[k + 1], gap - first)
                first = gap - second
            else:  # a sliver column between the boxes: keep the margin
                cut = 0.5 * (total - (gap - margin))
                first, second = depth[k] - cut, depth[k + 1] - cut
            if first < depth[k] - tol or second < depth[k + 1] - tol:
                depth[k], depth[k + 1] = min(depth[k], first), min(depth[k + 1], second)
                changed = True
        if not changed:
            break
    else:
        return None
    if min(depth) < least - tol:
        return None
    rings = [None] * len(openings)
    for k, o, d in zip(order, items, depth):
        rings[k] = Ring(o, d)
    return rings


def _fit(depth, room, margin, tol):
    """The largest depth <= `depth` whose box side lies on the line `room` away or keeps
    `margin` clear of it."""
    if depth <= room - margin + tol or abs(depth - room) <= tol:
        return depth
    if room <= depth:
        return room
    return room - margin


def cut_levels(rings, levels, tol):
    """{level: [(u0, u1), ...]}: where each strip line stops at a box it would enter."""
    out = {}
    for ring in rings:
        bu0, bu1, bv0, bv1 = ring.box
        for level in levels:
            if bv0 + tol < level < bv1 - tol:
                out.setdefault(level, []).append((bu0, bu1))
    return out


def box_lines(rings, extent, levels, crossings, tol):
    """(role, (ua, va), (ub, vb)) of every line the rings add: box sides across the whole web
    ("virtual", left out where a web end, a crossing or another box's side lies), box tops and
    bottoms between the sides ("virtual", left out on a strip line or web edge) and the four
    diagonals ("ring")."""
    u0, u1, v0, v1 = extent
    sides = []
    out = []
    for ring in rings:
        bu0, bu1, bv0, bv1 = ring.box
        for u in (bu0, bu1):
            if any(abs(u - e) <= tol for e in [u0, u1] + list(crossings) + sides):
                continue
            sides.append(u)
            out.append(("virtual", (u, v0), (u, v1)))
        for v in (bv0, bv1):
            if any(abs(v - e) <= tol for e in [v0, v1] + list(levels)):
                continue
            out.append(("virtual", (bu0, v), (bu1, v)))
        out += [("ring", k, p) for k, p in ring.diagonals()]
    return out
