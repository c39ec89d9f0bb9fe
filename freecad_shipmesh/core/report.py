"""The run's report: report.json (the numbers, for scripts and benchmarks) and report.html (one
self-contained page, pictures embedded, for the engineer who must find the few bad places).

The indicators come from ``core.quality``; this module only serialises and draws them. The two
pictures are inline SVG written with numpy (no plotting library): a G1-sized mesh (13,000
elements) is drawn in a few tens of milliseconds inside the run, in the same process.
"""

import dataclasses
import datetime
import html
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
    whatever ``extra`` adds (e.g. input, version, fine_zones: core.zones.zone_rows)."""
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


# --- pictures: inline SVG written with numpy -----------------------------------------------------

VIEW_WIDTH = 1100  # px; the view's height follows the mesh's extent (400 to 900 px)
HISTOGRAM_SIZE = (990, 612)  # px of the 2 x 2 histograms
VIEW_PT = 100.0 / 72.0  # px per point in the view (the line widths of the earlier PNG at 100 dpi)
HIST_PT = 90.0 / 72.0  # px per point in the histograms (earlier PNG at 90 dpi)
QUAD_COLOUR, TRIANGLE_COLOUR = "#5c8fd6", "#f0a030"
LINE_COLOURS = {"red": "#ff0000", "green": "#008000", "magenta": "#ff00ff", "black": "#000000"}
HISTOGRAM_PANELS = (("Corner angles", "angle (degrees)"),
                    ("Edge ratio (shortest / longest)", "edge ratio"),
                    ("eta of quads", "eta"),
                    ("SICN (signed inverse condition number)", "SICN"))
PATH_CHUNK = 2000  # polygons a <path> at most (Qt's SVG reader stops at 65,535 numbers a path)
_QUAD_PATH = "M%.1f %.1fl%.1f %.1f %.1f %.1f %.1f %.1fz"
_TRIANGLE_PATH = "M%.1f %.1fl%.1f %.1f %.1f %.1fz"


def _rgb(colour):
    """(3,) floats in [0, 1] of a "#rrggbb" colour."""
    return np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)], dtype=float) / 255.0


def _compact(data):
    """SVG path data without the ".0" of whole numbers and the space before a minus: the
    numbers come from "%.1f", so ".0" before a non-digit is always a whole number's."""
    data = data.replace(" -", "-")
    for end in (" ", "-", "l", "z", "M"):
        data = data.replace(".0" + end, end)
    return data[:-2] if data.endswith(".0") else data


def _tenths(values):
    """Values rounded to 0.1 (as floats that "%.1f" prints exactly)."""
    return np.round(np.asarray(values, dtype=float) * 10.0) / 10.0 + 0.0  # + 0.0: no "-0"


def _polygon_data(xy, corners, starts=(0,)):
    """SVG path data of polygons, one "M x y l dx dy ... z" each: ``xy`` (n, 4, 2) px,
    ``corners`` (n,) 3 or 4 (a triangle's 4th point is ignored). The relative moves are the
    differences of the coordinates rounded to 0.1 px, so the rounding does not add up along a
    polygon. One string for each run of polygons beginning at the indices ``starts``."""
    n = len(xy)
    if not n:
        return [""]
    tenths = np.round(np.asarray(xy, dtype=float) * 10.0)
    moves = tenths.copy()
    moves[:, 1:] -= tenths[:, :-1]
    keep = np.arange(4)[None, :] < np.asarray(corners)[:, None]
    values = (moves[keep] / 10.0 + 0.0).ravel().tolist()
    formats = np.where(np.asarray(corners) == 4, _QUAD_PATH, _TRIANGLE_PATH).tolist()
    for start in starts[1:]:
        formats[start] = "|" + formats[start]
    return _compact("".join(formats) % tuple(values)).split("|")


def _segment_data(xy):
    """SVG path data of (n, 2, 2) px line segments, one "M x y l dx dy" each, in strings of at
    most PATH_CHUNK segments."""
    tenths = np.round(np.asarray(xy, dtype=float) * 10.0)
    tenths[:, 1] -= tenths[:, 0]
    values = (tenths / 10.0 + 0.0).reshape(len(xy), 4)
    return [_compact("M%.1f %.1fl%.1f %.1f" * len(chunk) % tuple(chunk.ravel().tolist()))
            for chunk in np.split(values, np.arange(PATH_CHUNK, len(values), PATH_CHUNK))]


