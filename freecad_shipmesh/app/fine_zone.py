"""Fine-mesh zones as document objects: the hot spots (bracket toes, opening corners, stiffener
ends) a user marks in FreeCAD, read into ElementDictionary.fine_zones (core.zones.FineZone).

A zone is an App::FeaturePython without a shape, so the document reader never takes it for a
plate, a rod or a response point: Center (mm), Size (mm), UseThickness (the size is the local
plate thickness, Size unused) and Radius (mm; 0: core.zones.RADIUS_ELEMENTS x the size). Its
state lives in these properties; the proxy pickles nothing, as FEM's objects do. The GUI adds
the view (gui.view_fine_zone.make_zone is its entry point, as view_provider.make_result is).

Public API (App side, no GUI needed):
    obj = make_fine_zone(doc, at, size=50.0, use_thickness=False, radius=None, name="FineZone")
    is_fine_zone(obj), zone_of(obj) -> core.zones.FineZone, find_fine_zones(doc)
    picked_shape(obj, sub) -> a selected sub-element's shape, in global axes
    hot_spot(shape) -> the point a picked vertex, edge, face or shape stands for
"""

import FreeCAD
import Part

from ..core import zones
from .proxy import Stateless

TYPE = "ShipMesh::FineZone"
TYPE_PROPERTY = "ShipMeshType"  # the marker readers look for (as app.result's)
GROUP = "Fine-mesh zone"


def _add(obj, kind, name, tooltip, group=GROUP):
    if name in obj.PropertiesList:
        return False
    obj.addProperty(kind, name, group, tooltip)
    return True


class ShipMeshFineZone(Stateless):
    """Proxy of the zone object: properties only, nothing in the pickle."""

    Type = TYPE

    def __init__(self, obj):
        obj.Proxy = self
        self.setup(obj)

    def setup(self, obj):
        """Add the properties a zone has (also run on restore, for files of older versions)."""
        if _add(obj, "App::PropertyString", TYPE_PROPERTY, "Type marker", group="Base"):
            obj.setEditorMode(TYPE_PROPERTY, 2)
        setattr(obj, TYPE_PROPERTY, TYPE)
        _add(obj, "App::PropertyPosition", "Center", "The hot spot, in the document's axes")
        if _add(obj, "App::PropertyLength", "Size",
                "Element size in the zone (the class rules' 50 x 50 mm by default)"):
            obj.Size = zones.DEFAULT_SIZE
        _add(obj, "App::PropertyBool", "UseThickness",
             "Size the elements t x t, t the thickness of the plate at the hot spot (Size unused)")
        _add(obj, "App::PropertyLength", "Radius",
             "How far the fine mesh reaches from the hot spot; 0: {:g} x the size".format(
                 zones.RADIUS_ELEMENTS))

    def onDocumentRestored(self, obj):
        self.setup(obj)

    def execute(self, obj):
        """Nothing to compute: the mesher reads the properties."""



def make_fine_zone(doc, at, size=zones.DEFAULT_SIZE, use_thickness=False, radius=None,
                   name="FineZone"):
    """A new zone at ``at`` (x, y, z mm); ``radius`` None or 0: RADIUS_ELEMENTS x the size."""
    obj = doc.addObject("App::FeaturePython", name)
    ShipMeshFineZone(obj)
    obj.Center = FreeCAD.Vector(*[float(c) for c in at])
    obj.Size = float(size if size is not None else zones.DEFAULT_SIZE)
    obj.UseThickness = bool(use_thickness or size is None)
    obj.Radius = float(radius or 0.0)
    return obj


def is_fine_zone(obj):
    return getattr(obj, TYPE_PROPERTY, None) == TYPE


def find_fine_zones(doc):
    return [o for o in doc.Objects if is_fine_zone(o)]


def center(obj):
    """The zone's point in global axes: inside an App::Part, Center is in the part's axes."""
    point = FreeCAD.Vector(obj.Center)
    group = obj.getParentGeoFeatureGroup()
    if group is not None:
        point = group.getGlobalPlacement().multVec(point)
    return point


def zone_of(obj):
    """The core.zones.FineZone the mesher reads, named by the object's Label."""
    point = center(obj)
    return zones.FineZone(at=(float(point.x), float(point.y), float(point.z)),
                          size=None if obj.UseThickness else float(obj.Size.Value),
                          radius=float(obj.Radius.Value) or None, name=obj.Label)


def shown_radius(obj):
    """The radius drawn: Radius, else RADIUS_ELEMENTS x Size (with UseThickness the thickness
    is the mesher's to find, so Size stands for it)."""
    return float(obj.Radius.Value) or zones.RADIUS_ELEMENTS * float(obj.Size.Value)


def picked_shape(obj, sub=""):
    """The shape of ``obj``'s sub-element path ``sub`` ("" for the whole object) in global axes,
    as a selection names it; None where there is none (a zone, a result)."""
    try:
        shape = Part.getShape(obj, sub, needSubElement=True)
    except (Part.OCCError, RuntimeError, ValueError):
        return None
    return None if shape.isNull() else shape


def hot_spot(shape):
    """The point a picked shape stands for: a vertex its point; an edge its middle (on the
    edge, where an arc's centre of mass is not); a face its centre of mass, or the face's
    nearest point where that falls in an opening; any other shape its centre."""
    if shape.ShapeType == "Vertex":
        return FreeCAD.Vector(shape.Point)
    if shape.ShapeType == "Edge":
        return shape.valueAt(shape.getParameterByLength(0.5 * shape.Length))
    if shape.ShapeType == "Face":
        point = shape.CenterOfMass
        distance, pairs, _ = shape.distToShape(Part.Vertex(point))
        return FreeCAD.Vector(pairs[0][0]) if distance > 1e-6 else point
    if len(shape.Faces) == 1:
        return hot_spot(shape.Faces[0])
    if not shape.Faces and len(shape.Edges) == 1:
        return hot_spot(shape.Edges[0])
    centre = getattr(shape, "CenterOfMass", None)
    return FreeCAD.Vector(centre) if centre is not None else shape.BoundBox.Center
