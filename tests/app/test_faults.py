"""Faults while a result is written (issue 14): OUTDIR always holds one whole result, old or new.

An old result (the panel at size factor 1.3) sits in OUTDIR; a new run (size factor 1) is killed
with SIGKILL at each stage line of its JSON progress, runs out of disk space, is interrupted,
or races another run. OUTDIR is whole when report.json, mesh.npz and mesh.msh all count the
elements of one and the same run. Nothing temporary is left (a staging folder a SIGKILL left is
removed by the next run on that OUTDIR).
"""

import errno
import json
import os
import pathlib
import random
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from freecad_shipmesh.core import formats
from test_pipeline import stiffened_panel

ROOT = pathlib.Path(__file__).resolve().parents[2]
CLI = [sys.executable, str(ROOT / "bin" / "shipmesh"), "mesh"]
OLD, NEW = ["--size-factor", "1.3"], ["--size-factor", "1.0"]
STAGES = ("load", "refine", "mesh", "quality", "report", "done")


def signature(out):
    """(report's quads, triangles, beams), checked against mesh.npz and mesh.msh: raises
    AssertionError when the three files are not of one run."""
    report = json.loads((out / "report.json").read_text())
    counts = (report["quads"], report["triangles"], report["beams"])
    with np.load(out / "mesh.npz") as npz:
        assert (len(npz["quads"]), len(npz["triangles"]), len(npz["beams"])) == counts
    lines = (out / "mesh.msh").read_text().splitlines()
    header = lines[lines.index("$Elements") + 1].split()
    assert int(header[1]) == sum(counts), "mesh.msh is not report.json's mesh"
    assert lines[-1] == "$EndElements"
    return counts


def leftovers(parent, out):
    """Staging folders and lock files beside OUTDIR."""
    return sorted(p.name for p in parent.iterdir() if p.name.startswith("." + out.name))


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    """The input, and the signatures of the old and the new result."""
    folder = tmp_path_factory.mktemp("faults")
    src = folder / "panel.json"
    formats.dump(stiffened_panel(), src)
    found = {}
    for name, options in (("old", OLD), ("new", NEW)):
        out = folder / name
        done = run(src, out, options)
        assert done.returncode == 0, done.stderr[-2000:]
        found[name] = signature(out)
    assert found["old"] != found["new"]
    return src, folder, found


def run(src, out, options=(), extra=(), **kwargs):
    return subprocess.run(CLI + [str(src), "-o", str(out), "--no-render"] + list(options)
                          + list(extra), capture_output=True, text=True, timeout=300, **kwargs)


def old_result(model, tmp_path):
    """OUTDIR holding the old result (copied), and its parent."""
    src, folder, _ = model
    out = tmp_path / "out"
    shutil.copytree(folder / "old", out)
    return out


def start(src, out, options=NEW, extra=()):
    return subprocess.Popen(CLI + [str(src), "-o", str(out), "--no-render",
                                   "--progress-format", "json"] + list(options) + list(extra),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def wait_for_stage(proc, stage):
    """Read progress lines up to the first of `stage`; False if the run ended first."""
    for line in proc.stderr:
        if line.startswith("{") and json.loads(line)["stage"] == stage:
            return True
    return False


def children(pid):
    try:
        text = pathlib.Path("/proc/{0}/task/{0}/children".format(pid)).read_text()
    except OSError:
        return []
    return [int(p) for p in text.split()]


def gone(pids, seconds=10.0):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        alive = []
        for pid in pids:
            try:
                state = pathlib.Path("/proc/{}/stat".format(pid)).read_text().split()[2]
            except OSError:
                continue
            if state != "Z":
                alive.append(pid)
        if not alive:
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("stage", STAGES)
def test_a_run_killed_at_any_stage_leaves_outdir_whole(model, tmp_path, stage):
    src, _, found = model
    out = old_result(model, tmp_path)
    proc = start(src, out)
    reached = wait_for_stage(proc, stage)
    proc.kill()
    proc.wait()
    assert reached, "the run ended before its {} line".format(stage)
    assert signature(out) in (found["old"], found["new"])
    if stage != "done":
        assert signature(out) == found["old"]
    again = run(src, out, NEW)  # takes the dead run's lock over, removes its staging folder
    assert again.returncode == 0, again.stderr[-2000:]
    assert signature(out) == found["new"]
    assert leftovers(tmp_path, out) == []


def test_runs_killed_at_random_moments_leave_outdir_whole(model, tmp_path):
    src, _, found = model
    out = old_result(model, tmp_path)
    rng = random.Random(14)
    for _ in range(6):
        proc = start(src, out)
        time.sleep(rng.uniform(0.0, 1.5))
        proc.kill()
        proc.communicate()
        assert signature(out) in (found["old"], found["new"])


def test_two_runs_on_one_outdir_never_mix_it(model, tmp_path):
    src, _, found = model
    out = old_result(model, tmp_path)
    refused = 0
    for k in range(5):
        options = NEW if k % 2 else OLD
        first, second = start(src, out, options), start(src, out, options)
        errors = [p.communicate()[1] for p in (first, second)]
        codes = [first.returncode, second.returncode]
        assert sorted(set(codes)) in ([0], [0, 2]), errors
        for code, err in zip(codes, errors):
            if code == 2:
                refused += 1
                last = err.strip().splitlines()[-1]
                assert "another run holds it (pid" in last and "Traceback" not in err
        assert signature(out) == found["new" if k % 2 else "old"]
    assert refused, "the runs never overlapped: the lock was not exercised"
    assert leftovers(tmp_path, out) == []


def test_a_lock_left_by_a_dead_run_is_taken_over(model, tmp_path):
    src, _, found = model
    out = old_result(model, tmp_path)
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    lock = tmp_path / ".out.shipmesh-lock"
    lock.write_text(json.dumps({"pid": int(dead), "host": os.uname().nodename,
                                "started": "then"}))
    done = run(src, out, NEW)
    assert done.returncode == 0, done.stderr[-2000:]
    assert signature(out) == found["new"]
    assert leftovers(tmp_path, out) == []


def mount_tmpfs(folder, size, options=""):
    """A tmpfs at `folder` (root only); False where it cannot be mounted."""
    if not hasattr(os, "geteuid") or os.geteuid() != 0 or not shutil.which("mount"):
        return False
    folder.mkdir(exist_ok=True)
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size={}{}".format(size, options),
                           "tmpfs", str(folder)], capture_output=True)
    return done.returncode == 0


