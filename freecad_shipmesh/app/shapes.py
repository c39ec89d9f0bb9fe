"""Element dictionary <-> FreeCAD shapes and documents.

The dictionary is what the pipeline speaks; the FreeCAD document is what the user edits. This
module turns one into the other without losing what meshing needs: plates become faces with
exact openings (lines and circular arcs, never polygons), warped 4-corner plates become exact
bilinear patches, rods become line edges, response points vertices. Each document object carries
ShipMeshId / ShipMeshKind / ShipMeshThickness so a model survives editing, saving and reopening.
"""

import math
import os

import numpy as np

import FreeCAD
import Part

from ..core import dictionary as core
from ..core.dictionary import DictionaryError
from ..core.dictionary import ElementDictionary
from ..core.dictionary import OutlineOpening
from ..core.dictionary import Plate
from ..core.dictionary import Rod
from ..core.dictionary import Segment
from . import fine_zone
from . import kinds
from . import midsurface

PROPERTY_GROUP = "ShipMesh"
ID_PROPERTY = "ShipMeshId"
KIND_PROPERTY = "ShipMeshKind"
THICKNESS_PROPERTY = "ShipMeshThickness"
STRIP_PROPERTY = "ShipMeshStripOf"  # a web strip already: its web's id ("-" where unknown)
PROFILE_PROPERTY = "ShipMeshProfile"  # a stiffener's profile (core.profiles), "" for none
RESPONSE_KIND = "response"
OBJECT_KINDS = core.PLATE_KINDS + core.ROD_KINDS + (RESPONSE_KIND,)
GROUP_NAMES = {"plates": "Plates", "rods": "Stiffeners", "points": "Points"}
LABEL_PREFIX = {"plate": "Plate", "web": "Web", "flange": "Flange", "stiffener": "Stiffener",
                "edge": "Edge", RESPONSE_KIND: "Response point"}
POINT_TOLERANCE = 1e-3  # mm: vertices closer than this are one point
DISCRETISE_DEFLECTION = 0.5  # mm: chord error allowed where a curve has no exact segment
AREA_TOLERANCE = 1e-7  # relative: a built face whose area is off by more is rejected
SURE_CLEARANCE = 1e-3  # mm: sides, opening sizes and clearances at least this long, and
SURE_OFF_PLANE = 1e-9  # mm: corners at most this far off their plane (OCC's edges: 1e-7),
# make a convex plate's face valid for sure (_surely_valid: OCC's check is then left out)
# What FreeCAD raises when OCC gives up: OCCError (a RuntimeError), and for face makers the
# TypeError/ValueError its C++ exceptions are mapped to.
OCC_FAILURES = (Part.OCCError, RuntimeError, TypeError, ValueError)
SHAPE_FILES = (".step", ".stp", ".iges", ".igs", ".brep", ".brp")


# --- dictionary -> shapes ----------------------------------------------------------------------

def _vector(xyz):
    return FreeCAD.Vector(float(xyz[0]), float(xyz[1]), float(xyz[2]))


def _segment_edge(segment):
    points = [_vector(p) for p in segment.points]
    if segment.kind == "line":
        return Part.LineSegment(points[0], points[1]).toShape()
    return Part.Arc(points[0], points[1], points[2]).toShape()


def _signed_outline_area(segments, frame):
    """Signed area (counter-clockwise about the frame's normal is positive) of a closed outline,
    the sign being what decides whether an opening's wire must be reversed: the polygon of the
    segments' ends plus each arc's circular segment (sweep from the inscribed angle at its
    middle point, pi - sweep / 2), all segments at once in the frame's plane."""
    origin, ex, ey = frame

    def plane(points):
        d = np.asarray(points, dtype=float).reshape(-1, 3) - origin
        return np.column_stack((d @ ex, d @ ey))

    a = plane([s.points[0] for s in segments])
    b = plane([s.points[-1] for s in segments])
    total = 0.5 * float(np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]))
    arcs = [s.points for s in segments if s.kind == "arc"]
    if arcs:
        p0, p1, p2 = (plane([arc[k] for arc in arcs]) for k in range(3))
        d0, d2 = p0 - p1, p2 - p1
        turn = d0[:, 1] * d2[:, 0] - d0[:, 0] * d2[:, 1]  # twice the signed area p0 p1 p2
        n0, n2 = np.linalg.norm(d0, axis=1), np.linalg.norm(d2, axis=1)
        chord = np.linalg.norm(p2 - p0, axis=1)
        radius = n0 * n2 * chord / np.maximum(2.0 * np.abs(turn), 1e-300)
        inscribed = np.arccos(np.clip(np.sum(d0 * d2, axis=1) / (n0 * n2), -1.0, 1.0))
        sweep = 2.0 * (math.pi - inscribed)
        bulge = 0.5 * radius ** 2 * (sweep - np.sin(sweep))
        total += float(np.sum(np.where(turn > 0, bulge, -bulge)))
    return total


def _signed_polygon_area(corners, frame):
    origin, ex, ey = frame
    u = (corners - origin) @ ex
    v = (corners - origin) @ ey
    return 0.5 * float(np.dot(u, np.append(v[1:], v[:1])) - np.dot(v, np.append(u[1:], u[:1])))


def _polygon_wire(corners):
    points = [_vector(c) for c in corners]
    return Part.makePolygon(points + points[:1])


def _bilinear_face(corners):
    """Exact bilinear patch through 4 corners: the ruled surface between edges 0-1 and 3-2 (both
    run the same way) is a degree-1 x degree-1 B-spline whose poles are the corners, i.e. the
    bilinear interpolation itself. makeFilledFace would only approximate it (GeomPlate)."""
    first = Part.LineSegment(_vector(corners[0]), _vector(corners[1])).toShape()
    second = Part.LineSegment(_vector(corners[3]), _vector(corners[2])).toShape()
    return Part.makeRuledSurface(first, second)


