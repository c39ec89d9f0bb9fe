"""The headless run: input -> element dictionary -> refinement -> Gmsh -> indicators -> files.

`bin/shipmesh` and the GUI's worker process both call `main`; the contract (arguments, outputs,
progress lines, exit codes) is in docs/CONTRACTS.md.

Importing this module is cheap (no FreeCAD, Gmsh or numpy); the heavy imports happen in `main`
and the stages. report.html's pictures are inline SVG written with numpy in this process
(`core.report`), a few tens of milliseconds for a 13,000-element mesh.
"""

import argparse
import contextlib
import json
import os
import signal
import sys
import threading
import time
import traceback
import zipfile

try:
    import resource
except ImportError:  # Windows: no CPU times of child processes in the report
    resource = None

from ..core.options import MeshOptions

EXIT_OK, EXIT_BAD_INPUT, EXIT_MESH_FAILED = 0, 2, 3
EXIT_SIGNAL_BASE = 128  # + the signal's number: SIGINT 130, SIGTERM 143
# The time limit when --time-limit is not given: the base, plus so much a megabyte of input
# while it loads, then so much per point, rod, opening and response point at the size factor
# (elements grow with its inverse square). The 130k sample (3,339 items) meshes in 15-23 s;
# its default limit is 454 s.
DEFAULT_LIMIT_BASE = 120.0  # s
DEFAULT_LIMIT_PER_MB = 10.0  # s a megabyte of input file
DEFAULT_LIMIT_PER_ITEM = 0.1  # s
STAGES = ("load", "refine", "mesh", "quality", "report")
STAGE_SPAN = {"load": (0.0, 0.1), "refine": (0.1, 0.35), "mesh": (0.35, 0.8),
              "quality": (0.8, 0.9), "report": (0.9, 1.0)}


class Progress:
    """Progress on stderr: plain lines for people, or one JSON object a line for the GUI."""

    def __init__(self, fmt="text", stream=None):
        self.fmt = fmt
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self.current, self.last = "load", "nothing yet"  # for a stop's message
        self.limit = None  # main's RunLimit, told the model's size when it is loaded

    def stage(self, stage):
        self.current = stage
        lo, hi = STAGE_SPAN.get(stage, (0.0, 1.0))

        def report(fraction, message):
            self.emit(stage, lo + (hi - lo) * max(0.0, min(1.0, fraction)), message)

        return report

    def loaded(self, dictionary, options, seconds):
        """The model is loaded: a default time limit can now be scaled to its size."""
        if self.limit is not None:
            self.limit.fit(dictionary, options, seconds)

    def emit(self, stage, fraction, message):
        if stage in STAGE_SPAN:
            self.current, self.last = stage, message
        if self.fmt == "json":
            line = json.dumps({"stage": stage, "fraction": round(fraction, 4),
                               "message": message})
        else:
            line = "[{:6.2f} s] {:8s} {:3.0f}%  {}".format(time.perf_counter() - self.t0, stage,
                                                         100 * fraction, message)
        print(line, file=self.stream, flush=True)


def load_input(path, options=None, warnings=None):
    """Element dictionary from a .json (reference or native), .FCStd or STEP file."""
    from ..core import formats
    from ..core.dictionary import DictionaryError

    ext = os.path.splitext(path)[1].lower()
    if not os.path.exists(path):
        raise DictionaryError("input {}: no such file".format(path))
    if not os.path.isfile(path):
        raise DictionaryError("input {}: not a file".format(path))
    try:
        if ext == ".json":
            d = formats.load(path)
        elif ext in (".fcstd", ".step", ".stp", ".brep", ".brp", ".iges", ".igs"):
            if ext == ".fcstd":
                _check_fcstd(path)
            from ..freecad_path import ensure_freecad

            ensure_freecad()
            from . import shapes

            kwargs = {}
            if options is not None:
                kwargs["web_ratio"] = options.web_ratio
            d = shapes.dictionary_from_document(path, warnings=warnings, **kwargs)
        else:
            raise DictionaryError("input {}: unknown type {} (json, FCStd, step)".format(
                path, ext))
    except DictionaryError:
        raise
    except (OSError, ValueError, RecursionError, OverflowError, MemoryError) as exc:
        # what core.formats or FreeCAD let through: still bad input, in one line
        raise DictionaryError("input {}: cannot be read: {}: {}".format(
            path, type(exc).__name__, str(exc).splitlines()[0][:300] if str(exc) else "")
        ) from None
    if options is not None and options.tolerance is not None:
        d.tolerance = options.tolerance
    return d


