"""Checks of an element dictionary that name the element at fault.

Errors make the dictionary unusable (a dangling point id, a plate of zero area, an opening that
crosses its plate's outline); warnings are facts the user should know (a warped 4-corner plate).
"""

import functools
import math

import numpy as np

from . import forked
from . import profiles
from .dictionary import DictionaryError
from .dictionary import PLATE_KINDS
from .dictionary import POINT_EPS
from .dictionary import RELATIVE_EPS
from .dictionary import OutlineOpening
from .dictionary import ParametricOpening
from .dictionary import ROD_KINDS
from .dictionary import WARP_TOLERANCE
from .dictionary import arc_geometry
from .dictionary import frame_of
from .dictionary import length_tolerance
from .dictionary import opening_area
from .dictionary import polygon_area
from .dictionary import warp_of

OPENING_SAMPLES_PER_SEGMENT = 16  # at least, per segment; arcs get more (see ARC_SAGITTA)
MAX_SAMPLES_PER_ARC = 4096
ARC_SAGITTA = 1e-5  # largest gap between an arc and its sampled chords, relative to plate size
SECTION_NUMBERS = ("area", "iy", "iz", "j")
APART_FROM = 1000  # openings: from this many, two processes check the plates
MAX_COORDINATE = 1e9  # mm (1,000 km): beyond it a coordinate is a stray value or other units,
# and its round-off (1e-7 mm at 1e9) reaches OpenCASCADE's confusion distance
WIDTH_DIRECTIONS = 180  # an outline opening's width: its least range over these directions
PAIRS_PER_BATCH = 1 << 20  # candidate edge pairs tested at once by _self_crossing


def check(dictionary):
    """Raise DictionaryError listing every error; return the list of warnings."""
    errors, warnings = validate(dictionary)
    if errors:
        raise DictionaryError(errors)
    return warnings


def validate(dictionary):
    """Return (errors, warnings), two lists of messages, each naming its element."""
    errors, warnings = [], []
    bad_points, extent = _check_points(dictionary.points, "point", errors)
    _check_points(dictionary.response_points, "response point", errors)
    if not (_is_number(dictionary.tolerance) and math.isfinite(dictionary.tolerance)
            and dictionary.tolerance >= 0):
        errors.append("tolerance {} is not a non-negative length".format(dictionary.tolerance))
        return errors, warnings
    if (dictionary.plates or dictionary.rods) and len(dictionary.points) - len(bad_points) > 1 \
            and extent <= dictionary.tolerance:
        errors.append("model: {:.3g} mm across, not more than the tolerance {:g} mm: coordinates "
                      "are in mm; is the model scaled, or in other units?".format(
                          extent, dictionary.tolerance))
        return errors, warnings
    zero = length_tolerance(extent)
    floor = max(float(dictionary.tolerance), zero)
    plate_errors, plate_warnings = _check_plates(dictionary, list(dictionary.plates.values()),
                                                 bad_points, floor)
    errors += plate_errors
    warnings += plate_warnings
    for rod in dictionary.rods.values():
        _check_rod(dictionary, rod, bad_points, zero, floor, errors)
    hints = dictionary.hints
    for name in ("min_size", "max_size"):
        value = getattr(hints, name)
        if value is not None and not (math.isfinite(value) and value > 0):
            errors.append("mesh hint {}: {} is not a positive size".format(name, value))
    for list_name in ("web_heights", "strip_widths"):
        for k, value in enumerate(getattr(hints, list_name, ())):
            if not (_is_number(value) and math.isfinite(value) and value > 0):
                errors.append("mesh hint {}[{}]: {!r} is not a positive length".format(
                    list_name, k, value))
    if hints.min_size and hints.max_size and hints.min_size > hints.max_size:
        errors.append(
            "mesh hints: min_size {} exceeds max_size {}".format(hints.min_size, hints.max_size)
        )
    return errors, warnings


