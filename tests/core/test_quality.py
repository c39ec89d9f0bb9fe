"""Element quality, indicators, defect clusters and conformity checks on hand-built meshes, and
SICN against Gmsh's own minSICN."""

import math

import numpy as np
import pytest

from freecad_shipmesh.core import quality
from freecad_shipmesh.core.mesh import ShellMesh
from freecad_shipmesh.core.options import MeshOptions

SQRT3 = math.sqrt(3.0)


def make_mesh(nodes, quads=(), triangles=(), quad_plate=None, triangle_plate=None, beams=(),
              beam_rod=None, plate_ids=None, rod_ids=None, curve_edges=None,
              response_nodes=None):
    """A ShellMesh from lists; plates default to one plate "P0", rods to one per beam."""
    quads = np.asarray(quads, dtype=np.int64).reshape(-1, 4)
    triangles = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    beams = np.asarray(beams, dtype=np.int64).reshape(-1, 2)
    quad_plate = np.zeros(len(quads), dtype=np.int64) if quad_plate is None else quad_plate
    triangle_plate = (np.zeros(len(triangles), dtype=np.int64) if triangle_plate is None
                      else triangle_plate)
    n_plates = max([0, *np.asarray(quad_plate).tolist(), *np.asarray(triangle_plate).tolist()]) + 1
    plate_ids = plate_ids or ["P{}".format(i) for i in range(n_plates)]
    beam_rod = np.arange(len(beams)) if beam_rod is None else beam_rod
    n_rods = max([0, *np.asarray(beam_rod).tolist()]) + 1 if len(beams) else 0
    rod_ids = rod_ids or ["R{}".format(i) for i in range(n_rods)]
    return ShellMesh(
        nodes=np.asarray(nodes, dtype=float).reshape(-1, 3), quads=quads, triangles=triangles,
        beams=beams, quad_plate=quad_plate, triangle_plate=triangle_plate, beam_rod=beam_rod,
        plate_ids=plate_ids, plate_kind=["plate"] * len(plate_ids),
        plate_thickness=np.full(len(plate_ids), np.nan), rod_ids=rod_ids,
        rod_kind=["stiffener"] * len(rod_ids), curve_edges=curve_edges,
        response_nodes=response_nodes or {},
    )


def boundary_edges(mesh):
    """Edges used once: the outline, to pass as curve_edges of a one-plate mesh."""
    q, t = mesh.quads, mesh.triangles
    edges = np.concatenate([np.stack([q, np.roll(q, -1, 1)], 2).reshape(-1, 2),
                            np.stack([t, np.roll(t, -1, 1)], 2).reshape(-1, 2)])
    edges = np.sort(edges, axis=1)
    unique, counts = np.unique(edges, axis=0, return_counts=True)
    return unique[counts == 1]


def grid(nx, ny, origin=(0.0, 0.0), size=1.0):
    """Nodes and quads of an nx x ny grid of squares in the plane z = 0."""
    x, y = np.meshgrid(np.arange(nx + 1) * size + origin[0], np.arange(ny + 1) * size + origin[1],
                       indexing="ij")
    nodes = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    n00 = (i * (ny + 1) + j).ravel()
    quads = np.stack([n00, n00 + ny + 1, n00 + ny + 2, n00 + 1], axis=1)
    return nodes, quads


UNIT_SQUARE = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]


def rhombus(angle_deg, origin=(0.0, 0.0)):
    a = math.radians(angle_deg)
    ox, oy = origin
    return [[ox, oy, 0], [ox + 1, oy, 0], [ox + 1 + math.cos(a), oy + math.sin(a), 0],
            [ox + math.cos(a), oy + math.sin(a), 0]]


# --- single elements ---------------------------------------------------------------------------


def test_unit_square_is_perfect():
    q = quality.element_quality(make_mesh(UNIT_SQUARE, quads=[[0, 1, 2, 3]]))
    assert np.allclose(q.angles[0], 90.0)
    assert q.eta[0] == pytest.approx(1.0)
    assert q.edge_ratio[0] == pytest.approx(1.0)
    assert q.sicn[0] == pytest.approx(1.0)
    assert q.area[0] == pytest.approx(1.0)
    assert q.regular[0] and q.conforming[0] and not q.degenerate[0]


