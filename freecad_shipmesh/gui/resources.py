"""Paths of the workbench's icons and .ui files, found from this package, not from FreeCAD.

The checkout linked into the Mod folder and an Addon Manager install share one layout
(``<Mod>/<any name>/resources``), so the package's own location is the only reliable anchor.
Import-light on purpose: InitGui.py imports it at FreeCAD start-up.
"""

import os

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
RESOURCES = os.path.join(ROOT, "resources")
ICONS = os.path.join(RESOURCES, "icons")
UI = os.path.join(RESOURCES, "ui")
WORKBENCH_ICON = os.path.join(ICONS, "ShipMesh_Workbench.svg")
CLI = os.path.join(ROOT, "bin", "shipmesh")


def icon(name):
    """Absolute path of resources/icons/<name>.svg."""
    return os.path.join(ICONS, name + ".svg")


def ui(name):
    """Absolute path of resources/ui/<name>.ui."""
    return os.path.join(UI, name + ".ui")