def _text(x, y, text, size, anchor="middle", extra=""):
    return '<text x="{:.1f}" y="{:.1f}" font-size="{:.1f}" text-anchor="{}"{}>{}</text>'.format(
        x, y, size, anchor, extra, html.escape(str(text)))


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


VIEW_LEGEND = (("regular", "regular quad"), ("other", "other conforming"),
               ("bad", "non-conforming"), ("degenerate", "degenerate triangle"), ("beam", "beam"))


def _view_legend(width):
    """The colour legend in the upper right corner."""
    size, row = 8.0 * VIEW_PT, 15.0
    box_w = 40.0 + 0.6 * size * max(len(label) for _, label in VIEW_LEGEND)
    x0, y0 = width - box_w - 6.0, 6.0
    out = ['<rect x="{:.1f}" y="{:.1f}" width="{:.1f}" height="{:.1f}" rx="3" fill="#fff" '
           'fill-opacity="0.85" stroke="#ccc"/>'.format(x0, y0, box_w, row * len(VIEW_LEGEND)
                                                         + 8.0)]
    for i, (key, label) in enumerate(VIEW_LEGEND):
        y = y0 + 6.0 + row * i
        out.append('<rect x="{:.1f}" y="{:.1f}" width="22" height="8" fill="{}"/>'.format(
            x0 + 6.0, y + 3.0, COLOURS[key]))
        out.append(_text(x0 + 34.0, y + 11.0, label, size, "start"))
    return out


def _axis_triad(height, right, up):
    """Small x / y / z arrows in the lower left corner, so that the view's orientation is
    readable (their screen directions are the projections of the unit vectors)."""
    origin = np.array([0.06 * VIEW_WIDTH, 0.92 * height])
    length, head = 40.0, 7.0
    arrows, labels = [], []
    for axis, name in enumerate("xyz"):
        d = np.array([right[axis], -up[axis]]) * length  # screen y points down
        tip = origin + d
        arrows.append("M{:.1f} {:.1f}L{:.1f} {:.1f}".format(*origin, *tip))
        norm = float(np.hypot(*d))
        if norm > 1.0:
            back = -d / norm * head
            for sign in (1.0, -1.0):
                c, s = math.cos(sign * 0.45), math.sin(sign * 0.45)
                wing = tip + np.array([c * back[0] - s * back[1], s * back[0] + c * back[1]])
                arrows.append("M{:.1f} {:.1f}L{:.1f} {:.1f}".format(*tip, *wing))
        at = origin + 1.3 * d
        labels.append(_text(at[0], at[1] + 4.0, name, 9.0 * VIEW_PT))
    return ['<path fill="none" stroke="#000" stroke-width="{:.2f}" d="{}"/>'.format(
        VIEW_PT, _compact("".join(arrows)))] + labels


