"""Time the quality stage (element measures, summary, defects, conformity) on a synthetic mesh of
about 200,000 shell elements: a jittered, stiffened plate field of quads with triangle patches.

Not a test: run ``/usr/bin/python3 benchmarks/bench_quality.py [elements]`` and read the times.
"""

import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from freecad_shipmesh.core import quality  # noqa: E402
from freecad_shipmesh.core.mesh import ShellMesh  # noqa: E402


def synthetic_mesh(target=200_000, plates_per_side=10, seed=0):
    """A square grid of about ``target`` shells (mm), split into plates_per_side^2 plates; every
    7th cell of every 5th cell row is two triangles; beams along every 25th node row."""
    rng = np.random.default_rng(seed)
    side = int(np.sqrt(target))
    nx = ny = side + 1
    x, y = np.meshgrid(np.arange(nx) * 100.0, np.arange(ny) * 100.0, indexing="ij")
    nodes = np.stack([x.ravel(), y.ravel(), np.zeros(nx * ny)], axis=1)
    nodes[:, :2] += rng.normal(0.0, 6.0, (len(nodes), 2))
    i, j = np.meshgrid(np.arange(side), np.arange(side), indexing="ij")
    i, j = i.ravel(), j.ravel()
    n00 = i * ny + j
    cells = np.stack([n00, n00 + ny, n00 + ny + 1, n00 + 1], axis=1)
    plate = (i * plates_per_side // side) * plates_per_side + (j * plates_per_side // side)
    split = (i % 5 == 0) & (j % 7 == 0)
    quads, quad_plate = cells[~split], plate[~split]
    tri_cells = cells[split]
    triangles = np.concatenate([tri_cells[:, [0, 1, 2]], tri_cells[:, [0, 2, 3]]])
    triangle_plate = np.concatenate([plate[split], plate[split]])
    # curve edges: the plate boundaries (edges used once or by two plates)
    edges = np.concatenate([np.stack([quads, np.roll(quads, -1, 1)], 2).reshape(-1, 2),
                            np.stack([triangles, np.roll(triangles, -1, 1)], 2).reshape(-1, 2)])
    owner = np.concatenate([np.repeat(quad_plate, 4), np.repeat(triangle_plate, 3)])
    edges = np.sort(edges, axis=1)
    keys = edges[:, 0] * len(nodes) + edges[:, 1]
    _, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    low = np.full(len(counts), 1 << 40)
    high = np.full(len(counts), -1)
    np.minimum.at(low, inverse, owner)
    np.maximum.at(high, inverse, owner)
    boundary = (counts[inverse] == 1) | (low[inverse] != high[inverse])
    curve_edges = np.unique(edges[boundary], axis=0)
    rows = np.arange(0, nx, 25)
    beam_start = (rows[:, None] * ny + np.arange(ny - 1)[None, :]).ravel()
    beams = np.stack([beam_start, beam_start + 1], axis=1)
    beam_rod = np.repeat(np.arange(len(rows)), ny - 1)
    n_plates = plates_per_side**2
    return ShellMesh(
        nodes=nodes, quads=quads, triangles=triangles, beams=beams,
        quad_plate=quad_plate, triangle_plate=triangle_plate, beam_rod=beam_rod,
        plate_ids=[str(p) for p in range(n_plates)], plate_kind=["plate"] * n_plates,
        plate_thickness=np.full(n_plates, 10.0),
        rod_ids=[str(r) for r in range(len(rows))], rod_kind=["stiffener"] * len(rows),
        curve_edges=np.concatenate([curve_edges, beams]),
        response_nodes={"R1": 0, "R2": int(len(nodes) // 2)},
    )


def main():
    target = int(sys.argv[1]) if len(sys.argv) > 1 else 200_000
    mesh = synthetic_mesh(target)
    print("synthetic mesh: {} quads, {} triangles, {} nodes, {} beams".format(
        len(mesh.quads), len(mesh.triangles), len(mesh.nodes), len(mesh.beams)))
    times = {}
    cpu = time.process_time()
    start = time.perf_counter()
    q = quality.element_quality(mesh)
    times["element_quality"] = time.perf_counter() - start
    t0 = time.perf_counter()
    s = quality.summary(mesh, q)
    times["summary (plates, defects)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    checks = quality.check_conformity(mesh, quality=q)
    times["check_conformity"] = time.perf_counter() - t0
    times["total"] = time.perf_counter() - start
    cpu = time.process_time() - cpu
    for name, value in times.items():
        print("{:28s} {:7.3f} s".format(name, value))
    print("{:28s} {:7.3f} s (wall time above; load from other jobs stretches it)".format(
        "total CPU", cpu))
    print("eta_bar {:.3f}  xi {:.1f}  tau {:.1f}  lambda {:.1f}  sicn {:.3f}  defects {}".format(
        s["eta_bar"], s["xi"], s["tau"], s["lambda"], s["sicn"], len(s["defects"])))
    print("checks: " + ", ".join("{} {}".format(k, "ok" if v["passed"] else v["count"])
                                 for k, v in checks.items()))


if __name__ == "__main__":
    main()
