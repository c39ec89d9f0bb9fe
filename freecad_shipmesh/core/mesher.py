"""The Gmsh stage: a refined structure (BREP + provenance) in, a ShellMesh out.

What makes the mesh class-compliant and fast:
- Rectangular faces (4 straight sides meeting near 90 degrees, however many curves a side is made
  of) are meshed as mapped (transfinite) grids: perfect quads, no recombination cost. The number
  of segments of every curve is solved once for the whole model so opposite sides of every mapped
  face agree and no element exceeds the aspect limit (see `solve_segments`).
- The other faces (openings, triangles, odd shapes) get Frontal-Delaunay for Quads with Blossom
  recombination; their boundary segment counts are made even where a free curve allows it, so
  Blossom can pair every triangle (see `fix_parity`).
- Surfaces and curves are mapped back to plates and rods by matching centroids and sizes against
  the refinement's tables, never by trusting an enumeration order.
"""

import collections
import os
import tempfile
import time

import numpy as np

import gmsh

from . import congruent
from . import forked
from . import relocation
from . import sizing
from . import zone_boxes
from .alignment import ALIGN_MAX_SKEW
from .alignment import span_height
from .alignment import align_nodes
from .dictionary import BEAM_KINDS
from .errors import MeshingError  # noqa: F401 - raised here, caught as mesher.MeshingError
from .mesh import ShellMesh
from .mesh import retagged

ALGORITHMS = {"meshadapt": 1, "automatic": 2, "delaunay": 5, "frontal": 6, "frontal-quad": 8,
              "quasi-quad": 11}
RECOMBINATIONS = {"simple": 0, "blossom": 1, "simple-full-quad": 2, "blossom-full-quad": 3}
MAPPED_ANGLE_TOLERANCE = 40.0  # degrees off 90 a mapped face's corner may be
SKEWED_CORNER = 10.0  # degrees off 90 beyond which a mapped grid has no regular quad ...
SKEWED_ELEMENTS = 3.0  # ... so a plane face this many coarse elements across both ways is
# meshed free (regular quads inside, the skew left to its boundary): G1 xi 80.0 -> 81.7
LOOSE_MIN_RATIO = 8.0  # long / short sides from which an over-constrained strip is loose-ended:
# G2 lambda 97.50 -> 98.02, W1 95.55 -> 95.70 against every such face (3: G2 the same, W1
# 95.56); G1 (strips 27x or more) the same
MAX_SKEW = 20.0  # degrees of shear a mapped grid may have where its sides' nodes disagree
MAX_ASPECT = sizing.MAX_ASPECT
CORNER_ANGLE = 170.0  # a boundary vertex turning less than this (degrees) is not a corner
PART_ELEMENTS = 250  # estimated elements Gmsh meshes at once (see mesh_parts)


