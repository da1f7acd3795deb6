"""Pen-up travel: the order, direction and (closed loops) start of the paths of a layer.

:func:`order_paths` minimises the travel between consecutive paths (vpype's pen-up length,
:func:`lineart.core.pathops.pen_up_length`): greedy nearest neighbour over a ``cKDTree``, then
2-opt and or-opt moves while they pay, then rotation of closed loops. Units are the paths'
(millimetres on a page).
"""

from __future__ import annotations

import math

import numpy as np

from lineart.core.paths import Paths
from lineart.core.ragged import offsets as _offsets
from lineart.core.ragged import ranges as _ranges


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
        block = self.seq[i : j + 1][::-1].copy()
        self.seq[i : j + 1] = block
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
            for i in idx.tolist() if kk > 1 else [int(idx)]:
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
    pts[0 : 2 * n : 2] = tour.ends[:, 0]
    pts[1 : 2 * n : 2] = tour.ends[:, 1]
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
                    ins = (
                        wg[ok] * np.linalg.norm(first - a_pt[ok], axis=1)
                        + np.where(has_b[ok], np.linalg.norm(b_pt[ok] - last, axis=1), 0.0)
                        - link[g + 1]
                    )
                    gain = rem[L][s_] - ins
                    good = gain > 1e-9
                    m = int(good.sum())
                    if m:
                        out.append(
                            (
                                tour.seq[s_[good]],
                                np.full(m, L),
                                anc[good],
                                np.full(m, after),
                                np.full(m, rev),
                                gain[good],
                            )
                        )
    if not out:
        return 0.0
    cols = [np.concatenate([o[i] for o in out]) for i in range(6)]
    order = np.argsort(-cols[5], kind="stable")
    return _apply_moves(tour, *(c[order].tolist() for c in cols[:5]))


def _apply_moves(
    tour: _Tour, first: list[int], length: list[int], anchor: list[int], after: list[bool], reverse: list[bool]
) -> float:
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
        run = seq[s : e + 1].tolist()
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
        cost = w_in * np.linalg.norm(vv - prev[rep], axis=1) + np.where(
            has_next[rep], np.linalg.norm(vv - nxt[rep], axis=1), 0.0
        )
        order = np.lexsort((cost, rep))
        firsts = np.concatenate([[True], rep[order][1:] != rep[order][:-1]])
        best = vid[order][firsts]
        tour.entry[q] = best
    return before - tour.cost()


def order_paths(
    paths: Paths,
    start: tuple[float, float] | np.ndarray = (0.0, 0.0),
    *,
    from_start: bool = False,
    improve: bool = True,
    max_rounds: int = 30,
    min_gain: float = 1e-3,
    neighbours: int = 8,
) -> Paths:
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


__all__ = ["order_paths"]
