"""Element quality of a ShellMesh: the seed paper's indicators, defect clusters, conformity checks.

Everything is vectorised over the element arrays (meshes reach 200,000 elements); Python loops
run only over plates, defect clusters and report examples. Angles are in degrees. Shell elements
are numbered quads first, then triangles: shell index ``i`` is ``mesh.quads[i]`` for
``i < len(mesh.quads)``, else ``mesh.triangles[i - len(mesh.quads)]``.

Public entry points:
- ``element_quality(mesh, options)`` -> ``ElementQuality`` (per-element arrays)
- ``summary(mesh, quality, options)`` -> dict of indicators, with ``plates`` and ``defects``
- ``check_conformity(mesh, response_points, tolerance)`` -> dict of named checks
"""

import dataclasses
import math
import sys

import numpy as np

from .options import MeshOptions

# Class limits (DOMAIN.md, coarse mesh)
CS_MIN_ANGLE = 45.0
CS_MAX_ANGLE = 135.0
CS_QUAD_RATIO = 1.0 / 3.0  # shortest / longest edge
CS_TRIANGLE_RATIO = 1.0 / 5.0
REGULAR_MIN_ANGLE = 80.0  # a regular quad has every angle strictly between these
REGULAR_MAX_ANGLE = 100.0
LIMIT_EPS = 1e-9  # inclusive class limits survive rounding: a 1 x 3 rectangle conforms
DUPLICATE_RELATIVE = 1e-6  # nodes closer than this times the model size are duplicates
MAX_EXAMPLES = 10

CHECK_DESCRIPTIONS = {
    "hanging_nodes": "every element edge is shared by exactly two elements of one plate or lies "
    "on a geometric curve (plate boundary, junction, rod)",
    "response_nodes": "every response point is a node of the mesh, at its coordinates",
    "beam_nodes": "every beam node is a shell node (rods lying on no plate are exempt)",
    "duplicate_nodes": "no two used nodes closer than 1e-6 times the model size (a disconnected "
    "seam)",
    "degenerate_elements": "no element with repeated nodes, zero or negative area, or a negative "
    "corner Jacobian",
}


@dataclasses.dataclass
class ElementQuality:
    """Per-shell-element measures, quads first then triangles (see the module docstring)."""

    n_quads: int
    angles: np.ndarray  # (E, 4) corner angles in degrees; column 3 is NaN for triangles
    min_angle: np.ndarray  # (E,)
    max_angle: np.ndarray  # (E,)
    edge_ratio: np.ndarray  # (E,) shortest / longest edge
    eta: np.ndarray  # (E,) the seed paper's eta; NaN for triangles
    sicn: np.ndarray  # (E,) signed inverse condition number (Gmsh's minSICN)
    area: np.ndarray  # (E,) mm2 (quads: half the cross product of the diagonals)
    centroid: np.ndarray  # (E, 3) mean of the element's nodes
    plate: np.ndarray  # (E,) index into mesh.plate_ids
    conforming: np.ndarray  # (E,) bool: class (cs) limits on angles and edge ratio
    regular: np.ndarray  # (E,) bool: quad with every angle strictly in (80, 100)
    degenerate: np.ndarray  # (E,) bool: degenerate triangle (never a quad)

    @property
    def n_elements(self):
        return len(self.sicn)

    @property
    def n_triangles(self):
        return self.n_elements - self.n_quads

    @property
    def is_quad(self):
        return np.arange(self.n_elements) < self.n_quads


# --- per element -------------------------------------------------------------------------------


def _unit(vectors):
    vectors = np.asarray(vectors, dtype=float)
    norm = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return np.divide(vectors, norm, out=np.zeros_like(vectors), where=norm > 0)


def _element_normal(points):
    """Reference normal of each element (not unit): the diagonals' cross product for quads (the
    Jacobian at the centre), falling back to corner 0 where that vanishes (a bow-tie)."""
    corner0 = np.cross(points[:, 1] - points[:, 0], points[:, -1] - points[:, 0])
    if points.shape[1] == 3:
        return corner0
    diagonal = np.cross(points[:, 2] - points[:, 0], points[:, 3] - points[:, 1])
    vanishing = np.linalg.norm(diagonal, axis=1) <= 1e-14 * np.linalg.norm(corner0, axis=1)
    diagonal[vanishing] = corner0[vanishing]
    return diagonal


def _gmsh_normal(points):
    """The reference normal of Gmsh's SICN for a quad: that of its first three corners, so a
    corner folding against it is negative (matches getElementQualities on folded quads too);
    the element normal where those three are collinear."""
    normal = np.cross(points[:, 1] - points[:, 0], points[:, 2] - points[:, 0])
    flat = np.linalg.norm(normal, axis=1) == 0.0
    normal[flat] = _element_normal(points[flat])
    return normal