def test_rhombus_30_degrees():
    q = quality.element_quality(make_mesh(rhombus(30.0), quads=[[0, 1, 2, 3]]))
    assert np.allclose(q.angles[0], [30.0, 150.0, 30.0, 150.0])
    # eta = 1 - (2/pi) * |pi/2 - pi/6| = 1 - (2/pi)(pi/3) = 1/3
    assert q.eta[0] == pytest.approx(1.0 / 3.0)
    # corner SICN 2 |e1 x e2| / (|e1|^2 + |e2|^2) = 2 sin 30 / 2
    assert q.sicn[0] == pytest.approx(0.5)
    assert q.area[0] == pytest.approx(0.5)
    assert not q.conforming[0] and not q.regular[0]


def test_long_rectangle_fails_on_edge_ratio_only():
    nodes = [[0, 0, 0], [4, 0, 0], [4, 1, 0], [0, 1, 0]]
    q = quality.element_quality(make_mesh(nodes, quads=[[0, 1, 2, 3]]))
    assert q.edge_ratio[0] == pytest.approx(0.25)
    assert q.eta[0] == pytest.approx(1.0)
    assert q.regular[0]  # every angle is 90: regular, yet not class-conforming
    assert not q.conforming[0]
    assert q.sicn[0] == pytest.approx(2 * 4 / 17)


def test_class_limits_are_inclusive():
    nodes = [[0, 0, 0], [3, 0, 0], [3, 1, 0], [0, 1, 0]]
    assert quality.element_quality(make_mesh(nodes, quads=[[0, 1, 2, 3]])).conforming[0]
    q45 = quality.element_quality(make_mesh(rhombus(45.0), quads=[[0, 1, 2, 3]]))
    assert q45.conforming[0] and q45.eta[0] == pytest.approx(0.5)
    q44 = quality.element_quality(make_mesh(rhombus(44.9), quads=[[0, 1, 2, 3]]))
    assert not q44.conforming[0]


def test_the_mesher_chooses_faces_by_the_limits_the_report_measures():
    """A 0.3 x 0.1 rectangle 1e5 mm from the origin: its edge ratio rounds 3e-12 under 1/3.
    The report calls it conforming (the limits inclusive, quality.LIMIT_EPS), and so does the
    face score by which the mesher picks among a face's meshes (core.mesher.surface_scores)."""
    from freecad_shipmesh.core import mesher

    x, y, w = 1e5 + 0.1, 0.2, 0.3
    nodes = np.array([[x, y, 0.0], [x + w, y, 0.0], [x + w, y + w / 3, 0.0], [x, y + w / 3, 0.0]])
    q = quality.element_quality(make_mesh(nodes, quads=[[0, 1, 2, 3]]))
    assert q.edge_ratio[0] < quality.CS_QUAD_RATIO and q.conforming[0]
    known = (np.arange(1, 5), nodes)  # the four corners as 1D mesh nodes, Gmsh tags 1-4
    snapshot = (np.zeros(0, dtype=np.int64), np.zeros((0, 3)),
                np.array([[1, 2, 3, 4]]), np.zeros((0, 3), dtype=np.int64))
    defects = {}
    mesher.surface_scores({7: snapshot}, known, defects)
    assert defects == {7: 0}


def test_regular_is_strict():
    assert not quality.element_quality(make_mesh(rhombus(80.0), quads=[[0, 1, 2, 3]])).regular[0]
    assert quality.element_quality(make_mesh(rhombus(80.5), quads=[[0, 1, 2, 3]])).regular[0]


def test_equilateral_triangle():
    nodes = [[0, 0, 0], [1, 0, 0], [0.5, SQRT3 / 2, 0]]
    q = quality.element_quality(make_mesh(nodes, triangles=[[0, 1, 2]]))
    assert np.allclose(q.angles[0, :3], 60.0) and np.isnan(q.angles[0, 3])
    assert q.sicn[0] == pytest.approx(1.0)
    assert q.edge_ratio[0] == pytest.approx(1.0)
    assert np.isnan(q.eta[0])
    assert q.conforming[0] and not q.regular[0] and not q.degenerate[0]


