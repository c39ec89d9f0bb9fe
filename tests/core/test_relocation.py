"""core.relocation: inner nodes moved toward the class limits, on small planar meshes built here."""

import numpy as np
import pytest

from freecad_shipmesh.core import quality
from freecad_shipmesh.core import relocation


def grid(n=5, size=100.0):
    """An n x n grid of square quads in z = 0: (nodes, elements with a -1 column, inner mask)."""
    u, v = np.meshgrid(np.arange(n + 1) * size, np.arange(n + 1) * size, indexing="ij")
    nodes = np.column_stack([u.ravel(), v.ravel(), np.zeros(u.size)])
    at = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    quads = np.column_stack([at[:-1, :-1].ravel(), at[1:, :-1].ravel(), at[1:, 1:].ravel(),
                             at[:-1, 1:].ravel()])
    inner = np.zeros(len(nodes), dtype=bool)
    inner[at[1:-1, 1:-1].ravel()] = True
    return nodes, np.column_stack([quads, np.full(len(quads), -1)])[:, :4], inner


def measures(nodes, elements):
    """(non-conforming count, folded count) of a mix of quads and triangles (-1 4th node)."""
    is_quad = elements[:, 3] >= 0
    bad = folded = 0
    for pick, metrics, width, ratio_limit in (
            (is_quad, quality.quad_metrics, 4, quality.CS_QUAD_RATIO),
            (~is_quad, quality.triangle_metrics, 3, quality.CS_TRIANGLE_RATIO)):
        if not pick.any():
            continue
        angles, lengths, _, _ = metrics(nodes, elements[pick][:, :width])
        ratio = lengths.min(axis=1) / lengths.max(axis=1)
        good = ((angles.min(axis=1) >= quality.CS_MIN_ANGLE - quality.LIMIT_EPS)
                & (angles.max(axis=1) <= quality.CS_MAX_ANGLE + quality.LIMIT_EPS)
                & (ratio >= ratio_limit - quality.LIMIT_EPS))
        bad += int(np.count_nonzero(~good))
        folded += int(np.count_nonzero(angles.max(axis=1) >= 180.0))
    return bad, folded


def test_a_node_pulled_into_a_bad_angle_goes_back_within_the_limits():
    nodes, elements, inner = grid()
    pulled = nodes.copy()
    centre = int(np.flatnonzero(inner)[5])
    pulled[centre, :2] += (70.0, 60.0)  # its four quads now hold angles far past 45-135
    assert measures(pulled, elements)[0] >= 2
    moved, moves = relocation.relocate(pulled, elements, inner)
    assert moves >= 1
    assert measures(moved, elements) == (0, 0)
    assert np.array_equal(moved[~inner], nodes[~inner])  # the boundary stays
    assert np.all(moved[:, 2] == 0.0)  # and every node in the plane


def test_a_conforming_mesh_is_left_as_it_is():
    nodes, elements, inner = grid()
    moved, moves = relocation.relocate(nodes, elements, inner)
    assert moves == 0
    assert np.array_equal(moved, nodes)


def test_nodes_that_may_not_move_stay_put():
    nodes, elements, inner = grid()
    pulled = nodes.copy()
    centre = int(np.flatnonzero(inner)[5])
    pulled[centre, :2] += (70.0, 60.0)
    moved, moves = relocation.relocate(pulled, elements, np.zeros(len(nodes), dtype=bool))
    assert moves == 0
    assert np.array_equal(moved, pulled)


@pytest.mark.parametrize("seed", range(6))
def test_a_shaken_mesh_in_a_tilted_plane_is_put_right_in_its_plane(seed):
    """Inner nodes shaken by up to 45 % of the spacing (14 to 26 of 64 quads non-conforming,
    some folded), the grid turned into a tilted plane far from the origin: nine in ten of them
    or more conform again (all on 5 of these 6 seeds), none is folded, every node is still in
    the plane and the boundary where it was."""
    nodes, elements, inner = grid(8)
    rng = np.random.default_rng(seed)
    shaken = nodes.copy()
    shaken[inner, :2] += rng.uniform(-45.0, 45.0, size=(int(inner.sum()), 2))
    turn = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    tilted = shaken @ turn.T + (1e5, -3e4, 2e3)
    before = measures(tilted, elements)
    moved, _ = relocation.relocate(tilted, elements, inner)
    after = measures(moved, elements)
    assert before[0] >= 10
    assert after[1] == 0 and after[0] <= before[0] // 10, (before, after)
    normal = turn[:, 2]
    assert np.allclose((moved - (1e5, -3e4, 2e3)) @ normal, 0.0, atol=1e-6)
    assert np.array_equal(moved[~inner], tilted[~inner])


