"""Stage 5: join visible pieces into maximal polylines.

Pieces join through shared end points (mesh vertices or split points, by id: exact topology).
Where more than two pieces meet, the straightest pairs continue and the others end there.
Free ends closer than a small image-space tolerance are joined too (mends what topology cannot,
e.g. seams of separate parts). Ordering is done by list ranking with pointer jumping, so there
is no Python loop per piece; the output is deterministic.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from lineart.core.paths import SEGMENT_ATTRS, Paths
from lineart.core.vectors import row_dot, row_norm


def _pair_ends(node: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Pair up piece ends meeting at a node: (2N,) node id per end slot, (2N, 2) outgoing image
    direction per end slot. Returns ``partner`` (2N,) int64 (-1: the end is free)."""
    n = len(node)
    partner = np.full(n, -1, dtype=np.int64)
    order = np.lexsort((np.arange(n), node))
    sn = node[order]
    start = np.ones(n, dtype=bool)
    start[1:] = sn[1:] != sn[:-1]
    first = np.flatnonzero(start)
    deg = np.diff(np.append(first, n))
    # degree 2: the two ends continue each other
    two = first[deg == 2]
    partner[order[two]] = order[two + 1]
    partner[order[two + 1]] = order[two]
    # degree 3: the straightest pair of the three continues (vectorised)
    three = first[deg == 3]
    if len(three):
        s = order[np.stack([three, three + 1, three + 2], axis=1)]  # (M, 3) slots
        d = direction[s]
        pairs = np.array([[0, 1], [0, 2], [1, 2]])
        # straight continuation: outgoing directions opposite, dot close to -1
        score = np.stack([(d[:, i] * d[:, j]).sum(1) for i, j in pairs], axis=1)
        best = np.argmin(score, axis=1)
        i, j = pairs[best, 0], pairs[best, 1]
        si, sj = s[np.arange(len(s)), i], s[np.arange(len(s)), j]
        partner[si] = sj
        partner[sj] = si
    # degree 4 and more (rare): greedy straightest pairs, node by node
    for f, k in zip(first[deg >= 4].tolist(), deg[deg >= 4].tolist()):
        s = order[f : f + k]
        d = direction[s]
        score = d @ d.T
        iu, ju = np.triu_indices(k, 1)
        cand = np.argsort(score[iu, ju], kind="stable")
        used = np.zeros(k, dtype=bool)
        for c in cand.tolist():
            i, j = iu[c], ju[c]
            if not used[i] and not used[j]:
                used[i] = used[j] = True
                partner[s[i]] = s[j]
                partner[s[j]] = s[i]
    return partner


def _mend(partner: np.ndarray, points: np.ndarray, tol: float) -> None:
    """Join free end slots whose points are mutual nearest neighbours within ``tol`` (in place)."""
    from scipy.spatial import cKDTree

    free = np.flatnonzero(partner < 0)
    if len(free) < 2 or tol <= 0:
        return
    tree = cKDTree(points[free])
    dist, nn = tree.query(points[free], k=2, distance_upper_bound=tol)
    cand = np.isfinite(dist[:, 1])
    other = np.where(cand, nn[:, 1], -1)
    # mutual nearest neighbours, and never the two ends of one piece
    i = np.flatnonzero(cand)
    j = other[i]
    mutual = other[j] == i
    a, b = free[i[mutual]], free[j[mutual]]
    ok = (a < b) & ((a >> 1) != (b >> 1))
    a, b = a[ok], b[ok]
    partner[a] = b
    partner[b] = a


