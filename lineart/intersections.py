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

import numpy as np

from .mesh import Mesh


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


def pierce_events(mesh: Mesh, occluder, edge_ids: np.ndarray | None = None, rounds: int = 32) -> PierceEvents:
    """Every point where an edge (all of them, or ``edge_ids``) passes through a face.

    ``occluder``: the mesh's :class:`lineart.visibility.Occluder`."""
    E = mesh.edges if edge_ids is None else mesh.edges[edge_ids]
    ids = np.arange(len(mesh.edges)) if edge_ids is None else np.asarray(edge_ids)
    a = mesh.vertices[E[:, 0]]
    b = mesh.vertices[E[:, 1]]
    d = b - a
    length = np.linalg.norm(d, axis=1)
    dirs = d / np.maximum(length, 1e-300)[:, None]
    eps = 1e-6 * mesh.scale
    idx = np.flatnonzero(length > 4 * eps)
    t0 = np.full(len(idx), eps)
    F = mesh.faces
    out_i: list[np.ndarray] = []
    out_f: list[np.ndarray] = []
    out_t: list[np.ndarray] = []
    for _ in range(rounds):
        tmax = length[idx] - eps
        live = tmax > t0
        idx, t0, tmax = idx[live], t0[live], tmax[live]
        if len(idx) == 0:
            break
        face, th = occluder.intersect(a[idx] + t0[:, None] * dirs[idx], dirs[idx], tmax - t0)
        hit = face >= 0
        idx, t0, face, th = idx[hit], t0[hit], face[hit], th[hit]
        fv = F[face]
        touches = (fv == E[idx, 0:1]).any(1) | (fv == E[idx, 1:2]).any(1)
        t_hit = t0 + th
        real = ~touches
        out_i.append(idx[real])
        out_f.append(face[real])
        out_t.append(t_hit[real])
        t0 = t_hit + eps
    if not out_i:
        z = np.zeros(0, dtype=np.int64)
        return PierceEvents(z, z, np.zeros(0), np.zeros((0, 3)))
    i = np.concatenate(out_i)
    f = np.concatenate(out_f)
    t = np.concatenate(out_t)
    order = np.lexsort((t, ids[i]))
    i, f, t = i[order], f[order], t[order]
    lam = t / length[i]
    return PierceEvents(ids[i], f, lam, a[i] + t[:, None] * dirs[i])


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
    inc = np.repeat(off[events.edge] - np.cumsum(counts) + counts, counts) + np.arange(counts.sum())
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
    return IntersectionSegments(world[ok], np.stack([lo[two], hi[two]], axis=1)[ok],
                                np.stack([e0, e1], axis=1)[ok])
