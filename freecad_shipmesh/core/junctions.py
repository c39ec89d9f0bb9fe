"""Web strips meeting at a junction, snapped together (numpy only).

Dictionaries that give their webs as strips already (the reference files) split each web at
its own height / 4: where a 450 mm web meets a 400 mm one, the junction line carries both
webs' strip corners (-100, -112.5, -200, -225 ... mm), and the 12.5 to 37.5 mm pieces between
them become slivers whatever the mesher does (G1's worst defects). The strip lines are not
structure (the strips of one web are one plate, split for meshing), so a strip corner near
another web's strip line is moved onto it, along its web's end: the web's outline and every
real plate, rod and response point stay where they were. An idealisation an expert makes by
hand; reported as a repair, and off with `snap_strip_corners = 0`.

The same holds for a real plate's edge crossing the web's end: a 385 mm web with its flange,
ending on a 740 mm web whose strip line is at 370 mm, leaves a 15 mm piece there, so the strip
line's end moves onto the flange's line too (`snap_targets`). Only strip corners move; what they
move onto is never moved.
"""

import collections
import copy

import numpy as np


def _edges(plate):
    c = plate.corners
    return [(c[k], c[(k + 1) % len(c)]) for k in range(len(c))]


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def snap_strip_corners(dictionary, fraction, tolerance=None):
    """(dictionary, moves): a copy of the dictionary whose web strip corners that lie within
    `fraction` of their strip's width of another web's strip line (a side two strips of that
    web share) are moved onto it, along their own web's end; and one repair entry per moved
    point. Only corners that two coplanar strips share and nothing else uses move; of two
    corners that would move onto each other (both webs end on the junction line), the one
    met first (nearest, then by id) moves and the other stays."""
    if not fraction or fraction <= 0:
        return dictionary, []
    tol = _tol(dictionary, tolerance)
    points = dictionary.points
    normal, shared, covered = _strips(dictionary, tol)
    if not shared:
        return dictionary, []
    users = collections.Counter(c for p in dictionary.plates.values() for c in set(p.corners))
    users.update(e for r in dictionary.rods.values() for e in r.ends)
    response = np.array(list(dictionary.response_points.values()), dtype=float).reshape(-1, 3)

    lines, (a, b, line_normal) = _line_arrays(points, normal, shared)
    edges, (ea, eb, edge_normal) = _edge_arrays(dictionary, tol, shared, covered)
    onto_of = [shared[e] for e in lines] + [[owner] for _, owner in edges]
    a, b = np.concatenate([a, ea]), np.concatenate([b, eb])
    line_normal = np.concatenate([line_normal, edge_normal])
    box_lo, box_hi = np.minimum(a, b) - tol, np.maximum(a, b) + tol
    moves = []
    for e, pair in sorted(shared.items(), key=lambda item: sorted(item[0])):
        for q in sorted(e):
            if users[q] != 2:
                continue
            if len(response) and np.min(np.linalg.norm(response - points[q], axis=1)) <= tol:
                continue
            ends = []  # the far corners of the two strips' short sides at q (the web's end)
            for sid in pair:
                for x, y in _edges(dictionary.plates[sid]):
                    if q in (x, y) and frozenset((x, y)) not in shared:
                        ends.append(points[y if x == q else x] - points[q])
            if len(ends) != 2:
                continue
            direction = _unit(ends[0])
            if abs(direction @ _unit(ends[1]) + 1.0) > 1e-6:
                continue  # not on a straight web end
            limit = fraction * min(np.linalg.norm(v) for v in ends)
            near = np.flatnonzero(np.all((box_lo <= points[q] + limit)
                                         & (box_hi >= points[q] - limit), axis=1))
            hits, ts = crossings(points[q], direction, -limit, limit, a[near], b[near],
                                 line_normal[near], normal[pair[0]], tol)
            candidates = [(int(k), float(t)) for k, t in zip(near[hits], ts)
                          if 1e-9 < abs(t) < limit]
            if candidates:
                k, t = min(candidates, key=lambda kt: (abs(kt[1]), kt[0]))
                moves.append((abs(t), q, points[q] + t * direction, onto_of[k], pair))
    out = copy.copy(dictionary)
    out.points = dict(points)
    moved, vacated, report = set(), [], []
    for distance, q, target, onto, pair in sorted(moves, key=lambda m: (m[0], m[1])):
        if q in moved or any(np.linalg.norm(target - v) <= tol for v in vacated):
            continue  # its partner moved onto this corner's line already
        if any(np.linalg.norm(out.points[q] - out.points[m]) <= tol for m in moved):
            continue
        vacated.append(np.array(out.points[q], dtype=float))
        out.points[q] = target
        moved.add(q)
        report.append({"kind": "strip corner moved", "point": q, "by": round(distance, 6),
                       "strips": sorted(pair), "onto": sorted(onto),
                       "at": [round(float(c), 3) for c in target]})
    return (out, report) if report else (dictionary, [])


