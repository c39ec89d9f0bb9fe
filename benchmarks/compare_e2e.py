"""End-to-end wall and CPU time of `bin/shipmesh mesh INPUT` from several checkouts, run in turn
(A B A B ...) so that the load of a shared machine falls on all of them alike.

    /usr/bin/python3 benchmarks/compare_e2e.py INPUT CHECKOUT [CHECKOUT ...] [--repeat N]
        [-- extra shipmesh arguments]

A CHECKOUT may carry environment settings for its runs: /path/to/checkout@NAME=VALUE[@...]
(e.g. .@SHIPMESH_GMSH_PROCESS=0 to mesh in the main process). --quiet-wait S waits for
an idle machine before each run (a shared machine's other jobs otherwise dominate the spread).

CPU is user + sys of the run and of every process it waited for (the Gmsh processes too).
Prints min and median per checkout; asserts nothing.
"""

import argparse
import collections
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time


def running_threads():
    try:
        with open("/proc/loadavg", encoding="ascii") as handle:
            return int(handle.read().split()[3].split("/")[0])
    except (OSError, ValueError, IndexError):
        return 1


def wait_for_quiet(limit):
    """Wait (at most ``limit`` s) until nothing but this process has run for 1 s; True if so."""
    deadline = time.monotonic() + limit
    quiet_since = None
    while time.monotonic() < deadline:
        if running_threads() <= 1:
            quiet_since = quiet_since or time.monotonic()
            if time.monotonic() - quiet_since >= 1.0:
                return True
        else:
            quiet_since = None
        time.sleep(0.1)
    return False


def one(spec, input_path, outdir, extra):
    checkout, *settings = spec.split("@")
    env = dict(os.environ, **dict(item.split("=", 1) for item in settings))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run([sys.executable, os.path.join(checkout, "bin", "shipmesh"), "mesh",
                           input_path, "-o", outdir] + extra, capture_output=True, text=True,
                          env=env)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in (0, 3):
        raise RuntimeError("{} failed: {}".format(checkout, done.stderr[-600:]))
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    try:
        with open(os.path.join(outdir, "report.json"), encoding="utf-8") as handle:
            mode = json.load(handle).get("mesher", {}).get("process", "-")
    except (OSError, ValueError):
        mode = "-"
    return wall, cpu, mode


def main():
    argv = sys.argv[1:]
    extra = []
    if "--" in argv:
        extra = argv[argv.index("--") + 1:]
        argv = argv[:argv.index("--")]
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("input")
    parser.add_argument("checkouts", nargs="+")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--quiet-wait", type=float, default=0.0,
                        help="before each run wait up to this many seconds for an idle machine "
                        "(no other runnable thread for 1 s); runs that found none are marked")
    args = parser.parse_args(argv)
    results = {c: [] for c in args.checkouts}
    print("load average before: {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            for n, checkout in enumerate(args.checkouts):
                quiet = wait_for_quiet(args.quiet_wait) if args.quiet_wait else None
                wall, cpu, mode = one(checkout, args.input,
                                      os.path.join(tmp, "{}-{}".format(n, k)), extra)
                if quiet is False:
                    mode += " [machine busy]"
                results[checkout].append((wall, cpu, mode))
    print("load average after: {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))
    for checkout, runs in results.items():
        walls, cpus = [r[0] for r in runs], [r[1] for r in runs]
        print("{:40s} wall min {:6.3f} median {:6.3f}   CPU min {:6.3f} median {:6.3f}   "
              "walls {}".format(checkout, min(walls), statistics.median(walls), min(cpus),
                                statistics.median(cpus), " ".join("{:.2f}".format(w)
                                                                  for w in walls)))
        modes = collections.defaultdict(list)
        for wall, _, mode in runs:
            modes[mode].append(wall)
        if len(modes) > 1 or "-" not in modes:
            for mode, values in modes.items():
                print("{:40s}   Gmsh {}: {} runs, wall min {:.3f} median {:.3f}".format(
                    "", mode, len(values), min(values), statistics.median(values)))


if __name__ == "__main__":
    main()