def _check_plates(dictionary, plates, bad_points, floor):
    """(errors, warnings) of the plates, in their order. From APART_FROM openings on, a forked
    copy of this process (core.forked) checks the second part of the plates (split by their
    openings, the costly part) while this one checks the first. floor: the width up to which a
    plate or an opening is no geometry here (the Boolean tolerance, at least round-off's)."""
    weights = np.cumsum([1 + len(p.openings) for p in plates])
    if not len(plates) or weights[-1] - len(plates) < APART_FROM:
        return _check_some(dictionary, plates, bad_points, floor)
    half = int(np.searchsorted(weights, 0.5 * weights[-1])) + 1
    parts = [plates[:half], plates[half:]]
    done, _ = forked.run_tasks(lambda k: _check_some(dictionary, parts[k], bad_points, floor),
                               shares=[[0], [1]])
    return done[0][0] + done[1][0], done[0][1] + done[1][1]


def _check_some(dictionary, plates, bad_points, floor):
    errors, warnings = [], []
    for plate in plates:
        _check_plate(dictionary, plate, bad_points, floor, errors, warnings)
    return errors, warnings


def _is_number(value):
    return isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)


def _check_points(points, label, errors):
    """Each point: 3 coordinates, finite, within MAX_COORDINATE (tested on all at once).
    Returns (the ids of the points failing, the largest range of the others' coordinates)."""
    shaped = [pid for pid, xyz in points.items() if np.shape(xyz) == (3,)]
    bad = set(points) - set(shaped)
    for pid in points:
        if pid in bad:
            errors.append("{} {}: needs 3 coordinates, has {}".format(label, pid,
                                                                      np.size(points[pid])))
    if not shaped:
        return bad, 0.0
    xyz = np.array([points[pid] for pid in shaped], dtype=float)
    finite = np.all(np.isfinite(xyz), axis=1)
    with np.errstate(invalid="ignore"):
        far = finite & (np.max(np.abs(xyz), axis=1) > MAX_COORDINATE)
    for k in np.flatnonzero(~finite | far):
        pid, value = shaped[k], xyz[k]
        if not finite[k]:
            errors.append("{} {}: coordinate is NaN or infinite: {}".format(label, pid,
                                                                           list(value)))
        else:
            errors.append("{} {}: coordinate {:.3g} mm is beyond {:.0e} mm (1,000 km): a stray "
                          "value, or other units".format(
                              label, pid, float(value[int(np.argmax(np.abs(value)))]),
                              MAX_COORDINATE))
    usable = finite & ~far
    bad.update(shaped[k] for k in np.flatnonzero(~usable))
    extent = float(np.max(np.ptp(xyz[usable], axis=0))) if usable.any() else 0.0
    return bad, extent


def _check_plate(dictionary, plate, bad_points, floor, errors, warnings):
    name = "plate {}".format(plate.id)
    if plate.kind not in PLATE_KINDS:
        errors.append("{}: unknown kind {!r} (one of {})".format(name, plate.kind, PLATE_KINDS))
    if plate.thickness is not None and not (
        math.isfinite(plate.thickness) and plate.thickness > 0
    ):
        errors.append("{}: thickness {} is not positive".format(name, plate.thickness))
    if len(plate.corners) < 3:
        errors.append("{}: has {} corners, needs 3 or more".format(name, len(plate.corners)))
        return
    dangling = [c for c in plate.corners if c not in dictionary.points]
    if dangling:
        errors.append("{}: corner point id {} does not exist".format(name, ", ".join(dangling)))
        return
    if any(c in bad_points for c in plate.corners):
        return
    if len(set(plate.corners)) != len(plate.corners):
        errors.append("{}: a corner point is repeated: {}".format(name, plate.corners))
        return
    corners = dictionary.corner_array(plate)
    size = float(np.max(np.ptp(corners, axis=0)))
    edges = np.roll(corners, -1, axis=0) - corners
    if size <= POINT_EPS or np.min(np.linalg.norm(edges, axis=1)) <= length_tolerance(size):
        errors.append("{}: zero area (coincident corners)".format(name))
        return
    n = len(corners)
    order = np.arange(n)
    before = corners - corners[order - 1]  # here - previous corner
    after = corners[(order + 1) % n] - corners  # next corner - here
    cross = np.linalg.norm(np.cross(before, after), axis=1)
    lengths = np.linalg.norm(before, axis=1) * np.linalg.norm(after, axis=1)
    collinear = [plate.corners[i] for i in np.flatnonzero(cross <= 1e-9 * lengths)]
    if len(collinear) == n or _all_collinear(corners):
        errors.append("{}: zero area (all corners on one line)".format(name))
        return
    if collinear:
        errors.append(
            "{}: collinear corners (corner {} lies on the line of its neighbours)".format(
                name, ", ".join(collinear)
            )
        )
        return
    warp = warp_of(corners)
    if warp > WARP_TOLERANCE:
        if n == 4:
            warnings.append(
                "{}: warped, its corners are up to {:.3g} mm off their mean plane".format(
                    name, warp * float(np.max(np.linalg.norm(corners - corners.mean(0), axis=1)))
                )
            )
        else:
            errors.append("{}: {} corners not in one plane (only 4-corner plates may be "
                          "warped)".format(name, n))
            return
    frame = frame_of(corners)
    origin, ex, ey = frame
    poly = np.column_stack(((corners - origin) @ ex, (corners - origin) @ ey))
    crossing = _self_crossing(poly, RELATIVE_EPS * size)
    if crossing is not None:
        i, j = crossing
        errors.append("{}: its outline crosses itself (edge {}-{} meets edge {}-{})".format(
            name, plate.corners[i], plate.corners[(i + 1) % n], plate.corners[j],
            plate.corners[(j + 1) % n]))
        return
    area = polygon_area(corners, frame)
    if area <= RELATIVE_EPS * size * size:
        errors.append("{}: zero area".format(name))
        return
    width = float(np.min(np.ptp(poly, axis=0)))
    if width <= floor:
        errors.append("{}: {:.3g} mm wide ({:.3g} mm long), not more than the tolerance {:g} mm: "
                      "the fuse would collapse it".format(
                          name, width, float(np.max(np.ptp(poly, axis=0))), floor))
        return
    if plate.openings:
        _check_overlaps(plate, _check_openings(dictionary, plate, corners, frame, warp, floor,
                                               errors), errors)


