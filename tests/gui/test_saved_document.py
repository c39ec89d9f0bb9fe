"""A document written by the headless route (as `make demo` writes sample.FCStd), opened in a
FreeCAD of its own and meshed from the panel: the route a new user takes first. This suite's
session holds Python wrappers of its own that hid a stale-wrapper crash on that route (the panel
died in its last step with 'Internal C++ object already deleted' before showing 'Done': fixed in
1074b2e, which this test fails without), so the run here is a fresh FreeCAD process."""

import json
import os
import pathlib
import shutil
import subprocess
import textwrap

import pytest

# Written into the fresh FreeCAD: opens the document, runs the mesh panel on it to the end and
# writes what the panel shows (or the traceback) to SHIPMESH_OPEN_RESULT, then leaves.
OPEN_AND_MESH = textwrap.dedent("""\
    import json, os, traceback
    import FreeCAD, FreeCADGui
    from PySide import QtCore

    def pump(seconds):
        loop = QtCore.QEventLoop()
        QtCore.QTimer.singleShot(int(seconds * 1000), loop.quit)
        loop.exec_()

    def main():
        result = {"stage": None, "error": None}
        try:
            from freecad_shipmesh.gui import task_mesh
            doc = FreeCAD.openDocument(os.environ["SHIPMESH_OPEN_DOC"])
            FreeCADGui.activateWorkbench("ShipMeshWorkbench")
            panel = task_mesh.open_panel(doc)
            pump(0.5)
            panel.start()
            loop, timer = QtCore.QEventLoop(), QtCore.QTimer()
            timer.timeout.connect(lambda: None if panel.is_running() else loop.quit())
            timer.start(50)
            loop.exec_()
            timer.stop()
            pump(0.5)
            result["stage"] = panel.form.l_stage.text()
            result["elements"] = panel.result.Elements if panel.result else None
        except Exception:
            result["error"] = traceback.format_exc()
        with open(os.environ["SHIPMESH_OPEN_RESULT"], "w") as handle:
            json.dump(result, handle)
        QtCore.QTimer.singleShot(200, lambda: os._exit(0))

    QtCore.QTimer.singleShot(1000, main)
    """)

# Written by freecadcmd: the bundled sample as a document, saved without a GUI.
SAVE_SAMPLE = textwrap.dedent("""\
    import os, sys
    sys.path.insert(0, os.environ["SHIPMESH_ROOT"])
    import FreeCAD
    from freecad_shipmesh.app import shapes
    from freecad_shipmesh.core import sample
    doc = FreeCAD.newDocument("ShipMeshSample")
    shapes.build_document(sample.sample_for_elements(3000), doc)
    doc.saveAs(os.environ["SHIPMESH_OPEN_DOC"])
    """)


def _tool(*names):
    for name in names:
        found = shutil.which(name)
        if found:
            return found
    pytest.skip("none of {} on PATH".format(", ".join(names)))


def test_a_saved_document_meshes_from_the_panel_in_a_fresh_freecad(tmp_path):
    root = pathlib.Path(os.environ.get("SHIPMESH_ROOT", pathlib.Path(__file__).parents[2]))
    home = tmp_path / "home"
    (home / "Mod").mkdir(parents=True)
    (home / "Mod" / "freecad-shipmesh").symlink_to(root.resolve(), target_is_directory=True)
    env = dict(os.environ, FREECAD_USER_HOME=str(home), SHIPMESH_ROOT=str(root),
               SHIPMESH_OPEN_DOC=str(tmp_path / "sample.FCStd"),
               SHIPMESH_OPEN_RESULT=str(tmp_path / "result.json"),
               QTWEBENGINE_DISABLE_SANDBOX="1")
    (tmp_path / "save_sample.py").write_text(SAVE_SAMPLE)
    (tmp_path / "open_and_mesh.py").write_text(OPEN_AND_MESH)
    saved = subprocess.run([_tool("freecadcmd", "FreeCADCmd"), str(tmp_path / "save_sample.py")],
                           env=env, capture_output=True, text=True, timeout=300)
    assert (tmp_path / "sample.FCStd").exists(), saved.stdout[-2000:] + saved.stderr[-2000:]
    gui = subprocess.run([_tool("xvfb-run"), "-a", "-s", "-screen 0 1400x900x24",
                          _tool("freecad", "FreeCAD"), str(tmp_path / "open_and_mesh.py")],
                         env=env, capture_output=True, text=True, timeout=600)
    assert (tmp_path / "result.json").exists(), gui.stdout[-3000:] + gui.stderr[-3000:]
    result = json.loads((tmp_path / "result.json").read_text())
    assert result["error"] is None, result["error"]
    assert result["stage"].startswith("Done"), result
    assert result["elements"] and result["elements"] > 500, result
    assert "already deleted" not in gui.stdout + gui.stderr, (gui.stdout + gui.stderr)[-3000:]
