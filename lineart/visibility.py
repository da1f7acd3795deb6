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

All rays go through one :class:`Occluder` (one Embree scene per mesh, in a normalized frame so
float32 precision is relative to the model, reused for every test and every view).
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from .camera import Camera
from .edges import OCCLUDING_TYPES, EdgeSet, primary_layer
from .mesh import Mesh

#: Rays are cast in batches of this many (bounded memory).
RAY_BATCH = 1 << 20


class Occluder:
    """One Embree scene over a mesh, in a normalized frame (centre 0, diagonal 1)."""

    def __init__(self, mesh: Mesh) -> None:
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        self.mesh = mesh
        self.centre = (mesh.bounds[0] + mesh.bounds[1]) / 2.0
        self.unit = 1.0 / mesh.scale  # world -> normalized
        v = ((mesh.vertices - self.centre) * self.unit).astype(np.float32)
        self._scene = rtcore_scene.EmbreeScene()
        TriangleMesh(scene=self._scene, vertices=v, indices=mesh.faces.astype(np.int32))
        # Embree builds its BVH on the first query: do it now, so the cost is paid (and timed) here
        self._scene.run(np.zeros((1, 3), np.float32), np.array([[0.0, 0.0, 1.0]], np.float32))
        self._threads = max(1, min(4, os.cpu_count() or 1))

    def _run(self, o: np.ndarray, d: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        res = self._scene.run(o, d, dists=dist, output=1)
        return res["primID"], res["tfar"]

    def intersect(self, origins: np.ndarray, directions: np.ndarray,
                  tfar: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """First hits of rays. ``origins`` (N, 3) world, ``directions`` (N, 3) unit, ``tfar``
        (N,) world distance limit. Returns ``(face (N,) int64, -1 for none; t (N,) world)``."""
        n = len(origins)
        face = np.full(n, -1, dtype=np.int64)
        t = np.full(n, np.inf)
        if n == 0:
            return face, t
        o = ((np.asarray(origins, dtype=np.float64) - self.centre) * self.unit).astype(np.float32)
        d = np.asarray(directions, dtype=np.float32)
        dist = (np.asarray(tfar, dtype=np.float64) * self.unit).astype(np.float32)
        chunks = [(s, min(n, s + RAY_BATCH // 4)) for s in range(0, n, RAY_BATCH // 4)]
        if len(chunks) > 1 and self._threads > 1:
            # embreex releases the GIL while tracing: batches run in parallel threads
            with ThreadPoolExecutor(self._threads) as pool:
                results = list(pool.map(lambda c: self._run(o[c[0]:c[1]], d[c[0]:c[1]], dist[c[0]:c[1]]), chunks))
        else:
            results = [self._run(o[a:b], d[a:b], dist[a:b]) for a, b in chunks]
        for (a, b), (prim, tf) in zip(chunks, results):
            hit = prim >= 0
            face[a:b][hit] = prim[hit]
            t[a:b][hit] = tf[hit].astype(np.float64) / self.unit
        return face, t


@dataclass(frozen=True)
class Strokes:
    """Pieces of candidate edges with their visibility, for one camera.

    * ``source`` (N,) int64 index into the :class:`EdgeSet` rows;
    * ``edge`` (N,) int64 mesh edge id; ``types`` (N,) uint8 type mask; ``layer`` (N,) int8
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


def resolve(mesh: Mesh, edges: EdgeSet, camera: Camera, occluder: Occluder, *,
            max_qi: int = 0, timings: dict[str, float] | None = None) -> Strokes:
    """Split candidate edges where visibility can change and decide every piece by rays.

    ``max_qi``: 0 decides visible / hidden only (hidden pieces get ``qi = 1``); ``N > 0`` counts
    the sheets in front up to ``N + 1`` (so pieces with ``1 <= qi <= N`` are known exactly).
    ``timings``: if given, seconds per sub-step are added to it (``split``, ``pierce``, ``rays``).
    """
    clock = _Clock(timings)
    V = mesh.vertices
    ev = mesh.edges[edges.edge]
    a, b = V[ev[:, 0]], V[ev[:, 1]]
    ca, cb = camera.camera_coords(a), camera.camera_coords(b)
    _, radius = _bounding(mesh)
    near = 1e-4 * 2.0 * radius

    # ---- 1. near-plane clip: keep the part with depth >= near
    za, zb = ca[:, 2], cb[:, 2]
    dz = zb - za
    with np.errstate(divide="ignore", invalid="ignore"):
        lam_near = (near - za) / dz
    lo = np.where(za >= near, 0.0, np.where(dz > 0, lam_near, 2.0))
    hi = np.where(zb >= near, 1.0, np.where(dz < 0, lam_near, -1.0))
    lo, hi = np.clip(lo, 0.0, 1.0), np.clip(hi, 0.0, 1.0)
    alive = hi > lo
    # ---- 2. image clip (Liang-Barsky on the projected, near-clipped segment)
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
    cand = np.flatnonzero(alive & (l1 > l0))
    L0, L1 = l0[cand], l1[cand]
    # projected clipped segments
    P0 = camera.project_camera(ca[cand] + L0[:, None] * (cb[cand] - ca[cand]))
    P1 = camera.project_camera(ca[cand] + L1[:, None] * (cb[cand] - ca[cand]))
    Z0 = ca[cand, 2] + L0 * dz[cand]
    Z1 = ca[cand, 2] + L1 * dz[cand]

    # ---- 3. image-space crossings with occluding contours
    split_c, split_l = _crossings(edges, cand, ev[cand], P0, P1, Z0, Z1, L0, L1, persp)
    clock("split")
    # ---- 4. pierce points along the edges
    pc, pl = _pierce(mesh, occluder, cand, ev[cand], a[cand], b[cand], L0, L1)
    clock("pierce")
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
    point_id = np.arange(len(all_c), dtype=np.int64)  # split node ids, before merging
    # ---- 6. one ray per piece, at the image midpoint (perspective-correct parameter)
    src = cand[pcand]
    ea, eb = a[src], b[src]
    zi = ca[src, 2] + pl0 * dz[src]
    zj = ca[src, 2] + pl1 * dz[src]
    lm = pl0 + _lam_from_image(np.full(len(pl0), 0.5), zi, zj, persp) * (pl1 - pl0)
    mid = ea + lm[:, None] * (eb - ea)
    clock("pieces")
    qi = _qi(mesh, occluder, camera, mid, ev[src], max_qi)
    clock("rays")
    # ---- 7. merge consecutive pieces of one edge with equal qi
    brk = np.ones(len(pcand), dtype=bool)
    brk[1:] = (pcand[1:] != pcand[:-1]) | (qi[1:] != qi[:-1]) | (piece_from[1:] != piece_from[:-1] + 1)
    first = np.flatnonzero(brk)
    lastp = np.append(first[1:], len(pcand)) - 1
    rc = pcand[first]
    r_l0, r_l1 = pl0[first], pl1[lastp]
    r_qi = qi[first]
    n_v = np.int64(len(V))
    node0 = np.where(r_l0 <= 0.0, ev[cand[rc], 0], n_v + point_id[piece_from[first]])
    node1 = np.where(r_l1 >= 1.0, ev[cand[rc], 1], n_v + point_id[piece_from[lastp] + 1])
    rsrc = cand[rc]
    wa = a[rsrc] + r_l0[:, None] * (b[rsrc] - a[rsrc])
    wb = a[rsrc] + r_l1[:, None] * (b[rsrc] - a[rsrc])
    world = np.stack([wa, wb], axis=1)
    px = np.stack([camera.project(wa)[0], camera.project(wb)[0]], axis=1)
    return Strokes(
        source=rsrc, edge=edges.edge[rsrc], types=edges.types[rsrc],
        layer=primary_layer(edges.types[rsrc]), lam=np.stack([r_l0, r_l1], axis=1),
        world=world, px=px, qi=r_qi.astype(np.int16), nodes=np.stack([node0, node1], axis=1),
    )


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


def _bounding(mesh: Mesh) -> tuple[np.ndarray, float]:
    from .camera import bounding_sphere

    return bounding_sphere(mesh.vertices)


def _crossings(edges: EdgeSet, cand: np.ndarray, ev: np.ndarray, P0: np.ndarray, P1: np.ndarray,
               Z0: np.ndarray, Z1: np.ndarray, L0: np.ndarray, L1: np.ndarray,
               persp: bool) -> tuple[np.ndarray, np.ndarray]:
    """Crossings of candidate images with occluding-contour images.

    Returns ``(candidate index (M,), edge parameter (M,))`` of interior split points."""
    import shapely

    occ = np.flatnonzero((edges.types[cand] & int(OCCLUDING_TYPES)) != 0)
    if len(occ) == 0 or len(cand) == 0:
        return np.zeros(0, np.int64), np.zeros(0)
    segs = np.stack([P0, P1], axis=1)
    tree = shapely.STRtree(shapely.linestrings(segs[occ]))
    qi, ti = tree.query(shapely.linestrings(segs))  # bounding-box candidates
    ti = occ[ti]
    keep = qi != ti
    # segments sharing a mesh vertex meet only there (unless collinear): skip them
    sv = (ev[qi, 0] == ev[ti, 0]) | (ev[qi, 0] == ev[ti, 1]) | (ev[qi, 1] == ev[ti, 0]) | (ev[qi, 1] == ev[ti, 1])
    keep &= ~sv
    qi, ti = qi[keep], ti[keep]
    p, r = P0[qi], P1[qi] - P0[qi]
    q, u = P0[ti], P1[ti] - P0[ti]
    den = r[:, 0] * u[:, 1] - r[:, 1] * u[:, 0]
    qp = q - p
    lr = np.linalg.norm(r, axis=1)
    lu = np.linalg.norm(u, axis=1)
    ok = np.abs(den) > 1e-12 * lr * lu
    dd = np.where(ok, den, 1.0)
    s = (qp[:, 0] * u[:, 1] - qp[:, 1] * u[:, 0]) / dd
    t = (qp[:, 0] * r[:, 1] - qp[:, 1] * r[:, 0]) / dd
    tol = 1e-6  # pixels
    ok &= (s * lr > tol) & ((1.0 - s) * lr > tol) & (t * lu >= -tol) & ((1.0 - t) * lu >= -tol)
    qi, s = qi[ok], s[ok]
    lam = L0[qi] + _lam_from_image(s, Z0[qi], Z1[qi], persp) * (L1[qi] - L0[qi])
    return qi, lam


def _pierce(mesh: Mesh, occluder: Occluder, cand: np.ndarray, ev: np.ndarray, a: np.ndarray,
            b: np.ndarray, L0: np.ndarray, L1: np.ndarray, rounds: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """Points where candidate edges pass through a surface: rays along each edge, bounded by its
    length, continued past every hit. Hits on faces holding the edge are not piercings.
    Returns ``(candidate index (M,), edge parameter (M,))``."""
    d = b - a
    length = np.linalg.norm(d, axis=1)
    dirs = d / np.maximum(length, 1e-300)[:, None]
    eps = 1e-6 * mesh.scale
    idx = np.flatnonzero((L1 - L0) * length > 4 * eps)
    t0 = L0[idx] * length[idx] + eps
    out_c: list[np.ndarray] = []
    out_l: list[np.ndarray] = []
    F = mesh.faces
    for _ in range(rounds):
        if len(idx) == 0:
            break
        tmax = L1[idx] * length[idx] - eps
        live = tmax > t0
        idx, t0, tmax = idx[live], t0[live], tmax[live]
        origins = a[idx] + t0[:, None] * dirs[idx]
        face, th = occluder.intersect(origins, dirs[idx], tmax - t0)
        hit = face >= 0
        idx, t0, face, th = idx[hit], t0[hit], face[hit], th[hit]
        fv = F[face]
        own = ((fv == ev[idx, 0:1]).any(1) & (fv == ev[idx, 1:2]).any(1))
        t_hit = t0 + th
        real = ~own
        out_c.append(idx[real])
        out_l.append(t_hit[real] / length[idx[real]])
        t0 = t_hit + eps
    if not out_c:
        return np.zeros(0, np.int64), np.zeros(0)
    return np.concatenate(out_c), np.concatenate(out_l)


def _qi(mesh: Mesh, occluder: Occluder, camera: Camera, points: np.ndarray, ev: np.ndarray,
        max_qi: int, rounds: int = 64) -> np.ndarray:
    """Quantitative invisibility of ``points`` (N, 3) lying on edges ``ev`` (N, 2).

    A hit is ignored when its face holds the edge, or when it lies on a face around one of the
    edge's ends within two pixel footprints of the point (grazing hits at a silhouette), or when
    it is within the depth tolerance of the point. With ``max_qi == 0`` the result is 0 or 1."""
    n = len(points)
    qi = np.zeros(n, dtype=np.int64)
    if n == 0:
        return qi
    if camera.perspective:
        vec = points - camera.eye
        dist = np.linalg.norm(vec, axis=1)
        dirs = vec / np.maximum(dist, 1e-300)[:, None]
        origins = np.broadcast_to(camera.eye, points.shape).copy()
    else:
        dirs = np.broadcast_to(camera.forward, points.shape).copy()
        dist = (points - camera.eye) @ camera.forward
        origins = points - dist[:, None] * dirs
    depth = dist if camera.perspective else np.abs(dist)
    foot = np.asarray(camera.footprint(depth), dtype=np.float64)
    tol = 1e-6 * mesh.scale + 0.02 * foot
    graze = 2.0 * foot
    need = max_qi + 1 if max_qi > 0 else 1
    closed = mesh.face_closed
    F = mesh.faces
    normals = mesh.face_normals
    occluded = np.zeros(n, dtype=bool)
    idx = np.arange(n)
    t0 = np.zeros(n)
    eps = 1e-6 * mesh.scale
    for _ in range(rounds):
        if len(idx) == 0:
            break
        tmax = dist[idx] - tol[idx]
        live = tmax > t0
        idx, t0, tmax = idx[live], t0[live], tmax[live]
        face, th = occluder.intersect(origins[idx] + t0[:, None] * dirs[idx], dirs[idx], tmax - t0)
        hit = face >= 0
        idx, t0, face, th = idx[hit], t0[hit], face[hit], th[hit]
        t_hit = t0 + th
        fv = F[face]
        has0 = (fv == ev[idx, 0:1]).any(1)
        has1 = (fv == ev[idx, 1:2]).any(1)
        ignored = (has0 & has1) | ((has0 | has1) & (dist[idx] - t_hit < graze[idx]))
        counted = ~ignored
        # front-facing sheets of closed solids count; every sheet of an open surface counts
        facing = np.einsum("ij,ij->i", normals[face], -dirs[idx]) > 0
        qi[idx] += counted & (facing | ~closed[face])
        occluded[idx] |= counted
        stop = counted if max_qi == 0 else qi[idx] >= need
        idx, t0 = idx[~stop], t_hit[~stop] + eps
    if max_qi == 0:
        return occluded.astype(np.int64)
    # a point behind only back faces of a closed solid (eye inside it) is still hidden
    return np.minimum(np.where(occluded & (qi == 0), 1, qi), need)