def _self_crossing(poly, eps):
    """(i, j), i < j, the first two non-adjacent edges of a closed 2D polygon that cross or
    touch (edge i runs from corner i to i + 1), or None.

    Sweep and prune: edges sorted by their box's low x; each is tested only against the edges
    whose box starts within its own x range and meets its y range, in batches of numpy
    arithmetic. n log n for an outline of short edges; a tooth-comb of long parallel edges
    makes more pairs, each still a vector operation."""
    n = len(poly)
    if n < 4:
        return None
    start, end = poly, np.roll(poly, -1, axis=0)
    low, high = np.minimum(start, end) - eps, np.maximum(start, end) + eps
    order = np.argsort(low[:, 0], kind="stable")
    reach = np.searchsorted(low[order, 0], high[order, 0], side="right")
    counts = np.maximum(reach - np.arange(1, n + 1), 0)
    found = None
    first = 0
    while first < n:
        last = first + max(1, int(np.searchsorted(np.cumsum(counts[first:]), PAIRS_PER_BATCH)))
        rows = np.arange(first, min(last, n))
        first = rows[-1] + 1
        total = int(counts[rows].sum())
        if not total:
            continue
        row = np.repeat(rows, counts[rows])
        offsets = np.arange(total) - np.repeat(np.cumsum(counts[rows]) - counts[rows],
                                               counts[rows])
        i, j = order[row], order[row + 1 + offsets]
        i, j = np.minimum(i, j), np.maximum(i, j)
        keep = ((j - i > 1) & ~((i == 0) & (j == n - 1))
                & (low[i, 1] <= high[j, 1]) & (low[j, 1] <= high[i, 1]))
        i, j = i[keep], j[keep]
        hit = _edges_meet(start[i], end[i], start[j], end[j], eps)
        if hit.any():
            pairs = sorted(zip(i[hit].tolist(), j[hit].tolist()))
            found = pairs[0] if found is None else min(found, pairs[0])
    return None if found is None else tuple(found)


