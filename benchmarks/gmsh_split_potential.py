"""What two Gmsh processes could save: time generate(2) on the whole model and on each half.

    /usr/bin/python3 benchmarks/gmsh_split_potential.py INPUT [--repeat N] [--option NAME=VALUE]

The pipeline runs as usual up to Gmsh's generate (refine.py and mesher.py unchanged); there,
instead of one generate(2), this times (min of N):
- generate(1): the 1D mesh alone (every curve's segment count is prescribed by mesher.py, so a
  curve shared by both halves gets the same nodes in either process);
- generate(2) of the whole model;
- generate(2) of each half with the other half hidden (Mesh.MeshOnlyVisible): the surfaces
  split at the median x of their centroids, weighted by the area of the unstructured ones
  (mapped faces cost almost nothing);
then runs the real generate(2) so the pipeline finishes. With --option, extra Gmsh options are
set before the timings (e.g. Mesh.RecombineOptimizeTopology=0) and the indicators of the mesh
made with them are printed, to weigh a speed-up against quality.

Two processes would take about max(half A, half B) + the start of a second process (interpreter,
gmsh import, BREP import, setup: see PROFILE.md) instead of the whole. Asserts nothing.
"""

import argparse
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("input")
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--option", action="append", default=[])
    args = parser.parse_args()

    from freecad_shipmesh.freecad_path import ensure_freecad

    ensure_freecad()
    import gmsh
    import numpy as np

    from freecad_shipmesh.app import pipeline
    from freecad_shipmesh.app import refine
    from freecad_shipmesh.core import mesher
    from freecad_shipmesh.core import quality
    from freecad_shipmesh.core.options import MeshOptions

    options = MeshOptions()
    d = pipeline.load_input(args.input, options, [])
    refined = refine.refine(d, options)
    real_generate = gmsh.model.mesh.generate
    out = {}

    def timed(call):
        best = float("inf")
        for _ in range(args.repeat):
            gmsh.model.mesh.clear()
            start = time.perf_counter()
            call()
            best = min(best, time.perf_counter() - start)
        return best

    def experiment(dim=2):
        for item in args.option:
            name, value = item.split("=", 1)
            gmsh.option.setNumber(name, float(value))
        model = mesher._LAST_MODEL["model"]
        surfaces = [int(s) for s in model.surfaces]
        occ = gmsh.model.occ
        x = np.array([occ.getCenterOfMass(2, s)[0] for s in surfaces])
        mapped = set(out.get("mapped", ()))
        weight = np.array([occ.getMass(2, s) * (0.05 if s in mapped else 1.0) for s in surfaces])
        order = np.argsort(x)
        cumulative = np.cumsum(weight[order])
        cut = int(np.searchsorted(cumulative, 0.5 * cumulative[-1]))
        halves = [sorted(np.array(surfaces)[order[:cut + 1]].tolist()),
                  sorted(np.array(surfaces)[order[cut + 1:]].tolist())]
        out["1d"] = timed(lambda: real_generate(1))
        out["whole"] = timed(lambda: real_generate(2))
        gmsh.option.setNumber("Mesh.MeshOnlyVisible", 1)
        for k, half in enumerate(halves):
            shown = set(half)
            gmsh.model.setVisibility([(2, s) for s in surfaces], 0, recursive=True)
            gmsh.model.setVisibility([(2, s) for s in surfaces if s in shown], 1,
                                     recursive=True)
            out["half {}".format("AB"[k])] = timed(lambda: real_generate(2))
            out["half {} surfaces".format("AB"[k])] = len(half)
        gmsh.model.setVisibility([(2, s) for s in surfaces], 1, recursive=True)
        gmsh.option.setNumber("Mesh.MeshOnlyVisible", 0)
        gmsh.model.mesh.clear()
        real_generate(dim)

    original_mapped = mesher.solve_segments

    def keep_mapped(model, mapped, target):
        seg, active = original_mapped(model, mapped, target)
        out["mapped"] = list(active)
        return seg, active

    mesher.solve_segments = keep_mapped
    gmsh.model.mesh.generate = experiment
    try:
        mesh, info = mesher.mesh_structure(refined, options)
    finally:
        gmsh.model.mesh.generate = real_generate
        mesher.solve_segments = original_mapped
    summary = quality.summary(mesh, quality.element_quality(mesh, options), options)
    print("input {}: {} surfaces ({} mapped), {} elements; options {}".format(
        args.input, info["surfaces"], info["mapped_faces"], summary["elements"],
        args.option or "as the pipeline sets them"))
    print("indicators: lambda {lambda:.1f} xi {xi:.1f} tau {tau:.1f} eta_bar {eta_bar:.3f} "
          "SICN {sicn:.3f}".format(**summary))
    for key in ("1d", "whole", "half A", "half B"):
        extra = (" ({} surfaces)".format(out[key + " surfaces"]) if key.startswith("half")
                 else "")
        print("generate {:8s} {:7.3f} s{}".format(key, out[key], extra))
    print("two processes: max(half A, half B) = {:.3f} s of {:.3f} s ({:.0f} %)".format(
        max(out["half A"], out["half B"]), out["whole"],
        100.0 * max(out["half A"], out["half B"]) / out["whole"]))


if __name__ == "__main__":
    main()