def test_sliver_triangle_is_degenerate():
    nodes = [[0, 0, 0], [1, 0, 0], [0.5, 0.02, 0]]
    q = quality.element_quality(make_mesh(nodes, triangles=[[0, 1, 2]]))
    assert q.min_angle[0] == pytest.approx(math.degrees(math.atan(0.04)), rel=1e-9)
    assert q.degenerate[0] and not q.conforming[0]
    area, squares = 0.01, 1.0 + 2 * (0.25 + 0.0004)
    assert q.sicn[0] == pytest.approx(4 * SQRT3 * area / squares)


def test_degenerate_thresholds_come_from_options():
    # right isosceles triangle: min angle 45, edge ratio 1/sqrt(2)
    mesh = make_mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], triangles=[[0, 1, 2]])
    assert not quality.element_quality(mesh).degenerate[0]
    assert quality.element_quality(mesh, MeshOptions(degenerate_angle=50.0)).degenerate[0]
    assert quality.element_quality(mesh, MeshOptions(degenerate_ratio=0.8)).degenerate[0]


def test_warped_quad_angles_are_measured_in_3d():
    h = 0.5
    nodes = [[0, 0, 0], [1, 0, 0], [1, 1, h], [0, 1, 0]]
    q = quality.element_quality(make_mesh(nodes, quads=[[0, 1, 2, 3]]))
    # corner 2: edges (-1, 0, -h) and (0, -1, -h)
    expected = math.degrees(math.acos(h * h / (1 + h * h)))
    assert q.angles[0, 2] == pytest.approx(expected)
    assert q.angles[0, 0] == pytest.approx(90.0)


def test_reflex_quad_has_negative_sicn():
    nodes = [[0, 0, 0], [2, 0, 0], [0.5, 0.5, 0], [0, 2, 0]]
    q = quality.element_quality(make_mesh(nodes, quads=[[0, 1, 2, 3]]))
    assert q.angles[0, 2] == pytest.approx(360.0 - math.degrees(math.acos(-0.6)))
    assert q.angles[0].sum() == pytest.approx(360.0)
    assert q.sicn[0] == pytest.approx(-0.8)  # Gmsh's value for this quad
    assert q.eta[0] == 0.0 and not q.conforming[0]


def test_measured_sicn_is_used_when_present():
    mesh = make_mesh(UNIT_SQUARE, quads=[[0, 1, 2, 3]])
    mesh.quad_sicn = np.array([0.25])
    mesh.triangle_sicn = np.zeros(0)
    assert quality.element_quality(mesh).sicn[0] == pytest.approx(0.25)


def test_empty_mesh():
    mesh = make_mesh(np.zeros((0, 3)))
    s = quality.summary(mesh)
    assert s["elements"] == 0 and s["eta_bar"] is None and s["defects"] == []
    assert quality.all_passed(quality.check_conformity(mesh))


# --- summary -----------------------------------------------------------------------------------


