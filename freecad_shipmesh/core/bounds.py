"""How big a run will be, estimated before anything is fused or meshed, so that a run that would
exhaust the machine is refused at once (exit 2) instead of growing until it is killed.

The estimate is the sizing model's upper count (core.sizing, docs/SIZING.md): every plate's net
area over the minimum size squared (element_density 1.0: each element of the minimum size; the
coarse size of most plates is 1.5 times that, so real runs measure 0.4 to 1.0 of it), raised
where a plate or a web strip is narrower than the minimum size (the narrow-face rule then spaces
its long sides at MAX_ASPECT times its width, one element across at least), plus the rings of
elements around each opening (its arcs take the opening rule's size, finer than the minimum
size on small openings, and the mesh grades out from them), plus each fine-mesh zone's box
(core.zone_boxes): the cube's cross-section in every plate that meets it at the zone's size,
and as much again for its transition.
"""

import math

import numpy as np

from .dictionary import OutlineOpening
from .dictionary import arc_geometry
from .dictionary import frame_of
from .dictionary import opening_area
from .dictionary import polygon_area
from .dictionary import warp_of
from .dictionary import WARP_TOLERANCE
from .options import OptionError
from .sizing import MAX_ASPECT

OPENING_RINGS = 2  # rings of elements at an opening's own spacing before they grade out
FALLBACK_DIVISIONS = 50.0  # no webs, no hints: the minimum size is the model's extent / 50
BYTES_PER_ELEMENT = 1000  # a run's resident memory (its process tree) per element: measured
# 510-550 (G1 --no-render at size factors 1, 0.35, 0.15: 238, 254, 406 MB for 10,790, 63,396,
# 341,573 elements), doubled for the report's pictures and the solver exports
BASE_BYTES = 250e6  # a run's resident memory before meshing (FreeCAD, OCC, Gmsh loaded)


def min_size(dictionary, options, strip_widths=None):
    """The minimum element size (mm) of DOMAIN.md, the one rule app.refine.sizing uses too: the
    mean strip width (the hints' strip widths, else web heights over web_strips, else each web's
    height over web_strips, else the webs' widths, else the extent / 50), then --min-size and
    --size-factor. `strip_widths`: the strip widths of the webs the refinement split (its
    WebSplits, tapered webs' levels included); without them they are worked out here from the
    dictionary, before the webs are split."""
    widths = list(dictionary.hints.strip_widths)
    if not widths and dictionary.hints.web_heights:
        widths = [h / options.web_strips for h in dictionary.hints.web_heights]
    webs = [p for p in dictionary.plates.values() if p.kind == "web" and len(p.corners) >= 3
            and all(c in dictionary.points for c in p.corners)]
    if not widths and strip_widths is not None:
        widths = list(strip_widths)
    elif not widths and options.web_strips > 1:
        widths = [_extents(dictionary, p)[0] / options.web_strips for p in webs
                  if p.strip_of is None and warp_of(dictionary.corner_array(p)) <= WARP_TOLERANCE]
    if not widths:
        widths = [_extents(dictionary, p)[0] for p in webs]
    widths = [w for w in widths if math.isfinite(w) and w > 0]
    if widths:
        size = 0.5 * (min(widths) + max(widths))
    else:
        lo, hi = dictionary.bounding_box()
        size = float(np.max(hi - lo)) / FALLBACK_DIVISIONS
    return (options.min_size or size) * options.size_factor


def _extents(dictionary, plate):
    """(width, length) of a plate: the smaller and larger range of its corners in its frame."""
    corners = dictionary.corner_array(plate)
    origin, ex, ey = frame_of(corners)
    ranges = sorted((float(np.ptp((corners - origin) @ ex)),
                     float(np.ptp((corners - origin) @ ey))))
    return ranges[0], ranges[1]


