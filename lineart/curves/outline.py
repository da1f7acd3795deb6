"""Outline heuristics where the smooth contours replace the mesh silhouettes: the mesh outline
kept where no smooth contour is near (fill runs), hand-over bridges and ticks.

Steps 4 and 5 of the curves' visibility (:mod:`lineart.curves.visibility` has steps 1-3):

4. *The mesh's outline where the smooth one is not.* On a coarse mesh the smooth surface's
   contour can lie behind the mesh (a thin fin whose ridge normals all face the viewer) or end
   before the mesh's outline does (past a cusp). The visible mesh silhouettes the smooth
   contours replace are kept where no visible smooth contour comes within
   :data:`FILL_COVER_PX` (the per-pixel reference's tolerance), in runs of at least
   :data:`FILL_MIN_PX` that are not mere overshoots of a contour's end nor double a longer
   one, and a smooth contour
   running alongside such a kept piece yields to it (no doubled lines).
5. *One outline.* Free ends of the outline facing each other across a hand-over gap (at most
   :data:`BRIDGE_PX`) are bridged, and runs shorter than :data:`TICK_PX` that end freely or
   touch nothing (ticks at junctions, specks of scanned surfaces) are dropped.

Silhouettes that are also creases (or material lines) keep that role: they are drawn in the
crease layer except where the sharp contour runs along them (drawn once, as contour).

Distances are image pixels.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from lineart.core.camera import Camera
from lineart.core.clipping import lam_from_image
from lineart.core.graph import components, pair_nodes
from lineart.core.tolerances import COVER_PX
from lineart.lines.edges import EdgeType

if TYPE_CHECKING:
    from lineart.lines.visibility import Pieces


#: A visible mesh silhouette farther than this (pixels) from every visible smooth contour is kept
#: (where the smooth surface's contour is hidden or ends before the mesh's outline does).
FILL_COVER_PX = COVER_PX
#: Mesh silhouettes are tested in sub-pieces of at most this many pixels.
FILL_STEP_PX = 1.0
#: Kept mesh-silhouette runs shorter than this (pixels) are dropped (zig-zag tips).
FILL_MIN_PX = 3.0
#: Kept runs shorter than this (pixels) that only prolong a visible smooth contour past its end
#: are dropped (the mesh's T-junction or cusp a few pixels off the smooth surface's).
FILL_OVERSHOOT_PX = 3.5
#: Kept runs lying within this (pixels) alongside a longer kept run over at least
#: :data:`FILL_DUPLICATE_SHARE` of their length are dropped (doubled mesh outlines).
FILL_DUPLICATE_PX = 1.0
FILL_DUPLICATE_SHARE = 0.8
#: Smooth contours running alongside a kept mesh silhouette within this (pixels) are dropped: the
#: mesh outline is the true one there, and two lines would double it.
FILL_YIELD_PX = 3.0
#: Free ends of visible outline pieces (smooth contours, kept and filled mesh silhouettes) closer
#: than this (pixels) are bridged: the gap a hand-over between the smooth contour and the mesh
#: outline leaves is at most the cover distance plus one sub-piece.
BRIDGE_PX = FILL_COVER_PX + FILL_STEP_PX
#: A bridge may turn away from the direction a piece ends in by at most this (degrees).
BRIDGE_TURN_DEG = 90.0


def _handover_bridges(strokes: Pieces, camera: Camera | None = None) -> Pieces:
    """Short straight pieces joining the free ends of the visible first-layer pieces of
    ``strokes`` (outline: smooth contours and the mesh silhouettes kept beside them) that are
    mutual nearest free ends within :data:`BRIDGE_PX` pixels, belong to different pieces and
    where the bridge turns less than :data:`BRIDGE_TURN_DEG` from both pieces' directions.

    Smooth contours hand over to the mesh's outline where the smooth surface's contour is hidden
    or ends (step 4 of the module docstring) a pixel or two off the mesh's outline, leaving free
    ends facing each other; a bridge makes one line of the two. Bridged ends keep their node
    ids, so :func:`lineart.lines.chains.join` chains through them exactly. With ``camera`` the bridged
    ends are first pulled back along their pieces by up to :data:`BRIDGE_EASE_PX` (a quarter of
    the piece at most; ``strokes`` is changed in place), so a sideways hand-over becomes a
    gentle diagonal instead of a step."""
    from scipy.spatial import cKDTree

    from lineart.lines.visibility import Pieces

    sel = np.flatnonzero((strokes.qi == 0) & (strokes.layer == 0))
    empty = strokes.select(np.zeros(len(strokes), dtype=bool))
    if len(sel) < 2:
        return empty
    node = strokes.nodes[sel].reshape(-1)
    _, inv, count = np.unique(node, return_inverse=True, return_counts=True)
    free = np.flatnonzero(count[inv] == 1)  # end slots (2 * row + end) of free ends
    if len(free) < 2:
        return empty
    pts = strokes.px[sel].reshape(-1, 2)[free]
    tree = cKDTree(pts)
    dist, nn = tree.query(pts, k=2, distance_upper_bound=BRIDGE_PX)
    other = np.where(np.isfinite(dist[:, 1]), nn[:, 1], -1)
    i = np.flatnonzero(other >= 0)
    j = other[i]
    ok = (other[j] == i) & (i < j) & ((free[i] >> 1) != (free[j] >> 1))
    i, j = i[ok], j[ok]
    if len(i) == 0:
        return empty
    # the direction each piece arrives in at its free end
    px = strokes.px[sel]
    row_i, end_i = free[i] >> 1, free[i] & 1
    row_j, end_j = free[j] >> 1, free[j] & 1
    arrive_i = px[row_i, end_i] - px[row_i, 1 - end_i]
    arrive_j = px[row_j, end_j] - px[row_j, 1 - end_j]
    cos_max = math.cos(math.radians(BRIDGE_TURN_DEG))
    # the two pieces go on in about the same direction (the gap itself may run sideways: a
    # hand-over steps from one line to the other, up to the cover distance apart)
    na, nb = np.linalg.norm(arrive_i, axis=1), np.linalg.norm(arrive_j, axis=1)
    # (a piece shorter than half a pixel tells no direction: a cusp or clip leaves such slivers)
    ok = (-(arrive_i * arrive_j).sum(axis=1) >= cos_max * na * nb) | (na < 0.5) | (nb < 0.5)
    i, j = i[ok], j[ok]
    ri, ei, rj, ej = sel[free[i] >> 1], free[i] & 1, sel[free[j] >> 1], free[j] & 1
    if camera is not None:
        # ease the step: both pieces give up a little of their end, the bridge runs diagonally
        _pull_back(camera, strokes, np.concatenate([ri, rj]), np.concatenate([ei, ej]), BRIDGE_EASE_PX)
    n = len(i)
    return Pieces(
        source=np.full(n, -1, dtype=np.int64),
        edge=np.full(n, -1, dtype=np.int64),
        types=np.full(n, int(EdgeType.SILHOUETTE), dtype=np.uint8),
        layer=np.zeros(n, dtype=np.int8),
        lam=np.tile(np.array([[0.0, 1.0]]), (n, 1)),
        world=np.stack([strokes.world[ri, ei], strokes.world[rj, ej]], axis=1),
        px=np.stack([strokes.px[ri, ei], strokes.px[rj, ej]], axis=1),
        qi=np.zeros(n, dtype=np.int16),
        nodes=np.stack([strokes.nodes[ri, ei], strokes.nodes[rj, ej]], axis=1),
    )


#: Visible outline runs shorter than this (pixels) with a free end (ticks off a junction, specks)
#: or without any junction (tiny loops) are dropped.
TICK_PX = BRIDGE_PX
#: Bridged ends move back along their pieces by up to this (pixels).
BRIDGE_EASE_PX = 2.0


def _pull_back(camera: Camera, strokes: Pieces, rows: np.ndarray, ends: np.ndarray, dist_px: float) -> None:
    """Move end ``ends`` (0 or 1) of pieces ``rows`` of ``strokes`` back along the piece by
    ``dist_px`` pixels, at most a quarter of the piece (in place; image, world and edge
    parameter stay consistent, perspective-correct)."""
    if len(rows) == 0:
        return
    p0, p1 = strokes.px[rows, 0], strokes.px[rows, 1]
    length = np.linalg.norm(p1 - p0, axis=1)
    step = np.minimum(dist_px, 0.25 * length) / np.maximum(length, 1e-300)
    mu = np.where(ends == 1, 1.0 - step, step)  # image parameter of the new end from end 0
    w0, w1 = strokes.world[rows, 0], strokes.world[rows, 1]
    z = camera.camera_coords(np.concatenate([w0, w1]))[:, 2]
    t = lam_from_image(mu, z[: len(rows)], z[len(rows) :], camera.perspective)
    lam = strokes.lam[rows]
    strokes.px[rows, ends] = p0 + mu[:, None] * (p1 - p0)
    strokes.world[rows, ends] = w0 + t[:, None] * (w1 - w0)
    strokes.lam[rows, ends] = lam[:, 0] + t * (lam[:, 1] - lam[:, 0])


def _ticks(strokes: Pieces, layer: int = 0, eligible: np.ndarray | None = None) -> np.ndarray:
    """(N,) bool: the visible pieces of ``strokes`` in ``layer`` that form ticks and specks: runs
    of pieces (between junctions and free ends) shorter than :data:`TICK_PX` pixels that end
    freely or touch no junction at all, made of ``eligible`` (N,) pieces only (default all).
    Hand-overs between smooth contours and the mesh outline, the ends of crease lines the contour
    takes over and the noise of scanned surfaces leave them; at the drawing's scale they are dots."""
    out = np.zeros(len(strokes), dtype=bool)
    sel = np.flatnonzero((strokes.qi == 0) & (strokes.layer == layer))
    if len(sel) == 0:
        return out
    nodes = strokes.nodes[sel]
    _, inv, count = np.unique(nodes.reshape(-1), return_inverse=True, return_counts=True)
    degree = count[inv].reshape(-1, 2)
    a, b = pair_nodes(nodes, degree != 2)
    run = components(len(sel), a, b)
    length = np.bincount(run, weights=np.linalg.norm(strokes.px[sel, 1] - strokes.px[sel, 0], axis=1))
    free = np.bincount(run, weights=(degree == 1).sum(axis=1))
    junction = np.bincount(run, weights=(degree >= 3).sum(axis=1))
    tick = (length < TICK_PX) & ((free > 0) | (junction == 0))
    if eligible is not None:
        tick &= np.bincount(run, weights=~eligible[sel], minlength=len(length)) == 0
    out[sel[tick[run]]] = True
    return out