def mesh_view_svg(mesh, quality, limit=RENDER_LIMIT, elevation=25.0, azimuth=-60.0, seed=0):
    """(svg, note): an orthographic, painter-sorted (far to near) view of the mesh, as inline SVG
    text, and a note saying what is drawn. Colours: non-conforming red, degenerate triangles
    magenta, regular quads green, other elements light grey, each shaded by its normal; beams
    dark blue. Above ``limit`` shells only the non-conforming ones are filled, over the edges of
    a random subsample of the others. One <path> per run of equal colour in painter order keeps
    the SVG small and the drawing order right."""
    right, up, towards = _view_axes(elevation, azimuth)
    n_quads = quality.n_quads
    cells = np.zeros((quality.n_elements, 4), dtype=np.int64)
    cells[:n_quads] = mesh.quads
    if quality.n_triangles:
        cells[n_quads:, :3] = mesh.triangles
        cells[n_quads:, 3] = mesh.triangles[:, 2]
    corners = np.where(np.arange(quality.n_elements) < n_quads, 4, 3)
    nodes = np.asarray(mesh.nodes, dtype=float)
    screen = np.stack([nodes @ right, nodes @ up], axis=1)
    depth = nodes @ towards

    bad = ~quality.conforming
    category = np.where(quality.regular, 1, 0)
    category = np.where(bad, 2, category)
    category = np.where(quality.degenerate, 3, category)
    palette = np.array([_rgb(COLOURS[k]) for k in ("other", "regular", "bad", "degenerate")])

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

    lo = screen.min(axis=0) if len(screen) else np.zeros(2)
    hi = screen.max(axis=0) if len(screen) else np.zeros(2)
    extent = np.where(hi - lo > 0.0, hi - lo, 1.0)
    height = int(round(float(np.clip(VIEW_WIDTH * extent[1] / extent[0], 400.0, 900.0))))
    pad = 0.03 * float(extent.max())
    scale = min(VIEW_WIDTH / (extent[0] + 2 * pad), height / (extent[1] + 2 * pad))
    centre = (lo + hi) / 2.0
    px = np.empty_like(screen)
    px[:, 0] = VIEW_WIDTH / 2.0 + (screen[:, 0] - centre[0]) * scale
    px[:, 1] = height / 2.0 - (screen[:, 1] - centre[1]) * scale

    out = ['<svg viewBox="0 0 {w} {h}" width="{w}" height="{h}" '
           'style="max-width:100%;height:auto" font-family="DejaVu Sans,Arial,sans-serif" '
           'role="img" aria-label="mesh view">'.format(w=VIEW_WIDTH, h=height),
           '<rect width="{}" height="{}" fill="#fff"/>'.format(VIEW_WIDTH, height)]
    drawn = len(filled) + len(wire)
    linewidth = (0.35 if drawn < 3000 else 0.2 if drawn < 15000 else 0.1) * VIEW_PT
    if len(wire):
        chunks = _polygon_data(px[cells[wire]], corners[wire],
                               list(range(0, len(wire), PATH_CHUNK)))
        out.append('<g fill="none" stroke="#9a9a9a" stroke-width="{:.2f}">'.format(
            0.15 * VIEW_PT))
        out.extend('<path d="{}"/>'.format(data) for data in chunks)
        out.append("</g>")
    if len(filled):
        polygons = cells[filled]
        order = np.argsort(depth[polygons].mean(axis=1), kind="stable")  # far to near
        polygons, chosen = polygons[order], filled[order]
        points = nodes[polygons]
        normals = np.cross(points[:, 2] - points[:, 0], points[:, 3] - points[:, 1])
        tri = chosen >= n_quads
        normals[tri] = np.cross(points[tri, 1] - points[tri, 0], points[tri, 2] - points[tri, 0])
        normals = normals / np.maximum(np.linalg.norm(normals, axis=1), 1e-300)[:, None]
        rgb = np.round(_shade(palette[category[chosen]], normals, towards) * 255.0)
        packed = (rgb.astype(np.int64) * np.array([65536, 256, 1])).sum(axis=1)
        starts = np.union1d(np.flatnonzero(np.r_[True, packed[1:] != packed[:-1]]),
                            np.arange(0, len(packed), PATH_CHUNK))
        xy = px[polygons]
        # one winding for all: overlapping subpaths of one <path> then never cancel (nonzero)
        area = ((xy[:, 1, 0] - xy[:, 0, 0]) * (xy[:, 2, 1] - xy[:, 0, 1])
                - (xy[:, 2, 0] - xy[:, 0, 0]) * (xy[:, 1, 1] - xy[:, 0, 1]))
        flip = area < 0.0
        xy[flip & ~tri] = xy[flip & ~tri][:, ::-1]
        xy[flip & tri, :3] = xy[flip & tri, 2::-1]
        runs = _polygon_data(xy, corners[chosen], starts.tolist())
        out.append('<g stroke="{}" stroke-width="{:.2f}" stroke-linejoin="round">'.format(
            COLOURS["edge"], linewidth))
        out.extend('<path fill="#{:06x}" d="{}"/>'.format(colour, data)
                   for colour, data in zip(packed[starts].tolist(), runs))
        out.append("</g>")
    if len(mesh.beams):
        out.append('<g fill="none" stroke="{}" stroke-width="{:.2f}" stroke-linecap="round">'
                   .format(COLOURS["beam"], 1.2 * VIEW_PT))
        out.extend('<path d="{}"/>'.format(data)
                   for data in _segment_data(px[np.asarray(mesh.beams, dtype=np.int64)]))
        out.append("</g>")
    out.extend(_axis_triad(height, right, up))
    out.extend(_view_legend(VIEW_WIDTH))
    out.append("</svg>")
    return "\n".join(out), note


