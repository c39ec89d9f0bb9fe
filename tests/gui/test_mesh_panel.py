"""The Mesh for class panel with stand-in workers: cancel, a crashing or hanging mesher, bad
input, nothing to mesh (each must leave FreeCAD running and the document unchanged, and say why),
re-meshing, the selection as input.

The stand-ins are tests/gui/fake_worker.py, run through task_mesh's documented
SHIPMESH_WORKER_COMMAND hook; test_mesh_for_class.py runs the real mesher.
"""

import pathlib
import time

import pytest

import FreeCAD
import FreeCADGui

from conftest import group_gone
from conftest import process_gone
from conftest import wait_for
from freecad_shipmesh.app import result as app_result
from freecad_shipmesh.gui import task_mesh
from test_mesh_for_class import build_sample_document
from test_mesh_for_class import close_panel
from test_mesh_for_class import document_fingerprint
from test_mesh_for_class import needs_cli
from test_mesh_for_class import open_panel_by_command
from test_mesh_for_class import run_to_end

FAKE = pathlib.Path(__file__).with_name("fake_worker.py")


@pytest.fixture
def sample_doc(new_doc):
    return build_sample_document(new_doc)


def _fake(monkeypatch, mode):
    """Make the panel run fake_worker.py in ``mode`` through the documented test hook."""
    monkeypatch.setenv(task_mesh.WORKER_ENV, "{} {} {}".format(
        task_mesh.python_executable(), FAKE, mode))


def _assert_unchanged_and_alive(doc, before):
    assert document_fingerprint(doc) == before
    assert not app_result.find_results(doc)
    assert FreeCADGui.getMainWindow().isVisible()
    probe = FreeCAD.newDocument("AliveProbe")  # FreeCAD still works
    FreeCAD.closeDocument(probe.Name)


def test_cancel_stops_the_worker_within_a_second(sample_doc, monkeypatch):
    _fake(monkeypatch, "slow")
    before = document_fingerprint(sample_doc)
    panel = open_panel_by_command()
    try:
        assert panel.start()
        assert wait_for(lambda: panel.form.progress.value() > 0, 30), panel.log_lines
        assert panel.form.pb_cancel.isEnabled() and not panel.form.pb_mesh.isEnabled()
        pid = panel.run.pid or panel.run._process_id()
        started = time.monotonic()
        panel.form.pb_cancel.click()
        took = time.monotonic() - started
        assert wait_for(lambda: panel.outcome is not None, 2)
        assert took < 1.0, took
        assert panel.outcome == "cancelled"
        assert process_gone(pid)
        assert "unchanged" in panel.form.l_message.text()
        assert panel.form.pb_mesh.isEnabled()
        _assert_unchanged_and_alive(sample_doc, before)
    finally:
        close_panel(panel)


@needs_cli
def test_cancel_a_real_run(sample_doc, clean_env):
    before = document_fingerprint(sample_doc)
    panel = open_panel_by_command()
    try:
        assert panel.start()
        assert wait_for(lambda: any(line.startswith(("[refine]", "[mesh]"))
                                    for line in panel.log_lines), 60), panel.log_lines
        pid = panel.run.pid or panel.run._process_id()
        started = time.monotonic()
        panel.cancel()
        assert time.monotonic() - started < 1.0
        assert wait_for(lambda: panel.outcome is not None, 2)
        assert panel.outcome == "cancelled"
        assert group_gone(pid)  # the worker and every helper of its process group
        _assert_unchanged_and_alive(sample_doc, before)
    finally:
        close_panel(panel)


def test_a_crashing_mesher_leaves_freecad_running(sample_doc, monkeypatch):
    _fake(monkeypatch, "crash")
    before = document_fingerprint(sample_doc)
    panel = open_panel_by_command()
    try:
        assert run_to_end(panel, 60) == "failed"
        shown = panel.form.l_message.text()
        assert "crashed" in shown and "unchanged" in shown
        assert "about to crash" in shown  # the log's tail is in the message
        _assert_unchanged_and_alive(sample_doc, before)
    finally:
        close_panel(panel)


