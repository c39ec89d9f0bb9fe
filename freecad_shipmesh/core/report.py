"""The run's report: report.json (the numbers, for scripts and benchmarks) and report.html (one
self-contained page, images embedded, for the engineer who must find the few bad places).

The indicators come from ``core.quality``; this module only serialises and draws them. Drawing
uses matplotlib's Agg backend and never opens a window.
"""

import base64
import dataclasses
import datetime
import html
import io
import json
import math
import os
import pathlib

import numpy as np

from . import quality as quality_mod
from .options import MeshOptions

TIMING_KEYS = ("load", "refine", "mesh", "quality", "total")
RENDER_LIMIT = 60_000  # above this many shells the view shows only the bad ones filled
TABLE_LIMIT = 50  # rows of the defect and plate tables

# Figures to beat (DOMAIN.md); None where the source gives no value.
TARGETS = [
    {"label": "seed paper G1", "key": "G1", "eta_bar": 0.93, "xi": 80, "tau": 4, "lambda": 97,
     "sicn": 0.94, "elements": 11909},
    {"label": "seed paper G2", "key": "G2", "eta_bar": 0.91, "xi": 67, "tau": 10, "lambda": 89,
     "sicn": 0.88, "elements": 6549},
    {"label": "seed paper G3", "key": "G3", "eta_bar": 0.94, "xi": 49, "tau": 6, "lambda": 95,
     "sicn": 0.93, "elements": 128093},
    {"label": "NAPA Steel G1 (by hand)", "key": "G1", "eta_bar": 0.99, "xi": 95, "tau": 1,
     "lambda": 99, "sicn": None, "elements": 18481},
    {"label": "seed code here G1", "key": "G1", "eta_bar": 0.922, "xi": 74.8, "tau": 5.4,
     "lambda": 96.2, "sicn": 0.947, "elements": 12051},
    {"label": "seed code here G2", "key": "G2", "eta_bar": 0.865, "xi": 53.8, "tau": 11.4,
     "lambda": 90.6, "sicn": 0.898, "elements": 7996},
    {"label": "seed code here W1", "key": "W1", "eta_bar": 0.866, "xi": 52.2, "tau": 12.5,
     "lambda": 90.2, "sicn": 0.923, "elements": 6247},
    {"label": "FreeCAD FEM G1", "key": "G1", "eta_bar": None, "xi": 51, "tau": 4.3,
     "lambda": 83.7, "sicn": None, "elements": None},
    {"label": "FreeCAD FEM G2", "key": "G2", "eta_bar": None, "xi": 60.8, "tau": 10.8,
     "lambda": 81.1, "sicn": None, "elements": None},
]
REFERENCE_FILES = {"geometrydata1": "G1", "geometrydata2": "G2", "warpedgeometrydata1": "W1"}
INDICATORS = [
    ("eta_bar", "eta bar (mean eta of quads)", "{:.3f}", "higher"),
    ("xi", "xi: % regular quads", "{:.1f}", "higher"),
    ("tau", "tau: % triangles", "{:.1f}", "lower"),
    ("lambda", "lambda: % cs-conforming", "{:.1f}", "higher"),
    ("sicn", "SICN (mean)", "{:.3f}", "higher"),
    ("elements", "shell elements", "{:,.0f}", None),
]
COLOURS = {
    "regular": "#43a047",
    "other": "#d8d8d8",
    "bad": "#e53935",
    "degenerate": "#ff00ff",
    "beam": "#0d2b8c",
    "edge": "#505050",
}


# --- JSON ---------------------------------------------------------------------------------------


def jsonable(value):
    """``value`` as plain JSON types: numpy scalars and arrays unpacked, NaN and infinities None,
    dict keys strings, options dataclasses as dicts."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, set)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if hasattr(value, "to_dict"):
        return jsonable(value.to_dict())
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return jsonable(dataclasses.asdict(value))
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return str(value)


def _options_dict(options):
    if options is None:
        options = MeshOptions()
    return jsonable(options)


def _timings_dict(timings):
    out = {key: None for key in TIMING_KEYS}
    out.update(jsonable(dict(timings or {})))
    return out


def report_dict(summary, checks=None, timings=None, options=None, extra=None):
    """The report as a JSON-ready dict: the summary's keys (elements, quads, triangles, nodes,
    beams, eta_bar, xi, tau, lambda, sicn, ..., plates, defects) plus checks, timings
    {load, refine, mesh, quality, total, ...} (seconds; None where not measured), options and
    whatever ``extra`` adds (e.g. input, version)."""
    out = jsonable(summary)
    out["checks"] = jsonable(checks or {})
    out["timings"] = _timings_dict(timings)
    out["options"] = _options_dict(options)
    if extra:
        out.update(jsonable(extra))
    return out


def write_report_json(path, summary, checks=None, timings=None, options=None, extra=None):
    """Write report.json (strict JSON: no NaN) and return the dict written."""
    data = report_dict(summary, checks, timings, options, extra)
    text = json.dumps(data, indent=1, allow_nan=False)
    pathlib.Path(path).write_text(text + "\n", encoding="utf-8")
    return data


# --- figures ------------------------------------------------------------------------------------


def _figure_class():
    """matplotlib's Figure, drawn through an Agg canvas: no pyplot, so no global backend switch
    inside FreeCAD's GUI."""
    from matplotlib.figure import Figure

    return Figure