def _rank(succ: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """List ranking over ``succ`` (n,) (-1 ends a list). Returns ``(terminal, distance, cyclic)``:
    the last slot reached, the number of steps to it, and whether the slot lies on a cycle."""
    n = len(succ)
    idx = np.arange(n)
    ptr = np.where(succ >= 0, succ, idx)
    dist = (succ >= 0).astype(np.int64)
    for _ in range(max(1, int(np.ceil(np.log2(max(n, 2)))) + 1)):
        dist = dist + dist[ptr]
        ptr = ptr[ptr]
    cyclic = succ[ptr] >= 0
    return ptr, dist, cyclic


def join(
    nodes: np.ndarray,
    px: np.ndarray,
    mend_px: float = 1e-3,
    *,
    end_attrs: Mapping[str, np.ndarray] | None = None,
    piece_attrs: Mapping[str, np.ndarray] | None = None,
) -> Paths:
    """Chain pieces into polylines.

    ``nodes`` (N, 2) int64 end-point ids (equal ids join exactly); ``px`` (N, 2, 2) float64 end
    points in pixels; ``mend_px``: free ends closer than this (pixels) join as well.
    Returns :class:`Paths` ordered by their smallest piece index, each starting at a free end
    (open paths) or at its smallest piece (closed paths).

    Per-vertex attributes of the result (``Paths.attrs``): ``end_attrs`` name -> (N, 2) values
    at the pieces' ends (a vertex takes the value of the end its pixel position comes from:
    the entry end of a path's first piece, else the exit end of the piece before it);
    ``piece_attrs`` name -> (N,) values per piece (a vertex takes the value of the piece leaving
    it; an open path's last vertex that of its last piece).
    """
    n = len(nodes)
    if n == 0:
        given = {**(end_attrs or {}), **(piece_attrs or {})}
        return Paths(
            np.zeros((0, 2)),
            np.zeros(1, dtype=np.int64),
            np.zeros(0, dtype=bool),
            {k: np.zeros(0, dtype=np.asarray(v).dtype) for k, v in given.items()},
        )
    names = tuple(end_attrs or ()) + tuple(piece_attrs or ())
    # end slot 2p is the start of piece p, 2p + 1 its end
    node = nodes.reshape(-1)
    pts = px.reshape(-1, 2)
    vec = px[:, 1] - px[:, 0]
    unit = vec / np.maximum(row_norm(vec)[:, None], 1e-300)
    direction = np.empty((2 * n, 2))
    direction[0::2] = unit  # leaving the node into the piece
    direction[1::2] = -unit
    partner = _pair_ends(node, direction)
    _mend(partner, pts, mend_px)
    slots = np.arange(2 * n)
    # entering a piece at slot x, we leave it at x ^ 1 and enter the next one at partner[x ^ 1]
    succ = partner[slots ^ 1]
    term, dist, cyclic = _rank(succ)
    closed_slot = cyclic.copy()
    if cyclic.any():
        # break every directed cycle at its smallest slot: min over the cycle by pointer jumping
        cyc = np.flatnonzero(cyclic)
        m = slots.copy()
        ptr = np.where(succ >= 0, succ, slots)
        for _ in range(max(1, int(np.ceil(np.log2(max(2 * n, 2)))) + 1)):
            m = np.minimum(m, m[ptr])
            ptr = ptr[ptr]
        heads = cyc[m[cyc] == cyc]
        # cut the edge entering each head: the slot whose successor is the head
        pred = np.full(2 * n, -1, dtype=np.int64)
        has = succ >= 0
        pred[succ[has]] = slots[has]
        succ = succ.copy()
        succ[pred[heads]] = -1
        term, dist, _ = _rank(succ)
        keep_cycle = (m % 2) == 0  # of the two directions of a cycle, the one through an even minimum
    else:
        keep_cycle = np.zeros(2 * n, dtype=bool)
    # of the two directions of an open path keep the one whose start slot is smaller
    start = term[slots ^ 1] ^ 1
    keep_path = start < (term ^ 1)
    keep = np.where(closed_slot, keep_cycle, keep_path)
    ks = slots[keep]
    # a path is named by its terminal; slots run from the start (largest distance) to it
    order = np.lexsort((-dist[ks], term[ks]))
    ks = ks[order]
    chain_term = term[ks]
    new_chain = np.ones(len(ks), dtype=bool)
    new_chain[1:] = chain_term[1:] != chain_term[:-1]
    chain_id = np.cumsum(new_chain) - 1
    piece = ks >> 1
    reverse = (ks & 1) == 1  # entered at its end: traverse the piece backwards
    entry = np.where(reverse[:, None], px[piece, 1], px[piece, 0])
    exitp = np.where(reverse[:, None], px[piece, 0], px[piece, 1])
    first_idx = np.flatnonzero(new_chain)
    n_chain = len(first_idx)
    is_closed = closed_slot[ks[first_idx]]
    # vertices: the entry of each chain's first piece, then every piece's exit point
    # (a closed chain's last exit is its first entry again, and is left out)
    last_idx = np.append(first_idx[1:], len(ks)) - 1
    count = (last_idx - first_idx + 1) + 1 - is_closed.astype(np.int64)
    offsets = np.zeros(n_chain + 1, dtype=np.int64)
    offsets[1:] = np.cumsum(count)
    verts = np.empty((offsets[-1], 2))
    verts[offsets[:-1]] = entry[first_idx]
    pos_in_chain = np.arange(len(ks)) - first_idx[chain_id]
    target = offsets[chain_id] + 1 + pos_in_chain
    keep_exit = ~(is_closed[chain_id] & (np.arange(len(ks)) == last_idx[chain_id]))
    verts[target[keep_exit]] = exitp[keep_exit]
    attrs: dict[str, np.ndarray] = {}
    if names:
        # the same scatter for every attribute: vertex `offsets[c]` is the entry of chain c's
        # first piece, vertex `target[k]` the exit of the k-th piece (the one leaving it next)
        at_first = offsets[:-1]
        at_exit = target[keep_exit]
        r = reverse.astype(np.int64)
        for name, vals in (end_attrs or {}).items():
            vals = np.asarray(vals)
            a = np.empty(len(verts), dtype=vals.dtype)
            a[at_first] = vals[piece[first_idx], r[first_idx]]
            a[at_exit] = vals[piece, 1 - r][keep_exit]
            attrs[name] = a
        k = np.arange(len(ks))
        following = np.where(k == last_idx[chain_id], piece, piece[np.minimum(k + 1, len(ks) - 1)])
        for name, vals in (piece_attrs or {}).items():
            vals = np.asarray(vals)
            a = np.empty(len(verts), dtype=vals.dtype)
            a[at_first] = vals[piece[first_idx]]
            a[at_exit] = vals[following][keep_exit]
            attrs[name] = a
    # order chains by their smallest piece index, for stable output
    min_piece = np.full(n_chain, np.iinfo(np.int64).max)
    np.minimum.at(min_piece, chain_id, piece)
    corder = np.argsort(min_piece, kind="stable")
    return _reorder(Paths(verts, offsets, is_closed, attrs), corder)


def _reorder(paths: Paths, order: np.ndarray) -> Paths:
    counts = np.diff(paths.offsets)[order]
    starts = paths.offsets[:-1][order]
    idx = np.repeat(starts - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts) + np.arange(counts.sum())
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return paths.gather(idx, offsets, paths.closed[order])


def merge_collinear(paths: Paths, tol_px: float = 1e-6) -> Paths:
    """Drop vertices where the path goes straight on (within ``tol_px`` pixels of the line
    through their neighbours, and between them). Exact for pieces of one straight edge split
    for visibility. Closed paths are treated cyclically; open paths keep their end points.
    Attributes of the kept vertices are kept; a vertex where a segment attribute
    (:data:`lineart.core.paths.SEGMENT_ATTRS`) changes is kept too."""
    if len(paths.vertices) < 3:
        return paths
    paths = _drop_repeats(paths, tol_px)
    v = paths.vertices
    idx = np.arange(len(v))
    counts, path_of, first, last, closed = _vertex_index(paths)
    # neighbours, wrapping around closed paths
    prv = np.where(idx > first, idx - 1, np.where(closed, last, idx))
    nxt = np.where(idx < last, idx + 1, np.where(closed, first, idx))
    candidate = (idx != prv) & (idx != nxt) & (counts[path_of] >= 3)
    candidate &= closed | ((idx > first) & (idx < last))
    d = v[nxt] - v[prv]
    w = v - v[prv]
    cross = np.abs(d[:, 0] * w[:, 1] - d[:, 1] * w[:, 0])
    length = row_norm(d)
    along = row_dot(w, d)
    straight = candidate & (cross <= tol_px * np.maximum(length, 1e-300)) & (along > 0) & (along < length * length)
    for name in SEGMENT_ATTRS:  # where a segment attribute changes, the vertex stays
        if name in paths.attrs:
            a = paths.attrs[name]
            straight &= a == a[prv]
    # an open path keeps at least its two ends; a closed one at least three vertices
    keep = ~straight
    kept = np.bincount(path_of[keep], minlength=len(paths))
    short = paths.closed & (kept < 3)
    if short.any():
        keep |= short[path_of]
        kept = np.bincount(path_of[keep], minlength=len(paths))
    offsets = np.concatenate([[0], np.cumsum(kept)]).astype(np.int64)
    return paths.gather(np.flatnonzero(keep), offsets)


def drop_spikes(paths: Paths, max_px: float, min_turn_deg: float = 150.0, rounds: int = 8) -> Paths:
    """Remove hairpin spikes: a vertex where the path turns back by at least ``min_turn_deg``
    degrees with one of its two segments shorter than ``max_px`` pixels is dropped (the path
    goes straight from its previous to its next vertex); at an open path's end, a last segment
    shorter than ``max_px`` that turns back so is dropped. Repeated up to ``rounds`` times (never
    two neighbouring vertices in one round). Open paths keep two vertices, closed ones three."""
    cos_max = float(np.cos(np.radians(min_turn_deg)))
    for _ in range(rounds):
        v = paths.vertices
        n = len(v)
        if n < 3:
            return paths
        idx = np.arange(n)
        counts, path_of, first, last, closed = _vertex_index(paths)
        prv = np.where(idx > first, idx - 1, np.where(closed, last, -1))
        nxt = np.where(idx < last, idx + 1, np.where(closed, first, -1))
        inner = (prv >= 0) & (nxt >= 0) & (counts[path_of] >= np.where(closed, 4, 3))
        a = v[np.maximum(prv, 0)] - v
        b = v[np.maximum(nxt, 0)] - v
        la, lb = row_norm(a), row_norm(b)
        # turning back: the two segments leave the vertex in nearly the same direction
        back = row_dot(a, b) >= -cos_max * la * lb
        spike = inner & back & (np.minimum(la, lb) < max_px) & (la > 0) & (lb > 0)
        # a short last segment is dropped as an end hook instead (the line keeps its extent)
        spike &= ~(~closed & (((prv == first) & (la < max_px)) | ((nxt == last) & (lb < max_px))))
        # an open end whose last segment doubles back on the one before it
        end = ~closed & (counts[path_of] >= 3) & ((idx == first) | (idx == last))
        nb = np.where(idx == first, idx + 1, idx - 1)
        nn = np.where(idx == first, idx + 2, idx - 2)
        nb, nn = np.clip(nb, 0, n - 1), np.clip(nn, 0, n - 1)
        e1, e2 = v[idx] - v[nb], v[nn] - v[nb]
        l1, l2 = row_norm(e1), row_norm(e2)
        hook = end & (l1 < max_px) & (l1 > 0) & (l2 > 0) & (row_dot(e1, e2) >= -cos_max * l1 * l2)
        drop = spike | hook
        # never two neighbours in one round: a dropped vertex's predecessor stays
        drop[1:] &= ~(drop[:-1] & (path_of[1:] == path_of[:-1]))
        drop &= ~(closed & (idx == last) & drop[first])  # nor the last and first of a closed path
        kept = _keep_vertices(paths, ~drop, path_of)
        if kept is paths:
            return paths
        paths = kept
    return paths


def _vertex_index(paths: Paths) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per-vertex bookkeeping of ``paths``: ``(counts (n,) vertices per path, path_of (V,),
    first (V,) and last (V,) vertex index of its path, closed (V,) its path is closed)``."""
    counts = np.diff(paths.offsets)
    path_of = np.repeat(np.arange(len(paths)), counts)
    return counts, path_of, paths.offsets[:-1][path_of], paths.offsets[1:][path_of] - 1, paths.closed[path_of]


def _keep_vertices(paths: Paths, keep: np.ndarray, path_of: np.ndarray) -> Paths:
    """``paths`` with only the ``keep`` (V,) vertices, except that every path stays at least two
    vertices long (three when closed); ``path_of`` (V,) the path of each vertex. Returns
    ``paths`` itself when nothing is dropped."""
    kept = np.bincount(path_of[keep], minlength=len(paths))
    short = kept < np.where(paths.closed, 3, 2)
    if short.any():
        keep = keep | short[path_of]
        kept = np.bincount(path_of[keep], minlength=len(paths))
    if keep.all():
        return paths
    offsets = np.concatenate([[0], np.cumsum(kept)]).astype(np.int64)
    out = paths.gather(np.flatnonzero(keep), offsets)
    seg = [name for name in SEGMENT_ATTRS if name in paths.attrs]
    if seg:  # a kept vertex now starts the segment its run's last vertex started
        last = _run_last(paths, keep, path_of)
        out = out.with_attrs(**{name: paths.attrs[name][last] for name in seg})
    return out


def _run_last(paths: Paths, keep: np.ndarray, path_of: np.ndarray) -> np.ndarray:
    """For every kept vertex (``keep`` (V,) bool), in order: the last vertex of its run, it and
    the dropped vertices after it (cyclically in a closed path), whose segment it now starts."""
    k = np.flatnonzero(keep)
    pk = path_of[k]
    new_path = np.ones(len(k), dtype=bool)
    new_path[1:] = pk[1:] != pk[:-1]
    last_of_path = np.append(new_path[1:], True)
    out = np.empty(len(k), dtype=np.int64)
    out[:-1] = k[1:] - 1
    first_kept = np.repeat(k[new_path], np.diff(np.append(np.flatnonzero(new_path), len(k))))
    path_first = paths.offsets[:-1][pk]
    wraps = paths.closed[pk] & (first_kept > path_first)
    out[last_of_path] = np.where(wraps, first_kept - 1, paths.offsets[1:][pk] - 1)[last_of_path]
    return out


def _drop_repeats(paths: Paths, tol_px: float) -> Paths:
    """Drop vertices within ``tol_px`` of the previous vertex of their path (and, for closed
    paths, a last vertex on the first). Such near-duplicates would make their corner neighbour
    look collinear to :func:`merge_collinear`."""
    v = paths.vertices
    n = len(v)
    _, path_of, first, last, closed = _vertex_index(paths)
    idx = np.arange(n)
    near_prev = np.zeros(n, dtype=bool)
    near_prev[1:] = row_norm(v[1:] - v[:-1]) <= tol_px
    near_prev &= idx > first
    wrap = closed & (idx == last) & (idx > first) & (row_norm(v - v[first]) <= tol_px)
    return _keep_vertices(paths, ~(near_prev | wrap), path_of)