def _match(reference_xyz, reference_size, xyz, size, scale):
    """Permutation p with xyz[p[i]] ~ reference_xyz[i]: identity when the orders agree, else
    nearest centroid of matching size. Raises MeshingError when an entity finds no partner."""
    n = len(reference_xyz)
    if len(xyz) != n:
        raise MeshingError("Gmsh read {} entities where the refinement made {}".format(len(xyz), n))
    tol = 1e-6 * scale + 1e-9
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    if np.all(np.linalg.norm(xyz - reference_xyz, axis=1) <= tol * 10) and np.allclose(
            size, reference_size, rtol=1e-6, atol=tol):
        return np.arange(n)
    perm = np.empty(n, dtype=np.int64)
    chunk = max(1, int(2e7 // max(n, 1)))
    for start in range(0, n, chunk):
        ref = reference_xyz[start:start + chunk]
        d = np.linalg.norm(ref[:, None, :] - xyz[None, :, :], axis=2)
        d += np.abs(reference_size[start:start + chunk, None] - size[None, :]) / max(scale, 1.0)
        perm[start:start + chunk] = np.argmin(d, axis=1)
    if len(np.unique(perm)) != n:
        raise MeshingError("could not match Gmsh's entities to the refined structure's")
    worst = float(np.max(np.linalg.norm(xyz[perm] - reference_xyz, axis=1)))
    if worst > 1e-3 * scale:
        raise MeshingError("Gmsh's entities differ from the refined structure's by {:.3g} mm"
                           .format(worst))
    return perm


def _in_boxes(dim, tags, points, near):
    """True when each point lies in the bounding box (enlarged by `near`) of its entity."""
    if not len(tags):
        return True
    box = np.array([gmsh.model.getBoundingBox(dim, t) for t in tags]).reshape(-1, 2, 3)
    return bool(np.all((points >= box[:, 0] - near) & (points <= box[:, 1] + near)))


class Model:
    """The imported BREP as seen by Gmsh, with the tables the sizing needs."""

    def __init__(self, refined):
        self.refined = refined
        self.surfaces = np.array([t for _, t in gmsh.model.getEntities(2)], dtype=np.int64)
        self.curves = np.array([t for _, t in gmsh.model.getEntities(1)], dtype=np.int64)
        self.points = {t: np.array(gmsh.model.getValue(0, t, [])) for _, t in
                       gmsh.model.getEntities(0)}
        lo, hi = np.array(gmsh.model.getBoundingBox(-1, -1)).reshape(2, 3)
        self.scale = float(np.max(hi - lo)) or 1.0
        occ = gmsh.model.occ
        self.curve_ends = {}
        self.curve_type = {}
        for c in self.curves:
            self.curve_ends[int(c)] = [t for _, t in gmsh.model.getBoundary(
                [(1, int(c))], oriented=False, combined=False)]
            self.curve_type[int(c)] = gmsh.model.getType(1, int(c))
        c_perm, c_len = self._curves_in_order(refined)
        if c_perm is None:
            c_xyz = np.array([occ.getCenterOfMass(1, c) for c in self.curves]).reshape(-1, 3)
            c_len = np.array([occ.getMass(1, c) for c in self.curves])
            c_perm = _match(refined.edge_centroids, refined.edge_lengths, c_xyz, c_len,
                            self.scale)
        self.length = {int(c): float(v) for c, v in zip(self.curves, c_len)}
        s_perm, s_area = self._surfaces_in_order(refined, c_perm)
        if s_perm is None:
            s_xyz = np.array([occ.getCenterOfMass(2, s) for s in self.surfaces]).reshape(-1, 3)
            s_area = np.array([occ.getMass(2, s) for s in self.surfaces])
            s_perm = _match(refined.face_centroids, refined.face_areas, s_xyz, s_area,
                            self.scale)
        self.area = dict(zip(self.surfaces.tolist(), np.asarray(s_area, dtype=float).tolist()))
        self.surface_plate = {int(self.surfaces[s_perm[i]]): refined.face_plate[i]
                              for i in range(len(s_perm))}
        self.curve_rod = {int(self.curves[c_perm[i]]): refined.edge_rod[i]
                          for i in range(len(c_perm))}
        self.curve_role = {int(self.curves[c_perm[i]]): refined.edge_role[i]
                           for i in range(len(c_perm))}
        self.ring_depth = {}  # ring block -> {side index of each diagonal: the ring's depth}
        self.ring_sides = {}  # ring block -> (outline side, its curves' shares)
        self.zoned = set()  # faces within a fine-mesh zone's transition box: meshed on the
        # zone's field, never a copy of a congruent face's mesh made without it
        self.straight = {int(c): self._is_straight(int(c), self.curve_ends[int(c)])
                         for c in self.curves}
        self.surface_curves = {}
        for s in self.surfaces:
            bnd = gmsh.model.getBoundary([(2, int(s))], oriented=True, combined=False)
            self.surface_curves[int(s)] = [t for _, t in bnd]
        self.face_rule = {}  # surface -> the face rule (core.sizing.FACE_RULES) that decided it
        self.embedded = {}
        for s in self.surfaces:
            self.embedded[int(s)] = [t for d, t in gmsh.model.mesh.getEmbedded(2, int(s))
                                     if d == 1]

    def _surfaces_in_order(self, refined, curve_order):
        """(identity permutation, areas) when Gmsh read the surfaces in the refined
        structure's order, else (None, None). Only tried when the curves came in order (both
        orders are the compound's); checked without integrating a face: a face's centroid
        lies in its box."""
        if curve_order is None or len(self.surfaces) != len(refined.face_centroids):
            return None, None
        reference = np.asarray(refined.face_centroids, dtype=float).reshape(-1, 3)
        near = 2.0 * refined.tolerance + 1e-5 * self.scale
        if not _in_boxes(2, [int(s) for s in self.surfaces], reference, near):
            return None, None
        return np.arange(len(self.surfaces)), np.asarray(refined.face_areas, dtype=float)

    def _curves_in_order(self, refined):
        """(identity permutation, lengths) when Gmsh read the curves in the refined
        structure's order, which it does for the compound the refinement writes, else (None,
        None). Checked without integrating a curve (half the import at 130k): a line's end
        vertices' midpoint lies within the fuzzy tolerance of its centroid and their distance
        near its length (a fuzzy fuse leaves vertices up to that far off their edges' ends);
        another curve's box holds its centroid."""
        if len(self.curves) != len(refined.edge_centroids):
            return None, None
        reference = np.asarray(refined.edge_centroids, dtype=float).reshape(-1, 3)
        lengths = np.asarray(refined.edge_lengths, dtype=float)
        tol = 1e-6 * self.scale + 1e-9
        curves = [int(c) for c in self.curves]
        line = np.array([self.curve_type[c] == "Line" and len(self.curve_ends[c]) == 2
                         for c in curves], dtype=bool)
        ends = np.array([self.curve_ends[c] for c, is_line in zip(curves, line) if is_line],
                        dtype=np.int64).reshape(-1, 2)
        tags = np.array(sorted(self.points), dtype=np.int64)
        xyz = np.array([self.points[t] for t in tags]).reshape(-1, 3)
        a, b = xyz[np.searchsorted(tags, ends[:, 0])], xyz[np.searchsorted(tags, ends[:, 1])]
        near = 2.0 * refined.tolerance + 10.0 * tol
        if np.any(np.linalg.norm(0.5 * (a + b) - reference[line], axis=1) > near) or np.any(
                np.abs(np.linalg.norm(b - a, axis=1) - lengths[line]) > 2.0 * near):
            return None, None
        others = np.flatnonzero(~line)  # a curve's centroid lies in its box
        if not _in_boxes(1, [curves[k] for k in others], reference[others], near):
            return None, None
        return np.arange(len(self.curves)), lengths

    def _is_straight(self, c, ends):
        """A line, or any curve as long as its chord (the degree-1 B-spline sides of a warped
        plate's ruled surface are straight too)."""
        if self.curve_type[c] == "Line":
            return True
        if len(ends) != 2:
            return False
        chord = float(np.linalg.norm(self.points[ends[1]] - self.points[ends[0]]))
        return abs(self.length[c] - chord) <= 1e-7 * max(self.length[c], 1.0)

    def radius(self, c):
        """Radius of curvature at the middle of curve c (infinite for a line)."""
        lo, hi = gmsh.model.getParametrizationBounds(1, c)
        curvature = gmsh.model.getCurvature(1, c, [0.5 * (lo[0] + hi[0])])[0]
        return 1.0 / curvature if curvature > 0 else float("inf")

    def mapped_face(self, s):
        """(corner point tags, 4 sides as lists of curve tags) when face s can be a mapped grid,
        else None with the face rule that says why in self.face_rule[s]."""
        self.face_rule[s] = "not rectangular"
        signed = self.surface_curves[s]  # in loop order: a face with a hole fails the chain
        if len(signed) < 4 or self.embedded[s]:  # test below (its loops do not join)
            return None
        diagonals = [k for k, c in enumerate(signed) if self.curve_role.get(abs(c)) == "ring"]
        if len(diagonals) == 2:
            return self._ring_block(s, signed, diagonals)
        if any(not self.straight.get(abs(c), False) for c in signed) and (
                len(signed) != 4 or gmsh.model.getType(2, s) == "Plane"):
            return None  # a curved 4-sided face (a bilge) is mapped side by side
        starts = self._loop(signed)
        if starts is None:
            return None
        xyz = np.array([self.points[p] for p in starts])
        prev = np.roll(xyz, 1, axis=0) - xyz
        nxt = np.roll(xyz, -1, axis=0) - xyz
        cos = np.sum(prev * nxt, axis=1) / (np.linalg.norm(prev, axis=1)
                                           * np.linalg.norm(nxt, axis=1))
        angles = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
        corners = np.flatnonzero(angles < CORNER_ANGLE)
        if len(corners) != 4:
            return None
        off_square = np.max(np.abs(angles[corners] - 90.0))
        if off_square > MAPPED_ANGLE_TOLERANCE:
            return None
        sides = _sides(signed, corners)
        if off_square > SKEWED_CORNER and min(
                sum(self.length[c] for c in side) for side in sides) >= (
                SKEWED_ELEMENTS * self.refined.max_size) and gmsh.model.getType(2, s) == "Plane":
            self.face_rule[s] = "skewed"
            return None
        self.face_rule[s] = "mapped"
        return [starts[i] for i in corners], sides

    def _loop(self, signed):
        """The start vertex of each curve of a loop in its order, or None where the curves do
        not join into one loop."""
        n = len(signed)
        starts, ends = [], []
        for c in signed:
            ce = self.curve_ends[abs(c)]
            if len(ce) != 2:
                return None
            starts.append(ce[0] if c > 0 else ce[1])
            ends.append(ce[1] if c > 0 else ce[0])
        if any(ends[i] != starts[(i + 1) % n] for i in range(n)):
            return None
        return starts

    def _ring_block(self, s, signed, diagonals):
        """A block of an opening's ring (core.rings): its corners are the ends of its two
        diagonals, whatever its sides' shape (a box side, an arc of the outline). Records the
        ring's depth (the least distance between box side and outline, which the diagonals'
        length overstates) for the aspect rule."""
        starts = self._loop(signed)
        n = len(signed)
        corners = sorted({k for d in diagonals for k in (d, (d + 1) % n)})
        if starts is None or len(corners) != 4:
            return None
        sides = _sides(signed, corners)
        across = [k for k, side in enumerate(sides)
                  if len(side) == 1 and self.curve_role.get(side[0]) == "ring"]
        if len(across) != 2 or abs(across[0] - across[1]) != 2:
            return None
        vertices = [[starts[(corners[k] + j) % n] for j in range(len(sides[k]))]
                    + [starts[corners[(k + 1) % 4]]] for k in range(4)]
        # of the two sides, the box's is the longer (it stands off the outline all along)
        outline, box = sorted((k for k in range(4) if k not in across),
                              key=lambda k: sum(self.length[c] for c in sides[k]))
        box_line = self._polyline(sides[box], vertices[box])
        outline_line = self._polyline(sides[outline], vertices[outline])
        depth = min(_distance_to_polyline(outline_line, box_line),
                    _distance_to_polyline(box_line, outline_line))
        self.ring_depth[s] = {k: depth for k in across}
        self.ring_sides[s] = (outline, self._shares(box_line, vertices[outline]))
        self.face_rule[s] = "ring"
        return [starts[i] for i in corners], sides

    def _polyline(self, side, vertices):
        """Points along a side's curves, in order from its first vertex to its last."""
        out = []
        for c, start in zip(side, vertices):
            lo, hi = gmsh.model.getParametrizationBounds(1, c)
            pts = np.array(gmsh.model.getValue(1, c, np.linspace(lo[0], hi[0], 17))).reshape(
                -1, 3)
            if np.linalg.norm(pts[0] - self.points[start]) > np.linalg.norm(
                    pts[-1] - self.points[start]):
                pts = pts[::-1]
            out.append(pts if not out else pts[1:])
        return np.vstack(out)

    def _shares(self, box_line, outline_vertices):
        """The part of the box side (or band edge) each curve of the outline side faces, in
        the outline's order: an outline vertex faces its nearest point on the box side, the
        outline's ends the box corners across the diagonals (the first faces the box side's
        last point)."""
        steps = np.linalg.norm(np.diff(box_line, axis=0), axis=1)
        along = np.concatenate([[0.0], np.cumsum(steps)]) / max(steps.sum(), 1e-12)
        inner = []
        for v in outline_vertices[1:-1]:
            k = int(np.argmin(np.linalg.norm(box_line - self.points[v], axis=1)))
            inner.append(1.0 - along[k])
        breaks = np.clip(np.array([0.0] + inner + [1.0]), 0.0, 1.0)
        shares = np.maximum(np.diff(breaks), 1e-6)
        return shares / shares.sum()


def _sides(signed, corners):
    """The 4 sides of a loop of curves `signed` between its `corners` (loop indices), each as
    the list of its curves."""
    n = len(signed)
    return [[abs(signed[(corners[k] + j) % n]) for j in range((corners[(k + 1) % 4]
                                                                 - corners[k]) % n)]
            for k in range(4)]


def _distance_to_polyline(points, line):
    """Least distance from any of `points` (P, 3) to the polyline `line` (L, 3)."""
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.einsum("pls,ls->pl", points[:, None, :] - a[None], ab) / np.maximum(
        np.einsum("ls,ls->l", ab, ab), 1e-24)
    nearest = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]
    return float(np.min(np.linalg.norm(points[:, None, :] - nearest, axis=2)))


def ring_counts(shares, total):
    """`total` segments shared as `shares` (largest remainders, at least 1 each)."""
    want = total * np.asarray(shares)
    counts = np.maximum(1, np.floor(want)).astype(int)
    for k in np.argsort(-(want - counts))[:max(0, total - int(counts.sum()))]:
        counts[k] += 1
    while counts.sum() > total and counts.max() > 1:  # the floors of 1 took too many
        counts[int(np.argmax(np.where(counts > 1, counts - want, -np.inf)))] -= 1
    return counts


def balance_rings(model, mapped, seg):
    """Share each ring block's outline count among its curves (a slot's arc, straight side,
    arc) as the box side they face shares its length (Model._shares): the grid lines then run
    across the ring instead of slanting (a slot's top at 2, 2, 1 segments: corner elements at
    44.6 and 135.4 deg). The outline's curves bound no other meshed face, so nothing else
    changes. The side's total stays: a slot's 110 mm straight side may get 1 segment of a 30
    mm deep ring (edge ratio 0.3), where one more would carry finer spacing up the web."""
    for s, (outline, shares) in model.ring_sides.items():
        sides = mapped.get(s, (None, None))[1]
        if sides is None or len(sides[outline]) < 2:
            continue
        counts = ring_counts(shares, sum(seg[c] for c in sides[outline]))
        for c, count in zip(sides[outline], counts):
            seg[c] = int(count)


def embed_response_points(model, refined):
    """Response points inside a face are internal vertices for OCC but not for Gmsh's mesher:
    embed each in its surface so it becomes a node. Returns the surfaces that hold one."""
    held = set()
    tol = max(refined.tolerance, 1e-6 * model.scale)
    tags = np.array(list(model.points), dtype=np.int64)
    xyz = np.array([model.points[t] for t in tags]).reshape(-1, 3)
    for pid, p in refined.response_points.items():
        d = np.linalg.norm(xyz - p, axis=1)
        k = int(np.argmin(d))
        if d[k] > tol:
            raise MeshingError("response point {} is no vertex of the refined structure".format(
                pid))
        tag = int(tags[k])
        up, _ = gmsh.model.getAdjacencies(0, tag)
        if len(up):
            continue
        for s in model.surfaces:
            lo = np.array(gmsh.model.getBoundingBox(2, int(s)))
            if np.any(p < lo[:3] - tol) or np.any(p > lo[3:] + tol):
                continue
            closest = np.array(gmsh.model.getClosestPoint(2, int(s), list(p))[0])
            if np.linalg.norm(closest - p) <= tol and gmsh.model.isInside(2, int(s), list(p)):
                gmsh.model.mesh.embed(0, [tag], 2, int(s))
                held.add(int(s))
                break
        else:
            raise MeshingError("response point {} lies on no surface".format(pid))
    return held


def loose_ended(model, candidates, target):
    """The candidates whose one pair of opposite sides is made of more curves than their
    length asks for (junctions of webs of other strip heights meeting a strip's ends: a 112.5
    mm end split at 100 mm needs 2 segments, and a mapped grid would carry them along the
    whole strip, doubling its elements), with their sides turned so that pair is (1, 3), when
    their long sides are LOOSE_MIN_RATIO times their ends or more. They keep their long sides'
    counts matched and their nodes aligned, and are meshed free (the free mesher makes the
    transition at the ends). Candidates over-constrained both ways stay as they are."""
    loose = {}
    for s, (corners, sides) in candidates.items():
        over = [len(side) > max(1, round(sum(model.length[c] for c in side)
                                         / min(target(c) for c in side))) for side in sides]
        if (over[0] or over[2]) == (over[1] or over[3]):
            continue
        if over[0] or over[2]:
            corners, sides = corners[1:] + corners[:1], sides[1:] + sides[:1]
        lengths = [sum(model.length[c] for c in side) for side in sides]
        if min(lengths[0], lengths[2]) < LOOSE_MIN_RATIO * max(lengths[1], lengths[3]):
            continue  # not a long strip: mapped whole, 2 across costs little there
        loose[s] = (corners, sides)
    return loose


def _widest(side, seg, length):
    """The curve of a side that takes the next segment: the one of widest spacing; among
    curves of equal spacing (a deck edge's 750 mm bays at 5 segments each), the one nearest
    the side's middle, so that raises land symmetrically whichever corner the side starts at
    and two parallel edges of a chain of strips (a girder's deck and bottom edges) get the same
    counts bay by bay, which its strip lines' nodes can then follow unsheared."""
    spacing = [length[c] / seg[c] for c in side]
    widest = max(spacing)
    ends = np.cumsum([length[c] for c in side])
    middle = 0.5 * ends[-1]
    ties = [k for k, x in enumerate(spacing) if x >= widest * (1.0 - 1e-9)]
    return side[min(ties, key=lambda k: abs(ends[k] - 0.5 * length[side[k]] - middle))]


def solve_segments(model, mapped, target, max_skew=MAX_SKEW, loose=(), reasons=None):
    """Segments per curve: length / target, then raised until opposite sides of every mapped
    face have equal sums and no mapped element is more than MAX_ASPECT times longer than wide.
    Faces in `loose` (see loose_ended) only need their sides 0 and 2 equal. A raise that would
    take a curve under its chain floor (core.sizing: its target over GRADING) is not made: the
    face that asks it stops being mapped, and the counts are solved again without it. So are
    slivers and faces whose constraints cannot be met within the iteration budget. `reasons`,
    when given, receives {face: face rule} for every face that stopped being mapped."""
    length = model.length
    spans = getattr(model, "ring_depth", {})
    reasons = {} if reasons is None else reasons
    size = {int(c): target(int(c)) for c in model.curves}
    floor = {c: sizing.floor_of(target, c) for c in size}
    # a ring block's size is set from its least depth, not its elements' width: its counts
    # round as any curve's (sizing.segment_count's rounding up is for strips)
    rings = {c for s in spans if s in mapped for side in mapped[s][1] for c in side}
    rule = getattr(target, "rule", {})
    start = {c: sizing.segment_count(length[c], size[c], None if c in rings else rule.get(c))
             for c in size}
    active = dict(mapped)
    pairs = {s: ((0, 2),) if s in loose else ((0, 2), (1, 3)) for s in active}
    fine = getattr(target, "fine", min(size.values(), default=1.0))
    for s, (_, sides) in list(active.items()):
        if s not in loose and sizing.is_sliver(length, sides, fine):
            reasons[s] = "sliver"
            del active[s]

    near = sizing.NEIGHBOURHOOD * getattr(target, "coarse", max(size.values(), default=1.0))

    def short(x):
        return length[x] < sizing.SHORT_CURVE * floor[x]

    def raise_(c, across=None, forced=None):
        """One more segment on c, unless that takes it under its floor (counted as the
        initial counts are: the length over the floor, rounded) and the face asking it is
        wider than the neighbourhood (`across`: its width between the two sides). A short
        curve (sizing.SHORT_CURVE floors or less: a narrow face's end) may go under its floor
        down to the finest spacing its face's opposite side holds already (`forced`), but not
        to more than GRADING times it (the grid's rows would vary more than that from end to
        end), where no other mapped face has it on a side (the raise reaches no other face's
        counts) or every one that has is a narrow band that can follow (band_follows)."""
        if seg[c] + 1 > max(1, round(length[c] / floor[c])) and (
                across is None or across >= near) and not (
                forced is not None and short(c) and (len(sides_of[c]) == 1 or band_follows(c))
                and forced * (1.0 - 1e-9) <= length[c] / (seg[c] + 1) <= sizing.GRADING * forced):
            return False
        seg[c] += 1
        return True

    def band_follows(c):
        """Every mapped face with c on a side is narrow that way (that side and the opposite
        one of short curves only) and keeps its aspect with c's new spacing across: the raise
        then carries one more row along a band of strips, never across a panel."""
        spacing = length[c] / (seg[c] + 1)
        for f, k in sides_of[c]:
            sides = active[f][1]
            if not all(short(x) for j in (k, (k + 2) % 4) for x in sides[j]):
                return False
            others = [x for j in ((k + 1) % 4, (k + 3) % 4) for x in sides[j]]
            along = sum(length[x] for x in others) / max(1, sum(seg[x] for x in others))
            if along > MAX_ASPECT * spacing:
                return False
        return True

    for _ in range(6):
        seg = dict(start)
        broken = {}
        sides_of = collections.defaultdict(list)  # curve -> (face, side) of the mapped faces
        for f, (_, sides) in active.items():
            for k, side in enumerate(sides):
                for x in side:
                    sides_of[x].append((f, k))
        for _ in range(400):
            changed = False
            for s, (_, sides) in active.items():
                if s in broken:
                    continue
                for a, b in pairs[s]:
                    na = sum(seg[c] for c in sides[a])
                    nb = sum(seg[c] for c in sides[b])
                    if na != nb:
                        small, big = (sides[a], sides[b]) if na < nb else (sides[b], sides[a])
                        c = _widest(small, seg, length)
                        across = 0.5 * sum(length[x] for j in (a + 1, (a + 3) % 4)
                                           for x in sides[j])
                        if not raise_(c, across, min(length[x] / seg[x] for x in big)):
                            broken[s] = "chain"
                            break
                        changed = True
                if s in loose or s in broken:
                    continue
                lengths = sizing.side_lengths(length, sides, spans.get(s))
                counts = [sum(seg[c] for c in side) for side in sides]
                if s in spans:  # a ring block: its box side is longer than its outline
                    du = max(lengths[0] / counts[0], lengths[2] / counts[2])
                    dv = max(lengths[1] / counts[1], lengths[3] / counts[3])
                else:
                    du = (lengths[0] + lengths[2]) / (counts[0] + counts[2])
                    dv = (lengths[1] + lengths[3]) / (counts[1] + counts[3])
                if du > MAX_ASPECT * dv or dv > MAX_ASPECT * du:
                    pair = (0, 2) if du > dv else (1, 3)
                    longest = [_widest(sides[j], seg, length) for j in pair]
                    # a ring block lies in its opening's neighbourhood (its depth across)
                    if not all(raise_(c, 0.0 if s in spans else None) for c in longest):
                        broken[s] = "chain"
                        continue
                    changed = True
            if not changed:
                break
        for s, (_, sides) in active.items():
            if s in broken:
                continue
            if any(sum(seg[c] for c in sides[a]) != sum(seg[c] for c in sides[b])
                   for a, b in pairs[s]):
                broken[s] = "unmatched"
            elif (s not in loose and s not in spans and max_skew is not None
                  and _skew(sides, seg, length) > max_skew):
                broken[s] = "sheared"
            elif s not in loose and _aspect(sides, seg, length, spans.get(s)) > (
                    MAX_ASPECT * 1.01):
                broken[s] = "aspect"
        if not broken:
            break
        for s, rule in broken.items():
            reasons[s] = rule
            del active[s]
    return seg, active


def fine_zone_sizes(model, boxes, sizes, candidates):
    """Apply the fine-mesh zones (core.zone_boxes) to the sizing: every curve inside a zone's
    box takes the zone's size (curve rule ``zone``); the curves reaching into its transition
    box (not lying on that box's faces, which keep their counts for the faces beyond) are
    graded on the law of Gmsh's Box field (set_zone_field), and the faces they bound, or that
    reach into the zone's box without lying in it (a warped plate the refinement does not
    cut), are meshed free on that field (face rule ``zone transition``) and leave
    `candidates`. Returns {transition curve: (segments, the field's sizes along it)}: a
    curve whose size only grows or only shrinks along it takes a geometric progression
    (zone_boxes.graded_count; its count may still change for parity), one whose size falls
    and rises again (it passes the zone) takes no count and follows the field."""
    if not boxes:
        return {}
    tol = 2.0 * model.refined.tolerance + 1e-6 * model.scale
    band = {}
    for c in (int(c) for c in model.curves):
        bb = gmsh.model.getBoundingBox(1, c)
        lo, hi = bb[:3], bb[3:]
        inside = [box.size for box in boxes if box.contains(lo, hi, tol)]
        if inside:
            sizes.lower(c, zone_boxes.zone_spacing(model.length[c], min(inside)), "zone")
        elif any(box.reaches(lo, hi, tol, outer=True) and not box.on_outer_face(lo, hi, tol)
                 for box in boxes if box.outer != box.inner):
            band[c] = _field_along(c, boxes)
    for s in (int(s) for s in model.surfaces):
        bb = gmsh.model.getBoundingBox(2, s)
        if any(box.reaches(bb[:3], bb[3:], tol, outer=True) for box in boxes):
            model.zoned.add(s)
        if any(abs(c) in band for c in model.surface_curves[s]) or any(
                box.reaches(bb[:3], bb[3:], tol) and not box.contains(bb[:3], bb[3:], tol)
                for box in boxes):
            candidates.pop(s, None)
            model.face_rule[s] = "zone transition"
    return band


FIELD_SAMPLES = 9  # points along a curve where a size law is read (a zone's transition field,
# the grading of rule 6)


def _samples(c, count):
    """`count` points (count, 3) evenly spaced in curve c's parameter, start to end."""
    lo, hi = gmsh.model.getParametrizationBounds(1, c)
    t = np.linspace(lo[0], hi[0], count)
    return np.array(gmsh.model.getValue(1, c, t.tolist())).reshape(-1, 3)


def _holds_opening(s):
    """Whether face s has more than one curve loop (an opening cut in it)."""
    return len(gmsh.model.occ.getCurveLoops(s)[0]) > 1


def _field_along(c, boxes):
    """(segments, field sizes at FIELD_SAMPLES points from start to end) of curve c; the
    sizes None where they do not run one way (see fine_zone_sizes)."""
    xyz = _samples(c, FIELD_SAMPLES)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xyz, axis=0), axis=1))])
    field = zone_boxes.field_size(boxes, xyz)
    return zone_boxes.graded_count(arc, field), field if zone_boxes.one_way(field) else None


