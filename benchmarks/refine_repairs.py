"""Time refine.repairs (rod ends and plate corners the fuzzy fuse moved or left short) within a
refinement, as refine.py stands.

    /usr/bin/python3 benchmarks/refine_repairs.py INPUT [--repeat N]

Runs refine.refine on INPUT (.json) and prints the time spent in refine.repairs (the
refinement's own function, wrapped from outside), the whole refinement's time, this process's
peak RSS and a digest of the repairs found (equal digests: equal results).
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


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("input")
    parser.add_argument("--repeat", type=int, default=1, help="refinements (each is printed)")
    args = parser.parse_args()

    from freecad_shipmesh.freecad_path import ensure_freecad

    ensure_freecad()
    from freecad_shipmesh.app import pipeline
    from freecad_shipmesh.app import refine
    from freecad_shipmesh.core.options import MeshOptions

    options = MeshOptions()
    d = pipeline.load_input(args.input, options, [])
    implementation = refine.repairs
    spent = {}

    def timed(*a, **k):
        start = time.perf_counter()
        out = implementation(*a, **k)
        spent["repairs"] = time.perf_counter() - start
        return out

    refine.repairs = timed
    for _ in range(max(1, args.repeat)):
        start = time.perf_counter()
        refined = refine.refine(d, options)
        total = time.perf_counter() - start
        found = refined.report["repairs"]
        digest = hashlib.md5(json.dumps(found, sort_keys=True).encode())
        print("{}: repairs {:.3f} s, refine {:.3f} s, {} repairs (digest {}), peak RSS {:.0f} MB"
              .format(pathlib.Path(args.input).name, spent["repairs"], total, len(found),
                      digest.hexdigest()[:12],
                      resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0))


if __name__ == "__main__":
    main()
