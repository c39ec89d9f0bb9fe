"""The element cap (core.bounds): the sizing model's upper estimate before meshing, and the
refusal of a run above --max-elements or the memory available."""

import numpy as np
import pytest

from conftest import reference_path
from freecad_shipmesh.core import bounds
from freecad_shipmesh.core import formats
from freecad_shipmesh.core.dictionary import ElementDictionary
from freecad_shipmesh.core.dictionary import MeshHints
from freecad_shipmesh.core.dictionary import ParametricOpening
from freecad_shipmesh.core.dictionary import Plate
from freecad_shipmesh.core.options import MeshOptions
from freecad_shipmesh.core.options import OptionError


def plate(width, length, openings=(), min_size=100.0):
    d = ElementDictionary(hints=MeshHints(min_size=min_size, max_size=1.5 * min_size,
                                          strip_widths=[min_size]))
    for k, xyz in enumerate([(0, 0, 0), (length, 0, 0), (length, width, 0), (0, width, 0)]):
        d.points[str(k)] = np.array(xyz, dtype=float)
    d.plates["1"] = Plate("1", ["0", "1", "2", "3"], openings=list(openings))
    return d


def test_the_area_term_is_the_net_area_over_the_minimum_size_squared():
    elements, parts = bounds.estimate_elements(plate(1000.0, 2000.0), MeshOptions())
    assert parts == {"area": 200, "narrow": 0, "openings": 0} and elements == 200
    options = MeshOptions(size_factor=0.5)
    assert bounds.estimate_elements(plate(1000.0, 2000.0), options)[1]["area"] == 800


def test_a_narrow_plate_counts_its_length_at_the_aspect_limit():
    _, parts = bounds.estimate_elements(plate(10.0, 2900.0), MeshOptions())
    # 2900 / (2.9 x 10) = 100 elements along it, less the 2.9 counted by area, rounded up
    assert parts["area"] == 3 and parts["narrow"] == 98


def test_openings_add_rings_at_their_own_spacing():
    hole = ParametricOpening(1000.0, 500.0, r=50.0)
    _, parts = bounds.estimate_elements(plate(1000.0, 2000.0, [hole]), MeshOptions())
    assert parts["area"] == int(np.ceil((2e6 - np.pi * 2500) / 1e4))
    assert parts["openings"] == 2 * 6  # 6 segments a circle at r = 50 (52 mm), two rings


def test_a_run_above_the_cap_is_refused_with_its_estimate():
    d = plate(1000.0, 2000.0)
    assert bounds.check(d, MeshOptions(max_elements=200), available=10 ** 12) == 200
    with pytest.raises(OptionError) as caught:
        bounds.check(d, MeshOptions(max_elements=199), available=10 ** 12)
    assert str(caught.value).startswith("--max-elements: the run would make up to 200 elements "
                                        "(200 by area at the minimum size 100 mm")
    with pytest.raises(OptionError) as caught:
        bounds.check(d, MeshOptions(min_size=0.01), available=10 ** 12)
    assert "up to 20,000,000,000 elements" in str(caught.value)


def test_a_run_beyond_the_memory_available_is_refused():
    d = plate(1000.0, 2000.0)
    with pytest.raises(OptionError) as caught:
        bounds.check(d, MeshOptions(min_size=1.0), available=2 * 10 ** 9)
    assert str(caught.value).startswith("memory: the run would make up to 2,000,000 elements")
    assert "2.2 GB at 1,000 bytes an element, and 2.0 GB are available" in str(caught.value)


def test_the_estimate_is_above_what_the_reference_files_mesh_to():
    """G1, G2 and W1 mesh to 10,790, 5,907 and 4,919 elements at the defaults: the estimate is
    an upper one, and within 3 times of them."""
    for key, meshed in (("G1", 10790), ("G2", 5907), ("W1", 4919)):
        elements, _ = bounds.estimate_elements(formats.load(reference_path(key)), MeshOptions())
        assert meshed < elements < 3 * meshed, (key, elements)


def test_the_minimum_size_is_the_mean_strip_width_as_the_refinement_takes_it():
    d = plate(1000.0, 2000.0)
    d.hints.strip_widths = [20.0, 100.0]
    assert bounds.min_size(d, MeshOptions()) == 60.0
    assert bounds.min_size(d, MeshOptions(min_size=30.0, size_factor=0.5)) == 15.0
    d.hints.strip_widths = []
    d.plates["1"].kind = "web"
    assert bounds.min_size(d, MeshOptions()) == 250.0  # its height 1000 over 4 strips
