"""report.json (keys, strict JSON) and report.html (self-contained, inline SVG pictures, fast)."""

import json
import math
import re
import sys
import time
from xml.etree import ElementTree

import numpy as np
import pytest

from freecad_shipmesh.core import quality
from freecad_shipmesh.core import report
from freecad_shipmesh.core.mesh import ShellMesh
from freecad_shipmesh.core.options import MeshOptions

REQUIRED_KEYS = {"elements", "quads", "triangles", "nodes", "beams", "eta_bar", "xi", "tau",
                 "lambda", "sicn", "timings", "options", "defects", "plates", "checks"}


def folded_grid(side, seed=0, jitter=0.08):
    """About side^2 shells: a jittered grid of squares, every 9th cell split into two triangles,
    every 97th cell sheared badly; the far 40 % folded up into a bulkhead; 4 plates; a beam row
    along the fold line."""
    rng = np.random.default_rng(seed)
    n = side + 1
    x, y = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float), indexing="ij")
    nodes = np.stack([x.ravel(), y.ravel(), np.zeros(n * n)], axis=1)
    nodes[:, :2] += rng.normal(0.0, jitter, (len(nodes), 2))
    i, j = np.meshgrid(np.arange(side), np.arange(side), indexing="ij")
    i, j = i.ravel(), j.ravel()
    n00 = i * n + j
    cells = np.stack([n00, n00 + n, n00 + n + 1, n00 + 1], axis=1)
    sheared = cells[np.arange(len(cells)) % 97 == 5]
    nodes[sheared[:, 2], 0] += 0.9
    plate = (i >= side // 2) * 2 + (j >= side // 2)
    split = np.arange(len(cells)) % 9 == 0
    quads, quad_plate = cells[~split], plate[~split]
    triangles = np.concatenate([cells[split][:, [0, 1, 2]], cells[split][:, [0, 2, 3]]])
    triangle_plate = np.concatenate([plate[split], plate[split]])
    fold = int(0.6 * side)
    up = nodes[:, 0] > fold
    nodes[up, 2] = nodes[up, 0] - fold
    nodes[up, 0] = fold
    row = fold * n + np.arange(n - 1)
    beams = np.stack([row, row + 1], axis=1)
    nodes *= 700.0  # mm
    return ShellMesh(
        nodes=nodes, quads=quads, triangles=triangles, beams=beams, quad_plate=quad_plate,
        triangle_plate=triangle_plate, beam_rod=np.zeros(len(beams), dtype=np.int64),
        plate_ids=["deck-a", "deck-b", "bulkhead-a", "bulkhead-b"],
        plate_kind=["plate", "plate", "plate", "web"],
        plate_thickness=np.array([12.0, 12.0, np.nan, 10.0]), rod_ids=["L1"],
        rod_kind=["stiffener"], response_nodes={"R1": 0},
    )


@pytest.fixture(scope="module")
def small():
    mesh = folded_grid(30)
    q = quality.element_quality(mesh)
    return mesh, q, quality.summary(mesh, q), quality.check_conformity(mesh, quality=q)


def strict_load(text):
    def refuse(constant):
        raise ValueError("non-JSON constant {}".format(constant))

    return json.loads(text, parse_constant=refuse)


def test_report_json_keys_and_strict_json(tmp_path, small):
    mesh, q, summary, checks = small
    path = tmp_path / "report.json"
    written = report.write_report_json(path, summary, checks, {"mesh": 1.5, "total": 2.0},
                                       MeshOptions(smoothing=3))
    data = strict_load(path.read_text(encoding="utf-8"))
    assert data == written
    assert REQUIRED_KEYS <= set(data)
    assert set(report.TIMING_KEYS) <= set(data["timings"])
    assert data["timings"]["mesh"] == 1.5 and data["timings"]["load"] is None
    assert data["options"]["smoothing"] == 3 and data["options"]["formats"] == ["msh"]
    assert data["elements"] == len(mesh.quads) + len(mesh.triangles)
    assert data["quads"] == len(mesh.quads) and data["beams"] == len(mesh.beams)
    for key in ("xi", "tau", "lambda"):
        assert 0.0 <= data[key] <= 100.0
    assert 0.0 < data["eta_bar"] <= 1.0 and -1.0 <= data["sicn"] <= 1.0
    assert data["tau"] == pytest.approx(100.0 * len(mesh.triangles) / data["elements"])
    assert isinstance(data["defects"], list) and data["defects"]
    assert set(data["plates"]) == set(mesh.plate_ids)
    assert data["plates"]["bulkhead-a"]["thickness"] is None  # NaN thickness became null
    assert {"hanging_nodes", "response_nodes", "beam_nodes", "duplicate_nodes",
            "degenerate_elements"} <= set(data["checks"])
    for entry in data["checks"].values():
        assert isinstance(entry["passed"], bool) and isinstance(entry["count"], int)


def test_report_json_nulls_instead_of_nan(tmp_path):
    nodes = [[0, 0, 0], [1, 0, 0], [0.5, math.sqrt(3) / 2, 0]]
    mesh = ShellMesh(nodes=nodes, quads=np.zeros((0, 4)), triangles=[[0, 1, 2]], beams=[],
                     quad_plate=[], triangle_plate=[0], beam_rod=[], plate_ids=["P"],
                     plate_kind=["plate"], plate_thickness=[np.nan], rod_ids=[], rod_kind=[])
    summary = quality.summary(mesh)
    summary["extra"] = {"nan": float("nan"), "inf": np.float64("inf"), "n": np.int32(3),
                        "arr": np.array([1.0, np.nan])}
    path = tmp_path / "report.json"
    report.write_report_json(path, summary, quality.check_conformity(mesh))
    text = path.read_text(encoding="utf-8")
    assert "NaN" not in text and "Infinity" not in text
    data = strict_load(text)
    assert data["eta_bar"] is None  # no quad to average
    assert data["extra"] == {"nan": None, "inf": None, "n": 3, "arr": [1.0, None]}
    assert data["tau"] == 100.0


def test_jsonable_converts_numpy_and_options():
    value = report.jsonable({1: np.float32(0.5), "b": (np.bool_(True), np.int64(2)),
                             "o": MeshOptions()})
    assert value["1"] == 0.5 and value["b"] == [True, 2]
    assert type(value["b"][0]) is bool and type(value["b"][1]) is int
    assert value["o"]["algorithm"] == "frontal-quad"
    json.dumps(value, allow_nan=False)


def embedded_svgs(text):
    """The <svg> elements of a page, each parsed as XML (ParseError if one is not valid)."""
    return [ElementTree.fromstring(svg) for svg in re.findall(r"<svg\b.*?</svg>", text, re.S)]


def shade_category(fill):
    """Which view category ("other", "regular", "bad", "degenerate") a fill colour is a shade of
    (the base colour times 0.55 to 1, rounded), or None."""
    rgb = np.array([int(fill[i:i + 2], 16) for i in (1, 3, 5)], dtype=float)
    for name in ("other", "regular", "bad", "degenerate"):
        base = np.array([int(report.COLOURS[name][i:i + 2], 16) for i in (1, 3, 5)], dtype=float)
        t = rgb @ base / (base @ base)
        if 0.54 <= t <= 1.01 and np.abs(rgb - t * base).max() <= 1.5:
            return name
    return None


def filled_paths(view):
    """(fill, number of polygons) of the view's filled element paths, in document order."""
    return [(p.get("fill"), p.get("d").count("M")) for p in view.iter("path")
            if (p.get("fill") or "none").startswith("#")]


def wire_polygons(view):
    return sum(p.get("d").count("M") for g in view.iter("g") if g.get("stroke") == "#9a9a9a"
               for p in g.iter("path"))


def expected_categories(q):
    category = np.where(q.regular, 1, 0)
    category = np.where(~q.conforming, 2, category)
    category = np.where(q.degenerate, 3, category)
    return {name: int((category == k).sum())
            for k, name in enumerate(("other", "regular", "bad", "degenerate"))}


def test_report_html_is_self_contained(tmp_path, small):
    mesh, q, summary, checks = small
    path = tmp_path / "report.html"
    report.write_report_html(path, mesh, q, MeshOptions(), {"mesh": 1.0, "total": 1.5},
                             summary, checks, source="/x/GeometryData1.json")
    text = path.read_text(encoding="utf-8")
    view, histograms = embedded_svgs(text)  # the mesh view and the histograms, valid XML
    assert view.tag == histograms.tag == "svg"
    assert view.get("aria-label") == "mesh view" and histograms.get("aria-label") == "histograms"
    assert "<img" not in text and "data:image" not in text
    assert "seed paper G1" in text and "NAPA" in text and 'class="match"' in text
    assert "Defects" in text and "hanging_nodes" in text and "bulkhead-b" in text
    assert "smoothing" in text and "Timings" in text
    assert "http://" not in text and "https://" not in text and "<script" not in text
    assert "All {:,} shell elements".format(q.n_elements) in text


def test_report_html_says_how_the_mesh_was_made(tmp_path, small):
    mesh, q, summary, checks = small
    extra = {"refinement": {"faces": 250, "edges": 601, "overlaps": [{}, {}], "repairs": [],
                            "min_size": 150.0, "max_size": 225.0},
             "mesher": {"mapped_faces": 184, "surfaces": 250, "aligned_faces": 186,
                        "sheared_faces": 2, "loose_ended_faces": 83,
                        "parts": {"parts": 13, "processes": 2, "tried": 60, "kept": 37,
                                  "congruent_classes": 15, "congruent_copies": 21,
                                  "congruent_not_meshed": 4}}}
    path = tmp_path / "report.html"
    report.write_report_html(path, mesh, q, MeshOptions(), None, summary, checks, extra=extra)
    text = path.read_text(encoding="utf-8")
    assert "How it was meshed" in text
    assert "250 faces, 601 edges; 2 overlaps, 0 repairs" in text
    assert "184 of 250 faces" in text and "13 parts on 2 processes" in text
    assert "83 meshed free on matched, aligned long sides" in text
    assert "15 classes: 21 faces took a moved copy" in text and "4 of them never meshed" in text
    report.write_report_html(path, mesh, q, MeshOptions(), None, summary, checks)
    assert "How it was meshed" not in path.read_text(encoding="utf-8")


def test_mesh_view_colours_every_element_by_its_category(small):
    mesh, q, _, _ = small
    svg, note = report.mesh_view_svg(mesh, q)
    view = ElementTree.fromstring(svg)
    paths = filled_paths(view)
    drawn = {"other": 0, "regular": 0, "bad": 0, "degenerate": 0}
    for fill, polygons in paths:
        drawn[shade_category(fill)] += polygons
    expected = expected_categories(q)
    assert expected["bad"] > 50 and expected["regular"] > 50 and expected["degenerate"] >= 1
    assert drawn == expected
    # one <path> per run of equal colour: neighbours in document order differ
    assert all(a[0] != b[0] for a, b in zip(paths, paths[1:]))
    assert len(paths) < q.n_elements
    assert wire_polygons(view) == 0 and note.startswith("All 1,000 shell elements")
    beams = [g for g in view.iter("g") if g.get("stroke") == report.COLOURS["beam"]]
    assert sum(p.get("d").count("M") for g in beams for p in g.iter("path")) == len(mesh.beams)
    texts = [t.text for t in view.iter("text")]
    assert {"x", "y", "z"} <= set(texts)  # the axis triad
    assert {"regular quad", "other conforming", "non-conforming", "degenerate triangle",
            "beam"} <= set(texts)  # the legend
    for colour in ("regular", "other", "bad", "degenerate", "beam"):
        assert any(r.get("fill") == report.COLOURS[colour] for r in view.iter("rect"))


def test_mesh_view_path_data_is_compact(small):
    mesh, q, _, _ = small
    svg, _ = report.mesh_view_svg(mesh, q)
    data = " ".join(p.get("d") for p in ElementTree.fromstring(svg).iter("path"))
    assert not re.search(r"\.\d\d", data)  # 0.1 px
    assert not re.search(r"\.0(?!\d)", data)  # whole numbers without ".0"
    assert " -" not in data


def two_quad_mesh(bad_height):
    """A unit square (regular) at z = 0 and a sheared quad (non-conforming) above it at
    ``bad_height`` mm: seen from above the higher one is nearer to the viewer."""
    nodes = [[0, 0, 0], [1000, 0, 0], [1000, 1000, 0], [0, 1000, 0],
             [-500, 0, bad_height], [500, 0, bad_height], [1500, 900, bad_height],
             [500, 900, bad_height]]
    return ShellMesh(nodes=nodes, quads=[[0, 1, 2, 3], [4, 5, 6, 7]],
                     triangles=np.zeros((0, 3)), beams=[], quad_plate=[0, 1], triangle_plate=[],
                     beam_rod=[], plate_ids=["a", "b"], plate_kind=["plate", "plate"],
                     plate_thickness=[10.0, 10.0], rod_ids=[], rod_kind=[])


@pytest.mark.parametrize("bad_height, order", [(500.0, ["regular", "bad"]),
                                               (-500.0, ["bad", "regular"])])
def test_mesh_view_draws_far_to_near(bad_height, order):
    mesh = two_quad_mesh(bad_height)
    q = quality.element_quality(mesh)
    assert list(q.regular) == [True, False] and list(q.conforming) == [True, False]
    svg, _ = report.mesh_view_svg(mesh, q)
    assert [shade_category(fill) for fill, _ in filled_paths(ElementTree.fromstring(svg))] == order


def test_large_mesh_view_is_capped(small):
    mesh, q, _, _ = small
    bad = int((~q.conforming).sum())
    svg, note = report.mesh_view_svg(mesh, q, limit=300)
    view = ElementTree.fromstring(svg)
    assert "exceed the drawing limit of 300" in note
    assert "{:,} non-conforming".format(bad) in note
    assert "a random {:,} of the {:,} others".format(300 - bad, q.n_elements - bad) in note
    paths = filled_paths(view)
    assert {shade_category(fill) for fill, _ in paths} <= {"bad", "degenerate"}
    assert sum(n for _, n in paths) == bad and wire_polygons(view) == 300 - bad

    svg, note = report.mesh_view_svg(mesh, q, limit=100)  # fewer places than bad elements
    view = ElementTree.fromstring(svg)
    assert "shown are 100 non-conforming" in note
    assert sum(n for _, n in filled_paths(view)) == 100 and wire_polygons(view) == 0


def test_long_runs_are_split_into_paths_qt_can_read():
    side = 50  # a flat grid of squares: one colour, so one run of 2,500 polygons
    n = side + 1
    x, y = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float), indexing="ij")
    nodes = np.stack([x.ravel(), y.ravel(), np.zeros(n * n)], axis=1) * 500.0
    n00 = (np.arange(side)[:, None] * n + np.arange(side)[None, :]).ravel()
    mesh = ShellMesh(nodes=nodes, quads=np.stack([n00, n00 + n, n00 + n + 1, n00 + 1], axis=1),
                     triangles=np.zeros((0, 3)), beams=[], quad_plate=np.zeros(side * side),
                     triangle_plate=[], beam_rod=[], plate_ids=["deck"], plate_kind=["plate"],
                     plate_thickness=[10.0], rod_ids=[], rod_kind=[])
    q = quality.element_quality(mesh)
    assert q.regular.all()
    svg, _ = report.mesh_view_svg(mesh, q)
    paths = filled_paths(ElementTree.fromstring(svg))
    assert len({fill for fill, _ in paths}) == 1
    assert [n for _, n in paths] == [report.PATH_CHUNK, side * side - report.PATH_CHUNK]


