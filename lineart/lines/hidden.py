"""The hidden layer: which hidden pieces are drawn, and "visible wins".

Drafting convention (and any plotter) wants a hidden line that coincides in the image with a
visible line left out: the solid line is drawn, no dashed stroke over it. Two functions over
arrays, used by :func:`lineart.api.build_layers` and :meth:`lineart.Renderer.render`:

* :func:`hidden_mask` -- the pieces of the hidden layer: hidden (QI >= 1, at most ``max_qi``)
  pieces of a geometric type. Folds and bevels are perceptual types (what the *image* shows at a
  grazing angle or below a pixel, decided for visible lines); hidden, they are not lines of the
  object, so a piece that is only a fold or a bevel is left out.
* :func:`visible_wins` -- cut every hidden polyline into sub-segments of at most
  :data:`STEP_PX` pixels and drop those whose midpoint lies within ``tol_px`` pixels of a visible
  line of the same drawing (shapely STR-tree, ``dwithin``); what is left is re-joined into
  polylines. It works in image pixels, before any page transform, so pixel and page output
  agree.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from lineart.core.paths import SEGMENT_ATTRS, Paths
from lineart.core.ragged import offsets as make_offsets
from lineart.lines.edges import EdgeType

#: Hidden polylines are tested in sub-segments of at most this many pixels.
STEP_PX = 0.5
#: Hidden ink within this distance (pixels) of a visible line is not drawn.
VISIBLE_WINS_PX = 1.5
#: Types that make a hidden piece a line of the object (folds and bevels alone do not; a
#: junction of 3+ faces does, whatever the wedge the eye looks into).
GEOMETRIC_TYPES = int(
    EdgeType.SILHOUETTE
    | EdgeType.BORDER
    | EdgeType.CREASE
    | EdgeType.MATERIAL
    | EdgeType.INTERSECTION
    | EdgeType.NON_MANIFOLD
)


def hidden_mask(qi: np.ndarray, types: np.ndarray, max_qi: int | None = None) -> np.ndarray:
    """(N,) bool: pieces (``qi`` (N,) quantitative invisibility, ``types`` (N,) EdgeType masks)
    drawn in the hidden layer: ``qi >= 1``, ``qi <= max_qi`` when ``max_qi`` is positive, and of
    at least one geometric type (see module docstring)."""
    qi = np.asarray(qi)
    sel = qi >= 1
    if max_qi is not None and max_qi > 0:
        sel &= qi <= max_qi
    return sel & ((np.asarray(types).astype(np.int64) & GEOMETRIC_TYPES) != 0)


def _segments(paths: Paths) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Straight segments of ``paths``: ``(seg (S, 2, 2) pixels, path index (S,), ends (S, 2)
    vertex indices)`` in drawing order (closed paths end with their closing segment)."""
    idx, offsets = paths.open_index()
    if len(idx) == 0:
        return np.zeros((0, 2, 2)), np.zeros(0, dtype=np.int64), np.zeros((0, 2), dtype=np.int64)
    v = paths.vertices[idx]
    owner = np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))
    valid = np.ones(len(v), dtype=bool)
    valid[offsets[1:] - 1] = False  # a path's last vertex starts no segment
    a = np.flatnonzero(valid)
    return np.stack([v[a], v[a + 1]], axis=1), owner[a], np.stack([idx[a], idx[a + 1]], axis=1)


def _at(paths: Paths, ends: np.ndarray, t: np.ndarray, perspective: bool) -> dict[str, np.ndarray]:
    """Attributes of ``paths`` at parameters ``t`` (M,) along segments ``ends`` (M, 2) vertex
    indices: segment attributes from the segment, ``depth`` interpolated linearly in the image
    (in ``1 / depth`` with ``perspective``: exact along a straight 3D line), others linearly."""
    out = {}
    for name, a in paths.attrs.items():
        if name in SEGMENT_ATTRS or a.dtype == bool:
            out[name] = a[ends[:, 0]]
            continue
        u, w = a[ends[:, 0]].astype(np.float64), a[ends[:, 1]].astype(np.float64)
        if name == "depth" and perspective:
            u, w = 1.0 / u, 1.0 / w
            out[name] = 1.0 / (u + t * (w - u))
        else:
            out[name] = u + t * (w - u)
    return out


