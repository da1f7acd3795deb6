"""Lines of the smooth surface a mesh stands for: smooth contours, suggestive contours and the
light terminator, each with a visibility of its own.

**Interpolated normals.** Normals are interpolated per *smooth vertex*: the corners around a mesh
vertex are grouped through the edges across which the surface is smooth (manifold, consistently
wound, face normals less than ``smooth_deg`` apart, default :data:`SMOOTH_DEG` degrees) and each
group gets the mean of its faces' normals weighted by the corner angles (Thuermer & Wuethrich
1998: independent of how the surface is triangulated; on the shared meshes it matched the
per-pixel reference better than area or Max's weights). A sharp edge splits its vertices,
so nothing is interpolated across a crease and the mesh's own silhouette edges stay exact there.

**Curves.** Each curve is the zero set of a per-corner scalar field interpolated linearly over
each face: one segment per face where the field changes sign, between two face edges. A crossing
point is computed per edge in its canonical direction (from the lower vertex id), so the two faces
of a smooth edge end their segments at the very same point, and that point's node id is the edge
id: :func:`lineart.chains.join` chains them exactly.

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
   (2 for contours, 1 for the other curves) and hits within :data:`GRAZE_FOOTPRINTS` pixel
   footprints of the point; a piece is hidden when the hidden sub-segments make at least half
   its image length (with ``max_qi`` the piece's QI is the length-weighted median).
   The sharp contour lies on mesh edges: its rays ignore only the faces around the edge's first
   face (:data:`SHARP_RING`), and its visible pieces pass the per-pixel test of
   :func:`lineart.visibility.perceptible` like mesh lines (a fold of a toe whose back sheet is
   buried shows no line).
4. *The mesh's outline where the smooth one is not.* On a coarse mesh the smooth surface's
   contour can lie behind the mesh (a thin fin whose ridge normals all face the viewer) or end
   before the mesh's outline does (past a cusp). The visible mesh silhouettes the smooth
   contours replace are kept where no visible smooth contour comes within
   :data:`FILL_COVER_PX` (the per-pixel reference's tolerance), in runs of at least
   :data:`FILL_MIN_PX` that are not mere overshoots of a contour's end nor double a longer
   one, and a smooth contour
   running alongside such a kept piece yields to it (no doubled lines).
5. *One outline.* Free ends of the outline facing each other across a hand-over gap (at most
   :data:`BRIDGE_PX`) are bridged, and runs shorter than :data:`TICK_PX` that end freely or
   touch nothing (ticks at junctions, specks of scanned surfaces) are dropped.

Silhouettes that are also creases (or material lines) keep that role: they are drawn in the
crease layer except where the sharp contour runs along them (drawn once, as contour).

The per-pixel test is not applied to the curves inside faces: suggestive contours and
terminators are not image discontinuities at all, and a smooth contour lies up to a pixel inside
the mesh's own outline, between pixel pairs the per-pixel test may see as continuous surface (the
kept mesh outlines of step 4 have passed it already).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from lineart.core.camera import Camera
from lineart.core.paths import Paths
from lineart.lines.chains import join, merge_collinear
from lineart.lines.edges import DRAWN_TYPES, OCCLUDING_TYPES, EdgeType, front_facing, primary_layer
from lineart.core.errors import OptionError
from lineart.mesh.model import Mesh

if TYPE_CHECKING:
    from lineart.lines.visibility import Candidates, Occluder, Strokes

#: Edges whose face normals are less than this far apart (degrees) are smooth: normals are
#: interpolated across them. Drawings use this or their crease angle, whichever is smaller (40
#: degrees keeps the 45-degree chamfers of CAD parts sharp and still joins coarse organic meshes).
SMOOTH_DEG = 40.0
#: Face rings around a curve point whose hits are ignored (contours graze their neighbourhood).
CONTOUR_RING = 2
#: The sharp contour lies on mesh edges: only hits on faces sharing a vertex with the edge's first
#: face (its second face and the faces around its ends) are ignored.
SHARP_RING = 1
SURFACE_RING = 1
#: Hits this many pixel footprints (or less) in front of a curve point are ignored.
GRAZE_FOOTPRINTS = 2.0
#: Runs of one cusp sign shorter than this (pixels) along a contour take their neighbours' sign.
CUSP_RUN_PX = 1.0
#: rtsc's suggestive-contour threshold ``t`` (dimensionless: ``D_w kappa_r tan(theta)`` in units of
#: ``1 / L^2``, ``L`` the median edge length), rtsc's default.
SUGGESTIVE_THRESHOLD = 0.01
#: Visible suggestive-contour chains shorter than this (pixels) are dropped.
SUGGESTIVE_MIN_PX = 6.0

#: Curve kinds: layer names in draw order after the mesh layers.
KINDS = ("contour", "terminator", "suggestive")
CONTOUR, TERMINATOR, SUGGESTIVE = 0, 1, 2


# ---------------------------------------------------------------------------------- surface
@dataclass(frozen=True)
class Surface:
    """The smooth surface of a mesh (view-independent).

    * ``corner_group`` (F, 3) int64: the smooth vertex of each face corner;
    * ``group_vertex`` (G,) int64: its mesh vertex; ``normals`` (G, 3) unit interpolated normals
      (corner-angle weights);
    * ``edge_smooth`` (E,) bool: normals are interpolated across the edge;
    * ``smooth_deg`` the threshold used, degrees.
    """

    corner_group: np.ndarray
    group_vertex: np.ndarray
    normals: np.ndarray
    edge_smooth: np.ndarray
    smooth_deg: float

    @property
    def corner_normals(self) -> np.ndarray:
        """(F, 3, 3) unit normal of every face corner."""
        return self.normals[self.corner_group]


_CACHE: dict[tuple[int, str], tuple[Any, Any]] = {}


def _cached(mesh: Mesh, key: str, build):
    """Per-mesh cache of view-independent data (dropped when the mesh is)."""
    k = (id(mesh), key)
    hit = _CACHE.get(k)
    if hit is not None and hit[0]() is mesh:
        return hit[1]
    value = build()
    ref = weakref.ref(mesh, lambda _r, k=k: _CACHE.pop(k, None))
    _CACHE[k] = (ref, value)
    return value


def smooth_surface(mesh: Mesh, smooth_deg: float = SMOOTH_DEG) -> Surface:
    """Corner groups and interpolated normals of ``mesh`` (see the module docstring); cached."""
    if not (0.0 <= float(smooth_deg) <= 180.0):
        raise OptionError(f"smoothing angle must be between 0 and 180 degrees, got {smooth_deg}")
    return _cached(mesh, f"surface:{float(smooth_deg)!r}", lambda: _build_surface(mesh, float(smooth_deg)))


def _build_surface(mesh: Mesh, smooth_deg: float) -> Surface:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    F = mesh.faces
    nf = len(F)
    pairs = mesh.edge_pairs
    # pairs.cos is between consistently oriented normals; smooth needs a consistent winding too
    smooth = (pairs.f1 >= 0) & pairs.consistent & (pairs.cos > math.cos(math.radians(smooth_deg)))
    e = np.flatnonzero(smooth)
    ends = mesh.edges[e]
    f0, f1 = pairs.f0[e], pairs.f1[e]
    links = []
    for k in range(2):  # both end vertices: their corners in the two faces are one smooth vertex
        v = ends[:, k:k + 1]
        c0 = 3 * f0 + np.argmax(F[f0] == v, axis=1)
        c1 = 3 * f1 + np.argmax(F[f1] == v, axis=1)
        links.append((c0, c1))
    i = np.concatenate([a for a, _ in links])
    j = np.concatenate([b for _, b in links])
    graph = coo_matrix((np.ones(len(i), dtype=np.int8), (i, j)), shape=(3 * nf, 3 * nf))
    n_groups, label = connected_components(graph, directed=False)
    label = label.astype(np.int64)
    group_vertex = np.zeros(n_groups, dtype=np.int64)
    group_vertex[label] = F.reshape(-1)
    weighted = _corner_weighted_normals(mesh, NORMAL_WEIGHTS).reshape(-1, 3)
    acc = np.stack([np.bincount(label, weights=weighted[:, k], minlength=n_groups) for k in range(3)], axis=1)
    length = _norm(acc)
    # a group of zero total area (cannot happen after cleaning) keeps its first face's normal
    first = np.zeros(n_groups, dtype=np.int64)
    first[label[::-1]] = np.arange(3 * nf)[::-1] // 3
    normals = np.where((length > 0)[:, None], acc / np.where(length > 0, length, 1.0)[:, None],
                       mesh.face_normals[first])
    return Surface(_ro(label.reshape(nf, 3)), _ro(group_vertex), _ro(normals), _ro(smooth), smooth_deg)


#: Weights of the interpolated normals (see :func:`_corner_weighted_normals`).
NORMAL_WEIGHTS = "angle"


def _corner_weighted_normals(mesh: Mesh, how: str) -> np.ndarray:
    """(F, 3, 3) weighted normal contribution of every face corner: ``"area"`` (face area),
    ``"angle"`` (corner angle) or ``"max"`` (Max 1999: ``a x b / (|a|^2 |b|^2)`` with ``a``, ``b``
    the corner's edges, exact for vertices on a sphere)."""
    p = mesh.vertices[mesh.faces]
    a = np.roll(p, -1, axis=1) - p
    b = np.roll(p, -2, axis=1) - p
    n = mesh.face_normals[:, None, :]
    if how == "area":
        return np.broadcast_to(n * mesh.face_areas[:, None, None], p.shape).copy()
    if how == "angle":
        ang = np.arctan2(_norm(_cross(a, b)), _dot(a, b))
        return n * ang[..., None]
    den = _dot(a, a) * _dot(b, b)
    return _cross(a, b) / np.where(den > 0, den, 1.0)[..., None]


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot products of 3-vectors along the last axis (broadcasting)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of 3-vectors along the last axis (broadcasting; faster than np.cross)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _norm(a: np.ndarray) -> np.ndarray:
    return np.sqrt(_dot(a, a))


def _unit(a: np.ndarray) -> np.ndarray:
    n = _norm(a)[..., None]
    return a / np.where(n > 0, n, 1.0)


# ---------------------------------------------------------------------------------- curvature
@dataclass(frozen=True)
class Curvature:
    """Second fundamental form per smooth vertex: ``ii`` (G, 3) = ``(k_uu, k_uv, k_vv)`` in the
    tangent frame ``u``, ``v`` (G, 3) unit (``u x v`` = the normal), world units^-1, positive where
    the surface bends away from its normal (a sphere with outward normals has ``1 / R``);
    ``corner_area`` (F, 3) Voronoi corner areas; ``feature_size`` the median edge length."""

    u: np.ndarray
    v: np.ndarray
    ii: np.ndarray
    corner_area: np.ndarray
    feature_size: float


def curvature(mesh: Mesh, surface: Surface) -> Curvature:
    """Per-vertex curvature tensors (Rusinkiewicz 2004), vectorized; cached per mesh."""
    return _cached(mesh, f"curvature:{surface.smooth_deg!r}", lambda: _build_curvature(mesh, surface))


def _corner_areas(e: np.ndarray) -> np.ndarray:
    """(F, 3) mixed Voronoi corner areas (Meyer et al. 2003) from edges ``e`` (F, 3, 3), edge ``j``
    opposite corner ``j``."""
    l2 = _dot(e, e)
    area = 0.5 * _norm(_cross(e[:, 0], e[:, 1]))
    ew = l2 * (l2.sum(axis=1, keepdims=True) - 2.0 * l2)  # l2[j] * (l2[j+1] + l2[j+2] - l2[j])
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = 0.5 * area / ew.sum(axis=1)
        ca = scale[:, None] * (np.roll(ew, -1, axis=1) + np.roll(ew, -2, axis=1))
        for j in range(3):  # an obtuse corner j takes half the area, its neighbours the rest
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            ob = ew[:, j] <= 0
            c1 = -0.25 * l2[:, j2] * area / _dot(e[:, j], e[:, j2])
            c2 = -0.25 * l2[:, j1] * area / _dot(e[:, j], e[:, j1])
            obt = np.zeros_like(ca)
            obt[:, j1], obt[:, j2] = c1, c2
            obt[:, j] = area - c1 - c2
            ca = np.where(ob[:, None], obt, ca)
    return np.where(np.isfinite(ca), ca, (area / 3.0)[:, None])


def _build_curvature(mesh: Mesh, surf: Surface) -> Curvature:
    F = mesh.faces
    p = mesh.vertices[F]
    cn = surf.corner_normals
    # edge j is opposite corner j (p[j+2] - p[j+1]); dn the matching difference of corner normals
    e = np.roll(p, -2, axis=1) - np.roll(p, -1, axis=1)
    dn = np.roll(cn, -2, axis=1) - np.roll(cn, -1, axis=1)
    t = _unit(e[:, 0])
    nf = _unit(_cross(e[:, 0], e[:, 1]))
    b = _cross(nf, t)
    eu, ev = _dot(e, t[:, None]), _dot(e, b[:, None])
    nu, nv = _dot(dn, t[:, None]), _dot(dn, b[:, None])
    # least squares per face: II (eu, ev) = (nu, nv) on the three edges; the normal equations
    # [[A, B, 0], [B, A + C, B], [0, B, C]] x = m have det (A + C)(AC - B^2)
    A, B, C = (eu * eu).sum(1), (eu * ev).sum(1), (ev * ev).sum(1)
    m0, m1, m2 = (nu * eu).sum(1), (nu * ev + nv * eu).sum(1), (nv * ev).sum(1)
    det = (A + C) * (A * C - B * B)
    ok = np.abs(det) > 1e-12 * (A + C) ** 3
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    ku = ((( A + C) * C - B * B) * m0 - B * C * m1 + B * B * m2) * inv
    kuv = (-B * C * m0 + A * C * m1 - A * B * m2) * inv
    kv = (B * B * m0 - A * B * m1 + (A * (A + C) - B * B) * m2) * inv
    # tangent frame per smooth vertex
    n = surf.normals
    axis = np.eye(3)[np.argmin(np.abs(n), axis=1)]
    u = _unit(_cross(n, axis))
    v = _cross(n, u)
    # each face's tensor in the frame of each of its corners, rotated into the face's plane
    cg = surf.corner_group
    gu, gv, gn = u[cg], v[cg], n[cg]  # (F, 3, 3)
    fn, ft, fb = nf[:, None, :], t[:, None, :], b[:, None, :]
    ndot = _dot(gn, fn)
    perp = fn - ndot[..., None] * gn
    flip = 1.0 + ndot <= 1e-12
    dperp = (gn + fn) / np.where(flip, 1.0, 1.0 + ndot)[..., None]
    ru = np.where(flip[..., None], -gu, gu - dperp * _dot(perp, gu)[..., None])
    rv = np.where(flip[..., None], -gv, gv - dperp * _dot(perp, gv)[..., None])
    u1, v1, u2, v2 = _dot(ru, ft), _dot(ru, fb), _dot(rv, ft), _dot(rv, fb)
    a, c, d = ku[:, None], kuv[:, None], kv[:, None]
    k_uu = a * u1 * u1 + c * (2 * u1 * v1) + d * v1 * v1
    k_uv = a * u1 * u2 + c * (u1 * v2 + u2 * v1) + d * v1 * v2
    k_vv = a * u2 * u2 + c * (2 * u2 * v2) + d * v2 * v2
    ca = _corner_areas(e)
    g, w = cg.reshape(-1), ca.reshape(-1)
    ng = len(n)
    tot = np.bincount(g, weights=w, minlength=ng)
    tot = np.where(tot > 0, tot, 1.0)
    ii = np.stack([np.bincount(g, weights=w * k.reshape(-1), minlength=ng) / tot for k in (k_uu, k_uv, k_vv)], axis=1)
    lengths = _norm(mesh.vertices[mesh.edges[:, 1]] - mesh.vertices[mesh.edges[:, 0]])
    fs = float(np.median(lengths)) if len(lengths) else 1.0
    return Curvature(_ro(u), _ro(v), _ro(ii), _ro(ca), fs if fs > 0 else 1.0)


# ---------------------------------------------------------------------------------- zero sets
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
        return IsoSegments(self.world[mask], self.face[mask], self.edge[mask], self.lam[mask],
                           self.corner[mask], self.node[mask])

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
            return IsoSegments(np.zeros((0, 2, 3)), np.zeros(0, np.int64), np.zeros((0, 2), np.int64),
                               np.zeros((0, 2)), np.zeros((0, 2, 2), np.int64), np.zeros((0, 2), np.int64))
        return IsoSegments(*(np.concatenate([getattr(p, f) for p in parts]) for f in fields))


_SLOTS = ((0, 1), (1, 2), (2, 0))  # face edge slot k joins corners (j, k') as mesh.face_edges


def zero_segments(mesh: Mesh, surface: Surface, values: np.ndarray, faces: np.ndarray | None = None,
                  face_key: np.ndarray | None = None) -> IsoSegments:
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
    return _unit(np.asarray(camera.view_vectors(points), dtype=np.float64))


def contour_segments(mesh: Mesh, camera: Camera, surface: Surface) -> tuple[IsoSegments, np.ndarray]:
    """Smooth-contour segments and their cusp sign (K,) int8: +1 where the surface lies on the
    far side of the contour image from the projected normal (positive radial curvature: the
    visible branches), -1 on the locally hidden branches, 0 where undecided (degenerate)."""
    n = surface.normals
    pv = mesh.vertices[surface.group_vertex]
    if camera.perspective:
        g = _dot(n, pv - camera.eye)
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
    world = np.where((lam == 1.0)[..., None], p_hi[:, None, :],
                     p_lo[:, None, :] + lam[..., None] * (p_hi - p_lo)[:, None, :])
    ee = np.repeat(e[row][:, None], 2, axis=1)
    corner = np.repeat(np.stack([ca_lo[row], ca_hi[row]], axis=1)[:, None, :], 2, axis=1)
    # convex when the far corner of the second face lies behind the first face's plane
    f1 = pairs.f1[e[row]]
    far = V[F[f1]].sum(axis=1) - p_lo - p_hi
    convex = _dot(mesh.face_normals[fa[row]], far - p_lo) < 0
    segs = IsoSegments(world, fa[row], ee, lam, corner, node)
    return segs, np.where(convex, 1, -1).astype(np.int8)


def _cusp_sign(mesh: Mesh, camera: Camera, surface: Surface, segs: IsoSegments,
               corner_g: np.ndarray) -> np.ndarray:
    if len(segs) == 0:
        return np.zeros(0, np.int8)
    q0, q1 = segs.world[:, 0], segs.world[:, 1]
    # orient each segment so that the front-facing side (g < 0) lies on its left about the face normal
    tri = mesh.vertices[mesh.faces[segs.face]]
    k = np.arange(len(segs))
    front = tri[k, np.argmin(corner_g[segs.face], axis=1)]
    nf = mesh.face_normals[segs.face]
    left = _dot(_cross(q1 - q0, front - q0), nf) > 0
    direction = np.where(left, 1.0, -1.0)
    normal = _unit(segs.interpolate(surface.corner_normals).mean(axis=1))
    mid = 0.5 * (q0 + q1)
    px, depth = camera.project(np.concatenate([q0, q1, mid, mid + normal * np.asarray(
        camera.footprint(np.abs(camera.camera_coords(mid)[:, 2])))[:, None]]))
    m = len(segs)
    t_img = (px[m:2 * m] - px[:m]) * direction[:, None]
    n_img = px[3 * m:] - px[2 * m:3 * m]
    c = t_img[:, 0] * n_img[:, 1] - t_img[:, 1] * n_img[:, 0]
    scale = np.linalg.norm(t_img, axis=1) * np.linalg.norm(n_img, axis=1)
    sign = np.where(c > 1e-9 * scale, 1, np.where(c < -1e-9 * scale, -1, 0)).astype(np.int8)
    ok = np.isfinite(c) & (depth[:m] > 0) & (depth[m:2 * m] > 0)
    return np.where(ok, sign, 0).astype(np.int8)


def radial_curvature(mesh: Mesh, camera: Camera, surface: Surface,
                     curv: Curvature) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per smooth vertex: ``kappa_r sin^2(theta)`` (G,) (world^-1), ``n . v`` (G,) with ``v`` the
    unit direction towards the viewer, and the projected view vector ``w`` (G, 3) (length
    ``sin(theta)``)."""
    n = surface.normals
    vhat = _view_unit(camera, mesh.vertices[surface.group_vertex])
    ndotv = _dot(n, vhat)
    w = vhat - ndotv[:, None] * n
    wu, wv = _dot(w, curv.u), _dot(w, curv.v)
    ii = curv.ii
    kr = ii[:, 0] * wu * wu + 2.0 * ii[:, 1] * wu * wv + ii[:, 2] * wv * wv
    return kr, ndotv, w


def _vertex_gradient(mesh: Mesh, surface: Surface, curv: Curvature, values: np.ndarray) -> np.ndarray:
    """(G, 3) gradient of the per-group field ``values`` (G,): the per-face gradients of its linear
    interpolation, averaged with corner areas and projected into each tangent plane."""
    F = mesh.faces
    p = mesh.vertices[F]
    e = np.stack([p[:, 2] - p[:, 1], p[:, 0] - p[:, 2], p[:, 1] - p[:, 0]], axis=1)
    cross = _cross(e[:, 0], e[:, 1])
    area2 = _norm(cross)
    nf = cross / np.where(area2 > 0, area2, 1.0)[:, None]
    a = values[surface.corner_group]  # (F, 3)
    grad = np.einsum("fj,fjk->fk", a, _cross(nf[:, None, :], e)) / np.where(area2 > 0, area2, 1.0)[:, None]
    g = surface.corner_group.reshape(-1)
    w = curv.corner_area.reshape(-1)
    ng = len(surface.normals)
    tot = np.bincount(g, weights=w, minlength=ng)
    tot = np.where(tot > 0, tot, 1.0)
    gf = np.repeat(grad, 3, axis=0)
    out = np.stack([np.bincount(g, weights=w * gf[:, k], minlength=ng) / tot for k in range(3)], axis=1)
    n = surface.normals
    return out - _dot(out, n)[:, None] * n


def suggestive_segments(mesh: Mesh, camera: Camera, surface: Surface,
                        threshold: float = SUGGESTIVE_THRESHOLD) -> IsoSegments:
    """Suggestive-contour segments (see the module docstring), clipped to where
    ``D_w kappa_r tan(theta) > threshold / L^2`` and the surface faces the viewer. On open
    components the side facing the viewer counts as the front."""
    curv = curvature(mesh, surface)
    kr, ndotv, w = radial_curvature(mesh, camera, surface, curv)
    dkr = _dot(_vertex_gradient(mesh, surface, curv, kr), w)  # sin^3(theta) D_w kappa_r at zeros
    # open surfaces are two-sided: turn the normal towards the viewer (flips kr and its derivative)
    gface = np.zeros(len(surface.normals), dtype=np.int64)
    gface[surface.corner_group.reshape(-1)] = np.repeat(np.arange(mesh.n_faces), 3)
    open_g = ~mesh.face_closed[gface]
    sigma = np.where(open_g & (ndotv < 0), -1.0, 1.0)
    kr, dkr, ndotv = kr * sigma, dkr * sigma, ndotv * sigma
    t = float(threshold) / curv.feature_size ** 2
    test = dkr - t * _dot(w, w) * ndotv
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
    world = np.stack([np.where((lo > 0)[:, None], w[:, 0] + lo[:, None] * d, w[:, 0]),
                      np.where((hi < 1)[:, None], w[:, 0] + hi[:, None] * d, w[:, 1])], axis=1)
    node = segs.node.copy()
    node[lo > 0, 0] = -1
    node[hi < 1, 1] = -1
    return IsoSegments(world, segs.face, segs.edge, segs.lam, segs.corner, node)


def terminator_segments(mesh: Mesh, camera: Camera, surface: Surface, light: np.ndarray,
                        levels: Sequence[float], hidden: bool = False) -> IsoSegments:
    """Segments of ``n . L = t`` for each level ``t`` in ``levels``, ``light`` (3,) the world
    direction towards the light; normals turned towards the viewer per face (two-sided, as the
    tones), faces that can never be seen left out (with ``hidden`` they are kept, with their
    outward normals: the terminator round the back of a solid)."""
    L = _unit(np.asarray(light, dtype=np.float64).reshape(3))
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
        parts.append(IsoSegments(s.world, s.face, s.edge, s.lam, s.corner,
                                 np.where(s.node >= 0, s.node + i * n_nodes, -1)))
    return IsoSegments.concatenate(parts)


def _never_visible(mesh: Mesh, camera: Camera, front: np.ndarray) -> np.ndarray:
    """(F,) bool: faces never seen from ``camera`` (:func:`lineart.edges.never_visible`)."""
    from lineart.lines.edges import never_visible

    return never_visible(mesh, camera, front)


# ---------------------------------------------------------------------------------- visibility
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


def _curve_qi(mesh: Mesh, occluder: Occluder, camera: Camera, points: np.ndarray, faces: np.ndarray,
              ring: np.ndarray, max_qi: int, rounds: int = 64) -> np.ndarray:
    """QI of curve ``points`` (N, 3) lying on ``faces`` (N,): hits on faces within ``ring`` (N,)
    rings of the point's face, or within :data:`GRAZE_FOOTPRINTS` pixel footprints in front of it,
    are ignored; the rest count as in :func:`lineart.visibility.count_sheets`. ``max_qi == 0``:
    0 or 1."""
    from lineart.lines.visibility import count_sheets

    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    origins, dirs, dist = camera.rays_to(points)
    foot = np.asarray(camera.footprint(np.abs(dist)), dtype=np.float64)

    def ignored(idx: np.ndarray, face: np.ndarray, t_hit: np.ndarray) -> np.ndarray:
        near = np.zeros(len(idx), dtype=bool)
        for r in np.unique(ring[idx]).tolist():
            s = ring[idx] == r
            near[s] = _near_faces(mesh, faces[idx[s]], face[s], int(r))
        return near

    tmax = dist - (1e-6 * mesh.scale + GRAZE_FOOTPRINTS * foot)
    return count_sheets(mesh, occluder, origins, dirs, tmax, max_qi, ignored, rounds)


def _clip(camera: Camera, world: np.ndarray, near: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clip segments ``world`` (K, 2, 3) to the near plane and the image rectangle (see
    :func:`lineart.visibility.clip_to_view`)."""
    from lineart.lines.visibility import clip_to_view

    return clip_to_view(camera, world, near)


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


def _pair_nodes(nodes: np.ndarray, breaks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs of segments joined through an end node shared by exactly two ends, neither of them a
    break: ``(a (P,), b (P,))`` segment indices. ``nodes`` (S, 2) (-1: free), ``breaks`` (S, 2)."""
    slot_node = nodes.reshape(-1)
    ok = (slot_node >= 0) & ~breaks.reshape(-1)
    slots = np.flatnonzero(ok)
    order = slots[np.argsort(slot_node[slots], kind="stable")]
    sn = slot_node[order]
    start = np.ones(len(sn), dtype=bool)
    start[1:] = sn[1:] != sn[:-1]
    first = np.flatnonzero(start)
    count = np.diff(np.append(first, len(sn)))
    two = first[count == 2]
    return order[two] >> 1, order[two + 1] >> 1


def _components(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if n == 0:
        return np.zeros(0, np.int64)
    graph = coo_matrix((np.ones(len(a), dtype=np.int8), (a, b)), shape=(n, n))
    return connected_components(graph, directed=False)[1].astype(np.int64)


def _smooth_signs(sign: np.ndarray, nodes: np.ndarray, length_px: np.ndarray, min_px: float) -> np.ndarray:
    """Cusp signs with noise removed: undecided segments (0) and runs of one sign shorter than
    ``min_px`` (linked through shared nodes) take the sign of their longer neighbouring run."""
    sign = sign.astype(np.int64).copy()
    n = len(sign)
    if n == 0:
        return sign
    a, b = _pair_nodes(nodes, np.zeros_like(nodes, dtype=bool))
    for _ in range(3):
        same = sign[a] == sign[b]
        run = _components(n, a[same], b[same])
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


def resolve_curves(mesh: Mesh, camera: Camera, occluder: Occluder, segs: IsoSegments, *,
                   ring: int | np.ndarray, splitters: np.ndarray, splitter_self: np.ndarray | None = None,
                   sign: np.ndarray | None = None, max_qi: int = 0, hidden: bool = False,
                   node_base: int = 0, clipped: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> CurvePieces:
    """Visibility of curve segments (see the module docstring, "Visibility").

    ``splitters`` (M, 2, 2) pixel segments of the occluding lines; ``splitter_self`` (K,) the row
    of each segment among them (-1: none); ``sign`` (K,) cusp signs of contour segments (None for
    other curves: no cusps, no locally hidden branches); ``max_qi`` as for
    :func:`lineart.visibility.resolve`; ``hidden``: also return hidden pieces; ``node_base``: the
    first output node id (ids of other strokes lie below); ``clipped``: ``_clip`` of ``segs`` if
    the caller has it already. Returns visible (and hidden) sub-segments."""
    keep, lo, hi = _clip(camera, segs.world, mesh.near_depth) if clipped is None else clipped
    if len(keep) == 0:
        return CurvePieces(np.zeros((0, 2, 3)), np.zeros((0, 2, 2)), np.zeros(0, np.int64),
                           np.zeros(0, np.int16), np.zeros((0, 2), np.int64), np.zeros(0, np.int64))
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
        a, b = _pair_nodes(nodes, np.zeros((k, 2), dtype=bool))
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
    sub_nodes = np.stack([np.where(pos > 0, n_id + cut_start[owner] + pos - 1, nodes[owner, 0]),
                          np.where(pos < cuts[owner], n_id + cut_start[owner] + pos, nodes[owner, 1])], axis=1)
    sub_break = np.stack([(pos > 0) | cusp_slot[owner, 0], (pos < cuts[owner]) | cusp_slot[owner, 1]], axis=1)
    # perspective-correct 3D parameters of the image cut points
    from lineart.lines.visibility import _lam_from_image

    z = camera.camera_coords(np.concatenate([wa, wb]))[:, 2] if k else np.zeros(0)
    za, zb = z[:k], z[k:]
    l0 = _lam_from_image(t0, za[owner], zb[owner], camera.perspective)
    l1 = _lam_from_image(t1, za[owner], zb[owner], camera.perspective)
    dd = wb[owner] - wa[owner]
    sw = np.stack([wa[owner] + l0[:, None] * dd, wa[owner] + l1[:, None] * dd], axis=1)
    spx = px[owner, 0][:, None, :] + np.stack([t0, t1], axis=1)[:, :, None] * (px[owner, 1] - px[owner, 0])[:, None, :]
    s_len = length[owner] * (t1 - t0)
    # pieces: sub-segments joined through shared nodes that are not cuts or cusps
    a, b = _pair_nodes(sub_nodes, sub_break)
    piece = _components(len(owner), a, b)
    s_local = local[owner]
    # rays for every sub-segment that may be visible (and for all with counted QI)
    ask = ~s_local if max_qi == 0 else np.ones(len(owner), dtype=bool)
    qi_sub = np.zeros(len(owner), dtype=np.int64)
    i_ask = np.flatnonzero(ask)
    if len(i_ask):
        mid = 0.5 * (sw[i_ask, 0] + sw[i_ask, 1])
        qi_sub[i_ask] = _curve_qi(mesh, occluder, camera, mid, face[owner[i_ask]],
                                  ring_k[owner[i_ask]], max_qi)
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
    return _collapse_short(CurvePieces(sw[out], spx[out], face[owner][out], q[out].astype(np.int16), on[out],
                                       keep[owner][out]))


#: Pieces shorter than this (pixels) are collapsed into a point: their two end nodes become one.
#: Exact zeros of a field at mesh vertices leave such slivers, and near-duplicate points would
#: confuse :func:`lineart.chains.merge_collinear`.
MIN_PIECE_PX = 1e-5


def _collapse_short(p: CurvePieces, min_px: float = MIN_PIECE_PX) -> CurvePieces:
    """Drop pieces shorter than ``min_px`` and give their two end nodes one id (the smaller)."""
    short = np.linalg.norm(p.px[:, 1] - p.px[:, 0], axis=1) < min_px
    if not short.any():
        return p
    ids, inv = np.unique(p.nodes.reshape(-1), return_inverse=True)
    inv = inv.reshape(-1, 2)
    lab = _components(len(ids), inv[short, 0], inv[short, 1])
    # every class of merged nodes is named by its smallest id
    name = np.full(int(lab.max()) + 1, np.iinfo(np.int64).max, dtype=np.int64)
    np.minimum.at(name, lab, ids)
    nodes = name[lab][inv]
    keep = ~short
    return CurvePieces(p.world[keep], p.px[keep], p.face[keep], p.qi[keep], nodes[keep], p.seg[keep])


# ---------------------------------------------------------------------------------- drawing
def _splitters(camera: Camera, cands: Candidates, replaced: np.ndarray, near: float) -> np.ndarray:
    """(M, 2, 2) images of the occluding mesh lines (borders, non-manifold edges, silhouettes not
    replaced by smooth contours, intersection curves), near-clipped."""
    occ = ((cands.types & int(OCCLUDING_TYPES | EdgeType.INTERSECTION)) != 0) & ~replaced
    w = cands.world[occ]
    if len(w) == 0:
        return np.zeros((0, 2, 2))
    keep, lo, hi = _clip(camera, w, near)
    w = w[keep]
    d = w[:, 1] - w[:, 0]
    a = camera.project(w[:, 0] + lo[:, None] * d)[0]
    b = camera.project(w[:, 0] + hi[:, None] * d)[0]
    return np.stack([a, b], axis=1)


def _next_id(strokes: Strokes, at_least: int) -> int:
    """The first node id above every node of ``strokes`` and not below ``at_least``."""
    return max(int(at_least), int(strokes.nodes.max()) + 1 if len(strokes) else 0)


def _pieces_to_strokes(p: CurvePieces, types: int, layer: int) -> Strokes:
    from lineart.lines.visibility import Strokes

    n = len(p)
    return Strokes(source=np.full(n, -1, dtype=np.int64), edge=np.full(n, -1, dtype=np.int64),
                   types=np.full(n, types, dtype=np.uint8), layer=np.full(n, layer, dtype=np.int8),
                   lam=np.tile(np.array([[0.0, 1.0]]), (n, 1)), world=p.world, px=p.px,
                   qi=p.qi.astype(np.int16), nodes=p.nodes)


def _paths(p: CurvePieces, min_px: float = 0.0, hidden_qi: int | bool = False) -> Paths:
    """Visible pieces chained into polylines; chains shorter than ``min_px`` (pixels) dropped.
    ``hidden_qi``: the hidden pieces instead (True: all; N: those behind at most N surfaces)."""
    if hidden_qi is False:
        vis = p.qi == 0
    else:
        vis = (p.qi >= 1) & (True if hidden_qi is True else p.qi <= int(hidden_qi))
    paths = join(p.nodes[vis], p.px[vis])
    if min_px > 0 and len(paths):
        keep = path_lengths(paths) >= min_px
        if not keep.all():
            paths = _select_paths(paths, keep)
    return merge_collinear(paths)


def path_lengths(paths: Paths) -> np.ndarray:
    """(n,) length of every path in pixels (closed paths include their closing segment)."""
    v = paths.vertices
    counts = np.diff(paths.offsets)
    owner = np.repeat(np.arange(len(paths)), counts)
    last = paths.offsets[1:] - 1
    nxt = np.arange(len(v)) + 1
    nxt[last] = paths.offsets[:-1]  # the closing segment of each path (dropped when open)
    seg = np.linalg.norm(v[nxt] - v, axis=1)
    seg[last[~paths.closed]] = 0.0
    return np.bincount(owner, weights=seg, minlength=len(paths))


def _select_paths(paths: Paths, keep: np.ndarray) -> Paths:
    counts = np.diff(paths.offsets)
    owner = np.repeat(np.arange(len(paths)), counts)
    offsets = np.concatenate([[0], np.cumsum(counts[keep])]).astype(np.int64)
    return Paths(paths.vertices[keep[owner]], offsets, paths.closed[keep])


def curve_lines(mesh: Mesh, camera: Camera, occluder: Occluder, strokes: Strokes, cands: Candidates, *,
                smooth: bool = False, suggestive: float | None = None,
                terminator: Sequence[float] | None = None, light: np.ndarray | None = None,
                max_qi: int = 0, hidden: bool = False, smooth_deg: float = SMOOTH_DEG, crease_deg: float = 60.0,
                timings: dict[str, float] | None = None) -> tuple[Strokes, dict[str, Paths], dict[str, int]]:
    """Add the smooth-surface curves to a drawing's pieces.

    ``strokes`` and ``cands``: the mesh lines as :func:`lineart.visibility.resolve` decided them
    and the candidates they came from. ``smooth``: smooth contours (and the contour along sharp
    edges) replace the mesh silhouettes and folds of manifold edges; they become pieces of the
    first line layer (named ``contour`` by the renderer), with the mesh outline kept
    where no smooth contour is near, bridged and cleaned (module docstring, steps 4-5).
    ``suggestive``: the threshold ``t`` of suggestive contours (None: none); ``terminator``: the
    ``n . L`` levels (None: none) for the world ``light`` direction (3,). ``max_qi``, ``hidden``
    as for :func:`lineart.visibility.resolve`; ``crease_deg`` for the per-pixel test of the sharp
    contour. Returns the strokes, the extra line layers' paths by name (``terminator``, ``suggestive``
    in draw order, and with ``hidden`` the ``hidden`` paths of their hidden pieces) and counts."""
    import time

    from lineart.lines.visibility import Strokes

    clock = time.perf_counter()
    surf = smooth_surface(mesh, smooth_deg)
    stats: dict[str, int] = {}
    sil_fold = int(EdgeType.SILHOUETTE | EdgeType.FOLD)
    other = int(DRAWN_TYPES) & ~sil_fold  # a silhouette's other roles (crease, material...)
    replaced = np.zeros(len(cands), dtype=bool)  # the silhouette role goes to the smooth contour
    if smooth:
        is_edge = cands.edge >= 0
        ce = cands.edge[is_edge]
        pairs = mesh.edge_pairs
        replaced[is_edge] = (pairs.f1[ce] >= 0) & pairs.consistent[ce] & (mesh.edge_valence[ce] == 2)
        replaced &= (cands.types & sil_fold) != 0
    # replaced candidates with another drawn type (a crease that is also a silhouette) stay in
    # that type's layer; the rest are dropped (and may come back where no smooth contour is)
    other_role = replaced & ((cands.types & other) != 0)
    near = mesh.near_depth
    mesh_split = _splitters(camera, cands, replaced, near)
    base = int(strokes.nodes.max()) + 1 if len(strokes) else 0
    splitters = mesh_split
    c_segs = None
    if smooth:
        c_segs, c_sign = contour_segments(mesh, camera, surf)
        kc, lo, hi = _clip(camera, c_segs.world, near)
        w = c_segs.world[kc]
        d = w[:, 1] - w[:, 0]
        cpx = np.stack([camera.project(w[:, 0] + lo[:, None] * d)[0],
                        camera.project(w[:, 0] + hi[:, None] * d)[0]], axis=1) if len(kc) else np.zeros((0, 2, 2))
        self_row = np.full(len(c_segs), -1, dtype=np.int64)
        self_row[kc] = len(mesh_split) + np.arange(len(kc))
        splitters = np.concatenate([mesh_split, cpx])
        on_edge = c_segs.edge[:, 0] == c_segs.edge[:, 1]  # the sharp contour's segments
        ring = np.where(on_edge, SHARP_RING, CONTOUR_RING)
        pieces = resolve_curves(mesh, camera, occluder, c_segs, ring=ring, splitters=splitters,
                                splitter_self=self_row, sign=c_sign, max_qi=max_qi, hidden=hidden,
                                node_base=base, clipped=(kc, lo, hi))
        src = np.maximum(strokes.source, 0)
        is_replaced = replaced[src] & (strokes.source >= 0)
        relayer = is_replaced & other_role[src]
        kept = strokes.select(~is_replaced)
        cs = _pieces_to_strokes(pieces, int(EdgeType.SILHOUETTE), 0)
        free_id = max(base, int(pieces.nodes.max()) + 1 if len(pieces) else 0)
        # the sharp contour lies on mesh edges: the per-pixel test applies as to mesh lines
        sharp = on_edge[pieces.seg]
        if sharp.any():
            from lineart.lines.visibility import perceptible

            tested = perceptible(mesh, camera, occluder, cs.select(sharp), crease_deg, node_base=free_id)
            cs = Strokes.concatenate([cs.select(~sharp), tested])
            free_id = _next_id(cs, free_id)
        # replaced silhouettes that are creases (or material lines) too: without the stretches
        # of sharp contour on them; where no smooth contour is near they stay outline (as the
        # replaced plain silhouettes do), elsewhere they are drawn in their other layer
        sharp_edge, sharp_lam = c_segs.edge[on_edge, 0], c_segs.lam[on_edge]
        cut_ids = free_id  # ends cut from here on are new
        both = _subtract_edge_intervals(camera, strokes.select(relayer), sharp_edge, sharp_lam, free_id)
        free_id = _next_id(both, free_id)
        filled = _gap_fill(camera, Strokes.concatenate([strokes.select(is_replaced & ~relayer), both]), cs, free_id)
        free_id = _next_id(filled, free_id)
        back = (filled.source >= 0) & other_role[np.maximum(filled.source, 0)]
        moved = _subtract_edge_intervals(camera, both, filled.edge[back], np.sort(filled.lam[back], axis=1), free_id)
        free_id = _next_id(moved, free_id)
        moved.types[:] &= ~np.uint8(sil_fold)
        moved.layer[:] = primary_layer(moved.types)
        if len(filled):
            # where the mesh outline comes back, a smooth contour running alongside it yields
            yielded = _split_keep(camera, cs, lambda m: _alongside(m, filled.px, FILL_YIELD_PX), free_id, FILL_STEP_PX)
            cs = Strokes.concatenate([yielded, cs.select(cs.qi != 0)])
        strokes = Strokes.concatenate([kept, moved, cs, filled])
        bridges = _handover_bridges(strokes, camera)
        strokes = Strokes.concatenate([strokes, bridges])
        tick = _ticks(strokes)
        # what the sharp contour leaves of a crease (or material line) may be a stub at its end
        cut = np.zeros(len(strokes), dtype=bool)
        cut[len(kept):len(kept) + len(moved)] = (moved.nodes >= cut_ids).any(axis=1)
        for layer in np.unique(moved.layer).tolist():
            tick |= _ticks(strokes, int(layer), cut)
        strokes = strokes.select(~tick)
        stats["handover_bridges"] = len(bridges)
        stats["dropped_ticks"] = int(tick.sum())
        stats["filled_silhouettes"] = len(filled)
        stats["contour_segments"] = len(c_segs)
        stats["replaced_silhouettes"] = int(replaced.sum())
        base = int(strokes.nodes.max()) + 1 if len(strokes) else base
    layers: dict[str, Paths] = {}  # the curve layers' paths, in drawing order
    hidden_parts: list[Paths] = []
    if terminator is not None:
        levels = [float(t) for t in terminator]
        t_segs = terminator_segments(mesh, camera, surf, light, levels, hidden=hidden)
        tp = resolve_curves(mesh, camera, occluder, t_segs, ring=SURFACE_RING, splitters=splitters,
                            node_base=0, max_qi=max_qi, hidden=hidden)
        layers["terminator"] = _paths(tp)
        hidden_parts.append(_paths(tp, hidden_qi=max_qi or True))
        stats["terminator_segments"] = len(t_segs)
    if suggestive is not None:
        s_segs = suggestive_segments(mesh, camera, surf, float(suggestive))
        sp = resolve_curves(mesh, camera, occluder, s_segs, ring=SURFACE_RING, splitters=splitters,
                            node_base=0, max_qi=max_qi, hidden=hidden)
        layers["suggestive"] = _paths(sp, SUGGESTIVE_MIN_PX)
        hidden_parts.append(_paths(sp, SUGGESTIVE_MIN_PX, hidden_qi=max_qi or True))
        stats["suggestive_segments"] = len(s_segs)
    if hidden:  # merged into the drawing's hidden layer by the renderer
        layers["hidden"] = Paths.concatenate(hidden_parts)
    if timings is not None:
        timings["curves"] = timings.get("curves", 0.0) + time.perf_counter() - clock
    return strokes, layers, stats


#: A visible mesh silhouette farther than this (pixels) from every visible smooth contour is kept
#: (where the smooth surface's contour is hidden or ends before the mesh's outline does).
FILL_COVER_PX = 1.5
#: Mesh silhouettes are tested in sub-pieces of at most this many pixels.
FILL_STEP_PX = 1.0
#: Kept mesh-silhouette runs shorter than this (pixels) are dropped (zig-zag tips).
FILL_MIN_PX = 3.0
#: Kept runs shorter than this (pixels) that only prolong a visible smooth contour past its end
#: are dropped (the mesh's T-junction or cusp a few pixels off the smooth surface's).
FILL_OVERSHOOT_PX = 3.5
#: Kept runs lying within this (pixels) alongside a longer kept run over at least
#: :data:`FILL_DUPLICATE_SHARE` of their length are dropped (doubled mesh outlines).
FILL_DUPLICATE_PX = 1.0
FILL_DUPLICATE_SHARE = 0.8
#: Smooth contours running alongside a kept mesh silhouette within this (pixels) are dropped: the
#: mesh outline is the true one there, and two lines would double it.
FILL_YIELD_PX = 3.0


#: Free ends of visible outline pieces (smooth contours, kept and filled mesh silhouettes) closer
#: than this (pixels) are bridged: the gap a hand-over between the smooth contour and the mesh
#: outline leaves is at most the cover distance plus one sub-piece.
BRIDGE_PX = FILL_COVER_PX + FILL_STEP_PX
#: A bridge may turn away from the direction a piece ends in by at most this (degrees).
BRIDGE_TURN_DEG = 90.0


def _handover_bridges(strokes: Strokes, camera: Camera | None = None) -> Strokes:
    """Short straight pieces joining the free ends of the visible first-layer pieces of
    ``strokes`` (outline: smooth contours and the mesh silhouettes kept beside them) that are
    mutual nearest free ends within :data:`BRIDGE_PX` pixels, belong to different pieces and
    where the bridge turns less than :data:`BRIDGE_TURN_DEG` from both pieces' directions.

    Smooth contours hand over to the mesh's outline where the smooth surface's contour is hidden
    or ends (step 4 of the module docstring) a pixel or two off the mesh's outline, leaving free
    ends facing each other; a bridge makes one line of the two. Bridged ends keep their node
    ids, so :func:`lineart.chains.join` chains through them exactly. With ``camera`` the bridged
    ends are first pulled back along their pieces by up to :data:`BRIDGE_EASE_PX` (a quarter of
    the piece at most; ``strokes`` is changed in place), so a sideways hand-over becomes a
    gentle diagonal instead of a step."""
    from scipy.spatial import cKDTree

    from lineart.lines.visibility import Strokes

    sel = np.flatnonzero((strokes.qi == 0) & (strokes.layer == 0))
    empty = strokes.select(np.zeros(len(strokes), dtype=bool))
    if len(sel) < 2:
        return empty
    node = strokes.nodes[sel].reshape(-1)
    ids, inv, count = np.unique(node, return_inverse=True, return_counts=True)
    free = np.flatnonzero(count[inv] == 1)  # end slots (2 * row + end) of free ends
    if len(free) < 2:
        return empty
    pts = strokes.px[sel].reshape(-1, 2)[free]
    tree = cKDTree(pts)
    dist, nn = tree.query(pts, k=2, distance_upper_bound=BRIDGE_PX)
    other = np.where(np.isfinite(dist[:, 1]), nn[:, 1], -1)
    i = np.flatnonzero(other >= 0)
    j = other[i]
    ok = (other[j] == i) & (i < j) & ((free[i] >> 1) != (free[j] >> 1))
    i, j = i[ok], j[ok]
    if len(i) == 0:
        return empty
    # the direction each piece arrives in at its free end
    px = strokes.px[sel]
    row_i, end_i = free[i] >> 1, free[i] & 1
    row_j, end_j = free[j] >> 1, free[j] & 1
    arrive_i = px[row_i, end_i] - px[row_i, 1 - end_i]
    arrive_j = px[row_j, end_j] - px[row_j, 1 - end_j]
    cos_max = math.cos(math.radians(BRIDGE_TURN_DEG))
    # the two pieces go on in about the same direction (the gap itself may run sideways: a
    # hand-over steps from one line to the other, up to the cover distance apart)
    na, nb = np.linalg.norm(arrive_i, axis=1), np.linalg.norm(arrive_j, axis=1)
    # (a piece shorter than half a pixel tells no direction: a cusp or clip leaves such slivers)
    ok = (-(arrive_i * arrive_j).sum(axis=1) >= cos_max * na * nb) | (na < 0.5) | (nb < 0.5)
    i, j = i[ok], j[ok]
    ri, ei, rj, ej = sel[free[i] >> 1], free[i] & 1, sel[free[j] >> 1], free[j] & 1
    if camera is not None:
        # ease the step: both pieces give up a little of their end, the bridge runs diagonally
        _pull_back(camera, strokes, np.concatenate([ri, rj]), np.concatenate([ei, ej]), BRIDGE_EASE_PX)
    n = len(i)
    return Strokes(source=np.full(n, -1, dtype=np.int64), edge=np.full(n, -1, dtype=np.int64),
                   types=np.full(n, int(EdgeType.SILHOUETTE), dtype=np.uint8), layer=np.zeros(n, dtype=np.int8),
                   lam=np.tile(np.array([[0.0, 1.0]]), (n, 1)),
                   world=np.stack([strokes.world[ri, ei], strokes.world[rj, ej]], axis=1),
                   px=np.stack([strokes.px[ri, ei], strokes.px[rj, ej]], axis=1),
                   qi=np.zeros(n, dtype=np.int16),
                   nodes=np.stack([strokes.nodes[ri, ei], strokes.nodes[rj, ej]], axis=1))


#: Visible outline runs shorter than this (pixels) with a free end (ticks off a junction, specks)
#: or without any junction (tiny loops) are dropped.
TICK_PX = BRIDGE_PX


#: Bridged ends move back along their pieces by up to this (pixels).
BRIDGE_EASE_PX = 2.0


def _pull_back(camera: Camera, strokes: Strokes, rows: np.ndarray, ends: np.ndarray, dist_px: float) -> None:
    """Move end ``ends`` (0 or 1) of pieces ``rows`` of ``strokes`` back along the piece by
    ``dist_px`` pixels, at most a quarter of the piece (in place; image, world and edge
    parameter stay consistent, perspective-correct)."""
    from lineart.lines.visibility import _lam_from_image

    if len(rows) == 0:
        return
    p0, p1 = strokes.px[rows, 0], strokes.px[rows, 1]
    length = np.linalg.norm(p1 - p0, axis=1)
    step = np.minimum(dist_px, 0.25 * length) / np.maximum(length, 1e-300)
    mu = np.where(ends == 1, 1.0 - step, step)  # image parameter of the new end from end 0
    w0, w1 = strokes.world[rows, 0], strokes.world[rows, 1]
    z = camera.camera_coords(np.concatenate([w0, w1]))[:, 2]
    t = _lam_from_image(mu, z[: len(rows)], z[len(rows):], camera.perspective)
    lam = strokes.lam[rows]
    strokes.px[rows, ends] = p0 + mu[:, None] * (p1 - p0)
    strokes.world[rows, ends] = w0 + t[:, None] * (w1 - w0)
    strokes.lam[rows, ends] = lam[:, 0] + t * (lam[:, 1] - lam[:, 0])


def _ticks(strokes: Strokes, layer: int = 0, eligible: np.ndarray | None = None) -> np.ndarray:
    """(N,) bool: the visible pieces of ``strokes`` in ``layer`` that form ticks and specks: runs
    of pieces (between junctions and free ends) shorter than :data:`TICK_PX` pixels that end
    freely or touch no junction at all, made of ``eligible`` (N,) pieces only (default all).
    Hand-overs between smooth contours and the mesh outline, the ends of crease lines the contour
    takes over and the noise of scanned surfaces leave them; at the drawing's scale they are dots."""
    out = np.zeros(len(strokes), dtype=bool)
    sel = np.flatnonzero((strokes.qi == 0) & (strokes.layer == layer))
    if len(sel) == 0:
        return out
    nodes = strokes.nodes[sel]
    _, inv, count = np.unique(nodes.reshape(-1), return_inverse=True, return_counts=True)
    degree = count[inv].reshape(-1, 2)
    a, b = _pair_nodes(nodes, degree != 2)
    run = _components(len(sel), a, b)
    length = np.bincount(run, weights=np.linalg.norm(strokes.px[sel, 1] - strokes.px[sel, 0], axis=1))
    free = np.bincount(run, weights=(degree == 1).sum(axis=1))
    junction = np.bincount(run, weights=(degree >= 3).sum(axis=1))
    tick = (length < TICK_PX) & ((free > 0) | (junction == 0))
    if eligible is not None:
        tick &= np.bincount(run, weights=~eligible[sel], minlength=len(length)) == 0
    out[sel[tick[run]]] = True
    return out


def _subtract_edge_intervals(camera: Camera, strokes: Strokes, edge: np.ndarray, lam: np.ndarray,
                             node_base: int) -> Strokes:
    """``strokes`` (pieces of mesh edges) without the parameter intervals ``lam`` (M, 2) (from the
    edge's lower vertex, as :attr:`Strokes.lam`) of mesh edges ``edge`` (M,) (intervals of one
    edge do not overlap). Cut ends get fresh node ids from ``node_base`` on."""
    from lineart.lines.visibility import Strokes

    if len(strokes) == 0 or len(edge) == 0:
        return strokes
    order = np.lexsort((lam[:, 0], edge))
    edge, lam = edge[order], lam[order]
    uniq, first, count = np.unique(edge, return_index=True, return_counts=True)
    pos = np.minimum(np.searchsorted(uniq, strokes.edge), len(uniq) - 1)
    has = (strokes.edge >= 0) & (uniq[pos] == strokes.edge)
    k_max = int(count.max())
    n = len(strokes)
    # each stroke's intervals, padded with empty ones past the end
    iv = np.full((n, k_max, 2), 2.0)
    for j in range(k_max):
        ok = has & (count[pos] > j)
        iv[ok, j] = lam[first[pos[ok]] + j]
    lo = strokes.lam.min(axis=1)
    hi = strokes.lam.max(axis=1)
    # the k_max + 1 gaps between [lo, hi]'s start, the intervals and its end
    starts = np.concatenate([lo[:, None], np.maximum(lo[:, None], iv[:, :, 1])], axis=1)
    ends = np.concatenate([np.minimum(hi[:, None], iv[:, :, 0]), hi[:, None]], axis=1)
    keep = (ends - starts) > 1e-12 * np.maximum(1.0, hi - lo)[:, None]
    row, part = np.nonzero(keep)
    u, v = starts[row, part], ends[row, part]
    l0, l1 = strokes.lam[row, 0], strokes.lam[row, 1]
    span = np.where(l1 != l0, l1 - l0, 1.0)
    w0, w1 = strokes.world[row, 0], strokes.world[row, 1]
    wu = w0 + ((u - l0) / span)[:, None] * (w1 - w0)
    wv = w0 + ((v - l0) / span)[:, None] * (w1 - w0)
    nodes = strokes.nodes[row]
    fresh = node_base + 2 * np.arange(len(row))

    def node_at(t: np.ndarray, extra: int) -> np.ndarray:
        return np.where(t == l0, nodes[:, 0], np.where(t == l1, nodes[:, 1], fresh + extra))

    p0, p1 = strokes.px[row, 0], strokes.px[row, 1]

    def at(t: np.ndarray, w: np.ndarray) -> np.ndarray:  # the original end points where uncut
        p = camera.project(w)[0]
        return np.where((t == l0)[:, None], p0, np.where((t == l1)[:, None], p1, p))

    wu = np.where((u == l0)[:, None], w0, np.where((u == l1)[:, None], w1, wu))
    wv = np.where((v == l0)[:, None], w0, np.where((v == l1)[:, None], w1, wv))
    return Strokes(source=strokes.source[row], edge=strokes.edge[row], types=strokes.types[row],
                   layer=strokes.layer[row], lam=np.stack([u, v], axis=1), world=np.stack([wu, wv], axis=1),
                   px=np.stack([at(u, wu), at(v, wv)], axis=1),
                   qi=strokes.qi[row], nodes=np.stack([node_at(u, 0), node_at(v, 1)], axis=1))


def _split_keep(camera: Camera, strokes: Strokes, drop_fn, node_base: int, step_px: float) -> Strokes:
    """Visible ``strokes`` cut into sub-pieces of at most ``step_px`` pixels, the sub-pieces whose
    image midpoints ``drop_fn`` ((N, 2) -> (N,) bool) marks removed, the kept runs of each
    stroke merged back. Cut ends get fresh node ids from ``node_base`` on."""
    from lineart.lines.visibility import Strokes, _lam_from_image

    vis = strokes.select(strokes.qi == 0)
    if len(vis) == 0:
        return vis
    length = np.linalg.norm(vis.px[:, 1] - vis.px[:, 0], axis=1)
    nsub = np.maximum(1, np.ceil(length / step_px)).astype(np.int64)
    owner = np.repeat(np.arange(len(vis)), nsub)
    k = np.arange(nsub.sum()) - np.repeat(np.cumsum(nsub) - nsub, nsub)
    mu0, mu1 = k / nsub[owner], (k + 1) / nsub[owner]
    mid = vis.px[owner, 0] + (0.5 * (mu0 + mu1))[:, None] * (vis.px[owner, 1] - vis.px[owner, 0])
    keep = ~drop_fn(mid)
    brk = np.ones(len(owner), dtype=bool)
    brk[1:] = (owner[1:] != owner[:-1]) | (keep[1:] != keep[:-1])
    first = np.flatnonzero(brk)
    last = np.append(first[1:], len(owner)) - 1
    run_keep = keep[first]
    first, last = first[run_keep], last[run_keep]
    ro = owner[first]
    r0, r1 = mu0[first], mu1[last]
    z = camera.camera_coords(vis.world.reshape(-1, 3))[:, 2].reshape(-1, 2)
    t0 = _lam_from_image(r0, z[ro, 0], z[ro, 1], camera.perspective)
    t1 = _lam_from_image(r1, z[ro, 0], z[ro, 1], camera.perspective)
    w0, w1 = vis.world[ro, 0], vis.world[ro, 1]
    p0, p1 = vis.px[ro, 0], vis.px[ro, 1]
    nodes = vis.nodes[ro].copy()
    nodes[r0 > 0, 0] = node_base + 2 * np.flatnonzero(r0 > 0)
    nodes[r1 < 1, 1] = node_base + 2 * np.flatnonzero(r1 < 1) + 1
    lam = vis.lam[ro]
    return Strokes(source=vis.source[ro], edge=vis.edge[ro], types=vis.types[ro], layer=vis.layer[ro],
                   lam=np.stack([lam[:, 0] + t0 * (lam[:, 1] - lam[:, 0]), lam[:, 0] + t1 * (lam[:, 1] - lam[:, 0])], axis=1),
                   world=np.stack([w0 + t0[:, None] * (w1 - w0), w0 + t1[:, None] * (w1 - w0)], axis=1),
                   px=np.stack([p0 + r0[:, None] * (p1 - p0), p0 + r1[:, None] * (p1 - p0)], axis=1),
                   qi=np.zeros(len(ro), dtype=np.int16), nodes=nodes)


def _within(points: np.ndarray, segs: np.ndarray, dist: float) -> np.ndarray:
    """(N,) bool: image ``points`` (N, 2) within ``dist`` pixels of some of ``segs`` (M, 2, 2)."""
    import shapely

    out = np.zeros(len(points), dtype=bool)
    if len(segs) == 0 or len(points) == 0:
        return out
    tree = shapely.STRtree(shapely.linestrings(segs))
    q, _ = tree.query(shapely.points(points), predicate="dwithin", distance=dist)
    out[q] = True
    return out


def _alongside(points: np.ndarray, segs: np.ndarray, dist: float) -> np.ndarray:
    """(N,) bool: image ``points`` (N, 2) whose foot on some of ``segs`` (M, 2, 2) falls strictly
    inside it, at most ``dist`` pixels away (a line running alongside, not one ending nearby)."""
    import shapely

    out = np.zeros(len(points), dtype=bool)
    if len(segs) == 0 or len(points) == 0:
        return out
    tree = shapely.STRtree(shapely.linestrings(segs))
    q, t = tree.query(shapely.points(points), predicate="dwithin", distance=dist)
    a, b = segs[t, 0], segs[t, 1]
    d = b - a
    dd = np.maximum((d * d).sum(axis=1), 1e-300)
    u = ((points[q] - a) * d).sum(axis=1) / dd
    inside = (u > 0) & (u < 1)
    out[q[inside]] = True
    return out


def _gap_fill(camera: Camera, mesh_strokes: Strokes, contour: Strokes, node_base: int) -> Strokes:
    """The parts of the visible ``mesh_strokes`` (replaced mesh silhouettes) that no visible smooth
    ``contour`` piece comes near: sub-pieces of at most :data:`FILL_STEP_PX` whose midpoints are
    farther than :data:`FILL_COVER_PX` from every visible contour piece, runs (chained through
    shared nodes) shorter than :data:`FILL_MIN_PX` or doubling a longer run dropped."""
    cpx = contour.px[contour.qi == 0]
    out = _split_keep(camera, mesh_strokes, lambda m: _within(m, cpx, FILL_COVER_PX), node_base, FILL_STEP_PX)
    n = len(out)
    if n == 0:
        return out
    a, b = _pair_nodes(out.nodes, np.zeros((n, 2), dtype=bool))
    comp = _components(n, a, b)
    run_len = np.bincount(comp, weights=np.linalg.norm(out.px[:, 1] - out.px[:, 0], axis=1))
    keep = run_len >= FILL_MIN_PX
    # a short run that only prolongs a visible contour past its end (the mesh's T-junction or
    # cusp a few pixels off the smooth one) is an overshoot
    vis = contour.qi == 0
    vn = contour.nodes[vis].reshape(-1)
    ids, count = np.unique(vn, return_counts=True)
    ends = contour.px[vis].reshape(-1, 2)[np.flatnonzero(np.isin(vn, ids[count == 1]))]
    if len(ends) and FILL_OVERSHOOT_PX > 0:
        near = _within(out.px.reshape(-1, 2), np.stack([ends, ends], axis=1),
                       FILL_COVER_PX + 1.0).reshape(-1, 2).any(axis=1)
        touches = np.zeros(len(run_len), dtype=bool)
        np.logical_or.at(touches, comp, near)
        keep &= ~(touches & (run_len < FILL_OVERSHOOT_PX))
    # two mesh edges whose images nearly coincide (the two sides of a thin fin) give doubled
    # runs: a run lying alongside a longer kept one over most of its length is dropped
    idx = np.flatnonzero(keep[comp])
    if len(idx) > 1:
        import shapely

        seg = out.px[idx]
        mid = 0.5 * (seg[:, 0] + seg[:, 1])
        tree = shapely.STRtree(shapely.linestrings(seg))
        q, t = tree.query(shapely.points(mid), predicate="dwithin", distance=FILL_DUPLICATE_PX)
        other = comp[idx[q]] != comp[idx[t]]
        longer = (run_len[comp[idx[t]]] > run_len[comp[idx[q]]]) | (
            (run_len[comp[idx[t]]] == run_len[comp[idx[q]]]) & (comp[idx[t]] < comp[idx[q]]))
        d = seg[t, 1] - seg[t, 0]
        u = ((mid[q] - seg[t, 0]) * d).sum(axis=1) / np.maximum((d * d).sum(axis=1), 1e-300)
        doubled = np.zeros(len(idx), dtype=bool)
        doubled[q[other & longer & (u > 0) & (u < 1)]] = True
        piece_len = np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)
        share = np.bincount(comp[idx], weights=piece_len * doubled, minlength=len(run_len))
        keep &= share < FILL_DUPLICATE_SHARE * run_len
    return out.select(keep[comp])


