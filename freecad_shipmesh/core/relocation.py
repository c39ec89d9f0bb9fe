"""Inner nodes of a free mesh moved toward the class limits (node relocation).

Gmsh's smoothing moves nodes toward the mean of their neighbours; its optimisers work on the
Jacobian (SICN). Neither looks at the class limits (corner angles 45 to 135 degrees, an edge ratio
of 1/3 for quads and 1/5 for triangles, DOMAIN.md): after them, 92 % of the non-conforming
elements of the bundled sample still have a node that is free to move, and most are one bad
angle at it. Here each such node (and each node of the elements round them) tries a few dozen
places (part of the way toward the corners that would make its elements parallelograms or
equilateral triangles, toward its edges' midpoints, and a small pattern search in its plane)
and takes the one whose elements score best: non-conforming elements first, irregular quads
at a tenth (the mesher's own face score), the smallest class margin breaking ties; it never
folds an element nor makes a degenerate triangle. Nodes that would move at once and share an
element take turns (the larger gain first), so every accepted move is measured on the mesh it
changes. Then, by the same score, the nodes of irregular quads do the same (the pass toward
regular quads). Topology and element counts stay as they are; boundary nodes too, but for the
nodes of a curve that bounds one or two faces (an opening's outline, a free edge, a strip
line, a stiffener's line), which the mesher lets slide along it to places it gives.

Plain numpy over flat arrays; the mesher (core.mesher.relocate_nodes) passes the nodes of every
free planar face at once. docs/SIZING.md section 10 gives the measurements.
"""

import dataclasses

import numpy as np

from . import quality
from .options import MeshOptions

RELOCATION_SWEEPS = 12  # rounds of moves; each moves an independent set of nodes
FOLD_WEIGHT = 1000.0  # a folded element (a corner at 180 degrees or more) is never made
DEGENERATE_WEIGHT = 10.0  # nor a degenerate triangle (the report's sign of a geometry error)