def _corner_metrics(points, sicn_normal=None):
    """Corner angles (deg, signed against the element normal so a reflex corner exceeds 180),
    edge lengths (edge i runs from corner i to i+1), and corner SICN (signed against
    ``sicn_normal``, default the element normal), for (E, k, 3) points."""
    e1 = np.roll(points, -1, axis=1) - points  # towards the next corner
    e2 = np.roll(points, 1, axis=1) - points  # towards the previous corner
    cross = np.cross(e1, e2)
    magnitude = np.linalg.norm(cross, axis=2)

    def signed(normal):
        side = np.einsum("ekc,ec->ek", cross, _unit(normal))
        return np.where(side < 0.0, -magnitude, magnitude)

    normal = _element_normal(points)
    sine = signed(normal)
    cosine = np.einsum("ekc,ekc->ek", e1, e2)
    angle = np.arctan2(sine, cosine)
    angle = np.degrees(np.where(angle < 0.0, angle + 2.0 * math.pi, angle))
    sq1 = np.einsum("ekc,ekc->ek", e1, e1)
    sq2 = np.einsum("ekc,ekc->ek", e2, e2)
    denominator = sq1 + sq2
    sicn_sine = sine if sicn_normal is None else signed(sicn_normal)
    corner_sicn = np.divide(2.0 * sicn_sine, denominator, out=np.zeros_like(sine),
                            where=denominator > 0)
    return angle, np.sqrt(sq1), corner_sicn


def quad_metrics(nodes, quads):
    """Angles (Q, 4) deg, edge lengths (Q, 4), SICN (Q,), area (Q,) of quads.

    SICN is Gmsh's minSICN for a first-order quad: the minimum over the 4 corners of
    2 |e1 x e2| / (|e1|^2 + |e2|^2), negative at a corner that folds against the normal of the
    first three corners (Gmsh's reference; checked on folded quads against Gmsh in the tests).
    Angles are measured in 3D, so a warped quad is judged by its true corner angles; a reflex
    corner (against the quad's signed-area normal) measures more than 180."""
    points = np.asarray(nodes, dtype=float)[np.asarray(quads, dtype=np.int64).reshape(-1, 4)]
    angle, lengths, corner_sicn = _corner_metrics(points, _gmsh_normal(points))
    sicn = corner_sicn.min(axis=1) if len(points) else np.zeros(0)
    diagonal = np.cross(points[:, 2] - points[:, 0], points[:, 3] - points[:, 1])
    area = 0.5 * np.linalg.norm(diagonal, axis=1)
    return angle, lengths, sicn, area


def triangle_metrics(nodes, triangles):
    """Angles (T, 3) deg, edge lengths (T, 3), SICN (T,), area (T,) of triangles.

    SICN of a straight triangle against the equilateral reference (Gmsh's minSICN), the mean
    ratio 4 sqrt(3) A / (a^2 + b^2 + c^2): 1 for an equilateral triangle, 0 for a sliver."""
    points = np.asarray(nodes, dtype=float)[np.asarray(triangles, dtype=np.int64).reshape(-1, 3)]
    angle, lengths, _ = _corner_metrics(points)
    area = 0.5 * np.linalg.norm(_element_normal(points), axis=1)
    squares = np.sum(lengths**2, axis=1)
    sicn = np.divide(4.0 * math.sqrt(3.0) * area, squares, out=np.zeros_like(area),
                     where=squares > 0)
    return angle, lengths, sicn, area


def eta(angles):
    """The seed paper's eta of quads from their (Q, 4) angles in degrees:
    max(1 - (2/pi) max_i |pi/2 - a_i|, 0)."""
    angles = np.asarray(angles, dtype=float).reshape(-1, 4)
    if not len(angles):
        return np.zeros(0)
    return np.maximum(1.0 - np.abs(90.0 - angles).max(axis=1) / 90.0, 0.0)


def _edge_ratio(lengths):
    longest = lengths.max(axis=1) if len(lengths) else np.zeros(0)
    shortest = lengths.min(axis=1) if len(lengths) else np.zeros(0)
    return np.divide(shortest, longest, out=np.zeros_like(longest), where=longest > 0)


def _measured_sicn(values, count):
    if values is None:
        return None
    values = np.asarray(values, dtype=float).reshape(-1)
    return values if len(values) == count and np.all(np.isfinite(values)) else None


def within_class_limits(min_angle, max_angle, edge_ratio, ratio_limit):
    """Whether elements conform: every angle in [CS_MIN_ANGLE, CS_MAX_ANGLE] and the edge ratio
    at least `ratio_limit` (CS_QUAD_RATIO or CS_TRIANGLE_RATIO, per element or for all), the
    limits inclusive (LIMIT_EPS)."""
    return ((min_angle >= CS_MIN_ANGLE - LIMIT_EPS) & (max_angle <= CS_MAX_ANGLE + LIMIT_EPS)
            & (edge_ratio >= ratio_limit - LIMIT_EPS))


