"""The Mesh for class panel at FreeCAD's default window and Combo View width (264 px): nothing
is cut off on the right (long rows put their field under the label), and after a run the task
view scrolls to the defect table."""

import FreeCADGui

from conftest import live_widgets
from conftest import process_events
from conftest import window_screenshot
from freecad_shipmesh.gui.qt import QtCore
from freecad_shipmesh.gui.qt import QtWidgets
from test_mesh_for_class import build_sample_document
from test_mesh_for_class import close_panel
from test_mesh_for_class import open_panel_by_command

COMBO_VIEW_WIDTH = 264  # FreeCAD's default


def _combo_view():
    mw = FreeCADGui.getMainWindow()
    return next(d for d in mw.findChildren(QtWidgets.QDockWidget)
                if d.isVisible() and d.objectName() in ("Combo View", "Tasks", "Task panel"))


def test_mesh_panel_fits_the_default_combo_view(new_doc):
    build_sample_document(new_doc)
    panel = open_panel_by_command()
    try:
        FreeCADGui.getMainWindow().resize(1228, 983)  # FreeCAD's default window
        dock = _combo_view()
        FreeCADGui.getMainWindow().resizeDocks([dock], [COMBO_VIEW_WIDTH], QtCore.Qt.Horizontal)
        process_events(0.3)
        window_screenshot("mesh_panel_264", panel_width=COMBO_VIEW_WIDTH)
        form = panel.form
        right = dock.mapToGlobal(QtCore.QPoint(dock.width(), 0)).x()
        cut = []
        for widget in live_widgets(form):
            if widget.isVisible() and widget.parent() is not None:
                edge = widget.mapToGlobal(QtCore.QPoint(widget.width(), 0)).x()
                if edge > right:
                    cut.append((widget.objectName(), edge - right))
        assert not cut, "cut off on the right by px: {}".format(cut)
        area = panel.show_defects()
        process_events(0.2)
        top = form.gb_defects.mapTo(area.viewport(), QtCore.QPoint(0, 0)).y()
        assert 0 <= top < area.viewport().height() - 100, (top, area.viewport().height())
        window_screenshot("mesh_panel_264_defects", panel_width=COMBO_VIEW_WIDTH)
    finally:
        close_panel(panel)