def _subtract_edge_intervals(
    camera: Camera, strokes: Pieces, edge: np.ndarray, lam: np.ndarray, node_base: int
) -> Pieces:
    """``strokes`` (pieces of mesh edges) without the parameter intervals ``lam`` (M, 2) (from the
    edge's lower vertex, as :attr:`Pieces.lam`) of mesh edges ``edge`` (M,) (intervals of one
    edge do not overlap). Cut ends get fresh node ids from ``node_base`` on."""
    from lineart.lines.visibility import Pieces

    if len(strokes) == 0 or len(edge) == 0:
        return strokes
    order = np.lexsort((lam[:, 0], edge))
    edge, lam = edge[order], lam[order]
    uniq, first, count = np.unique(edge, return_index=True, return_counts=True)
    pos = np.minimum(np.searchsorted(uniq, strokes.edge), len(uniq) - 1)
    has = (strokes.edge >= 0) & (uniq[pos] == strokes.edge)
    k_max = int(count.max())
    n = len(strokes)
    # each stroke's intervals, padded with empty ones past the end
    iv = np.full((n, k_max, 2), 2.0)
    for j in range(k_max):
        ok = has & (count[pos] > j)
        iv[ok, j] = lam[first[pos[ok]] + j]
    lo = strokes.lam.min(axis=1)
    hi = strokes.lam.max(axis=1)
    # the k_max + 1 gaps between [lo, hi]'s start, the intervals and its end
    starts = np.concatenate([lo[:, None], np.maximum(lo[:, None], iv[:, :, 1])], axis=1)
    ends = np.concatenate([np.minimum(hi[:, None], iv[:, :, 0]), hi[:, None]], axis=1)
    keep = (ends - starts) > 1e-12 * np.maximum(1.0, hi - lo)[:, None]
    row, part = np.nonzero(keep)
    u, v = starts[row, part], ends[row, part]
    l0, l1 = strokes.lam[row, 0], strokes.lam[row, 1]
    span = np.where(l1 != l0, l1 - l0, 1.0)
    w0, w1 = strokes.world[row, 0], strokes.world[row, 1]
    wu = w0 + ((u - l0) / span)[:, None] * (w1 - w0)
    wv = w0 + ((v - l0) / span)[:, None] * (w1 - w0)
    nodes = strokes.nodes[row]
    fresh = node_base + 2 * np.arange(len(row))

    def node_at(t: np.ndarray, extra: int) -> np.ndarray:
        return np.where(t == l0, nodes[:, 0], np.where(t == l1, nodes[:, 1], fresh + extra))

    p0, p1 = strokes.px[row, 0], strokes.px[row, 1]

    def at(t: np.ndarray, w: np.ndarray) -> np.ndarray:  # the original end points where uncut
        p = camera.project(w)[0]
        return np.where((t == l0)[:, None], p0, np.where((t == l1)[:, None], p1, p))

    wu = np.where((u == l0)[:, None], w0, np.where((u == l1)[:, None], w1, wu))
    wv = np.where((v == l0)[:, None], w0, np.where((v == l1)[:, None], w1, wv))
    return Pieces(
        source=strokes.source[row],
        edge=strokes.edge[row],
        types=strokes.types[row],
        layer=strokes.layer[row],
        lam=np.stack([u, v], axis=1),
        world=np.stack([wu, wv], axis=1),
        px=np.stack([at(u, wu), at(v, wv)], axis=1),
        qi=strokes.qi[row],
        nodes=np.stack([node_at(u, 0), node_at(v, 1)], axis=1),
    )


