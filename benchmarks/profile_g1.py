"""Where the time of one headless run goes (benchmarks/PROFILE.md is written from its output).

    /usr/bin/python3 benchmarks/profile_g1.py [INPUT] [--repeat N] [--skip-imports] [--skip-e2e]

Three parts, each repeated N times (default 3); the minimum is printed, with CPU time beside
wall time (the machines here are shared: the minimum of wall is the least disturbed run, CPU
time shows the work itself):

1. imports: each import group in a fresh interpreter, `python3 -c "<imports>"`, minus a bare
   interpreter's start.
2. stages: the pipeline's steps run in this process with wall / CPU timers around them.
   refine.py and mesher.py are not changed: their functions are wrapped from here, and the Gmsh
   API calls of mesher.Model.__init__ are timed one kind at a time after an import.
3. end to end: `bin/shipmesh mesh INPUT -o OUT` as a child process (start to report written),
   with and without --no-render, wall, CPU (user + sys of the child) and peak RSS.

Asserts nothing.
"""

import argparse
import functools
import json
import os
import pathlib
import resource
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
DEFAULT_INPUT = ROOT.parent / "shared" / "reference" / "GeometryData1.json"
FREECAD_LIB = "import sys; sys.path.append('/usr/lib/freecad/lib'); "
IMPORTS = [
    ("numpy", "import numpy"),
    ("gmsh (with numpy)", "import gmsh"),
    ("FreeCAD", FREECAD_LIB + "import FreeCAD"),
    ("FreeCAD + Part", FREECAD_LIB + "import FreeCAD, Part"),
    ("scipy.sparse.csgraph", "import scipy.sparse.csgraph"),
    ("pipeline module (what bin/shipmesh imports)",
     "import sys; sys.path.insert(0, {!r}); import freecad_shipmesh.app.pipeline".format(
         str(ROOT))),
    ("pipeline + refine + mesher + quality + report",
     "import sys; sys.path.insert(0, {!r}); import freecad_shipmesh.app.pipeline; "
     "import freecad_shipmesh.app.refine, freecad_shipmesh.core.mesher, "
     "freecad_shipmesh.core.quality, freecad_shipmesh.core.report".format(str(ROOT))),
]


