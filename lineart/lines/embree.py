"""The Embree scene's triangles, handed to Embree without a per-element copy.

embreex's ``TriangleMesh`` copies every coordinate and index into Embree's buffers through
Python-level array indexing: about 1.1 µs per face, 1.45 s of a 1.31M-face mesh (the BVH build
after it takes 0.25 s). :func:`attach_triangles` instead gives Embree the numpy arrays themselves
as *shared* buffers (``rtcSetSharedGeometryBuffer``) through the C API of the very library
embreex has loaded, then commits the scene (the GIL is released while Embree builds, and kept
through the short calls). The rays are still traced by embreex (``EmbreeScene.run``): same
library, same scene, same BVH builder and flags, so the hits are bit-identical
(``tests/test_embree.py``).

The scene handle is read from the ``EmbreeScene`` object, whose C layout embreex declares in
``rtcore_scene.pxd`` (``scene_i``, ``is_committed``, ``device``). It is used only when it is
verified: a marker written to ``is_committed`` is found in the object at exactly one place, the
scene's own device object sits right after it, and the library file is one the process has
already mapped. Anything else (another platform, another embreex layout) falls back to
``TriangleMesh``, which gives the same scene more slowly.
"""

from __future__ import annotations

import ctypes
import glob
import os
from functools import cache
from typing import Any

import numpy as np

#: Embree 4 enum values (rtcore_common.h / rtcore_geometry.h / rtcore_buffer.h).
_GEOMETRY_TYPE_TRIANGLE = 0
_BUFFER_TYPE_INDEX = 0
_BUFFER_TYPE_VERTEX = 1
_FORMAT_UINT3 = 0x5003
_FORMAT_FLOAT3 = 0x9003
_MARKER = 0x5A17C0DE


def padded_vertices(vertices: np.ndarray) -> np.ndarray:
    """(V, 3) float32 C-contiguous copy of ``vertices`` whose buffer has one spare float after the
    last vertex: Embree reads vertices with 16-byte loads, so a shared vertex buffer must be
    readable 4 bytes past its end."""
    flat = np.zeros(3 * len(vertices) + 1, dtype=np.float32)
    out = flat[:-1].reshape(-1, 3)
    out[:] = vertices
    return out


@cache
def _library() -> Any | None:
    """The Embree 4 library embreex runs on, loaded by ctypes, or None (not found, not already
    mapped by this process, or missing a function)."""
    try:
        import embreex
        from embreex import rtcore_scene  # noqa: F401  (maps the library)
    except ImportError:  # pragma: no cover - embreex is a dependency
        return None
    root = os.path.dirname(os.path.dirname(os.path.abspath(embreex.__file__)))
    found = sorted(glob.glob(os.path.join(root, "embreex.libs", "libembree4*.so*")))
    try:
        with open("/proc/self/maps", encoding="utf-8") as maps:
            mapped = {line.split(None, 5)[-1].strip() for line in maps if "libembree4" in line}
    except OSError:  # not Linux
        return None
    paths = [p for p in found if os.path.realpath(p) in {os.path.realpath(m) for m in mapped}]
    if len(paths) != 1:
        return None
    try:
        # The short calls keep the GIL (PyDLL): a call that releases it has to win it back, up to
        # the switch interval (5 ms) when another thread runs Python meanwhile, as the first
        # view's classification does beside the build. Only the BVH build releases it (CDLL).
        lib: Any = ctypes.PyDLL(paths[0])
        lib.commit_scene_nogil = ctypes.CDLL(paths[0]).rtcCommitScene
        vp = ctypes.c_void_p
        lib.rtcGetSceneDevice.restype, lib.rtcGetSceneDevice.argtypes = vp, [vp]
        lib.rtcNewGeometry.restype, lib.rtcNewGeometry.argtypes = vp, [vp, ctypes.c_int]
        lib.rtcSetSharedGeometryBuffer.restype = None
        lib.rtcSetSharedGeometryBuffer.argtypes = [
            vp,
            ctypes.c_int,
            ctypes.c_uint,
            ctypes.c_int,
            vp,
            ctypes.c_size_t,
            ctypes.c_size_t,
            ctypes.c_size_t,
        ]
        lib.rtcCommitGeometry.restype, lib.rtcCommitGeometry.argtypes = None, [vp]
        lib.rtcAttachGeometry.restype, lib.rtcAttachGeometry.argtypes = ctypes.c_uint, [vp, vp]
        lib.rtcReleaseGeometry.restype, lib.rtcReleaseGeometry.argtypes = None, [vp]
        lib.rtcReleaseDevice.restype, lib.rtcReleaseDevice.argtypes = None, [vp]
        lib.commit_scene_nogil.restype, lib.commit_scene_nogil.argtypes = None, [vp]
        lib.rtcGetDeviceError.restype, lib.rtcGetDeviceError.argtypes = ctypes.c_int, [vp]
    except (OSError, AttributeError):
        return None
    return lib


