"""Visibility of the smooth-surface curves (the segments of :mod:`lineart.curves.zerosets`).

**Visibility.** These curves are not edges of the mesh: the smooth contour lies on faces the
camera sees edge-on, so a ray to a contour point grazes the surface and hits faces right next to
it, and a ray per piece would flicker. Instead:

1. *Locally hidden branches.* At a contour point the surface lies on the side of the contour's
   image that its projected normal points away from exactly when the radial curvature is
   positive; where it is negative the contour is hidden by its own sheet (Koenderink). With each
   segment oriented so the front-facing side of the field is on its left, the sign of
   ``cross(image tangent, image normal)`` tells the two apart and flips exactly at cusps (the
   image tangent reverses while the normal does not). Runs of one sign shorter than
   :data:`CUSP_RUN_PX` take their neighbours' sign (noise); the sign changes are the cusps: chains
   end there and the negative branches are hidden without a ray.
2. *Pieces.* Curves are cut where their image crosses an occluding line: the smooth contours
   themselves, the mesh's borders, non-manifold edges, silhouettes across sharp edges, and the
   intersection curves. Between those cuts and the cusps the visibility cannot change: such a
   piece is decided as a whole.
3. *Majority of rays.* One ray from the eye to every sub-segment's midpoint, through the
   renderer's Embree scene, ignoring hits on faces within ``ring`` rings of the segment's face
   (2 for contours, 1 for the other curves) and hits within :data:`~lineart.core.tolerances.GRAZE_FOOTPRINTS` pixel
   footprints of the point; a piece is hidden when the hidden sub-segments make at least half
   its image length (with ``max_qi`` the piece's QI is the length-weighted median).
   The sharp contour lies on mesh edges: its rays ignore only the faces around the edge's first
   face (:data:`SHARP_RING`), and its visible pieces pass the per-pixel test of
   :func:`lineart.lines.perceptual.perceptible` like mesh lines (a fold of a toe whose back sheet is
   buried shows no line).

The per-pixel test is not applied to the curves inside faces: suggestive contours and
terminators are not image discontinuities at all, and a smooth contour lies up to a pixel inside
the mesh's own outline, between pixel pairs the per-pixel test may see as continuous surface (the
kept mesh outlines of step 4 have passed it already).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from lineart.core.camera import Camera
from lineart.core.clipping import clip_to_view, lam_from_image
from lineart.core.graph import components, pair_nodes
from lineart.core.tolerances import EDGE_ON_PX, GRAZE_FOOTPRINTS
from lineart.curves.zerosets import IsoSegments
from lineart.lines.cuts import rays_from_near
from lineart.mesh.model import Mesh

if TYPE_CHECKING:
    from lineart.lines.visibility import Occluder


#: Face rings around a curve point whose hits are ignored (contours graze their neighbourhood).
CONTOUR_RING = 2
#: The sharp contour lies on mesh edges: only hits on faces sharing a vertex with the edge's first
#: face (its second face and the faces around its ends) are ignored.
SHARP_RING = 1
SURFACE_RING = 1
#: Runs of one cusp sign shorter than this (pixels) along a contour take their neighbours' sign.
CUSP_RUN_PX = 1.0


def _near_faces(mesh: Mesh, f: np.ndarray, h: np.ndarray, ring: int) -> np.ndarray:
    """(N,) bool: face ``h`` lies within ``ring`` (0, 1 or 2) face rings of face ``f``: 0 the
    face itself, 1 faces sharing a vertex with it, 2 faces with a vertex on or next to it."""
    near = f == h
    if ring <= 0 or len(f) == 0:
        return near
    F = mesh.faces
    fv, hv = F[f], F[h]
    near |= (fv[:, :, None] == hv[:, None, :]).any(axis=(1, 2))
    if ring == 1:
        return near
    nv = np.int64(len(mesh.vertices))
    keys = mesh.edges[:, 0] * nv + mesh.edges[:, 1]  # ascending (edges are sorted)
    a = np.repeat(fv, 3, axis=1)
    b = np.tile(hv, (1, 3))
    q = np.minimum(a, b) * nv + np.maximum(a, b)
    pos = np.minimum(np.searchsorted(keys, q), len(keys) - 1)
    return near | (keys[pos] == q).any(axis=1)


def _curve_qi(
    mesh: Mesh,
    occluder: Occluder,
    camera: Camera,
    points: np.ndarray,
    faces: np.ndarray,
    ring: np.ndarray,
    max_qi: int,
    rounds: int = 64,
) -> np.ndarray:
    """QI of curve ``points`` (N, 3) lying on ``faces`` (N,): hits on faces within ``ring`` (N,)
    rings of the point's face, or within :data:`~lineart.core.tolerances.GRAZE_FOOTPRINTS` pixel
    footprints in front of it, are ignored; the rest count as in
    :func:`lineart.lines.visibility.count_sheets`. ``max_qi == 0``: 0 or 1."""
    from lineart.lines.visibility import count_sheets

    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    origins, dirs, dist = camera.rays_to(points)
    foot = np.asarray(camera.footprint(np.abs(dist)), dtype=np.float64)
    origins, dist = rays_from_near(mesh, camera, origins, dirs, dist)  # clipped geometry hides nothing

    def ignored(idx: np.ndarray, face: np.ndarray, t_hit: np.ndarray) -> np.ndarray:
        near = np.zeros(len(idx), dtype=bool)
        for r in np.unique(ring[idx]).tolist():
            s = ring[idx] == r
            near[s] = _near_faces(mesh, faces[idx[s]], face[s], int(r))
        return near

    tmax = dist - (1e-6 * mesh.scale + GRAZE_FOOTPRINTS * foot)
    return count_sheets(mesh, occluder, origins, dirs, tmax, max_qi, ignored, rounds, flat=EDGE_ON_PX * foot)


def _crossings(px: np.ndarray, splitters: np.ndarray, self_row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interior points where image segments ``px`` (K, 2, 2) cross ``splitters`` (M, 2, 2)
    (a splitter ending on a segment counts): ``(segment index, parameter along it)``. Segment
    ``k`` is never split by splitter ``self_row[k]`` (itself)."""
    import shapely

    if len(px) == 0 or len(splitters) == 0:
        return np.zeros(0, np.int64), np.zeros(0)
    tree = shapely.STRtree(shapely.linestrings(splitters))
    qi, ti = tree.query(shapely.linestrings(px))
    keep = ti != self_row[qi]
    qi, ti = qi[keep], ti[keep]
    from lineart.lines.visibility import segment_crossings

    ok, s = segment_crossings(px[qi, 0], px[qi, 1], splitters[ti, 0], splitters[ti, 1])
    return qi[ok], s[ok]