def mixed_mesh():
    """Plate P0: four unit squares (2 x 2 grid). Plate P1, apart: a 30 degree rhombus, two right
    isosceles triangles forming a unit square, a sliver triangle."""
    nodes, quads = grid(2, 2)
    nodes = nodes.tolist()
    base = len(nodes)
    nodes += rhombus(30.0, origin=(10.0, 0.0))
    rh = [base, base + 1, base + 2, base + 3]
    base = len(nodes)
    nodes += [[20, 0, 0], [21, 0, 0], [21, 1, 0], [20, 1, 0]]
    tris = [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    base = len(nodes)
    nodes += [[30, 0, 0], [31, 0, 0], [30.5, 0.02, 0]]
    tris.append([base, base + 1, base + 2])
    return make_mesh(nodes, quads=np.concatenate([quads, [rh]]), triangles=tris,
                     quad_plate=[0, 0, 0, 0, 1], triangle_plate=[1, 1, 1])


def test_summary_percentages_by_hand():
    mesh = mixed_mesh()
    s = quality.summary(mesh)
    assert (s["elements"], s["quads"], s["triangles"]) == (8, 5, 3)
    assert s["nodes"] == len(mesh.nodes) and s["beams"] == 0
    assert s["eta_bar"] == pytest.approx((4 * 1.0 + 1.0 / 3.0) / 5)
    assert s["xi"] == pytest.approx(100 * 4 / 8)
    assert s["tau"] == pytest.approx(100 * 3 / 8)
    assert s["lambda"] == pytest.approx(100 * 6 / 8)  # squares and the two right triangles
    sliver = 4 * SQRT3 * 0.01 / (1.0 + 2 * (0.25 + 0.0004))
    assert s["sicn"] == pytest.approx((4 + 0.5 + 2 * SQRT3 / 2 + sliver) / 8)
    assert s["min_sicn"] == pytest.approx(sliver)
    assert s["non_conforming"] == 2 and s["degenerate"] == 1
    assert s["conforming_area"] == pytest.approx(100 * 5.0 / 5.51)
    p0, p1 = s["plates"]["P0"], s["plates"]["P1"]
    assert (p0["elements"], p0["xi"], p0["lambda"], p0["eta_bar"]) == (4, 100.0, 100.0, 1.0)
    assert p1["elements"] == 4 and p1["quads"] == 1 and p1["triangles"] == 3
    assert p1["lambda"] == pytest.approx(50.0) and p1["tau"] == pytest.approx(75.0)
    assert p1["eta_bar"] == pytest.approx(1.0 / 3.0) and p1["xi"] == 0.0
    assert quality.worst_plates(s["plates"]) == ["P1", "P0"]


def test_plate_without_elements_reports_none():
    mesh = make_mesh(UNIT_SQUARE, quads=[[0, 1, 2, 3]], plate_ids=["A", "B"])
    plates = quality.summary(mesh)["plates"]
    assert plates["B"]["elements"] == 0 and plates["B"]["eta_bar"] is None
    assert plates["A"]["eta_bar"] == 1.0


# --- defects -----------------------------------------------------------------------------------


def two_defect_mesh():
    """A 10 x 3 grid of squares whose first three cells of the middle row are sheared to
    30 degree parallelograms (one patch of 3), plus a separate sliver triangle (a patch of 1)."""
    nodes, quads = grid(10, 3)
    nodes = nodes.copy()
    shear = 1.0 / math.tan(math.radians(30.0))
    # shear the top edge of cells (0..2, row 1): move nodes (i, 2) for i = 0..3 by `shear` in x
    top = np.array([i * 4 + 2 for i in range(4)])
    nodes[top, 0] += shear
    sliver_base = len(nodes)
    nodes = np.concatenate([nodes, [[50, 0, 0], [51, 0, 0], [50.5, 0.02, 0]]])
    return make_mesh(nodes, quads=quads, triangles=[[sliver_base, sliver_base + 1,
                                                     sliver_base + 2]],
                     quad_plate=np.zeros(len(quads), dtype=np.int64), triangle_plate=[1]), top


def test_two_separate_patches_give_two_clusters_worst_first():
    mesh, top = two_defect_mesh()
    q = quality.element_quality(mesh)
    d = quality.summary(mesh, q)["defects"]
    assert len(d) == 2
    assert [c["rank"] for c in d] == [1, 2]
    big, small = d
    # the shear also distorts the neighbouring cells of rows 0 and 2 that share the moved nodes
    assert big["elements"] == int((~q.conforming[: q.n_quads]).sum())
    assert big["elements"] >= 3 and big["plates"] == ["P0"] and big["triangles"] == 0
    assert small["elements"] == 1 and small["triangles"] == 1 and small["degenerate"] == 1
    assert small["plates"] == ["P1"] and small["worst_eta"] is None
    assert small["centre"] == pytest.approx([50.5, 0.02 / 3, 0.0])
    assert small["area"] == pytest.approx(0.01)
    assert small["radius"] == pytest.approx(math.hypot(0.5, 0.02 / 3))
    members = np.array(big["element_indices"])
    assert np.all(~q.conforming[members])
    weights = q.area[members]
    assert big["centre"] == pytest.approx(
        (q.centroid[members] * weights[:, None]).sum(axis=0) / weights.sum())
    assert big["area"] == pytest.approx(weights.sum())
    assert big["worst_eta"] == pytest.approx(np.nanmin(q.eta[members]))


def test_cluster_sizes_of_an_isolated_patch():
    """Three sheared cells alone (no neighbours distorted): one cluster of exactly 3."""
    shear = 1.0 / math.tan(math.radians(30.0))
    nodes = [[i, 0, 0] for i in range(4)] + [[i + shear, 1, 0] for i in range(4)]
    quads = [[i, i + 1, i + 5, i + 4] for i in range(3)]
    nodes += [[100, 0, 0], [101, 0, 0], [101, 1, 0], [100, 1, 0]]
    quads.append([8, 9, 10, 11])
    mesh = make_mesh(nodes, quads=quads)
    d = quality.summary(mesh)["defects"]
    assert len(d) == 1
    c = d[0]
    assert c["elements"] == 3 and c["area"] == pytest.approx(3.0)
    assert c["centre"] == pytest.approx([1.5 + shear / 2, 0.5, 0.0])
    corners = np.array(nodes[:8], dtype=float)
    assert c["radius"] == pytest.approx(np.linalg.norm(corners - c["centre"], axis=1).max())
    assert c["worst_eta"] == pytest.approx(1.0 / 3.0)
    assert c["min_angle"] == pytest.approx(30.0) and c["max_angle"] == pytest.approx(150.0)
    assert c["element_indices"] == [0, 1, 2]


def test_elements_touching_at_one_node_are_one_cluster():
    nodes = rhombus(30.0) + rhombus(30.0, origin=(1.0 + math.cos(math.radians(30)),
                                                  math.sin(math.radians(30))))
    mesh = make_mesh(nodes, quads=[[0, 1, 2, 3], [4, 5, 6, 7]])
    mesh.quads[1, 0] = 2  # share node 2 instead of a coincident copy
    assert len(quality.summary(mesh)["defects"]) == 1


def test_equal_sizes_rank_by_lowest_sicn():
    nodes = rhombus(40.0) + rhombus(20.0, origin=(10.0, 0.0))
    mesh = make_mesh(nodes, quads=[[0, 1, 2, 3], [4, 5, 6, 7]])
    d = quality.summary(mesh)["defects"]
    assert [c["element_indices"] for c in d] == [[1], [0]]


def test_numpy_components_match_scipy():
    rng = np.random.default_rng(3)
    n = 500
    u, v = rng.integers(0, n, 400), rng.integers(0, n, 400)
    ours = quality._components_numpy(n, u, v)
    theirs = quality._components(n, u, v)
    # same partition: a bijection between labels
    pairs = np.unique(np.stack([ours, theirs], axis=1), axis=0)
    assert len(pairs) == len(np.unique(ours)) == len(np.unique(theirs))


# --- conformity --------------------------------------------------------------------------------


def hanging_mesh(split_left):
    """Left: one 1 x 2 quad (or two unit squares when split_left); right: two unit squares. When
    not split, node 4 = (1, 1) hangs on the left quad's edge."""
    nodes = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [1, 1, 0], [2, 1, 0], [0, 2, 0],
             [1, 2, 0], [2, 2, 0]]
    right = [[1, 2, 5, 4], [4, 5, 8, 7]]
    left = [[0, 1, 4, 3], [3, 4, 7, 6]] if split_left else [[0, 1, 7, 6]]
    outline = [[0, 1], [1, 2], [2, 5], [5, 8], [8, 7], [7, 6], [6, 3], [3, 0]]
    if not split_left:
        outline = outline[:6] + [[6, 0]]
    return make_mesh(nodes, quads=left + right, curve_edges=outline)


