"""Geometry-only operations on :class:`~lineart.core.paths.Paths` (any unit: pixels or mm).

Lengths (:func:`path_lengths`, :func:`pen_up_length`, :func:`total_turning`), the open form
(:func:`open_form`: closed paths repeat their first vertex), selection, de-duplication of
segments drawn twice (:func:`dedupe`), Douglas-Peucker simplification (:func:`simplify`),
dashing (:func:`dash`) and merging of touching paths (:func:`merge_touching`), all vectorised
over the flat vertex array. The plot preparation, the curves and the hatching use these.
"""

from __future__ import annotations

import math

import numpy as np

from lineart.core.paths import Paths
from lineart.core.ragged import offsets as _offsets
from lineart.core.ragged import ranges as _ranges

#: A vertex turning by at least this much (degrees) is a corner and survives simplification.
DEFAULT_CORNER_DEG = 60.0


def _path_ids(offsets: np.ndarray) -> np.ndarray:
    """(P,) path index of every vertex."""
    return np.repeat(np.arange(len(offsets) - 1, dtype=np.int64), np.diff(offsets))


def open_form(paths: Paths) -> tuple[np.ndarray, np.ndarray]:
    """Polylines with closed paths' first vertex repeated at their end.

    Returns ``(vertices (Q, 2), offsets (n + 1,))``: segment ``k`` joins ``vertices[k]`` and
    ``vertices[k + 1]`` unless ``k`` is the last vertex of its path.
    """
    idx, offsets = paths.open_index()
    return paths.vertices[idx], offsets


def open_attrs(paths: Paths) -> dict[str, np.ndarray]:
    """The per-vertex attributes of ``paths`` at the vertices of its :func:`open_form`."""
    if not paths.attrs:
        return {}
    idx, _ = paths.open_index()
    return {k: v[idx] for k, v in paths.attrs.items()}


def from_open_form(
    vertices: np.ndarray, offsets: np.ndarray, closed: np.ndarray, attrs: dict[str, np.ndarray] | None = None
) -> Paths:
    """Inverse of :func:`open_form`: drop the repeated last vertex of closed paths (``attrs``:
    per open-form vertex, kept with their vertices)."""
    closed = np.asarray(closed, dtype=bool)
    keep = np.ones(len(vertices), dtype=bool)
    keep[offsets[1:][closed] - 1] = False
    counts = np.diff(offsets) - closed
    return Paths(
        np.ascontiguousarray(vertices[keep], dtype=np.float64),
        _offsets(counts),
        closed.copy(),
        {k: v[keep] for k, v in (attrs or {}).items()},
    )


def _segment_mask(offsets: np.ndarray, n_vertices: int) -> np.ndarray:
    """(Q,) bool: vertex ``k`` starts a segment (it is not the last vertex of its path)."""
    valid = np.ones(n_vertices, dtype=bool)
    valid[offsets[1:][np.diff(offsets) > 0] - 1] = False
    return valid