def test_a_hanging_mesher_is_stopped_at_the_time_limit(sample_doc, monkeypatch, tmp_path):
    _fake(monkeypatch, "hang")
    pidfile = tmp_path / "pids"
    monkeypatch.setenv("SHIPMESH_FAKE_PIDFILE", str(pidfile))
    before = document_fingerprint(sample_doc)
    panel = open_panel_by_command()
    try:
        panel.form.sb_time_limit.setValue(2)
        started = time.monotonic()
        assert run_to_end(panel, 30) == "failed"
        assert time.monotonic() - started < 10
        assert "time limit" in panel.form.l_message.text()
        for pid in map(int, pidfile.read_text().split()):  # the worker and its helper
            assert process_gone(pid), pid
        _assert_unchanged_and_alive(sample_doc, before)
    finally:
        close_panel(panel)


def test_bad_input_names_the_element(sample_doc, monkeypatch):
    _fake(monkeypatch, "badinput")
    before = document_fingerprint(sample_doc)
    panel = open_panel_by_command()
    try:
        assert run_to_end(panel, 60) == "failed"
        shown = panel.form.l_message.text()
        assert "exit code 2 (bad input)" in shown and "'P7'" in shown
        _assert_unchanged_and_alive(sample_doc, before)
    finally:
        close_panel(panel)


def test_nothing_meshable_names_the_object(new_doc, clean_env):
    group = new_doc.addObject("App::DocumentObjectGroup", "EmptyFrames")
    new_doc.recompute()
    before = document_fingerprint(new_doc)
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(group)
    panel = task_mesh.open_panel(new_doc)
    try:
        assert not panel.start()
        assert panel.outcome == "failed"
        assert "EmptyFrames" in panel.form.l_message.text()
        assert panel.run is None  # no worker was started
        _assert_unchanged_and_alive(new_doc, before)
    finally:
        close_panel(panel)


def test_close_button_kills_a_running_worker(sample_doc, monkeypatch):
    """The task dialog's own Close button: the worker dies, the dialog closes, nothing changes."""
    from freecad_shipmesh.gui.qt import QtWidgets

    _fake(monkeypatch, "slow")
    before = document_fingerprint(sample_doc)
    panel = open_panel_by_command()
    assert panel.start()
    assert wait_for(lambda: panel.form.progress.value() > 0, 30)
    pid = panel.run.pid or panel.run._process_id()
    boxes = [b for b in FreeCADGui.getMainWindow().findChildren(QtWidgets.QDialogButtonBox)
             if b.isVisible() and b.button(QtWidgets.QDialogButtonBox.Close) is not None]
    assert boxes, "no Close button in the task view"
    boxes[0].button(QtWidgets.QDialogButtonBox.Close).click()
    assert wait_for(lambda: not FreeCADGui.Control.activeDialog(), 2)
    assert task_mesh.active_panel() is None
    assert process_gone(pid)
    _assert_unchanged_and_alive(sample_doc, before)


def test_meshing_again_replaces_the_result_in_one_undo_step(sample_doc, monkeypatch, tmp_path):
    """Two runs on the same sources: one result object, updated; one undo per run."""
    from conftest import synthetic_run

    _fake(monkeypatch, "ok")
    first, _ = synthetic_run(tmp_path / "first", nx=6, ny=4)
    second, _ = synthetic_run(tmp_path / "second", nx=9, ny=5)
    panel = open_panel_by_command()
    try:
        monkeypatch.setenv("SHIPMESH_FAKE_RUN", str(tmp_path / "first"))
        assert run_to_end(panel, 30) == "ok", panel.message
        obj = panel.result
        assert obj.Elements == first.n_shells
        monkeypatch.setenv("SHIPMESH_FAKE_RUN", str(tmp_path / "second"))
        assert run_to_end(panel, 30) == "ok", panel.message
        assert panel.result is obj and app_result.find_results(sample_doc) == [obj]
        assert obj.Elements == second.n_shells
        assert len(obj.ViewObject.Proxy.face_rgb) == second.n_shells
        sample_doc.undo()
        assert obj.Elements == first.n_shells  # the first run's result again
        assert len(app_result.mesh(obj).quads) == len(first.quads)
        sample_doc.undo()
        assert not app_result.find_results(sample_doc)
    finally:
        close_panel(panel)