def regular_quads(min_angle, max_angle):
    """Whether quads are regular (DOMAIN.md's xi): every angle strictly between
    REGULAR_MIN_ANGLE and REGULAR_MAX_ANGLE."""
    return (min_angle > REGULAR_MIN_ANGLE) & (max_angle < REGULAR_MAX_ANGLE)


def element_quality(mesh, options=None):
    """Measure every shell element of ``mesh`` (a ShellMesh); returns an ElementQuality.

    Uses the mesher's SICN (``mesh.quad_sicn`` / ``triangle_sicn``) when present, else computes
    it (same definition as Gmsh's minSICN, checked against Gmsh in the tests).

    A *degenerate* triangle has its smallest angle below ``options.degenerate_angle`` (default
    20 deg) or its edge ratio below ``options.degenerate_ratio`` (default 0.1). It is the
    marching front's signature of a geometry error: it sits where two plates overlap or fail to
    meet, which is what the user must see first. Quads are never called degenerate here (a
    collapsed quad fails the ``degenerate_elements`` conformity check instead)."""
    options = options or MeshOptions()
    q_angle, q_len, q_sicn, q_area = quad_metrics(mesh.nodes, mesh.quads)
    t_angle, t_len, t_sicn, t_area = triangle_metrics(mesh.nodes, mesh.triangles)
    n_quads, n_tris = len(q_angle), len(t_angle)
    measured_q = _measured_sicn(mesh.quad_sicn, n_quads)
    measured_t = _measured_sicn(mesh.triangle_sicn, n_tris)
    q_sicn = q_sicn if measured_q is None else measured_q
    t_sicn = t_sicn if measured_t is None else measured_t

    angles = np.full((n_quads + n_tris, 4), np.nan)
    angles[:n_quads] = q_angle
    angles[n_quads:, :3] = t_angle
    min_angle = np.concatenate([q_angle.min(axis=1) if n_quads else np.zeros(0),
                                t_angle.min(axis=1) if n_tris else np.zeros(0)])
    max_angle = np.concatenate([q_angle.max(axis=1) if n_quads else np.zeros(0),
                                t_angle.max(axis=1) if n_tris else np.zeros(0)])
    q_ratio, t_ratio = _edge_ratio(q_len), _edge_ratio(t_len)
    edge_ratio = np.concatenate([q_ratio, t_ratio])
    eta_all = np.concatenate([eta(q_angle), np.full(n_tris, np.nan)])

    conforming = within_class_limits(min_angle, max_angle, edge_ratio,
                                     np.repeat([CS_QUAD_RATIO, CS_TRIANGLE_RATIO],
                                               [n_quads, n_tris]))
    regular = np.zeros(n_quads + n_tris, dtype=bool)
    regular[:n_quads] = regular_quads(min_angle[:n_quads], max_angle[:n_quads])
    degenerate = np.zeros(n_quads + n_tris, dtype=bool)
    degenerate[n_quads:] = (min_angle[n_quads:] < options.degenerate_angle) | (
        t_ratio < options.degenerate_ratio)

    centroid = np.concatenate([
        mesh.nodes[mesh.quads].mean(axis=1) if n_quads else np.zeros((0, 3)),
        mesh.nodes[mesh.triangles].mean(axis=1) if n_tris else np.zeros((0, 3)),
    ])
    return ElementQuality(
        n_quads=n_quads,
        angles=angles,
        min_angle=min_angle,
        max_angle=max_angle,
        edge_ratio=edge_ratio,
        eta=eta_all,
        sicn=np.concatenate([q_sicn, t_sicn]),
        area=np.concatenate([q_area, t_area]),
        centroid=centroid,
        plate=np.concatenate([mesh.quad_plate, mesh.triangle_plate]).astype(np.int64),
        conforming=conforming,
        regular=regular,
        degenerate=degenerate,
    )


# --- grouped reductions --------------------------------------------------------------------------


class _Groups:
    """One sort of the group labels, reused for every per-group minimum and maximum."""

    def __init__(self, groups, n_groups):
        self.n_groups = n_groups
        self.order = np.argsort(groups, kind="stable")
        sorted_groups = groups[self.order]
        first = np.ones(len(sorted_groups), dtype=bool)
        first[1:] = sorted_groups[1:] != sorted_groups[:-1]
        self.start = np.flatnonzero(first)
        self.present = sorted_groups[self.start]

    def min(self, values):
        """Per-group minimum ignoring NaN (NaN where a group is empty or all NaN)."""
        out = np.full(self.n_groups, np.nan)
        if len(self.order):
            values = np.asarray(values, dtype=float)[self.order]
            out[self.present] = np.fmin.reduceat(values, self.start)
        return out

    def max(self, values):
        out = np.full(self.n_groups, np.nan)
        if len(self.order):
            values = np.asarray(values, dtype=float)[self.order]
            out[self.present] = np.fmax.reduceat(values, self.start)
        return out


