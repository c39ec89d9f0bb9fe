"""Where a fine-mesh zone cuts the structure: its box, its transition box, and the lines that
carry an opening's corner out to the box (docs/SIZING.md, section 9).

A zone's box is the axis-aligned cube of half-side ``radius`` about its point: every plate that
passes through it is cut along the cube's faces, so the zone's faces are meshed at the zone's
size alone (mapped where they are rectangles) and no face straddles the zone's edge. Outside
it sizes grow by ZONE_GRADING per element up to the coarse size, over the transition box (the
cube grown by the transition's thickness): the faces between the two boxes are meshed free on
Gmsh's Box field, every face beyond stays as it was. Each of the 12 faces of the two cubes
snaps onto a parallel structure line (a plate edge, a stiffener, a strip line, an opening's
side) closer than SNAP of the size on its side, so that no sliver lies beside either box.
"""

import dataclasses

import numpy as np

ZONE_GRADING = 1.3  # the size grows by this factor per element outside a zone: Gmsh's Box
# field grows linearly, and the elements it lays out differ from their neighbours by about this
# much (class transition rule: 1.5 at most)
ZONE_STRETCH = 1.15  # a curve in a zone takes segments of its zone's size, but never longer
# than this many sizes: a 72 mm curve takes 2 of 36 mm, not 1 of 72 (the class: 50 x 50 mm;
# the acceptance: 57.5 mm at most)
SNAP = 0.5  # of the size on each side: a box face closer than this to a parallel structure
# line moves onto it (a sliver narrower than half an element is no element)


@dataclasses.dataclass
class ZoneBox:
    """A resolved zone and its two boxes, in mm: (lo, hi) corner pairs of the inner cube and
    of the transition cube (the same where the coarse size is within one grading step)."""

    name: str
    at: tuple
    size: float
    radius: float
    inner: tuple  # ((x, y, z) lo, (x, y, z) hi)
    outer: tuple
    coarse: float  # the size the transition grows to

    @property
    def thickness(self):
        """Thickness of the transition layer Gmsh's Box field grades over."""
        return transition_thickness(self.size, self.coarse)

    def cut_planes(self):
        """The rectangles along which the plates are cut, as (axis, value, lo, hi): lo and hi
        the rectangle's corners (its extent in the other two axes; the axis' own coordinate
        is `value`). Each face plane of the inner cube and of the transition cube, spanning
        the transition cube: so the inner cube's faces are carried on across the transition,
        and each curve there runs straight away from the box or along it, its size growing
        one way (graded_count), never down and up. Twelve rectangles, none overlapping
        another (overlapping cuts cost the fuzzy fuse dearly on warped plates)."""
        lo, hi = (np.asarray(b, dtype=float) for b in self.outer)
        out = []
        for a in range(3):
            values = {self.inner[0][a], self.inner[1][a], self.outer[0][a], self.outer[1][a]}
            for value in sorted(values):
                r_lo, r_hi = lo.copy(), hi.copy()
                r_lo[a] = r_hi[a] = value
                out.append((a, float(value), tuple(r_lo), tuple(r_hi)))
        return out

    def contains(self, lo, hi, tol, outer=False):
        """Whether the box [lo, hi] (a curve's or face's bounding box) lies within this zone's
        inner (or transition) cube, `tol` mm either side."""
        box_lo, box_hi = (np.asarray(b, dtype=float) for b in (self.outer if outer
                                                                else self.inner))
        return bool(np.all(np.asarray(lo) >= box_lo - tol) and np.all(
            np.asarray(hi) <= box_hi + tol))

    def reaches(self, lo, hi, tol, outer=False):
        """Whether the box [lo, hi] reaches more than `tol` into this zone's inner (or
        transition) cube: it overlaps the cube, not only touches one of its faces."""
        box_lo, box_hi = (np.asarray(b, dtype=float) for b in (self.outer if outer
                                                                else self.inner))
        return bool(np.all(np.asarray(hi) > box_lo + tol) and np.all(
            np.asarray(lo) < box_hi - tol))

    def on_outer_face(self, lo, hi, tol):
        """Whether [lo, hi] lies flat on one face of the transition cube (a curve the cube's
        cut made): it keeps its coarse count, shared with the face beyond."""
        box_lo, box_hi = (np.asarray(b, dtype=float) for b in self.outer)
        lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        flat = (np.abs(lo - box_lo) <= tol) & (np.abs(hi - box_lo) <= tol)
        flat |= (np.abs(lo - box_hi) <= tol) & (np.abs(hi - box_hi) <= tol)
        return bool(np.any(flat))


