"""Zero sets of per-corner fields on the smooth surface: the segments of smooth contours,
suggestive contours and the light terminator (view-dependent; before any visibility).

**Curves.** Each curve is the zero set of a per-corner scalar field interpolated linearly over
each face: one segment per face where the field changes sign, between two face edges. A crossing
point is computed per edge in its canonical direction (from the lower vertex id), so the two faces
of a smooth edge end their segments at the very same point, and that point's node id is the edge
id: :func:`lineart.lines.chains.join` chains them exactly.

* **smooth contours** (Hertzmann & Zorin 2000): ``g = n . (p - eye)`` (``n . f`` for an
  orthographic camera), split at cusps. Along a sharp edge, where the normals are not
  interpolated, the surface's contour is the stretch on which the two sides' ``g`` (each
  interpolated along the edge in its own face) have opposite signs
  (:func:`sharp_contour_segments`): it starts where a side's zero set reaches the edge, so the
  smooth contour goes on along sharp edges and across creases, and on a faceted solid it is the
  mesh silhouette exactly;
* **suggestive contours** (DeCarlo et al. 2003): zeros of ``kappa_r sin^2(theta)`` (the radial
  curvature times the squared sine of the view angle; same zeros, no singularity head-on) on the
  viewer's side of the surface, kept where rtsc's test ``D_w kappa_r tan(theta) > t / L^2``
  holds (``t`` the threshold, default :data:`SUGGESTIVE_THRESHOLD`, ``L`` the median edge
  length); segments are clipped where the test changes sign, and chains shorter than
  :data:`SUGGESTIVE_MIN_PX` are dropped as noise. Curvature tensors are per smooth vertex, by
  Rusinkiewicz's (2004) per-face fit of the normal differences, projected into each vertex's
  tangent frame and averaged with Voronoi corner areas; ``D_w`` uses the gradient of the
  interpolated ``kappa_r sin^2(theta)`` field, averaged from the faces around each vertex;
* **terminator**: ``n . L = t`` for every ramp threshold ``t`` (normals turned towards the viewer,
  as the tones do), so a line-only drawing shows the tone boundaries.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lineart.core import vectors as vec
from lineart.core.camera import Camera
from lineart.curves.surface import Curvature, Surface, curvature
from lineart.lines.edges import front_facing
from lineart.mesh.model import Mesh

#: rtsc's suggestive-contour threshold ``t`` (dimensionless: ``D_w kappa_r tan(theta)`` in units of
#: ``1 / L^2``, ``L`` the median edge length), rtsc's default.
SUGGESTIVE_THRESHOLD = 0.01


@dataclass(frozen=True)
class IsoSegments:
    """Zero-set segments, one per crossed face.

    * ``world`` (K, 2, 3) float64 end points; ``face`` (K,) int64;
    * ``edge`` (K, 2) int64 mesh edge of each end, ``lam`` (K, 2) its parameter from the lower
      vertex id, ``corner`` (K, 2, 2) int64 the face's corner slots (0..2) of that edge's lower
      and higher vertex (for interpolating per-corner attributes);
    * ``node`` (K, 2) int64 end ids: the edge id where both faces of a smooth edge share the point,
      ``E + 3 f + slot`` where the end is the face's own, -1 for a free end (a clipped segment).
    """

    world: np.ndarray
    face: np.ndarray
    edge: np.ndarray
    lam: np.ndarray
    corner: np.ndarray
    node: np.ndarray

    def __len__(self) -> int:
        return len(self.face)

    def select(self, mask: np.ndarray) -> IsoSegments:
        return IsoSegments(
            self.world[mask], self.face[mask], self.edge[mask], self.lam[mask], self.corner[mask], self.node[mask]
        )

    def interpolate(self, corner_values: np.ndarray) -> np.ndarray:
        """Per-corner ``corner_values`` (F, 3[, ...]) at the segment ends: (K, 2[, ...])."""
        cv = corner_values[self.face]  # (K, 3, ...)
        k = np.arange(len(self))[:, None]
        lo = cv[k, self.corner[:, :, 0]]
        hi = cv[k, self.corner[:, :, 1]]
        lam = self.lam.reshape(self.lam.shape + (1,) * (lo.ndim - 2))
        return lo + lam * (hi - lo)

    @staticmethod
    def concatenate(parts: Sequence[IsoSegments]) -> IsoSegments:
        fields = ("world", "face", "edge", "lam", "corner", "node")
        if not parts:
            return IsoSegments(
                np.zeros((0, 2, 3)),
                np.zeros(0, np.int64),
                np.zeros((0, 2), np.int64),
                np.zeros((0, 2)),
                np.zeros((0, 2, 2), np.int64),
                np.zeros((0, 2), np.int64),
            )
        return IsoSegments(*(np.concatenate([getattr(p, f) for p in parts]) for f in fields))


_SLOTS = ((0, 1), (1, 2), (2, 0))  # face edge slot k joins corners (j, k') as mesh.face_edges


def zero_segments(
    mesh: Mesh,
    surface: Surface,
    values: np.ndarray,
    faces: np.ndarray | None = None,
    face_key: np.ndarray | None = None,
) -> IsoSegments:
    """Where per-corner ``values`` (F, 3) interpolated linearly over each face cross zero (a
    corner is above when its value is ``>= 0``); only ``faces`` (default all). Two faces share a
    crossing node when their edge is smooth and their ``face_key`` (F,) (default all equal) is."""
    F = mesh.faces
    n_e = len(mesh.edges)
    if faces is None:
        faces = np.arange(len(F))
    vals = values[faces]
    above = vals >= 0
    cross = np.stack([above[:, j] != above[:, k] for j, k in _SLOTS], axis=1)
    keep = cross.sum(axis=1) == 2
    faces, vals, cross = faces[keep], vals[keep], cross[keep]
    if len(faces) == 0:
        return IsoSegments.concatenate([])
    tri = F[faces]
    # the first and the last crossed slot of each face
    s0 = np.argmax(cross, axis=1)
    s1 = 2 - np.argmax(cross[:, ::-1], axis=1)
    slots = np.stack([s0, s1], axis=1)  # (K, 2)
    a = np.array(_SLOTS)[slots]  # (K, 2, 2) corner slots of each crossed face edge
    k = np.arange(len(faces))[:, None]
    va, vb = tri[k, a[:, :, 0]], tri[k, a[:, :, 1]]
    swap = va > vb  # canonical: from the lower vertex id
    c_lo = np.where(swap, a[:, :, 1], a[:, :, 0])
    c_hi = np.where(swap, a[:, :, 0], a[:, :, 1])
    x_lo, x_hi = vals[k, c_lo], vals[k, c_hi]
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.clip(x_lo / (x_lo - x_hi), 0.0, 1.0)
    lam = np.where(np.isfinite(lam), lam, 0.5)
    edge = mesh.face_edges[faces[:, None], slots]
    V = mesh.vertices
    p_lo, p_hi = V[tri[k, c_lo]], V[tri[k, c_hi]]
    world = np.where((lam == 1.0)[..., None], p_hi, p_lo + lam[..., None] * (p_hi - p_lo))
    shared = surface.edge_smooth[edge]
    if face_key is not None:
        pairs = mesh.edge_pairs
        g1 = np.where(pairs.f1[edge] >= 0, pairs.f1[edge], pairs.f0[edge])
        shared &= face_key[pairs.f0[edge]] == face_key[g1]
    node = np.where(shared, edge, n_e + 3 * faces[:, None] + slots)
    return IsoSegments(world, faces, edge, lam, np.stack([c_lo, c_hi], axis=2), node)


def _view_unit(camera: Camera, points: np.ndarray) -> np.ndarray:
    """(N, 3) unit vectors from points towards the viewer."""
    return vec.unit(np.asarray(camera.view_vectors(points), dtype=np.float64))


def contour_segments(mesh: Mesh, camera: Camera, surface: Surface) -> tuple[IsoSegments, np.ndarray]:
    """Smooth-contour segments and their cusp sign (K,) int8: +1 where the surface lies on the
    far side of the contour image from the projected normal (positive radial curvature: the
    visible branches), -1 on the locally hidden branches, 0 where undecided (degenerate)."""
    n = surface.normals
    pv = mesh.vertices[surface.group_vertex]
    if camera.perspective:
        g = vec.dot(n, pv - camera.eye)
    else:
        g = n @ camera.forward
    corner_g = g[surface.corner_group]
    segs = zero_segments(mesh, surface, corner_g)
    sign = _cusp_sign(mesh, camera, surface, segs, corner_g)
    sharp, sharp_sign = sharp_contour_segments(mesh, surface, corner_g)
    return IsoSegments.concatenate([segs, sharp]), np.concatenate([sign, sharp_sign])


def sharp_contour_segments(mesh: Mesh, surface: Surface, corner_g: np.ndarray) -> tuple[IsoSegments, np.ndarray]:
    """The contour of the piecewise-smooth surface along its sharp edges, and its cusp sign.

    Across a sharp manifold edge the two sides' normals are not interpolated; each side has its
    own field ``g`` along the edge (linear between the edge's corners in that side's face). The
    surface turns from facing the viewer to facing away exactly where the two sides' fields have
    opposite signs (one side's interpolated normals face the viewer, the other's do not): that
    part of the edge is contour, and it ends where one side's zero set reaches the edge (so the
    smooth contours on either side continue into it), at the edge's vertices (going on along the
    next sharp edge), or where both sides change sign. On a faceted solid this is the mesh
    silhouette exactly (the group normals are the face normals).

    ``corner_g`` (F, 3) the field per face corner. Returns the segments (node ids: a side's zero
    crossing shares the id :func:`zero_segments` gives it, ``E + 3 F + v`` at mesh vertex ``v``)
    and their sign (K,) int8: +1 on convex edges (both faces lie beyond the line: the visible
    branch), -1 on concave ones (hidden by the front-facing side, see :func:`contour_segments`)."""
    pairs = mesh.edge_pairs
    F = mesh.faces
    V = mesh.vertices
    n_e = len(mesh.edges)
    e = np.flatnonzero((pairs.f1 >= 0) & pairs.consistent & ~surface.edge_smooth & (mesh.edge_valence == 2))
    if len(e) == 0:
        return IsoSegments.concatenate([]), np.zeros(0, np.int8)
    lo, hi = mesh.edges[e, 0], mesh.edges[e, 1]
    sides = []
    for f in (pairs.f0[e], pairs.f1[e]):
        c_lo = np.argmax(F[f] == lo[:, None], axis=1)
        c_hi = np.argmax(F[f] == hi[:, None], axis=1)
        # the slot of the edge in the face (slot k joins corners k and k + 1 mod 3)
        slot = np.where((c_lo + 1) % 3 == c_hi, c_lo, c_hi)
        x_lo, x_hi = corner_g[f, c_lo], corner_g[f, c_hi]
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = np.clip(x_lo / (x_lo - x_hi), 0.0, 1.0)  # as zero_segments computes it
        lam = np.where(np.isfinite(lam), lam, 0.5)
        crosses = (x_lo >= 0) != (x_hi >= 0)
        sides.append((f, c_lo, c_hi, slot, x_lo >= 0, np.where(crosses, lam, 2.0), n_e + 3 * f + slot))
    (fa, ca_lo, ca_hi, _, a_lo, ra, na), (_, _, _, _, b_lo, rb, nb) = sides
    # sub-intervals of [0, 1] between the two sides' crossings; contour where the signs differ
    r1, r2 = np.minimum(ra, rb), np.maximum(ra, rb)
    bounds = np.stack([np.zeros(len(e)), np.minimum(r1, 1.0), np.minimum(r2, 1.0), np.ones(len(e))], axis=1)
    t0, t1 = bounds[:, :3], bounds[:, 1:]
    sa = a_lo[:, None] ^ (ra[:, None] <= t0)
    sb = b_lo[:, None] ^ (rb[:, None] <= t0)
    keep = (t1 > t0) & (sa != sb)
    row, part = np.nonzero(keep)
    if len(row) == 0:
        return IsoSegments.concatenate([]), np.zeros(0, np.int8)
    lam = np.stack([t0[row, part], t1[row, part]], axis=1)
    vbase = n_e + 3 * len(F)

    def end_node(t: np.ndarray, vertex: np.ndarray) -> np.ndarray:
        # a side's crossing first (the smooth contour of that side ends there), else the vertex
        return np.where(t == ra[row], na[row], np.where(t == rb[row], nb[row], vbase + vertex))

    node = np.stack([end_node(lam[:, 0], lo[row]), end_node(lam[:, 1], hi[row])], axis=1)
    p_lo, p_hi = V[lo[row]], V[hi[row]]
    world = np.where(
        (lam == 1.0)[..., None], p_hi[:, None, :], p_lo[:, None, :] + lam[..., None] * (p_hi - p_lo)[:, None, :]
    )
    ee = np.repeat(e[row][:, None], 2, axis=1)
    corner = np.repeat(np.stack([ca_lo[row], ca_hi[row]], axis=1)[:, None, :], 2, axis=1)
    # convex when the far corner of the second face lies behind the first face's plane
    f1 = pairs.f1[e[row]]
    far = V[F[f1]].sum(axis=1) - p_lo - p_hi
    convex = vec.dot(mesh.face_normals[fa[row]], far - p_lo) < 0
    segs = IsoSegments(world, fa[row], ee, lam, corner, node)
    return segs, np.where(convex, 1, -1).astype(np.int8)


def _cusp_sign(mesh: Mesh, camera: Camera, surface: Surface, segs: IsoSegments, corner_g: np.ndarray) -> np.ndarray:
    if len(segs) == 0:
        return np.zeros(0, np.int8)
    q0, q1 = segs.world[:, 0], segs.world[:, 1]
    # orient each segment so that the front-facing side (g < 0) lies on its left about the face normal
    tri = mesh.vertices[mesh.faces[segs.face]]
    k = np.arange(len(segs))
    front = tri[k, np.argmin(corner_g[segs.face], axis=1)]
    nf = mesh.face_normals[segs.face]
    left = vec.dot(vec.cross(q1 - q0, front - q0), nf) > 0
    direction = np.where(left, 1.0, -1.0)
    normal = vec.unit(segs.interpolate(surface.corner_normals).mean(axis=1))
    mid = 0.5 * (q0 + q1)
    px, depth = camera.project(
        np.concatenate(
            [q0, q1, mid, mid + normal * np.asarray(camera.footprint(np.abs(camera.camera_coords(mid)[:, 2])))[:, None]]
        )
    )
    m = len(segs)
    t_img = (px[m : 2 * m] - px[:m]) * direction[:, None]
    n_img = px[3 * m :] - px[2 * m : 3 * m]
    c = t_img[:, 0] * n_img[:, 1] - t_img[:, 1] * n_img[:, 0]
    scale = np.linalg.norm(t_img, axis=1) * np.linalg.norm(n_img, axis=1)
    sign = np.where(c > 1e-9 * scale, 1, np.where(c < -1e-9 * scale, -1, 0)).astype(np.int8)
    ok = np.isfinite(c) & (depth[:m] > 0) & (depth[m : 2 * m] > 0)
    return np.where(ok, sign, 0).astype(np.int8)


def radial_curvature(
    mesh: Mesh, camera: Camera, surface: Surface, curv: Curvature
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per smooth vertex: ``kappa_r sin^2(theta)`` (G,) (world^-1), ``n . v`` (G,) with ``v`` the
    unit direction towards the viewer, and the projected view vector ``w`` (G, 3) (length
    ``sin(theta)``)."""
    n = surface.normals
    vhat = _view_unit(camera, mesh.vertices[surface.group_vertex])
    ndotv = vec.dot(n, vhat)
    w = vhat - ndotv[:, None] * n
    wu, wv = vec.dot(w, curv.u), vec.dot(w, curv.v)
    ii = curv.ii
    kr = ii[:, 0] * wu * wu + 2.0 * ii[:, 1] * wu * wv + ii[:, 2] * wv * wv
    return kr, ndotv, w


