"""The GUI route's time on a designer-drawn model (issue 16: at most 0.5 s over the headless
route; issue 13: the designer G1 under 3 s), beside the headless run of the same input.

Run under the GUI, from the repository:

    QTWEBENGINE_DISABLE_SANDBOX=1 xvfb-run -a freecad benchmarks/gui_route.py

It draws G1 as a designer does (tests/app/designer_models.py; needs ../shared/reference), saves
it, then RUNS times (SHIPMESH_BENCH_RUNS, default 3) alternates: the Mesh for class panel on the
whole document, from Mesh to the coloured result, and `bin/shipmesh mesh` on the JSON the panel
exports, as a process of its own. It prints one line a run and writes them to
build/bench/gui_route.txt, since FreeCAD's GUI keeps stdout to itself.
"""

import os
import pathlib
import resource
import subprocess
import sys
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "tests", "app"))

import FreeCAD  # noqa: E402
import FreeCADGui  # noqa: E402

from freecad_shipmesh.core import formats  # noqa: E402
from freecad_shipmesh.gui import task_mesh  # noqa: E402
from freecad_shipmesh.gui.qt import QtCore  # noqa: E402

REFERENCE = os.path.join(ROOT, os.pardir, "shared", "reference", "GeometryData1.json")
OUT = os.path.join(ROOT, "build", "bench")


def _pump(seconds):
    """Let Qt run for `seconds`, idle between events as its own loop is (a busy loop here
    would take the CPU the worker needs: +0.7 s on its 3.3 s)."""
    loop = QtCore.QEventLoop()
    QtCore.QTimer.singleShot(int(seconds * 1000), loop.quit)
    loop.exec_()


def _until_done(panel, limit=300.0):
    """Run Qt's loop until the panel's run ends (checked every 20 ms, idle between)."""
    loop = QtCore.QEventLoop()
    timer = QtCore.QTimer()
    timer.timeout.connect(lambda: loop.quit() if not panel.is_running() else None)
    timer.start(20)
    QtCore.QTimer.singleShot(int(limit * 1000), loop.quit)
    loop.exec_()
    timer.stop()


def _gui_run(doc):
    """(click to coloured result, the worker's own time, the GUI process's CPU seconds over
    that time) of one Mesh for class run."""
    panel = task_mesh.open_panel(doc)
    _pump(0.5)
    started, cpu = time.monotonic(), _cpu()
    panel.start()
    _until_done(panel)
    total, worker = time.monotonic() - started, panel.run.elapsed()
    cpu = _cpu() - cpu
    FreeCADGui.Control.closeDialog()
    _pump(0.5)
    return total, worker, cpu


def _cpu():
    """CPU seconds (user + system) of this process, the GUI's, its children left out."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _headless_run(json_path, folder):
    started = time.monotonic()
    subprocess.run(["/usr/bin/python3", "-I", os.path.join(ROOT, "bin", "shipmesh"),
                    "mesh", json_path, "-o", folder, "--progress-format", "json"],
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    return time.monotonic() - started


def main():
    import designer_models
    from freecad_shipmesh.app import shapes

    os.makedirs(OUT, exist_ok=True)
    lines = []
    with tempfile.TemporaryDirectory(prefix="shipmesh-gui-route-") as tmp:
        path, _ = designer_models.save(designer_models.draw(formats.load(REFERENCE)),
                                       pathlib.Path(tmp), "g1")
        doc = FreeCAD.openDocument(path)
        _pump(1.0)
        FreeCADGui.activateWorkbench("ShipMeshWorkbench")
        json_path = os.path.join(tmp, "g1.json")
        formats.dump(shapes.dictionary_from_document(doc, warnings=[]), json_path)
        for k in range(int(os.environ.get("SHIPMESH_BENCH_RUNS", "3"))):
            total, worker, cpu = _gui_run(doc)
            headless = _headless_run(json_path, os.path.join(tmp, "out{}".format(k)))
            lines.append("run {}: GUI {:.2f} s (its worker {:.2f} s, the GUI's own {:.2f} s, "
                         "the GUI process's CPU {:.2f} s); headless {:.2f} s; GUI over "
                         "headless {:+.2f} s".format(k + 1, total, worker, total - worker, cpu,
                                                     headless, total - headless))
    with open(os.path.join(OUT, "gui_route.txt"), "w", encoding="utf-8") as handle:
        handle.write("\n".join(lines) + "\n")
    for line in lines:
        FreeCAD.Console.PrintMessage(line + "\n")


try:
    main()
finally:
    FreeCADGui.getMainWindow().close()