def test_a_triangle_squeezed_flat_gets_back_its_angles():
    """A fan of six triangles round one inner node, the node pushed near an edge: the
    triangles there fall below 45 degrees, and the node's move restores them all."""
    ring = np.array([[np.cos(a), np.sin(a), 0.0] for a in np.arange(6) * np.pi / 3]) * 100.0
    nodes = np.vstack([ring, [[0.0, 0.0, 0.0]]])
    elements = np.array([[6, k, (k + 1) % 6, -1] for k in range(6)])
    inner = np.zeros(7, dtype=bool)
    inner[6] = True
    pushed = nodes.copy()
    pushed[6, :2] = (70.0, 35.0)
    assert measures(pushed, elements)[0] >= 2
    moved, _ = relocation.relocate(pushed, elements, inner)
    assert measures(moved, elements) == (0, 0)


def test_a_face_moves_the_same_whatever_else_is_relocated_with_it():
    """The mesher deals the faces to its processes: two shaken grids that share a boundary
    node row, relocated together, move exactly as each does alone."""
    nodes, elements, inner = grid(6)
    rng = np.random.default_rng(3)
    shaken = nodes.copy()
    shaken[inner, :2] += rng.uniform(-45.0, 45.0, size=(int(inner.sum()), 2))
    shaken[nodes[:, 0] == 300.0] = nodes[nodes[:, 0] == 300.0]  # the shared row stays
    left = nodes[elements[:, :4]][:, :, 0].mean(axis=1) < 300.0
    left_inner = inner & (nodes[:, 0] < 300.0)
    right_inner = inner & (nodes[:, 0] > 300.0)
    together, _ = relocation.relocate(shaken, elements, left_inner | right_inner)
    alone_left, _ = relocation.relocate(shaken, elements[left], left_inner)
    alone_right, _ = relocation.relocate(shaken, elements[~left], right_inner)
    assert np.array_equal(together[left_inner], alone_left[left_inner])
    assert np.array_equal(together[right_inner], alone_right[right_inner])
    assert not np.array_equal(together, shaken)


def test_a_boundary_node_slides_only_to_the_places_it_is_given():
    """A node of a free edge (the bottom row of a grid) pulled along it into bad angles, given
    places along the edge only (as the mesher gives the nodes of a curve that bounds one face
    alone): it takes one of them, its elements conform again and it stays on the edge."""
    nodes, elements, inner = grid(4)
    edge_node = int(np.flatnonzero((nodes[:, 1] == 0.0) & (nodes[:, 0] == 200.0))[0])
    pulled = nodes.copy()
    pulled[edge_node, 0] += 85.0
    assert measures(pulled, elements)[0] >= 1
    along = np.array([[[x, 0.0, 0.0] for x in (200.0, 230.0, 260.0, 190.0, 170.0, 150.0)]])
    movable = inner.copy()
    movable[edge_node] = True
    moved, _ = relocation.relocate(pulled, elements, movable,
                                   slides=(np.array([edge_node]), along))
    assert any(np.array_equal(moved[edge_node], place) for place in along[0])
    assert measures(moved, elements) == (0, 0)


def regular_quads(nodes, elements):
    """The quads with every angle strictly between 80 and 100 degrees (DOMAIN.md's xi)."""
    angles = quality.quad_metrics(nodes, elements[:, :4])[0]
    return int(np.count_nonzero(quality.regular_quads(angles.min(axis=1), angles.max(axis=1))))


@pytest.mark.parametrize("seed", range(4))
def test_irregular_quads_within_the_limits_are_made_regular(seed):
    """Inner nodes shaken by up to 15 % of the spacing: every quad conforms, but a third or
    more fall out of 80-100 degrees. The first pass (toward the class limits) has nothing to
    do; the pass toward regular quads makes four in five of those regular again (all but 0 or
    1 of 31 to 43 on 7 of 8 seeds, 7 of 40 on seed 1), and no quad leaves the class limits."""
    nodes, elements, inner = grid(8)
    rng = np.random.default_rng(seed)
    shaken = nodes.copy()
    shaken[inner, :2] += rng.uniform(-15.0, 15.0, size=(int(inner.sum()), 2))
    assert measures(shaken, elements) == (0, 0)
    irregular = len(elements) - regular_quads(shaken, elements)
    assert irregular >= len(elements) // 3
    kept, moves = relocation.relocate(shaken, elements, inner, regularity=False)
    assert moves == 0 and np.array_equal(kept, shaken)
    moved, moves = relocation.relocate(shaken, elements, inner)
    assert moves > 0
    assert measures(moved, elements) == (0, 0)
    assert len(elements) - regular_quads(moved, elements) <= irregular // 5, irregular


@pytest.mark.parametrize("seed", range(6))
def test_the_pass_toward_regular_quads_keeps_what_the_first_pass_brought_within_the_limits(
        seed):
    """On the shaken grids above (45 % of the spacing), the non-conforming quads left after
    both passes are no more than after the first alone, and more quads are regular."""
    nodes, elements, inner = grid(8)
    rng = np.random.default_rng(seed)
    shaken = nodes.copy()
    shaken[inner, :2] += rng.uniform(-45.0, 45.0, size=(int(inner.sum()), 2))
    first, _ = relocation.relocate(shaken, elements, inner, regularity=False)
    both, _ = relocation.relocate(shaken, elements, inner)
    assert measures(both, elements)[0] <= measures(first, elements)[0]
    assert regular_quads(both, elements) > regular_quads(first, elements)
