"""Where the mesh passes through itself: pierce points and intersection lines (view-independent).

One ray along every mesh edge, bounded by its length and continued past each hit, finds every
point where an edge pierces a face (:func:`pierce_events`). Those events serve twice:

* visibility splits candidate edges at them (an edge that goes into a surface is visible on one
  side of the pierce point only);
* two events on the same pair of faces ``(f, g)`` (an edge of ``f`` through ``g`` and an edge of
  ``g`` through ``f``, or two edges of one through the other) are the two ends of the segment
  ``f`` and ``g`` have in common: together these segments are the intersection curves
  (:func:`intersection_segments`), chained through the shared events.

Hits on faces that share a vertex with the edge are not piercings (coplanar fans and grazing
neighbours would otherwise report false hits).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lineart.core.ragged import ranges
from lineart.mesh.model import Mesh


@dataclass(frozen=True)
class PierceEvents:
    """Points where mesh edges pass through faces.

    ``edge`` (M,) int64 mesh edge id, sorted; ``face`` (M,) int64 the pierced face; ``lam`` (M,)
    float64 parameter along the edge (0 at ``edges[e, 0]``); ``point`` (M, 3) float64 world."""

    edge: np.ndarray
    face: np.ndarray
    lam: np.ndarray
    point: np.ndarray

    def __len__(self) -> int:
        return len(self.edge)


#: Edges per block of :func:`pierce_events`: a block's rays, lifts, gathers and refinement stay
#: in the caches; the blocks are shared out over the occluder's threads.
PIERCE_BLOCK = 1 << 15
#: Smaller meshes still share their edges out, in blocks of at least this many.
MIN_BLOCK = 1 << 12


def pierce_events(
    mesh: Mesh, occluder: Any, edge_ids: np.ndarray | None = None, rounds: int = 32, block: int = PIERCE_BLOCK
) -> PierceEvents:
    """Every point where an edge (all of them, or ``edge_ids``) passes through a face.

    ``occluder``: the mesh's :class:`lineart.visibility.Occluder`. Each edge's ray runs a hair
    (4e-6 of the model size) above its own faces, along their mean normal, so it is not in
    their plane: in-plane rays make Embree report hits on the edge's own fan. Hits are refined
    in float64 against the pierced face's plane.

    The edges go ``block`` at a time (each block's arrays stay in the caches; smaller blocks for
    small meshes, so each thread has several), the blocks shared out over ``occluder.threads``
    threads. Every row's result is its own, so the events are the
    same whatever the block size or thread count: sorted by edge, then ``lam``, then the round
    (hit after hit along the ray) that found them."""
    from lineart.core.threads import parallel_blocks

    ids = np.arange(len(mesh.edges)) if edge_ids is None else np.asarray(edge_ids, dtype=np.int64)
    _ = mesh.edge_pairs, mesh.face_normals  # cached here, not raced for by the threads
    n = len(ids)
    block = max(1, min(block, max(MIN_BLOCK, -(-n // (4 * occluder.threads)))))  # 4 per thread at least
    starts = list(range(0, n, block))
    parts = parallel_blocks(
        lambda k: _pierce_block(mesh, occluder, ids, edge_ids is None, starts[k], min(starts[k] + block, n), rounds),
        len(starts),
        occluder.threads,
    )
    if sum(len(p[0]) for p in parts) == 0:
        z = np.zeros(0, dtype=np.int64)
        return PierceEvents(z, z, np.zeros(0), np.zeros((0, 3)))
    i, f, lam, k = (np.concatenate([p[c] for p in parts]) for c in range(4))
    if n > 1 and not bool((ids[1:] > ids[:-1]).all()):
        # each block is sorted; across blocks only strictly increasing ids are: the order of one
        # pass over all rows (edge, lam, round, then row), as the blocks' own sort has it
        order = np.lexsort((i, k, lam, ids[i]))
        i, f, lam = i[order], f[order], lam[order]
    V, E = mesh.vertices, mesh.edges[ids[i]]
    return PierceEvents(ids[i], f, lam, V[E[:, 0]] + lam[:, None] * (V[E[:, 1]] - V[E[:, 0]]))


def _pierce_block(
    mesh: Mesh, occluder: Any, ids: np.ndarray, all_edges: bool, a: int, b: int, rounds: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The pierce events of rows ``a:b`` of ``ids``: ``(row, face, lam, round)``, sorted by row,
    then ``lam`` (ties in round order); rows are indices into ``ids``."""
    E = mesh.edges[a:b] if all_edges else mesh.edges[ids[a:b]]
    # rays in Embree's normalized frame, float32 throughout
    vn = occluder.vertices32
    a32 = np.take(vn, E[:, 0], axis=0)  # take: several times faster than fancy row indexing
    d32 = np.take(vn, E[:, 1], axis=0)
    d32 -= a32
    len32 = np.sqrt(np.einsum("ij,ij->i", d32, d32))
    d32 /= np.maximum(len32, np.float32(1e-30))[:, None]
    eps = np.float32(1e-6)  # normalized units: 1e-6 of the bounding-box diagonal
    pairs = mesh.edge_pairs
    f0 = pairs.f0[a:b] if all_edges else pairs.f0[ids[a:b]]
    f1 = pairs.f1[a:b] if all_edges else pairs.f1[ids[a:b]]
    N = mesh.face_normals
    lift = np.take(N, f0, axis=0).astype(np.float32)
    # twice n0 where there is one face: same direction
    lift += np.take(N, np.where(f1 >= 0, f1, f0), axis=0).astype(np.float32)
    lift_len = np.sqrt(np.einsum("ij,ij->i", lift, lift))
    flat = lift_len <= 1e-3  # a knife edge: its two faces back to back
    if flat.any():
        lift[flat] = N[f0[flat]].astype(np.float32)
        lift_len[flat] = 1.0
    lift /= lift_len[:, None]
    a32 += (4 * eps) * lift
    del lift
    idx = np.flatnonzero(len32 > 4 * eps)
    t0 = np.full(len(idx), eps, dtype=np.float32)
    F = mesh.faces
    out_i: list[np.ndarray] = []
    out_f: list[np.ndarray] = []
    out_k: list[np.ndarray] = []
    for k in range(rounds):
        whole = k == 0 and len(idx) == len(len32)  # the first round, every edge: no gathers
        tmax = (len32 if whole else len32[idx]) - eps
        live = tmax > t0
        if not live.all():
            idx, t0, tmax = idx[live], t0[live], tmax[live]
            whole = False
        if len(idx) == 0:
            break
        a_i, d_i = (a32, d32) if whole else (a32[idx], d32[idx])
        o = a_i + t0[:, None] * d_i
        prim, th = occluder._run(o, np.ascontiguousarray(d_i), np.ascontiguousarray(tmax - t0))
        hit = prim >= 0
        idx, t0, face, th = idx[hit], t0[hit], prim[hit].astype(np.int64), th[hit]
        fv = F[face]
        touches = (fv == E[idx, 0:1]).any(1) | (fv == E[idx, 1:2]).any(1)
        out_i.append(idx[~touches])
        out_f.append(face[~touches])
        out_k.append(np.full(len(out_i[-1]), k, dtype=np.int64))
        t0 = t0 + th + eps
    i = np.concatenate(out_i) if out_i else np.zeros(0, dtype=np.int64)
    if len(i) == 0:
        z = np.zeros(0, dtype=np.int64)
        return z, z, np.zeros(0), z
    f, rnd = np.concatenate(out_f), np.concatenate(out_k)
    # exact, in float64: the edge's line against the pierced face's plane
    V = mesh.vertices
    p = V[E[i, 0]]
    d = V[E[i, 1]] - p
    n = N[f]
    den = np.einsum("ij,ij->i", n, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.einsum("ij,ij->i", n, V[F[f, 0]] - p) / den
    ok = np.isfinite(lam) & (lam > 0) & (lam < 1)
    i, f, lam, rnd = i[ok], f[ok], lam[ok], rnd[ok]
    order = np.lexsort((lam, i))
    return i[order] + a, f[order], lam[order], rnd[order]


@dataclass(frozen=True)
class IntersectionSegments:
    """Segments of the intersection curves: ``world`` (S, 2, 3) float64, ``faces`` (S, 2) int64
    the two faces crossing there, ``events`` (S, 2) int64 index into the :class:`PierceEvents`
    at each end (segments sharing an event continue each other)."""

    world: np.ndarray
    faces: np.ndarray
    events: np.ndarray

    def __len__(self) -> int:
        return len(self.world)


def intersection_segments(mesh: Mesh, events: PierceEvents) -> IntersectionSegments:
    """Group pierce events by the pair of faces they belong to; pairs with exactly two events
    are intersection segments (degenerate contacts with one or 3+ events are left out)."""
    if len(events) == 0:
        return IntersectionSegments(np.zeros((0, 2, 3)), np.zeros((0, 2), np.int64), np.zeros((0, 2), np.int64))
    off = mesh.edge_face_offsets
    counts = off[events.edge + 1] - off[events.edge]
    inc = ranges(off[events.edge], counts)
    ev_id = np.repeat(np.arange(len(events)), counts)
    f = mesh.edge_faces[inc]
    g = events.face[ev_id]
    lo, hi = np.minimum(f, g), np.maximum(f, g)
    key = lo * np.int64(mesh.n_faces) + hi
    order = np.lexsort((ev_id, key))
    key, ev_id, lo, hi = key[order], ev_id[order], lo[order], hi[order]
    start = np.ones(len(key), dtype=bool)
    start[1:] = key[1:] != key[:-1]
    first = np.flatnonzero(start)
    count = np.diff(np.append(first, len(key)))
    two = first[count == 2]
    e0, e1 = ev_id[two], ev_id[two + 1]
    world = np.stack([events.point[e0], events.point[e1]], axis=1)
    ok = np.linalg.norm(world[:, 1] - world[:, 0], axis=1) > 1e-9 * mesh.scale
    return IntersectionSegments(world[ok], np.stack([lo[two], hi[two]], axis=1)[ok], np.stack([e0, e1], axis=1)[ok])