def _png(fig, dpi=100):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, pil_kwargs={"compress_level": 4})
    return buffer.getvalue()


def _paths(polylines, closed):
    """matplotlib Paths of an (n, k, 2) array of polylines (closed: a CLOSEPOLY is added), built
    without the per-path validation of Path(): that validation is most of the cost of a 13,000
    polygon collection. Same paths as PolyCollection / LineCollection make."""
    from matplotlib.path import Path

    polylines = np.asarray(polylines, dtype=float)
    codes = None
    if closed:
        polylines = np.concatenate([polylines, polylines[:, :1]], axis=1)
        codes = np.full(polylines.shape[1], Path.LINETO, dtype=Path.code_type)
        codes[0] = Path.MOVETO
        codes[-1] = Path.CLOSEPOLY
    fast = getattr(Path, "_fast_from_codes_and_verts", None)
    if fast is None:  # a matplotlib without it: the public constructor
        return [Path(xy, codes) for xy in polylines]
    return [fast(xy, codes) for xy in polylines]


def _collection(polylines, closed, **kwargs):
    """One PathCollection of the polylines: drawn exactly as a PolyCollection (closed) or a
    LineCollection (open) of the same vertices, built several times faster."""
    from matplotlib.collections import PathCollection

    if not closed:
        kwargs.setdefault("facecolors", "none")
    return PathCollection(_paths(polylines, closed), **kwargs)


def _limit_lines(ax, lines):
    for x, colour, style, label in lines:
        ax.axvline(x, color=colour, linestyle=style, linewidth=1.2, label=label)


def _stacked(ax, series, bins):
    """Stacked histogram as one filled step outline per series: a handful of artists instead of
    a patch per bar, which is what keeps the report fast. The StepPatch is what ``ax.stairs``
    makes, added without its data-limit update (the limits are set here)."""
    from matplotlib.patches import StepPatch

    base = np.zeros(len(bins) - 1)
    for values, colour, label in series:
        counts = np.histogram(np.asarray(values, dtype=float), bins=bins)[0].astype(float)
        if not counts.any():
            continue
        ax.add_artist(StepPatch(base + counts, bins, baseline=base.copy(), fill=True,
                                linewidth=0, facecolor=colour, label=label))
        base = base + counts
    ax.set_xlim(bins[0], bins[-1])
    ax.set_ylim(0.0, max(float(base.max()), 1.0) * 1.08)


HISTOGRAM_PANELS = (("Corner angles", "angle (degrees)"),
                    ("Edge ratio (shortest / longest)", "edge ratio"),
                    ("eta of quads", "eta"),
                    ("SICN (signed inverse condition number)", "SICN"))


def histogram_figure():
    """The histograms' figure before any data: 2 x 2 titled, labelled panels. Laying it out is a
    third of the histograms' cost, so the background renderer does it while it waits."""
    fig = _figure_class()(figsize=(11.0, 6.8))
    fig.subplots_adjust(left=0.07, right=0.985, bottom=0.08, top=0.95, wspace=0.18, hspace=0.32)
    axes = []
    for position, (title, xlabel) in enumerate(HISTOGRAM_PANELS, start=1):
        ax = fig.add_subplot(2, 2, position)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel(xlabel, fontsize=9)
        ax.set_ylabel("count", fontsize=9)
        ax.tick_params(labelsize=8)
        axes.append(ax)
    return fig, axes


