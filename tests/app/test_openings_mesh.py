"""The openings test of issue 15 through the real pipeline: every opening of every kind and
rotation is cut (one boundary loop each), the meshed area is the plates' exact area less the
openings' within the polygon error of their outlines, every conformity check passes, and the
mesh holds the figures it reaches today (issue 15's targets, lambda >= 96 and xi >= 50, are not
met: docs/SIZING.md section 7 and the README say where it stands)."""

import io

import numpy as np
import pytest

from freecad_shipmesh.freecad_path import ensure_freecad

ensure_freecad()

from freecad_shipmesh.app import pipeline  # noqa: E402
from freecad_shipmesh.core import openings_sample  # noqa: E402
from freecad_shipmesh.core import quality  # noqa: E402
from freecad_shipmesh.core.mesh import ShellMesh  # noqa: E402
from freecad_shipmesh.core.options import MeshOptions  # noqa: E402

# (lambda floor, element_density ceiling) of the whole model and lambda floors per plate:
# measured (91.7, 1.94; deck 94.4, web 73.2) less one point. At 8 segments a circle (before
# session 10) 80.0, 2.19, deck 82.6, web 66.7: 6 took the web's non-conforming elements from
# 32 to 28 but its elements from 96 to 77, so its share fell; the poor faces' pass (session
# 11) kept its 28 with 71 elements and 18 triangles instead of 77 and 26 (63.6 before); node
# relocation (session 12) took the model from 83.3 to 91.7, the deck from 86.8 to 94.4 and
# the web from 28 non-conforming elements to 19 (60.6 -> 73.2)
MEASURED = {"lambda": 91.0, "density": 2.04, "deck": 93.6, "web": 73.6}


@pytest.fixture(scope="module")
def meshed(tmp_path_factory):
    d = openings_sample.model()
    out = tmp_path_factory.mktemp("openings")
    report = pipeline.run(None, str(out), MeshOptions(render=False),
                          progress=pipeline.Progress(stream=io.StringIO()), dictionary=d)
    mesh = ShellMesh.load_npz(str(out / "mesh.npz"))
    return d, report, mesh, quality.element_quality(mesh)


def _boundary_loops(mesh, plate_index):
    """Connected loops of the edges used by one element of the plate only."""
    quads = mesh.quads[mesh.quad_plate == plate_index]
    tris = mesh.triangles[mesh.triangle_plate == plate_index]
    edges = [np.column_stack((q, np.roll(q, -1, axis=1))).reshape(-1, 2)
             for q in (quads, tris) if len(q)]
    edges = np.sort(np.vstack(edges), axis=1)
    unique, count = np.unique(edges, axis=0, return_counts=True)
    free = unique[count == 1]
    labels = quality._labels(len(mesh.nodes), free[:, 0], free[:, 1])
    return len(np.unique(labels[np.unique(free)]))


def test_every_opening_is_cut_and_the_area_is_exact(meshed):
    d, report, mesh, q = meshed
    for pid, plate in d.plates.items():
        k = mesh.plate_ids.index(pid)
        assert _boundary_loops(mesh, k) == 1 + len(plate.openings), pid
        area = q.area[q.plate == k].sum()
        exact = d.plate_area(plate)
        # the openings' outlines are polygons inside the true curves: a little more area
        assert exact <= area <= 1.03 * exact, (pid, area, exact)


def test_every_check_passes_and_no_figure_falls(meshed):
    d, report, mesh, q = meshed
    failed = [name for name, entry in report["checks"].items() if not entry["passed"]]
    assert not failed
    assert report["lambda"] >= MEASURED["lambda"]
    assert report["element_density"] <= MEASURED["density"]
    for pid, key in (("1", "deck"), ("2", "web")):
        share = 100.0 * q.conforming[q.plate == mesh.plate_ids.index(pid)].mean()
        assert share >= MEASURED[key], (key, share)
