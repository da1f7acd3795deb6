"""Plot-ready drawings for pen plotters (AxiDraw, HP7475A, ...).

:func:`prepare` turns a :class:`~lineart.drawing.Drawing` into one laid out on a page in
millimetres, in which

* every path is one open or closed polyline (no fills: ``regions`` layers are left out);
* no segment is drawn twice, also across layers: layers are taken in draw order and a segment
  already drawn (in either direction, endpoints equal at the output precision) is dropped from
  every later path (:func:`dedupe`);
* chains are simplified within a tolerance in mm by Douglas-Peucker, keeping the two ends of
  every chain and its sharp corners (:func:`simplify`); strokes shorter than a threshold can be
  dropped (:func:`drop_short`); dashed layers become real dashes (:func:`dash`);
* within each layer the paths are ordered, reversed and (closed loops) rotated to keep pen-up
  travel short: greedy nearest neighbour over a ``cKDTree``, then 2-opt and or-opt moves while
  they pay (:func:`order_paths`); paths that end where the next begins are merged;
* layers can become numbered pens (``1-silhouette``), with a user mapping of line types and
  hatch tones to pens (:func:`assign_pens`); every layer stays a top-level SVG group, so each
  pen is one vpype layer.

Works on every layer whose paths are polylines (:class:`~lineart.chains.Paths`): line layers,
``hidden`` and ``hatch-*`` layers alike. :func:`travel` reports pen-down length, pen-up length
and path count per layer (vpype's definitions: pen-up is the travel between consecutive paths
of a layer).
"""

from __future__ import annotations

import fnmatch
import math
import re
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from lineart.core.paths import Paths
from lineart.core.errors import OptionError

if TYPE_CHECKING:
    from lineart.drawing import Drawing, Layer
    from lineart.core.units import Page

#: Layer kinds whose paths are polylines and are plotted.
PLOT_KINDS = ("lines", "hatch")
#: Default simplification tolerance, mm (well under a 0.25 mm pen).
DEFAULT_SIMPLIFY_MM = 0.05
#: A vertex turning by at least this much (degrees) is a corner and survives simplification.
DEFAULT_CORNER_DEG = 60.0

# --------------------------------------------------------------------------- ragged arrays


from lineart.core.ragged import offsets as _offsets  # noqa: E402
from lineart.core.ragged import ranges as _ranges  # noqa: E402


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


def from_open_form(vertices: np.ndarray, offsets: np.ndarray, closed: np.ndarray) -> Paths:
    """Inverse of :func:`open_form`: drop the repeated last vertex of closed paths."""
    closed = np.asarray(closed, dtype=bool)
    keep = np.ones(len(vertices), dtype=bool)
    keep[offsets[1:][closed] - 1] = False
    counts = np.diff(offsets) - closed
    return Paths(np.ascontiguousarray(vertices[keep], dtype=np.float64), _offsets(counts), closed.copy())


def _segment_mask(offsets: np.ndarray, n_vertices: int) -> np.ndarray:
    """(Q,) bool: vertex ``k`` starts a segment (it is not the last vertex of its path)."""
    valid = np.ones(n_vertices, dtype=bool)
    valid[offsets[1:][np.diff(offsets) > 0] - 1] = False
    return valid


def _rebuild(vertices: np.ndarray, offsets: np.ndarray, closed: np.ndarray, keep: np.ndarray) -> Paths:
    """Open-form polylines keeping only the segments with ``keep[k]`` (segment k starts at
    vertex k). Each run of kept segments becomes a path; a closed path keeps all its segments
    to stay closed, otherwise its runs are read from just after its first removed segment so
    that the run through its start is one path."""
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
    v2 = vertices[perm]
    keep2 = keep[perm]
    keep2 &= valid  # in a rotated path, local segment j is the original segment (r + j) mod m
    prev = np.concatenate([[False], keep2[:-1]])
    nxt = np.concatenate([keep2[1:], [False]])
    s = np.flatnonzero(keep2 & ~prev)
    e = np.flatnonzero(keep2 & ~nxt)
    counts = e - s + 2
    run_closed = keep_closed[pid[s]]
    out_off = _offsets(counts)
    out_v = v2[_ranges(s, counts)]
    return from_open_form(out_v, out_off, run_closed)


def path_lengths(paths: Paths) -> np.ndarray:
    """(n,) drawn length of every path (closing segment included), in the vertices' unit."""
    v, off = open_form(paths)
    if len(v) < 2:
        return np.zeros(len(paths))
    seg = np.zeros(len(v))
    seg[:-1] = np.linalg.norm(np.diff(v, axis=0), axis=1)
    seg[~_segment_mask(off, len(v))] = 0.0
    return np.bincount(_path_ids(off), weights=seg, minlength=len(paths))


def _select(paths: Paths, mask: np.ndarray) -> Paths:
    counts = np.diff(paths.offsets)[mask]
    idx = _ranges(paths.offsets[:-1][mask], counts)
    return Paths(paths.vertices[idx], _offsets(counts), paths.closed[mask].copy())


def _round(paths: Paths, precision: int) -> Paths:
    return Paths(np.round(paths.vertices, precision) + 0.0, paths.offsets, paths.closed)


# --------------------------------------------------------------------------- geometry steps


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
        key = np.rint(verts * 10.0 ** precision).astype(np.int64)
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
        k = keep[base:base + size]
        base += size
        if k.all() or len(p) == 0:
            out.append(p)
        else:
            out.append(_rebuild(v, o, p.closed, k))
    return out, removed


def simplify(paths: Paths, tolerance: float, corner_deg: float = DEFAULT_CORNER_DEG) -> Paths:
    """Douglas-Peucker within ``tolerance`` (the vertices' unit), vectorised over all paths.

    Kept vertices are a subset of the input (nothing moves); every removed vertex lies within
    ``tolerance`` of the segment that replaces it, so the simplified chain and the original are
    within ``tolerance`` of each other. The ends of every chain, every vertex turning by at
    least ``corner_deg`` degrees, and for closed paths the vertex farthest from the start are
    always kept.
    """
    if tolerance <= 0 or len(paths.vertices) < 3:
        return paths
    v, off = open_form(paths)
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
    return from_open_form(v[anchor], _offsets(counts), paths.closed)


