"""How the mesher deals parts of the surfaces to its processes (core.mesher.partition), on a
hand-made model: no BREP, no Gmsh session."""

import types

from freecad_shipmesh.core import mesher


def model_with_an_opening_band():
    """Surface 1: a free band around an opening, 1 m2 with boundary nodes 50 mm apart, whose
    mesh is tried 4 ways (explore); surfaces 2 to 4: mapped 50 x 50 grids of 150 mm."""
    length = {1: 1000.0, 2: 1000.0, 3: 1000.0, 4: 1000.0}
    seg = {1: 20, 2: 20, 3: 20, 4: 20}
    surface_curves = {1: [1, 2, 3, 4]}
    mapped = {}
    for s in (2, 3, 4):
        curves = [10 * s + k for k in range(4)]
        surface_curves[s] = curves
        length.update({c: 7500.0 for c in curves})
        seg.update({c: 50 for c in curves})
        mapped[s] = (None, [[c] for c in curves])
    model = types.SimpleNamespace(
        surfaces=[1, 2, 3, 4], surface_curves=surface_curves, length=length,
        area={1: 1.0e6, 2: 7500.0 ** 2, 3: 7500.0 ** 2, 4: 7500.0 ** 2},
        refined=types.SimpleNamespace(max_size=150.0))
    return model, mapped, seg


def test_a_face_meshed_four_ways_around_an_opening_gets_a_process_to_itself():
    """Its 400 fine elements meshed 4 ways take longer than 3 x 2,500 mapped elements
    (measured on the 130k sample: 4.5e-3 s against 2.6e-5 s an element)."""
    model, mapped, seg = model_with_an_opening_band()
    parts, shares = mesher.partition(model, mapped, seg, 2, explore={1}, part_elements=1.0)
    assert sorted(map(tuple, parts)) == [(1,), (2,), (3,), (4,)]
    alone = [share for share in shares if any(parts[k] == [1] for k in share)]
    assert len(alone) == 1 and len(alone[0]) == 1
    assert sorted(k for share in shares for k in share) == [0, 1, 2, 3]


def test_the_shares_are_the_same_on_every_call():
    model, mapped, seg = model_with_an_opening_band()
    first = mesher.partition(model, mapped, seg, 2, explore={1}, part_elements=1.0)
    assert mesher.partition(model, mapped, seg, 2, explore={1}, part_elements=1.0) == first
