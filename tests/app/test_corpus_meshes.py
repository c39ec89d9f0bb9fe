"""Corpus models (core/corpus.py) through the real pipeline: every seed meshes, every
conformity check passes, and no seed falls below the figures it reaches today (the targets,
element_density <= 1.0 and lambda >= 95, are corpus.failed_invariants: not met yet).

benchmarks/corpus_table.py prints the same figures per seed, and which invariant fails."""

import io
import os

import pytest

from freecad_shipmesh.core import corpus
from freecad_shipmesh.core.mesh import ShellMesh
from freecad_shipmesh.core.options import MeshOptions

PLATES = 60  # plates of each model: 1 to 3 s each here, end to end

# Seeds run in CI. A seed that ever broke (an exception, a failed check, or an invariant not
# met) stays in this list for good, with the reason in a comment; new seeds go at the end.
SEEDS = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19,
         28]  # 28: a zero-area triangle where a longitudinal web ends on a knuckled frame


def mesh_seed(seed, outdir, plates=PLATES, options=None, **model_args):
    """(report, mesh or None, error message) of a corpus model (corpus.model's arguments)
    meshed by pipeline.run."""
    from freecad_shipmesh.app import pipeline

    d = corpus.model(seed, plates=plates, **model_args)
    options = options or MeshOptions(render=False)
    progress = pipeline.Progress(stream=io.StringIO())
    try:
        report, error = pipeline.run(None, str(outdir), options, progress=progress,
                                     dictionary=d), ""
    except pipeline.ConformityError as exc:
        report, error = exc.report, str(exc)
    path = os.path.join(str(outdir), "mesh.npz")
    mesh = ShellMesh.load_npz(path) if os.path.exists(path) else None
    return report, mesh, error


# The corpus invariants (lambda >= 95, element_density <= 1.0) are not met yet: on these seeds
# the mesher reaches (lambda, density) of (floor + 1.0, ceiling - 0.1) today, and a change that
# worsens a seed beyond them fails. Raise a seed's floor when the mesher improves it.
# Seed 1's ceiling went 4.47 -> 4.59 with the rounding of narrow faces' pieces
# (sizing.segment_count): its flanges' red 31 -> 9, and the extra segments carried 205
# elements into its webs and plating (density 4.37 -> 4.49, lambda 94.04 -> 94.72). The poor
# faces' outline counts (session 15) lifted seeds 2, 4 and 28 past their floor + 1.3; judging
# POOR_VARIANTS as relocation leaves them and taking every face with 5 % of its elements
# non-conforming (session 16) lifted every seed (+0.06 to +0.76).
MEASURED = {
    0: (95.4, 3.13),
    1: (94.1, 4.59),
    2: (94.6, 3.63),
    3: (94.7, 2.14),
    4: (93.6, 1.00),
    5: (94.0, 1.29),
    6: (95.4, 2.42),
    7: (95.2, 0.91),
    8: (94.5, 1.83),
    9: (93.7, 3.99),
    10: (95.1, 2.16),
    11: (94.8, 0.98),
    12: (95.6, 1.22),
    13: (96.4, 1.68),
    14: (95.3, 2.21),
    15: (95.7, 1.29),
    16: (94.4, 1.03),
    17: (94.0, 2.59),
    18: (91.7, 0.89),
    19: (95.8, 0.92),
    28: (90.8, 1.27)
}
BROKEN_CHECKS = {}  # seeds whose mesh fails a conformity check: strict xfails, so a fix shows
# (1: hanging nodes where 80 mm webs ended inside a frame's top strip, and 28: a zero-area
# triangle where a longitudinal web ends on a knuckled frame, both fixed by
# refine.dangling_junctions)


@pytest.mark.parametrize("seed", [pytest.param(s, marks=pytest.mark.xfail(
    reason=BROKEN_CHECKS[s], strict=True)) if s in BROKEN_CHECKS else s for s in SEEDS])
def test_a_corpus_model_meshes_with_every_check_passing(seed, tmp_path):
    report, mesh, error = mesh_seed(seed, tmp_path)
    assert report is not None and mesh is not None, error
    failed = [name for name, entry in report["checks"].items() if not entry["passed"]]
    assert not failed, "seed {}: {} {}".format(seed, ", ".join(failed), error)
    floor, ceiling = MEASURED[seed]
    assert report["lambda"] >= floor, "seed {}: lambda {:.1f} < {:.1f}".format(
        seed, report["lambda"], floor)
    assert corpus.element_density(report, mesh) <= ceiling
    # the floor is what the rules force: a mesh passing every check lies above it
    assert 0.0 < report["density_floor"] <= report["element_density"]

