"""report.json (keys, strict JSON) and report.html (self-contained, images embedded, fast)."""

import base64
import json
import math
import re
import time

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


def embedded_pngs(text):
    return [base64.b64decode(b) for b in re.findall(r"data:image/png;base64,([A-Za-z0-9+/=]+)",
                                                    text)]


def test_report_html_is_self_contained(tmp_path, small):
    mesh, q, summary, checks = small
    path = tmp_path / "report.html"
    report.write_report_html(path, mesh, q, MeshOptions(), {"mesh": 1.0, "total": 1.5},
                             summary, checks, source="/x/GeometryData1.json")
    text = path.read_text(encoding="utf-8")
    images = embedded_pngs(text)
    assert len(images) >= 2  # the mesh view and the histograms
    assert all(png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 5000 for png in images)
    assert "seed paper G1" in text and "NAPA" in text and 'class="match"' in text
    assert "Defects" in text and "hanging_nodes" in text and "bulkhead-b" in text
    assert "smoothing" in text and "Timings" in text
    assert "http://" not in text and "https://" not in text and "<script" not in text
    assert "All {:,} shell elements".format(q.n_elements) in text


def test_report_html_computes_missing_parts_and_respects_render_off(tmp_path, small):
    mesh, q, _, _ = small
    path = tmp_path / "report.html"
    report.write_report_html(path, mesh, q, MeshOptions(render=False))
    text = path.read_text(encoding="utf-8")
    assert len(embedded_pngs(text)) == 1  # histograms only
    assert "render option off" in text and "lambda" in text


def test_large_mesh_view_is_capped(small):
    mesh, q, _, _ = small
    png, note = report.render_mesh_png(mesh, q, limit=300)
    assert png.startswith(b"\x89PNG")
    assert "exceed the drawing limit of 300" in note
    assert "{:,} non-conforming".format(int((~q.conforming).sum())) in note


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
    report.histograms_png(q)  # matplotlib's first-use font setup is not the report's cost
    wall, cpu = time.perf_counter(), time.process_time()
    report.write_report_html(tmp_path / "report.html", mesh, q, MeshOptions(), None, summary,
                             checks)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    # CPU time: other jobs on a shared machine stretch the wall clock, not the work done
    assert cpu < 3.0, "report.html took {:.2f} s CPU ({:.2f} s wall)".format(cpu, wall)