def histograms_png(quality, options=None, figure=None):
    """PNG bytes of one 2 x 2 figure: corner angle, edge ratio, eta and SICN histograms, with the
    class limits drawn as vertical lines (one figure: a quarter of the drawing overhead).
    ``figure``: an unused ``histogram_figure()`` to draw into (default: a new one)."""
    options = options or MeshOptions()
    fig, axes = figure or histogram_figure()
    is_quad = quality.is_quad
    quad_colour, tri_colour = "#5c8fd6", "#f0a030"

    top = 180.0
    if quality.n_elements:
        top = max(top, float(np.nanmax(quality.angles)))
    ax = axes[0]
    _stacked(ax, [(quality.angles[is_quad].reshape(-1), quad_colour, "quad corners"),
                  (quality.angles[~is_quad, :3].reshape(-1), tri_colour, "triangle corners")],
             np.arange(0.0, top + 2.5, 2.5))
    _limit_lines(ax, [(quality_mod.CS_MIN_ANGLE, "red", "-", "class limits 45 / 135"),
                      (quality_mod.CS_MAX_ANGLE, "red", "-", None),
                      (quality_mod.REGULAR_MIN_ANGLE, "green", "--", "regular quad 80 / 100"),
                      (quality_mod.REGULAR_MAX_ANGLE, "green", "--", None),
                      (options.degenerate_angle, "magenta", ":", "degenerate triangle")])
    ax.legend(fontsize=7, loc="upper left", framealpha=0.8)

    ax = axes[1]
    _stacked(ax, [(quality.edge_ratio[is_quad], quad_colour, "quads"),
                  (quality.edge_ratio[~is_quad], tri_colour, "triangles")],
             np.linspace(0.0, 1.0, 51))
    _limit_lines(ax, [(quality_mod.CS_QUAD_RATIO, "red", "-", "quad limit 1/3"),
                      (quality_mod.CS_TRIANGLE_RATIO, "red", "--", "triangle limit 1/5"),
                      (options.degenerate_ratio, "magenta", ":", "degenerate triangle")])
    ax.legend(fontsize=7, loc="upper left", framealpha=0.8)

    ax = axes[2]
    _stacked(ax, [(quality.eta[is_quad], quad_colour, "quads")], np.linspace(0.0, 1.0, 51))
    regular_eta = 1.0 - (quality_mod.REGULAR_MAX_ANGLE - 90.0) / 90.0
    class_eta = 1.0 - (quality_mod.CS_MAX_ANGLE - 90.0) / 90.0
    lines = [(class_eta, "red", "-", "class angle limit (eta 0.5)"),
             (regular_eta, "green", "--", "regular (eta > 0.889)")]
    if quality.n_quads:
        lines.append((float(np.mean(quality.eta[is_quad])), "black", ":", "eta bar"))
    _limit_lines(ax, lines)
    ax.legend(fontsize=7, loc="upper left", framealpha=0.8)

    low = min(0.0, float(np.min(quality.sicn))) if quality.n_elements else 0.0
    ax = axes[3]
    _stacked(ax, [(quality.sicn[is_quad], quad_colour, "quads"),
                  (quality.sicn[~is_quad], tri_colour, "triangles")],
             np.linspace(low, 1.0, 51))
    lines = [(0.0, "red", "-", "inverted (<= 0)")]
    if quality.n_elements:
        lines.append((float(np.mean(quality.sicn)), "black", ":", "mean"))
    _limit_lines(ax, lines)
    ax.legend(fontsize=7, loc="upper left", framealpha=0.8)
    return _png(fig, dpi=90)


def _view_axes(elevation=25.0, azimuth=-60.0):
    """Unit vectors (right, up, towards the viewer) of an orthographic view from the given
    elevation and azimuth (degrees, matplotlib's convention; z is up as in a ship's frame)."""
    el, az = math.radians(elevation), math.radians(azimuth)
    towards = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    right = np.cross(np.array([0.0, 0.0, 1.0]), towards)
    right /= np.linalg.norm(right)
    up = np.cross(towards, right)
    return right, up, towards


def _shade(colours, normals, towards):
    light = 0.55 + 0.45 * np.abs(normals @ towards)
    return np.clip(colours * light[:, None], 0.0, 1.0)


def view_figure(elevation=25.0, azimuth=-60.0):
    """The mesh view's figure before any data: one borderless, equal-aspect axes with the colour
    legend and the x / y / z triad (its height is set when the mesh's extent is known)."""
    from matplotlib.patches import Patch

    right, up, _ = _view_axes(elevation, azimuth)
    fig = _figure_class()(figsize=(11.0, 6.0))
    ax = fig.add_axes([0.0, 0.0, 1.0, 1.0])
    ax.set_axis_off()
    ax.set_aspect("equal")
    _axis_triad(ax, right, up)
    handles = [Patch(color=COLOURS["regular"], label="regular quad"),
               Patch(color=COLOURS["other"], label="other conforming"),
               Patch(color=COLOURS["bad"], label="non-conforming"),
               Patch(color=COLOURS["degenerate"], label="degenerate triangle"),
               Patch(color=COLOURS["beam"], label="beam")]
    ax.legend(handles=handles, loc="upper right", fontsize=8, framealpha=0.85)
    return fig, ax, (elevation, azimuth)


