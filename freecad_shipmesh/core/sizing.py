"""The sizing model: how big an element may be on each curve, and which rule said so.

docs/SIZING.md is the model written out with the case each rule exists for. In short, a curve's
target size is the smallest that these rules give it (each rule named as the report names it):

1. ``coarse``: the coarse size (the hints' maximum, DOMAIN.md: 1.5 times the mean strip width).
2. ``strip``: the strip width (the minimum size) on the curves of webs the refinement split into
   strips, when the webs are meshed at their strip width (MeshOptions.web_size).
3. ``opening``: a curved curve (an opening's arc) takes at most the minimum size, and at least
   ``opening_segments`` segments per full circle.
4. ``narrow face``: the long sides of a narrow mapped face (a web strip of 20 mm, a flange half
   of 50 mm) take MAX_ASPECT times the spacing across the face, so its elements stay within the
   class aspect limit without refining anything else; a piece of such a side rounds its count
   up where rounding to nearest would break that limit (segment_count).
5. ``ring``: the diagonals of an opening's ring (core.rings) take the minimum size: the ring's
   elements beside the outline are about as deep as the outline's are long.

The counts of mapped faces then satisfy these sizes, not one another: a mapped face may carry a
neighbour's spacing across to its opposite side only down to the opposite curve's target over
GRADING. Where it would have to go finer, the chain of mapped faces breaks there (rule
``chain``): that face is meshed free and grades from the fine side to its own size. So a small
face refines its own neighbourhood only. A short curve (SHORT_CURVE floors) that no other mapped
face shares, or only narrow strips that can follow, may go as fine as its face's opposite side
already is: a strip whose one end a junction splits stays mapped, its other end taking the
split's spacing.

With ``--graded-sizes`` (rule 6, off by default) the curves of the free faces round an opening
that bound no mapped face also grade: from the free faces' curves spaced finer than the
minimum size over GRADING (the opening's arcs, a junction's short pieces) the size grows by
GRADING per element up to the coarse size (graded_sizes), and those curves take its counts.

The face rules (FACE_RULES) say how each face was meshed; the mesher records one per surface.
"""

import dataclasses

import numpy as np

# Tunables, each with its unit and meaning; the evidence for each is in benchmarks/PROFILE.md.
MAX_ASPECT = 2.9  # longest / shortest side of a mapped element (class limit: 3)
GRADING = 1.5  # largest ratio of a curve's target to the spacing a chain may give it (class
# transition rule: neighbouring elements differ by 1.5 at most)
NEIGHBOURHOOD = 1.0  # of the coarse size: a mapped face narrower than this between the two
# sides a chain equalises (a flange half beside a 20 mm web strip) lies in the fine feature's
# neighbourhood and follows its spacing whatever its floor; the chain breaks at the first
# wider face
SHORT_CURVE = 2.0  # of its floor: a curve this short holds one segment at its floor (a
# narrow face's end); where the face's opposite side is split finer (a junction's pieces), it may
# take the same spacing, so the face stays mapped instead of breaking its chain
SLIVER_WIDTH = 0.05  # of the minimum size: a face narrower than this is a geometric artefact
# (a near miss the fuse left, a junction's end piece), not structure: meshed free rather than
# refining its length at MAX_ASPECT times its width. A 20 mm web strip is structure even where
# the minimum size is 200 mm (the class asks 4 elements over every web's height)

FACE_RULES = {
    "mapped": "a mapped grid: 4 straight sides meeting near square, counts agreed",
    "ring": "a mapped block of an opening's ring (core.rings): box side, diagonals, outline",
    "loose-ended": "a long strip whose ends carry junctions: long sides matched, meshed free",
    "not rectangular": "not 4 straight sides near square (openings, triangles, curved faces)",
    "response point": "holds a response point, which must be a node inside it",
    "skewed": "a plane face more than SKEWED_CORNER deg off square and 3 elements across",
    "sliver": "narrower than SLIVER_WIDTH of the minimum size",
    "chain": "its counts could not agree without refining beyond its size over GRADING",
    "unmatched": "its opposite sides found no common count in the iteration budget",
    "aspect": "its elements would exceed the aspect limit",
    "sheared": "still sheared after node alignment beyond ALIGN_MAX_SKEW",
    "transfinite off": "mapped meshing switched off (MeshOptions.transfinite)",
}


@dataclasses.dataclass
class CurveSizes:
    """Target size (mm) per curve and the rule that set it. Calling it gives a curve's size;
    ``floor`` is the finest spacing a chain of mapped faces may impose on it."""

    size: dict
    rule: dict
    fine: float
    coarse: float
    grading: float = GRADING

    def __call__(self, c):
        return self.size[c]

    def floor(self, c):
        return min(self.size[c] / self.grading, self.fine)

    def lower(self, c, size, rule):
        if size < self.size[c]:
            self.size[c], self.rule[c] = size, rule

    def counts(self):
        """{rule: curves} for the report."""
        out = {}
        for rule in self.rule.values():
            out[rule] = out.get(rule, 0) + 1
        return out