def _ticks(lo, hi, most=9):
    """Tick values over [lo, hi]: the first step of 1, 2, 2.5, 5 x 10^k that needs at most
    ``most`` intervals (as matplotlib's default locator picks them), and the tick text."""
    span = hi - lo if hi > lo else 1.0
    magnitude = 10.0 ** math.floor(math.log10(span / most))
    step = next(m * magnitude for m in (1.0, 2.0, 2.5, 5.0, 10.0) if span / (m * magnitude)
                <= most)
    decimals = next(d for d in range(8) if abs(round(step, d) - step) < 1e-9 * step)
    first = math.ceil(lo / step - 1e-9)
    values = [k * step for k in range(first, int(math.floor(hi / step + 1e-9)) + 1)]
    return values, ["{:.{}f}".format(v + 0.0, decimals) for v in values]


_DASHES = {"-": "", "--": ' stroke-dasharray="{:.1f} {:.1f}"'.format(3.7 * 1.2 * HIST_PT,
                                                                      1.6 * 1.2 * HIST_PT),
           ":": ' stroke-dasharray="{:.1f} {:.1f}"'.format(1.0 * 1.2 * HIST_PT,
                                                            1.65 * 1.2 * HIST_PT)}


def _histogram_panel(box, title, xlabel, series, bins, lines):
    """SVG elements of one histogram panel in ``box`` (x, y, width, height px): the series
    (values, colour, label) stacked, each as one filled step outline (empty ones left out), the
    vertical lines (x, colour, style, label or None), frame, ticks, labels, title, legend."""
    x0, y0, w, h = box
    bins = np.asarray(bins, dtype=float)
    base = np.zeros(len(bins) - 1)
    layers = []
    for values, colour, label in series:
        counts = np.histogram(np.asarray(values, dtype=float), bins=bins)[0].astype(float)
        if counts.any():
            layers.append((base.copy(), base + counts, colour, label))
            base = base + counts
    top = max(float(base.max()) if len(base) else 0.0, 1.0) * 1.08
    lo, hi = float(bins[0]), float(bins[-1])

    def sx(v):
        return x0 + (np.asarray(v, dtype=float) - lo) / (hi - lo) * w

    def sy(c):
        return y0 + h - np.asarray(c, dtype=float) / top * h

    out = ['<rect x="{:.1f}" y="{:.1f}" width="{:.1f}" height="{:.1f}" fill="#fff"/>'.format(
        x0, y0, w, h)]
    xs = sx(bins)
    for below, above, colour, _ in layers:
        outline = np.concatenate([
            np.stack([np.repeat(xs, 2)[1:-1], np.repeat(sy(above), 2)], axis=1),
            np.stack([np.repeat(xs, 2)[1:-1], np.repeat(sy(below), 2)], axis=1)[::-1]])
        out.append('<path fill="{}" d="M{}Z"/>'.format(colour, _compact(
            " ".join(["%.1f %.1f"] * len(outline)) % tuple(_tenths(outline).ravel().tolist()))))
    for x, colour, style, _ in lines:
        if lo <= x <= hi:
            out.append('<path stroke="{}" stroke-width="{:.1f}"{} d="M{:.1f} {:.1f}V{:.1f}"/>'
                       .format(LINE_COLOURS[colour], 1.2 * HIST_PT, _DASHES[style], float(sx(x)),
                               y0, y0 + h))
    tick, size = 3.5 * HIST_PT, 8.0 * HIST_PT
    marks = []
    values, texts = _ticks(lo, hi)
    for v, text in zip(values, texts):
        x = float(sx(v))
        marks.append("M{:.1f} {:.1f}v{:.1f}".format(x, y0 + h, tick))
        out.append(_text(x, y0 + h + tick + size + 1.0, text, size))
    values, texts = _ticks(0.0, top)
    for v, text in zip(values, texts):
        y = float(sy(v))
        marks.append("M{:.1f} {:.1f}h{:.1f}".format(x0, y, -tick))
        out.append(_text(x0 - tick - 2.0, y + 0.35 * size, text, size, "end"))
    label_room = tick + 6.0 + 0.6 * size * max(len(t) for t in texts)
    out.append('<path fill="none" stroke="#000" stroke-width="{:.1f}" d="{}"/>'.format(
        0.8 * HIST_PT, "".join(marks)))
    out.append('<rect x="{:.1f}" y="{:.1f}" width="{:.1f}" height="{:.1f}" fill="none" '
               'stroke="#000" stroke-width="{:.1f}"/>'.format(x0, y0, w, h, 0.8 * HIST_PT))
    out.append(_text(x0 + w / 2.0, y0 + h + tick + 2.0 * size + 6.0, xlabel, 9.0 * HIST_PT))
    ylabel_x = x0 - label_room - 4.0
    out.append(_text(ylabel_x, y0 + h / 2.0, "count", 9.0 * HIST_PT,
                     extra=' transform="rotate(-90 {:.1f} {:.1f})"'.format(ylabel_x,
                                                                          y0 + h / 2.0)))
    out.append(_text(x0 + w / 2.0, y0 - 7.0, title, 10.0 * HIST_PT))
    out.extend(_histogram_legend(x0 + 6.0, y0 + 6.0, layers, lines))
    return out


