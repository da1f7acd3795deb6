"""Cleaning a raw mesh, explicit and reported (:class:`~lineart.mesh.model.CleanReport`):
welding by position within each part, dropping degenerate and duplicate faces, stitching
coincident border edges (seams between CAD patches or between parts, T-junctions included) and
making the winding consistent. Every tolerance is relative to the model's bounding-box diagonal
(:class:`~lineart.mesh.model.Tolerances`).
"""

from __future__ import annotations

from functools import partial

import numpy as np

from lineart.core.errors import MeshError
from lineart.core.ragged import ranges
from lineart.core.sorting import argsort_keys, argsort_u64, bits_for, float_sort_keys
from lineart.core.threads import Background, parallel_map, usable_cores
from lineart.core.vectors import column_bounds
from lineart.mesh.model import CleanReport, Mesh, Tolerances, _norms, _readonly, face_cross, face_pass, face_volumes
from lineart.mesh.order import spatially_ordered
from lineart.mesh.topology import Topology, build_topology, components, manifold_neighbours, topology_and_neighbours


def _union_find_pairs(n: int, pairs: np.ndarray) -> np.ndarray:
    """Representative (smallest index) of each of ``n`` items joined by ``pairs`` (P, 2)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if len(pairs) == 0:
        return np.arange(n, dtype=np.int64)
    g = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(g, directed=False)
    rep = np.full(labels.max() + 1, n, dtype=np.int64)
    np.minimum.at(rep, labels, np.arange(n, dtype=np.int64))
    return rep[labels]


def _row_hash(rows: np.ndarray) -> np.ndarray:
    """(N, k) float64 -> (N,) uint64 hash of the exact bit patterns (-0.0 counts as 0.0)."""
    return _column_hash([rows[:, k] for k in range(rows.shape[1])])


#: Rows per block of the passes over every point (:func:`_column_hash`, :func:`_rows_match`):
#: a block's temporaries stay in the caches.
POINT_BLOCK = 1 << 14


def _column_hash(columns: list[np.ndarray]) -> np.ndarray:
    """:func:`_row_hash` of the rows whose columns (each (N,) float64) are ``columns``, without
    building the (N, k) array (a strided column of a tall array reads all of its rows), block by
    block of :data:`POINT_BLOCK` rows (the temporaries stay in the caches)."""
    n = len(columns[0])
    h = np.full(n, np.uint64(0x9E3779B97F4A7C15))
    mult = np.uint64(0xBF58476D1CE4E5B9)
    shift = np.uint64(31)
    cols = [np.asarray(col, dtype=np.float64) for col in columns]
    for a in range(0, n, POINT_BLOCK):
        b = min(a + POINT_BLOCK, n)
        hb = h[a:b]
        for col in cols:
            hb ^= (col[a:b] + 0.0).view(np.uint64)
            hb *= mult
            hb ^= hb >> shift
    return h


def _rows_match(
    pts: np.ndarray, group: np.ndarray | None, other: np.ndarray, out: np.ndarray, span: tuple[int, int]
) -> None:
    """``out[i]`` for ``i`` in ``span`` (start, stop): point ``i`` of ``pts`` (N, 3) equals point
    ``other[i]`` in every coordinate (-0.0 equals 0.0) and, when ``group`` (N,) is given, in its
    group. Block by block: where ``other`` is near ``i`` (a point's duplicates in a soup come
    from nearby faces) the reads stay in the caches."""
    for a in range(span[0], span[1], POINT_BLOCK):
        b = min(a + POINT_BLOCK, span[1])
        o = other[a:b]
        mine, theirs = pts[a:b], np.take(pts, o, axis=0)
        s = np.equal(mine[:, 0], theirs[:, 0], out=out[a:b])
        s &= mine[:, 1] == theirs[:, 1]
        s &= mine[:, 2] == theirs[:, 2]
        if group is not None:
            s &= group[a:b] == np.take(group, o)


def _pack_hashes(cols: list[np.ndarray], ib: int, packed: np.ndarray, span: tuple[int, int]) -> None:
    """``packed[i]`` for ``i`` in ``span``: the top ``63 - ib`` bits of the :func:`_column_hash`
    of row ``i`` of ``cols``, then ``i`` in the low ``ib`` bits."""
    a0, b0 = span
    h = _column_hash([c[a0:b0] for c in cols])
    h >>= np.uint64(ib + 1)
    hv = h.view(np.int64)
    for a in range(a0, b0, POINT_BLOCK):
        b = min(a + POINT_BLOCK, b0)
        blk = np.left_shift(hv[a - a0 : b - a0], np.int64(ib), out=packed[a:b])
        blk |= np.arange(a, b, dtype=np.int64)


def _scatter_runs(
    out: np.ndarray, index: np.ndarray, new_run: np.ndarray, values: np.ndarray, span: tuple[int, int]
) -> None:
    """``out[index[i]] = values[r]`` for ``i`` in ``span``, where ``r`` is the run holding ``i``
    (runs start where ``new_run`` is True), block by block."""
    run = int(np.count_nonzero(new_run[: span[0]])) - 1  # the run before the span's first
    for a in range(span[0], span[1], POINT_BLOCK):
        b = min(a + POINT_BLOCK, span[1])
        at = np.cumsum(new_run[a:b], dtype=np.int64)
        at += run
        out[index[a:b]] = values[at]
        run = int(at[-1])


def _point_spans(n: int, threads: int) -> list[tuple[int, int]]:
    """``range(n)`` as ``threads`` contiguous spans (one when ``n`` is small)."""
    parts = max(1, min(threads, n // POINT_BLOCK))
    return [(n * k // parts, n * (k + 1) // parts) for k in range(parts)]


#: Weld cells are this many weld tolerances wide: a point closer than the tolerance to a cell's
#: side is a weld candidate, so about 6 / CELL_TOLERANCES of the points of a clean mesh are.
CELL_TOLERANCES = 256

#: Points per block of :func:`_weld_candidates`'s pass over the coordinates.
WELD_BLOCK = 1 << 14


def _weld_candidates(
    pts: np.ndarray, tol: float, lo: list[float] | None = None, hi: list[float] | None = None
) -> np.ndarray:
    """Indices (ascending) of the points that may lie within ``tol`` of another point.

    The points are binned into a grid of cubes of side ``c >= 256 tol``. Two points within ``tol``
    of each other either share a cube or lie in different cubes with both of them within ``tol``
    of the face between (per axis their coordinates differ by at most ``tol``). So the points
    alone in their cube and farther than ``tol`` from its sides (twice that, for rounding) have
    no partner. One value sort of the cube keys finds the shared cubes: O(n), no neighbour
    search. On a clean mesh a few percent of the points remain. ``lo``, ``hi``: the per-axis
    minimum and maximum of ``pts``, if known."""
    n = len(pts)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    cols = [pts[:, k] for k in range(3)]
    if lo is None or hi is None:  # per column: an axis-0 reduction of (N, 3) is slow
        lo, hi = [float(col.min()) for col in cols], [float(col.max()) for col in cols]
    extent = max(high - low for high, low in zip(hi, lo))
    c = max(CELL_TOLERANCES * tol, extent / float(1 << 20), 1e-300)
    margin = 2.0 * tol / c
    near = np.zeros(n, dtype=bool)
    key = np.zeros(n, dtype=np.int64)
    for a in range(0, n, WELD_BLOCK):  # block by block: the temporaries stay in the caches
        b = min(a + WELD_BLOCK, n)
        near_b, key_b = near[a:b], key[a:b]
        for k, (col, low) in enumerate(zip(cols, lo)):
            u = col[a:b] - low
            u /= c
            q = np.floor(u)
            u -= q
            near_b |= u < margin
            near_b |= u > 1.0 - margin
            cell = q.astype(np.int64)
            cell <<= np.int64(42 - 21 * k)
            key_b |= cell
    skey = np.sort(key)
    rep = skey[1:][skey[1:] == skey[:-1]]
    if len(rep) > n // 8:  # a soup (shared corners everywhere): every point is a candidate
        return np.arange(n, dtype=np.int64)
    if len(rep):
        rep = rep[np.concatenate([[True], rep[1:] != rep[:-1]])]  # sorted already: unique runs
        pos = np.minimum(np.searchsorted(rep, key), len(rep) - 1)
        near |= rep[pos] == key
    return np.flatnonzero(near)


def _cluster_points(
    pts: np.ndarray,
    group: np.ndarray,
    tol: float,
    lo: list[float] | None = None,
    hi: list[float] | None = None,
    dense: bool = False,
    threads: int = 1,
) -> np.ndarray:
    """Representative (lowest index) of each point among those of its ``group`` closer than
    ``tol``. ``pts`` (N, 3) float64, ``group`` (N,) int. Only the candidates of
    :func:`_weld_candidates` are searched (:func:`_cluster_all`); ``dense``: the points are
    expected to repeat (more points than faces use them: a soup, split normals), so every point
    is searched without the filter, which would keep them all. ``threads``: as
    :func:`_cluster_all`'s. Returns (N,) int64."""
    n = len(pts)
    root = np.arange(n, dtype=np.int64)
    if n < 2:
        return root
    if dense:
        return _cluster_all(pts, group, tol, threads)
    cand = _weld_candidates(pts, tol, lo, hi)
    if len(cand) == 0:
        return root
    if len(cand) == n:
        return _cluster_all(pts, group, tol, threads)
    root[cand] = cand[_cluster_all(pts[cand], group[cand], tol, threads)]
    return root


