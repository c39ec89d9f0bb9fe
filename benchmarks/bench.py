"""`make bench`: the headless pipeline on the reference files, on the bundled sample at
growing sizes (its JSON, meshed by `bin/shipmesh mesh`: SHIPMESH_BENCH_SIZES, default 8,000,
32,000, 130,000 and 500,000 elements asked of core.sample) and on large corpus models
(core/corpus.py: SHIPMESH_BENCH_CORPUS seeds, default 1001 and 1002, of about 2,000 plates with
web strips of 20 to 100 mm), each as its own process (start to report written), beside
DOMAIN.md's figures. Then the ratios the speed targets are read as, each measured in this run:
G1 against the seed paper's code (`make bench-seed` sets up its venv; runs alternate, ours and
its, SHIPMESH_BENCH_SEED_RUNS times each), the exponent of time against elements over the
sample, and the part of the GUI's route that runs without a GUI (document -> dictionary, and
the result loaded into a document). Prints a table; asserts nothing (machines here are noisy:
compare ratios within one run; SHIPMESH_BENCH_PARTS picks among reference, openings,
growth, corpus, seed and gui). Peak MB is the largest resident size of one process of that run
(its own or its Gmsh process's)."""

import json
import math
import os
import pathlib
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
REFERENCE = pathlib.Path(os.environ.get("SHIPMESH_REFERENCE", ROOT.parent / "shared" /
                                        "reference"))
SEED = {"G1": (0.922, 74.8, 5.4, 96.2, 0.947, 12051, 4.1),
        "G2": (0.865, 53.8, 11.4, 90.6, 0.898, 7996, 4.3),
        "W1": (0.866, 52.2, 12.5, 90.2, 0.923, 6247, 5.4)}
FILES = {"G1": "GeometryData1.json", "G2": "GeometryData2.json", "W1": "WarpedGeometryData1.json"}
CORPUS_PLATES, CORPUS_STRIPS = 2000, (20.0, 100.0)  # the large corpus models: plates, strip mm
SEED_CODE = pathlib.Path(os.environ.get("SHIPMESH_SEED_CODE", ROOT.parent / "shared" /
                                        "seed-code"))
SEED_PYTHON = pathlib.Path(os.environ.get("SHIPMESH_SEED_PYTHON", ROOT / "build" / "seed-venv" /
                                          "bin" / "python"))
TARGETS = {"seed": 5.0, "growth": 4.4, "corpus_s": 20.0, "corpus_mb": 1536.0, "gui_s": 0.5}


def timed_child(cmd, cwd=None, env=None):
    """(return code, wall s, CPU s, peak RSS MB, stderr) of one child process; the CPU time and
    peak come from its own wait4 (the peak is its largest process's, its Gmsh process too)."""
    start = time.perf_counter()
    with tempfile.TemporaryFile() as err:
        proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        wall = time.perf_counter() - start
        err.seek(0)
        tail = err.read().decode("utf-8", "replace")[-400:]
    return (proc.returncode, wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024.0,
            tail)


def run(args, outdir):
    code, wall, cpu, peak, err = timed_child(
        [sys.executable, str(ROOT / "bin" / "shipmesh")] + args + ["-o", str(outdir),
                                                                  "--no-render"])
    if code != 0 and not (code == 3 and (outdir / "report.json").exists()):
        return None, wall, err  # exit 3 with a report: a conformity check failed
    report = json.loads((outdir / "report.json").read_text())
    report["_cpu"], report["_peak_mb"] = cpu, peak
    return report, wall, ""


def row(name, report, wall):
    t = report["timings"]
    return ("{:10s} {:>7} {:>6.3f} {:>5.1f} {:>5.1f} {:>6.1f} {:>6.3f} {:>6.2f} {:>6.2f} {:>6.2f} "
            "{:>6.2f} {:>7.2f} {:>7.0f}".format(
                name, report["elements"], report["eta_bar"] or 0, report["xi"], report["tau"],
                report["lambda"], report["sicn"] or 0, t["refine"], t["mesh"], t["quality"],
                t["total"], wall, report["_peak_mb"]))


def main():
    header = ("{:10s} {:>7} {:>6} {:>5} {:>5} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>7} {:>7}"
              .format("model", "elems", "eta", "xi", "tau", "lambda", "SICN", "refine", "mesh",
                      "qual", "total", "wall s", "peak MB"))
    print(header)
    sys.path.insert(0, str(ROOT))
    parts = os.environ.get("SHIPMESH_BENCH_PARTS",
                           "reference,openings,growth,corpus,seed,gui").split(",")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        for key, name in FILES.items() if "reference" in parts else ():
            path = REFERENCE / name
            if not path.exists():
                print("{:10s} skipped: {} not found".format(key, path))
                continue
            report, wall, err = run(["mesh", str(path)], tmp / key)
            if report is None:
                print("{:10s} FAILED {}".format(key, err))
                continue
            print(row(key, report, wall))
            s = SEED[key]
            print("{:10s} {:>7} {:>6.3f} {:>5.1f} {:>5.1f} {:>6.1f} {:>6.3f} {:>41}".format(
                "  seed", s[5], s[0], s[1], s[2], s[3], s[4], "{:.1f} s".format(s[6])))
        for name, part in (("openings", openings_rows), ("growth", growth_rows),
                           ("corpus", corpus_rows), ("seed", seed_rows), ("gui", gui_rows)):
            if name in parts:
                part(tmp)


