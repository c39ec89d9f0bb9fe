"""Everything before the mesher, timed step by step: load, validation.check and refine.refine on
the bundled sample at growing sizes, each size in its own process (its own peak RSS). Not a
test: it asserts nothing; the machines here are shared, so compare figures within one run.

    /usr/bin/python3 benchmarks/bench_refine.py [--sizes 8000,32000,130000] [--direct]
        [--cache DIR] [--repeat N] [--env NAME=VALUE ...] [--quiet-wait S]

The sample is built once per size (and version of core/sample.py) and kept in --cache (default
/tmp/shipmesh-bench) as JSON: by default the dictionary that `shipmesh demo` meshes (taken
through a FreeCAD document and back, openings as outlines), with --direct the sample as built.
The steps are timed by wrapping the functions from outside and by refine's own progress
messages, so the script runs on older and newer refine.py alike (--env
SHIPMESH_REFINE_PROCESSES=1: all in one process). The digest covers the refined output (BREP
text, provenance tables, report without timings): equal digests, equal refinement.
"""

import argparse
import hashlib
import json
import os
import pathlib
import resource
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

STEPS = [
    ("read JSON", "load"),
    ("validation.check", "check"),
    ("  _check_plate", "check_plate"),
    ("    _check_openings", "check_openings"),
    ("refine.refine", "refine"),
    ("  plate faces", "faces"),
    ("  web splits, holes, rods", "inputs"),
    ("  fuse (general_fuse)", "fuse"),
    ("    input boxes", "fuse_boxes"),
    ("    group fuses", "fuse_groups"),
    ("    glue", "fuse_glue"),
    ("    unglued check", "fuse_refuse"),
    ("  provenance + repairs", "after_fuse"),
    ("    _repairs", "repairs"),
    ("    openings removed", "without"),
    ("  RefinedStructure (BREP)", "structure"),
]


class Clock:
    """Wall and CPU seconds (this process's) per named step, summed over calls (nested steps
    are counted in both)."""

    def __init__(self):
        self.spent = {}
        self.cpu = {}
        self.calls = {}

    def add(self, name, seconds, cpu=0.0):
        self.spent[name] = self.spent.get(name, 0.0) + seconds
        self.cpu[name] = self.cpu.get(name, 0.0) + cpu
        self.calls[name] = self.calls.get(name, 0) + 1

    def wrap(self, owner, attribute, name):
        original = getattr(owner, attribute, None)
        if original is None:
            return

        def timed(*args, **kwargs):
            start, cpu = time.perf_counter(), time.process_time()
            try:
                return original(*args, **kwargs)
            finally:
                self.add(name, time.perf_counter() - start, time.process_time() - cpu)

        setattr(owner, attribute, timed)


def _peak_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _peak_children_mb():
    return resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0


def _cpu():
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime, kids.ru_utime + kids.ru_stime


def digest(refined, brep=True):
    """md5 of what refine returns, timings left out; brep False: all but the BREP text (the
    tables, centroids and measures to 6 decimals)."""
    report = {k: v for k, v in refined.report.items() if not k.startswith("time_")}
    h = hashlib.md5(refined.brep.encode() if brep else b"")
    h.update(json.dumps([refined.face_plate, refined.edge_rod, refined.edge_role, report,
                         refined.min_size, refined.max_size], sort_keys=True,
                        default=str).encode())
    for array in (refined.face_centroids, refined.face_areas, refined.edge_centroids,
                  refined.edge_lengths):
        h.update(array.round(6).tobytes())
    return h.hexdigest()[:12]