def _as_face(shape):
    """OCC builders may hand back a Shell or Compound holding the one face we asked for."""
    if shape.ShapeType == "Face":
        return shape
    faces = shape.Faces
    if len(faces) != 1:
        raise Part.OCCError("expected one face, got {} faces".format(len(faces)))
    return faces[0]


def _checked(face, expected_area, sure=False):
    """The face if it has the expected area and OCC finds it valid (not asked where it is
    valid for sure: _surely_valid), else None."""
    face = _as_face(face)
    if not sure and not face.isValid():
        return None
    scale = max(abs(expected_area), 1e-300)
    if abs(face.Area - expected_area) > AREA_TOLERANCE * scale + 1e-9:
        return None
    return face


def _on_plane(frame, counter_clockwise, wires):
    """The face bounded by `wires` (outer first, openings opposite) on the frame's plane,
    its normal the side the outer wire turns counter-clockwise about: given the plane, OCC
    need not find it (a third of the time of Part.Face(wires) on the sample). The plane's u
    axis is the frame's x (the plate's first side), not one OCC derives from the normal and
    the global axes: Gmsh meshes a face in its (u, v), so the mesh then moves with the
    structure (a model rotated 30 deg about z: G1 xi 80.2 -> 82.5, as unrotated)."""
    origin, ex, ey = frame
    ey = ey if counter_clockwise else -np.asarray(ey)
    return Part.Face(Part.Plane(_vector(origin), _vector(origin + ex), _vector(origin + ey)),
                     wires)


def opening_face(wire, segments, frame):
    """The face filling an opening (its outline `segments` as `wire`) on the plate's plane;
    OCC finds the plane itself where that face's area is not the outline's."""
    area = _signed_outline_area(segments, frame)
    try:
        face = _on_plane(frame, area > 0, wire)
        if abs(face.Area - abs(area)) <= AREA_TOLERANCE * abs(area):
            return face
    except OCC_FAILURES:
        pass
    return Part.Face(wire)


def _planar_face(corners, frame, inner_wires, expected_area, outer_sense=0.0, sure=False):
    """`sure`: the face on the frame's plane is valid for sure (_surely_valid)."""
    outer = _polygon_wire(corners)
    wires = [outer] + inner_wires
    face = None
    if outer_sense:
        try:
            face = _checked(_on_plane(frame, outer_sense > 0, wires), expected_area, sure)
        except OCC_FAILURES:
            face = None
    if face is None:
        try:
            face = _checked(Part.Face(wires) if inner_wires else Part.Face(outer),
                            expected_area)
        except OCC_FAILURES:
            face = None
    if face is None and inner_wires:
        # FaceMakerBullseye sorts and orients the wires itself: a second opinion.
        try:
            face = _checked(Part.Face(wires, "Part::FaceMakerBullseye"), expected_area)
        except OCC_FAILURES:
            face = None
    if face is None:
        # Corners coplanar to the dictionary's tolerance (1e-6 relative) may still be off
        # OCC's 1e-7 mm: put them on the frame plane, where the openings already are.
        origin, ex, ey = frame
        normal = np.cross(ex, ey)
        flat = corners - np.outer((corners - origin) @ normal, normal)
        outer = _polygon_wire(flat)
        try:
            face = _checked(Part.Face([outer] + inner_wires) if inner_wires
                            else Part.Face(outer), expected_area)
        except OCC_FAILURES:
            face = None
    return face


def _surely_valid(corners, frame, outer_sense, openings):
    """True where the face of a planar plate on its frame's plane is valid for sure, so OCC's
    check (isValid: 2-3 ms for a web with 4 openings, half of the plate faces' time at 130k)
    can be left out: its corners and openings within SURE_OFF_PLANE of OCC's plane (the one
    through origin, origin + ex and origin + ey as _on_plane hands them over: far from the
    model's origin their round-off tilts it), its outline convex (straight corners allowed,
    no spike) and turning once, no side shorter than SURE_CLEARANCE, and only parametric
    openings, each with its sides 0 or that long and its outline's rotated box inside the
    outline and clear of the other openings' boxes by that much. Anything else is left to
    isValid, which names a plate whose face it refuses."""
    if outer_sense == 0 or not all(isinstance(o, core.ParametricOpening) for o in openings):
        return False
    origin, ex, ey = frame
    p, q = (origin + ex) - origin, (origin + ey) - origin
    normal = np.array((p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2],
                       p[0] * q[1] - p[1] * q[0]))  # np.cross: 20 us a call
    normal /= math.sqrt(normal @ normal)
    rel = corners - origin
    if np.abs(rel @ normal).max() > SURE_OFF_PLANE:
        return False
    uv = rel @ np.array((ex, ey)).T
    if outer_sense < 0:
        uv = uv[::-1]  # counter-clockwise
    side = np.concatenate((uv[1:], uv[:1])) - uv
    length = np.sqrt((side * side).sum(axis=1))
    if length.min() < SURE_CLEARANCE:
        return False
    unit = side / length[:, None]
    turn = np.concatenate((unit[1:], unit[:1]))
    angle = np.arctan2(unit[:, 0] * turn[:, 1] - unit[:, 1] * turn[:, 0],
                       (unit * turn).sum(axis=1))  # the turn at each corner
    if angle.min() < -1e-12 or angle.max() > math.pi - 1e-6:
        return False  # a reflex corner or a spike
    if abs(angle.sum() - 2.0 * math.pi) > 1e-6:
        return False  # turns more than once
    if not openings:
        return True
    x, y, phi, a, b, r = np.array([(o.x, o.y, o.phi) + o.sides() for o in openings]).T
    sizes = np.array((a, b, r))
    if ((sizes > 0.0) & (sizes < SURE_CLEARANCE)).any():
        return False
    du = np.array([-1.0, 1.0, 1.0, -1.0]) * (0.5 * a + r)[:, None]  # the box's corners,
    dv = np.array([-1.0, -1.0, 1.0, 1.0]) * (0.5 * b + r)[:, None]  # (openings, 4)
    cos, sin = np.cos(np.radians(phi))[:, None], np.sin(np.radians(phi))[:, None]
    box_u, box_v = x[:, None] + cos * du - sin * dv, y[:, None] + sin * du + cos * dv
    inward = (unit[:, 0] * (box_v.reshape(-1, 1) - uv[:, 1])
              - unit[:, 1] * (box_u.reshape(-1, 1) - uv[:, 0]))
    if inward.min() < SURE_CLEARANCE:
        return False
    if np.abs(box_u * (ex @ normal) + box_v * (ey @ normal)).max() > SURE_OFF_PLANE:
        return False  # the outline's offset from the plane is largest at a box corner
    lo = np.stack((box_u.min(axis=1), box_v.min(axis=1)), axis=1)
    hi = np.stack((box_u.max(axis=1), box_v.max(axis=1)), axis=1)
    gap = np.maximum(lo[None] - hi[:, None], lo[:, None] - hi[None]).max(axis=2)
    gap[np.diag_indices(len(gap))] = np.inf
    return bool(gap.min() >= SURE_CLEARANCE)


