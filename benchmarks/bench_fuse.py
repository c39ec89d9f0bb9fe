"""Refinement-fuse times, global against grouped (app/fuse.py), on the reference files and on
the bundled sample at growing sizes, with seconds per plate. Not a test: it asserts nothing and
machines here are shared, so compare ratios within one run.

    /usr/bin/python3 benchmarks/bench_fuse.py [--sizes 3000,12000,48000] [--group-size N]
        [--no-global-above PLATES] [--refine]

The fuse inputs are refine.py's own (refine.fuse_inputs): plate faces, web strip lines and
virtual stiffeners, rods, response points and opening faces.
"""

import argparse
import os
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from freecad_shipmesh.freecad_path import ensure_freecad  # noqa: E402

ensure_freecad()

from freecad_shipmesh.app import fuse  # noqa: E402
from freecad_shipmesh.app import refine  # noqa: E402
from freecad_shipmesh.core import formats  # noqa: E402
from freecad_shipmesh.core.options import MeshOptions  # noqa: E402
from freecad_shipmesh.core.sample import sample_for_elements  # noqa: E402

REFERENCE = pathlib.Path(os.environ.get("SHIPMESH_REFERENCE", ROOT.parent / "shared" /
                                        "reference"))
FILES = {"G1": "GeometryData1.json", "G2": "GeometryData2.json", "W1": "WarpedGeometryData1.json"}


def fuse_inputs(dictionary, options=None):
    """(inputs, tolerance, number of plate faces): the shapes refine.py fuses, in its order."""
    inputs = refine.fuse_inputs(dictionary, options or MeshOptions())
    return inputs.shapes(), inputs.tolerance, len(inputs.faces)


def timed(function, *args, **kwargs):
    """(result, CPU seconds of this process, wall seconds): CPU time first, because the
    machines here are shared and wall time swings by half with the neighbours' load."""
    cpu, wall = time.process_time(), time.perf_counter()
    out = function(*args, **kwargs)
    return out, time.process_time() - cpu, time.perf_counter() - wall


def models(sizes):
    for key, name in FILES.items():
        path = REFERENCE / name
        if path.exists():
            yield key, formats.load(path)
    for size in sizes:
        yield "sample {}".format(size), sample_for_elements(size)


def _seconds(value):
    return "-" if value is None else "{:.2f}".format(value)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="3000,12000,48000",
                        help="sample sizes in estimated mesh elements, comma separated")
    parser.add_argument("--group-size", type=int, default=fuse.DEFAULT_GROUP_SIZE,
                        help="own inputs per group of the grouped fuse (at most a quarter of "
                        "the model's inputs)")
    parser.add_argument("--no-global-above", type=int, default=None, metavar="PLATES",
                        help="skip the global fuse above this many plates (it is the slow one)")
    parser.add_argument("--refine", action="store_true",
                        help="also time refine.refine (as refine.py stands) on each model")
    args = parser.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",") if s.strip()]
    print("CPU seconds of the fuse (wall seconds in brackets); ms/pl: CPU ms per plate")
    print("{:14s} {:>6} {:>7} {:>17} {:>17} {:>6} {:>8} {:>8} {:>8}".format(
        "model", "plates", "inputs", "global", "grouped", "groups", "g ms/pl", "gr ms/pl",
        "refine"), flush=True)
    for name, dictionary in models(sizes):
        inputs, tol, plates = fuse_inputs(dictionary)
        cpu_global = wall_global = None
        if args.no_global_above is None or plates <= args.no_global_above:
            _, cpu_global, wall_global = timed(fuse.global_fuse, inputs, tol)
        told = []
        # Small models are grouped too (in 4 or more groups), to show what grouping costs.
        size = min(args.group_size, max(20, len(inputs) // 4))
        _, cpu_group, wall_group = timed(fuse.general_fuse, inputs, tol, group_size=size,
                                         progress=lambda f, m, told=told: told.append(m))
        groups = sum(1 for m in told if m.startswith("fused group"))
        if any("fusing globally" in m for m in told):
            groups = "fell back"
        cpu_refine = None
        if args.refine:
            _, cpu_refine, _ = timed(refine.refine, dictionary)
        print("{:14s} {:>6} {:>7} {:>17} {:>17} {:>6} {:>8} {:>8.1f} {:>8}".format(
            name, plates, len(inputs),
            "-" if cpu_global is None else "{:.2f} ({:.2f})".format(cpu_global, wall_global),
            "{:.2f} ({:.2f})".format(cpu_group, wall_group), groups or 1,
            "-" if cpu_global is None else "{:.1f}".format(1000 * cpu_global / plates),
            1000 * cpu_group / plates, _seconds(cpu_refine)), flush=True)


if __name__ == "__main__":
    main()
