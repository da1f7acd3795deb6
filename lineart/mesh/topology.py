"""Mesh topology: the unique edges of a face array and its edge -> faces CSR table
(:class:`Topology`), each face's neighbours across its edges, and face components.

The passes over the 3F half-edges run block by block (:data:`BLOCK` half-edges at a time): the
temporaries of a block stay in the caches, and the only full-size arrays are the sort's input
and the results, so the time per face stays about flat with the size.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np

from lineart.core.ragged import ranges
from lineart.core.sorting import bits_for
from lineart.core.threads import Background

#: Half-edges per block of the streaming passes (a multiple of 6: whole faces, whole edge
#: pairs): 48k int64 values, 384 KiB, fit a core's L2 cache.
BLOCK = 6 << 13


@dataclass(frozen=True)
class Topology:
    """Unique edges and the edge->face CSR table of a face array (see :class:`~lineart.mesh.model.Mesh`)."""

    edges: np.ndarray
    offsets: np.ndarray
    faces: np.ndarray
    forward: np.ndarray
    face_edges: np.ndarray


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def build_topology(faces: np.ndarray, n_vertices: int) -> Topology:
    """Unique edges and the edge -> faces CSR table of ``faces`` (F, 3) int
    (:func:`topology_and_neighbours`)."""
    return topology_and_neighbours(faces, n_vertices)[0]


def _pack(faces: np.ndarray, vb: int, hb: int, hib: int) -> tuple[np.ndarray, np.ndarray | None]:
    """(3F,) int64 packed half-edges ``(lo, hi's low hib bits, h, forward)`` of ``faces`` (F, 3)
    int, block by block; and, when ``hib < vb``, (3F,) uint8 or uint16 ``hi >> hib`` of every
    half-edge (the bits left out, at most 16)."""
    n_faces = len(faces)
    n_he = 3 * n_faces
    packed = np.empty(n_he, dtype=np.int64)
    hi_top = np.empty(n_he, dtype=np.uint8 if vb - hib <= 8 else np.uint16) if hib < vb else None
    fb = BLOCK // 3
    twice = np.arange(0, 2 * BLOCK, 2, dtype=np.int64)  # 2 h of a block's half-edges, from 0
    low = np.int64((1 << hib) - 1)
    for a in range(0, n_faces, fb):
        b = min(a + fb, n_faces)
        n = 3 * (b - a)
        start_v = np.ascontiguousarray(faces[a:b], dtype=np.int64).reshape(-1)
        end_v = np.empty_like(start_v)  # faces[f, (k + 1) % 3]: the next value, or the face's first
        end_v[:-1] = start_v[1:]
        end_v[2::3] = start_v[0::3]
        hi = np.maximum(start_v, end_v)
        if hi_top is not None:
            np.right_shift(hi, np.int64(hib), out=hi_top[3 * a : 3 * b], casting="unsafe")
        out = packed[3 * a : 3 * b]
        np.minimum(start_v, end_v, out=out)
        out <<= np.int64(hib)
        if hib < vb:
            hi &= low
        out |= hi
        out <<= np.int64(hb + 1)
        idx = np.add(twice[:n], np.int64(6 * a), out=hi)
        idx |= start_v < end_v
        out |= idx
    return packed, hi_top


def _unpack(
    packed: np.ndarray,
    hi_top: np.ndarray | None,
    he: np.ndarray,
    edge_faces: np.ndarray,
    forward: np.ndarray,
    change: np.ndarray,
    bits: tuple[int, int, int],
    p0: int,
    p1: int,
    prev: np.int64,
) -> list[np.ndarray]:
    """The blocked pass over the sorted values at positions ``p0 .. p1`` of
    :func:`topology_and_neighbours`: each half-edge, its face and direction, and whether the key
    changes; when ``hi_top`` is given the exact keys (lo, hi) overwrite ``packed``. ``bits``:
    ``(vb, hb, hib)``; ``prev``: the exact key at ``p0 - 1`` (-1 at 0). Returns the positions
    ``i`` where the exact key descends (``key[i + 1] < key[i]``)."""
    vb, hb, hib = bits
    he_mask = np.int64((1 << hb) - 1)
    low = np.int64((1 << hib) - 1)
    shift = np.int64(hb + 1)
    descents = []
    for p in range(p0, p1, BLOCK):
        q = min(p + BLOCK, p1)
        blk = packed[p:q]
        forward[p:q] = _low_bit(blk)
        h = blk >> np.int64(1)
        h &= he_mask
        he[p:q] = h
        np.floor_divide(h, np.int64(3), out=edge_faces[p:q])
        k = np.right_shift(blk, shift, out=h)
        if hi_top is not None:  # the exact key (lo, hi): sorted by lo already, by hi only within each lo
            ex = np.right_shift(k, np.int64(hib), out=blk)  # blk is read by now
            ex <<= np.int64(vb - hib)
            ex |= np.take(hi_top, he[p:q])
            ex <<= np.int64(hib)
            k &= low
            ex |= k
            k = ex
            if k[0] < prev or (k[1:] < k[:-1]).any():
                descents.append(p + np.flatnonzero(np.concatenate([[k[0] < prev], k[1:] < k[:-1]])) - 1)
        change[p] = k[0] != prev
        np.not_equal(k[1:], k[:-1], out=change[p + 1 : q])
        prev = k[-1]
    return descents


def _edge_rows(src: np.ndarray, src_shift: np.int64, edges: np.ndarray, vb: int, e0: int, e1: int) -> None:
    """Rows ``e0 .. e1`` of the edges of a topology whose every edge has two faces: edge ``e``'s
    key is ``src[2 e] >> src_shift``, ``(lo << vb) | hi``."""
    vmask = np.int64((1 << vb) - 1)
    for e in range(e0, e1, BLOCK // 2):
        f = min(e + BLOCK // 2, e1)
        ek = src[2 * e : 2 * f : 2] >> src_shift
        np.right_shift(ek, np.int64(vb), out=edges[e:f, 0])
        np.bitwise_and(ek, vmask, out=edges[e:f, 1])


def _scatter(both: np.ndarray, he: np.ndarray, edge_faces: np.ndarray, p0: int, p1: int) -> None:
    """For sorted positions ``p0 .. p1`` (even) of a topology whose every edge has two faces:
    ``both[he[p]]`` = the edge id ``p // 2`` (high 32 bits) and the face across (low 32 bits)."""
    for p in range(p0, p1, BLOCK):
        q = min(p + BLOCK, p1)
        value = np.empty(q - p, dtype=np.int64)
        edge_id = np.arange(p // 2, q // 2, dtype=np.int64)
        edge_id <<= np.int64(32)
        np.bitwise_or(edge_id, edge_faces[p + 1 : q : 2], out=value[0::2])
        np.bitwise_or(edge_id, edge_faces[p:q:2], out=value[1::2])
        both[he[p:q]] = value


def _halves(fn: Callable[[int, int], None], a: int, mid: int, b: int, split: bool) -> None:
    """``fn(a, b)``, as ``fn(mid, b)`` in a second thread beside ``fn(a, mid)`` when ``split``."""
    if not split:
        fn(a, b)
        return
    second = Background(fn, mid, b, start=True)
    fn(a, mid)
    second.result()


def topology_and_neighbours(faces: np.ndarray, n_vertices: int, threads: int = 1) -> tuple[Topology, np.ndarray | None]:
    """:func:`build_topology` of ``faces`` (F, 3) int, and when every edge has two faces the
    (F, 3) int32 face across each face edge (as ``face_edges``), else None.

    Half-edge ``h = 3 f + k`` runs from ``faces[f, k]`` to ``faces[f, (k + 1) % 3]``. Each is
    packed into one int64 ``(lo, hi, h, forward)``: its undirected key, its index and its
    direction, so one ``np.sort`` of the values (no argsort, no gather) gives the edges in
    order, their faces ascending within each. Above about 2M faces the vertex ids are too wide
    for all of ``hi`` to fit beside the index: the key then holds its low bits only, and a
    stable sort by the exact key finishes the order, of only the half-edges of the ``lo``
    vertices whose ``hi`` do not all agree with their low bits' order (a few percent). With
    ``threads`` 2 or more, the passes after the sort run in two threads, half the positions
    each (the same arrays).
    """
    faces = np.asarray(faces)
    n_faces = len(faces)
    nv = max(int(n_vertices), 1)
    n_he = 3 * n_faces
    vb, hb = bits_for(nv), bits_for(max(n_he, 1))
    if vb + hb > 62 or 2 * vb > 62 or n_he >= (1 << 31):  # too wide to pack: a lexsort
        return _build_topology_wide(faces), None
    hib = min(vb, 62 - hb - vb)  # bits of hi in the packed key: all of them when they fit
    if vb - hib > 16:  # more than 16 bits of hi left out (about 2**27 faces): a lexsort
        return _build_topology_wide(faces), None
    packed, hi_top = _pack(faces, vb, hb, hib)
    packed.sort()

    # one blocked pass over the sorted values: half-edge, face, direction, the key change and,
    # when hi did not fit whole, the exact keys (lo, hi) and where they descend
    he = np.empty(n_he, dtype=np.int32)
    edge_faces = np.empty(n_he, dtype=np.int64)
    forward = np.empty(n_he, dtype=bool)
    change = np.empty(n_he, dtype=bool)
    # the exact keys overwrite the packed values they come from (read first, block by block):
    # one fewer full-size array to fault in
    key = None if hi_top is None else packed
    he_mask = np.int64((1 << hb) - 1)
    low = np.int64((1 << hib) - 1)
    shift = np.int64(hb + 1)

    # with a second thread: the second half of the positions in it (from a block boundary)
    mid = BLOCK * ((-(-n_he // BLOCK) + 1) // 2)
    split = threads >= 2 and 0 < mid < n_he
    unpack = partial(_unpack, packed, hi_top, he, edge_faces, forward, change, (vb, hb, hib))
    if split:
        k = packed[mid - 1] >> shift
        if hi_top is not None:  # the exact key before mid, from the packed value and hi's top
            h = (packed[mid - 1] >> np.int64(1)) & he_mask
            k = (((k >> np.int64(hib)) << np.int64(vb - hib)) | np.int64(hi_top[h])) << np.int64(hib) | (k & low)
        second = Background(unpack, mid, n_he, np.int64(k), start=True)
        descents = unpack(0, mid, np.int64(-1)) + second.result()
    else:
        descents = unpack(0, n_he, np.int64(-1))
    del hi_top
    if key is not None and descents:  # sort the lo groups that are out of order (few: hi rarely wraps)
        lo_out = np.concatenate(descents)
        lo_out = key[lo_out] >> np.int64(vb)  # ascending (the lo part is sorted): unique by runs
        lo_out = lo_out[np.concatenate([[True], lo_out[1:] != lo_out[:-1]])]
        a = np.searchsorted(key, lo_out << np.int64(vb))
        b = np.searchsorted(key, (lo_out + 1) << np.int64(vb))
        pos = ranges(a, b - a)
        order = pos[np.argsort(key[pos], kind="stable")]
        key[pos], he[pos], forward[pos], edge_faces[pos] = key[order], he[order], forward[order], edge_faces[order]
        del order
        pos = pos[pos > 0]  # the changes inside the groups, again (each group starts with one)
        change[pos] = key[pos] != key[pos - 1]
        del pos
    # the sorted keys: the exact ones, or those packed (with their low hb + 1 bits to drop)
    src, src_shift = (key, np.int64(0)) if key is not None else (packed, shift)
    del key, packed
    # every edge has two faces: the key changes at every even position and at no odd one
    manifold = n_he > 0 and n_he % 2 == 0 and bool(change[0::2].all()) and not change[1::2].any()
    first = np.zeros(0, dtype=np.int64) if manifold else np.flatnonzero(change)
    n_edges = n_he // 2 if manifold else len(first)
    del change
    edges = np.empty((n_edges, 2), dtype=np.int64)
    vmask = np.int64((1 << vb) - 1)
    if manifold:  # every edge has two faces (runs of two): edge e starts at 2 e
        _halves(partial(_edge_rows, src, src_shift, edges, vb), 0, mid // 2, n_edges, split)
        offsets = np.arange(0, n_he + 1, 2, dtype=np.int64)
    else:
        ek = src[first] >> src_shift
        np.right_shift(ek, np.int64(vb), out=edges[:, 0])
        np.bitwise_and(ek, vmask, out=edges[:, 1])
        del ek
        offsets = np.append(first, n_he).astype(np.int64)
    neighbours = None
    if manifold:
        # edge id = position // 2; one scatter writes each half-edge's edge id (high 32 bits)
        # and the face across it (low 32 bits), into the sorted keys' buffer (read by now)
        both = src

        _halves(partial(_scatter, both, he, edge_faces), 0, mid, n_he, split)  # he: a permutation
        del src
        if sys.byteorder == "little":  # the low 32 bits, into the half-edges' buffer (read by now)
            np.copyto(he, both.view(np.int32)[0::2])
        else:  # pragma: no cover - big-endian
            np.copyto(he, both & np.int64(0xFFFFFFFF), casting="unsafe")
        neighbours = he.reshape(n_faces, 3)
        del he
        both >>= np.int64(32)
        face_edges = both
    else:
        face_edges = src  # the sorted keys' buffer, read by now (he is a permutation: all written)
        del src
        run = np.zeros(n_he, dtype=np.int32)
        run[first[1:]] = 1
        np.cumsum(run, out=run)
        face_edges[he] = run
        del run, he
    topo = Topology(
        edges=_readonly(edges),
        offsets=_readonly(offsets),
        faces=_readonly(edge_faces),
        forward=_readonly(forward),
        face_edges=_readonly(face_edges.reshape(n_faces, 3)),
    )
    return topo, neighbours


def _low_bit(a: np.ndarray) -> np.ndarray:
    """(N,) bool: the lowest bit of each value of the int64 array ``a`` (N,)."""
    if sys.byteorder == "little" and a.flags.c_contiguous:
        return (a.view(np.uint8)[::8] & np.uint8(1)).view(bool)
    return (a & 1).astype(bool)


def _build_topology_wide(faces: np.ndarray) -> Topology:
    """:func:`build_topology` for vertex ids too wide to pack: numpy's lexsort."""
    faces = np.asarray(faces, dtype=np.int64)
    n_faces = len(faces)
    start_v = faces.reshape(-1)
    end_v = faces[:, [1, 2, 0]].reshape(-1)
    lo = np.minimum(start_v, end_v)
    hi = np.maximum(start_v, end_v)
    order = np.lexsort((np.arange(len(lo)), hi, lo))
    lo, hi = lo[order], hi[order]
    start = np.ones(len(lo), dtype=bool)
    start[1:] = (lo[1:] != lo[:-1]) | (hi[1:] != hi[:-1])
    first = np.flatnonzero(start)
    face_edges = np.empty(3 * n_faces, dtype=np.int64)
    face_edges[order] = np.cumsum(start) - 1
    return Topology(
        edges=_readonly(np.stack([lo[first], hi[first]], axis=1)),
        offsets=_readonly(np.append(first, len(start)).astype(np.int64)),
        faces=_readonly(order // 3),
        forward=_readonly((start_v < end_v)[order]),
        face_edges=_readonly(face_edges.reshape(n_faces, 3)),
    )


def components(topo: Topology, n_faces: int, neighbours: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Face components through manifold edges and whether each is closed.

    Returns ``(labels (F,) int64, closed (F,) bool)``: a component is closed when none of its
    faces touches a border or non-manifold edge and every manifold edge is traversed in
    opposite directions by its two faces (consistent winding). ``neighbours``: the second
    result of :func:`topology_and_neighbours`, if known."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    val = np.diff(topo.offsets)
    if len(topo.faces) == 2 * len(val) and bool((val == 2).all()):
        found = _manifold_components(topo, n_faces, neighbours)
        if found is not None:
            return found
    i0 = topo.offsets[np.flatnonzero(val == 2)]
    adj = coo_matrix((np.ones(len(i0), np.int8), (topo.faces[i0], topo.faces[i0 + 1])), shape=(n_faces, n_faces))
    ncomp, labels = connected_components(adj, directed=False)
    open_face = np.zeros(n_faces, dtype=bool)
    bad_edges = np.flatnonzero(val != 2)
    if len(bad_edges):  # faces on a border or non-manifold edge belong to open components
        open_face[topo.faces[ranges(topo.offsets[bad_edges], val[bad_edges])]] = True
    inconsistent = topo.forward[i0] == topo.forward[i0 + 1]
    open_face[topo.faces[i0[inconsistent]]] = True
    comp_open = np.bincount(labels, weights=open_face, minlength=ncomp) > 0
    return _readonly(labels.astype(np.int64)), _readonly(~comp_open[labels])


def manifold_neighbours(topo: Topology, n_faces: int) -> np.ndarray:
    """(F, 3) the face across each face edge (as ``face_edges``) of a topology whose every edge
    has two faces (int32 when ids fit)."""
    ef = topo.faces
    pair = (ef[0::2] + ef[1::2]).astype(np.int32 if n_faces < (1 << 31) // 3 else np.int64)
    nbr = np.take(pair, topo.face_edges)  # the face across each edge: pair - self
    nbr -= np.arange(n_faces, dtype=nbr.dtype)[:, None]
    return nbr


def _manifold_components(
    topo: Topology, n_faces: int, neighbours: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`components` when every edge has two faces. The face graph is then each face's
    three neighbours, a symmetric CSR matrix with rows of three built without a COO
    conversion; its strongly connected components are the components, found without the
    transpose that an undirected search builds. Labels are numbered by their lowest face, as
    an undirected search numbers them. None when a face has the same neighbour across two of
    its edges (scipy 1.17's strong search does not return on a row with a repeated column)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components

    ef = topo.faces
    nbr = manifold_neighbours(topo, n_faces) if neighbours is None else neighbours
    twice = nbr[:, 0] == nbr[:, 1]
    twice |= nbr[:, 1] == nbr[:, 2]
    twice |= nbr[:, 2] == nbr[:, 0]
    if twice.any():  # two faces share two edges (the same vertices): scipy's strong search
        return None  # loops on a row that names a neighbour twice
    del twice
    indptr = np.arange(0, 3 * n_faces + 1, 3, dtype=nbr.dtype)
    weights = np.broadcast_to(np.float64(1.0), (3 * n_faces,))  # unread by the search: no array
    graph = csr_matrix((weights, nbr.reshape(-1), indptr), shape=(n_faces, n_faces))
    # a breadth-first search from face 0 that reaches every face proves one component, in
    # less than half the time of the strong search (run only when it does not)
    if n_faces == 0 or len(breadth_first_order(graph, 0, directed=True, return_predecessors=False)) == n_faces:
        ncomp, labels = 1, np.zeros(n_faces, dtype=np.int64)
    else:
        ncomp, labels = connected_components(graph, directed=True, connection="strong")
        if ncomp == 1:
            labels = np.zeros(n_faces, dtype=np.int64)
        else:  # number the components by their lowest face
            lowest = np.full(ncomp, n_faces, dtype=np.int64)
            np.minimum.at(lowest, labels, np.arange(n_faces, dtype=np.int64))
            rank = np.empty(ncomp, dtype=np.int64)
            rank[np.argsort(lowest)] = np.arange(ncomp)
            labels = rank[labels]
    del graph
    inconsistent = np.flatnonzero(topo.forward[0::2] == topo.forward[1::2])
    if len(inconsistent) == 0:
        return _readonly(labels), _readonly(np.ones(n_faces, dtype=bool))
    comp_open = np.zeros(ncomp, dtype=bool)
    comp_open[labels[ef[2 * inconsistent]]] = True
    return _readonly(labels), _readonly(~comp_open[labels])