def _cluster_all(pts: np.ndarray, group: np.ndarray, tol: float, threads: int = 1) -> np.ndarray:
    """:func:`_cluster_points` on every point (no candidate filter). ``pts`` (N, 3) float64,
    ``group`` (N,) int. Returns (N,) int64. ``threads``: the passes over every point run in
    that many threads, a contiguous part of the points each (the result is the same).

    Exact duplicates (same coordinates and group): one ``np.sort`` of the row hashes' high bits
    packed with the index; each run of equal bits is a class, whose lowest index every point
    of it is compared with, in index order (so a hash collision never merges: the rare runs
    holding different rows are sorted by their rows). Near ones: among one point per class, the
    :func:`_weld_candidates` filter and then a sweep along x (only points within ``tol`` in x
    can be within ``tol``), checked with a KD-tree. Linear apart from that small search."""
    from scipy.spatial import cKDTree

    n = len(pts)
    if n < 2:
        return np.arange(n, dtype=np.int64)
    ib = bits_for(n)
    varied = group.min() != group.max()  # one group: nothing to hash or compare but the points
    cols = [pts[:, 0], pts[:, 1], pts[:, 2]] + ([group.astype(np.float64)] if varied else [])
    spans = _point_spans(n, threads)
    packed = np.empty(n, dtype=np.int64)

    parallel_map(partial(_pack_hashes, cols, ib, packed), spans, len(spans))
    del cols
    packed.sort()
    new_run = np.empty(n, dtype=bool)  # where a run of equal high hash bits starts
    new_run[0] = True
    for a in range(1, n, POINT_BLOCK):
        high = packed[a - 1 : a + POINT_BLOCK] >> np.int64(ib)
        np.not_equal(high[1:], high[:-1], out=new_run[a : a + POINT_BLOCK])
    order = packed  # the indices, in the sorted values' buffer
    order &= np.int64((1 << ib) - 1)
    del packed
    start = np.flatnonzero(new_run)
    # each run's lowest index, for every point of the run; then each point checked against it in
    # index order (no gather of the coordinates in hash order). A run holding different points
    # (equal high bits, a hash collision) has a point unlike its lowest: only those runs are
    # sorted by the points themselves
    rep = np.minimum.reduceat(order, start)
    root = np.empty(n, dtype=np.int64)
    parallel_map(partial(_scatter_runs, root, order, new_run, rep), spans, len(spans))
    del new_run
    same = np.empty(n, dtype=bool)
    parallel_map(partial(_rows_match, pts, group if varied else None, root, same), spans, len(spans))
    differ = np.flatnonzero(~same)
    del same
    if len(differ):
        flagged = np.zeros(n, dtype=bool)  # the lowest points of the runs holding a differing point
        flagged[root[differ]] = True
        run = np.flatnonzero(flagged[rep])
        del flagged
        ends = np.append(start[1:], n)
        pos = ranges(start[run], ends[run] - start[run])
        run_of = np.repeat(np.arange(len(run)), ends[run] - start[run])
        ids = order[pos]
        sub = [np.take(pts[:, k], ids) for k in range(3)] + [np.take(group, ids)]
        perm = np.lexsort((ids, sub[3], sub[2], sub[1], sub[0], run_of))
        ids, run_of = ids[perm], run_of[perm]
        sub = [c[perm] for c in sub]
        eq = run_of[1:] == run_of[:-1]
        for c in sub:
            eq &= c[1:] == c[:-1]
        first = np.flatnonzero(np.concatenate([[True], ~eq]))  # the classes of those runs
        root[ids] = np.repeat(np.minimum.reduceat(ids, first), np.diff(np.append(first, len(ids))))
        rep = np.flatnonzero(root == np.arange(n))  # one point per class, its lowest
    if tol > 0 and len(rep) > 1:
        rep.sort()
        cand = rep[_weld_candidates(pts[rep], tol)]  # one point per class; both ends of a near pair pass
        if len(cand) > 1:
            xo = cand[argsort_u64(float_sort_keys(pts[cand, 0]))]
            close = np.diff(pts[xo, 0]) <= tol
            if close.any():
                mark = np.zeros(n, dtype=bool)
                mark[xo[:-1][close]] = True
                mark[xo[1:][close]] = True
                members = np.flatnonzero(mark)
                near = cKDTree(pts[members]).query_pairs(tol, output_type="ndarray")
                if len(near):
                    a, b = members[near[:, 0]], members[near[:, 1]]
                    keep = group[a] == group[b]
                    if keep.any():  # join the classes: lowest index of each union
                        root = _union_find_pairs(n, np.stack([a[keep], b[keep]], axis=1))[root]
    return root


