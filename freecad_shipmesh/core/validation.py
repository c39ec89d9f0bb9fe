"""Checks of an element dictionary that name the element at fault.

Errors make the dictionary unusable (a dangling point id, a plate of zero area, an opening that
crosses its plate's outline); warnings are facts the user should know (a warped 4-corner plate).
"""

import math

import numpy as np

from .dictionary import DictionaryError
from .dictionary import PLATE_KINDS
from .dictionary import ROD_KINDS
from .dictionary import WARP_TOLERANCE
from .dictionary import arc_geometry
from .dictionary import frame_of
from .dictionary import opening_area
from .dictionary import polygon_area
from .dictionary import warp_of

OPENING_SAMPLES_PER_SEGMENT = 16
RELATIVE_EPS = 1e-9


def check(dictionary):
    """Raise DictionaryError listing every error; return the list of warnings."""
    errors, warnings = validate(dictionary)
    if errors:
        raise DictionaryError(errors)
    return warnings


def validate(dictionary):
    """Return (errors, warnings), two lists of messages, each naming its element."""
    errors, warnings = [], []
    _check_points(dictionary.points, "point", errors)
    _check_points(dictionary.response_points, "response point", errors)
    bad_points = {pid for pid, xyz in dictionary.points.items() if not _finite(xyz)}
    for plate in dictionary.plates.values():
        _check_plate(dictionary, plate, bad_points, errors, warnings)
    for rod in dictionary.rods.values():
        _check_rod(dictionary, rod, bad_points, errors)
    hints = dictionary.hints
    for name in ("min_size", "max_size"):
        value = getattr(hints, name)
        if value is not None and not (math.isfinite(value) and value > 0):
            errors.append("mesh hint {}: {} is not a positive size".format(name, value))
    if hints.min_size and hints.max_size and hints.min_size > hints.max_size:
        errors.append(
            "mesh hints: min_size {} exceeds max_size {}".format(hints.min_size, hints.max_size)
        )
    if not (math.isfinite(dictionary.tolerance) and dictionary.tolerance >= 0):
        errors.append("tolerance {} is not a non-negative length".format(dictionary.tolerance))
    return errors, warnings


def _finite(xyz):
    return np.shape(xyz) == (3,) and bool(np.all(np.isfinite(xyz)))


def _check_points(points, label, errors):
    for pid, xyz in points.items():
        if np.shape(xyz) != (3,):
            errors.append("{} {}: needs 3 coordinates, has {}".format(label, pid, np.size(xyz)))
        elif not np.all(np.isfinite(xyz)):
            errors.append("{} {}: coordinate is NaN or infinite: {}".format(label, pid, list(xyz)))


def _check_plate(dictionary, plate, bad_points, errors, warnings):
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
    if size == 0.0 or np.min(np.linalg.norm(edges, axis=1)) <= RELATIVE_EPS * size:
        errors.append("{}: zero area (coincident corners)".format(name))
        return
    n = len(corners)
    collinear = []
    for i in range(n):
        prev, here, nxt = corners[i - 1], corners[i], corners[(i + 1) % n]
        cross = np.linalg.norm(np.cross(here - prev, nxt - here))
        if cross <= 1e-9 * np.linalg.norm(here - prev) * np.linalg.norm(nxt - here):
            collinear.append(plate.corners[i])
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
    area = polygon_area(corners, frame)
    if area <= RELATIVE_EPS * size * size:
        errors.append("{}: zero area".format(name))
        return
    for k, opening in enumerate(plate.openings):
        _check_opening(plate, k, opening, corners, frame, errors)


def _all_collinear(corners):
    centred = corners - corners.mean(axis=0)
    s = np.linalg.svd(centred, compute_uv=False)
    return s[1] <= 1e-12 * max(s[0], 1.0)


def _sample(segment, count):
    """Points along a line or arc segment (global coordinates)."""
    p = np.asarray(segment.points, dtype=float)
    t = np.linspace(0.0, 1.0, count, endpoint=False)
    if segment.kind == "line":
        return p[0] + t[:, None] * (p[1] - p[0])
    centre, radius, sweep = arc_geometry(p[0], p[1], p[2])
    u = (p[0] - centre) / radius
    normal = np.cross(p[1] - p[0], p[2] - p[1])
    normal /= np.linalg.norm(normal)
    w = np.cross(normal, u)
    ang = t * sweep
    return centre + radius * (np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * w)


def _inside(poly_uv, pts_uv):
    """Even-odd point-in-polygon, vectorised over points; returns bool per point."""
    x, y = pts_uv[:, 0][:, None], pts_uv[:, 1][:, None]
    x0, y0 = poly_uv[:, 0][None, :], poly_uv[:, 1][None, :]
    x1, y1 = np.roll(poly_uv[:, 0], -1)[None, :], np.roll(poly_uv[:, 1], -1)[None, :]
    crosses = ((y0 > y) != (y1 > y)) & (
        x < (x1 - x0) * (y - y0) / np.where(y1 == y0, 1e-300, y1 - y0) + x0
    )
    return np.count_nonzero(crosses, axis=1) % 2 == 1


def _distance_to_outline(poly_uv, pts_uv):
    a = poly_uv[None, :, :]
    b = np.roll(poly_uv, -1, axis=0)[None, :, :]
    p = pts_uv[:, None, :]
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=2) / np.maximum(np.sum(ab * ab, axis=2), 1e-300), 0, 1)
    closest = a + t[:, :, None] * ab
    return np.min(np.linalg.norm(p - closest, axis=2), axis=1)


def _check_opening(plate, k, opening, corners, frame, errors):
    name = "plate {} opening {}".format(plate.id, k + 1)
    try:
        segments = opening.segments(frame)
    except (ValueError, ZeroDivisionError) as exc:
        errors.append("{}: outline cannot be built: {}".format(name, exc))
        return
    if not segments:
        errors.append("{}: empty outline".format(name))
        return
    origin, ex, ey = frame
    pts = np.vstack([_sample(s, OPENING_SAMPLES_PER_SEGMENT) for s in segments])
    if not np.all(np.isfinite(pts)):
        errors.append("{}: outline has NaN or infinite coordinates".format(name))
        return
    uv = np.column_stack(((pts - origin) @ ex, (pts - origin) @ ey))
    poly = np.column_stack(((corners - origin) @ ex, (corners - origin) @ ey))
    inside = _inside(poly, uv)
    size = float(np.max(np.ptp(poly, axis=0)))
    touching = _distance_to_outline(poly, uv) <= 1e-9 * size
    if not inside.any():
        errors.append("{}: lies outside its plate's outline".format(name))
    elif not np.all(inside & ~touching):
        errors.append("{}: crosses or touches its plate's outline".format(name))
    if not opening_area(opening, frame) > 0:
        errors.append("{}: zero area".format(name))


def _check_rod(dictionary, rod, bad_points, errors):
    name = "{} {}".format(rod.kind if rod.kind in ROD_KINDS else "rod", rod.id)
    if rod.kind not in ROD_KINDS:
        errors.append("rod {}: unknown kind {!r} (one of {})".format(rod.id, rod.kind, ROD_KINDS))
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
    if np.linalg.norm(ends[1] - ends[0]) == 0.0:
        errors.append("{}: zero length (both ends at {})".format(name, list(ends[0])))
    if rod.section is not None:
        for key, value in rod.section.items():
            if not isinstance(value, (int, float)) or not value > 0:
                errors.append("{}: section {} = {!r} is not positive".format(name, key, value))