def _edges_meet(a, b, c, d, eps):
    """Per row, whether segment a-b crosses or touches segment c-d (points within eps of the
    other segment's line count as on it)."""
    def orient(p, q, r):
        value = (q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (
            r[:, 0] - p[:, 0])
        scale = np.maximum(np.linalg.norm(q - p, axis=1), 1e-300)
        return np.where(np.abs(value) <= eps * scale, 0, np.sign(value))

    def on_segment(p, q, r):
        return np.all((np.minimum(p, q) - eps <= r) & (r <= np.maximum(p, q) + eps), axis=1)

    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    return (((o1 * o2 < 0) & (o3 * o4 < 0))
            | ((o1 == 0) & on_segment(a, b, c)) | ((o2 == 0) & on_segment(a, b, d))
            | ((o3 == 0) & on_segment(c, d, a)) | ((o4 == 0) & on_segment(c, d, b)))


def _all_collinear(corners):
    centred = corners - corners.mean(axis=0)
    s = np.linalg.svd(centred, compute_uv=False)
    return s[1] <= 1e-12 * max(s[0], 1.0)


@functools.lru_cache(maxsize=64)
def _fractions(count):
    """count fractions from 0 to 1, 1 excluded (cached and read-only: many segments share a
    count)."""
    t = np.linspace(0.0, 1.0, count, endpoint=False)
    t.setflags(write=False)
    return t


def _sample(segment, count, geometry=None):
    """Points along a line or arc segment (global coordinates), its end point excluded;
    geometry: the arc's arc_geometry() where known."""
    p = np.asarray(segment.points, dtype=float)
    t = _fractions(count)
    if segment.kind == "line":
        return p[0] + t[:, None] * (p[1] - p[0])
    centre, radius, sweep = geometry or arc_geometry(p[0], p[1], p[2])
    u = (p[0] - centre) / radius
    e1, e2 = p[1] - p[0], p[2] - p[1]
    normal = np.array([e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                       e1[0] * e2[1] - e1[1] * e2[0]])
    normal /= math.sqrt(float(normal @ normal))
    w = np.array([normal[1] * u[2] - normal[2] * u[1], normal[2] * u[0] - normal[0] * u[2],
                  normal[0] * u[1] - normal[1] * u[0]])
    ang = t * sweep
    return centre + radius * (np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * w)


def _sample_outline(segments, count):
    """(len(segments) * count, 3): np.vstack of _sample(s, count) over the segments, all lines
    at once and all arcs at once. The arithmetic is _sample's, element by element (each arc's
    normal length too: one dot product per arc, batched), so the points are the same floats:
    the refinement's split lines are laid out from them."""
    t = _fractions(count)
    out = np.empty((len(segments), count, 3))
    line = np.array([s.kind == "line" for s in segments], dtype=bool)
    if line.any():
        p = np.array([s.points for s, is_line in zip(segments, line) if is_line], dtype=float)
        out[line] = p[:, None, 0] + t[None, :, None] * (p[:, None, 1] - p[:, None, 0])
    if not line.all():
        p = np.array([s.points for s, is_line in zip(segments, line) if not is_line],
                     dtype=float)
        geometry = [arc_geometry(*q) for q in p]
        centre = np.array([g[0] for g in geometry])
        radius = np.array([g[1] for g in geometry])
        sweep = np.array([g[2] for g in geometry])
        u = (p[:, 0] - centre) / radius[:, None]
        e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 1]
        normal = np.column_stack((e1[:, 1] * e2[:, 2] - e1[:, 2] * e2[:, 1],
                                  e1[:, 2] * e2[:, 0] - e1[:, 0] * e2[:, 2],
                                  e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]))
        normal /= np.sqrt(np.matmul(normal[:, None, :], normal[:, :, None]))[:, 0]
        w = np.column_stack((normal[:, 1] * u[:, 2] - normal[:, 2] * u[:, 1],
                             normal[:, 2] * u[:, 0] - normal[:, 0] * u[:, 2],
                             normal[:, 0] * u[:, 1] - normal[:, 1] * u[:, 0]))
        ang = t[None, :] * sweep[:, None]
        out[~line] = centre[:, None] + radius[:, None, None] * (
            np.cos(ang)[:, :, None] * u[:, None] + np.sin(ang)[:, :, None] * w[:, None])
    return out.reshape(-1, 3)


def _samples(segment, sagitta):
    """Samples of a segment dense enough that no part of an arc is farther than about
    `sagitta` from the chords between them; returns (points, the sagitta reached)."""
    if segment.kind != "arc":
        return _sample(segment, OPENING_SAMPLES_PER_SEGMENT), 0.0
    p = np.asarray(segment.points, dtype=float)
    geometry = arc_geometry(p[0], p[1], p[2])
    _, radius, sweep = geometry
    count = OPENING_SAMPLES_PER_SEGMENT
    if sagitta > 0 and radius > sagitta:
        step = 2.0 * math.acos(1.0 - sagitta / radius)
        count = max(count, int(math.ceil(sweep / step)))
    count = min(count, MAX_SAMPLES_PER_ARC)
    reached = radius * (1.0 - math.cos(0.5 * sweep / count))
    return _sample(segment, count, geometry), reached