def field_size(boxes, xyz):
    """The size Gmsh's Box fields (mesher.set_zone_field) ask at points `xyz` ((N, 3)): each
    zone's size inside its box, growing linearly with the distance from the box to its coarse
    size over the transition's thickness; the smallest over the zones."""
    xyz = np.asarray(xyz, dtype=float).reshape(-1, 3)
    out = np.full(len(xyz), np.inf)
    for box in boxes:
        lo, hi = (np.asarray(b, dtype=float) for b in box.inner)
        gap = np.linalg.norm(np.maximum(0.0, np.maximum(lo - xyz, xyz - hi)), axis=1)
        thickness = box.thickness
        grown = box.coarse if thickness <= 0.0 else box.size + (box.coarse - box.size) * (
            np.minimum(1.0, gap / thickness))
        out = np.minimum(out, np.where(gap <= 0.0, box.size, grown))
    return out


def graded_count(lengths, sizes):
    """Segments of a curve through a zone's transition: `lengths` are the arc lengths at which
    the field asks `sizes` (from the curve's start to its end); the count is the integral of
    1 / size along the curve."""
    lengths, sizes = np.asarray(lengths, dtype=float), np.asarray(sizes, dtype=float)
    inverse = 1.0 / sizes
    integral = float(np.sum(0.5 * (inverse[1:] + inverse[:-1]) * np.diff(lengths)))
    return max(1, int(round(integral)))


def one_way(sizes):
    """Whether sizes along a curve only grow or only shrink (a geometric progression can
    follow them; sizes that fall and rise again pass the zone)."""
    steps = np.diff(np.asarray(sizes, dtype=float))
    return bool(np.all(steps >= -1e-9) or np.all(steps <= 1e-9))


def progression(sizes, n):
    """The ratio of successive segments on a curve of n segments whose sizes run one way as
    `sizes`: (last / first) ** (1 / (n - 1))."""
    if n < 2:
        return 1.0
    return float((sizes[-1] / sizes[0]) ** (1.0 / (n - 1)))


def zone_spacing(length, size):
    """The spacing of a curve of `length` inside a zone of `size`: its length over the more of
    round(length / size) and ceil(length / (ZONE_STRETCH * size)) segments."""
    n = max(1, round(length / size), int(np.ceil(length / (ZONE_STRETCH * size) - 1e-9)))
    return length / n


def transition_thickness(size, coarse, grading=ZONE_GRADING):
    """Distance over which sizes grow linearly from `size` to `coarse` at `grading` per
    element: an element of size h is followed by one of h * grading."""
    return max(0.0, (float(coarse) - float(size)) / (grading - 1.0))


def _snapped(lo, hi, segments, reach, tol):
    """The box [lo, hi] with each face moved onto the nearest parallel structure line within
    `reach` of it. `segments` (K, 2, 3): a segment is parallel to the face normal to axis a
    where both its ends share their coordinate a, and counts where it overlaps the box (grown
    by `reach`) in the other two axes."""
    lo, hi = np.array(lo, dtype=float), np.array(hi, dtype=float)
    if len(segments) == 0 or reach <= 0.0:
        return lo, hi
    seg = np.asarray(segments, dtype=float)
    s_lo, s_hi = seg.min(axis=1), seg.max(axis=1)
    out_lo, out_hi = lo.copy(), hi.copy()
    for a in range(3):
        flat = (s_hi[:, a] - s_lo[:, a]) <= tol
        for b in (b for b in range(3) if b != a):
            flat &= (s_hi[:, b] >= lo[b] - reach) & (s_lo[:, b] <= hi[b] + reach)
        values = s_lo[flat, a]
        for side, out in ((lo, out_lo), (hi, out_hi)):
            gap = np.abs(values - side[a])
            near = gap < reach
            if np.any(near):
                out[a] = values[near][np.argmin(gap[near])]
    keep = out_hi - out_lo > 2.0 * tol  # a face may not snap onto its opposite one
    return np.where(keep, out_lo, lo), np.where(keep, out_hi, hi)