def _split_keep(camera: Camera, strokes: Pieces, drop_fn: Callable[..., Any], node_base: int, step_px: float) -> Pieces:
    """Visible ``strokes`` cut into sub-pieces of at most ``step_px`` pixels, the sub-pieces whose
    image midpoints ``drop_fn`` ((N, 2) -> (N,) bool) marks removed, the kept runs of each
    stroke merged back. Cut ends get fresh node ids from ``node_base`` on."""
    from lineart.lines.visibility import Pieces

    vis = strokes.select(strokes.qi == 0)
    if len(vis) == 0:
        return vis
    length = np.linalg.norm(vis.px[:, 1] - vis.px[:, 0], axis=1)
    nsub = np.maximum(1, np.ceil(length / step_px)).astype(np.int64)
    owner = np.repeat(np.arange(len(vis)), nsub)
    k = np.arange(nsub.sum()) - np.repeat(np.cumsum(nsub) - nsub, nsub)
    mu0, mu1 = k / nsub[owner], (k + 1) / nsub[owner]
    mid = vis.px[owner, 0] + (0.5 * (mu0 + mu1))[:, None] * (vis.px[owner, 1] - vis.px[owner, 0])
    keep = ~drop_fn(mid)
    brk = np.ones(len(owner), dtype=bool)
    brk[1:] = (owner[1:] != owner[:-1]) | (keep[1:] != keep[:-1])
    first = np.flatnonzero(brk)
    last = np.append(first[1:], len(owner)) - 1
    run_keep = keep[first]
    first, last = first[run_keep], last[run_keep]
    ro = owner[first]
    r0, r1 = mu0[first], mu1[last]
    z = camera.camera_coords(vis.world.reshape(-1, 3))[:, 2].reshape(-1, 2)
    t0 = lam_from_image(r0, z[ro, 0], z[ro, 1], camera.perspective)
    t1 = lam_from_image(r1, z[ro, 0], z[ro, 1], camera.perspective)
    w0, w1 = vis.world[ro, 0], vis.world[ro, 1]
    p0, p1 = vis.px[ro, 0], vis.px[ro, 1]
    nodes = vis.nodes[ro].copy()
    nodes[r0 > 0, 0] = node_base + 2 * np.flatnonzero(r0 > 0)
    nodes[r1 < 1, 1] = node_base + 2 * np.flatnonzero(r1 < 1) + 1
    lam = vis.lam[ro]
    return Pieces(
        source=vis.source[ro],
        edge=vis.edge[ro],
        types=vis.types[ro],
        layer=vis.layer[ro],
        lam=np.stack([lam[:, 0] + t0 * (lam[:, 1] - lam[:, 0]), lam[:, 0] + t1 * (lam[:, 1] - lam[:, 0])], axis=1),
        world=np.stack([w0 + t0[:, None] * (w1 - w0), w0 + t1[:, None] * (w1 - w0)], axis=1),
        px=np.stack([p0 + r0[:, None] * (p1 - p0), p0 + r1[:, None] * (p1 - p0)], axis=1),
        qi=np.zeros(len(ro), dtype=np.int16),
        nodes=nodes,
    )


