"""Time the mesh.msh writer: Gmsh's writer on a discrete model built from the arrays (the old
path, kept for .unv) against the direct MSH 4.1 writer, at growing sizes.

    /usr/bin/python3 benchmarks/bench_msh.py [ELEMENTS ...] [--sample N] [--repeat K]

Without --sample the meshes are synthetic grids with the bundled sample's numbers of plates and
rods at each size (sample.sample_for_elements: 875 plates and 900 rods at 130,000 elements, so
1,775 physical groups as in PROFILE.md R4): meshing the sample itself at 130k takes minutes.
``--sample N`` also meshes the real sample at about N elements and times both writers on it.
Prints the times, the file sizes and whether the two files are byte for byte equal. Asserts
nothing.
"""

import argparse
import filecmp
import os
import pathlib
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from freecad_shipmesh.core import exports  # noqa: E402
from freecad_shipmesh.core import sample  # noqa: E402
from freecad_shipmesh.core.mesh import ShellMesh  # noqa: E402

BEAMS_PER_ROD = 16  # the sample meshed at 13,000 elements: 1,476 beams on 90 rods


def synthetic_mesh(target, n_plates, n_rods, seed=0):
    """About ``target`` shells on a jittered square grid (mm) in ``n_plates`` bands of cells,
    every 7th cell of every 5th row cut into two triangles, and ``n_rods`` rods of about
    BEAMS_PER_ROD beams along evenly spaced node rows."""
    rng = np.random.default_rng(seed)
    side = int(np.sqrt(target))
    n = side + 1
    x, y = np.meshgrid(np.arange(n) * 150.0, np.arange(n) * 150.0, indexing="ij")
    nodes = np.stack([x.ravel(), y.ravel(), rng.normal(0.0, 2.0, n * n)], axis=1)
    nodes[:, :2] += rng.normal(0.0, 7.0, (n * n, 2))
    i, j = np.meshgrid(np.arange(side), np.arange(side), indexing="ij")
    i, j = i.ravel(), j.ravel()
    n00 = i * n + j
    cells = np.stack([n00, n00 + n, n00 + n + 1, n00 + 1], axis=1)
    plate = np.arange(len(cells)) * n_plates // len(cells)
    split = (i % 5 == 0) & (j % 7 == 0)
    tri = cells[split]
    pieces = max(1, side // BEAMS_PER_ROD)  # rods per row
    rows = min(side - 1, -(-n_rods // pieces))
    beams, beam_rod = [], []
    for k, r in enumerate(np.linspace(1, side - 1, rows).astype(int)):
        line = r * n + np.arange(n)
        segments = np.stack([line[:-1], line[1:]], axis=1)
        rod = k * pieces + np.arange(len(segments)) * pieces // len(segments)
        keep = rod < n_rods
        beams.append(segments[keep])
        beam_rod.append(rod[keep])
    return ShellMesh(
        nodes=nodes, quads=cells[~split], quad_plate=plate[~split],
        triangles=np.concatenate([tri[:, [0, 1, 2]], tri[:, [0, 2, 3]]]),
        triangle_plate=np.concatenate([plate[split], plate[split]]),
        beams=np.concatenate(beams), beam_rod=np.concatenate(beam_rod),
        plate_ids=["P{}".format(k) for k in range(n_plates)], plate_kind=["plate"] * n_plates,
        plate_thickness=np.full(n_plates, 10.0),
        rod_ids=["L{}".format(k) for k in range(n_rods)], rod_kind=["stiffener"] * n_rods)


def sample_mesh(target):
    """The bundled sample meshed by the pipeline at about ``target`` elements (slow)."""
    from freecad_shipmesh.freecad_path import ensure_freecad

    ensure_freecad()
    from freecad_shipmesh.app import pipeline
    from freecad_shipmesh.core.options import MeshOptions

    mesh, _, _ = pipeline.mesh_dictionary(sample.sample_for_elements(target), MeshOptions())
    return mesh


def best_of(call, repeat):
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        call()
        best = min(best, time.perf_counter() - start)
    return best


def measure(label, mesh, folder, repeat):
    old_path = os.path.join(folder, "old.msh")
    new_path = os.path.join(folder, "new.msh")
    old = best_of(lambda: exports._write_through_gmsh(mesh, old_path), 1)
    new = best_of(lambda: exports.write_gmsh(mesh, new_path), repeat)
    print("{:>16s} {:>8d} {:>8d} {:>6d} {:>5d} {:>9.2f} {:>8.3f} {:>7.0f}x {:>10d} {:>10d} {}"
          .format(label, mesh.n_shells + len(mesh.beams), len(mesh.nodes), len(mesh.plate_ids),
                  len(mesh.rod_ids), old, new, old / new, os.path.getsize(old_path),
                  os.path.getsize(new_path), filecmp.cmp(old_path, new_path, shallow=False)))
    sys.stdout.flush()


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("elements", nargs="*", type=int, default=[13000, 50000, 130000])
    parser.add_argument("--sample", type=int, action="append", default=[],
                        help="also mesh the real sample at about this many elements")
    parser.add_argument("--repeat", type=int, default=3, help="runs of the new writer (best)")
    args = parser.parse_args()
    print("{:>16s} {:>8s} {:>8s} {:>6s} {:>5s} {:>9s} {:>8s} {:>8s} {:>10s} {:>10s} {}".format(
        "mesh", "elements", "nodes", "plates", "rods", "Gmsh s", "direct s", "speedup",
        "Gmsh bytes", "bytes", "identical"))
    with tempfile.TemporaryDirectory(prefix="bench-msh-") as folder:
        for target in args.elements:
            counts = sample.sample_for_elements(target).counts()
            mesh = synthetic_mesh(target, counts["plates"], counts["rods"])
            measure("synthetic {}".format(target), mesh, folder, args.repeat)
        for target in args.sample:
            measure("sample {}".format(target), sample_mesh(target), folder, args.repeat)


if __name__ == "__main__":
    main()
