"""Element-dictionary files: the reference JSON format (../shared/reference/README.md) and the
project's native format, which keeps everything (kinds, thickness of every plate, sections, units,
tolerance, a version).

Readers check structure (unknown keys, wrong types, duplicate ids) and name the entry at fault;
the geometric checks are validation.py's.

Rod identity: the dictionary's rods have one id space (its rod ids name them in every output),
the reference format two, Edges and Stiffeners. A reference stiffener keeps its id; a reference
edge's rod id is EDGE_ID_PREFIX + its id ("E27" for Edges 27), so an edge and a stiffener of one
id are two rods. write_reference puts each rod back in its section under its own id
(reference_rod_id). See docs/CONTRACTS.md.

Fine-mesh zones (core.zones) are an optional list in both formats, "fine_zones" in the native
one and "FineZones" in the reference one, of {"at": [x, y, z], "size": 50 or "t", "radius",
"name"}; written only where the dictionary has zones, so files without them stay as they were.
"""

import codecs
import json

import numpy as np

from . import zones
from .dictionary import DEFAULT_TOLERANCE
from .dictionary import DictionaryError
from .dictionary import ElementDictionary
from .dictionary import MeshHints
from .dictionary import OutlineOpening
from .dictionary import ParametricOpening
from .dictionary import Plate
from .dictionary import Rod
from .dictionary import Segment

NATIVE_FORMAT = "freecad-shipmesh"
NATIVE_VERSION = 1
REFERENCE_KEYS = {
    "Points",
    "Edges",
    "Stiffeners",
    "Surfaces",
    "WebSurfaces",
    "SurfacesWithHoles",
    "PointsForResponse",
    "MeshMinSize",
    "MeshMaxSize",
    "DistancesForMeshSize",
    "StiffenerProfiles",
    "FineZones",
}
HOLE_KEYS = {"x", "y", "phi", "a", "b", "r"}
SURFACE_WITH_HOLES_KEYS = {"id", "thickness", "noneWebFlange", "nodesId", "holes"}
KIND_FROM_REFERENCE = {None: "plate", "Web": "web", "Flange": "flange"}
KIND_TO_REFERENCE = {v: k for k, v in KIND_FROM_REFERENCE.items()}
EDGE_ID_PREFIX = "E"  # a reference edge's rod id: "E" + its id in Edges
ROD_SECTIONS = (("Edges", "edge"), ("Stiffeners", "stiffener"))  # reference section, rod kind
MAX_NESTING = 16  # lists and objects in one another: the native format's outline points nest 9


def edge_rod_id(edge_id):
    """The rod id of the reference format's edge `edge_id` (its Edges key)."""
    return EDGE_ID_PREFIX + str(edge_id)


def reference_rod_id(rod):
    """(section, id) of a rod in the reference format: a stiffener in Stiffeners under its rod
    id; an edge in Edges under its rod id less EDGE_ID_PREFIX ("E27" -> 27), or under its rod
    id where that has no prefix (an edge made in FreeCAD or the native format)."""
    if rod.kind == "stiffener":
        return "Stiffeners", rod.id
    rid = str(rod.id)
    if rid.startswith(EDGE_ID_PREFIX) and len(rid) > len(EDGE_ID_PREFIX):
        return "Edges", rid[len(EDGE_ID_PREFIX):]
    return "Edges", rid


class _JSONObject(dict):
    """A parsed JSON object that remembers the keys it had more than once."""

    duplicates = ()


def _pairs_keep_duplicates(pairs):
    obj = _JSONObject()
    duplicates = []
    for key, value in pairs:
        if key in obj and key not in duplicates:
            duplicates.append(key)
        obj[key] = value
    if duplicates:
        obj.duplicates = tuple(duplicates)
    return obj