def _inside(poly_uv, pts_uv):
    """Even-odd point-in-polygon, vectorised over points; returns bool per point. Only the
    edges a ray towards +x from one of the points can cross take part (those spanning the
    points' y range and reaching right of them), so an opening costs its neighbourhood in the
    outline, not the whole outline."""
    if not len(pts_uv):
        return np.zeros(0, dtype=bool)
    start, end = poly_uv, np.roll(poly_uv, -1, axis=0)
    (x_low, y_low), (_, y_high) = pts_uv.min(axis=0), pts_uv.max(axis=0)
    near = ((np.maximum(start[:, 1], end[:, 1]) >= y_low)
            & (np.minimum(start[:, 1], end[:, 1]) <= y_high)
            & (np.maximum(start[:, 0], end[:, 0]) >= x_low))
    start, end = start[near], end[near]
    x, y = pts_uv[:, 0][:, None], pts_uv[:, 1][:, None]
    x0, y0 = start[:, 0][None, :], start[:, 1][None, :]
    x1, y1 = end[:, 0][None, :], end[:, 1][None, :]
    with np.errstate(over="ignore", invalid="ignore"):  # a level edge: never straddles
        crosses = ((y0 > y) != (y1 > y)) & (
            x < (x1 - x0) * (y - y0) / np.where(y1 == y0, 1e-300, y1 - y0) + x0
        )
    return np.count_nonzero(crosses, axis=1) % 2 == 1


def _distance_to_outline(poly_uv, pts_uv, reach=np.inf):
    """Per point, its distance to the polygon's outline, where that is at most ``reach`` (inf
    beyond: only the edges within reach of the points' box are measured)."""
    a, b = poly_uv, np.roll(poly_uv, -1, axis=0)
    low, high = pts_uv.min(axis=0) - reach, pts_uv.max(axis=0) + reach
    near = np.all((np.maximum(a, b) >= low) & (np.minimum(a, b) <= high), axis=1)
    if not near.any():
        return np.full(len(pts_uv), np.inf)
    a, b = a[near][None, :, :], b[near][None, :, :]
    p = pts_uv[:, None, :]
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=2) / np.maximum(np.sum(ab * ab, axis=2), 1e-300), 0, 1)
    closest = a + t[:, :, None] * ab
    return np.min(np.linalg.norm(p - closest, axis=2), axis=1)


def _parametric_uv(opening, sagitta):
    """Samples of a ParametricOpening's outline in its plate frame, counter-clockwise, computed
    directly in 2D (the same outline as its local_outline()); returns (uv, sagitta reached)."""
    count = OPENING_SAMPLES_PER_SEGMENT
    a, b, r = opening.sides()
    if r > 0.0 and sagitta > 0 and r > sagitta:
        step = 2.0 * math.acos(1.0 - sagitta / r)
        count = max(count, int(math.ceil(0.5 * math.pi / step)))
    count = min(count, MAX_SAMPLES_PER_ARC)
    shape, reached = _parametric_shape(a, b, r, opening.phi, count)
    return shape + (opening.x, opening.y), reached


@functools.lru_cache(maxsize=256)
def _parametric_shape(a, b, r, phi, count):
    """The outline samples of a centred ParametricOpening of sides (a, b, r) (cached: models
    repeat their holes); count samples per quarter circle, a straight side only where its
    length (b, a, b, a after each corner) is not zero, as in its local_outline()."""
    a2, b2 = 0.5 * a, 0.5 * b
    line_t = np.linspace(0.0, 1.0, OPENING_SAMPLES_PER_SEGMENT, endpoint=False)[:, None]
    pieces, reached = [], 0.0
    if r == 0.0:
        corners = np.array([(-a2, -b2), (a2, -b2), (a2, b2), (-a2, b2)])
        for i in range(4):
            pieces.append(corners[i] + line_t * (corners[(i + 1) % 4] - corners[i]))
    else:
        reached = r * (1.0 - math.cos(0.25 * math.pi / count))
        angles = np.linspace(0.0, 0.5 * math.pi, count, endpoint=False)
        centres = [(a2, -b2), (a2, b2), (-a2, b2), (-a2, -b2)]
        starts = [-0.5 * math.pi, 0.0, 0.5 * math.pi, math.pi]
        straight = [b, a, b, a]
        for i, ((cx, cy), t0) in enumerate(zip(centres, starts)):
            t = t0 + angles
            pieces.append(np.column_stack((cx + r * np.cos(t), cy + r * np.sin(t))))
            if straight[i] > 0.0:
                end = np.array([cx + r * math.cos(t0 + 0.5 * math.pi),
                                cy + r * math.sin(t0 + 0.5 * math.pi)])
                (nx, ny), nt = centres[(i + 1) % 4], starts[(i + 1) % 4]
                nxt = np.array([nx + r * math.cos(nt), ny + r * math.sin(nt)])
                pieces.append(end + line_t * (nxt - end))
    local = np.vstack(pieces)
    cos, sin = math.cos(math.radians(phi)), math.sin(math.radians(phi))
    shape = np.column_stack((cos * local[:, 0] - sin * local[:, 1],
                             sin * local[:, 0] + cos * local[:, 1]))
    shape.setflags(write=False)
    return shape, reached