def curved_face(plate, name, corners, tolerance):
    """A curved plate's face from its BREP (Plate.surface), checked to run through its
    corners: the dictionary's points must stay the face's vertices."""
    shape = Part.Shape()
    try:
        shape.importBrepFromString(plate.surface)
    except (Part.OCCError, RuntimeError, ValueError) as exc:
        raise DictionaryError("{}: its surface BREP cannot be read: {}".format(name, exc)) from None
    if len(shape.Faces) != 1 or not shape.Faces[0].isValid():
        raise DictionaryError("{}: its surface BREP holds {} faces, not one valid face".format(
            name, len(shape.Faces)))
    face = shape.Faces[0]
    vertices = np.array([_xyz(v.Point) for v in face.Vertexes], dtype=float)
    far = [k for k, c in enumerate(corners)
           if np.min(np.linalg.norm(vertices - c, axis=1)) > tolerance]
    if far:
        raise DictionaryError("{}: corner {} is no vertex of its surface".format(
            name, plate.corners[far[0]]))
    return face


def plate_face(dictionary, plate):
    """The plate as one valid Part.Face: planar with exact openings, its own curved surface
    (Plate.surface), or a bilinear patch where the 4 corners are warped. Raises
    DictionaryError naming the plate where OCC fails."""
    name = "plate {}".format(plate.id)
    try:
        corners = np.array([dictionary.points[c] for c in plate.corners], dtype=float)
    except KeyError as exc:
        raise DictionaryError("{}: corner point id {} does not exist".format(name, exc)) from None
    if len(corners) < 3:
        raise DictionaryError("{}: has {} corners, needs 3 or more".format(name, len(corners)))
    if plate.surface is not None:
        return curved_face(plate, name, corners, max(dictionary.tolerance, 1e-6))
    try:
        if core.warp_of(corners) > core.WARP_TOLERANCE:
            if len(corners) != 4:
                raise DictionaryError("{}: {} corners not in one plane (only 4-corner plates "
                                      "may be warped)".format(name, len(corners)))
            if plate.openings:
                raise DictionaryError("{}: openings in a warped plate are not supported".format(
                    name))
            face = _as_face(_bilinear_face(corners))
            if not face.isValid():
                raise DictionaryError("{}: OCC built an invalid warped face".format(name))
            return face
        frame = core.frame_of(corners)
        outer_sense = _signed_polygon_area(corners, frame)
        inner_wires = []
        for k, opening in enumerate(plate.openings):
            problem = opening.problem() if isinstance(opening, core.ParametricOpening) else None
            if problem:
                raise DictionaryError("{} opening {}: {}".format(name, k + 1, problem))
            segments = opening.segments(frame)
            wire = Part.Wire([_segment_edge(s) for s in segments])
            if not wire.isClosed():
                raise DictionaryError("{} opening {}: outline is not closed".format(name, k + 1))
            # A parametric opening's outline turns counter-clockwise in its plate's frame
            # (ParametricOpening.local_outline), this frame.
            sense = (1.0 if isinstance(opening, core.ParametricOpening)
                     else _signed_outline_area(segments, frame))
            if sense * outer_sense > 0:
                wire.reverse()
            inner_wires.append(wire)
        area = abs(outer_sense) - sum(core.opening_area(o, frame) for o in plate.openings)
        face = _planar_face(corners, frame, inner_wires, area, outer_sense,
                            _surely_valid(corners, frame, outer_sense, plate.openings))
    except (Part.OCCError, RuntimeError, ValueError, ZeroDivisionError) as exc:
        if isinstance(exc, DictionaryError):
            raise
        raise DictionaryError("{}: OCC could not build its face: {}".format(name, exc)) from None
    if face is None:
        raise DictionaryError("{}: OCC could not build a valid face of the expected area (do its "
                              "openings overlap each other or its outline?)".format(name))
    return face


def plate_faces(dictionary):
    """[(plate id, Part.Face)] for every plate, without a document (for the refinement stage)."""
    return [(pid, plate_face(dictionary, plate)) for pid, plate in dictionary.plates.items()]


def rod_edge(dictionary, rod):
    """The rod as a straight Part.Edge."""
    name = "{} {}".format(rod.kind, rod.id)
    try:
        a, b = dictionary.rod_array(rod)
    except KeyError as exc:
        raise DictionaryError("{}: end point id {} does not exist".format(name, exc)) from None
    except ValueError:
        raise DictionaryError("{}: needs 2 end points, has {}".format(
            name, len(rod.ends))) from None
    try:
        return Part.LineSegment(_vector(a), _vector(b)).toShape()
    except Part.OCCError as exc:
        raise DictionaryError("{}: OCC could not build its edge: {}".format(name, exc)) from None


def rod_edges(dictionary):
    """[(rod id, Part.Edge)] for every rod."""
    return [(rid, rod_edge(dictionary, rod)) for rid, rod in dictionary.rods.items()]


