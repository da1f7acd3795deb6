"""What the image shows as a line at the drawing's resolution: the per-pixel test of visible pieces.

An exactly visible edge is not always a visible line: :func:`perceptible` keeps the parts of the
visible pieces that pass the per-pixel reference's test (``docs/camera.md``: pixel centres, rays)
on the pixel-centre pairs each piece passes between; :func:`add_bevels` finds the edges of
roundings narrower than a pixel that the same test sees as creases; :func:`drop_redundant_folds`
and :func:`drop_redundant_bevels` remove image-space lines that only double another one.
Tolerances: :data:`lineart.core.tolerances.DEPTH_JUMP_FOOTPRINTS` and
:data:`lineart.core.tolerances.COPLANAR_DEG`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lineart.core.camera import Camera
from lineart.core.clipping import lam_from_image
from lineart.core.proximity import points_near_any, points_near_segments, segment_grid
from lineart.core.threads import split_apply
from lineart.core.tolerances import COPLANAR_DEG, DEPTH_JUMP_FOOTPRINTS
from lineart.core.vectors import finite_rows, row_norm, third_vertex
from lineart.lines.cuts import from_near
from lineart.lines.edges import EdgeSet, EdgeType
from lineart.lines.visibility import Occluder, Pieces
from lineart.mesh.cache import cached
from lineart.mesh.model import Mesh

#: Rows per thread at least when a per-row test here is split over the stage threads.
SPLIT_ROWS = 4096
#: A visible fold whose probes all lie within this many pixels of a visible outline only doubles
#: it (:func:`drop_redundant_folds`). Farther than 1.5 px, the per-pixel reference shows it as a
#: line of its own (the grazing faces of a coarse sphere's outline, 2-3 px inside it).
FOLD_DOUBLE_PX = 1.5


def _pair_line(
    mesh: Mesh,
    camera: Camera,
    fa: np.ndarray,
    pa: np.ndarray,
    da: np.ndarray,
    fb: np.ndarray,
    pb: np.ndarray,
    db: np.ndarray,
    cos_crease: float,
) -> np.ndarray:
    """Whether two neighbouring image samples show a line between them.

    ``f*`` (N,) hit face (-1: background), ``p*`` (N, 3) hit points, ``d*`` (N, 3) unit ray
    directions. The image shows a line at an outline (one side background), at a depth
    discontinuity (each side's hit is more than :data:`~lineart.core.tolerances.DEPTH_JUMP_FOOTPRINTS` footprints off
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
    m = len(i)
    ga, gb = np.take(fa, i), np.take(fb, i)
    pa, pb, da, db = (np.take(x, i, axis=0) for x in (pa, pb, da, db))
    N = mesh.face_normals
    na, nb = np.take(N, ga, axis=0), np.take(N, gb, axis=0)
    V = mesh.vertices
    first = np.take(mesh.faces, np.concatenate([ga, gb]), axis=0)[:, 0]
    q = np.take(V, first, axis=0)
    qa, qb = q[:m], q[m:]

    def plane_gap(n_plane: np.ndarray, q_plane: np.ndarray, p_hit: np.ndarray, d_ray: np.ndarray) -> np.ndarray:
        # distance along ray (through p_hit, direction d_ray) from the hit to the other plane
        den = np.einsum("ij,ij->i", n_plane, d_ray)
        num = np.einsum("ij,ij->i", n_plane, q_plane - p_hit)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = num / den
        return np.where(np.abs(den) > 1e-12, np.abs(t), np.inf)

    depth = np.abs(camera.depth(np.concatenate([pa, pb])))  # row by row, one call
    foot = np.asarray(camera.footprint(depth), dtype=np.float64)
    foot_a, foot_b = foot[:m], foot[m:]
    cont = (plane_gap(na, qa, pb, db) <= DEPTH_JUMP_FOOTPRINTS * foot_b) | (
        plane_gap(nb, qb, pa, da) <= DEPTH_JUMP_FOOTPRINTS * foot_a
    )
    # two-sided normals, turned towards the viewer
    sa = np.where(np.einsum("ij,ij->i", na, da) > 0, -1.0, 1.0)
    sb = np.where(np.einsum("ij,ij->i", nb, db) > 0, -1.0, 1.0)
    cos2 = np.einsum("ij,ij->i", na * sa[:, None], nb * sb[:, None])
    crease = cos2 <= cos_crease + 1e-12
    mat = mesh.face_material
    diff_mat = np.take(mat, ga) != np.take(mat, gb)
    cos_cop = np.cos(np.radians(COPLANAR_DEG))
    coplanar = cos2 >= cos_cop
    # touching parts share vertex positions, not vertex indices: compare positions (only where
    # it decides anything: coplanar faces of different materials)
    copies = diff_mat & coplanar
    j = np.flatnonzero(copies)
    if len(j):
        pa3 = V[mesh.faces[ga[j]]]
        pb3 = V[mesh.faces[gb[j]]]
        gap = np.abs(pa3[:, :, None, :] - pb3[:, None, :, :]).max(axis=-1)
        copies[j] = ~(gap <= 1e-7 * mesh.scale).any(axis=(1, 2))
    back_to_back = np.einsum("ij,ij->i", na, nb) <= -cos_cop
    mat_line = diff_mat & ~copies & ~back_to_back
    line[i] = ~cont | crease | mat_line
    return line


def _rebuild(
    strokes: Pieces,
    vis: np.ndarray,
    owner: np.ndarray,
    mu0: np.ndarray,
    mu1: np.ndarray,
    keep: np.ndarray,
    camera: Camera,
    world: np.ndarray,
    node_base: int | None = None,
) -> Pieces:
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
    z = camera.depth(world.reshape(-1, 3)).reshape(-1, 2)
    persp = camera.perspective
    t0 = lam_from_image(r_mu0, z[ro, 0], z[ro, 1], persp)
    t1 = lam_from_image(r_mu1, z[ro, 0], z[ro, 1], persp)
    vis = np.asarray(vis)
    src = (np.flatnonzero(vis) if vis.dtype == bool else vis)[ro]  # the pieces' rows in strokes

    def rows(a: np.ndarray) -> np.ndarray:  # one gather per array (take: faster than fancy rows)
        return np.take(a, src, axis=0)

    lam = rows(strokes.lam)
    new_lam = np.stack([lam[:, 0] + t0 * (lam[:, 1] - lam[:, 0]), lam[:, 0] + t1 * (lam[:, 1] - lam[:, 0])], axis=1)
    w = np.take(world, ro, axis=0)
    w0, w1 = w[:, 0], w[:, 1]
    wa = w0 + t0[:, None] * (w1 - w0)
    wb = w0 + t1[:, None] * (w1 - w0)
    nodes = rows(strokes.nodes)
    # a cut inside a piece gets a fresh node id (never shared, so chains end there)
    fresh = node_base if node_base is not None else int(strokes.nodes.max()) + 1 if len(strokes.nodes) else 0
    cut0 = r_mu0 > 0
    cut1 = r_mu1 < 1
    nodes[cut0, 0] = fresh + 2 * np.flatnonzero(cut0)
    nodes[cut1, 1] = fresh + 2 * np.flatnonzero(cut1) + 1
    kept = Pieces(
        source=rows(strokes.source),
        edge=rows(strokes.edge),
        types=rows(strokes.types),
        layer=rows(strokes.layer),
        lam=new_lam,
        world=np.stack([wa, wb], axis=1),
        px=np.stack([camera.project(wa)[0], camera.project(wb)[0]], axis=1),
        qi=np.zeros(len(ro), dtype=np.int16),
        nodes=nodes,
    )
    hidden = strokes.select(strokes.qi != 0)
    return Pieces.concatenate([kept, hidden])


def drop_redundant_folds(strokes: Pieces, tol_px: float = FOLD_DOUBLE_PX) -> Pieces:
    """Drop visible fold pieces that run alongside a visible silhouette within ``tol_px``.

    On a finely tessellated smooth surface the faces next to the outline are seen so obliquely
    that their edges pass the fold test too; drawn, they would double the outline a pixel
    inside it (within :data:`FOLD_DOUBLE_PX`; farther inside, the image shows them). A fold
    that continues a silhouette (past a cusp) touches it only at one end and is kept: the test
    is on the piece's midpoint and both ends."""
    fold = (
        (strokes.qi == 0)
        & ((strokes.types & int(EdgeType.FOLD)) != 0)
        & ((strokes.types & int(EdgeType.SILHOUETTE | EdgeType.BORDER)) == 0)
    )
    sil = (strokes.qi == 0) & ((strokes.types & int(EdgeType.SILHOUETTE | EdgeType.BORDER)) != 0)
    fi, si = np.flatnonzero(fold), np.flatnonzero(sil)
    if len(fi) == 0 or len(si) == 0:
        return strokes
    px, segs = strokes.px, strokes.px[si]
    # a piece is close when all three probes are (each point's answer is its own: one query per
    # distinct point; neighbouring pieces share their ends)
    probes = np.concatenate([px[fi, 0], 0.5 * (px[fi, 0] + px[fi, 1]), px[fi, 1]])
    distinct, inv = np.unique(probes.view(np.complex128).ravel(), return_inverse=True, equal_nan=False)
    points = distinct.view(np.float64).reshape(-1, 2)
    grid = segment_grid(segs, tol_px, points)  # once: every part queries the same grid
    parts = split_apply(lambda r: points_near_any(points[r], segs, tol_px, grid), len(points), 2 * SPLIT_ROWS)
    near = np.concatenate(parts)[inv]
    close = near.reshape(3, len(fi)).all(axis=0)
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


def perceptible(
    mesh: Mesh,
    camera: Camera,
    occluder: Occluder,
    strokes: Pieces,
    crease_deg: float,
    *,
    step_px: float = 4.0,
    min_share: float = 0.3,
    node_base: int | None = None,
) -> Pieces:
    """Keep the parts of visible pieces that the image actually shows as a line.

    An exactly visible edge is not always a visible line at the drawing's resolution: a tiny
    fold of a scanned surface whose back sheet lies within a few pixel footprints of the front
    one, a crease of a part that lies flush on another surface (its second face buried), or an
    edge between coplanar overlapping copies show nothing in the image. The test is the one of
    the per-pixel reference (``docs/camera.md``): each visible piece is cut into sub-pieces of at most
    ``step_px`` pixels; for every pair of horizontally or vertically adjacent pixel centres the
    sub-piece passes between, one ray per pixel centre, and the pair shows a line by the rules of
    :func:`_pair_line` (outline, depth discontinuity, crease, material change). A sub-piece is
    kept when at least ``min_share`` of its pairs show a line; one too short to pass between any
    pair follows its neighbours. Kept neighbours merge again; hidden pieces are unchanged.
    Cut ends get fresh node ids from ``node_base`` on (default: above every node of ``strokes``).

    The neighbours of a sub-piece are the sub-pieces before and after it in its piece and, at
    the piece's ends, the end sub-pieces of the other visible pieces sharing that end node (the
    chain goes on there); a sub-pixel piece with no such neighbour kept is dropped."""
    vis = np.flatnonzero(strokes.qi == 0)
    if len(vis) == 0:
        return strokes
    px = strokes.px[vis]
    world = strokes.world[vis]
    seg = px[:, 1] - px[:, 0]
    length = row_norm(seg)
    nsub = np.maximum(1, np.ceil(length / step_px)).astype(np.int64)
    owner = np.repeat(np.arange(len(vis)), nsub)
    k = np.arange(nsub.sum()) - np.repeat(np.cumsum(nsub) - nsub, nsub)
    mu0 = k / nsub[owner]
    mu1 = (k + 1) / nsub[owner]
    sp, pa, pb, tt = _pixel_pairs(px)
    W, H = camera.width, camera.height
    inside = (
        (pa[:, 0] >= 0)
        & (pa[:, 1] >= 0)
        & (pb[:, 0] >= 0)
        & (pb[:, 1] >= 0)
        & (pa[:, 0] < W)
        & (pb[:, 0] < W)
        & (pa[:, 1] < H)
        & (pb[:, 1] < H)
    )
    sp, pa, pb, tt = sp[inside], pa[inside], pb[inside], tt[inside]
    flat = np.concatenate([pa[:, 1] * W + pa[:, 0], pb[:, 1] * W + pb[:, 0]])
    upix, inv = _unique_pixels(flat, W * H)
    centres = np.stack([upix % W + 0.5, upix // W + 0.5], axis=1).astype(np.float64)
    o, d = camera.pixel_rays(centres)
    o = from_near(mesh, camera, o, d)  # clipped geometry hides nothing (CAMERA.md)
    far = np.full(len(o), 1e3 * mesh.scale + float(np.linalg.norm(camera.eye - occluder.centre)))
    face, t = occluder.intersect(o, d, far)
    p = o + np.where(np.isfinite(t), t, 0.0)[:, None] * d
    ia, ib = inv[: len(sp)], inv[len(sp) :]
    cc = float(np.cos(np.radians(crease_deg)))
    parts = split_apply(
        lambda r: _pair_line(mesh, camera, face[ia[r]], p[ia[r]], d[ia[r]], face[ib[r]], p[ib[r]], d[ib[r]], cc),
        len(ia),
        SPLIT_ROWS,
    )  # each pair on its own: in parts, one per stage thread
    ok = np.concatenate(parts)
    # each pair belongs to the sub-piece holding its parameter
    sub_of = np.repeat(np.cumsum(nsub) - nsub, 1)[sp] + np.minimum((tt * nsub[sp]).astype(np.int64), nsub[sp] - 1)
    n_sub = int(nsub.sum())
    tot = np.bincount(sub_of, minlength=n_sub)
    good = np.bincount(sub_of, weights=ok.astype(np.float64), minlength=n_sub)
    keep = np.where(tot > 0, good >= min_share * np.maximum(tot, 1), False)
    # a sub-piece straddling no pair (shorter than a pixel) follows its neighbours
    none = tot == 0
    if none.any():
        keep = _follow_neighbours(keep, none, owner, strokes.nodes[vis])
    return _rebuild(strokes, vis, owner, mu0, mu1, keep, camera, world, node_base)


def _unique_pixels(flat: np.ndarray, n_pixels: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(flat, return_inverse=True)`` of pixel indices ``flat`` (N,) in ``[0, n_pixels)``:
    through a table over the image (no sort) unless the image is far larger than the list."""
    if n_pixels > 16 * len(flat) + (1 << 20):
        return np.unique(flat, return_inverse=True)
    seen = np.zeros(n_pixels, dtype=bool)
    seen[flat] = True
    upix = np.flatnonzero(seen)
    rank = np.empty(n_pixels, dtype=np.int32 if n_pixels < (1 << 31) else np.intp)  # touched where drawn
    rank[upix] = np.arange(len(upix))
    return upix, np.take(rank, flat)


def _follow_neighbours(keep: np.ndarray, none: np.ndarray, owner: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """``keep`` (M,) of sub-pieces (in piece order, piece ``owner`` (M,)) where the ``none``
    (M,) sub-pieces take ``keep`` from a neighbour: the previous or next sub-piece of the same
    piece, or at a piece's end one of the end sub-pieces of the other pieces whose end node
    (``nodes`` (n, 2) per piece) is the same. Only the given ``keep`` of neighbours counts (a
    ``none`` sub-piece passes nothing on); nothing crosses from one piece to an unrelated one."""
    m = len(owner)
    same_prev = np.zeros(m, dtype=bool)
    same_prev[1:] = owner[1:] == owner[:-1]
    prev_keep = np.zeros(m, dtype=bool)
    prev_keep[1:] = keep[:-1] & same_prev[1:]
    next_keep = np.zeros(m, dtype=bool)
    next_keep[:-1] = keep[1:] & same_prev[1:]
    # the end sub-pieces of every piece, and how many kept ends meet at each node
    first_sub = np.flatnonzero(~same_prev)
    last_sub = np.append(first_sub[1:], m) - 1
    end_sub = np.stack([first_sub, last_sub], axis=1)  # (n, 2), piece order = owner order
    _, inv = np.unique(nodes.reshape(-1), return_inverse=True)
    kept_at = np.bincount(inv, weights=keep[end_sub.reshape(-1)].astype(np.float64))
    # at a node: the kept ends of the other pieces (this end's own keep is excluded)
    other = (kept_at[inv] - keep[end_sub.reshape(-1)]).reshape(-1, 2) > 0
    prev_keep[first_sub] = other[:, 0]
    next_keep[last_sub] = other[:, 1]
    out = keep.copy()
    out[none] = prev_keep[none] | next_keep[none]
    return out


#: Edges turning by at least this (degrees) may belong to a bevel narrower than a pixel.
BEVEL_MIN_DEG = 2.0


@dataclass(frozen=True)
class _BevelStatics:
    """View-independent data of the edges that may be bevels at one crease angle (two faces
    turning by :data:`BEVEL_MIN_DEG` up to the crease angle): ``edge`` (B,) int64 ascending,
    ``f0``, ``f1`` (B,) int64 their faces, ``height`` (2, B) float32 the distance of each face's
    third vertex from the edge's line (world units, rounded down)."""

    edge: np.ndarray
    f0: np.ndarray
    f1: np.ndarray
    height: np.ndarray


def _bevel_statics(mesh: Mesh, crease_deg: float) -> _BevelStatics:
    def make() -> _BevelStatics:
        pairs = mesh.edge_pairs
        cos_min = np.cos(np.radians(BEVEL_MIN_DEG))
        cos_crease = np.cos(np.radians(crease_deg))
        edge = np.flatnonzero((pairs.f1 >= 0) & (pairs.cos < cos_min) & (pairs.cos > cos_crease + 1e-12))
        f0, f1 = np.take(pairs.f0, edge), np.take(pairs.f1, edge)
        ev = np.take(mesh.edges, edge, axis=0)
        V = mesh.vertices
        t = np.take(V, ev[:, 1], axis=0) - np.take(V, ev[:, 0], axis=0)
        tl = np.sqrt(np.einsum("ij,ij->i", t, t))
        # a face's height over one of its edges: twice its area (the norm of its cross product,
        # which the mesh keeps for its normals: 2 * face_areas exactly) over the edge's length
        cross = mesh.face_cross

        def area2(c: np.ndarray) -> np.ndarray:
            return np.sqrt(c[:, 0] * c[:, 0] + c[:, 1] * c[:, 1] + c[:, 2] * c[:, 2])

        faces = np.stack([f0, f1])
        if 2 * len(edge) > len(cross):  # most faces are asked for: every face's norm, once
            a2 = np.take(area2(cross), faces)
        else:
            a2 = area2(np.take(cross, faces.reshape(-1), axis=0)).reshape(2, -1)
        with np.errstate(divide="ignore", invalid="ignore"):
            h = a2 / tl * (1.0 - 1e-9)
        h32 = np.nan_to_num(h, nan=0.0, posinf=0.0).astype(np.float32)  # no length: no bound
        height = np.nextafter(h32, np.float32(0.0))
        return _BevelStatics(edge, f0, f1, height)

    return cached(mesh, ("bevels", float(crease_deg)), make)


def _maybe_narrow(mesh: Mesh, camera: Camera, edges: EdgeSet, st: _BevelStatics, idx: np.ndarray) -> np.ndarray:
    """(n,) bool over bevel candidates ``idx`` (into ``st``): those :func:`add_bevels` may
    find narrower than half a pixel across the edge on one side, from per-face data alone.

    A face's image width across its edge is at least ``s h (c - eps) / z``: ``h`` its height
    over the edge, ``c = |n . v|`` at its first vertex, ``eps`` the most that can change over
    the face (``reach / (dist - reach)``), ``z <= dist + reach`` the depth of its third vertex,
    ``s`` pixels per unit at depth 1 (``s h c`` in orthographic views). Both faces surely wider
    than half a pixel: not narrow. Without the per-face data, or with any of the mesh behind the
    eye, every candidate may be narrow."""
    if edges.facing is None or len(idx) == 0:
        return np.ones(len(idx), dtype=bool)
    if camera.perspective:
        lo, hi = mesh.bounds
        corners = np.stack(np.meshgrid(*zip(lo, hi), indexing="ij"), -1).reshape(-1, 3)
        if camera.depth(corners).min() <= 1e-9 * mesh.scale:
            return np.ones(len(idx), dtype=bool)
    from lineart.lines.edges import face_reach

    _, dist, low = edges.facing  # low: (c - eps) - 1e-12 per face (lineart.lines.edges._face_low_cos)
    reach = face_reach(mesh)
    wide = np.ones(len(idx), dtype=bool)
    for k, f in enumerate((np.take(st.f0, idx), np.take(st.f1, idx))):
        h = st.height[k, idx].astype(np.float64)
        if camera.perspective:
            with np.errstate(divide="ignore", invalid="ignore"):
                width = camera.scale * h * np.take(low, f) / (np.take(dist, f) + np.take(reach, f))
        else:
            width = camera.scale * h * np.take(low, f)
        wide &= width > 0.5 + 1e-6
    return ~wide


def _bevel_tests(
    mesh: Mesh,
    camera: Camera,
    occluder: Occluder,
    edges: EdgeSet,
    st: _BevelStatics,
    idx: np.ndarray,
    cos_crease: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The probes of :func:`add_bevels` for the bevel candidates ``idx`` (into ``st``), each
    decided on its own: ``(edges (n,) probed, is_bevel (n,), is_fold (n,))``."""
    pairs = mesh.edge_pairs
    keep = _maybe_narrow(mesh, camera, edges, st, idx)
    cand = np.take(st.edge, idx[keep])
    ev = np.take(mesh.edges, cand, axis=0)
    m = len(cand)
    # the edge's ends and the third vertex of each face, projected in one call (row by row)
    corners = [ev[:, 0], ev[:, 1]]
    for f in (np.take(pairs.f0, cand), np.take(pairs.f1, cand)):
        fv = np.take(mesh.faces, f, axis=0)
        corners.append(third_vertex(fv, ev[:, 0], ev[:, 1]))
    pxs, z = camera.project(np.take(mesh.vertices, np.concatenate(corners), axis=0))
    pa, pb, za, zb = pxs[:m], pxs[m : 2 * m], z[:m], z[m : 2 * m]
    ok = (za > 0) & (zb > 0) & finite_rows(pa) & finite_rows(pb)
    mid = 0.5 * (pa + pb)
    inside = ok & (mid[:, 0] >= 0) & (mid[:, 0] <= camera.width) & (mid[:, 1] >= 0) & (mid[:, 1] <= camera.height)
    cand, pa, pb, mid = cand[inside], pa[inside], pb[inside], mid[inside]
    # the probes land beyond the edge's own faces only where one of them is less than half a
    # pixel wide across the edge: only such edges can show more than their own turn
    seg = pb - pa
    seg_len = np.maximum(row_norm(seg), 1e-300)
    narrow = np.zeros(len(cand), dtype=bool)
    for k in (2, 3):
        p3 = pxs[k * m : (k + 1) * m][inside]
        width = np.abs(seg[:, 0] * (p3[:, 1] - pa[:, 1]) - seg[:, 1] * (p3[:, 0] - pa[:, 0])) / seg_len
        narrow |= width < 0.5
    cand, pa, pb, mid = cand[narrow], pa[narrow], pb[narrow], mid[narrow]
    if len(cand) == 0:
        return cand, np.zeros(0, dtype=bool), np.zeros(0, dtype=bool)
    t = pb - pa
    t /= np.maximum(row_norm(t)[:, None], 1e-300)
    nrm = np.stack([-t[:, 1], t[:, 0]], axis=1)
    samples = np.concatenate([mid + 0.5 * nrm, mid - 0.5 * nrm])
    o, d = camera.pixel_rays(samples)
    o = from_near(mesh, camera, o, d)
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
    return cand, is_bevel, is_fold


def bevel_edge_count(mesh: Mesh, crease_deg: float) -> int:
    """The mesh edges :func:`add_bevels` may test in a view: between two faces, turning by at
    least :data:`BEVEL_MIN_DEG` and by less than ``crease_deg`` (degrees). Its cost per view is
    linear in this count, which is a property of the surface (how finely its curvature is cut),
    not of the face count."""
    return len(_bevel_statics(mesh, crease_deg).edge)


def add_bevels(mesh: Mesh, camera: Camera, occluder: Occluder, edges: EdgeSet, crease_deg: float) -> EdgeSet:
    """Add ``BEVEL`` candidates: edges of roundings and chamfers narrower than a pixel.

    A rounded ridge made of several faces, each turning by less than the crease angle, shows at
    the drawing's resolution as one crease: the surfaces half a pixel to either side differ by
    more than the crease angle. For every edge between two faces seen from one side turning by at least
    :data:`BEVEL_MIN_DEG` that is not a crease, two rays half a pixel to either side of its
    image midpoint test exactly that (continuous surface, two-sided normals). The same rays find
    ``FOLD`` edges the analytic test of :mod:`lineart.lines.edges` cannot see: a surface seen at a
    grazing angle through several sub-pixel faces, whose depth jumps across the pixel. Several
    edges of one bevel or fold may pass; :func:`drop_redundant_bevels` keeps the sharpest."""
    pairs = mesh.edge_pairs
    front = edges.front
    cos_crease = np.cos(np.radians(crease_deg))
    st = _bevel_statics(mesh, crease_deg)
    # faces seen from the same side: front-front, or back-back on open surfaces (seen from behind)
    seen = front | ~mesh.face_closed
    keep = (front[st.f0] == front[st.f1]) & seen[st.f0] & seen[st.f1]
    if len(edges.edge) and len(st.edge):  # not already a candidate (both lists ascending)
        if len(st.edge) <= len(edges.edge):  # the shorter list is looked up in the longer
            pos = np.minimum(np.searchsorted(edges.edge, st.edge), len(edges.edge) - 1)
            keep &= edges.edge[pos] != st.edge
        else:
            pos = np.minimum(np.searchsorted(st.edge, edges.edge), len(st.edge) - 1)
            keep[pos[st.edge[pos] == edges.edge]] = False
    idx = np.flatnonzero(keep)

    # every candidate is decided on its own: in parts, one per stage thread
    def tests(r: slice) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return _bevel_tests(mesh, camera, occluder, edges, st, idx[r], cos_crease)

    parts = split_apply(tests, len(idx), SPLIT_ROWS)
    bevels = np.concatenate([c[b] for c, b, _ in parts])  # ascending, as the parts are
    folds = np.concatenate([c[f] for c, _, f in parts])
    new = np.concatenate([bevels, folds])
    if len(new) == 0:
        return edges
    new_types = np.concatenate(
        [
            np.full(len(bevels), int(EdgeType.BEVEL), dtype=np.uint8),
            np.full(len(folds), int(EdgeType.FOLD), dtype=np.uint8),
        ]
    )
    order = np.argsort(np.concatenate([edges.edge, new]), kind="stable")
    types = np.concatenate([edges.types, new_types])
    wedge = np.concatenate([edges.wedge, np.stack([pairs.f0[new], pairs.f1[new]], axis=1)])
    return EdgeSet(
        edge=np.concatenate([edges.edge, new])[order],
        types=types[order],
        wedge=wedge[order],
        front=edges.front,
        crease_deg=edges.crease_deg,
    )


def drop_redundant_bevels(mesh: Mesh, strokes: Pieces, tol_px: float = 1.5) -> Pieces:
    """One line per bevel or fold narrower than a pixel: of bevel pieces running alongside
    another crease or bevel piece within ``tol_px`` (at start, middle and end), and of fold
    pieces running alongside another fold, keep only the one whose faces turn the most."""
    strokes = _drop_alongside(mesh, strokes, EdgeType.BEVEL, EdgeType.CREASE | EdgeType.BEVEL, tol_px)
    return _drop_alongside(mesh, strokes, EdgeType.FOLD, EdgeType.FOLD, tol_px)


def _drop_alongside(mesh: Mesh, strokes: Pieces, kind: EdgeType, against: EdgeType, tol_px: float) -> Pieces:
    vis = strokes.qi == 0
    strong = int(EdgeType.SILHOUETTE | EdgeType.BORDER | EdgeType.CREASE) & ~int(against)
    cand = np.flatnonzero(vis & ((strokes.types & int(kind)) != 0) & ((strokes.types & strong) == 0))
    other = np.flatnonzero(vis & ((strokes.types & int(against)) != 0))
    if len(cand) == 0 or len(other) == 0:
        return strokes
    cos = np.where(strokes.edge >= 0, mesh.edge_pairs.cos[np.maximum(strokes.edge, 0)], 1.0)
    n = len(cand)
    probes = np.concatenate(
        [strokes.px[cand, 0], 0.5 * (strokes.px[cand, 0] + strokes.px[cand, 1]), strokes.px[cand, 1]]
    )
    q, t = points_near_segments(probes, strokes.px[other], tol_px)
    # a neighbour that turns more (smaller cosine; ties: the lower edge id) wins
    o, b = other[t], cand[q % n]
    sharper = (strokes.edge[o] != strokes.edge[b]) & (
        (cos[o] < cos[b]) | ((cos[o] == cos[b]) & (strokes.edge[o] < strokes.edge[b]))
    )
    hit = np.zeros(3 * n, dtype=bool)
    hit[q[sharper]] = True
    near = hit[:n] & hit[n : 2 * n] & hit[2 * n :]
    keep = np.ones(len(strokes), dtype=bool)
    keep[cand[near]] = False
    return strokes.select(keep)


__all__ = [
    "perceptible",
    "add_bevels",
    "bevel_edge_count",
    "drop_redundant_folds",
    "drop_redundant_bevels",
    "BEVEL_MIN_DEG",
]