def _check_opening(dictionary, plate, k, opening, frame, warp, size, normal, errors):
    """Check one opening's own data and sample its outline; return (uv samples in the plate
    frame (M, 2), the largest gap between them and the exact outline), or None. size: the
    plate's extent in its frame; normal: ex x ey."""
    name = "plate {} opening {}".format(plate.id, k + 1)
    origin, ex, ey = frame
    if isinstance(opening, ParametricOpening):
        values = {f: getattr(opening, f) for f in ("x", "y", "phi", "a", "b", "r")}
        bad = [f for f, v in values.items() if not (_is_number(v) and math.isfinite(v))]
        if bad:
            errors.append("{}: {} is not a finite number".format(name, ", ".join(bad)))
            return None
        problem = opening.problem()
        if problem:
            errors.append("{}: {}".format(name, problem))
            return None
        uv, sagitta = _parametric_uv(opening, ARC_SAGITTA * size)
        return uv, sagitta
    try:
        segments = opening.segments(frame)
        if not segments:
            errors.append("{}: empty outline".format(name))
            return None
        sampled = [_samples(s, ARC_SAGITTA * size) for s in segments]
    except (ValueError, ZeroDivisionError, TypeError) as exc:
        errors.append("{}: outline cannot be built: {}".format(name, exc))
        return None
    pts = np.vstack([p for p, _ in sampled])
    sagitta = max(g for _, g in sampled)
    if not np.all(np.isfinite(pts)):
        errors.append("{}: outline has NaN or infinite coordinates".format(name))
        return None
    if isinstance(opening, OutlineOpening):
        gap_tolerance = length_tolerance(size)
        for j, seg in enumerate(segments):
            end = np.asarray(seg.points[-1], dtype=float)
            start = np.asarray(segments[(j + 1) % len(segments)].points[0], dtype=float)
            gap = float(np.linalg.norm(end - start))
            if gap > gap_tolerance:
                errors.append("{}: outline is not closed ({:.3g} mm gap after segment {})".format(
                    name, gap, j + 1))
                return None
        if warp <= WARP_TOLERANCE:
            off = float(np.max(np.abs((pts - origin) @ normal)))
            if off > dictionary.tolerance:
                errors.append("{}: outline is {:.3g} mm off its plate's plane".format(name, off))
                return None
    uv = np.column_stack(((pts - origin) @ ex, (pts - origin) @ ey))
    return uv, sagitta


