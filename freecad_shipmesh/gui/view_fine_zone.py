"""The fine-mesh zone's 3D view: a translucent sphere of the zone's radius round its hot spot,
and a marker on the spot itself.

The sphere cannot be picked, so vertices and edges inside a zone stay selectable (the next hot
spot is often beside the last); the zone is selected in the tree. Double-click opens the zone's
task panel (gui.task_fine_zone) through setEdit, as FEM's objects do.
"""

import FreeCAD
import FreeCADGui
from pivy import coin

from ..app import fine_zone
from ..app.proxy import Stateless
from . import resources

SPHERE_COLOUR = (1.0, 0.8, 0.0)  # yellow: apart from every kind colour and result colour
SPHERE_TRANSPARENCY = 0.7
MARKER_COLOUR = (0.6, 0.15, 0.0)
DISPLAY_MODE = "Zone"


def make_zone(doc, at, **options):
    """app.fine_zone.make_fine_zone with this view provider (the GUI's entry point)."""
    obj = fine_zone.make_fine_zone(doc, at, **options)
    if FreeCAD.GuiUp and obj.ViewObject is not None:
        ViewProviderFineZone(obj.ViewObject)
    return obj


class ViewProviderFineZone(Stateless):
    """View provider proxy; the scene is built from the zone's properties, never pickled."""

    def __init__(self, vobj):
        vobj.Proxy = self

    def attach(self, vobj):
        self.ViewObject = vobj
        self.Object = vobj.Object
        self.root = coin.SoSeparator()
        self.translation = coin.SoTranslation()
        self.root.addChild(self.translation)

        marker = coin.SoSeparator()
        colour = coin.SoBaseColor()
        colour.rgb = MARKER_COLOUR
        self.marker_coords = coin.SoCoordinate3()
        self.marker_coords.point.setValue(0.0, 0.0, 0.0)
        self.marker = coin.SoMarkerSet()
        self.marker.markerIndex = coin.SoMarkerSet.CIRCLE_FILLED_9_9
        for node in (colour, self.marker_coords, self.marker):
            marker.addChild(node)
        self.root.addChild(marker)

        sphere = coin.SoSeparator()
        unpickable = coin.SoPickStyle()
        unpickable.style = coin.SoPickStyle.UNPICKABLE
        self.material = coin.SoMaterial()
        self.material.diffuseColor = SPHERE_COLOUR
        self.material.emissiveColor = tuple(0.3 * c for c in SPHERE_COLOUR)
        self.material.transparency = SPHERE_TRANSPARENCY
        complexity = coin.SoComplexity()
        complexity.value = 0.7
        self.sphere = coin.SoSphere()
        for node in (unpickable, self.material, complexity, self.sphere):
            sphere.addChild(node)
        self.root.addChild(sphere)
        vobj.addDisplayMode(self.root, DISPLAY_MODE)
        self.update()

    def update(self):
        """Move the sphere to Center and size it to the zone's radius."""
        obj = self.Object
        centre = obj.Center
        self.translation.translation.setValue(float(centre.x), float(centre.y), float(centre.z))
        self.sphere.radius = max(fine_zone.shown_radius(obj), 1e-3)

    # -- FreeCAD view provider interface --------------------------------------------------------
    def getDisplayModes(self, vobj):
        return [DISPLAY_MODE]

    def getDefaultDisplayMode(self):
        return DISPLAY_MODE

    def setDisplayMode(self, mode):
        return mode

    def updateData(self, obj, prop):
        if prop in ("Center", "Size", "Radius", "UseThickness") and hasattr(self, "sphere"):
            self.update()

    def getIcon(self):
        return resources.icon("ShipMesh_FineZone")

    def setEdit(self, vobj, mode=0):
        """The zone's task panel (edit mode 0); FreeCAD's own for the others (Transform)."""
        if mode != 0:
            return None
        from . import task_fine_zone

        return task_fine_zone.open_panel([vobj.Object]) is not None

    def unsetEdit(self, vobj, mode=0):
        if mode != 0:
            return None
        FreeCADGui.Control.closeDialog()
        return True

    def doubleClicked(self, vobj):
        guidoc = FreeCADGui.getDocument(vobj.Object.Document.Name)
        if guidoc.getInEdit() is None and not FreeCADGui.Control.activeDialog():
            guidoc.setEdit(vobj.Object.Name)
        else:
            FreeCAD.Console.PrintWarning("ShipMesh: close the open task dialog first\n")
        return True