def one(path):
    """Load, check and refine one JSON file in this process; print one JSON line."""
    t0 = time.perf_counter()
    from freecad_shipmesh.freecad_path import ensure_freecad

    ensure_freecad()
    from freecad_shipmesh.app import fuse
    from freecad_shipmesh.app import refine
    from freecad_shipmesh.core import formats
    from freecad_shipmesh.core import validation
    from freecad_shipmesh.core.options import MeshOptions

    t_import = time.perf_counter() - t0
    clock = Clock()
    clock.wrap(validation, "_check_plate", "check_plate")
    clock.wrap(validation, "_check_openings", "check_openings")
    clock.wrap(fuse, "general_fuse", "fuse")
    clock.wrap(fuse, "boxes", "fuse_boxes")
    clock.wrap(fuse, "_fuse_group", "fuse_groups")
    clock.wrap(fuse, "_glue", "fuse_glue")
    clock.wrap(fuse, "_refuse_unglued", "fuse_refuse")
    clock.wrap(refine, "_repairs", "repairs")
    clock.wrap(refine, "repairs", "repairs")
    clock.wrap(refine, "_compound_without", "without")
    marks = {}

    def progress(fraction, message):
        marks.setdefault(fraction, (time.perf_counter(), time.process_time()))

    def since(begin, end):
        return end[0] - begin[0], end[1] - begin[1]

    start = (time.perf_counter(), time.process_time())
    d = formats.load(path)
    clock.add("load", *since(start, (time.perf_counter(), time.process_time())))
    peak_load = _peak_mb()
    start = (time.perf_counter(), time.process_time())
    validation.check(d)
    clock.add("check", *since(start, (time.perf_counter(), time.process_time())))
    peak_check = _peak_mb()
    start = (time.perf_counter(), time.process_time())
    refined = refine.refine(d, MeshOptions(), progress=progress)
    end = (time.perf_counter(), time.process_time())
    clock.add("refine", *since(start, end))
    fused = [t for f, t in marks.items() if 0.25 < f <= 0.8]
    if 0.15 in marks and 0.25 in marks and 1.0 in marks and fused:
        clock.add("faces", *since(start, marks[0.15]))
        clock.add("inputs", *since(marks[0.15], marks[0.25]))
        clock.add("after_fuse", *since(max(fused), marks[1.0]))
        clock.add("structure", *since(marks[1.0], end))
    cpu, cpu_children = _cpu()
    print(json.dumps({
        "input": str(path), "plates": len(d.plates), "rods": len(d.rods),
        "openings": sum(len(p.openings) for p in d.plates.values()),
        "faces": refined.report["faces"], "edges": refined.report["edges"],
        "spent": clock.spent, "spent_cpu": clock.cpu, "import": t_import,
        "total": time.perf_counter() - t0,
        "cpu": cpu, "cpu_children": cpu_children, "peak_load": peak_load,
        "peak_check": peak_check, "peak": _peak_mb(),
        "peak_children": _peak_children_mb(), "digest": digest(refined),
        "tables": digest(refined, brep=False),
        "groups": clock.calls.get("fuse_groups", 0)}))


def sample_file(size, cache, direct):
    """The cached sample JSON of about `size` elements (built and written on first use)."""
    cache.mkdir(parents=True, exist_ok=True)
    version = hashlib.md5((ROOT / "freecad_shipmesh" / "core" / "sample.py").read_bytes())
    path = cache / "sample{}{}_{}.json".format(size, "" if direct else "_fc",
                                              version.hexdigest()[:8])
    if path.exists():
        return path
    code = ("import sys; sys.path.insert(0, {root!r})\n"
            "from freecad_shipmesh.freecad_path import ensure_freecad\n"
            "ensure_freecad()\n"
            "import FreeCAD\n"
            "from freecad_shipmesh.core import formats, sample\n"
            "from freecad_shipmesh.app import shapes\n"
            "d = sample.sample_for_elements({size})\n"
            "if not {direct}:\n"
            "    doc = FreeCAD.newDocument('BenchSample')\n"
            "    shapes.build_document(d, doc)\n"
            "    back = shapes.dictionary_from_document(doc)\n"
            "    FreeCAD.closeDocument(doc.Name)\n"
            "    back.hints, back.name = d.hints, d.name\n"
            "    d = back\n"
            "formats.dump(d, {path!r})\n").format(root=str(ROOT), size=size, direct=direct,
                                                   path=str(path))
    subprocess.run([sys.executable, "-c", code], check=True)
    return path