def _number(value, digits=None):
    """A JSON-friendly Python float (None for NaN / infinite)."""
    value = float(value)
    if not math.isfinite(value):
        return None
    return round(value, digits) if digits is not None else value


def _grouped_indicators(quality, groups, n_groups):
    """Indicator arrays per group: the one definition used for the mesh and for each plate."""
    is_quad = quality.is_quad
    count = np.bincount(groups, minlength=n_groups).astype(float)
    quads = np.bincount(groups, weights=is_quad.astype(float), minlength=n_groups)
    triangles = count - quads

    def total(weights):
        return np.bincount(groups, weights=np.asarray(weights, dtype=float), minlength=n_groups)

    def ratio(num, den, scale=1.0):
        return np.divide(scale * num, den, out=np.full(n_groups, np.nan), where=den > 0)

    grouped = _Groups(groups, n_groups)
    eta_sum = total(np.where(is_quad, np.nan_to_num(quality.eta), 0.0))
    area = total(quality.area)
    return {
        "elements": count,
        "quads": quads,
        "triangles": triangles,
        "eta_bar": ratio(eta_sum, quads),
        "xi": ratio(total(quality.regular), count, 100.0),
        "tau": ratio(triangles, count, 100.0),
        "lambda": ratio(total(quality.conforming), count, 100.0),
        "sicn": ratio(total(quality.sicn), count),
        "min_sicn": grouped.min(quality.sicn),
        "area": area,
        "conforming_area": ratio(total(np.where(quality.conforming, quality.area, 0.0)), area,
                                 100.0),
        "regular": total(quality.regular),
        "conforming": total(quality.conforming),
        "non_conforming": total(~quality.conforming),
        "degenerate": total(quality.degenerate),
        "min_angle": grouped.min(quality.min_angle),
        "max_angle": grouped.max(quality.max_angle),
        "min_edge_ratio": grouped.min(quality.edge_ratio),
    }


_COUNT_KEYS = ("elements", "quads", "triangles", "regular", "conforming", "non_conforming",
               "degenerate")


def _indicator_dict(arrays, index):
    out = {}
    for key, values in arrays.items():
        if key in _COUNT_KEYS:
            out[key] = int(round(values[index]))
        else:
            out[key] = _number(values[index])
    return out


# --- summary ------------------------------------------------------------------------------------


def summary(mesh, quality=None, options=None):
    """The indicators of DOMAIN.md for the whole mesh, per plate, and the defect clusters.

    Returns a dict with: elements (quads + triangles), quads, triangles, nodes, beams,
    eta_bar (mean eta over quads, 0-1), xi (% of shell elements that are regular quads),
    tau (% triangles), lambda (% cs-conforming), sicn (mean, 0-1), min_sicn, area (mm2),
    conforming_area (% of the shell area that conforms), regular, conforming, non_conforming,
    degenerate (counts), min_angle, max_angle, min_edge_ratio, defect_clusters (count),
    plates ({plate id: the same indicators plus kind and thickness}) and defects (list, see
    ``defects``). A value with no element to measure (eta_bar of a mesh without quads) is None.
    """
    quality = quality if quality is not None else element_quality(mesh, options)
    groups = np.zeros(quality.n_elements, dtype=np.int64)
    out = _indicator_dict(_grouped_indicators(quality, groups, 1), 0)
    out["nodes"] = int(len(mesh.nodes))
    out["beams"] = int(len(mesh.beams))
    out["plates"] = plate_summary(mesh, quality)
    out["defects"] = defects(mesh, quality)
    out["defect_clusters"] = len(out["defects"])
    return out


def plate_summary(mesh, quality):
    """{plate id: indicators} for every plate of ``mesh.plate_ids`` (None where no element)."""
    n_plates = len(mesh.plate_ids)
    if not n_plates:
        return {}
    arrays = _grouped_indicators(quality, quality.plate, n_plates)
    thickness = np.asarray(mesh.plate_thickness, dtype=float)
    plates = {}
    for index, pid in enumerate(mesh.plate_ids):
        entry = {"kind": mesh.plate_kind[index] if index < len(mesh.plate_kind) else None,
                 "thickness": _number(thickness[index]) if index < len(thickness) else None}
        entry.update(_indicator_dict(arrays, index))
        plates[str(pid)] = entry
    return plates