def response_vertices(dictionary):
    """[(response point id, Part.Vertex)] for every response point."""
    return [(pid, Part.Vertex(_vector(xyz))) for pid, xyz in dictionary.response_points.items()]


def _object_name(prefix, element_id):
    clean = "".join(c if c.isalnum() and c.isascii() else "_" for c in str(element_id))
    return "{}_{}".format(prefix, clean)


def _tag(obj, element_id, kind, thickness, kinds):
    obj.addProperty("App::PropertyString", ID_PROPERTY, PROPERTY_GROUP,
                    "Id of this element in the element dictionary")
    obj.addProperty("App::PropertyEnumeration", KIND_PROPERTY, PROPERTY_GROUP,
                    "What the mesher makes of this object")
    obj.addProperty("App::PropertyFloat", THICKNESS_PROPERTY, PROPERTY_GROUP,
                    "Plate thickness in mm (0: not given)")
    setattr(obj, ID_PROPERTY, str(element_id))
    setattr(obj, KIND_PROPERTY, list(kinds))
    setattr(obj, KIND_PROPERTY, kind)
    setattr(obj, THICKNESS_PROPERTY, float(thickness or 0.0))


def build_document(dictionary, doc=None, name=None):
    """One Part::Feature per plate, rod and response point, tagged and grouped, in one undoable
    transaction. Shapes are built first, so a bad dictionary leaves the document untouched."""
    for plate in dictionary.plates.values():
        if plate.kind not in core.PLATE_KINDS:
            raise DictionaryError("plate {}: unknown kind {!r} (one of {})".format(
                plate.id, plate.kind, core.PLATE_KINDS))
    for rod in dictionary.rods.values():
        if rod.kind not in core.ROD_KINDS:
            raise DictionaryError("rod {}: unknown kind {!r} (one of {})".format(
                rod.id, rod.kind, core.ROD_KINDS))
    faces = plate_faces(dictionary)
    edges = rod_edges(dictionary)
    vertices = response_vertices(dictionary)
    if doc is None:
        doc = FreeCAD.newDocument(_object_name("ShipMesh", name or dictionary.name or "model"))
        label = name or dictionary.name
        if label:
            doc.Label = label
    doc.openTransaction("Build ship structure")
    try:
        plates_group = doc.addObject("App::DocumentObjectGroup", GROUP_NAMES["plates"])
        rods_group = doc.addObject("App::DocumentObjectGroup", GROUP_NAMES["rods"])
        points_group = doc.addObject("App::DocumentObjectGroup", GROUP_NAMES["points"])
        members = {"plates": [], "rods": [], "points": []}
        for pid, face in faces:
            plate = dictionary.plates[pid]
            obj = doc.addObject("Part::Feature", _object_name("Plate", pid))
            obj.Label = "{} {}".format(LABEL_PREFIX[plate.kind], pid)
            obj.Shape = face
            _tag(obj, pid, plate.kind, plate.thickness, core.PLATE_KINDS)
            if plate.strip_of is not None:
                obj.addProperty("App::PropertyString", STRIP_PROPERTY, PROPERTY_GROUP,
                                "This web is a strip of a web already (not split again)")
                setattr(obj, STRIP_PROPERTY, plate.strip_of or "-")
            members["plates"].append(obj)
        for rid, edge in edges:
            rod = dictionary.rods[rid]
            obj = doc.addObject("Part::Feature", _object_name("Rod", rid))
            obj.Label = "{} {}".format(LABEL_PREFIX[rod.kind], rid)
            obj.Shape = edge
            _tag(obj, rid, rod.kind, None, core.ROD_KINDS)
            if rod.profile:
                set_profile(obj, rod.profile)
            members["rods"].append(obj)
        for pid, vertex in vertices:
            obj = doc.addObject("Part::Feature", _object_name("Response", pid))
            obj.Label = "{} {}".format(LABEL_PREFIX[RESPONSE_KIND], pid)
            obj.Shape = vertex
            _tag(obj, pid, RESPONSE_KIND, None, (RESPONSE_KIND,))
            members["points"].append(obj)
        # One assignment per group: addObject() one by one is quadratic in the group's size.
        plates_group.Group = members["plates"]
        rods_group.Group = members["rods"]
        points_group.Group = members["points"]
        doc.recompute()
    except Exception:
        doc.abortTransaction()
        raise
    doc.commitTransaction()
    return doc


# --- shapes -> dictionary ----------------------------------------------------------------------

def _xyz(vector):
    return (float(vector[0]), float(vector[1]), float(vector[2]))


def _off_line(p, a, b):
    """Distance of p from the line through a and b, and whether p projects between them
    (pure Python: these run per vertex, where numpy's call overhead dominates)."""
    chord = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
    offset = (p[0] - a[0], p[1] - a[1], p[2] - a[2])
    length2 = chord[0] ** 2 + chord[1] ** 2 + chord[2] ** 2
    if length2 == 0.0:
        return math.dist(p, a), False
    t = (offset[0] * chord[0] + offset[1] * chord[1] + offset[2] * chord[2]) / length2
    foot = (a[0] + t * chord[0], a[1] + t * chord[1], a[2] + t * chord[2])
    return math.dist(p, foot), 0.0 <= t <= 1.0


class _PointIndex:
    """Point ids by position: vertices within the tolerance share one id. A grid hash of cells
    4 tolerances wide, shifted off round numbers, so most lookups visit one cell only."""

    def __init__(self, tolerance):
        self.tolerance = max(float(tolerance), 1e-12)
        self.size = 4.0 * self.tolerance
        self.shift = self.size / math.pi
        self.cells = {}
        self.points = {}

    def _ranges(self, xyz):
        out = []
        for c in xyz:
            f = (c + self.shift) / self.size
            i = math.floor(f)
            r = f - i
            out.append((i - 1, i) if r < 0.25 else (i, i + 1) if r > 0.75 else (i,))
        return out

    def add(self, xyz):
        rx, ry, rz = self._ranges(xyz)
        for i in rx:
            for j in ry:
                for k in rz:
                    for pid in self.cells.get((i, j, k), ()):
                        if math.dist(self.points[pid], xyz) <= self.tolerance:
                            return pid
        pid = str(len(self.points) + 1)
        self.points[pid] = xyz
        key = tuple(math.floor((c + self.shift) / self.size) for c in xyz)
        self.cells.setdefault(key, []).append(pid)
        return pid

    def arrays(self):
        return {pid: np.array(xyz, dtype=float) for pid, xyz in self.points.items()}


