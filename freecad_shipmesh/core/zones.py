"""Fine-mesh zones: the hot spots a class rule checks on a finer mesh (bracket toes, opening
corners, stiffener ends), where elements are t x t or 50 x 50 mm (DOMAIN.md).

A zone is a point, an element size and a radius. The refinement (app.refine) cuts every plate
that passes within the radius along the zone's box: the axis-aligned cube of half-side
``radius`` about the point, its faces snapped onto structure lines close by. Inside the box the
mesher (core.mesher) gives every curve the zone's size; outside, sizes grow by at most
ZONE_GRADING per element (docs/SIZING.md, section 9).

Here: the zone as text (``--fine-zone``) and as JSON (both dictionary formats), its size and
radius resolved against the plates (``resolved``), and what the mesh has in it (``zone_rows``,
the report's table).
"""

import dataclasses
import math

import numpy as np

from . import quality as quality_mod
from . import zone_boxes
from .dictionary import DictionaryError
from .zone_boxes import ZONE_STRETCH

DEFAULT_SIZE = 50.0  # mm: the class rules' fine mesh where the thickness does not set it
RADIUS_ELEMENTS = 10.0  # the zone reaches this many of its elements from its point (class rule)
THICKNESS = "t"  # a size of "t": the thickness of the plate the point lies on
JSON_KEYS = ("at", "size", "radius", "name")
CLI_FORM = "X,Y,Z[,SIZE[,RADIUS]]"
FINE_MIN_ANGLE = 60.0  # degrees: a fine-mesh element's corners lie in [60, 120] (DOMAIN.md)
FINE_MAX_ANGLE = 120.0


@dataclasses.dataclass
class FineZone:
    """One fine-mesh zone. ``size`` None means the local plate thickness (``"t"`` in files and
    on the command line); ``radius`` None means RADIUS_ELEMENTS times the size."""

    at: tuple  # (x, y, z) mm
    size: float = DEFAULT_SIZE  # mm, or None: the thickness of the plate at ``at``
    radius: float = None  # mm, or None: RADIUS_ELEMENTS x size
    name: str = ""  # how the report names it ("zone 1" where empty)

    def label(self, k):
        return self.name or "zone {}".format(k + 1)


def _g(value):
    """A number as messages write it (50, 12.5, -5, nan)."""
    return "{:g}".format(value)


def _point_text(at):
    return "({})".format(", ".join(_g(v) for v in at))


def _is_number(value):
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_))


def problems(zone):
    """What is wrong with a zone's values, as messages without the zone's name (empty where
    nothing is): ``at`` 3 finite numbers, ``size`` positive and finite or None, ``radius``
    positive, finite and at least a numeric size, ``name`` a string."""
    out = []
    at = zone.at
    if isinstance(at, (str, bytes)) or np.ndim(at) != 1 or len(at) != 3 or not all(
            _is_number(v) for v in at):
        out.append("at needs 3 numbers, got {!r}".format(at))
    elif not all(math.isfinite(v) for v in at):
        out.append("at {} is not finite".format(_point_text(at)))
    size, radius = zone.size, zone.radius
    for key, value in (("size", size), ("radius", radius)):
        if value is None:
            continue
        if not _is_number(value):
            out.append("{} {!r} is not a number{}".format(
                key, value, ' or "{}"'.format(THICKNESS) if key == "size" else ""))
        elif not math.isfinite(value):
            out.append("{} {} is not finite".format(key, _g(value)))
        elif value <= 0:
            out.append("{} {} is not positive".format(key, _g(value)))
    if not out and size is not None and radius is not None and radius < size:
        out.append("radius {} is below the size {} (the zone holds no element)".format(
            _g(radius), _g(size)))
    if not isinstance(zone.name, str):
        out.append("name {!r} is not a string".format(zone.name))
    return out


def _where(zone, k):
    """How messages name zone ``k`` (0-based): "fine zone 2", with its name where it has one."""
    name = zone.name if isinstance(zone.name, str) else ""
    return "fine zone {}{}".format(k + 1, " ({})".format(name) if name else "")


def parse_cli(text):
    """The zone of ``--fine-zone X,Y,Z[,SIZE[,RADIUS]]``: SIZE a number (mm) or ``t`` (the
    thickness of the plate at the point), default 50; RADIUS default 10 x SIZE. ValueError
    says what is wrong with the text."""
    parts = [p.strip() for p in str(text).split(",")]
    if not 3 <= len(parts) <= 5:
        raise ValueError("{!r} is not {}: {} value{} (3 to 5 expected)".format(
            text, CLI_FORM, len(parts), "" if len(parts) == 1 else "s"))
    numbers = []
    for label, part in zip(("X", "Y", "Z", "SIZE", "RADIUS"), parts):
        if label == "SIZE" and part.lower() == THICKNESS:
            numbers.append(None)
            continue
        try:
            numbers.append(float(part))
        except ValueError:
            raise ValueError("{!r}: {} {!r} is not a number{}".format(
                text, label, part, ' or "t"' if label == "SIZE" else "")) from None
    zone = FineZone(at=tuple(numbers[:3]), size=numbers[3] if len(numbers) > 3 else DEFAULT_SIZE,
                    radius=numbers[4] if len(numbers) > 4 else None)
    wrong = problems(zone)
    if wrong:
        raise ValueError("{!r}: {}".format(text, "; ".join(wrong)))
    return zone