def _weld(
    vertices: np.ndarray,
    faces: np.ndarray,
    group: np.ndarray,
    tol: float,
    used: np.ndarray | None = None,
    bounds: tuple[list[float], list[float]] | None = None,
    threads: int = 1,
) -> tuple[np.ndarray, int]:
    """Weld vertices closer than ``tol`` (world units) that are used by faces of one ``group``.

    Returns the new faces (each cluster's lowest original vertex index; ``faces`` itself when
    nothing merges) and the number of vertices merged away. ``group`` (F,) gives each face's
    part: a vertex shared by two parts is welded separately in each (see
    :func:`_cluster_points`). ``used``: the (V,) mask of the vertices ``faces`` use, if known;
    ``bounds``: the per-axis ``(min, max)`` of the used vertices, if known; ``threads``: as
    :func:`_cluster_all`'s.
    """
    n_v = np.int64(len(vertices))
    vid = faces.reshape(-1)
    if group.min() == group.max():
        if used is None:
            used = np.zeros(len(vertices), dtype=bool)
            used[vid] = True
        if used.all():  # every vertex: no renumbering
            lo, hi = bounds if bounds is not None else (None, None)
            dense = len(vertices) > len(faces)  # more points than faces: shared corners repeated
            root = _cluster_points(vertices, np.zeros(len(vertices), dtype=np.int64), tol, lo, hi, dense, threads)
            merged = int((root != np.arange(len(root))).sum())
            return (root[faces] if merged else faces), merged
        uv = np.flatnonzero(used)
        ug = np.zeros(len(uv), dtype=np.int64)
        lookup = np.full(len(vertices), -1, dtype=np.int64)
        lookup[uv] = np.arange(len(uv))
        inverse = lookup[vid]
    else:
        key = np.repeat(group.astype(np.int64), 3) * n_v + vid
        order = argsort_keys(key, bits_for(int(key.max()) + 1))
        skey = key[order]
        first = np.ones(len(skey), dtype=bool)
        first[1:] = skey[1:] != skey[:-1]
        ukey = skey[first]
        inverse = np.empty(len(key), dtype=np.int64)
        inverse[order] = np.cumsum(first) - 1
        uv, ug = ukey % n_v, ukey // n_v
    root = _cluster_points(vertices[uv], ug, tol, dense=len(uv) > len(faces), threads=threads)
    merged = int((root != np.arange(len(root))).sum())  # each cluster keeps its lowest index
    if not merged:
        return faces, 0
    return uv[root][inverse].reshape(-1, 3), merged


