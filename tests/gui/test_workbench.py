"""The workbench loads in a real FreeCAD GUI: commands, toolbar, menu, icons, preferences."""

import os

import FreeCAD
import FreeCADGui

from conftest import assert_not_blank
from conftest import process_events
from conftest import screenshot
from freecad_shipmesh.gui import commands
from freecad_shipmesh.gui import resources
from freecad_shipmesh.gui.qt import QtGui
from freecad_shipmesh.gui.qt import QtWidgets

COMMAND_NAMES = [cls.name for cls in commands.COMMANDS]


def test_workbench_is_listed():
    assert "ShipMeshWorkbench" in FreeCADGui.listWorkbenches()
    wb = FreeCADGui.listWorkbenches()["ShipMeshWorkbench"]
    assert wb.MenuText == "ShipMesh"
    assert os.path.isfile(wb.Icon)


def test_workbench_activates_and_registers_commands(workbench):
    assert workbench.name() == "ShipMeshWorkbench"
    known = set(FreeCADGui.listCommands())
    assert set(COMMAND_NAMES) <= known
    for name in COMMAND_NAMES:
        res = FreeCADGui.Command.get(name).getInfo()
        assert res["pixmap"].endswith(".svg") and os.path.isfile(res["pixmap"]), name
        assert res["menuText"], name


def _actions(widget):
    return {a.objectName() for a in widget.actions()} | {a.text() for a in widget.actions()}


def test_toolbar_and_menu_hold_the_commands(workbench):
    mw = FreeCADGui.getMainWindow()
    bars = [t for t in mw.findChildren(QtWidgets.QToolBar) if t.objectName() == "ShipMesh"]
    assert bars, "no ShipMesh toolbar"
    in_bar = _actions(bars[0])
    menus = [m for m in mw.menuBar().findChildren(QtWidgets.QMenu) if m.title() == "&ShipMesh"]
    assert menus, "no ShipMesh menu"
    in_menu = _actions(menus[0])
    for name in commands.TOOLBAR:
        text = FreeCADGui.Command.get(name).getInfo()["menuText"]
        assert name in in_bar or text in in_bar, name
    for name in [n for n in commands.MENU if n != "Separator"]:
        text = FreeCADGui.Command.get(name).getInfo()["menuText"]
        assert name in in_menu or text in in_menu, name


def test_icons_render():
    for name in sorted(os.listdir(resources.ICONS)):
        icon = QtGui.QIcon(os.path.join(resources.ICONS, name))
        pixmap = icon.pixmap(64, 64)
        assert not pixmap.isNull(), name
        colours = set()
        image = pixmap.toImage()
        for y in range(0, 64, 4):
            for x in range(0, 64, 4):
                colours.add(image.pixel(x, y))
        assert len(colours) > 2, name


def test_ui_files_load():
    for name in ("TaskMesh", "TaskPlateProperties", "Preferences"):
        form = FreeCADGui.PySideUic.loadUi(resources.ui(name))
        assert form is not None, name
    form = FreeCADGui.PySideUic.loadUi(resources.ui("TaskMesh"))
    for widget in ("progress", "te_log", "tw_defects", "pb_cancel", "sb_tolerance",
                   "sb_min_size", "sb_max_size", "cb_algorithm", "cb_recombination",
                   "ck_transfinite", "ck_snap_strips", "ck_opening_rings", "ck_graded_sizes",
                   "sb_smoothing"):
        assert getattr(form, widget, None) is not None, widget


def test_screenshot_of_the_3d_view_is_not_blank(new_doc):
    import Part

    plate = new_doc.addObject("Part::Feature", "Deck")
    plate.Shape = Part.makePlane(2000, 1000)
    new_doc.recompute()
    FreeCADGui.ActiveDocument.ActiveView.viewIsometric()
    process_events(0.2)
    assert_not_blank(screenshot("workbench_3d_view"))


def test_preferences_defaults_match_mesh_options():
    from freecad_shipmesh.core.options import MeshOptions
    from freecad_shipmesh.gui import preferences

    params = FreeCAD.ParamGet(preferences.PARAM_PATH)
    for name in ("Tolerance", "MinSize", "MaxSize", "DegenerateAngle", "DegenerateRatio"):
        params.RemFloat(name)
    opts = preferences.mesh_defaults()
    default = MeshOptions()
    assert opts.tolerance is default.tolerance is None
    assert opts.min_size is None and opts.max_size is None
    assert opts.degenerate_angle == default.degenerate_angle
    assert opts.degenerate_ratio == default.degenerate_ratio
    params.SetFloat("MinSize", 125.0)
    try:
        assert preferences.mesh_defaults().min_size == 125.0
    finally:
        params.RemFloat("MinSize")
