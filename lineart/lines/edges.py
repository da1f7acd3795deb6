"""Stage 3: classify mesh edges for one camera.

Types (a bitmask, an edge can be several): ``BORDER`` (one face), ``SILHOUETTE`` (one face
front-facing, the other back-facing, tested against the eye so perspective is exact),
``CREASE`` (angle between the two face normals >= the crease angle, degrees; that is
180 degrees minus the dihedral angle), ``MATERIAL`` (faces of different materials), and
``NON_MANIFOLD`` (3+ faces, a flag only), and ``FOLD``: an edge between two faces seen from one side
so obliquely that the image shows a depth jump across it (the rays half a pixel to either side
hit the two face planes more than 6 pixel footprints apart, tested both ways, as the per-pixel
reference does); it continues silhouettes past cusps and is drawn in the silhouette layer;
``BEVEL``: an edge of a bevel or rounding narrower than a pixel, whose faces turn by less than
the crease angle each but by more in the image (see :func:`lineart.visibility.add_bevels`);
drawn in the crease layer.

Non-manifold edges are classified by the two faces that bound the wedge of space the camera
looks into: the faces around the edge are sorted by angle and the pair on either side of the
direction to the eye is used, so an internal wall meeting a floor slab draws no line across
the slab while a real fold still does.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntFlag
from typing import TypeVar

import numpy as np

from lineart.core.camera import Camera
from lineart.core.ragged import ranges
from lineart.core.vectors import finite_rows, row_dot, row_norm, third_vertex
from lineart.mesh.model import Mesh
from lineart.options import DEFAULTS

T = TypeVar("T")


class EdgeType(IntFlag):
    """Bit flags of edge types."""

    BORDER = 1
    SILHOUETTE = 2
    CREASE = 4
    MATERIAL = 8
    NON_MANIFOLD = 16
    INTERSECTION = 32
    FOLD = 64
    BEVEL = 128


#: Line layers in draw order: an edge of several types is drawn once, in the first of these.
#: A fold (a front-front edge across which depth jumps at image scale) is drawn as a silhouette.
LINE_LAYERS: tuple[tuple[str, EdgeType], ...] = (
    ("silhouette", EdgeType.SILHOUETTE | EdgeType.FOLD),
    ("border", EdgeType.BORDER),
    ("crease", EdgeType.CREASE | EdgeType.BEVEL),
    ("material", EdgeType.MATERIAL),
    ("intersection", EdgeType.INTERSECTION),
)
DRAWN_TYPES = (
    EdgeType.SILHOUETTE | EdgeType.BORDER | EdgeType.CREASE | EdgeType.MATERIAL | EdgeType.FOLD | EdgeType.BEVEL
)
#: Edges that can hide what lies behind them in the image (visibility changes where others cross).
OCCLUDING_TYPES = EdgeType.SILHOUETTE | EdgeType.BORDER | EdgeType.NON_MANIFOLD


def primary_layer(types: np.ndarray) -> np.ndarray:
    """(K,) uint8 type masks -> (K,) int8 index into :data:`LINE_LAYERS` (-1: not drawn)."""
    out = np.full(len(types), -1, dtype=np.int8)
    for i, (_, flag) in reversed(list(enumerate(LINE_LAYERS))):
        out[(types & int(flag)) != 0] = i
    return out


@dataclass(frozen=True)
class EdgeSet:
    """Classified candidate edges for one camera.

    * ``edge`` (K,) int64 mesh edge ids, ascending;
    * ``types`` (K,) uint8 :class:`EdgeType` bitmask (full type set kept);
    * ``wedge`` (K, 2) int64 the two faces that decide the edge (second is -1 for a border);
    * ``front`` (F,) bool per-face front-facing flag for this camera;
    * ``crease_deg`` the crease threshold used, degrees;
    * ``facing`` (optional) ``(dot (F,), dist (F,), low (F,))``: :func:`front_facing`'s test and
      :func:`_face_low_cos`'s bounds, kept for the later stages' per-face bounds.
    """

    edge: np.ndarray
    types: np.ndarray
    wedge: np.ndarray
    front: np.ndarray
    crease_deg: float
    facing: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def __len__(self) -> int:
        return len(self.edge)

    def count(self, flag: EdgeType) -> int:
        """Number of candidate edges having ``flag``."""
        return int(((self.types & int(flag)) != 0).sum())

    def select(self, mask: np.ndarray) -> EdgeSet:
        """The candidate edges where ``mask`` (K,) is true (the per-face data stays)."""
        return EdgeSet(self.edge[mask], self.types[mask], self.wedge[mask], self.front, self.crease_deg, self.facing)


#: Faces or edges per block of the per-view passes: temporaries stay in cache and are reused
#: (full-size temporaries of a 5M-face mesh cost more in page faults than in arithmetic).
BLOCK = 1 << 16
#: Blocks per thread at least when a pass is split over threads.
THREAD_BLOCKS = 4
#: Rows per thread at least when a per-edge test is split over threads.
SPLIT_ROWS = 8192


def _spans(n: int, run: Callable[[range], T]) -> list[T]:
    """``run(starts)`` for contiguous runs of block starts over ``range(0, n, BLOCK)``, one run
    per thread (:func:`lineart.core.threads.work_threads`, at least :data:`THREAD_BLOCKS`
    blocks each), in order. Every block's result is the same however the runs are cut."""
    from lineart.core.threads import parallel_map, split_rows

    starts = range(0, n, BLOCK)
    spans = split_rows(len(starts), THREAD_BLOCKS)
    return parallel_map(lambda sp: run(starts[sp[0] : sp[1]]), spans, len(spans))