def _vertex_gradient(mesh: Mesh, surface: Surface, curv: Curvature, values: np.ndarray) -> np.ndarray:
    """(G, 3) gradient of the per-group field ``values`` (G,): the per-face gradients of its linear
    interpolation, averaged with corner areas and projected into each tangent plane."""
    F = mesh.faces
    p = mesh.vertices[F]
    e = np.stack([p[:, 2] - p[:, 1], p[:, 0] - p[:, 2], p[:, 1] - p[:, 0]], axis=1)
    cross = vec.cross(e[:, 0], e[:, 1])
    area2 = vec.norm(cross)
    nf = cross / np.where(area2 > 0, area2, 1.0)[:, None]
    a = values[surface.corner_group]  # (F, 3)
    grad = np.einsum("fj,fjk->fk", a, vec.cross(nf[:, None, :], e)) / np.where(area2 > 0, area2, 1.0)[:, None]
    g = surface.corner_group.reshape(-1)
    w = curv.corner_area.reshape(-1)
    ng = len(surface.normals)
    tot = np.bincount(g, weights=w, minlength=ng)
    tot = np.where(tot > 0, tot, 1.0)
    gf = np.repeat(grad, 3, axis=0)
    out = np.stack([np.bincount(g, weights=w * gf[:, k], minlength=ng) / tot for k in range(3)], axis=1)
    n = surface.normals
    return out - vec.dot(out, n)[:, None] * n


