"""GUI test fixtures. These tests run inside FreeCAD's GUI (tests/gui/run_gui_tests.py); a plain
pytest run skips the folder."""

import os
import pathlib
import time

import pytest

try:
    import FreeCAD
    import FreeCADGui

    GUI_UP = bool(FreeCAD.GuiUp)
except ImportError:
    GUI_UP = False

if not GUI_UP:
    collect_ignore_glob = ["test_*.py"]

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCREENSHOTS = ROOT / "build" / "screenshots"


def process_events(seconds=0.0):
    """Let Qt run (worker output, redraws) for about ``seconds``."""
    from freecad_shipmesh.gui.qt import QtWidgets

    end = time.monotonic() + seconds
    while True:
        QtWidgets.QApplication.processEvents()
        if time.monotonic() >= end:
            return
        time.sleep(0.01)


def wait_for(predicate, timeout, step=0.02):
    """Process events until predicate() is true; returns its last value."""
    from freecad_shipmesh.gui.qt import QtWidgets

    end = time.monotonic() + timeout
    while True:
        QtWidgets.QApplication.processEvents()
        value = predicate()
        if value or time.monotonic() > end:
            return value
        time.sleep(step)


def window_screenshot(name, panel_width=460):
    """Save the whole FreeCAD window (task panel, toolbars, 3D view) to build/screenshots/.

    QWidget.grab() leaves an OpenGL view blank, so the view's own saveImage is painted into its
    place. The combo view is widened first, so the task panel shows whole."""
    from freecad_shipmesh.gui.qt import QtCore
    from freecad_shipmesh.gui.qt import QtGui
    from freecad_shipmesh.gui.qt import QtWidgets

    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    mw = FreeCADGui.getMainWindow()
    docks = [d for d in mw.findChildren(QtWidgets.QDockWidget) if d.isVisible()
             and d.objectName() in ("Combo View", "Tasks", "Task panel")]
    if docks and hasattr(mw, "resizeDocks"):
        mw.resizeDocks(docks[:1], [panel_width], QtCore.Qt.Horizontal)
    process_events(0.3)
    shot = mw.grab()
    viewports = [w for w in mw.findChildren(QtWidgets.QWidget) if _is_viewport(w)]
    if viewports:
        target = max(viewports, key=lambda w: w.width() * w.height())
        image = SCREENSHOTS / (name + "_view.png")
        FreeCADGui.ActiveDocument.ActiveView.saveImage(str(image), target.width(),
                                                        target.height(), "White")
        painter = QtGui.QPainter(shot)
        painter.drawImage(target.mapTo(mw, QtCore.QPoint(0, 0)), QtGui.QImage(str(image)))
        painter.end()
        image.unlink()
    path = SCREENSHOTS / (name + ".png")
    assert shot.save(str(path))
    return path


def _is_viewport(widget):
    """A visible 3D view. A widget a closed panel left to Qt's deleteLater can still be listed
    by findChildren and be gone by the time it is asked (RuntimeError: already deleted)."""
    try:
        return widget.isVisible() and widget.metaObject().className() in (
            "QtGLWidget", "QuarterWidget", "SIM::Coin3D::Quarter::QuarterWidget",
            "Gui::View3DInventorViewer")
    except RuntimeError:
        return False


def process_gone(pid, timeout=2.0):
    """True once ``pid`` is dead: gone, or a zombie nobody reaped yet (an orphan whose new
    parent is slow to reap it is dead all the same)."""
    end = time.monotonic() + timeout
    while True:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        try:
            with open("/proc/{}/stat".format(pid)) as handle:
                if handle.read().rsplit(")", 1)[1].split()[0] in ("Z", "X"):
                    return True
        except (OSError, IndexError):
            return True
        if time.monotonic() > end:
            return False
        time.sleep(0.05)


def group_gone(pgid):
    """True when no live process is left in process group ``pgid``."""
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open("/proc/{}/stat".format(entry)) as handle:
                fields = handle.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] not in ("Z", "X"):
            return False
    return True


def screenshot(name, width=1200, height=800, fit=True):
    """Save the active 3D view to build/screenshots/<name>.png; returns the path."""
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    view = FreeCADGui.ActiveDocument.ActiveView
    if fit:
        view.fitAll()
    process_events(0.1)
    path = SCREENSHOTS / (name + ".png")
    view.saveImage(str(path), width, height, "White")
    return path


def view_image(name, orient):
    """The active 3D view turned by `orient` ("viewTop", "viewIsometric"), fitted, saved at its
    own size (so screen points are image points), checked not blank: (QImage, view)."""
    from freecad_shipmesh.gui.qt import QtGui

    view = FreeCADGui.ActiveDocument.ActiveView
    getattr(view, orient)()
    view.fitAll()
    process_events(0.2)
    width, height = view.getSize()
    path = screenshot(name, width, height, fit=False)
    assert_not_blank(path)
    return QtGui.QImage(str(path)), view