def grading_sources(model, seg, mapped, fine, band=()):
    """{curve: spacing} of the curves of free faces (and the curves embedded in them) spaced
    finer than the minimum size over sizing.GRADED_SOURCE: the pieces, arcs and narrow sides
    the free mesh beside them must grade from (rule 6). Zone curves are the zones' own."""
    sources = {}
    for s in (int(s) for s in model.surfaces):
        if s in mapped:
            continue
        for c in list(model.surface_curves[s]) + list(model.embedded[s]):
            c = abs(c)
            spacing = model.length[c] / max(1, seg[c])
            if c not in band and spacing < fine / sizing.GRADED_SOURCE:
                sources[c] = spacing
    return sources


def graded_curves(model, seg, mapped, sources, coarse, band=()):
    """{curve: the grading's sizes at FIELD_SAMPLES points along it} of the straight curves
    that bound no mapped face (so no grid's counts change) and a free face holding an opening,
    where the grading from `sources` asks less than sizing.GRADED_REACH of their spacing:
    their counts in `seg` rise to the grading's integral (never fall), and the faces round
    the opening grade along their boundary too, not only inside. Faces without an opening are
    left to grade inside by themselves: with every free curve graded, corpus seed 1001's
    plating fell from 98.8 to 97.0 at a fifth more elements (docs/SIZING.md section 11)."""
    if not sources:
        return {}
    points = np.vstack([_samples(c, 5) for c in sources])
    sizes_at = np.repeat([sources[c] for c in sources], 5)
    tied = {abs(c) for s in mapped for c in model.surface_curves[s]}
    holed = {int(s) for s in model.surfaces if int(s) not in mapped and _holds_opening(int(s))}
    bounding = _bounding(model)
    free = [c for c in (int(c) for c in model.curves) if c not in sources and c not in tied
            and c not in band and model.straight[c] and c in seg and bounding[c] & holed]
    if not free:
        return {}
    along = sizing.graded_sizes(np.vstack([_samples(c, FIELD_SAMPLES) for c in free]),
                                points, sizes_at, coarse).reshape(len(free), FIELD_SAMPLES)
    out = {}
    for c, sizes_along in zip(free, along):
        if sizes_along.min() < sizing.GRADED_REACH * model.length[c] / max(1, seg[c]):
            arc = np.linspace(0.0, model.length[c], FIELD_SAMPLES)
            seg[c] = max(seg[c], zone_boxes.graded_count(arc, sizes_along))
            out[c] = sizes_along
    return out


def set_zone_field(boxes, coarse):
    """Gmsh's background size field of the fine-mesh zones: for each, a Box field of the
    zone's size inside its box growing linearly to `coarse` over the transition's thickness
    (ZONE_GRADING per element); the smallest of them where they overlap."""
    if not boxes:
        return
    field = gmsh.model.mesh.field
    tags = []
    for box in boxes:
        tag = field.add("Box")
        field.setNumber(tag, "VIn", box.size)
        field.setNumber(tag, "VOut", coarse)
        for k, axis in enumerate("XYZ"):
            field.setNumber(tag, axis + "Min", box.inner[0][k])
            field.setNumber(tag, axis + "Max", box.inner[1][k])
        field.setNumber(tag, "Thickness", box.thickness)
        tags.append(tag)
    if len(tags) > 1:
        smallest = field.add("Min")
        field.setNumbers(smallest, "FieldsList", tags)
        tags = [smallest]
    field.setAsBackgroundMesh(tags[0])


def element_floors(model, candidates, coarse):
    """{plate: the fewest elements the rules allow its faces} (sizing.element_floor; a face of
    4 sides, a mapped candidate, by its side lengths, any other by its area)."""
    floors = collections.Counter()
    for s in (int(s) for s in model.surfaces):
        face = candidates.get(s)
        lengths = None if face is None else sizing.side_lengths(model.length, face[1])
        floors[str(model.surface_plate[s])] += sizing.element_floor(model.area[s], lengths,
                                                                    coarse)
    return {plate: round(n, 1) for plate, n in floors.items()}


def face_rule_counts(model):
    """{rule: faces} over the model, and {plate: {rule: faces}} for the plates with any face
    not mapped: what the report shows of how each face was meshed."""
    total, by_plate = collections.Counter(), collections.defaultdict(collections.Counter)
    for s, rule in model.face_rule.items():
        total[rule] += 1
        by_plate[str(model.surface_plate[s])][rule] += 1
    plates = {p: dict(c) for p, c in by_plate.items() if set(c) != {"mapped"}}
    return {"faces": dict(total), "plates": plates}


def _aspect(sides, seg, length, span=None):
    """Largest element aspect of a mapped grid: each side's own spacing against the spacing
    of the sides it meets (a trapezoid's short side makes thinner elements than the mean)."""
    spacing = [total / sum(seg[c] for c in side)
               for total, side in zip(sizing.side_lengths(length, sides, span), sides)]
    return max(max(spacing[k], spacing[(k + 1) % 4]) / min(spacing[k], spacing[(k + 1) % 4])
               for k in range(4))


def _fractions(side, seg, length):
    """Positions (0..1) of a side's inner nodes, each curve divided uniformly; none for a side
    of one segment (a grid with such sides has nothing to shear)."""
    total = sum(length[c] for c in side)
    out, start = [], 0.0
    for c in side:
        out.extend(start + length[c] * np.arange(seg[c]) / seg[c])
        start += length[c]
    return np.array(out[1:]) / total


def _skew(sides, seg, length):
    """Largest shear angle (degrees) of a mapped grid whose opposite sides place their nodes
    differently (a side made of curves of unequal spacing against a uniform one)."""
    worst = 0.0
    for a, b in ((0, 2), (1, 3)):
        fa = _fractions(sides[a], seg, length)
        fb = 1.0 - _fractions(sides[b], seg, length)[::-1]
        if len(fa) != len(fb) or len(fa) == 0:
            continue
        span, height = span_height(sides, seg, length, a)
        shift = float(np.max(np.abs(fa - fb))) * span
        worst = max(worst, float(np.degrees(np.arctan2(shift, height))))
    return worst


