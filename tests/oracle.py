"""Independent per-pixel reference ("oracle") for lineart's line drawings.

This module implements ``ORACLE.md (the project brief)`` with the camera convention of
``CAMERA.md``. It shares **no** code with the ``lineart`` package: it loads the mesh
with trimesh itself, casts one ray per pixel centre with Embree (``embreex``), and decides per pair
of adjacent pixels whether a person would see a line between them.

Public API
----------
* :class:`Camera`, :func:`camera_from_dict` -- the CAMERA.md camera (JSON dict form).
* :func:`generate_rays` -- one ray per pixel centre ``(i + 0.5, j + 0.5)``.
* :class:`OracleMesh`, :func:`load_mesh` -- a flattened triangle mesh with per-face material ids.
* :func:`cast_pixels` -- per pixel hit face / hit point / depth / normal (:class:`PixelHits`).
* :func:`reference_lines` -- the boolean (H, W) reference line image.
* :func:`rasterize_lines` -- the visible line layers of an SVG as a boolean (H, W) image.
* :func:`compare` -- precision / recall / F1 of a drawing against the reference.
* :func:`overlay` -- an RGB picture of the agreement, for looking at disagreements.

Units and shapes: world units for positions and depths, pixels for image coordinates, degrees for
angles given by the user. Images are indexed ``[row, column] = [j, i]`` with row 0 at the top,
exactly like CAMERA.md's image coordinates (pixel ``(i, j)`` covers ``[i, i+1) x [j, j+1)``).

Interpretations of ORACLE.md made here (kept in one place so they can be argued with):

* **Two-sided normals.** The crease test and the coplanarity test compare face normals turned
  towards the viewer: ``n`` is flipped when ``n . ray_dir > 0``. A mesh with inconsistent winding
  (``blobby-shuffled.off`` has randomly flipped faces) therefore draws no line at a flipped face.
  Only the "back-to-back coincident faces" test uses the faces' own (raw) normals, since
  "opposite normals" means nothing for two-sided ones.
* **Sharing a vertex** is decided by vertex *position*, welded within a tiny relative tolerance
  (:data:`WELD_TOLERANCE` of the bounding-box diagonal), because STL and similar files are
  triangle soups without shared vertex indices.
* **Overlapping copies.** ORACLE.md suppresses the line between coplanar faces of different
  materials that "share no vertex" (overlapping copies that z-fight). An exact duplicate of a
  triangle (all three vertex positions shared) is an overlapping copy too, so it is treated the
  same way. (Copies of a whole subdivided patch at identical positions still draw material lines
  where a face meets the *neighbour's* copy, which shares an edge with it: that is the letter of
  ORACLE.md and is not second-guessed here.)
* **Back-to-back coincident faces** are recognised as ORACLE.md states them: raw normals opposite
  within :data:`COPLANAR_DEG` and the surface continuous; no vertex condition.
* **Near plane.** Rays start on the near plane, at depth ``1e-4 x`` the bounding-sphere diameter
  (sphere centre = box centre, radius = largest vertex distance from it), so geometry in front of
  it is clipped as CAMERA.md requires.
"""

from __future__ import annotations

import io
import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

import numpy as np
import trimesh
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

__all__ = [
    "Camera",
    "camera_from_dict",
    "generate_rays",
    "OracleMesh",
    "load_mesh",
    "PixelHits",
    "cast_pixels",
    "reference_lines",
    "rasterize_lines",
    "compare",
    "overlay",
    "CONTINUITY_FOOTPRINTS",
    "COPLANAR_DEG",
    "WELD_TOLERANCE",
    "NEAR_FACTOR",
    "ALPHA_THRESHOLD",
    "LINE_LAYERS",
]

#: Continuity tolerance of ORACLE.md, in pixel footprints.
CONTINUITY_FOOTPRINTS = 6.0
#: Two normals within this angle (degrees) are "coplanar" (ORACLE.md's 0.8 degrees).
COPLANAR_DEG = 0.8
#: Vertices closer than this fraction of the bounding-box diagonal are the same vertex.
WELD_TOLERANCE = 1e-7
#: Near plane depth as a fraction of the bounding-sphere diameter (CAMERA.md).
NEAR_FACTOR = 1e-4
#: A rasterized pixel counts as drawn when its alpha exceeds this fraction (see rasterize_lines).
ALPHA_THRESHOLD = 0.25
#: The visible line layers of a lineart SVG.
LINE_LAYERS: tuple[str, ...] = ("silhouette", "border", "crease", "material", "intersection")

MeshSource = Union[str, Path, "OracleMesh", trimesh.Trimesh, trimesh.Scene]


# --------------------------------------------------------------------------------------------
# Camera
# --------------------------------------------------------------------------------------------