def _within(points: np.ndarray, segs: np.ndarray, dist: float) -> np.ndarray:
    """(N,) bool: image ``points`` (N, 2) within ``dist`` pixels of some of ``segs`` (M, 2, 2)."""
    import shapely

    out = np.zeros(len(points), dtype=bool)
    if len(segs) == 0 or len(points) == 0:
        return out
    tree = shapely.STRtree(shapely.linestrings(segs))
    q, _ = tree.query(shapely.points(points), predicate="dwithin", distance=dist)
    out[q] = True
    return out


def _alongside(points: np.ndarray, segs: np.ndarray, dist: float) -> np.ndarray:
    """(N,) bool: image ``points`` (N, 2) whose foot on some of ``segs`` (M, 2, 2) falls strictly
    inside it, at most ``dist`` pixels away (a line running alongside, not one ending nearby)."""
    import shapely

    out = np.zeros(len(points), dtype=bool)
    if len(segs) == 0 or len(points) == 0:
        return out
    tree = shapely.STRtree(shapely.linestrings(segs))
    q, t = tree.query(shapely.points(points), predicate="dwithin", distance=dist)
    a, b = segs[t, 0], segs[t, 1]
    d = b - a
    dd = np.maximum((d * d).sum(axis=1), 1e-300)
    u = ((points[q] - a) * d).sum(axis=1) / dd
    inside = (u > 0) & (u < 1)
    out[q[inside]] = True
    return out