def test_hanging_node_fails_check_a():
    checks = quality.check_conformity(hanging_mesh(split_left=False))
    a = checks["hanging_nodes"]
    assert not a["passed"] and a["count"] == 3
    assert {tuple(x["nodes"]) for x in a["examples"]} == {(1, 7), (1, 4), (4, 7)}
    assert not quality.all_passed(checks)


def test_conforming_plate_passes_check_a():
    checks = quality.check_conformity(hanging_mesh(split_left=True))
    assert checks["hanging_nodes"] == {"passed": True, "count": 0, "examples": [],
                                       "description": quality.CHECK_DESCRIPTIONS["hanging_nodes"]}
    assert quality.all_passed(checks)


def junction_mesh(with_junction_curve=True):
    """A deck (z = 0, 2 x 2 squares, plate D) and a web standing on its middle line y = 1
    (plate W, 2 squares up to z = 1), sharing the junction nodes; a stiffener along the
    junction (2 beams)."""
    nodes, deck = grid(2, 2)
    web_nodes = np.array([[0, 1, 1], [1, 1, 1], [2, 1, 1]], dtype=float)
    nodes = np.concatenate([nodes, web_nodes])
    mid = [1, 4, 7]  # deck nodes with y = 1
    web = [[mid[0], mid[1], 10, 9], [mid[1], mid[2], 11, 10]]
    mesh = make_mesh(nodes, quads=np.concatenate([deck, web]), quad_plate=[0, 0, 0, 0, 1, 1],
                     plate_ids=["D", "W"], beams=[[1, 4], [4, 7]], beam_rod=[0, 0],
                     rod_ids=["S1"])
    curves = boundary_edges(mesh)
    if with_junction_curve:
        curves = np.concatenate([curves, [[1, 4], [4, 7]]])
    mesh.curve_edges = curves
    return mesh