def fix_parity(model, seg, mapped):
    """Make the boundary segment count of every unstructured face even (Blossom then pairs all
    its triangles into quads), by adding one segment to curves along short paths of faces
    that join two odd faces (or an odd face to the model's free boundary). Only curves that
    bound no mapped face are touched, so mapped faces stay consistent."""
    tied = {c for _, sides in mapped.values() for side in sides for c in side}
    free_faces = [int(s) for s in model.surfaces if int(s) not in mapped]
    curve_faces = collections.defaultdict(list)
    for s in free_faces:
        for c in model.surface_curves[s]:
            curve_faces[abs(c)].append(s)
        for c in model.embedded[s]:
            curve_faces[abs(c)].append(s)
    mapped_curves = tied
    for s in mapped:
        for c in model.surface_curves[s]:
            mapped_curves.add(abs(c))

    def parity(s):
        total = sum(seg[abs(c)] for c in model.surface_curves[s])
        total += 2 * sum(seg[abs(c)] for c in model.embedded[s])
        return total % 2

    odd = {s for s in free_faces if parity(s)}
    flips = 0
    while odd:
        start = odd.pop()
        previous = {start: None}
        queue = collections.deque([start])
        found = None
        while queue and found is None:
            s = queue.popleft()
            for c in model.surface_curves[s]:
                c = abs(c)
                if c in mapped_curves:
                    continue
                others = [f for f in curve_faces[c] if f != s]
                if not others:
                    found = (s, c, None)
                    break
                for f in others:
                    if f not in previous:
                        previous[f] = (s, c)
                        if f in odd:
                            found = (f, None, f)
                            break
                        queue.append(f)
                if found:
                    break
        if found is None:
            continue
        end, boundary_curve, partner = found
        if boundary_curve is not None:
            seg[boundary_curve] += 1
            flips += 1
        else:
            odd.discard(partner)
        s = end
        while previous[s] is not None:
            s_prev, c = previous[s]
            seg[c] += 1
            flips += 1
            s = s_prev
    return flips


def surface_score(snapshot, known):
    """Non-conforming elements plus 0.3 per triangle and IRREGULAR_WEIGHT per irregular quad of
    one surface's mesh (lower is better): the indicators lambda, tau and xi of DOMAIN.md,
    weighted towards lambda. `known` holds the
    sorted tags and coordinates of the 1D mesh, which the snapshot's elements also use."""
    return surface_scores({0: snapshot}, known)[0]


def _lookup(inner_tags, tags, known):
    """Where the node `tags` of a snapshot's elements are: (inner?, position among the
    snapshot's inner nodes, position among the 1D mesh's sorted tags `known[0]`), looking up
    only these (not sorting the whole 1D mesh per surface)."""
    if not len(inner_tags):
        zero = np.zeros(len(tags), dtype=np.int64)
        return zero.astype(bool), zero, np.clip(np.searchsorted(known[0], tags), 0,
                                                len(known[0]) - 1)
    order = np.argsort(inner_tags)
    at = order[np.clip(np.searchsorted(inner_tags, tags, sorter=order), 0, len(order) - 1)]
    return (inner_tags[at] == tags, at,
            np.clip(np.searchsorted(known[0], tags), 0, len(known[0]) - 1))


def _corner_points(snapshot, known):
    """The corner coordinates (Q, 4, 3) and (T, 3, 3) of a snapshot's quads and triangles."""
    inner_tags, inner_xyz, quads, tris = snapshot
    tags = np.unique(np.concatenate([quads.ravel(), tris.ravel()]))
    inner, at, on_curve = _lookup(inner_tags, tags, known)
    xyz = np.where(inner[:, None], inner_xyz[at] if len(inner_tags) else 0.0,
                   known[1][on_curve])
    return xyz[np.searchsorted(tags, quads)], xyz[np.searchsorted(tags, tris)]


def surface_scores(shots, known, defects=None):
    """{surface: surface_score} of several snapshots, their elements measured at once; with a
    dict as `defects`, each surface's count of non-conforming elements is put in it too."""
    from . import quality

    surfaces = list(shots)
    if not surfaces:
        return {}
    points = [_corner_points(shots[s], known) for s in surfaces]
    score = np.zeros(len(surfaces))
    bad = np.zeros(len(surfaces))
    for k, (metrics, limit, width, weight) in enumerate((
            (quality.quad_metrics, quality.CS_QUAD_RATIO, 4, 0.0),
            (quality.triangle_metrics, quality.CS_TRIANGLE_RATIO, 3, 0.3))):
        owner = np.concatenate([np.full(len(p[k]), i) for i, p in enumerate(points)])
        if not len(owner):
            continue
        corners = np.concatenate([p[k] for p in points]).reshape(-1, 3)
        angles, lengths, _, _ = metrics(corners, np.arange(len(corners)).reshape(-1, width))
        ratio = lengths.min(axis=1) / np.maximum(lengths.max(axis=1), 1e-300)
        low, high = angles.min(axis=1), angles.max(axis=1)
        good = quality.within_class_limits(low, high, ratio, limit)
        irregular = IRREGULAR_WEIGHT * ~quality.regular_quads(low, high) if width == 4 else 0.0
        score += np.bincount(owner, weights=(~good) + weight + irregular,
                             minlength=len(surfaces))
        bad += np.bincount(owner, weights=~good, minlength=len(surfaces))
    if defects is not None:
        defects.update(zip(surfaces, bad.astype(int).tolist()))
    return dict(zip(surfaces, score.tolist()))


def _element_count(snapshot):
    """The number of elements of a _snapshot."""
    return len(snapshot[2]) + len(snapshot[3])


def _snapshot(s):
    """A surface's mesh as Gmsh holds it now: interior nodes (tags, coordinates) and the
    connectivity (node tags) of its quads and triangles."""
    tags, xyz, _ = gmsh.model.mesh.getNodes(2, s, includeBoundary=False)
    quads = np.zeros((0, 4), dtype=np.int64)
    tris = np.zeros((0, 3), dtype=np.int64)
    for kind, _, nodes in zip(*gmsh.model.mesh.getElements(2, s)):
        if kind == 3:
            quads = np.asarray(nodes, dtype=np.int64).reshape(-1, 4)
        elif kind == 2:
            tris = np.asarray(nodes, dtype=np.int64).reshape(-1, 3)
    return (np.asarray(tags, dtype=np.int64), np.asarray(xyz, dtype=float).reshape(-1, 3),
            quads, tris)


class _Shown:
    """The surfaces Gmsh may mesh now (Mesh.MeshOnlyVisible is set): all hidden at first, then
    only what changes is touched, so a part costs in proportion to its own size."""

    def __init__(self, all_surfaces):
        gmsh.model.setVisibility([(2, s) for s in all_surfaces], 0)
        self.current = []

    def show(self, surfaces):
        if self.current:
            gmsh.model.setVisibility([(2, s) for s in self.current], 0)
        gmsh.model.setVisibility([(2, s) for s in surfaces], 1)
        self.current = list(surfaces)


def _generate_part(surfaces, shown, recombination, optimize, model):
    """Mesh these surfaces with this recombination; a Gmsh failure is narrowed down to the
    first surface that fails alone, so the error names its plate."""
    gmsh.option.setNumber("Mesh.RecombinationAlgorithm", recombination)
    shown.show(surfaces)
    try:
        gmsh.model.mesh.generate(2)
        _optimize(optimize)
    except Exception as exc:  # gmsh raises a bare Exception carrying its last error
        gmsh.model.mesh.clear([(2, s) for s in surfaces])
        for s in surfaces:
            shown.show([s])
            try:
                gmsh.model.mesh.generate(2)
            except Exception as single:  # the same bare Exception, for this surface alone
                raise MeshingError("Gmsh failed on surface {} of plate {}: {}".format(
                    s, model.surface_plate[s], single)) from None
            finally:
                gmsh.model.mesh.clear([(2, s)])
        raise MeshingError("Gmsh failed on the surfaces {}..{} (of plates {}): {}".format(
            surfaces[0], surfaces[-1], ", ".join(sorted({str(model.surface_plate[s])
                                                        for s in surfaces})[:8]), exc)) from None


def mesh_part(part, model, shown, mapped, known, first, other, optimize, explore=()):
    """Snapshots of one part's surfaces, meshed with the 1D mesh as it is; the part's 2D mesh
    is cleared once copied, so Gmsh never holds more than one part (its topological
    optimisation after recombination walks every element of the model once per surface:
    quadratic in the model when the whole is meshed at once). With `other` (a recombination),
    each unstructured surface scoring RETRY_SCORE or more (non-conforming elements, triangles)
    is meshed again with it, and whichever result measured better is kept; the surfaces in
    `explore` that still score that much are also meshed with each of EXPLORED_VARIANTS (their
    meshes are copied onto many congruent faces: see mesh_surfaces).
    Returns ({surface: snapshot}, surfaces meshed again, surfaces that kept another mesh)."""
    _generate_part(part, shown, first, optimize, model)
    done = {s: _snapshot(s) for s in part}
    scores = surface_scores({s: done[s] for s in part if s not in mapped}, known)
    variants = ([(None, other)] if other is not None else []) + list(EXPLORED_VARIANTS)

    def asks(s, variant):
        return scores[s] >= RETRY_SCORE and (variant[0] is None or s in explore
                                             or scores[s] >= EXPLORE_SCORE)

    tried, kept = _opinions(list(scores), variants, asks, model, shown, known, optimize, done,
                            scores)
    gmsh.model.mesh.clear([(2, s) for s in part])
    return done, tried, kept


def _opinions(surfaces, variants, asks, model, shown, known, optimize, done, scores,
              defects=None, judge=None, judged=None):
    """Mesh again, with each (algorithm, recombination) of `variants` in turn (algorithm None:
    the surface's own), those of `surfaces` that `asks(surface, variant)` says still want it,
    and keep for each the mesh that scores least: `done` (snapshots), `scores` and `defects`
    (non-conforming elements) are updated. With `judge`, (faces, snapshots) -> {face:
    (non-conforming elements, score, those less the model's share of its elements)} as
    _relocated_defects gives them, a mesh is kept where the judge's score is lower and its
    third figure is not higher (the model's lambda does not fall); `judged` takes its figures
    of the meshes left in `done`. A variant that fails leaves the meshes standing. Returns
    (meshings, meshes kept)."""
    tried = kept = 0
    default = int(gmsh.option.getNumber("Mesh.Algorithm"))
    judged = {} if judged is None else judged
    for variant in variants:
        algorithm, recombination = variant
        retry = [s for s in surfaces if asks(s, variant)]
        if not retry:
            continue
        gmsh.model.mesh.clear([(2, s) for s in retry])
        for s in retry if algorithm is not None else ():
            gmsh.model.mesh.setAlgorithm(2, s, ALGORITHMS[algorithm])
        try:
            _generate_part(retry, shown, recombination, optimize, model)
        except MeshingError:  # a second opinion that fails leaves the first mesh standing
            continue  # (_generate_part cleared what it had meshed)
        finally:
            for s in retry if algorithm is not None else ():
                gmsh.model.mesh.setAlgorithm(2, s, default)
        tried += len(retry)
        again = {s: _snapshot(s) for s in retry}
        found = {}
        measured = surface_scores(again, known, found)
        if judge is not None:
            judged.update(judge([s for s in retry if s not in judged],
                                {s: done[s] for s in retry if s not in judged}))
            predicted = judge(retry, again)
        for s, score in measured.items():
            if judge is not None:
                better = predicted[s][1] < judged[s][1] and predicted[s][2] <= judged[s][2]
            elif defects is None:
                better = score < scores[s]
            else:
                better = (found[s], score) < (defects[s], scores[s])
            if better:
                done[s], scores[s] = again[s], score
                if defects is not None:
                    defects[s] = found[s]
                if judge is not None:
                    judged[s] = predicted[s]
                kept += 1
        gmsh.model.mesh.clear([(2, s) for s in retry])
    return tried, kept


def own_curves(model, faces, held=()):
    """{face: [curves]}: the curves of each of `faces` that bound no other face and carry no
    rod (an opening's outline in its band, in its deck panel), for faces not in `held`. Their
    counts change nothing beyond the face, so a poor face may try others (outline_opinions)."""
    bounding = _bounding(model)
    out = {}
    for s in faces:
        if s in held:
            continue
        own = sorted({abs(c) for c in model.surface_curves[s]
                      if len(bounding[abs(c)]) == 1 and model.curve_rod.get(abs(c)) is None})
        if own:
            out[s] = own
    return out