def _check_fcstd(path):
    """A FreeCAD document is a zip holding Document.xml, with no member outside it: checked
    here, before FreeCAD opens it (FreeCAD raises OSError with a traceback otherwise)."""
    from ..core.dictionary import DictionaryError

    if not zipfile.is_zipfile(path):
        raise DictionaryError("input {}: not a FreeCAD document (not a zip file)".format(path))
    with zipfile.ZipFile(path) as archive:
        names = archive.namelist()
    unsafe = [n for n in names if n.startswith(("/", "\\")) or ".." in n.replace("\\", "/")
              .split("/")]
    if unsafe:
        raise DictionaryError("input {}: not a FreeCAD document (member {!r} points outside "
                              "it)".format(path, unsafe[0]))
    if "Document.xml" not in names:
        raise DictionaryError("input {}: not a FreeCAD document (no Document.xml)".format(
            path))


def mesh_dictionary(dictionary, options, progress=None, outdir=None, formats_out=("msh",),
                    gmsh=None):
    """Refine, mesh and measure a dictionary; returns (mesh, report dict, refined).

    ``gmsh``: a started ``core.gmsh_process.GmshProcess`` (default: one started here). Gmsh
    meshes in that fresh process, where the same input gives the same mesh on every run.

    The timings: "mesh" includes writing mesh.msh, "quality" the element measures, summary and
    checks."""
    from ..core import exports
    from ..core import quality
    from ..core import sizing
    from ..core.gmsh_process import GmshProcess
    from . import refine

    progress = progress or Progress()
    timings = {}
    gmsh = gmsh or GmshProcess.start()
    try:
        t = time.perf_counter()
        refined = refine.refine(dictionary, options, progress.stage("refine"),
                                on_brep=gmsh.preload)
        timings["refine"] = time.perf_counter() - t
        t = time.perf_counter()
        mesh, info = gmsh.mesh(refined, options, progress.stage("mesh"))
    finally:
        gmsh.close()
    write_msh = outdir is not None and "msh" in formats_out
    timings["mesh"] = time.perf_counter() - t
    say = progress.stage("quality")
    t = time.perf_counter()
    elements = quality.element_quality(mesh, options)
    timings["quality"] = time.perf_counter() - t
    if write_msh:
        t = time.perf_counter()
        with writing(os.path.join(outdir, "mesh.msh")) as path:
            exports.write_gmsh(mesh, path)
        timings["mesh"] += time.perf_counter() - t
    t = time.perf_counter()
    summary = quality.summary(mesh, elements, options)
    summary.update(sizing.element_density(summary, refined.min_size,
                                          info.pop("element_floors", None)))
    checks = quality.check_conformity(mesh, dictionary.response_points, refined.tolerance,
                                      elements)
    timings["quality"] += time.perf_counter() - t
    if summary["density_warning"]:
        say(1.0, "warning: " + summary["density_warning"])
    say(1.0, "{elements} elements, lambda {lambda:.1f}, xi {xi:.1f}, tau {tau:.1f}".format(
        **{k: (summary[k] or 0) for k in ("elements", "lambda", "xi", "tau")}))
    return mesh, {"summary": summary, "checks": checks, "timings": timings, "mesher": info,
                  "refinement": refined.report, "elements": elements}, refined


def run(input_path, outdir, options, progress=None, dictionary=None, gmsh=None,
        fine_zones=()):
    """The whole headless job; returns the report dict written to OUTDIR/report.json.
    ``gmsh``: as for ``mesh_dictionary`` (``main`` starts it first, so its imports overlap
    this process's). ``fine_zones``: core.zones.FineZone added to the input's own (the
    command line's --fine-zone).

    OUTDIR gets the whole result or keeps what it had (core.outdir): the files are written
    into a staging folder and swapped in at the end, also when a conformity check fails (the
    report says which). ``outdir`` may be the staging folder of a ResultDir the caller opened
    (main, with the demo's files in it): the caller commits it then."""
    from ..core.outdir import ResultDir

    if ResultDir.of_staging(outdir) is not None:
        return write_result(input_path, outdir, options, progress, dictionary, gmsh,
                            fine_zones)
    with ResultDir(outdir) as result:
        try:
            report = write_result(input_path, result.staging, options, progress, dictionary,
                                  gmsh or _gmsh_in(result.scratch), fine_zones)
        except ConformityError:
            result.commit()
            raise
        result.commit()
    return report