def worst_plates(plates, limit=50):
    """Plate ids ordered worst first: most non-conforming elements, then lowest lambda."""
    def key(item):
        pid, entry = item
        lam = entry.get("lambda")
        return (-entry.get("non_conforming", 0), 101.0 if lam is None else lam, pid)
    return [pid for pid, _ in sorted(plates.items(), key=key)[:limit]]


# --- defect clusters -----------------------------------------------------------------------------


def _components_numpy(n_vertices, u, v):
    """Connected component labels by vectorised hooking and pointer jumping (no scipy)."""
    labels = np.arange(n_vertices, dtype=np.int64)
    while True:
        lu, lv = labels[u], labels[v]
        low = np.minimum(lu, lv)
        hooked = labels.copy()
        np.minimum.at(hooked, lu, low)
        np.minimum.at(hooked, lv, low)
        while True:
            jumped = hooked[hooked]
            if np.array_equal(jumped, hooked):
                break
            hooked = jumped
        if np.array_equal(hooked, labels):
            return labels
        labels = hooked


SCIPY_FROM = 50_000  # graph vertices from which scipy's labelling beats importing it (0.06 s)


def _labels(n_vertices, u, v):
    """Connected component labels: numpy's for small graphs (a defect set of a few thousand
    elements is labelled in milliseconds, less than scipy.sparse takes to import), scipy's
    for large ones or when scipy is already loaded. Both label each component by its lowest
    vertex, so ``cluster_labels`` numbers the clusters the same either way."""
    if n_vertices < SCIPY_FROM and "scipy.sparse.csgraph" not in sys.modules:
        return _components_numpy(n_vertices, u, v)
    return _components(n_vertices, u, v)


def _components(n_vertices, u, v):
    try:
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components
    except ImportError:
        return _components_numpy(n_vertices, u, v)
    graph = coo_matrix((np.ones(len(u), dtype=np.int8), (u, v)), shape=(n_vertices, n_vertices))
    return connected_components(graph, directed=False)[1].astype(np.int64)


def _shell_nodes(mesh, selected, n_quads):
    """(element, node) incidence pairs of the selected shell indices."""
    quads = selected[selected < n_quads]
    tris = selected[selected >= n_quads] - n_quads
    elements = np.concatenate([np.repeat(quads, 4), np.repeat(tris + n_quads, 3)])
    nodes = np.concatenate([mesh.quads[quads].reshape(-1), mesh.triangles[tris].reshape(-1)])
    return elements, nodes


def cluster_labels(mesh, selected, n_quads):
    """Component label (0..K-1) of each of the selected shell indices (taken sorted and unique),
    elements joined when they share a node."""
    selected = np.unique(np.asarray(selected, dtype=np.int64))
    if not len(selected):
        return np.zeros(0, dtype=np.int64)
    elements, nodes = _shell_nodes(mesh, selected, n_quads)
    local = np.searchsorted(selected, elements)  # selected is sorted
    used, node_local = np.unique(nodes, return_inverse=True)
    labels = _labels(len(selected) + len(used), local, len(selected) + node_local)
    return np.unique(labels[: len(selected)], return_inverse=True)[1].astype(np.int64)