class _Outline:
    """The 1D mesh of a face's own curves as Gmsh holds it, and meshes of them at another
    count: nodes spaced evenly in each curve's parameter (arc length on lines and circles),
    the curves' end nodes kept (set_curves puts either in Gmsh)."""

    def __init__(self, curves, least=None):
        self.curves = curves
        self.least = least or {}  # {curve: the fewest segments it may take}
        self.original, self.ends = {}, {}
        for c in curves:
            tags, xyz, t = gmsh.model.mesh.getNodes(1, c, includeBoundary=False)
            lines = _lines(c)
            self.original[c] = (np.asarray(tags, dtype=np.int64), np.reshape(xyz, (-1, 3)),
                                np.asarray(t, dtype=float), list(lines))
            self.ends[c] = _curve_ends(lines)

    def counts(self):
        """{curve: its segments now}."""
        return {c: len(self.original[c][0]) + 1 for c in self.curves}

    def varied(self, added):
        """{curve: count}: `added` segments more in all (fewer where negative), shared as the
        curves share the present count; None where a curve would fall below its least count
        (one segment; an arc, what --opening-segments asks of it)."""
        counts = self.counts()
        total = sum(counts.values())
        want = total + added
        if want < max(4, len(counts)):
            return None
        out = {c: max(1, int(round(n * want / total))) for c, n in counts.items()}
        longest = max(out, key=lambda c: (out[c], -c))
        out[longest] += want - sum(out.values())
        return out if all(n >= self.least.get(c, 1) for c, n in out.items()) else None

    def varied_mesh(self, counts, next_tag):
        """{curve: (node tags, xyz, parameters, line connectivity)} of the curves at `counts`,
        their nodes spaced evenly in the curve's parameter and tagged from `next_tag` (a
        [node] list, advanced); set_curves puts it in Gmsh."""
        out = {}
        for c in self.curves:
            lo, hi = gmsh.model.getParametrizationBounds(1, c)
            n = counts[c]
            t = lo[0] + (hi[0] - lo[0]) * np.arange(1, n) / n
            xyz = np.array(gmsh.model.getValue(1, c, t.tolist())).reshape(-1, 3)
            tags = np.arange(next_tag[0], next_tag[0] + n - 1, dtype=np.int64)
            next_tag[0] += n - 1
            out[c] = (tags, xyz, t, _chain(self.ends[c], tags))
        return out


def _chain(ends, tags):
    """The line connectivity from ends[0] through the nodes `tags` to ends[1]."""
    chain = [ends[0]] + [int(x) for x in tags] + [ends[1]]
    return [x for pair in zip(chain[:-1], chain[1:]) for x in pair]


def _lines(c):
    """The node pairs of curve `c`'s line elements, flat; Gmsh lays them in order along it,
    so the first and last are the nodes at its start and end."""
    return gmsh.model.mesh.getElements(1, c)[2][0]


def _curve_ends(lines):
    """(start node, end node) of a curve from its _lines."""
    return int(lines[0]), int(lines[-1])


def set_curves(meshes):
    """Replace the 1D mesh of curves: {curve: (node tags, xyz, parameters, line
    connectivity)}, their surfaces' meshes cleared: all cleared in one call, then all nodes,
    then all lines (a line's nodes must exist, and a curve's end nodes may be another's).
    Each addElementsByType call still costs about 2.8 ms on the 2,000-plate corpus model,
    batched or not: Gmsh rebuilds its table of nodes on every call."""
    if not meshes:
        return
    gmsh.model.mesh.clear([(1, c) for c in meshes])
    for c, (tags, xyz, t, _) in meshes.items():
        if len(tags):
            gmsh.model.mesh.addNodes(1, c, [int(x) for x in tags],
                                     np.asarray(xyz, dtype=float).ravel().tolist(),
                                     np.asarray(t, dtype=float).tolist())
    for c, (_, _, _, lines) in meshes.items():
        gmsh.model.mesh.addElementsByType(c, 1, [], [int(x) for x in lines])


PREDICTION_SWEEPS = 4  # of relocation, when it only judges a face's meshes
OUTLINE_VARIANTS = (-2, 2, 4)  # segments added to a poor face's own curves (an opening's
# outline), tried in turn after POOR_VARIANTS: an even number keeps the face's boundary parity


def _known_now():
    """The sorted tags and coordinates of the nodes Gmsh holds now (its 1D mesh)."""
    tags, xyz, _ = gmsh.model.mesh.getNodes()
    order = np.argsort(tags)
    return (np.asarray(tags, dtype=np.int64)[order],
            np.asarray(xyz, dtype=float).reshape(-1, 3)[order])


def _relocated_defects(faces, shots, model, relocation, share=0.0):
    """{face: (non-conforming elements, score, those less `share` of its elements)} of
    `shots` (snapshots on the 1D mesh Gmsh holds now) once relocated, each face as alone, its
    own curves sliding and the rest held: what node relocation will make of them, which the
    meshes as made do not tell (a mesh with fewer non-conforming elements may relocate
    worse). `relocation`: (degenerate, regularity) of MeshOptions, or None to measure the
    meshes as made. With `share` the model's share of non-conforming elements, the lower
    third figure is the mesh that raises the model's lambda (a coarser outline with one fewer
    non-conforming element but a fifth fewer elements lowers it). Gmsh may still hold the 2D
    nodes of the meshes being judged: a snapshot's own inner nodes come first (_lookup)."""
    known = _known_now()
    planar = [s for s in faces if gmsh.model.getType(2, s) == "Plane"]  # as relocate_nodes
    if relocation is not None and planar:
        slides, _ = _slides(model, planar, alone=True)
        moved, slid, _ = _relocated(planar, shots, known, slides, relocation[0], (),
                                    relocation[1], PREDICTION_SWEEPS)
        shots = {s: (shots[s][0], moved.get(s, shots[s][1]), shots[s][2], shots[s][3])
                 for s in faces}
        if len(slid[0]):
            at = np.searchsorted(known[0], slid[0])
            known = (known[0], known[1].copy())
            known[1][at] = slid[1]
    found = {}
    scores = surface_scores(shots, known, found)
    return {s: (found[s], scores[s], found[s] - share * _element_count(shots[s]))
            for s in faces}


def _least_count(model, c, opening_segments):
    """The fewest segments curve `c` may take: one, or on an arc the count rule 3 of
    core.sizing gives it at `opening_segments` per full circle (a 240 mm hole in 6 at least,
    never a square of 4 chords)."""
    if model.straight[c]:
        return 1
    return sizing.segment_count(model.length[c], 2.0 * np.pi * model.radius(c) / opening_segments)


def outline_opinions(faces, own, model, shown, optimize, recombination, done, asks, next_tag,
                     relocation=None, share=0.0, opening_segments=6, judged=None):
    """The faces of `faces` that `asks` says are still poor, hold an opening and have own
    curves (own_curves) meshed again with each of OUTLINE_VARIANTS segments more on those
    curves (103 of the 107 meshes so kept on the corpus CI seeds were of faces with an
    opening, when every poor face was tried). `done` takes, face by face, the mesh with the
    fewest non-conforming elements once relocated (the score breaks ties) where it also
    raises the model's lambda (_relocated_defects with `share`, the model's share of them);
    its new curve nodes are among its snapshot's inner nodes. `next_tag`: [the tag the
    curves' new nodes are numbered from], advanced. Returns
    ({face: {curve: (node tags, xyz, parameters)}} of the kept meshes, meshings, meshes
    kept); Gmsh's 1D mesh is as it was on return (the variants follow one another on it, and
    the original comes back once). `judged`: _relocated_defects' figures of meshes in `done`
    already judged (by _opinions), which are not judged again."""
    tried = kept = 0
    outlines = {s: _Outline(own[s], {c: _least_count(model, c, opening_segments) for c in own[s]})
                for s in faces
                if s in own and asks(s) and _holds_opening(s)}
    if not outlines:
        return {}, 0, 0
    replaced = {}
    renumber = gmsh.option.getNumber("Mesh.Renumber")
    judged = judged or {}
    best = {s: judged[s] for s in outlines if s in judged}
    best.update(_relocated_defects([s for s in outlines if s not in best],
                                   {s: done[s] for s in outlines if s not in best}, model,
                                   relocation, share))
    try:
        for added in OUTLINE_VARIANTS:
            retry, made = [], {}
            for s, outline in outlines.items():
                counts = outline.varied(added)
                if counts is not None:  # tags new in each variant: a face left out of this
                    made[s] = outline.varied_mesh(counts, next_tag)  # one keeps the last
                    retry.append(s)
            if not retry:
                continue
            gmsh.model.mesh.clear([(2, s) for s in retry])
            set_curves({c: m for s in retry for c, m in made[s].items()})
            try:  # Gmsh renumbers every node after a generate call, in entity order: the
                # curves' new nodes would shift the tags of every curve after them
                gmsh.option.setNumber("Mesh.Renumber", 0)
                _generate_part(retry, shown, recombination, optimize, model)
            except MeshingError:  # leaves the meshes standing, as _opinions does
                continue
            finally:
                gmsh.option.setNumber("Mesh.Renumber", renumber)
            tried += len(retry)
            shots = {s: _snapshot(s) for s in retry}
            gmsh.model.mesh.clear([(2, s) for s in retry])
            measured = _relocated_defects(retry, shots, model, relocation, share)
            for s in retry:
                if measured[s][:2] < best[s][:2] and measured[s][2] <= best[s][2]:
                    inner, xyz, quads, tris = shots[s]
                    done[s] = (np.concatenate([inner] + [made[s][c][0] for c in own[s]]),
                               np.vstack([xyz] + [made[s][c][1] for c in own[s]]), quads, tris)
                    best[s] = measured[s]
                    replaced[s] = made[s]
                    kept += 1
    finally:
        gmsh.model.mesh.clear([(2, s) for s in outlines])
        set_curves({c: m for outline in outlines.values() for c, m in outline.original.items()})
    return replaced, tried, kept


def _renumbered(conn, old, new):
    """`conn` with the node tags `old` replaced by `new` (same order)."""
    order = np.argsort(old)
    return retagged(conn, old[order], new[order])


def replay_outlines(snapshots, replaced):
    """Put the own curves' meshes that outline_opinions kept into this Gmsh model, with tags
    new here (each process counted its own from the same start), and point the snapshots'
    elements at them: the 1D mesh the later steps read (relocation, extraction) then holds
    them. No generate call may follow (it would renumber them). Returns how many curves were
    replaced."""
    node_tag = 1 + max([int(gmsh.model.mesh.getMaxNodeTag())] + [  # above the snapshots'
        int(shot[0].max()) for shot in snapshots.values() if len(shot[0])])  # inner nodes too
    count = 0
    meshes = {}
    for s, curves in replaced.items():
        inner, xyz, quads, tris = snapshots[s]
        old = np.concatenate([c[0] for c in curves.values()])
        new = np.arange(node_tag, node_tag + len(old), dtype=np.int64)
        at = 0
        for c, (tags, points, t, _) in curves.items():
            meshes[c] = (new[at:at + len(tags)], points, t,
                         _chain(_curve_ends(_lines(c)), new[at:at + len(tags)]))
            at += len(tags)
            count += 1
        node_tag += len(old)
        keep = ~np.isin(inner, old)
        snapshots[s] = (inner[keep], xyz[keep], _renumbered(quads, old, new),
                        _renumbered(tris, old, new))
    set_curves(meshes)
    return count


def _poor(defects, snapshot):
    """Whether a face with `defects` non-conforming elements in its mesh `snapshot` is poor."""
    return defects > 0 and defects >= POOR_SHARE * _element_count(snapshot)


def poor_opinions(snapshots, faces, model, shown, known, optimize, workers, recombination=1,
                  own=None, relocation=None, opening_segments=6):
    """The poor faces among `faces` (_poor: POOR_SHARE of their elements non-conforming, a free
    face round an opening in a narrow band) meshed again with each of POOR_VARIANTS, then those
    with own curves (`own`, own_curves: an opening's outline) with other counts on them
    (outline_opinions, with `recombination`), in one pass over the whole model after its
    parts, on `workers` processes (done part by part, the 2,000-plate corpus model took 71
    generate calls). Each mesh is judged as node relocation (`relocation`) will leave it
    (_relocated_defects): `snapshots` takes, face by face, the one of lower score so judged
    where the model's lambda does not fall, and this Gmsh model the own curves' meshes kept
    (replay_outlines). Returns (poor faces, meshings, meshes kept, curves replaced)."""
    defects = {}
    scores = surface_scores({s: snapshots[s] for s in faces}, known, defects)

    def asks(s, variant=None):
        return _poor(defects[s], snapshots[s])

    poor = sorted(s for s in faces if asks(s))
    if not poor or not POOR_VARIANTS:
        return 0, 0, 0, 0
    shares = [share for share in _deal(poor, {s: _element_count(snapshots[s]) for s in poor},
                                       workers) if share]
    own = own or {}
    share = sum(defects.values()) / max(1, sum(_element_count(x) for x in snapshots.values()))
    next_tag = [int(gmsh.model.mesh.getMaxNodeTag()) + 1]

    def judge(faces, shots):
        return _relocated_defects(faces, shots, model, relocation, share)

    def work(k):
        done = {s: snapshots[s] for s in shares[k]}
        judged = {}
        tried, kept = _opinions(shares[k], POOR_VARIANTS, asks, model, shown, known, optimize,
                                done, scores, defects, judge, judged)

        def still_poor(s):  # after POOR_VARIANTS, on the mesh that won there
            return _poor(defects[s], done[s])

        replaced, more, better = outline_opinions(shares[k], own, model, shown, optimize,
                                                  recombination, done, still_poor, next_tag,
                                                  relocation, share, opening_segments, judged)
        return {s: done[s] for s in shares[k]}, tried + more, kept + better, replaced

    results, _ = forked.run_tasks(work, workers=len(shares),
                                  shares=[[k] for k in range(len(shares))])
    tried = kept = 0
    replaced = {}
    for k in range(len(shares)):
        snapshots.update(results[k][0])
        tried += results[k][1]
        kept += results[k][2]
        replaced.update(results[k][3])
    return len(poor), tried, kept, replay_outlines(snapshots, replaced) if replaced else 0