def to_json(zone):
    """A zone as both dictionary formats write it: at, size (a number or "t"), and radius and
    name only where given."""
    out = {"at": [float(v) for v in zone.at],
           "size": THICKNESS if zone.size is None else float(zone.size)}
    if zone.radius is not None:
        out["radius"] = float(zone.radius)
    if zone.name:
        out["name"] = zone.name
    return out


def _json_number(value, key, where):
    if not _is_number(value):
        raise DictionaryError("{}: {} {!r} is not a number{}".format(
            where, key, value, ' or "{}"'.format(THICKNESS) if key == "size" else ""))
    try:
        return float(value)
    except OverflowError:
        raise DictionaryError("{}: {} of {} digits is beyond a float's range".format(
            where, key, len(str(abs(value))))) from None


def from_json(entry, where):
    """The zone of a JSON object of either format; DictionaryError names it by ``where``
    ("fine zone 2")."""
    if not isinstance(entry, dict):
        raise DictionaryError("{}: expected an object with at, size, radius, name; got "
                              "{!r}".format(where, entry))
    extra = sorted(set(entry) - set(JSON_KEYS))
    if extra:
        raise DictionaryError("{}: unknown key {}".format(where, ", ".join(map(repr, extra))))
    if "at" not in entry:
        raise DictionaryError("{}: missing at (the zone's point [x, y, z])".format(where))
    at = entry["at"]
    if not isinstance(at, list) or len(at) != 3:
        raise DictionaryError("{}: at needs 3 numbers, got {!r}".format(where, at))
    at = tuple(_json_number(v, "at", where) for v in at)
    size = entry.get("size", DEFAULT_SIZE)
    if isinstance(size, str):
        if size != THICKNESS:
            raise DictionaryError('{}: size {!r} is not a number or "{}"'.format(
                where, size, THICKNESS))
        size = None
    else:
        size = _json_number(size, "size", where)
    radius = entry.get("radius")
    radius = None if radius is None else _json_number(radius, "radius", where)
    zone = FineZone(at=at, size=size, radius=radius, name=entry.get("name", ""))
    wrong = problems(zone)
    if wrong:
        raise DictionaryError(["{}: {}".format(where, w) for w in wrong])
    return zone


def zones_from_json(entries, key):
    """The zones of a file's list under ``key`` ("fine_zones" or "FineZones")."""
    if not isinstance(entries, list):
        raise DictionaryError("{}: expected a list of zones, got {}".format(
            key, repr(entries)[:80]))
    return [from_json(entry, "fine zone {}".format(k + 1)) for k, entry in enumerate(entries)]


# --- the plates about a zone ---------------------------------------------------------------------


def _unit_rows(vectors):
    norm = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return np.divide(vectors, norm, out=np.zeros_like(vectors), where=norm > 0)


def _polygon_distances(corners, point):
    """Distance from ``point`` (3,) to each polygon of ``corners`` (P, n, 3), in 3D: to its
    plane where the point's projection lies inside it (even-odd rule in the plane of Newell's
    normal, so a warped plate counts as its mean plane), else to its nearest side."""
    a = corners
    b = np.roll(corners, -1, axis=1)
    ab = b - a
    squares = np.einsum("pnc,pnc->pn", ab, ab)
    t = np.einsum("pnc,pnc->pn", point - a, ab)
    t = np.clip(np.divide(t, squares, out=np.zeros_like(t), where=squares > 0), 0.0, 1.0)
    sides = np.linalg.norm(point - (a + t[:, :, None] * ab), axis=2).min(axis=1)
    normal = _unit_rows(np.cross(a, b).sum(axis=1))
    centre = corners.mean(axis=1)
    height = np.einsum("pc,pc->p", point - centre, normal)
    u = _unit_rows(ab[:, 0] - np.einsum("pc,pc->p", ab[:, 0], normal)[:, None] * normal)
    v = np.cross(normal, u)
    cu = np.einsum("pnc,pc->pn", corners - centre[:, None], u)
    cv = np.einsum("pnc,pc->pn", corners - centre[:, None], v)
    pu = np.einsum("pc,pc->p", point - centre, u)[:, None]
    pv = np.einsum("pc,pc->p", point - centre, v)[:, None]
    cu1, cv1 = np.roll(cu, -1, axis=1), np.roll(cv, -1, axis=1)
    span = cv1 - cv
    with np.errstate(divide="ignore", invalid="ignore"):
        crosses = ((cv > pv) != (cv1 > pv)) & (
            pu < cu + (cu1 - cu) * (pv - cv) / np.where(span == 0, 1.0, span))
    inside = (np.count_nonzero(crosses, axis=1) % 2 == 1) & np.any(normal != 0, axis=1)
    return np.where(inside, np.minimum(np.abs(height), sides), sides)


