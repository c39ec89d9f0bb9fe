"""Mesh for class through the GUI: the task panel runs bin/shipmesh as a worker process.

The panel is driven programmatically (start, cancel) and the test waits with
QApplication.processEvents, as a user's FreeCAD would keep running meanwhile. The headless CLI on
the same input is the reference for every count.
"""

import hashlib
import json
import os
import subprocess
import time

import pytest

import FreeCAD
import FreeCADGui

from conftest import ROOT
from conftest import assert_not_blank
from conftest import process_events
from conftest import screenshot
from conftest import wait_for
from conftest import window_screenshot
from freecad_shipmesh.app import result as app_result
from freecad_shipmesh.gui import preferences
from freecad_shipmesh.gui.qt import QtCore
from freecad_shipmesh.gui import task_mesh

CLI = ROOT / "bin" / "shipmesh"
SAMPLE = dict(bays=2, girder_bays=1)  # about 3,000 elements: seconds, not a minute
RUN_TIMEOUT = 300

needs_cli = pytest.mark.skipif(not CLI.exists(), reason="bin/shipmesh is not there yet")


def _shape_fingerprint(shape):
    """Geometry only: display tessellation, which FreeCAD adds to shapes as it draws them,
    must not count as a change."""
    if shape is None or shape.isNull():
        return ""
    points = sorted(tuple(round(c, 9) for c in v.Point) for v in shape.Vertexes)
    box = shape.BoundBox
    data = (shape.ShapeType, len(shape.Faces), len(shape.Edges), points, round(shape.Area, 6),
            round(shape.Length, 6), (box.XMin, box.YMin, box.ZMin, box.XMax, box.YMax, box.ZMax),
            shape.Placement.toMatrix().A)
    return hashlib.sha1(repr(data).encode()).hexdigest()


def document_fingerprint(doc):
    """Object names, types, ShipMesh properties and a hash of every shape: equal means the
    document is unchanged."""
    items = []
    for obj in sorted(doc.Objects, key=lambda o: o.Name):
        props = tuple((p, str(getattr(obj, p))) for p in sorted(obj.PropertiesList)
                      if p.startswith("ShipMesh") or p in ("Label", "Placement"))
        items.append((obj.Name, obj.TypeId, props, _shape_fingerprint(getattr(obj, "Shape", None))))
    return items


def build_sample_document(doc, **parameters):
    from freecad_shipmesh.app import shapes
    from freecad_shipmesh.core import sample

    shapes.build_document(sample.build_sample(**(parameters or SAMPLE)), doc=doc)
    doc.recompute()
    FreeCADGui.ActiveDocument.ActiveView.viewIsometric()
    FreeCADGui.SendMsgToActiveView("ViewFit")
    return doc


def open_panel_by_command():
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.runCommand("ShipMesh_MeshForClass")
    process_events(0.1)
    panel = task_mesh.active_panel()
    assert panel is not None, "ShipMesh_MeshForClass opened no task panel"
    return panel


def close_panel(panel):
    if panel is not None and FreeCADGui.Control.activeDialog():
        panel.reject()
        FreeCADGui.Control.closeDialog()
    process_events(0.05)


def run_to_end(panel, timeout=RUN_TIMEOUT):
    assert panel.start(), panel.message
    assert wait_for(lambda: panel.outcome is not None, timeout), "the worker did not finish"
    return panel.outcome