MAPPED_TIME = 0.02  # meshing time of a mapped element, in free elements (a free face's count
# estimated from its boundary spacing) ...
EXPLORE_TIME = 8.0  # ... and of an element of a face in `explore` (measured on the 130k sample:
# 2.6e-5 s a mapped element, 2e-4 to 1.2e-3 s a free one, 4.5e-3 s one meshed 4 ways around an
# opening). Dealing the parts by it: workers 1.8 / 4.0 s -> 3.0 / 3.1 s, the same mesh
RETRY_SCORE = 1.5  # a face scoring less (one non-conforming element and a triangle at most)
# is not meshed again: on G1, G2, W1 and the sample at 8k and 32k no such second meshing ever
# won (same meshes; G1 114 -> 83 second meshings)
EXPLORED_VARIANTS = (("frontal", 1),)  # (algorithm, recombination: Blossom) tried as well
# on the meshed members of classes of EXPLORE_CLASS or more congruent faces (their mesh is
# copied many times) and on faces still scoring EXPLORE_SCORE. Frontal alone does what Frontal
# and Delaunay did (W1 lambda 97.84 against 97.92, G1 98.63 both, the sample 80.0 against 79.8,
# corpus seeds 0 and 17 within 0.5) at half the meshings
POOR_VARIANTS = (("meshadapt", 1), ("meshadapt", 0), ("delaunay", 1))  # tried in turn on
# the poor faces after every part is meshed (poor_opinions): recombination 1 Blossom, 0 simple
POOR_SHARE = 0.05  # of a free face's elements non-conforming make it poor (poor_opinions): from
# session 11 to 15 also 6 of them at least (POOR_DEFECTS), since the meshes as made gained
# little below that; judged relocated, faces with 1 to 5 gain too (docs/SIZING.md)
EXPLORE_CLASS = 8
EXPLORE_SCORE = 6.0  # a free face scoring this much after both recombinations (six
# non-conforming elements, or triangles and irregular quads to match) is meshed with
# EXPLORED_VARIANTS too, whatever its class
IRREGULAR_WEIGHT = 0.1  # score of a quad with an angle outside 80-100 deg: among meshes of
# equal conformity, the more regular wins


def partition(model, mapped, seg, workers, surfaces=None, explore=(), part_elements=None):
    """Parts of the surfaces of about part_elements estimated elements each (a mapped grid's
    count is known and costs little; a face in `explore` is meshed more often), at least one per
    worker, and each worker's share of them (largest estimated time first, each to the least
    loaded worker: a free face's time from its boundary spacing, see MAPPED_TIME). Returns
    (parts, shares): a share is a list of part indices; the shares do not depend on timing, so
    neither does the mesh."""
    part_elements = part_elements or PART_ELEMENTS
    surfaces = [int(s) for s in (model.surfaces if surfaces is None else surfaces)]
    coarse = max(model.refined.max_size, 1e-9)
    work, time_ = [], []  # estimated elements (to cut parts) and meshing time (to deal them)
    for s in surfaces:
        if s in mapped:
            sides = mapped[s][1]
            elements = sum(seg[c] for c in sides[0]) * sum(seg[c] for c in sides[1])
            work.append(0.1 * elements)
            time_.append(MAPPED_TIME * elements)
        else:
            work.append(max(model.area[s] / coarse ** 2, 1.0)
                        * (1 + len(EXPLORED_VARIANTS) * (s in explore)))
            curves = [abs(c) for c in model.surface_curves[s]]
            spacing = sum(model.length[c] for c in curves) / max(sum(seg[c] for c in curves), 1)
            time_.append(max(model.area[s] / max(spacing, 1e-9) ** 2, 1.0)
                         * (EXPLORE_TIME if s in explore else 1.0))
    if not surfaces:
        return [], [[] for _ in range(workers)]
    cumulative = np.cumsum(work)
    count = max(workers, int(np.ceil(cumulative[-1] / part_elements)))
    cut = np.searchsorted(cumulative, cumulative[-1] * np.arange(1, count) / count)
    bounds = [0] + [int(c) + 1 for c in cut] + [len(surfaces)]
    parts, cost = [], []
    for a, b in zip(bounds[:-1], bounds[1:]):
        if b > a:
            parts.append(surfaces[a:b])
            cost.append(float(sum(time_[a:b])))
    return parts, _deal(range(len(parts)), dict(enumerate(cost)), workers)


def _deal(items, cost, workers):
    """One list of `items` per worker: the costliest first, each to the least loaded worker
    (ties by item, then worker), so the shares do not depend on timing."""
    shares, load = [[] for _ in range(max(1, workers))], [0.0] * max(1, workers)
    for item in sorted(items, key=lambda item: (-cost[item], item)):
        w = min(range(len(shares)), key=lambda w: (load[w], w))
        shares[w].append(item)
        load[w] += cost[item]
    return shares


def mesh_surfaces(model, mapped, seg, options, recombination, say=None):
    """The 2D mesh of every surface, as snapshots: the 1D mesh first (every curve's count is
    prescribed), then the parts of the surfaces, on `options.processes` cores at once (forked
    copies where the platform allows: they share the 1D mesh made before the fork, so the
    parts conform; a copy that dies has its parts meshed here). Returns ({surface: snapshot},
    info)."""
    gmsh.option.setNumber("Mesh.MeshOnlyVisible", 1)
    known = _known_now()
    other = None
    if options.recombination_fallback and recombination in (0, 1):
        other = 1 - recombination
    workers = forked.default_workers(max(1, int(options.processes)))
    groups = congruent_classes(model, mapped) if options.reuse_congruent else []
    copied = {m.face for group in groups for m in group[CONGRUENT_CANDIDATES:]}
    explore = {m.face for group in groups if len(group) >= EXPLORE_CLASS
               for m in group[:CONGRUENT_CANDIDATES]}
    shown = _Shown([int(s) for s in model.surfaces])
    grids = [int(s) for s in model.surfaces if int(s) in mapped and int(s) not in copied]
    first, t_grids = {}, time.perf_counter()
    if grids:  # every mapped grid in one generate(2): a call costs Gmsh's work on the whole
        # model, whatever it meshes (130k: 0.58 s in one call against 8.0 s over 28 parts)
        _generate_part(grids, shown, recombination, options.optimize, model)
        first = {s: _snapshot(s) for s in grids}
        gmsh.model.mesh.clear([(2, s) for s in grids])
    t_grids = time.perf_counter() - t_grids
    parts, shares = partition(model, mapped, seg, workers,
                              [int(s) for s in model.surfaces
                               if int(s) not in copied and int(s) not in first], explore)
    say = say or (lambda fraction, message: None)
    done = []

    def on_done(k, by):
        done.append(k)
        say(len(done) / max(len(parts), 1), "part {} of {} meshed{}: {} faces of plates {}"
            .format(len(done), len(parts), "" if by is None else " by process {}".format(by),
                    len(parts[k]), _plate_list(model, parts[k])))

    results, failed = forked.run_tasks(
        lambda k: mesh_part(parts[k], model, shown, mapped, known, recombination, other,
                            options.optimize, explore), workers=workers, on_done=on_done,
        shares=shares)
    snapshots, tried, kept = dict(first), 0, 0
    for k in range(len(parts)):
        snapshots.update(results[k][0])
        tried += results[k][1]
        kept += results[k][2]
    t_poor, poor = time.perf_counter(), (0, 0, 0, 0)
    if options.poor_faces:
        free = [s for s in snapshots if s not in mapped]
        poor = poor_opinions(snapshots, free, model, shown, known, options.optimize, workers,
                             recombination, own_curves(model, free, {
                                 m.face for group in groups for m in group}),
                             ((options.degenerate_angle, options.degenerate_ratio),
                              options.regularity_pass) if options.node_relocation else None,
                             options.opening_segments)
    if poor[3]:  # own curves meshed anew: the 1D mesh the copies and relocation read
        known = _known_now()
    t_poor = time.perf_counter() - t_poor
    if poor[0]:
        say(1.0, "{} poor faces meshed again, {} better".format(poor[0], poor[2]))
    copies = 0
    for group in groups:
        meshed = group[:CONGRUENT_CANDIDATES]
        scores = surface_scores({m.face: snapshots[m.face] for m in meshed}, known)
        best = min(meshed, key=lambda m: scores[m.face])
        for member in group:
            if member is not best:
                snapshots[member.face] = congruent.Copy(best, member).snapshot(
                    snapshots[best.face])
                copies += 1
    t_relocated, relocated = time.perf_counter(), 0
    if options.node_relocation:
        relocated = relocate_nodes(model, snapshots, [s for s in snapshots if s not in mapped],
                                   known, workers,
                                   (options.degenerate_angle, options.degenerate_ratio),
                                   [s for s in snapshots if s in mapped], options.regularity_pass)
    t_relocated = time.perf_counter() - t_relocated
    if relocated:
        say(1.0, "{} node moves toward the class limits{} in {:.2f} s".format(
            relocated, " and regular quads" if options.regularity_pass else "", t_relocated))
    gmsh.option.setNumber("Mesh.MeshOnlyVisible", 0)
    gmsh.model.setVisibility(gmsh.model.getEntities(2), 1)
    return snapshots, {"processes": workers, "mapped_at_once": len(first),
                       "time_mapped_at_once": t_grids, "parts": len(parts), "tried": tried,
                       "kept": kept, "poor_faces": poor[0], "poor_tried": poor[1],
                       "poor_kept": poor[2], "poor_outlines": poor[3], "time_poor": t_poor,
                       "failed_processes": failed,
                       "congruent_classes": len(groups),
                       "congruent_copies": copies, "congruent_not_meshed": len(copied),
                       "relocated_nodes": relocated, "time_relocation": t_relocated}


def relocate_nodes(model, snapshots, surfaces, known, workers=1, degenerate=None, fixed=(),
                   regularity=True):
    """Move the inner nodes of the planar ones of `surfaces` toward the class limits
    (core.relocation), and the nodes of the curves that they and the planar `fixed` faces (the
    mapped grids: their inner nodes stay) alone bound along those curves (_slides), on
    `workers` processes: each takes whole groups of faces joined by such curves, so no node
    moves in two shares and the shares give what one process would. Each snapshot's inner
    coordinates are replaced and the slid nodes set in Gmsh. `known`: the 1D mesh's sorted tags
    and coordinates; `degenerate`: the (angle, ratio) below which a triangle is degenerate,
    never to be made (MeshOptions'); `regularity`: the pass toward regular quads after
    (core.relocation.relocate). Returns the moves made."""
    chosen = [s for s in surfaces if gmsh.model.getType(2, s) == "Plane"]
    fixed = [s for s in fixed if gmsh.model.getType(2, s) == "Plane"]
    slides, groups = _slides(model, [s for s in chosen if len(snapshots[s][0])],
                             fixed + [s for s in chosen if not len(snapshots[s][0])])
    if not groups:  # no face with an inner node, no curve whose nodes may slide
        return 0
    cost = {g: sum(_element_count(snapshots[s]) for s in groups[g]) for g in groups}
    shares = [sorted(s for g in share for s in groups[g])
              for share in _deal(sorted(groups), cost, workers) if share]
    fixed = set(fixed)
    results, _ = forked.run_tasks(lambda k: _relocated(shares[k], snapshots, known, slides,
                                                       degenerate, fixed, regularity),
                                  workers=len(shares), shares=[[k] for k in range(len(shares))])
    moves = 0
    for k in range(len(shares)):
        moved, slid, count = results[k]
        for s, xyz in moved.items():
            tags, _, quads, tris = snapshots[s]
            snapshots[s] = (tags, xyz, quads, tris)
        for tag, xyz, t in zip(*slid):
            gmsh.model.mesh.setNode(int(tag), xyz.tolist(), [float(t)])
        moves += count
    return moves


SLIDE_STEPS = (0.125, 0.25, 0.375)  # of the gap to either neighbour along the curve: two
# neighbours moving toward each other at once keep a quarter of it between them


def _bounding(model):
    """{curve: the faces it bounds}."""
    bounding = collections.defaultdict(set)
    for s in model.surfaces:
        for c in model.surface_curves[int(s)]:
            bounding[abs(c)].add(int(s))
    return bounding