def snap_targets(dictionary, tolerance=None):
    """(a, b, normal): the lines a strip line's end the refinement draws may snap onto
    (app.refine.snap_strip_ends), as arrays of end points and their plate's unit normal: the
    sides two coplanar web strips share (the strip lines of webs given as strips; strips a
    web given whole covers are left out: the refinement draws that web's own), then every
    side of every other plane plate, once per plate that has it (sides parallel to a web's
    end never cross it)."""
    tol = _tol(dictionary, tolerance)
    normal, shared, covered = _strips(dictionary, tol)
    strips = _line_arrays(dictionary.points, normal, shared)[1]
    edges = _edge_arrays(dictionary, tol, shared, covered)[1]
    return tuple(np.concatenate(pair) for pair in zip(strips, edges))


def _edge_arrays(dictionary, tol, exclude, covered):
    """([(side, plate id)], (a, b, normal)) of every side of every plane plate, leaving out
    the sides in `exclude` (the strip lines, met as such) and the strips in `covered` (a web
    given whole covers them: the refinement draws that web's lines, and snaps them itself).
    Normals by corner count at once (a call per plate cost 0.15 s at 2,000 plates)."""
    points = dictionary.points
    by_count = collections.defaultdict(list)
    for p in dictionary.plates.values():
        if (p.id not in covered and len(p.corners) >= 3
                and all(c in points for c in p.corners)):
            by_count[len(p.corners)].append(p)
    sides, a, b, normals = [], [], [], []
    for plates in by_count.values():
        xyz = np.array([[points[c] for c in p.corners] for p in plates], dtype=float)
        n = np.cross(xyz, np.roll(xyz, -1, axis=1)).sum(axis=1)  # Newell's sum
        size = np.linalg.norm(n, axis=1)
        n = n / np.where(size > 0, size, 1.0)[:, None]
        plane = np.max(np.abs(np.einsum("pcj,pj->pc", xyz - xyz[:, :1], n)), axis=1) <= tol
        for k in np.flatnonzero((size > 0) & plane):  # warped plates: no one plane to cross
            for x, y in _edges(plates[k]):
                if x != y and frozenset((x, y)) not in exclude:
                    sides.append((frozenset((x, y)), plates[k].id))
                    a.append(points[x])
                    b.append(points[y])
                    normals.append(n[k])
    arrays = (np.array(a, dtype=float).reshape(-1, 3), np.array(b, dtype=float).reshape(-1, 3),
              np.array(normals, dtype=float).reshape(-1, 3))
    return sides, arrays


def _line_arrays(points, normal, shared):
    """The shared sides in a fixed order, and (a, b, normal) arrays of them."""
    lines = sorted(shared, key=sorted)
    a = np.array([points[sorted(e)[0]] for e in lines], dtype=float).reshape(-1, 3)
    b = np.array([points[sorted(e)[1]] for e in lines], dtype=float).reshape(-1, 3)
    return lines, (a, b, np.array([normal[shared[e][0]] for e in lines]).reshape(-1, 3))