def render_mesh_png(mesh, quality, limit=RENDER_LIMIT, elevation=25.0, azimuth=-60.0, seed=0,
                    figure=None):
    """PNG bytes of an orthographic, painter-sorted view of the mesh and a note saying what is
    drawn. Colours: non-conforming red, degenerate triangles magenta, regular quads green, other
    elements light grey, beams dark blue. Above ``limit`` shells only the non-conforming ones are
    filled, over the edges of a random subsample of the others.

    The projection and depth sort are done in numpy and drawn as one 2D path collection: the
    same picture as mplot3d's Poly3DCollection, whose per-polygon Python sort is too slow here.
    ``figure``: an unused ``view_figure()`` of the same elevation and azimuth (default: new)."""
    from matplotlib import colors as mcolors

    if figure is None or figure[2] != (elevation, azimuth):
        figure = view_figure(elevation, azimuth)
    fig, ax, _ = figure
    right, up, towards = _view_axes(elevation, azimuth)
    n_quads = quality.n_quads
    cells = np.zeros((quality.n_elements, 4), dtype=np.int64)
    cells[:n_quads] = mesh.quads
    if quality.n_triangles:
        cells[n_quads:, :3] = mesh.triangles
        cells[n_quads:, 3] = mesh.triangles[:, 2]  # a repeated corner closes the triangle
    screen = np.stack([mesh.nodes @ right, mesh.nodes @ up], axis=1)
    depth = mesh.nodes @ towards

    bad = ~quality.conforming
    category = np.where(quality.regular, 1, 0)
    category = np.where(bad, 2, category)
    category = np.where(quality.degenerate, 3, category)
    palette = np.array([mcolors.to_rgb(COLOURS[k])
                        for k in ("other", "regular", "bad", "degenerate")])

    filled = np.arange(quality.n_elements)
    wire = np.zeros(0, dtype=np.int64)
    rng = np.random.default_rng(seed)
    if quality.n_elements > limit:
        filled = np.flatnonzero(bad)
        if len(filled) > limit:
            filled = np.sort(rng.choice(filled, limit, replace=False))
        others = np.flatnonzero(~bad)
        room = max(limit - len(filled), 0)
        wire = np.sort(rng.choice(others, min(room, len(others)), replace=False))
        note = ("{:,} shell elements exceed the drawing limit of {:,}: shown are {:,} "
                "non-conforming elements (filled) and the edges of a random {:,} of the {:,} "
                "others.").format(quality.n_elements, limit, len(filled), len(wire), len(others))
    else:
        note = "All {:,} shell elements and {:,} beams drawn.".format(quality.n_elements,
                                                                      len(mesh.beams))

    u_all = screen[:, 0] if len(screen) else np.zeros(1)
    v_all = screen[:, 1] if len(screen) else np.zeros(1)
    width = float(np.ptp(u_all)) or 1.0
    height = float(np.ptp(v_all)) or 1.0
    fig_w = 11.0
    fig_h = float(np.clip(fig_w * height / width, 4.0, 9.0))
    fig.set_size_inches(fig_w, fig_h)
    pad = 0.03 * max(width, height)
    ax.set_xlim(u_all.min() - pad, u_all.max() + pad)
    ax.set_ylim(v_all.min() - pad, v_all.max() + pad)

    # The limits are fixed above, so the collections skip the data-limit update (autolim).
    drawn = len(filled) + len(wire)
    linewidth = 0.35 if drawn < 3000 else 0.2 if drawn < 15000 else 0.1
    if len(wire):
        segments = screen[cells[wire]]
        ax.add_collection(_collection(np.concatenate([segments, segments[:, :1]], axis=1),
                                      False, edgecolors="#9a9a9a", linewidths=0.15, zorder=1),
                          autolim=False)
    if len(filled):
        polygons = cells[filled]
        order = np.argsort(depth[polygons].mean(axis=1), kind="stable")  # far to near
        polygons, chosen = polygons[order], filled[order]
        points = mesh.nodes[polygons]
        normals = np.cross(points[:, 2] - points[:, 0], points[:, 3] - points[:, 1])
        tri = chosen >= n_quads
        normals[tri] = np.cross(points[tri, 1] - points[tri, 0], points[tri, 2] - points[tri, 0])
        normals = normals / np.maximum(np.linalg.norm(normals, axis=1), 1e-300)[:, None]
        faces = _shade(palette[category[chosen]], normals, towards)
        ax.add_collection(_collection(screen[polygons], True, facecolors=faces,
                                      edgecolors=COLOURS["edge"], linewidths=linewidth,
                                      zorder=2), autolim=False)
    if len(mesh.beams):
        ax.add_collection(_collection(screen[mesh.beams], False, edgecolors=COLOURS["beam"],
                                      linewidths=1.2, zorder=3), autolim=False)
    return _png(fig, dpi=100), note


def _axis_triad(ax, right, up):
    """Small x / y / z arrows in the lower left corner, so the view's orientation is readable
    (drawn above the beams, below the legend)."""
    origin = np.array([0.06, 0.08])
    for axis, name in enumerate("xyz"):
        unit = np.zeros(3)
        unit[axis] = 1.0
        d = np.array([unit @ right, unit @ up]) * 0.05
        ax.annotate("", xy=origin + d, xytext=origin, xycoords="axes fraction",
                    arrowprops={"arrowstyle": "->", "color": "black", "lw": 1.0}, zorder=3.5)
        ax.annotate(name, xy=origin + 1.25 * d, xycoords="axes fraction", fontsize=9,
                    ha="center", va="center", zorder=3.5)


