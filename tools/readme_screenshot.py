"""Regenerate the README's screenshot as a user makes it: `make demo`'s sample.FCStd opened in
FreeCAD, the Mesh for class panel run on the whole document, the coloured result saved from the
3D view (isometric, fitted, 1600 x 1200: at 1200 x 900 the 10,000 elements fall under the
view provider's EDGE_MIN_PIXELS and their edges hide). Run under the GUI, from the repository, after
`make demo`:

    QTWEBENGINE_DISABLE_SANDBOX=1 xvfb-run -a -s "-screen 0 1600x1200x24" \\
        freecad tools/readme_screenshot.py

It writes what the panel said at the end to build/screenshot.txt (FreeCAD's GUI keeps stdout).
"""

import os
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir))
sys.path.insert(0, ROOT)

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402

from freecad_shipmesh.gui import task_mesh  # noqa: E402
from freecad_shipmesh.gui.qt import QtCore  # noqa: E402

SAMPLE = os.path.join(ROOT, "build", "demo", "sample.FCStd")
IMAGE = os.path.join(ROOT, "resources", "screenshots", "sample_mesh_for_class.png")


def _pump(seconds):
    loop = QtCore.QEventLoop()
    QtCore.QTimer.singleShot(int(seconds * 1000), loop.quit)
    loop.exec_()


def main():
    if not os.path.exists(SAMPLE):
        raise SystemExit("run `make demo` first: {} is missing".format(SAMPLE))
    doc = FreeCAD.openDocument(SAMPLE)
    _pump(1.0)
    FreeCADGui.activateWorkbench("ShipMeshWorkbench")
    panel = task_mesh.open_panel(doc)
    _pump(0.5)
    panel.start()
    for _ in range(3000):  # 300 s at most
        if not panel.is_running():
            break
        _pump(0.1)
    stage, message = panel.form.l_stage.text(), panel.form.l_message.text()
    _pump(1.0)  # the result's drawing (element edges included) follows the run's end
    view = FreeCADGui.ActiveDocument.ActiveView
    view.viewIsometric()
    view.fitAll()
    _pump(0.5)
    view.saveImage(IMAGE, 1600, 1200, "White")
    FreeCADGui.Control.closeDialog()
    with open(os.path.join(ROOT, "build", "screenshot.txt"), "w", encoding="utf-8") as handle:
        handle.write("{} written; the panel said: {} {}\n".format(IMAGE, stage, message))


try:
    main()
finally:
    FreeCADGui.getMainWindow().close()
