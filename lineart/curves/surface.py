"""The smooth surface a mesh stands for: interpolated normals per smooth vertex and curvature
tensors (view-independent, cached per mesh). Used by the smooth-surface curves
(:mod:`lineart.curves.zerosets`).

**Interpolated normals.** Normals are interpolated per *smooth vertex*: the corners around a mesh
vertex are grouped through the edges across which the surface is smooth (manifold, consistently
wound, face normals less than ``smooth_deg`` apart, default :data:`SMOOTH_DEG` degrees) and each
group gets the mean of its faces' normals weighted by the corner angles (Thuermer & Wuethrich
1998: independent of how the surface is triangulated; on the shared meshes it matched the
per-pixel reference better than area or Max's weights). A sharp edge splits its vertices,
so nothing is interpolated across a crease and the mesh's own silhouette edges stay exact there.

**Curvature.** Curvature tensors are per smooth vertex, by Rusinkiewicz's (2004) per-face fit of
the normal differences, projected into each vertex's tangent frame and averaged with Voronoi
corner areas (:func:`curvature`). Lengths are world units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lineart.core import vectors as vec
from lineart.core.errors import OptionError
from lineart.mesh.cache import cached
from lineart.mesh.model import Mesh

#: Edges whose face normals are less than this far apart (degrees) are smooth: normals are
#: interpolated across them. Drawings use this or their crease angle, whichever is smaller (40
#: degrees keeps the 45-degree chamfers of CAD parts sharp and still joins coarse organic meshes).
SMOOTH_DEG = 40.0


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


def smooth_surface(mesh: Mesh, smooth_deg: float = SMOOTH_DEG) -> Surface:
    """Corner groups and interpolated normals of ``mesh`` (see the module docstring); cached."""
    if not (0.0 <= float(smooth_deg) <= 180.0):
        raise OptionError(f"smoothing angle must be between 0 and 180 degrees, got {smooth_deg}")
    return cached(mesh, f"surface:{float(smooth_deg)!r}", lambda: _build_surface(mesh, float(smooth_deg)))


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
        v = ends[:, k : k + 1]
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
    length = vec.norm(acc)
    # a group of zero total area (cannot happen after cleaning) keeps its first face's normal
    first = np.zeros(n_groups, dtype=np.int64)
    first[label[::-1]] = np.arange(3 * nf)[::-1] // 3
    normals = np.where(
        (length > 0)[:, None], acc / np.where(length > 0, length, 1.0)[:, None], mesh.face_normals[first]
    )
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
        ang = np.arctan2(vec.norm(vec.cross(a, b)), vec.dot(a, b))
        return n * ang[..., None]
    den = vec.dot(a, a) * vec.dot(b, b)
    return vec.cross(a, b) / np.where(den > 0, den, 1.0)[..., None]


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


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
    return cached(mesh, f"curvature:{surface.smooth_deg!r}", lambda: _build_curvature(mesh, surface))


def _corner_areas(e: np.ndarray) -> np.ndarray:
    """(F, 3) mixed Voronoi corner areas (Meyer et al. 2003) from edges ``e`` (F, 3, 3), edge ``j``
    opposite corner ``j``."""
    l2 = vec.dot(e, e)
    area = 0.5 * vec.norm(vec.cross(e[:, 0], e[:, 1]))
    ew = l2 * (l2.sum(axis=1, keepdims=True) - 2.0 * l2)  # l2[j] * (l2[j+1] + l2[j+2] - l2[j])
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = 0.5 * area / ew.sum(axis=1)
        ca = scale[:, None] * (np.roll(ew, -1, axis=1) + np.roll(ew, -2, axis=1))
        for j in range(3):  # an obtuse corner j takes half the area, its neighbours the rest
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            ob = ew[:, j] <= 0
            c1 = -0.25 * l2[:, j2] * area / vec.dot(e[:, j], e[:, j2])
            c2 = -0.25 * l2[:, j1] * area / vec.dot(e[:, j], e[:, j1])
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
    t = vec.unit(e[:, 0])
    nf = vec.unit(vec.cross(e[:, 0], e[:, 1]))
    b = vec.cross(nf, t)
    eu, ev = vec.dot(e, t[:, None]), vec.dot(e, b[:, None])
    nu, nv = vec.dot(dn, t[:, None]), vec.dot(dn, b[:, None])
    # least squares per face: II (eu, ev) = (nu, nv) on the three edges; the normal equations
    # [[A, B, 0], [B, A + C, B], [0, B, C]] x = m have det (A + C)(AC - B^2)
    A, B, C = (eu * eu).sum(1), (eu * ev).sum(1), (ev * ev).sum(1)
    m0, m1, m2 = (nu * eu).sum(1), (nu * ev + nv * eu).sum(1), (nv * ev).sum(1)
    det = (A + C) * (A * C - B * B)
    ok = np.abs(det) > 1e-12 * (A + C) ** 3
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    ku = (((A + C) * C - B * B) * m0 - B * C * m1 + B * B * m2) * inv
    kuv = (-B * C * m0 + A * C * m1 - A * B * m2) * inv
    kv = (B * B * m0 - A * B * m1 + (A * (A + C) - B * B) * m2) * inv
    # tangent frame per smooth vertex
    n = surf.normals
    axis = np.eye(3)[np.argmin(np.abs(n), axis=1)]
    u = vec.unit(vec.cross(n, axis))
    v = vec.cross(n, u)
    # each face's tensor in the frame of each of its corners, rotated into the face's plane
    cg = surf.corner_group
    gu, gv, gn = u[cg], v[cg], n[cg]  # (F, 3, 3)
    fn, ft, fb = nf[:, None, :], t[:, None, :], b[:, None, :]
    ndot = vec.dot(gn, fn)
    perp = fn - ndot[..., None] * gn
    flip = 1.0 + ndot <= 1e-12
    dperp = (gn + fn) / np.where(flip, 1.0, 1.0 + ndot)[..., None]
    ru = np.where(flip[..., None], -gu, gu - dperp * vec.dot(perp, gu)[..., None])
    rv = np.where(flip[..., None], -gv, gv - dperp * vec.dot(perp, gv)[..., None])
    u1, v1, u2, v2 = vec.dot(ru, ft), vec.dot(ru, fb), vec.dot(rv, ft), vec.dot(rv, fb)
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
    lengths = vec.norm(mesh.vertices[mesh.edges[:, 1]] - mesh.vertices[mesh.edges[:, 0]])
    fs = float(np.median(lengths)) if len(lengths) else 1.0
    return Curvature(_ro(u), _ro(v), _ro(ii), _ro(ca), fs if fs > 0 else 1.0)


__all__ = ["SMOOTH_DEG", "Surface", "Curvature", "smooth_surface", "curvature"]