def _facing_dots(
    mesh: Mesh, camera: Camera, codes: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None, np.ndarray | None]:
    """Per face: ``n . (eye - p)`` (``n . -f`` for ortho) and the length of ``eye - p`` (1 for
    ortho), with ``p`` the face's first vertex; with ``codes`` also the front-facing flags (the
    test of :func:`front_facing`), the codes of :func:`_face_codes` and the lower bounds of
    :func:`_face_low_cos`, computed in the same blocks while they are in cache (else None for
    those three)."""
    thr = 1e-9 * (mesh.scale if camera.perspective else 1.0)
    if camera.perspective:  # columns cached on the mesh: elementwise passes only, same sums
        nx, ny, nz, px, py, pz = mesh.facing_columns
        ex, ey, ez = (float(c) for c in camera.eye)
        n = len(nx)
        dot, dist = np.empty(n), np.empty(n)
        front = np.empty(n, dtype=bool) if codes else None
        code = np.empty(n, dtype=np.uint8) if codes else None
        low = np.empty(n) if codes else None
        reach, turn = (face_reach(mesh), face_turn(mesh)) if codes else (None, None)

        def run(starts: range) -> None:
            buf = np.empty((4, min(n, BLOCK)))
            masks = np.empty(min(n, BLOCK), dtype=bool)
            for s in starts:
                e = min(n, s + BLOCK)
                vx, vy, vz, t = buf[:, : e - s]
                mask = masks[: e - s]
                np.subtract(ex, px[s:e], out=vx)
                np.subtract(ey, py[s:e], out=vy)
                np.subtract(ez, pz[s:e], out=vz)
                d = np.multiply(nx[s:e], vx, out=dot[s:e])
                d += np.multiply(ny[s:e], vy, out=t)
                d += np.multiply(nz[s:e], vz, out=t)
                vx *= vx
                vy *= vy
                vz *= vz
                vx += vy
                vx += vz
                np.sqrt(vx, out=dist[s:e])
                if front is not None and code is not None and low is not None:
                    assert reach is not None and turn is not None
                    fr = np.greater(d, thr, out=front[s:e])
                    _block_codes(camera, fr, d, dist[s:e], reach[s:e], turn[s:e], low[s:e], code[s:e], vx, vy, mask)

        _spans(n, run)
        return dot, dist, front, code, low
    dot = np.einsum("ij,j->i", mesh.face_normals, -camera.forward)
    dist = np.ones(len(dot))
    if not codes:
        return dot, dist, None, None, None
    front = dot > thr
    low, code = _face_codes(mesh, camera, front, dot, dist)
    return dot, dist, front, code, low


def front_facing(mesh: Mesh, camera: Camera) -> np.ndarray:
    """(F,) bool: ``n . (eye - p) > eps`` per face (``-f`` instead of ``eye - p`` for ortho).

    Exactly edge-on faces count as back-facing. ``eps`` is relative: ``1e-9`` of the scene
    diagonal (perspective) or ``1e-9`` (unit vectors, orthographic)."""
    dot = _facing_dots(mesh, camera)[0]
    return dot > 1e-9 * (mesh.scale if camera.perspective else 1.0)


