"""Ink drawn twice and strokes too short to plot, for polylines in any unit (mm on a page).

:func:`cut_coincident` removes, across layers in draw order and within a path, every part of a
segment that runs within a tolerance of an earlier segment (near-duplicates and partial
collinear overlaps, not only identical segments): the earlier line is kept whole.
:func:`join_fragments` joins strokes shorter than a length to a stroke whose end they touch,
and drops the short ones that touch nothing. Both are vectorised over all segments (a shapely
``STRtree`` finds the candidate pairs).
"""

from __future__ import annotations

import math

import numpy as np

from lineart.core.pathops import _rebuild, _segment_mask, open_form, path_lengths, select_paths
from lineart.core.paths import Paths
from lineart.core.polylines import Lines, insert
from lineart.core.ragged import offsets as _offsets
from lineart.core.ragged import ranges as _ranges

#: Segments at most this many degrees apart (as lines) can coincide; lines crossing or meeting
#: at a corner more steeply than this are not ink drawn twice.
COINCIDENT_DEG = 20.0


def _covered(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, tol: np.ndarray, cos_max: float
) -> tuple[np.ndarray, np.ndarray]:
    """For segment pairs (a->b later, c->d earlier): the parameter interval ``(t0, t1)`` of
    a->b whose points lie within ``tol`` of c->d, across it (the foot inside c->d), when the two
    run alike (angle at most ``acos(cos_max)``); empty intervals have ``t0 >= t1``."""
    e = d - c
    L = np.linalg.norm(e, axis=1)
    ab = b - a
    lab = np.linalg.norm(ab, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = e / L[:, None]
        par = np.abs((u * ab).sum(1)) >= cos_max * lab
    nrm = np.stack([-u[:, 1], u[:, 0]], axis=1)
    r0 = a - c
    f0, fs = (nrm * r0).sum(1), (nrm * ab).sum(1)  # across: f0 + t fs
    g0, gs = (u * r0).sum(1), (u * ab).sum(1)  # along: g0 + t gs

    def band(v0: np.ndarray, vs: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        with np.errstate(invalid="ignore", divide="ignore"):
            ta, tb = (lo - v0) / vs, (hi - v0) / vs
        flat = np.abs(vs) < 1e-12
        inside = (v0 > lo) & (v0 < hi)
        t0 = np.where(flat, np.where(inside, -np.inf, np.inf), np.minimum(ta, tb))
        t1 = np.where(flat, np.where(inside, np.inf, -np.inf), np.maximum(ta, tb))
        return t0, t1

    a0, a1 = band(f0, fs, -tol, tol)
    b0, b1 = band(g0, gs, np.zeros_like(L), L)
    t0 = np.maximum(np.maximum(a0, b0), 0.0)
    t1 = np.minimum(np.minimum(a1, b1), 1.0)
    ok = par & (L > 0) & (lab > 0)
    return np.where(ok, t0, 1.0), np.where(ok, t1, 0.0)


def cut_coincident(
    layers: list[Paths],
    tol: float | list[float],
    *,
    own: list[bool] | None = None,
    angle_deg: float = COINCIDENT_DEG,
    min_piece: float = 0.0,
    extent: list[np.ndarray | None] | None = None,
) -> tuple[list[Paths], float, list[np.ndarray]]:
    """Remove ink drawn twice: every part of a segment lying within ``tol`` (per layer: the
    smaller of the two layers' values counts) of an earlier segment (across it, the foot on
    that segment, the two at most ``angle_deg`` apart) is cut, taking ``layers`` and their paths
    in draw order. ``extent[i]`` (per vertex of layer ``i``, or None: 0): how far the ink of a
    wide stroke reaches beyond its pen's centre line on either side (the outermost of its
    parallel passes); the two segments' extents (the larger at their ends) add to the distance
    between different paths (a path's own parts are compared by their centre lines).
    ``own[i]`` False: the paths of layer ``i`` are not checked against their own
    other parts (passes that fill one wide stroke). Pieces left shorter than ``min_piece`` between
    two cuts go too. Paths are split where parts are cut (a closed path becomes open); their
    per-vertex attributes go with them (interpolated at the cuts). Returns
    ``(layers, length removed, sources)``, lengths in the vertices' unit; ``sources[i]`` (n_i,)
    is the input path of layer ``i`` each output path was cut from."""
    import shapely

    if not layers:
        return [], 0.0, []
    unchanged = [np.arange(len(p), dtype=np.int64) for p in layers]
    tols = [float(tol)] * len(layers) if isinstance(tol, (int, float, np.number)) else [float(x) for x in tol]
    own = [True] * len(layers) if own is None else list(own)
    names = sorted({k for p in layers for k in p.attrs})
    ext = [
        np.zeros(len(p.vertices)) if e is None else np.asarray(e, dtype=np.float64)
        for p, e in zip(layers, extent if extent is not None else [None] * len(layers))
    ]
    lines = [
        Lines.from_paths(p, {**{k: p.attrs.get(k, np.full(len(p.vertices), np.nan)) for k in names}, "_ext": e})
        for p, e in zip(layers, ext)
    ]
    sizes = np.array([len(x.xy) for x in lines], dtype=np.int64)
    allv = Lines.concatenate(lines) if sizes.sum() else None
    if allv is None or len(allv.xy) < 2:
        return list(layers), 0.0, unchanged
    nv = len(allv.xy)
    layer_of_v = np.repeat(np.arange(len(layers)), sizes)
    pid = allv.path_ids()
    starts = np.flatnonzero(allv.segment_starts())
    a, b = allv.xy[starts], allv.xy[starts + 1]
    keep_len = np.linalg.norm(b - a, axis=1) > 0
    starts, a, b = starts[keep_len], a[keep_len], b[keep_len]
    seg_tol = np.asarray(tols)[layer_of_v[starts]]
    seg_ext = np.maximum(allv.attrs["_ext"][starts], allv.attrs["_ext"][starts + 1])
    tree = shapely.STRtree(shapely.linestrings(np.stack([a, b], axis=1)))
    far = float(seg_tol.max() + 2.0 * seg_ext.max())
    i, j = tree.query(shapely.linestrings(np.stack([a, b], axis=1)), predicate="dwithin", distance=far)
    later = i > j  # segment order is draw order: cut the later one of each pair
    i, j = i[later], j[later]
    same = pid[starts[i]] == pid[starts[j]]
    skip_own = ~np.asarray(own)[layer_of_v[starts[i]]]
    sel = ~(same & skip_own)
    i, j = i[sel], j[sel]
    same = pid[starts[i]] == pid[starts[j]]
    pair_tol = np.minimum(seg_tol[i], seg_tol[j]) + np.where(same, 0.0, seg_ext[i] + seg_ext[j])
    t0, t1 = _covered(a[i], b[i], a[j], b[j], pair_tol, math.cos(math.radians(angle_deg)))
    hit = t1 - t0 > 1e-9
    i, t0, t1 = i[hit], t0[hit], t1[hit]
    if len(i) == 0:
        return list(layers), 0.0, unchanged
    # union of each segment's covered intervals, as keys seg + t (t squeezed below 1)
    squeeze = 1.0 - 1e-9
    lo, hi = i + t0 * squeeze, i + t1 * squeeze
    order = np.argsort(lo, kind="stable")
    lo, hi = lo[order], hi[order]
    reach = np.maximum.accumulate(hi)
    new = np.ones(len(lo), dtype=bool)
    new[1:] = lo[1:] > reach[:-1]
    m_lo = lo[new]
    m_hi = np.maximum.reduceat(hi, np.flatnonzero(new))
    seg_i = np.floor(m_lo).astype(np.int64)
    c0, c1 = (m_lo - seg_i) / squeeze, (m_hi - seg_i) / squeeze
    # split the segments at the cuts, then drop the covered sub-segments
    v_idx = np.arange(nv, dtype=np.float64)
    lines_g = Lines(allv.xy, allv.offsets, allv.closed, {**allv.attrs, "_g": v_idx})
    ks = starts[np.concatenate([seg_i, seg_i])]
    refined = insert(lines_g, ks, np.concatenate([c0, c1]))
    g = refined.attrs["_g"]
    rs = refined.segment_starts()
    mid = np.zeros(len(g))
    mid[:-1] = 0.5 * (g[:-1] + g[1:])
    # which covered interval (of which segment) each sub-segment's midpoint falls in
    sv = np.floor(mid).astype(np.int64)
    tm = mid - sv
    seg_no = np.full(nv + 1, -1, dtype=np.int64)
    seg_no[starts] = np.arange(len(starts))
    sn = seg_no[np.clip(sv, 0, nv)]
    key = sn + tm * squeeze
    pos = np.searchsorted(m_lo, key, side="right") - 1
    covered = rs & (sn >= 0) & (pos >= 0) & (key < m_hi[np.maximum(pos, 0)]) & (sv < nv)
    keep = rs & ~covered
    seg_len = np.zeros(len(g))
    seg_len[:-1] = np.linalg.norm(np.diff(refined.xy, axis=0), axis=1)
    removed = float(seg_len[covered].sum())
    if min_piece > 0:
        keep = _drop_short_runs(keep, rs, refined.path_ids(), seg_len, min_piece)
    counts = np.array([len(p) for p in layers], dtype=np.int64)
    first_path = np.concatenate([[0], np.cumsum(counts)])
    out: list[Paths] = []
    sources: list[np.ndarray] = []
    for li, p in enumerate(layers):
        p0, p1 = int(first_path[li]), int(first_path[li + 1])
        v0, v1 = int(refined.offsets[p0]), int(refined.offsets[p1])
        k = keep[v0:v1] | ~rs[v0:v1]
        if p1 == p0 or k.all():
            out.append(p)
            sources.append(np.arange(len(p), dtype=np.int64))
            continue
        off = refined.offsets[p0 : p1 + 1] - v0
        attrs = {k: refined.attrs[k][v0:v1].astype(v.dtype) for k, v in p.attrs.items()}
        out.append(_rebuild(refined.xy[v0:v1], off, p.closed, keep[v0:v1], attrs))
        # the same cut of (path index, 0) points: each piece's first vertex names its path
        ids = np.stack([np.repeat(np.arange(p1 - p0, dtype=np.float64), np.diff(off)), np.zeros(v1 - v0)], axis=1)
        tag = _rebuild(ids, off, p.closed, keep[v0:v1])
        sources.append(tag.vertices[tag.offsets[:-1], 0].astype(np.int64))
    return out, removed, sources


def _drop_short_runs(
    keep: np.ndarray, starts: np.ndarray, pid: np.ndarray, seg_len: np.ndarray, min_len: float
) -> np.ndarray:
    """``keep`` with runs of kept segments shorter than ``min_len`` removed where a cut bounds
    them on both sides (slivers between two covered parts)."""
    idx = np.flatnonzero(starts)
    k = keep[idx]
    p = pid[idx]
    new = np.ones(len(idx), dtype=bool)
    new[1:] = (k[1:] != k[:-1]) | (p[1:] != p[:-1])
    run = np.cumsum(new) - 1
    length = np.bincount(run, weights=seg_len[idx])
    rk, rp = k[new], p[new]
    nr = len(rk)
    cut_before = np.zeros(nr, dtype=bool)
    cut_after = np.zeros(nr, dtype=bool)
    cut_before[1:] = (rp[1:] == rp[:-1]) & ~rk[:-1]
    cut_after[:-1] = (rp[:-1] == rp[1:]) & ~rk[1:]
    sliver = rk & cut_before & cut_after & (length < min_len)
    out = keep.copy()
    out[idx[sliver[run]]] = False
    return out


def _ends(paths: Paths) -> tuple[np.ndarray, np.ndarray]:
    off = paths.offsets
    return paths.vertices[off[:-1]], paths.vertices[off[1:] - 1]


def join_ends(
    paths: Paths, tol: float, eligible: np.ndarray | None = None, group: np.ndarray | None = None, rounds: int = 4
) -> tuple[Paths, np.ndarray, int]:
    """Join open paths end to end where an end of an ``eligible`` path (n,) bool, default all)
    lies within ``tol`` of an end of another open path (of the same ``group`` (n,) int, when
    given), nearest first, each path in at most one join a round, for up to ``rounds`` rounds;
    the gap (at most ``tol``) is drawn. Returns ``(paths, group of each path, joins)``."""
    from scipy.spatial import cKDTree

    group = np.zeros(len(paths), dtype=np.int64) if group is None else np.asarray(group, dtype=np.int64)
    joined = 0
    for _ in range(rounds):
        n = len(paths)
        if n < 2:
            break
        elig = ~paths.closed if eligible is None else np.asarray(eligible) & ~paths.closed
        if not elig.any():
            break
        first, last = _ends(paths)
        pts = np.concatenate([first, last])  # end id e: path e % n, its last end if e >= n
        openp = np.concatenate([~paths.closed, ~paths.closed])
        fe = np.flatnonzero(np.concatenate([elig, elig]))
        dd, nn = cKDTree(pts).query(pts[fe], k=min(8, len(pts)), distance_upper_bound=tol)
        dd, nn = dd.reshape(len(fe), -1), nn.reshape(len(fe), -1)
        qf = np.repeat(fe, dd.shape[1])
        qd, qn = dd.ravel(), nn.ravel()
        ok = np.isfinite(qd) & (qn < len(pts))
        qf, qd, qn = qf[ok], qd[ok], qn[ok]
        ok = ((qf % n) != (qn % n)) & openp[qn] & (group[qf % n] == group[qn % n])
        qf, qd, qn = qf[ok], qd[ok], qn[ok]
        if len(qf) == 0:
            break
        # shortest gaps first; a pair is taken when neither of its paths is in an earlier
        # candidate pair (so the pairs taken are disjoint); the rest wait for the next round
        order = np.lexsort((qn, qf, qd))
        qf, qn = qf[order], qn[order]
        pa, pb = qf % n, qn % n
        both = np.stack([pa, pb], axis=1).ravel()
        firstmask = np.zeros(len(both), dtype=bool)
        firstmask[np.unique(both, return_index=True)[1]] = True
        fm = firstmask.reshape(-1, 2)
        take = fm[:, 0] & fm[:, 1]
        if eligible is not None:
            eligible = np.asarray(eligible)
        pa, pb, ea, eb = pa[take], pb[take], qf[take] >= n, qn[take] >= n
        used = np.zeros(n, dtype=bool)
        used[pa] = used[pb] = True
        paths, items = _join_pairs(paths, pa, ea, pb, eb, used)
        group = group[items]
        if eligible is not None:
            e2 = eligible.copy()
            e2[pa] |= eligible[pb]
            eligible = e2[items]
        joined += int(take.sum())
    return paths, group, joined


def join_fragments(
    paths: Paths,
    min_length: float,
    tol: float,
    rounds: int = 4,
    drop_below: float | None = None,
    others: Paths | None = None,
    reach: np.ndarray | None = None,
    touch: float | None = None,
) -> tuple[Paths, int, int]:
    """Strokes shorter than ``min_length`` (open paths) joined to another stroke whose end lies
    within ``tol`` of one of theirs (:func:`join_ends`); of the short paths left, those that
    come within ``tol`` of another path (of ``paths`` or of ``others``, e.g. the other layers:
    stubs at a T-junction, which no join draws without going over part of a line twice) and
    those shorter than ``drop_below`` (default ``min_length``) that touch none are dropped; a
    stub touches a path within ``touch`` (default ``tol``), or a path of ``others`` within that plus ``reach``
    (per vertex of ``others``: how far its ink reaches beyond its centre line, the passes of a
    wide stroke). ``tol`` 0: nothing is joined, only dropped. Returns ``(paths, joined, dropped)``."""
    if min_length <= 0 or len(paths) < 1:
        return paths, 0, 0
    joined = 0
    for _ in range(rounds if tol > 0 else 0):  # tol 0: only drop
        paths, _, j = join_ends(paths, tol, eligible=path_lengths(paths) < min_length, rounds=1)
        joined += j
        if j == 0:
            break
    # short strokes left: stubs that touch another stroke (a T-junction: joining them would draw
    # part of that stroke twice) and isolated ones below drop_below go
    length = path_lengths(paths)
    tiny = length < (min_length if drop_below is None else drop_below)
    short = length < min_length
    dropped = 0
    tol = tol if touch is None else float(touch)
    if short.any() and len(paths) > 0:
        import shapely

        v, off = open_form(paths)
        pidv = np.repeat(np.arange(len(paths)), np.diff(off))
        s = np.flatnonzero(_segment_mask(off, len(v)))
        single = np.flatnonzero(np.diff(off) == 1)
        geoms = shapely.linestrings(np.stack([v[s], v[s + 1]], axis=1))
        owner = pidv[s]
        if len(single):
            geoms = np.concatenate([geoms, shapely.points(v[off[single]])])
            owner = np.concatenate([owner, single])
        mine = np.flatnonzero(short[owner])
        extra = np.zeros(len(geoms))
        if others is not None and len(others):
            ov, oo = open_form(others)
            os_ = np.flatnonzero(_segment_mask(oo, len(ov)))
            if len(os_):
                geoms = np.concatenate([geoms, shapely.linestrings(np.stack([ov[os_], ov[os_ + 1]], axis=1))])
                owner = np.concatenate([owner, np.full(len(os_), -1, dtype=owner.dtype)])
                r = np.zeros(len(ov)) if reach is None else np.asarray(reach, dtype=np.float64)[others.open_index()[0]]
                extra = np.concatenate([extra, np.maximum(r[os_], r[os_ + 1])])
        tree = shapely.STRtree(geoms)
        qi, gj = tree.query(geoms[mine], predicate="dwithin", distance=tol + float(extra.max(initial=0.0)))
        near = shapely.distance(geoms[mine[qi]], geoms[gj]) <= tol + extra[gj]
        qi, gj = qi[near], gj[near]
        touches = np.zeros(len(paths), dtype=bool)
        other = owner[mine[qi]] != owner[gj]
        touches[owner[mine[qi[other]]]] = True
        drop = (short & touches) | (tiny & ~touches)
        dropped = int(drop.sum())
        if dropped:
            paths = select_paths(paths, ~drop)
    return paths, joined, dropped


def end_reach(layers: list[Paths], reach: list[np.ndarray], tol: float) -> list[np.ndarray]:
    """Per layer, (n, 2) for the first and last end of every path: the largest ``reach`` (per
    vertex: how far a stroke's ink reaches beyond its centre line) of the strokes of any layer,
    other than the path itself, whose centre line passes within ``tol`` plus that reach of the
    end (0 where none does): how deep an end lies in another stroke's ink at a junction."""
    import shapely

    segs, seg_reach, owner = [], [], []
    for li, (p, r) in enumerate(zip(layers, reach)):
        v, off = open_form(p)
        if len(v) < 2:
            continue
        ra = np.asarray(r, dtype=np.float64)[p.open_index()[0]]
        k = np.flatnonzero(_segment_mask(off, len(v)))
        segs.append(np.stack([v[k], v[k + 1]], axis=1))
        seg_reach.append(np.maximum(ra[k], ra[k + 1]))
        owner.append(np.stack([np.full(len(k), li), np.repeat(np.arange(len(p)), np.diff(off))[k]], axis=1))
    out = [np.zeros((len(p), 2)) for p in layers]
    if not segs:
        return out
    S, R, own = np.concatenate(segs), np.concatenate(seg_reach), np.concatenate(owner)
    geoms = shapely.linestrings(S)
    tree = shapely.STRtree(geoms)
    for li, p in enumerate(layers):
        if len(p) == 0:
            continue
        first, last = _ends(p)
        pts = shapely.points(np.concatenate([first, last]))
        qi, sj = tree.query(pts, predicate="dwithin", distance=tol + float(R.max(initial=0.0)))
        path_of = np.tile(np.arange(len(p)), 2)
        ok = ~((own[sj, 0] == li) & (own[sj, 1] == path_of[qi]))
        qi, sj = qi[ok], sj[ok]
        ok = shapely.distance(pts[qi], geoms[sj]) <= tol + R[sj]
        qi, sj = qi[ok], sj[ok]
        best = np.zeros(2 * len(p))
        np.maximum.at(best, qi, R[sj])
        out[li] = np.stack([best[: len(p)], best[len(p) :]], axis=1)
    return out


def _join_pairs(
    paths: Paths, pa: np.ndarray, ea: np.ndarray, pb: np.ndarray, eb: np.ndarray, used: np.ndarray
) -> tuple[Paths, np.ndarray]:
    """Join path ``pa[m]`` (at its last end when ``ea[m]``, else its first) to path ``pb[m]``
    (likewise ``eb``); the joined path replaces ``pa[m]``, others keep their order. Returns
    ``(paths, items)``: the input path at the head of each output path."""
    off = paths.offsets
    cnt = np.diff(off)
    n = len(paths)
    # the joined stroke: pa oriented to end at the join, then pb oriented to start there
    rev_a = ~ea
    rev_b = eb
    keep = ~used
    singles = np.flatnonzero(keep)
    # output order: each path's slot; pair m sits at pa[m]'s slot
    slot = np.full(n, -1, dtype=np.int64)
    slot[singles] = singles
    slot[pa] = pa
    order = np.argsort(slot[slot >= 0], kind="stable")
    items = np.flatnonzero(slot >= 0)[order]  # path ids heading each output path
    pair_of = np.full(n, -1, dtype=np.int64)
    pair_of[pa] = np.arange(len(pa))
    m = pair_of[items]
    is_pair = m >= 0
    mm = np.maximum(m, 0)
    ca = cnt[items]
    cb = np.where(is_pair, cnt[pb[mm]], 0)
    a_first = off[items]
    b_first = np.where(is_pair, off[pb[mm]], 0)
    ra = is_pair & rev_a[mm]
    rb = is_pair & rev_b[mm]
    # drop the shared vertex when the two ends are the same point
    a_end = np.where(ra, a_first, a_first + ca - 1)
    b_start = np.where(rb, b_first + cb - 1, b_first)
    dup = is_pair & np.all(paths.vertices[a_end] == paths.vertices[np.where(is_pair, b_start, a_end)], axis=1)
    la = _ranges(np.zeros(len(items), dtype=np.int64), ca)
    ida = np.where(np.repeat(ra, ca), np.repeat(a_first + ca - 1, ca) - la, np.repeat(a_first, ca) + la)
    cb2 = cb - dup
    lb = _ranges(np.zeros(len(items), dtype=np.int64), cb2) + np.repeat(dup.astype(np.int64), cb2)
    idb = np.where(np.repeat(rb, cb2), np.repeat(b_first + cb - 1, cb2) - lb, np.repeat(b_first, cb2) + lb)
    out_cnt = ca + cb2
    o = _offsets(out_cnt)
    idx = np.empty(int(o[-1]), dtype=np.int64)
    pos_a = _ranges(o[:-1], ca)
    pos_b = _ranges(o[:-1] + ca, cb2)
    idx[pos_a] = ida
    idx[pos_b] = idb
    closed = np.where(is_pair, False, paths.closed[items])
    return paths.gather(idx, o, closed), items


__all__ = ["cut_coincident", "join_ends", "join_fragments", "end_reach", "COINCIDENT_DEG"]