def _face_keys(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """(F,) int64/uint64 key of each face's vertex set (order-independent)."""
    s = np.sort(faces, axis=1).astype(np.int64)
    if n_vertices < (1 << 21):
        return (s[:, 0] << 42) | (s[:, 1] << 21) | s[:, 2]
    return _row_hash(s.astype(np.float64))


def _drop_bad_faces(
    vertices: np.ndarray, faces: np.ndarray, area_tol: float, cross: np.ndarray | None = None
) -> tuple[np.ndarray, int, int]:
    """Indices of faces to keep: not degenerate (repeated vertex or area <= area_tol) and not a
    duplicate of an earlier face (same vertex set). Returns (keep, n_degenerate, n_duplicate).
    ``cross``: the faces' :func:`face_cross`, if already known."""
    f = faces
    repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
    area2 = _norms(face_cross(vertices, f) if cross is None else cross)
    degenerate = repeated | (area2 <= 2.0 * area_tol)
    keep = np.flatnonzero(~degenerate)
    key = _face_keys(f[keep], len(vertices))
    order = argsort_u64(key)
    sk = key[order]
    dup = np.zeros(len(sk), dtype=bool)
    dup[1:] = sk[1:] == sk[:-1]
    if not dup.any():
        return keep, int(degenerate.sum()), 0
    # of each run of equal faces keep the earliest
    run_start = np.flatnonzero(~dup)
    earliest = np.minimum.reduceat(order, run_start)
    unique_keep = keep[np.sort(earliest)]
    return unique_keep, int(degenerate.sum()), int(len(keep) - len(unique_keep))


def _degenerate(faces: np.ndarray, cross: np.ndarray, area_tol: float) -> np.ndarray:
    """(F,) bool: the face repeats a vertex or its area is at most ``area_tol``."""
    out = faces[:, 0] == faces[:, 1]
    out |= faces[:, 1] == faces[:, 2]
    out |= faces[:, 2] == faces[:, 0]
    out |= _norms(cross) <= 2.0 * area_tol
    return out


def _clean_faces(
    vertices: np.ndarray,
    faces: np.ndarray,
    area_tol: float,
    cross: np.ndarray,
    degenerate: np.ndarray | None = None,
    known: tuple[Topology, np.ndarray | None] | None = None,
) -> tuple[np.ndarray | None, int, int, Topology, np.ndarray | None]:
    """:func:`_drop_bad_faces` that looks for duplicates only where the topology allows them.

    Two faces with the same vertex set share all three edges. So a face with a border edge has
    no duplicate, and a face whose three edges are manifold has one only if the other face is
    the same across all three (when every edge has two faces, the two then form a component
    of their own). Only the remaining faces (on a non-manifold edge, or with one neighbour
    thrice) are compared by key; on a clean mesh there are none, and the topology built for
    the check is the one returned. ``degenerate``: :func:`_degenerate`, if known. ``known``:
    :func:`topology_and_neighbours` of ``faces``, if already built (used when no face is
    degenerate). Returns ``(keep, n_degenerate, n_duplicate, topology of faces[keep], its
    neighbours or None)``; ``keep`` is None when every face is kept."""
    f = faces
    if degenerate is None:
        degenerate = _degenerate(f, cross, area_tol)
    n_degenerate = int(degenerate.sum())
    keep = np.flatnonzero(~degenerate) if n_degenerate else None  # None: every face
    kept = f[keep] if keep is not None else f
    topo, neighbours = known if known is not None and not n_degenerate else topology_and_neighbours(kept, len(vertices))
    other = neighbours
    if other is None:
        val = np.diff(topo.offsets)
        if (val == 2).all():  # every edge has two faces, ids too wide for the packed topology
            other = manifold_neighbours(topo, len(kept))
    if other is not None:  # every edge has two faces: only a face with one neighbour thrice
        thrice = other[:, 0] == other[:, 1]
        thrice &= other[:, 1] == other[:, 2]
        cand = np.flatnonzero(thrice)
    else:
        fe = topo.face_edges
        v = val[fe]
        first = topo.faces[topo.offsets[:-1]]
        second = topo.faces[np.minimum(topo.offsets[:-1] + 1, len(topo.faces) - 1)]
        other = (first + second)[fe] - np.arange(len(kept))[:, None]  # the neighbour across manifold edges
        border = (v[:, 0] == 1) | (v[:, 1] == 1) | (v[:, 2] == 1)
        many = (v[:, 0] >= 3) | (v[:, 1] >= 3) | (v[:, 2] >= 3)
        maybe = ~border & (many | ((other[:, 0] == other[:, 1]) & (other[:, 1] == other[:, 2])))
        cand = np.flatnonzero(maybe)
    del other
    if len(cand) < 2:
        return keep, n_degenerate, 0, topo, neighbours
    key = _face_keys(kept[cand], len(vertices))
    order = argsort_u64(key)
    sk = key[order]
    dup = np.zeros(len(sk), dtype=bool)
    dup[1:] = sk[1:] == sk[:-1]
    if not dup.any():
        return keep, n_degenerate, 0, topo, neighbours
    # of each run of equal faces keep the earliest
    run_start = np.flatnonzero(~dup)
    drop_mask = np.zeros(len(kept), dtype=bool)
    drop_mask[cand] = True
    drop_mask[cand[np.minimum.reduceat(order, run_start)]] = False
    unique_keep = np.flatnonzero(~drop_mask) if keep is None else keep[~drop_mask]
    topo, neighbours = topology_and_neighbours(f[unique_keep], len(vertices))
    return unique_keep, n_degenerate, int(drop_mask.sum()), topo, neighbours


def _stitch(
    vertices: np.ndarray, faces: np.ndarray, tol: float, topo: Topology
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int]:
    """Stitch coincident border edges (within ``tol``, world units) across pieces and parts.

    1. Border vertices closer than ``tol`` that share no edge are merged (lowest index wins).
    2. A border vertex lying within ``tol`` of the interior of a border edge (a T-junction) splits
       the face of that edge: the face becomes a fan around its centroid through every such
       vertex on its sides, so both pieces then share real edges.
    Returns ``(vertices, faces, parent, n_stitched_vertices, n_t_junctions)``: ``vertices`` may
    gain centroids; ``parent`` (F',) gives each output face's input face.
    """
    from scipy.spatial import cKDTree

    parent = np.arange(len(faces), dtype=np.int64)
    border = np.flatnonzero(np.diff(topo.offsets) == 1)
    if len(border) == 0:
        return vertices, faces, parent, 0, 0
    nv = np.int64(len(vertices))
    bverts = np.unique(topo.edges[border])
    tree = cKDTree(vertices[bverts])
    pairs = tree.query_pairs(tol, output_type="ndarray")
    n_stitched = 0
    if len(pairs):
        a, b = bverts[pairs[:, 0]], bverts[pairs[:, 1]]
        # never merge the two ends of an existing edge (that would collapse it)
        pk = np.minimum(a, b) * nv + np.maximum(a, b)
        ok = ~np.isin(pk, topo.edges[:, 0] * nv + topo.edges[:, 1])
        if ok.any():
            root = _union_find_pairs(len(bverts), pairs[ok])
            mapping = np.arange(len(vertices), dtype=np.int64)
            mapping[bverts] = bverts[root]
            n_stitched = int((mapping[bverts] != bverts).sum())
            faces = mapping[faces]
            keep, _, _ = _drop_bad_faces(vertices, faces, 0.0)
            faces, parent = faces[keep], parent[keep]
            topo = build_topology(faces, len(vertices))
            border = np.flatnonzero(np.diff(topo.offsets) == 1)
            if len(border) == 0:
                return vertices, faces, parent, n_stitched, 0
            bverts = np.unique(topo.edges[border])
            tree = cKDTree(vertices[bverts])

    # ---- T-junctions: border vertices on the interior of border edges
    e = topo.edges[border]
    pa, pb = vertices[e[:, 0]], vertices[e[:, 1]]
    mid = 0.5 * (pa + pb)
    half = 0.5 * np.linalg.norm(pb - pa, axis=1)
    cand = tree.query_ball_point(mid, half + tol)
    counts = np.fromiter((len(c) for c in cand), dtype=np.int64, count=len(cand))
    if counts.sum() == 0:
        return vertices, faces, parent, n_stitched, 0
    edge_idx = np.repeat(np.arange(len(border)), counts)
    vert_idx = bverts[np.concatenate([np.asarray(c, dtype=np.int64) for c in cand if len(c)])]
    d = pb[edge_idx] - pa[edge_idx]
    length2 = (d * d).sum(axis=1)
    t = ((vertices[vert_idx] - pa[edge_idx]) * d).sum(axis=1) / np.where(length2 > 0, length2, 1.0)
    closest = pa[edge_idx] + t[:, None] * d
    dist = np.linalg.norm(vertices[vert_idx] - closest, axis=1)
    seg_len = np.sqrt(length2)
    inner = (t * seg_len > tol) & ((1.0 - t) * seg_len > tol) & (dist <= tol)
    f_of = topo.faces[topo.offsets[border]][edge_idx]  # the one face of each border edge
    not_own = ~(faces[f_of] == vert_idx[:, None]).any(axis=1)
    sel = inner & not_own
    if not sel.any():
        return vertices, faces, parent, n_stitched, 0
    edge_idx, vert_idx, t, f_of = edge_idx[sel], vert_idx[sel], t[sel], f_of[sel]
    # side slot k of the face holding this border edge, and the parameter from faces[f, k]
    slot = np.argmax(topo.face_edges[f_of] == border[edge_idx][:, None], axis=1)
    start_v = faces[f_of, slot]
    t_from_start = np.where(start_v == topo.edges[border[edge_idx], 0], t, 1.0 - t)
    split_faces = np.unique(f_of)
    # polygon of each split face: corners (param 0 at their slot) and T-points, in cyclic order
    corner_f = np.repeat(split_faces, 3)
    corner_slot = np.tile(np.arange(3), len(split_faces))
    poly_f = np.concatenate([corner_f, f_of])
    poly_slot = np.concatenate([corner_slot, slot])
    poly_t = np.concatenate([np.zeros(len(corner_f)), t_from_start])
    poly_v = np.concatenate([faces[corner_f, corner_slot], vert_idx])
    order = np.lexsort((poly_t, poly_slot, poly_f))
    poly_f, poly_v = poly_f[order], poly_v[order]
    # a vertex found twice on one side appears once
    dup = np.zeros(len(poly_f), dtype=bool)
    dup[1:] = (poly_f[1:] == poly_f[:-1]) & (poly_v[1:] == poly_v[:-1])
    poly_f, poly_v = poly_f[~dup], poly_v[~dup]
    first = np.ones(len(poly_f), dtype=bool)
    first[1:] = poly_f[1:] != poly_f[:-1]
    start_idx = np.flatnonzero(first)
    nxt = np.arange(1, len(poly_f) + 1)
    nxt[np.append(start_idx[1:], len(poly_f)) - 1] = start_idx  # close each polygon
    centroid_id = len(vertices) + np.searchsorted(split_faces, poly_f)
    centroids = vertices[faces[split_faces]].mean(axis=1)
    new_faces = np.stack([poly_v, poly_v[nxt], centroid_id], axis=1)
    keep_mask = np.ones(len(faces), dtype=bool)
    keep_mask[split_faces] = False
    vertices = np.concatenate([vertices, centroids])
    faces_out = np.concatenate([faces[keep_mask], new_faces])
    parent_out = np.concatenate([parent[keep_mask], parent[poly_f]])
    return vertices, faces_out, parent_out, n_stitched, int(sel.sum())


def _orient(
    faces: np.ndarray,
    n_vertices: int,
    vertices: np.ndarray,
    topo: Topology,
    cross: np.ndarray,
    centre: np.ndarray,
    comps: tuple[np.ndarray, np.ndarray] | None = None,
    neighbours: np.ndarray | None = None,
    volume: np.ndarray | None = None,
) -> tuple[np.ndarray, int, int, Topology, tuple[np.ndarray, np.ndarray], np.ndarray]:
    """Make the winding consistent across manifold edges, component by component, and turn
    closed components outward (positive volume about ``centre`` (3,), world units). Returns
    ``(faces, n_flipped, n_inverted, topology, (component labels, closed flags), cross)`` for
    the returned faces; ``cross`` is the faces' :func:`face_cross` (negated where a face is
    flipped). Known for ``topo`` (used while no face flips): ``comps`` its components,
    ``neighbours`` those of :func:`topology_and_neighbours`, ``volume`` the faces' signed
    volumes of :func:`face_pass` about ``centre``."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components

    if neighbours is not None and comps is not None and bool(comps[1].all()):
        same_dir = np.zeros(1, dtype=bool)  # every edge has two faces and closed: all consistent
    elif neighbours is not None:  # every edge has two faces
        same_dir = topo.forward[0::2] == topo.forward[1::2]  # inconsistent pair: one must flip
    else:
        val = np.diff(topo.offsets)
        if len(topo.faces) == 2 * len(val) and bool((val == 2).all()):  # every edge manifold
            same_dir = topo.forward[0::2] == topo.forward[1::2]
        else:
            i0 = topo.offsets[np.flatnonzero(val == 2)]
            same_dir = topo.forward[i0] == topo.forward[i0 + 1]
    n_faces = len(faces)
    flip = np.zeros(n_faces, dtype=bool)
    if same_dir.any():
        val = np.diff(topo.offsets)
        i0 = topo.offsets[np.flatnonzero(val == 2)]
        fa, fb = topo.faces[i0], topo.faces[i0 + 1]
        # weights 1 (keep) / 2 (flip relative to neighbour); a super-root links every component
        w = np.where(same_dir, 2, 1).astype(np.int8)
        g = coo_matrix((w, (fa, fb)), shape=(n_faces, n_faces)).tocsr()
        g = g + g.T
        _, labels = connected_components(g, directed=False)
        _, roots = np.unique(labels, return_index=True)
        root = n_faces
        rows = np.concatenate([g.tocoo().row, np.full(len(roots), root), roots])
        cols = np.concatenate([g.tocoo().col, roots, np.full(len(roots), root)])
        vals = np.concatenate([g.tocoo().data, np.ones(2 * len(roots), dtype=np.int8)])
        big = coo_matrix((vals, (rows, cols)), shape=(n_faces + 1, n_faces + 1)).tocsr()
        _, pred = breadth_first_order(big, root, directed=False, return_predecessors=True)
        pred = pred.astype(np.int64)
        pred[root] = root
        pred[pred < 0] = root
        child = np.arange(n_faces + 1)
        rel = np.zeros(n_faces + 1, dtype=bool)
        real = (child < n_faces) & (pred < n_faces)
        rel[real] = np.asarray(big[child[real], pred[real]]).reshape(-1) == 2
        # list ranking by pointer jumping: parity relative to the root of each tree
        anc = pred.copy()
        par = rel.copy()
        for _ in range(64):
            if np.all(anc == root):
                break
            par = par ^ par[anc]
            anc = anc[anc]
        flip = par[:n_faces]
        faces = np.where(flip[:, None], faces[:, ::-1], faces)
        cross = np.where(flip[:, None], -cross, cross)
    n_flipped = int(flip.sum())
    # closed components seen from outside: make their signed volume positive
    n_inverted = 0
    if n_flipped:
        topo, neighbours = topology_and_neighbours(faces, n_vertices)
    if n_flipped or comps is None:
        comps = components(topo, n_faces, neighbours)
    labels, closed = comps
    ncomp = int(labels.max()) + 1
    comp_open = np.ones(ncomp, dtype=bool)
    if closed.all():
        comp_open[:] = False
    else:
        comp_open[labels[closed]] = False
    # signed volume about the centre (no cancellation far from the origin): (v0 - c) . cross
    if n_flipped or volume is None:
        volume = face_volumes(vertices, faces, cross, centre)
    vol = volume
    comp_vol = np.bincount(labels, weights=vol, minlength=ncomp)
    invert = (~comp_open) & (comp_vol < 0)
    if invert.any():
        fl = invert[labels]
        faces = np.where(fl[:, None], faces[:, ::-1], faces)
        cross = np.where(fl[:, None], -cross, cross)
        n_inverted = int(invert.sum())
        topo, neighbours = topology_and_neighbours(faces, n_vertices)
        labels, closed = components(topo, n_faces, neighbours)
    return faces, n_flipped, n_inverted, topo, (labels, closed), cross


#: Meshes of at least this many faces build their topology in a second thread beside welding
#: and the face pass, when two threads may run (below, the thread costs more than it saves).
#: Measured in side-by-side pairs on 2 cores (bumpy spheres, ms threaded / serial): 20k faces
#: 5.3 / 5.8, 82k 14.6 / 18.5, 328k 54 / 75.
PARALLEL_FACES = 1 << 14


def _compact(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``(vertices, faces, remap)``: the vertices ``faces`` use, in their order; the faces
    renumbered to them; and the (V,) int64 new index of each used vertex (None, and the
    arrays themselves, when every vertex is used)."""
    used = np.zeros(len(vertices), dtype=bool)
    used[faces.reshape(-1)] = True
    kept = np.flatnonzero(used)
    if len(kept) == len(vertices):
        return vertices, faces, None
    del used
    remap = np.zeros(len(vertices), dtype=np.int64)  # read only where used
    remap[kept] = np.arange(len(kept), dtype=np.int64)
    return np.take(vertices, kept, axis=0), np.take(remap, faces), remap


def _topology_and_components(
    faces: np.ndarray, n_vertices: int, threads: int = 1
) -> tuple[Topology, np.ndarray | None, tuple[np.ndarray, np.ndarray] | None]:
    """:func:`topology_and_neighbours` of ``faces`` (in ``threads``) and, when every edge has
    two faces, its components."""
    topo, neighbours = topology_and_neighbours(faces, n_vertices, threads)
    return topo, neighbours, (components(topo, len(faces), neighbours) if neighbours is not None else None)


def clean_mesh(mesh: Mesh, tolerances: Tolerances = Tolerances(), threads: int | None = None) -> Mesh:
    """Return a cleaned copy of ``mesh`` and what changed in ``mesh.report`` (see module doc).

    Steps: renumber a large mesh whose vertices and faces come in no spatial order
    (:func:`lineart.mesh.order.spatially_ordered`: the same triangles, read in cache order);
    weld within parts (``tolerances.weld``); drop degenerate and duplicate faces; stitch
    coincident border edges and T-junctions across pieces and parts (``tolerances.seam``); make
    the winding consistent and closed components outward; drop unused vertices. The topology is
    built once (again only where a step changed the faces) and handed to the new mesh. With
    ``threads`` None (all usable cores) or 2 or more, the topology of the faces as given is
    built in a second thread while welding and the face pass run: it is the one needed when
    nothing welds and no face is degenerate (an already clean mesh); the result is the same
    either way. Raises :class:`MeshError` when nothing is left.
    """
    mesh = spatially_ordered(mesh)  # a large mesh in no spatial order: renumbered first
    report = CleanReport(notes=list(mesh.report.notes))  # what reading changed (dropped NaN faces)
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    parallel = len(faces) >= PARALLEL_FACES and (usable_cores() if threads is None else threads) >= 2
    n_threads = 2 if parallel else 1
    # more vertices than faces (a soup, split normals): the corners repeat and will weld, so the
    # topology of the faces as given would be thrown away; it is built after welding instead
    dense = len(vertices) > len(faces)
    early = Background(_topology_and_components, faces, len(vertices), n_threads, start=parallel and not dense)
    mat = np.asarray(mesh.face_material)
    part = np.asarray(mesh.part)
    used = np.zeros(len(vertices), dtype=bool)
    used[faces.reshape(-1)] = True
    all_used = bool(used.all())
    pts = vertices if all_used else vertices[used]
    with np.errstate(over="ignore", invalid="ignore"):
        low, high = column_bounds(pts)
        lo, hi = [float(v) for v in low], [float(v) for v in high]
        diag = float(np.linalg.norm(np.subtract(hi, lo)))
        centre = 0.5 * np.add(lo, hi)
    del pts
    if not diag > 0:
        early.discard()
        raise MeshError(f"{mesh.name}: all vertices coincide (zero-size mesh)")
    if not (np.isfinite(diag) and diag < 1e150):
        early.discard()
        raise MeshError(f"{mesh.name}: coordinates are too large to compute with (bounding box {diag:.3g} across)")
    weld_tol = tolerances.weld * diag
    # with the topology's thread running (not dense), welding keeps to one thread
    weld_threads = n_threads if dense else 1
    welded, report.welded_vertices = _weld(vertices, faces, part, weld_tol, used, (lo, hi), weld_threads)
    del used
    if welded is not faces:  # welded: the vertices left unused dropped now (the order kept, so
        early.discard()  # every later choice of the lowest index is the same), and the welded
        vertices, welded, _ = _compact(vertices, welded)  # faces' topology built beside the face pass
        all_used = True
        early = Background(_topology_and_components, welded, len(vertices), n_threads, start=parallel)
    area_tol = (1e-6 * weld_tol) ** 2 if weld_tol > 0 else 0.0
    cross, degenerate, volume = face_pass(vertices, welded, area_tol, centre)
    assert degenerate is not None and volume is not None
    known = None
    if not degenerate.any():  # the faces after welding: their topology is the one
        topo, neighbours, comps = early.result()
        known = (topo, neighbours)
    else:
        early.discard()
        comps = None
    faces = welded
    if degenerate.all():
        raise MeshError(f"{mesh.name}: nothing left after cleaning (all faces are degenerate)")
    keep, report.degenerate_faces, report.duplicate_faces, topo, neighbours = _clean_faces(
        vertices, faces, area_tol, cross, degenerate, known
    )
    del degenerate
    if known is None or topo is not known[0]:
        comps = None
    # only dropping and stitching can leave a vertex unused (welding's are dropped already)
    maybe_unused = not all_used or keep is not None
    if keep is not None:
        faces, mat, part, cross, volume = faces[keep], mat[keep], part[keep], cross[keep], volume[keep]
    if tolerances.seam > 0 and neighbours is None:  # with neighbours: no border edge to stitch
        n_before = len(vertices)
        vertices, new_faces, parent, report.stitched_vertices, report.t_junctions = _stitch(
            vertices, faces, tolerances.seam * diag, topo
        )
        if report.stitched_vertices or report.t_junctions or len(vertices) != n_before:
            maybe_unused = True
            faces, mat, part = new_faces, mat[parent], part[parent]
            cross = face_cross(vertices, faces)
            keep, deg2, dup2, topo, neighbours = _clean_faces(vertices, faces, area_tol, cross)
            report.degenerate_faces += deg2
            report.duplicate_faces += dup2
            if keep is not None:
                faces, mat, part, cross = faces[keep], mat[keep], part[keep], cross[keep]
            comps, volume = None, face_volumes(vertices, faces, cross, centre)
    faces, report.flipped_faces, report.inverted_components, topo, comps, cross = _orient(
        faces, len(vertices), vertices, topo, cross, centre, comps, neighbours, volume
    )
    # compact vertices (drop the unused ones); the renumbering keeps order, so the topology's
    # sorted edges stay sorted and only need their ids mapped
    new_vertices, new_faces, remap = _compact(vertices, faces) if maybe_unused else (vertices, faces, None)
    if remap is not None:
        topo = Topology(
            edges=_readonly(remap[topo.edges]),
            offsets=topo.offsets,
            faces=topo.faces,
            forward=topo.forward,
            face_edges=topo.face_edges,
        )
    out = Mesh(new_vertices, new_faces, mat, part, mesh.materials, up_axis=mesh.up_axis, name=mesh.name, report=report)
    out.__dict__["_topology"] = topo  # pre-fill the cached properties
    out.__dict__["_components"] = comps
    out.__dict__["face_cross"] = _readonly(cross)
    return out