def openings_rows(tmp):
    """Issue 15's openings test (core.openings_sample: a deck and a web holding every opening
    kind at every rotation, 250 mm elements): the row, and each plate's lambda and xi beside
    the issue's targets (lambda >= 96, xi >= 50 on the whole)."""
    from freecad_shipmesh.core import formats, openings_sample, quality
    from freecad_shipmesh.core.mesh import ShellMesh

    source = tmp / "openings.json"
    formats.dump(openings_sample.model(), source)
    report, wall, err = run(["mesh", str(source)], tmp / "openings")
    if report is None:
        print("{:10s} FAILED {}".format("openings", err))
        return
    print(row("openings", report, wall))
    mesh = ShellMesh.load_npz(str(tmp / "openings" / "mesh.npz"))
    q = quality.element_quality(mesh)
    plates = ", ".join("{} {}: lambda {:.1f}, xi {:.1f}".format(
        mesh.plate_kind[k], pid, 100.0 * q.conforming[q.plate == k].mean(),
        100.0 * q.regular[q.plate == k].mean()) for k, pid in enumerate(mesh.plate_ids))
    print("{:10s} {}; density {:.2f}; targets lambda >= 96, xi >= 50: {}".format(
        "openings", plates, report["element_density"],
        "met" if report["lambda"] >= 96.0 and report["xi"] >= 50.0 else "not met"))


def growth_rows(tmp):
    """The sample at growing sizes: each step's element and time ratios, and the exponent k of
    time ~ elements**k fitted over all of them (least squares on the logarithms)."""
    from freecad_shipmesh.core import formats, sample

    walls = {}
    for target in [int(x) for x in os.environ.get("SHIPMESH_BENCH_SIZES",
                                                  "8000,32000,130000,500000").split(",")]:
        source = tmp / "sample{}.json".format(target)
        formats.dump(sample.sample_for_elements(target), source)
        report, wall, err = run(["mesh", str(source)], tmp / str(target))
        if report is None:
            print("sample {:>6} FAILED {}".format(target, err))
            continue
        walls[target] = (report["elements"], wall)
        print(row("S{}".format(target), report, wall), flush=True)
        shutil.rmtree(tmp / str(target), ignore_errors=True)
    sizes = sorted(walls)
    for a, b in zip(sizes, sizes[1:]):
        (ea, wa), (eb, wb) = walls[a], walls[b]
        k = math.log(wb / wa) / math.log(eb / ea) if eb != ea else float("nan")
        print("growth {} -> {} elements: {:.2f}x the elements cost {:.2f}x the time, 4x "
              "would cost {:.2f}x (target <= {:.1f}x)".format(ea, eb, eb / ea, wb / wa,
                                                               4.0 ** k, TARGETS["growth"]))
    if len(sizes) > 1:
        k = exponent_of(walls)
        print("growth exponent: time ~ elements^{:.2f} over {} sizes (4x the elements: {:.2f}x "
              "the time)".format(k, len(sizes), 4.0 ** k))


def exponent_of(walls):
    x = [math.log(e) for e, _ in walls.values()]
    y = [math.log(w) for _, w in walls.values()]
    mx, my = statistics.fmean(x), statistics.fmean(y)
    return (sum((a - mx) * (b - my) for a, b in zip(x, y))
            / max(sum((a - mx) ** 2 for a in x), 1e-300))


def seed_rows(tmp):
    """G1 end to end, ours and the seed's code, alternating: medians and their ratio."""
    source = REFERENCE / FILES["G1"]
    if not SEED_PYTHON.exists() or not (SEED_CODE / "Execute-pyREMAKEmsh.py").exists():
        print("seed      skipped: no {} (make bench-seed) or no {}".format(SEED_PYTHON,
                                                                         SEED_CODE))
        return
    if not source.exists():
        return
    scratch = tmp / "seed"
    scratch.mkdir()
    for name in ("pyREMAKEmsh.py", "Execute-pyREMAKEmsh.py"):
        shutil.copy(SEED_CODE / name, scratch / name)
    env = dict(os.environ, MPLBACKEND="Agg")
    ours, theirs = [], []
    for k in range(int(os.environ.get("SHIPMESH_BENCH_SEED_RUNS", "3"))):
        report, wall, err = run(["mesh", str(source)], tmp / "G1-ab{}".format(k))
        if report is None:
            print("G1 ours FAILED {}".format(err))
            return
        ours.append(wall)
        mesh = scratch / "RecombinedFinalMesh-{}.msh".format(source.stem)
        if mesh.exists():
            mesh.unlink()
        _, wall, _, _, err = timed_child([str(SEED_PYTHON), "Execute-pyREMAKEmsh.py",
                                          str(source)], cwd=scratch, env=env)
        if not mesh.exists():  # it fails in its statistics, after the mesh: that is its run
            print("G1 seed FAILED {}".format(err))
            return
        theirs.append(wall)
    a, b = statistics.median(ours), statistics.median(theirs)
    print("G1 ours vs the seed's code, {} alternating runs each: median {:.2f} s against "
          "{:.2f} s: {:.2f}x faster (target >= {:.0f}x)".format(len(ours), a, b, b / a,
                                                                 TARGETS["seed"]))