def pixel(image, view, point):
    """The image's (r, g, b) where ``point`` (mm) is drawn; the image is the view's size."""
    x, y = view.getPointOnScreen(*point)
    rgb = image.pixel(int(x), image.height() - 1 - int(y))
    return (rgb >> 16) & 255, (rgb >> 8) & 255, rgb & 255


def live_widgets(parent):
    """parent's child widgets, without the stale wrappers PySide2 now and then hands back for
    objects Qt has deleted ('Internal C++ object already deleted')."""
    from freecad_shipmesh.gui.qt import QtWidgets

    out = []
    for widget in parent.findChildren(QtWidgets.QWidget):
        try:
            widget.objectName()
        except RuntimeError:
            continue
        out.append(widget)
    return out


def image_stats(path, step=5):
    """(distinct colours, share of non-white pixels) of a sample of the image's pixels."""
    from freecad_shipmesh.gui.qt import QtGui

    image = QtGui.QImage(str(path))
    assert not image.isNull(), path
    found, ink, total = set(), 0, 0
    for y in range(0, image.height(), step):
        for x in range(0, image.width(), step):
            rgb = image.pixel(x, y) & 0xFFFFFF
            found.add(rgb)
            ink += rgb != 0xFFFFFF
            total += 1
    return len(found), ink / max(total, 1)


def assert_not_blank(path):
    colours, ink = image_stats(path)
    assert path.exists() and path.stat().st_size > 1000, path
    assert colours >= 2 and ink > 0.03, "{} looks blank: {} colours, {:.1%} ink".format(
        path, colours, ink)


@pytest.fixture(scope="session")
def workbench():
    """The ShipMesh workbench, activated."""
    FreeCADGui.activateWorkbench("ShipMeshWorkbench")
    process_events(0.2)
    return FreeCADGui.activeWorkbench()


@pytest.fixture
def new_doc(workbench):
    """A fresh document, closed (without saving) after the test."""
    doc = FreeCAD.newDocument("ShipMeshTest")
    FreeCADGui.ActiveDocument.ActiveView.viewIsometric()
    yield doc
    if FreeCADGui.Control.activeDialog():
        FreeCADGui.Control.closeDialog()
    if doc.Name in FreeCAD.listDocuments():
        FreeCAD.closeDocument(doc.Name)
    process_events(0.05)


@pytest.fixture
def clean_env(monkeypatch):
    """No worker hook leaking from the environment into a test."""
    monkeypatch.delenv("SHIPMESH_WORKER_COMMAND", raising=False)
    return monkeypatch


def environment_note():
    return "FreeCAD {} on {}".format(".".join(FreeCAD.Version()[:3]), os.uname().sysname)


def synthetic_run(outdir, nx=30, ny=20, plates=6, size=100.0, seed=1):
    """A run's output folder (mesh.npz, report.json, report.html) for a jittered grid of quads
    with some triangles and one degenerate sliver, without running the mesher."""
    import json

    import numpy as np

    from freecad_shipmesh.core import quality
    from freecad_shipmesh.core.mesh import ShellMesh

    rng = np.random.default_rng(seed)
    xs, ys = np.meshgrid(np.arange(nx + 1) * size, np.arange(ny + 1) * size, indexing="ij")
    nodes = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], axis=1)
    inner = ((xs.ravel() > 0) & (xs.ravel() < nx * size) & (ys.ravel() > 0)
             & (ys.ravel() < ny * size))
    nodes[inner, :2] += rng.normal(0.0, 0.12 * size, (int(inner.sum()), 2))
    idx = np.arange((nx + 1) * (ny + 1)).reshape(nx + 1, ny + 1)
    quads = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]],
                     axis=2).reshape(-1, 4)
    split, quads = quads[:10], quads[10:]
    tris = np.concatenate([split[:, [0, 1, 2]], split[:, [0, 2, 3]]])
    a, b = quads[len(quads) // 2, :2]  # a sliver on the edge of a quad in the middle
    nodes = np.vstack([nodes, 0.5 * (nodes[a] + nodes[b]) + [0.0, 0.02 * size, 0.0]])
    tris = np.vstack([tris, [a, b, len(nodes) - 1]])
    beams = np.stack([idx[:-1, ny // 2], idx[1:, ny // 2]], axis=1)
    shell = ShellMesh(
        nodes=nodes, quads=quads, triangles=tris, beams=beams,
        quad_plate=np.arange(len(quads)) * plates // len(quads),
        triangle_plate=np.zeros(len(tris), dtype=int), beam_rod=np.zeros(len(beams), dtype=int),
        plate_ids=["P{}".format(i + 1) for i in range(plates)], plate_kind=["plate"] * plates,
        plate_thickness=np.full(plates, 10.0), rod_ids=["R1"], rod_kind=["stiffener"])
    os.makedirs(outdir, exist_ok=True)
    shell.save_npz(os.path.join(outdir, "mesh.npz"))
    summary = quality.summary(shell)
    with open(os.path.join(outdir, "report.json"), "w") as handle:
        json.dump(summary, handle)
    with open(os.path.join(outdir, "report.html"), "w") as handle:
        handle.write("<html><body><h1>synthetic</h1></body></html>")
    return shell, summary