def test_two_plate_junction_passes():
    checks = quality.check_conformity(junction_mesh())
    assert quality.all_passed(checks), checks


def test_junction_off_the_curves_fails_check_a():
    a = quality.check_conformity(junction_mesh(with_junction_curve=False))["hanging_nodes"]
    assert not a["passed"] and a["count"] == 2
    assert set(a["examples"][0]["plates"]) == {"D", "W"} and a["examples"][0]["uses"] == 3


def test_beam_node_off_the_shells_fails_check_c():
    mesh = junction_mesh()
    mesh.nodes = np.concatenate([mesh.nodes, [[3, 1, 0], [5, 5, 5], [5, 5, 6]]])
    # S1 overshoots the deck by one beam; S2 is a free pillar on no plate (exempt)
    mesh.beams = np.concatenate([mesh.beams, [[7, 12], [13, 14]]])
    mesh.beam_rod = np.array([0, 0, 0, 1])
    mesh.rod_ids, mesh.rod_kind = ["S1", "S2"], ["stiffener", "edge"]
    c = quality.check_conformity(mesh)["beam_nodes"]
    assert not c["passed"] and c["count"] == 1
    assert c["examples"][0]["beam"] == 2 and c["examples"][0]["missing"] == [12]
    assert c["examples"][0]["rod"] == "S1" and c["exempt_rods"] == ["S2"]


def test_response_nodes_check_b():
    mesh = junction_mesh()
    coords = {"R1": mesh.nodes[4].copy(), "R2": np.array([9.0, 9.0, 9.0])}
    mesh.response_nodes = {"R1": 4}
    b = quality.check_conformity(mesh, response_points={"R1": coords["R1"]})["response_nodes"]
    assert b["passed"]
    b = quality.check_conformity(mesh, response_points=coords)["response_nodes"]
    assert not b["passed"] and b["count"] == 1 and b["examples"][0]["point"] == "R2"
    mesh.response_nodes = {"R1": 5}  # a node 1 mm from the point
    b = quality.check_conformity(mesh, {"R1": coords["R1"]}, tolerance=0.5)["response_nodes"]
    assert not b["passed"] and b["examples"][0]["distance"] == pytest.approx(1.0)
    assert quality.check_conformity(mesh, {"R1": coords["R1"]}, tolerance=1.5)[
        "response_nodes"]["passed"]
    mesh.response_nodes = {"R1": 999}
    assert not quality.check_conformity(mesh)["response_nodes"]["passed"]


def test_unused_response_node_fails_check_b():
    mesh = junction_mesh()
    mesh.nodes = np.concatenate([mesh.nodes, [[7, 7, 7]]])
    mesh.response_nodes = {"R1": len(mesh.nodes) - 1}
    b = quality.check_conformity(mesh)["response_nodes"]
    assert not b["passed"] and "used by no element" in b["examples"][0]["reason"]


def test_duplicate_nodes_fail_check_d():
    mesh = hanging_mesh(split_left=True)
    # give the right column its own copy of nodes 1, 4, 7: a seam that looks closed
    copies = mesh.nodes[[1, 4, 7]] + [1e-9, 0, 0]
    mesh.nodes = np.concatenate([mesh.nodes, copies])
    mapping = {1: 9, 4: 10, 7: 11}
    mesh.quads[2:] = np.vectorize(lambda n: mapping.get(n, n))(mesh.quads[2:])
    checks = quality.check_conformity(mesh)
    d = checks["duplicate_nodes"]
    assert not d["passed"] and d["count"] == 3
    assert {tuple(x["nodes"]) for x in d["examples"]} == {(1, 9), (4, 10), (7, 11)}
    assert not checks["hanging_nodes"]["passed"]  # the seam's edges are used once