def child(cmd, env=None):
    """(wall, cpu, peak RSS MB) of one child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise RuntimeError("{} failed: {}".format(cmd, done.stderr[-600:]))
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, after.ru_maxrss / 1024.0


def part_imports(repeat):
    print("## imports (fresh interpreter, min of {}; wall / CPU s)".format(repeat))
    base = min(child([sys.executable, "-c", "pass"]) for _ in range(repeat))
    print("{:55s} {:6.3f} {:6.3f}".format("bare interpreter", base[0], base[1]))
    for label, code in IMPORTS:
        best = min(child([sys.executable, "-c", code]) for _ in range(repeat))
        print("{:55s} {:6.3f} {:6.3f}   (minus bare: {:.3f} / {:.3f})".format(
            label, best[0], best[1], best[0] - base[0], best[1] - base[1]))


class Timers:
    def __init__(self):
        self.wall, self.cpu = {}, {}

    def add(self, key, wall, cpu):
        self.wall[key] = self.wall.get(key, 0.0) + wall
        self.cpu[key] = self.cpu.get(key, 0.0) + cpu

    def block(self, key):
        timers = self

        class Block:
            def __enter__(self):
                self.t, self.c = time.perf_counter(), time.process_time()

            def __exit__(self, *exc):
                timers.add(key, time.perf_counter() - self.t, time.process_time() - self.c)

        return Block()

    def wrap(self, owner, name, key):
        original = getattr(owner, name)

        @functools.wraps(original)
        def wrapper(*args, **kwargs):
            with self.block(key):
                return original(*args, **kwargs)

        setattr(owner, name, wrapper)
        return original


def one_run(input_path, outdir):
    """Stage timers of one in-process run (imports already done)."""
    import gmsh

    from freecad_shipmesh.app import pipeline
    from freecad_shipmesh.app import refine
    from freecad_shipmesh.core import exports
    from freecad_shipmesh.core import mesher
    from freecad_shipmesh.core import quality
    from freecad_shipmesh.core import report
    from freecad_shipmesh.core import validation
    from freecad_shipmesh.core.options import MeshOptions

    timers = Timers()
    originals = []
    for owner, name, key in [
            (refine.shapes, "plate_face", "refine: plate faces"),
            (refine, "WebSplit", "refine: web splits (strip lines, virtual stiffeners)"),
            (refine, "_compound_without", "refine: compound without openings"),
            (refine, "repairs", "refine: repairs (distToShape near rod ends)"),
            (refine, "fuse_inputs", "refine: fuse inputs (plate faces, web splits, holes)"),
            (mesher.Model, "__init__", "mesh: Model.__init__ (entity tables)"),
            (mesher, "embed_response_points", "mesh: embed response points"),
            (mesher, "solve_segments", "mesh: solve_segments"),
            (mesher, "fix_parity", "mesh: fix_parity"),
            (mesher, "align_nodes", "mesh: align_nodes (mapped faces past T-junctions)"),
            (gmsh.model.mesh, "generate", "mesh: gmsh generate(2)"),
            (mesher, "_extract", "mesh: extract arrays (_extract, incl. SICN)"),
            (mesher, "_sicn", "mesh: getElementQualities (SICN, in _extract)"),
            (mesher, "mesh_surfaces", "mesh: mesh_surfaces (1D, parts on 2 cores)"),
            (mesher, "mesh_parts", "mesh: mesh_parts (this process's parts)"),
            (mesher, "surface_score", "mesh: surface_score calls"),
            (getattr(refine, "fuse", None), "general_fuse", "refine: fuse.general_fuse"),
            (exports, "write_gmsh", "files: mesh.msh (exports.write_gmsh)"),
            (gmsh.model, "addPhysicalGroup", "files: mesh.msh: addPhysicalGroup calls"),
            (gmsh, "write", "files: mesh.msh: gmsh.write"),
            (gmsh, "initialize", "mesh: gmsh.initialize"),
            (gmsh, "clear", "mesh: gmsh.clear"),
            (gmsh.model.occ, "synchronize", "mesh: occ.synchronize"),
            (gmsh.model.mesh, "setTransfiniteCurve", "mesh: setTransfiniteCurve calls"),
            (gmsh.model.mesh, "setTransfiniteSurface", "mesh: setTransfiniteSurface calls"),
            (gmsh.model.mesh, "setRecombine", "mesh: setRecombine calls"),
            (gmsh.option, "setNumber", "mesh: option.setNumber calls"),
            (mesher.tempfile, "TemporaryDirectory", "mesh: TemporaryDirectory created"),
            (mesher.Model, "mapped_face", "mesh: Model.mapped_face (all faces)")]:
        if owner is None or not hasattr(owner, name):  # not in this version of the code
            continue
        originals.append((owner, name, timers.wrap(owner, name, key)))
    original_import = gmsh.model.occ.importShapes
    originals.append((gmsh.model.occ, "importShapes", original_import))

    def import_and_sync(*args, **kwargs):
        with timers.block("mesh: occ.importShapes"):
            out = original_import(*args, **kwargs)
        return out

    gmsh.model.occ.importShapes = import_and_sync
    try:
        options = MeshOptions()
        with timers.block("load: read"):
            d = pipeline.load_input(str(input_path), options, [])
        with timers.block("load: validation.check"):
            validation.check(d)
        with timers.block("refine (total)"):
            refined = refine.refine(d, options)
        timers.add("refine: generalFuse (report's time_fuse)", refined.report["time_fuse"], 0.0)
        inner = [k for k in timers.wall if k.startswith("refine: ") and not (
            "time_fuse" in k and "refine: fuse.general_fuse" in timers.wall)]
        timers.add("refine: rest (provenance tables, CenterOfMass, BREP string)",
                   timers.wall["refine (total)"] - sum(timers.wall[k] for k in inner),
                   timers.cpu["refine (total)"] - sum(timers.cpu[k] for k in inner))
        occ_calls = time_refine_calls(refined)
        with timers.block("mesh (total)"):
            mesh, info = mesher.mesh_structure(refined, options)
        nested = ("SICN", "generate", "surface_score", "mesh_parts")
        inner = [k for k in timers.wall if k.startswith("mesh: ")
                 and not any(n in k for n in nested)]
        timers.add("mesh: rest of mesh_structure (Python between the calls)",
                   timers.wall["mesh (total)"] - sum(timers.wall[k] for k in inner),
                   timers.cpu["mesh (total)"] - sum(timers.cpu[k] for k in inner))
        model = mesher._import(refined)  # the Gmsh model again, for the per-call timings
        gmsh_calls = time_model_calls(gmsh, model)
        exports.write_gmsh(mesh, os.path.join(outdir, "mesh.msh"))
        with timers.block("quality: element_quality"):
            elements = quality.element_quality(mesh, options)
        with timers.block("quality: summary (plates, defects)"):
            summary = quality.summary(mesh, elements, options)
        with timers.block("quality: check_conformity"):
            checks = quality.check_conformity(mesh, d.response_points, refined.tolerance,
                                              elements)
        with timers.block("files: mesh.npz (save_npz)"):
            mesh.save_npz(os.path.join(outdir, "mesh.npz"))
        with timers.block("files: report.json"):
            report.write_report_json(os.path.join(outdir, "report.json"), summary, checks,
                                     {"total": 1.0}, options, {"refinement": refined.report,
                                                               "mesher": info})
        with timers.block("report.html: mesh view (mesh_view_svg)"):
            report.mesh_view_svg(mesh, elements)
        with timers.block("report.html: histograms (histograms_svg)"):
            report.histograms_svg(elements, options)
        with timers.block("report.html: whole write_report_html"):
            report.write_report_html(os.path.join(outdir, "report.html"), mesh, elements,
                                     options=options, summary=summary, checks=checks,
                                     source=str(input_path))
        with timers.block("report.html: without render (render=False)"):
            report.write_report_html(os.path.join(outdir, "report_norender.html"), mesh,
                                     elements, options=options, summary=summary,
                                     checks=checks, source=str(input_path), render=False)
    finally:
        for owner, name, original in originals:
            setattr(owner, name, original)
    timers.info = info
    timers.gmsh_calls = gmsh_calls
    timers.occ_calls = occ_calls
    timers.elements = summary["elements"]
    return timers


def time_model_calls(gmsh, model):
    """Wall time of each kind of Gmsh API call that mesher.Model.__init__ makes, on the model
    just meshed (same entities, so the same counts)."""
    occ = gmsh.model.occ
    surfaces = [int(s) for s in model.surfaces]
    curves = [int(c) for c in model.curves]
    calls = [
        ("getEntities(0..2) + getValue of points",
         lambda: [gmsh.model.getValue(0, t, []) for _, t in gmsh.model.getEntities(0)]),
        ("occ.getCenterOfMass, {} surfaces".format(len(surfaces)),
         lambda: [occ.getCenterOfMass(2, s) for s in surfaces]),
        ("occ.getMass, surfaces", lambda: [occ.getMass(2, s) for s in surfaces]),
        ("occ.getCenterOfMass, {} curves".format(len(curves)),
         lambda: [occ.getCenterOfMass(1, c) for c in curves]),
        ("occ.getMass, curves", lambda: [occ.getMass(1, c) for c in curves]),
        ("getBoundary of each curve", lambda: [gmsh.model.getBoundary(
            [(1, c)], oriented=False, combined=False) for c in curves]),
        ("getType of each curve", lambda: [gmsh.model.getType(1, c) for c in curves]),
        ("getBoundary of each surface", lambda: [gmsh.model.getBoundary(
            [(2, s)], oriented=True, combined=False) for s in surfaces]),
        ("mesh.getEmbedded of each surface",
         lambda: [gmsh.model.mesh.getEmbedded(2, s) for s in surfaces]),
        ("occ.getCurveLoops of each surface (mapped_face)",
         lambda: [occ.getCurveLoops(s) for s in surfaces]),
        ("getBoundingBox of each surface (embed_response_points)",
         lambda: [gmsh.model.getBoundingBox(2, s) for s in surfaces]),
        ("getElements(2, s) of each surface (_extract)",
         lambda: [gmsh.model.mesh.getElements(2, s) for s in surfaces]),
        ("getElements(1, c) of each curve (_extract)",
         lambda: [gmsh.model.mesh.getElements(1, c) for c in curves]),
        ("getNodes() all (_extract)", lambda: gmsh.model.mesh.getNodes()),
        ("getElements(2) all at once (alternative)", lambda: gmsh.model.mesh.getElements(2)),
        ("getElements(1) all at once (alternative)", lambda: gmsh.model.mesh.getElements(1)),
    ]
    return min_of_3(calls)


def min_of_3(calls):
    """(label, least wall time of 3 calls) for each (label, call)."""
    out = []
    for label, call in calls:
        best = float("inf")
        for _ in range(3):
            t = time.perf_counter()
            call()
            best = min(best, time.perf_counter() - t)
        out.append((label, best))
    return out


def time_refine_calls(refined):
    """Wall time of the FreeCAD/OCC property reads refine() makes on the fused compound,
    repeated on the same compound read back from its BREP string."""
    import Part

    shape = Part.Shape()
    shape.importBrepFromString(refined.brep)
    faces, edges = shape.Faces, shape.Edges
    calls = [
        ("shape.Faces + shape.Edges + shape.Vertexes", lambda: (shape.Faces, shape.Edges,
                                                                 shape.Vertexes)),
        ("hashCode of every face, edge, vertex",
         lambda: [x.hashCode() for x in faces + edges + shape.Vertexes]),
        ("CenterOfMass of {} faces".format(len(faces)), lambda: [f.CenterOfMass for f in faces]),
        ("Area of faces", lambda: [f.Area for f in faces]),
        ("CenterOfMass of {} edges".format(len(edges)), lambda: [e.CenterOfMass for e in edges]),
        ("Length of edges", lambda: [e.Length for e in edges]),
        ("Vertexes of every face (shared_vertices)",
         lambda: [v.hashCode() for f in faces for v in f.Vertexes]),
        ("exportBrepToString", lambda: shape.exportBrepToString()),
    ]
    return min_of_3(calls)


def part_stages(input_path, repeat):
    from freecad_shipmesh.freecad_path import ensure_freecad

    ensure_freecad()
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeat):
            runs.append(one_run(input_path, tmp))
    keys = []
    for r in runs:
        keys += [k for k in r.wall if k not in keys]
    print("## stages in one process (min of {}; wall / CPU s), {} elements".format(
        repeat, runs[0].elements))
    for key in keys:
        having = [r for r in runs if key in r.wall]
        print("{:60s} {:6.3f} {:6.3f}{}".format(
            key, min(r.wall[key] for r in having), min(r.cpu[key] for r in having),
            "" if len(having) == len(runs) else "   ({} of {} runs)".format(len(having),
                                                                          len(runs))))
    info = min(runs, key=lambda r: r.wall["mesh (total)"]).info
    print("mesher info of the fastest: " + json.dumps(
        {k: (round(v, 3) if isinstance(v, float) else v) for k, v in info.items()}))
    print("## Gmsh API calls as mesher.Model.__init__ and _extract make them (min of 3, s)")
    for label, best in runs[-1].gmsh_calls:
        print("{:60s} {:6.3f}".format(label, best))
    print("## FreeCAD/OCC reads as refine() makes them, on the fused compound (min of 3, s)")
    for label, best in runs[-1].occ_calls:
        print("{:60s} {:6.3f}".format(label, best))


def part_e2e(input_path, repeat):
    print("## end to end: bin/shipmesh mesh (child process; min of {}; wall / CPU s, MB)".format(
        repeat))
    with tempfile.TemporaryDirectory() as tmp:
        for extra in ([], ["--no-render"]):
            results = []
            for _ in range(repeat):
                cmd = [sys.executable, str(ROOT / "bin" / "shipmesh"), "mesh", str(input_path),
                       "-o", os.path.join(tmp, "e2e")] + extra
                wall, cpu, rss = child(cmd)
                timings = json.loads(pathlib.Path(tmp, "e2e", "report.json").read_text())[
                    "timings"]
                results.append((wall, cpu, rss, timings))
            best = min(results, key=lambda r: r[0])
            print("{:20s} wall {:6.3f} (all: {})  CPU {:6.3f} (min {:6.3f})  peak {:5.0f} MB"
                  .format(" ".join(extra) or "with render", best[0],
                          " ".join("{:.2f}".format(r[0]) for r in results), best[1],
                          min(r[1] for r in results), best[2]))
            print("    report.json timings of that run: " + json.dumps(
                {k: round(v, 3) for k, v in best[3].items() if v is not None}))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("input", nargs="?", default=str(DEFAULT_INPUT))
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--skip-imports", action="store_true")
    parser.add_argument("--skip-stages", action="store_true")
    parser.add_argument("--skip-e2e", action="store_true")
    args = parser.parse_args()
    print("load average: {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))
    if not args.skip_imports:
        part_imports(args.repeat)
    if not args.skip_stages:
        part_stages(args.input, args.repeat)
    if not args.skip_e2e:
        part_e2e(args.input, args.repeat)
    print("load average: {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))


if __name__ == "__main__":
    main()