def _final_path(path, folder):
    """The absolute path of ``path`` as it will be once the staging ``folder`` is OUTDIR (the
    demo's input lives there)."""
    from ..core.outdir import ResultDir

    if not path:
        return None
    path = os.path.abspath(path)
    owner = ResultDir.of_staging(folder)
    if owner is not None and path.startswith(os.path.realpath(folder) + os.sep):
        return os.path.join(owner.outdir, os.path.relpath(path, os.path.realpath(folder)))
    return path


def _gmsh_in(folder):
    from ..core.gmsh_process import GmshProcess

    return GmshProcess.start(parent=folder)


def write_result(input_path, outdir, options, progress=None, dictionary=None, gmsh=None,
                 fine_zones=()):
    """run()'s work: every output written into the folder ``outdir`` (a staging folder)."""
    from ..core import bounds
    from ..core import report as report_mod
    from ..core import validation
    from ..core import zones
    from . import kinds

    options.validate()  # OptionError: a caller's options outside their domain
    progress = progress or Progress()
    t0 = time.perf_counter()
    os.makedirs(outdir, exist_ok=True)
    say = progress.stage("load")
    warnings = []
    if dictionary is None:
        dictionary = load_input(input_path, options, warnings)
    dictionary.fine_zones = list(dictionary.fine_zones) + list(fine_zones)
    warnings += validation.check(dictionary)
    fine_zones = zones.resolved(dictionary.fine_zones, dictionary)  # DictionaryError: bad input
    bounds.check(dictionary, options)  # OptionError: too many elements for the cap or memory
    t_load = time.perf_counter() - t0
    progress.loaded(dictionary, options, time.perf_counter() - progress.t0)
    say(1.0, "{}: {} plates, {} rods, {} response points{}".format(
        input_path, len(dictionary.plates), len(dictionary.rods),
        len(dictionary.response_points),
        ", {} warnings".format(len(warnings)) if warnings else ""))
    say(1.0, "kinds: {}".format(kinds.summary(dictionary)))
    for given, zone in zip(dictionary.fine_zones, fine_zones):
        say(1.0, "{}: fine-mesh zone at ({}), size {:g} mm{}, radius {:g} mm".format(
            zone.name, ", ".join("{:g}".format(v) for v in zone.at), zone.size,
            " (t)" if given.size is None else "", zone.radius))
    mesh, result, refined = mesh_dictionary(dictionary, options, progress, outdir,
                                            options.formats, gmsh)
    timings = dict(result["timings"], load=t_load)
    say = progress.stage("report")
    t = time.perf_counter()
    with writing(os.path.join(outdir, "mesh.npz")) as path:
        mesh.save_npz(path)
    exports = write_exports(mesh, dictionary, options, outdir, say)
    source = _final_path(input_path, outdir)
    extra = {"input": source,
             "warnings": warnings, "refinement": result["refinement"],
             "mesher": result["mesher"], "exports": exports,
             "plate_kinds": kinds.plate_kinds(dictionary),
             "thickness_defaults": thickness_defaults(mesh, dictionary, options, say)}
    if fine_zones:
        extra["fine_zones"] = zones.zone_rows(mesh, fine_zones, result["elements"],
                                              refined.fine_zones or None)
    timings["total"] = time.perf_counter() - progress.t0  # for the page's timings table
    with writing(os.path.join(outdir, "report.html")) as path:
        report_mod.write_report_html(path, mesh, result["elements"], options=options,
                                     timings=timings, summary=result["summary"],
                                     checks=result["checks"], source=source,
                                     render=options.render, extra=extra)
    timings["report"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - progress.t0
    timings["cpu_main"] = time.process_time()  # this process, from its start
    if resource is not None:  # finished child processes (the Gmsh process and forked copies)
        children = resource.getrusage(resource.RUSAGE_CHILDREN)
        timings["cpu_children"] = children.ru_utime + children.ru_stime
    with writing(os.path.join(outdir, "report.json")) as path:
        report = report_mod.write_report_json(path, result["summary"], result["checks"],
                                              timings, options, extra)
    say(1.0, "report written in {:.2f} s".format(time.perf_counter() - t))
    failed = [name for name, entry in result["checks"].items() if not entry["passed"]]
    if failed:
        raise ConformityError("conformity check failed: {}".format(", ".join(
            "{} ({} found)".format(n, result["checks"][n]["count"]) for n in failed)), report)
    return report


def write_exports(mesh, dictionary, options, outdir, say):
    """The exports --format asks for beside mesh.msh, with their summaries: solver decks
    (core.exports) and mesh.FCStd, a FreeCAD FEM analysis (app.fem_export)."""
    from ..core import exports as exports_mod

    exports = {}
    solver = {"default_thickness": options.default_thickness,
              "default_profile": options.default_profile}
    for fmt in options.formats:
        if fmt == "msh":
            exports[fmt] = "mesh.msh"
            continue
        path = os.path.join(outdir, ("mesh.FCStd" if fmt == "fcstd" else "mesh." + fmt))
        with writing(path):
            if fmt == "fcstd":
                from . import fem_export

                summary = fem_export.write_fcstd(mesh, path, dictionary=dictionary, **solver)
                for note in summary["notes"]:
                    say(1.0, "mesh.FCStd: " + note)
            else:
                summary = exports_mod.export(mesh, path, dictionary=dictionary, **solver)
        exports[fmt] = {"file": os.path.basename(path), "summary": summary}
    return exports


def thickness_defaults(mesh, dictionary, options, say):
    """The plates the input gives no thickness, which the exports give the default: counted
    and listed for report.json, and said on stderr."""
    from ..core import exports as exports_mod

    plates = exports_mod.plates_without_thickness(mesh, dictionary)
    if plates:
        more = " ... ({} more)".format(len(plates) - 30) if len(plates) > 30 else ""
        say(1.0, "{} plates have no thickness and get {:g} mm (--default-thickness): {}{}"
            .format(len(plates), options.default_thickness, " ".join(plates[:30]), more))
    return {"count": len(plates), "thickness": options.default_thickness, "plates": plates}


@contextlib.contextmanager
def writing(path):
    """Yields ``path``; an OSError while writing it names it (numpy and the writers raise
    ENOSPC without a file name)."""
    try:
        yield path
    except OSError as exc:
        if exc.filename:
            raise
        raise OSError(exc.errno, exc.strerror or str(exc), path) from None


class ConformityError(RuntimeError):
    def __init__(self, message, report):
        super().__init__(message)
        self.report = report


def _add_options(parser):
    """The mesh options, made from MeshOptions' table (core.options.OPTIONS): each value is
    checked against its domain as it is parsed."""
    from ..core.options import OPTIONS

    defaults = MeshOptions()
    g = parser.add_argument_group("mesh options (defaults are the best measured)")
    for name, option in OPTIONS.items():
        default = getattr(defaults, name)
        if option.domain.kind is bool:
            g.add_argument(option.flag, dest=name, action="store_true", help="{}: {}".format(
                "turn off" if default else "turn on", option.meaning))
            continue
        shown = ",".join(str(v) for v in default) if option.domain.each else default
        g.add_argument(option.flag, dest=name, type=_parser_of(option), default=default,
                       metavar=_metavar(option.domain), help="{} ({}{}{})".format(
                           option.meaning, option.domain.allowed(),
                           " " + option.unit if option.unit else "",
                           "" if shown in (None, "") else "; default {}".format(shown))
                       .replace("%", "%%"))
    parser.add_argument("--progress-format", choices=["text", "json"], default="text",
                        help="stderr progress as text lines or one JSON object a line")
    parser.add_argument("--fine-zone", dest="fine_zones", action="append", type=_fine_zone,
                        metavar="X,Y,Z[,SIZE[,RADIUS]]",
                        help="a fine-mesh zone at the point X,Y,Z (mm): elements of SIZE mm "
                        "(default 50; t: the thickness of the plate there) within RADIUS mm "
                        "(default 10 x SIZE); repeatable; added to the input's zones. Write "
                        "--fine-zone=-100,0,0 where X is negative")


def _fine_zone(text):
    """argparse's type= for --fine-zone: core.zones.parse_cli, the error in argparse's terms."""
    from ..core import zones

    try:
        return zones.parse_cli(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _metavar(domain):
    if domain.choices and not domain.each:
        return "{" + ",".join(domain.choices) + "}"
    return "LIST" if domain.each else ("N" if domain.kind is int else "X")


def _parser_of(option):
    """argparse's type= for an option: its domain's parse, the error in argparse's terms."""

    def parse(text):
        from ..core.options import OptionError

        try:
            return option.domain.parse(text)
        except OptionError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parse.__name__ = option.flag
    return parse


class _Parser(argparse.ArgumentParser):
    """Errors in one line, exit 2 (argparse prints the usage first)."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, "{}: bad input: {}\n".format(self.prog, message))


def option_arguments(options):
    """The flags that make options_from_args give back `options` (only what differs from the
    defaults)."""
    from ..core.options import OPTIONS

    default = MeshOptions()
    args = []
    for name, option in OPTIONS.items():
        value = getattr(options, name)
        if value is None or value == getattr(default, name):
            continue
        if option.domain.kind is bool:
            args.append(option.flag)
        elif option.domain.each:
            args += [option.flag, ",".join(str(v) for v in value)]
        else:
            args += [option.flag, str(value)]
    return args


def worker_command(python, cli):
    """The command line of a headless run that another process starts (the GUI's worker):
    isolated (``-I``: neither its working directory, PYTHONPATH nor the user's site-packages on
    sys.path), with worker_environment() and a working directory of the run's own."""
    return [python, "-I", cli]


def worker_environment():
    """What worker_command() needs in its environment: the folders this process finds gmsh
    and numpy in (SHIPMESH_SYS_PATH, appended to the worker's sys.path by bin/shipmesh)."""
    from ..core.gmsh_process import module_folders

    return {"SHIPMESH_SYS_PATH": os.pathsep.join(module_folders())}


def options_from_args(args):
    """MeshOptions of parsed arguments (each value checked as it was parsed; here the minimum
    size against the maximum): OptionError names the option."""
    from ..core.options import OPTIONS

    defaults = MeshOptions()
    values = {}
    for name, option in OPTIONS.items():
        value = getattr(args, name)
        if option.domain.kind is bool:
            value = getattr(defaults, name) != bool(value)
        values[name] = value
    return MeshOptions(**values).validate()


def build_parser():
    parser = _Parser(
        prog="shipmesh", description="Class-compliant quad-dominant shell meshes of ship "
        "structures (FreeCAD + Gmsh).")
    sub = parser.add_subparsers(dest="command", required=True)
    mesh = sub.add_parser("mesh", help="mesh an element dictionary (.json), FreeCAD document "
                          "(.FCStd) or STEP file")
    mesh.add_argument("input")
    mesh.add_argument("-o", "--outdir", required=True, help="folder for mesh.msh, report.json, "
                      "report.html")
    _add_options(mesh)
    demo = sub.add_parser("demo", help="build the bundled sample ship section and mesh it")
    demo.add_argument("-o", "--outdir", default="build/demo")
    demo.add_argument("--elements", type=int, default=12000,
                      help="about how many elements the sample should mesh into (2,000 to "
                      "200,000; default %(default)s)")
    _add_options(demo)
    return parser


def _summary_line(report):
    return ("{elements} elements ({quads} quads, {triangles} triangles), {beams} beams; "
            "eta_bar {eta_bar:.3f}, xi {xi:.1f}, tau {tau:.1f}, lambda {lambda:.1f}, "
            "SICN {sicn:.3f}; {total:.2f} s".format(
                total=report["timings"]["total"],
                **{k: (report.get(k) or 0) for k in ("elements", "quads", "triangles", "beams",
                                                      "eta_bar", "xi", "tau", "lambda",
                                                      "sicn")}))


class Stopped(BaseException):
    """The run was stopped from outside its work (a signal, the time limit): a BaseException,
    so that no ``except Exception`` on the way swallows it."""

    code = EXIT_MESH_FAILED


class Interrupted(Stopped):
    def __init__(self, signum):
        self.code = EXIT_SIGNAL_BASE + signum
        super().__init__("interrupted ({})".format(signal.Signals(signum).name))


class TimeLimitReached(Stopped):
    pass


class RunLimit:
    """SIGINT, SIGTERM and the time limit (SIGALRM, over every stage) raised as Stopped in the
    main thread. The time limit is options.time_limit, or the default scaled to the input
    (DEFAULT_LIMIT_*). A stop comes when Python runs again (an OpenCASCADE call in progress
    finishes first) and is raised again every RAISE_AGAIN seconds until ``calm()``: C++ code
    that runs Python (FreeCAD's module start-up) swallows an exception raised inside it."""

    RAISE_AGAIN = 0.05  # s

    def __init__(self, progress):
        self.progress = progress
        self.stop = None  # the Stopped raised, once a signal came
        self.quiet = False
        self.seconds = None
        self.explicit = False
        self._saved = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGALRM", None)):
                if signum is not None:
                    self._saved[signum] = signal.signal(signum, self._handle)
        self.progress.limit = self
        return self

    def __exit__(self, *exc):
        self.calm()
        for signum, handler in self._saved.items():
            signal.signal(signum, handler)
        self.progress.limit = None

    def calm(self):
        """No stop from now on (the clean-up and the last lines)."""
        self.quiet = True
        self._timer(0)

    def start(self, options, input_path):
        """Arm the limit at the run's start: the option's, else the default for the input
        file's size until the model is loaded."""
        self.explicit = options.time_limit is not None
        if self.explicit:
            self._arm(float(options.time_limit))
            return
        try:
            megabytes = os.path.getsize(input_path) / 1e6 if input_path else 0.0
        except OSError:
            megabytes = 0.0
        self._arm(DEFAULT_LIMIT_BASE + DEFAULT_LIMIT_PER_MB * megabytes)

    def fit(self, dictionary, options, elapsed):
        """The default limit for the loaded model, counted from the run's start."""
        if self.explicit or self.stop is not None or self.quiet:
            return
        items = (len(dictionary.points) + len(dictionary.rods) + len(dictionary.response_points)
                 + sum(len(p.openings) for p in dictionary.plates.values()))
        scale = min(float(options.size_factor), 1.0) ** 2
        self._arm(elapsed + DEFAULT_LIMIT_BASE + DEFAULT_LIMIT_PER_ITEM * items / scale)

    def _arm(self, seconds):
        self.seconds = seconds
        self._timer(max(seconds - (time.perf_counter() - self.progress.t0), 1e-3))

    def _timer(self, seconds):
        if getattr(signal, "SIGALRM", None) in self._saved and hasattr(signal, "setitimer"):
            signal.setitimer(signal.ITIMER_REAL, seconds)

    def _handle(self, signum, frame):
        if self.quiet:
            return
        if self.stop is None and signum == getattr(signal, "SIGALRM", None):
            self.stop = TimeLimitReached(
                "the time limit of {:g} s{} was reached in stage {}; it was at: {}".format(
                    self.seconds, "" if self.explicit else " (the default for this model; "
                    "--time-limit sets it)", self.progress.current, self.progress.last))
        elif self.stop is None:
            self.stop = Interrupted(signum)
        self._timer(self.RAISE_AGAIN)
        raise self.stop


STANDBY = "standby"  # the GUI's warm worker (see standby): not a command users type


def standby(stream=None):
    """The GUI's warm worker: ``shipmesh standby`` imports what a run needs (FreeCAD, Part,
    numpy and this package's modules: 0.25-0.35 s of every run's start here), then waits for
    one command line on stdin (a JSON list of arguments, as for main) and runs it, so the
    Mesh for class panel, which starts one when it opens, meshes as soon as Mesh is clicked.
    An empty or closed stdin ends it (exit 0); a line that is not a list of strings exits 2."""
    from ..freecad_path import ensure_freecad

    ensure_freecad()
    import FreeCAD  # noqa: F401
    import Part  # noqa: F401

    from ..core import exports  # noqa: F401
    from ..core import quality  # noqa: F401
    from ..core import report  # noqa: F401
    from ..core import validation  # noqa: F401
    from ..core import zones  # noqa: F401
    from . import refine  # noqa: F401
    from . import shapes  # noqa: F401

    line = (stream or sys.stdin).readline()
    if not line.strip():
        return EXIT_OK
    try:
        argv = json.loads(line)
    except ValueError:
        argv = None
    if (not isinstance(argv, list) or not all(isinstance(a, str) for a in argv)
            or argv[:1] == [STANDBY]):
        sys.stderr.write("shipmesh standby: expected one line, a JSON list of the arguments "
                         "of a run, got {!r}\n".format(line[:200]))
        return EXIT_BAD_INPUT
    return main(argv)


def main(argv=None):
    """The headless run's entry point: its exit code (docs/CONTRACTS.md)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == [STANDBY]:
        return standby()
    parser = build_parser()
    args = parser.parse_args(argv)
    progress = Progress(args.progress_format)
    with RunLimit(progress) as limit:
        try:
            return _main(args, progress, limit)
        except Stopped as exc:
            progress.emit("error", 1.0, "{}; {}".format(exc, _kept(args.outdir)))
            return exc.code


def _main(args, progress, limit):
    """Options and OUTDIR checked first (exit 2 before any work), the Gmsh process started
    (it imports Gmsh while this process loads FreeCAD), then the job; everything temporary is
    removed on every way out."""
    from ..core.dictionary import DictionaryError
    from ..core.gmsh_process import GmshProcess
    from ..core.options import OptionError
    from ..core.outdir import OutdirError
    from ..core.outdir import ResultDir

    result = ResultDir(args.outdir)
    gmsh = None
    try:
        options = options_from_args(args)
        limit.start(options, getattr(args, "input", None))
        result.open()
        gmsh = GmshProcess.start(parent=result.scratch)
        return _job(args, options, progress, gmsh, result)
    except (DictionaryError, OptionError, OutdirError) as exc:
        progress.emit("error", 1.0, "bad input: {}".format(exc))
        return EXIT_BAD_INPUT
    finally:
        limit.calm()
        if gmsh is not None:
            gmsh.close()  # a run that ended before meshing leaves it waiting
        result.close()


def _job(args, options, progress, gmsh, result):
    """main's work, with its exit code; a result is committed to OUTDIR whole, also when a
    conformity check fails."""
    from ..core.dictionary import DictionaryError
    from ..core.errors import MeshingError
    from ..core.options import OptionError
    from ..core.outdir import describe
    from ..freecad_path import ensure_freecad

    zones = tuple(getattr(args, "fine_zones", None) or ())
    try:
        ensure_freecad()
        try:
            if args.command == "demo":
                from . import demo

                report = demo.run_demo(result.staging, options, args.elements, progress, gmsh,
                                       zones)
            else:
                report = run(args.input, result.staging, options, progress, gmsh=gmsh,
                             fine_zones=zones)
        except ConformityError as exc:
            result.commit()
            progress.emit("error", 1.0, "meshing failed: {}".format(exc))
            return EXIT_MESH_FAILED
        result.commit()
    except (DictionaryError, OptionError) as exc:
        progress.emit("error", 1.0, "bad input: {}".format(exc))
        return EXIT_BAD_INPUT
    except MeshingError as exc:
        progress.emit("error", 1.0, "meshing failed: {}".format(exc))
        return EXIT_MESH_FAILED
    except OSError as exc:
        progress.emit("error", 1.0, "cannot write the result: {}; {}".format(
            describe(exc, result.staging, result.outdir), _kept(args.outdir)))
        return EXIT_MESH_FAILED
    except Exception as exc:  # noqa: B902 - any other failure is a meshing failure, in a line
        progress.emit("error", 1.0, "meshing failed: {}: {}{}".format(
            type(exc).__name__, str(exc).splitlines()[0] if str(exc) else "", _trace()))
        return EXIT_MESH_FAILED
    progress.emit("done", 1.0, _summary_line(report))
    print(os.path.join(args.outdir, "report.html"))
    return EXIT_OK


def _kept(outdir):
    """What a stopped run left in OUTDIR, for its last line."""
    if os.path.isdir(outdir):
        return "{} keeps its previous contents".format(outdir)
    return "nothing written to {}".format(outdir)


def _trace():
    """The traceback of an internal error when SHIPMESH_TRACEBACK=1, else where it was."""
    if os.environ.get("SHIPMESH_TRACEBACK") == "1":
        return "\n" + traceback.format_exc()
    frame = traceback.extract_tb(sys.exc_info()[2])[-1]
    return " (internal error at {}:{}; SHIPMESH_TRACEBACK=1 shows the traceback)".format(
        os.path.basename(frame.filename), frame.lineno)
