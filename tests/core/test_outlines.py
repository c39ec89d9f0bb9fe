"""An opening's outline meshed again at another count (core.mesher: _Outline, set_curves,
replay_outlines, own_curves), on a plate with a round hole in Gmsh alone."""

import types

import numpy as np
import pytest

gmsh = pytest.importorskip("gmsh")

from freecad_shipmesh.core import mesher  # noqa: E402


@pytest.fixture
def holed_plate(gmsh_session):
    """A 1,000 x 600 plate with a 240 mm hole, its 1D mesh made: (surface, hole curve)."""
    gmsh.model.add("holed")
    occ = gmsh.model.occ
    plate = occ.addRectangle(0, 0, 0, 1000, 600)
    hole = occ.addDisk(500, 300, 0, 120, 120)
    (face,), _ = occ.cut([(2, plate)], [(2, hole)])
    occ.synchronize()
    gmsh.option.setNumber("Mesh.MeshSizeMax", 100)
    gmsh.option.setNumber("Mesh.RecombineAll", 1)
    gmsh.model.mesh.generate(1)
    curves = [abs(c) for _, c in gmsh.model.getBoundary([face], oriented=True)]
    circle = next(c for c in curves if gmsh.model.getType(1, c) != "Line")
    return face[1], circle


def _one_d():
    """The 1D mesh: its nodes (tag, coordinates) and its lines by their nodes (their own
    tags are not kept: Gmsh renumbers elements when it meshes)."""
    tags, xyz, _ = gmsh.model.mesh.getNodes(1, -1, includeBoundary=True)
    _, _, nodes = gmsh.model.mesh.getElements(1)
    return (sorted(zip(tags.tolist(), map(tuple, np.round(xyz.reshape(-1, 3), 9).tolist()))),
            sorted(map(tuple, nodes[0].reshape(-1, 2).tolist())))


def test_an_outline_put_at_another_count_and_restored_leaves_the_1d_mesh_as_it_was(
        holed_plate):
    """The hole takes 4 segments more (its nodes spaced evenly round it, joined to the
    curve's end node), and its original mesh put back gives the very nodes, tags and lines:
    the variants of a poor face are tried on the 1D mesh the whole model shares."""
    surface, circle = holed_plate
    before = _one_d()
    outline = mesher._Outline([circle])
    count = outline.counts()[circle]
    assert count >= 6
    varied = outline.varied(4)
    assert varied == {circle: count + 4}
    tag = [int(gmsh.model.mesh.getMaxNodeTag()) + 1]
    made = outline.varied_mesh(varied, tag)
    mesher.set_curves(made)
    tags, xyz, _, _ = made[circle]
    assert len(tags) == count + 3
    assert np.allclose(np.linalg.norm(xyz - [500.0, 300.0, 0.0], axis=1), 120.0)
    chord = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
    assert np.ptp(chord) < 1e-6  # evenly spaced round the circle
    _, elements, nodes = gmsh.model.mesh.getElements(1, circle)
    pairs = nodes[0].reshape(-1, 2)
    assert len(elements[0]) == count + 4
    assert np.array_equal(pairs[1:, 0], pairs[:-1, 1])  # one chain, round to its start
    assert pairs[0, 0] == pairs[-1, 1]
    gmsh.option.setNumber("Mesh.Renumber", 0)
    gmsh.model.mesh.generate(2)
    on_hole = set(gmsh.model.mesh.getElements(2, surface)[2][0].tolist()) & set(tags.tolist())
    assert on_hole == set(tags.tolist())  # the face is meshed on the new outline
    gmsh.model.mesh.clear([(2, surface)])
    mesher.set_curves(outline.original)
    assert _one_d() == before


def test_an_outline_fewer_than_four_segments_is_not_tried(holed_plate):
    _, circle = holed_plate
    outline = mesher._Outline([circle])
    count = outline.counts()[circle]
    assert outline.varied(4 - count) == {circle: 4}
    assert outline.varied(3 - count) is None


def test_a_kept_outline_is_replayed_and_the_snapshot_points_at_it(holed_plate):
    """What a forked process kept (its snapshot holding the outline's new nodes among its
    inner nodes, tagged from that process's count) is put into this model's 1D mesh with tags
    of its own, and the snapshot's elements point at them: every element node is then a node
    of the model or an inner node of the snapshot, and no inner node is an outline node."""
    surface, circle = holed_plate
    outline = mesher._Outline([circle])
    tag = [int(gmsh.model.mesh.getMaxNodeTag()) + 1]
    made = outline.varied_mesh(outline.varied(2), tag)
    mesher.set_curves(made)
    gmsh.option.setNumber("Mesh.Renumber", 0)
    gmsh.model.mesh.generate(2)
    inner, xyz, quads, tris = mesher._snapshot(surface)
    gmsh.model.mesh.clear([(2, surface)])
    mesher.set_curves(outline.original)
    new_tags, new_xyz, _, _ = made[circle]
    snapshots = {surface: (np.concatenate([inner, new_tags]), np.vstack([xyz, new_xyz]), quads,
                           tris)}
    assert mesher.replay_outlines(snapshots, {surface: made}) == 1
    inner2, xyz2, quads2, tris2 = snapshots[surface]
    assert len(inner2) == len(inner)
    model_tags = set(gmsh.model.mesh.getNodes()[0].tolist())
    used = set(np.concatenate([quads2.ravel(), tris2.ravel()]).tolist())
    assert used <= model_tags | set(inner2.tolist())
    hole_tags, hole_xyz, _ = gmsh.model.mesh.getNodes(1, circle, includeBoundary=False)
    assert len(hole_tags) == len(new_tags)
    assert not set(hole_tags.tolist()) & set(inner2.tolist())
    assert np.allclose(np.sort(hole_xyz.reshape(-1, 3), axis=0), np.sort(new_xyz, axis=0))


def test_own_curves_are_those_of_one_face_without_a_rod():
    """A hole's outline (curve 9) is its face's own; a curve two faces share (5), one that
    carries a stiffener (7) and the faces of a congruent class (`held`) are not."""
    model = types.SimpleNamespace(
        surfaces=np.array([1, 2]),
        surface_curves={1: [5, 6, -7, 9], 2: [-5, 8]},
        curve_rod={5: None, 6: None, 7: "s1", 8: None, 9: None})
    assert mesher.own_curves(model, [1, 2]) == {1: [6, 9], 2: [8]}
    assert mesher.own_curves(model, [1, 2], held={2}) == {1: [6, 9]}


def test_an_arc_keeps_the_segments_opening_segments_asks(holed_plate):
    """An outline never goes below the count --opening-segments gives its arcs: a round hole
    of 6 at least is not tried as a square of 4 chords."""
    _, circle = holed_plate
    outline = mesher._Outline([circle], {circle: 6})
    count = outline.counts()[circle]
    assert outline.varied(6 - count) == {circle: 6}
    assert outline.varied(5 - count) is None