def defects(mesh, quality):
    """Clusters of non-conforming elements (joined through shared nodes), worst first.

    Worst means most elements; among equal sizes, the lowest minimum SICN, then the smallest
    angle. Each cluster: rank (1 = worst), elements, quads, triangles, degenerate (triangles),
    area, centre (area-weighted, [x, y, z]), radius (largest distance from the centre to a node
    of the cluster), plates (ids touched), worst_eta (lowest eta of its quads, None if it has
    none), min_angle, max_angle, min_edge_ratio, min_sicn, element_indices (shell indices)."""
    bad = np.flatnonzero(~quality.conforming)
    if not len(bad):
        return []
    n_quads = quality.n_quads
    labels = cluster_labels(mesh, bad, n_quads)
    k = int(labels.max()) + 1
    count = np.bincount(labels, minlength=k)
    area_el = quality.area[bad]
    area = np.bincount(labels, weights=area_el, minlength=k)
    centroid = quality.centroid[bad]
    plain = np.stack([np.bincount(labels, weights=centroid[:, c], minlength=k) for c in range(3)],
                     axis=1) / count[:, None]
    weighted = np.stack([np.bincount(labels, weights=centroid[:, c] * area_el, minlength=k)
                         for c in range(3)], axis=1)
    centre = np.where(area[:, None] > 0, weighted / np.where(area > 0, area, 1.0)[:, None], plain)

    elements, nodes = _shell_nodes(mesh, bad, n_quads)
    node_label = labels[np.searchsorted(bad, elements)]
    distance = np.linalg.norm(mesh.nodes[nodes] - centre[node_label], axis=1)
    radius = _Groups(node_label, k).max(distance)

    is_quad = bad < n_quads
    quads = np.bincount(labels, weights=is_quad.astype(float), minlength=k)
    degenerate = np.bincount(labels, weights=quality.degenerate[bad].astype(float), minlength=k)
    grouped = _Groups(labels, k)
    worst_eta = grouped.min(quality.eta[bad])
    min_angle = grouped.min(quality.min_angle[bad])
    max_angle = grouped.max(quality.max_angle[bad])
    min_ratio = grouped.min(quality.edge_ratio[bad])
    min_sicn = grouped.min(quality.sicn[bad])

    n_plates = max(len(mesh.plate_ids), 1)
    pairs = np.unique(labels * n_plates + quality.plate[bad])
    pair_label, pair_plate = pairs // n_plates, pairs % n_plates
    pair_start = np.searchsorted(pair_label, np.arange(k + 1))
    member_start = np.r_[grouped.start, len(labels)]
    members = bad[grouped.order]

    ranking = np.lexsort((np.nan_to_num(min_angle), np.nan_to_num(min_sicn), -count))
    out = []
    for rank, c in enumerate(ranking, start=1):
        plate_index = pair_plate[pair_start[c]:pair_start[c + 1]]
        out.append({
            "rank": rank,
            "elements": int(count[c]),
            "quads": int(quads[c]),
            "triangles": int(count[c] - quads[c]),
            "degenerate": int(degenerate[c]),
            "area": _number(area[c]),
            "centre": [_number(x) for x in centre[c]],
            "radius": _number(radius[c]),
            "plates": [str(mesh.plate_ids[p]) if p < len(mesh.plate_ids) else str(int(p))
                       for p in plate_index],
            "worst_eta": _number(worst_eta[c]),
            "min_angle": _number(min_angle[c]),
            "max_angle": _number(max_angle[c]),
            "min_edge_ratio": _number(min_ratio[c]),
            "min_sicn": _number(min_sicn[c]),
            "element_indices": members[member_start[c]:member_start[c + 1]].tolist(),
        })
    return out


# --- conformity ---------------------------------------------------------------------------------


def _check(failures, examples, **extra):
    out = {"passed": int(failures) == 0, "count": int(failures),
           "examples": examples[:MAX_EXAMPLES]}
    out.update(extra)
    return out


def _xyz(point):
    return [_number(x) for x in point]


def _edge_keys(edges, n_nodes):
    edges = np.sort(np.asarray(edges, dtype=np.int64).reshape(-1, 2), axis=1)
    return edges[:, 0] * np.int64(n_nodes) + edges[:, 1]


def model_size(mesh):
    """Diagonal of the nodes' bounding box (1 when the mesh has no extent)."""
    if not len(mesh.nodes):
        return 1.0
    size = float(np.linalg.norm(mesh.nodes.max(axis=0) - mesh.nodes.min(axis=0)))
    return size if size > 0 else 1.0