def _rebuild(
    vertices: np.ndarray,
    offsets: np.ndarray,
    closed: np.ndarray,
    keep: np.ndarray,
    attrs: dict[str, np.ndarray] | None = None,
) -> Paths:
    """Open-form polylines keeping only the segments with ``keep[k]`` (segment k starts at
    vertex k). Each run of kept segments becomes a path; a closed path keeps all its segments
    to stay closed, otherwise its runs are read from just after its first removed segment so
    that the run through its start is one path. ``attrs`` (per open-form vertex) go with their
    vertices."""
    n = len(offsets) - 1
    nv = len(vertices)
    valid = _segment_mask(offsets, nv)
    keep = keep & valid
    pid = _path_ids(offsets)
    nseg = np.maximum(np.diff(offsets) - 1, 0)
    nkept = np.bincount(pid[keep], minlength=n)
    full = (nkept == nseg) & (nseg > 0)
    keep_closed = closed & full
    perm = np.arange(nv, dtype=np.int64)
    rot = closed & ~full & (nkept > 0)
    if rot.any():
        removed = np.flatnonzero(valid & ~keep & rot[pid])
        rp, first = np.unique(pid[removed], return_index=True)
        r = removed[first] - offsets[rp] + 1  # local start after the first removed segment
        m = nseg[rp]
        local = _ranges(np.zeros(len(rp), dtype=np.int64), m + 1)
        rep_r = np.repeat(r, m + 1)
        rep_m = np.repeat(m, m + 1)
        perm[_ranges(offsets[rp], m + 1)] = np.repeat(offsets[rp], m + 1) + (rep_r + local) % rep_m
    keep2 = keep[perm]
    keep2 &= valid  # in a rotated path, local segment j is the original segment (r + j) mod m
    prev = np.concatenate([[False], keep2[:-1]])
    nxt = np.concatenate([keep2[1:], [False]])
    s = np.flatnonzero(keep2 & ~prev)
    e = np.flatnonzero(keep2 & ~nxt)
    counts = e - s + 2
    run_closed = keep_closed[pid[s]]
    out_off = _offsets(counts)
    src = perm[_ranges(s, counts)]
    return from_open_form(vertices[src], out_off, run_closed, {k: v[src] for k, v in (attrs or {}).items()})


def path_lengths(paths: Paths) -> np.ndarray:
    """(n,) drawn length of every path (closing segment included), in the vertices' unit."""
    v, off = open_form(paths)
    if len(v) < 2:
        return np.zeros(len(paths))
    seg = np.zeros(len(v))
    seg[:-1] = np.linalg.norm(np.diff(v, axis=0), axis=1)
    seg[~_segment_mask(off, len(v))] = 0.0
    return np.bincount(_path_ids(off), weights=seg, minlength=len(paths))


def select_paths(paths: Paths, mask: np.ndarray) -> Paths:
    """The paths where ``mask`` (n,) is true."""
    counts = np.diff(paths.offsets)[mask]
    idx = _ranges(paths.offsets[:-1][mask], counts)
    return paths.gather(idx, _offsets(counts), paths.closed[mask].copy())


def dedupe(layers: list[Paths], precision: int = 3) -> tuple[list[Paths], int]:
    """Drop every segment already drawn earlier, across ``layers`` in draw order.

    Segments are compared by their endpoints rounded to ``precision`` decimals, in either
    direction; zero-length segments go too. Paths are split where segments were removed (a
    closed path with a removed segment becomes open). Returns ``(layers, removed count)``.
    """
    forms = [open_form(p) for p in layers]
    if not forms:
        return [], 0
    sizes = [len(v) for v, _ in forms]
    verts = np.concatenate([v for v, _ in forms]) if sum(sizes) else np.zeros((0, 2))
    valid = np.concatenate([_segment_mask(o, len(v)) for v, o in forms]) if sum(sizes) else np.zeros(0, bool)
    keep = np.zeros(len(verts), dtype=bool)
    starts = np.flatnonzero(valid)
    removed = 0
    if len(starts):
        key = np.rint(verts * 10.0**precision).astype(np.int64)
        a, b = key[starts], key[starts + 1]
        swap = (a[:, 0] > b[:, 0]) | ((a[:, 0] == b[:, 0]) & (a[:, 1] > b[:, 1]))
        lo = np.where(swap[:, None], b, a)
        hi = np.where(swap[:, None], a, b)
        rows = np.ascontiguousarray(np.concatenate([lo, hi], axis=1))
        _, first = np.unique(rows, axis=0, return_index=True)  # first occurrence in draw order
        ok = np.zeros(len(starts), dtype=bool)
        ok[first] = True
        ok &= np.any(lo != hi, axis=1)
        keep[starts[ok]] = True
        removed = int(len(starts) - ok.sum())
    out = []
    base = 0
    for (v, o), p, size in zip(forms, layers, sizes):
        k = keep[base : base + size]
        base += size
        if k.all() or len(p) == 0:
            out.append(p)
        else:
            out.append(_rebuild(v, o, p.closed, k, open_attrs(p)))
    return out, removed


