"""Stage 4: exact visibility of classified edges, by splitting then ray casting.

The visibility of an edge can only change where its image crosses an occluding contour
(silhouette, border or non-manifold edge) or where the edge pierces a surface. ``resolve``

1. clips each candidate edge at the near plane and to the image rectangle;
2. splits it at every image-space crossing with an occluding contour (pairs found with a
   shapely STR-tree over the projected segments, never all pairs) and at every point where it
   pierces the mesh (rays cast along the edge, bounded by its length);
3. decides each piece with one ray from the eye to the piece's image midpoint (perspective
   correct), ignoring hits on the edge's own faces and grazing hits on faces around its ends
   within a small depth tolerance (a silhouette lies on its own surface);
4. counts, where asked, the sheets in front of a piece (quantitative invisibility, QI): hits on
   front-facing faces of closed components and on any face of open components.

Then :func:`perceptible` keeps what the image shows as a line at the drawing's resolution (the
test of the per-pixel reference, on the pixel-centre pairs each piece passes between), and
:func:`drop_redundant_folds` removes image-space folds that only double an outline.

All rays go through one :class:`Occluder` (one Embree scene per mesh, in a normalized frame so
float32 precision is relative to the model, reused for every test and every view).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from lineart.core.camera import Camera
from lineart.lines.edges import OCCLUDING_TYPES, EdgeSet, primary_layer
from lineart.lines.intersections import PierceEvents
from lineart.mesh.model import Mesh

class Occluder:
    """One Embree scene over a mesh, in a normalized frame (centre 0, diagonal 1).

    ``vertices32`` (V, 3) float32 are the mesh vertices in that frame; ``to_unit(p)`` maps world
    points into it. Queries are split over threads (embreex releases the GIL while tracing)."""

    def __init__(self, mesh: Mesh) -> None:
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        self.mesh = mesh
        self.centre = (mesh.bounds[0] + mesh.bounds[1]) / 2.0
        self.unit = 1.0 / mesh.scale  # world -> normalized
        self.vertices32 = ((mesh.vertices - self.centre) * self.unit).astype(np.float32)
        self._scene = rtcore_scene.EmbreeScene()
        TriangleMesh(scene=self._scene, vertices=self.vertices32, indices=mesh.faces.astype(np.int32))
        # Embree builds its BVH on the first query: do it now, so the cost is paid (and timed) here
        self._scene.run(np.zeros((1, 3), np.float32), np.array([[0.0, 0.0, 1.0]], np.float32))
        self._threads = max(1, min(4, os.cpu_count() or 1))

    def _run(self, o: np.ndarray, d: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        res = self._scene.run(o, d, dists=dist, output=1)
        return res["primID"], res["tfar"]

    def cast_normalized(self, o: np.ndarray, d: np.ndarray,
                        dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """First hits in the normalized frame: ``o``, ``d`` (N, 3) float32 (``d`` unit), ``dist``
        (N,) float32 limits. Returns ``(prim (N,) int32, -1 for none; tfar (N,) float32)``."""
        n = len(o)
        if n == 0:
            return np.zeros(0, np.int32), np.zeros(0, np.float32)
        o = np.ascontiguousarray(o, dtype=np.float32)
        d = np.ascontiguousarray(d, dtype=np.float32)
        dist = np.ascontiguousarray(dist, dtype=np.float32)
        parts = self._threads if n >= 65536 else 1
        bounds = np.linspace(0, n, parts + 1).astype(np.int64)
        chunks = list(zip(bounds[:-1], bounds[1:]))
        if len(chunks) > 1:
            with ThreadPoolExecutor(len(chunks)) as pool:
                results = list(pool.map(lambda c: self._run(o[c[0]:c[1]], d[c[0]:c[1]], dist[c[0]:c[1]]), chunks))
            return np.concatenate([r[0] for r in results]), np.concatenate([r[1] for r in results])
        return self._run(o, d, dist)

    def intersect(self, origins: np.ndarray, directions: np.ndarray,
                  tfar: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """First hits of rays. ``origins`` (N, 3) world, ``directions`` (N, 3) unit, ``tfar``
        (N,) world distance limit. Returns ``(face (N,) int64, -1 for none; t (N,) world)``."""
        o = (np.asarray(origins, dtype=np.float64) - self.centre) * self.unit
        dist = np.minimum(np.asarray(tfar, dtype=np.float64) * self.unit, 3.0e38)
        prim, tf = self.cast_normalized(o, directions, dist)
        hit = prim >= 0
        face = np.where(hit, prim, -1).astype(np.int64)
        t = np.where(hit, tf.astype(np.float64) / self.unit, np.inf)
        return face, t


@dataclass(frozen=True)
class Candidates:
    """Line candidates for one camera: classified mesh edges and intersection segments.

    * ``world`` (K, 2, 3) float64 end points;
    * ``types`` (K,) uint8 :class:`~lineart.edges.EdgeType` mask;
    * ``edge`` (K,) int64 mesh edge id (-1 for an intersection segment); mesh edges come first,
      in ascending edge order;
    * ``verts`` (K, 2) int64 mesh vertex ids of the ends (-1 where an end is not a vertex);
    * ``own`` (K, 2) int64 faces the line lies on (-1: none), never counted as occluders;
    * ``nodes`` (K, 2) int64 end-point ids for chaining (vertex ids, or ids >= V of events);
    * ``node_base`` first id free for split points.
    """

    world: np.ndarray
    types: np.ndarray
    edge: np.ndarray
    verts: np.ndarray
    own: np.ndarray
    nodes: np.ndarray
    node_base: int

    def __len__(self) -> int:
        return len(self.types)

    @staticmethod
    def build(mesh: Mesh, edges: EdgeSet, segments=None, events_count: int = 0) -> "Candidates":
        """Candidates from classified mesh edges and (optionally) intersection segments."""
        from lineart.lines.edges import EdgeType

        ev = mesh.edges[edges.edge]
        world = mesh.vertices[ev]
        types = edges.types
        edge = edges.edge
        verts = ev
        own = edges.wedge
        nodes = ev
        n_v = len(mesh.vertices)
        if segments is not None and len(segments):
            s = len(segments)
            world = np.concatenate([world, segments.world])
            types = np.concatenate([types, np.full(s, int(EdgeType.INTERSECTION), dtype=np.uint8)])
            edge = np.concatenate([edge, np.full(s, -1, dtype=np.int64)])
            verts = np.concatenate([verts, np.full((s, 2), -1, dtype=np.int64)])
            own = np.concatenate([own, segments.faces])
            nodes = np.concatenate([nodes, n_v + segments.events])
        return Candidates(world, types, edge, verts, own, nodes, n_v + int(events_count))


@dataclass(frozen=True)
class Strokes:
    """Pieces of candidate edges with their visibility, for one camera.

    * ``source`` (N,) int64 index into the :class:`Candidates` rows;
    * ``edge`` (N,) int64 mesh edge id (-1: intersection segment); ``types`` (N,) uint8 type mask; ``layer`` (N,) int8
      index into :data:`lineart.edges.LINE_LAYERS`;
    * ``lam`` (N, 2) float64 piece range as the parameter along the edge (0 at ``edges[e, 0]``);
    * ``world`` (N, 2, 3) float64 end points; ``px`` (N, 2, 2) float64 end points in pixels;
    * ``qi`` (N,) int16 quantitative invisibility (0 visible; capped at the asked depth);
    * ``nodes`` (N, 2) int64 end-point ids for chaining: a mesh vertex id where the piece ends
      at an edge end, else a unique id (>= number of vertices) shared only by the two pieces
      meeting at that split point.
    """

    source: np.ndarray
    edge: np.ndarray
    types: np.ndarray
    layer: np.ndarray
    lam: np.ndarray
    world: np.ndarray
    px: np.ndarray
    qi: np.ndarray
    nodes: np.ndarray

    def __len__(self) -> int:
        return len(self.edge)

    def select(self, mask: np.ndarray) -> "Strokes":
        """The pieces where ``mask`` is true (a new :class:`Strokes`)."""
        return Strokes(**{k: getattr(self, k)[mask] for k in self.__dataclass_fields__})

    @staticmethod
    def concatenate(items: "Sequence[Strokes]") -> "Strokes":
        """The pieces of all ``items`` in order (node ids are taken as they are)."""
        return Strokes(**{k: np.concatenate([getattr(x, k) for x in items]) for k in Strokes.__dataclass_fields__})


def _lam_from_image(mu: np.ndarray, z0: np.ndarray, z1: np.ndarray, perspective: bool) -> np.ndarray:
    """Image parameter ``mu`` on a projected segment -> 3D parameter (depths ``z0``, ``z1``)."""
    if not perspective:
        return mu
    den = (1.0 - mu) * z1 + mu * z0
    return np.where(den > 0, mu * z0 / np.where(den > 0, den, 1.0), mu)


def _liang_barsky(q0: np.ndarray, q1: np.ndarray, w: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Clip 2D segments q0->q1 (N, 2) to [0, w] x [0, h]: returns (mu0, mu1); empty if mu0 >= mu1."""
    d = q1 - q0
    mu0 = np.zeros(len(q0))
    mu1 = np.ones(len(q0))
    for p, qv in ((-d[:, 0], q0[:, 0]), (d[:, 0], w - q0[:, 0]), (-d[:, 1], q0[:, 1]), (d[:, 1], h - q0[:, 1])):
        par = p == 0
        with np.errstate(divide="ignore", invalid="ignore"):
            r = qv / p
        mu0 = np.where(~par & (p < 0), np.maximum(mu0, r), mu0)
        mu1 = np.where(~par & (p > 0), np.minimum(mu1, r), mu1)
        outside = par & (qv < 0)
        mu1 = np.where(outside, -1.0, mu1)
    return mu0, mu1