def _check_openings(dictionary, plate, corners, frame, warp, floor, errors):
    """Check every opening of a plate; return their sampled outlines in the plate frame (None
    for an opening found wrong). The outline tests run on all openings of the plate at once."""
    origin, ex, ey = frame
    poly = np.column_stack(((corners - origin) @ ex, (corners - origin) @ ey))
    size = float(np.max(np.ptp(poly, axis=0)))
    normal = np.cross(ex, ey)
    sampled = [_check_opening(dictionary, plate, k, opening, frame, warp, size, normal, errors)
               for k, opening in enumerate(plate.openings)]
    good = [k for k, entry in enumerate(sampled) if entry is not None]
    outlines = [None] * len(sampled)
    if not good:
        return outlines
    width = {k: _opening_width(plate.openings[k], sampled[k][0]) for k in good}
    for k in good:
        uv, sagitta = sampled[k]
        name = "plate {} opening {}".format(plate.id, k + 1)
        inside = _inside(poly, uv)
        reach = max(RELATIVE_EPS * size, sagitta)
        touching = _distance_to_outline(poly, uv, reach) <= reach
        low, high = uv.min(axis=0), uv.max(axis=0)
        near = poly[np.all((poly >= low) & (poly <= high), axis=1)]
        corners_in = _inside(uv, near)  # a plate corner inside the opening: outlines cross
        if not inside.any() and not corners_in.any():
            errors.append("{}: lies outside its plate's outline".format(name))
        elif not np.all(inside & ~touching) or corners_in.any():
            errors.append("{}: crosses or touches its plate's outline".format(name))
        elif RELATIVE_EPS * size < width[k] <= floor:
            errors.append("{}: {:.3g} mm wide, not more than the tolerance {:g} mm: the fuse "
                          "would collapse it".format(name, width[k], floor))
        elif opening_area(plate.openings[k], frame) <= RELATIVE_EPS * size * size:
            errors.append("{}: zero area".format(name))
        else:
            outlines[k] = uv
    return outlines


def _opening_width(opening, uv):
    """An opening's narrowest width: a + 2r or b + 2r of a parametric one, else the least
    range of its outline samples over WIDTH_DIRECTIONS directions."""
    if isinstance(opening, ParametricOpening):
        a, b, r = opening.sides()
        return min(a, b) + 2.0 * r
    angles = np.linspace(0.0, math.pi, WIDTH_DIRECTIONS, endpoint=False)
    return float(np.min(np.ptp(uv @ np.array([np.cos(angles), np.sin(angles)]), axis=0)))


def _check_overlaps(plate, outlines, errors):
    """Openings of one plate that overlap (or one inside another)."""
    boxes = [None if uv is None else (uv.min(axis=0), uv.max(axis=0)) for uv in outlines]
    for i in range(len(outlines)):
        for j in range(i + 1, len(outlines)):
            if boxes[i] is None or boxes[j] is None:
                continue
            (lo_i, hi_i), (lo_j, hi_j) = boxes[i], boxes[j]
            if np.any(lo_i > hi_j) or np.any(lo_j > hi_i):
                continue
            if _inside(outlines[j], outlines[i]).any() or _inside(outlines[i], outlines[j]).any():
                errors.append("plate {}: openings {} and {} overlap".format(plate.id, i + 1,
                                                                            j + 1))


def _check_rod(dictionary, rod, bad_points, zero, floor, errors):
    """zero: the model's length_tolerance, up to which a rod has zero length; floor: the
    length up to which it is no geometry here (the Boolean tolerance, at least zero)."""
    name = "{} {}".format(rod.kind if rod.kind in ROD_KINDS else "rod", rod.id)
    if rod.kind not in ROD_KINDS:
        errors.append("rod {}: unknown kind {!r} (one of {})".format(rod.id, rod.kind, ROD_KINDS))
    if rod.profile is not None:
        try:
            profiles.parse(rod.profile)
        except profiles.ProfileError as exc:
            errors.append("{}: {}".format(name, exc))
    if len(rod.ends) != 2:
        errors.append("{}: needs 2 end points, has {}".format(name, len(rod.ends)))
        return
    dangling = [e for e in rod.ends if e not in dictionary.points]
    if dangling:
        errors.append("{}: end point id {} does not exist".format(name, ", ".join(dangling)))
        return
    if any(e in bad_points for e in rod.ends):
        return
    ends = dictionary.rod_array(rod)
    length = float(np.linalg.norm(ends[1] - ends[0]))
    if length <= zero:
        errors.append("{}: zero length (both ends at {})".format(name, list(ends[0])))
    elif length <= floor:
        errors.append("{}: {:.3g} mm long, not more than the tolerance {:g} mm: the fuse would "
                      "join its ends".format(name, length, floor))
    if rod.section is not None:
        for key, value in rod.section.items():
            if key == "name":
                if not isinstance(value, str):
                    errors.append("{}: section name {!r} is not a string".format(name, value))
            elif key not in SECTION_NUMBERS:
                errors.append("{}: unknown section property {!r}".format(name, key))
            elif not (_is_number(value) and math.isfinite(value) and value > 0):
                errors.append("{}: section {} = {!r} is not positive".format(name, key, value))
