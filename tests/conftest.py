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


@pytest.fixture
def gmsh_session():
    """Gmsh initialised without the user's configuration and quiet, finalised after: the
    module, for the tests that build and mesh their own small models."""
    gmsh = pytest.importorskip("gmsh")
    gmsh.initialize(["-noenv"])
    gmsh.option.setNumber("General.Terminal", 0)
    try:
        yield gmsh
    finally:
        gmsh.finalize()


@pytest.fixture(params=sorted(REFERENCE_FILES))
def reference(request):
    """Each reference dictionary in turn, loaded."""
    from freecad_shipmesh.core import formats

    return formats.load(reference_path(request.param))


def two_webs(rod_on=None):
    """Web A (x from 0 to 2000, y = 0) 450 mm high and web B (y from 0 to 2000, x = 0) 400 mm
    high, each given as 4 strips as the reference files do, meeting at the line x = y = 0."""
    import numpy as np

    from freecad_shipmesh.core import dictionary as dm

    d = dm.ElementDictionary(name="corner")
    a_levels = [0.0, -112.5, -225.0, -337.5, -450.0]
    b_levels = [0.0, -100.0, -200.0, -300.0, -400.0]
    for k, z in enumerate(a_levels):
        d.points["a0_%d" % k] = np.array([0.0, 0.0, z])
        d.points["a1_%d" % k] = np.array([2000.0, 0.0, z])
    for k, z in enumerate(b_levels):
        d.points["b0_%d" % k] = np.array([0.0, 0.0, z])
        d.points["b1_%d" % k] = np.array([0.0, 2000.0, z])
    for web in "ab":
        for k in range(4):
            sid = "%s%d" % (web.upper(), k)
            d.plates[sid] = dm.Plate(sid, ["%s0_%d" % (web, k), "%s1_%d" % (web, k),
                                           "%s1_%d" % (web, k + 1), "%s0_%d" % (web, k + 1)],
                                     kind="web", strip_of="")
    if rod_on:
        d.points["far"] = d.points[rod_on] + np.array([0.0, -500.0, 0.0])
        d.rods["R"] = dm.Rod("R", (rod_on, "far"))
    return d