def plate_distances(dictionary, point):
    """(plate ids, distances mm) from ``point`` to every plate whose corners are all points of
    the dictionary, vectorised over the plates of each corner count (openings ignored)."""
    groups = {}
    for plate in dictionary.plates.values():
        if len(plate.corners) >= 3 and all(c in dictionary.points for c in plate.corners):
            groups.setdefault(len(plate.corners), []).append(plate)
    ids, distances = [], []
    point = np.asarray(point, dtype=float)
    for plates in groups.values():
        corners = np.array([[dictionary.points[c] for c in p.corners] for p in plates],
                           dtype=float)
        ids += [p.id for p in plates]
        distances.append(_polygon_distances(corners, point))
    return ids, (np.concatenate(distances) if distances else np.zeros(0))


def _thickness(dictionary, pid):
    value = dictionary.plates[pid].thickness
    return float(value) if _is_number(value) and math.isfinite(value) and value > 0 else None


def reach(zone):
    """How far a zone reaches from its point before its size is resolved: its radius, else
    RADIUS_ELEMENTS x its size ("t": x DEFAULT_SIZE)."""
    if zone.radius is not None:
        return zone.radius
    return RADIUS_ELEMENTS * (DEFAULT_SIZE if zone.size is None else zone.size)


def resolved(zones, dictionary):
    """New zones with a number for every size and radius, and a name: size "t" becomes the
    thickness of the plate nearest the point (the thinnest of the plates within the
    dictionary's tolerance of the nearest distance, as at a junction: the finer mesh serves
    them all), radius None RADIUS_ELEMENTS x size. DictionaryError names every zone with bad
    values, with no plate within its radius (for "t" without a radius: RADIUS_ELEMENTS x
    DEFAULT_SIZE), or whose "t" finds no thickness on the plates at its point."""
    out, errors = [], []
    tolerance = dictionary.tolerance if _is_number(dictionary.tolerance) and math.isfinite(
        dictionary.tolerance) and dictionary.tolerance > 0 else 0.0
    for k, zone in enumerate(zones):
        where = _where(zone, k)
        wrong = problems(zone)
        if wrong:
            errors += ["{}: {}".format(where, w) for w in wrong]
            continue
        size, radius, within = zone.size, zone.radius, reach(zone)
        ids, distances = plate_distances(dictionary, zone.at)
        nearest = float(distances.min()) if len(distances) else math.inf
        if nearest > within:
            errors.append("{}: no plate within {} mm of {}{}".format(
                where, _g(within), _point_text(zone.at),
                " (the nearest, plate {}, is {:.1f} mm away)".format(
                    ids[int(np.argmin(distances))], nearest) if len(ids) else ""))
            continue
        if size is None:
            at_point = [ids[i] for i in np.flatnonzero(distances <= nearest + tolerance)]
            given = [t for t in (_thickness(dictionary, pid) for pid in at_point) if t]
            if not given:
                errors.append('{}: size "t", but plate {} at {} has no thickness; give the '
                              "size in mm".format(where, ", ".join(at_point),
                                                  _point_text(zone.at)))
                continue
            size = min(given)
            if radius is not None and radius < size:
                errors.append("{}: radius {} is below the size t = {} (the zone holds no "
                              "element)".format(where, _g(radius), _g(size)))
                continue
        out.append(FineZone(at=tuple(float(v) for v in zone.at), size=float(size),
                            radius=float(radius if radius is not None
                                         else RADIUS_ELEMENTS * size),
                            name=zone.label(k)))
    if errors:
        raise DictionaryError(errors)
    return out


# --- the mesh in a zone --------------------------------------------------------------------------


def _float(value):
    return float(value) if math.isfinite(value) else None


