"""Stroke geometry for line styles: variable-width outlines, tapers, dashes, sketchy strokes,
plotter passes and pen bands.

Everything works on :class:`lineart.core.polylines.Lines`, ragged polylines in *open form* (a
closed path repeats its first vertex at its end) with named per-vertex attributes that are
interpolated linearly where a vertex is inserted (widths, depths, distances along the original
chain); the cuts and dashes are in :mod:`lineart.core.polylines`. All lengths are in the
vertices' unit (image pixels in :mod:`lineart.style.apply`). No Python loop runs per path or per
segment: paths are cut, resampled and offset with flat numpy arrays, and outlines are built as
arrays of shapely polygons and unioned in one call.

The outline of a stroke whose width varies is the region swept by a disk of linearly varying
diameter along each segment (round joins and caps), or per-segment trapezoids plus join and cap
pieces (miter, bevel, butt, square). Either way the pieces are unioned, so the result is a
valid polygon (or several) without self-overlap at sharp turns. With round joins the distance
from any point of the centre line to the outline is exactly half the width there (the outline
follows the common tangents of consecutive disks); with the trapezoid construction the chord
across the stroke, perpendicular to the segment, is exactly the width.

The module is one concern, the geometry of a stroke (frames, offsets, sketchy strokes, outline
pieces and their union, plotter passes and bands), and its outline construction reads better
whole; the generic cuts and dashes it builds on are in :mod:`lineart.core.polylines`.
"""

from __future__ import annotations

import itertools
from typing import TYPE_CHECKING, Any

import numpy as np

from lineart.core.polylines import Lines, cut, insert_crossings, subdivide
from lineart.core.ragged import offsets as _offsets
from lineart.core.ragged import ranges as _ranges
from lineart.core.vectors import row_norm
from lineart.lines.cuts import from_near

if TYPE_CHECKING:  # pragma: no cover
    from lineart.core.camera import Camera
    from lineart.lines.visibility import Occluder, Pieces

#: Largest angle (radians) between arc vertices of outlines: chords stay within 0.5% of the
#: radius, so even the smallest disks (a taper's tip) keep their width within 1%.
MAX_ARC_STEP = np.pi / 16

# ------------------------------------------------------------------------------ normals