def panel_frames(histograms):
    """The four panels' frames (x, y, width, height), in reading order."""
    return [tuple(float(r.get(k)) for k in ("x", "y", "width", "height"))
            for r in histograms.iter("rect") if r.get("stroke") == "#000"]


def vertical_lines(histograms, colour, frame):
    """x of the vertical lines of a colour inside a panel's frame."""
    x0, y0, w, h = frame
    lines = [[float(v) for v in re.match(r"M([\d.]+) ([\d.]+)V", p.get("d")).groups()]
             for p in histograms.iter("path") if p.get("stroke") == colour and "V" in p.get("d")]
    return sorted(x for x, y in lines if x0 <= x <= x0 + w and y0 <= y <= y0 + h)


def test_histograms_axes_labels_and_limits(small):
    _, q, _, _ = small
    histograms = ElementTree.fromstring(report.histograms_svg(q))
    texts = [t.text for t in histograms.iter("text")]
    for title, xlabel in report.HISTOGRAM_PANELS:
        assert title in texts and xlabel in texts
    assert texts.count("count") == 4
    assert {"0", "20", "100", "0.2", "0.8", "count"} <= set(texts)  # tick labels
    assert {"class limits 45 / 135", "quad limit 1/3", "triangle limit 1/5",
            "degenerate triangle", "eta bar", "quad corners", "triangle corners"} <= set(texts)
    frames = panel_frames(histograms)
    assert len(frames) == 4
    top_angle = np.arange(0.0, max(180.0, float(np.nanmax(q.angles))) + 2.5, 2.5)[-1]
    x0, _, w, _ = frames[0]
    assert vertical_lines(histograms, "#ff0000", frames[0]) == pytest.approx(
        [x0 + 45.0 / top_angle * w, x0 + 135.0 / top_angle * w], abs=0.06)
    assert vertical_lines(histograms, "#008000", frames[0]) == pytest.approx(
        [x0 + 80.0 / top_angle * w, x0 + 100.0 / top_angle * w], abs=0.06)
    x0, _, w, _ = frames[1]
    assert vertical_lines(histograms, "#ff0000", frames[1]) == pytest.approx(
        [x0 + w / 5.0, x0 + w / 3.0], abs=0.06)
    # the stacked bars reach the highest count (the y axis ends at 1.08 times it)
    x0, y0, w, h = frames[2]
    starts = [(p, [float(v) for v in re.match(r"M([\d.]+) ([\d.]+)", p.get("d")).groups()])
              for p in histograms.iter("path") if p.get("fill") == report.QUAD_COLOUR]
    eta = [p for p, (x, y) in starts if x0 <= x <= x0 + w and y0 <= y <= y0 + h]
    assert len(eta) == 1
    ys = [float(v) for v in re.findall(r"[\d.]+", eta[0].get("d"))[1::2]]
    assert min(ys) == pytest.approx(y0 + h - h / 1.08, abs=0.06)


