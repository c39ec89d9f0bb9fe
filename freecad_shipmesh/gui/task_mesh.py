"""The Mesh for class task panel: runs the headless mesher as a separate process, never in FreeCAD.

The selection (or the whole document) is written to a temporary native JSON dictionary
(app.shapes.dictionary_from_document -> core.formats.dump), then ``bin/shipmesh mesh`` runs
under QtCore.QProcess, so a Gmsh crash or hang never takes FreeCAD down and the GUI stays
responsive. Its JSON progress lines (stderr) move the progress bar through the real stages and
fill the live log. Cancel and the time limit kill the worker's whole process group at once. Only
a successful run changes the document: mesh.npz and report.json go into a ShipMeshResult in one
undoable transaction; any failure shows its message and the log and leaves the document as it was.

Test hook: the environment variable SHIPMESH_WORKER_COMMAND, when set, replaces
``<python> bin/shipmesh`` by the given command line (split like a shell does); the usual
arguments (``mesh INPUT -o OUTDIR --progress-format json ...``) are appended. The GUI tests use
it to run a worker that crashes or hangs.
"""

import json
import os
import shlex
import shutil
import signal
import sys
import tempfile
import time
import weakref

import FreeCAD
import FreeCADGui

from ..app import result as app_result
from ..app.pipeline import STANDBY as STANDBY_COMMAND
from ..app.pipeline import option_arguments
from ..app.pipeline import worker_command as isolated_worker
from ..app.pipeline import worker_environment
from . import defects as gui_defects
from . import preferences
from . import resources
from .qt import QtCore
from .qt import QtGui
from .qt import QtWidgets
from .qt import enum_int
from .qt import forget_when_destroyed
from .view_provider import make_result

WORKER_ENV = "SHIPMESH_WORKER_COMMAND"
STAGES = ("load", "refine", "mesh", "quality", "report", "done")
EXIT_MEANING = {2: "bad input", 3: "meshing failed"}
KILL_WAIT_MS = 1000
LOG_TAIL = 15  # log lines repeated in a failure message


def python_executable():
    """The interpreter for the worker: the preference, else FreeCAD's own Python (not the
    ``python3`` on PATH, which may lack FreeCAD's modules)."""
    chosen = preferences.worker_python()
    if chosen:
        return chosen
    names = ("python.exe",) if os.name == "nt" else ("python3", "python")
    for folder in (os.path.join(sys.prefix, "bin"), sys.prefix, "/usr/bin"):
        for name in names:
            path = os.path.join(folder, name)
            if os.path.isfile(path) and os.access(path, os.X_OK):
                return path
    return shutil.which("python3") or "python3"


WORKER_NICENESS = 5  # the worker runs below the GUI's priority


def worker_command():
    """Program and leading arguments of the worker: the test hook, else ``python -I
    bin/shipmesh`` (isolated: nothing from FreeCAD's working directory is imported)."""
    hook = os.environ.get(WORKER_ENV, "").strip()
    if hook:
        return shlex.split(hook)
    return isolated_worker(python_executable(), resources.CLI)


def parse_progress(line):
    """The JSON progress object of one stderr line, or None for an ordinary log line."""
    text = line.strip()
    if not text.startswith("{"):
        return None
    try:
        data = json.loads(text)
    except ValueError:
        return None
    return data if isinstance(data, dict) and "stage" in data else None


def _selection_sources(doc):
    """Selected objects of ``doc`` to mesh; a selected result stands for its sources."""
    out = []
    for obj in FreeCADGui.Selection.getSelection(doc.Name):
        items = list(obj.Sources) if app_result.is_result(obj) else [obj]
        out += [o for o in items if o not in out]
    return out


def _has_shape(obj):
    """A shape the mesher reads (app.shapes.has_shape: links too), not a result of its own."""
    from ..app import shapes

    return shapes.has_shape(obj) and not app_result.is_result(obj)


def _shape_objects(objects):
    """The objects with a shape among ``objects``, groups opened (recursively): the result's
    Sources, whose changes make it out of date."""
    out = []
    for obj in objects:
        if _has_shape(obj):
            found = [obj]
        elif isinstance(getattr(obj, "Group", None), list):
            found = _shape_objects(obj.Group)
        else:
            found = []
        out += [o for o in found if o not in out]
    return out


