"""`make demo`: build the bundled sample, take it through FreeCAD and back, mesh it headless."""

import os

from ..freecad_path import ensure_freecad

ensure_freecad()

import FreeCAD  # noqa: E402

from ..core import formats  # noqa: E402
from ..core import sample  # noqa: E402
from . import pipeline  # noqa: E402
from . import shapes  # noqa: E402


def run_demo(outdir, options, elements=12000, progress=None, gmsh=None, fine_zones=()):
    """Write sample.json, sample.FCStd, the round-tripped dictionary and the mesh with its
    report into outdir; return the report dict. ``gmsh`` and ``fine_zones``: as for
    ``pipeline.run``."""
    progress = progress or pipeline.Progress()
    say = progress.stage("load")
    os.makedirs(outdir, exist_ok=True)
    d = sample.sample_for_elements(elements)
    formats.dump(d, os.path.join(outdir, "sample.json"))
    doc = FreeCAD.newDocument("ShipMeshSample")
    try:
        shapes.build_document(d, doc)
        fcstd = os.path.abspath(os.path.join(outdir, "sample.FCStd"))
        doc.saveAs(fcstd)
        back = shapes.dictionary_from_document(doc)
    finally:
        FreeCAD.closeDocument(doc.Name)
    back.hints = d.hints
    back.name = d.name
    counts, counts_back = d.counts(), back.counts()
    say(1.0, "sample {}: {} -> FreeCAD ({}) -> dictionary {}".format(
        d.name, counts, fcstd, "identical counts" if counts == counts_back else counts_back))
    formats.dump(back, os.path.join(outdir, "sample_from_freecad.json"))
    return pipeline.run(fcstd, outdir, options, progress, dictionary=back, gmsh=gmsh,
                        fine_zones=fine_zones)