def drop_short(paths: Paths, min_length: float) -> Paths:
    """Paths whose drawn length is at least ``min_length`` (the vertices' unit)."""
    if min_length <= 0 or len(paths) == 0:
        return paths
    return _select(paths, path_lengths(paths) >= min_length)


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
    return Paths(paths.vertices[keep], _offsets(counts), closed)


# --------------------------------------------------------------------------- ordering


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


class _Tour:
    """A pen route through ``n`` paths: order ``seq``, direction ``flip`` (open paths) and entry
    vertex ``entry`` (closed loops). ``S(p)``/``E(p)``: where path p starts / ends."""

    def __init__(self, paths: Paths, start: np.ndarray, from_start: bool = True) -> None:
        self.paths = paths
        self.n = len(paths)
        self.start = start
        self.w0 = 1.0 if from_start else 0.0  # weight of the move from the start to the first path
        off = paths.offsets
        self.closed = paths.closed.copy()
        self.ends = np.stack([paths.vertices[off[:-1]], paths.vertices[off[1:] - 1]], axis=1)  # (n, 2, 2)
        self.entry = off[:-1].copy()  # entry vertex of closed loops
        self.seq = np.arange(self.n)
        self.flip = np.zeros(self.n, dtype=bool)
        self.pos = np.arange(self.n)

    # points of the current route, per path id
    def S(self) -> np.ndarray:
        s = self.ends[np.arange(self.n), self.flip.astype(np.int64)]
        s[self.closed] = self.paths.vertices[self.entry[self.closed]]
        return s

    def E(self) -> np.ndarray:
        e = self.ends[np.arange(self.n), 1 - self.flip.astype(np.int64)]
        e[self.closed] = self.paths.vertices[self.entry[self.closed]]
        return e

    def cost(self) -> float:
        if self.n == 0:
            return 0.0
        S, E = self.S()[self.seq], self.E()[self.seq]
        prev = np.vstack([self.start[None], E[:-1]])
        d = np.linalg.norm(S - prev, axis=1)
        d[0] *= self.w0
        return float(d.sum())

    def reverse(self, i: int, j: int) -> None:
        """Reverse route positions i..j (inclusive): order and direction of every path in it."""
        if j < i:
            return
        block = self.seq[i:j + 1][::-1].copy()
        self.seq[i:j + 1] = block
        self.pos[block] = np.arange(i, j + 1)
        self.flip[block] ^= True

    def result(self) -> Paths:
        """The paths in route order, each drawn in its route direction."""
        p = self.paths
        off = p.offsets
        seq = self.seq
        counts = np.diff(off)[seq]
        starts = off[:-1][seq]
        local = _ranges(np.zeros(len(seq), dtype=np.int64), counts)
        rep_start = np.repeat(starts, counts)
        rep_count = np.repeat(counts, counts)
        rev = np.repeat(self.flip[seq] & ~self.closed[seq], counts)
        shift = np.repeat(np.where(self.closed[seq], self.entry[seq] - starts, 0), counts)
        loc = np.where(rev, rep_count - 1 - local, (local + shift) % np.maximum(rep_count, 1))
        return Paths(p.vertices[rep_start + loc], _offsets(counts), self.closed[seq].copy())