# --- drawing in a background process ------------------------------------------------------------

RENDER_TIMEOUT = 900.0  # s a background renderer may take before the report is drawn in-process
_WORKER_CODE = "from freecad_shipmesh.core import report; report.serve()"
_PACKAGE_ROOT = str(pathlib.Path(__file__).resolve().parents[2])


def _prepare_worker():
    """What the background renderer does while it waits: import matplotlib, lay out the two
    empty figures and draw each once, so that fonts, text layout, tick objects and the PNG
    encoder are ready when the mesh comes (0.1 s less at the end of the run for 0.17 s of CPU
    while the caller meshes; drawing again after the data is added gives the same bytes as a
    fresh figure)."""
    histograms = histogram_figure()
    _png(histograms[0], dpi=90)
    view = view_figure()
    _png(view[0], dpi=100)
    return {"histograms": histograms, "view": view}


def serve(stdin=None, stdout=None):
    """The background renderer's main loop (one job): read a pickled {"mesh", "quality",
    "options", "render"} from stdin, write a pickled {"view": (png, note) or None,
    "histograms": png or None} (or {"error": traceback}) to stdout. Nothing else may reach the
    result stream: the process's own stdout is pointed at its stderr."""
    import pickle
    import sys
    import traceback

    if stdout is None:
        stdout = os.fdopen(os.dup(1), "wb")
        os.dup2(2, 1)
        sys.stdout = sys.stderr
    stdin = stdin if stdin is not None else sys.stdin.buffer
    try:
        figures = _prepare_worker()
    except Exception:  # noqa: BLE001 - reported to the parent, which then draws in-process
        figures = None
    try:
        job = pickle.load(stdin)
    except EOFError:  # the run ended without a mesh (bad input, meshing failed)
        return
    try:
        figures = figures or {"histograms": None, "view": None}
        mesh, quality, options = job["mesh"], job["quality"], job["options"]
        result = {"view": None, "histograms": None}
        if quality.n_elements:
            if job["render"]:
                result["view"] = render_mesh_png(mesh, quality, figure=figures["view"])
            result["histograms"] = histograms_png(quality, options, figure=figures["histograms"])
    except Exception:  # noqa: BLE001 - any failure goes back to the parent as text
        result = {"error": traceback.format_exc()}
    pickle.dump(result, stdout, protocol=pickle.HIGHEST_PROTOCOL)
    stdout.flush()