def _smooth_signs(sign: np.ndarray, nodes: np.ndarray, length_px: np.ndarray, min_px: float) -> np.ndarray:
    """Cusp signs with noise removed: undecided segments (0) and runs of one sign shorter than
    ``min_px`` (linked through shared nodes) take the sign of their longer neighbouring run."""
    sign = sign.astype(np.int64).copy()
    n = len(sign)
    if n == 0:
        return sign
    a, b = pair_nodes(nodes, np.zeros_like(nodes, dtype=bool))
    for _ in range(3):
        same = sign[a] == sign[b]
        run = components(n, a[same], b[same])
        n_run = int(run.max()) + 1
        run_len = np.bincount(run, weights=length_px, minlength=n_run)
        run_sign = np.zeros(n_run, dtype=np.int64)
        run_sign[run] = sign
        weak = (run_len < min_px) | (run_sign == 0)
        # the strongest neighbouring run (longest, decided) of each weak run
        ra, rb = run[a[~same]], run[b[~same]]
        src = np.concatenate([ra, rb])
        dst = np.concatenate([rb, ra])
        sel = weak[src] & (run_sign[dst] != 0) & ~weak[dst]
        if not sel.any():
            sel = weak[src] & (run_sign[dst] != 0) & (run_len[dst] > run_len[src])
            if not sel.any():
                break
        src, dst = src[sel], dst[sel]
        order = np.lexsort((-run_len[dst], src))
        src, dst = src[order], dst[order]
        firsts = np.ones(len(src), dtype=bool)
        firsts[1:] = src[1:] != src[:-1]
        new = run_sign.copy()
        new[src[firsts]] = run_sign[dst[firsts]]
        if np.array_equal(new, run_sign):
            break
        sign = new[run]
    return sign


@dataclass(frozen=True)
class CurvePieces:
    """Decided sub-segments of one curve kind: ``world`` (S, 2, 3), ``px`` (S, 2, 2), ``face``
    (S,), ``qi`` (S,) int (0 visible), ``nodes`` (S, 2) int64 end ids for chaining (shared where
    the curve goes on: mesh edges and cut points; unique at cusps and clipped ends), ``seg`` (S,)
    int64 the :class:`IsoSegments` row each comes from."""

    world: np.ndarray
    px: np.ndarray
    face: np.ndarray
    qi: np.ndarray
    nodes: np.ndarray
    seg: np.ndarray

    def __len__(self) -> int:
        return len(self.face)


