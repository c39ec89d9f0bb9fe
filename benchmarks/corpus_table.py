"""Corpus models through the pipeline, one row per seed: what the model holds, the mesh's
figures (floor: the element density the class rules force, report.json density_floor) and which
corpus invariant it fails (core.corpus.failed_invariants: every check
passing, element_density <= 1.0, lambda >= 95). Asserts nothing; prints the table.

    /usr/bin/python3 benchmarks/corpus_table.py               # the CI seeds of
                                                              # tests/app/test_corpus_meshes.py
    /usr/bin/python3 benchmarks/corpus_table.py 3 7 --plates 200
    /usr/bin/python3 benchmarks/corpus_table.py 1001 --plates 2000 --strip-range 20 100 --details

In-process (FreeCAD loaded once); Gmsh runs in its own process per model as always."""

import argparse
import importlib.util
import pathlib
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
TEST = ROOT / "tests" / "app" / "test_corpus_meshes.py"


def ci_module():
    spec = importlib.util.spec_from_file_location("test_corpus_meshes", TEST)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


HEADER = ("{:>5} {:>6} {:>6} {:>11} {:>7} {:>6} {:>5} {:>5} {:>6} {:>6} {:>7} {:>6} {:>6} {:>6}  {}"
          .format("seed", "plates", "webs", "heights", "elems", "eta", "xi", "tau", "lambda",
                  "SICN", "density", "floor", "min", "wall s", "fails"))


def row(seed, d, report, density, wall, failed):
    info = _held(d)
    if report is None:
        return "{:>5} {:>6} {:>6} {:>11} {}".format(seed, len(d.plates), info[0], info[1],
                                                    "; ".join(failed))
    floor = report.get("density_floor")
    return ("{:>5} {:>6} {:>6} {:>11} {:>7} {:>6.3f} {:>5.1f} {:>5.1f} {:>6.1f} {:>6.3f} "
            "{:>7} {:>6} {:>6.1f} {:>6.1f}  {}".format(
                seed, len(d.plates), info[0], info[1], report["elements"],
                report["eta_bar"] or 0, report["xi"], report["tau"], report["lambda"],
                report["sicn"] or 0, "-" if density is None else "{:.2f}".format(density),
                "-" if floor is None else "{:.2f}".format(floor),
                report["refinement"]["min_size"], wall, "; ".join(failed) or "-"))


def _held(d):
    """How the webs are given and their height range (mm)."""
    strips = bool(d.hints.strip_widths)
    heights = ([4.0 * w for w in d.hints.strip_widths] if strips else d.hints.web_heights)
    return ("strips" if strips else "whole",
            "{:.0f}-{:.0f}".format(min(heights), max(heights)) if heights else "-")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("seeds", nargs="*", type=int, help="default: the CI seeds")
    parser.add_argument("--plates", type=int, help="default: the CI models' size")
    parser.add_argument("--strip-range", nargs=2, type=float, metavar=("LO", "HI"),
                        help="webs as strips of LO to HI mm (default: as the seed draws)")
    parser.add_argument("--details", action="store_true",
                        help="also the first examples of every failed check")
    args = parser.parse_args(argv)
    ci = ci_module()
    from freecad_shipmesh.core import corpus
    from freecad_shipmesh.core.dictionary import DictionaryError

    seeds = args.seeds or ci.SEEDS
    plates = args.plates or ci.PLATES
    model_args = ({"strips": True, "strip_range": tuple(args.strip_range)} if args.strip_range
                  else {})
    print(HEADER)
    failing = 0
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            d = corpus.model(seed, plates=plates, **model_args)
            start = time.perf_counter()
            try:
                report, mesh, error = ci.mesh_seed(seed, pathlib.Path(tmp) / str(seed), plates,
                                                   **model_args)
            except (DictionaryError, RuntimeError, OSError) as exc:
                failing += 1
                print(row(seed, d, None, None, 0.0, ["{}: {}".format(type(exc).__name__,
                                                                     str(exc)[:200])]))
                continue
            wall = time.perf_counter() - start
            failed = corpus.failed_invariants(report, mesh)
            failing += bool(failed)
            print(row(seed, d, report, corpus.element_density(report, mesh), wall, failed),
                  flush=True)
            if args.details:
                for name, entry in sorted(report["checks"].items()):
                    if not entry["passed"]:
                        print("      {}: {}".format(name, entry.get("examples", [])[:4]))
    print("{} of {} seeds fail an invariant".format(failing, len(seeds)))


if __name__ == "__main__":
    main()