def _document_sources(doc):
    """Objects with a shape that no other shape consumes: what meshing the whole document reads."""
    from ..app import shapes

    return [o for o in doc.Objects if _has_shape(o) and not shapes.consumed(o)]


def export_input(objects, path, warnings):
    """Write the native JSON dictionary of ``objects`` to ``path``; raises DictionaryError."""
    from ..app import shapes
    from ..core import formats
    from ..core.dictionary import DictionaryError

    try:
        dictionary = shapes.dictionary_from_document(list(objects), warnings=warnings)
    except DictionaryError as exc:
        if "nothing meshable" in str(exc):
            names = ", ".join(o.Label for o in objects[:8]) or "(no object)"
            raise DictionaryError("nothing to mesh in {}: no plate, stiffener or response point "
                                  "(faces, edges, vertices)".format(names)) from None
        raise
    formats.dump(dictionary, path)
    return dictionary


def _worker_process(arguments, workdir=None):
    """A started QProcess running ``arguments``: below the GUI's priority, in a process group
    of its own, with worker_environment(), in `workdir` (not FreeCAD's working directory)."""
    process = QtCore.QProcess()
    env = QtCore.QProcessEnvironment.systemEnvironment()
    env.insert("PYTHONUNBUFFERED", "1")
    for name, value in worker_environment().items():
        env.insert(name, value)
    process.setProcessEnvironment(env)
    if workdir:
        process.setWorkingDirectory(workdir)
    program, args = arguments[0], list(arguments[1:])
    nice = shutil.which("nice") if os.name == "posix" else None
    if nice:  # below the GUI: its Gmsh processes take both cores, the GUI stays responsive
        program, args = nice, ["-n", str(WORKER_NICENESS), program] + args
    setsid = shutil.which("setsid") if os.name == "posix" else None
    if setsid:  # its own process group, so a kill reaches Gmsh's helper processes too
        program, args = setsid, [program] + args
    process.start(program, args)
    return process


def _pid_of(process):
    """The process's id, None before it started (or after QProcess forgot it)."""
    try:
        pid = int(process.processId())
    except (AttributeError, TypeError):
        return None
    return pid if pid > 0 else None


def _kill_process_group(process, pid=None):
    """SIGKILL to the process group of `process` (setsid made it its own), then the process."""
    pid = pid or _pid_of(process)
    if pid and os.name == "posix":
        try:
            os.killpg(pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError, OSError):
            pass
    process.kill()


class Standby:
    """A worker started ahead, while the user sets the options (pipeline.standby): it has
    imported FreeCAD, Part, numpy and the mesher's modules when Mesh is clicked, and takes the
    run's arguments on its stdin (the click to the coloured result 0.25-0.35 s shorter on
    designer G1 here). Never with the test hook (WORKER_ENV), set before it starts or before
    it is taken: a stand-in worker does its own thing."""

    def __init__(self):
        self.workdir = tempfile.mkdtemp(prefix="shipmesh-standby-")
        self.process = _worker_process(isolated_worker(python_executable(), resources.CLI)
                                       + [STANDBY_COMMAND], self.workdir)

    @staticmethod
    def _hooked():
        return bool(os.environ.get(WORKER_ENV, "").strip())

    @classmethod
    def start(cls):
        """A Standby, or None where the test hook names the worker."""
        return None if cls._hooked() else cls()

    def take(self):
        """(the waiting process, its folder), handed over: the run's folder is the standby's
        (the process is None if it is gone, or the hook now names another worker: the run
        starts afresh there)."""
        process, self.process = self.process, None
        if process is not None and (self._hooked()
                                    or process.state() != QtCore.QProcess.Running):
            end_waiting(process)
            process = None
        return process, self.workdir

    def close(self):
        """End a standby never taken (end_waiting) and remove its folder."""
        end_waiting(self.process)
        self.process = None
        shutil.rmtree(self.workdir, ignore_errors=True)


def end_waiting(process):
    """End a standby process that got no command: its stdin closed (it exits at once), killed
    if still there after KILL_WAIT_MS."""
    if process is not None:
        process.closeWriteChannel()
        if not process.waitForFinished(KILL_WAIT_MS):
            _kill_process_group(process)
            process.waitForFinished(KILL_WAIT_MS)


