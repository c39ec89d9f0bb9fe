# Executed by FreeCAD (``freecad gui_runner.py``), not imported: runs pytest on tests/gui once
# the GUI is up, inside the GUI process, then quits FreeCAD. Driven by run_gui_tests.py through
# the SHIPMESH_ROOT, SHIPMESH_GUI_ARGS, SHIPMESH_GUI_LOG and SHIPMESH_GUI_RESULT variables.

import json
import os
import sys
import traceback

import FreeCAD
import FreeCADGui
from PySide import QtCore


def _run_pytest():
    root = os.environ["SHIPMESH_ROOT"]
    args = json.loads(os.environ.get("SHIPMESH_GUI_ARGS", "[]"))
    code = 3
    with open(os.environ["SHIPMESH_GUI_LOG"], "w", buffering=1) as log:
        saved = sys.stdout, sys.stderr
        sys.stdout = sys.stderr = log
        try:
            os.chdir(root)
            if root not in sys.path:
                sys.path.insert(0, root)
            import pytest

            import freecad_shipmesh

            loaded = os.path.realpath(os.path.dirname(os.path.dirname(freecad_shipmesh.__file__)))
            if loaded != os.path.realpath(root):
                raise RuntimeError("FreeCAD loaded the workbench from {}, not {}".format(
                    loaded, root))

            code = int(pytest.main(["-p", "no:cacheprovider", "-o", "console_output_style=classic",
                                    "--rootdir", root, os.path.join(root, "tests", "gui")]
                                   + args))
        except BaseException:  # noqa: B036 - whatever happens, FreeCAD must report and quit
            traceback.print_exc(file=log)
        finally:
            sys.stdout, sys.stderr = saved
    return code


def _quit(code):
    with open(os.environ["SHIPMESH_GUI_RESULT"], "w") as handle:
        json.dump({"exit": code}, handle)
    for name in list(FreeCAD.listDocuments()):
        FreeCAD.closeDocument(name)
    # FreeCAD's own shutdown may ask or hang under Xvfb; the result is written, so leave hard.
    QtCore.QTimer.singleShot(200, lambda: os._exit(code))
    QtCore.QCoreApplication.instance().quit()


def _main():
    FreeCADGui.getMainWindow().resize(1500, 950)
    _quit(_run_pytest())


QtCore.QTimer.singleShot(1500, _main)
