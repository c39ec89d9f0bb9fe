# ShipMesh workbench: GUI start-up.
#
# FreeCAD exec's this file (there is no __file__) for every GUI start, whether the workbench is
# used or not, so it only declares the workbench; commands, Qt panels and numpy load in
# Initialize(), on first activation.

import FreeCAD
import FreeCADGui


class ShipMeshWorkbench(FreeCADGui.Workbench):
    """Ship structure to a class-compliant quad shell mesh, and the elements left to idealise."""

    MenuText = "ShipMesh"
    ToolTip = "Mesh ship structures for classification (quad-dominant shell mesh with Gmsh)"

    def __init__(self):
        from freecad_shipmesh.gui import resources

        self.__class__.Icon = resources.WORKBENCH_ICON

    def Initialize(self):
        from freecad_shipmesh.gui import commands

        commands.register()
        self.appendToolbar("ShipMesh", commands.TOOLBAR)
        self.appendMenu("&ShipMesh", commands.MENU)

    def Activated(self):
        pass

    def Deactivated(self):
        pass

    def ContextMenu(self, recipient):
        from freecad_shipmesh.gui import commands

        self.appendContextMenu("ShipMesh", commands.context_commands())

    def GetClassName(self):
        return "Gui::PythonWorkbench"


def _register_preferences():
    """The preferences page is there from start-up, before the workbench is first activated."""
    from freecad_shipmesh.gui import resources

    FreeCADGui.addIconPath(resources.ICONS)
    FreeCADGui.addPreferencePage(resources.ui("Preferences"), "ShipMesh")


try:
    _register_preferences()
except Exception as exc:  # a broken install must not stop FreeCAD from starting
    FreeCAD.Console.PrintWarning("ShipMesh: preferences page not registered: {}\n".format(exc))
FreeCADGui.addWorkbench(ShipMeshWorkbench())