class WorkerRun:
    """One run of the worker process, reporting through callbacks (all in the GUI thread).
    `standby`: a Standby's process to run it in (its command line goes to its stdin)."""

    def __init__(self, arguments, on_progress, on_log, on_done, time_limit, workdir=None,
                 standby=None):
        self.on_progress, self.on_log, self.on_done = on_progress, on_log, on_done
        self.time_limit = time_limit
        self.started = time.monotonic()
        self.cancelled = False
        self.timed_out = False
        self.pid = None
        self._buffer = {"err": b"", "out": b""}
        self._done = False
        self.on_log("$ " + " ".join(shlex.quote(a) for a in arguments))
        self.process = standby if standby is not None else _worker_process(arguments, workdir)
        self.process.readyReadStandardError.connect(lambda: self._read("err"))
        self.process.readyReadStandardOutput.connect(lambda: self._read("out"))
        self.process.finished.connect(self._finished)
        self.process.errorOccurred.connect(self._error)
        if standby is not None:  # the command after the worker's own program and script
            command = arguments[len(worker_command()):]
            self.process.write((json.dumps(command) + "\n").encode("utf-8"))
            self.process.closeWriteChannel()
            if self.process.state() != QtCore.QProcess.Running:
                QtCore.QTimer.singleShot(0, self._finished)
        self.timer = QtCore.QTimer()
        self.timer.setSingleShot(True)
        self.timer.timeout.connect(self._timeout)
        self.timer.start(int(time_limit * 1000))

    def running(self):
        return not self._done

    def elapsed(self):
        return time.monotonic() - self.started

    def _read(self, channel):
        read = (self.process.readAllStandardError if channel == "err"
                else self.process.readAllStandardOutput)
        data = self._buffer[channel] + bytes(read().data())
        *lines, self._buffer[channel] = data.split(b"\n")
        for raw in lines:
            self._line(raw.decode("utf-8", "replace").rstrip("\r"))

    def _line(self, line):
        progress = parse_progress(line)
        if progress is None:
            if line.strip():
                self.on_log(line)
            return
        stage = str(progress.get("stage", ""))
        message = str(progress.get("message", ""))
        try:
            fraction = float(progress.get("fraction", 0.0))
        except (TypeError, ValueError):
            fraction = 0.0
        self.on_log("[{}] {}".format(stage, message) if message else "[{}]".format(stage))
        self.on_progress(stage, fraction, message)

    def _kill_group(self):
        _kill_process_group(self.process, self.pid or self._process_id())

    def _process_id(self):
        self.pid = _pid_of(self.process) or self.pid
        return self.pid

    def cancel(self, timed_out=False):
        """Kill the worker now; returns once it is gone (at most about a second)."""
        if self._done:
            return
        self.cancelled = not timed_out
        self.timed_out = timed_out
        self._kill_group()
        if not self.process.waitForFinished(KILL_WAIT_MS):
            self._finish(False, "the worker did not stop within a second (pid {})".format(
                self.pid))

    def _timeout(self):
        self.on_log("time limit of {} s reached: stopping the worker".format(self.time_limit))
        self.cancel(timed_out=True)

    def _error(self, error):
        if self._done:
            return
        if self.process.state() == QtCore.QProcess.NotRunning and not self.cancelled:
            self._finish(False, "the worker could not be started ({}): {}".format(
                self.process.program(), self.process.errorString()))

    def _finished(self, *args):
        for channel in ("err", "out"):
            self._read(channel)
            if self._buffer[channel]:
                self._line(self._buffer[channel].decode("utf-8", "replace"))
                self._buffer[channel] = b""
        self._kill_group()  # helper processes left behind by a crashed worker
        if self.cancelled:
            self._finish(False, "cancelled")
        elif self.timed_out:
            self._finish(False, "stopped: the time limit of {} s was reached".format(
                self.time_limit))
        elif self.process.exitStatus() == QtCore.QProcess.CrashExit:
            self._finish(False, "the mesher crashed (killed by a signal) after {:.1f} s; "
                         "FreeCAD and the document are unaffected".format(self.elapsed()))
        else:
            code = self.process.exitCode()
            if code == 0:
                self._finish(True, "")
            else:
                self._finish(False, "the mesher stopped with exit code {}{}".format(
                    code, " ({})".format(EXIT_MEANING[code]) if code in EXIT_MEANING else ""))

    def _finish(self, ok, message):
        if self._done:
            return
        self._done = True
        self.timer.stop()
        self.on_done(ok, message)