def test_a_selected_group_meshes_its_members(sample_doc, monkeypatch, tmp_path):
    """The selection is the input; a group stands for its members, which become the Sources."""
    from conftest import synthetic_run

    _fake(monkeypatch, "ok")
    synthetic_run(tmp_path / "run", nx=5, ny=4)
    monkeypatch.setenv("SHIPMESH_FAKE_RUN", str(tmp_path / "run"))
    group = sample_doc.getObject("Plates")
    members = [o for o in group.Group if o.isDerivedFrom("Part::Feature")]
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(group)
    panel = task_mesh.open_panel(sample_doc)
    try:
        assert not panel.whole_document and "Plates" in panel.form.l_input.text()
        assert run_to_end(panel, 30) == "ok", panel.message
        obj = panel.result
        assert {o.Name for o in obj.Sources} == {o.Name for o in members}
        assert all(not o.Visibility for o in members)
        moved = FreeCAD.Placement(members[0].Placement)
        moved.Base = moved.Base + FreeCAD.Vector(0, 0, 1)
        members[0].Placement = moved
        sample_doc.recompute()
        assert obj.OutOfDate
    finally:
        close_panel(panel)


def test_every_panel_option_reaches_the_worker_unchanged():
    """The flags the panel passes parse back, through the CLI's own parser, to the very
    options the panel holds: every field of MeshOptions changed from its default at once."""
    import dataclasses

    from freecad_shipmesh.app import pipeline
    from freecad_shipmesh.core.options import MeshOptions

    chosen = MeshOptions(tolerance=2.0, min_size=80.0, max_size=120.0, size_factor=0.9,
                         web_strips=3, web_ratio=5.0, algorithm="frontal",
                         recombination="simple", smoothing=2, optimize="laplace2d",
                         degenerate_angle=15.0, degenerate_ratio=0.2, web_size="coarse",
                         processes=1, refinement_sequence=(0.9, 0.8), transfinite=False,
                         align_nodes=False, recombination_fallback=False, poor_faces=False,
                         node_relocation=False, regularity_pass=False,
                         time_limit=300.0,
                         reuse_congruent=False, loose_strip_ends=False,
                         virtual_stiffeners=False,
                         align_junctions=True, opening_rings=True, graded_sizes=True,
                         render=False,
                         formats=("msh", "bdf"),
                         opening_segments=10, snap_strip_corners=0.2, sharp_corners=0.3,
                         max_elements=1000,
                         default_thickness=12.0, default_profile="HP200x10")
    default = MeshOptions()
    same = [f.name for f in dataclasses.fields(MeshOptions)
            if getattr(chosen, f.name) == getattr(default, f.name)]
    assert same == [], "fields the round trip does not exercise: {}".format(same)
    for options in (default, chosen):
        args = pipeline.build_parser().parse_args(
            ["mesh", "in.json", "-o", "out"] + task_mesh.option_arguments(options))
        assert pipeline.options_from_args(args) == options


@pytest.mark.parametrize("box, option, flag", [
    ("ck_snap_strips", "snap_strip_corners", "--snap-strip-corners"),
    ("ck_sharp_corners", "sharp_corners", "--sharp-corners")])
def test_an_idealisation_on_by_default_can_be_switched_off_in_the_panel(sample_doc, box, option,
                                                                         flag):
    """Idealisations that move geometry (strip corners snapped at web junctions, tight opening
    corners made sharp) are on by default and shown as such; unticked, the worker gets 0."""
    from freecad_shipmesh.core.options import MeshOptions

    panel = open_panel_by_command()
    try:
        assert getattr(panel.form, box).isChecked()
        assert getattr(panel.options(), option) == getattr(MeshOptions(), option)
        getattr(panel.form, box).setChecked(False)
        assert getattr(panel.options(), option) == 0.0
        args = task_mesh.option_arguments(panel.options())
        assert args[args.index(flag) + 1] in ("0", "0.0")
    finally:
        close_panel(panel)