class _Reader:
    """Collects plates, rods and response points from shapes, naming each by its source."""

    def __init__(self, web_ratio, default_thickness, tolerance, warnings):
        self.web_ratio = web_ratio
        self.default_thickness = default_thickness
        self.tolerance = tolerance
        self.warnings = warnings
        self.index = _PointIndex(tolerance)
        self.result = ElementDictionary()
        self.user_kinds = {}  # plate id -> the kind its ShipMeshKind property gives
        self.solids = []  # (Slab or Profile, label, id, properties) until finish_solids
        self.repairs = []  # what finish_solids changed: mid-surface gaps closed, toes moved
        self.surface = None  # the BREP of the curved face outline() read last, else None

    def warn(self, message):
        if self.warnings is None:
            FreeCAD.Console.PrintWarning("ShipMesh: {}\n".format(message))
        else:
            self.warnings.append(message)

    # - edges and wires -

    def _is_straight(self, edge):
        t0, t1 = edge.FirstParameter, edge.LastParameter
        a, b = _xyz(edge.valueAt(t0)), _xyz(edge.valueAt(t1))
        if math.dist(a, b) <= self.tolerance:
            return False
        for k in range(1, 6):
            distance, between = _off_line(_xyz(edge.valueAt(t0 + k * (t1 - t0) / 6.0)), a, b)
            if distance > self.tolerance or not between:
                return False
        return True

    def edge_segments(self, edge, label):
        """Exact segments of one edge in its direction of travel (its Orientation decides)."""
        curve = edge.Curve
        t0, t1 = edge.FirstParameter, edge.LastParameter
        at = edge.valueAt
        out = []
        if isinstance(curve, (Part.Line, Part.LineSegment)) or (
            not isinstance(curve, Part.Circle) and self._is_straight(edge)
        ):
            out.append(("line", [at(t0), at(t1)]))
        elif isinstance(curve, Part.Circle):
            if edge.isClosed() or abs(abs(t1 - t0) - 2 * math.pi) < 1e-12:
                tm = 0.5 * (t0 + t1)
                out.append(("arc", [at(t0), at(0.5 * (t0 + tm)), at(tm)]))
                out.append(("arc", [at(tm), at(0.5 * (tm + t1)), at(t1)]))
            else:
                out.append(("arc", [at(t0), at(0.5 * (t0 + t1)), at(t1)]))
        else:
            points = edge.discretize(Deflection=DISCRETISE_DEFLECTION)
            self.warn("{}: a {} edge has no exact line or arc; discretised into {} lines".format(
                label, type(curve).__name__, len(points) - 1))
            out.extend(("line", [points[i], points[i + 1]]) for i in range(len(points) - 1))
        if edge.Orientation == "Reversed":
            out = [(kind, pts[::-1]) for kind, pts in reversed(out)]
        return [(kind, [_xyz(p) for p in pts]) for kind, pts in out]

    def wire_segments(self, wire, label):
        segments = []
        for edge in wire.OrderedEdges:
            segments.extend(self.edge_segments(edge, label))
        return segments

    # - elements -

    def corners_of(self, face, label):
        segments = self.wire_segments(face.OuterWire, label)
        if any(kind == "arc" for kind, _ in segments):
            self.warn("{}: a plate outline has arcs; plates are polygons, so each arc becomes "
                      "lines".format(label))
            flat = []
            for kind, pts in segments:
                if kind == "arc":
                    flat.extend(("line", pair) for pair in _arc_to_lines(pts))
                else:
                    flat.append((kind, pts))
            segments = flat
        corners = [pts[0] for _, pts in segments]
        return self._drop_collinear(corners)

    def _drop_collinear(self, corners):
        """Vertices on the straight line of their neighbours (split edges) are not corners."""
        changed = True
        while changed and len(corners) > 3:
            changed = False
            for i in range(len(corners)):
                distance, between = _off_line(corners[i], corners[i - 1],
                                              corners[(i + 1) % len(corners)])
                if distance <= self.tolerance and between:
                    del corners[i]
                    changed = True
                    break
        return corners

    def outline(self, face, name):
        """(corners, openings) of a face as a plate: planar with exact openings, or a warped
        4-corner face."""
        surface = face.Surface
        planar = isinstance(surface, Part.Plane)
        if not planar:
            try:
                planar = bool(surface.isPlanar(self.tolerance))
            except (AttributeError, Part.OCCError, RuntimeError):
                planar = False
        inner = [w for w in face.Wires if not w.isSame(face.OuterWire)]
        if not planar and not inner and len(face.OuterWire.Edges) == 4:
            self.surface = face.exportBrepToString()  # a curved 4-sided plate keeps its face
            corners = [_xyz(v.Point) for v in face.OuterWire.OrderedVertexes]
            return corners[:4], []
        corners = self.corners_of(face, name)
        if not planar:
            if len(corners) != 4 or inner:
                raise DictionaryError(
                    "{}: a non-planar face with {} corners{} cannot be a plate (only 4-corner "
                    "plates may be warped)".format(name, len(corners),
                                                   " and openings" if inner else ""))
            if any(not self._is_straight(e) for e in face.Edges):
                self.warn("{}: a curved 4-sided face is read as a warped plate through its 4 "
                          "corners".format(name))
        openings = []
        for wire in inner:
            segs = [Segment(kind, tuple(pts))
                    for kind, pts in self.wire_segments(wire, name)]
            openings.append(OutlineOpening(segs))
        return corners, openings

    def add_face(self, face, label, plate_id, props):
        name = "{} ({})".format(label, plate_id) if plate_id != label else label
        self.surface = None
        corners, openings = self.outline(face, name)
        self.add_plate(plate_id, name, corners, openings, props)
        self.result.plates[plate_id].surface = self.surface

    def add_plate(self, plate_id, name, corners, openings, props, thickness=None):
        ids = []
        for xyz in corners:
            pid = self.index.add(tuple(float(c) for c in xyz))
            if not ids or ids[-1] != pid:
                ids.append(pid)
        if len(ids) > 1 and ids[0] == ids[-1]:
            ids.pop()
        if len(ids) < 3:
            raise DictionaryError("{}: fewer than 3 distinct corners at tolerance {} mm".format(
                name, self.tolerance))
        kind = props.get("kind")
        if kind in core.PLATE_KINDS:
            self.user_kinds[plate_id] = kind
        else:
            kind = "plate"  # until kinds.classify has seen every face
        thickness = thickness or props.get("thickness") or self.default_thickness
        self.result.plates[plate_id] = Plate(plate_id, ids, kind=kind, thickness=thickness,
                                             openings=openings, strip_of=props.get("strip_of"))

    # - thin solids -

    def add_solid(self, solid, label, solid_id, props):
        """A thin solid's mid-surface or a profile's line, kept until every shape is read (the
        gaps between mid-surfaces and a profile's plate need them all)."""
        name = "{} ({})".format(label, solid_id) if solid_id != label else label
        try:
            found = midsurface.read_solid(solid, name, self.tolerance)
        except midsurface.SolidError as exc:
            self.warn(str(exc))
            return
        self.solids.append((found, name, solid_id, props))

    def finish_solids(self):
        """Plates and rods of the solids read: flat bars told from plates by what they stand
        on, mid-surface gaps closed, profiles put on their plates' mid-surfaces (each change
        a warning saying so, and in self.repairs)."""
        if not self.solids:
            return
        sheets = [midsurface.Sheet(pid, [self.index.points[c] for c in p.corners],
                                   p.thickness or 0.0) for pid, p in self.result.plates.items()]
        slabs, profiles = [], []
        for found, name, solid_id, props in self.solids:
            if isinstance(found, midsurface.Profile):
                profiles.append((found, name, solid_id, props))
                continue
            if found.face is not None:
                corners, openings = self.outline(found.face, name)
            else:
                corners, openings = found.corners, []
            sheet = midsurface.Sheet(solid_id, midsurface.longest_first(corners),
                                     found.thickness, solid=True)
            slabs.append((found, name, solid_id, props, sheet, openings))
        plates = []
        everything = sheets + [entry[4] for entry in slabs]
        groups = midsurface.coplanar_groups(everything, self.tolerance)
        for entry in slabs:
            bar = midsurface.flat_bar(entry[0], entry[4], everything, self.tolerance, groups)
            if bar is not None:
                profiles.append((bar, entry[1], entry[2], entry[3]))
            else:
                plates.append(entry)
        sheets += [entry[4] for entry in plates]
        groups = midsurface.coplanar_groups(sheets, self.tolerance)
        names = {entry[2]: entry[1] for entry in plates}
        for repair in midsurface.close_gaps(sheets, self.tolerance):
            self.repairs.append(repair)
            self.warn("{}: mid-surface repair: its edge stopped {:.4g} mm short of the "
                      "mid-surface of {} (a solid butting onto another's face) and is extended "
                      "onto it".format(names.get(repair["plate"], repair["plate"]), repair["gap"],
                                       repair["onto"]))
        for found, name, solid_id, props, sheet, openings in plates:
            plate_id = self.unique(solid_id, self.result.plates, name)
            self.add_plate(plate_id, name, sheet.corners, openings, props, found.thickness)
        for found, name, solid_id, _ in profiles:
            a, b, profile, on, gap = midsurface.place(found, sheets, self.tolerance, groups)
            rod_id = self.unique(solid_id, self.result.rods, name)
            ends = (self.index.add(a), self.index.add(b))
            self.result.rods[rod_id] = Rod(rod_id, ends, kind="stiffener", profile=profile)
            if on is None:
                self.warn("{}: profile {} stands on no plate; its beam is on the toe's "
                          "line".format(name, profile))
            elif gap > self.tolerance:
                self.repairs.append({"kind": "profile on mid-surface", "rod": rod_id,
                                     "onto": on, "gap": round(gap, 6)})
                self.warn("{}: mid-surface repair: profile {} becomes a stiffener on the "
                          "mid-surface of {} ({:.4g} mm below its toe)".format(
                              name, profile, on, gap))
        self.solids = []

    def add_free_edge(self, edge, label, rod_id, props):
        kind = props.get("kind")
        if kind not in core.ROD_KINDS:
            kind = "stiffener"
        segments = self.edge_segments(edge, label)
        if len(segments) != 1 or segments[0][0] != "line":
            self.warn("{}: a curved free edge becomes {} straight rods".format(
                label, len(segments)))
            pieces = []
            for seg_kind, pts in segments:
                pieces.extend(_arc_to_lines(pts) if seg_kind == "arc" else [pts])
        else:
            pieces = [segments[0][1]]
        made = []
        for a, b in pieces:
            ends = (self.index.add(a), self.index.add(b))
            if ends[0] == ends[1]:
                continue
            made.append(ends)
        for k, ends in enumerate(made):
            rid = part_id(rod_id, k, len(made))
            rid = self.unique(rid, self.result.rods, label)
            self.result.rods[rid] = Rod(rid, ends, kind=kind, profile=props.get("profile"))

    def unique(self, element_id, taken, label):
        if element_id not in taken:
            return element_id
        n = 2
        while "{}_{}".format(element_id, n) in taken:
            n += 1
        new = "{}_{}".format(element_id, n)
        self.warn("{}: id {} is already taken, renamed {}".format(label, element_id, new))
        return new

    def add_shape(self, shape, label, props):
        """Faces -> plates, edges on no face -> rods, vertices on no edge -> response points."""
        if shape is None or shape.isNull():
            return
        base = props.get("id") or label
        solids, faces = solids_and_faces(shape)
        for k, solid in enumerate(solids):
            sid = part_id(base, k, len(solids))
            self.add_solid(solid, label, sid, props)
        face_edges = {e.hashCode() for f in shape.Faces for e in f.Edges}
        free_edges = [e for e in shape.Edges if e.hashCode() not in face_edges]
        edge_vertices = {v.hashCode() for e in shape.Edges for v in e.Vertexes}
        free_vertices = [v for v in shape.Vertexes if v.hashCode() not in edge_vertices]
        for k, face in enumerate(faces):
            pid = part_id(base, k, len(faces))
            pid = self.unique(pid, self.result.plates, label)
            self.add_face(face, label, pid, props)
        for k, edge in enumerate(free_edges):
            rid = part_id(base, k, len(free_edges))
            self.add_free_edge(edge, label, rid, props)
        for k, vertex in enumerate(free_vertices):
            vid = part_id(base, k, len(free_vertices))
            vid = self.unique(vid, self.result.response_points, label)
            self.result.response_points[vid] = np.array(vertex.Point, dtype=float)