class Renderer:
    """report.html's two pictures drawn by a separate Python process, so that importing
    matplotlib (0.6 s CPU), laying out the figures and drawing them run on the other core while
    the caller refines, meshes and writes its files.

    ``Renderer.start()`` as early as possible (the process imports matplotlib and waits);
    ``submit(mesh, quality, options, render)`` when the mesh is measured (returns at once: a
    thread feeds the pipe); ``pictures()`` waits for the PNGs and returns the dict that
    ``write_report_html(pictures=...)`` takes. When no process was started (``mode`` says
    why) or it failed (crashed, timed out: ``error`` says how), ``pictures()`` returns None and
    the report is drawn in-process as before: the pictures are the same bytes either way."""

    def __init__(self, process=None, mode=None):
        self.process = process
        self.mode = mode or ("background process" if process is not None else "in-process")
        self.error = None  # why a started process delivered nothing
        self._stderr = None
        self._feeder = None
        self._result = None

    @classmethod
    def start(cls):
        """A renderer process when it can help, else a Renderer whose ``pictures()`` is None
        (the report is then drawn in-process; ``mode`` says why). It helps wherever this
        process may use 2 CPUs, even busy ones (measured on G1 with 0, 1 and 2 other CPU-bound
        jobs on 2 cores: benchmarks/PROFILE.md); on 1 CPU it would only add its own start.
        SHIPMESH_RENDER_PROCESS=0 switches it off; it is never started when this interpreter
        is not a plain python (inside FreeCAD's GUI)."""
        import subprocess
        import sys
        import tempfile

        if os.environ.get("SHIPMESH_RENDER_PROCESS", "1") == "0":
            return cls(mode="in-process (SHIPMESH_RENDER_PROCESS=0)")
        if not os.path.basename(sys.executable or "").startswith("python"):
            return cls(mode="in-process ({} is not a python interpreter)".format(
                sys.executable))
        try:
            cpus = len(os.sched_getaffinity(0))
        except AttributeError:
            cpus = os.cpu_count() or 1
        if cpus < 2:
            return cls(mode="in-process (one CPU)")
        env = dict(os.environ)
        env.setdefault("OPENBLAS_NUM_THREADS", "1")  # numpy's BLAS threads would only spin
        env["PYTHONPATH"] = os.pathsep.join([_PACKAGE_ROOT] + [
            p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
        stderr = tempfile.TemporaryFile()
        try:
            process = subprocess.Popen([sys.executable, "-c", _WORKER_CODE],
                                       stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                       stderr=stderr, env=env, close_fds=True)
        except OSError as exc:
            stderr.close()
            return cls(mode="in-process (could not start the renderer: {})".format(exc))
        renderer = cls(process)
        renderer._stderr = stderr
        return renderer

    def submit(self, mesh, quality, options=None, render=True):
        """Hand the measured mesh to the process (pickled and written by a thread)."""
        import pickle
        import threading

        if self.process is None or self._feeder is not None:
            return
        job = {"mesh": mesh, "quality": quality, "options": options, "render": bool(render)}

        def feed():
            try:
                self.process.stdin.write(pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL))
                self.process.stdin.close()
            except (OSError, ValueError, pickle.PicklingError) as exc:
                self.error = "could not hand the mesh to the renderer: {}".format(exc)

        self._feeder = threading.Thread(target=feed, name="shipmesh-render-feed", daemon=True)
        self._feeder.start()

    def pictures(self, timeout=RENDER_TIMEOUT):
        """{"view": (png, note) or None, "histograms": png or None} from the process, or None
        (``error`` says why) when it did not deliver within ``timeout`` seconds."""
        import pickle
        import threading

        if self._result is not None or self.process is None or self._feeder is None:
            return self._result
        out = {}

        def read():
            try:
                out["data"] = self.process.stdout.read()
            except (OSError, ValueError) as exc:
                out["exc"] = exc

        reader = threading.Thread(target=read, name="shipmesh-render-read", daemon=True)
        reader.start()
        reader.join(timeout)
        self._feeder.join(1.0)
        if reader.is_alive():
            self.error = "the renderer took more than {:.0f} s".format(timeout)
            self.close()
            return None
        self.process.wait()
        result = None
        if out.get("data"):
            try:
                result = pickle.loads(out["data"])
            except (pickle.UnpicklingError, EOFError, ValueError, TypeError) as exc:
                self.error = "unreadable renderer result: {}".format(exc)
        if result is None and self.error is None:
            self.error = "the renderer exited with code {}: {}".format(
                self.process.returncode, self._stderr_tail())
        elif result is not None and "error" in result:
            self.error = "the renderer failed: {}".format(result["error"].strip()[-600:])
            result = None
        self._result = result
        self.close()
        return result

    def _stderr_tail(self):
        if self._stderr is None:
            return ""
        try:
            self._stderr.seek(0)
            return self._stderr.read()[-600:].decode("utf-8", "replace").strip()
        except (OSError, ValueError):
            return ""

    def close(self):
        """Stop the process if it still runs (the run ended without asking for pictures)."""
        process, self.process = self.process, None
        if process is not None:
            if process.poll() is None:
                process.kill()
            process.wait()
            for stream in (process.stdin, process.stdout):
                try:
                    stream.close()
                except (OSError, ValueError):
                    pass
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None


# --- HTML ---------------------------------------------------------------------------------------

_CSS = """
body { font-family: sans-serif; margin: 1.5em; color: #222; max-width: 1400px; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.4em 0; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: right; }
th { background: #f0f0f0; } td.l, th.l { text-align: left; }
.mine { background: #fff7d6; font-weight: bold; } .match { background: #e8f1ff; }
.pass { color: #1b7f2a; font-weight: bold; } .fail { color: #c62828; font-weight: bold; }
.note { color: #555; font-size: 0.85em; } .grid img { margin: 0.3em; border: 1px solid #ddd; }
code { font-size: 0.85em; }
"""


def _e(value):
    return html.escape(str(value))


def _fmt(value, spec="{:.3g}"):
    if value is None:
        return "&ndash;"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float)):
        if isinstance(value, float) and not math.isfinite(value):
            return "&ndash;"
        return _e(spec.format(value))
    return _e(value)


def _img(png, alt, width=None):
    style = ' style="max-width:100%{}"'.format(";width:{}px".format(width) if width else "")
    return '<img alt="{}" src="data:image/png;base64,{}"{}>'.format(
        _e(alt), base64.b64encode(png).decode("ascii"), style)


def reference_key(source):
    """Which reference geometry (G1, G2, W1) a source path is, or None."""
    if not source:
        return None
    stem = pathlib.Path(str(source)).stem.lower()
    return REFERENCE_FILES.get(stem)


