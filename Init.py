# ShipMesh workbench: application start-up (exec'd by FreeCAD, GUI or not).
#
# Nothing to register for the App side: the result object's module
# (freecad_shipmesh.app.result) is imported by FreeCAD when a document that holds one is opened,
# and the headless run is bin/shipmesh. Kept empty so freecadcmd starts as fast as before.