def suggestive_segments(
    mesh: Mesh, camera: Camera, surface: Surface, threshold: float = SUGGESTIVE_THRESHOLD
) -> IsoSegments:
    """Suggestive-contour segments (see the module docstring), clipped to where
    ``D_w kappa_r tan(theta) > threshold / L^2`` and the surface faces the viewer. On open
    components the side facing the viewer counts as the front."""
    curv = curvature(mesh, surface)
    kr, ndotv, w = radial_curvature(mesh, camera, surface, curv)
    dkr = vec.dot(_vertex_gradient(mesh, surface, curv, kr), w)  # sin^3(theta) D_w kappa_r at zeros
    # open surfaces are two-sided: turn the normal towards the viewer (flips kr and its derivative)
    gface = np.zeros(len(surface.normals), dtype=np.int64)
    gface[surface.corner_group.reshape(-1)] = np.repeat(np.arange(mesh.n_faces), 3)
    open_g = ~mesh.face_closed[gface]
    sigma = np.where(open_g & (ndotv < 0), -1.0, 1.0)
    kr, dkr, ndotv = kr * sigma, dkr * sigma, ndotv * sigma
    t = float(threshold) / curv.feature_size**2
    test = dkr - t * vec.dot(w, w) * ndotv
    cg = surface.corner_group
    c_test, c_ndv = test[cg], ndotv[cg]
    # quick reject: faces with no corner passing both tests
    cand = np.flatnonzero(((c_test > 0) & (c_ndv > 0)).any(axis=1))
    segs = zero_segments(mesh, surface, kr[cg], cand, face_key=None)
    if len(segs) == 0:
        return segs
    lo = np.zeros(len(segs))
    hi = np.ones(len(segs))
    for field in (c_test, c_ndv):  # keep the part of each segment where both are positive
        a = segs.interpolate(field)
        a0, a1 = a[:, 0], a[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            z = a0 / (a0 - a1)
        lo = np.where((a0 <= 0) & (a1 > 0), np.maximum(lo, z), lo)
        hi = np.where((a0 > 0) & (a1 <= 0), np.minimum(hi, z), hi)
        dead = (a0 <= 0) & (a1 <= 0)
        hi = np.where(dead, -1.0, hi)
    return _clip_segments(segs, lo, hi)


def _clip_segments(segs: IsoSegments, lo: np.ndarray, hi: np.ndarray) -> IsoSegments:
    """Keep the part ``lo..hi`` of each segment (parameter along it); cut ends become free."""
    keep = hi > lo
    segs, lo, hi = segs.select(keep), lo[keep], hi[keep]
    w = segs.world
    d = w[:, 1] - w[:, 0]
    world = np.stack(
        [
            np.where((lo > 0)[:, None], w[:, 0] + lo[:, None] * d, w[:, 0]),
            np.where((hi < 1)[:, None], w[:, 0] + hi[:, None] * d, w[:, 1]),
        ],
        axis=1,
    )
    node = segs.node.copy()
    node[lo > 0, 0] = -1
    node[hi < 1, 1] = -1
    return IsoSegments(world, segs.face, segs.edge, segs.lam, segs.corner, node)


def terminator_segments(
    mesh: Mesh, camera: Camera, surface: Surface, light: np.ndarray, levels: Sequence[float], hidden: bool = False
) -> IsoSegments:
    """Segments of ``n . L = t`` for each level ``t`` in ``levels``, ``light`` (3,) the world
    direction towards the light; normals turned towards the viewer per face (two-sided, as the
    tones), faces that can never be seen left out (with ``hidden`` they are kept, with their
    outward normals: the terminator round the back of a solid)."""
    L = vec.unit(np.asarray(light, dtype=np.float64).reshape(3))
    front = front_facing(mesh, camera)
    never = _never_visible(mesh, camera, front)
    side = np.where(front | never, 1.0, -1.0)
    faces = np.arange(mesh.n_faces) if hidden else np.flatnonzero(~never)
    corner = (surface.normals @ L)[surface.corner_group] * side[:, None]
    cmin, cmax = corner.min(axis=1), corner.max(axis=1)
    key = front.astype(np.int64)
    parts = []
    n_nodes = len(mesh.edges) + 3 * mesh.n_faces
    for i, t in enumerate(levels):
        sel = faces[(cmin[faces] < t) & (cmax[faces] >= t)]
        s = zero_segments(mesh, surface, corner - float(t), sel, face_key=key)
        # each level has its own node ids
        parts.append(
            IsoSegments(s.world, s.face, s.edge, s.lam, s.corner, np.where(s.node >= 0, s.node + i * n_nodes, -1))
        )
    return IsoSegments.concatenate(parts)


def _never_visible(mesh: Mesh, camera: Camera, front: np.ndarray) -> np.ndarray:
    """(F,) bool: faces never seen from ``camera`` (:func:`lineart.lines.edges.never_visible`)."""
    from lineart.lines.edges import never_visible

    return never_visible(mesh, camera, front)


__all__ = [
    "SUGGESTIVE_THRESHOLD",
    "IsoSegments",
    "zero_segments",
    "contour_segments",
    "sharp_contour_segments",
    "radial_curvature",
    "suggestive_segments",
    "terminator_segments",
]
