"""Measure refine._repairs as it is against the same search with the face bounding boxes read once
(a recommendation for refine.py, whose code is not changed here: the variant is patched in).

    /usr/bin/python3 benchmarks/refine_repairs.py INPUT [--variant original|cached]

Runs refine.refine once on INPUT (.json) and prints the time spent in _repairs, the whole
refinement's time, this process's peak RSS and a digest of the repairs found (equal digests:
equal results). Run each variant in its own process, so the peak RSS is the variant's.
"""

import argparse
import hashlib
import json
import pathlib
import resource
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def cached_repairs(refine, np, Part):
    """refine._repairs with each face's BoundBox read once into an array (the original reads
    every face's BoundBox again for every rod end: rods x faces OCC bounding boxes)."""

    def _repairs(dictionary, rod_ids, result, result_faces, tol):
        repairs = []
        vertices = result.Vertexes
        coords = np.array([tuple(v.Point) for v in vertices]) if vertices else None
        if coords is None:
            return repairs
        reach = 10.0 * max(tol, 1e-3)
        ids = list(dictionary.points)
        xyz_all = np.array([dictionary.points[p] for p in ids]).reshape(-1, 3)
        for vertex, xyz in zip(vertices, coords):
            if vertex.Tolerance <= refine.JOIN_TOLERANCE_FLOOR:
                continue
            near = np.flatnonzero(np.linalg.norm(xyz_all - xyz, axis=1)
                                  <= vertex.Tolerance * 1.01)
            repairs.append({"kind": "joined", "points": [ids[k] for k in near],
                            "gap": round(float(vertex.Tolerance), 6),
                            "at": [round(float(c), 3) for c in xyz]})
        boxes = np.array([(b.XMin, b.YMin, b.ZMin, b.XMax, b.YMax, b.ZMax)
                          for b in (f.BoundBox for f in result_faces)]).reshape(-1, 6)
        for rid in rod_ids:
            for end in dictionary.rods[rid].ends:
                xyz = np.asarray(dictionary.points[end], dtype=float)
                near = np.flatnonzero(np.all(boxes[:, :3] - reach <= xyz, axis=1)
                                      & np.all(xyz <= boxes[:, 3:] + reach, axis=1))
                probe = Part.Vertex(refine._vec(xyz))
                gaps = [result_faces[k].distToShape(probe)[0] for k in near]
                gaps = [g for g in gaps if tol < g <= reach]
                if gaps:
                    repairs.append({"kind": "not joined", "rod": rid, "point": end,
                                    "gap": round(min(gaps), 6), "tolerance": tol,
                                    "at": [round(float(c), 3) for c in xyz]})
        return repairs

    return _repairs


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("input")
    parser.add_argument("--variant", choices=["original", "cached"], default="original")
    args = parser.parse_args()

    from freecad_shipmesh.freecad_path import ensure_freecad

    ensure_freecad()
    import numpy as np
    import Part

    from freecad_shipmesh.app import pipeline
    from freecad_shipmesh.app import refine
    from freecad_shipmesh.core.options import MeshOptions

    options = MeshOptions()
    d = pipeline.load_input(args.input, options, [])
    implementation = refine._repairs if args.variant == "original" else cached_repairs(
        refine, np, Part)
    spent = {}

    def timed(*a, **k):
        start = time.perf_counter()
        out = implementation(*a, **k)
        spent["repairs"] = time.perf_counter() - start
        return out

    refine._repairs = timed
    start = time.perf_counter()
    refined = refine.refine(d, options)
    total = time.perf_counter() - start
    digest = hashlib.md5(json.dumps(refined.report["repairs"], sort_keys=True).encode())
    print("{} {}: _repairs {:.3f} s, refine {:.3f} s, {} repairs (digest {}), peak RSS {:.0f} MB"
          .format(pathlib.Path(args.input).name, args.variant, spent["repairs"], total,
                  len(refined.report["repairs"]), digest.hexdigest()[:12],
                  resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0))


if __name__ == "__main__":
    main()
