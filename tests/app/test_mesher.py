"""The Gmsh stage (core/mesher.py) on refined structures made by the app layer: the parts meshed
in several processes give the mesh one process gives, failures name their plate, and the
choices (mapped faces, recombination per face, refinement sequence) do what they say."""

import os
import re

import numpy as np
import pytest

import gmsh
from conftest import reference_path, two_webs
from freecad_shipmesh.app import refine
from freecad_shipmesh.core import dictionary as dm
from freecad_shipmesh.core import corpus, formats, gmsh_process, mesher, quality, sample
from freecad_shipmesh.core.options import MeshOptions


@pytest.fixture(scope="module")
def small_sample():
    """The bundled sample at about 3,000 elements, refined once for the module."""
    dictionary = sample.sample_for_elements(3000)
    return dictionary, refine.refine(dictionary, MeshOptions())


def mesh(refined, **options):
    result, info = mesher.mesh_structure(refined, MeshOptions(**options))
    return result, info


def assert_same_mesh(a, b):
    assert np.array_equal(a.nodes, b.nodes)
    for name in ("quads", "triangles", "beams", "quad_plate", "triangle_plate", "beam_rod",
                 "curve_edges"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.response_nodes == b.response_nodes


def assert_conforming(mesh_, dictionary, refined):
    checks = quality.check_conformity(mesh_, dictionary.response_points, refined.tolerance)
    failed = {k: v for k, v in checks.items() if not v["passed"]}
    assert not failed, failed


def isolated(refined, preload=False, **options):
    """Meshed in a fresh Gmsh process, as the headless run does (which hands the BREP over
    ahead: preload)."""
    process = gmsh_process.GmshProcess.start()
    if preload:
        process.preload(refined.brep)
    return process.mesh(refined, MeshOptions(**options))


@pytest.mark.parametrize("processes, preload", [(1, False), (2, False), (2, True)])
def test_the_same_mesh_on_every_run(small_sample, processes, preload):
    """In a fresh process the mesh is the same every time, the BREP handed over ahead or not
    (however its bytes trickle through the pipe); in this one (FreeCAD's Booleans ran here
    first) Gmsh's ties may fall differently: see core/gmsh_process.py."""
    dictionary, refined = small_sample
    first, info = isolated(refined, preload, processes=processes)
    second, _ = isolated(refined, preload, processes=processes)
    assert info["process"] == "separate process"
    assert info["parts"]["processes"] == processes
    assert_same_mesh(first, second)
    assert_conforming(first, dictionary, refined)


def test_the_gmsh_process_runs_this_checkouts_code_from_any_directory(small_sample, tmp_path,
                                                                      monkeypatch):
    """Started inside another checkout (here a decoy package in the working directory, which
    `python -c` would put first on its path), the Gmsh process still imports this one."""
    _, refined = small_sample
    decoy = tmp_path / "freecad_shipmesh"
    decoy.mkdir()
    (decoy / "__init__.py").write_text("raise ImportError('the decoy package was imported')\n")
    monkeypatch.chdir(tmp_path)
    result, info = isolated(refined)
    assert info["process"] == "separate process"
    assert len(result.quads) > 1000


def test_a_brep_handed_over_early_is_used_and_a_wrong_one_read_again(small_sample):
    """preload() gives the Gmsh process the BREP while the refinement finishes; meshing then
    reads it only once. A BREP that is not the structure's is not used."""
    dictionary, refined = small_sample
    plain, plain_info = isolated(refined)
    early = gmsh_process.GmshProcess.start()
    early.preload(refined.brep)
    ahead, ahead_info = early.mesh(refined, MeshOptions())
    other = gmsh_process.GmshProcess.start()
    other.preload(refined.brep.replace("\n", "\n", 1) + "\n")  # not the same text
    again, again_info = other.mesh(refined, MeshOptions())
    for result in (ahead, again):
        assert_conforming(result, dictionary, refined)
        assert abs(len(result.quads) - len(plain.quads)) <= 0.01 * len(plain.quads)
    assert ahead_info["brep_preloaded"] and not again_info["brep_preloaded"]
    assert not plain_info["brep_preloaded"]


def test_parts_and_processes_give_meshes_of_the_same_quality(small_sample, monkeypatch):
    dictionary, refined = small_sample
    one, info_one = mesh(refined, processes=1)
    monkeypatch.setattr(mesher, "PART_ELEMENTS", 100)
    many, info_many = mesh(refined, processes=2)
    assert info_one["parts"]["processes"] == 1
    assert info_many["parts"]["processes"] == 2
    assert info_many["parts"]["parts"] > 2
    for result in (one, many):
        assert_conforming(result, dictionary, refined)
    a = quality.summary(one, quality.element_quality(one))
    b = quality.summary(many, quality.element_quality(many))
    assert abs(a["elements"] - b["elements"]) <= 0.01 * a["elements"]
    assert abs(a["lambda"] - b["lambda"]) <= 1.0


def test_a_dead_process_has_its_parts_meshed_here(small_sample, monkeypatch):
    dictionary, refined = small_sample
    parent = os.getpid()
    real = mesher.mesh_part

    def dying(*args):
        if os.getpid() != parent:
            os._exit(7)  # what a Gmsh segfault in the copy looks like to the parent
        return real(*args)

    monkeypatch.setattr(mesher, "mesh_part", dying)
    result, info = mesh(refined, processes=2)
    assert info["parts"]["failed_processes"] == 1
    assert_conforming(result, dictionary, refined)
    assert len(result.quads) > 1000


def test_a_dead_gmsh_process_is_a_meshing_error(small_sample):
    _, refined = small_sample
    process = gmsh_process.GmshProcess.start()
    process.process.kill()
    with pytest.raises(mesher.MeshingError, match="died"):
        process.mesh(refined, MeshOptions())


def test_an_unknown_choice_is_a_value_error_from_the_gmsh_process(small_sample):
    _, refined = small_sample
    with pytest.raises(ValueError, match="unknown algorithm"):
        isolated(refined, algorithm="no-such-algorithm")


@pytest.mark.parametrize("processes", [1, 2])
def test_a_gmsh_failure_names_the_surface_and_its_plate(small_sample, monkeypatch, processes):
    dictionary, refined = small_sample
    real = gmsh.model.mesh.generate
    victim = len(refined.face_plate)  # Gmsh numbers the imported faces 1..F

    def failing(dim=3):
        if dim == 2 and gmsh.model.getVisibility(2, victim):
            raise Exception("Surface {} failed (simulated)".format(victim))
        return real(dim)

    monkeypatch.setattr(gmsh.model.mesh, "generate", failing)
    with pytest.raises(mesher.MeshingError) as caught:
        mesh(refined, processes=processes)
    found = re.search(r"surface (\d+) of plate (\S+):", str(caught.value))
    assert found, str(caught.value)
    assert int(found.group(1)) == victim
    assert found.group(2) in dictionary.plates or found.group(2) in refined.plate_kind
    assert "simulated" in str(caught.value)


def test_mapped_faces_agree_on_opposite_sides_and_keep_the_aspect(small_sample, monkeypatch):
    """Every mapped face has equal counts on opposite sides and elements within the aspect
    limit; moving the nodes never shears a face more than uniform spacing did (nor leaves more
    faces above MAX_SKEW), and leaves the boundaries of free faces alone. A mapped face's
    curves are raised by the chain of faces only down to their chain floor (core.sizing)."""
    _, refined = small_sample
    solved = {}
    real_solve, real_align = mesher.solve_segments, mesher.align_nodes

    def keep(model, mapped, target, max_skew=mesher.MAX_SKEW, loose=(), reasons=None):
        seg, active = real_solve(model, mapped, target, max_skew, loose, reasons)
        solved.update(model=model, seg=dict(seg), active=dict(active), candidates=len(mapped),
                      target=target)
        return seg, active

    def align(model, mapped, seg, loose=()):
        free_curves = {abs(c) for s in model.surfaces if int(s) not in mapped
                       for c in model.surface_curves[int(s)]}
        before = {c: np.asarray(gmsh.model.mesh.getNodes(1, c)[1]).copy() for c in free_curves}
        residual = real_align(model, mapped, seg, loose)
        for c, xyz in before.items():
            assert np.allclose(np.asarray(gmsh.model.mesh.getNodes(1, c)[1]), xyz), c
        solved["residual"] = residual
        return residual

    monkeypatch.setattr(mesher, "solve_segments", keep)
    monkeypatch.setattr(mesher, "align_nodes", align)
    result, info = mesh(refined)
    seg, active, model = solved["seg"], solved["active"], solved["model"]
    residual = solved["residual"]
    assert 0 < info["mapped_faces"] <= len(active) <= solved["candidates"]
    assert info["mapped_faces"] == sum(1 for a in residual.values() if a <= mesher.ALIGN_MAX_SKEW)
    uniform = {s: mesher._skew(sides, seg, model.length) for s, (_, sides) in active.items()}
    for s, (_, sides) in active.items():
        counts = [sum(seg[c] for c in side) for side in sides]
        assert counts[0] == counts[2] and counts[1] == counts[3]
        assert mesher._aspect(sides, seg, model.length) <= mesher.MAX_ASPECT * 1.01
        assert residual[s] <= uniform[s] + 0.5 + 1e-9
        for c in (c for side in sides for c in side):  # raised only down to its chain floor
            own = max(1, round(model.length[c] / solved["target"](c)))
            assert seg[c] == own or seg[c] <= round(model.length[c] / solved["target"].floor(c))
    skewed = sum(a > mesher.MAX_SKEW for a in uniform.values())
    assert sum(a > mesher.MAX_SKEW for a in residual.values()) <= skewed
    assert len(result.quads) > 0


def test_each_face_keeps_the_better_recombination(small_sample, monkeypatch):
    """Every face meshed more than once (Blossom first, then simple recombination where the
    first had bad elements) keeps the mesh with the lowest score. Checked on the meshes each
    face got in this run: two runs cannot be compared face by face, Gmsh's ties fall by memory
    order, which the other recombination's meshing moves."""
    dictionary, refined = small_sample
    made, real_snapshot, real_part = {}, mesher._snapshot, mesher.mesh_part
    kept = []

    def snapshot(s):
        shot = real_snapshot(s)
        made.setdefault(s, []).append(shot)
        return shot

    def part(part_surfaces, model, shown, mapped, known, *args):
        done, tried, n_kept = real_part(part_surfaces, model, shown, mapped, known, *args)
        for s in part_surfaces:
            scores = [mesher.surface_score(shot, known) for shot in made.get(s, [])]
            assert mesher.surface_score(done[s], known) == min(scores), s
            kept.append(n_kept)
        return done, tried, n_kept

    monkeypatch.setattr(mesher, "_snapshot", snapshot)
    monkeypatch.setattr(mesher, "mesh_part", part)
    result, info = mesh(refined, processes=1)
    assert info["parts"]["tried"] > 0 and sum(kept) > 0
    assert max(len(shots) for shots in made.values()) >= 2
    assert_conforming(result, dictionary, refined)


def test_a_second_opinion_that_fails_leaves_the_first_mesh(small_sample, monkeypatch):
    """Gmsh failing on the other recombination (or an explored algorithm) is no failure of the
    run: those faces keep the mesh they had."""
    dictionary, refined = small_sample
    real = mesher._generate_part

    meshed = set()

    def failing(surfaces, shown, recombination, optimize, model):
        if meshed.intersection(surfaces):  # a second pass: the other recombination or algorithm
            raise mesher.MeshingError("Gmsh failed on surface {}".format(surfaces[0]))
        meshed.update(surfaces)
        return real(surfaces, shown, recombination, optimize, model)

    monkeypatch.setattr(mesher, "_generate_part", failing)
    result, info = mesh(refined, processes=1)
    assert info["parts"]["tried"] == 0 and info["parts"]["kept"] == 0
    assert_conforming(result, dictionary, refined)
    assert len(result.quads) > 1000


def test_congruent_faces_take_a_moved_copy_of_the_best_mesh(small_sample, monkeypatch):
    """The sample's web bands repeat: most are not meshed but copied, the copies join their
    neighbours' nodes (the conformity checks), and the mesh is no worse than meshing each.
    Without the poor faces' outline counts, which try only faces of no congruent class: meshed
    each, the bands would take them and the two meshes differ by more than the copying does
    (2,369 against 2,288 elements)."""
    monkeypatch.setattr(mesher, "OUTLINE_VARIANTS", ())
    dictionary, refined = small_sample
    reused, info = mesh(refined)
    every, info_every = mesh(refined, reuse_congruent=False)
    parts = info["parts"]
    assert parts["congruent_classes"] > 0
    assert parts["congruent_not_meshed"] > 0
    assert parts["congruent_copies"] >= parts["congruent_not_meshed"]
    assert info_every["parts"]["congruent_copies"] == 0
    assert_conforming(reused, dictionary, refined)
    a = quality.summary(reused, quality.element_quality(reused))
    b = quality.summary(every, quality.element_quality(every))
    assert abs(a["elements"] - b["elements"]) <= 0.02 * b["elements"]
    assert a["lambda"] >= b["lambda"] - 0.5


def test_poor_faces_are_meshed_again_and_keep_the_fewest_bad_elements(small_sample):
    """The pass over the poor faces (6 non-conforming elements or more, one in 20 of theirs)
    meshes them again with POOR_VARIANTS in forked processes and keeps, face by face, the mesh
    with the fewest non-conforming elements: the whole mesh holds no more of them than without
    the pass (fewer where a mesh was kept), and it still conforms (the kept meshes join the
    rest on the shared 1D mesh, and congruent faces take copies of them)."""
    dictionary, refined = small_sample
    again, info = mesh(refined, processes=2)
    plain, info_plain = mesh(refined, processes=2, poor_faces=False)
    parts = info["parts"]
    assert parts["poor_faces"] > 0 and parts["poor_tried"] >= parts["poor_faces"]
    assert info_plain["parts"]["poor_faces"] == info_plain["parts"]["poor_tried"] == 0

    def bad(result):
        return np.count_nonzero(~quality.element_quality(result).conforming)

    assert bad(again) <= bad(plain)
    if parts["poor_kept"]:
        assert bad(again) < bad(plain)
    assert_conforming(again, dictionary, refined)


def test_poor_faces_try_other_outline_counts_and_the_mesh_still_conforms(monkeypatch):
    """Corpus seed 12 (webs with openings of every kind): after POOR_VARIANTS, the poor faces
    round its openings are meshed again with 2 segments fewer and 2 and 4 more on their
    outlines (curves no other face has; an arc never below what --opening-segments asks),
    each judged as node relocation will leave it. Meshes so kept change those curves in the
    model's 1D mesh (replayed from the forked processes under tags of their own): the mesh
    conforms (no hanging node, the outlines' mesh lines on the elements' nodes) and holds no
    more non-conforming elements than without the outline counts. (Issue 15's openings test
    keeps none since POOR_VARIANTS are judged relocated too: its poor faces are no longer
    poor after them.)"""
    dictionary = corpus.model(12, plates=60)
    refined = refine.refine(dictionary, MeshOptions())
    again, info = mesh(refined, processes=2)
    monkeypatch.setattr(mesher, "OUTLINE_VARIANTS", ())
    plain, info_plain = mesh(refined, processes=2)
    assert info["parts"]["poor_outlines"] > 0
    assert info_plain["parts"]["poor_outlines"] == 0
    assert_conforming(again, dictionary, refined)
    used = np.unique(np.concatenate([again.quads.ravel(), again.triangles.ravel()]))
    assert np.isin(again.curve_edges, used).all()  # every mesh line on the shell's nodes

    def bad(result):
        return np.count_nonzero(~quality.element_quality(result).conforming)

    assert bad(again) <= bad(plain)


def test_poor_faces_meshes_are_judged_as_node_relocation_will_leave_them(small_sample,
                                                                        monkeypatch):
    """POOR_VARIANTS' meshes of a poor face are compared once each is relocated (as alone,
    PREDICTION_SWEEPS sweeps), not as made: a mesh with fewer non-conforming elements as made
    may relocate worse. On the small sample, judging them as made (no sweep) leaves a larger
    share of non-conforming elements (measured: 132 of 2,443 against 167 of 2,369)."""
    _, refined = small_sample

    def red_share(result):
        conforming = quality.element_quality(result).conforming
        return np.count_nonzero(~conforming) / len(conforming)

    judged, info = mesh(refined, processes=2)
    monkeypatch.setattr(mesher, "PREDICTION_SWEEPS", 0)
    as_made, _ = mesh(refined, processes=2)
    assert info["parts"]["poor_kept"] > 0
    assert red_share(judged) < red_share(as_made)


def test_node_relocation_leaves_fewer_bad_elements_on_the_same_elements(small_sample,
                                                                       monkeypatch):
    """Relocation (core.relocation, after every face is meshed) moves inner nodes of free
    planar faces, and nodes of the curves that bound one or two faces along them (a stiffener's
    line too: its beams keep their nodes, on it): the same elements and beams on the same node
    numbers, every other node of the 1D mesh where it was (junctions of three faces or more,
    the curves' ends, a beam's ends), a slid node still between its neighbours on its curve,
    fewer non-conforming elements, and a mesh that still conforms."""
    dictionary, refined = small_sample
    monkeypatch.setattr(mesher, "PREDICTION_SWEEPS", 0)  # the poor faces' meshes judged as
    moved, info = mesh(refined, processes=2)  # made in both runs, so the same meshes are kept
    plain, info_plain = mesh(refined, processes=2, node_relocation=False)
    assert info["parts"]["relocated_nodes"] > 0 == info_plain["parts"]["relocated_nodes"]
    for name in ("quads", "triangles", "beams", "curve_edges"):
        assert np.array_equal(getattr(moved, name), getattr(plain, name)), name
    shells = [np.column_stack([e, np.roll(e, -1, axis=1)]).reshape(-1, 2)
              for e in (plain.quads, plain.triangles)]
    edges, uses = np.unique(np.sort(np.vstack(shells), axis=1), axis=0, return_counts=True)
    junction = {tuple(e) for e in edges[uses >= 3]}  # element edges of three faces or more
    degree = np.bincount(plain.curve_edges.ravel(), minlength=len(plain.nodes))
    beam_degree = np.bincount(plain.beams.ravel(), minlength=len(plain.nodes))
    held = np.unique([n for e in np.sort(plain.curve_edges, axis=1) if tuple(e) in junction
                      for n in e] + np.flatnonzero((beam_degree > 0) & (beam_degree != 2)).tolist()
                     + np.flatnonzero((degree > 0) & (degree != 2)).tolist())
    assert len(held) and np.array_equal(moved.nodes[held], plain.nodes[held])
    went = np.flatnonzero(np.any(moved.nodes != plain.nodes, axis=1) & (degree == 2))
    assert len(went)  # the small sample's strip lines and free edges: some slide
    ends = np.sort(plain.curve_edges, axis=1)
    def between(x, n, a, b):  # node n of the points x on the segment of its neighbours a, b
        return (np.linalg.norm(x[n] - x[a]) + np.linalg.norm(x[n] - x[b])
                <= np.linalg.norm(x[a] - x[b]) * (1.0 + 1e-9))

    straight = 0
    for n in went:
        a, b = [int(m) for e in ends[np.any(ends == n, axis=1)] for m in e if m != n]
        if between(plain.nodes, n, a, b):  # a straight curve (an arc's nodes are off its chords)
            assert between(moved.nodes, n, a, b)
            straight += 1
    assert straight
    between_two = {n for e in ends if tuple(e) in {tuple(x) for x in edges[uses == 2]} for n in e}
    assert between_two & set(went.tolist())  # a strip line's nodes, shared by two faces, slid
    assert np.intersect1d(went, plain.beams).size  # a stiffener's nodes slid along it
    on_curves = np.unique(plain.curve_edges)
    slid = np.any(moved.nodes[on_curves] != plain.nodes[on_curves], axis=1)
    assert np.count_nonzero(np.any(moved.nodes != plain.nodes, axis=1)) > np.count_nonzero(slid)

    def bad(result):
        return np.count_nonzero(~quality.element_quality(result).conforming)

    assert bad(moved) < bad(plain)
    assert_conforming(moved, dictionary, refined)


def test_faces_copied_many_times_are_also_meshed_with_other_algorithms(small_sample,
                                                                       monkeypatch):
    """The candidates of a large class of congruent faces also try EXPLORED_VARIANTS: the
    mesh is nowhere worse by the score that picks them (one part, so nothing else moves; no
    pass over the poor faces, which picks by another rule)."""
    dictionary, refined = small_sample
    monkeypatch.setattr(mesher, "EXPLORE_CLASS", 2)
    monkeypatch.setattr(mesher, "PART_ELEMENTS", 10 ** 9)
    explored, info = mesh(refined, processes=1, poor_faces=False)
    monkeypatch.setattr(mesher, "EXPLORED_VARIANTS", ())
    plain, info_plain = mesh(refined, processes=1, poor_faces=False)
    assert info["parts"]["parts"] == info_plain["parts"]["parts"] == 1
    assert info["parts"]["tried"] > info_plain["parts"]["tried"]

    def score(result):
        bad = np.count_nonzero(~quality.element_quality(result).conforming)
        return bad + 0.3 * len(result.triangles)

    assert score(explored) <= score(plain)
    assert_conforming(explored, dictionary, refined)


def test_opening_segments_set_the_nodes_around_openings(small_sample):
    """More segments around the sample's openings: more curve edges, by at least a few per
    opening (12 a circle's worth are finer than the sizing's, 6 are not)."""
    dictionary, refined = small_sample
    openings = sum(len(p.openings) for p in dictionary.plates.values())
    counts = {}
    for segments in (6, 12):
        result, _ = mesh(refined, opening_segments=segments)
        assert_conforming(result, dictionary, refined)
        counts[segments] = len(result.curve_edges)
    assert openings > 0
    assert counts[12] >= counts[6] + 4 * openings


def test_refinement_sequence_keeps_the_most_regular_mesh_of_fewest_nodes(small_sample):
    dictionary, refined = small_sample
    result, info = mesh(refined, refinement_sequence=(0.8,))
    sequence = info["refinement_sequence"]
    assert [entry["size_factor"] for entry in sequence] == [1.0, 0.8]
    assert sum(entry["kept"] for entry in sequence) == 1
    kept = next(entry for entry in sequence if entry["kept"])
    best_xi = max(entry["xi"] for entry in sequence)
    assert kept["xi"] >= best_xi - mesher.REFINEMENT_XI_MARGIN
    rivals = [e for e in sequence if e["xi"] >= best_xi - mesher.REFINEMENT_XI_MARGIN]
    assert kept["nodes"] == min(e["nodes"] for e in rivals)
    assert len(result.nodes) == kept["nodes"]
    assert_conforming(result, dictionary, refined)
    # the floor is counted at the model's own sizes, whichever factor was kept
    assert info["element_floors"] == mesh(refined)[1]["element_floors"]


def test_g1_meets_the_quality_floor():
    """Issue #4's floor on G1: lambda >= 97, tau <= 4, xi >= 80, eta_bar >= 0.93 with at most
    12,000 elements (measured 10,829: lambda 98.4, xi 82.6, tau 1.8, eta_bar 0.946), and a
    conforming mesh."""
    dictionary = formats.load(reference_path("G1"))
    refined = refine.refine(dictionary, MeshOptions())
    result, info = mesh(refined)
    summary = quality.summary(result, quality.element_quality(result))
    kinds = [r["kind"] for r in refined.report["repairs"]]
    assert kinds.count("strip corner moved") == 12 and kinds.count("strip line end moved") == 8
    assert summary["elements"] <= 12000
    assert info["loose_ended_faces"] > 0
    assert summary["lambda"] >= 97.0
    assert summary["tau"] <= 4.0
    assert summary["xi"] >= 80.0
    assert summary["eta_bar"] >= 0.93
    assert_conforming(result, dictionary, refined)


def _lone_plate(corners, size=150.0):
    d = dm.ElementDictionary(name="lone plate")
    for k, xyz in enumerate(corners):
        d.points[str(k)] = np.array(xyz, dtype=float)
    d.plates["P"] = dm.Plate("P", [str(k) for k in range(len(corners))], thickness=10.0)
    options = MeshOptions(min_size=size, max_size=size)
    return d, refine.refine(d, options), options


@pytest.mark.parametrize("corners, mapped", [
    ([(0, 0, 0), (3000, 0, 0), (3000, 2000, 0), (0, 2000, 0)], 1),  # a rectangle
    ([(0, 0, 0), (3000, 0, 0), (4000, 2000, 0), (1000, 2000, 0)], 0),  # 26.6 deg off square
    ([(0, 0, 0), (300, 0, 0), (400, 200, 0), (100, 200, 0)], 1),  # as skewed, 2 elements wide
])
def test_a_skewed_face_is_meshed_free_when_there_is_room_for_regular_quads(corners, mapped):
    """A mapped grid on a parallelogram makes every quad as skewed as its corners (none
    regular); a free mesh has regular quads inside. Small skewed faces stay mapped."""
    dictionary, refined, options = _lone_plate(corners)
    result, info = mesher.mesh_structure(refined, options)
    summary = quality.summary(result, quality.element_quality(result))
    assert info["mapped_faces"] == mapped
    if mapped and corners[2][0] != corners[1][0]:
        assert summary["xi"] == 0.0  # what a mapped grid of a skewed face gives
    if not mapped:
        assert summary["xi"] >= 25.0 and summary["lambda"] >= 95.0  # measured 32.9, 99.3
    assert_conforming(result, dictionary, refined)


def test_snapped_strip_corners_take_the_slivers_out_of_a_junction():
    """Two webs given as strips of 112.5 and 100 mm meeting at a corner: unsnapped, the
    junction line carries 12.5 to 37.5 mm pieces and slivers beside them; snapped (the
    default), its corners are shared and no element is that thin."""
    dictionary = two_webs()
    measured = {}
    for fraction in (0.0, 0.35):
        options = MeshOptions(min_size=100.0, max_size=150.0, snap_strip_corners=fraction)
        refined = refine.refine(dictionary, options)
        result, _ = mesher.mesh_structure(refined, options)
        q = quality.element_quality(result)
        measured[fraction] = quality.summary(result, q)
        assert_conforming(result, dictionary, refined)
    assert measured[0.0]["min_edge_ratio"] < 0.2
    assert measured[0.35]["min_edge_ratio"] > 0.3
    assert measured[0.35]["lambda"] > measured[0.0]["lambda"]


def _two_plates(points, kind_b):
    """Web A on the points a0t a1t a1b a0b and plate B (of kind_b) on the four others."""
    d = dm.ElementDictionary(name="two plates")
    for k, xyz in points.items():
        d.points[k] = np.array(xyz, dtype=float)
    names = list(points)
    d.plates["A"] = dm.Plate("A", names[:4], kind="web", thickness=10.0)
    d.plates["B"] = dm.Plate("B", names[4:], kind=kind_b, thickness=10.0)
    return d


def _meshed_with_and_without_snapping(d):
    """({fraction: quality summary}, {fraction: sorted (by, at) of the strip line ends
    moved}) meshed with snap_strip_corners 0 and 0.35, every mesh conforming."""
    summaries, ends = {}, {}
    for fraction in (0.0, 0.35):
        options = MeshOptions(snap_strip_corners=fraction)
        refined = refine.refine(d, options)
        result, _ = mesher.mesh_structure(refined, options)
        summaries[fraction] = quality.summary(result, quality.element_quality(result))
        assert_conforming(result, d, refined)
        ends[fraction] = sorted((r["by"], r["at"]) for r in refined.report["repairs"]
                                if r["kind"] == "strip line end moved")
    return summaries, ends


@pytest.mark.parametrize("b_at_x, moved, lambda_floor", [(0.0, [12.5, 25.0, 37.5], 99.0),
                                                          (1000.0, [12.5, 25.0], 93.0)])
def test_whole_webs_of_other_heights_meet_on_each_others_strip_lines(b_at_x, moved,
                                                                     lambda_floor):
    """Webs given whole (as FreeCAD models give them), 450 and 400 mm high, meeting at a
    corner (B at x = 0) or B ending on A's face (x = 1000): the strip lines the refinement
    draws end on the other web's where they come within 0.35 of a strip width (measured
    lambda 91.2 -> 99.0 at the corner, 88.5 -> 93.5 at the T, at 159 mm along the webs)."""
    d = _two_plates({"a0t": (0, 0, 0), "a1t": (2000, 0, 0), "a1b": (2000, 0, -450),
                     "a0b": (0, 0, -450), "b0t": (b_at_x, 0, 0), "b1t": (b_at_x, 2000, 0),
                     "b1b": (b_at_x, 2000, -400), "b0b": (b_at_x, 0, -400)}, "web")
    summaries, ends = _meshed_with_and_without_snapping(d)
    for fraction in (0.0, 0.35):
        assert sorted({by for by, _ in ends[fraction]}) == (moved if fraction else [])
    assert summaries[0.0]["min_edge_ratio"] < 0.2
    assert summaries[0.35]["lambda"] >= lambda_floor > summaries[0.0]["lambda"]


def test_a_strip_line_ends_on_the_edge_of_the_plate_its_web_ends_on():
    """A web given whole, 400 mm high (strip lines at 100, 200, 300 mm), ending on a plate
    315 mm high across it: the plate's lower edge meets the web's end 15 mm from its lowest
    strip line, a 15 mm piece there unsnapped; snapped, that line moves onto the edge
    (core.junctions.snap_targets; the whole line, straight, as only one end asks) and the piece
    is gone."""
    d = _two_plates({"a0t": (0, 0, 0), "a1t": (2000, 0, 0), "a1b": (2000, 0, -400),
                     "a0b": (0, 0, -400), "b0": (0, -1000, 0), "b1": (0, 1000, 0),
                     "b2": (0, 1000, -315), "b3": (0, -1000, -315)}, "plate")
    summaries, ends = _meshed_with_and_without_snapping(d)
    assert ends[0.0] == []
    assert ends[0.35] == [(15.0, [0.0, 0.0, -315.0]), (15.0, [2000.0, 0.0, -315.0])]
    assert summaries[0.0]["min_edge_ratio"] < 0.2 < summaries[0.35]["min_edge_ratio"]
    assert summaries[0.35]["lambda"] > summaries[0.0]["lambda"]


@pytest.mark.parametrize("route", ["dictionary", "freecad face"])
def test_an_opening_s_tight_corners_are_meshed_sharp(route):
    """A 3000 x 600 mm web with a 440 x 240 mm lightening hole of 20 mm corners, at a minimum
    size of 150 mm: each corner arc's one chord (28 mm) is below a third of its neighbours'
    edges. Sharpened (core.corners, the default) the corners are the hole's box corners, a
    repair says so, and the elements round the hole conform (measured: 58 elements, lambda
    79.3, shortest / longest edge 0.06 -> 52, 100.0, 0.61). The same from a FreeCAD face whose
    hole is drawn with fillets (an outline opening)."""
    import FreeCAD
    import Part

    from freecad_shipmesh.app import shapes

    d = dm.ElementDictionary(name="web")
    for k, xyz in enumerate(((0, 0, 0), (3000, 0, 0), (3000, 0, -600), (0, 0, -600))):
        d.points[str(k)] = np.array(xyz, dtype=float)
    hole = dm.ParametricOpening(1500.0, 300.0, 0.0, 400.0, 200.0, 20.0)
    d.plates["W"] = dm.Plate("W", ["0", "1", "2", "3"], kind="web", thickness=10.0,
                             openings=[hole])
    if route == "freecad face":
        frame = d.plate_frame(d.plates["W"])
        edges = [Part.LineSegment(*(FreeCAD.Vector(*p) for p in s.points)).toShape()
                 if s.kind == "line" else Part.Arc(*(FreeCAD.Vector(*p) for p in s.points))
                 .toShape() for s in hole.segments(frame)]
        outer = Part.makePolygon([FreeCAD.Vector(*d.points[c]) for c in "01230"])
        face = Part.Face([outer, Part.Wire(edges)])
        doc = FreeCAD.newDocument("sharp_corners")
        try:
            obj = doc.addObject("Part::Feature", "Web")
            obj.Shape = face
            doc.recompute()
            d = shapes.dictionary_from_document(doc, warnings=[])
        finally:
            FreeCAD.closeDocument(doc.Name)
        assert isinstance(next(iter(d.plates.values())).openings[0], dm.OutlineOpening)
    measured = {}
    for fraction in (0.0, MeshOptions().sharp_corners):
        options = MeshOptions(min_size=150.0, max_size=225.0, sharp_corners=fraction)
        refined = refine.refine(d, options)
        result, _ = mesher.mesh_structure(refined, options)
        measured[fraction] = quality.summary(result, quality.element_quality(result))
        sharpened = [r for r in refined.report["repairs"]
                     if r["kind"] == "opening corners sharpened"]
        assert [round(r["radius"], 6) for r in sharpened] == ([20.0] if fraction else [])
        corner = np.array([1720.0, 0.0, -420.0])  # the hole's box corner
        assert (np.min(np.linalg.norm(result.nodes - corner, axis=1)) < 1e-6) == bool(fraction)
    assert measured[0.0]["min_edge_ratio"] < 1.0 / 3.0 <= measured[0.2357]["min_edge_ratio"]
    assert measured[0.2357]["lambda"] > measured[0.0]["lambda"]


def test_g1_through_a_freecad_document_meshes_like_its_dictionary():
    """The same model read back from the FreeCAD document the import builds (no size hints
    there, webs and their strips as objects): about the same mesh as from its JSON. Session
    4 broke this once (49,490 against 10,831 elements: a web's strip levels taken from
    strips whose corners had moved at one end) and only a screenshot showed it."""
    import FreeCAD

    from freecad_shipmesh.app import shapes

    dictionary = formats.load(reference_path("G1"))
    doc = shapes.build_document(dictionary, name="G1_roundtrip")
    try:
        read_back = shapes.dictionary_from_document(doc, warnings=[])
    finally:
        FreeCAD.closeDocument(doc.Name)
    counts = {}
    for name, d in (("json", dictionary), ("document", read_back)):
        refined = refine.refine(d, MeshOptions())
        result, _ = mesh(refined)
        summary = quality.summary(result, quality.element_quality(result))
        counts[name] = summary["elements"]
        assert summary["lambda"] >= 97.0, name
    assert counts["document"] <= 1.1 * counts["json"]