# Element named by an id key of these id -> value mappings (reference and native formats).
ID_MAPPING_LABELS = {
    "Points": "point",
    "Edges": "edge",
    "Stiffeners": "stiffener",
    "Surfaces": "plate",
    "WebSurfaces": "web",
    "SurfacesWithHoles": "plate",
    "PointsForResponse": "response point",
    "points": "point",
    "response_points": "response point",
}


def _duplicate_problems(data, source):
    """Every key given twice in one JSON object, each named by the element it belongs to
    ("point 3: duplicate id in Points", "plate 5 opening 1: duplicate key 'x'")."""
    problems = []

    def walk(value, where, id_label=None, section=None):
        if isinstance(value, dict):
            for key in getattr(value, "duplicates", ()):
                if id_label:
                    problems.append("{} {}: duplicate id in {}".format(id_label, key, section))
                else:
                    problems.append("{}: duplicate key {!r}".format(where or "top level", key))
            for key, child in value.items():
                if where is None:
                    walk(child, key, ID_MAPPING_LABELS.get(key), key)
                elif id_label:
                    walk(child, "{} {}".format(id_label, key))
                elif key in ("holes", "openings", "segments"):
                    walk(child, where, section=key)
                else:
                    walk(child, "{} {}".format(where, key))
        elif isinstance(value, list):
            for k, child in enumerate(value):
                if section in ("holes", "openings"):
                    walk(child, "{} opening {}".format(where, k + 1))
                elif where in ("plates", "rods") and isinstance(child, dict) and "id" in child:
                    walk(child, "{} {}".format(where[:-1], child["id"]))
                elif where in ("fine_zones", "FineZones"):
                    walk(child, "fine zone {}".format(k + 1))
                else:
                    walk(child, "{}[{}]".format(where, k))

    walk(data, None)
    if problems and source:
        problems = ["{}: {}".format(source, p) for p in problems]
    return problems


def _parse_json(text, source):
    try:
        data = json.loads(text, object_pairs_hook=_pairs_keep_duplicates)
    except json.JSONDecodeError as exc:
        raise DictionaryError("{}: not valid JSON: {}".format(source, exc)) from None
    except RecursionError:
        raise DictionaryError("{}: not an element dictionary: nested deeper than the JSON "
                              "reader allows (a dictionary nests {} deep at most)".format(
                                  source, MAX_NESTING)) from None
    except ValueError as exc:  # an integer beyond Python's 4,300 digits
        raise DictionaryError("{}: not valid JSON: {}".format(
            source, str(exc).split(";")[0])) from None
    depth = _nesting(data)
    if depth > MAX_NESTING:
        raise DictionaryError("{}: not an element dictionary: nested {} deep (a dictionary "
                              "nests {} deep at most)".format(source, depth, MAX_NESTING))
    problems = _duplicate_problems(data, source)
    if problems:
        raise DictionaryError(problems)
    return data


def _nesting(data):
    """How deep lists and objects nest in parsed JSON (a scalar: 0), walked level by level
    (no recursion) and no further than MAX_NESTING + 1."""
    depth, level = 0, [data]
    while depth <= MAX_NESTING:
        level = [value for value in level if isinstance(value, (dict, list))]
        if not level:
            return depth
        depth += 1
        level = [child for value in level
                 for child in (value.values() if isinstance(value, dict) else value)]
    return depth


def _number(value, where):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DictionaryError("{}: expected a number, got {}".format(where, _short(value)))
    try:
        return float(value)
    except OverflowError:
        raise DictionaryError("{}: the integer of {} digits is beyond a float's range "
                              "(1.8e308)".format(where, len(str(abs(value))))) from None


