"""The Embree scene built from shared numpy buffers (lineart.lines.embree) against embreex's own
TriangleMesh: the same hits, bit for bit, and a safe fallback when the fast path cannot be used."""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest
from embreex import rtcore, rtcore_scene
from embreex.mesh_construction import TriangleMesh

import lineart
from lineart.lines import embree
from tests.common import DATA


def _rays(v: np.ndarray, n: int = 20000) -> tuple[np.ndarray, np.ndarray]:
    """Rays from random points around the normalized mesh ``v`` towards its vertices."""
    rng = np.random.default_rng(7)
    origins = rng.normal(size=(n, 3)) * 2.0
    targets = v[rng.integers(0, len(v), n)]
    d = targets - origins
    return origins.astype(np.float32), (d / np.linalg.norm(d, axis=1)[:, None]).astype(np.float32)


def _normalized(name: str) -> tuple[lineart.Mesh, np.ndarray]:
    mesh = lineart.Renderer(DATA / name).mesh
    v = (mesh.vertices - (mesh.bounds[0] + mesh.bounds[1]) / 2) / mesh.scale
    return mesh, v


def _on_linux_wheel() -> bool:
    return sys.platform.startswith("linux")


@pytest.mark.parametrize("name", ["triceratops.off", "regr01/regr01.obj"])
def test_shared_buffer_scene_hits_exactly_what_triangle_mesh_hits(name: str) -> None:
    mesh, v = _normalized(name)
    fast, buffers = embree.attach_triangles(embree.padded_vertices(v), mesh.faces)
    if not buffers:
        if os.environ.get("CI") == "true" or _on_linux_wheel():
            pytest.fail("the shared-buffer Embree path was not taken on Linux")
        pytest.skip("the shared-buffer Embree path is Linux-only; the fallback is tested below")
    ref = rtcore_scene.EmbreeScene()
    TriangleMesh(scene=ref, vertices=v.astype(np.float32), indices=mesh.faces.astype(np.int32))
    o, d = _rays(v)
    a, b = fast.run(o, d, output=1), ref.run(o, d, output=1)
    assert (a["primID"] >= 0).mean() > 0.5  # the rays do hit the mesh
    assert np.array_equal(a["primID"], b["primID"])
    assert np.array_equal(a["tfar"], b["tfar"])
    assert np.array_equal(a["u"], b["u"]) and np.array_equal(a["v"], b["v"])


def test_unpadded_vertices_fall_back_to_triangle_mesh() -> None:
    mesh, v = _normalized("nut.ply")
    scene, buffers = embree.attach_triangles(v.astype(np.float32), mesh.faces)  # no spare float
    assert buffers == ()
    o, d = _rays(v, 2000)
    ref = rtcore_scene.EmbreeScene()
    TriangleMesh(scene=ref, vertices=v.astype(np.float32), indices=mesh.faces.astype(np.int32))
    assert np.array_equal(scene.run(o, d), ref.run(o, d))


def test_scene_handle_is_refused_when_the_layout_does_not_check_out() -> None:
    device, other = rtcore.EmbreeDevice(), rtcore.EmbreeDevice()
    scene = rtcore_scene.EmbreeScene(device)
    assert embree._scene_handle(scene, other) is None  # the device is not where it must be
    assert scene.is_committed == 0  # the marker is taken back
    if embree._library() is not None:
        assert embree._scene_handle(scene, device) not in (None, 0)


def test_padded_vertices_leave_one_spare_float() -> None:
    v = np.arange(12, dtype=np.float64).reshape(4, 3)
    p = embree.padded_vertices(v)
    assert p.dtype == np.float32 and p.shape == (4, 3) and p.flags.c_contiguous
    assert p.base is not None and p.base.size == 13 and np.array_equal(p, v)