def _normalize(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    if not np.isfinite(n) or n == 0.0:
        raise ValueError(f"cannot normalize vector {v!r}")
    return v / n


@dataclass(frozen=True)
class Camera:
    """A CAMERA.md camera.

    ``eye``, ``target``, ``up`` are (3,) float64 world vectors; exactly one of ``fov_deg``
    (full vertical field of view, degrees) and ``ortho_height`` (world height of the image) is set;
    ``width`` and ``height`` are the image size in pixels.
    """

    eye: np.ndarray
    target: np.ndarray
    up: np.ndarray
    fov_deg: float | None
    ortho_height: float | None
    width: int
    height: int

    def __post_init__(self) -> None:
        if (self.fov_deg is None) == (self.ortho_height is None):
            raise ValueError("exactly one of fov_deg and ortho_height must be set")
        if self.width <= 0 or self.height <= 0:
            raise ValueError("width and height must be positive")

    @property
    def ortho(self) -> bool:
        """True for an orthographic camera."""
        return self.ortho_height is not None

    @property
    def forward(self) -> np.ndarray:
        """(3,) unit view direction ``f = normalize(target - eye)``."""
        return _normalize(self.target - self.eye)

    @property
    def right(self) -> np.ndarray:
        """(3,) unit ``r = normalize(f x up)``."""
        return _normalize(np.cross(self.forward, self.up))

    @property
    def true_up(self) -> np.ndarray:
        """(3,) unit ``u = r x f``."""
        return np.cross(self.right, self.forward)

    @property
    def scale(self) -> float:
        """CAMERA.md's ``s``: pixels per unit of ``x/z`` (perspective) or per world unit (ortho)."""
        if self.ortho_height is not None:
            return self.height / float(self.ortho_height)
        assert self.fov_deg is not None
        return (self.height / 2.0) / math.tan(math.radians(self.fov_deg) / 2.0)

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project (N, 3) world points: returns ((N, 2) pixel coordinates px, py; (N,) depth z)."""
        d = np.asarray(points, dtype=np.float64) - self.eye
        x, y, z = d @ self.right, d @ self.true_up, d @ self.forward
        s = self.scale
        if self.ortho:
            px, py = self.width / 2.0 + s * x, self.height / 2.0 - s * y
        else:
            with np.errstate(divide="ignore", invalid="ignore"):
                px, py = self.width / 2.0 + s * x / z, self.height / 2.0 - s * y / z
        return np.stack([px, py], axis=-1), z


def camera_from_dict(data: Mapping[str, Any] | Camera) -> Camera:
    """Build a :class:`Camera` from the CAMERA.md JSON dict (keys eye, target, up, fov_deg,
    ortho_height, width, height). A :class:`Camera` is returned unchanged."""
    if isinstance(data, Camera):
        return data
    fov = data.get("fov_deg")
    ortho = data.get("ortho_height")
    return Camera(
        eye=np.asarray(data["eye"], dtype=np.float64).reshape(3),
        target=np.asarray(data["target"], dtype=np.float64).reshape(3),
        up=np.asarray(data["up"], dtype=np.float64).reshape(3),
        fov_deg=None if fov is None else float(fov),
        ortho_height=None if ortho is None else float(ortho),
        width=int(data["width"]),
        height=int(data["height"]),
    )


def generate_rays(camera: Camera | Mapping[str, Any], near: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """One ray per pixel centre ``(i + 0.5, j + 0.5)``.

    Returns ``(origins, directions)``, both (H, W, 3) float64; directions are unit vectors.
    Perspective rays leave the eye, orthographic rays are parallel to ``f`` and start on the eye's
    plane. Every origin is then moved along its ray to depth ``near`` (world units, ``z = d.f``),
    which clips geometry in front of the near plane.
    """
    cam = camera_from_dict(camera)
    f, r, u, s = cam.forward, cam.right, cam.true_up, cam.scale
    px = np.arange(cam.width, dtype=np.float64) + 0.5
    py = np.arange(cam.height, dtype=np.float64) + 0.5
    xc = ((px - cam.width / 2.0) / s)[None, :, None]  # (1, W, 1)
    yc = (-(py - cam.height / 2.0) / s)[:, None, None]  # (H, 1, 1)
    shape = (cam.height, cam.width, 3)
    if cam.ortho:
        origins = cam.eye + xc * r + yc * u + near * f
        origins = np.broadcast_to(origins, shape).copy()
        directions = np.broadcast_to(f, shape).copy()
    else:
        d = xc * r + yc * u + f  # depth component is exactly 1
        d = np.broadcast_to(d, shape)
        norm = np.linalg.norm(d, axis=-1, keepdims=True)
        directions = d / norm
        # depth along a unit direction is t * (dir . f) = t / norm
        origins = cam.eye + directions * (near * norm)
    return origins, directions


# --------------------------------------------------------------------------------------------
# Mesh
# --------------------------------------------------------------------------------------------


def _material_key(geom: trimesh.Trimesh) -> tuple[str, tuple[int, ...]] | None:
    """(name, RGBA colour) of a geometry's material, or None when it has no material."""
    visual = getattr(geom, "visual", None)
    mat = getattr(visual, "material", None) if visual is not None else None
    if mat is None:
        return None
    colour: Any = None
    if isinstance(mat, trimesh.visual.material.PBRMaterial):
        colour = mat.baseColorFactor
    elif isinstance(mat, trimesh.visual.material.SimpleMaterial):
        colour = mat.diffuse
    if colour is None:
        colour = getattr(mat, "main_color", None)
    rgba: tuple[int, ...] = ()
    if colour is not None:
        c = np.asarray(colour).reshape(-1)
        if c.dtype.kind == "f" and c.size and float(c.max()) <= 1.0:
            c = c * 255.0  # float colours in [0, 1]
        rgba = tuple(int(round(float(x))) for x in c)
    return (str(getattr(mat, "name", None)), rgba)


@dataclass
class OracleMesh:
    """A flattened triangle mesh for the oracle.

    * ``vertices``: (V, 3) float64 world positions;
    * ``faces``: (F, 3) int64 vertex indices;
    * ``face_material``: (F,) int64 material id (equal ids = same (name, colour) material; all
      faces without a material share one id).

    Derived (computed on construction): ``face_normals`` (F, 3) float64 unit raw normals (zero for
    degenerate faces), ``weld`` (F, 3) int64 vertex ids after welding by position, the bounding-box
    centre/diagonal and the bounding-sphere radius.
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_material: np.ndarray
    face_normals: np.ndarray = field(init=False)
    weld: np.ndarray = field(init=False)
    center: np.ndarray = field(init=False)
    diagonal: float = field(init=False)
    radius: float = field(init=False)
    _embree: Any = field(init=False, default=None, repr=False)

    def __post_init__(self) -> None:
        self.vertices = np.ascontiguousarray(self.vertices, dtype=np.float64).reshape(-1, 3)
        self.faces = np.ascontiguousarray(self.faces, dtype=np.int64).reshape(-1, 3)
        self.face_material = np.asarray(self.face_material, dtype=np.int64).reshape(-1)
        if self.face_material.shape[0] != self.faces.shape[0]:
            raise ValueError("face_material must have one entry per face")
        used = self.vertices[np.unique(self.faces)] if len(self.faces) else np.zeros((1, 3))
        lo, hi = used.min(axis=0), used.max(axis=0)
        self.center = (lo + hi) / 2.0
        self.diagonal = float(np.linalg.norm(hi - lo)) or 1.0
        self.radius = float(np.linalg.norm(used - self.center, axis=1).max())
        tri = self.vertices[self.faces]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        length = np.linalg.norm(n, axis=1, keepdims=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            self.face_normals = np.where(length > 0, n / length, 0.0)
        self.weld = self._weld_by_position()

    @classmethod
    def from_arrays(
        cls, vertices: np.ndarray, faces: np.ndarray, face_material: np.ndarray | None = None
    ) -> OracleMesh:
        """Build from (V, 3) vertices, (F, 3) faces and optional (F,) material ids (default 0)."""
        faces = np.asarray(faces).reshape(-1, 3)
        mats = np.zeros(len(faces), dtype=np.int64) if face_material is None else face_material
        return cls(vertices=np.asarray(vertices), faces=faces, face_material=np.asarray(mats))

    def _weld_by_position(self) -> np.ndarray:
        """(F, 3) int64: vertex ids where vertices within WELD_TOLERANCE x diagonal are one."""
        nv = len(self.vertices)
        if nv == 0:
            return self.faces.copy()
        tree = cKDTree(self.vertices)
        pairs = tree.query_pairs(WELD_TOLERANCE * self.diagonal, output_type="ndarray")
        graph = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])), shape=(nv, nv))
        _, labels = connected_components(graph, directed=False)
        return labels.astype(np.int64)[self.faces]

    # ---- ray casting -------------------------------------------------------------------------

    def _scene(self) -> Any:
        """The Embree scene (built once), in the frame ``(p - center) / diagonal`` (float32)."""
        if self._embree is None:
            from embreex import rtcore_scene
            from embreex.mesh_construction import TriangleMesh

            scene = rtcore_scene.EmbreeScene()
            if len(self.faces):
                local = ((self.vertices - self.center) / self.diagonal).astype(np.float32)
                TriangleMesh(scene=scene, vertices=local, indices=self.faces.astype(np.int32))
            self._embree = scene
        return self._embree

    def intersect(self, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cast (N, 3) rays (unit directions, world units).

        Returns ``(face, points)``: (N,) int64 hit face index (-1 for a miss) and (N, 3) float64
        hit points (NaN for a miss). The hit point is recomputed in float64 as the intersection of
        the ray with the hit face's plane; where that is ill-conditioned (grazing ray) or disagrees
        with Embree, Embree's barycentric point is used instead.
        """
        origins = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
        directions = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        n_rays = len(origins)
        points = np.full((n_rays, 3), np.nan)
        if n_rays == 0 or len(self.faces) == 0:
            return np.full(n_rays, -1, dtype=np.int64), points
        local_o = ((origins - self.center) / self.diagonal).astype(np.float32)
        res = self._scene().run(local_o, directions.astype(np.float32), output=1)
        face = res["primID"].astype(np.int64)
        hit = face >= 0
        fh = face[hit]
        o, d = origins[hit], directions[hit]
        tri = self.vertices[self.faces[fh]]
        bu = res["u"][hit].astype(np.float64)[:, None]
        bv = res["v"][hit].astype(np.float64)[:, None]
        p_bary = (1.0 - bu - bv) * tri[:, 0] + bu * tri[:, 1] + bv * tri[:, 2]
        t_embree = res["tfar"][hit].astype(np.float64) * self.diagonal
        n = self.face_normals[fh]
        nd = np.einsum("ij,ij->i", n, d)
        with np.errstate(divide="ignore", invalid="ignore"):
            t_plane = np.einsum("ij,ij->i", n, tri[:, 0] - o) / nd
        good = (np.abs(nd) > 1e-6) & (np.abs(t_plane - t_embree) < 1e-4 * self.diagonal)
        points[hit] = np.where(good[:, None], o + t_plane[:, None] * d, p_bary)
        return face, points


def load_mesh(source: MeshSource) -> OracleMesh:
    """Load a mesh file (or take a trimesh Trimesh / Scene) as an :class:`OracleMesh`.

    Files are read with ``trimesh.load_scene(path, process=False)``; every geometry instance of
    the scene graph is flattened into world coordinates with its node transform. Materials are
    distinct (name, base colour) pairs: ``SimpleMaterial.diffuse``, ``PBRMaterial.baseColorFactor``
    or else ``main_color``; geometries without a material all share one id. (An OBJ with several
    materials loads as several geometries, one per material.)
    """
    if isinstance(source, OracleMesh):
        return source
    if isinstance(source, trimesh.Trimesh):
        scene = trimesh.Scene(source)
    elif isinstance(source, trimesh.Scene):
        scene = source
    else:
        scene = trimesh.load_scene(str(source), process=False)
    verts: list[np.ndarray] = []
    faces: list[np.ndarray] = []
    mats: list[np.ndarray] = []
    material_ids: dict[Any, int] = {}
    offset = 0
    for node in scene.graph.nodes_geometry:
        transform, geom_name = scene.graph[node]
        geom = scene.geometry.get(geom_name)
        if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
            continue
        v = trimesh.transform_points(np.asarray(geom.vertices, dtype=np.float64), transform)
        key = _material_key(geom)
        mid = material_ids.setdefault(key, len(material_ids))
        verts.append(v)
        faces.append(np.asarray(geom.faces, dtype=np.int64) + offset)
        mats.append(np.full(len(geom.faces), mid, dtype=np.int64))
        offset += len(v)
    if not faces:
        return OracleMesh.from_arrays(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
    return OracleMesh(vertices=np.vstack(verts), faces=np.vstack(faces), face_material=np.concatenate(mats))


# --------------------------------------------------------------------------------------------
# Per-pixel hits and the reference line image
# --------------------------------------------------------------------------------------------


@dataclass
class PixelHits:
    """What each pixel's ray hits. H, W = image height and width.

    * ``face``: (H, W) int64 hit face index, -1 for background;
    * ``point``: (H, W, 3) float64 world hit point (NaN for background);
    * ``depth``: (H, W) float64 camera depth ``z = (p - eye) . f`` (+inf for background);
    * ``normal``: (H, W, 3) float64 unit face normal turned towards the viewer (two-sided;
      zero for background);
    * ``origins``, ``directions``: (H, W, 3) float64 the rays (unit directions);
    * ``footprint``: (H, W) float64 world size of one pixel at the hit depth (depth / s for a
      perspective camera, 1 / s for an orthographic one; +inf for background).
    """

    face: np.ndarray
    point: np.ndarray
    depth: np.ndarray
    normal: np.ndarray
    origins: np.ndarray
    directions: np.ndarray
    footprint: np.ndarray


def cast_pixels(mesh: MeshSource, camera: Camera | Mapping[str, Any]) -> PixelHits:
    """Cast one ray per pixel centre of ``camera`` at ``mesh`` (see :class:`PixelHits`)."""
    m = load_mesh(mesh)
    cam = camera_from_dict(camera)
    near = NEAR_FACTOR * 2.0 * m.radius
    origins, directions = generate_rays(cam, near=near)
    h, w = cam.height, cam.width
    face, points = m.intersect(origins.reshape(-1, 3), directions.reshape(-1, 3))
    hit = face >= 0
    depth = np.full(h * w, np.inf)
    depth[hit] = (points[hit] - cam.eye) @ cam.forward
    normal = np.zeros((h * w, 3))
    n = m.face_normals[face[hit]]
    flip = np.einsum("ij,ij->i", n, directions.reshape(-1, 3)[hit]) > 0
    n[flip] *= -1.0
    normal[hit] = n
    if cam.ortho:
        footprint = np.where(hit, 1.0 / cam.scale, np.inf)
    else:
        footprint = depth / cam.scale
    return PixelHits(
        face=face.reshape(h, w),
        point=points.reshape(h, w, 3),
        depth=depth.reshape(h, w),
        normal=normal.reshape(h, w, 3),
        origins=origins,
        directions=directions,
        footprint=footprint.reshape(h, w),
    )


def _plane_continuous(
    n_a: np.ndarray, p_a: np.ndarray, o_b: np.ndarray, d_b: np.ndarray, p_b: np.ndarray, fp_b: np.ndarray
) -> np.ndarray:
    """(K,) bool: the plane (n_a, p_a), intersected with ray (o_b, d_b), lands within
    CONTINUITY_FOOTPRINTS footprints ``fp_b`` of the hit point ``p_b``. All inputs (K, 3) / (K,)."""
    nd = np.einsum("ij,ij->i", n_a, d_b)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_plane = np.einsum("ij,ij->i", n_a, p_a - o_b) / nd
    t_hit = np.einsum("ij,ij->i", p_b - o_b, d_b)
    # both points lie on ray b (unit direction), so their distance is |t_plane - t_hit|
    ok = np.abs(t_plane - t_hit) <= CONTINUITY_FOOTPRINTS * fp_b
    return ok & np.isfinite(t_plane)


def _pair_lines(m: OracleMesh, hits: PixelHits, a: np.ndarray, b: np.ndarray, cos_crease: float) -> np.ndarray:
    """(K,) bool: whether the pixel pairs (a[k], b[k]) (flat pixel indices with different face
    ids) get a line, per ORACLE.md's table."""
    face = hits.face.reshape(-1)
    fa, fb = face[a], face[b]
    line = np.ones(len(a), dtype=bool)  # background/outline: always
    both = (fa >= 0) & (fb >= 0)
    idx = np.nonzero(both)[0]
    if len(idx) == 0:
        return line
    ia, ib = a[idx], b[idx]
    fa, fb = fa[idx], fb[idx]
    pts = hits.point.reshape(-1, 3)
    org = hits.origins.reshape(-1, 3)
    dirs = hits.directions.reshape(-1, 3)
    fps = hits.footprint.reshape(-1)
    nrm = hits.normal.reshape(-1, 3)
    raw_a, raw_b = m.face_normals[fa], m.face_normals[fb]
    continuous = _plane_continuous(raw_a, pts[ia], org[ib], dirs[ib], pts[ib], fps[ib]) | _plane_continuous(
        raw_b, pts[ib], org[ia], dirs[ia], pts[ia], fps[ia]
    )
    cos_coplanar = math.cos(math.radians(COPLANAR_DEG))
    dot2 = np.einsum("ij,ij->i", nrm[ia], nrm[ib])  # two-sided normals
    dot_raw = np.einsum("ij,ij->i", raw_a, raw_b)
    diff_mat = m.face_material[fa] != m.face_material[fb]
    wa, wb = m.weld[fa], m.weld[fb]
    shared = (wa[:, :, None] == wb[:, None, :]).any(axis=2).sum(axis=1)
    copy = (dot2 >= cos_coplanar) & ((shared == 0) | (shared == 3)) & diff_mat
    back_to_back = dot_raw <= -cos_coplanar
    crease = dot2 <= cos_crease + 1e-12
    cont_line = (crease | diff_mat) & ~copy & ~back_to_back
    line[idx] = ~continuous | cont_line
    return line


def reference_lines(
    mesh: MeshSource, camera: Camera | Mapping[str, Any], crease_deg: float = 60.0, hits: PixelHits | None = None
) -> np.ndarray:
    """The reference line image of ORACLE.md: (H, W) bool, True on line pixels.

    For every horizontally or vertically adjacent pixel pair with different hit faces: a line
    against the background always; a line at an occluding contour (surface not continuous)
    always; on a continuous surface a line when the two-sided normals differ by at least
    ``crease_deg`` degrees or the materials differ, except for overlapping coplanar copies of
    different material and back-to-back coincident faces (see the module docstring). The line
    pixel is the nearer of the two (the hit one against the background). ``hits`` may pass a
    precomputed :func:`cast_pixels` result for the same mesh and camera.
    """
    m = load_mesh(mesh)
    cam = camera_from_dict(camera)
    if hits is None:
        hits = cast_pixels(m, cam)
    h, w = cam.height, cam.width
    face = hits.face
    depth = hits.depth.reshape(-1)
    out = np.zeros(h * w, dtype=bool)
    index = np.arange(h * w, dtype=np.int64).reshape(h, w)
    cos_crease = math.cos(math.radians(crease_deg))
    for fa, fb, ia, ib in (
        (face[:, :-1], face[:, 1:], index[:, :-1], index[:, 1:]),  # horizontal pairs
        (face[:-1, :], face[1:, :], index[:-1, :], index[1:, :]),  # vertical pairs
    ):
        sel = fa != fb
        a, b = ia[sel], ib[sel]
        line = _pair_lines(m, hits, a, b, cos_crease)
        a, b = a[line], b[line]
        a_nearer = depth[a] <= depth[b]
        out[a[a_nearer]] = True
        out[b[~a_nearer]] = True
    return out.reshape(h, w)


# --------------------------------------------------------------------------------------------
# Rasterizing a drawing
# --------------------------------------------------------------------------------------------

_INKSCAPE_NS = "http://www.inkscape.org/namespaces/inkscape"
_SVG_NS = "http://www.w3.org/2000/svg"
_SHAPES = ("path", "line", "polyline", "polygon", "rect", "circle", "ellipse")
_CONTAINERS = ("svg", "g", "a", "switch")
#: Presentation attributes removed from every kept element before forcing the line style.
_STRIP_ATTRS = (
    "style",
    "class",
    "opacity",
    "fill",
    "fill-opacity",
    "stroke",
    "stroke-width",
    "stroke-opacity",
    "stroke-dasharray",
    "stroke-dashoffset",
    "stroke-linecap",
    "stroke-linejoin",
    "stroke-miterlimit",
    "display",
    "visibility",
    "filter",
    "mask",
    "marker-start",
    "marker-mid",
    "marker-end",
    "vector-effect",
)
#: User style sheet passed to resvg on top of the attribute rewrite (resvg honours !important).
_STYLE_SHEET = (
    ", ".join(_SHAPES) + " { stroke: black !important; stroke-width: 1px !important; stroke-opacity: 1 !important;"
    " fill: none !important; stroke-dasharray: none !important; opacity: 1 !important;"
    " marker-start: none !important; marker-mid: none !important; marker-end: none !important; }"
    " g, svg, a, switch { opacity: 1 !important; }"
)


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def _is_layer(el: ET.Element) -> bool:
    return _local(el.tag) == "g" and el.get(f"{{{_INKSCAPE_NS}}}groupmode") == "layer"


def _prune(el: ET.Element, layers: frozenset[str], inside: bool) -> bool:
    """Prune ``el``'s subtree in place; return whether ``el`` itself is kept.

    Kept: layer groups whose label is in ``layers`` (with their content, less nested layers not
    in ``layers``), the containers leading to them, and ``defs``/``clipPath`` definitions.
    Everything drawable outside a kept layer, ``<style>`` sheets and other layers are dropped.
    """
    name = _local(el.tag)
    if name in ("defs", "clipPath"):
        return True
    if name == "style":
        return False
    if _is_layer(el):
        if el.get(f"{{{_INKSCAPE_NS}}}label") not in layers:
            return False
        inside = True
    if name in _CONTAINERS or _is_layer(el):
        for child in list(el):
            if not _prune(child, layers, inside):
                el.remove(child)
        if name == "svg" and not inside:
            return True
        return inside or len(el) > 0
    return inside and name in _SHAPES


def rasterize_lines(svg_text: str, width: int, height: int, layers: Iterable[str] = LINE_LAYERS) -> np.ndarray:
    """Rasterize the line layers ``layers`` of an SVG as a (height, width) bool image.

    The SVG's layers are Inkscape layer groups (``<g inkscape:groupmode="layer"
    inkscape:label="NAME">``); every layer whose label is not in ``layers`` (hidden lines, tones,
    hatching, ...) and every drawable outside a kept layer is removed. Every kept shape is then
    drawn black, 1 px (user unit) wide, without fill, dashes, markers or opacity: the presentation
    attributes are rewritten in the parsed tree and, on top, a ``!important`` user style sheet is
    passed to resvg. The document is rendered at ``width`` x ``height`` pixels (for pixel-mode
    SVGs the viewBox is ``0 0 width height``, so one user unit is one pixel) with anti-aliasing,
    and a pixel counts as drawn when its alpha exceeds :data:`ALPHA_THRESHOLD` (0.25): a 1 px
    stroke centred on a pixel row covers that row fully and nothing else; one on a pixel boundary
    covers two rows at 50 %, both drawn; a diagonal stroke drops only its faint corner pixels.
    """
    import resvg_py
    from PIL import Image

    ET.register_namespace("", _SVG_NS)
    ET.register_namespace("inkscape", _INKSCAPE_NS)
    ET.register_namespace("sodipodi", "http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd")
    ET.register_namespace("xlink", "http://www.w3.org/1999/xlink")
    root = ET.fromstring(svg_text)
    _prune(root, frozenset(layers), inside=False)
    for el in root.iter():
        if _local(el.tag) in ("defs", "clipPath"):
            continue
        for attr in _STRIP_ATTRS:
            el.attrib.pop(attr, None)
        if _local(el.tag) in _SHAPES:
            el.set("stroke", "black")
            el.set("stroke-width", "1")
            el.set("fill", "none")
    root.set("width", str(int(width)))
    root.set("height", str(int(height)))
    text = ET.tostring(root, encoding="unicode")
    png = resvg_py.svg_to_bytes(svg_string=text, style_sheet=_STYLE_SHEET, width=int(width), height=int(height))
    img = Image.open(io.BytesIO(bytes(png))).convert("RGBA")
    alpha = np.asarray(img, dtype=np.uint8)[..., 3]
    if alpha.shape != (height, width):
        raise ValueError(f"resvg produced {alpha.shape[::-1]}, expected {(width, height)}")
    return alpha > ALPHA_THRESHOLD * 255.0


# --------------------------------------------------------------------------------------------
# Comparison
# --------------------------------------------------------------------------------------------


def _distance_to(mask: np.ndarray) -> np.ndarray:
    """(H, W) float64 Euclidean distance (pixels) from each pixel to the nearest True of mask
    (+inf everywhere when mask is empty)."""
    if not mask.any():
        return np.full(mask.shape, np.inf)
    return ndimage.distance_transform_edt(~mask)


def compare(drawn: np.ndarray, reference: np.ndarray, tol: float = 1.5) -> dict[str, float]:
    """Precision, recall and F1 of ``drawn`` against ``reference`` (both (H, W) bool).

    precision = share of drawn pixels within ``tol`` px of a reference pixel; recall = share of
    reference pixels within ``tol`` px of a drawn pixel; f1 = their harmonic mean. Empty images:
    nothing drawn gives precision 1 (no false line), nothing to find gives recall 1; both empty
    gives 1, 1, 1, and f1 is 0 when precision + recall is 0.
    """
    drawn = np.asarray(drawn, dtype=bool)
    reference = np.asarray(reference, dtype=bool)
    if drawn.shape != reference.shape:
        raise ValueError(f"shape mismatch: drawn {drawn.shape} vs reference {reference.shape}")
    n_drawn, n_ref = int(drawn.sum()), int(reference.sum())
    precision = float((_distance_to(reference)[drawn] <= tol).mean()) if n_drawn else 1.0
    recall = float((_distance_to(drawn)[reference] <= tol).mean()) if n_ref else 1.0
    f1 = 2.0 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0
    return {"precision": precision, "recall": recall, "f1": f1}


def overlay(drawn: np.ndarray, reference: np.ndarray, tol: float = 1.5) -> np.ndarray:
    """(H, W, 3) uint8 RGB picture of the comparison on white: reference pixels with no drawn
    pixel within ``tol`` (misses) red, drawn pixels with no reference pixel within ``tol``
    (false lines) blue, all other drawn or reference pixels (agreement) black."""
    drawn = np.asarray(drawn, dtype=bool)
    reference = np.asarray(reference, dtype=bool)
    img = np.full(drawn.shape + (3,), 255, dtype=np.uint8)
    miss = reference & (_distance_to(drawn) > tol)
    extra = drawn & (_distance_to(reference) > tol)
    img[(drawn | reference) & ~miss & ~extra] = (0, 0, 0)
    img[miss] = (255, 0, 0)
    img[extra] = (0, 0, 255)
    return img


# --------------------------------------------------------------------------------------------
# Tones (ORACLE.md, "Tones")
# --------------------------------------------------------------------------------------------


def camera_direction(camera: Camera | Mapping[str, Any], v: Iterable[float]) -> np.ndarray:
    """A direction in CAMERA.md's camera frame (x = r right, y = u up, z = -f towards the
    viewer) -> (3,) unit world vector."""
    cam = camera_from_dict(camera)
    x, y, z = (float(c) for c in v)
    return _normalize(x * cam.right + y * cam.true_up - z * cam.forward)


def reference_tones(
    mesh: MeshSource,
    camera: Camera | Mapping[str, Any],
    light: Iterable[float],
    thresholds: Iterable[float],
    hits: PixelHits | None = None,
) -> np.ndarray:
    """The reference tone image: (H, W) int64, -1 for background, else the tone of the pixel's
    hit face: its normal turned towards the viewer (two-sided, as in :class:`PixelHits`),
    ``i = clip(n . L, 0, 1)`` with ``L`` the unit world direction ``light`` towards the light,
    tone = how many ``thresholds`` lie at or below ``i`` (0 = darkest)."""
    m = load_mesh(mesh)
    cam = camera_from_dict(camera)
    if hits is None:
        hits = cast_pixels(m, cam)
    L = _normalize(np.asarray(list(light), dtype=np.float64))
    th = np.sort(np.asarray(list(thresholds), dtype=np.float64))
    i = np.clip(hits.normal @ L, 0.0, 1.0)
    tone = (i[..., None] >= th).sum(axis=-1).astype(np.int64)
    return np.where(hits.face >= 0, tone, -1)


def rasterize_fill(svg_text: str, width: int, height: int, label: str) -> np.ndarray:
    """The filled area of the layer(s) labelled ``label`` (at any nesting depth, e.g. a tone
    sub-layer of the ``tones`` layer) as a (height, width) bool image: everything else is
    removed, every kept shape is filled black with its own ``fill-rule`` and no stroke, resvg
    renders at ``width`` x ``height`` and a pixel is filled when its alpha is at least 50 %."""
    import resvg_py
    from PIL import Image

    ET.register_namespace("", _SVG_NS)
    ET.register_namespace("inkscape", _INKSCAPE_NS)
    root = ET.fromstring(svg_text)
    keep = [el for el in root.iter() if _is_layer(el) and el.get(f"{{{_INKSCAPE_NS}}}label") == label]
    out = ET.Element(f"{{{_SVG_NS}}}svg", {k: v for k, v in root.attrib.items() if k in ("viewBox",)})
    out.set("width", str(int(width)))
    out.set("height", str(int(height)))
    for el in keep:
        g = ET.SubElement(out, f"{{{_SVG_NS}}}g")
        for child in el.iter():
            if _local(child.tag) in _SHAPES:
                shape = ET.SubElement(
                    g,
                    child.tag,
                    {
                        k: v
                        for k, v in child.attrib.items()
                        if k
                        in (
                            "d",
                            "points",
                            "x",
                            "y",
                            "width",
                            "height",
                            "cx",
                            "cy",
                            "r",
                            "rx",
                            "ry",
                            "x1",
                            "y1",
                            "x2",
                            "y2",
                        )
                    },
                )
                shape.set("fill", "black")
                shape.set("fill-rule", child.get("fill-rule", "nonzero"))
                shape.set("stroke", "none")
    text = ET.tostring(out, encoding="unicode")
    png = resvg_py.svg_to_bytes(svg_string=text, width=int(width), height=int(height))
    alpha = np.asarray(Image.open(io.BytesIO(bytes(png))).convert("RGBA"), dtype=np.uint8)[..., 3]
    if alpha.shape != (height, width):
        raise ValueError(f"resvg produced {alpha.shape[::-1]}, expected {(width, height)}")
    return alpha >= 128


def compare_tones(reference: np.ndarray, masks: list[np.ndarray], margin_px: float = 2.0) -> dict[str, float]:
    """Agreement of drawn tone masks with the reference tone image (ORACLE.md, "Tones").

    ``reference``: (H, W) int64 from :func:`reference_tones`; ``masks[k]``: (H, W) bool filled
    area of tone ``k``'s layer. Only pixels more than ``margin_px`` from a reference boundary
    (a pixel with a 4-neighbour of another tone, or of background: the outline) are counted.
    Returns ``agreement`` (share of counted object pixels that are filled by their own tone's
    layer and by no other), ``object_px`` (counted object pixels), ``background_px`` (counted
    background pixels), ``background_filled`` (share of those filled by any layer) and
    ``overlap_px`` (counted pixels filled by two or more layers)."""
    ref = np.asarray(reference)
    h, w = ref.shape
    boundary = np.zeros((h, w), dtype=bool)
    dh = ref[:, 1:] != ref[:, :-1]
    dv = ref[1:, :] != ref[:-1, :]
    boundary[:, 1:] |= dh
    boundary[:, :-1] |= dh
    boundary[1:, :] |= dv
    boundary[:-1, :] |= dv
    counted = _distance_to(boundary) > margin_px
    stack = np.stack([np.asarray(m, dtype=bool) for m in masks]) if masks else np.zeros((0, h, w), bool)
    n_filled = stack.sum(axis=0)
    obj = counted & (ref >= 0)
    bg = counted & (ref < 0)
    own = np.zeros((h, w), dtype=bool)
    for k in range(len(masks)):
        own |= (ref == k) & stack[k]
    good = obj & own & (n_filled == 1)
    n_obj, n_bg = int(obj.sum()), int(bg.sum())
    return {
        "agreement": float(good.sum() / n_obj) if n_obj else 1.0,
        "object_px": float(n_obj),
        "background_px": float(n_bg),
        "background_filled": float((bg & (n_filled > 0)).sum() / n_bg) if n_bg else 0.0,
        "overlap_px": float((counted & (n_filled > 1)).sum()),
    }


__all__ += ["camera_direction", "reference_tones", "rasterize_fill", "compare_tones"]
