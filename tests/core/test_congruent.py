"""Classes of congruent faces (core/congruent.py): moved and turned-over copies of a face are
found, anything else is not, and a copy's mesh lands on the target's own nodes."""

import numpy as np

from freecad_shipmesh.core import congruent

SCALE = 10000.0


def rotation(axis, angle):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def band_outline():
    """The boundary nodes of a web band: a 650 x 600 rectangle, nodes every ~100 mm, with an
    off-centre hole of 10 nodes (not symmetric, so only one motion maps it onto itself)."""
    pts = []
    for x in np.linspace(0.0, 650.0, 7)[:-1]:
        pts.append((x, 0.0))
    for y in np.linspace(0.0, 600.0, 5)[:-1]:
        pts.append((650.0, y))
    for x in np.linspace(650.0, 0.0, 7)[:-1]:
        pts.append((x, 600.0))
    for y in np.linspace(600.0, 0.0, 5)[:-1]:
        pts.append((0.0, y))
    t = np.linspace(0.0, 2 * np.pi, 10, endpoint=False)
    pts += list(zip(280.0 + 120.0 * np.cos(t), 330.0 + 100.0 * np.sin(t)))
    xy = np.array(pts)
    return np.column_stack([xy, np.zeros(len(xy))])


def moved(xyz, rot, shift):
    return xyz @ rot.T + shift


def face(tags, xyz, held=None):
    return (np.asarray(tags), xyz, np.zeros(len(tags), bool) if held is None else held)


def test_moved_and_turned_over_faces_are_one_class_and_copies_land_on_their_nodes():
    base = band_outline()
    n = len(base)
    turn = rotation((1.0, 0.3, 0.2), 1.1)
    flip = rotation((1.0, 0.0, 0.0), np.pi)  # the same plate seen from its other side
    shuffle = np.random.default_rng(1).permutation(n)
    faces = {
        1: face(np.arange(100, 100 + n), base),
        2: face(np.arange(200, 200 + n), moved(base, turn, (5e3, -2e3, 7e2))),
        3: face(np.arange(300, 300 + n)[shuffle], moved(base, flip @ turn, (1e3, 0.0, 0.0))[
            shuffle]),
    }
    groups = congruent.classes(faces, SCALE)
    assert len(groups) == 1 and [m.face for m in groups[0]] == [1, 2, 3]
    members = {m.face: m for m in groups[0]}
    inner = np.array([[300.0, 150.0, 0.0], [500.0, 480.0, 0.0]])  # interior nodes of face 1
    quads = np.array([[100, 101, 9001, 9002]])
    for target, rot, shift, tags in ((2, turn, (5e3, -2e3, 7e2), np.arange(200, 200 + n)),
                                     (3, flip @ turn, (1e3, 0.0, 0.0), np.arange(300, 300 + n))):
        copy = congruent.Copy(members[1], members[target])
        inner_tags, inner_xyz, q, _ = copy.snapshot((np.array([9001, 9002]), inner, quads,
                                                     np.zeros((0, 3), np.int64)))
        assert np.allclose(inner_xyz, moved(inner, rot, shift), atol=1e-6)
        assert q.tolist() == [[tags[0], tags[1], 9001, 9002]]  # boundary retagged, inner kept
        assert inner_tags.tolist() == [9001, 9002]


def test_faces_that_differ_are_not_copies():
    base = band_outline()
    n = len(base)
    stretched = base * np.array([1.001, 1.0, 1.0])  # 0.65 mm longer: another face
    dented = base.copy()
    dented[-3] += (0.0, 3.0, 0.0)  # one hole node 3 mm off
    faces = {1: face(np.arange(n), base), 2: face(np.arange(n, 2 * n), stretched),
             3: face(np.arange(2 * n, 3 * n), dented)}
    assert congruent.classes(faces, SCALE) == []


def test_embedded_nodes_must_land_on_embedded_nodes():
    base = band_outline()
    n = len(base)
    held = np.zeros(n, bool)
    held[-10:] = True  # the hole's nodes are an embedded curve's on face 1 only
    faces = {1: face(np.arange(n), base, held), 2: face(np.arange(n, 2 * n), base + 1e3)}
    assert congruent.classes(faces, SCALE) == []
    faces[2] = face(np.arange(n, 2 * n), base + 1e3, held)
    assert len(congruent.classes(faces, SCALE)) == 1


def test_a_face_without_a_unique_frame_or_out_of_plane_is_left_alone():
    square = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [2, 1, 0], [2, 2, 0], [1, 2, 0],
                       [0, 2, 0], [0, 1, 0]], dtype=float) * 300.0
    bent = band_outline()
    bent[3, 2] = 40.0  # a node 40 mm off the plane
    faces = {1: face(np.arange(8), square), 2: face(np.arange(8, 16), square + 5e3),
             3: face(np.arange(100, 100 + len(bent)), bent),
             4: face(np.arange(200, 200 + len(bent)), bent + 5e3)}
    assert congruent.classes(faces, SCALE) == []