def test_duplicate_pairs_finds_pairs_across_cell_boundaries():
    rng = np.random.default_rng(7)
    points = rng.uniform(0, 100, (2000, 3))
    near = points[:50] + rng.normal(0, 1, (50, 3)) * 0.004  # within 0.01 most of the time
    both = np.concatenate([points, near])
    expected = {(i, 2000 + i) for i in range(50) if np.linalg.norm(near[i] - points[i]) < 0.01}
    found = {tuple(p) for p in quality.duplicate_pairs(both, 0.01).tolist()}
    assert found == expected


def test_degenerate_elements_fail_check_e():
    nodes, quads = grid(3, 1)
    repeated = [0, 1, 1, 4]
    inverted = quads[1][::-1]
    mesh = make_mesh(nodes, quads=[quads[0], inverted, quads[2], repeated])
    e = quality.check_conformity(mesh)["degenerate_elements"]
    assert not e["passed"] and e["count"] == 2
    reasons = {x["element"]: x["reason"] for x in e["examples"]}
    assert reasons == {3: "repeated nodes", 1: "inverted against its plate"}


# --- against Gmsh ------------------------------------------------------------------------------


def _quad_mesh(gmsh, size):
    """Mesh Gmsh's current model as the mesher does (Frontal-Delaunay for Quads, recombined)
    at `size`: (node tags, coordinates flat, the row of each tag)."""
    gmsh.option.setNumber("Mesh.MeshSizeMax", size)
    gmsh.option.setNumber("Mesh.Algorithm", 8)
    gmsh.option.setNumber("Mesh.RecombineAll", 1)
    gmsh.model.mesh.generate(2)
    tags, coords, _ = gmsh.model.mesh.getNodes()
    index = np.zeros(int(tags.max()) + 1, dtype=np.int64)
    index[tags] = np.arange(len(tags))
    return tags, coords, index


def test_sicn_matches_gmsh_on_a_recombined_square(gmsh_session):
    gmsh = gmsh_session
    gmsh.model.add("square")
    gmsh.model.occ.addRectangle(0, 0, 0, 10, 10)
    gmsh.model.occ.addDisk(6.5, 4.0, 0, 1.5, 1.5)
    gmsh.model.occ.cut([(2, 1)], [(2, 2)])
    gmsh.model.occ.synchronize()
    tags, coords, index = _quad_mesh(gmsh, 0.9)
    nodes = coords.reshape(-1, 3)
    parts = {}
    for etype, width in ((3, 4), (2, 3)):
        etags, enodes = gmsh.model.mesh.getElementsByType(etype)
        parts[etype] = (etags, index[np.asarray(enodes, dtype=np.int64).reshape(-1, width)])
    q_tags, quads = parts[3]
    t_tags, triangles = parts[2]
    gmsh_q = np.array(gmsh.model.mesh.getElementQualities(q_tags, "minSICN"))
    gmsh_t = np.array(gmsh.model.mesh.getElementQualities(t_tags, "minSICN"))

    # the same nodes, jittered and lifted out of plane, as a discrete surface
    rng = np.random.default_rng(11)
    warped = nodes + rng.normal(0.0, 0.12, nodes.shape)
    gmsh.model.add("warped")
    surface = gmsh.model.addDiscreteEntity(2)
    gmsh.model.mesh.addNodes(2, surface, tags, warped.ravel())
    gmsh.model.mesh.addElementsByType(surface, 3, [], tags[quads].ravel())
    w_tags = gmsh.model.mesh.getElementsByType(3)[0]
    gmsh_w = np.array(gmsh.model.mesh.getElementQualities(w_tags, "minSICN"))

    assert len(quads) > 50
    mesh = make_mesh(nodes, quads=quads, triangles=triangles)
    q = quality.element_quality(mesh)
    assert np.allclose(q.sicn[: q.n_quads], gmsh_q, atol=1e-6, rtol=0)
    assert np.allclose(q.sicn[q.n_quads:], gmsh_t, atol=1e-6, rtol=0)
    assert np.abs(gmsh_w - gmsh_q).max() > 1e-3  # the jitter really changed the elements
    assert np.allclose(quality.quad_metrics(warped, quads)[2], gmsh_w, atol=1e-6, rtol=0)