@dataclass(frozen=True)
class CurveOptions:
    """Which smooth-surface curves a drawing gets (see :meth:`build`)."""

    smooth: bool = False
    suggestive: float | None = None
    terminator: tuple[float, ...] | None = None
    terminator_ramp: bool = False
    smooth_deg: float | None = None

    @staticmethod
    def build(contours: str = "mesh", suggestive: Any = False, terminator: Any = False,
              smooth_deg: float | None = None) -> CurveOptions | None:
        """Validated options, or None when nothing is asked. ``contours``: ``"mesh"`` (mesh
        silhouettes) or ``"smooth"``; ``suggestive``: True (threshold
        :data:`SUGGESTIVE_THRESHOLD`) or a threshold >= 0; ``terminator``: True (the tone ramp's
        thresholds, or the 2-tone default) or a sequence of ``n . L`` levels in (-1, 1);
        ``smooth_deg``: the smoothing angle (None: :data:`SMOOTH_DEG` or the drawing's crease
        angle, whichever is smaller: no curve is interpolated across a drawn crease)."""
        mode = str(contours).strip().lower()
        if mode not in ("mesh", "smooth"):
            raise OptionError(f"contours must be 'mesh' or 'smooth', got {contours!r}")
        sug = None
        if suggestive is not None and suggestive is not False:
            sug = SUGGESTIVE_THRESHOLD if suggestive is True else float(suggestive)
            if not (math.isfinite(sug) and sug >= 0):
                raise OptionError(f"suggestive-contour threshold must be 0 or more, got {suggestive!r}")
        term, ramp = None, False
        if terminator is True:
            ramp = True
        elif terminator is not None and terminator is not False:
            try:
                term = tuple(float(t) for t in np.asarray(terminator, dtype=np.float64).reshape(-1))
            except (TypeError, ValueError):
                raise OptionError(f"terminator levels must be numbers, got {terminator!r}") from None
            if not term or not all(math.isfinite(t) and -1.0 < t < 1.0 for t in term):
                raise OptionError(f"terminator levels must lie between -1 and 1, got {terminator!r}")
        if smooth_deg is not None and not (0.0 <= float(smooth_deg) <= 180.0):
            raise OptionError(f"smoothing angle must be between 0 and 180 degrees, got {smooth_deg}")
        if mode == "mesh" and sug is None and term is None and not ramp:
            return None
        return CurveOptions(mode == "smooth", sug, term, ramp, None if smooth_deg is None else float(smooth_deg))

    def smoothing(self, crease_deg: float) -> float:
        """The smoothing angle (degrees) for a drawing with this crease angle."""
        return float(min(SMOOTH_DEG, crease_deg) if self.smooth_deg is None else self.smooth_deg)

    def levels(self, tone_options: Any = None) -> tuple[float, ...] | None:
        """The terminator's ``n . L`` levels: the given ones, else the tone ramp's thresholds."""
        if self.terminator is not None:
            return self.terminator
        if not self.terminator_ramp:
            return None
        if tone_options is not None:
            return tuple(float(t) for t in tone_options.ramp.thresholds)
        from lineart.fills.tones import Ramp

        return tuple(float(t) for t in Ramp.default(2).thresholds)

    def draw(self, mesh: Mesh, camera: Camera, occluder: Occluder, strokes: Strokes,
             cands: Candidates, *, crease_deg: float = 60.0, tone_options: Any = None, light: Any = None,
             light_camera: Any = None, max_qi: int = 0, hidden: bool = False,
             timings: dict[str, float] | None = None) -> tuple[Strokes, dict[str, Paths], dict[str, int]]:
        """:func:`curve_lines` with these options; the light is the tones' (``tone_options``) or
        ``light`` / ``light_camera`` (default: the tones' default light)."""
        levels = self.levels(tone_options)
        direction = None
        if levels is not None:
            from lineart.fills.tones import light_direction

            direction = (tone_options.light_direction(camera) if tone_options is not None
                         else light_direction(camera, light, light_camera))
        return curve_lines(mesh, camera, occluder, strokes, cands, smooth=self.smooth, suggestive=self.suggestive,
                           terminator=levels, light=direction, max_qi=max_qi, hidden=hidden,
                           smooth_deg=self.smoothing(crease_deg), crease_deg=crease_deg, timings=timings)

    def settings(self, tone_options: Any = None, crease_deg: float = 60.0) -> dict[str, Any]:
        """Plain-type description for the SVG metadata."""
        levels = self.levels(tone_options)
        return {"contours": "smooth" if self.smooth else "mesh",
                "smooth_deg": self.smoothing(crease_deg),
                "suggestive": self.suggestive,
                "terminator": None if levels is None else [float(t) for t in levels]}