def zone_box(name, at, size, radius, coarse, segments=(), tol=1.0):
    """The ZoneBox of a zone at `at` (size and radius resolved, mm), growing into `coarse`;
    `segments` are the structure's lines ((K, 2, 3)) its faces may snap onto."""
    at = np.asarray(at, dtype=float)
    inner = _snapped(at - radius, at + radius, segments, SNAP * size, tol)
    thickness = transition_thickness(size, coarse)
    if thickness < size:  # within a grading step of the coarse size: nothing to grade
        outer = inner
    else:
        outer = _snapped(inner[0] - thickness, inner[1] + thickness, segments, SNAP * coarse,
                         tol)
        outer = (np.minimum(outer[0], inner[0] - size), np.maximum(outer[1], inner[1] + size))
    return ZoneBox(name=name, at=tuple(float(v) for v in at), size=float(size),
                   radius=float(radius),
                   inner=tuple(tuple(float(v) for v in b) for b in inner),
                   outer=tuple(tuple(float(v) for v in b) for b in outer),
                   coarse=float(coarse))


def corner_extensions(outline_lines, box, tol):
    """Segments that carry each straight corner of an opening inside the zone's box out to the
    box: both sides meeting at the corner run on to the cube's face. Then the faces about the
    corner are rectangles (mapped, square elements up to the corner) instead of one L-shaped
    free face. `outline_lines`: the opening's consecutive straight sides, (K, 2, 3), in order
    round its outline (an arc between two sides leaves them unjoined: not a straight corner).
    Returns (M, 2, 3); the caller clips them to the plate."""
    lo, hi = (np.asarray(b, dtype=float) for b in box.inner)
    out = []
    lines = np.asarray(outline_lines, dtype=float).reshape(-1, 2, 3)
    for k in range(len(lines)):
        a, b = lines[k], lines[(k + 1) % len(lines)]
        corner = a[1]
        if np.linalg.norm(corner - b[0]) > tol:
            continue
        if np.any(corner < lo - tol) or np.any(corner > hi + tol):
            continue
        for start, direction in ((corner, a[1] - a[0]), (corner, b[0] - b[1])):
            end = _ray_to_box(start, direction, lo, hi)
            if end is not None and np.linalg.norm(end - start) > tol:
                out.append((start, end))
    return np.array(out, dtype=float).reshape(-1, 2, 3)


def end_extensions(segments, origin, normal, box, tol):
    """Segments that carry each structure line ending inside the zone's box in a plate's plane
    (`origin`, unit `normal`) on to the box: a stiffener's end, a bracket's flange or another
    plate's edge butting onto the plate there leave a dangling end, and the face round it
    could not be a mapped grid. `segments` (K, 2, 3) are every structure line; those off the
    plane are left out, and the caller keeps only ends that lie inside its plate (not on its
    outline) and clips the extensions to it. Returns (M, 2, 3)."""
    seg = np.asarray(segments, dtype=float).reshape(-1, 2, 3)
    lo, hi = (np.asarray(b, dtype=float) for b in box.inner)
    off = np.abs((seg - np.asarray(origin, dtype=float)) @ np.asarray(normal, dtype=float))
    seg = seg[np.all(off <= tol, axis=1)]
    out = []
    for a, b in seg:
        for end, other in ((a, b), (b, a)):
            if np.any(end < lo - tol) or np.any(end > hi + tol):
                continue
            tip = _ray_to_box(end, end - other, lo, hi)
            if tip is not None and np.linalg.norm(tip - end) > tol:
                out.append((end, tip))
    return np.array(out, dtype=float).reshape(-1, 2, 3)


def _ray_to_box(start, direction, lo, hi):
    """Where the ray from `start` (inside the box) along `direction` leaves the box."""
    norm = np.linalg.norm(direction)
    if norm == 0.0:
        return None
    d = direction / norm
    with np.errstate(divide="ignore", invalid="ignore"):
        t_hi = np.where(d > 0, (hi - start) / d, np.inf)
        t_lo = np.where(d < 0, (lo - start) / d, np.inf)
    t = float(np.min(np.minimum(t_hi, t_lo)))
    return None if not np.isfinite(t) else start + t * d
