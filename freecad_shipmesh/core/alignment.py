"""Node alignment for mapped faces: the inner nodes of the curves of mapped faces are moved
along their curves so that opposite sides of every mapped face agree past T-junctions (a
stiffener or web ending on a side). Called by core.mesher after the 1D mesh; Gmsh and numpy
only."""

import numpy as np

import gmsh

ALIGN_ITERATIONS = 500  # conjugate-gradient steps of the node alignment (see align_nodes)
ALIGN_MIN_GAP = 0.5  # a moved node keeps at least this fraction of its curve's spacing
ALIGN_ROUNDS = 6  # rounds of freezing the curves of faces the alignment made worse
ALIGN_MAX_SKEW = 35.0  # degrees: an aligned face sheared more is meshed free on uniform nodes


def _side_curves(model, start, side):
    """The curves of one side of a mapped face from its start corner: (curve, forward?, offset
    along the side) each, and the side's length."""
    at = start
    entries, offset = [], 0.0
    for c in side:
        ends = model.curve_ends[c]
        forward = ends[0] == at
        at = ends[1] if forward else ends[0]
        entries.append((c, forward, offset))
        offset += model.length[c]
    return entries, offset


ALIGN_REGULARISATION = 1e-3  # weight pulling each node back to its uniform place
ALIGN_PROXIMAL_STEPS = 1  # solves again, held at the last solution instead: the pull's bias
# (1e-4 mm where a node aligns 15 mm away) goes, and a grid the alignment makes exact is exact
# (G1's 150 x 50 mm quads measured 2e-7 under the edge ratio 1/3: 4 red elements)


def span_height(sides, seg, length, a):
    """Length of the sides a and a + 2 of a mapped face (mean) and the spacing across them: a
    shift s of a grid line's ends along them shears it by atan(s * span / height)."""
    span = 0.5 * (sum(length[c] for c in sides[a]) + sum(length[c] for c in sides[(a + 2) % 4]))
    height = np.mean([sum(length[c] for c in sides[k]) / sum(seg[c] for c in sides[k])
                      for k in ((a + 1) % 4, (a + 3) % 4)])
    return span, float(height)


def _least_squares_alignment(u0, node, movable, total, off, length, forward, fixed, pa, pb,
                             weight_of_pair, proximal=ALIGN_PROXIMAL_STEPS):
    """Node places (0..1 along their curves) that best give every slot pa[e] the fraction
    1 - that of slot pb[e] (the two ends of a grid line across a mapped face; each weighted
    by span / height, so the error is one of shear angle), slightly held
    at their uniform places u0 (so unconstrained nodes stay put), then `proximal` times at
    the last solution: linear least squares, solved
    by conjugate gradients on the normal equations. A slot's fraction along its side is affine
    in its node's place: (off + length * (u or 1 - u)) / total, or fixed for a vertex."""
    u = _held_least_squares(u0, node, movable, total, off, length, forward, fixed, pa, pb,
                            weight_of_pair)
    for _ in range(proximal):
        u = _held_least_squares(u, node, movable, total, off, length, forward, fixed, pa, pb,
                                weight_of_pair)
    return u


def _held_least_squares(u0, node, movable, total, off, length, forward, fixed, pa, pb,
                        weight_of_pair):
    """One least-squares solve of _least_squares_alignment, each node held at u0."""
    sign = np.where(forward > 0, 1.0, -1.0)
    alpha = np.where(movable, sign * length / total, 0.0)
    beta = np.where(movable, (off + np.where(forward > 0, 0.0, length)) / total, fixed)
    n = len(u0)
    rows = np.arange(len(pa))
    col = np.concatenate([np.maximum(node[pa], 0), np.maximum(node[pb], 0)])
    row = np.concatenate([rows, rows])
    val = np.concatenate([alpha[pa] * weight_of_pair, alpha[pb] * weight_of_pair])
    rhs = (1.0 - beta[pa] - beta[pb]) * weight_of_pair
    weight = np.sqrt(ALIGN_REGULARISATION)

    def apply(u):  # M u: the pair rows, then the regularisation rows
        out = np.bincount(row, weights=val * u[col], minlength=len(rows))
        return np.concatenate([out, weight * u])

    def apply_t(r):  # M^T r
        out = np.bincount(col, weights=val * r[row], minlength=n)
        return out + weight * r[len(rows):]

    d = np.concatenate([rhs, weight * u0])
    u = u0.copy()
    residual = apply_t(d - apply(u))
    direction = residual.copy()
    norm = residual @ residual
    enough = 1e-16 * max(norm, 1e-300)  # residual down by 1e-8: nodes placed to ~1e-8
    for _ in range(ALIGN_ITERATIONS):
        if norm < enough:
            break
        q = apply_t(apply(direction))
        step = norm / max(direction @ q, 1e-300)
        u += step * direction
        residual -= step * q
        new_norm = residual @ residual
        direction = residual + (new_norm / norm) * direction
        norm = new_norm
    return np.clip(u, 0.0, 1.0)