def test_sicn_matches_gmsh_on_folded_and_warped_quads(gmsh_session):
    """Random, often folded and warped quads and triangles: the signed value must agree too."""
    gmsh = gmsh_session
    rng = np.random.default_rng(5)
    n = 300
    square = np.array(UNIT_SQUARE, dtype=float)
    quads = square[None] + rng.normal(0.0, 0.45, (n, 4, 3)) * [1.0, 1.0, 0.3]
    tris = square[None, :3] + rng.normal(0.0, 0.3, (n, 3, 3))
    nodes = np.concatenate([quads.reshape(-1, 3), tris.reshape(-1, 3)])
    tags = np.arange(1, len(nodes) + 1)
    gmsh.model.add("random")
    surface = gmsh.model.addDiscreteEntity(2)
    gmsh.model.mesh.addNodes(2, surface, tags, nodes.ravel())
    gmsh.model.mesh.addElementsByType(surface, 3, np.arange(1, n + 1), tags[: 4 * n])
    gmsh.model.mesh.addElementsByType(surface, 2, np.arange(n + 1, 2 * n + 1),
                                      tags[4 * n:])
    gmsh_sicn = np.array(gmsh.model.mesh.getElementQualities(np.arange(1, 2 * n + 1),
                                                             "minSICN"))
    mesh = make_mesh(nodes, quads=np.arange(4 * n).reshape(n, 4),
                     triangles=np.arange(4 * n, 7 * n).reshape(n, 3))
    q = quality.element_quality(mesh)
    assert (gmsh_sicn[:n] < 0).sum() > 50  # many folded quads
    assert np.allclose(q.sicn, gmsh_sicn, atol=1e-6, rtol=0)


def test_gmsh_t_junction_passes_every_check(gmsh_session):
    """A deck and a web standing on it, fragmented and meshed by Gmsh: conforming by
    construction, so every check must pass (no false alarm on real mesher output)."""
    gmsh = gmsh_session
    gmsh.model.add("t")
    occ = gmsh.model.occ
    deck = occ.addRectangle(0, 0, 0, 3000, 2000)
    web = occ.addRectangle(0, 0, 0, 3000, 600)
    occ.rotate([(2, web)], 0, 0, 0, 1, 0, 0, math.pi / 2)
    occ.translate([(2, web)], 0, 1000, 0)
    _, children = occ.fragment([(2, deck)], [(2, web)])
    occ.synchronize()
    plate_of = {tag: index for index, kids in enumerate(children) for _, tag in kids}
    tags, coords, index = _quad_mesh(gmsh, 150.0)
    quads, triangles, quad_plate, triangle_plate = [], [], [], []
    for _, surface in gmsh.model.getEntities(2):
        for etype, width, out, owner in ((3, 4, quads, quad_plate),
                                         (2, 3, triangles, triangle_plate)):
            _, enodes = gmsh.model.mesh.getElementsByType(etype, surface)
            conn = index[np.asarray(enodes, dtype=np.int64).reshape(-1, width)]
            out.append(conn)
            owner.append(np.full(len(conn), plate_of[surface]))
    _, lines = gmsh.model.mesh.getElementsByType(1)
    curve_edges = index[np.asarray(lines, dtype=np.int64).reshape(-1, 2)]
    nodes = coords.reshape(-1, 3)
    junction = curve_edges[np.all(np.isclose(nodes[curve_edges][:, :, 1], 1000.0)
                                  & np.isclose(nodes[curve_edges][:, :, 2], 0.0), axis=1)]
    assert len(junction) >= 10
    mesh = make_mesh(nodes, quads=np.concatenate(quads), triangles=np.concatenate(triangles),
                     quad_plate=np.concatenate(quad_plate),
                     triangle_plate=np.concatenate(triangle_plate), plate_ids=["deck", "web"],
                     beams=junction, beam_rod=np.zeros(len(junction), dtype=np.int64),
                     rod_ids=["L1"], curve_edges=curve_edges,
                     response_nodes={"R1": int(junction[0, 0])})
    checks = quality.check_conformity(mesh, {"R1": nodes[junction[0, 0]]}, tolerance=1e-6)
    assert quality.all_passed(checks), {k: v for k, v in checks.items() if not v["passed"]}
    s = quality.summary(mesh)
    assert s["plates"]["web"]["elements"] > 0 and s["plates"]["deck"]["elements"] > 0
    assert s["lambda"] > 90.0