def _histogram_legend(x0, y0, layers, lines):
    """The legend in a panel's upper left corner: a swatch per series, a line sample per
    labelled line."""
    entries = [("bar", colour, None, label) for _, _, colour, label in layers]
    entries += [("line", colour, style, label) for _, colour, style, label in lines if label]
    if not entries:
        return []
    size, row = 7.0 * HIST_PT, 12.0
    box_w = 36.0 + 0.58 * size * max(len(e[3]) for e in entries)
    out = ['<rect x="{:.1f}" y="{:.1f}" width="{:.1f}" height="{:.1f}" rx="2" fill="#fff" '
           'fill-opacity="0.8" stroke="#ccc"/>'.format(x0, y0, box_w, row * len(entries) + 6.0)]
    for i, (kind, colour, style, label) in enumerate(entries):
        y = y0 + 3.0 + row * i + row / 2.0
        if kind == "bar":
            out.append('<rect x="{:.1f}" y="{:.1f}" width="20" height="6" fill="{}"/>'.format(
                x0 + 5.0, y - 3.0, colour))
        else:
            out.append('<path stroke="{}" stroke-width="{:.1f}"{} d="M{:.1f} {:.1f}h20"/>'.format(
                LINE_COLOURS[colour], 1.2 * HIST_PT, _DASHES[style], x0 + 5.0, y))
        out.append(_text(x0 + 30.0, y + 0.35 * size, label, size, "start"))
    return out


