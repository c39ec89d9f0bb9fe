#!/usr/bin/python3
"""Run the GUI tests (tests/gui/test_*.py) inside a real FreeCAD GUI under Xvfb.

Launches ``xvfb-run -a freecad tests/gui/gui_runner.py``; the runner starts pytest once the GUI
is up, writes pytest's exit code and output to files and quits FreeCAD. This script prints
pytest's output (ending with its summary line) and exits with pytest's code. A FreeCAD that
hangs or dies is killed after --timeout seconds and reported as a failure (exit 1).

FreeCAD runs with a fresh user folder (FREECAD_USER_HOME) whose Mod/freecad-shipmesh is this
checkout, so the tests load this working tree (not whatever the shared Mod link points at) with
default preferences. --layout copy installs a copy instead of a link, as the Addon Manager does.

Usage: /usr/bin/python3 tests/gui/run_gui_tests.py [--timeout S] [--layout link|copy]
       [pytest arguments...]
"""

import argparse
import json
import os
import pathlib
import re
import shutil
import signal
import subprocess
import sys
import tempfile

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parents[1]
SUMMARY = re.compile(r"^=+ .* in [0-9.]+s.* =+$")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timeout", type=float, default=1500.0,
                        help="seconds before FreeCAD is killed (default %(default)s)")
    parser.add_argument("--freecad", default=shutil.which("freecad") or "freecad")
    parser.add_argument("--layout", choices=("link", "copy"), default="link",
                        help="how the workbench sits in the Mod folder (default %(default)s)")
    parser.add_argument("--keep", action="store_true",
                        help="keep the run's folder (FreeCAD's own output: freecad.log)")
    args, pytest_args = parser.parse_known_args(argv)
    if not shutil.which("xvfb-run"):
        print("run_gui_tests: xvfb-run not found (apt-get install xvfb xauth)")
        return 1
    work = pathlib.Path(tempfile.mkdtemp(prefix="shipmesh-gui-tests-"))
    result, log, output = work / "result.json", work / "pytest.log", work / "freecad.log"
    install = work / "home" / "Mod" / "freecad-shipmesh"
    install.parent.mkdir(parents=True)
    if args.layout == "link":
        install.symlink_to(ROOT, target_is_directory=True)
    else:
        shutil.copytree(ROOT, install, symlinks=True,
                        ignore=shutil.ignore_patterns(".git", "build", "__pycache__", "*.pyc"))
    env = dict(os.environ)
    env.update({
        "QTWEBENGINE_DISABLE_SANDBOX": "1",
        "FREECAD_USER_HOME": str(work / "home"),
        "SHIPMESH_ROOT": str(install),
        "SHIPMESH_GUI_RESULT": str(result),
        "SHIPMESH_GUI_LOG": str(log),
        "SHIPMESH_GUI_ARGS": json.dumps(pytest_args),
    })
    command = ["xvfb-run", "-a", "-s", "-screen 0 1600x1000x24", args.freecad,
               str(HERE / "gui_runner.py")]
    with open(output, "wb") as sink:
        proc = subprocess.Popen(command, env=env, stdout=sink, stderr=subprocess.STDOUT,
                                cwd=str(ROOT), start_new_session=True)
        try:
            proc.wait(timeout=args.timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            print("run_gui_tests: FreeCAD did not finish within {:.0f} s: killed".format(
                args.timeout))
    if log.exists():
        sys.stdout.write(log.read_text(errors="replace"))
    if not result.exists():
        tail = output.read_text(errors="replace").splitlines()[-40:] if output.exists() else []
        print("run_gui_tests: no result from FreeCAD (exit status {}); its last output:".format(
            proc.returncode))
        print("\n".join(tail))
        return 1
    data = json.loads(result.read_text())
    lines = log.read_text(errors="replace").splitlines() if log.exists() else []
    summary = next((line for line in reversed(lines) if SUMMARY.match(line.strip())), None)
    print(summary or "run_gui_tests: pytest exit code {}".format(data.get("exit")))
    if args.keep:
        print("run_gui_tests: FreeCAD's output is in {}".format(output))
    else:
        shutil.rmtree(work, ignore_errors=True)
    return int(data.get("exit", 1))


if __name__ == "__main__":
    sys.exit(main())
