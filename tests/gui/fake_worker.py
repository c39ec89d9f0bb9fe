#!/usr/bin/python3
"""A misbehaving mesher for the GUI tests, run through task_mesh's SHIPMESH_WORKER_COMMAND hook.

Usage: fake_worker.py MODE mesh INPUT -o OUTDIR --progress-format json [...]
MODE: crash (segfaults after a progress line), hang (never ends; starts a helper process too,
whose pid goes to $SHIPMESH_FAKE_PIDFILE), slow (progress every 0.1 s for a minute), badinput
(exit 2 with a message naming a plate), ok (copies the run folder $SHIPMESH_FAKE_RUN to OUTDIR:
a success in no time).
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time


def progress(stage, fraction, message):
    sys.stderr.write(json.dumps({"stage": stage, "fraction": fraction, "message": message}) + "\n")
    sys.stderr.flush()


def main():
    mode = sys.argv[1]
    progress("load", 0.05, "fake worker ({}) read {}".format(mode, sys.argv[3]))
    if mode == "crash":
        progress("mesh", 0.4, "about to crash")
        os.kill(os.getpid(), signal.SIGSEGV)
    elif mode == "hang":
        helper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
        pidfile = os.environ.get("SHIPMESH_FAKE_PIDFILE")
        if pidfile:
            with open(pidfile, "w") as handle:
                handle.write("{} {}".format(os.getpid(), helper.pid))
        progress("refine", 0.2, "hanging")
        while True:
            time.sleep(1)
    elif mode == "slow":
        for i in range(600):
            progress("mesh", 0.3 + 0.001 * i, "step {}".format(i))
            print("gmsh-like output line {}".format(i), flush=True)
            time.sleep(0.1)
    elif mode == "ok":
        outdir = sys.argv[sys.argv.index("-o") + 1]
        shutil.copytree(os.environ["SHIPMESH_FAKE_RUN"], outdir)
        progress("done", 1.0, "copied " + os.environ["SHIPMESH_FAKE_RUN"])
    elif mode == "badinput":
        sys.stderr.write("shipmesh: bad input: plate 'P7': corner 12 does not exist\n")
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