#: Hairpin spikes of the contour shorter than this (pixels) are removed.
SPIKE_PX = FILL_COVER_PX


def total_turning(paths: Paths) -> float:
    """Sum of the absolute turning angles (radians) at the inner vertices of every path (and at
    every vertex of closed paths), repeated points skipped: 2 pi for a convex closed outline, more
    for jitter."""
    if len(paths) == 0:
        return 0.0
    v = paths.vertices
    counts = np.diff(paths.offsets)
    owner = np.repeat(np.arange(len(paths)), counts)
    # drop vertices equal to their predecessor in the same path
    dup = np.zeros(len(v), dtype=bool)
    dup[1:] = (owner[1:] == owner[:-1]) & (np.abs(v[1:] - v[:-1]).max(axis=1) == 0)
    keep = ~dup
    v, owner = v[keep], owner[keep]
    counts = np.bincount(owner, minlength=len(paths))
    offsets = np.concatenate([[0], np.cumsum(counts)])
    closed = paths.closed.copy()
    # a closed path whose last point repeats its first
    last = offsets[1:] - 1
    rep = closed & (counts >= 2) & (np.abs(v[np.maximum(last, 0)] - v[offsets[:-1].clip(max=len(v) - 1)]).max(axis=1) == 0)
    if rep.any():
        keep2 = np.ones(len(v), dtype=bool)
        keep2[last[rep]] = False
        v, owner = v[keep2], owner[keep2]
        counts = np.bincount(owner, minlength=len(paths))
        offsets = np.concatenate([[0], np.cumsum(counts)])
    idx = np.arange(len(v))
    first, last = offsets[:-1][owner], offsets[1:][owner] - 1
    cl = closed[owner]
    prv = np.where(idx > first, idx - 1, np.where(cl, last, -1))
    nxt = np.where(idx < last, idx + 1, np.where(cl, first, -1))
    ok = (prv >= 0) & (nxt >= 0) & (prv != idx) & (nxt != idx)
    a = v[idx[ok]] - v[prv[ok]]
    b = v[nxt[ok]] - v[idx[ok]]
    ang = np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], (a * b).sum(axis=1))
    return float(np.abs(ang).sum())


__all__ = [
    "SMOOTH_DEG",
    "SUGGESTIVE_THRESHOLD",
    "Curvature",
    "CurveOptions",
    "CurvePieces",
    "IsoSegments",
    "Surface",
    "contour_segments",
    "curvature",
    "curve_lines",
    "radial_curvature",
    "resolve_curves",
    "smooth_surface",
    "suggestive_segments",
    "terminator_segments",
    "total_turning",
    "zero_segments",
]