def histograms_svg(quality, options=None):
    """Inline SVG of the 2 x 2 histograms: corner angles, edge ratio, eta and SICN of quads and
    triangles stacked, with the class limits as vertical lines."""
    options = options or MeshOptions()
    is_quad = quality.is_quad
    width, height = HISTOGRAM_SIZE
    left, right, bottom, top_margin, wspace, hspace = 0.07, 0.985, 0.08, 0.95, 0.18, 0.32
    panel_w = (right - left) * width / (2.0 + wspace)
    panel_h = (top_margin - bottom) * height / (2.0 + hspace)
    boxes = [(left * width + col * panel_w * (1.0 + wspace),
              (1.0 - top_margin) * height + row * panel_h * (1.0 + hspace), panel_w, panel_h)
             for row in (0, 1) for col in (0, 1)]

    top = 180.0
    if quality.n_elements:
        top = max(top, float(np.nanmax(quality.angles)))
    regular_eta = 1.0 - (quality_mod.REGULAR_MAX_ANGLE - 90.0) / 90.0
    class_eta = 1.0 - (quality_mod.CS_MAX_ANGLE - 90.0) / 90.0
    eta_lines = [(class_eta, "red", "-", "class angle limit (eta 0.5)"),
                 (regular_eta, "green", "--", "regular (eta > 0.889)")]
    if quality.n_quads:
        eta_lines.append((float(np.mean(quality.eta[is_quad])), "black", ":", "eta bar"))
    low = min(0.0, float(np.min(quality.sicn))) if quality.n_elements else 0.0
    sicn_lines = [(0.0, "red", "-", "inverted (<= 0)")]
    if quality.n_elements:
        sicn_lines.append((float(np.mean(quality.sicn)), "black", ":", "mean"))
    panels = [
        ([(quality.angles[is_quad].reshape(-1), QUAD_COLOUR, "quad corners"),
          (quality.angles[~is_quad, :3].reshape(-1), TRIANGLE_COLOUR, "triangle corners")],
         np.arange(0.0, top + 2.5, 2.5),
         [(quality_mod.CS_MIN_ANGLE, "red", "-", "class limits 45 / 135"),
          (quality_mod.CS_MAX_ANGLE, "red", "-", None),
          (quality_mod.REGULAR_MIN_ANGLE, "green", "--", "regular quad 80 / 100"),
          (quality_mod.REGULAR_MAX_ANGLE, "green", "--", None),
          (options.degenerate_angle, "magenta", ":", "degenerate triangle")]),
        ([(quality.edge_ratio[is_quad], QUAD_COLOUR, "quads"),
          (quality.edge_ratio[~is_quad], TRIANGLE_COLOUR, "triangles")],
         np.linspace(0.0, 1.0, 51),
         [(quality_mod.CS_QUAD_RATIO, "red", "-", "quad limit 1/3"),
          (quality_mod.CS_TRIANGLE_RATIO, "red", "--", "triangle limit 1/5"),
          (options.degenerate_ratio, "magenta", ":", "degenerate triangle")]),
        ([(quality.eta[is_quad], QUAD_COLOUR, "quads")], np.linspace(0.0, 1.0, 51), eta_lines),
        ([(quality.sicn[is_quad], QUAD_COLOUR, "quads"),
          (quality.sicn[~is_quad], TRIANGLE_COLOUR, "triangles")],
         np.linspace(low, 1.0, 51), sicn_lines)]
    out = ['<svg viewBox="0 0 {w} {h}" width="{w}" height="{h}" '
           'style="max-width:100%;height:auto" font-family="DejaVu Sans,Arial,sans-serif" '
           'role="img" aria-label="histograms">'.format(w=width, h=height),
           '<rect width="{}" height="{}" fill="#fff"/>'.format(width, height)]
    for box, (title, xlabel), (series, bins, lines) in zip(boxes, HISTOGRAM_PANELS, panels):
        out.extend(_histogram_panel(box, title, xlabel, series, bins, lines))
    out.append("</svg>")
    return "\n".join(out)


# --- HTML ---------------------------------------------------------------------------------------

