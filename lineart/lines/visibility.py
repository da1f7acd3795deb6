"""Stage 4: exact visibility of classified edges, by splitting then ray casting.

The visibility of an edge can only change where its image crosses an occluding contour
(silhouette, border or non-manifold edge) or where the edge pierces a surface. ``resolve``

1. clips each candidate edge at the near plane and to the image rectangle;
2. splits it at every image-space crossing with an occluding contour (the pairs of projected
   segments whose boxes intersect, from a uniform grid, :mod:`lineart.core.boxes`, never all
   pairs) and at every point where it pierces the mesh (rays cast along the edge, bounded by
   its length);
3. decides each piece with one ray from the eye to the piece's image midpoint (perspective
   correct), ignoring hits on the edge's own faces and grazing hits on faces around its ends
   within a small depth tolerance (a silhouette lies on its own surface);
4. counts, where asked, the sheets in front of a piece (quantitative invisibility, QI): hits on
   front-facing faces of closed components and on any face of open components.

Then :mod:`lineart.lines.perceptual` keeps what the image shows as a line at the drawing's
resolution (the test of the per-pixel reference, on the pixel-centre pairs each piece passes
between) and removes image-space folds that only double an outline.

All rays go through one :class:`Occluder` (one Embree scene per mesh, in a normalized frame so
float32 precision is relative to the model, reused for every test and every view).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import pairwise
from typing import Any

import numpy as np

from lineart.core.camera import Camera
from lineart.core.clipping import clip_to_view, lam_from_image
from lineart.core.timing import Clock
from lineart.core.tolerances import EDGE_ON_PX, GRAZE_FOOTPRINTS
from lineart.core.vectors import row_norm
from lineart.lines.cuts import plane_cuts, rays_from_near
from lineart.lines.edges import OCCLUDING_TYPES, EdgeSet, primary_layer
from lineart.lines.intersections import PierceEvents
from lineart.mesh.model import Mesh

#: Queries of at least this many rays are split over the occluder's threads (fewer: one call,
#: handing work to the kept pool costs more than it saves).
PARALLEL_RAYS = 4096


class Occluder:
    """One Embree scene over a mesh, in a normalized frame (centre 0, diagonal 1).

    ``vertices32`` (V, 3) float32 are the mesh vertices in that frame; ``to_unit(p)`` maps world
    points into it. Queries are split over threads (embreex releases the GIL while tracing):
    ``threads`` of them (default: up to 4); ``threads`` also fixes Embree's own pool when this is
    the process's first scene (:func:`lineart.core.threads.limit_embree_threads`)."""

    def __init__(self, mesh: Mesh, threads: int | None = None) -> None:
        from lineart.core.threads import default_threads, embree_started, limit_embree_threads
        from lineart.lines.embree import attach_triangles, padded_vertices

        if threads is not None:  # asked for: fixes Embree's pool (process-wide, first scene only)
            limit_embree_threads(threads)
        embree_started()

        self.mesh = mesh
        self.centre = (mesh.bounds[0] + mesh.bounds[1]) / 2.0
        self.unit = 1.0 / mesh.scale  # world -> normalized
        self.vertices32 = padded_vertices((mesh.vertices - self.centre) * self.unit)
        # the scene and its BVH are built here, so the cost is paid (and timed) here
        self._scene, self._buffers = attach_triangles(self.vertices32, mesh.faces)
        self._threads = threads if threads is not None else default_threads()

    @property
    def threads(self) -> int:
        """Threads that queries are split over."""
        return self._threads

    def _run(self, o: np.ndarray, d: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        res = self._scene.run(o, d, dists=dist, output=1)
        return res["primID"], res["tfar"]

    def cast_normalized(self, o: np.ndarray, d: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """First hits in the normalized frame: ``o``, ``d`` (N, 3) float32 (``d`` unit), ``dist``
        (N,) float32 limits. Returns ``(prim (N,) int32, -1 for none; tfar (N,) float32)``."""
        n = len(o)
        if n == 0:
            return np.zeros(0, np.int32), np.zeros(0, np.float32)
        o = np.ascontiguousarray(o, dtype=np.float32)
        d = np.ascontiguousarray(d, dtype=np.float32)
        dist = np.ascontiguousarray(dist, dtype=np.float32)
        parts = self._threads if n >= PARALLEL_RAYS else 1
        bounds = np.linspace(0, n, parts + 1).astype(np.int64)
        chunks = list(pairwise(bounds))
        if len(chunks) > 1:
            from lineart.core.threads import parallel_map

            results = parallel_map(
                lambda c: self._run(o[c[0] : c[1]], d[c[0] : c[1]], dist[c[0] : c[1]]), chunks, self._threads
            )
            return np.concatenate([r[0] for r in results]), np.concatenate([r[1] for r in results])
        return self._run(o, d, dist)

    def intersect(self, origins: np.ndarray, directions: np.ndarray, tfar: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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
    * ``types`` (K,) uint8 :class:`~lineart.lines.edges.EdgeType` mask;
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
    def build(mesh: Mesh, edges: EdgeSet, segments: Any = None, events_count: int = 0, cuts: Any = None) -> Candidates:
        """Candidates from classified mesh edges and (optionally) intersection segments and
        near-plane cuts (:class:`lineart.lines.cuts.NearCuts`, drawn as silhouettes)."""
        from lineart.lines.edges import EdgeType

        ev = mesh.edges[edges.edge]
        parts = [(np.take(mesh.vertices, ev, axis=0), edges.types, edges.edge, ev, edges.wedge, ev)]  # take: fast
        n_v = len(mesh.vertices)
        base = n_v + int(events_count)

        def more(world: np.ndarray, kind: int, own: np.ndarray, nodes: np.ndarray) -> None:
            s = len(world)
            none = np.full((s, 2), -1, dtype=np.int64)
            parts.append((world, np.full(s, kind, dtype=np.uint8), none[:, 0], none, own, nodes))

        if segments is not None and len(segments):
            more(segments.world, int(EdgeType.INTERSECTION), segments.faces, n_v + segments.events)
        if cuts is not None and len(cuts):  # the ends on one mesh edge share a node id
            own = np.stack([cuts.faces, np.full(len(cuts), -1, dtype=np.int64)], axis=1)
            more(cuts.world, int(EdgeType.SILHOUETTE), own, base + cuts.edges)
            base += len(mesh.edges)
        world, types, edge, verts, own, nodes = (np.concatenate(c) if len(parts) > 1 else c[0] for c in zip(*parts))
        return Candidates(world, types, edge, verts, own, nodes, base)


@dataclass(frozen=True)
class Pieces:
    """Pieces of candidate edges with their visibility, for one camera.

    * ``source`` (N,) int64 index into the :class:`Candidates` rows;
    * ``edge`` (N,) int64 mesh edge id (-1: intersection segment); ``types`` (N,) uint8 type mask; ``layer`` (N,) int8
      index into :data:`lineart.lines.edges.LINE_LAYERS`;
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

    def select(self, mask: np.ndarray) -> Pieces:
        """The pieces where ``mask`` is true (a new :class:`Pieces`); ``mask`` may also be indices."""
        mask = np.asarray(mask)
        if mask.dtype == bool:
            if mask.shape != (len(self),):
                raise IndexError(f"mask of {mask.shape} for {len(self)} pieces")
            idx = np.flatnonzero(mask)  # one pass, then gathers
        else:
            idx = mask if mask.size else np.zeros(0, dtype=np.int64)
        return Pieces(**{k: np.take(getattr(self, k), idx, axis=0) for k in self.__dataclass_fields__})

    @staticmethod
    def concatenate(items: Sequence[Pieces]) -> Pieces:
        """The pieces of all ``items`` in order (node ids are taken as they are)."""
        return Pieces(**{k: np.concatenate([getattr(x, k) for x in items]) for k in Pieces.__dataclass_fields__})


def resolve(
    mesh: Mesh,
    cands: Candidates,
    camera: Camera,
    occluder: Occluder,
    *,
    events: PierceEvents | None = None,
    max_qi: int = 0,
    timings: dict[str, float] | None = None,
) -> Pieces:
    """Split candidates where visibility can change and decide every piece by rays.

    ``events``: pierce points of mesh edges (:func:`lineart.intersections.pierce_events`); mesh
    edge candidates are split there. ``max_qi``: 0 decides visible / hidden only (hidden pieces
    get ``qi = 1``); ``N > 0`` counts the sheets in front up to ``N + 1``. ``timings``: if given,
    seconds per sub-step are added to it (``split``: the clip and the tree of occluding contours;
    ``rays``: split points, pieces and their rays; ``pieces``: merging and ids).

    Past the clip every candidate is split and decided on its own, so the clipped candidates go
    in contiguous parts, one per stage thread, each from its split points to its merged pieces;
    only the ids of split points (numbered in the order of all candidates' points) join them.
    """
    from lineart.core.threads import parallel_map, split_apply, split_rows

    clock = Clock(timings)
    a, b = cands.world[:, 0], cands.world[:, 1]
    near = mesh.near_depth
    persp = camera.perspective

    # ---- 1-2. near-plane and image clip (each candidate on its own: in parts, one per thread)
    def clip(r: slice) -> tuple[np.ndarray, ...]:
        ca, cb = camera.camera_coords(a[r]), camera.camera_coords(b[r])
        cand, L0, L1 = clip_to_view(camera, cands.world[r], near, ca, cb)
        dz = cb[:, 2] - ca[:, 2]
        cac, cbc = np.take(ca, cand, axis=0), np.take(cb, cand, axis=0)  # take: faster than fancy rows
        P0 = camera.project_camera(cac + L0[:, None] * (cbc - cac))
        P1 = camera.project_camera(cac + L1[:, None] * (cbc - cac))
        Z0 = ca[cand, 2] + L0 * dz[cand]
        Z1 = ca[cand, 2] + L1 * dz[cand]
        return ca, cb, cand + (r.start or 0), L0, L1, P0, P1, Z0, Z1

    parts = split_apply(clip, len(cands), CLIP_PART)
    ca, cb, cand, L0, L1, P0, P1, Z0, Z1 = (np.concatenate([p[k] for p in parts]) for k in range(9))
    dz = cb[:, 2] - ca[:, 2]
    cv = cands.verts[cand]
    # ---- 3. the occluding contours in the image, for the crossing test of each part
    crossings = _crossings(cands.types[cand], cv, P0, P1, Z0, Z1, L0, L1, persp, extra=_near_cuts(mesh, camera, near))
    clock("split")
    spans = split_rows(len(cand), RESOLVE_PART)

    def decide(sp: tuple[int, int]) -> dict[str, Any]:
        r = slice(*sp)
        l0, l1 = L0[r], L1[r]
        split_c, split_l = crossings(*sp)
        # ---- 4. pierce points of the mesh edges among the candidates
        pc, pl = _event_splits(cands.edge[cand[r]], events, l0, l1)
        # ---- 5. pieces between consecutive split parameters
        all_c, all_l, is_split = _sorted_points(
            l0, l1, np.concatenate([split_c - sp[0], pc]), np.concatenate([split_l, pl])
        )
        # drop split points within 1e-3 px of the previous point on the same edge (tiny pieces);
        # the clip ends of an edge are always kept, a split close to its end goes instead
        seg_px = row_norm(P1[r] - P0[r]) / np.maximum(l1 - l0, 1e-300)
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
        src = cand[r][pcand]
        zi = ca[src, 2] + pl0 * dz[src]
        zj = ca[src, 2] + pl1 * dz[src]
        lm = pl0 + lam_from_image(np.full(len(pl0), 0.5), zi, zj, persp) * (pl1 - pl0)
        a_s, b_s = np.take(a, src, axis=0), np.take(b, src, axis=0)
        mid = a_s + lm[:, None] * (b_s - a_s)
        grazed = np.zeros(len(mid), dtype=bool)
        qi = _qi(mesh, occluder, camera, mid, cands.verts[src], cands.own[src], max_qi, grazed=grazed)
        # end ids: (kind, value), kind 0 a node id of the candidates, 1 a split point (value: its
        # index in this part's points), 2 a sub-piece end (value: its index in this part's sub-pieces)
        at0, at1 = pl0 <= 0.0, pl1 >= 1.0
        start_kind, end_kind = np.where(at0, 0, 1).astype(np.int8), np.where(at1, 0, 1).astype(np.int8)
        start_id = np.where(at0, cands.nodes[src, 0], piece_from)
        end_id = np.where(at1, cands.nodes[src, 1], piece_from + 1)
        adjacent = np.zeros(len(pcand), dtype=bool)  # the next piece goes on from this one
        adjacent[:-1] = (pcand[1:] == pcand[:-1]) & (piece_from[1:] == piece_from[:-1] + 1)
        # ---- 6b. a piece decided by ignoring a grazing hit (a face around an end vertex) may sink
        # behind that face along the way: such pieces are decided per pixel-long sub-piece
        g = np.flatnonzero(grazed)
        piece_px = np.zeros(len(pcand))
        piece_px[g] = row_norm(
            camera.project(a[src[g]] + pl1[g, None] * (b[src[g]] - a[src[g]]))[0]
            - camera.project(a[src[g]] + pl0[g, None] * (b[src[g]] - a[src[g]]))[0]
        )
        sub = grazed & (piece_px > GRAZE_STEP_PX)
        out = {"points": len(all_l), "pieces": len(pcand), "sub": bool(sub.any()), "zi": zi, "zj": zj}
        if out["sub"]:
            count = np.where(sub, np.clip(np.ceil(piece_px / GRAZE_STEP_PX), 2, GRAZE_MAX_SUB), 1).astype(np.int64)
            owner = np.repeat(np.arange(len(pcand)), count)
            k = np.arange(len(owner)) - np.repeat(np.cumsum(count) - count, count)
            last_k = k == count[owner] - 1

            def par(o: np.ndarray, mu: np.ndarray) -> np.ndarray:  # image parameter in piece o -> edge parameter
                return pl0[o] + lam_from_image(mu, zi[o], zj[o], persp) * (pl1 - pl0)[o]

            s_l0, s_l1 = par(owner, k / count[owner]), par(owner, (k + 1) / count[owner])
            s_qi = qi[owner].copy()
            split = np.flatnonzero(sub[owner])
            o, so = owner[split], src[owner[split]]
            s_mid = a[so] + par(o, (k[split] + 0.5) / count[o])[:, None] * (b[so] - a[so])
            s_qi[split] = _qi(mesh, occluder, camera, s_mid, cands.verts[so], cands.own[so], max_qi)
            new_id = np.arange(len(owner))  # the end of sub-piece i, when inside
            start_kind = np.where(k == 0, start_kind[owner], 2).astype(np.int8)
            start_id = np.where(k == 0, start_id[owner], np.roll(new_id, 1))
            end_kind = np.where(last_k, end_kind[owner], 2).astype(np.int8)
            end_id = np.where(last_k, end_id[owner], new_id)
            adjacent = np.where(last_k, adjacent[owner], True)
            pcand, pl0, pl1, qi = pcand[owner], s_l0, s_l1, s_qi
        out.update(
            src=cand[r][pcand], pl0=pl0, pl1=pl1, qi=qi, adjacent=adjacent,
            start=(start_kind, start_id), end=(end_kind, end_id),
        )  # fmt: skip
        return out

    got = parallel_map(decide, spans, len(spans))
    clock("rays")
    base = np.int64(cands.node_base)
    points = np.cumsum([0] + [x["points"] for x in got])
    # every piece of a view is cut into sub-pieces (most in one) as soon as one piece is
    subs = np.cumsum([0] + [x["pieces"] if not x["sub"] else len(x["pl0"]) for x in got])
    any_sub = any(x["sub"] for x in got)

    def merge(p: int) -> Pieces:
        x = got[p]
        pl0, pl1, src = x["pl0"], x["pl1"], x["src"]
        if any_sub and not x["sub"]:  # one sub-piece per piece: the same ends, as computed there
            one_0, one_1 = np.zeros(len(pl0)), np.ones(len(pl0))
            pl0, pl1 = (
                pl0 + lam_from_image(one_0, x["zi"], x["zj"], persp) * (pl1 - pl0),
                pl0 + lam_from_image(one_1, x["zi"], x["zj"], persp) * (pl1 - pl0),
            )

        def ids(kind: np.ndarray, value: np.ndarray) -> np.ndarray:
            return np.where(
                kind == 0, value, np.where(kind == 1, base + points[p], base + points[-1] + subs[p]) + value
            )

        # ---- 7. merge consecutive pieces of one candidate with equal qi
        qi, adjacent = x["qi"], x["adjacent"]
        brk = np.ones(len(src), dtype=bool)
        brk[1:] = ~adjacent[:-1] | (qi[1:] != qi[:-1])
        first = np.flatnonzero(brk)
        lastp = (np.append(first[1:], len(src)) - 1)[: len(first)].astype(np.int64)
        rsrc = src[first]
        r_l0, r_l1 = pl0[first], pl1[lastp]
        node0 = ids(x["start"][0][first], x["start"][1][first])
        node1 = ids(x["end"][0][lastp], x["end"][1][lastp])
        a_r, b_r = np.take(a, rsrc, axis=0), np.take(b, rsrc, axis=0)
        wa = a_r + r_l0[:, None] * (b_r - a_r)
        wb = a_r + r_l1[:, None] * (b_r - a_r)
        px = np.stack([camera.project(wa)[0], camera.project(wb)[0]], axis=1)
        return Pieces(
            source=rsrc,
            edge=cands.edge[rsrc],
            types=cands.types[rsrc],
            layer=primary_layer(cands.types[rsrc]),
            lam=np.stack([r_l0, r_l1], axis=1),
            world=np.stack([wa, wb], axis=1),
            px=px,
            qi=qi[first].astype(np.int16),
            nodes=np.stack([node0, node1], axis=1),
        )

    merged = parallel_map(merge, list(range(len(got))), len(got))
    out = merged[0] if len(merged) == 1 else Pieces.concatenate(merged)
    clock("pieces")
    return out


def _sorted_points(
    L0: np.ndarray, L1: np.ndarray, sc: np.ndarray, sl: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ends ``L0``, ``L1`` (n,) of every candidate and the split points (candidate ``sc``
    (m,), parameter ``sl`` (m,)), sorted by (candidate, parameter), ties in the order ends ``L0``,
    ends ``L1``, splits as given: ``(candidate (2n + m,), parameter, is_split)``, what a stable
    ``lexsort`` of the concatenation gives. Only the splits are sorted: every split lies at or
    after its candidate's ``L0`` (checked; otherwise the whole lexsort runs), so each candidate's
    run is ``L0``, its splits before ``L1``, ``L1``, its splits at or after ``L1``."""
    n, m = len(L0), len(sc)
    arange = np.arange(n)
    o = _split_order(sc, sl)
    sc, sl = sc[o], sl[o]
    l0, l1 = L0[sc], L1[sc]
    if not (np.isfinite(sl).all() and np.isfinite(L0).all() and np.isfinite(L1).all()) or (
        (sl < l0).any() or (L1 < L0).any()
    ):
        all_c = np.concatenate([arange, arange, sc])
        all_l = np.concatenate([L0, L1, sl])
        is_split = np.concatenate([np.zeros(2 * n, bool), np.ones(m, bool)])
        order = np.lexsort((all_l, all_c))
        return all_c[order], all_l[order], is_split[order]
    count = np.bincount(sc, minlength=n)
    before = np.bincount(sc[sl < l1], minlength=n)
    first = np.cumsum(count) - count  # each candidate's first split in the sorted splits
    start = 2 * arange + first  # each candidate's first point in the output
    k = np.arange(m) - first[sc]
    pos = start[sc] + 1 + k + (k >= before[sc])
    all_c = np.empty(2 * n + m, dtype=np.int64)
    all_l = np.empty(2 * n + m)
    is_split = np.zeros(2 * n + m, dtype=bool)
    end = start + 1 + before
    all_c[start], all_l[start] = arange, L0
    all_c[end], all_l[end] = arange, L1
    all_c[pos], all_l[pos], is_split[pos] = sc, sl, True
    return all_c, all_l, is_split


def _split_order(sc: np.ndarray, sl: np.ndarray) -> np.ndarray:
    """``np.lexsort((sl, sc))`` for candidates ``sc`` (m,) and parameters ``sl`` (m,), by one
    stable sort of the key ``sc + sl / 2`` (one float per split, the splits come about sorted by
    candidate): the key keeps candidates apart when ``0 <= sl < 2`` and orders each candidate's
    splits by parameter, but may round two near parameters to one key. The order is therefore
    checked (candidates ascending, each candidate's parameters ascending: then it is the stable
    lexsort's, equal pairs kept in their order) and the lexsort runs where it fails."""
    with np.errstate(invalid="ignore"):
        o = np.argsort(sc + 0.5 * sl, kind="stable")
    c, v = sc[o], sl[o]
    if len(o) < 2 or bool(((c[1:] > c[:-1]) | ((c[1:] == c[:-1]) & (v[1:] >= v[:-1]))).all()):
        return o
    return np.lexsort((sl, sc))


#: Pieces decided by ignoring a grazing hit are re-decided in sub-pieces of about this many pixels.
GRAZE_STEP_PX = 1.0
#: ... but in at most this many sub-pieces.
GRAZE_MAX_SUB = 64


def _event_splits(
    edge: np.ndarray, events: PierceEvents | None, L0: np.ndarray, L1: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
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


#: Tolerance of the crossing test of candidate images with occluding contours, pixels.
CROSS_TOL_PX = 1e-6
#: Candidates per thread at least when the crossing test is split over threads.
CROSS_PART = 4096
#: Clipped candidates per thread at least when their splitting and rays go in parts.
RESOLVE_PART = 4096
#: Candidates per thread at least when the clip to the view is split over threads.
CLIP_PART = 8192


def segment_crossings(
    a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray, tol_px: float = 1e-6
) -> tuple[np.ndarray, np.ndarray]:
    """Where image segments ``a0 -> a1`` cross ``b0 -> b1`` (all (N, 2) pixels), pairwise.

    Returns ``(ok (N,) bool, s (N,))``: the crossing lies strictly inside segment a (more than
    ``tol_px`` from its ends) and on segment b, ends included (a segment b ending on a counts),
    at parameter ``s`` along a. Parallel pairs never cross."""
    return _crossing_test(a0[:, 0], a0[:, 1], a1[:, 0], a1[:, 1], b0[:, 0], b0[:, 1], b1[:, 0], b1[:, 1], tol_px)


def _crossing_test(
    a0x: np.ndarray,
    a0y: np.ndarray,
    a1x: np.ndarray,
    a1y: np.ndarray,
    b0x: np.ndarray,
    b0y: np.ndarray,
    b1x: np.ndarray,
    b1y: np.ndarray,
    tol_px: float,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`segment_crossings` on coordinate columns (N,) each."""
    rx, ry = a1x - a0x, a1y - a0y
    ux, uy = b1x - b0x, b1y - b0y
    den = rx * uy - ry * ux
    qx, qy = b0x - a0x, b0y - a0y
    lr = np.sqrt(rx * rx + ry * ry)
    lu = np.sqrt(ux * ux + uy * uy)
    ok = np.abs(den) > 1e-12 * lr * lu
    dd = np.where(ok, den, 1.0)
    s = (qx * uy - qy * ux) / dd
    t = (qx * ry - qy * rx) / dd
    ok &= (s * lr > tol_px) & ((1.0 - s) * lr > tol_px) & (t * lu >= -tol_px) & ((1.0 - t) * lu >= -tol_px)
    return ok, s


def _near_cuts(mesh: Mesh, camera: Camera, near: float) -> np.ndarray:
    """(S, 2, 2) pixel segments where faces crossing the near plane are cut by it
    (:func:`lineart.lines.cuts.plane_cuts`): the edge of their visible part, an occluding
    boundary in the image like a silhouette."""
    world, _, _ = plane_cuts(mesh, camera, near)
    if len(world) == 0:
        return np.zeros((0, 2, 2))
    px, _ = camera.project(world.reshape(-1, 3))
    segs = px.reshape(-1, 2, 2)
    return segs[np.isfinite(segs).all(axis=(1, 2))]


def _crossings(
    types: np.ndarray,
    ev: np.ndarray,
    P0: np.ndarray,
    P1: np.ndarray,
    Z0: np.ndarray,
    Z1: np.ndarray,
    L0: np.ndarray,
    L1: np.ndarray,
    persp: bool,
    extra: np.ndarray | None = None,
) -> Callable[[int, int], tuple[np.ndarray, np.ndarray]]:
    """Crossings of candidate images with occluding-contour images (the pairs of intersecting
    bounding boxes, :func:`_box_pairs`, then an exact segment test with a :data:`CROSS_TOL_PX`
    tolerance; a contour ending on a candidate counts).
    ``extra`` (S, 2, 2): more occluding boundaries in pixels (near-plane cuts).

    Returns ``find(start, stop)``: the interior split points ``(candidate index (M,), edge
    parameter (M,))`` of candidates ``start:stop``, in the order of the box pairs (which the sort
    of split points makes irrelevant: equal points are equal); ``find`` may be called from
    several threads at once."""
    occ = np.flatnonzero((types & int(OCCLUDING_TYPES)) != 0)
    n_extra = 0 if extra is None else len(extra)
    if (len(occ) == 0 and n_extra == 0) or len(types) == 0:
        return lambda start, stop: (np.zeros(0, np.int64), np.zeros(0))
    segs = np.stack([P0, P1], axis=1)
    # splitters: occluding candidates, then the extra boundaries (no mesh vertices)
    S = segs[occ] if n_extra == 0 else np.concatenate([segs[occ], extra])
    s_id = np.concatenate([occ, np.full(n_extra, -1, dtype=np.int64)])
    s_ev = np.concatenate([ev[occ], np.full((n_extra, 2), -2, dtype=np.int64)])
    pairs = _box_pairs(segs, S)
    # contiguous columns: the pairs' gathers read one array each
    q_cols = [np.ascontiguousarray(x) for x in (ev[:, 0], ev[:, 1], P0[:, 0], P0[:, 1], P1[:, 0], P1[:, 1])]
    s_cols = [np.ascontiguousarray(x) for x in (s_ev[:, 0], s_ev[:, 1], S[:, 0, 0], S[:, 0, 1], S[:, 1, 0], S[:, 1, 1])]

    def find(start: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
        qi, si = pairs(start, stop)  # bounding-box candidates
        keep = qi != np.take(s_id, si)
        # segments sharing a mesh vertex meet only there (unless collinear): skip them
        q0, q1, s0, s1 = (np.take(c, i) for c, i in zip((*q_cols[:2], *s_cols[:2]), (qi, qi, si, si)))
        keep &= ~(((q0 == s0) | (q0 == s1) | (q1 == s0) | (q1 == s1)) & (q0 >= 0))
        qi, si = qi[keep], si[keep]
        ax, ay, bx, by = (np.take(c, qi) for c in q_cols[2:])
        cx, cy, dx, dy = (np.take(c, si) for c in s_cols[2:])
        ok, s = _crossing_test(ax, ay, bx, by, cx, cy, dx, dy, CROSS_TOL_PX)
        qi, s = qi[ok], s[ok]
        return qi, L0[qi] + lam_from_image(s, Z0[qi], Z1[qi], persp) * (L1[qi] - L0[qi])

    return find


def _box_pairs(segs: np.ndarray, splitters: np.ndarray) -> Callable[[int, int], tuple[np.ndarray, np.ndarray]]:
    """``pairs(start, stop)``: the pairs ``(segment (M,), splitter (M,))`` of segments
    ``start:stop`` of ``segs`` (N, 2, 2) and ``splitters`` (S, 2, 2) whose bounding boxes
    intersect (closed boxes), each once, in no particular order: on a uniform grid
    (:class:`lineart.core.boxes.BoxGrid`), or where it gives up (a coordinate not finite, boxes
    far longer than the typical one) from a shapely STR-tree over two-point linestrings, whose
    query without a predicate returns the same pairs (the envelopes' intersection). ``pairs``
    may be called from several threads at once."""
    from lineart.core.boxes import BoxGrid

    qlo, qhi = np.minimum(segs[:, 0], segs[:, 1]), np.maximum(segs[:, 0], segs[:, 1])
    slo, shi = np.minimum(splitters[:, 0], splitters[:, 1]), np.maximum(splitters[:, 0], splitters[:, 1])
    grid = BoxGrid.build(slo, shi, qlo, qhi)
    if grid is None:
        return _tree_pairs(segs, splitters)
    g = grid

    def on_grid(start: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
        qi, si = g.query(qlo[start:stop], qhi[start:stop])
        return qi + start, si

    return on_grid


def _tree_pairs(segs: np.ndarray, splitters: np.ndarray) -> Callable[[int, int], tuple[np.ndarray, np.ndarray]]:
    """:func:`_box_pairs` from a shapely STR-tree (any coordinates)."""
    import shapely

    from lineart.core.threads import parallel_map, split_rows

    # shapely releases the GIL: geometries go in parts, one per stage thread
    spans = split_rows(len(segs), CROSS_PART)
    lines = np.concatenate(parallel_map(lambda sp: shapely.linestrings(segs[sp[0] : sp[1]]), spans, len(spans)))
    tree = shapely.STRtree(shapely.linestrings(splitters))
    tree.query(lines[:1])  # the tree is built before threads share it

    def on_tree(start: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
        qi, si = tree.query(lines[start:stop])
        return qi + start, si

    return on_tree


#: Step of the sheet walk beyond each hit, as a fraction of the model size (its diagonal).
WALK_STEP = 1e-6
#: A hit within this many walk steps of the previous one, on the same face or on one sharing an
#: edge with it, is the previous crossing again (:func:`count_sheets`).
REHIT_STEPS = 10.0


def count_sheets(
    mesh: Mesh,
    occluder: Occluder,
    origins: np.ndarray,
    dirs: np.ndarray,
    tmax: np.ndarray,
    max_qi: int,
    ignored: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    rounds: int = 64,
    flat: np.ndarray | None = None,
) -> np.ndarray:
    """Quantitative invisibility along rays ``origins`` + t ``dirs`` (N, 3), t < ``tmax`` (N,):
    the sheets hit in front, walking from hit to hit. ``ignored(idx, face, t_hit)`` says which
    hits (rays ``idx``, faces, distances) do not count; of the others, front faces of closed
    components and every face of open ones add to the QI. ``max_qi == 0``: 0 or 1 (the first
    counted hit ends a ray); else up to ``max_qi + 1``. A point behind only back faces of a
    closed solid (eye inside it) is still hidden.

    Each sheet is crossed once: after a hit the walk goes on :data:`WALK_STEP` x the model size
    beyond it, and a hit right there (within :data:`REHIT_STEPS` steps) on the same face, or on
    a face sharing an edge with it (the ray through their common edge), is the same crossing met
    again in float32 (a face at a grazing angle lies within float precision of the new origin)
    and does not count. ``flat`` (N,) world lengths, if given: a hit face whose image is thinner
    than that across (``|n . d|`` x its longest edge) is seen edge-on and adds no sheet (the
    ray runs in its plane); it still hides the point (``max_qi == 0``, and QI 1 at least)."""
    n = len(origins)
    qi = np.zeros(n, dtype=np.int64)
    need = max_qi + 1 if max_qi > 0 else 1
    closed = mesh.face_closed
    normals = mesh.face_normals
    F = mesh.faces
    V = mesh.vertices
    occluded = np.zeros(n, dtype=bool)
    eps = WALK_STEP * mesh.scale
    last = np.full(n, -1, dtype=np.int64)  # the face of the previous hit of each ray

    def walk(idx: np.ndarray) -> None:  # rays ``idx``; they write only their own entries
        t0 = np.zeros(len(idx))
        for _ in range(rounds):
            tm = tmax[idx]
            live = tm > t0
            idx, t0, tm = idx[live], t0[live], tm[live]
            if len(idx) == 0:
                break
            d_i = np.take(dirs, idx, axis=0)
            face, th = occluder.intersect(np.take(origins, idx, axis=0) + t0[:, None] * d_i, d_i, tm - t0)
            hit = face >= 0
            idx, t0, face, th = idx[hit], t0[hit], face[hit], th[hit]
            t_hit = t0 + th
            prev = last[idx]
            again = (prev >= 0) & (th < REHIT_STEPS * eps)
            j = np.flatnonzero(again)  # only these can be the previous crossing again
            if len(j):
                fj, pj = np.take(F, face[j], axis=0), np.take(F, prev[j], axis=0)
                shared = sum(((fj[:, k : k + 1] == pj).any(axis=1)).view(np.uint8) for k in range(3))
                again[j] = (face[j] == prev[j]) | (shared >= 2)
            last[idx] = face
            counted = ~again & ~ignored(idx, face, t_hit)
            occluded[idx] |= counted
            if max_qi == 0:  # the first counted hit decides: no sheets to count
                go = ~counted
                idx, t0 = idx[go], t_hit[go] + eps
                continue
            nd = np.einsum("ij,ij->i", np.take(normals, face, axis=0), -d_i[hit])
            facing = nd > 0
            sheet = counted & (facing | ~closed[face])
            if flat is not None:  # a face seen edge-on is no sheet in front
                j = np.flatnonzero(sheet)
                sheet[j] = np.abs(nd[j]) * _face_extent(V, np.take(F, face[j], axis=0)) >= flat[idx[j]]
            qi[idx] += sheet
            go = qi[idx] < need
            idx, t0 = idx[go], t_hit[go] + eps

    # rays are independent: large queries walk in parts, one per occluder thread
    parts = occluder.threads if n >= PARALLEL_RAYS else 1
    from lineart.core.threads import parallel_map

    parallel_map(walk, np.array_split(np.arange(n), parts), parts)
    if max_qi == 0:
        return occluded.astype(np.int64)
    return np.minimum(np.where(occluded & (qi == 0), 1, qi), need)


def _face_extent(V: np.ndarray, fv: np.ndarray) -> np.ndarray:
    """(N,) the longest edge of the triangles ``fv`` (N, 3) vertex ids, world units (column
    arithmetic: the sums of ``np.linalg.norm`` over rows, in the same order)."""
    p = [np.take(V, fv[:, k], axis=0) for k in range(3)]
    out = None
    for a, b in ((0, 2), (1, 0), (2, 1)):
        d = p[a] - p[b]
        x, y, z = d[:, 0], d[:, 1], d[:, 2]
        n = np.sqrt(x * x + y * y + z * z)
        out = n if out is None else np.maximum(out, n)
    assert out is not None
    return out


def _qi(
    mesh: Mesh,
    occluder: Occluder,
    camera: Camera,
    points: np.ndarray,
    ev: np.ndarray,
    own: np.ndarray,
    max_qi: int,
    rounds: int = 64,
    grazed: np.ndarray | None = None,
) -> np.ndarray:
    """Quantitative invisibility of ``points`` (N, 3) lying on lines with end vertices ``ev``
    (N, 2; -1 where none) and own faces ``own`` (N, 2; -1 where none).

    A hit is ignored when its face holds the line (both end vertices, or an own face), or when
    it lies on a face around one of the line's end vertices within
    :data:`~lineart.core.tolerances.GRAZE_FOOTPRINTS` pixel footprints of the point (grazing
    hits at a silhouette), or when it is within the depth tolerance of the point.
    With ``max_qi == 0`` the result is 0 or 1. ``grazed`` (N,) bool, if given, is set where a
    hit was ignored as grazing (the answer may then change along the line)."""
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    origins, dirs, dist = camera.rays_to(points)
    foot = np.asarray(camera.footprint(np.abs(dist)), dtype=np.float64)
    graze = GRAZE_FOOTPRINTS * foot
    origins, dist = rays_from_near(mesh, camera, origins, dirs, dist)  # clipped geometry hides nothing
    F = mesh.faces

    def ignored(idx: np.ndarray, face: np.ndarray, t_hit: np.ndarray) -> np.ndarray:
        fv = np.take(F, face, axis=0)
        f0, f1, f2 = fv[:, 0], fv[:, 1], fv[:, 2]
        e0, e1 = ev[idx, 0], ev[idx, 1]
        has0 = ((f0 == e0) | (f1 == e0) | (f2 == e0)) & (e0 >= 0)
        has1 = ((f0 == e1) | (f1 == e1) | (f2 == e1)) & (e1 >= 0)
        is_own = (face == own[idx, 0]) | (face == own[idx, 1])
        grazing = (has0 | has1) & (dist[idx] - t_hit < graze[idx])
        if grazed is not None:
            grazed[idx[grazing & ~(has0 & has1) & ~is_own]] = True
        return (has0 & has1) | is_own | grazing

    tmax = dist - (1e-6 * mesh.scale + 0.02 * foot)
    return count_sheets(mesh, occluder, origins, dirs, tmax, max_qi, ignored, rounds, flat=EDGE_ON_PX * foot)