def _strips(dictionary, tol):
    """({strip id: unit normal}, {frozenset of 2 point ids: [the 2 strips sharing that side]},
    {ids of the strips a web given whole covers}): the first two of the web strips not so
    covered."""
    points = dictionary.points
    strips = [p for p in dictionary.plates.values()
              if p.strip_of is not None and len(p.corners) == 4
              and all(c in points for c in p.corners)]
    wholes = [np.array([points[c] for c in p.corners], dtype=float)
              for p in dictionary.plates.values() if p.kind == "web" and p.strip_of is None
              and len(p.corners) == 4 and all(c in points for c in p.corners)]
    wholes = [(w, n) for w in wholes for n in (_quad_normal(w),) if n is not None]
    wholes = (wholes, np.array([w.min(axis=0) for w, _ in wholes]).reshape(-1, 3) - tol,
              np.array([w.max(axis=0) for w, _ in wholes]).reshape(-1, 3) + tol)
    covered = {p.id for p in strips if _covered(p, points, wholes, tol)}
    strips = [p for p in strips if p.id not in covered]
    normal = {p.id: n for p in strips
              for n in (_quad_normal(np.array([points[c] for c in p.corners])),) if n is not None}
    owners = collections.defaultdict(list)
    for p in strips:
        if p.id in normal:
            for a, b in _edges(p):
                owners[frozenset((a, b))].append(p.id)
    shared = {e: o for e, o in owners.items() if len(e) == 2 and len(o) == 2
              and abs(abs(normal[o[0]] @ normal[o[1]]) - 1.0) < 1e-6}
    return normal, shared, covered


def _quad_normal(xyz):
    """Unit normal of a 4-corner outline (from its diagonals), None when it has no area."""
    n = np.cross(xyz[2] - xyz[0], xyz[3] - xyz[1])
    length = np.linalg.norm(n)
    return n / length if length > 0 else None


def _tol(dictionary, tolerance):
    return max(dictionary.tolerance if tolerance is None else tolerance, 1e-6)


def _covered(strip, points, wholes, tol):
    """True when a web given whole (the refinement splits it itself, from these strips'
    levels) lies in the strip's plane and holds its corners: such strips are replaced, and
    their corners are the whole web's strip levels, not to be moved. wholes: ([(corners, unit
    normal)], box lows, box highs enlarged by tol), worked out once (a normal for each strip
    and web cost 21 s at 2,800 strips and 46 webs)."""
    xyz = np.array([points[c] for c in strip.corners], dtype=float)
    webs, box_lo, box_hi = wholes
    inside = np.all((xyz.min(axis=0) >= box_lo) & (xyz.max(axis=0) <= box_hi), axis=1)
    return any(np.max(np.abs((xyz - webs[k][0][0]) @ webs[k][1])) <= tol
               for k in np.flatnonzero(inside))


def crossings(origin, direction, t_lo, t_hi, a, b, normal, own_normal, tol):
    """(indices, t): the segments a[k]-b[k] of webs in other planes than `own_normal` whose
    plane (normal[k]) holds `origin`, that the line origin + t * direction (a unit vector)
    crosses within tol, for t_lo <= t <= t_hi. Every segment at once (the 2 x 2 normal
    equations of the closest points); used for web strip corners here and for the ends of
    the strip lines the refinement draws (app.refine.snap_strip_ends)."""
    a, b, normal = (np.asarray(x, dtype=float).reshape(-1, 3) for x in (a, b, normal))
    if not len(a):
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    e, r = b - a, a - origin
    de, ee = e @ direction, np.einsum("ij,ij->i", e, e)
    det = ee - de * de  # direction is a unit vector
    ok = (np.abs(np.abs(normal @ own_normal) - 1.0) > 1e-6) & (
        np.abs(np.einsum("ij,ij->i", -r, normal)) <= tol) & (det > 1e-12 * np.maximum(ee, 1e-300))
    det = np.where(ok, det, 1.0)
    dr, er = r @ direction, np.einsum("ij,ij->i", e, r)
    t = (ee * dr - de * er) / det
    s = (de * dr - er) / det
    gap = np.linalg.norm(origin + t[:, None] * direction - (a + s[:, None] * e), axis=1)
    hit = ok & (s >= -1e-9) & (s <= 1.0 + 1e-9) & (t >= t_lo) & (t <= t_hi) & (gap <= tol)
    return np.flatnonzero(hit), t[hit]