def floor_of(target, c):
    """The chain floor of curve c under any target: a CurveSizes' own, else target / GRADING."""
    floor = getattr(target, "floor", None)
    return floor(c) if floor is not None else target(c) / GRADING


def side_lengths(length, sides, span=None):
    """Each side's length; `span` ({side index: length}) replaces some: a ring block's
    diagonals span its depth, not their own length (mesher.Model.ring_depth)."""
    out = [sum(length[c] for c in side) for side in sides]
    for k, value in (span or {}).items():
        out[k] = value
    return out


def across_spacing(length, sides, target, pair, span=None):
    """Spacing across a mapped face in the direction of sides `pair` ((0, 2) or (1, 3)): the
    mean length of the other two sides over the count their own sizes ask for."""
    other = (1, 3) if pair == (0, 2) else (0, 2)
    lengths = side_lengths(length, sides, span)
    across = 0.5 * (lengths[other[0]] + lengths[other[1]])
    size = min(target(c) for j in other for c in sides[j])
    return across / max(1, int(round(across / size)))


def is_sliver(length, sides, fine):
    """A face narrower than SLIVER_WIDTH of the minimum size one way or the other."""
    lengths = side_lengths(length, sides)
    return min(0.5 * (lengths[0] + lengths[2]), 0.5 * (lengths[1] + lengths[3])) < (
        SLIVER_WIDTH * fine)


def curve_sizes(curves, straight, radius, fine, coarse, strip_curves=(), opening_segments=6,
                ring_curves=()):
    """Rules 1-3 and 5 of the module docstring: {curve: size} with the rule of each.
    ``radius(c)`` gives a curved curve's radius of curvature."""
    size, rule = {}, {}
    strip_curves, ring_curves = set(strip_curves), set(ring_curves)
    for c in (int(c) for c in curves):
        if c in ring_curves:
            size[c], rule[c] = fine, "ring"
        elif not straight[c]:
            size[c] = min(fine, 2.0 * np.pi / opening_segments * radius(c))
            rule[c] = "opening"
        elif c in strip_curves:
            size[c], rule[c] = fine, "strip"
        else:
            size[c], rule[c] = coarse, "coarse"
    return CurveSizes(size, rule, fine, coarse)


def narrow_faces(sizes, length, candidates, loose=(), spans=None):
    """Rule 4: the long sides of each narrow mapped candidate take MAX_ASPECT times its
    spacing across (a ring block's across its depth: `spans`, {face: side_lengths' span}).
    Slivers and loose-ended faces (their ends left to the free mesher) are left out. Returns
    the faces that lowered a size."""
    lowered = set()
    spans = spans or {}
    for s, (_, sides) in candidates.items():
        if s in loose or is_sliver(length, sides, sizes.fine):
            continue
        for pair in ((0, 2), (1, 3)):
            limit = MAX_ASPECT * across_spacing(length, sides, sizes, pair, spans.get(s))
            for c in sides[pair[0]] + sides[pair[1]]:
                if limit < sizes(c):
                    sizes.lower(c, limit, "narrow face")
                    lowered.add(s)
    return lowered


GRADED_SOURCE = GRADING  # a curve of a free face spaced finer than the minimum size over this
# grades the free mesh round it (graded_sizes)
GRADED_RATE = GRADING - 1.0  # growth of the size per unit distance from such a curve: an
# element of size h is followed by one of GRADING h
GRADED_REACH = 0.8  # a free curve is graded where the field asks less than this of its spacing