class PanelUpdates:
    """The worker's log lines and progress, shown at most every UPDATE_INTERVAL_MS. Under
    FreeCAD every widget change recomposes the main window with its 3D view (a
    QOpenGLWidget): on this project's machine (software OpenGL) 30-100 ms of CPU a change,
    2.5 s for designer G1's 25 progress lines, taken from the worker's two cores while it runs.
    Lines arriving together are appended in one change; the bar and the stage label show the
    latest; a new stage shows at once. (The label's repaint is the cost, not its layout: a
    fixed size policy saves nothing. The panel is also a native window of its own, so a change
    flushes that window alone: together 1.33-1.41 -> 0.14-0.18 CPU s on designer G1.)"""

    def __init__(self, form):
        self.form = form
        self.lines = []
        self.value = None
        self.label = None
        self.stage = None
        self.timer = QtCore.QTimer()
        self.timer.setSingleShot(True)
        self.timer.setInterval(UPDATE_INTERVAL_MS)
        self.timer.timeout.connect(self.flush)

    def log(self, line):
        self.lines.append(line)
        self._later()

    def progress(self, stage, value, label):
        """`value` (0-100; None: leave the bar) is shown only if it moves the bar on. A new
        stage is shown at once (load, refine, mesh, quality, report: a handful a run), the
        lines within one (a part meshed, a face class copied) at most every interval."""
        if value is not None:
            self.value = value if self.value is None else max(self.value, value)
        self.label = label
        if stage != self.stage:
            self.stage = stage
            self.flush()
        else:
            self._later()

    def _later(self):
        if not self.timer.isActive():
            self.timer.start()

    def flush(self):
        """Show what is pending now."""
        self.timer.stop()
        f = self.form
        if self.lines:
            f.te_log.appendPlainText("\n".join(self.lines))
            self.lines = []
        if self.value is not None and self.value >= f.progress.value():
            f.progress.setValue(self.value)
        self.value = None
        if self.label is not None:
            f.l_stage.setText(self.label)
            self.label = None

    def clear(self):
        """Forget what is pending (a new run starts)."""
        self.timer.stop()
        self.lines, self.value, self.label, self.stage = [], None, None, None


STANDBY_DELAY_MS = 1000  # after a run, the next warm worker starts once the result is drawn
UPDATE_INTERVAL_MS = 500  # the panel shows the worker's progress twice a second at most:
# designer G1's 25 lines at 10 a second cost the GUI 1.03 CPU s shown at once, 0.43 s every
# 250 ms, 0.25 s every 500 ms (Xvfb, software OpenGL)


