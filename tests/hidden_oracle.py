"""Independent hidden-line reference for lineart's ``hidden`` layer.

``tests/oracle.py`` is the reference for what the image *shows*; this module is the reference
for what lies *behind*. It shares no visibility code with lineart: it takes lineart's cleaned
mesh (``lineart.load``: vertices, faces, materials only -- the same triangles lineart draws) and
does everything else itself, in float64 numpy:

1. **Feature edges**, classified from the faces alone: borders (one face), non-manifold edges
   (three or more faces, always a feature), creases (angle between the two normals, turned
   consistently across the edge, at least ``crease_deg``), material boundaries, silhouettes
   with respect to the eye (one face towards the eye, the other away, after turning the second
   face consistently with the first, so the file's winding does not matter), and intersection
   curves (every pair of faces sharing no vertex whose triangles cross, found with a 3D grid
   and an exact edge/triangle test).
2. **Samples** every half pixel along each feature's image (perspective-correct), inside the
   image and in front of the near plane.
3. **Quantitative invisibility** of each sample: the ray from the eye (perspective) or along
   the view direction (orthographic) to the sample is tested against every triangle whose image
   bounding box holds the sample (image tiles as the broad phase, the sample's pixel inside the
   triangle's image and the distance to its plane in float64 as the exact test). Hits on the
   feature's own faces do not count, nor surfaces *at* the sample (within
   :data:`SAME_DEPTH_PX` pixel footprints of its depth: the sample lies on them), nor
   *grazing* hits: faces holding a vertex of the feature less than :data:`DEPTH_TOL_PX`
   footprints in front (a polyhedral silhouette's own neighbourhood). Every other face in front
   counts, however close. Hits of one surface at one distance that share a vertex (a ray through
   a shared edge or vertex) count once. A component that is closed (every edge has two faces)
   counts ``ceil(n / 2)`` for its ``n`` hits (the sheets it puts in front, whatever its
   winding), an open component counts every hit.
4. **Ambiguous samples**, where the count is not defined by the geometry, are marked
   (:attr:`Samples.ambiguous`) and left out of the comparisons:

   * *edge-on*: a face in front whose image is a sliver narrower than :data:`EDGE_ON_PX`
     passes through the sample's pixel: the ray runs in the face's plane (axis-aligned
     orthographic views of CAD parts: silhouettes lying in edge-on faces);
   * *on a contour*: the ray passes within :data:`CONTOUR_PX` of the image of an occluding
     contour (silhouette, border, non-manifold edge) in front: the count jumps there (a hidden
     edge exactly behind a visible outline);
   * *coincident sheets*: two faces in front at one depth (within :data:`SAME_DEPTH_PX`) that
     share no vertex, or belong to different components: duplicated or touching sheets, or
     sheets crossing exactly there; whether they are one sheet or two is a convention.

   The counts of the rays :data:`NUDGE_PX` beside an ambiguous sample are its *limits*
   (:attr:`Samples.limits`): a stricter comparison accepts its own count or one of them.

   A sample with a grazing hit has two counts, both right: without it (``qi``, the drawing's
   tolerance) and with it (``qi_graze``, the exact geometry); lineart may give either.

The reference hidden set is then the samples all of whose right counts (:meth:`HiddenReference.bounds`:
``qi``, ``qi_graze`` and, for an ambiguous sample, its limits; anything for an ambiguous sample
without limits) are >= 1, less those within :data:`VISIBLE_WINS_PX` of a visible (QI 0) line
sample ("visible wins": a hidden line that coincides with a visible one is not drawn) and the
*neutral* ones (:meth:`HiddenReference.neutral`: samples whose right counts include 0 and more,
and hidden ones within :data:`VISIBLE_WINS_PX` of one of those that the image shows as a line;
either choice is right there). Drawings are compared by sampling their polylines (vector
ink, no rasterizer): precision = share of drawn ink within ``tol`` px of a reference sample
(ink near a neutral sample and no reference one counts neither way), recall = share of
reference samples within ``tol`` px of drawn ink. QI levels are compared on the samples that
are not ambiguous, either count accepted (:func:`qi_agreement`).

Units: world units for positions and depths, pixels for image coordinates, degrees for angles.
Image coordinates follow ``CAMERA.md`` (x right, y down, pixel (i, j) covers [i, i+1) x [j, j+1)).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from itertools import pairwise
from typing import Any

import numpy as np
from oracle import NEAR_FACTOR, Camera, camera_from_dict
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

#: Sample spacing along feature images, pixels.
STEP_PX = 0.5
#: Hits on faces holding a vertex of the feature less than this many pixel footprints in front
#: of a sample do not hide it (grazing: a polyhedral silhouette's own neighbourhood).
DEPTH_TOL_PX = 2.0
#: A surface within this many pixel footprints (plus :data:`SAME_DEPTH_REL` of the scene
#: diagonal) of a depth is *at* that depth: a sample lying on another surface, coincident sheets.
SAME_DEPTH_PX = 0.05
SAME_DEPTH_REL = 1e-6
#: A face whose image is narrower than this (pixels) is edge-on: the view ray lies in its plane.
EDGE_ON_PX = 1e-3
#: A ray passing within this distance (pixels, in the image) of an occluding contour in front
#: passes through it: the count jumps there.
CONTOUR_PX = 1e-3
#: An ambiguous sample's count has the limits of the rays this far (pixels) beside it.
NUDGE_PX = 0.01
#: Hidden samples within this distance (pixels) of a visible line sample are not drawn.
VISIBLE_WINS_PX = 1.5
#: A visible (QI 0) sample is a visible *line* when the per-pixel reference (tests/oracle.py)
#: has a line pixel within this distance (pixels): the image shows it.
SHOWN_PX = 1.5
#: Image tile size of the broad phase, pixels.
TILE_PX = 16
#: (sample, triangle) pairs tested per batch.
BATCH_PAIRS = 1_000_000

BORDER, SILHOUETTE, CREASE, MATERIAL, NON_MANIFOLD, INTERSECTION = 1, 2, 4, 8, 16, 32


@dataclass
class Topology:
    """Edges of a triangle mesh, computed here (not lineart's).

    ``edges`` (E, 2) int64 sorted vertex pairs; ``offsets`` (E + 1,) and ``faces`` CSR of the
    faces around each edge; ``forward`` per CSR entry: the face runs the edge from ``edges[e, 0]``
    to ``edges[e, 1]``; ``component`` (F,) face components through two-face edges; ``closed``
    (F,) the face's component has only two-face edges."""

    edges: np.ndarray
    offsets: np.ndarray
    faces: np.ndarray
    forward: np.ndarray
    component: np.ndarray
    closed: np.ndarray

    @property
    def valence(self) -> np.ndarray:
        return np.diff(self.offsets)


def topology(faces: np.ndarray, n_vertices: int) -> Topology:
    """Unique undirected edges of ``faces`` (F, 3) and the faces around each (see Topology)."""
    f = np.asarray(faces, dtype=np.int64)
    a = f.reshape(-1)
    b = f[:, [1, 2, 0]].reshape(-1)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * n_vertices + hi
    order = np.argsort(key, kind="stable")
    uniq, first, _ = np.unique(key[order], return_index=True, return_inverse=True)
    edges = np.stack([uniq // n_vertices, uniq % n_vertices], axis=1)
    offsets = np.append(first, len(order)).astype(np.int64)
    owner = order // 3
    forward = a[order] < b[order]
    val = np.diff(offsets)
    # components through two-face edges; closed when no face touches another kind of edge
    two = np.flatnonzero(val == 2)
    g = coo_matrix((np.ones(len(two)), (owner[offsets[two]], owner[offsets[two] + 1])), shape=(len(f), len(f)))
    _, comp = connected_components(g, directed=False)
    bad = np.repeat(val != 2, val)
    open_face = np.zeros(len(f), dtype=bool)
    open_face[owner[bad]] = True
    comp_open = np.bincount(comp, weights=open_face, minlength=comp.max() + 1) > 0
    return Topology(edges, offsets, owner, forward, comp.astype(np.int64), ~comp_open[comp])


def _unit_normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


@dataclass
class Features:
    """Feature lines: ``world`` (K, 2, 3) end points, ``kind`` (K,) bitmask, ``edge`` (K,) index
    into :attr:`Topology.edges` (-1 for intersection segments), ``own`` (K, M) faces the line lies
    on (-1 padded)."""

    world: np.ndarray
    kind: np.ndarray
    edge: np.ndarray
    own: np.ndarray


def classify(v: np.ndarray, f: np.ndarray, mat: np.ndarray, topo: Topology, cam: Camera, crease_deg: float) -> Features:
    """Feature mesh edges for ``cam`` (see module docstring); intersections not included."""
    val = topo.valence
    n = _unit_normals(v, f)
    e = np.arange(len(topo.edges))
    kind = np.zeros(len(e), dtype=np.int64)
    kind[val == 1] |= BORDER
    kind[val >= 3] |= NON_MANIFOLD
    two = np.flatnonzero(val == 2)
    i0 = topo.offsets[two]
    fa, fb = topo.faces[i0], topo.faces[i0 + 1]
    # turn face b consistently with face a: they must run the shared edge in opposite directions
    sign_b = np.where(topo.forward[i0] == topo.forward[i0 + 1], -1.0, 1.0)
    na, nb = n[fa], n[fb] * sign_b[:, None]
    cosang = np.einsum("ij,ij->i", na, nb)
    kind[two[cosang <= math.cos(math.radians(crease_deg)) + 1e-12]] |= CREASE
    kind[two[mat[fa] != mat[fb]]] |= MATERIAL
    if cam.ortho:
        view_a = np.broadcast_to(-cam.forward, na.shape)
        view_b = view_a
        eps = 1e-9
    else:
        view_a = cam.eye - v[f[fa, 0]]
        view_b = cam.eye - v[f[fb, 0]]
        eps = 1e-9 * float(np.linalg.norm(v.max(0) - v.min(0)))
    front_a = np.einsum("ij,ij->i", na, view_a) > eps
    front_b = np.einsum("ij,ij->i", nb, view_b) > eps
    kind[two[front_a != front_b]] |= SILHOUETTE
    # non-manifold edges with faces of several materials
    many = np.flatnonzero(val >= 3)
    if len(many):
        idx = np.repeat(topo.offsets[many], val[many]) + _local(val[many])
        m = mat[topo.faces[idx]]
        grp = np.repeat(np.arange(len(many)), val[many])
        lo = np.minimum.reduceat(m, np.cumsum(val[many]) - val[many])
        hi = np.maximum.reduceat(m, np.cumsum(val[many]) - val[many])
        kind[many[lo != hi]] |= MATERIAL
        del grp
    sel = np.flatnonzero(kind != 0)
    width = int(val[sel].max()) if len(sel) else 1
    own = np.full((len(sel), width), -1, dtype=np.int64)
    cnt = val[sel]
    rows = np.repeat(np.arange(len(sel)), cnt)
    cols = _local(cnt)
    own[rows, cols] = topo.faces[np.repeat(topo.offsets[sel], cnt) + cols]
    world = v[topo.edges[sel]]
    return Features(world, kind[sel], sel, own)


def _local(counts: np.ndarray) -> np.ndarray:
    """0..c-1 for each count c, concatenated."""
    counts = np.asarray(counts, dtype=np.int64)
    return np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)


def _ray_triangle(o: np.ndarray, d: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(N,) bool: rays o + s d (N, 3) meet triangles t (N, 3, 3) at some s (Moeller-Trumbore)."""
    e1, e2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    pv = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, pv)
    ok = np.abs(det) > 1e-300
    inv = 1.0 / np.where(ok, det, 1.0)
    tv = o - t[:, 0]
    u = np.einsum("ij,ij->i", tv, pv) * inv
    qv = np.cross(tv, e1)
    w = np.einsum("ij,ij->i", d, qv) * inv
    return ok & (u >= -1e-12) & (w >= -1e-12) & (u + w <= 1 + 1e-12)


def _segment_triangle(
    p: np.ndarray, q: np.ndarray, t0: np.ndarray, t1: np.ndarray, t2: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Segments p->q (N, 3) against triangles (t0, t1, t2) (N, 3 each): ``(hit (N,), point (N, 3))``."""
    d = q - p
    e1, e2 = t1 - t0, t2 - t0
    pv = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, pv)
    scale = np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1) * np.linalg.norm(d, axis=1)
    ok = np.abs(det) > 1e-12 * np.maximum(scale, 1e-300)
    inv = 1.0 / np.where(ok, det, 1.0)
    tv = p - t0
    u = np.einsum("ij,ij->i", tv, pv) * inv
    qv = np.cross(tv, e1)
    w = np.einsum("ij,ij->i", d, qv) * inv
    s = np.einsum("ij,ij->i", e2, qv) * inv
    hit = ok & (u >= 0) & (w >= 0) & (u + w <= 1) & (s >= 0) & (s <= 1)
    return hit, p + s[:, None] * d


def intersections(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where faces sharing no vertex cross: ``(segments (S, 2, 3), faces (S, 2))``.

    Broad phase: a uniform 3D grid over the triangles' bounding boxes (cell about twice the
    median box size, doubled until the table stays small); exact phase: the 3 edges of each
    triangle against the other triangle; the segment joins the two crossing points farthest
    apart. Coplanar pairs give no segment."""
    tri = v[f]
    lo, hi = tri.min(axis=1), tri.max(axis=1)
    size = float(np.median((hi - lo).max(axis=1)))
    diag = float(np.linalg.norm(v.max(0) - v.min(0)))
    cell = max(2.0 * size, 1e-9 * diag)
    origin = lo.min(axis=0)
    while True:
        c0 = np.floor((lo - origin) / cell).astype(np.int64)
        c1 = np.floor((hi - origin) / cell).astype(np.int64)
        ext = c1 - c0 + 1
        count = ext.prod(axis=1)
        if count.sum() <= 4_000_000:
            break
        cell *= 2.0
    owner = np.repeat(np.arange(len(f)), count)
    k = _local(count)
    ex = ext[owner]
    cx = c0[owner, 0] + k % ex[:, 0]
    cy = c0[owner, 1] + (k // ex[:, 0]) % ex[:, 1]
    cz = c0[owner, 2] + k // (ex[:, 0] * ex[:, 1])
    dims = c1.max(axis=0) + 1
    key = (cx * dims[1] + cy) * dims[2] + cz
    order = np.argsort(key, kind="stable")
    key, owner = key[order], owner[order]
    start = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    n_in = np.diff(np.append(start, len(key)))
    multi = n_in >= 2
    start, n_in = start[multi], n_in[multi]
    # all pairs within each cell: entry q of a cell of m pairs with the entries after it
    cell_of = np.repeat(np.arange(len(start)), n_in)
    q = _local(n_in)
    later = n_in[cell_of] - 1 - q
    ent = np.repeat(start[cell_of] + q, later)
    partner = ent + 1 + _local(later)
    A, B = owner[ent], owner[partner]
    keep = (A != B) & ~(f[A][:, :, None] == f[B][:, None, :]).any(axis=(1, 2))
    keep &= (lo[A] <= hi[B]).all(1) & (lo[B] <= hi[A]).all(1)
    A, B = A[keep], B[keep]
    pair = np.sort(np.minimum(A, B) * len(f) + np.maximum(A, B))
    pair = pair[np.r_[True, pair[1:] != pair[:-1]]] if len(pair) else pair
    a, b = pair // len(f), pair % len(f)
    # each triangle must straddle the other's plane (coplanar pairs give no segment)
    tol = 1e-12 * diag

    def straddles(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        side = np.einsum("ikj,ij->ik", tri[y] - tri[x][:, :1], _unit_normals(v, f[x]))
        return (side.max(axis=1) >= -tol) & (side.min(axis=1) <= tol) & (np.abs(side).max(axis=1) > tol)

    ok = straddles(a, b)
    a, b = a[ok], b[ok]
    ok = straddles(b, a)
    a, b = a[ok], b[ok]
    segs, owners = [], []
    for s in range(0, len(a), 200_000):
        aa, bb = a[s : s + 200_000], b[s : s + 200_000]
        pts, oks = [], []
        for x, y in ((aa, bb), (bb, aa)):
            tx, ty = tri[x], tri[y]
            for k0, k1 in ((0, 1), (1, 2), (2, 0)):
                ok, p = _segment_triangle(tx[:, k0], tx[:, k1], ty[:, 0], ty[:, 1], ty[:, 2])
                pts.append(p)
                oks.append(ok)
        P = np.stack(pts, axis=1)  # (n, 6, 3)
        OK = np.stack(oks, axis=1)
        dist = np.linalg.norm(P[:, :, None] - P[:, None, :], axis=-1)
        dist = np.where(OK[:, :, None] & OK[:, None, :], dist, -1.0)
        flat = dist.reshape(len(P), -1).argmax(axis=1)
        best = dist.reshape(len(P), -1)[np.arange(len(P)), flat]
        good = best > 1e-9 * diag
        i0, i1 = flat // 6, flat % 6
        rows = np.arange(len(P))
        seg = np.stack([P[rows, i0], P[rows, i1]], axis=1)
        segs.append(seg[good])
        owners.append(np.stack([aa, bb], axis=1)[good])
    if not segs:
        return np.zeros((0, 2, 3)), np.zeros((0, 2), dtype=np.int64)
    return np.concatenate(segs), np.concatenate(owners)


@dataclass
class Samples:
    """Feature samples: ``px`` (N, 2) pixels, ``point`` (N, 3) world, ``depth`` (N,) camera
    depth, ``line`` (N,) feature index, ``edge`` (N,) topology edge (-1: intersection), ``lam``
    (N,) parameter along the edge from ``edges[e, 0]``, ``kind`` (N,) bitmask, ``qi`` (N,) int64,
    ``qi_graze`` (N,) int64 the count with the grazing hits (>= ``qi``; differs where whether the
    sample is hidden is a matter of tolerance), ``ambiguous`` (N,) bool: the count is not defined
    there (see module docstring), ``limits`` (N, 4, 2) int64: for ambiguous samples, ``qi`` and
    ``qi_graze`` of the rays :data:`NUDGE_PX` beside them (right, left, down, up; -1 where that
    ray is ambiguous too or the sample is not)."""

    px: np.ndarray
    point: np.ndarray
    depth: np.ndarray
    line: np.ndarray
    edge: np.ndarray
    lam: np.ndarray
    kind: np.ndarray
    qi: np.ndarray
    qi_graze: np.ndarray
    ambiguous: np.ndarray
    limits: np.ndarray


def _sample(feat: Features, cam: Camera, near: float, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample points of the features' images every ``step`` px: ``(line (N,), lam (N,), point (N, 3))``."""
    a, b = feat.world[:, 0], feat.world[:, 1]
    _, za = cam.project(a)
    _, zb = cam.project(b)
    # clip to the near plane in 3D
    dz = zb - za
    with np.errstate(divide="ignore", invalid="ignore"):
        ln = (near - za) / dz
    l0 = np.where(za >= near, 0.0, np.where(dz > 0, ln, 2.0))
    l1 = np.where(zb >= near, 1.0, np.where(dz < 0, ln, -1.0))
    alive = np.flatnonzero(l1 > l0)
    a0 = a[alive] + l0[alive, None] * (b[alive] - a[alive])
    a1 = a[alive] + l1[alive, None] * (b[alive] - a[alive])
    p0, z0 = cam.project(a0)
    p1, z1 = cam.project(a1)
    length = np.linalg.norm(p1 - p0, axis=1)
    cnt = np.maximum(1, np.ceil(length / step)).astype(np.int64)
    own = np.repeat(np.arange(len(alive)), cnt)
    mu = (_local(cnt) + 0.5) / cnt[own]
    if cam.ortho:
        t = mu
    else:
        t = mu * z0[own] / ((1.0 - mu) * z1[own] + mu * z0[own])
    lam = l0[alive][own] + t * (l1[alive] - l0[alive])[own]
    line = alive[own]
    point = a[line] + lam[:, None] * (b[line] - a[line])
    return line, lam, point


def _edge_on_entry(t: np.ndarray, n: np.ndarray, o: np.ndarray, d: np.ndarray, tol: np.ndarray) -> np.ndarray:
    """(N,) distance along rays ``o + s d`` (N, 3; ``d`` unit) where they enter triangles ``t``
    (N, 3, 3) lying in a plane through the ray (unit normals ``n`` (N, 3)), +inf where the ray
    misses; ``tol`` (N,) world: how far from the ray a point still counts as on it."""
    rel = t - o[:, None, :]
    a = np.einsum("nkj,nj->nk", rel, d)  # along the ray
    side = np.cross(n, d)
    side /= np.maximum(np.linalg.norm(side, axis=1, keepdims=True), 1e-300)
    b = np.einsum("nkj,nj->nk", rel, side)  # across the ray, in the plane
    b = np.where(np.abs(b) <= tol[:, None], 0.0, b)
    best = np.where(b == 0.0, a, np.inf).min(axis=1)
    b1, a1 = np.roll(b, -1, axis=1), np.roll(a, -1, axis=1)
    cross = b * b1 < 0
    with np.errstate(divide="ignore", invalid="ignore"):
        at = a + (a1 - a) * b / np.where(cross, b - b1, 1.0)
    return np.minimum(best, np.where(cross, at, np.inf).min(axis=1))


def count_in_front(
    v: np.ndarray,
    f: np.ndarray,
    topo: Topology,
    cam: Camera,
    point: np.ndarray,
    px: np.ndarray,
    own: np.ndarray,
    near: float,
    feature_verts: np.ndarray | None = None,
    occluding: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Quantitative invisibility of world ``point`` (N, 3) at pixels ``px`` (N, 2), ignoring the
    faces ``own`` (N, M) and grazing hits on faces holding one of ``feature_verts`` (N, K; -1
    padded); ``occluding`` (F, 3) bool: the face's edge k -> k + 1 is an occluding contour
    (silhouette, border, non-manifold). Returns ``(qi (N,) int64, qi_graze (N,) int64: the
    count with the grazing hits, ambiguous (N,) bool)`` (see module docstring)."""
    n = len(point)
    if n == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool)
    if feature_verts is None:
        feature_verts = np.full((n, 1), -1, dtype=np.int64)
    if occluding is None:
        occluding = np.zeros((len(f), 3), dtype=bool)
    W, H = cam.width, cam.height
    nx, ny = -(-W // TILE_PX), -(-H // TILE_PX)
    tri = v[f]
    tp, tz = cam.project(tri.reshape(-1, 3))
    tp, tz = tp.reshape(-1, 3, 2), tz.reshape(-1, 3)
    behind = (tz <= near).any(axis=1)  # projection unusable: test against every tile
    bad = behind | ~np.isfinite(tp).all(axis=(1, 2))
    P = np.where(bad[:, None, None], 0.0, np.nan_to_num(tp))
    Q = np.roll(P, -1, axis=1)
    edge_len = np.linalg.norm(Q - P, axis=2)  # (F, 3) image edge lengths, px
    u, w = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
    area2 = np.abs(u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0])
    # edge-on faces: the image is a sliver narrower than EDGE_ON_PX (the view ray lies in the plane)
    edge_on = ~bad & (area2 < EDGE_ON_PX * np.maximum(edge_len.max(axis=1), 1e-300))
    grow = np.where(edge_on, EDGE_ON_PX, 0.0)  # edge-on faces: pixels within EDGE_ON_PX of the sliver
    tlo = np.where(bad[:, None], 0.0, np.nan_to_num(tp.min(axis=1)) - grow[:, None])
    thi = np.where(bad[:, None], float(max(W, H)), np.nan_to_num(tp.max(axis=1)) + grow[:, None])
    inside = (thi[:, 0] >= 0) & (thi[:, 1] >= 0) & (tlo[:, 0] <= W) & (tlo[:, 1] <= H)
    inside &= tz.max(axis=1) > near
    tri_id = np.flatnonzero(inside)
    x0 = np.clip(np.floor(tlo[tri_id, 0] / TILE_PX), 0, nx - 1).astype(np.int64)
    x1 = np.clip(np.floor(thi[tri_id, 0] / TILE_PX), 0, nx - 1).astype(np.int64)
    y0 = np.clip(np.floor(tlo[tri_id, 1] / TILE_PX), 0, ny - 1).astype(np.int64)
    y1 = np.clip(np.floor(thi[tri_id, 1] / TILE_PX), 0, ny - 1).astype(np.int64)
    ex, ey = x1 - x0 + 1, y1 - y0 + 1
    cnt = ex * ey
    e_tri = np.repeat(tri_id, cnt)
    k = _local(cnt)
    e_tile = (np.repeat(y0, cnt) + k // np.repeat(ex, cnt)) * nx + np.repeat(x0, cnt) + k % np.repeat(ex, cnt)
    # samples by tile
    sx = np.clip(np.floor(px[:, 0] / TILE_PX), 0, nx - 1).astype(np.int64)
    sy = np.clip(np.floor(px[:, 1] / TILE_PX), 0, ny - 1).astype(np.int64)
    s_tile = sy * nx + sx
    s_order = np.argsort(s_tile, kind="stable")
    s_count = np.bincount(s_tile, minlength=nx * ny)
    s_start = np.cumsum(s_count) - s_count
    per_entry = s_count[e_tile]
    keep = per_entry > 0
    e_tri, e_tile, per_entry = e_tri[keep], e_tile[keep], per_entry[keep]
    # rays to the samples
    if cam.ortho:
        d_all = np.broadcast_to(cam.forward, point.shape)
        t_s = (point - cam.eye) @ cam.forward
        o_all = point - t_s[:, None] * d_all
        foot = np.full(n, 1.0 / cam.scale)
    else:
        vec = point - cam.eye
        t_s = np.linalg.norm(vec, axis=1)
        d_all = vec / t_s[:, None]
        o_all = np.broadcast_to(cam.eye, point.shape)
        foot = (vec @ cam.forward) / cam.scale
    diag = float(np.linalg.norm(v.max(0) - v.min(0)))
    same = SAME_DEPTH_PX * foot + SAME_DEPTH_REL * diag  # (N,) world: "at the sample's depth"
    graze = DEPTH_TOL_PX * foot  # (N,) world: grazing hits of the feature's own neighbourhood
    t_min = near
    # exact test, two steps: the sample's pixel inside the triangle's image (edge functions, for
    # triangles wholly in front of the near plane; that is the ray from the eye meeting the
    # triangle), then the distance along the ray to the triangle's plane
    ea = P[:, :, 1] - Q[:, :, 1]  # edge function a x + b y + c, positive inside for either winding
    eb = Q[:, :, 0] - P[:, :, 0]
    ec = P[:, :, 0] * Q[:, :, 1] - Q[:, :, 0] * P[:, :, 1]
    area = ec.sum(axis=1)
    sgn = np.where(area < 0, -1.0, 1.0)
    coef = np.stack([ea, eb, ec], axis=-1) * sgn[:, None, None]  # (F, 3 edges, 3)
    # edge-on faces: distances in pixels to each edge's line, positive on the sliver's side
    coef = np.where(edge_on[:, None, None], coef / np.maximum(edge_len, 1e-300)[:, :, None], coef)
    coef = coef.reshape(len(f), 9)
    slack = np.where(edge_on, EDGE_ON_PX, 1e-9 * np.abs(coef[:, [2, 5, 8]]).max(axis=1) + 1e-12)
    tn = _unit_normals(v, f)
    V0 = tri[:, 0]
    amb = np.zeros(n, dtype=bool)
    hit_s, hit_f, hit_t, hit_c = [], [], [], []
    bounds = np.searchsorted(np.cumsum(per_entry), np.arange(0, per_entry.sum() + BATCH_PAIRS, BATCH_PAIRS))
    bounds = np.unique(np.clip(np.append(0, bounds), 0, len(e_tri)))
    for lo_i, hi_i in pairwise(bounds):
        et, etile, pe = e_tri[lo_i:hi_i], e_tile[lo_i:hi_i], per_entry[lo_i:hi_i]
        ft = np.repeat(et, pe)
        s = s_order[np.repeat(s_start[etile], pe) + _local(pe)]
        x, y = px[s, 0], px[s, 1]
        c = coef[ft]
        sl = slack[ft]
        inside = bad[ft] | (
            (c[:, 0] * x + c[:, 1] * y + c[:, 2] >= -sl)
            & (c[:, 3] * x + c[:, 4] * y + c[:, 5] >= -sl)
            & (c[:, 6] * x + c[:, 7] * y + c[:, 8] >= -sl)
        )
        ft, s, x, y, c = ft[inside], s[inside], x[inside], y[inside], c[inside]
        fine = ~(own[s] == ft[:, None]).any(axis=1)
        ft, s, x, y, c = ft[fine], s[fine], x[fine], y[fine], c[fine]
        # an edge-on face in front of the sample, its sliver through the sample's pixel: the ray
        # runs in its plane and the count is not defined; edge-on faces never count
        eo = np.flatnonzero(edge_on[ft])
        if len(eo):
            front = _edge_on_entry(tri[ft[eo]], tn[ft[eo]], o_all[s[eo]], d_all[s[eo]], EDGE_ON_PX * foot[s[eo]])
            front = s[eo[front < t_s[s[eo]] - same[s[eo]]]]
            amb[front] = True
        eo = edge_on[ft]
        ft, s, x, y, c = ft[~eo], s[~eo], x[~eo], y[~eo], c[~eo]
        # the pixel within CONTOUR_PX of the image of one of the face's occluding edges
        dist = np.stack([c[:, 3 * j] * x + c[:, 3 * j + 1] * y + c[:, 3 * j + 2] for j in range(3)], axis=1)
        dist = np.abs(dist) / np.maximum(edge_len[ft], 1e-300)
        on_contour = (occluding[ft] & (dist <= CONTOUR_PX)).any(axis=1) & ~bad[ft]
        d, o = d_all[s], o_all[s]
        nrm = tn[ft]
        den = np.einsum("ij,ij->i", nrm, d)
        ok = np.abs(den) > 1e-12
        t = np.einsum("ij,ij->i", nrm, V0[ft] - o) / np.where(ok, den, 1.0)
        ok &= (t > t_min) & (t < t_s[s] + same[s])
        b = np.flatnonzero(ok & bad[ft])  # near-plane triangles: the full 3D test
        if len(b):
            hit3 = _ray_triangle(o[b], d[b], tri[ft[b]])
            ok[b] = hit3
        hit_s.append(s[ok])
        hit_f.append(ft[ok])
        hit_t.append(t[ok])
        hit_c.append(on_contour[ok])
    hs = np.concatenate(hit_s) if hit_s else np.zeros(0, np.int64)
    hf = np.concatenate(hit_f) if hit_f else np.zeros(0, np.int64)
    ht = np.concatenate(hit_t) if hit_t else np.zeros(0)
    hc = np.concatenate(hit_c) if hit_c else np.zeros(0, dtype=bool)
    # a surface through the sample (within `same` of its depth) does not hide it: the sample lies
    # on it. Grazing: faces holding a vertex of the feature, less than DEPTH_TOL_PX footprints in
    # front: whether they hide it is a matter of tolerance (both counts are kept)
    gap = t_s[hs] - ht
    fv = f[hf]
    touch = ((fv[:, :, None] == feature_verts[hs][:, None, :]) & (feature_verts[hs][:, None, :] >= 0)).any(axis=(1, 2))
    grazing = touch & (gap > same[hs]) & (gap < graze[hs])
    count = (gap > same[hs]) & ~grazing
    # the ray through an occluding contour in front: the count jumps there
    amb[hs[count & hc]] = True
    qi, tie_amb = _sheets(hs[count], hf[count], ht[count], n, f, topo, same)
    qi_graze, tie_graze = _sheets(hs[count | grazing], hf[count | grazing], ht[count | grazing], n, f, topo, same)
    return qi, qi_graze, amb | tie_amb | tie_graze


def _sheets(
    hs: np.ndarray, hf: np.ndarray, ht: np.ndarray, n: int, f: np.ndarray, topo: Topology, same: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Sheets in front of ``n`` samples from their counted hits (sample ``hs``, face ``hf``,
    distance ``ht``): ``(qi (n,) int64, ambiguous (n,) bool: coincident sheets)``."""
    amb = np.zeros(n, dtype=bool)
    order = np.lexsort((ht, hs))
    hs, hf, ht = hs[order], hf[order], ht[order]
    comp = topo.component[hf]
    # consecutive hits of one sample at one depth: through a shared edge or vertex of one surface
    # they count once; faces sharing no vertex there are coincident sheets (or sheets crossing
    # exactly there): the count is not defined
    tie = np.zeros(len(hs), dtype=bool)
    tie[1:] = (hs[1:] == hs[:-1]) & (np.abs(ht[1:] - ht[:-1]) <= same[hs[1:]])
    fv = f[hf]
    shared = np.zeros(len(hs), dtype=bool)
    shared[1:] = (fv[1:, :, None] == fv[:-1, None, :]).any(axis=(1, 2))
    one = shared & (comp == np.roll(comp, 1))
    amb[hs[tie & ~one]] = True
    dup = tie & one
    hs, comp = hs[~dup], comp[~dup]
    # per (sample, component): n hits; closed -> ceil(n / 2) sheets, open -> n
    ncomp = int(topo.component.max()) + 1
    ks, kc = np.unique(hs * ncomp + comp, return_counts=True)
    sample_of, comp_of = ks // ncomp, ks % ncomp
    comp_closed = np.zeros(ncomp, dtype=bool)
    comp_closed[topo.component] = topo.closed
    sheets = np.where(comp_closed[comp_of], (kc + 1) // 2, kc)
    return np.bincount(sample_of, weights=sheets, minlength=n).astype(np.int64), amb


@dataclass
class HiddenReference:
    """The reference for one mesh and camera: ``samples`` (all feature samples with their QI),
    ``topo`` (the edges), ``camera`` and ``n_features``."""

    samples: Samples
    topo: Topology
    camera: Camera
    n_intersections: int

    def visible(self, shown: np.ndarray | None = None) -> np.ndarray:
        """(N,) bool: samples with QI 0; with ``shown`` (the (H, W) bool line image of
        :func:`oracle.reference_lines`) only those within :data:`SHOWN_PX` of a line pixel centre
        (visible edges the image does not show as a line, e.g. tiny folds, are no visible line)."""
        vis = self.samples.qi == 0
        if shown is not None and vis.any():
            jj, ii = np.nonzero(shown)
            if len(ii) == 0:
                return np.zeros_like(vis)
            centres = np.stack([ii + 0.5, jj + 0.5], axis=1)
            d, _ = cKDTree(centres).query(self.samples.px[vis], distance_upper_bound=SHOWN_PX + 1e-9)
            idx = np.flatnonzero(vis)
            vis[idx[d > SHOWN_PX]] = False
        return vis

    def hidden(
        self,
        max_qi: int | None = None,
        visible_wins: bool = True,
        shown: np.ndarray | None = None,
        ambiguous: bool = False,
    ) -> np.ndarray:
        """(N,) bool: samples that the hidden layer should draw: every right count >= 1
        (:meth:`bounds`; QI <= ``max_qi``), less (with ``visible_wins``) those within
        :data:`VISIBLE_WINS_PX` of a visible line sample (``shown``: see :meth:`visible`) and the
        :meth:`neutral` ones. ``ambiguous=True``: QI >= 1 only, less visible wins."""
        qi = self.samples.qi
        sel = qi >= 1
        if not ambiguous:
            lo, _ = self.bounds()
            sel = lo >= 1
        if max_qi is not None and max_qi > 0:
            sel &= qi <= max_qi
        if visible_wins:
            vis = self.visible(shown)
            if vis.any() and sel.any():
                d, _ = cKDTree(self.samples.px[vis]).query(
                    self.samples.px[sel], distance_upper_bound=VISIBLE_WINS_PX + 1e-9
                )
                idx = np.flatnonzero(sel)
                sel[idx[d <= VISIBLE_WINS_PX]] = False
            if not ambiguous:
                sel &= ~self.neutral(shown=shown)
        return sel

    def neutral(self, visible_wins: bool = True, shown: np.ndarray | None = None) -> np.ndarray:
        """(N,) bool: samples where drawing hidden ink or not is right alike: those whose right
        counts (:meth:`bounds`) include 0 and more, and (with ``visible_wins``) hidden ones
        within :data:`VISIBLE_WINS_PX` of one of those that the image shows as a line (``shown``:
        see :meth:`visible`; it may be a visible line)."""
        s = self.samples
        lo, hi = self.bounds()
        out = (lo == 0) & (hi >= 1)
        sel = lo >= 1
        if not visible_wins or not sel.any():
            return out
        src = out & self._shown(shown)
        if src.any():
            d, _ = cKDTree(s.px[src]).query(s.px[sel], distance_upper_bound=VISIBLE_WINS_PX + 1e-9)
            out[np.flatnonzero(sel)[d <= VISIBLE_WINS_PX]] = True
        return out

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` (N,) int64: the smallest and largest right count of each sample:
        ``qi`` and ``qi_graze``; for an ambiguous sample, those and its limits (``lo`` 0 and
        ``hi`` a large number where it has no limit: anything goes)."""
        s = self.samples
        lo, hi = s.qi.copy(), s.qi_graze.copy()
        a = np.flatnonzero(s.ambiguous)
        if len(a):
            lim = s.limits[a].reshape(len(a), -1)
            ok = lim >= 0
            has = ok.any(axis=1)
            lo[a] = np.where(has, np.minimum(lo[a], np.where(ok, lim, np.iinfo(np.int64).max).min(axis=1)), 0)
            hi[a] = np.where(has, np.maximum(hi[a], np.where(ok, lim, -1).max(axis=1)), np.iinfo(np.int32).max)
        return lo, hi

    def _shown(self, shown: np.ndarray | None) -> np.ndarray:
        """(N,) bool: samples within :data:`SHOWN_PX` of a line pixel of ``shown`` (all when None)."""
        out = np.ones(len(self.samples.qi), dtype=bool)
        if shown is None:
            return out
        jj, ii = np.nonzero(shown)
        if len(ii) == 0:
            return ~out
        centres = np.stack([ii + 0.5, jj + 0.5], axis=1)
        d, _ = cKDTree(centres).query(self.samples.px, distance_upper_bound=SHOWN_PX + 1e-9)
        return d <= SHOWN_PX


def reference(
    vertices: np.ndarray,
    faces: np.ndarray,
    face_material: np.ndarray,
    camera: Camera | Mapping[str, Any],
    crease_deg: float = 60.0,
    intersect: bool = True,
) -> HiddenReference:
    """Feature samples of a mesh for ``camera`` with their quantitative invisibility."""
    cam = camera_from_dict(camera)
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    mat = np.asarray(face_material, dtype=np.int64)
    topo = topology(f, len(v))
    used = v[np.unique(f)]
    centre = (used.min(0) + used.max(0)) / 2.0
    near = NEAR_FACTOR * 2.0 * float(np.linalg.norm(used - centre, axis=1).max())
    feat = classify(v, f, mat, topo, cam, crease_deg)
    n_int = 0
    if intersect:
        segs, pair = intersections(v, f)
        n_int = len(segs)
        if n_int:
            width = max(feat.own.shape[1], 2)
            own = np.full((len(feat.own) + n_int, width), -1, dtype=np.int64)
            own[: len(feat.own), : feat.own.shape[1]] = feat.own
            own[len(feat.own) :, :2] = pair
            feat = Features(
                np.concatenate([feat.world, segs]),
                np.concatenate([feat.kind, np.full(n_int, INTERSECTION)]),
                np.concatenate([feat.edge, np.full(n_int, -1)]),
                own,
            )
    line, lam, point = _sample(feat, cam, near, STEP_PX)
    px, depth = cam.project(point)
    ok = (px[:, 0] >= 0) & (px[:, 0] <= cam.width) & (px[:, 1] >= 0) & (px[:, 1] <= cam.height) & (depth > near)
    line, lam, point, px, depth = line[ok], lam[ok], point[ok], px[ok], depth[ok]
    # the feature's vertices: the edge's two, or the vertices of an intersection's two faces
    fverts = np.full((len(feat.edge), 6), -1, dtype=np.int64)
    is_edge = feat.edge >= 0
    fverts[is_edge, :2] = topo.edges[feat.edge[is_edge]]
    own2 = feat.own[~is_edge, :2]
    fverts[~is_edge] = np.where(np.repeat(own2 >= 0, 3, axis=1), f[np.maximum(own2, 0)].reshape(-1, 6), -1)
    # occluding contours per face edge k -> k + 1
    occ_edge = np.zeros(len(topo.edges), dtype=bool)
    is_occ = is_edge & ((feat.kind & (BORDER | SILHOUETTE | NON_MANIFOLD)) != 0)
    occ_edge[feat.edge[is_occ]] = True
    nv = len(v)
    fa, fb = f, np.roll(f, -1, axis=1)
    fkey = np.minimum(fa, fb) * nv + np.maximum(fa, fb)
    occluding = occ_edge[np.searchsorted(topo.edges[:, 0] * nv + topo.edges[:, 1], fkey)]
    qi, qi_graze, amb = count_in_front(v, f, topo, cam, point, px, feat.own[line], near, fverts[line], occluding)
    # the limits of an ambiguous sample's count: the rays NUDGE_PX beside it (right, left, down, up)
    alt = np.full((len(qi), 4, 2), -1, dtype=np.int64)
    i = np.flatnonzero(amb)
    if len(i):
        z = (point[i] - cam.eye) @ cam.forward
        foot = np.full(len(i), 1.0 / cam.scale) if cam.ortho else z / cam.scale
        for k, (dx, dy) in enumerate(((NUDGE_PX, 0.0), (-NUDGE_PX, 0.0), (0.0, NUDGE_PX), (0.0, -NUDGE_PX))):
            p2 = point[i] + (dx * cam.right - dy * cam.true_up)[None, :] * foot[:, None]
            q2, g2, a2 = count_in_front(
                v, f, topo, cam, p2, px[i] + [dx, dy], feat.own[line[i]], near, fverts[line[i]], occluding
            )
            alt[i, k, 0] = np.where(a2, -1, q2)
            alt[i, k, 1] = np.where(a2, -1, g2)
    samples = Samples(px, point, depth, line, feat.edge[line], lam, feat.kind[line], qi, qi_graze, amb, alt)
    return HiddenReference(samples, topo, cam, n_int)


# --------------------------------------------------------------------------------------------
# Comparing drawings
# --------------------------------------------------------------------------------------------


def ink(vertices: np.ndarray, offsets: np.ndarray, closed: np.ndarray, step: float = 0.25) -> np.ndarray:
    """(M, 2) points every ``step`` px along ragged polylines (a lineart ``Paths``' arrays):
    path ``i`` is ``vertices[offsets[i]:offsets[i+1]]``, closed paths return to their start."""
    vertices = np.asarray(vertices, dtype=np.float64)
    offsets = np.asarray(offsets, dtype=np.int64)
    closed = np.asarray(closed, dtype=bool)
    if len(vertices) == 0:
        return np.zeros((0, 2))
    a = vertices[:-1]
    b = vertices[1:]
    same_path = np.ones(len(a), dtype=bool)
    ends = offsets[1:-1] - 1  # segment from a path's last vertex to the next path's first
    same_path[ends[(ends >= 0) & (ends < len(a))]] = False
    a, b = a[same_path], b[same_path]
    cl = np.flatnonzero(closed & (np.diff(offsets) > 1))
    if len(cl):
        a = np.concatenate([a, vertices[offsets[cl + 1] - 1]])
        b = np.concatenate([b, vertices[offsets[cl]]])
    length = np.linalg.norm(b - a, axis=1)
    cnt = np.maximum(1, np.ceil(length / step)).astype(np.int64)
    own = np.repeat(np.arange(len(a)), cnt)
    t = (_local(cnt) + 0.5) / cnt[own]
    pts = a[own] + t[:, None] * (b[own] - a[own])
    singles = np.flatnonzero(np.diff(offsets) == 1)  # one-point paths: a dot
    return np.concatenate([pts, vertices[offsets[singles]]])


def paths_ink(paths: Any, step: float = 0.25) -> np.ndarray:
    """:func:`ink` of a lineart ``Paths`` object."""
    return ink(paths.vertices, paths.offsets, paths.closed, step)


def _near(points: np.ndarray, targets: np.ndarray, tol: float) -> np.ndarray:
    """(N,) bool: ``points`` within ``tol`` px of some ``targets`` point."""
    if len(targets) == 0 or len(points) == 0:
        return np.zeros(len(points), dtype=bool)
    d, _ = cKDTree(targets).query(points, distance_upper_bound=tol + 1e-9)
    return d <= tol


def near_fraction(points: np.ndarray, targets: np.ndarray, tol: float) -> float:
    """Share of ``points`` (N, 2) within ``tol`` px of some ``targets`` point (1.0 when no points,
    0.0 when points but no targets)."""
    if len(points) == 0:
        return 1.0
    if len(targets) == 0:
        return 0.0
    d, _ = cKDTree(targets).query(points, distance_upper_bound=tol + 1e-9)
    return float((d <= tol).mean())


def precision_recall(
    drawn: np.ndarray, reference_px: np.ndarray, tol: float = 1.5, neutral_px: np.ndarray | None = None
) -> dict[str, float]:
    """precision = share of drawn ink points within ``tol`` px of a reference sample; recall =
    share of reference samples within ``tol`` px of drawn ink. ``neutral_px``: samples where
    drawing or not is right alike (ambiguous ones): ink within ``tol`` of one of them and of no
    reference sample counts neither way."""
    if neutral_px is not None and len(neutral_px) and len(drawn):
        d, _ = cKDTree(neutral_px).query(drawn, distance_upper_bound=tol + 1e-9)
        near_ref = _near(drawn, reference_px, tol)
        drawn = drawn[near_ref | (d > tol)]
    return {
        "precision": near_fraction(drawn, reference_px, tol),
        "recall": near_fraction(reference_px, drawn, tol),
        "drawn_px": float(len(drawn)),
        "reference_n": float(len(reference_px)),
    }


def qi_agreement(
    ref: HiddenReference,
    strokes: Any,
    mesh_edges: np.ndarray,
    cap: int,
    split_px: float = 1.0,
    limits: bool = False,
) -> dict[str, float]:
    """Agreement of lineart's per-piece QI with the sample counts.

    ``strokes``: the drawing's pieces (``edge`` (P,) mesh edge id, ``lam`` (P, 2) range along it,
    ``px`` (P, 2, 2) end pixels, ``qi`` (P,)); ``mesh_edges`` (E, 2) the vertex pairs of those
    edge ids; ``cap``: the largest QI lineart reports (``max_qi + 1``). Samples on mesh edges
    are matched to the piece holding them; samples within ``split_px`` of a piece end inside its
    edge (a split point) and ambiguous samples are left out (``limits``: only those without a
    limit, the others are compared with their own counts and their :attr:`Samples.limits`).
    Returns ``agreement`` (share of compared samples where the piece's QI equals
    ``min(qi, cap)`` or ``min(qi_graze, cap)``, with or without the grazing hits, or one of the
    limits), ``matched`` (share of mesh-edge samples that lie on some piece), ``compared``
    (their number), ``ambiguous`` (share of the matched samples left out), ``two_counts`` (share
    of the compared samples where the two counts differ) and ``disagree_idx`` (sample
    indices)."""
    s = ref.samples
    on_edge = np.flatnonzero(s.edge >= 0)
    if len(on_edge) == 0 or len(strokes.edge) == 0:
        return {"agreement": 1.0, "matched": 0.0, "compared": 0.0}
    n_v = int(max(ref.topo.edges.max(), mesh_edges.max())) + 1
    my_key = ref.topo.edges[s.edge[on_edge], 0] * n_v + ref.topo.edges[s.edge[on_edge], 1]
    le = np.asarray(mesh_edges, dtype=np.int64)
    their_lo, their_hi = np.minimum(le[:, 0], le[:, 1]), np.maximum(le[:, 0], le[:, 1])
    their_key = their_lo * n_v + their_hi
    e_order = np.argsort(their_key)
    pos = np.searchsorted(their_key[e_order], my_key)
    pos = np.minimum(pos, len(e_order) - 1)
    found = their_key[e_order[pos]] == my_key
    lid = np.where(found, e_order[pos], -1)
    flip = found & (le[np.maximum(lid, 0), 0] != ref.topo.edges[s.edge[on_edge], 0])
    lam = np.where(flip, 1.0 - s.lam[on_edge], s.lam[on_edge])
    piece_edge = np.asarray(strokes.edge)
    plam = np.asarray(strokes.lam)
    keep_p = piece_edge >= 0
    pe, pl, ppx, pqi = piece_edge[keep_p], plam[keep_p], np.asarray(strokes.px)[keep_p], np.asarray(strokes.qi)[keep_p]
    lo_l = np.minimum(pl[:, 0], pl[:, 1])
    hi_l = np.maximum(pl[:, 0], pl[:, 1])
    pkey = pe * 4.0 + lo_l
    p_order = np.argsort(pkey)
    skey = np.where(found, lid * 4.0 + lam, -1.0)
    j = np.searchsorted(pkey[p_order], skey, side="right") - 1
    j = np.clip(j, 0, len(p_order) - 1)
    cand = p_order[j]
    hit = found & (pe[cand] == lid) & (lam >= lo_l[cand] - 1e-12) & (lam <= hi_l[cand] + 1e-12)
    # split points: piece ends strictly inside the edge
    spx = s.px[on_edge]
    inner0 = (pl[:, 0] > 1e-9) & (pl[:, 0] < 1 - 1e-9)
    inner1 = (pl[:, 1] > 1e-9) & (pl[:, 1] < 1 - 1e-9)
    splits = np.concatenate([ppx[inner0, 0], ppx[inner1, 1]])
    away = np.ones(len(on_edge), dtype=bool)
    if len(splits):
        d, _ = cKDTree(splits).query(spx, distance_upper_bound=split_px + 1e-9)
        away = d > split_px
    lim = s.limits[on_edge]  # (M, 4, 2)
    has_limit = (lim >= 0).any(axis=(1, 2)) if limits else np.zeros(len(on_edge), dtype=bool)
    amb = s.ambiguous[on_edge] & ~has_limit  # left out
    use = hit & away & ~amb
    got = pqi[cand[use]]
    ref_qi = np.minimum(s.qi[on_edge][use], cap)
    ref_graze = np.minimum(s.qi_graze[on_edge][use], cap)
    limited = s.ambiguous[on_edge][use]
    agree = (ref_qi == got) | (ref_graze == got)
    lim_u = lim[use]
    agree |= limited & ((np.minimum(lim_u, cap) == got[:, None, None]) & (lim_u >= 0)).any(axis=(1, 2))
    return {
        "agreement": float(agree.mean()) if use.any() else 1.0,
        "matched": float(hit.mean()),
        "compared": float(use.sum()),
        "ambiguous": float((hit & amb).sum() / max(hit.sum(), 1)),
        "limited": float(limited.sum() / max(use.sum(), 1)),
        "two_counts": float(((ref_qi != ref_graze) & ~limited).sum() / max(use.sum(), 1)),
        "disagree_idx": on_edge[use][~agree],
    }
