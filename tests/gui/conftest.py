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
    from PySide import QtGui

    end = time.monotonic() + seconds
    while True:
        QtGui.QApplication.processEvents()
        if time.monotonic() >= end:
            return
        time.sleep(0.01)


def wait_for(predicate, timeout, step=0.02):
    """Process events until predicate() is true; returns its last value."""
    from PySide import QtGui

    end = time.monotonic() + timeout
    while True:
        QtGui.QApplication.processEvents()
        value = predicate()
        if value or time.monotonic() > end:
            return value
        time.sleep(step)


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


def image_stats(path, step=5):
    """(distinct colours, share of non-white pixels) of a sample of the image's pixels."""
    from PySide import QtGui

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
