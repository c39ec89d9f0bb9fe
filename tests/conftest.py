"""Shared fixtures: FreeCAD on sys.path for the app layer, the reference dictionaries."""

import os
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
REFERENCE = pathlib.Path(os.environ.get("SHIPMESH_REFERENCE", ROOT.parent / "shared" / "reference"))
REFERENCE_FILES = {
    "G1": "GeometryData1.json",
    "G2": "GeometryData2.json",
    "W1": "WarpedGeometryData1.json",
}


def reference_path(key):
    """Path of a reference dictionary, or skip the test saying why."""
    path = REFERENCE / REFERENCE_FILES[key]
    if not path.exists():
        pytest.skip("reference dictionaries not found at {} (../shared/ is absent in a fresh "
                    "clone)".format(REFERENCE))
    return path


@pytest.fixture(params=sorted(REFERENCE_FILES))
def reference(request):
    """Each reference dictionary in turn, loaded."""
    from freecad_shipmesh.core import formats

    return formats.load(reference_path(request.param))
