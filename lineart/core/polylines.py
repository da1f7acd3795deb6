"""Ragged polylines in open form with per-vertex attributes, and their exact cuts.

:class:`Lines` is the working form of :class:`~lineart.core.paths.Paths` for operations that
insert vertices: a closed path repeats its first vertex at its end, and named per-vertex
attributes (widths, depths, distances along the original chain) are interpolated linearly
where a vertex is inserted. :func:`insert`, :func:`insert_at` and :func:`insert_crossings` add
vertices, :func:`subdivide` resamples, :func:`cut` keeps runs of segments and :func:`dash` cuts
real dashes along the arc length. Lengths are in the vertices' unit (pixels or mm); everything
is vectorised over the flat vertex array (no loop per path or segment).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from lineart.core.paths import Paths
from lineart.core.ragged import offsets as _offsets
from lineart.core.ragged import ranges as _ranges

#: Parameter distance below which an inserted point counts as lying on a vertex.
_T_EPS = 1e-9


@dataclass(frozen=True)
class Lines:
    """Ragged polylines in open form with per-vertex attributes.

    * ``xy`` (Q, 2) float64 vertices; path ``i`` is ``xy[offsets[i]:offsets[i+1]]``;
    * ``offsets`` (n + 1,) int64;
    * ``closed`` (n,) bool: the path is a loop and its last vertex repeats its first;
    * ``attrs``: name -> (Q,) float64 per-vertex values.
    """

    xy: np.ndarray
    offsets: np.ndarray
    closed: np.ndarray
    attrs: dict[str, np.ndarray] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.offsets) - 1

    @staticmethod
    def empty(names: tuple[str, ...] = ()) -> Lines:
        return Lines(
            np.zeros((0, 2)), np.zeros(1, dtype=np.int64), np.zeros(0, dtype=bool), {k: np.zeros(0) for k in names}
        )

    @staticmethod
    def from_paths(paths: Paths, attrs: dict[str, np.ndarray] | None = None) -> Lines:
        """Open form of ``paths``; ``attrs`` (P,) per vertex of ``paths`` (repeated where a
        closed path repeats its first vertex)."""
        closed = paths.closed & (np.diff(paths.offsets) > 0)
        idx, offsets = paths.open_index()
        out = {k: np.asarray(v, dtype=np.float64)[idx] for k, v in (attrs or {}).items()}
        return Lines(np.asarray(paths.vertices, dtype=np.float64)[idx], offsets, closed.copy(), out)

    def to_paths(self, attrs: tuple[str, ...] = ()) -> Paths:
        """Back to :class:`~lineart.core.paths.Paths` (closed paths drop their repeated vertex),
        with the attributes named in ``attrs``."""
        keep = np.ones(len(self.xy), dtype=bool)
        keep[self.offsets[1:][self.closed] - 1] = False
        counts = np.diff(self.offsets) - self.closed
        return Paths(
            np.ascontiguousarray(self.xy[keep]),
            _offsets(counts),
            self.closed.copy(),
            {k: self.attrs[k][keep] for k in attrs},
        )

    def path_ids(self) -> np.ndarray:
        """(Q,) path index of every vertex."""
        return np.repeat(np.arange(len(self), dtype=np.int64), np.diff(self.offsets))

    def segment_starts(self) -> np.ndarray:
        """(Q,) bool: vertex ``k`` starts a segment (it is not the last vertex of its path)."""
        valid = np.ones(len(self.xy), dtype=bool)
        nonempty = np.diff(self.offsets) > 0
        valid[self.offsets[1:][nonempty] - 1] = False
        return valid

    def segment_lengths(self) -> np.ndarray:
        """(Q,) length of the segment starting at each vertex (0 at the last vertex of a path)."""
        seg = np.zeros(len(self.xy))
        if len(self.xy) > 1:
            seg[:-1] = np.linalg.norm(np.diff(self.xy, axis=0), axis=1)
        seg[~self.segment_starts()] = 0.0
        return seg

    def arclength(self) -> np.ndarray:
        """(Q,) distance of every vertex from the start of its path, along the path."""
        seg = self.segment_lengths()
        cum = np.concatenate([[0.0], np.cumsum(seg)[:-1]]) if len(seg) else seg
        starts = self.offsets[:-1][np.diff(self.offsets) > 0]
        base = np.repeat(cum[starts], np.diff(self.offsets)[np.diff(self.offsets) > 0])
        return cum - base

    def lengths(self) -> np.ndarray:
        """(n,) length of every path."""
        s = self.arclength()
        counts = np.diff(self.offsets)
        out = np.zeros(len(self))
        ne = counts > 0
        out[ne] = s[self.offsets[1:][ne] - 1]
        return out

    def with_attrs(self, **attrs: np.ndarray) -> Lines:
        new = dict(self.attrs)
        new.update({k: np.asarray(v, dtype=np.float64) for k, v in attrs.items()})
        return Lines(self.xy, self.offsets, self.closed, new)

    def take_paths(self, mask: np.ndarray) -> Lines:
        """The paths where ``mask`` (n,) is true."""
        counts = np.diff(self.offsets)[mask]
        idx = _ranges(self.offsets[:-1][mask], counts)
        return Lines(
            self.xy[idx], _offsets(counts), self.closed[mask].copy(), {k: v[idx] for k, v in self.attrs.items()}
        )

    @staticmethod
    def concatenate(items: list[Lines]) -> Lines:
        items = [x for x in items if len(x)]
        if not items:
            return Lines.empty()
        names = set(items[0].attrs)
        for x in items[1:]:
            names &= set(x.attrs)
        counts = np.concatenate([np.diff(x.offsets) for x in items])
        return Lines(
            np.concatenate([x.xy for x in items]),
            _offsets(counts),
            np.concatenate([x.closed for x in items]),
            {k: np.concatenate([x.attrs[k] for x in items]) for k in sorted(names)},
        )


def insert(lines: Lines, seg: np.ndarray, t: np.ndarray) -> Lines:
    """Insert points on segments: ``seg`` (M,) the vertex index starting the segment, ``t``
    (M,) the parameter along it in (0, 1). Points on a vertex (t within 1e-9 of 0 or 1),
    on no segment, or repeated are ignored. Attributes are interpolated linearly."""
    seg = np.asarray(seg, dtype=np.int64)
    t = np.asarray(t, dtype=np.float64)
    valid = lines.segment_starts()
    ok = (seg >= 0) & (seg < len(lines.xy))
    ok[ok] &= valid[seg[ok]]
    ok &= (t > _T_EPS) & (t < 1.0 - _T_EPS)
    seg, t = seg[ok], t[ok]
    if len(seg) == 0:
        return lines
    key = np.unique(np.stack([seg.astype(np.float64), t], axis=1), axis=0)
    seg, t = key[:, 0].astype(np.int64), key[:, 1]
    q = len(lines.xy)
    k_all = np.concatenate([np.arange(q, dtype=np.int64), seg])
    t_all = np.concatenate([np.zeros(q), t])
    order = np.lexsort((t_all, k_all))

    def lerp(v: np.ndarray) -> np.ndarray:
        a, b = v[seg], v[seg + 1]
        tt = t.reshape((-1,) + (1,) * (v.ndim - 1))
        return np.concatenate([v, a + tt * (b - a)])[order]

    pid = lines.path_ids()
    counts = np.diff(lines.offsets) + np.bincount(pid[seg], minlength=len(lines))
    return Lines(lerp(lines.xy), _offsets(counts), lines.closed.copy(), {k: lerp(v) for k, v in lines.attrs.items()})


def insert_at(lines: Lines, path: np.ndarray, s: np.ndarray) -> Lines:
    """Insert points at arc lengths ``s`` (M,) from the start of paths ``path`` (M,)."""
    path = np.asarray(path, dtype=np.int64)
    s = np.asarray(s, dtype=np.float64)
    if len(path) == 0 or len(lines.xy) == 0:
        return lines
    seg_len = lines.segment_lengths()
    cum = np.concatenate([[0.0], np.cumsum(seg_len)[:-1]])  # monotone over the whole array
    first = lines.offsets[:-1][path]
    last = lines.offsets[1:][path] - 1
    ok = last > first
    path, s, first, last = path[ok], s[ok], first[ok], last[ok]
    g = cum[first] + s
    k = np.searchsorted(cum, g, side="right") - 1
    k = np.clip(k, first, last - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(seg_len[k] > 0, (g - cum[k]) / seg_len[k], 0.0)
    return insert(lines, k, t)


def insert_crossings(lines: Lines, values: np.ndarray, levels: np.ndarray | Sequence[float]) -> Lines:
    """Insert the points where the per-vertex ``values`` (Q,), linear along each segment,
    cross any of ``levels``."""
    values = np.asarray(values, dtype=np.float64)
    valid = np.flatnonzero(lines.segment_starts())
    if len(valid) == 0:
        return lines
    a, b = values[valid], values[valid + 1]
    segs, ts = [], []
    for lev in np.unique(np.asarray(levels, dtype=np.float64)):
        cross = ((a < lev) & (b > lev)) | ((a > lev) & (b < lev))
        if cross.any():
            segs.append(valid[cross])
            ts.append((lev - a[cross]) / (b[cross] - a[cross]))
    if not segs:
        return lines
    return insert(lines, np.concatenate(segs), np.concatenate(ts))


def subdivide(lines: Lines, max_len: float | None = None, parts: np.ndarray | None = None) -> Lines:
    """Split every segment longer than ``max_len`` into equal parts no longer than it, or
    segment ``k`` into ``parts[k]`` (Q,) equal parts."""
    if len(lines.xy) < 2:
        return lines
    if parts is None:
        if not (max_len is not None and max_len > 0):
            return lines
        seg_len = lines.segment_lengths()
        parts = np.ceil(seg_len / max_len - 1e-9).astype(np.int64)
    parts = np.where(lines.segment_starts(), np.asarray(parts, dtype=np.int64), 1)
    long = np.flatnonzero(parts > 1)
    if len(long) == 0:
        return lines
    n_new = parts[long] - 1
    seg = np.repeat(long, n_new)
    j = _ranges(np.ones(len(long), dtype=np.int64), n_new)
    return insert(lines, seg, j / np.repeat(parts[long], n_new))


def cut(lines: Lines, keep: np.ndarray) -> Lines:
    """Keep the segments with ``keep[k]`` (segment k starts at vertex k): each run of kept
    segments becomes an open path. A loop keeps all its segments to stay closed; otherwise the
    run through its start vertex (kept at both ends) becomes one path."""
    n = len(lines)
    valid = lines.segment_starts()
    keep = np.asarray(keep, dtype=bool) & valid
    if not keep.any():
        return Lines.empty(tuple(lines.attrs))
    pid = lines.path_ids()
    counts = np.diff(lines.offsets)
    nseg = np.maximum(counts - 1, 0)
    nkept = np.bincount(pid[keep], minlength=n)
    full = (nkept == nseg) & (nseg > 0)
    prev = np.concatenate([[False], keep[:-1]])
    nxt = np.concatenate([keep[1:], [False]])
    s = np.flatnonzero(keep & ~prev)
    e = np.flatnonzero(keep & ~nxt)
    run_path = pid[s]
    first = lines.offsets[:-1]
    last_seg = lines.offsets[1:] - 2
    wrap = lines.closed & ~full & (nseg > 0)
    wrap[wrap] &= keep[first[wrap]] & keep[last_seg[wrap]]
    is_a = wrap[run_path] & (s == first[run_path])  # the run leaving the start vertex
    is_b = wrap[run_path] & (e == last_seg[run_path])  # the run arriving at it
    # the arriving run is prepended to the leaving one (their common vertex once)
    b_of_path = np.full(n, -1, dtype=np.int64)
    b_of_path[run_path[is_b]] = np.flatnonzero(is_b)
    s1 = s.copy()
    c1 = e - s + 2
    s2 = np.zeros(len(s), dtype=np.int64)
    c2 = np.zeros(len(s), dtype=np.int64)
    ia = np.flatnonzero(is_a)
    ib = b_of_path[run_path[ia]]
    s1[ia], c1[ia] = s[ib], e[ib] - s[ib] + 2
    s2[ia], c2[ia] = s[ia] + 1, e[ia] - s[ia] + 1
    out = ~is_b
    s1, c1, s2, c2 = s1[out], c1[out], s2[out], c2[out]
    idx = _ranges(np.stack([s1, s2], axis=1).ravel(), np.stack([c1, c2], axis=1).ravel())
    closed = (lines.closed & full)[run_path[out]]
    return Lines(lines.xy[idx], _offsets(c1 + c2), closed, {k: v[idx] for k, v in lines.attrs.items()})


def dash(lines: Lines, pattern: tuple[float, ...] | list[float], offset: float = 0.0) -> Lines:
    """Cut every path into real dashes along its arc length: ``pattern`` alternates drawn and
    skipped lengths (an odd-length pattern repeats twice, as ``stroke-dasharray`` does) and
    starts ``offset`` into the pattern at each path's first vertex. Dashes are exact pieces of
    the path; a dash running through a loop's start vertex stays one piece."""
    pat = [float(x) for x in pattern]
    if len(pat) % 2:
        pat = pat * 2
    if not pat or any(x < 0 for x in pat) or sum(pat) <= 0 or len(lines) == 0:
        return lines
    if all(pat[i] == 0 for i in range(1, len(pat), 2)):  # no gaps
        return lines
    period = float(sum(pat))
    bounds = np.concatenate([[0.0], np.cumsum(pat)])[:-1]  # (m,) phase where each part starts
    o = float(offset) % period
    length = lines.lengths()
    k0 = np.zeros(len(lines), dtype=np.int64)
    k1 = np.floor((length + o) / period).astype(np.int64)
    m = len(bounds)
    reps = k1 - k0 + 1
    path = np.repeat(np.arange(len(lines)), reps * m)
    k = np.repeat(_ranges(k0, reps), m)
    j = np.tile(np.arange(m), int(reps.sum()))
    pos = k * period + bounds[j] - o
    inside = (pos > 0) & (pos < length[path])
    cutl = insert_at(lines, path[inside], pos[inside])
    seg = cutl.segment_lengths()
    s = cutl.arclength()
    phase = np.mod(s + 0.5 * seg + o, period)
    part = np.searchsorted(bounds, phase, side="right") - 1
    return cut(cutl, (part % 2) == 0)


__all__ = ["Lines", "insert", "insert_at", "insert_crossings", "subdivide", "cut", "dash"]