def test_report_html_computes_missing_parts_and_respects_render_off(tmp_path, small):
    mesh, q, _, _ = small
    path = tmp_path / "report.html"
    report.write_report_html(path, mesh, q, MeshOptions(render=False))
    text = path.read_text(encoding="utf-8")
    assert [svg.get("aria-label") for svg in embedded_svgs(text)] == ["histograms"]
    assert "render option off" in text and "lambda" in text


def test_reference_key_from_source():
    assert report.reference_key("a/b/GeometryData2.json") == "G2"
    assert report.reference_key("WarpedGeometryData1.json") == "W1"
    assert report.reference_key("ship.FCStd") is None and report.reference_key(None) is None


def test_html_report_of_12000_elements_is_fast(tmp_path):
    mesh = folded_grid(110)
    q = quality.element_quality(mesh)
    assert 11_500 < q.n_elements < 13_500
    summary = quality.summary(mesh, q)
    checks = quality.check_conformity(mesh, quality=q)
    before = set(sys.modules)
    wall, cpu = time.perf_counter(), time.process_time()
    report.write_report_html(tmp_path / "report.html", mesh, q, MeshOptions(), None, summary,
                             checks)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    assert not [m for m in set(sys.modules) - before if m.startswith("matplotlib")]
    # CPU time: other jobs on a shared machine stretch the wall clock, not the work done
    # (about 0.07 s here; the matplotlib pictures took 0.4-0.6 s)
    assert cpu < 0.5, "report.html took {:.2f} s CPU ({:.2f} s wall)".format(cpu, wall)
    assert len(embedded_svgs((tmp_path / "report.html").read_text(encoding="utf-8"))) == 2