def graded_sizes(points, source_points, source_sizes, coarse, rate=GRADED_RATE):
    """The size the grading asks at each of `points` (P, 3): from each source point (S, 3) of
    size h, h + rate x distance, the least of them, at most `coarse` (rule 6, docs/SIZING.md
    section 11: an opening's 57 mm arcs grade the band round it instead of meeting 190 mm
    elements in fans)."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    out = np.full(len(points), float(coarse))
    for start in range(0, len(points), 256):  # (256, S) distances at a time
        d = np.linalg.norm(points[start:start + 256, None, :] - source_points[None, :, :], axis=2)
        out[start:start + 256] = np.minimum(out[start:start + 256],
                                            (source_sizes[None, :] + rate * d).min(axis=1))
    return out


def bump_coefficient(sizes):
    """Gmsh's Bump coefficient for a curve whose sizes fall toward both ends: about the
    ratio of its end sizes to its middle one to the power 1.3 (Gmsh 4.15's law, measured: 0.1
    gives ends at 0.17 of the middle, 0.25 at 0.35), within 0.05 .. 1."""
    sizes = np.asarray(sizes, dtype=float)
    ratio = min(sizes[0], sizes[-1]) / max(float(sizes.max()), 1e-12)
    return float(np.clip(ratio ** 1.3, 0.05, 1.0))


CLASS_ASPECT = 3.0  # the class limit on a quad's longest / shortest edge (DOMAIN.md)


def segment_count(length, size, rule=None):
    """A curve's starting segment count: its length over its size, rounded, at least 1. A
    narrow face's long side (rule 4: its size is MAX_ASPECT times the width) takes one more
    where rounding down would leave its spacing past CLASS_ASPECT times the width, so that
    its elements would break the class aspect for certain (a 30 mm flange's 1,000 mm piece
    between two junctions: 11 segments of 90.9 mm, edge ratio 0.33)."""
    count = max(1, int(round(length / size)))
    if rule == "narrow face" and length / count > size * (CLASS_ASPECT / MAX_ASPECT) * (
            1.0 + 1e-9):
        count += 1
    return count


def element_floor(area, side_lengths, coarse, max_aspect=CLASS_ASPECT):
    """The fewest elements this model and the class rules allow a face: none larger than the
    coarse size and, on a face of 4 sides (`side_lengths` in loop order; None for any other
    face), none longer than `max_aspect` times its spacing across. A 20 mm web strip 3 m long
    takes 50 elements of 60 mm however coarse the model: the part of a mesh's density that no
    mesher can remove while the web keeps its 4 elements over its height."""
    bound = area / coarse ** 2
    if side_lengths is None:
        return bound
    a = 0.5 * (side_lengths[0] + side_lengths[2])
    b = 0.5 * (side_lengths[1] + side_lengths[3])
    if a <= 0.0 or b <= 0.0:
        return bound
    best = float("inf")
    for along, across in ((a, b), (b, a)):
        n_across = max(1, int(np.ceil(across / coarse - 1e-9)))
        n_along = max(1, int(np.ceil(along / coarse - 1e-9)),
                      int(np.ceil(along * n_across / (max_aspect * across) - 1e-9)))
        n_across = max(n_across, int(np.ceil(across * n_along / (max_aspect * along) - 1e-9)))
        best = min(best, n_along * n_across)
    return max(bound, float(best))


DENSITY_LIMIT = 1.0  # element_density above which the report warns: more elements than the
# minimum size asks for over the whole meshed area
DENSITY_PLATES = 8  # plates the warning names, most elements beyond their budget first


def element_density(summary, min_size, floors=None):
    """{element_density, density_floor, density_plates, density_warning}: elements x
    min_size^2 / meshed area (1.0: every element of the minimum size); the same of the fewest
    elements the rules allow (`floors`, {plate: element_floor summed over its faces}: above 1.0
    where small webs force fine elements, so the limit cannot be met there); and, above
    DENSITY_LIMIT, the plates that drive it and a one-line warning naming them. A plate's budget
    is its area's share at the minimum size or its floor, whichever is more: the plates named
    are those meshed finer than the rules make them, not the small webs that must be fine."""
    area = float(summary.get("area") or 0.0)
    elements = int(summary.get("elements") or 0)
    if area <= 0.0 or not min_size:
        return {"element_density": None, "density_floor": None, "density_plates": [],
                "density_warning": None}
    floors = {str(pid): float(n) for pid, n in (floors or {}).items()}
    density = elements * min_size ** 2 / area
    floor = (sum(floors.values()) * min_size ** 2 / area) if floors else None
    plates = []
    for pid, entry in (summary.get("plates") or {}).items():
        if entry.get("area") and entry.get("elements"):
            budget = max(entry["area"] / min_size ** 2, floors.get(str(pid), 0.0))
            excess = entry["elements"] - budget
            plates.append((excess, pid, entry["elements"] * min_size ** 2 / entry["area"]))
    plates.sort(key=lambda p: (-p[0], str(p[1])))
    driving = [{"plate": pid, "density": round(d, 3), "excess_elements": int(round(excess))}
               for excess, pid, d in plates if excess > 0 and d > DENSITY_LIMIT][:DENSITY_PLATES]
    warning = None
    if density > DENSITY_LIMIT:
        warning = ("element density {:.2f} > {:g}: {:,} elements where the minimum size ({:g} "
                   "mm) asks {:,} at most{}; most beyond their budget: {}".format(
                       density, DENSITY_LIMIT, elements, min_size,
                       int(area / min_size ** 2),
                       "" if floor is None else " (the class rules force {:.2f} here)".format(
                           floor),
                       ", ".join("{} ({:.1f})".format(p["plate"], p["density"])
                                 for p in driving) or "none above the limit alone"))
    return {"element_density": round(density, 4),
            "density_floor": None if floor is None else round(floor, 4),
            "density_plates": driving, "density_warning": warning}