def _indicator_table(summary, key):
    targets = sorted(TARGETS, key=lambda t: t["key"] != key) if key else TARGETS
    head = ['<th class="l">indicator</th>', '<th class="mine">this mesh</th>']
    for target in targets:
        cls = ' class="match"' if key and target["key"] == key else ""
        head.append("<th{}>{}</th>".format(cls, _e(target["label"])))
    rows = ["<tr>{}</tr>".format("".join(head))]
    for name, label, spec, better in INDICATORS:
        cells = ['<td class="l">{}{}</td>'.format(
            _e(label), " ({} is better)".format(better) if better else ""),
            '<td class="mine">{}</td>'.format(_fmt(summary.get(name), spec))]
        for target in targets:
            cls = ' class="match"' if key and target["key"] == key else ""
            cells.append("<td{}>{}</td>".format(cls, _fmt(target.get(name), spec)))
        rows.append("<tr>{}</tr>".format("".join(cells)))
    return "<table>{}</table>".format("".join(rows))


def _key_value_table(pairs):
    rows = ['<tr><th class="l">{}</th><td>{}</td></tr>'.format(_e(k), v) for k, v in pairs]
    return "<table>{}</table>".format("".join(rows))


def _more_table(summary):
    spec = [("nodes", "{:,.0f}"), ("beams", "{:,.0f}"), ("quads", "{:,.0f}"),
            ("triangles", "{:,.0f}"), ("min_sicn", "{:.3f}"), ("conforming_area", "{:.2f} %"),
            ("non_conforming", "{:,.0f}"), ("degenerate", "{:,.0f}"),
            ("defect_clusters", "{:,.0f}"), ("min_angle", "{:.1f}"), ("max_angle", "{:.1f}"),
            ("min_edge_ratio", "{:.3f}")]
    return _key_value_table([(k, _fmt(summary.get(k), f)) for k, f in spec])


def _checks_table(checks):
    if not checks:
        return '<p class="note">No conformity checks were run.</p>'
    rows = ['<tr><th class="l">check</th><th>result</th><th>count</th>'
            '<th class="l">what it asks</th><th class="l">first examples</th></tr>']
    for name, entry in checks.items():
        passed = entry.get("passed")
        examples = "<br>".join("<code>{}</code>".format(_e(json.dumps(jsonable(x))))
                               for x in entry.get("examples", [])[:3])
        extra = entry.get("exempt_rods")
        if extra:
            examples += '<br><span class="note">exempt rods (on no plate): {}</span>'.format(
                _e(", ".join(extra[:20]) + (" ..." if len(extra) > 20 else "")))
        rows.append('<tr><td class="l">{}</td><td class="{}">{}</td><td>{}</td>'
                    '<td class="l">{}</td><td class="l">{}</td></tr>'.format(
                        _e(name), "pass" if passed else "fail", "passed" if passed else "FAILED",
                        _fmt(entry.get("count"), "{:,}"), _e(entry.get("description", "")),
                        examples))
    return "<table>{}</table>".format("".join(rows))


def _defect_table(defects):
    if not defects:
        return "<p>No non-conforming element: nothing to idealise by hand.</p>"
    head = ("rank", "elements", "quads", "triangles", "degenerate", "area (mm2)", "centre (mm)",
            "radius (mm)", "plates", "worst eta", "min angle", "max angle", "min edge ratio",
            "min SICN")
    rows = ["<tr>{}</tr>".format("".join("<th>{}</th>".format(_e(h)) for h in head))]
    for d in defects[:TABLE_LIMIT]:
        centre = ", ".join(_fmt(c, "{:.0f}") for c in d["centre"])
        plates = d["plates"][:6]
        plate_text = ", ".join(plates) + (" ..." if len(d["plates"]) > 6 else "")
        cells = [_fmt(d["rank"], "{}"), _fmt(d["elements"], "{:,}"), _fmt(d["quads"], "{}"),
                 _fmt(d["triangles"], "{}"), _fmt(d["degenerate"], "{}"),
                 _fmt(d["area"], "{:,.0f}"), centre, _fmt(d["radius"], "{:,.0f}"),
                 _e(plate_text), _fmt(d["worst_eta"], "{:.3f}"), _fmt(d["min_angle"], "{:.1f}"),
                 _fmt(d["max_angle"], "{:.1f}"), _fmt(d["min_edge_ratio"], "{:.3f}"),
                 _fmt(d["min_sicn"], "{:.3f}")]
        rows.append("<tr>{}</tr>".format("".join("<td>{}</td>".format(c) for c in cells)))
    note = ""
    if len(defects) > TABLE_LIMIT:
        note = '<p class="note">{} of {} clusters shown (worst first).</p>'.format(
            TABLE_LIMIT, len(defects))
    return "<table>{}</table>{}".format("".join(rows), note)