def zone_rows(mesh, zones, element_quality=None, boxes=None):
    """One dict per zone (resolved: numeric size and radius) of what the ShellMesh has within
    its radius (element centroids): elements, quads, triangles, edge_min and edge_max (mm),
    share_60_120 (% of those elements with every corner angle in [60, 120] degrees, triangles
    failing), area (mm2), needs (that area / size^2, rounded: the elements a fine mesh puts
    there), with name, at, size and radius. ``element_quality`` (core.quality; measured here
    where the caller has none) gives the centroids and areas. ``boxes``
    (core.zone_boxes.ZoneBox, one per zone, as the refinement laid them out) add
    ``transition``: the elements between the box and the transition box, those the size field
    asks there (needs), and what the zone costs over the coarse mesh (``added``: the needs of
    the box and the transition less the same area at the coarse size)."""
    n_quads = len(mesh.quads)
    if element_quality is None:
        element_quality = quality_mod.element_quality(mesh)
    centroids = np.asarray(element_quality.centroid, dtype=float)
    rows = []
    for k, zone in enumerate(zones):
        if zone.size is None or zone.radius is None:
            raise ValueError("{}: not resolved (zones.resolved gives the size and radius)"
                             .format(_where(zone, k)))
        inside = np.linalg.norm(centroids - np.asarray(zone.at, dtype=float), axis=1) <= (
            zone.radius)
        quads = mesh.quads[np.flatnonzero(inside[:n_quads])]
        triangles = mesh.triangles[np.flatnonzero(inside[n_quads:])]
        q_angle, q_len, _, q_area = quality_mod.quad_metrics(mesh.nodes, quads)
        _, t_len, _, t_area = quality_mod.triangle_metrics(mesh.nodes, triangles)
        fine = _square(q_angle)
        elements = len(quads) + len(triangles)
        lengths = np.concatenate([q_len.ravel(), t_len.ravel()])
        area = float(q_area.sum() + t_area.sum())
        rows.append({
            "name": zone.label(k),
            "at": [float(v) for v in zone.at],
            "size": float(zone.size),
            "radius": float(zone.radius),
            "elements": int(elements),
            "quads": int(len(quads)),
            "triangles": int(len(triangles)),
            "edge_min": _float(lengths.min()) if len(lengths) else None,
            "edge_max": _float(lengths.max()) if len(lengths) else None,
            "share_60_120": 100.0 * int(np.count_nonzero(fine)) / elements if elements
            else None,
            "area": area,
            "needs": int(round(area / float(zone.size) ** 2)),
        })
        if boxes is not None:
            rows[-1]["transition"] = _transition(
                centroids, np.asarray(element_quality.area, dtype=float), boxes[k])
    return rows


def _square(angle):
    """(Q,) bools: every corner angle of a quad within [FINE_MIN_ANGLE, FINE_MAX_ANGLE]."""
    eps = quality_mod.LIMIT_EPS
    return np.all((angle >= FINE_MIN_ANGLE - eps) & (angle <= FINE_MAX_ANGLE + eps), axis=1)


def zone_rule(shell, rows, centroids):
    """(inside, meets): (E,) bools over the shell elements (quads first). ``inside``: the
    centroid lies within a zone's radius of its point (``rows``: dicts or zone_rows rows with
    at, size, radius); ``meets``: inside, and the element keeps the zone's rule, a quad with
    every angle within 60 to 120 degrees and no edge longer than ZONE_STRETCH x the size (the
    smallest size of the zones it lies in)."""
    n_quads = len(shell.quads)
    limit = np.full(shell.n_shells, np.inf)
    for row in rows:
        near = np.linalg.norm(centroids - np.asarray(row["at"]), axis=1) <= row["radius"]
        limit[near] = np.minimum(limit[near], ZONE_STRETCH * row["size"])
    inside = np.isfinite(limit)
    quads = np.flatnonzero(inside[:n_quads])
    angle, lengths, _, _ = quality_mod.quad_metrics(shell.nodes, shell.quads[quads])
    short = lengths.max(axis=1, initial=0.0) <= limit[quads] * (1.0 + quality_mod.LIMIT_EPS)
    meets = np.zeros(shell.n_shells, dtype=bool)
    meets[quads[_square(angle) & short]] = True
    return inside, meets


def _transition(centroids, area, box):
    """The figures of a zone's transition (zone_rows' ``transition``); ``area`` (E,) mm2 of
    every element."""
    inner = _in_box(centroids, box.inner)
    band = _in_box(centroids, box.outer) & ~inner
    field = zone_boxes.field_size([box], centroids[band])
    region = inner | band
    needs_box = float(np.sum(area[inner])) / box.size ** 2
    needs_band = float(np.sum(area[band] / field ** 2))
    return {"elements": int(np.count_nonzero(band)),
            "box_elements": int(np.count_nonzero(inner)),
            "needs": int(round(needs_band)),
            "box_needs": int(round(needs_box)),
            "added": int(round(needs_box + needs_band
                               - float(np.sum(area[region])) / box.coarse ** 2)),
            "grading": zone_boxes.ZONE_GRADING,
            "thickness": box.thickness}


def _in_box(points, box):
    lo, hi = (np.asarray(b, dtype=float) for b in box)
    return np.all((points >= lo) & (points <= hi), axis=1)