def _slides(model, faces, fixed=(), alone=False):
    """Where the inner nodes of the curves that only `faces` and `fixed` bound may slide along
    them, SLIDE_STEPS of the way toward either neighbour: curves of one face (an opening's
    outline, a free edge) or of two (a strip line, a seam of two plates in one plane, a
    stiffener's line: its beam nodes stay on it), not embedded. Returns ({face: (tags (S,),
    places (S, K, 3), parameters (S, K))}, {group: its faces}): a curve of two faces is its
    first face's, and the faces so joined form one group (relocated in one share, as one
    mesh); a `fixed` face joins a group only through such a curve. `alone`: the curves of one
    face only, so that each face slides as it would alone (what _relocated_defects judges)."""
    bounding = _bounding(model)
    embedded = {abs(c) for s in model.surfaces for c in model.embedded[int(s)]}
    chosen = set(faces) | set(fixed)
    group = {s: s for s in chosen}

    def root(s):
        while group[s] != s:
            group[s] = group[group[s]]
            s = group[s]
        return s

    slides = {}
    for s in sorted(chosen):
        tags_, places, params = [], [], []
        for c in sorted({abs(c) for c in model.surface_curves[s]}):
            owners = bounding[c]
            if (len(owners) > (1 if alone else 2) or not owners <= chosen or min(owners) != s
                    or c in embedded):
                continue
            tags, _, t = gmsh.model.mesh.getNodes(1, c, includeBoundary=False)
            if not len(tags):
                continue
            for other in owners:
                group[root(other)] = root(s)
            order = np.argsort(t)
            tags, t = np.asarray(tags, dtype=np.int64)[order], np.asarray(t, dtype=float)[order]
            lo, hi = gmsh.model.getParametrizationBounds(1, c)
            before = np.concatenate([[lo[0]], t[:-1]])
            after = np.concatenate([t[1:], [hi[0]]])
            at = np.column_stack([t + f * (after - t) for f in SLIDE_STEPS]
                                 + [t - f * (t - before) for f in SLIDE_STEPS])
            xyz = np.asarray(gmsh.model.getValue(1, c, at.ravel().tolist()), dtype=float)
            tags_.append(tags)
            places.append(xyz.reshape(len(t), at.shape[1], 3))
            params.append(at)
        if tags_:
            slides[s] = (np.concatenate(tags_), np.vstack(places), np.vstack(params))
    groups = collections.defaultdict(list)
    for s in sorted(chosen):
        groups[root(s)].append(s)
    faces = set(faces)
    return slides, {g: members for g, members in groups.items()
                    if any(s in faces or s in slides for s in members)}


def _relocated(surfaces, snapshots, known, slides, degenerate=None, fixed=(), regularity=True,
               sweeps=relocation.RELOCATION_SWEEPS):
    """({surface: its inner nodes' new coordinates}, (tags, coordinates, parameters) of the
    curve nodes that slid, moves) of core.relocation on these surfaces'
    snapshots at once (their elements on the 1D mesh's nodes and their own; `slides`: see
    _slides)."""
    coordinates, blocks, starts, ranks = [known[1]], [], [], [known[0]]
    start = len(known[0])
    for s in surfaces:
        tags, inner_xyz, quads, tris = snapshots[s]

        def index(conn, tags=tags, start=start):
            inner, at, on_curve = _lookup(tags, conn.ravel(), known)
            return np.where(inner, start + at, on_curve).reshape(conn.shape)

        blocks.append(np.vstack([index(quads), np.column_stack(
            [index(tris), np.full(len(tris), -1, dtype=np.int64)])]))
        coordinates.append(inner_xyz)
        ranks.append(tags)
        starts.append(start)
        start += len(tags)
    points = np.vstack(coordinates)
    movable = np.zeros(len(points), dtype=bool)
    for s, first in zip(surfaces, starts):
        movable[first:first + len(snapshots[s][0])] = s not in fixed
    own = [slides[s] for s in surfaces if s in slides]
    slide_tags = np.concatenate([o[0] for o in own]) if own else np.zeros(0, dtype=np.int64)
    slide_nodes = np.searchsorted(known[0], slide_tags)
    movable[slide_nodes] = True
    places = np.vstack([o[1] for o in own]) if own else np.zeros((0, 1, 3))
    moved, moves = relocation.relocate(
        points, np.vstack(blocks), movable, IRREGULAR_WEIGHT, rank=np.concatenate(ranks),
        slides=(slide_nodes, places), degenerate=degenerate, regularity=regularity,
        sweeps=sweeps)
    slid = (slide_tags[:0], np.zeros((0, 3)), np.zeros(0))
    if own:
        params = np.vstack([o[2] for o in own])
        went = np.flatnonzero(np.any(moved[slide_nodes] != points[slide_nodes], axis=1))
        took = np.argmin(np.linalg.norm(places[went] - moved[slide_nodes[went]][:, None], axis=2),
                         axis=1)  # the place each took, for its parameter on the curve
        slid = (slide_tags[went], moved[slide_nodes[went]], params[went, took])
    return {s: moved[first:first + len(snapshots[s][0])]
            for s, first in zip(surfaces, starts) if s not in fixed}, slid, moves


CONGRUENT_CANDIDATES = 3  # members of a class of congruent faces meshed; the best is copied


def congruent_classes(model, mapped):
    """Classes (lists of congruent.Member) of the free plane faces (outside fine-mesh zones)
    whose boundary nodes, and the nodes of their embedded curves and points (told apart), are
    each other's moved rigidly: the first CONGRUENT_CANDIDATES members are meshed, the best of
    those meshes (surface_score) is moved onto all the others."""
    faces = {}
    for s in (int(s) for s in model.surfaces):
        if s in mapped or s in model.zoned or gmsh.model.getType(2, s) != "Plane":
            continue
        tags, xyz, _ = gmsh.model.mesh.getNodes(2, s, includeBoundary=True)
        tags, xyz, held = [tags], [xyz], [np.zeros(len(tags), dtype=bool)]
        for dim, tag in gmsh.model.mesh.getEmbedded(2, s):
            more_tags, more_xyz, _ = gmsh.model.mesh.getNodes(dim, tag, includeBoundary=True)
            tags.append(more_tags)
            xyz.append(more_xyz)
            held.append(np.ones(len(more_tags), dtype=bool))
        tags, first = np.unique(np.concatenate(tags).astype(np.int64), return_index=True)
        faces[s] = (tags, np.concatenate(xyz).reshape(-1, 3)[first],
                    np.concatenate(held)[first])
    return congruent.classes(faces, model.scale)


def _plate_list(model, surfaces, most=6):
    """The plates of these surfaces, for a progress line: 'a, b, c (and 4 more)'."""
    plates = sorted({str(model.surface_plate[s]) for s in surfaces})
    more = " (and {} more)".format(len(plates) - most) if len(plates) > most else ""
    return ", ".join(plates[:most]) + more


def _optimize(optimize):
    if optimize not in ("none", "", None):
        gmsh.model.mesh.optimize({"laplace2d": "Laplace2D", "relocate2d": "Relocate2D"}
                                 .get(optimize, optimize))


def _elements(dim, tag, kind):
    types, tags, nodes = gmsh.model.mesh.getElements(dim, tag)
    width = {1: 2, 2: 3, 3: 4}[kind]
    for t, et, nt in zip(types, tags, nodes):
        if t == kind:
            return np.asarray(et, dtype=np.int64), np.asarray(nt, dtype=np.int64).reshape(-1,
                                                                                         width)
    return np.zeros(0, dtype=np.int64), np.zeros((0, width), dtype=np.int64)


def mesh_structure(refined, options, progress=None, preloaded=None):
    """Mesh the refined structure; returns (ShellMesh, info dict with the choices and timings).

    With ``options.refinement_sequence`` (size factors, e.g. (0.9, 0.8)) the structure is meshed
    again at each factor times the sizes, every curve's count solved anew (the refinements are
    boundary-controlled), and the mesh kept is the one with the highest share of regular quads
    (xi) within REFINEMENT_XI_MARGIN points of the best, the fewest nodes among those; a mesh
    failing a conformity check is never kept. ``preloaded``: the BREP text preload() read into
    the current Gmsh model; used instead of reading refined.brep again when it is the same.

    Gmsh is finalized afterwards when this call initialized it (its options would otherwise
    stay set for whatever uses Gmsh next in this process); a session the caller opened is
    only cleared, the mesher's options left in it."""
    owned = not gmsh.isInitialized()
    try:
        return _mesh_structure(refined, options, progress, preloaded)
    finally:
        if owned and gmsh.isInitialized():
            gmsh.finalize()
        elif gmsh.isInitialized():
            gmsh.clear()


def _mesh_structure(refined, options, progress, preloaded):
    say = progress or (lambda fraction, message: None)
    info = {"algorithm": options.algorithm, "recombination": options.recombination,
            "transfinite": options.transfinite, "smoothing": options.smoothing,
            "min_size": refined.min_size, "max_size": refined.max_size}
    t0 = time.perf_counter()
    recombination = _check_choices(options)
    factors = [1.0] + [float(f) for f in options.refinement_sequence or () if float(f) != 1.0]
    tried = []
    t_mesh = None
    for k, factor in enumerate(factors):
        span = (0.2 + 0.65 * k / len(factors), 0.2 + 0.65 * (k + 1) / len(factors))
        t_import = time.perf_counter()
        ready = k == 0 and preloaded is not None and preloaded == refined.brep
        model = _import(refined, ready)  # afresh per factor: Gmsh cannot unset a mapped face
        held = embed_response_points(model, refined)
        candidates = {}
        for s in (int(s) for s in model.surfaces):
            if not options.transfinite:
                model.face_rule[s] = "transfinite off"
            elif s in held:
                model.face_rule[s] = "response point"
            else:
                face = model.mapped_face(s)
                if face is not None:
                    candidates[s] = face
        if t_mesh is None:
            info["time_import"] = time.perf_counter() - t_import
            info["brep_preloaded"] = ready
            say(0.1, "Gmsh read {} surfaces, {} curves".format(len(model.surfaces),
                                                                len(model.curves)))
            t_mesh = time.perf_counter()
        mesh, run = _mesh_at(model, refined, options, recombination, candidates, factor,
                             lambda f, m, span=span: say(span[0] + f * (span[1] - span[0]), m))
        tried.append((factor, mesh, run))
    factor, mesh, run = _keep_best(tried, refined) if len(tried) > 1 else tried[0]
    info.update(run)
    if len(tried) > 1:
        info["refinement_sequence"] = [dict(r["sequence"], size_factor=f, kept=f == factor)
                                       for f, _, r in tried]
    info.pop("sequence", None)
    info["time_generate"] = time.perf_counter() - t_mesh
    say(0.85, "meshed in {:.2f} s".format(info["time_generate"]))
    info["time_total"] = time.perf_counter() - t0
    return mesh, info


REFINEMENT_XI_MARGIN = 1.0  # points of xi a refinement must gain to be worth its extra nodes


def _keep_best(tried, refined):
    """The (factor, mesh, info) of the refinement sequence to keep (see mesh_structure)."""
    from . import quality

    scored = []
    for factor, mesh, run in tried:
        elements = quality.element_quality(mesh)
        summary = quality.summary(mesh, elements)
        checks = quality.check_conformity(mesh, refined.response_points, refined.tolerance,
                                          elements)
        passed = all(c["passed"] for c in checks.values())
        run["sequence"] = {"elements": summary["elements"], "nodes": summary["nodes"],
                           "xi": summary["xi"], "lambda": summary["lambda"],
                           "conforming": passed}
        scored.append((passed, summary["xi"] or 0.0, summary["nodes"], factor, mesh, run))
    pool = [s for s in scored if s[0]] or scored
    best_xi = max(s[1] for s in pool)
    pool = [s for s in pool if s[1] >= best_xi - REFINEMENT_XI_MARGIN]
    _, _, _, factor, mesh, run = min(pool, key=lambda s: s[2])
    return factor, mesh, run


def _check_choices(options):
    """Gmsh's recombination algorithm number (None: no recombination); a ValueError for an
    unknown algorithm or recombination."""
    if options.algorithm not in ALGORITHMS:
        raise ValueError("unknown algorithm {!r} (one of {})".format(options.algorithm,
                                                                   sorted(ALGORITHMS)))
    recombination = RECOMBINATIONS.get(options.recombination)
    if options.recombination != "none" and recombination is None:
        raise ValueError("unknown recombination {!r}".format(options.recombination))
    return recombination