def resolve_curves(
    mesh: Mesh,
    camera: Camera,
    occluder: Occluder,
    segs: IsoSegments,
    *,
    ring: int | np.ndarray,
    splitters: np.ndarray,
    splitter_self: np.ndarray | None = None,
    sign: np.ndarray | None = None,
    max_qi: int = 0,
    hidden: bool = False,
    node_base: int = 0,
    clipped: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> CurvePieces:
    """Visibility of curve segments (see the module docstring, "Visibility").

    ``splitters`` (M, 2, 2) pixel segments of the occluding lines; ``splitter_self`` (K,) the row
    of each segment among them (-1: none); ``sign`` (K,) cusp signs of contour segments (None for
    other curves: no cusps, no locally hidden branches); ``max_qi`` as for
    :func:`lineart.lines.visibility.resolve`; ``hidden``: also return hidden pieces; ``node_base``: the
    first output node id (ids of other strokes lie below); ``clipped``:
    :func:`~lineart.core.clipping.clip_to_view` of ``segs`` if the caller has it already.
    Returns visible (and hidden) sub-segments."""
    keep, lo, hi = clip_to_view(camera, segs.world, mesh.near_depth) if clipped is None else clipped
    if len(keep) == 0:
        return CurvePieces(
            np.zeros((0, 2, 3)),
            np.zeros((0, 2, 2)),
            np.zeros(0, np.int64),
            np.zeros(0, np.int16),
            np.zeros((0, 2), np.int64),
            np.zeros(0, np.int64),
        )
    w = segs.world[keep]
    d = w[:, 1] - w[:, 0]
    wa = w[:, 0] + lo[:, None] * d
    wb = w[:, 0] + hi[:, None] * d
    nodes = segs.node[keep].copy()
    nodes[lo > 0, 0] = -1
    nodes[hi < 1, 1] = -1
    face = segs.face[keep]
    k = len(keep)
    ring_k = np.broadcast_to(np.asarray(ring, dtype=np.int64), (len(segs),))[keep]
    px = np.stack([camera.project(wa)[0], camera.project(wb)[0]], axis=1) if k else np.zeros((0, 2, 2))
    length = np.linalg.norm(px[:, 1] - px[:, 0], axis=1)
    n_id = int(max(int(segs.node.max()) + 1 if len(segs) else 0, 0))
    # cusps: sign changes between segments sharing a node; negative branches are locally hidden
    cusp_slot = np.zeros((k, 2), dtype=bool)
    local = np.zeros(k, dtype=bool)
    if sign is not None and k:
        sg = _smooth_signs(sign[keep], nodes, length, CUSP_RUN_PX)
        # only closed (outward-oriented) solids have a side the negative branches hide behind
        local = (sg < 0) & mesh.face_closed[face]
        a, b = pair_nodes(nodes, np.zeros((k, 2), dtype=bool))
        flip = sg[a] != sg[b]
        for x, y in ((a[flip], b[flip]), (b[flip], a[flip])):
            shared = (nodes[x][:, :, None] == nodes[y][:, None, :]) & (nodes[x] >= 0)[:, :, None]
            cusp_slot[x] |= shared.any(axis=2)
    # cut at the crossings with occluding lines
    self_row = np.full(k, -1, dtype=np.int64) if splitter_self is None else splitter_self[keep]
    ci, ct = _crossings(px, splitters, self_row)
    order = np.lexsort((ct, ci))
    ci, ct = ci[order], ct[order]
    cuts = np.bincount(ci, minlength=k)
    n_sub = cuts + 1
    owner = np.repeat(np.arange(k), n_sub)
    first = np.cumsum(n_sub) - n_sub
    pos = np.arange(len(owner)) - first[owner]
    cut_start = np.cumsum(cuts) - cuts  # index of a segment's first cut in ci/ct
    if len(ct):
        prev_cut = ct[np.clip(cut_start[owner] + pos - 1, 0, len(ct) - 1)]
        next_cut = ct[np.clip(cut_start[owner] + pos, 0, len(ct) - 1)]
    else:
        prev_cut = next_cut = np.zeros(len(owner))
    t0 = np.where(pos > 0, prev_cut, 0.0)
    t1 = np.where(pos < cuts[owner], next_cut, 1.0)
    # a cut point's id is shared by the two sub-segments meeting there (ids after the mesh's)
    sub_nodes = np.stack(
        [
            np.where(pos > 0, n_id + cut_start[owner] + pos - 1, nodes[owner, 0]),
            np.where(pos < cuts[owner], n_id + cut_start[owner] + pos, nodes[owner, 1]),
        ],
        axis=1,
    )
    sub_break = np.stack([(pos > 0) | cusp_slot[owner, 0], (pos < cuts[owner]) | cusp_slot[owner, 1]], axis=1)
    # perspective-correct 3D parameters of the image cut points
    z = camera.camera_coords(np.concatenate([wa, wb]))[:, 2] if k else np.zeros(0)
    za, zb = z[:k], z[k:]
    l0 = lam_from_image(t0, za[owner], zb[owner], camera.perspective)
    l1 = lam_from_image(t1, za[owner], zb[owner], camera.perspective)
    dd = wb[owner] - wa[owner]
    sw = np.stack([wa[owner] + l0[:, None] * dd, wa[owner] + l1[:, None] * dd], axis=1)
    spx = px[owner, 0][:, None, :] + np.stack([t0, t1], axis=1)[:, :, None] * (px[owner, 1] - px[owner, 0])[:, None, :]
    s_len = length[owner] * (t1 - t0)
    # pieces: sub-segments joined through shared nodes that are not cuts or cusps
    a, b = pair_nodes(sub_nodes, sub_break)
    piece = components(len(owner), a, b)
    s_local = local[owner]
    # rays for every sub-segment that may be visible (and for all with counted QI)
    ask = ~s_local if max_qi == 0 else np.ones(len(owner), dtype=bool)
    qi_sub = np.zeros(len(owner), dtype=np.int64)
    i_ask = np.flatnonzero(ask)
    if len(i_ask):
        mid = 0.5 * (sw[i_ask, 0] + sw[i_ask, 1])
        qi_sub[i_ask] = _curve_qi(mesh, occluder, camera, mid, face[owner[i_ask]], ring_k[owner[i_ask]], max_qi)
    qi_sub = np.where(s_local, np.maximum(qi_sub + 1, 1) if max_qi > 0 else 1, qi_sub)
    if max_qi > 0:
        qi_sub = np.minimum(qi_sub, max_qi + 1)
    # the length-weighted median QI of each piece (max_qi == 0: hidden when hidden sub-segments
    # make at least half its length)
    n_piece = int(piece.max()) + 1 if len(piece) else 0
    weight = np.where(s_len > 0, s_len, 1e-9)
    order = np.lexsort((qi_sub, piece))
    po, wo = piece[order], weight[order]
    cw = np.cumsum(wo)
    head = np.ones(len(po), dtype=bool)
    head[1:] = po[1:] != po[:-1]
    first_i = np.flatnonzero(head)
    last_i = np.append(first_i[1:], len(po)) - 1
    offset = cw[first_i] - wo[first_i]
    cum_in = cw - offset[po]
    tot = cw[last_i] - offset
    passed = cum_in > 0.5 * tot[po]
    passed[last_i] = True
    first_pass = np.full(n_piece, -1, dtype=np.int64)
    hit = np.flatnonzero(passed)[::-1]
    first_pass[po[hit]] = hit  # the smallest passing position of each piece wins
    piece_qi = qi_sub[order][first_pass] if n_piece else np.zeros(0, np.int64)
    q = piece_qi[piece]
    out = np.ones(len(owner), dtype=bool) if hidden else q == 0
    # output node ids: cusps and free ends get ids of their own
    on = sub_nodes.copy()
    slot_ids = np.arange(2 * len(owner)).reshape(-1, 2)
    own = (on < 0) | np.stack([cusp_slot[owner, 0] & (pos == 0), cusp_slot[owner, 1] & (pos == cuts[owner])], axis=1)
    fresh = n_id + len(ct)
    on = np.where(own, fresh + slot_ids, on) + int(node_base)
    return _collapse_short(
        CurvePieces(sw[out], spx[out], face[owner][out], q[out].astype(np.int16), on[out], keep[owner][out])
    )


#: Pieces shorter than this (pixels) are collapsed into a point: their two end nodes become one.
#: Exact zeros of a field at mesh vertices leave such slivers, and near-duplicate points would
#: confuse :func:`lineart.lines.chains.merge_collinear`.
MIN_PIECE_PX = 1e-5


def _collapse_short(p: CurvePieces, min_px: float = MIN_PIECE_PX) -> CurvePieces:
    """Drop pieces shorter than ``min_px`` and give their two end nodes one id (the smaller)."""
    short = np.linalg.norm(p.px[:, 1] - p.px[:, 0], axis=1) < min_px
    if not short.any():
        return p
    ids, inv = np.unique(p.nodes.reshape(-1), return_inverse=True)
    inv = inv.reshape(-1, 2)
    lab = components(len(ids), inv[short, 0], inv[short, 1])
    # every class of merged nodes is named by its smallest id
    name = np.full(int(lab.max()) + 1, np.iinfo(np.int64).max, dtype=np.int64)
    np.minimum.at(name, lab, ids)
    nodes = name[lab][inv]
    keep = ~short
    return CurvePieces(p.world[keep], p.px[keep], p.face[keep], p.qi[keep], nodes[keep], p.seg[keep])


__all__ = ["CurvePieces", "resolve_curves", "CONTOUR_RING", "SHARP_RING", "SURFACE_RING", "CUSP_RUN_PX"]