def _short(value, limit=80):
    """repr of a value cut to `limit` characters (a 400-digit number, a long list)."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 5] + " ...)"


def _xyz(value, where):
    if not isinstance(value, list) or len(value) != 3:
        raise DictionaryError("{}: expected [x, y, z], got {}".format(where, _short(value)))
    return np.array([_number(v, where) for v in value], dtype=float)


def _mapping(data, key, where):
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise DictionaryError("{}: {} must be an object of id -> value".format(where, key))
    return value


def _id_list(value, where):
    if not isinstance(value, list):
        raise DictionaryError("{}: expected a list of point ids, got {}".format(
            where, _short(value)))
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, str)):
            raise DictionaryError("{}: point id {} is not an integer or string".format(
                where, _short(v)))
        out.append(str(v))
    return out


def _unknown(keys, allowed, where):
    extra = sorted(set(keys) - set(allowed))
    if extra:
        raise DictionaryError("{}: unknown key {}".format(where, ", ".join(map(repr, extra))))


def read_reference(data, name=""):
    """Element dictionary from the reference format (a parsed JSON object)."""
    if not isinstance(data, dict):
        raise DictionaryError("{}: the top level must be an object".format(name or "input"))
    _unknown(data.keys(), REFERENCE_KEYS, name or "input")
    d = ElementDictionary(name=name)
    for pid, xyz in _mapping(data, "Points", "Points").items():
        d.points[pid] = _xyz(xyz, "point {}".format(pid))
    webs = set(_mapping(data, "WebSurfaces", "WebSurfaces"))
    for sid, corners in _mapping(data, "Surfaces", "Surfaces").items():
        kind = "web" if sid in webs else "plate"
        d.plates[sid] = Plate(sid, _id_list(corners, "plate {}".format(sid)), kind=kind,
                              strip_of="" if sid in webs else None)
    for sid, corners in _mapping(data, "WebSurfaces", "WebSurfaces").items():
        ids = _id_list(corners, "web {}".format(sid))
        if sid not in d.plates:
            d.plates[sid] = Plate(sid, ids, kind="web", strip_of="")
        elif d.plates[sid].corners != ids:
            raise DictionaryError("web {}: duplicate id with other corners than plate {}".format(
                sid, sid))
    for sid, entry in _mapping(data, "SurfacesWithHoles", "SurfacesWithHoles").items():
        where = "plate {}".format(sid)
        if not isinstance(entry, dict):
            raise DictionaryError("{}: expected an object, got {}".format(where, _short(entry)))
        _unknown(entry.keys(), SURFACE_WITH_HOLES_KEYS, where)
        corners = _id_list(entry.get("nodesId", []), where)
        kind_name = entry.get("noneWebFlange")
        if not isinstance(kind_name, (str, type(None))) or kind_name not in KIND_FROM_REFERENCE:
            raise DictionaryError("{}: noneWebFlange {} is not null, Web or Flange".format(
                where, _short(kind_name)))
        thickness = entry.get("thickness")
        thickness = None if thickness is None else _number(thickness, where + " thickness")
        holes = entry.get("holes", [])
        if not isinstance(holes, list):
            raise DictionaryError("{}: holes must be a list".format(where))
        openings = []
        for k, hole in enumerate(holes):
            hw = "{} opening {}".format(where, k + 1)
            if not isinstance(hole, dict):
                raise DictionaryError("{}: expected an object, got {}".format(hw, _short(hole)))
            _unknown(hole.keys(), HOLE_KEYS, hw)
            missing = HOLE_KEYS - set(hole) - {"phi", "a", "b", "r"}
            if missing:
                raise DictionaryError("{}: missing {}".format(hw, ", ".join(sorted(missing))))
            openings.append(ParametricOpening(**{k2: _number(v, hw + " " + k2)
                                                 for k2, v in hole.items()}))
        if sid in d.plates and d.plates[sid].corners != corners:
            raise DictionaryError(
                "{}: duplicate id (listed in Surfaces with other corners)".format(where))
        kind = KIND_FROM_REFERENCE[kind_name]
        if sid in webs:
            kind = "web"
        d.plates[sid] = Plate(sid, corners, kind=kind, thickness=thickness, openings=openings,
                              strip_of="" if sid in webs else None)
    for key, kind in ROD_SECTIONS:
        for ref_id, ends in _mapping(data, key, key).items():
            rid = edge_rod_id(ref_id) if kind == "edge" else ref_id
            where = "{} {}".format(kind, rid)
            if rid in d.rods:
                raise DictionaryError("{}: its rod id is edge {}'s too (Edges {}); rename the "
                                      "stiffener".format(where, rid, rid[len(EDGE_ID_PREFIX):]))
            d.rods[rid] = Rod(rid, tuple(_id_list(ends, where)), kind=kind)
    for sid, profile in _mapping(data, "StiffenerProfiles", "StiffenerProfiles").items():
        where = "StiffenerProfiles {}".format(sid)
        rod = d.rods.get(sid)
        if rod is None or rod.kind != "stiffener":
            raise DictionaryError("{}: no stiffener {} in Stiffeners".format(where, sid))
        rod.profile = _check_type(profile, str, where)
    for pid, xyz in _mapping(data, "PointsForResponse", "PointsForResponse").items():
        d.response_points[pid] = _xyz(xyz, "response point {}".format(pid))
    hints = MeshHints()
    if data.get("MeshMinSize") is not None:
        hints.min_size = _number(data["MeshMinSize"], "MeshMinSize")
    if data.get("MeshMaxSize") is not None:
        hints.max_size = _number(data["MeshMaxSize"], "MeshMaxSize")
    distances = data.get("DistancesForMeshSize", [])
    if not isinstance(distances, list):
        raise DictionaryError("DistancesForMeshSize: expected a list of lengths")
    hints.strip_widths = [_number(v, "DistancesForMeshSize") for v in distances]
    d.hints = hints
    if data.get("FineZones") is not None:
        d.fine_zones = zones.zones_from_json(data["FineZones"], "FineZones")
    return d


def write_reference(d):
    """The reference format as a JSON-ready object. Openings must be parametric; plate
    thickness survives only on plates with openings (the format has no other place for it);
    each rod goes to its section under reference_rod_id."""
    out = {k: {} for k in ("Points", "Edges", "Stiffeners", "Surfaces", "WebSurfaces",
                           "SurfacesWithHoles", "PointsForResponse")}
    for pid, xyz in d.points.items():
        out["Points"][pid] = [float(v) for v in xyz]
    for plate in d.plates.values():
        corners = [_int_or_str(c) for c in plate.corners]
        if plate.openings:
            holes = []
            for o in plate.openings:
                if not isinstance(o, ParametricOpening):
                    raise DictionaryError(
                        "plate {}: an outline opening has no place in the reference format; "
                        "use the native format".format(plate.id))
                holes.append({"x": o.x, "y": o.y, "phi": o.phi, "a": o.a, "b": o.b, "r": o.r})
            out["SurfacesWithHoles"][plate.id] = {
                "id": _int_or_str(plate.id),
                "thickness": plate.thickness,
                "noneWebFlange": KIND_TO_REFERENCE[plate.kind],
                "nodesId": corners,
                "holes": holes,
            }
            if plate.kind == "web":
                out["WebSurfaces"][plate.id] = corners
        else:
            out["Surfaces"][plate.id] = corners
            if plate.kind == "web":
                out["WebSurfaces"][plate.id] = corners
    taken = {}
    for rod in d.rods.values():
        key, ref_id = reference_rod_id(rod)
        if (key, ref_id) in taken:
            raise DictionaryError(
                "{} {}: {} {} in the reference format, as {} {} is; use the native format".format(
                    rod.kind, rod.id, key, ref_id, rod.kind, taken[key, ref_id]))
        taken[key, ref_id] = rod.id
        out[key][ref_id] = [_int_or_str(e) for e in rod.ends]
        if rod.profile is not None and key == "Stiffeners":
            out.setdefault("StiffenerProfiles", {})[ref_id] = rod.profile
    for pid, xyz in d.response_points.items():
        out["PointsForResponse"][pid] = [float(v) for v in xyz]
    out["MeshMinSize"] = d.hints.min_size
    out["MeshMaxSize"] = d.hints.max_size
    out["DistancesForMeshSize"] = list(d.hints.strip_widths)
    if d.fine_zones:
        out["FineZones"] = [zones.to_json(z) for z in d.fine_zones]
    return out


def _int_or_str(value):
    """An id as the reference files write it: an integer where the id is one written in its
    canonical form ("7"), else the string itself ("007", "7a" and " 7" would not come back)."""
    text = str(value)
    if text.isdigit() and str(int(text)) == text:
        return int(text)
    return text


def _segment_to_json(seg):
    return {"kind": seg.kind, "points": [list(map(float, p)) for p in seg.points]}


def _segment_from_json(entry, where):
    if not isinstance(entry, dict):
        raise DictionaryError("{}: expected a segment object".format(where))
    _unknown(entry.keys(), {"kind", "points"}, where)
    kind = entry.get("kind")
    if kind not in ("line", "arc"):
        raise DictionaryError("{}: segment kind {} is not line or arc".format(where,
                                                                            _short(kind)))
    pts = entry.get("points")
    if not isinstance(pts, list) or len(pts) != (2 if kind == "line" else 3):
        raise DictionaryError("{}: a {} needs {} points".format(where, kind,
                                                                2 if kind == "line" else 3))
    return Segment(kind, tuple(tuple(_xyz(p, where)) for p in pts))


def write_native(d):
    """The native format as a JSON-ready object."""
    plates = []
    for p in d.plates.values():
        openings = []
        for o in p.openings:
            if isinstance(o, ParametricOpening):
                openings.append({"type": "parametric", "x": o.x, "y": o.y, "phi": o.phi,
                                 "a": o.a, "b": o.b, "r": o.r})
            else:
                openings.append({"type": "outline",
                                 "segments": [_segment_to_json(s) for s in o.outline]})
        entry = {"id": p.id, "kind": p.kind, "thickness": p.thickness, "corners": p.corners,
                 "openings": openings}
        if p.strip_of is not None:
            entry["strip_of"] = p.strip_of
        if p.kind_reason is not None:
            entry["kind_reason"] = p.kind_reason
        if p.surface is not None:
            entry["surface"] = p.surface
        plates.append(entry)
    rods = []
    for r in d.rods.values():
        entry = {"id": r.id, "kind": r.kind, "ends": list(r.ends)}
        if r.section is not None:
            entry["section"] = dict(r.section)
        if r.profile is not None:
            entry["profile"] = r.profile
        rods.append(entry)
    out = {
        "format": NATIVE_FORMAT,
        "version": NATIVE_VERSION,
        "name": d.name,
        "units": d.units,
        "tolerance": d.tolerance,
        "points": {pid: [float(v) for v in xyz] for pid, xyz in d.points.items()},
        "plates": plates,
        "rods": rods,
        "response_points": {pid: [float(v) for v in xyz]
                            for pid, xyz in d.response_points.items()},
        "mesh_hints": {"min_size": d.hints.min_size, "max_size": d.hints.max_size,
                       "web_heights": list(d.hints.web_heights),
                       "strip_widths": list(d.hints.strip_widths)},
    }
    if d.fine_zones:  # only where given: files without zones stay as they were
        out["fine_zones"] = [zones.to_json(z) for z in d.fine_zones]
    return out


NATIVE_KEYS = {"format", "version", "name", "units", "tolerance", "points", "plates", "rods",
               "response_points", "mesh_hints", "fine_zones"}


def _check_type(value, kinds, where):
    if isinstance(value, bool) or not isinstance(value, kinds):
        raise DictionaryError("{}: wrong type {} ({})".format(where, type(value).__name__,
                                                              _short(value)))
    return value


def read_native(data):
    if not isinstance(data, dict) or data.get("format") != NATIVE_FORMAT:
        raise DictionaryError("input: not a {} file".format(NATIVE_FORMAT))
    _unknown(data.keys(), NATIVE_KEYS, "input")
    version = data.get("version")
    if version != NATIVE_VERSION:
        raise DictionaryError("input: format version {} is not {}".format(_short(version),
                                                                            NATIVE_VERSION))
    units = data.get("units", "mm")
    if units != "mm":
        raise DictionaryError("input: units {} are not supported (mm only)".format(_short(units)))
    d = ElementDictionary(name=_check_type(data.get("name", ""), str, "name"))
    tol = data.get("tolerance", DEFAULT_TOLERANCE)
    d.tolerance = _number(tol, "tolerance")
    for pid, xyz in _check_type(data.get("points", {}), dict, "points").items():
        d.points[pid] = _xyz(xyz, "point {}".format(pid))
    for k, entry in enumerate(_check_type(data.get("plates", []), list, "plates")):
        where = "plates[{}]".format(k)
        _check_type(entry, dict, where)
        _unknown(entry.keys(), {"id", "kind", "thickness", "corners", "openings", "strip_of",
                                "kind_reason", "surface"},
                 where)
        pid = str(_check_type(entry.get("id"), (str, int), where + " id"))
        where = "plate {}".format(pid)
        if pid in d.plates:
            raise DictionaryError("{}: duplicate id".format(where))
        thickness = entry.get("thickness")
        thickness = None if thickness is None else _number(thickness, where + " thickness")
        openings = []
        for j, o in enumerate(_check_type(entry.get("openings", []), list, where + " openings")):
            ow = "{} opening {}".format(where, j + 1)
            _check_type(o, dict, ow)
            if o.get("type") == "parametric":
                _unknown(o.keys(), HOLE_KEYS | {"type"}, ow)
                missing = {"x", "y"} - set(o)
                if missing:
                    raise DictionaryError("{}: missing {}".format(ow, ", ".join(sorted(missing))))
                openings.append(ParametricOpening(**{key: _number(v, ow + " " + key)
                                                     for key, v in o.items() if key != "type"}))
            elif o.get("type") == "outline":
                _unknown(o.keys(), {"type", "segments"}, ow)
                segs = [_segment_from_json(s, ow)
                        for s in _check_type(o.get("segments"), list, ow + " segments")]
                openings.append(OutlineOpening(segs))
            else:
                raise DictionaryError("{}: type {} is not parametric or outline".format(
                    ow, _short(o.get("type"))))
        strip_of = entry.get("strip_of")
        d.plates[pid] = Plate(
            pid,
            _id_list(entry.get("corners"), where),
            kind=_check_type(entry.get("kind", "plate"), str, where + " kind"),
            thickness=thickness,
            openings=openings,
            strip_of=None if strip_of is None else str(strip_of),
            kind_reason=None if entry.get("kind_reason") is None else _check_type(
                entry["kind_reason"], str, where + " kind_reason"),
            surface=None if entry.get("surface") is None else _check_type(
                entry["surface"], str, where + " surface"),
        )
    for k, entry in enumerate(_check_type(data.get("rods", []), list, "rods")):
        where = "rods[{}]".format(k)
        _check_type(entry, dict, where)
        _unknown(entry.keys(), {"id", "kind", "ends", "section", "profile"}, where)
        rid = str(_check_type(entry.get("id"), (str, int), where + " id"))
        where = "rod {}".format(rid)
        if rid in d.rods:
            raise DictionaryError("{}: duplicate id".format(where))
        section = entry.get("section")
        if section is not None:
            _check_type(section, dict, where + " section")
            _unknown(section.keys(), {"area", "iy", "iz", "j", "name"}, where + " section")
        d.rods[rid] = Rod(rid, tuple(_id_list(entry.get("ends"), where)),
                          kind=_check_type(entry.get("kind", "stiffener"), str, where + " kind"),
                          section=section,
                          profile=None if entry.get("profile") is None else _check_type(
                              entry["profile"], str, where + " profile"))
    for pid, xyz in _check_type(data.get("response_points", {}), dict,
                                "response_points").items():
        d.response_points[pid] = _xyz(xyz, "response point {}".format(pid))
    hints = _check_type(data.get("mesh_hints", {}), dict, "mesh_hints")
    _unknown(hints.keys(), {"min_size", "max_size", "web_heights", "strip_widths"}, "mesh_hints")
    d.hints = MeshHints(
        min_size=None if hints.get("min_size") is None else _number(hints["min_size"],
                                                                    "min_size"),
        max_size=None if hints.get("max_size") is None else _number(hints["max_size"],
                                                                    "max_size"),
        web_heights=[_number(v, "web_heights")
                     for v in _check_type(hints.get("web_heights", []), list, "web_heights")],
        strip_widths=[_number(v, "strip_widths")
                      for v in _check_type(hints.get("strip_widths", []), list, "strip_widths")],
    )
    if data.get("fine_zones") is not None:
        d.fine_zones = zones.zones_from_json(data["fine_zones"], "fine_zones")
    return d


def loads(text, name="", source=None):
    """Element dictionary from JSON text in either format (detected by its keys); ``text`` may
    be bytes (decoded by ``decode``). ``source`` names the input in messages (default: name)."""
    source = source or name or "input"
    if isinstance(text, (bytes, bytearray)):
        text = decode(bytes(text), source)
    data = _parse_json(text, source)
    if isinstance(data, dict) and data.get("format") == NATIVE_FORMAT:
        return read_native(data)
    return read_reference(data, name=name)


def load(path):
    import os

    with open(path, "rb") as handle:
        data = handle.read()
    return loads(data, name=os.path.splitext(os.path.basename(str(path)))[0],
                 source="input {}".format(path))


# Byte-order marks, longest first (UTF-32 LE's starts with UTF-16 LE's).
BOMS = ((codecs.BOM_UTF32_LE, "utf-32-le"), (codecs.BOM_UTF32_BE, "utf-32-be"),
        (codecs.BOM_UTF8, "utf-8"), (codecs.BOM_UTF16_LE, "utf-16-le"),
        (codecs.BOM_UTF16_BE, "utf-16-be"))


def encoding_of(data):
    """(encoding, BOM length) of JSON bytes: from a byte-order mark, else from where the zero
    bytes of the first (ASCII) characters fall, as RFC 4627 detects UTF-16 and UTF-32; UTF-8
    otherwise."""
    for bom, encoding in BOMS:
        if data.startswith(bom):
            return encoding, len(bom)
    head = data[:4]
    if len(head) == 4 and head[:3] == b"\0\0\0" and head[3]:
        return "utf-32-be", 0
    if len(head) == 4 and head[0] and head[1:] == b"\0\0\0":
        return "utf-32-le", 0
    if len(head) >= 2 and not head[0] and head[1]:
        return "utf-16-be", 0
    if len(head) >= 2 and head[0] and not head[1]:
        return "utf-16-le", 0
    return "utf-8", 0


def decode(data, source="input"):
    """JSON text of a file's bytes: UTF-8, or UTF-16 / UTF-32 (with or without a byte-order
    mark). Other bytes are refused with the offset of the first one that does not decode: a
    Latin-1 or Windows-1252 file cannot be told from other 8-bit encodings, so it is not
    guessed."""
    encoding, skip = encoding_of(data)
    try:
        return data[skip:].decode(encoding)
    except UnicodeDecodeError as exc:
        offset = skip + exc.start
        raise DictionaryError("{}: not {} text: byte 0x{:02X} at offset {:,} does not decode ({}; "
                              "save the file as UTF-8)".format(
                                  source, encoding.upper().replace("-LE", "").replace("-BE", ""),
                                  data[offset], offset, exc.reason)) from None


def dump(d, path, native=True):
    data = write_native(d) if native else write_reference(d)
    with open(path, "w", encoding="utf-8") as handle:
        json.dump(data, handle, indent=1, allow_nan=False)