def start_headless(source, workdir):
    """bin/shipmesh on an input file exported as the panel does, started now (alongside the
    panel's worker, so both read the same code even while the working tree changes)."""
    out = os.path.join(workdir, "headless")
    proc = subprocess.Popen([task_mesh.python_executable(), str(CLI), "mesh", source, "-o", out],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    return proc, out


def headless_report(started):
    proc, out = started
    _, err = proc.communicate(timeout=RUN_TIMEOUT)
    assert proc.returncode == 0, err.decode(errors="replace")[-2000:]
    with open(os.path.join(out, "report.json")) as handle:
        return json.load(handle)


def red_faces(obj):
    return obj.ViewObject.Proxy.count_faces(preferences.color("ColorNonConforming"))


@pytest.fixture(scope="module")
def meshed(workbench, tmp_path_factory):
    """The sample meshed once through the command and the panel; shared by the tests below."""
    os.environ.pop(task_mesh.WORKER_ENV, None)
    if not CLI.exists():
        pytest.skip("bin/shipmesh is not there yet")
    doc = build_sample_document(FreeCAD.newDocument("ShipMeshSample"))
    before = document_fingerprint(doc)
    workdir = tmp_path_factory.mktemp("headless")
    source = str(workdir / "input.json")
    task_mesh.export_input([doc], source, [])  # what the panel hands its worker
    panel = open_panel_by_command()
    assert panel.whole_document
    progress_seen = []
    panel.form.progress.valueChanged.connect(progress_seen.append)
    headless = start_headless(source, str(workdir))
    ticks = []  # a 20 ms timer: while the worker runs, the event loop must keep turning
    timer = QtCore.QTimer()
    timer.timeout.connect(lambda: ticks.append((time.monotonic(), panel.is_running())))
    timer.start(20)
    started = time.monotonic()
    outcome = run_to_end(panel)
    elapsed = time.monotonic() - started
    timer.stop()
    assert outcome == "ok", panel.message
    again = str(workdir / "again.json")
    task_mesh.export_input([doc], again, [])
    with open(source) as first, open(again) as second:
        assert first.read() == second.read(), "meshing changed what the document exports"
    meshed_state = {"doc": doc, "panel": panel, "result": panel.result, "before": before,
                    "progress": progress_seen, "elapsed": elapsed, "ticks": ticks,
                    "report": headless_report(headless), "workdir": workdir}
    yield meshed_state
    close_panel(panel)
    if task_mesh._alive(meshed_state["doc"]):
        FreeCAD.closeDocument(meshed_state["doc"].Name)


@needs_cli
def test_result_counts_equal_the_headless_run(meshed):
    """Exact against the worker's own report (the headless run the panel made) and against a
    second headless run on the same input: Gmsh meshes in a fresh process of its own, where
    the same input gives the same mesh (core/gmsh_process.py)."""
    obj, report, other = meshed["result"], app_result.report(meshed["result"]), meshed["report"]
    for key in ("elements", "quads", "triangles", "nodes", "beams", "lambda", "xi", "tau"):
        assert report[key] == other[key], key
    assert app_result.is_result(obj)
    assert meshed["doc"].getObject(obj.Name) is obj
    for prop, key in (("Elements", "elements"), ("Quads", "quads"), ("Triangles", "triangles"),
                      ("Nodes", "nodes"), ("Beams", "beams"),
                      ("NonConforming", "non_conforming"), ("Degenerate", "degenerate")):
        assert getattr(obj, prop) == report[key], prop
    assert obj.Lambda == pytest.approx(report["lambda"])
    assert obj.EtaBar == pytest.approx(report["eta_bar"])
    shell = app_result.mesh(obj)
    assert shell.n_shells == report["elements"]
    assert not obj.OutOfDate
    assert {o.Name for o in obj.Sources} == {o.Name for o in task_mesh._document_sources(
        meshed["doc"])}


@needs_cli
def test_progress_followed_the_real_stages(meshed):
    panel = meshed["panel"]
    stages = [line for line in panel.log_lines if line.startswith("[")]
    for stage in ("load", "refine", "mesh", "quality", "report", "done"):
        assert any(line.startswith("[{}]".format(stage)) for line in stages), stage
    values = meshed["progress"]
    assert len(set(values)) >= 4 and values == sorted(values) and values[-1] == 100
    assert panel.form.te_log.toPlainText().count("\n") >= 5


@needs_cli
def test_the_gui_stays_responsive_while_the_mesher_runs(meshed):
    during = [t for t, running in meshed["ticks"] if running]
    assert len(during) >= 10, "the worker ran too briefly to tell"
    gaps = [b - a for a, b in zip(during, during[1:])]
    print("event loop while meshing: {} ticks, longest gap {:.3f} s over {:.1f} s".format(
        len(during), max(gaps), during[-1] - during[0]))
    assert max(gaps) < 0.5


@needs_cli
def test_red_faces_are_the_non_conforming_elements(meshed):
    obj = meshed["result"]
    assert obj.ViewObject.ColorMode == "Conformity"
    assert red_faces(obj) == app_result.report(obj)["non_conforming"]
    vp = obj.ViewObject.Proxy
    assert vp.faces.coordIndex.getNum() == 5 * obj.Quads + 4 * obj.Triangles
    assert vp.beams.coordIndex.getNum() == 3 * obj.Beams
    FreeCADGui.ActiveDocument.ActiveView.viewIsometric()
    assert_not_blank(screenshot("mesh_for_class_conformity"))
    obj.ViewObject.ColorMode = "Eta"
    assert_not_blank(screenshot("mesh_for_class_eta"))
    obj.ViewObject.ColorMode = "Plate"
    assert_not_blank(screenshot("mesh_for_class_plate"))
    obj.ViewObject.ColorMode = "Conformity"
    assert red_faces(obj) == app_result.report(obj)["non_conforming"]


@needs_cli
def test_one_undo_removes_the_result(meshed):
    doc, obj = meshed["doc"], meshed["result"]
    name = obj.Name
    assert doc.UndoCount >= 1
    doc.undo()
    process_events(0.1)
    assert doc.getObject(name) is None
    assert document_fingerprint(doc) == meshed["before"]
    doc.redo()
    process_events(0.1)
    redone = doc.getObject(name)
    assert redone is not None and app_result.is_result(redone)
    meshed["result"] = meshed["panel"].result = redone


@needs_cli
def test_defect_list_zooms_and_selects(meshed):
    panel, obj = meshed["panel"], meshed["result"]
    listed = app_result.defects(obj)
    assert panel.form.tw_defects.rowCount() == len(listed) == len(app_result.report(obj)["defects"])
    if not listed:
        pytest.skip("the sample meshed without a defect")
    ranks = [d.get("rank") for d in listed]
    assert ranks == sorted(ranks)
    camera = FreeCADGui.ActiveDocument.ActiveView.getCameraNode()
    before = tuple(camera.position.getValue().getValue())
    panel.show_defect(0)
    process_events(0.1)
    after = tuple(camera.position.getValue().getValue())
    assert before != after
    selected = {o.Name for o in FreeCADGui.Selection.getSelection()}
    wanted = {o.Name for o, _ in app_result.source_objects_for_plates(obj, listed[0]["plates"])}
    assert wanted and selected == wanted
    assert obj.ViewObject.Proxy.focus_lines.coordIndex.getNum() > 0
    assert_not_blank(screenshot("mesh_for_class_defect_1", fit=False))
    if len(listed) > 1:
        FreeCADGui.runCommand("ShipMesh_NextDefect")
        process_events(0.1)
        assert panel.form.tw_defects.currentRow() == 1


@needs_cli
def test_colours_survive_save_and_reopen(meshed, tmp_path):
    doc, obj = meshed["doc"], meshed["result"]
    obj.ViewObject.ColorMode = "Plate"
    colours = obj.ViewObject.Proxy.face_rgb.copy()
    name = obj.Name
    path = str(tmp_path / "meshed_sample.FCStd")
    doc.saveAs(path)
    FreeCAD.closeDocument(doc.Name)
    process_events(0.1)
    doc = meshed["doc"] = FreeCAD.openDocument(path)
    obj = meshed["result"] = doc.getObject(name)
    assert app_result.is_result(obj)
    vp = obj.ViewObject.Proxy
    assert wait_for(lambda: len(vp.face_rgb) == len(colours), 10)
    assert obj.ViewObject.ColorMode == "Plate"
    assert (vp.face_rgb == colours).all()
    obj.ViewObject.ColorMode = "Conformity"
    assert red_faces(obj) == app_result.report(obj)["non_conforming"]
    assert obj.Elements == app_result.report(obj)["elements"]
    assert os.path.isfile(obj.ReportHtml) and os.path.isfile(obj.Mesh)
    assert not obj.OutOfDate
    FreeCADGui.ActiveDocument.ActiveView.viewIsometric()
    assert_not_blank(screenshot("mesh_for_class_reopened"))


@needs_cli
def test_source_change_marks_the_result_out_of_date(meshed):
    doc, obj = meshed["doc"], meshed["result"]
    source = obj.Sources[0]
    placement = source.Placement
    moved = FreeCAD.Placement(placement)
    moved.Base = placement.Base + FreeCAD.Vector(0, 0, 5)
    source.Placement = moved
    doc.recompute()
    assert obj.OutOfDate
    assert obj.ViewObject.Proxy.getIcon().endswith("ShipMesh_ResultOutOfDate.svg")


@needs_cli
def test_mesh_the_reference_g1_through_the_gui(workbench, clean_env):
    """A real model (reference G1, imported with the command's function): the panel's result
    agrees with its own report, and a screenshot shows it."""
    from freecad_shipmesh.gui import commands

    path = ROOT.parent / "shared" / "reference" / "GeometryData1.json"
    if not path.exists():
        pytest.skip("reference dictionaries not found at {}".format(path.parent))
    doc = commands.import_dictionary(str(path))
    panel = None
    try:
        panel = open_panel_by_command()
        assert run_to_end(panel) == "ok", panel.message
        obj = panel.result
        data = app_result.report(obj)
        assert obj.Elements == data["elements"] > 10000
        assert red_faces(obj) == data["non_conforming"]
        FreeCADGui.Selection.clearSelection()
        FreeCADGui.ActiveDocument.ActiveView.viewIsometric()
        assert_not_blank(screenshot("mesh_for_class_g1", 1400, 900))
        worst = max(range(len(app_result.defects(obj))),
                    key=lambda i: app_result.defects(obj)[i].get("degenerate", 0))
        panel.show_defect(worst)  # the cluster with the most degenerate triangles
        FreeCADGui.Selection.clearSelection()
        assert_not_blank(screenshot("mesh_for_class_g1_defect", 1400, 900, fit=False))
        assert_not_blank(window_screenshot("mesh_for_class_g1_window"))
    finally:
        close_panel(panel)
        FreeCAD.closeDocument(doc.Name)