def _greedy(tour: _Tour) -> None:
    """Nearest-neighbour route from ``tour.start``: always the closest free entry point (either
    end of an open path, any vertex of a closed loop), with a cKDTree rebuilt as it empties."""
    from scipy.spatial import cKDTree

    p = tour.paths
    n = tour.n
    off = p.offsets
    op = np.flatnonzero(~p.closed)
    cp = np.flatnonzero(p.closed)
    cl_counts = np.diff(off)[cp]
    cl_vert = _ranges(off[:-1][cp], cl_counts)
    pts = np.concatenate([tour.ends[op, 0], tour.ends[op, 1], p.vertices[cl_vert]])
    owner = np.concatenate([op, op, np.repeat(cp, cl_counts)])
    tag = np.concatenate([np.zeros(len(op), np.int64), np.ones(len(op), np.int64), cl_vert])  # flip / entry
    n_pts = np.bincount(owner, minlength=n).tolist()
    used = [False] * n
    alive = np.arange(len(pts))
    alive_owner = owner.tolist()
    alive_tag = tag.tolist()
    tree = cKDTree(pts)
    dead = 0
    k = 8
    vx, vy = p.vertices[:, 0].tolist(), p.vertices[:, 1].tolist()
    end_xy = tour.ends.reshape(n, 4).tolist()
    closed = p.closed.tolist()
    here = (float(tour.start[0]), float(tour.start[1]))
    seq = [0] * n
    flip = [False] * n
    entry = tour.entry.tolist()
    for step in range(n):
        j = -1
        while j < 0:
            kk = min(k, len(alive_owner))
            _, idx = tree.query(here, k=kk)
            for i in (idx.tolist() if kk > 1 else [int(idx)]):
                if i < len(alive_owner) and not used[alive_owner[i]]:
                    j = i
                    break
            if j >= 0:
                k = max(8, k // 2)
            elif dead * 4 > len(alive_owner) or kk == len(alive_owner):
                keep = np.fromiter((not used[o] for o in alive_owner), dtype=bool, count=len(alive_owner))
                alive = alive[keep]
                alive_owner = owner[alive].tolist()
                alive_tag = tag[alive].tolist()
                tree = cKDTree(pts[alive])
                dead = 0
                k = 8
            else:
                k *= 2
        q = alive_owner[j]
        t = alive_tag[j]
        used[q] = True
        dead += n_pts[q]
        seq[step] = q
        if closed[q]:
            entry[q] = t
            here = (vx[t], vy[t])
        else:
            flip[q] = bool(t)
            e = end_xy[q]
            here = (e[0], e[1]) if t else (e[2], e[3])
    tour.seq = np.asarray(seq, dtype=np.int64)
    tour.flip = np.asarray(flip, dtype=bool)
    tour.entry = np.asarray(entry, dtype=np.int64)
    tour.pos[tour.seq] = np.arange(n)


def _endpoint_pairs(tour: _Tour, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Near pairs of route points, as physical endpoint ids: ``2p + e`` is end ``e`` (0 first,
    1 last vertex) of path ``p`` (a closed loop: its entry vertex, twice), ``2n`` the start.
    Returns ``(u, w)`` with ``u < w``, different paths, each point with its ``k`` nearest."""
    from scipy.spatial import cKDTree

    n = tour.n
    pts = np.empty((2 * n + 1, 2))
    pts[0:2 * n:2] = tour.ends[:, 0]
    pts[1:2 * n:2] = tour.ends[:, 1]
    c = np.flatnonzero(tour.closed)
    loop = tour.paths.vertices[tour.entry[c]]
    pts[2 * c] = loop
    pts[2 * c + 1] = loop
    pts[2 * n] = tour.start
    kk = min(k + 2, len(pts))
    _, nn = cKDTree(pts).query(pts, k=kk)
    i = np.repeat(np.arange(len(pts)), kk)
    j = nn.reshape(-1)
    ok = (j < len(pts)) & ((i >> 1) != (j >> 1))
    i, j = i[ok], j[ok]
    code = np.sort(np.minimum(i, j) * (2 * n + 1) + np.maximum(i, j))
    code = code[np.concatenate([[True], code[1:] != code[:-1]])] if len(code) else code
    return code // (2 * n + 1), code % (2 * n + 1)


def _roles(tour: _Tour, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For endpoint ids ``u``: ``(path, route position, is exit, is entry)``; the start is the
    exit of position -1."""
    n = tour.n
    start = u == 2 * n
    path = np.where(start, 0, u >> 1)
    e = u & 1
    pos = np.where(start, -1, tour.pos[path])
    closed = tour.closed[path]
    entry_end = tour.flip[path].astype(np.int64)
    is_exit = start | closed | (e != entry_end)
    is_entry = ~start & (closed | (e == entry_end))
    return path, pos, is_exit, is_entry


def _route_points(tour: _Tour) -> tuple[np.ndarray, np.ndarray]:
    """``(ex (n + 1, 2), en (n, 2))``: ``ex[m]`` the exit before route position m (``ex[0]`` the
    start), ``en[m]`` the entry of position m."""
    seq = tour.seq
    return np.vstack([tour.start[None], tour.E()[seq]]), tour.S()[seq]


def _two_opt(tour: _Tour, u: np.ndarray, w: np.ndarray) -> float:
    """One pass of 2-opt over the near pairs ``(u, w)``: for two exits (or two entries) that lie
    close, reverse the route span between them when the two new links are shorter than the two
    old ones. Evaluated in bulk, applied best first with each gain re-checked. Returns the gain."""
    n = tour.n
    if n < 2 or len(u) == 0:
        return 0.0
    ex, en = _route_points(tour)
    _, pu, xu, nu = _roles(tour, u)
    _, pw, xw, nw = _roles(tour, w)
    lo, hi = np.minimum(pu, pw), np.maximum(pu, pw)
    ee = xu & xw  # link exit(lo) - exit(hi): reverse lo + 1 .. hi
    ss = nu & nw  # link entry(lo) - entry(hi): reverse lo .. hi - 1
    I = np.concatenate([lo[ee] + 1, lo[ss]])
    J = np.concatenate([hi[ee], hi[ss] - 1])
    ok = (J >= I) & (I >= 0)
    I, J = I[ok], J[ok]
    gain = _span_gain(ex, en, I, J, tour.w0)
    good = np.flatnonzero(gain > 1e-9)
    if len(good) == 0:
        return 0.0
    good = good[np.argsort(-gain[good], kind="stable")]
    # named by the paths at both ends so that they survive earlier moves
    return _apply_spans(tour, tour.seq[I[good]].tolist(), tour.seq[J[good]].tolist())


def _span_gain(ex: np.ndarray, en: np.ndarray, I: np.ndarray, J: np.ndarray, w0: float) -> np.ndarray:
    """Gain of reversing route spans I..J (links out of the start weigh ``w0``)."""
    n = len(en)
    w = np.where(I == 0, w0, 1.0)
    old = w * np.linalg.norm(en[I] - ex[I], axis=1)
    new = w * np.linalg.norm(ex[J + 1] - ex[I], axis=1)
    inner = J + 1 < n
    jn = np.minimum(J + 1, n - 1)
    old += np.where(inner, np.linalg.norm(en[jn] - ex[J + 1], axis=1), 0.0)
    new += np.where(inner, np.linalg.norm(en[jn] - en[I], axis=1), 0.0)
    return old - new


def _end_lists(tour: _Tour) -> tuple[list[float], list[float], list[float], list[float]]:
    """x, y of each path's first and last vertex as Python lists (a closed loop: its entry)."""
    e0 = tour.ends[:, 0].copy()
    e1 = tour.ends[:, 1].copy()
    c = tour.closed
    e0[c] = e1[c] = tour.paths.vertices[tour.entry[c]]
    return e0[:, 0].tolist(), e0[:, 1].tolist(), e1[:, 0].tolist(), e1[:, 1].tolist()


def _apply_spans(tour: _Tour, pi: list[int], pj: list[int]) -> float:
    """Apply span reversals named by their end paths, re-checking each gain on the current route."""
    n = tour.n
    total = 0.0
    x0s, y0s, x1s, y1s = _end_lists(tour)
    flip = tour.flip
    seq = tour.seq
    pos = tour.pos
    hx, hy = float(tour.start[0]), float(tour.start[1])
    hyp = math.hypot
    for a, b in zip(pi, pj):
        i, j = int(pos[a]), int(pos[b])
        if i > j:
            i, j = j, i
        if i > 0:
            q = int(seq[i - 1])
            px, py = (x0s[q], y0s[q]) if flip[q] else (x1s[q], y1s[q])
        else:
            px, py = hx, hy
        q = int(seq[i])
        six, siy = (x1s[q], y1s[q]) if flip[q] else (x0s[q], y0s[q])
        q = int(seq[j])
        ejx, ejy = (x0s[q], y0s[q]) if flip[q] else (x1s[q], y1s[q])
        w = tour.w0 if i == 0 else 1.0
        old = w * hyp(six - px, siy - py)
        new = w * hyp(ejx - px, ejy - py)
        if j + 1 < n:
            q = int(seq[j + 1])
            snx, sny = (x1s[q], y1s[q]) if flip[q] else (x0s[q], y0s[q])
            old += hyp(snx - ejx, sny - ejy)
            new += hyp(snx - six, sny - siy)
        g = old - new
        if g > 1e-9:
            tour.reverse(i, j)
            total += g
    return total


#: Or-opt moves sub-routes of up to this many consecutive paths ...
OR_OPT_MAX = 3
#: ... in layers of at most this many paths (single paths in larger ones, to bound the work).
OR_OPT_RUNS_UP_TO = 20000


def _or_opt(tour: _Tour, u: np.ndarray, w: np.ndarray) -> float:
    """One pass of or-opt over the near pairs ``(u, w)``: move a run of 1 to :data:`OR_OPT_MAX`
    consecutive paths that starts or ends at one end of the pair next to the other end (right
    after it when that end is an exit, right before it when an entry), turned so that the two
    ends meet, when that shortens the route. Returns the gain."""
    n = tour.n
    if n < 3 or len(u) == 0:
        return 0.0
    ex, en = _route_points(tour)  # ex[m]: exit before position m; en[m]: entry of position m
    w_in = np.ones(n + 1)
    w_in[0] = tour.w0  # links out of the start weigh w0
    link = np.zeros(n + 1)  # link[m]: the move into route position m (link[n] = 0: none)
    link[:n] = w_in[:n] * np.linalg.norm(en - ex[:n], axis=1)
    longest = OR_OPT_MAX if n <= OR_OPT_RUNS_UP_TO else 1
    rem = {}  # rem[L][s]: what taking the run s .. s+L-1 out of the route saves
    for L in range(1, longest + 1):
        s_ = np.arange(max(n - L + 1, 0))
        nxt = s_ + L
        bridge = np.where(nxt < n, w_in[s_] * np.linalg.norm(en[np.minimum(nxt, n - 1)] - ex[s_], axis=1), 0.0)
        rem[L] = link[s_] + link[nxt] - bridge
    out: list[tuple[np.ndarray, ...]] = []
    for anchor_end, moved_end in ((u, w), (w, u)):
        keep = moved_end != 2 * n  # the start never moves
        ae, me = anchor_end[keep], moved_end[keep]
        pa, posa, xa, na = _roles(tour, ae)
        anchor = np.where(ae == 2 * n, -1, pa)
        _, p, xw, nw = _roles(tour, me)
        for w_entry in (True, False):
            for after in (True, False):
                sel = np.flatnonzero((nw if w_entry else xw) & (xa if after else na))
                if len(sel) == 0:
                    continue
                g0 = posa[sel] if after else posa[sel] - 1  # insert after route position g
                p0, anc0 = p[sel], anchor[sel]
                a_pt = ex[g0 + 1]
                has_b = g0 + 1 < n
                b_pt = en[np.minimum(g0 + 1, n - 1)]
                wg = w_in[g0 + 1]
                rev = w_entry != after  # the moved end must touch the anchor
                for L in range(1, longest + 1):
                    s_ = p0 if w_entry else p0 - L + 1  # the run s .. s+L-1 starts (ends) at w
                    ok = (s_ >= 0) & (s_ + L <= n) & ((g0 < s_ - 1) | (g0 > s_ + L - 1))
                    if not ok.any():
                        continue
                    s_, g, anc = s_[ok], g0[ok], anc0[ok]
                    A, B = en[s_], ex[s_ + L]  # entry and exit of the run
                    first, last = (B, A) if rev else (A, B)
                    ins = wg[ok] * np.linalg.norm(first - a_pt[ok], axis=1) + np.where(
                        has_b[ok], np.linalg.norm(b_pt[ok] - last, axis=1), 0.0) - link[g + 1]
                    gain = rem[L][s_] - ins
                    good = gain > 1e-9
                    m = int(good.sum())
                    if m:
                        out.append((tour.seq[s_[good]], np.full(m, L), anc[good], np.full(m, after),
                                    np.full(m, rev), gain[good]))
    if not out:
        return 0.0
    cols = [np.concatenate([o[i] for o in out]) for i in range(6)]
    order = np.argsort(-cols[5], kind="stable")
    return _apply_moves(tour, *(c[order].tolist() for c in cols[:5]))


def _apply_moves(tour: _Tour, first: list[int], length: list[int], anchor: list[int], after: list[bool],
                 reverse: list[bool]) -> float:
    """Apply or-opt moves: the run of ``length`` paths starting with path ``first`` goes right
    after (or before) path ``anchor`` (-1: the start), turned round or not; each gain is
    re-checked on the current route and a path moves or anchors at most once a pass."""
    n = tour.n
    x0s, y0s, x1s, y1s = _end_lists(tour)
    hx, hy = float(tour.start[0]), float(tour.start[1])
    w0 = tour.w0
    hyp = math.hypot
    total = 0.0
    used: set[int] = set()
    seq, pos, flip = tour.seq, tour.pos, tour.flip

    def s_of(p: int) -> tuple[float, float]:
        return (x1s[p], y1s[p]) if flip[p] else (x0s[p], y0s[p])

    def e_of(p: int) -> tuple[float, float]:
        return (x0s[p], y0s[p]) if flip[p] else (x1s[p], y1s[p])

    for q, L, a, aft, rv in zip(first, length, anchor, after, reverse):
        if q in used or a in used:
            continue
        s = int(pos[q])
        e = s + L - 1
        if e >= n:
            continue
        run = seq[s:e + 1].tolist()
        if a in run or any(r in used for r in run):
            continue
        g = (int(pos[a]) if a >= 0 else -1) if aft else int(pos[a]) - 1
        if s - 1 <= g <= e:
            continue
        A, B = s_of(run[0]), e_of(run[-1])
        pv = e_of(int(seq[s - 1])) if s > 0 else (hx, hy)
        ws = w0 if s == 0 else 1.0
        rem = ws * hyp(A[0] - pv[0], A[1] - pv[1])
        if e + 1 < n:
            nx = s_of(int(seq[e + 1]))
            rem += hyp(nx[0] - B[0], nx[1] - B[1]) - ws * hyp(nx[0] - pv[0], nx[1] - pv[1])
        ea = e_of(int(seq[g])) if g >= 0 else (hx, hy)
        wg = w0 if g < 0 else 1.0
        f, t = (B, A) if rv else (A, B)
        ins = wg * hyp(f[0] - ea[0], f[1] - ea[1])
        if g + 1 < n:
            nb = s_of(int(seq[g + 1]))
            ins += hyp(nb[0] - t[0], nb[1] - t[1]) - wg * hyp(nb[0] - ea[0], nb[1] - ea[1])
        gain = rem - ins
        if gain <= 1e-9:
            continue
        # the move as span reversals: the run lands next to position g turned round (the
        # paths in between are restored), then turned back unless it should be reversed
        if g > e:
            tour.reverse(s, g)
            tour.reverse(s, g - L)
            lo = g - L + 1
        else:
            tour.reverse(g + 1, e)
            tour.reverse(g + 1 + L, e)
            lo = g + 1
        if not rv:
            tour.reverse(lo, lo + L - 1)
        total += gain
        used.update(run)
        used.add(a)
    return total


def _rotate_loops(tour: _Tour) -> float:
    """Move each closed loop's start to the vertex that minimises the travel into and out of it
    (even route positions first, then odd ones, so neighbouring loops never move together)."""
    if not tour.closed.any():
        return 0.0
    before = tour.cost()
    p = tour.paths
    off = p.offsets
    for parity in (0, 1):
        S, E = tour.S(), tour.E()
        seq = tour.seq
        n = tour.n
        pos = np.flatnonzero(tour.closed[seq] & (np.arange(n) % 2 == parity))
        if len(pos) == 0:
            continue
        q = seq[pos]
        prev = np.where((pos > 0)[:, None], E[seq[np.maximum(pos - 1, 0)]], tour.start[None])
        has_next = pos + 1 < n
        nxt = S[seq[np.minimum(pos + 1, n - 1)]]
        counts = np.diff(off)[q]
        vid = _ranges(off[:-1][q], counts)
        rep = np.repeat(np.arange(len(q)), counts)
        vv = p.vertices[vid]
        w_in = np.where(pos > 0, 1.0, tour.w0)[rep]
        cost = w_in * np.linalg.norm(vv - prev[rep], axis=1) + np.where(has_next[rep], np.linalg.norm(vv - nxt[rep], axis=1), 0.0)
        order = np.lexsort((cost, rep))
        firsts = np.concatenate([[True], rep[order][1:] != rep[order][:-1]])
        best = vid[order][firsts]
        tour.entry[q] = best
    return before - tour.cost()


def order_paths(paths: Paths, start: tuple[float, float] = (0.0, 0.0), *, from_start: bool = False,
                improve: bool = True, max_rounds: int = 30, min_gain: float = 1e-3,
                neighbours: int = 8) -> Paths:
    """Order, reverse and rotate ``paths`` to keep pen-up travel short.

    The travel minimised is between consecutive paths (:func:`pen_up_length`, vpype's
    measure); the route begins near ``start``, and with ``from_start`` the move from ``start``
    to the first path counts too.

    Greedy nearest neighbour (cKDTree) first; with ``improve``, rounds of 2-opt, or-opt and
    loop rotation follow until a round gains less than ``min_gain`` of the travel (at most
    ``max_rounds``), each move tried only between route points that are among each other's
    ``neighbours`` nearest.
    The result is never worse than the input order. Deterministic.
    """
    n = len(paths)
    if n == 0:
        return paths
    st = np.asarray(start, dtype=np.float64).reshape(2)
    tour = _Tour(paths, st, from_start)
    original = tour.cost()
    _greedy(tour)
    if improve and n > 1:
        # small layers afford more candidate neighbours (about 20 000 pairs at least)
        neighbours = max(int(neighbours), min(n, 20000 // max(n, 1)))
        u, w = _endpoint_pairs(tour, neighbours)
        for rnd in range(max_rounds):
            c0 = tour.cost()
            if c0 <= 0:
                break
            gain = _two_opt(tour, u, w)
            gain += _or_opt(tour, u, w)
            gain += _rotate_loops(tour)
            if gain < min_gain * c0:
                break
            if rnd % 4 == 0 and tour.closed.any():
                u, w = _endpoint_pairs(tour, neighbours)  # loops moved their start
    else:
        _rotate_loops(tour)
    if tour.cost() > original:
        return paths
    return tour.result()


# --------------------------------------------------------------------------- pages and pens


def parse_scale(scale: str | float | None) -> float | None:
    """A drawing scale ``1:N`` / ``N:1`` / ``A:B`` or a number -> millimetres per world unit
    (world units are taken as millimetres, so ``1:2`` is 0.5)."""
    if scale is None:
        return None
    if isinstance(scale, (int, float)):
        value = float(scale)
    else:
        m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*(?::\s*([0-9]*\.?[0-9]+))?\s*", str(scale))
        if not m:
            raise OptionError(f"scale must be like 1:10, 2:1 or a number, got {scale!r}")
        value = float(m.group(1)) / (float(m.group(2)) if m.group(2) else 1.0)
    if not (value > 0 and math.isfinite(value)):
        raise OptionError(f"scale must be positive, got {scale!r}")
    return value


def format_scale(mm_per_unit: float) -> str:
    """0.5 -> ``1:2``, 2 -> ``2:1``, 1 -> ``1:1``."""
    if mm_per_unit >= 1:
        return f"{mm_per_unit:g}:1"
    return f"1:{1.0 / mm_per_unit:.4g}"


def _page(page: "Page | str | None", landscape: bool, margin_mm: float, fit: str) -> "Page":
    from lineart.core.units import Page

    if page is None:
        page = "A4"
    if isinstance(page, str):
        return Page.parse(page, landscape=landscape, margin_mm=margin_mm, fit=fit)
    return page


def page_transform(drawing: "Drawing", page: "Page", scale: float | None = None) -> tuple[float, float, float]:
    """``(s, tx, ty)``: page mm = s * pixel + (tx, ty). Without ``scale`` the image rectangle (or
    with ``page.fit == 'content'`` the drawing's bounds) is fitted into the printable area as
    :func:`lineart.svg.to_svg` does; with ``scale`` (mm per world unit) an orthographic drawing
    is drawn at that scale, centred in the printable area."""
    from lineart.output.svg import _transform

    if scale is None:
        s, tx, ty, _, _ = _transform(drawing, page)
        return s, tx, ty
    cam = drawing.camera
    if cam.ortho_height is None:
        raise OptionError("a drawing scale needs an orthographic view (--ortho, or an ortho camera)")
    s = float(scale) * cam.ortho_height / cam.height  # mm per pixel
    cx, cy = cam.width / 2.0, cam.height / 2.0
    if page.fit == "content":
        b = _bounds([layer.paths for layer in drawing.layers if isinstance(layer.paths, Paths)])
        if b is not None:
            cx, cy = (b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0
    return s, page.width_mm / 2.0 - s * cx, page.height_mm / 2.0 - s * cy


def hatch_at_scale(options: dict[str, Any], camera: "Any", mm_per_px: float) -> dict[str, Any]:
    """Render options (``tones`` / ``hatch``) whose hatch spacing in mm is measured at
    ``mm_per_px`` on ``camera``'s image: their hatch page becomes a virtual page exactly the
    size of the image at that scale, with no margin."""
    from lineart.core.units import Page

    virtual = Page(camera.width * mm_per_px, camera.height * mm_per_px, 0.0, "image")
    out = dict(options)
    for key in ("tones", "hatch"):
        val = out.get(key)
        spec = getattr(val, "hatch", None) if key == "tones" else val
        if spec is not None and getattr(spec, "unit", None) == "mm":
            spec = replace(spec, page=virtual)
            out[key] = replace(val, hatch=spec) if key == "tones" else spec
    return out


def scaled_tone_options(tone_opts: Any, camera: "Any", scale: str | float | None) -> Any:
    """``tone_opts`` (:class:`lineart.tones.ToneOptions` or None) with hatch spacing in mm
    measured at the fixed drawing ``scale`` of an orthographic ``camera`` (unchanged without)."""
    mm_per_unit = parse_scale(scale)
    if tone_opts is None or mm_per_unit is None or camera.ortho_height is None:
        return tone_opts
    return hatch_at_scale({"tones": tone_opts}, camera, mm_per_unit * camera.ortho_height / camera.height)["tones"]


def _bounds(items: list[Paths]) -> tuple[float, float, float, float] | None:
    v = [p.vertices for p in items if len(p.vertices)]
    if not v:
        return None
    allv = np.concatenate(v)
    lo, hi = allv.min(axis=0), allv.max(axis=0)
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


def on_page(drawing: "Drawing", page: "Page | str | None" = "A4", *, landscape: bool = False,
            margin_mm: float = 10.0, fit: str = "image", scale: str | float | None = None) -> "Drawing":
    """The drawing laid out on a page: a new :class:`Drawing` whose polyline layers are in page
    millimetres (``drawing.page`` set); layers that are not polylines (fills) are left out with
    a warning. ``scale``: a fixed drawing scale (``1:N``) for orthographic views; an error if
    the drawing does not fit the printable area at that scale. A drawing already on a page is
    returned unchanged."""
    from lineart.drawing import Drawing

    if getattr(drawing, "page", None) is not None:
        return drawing
    pg = _page(page, landscape, margin_mm, fit)
    mm_per_unit = parse_scale(scale)
    s, tx, ty = page_transform(drawing, pg, mm_per_unit)
    layers = []
    warnings = list(drawing.warnings)
    for layer in drawing.layers:
        if not isinstance(layer.paths, Paths) or layer.kind not in PLOT_KINDS:
            warnings.append(f"layer {layer.name!r} ({layer.kind}) is left out: a plotter draws polylines only")
            continue
        p = layer.paths
        layers.append(replace(layer, paths=Paths(p.vertices * s + np.array([tx, ty]), p.offsets.copy(), p.closed.copy()),
                              style=_page_style(layer)))
    if mm_per_unit is not None:
        b = _bounds([layer.paths for layer in layers])
        if b is not None:
            e = 1e-6
            if (b[0] < pg.margin_mm - e or b[1] < pg.margin_mm - e or b[2] > pg.width_mm - pg.margin_mm + e
                    or b[3] > pg.height_mm - pg.margin_mm + e):
                raise OptionError(
                    f"at {format_scale(mm_per_unit)} the drawing is {b[2] - b[0]:.1f} x {b[3] - b[1]:.1f} mm and "
                    f"does not fit the printable {pg.width_mm - 2 * pg.margin_mm:g} x "
                    f"{pg.height_mm - 2 * pg.margin_mm:g} mm of the page")
    settings = dict(drawing.settings)
    settings["page"] = {"width_mm": pg.width_mm, "height_mm": pg.height_mm, "margin_mm": pg.margin_mm,
                        "fit": pg.fit, "transform": [s, tx, ty]}
    if mm_per_unit is not None:
        settings["scale"] = format_scale(mm_per_unit)
    return Drawing(camera=drawing.camera, layers=layers, settings=settings, stats=dict(drawing.stats),
                   warnings=warnings, page=pg)


def _page_style(layer: "Layer") -> dict[str, Any]:
    """The layer's style with its defaults filled in (so it survives renaming to a pen)."""
    from lineart.style.defaults import DEFAULT_STYLES

    key = layer.name if layer.name in DEFAULT_STYLES else ("hatch" if layer.kind == "hatch" and "hatch" in DEFAULT_STYLES else "crease")
    st = dict(DEFAULT_STYLES.get(key, {}))
    st.update(layer.style or {})
    return st


def parse_pens(spec: str | dict[str, int] | None) -> dict[str, int]:
    """``silhouette=1,border=1,crease=2,hatch-*=3`` (layer names or fnmatch patterns) -> dict."""
    if spec is None:
        return {}
    if isinstance(spec, dict):
        items = list(spec.items())
    else:
        items = []
        for item in str(spec).split(","):
            if not item.strip():
                continue
            if "=" not in item:
                raise OptionError(f"pen mapping must be LAYER=PEN[,LAYER=PEN...], got {item!r}")
            k, v = item.split("=", 1)
            items.append((k.strip(), v.strip()))
    out: dict[str, int] = {}
    for k, v in items:
        try:
            pen = int(v)
        except (TypeError, ValueError):
            raise OptionError(f"pen of {k!r} must be a whole number, got {v!r}") from None
        if not 1 <= pen <= 999:
            raise OptionError(f"pen of {k!r} must be between 1 and 999, got {pen}")
        if not k:
            raise OptionError("pen mapping has an empty layer name")
        out[k] = pen
    return out


def assign_pens(names: list[str], pens: dict[str, int] | None = None) -> list[int]:
    """Pen number per layer name: the first matching entry of ``pens`` (exact name, then
    fnmatch pattern, in the mapping's order), else the next pen not used by the mapping."""
    pens = pens or {}
    out: list[int | None] = []
    for name in names:
        pen = pens.get(name)
        if pen is None:
            for pat, p in pens.items():
                if fnmatch.fnmatchcase(name, pat):
                    pen = p
                    break
        out.append(pen)
    taken = {p for p in out if p is not None}
    nxt = 1
    result = []
    for pen in out:
        if pen is None:
            while nxt in taken:
                nxt += 1
            pen = nxt
            taken.add(pen)
        result.append(pen)
    return result


# --------------------------------------------------------------------------- the whole thing


def prepare(drawing: "Drawing", page: "Page | str | None" = "A4", *, landscape: bool = False,
            margin_mm: float = 10.0, fit: str = "image", scale: str | float | None = None,
            simplify_mm: float = DEFAULT_SIMPLIFY_MM, corner_deg: float = DEFAULT_CORNER_DEG,
            min_length_mm: float = 0.0, dedupe_segments: bool = True, optimize: bool = True,
            merge: bool = True, dashes: bool = True, pen_layers: bool = False,
            pens: str | dict[str, int] | None = None, widths_mm: dict[str, float] | None = None,
            start_mm: tuple[float, float] = (0.0, 0.0), precision: int = 3,
            style: Any = None) -> "Drawing":
    """A plot-ready copy of ``drawing``, laid out on ``page`` in millimetres (see the module
    docstring for what that means).

    ``simplify_mm``: Douglas-Peucker tolerance (0: off); ``corner_deg``: turns at least this
    sharp are kept; ``min_length_mm``: drop strokes shorter than this; ``dedupe_segments``,
    ``optimize`` (path order), ``merge`` (join touching consecutive paths), ``dashes`` (dashed
    layers become real dashes); ``pen_layers``: name layers ``<pen>-<name>`` (on by itself when
    ``pens`` is given; layers sharing a pen become one layer, in pen order); ``widths_mm``:
    stroke width per line type, layer or pen number (as a string); ``start_mm``: where the pen
    waits before each layer (the plotter's home, top-left); ``precision``: decimals of mm, also
    the grid on which segments count as equal. ``style``: the line style applied for the pen
    (:func:`lineart.styles.for_plot`: dashes cut into pieces, wide strokes as passes or pen
    bands), e.g. the ``plotter`` preset that ``lineart render --plot`` uses; ``None`` (default)
    plots the layers with their own styles.
    Statistics go to ``stats["plot"]``.
    """
    from lineart.drawing import Drawing, Layer

    for name, val in (("simplify", simplify_mm), ("min-length", min_length_mm)):
        if not (val >= 0 and math.isfinite(val)):
            raise OptionError(f"{name} must be 0 or more mm, got {val}")
    if not 0 < corner_deg <= 180:
        raise OptionError(f"corner angle must be between 0 and 180 degrees, got {corner_deg}")
    if not 0 <= int(precision) <= 6:
        raise OptionError(f"precision must be 0 to 6 decimals of mm, got {precision}")
    pen_map = parse_pens(pens)
    if style is not None and getattr(drawing, "page", None) is None:
        from lineart.style.styles import for_plot

        mm_per_px = page_transform(drawing, _page(page, landscape, margin_mm, fit), parse_scale(scale))[0]
        drawing = for_plot(drawing, style, mm_per_px=mm_per_px, widths_mm=widths_mm)
    placed = on_page(drawing, page, landscape=landscape, margin_mm=margin_mm, fit=fit, scale=scale)
    layers = [layer for layer in placed.layers if len(layer.paths)]
    before = {layer.name: _layer_travel(layer.paths) for layer in layers}
    items = [_round(layer.paths, precision) for layer in layers]
    removed = 0
    if dedupe_segments:
        items, removed = dedupe(items, precision)
    n_vertices_in = int(sum(len(p.vertices) for p in items))
    items = [_round(simplify(p, simplify_mm, corner_deg), precision) for p in items]
    if dedupe_segments:
        items, r2 = dedupe(items, precision)
        removed += r2
    n_short = 0
    if min_length_mm > 0:
        kept = [drop_short(p, min_length_mm) for p in items]
        n_short = sum(len(a) - len(b) for a, b in zip(items, kept))
        items = kept
    if dashes:
        for i, layer in enumerate(layers):
            pattern = layer.style.get("dash_mm")
            if pattern and len(pattern) >= 2:
                items[i] = _round(dash(items[i], float(pattern[0]), float(pattern[1])), precision)
                layers[i] = replace(layer, style={**layer.style, "dash_mm": None, "dash_px": None})  # drawn as dashes
        if dedupe_segments:
            items, r3 = dedupe(items, precision)
            removed += r3
    names = [layer.name for layer in layers]
    use_pens = pen_layers or bool(pen_map)
    pen_of = assign_pens(names, pen_map) if use_pens else list(range(1, len(names) + 1))
    # one output layer per pen (layers sharing a pen join, in draw order), in pen order
    groups: dict[int, list[int]] = {}
    for i, pen in enumerate(pen_of):
        groups.setdefault(pen, []).append(i)
    out_layers: list[Layer] = []
    per_layer: dict[str, Any] = {}
    start = np.asarray(start_mm, dtype=np.float64)
    for pen in sorted(groups):
        idx = groups[pen]
        paths = Paths.concatenate([items[i] for i in idx])
        unordered = pen_up_length(paths)
        if optimize:
            paths = order_paths(paths, start)
        if merge:
            paths = merge_touching(paths)
        if len(paths) == 0:
            continue
        first = layers[idx[0]]
        label = "+".join(names[i] for i in idx)
        name = f"{pen}-{label}" if use_pens else label
        style = dict(first.style)
        if widths_mm:
            for key in [names[i] for i in idx] + [name, str(pen)]:
                if key in widths_mm:
                    style["width_mm"] = float(widths_mm[key])
        kind = "hatch" if all(layers[i].kind == "hatch" for i in idx) else "lines"
        out_layers.append(Layer(name, paths, kind=kind, style=style))
        t = _layer_travel(paths)
        t.update(pen=pen, sources=[names[i] for i in idx],
                 pen_up_input_mm=float(sum(before[names[i]]["pen_up_mm"] for i in idx)),
                 pen_up_unordered_mm=unordered)
        per_layer[name] = t
    if not use_pens and any(re.search(r"\d", layer.name) for layer in out_layers):
        placed.warnings.append("layer names with digits are renumbered by vpype and AxiDraw; "
                               "use pen layers (--pen-layers) to number them")
    settings = dict(placed.settings)
    settings["plot"] = {
        "simplify_mm": float(simplify_mm), "corner_deg": float(corner_deg),
        "min_length_mm": float(min_length_mm), "dedupe": bool(dedupe_segments),
        "optimize": bool(optimize), "merge": bool(merge), "dashes": bool(dashes),
        "pen_layers": bool(use_pens), "pens": {k: int(v) for k, v in pen_map.items()},
        "precision": int(precision),
    }
    stats = dict(placed.stats)
    stats["plot"] = {
        "units": "mm",
        "layers": per_layer,
        "total": _totals(per_layer),
        "duplicate_segments_removed": int(removed),
        "short_paths_dropped": int(n_short),
        "vertices_before_simplify": n_vertices_in,
        "vertices": int(sum(len(layer.paths.vertices) for layer in out_layers)),
    }
    return Drawing(camera=placed.camera, layers=out_layers, settings=settings, stats=stats,
                   warnings=list(placed.warnings), page=placed.page)


def _layer_travel(paths: Paths) -> dict[str, Any]:
    return {"paths": len(paths), "pen_down_mm": float(paths.length()), "pen_up_mm": pen_up_length(paths)}


def _totals(per_layer: dict[str, dict[str, Any]]) -> dict[str, Any]:
    keys = ("paths", "pen_down_mm", "pen_up_mm", "pen_up_input_mm", "pen_up_unordered_mm")
    out: dict[str, Any] = {}
    for k in keys:
        vals = [v[k] for v in per_layer.values() if k in v]
        if vals:
            out[k] = sum(vals)
    return out


def travel(drawing: "Drawing") -> dict[str, Any]:
    """Pen-down length, pen-up length and path count per polyline layer, in the drawing's unit
    (mm on a page, else px): ``{"units", "layers": {name: {...}}, "total": {...}}``. Pen-up is
    the travel between consecutive paths of a layer, as vpype counts it."""
    unit = "mm" if getattr(drawing, "page", None) is not None else "px"
    per = {}
    for layer in drawing.layers:
        if isinstance(layer.paths, Paths) and len(layer.paths):
            per[layer.name] = {"paths": len(layer.paths), f"pen_down_{unit}": float(layer.paths.length()),
                               f"pen_up_{unit}": pen_up_length(layer.paths)}
    total: dict[str, Any] = {}
    for k in ("paths", f"pen_down_{unit}", f"pen_up_{unit}"):
        total[k] = sum(v[k] for v in per.values())
    return {"units": unit, "layers": per, "total": total}


__all__ = ["prepare", "on_page", "travel", "dedupe", "simplify", "drop_short", "dash", "order_paths",
           "pen_up_length", "merge_touching", "assign_pens", "parse_pens", "parse_scale", "format_scale",
           "open_form", "from_open_form", "path_lengths", "page_transform", "hatch_at_scale",
           "scaled_tone_options"]