def preload(brep):
    """Read a refined BREP into a fresh Gmsh model ahead of its structure (see
    mesh_structure's ``preloaded``)."""
    if not gmsh.isInitialized():
        gmsh.initialize(readConfigFiles=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.clear()
    gmsh.model.add("shipmesh")
    with tempfile.TemporaryDirectory(prefix="shipmesh-") as tmp:
        path = os.path.join(tmp, "refined.brep")
        with open(path, "w", encoding="utf-8") as handle:
            handle.write(brep)
        gmsh.option.setNumber("Geometry.OCCFixDegenerated", 0)
        gmsh.option.setNumber("Geometry.OCCFixSmallEdges", 0)
        gmsh.option.setNumber("Geometry.OCCFixSmallFaces", 0)
        gmsh.option.setNumber("Geometry.OCCSewFaces", 0)
        gmsh.model.occ.importShapes(path, highestDimOnly=False)
        gmsh.model.occ.synchronize()


def _import(refined, ready=False):
    """The Gmsh model of the refined BREP (OCC's own healing off: the refinement did it):
    read afresh, or as preload() read it when ``ready``."""
    if not ready:
        preload(refined.brep)
    return Model(refined)


def _mesh_at(model, refined, options, recombination, candidates, factor, say):
    """One meshing of the whole model at `factor` times the sizes: segment counts, mapped
    faces, parity, then the surfaces. Returns (ShellMesh, info)."""
    coarse, fine = refined.max_size * factor, refined.min_size * factor
    info = {}
    strip_sizing = options.web_size == "strip"
    info["web_size"] = "strip" if strip_sizing else "coarse"
    web_curves = set()
    for s in model.surfaces:
        if strip_sizing and model.surface_plate[int(s)] in refined.split_webs:
            web_curves.update(abs(c) for c in model.surface_curves[int(s)])
    sizes = sizing.curve_sizes(model.curves, model.straight, model.radius, fine, coarse,
                               web_curves if strip_sizing else (), options.opening_segments,
                               [c for c, role in model.curve_role.items() if role == "ring"])
    candidates = dict(candidates)
    band = fine_zone_sizes(model, refined.fine_zones, sizes, candidates)
    loose = loose_ended(model, candidates, sizes) if options.loose_strip_ends else {}
    candidates.update(loose)
    sizing.narrow_faces(sizes, model.length, candidates, loose, model.ring_depth)
    reasons = {}
    seg, mapped = solve_segments(model, candidates, sizes,
                                 None if options.align_nodes else MAX_SKEW, loose, reasons)
    seg.update((c, n) for c, (n, _) in band.items())
    info["curve_sizes"] = sizes.counts()
    # at the model's own sizes, as the density's minimum size is: a refinement factor below 1
    # refines beyond what the rules force
    info["element_floors"] = element_floors(model, candidates, refined.max_size)
    balance_rings(model, mapped, seg)
    graded = {}
    if options.graded_sizes:
        graded = graded_curves(model, seg, mapped, grading_sources(model, seg, mapped, fine,
                                                                   band), coarse, band)
    info["graded_curves"] = len(graded)
    flips = 0
    if recombination is not None:
        flips = fix_parity(model, seg, mapped)  # loose-ended faces count as mapped: their
        # ends keep their counts (adding segments to 12.5 mm curves: G1 lambda 97.4 -> 96.2)
    loose = {s: face for s, face in loose.items() if s in mapped}
    info.update(mapped_faces=len(mapped) - len(loose), loose_ended_faces=len(loose),
                surfaces=len(model.surfaces), parity_flips=flips)
    for c, n in seg.items():
        if c in band and band[c][1] is None:
            continue  # a zone's transition passes it: left to the zone's field
        along = band[c][1] if c in band else graded.get(c)  # a zone's sizes run one way
        if along is None:
            gmsh.model.mesh.setTransfiniteCurve(c, n + 1)
        elif zone_boxes.one_way(along):
            gmsh.model.mesh.setTransfiniteCurve(c, n + 1, "Progression",
                                                zone_boxes.progression(along, n))
        else:
            gmsh.model.mesh.setTransfiniteCurve(c, n + 1, "Bump", sizing.bump_coefficient(along))
    set_zone_field(refined.fine_zones, coarse)
    for s in (int(s) for s in model.surfaces):  # Frontal-Delaunay for Quads lays no node
        # inside a warped (spline) face on the field: W1's zone had 50 x 427 mm quads there
        if model.face_rule.get(s) == "zone transition" and gmsh.model.getType(2, s) != "Plane":
            gmsh.model.mesh.setAlgorithm(2, s, ALGORITHMS["frontal"])
    gmsh.model.mesh.generate(1)
    if options.align_nodes and mapped:
        residual = align_nodes(model, {s: face for s, face in mapped.items()
                                       if s not in model.ring_sides}, seg, loose)
        sheared = [s for s, angle in residual.items() if angle > ALIGN_MAX_SKEW]
        for s in sheared:
            del mapped[s]
        info.update(aligned_faces=len(residual), sheared_faces=len(sheared))
        model.face_rule.update((s, "sheared") for s in sheared)
    for s in loose:
        mapped.pop(s, None)
    model.face_rule.update(reasons)
    model.face_rule.update((s, "loose-ended") for s in loose)
    info["mapped_faces"] = len(mapped)
    info["face_rules"] = face_rule_counts(model)
    for s, (corners, _) in mapped.items():
        gmsh.model.mesh.setTransfiniteSurface(s, "Left", corners)
        gmsh.model.mesh.setRecombine(2, s)
    gmsh.option.setNumber("Mesh.MeshSizeMin", 0.8 * min([fine] + [box.size for box in
                                                                  refined.fine_zones]))
    gmsh.option.setNumber("Mesh.MeshSizeMax", coarse)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 1)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.option.setNumber("Mesh.Algorithm", ALGORITHMS[options.algorithm])
    gmsh.option.setNumber("Mesh.RecombineAll", 0 if recombination is None else 1)
    if recombination is not None:
        gmsh.option.setNumber("Mesh.RecombinationAlgorithm", recombination)
    gmsh.option.setNumber("Mesh.Smoothing", options.smoothing)
    gmsh.option.setNumber("General.NumThreads", 1)
    gmsh.option.setNumber("Mesh.RandomSeed", 1)  # the same mesh on every run
    say(0.0, "meshing at {:g} x the sizes: {} of {} faces mapped, {} parity fixes".format(
        factor, len(mapped), len(model.surfaces), flips))
    try:
        snapshots, info["parts"] = mesh_surfaces(
            model, mapped, seg, options, recombination,
            lambda fraction, message: say(0.05 + 0.95 * fraction, message))
    except MeshingError:
        raise
    except Exception as exc:  # gmsh raises a bare Exception carrying its last error
        raise MeshingError("Gmsh failed: {}".format(exc)) from None
    return _extract(model, refined, snapshots), info


def _extract(model, refined, snapshots):
    """The ShellMesh of the 1D mesh Gmsh holds and every surface's snapshot: each snapshot's
    interior nodes are renumbered after the 1D mesh's (copies made them with the same tags);
    nodes no element uses are dropped."""
    node_tags, xyz, _ = gmsh.model.mesh.getNodes()
    node_tags = np.asarray(node_tags, dtype=np.int64)
    xyz = np.asarray(xyz, dtype=float).reshape(-1, 3)
    renumbered = {}
    next_tag = int(node_tags.max()) + 1 if len(node_tags) else 1
    extra_tags, extra_xyz = [], []
    for s in (int(s) for s in model.surfaces if int(s) in snapshots):
        tags, coords = snapshots[s][:2]
        new = np.arange(next_tag, next_tag + len(tags), dtype=np.int64)
        next_tag += len(tags)
        extra_tags.append(new)
        extra_xyz.append(coords)
        order = np.argsort(tags)
        renumbered[s] = (tags[order], new[order])
    if extra_tags:
        node_tags = np.concatenate([node_tags] + extra_tags)
        xyz = np.vstack([xyz] + extra_xyz)
    order = np.argsort(node_tags)
    node_tags = node_tags[order]
    nodes = xyz[order]

    def surface_elements(s, kind):
        if s not in snapshots:  # raised below as a surface without elements
            return np.zeros((0, 4 if kind == 3 else 3), dtype=np.int64)
        conn = snapshots[s][2 if kind == 3 else 3]
        return retagged(conn, *renumbered[s])

    def index(tags):
        return np.searchsorted(node_tags, tags)

    plate_ids = sorted(set(model.surface_plate.values()), key=str)
    plate_index = {pid: k for k, pid in enumerate(plate_ids)}
    # Only stiffeners become beams; an edge's curve stays a mesh line (in curve_edges).
    rod_ids = sorted({r for r in model.curve_rod.values()
                      if r is not None and refined.rod_kind[r] in BEAM_KINDS}, key=str)
    rod_index = {rid: k for k, rid in enumerate(rod_ids)}
    quads, quad_plate, tris, tri_plate = [], [], [], []
    for s in model.surfaces:
        s = int(s)
        p = plate_index[model.surface_plate[s]]
        conn = surface_elements(s, 3)
        quads.append(conn)
        quad_plate.append(np.full(len(conn), p, dtype=np.int64))
        conn = surface_elements(s, 2)
        tris.append(conn)
        tri_plate.append(np.full(len(conn), p, dtype=np.int64))
        if not len(quads[-1]) and not len(tris[-1]):
            raise MeshingError("surface {} of plate {} has no elements".format(
                s, model.surface_plate[s]))
    beams, beam_rod = [], []
    for c in model.curves:  # only the rods' curves one by one: 20k calls cost ~1 s at 130k
        rod = model.curve_rod.get(int(c))
        if rod in rod_index:
            _, conn = _elements(1, int(c), 1)
            beams.append(conn)
            beam_rod.append(np.full(len(conn), rod_index[rod], dtype=np.int64))
    curve_edges = [np.asarray(gmsh.model.mesh.getElementsByType(1)[1],
                              dtype=np.int64).reshape(-1, 2)]
    quads = np.vstack(quads) if quads else np.zeros((0, 4), np.int64)
    tris = np.vstack(tris) if tris else np.zeros((0, 3), np.int64)
    quad_plate = np.concatenate(quad_plate) if quad_plate else np.zeros(0, np.int64)
    tri_plate = np.concatenate(tri_plate) if tri_plate else np.zeros(0, np.int64)
    normals = np.array([refined.plate_normal.get(p, (0.0, 0.0, 0.0)) for p in plate_ids]
                       ).reshape(-1, 3)
    quads = _oriented(nodes[np.searchsorted(node_tags, quads)], quads,
                      normals[quad_plate] if len(quads) else None)
    tris = _oriented(nodes[np.searchsorted(node_tags, tris)], tris,
                     normals[tri_plate] if len(tris) else None)
    beams = np.vstack(beams) if beams else np.zeros((0, 2), np.int64)
    curve_edges = np.vstack(curve_edges) if curve_edges else np.zeros((0, 2), np.int64)
    used = np.unique(np.concatenate([quads.ravel(), tris.ravel(), beams.ravel(),
                                     curve_edges.ravel()]))
    keep = np.isin(node_tags, used)
    point_tags = [int(t) for t in gmsh.model.mesh.getNodes(0, -1)[0]]
    keep |= np.isin(node_tags, point_tags)
    node_tags, nodes = node_tags[keep], nodes[keep]
    response_nodes = {}
    for pid, xyz in refined.response_points.items():
        d = np.linalg.norm(nodes - xyz, axis=1)
        k = int(np.argmin(d))
        if d[k] <= max(refined.tolerance, 1e-6):
            response_nodes[pid] = k
    thickness = np.array([np.nan if refined.plate_thickness.get(p) is None
                          else refined.plate_thickness[p] for p in plate_ids])
    return ShellMesh(
        nodes=nodes,
        quads=index(quads),
        triangles=index(tris),
        beams=index(beams),
        quad_plate=quad_plate,
        triangle_plate=tri_plate,
        beam_rod=np.concatenate(beam_rod) if beam_rod else [],
        plate_ids=plate_ids,
        plate_kind=[refined.plate_kind[p] for p in plate_ids],
        plate_thickness=thickness,
        rod_ids=rod_ids,
        rod_kind=[refined.rod_kind[r] for r in rod_ids],
        curve_edges=index(curve_edges),
        node_tags=node_tags,
        response_nodes=response_nodes,
    )


def _oriented(points, conn, normals):
    """Connectivity with every element's normal on its plate's side: Gmsh follows each OCC
    face's own orientation, which differs between the pieces of one plate."""
    if normals is None or not len(conn):
        return conn
    if conn.shape[1] == 4:
        n = np.cross(points[:, 2] - points[:, 0], points[:, 3] - points[:, 1])
    else:
        n = np.cross(points[:, 1] - points[:, 0], points[:, 2] - points[:, 0])
    flip = np.einsum("ij,ij->i", n, normals) < 0
    out = conn.copy()
    out[flip, 1:] = conn[flip, 1:][:, ::-1]
    return out