def _row(label, values):
    return "{:28s}".format(label) + "".join("{:>14}".format(v) for v in values)


def _cell(value, cpu=None):
    if value is None:
        return "-"
    if cpu is None:
        return "{:.2f}".format(value)
    return "{:.2f} ({:.1f})".format(value, cpu)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="8000,32000,130000",
                        help="sample sizes in estimated mesh elements, comma separated")
    parser.add_argument("--direct", action="store_true",
                        help="the sample as built, not taken through FreeCAD (as demo does)")
    parser.add_argument("--cache", default="/tmp/shipmesh-bench", help="sample JSON folder")
    parser.add_argument("--repeat", type=int, default=1, help="runs per size (min is shown)")
    parser.add_argument("--env", action="append", default=[], metavar="NAME=VALUE",
                        help="environment of the runs (repeatable)")
    parser.add_argument("--quiet-wait", type=float, default=0.0, metavar="S",
                        help="before each run wait up to S s until no other thread has been "
                        "runnable for 1 s")
    parser.add_argument("--one", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.one:
        one(args.one)
        return
    env = dict(os.environ)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env.update(item.split("=", 1) for item in args.env)
    runs = []
    for size in [int(s) for s in args.sizes.split(",") if s.strip()]:
        path = sample_file(size, pathlib.Path(args.cache), args.direct)
        best = None
        for _ in range(max(1, args.repeat)):
            if args.quiet_wait:
                from compare_e2e import wait_for_quiet

                if not wait_for_quiet(args.quiet_wait):
                    print("(the machine was not quiet within {} s)".format(args.quiet_wait))
            out = subprocess.run([sys.executable, __file__, "--one", str(path)], env=env,
                                 capture_output=True, text=True)
            if out.returncode != 0:
                print("{}: failed\n{}".format(path, out.stderr[-2000:]))
                break
            run = json.loads(out.stdout.strip().splitlines()[-1])
            if best is not None and best["digest"] != run["digest"]:
                print("{}: digests differ between runs: {} {}".format(path, best["digest"],
                                                                      run["digest"]))
            if best is None or run["total"] < best["total"]:
                best = run
        if best is not None:
            runs.append((size, best))
    if not runs:
        return
    print("wall seconds (this process's CPU seconds), min of {} runs; nested steps are part "
          "of the step above".format(
        max(1, args.repeat)))
    print(_row("size", [size for size, _ in runs]))
    print(_row("plates / rods / openings", ["{}/{}/{}".format(r["plates"], r["rods"],
                                                              r["openings"]) for _, r in runs]))
    print(_row("fuse groups", [r["groups"] or "global" for _, r in runs]))
    print(_row("refined faces / edges", ["{}/{}".format(r["faces"], r["edges"])
                                         for _, r in runs]))
    print(_row("imports", [_cell(r["import"]) for _, r in runs]))
    for label, key in STEPS:
        print(_row(label, [_cell(r["spent"].get(key), r["spent_cpu"].get(key))
                           for _, r in runs]))
    print(_row("process total", [_cell(r["total"]) for _, r in runs]))
    print(_row("CPU own / children", ["{:.1f}/{:.1f}".format(r["cpu"], r["cpu_children"])
                                      for _, r in runs]))
    print(_row("peak RSS MB load/check", ["{:.0f}/{:.0f}".format(r["peak_load"],
                                                                 r["peak_check"])
                                          for _, r in runs]))
    print(_row("peak RSS MB at the end", ["{:.0f}".format(r["peak"]) for _, r in runs]))
    print(_row("peak RSS MB of a copy", ["{:.0f}".format(r.get("peak_children", 0))
                                         for _, r in runs]))
    print(_row("digest", [r["digest"] for _, r in runs]))
    print(_row("digest without BREP", [r["tables"] for _, r in runs]))


if __name__ == "__main__":
    main()