def align_nodes(model, mapped, seg, loose=()):
    """Move the inner nodes of the curves of mapped faces along their curves so that opposite
    sides of every mapped face place their nodes at the same fractions (a grid without shear):
    where a side is made of several curves (a T-junction: a stiffener or web ending on it), the
    junction is a node the opposite side cannot have, and uniform spacing on both sides shears
    the grid by up to half an element. The inner nodes take the places that best align every
    grid line (least squares, see _least_squares_alignment); vertices stay, so the junctions'
    positions spread along chains of mapped faces as far as nothing else holds them. Curves of
    free faces keep uniform nodes; where a face comes out more sheared than with uniform nodes,
    or more than ALIGN_MAX_SKEW, its curves are held uniform too and the rest solved again.
    Nodes keep their order and ALIGN_MIN_GAP of their spacing. Faces in `loose` (meshed free
    after, see mesher.loose_ended) align their sides 0 and 2 only. Call after generate(1).
    Returns the largest remaining shear (degrees) per mapped face."""
    curves = sorted({c for _, sides in mapped.values() for side in sides for c in side})
    if not curves:
        return {}
    index, u, params, tags = {}, [], {}, {}
    for c in curves:
        node_tags, _, t = gmsh.model.mesh.getNodes(1, c, includeBoundary=False)
        lo, hi = gmsh.model.getParametrizationBounds(1, c)
        t = np.asarray(t, dtype=float)
        order = np.argsort(t)
        tags[c] = np.asarray(node_tags, dtype=np.int64)[order]
        params[c] = (lo[0], hi[0])
        index[c] = len(u)
        u.extend(((t[order] - lo[0]) / (hi[0] - lo[0])).tolist())
    u = np.array(u)
    if not len(u):  # every mapped curve one segment long: no inner node to align
        return {}
    # a slot per node along each side of each mapped face: (node index, or -1 for a vertex,
    # side length, offset of its curve, curve length, forward?, a vertex's fixed fraction)
    pair_a, pair_b, pair_weight, slot_info = [], [], [], []

    def side_slots(start, side):
        entries, total = _side_curves(model, start, side)
        slots = [(-1, total, 0.0, 1.0, True, 0.0)]
        for c, forward, offset in entries:
            k = len(tags[c])
            ids = range(index[c], index[c] + k)
            ids = ids if forward else reversed(ids)
            for i in ids:
                slots.append((i, total, offset, model.length[c], forward, 0.0))
            slots.append((-1, total, 0.0, 1.0, True, (offset + model.length[c]) / total))
        return slots

    skew_faces = []
    for s, (corners, sides) in mapped.items():
        slots = [side_slots(corners[k], sides[k]) for k in range(4)]
        for a, b in ((0, 2),) if s in loose else ((0, 2), (1, 3)):
            sa, sb = slots[a], slots[b]
            if len(sa) != len(sb):
                continue
            base = len(slot_info)
            slot_info.extend(sa)
            slot_info.extend(sb)
            n = len(sa)
            span, height = span_height(sides, seg, model.length, a)
            for i in range(n):  # side b runs the other way round
                pair_a.append(base + i)
                pair_b.append(base + n + (n - 1 - i))
            pair_weight.extend([span / height] * n)
            skew_faces.append((s, base, n, a, span, height))
    info = np.array([(i, total, off, length, 1.0 if f else 0.0, fixed)
                     for i, total, off, length, f, fixed in slot_info], dtype=float)
    node = info[:, 0].astype(np.int64)
    total, off, length, forward, fixed = info[:, 1], info[:, 2], info[:, 3], info[:, 4], info[:, 5]
    pa, pb = np.array(pair_a, dtype=np.int64), np.array(pair_b, dtype=np.int64)
    movable = node >= 0

    def fractions(u):
        local = np.where(forward > 0, u[np.maximum(node, 0)], 1.0 - u[np.maximum(node, 0)])
        return np.where(movable, (off + length * local) / total, fixed)

    weights = np.array(pair_weight)
    spans = [(first, count, span, height) for _, first, count, _, span, height in skew_faces]

    firsts = np.array([first for first, _, _, _ in spans], dtype=np.int64)
    counts = np.array([count for _, count, _, _ in spans], dtype=np.int64)
    scale = np.array([span / height for _, _, span, height in spans])
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    within = np.arange(counts.sum()) - np.repeat(starts, counts)
    slot_a = np.repeat(firsts, counts) + within
    slot_b = np.repeat(firsts + 2 * counts - 1, counts) - within  # side b runs backwards

    def shear(u):
        """The largest shear (degrees) of each face pair's grid lines with the nodes at u."""
        f = fractions(u)
        worst = np.maximum.reduceat(np.abs(f[slot_a] - (1.0 - f[slot_b])), starts)
        return np.degrees(np.arctan(worst * scale))

    owner = np.concatenate([np.full(len(tags[c]), k) for k, c in enumerate(curves)])
    position = np.concatenate([np.arange(len(tags[c])) for c in curves])
    gaps = np.concatenate([np.full(len(tags[c]), ALIGN_MIN_GAP / seg[c]) for c in curves])

    def ordered(u):
        """Each curve's nodes in order, at least ALIGN_MIN_GAP of its spacing apart (running
        maxima and minima per curve: the curves are offset by 2 so they cannot mix)."""
        shift = 2.0 * owner - position * gaps
        v = np.maximum.accumulate(np.clip(u, gaps, 1.0 - gaps) + shift) - shift
        v = np.minimum(v, 1.0 - gaps) + shift
        return np.minimum.accumulate(v[::-1])[::-1] - shift

    u0 = u.copy()
    before = shear(u0)
    frozen = np.zeros(len(u0), dtype=bool)
    for t in model.surfaces:  # free faces keep uniform boundaries (measured better)
        if int(t) not in mapped:
            for c in model.surface_curves[int(t)]:
                if abs(c) in index:
                    frozen[index[abs(c)]:index[abs(c)] + len(tags[abs(c)])] = True
    face_nodes = [np.concatenate([np.arange(index[c], index[c] + len(tags[c]))
                                  for side in mapped[s][1] for c in side])
                  for s, *_ in skew_faces]
    after, held = before, np.zeros(len(spans), dtype=bool)
    for _ in range(ALIGN_ROUNDS):
        free = movable & ~frozen[np.maximum(node, 0)]
        u = _least_squares_alignment(u0, node, free, total, off, length, forward,
                                     np.where(free, fixed, fractions(u0)), pa, pb, weights)
        u = ordered(np.where(frozen, u0, u))
        after = shear(u)
        # a face made worse carries a conflict it should not; a face still sheared past
        # MAX_SKEW is meshed free, on the uniform nodes the free mesher is known to take
        worse = np.flatnonzero(((after > before + 0.5) | (after > ALIGN_MAX_SKEW)) & ~held)
        if not len(worse):
            break
        for k in worse:
            frozen[face_nodes[k]] = True
            held[k] = True
    else:
        u, after = u0, before
    for c in curves:
        first, k = index[c], len(tags[c])
        moved = np.flatnonzero(np.abs(u[first:first + k] - u0[first:first + k]) > 1e-9)
        if not len(moved):
            continue
        lo, hi = params[c]
        t = lo + u[first:first + k][moved] * (hi - lo)
        xyz = np.array(gmsh.model.getValue(1, c, t.tolist())).reshape(-1, 3)
        for tag, p, tt in zip(tags[c][moved], xyz, t):
            gmsh.model.mesh.setNode(int(tag), p.tolist(), [float(tt)])
    residual = {}
    for (s, *_), angle in zip(skew_faces, after):
        residual[s] = max(residual.get(s, 0.0), float(angle))
    return residual