class TaskMeshPanel:
    """Task panel: options, Mesh / Cancel, progress, live log, defect list."""

    def __init__(self, doc=None, objects=None, target=None):
        self.doc = doc or FreeCAD.ActiveDocument
        self.objects = list(objects) if objects else _selection_sources(self.doc)
        self.whole_document = not self.objects
        self.target = target
        self.run = None
        self.workdir = None
        self.result = None
        self._scroll_area = None  # show_defects: the task view's scroll area, kept
        self.sources = []
        self.options_used = None
        self.outdir = None
        self.outcome = None  # None while idle or running, then "ok", "failed" or "cancelled"
        self.message = ""
        self.log_lines = []
        self.form = FreeCADGui.PySideUic.loadUi(resources.ui("TaskMesh"))
        forget_when_destroyed(self.form)
        # a window of its own: its progress repaints then flush alone instead of recomposing
        # the main window with the 3D view (PanelUpdates); designer G1: the GUI's CPU while
        # the worker runs 0.70-0.83 -> 0.14-0.18 s (Xvfb, software OpenGL)
        self.form.setAttribute(QtCore.Qt.WA_NativeWindow)
        self.updates = PanelUpdates(self.form)
        self.form.setWindowIcon(QtGui.QIcon(resources.icon("ShipMesh_MeshForClass")))
        self._fill_options()
        self.form.pb_mesh.clicked.connect(self.start)
        self.form.pb_cancel.clicked.connect(self.cancel)
        self.form.pb_next.clicked.connect(self.next_defect)
        table = self.form.tw_defects
        table.setColumnCount(5)
        table.setHorizontalHeaderLabels(["Elements", "Degenerate", "Min angle", "Area (mm2)",
                                         "Plates"])
        table.horizontalHeader().setStretchLastSection(True)
        table.verticalHeader().setVisible(True)
        table.itemSelectionChanged.connect(self._defect_chosen)
        self._describe_input()
        self._set_running(False)
        self.standby = None
        self.closed = False
        # through a weak reference: a lambda holding the panel would keep the closed form's
        # wrapper alive in a cycle, and PySide2 then hands that QWidget wrapper to whatever new
        # widget takes its address (a new panel's spin box: "no attribute 'setRange'")
        panel = weakref.ref(self)
        self.form.destroyed.connect(lambda *args: panel() is not None and panel()._closing())
        self._prepare_standby()

    def _closing(self):
        """The panel closes (reject, or Control.closeDialog destroying the form without it):
        nothing of it may run on, neither its progress timer nor a standby worker."""
        self.closed = True
        self.updates.clear()
        self._close_standby()

    def _prepare_standby(self):
        """A warm worker for the next Mesh click (Standby), while the panel is open and idle."""
        if self.standby is None and not self.closed and not self.is_running():
            self.standby = Standby.start()

    def _close_standby(self):
        if self.standby is not None:
            self.standby.close()
            self.standby = None

    # -- FreeCAD task dialog interface ----------------------------------------------------------
    def getStandardButtons(self):
        return enum_int(QtWidgets.QDialogButtonBox.Close)

    def reject(self):
        """Close: a running worker is killed first; the document keeps what it has."""
        if self.run is not None and self.run.running():
            self.cancel()
        self._closing()
        self._cleanup()
        if app_result.is_alive(self.result):
            gui_defects.clear(self.result)  # the whole mesh again, nothing cut away
        if self in _panel:
            _panel.clear()
        return True

    def isAllowedAlterSelection(self):
        return True

    def isAllowedAlterView(self):
        return True

    def isAllowedAlterDocument(self):
        return True

    # -- options --------------------------------------------------------------------------------
    def _fill_options(self):
        from ..core.options import MeshOptions

        f = self.form
        opts = preferences.mesh_defaults()
        self._set_ranges()
        f.cb_algorithm.addItems(list(preferences.ALGORITHMS))
        f.cb_recombination.addItems(list(preferences.RECOMBINATIONS))
        f.sb_tolerance.setValue(opts.tolerance or 0.0)
        f.sb_min_size.setValue(opts.min_size or 0.0)
        f.sb_max_size.setValue(opts.max_size or 0.0)
        f.cb_algorithm.setCurrentIndex(max(f.cb_algorithm.findText(opts.algorithm), 0))
        f.cb_recombination.setCurrentIndex(max(f.cb_recombination.findText(opts.recombination),
                                               0))
        f.ck_transfinite.setChecked(bool(opts.transfinite))
        f.ck_snap_strips.setChecked(bool(opts.snap_strip_corners))
        f.ck_opening_rings.setChecked(bool(opts.opening_rings))
        f.ck_graded_sizes.setChecked(bool(opts.graded_sizes))
        self._snap_fraction = opts.snap_strip_corners or MeshOptions().snap_strip_corners
        f.ck_sharp_corners.setChecked(bool(opts.sharp_corners))
        self._sharp_fraction = opts.sharp_corners or MeshOptions().sharp_corners
        f.sb_smoothing.setValue(int(opts.smoothing))
        f.sb_time_limit.setValue(preferences.time_limit())
        self._degenerate = (opts.degenerate_angle, opts.degenerate_ratio)

    def _set_ranges(self):
        """The fields' ranges from the options table (core.options.OPTIONS); a size or the
        tolerance keeps 0 below its range: 'not set'."""
        from ..core.options import OPTIONS

        f = self.form
        for box, name in ((f.sb_tolerance, "tolerance"), (f.sb_min_size, "min_size"),
                          (f.sb_max_size, "max_size")):
            box.setRange(0.0, OPTIONS[name].domain.high)
        smoothing = OPTIONS["smoothing"].domain
        f.sb_smoothing.setRange(int(smoothing.low), int(smoothing.high))

    def options(self):
        """The MeshOptions the widgets show (0 in a size or the tolerance: not set)."""
        from ..core.options import MeshOptions

        f = self.form
        return MeshOptions(
            tolerance=f.sb_tolerance.value() or None,
            min_size=f.sb_min_size.value() or None,
            max_size=f.sb_max_size.value() or None,
            algorithm=f.cb_algorithm.currentText(),
            recombination=f.cb_recombination.currentText(),
            transfinite=f.ck_transfinite.isChecked(),
            snap_strip_corners=self._snap_fraction if f.ck_snap_strips.isChecked() else 0.0,
            opening_rings=f.ck_opening_rings.isChecked(),
            graded_sizes=f.ck_graded_sizes.isChecked(),
            sharp_corners=self._sharp_fraction if f.ck_sharp_corners.isChecked() else 0.0,
            smoothing=f.sb_smoothing.value(),
            degenerate_angle=self._degenerate[0],
            degenerate_ratio=self._degenerate[1],
        )

    def _describe_input(self):
        if self.whole_document:
            text = "Input: the whole document '{}'".format(self.doc.Label)
        else:
            names = ", ".join(o.Label for o in self.objects[:5])
            more = len(self.objects) - 5
            text = "Input: {} selected object{}: {}{}".format(
                len(self.objects), "" if len(self.objects) == 1 else "s", names,
                " and {} more".format(more) if more > 0 else "")
        self.form.l_input.setText(text)

    # -- running --------------------------------------------------------------------------------
    def _set_running(self, running):
        f = self.form
        f.pb_mesh.setEnabled(not running)
        f.pb_cancel.setEnabled(running)
        f.gb_options.setEnabled(not running)

    def is_running(self):
        return self.run is not None and self.run.running()

    def log(self, line):
        self.log_lines.append(line)
        self.updates.log(line)

    def show_message(self, text, error=False):
        self.message = text
        style = "color: #b00020; font-weight: bold;" if error else "color: #1b5e20;"
        self.form.l_message.setStyleSheet(style)
        self.form.l_message.setText(text)
        if text:
            (FreeCAD.Console.PrintError if error else FreeCAD.Console.PrintMessage)(
                "ShipMesh: {}\n".format(text))

    def start(self):
        """Export the input and start the worker; returns False (and says why) if it cannot."""
        if self.is_running():
            return False
        self.outcome = None
        self.updates.clear()
        self.form.te_log.clear()
        self.log_lines = []
        self.form.progress.setValue(0)
        self.form.l_stage.setText("Preparing the input")
        self.show_message("")
        self.sources = (_shape_objects(self.objects) if self.objects
                        else _document_sources(self.doc))
        standby, self.standby = self.standby, None
        if standby is not None:
            standby, self.workdir = standby.take()
        else:
            self.workdir = tempfile.mkdtemp(prefix="shipmesh-")
        input_path = os.path.join(self.workdir, "input.json")
        outdir = os.path.join(self.workdir, "out")
        warnings = []
        from ..core.dictionary import DictionaryError

        started = time.monotonic()
        try:
            dictionary = export_input([self.doc] if self.whole_document else self.objects,
                                      input_path, warnings)
        except (DictionaryError, OSError) as exc:
            for w in warnings:
                self.log("warning: {}".format(w))
            end_waiting(standby)
            self._fail("Cannot mesh: {}".format(exc))
            return False
        for w in warnings:
            self.log("warning: {}".format(w))
        counts = dictionary.counts()
        self.log("input: {plates} plates, {rods} rods, {response_points} response points, "
                 "written in {seconds:.2f} s".format(seconds=time.monotonic() - started,
                                                     **counts))
        from ..app import kinds

        self.log("kinds: {}".format(kinds.summary(dictionary)))
        listed = dictionary.fine_zones
        if listed:
            names = ", ".join(z.label(k) for k, z in enumerate(listed[:6]))
            self.log("fine-mesh zones: {} ({}{})".format(len(listed), names,
                                                         ", ..." if len(listed) > 6 else ""))
        from ..core.options import OptionError

        try:
            self.options_used = self.options().validate()
        except OptionError as exc:  # the sizes: the maximum below the minimum
            end_waiting(standby)
            self._fail("Cannot mesh: {}".format(exc))
            return False
        args = worker_command() + ["mesh", input_path, "-o", outdir, "--progress-format",
                                   "json"] + option_arguments(self.options_used)
        self.outdir = outdir
        self._set_running(True)
        self.form.l_stage.setText("Starting the mesher")
        self.run = WorkerRun(args, self._progress, self.log, self._done,
                             self.form.sb_time_limit.value(), workdir=self.workdir,
                             standby=standby)
        return True

    def cancel(self):
        """Stop the worker within a second; the document stays as it was."""
        if self.is_running():
            self.run.cancel()

    def _progress(self, stage, fraction, message):
        value = int(round(100 * min(max(fraction, 0.0), 1.0)))
        label = stage.capitalize()
        if stage in STAGES[:-1]:
            label = "{} ({}/{})".format(label, STAGES.index(stage) + 1, len(STAGES) - 1)
        self.updates.progress(stage, value if stage in STAGES else None,
                              "{}: {}".format(label, message) if message else label)

    def _done(self, ok, message):
        self.updates.flush()
        self._set_running(False)
        if ok:
            try:
                self._load_result()
            except Exception as exc:  # any unreadable output: report it, change nothing
                self._fail("The mesher finished but its output could not be read: {}".format(exc))
            else:
                self.outcome = "ok"
                self.form.progress.setValue(100)
                self.form.l_stage.setText("Done in {:.1f} s".format(self.run.elapsed()))
                r = self.result
                text = ("{} elements ({} quads, {} triangles), lambda {:.1f} %, "
                        "{} non-conforming, {} degenerate".format(
                            r.Elements, r.Quads, r.Triangles, r.Lambda, r.NonConforming,
                            r.Degenerate))
                zones = app_result.zone_summary(r)
                if zones:  # the Fine zones colour mode shows them
                    self.log(zones)
                    text += "\n" + zones[0].upper() + zones[1:]
                self.show_message(text)
            self.updates.flush()
            self._cleanup()
            return
        if self.run is not None and self.run.cancelled:
            self.outcome = "cancelled"
            self.form.l_stage.setText("Cancelled")
            self.form.progress.setValue(0)
            self.show_message("Cancelled: the document is unchanged.")
        else:
            self._fail(message[0].upper() + message[1:] + ".")
        self._cleanup()

    def _fail(self, message):
        self.updates.flush()
        self.outcome = "failed"
        self._set_running(False)
        self.form.l_stage.setText("Failed")
        tail = [line for line in self.log_lines if line.strip()][-LOG_TAIL:]
        text = message + " The document is unchanged."
        if tail:
            text += "\nLast lines of the log:\n" + "\n".join(tail)
        self.show_message(text, error=True)
        self._cleanup()

    def _cleanup(self):
        if self.workdir and os.path.isdir(self.workdir) and not self.is_running():
            shutil.rmtree(self.workdir, ignore_errors=True)
            self.workdir = None
        if not self.closed and not self.is_running():  # for a re-mesh, once the result is
            QtCore.QTimer.singleShot(STANDBY_DELAY_MS, self._prepare_standby)  # drawn

    # -- result ---------------------------------------------------------------------------------
    def _target(self):
        """The result to replace: the one the panel was opened on, else one with the same
        sources, else None (a new one)."""
        if app_result.is_alive(self.target):
            return self.target
        wanted = {o.Name for o in self.sources}
        for obj in app_result.find_results(self.doc):
            if {o.Name for o in obj.Sources} == wanted:
                return obj
        return None

    def _load_result(self):
        """mesh.npz + report.json -> the result object, in one undoable transaction."""
        started = time.monotonic()
        for name in ("mesh.npz", "report.json"):
            if not os.path.exists(os.path.join(self.outdir, name)):
                raise OSError("{} is missing".format(name))
        doc = self.doc
        doc.openTransaction("ShipMesh: mesh for class")
        try:
            obj = self._target()
            if obj is None:
                obj = make_result(doc)
            app_result.apply_run(obj, self.outdir, self.sources, self.options_used.to_dict())
            for source in self.sources:  # as FEM does: the mesh, not the geometry under it
                source.Visibility = False
            doc.recompute()
        except Exception:
            doc.abortTransaction()
            raise
        doc.commitTransaction()
        self.result = obj
        self.target = obj
        self.fill_defects()
        self.show_defects()
        self.log("result loaded and drawn in {:.2f} s".format(time.monotonic() - started))

    # -- defects --------------------------------------------------------------------------------
    def fill_defects(self):
        table = self.form.tw_defects
        table.blockSignals(True)
        table.setRowCount(0)
        listed = app_result.defects(self.result) if self.result is not None else []
        table.setRowCount(len(listed))
        for row, d in enumerate(listed):
            min_angle = d.get("min_angle")
            area = d.get("area")
            cells = [str(d.get("elements", "")), str(d.get("degenerate", "")),
                     "" if min_angle is None else "{:.1f}".format(min_angle),
                     "" if area is None else "{:.0f}".format(area),
                     ", ".join(str(p) for p in d.get("plates") or [])]
            for col, text in enumerate(cells):
                table.setItem(row, col, QtWidgets.QTableWidgetItem(text))
        table.resizeColumnsToContents()
        table.blockSignals(False)
        self.form.pb_next.setEnabled(bool(listed))
        self.form.gb_defects.setTitle("Defects (worst first): {}".format(len(listed)))

    def show_defects(self):
        """Scroll the task view to the defect table: at FreeCAD's default window the options
        above it push it below the fold. Returns the scroll area, None outside one."""
        area = self.form.parentWidget()
        while area is not None and not isinstance(area, QtWidgets.QScrollArea):
            area = area.parentWidget()
        if area is not None:
            area.ensureWidgetVisible(self.form.gb_defects, 0, 0)
            self._scroll_area = area  # its wrapper, dropped, takes the form's wrapper with it
        return area

    def _defect_chosen(self):
        rows = {i.row() for i in self.form.tw_defects.selectedItems()}
        if rows and app_result.is_alive(self.result):
            defect = gui_defects.show(self.result, min(rows))
            if defect is not None:
                self.form.l_stage.setText("Defect {}: {}".format(min(rows) + 1,
                                                                 gui_defects.describe(defect)))

    def show_defect(self, row):
        """Choose row ``row`` of the defect table (zooms and selects, as a click does)."""
        self.form.tw_defects.selectRow(row)

    def next_defect(self):
        if not app_result.is_alive(self.result):
            return None
        index = gui_defects.next_index(self.result)
        if index is not None:
            self.form.tw_defects.clearSelection()
            self.show_defect(index)
        return index