def vertex_frames(lines: Lines, miter_limit: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Per-vertex unit tangent (Q, 2) and offset normal (Q, 2). The normal of direction
    ``(tx, ty)`` is ``(-ty, tx)``: on screen (y down) that is to the right of the direction of
    travel. At an interior vertex it bisects the two segment normals and is scaled by
    1 / cos(half the turn), at most ``miter_limit``, so that offsetting by ``d * normal`` keeps
    distance ``d`` from both segments. Loops are treated cyclically; zero-length segments are
    skipped."""
    q = len(lines.xy)
    if q == 0:
        return np.zeros((0, 2)), np.zeros((0, 2))
    valid = lines.segment_starts()
    d = np.zeros((q, 2))
    d[:-1] = np.diff(lines.xy, axis=0)
    ln = np.linalg.norm(d, axis=1)
    has = valid & (ln > 0)
    u = np.zeros((q, 2))
    u[has] = d[has] / ln[has, None]
    ar = np.arange(q)
    pid = lines.path_ids()
    first = lines.offsets[:-1][pid]
    last = lines.offsets[1:][pid] - 1
    # outgoing: the first non-empty segment at or after the vertex, within its path
    nxt = np.where(has, ar, q)[::-1]
    nxt = np.minimum.accumulate(nxt)[::-1]
    out_ok = nxt < last
    # incoming: the last non-empty segment before the vertex, within its path
    prv = np.maximum.accumulate(np.where(has, ar, -1))
    prv = np.concatenate([[-1], prv[:-1]])
    in_ok = prv >= first
    out_dir = np.where(out_ok[:, None], u[np.minimum(nxt, q - 1)], 0.0)
    in_dir = np.where(in_ok[:, None], u[np.maximum(prv, 0)], 0.0)
    loops = np.flatnonzero(lines.closed & (np.diff(lines.offsets) > 1))
    if len(loops):  # a loop's first vertex continues from its last segment, and vice versa
        f, la = lines.offsets[:-1][loops], lines.offsets[1:][loops] - 1
        in_dir[f], in_ok[f] = in_dir[la], in_ok[la]
        out_dir[la], out_ok[la] = out_dir[f], out_ok[f]
    in_dir = np.where(in_ok[:, None], in_dir, out_dir)
    out_dir = np.where(out_ok[:, None], out_dir, in_dir)
    tangent = in_dir + out_dir
    tn = np.linalg.norm(tangent, axis=1)
    tangent = np.where(tn[:, None] > 1e-12, tangent / np.maximum(tn, 1e-300)[:, None], out_dir)
    normal = np.stack([-(in_dir[:, 1] + out_dir[:, 1]), in_dir[:, 0] + out_dir[:, 0]], axis=1)
    nn = np.linalg.norm(normal, axis=1)
    n_out = np.stack([-out_dir[:, 1], out_dir[:, 0]], axis=1)
    normal = np.where(nn[:, None] > 1e-12, normal / np.maximum(nn, 1e-300)[:, None], n_out)
    cos_half = np.clip(nn / 2.0, 1.0 / miter_limit, 1.0)
    return tangent, normal / cos_half[:, None]


def offset(lines: Lines, distance: np.ndarray | float, miter_limit: float = 2.0) -> Lines:
    """The paths moved sideways by ``distance`` (scalar or (Q,) per vertex; positive: along
    the normal of :func:`vertex_frames`, to the right of the direction of travel on screen)."""
    _, normal = vertex_frames(lines, miter_limit)
    dist = np.broadcast_to(np.asarray(distance, dtype=np.float64), (len(lines.xy),))
    return Lines(lines.xy + dist[:, None] * normal, lines.offsets, lines.closed, dict(lines.attrs))


# ------------------------------------------------------------------------------ sketchy strokes


def sketch(
    lines: Lines,
    *,
    strokes: int = 2,
    amplitude: float = 1.0,
    overshoot: float = 4.0,
    wavelength: float = 80.0,
    seed: int | np.random.SeedSequence = 0,
    extrapolate: tuple[str, ...] = (),
) -> Lines:
    """Every path drawn as ``strokes`` open strokes that wander sideways (a constant shift of
    up to ``amplitude``/4 plus two sine waves of about ``wavelength`` and ``wavelength``/3,
    together at most 0.8 ``amplitude``) and overshoot each end by 20-100% of ``overshoot`` (at
    most half the path's length) along the end tangent. Random draws come from
    ``numpy.random.default_rng(seed)`` in a fixed order, so the same seed gives the same
    strokes. Output: the ``strokes`` copies of
    path ``i`` are paths ``i * strokes ... i * strokes + strokes - 1``, all open; attributes are
    copied (and the ``extrapolate`` ones continued linearly into the overshoot)."""
    n = len(lines)
    if n == 0 or strokes < 1:
        return lines
    src = subdivide(lines, max(wavelength / 8.0, 1e-6))
    rng = np.random.default_rng(seed)
    params = rng.random((n, strokes, 9))
    s = src.arclength()
    _, normal = vertex_frames(src, miter_limit=1.5)
    counts = np.diff(src.offsets)
    # copy j of path i: its vertices in path order
    rep_path = np.repeat(np.arange(n), strokes)
    rep_stroke = np.tile(np.arange(strokes), n)
    rcounts = counts[rep_path]
    idx = _ranges(src.offsets[:-1][rep_path], rcounts)
    owner = np.repeat(np.arange(n * strokes), rcounts)
    p = params[rep_path, rep_stroke][owner]  # (R, 9) per output vertex
    ss = s[idx]
    lam1 = wavelength * (0.7 + 0.6 * p[:, 2])
    lam2 = wavelength / 3.0 * (0.7 + 0.6 * p[:, 5])
    disp = amplitude * (
        (p[:, 0] - 0.5) * 0.5
        + (0.3 + 0.3 * p[:, 1]) * np.sin(2 * np.pi * (ss / lam1 + p[:, 3]))
        + (0.1 + 0.1 * p[:, 4]) * np.sin(2 * np.pi * (ss / lam2 + p[:, 6]))
    )
    xy = src.xy[idx] + disp[:, None] * normal[idx]
    attrs = {k: v[idx] for k, v in src.attrs.items()}
    offs = _offsets(rcounts)
    # overshoot: one new vertex before the first and after the last of every copy
    f, la = offs[:-1], offs[1:] - 1
    ok = rcounts >= 2
    cap = 0.5 * src.lengths()[rep_path]  # a short chain overshoots by at most half its length
    e0 = np.minimum(overshoot * (0.2 + 0.8 * params[rep_path, rep_stroke, 7]), cap) * ok
    e1 = np.minimum(overshoot * (0.2 + 0.8 * params[rep_path, rep_stroke, 8]), cap) * ok
    d0 = xy[np.minimum(f + 1, len(xy) - 1)] - xy[f]
    d1 = xy[la] - xy[np.maximum(la - 1, 0)]
    l0 = np.linalg.norm(d0, axis=1)
    l1 = np.linalg.norm(d1, axis=1)
    u0 = np.where(l0[:, None] > 0, d0 / np.maximum(l0, 1e-300)[:, None], 0.0)
    u1 = np.where(l1[:, None] > 0, d1 / np.maximum(l1, 1e-300)[:, None], 0.0)
    head = xy[f] - e0[:, None] * u0
    tail = xy[la] + e1[:, None] * u1
    new_counts = rcounts + 2
    new_offs = _offsets(new_counts)
    out_xy = np.empty((int(new_offs[-1]), 2))
    body = _ranges(new_offs[:-1] + 1, rcounts)
    out_xy[body] = xy
    out_xy[new_offs[:-1]] = head
    out_xy[new_offs[1:] - 1] = tail
    out_attrs = {}
    for k, v in attrs.items():
        w = np.empty(len(out_xy))
        w[body] = v
        if k in extrapolate:
            g0 = np.where(l0 > 0, (v[np.minimum(f + 1, len(v) - 1)] - v[f]) / np.maximum(l0, 1e-300), 0.0)
            g1 = np.where(l1 > 0, (v[la] - v[np.maximum(la - 1, 0)]) / np.maximum(l1, 1e-300), 0.0)
            w[new_offs[:-1]] = v[f] - e0 * g0
            w[new_offs[1:] - 1] = v[la] + e1 * g1
        else:
            w[new_offs[:-1]] = v[f]
            w[new_offs[1:] - 1] = v[la]
        out_attrs[k] = w
    return Lines(out_xy, new_offs, np.zeros(n * strokes, dtype=bool), out_attrs)


# ------------------------------------------------------------------------------ outlines


def _arc_points(r_max: np.ndarray, tol: float) -> np.ndarray:
    """Points per half circle so that chords stay within ``tol`` of the arc: (S,) int64."""
    r = np.maximum(r_max, 1e-12)
    step = 2.0 * np.arccos(np.clip(1.0 - tol / r, -1.0, 1.0))
    step = np.clip(step, np.pi / 64, MAX_ARC_STEP)
    return np.ceil(np.pi / step).astype(np.int64) + 1


def _circles(c: np.ndarray, r: np.ndarray, tol: float) -> np.ndarray:
    """Polygons approximating circles (inscribed, vertices on the circle)."""
    import shapely

    if len(c) == 0:
        return np.zeros(0, dtype=object)
    k = _arc_points(r, tol) * 2 - 2
    out = np.empty(len(c), dtype=object)
    for kk in np.unique(k).tolist():
        sel = np.flatnonzero(k == kk)
        a = np.linspace(0.0, 2 * np.pi, kk, endpoint=False)
        ring = c[sel, None, :] + r[sel, None, None] * np.stack([np.cos(a), np.sin(a)], axis=-1)[None]
        out[sel] = shapely.polygons(ring)
    return out


def _hulls(
    c0: np.ndarray, c1: np.ndarray, r0: np.ndarray, r1: np.ndarray, tol: float, back: np.ndarray | None = None
) -> np.ndarray:
    """Convex hulls of the circle pairs (c0, r0), (c1, r1): the region a disk of linearly
    varying radius sweeps along each segment. (S,) shapely polygons. Where ``back`` (S,) is
    False the arc around circle 0 is left out (the polygon closes straight between the two
    tangent points): the previous segment's hull contains that whole disk."""
    import shapely

    if back is None:
        back = np.ones(len(c0), dtype=bool)
    d = c1 - c0
    length = np.linalg.norm(d, axis=1)
    base = np.arctan2(d[:, 1], d[:, 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        sa = np.where(length > 0, (r0 - r1) / np.maximum(length, 1e-300), np.sign(r0 - r1))
    inside1 = sa >= 1.0  # circle 1 lies within circle 0
    inside0 = sa <= -1.0  # circle 0 lies within circle 1
    back = back | inside1  # a hull that is circle 0 needs its arc
    half = np.pi / 2 - np.arcsin(np.clip(sa, -1.0, 1.0))  # tangent points at base +- half
    k = _arc_points(np.maximum(r0, r1), tol)
    out = np.empty(len(c0), dtype=object)
    for kk in np.unique(k).tolist():
        for full in (True, False):
            sel = np.flatnonzero((k == kk) & (back == full))
            if len(sel) == 0:
                continue
            s = np.linspace(0.0, 1.0, kk)
            s0 = s if full else np.array([0.0, 1.0])
            b, h = base[sel, None], half[sel, None]
            a1 = b + h * (1.0 - 2.0 * s)  # front arc on circle 1: +half -> -half through 0
            a0 = b - h - (2 * np.pi - 2 * h) * s0  # back arc on circle 0: -half -> +half through pi
            p1 = c1[sel, None, :] + r1[sel, None, None] * np.stack([np.cos(a1), np.sin(a1)], axis=-1)
            p0 = c0[sel, None, :] + r0[sel, None, None] * np.stack([np.cos(a0), np.sin(a0)], axis=-1)
            i1 = inside1[sel]
            p1[i1] = p0[i1, :1, :]  # the hull is circle 0 (swept fully by the back arc)
            i0 = inside0[sel]
            p0[i0] = p1[i0, -1:, :]  # the hull is circle 1
            out[sel] = shapely.polygons(np.concatenate([p1, p0], axis=1))
    return out


def outline(
    lines: Lines,
    width: np.ndarray,
    *,
    cap: str = "round",
    join: str = "round",
    miter_limit: float = 4.0,
    tol: float = 0.02,
) -> np.ndarray:
    """The filled outlines of strokes of per-vertex ``width`` (Q,) (full width, the vertices'
    unit; linear along each segment): (m,) array of shapely Polygons, each valid (no
    self-overlap, also at sharp turns), about one per path (paths of zero width are left out;
    a path whose outline had to be computed by union may give several). Outlines of different
    paths may overlap each other. ``cap``: ``round``, ``butt`` or ``square``; ``join``:
    ``round``, ``miter`` (bevelled beyond ``miter_limit``, as SVG's ``stroke-miterlimit``) or
    ``bevel``; ``tol``: largest distance of the polygonal arcs from true circles.

    Round joins and caps: the exact boundary of the swept disks, built directly per path from
    the common tangents of consecutive disks, arcs where the outline turns outwards and the
    tangents' crossing where it turns inwards; paths whose ring comes out invalid (a stroke
    folding over itself) and all other join/cap styles are the union of per-segment pieces."""
    import shapely

    r = 0.5 * np.maximum(np.asarray(width, dtype=np.float64), 0.0)
    lines = _drop_repeats(lines.with_attrs(_r=r))
    r = lines.attrs["_r"]
    out: list[np.ndarray] = []
    counts = np.diff(lines.offsets)
    pid = lines.path_ids()
    rmax = np.zeros(len(lines))
    np.maximum.at(rmax, pid, r)
    # single points get their cap shape (SVG draws a dot for a zero-length round-capped path)
    dots = np.flatnonzero((counts == 1) & (rmax > 0))
    if len(dots) and cap == "round":
        f = lines.offsets[:-1][dots]
        out.append(_circles(lines.xy[f], r[f], tol))
    rest = (counts >= 2) & (rmax > 0)
    if cap == "round" and join == "round" and rest.any():
        sub = lines.take_paths(rest)
        polys, bad = _round_outlines(sub, sub.attrs["_r"], tol)
        out.append(polys)
        rest = np.zeros(len(lines), dtype=bool)
        rest[np.flatnonzero((counts >= 2) & (rmax > 0))[bad]] = True
    if rest.any():
        sub = lines.take_paths(rest)
        geoms = _pieces(sub, sub.attrs["_r"], cap, join, miter_limit, tol)
        if len(geoms):
            u = shapely.union_all(geoms)
            parts = shapely.get_parts(u)
            out.append(parts[shapely.area(parts) > 0])
    if not out:
        return np.zeros(0, dtype=object)
    return np.concatenate(out)


def _drop_repeats(lines: Lines) -> Lines:
    """The paths without zero-length segments (a vertex equal to the one before it)."""
    if len(lines.xy) < 2:
        return lines
    same = np.zeros(len(lines.xy), dtype=bool)
    same[1:] = np.all(lines.xy[1:] == lines.xy[:-1], axis=1)
    same[lines.offsets[:-1][np.diff(lines.offsets) > 0]] = False
    if not same.any():
        return lines
    keep = ~same
    counts = np.bincount(lines.path_ids()[keep], minlength=len(lines))
    return Lines(
        lines.xy[keep], _offsets(counts), lines.closed & (counts >= 3), {k: v[keep] for k, v in lines.attrs.items()}
    )


def _wrap(a: np.ndarray) -> np.ndarray:
    """Angles wrapped into (-pi, pi]."""
    return np.pi - np.mod(np.pi - a, 2 * np.pi)


def _round_outlines(lines: Lines, r: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Outlines of round-joined, round-capped strokes (paths of >= 2 distinct vertices, radii
    ``r`` (Q,)), one polygon per path. Returns ``(polygons of the good paths, bad (n,) bool)``:
    bad paths (one disk inside the next, hairpin turns, tangents that do not cross within their
    segments, invalid rings) are for the caller to union."""
    import shapely

    n = len(lines)
    xy = lines.xy
    k = np.flatnonzero(lines.segment_starts())
    sp = lines.path_ids()[k]
    c0, c1, r0, r1 = xy[k], xy[k + 1], r[k], r[k + 1]
    d = c1 - c0
    ln = np.linalg.norm(d, axis=1)
    u = d / ln[:, None]
    nrm = np.stack([-u[:, 1], u[:, 0]], axis=1)
    sa = (r0 - r1) / ln
    bad = np.zeros(n, dtype=bool)
    bad[sp[np.abs(sa) >= 1.0 - 1e-9]] = True
    sa = np.clip(sa, -1.0, 1.0)
    ca = np.sqrt(1.0 - sa * sa)
    half = np.arctan2(ca, sa)  # tangent points at +-half from the segment's direction
    mp = sa[:, None] * u + ca[:, None] * nrm
    mm = sa[:, None] * u - ca[:, None] * nrm
    side_a = {+1: c0 + r0[:, None] * mp, -1: c0 + r0[:, None] * mm}  # tangent segment starts
    side_b = {+1: c1 + r1[:, None] * mp, -1: c1 + r1[:, None] * mm}  # ... and ends
    ang = {+1: np.arctan2(mp[:, 1], mp[:, 0]), -1: np.arctan2(mm[:, 1], mm[:, 0])}
    nseg = np.bincount(sp, minlength=n)
    seg_first = np.cumsum(nseg) - nseg
    seg_last = seg_first + nseg - 1
    closed = lines.closed
    # joins: consecutive segments of a path, and a loop's last and first
    same = sp[1:] == sp[:-1]
    ja = np.flatnonzero(same)
    jb = ja + 1
    loops = np.flatnonzero(closed & (nseg >= 2))
    ja = np.concatenate([ja, seg_last[loops]])
    jb = np.concatenate([jb, seg_first[loops]])
    jp = sp[ja]
    jpos = np.where(jb == seg_first[jp], nseg[jp], jb - seg_first[jp])  # 1 .. m (m: a loop's start)
    cv, rv = c1[ja], r1[ja]
    dot = (u[ja] * u[jb]).sum(1)
    bad[jp[dot < -0.98]] = True  # hairpins: leave them to the union
    step = 2.0 * np.arccos(np.clip(1.0 - tol / np.maximum(r, 1e-12), -1.0, 1.0))
    step = np.clip(step, np.pi / 64, MAX_ARC_STEP)
    vstep = step[k]  # at each segment's start vertex
    estep = step[k + 1]
    # blocks of ring points: (ring key, component, position, index within, points (P, 2), sign);
    # a ring is sorted by (key, component, sign * position, sign * index); an open path's ring
    # is its left side (component 0), end cap (1), right side walked backwards (2), start cap (3)
    blocks: list[tuple[Any, ...]] = []

    def points(ring: np.ndarray, comp: int, pos: np.ndarray, pts: np.ndarray, sign: int = 1) -> None:
        blocks.append((ring, np.full(len(ring), comp), pos, np.zeros(len(ring)), pts, sign))

    def arcs(
        ring: np.ndarray,
        comp: int,
        pos: np.ndarray,
        centre: np.ndarray,
        rad: np.ndarray,
        a0: np.ndarray,
        span: np.ndarray,
        stp: np.ndarray,
        inner_only: bool,
        sign: int = 1,
    ) -> None:
        cnt = np.maximum(np.ceil(np.abs(span) / stp).astype(np.int64) + 1, 2)
        owner = np.repeat(np.arange(len(ring)), cnt)
        j = _ranges(np.zeros(len(cnt), dtype=np.int64), cnt)
        t = j / (cnt[owner] - 1)
        keep = (j > 0) & (j < cnt[owner] - 1) if inner_only else np.ones(len(j), dtype=bool)
        owner, t, j = owner[keep], t[keep], j[keep]
        a = a0[owner] + span[owner] * t
        pts = centre[owner] + rad[owner, None] * np.stack([np.cos(a), np.sin(a)], axis=1)
        blocks.append((ring[owner], np.full(len(owner), comp), pos[owner], j.astype(np.float64), pts, sign))

    for side in (+1, -1):
        comp = 0 if side > 0 else 2
        ring = 2 * jp + np.where(closed[jp], (0 if side > 0 else 1), 0)
        sign = -1 if side < 0 else 1  # an open path's right side is walked backwards
        sign_j = np.where(closed[jp], 1, sign)
        delta = _wrap(ang[side][jb] - ang[side][ja])
        convex = delta * side <= 0  # left side turns clockwise (negative), right side the other way
        bad[jp[np.abs(delta) > 0.95 * np.pi]] = True
        # concave: the two tangent lines cross
        A, B = side_a[side], side_b[side]
        da, db = B[ja] - A[ja], B[jb] - A[jb]
        w = A[jb] - A[ja]
        den = da[:, 0] * db[:, 1] - da[:, 1] * db[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (w[:, 0] * db[:, 1] - w[:, 1] * db[:, 0]) / den
            tb = (w[:, 0] * da[:, 1] - w[:, 1] * da[:, 0]) / den
        cc = ~convex
        okx = np.isfinite(ta) & (ta >= -1e-9) & (ta <= 1 + 1e-9) & (tb >= -1e-9) & (tb <= 1 + 1e-9)
        bad[jp[cc & ~okx]] = True
        x = A[ja] + np.where(np.isfinite(ta), ta, 0.0)[:, None] * da
        for sg in (1, -1):
            m = cc & (sign_j == sg)
            if m.any():
                points(ring[m], comp, jpos[m], x[m], sg)
            m = convex & (sign_j == sg)
            if m.any():
                arcs(ring[m], comp, jpos[m], cv[m], rv[m], ang[side][ja][m], delta[m], estep[ja][m], False, sg)
    # open paths: the ends of the two sides and the caps
    op = np.flatnonzero(~closed)
    f, la = seg_first[op], seg_last[op]
    ring = 2 * op
    m_ = nseg[op]
    points(ring, 0, np.zeros(len(op)), side_a[+1][f])
    points(ring, 0, m_.astype(np.float64), side_b[+1][la])
    arcs(ring, 1, np.zeros(len(op)), c1[la], r1[la], ang[+1][la], -2.0 * half[la], estep[la], True)
    points(ring, 2, np.zeros(len(op)), side_a[-1][f], -1)
    points(ring, 2, m_.astype(np.float64), side_b[-1][la], -1)
    arcs(ring, 3, np.zeros(len(op)), c0[f], r0[f], ang[-1][f], -(2 * np.pi - 2.0 * half[f]), vstep[f], True)
    rk = np.concatenate([b[0] for b in blocks])
    comps = np.concatenate([b[1] for b in blocks])
    pos = np.concatenate([b[2] * b[5] for b in blocks])
    loc = np.concatenate([b[3] * b[5] for b in blocks])
    pts = np.concatenate([b[4] for b in blocks])
    order = np.lexsort((loc, pos, comps, rk))
    rk, pts = rk[order], pts[order]
    uniq, ring_index = np.unique(rk, return_inverse=True)
    rings = shapely.linearrings(pts, indices=ring_index)
    ring_path = uniq // 2
    polys = np.empty(n, dtype=object)
    single = np.flatnonzero(~closed[ring_path])
    polys[ring_path[single]] = shapely.polygons(rings[single])
    lp = np.flatnonzero(closed & (nseg >= 2))
    if len(lp):
        ra = rings[np.searchsorted(uniq, 2 * lp)]
        rb = rings[np.searchsorted(uniq, 2 * lp + 1)]
        aa = shapely.area(shapely.polygons(ra))
        ab = shapely.area(shapely.polygons(rb))
        shell = np.where(aa >= ab, ra, rb)
        hole = np.where(aa >= ab, rb, ra)
        polys[lp] = shapely.polygons(shell, holes=hole[:, None])
    bad |= closed & (nseg < 2)
    have = np.array([p is not None for p in polys], dtype=bool)
    bad |= ~have
    ok = np.flatnonzero(~bad)
    valid = shapely.is_valid(polys[ok])
    bad[ok[~valid]] = True
    return polys[~bad], bad


def _pieces(lines: Lines, r: np.ndarray, cap: str, join: str, miter_limit: float, tol: float) -> np.ndarray:
    """Per-segment pieces whose union is the outline: the swept-disk hull of every segment
    (round joins and caps), or trapezoids plus join and cap pieces. (G,) shapely polygons."""
    import shapely

    xy = lines.xy
    k = np.flatnonzero(lines.segment_starts())
    seg_len = np.linalg.norm(xy[k + 1] - xy[k], axis=1) if len(k) else np.zeros(0)
    pid = lines.path_ids()
    pieces: list[np.ndarray] = []
    live = (seg_len > 0) & ((r[k] > 0) | (r[k + 1] > 0)) if len(k) else np.zeros(0, dtype=bool)
    k, seg_len = k[live], seg_len[live]
    if cap == "round" and join == "round":
        # only the first segment of an open path needs the arc behind its start: every other
        # segment starts on a disk its predecessor's hull contains whole
        sp = pid[k]
        first_seg = np.ones(len(k), dtype=bool)
        first_seg[1:] = sp[1:] != sp[:-1]
        pieces.append(_hulls(xy[k], xy[k + 1], r[k], r[k + 1], tol, back=first_seg & ~lines.closed[sp]))
    else:
        u = (xy[k + 1] - xy[k]) / seg_len[:, None]
        n = np.stack([-u[:, 1], u[:, 0]], axis=1)
        p0, p1, ra, rb = xy[k], xy[k + 1], r[k, None], r[k + 1, None]
        quad = np.stack([p0 + ra * n, p1 + rb * n, p1 - rb * n, p0 - ra * n], axis=1)
        pieces.append(shapely.polygons(quad))
        # joins between consecutive live segments of a path (and around a loop's start)
        seg_path = pid[k]
        same = seg_path[1:] == seg_path[:-1]
        ia = np.flatnonzero(same)
        ib = ia + 1
        if lines.closed.any():
            firsts = np.flatnonzero(np.concatenate([[True], ~same]))
            lasts = np.concatenate([firsts[1:] - 1, [len(k) - 1]])
            loop = lines.closed[seg_path[firsts]] & (lasts > firsts)
            ia = np.concatenate([ia, lasts[loop]])
            ib = np.concatenate([ib, firsts[loop]])
        v = xy[k[ib]]
        rv = r[k[ib]]
        ua, ub, na, nb = u[ia], u[ib], n[ia], n[ib]
        cross = ua[:, 0] * ub[:, 1] - ua[:, 1] * ub[:, 0]
        dot = (ua * ub).sum(1)
        turn = (np.abs(cross) > 1e-12) | (dot < 0)
        v, rv, ua, ub, na, nb, cross, dot = (a[turn] for a in (v, rv, ua, ub, na, nb, cross, dot))
        side = np.where(cross > 0, -1.0, 1.0)[:, None]  # turning towards +n: the outer side is -n
        ea = v + side * rv[:, None] * na
        eb = v + side * rv[:, None] * nb
        if join == "round":
            pieces.append(_circles(v, rv, tol))
        else:
            ratio = 1.0 / np.sqrt(np.maximum((1.0 + dot) / 2.0, 1e-300))
            use_miter = (join == "miter") & (ratio <= miter_limit) & (1.0 + (na * nb).sum(1) > 1e-9)
            tri = np.stack([v, ea, eb], axis=1)
            good = rv > 0
            pieces.append(shapely.polygons(tri[good & ~use_miter]))
            mm = good & use_miter
            if mm.any():
                tip = v[mm] + side[mm] * rv[mm, None] * (na[mm] + nb[mm]) / (1.0 + (na[mm] * nb[mm]).sum(1))[:, None]
                pieces.append(shapely.polygons(np.stack([v[mm], ea[mm], tip, eb[mm]], axis=1)))
        # caps at the two ends of open paths
        if cap != "butt":
            seg_first = np.flatnonzero(np.concatenate([[True], ~same]))
            seg_last = np.concatenate([seg_first[1:] - 1, [len(k) - 1]])
            open_ = ~lines.closed[seg_path[seg_first]]
            s0, s1 = seg_first[open_], seg_last[open_]
            ends = np.concatenate([xy[k[s0]], xy[k[s1] + 1]])
            rr = np.concatenate([r[k[s0]], r[k[s1] + 1]])
            out_dir = np.concatenate([-u[s0], u[s1]])
            good = rr > 0
            if cap == "round":
                pieces.append(_circles(ends[good], rr[good], tol))
            else:  # square
                nn = np.stack([-out_dir[:, 1], out_dir[:, 0]], axis=1)
                e, q_, o_ = ends[good], (rr[good])[:, None], out_dir[good]
                nn = nn[good]
                sq = np.stack([e + q_ * nn, e + q_ * nn + q_ * o_, e - q_ * nn + q_ * o_, e - q_ * nn], axis=1)
                pieces.append(shapely.polygons(sq))
    if not any(len(p) for p in pieces):
        return np.zeros(0, dtype=object)
    return np.concatenate([p for p in pieces if len(p)])


# ------------------------------------------------------------------------------ plotters


def passes(
    lines: Lines,
    width: np.ndarray,
    pen: float,
    spacing: float | None = None,
    dead_band: float = 0.0,
    miter_limit: float = 2.0,
    end_inset: float | np.ndarray = 0.0,
) -> tuple[Lines, int]:
    """Parallel pen passes that fill strokes of per-vertex ``width`` (Q,) with a pen ``pen``
    wide: the centre line, plus pairs of passes on either side, pair ``k`` at distance
    ``min(k * spacing, (width - pen) / 2)`` where the stroke is wider than
    ``pen + 2 ((k - 1) spacing + dead_band)`` (so the outermost pass's edge follows the
    stroke's edge; ``dead_band`` keeps lines barely wider than the pen to fewer passes; the
    side passes stop ``end_inset`` short of an open path's ends: a length, or (n, 2) per path
    at its first and its last end).
    ``spacing`` defaults to ``pen``. Returns ``(passes, max_parallel)``: all passes as open
    (or, where a pair runs all around a loop, closed) paths, centre lines first, and the largest
    number of passes drawn side by side. :func:`serpentine` draws them as one path a stroke."""
    pieces = _pass_pieces(lines, width, pen, spacing, dead_band, miter_limit, end_inset)
    out = [lines] + [
        Lines(x.xy, x.offsets, x.closed, {a: v for a, v in x.attrs.items() if not a.startswith("_")})
        for _, _, plus, minus in pieces
        for x in (plus, minus)
    ]
    return Lines.concatenate(out), 1 + 2 * len({k for k, *_ in pieces})


def _pass_pieces(
    lines: Lines,
    width: np.ndarray,
    pen: float,
    spacing: float | None,
    dead_band: float,
    miter_limit: float,
    end_inset: float | np.ndarray = 0.0,
) -> list[tuple[int, Lines, Lines, Lines]]:
    """The pass pairs of :func:`passes`: ``(k, centre, plus, minus)`` per level ``k``, piece
    ``i`` of ``plus`` and of ``minus`` cut from the same stretch ``centre`` piece ``i`` of the
    centre line (attributes ``_c`` (path index) and ``_s`` (arc length along it) included)."""
    spacing = float(pen if spacing is None else spacing)
    if not (pen > 0 and spacing > 0):
        raise ValueError("pen width and pass spacing must be positive")
    w = np.asarray(width, dtype=np.float64)
    h = (w - pen) / 2.0
    if len(lines.xy) == 0:
        return []
    s = lines.arclength()
    pid = lines.path_ids()
    base = lines.with_attrs(_c=pid.astype(np.float64), _s=s, _h=h)
    inset = np.zeros((len(lines), 2)) + np.asarray(end_inset, dtype=np.float64)
    inset[lines.closed] = 0.0
    use_inset = bool(np.any(inset > 0))
    if use_inset:
        # how far each vertex lies inside the stretch between the insets (negative: outside)
        total = lines.lengths()
        for name, end in (("_ia", 0), ("_ib", 1)):
            bs, bp = base.attrs["_s"], base.path_ids()
            val = bs - inset[bp, 0] if end == 0 else total[bp] - bs - inset[bp, 1]
            base = insert_crossings(base.with_attrs(**{name: val}), val, [0.0])
    kmax = int(np.ceil(max(float(h.max()), 0.0) / spacing - 1e-9))
    out = []
    for k in range(1, kmax + 1):
        level = (k - 1) * spacing + dead_band
        ref = insert_crossings(base, base.attrs["_h"], [level])
        hh = ref.attrs["_h"]
        seg = ref.segment_starts()
        mid = np.zeros(len(hh))
        mid[:-1] = 0.5 * (hh[:-1] + hh[1:])
        keep = seg & (mid > level + 1e-12)
        if use_inset:
            for name in ("_ia", "_ib"):
                ee = ref.attrs[name]
                keep &= np.concatenate([0.5 * (ee[:-1] + ee[1:]), [0.0]]) > 0.0
        if not keep.any():
            break
        dist = np.minimum(k * spacing, np.maximum(hh, level))
        sides = [cut(offset(ref, sign * dist, miter_limit), keep) for sign in (1.0, -1.0)]
        out.append((k, cut(ref, keep), sides[0], sides[1]))
    return out


def serpentine(
    lines: Lines,
    width: np.ndarray,
    pen: float,
    spacing: float | None = None,
    dead_band: float = 0.0,
    miter_limit: float = 2.0,
    end_inset: float | np.ndarray = 0.0,
) -> tuple[Lines, int, int]:
    """The passes of :func:`passes`, each stroke drawn as one pen-down path: along the centre
    line, and where a pair of side passes begins, out to the first along it, across to the
    other and back along it to where it began, then on along the centre (the links lie within
    the stroke's width). Returns ``(paths (one per path of lines, no attributes), side passes,
    max_parallel)``."""
    pieces = _pass_pieces(lines, width, pen, spacing, dead_band, miter_limit, end_inset)
    bare = Lines(lines.xy, lines.offsets, lines.closed)
    if not pieces:
        return bare, 0, 1
    s = lines.arclength()
    xy, cs, ss, pri, lev, loc = (
        [lines.xy],
        [lines.path_ids()],
        [s],
        [np.zeros(len(s))],
        [np.zeros(len(s))],
        [np.arange(len(s), dtype=np.float64)],
    )
    n_side = 0
    for k, centre, plus, minus in pieces:
        n = len(plus)
        n_side += 2 * n
        cp, cm = np.diff(plus.offsets), np.diff(minus.offsets)
        first = plus.offsets[:-1]
        at = centre.xy[centre.offsets[:-1]]  # the centre point where the pair begins
        block = cp + cm + 2
        bo = np.concatenate([[0], np.cumsum(block)])
        v = np.empty((int(bo[-1]), 2))
        v[bo[:-1]] = at
        v[bo[1:] - 1] = at
        v[_ranges(bo[:-1] + 1, cp)] = plus.xy[_ranges(first, cp)]
        rev = np.repeat(minus.offsets[1:] - 1, cm) - _ranges(np.zeros(n, dtype=np.int64), cm)
        v[_ranges(bo[:-1] + 1 + cp, cm)] = minus.xy[rev]
        rep = np.repeat(np.arange(n), block)
        xy.append(v)
        cs.append(plus.attrs["_c"][first].astype(np.int64)[rep])
        ss.append(plus.attrs["_s"][first][rep])
        pri.append(np.ones(len(v)))
        lev.append(np.full(len(v), float(k)))
        loc.append(rep * 1e7 + _ranges(np.zeros(n, dtype=np.int64), block))
    c = np.concatenate(cs)
    order = np.lexsort((np.concatenate(loc), np.concatenate(lev), np.concatenate(pri), np.concatenate(ss), c))
    counts = np.bincount(c, minlength=len(lines))
    joined = Lines(np.concatenate(xy)[order], _offsets(counts), lines.closed.copy())
    return joined, n_side, 1 + 2 * len(pieces)


def bands(lines: Lines, width: np.ndarray, pens: list[float] | tuple[float, ...]) -> list[Lines]:
    """Split strokes of per-vertex ``width`` (Q,) by the pen nearest to the width: one
    :class:`Lines` per pen of ``pens`` (ascending), cut exactly where the width crosses the
    midpoint between two pen widths."""
    pens = sorted(float(p) for p in pens)
    w = np.asarray(width, dtype=np.float64)
    if len(pens) == 1:
        return [lines]
    mids = np.array([(a + b) / 2 for a, b in itertools.pairwise(pens)])
    ref = insert_crossings(lines.with_attrs(_w=w), w, mids)
    ww = ref.attrs["_w"]
    mid = np.zeros(len(ww))
    mid[:-1] = 0.5 * (ww[:-1] + ww[1:])
    band = np.searchsorted(mids, mid)
    seg = ref.segment_starts()
    out = []
    for b in range(len(pens)):
        piece = cut(ref, seg & (band == b))
        out.append(piece)
    return out


# ------------------------------------------------------------------------------ from the scene


def outer_pieces(
    camera: Camera, occluder: Occluder, strokes: Pieces, layers: tuple[int, ...] | None = None, probe_px: float = 1.0
) -> np.ndarray:
    """(N,) bool per piece of ``strokes``: visible pieces (of the given line layers, indices into
    :data:`lineart.lines.edges.LINE_LAYERS`; default all) on the outline of the object's image, with
    background beyond them: a ray through the image point ``probe_px`` pixels to one side of
    the piece's midpoint (either side) hits nothing. Two rays per piece, batched."""
    out = np.zeros(len(strokes), dtype=bool)
    vis = strokes.qi == 0
    if layers is not None:
        vis &= np.isin(strokes.layer, np.asarray(layers, dtype=strokes.layer.dtype))
    sel = np.flatnonzero(vis)
    if len(sel) == 0:
        return out
    px = strokes.px[sel]
    mid = ((px[:, 0] + px[:, 1]) + 0.0) / 2.0  # px.mean(axis=1) by columns (its sum starts at 0: no -0)
    d = px[:, 1] - px[:, 0]
    ln = row_norm(d)
    good = ln > 0
    nrm = np.zeros_like(d)
    nrm[good] = np.stack([-d[good, 1], d[good, 0]], axis=1) / ln[good, None]
    pts = np.concatenate([mid + probe_px * nrm, mid - probe_px * nrm])
    origins, dirs = camera.pixel_rays(pts)
    origins = from_near(occluder.mesh, camera, origins, dirs)  # clipped geometry is no object
    face, _ = occluder.intersect(origins, dirs, np.full(len(pts), np.inf))
    miss = face < 0
    m = len(sel)
    out[sel] = good & (miss[:m] | miss[m:])
    return out


__all__ = ["vertex_frames", "offset", "sketch", "outline", "passes", "bands", "outer_pieces", "MAX_ARC_STEP"]