def simplify(
    paths: Paths,
    tolerance: float,
    corner_deg: float = DEFAULT_CORNER_DEG,
    attr_tolerance: dict[str, float] | None = None,
) -> Paths:
    """Douglas-Peucker within ``tolerance`` (the vertices' unit), vectorised over all paths.

    Kept vertices are a subset of the input (nothing moves); every removed vertex lies within
    ``tolerance`` of the segment that replaces it, so the simplified chain and the original are
    within ``tolerance`` of each other. The ends of every chain, every vertex turning by at
    least ``corner_deg`` degrees, and for closed paths the vertex farthest from the start are
    always kept. Attributes go with the kept vertices; ``attr_tolerance`` (name -> tolerance in
    the attribute's unit): a vertex whose value differs by more than that from the value its two
    neighbours give it (linear in arc length) is kept too (where a width steps or bends).
    """
    if tolerance <= 0 or len(paths.vertices) < 3:
        return paths
    v, off = open_form(paths)
    va = open_attrs(paths)
    nv = len(v)
    pid = _path_ids(off)
    anchor = np.zeros(nv, dtype=bool)
    nonempty = np.diff(off) > 0
    anchor[off[:-1][nonempty]] = True
    anchor[off[1:][nonempty] - 1] = True
    # sharp corners: interior vertices whose direction turns by >= corner_deg
    valid = _segment_mask(off, nv)
    d_out = np.zeros((nv, 2))
    d_out[:-1] = v[1:] - v[:-1]
    d_out[~valid] = 0.0
    d_in = np.zeros((nv, 2))
    d_in[1:] = d_out[:-1]
    interior = valid.copy()
    interior[off[:-1][nonempty]] = False
    n_in = np.linalg.norm(d_in, axis=1)
    n_out = np.linalg.norm(d_out, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos_turn = (d_in * d_out).sum(1) / (n_in * n_out)
    corner = interior & (n_in > 0) & (n_out > 0) & (cos_turn <= math.cos(math.radians(corner_deg)))
    anchor |= corner
    for name, atol in (attr_tolerance or {}).items():
        if name in va and np.any(interior):
            w = va[name]
            k = np.flatnonzero(interior)
            s_in, s_out = n_in[k], n_out[k]
            with np.errstate(invalid="ignore", divide="ignore"):
                f = np.where(s_in + s_out > 0, s_in / (s_in + s_out), 0.5)
            anchor[k[np.abs(w[k] - (w[k - 1] + f * (w[k + 1] - w[k - 1]))) > atol]] = True
    # closed paths: also the vertex farthest from the start, so a loop never collapses
    cl = np.flatnonzero(paths.closed & nonempty)
    if len(cl):
        sel = np.isin(pid, cl)
        idx = np.flatnonzero(sel)
        dist = np.linalg.norm(v[idx] - v[off[pid[idx]]], axis=1)
        order = np.lexsort((-dist, pid[idx]))
        ids = pid[idx][order]
        firsts = np.concatenate([[True], ids[1:] != ids[:-1]])
        anchor[idx[order][firsts]] = True
    # intervals between consecutive anchors of one path
    anc = np.flatnonzero(anchor)
    a, b = anc[:-1], anc[1:]
    same = pid[a] == pid[b]
    a, b = a[same], b[same]
    tol2 = float(tolerance) ** 2
    while True:
        live = b - a >= 2
        a, b = a[live], b[live]
        if len(a) == 0:
            break
        counts = b - a - 1
        pts = _ranges(a + 1, counts)
        iv = np.repeat(np.arange(len(a)), counts)
        p0, p1 = v[a][iv], v[b][iv]
        q = v[pts]
        d = p1 - p0
        ll = (d * d).sum(1)
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.where(ll > 0, ((q - p0) * d).sum(1) / ll, 0.0)
        t = np.clip(t, 0.0, 1.0)
        e = q - (p0 + t[:, None] * d)
        dist2 = (e * e).sum(1)
        starts = _offsets(counts)[:-1]
        worst = np.maximum.reduceat(dist2, starts)
        split = worst > tol2
        if not split.any():
            break
        hit = np.flatnonzero(split[iv] & (dist2 == worst[iv]))
        iv_hit, first = np.unique(iv[hit], return_index=True)
        m = pts[hit[first]]
        anchor[m] = True
        a = np.concatenate([a[iv_hit], m])
        b = np.concatenate([m, b[iv_hit]])
    counts = np.bincount(pid[anchor], minlength=len(off) - 1)
    return from_open_form(v[anchor], _offsets(counts), paths.closed, {k: a[anchor] for k, a in va.items()})


def drop_short(paths: Paths, min_length: float) -> Paths:
    """Paths whose drawn length is at least ``min_length`` (the vertices' unit)."""
    if min_length <= 0 or len(paths) == 0:
        return paths
    return select_paths(paths, path_lengths(paths) >= min_length)


def dash(paths: Paths, on: float, off: float) -> Paths:
    """Cut every path into real dashes: ``on`` drawn, ``off`` skipped, starting drawn at each
    path's first vertex (lengths in the vertices' unit). Returns open paths."""
    if not (on > 0 and off > 0) or len(paths) == 0:
        return paths
    v, o = open_form(paths)
    nv = len(v)
    valid = _segment_mask(o, nv)
    seg = np.zeros(nv)
    seg[:-1] = np.linalg.norm(np.diff(v, axis=0), axis=1)
    seg[~valid] = 0.0
    cum = np.concatenate([[0.0], np.cumsum(seg)[:-1]])  # arc length at each vertex, monotone
    nonempty = np.diff(o) > 1
    first, last = o[:-1], o[1:] - 1
    base = np.where(nonempty, cum[first], 0.0)
    length = np.where(nonempty, cum[np.maximum(last, 0)] - base, 0.0)
    period = on + off
    ndash = np.where(length > 0, np.ceil(length / period - 1e-12), 0).astype(np.int64)
    ndash = np.maximum(ndash, (length > 0).astype(np.int64))
    path_of = np.repeat(np.arange(len(o) - 1), ndash)
    k = _ranges(np.zeros(len(ndash), dtype=np.int64), ndash)
    t0 = base[path_of] + k * period
    t1 = base[path_of] + np.minimum(k * period + on, length[path_of])
    lo_seg, hi_seg = first[path_of], np.maximum(last[path_of] - 1, first[path_of])
    i0 = np.clip(np.searchsorted(cum, t0, side="right") - 1, lo_seg, hi_seg)
    i1 = np.clip(np.searchsorted(cum, t1, side="left") - 1, lo_seg, hi_seg)
    i1 = np.maximum(i1, i0)

    def at(i: np.ndarray, t: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore", divide="ignore"):
            f = np.where(seg[i] > 0, (t - cum[i]) / seg[i], 0.0)
        f = np.clip(f, 0.0, 1.0)
        return v[i] + f[:, None] * (v[i + 1] - v[i])

    start_pt, end_pt = at(i0, t0), at(i1, t1)
    inner = i1 - i0  # vertices i0 + 1 .. i1 lie strictly inside the dash
    counts = inner + 2
    out_off = _offsets(counts)
    out = np.empty((int(out_off[-1]), 2))
    out[out_off[:-1]] = start_pt
    out[out_off[1:] - 1] = end_pt
    mid_pos = _ranges(out_off[:-1] + 1, inner)
    out[mid_pos] = v[_ranges(i0 + 1, inner)]
    return Paths(out, out_off, np.zeros(len(counts), dtype=bool))


def merge_touching(paths: Paths) -> Paths:
    """Join consecutive open paths where one ends exactly where the next begins (one pen
    stroke instead of two; the order is kept)."""
    n = len(paths)
    if n < 2:
        return paths
    off = paths.offsets
    first = paths.vertices[off[:-1]]
    last = paths.vertices[off[1:] - 1]
    join = (~paths.closed[:-1]) & (~paths.closed[1:]) & np.all(last[:-1] == first[1:], axis=1)
    if not join.any():
        return paths
    follower = np.concatenate([[False], join])
    keep = np.ones(len(paths.vertices), dtype=bool)
    keep[off[:-1][follower]] = False  # the shared vertex appears once
    group = np.cumsum(~follower) - 1
    counts = np.bincount(group, weights=np.diff(off) - follower, minlength=int(group[-1]) + 1).astype(np.int64)
    closed = np.zeros(len(counts), dtype=bool)
    closed[group[~follower]] = paths.closed[~follower]
    return paths.gather(np.flatnonzero(keep), _offsets(counts), closed)


def pen_up_length(paths: Paths, start: tuple[float, float] | None = None) -> float:
    """Pen-up travel between consecutive paths (a closed path ends at its first vertex); with
    ``start`` also the move from there to the first path."""
    if len(paths) == 0:
        return 0.0
    off = paths.offsets
    first = paths.vertices[off[:-1]]
    last = np.where(paths.closed[:, None], first, paths.vertices[off[1:] - 1])
    total = float(np.linalg.norm(first[1:] - last[:-1], axis=1).sum())
    if start is not None:
        total += float(np.hypot(*(first[0] - np.asarray(start, dtype=np.float64))))
    return total


def total_turning(paths: Paths) -> float:
    """Sum of the absolute turning angles (radians) at the inner vertices of every path (and at
    every vertex of closed paths), repeated points skipped: 2 pi for a convex closed outline, more
    for jitter."""
    if len(paths) == 0:
        return 0.0
    v = paths.vertices
    counts = np.diff(paths.offsets)
    owner = np.repeat(np.arange(len(paths)), counts)
    # drop vertices equal to their predecessor in the same path
    dup = np.zeros(len(v), dtype=bool)
    dup[1:] = (owner[1:] == owner[:-1]) & (np.abs(v[1:] - v[:-1]).max(axis=1) == 0)
    keep = ~dup
    v, owner = v[keep], owner[keep]
    counts = np.bincount(owner, minlength=len(paths))
    offsets = np.concatenate([[0], np.cumsum(counts)])
    closed = paths.closed.copy()
    # a closed path whose last point repeats its first
    last = offsets[1:] - 1
    rep = (
        closed
        & (counts >= 2)
        & (np.abs(v[np.maximum(last, 0)] - v[offsets[:-1].clip(max=len(v) - 1)]).max(axis=1) == 0)
    )
    if rep.any():
        keep2 = np.ones(len(v), dtype=bool)
        keep2[last[rep]] = False
        v, owner = v[keep2], owner[keep2]
        counts = np.bincount(owner, minlength=len(paths))
        offsets = np.concatenate([[0], np.cumsum(counts)])
    idx = np.arange(len(v))
    first, last = offsets[:-1][owner], offsets[1:][owner] - 1
    cl = closed[owner]
    prv = np.where(idx > first, idx - 1, np.where(cl, last, -1))
    nxt = np.where(idx < last, idx + 1, np.where(cl, first, -1))
    ok = (prv >= 0) & (nxt >= 0) & (prv != idx) & (nxt != idx)
    a = v[idx[ok]] - v[prv[ok]]
    b = v[nxt[ok]] - v[idx[ok]]
    ang = np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], (a * b).sum(axis=1))
    return float(np.abs(ang).sum())


__all__ = [
    "open_form",
    "from_open_form",
    "open_attrs",
    "path_lengths",
    "pen_up_length",
    "total_turning",
    "dedupe",
    "simplify",
    "drop_short",
    "dash",
    "merge_touching",
    "select_paths",
    "DEFAULT_CORNER_DEG",
]