_panel = []  # the open Mesh for class panel (one at a time, like every task dialog)


def active_panel():
    """The open Mesh for class panel, or None."""
    if _panel and FreeCADGui.Control.activeDialog():
        return _panel[0]
    return None


def _alive(doc):
    try:
        return doc is not None and doc.Name in FreeCAD.listDocuments()
    except ReferenceError:  # closed
        return False


def open_panel(doc=None, objects=None, target=None):
    """Show the panel for ``doc``; returns it, or None when another task dialog is open (closing
    that is the user's decision). An idle panel left open on another document is replaced."""
    doc = doc or FreeCAD.ActiveDocument
    panel = active_panel()
    if panel is not None:
        if _alive(panel.doc) and panel.doc is doc:
            return panel
        if panel.is_running():
            FreeCAD.Console.PrintWarning("ShipMesh: a mesh is being made for {}; cancel it "
                                         "first\n".format(panel.doc.Label))
            return None
        panel.reject()
        FreeCADGui.Control.closeDialog()
    if FreeCADGui.Control.activeDialog():
        FreeCAD.Console.PrintWarning("ShipMesh: close the open task dialog first\n")
        return None
    panel = TaskMeshPanel(doc, objects, target)
    _panel[:] = [panel]
    FreeCADGui.Control.showDialog(panel)
    return panel