def _wedge_pairs(mesh: Mesh, camera: Camera, edge_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For non-manifold edges: the two faces bounding the wedge the eye looks into.

    Returns ``(pair (N, 2) int64, wedge_angle (N,) radians, silhouette (N,) bool)``: the wedge
    angle is the free-space angle between the two faces through the eye's side; the edge is a
    silhouette when one face is more than 180 degrees away from the eye direction (both faces
    then lie on one side of the plane through the edge and the eye)."""
    off = mesh.edge_face_offsets
    counts = off[edge_ids + 1] - off[edge_ids]
    inc = ranges(off[edge_ids], counts)
    owner = np.repeat(np.arange(len(edge_ids)), counts)
    faces = mesh.edge_faces[inc]
    e = mesh.edges[edge_ids]
    a = mesh.vertices[e[:, 0]]
    b = mesh.vertices[e[:, 1]]
    t = b - a
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    # third vertex of each incident face: the one that is neither edge end
    fv = mesh.faces[faces]
    ea, eb = e[owner, 0], e[owner, 1]
    third_slot = np.argmax((fv != ea[:, None]) & (fv != eb[:, None]), axis=1)
    c = mesh.vertices[fv[np.arange(len(fv)), third_slot]]
    w = c - a[owner]
    w -= (w * t[owner]).sum(axis=1, keepdims=True) * t[owner]
    # local frame per edge: x along the first face's direction
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    x = w[first] / np.maximum(np.linalg.norm(w[first], axis=1, keepdims=True), 1e-300)
    y = np.cross(t, x)
    theta = np.mod(np.arctan2((w * y[owner]).sum(1), (w * x[owner]).sum(1)), 2 * math.pi)
    view = camera.view_vectors(a)
    we = view - (view * t).sum(axis=1, keepdims=True) * t
    theta_e = np.mod(np.arctan2((we * y).sum(1), (we * x).sum(1)), 2 * math.pi)
    # sort incidences by (edge, angle); locate the eye's angle in each edge's run
    key = owner * 8.0 + theta
    order = np.argsort(key, kind="stable")
    skey = key[order]
    pos = np.searchsorted(skey, np.arange(len(edge_ids)) * 8.0 + theta_e)
    start = first
    end = first + counts
    nxt = np.where(pos >= end, start, pos)
    prv = np.where(pos - 1 < start, end - 1, pos - 1)
    th_n = theta[order[nxt]]
    th_p = theta[order[prv]]
    d_next = np.mod(th_n - theta_e, 2 * math.pi)  # angle from the eye to the next face
    d_prev = np.mod(theta_e - th_p, 2 * math.pi)
    pair = np.stack([faces[order[prv]], faces[order[nxt]]], axis=1)
    wedge = d_next + d_prev
    silhouette = np.maximum(d_next, d_prev) >= math.pi - 1e-9
    return pair, wedge, silhouette


@dataclass(frozen=True)
class _Statics:
    """View-independent per-edge data of a mesh for classification (cached per mesh).

    ``flags`` (E,) uint8: :data:`_CONSISTENT` (two faces wound consistently, one of them on a
    closed component), :data:`_FLIPPED` (two faces wound inconsistently) or :data:`_OPEN` (two
    faces wound consistently, neither on a closed component: seen from either side), shifted
    left by 6 (the high bits of the edge table's key); ``types`` (E,) uint8 the
    view-independent type bits at the crease angle (``BORDER``, ``CREASE``, ``MATERIAL``, and
    ``NON_MANIFOLD`` for edges of 3+ faces, whose types each view decides): an edge with any
    is a candidate from every camera; ``nonman`` (M,) int64 the non-manifold edges; ``reach``
    (F,) float32 the longest edge of each face, rounded up. One byte per edge depends on the
    crease angle."""

    flags: np.ndarray
    types: np.ndarray
    nonman: np.ndarray
    reach: np.ndarray


_CONSISTENT, _FLIPPED, _OPEN = np.uint8(1), np.uint8(2), np.uint8(3)
#: Per-face code bits of one view (see :func:`_face_codes`).
_FRONT, _GRAZING, _UNSURE = np.uint8(1), np.uint8(2), np.uint8(4)


def _face_reach(mesh: Mesh) -> np.ndarray:
    """(F,) float32: each face's longest edge, world units, rounded up (in blocks, by columns:
    contiguous 1-D gathers, no (F, 3, 3) temporaries; the square root once, of the largest
    square, which is the largest root)."""
    cols = [np.ascontiguousarray(mesh.vertices[:, k]) for k in range(3)]
    F = mesh.faces
    out = np.empty(len(F), dtype=np.float32)
    step = 1 << 14  # nine gathered columns of a block stay in the caches
    for s in range(0, len(F), step):
        f = F[s : s + step]
        corner = [np.ascontiguousarray(f[:, k]) for k in range(3)]
        p = [[np.take(c, corner[k]) for c in cols] for k in range(3)]
        squares = []
        for i, j in ((0, 1), (1, 2), (2, 0)):
            dx, dy, dz = (p[j][a] - p[i][a] for a in range(3))
            sq = dx * dx
            sq += dy * dy
            sq += dz * dz
            squares.append(sq)
        longest = np.maximum(np.maximum(squares[0], squares[1], out=squares[0]), squares[2], out=squares[0])
        out[s : s + step] = np.nextafter(np.sqrt(longest).astype(np.float32), np.float32(np.inf))
    return out


def face_reach(mesh: Mesh) -> np.ndarray:
    """(F,) float32: each face's longest edge, world units, rounded up (cached per mesh): how far
    apart two points of one face can be."""
    from lineart.mesh.cache import cached

    return cached(mesh, "face_reach", lambda: _face_reach(mesh))


def _face_turn(mesh: Mesh) -> np.ndarray:
    """(F,) float32: per face, the largest ``sin`` of :func:`_maybe_folds` (``sqrt(1 - cos^2) +
    1e-7``, the same operations) over its three edges, plus 1e-7 and rounded to float32 (the
    margin is more than half a float32 step of any such ``sin``, so the result is never below
    it). In blocks: edges, then faces."""
    cos = mesh.edge_pairs.cos
    sin = np.empty(len(cos), dtype=np.float32)
    for s in range(0, len(cos), BLOCK):
        c = cos[s : s + BLOCK]
        t = np.multiply(c, c)
        np.subtract(1.0, t, out=t)
        np.maximum(t, 0.0, out=t)
        np.sqrt(t, out=t)
        t += 1e-7  # the sin of _maybe_folds
        t += 1e-7  # > half a float32 step below 1.0000002: the float32 below is never smaller
        sin[s : s + BLOCK] = t
    fe = mesh.face_edges
    out = np.empty(len(fe), dtype=np.float32)
    for s in range(0, len(fe), BLOCK):
        f = fe[s : s + BLOCK]
        t32 = np.take(sin, f[:, 0])
        np.maximum(t32, np.take(sin, f[:, 1]), out=t32)
        np.maximum(t32, np.take(sin, f[:, 2]), out=out[s : s + BLOCK])
    return out


def face_turn(mesh: Mesh) -> np.ndarray:
    """(F,) float32 (cached per mesh): an upper bound of how much the normal turns (the sine of
    the angle between the two normals, as :func:`_maybe_folds` rounds it) across any edge of each
    face."""
    from lineart.mesh.cache import cached

    return cached(mesh, "face_turn", lambda: _face_turn(mesh))


def _statics(mesh: Mesh, crease_deg: float) -> _Statics:
    from lineart.mesh.cache import cached

    pairs = mesh.edge_pairs
    val = mesh.edge_valence

    def byte(mask: np.ndarray, value: int) -> np.ndarray:
        return mask.view(np.uint8) * np.uint8(value)

    def flags() -> tuple[np.ndarray, np.ndarray]:
        has2 = pairs.f1 >= 0
        two = has2.view(np.uint8)
        # two faces: 1 wound consistently, 2 not, 3 consistently with both faces on open
        # components; else 0 (in bits 6-7, for the edge table)
        flags = two * (np.uint8(2) - pairs.consistent.view(np.uint8))
        closed = mesh.face_closed
        if not closed.all():  # some open components: their consistent edges are seen from both sides
            opened = ~closed
            both = has2 & pairs.consistent & np.take(opened, pairs.f0) & np.take(opened, np.maximum(pairs.f1, 0))
            flags += both.view(np.uint8) * np.uint8(2)
        return flags << np.uint8(6), np.flatnonzero(val >= 3)

    def types() -> np.ndarray:
        cos_crease = math.cos(math.radians(crease_deg))
        # the bits are exclusive where they must be: a crease or a material change needs two
        # faces (never a border, never non-manifold)
        out = byte(val == 1, EdgeType.BORDER)
        out |= byte((pairs.f1 >= 0) & (pairs.cos <= cos_crease + 1e-12), EdgeType.CREASE)  # slack: exact angles
        out |= byte(pairs.diff_material, EdgeType.MATERIAL)
        out |= byte(val >= 3, EdgeType.NON_MANIFOLD)
        return out

    fl, nonman = cached(mesh, "classify_flags", flags)
    return _Statics(fl, cached(mesh, ("classify_types", float(crease_deg)), types), nonman, face_reach(mesh))


def _face_pairs32(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """The two faces of every edge (``mesh.edge_pairs.f0``, ``f1``; -1: none) as int32 when the
    faces fit (cached per mesh): the edge pass's gathers read half the index bytes."""
    from lineart.mesh.cache import cached

    pairs = mesh.edge_pairs
    if mesh.n_faces >= 1 << 31:
        return pairs.f0, pairs.f1
    return cached(mesh, "face_pairs32", lambda: (pairs.f0.astype(np.int32), pairs.f1.astype(np.int32)))


def classify(mesh: Mesh, camera: Camera, crease_deg: float = DEFAULTS.crease_deg, *, cull: bool = True) -> EdgeSet:
    """Classify every edge of ``mesh`` for ``camera``; keep those of a drawn type.

    ``crease_deg``: crease threshold in degrees, the angle between the two face normals
    (Blender's crease setting is 180 minus this). ``cull``: drop edges whose deciding faces are
    both back-facing on a closed, consistently wound component whose bounding box does not hold
    the eye (they cannot be visible); pass ``False`` to keep them (``--hidden``), and then every
    non-manifold edge too, whatever its wedge: a junction of 3+ faces is a line where hidden
    (the hidden layer draws it; its visible pieces are drawn only by the wedge's types).
    The view-independent part (face pairs, normal angles, materials, static types) is cached
    per mesh; a view costs a few passes over the faces and two byte gathers per edge.
    """
    st = _statics(mesh, crease_deg)
    pairs = mesh.edge_pairs
    dot, dist, front, code, lows = _facing_dots(mesh, camera, codes=True)
    assert front is not None and code is not None and lows is not None
    cand, sil, maybe_fold = _edge_pass(*_face_pairs32(mesh), st, code)
    f0, f1 = pairs.f0, pairs.f1
    types = st.types[cand]  # non-manifold edges: decided below
    types |= sil * np.uint8(EdgeType.SILHOUETTE)
    wedge = np.stack([np.take(f0, cand), np.take(f1, cand)], axis=1)
    mf = np.flatnonzero(maybe_fold)
    if len(mf):

        def low(f: np.ndarray) -> np.ndarray:  # at the faces asked for only
            return np.take(lows, f)

        mf = mf[_split(lambda r: _maybe_folds(camera, low, pairs.cos[cand[mf[r]]], wedge[mf[r]]), len(mf))]
    if len(mf):
        is_fold = _split(lambda r: _folds(mesh, camera, cand[mf[r]], wedge[mf[r]]), len(mf))
        types[mf[is_fold]] |= np.uint8(EdgeType.FOLD)
    nonman = st.nonman
    if len(nonman):
        pos = np.searchsorted(cand, nonman)
        pair, wangle, nsil = _wedge_pairs(mesh, camera, nonman)
        wedge[pos] = pair
        t = np.full(len(nonman), int(EdgeType.NON_MANIFOLD), dtype=np.uint8)
        t[nsil] |= np.uint8(EdgeType.SILHOUETTE)
        t[np.degrees(np.abs(math.pi - wangle)) >= crease_deg - 1e-9] |= np.uint8(EdgeType.CREASE)
        mat = mesh.face_material
        t[mat[pair[:, 0]] != mat[pair[:, 1]]] |= np.uint8(EdgeType.MATERIAL)
        types[pos] = t
    keep = (types & int(DRAWN_TYPES)) != 0
    if not cull:
        keep |= (types & int(EdgeType.NON_MANIFOLD)) != 0
    if cull:
        keep &= ~_split(lambda r: _cullable(mesh, camera, wedge[r], front), len(wedge))
    return EdgeSet(
        edge=cand[keep],
        types=types[keep],
        wedge=wedge[keep],
        front=front,
        crease_deg=float(crease_deg),
        facing=(dot, dist, lows),
    )


def _split(fn: Callable[[slice], np.ndarray], n: int) -> np.ndarray:
    """``fn(slice(0, n))`` computed as the concatenation of ``fn`` over contiguous parts of
    ``range(n)``, one per thread (:func:`lineart.core.threads.work_threads`, at least
    :data:`SPLIT_ROWS` rows each): for row-wise ``fn`` only."""
    from lineart.core.threads import split_apply

    parts = split_apply(fn, n, SPLIT_ROWS)
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def _face_codes(
    mesh: Mesh, camera: Camera, front: np.ndarray, dot: np.ndarray, dist: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(low (F,) float64, code (F,) uint8)`` per face: :func:`_face_low_cos`'s lower bound, and
    the code bits ``_FRONT`` front-facing, ``_GRAZING`` seen more obliquely than
    :data:`FOLD_GRAZING_COS` (folds need a grazing face) and ``_UNSURE`` the face's fold bound
    is not met (see :func:`_block_codes`). In blocks of :data:`BLOCK` faces."""
    n = len(front)
    code = np.empty(n, dtype=np.uint8)
    low = np.empty(n)
    reach, turn = face_reach(mesh), face_turn(mesh)

    def run(starts: range) -> None:
        buf = np.empty((2, min(n, BLOCK)))
        masks = np.empty(min(n, BLOCK), dtype=bool)
        for s in starts:
            e = min(n, s + BLOCK)
            a, b = buf[:, : e - s]
            per_face = (front[s:e], dot[s:e], dist[s:e], reach[s:e], turn[s:e], low[s:e], code[s:e])
            _block_codes(camera, *per_face, a, b, masks[: e - s])

    _spans(n, run)
    return low, code


def _block_codes(
    camera: Camera,
    fr: np.ndarray,
    dot: np.ndarray,
    dist: np.ndarray,
    reach: np.ndarray,
    turn: np.ndarray,
    low: np.ndarray,
    c: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    m: np.ndarray,
) -> None:
    """:func:`_face_codes` of one block of faces, into ``low`` and ``c`` (``a``, ``b``: float64
    buffers, ``m``: a bool buffer, all of the block's length). ``low`` is
    :func:`_face_low_cos`'s bound in the same floating-point operations.

    ``_UNSURE`` is clear where the face's own bound of :func:`_maybe_folds` is met with ``low``
    on both sides: ``low > delta`` and ``6 low (low - delta) >= turn`` (the face's
    :func:`face_turn`). An edge between two such faces is surely no fold: with ``low0 >= low1``
    (say), ``6 low1 (low0 - delta) >= 6 low1 (low1 - delta) >= turn1 >= sin``, which is
    :func:`_maybe_folds`'s test in the same floating-point operations (rounding is monotone),
    so it never reaches that test."""
    u8 = np.uint8
    np.abs(dot, out=a)
    np.multiply(dist, FOLD_GRAZING_COS, out=b)
    grazing = np.less(a, b, out=m)
    np.left_shift(grazing.view(u8), 1, out=c)
    c |= fr.view(u8)
    a /= dist  # the cosine |dot| / dist
    if camera.perspective:
        np.copyto(b, reach)  # the reach in float64
        with np.errstate(divide="ignore", invalid="ignore"):
            far = np.greater(dist, np.multiply(b, 2.0, out=low), out=m)
            np.subtract(dist, b, out=low)
            np.divide(b, low, out=low)  # eps = reach / (dist - reach)
        if not far.all():
            low[~far] = np.inf
        np.subtract(a, low, out=low)
    else:
        np.subtract(a, 0.0, out=low)
    low -= 1e-12
    delta = 0.5 / camera.scale if camera.perspective else 0.0
    with np.errstate(invalid="ignore"):
        np.subtract(low, delta, out=a)
        np.multiply(low, FOLD_FOOTPRINTS, out=b)
        b *= a  # (6 low) (low - delta), as _maybe_folds rounds it
        sure = np.greater_equal(b, turn, out=m)
        sure &= low > delta
    unsure = np.invert(sure, out=sure).view(u8)
    np.left_shift(unsure, 2, out=unsure)
    c |= unsure


def _edge_table() -> np.ndarray:
    """(256,) uint8 per edge key ``code0 | code1 << 3 | flags << 6`` (the two faces' codes, the
    edge's winding flags): bit 0 silhouette, bit 1 fold candidate (see :func:`_edge_pass`)."""
    k = np.arange(256, dtype=np.uint8)
    c0, c1, flags = k & 7, (k >> 3) & 7, k >> 6
    consistent = ((flags == _CONSISTENT) | (flags == _OPEN)).view(np.uint8)
    flipped = (flags == _FLIPPED).view(np.uint8)
    differ = (c0 ^ c1) & _FRONT
    same = differ ^ _FRONT
    sil = (consistent & differ) | (flipped & same)
    seen = (c0 & _FRONT) | (flags == _OPEN).view(np.uint8)  # both faces, as they face alike
    either = c0 | c1
    mf = consistent & same & seen & (either >> 1) & (either >> 2) & np.uint8(1)
    return (sil | (mf << 1)).astype(np.uint8)


_EDGE_TABLE = _edge_table()


def _edge_pass(
    f0: np.ndarray, f1: np.ndarray, st: _Statics, code: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Candidate edges of a view from the per-face codes, in blocks of :data:`BLOCK` edges:
    ``(cand (K,) ascending, silhouette (K,) uint8 0/1, maybe_fold (K,) uint8 0/1)``.

    Silhouette: two faces, facing different ways where wound consistently (alike where not).
    Fold candidates: two faces wound alike, facing alike, both seen, one grazing. ``f1`` is -1
    where there is no second face: its code is then masked by the flags."""
    n = len(f0)

    def run(starts: range) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        out = []
        for s in starts:
            e = min(n, s + BLOCK)
            key = np.take(code, f0[s:e])
            key |= np.take(code, f1[s:e]) << 3
            key |= st.flags[s:e]
            both = np.take(_EDGE_TABLE, key)  # bit 0: silhouette, bit 1: fold candidate
            idx = np.flatnonzero(st.types[s:e] | both)
            got = both[idx]
            out.append((idx + s, got & 1, got >> 1))
        return out

    blocks = [b for part in _spans(n, run) for b in part]
    out_c, out_s, out_m = [b[0] for b in blocks], [b[1] for b in blocks], [b[2] for b in blocks]
    if not out_c:
        z = np.zeros(0, dtype=np.uint8)
        return np.zeros(0, dtype=np.int64), z, z
    return np.concatenate(out_c), np.concatenate(out_s), np.concatenate(out_m)


def _face_low_cos(camera: Camera, dot: np.ndarray, dist: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """(N,) a lower bound of ``|n . v|`` anywhere on each face (of the faces whose ``dot``, ``dist``
    and ``reach`` (N,) are given): ``|dot| / dist - eps - 1e-12``
    with ``eps = reach / (dist - reach)`` (the most the unit view vector turns between two
    points of the face; infinite within two face lengths of the eye; 0 for orthographic views,
    whose view vector is one), the 1e-12 for rounding. :func:`classify` computes it for every
    face in :func:`_block_codes` (the same operations); this is its plain form."""
    c = np.abs(dot) / dist
    if camera.perspective:
        r = reach.astype(np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            eps = np.where(dist > 2.0 * r, r / (dist - r), np.inf)
    else:
        eps = np.zeros(len(dot))
    return c - eps - 1e-12


def _maybe_folds(
    camera: Camera, low: Callable[[np.ndarray], np.ndarray], cos: np.ndarray, pair: np.ndarray
) -> np.ndarray:
    """(N,) bool: fold candidates (face pairs ``pair`` (N, 2), cosine ``cos`` (N,) between
    their normals) that :func:`_folds` may find to be folds, from per-face data alone.

    ``|n . v|`` at the edge's midpoint (what :func:`_folds` tests) is at least the face's
    ``low(faces)`` (:func:`_face_low_cos` at those faces), so an edge whose fold bound
    (:func:`_surely_continuous`, with ``g <= 1``) is surely met with those is no fold; the rest
    go to the exact test."""
    lo0, lo1 = low(pair[:, 0]), low(pair[:, 1])
    sin = np.sqrt(np.maximum(0.0, 1.0 - cos * cos)) + 1e-7
    delta = 0.5 / camera.scale if camera.perspective else 0.0
    with np.errstate(invalid="ignore"):
        sure = (lo0 > delta) & (lo1 > 0) & (sin <= FOLD_FOOTPRINTS * lo1 * (lo0 - delta))
        sure |= (lo1 > delta) & (lo0 > 0) & (sin <= FOLD_FOOTPRINTS * lo0 * (lo1 - delta))
    return ~sure


#: Faces seen more obliquely than this (cosine between normal and view) may show a fold.
FOLD_GRAZING_COS = 0.25
#: Depth jump, in pixel footprints between the two sides at 1 px apart, that shows as a line.
FOLD_FOOTPRINTS = 6.0


def _surely_continuous(
    camera: Camera, tangent: np.ndarray, vn: np.ndarray, c0: np.ndarray, c1: np.ndarray, cos: np.ndarray
) -> np.ndarray:
    """(N,) bool: edges whose fold test (:func:`_folds`) is sure to find the surface continuous,
    decided without projecting anything, so that only the others are tested.

    ``tangent`` (N, 3) edge vectors, ``vn`` (N, 3) unit vectors from the edge midpoints to the
    viewer, ``c0``, ``c1`` (N,) ``|n . vn|`` of the two faces, ``cos`` (N,) cosine between their
    normals. A probe ray half a pixel off the edge's image hits a face plane at a point ``P``
    within half a footprint of the plane through the eye and the edge, so at most
    ``0.5 foot g / c`` from the edge inside that face (``g = |vn x t|``, ``t`` the unit tangent);
    the other plane lies ``sin(angle) * that`` away from ``P``, which along the ray (whose
    cosine with the other normal is at least ``c' - delta``, ``delta`` the half-pixel angle) is
    a gap of at most ``0.5 foot g sin / (c (c' - delta))``. Where that bound is at most half
    of :data:`FOLD_FOOTPRINTS` footprints for one of the two rays the full test would find a
    gap within the limit; the factor 2 keeps rounding from ever deciding."""
    tt = np.einsum("ij,ij->i", tangent, tangent)
    tv = np.einsum("ij,ij->i", tangent, vn)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = np.sqrt(np.maximum(0.0, 1.0 - tv * tv / tt))
    sin = np.sqrt(np.maximum(0.0, 1.0 - cos * cos)) + 1e-7  # an upper bound despite rounding
    delta = 0.5 / camera.scale if camera.perspective else 0.0
    lhs = sin * g  # bound <= FOLD_FOOTPRINTS / 2  <=>  sin g <= FOLD_FOOTPRINTS c (c' - delta)
    with np.errstate(invalid="ignore"):
        sure1 = (c0 > delta) & (c1 > 0) & (lhs <= FOLD_FOOTPRINTS * c1 * (c0 - delta))
        sure0 = (c1 > delta) & (c0 > 0) & (lhs <= FOLD_FOOTPRINTS * c0 * (c1 - delta))
    return (sure0 | sure1) & np.isfinite(lhs)


def _folds(mesh: Mesh, camera: Camera, edge_ids: np.ndarray, pair: np.ndarray) -> np.ndarray:
    """(N,) bool: edges between two faces seen from one side whose image shows a depth jump
    (see module docstring). Points and rays of one kind go through the camera in one call
    (every row on its own, as in separate calls)."""
    normals = mesh.face_normals
    e = np.take(mesh.edges, edge_ids, axis=0)
    a, b = np.take(mesh.vertices, e[:, 0], axis=0), np.take(mesh.vertices, e[:, 1], axis=0)
    mid = 0.5 * (a + b)
    view = camera.view_vectors(mid)
    vn = view / row_norm(view)[:, None]
    c0 = np.abs(np.einsum("ij,ij->i", np.take(normals, pair[:, 0], axis=0), vn))
    c1 = np.abs(np.einsum("ij,ij->i", np.take(normals, pair[:, 1], axis=0), vn))
    out = np.zeros(len(edge_ids), dtype=bool)
    maybe = np.minimum(c0, c1) < FOLD_GRAZING_COS
    maybe &= ~_surely_continuous(camera, b - a, vn, c0, c1, np.take(mesh.edge_pairs.cos, edge_ids))
    idx = np.flatnonzero(maybe)
    n = len(idx)
    if n == 0:
        return out
    e, f = np.take(e, idx, axis=0), np.take(pair, idx, axis=0)
    mid = np.take(mid, idx, axis=0)
    # the side of the image line each face lies on: its third vertex, projected
    fv = np.take(mesh.faces, f[:, 0], axis=0)
    third = third_vertex(fv, e[:, 0], e[:, 1])
    ends = [np.take(a, idx, axis=0), np.take(b, idx, axis=0)]
    pxs, depth = camera.project(np.concatenate([*ends, mid, np.take(mesh.vertices, third, axis=0)]))
    pa, pb, pm, p3 = pxs[:n], pxs[n : 2 * n], pxs[2 * n : 3 * n], pxs[3 * n :]
    ok = (depth[2 * n : 3 * n] > 0) & finite_rows(pa) & finite_rows(pb) & finite_rows(p3)
    if not ok.all():  # an end or the third vertex behind the eye: no fold (no NaN past here)
        pa, pb, pm, p3 = (np.where(ok[:, None], q, 0.0) for q in (pa, pb, pm, p3))
    t = pb - pa
    t /= np.maximum(row_norm(t)[:, None], 1e-300)
    nrm = np.stack([-t[:, 1], t[:, 0]], axis=1)
    side = np.sign(row_dot(p3 - pm, nrm))
    side = np.where(side == 0, 1.0, side)
    off = 0.5 * side[:, None] * nrm
    o, d = camera.pixel_rays(np.concatenate([pm + off, pm - off]))  # rays on face 0's, face 1's side
    o0, d0, o1, d1 = o[:n], d[:n], o[n:], d[n:]
    n0, n1 = np.take(normals, f[:, 0], axis=0), np.take(normals, f[:, 1], axis=0)

    def along(o: np.ndarray, d: np.ndarray, n: np.ndarray, q: np.ndarray) -> np.ndarray:
        den = np.einsum("ij,ij->i", n, d)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.einsum("ij,ij->i", n, q - o) / den

    s0, s1 = along(o0, d0, n0, mid), along(o1, d1, n1, mid)
    with np.errstate(invalid="ignore"):
        hits = np.concatenate([o0 + s0[:, None] * d0, o1 + s1[:, None] * d1])
    foot = np.asarray(camera.footprint(np.abs(camera.depth(hits))))
    foot0, foot1 = foot[:n], foot[n:]
    x0 = along(o1, d1, n0, mid)  # face 0's plane along ray 1
    x1 = along(o0, d0, n1, mid)
    with np.errstate(invalid="ignore"):
        cont = (np.abs(x0 - s1) <= FOLD_FOOTPRINTS * foot1) | (np.abs(x1 - s0) <= FOLD_FOOTPRINTS * foot0)
    valid = ok & np.isfinite(s0) & np.isfinite(s1) & (s0 > 0) & (s1 > 0)
    out[idx] = valid & ~cont
    return out


def never_visible(mesh: Mesh, camera: Camera, front: np.ndarray) -> np.ndarray:
    """(F,) bool: faces that cannot be seen from ``camera``: back faces of closed, consistently
    wound components whose bounding box does not hold the eye (perspective) or lies wholly in
    front of the eye plane (orthographic: the eye sees along a line). ``front``: (F,) facing."""
    return mesh.face_closed & _outside(mesh, camera)[mesh.face_component] & ~front


def _outside(mesh: Mesh, camera: Camera) -> np.ndarray:
    """(C,) bool per component: the eye is outside its bounding box (see :func:`never_visible`)."""
    lo, hi = mesh.component_bounds
    if camera.perspective:
        return np.any((camera.eye < lo) | (camera.eye > hi), axis=1)
    corners = np.stack(np.meshgrid([0, 1], [0, 1], [0, 1], indexing="ij"), -1).reshape(-1, 3)
    box = np.where(corners[None, :, :] == 0, lo[:, None, :], hi[:, None, :])
    return np.einsum("ijk,k->ij", box - camera.eye, camera.forward).min(axis=1) > 0


def _cullable(mesh: Mesh, camera: Camera, wedge: np.ndarray, front: np.ndarray) -> np.ndarray:
    """(K,) bool: both deciding faces of the edge can never be seen (see :func:`never_visible`),
    decided at those faces only."""
    outside = _outside(mesh, camera)
    comp, closed = mesh.face_component, mesh.face_closed
    two = wedge[:, 1] >= 0
    f1 = np.where(two, wedge[:, 1], wedge[:, 0])

    def hidden(f: np.ndarray) -> np.ndarray:
        return closed[f] & outside[comp[f]] & ~front[f]

    return hidden(wedge[:, 0]) & hidden(f1) & two