def test_a_full_disk_exits_3_naming_the_file_and_keeps_the_old_result(model, tmp_path):
    src, folder, found = model
    disk = tmp_path / "disk"
    if not mount_tmpfs(disk, "200k"):
        pytest.skip("no tmpfs can be mounted here (root only); "
                    "test_an_injected_enospc_... covers the fault in-process")
    try:
        out = disk / "out"
        shutil.copytree(folder / "old", out)
        done = run(src, out, NEW, ["--format", "msh,bdf,inp,unv"])
        assert done.returncode == 3, done.stderr[-2000:]
        last = done.stderr.strip().splitlines()[-1]
        assert "No space left on device" in last and str(out) in last
        assert "Traceback" not in done.stderr
        assert signature(out) == found["old"]
        assert leftovers(disk, out) == []
    finally:
        subprocess.run(["umount", str(disk)], check=False)


def test_an_injected_enospc_exits_3_and_keeps_the_old_result(model, tmp_path, monkeypatch,
                                                              capsys):
    """The same fault without a file system to fill: mesh.npz's write fails in-process."""
    from freecad_shipmesh.app import pipeline
    from freecad_shipmesh.core.mesh import ShellMesh

    src, _, found = model
    out = old_result(model, tmp_path)

    def full(self, path):
        with open(path, "wb") as handle:
            handle.write(b"half")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(ShellMesh, "save_npz", full)
    code = pipeline.main(["mesh", str(src), "-o", str(out), "--no-render"] + NEW)
    err = capsys.readouterr().err
    assert code == 3
    assert "{}: No space left on device".format(out / "mesh.npz") in err
    assert signature(out) == found["old"]
    assert leftovers(tmp_path, out) == []


def test_an_outdir_on_a_read_only_file_system_exits_2_before_any_work(model, tmp_path):
    src, folder, found = model
    disk = tmp_path / "disk"
    if not mount_tmpfs(disk, "1m"):
        pytest.skip("no tmpfs can be mounted here (root only)")
    try:
        shutil.copytree(folder / "old", disk / "out")
        subprocess.run(["mount", "-o", "remount,ro", str(disk)], check=True)
        done = subprocess.run(CLI + [str(src), "-o", str(disk / "out"), "--progress-format",
                                     "json"] + NEW, capture_output=True, text=True, timeout=120)
        assert done.returncode == 2, done.stderr
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and "Read-only file system" in lines[0], lines
        assert str(disk / "out") in lines[0]
        assert signature(disk / "out") == found["old"]
    finally:
        subprocess.run(["umount", str(disk)], check=False)


def as_nobody():
    os.setgid(65534)
    os.setuid(65534)


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0,
                    reason="needs root to run the CLI as another user")
