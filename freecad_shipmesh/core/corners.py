"""Opening corners too tight for the mesh, idealised as sharp (numpy only).

A rounded rectangle's corner arc of radius r carries one segment at least, a chord of
r x sqrt(2). Beside elements of the minimum size h that chord keeps the class edge ratio (1/3)
only where r >= h / (3 sqrt 2), about 0.24 h; a tighter corner leaves a short edge that no
element beside it can conform to (a 500 mm lightening hole with 22 mm corners in a mesh of
150 mm: red slivers at each of its corners), and `opening_segments` asks 2 segments there, half
as long. A class expert meshes such an opening with sharp corners: its bounding box and sides
stay where they were, the plate loses (4 - pi) r^2 more of its area (0.04 % of that opening's
at r = 22 mm). Reported as a repair per opening; `sharp_corners = 0` keeps every corner.

Circles and slots are left as they are: their arcs are the opening's ends, not its corners.
"""

import copy
import math

import numpy as np

from .dictionary import OutlineOpening
from .dictionary import ParametricOpening
from .dictionary import Segment
from .dictionary import arc_geometry

SHARP_CORNER = 1.0 / (3.0 * math.sqrt(2.0))  # of the minimum size: the default limit (above)
TANGENT = 1e-3  # rad: an arc meets its lines this close to tangentially to be a corner fillet
MAX_SWEEP = 0.5 * math.pi + 1e-6  # rad: a corner turns by 90 degrees at most (an acute one too)


def sharpen_corners(dictionary, fraction, min_size):
    """(dictionary, repairs): a copy of the dictionary whose openings' corner arcs of radius
    below `fraction` x `min_size` are sharp corners, and one repair entry per opening changed.
    Parametric openings keep their bounding box (a + 2r by b + 2r, r = 0); an outline opening's
    two lines are carried on to where they meet. The user's dictionary is left as it is."""
    if not fraction or fraction <= 0 or not min_size or min_size <= 0:
        return dictionary, []
    limit = fraction * min_size
    plates, repairs = {}, []
    for pid, plate in dictionary.plates.items():
        openings, changed = [], False
        for k, opening in enumerate(plate.openings):
            sharp, radius = _sharpened(opening, limit)
            if sharp is not None:
                changed = True
                frame = dictionary.plate_frame(plate) if isinstance(
                    opening, ParametricOpening) else None
                repairs.append({"kind": "opening corners sharpened", "plate": pid,
                                "opening": k, "radius": round(float(radius), 6),
                                "limit": round(float(limit), 6),
                                "at": [round(float(c), 3) for c in _centre(opening, frame)]})
            openings.append(opening if sharp is None else sharp)
        if changed:
            plates[pid] = copy.copy(plate)
            plates[pid].openings = openings
    if not repairs:
        return dictionary, []
    out = copy.copy(dictionary)
    out.plates = {pid: plates.get(pid, plate) for pid, plate in dictionary.plates.items()}
    return out, repairs


def _sharpened(opening, limit):
    """(the opening with sharp corners, the largest radius taken out), or (None, 0)."""
    if isinstance(opening, ParametricOpening):
        a, b, r = opening.sides()
        if a > 0.0 and b > 0.0 and 0.0 < r < limit:
            return ParametricOpening(opening.x, opening.y, opening.phi, a + 2.0 * r,
                                     b + 2.0 * r, 0.0), r
        return None, 0.0
    if isinstance(opening, OutlineOpening):
        return _sharpened_outline(opening.outline, limit)
    return None, 0.0


def _sharpened_outline(outline, limit):
    """An outline's corner fillets (an arc of radius below `limit`, turning by 90 degrees at
    most, between two lines it meets tangentially) replaced by the two lines carried on to
    where they meet."""
    n = len(outline)
    if n < 3:
        return None, 0.0
    corner = [False] * n
    largest = 0.0
    for k, seg in enumerate(outline):
        before, after = outline[k - 1], outline[(k + 1) % n]
        if seg.kind != "arc" or before.kind != "line" or after.kind != "line":
            continue
        p = np.asarray(seg.points, dtype=float)
        try:
            centre, radius, sweep = arc_geometry(p[0], p[1], p[2])
        except ValueError:
            continue
        if radius >= limit or sweep > MAX_SWEEP:
            continue
        if not (_tangent(before, p[0], centre) and _tangent(after, p[2], centre)):
            continue
        corner[k] = True
        largest = max(largest, radius)
    if not any(corner) or any(corner[k] and corner[(k + 1) % n] for k in range(n)):
        return None, 0.0  # none, or two fillets back to back (no line between to carry on)
    points = {}  # index of a line -> its new end points
    for k in range(n):
        if not corner[k]:
            continue
        meet = _meeting_point(outline[k - 1], outline[(k + 1) % n])
        if meet is None:
            return None, 0.0
        arc = np.asarray(outline[k].points, dtype=float)
        for line, end in (((k - 1) % n, arc[0]), ((k + 1) % n, arc[-1])):
            ends = list(points.get(line, outline[line].points))
            ends[int(np.argmin([np.linalg.norm(np.asarray(q) - end) for q in ends]))] = meet
            points[line] = tuple(ends)
    segments = [Segment("line", points[k]) if k in points else seg
                for k, seg in enumerate(outline) if not corner[k]]
    return OutlineOpening(segments), largest


def _tangent(line, at, centre):
    """The line ends at the arc's end `at` and runs square to the arc's radius there."""
    p = np.asarray(line.points, dtype=float)
    along, radius = p[1] - p[0], at - centre
    size = np.linalg.norm(along) * np.linalg.norm(radius)
    touches = min(np.linalg.norm(p[0] - at), np.linalg.norm(p[1] - at))
    return size > 0.0 and touches <= 1e-6 * max(1.0, np.linalg.norm(radius)) and (
        abs(along @ radius) / size < TANGENT)


def _meeting_point(first, second):
    """Where the lines through two segments meet (their closest point), None if parallel."""
    a, b = (np.asarray(s.points, dtype=float) for s in (first, second))
    u, v, w = a[1] - a[0], b[1] - b[0], a[0] - b[0]
    uu, uv, vv, uw, vw = u @ u, u @ v, v @ v, u @ w, v @ w
    det = uu * vv - uv * uv
    if det <= 1e-12 * uu * vv:
        return None
    s = (uv * vw - vv * uw) / det
    t = (uu * vw - uv * uw) / det
    return tuple(0.5 * ((a[0] + s * u) + (b[0] + t * v)))


def _centre(opening, frame):
    """The opening's centre in global coordinates (frame: its plate's, for a parametric one)."""
    if isinstance(opening, ParametricOpening):
        origin, ex, ey = frame
        return origin + opening.x * ex + opening.y * ey
    return np.mean([np.asarray(s.points[0], dtype=float) for s in opening.outline], axis=0)