def _plate_table(plates):
    if not plates:
        return "<p>No plate.</p>"
    order = quality_mod.worst_plates(plates, TABLE_LIMIT)
    head = ("plate", "kind", "thickness", "elements", "quads", "triangles", "non-conforming",
            "degenerate", "eta bar", "xi %", "tau %", "lambda %", "SICN", "min SICN")
    rows = ["<tr>{}</tr>".format("".join("<th>{}</th>".format(_e(h)) for h in head))]
    for pid in order:
        p = plates[pid]
        cells = [_e(pid), _e(p.get("kind")), _fmt(p.get("thickness"), "{:g}"),
                 _fmt(p["elements"], "{:,}"), _fmt(p["quads"], "{:,}"),
                 _fmt(p["triangles"], "{:,}"), _fmt(p["non_conforming"], "{:,}"),
                 _fmt(p["degenerate"], "{:,}"), _fmt(p["eta_bar"], "{:.3f}"),
                 _fmt(p["xi"], "{:.1f}"), _fmt(p["tau"], "{:.1f}"), _fmt(p["lambda"], "{:.1f}"),
                 _fmt(p["sicn"], "{:.3f}"), _fmt(p["min_sicn"], "{:.3f}")]
        rows.append("<tr>{}</tr>".format("".join("<td>{}</td>".format(c) for c in cells)))
    note = '<p class="note">Worst first (most non-conforming elements, then lowest lambda); ' \
           "{} of {} plates.</p>".format(len(order), len(plates))
    return "<table>{}</table>{}".format("".join(rows), note)


def write_report_html(path, mesh, quality, options=None, timings=None, summary=None, checks=None,
                      title=None, source=None, reference=None, render=None, pictures=None):
    """Write report.html: indicators beside the targets, checks, mesh view, histograms, defect
    and plate tables, options and timings, all in one file (PNG images inlined as base64).

    ``quality`` is ``core.quality.element_quality(mesh)``; ``summary`` and ``checks`` are
    computed when not given. ``reference`` ("G1", "G2", "W1") highlights the matching targets;
    by default it is guessed from ``source`` (the input path). ``render`` (default
    ``options.render``) switches the mesh view off. ``pictures``: what ``Renderer.pictures()``
    returned for this mesh (the images drawn elsewhere); what it lacks is drawn here. Returns
    the path."""
    options = options if options is not None else MeshOptions()
    opts = options if isinstance(options, MeshOptions) else None
    if summary is None:
        summary = quality_mod.summary(mesh, quality, opts)
    if checks is None:
        checks = quality_mod.check_conformity(mesh, quality=quality)
    key = reference or reference_key(source)
    draw = render if render is not None else bool(getattr(options, "render", True))
    title = title or "Ship structure mesh report"

    parts = ['<!DOCTYPE html><html><head><meta charset="utf-8"><title>{}</title>'
             "<style>{}</style></head><body>".format(_e(title), _CSS)]
    parts.append("<h1>{}</h1>".format(_e(title)))
    stamp = datetime.datetime.now().strftime("%Y-%m-%d %H:%M")
    parts.append('<p class="note">{}{}</p>'.format(
        "Input: <code>{}</code> &middot; ".format(_e(source)) if source else "", _e(stamp)))

    parts.append("<h2>Indicators and the figures to beat</h2>")
    parts.append('<p class="note">Definitions as in DOMAIN.md: xi, tau and lambda are % of all '
                 "shell elements; columns matching this input are shaded.</p>")
    parts.append(_indicator_table(summary, key))
    parts.append(_more_table(summary))

    parts.append("<h2>Conformity checks</h2>")
    parts.append(_checks_table(checks))

    parts.append("<h2>Mesh</h2>")
    pictures = pictures or {}
    if draw and quality.n_elements:
        png, note = pictures.get("view") or render_mesh_png(mesh, quality)
        parts.append(_img(png, "mesh view"))
        parts.append('<p class="note">{} Orthographic view from elevation 25&deg;, azimuth '
                     "-60&deg;.</p>".format(_e(note)))
    else:
        parts.append('<p class="note">Mesh view not drawn ({}).</p>'.format(
            "no shell element" if draw else "render option off"))

    parts.append('<h2>Distributions</h2><div class="grid">')
    if quality.n_elements:
        parts.append(_img(pictures.get("histograms") or histograms_png(quality, opts),
                          "histograms", 1000))
    parts.append("</div>")

    parts.append("<h2>Defects: clusters of non-conforming elements</h2>")
    parts.append('<p class="note">Elements that touch through a node form one cluster; worst '
                 "first: most elements, then lowest SICN, then smallest angle.</p>")
    parts.append(_defect_table(summary.get("defects", [])))

    parts.append("<h2>Plates</h2>")
    parts.append(_plate_table(summary.get("plates", {})))

    parts.append("<h2>Options</h2>")
    parts.append(_key_value_table([(k, _e(json.dumps(v)))
                                   for k, v in _options_dict(options).items()]))
    parts.append("<h2>Timings (s)</h2>")
    parts.append(_key_value_table([(k, _fmt(v, "{:.2f}"))
                                   for k, v in _timings_dict(timings).items()]))
    parts.append("</body></html>")
    pathlib.Path(path).write_text("\n".join(parts), encoding="utf-8")
    return path
