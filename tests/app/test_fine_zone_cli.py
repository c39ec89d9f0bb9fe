"""--fine-zone on the command line and fine-mesh zones through the headless run into the report
(core.zones, app.pipeline)."""

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from freecad_shipmesh.app import pipeline
from freecad_shipmesh.core import formats
from freecad_shipmesh.core import sample
from freecad_shipmesh.core.zones import FineZone
from test_pipeline import stiffened_panel

ROOT = pathlib.Path(__file__).resolve().parents[2]
CLI = [sys.executable, str(ROOT / "bin" / "shipmesh")]


def run_cli(args):
    return subprocess.run(CLI + args, capture_output=True, text=True, cwd=str(ROOT), timeout=600)


def test_the_flag_is_repeatable_on_both_commands_and_leaves_the_options_alone():
    parser = pipeline.build_parser()
    args = parser.parse_args(["mesh", "in.json", "-o", "out", "--fine-zone", "1,2,3",
                              "--fine-zone=-10,0,5,t,300"])
    assert args.fine_zones == [FineZone((1.0, 2.0, 3.0)), FineZone((-10.0, 0.0, 5.0), None,
                                                                   300.0)]
    assert pipeline.options_from_args(args) == pipeline.MeshOptions()
    assert parser.parse_args(["demo", "--fine-zone", "0,0,0,25"]).fine_zones == [
        FineZone((0.0, 0.0, 0.0), 25.0)]
    assert parser.parse_args(["mesh", "in.json", "-o", "out"]).fine_zones is None


@pytest.mark.parametrize("command", [["mesh", "in.json"], ["demo"]])
@pytest.mark.parametrize("text, says", [("1,2", "2 values"), ("1,2,3,-5", "size -5"),
                                        ("1,2,3,x", "SIZE 'x'")])
def test_bad_flag_text_exits_2_in_one_line_naming_the_flag(tmp_path, command, text, says):
    done = run_cli(command + ["-o", str(tmp_path / "out"), "--fine-zone", text])
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    assert "--fine-zone" in lines[0] and says in lines[0]
    assert not (tmp_path / "out").exists()


def test_zones_of_the_file_and_of_the_command_line_reach_the_report(tmp_path):
    d = stiffened_panel()
    d.fine_zones = [FineZone((1500.0, 1050.0, 0.0), 50.0, 300.0, "web on deck")]
    src = tmp_path / "panel.json"
    formats.dump(d, src)
    out = tmp_path / "out"
    done = run_cli(["mesh", str(src), "-o", str(out), "--no-render", "--fine-zone",
                    "500,700,0,t", "--fine-zone", "1500,1000,-200,25,120"])
    assert done.returncode == 0, done.stderr[-2000:]
    assert "zone 2: fine-mesh zone at (500, 700, 0), size 10 mm (t), radius 100 mm" in done.stderr
    rows = json.loads((out / "report.json").read_text())["fine_zones"]
    assert [(r["name"], r["size"], r["radius"]) for r in rows] == [
        ("web on deck", 50.0, 300.0), ("zone 2", 10.0, 100.0), ("zone 3", 25.0, 120.0)]
    for row in rows:
        assert row["elements"] == row["quads"] + row["triangles"] > 0
        assert 0 < row["edge_min"] <= row["edge_max"]
        assert 0.0 <= row["share_60_120"] <= 100.0 and row["needs"] > 0
    page = (out / "report.html").read_text()
    assert "<h2>Fine-mesh zones</h2>" in page and "web on deck" in page
    plain = tmp_path / "plain"
    formats.dump(stiffened_panel(), tmp_path / "plain.json")
    done = run_cli(["mesh", str(tmp_path / "plain.json"), "-o", str(plain), "--no-render"])
    assert done.returncode == 0, done.stderr[-2000:]
    assert "fine_zones" not in json.loads((plain / "report.json").read_text())


def test_a_zone_far_from_the_structure_exits_2_naming_it(tmp_path):
    src = tmp_path / "panel.json"
    formats.dump(stiffened_panel(), src)
    done = run_cli(["mesh", str(src), "-o", str(tmp_path / "out"), "--fine-zone",
                    "1500,1000,0", "--fine-zone", "1500,1000,9000,t"])
    assert done.returncode == 2, done.stderr[-2000:]
    assert "bad input: fine zone 2: no plate within 500 mm of (1500, 1000, 9000)" in done.stderr
    assert "fine zone 1" not in done.stderr
    assert not (tmp_path / "out").exists()


def test_the_demo_takes_the_zone_of_the_command_line(tmp_path):
    d = sample.sample_for_elements(2000)
    plate = next(iter(d.plates.values()))
    at = np.mean([d.points[c] for c in plate.corners], axis=0)
    out = tmp_path / "demo"
    done = run_cli(["demo", "-o", str(out), "--elements", "2000", "--no-render",
                    "--fine-zone=" + ",".join("{:.3f}".format(v) for v in at) + ",50,400"])
    assert done.returncode == 0, done.stderr[-2000:]
    row, = json.loads((out / "report.json").read_text())["fine_zones"]
    assert (row["name"], row["size"], row["radius"]) == ("zone 1", 50.0, 400.0)
    assert row["elements"] > 0