def _cross3(a, b):
    """a x b of vectors given as their three coordinate arrays."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _cross(a, b):
    """a x b over the last axis (numpy's cross costs several times this on small arrays)."""
    return np.stack(_cross3(np.moveaxis(a, -1, 0), np.moveaxis(b, -1, 0)), axis=-1)


def _dot3(a, b):
    """a . b of vectors given as their three coordinate arrays, summed in the order numpy's
    einsum sums them here (x and z, then y): the places relocation picks stay the same to the
    bit as when it measured with einsum."""
    return (a[0] * b[0] + a[2] * b[2]) + a[1] * b[1]


def _least(values):
    """Smallest of each row of (P, k): np.minimum column by column (min(axis=1) over so short
    a row costs several times this)."""
    least = values[:, 0]
    for column in range(1, values.shape[1]):
        least = np.minimum(least, values[:, column])
    return least


def _most(values):
    """Largest of each row of (P, k), as _least."""
    most = values[:, 0]
    for column in range(1, values.shape[1]):
        most = np.maximum(most, values[:, column])
    return most


def _angles_and_ratio(points):
    """Corner angles (deg, 0-360: signed against the normal of the first three corners, as
    core.quality measures them, so a reflex corner exceeds 180) and the shortest / longest
    edge of (P, k, 3) elements. Written per coordinate: numpy's reductions over an axis of 3
    or 4 and its einsum cost most of relocation's time on arrays this shape."""
    k = points.shape[1]
    q = np.ascontiguousarray(np.moveaxis(points, -1, 0))  # (3, P, k): x, y and z apart
    following, preceding = np.r_[1:k, 0], np.r_[k - 1, 0:k - 1]
    a = q[:, :, following] - q  # the edge to the next corner
    b = q[:, :, preceding] - q  # and to the previous one
    normal = _cross3(q[:, :, 1] - q[:, :, 0], q[:, :, 2] - q[:, :, 0])
    corner = _cross3(a, b)
    side = _dot3(corner, tuple(n[:, None] for n in normal))
    size = np.sqrt(_dot3(corner, corner))
    sine = np.where(side < 0.0, -size, size) * (_dot3(normal, normal) > 0)[:, None]
    angle = np.degrees(np.arctan2(sine, _dot3(a, b)))
    angle = np.where(angle < 0.0, angle + 360.0, angle)
    lengths = np.sqrt(_dot3(a, a))
    return angle, _least(lengths) / np.maximum(_most(lengths), 1e-300)


def _measures(points, is_quad, irregular_weight, degenerate):
    """Per element of (E, 4, 3) corner points (a triangle's 4th ignored): its score (1 if
    non-conforming, irregular_weight if an irregular quad, plus the fold penalty and that of a
    triangle below the `degenerate` (angle, ratio)) and its class margin (>= 0 where it
    conforms: the distance to the nearest limit as a fraction of it)."""
    score = np.zeros(len(points))
    margin = np.full(len(points), np.inf)
    for quads, width, ratio_limit in ((True, 4, quality.CS_QUAD_RATIO),
                                      (False, 3, quality.CS_TRIANGLE_RATIO)):
        pick = is_quad if quads else ~is_quad
        if not pick.any():
            continue
        angles, ratio = _angles_and_ratio(points[pick, :width])
        low, high = _least(angles), _most(angles)
        good = quality.within_class_limits(low, high, ratio, ratio_limit)
        s = (~good).astype(float) + FOLD_WEIGHT * ((high >= 180.0) | (low <= 0.0))
        if quads:
            s += irregular_weight * ~quality.regular_quads(low, high)
        else:
            s += DEGENERATE_WEIGHT * ((low < degenerate[0]) | (ratio < degenerate[1]))
        score[pick] = s
        margin[pick] = np.minimum(np.minimum((low - quality.CS_MIN_ANGLE) / quality.CS_MIN_ANGLE,
                                             (quality.CS_MAX_ANGLE - high) / quality.CS_MIN_ANGLE),
                                  (ratio - ratio_limit) / ratio_limit)
    return score, margin


def _ideal_corners(nodes, n, before, after, opposite):
    """Where node n would make each of its elements regular: a quad's corner completing the
    parallelogram of the other three, a triangle's apex of the equilateral triangle on the
    opposite edge (on n's side of it)."""
    p, q = nodes[before], nodes[after]
    ideal = p + q - nodes[np.maximum(opposite, 0)]
    tri = opposite < 0
    if tri.any():
        middle, edge = 0.5 * (p[tri] + q[tri]), q[tri] - p[tri]
        out = nodes[n[tri]] - middle
        out -= edge * (np.einsum("ij,ij->i", out, edge)
                       / np.maximum(np.einsum("ij,ij->i", edge, edge), 1e-300))[:, None]
        out /= np.maximum(np.linalg.norm(out, axis=1), 1e-300)[:, None]
        ideal[tri] = middle + out * (0.5 * np.sqrt(3.0)) * np.linalg.norm(edge, axis=1)[:, None]
    return ideal


def _places(nodes, here, slot, n, before, after, opposite, worst, count):
    """Candidate places (C, M, 3) for M nodes at `here`: where they stand; part of the way
    (IDEAL_STEPS, WORST_STEPS, LAPLACE_STEPS) toward the mean of their elements' ideal corners,
    toward the ideal corner of their worst element and toward the mean of their edges'
    midpoints; and a step of 0.3 and 0.1 mean edge lengths in 8 directions of their plane (a
    pattern search: the ideal corners alone leave nodes a bad angle off where no element's
    ideal fixes it)."""
    own = _ideal_corners(nodes, n, before, after, opposite)
    ideal = np.zeros_like(here)
    np.add.at(ideal, slot, own)
    ideal /= count
    worst_ideal = here.copy()
    worst_ideal[slot[worst]] = own[worst]
    mean = np.zeros_like(here)
    np.add.at(mean, slot, 0.5 * (nodes[before] + nodes[after]))
    mean /= count
    places = [here]
    for target, steps in ((ideal, IDEAL_STEPS), (worst_ideal, WORST_STEPS),
                          (mean, LAPLACE_STEPS)):
        places += [here + t * (target - here) for t in steps]
    first = np.zeros(len(here), dtype=np.int64)
    first[slot[::-1]] = np.arange(len(slot))[::-1]
    along = nodes[after[first]] - here
    normal = _cross(along, nodes[before[first]] - here)
    along /= np.maximum(np.linalg.norm(along, axis=1), 1e-300)[:, None]
    normal /= np.maximum(np.linalg.norm(normal, axis=1), 1e-300)[:, None]
    across = _cross(normal, along)
    length = np.bincount(slot, weights=np.linalg.norm(nodes[after] - nodes[n], axis=1),
                         minlength=len(here)) / count[:, 0]
    for step in PATTERN_STEPS:
        for angle in np.arange(PATTERN_DIRECTIONS) * (2.0 * np.pi / PATTERN_DIRECTIONS):
            places.append(here + (step * length)[:, None] * (np.cos(angle) * along
                                                             + np.sin(angle) * across))
    return np.stack(places)


def _runs(keys):
    """(order, starts): `keys` sorted (stably) and where each run of equal keys begins, for
    np.*.reduceat over the groups they make."""
    order = np.argsort(keys, kind="stable")
    return order, np.flatnonzero(np.r_[True, np.diff(keys[order]) != 0])


def _tried(patch, is_quad, corner, slot, places, active, irregular_weight, degenerate):
    """Scores and smallest margins (C, M) of the M nodes' patches with each node at each of
    the C places in turn: `patch` (P, 4, 3) the points of the elements of the nodes' incidences
    (corner: the node's corner in it, slot: the node). Only the (place, node) pairs `active`
    (C, M) marks are measured (a sliding node's places off its curve are where it stands); the
    others take the place-0 figures, so they are never better. Measured in as few calls as
    memory allows (small arrays cost numpy's overhead per call, not per element), each node's
    elements in the order given, so its score sums as it always did."""
    count, m = len(places), places.shape[1]
    scores = np.zeros((count, m))
    margins = np.full((count, m), np.inf)
    order, starts = _runs(slot)  # each node's elements side by side (slot runs 0 .. M-1)
    sizes = np.diff(np.r_[starts, len(slot)])
    pair_place, pair_node = np.nonzero(active)
    rows = np.cumsum(sizes[pair_node])  # the elements measured up to each pair's end
    first = 0
    while first < len(pair_node):
        last = max(first + 1, int(np.searchsorted(rows, rows[first] - sizes[pair_node[first]]
                                                  + EVALUATIONS, side="right")))
        node, place = pair_node[first:last], pair_place[first:last]
        size = sizes[node]
        begin = np.cumsum(size) - size  # each pair's first row in this batch
        pair = np.repeat(np.arange(len(node)), size)
        incidence = order[np.repeat(starts[node], size) + np.arange(len(pair)) - begin[pair]]
        moved = patch[incidence]
        moved[np.arange(len(pair)), corner[incidence]] = places[place[pair], node[pair]]
        quad = is_quad[incidence]
        moved[~quad, 3] = moved[~quad, 0]
        s, margin = _measures(moved, quad, irregular_weight, degenerate)
        scores[place, node] = np.bincount(pair, weights=s, minlength=len(node))
        margins[place, node] = np.minimum.reduceat(margin, begin)
        first = last
    idle = ~active
    scores[idle] = np.broadcast_to(scores[0], scores.shape)[idle]
    margins[idle] = np.broadcast_to(margins[0], margins.shape)[idle]
    return scores, margins


EVALUATIONS = 200000  # element measurements per call of _tried's (about 40 MB of points)
IDEAL_STEPS = (0.25, 0.5, 1.0)  # fractions of the way toward the mean ideal corner tried,
WORST_STEPS = (0.25, 0.5)  # toward the worst element's ideal corner, and toward the mean of
LAPLACE_STEPS = (0.25, 0.5)  # the edges' midpoints (0.75 and 1 there, and 0.75 toward the
# mean ideal, won 1 to 3 of 12,667 moves on the 130k sample: the same bad elements without)
PATTERN_STEPS = (0.3, 0.1)  # mean edge lengths of the pattern search's steps
PATTERN_DIRECTIONS = 8
REGULARITY_SWEEPS = 6  # of the pass toward regular quads (12, with the elements round each
# irregular quad too: corpus seed 1001's relocated faces keep 7,218 irregular quads against
# 7,318, at 1.5 times the time; without the pass, 8,311)


def relocate(nodes, elements, movable, irregular_weight=0.1, sweeps=RELOCATION_SWEEPS,
             rank=None, slides=None, degenerate=None, regularity=True):
    """New coordinates (N, 3) for `nodes` (N, 3): `elements` (E, 4) node indices, a
    triangle's 4th -1; `movable` (N,) marks the nodes that may move (the inner nodes of planar
    faces: every place tried lies in the plane of the node's elements); `rank` (N,) breaks
    ties between nodes of one element that would move at once (default: their index; the
    mesher passes Gmsh's node tags, so a face moves the same whatever else is passed);
    `slides` (node indices (S,), places (S, K, 3)) gives nodes that may move only to places of
    their own (a node of a curve of one or two faces: along it); `degenerate`: the (angle,
    ratio) below which a triangle is degenerate (default MeshOptions'). The nodes of
    non-conforming elements and of the elements around them try _places; a node whose
    elements did not change since it last found nothing better is not tried again. With
    `regularity`, the nodes of irregular quads then do the same, on the mesh the first pass
    left (the same score: a move there can only make an element non-conforming where it makes
    1 / irregular_weight quads of its own regular, so the first pass's lambda stays). Returns
    (coordinates, moves)."""
    nodes = np.array(nodes, dtype=float)
    elements = np.asarray(elements, dtype=np.int64)
    if degenerate is None:
        defaults = MeshOptions()
        degenerate = (defaults.degenerate_angle, defaults.degenerate_ratio)
    rank = np.arange(len(nodes)) if rank is None else np.asarray(rank)
    slide = np.full(len(nodes), -1, dtype=np.int64)
    slide_places = None
    if slides is not None and len(slides[0]):
        slide[np.asarray(slides[0])] = np.arange(len(slides[0]))
        slide_places = np.asarray(slides[1], dtype=float)
    is_quad = elements[:, 3] >= 0
    width = np.where(is_quad, 4, 3)
    element, corner = np.nonzero(elements >= 0)
    every = elements[element, corner]  # the node of each (element, corner)
    by_node, node_starts = _runs(every)  # every node's incidences side by side
    keep = movable[every]
    element, corner = element[keep], corner[keep]
    w = width[element]
    mesh = _Mesh(elements=elements, safe=np.maximum(elements, 0), present=elements >= 0,
                 is_quad=is_quad, movable=movable, element=element, corner=corner,
                 node=every[keep], before=elements[element, (corner - 1) % w],
                 after=elements[element, (corner + 1) % w],
                 opposite=np.where(w == 4, elements[element, (corner + 2) % 4], -1),
                 node_of_start=every[by_node][node_starts],
                 element_by_node=np.nonzero(elements >= 0)[0][by_node],
                 node_starts=node_starts, slide=slide, slide_places=slide_places, rank=rank,
                 irregular_weight=irregular_weight, degenerate=degenerate)
    moves = 0
    passes = [(1.0, sweeps)]  # toward the class limits, then (the same score) toward regular
    if regularity and irregular_weight > 0:
        passes.append((irregular_weight, min(sweeps, REGULARITY_SWEEPS)))
    for threshold, rounds in passes:
        fresh = np.ones(len(nodes), dtype=bool)  # elements changed since the node was tried
        for _ in range(rounds):
            moved = _sweep(nodes, fresh, threshold, mesh)
            if moved is None:
                break
            moves += moved
    return nodes, moves


@dataclasses.dataclass
class _Mesh:
    """What every sweep of relocate reads: the elements, the incidences of the movable nodes
    (element, corner, node and the corner's neighbours), every node's incidences grouped for
    the independent set, the sliding nodes' places and the score's parameters."""

    elements: np.ndarray
    safe: np.ndarray
    present: np.ndarray
    is_quad: np.ndarray
    movable: np.ndarray
    element: np.ndarray
    corner: np.ndarray
    node: np.ndarray
    before: np.ndarray
    after: np.ndarray
    opposite: np.ndarray
    node_of_start: np.ndarray
    element_by_node: np.ndarray
    node_starts: np.ndarray
    slide: np.ndarray
    slide_places: object
    rank: np.ndarray
    irregular_weight: float
    degenerate: tuple


def _sweep(nodes, fresh, threshold, m):
    """One round of relocate: the nodes of elements scoring `threshold` or more (and, toward
    the class limits, of the elements round them) whose elements changed since they were last
    tried (`fresh`) try their places, and an independent set of those that gain moves. Updates
    `nodes` and `fresh` in place; returns the moves, or None when the pass is done."""
    elements, safe, present, is_quad = m.elements, m.safe, m.present, m.is_quad
    points = nodes[safe]
    points[~is_quad, 3] = points[~is_quad, 0]
    score, _ = _measures(points, is_quad, m.irregular_weight, m.degenerate)
    near = np.zeros(len(nodes), dtype=bool)
    bad = score >= threshold - 1e-12
    near[elements[bad][present[bad]]] = True
    near &= m.movable
    if threshold >= 1.0:  # the elements round a bad one too, reached through its free nodes
        # only (a face's moves never depend on its neighbours'); an irregular quad's own nodes
        # only (the ring round it gained nothing on the corpus)
        around = (near[safe] & present).any(axis=1)
        near[elements[around][present[around]]] = True
    at = near[m.node] & fresh[m.node]
    if not at.any():
        return None
    e, k, n = m.element[at], m.corner[at], m.node[at]
    owners, slot = np.unique(n, return_inverse=True)
    count = np.bincount(slot, minlength=len(owners)).astype(float)[:, None]
    _, margin_now = _measures(points[e], is_quad[e], m.irregular_weight, m.degenerate)
    lowest = np.full(len(owners), np.inf)
    np.minimum.at(lowest, slot, margin_now)
    places = _places(nodes, nodes[owners], slot, n, m.before[at], m.after[at], m.opposite[at],
                     margin_now <= lowest[slot], count)
    active = np.ones(places.shape[:2], dtype=bool)
    sliding = np.flatnonzero(m.slide[owners] >= 0)
    if len(sliding):  # along their curve only: the other places stay where they stand
        places[:, sliding] = nodes[owners[sliding]]
        along = m.slide_places[m.slide[owners[sliding]]]
        places[1:1 + along.shape[1], sliding] = along.transpose(1, 0, 2)
        active[1 + along.shape[1]:, sliding] = False
    scores, margins = _tried(points[e], is_quad[e], k, slot, places, active,
                             m.irregular_weight, m.degenerate)
    columns = np.arange(len(owners))
    best = np.zeros(len(owners), dtype=np.int64)
    for j in range(1, len(places)):
        b_score, b_margin = scores[best, columns], margins[best, columns]
        better = (scores[j] < b_score - 1e-9) | ((np.abs(scores[j] - b_score) <= 1e-9)
                                                 & (margins[j] > b_margin + 1e-6))
        best[better] = j
    fresh[owners] = False
    want = best > 0
    if not want.any():
        return None
    gain = (scores[0] - scores[best, columns]) + 1e-3 * np.minimum(
        margins[best, columns] - margins[0], 1.0)
    # an independent set: a node moves if its gain, then its rank, beats those of every other
    # node of its elements that wants to move, so each move is measured as it lands
    go = want.copy()
    for key in (gain, m.rank[owners]):
        value = np.full(len(nodes), -np.inf)
        value[owners[go]] = key[go]
        highest = np.full(len(nodes), -np.inf)
        highest[m.node_of_start] = np.maximum.reduceat(np.where(
            present, value[safe], -np.inf).max(axis=1)[m.element_by_node], m.node_starts)
        go &= key >= highest[owners]
    nodes[owners[go]] = places[best[go], columns[go]]
    touched = np.zeros(len(nodes), dtype=bool)
    touched[owners[go]] = True
    changed = (touched[safe] & present).any(axis=1)
    fresh[elements[changed][present[changed]]] = True
    return int(go.sum())
