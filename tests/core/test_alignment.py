"""core.alignment's least squares: grid lines across a mapped face aligned, on slots built here."""

import numpy as np

from freecad_shipmesh.core import alignment


def solve(u0, proximal):
    """One node on a side of length 1 (slot 0, its curve the whole side), paired across the
    face with a junction vertex at 0.3 of the opposite side (slot 1): aligned, the node's
    fraction is 1 - 0.3 = 0.7."""
    return alignment._least_squares_alignment(
        np.array([u0]), node=np.array([0, -1]), movable=np.array([True, False]),
        total=np.array([1.0, 1.0]), off=np.array([0.0, 0.0]), length=np.array([1.0, 1.0]),
        forward=np.array([1.0, 1.0]), fixed=np.array([0.0, 0.3]), pa=np.array([0]),
        pb=np.array([1]), weight_of_pair=np.array([1.0]), proximal=proximal)[0]


def test_a_node_aligned_with_a_junction_lands_on_its_line():
    """The pull toward the uniform place (ALIGN_REGULARISATION) alone leaves the node 2e-4 of
    its side short of the junction's line (G1: 1e-4 mm, and 150 x 50 mm quads under the edge
    ratio 1/3); solved again held at that solution, it is within 1e-6."""
    assert abs(solve(0.5, proximal=0) - 0.7) > 1e-4
    assert abs(solve(0.5, proximal=alignment.ALIGN_PROXIMAL_STEPS) - 0.7) < 1e-6


def test_a_node_already_aligned_stays():
    assert solve(0.7, proximal=alignment.ALIGN_PROXIMAL_STEPS) == 0.7