def clip_to_view(camera: Camera, world: np.ndarray, near: float, ca: np.ndarray | None = None,
                 cb: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clip segments ``world`` (K, 2, 3) to the near plane (depth ``near``, world units) and to
    the image rectangle. Returns ``(index of the surviving segments (M,), parameters lo (M,),
    hi (M,))`` along each segment (0 at ``world[:, 0]``, perspective-correct). ``ca``, ``cb``:
    the ends' camera coordinates, if already known."""
    if ca is None:
        ca = camera.camera_coords(world[:, 0])
    if cb is None:
        cb = camera.camera_coords(world[:, 1])
    za, zb = ca[:, 2], cb[:, 2]
    dz = zb - za
    with np.errstate(divide="ignore", invalid="ignore"):
        lam_near = (near - za) / dz
    lo = np.clip(np.where(za >= near, 0.0, np.where(dz > 0, lam_near, 2.0)), 0.0, 1.0)
    hi = np.clip(np.where(zb >= near, 1.0, np.where(dz < 0, lam_near, -1.0)), 0.0, 1.0)
    alive = hi > lo
    # Liang-Barsky on the projected, near-clipped segment
    c0 = ca + lo[:, None] * (cb - ca)
    c1 = ca + hi[:, None] * (cb - ca)
    q0, q1 = camera.project_camera(c0), camera.project_camera(c1)
    bad = ~(np.isfinite(q0).all(1) & np.isfinite(q1).all(1))
    q0[bad] = 0.0
    q1[bad] = 0.0
    alive &= ~bad
    mu0, mu1 = _liang_barsky(q0, q1, float(camera.width), float(camera.height))
    alive &= mu1 > mu0
    persp = camera.perspective
    l0 = lo + _lam_from_image(mu0, c0[:, 2], c1[:, 2], persp) * (hi - lo)
    l1 = lo + _lam_from_image(mu1, c0[:, 2], c1[:, 2], persp) * (hi - lo)
    keep = np.flatnonzero(alive & (l1 > l0))
    return keep, l0[keep], l1[keep]


def resolve(mesh: Mesh, cands: Candidates, camera: Camera, occluder: Occluder, *,
            events: PierceEvents | None = None, max_qi: int = 0,
            timings: dict[str, float] | None = None) -> Strokes:
    """Split candidates where visibility can change and decide every piece by rays.

    ``events``: pierce points of mesh edges (:func:`lineart.intersections.pierce_events`); mesh
    edge candidates are split there. ``max_qi``: 0 decides visible / hidden only (hidden pieces
    get ``qi = 1``); ``N > 0`` counts the sheets in front up to ``N + 1``. ``timings``: if given,
    seconds per sub-step are added to it (``split``, ``pieces``, ``rays``).
    """
    clock = _Clock(timings)
    a, b = cands.world[:, 0], cands.world[:, 1]
    ca, cb = camera.camera_coords(a), camera.camera_coords(b)
    near = mesh.near_depth

    # ---- 1-2. near-plane and image clip
    cand, L0, L1 = clip_to_view(camera, cands.world, near, ca, cb)
    persp = camera.perspective
    dz = cb[:, 2] - ca[:, 2]
    P0 = camera.project_camera(ca[cand] + L0[:, None] * (cb[cand] - ca[cand]))
    P1 = camera.project_camera(ca[cand] + L1[:, None] * (cb[cand] - ca[cand]))
    Z0 = ca[cand, 2] + L0 * dz[cand]
    Z1 = ca[cand, 2] + L1 * dz[cand]
    cv = cands.verts[cand]

    # ---- 3. image-space crossings with occluding contours
    split_c, split_l = _crossings(cands.types[cand], cv, P0, P1, Z0, Z1, L0, L1, persp,
                                  extra=_near_cuts(mesh, camera, near))
    # ---- 4. pierce points of the mesh edges among the candidates
    pc, pl = _event_splits(cands.edge[cand], events, L0, L1)
    clock("split")
    # ---- 5. pieces between consecutive split parameters
    all_c = np.concatenate([np.arange(len(cand)), np.arange(len(cand)), split_c, pc])
    all_l = np.concatenate([L0, L1, split_l, pl])
    is_split = np.concatenate([np.zeros(2 * len(cand), bool), np.ones(len(split_c) + len(pc), bool)])
    order = np.lexsort((all_l, all_c))
    all_c, all_l, is_split = all_c[order], all_l[order], is_split[order]
    # drop split points within 1e-3 px of the previous point on the same edge (tiny pieces);
    # the clip ends of an edge are always kept, a split close to its end goes instead
    seg_px = np.linalg.norm(P1 - P0, axis=1) / np.maximum(L1 - L0, 1e-300)
    close = np.zeros(len(all_c), dtype=bool)
    close[1:] = (all_c[1:] == all_c[:-1]) & ((all_l[1:] - all_l[:-1]) * seg_px[all_c[1:]] < 1e-3)
    before_end = np.zeros(len(all_c), dtype=bool)
    before_end[:-1] = close[1:] & ~is_split[1:]
    keep = ~(is_split & (close | before_end))
    all_c, all_l = all_c[keep], all_l[keep]
    start = np.ones(len(all_c), dtype=bool)
    start[1:] = all_c[1:] != all_c[:-1]
    piece_from = np.flatnonzero(~np.append(start[1:], True))  # index i where i and i+1 share an edge
    pcand = all_c[piece_from]
    pl0, pl1 = all_l[piece_from], all_l[piece_from + 1]
    # ---- 6. one ray per piece, at the image midpoint (perspective-correct parameter)
    src = cand[pcand]
    zi = ca[src, 2] + pl0 * dz[src]
    zj = ca[src, 2] + pl1 * dz[src]
    lm = pl0 + _lam_from_image(np.full(len(pl0), 0.5), zi, zj, persp) * (pl1 - pl0)
    mid = a[src] + lm[:, None] * (b[src] - a[src])
    clock("pieces")
    grazed = np.zeros(len(mid), dtype=bool)
    qi = _qi(mesh, occluder, camera, mid, cands.verts[src], cands.own[src], max_qi, grazed=grazed)
    base = np.int64(cands.node_base)
    start_id = np.where(pl0 <= 0.0, cands.nodes[src, 0], base + piece_from)
    end_id = np.where(pl1 >= 1.0, cands.nodes[src, 1], base + piece_from + 1)
    adjacent = np.zeros(len(pcand), dtype=bool)  # the next piece goes on from this one
    adjacent[:-1] = (pcand[1:] == pcand[:-1]) & (piece_from[1:] == piece_from[:-1] + 1)
    # ---- 6b. a piece decided by ignoring a grazing hit (a face around an end vertex) may sink
    # behind that face along the way: such pieces are decided per pixel-long sub-piece
    g = np.flatnonzero(grazed)
    piece_px = np.zeros(len(pcand))
    piece_px[g] = np.linalg.norm(camera.project(a[src[g]] + pl1[g, None] * (b[src[g]] - a[src[g]]))[0]
                                 - camera.project(a[src[g]] + pl0[g, None] * (b[src[g]] - a[src[g]]))[0], axis=1)
    sub = grazed & (piece_px > GRAZE_STEP_PX)
    if sub.any():
        count = np.where(sub, np.clip(np.ceil(piece_px / GRAZE_STEP_PX), 2, GRAZE_MAX_SUB), 1).astype(np.int64)
        owner = np.repeat(np.arange(len(pcand)), count)
        k = np.arange(len(owner)) - np.repeat(np.cumsum(count) - count, count)
        last_k = k == count[owner] - 1

        def par(o: np.ndarray, mu: np.ndarray) -> np.ndarray:  # image parameter in piece o -> edge parameter
            return pl0[o] + _lam_from_image(mu, zi[o], zj[o], persp) * (pl1 - pl0)[o]

        s_l0, s_l1 = par(owner, k / count[owner]), par(owner, (k + 1) / count[owner])
        s_qi = qi[owner].copy()
        split = np.flatnonzero(sub[owner])
        o, so = owner[split], src[owner[split]]
        s_mid = a[so] + par(o, (k[split] + 0.5) / count[o])[:, None] * (b[so] - a[so])
        s_qi[split] = _qi(mesh, occluder, camera, s_mid, cands.verts[so], cands.own[so], max_qi)
        new_id = base + len(all_l) + np.arange(len(owner))  # the end of sub-piece i, when inside
        s_start = np.where(k == 0, start_id[owner], np.roll(new_id, 1))
        s_end = np.where(last_k, end_id[owner], new_id)
        adjacent = np.where(last_k, adjacent[owner], True)
        pcand, pl0, pl1, qi, start_id, end_id = pcand[owner], s_l0, s_l1, s_qi, s_start, s_end
    clock("rays")
    # ---- 7. merge consecutive pieces of one candidate with equal qi
    brk = np.ones(len(pcand), dtype=bool)
    brk[1:] = ~adjacent[:-1] | (qi[1:] != qi[:-1])
    first = np.flatnonzero(brk)
    lastp = (np.append(first[1:], len(pcand)) - 1)[:len(first)].astype(np.int64)
    rsrc = cand[pcand[first]]
    r_l0, r_l1 = pl0[first], pl1[lastp]
    node0 = start_id[first]
    node1 = end_id[lastp]
    wa = a[rsrc] + r_l0[:, None] * (b[rsrc] - a[rsrc])
    wb = a[rsrc] + r_l1[:, None] * (b[rsrc] - a[rsrc])
    px = np.stack([camera.project(wa)[0], camera.project(wb)[0]], axis=1)
    return Strokes(
        source=rsrc, edge=cands.edge[rsrc], types=cands.types[rsrc],
        layer=primary_layer(cands.types[rsrc]), lam=np.stack([r_l0, r_l1], axis=1),
        world=np.stack([wa, wb], axis=1), px=px, qi=qi[first].astype(np.int16),
        nodes=np.stack([node0, node1], axis=1),
    )


#: Pieces decided by ignoring a grazing hit are re-decided in sub-pieces of about this many pixels.
GRAZE_STEP_PX = 1.0
#: ... but in at most this many sub-pieces.
GRAZE_MAX_SUB = 64


def _event_splits(edge: np.ndarray, events: PierceEvents | None, L0: np.ndarray,
                  L1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pierce events on the (clipped) candidates: ``(candidate index (M,), parameter (M,))``."""
    if events is None or len(events) == 0 or len(edge) == 0:
        return np.zeros(0, np.int64), np.zeros(0)
    is_mesh = edge >= 0
    idx = np.flatnonzero(is_mesh)
    if len(idx) == 0:  # only intersection segments in view
        return np.zeros(0, np.int64), np.zeros(0)
    keys = edge[idx]  # ascending: mesh edges come first and sorted
    pos = np.searchsorted(keys, events.edge)
    pos_c = np.minimum(pos, max(len(keys) - 1, 0))
    found = (len(keys) > 0) & (keys[pos_c] == events.edge)
    c = idx[pos_c[found]]
    lam = events.lam[found]
    inside = (lam > L0[c]) & (lam < L1[c])
    return c[inside], lam[inside]


class _Clock:
    """Adds the seconds since the last call to ``timings[name]`` (no-op without a dict)."""

    def __init__(self, timings: dict[str, float] | None) -> None:
        import time

        self._time = time.perf_counter
        self.timings = timings
        self.last = self._time()

    def __call__(self, name: str) -> None:
        now = self._time()
        if self.timings is not None:
            self.timings[name] = self.timings.get(name, 0.0) + now - self.last
        self.last = now


def segment_crossings(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray,
                      tol_px: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Where image segments ``a0 -> a1`` cross ``b0 -> b1`` (all (N, 2) pixels), pairwise.

    Returns ``(ok (N,) bool, s (N,))``: the crossing lies strictly inside segment a (more than
    ``tol_px`` from its ends) and on segment b, ends included (a segment b ending on a counts),
    at parameter ``s`` along a. Parallel pairs never cross."""
    r = a1 - a0
    u = b1 - b0
    den = r[:, 0] * u[:, 1] - r[:, 1] * u[:, 0]
    qp = b0 - a0
    lr = np.linalg.norm(r, axis=1)
    lu = np.linalg.norm(u, axis=1)
    ok = np.abs(den) > 1e-12 * lr * lu
    dd = np.where(ok, den, 1.0)
    s = (qp[:, 0] * u[:, 1] - qp[:, 1] * u[:, 0]) / dd
    t = (qp[:, 0] * r[:, 1] - qp[:, 1] * r[:, 0]) / dd
    ok &= (s * lr > tol_px) & ((1.0 - s) * lr > tol_px) & (t * lu >= -tol_px) & ((1.0 - t) * lu >= -tol_px)
    return ok, s


def _near_cuts(mesh: Mesh, camera: Camera, near: float) -> np.ndarray:
    """(S, 2, 2) pixel segments where faces crossing the near plane are cut by it: the edge of
    their visible part, an occluding boundary in the image like a silhouette."""
    depth = camera.camera_coords(mesh.vertices)[:, 2]
    if depth.min() >= near:
        return np.zeros((0, 2, 2))
    z = depth[mesh.faces] - near  # (F, 3)
    cross = np.flatnonzero((z.min(axis=1) < 0) & (z.max(axis=1) > 0))
    if len(cross) == 0:
        return np.zeros((0, 2, 2))
    f = mesh.faces[cross]
    zc = z[cross]
    zn = np.roll(zc, -1, axis=1)
    hit = (zc < 0) != (zn < 0)  # the edge k -> k+1 crosses the plane
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(hit, zc / np.where(hit, zc - zn, 1.0), 0.0)
    V = mesh.vertices
    p = V[f] + t[..., None] * (V[np.roll(f, -1, axis=1)] - V[f])  # (n, 3, 3) crossing points
    two = hit.sum(axis=1) == 2
    order = np.argsort(~hit, axis=1, kind="stable")[:, :2]  # the two crossed edges
    rows = np.flatnonzero(two)
    ends = p[rows[:, None], order[rows]]  # (m, 2, 3)
    px, _ = camera.project(ends.reshape(-1, 3))
    segs = px.reshape(-1, 2, 2)
    return segs[np.isfinite(segs).all(axis=(1, 2))]


def _crossings(types: np.ndarray, ev: np.ndarray, P0: np.ndarray, P1: np.ndarray,
               Z0: np.ndarray, Z1: np.ndarray, L0: np.ndarray, L1: np.ndarray,
               persp: bool, extra: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Crossings of candidate images with occluding-contour images (STR-tree over bounding boxes,
    then an exact segment test with a 1e-6 px tolerance; a contour ending on a candidate counts).
    ``extra`` (S, 2, 2): more occluding boundaries in pixels (near-plane cuts).

    Returns ``(candidate index (M,), edge parameter (M,))`` of interior split points."""
    import shapely

    occ = np.flatnonzero((types & int(OCCLUDING_TYPES)) != 0)
    n_extra = 0 if extra is None else len(extra)
    if (len(occ) == 0 and n_extra == 0) or len(types) == 0:
        return np.zeros(0, np.int64), np.zeros(0)
    segs = np.stack([P0, P1], axis=1)
    # splitters: occluding candidates, then the extra boundaries (no mesh vertices)
    S = segs[occ] if n_extra == 0 else np.concatenate([segs[occ], extra])
    s_id = np.concatenate([occ, np.full(n_extra, -1, dtype=np.int64)])
    s_ev = np.concatenate([ev[occ], np.full((n_extra, 2), -2, dtype=np.int64)])
    tree = shapely.STRtree(shapely.linestrings(S))
    qi, si = tree.query(shapely.linestrings(segs))  # bounding-box candidates
    keep = qi != s_id[si]
    # segments sharing a mesh vertex meet only there (unless collinear): skip them
    e_q, e_s = ev[qi], s_ev[si]
    sv = ((e_q[:, 0] == e_s[:, 0]) | (e_q[:, 0] == e_s[:, 1]) | (e_q[:, 1] == e_s[:, 0])
          | (e_q[:, 1] == e_s[:, 1])) & (e_q[:, 0] >= 0)
    keep &= ~sv
    qi, si = qi[keep], si[keep]
    ok, s = segment_crossings(P0[qi], P1[qi], S[si, 0], S[si, 1])
    qi, s = qi[ok], s[ok]
    lam = L0[qi] + _lam_from_image(s, Z0[qi], Z1[qi], persp) * (L1[qi] - L0[qi])
    return qi, lam


def count_sheets(mesh: Mesh, occluder: Occluder, origins: np.ndarray, dirs: np.ndarray, tmax: np.ndarray,
                 max_qi: int, ignored: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
                 rounds: int = 64) -> np.ndarray:
    """Quantitative invisibility along rays ``origins`` + t ``dirs`` (N, 3), t < ``tmax`` (N,):
    the sheets hit in front, walking from hit to hit. ``ignored(idx, face, t_hit)`` says which
    hits (rays ``idx``, faces, distances) do not count; of the others, front faces of closed
    components and every face of open ones add to the QI. ``max_qi == 0``: 0 or 1 (the first
    counted hit ends a ray); else up to ``max_qi + 1``. A point behind only back faces of a
    closed solid (eye inside it) is still hidden."""
    n = len(origins)
    qi = np.zeros(n, dtype=np.int64)
    need = max_qi + 1 if max_qi > 0 else 1
    closed = mesh.face_closed
    normals = mesh.face_normals
    occluded = np.zeros(n, dtype=bool)
    idx = np.arange(n)
    t0 = np.zeros(n)
    eps = 1e-6 * mesh.scale
    for _ in range(rounds):
        tm = tmax[idx]
        live = tm > t0
        idx, t0, tm = idx[live], t0[live], tm[live]
        if len(idx) == 0:
            break
        face, th = occluder.intersect(origins[idx] + t0[:, None] * dirs[idx], dirs[idx], tm - t0)
        hit = face >= 0
        idx, t0, face, th = idx[hit], t0[hit], face[hit], th[hit]
        t_hit = t0 + th
        counted = ~ignored(idx, face, t_hit)
        facing = np.einsum("ij,ij->i", normals[face], -dirs[idx]) > 0
        qi[idx] += counted & (facing | ~closed[face])
        occluded[idx] |= counted
        stop = counted if max_qi == 0 else qi[idx] >= need
        idx, t0 = idx[~stop], t_hit[~stop] + eps
    if max_qi == 0:
        return occluded.astype(np.int64)
    return np.minimum(np.where(occluded & (qi == 0), 1, qi), need)


def _qi(mesh: Mesh, occluder: Occluder, camera: Camera, points: np.ndarray, ev: np.ndarray,
        own: np.ndarray, max_qi: int, rounds: int = 64,
        grazed: np.ndarray | None = None) -> np.ndarray:
    """Quantitative invisibility of ``points`` (N, 3) lying on lines with end vertices ``ev``
    (N, 2; -1 where none) and own faces ``own`` (N, 2; -1 where none).

    A hit is ignored when its face holds the line (both end vertices, or an own face), or when
    it lies on a face around one of the line's end vertices within two pixel footprints of the
    point (grazing hits at a silhouette), or when it is within the depth tolerance of the point.
    With ``max_qi == 0`` the result is 0 or 1. ``grazed`` (N,) bool, if given, is set where a
    hit was ignored as grazing (the answer may then change along the line)."""
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    origins, dirs, dist = camera.rays_to(points)
    foot = np.asarray(camera.footprint(np.abs(dist)), dtype=np.float64)
    graze = 2.0 * foot
    F = mesh.faces

    def ignored(idx: np.ndarray, face: np.ndarray, t_hit: np.ndarray) -> np.ndarray:
        fv = F[face]
        has0 = (fv == ev[idx, 0:1]).any(1) & (ev[idx, 0] >= 0)
        has1 = (fv == ev[idx, 1:2]).any(1) & (ev[idx, 1] >= 0)
        is_own = (face == own[idx, 0]) | (face == own[idx, 1])
        grazing = (has0 | has1) & (dist[idx] - t_hit < graze[idx])
        if grazed is not None:
            grazed[idx[grazing & ~(has0 & has1) & ~is_own]] = True
        return (has0 & has1) | is_own | grazing

    tmax = dist - (1e-6 * mesh.scale + 0.02 * foot)
    return count_sheets(mesh, occluder, origins, dirs, tmax, max_qi, ignored, rounds)


#: A line is seen where the surfaces on its two sides are discontinuous by more than this many
#: pixel footprints (depth measured between one side's plane and the other side's hit).
CONTINUITY_FOOTPRINTS = 6.0
#: Normals closer than this (degrees) are coplanar for the overlapping-copies rule.
COPLANAR_DEG = 0.8


def _pair_line(mesh: Mesh, camera: Camera, fa: np.ndarray, pa: np.ndarray, da: np.ndarray,
               fb: np.ndarray, pb: np.ndarray, db: np.ndarray, cos_crease: float) -> np.ndarray:
    """Whether two neighbouring image samples show a line between them.

    ``f*`` (N,) hit face (-1: background), ``p*`` (N, 3) hit points, ``d*`` (N, 3) unit ray
    directions. The image shows a line at an outline (one side background), at a depth
    discontinuity (each side's hit is more than :data:`CONTINUITY_FOOTPRINTS` footprints off
    the other side's face plane along its ray), at a normal jump of at least the crease angle
    (normals turned towards the viewer), or at a material change, except between coplanar
    overlapping copies that share no vertex and between back-to-back coincident faces."""
    n = len(fa)
    line = np.zeros(n, dtype=bool)
    bga, bgb = fa < 0, fb < 0
    line |= bga ^ bgb
    both = ~bga & ~bgb & (fa != fb)
    i = np.flatnonzero(both)
    if len(i) == 0:
        return line
    N = mesh.face_normals
    na, nb = N[fa[i]], N[fb[i]]
    V = mesh.vertices
    qa = V[mesh.faces[fa[i], 0]]
    qb = V[mesh.faces[fb[i], 0]]

    def plane_gap(n_plane, q_plane, p_hit, d_ray):
        # distance along ray (through p_hit, direction d_ray) from the hit to the other plane
        den = np.einsum("ij,ij->i", n_plane, d_ray)
        num = np.einsum("ij,ij->i", n_plane, q_plane - p_hit)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = num / den
        return np.where(np.abs(den) > 1e-12, np.abs(t), np.inf)

    depth_a = np.abs(camera.camera_coords(pa[i])[:, 2])
    depth_b = np.abs(camera.camera_coords(pb[i])[:, 2])
    foot_a = np.asarray(camera.footprint(depth_a), dtype=np.float64)
    foot_b = np.asarray(camera.footprint(depth_b), dtype=np.float64)
    cont = (plane_gap(na, qa, pb[i], db[i]) <= CONTINUITY_FOOTPRINTS * foot_b) | (
        plane_gap(nb, qb, pa[i], da[i]) <= CONTINUITY_FOOTPRINTS * foot_a)
    # two-sided normals, turned towards the viewer
    sa = np.where(np.einsum("ij,ij->i", na, da[i]) > 0, -1.0, 1.0)
    sb = np.where(np.einsum("ij,ij->i", nb, db[i]) > 0, -1.0, 1.0)
    cos2 = np.einsum("ij,ij->i", na * sa[:, None], nb * sb[:, None])
    crease = cos2 <= cos_crease + 1e-12
    mat = mesh.face_material
    diff_mat = mat[fa[i]] != mat[fb[i]]
    cos_cop = np.cos(np.radians(COPLANAR_DEG))
    coplanar = cos2 >= cos_cop
    # touching parts share vertex positions, not vertex indices: compare positions
    pa3 = V[mesh.faces[fa[i]]]
    pb3 = V[mesh.faces[fb[i]]]
    gap = np.abs(pa3[:, :, None, :] - pb3[:, None, :, :]).max(axis=-1)
    share = (gap <= 1e-7 * mesh.scale).any(axis=(1, 2))
    copies = coplanar & ~share
    back_to_back = np.einsum("ij,ij->i", na, nb) <= -cos_cop
    mat_line = diff_mat & ~copies & ~back_to_back
    line[i] = ~cont | crease | mat_line
    return line


def _rebuild(strokes: Strokes, vis: np.ndarray, owner: np.ndarray, mu0: np.ndarray, mu1: np.ndarray,
             keep: np.ndarray, camera: Camera, world: np.ndarray, node_base: int | None = None) -> Strokes:
    """Visible pieces cut into sub-pieces (image parameters ``mu0``..``mu1`` of piece
    ``owner``), of which ``keep`` survive: merge kept neighbours back into pieces. Cut ends get
    fresh node ids from ``node_base`` on (default: above every node of ``strokes``)."""
    m = len(owner)
    # runs of kept sub-pieces become pieces again
    brk = np.ones(m, dtype=bool)
    brk[1:] = (owner[1:] != owner[:-1]) | (keep[1:] != keep[:-1])
    first = np.flatnonzero(brk)
    last = np.append(first[1:], m) - 1
    run_keep = keep[first]
    first, last = first[run_keep], last[run_keep]
    ro = owner[first]
    r_mu0, r_mu1 = mu0[first], mu1[last]
    # image parameter -> 3D parameter on the piece (perspective-correct), then to edge parameter
    z = camera.camera_coords(world.reshape(-1, 3))[:, 2].reshape(-1, 2)
    persp = camera.perspective
    t0 = _lam_from_image(r_mu0, z[ro, 0], z[ro, 1], persp)
    t1 = _lam_from_image(r_mu1, z[ro, 0], z[ro, 1], persp)
    lam = strokes.lam[vis][ro]
    new_lam = np.stack([lam[:, 0] + t0 * (lam[:, 1] - lam[:, 0]), lam[:, 0] + t1 * (lam[:, 1] - lam[:, 0])], axis=1)
    wa = world[ro, 0] + t0[:, None] * (world[ro, 1] - world[ro, 0])
    wb = world[ro, 0] + t1[:, None] * (world[ro, 1] - world[ro, 0])
    nodes = strokes.nodes[vis][ro].copy()
    # a cut inside a piece gets a fresh node id (never shared, so chains end there)
    fresh = node_base if node_base is not None else int(strokes.nodes.max()) + 1 if len(strokes.nodes) else 0
    cut0 = r_mu0 > 0
    cut1 = r_mu1 < 1
    nodes[cut0, 0] = fresh + 2 * np.flatnonzero(cut0)
    nodes[cut1, 1] = fresh + 2 * np.flatnonzero(cut1) + 1
    kept = Strokes(
        source=strokes.source[vis][ro], edge=strokes.edge[vis][ro], types=strokes.types[vis][ro],
        layer=strokes.layer[vis][ro], lam=new_lam, world=np.stack([wa, wb], axis=1),
        px=np.stack([camera.project(wa)[0], camera.project(wb)[0]], axis=1),
        qi=np.zeros(len(ro), dtype=np.int16), nodes=nodes,
    )
    hidden = strokes.select(strokes.qi != 0)
    return Strokes.concatenate([kept, hidden])


def drop_redundant_folds(strokes: Strokes, tol_px: float = 3.0) -> Strokes:
    """Drop visible fold pieces that run alongside a visible silhouette within ``tol_px``.

    On a finely tessellated smooth surface the faces next to the outline are seen so obliquely
    that their edges pass the fold test too; drawn, they would double the outline a pixel
    inside it. A fold that continues a silhouette (past a cusp) touches it only at one end and
    is kept: the test is on the piece's midpoint and both ends."""
    import shapely

    from lineart.lines.edges import EdgeType

    fold = (strokes.qi == 0) & ((strokes.types & int(EdgeType.FOLD)) != 0) & \
        ((strokes.types & int(EdgeType.SILHOUETTE | EdgeType.BORDER)) == 0)
    sil = (strokes.qi == 0) & ((strokes.types & int(EdgeType.SILHOUETTE | EdgeType.BORDER)) != 0)
    fi, si = np.flatnonzero(fold), np.flatnonzero(sil)
    if len(fi) == 0 or len(si) == 0:
        return strokes
    tree = shapely.STRtree(shapely.linestrings(strokes.px[si]))
    close = np.zeros(len(fi), dtype=bool)
    probes = (strokes.px[fi, 0], 0.5 * (strokes.px[fi, 0] + strokes.px[fi, 1]), strokes.px[fi, 1])
    hits = []
    for pt in probes:
        q, _ = tree.query(shapely.points(pt), predicate="dwithin", distance=tol_px)
        h = np.zeros(len(fi), dtype=bool)
        h[q] = True
        hits.append(h)
    close = hits[0] & hits[1] & hits[2]
    keep = np.ones(len(strokes), dtype=bool)
    keep[fi[close]] = False
    return strokes.select(keep)


def _pixel_pairs(px: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pixel-centre pairs straddled by image segments ``px`` (N, 2, 2).

    A segment straddles the horizontal pair ``(i, j)-(i+1, j)`` where it crosses the row
    ``y = j + 0.5`` between the two centres, and the vertical pair ``(i, j)-(i, j+1)`` where it
    crosses the column ``x = i + 0.5``. Returns ``(segment (M,), pixel a (M, 2) int, pixel b
    (M, 2) int, parameter along the segment (M,))``."""
    p0, p1 = px[:, 0], px[:, 1]
    out_s, out_a, out_b, out_t = [], [], [], []
    for axis in (1, 0):  # crossing rows (horizontal pairs), then columns (vertical pairs)
        lo = np.minimum(p0[:, axis], p1[:, axis])
        hi = np.maximum(p0[:, axis], p1[:, axis])
        first = np.ceil(lo - 0.5)
        last = np.floor(hi - 0.5)
        count = np.maximum(0, (last - first + 1)).astype(np.int64)
        seg = np.repeat(np.arange(len(px)), count)
        k = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
        line = np.repeat(first, count) + k  # the row (or column) index j
        c = line + 0.5
        d = p1[seg, axis] - p0[seg, axis]
        t = np.where(d != 0, (c - p0[seg, axis]) / np.where(d != 0, d, 1.0), 0.5)
        other = 1 - axis
        x = p0[seg, other] + t * (p1[seg, other] - p0[seg, other])
        i = np.floor(x - 0.5).astype(np.int64)
        a = np.empty((len(seg), 2), dtype=np.int64)
        a[:, other] = i
        a[:, axis] = line.astype(np.int64)
        b = a.copy()
        b[:, other] += 1
        out_s.append(seg)
        out_a.append(a)
        out_b.append(b)
        out_t.append(t)
    return np.concatenate(out_s), np.concatenate(out_a), np.concatenate(out_b), np.concatenate(out_t)


def perceptible(mesh: Mesh, camera: Camera, occluder: Occluder, strokes: Strokes, crease_deg: float,
                *, step_px: float = 4.0, min_share: float = 0.3, node_base: int | None = None) -> Strokes:
    """Keep the parts of visible pieces that the image actually shows as a line.

    An exactly visible edge is not always a visible line at the drawing's resolution: a tiny
    fold of a scanned surface whose back sheet lies within a few pixel footprints of the front
    one, a crease of a part that lies flush on another surface (its second face buried), or an
    edge between coplanar overlapping copies show nothing in the image. The test is the one of
    the per-pixel reference (``ORACLE.md``): each visible piece is cut into sub-pieces of at most
    ``step_px`` pixels; for every pair of horizontally or vertically adjacent pixel centres the
    sub-piece passes between, one ray per pixel centre, and the pair shows a line by the rules of
    :func:`_pair_line` (outline, depth discontinuity, crease, material change). A sub-piece is
    kept when at least ``min_share`` of its pairs show a line; one too short to pass between any
    pair follows its neighbours. Kept neighbours merge again; hidden pieces are unchanged.
    Cut ends get fresh node ids from ``node_base`` on (default: above every node of ``strokes``)."""
    vis = np.flatnonzero(strokes.qi == 0)
    if len(vis) == 0:
        return strokes
    px = strokes.px[vis]
    world = strokes.world[vis]
    seg = px[:, 1] - px[:, 0]
    length = np.linalg.norm(seg, axis=1)
    nsub = np.maximum(1, np.ceil(length / step_px)).astype(np.int64)
    owner = np.repeat(np.arange(len(vis)), nsub)
    k = np.arange(nsub.sum()) - np.repeat(np.cumsum(nsub) - nsub, nsub)
    mu0 = k / nsub[owner]
    mu1 = (k + 1) / nsub[owner]
    sp, pa, pb, tt = _pixel_pairs(px)
    W, H = camera.width, camera.height
    inside = (pa >= 0).all(1) & (pb >= 0).all(1) & (pa[:, 0] < W) & (pb[:, 0] < W) & (pa[:, 1] < H) & (pb[:, 1] < H)
    sp, pa, pb, tt = sp[inside], pa[inside], pb[inside], tt[inside]
    flat = np.concatenate([pa[:, 1] * W + pa[:, 0], pb[:, 1] * W + pb[:, 0]])
    upix, inv = np.unique(flat, return_inverse=True)
    centres = np.stack([upix % W + 0.5, upix // W + 0.5], axis=1).astype(np.float64)
    o, d = camera.pixel_rays(centres)
    far = np.full(len(o), 1e3 * mesh.scale + float(np.linalg.norm(camera.eye - occluder.centre)))
    face, t = occluder.intersect(o, d, far)
    p = o + np.where(np.isfinite(t), t, 0.0)[:, None] * d
    ia, ib = inv[:len(sp)], inv[len(sp):]
    cc = float(np.cos(np.radians(crease_deg)))
    ok = _pair_line(mesh, camera, face[ia], p[ia], d[ia], face[ib], p[ib], d[ib], cc)
    # each pair belongs to the sub-piece holding its parameter
    sub_of = np.repeat(np.cumsum(nsub) - nsub, 1)[sp] + np.minimum((tt * nsub[sp]).astype(np.int64), nsub[sp] - 1)
    n_sub = int(nsub.sum())
    tot = np.bincount(sub_of, minlength=n_sub)
    good = np.bincount(sub_of, weights=ok.astype(np.float64), minlength=n_sub)
    keep = np.where(tot > 0, good >= min_share * np.maximum(tot, 1), False)
    # a sub-piece straddling no pair (shorter than a pixel) follows its neighbours
    none = tot == 0
    if none.any():
        prev_keep = np.roll(keep, 1)
        next_keep = np.roll(keep, -1)
        keep[none] = prev_keep[none] | next_keep[none]
    return _rebuild(strokes, vis, owner, mu0, mu1, keep, camera, world, node_base)


#: Edges turning by at least this (degrees) may belong to a bevel narrower than a pixel.
BEVEL_MIN_DEG = 2.0


def add_bevels(mesh: Mesh, camera: Camera, occluder: Occluder, edges: EdgeSet, crease_deg: float) -> EdgeSet:
    """Add ``BEVEL`` candidates: edges of roundings and chamfers narrower than a pixel.

    A rounded ridge made of several faces, each turning by less than the crease angle, shows at
    the drawing's resolution as one crease: the surfaces half a pixel to either side differ by
    more than the crease angle. For every edge between two faces seen from one side turning by at least
    :data:`BEVEL_MIN_DEG` that is not a crease, two rays half a pixel to either side of its
    image midpoint test exactly that (continuous surface, two-sided normals). The same rays find
    ``FOLD`` edges the analytic test of :mod:`lineart.edges` cannot see: a surface seen at a
    grazing angle through several sub-pixel faces, whose depth jumps across the pixel. Several
    edges of one bevel or fold may pass; :func:`drop_redundant_bevels` keeps the sharpest."""
    from lineart.lines.edges import EdgeType

    pairs = mesh.edge_pairs
    front = edges.front
    two = pairs.f1 >= 0
    g1 = np.where(two, pairs.f1, pairs.f0)
    cos_min = np.cos(np.radians(BEVEL_MIN_DEG))
    cos_crease = np.cos(np.radians(crease_deg))
    # faces seen from the same side: front-front, or back-back on open surfaces (seen from behind)
    seen = front | ~mesh.face_closed
    cand = np.flatnonzero(two & (front[pairs.f0] == front[g1]) & seen[pairs.f0] & seen[g1]
                          & (pairs.cos < cos_min) & (pairs.cos > cos_crease + 1e-12))
    cand = np.setdiff1d(cand, edges.edge, assume_unique=True)
    if len(cand) == 0:
        return edges
    e = mesh.edges[cand]
    a, b = mesh.vertices[e[:, 0]], mesh.vertices[e[:, 1]]
    pa, za = camera.project(a)
    pb, zb = camera.project(b)
    ok = (za > 0) & (zb > 0) & np.isfinite(pa).all(1) & np.isfinite(pb).all(1)
    mid = 0.5 * (pa + pb)
    inside = ok & (mid[:, 0] >= 0) & (mid[:, 0] <= camera.width) & (mid[:, 1] >= 0) & (mid[:, 1] <= camera.height)
    cand, pa, pb, mid = cand[inside], pa[inside], pb[inside], mid[inside]
    # the probes land beyond the edge's own faces only where one of them is less than half a
    # pixel wide across the edge: only such edges can show more than their own turn
    f0, f1 = pairs.f0[cand], pairs.f1[cand]
    ev = mesh.edges[cand]
    seg = pb - pa
    seg_len = np.maximum(np.linalg.norm(seg, axis=1), 1e-300)
    narrow = np.zeros(len(cand), dtype=bool)
    for f in (f0, f1):
        fv = mesh.faces[f]
        third = np.where((fv != ev[:, 0:1]) & (fv != ev[:, 1:2]), fv, -1).max(axis=1)
        p3, _ = camera.project(mesh.vertices[third])
        width = np.abs(seg[:, 0] * (p3[:, 1] - pa[:, 1]) - seg[:, 1] * (p3[:, 0] - pa[:, 0])) / seg_len
        narrow |= width < 0.5
    cand, pa, pb, mid = cand[narrow], pa[narrow], pb[narrow], mid[narrow]
    if len(cand) == 0:
        return edges
    t = pb - pa
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)
    nrm = np.stack([-t[:, 1], t[:, 0]], axis=1)
    samples = np.concatenate([mid + 0.5 * nrm, mid - 0.5 * nrm])
    o, d = camera.pixel_rays(samples)
    far = np.full(len(o), 1e3 * mesh.scale + float(np.linalg.norm(camera.eye - occluder.centre)))
    face, tt = occluder.intersect(o, d, far)
    p = o + np.where(np.isfinite(tt), tt, 0.0)[:, None] * d
    n = len(cand)
    fa, fb = face[:n], face[n:]
    both = (fa >= 0) & (fb >= 0) & (fa != fb)
    is_bevel = np.zeros(n, dtype=bool)
    is_fold = np.zeros(n, dtype=bool)
    i = np.flatnonzero(both)
    if len(i):
        pa_, pb_, da_, db_ = p[:n][i], p[n:][i], d[:n][i], d[n:][i]
        line = _pair_line(mesh, camera, fa[i], pa_, da_, fb[i], pb_, db_, float(cos_crease))
        # which kind of line: a normal jump (a bevel, drawn as a crease) or a depth jump (a fold
        # of a surface seen at a grazing angle, drawn with the silhouettes)
        N = mesh.face_normals
        sa = np.where(np.einsum("ij,ij->i", N[fa[i]], da_) > 0, -1.0, 1.0)
        sb = np.where(np.einsum("ij,ij->i", N[fb[i]], db_) > 0, -1.0, 1.0)
        cos2 = np.einsum("ij,ij->i", N[fa[i]] * sa[:, None], N[fb[i]] * sb[:, None])
        bevel = line & (cos2 <= cos_crease + 1e-12)
        is_bevel[i] = bevel
        is_fold[i] = line & ~bevel & (mesh.face_material[fa[i]] == mesh.face_material[fb[i]])
    new = np.concatenate([cand[is_bevel], cand[is_fold]])
    if len(new) == 0:
        return edges
    new_types = np.concatenate([np.full(int(is_bevel.sum()), int(EdgeType.BEVEL), dtype=np.uint8),
                                np.full(int(is_fold.sum()), int(EdgeType.FOLD), dtype=np.uint8)])
    order = np.argsort(np.concatenate([edges.edge, new]), kind="stable")
    types = np.concatenate([edges.types, new_types])
    wedge = np.concatenate([edges.wedge, np.stack([pairs.f0[new], pairs.f1[new]], axis=1)])
    return EdgeSet(edge=np.concatenate([edges.edge, new])[order], types=types[order], wedge=wedge[order],
                   front=edges.front, crease_deg=edges.crease_deg)


def drop_redundant_bevels(mesh: Mesh, strokes: Strokes, tol_px: float = 1.5) -> Strokes:
    """One line per bevel or fold narrower than a pixel: of bevel pieces running alongside
    another crease or bevel piece within ``tol_px`` (at start, middle and end), and of fold
    pieces running alongside another fold, keep only the one whose faces turn the most."""
    from lineart.lines.edges import EdgeType

    strokes = _drop_alongside(mesh, strokes, EdgeType.BEVEL, EdgeType.CREASE | EdgeType.BEVEL, tol_px)
    return _drop_alongside(mesh, strokes, EdgeType.FOLD, EdgeType.FOLD, tol_px)


def _drop_alongside(mesh: Mesh, strokes: Strokes, kind, against, tol_px: float) -> Strokes:
    import shapely

    from lineart.lines.edges import EdgeType

    vis = strokes.qi == 0
    strong = int(EdgeType.SILHOUETTE | EdgeType.BORDER | EdgeType.CREASE) & ~int(against)
    cand = np.flatnonzero(vis & ((strokes.types & int(kind)) != 0) & ((strokes.types & strong) == 0))
    other = np.flatnonzero(vis & ((strokes.types & int(against)) != 0))
    if len(cand) == 0 or len(other) == 0:
        return strokes
    cos = np.where(strokes.edge >= 0, mesh.edge_pairs.cos[np.maximum(strokes.edge, 0)], 1.0)
    tree = shapely.STRtree(shapely.linestrings(strokes.px[other]))
    near = None
    for pt in (strokes.px[cand, 0], 0.5 * (strokes.px[cand, 0] + strokes.px[cand, 1]), strokes.px[cand, 1]):
        q, t = tree.query(shapely.points(pt), predicate="dwithin", distance=tol_px)
        # a neighbour that turns more (smaller cosine; ties: the lower edge id) wins
        o, b = other[t], cand[q]
        sharper = (strokes.edge[o] != strokes.edge[b]) & (
            (cos[o] < cos[b]) | ((cos[o] == cos[b]) & (strokes.edge[o] < strokes.edge[b])))
        hit = np.zeros(len(cand), dtype=bool)
        hit[q[sharper]] = True
        near = hit if near is None else near & hit
    keep = np.ones(len(strokes), dtype=bool)
    keep[cand[near]] = False
    return strokes.select(keep)
