"""Graded sizes (MeshOptions.graded_sizes, docs/SIZING.md section 11) on issue 15's openings
test: the curves of the free faces round its openings that bound no mapped face grade from the
openings' arcs, and the model holds more conforming elements than without the option, every
check passing."""

import io

import pytest

from freecad_shipmesh.freecad_path import ensure_freecad

ensure_freecad()

from freecad_shipmesh.app import pipeline  # noqa: E402
from freecad_shipmesh.core import openings_sample  # noqa: E402
from freecad_shipmesh.core.options import MeshOptions  # noqa: E402

# measured with the option (session 17: 606 elements, lambda 96.70, 20 non-conforming; without
# it 563 elements, 93.61, 36) less one point
GRADED_LAMBDA = 95.7


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    out = {}
    for graded in (False, True):
        folder = tmp_path_factory.mktemp("graded" if graded else "uniform")
        out[graded] = pipeline.run(None, str(folder),
                                   MeshOptions(render=False, graded_sizes=graded),
                                   progress=pipeline.Progress(stream=io.StringIO()),
                                   dictionary=openings_sample.model())
    return out


def test_graded_curves_are_counted_only_with_the_option(reports):
    assert reports[False]["mesher"]["graded_curves"] == 0
    assert reports[True]["mesher"]["graded_curves"] > 0


def test_graded_sizes_leave_fewer_non_conforming_elements_and_every_check_passing(reports):
    uniform, graded = reports[False], reports[True]
    assert all(check["passed"] for check in graded["checks"].values()), graded["checks"]
    assert graded["non_conforming"] < uniform["non_conforming"]
    assert graded["lambda"] > uniform["lambda"]
    assert graded["lambda"] >= GRADED_LAMBDA
