"""Spatial order for meshes whose vertices and faces come in no spatial order.

Every stage reads vertices and faces by index: gathers of face corners, the topology's sorts,
the Embree build and the rays cast along the edges. When consecutive indices are near in space
those reads stay in the caches; when a file lists its vertices and faces in random order (some
exporters and soups do) every read misses, and the whole render of a 1.31M-face mesh takes
about 1.4x as long (Embree's rays alone 3.3x). :func:`spatially_ordered` puts such a mesh in
order before cleaning: vertices by their Morton (Z-order) code, faces by their smallest new
vertex index. The triangles, their winding and their materials and parts are the same; only
the numbering changes. A mesh already in a spatial order, or too small for the caches to
matter, is returned as it is, so its drawing stays byte for byte the same.
"""

from __future__ import annotations

import numpy as np

from lineart.core.sorting import argsort_keys, bits_for
from lineart.core.vectors import column_bounds
from lineart.mesh.model import Mesh

#: Meshes with fewer faces are left as they are (their arrays fit in the caches).
ORDER_MIN_FACES = 1 << 16
#: A mesh is out of order when the median distance between consecutive faces' centroids, or
#: between consecutive vertices, exceeds this fraction of the sampled points' box diagonal. In
#: file order the bench and shared meshes measure 0.0015-0.012 (the bumpy spheres), 0.004 (the
#: CAD plate), 0.002 (the glTF scan); the 1.31M sphere shuffled 0.38.
INCOHERENT_STEP = 0.05
#: Consecutive runs sampled per array, and their length.
SAMPLE_RUNS, SAMPLE_LENGTH = 8, 1024


def _sample(n: int) -> np.ndarray:
    """Indices of :data:`SAMPLE_RUNS` evenly spaced runs of consecutive items of ``n``."""
    length = min(SAMPLE_LENGTH, n)
    starts = np.linspace(0, n - length, SAMPLE_RUNS).astype(np.int64)
    return (starts[:, None] + np.arange(length)[None, :]).reshape(-1)


def order_step(mesh: Mesh) -> float:
    """How far apart consecutive items lie: the larger of the median distance between the
    centroids of consecutive faces and between consecutive vertices, over the diagonal of the
    sampled points' box (sampled in :data:`SAMPLE_RUNS` runs spread over the indices, so that
    it costs about a millisecond at any size; 0 for an empty mesh)."""
    V, F = mesh.vertices, mesh.faces
    if len(F) < 2 or len(V) < 2:
        return 0.0
    f = np.take(F, _sample(len(F)), axis=0)
    first = np.take(V, f[:, 0], axis=0)
    corners = first + np.take(V, f[:, 1], axis=0)
    corners += np.take(V, f[:, 2], axis=0)
    points = np.take(V, _sample(len(V)), axis=0)
    lo, hi = _box(np.concatenate([first, points]))  # the sampled region's box (as a whole box)
    diag = float(np.linalg.norm(hi - lo))
    if not diag > 0:
        return 0.0
    steps = []
    for pts, weight in ((corners, 1.0 / 3.0), (points, 1.0)):
        d = np.diff(pts, axis=0)
        d *= d
        dist = np.sqrt(d[:, 0] + d[:, 1] + d[:, 2])
        dist = dist[np.isfinite(dist)]
        steps.append(weight * float(np.median(dist)) if len(dist) else 0.0)
    return max(steps) / diag


def _box(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-axis minimum and maximum of the finite coordinates of ``vertices`` (0 where none)."""
    lo, hi = column_bounds(vertices)
    for k in np.flatnonzero(~(np.isfinite(lo) & np.isfinite(hi))):  # NaN or infinite (unused)
        col = vertices[:, k]
        col = col[np.isfinite(col)]
        lo[k], hi[k] = (float(col.min()), float(col.max())) if len(col) else (0.0, 0.0)
    return lo, hi


def _spread_bits(x: np.ndarray) -> np.ndarray:
    """(N,) uint32 values below 1024 with their 10 bits moved to every third bit."""
    x = (x | (x << 16)) & np.uint32(0x030000FF)
    x = (x | (x << 8)) & np.uint32(0x0300F00F)
    x = (x | (x << 4)) & np.uint32(0x030C30C3)
    return np.asarray((x | (x << 2)) & np.uint32(0x09249249), dtype=np.uint32)


def _morton(vertices: np.ndarray) -> np.ndarray:
    """(V,) uint32 Morton codes of ``vertices`` quantized to 1024 steps per axis of their
    bounding box (non-finite coordinates count as the box's low corner)."""
    lo, hi = _box(vertices)
    extent = float((hi - lo).max())
    scale = 1023.0 / extent if extent > 0 else 0.0
    code = np.zeros(len(vertices), dtype=np.uint32)
    for k in range(3):
        with np.errstate(invalid="ignore"):
            q = np.nan_to_num((vertices[:, k] - lo[k]) * scale, nan=0.0, posinf=0.0, neginf=0.0)
        code |= _spread_bits(np.clip(q, 0, 1023).astype(np.uint32)) << np.uint32(k)
    return code


def spatially_ordered(mesh: Mesh) -> Mesh:
    """``mesh`` itself when it has fewer than :data:`ORDER_MIN_FACES` faces or is already in a
    spatial order (:func:`order_step` at most :data:`INCOHERENT_STEP`); otherwise the same
    triangles renumbered: vertices in Morton order (stable: equal codes keep their order), faces
    by their smallest new vertex index (stable), each face's corners in the same cyclic order,
    with its material and part. Deterministic."""
    if mesh.n_faces < ORDER_MIN_FACES or order_step(mesh) <= INCOHERENT_STEP:
        return mesh
    by_code = argsort_keys(_morton(mesh.vertices), 30)  # stable, as np.argsort(kind="stable")
    new_index = np.empty(len(by_code), dtype=np.int64)
    new_index[by_code] = np.arange(len(by_code))
    faces = np.take(new_index, mesh.faces)
    first = np.minimum(np.minimum(faces[:, 0], faces[:, 1]), faces[:, 2])
    by_face = argsort_keys(first, bits_for(len(by_code)))
    return Mesh(
        np.take(mesh.vertices, by_code, axis=0),
        np.take(faces, by_face, axis=0),
        np.take(mesh.face_material, by_face),
        np.take(mesh.part, by_face),
        mesh.materials,
        up_axis=mesh.up_axis,
        name=mesh.name,
        report=mesh.report,
    )


__all__ = ["spatially_ordered", "order_step", "ORDER_MIN_FACES", "INCOHERENT_STEP"]