def part_id(base, k, count):
    """The id of the k-th of `count` plates (rods, points) one object's shape gives: its own id
    alone, else id.1, id.2, ... (the reader may still rename a taken id: Reader.unique)."""
    return base if count == 1 else "{}.{}".format(base, k + 1)


def solids_and_faces(shape):
    """(its solids, its faces that bound none of them): what the reader takes as thin solids
    and as plates."""
    solids = shape.Solids
    in_solids = {f.hashCode() for solid in solids for f in solid.Faces}
    return solids, [f for f in shape.Faces if f.hashCode() not in in_solids]


def _arc_to_lines(points):
    """Chords of an arc (start, through, end) with at most DISCRETISE_DEFLECTION sagitta."""
    p = np.asarray(points, dtype=float)
    centre, radius, sweep = core.arc_geometry(p[0], p[1], p[2])
    ratio = max(0.0, 1.0 - DISCRETISE_DEFLECTION / radius)
    step = 2.0 * math.acos(ratio) if ratio < 1.0 else sweep
    count = max(2, int(math.ceil(sweep / max(step, 1e-6))))
    u = (p[0] - centre) / radius
    normal = np.cross(p[1] - p[0], p[2] - p[1])
    normal /= np.linalg.norm(normal)
    w = np.cross(normal, u)
    ts = np.linspace(0.0, sweep, count + 1)
    pts = [_xyz(centre + radius * (math.cos(t) * u + math.sin(t) * w)) for t in ts]
    pts[0], pts[-1] = _xyz(p[0]), _xyz(p[2])
    return [[pts[i], pts[i + 1]] for i in range(count)]