def visible_wins(
    hidden: Paths,
    visible: Sequence[Paths],
    tol_px: float = VISIBLE_WINS_PX,
    step_px: float = STEP_PX,
    perspective: bool = True,
) -> Paths:
    """``hidden`` (pixels) less its parts within ``tol_px`` pixels of any of ``visible``.

    Each hidden segment is cut into ``ceil(length / step_px)`` equal sub-segments; a sub-segment
    is dropped when its midpoint is within ``tol_px`` of a visible segment. Runs of kept
    sub-segments become open polylines (a closed path that keeps everything stays closed); points
    and empty paths are dropped when they lie within ``tol_px``. Vertex attributes are kept,
    and interpolated where a run is cut (``perspective``: the drawing's camera is a perspective
    one, see :func:`_at`)."""
    import shapely

    vis_segs = [(_segments(p)[0]) for p in visible if len(p)]
    vis = np.concatenate(vis_segs) if vis_segs else np.zeros((0, 2, 2))
    if len(hidden) == 0 or len(vis) == 0:
        return hidden
    seg, owner, seg_ends = _segments(hidden)
    length = np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)
    n = np.maximum(1, np.ceil(length / step_px)).astype(np.int64)
    sub_of = np.repeat(np.arange(len(seg)), n)
    k = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
    t0 = k / n[sub_of]
    t1 = (k + 1) / n[sub_of]
    d = seg[sub_of, 1] - seg[sub_of, 0]
    p0 = seg[sub_of, 0] + t0[:, None] * d
    p1 = seg[sub_of, 0] + t1[:, None] * d
    tree = shapely.STRtree(shapely.linestrings(vis))
    q, _ = tree.query(shapely.points(0.5 * (p0 + p1)), predicate="dwithin", distance=tol_px)
    keep = np.ones(len(p0), dtype=bool)
    keep[q] = False
    # single-point paths (dots): kept unless near a visible line
    counts = np.diff(hidden.offsets)
    dots = np.flatnonzero(counts == 1)
    dot_keep = np.ones(len(dots), dtype=bool)
    if len(dots):
        qd, _ = tree.query(shapely.points(hidden.vertices[hidden.offsets[dots]]), predicate="dwithin", distance=tol_px)
        dot_keep[qd] = False
    path_of = owner[sub_of]
    whole = np.bincount(path_of, weights=~keep, minlength=len(hidden)) == 0  # nothing dropped
    # runs of kept sub-segments within one path
    brk = np.ones(len(p0), dtype=bool)
    brk[1:] = (path_of[1:] != path_of[:-1]) | ~keep[:-1]
    run = np.cumsum(brk) - 1
    kept = np.flatnonzero(keep)
    run_k = run[kept]
    _uniq, first = np.unique(run_k, return_index=True)
    last = np.append(first[1:], len(kept)) - 1
    # a run's vertices: start of its first sub-segment, then the end of every sub-segment
    nv = last - first + 2
    starts = p0[kept[first]]
    ends = p1[kept]

    offs = make_offsets(nv)
    verts = np.empty((int(nv.sum()), 2))
    verts[offs[:-1]] = starts
    inner = np.ones(len(verts), dtype=bool)
    inner[offs[:-1]] = False
    verts[inner] = ends
    attrs: dict[str, np.ndarray] = {}
    if hidden.attrs:
        a0 = _at(hidden, seg_ends[sub_of[kept[first]]], t0[kept[first]], perspective)
        a1 = _at(hidden, seg_ends[sub_of[kept]], t1[kept], perspective)
        for name in a0:
            attrs[name] = np.empty(len(verts), dtype=a0[name].dtype)
            attrs[name][offs[:-1]] = a0[name]
            attrs[name][inner] = a1[name]
    run_path = path_of[kept[first]]
    closed_whole = hidden.closed[run_path] & whole[run_path]
    # closed paths kept whole: drop the repeated closing vertex again
    nv2 = nv - closed_whole
    keep_v = np.ones(len(verts), dtype=bool)
    keep_v[(offs[1:] - 1)[closed_whole]] = False
    verts = verts[keep_v]
    # merge collinear sub-segment vertices: keep only the vertices of the original paths and cuts
    out = Paths(verts, make_offsets(nv2), closed_whole.copy(), {k: v[keep_v] for k, v in attrs.items()})
    out = _drop_inner_splits(out, step_px)
    if len(dots) and dot_keep.any():
        di = hidden.offsets[dots[dot_keep]]
        out = Paths.concatenate(
            [out, hidden.gather(di, np.arange(len(di) + 1, dtype=np.int64), np.zeros(len(di), dtype=bool))]
        )
    return out


def _drop_inner_splits(paths: Paths, step_px: float) -> Paths:
    """Remove vertices where a path goes straight on (the sub-segment cuts), keeping corners and
    ends: a vertex is kept when the turn there exceeds 1e-9 radians."""

    v = paths.vertices
    if len(v) < 3:
        return paths
    counts = np.diff(paths.offsets)
    owner = np.repeat(np.arange(len(counts)), counts)
    keep = np.ones(len(v), dtype=bool)
    mid = np.ones(len(v), dtype=bool)
    mid[paths.offsets[:-1]] = False
    mid[paths.offsets[1:] - 1] = False
    i = np.flatnonzero(mid)
    a = v[i] - v[i - 1]
    b = v[i + 1] - v[i]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = (a * b).sum(axis=1)
    la = np.linalg.norm(a, axis=1)
    lb = np.linalg.norm(b, axis=1)
    straight = (np.abs(cross) <= 1e-9 * la * lb) & (dot > 0)
    for name in SEGMENT_ATTRS:  # where a segment attribute changes, the vertex stays
        if name in paths.attrs:
            straight &= paths.attrs[name][i] == paths.attrs[name][i - 1]
    keep[i[straight]] = False
    new_counts = np.bincount(owner[keep], minlength=len(counts))
    return paths.gather(np.flatnonzero(keep), make_offsets(new_counts))