def _gap_fill(camera: Camera, mesh_strokes: Pieces, contour: Pieces, node_base: int) -> Pieces:
    """The parts of the visible ``mesh_strokes`` (replaced mesh silhouettes) that no visible smooth
    ``contour`` piece comes near: sub-pieces of at most :data:`FILL_STEP_PX` whose midpoints are
    farther than :data:`FILL_COVER_PX` from every visible contour piece, runs (chained through
    shared nodes) shorter than :data:`FILL_MIN_PX` or doubling a longer run dropped."""
    cpx = contour.px[contour.qi == 0]
    out = _split_keep(camera, mesh_strokes, lambda m: _within(m, cpx, FILL_COVER_PX), node_base, FILL_STEP_PX)
    n = len(out)
    if n == 0:
        return out
    a, b = pair_nodes(out.nodes, np.zeros((n, 2), dtype=bool))
    comp = components(n, a, b)
    run_len = np.bincount(comp, weights=np.linalg.norm(out.px[:, 1] - out.px[:, 0], axis=1))
    keep = run_len >= FILL_MIN_PX
    # a short run that only prolongs a visible contour past its end (the mesh's T-junction or
    # cusp a few pixels off the smooth one) is an overshoot
    vis = contour.qi == 0
    vn = contour.nodes[vis].reshape(-1)
    ids, count = np.unique(vn, return_counts=True)
    ends = contour.px[vis].reshape(-1, 2)[np.flatnonzero(np.isin(vn, ids[count == 1]))]
    if len(ends) and FILL_OVERSHOOT_PX > 0:
        near = (
            _within(out.px.reshape(-1, 2), np.stack([ends, ends], axis=1), FILL_COVER_PX + 1.0)
            .reshape(-1, 2)
            .any(axis=1)
        )
        touches = np.zeros(len(run_len), dtype=bool)
        np.logical_or.at(touches, comp, near)
        keep &= ~(touches & (run_len < FILL_OVERSHOOT_PX))
    # two mesh edges whose images nearly coincide (the two sides of a thin fin) give doubled
    # runs: a run lying alongside a longer kept one over most of its length is dropped
    idx = np.flatnonzero(keep[comp])
    if len(idx) > 1:
        import shapely

        seg = out.px[idx]
        mid = 0.5 * (seg[:, 0] + seg[:, 1])
        tree = shapely.STRtree(shapely.linestrings(seg))
        q, t = tree.query(shapely.points(mid), predicate="dwithin", distance=FILL_DUPLICATE_PX)
        other = comp[idx[q]] != comp[idx[t]]
        longer = (run_len[comp[idx[t]]] > run_len[comp[idx[q]]]) | (
            (run_len[comp[idx[t]]] == run_len[comp[idx[q]]]) & (comp[idx[t]] < comp[idx[q]])
        )
        d = seg[t, 1] - seg[t, 0]
        u = ((mid[q] - seg[t, 0]) * d).sum(axis=1) / np.maximum((d * d).sum(axis=1), 1e-300)
        doubled = np.zeros(len(idx), dtype=bool)
        doubled[q[other & longer & (u > 0) & (u < 1)]] = True
        piece_len = np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)
        share = np.bincount(comp[idx], weights=piece_len * doubled, minlength=len(run_len))
        keep &= share < FILL_DUPLICATE_SHARE * run_len
    return out.select(keep[comp])


__all__ = ["FILL_COVER_PX", "BRIDGE_PX", "TICK_PX"]
