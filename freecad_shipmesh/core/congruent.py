"""Congruent faces: ship structures repeat (every web frame of a midship block, every panel
between two stiffeners), so many faces of a refined structure are the same face moved. Gmsh's
Frontal-Delaunay for Quads costs several milliseconds per face whatever its size; a face whose
boundary nodes are another's moved rigidly takes a copy of that face's mesh instead, moved the
same way (angles, edge ratios and SICN are unchanged by a rigid motion).

Pure numpy: the mesher hands in each face's boundary nodes and gets back classes of congruent
faces with, for each copy, the node correspondence and the motion."""

import numpy as np

from .mesh import retagged

KEY_QUANTUM = 1e-5  # of the model's size: canonical coordinates are rounded to this for the key
MATCH_TOLERANCE = 1e-6  # of the model's size: every boundary node must land this close
FRAME_GAP = 1e-4  # relative gap the principal extents need for a face's frame to be unique
_KEY_OFFSET = 0.318309886  # quanta: keeps round numbers of the model off rounding boundaries


class Member:
    """One face of a class: its boundary node tags in canonical order, and its frame."""

    def __init__(self, face, tags, frame, centre, canonical_xyz):
        self.face = face
        self.tags = tags
        self.frame = frame
        self.centre = centre
        self.canonical_xyz = canonical_xyz


class Copy:
    """The mesh of one member of a class moved onto another: x_target = target centre +
    (x_source - source centre) @ rotation; boundary node tags swapped in canonical order."""

    def __init__(self, source, target):
        self.source = source.face
        order = np.argsort(source.tags)
        self.source_tags = source.tags[order]
        self.target_tags = target.tags[order]
        self.rotation = source.frame.T @ target.frame
        self.source_centre = source.centre
        self.target_centre = target.centre

    def move(self, xyz):
        return self.target_centre + (np.asarray(xyz, dtype=float).reshape(-1, 3)
                                     - self.source_centre) @ self.rotation

    def retag(self, conn):
        """The source's connectivity with its boundary node tags replaced by the target's
        (interior tags are kept: the mesh renumbers every face's interior)."""
        if not len(conn):
            return conn
        return retagged(conn, self.source_tags, self.target_tags)

    def snapshot(self, source_snapshot):
        """A face snapshot (interior tags, interior xyz, quads, triangles) moved onto the
        target."""
        inner_tags, inner_xyz, quads, tris = source_snapshot
        return inner_tags, self.move(inner_xyz), self.retag(quads), self.retag(tris)


def _canonical(xyz, scale):
    """(key, order, frame, centre) of a planar node set, or None when its frame is not unique
    (near-equal principal extents) or it is not planar. The frame's axes have the signs that
    make the smallest key, so congruent sets (mirror images included: a flipped plate is the
    same plate turned over) get the same key."""
    centre = xyz.mean(axis=0)
    local = xyz - centre
    _, sv, vt = np.linalg.svd(local, full_matrices=False)
    if len(sv) < 3 or sv[1] <= FRAME_GAP * sv[0] or sv[0] - sv[1] <= FRAME_GAP * sv[0]:
        return None
    if sv[2] > MATCH_TOLERANCE * scale * np.sqrt(len(xyz)):
        return None
    e1, e2 = vt[0], vt[1]
    best = None
    for s1 in (1.0, -1.0):
        for s2 in (1.0, -1.0):
            frame = np.array([s1 * e1, s2 * e2, np.cross(s1 * e1, s2 * e2)])
            q = local @ frame.T
            rounded = np.floor(q[:, :2] / (KEY_QUANTUM * scale) + _KEY_OFFSET).astype(np.int64)
            order = np.lexsort((rounded[:, 1], rounded[:, 0]))
            key = rounded[order].tobytes()
            if best is None or key < best[0]:
                best = (key, order, frame, q[order])
    key, order, frame, q = best
    return key, order, frame, centre, q


def classes(faces, scale):
    """Classes of congruent faces among `faces` ({face: (node tags, their xyz, held)}, in a
    fixed order; held marks the nodes of embedded curves and points, which must land on held
    nodes): a list of classes of two or more Members each, members in the given order, classes
    in the order of their first member (nothing depends on timing or hashing)."""
    by_key = {}
    for face, (tags, xyz, held) in faces.items():
        tags = np.asarray(tags, dtype=np.int64)
        xyz = np.asarray(xyz, dtype=float).reshape(-1, 3)
        held = np.asarray(held, dtype=bool)
        if len(tags) < 3 or len(np.unique(tags)) != len(tags):
            continue
        found = _canonical(xyz, scale)
        if found is None:
            continue
        key, order, frame, centre, q = found
        member = Member(face, tags[order], frame, centre, q)
        group = by_key.setdefault((len(tags), key, held[order].tobytes()), [])
        if group and np.max(np.abs(q - group[0].canonical_xyz)) > MATCH_TOLERANCE * scale:
            continue
        group.append(member)
    return [group for group in by_key.values() if len(group) > 1]