def test_a_folder_it_may_not_write_exits_2_before_any_work(model, tmp_path):
    """EACCES: a parent folder (and an OUTDIR) of another user, run as nobody."""
    src, folder, found = model
    shared = pathlib.Path(tmp_path.parent.parent.parent) / "shipmesh-eacces-{}".format(
        os.getpid())
    shared.mkdir(mode=0o755)
    try:
        shutil.copy(src, shared / "panel.json")
        os.chmod(shared / "panel.json", 0o644)
        shutil.copytree(folder / "old", shared / "out")
        for out in (shared / "new", shared / "out"):
            done = subprocess.run(CLI + [str(shared / "panel.json"), "-o", str(out)], cwd="/",
                                  capture_output=True, text=True, timeout=120,
                                  preexec_fn=as_nobody, env=dict(os.environ, HOME="/tmp"))
            assert done.returncode == 2, done.stderr
            lines = done.stderr.strip().splitlines()
            assert len(lines) == 1 and "Permission denied" in lines[0], lines
        assert signature(shared / "out") == found["old"]
        assert sorted(p.name for p in shared.iterdir()) == ["out", "panel.json"]
    finally:
        shutil.rmtree(shared)


def test_an_outdir_that_is_a_file_exits_2(model, tmp_path):
    src, _, _ = model
    target = tmp_path / "out"
    target.write_text("mine")
    done = run(src, target, NEW)
    assert done.returncode == 2
    assert "is a file, not a folder" in done.stderr.strip().splitlines()[-1]
    assert target.read_text() == "mine"


def test_what_else_outdir_holds_is_kept_and_a_stale_export_is_not(model, tmp_path):
    src, _, found = model
    out = old_result(model, tmp_path)
    (out / "notes.txt").write_text("mine")
    (out / "mesh.bdf").write_text("an export of the old mesh")
    done = run(src, out, NEW)
    assert done.returncode == 0, done.stderr[-2000:]
    assert (out / "notes.txt").read_text() == "mine"
    assert not (out / "mesh.bdf").exists(), "an old export beside the new mesh would mix them"
    assert signature(out) == found["new"]


def test_bad_input_after_the_gmsh_process_started_leaves_nothing_behind(model, tmp_path):
    d = stiffened_panel()
    d.plates["frame"].corners[2] = "nowhere"
    src = tmp_path / "bad.json"
    formats.dump(d, src)
    temp = tmp_path / "temp"
    temp.mkdir()
    done = run(src, tmp_path / "out", env=dict(os.environ, TMPDIR=str(temp)))
    assert done.returncode == 2
    assert list(temp.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.json", "temp"]


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_run_in_one_line_with_its_children(model, tmp_path, signum, code):
    src, _, found = model
    out = old_result(model, tmp_path)
    proc = start(src, out)
    assert wait_for_stage(proc, "refine")
    kids = children(proc.pid)
    proc.send_signal(signum)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == code, err
    assert "Traceback" not in err
    last = json.loads(err.strip().splitlines()[-1])
    assert last["stage"] == "error" and "interrupted ({})".format(signum.name) in last["message"]
    assert kids and gone(kids), "the Gmsh process outlived the run"
    assert signature(out) == found["old"]
    assert leftovers(tmp_path, out) == []


SLOW_SEQUENCE = ",".join(["0.5", "0.45", "0.4", "0.35", "0.3", "0.25"] + ["0.2"] * 30)  # 36 more
# meshings, the last 30 at 25 x the elements: the run outlasts 1.5 s on any machine here
# (with 0.5,0.4,0.3,0.25 it once ended in time, exit 0, and with the seven down to 0.2 once
# too, in 1.38 s on a quiet machine)


@pytest.mark.parametrize("limit", ["0.2", "1.5"])
def test_the_time_limit_covers_every_stage_and_names_the_one_it_ran_out_in(model, tmp_path,
                                                                           limit):
    src, _, found = model
    out = old_result(model, tmp_path)
    proc = start(src, out, NEW, ["--time-limit", limit, "--refinement-sequence",
                                 SLOW_SEQUENCE])
    time.sleep(0.1)  # the Gmsh process has started
    kids = children(proc.pid)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 3, err
    assert "Traceback" not in err
    message = json.loads(err.strip().splitlines()[-1])["message"]
    assert message.startswith("the time limit of {} s was reached in stage ".format(limit))
    assert message.split(" in stage ")[1].split(";")[0] in STAGES
    assert gone(kids)
    assert signature(out) == found["old"]
    assert leftovers(tmp_path, out) == []


def test_without_a_time_limit_the_default_one_stops_the_run(model, tmp_path, monkeypatch,
                                                            capsys):
    from freecad_shipmesh.app import pipeline

    src, _, found = model
    out = old_result(model, tmp_path)
    monkeypatch.setattr(pipeline, "DEFAULT_LIMIT_BASE", 0.3)
    monkeypatch.setattr(pipeline, "DEFAULT_LIMIT_PER_ITEM", 0.0)
    code = pipeline.main(["mesh", str(src), "-o", str(out), "--no-render",
                          "--refinement-sequence", "0.5,0.4,0.3,0.25"])
    err = capsys.readouterr().err
    assert code == 3, err
    assert "the default for this model; --time-limit sets it" in err
    assert signature(out) == found["old"]