def _properties(obj):
    """ShipMesh* properties of a document object, where it has them."""
    props = {}
    value = getattr(obj, ID_PROPERTY, None)
    if isinstance(value, str) and value:
        props["id"] = value
    value = getattr(obj, KIND_PROPERTY, None)
    if isinstance(value, str) and value in OBJECT_KINDS:
        props["kind"] = value
    value = getattr(obj, THICKNESS_PROPERTY, None)
    if isinstance(value, (int, float)) and value > 0:
        props["thickness"] = float(value)
    value = getattr(obj, STRIP_PROPERTY, None)
    if isinstance(value, str) and value:
        props["strip_of"] = "" if value == "-" else value
    value = getattr(obj, PROFILE_PROPERTY, None)
    if isinstance(value, str) and value.strip():
        props["profile"] = value.strip()
    return props


def set_profile(obj, profile):
    """Give a stiffener object its ShipMeshProfile ("" clears it); the string is checked where
    the dictionary is (validation names the stiffener)."""
    if not hasattr(obj, PROFILE_PROPERTY):
        obj.addProperty("App::PropertyString", PROFILE_PROPERTY, PROPERTY_GROUP,
                        "Stiffener profile: FB200x10, HP200x10, L150x90x9, T400x12+150x15 "
                        "(a leading - puts it on the side opposite the plate normal)")
    setattr(obj, PROFILE_PROPERTY, str(profile or ""))


def _is_link(obj):
    """An App::Link (or an element of a link array): a placed copy of another object's shape,
    without a Shape property of its own."""
    is_derived = getattr(obj, "isDerivedFrom", None)
    return is_derived is not None and (is_derived("App::Link") or is_derived("App::LinkElement"))


def _global_shape(obj):
    """The object's shape placed as the user sees it (App::Part containers included; a link's
    shape at the link's place)."""
    shape = Part.getShape(obj) if _is_link(obj) else obj.Shape
    own = getattr(obj, "Placement", None)
    try:
        placement = obj.getGlobalPlacement()
    except (AttributeError, RuntimeError):
        return shape
    if own is None:
        return shape
    extra = placement.multiply(own.inverse())
    if extra.isIdentity():
        return shape
    shape = shape.copy()
    shape.Placement = extra.multiply(shape.Placement)
    return shape


def has_shape(obj):
    """A shape of its own: groups answer .Shape too (a compound of their members), so only a
    Part::Feature, an object with a Shape property or a link to a shape counts."""
    is_derived = getattr(obj, "isDerivedFrom", None)
    if is_derived is None:
        return False
    if is_derived("Part::Feature"):
        return True
    if _is_link(obj):
        return not Part.getShape(obj).isNull()
    return "Shape" in getattr(obj, "PropertiesList", ()) and isinstance(
        getattr(obj, "Shape", None), Part.Shape)