def _scene_handle(scene: Any, device: Any) -> int | None:
    """The ``RTCScene`` of an uncommitted embreex ``EmbreeScene`` built on ``device``, or None
    when the object's layout is not the verified one (see the module docstring)."""
    size = type(scene).__basicsize__
    scene.is_committed = _MARKER
    try:
        raw = ctypes.string_at(id(scene), size)
    finally:
        scene.is_committed = 0
    words = np.frombuffer(raw[: size // 8 * 8], dtype=np.uint64)
    halves = np.frombuffer(raw[: size // 4 * 4], dtype=np.uint32)
    at = np.flatnonzero(halves == _MARKER)
    if len(at) != 1 or at[0] % 2 or not 3 <= at[0] // 2 < len(words) - 1:
        return None
    w = int(at[0] // 2)
    if int(words[w + 1]) != id(device) or int(words[w - 1]) == 0:  # device follows the flag
        return None
    return int(words[w - 1])


def attach_triangles(vertices: np.ndarray, faces: np.ndarray) -> tuple[Any, tuple[np.ndarray, ...]]:
    """A committed embreex ``EmbreeScene`` (robust flag, as embreex makes it) over one triangle
    mesh: ``vertices`` (V, 3) float32 from :func:`padded_vertices`, ``faces`` (F, 3) indices.

    Returns ``(scene, buffers)``: Embree reads ``buffers`` for as long as the scene lives, so the
    caller keeps them with it. Falls back to embreex's ``TriangleMesh`` (same scene, copied
    element by element) when the shared-buffer path is not available."""
    from embreex import rtcore, rtcore_scene

    tri = np.ascontiguousarray(faces, dtype=np.uint32)
    lib = _library()
    base = vertices.base if vertices.base is not None else vertices
    padded = (
        vertices.dtype == np.float32
        and vertices.flags.c_contiguous
        and isinstance(base, np.ndarray)
        and base.size == vertices.size + 1
    )
    if lib is not None and padded and len(tri):
        device = rtcore.EmbreeDevice()
        scene = rtcore_scene.EmbreeScene(device)
        handle = _scene_handle(scene, device)
        if handle is not None:
            dev = lib.rtcGetSceneDevice(handle)
            geom = lib.rtcNewGeometry(dev, _GEOMETRY_TYPE_TRIANGLE)
            lib.rtcSetSharedGeometryBuffer(
                geom, _BUFFER_TYPE_VERTEX, 0, _FORMAT_FLOAT3, vertices.ctypes.data, 0, 12, len(vertices)
            )
            lib.rtcSetSharedGeometryBuffer(geom, _BUFFER_TYPE_INDEX, 0, _FORMAT_UINT3, tri.ctypes.data, 0, 12, len(tri))
            lib.rtcCommitGeometry(geom)
            lib.rtcAttachGeometry(handle, geom)
            lib.rtcReleaseGeometry(geom)
            lib.commit_scene_nogil(handle)  # rtcCommitScene: the BVH build, with the GIL released
            error = lib.rtcGetDeviceError(dev)
            lib.rtcReleaseDevice(dev)
            if error == 0:
                scene.is_committed = 1  # embreex's run() must not commit again
                return scene, (vertices, tri)
    from embreex.mesh_construction import TriangleMesh

    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene=scene, vertices=np.ascontiguousarray(vertices), indices=tri.astype(np.int32))
    # Embree builds the BVH on the first query: do it now, so the cost is paid (and timed) here
    scene.run(np.zeros((1, 3), np.float32), np.array([[0.0, 0.0, 1.0]], np.float32))
    return scene, ()