def _hanging_nodes(mesh):
    n = max(len(mesh.nodes), 1)
    q, t = mesh.quads, mesh.triangles
    edges = np.concatenate([
        np.stack([q, np.roll(q, -1, axis=1)], axis=2).reshape(-1, 2),
        np.stack([t, np.roll(t, -1, axis=1)], axis=2).reshape(-1, 2),
    ])
    plates = np.concatenate([np.repeat(mesh.quad_plate, 4), np.repeat(mesh.triangle_plate, 3)])
    if not len(edges):
        return _check(0, [])
    keys = _edge_keys(edges, n)
    order = np.argsort(keys, kind="stable")
    sorted_keys, sorted_plates = keys[order], plates[order]
    start = np.flatnonzero(np.r_[True, sorted_keys[1:] != sorted_keys[:-1]])
    uses = np.diff(np.r_[start, len(keys)])
    low = np.minimum.reduceat(sorted_plates, start)
    high = np.maximum.reduceat(sorted_plates, start)
    unique_keys = sorted_keys[start]
    curves = mesh.curve_edges
    curves = curves[(curves >= 0).all(axis=1) & (curves < n).all(axis=1)]
    on_curve = np.isin(unique_keys, _edge_keys(curves, n))
    inner_ok = (uses == 2) & (low == high)
    failing = np.flatnonzero(~on_curve & ~inner_ok)
    examples = []
    for f in failing[:MAX_EXAMPLES]:
        a, b = int(unique_keys[f] // n), int(unique_keys[f] % n)
        plate_index = np.unique(sorted_plates[start[f]:start[f] + uses[f]])
        examples.append({
            "nodes": [a, b],
            "uses": int(uses[f]),
            "plates": [str(mesh.plate_ids[p]) if p < len(mesh.plate_ids) else str(int(p))
                       for p in plate_index],
            "midpoint": _xyz(0.5 * (mesh.nodes[a] + mesh.nodes[b])),
        })
    return _check(len(failing), examples)


def _used_nodes(mesh):
    used = np.zeros(len(mesh.nodes), dtype=bool)
    for array in (mesh.quads, mesh.triangles, mesh.beams):
        flat = array.reshape(-1)
        used[flat[(flat >= 0) & (flat < len(used))]] = True
    return used


def _response_nodes(mesh, response_points, tolerance):
    used = _used_nodes(mesh)
    examples, failures = [], 0
    for pid, node in sorted(mesh.response_nodes.items(), key=lambda item: str(item[0])):
        node = int(node)
        reason, distance = None, None
        if not 0 <= node < len(mesh.nodes):
            reason = "node index {} does not exist".format(node)
        elif not used[node]:
            reason = "node {} is used by no element".format(node)
        elif response_points is not None and pid in response_points:
            distance = float(np.linalg.norm(mesh.nodes[node] - np.asarray(response_points[pid])))
            if distance > tolerance:
                reason = "node {} lies {:.6g} from the point".format(node, distance)
        if reason:
            failures += 1
            examples.append({"point": str(pid), "node": node, "reason": reason,
                             "distance": _number(distance) if distance is not None else None})
    for pid in sorted(set(response_points or {}) - set(mesh.response_nodes), key=str):
        failures += 1
        examples.append({"point": str(pid), "node": None, "reason": "no mesh node",
                         "distance": None, "position": _xyz(response_points[pid])})
    return _check(failures, examples)


def _beam_nodes(mesh):
    beams = mesh.beams
    if not len(beams):
        return _check(0, [], exempt_rods=[])
    shell = np.zeros(len(mesh.nodes), dtype=bool)
    shell[mesh.quads.reshape(-1)] = True
    shell[mesh.triangles.reshape(-1)] = True
    on_shell = shell[beams]
    n_rods = max(len(mesh.rod_ids), int(mesh.beam_rod.max()) + 1 if len(mesh.beam_rod) else 0)
    lying = np.bincount(mesh.beam_rod, weights=on_shell.all(axis=1), minlength=n_rods) > 0
    has_beams = np.bincount(mesh.beam_rod, minlength=n_rods) > 0
    exempt = np.flatnonzero(has_beams & ~lying)
    failing = np.flatnonzero(~on_shell.all(axis=1) & lying[mesh.beam_rod])

    def rod_name(r):
        return str(mesh.rod_ids[r]) if r < len(mesh.rod_ids) else str(int(r))

    examples = []
    for b in failing[:MAX_EXAMPLES]:
        a, c = int(beams[b, 0]), int(beams[b, 1])
        examples.append({
            "beam": int(b),
            "rod": rod_name(mesh.beam_rod[b]),
            "nodes": [a, c],
            "missing": [int(x) for x in (a, c) if not shell[x]],
            "midpoint": _xyz(0.5 * (mesh.nodes[a] + mesh.nodes[c])),
        })
    return _check(len(failing), examples, exempt_rods=[rod_name(r) for r in exempt])


def duplicate_pairs(nodes, tolerance):
    """Pairs (i, j) of nodes closer than ``tolerance``: 8 staggered grids of cell 2 * tolerance
    (two points that close share a cell in at least one), neighbours in each grid's sort order
    compared exactly. Groups of more than 4 nodes in one cell may miss pairs (never seen)."""
    nodes = np.asarray(nodes, dtype=float).reshape(-1, 3)
    if len(nodes) < 2 or tolerance <= 0:
        return np.zeros((0, 2), dtype=np.int64)
    cell = 2.0 * tolerance
    base = np.floor((nodes - nodes.min(axis=0)) / cell).astype(np.int64)
    span = base.max(axis=0) + 2
    found = []
    for shift in range(8):
        offset = np.array([(shift >> axis) & 1 for axis in range(3)])
        shifted = np.floor((nodes - nodes.min(axis=0)) / cell + 0.5 * offset).astype(np.int64)
        key = (shifted[:, 0] * span[1] + shifted[:, 1]) * span[2] + shifted[:, 2]
        order = np.argsort(key, kind="stable")
        sorted_key = key[order]
        for step in (1, 2, 3):
            same = np.flatnonzero(sorted_key[step:] == sorted_key[:-step])
            if not len(same):
                break
            i, j = order[same], order[same + step]
            close = np.linalg.norm(nodes[i] - nodes[j], axis=1) < tolerance
            found.append(np.stack([np.minimum(i, j), np.maximum(i, j)], axis=1)[close])
    if not found:
        return np.zeros((0, 2), dtype=np.int64)
    return np.unique(np.concatenate(found), axis=0)


def _duplicate_nodes(mesh):
    used = np.flatnonzero(_used_nodes(mesh))
    tolerance = DUPLICATE_RELATIVE * model_size(mesh)
    pairs = used[duplicate_pairs(mesh.nodes[used], tolerance)] if len(used) else np.zeros((0, 2))
    examples = []
    for a, b in pairs[:MAX_EXAMPLES]:
        examples.append({"nodes": [int(a), int(b)],
                         "distance": _number(np.linalg.norm(mesh.nodes[a] - mesh.nodes[b])),
                         "position": _xyz(mesh.nodes[a])})
    return _check(len(pairs), examples, tolerance=_number(tolerance))


def _degenerate_elements(mesh, quality):
    n_quads = len(mesh.quads)
    size = model_size(mesh)
    tiny_area = 1e-12 * size * size
    q, t = np.sort(mesh.quads, axis=1), np.sort(mesh.triangles, axis=1)
    repeated = np.concatenate([(q[:, 1:] == q[:, :-1]).any(axis=1),
                               (t[:, 1:] == t[:, :-1]).any(axis=1)])
    vectors = np.concatenate([
        0.5 * _element_normal(mesh.nodes[mesh.quads]) if n_quads else np.zeros((0, 3)),
        0.5 * _element_normal(mesh.nodes[mesh.triangles]) if len(t) else np.zeros((0, 3)),
    ])
    plate = quality.plate
    n_plates = max(len(mesh.plate_ids), int(plate.max()) + 1 if len(plate) else 0, 1)
    counted = np.where(repeated[:, None], 0.0, vectors)  # a collapsed element has no say
    plate_normal = _unit(np.stack([np.bincount(plate, weights=counted[:, c], minlength=n_plates)
                                   for c in range(3)], axis=1).astype(float))
    signed_area = np.einsum("ec,ec->e", vectors, plate_normal[plate])
    zero = quality.area <= tiny_area
    inverted = ~zero & (signed_area <= tiny_area)
    folded = ~zero & ~inverted & (quality.sicn <= 0.0)
    reasons = [(repeated, "repeated nodes"), (zero & ~repeated, "zero area"),
               (inverted & ~repeated, "inverted against its plate"),
               (folded & ~repeated, "negative corner Jacobian")]
    failing = repeated | zero | inverted | folded
    examples = []
    for mask, reason in reasons:
        for e in np.flatnonzero(mask)[:MAX_EXAMPLES]:
            examples.append({
                "element": int(e),
                "kind": "quad" if e < n_quads else "triangle",
                "plate": str(mesh.plate_ids[plate[e]]) if plate[e] < len(mesh.plate_ids)
                else str(int(plate[e])),
                "reason": reason,
                "centroid": _xyz(quality.centroid[e]),
            })
    return _check(int(failing.sum()), examples)


def check_conformity(mesh, response_points=None, tolerance=1.0, quality=None):
    """Named checks of mesh conformity, each {"passed", "count", "examples", "description"}.

    - hanging_nodes: every shell edge is used by exactly two elements of one plate, or lies on
      ``mesh.curve_edges`` (so an edge used once, or by elements of different plates, must be on
      a geometric curve). count: failing edges.
    - response_nodes: every entry of ``mesh.response_nodes`` names an existing node used by a
      shell element or beam; with ``response_points`` ({id: (x, y, z)}, the dictionary's), every
      point has a node, within ``tolerance`` (mm; default the 1 mm Boolean tolerance).
    - beam_nodes: every beam node is a shell node. Exempt: rods none of whose beams has both
      nodes on shells, i.e. free edges and pillars lying on no plate; they are listed in
      ``exempt_rods`` (a stiffener that missed its plate altogether shows up there).
      count: failing beams.
    - duplicate_nodes: no two used nodes closer than 1e-6 times the model size (a seam that
      looks closed but is not connected). count: pairs; ``tolerance`` holds the distance used.
    - degenerate_elements: no element with repeated nodes, zero area, area inverted against its
      plate's mean normal, or a negative corner Jacobian (SICN <= 0).
    """
    quality = quality if quality is not None else element_quality(mesh)
    checks = {
        "hanging_nodes": _hanging_nodes(mesh),
        "response_nodes": _response_nodes(mesh, response_points, tolerance),
        "beam_nodes": _beam_nodes(mesh),
        "duplicate_nodes": _duplicate_nodes(mesh),
        "degenerate_elements": _degenerate_elements(mesh, quality),
    }
    for name, entry in checks.items():
        entry["description"] = CHECK_DESCRIPTIONS[name]
    return checks


def all_passed(checks):
    """True when every check of ``check_conformity`` passed."""
    return all(entry["passed"] for entry in checks.values())
