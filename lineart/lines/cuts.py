"""Near-plane cuts: where the near plane clips a face, the edge of its visible part is a line.

``CAMERA.md`` clips geometry in front of the near plane (depth ``Mesh.near_depth``). A face
crossing that plane keeps only its part beyond it, so the image shows an occluding boundary
along the cut, exactly like a silhouette: the face on one side, whatever lies behind the
clipped part on the other. It matters where the near plane passes through the mesh: an
orthographic camera whose image plane lies inside the model (a plan section of a building, a
camera inside a part), or a perspective camera within the near distance of a surface.

:func:`near_cuts` returns these cut segments, one per face crossing the plane, at a depth a
hair beyond the near plane (so that the clip to the view keeps them). Segments of neighbouring
faces meet on the mesh edge both cross and share its node id, so they chain into the closed
(or border-ended) cut curve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lineart.core.camera import Camera
from lineart.mesh.model import Mesh

#: The cut plane lies this fraction of the near depth beyond the near plane (a rounding margin).
CUT_MARGIN = 1e-6


@dataclass(frozen=True)
class NearCuts:
    """Cut segments: ``world`` (S, 2, 3) float64 end points, ``faces`` (S,) int64 the cut face,
    ``edges`` (S, 2) int64 the mesh edge each end lies on."""

    world: np.ndarray
    faces: np.ndarray
    edges: np.ndarray

    def __len__(self) -> int:
        return len(self.faces)


def _reaches(mesh: Mesh, camera: Camera, plane: float) -> bool:
    """Whether some of the mesh may lie in front of the plane at depth ``plane`` (world units):
    False when every corner of its bounding box lies beyond it (with a margin far above
    rounding; depth is linear, so then every vertex does)."""
    lo, hi = mesh.bounds
    corners = np.stack(np.meshgrid(*zip(lo, hi), indexing="ij"), -1).reshape(-1, 3)
    return bool(camera.depth(corners).min() < plane + 1e-9 * mesh.scale)


def reaches_near(mesh: Mesh, camera: Camera) -> bool:
    """Whether some of the mesh may lie in front of (a hair beyond) the near plane: False when
    every corner of its bounding box lies beyond it (depth is linear, so every vertex does)."""
    return _reaches(mesh, camera, mesh.near_depth * (1.0 + CUT_MARGIN))


def _near_shift(mesh: Mesh, camera: Camera, dirs: np.ndarray) -> np.ndarray:
    """(N,) distance along each unit ray direction ``dirs`` (N, 3) from the eye (its plane,
    orthographic) to the near plane."""
    return mesh.near_depth / np.maximum(dirs @ camera.forward, 1e-12)


def from_near(mesh: Mesh, camera: Camera, origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """(N, 3) origins of the rays ``origins + t dirs`` (from :meth:`Camera.pixel_rays`) moved onto
    the near plane, so that clipped geometry is not hit, when the mesh reaches it
    (:func:`reaches_near`); else ``origins`` itself (the same rays, bit for bit)."""
    if not reaches_near(mesh, camera):
        return origins
    return origins + dirs * _near_shift(mesh, camera, dirs)[:, None]


def rays_from_near(
    mesh: Mesh, camera: Camera, origins: np.ndarray, dirs: np.ndarray, dist: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rays to points (:meth:`Camera.rays_to`: ``origins``, unit ``dirs``, distance ``dist`` to
    each point, all world units) started on the near plane, never past their point, with the
    distance shortened to match, when the mesh reaches the plane (:func:`reaches_near`): then
    clipped geometry hides nothing. Else ``(origins, dist)`` themselves (the same rays)."""
    if not reaches_near(mesh, camera):
        return origins, dist
    shift = np.clip(_near_shift(mesh, camera, dirs), 0.0, np.maximum(dist, 0.0))
    return origins + shift[:, None] * dirs, dist - shift


def plane_cuts(mesh: Mesh, camera: Camera, plane: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the plane at depth ``plane`` (world units) cuts the mesh's faces: ``(world (S, 2, 3)
    float64 end points, faces (S,) int64 the cut faces, sides (S, 2) int64 the face side, 0-2,
    each end lies on)``, one segment per face with corners on both sides of it (faces with a
    corner on the plane or cut at one point give none)."""
    empty = (np.zeros((0, 2, 3)), np.zeros(0, dtype=np.int64), np.zeros((0, 2), dtype=np.int64))
    if not _reaches(mesh, camera, plane):
        return empty
    z = camera.depth(mesh.vertices)[mesh.faces] - plane  # (F, 3)
    cross = np.flatnonzero((z.min(axis=1) < 0) & (z.max(axis=1) > 0))
    if len(cross) == 0:
        return empty
    f = mesh.faces[cross]
    zc = z[cross]
    zn = np.roll(zc, -1, axis=1)
    hit = (zc < 0) != (zn < 0)  # side k (corner k -> k + 1) crosses the plane
    rows = np.flatnonzero(hit.sum(axis=1) == 2)
    if len(rows) == 0:
        return empty
    f, zc, zn, hit = f[rows], zc[rows], zn[rows], hit[rows]
    side = np.argsort(~hit, axis=1, kind="stable")[:, :2]  # the two crossed sides
    pick = np.arange(len(rows))[:, None]
    z0, z1 = zc[pick, side], zn[pick, side]
    t = z0 / (z0 - z1)  # both sides cross: z0 and z1 have opposite signs
    v0 = f[pick, side]
    v1 = f[pick, (side + 1) % 3]
    V = mesh.vertices
    world = V[v0] + t[..., None] * (V[v1] - V[v0])  # (S, 2, 3)
    return world, cross[rows].astype(np.int64), side.astype(np.int64)


def near_cuts(mesh: Mesh, camera: Camera) -> NearCuts:
    """The segments where the plane just beyond the near plane cuts the mesh's faces (see the
    module docstring). Faces with a corner on the plane or cut at one point give no segment."""
    world, faces, sides = plane_cuts(mesh, camera, mesh.near_depth * (1.0 + CUT_MARGIN))
    edges = mesh.face_edges[faces[:, None], sides]
    return NearCuts(world, faces, edges.astype(np.int64))