def consumed(obj):
    """Whether another shape object uses obj's shape (a Cut's tool, a Pad's sketch): it is then
    no plate of its own. A link does not consume what it links to: both stand in the model."""
    return any(has_shape(parent) and not _is_link(parent) for parent in obj.InList)


def _is_container(obj):
    return not has_shape(obj) and isinstance(getattr(obj, "Group", None), list)


def _document_leaves(doc):
    """Objects with a shape that no other shape object consumes (a Cut's tools are not plates)."""
    out = []
    for obj in doc.Objects:
        if has_shape(obj) and not consumed(obj):
            out.append(obj)
    return out


def _read_shape_file(path):
    try:
        shape = Part.read(str(path))
    except (Part.OCCError, RuntimeError, OSError) as exc:
        raise DictionaryError("{}: cannot be read: {}".format(path, exc)) from None
    return shape


def _add_object(obj, sink):
    key = "{}#{}".format(obj.Document.Name, obj.Name)
    properties = _properties(obj)
    if _is_link(obj):  # the linked object's kind, thickness, profile; never its id
        linked = obj.getLinkedObject(True)
        properties = dict({k: v for k, v in _properties(linked).items() if k != "id"},
                          **properties) if linked is not None else properties
    sink.append((key, obj.Label, _global_shape(obj), properties))


def _add_zones(doc, zones):
    """Every fine-mesh zone of ``doc`` into ``zones`` ({document name: [FineZone]}), once."""
    if doc.Name not in zones:
        zones[doc.Name] = [fine_zone.zone_of(o) for o in fine_zone.find_fine_zones(doc)]


def _sources(source, sink, zones):
    """Flatten a selection into (key, label, shape, properties) entries; the fine-mesh zones of
    every document met go into ``zones`` (_add_zones), selected or not."""
    if source is None:
        return
    if isinstance(source, (str, os.PathLike)):
        path = os.fspath(source)
        ext = os.path.splitext(path)[1].lower()
        label = os.path.splitext(os.path.basename(path))[0]
        if ext == ".fcstd":
            open_before = {d.FileName: d for d in FreeCAD.listDocuments().values()}
            doc = open_before.get(os.path.abspath(path))
            opened = doc is None
            if opened:
                doc = FreeCAD.openDocument(path)
            try:
                _sources(doc, sink, zones)
            finally:
                if opened:
                    FreeCAD.closeDocument(doc.Name)
            return
        if ext not in SHAPE_FILES:
            raise DictionaryError("{}: unknown file type {!r} (one of {})".format(
                path, ext, ", ".join(SHAPE_FILES + (".FCStd",))))
        sink.append((path, label, _read_shape_file(path), {}))
        return
    if isinstance(source, Part.Shape):
        sink.append((id(source), "shape {}".format(len(sink) + 1), source, {}))
        return
    if isinstance(source, FreeCAD.Document):
        for obj in _document_leaves(source):
            _add_object(obj, sink)
        _add_zones(source, zones)
        return
    if isinstance(source, (list, tuple, set)):
        for item in source:
            _sources(item, sink, zones)
        return
    if fine_zone.is_fine_zone(source):
        _add_zones(source.Document, zones)
        return
    if has_shape(source):
        _add_object(source, sink)
        _add_zones(source.Document, zones)
        return
    if _is_container(source):
        for member in source.Group:
            _sources(member, sink, zones)
        return
    raise DictionaryError("{}: has no shape to mesh".format(
        getattr(source, "Label", repr(source))))


def _reaching(dictionary, found, reader):
    """The fine-mesh zones that reach a plate of the dictionary read: a zone of the document
    beside plates the user did not select is left out, with a warning, not an error (a zone
    given on the command line that reaches no plate is bad input: core.zones.resolved)."""
    from ..core import zones

    kept = []
    for zone in found:
        _, distances = zones.plate_distances(dictionary, zone.at)
        reach = zones.reach(zone)
        if len(distances) and np.min(distances) <= reach:
            kept.append(zone)
        else:
            reader.warn("{}: reaches no plate of the selection (within {:g} mm), left out"
                        .format(zone.name or "a fine-mesh zone", reach))
    return kept


def dictionary_from_document(source, web_ratio=core.DEFAULT_WEB_RATIO, default_thickness=None,
                             tolerance=POINT_TOLERANCE, warnings=None):
    """Element dictionary from a document, objects, groups, shapes or shape/FCStd files.

    Planar faces are plates (inner wires exact openings), non-planar 4-corner faces warped
    plates, edges on no face rods, vertices on no edge response points. ShipMesh* properties
    give ids, kinds and thickness; otherwise ids come from Labels and kinds from how the faces
    meet (app.kinds; web_ratio is the narrowness of a flange), each plate's kind_reason
    saying why.
    Vertices within `tolerance` mm share one point. Warnings go to the `warnings` list when
    given, else to the FreeCAD console.
    The fine-mesh zones (app.fine_zone) of every document read go to `fine_zones`, whether
    selected or not: a zone marks a spot of the model, not an object of the selection; a zone
    that reaches no plate read is left out with a warning (_reaching).
    """
    items, zones = [], {}
    _sources(source, items, zones)
    reader = _Reader(web_ratio, default_thickness, tolerance, warnings)
    seen = set()
    for key, label, shape, props in items:
        if key in seen:
            continue
        seen.add(key)
        reader.add_shape(shape, label, props)
    reader.finish_solids()
    result = reader.result
    if not (result.plates or result.rods or result.response_points):
        raise DictionaryError("nothing meshable selected")
    result.points = reader.index.arrays()
    result.fine_zones = _reaching(result, [z for found in zones.values() for z in found],
                                  reader)
    kinds.apply(result, kinds.classify(result, narrow_ratio=web_ratio, fixed=reader.user_kinds))
    if isinstance(source, FreeCAD.Document):
        result.name = source.Label
    elif isinstance(source, (str, os.PathLike)):
        result.name = os.path.splitext(os.path.basename(os.fspath(source)))[0]
    return result