def estimate_elements(dictionary, options, size=None):
    """(elements, parts): the upper estimate of the module docstring and its terms {"area",
    "narrow", "openings"[, "fine_zones"]} (elements each adds). ``size``: the minimum size (default:
    min_size()). The dictionary must have passed validation.check."""
    size = size or min_size(dictionary, options)
    area = narrow = rings = 0.0
    for plate in dictionary.plates.values():
        corners = dictionary.corner_array(plate)
        frame = frame_of(corners)
        net = polygon_area(corners, frame) - sum(opening_area(o, frame) for o in plate.openings)
        by_area = max(net, 0.0) / size ** 2
        width, length = _extents(dictionary, plate)
        strips = options.web_strips if plate.kind == "web" and plate.strip_of is None else 1
        strip = width / max(strips, 1)
        by_width = 0.0
        if strip < size:  # the narrow-face rule: MAX_ASPECT x the width along, strips across
            by_width = strips * length / (MAX_ASPECT * strip)
        area += by_area
        narrow += max(by_width - by_area, 0.0)
        for opening in plate.openings:
            perimeter, radius = _perimeter(opening, frame)
            spacing = size if radius is None else min(
                size, 2.0 * math.pi * radius / options.opening_segments)
            rings += OPENING_RINGS * max(perimeter / spacing, options.opening_segments)
    parts = {"area": int(math.ceil(area)), "narrow": int(math.ceil(narrow)),
             "openings": int(math.ceil(rings))}
    if dictionary.fine_zones:
        parts["fine_zones"] = int(math.ceil(_zone_elements(dictionary)))
    return sum(parts.values()), parts


def _zone_elements(dictionary):
    """Upper count of the fine-mesh zones: for each, (2 radius)^2 / size^2 in every plate whose
    box meets the zone's cube, twice (the box and its transition)."""
    from . import zones

    lo = np.array([dictionary.corner_array(p).min(axis=0) for p in dictionary.plates.values()])
    hi = np.array([dictionary.corner_array(p).max(axis=0) for p in dictionary.plates.values()])
    total = 0.0
    for zone in zones.resolved(dictionary.fine_zones, dictionary):
        at = np.asarray(zone.at, dtype=float)
        meets = np.all((hi >= at - zone.radius) & (lo <= at + zone.radius), axis=1)
        total += 2.0 * np.count_nonzero(meets) * (2.0 * zone.radius / zone.size) ** 2
    return total


def _perimeter(opening, frame):
    """(length of an opening's outline, its smallest arc radius or None where it has none)."""
    if isinstance(opening, OutlineOpening):
        segments = opening.segments(frame)
        radii = []
        for s in segments:
            if s.kind == "arc":
                radii.append(arc_geometry(*np.asarray(s.points, dtype=float))[1])
        return sum(s.length() for s in segments), (min(radii) if radii else None)
    a, b, r = opening.sides()
    return 2.0 * (a + b) + 2.0 * math.pi * r, (r if r > 0 else None)


def memory_available():
    """Bytes the system can give a new run without swapping (Linux MemAvailable), or None."""
    try:
        with open("/proc/meminfo") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def check(dictionary, options, available=None):
    """Refuse (OptionError, naming the estimate and its terms) a run whose upper estimate
    exceeds --max-elements, or whose memory at BYTES_PER_ELEMENT would exceed what the system
    has available (``available``: bytes, default memory_available()). Returns the estimate."""
    size = min_size(dictionary, options)
    elements, parts = estimate_elements(dictionary, options, size)
    terms = "{:,} by area at the minimum size {:.3g} mm, {:,} for narrow faces, {:,} around " \
        "openings".format(parts["area"], size, parts["narrow"], parts["openings"])
    if "fine_zones" in parts:
        terms += ", {:,} in fine-mesh zones".format(parts["fine_zones"])
    if elements > options.max_elements:
        raise OptionError(
            "--max-elements: the run would make up to {:,} elements ({}), above the cap of "
            "{:,}; raise {}, or --max-elements".format(
                elements, terms, options.max_elements,
                "the fine-mesh zones' size or shrink their radius"
                if parts.get("fine_zones", 0) > elements / 2 else "--min-size or --size-factor"))
    available = memory_available() if available is None else available
    needed = BASE_BYTES + BYTES_PER_ELEMENT * elements
    if available is not None and needed > available:
        raise OptionError(
            "memory: the run would make up to {:,} elements ({}), needing about {:.1f} GB at "
            "{:,} bytes an element, and {:.1f} GB are available; raise --min-size or "
            "--size-factor".format(elements, terms, needed / 1e9, BYTES_PER_ELEMENT,
                                   available / 1e9))
    return elements