_CSS = """
body { font-family: sans-serif; margin: 1.5em; color: #222; max-width: 1400px; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.4em 0; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: right; }
th { background: #f0f0f0; } td.l, th.l { text-align: left; }
.mine { background: #fff7d6; font-weight: bold; } .match { background: #e8f1ff; }
.pass { color: #1b7f2a; font-weight: bold; } .fail { color: #c62828; font-weight: bold; }
.note { color: #555; font-size: 0.85em; } .pic svg { border: 1px solid #ddd; }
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
            ("min_edge_ratio", "{:.3f}"), ("element_density", "{:.2f}"),
            ("density_floor", "{:.2f}")]
    rows = [(k, _fmt(summary.get(k), f)) for k, f in spec]
    if summary.get("density_warning"):
        rows.append(("density warning", _e(summary["density_warning"])))
    return _key_value_table(rows)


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


def _plate_table(plates, face_rules=None):
    """The plates, worst first; `face_rules` ({plate: {rule: faces}}, report.json's
    mesher.face_rules.plates) says how the faces of plates not wholly mapped were meshed."""
    face_rules = face_rules or {}
    if not plates:
        return "<p>No plate.</p>"
    order = quality_mod.worst_plates(plates, TABLE_LIMIT)
    head = ("plate", "kind", "thickness", "elements", "quads", "triangles", "non-conforming",
            "degenerate", "eta bar", "xi %", "tau %", "lambda %", "SICN", "min SICN", "faces")
    rows = ["<tr>{}</tr>".format("".join("<th>{}</th>".format(_e(h)) for h in head))]
    for pid in order:
        p = plates[pid]
        cells = [_e(pid), _e(p.get("kind")), _fmt(p.get("thickness"), "{:g}"),
                 _fmt(p["elements"], "{:,}"), _fmt(p["quads"], "{:,}"),
                 _fmt(p["triangles"], "{:,}"), _fmt(p["non_conforming"], "{:,}"),
                 _fmt(p["degenerate"], "{:,}"), _fmt(p["eta_bar"], "{:.3f}"),
                 _fmt(p["xi"], "{:.1f}"), _fmt(p["tau"], "{:.1f}"), _fmt(p["lambda"], "{:.1f}"),
                 _fmt(p["sicn"], "{:.3f}"), _fmt(p["min_sicn"], "{:.3f}"),
                 _e(", ".join("{} {}".format(n, r) for r, n in sorted(
                     face_rules.get(str(pid), {"mapped": "all"}).items())))]
        rows.append("<tr>{}</tr>".format("".join("<td>{}</td>".format(c) for c in cells)))
    note = '<p class="note">Worst first (most non-conforming elements, then lowest lambda); ' \
           "{} of {} plates.</p>".format(len(order), len(plates))
    return "<table>{}</table>{}".format("".join(rows), note)


def _zone_table(rows):
    """The fine-mesh zones (report.json's fine_zones, core.zones.zone_rows), one row each."""
    head = ("zone", "point (mm)", "size (mm)", "radius (mm)", "elements", "needs", "triangles",
            "edges (mm)", "% in 60-120 deg", "transition: elements / needs", "adds about")
    out = ["<tr>{}</tr>".format("".join("<th>{}</th>".format(_e(h)) for h in head))]
    for row in rows:
        edges = "&ndash;" if row.get("edge_min") is None else "{} to {}".format(
            _fmt(row["edge_min"], "{:.1f}"), _fmt(row.get("edge_max"), "{:.1f}"))
        cells = ['<td class="l">{}</td>'.format(_e(row.get("name"))),
                 "<td>{}</td>".format(", ".join(_fmt(v, "{:g}") for v in row.get("at", ()))),
                 "<td>{}</td>".format(_fmt(row.get("size"), "{:g}")),
                 "<td>{}</td>".format(_fmt(row.get("radius"), "{:g}")),
                 "<td>{}</td>".format(_fmt(row.get("elements"), "{:,}")),
                 "<td>{}</td>".format(_fmt(row.get("needs"), "{:,}")),
                 "<td>{}</td>".format(_fmt(row.get("triangles"), "{:,}")),
                 "<td>{}</td>".format(edges),
                 "<td>{}</td>".format(_fmt(row.get("share_60_120"), "{:.1f}"))]
        band = row.get("transition") or {}
        cells += ["<td>{}</td>".format("&ndash;" if not band else "{} / {}".format(
                      _fmt(band.get("elements"), "{:,}"), _fmt(band.get("needs"), "{:,}"))),
                  "<td>{}</td>".format(_fmt(band.get("added"), "{:,}") if band
                                       else "&ndash;")]
        out.append("<tr>{}</tr>".format("".join(cells)))
    note = ('<p class="note">Elements whose centre lies within the radius of the point. '
            "needs: their area over size squared, the elements a fine mesh of the zone's size "
            "has there; the rules ask for quads of that size, every angle within 60 to 120 "
            "degrees, no triangles (DOMAIN.md). transition: the elements between the zone's "
            "box and its transition box, where sizes grow by at most the grading per element "
            "(docs/SIZING.md section 9), against those the size field asks there; adds about: "
            "the needs of box and transition less the same area at the coarse size, what the "
            "zone should cost over the coarse mesh.</p>")
    return "<table>{}</table>{}".format("".join(out), note)


def _how_meshed(refinement, mesher):
    """(label, html) rows saying how the mesh was made, from report.json's refinement and
    mesher entries: what a user checks before trusting (or idealising) it."""
    r, m = refinement or {}, mesher or {}
    parts = m.get("parts") or {}
    rows = []

    def add(label, text, *keys):
        values = [parts[k] if k in parts else r.get(k, m.get(k)) for k in keys]
        values = [len(v) if isinstance(v, (list, tuple)) else v for v in values]
        if all(v is not None for v in values):
            rows.append((label, _e(text.format(*values))))

    add("refined", "{} faces, {} edges; {} overlaps, {} repairs", "faces", "edges",
        "overlaps", "repairs")
    add("webs", "{} split in strips, {} strip lines, {} virtual stiffeners", "webs_split",
        "strip_lines", "virtual_stiffeners")
    add("element sizes", "{:g} to {:g} mm", "min_size", "max_size")
    add("Gmsh", "{} with {} recombination, {} smoothing passes ({})", "algorithm",
        "recombination", "smoothing", "process")
    add("mapped faces", "{} of {} faces (nodes aligned for {}, {} of them then left free: too "
        "sheared)", "mapped_faces", "surfaces", "aligned_faces", "sheared_faces")
    add("loose-ended strips", "{} meshed free on matched, aligned long sides (their ends carry "
        "junctions of webs of another strip height)", "loose_ended_faces")
    rules = (m.get("face_rules") or {}).get("faces")
    if rules:
        rows.append(("face rules", _e(", ".join("{} {}".format(n, rule) for rule, n in sorted(
            rules.items(), key=lambda kv: (-kv[1], kv[0])))) + " (docs/SIZING.md)"))
    sizes = m.get("curve_sizes")
    if sizes:
        rows.append(("curve sizes", _e(", ".join("{} {}".format(n, rule) for rule, n in sorted(
            sizes.items(), key=lambda kv: (-kv[1], kv[0]))))))
    add("meshed in parts", "{} parts on {} processes; {} faces meshed again, {} kept that mesh",
        "parts", "processes", "tried", "kept")
    add("congruent faces", "{} classes: {} faces took a moved copy of their class's best "
        "mesh, {} of them never meshed", "congruent_classes", "congruent_copies",
        "congruent_not_meshed")
    return rows


def write_report_html(path, mesh, quality, options=None, timings=None, summary=None, checks=None,
                      title=None, source=None, reference=None, render=None, extra=None):
    """Write report.html: indicators beside the targets, checks, mesh view, histograms, defect
    and plate tables, options and timings, all in one file (the pictures inline SVG).

    ``quality`` is ``core.quality.element_quality(mesh)``; ``summary`` and ``checks`` are
    computed when not given. ``reference`` ("G1", "G2", "W1") highlights the matching targets;
    by default it is guessed from ``source`` (the input path). ``render`` (default
    ``options.render``) switches the mesh view off; ``extra`` (report.json's refinement and
    mesher entries) adds how the mesh was made, and its fine_zones (core.zones.zone_rows) the
    table of fine-mesh zones. Returns the path."""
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
    if draw and quality.n_elements:
        svg, note = mesh_view_svg(mesh, quality)
        parts.append('<div class="pic">{}</div>'.format(svg))
        parts.append('<p class="note">{} Orthographic view from elevation 25&deg;, azimuth '
                     "-60&deg;.</p>".format(_e(note)))
    else:
        parts.append('<p class="note">Mesh view not drawn ({}).</p>'.format(
            "no shell element" if draw else "render option off"))

    parts.append("<h2>Distributions</h2>")
    if quality.n_elements:
        parts.append('<div class="pic">{}</div>'.format(histograms_svg(quality, opts)))

    parts.append("<h2>Defects: clusters of non-conforming elements</h2>")
    parts.append('<p class="note">Elements that touch through a node form one cluster; worst '
                 "first: most elements, then lowest SICN, then smallest angle.</p>")
    parts.append(_defect_table(summary.get("defects", [])))

    parts.append("<h2>Plates</h2>")
    parts.append(_plate_table(summary.get("plates", {}),
                              ((extra or {}).get("mesher") or {}).get("face_rules", {}).get(
                                  "plates")))

    zone_rows = (extra or {}).get("fine_zones")
    if zone_rows:
        parts.append("<h2>Fine-mesh zones</h2>")
        parts.append(_zone_table(zone_rows))

    how = _how_meshed((extra or {}).get("refinement"), (extra or {}).get("mesher"))
    if how:
        parts.append("<h2>How it was meshed</h2>")
        parts.append(_key_value_table(how))

    parts.append("<h2>Options</h2>")
    parts.append(_key_value_table([(k, _e(json.dumps(v)))
                                   for k, v in _options_dict(options).items()]))
    parts.append("<h2>Timings (s)</h2>")
    parts.append(_key_value_table([(k, _fmt(v, "{:.2f}"))
                                   for k, v in _timings_dict(timings).items()]))
    parts.append("</body></html>")
    pathlib.Path(path).write_text("\n".join(parts), encoding="utf-8")
    return path