@pytest.mark.parametrize("box, option, flag", [
    ("ck_opening_rings", "opening_rings", "--opening-rings"),
    ("ck_graded_sizes", "graded_sizes", "--graded-sizes")])
def test_an_option_off_by_default_reaches_the_worker_when_ticked(sample_doc, box, option, flag):
    """Rings round web openings (docs/SIZING.md section 7) and graded sizes (section 11) are
    options: unticked by default; ticked, the worker gets their flag."""
    panel = open_panel_by_command()
    try:
        assert not getattr(panel.form, box).isChecked()
        assert flag not in task_mesh.option_arguments(panel.options())
        getattr(panel.form, box).setChecked(True)
        assert getattr(panel.options(), option)
        assert flag in task_mesh.option_arguments(panel.options())
    finally:
        close_panel(panel)


def test_the_worker_s_lines_within_a_stage_are_shown_together(sample_doc):
    """Every widget change recomposes the window with its 3D view (task_mesh.PanelUpdates):
    a stage's many lines are shown at most every UPDATE_INTERVAL_MS, a new stage at once, and
    no line is lost."""
    from conftest import process_events

    panel = open_panel_by_command()
    try:
        shown = []
        panel.form.progress.valueChanged.connect(shown.append)
        panel._progress("refine", 0.2, "fused")
        assert shown == [20] and panel.form.l_stage.text().endswith("fused")
        for k in range(20):
            panel.log("[mesh] part {} of 20 meshed".format(k + 1))
            panel._progress("mesh", 0.3 + 0.01 * k, "part {} of 20 meshed".format(k + 1))
        assert shown == [20, 30], "a new stage shows at once, the rest waits"
        assert panel.form.te_log.toPlainText().count("part") == 1
        assert wait_for(lambda: panel.form.progress.value() == 49,
                        3 * task_mesh.UPDATE_INTERVAL_MS / 1000.0)
        process_events(0.1)
        assert shown == [20, 30, 49]
        assert panel.form.te_log.toPlainText().count("part") == 20
        assert panel.form.l_stage.text().endswith("part 20 of 20 meshed")
        assert len(panel.log_lines) == 20
    finally:
        close_panel(panel)


def test_the_panel_is_a_native_window_of_its_own(sample_doc):
    """Its repaints (progress, stage, log) flush in its own window, not through the main
    window's composition with the 3D view (0.70-0.83 CPU s of the GUI during designer G1's run
    against 0.14-0.18 s, measured under Xvfb)."""
    from freecad_shipmesh.gui.qt import QtCore

    panel = open_panel_by_command()
    try:
        assert panel.form.testAttribute(QtCore.Qt.WA_NativeWindow)
        assert panel.form.windowHandle() is not None and panel.form.internalWinId()
        assert panel.form.isVisible()
    finally:
        close_panel(panel)


def test_the_panel_meshes_in_the_worker_it_started_when_it_opened(new_doc, clean_env):
    """task_mesh.Standby: the warm worker started with the panel runs the mesh on Mesh, and
    none is left once the panel closes."""
    from test_mesh_for_class import RUN_TIMEOUT

    build_sample_document(new_doc, bays=1, girder_bays=1)
    panel = open_panel_by_command()
    try:
        assert panel.standby is not None
        waiting = panel.standby.process
        assert wait_for(lambda: waiting.processId() > 0, 10)
        pid = int(waiting.processId())
        assert panel.start(), panel.message
        assert panel.run.process is waiting and panel.run._process_id() == pid
        assert panel.standby is None
        assert wait_for(lambda: panel.outcome is not None, RUN_TIMEOUT)
        assert panel.outcome == "ok", panel.message
        assert process_gone(pid)
        assert wait_for(lambda: panel.standby is not None, 5), "a new one for the next run"
        again = int(panel.standby.process.processId())
    finally:
        close_panel(panel)
    assert panel.standby is None and process_gone(again)
