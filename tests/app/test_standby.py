"""`shipmesh standby`, the GUI's warm worker (app.pipeline.standby): it waits for one command
line on stdin and runs it as `shipmesh` would; an empty stdin ends it, anything but a JSON list
of strings exits 2 and says what it expected."""

import json
import subprocess

from freecad_shipmesh.core import formats
from test_pipeline import CLI
from test_pipeline import ROOT
from test_pipeline import stiffened_panel


def _standby(line, timeout=600):
    return subprocess.run(CLI + ["standby"], input=line, capture_output=True, text=True,
                          cwd=str(ROOT), timeout=timeout)


def test_the_line_it_is_given_runs_as_the_command_line_would(tmp_path):
    src = tmp_path / "panel.json"
    formats.dump(stiffened_panel(), src)
    args = ["mesh", str(src), "--no-render", "--progress-format", "json"]
    warm = _standby(json.dumps(args + ["-o", str(tmp_path / "warm")]) + "\n")
    assert warm.returncode == 0, warm.stderr
    cold = subprocess.run(CLI + args + ["-o", str(tmp_path / "cold")], capture_output=True,
                          text=True, cwd=str(ROOT), timeout=600)
    assert cold.returncode == 0, cold.stderr
    reports = [json.loads((tmp_path / k / "report.json").read_text()) for k in ("warm", "cold")]
    for key in ("elements", "quads", "triangles", "nodes", "beams", "lambda", "xi"):
        assert reports[0][key] == reports[1][key], key
    stages = [json.loads(s)["stage"] for s in warm.stderr.splitlines() if s.startswith("{")]
    assert stages[0] == "load" and stages[-1] == "done"


def test_an_empty_stdin_ends_it_quietly():
    done = _standby("", timeout=120)
    assert done.returncode == 0 and not done.stdout and not done.stderr.strip()


def test_a_line_that_is_no_command_exits_2_saying_what_it_expected():
    for line in ("mesh a.json\n", json.dumps({"mesh": 1}) + "\n", json.dumps(["mesh", 3]) + "\n",
                 json.dumps(["standby"]) + "\n"):
        done = _standby(line, timeout=120)
        assert done.returncode == 2, line
        assert "a JSON list of the arguments of a run" in done.stderr, done.stderr


def test_a_bad_command_in_the_line_is_refused_as_on_the_command_line(tmp_path):
    done = _standby(json.dumps(["mesh", str(tmp_path / "missing.json"), "-o",
                                str(tmp_path / "out")]) + "\n", timeout=120)
    assert done.returncode == 2
    assert "missing.json" in done.stderr