def gui_rows(tmp):
    """What the GUI's route does beyond `bin/shipmesh mesh`, without a GUI: G1 built as a
    FreeCAD document, the dictionary read back from it and written as the worker's input
    (gui.task_mesh.export_input's two calls), and the run's output loaded into a result object
    (app.result.apply_run). The view's colouring needs FreeCADGui and is not measured."""
    source = REFERENCE / FILES["G1"]
    if not source.exists():
        return
    from freecad_shipmesh.freecad_path import ensure_freecad

    ensure_freecad()
    import FreeCAD

    from freecad_shipmesh.app import result, shapes
    from freecad_shipmesh.core import formats

    doc = FreeCAD.newDocument("bench")
    try:
        shapes.build_document(formats.load(source), doc)
        start = time.perf_counter()
        dictionary = shapes.dictionary_from_document(doc, warnings=[])
        formats.dump(dictionary, tmp / "gui-input.json")
        export = time.perf_counter() - start
        report, wall, err = run(["mesh", str(tmp / "gui-input.json"), "--progress-format",
                                 "json"], tmp / "gui-out")
        if report is None:
            print("GUI route FAILED {}".format(err))
            return
        headless, headless_wall, _ = run(["mesh", str(source)], tmp / "gui-headless")
        start = time.perf_counter()
        result.apply_run(result.create(doc), str(tmp / "gui-out"))
        doc.recompute()
        load = time.perf_counter() - start
    finally:
        FreeCAD.closeDocument(doc.Name)
    print("GUI route on G1 without its view: document -> input {:.2f} s, worker {:.2f} s "
          "({} elements; the headless run of the JSON {:.2f} s, {} elements), result into the "
          "document {:.2f} s: {:.2f} s over the headless run (target <= {} s with the coloured "
          "view, which needs FreeCADGui: not measured here)".format(
              export, wall, report["elements"], headless_wall,
              headless["elements"] if headless else "-", load,
              export + wall + load - headless_wall, TARGETS["gui_s"]))


def corpus_rows(tmp):
    """Large corpus models (webs as strips of 20 to 100 mm): the indicators, element_density
    (elements x min_size**2 / meshed area) and the wall time, with the invariants they fail."""
    from freecad_shipmesh.core import corpus, formats
    from freecad_shipmesh.core.mesh import ShellMesh

    seeds = [int(x) for x in os.environ.get("SHIPMESH_BENCH_CORPUS", "1001,1002").split(",")
             if x.strip()]
    if not seeds:
        return
    print("{:10s} {:>6} {:>7} {:>6} {:>5} {:>5} {:>6} {:>6} {:>7} {:>7} {:>7}  {}".format(
        "corpus", "plates", "elems", "eta", "xi", "tau", "lambda", "SICN", "density", "wall s",
        "peak MB", "fails"))
    for seed in seeds:
        d = corpus.model(seed, plates=CORPUS_PLATES, strips=True, strip_range=CORPUS_STRIPS)
        source = tmp / "corpus{}.json".format(seed)
        formats.dump(d, source)
        outdir = tmp / "corpus{}".format(seed)
        report, wall, err = run(["mesh", str(source)], outdir)
        if report is None:
            print("C{:<9} {:>6} FAILED {}".format(seed, len(d.plates), err))
            continue
        mesh = ShellMesh.load_npz(str(outdir / "mesh.npz"))
        density = corpus.element_density(report, mesh)
        print("C{:<9} {:>6} {:>7} {:>6.3f} {:>5.1f} {:>5.1f} {:>6.1f} {:>6.3f} {:>7.2f} {:>7.1f} "
              "{:>7.0f}  {}".format(seed, len(d.plates), report["elements"],
                                    report["eta_bar"] or 0, report["xi"], report["tau"],
                                    report["lambda"], report["sicn"] or 0, density, wall,
                                    report["_peak_mb"],
                                    "; ".join(corpus.failed_invariants(report, mesh)) or "-"))
        t = report["timings"]
        print("C{:<9} refine {:.1f} s, mesh {:.1f} s; {:.1f} s against {:.0f} s, {:.0f} MB "
              "against {:.0f} MB: {}".format(
                  seed, t["refine"], t["mesh"], wall, TARGETS["corpus_s"], report["_peak_mb"],
                  TARGETS["corpus_mb"], "met" if wall <= TARGETS["corpus_s"]
                  and report["_peak_mb"] <= TARGETS["corpus_mb"] else "not met"), flush=True)


if __name__ == "__main__":
    main()
