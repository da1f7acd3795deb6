"""Camera: the projection and pixel convention, named views and framing, validation."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from lineart.core.camera import Camera, bounding_sphere, named_view, up_axis_rotation
from lineart.core.errors import CameraError


def cam(**kw):
    base = dict(
        eye=[4.0, -6.0, 3.0],
        target=[0.0, 0.0, 0.0],
        up=[0.0, 0.0, 1.0],
        fov_deg=35.0,
        ortho_height=None,
        width=1024,
        height=768,
    )
    base.update(kw)
    return Camera(**base)


def test_projection_formulas_perspective():
    c = cam()
    p = np.array([[0.3, 0.2, -0.4], [0.0, 0.0, 0.0]])
    f = np.array([-4.0, 6.0, -3.0]) / np.linalg.norm([-4.0, 6.0, -3.0])
    r = np.cross(f, [0, 0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = p - c.eye
    x, y, z = d @ r, d @ u, d @ f
    s = 384.0 / math.tan(math.radians(17.5))
    expect = np.stack([512 + s * x / z, 384 - s * y / z], axis=1)
    px, depth = c.project(p)
    np.testing.assert_allclose(px, expect, atol=1e-9)
    np.testing.assert_allclose(depth, z, atol=1e-12)
    # the target projects on the principal point, the image centre
    np.testing.assert_allclose(px[1], [512.0, 384.0], atol=1e-9)


def test_projection_formulas_ortho_and_pixel_rays_roundtrip():
    c = cam(fov_deg=None, ortho_height=5.0)
    pts = np.random.default_rng(1).normal(size=(20, 3))
    px, depth = c.project(pts)
    s = 768 / 5.0
    cc = c.camera_coords(pts)
    np.testing.assert_allclose(px[:, 0], 512 + s * cc[:, 0])
    np.testing.assert_allclose(px[:, 1], 384 - s * cc[:, 1])
    o, d = c.pixel_rays(px)
    back = o + (depth - (o - c.eye) @ c.forward)[:, None] * d
    np.testing.assert_allclose(back, pts, atol=1e-9)
    # perspective rays through projected points pass through the points
    c2 = cam()
    px2, _ = c2.project(pts)
    o2, d2 = c2.pixel_rays(px2)
    v = pts - o2
    np.testing.assert_allclose(np.linalg.norm(np.cross(v, d2), axis=1), 0, atol=1e-9)


def test_camera_frame_directions():
    c = cam()
    # x right, y up, z towards the viewer
    np.testing.assert_allclose(c.camera_direction([1, 0, 0]), c.right)
    np.testing.assert_allclose(c.camera_direction([0, 1, 0]), c.true_up)
    np.testing.assert_allclose(c.camera_direction([0, 0, 1]), -c.forward)


def test_json_roundtrip(tmp_path):
    c = cam()
    p = tmp_path / "cam.json"
    c.save(p)
    data = json.loads(p.read_text())
    assert set(data) == {"eye", "target", "up", "fov_deg", "ortho_height", "width", "height"}
    c2 = Camera.from_file(p)
    assert c2.to_dict() == c.to_dict()


@pytest.mark.parametrize(
    "kw, msg",
    [
        (dict(eye=[0, 0, 0]), "eye equals its target"),
        (dict(up=[4.0, -6.0, 3.0]), "parallel"),
        (dict(up=[0, 0, 0]), "zero"),
        (dict(fov_deg=0.0), "fov"),
        (dict(fov_deg=180.0), "fov"),
        (dict(fov_deg=-5.0), "fov"),
        (dict(width=0), "width"),
        (dict(height=-3), "height"),
        (dict(width=10.5), "width"),
        (dict(fov_deg=None, ortho_height=None), "exactly one"),
        (dict(fov_deg=None, ortho_height=-1.0), "ortho_height"),
        (dict(eye=[float("nan"), 0, 0]), "finite"),
    ],
)
def test_invalid_cameras(kw, msg):
    with pytest.raises(CameraError, match=msg):
        cam(**kw)


def test_bad_camera_files(tmp_path):
    p = tmp_path / "c.json"
    p.write_text("{not json")
    with pytest.raises(CameraError, match="not valid JSON"):
        Camera.from_file(p)
    p.write_text(json.dumps({"eye": [1, 2, 3]}))
    with pytest.raises(CameraError, match="missing"):
        Camera.from_file(p)
    with pytest.raises(CameraError, match="cannot read"):
        Camera.from_file(tmp_path / "absent.json")


@pytest.mark.parametrize("view", ["front", "back", "left", "right", "top", "bottom", "iso"])
@pytest.mark.parametrize("ortho", [False, True])
@pytest.mark.parametrize("size", [(1024, 1024), (800, 400), (300, 600)])
def test_named_view_framing(view, ortho, size):
    """The bounding sphere fills the shorter image side with a 5% margin on each side."""
    rng = np.random.default_rng(3)
    verts = rng.normal(size=(200, 3)) * [3.0, 1.0, 0.5] + [10.0, -2.0, 5.0]
    c = named_view(view, verts, ortho=ortho, width=size[0], height=size[1])
    centre, radius = bounding_sphere(verts)
    np.testing.assert_allclose(c.target, centre)
    short = min(size)
    if ortho:
        world_short = c.ortho_height * (short / size[1])
        assert world_short * 0.9 == pytest.approx(2 * radius)
    else:
        dist = np.linalg.norm(c.eye - centre)
        # the tangent cone's half-angle tangent is 90% of the shorter side's
        half_short = math.tan(math.radians(15.0)) * short / size[1]
        assert radius / math.sqrt(dist**2 - radius**2) == pytest.approx(0.9 * half_short)
    # all vertices land inside the image
    px, depth = c.project(verts)
    assert (depth > 0).all()
    assert (px >= 0).all() and (px[:, 0] <= size[0]).all() and (px[:, 1] <= size[1]).all()


def test_named_view_directions_z_and_y_up():
    verts = np.array([[-1.0, -1, -1], [1, 1, 1]])
    c = named_view("front", verts)
    np.testing.assert_allclose(c.forward, [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(c.true_up, [0, 0, 1], atol=1e-12)
    c = named_view("top", verts)
    np.testing.assert_allclose(c.forward, [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(c.true_up, [0, 1, 0], atol=1e-12)
    # +Y up (glTF/OBJ): front looks from +Z, up is +Y
    c = named_view("front", verts, up_axis="y")
    np.testing.assert_allclose(c.forward, [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(c.true_up, [0, 1, 0], atol=1e-12)
    c = named_view("iso", verts, up_axis="y")
    np.testing.assert_allclose(c.forward, -np.array([1, 1, 1]) / math.sqrt(3), atol=1e-12)


@pytest.mark.parametrize("axis", ["x", "y", "z", "-x", "-y", "-z"])
def test_up_axis_rotations_are_proper(axis):
    R = up_axis_rotation(axis)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    target = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1], "-x": [-1, 0, 0], "-y": [0, -1, 0], "-z": [0, 0, -1]}[
        axis
    ]
    np.testing.assert_allclose(R @ [0, 0, 1.0], target, atol=1e-12)


def test_unknown_view_and_axis():
    with pytest.raises(CameraError, match="unknown view"):
        named_view("sideways", np.zeros((3, 3)) + np.eye(3))
    with pytest.raises(CameraError, match="up axis"):
        up_axis_rotation("w")


@pytest.mark.parametrize("path", ["this machine's", "einsum fallback"])
def test_camera_coords_by_columns_are_einsums_bits(path, monkeypatch):
    """camera_coords (by columns where the once-per-process check allows it) and depth give the
    bits of the einsum they stand for, signed zeros included, on a real mesh's vertices seen
    from named views (axis-aligned rotations: many exact zeros) and an oblique one. Both ways
    are tested: the path this machine's check chose (the column path wherever numpy's einsum
    sums as the columns do) and the einsum fallback taken where it does not."""
    import lineart.core.camera as camera_mod
    from lineart.mesh.io import read

    if path == "einsum fallback":
        monkeypatch.setattr(camera_mod, "_columns_match_einsum", lambda: False)
    mesh = read(str(Path(__file__).parent / "data" / "triceratops.off"))
    V = mesh.vertices
    cams = [named_view(v, V, up_axis="z", width=640, height=480) for v in ("front", "top", "iso")]
    cams.append(Camera(np.array([3.0, -2.0, 1.5]), V.mean(axis=0), np.array([0.1, 0.2, 1.0]), None, 2.0, 300, 200))
    for cam in cams:
        P = np.concatenate([V, np.broadcast_to(cam.eye, (5, 3)), V[:3] * 0.0])  # zero offsets too
        want = np.einsum("ij,kj->ik", P - cam.eye, cam.rotation)
        got = cam.camera_coords(P)
        assert np.array_equal(got, want) and np.array_equal(np.signbit(got), np.signbit(want))
        assert np.array_equal(cam.depth(P), want[:, 2])
        with np.errstate(all="ignore"):
            assert np.array_equal(cam.project(P)[0], cam.project_camera(want), equal_nan=True)
        # pixel rays: pixel centres, corners and the image centre (x = y = 0 exactly)
        px = np.concatenate([cam.project(V)[0], [[cam.width / 2, cam.height / 2], [0.0, 0.0], [cam.width, 0.0]]])
        _, d = cam.pixel_rays(px)
        if cam.perspective:
            x = (px[:, 0] - cam.width / 2.0) / cam.scale
            y = (cam.height / 2.0 - px[:, 1]) / cam.scale
            ref = np.einsum("ij,jk->ik", np.stack([x, y, np.ones_like(x)], axis=1), cam.rotation)
            ref /= np.linalg.norm(ref, axis=1, keepdims=True)
            assert np.array_equal(d, ref) and np.array_equal(np.signbit(d), np.signbit(ref))


@pytest.mark.parametrize("path", ["this machine's", "numpy fallback"])
def test_row_norm_finite_rows_third_vertex_are_numpys(path, monkeypatch):
    """The column forms of core.vectors give numpy's row reductions bit for bit: lengths of 2-
    and 3-vectors, dot products of 2-vectors and means of two points (a real mesh's edges and
    their projections, plus zeros, infinities and NaN; both the path this machine's
    once-per-process check chose and numpy's own, taken where the check fails), finite rows,
    and the third vertex of triangles (-1 where none, the largest where two)."""
    import lineart.core.vectors as vectors
    from lineart.mesh.io import read

    if path == "numpy fallback":
        monkeypatch.setattr(vectors, "_norms_match", lambda: False)
    mesh = read(str(Path(__file__).parent / "data" / "triceratops.off"))
    V, F = mesh.vertices, mesh.faces
    d3 = V[F[:, 1]] - V[F[:, 0]]
    cam = named_view("iso", V, up_axis="z", width=640, height=480)
    px = cam.project(V)[0]
    d2 = px[F[:, 1]] - px[F[:, 0]]
    odd = np.array([[0.0, -0.0, 0.0], [np.inf, 1.0, 0.0], [np.nan, 0.0, 1.0], [1e-300, 1e300, -3.0]])
    for a in (d3, d2, np.concatenate([d3, odd]), np.concatenate([d2, odd[:, :2]]), d3.astype(np.float32)):
        with np.errstate(all="ignore"):
            assert np.array_equal(vectors.row_norm(a), np.linalg.norm(a, axis=1), equal_nan=True)
    for a in (np.concatenate([d2, odd[:, :2]]), np.concatenate([d3, odd])):
        assert np.array_equal(vectors.finite_rows(a), np.isfinite(a).all(1))
        with np.errstate(all="ignore"):
            b = a[::-1].copy()
            want = (a * b).sum(axis=1)
            got = vectors.row_dot(a, b)
            num = ~np.isnan(want)  # a NaN's sign bit means nothing
            assert np.array_equal(got, want, equal_nan=True)
            assert np.array_equal(np.signbit(got[num]), np.signbit(want[num]))
    seg = np.stack([px[F[:, 0]], px[F[:, 1]]], axis=1)
    seg[:5] = -0.0
    mid = ((seg[:, 0] + seg[:, 1]) + 0.0) / 2.0  # as outer_pieces computes it
    assert np.array_equal(mid, seg.mean(axis=1)) and np.array_equal(np.signbit(mid), np.signbit(seg.mean(axis=1)))
    e = F[:, :2].copy()
    e[::3, 1] = F[::3, 2]  # edges of each face, in either slot
    e[::5, 0] = -7  # no such vertex: two candidates, the largest wins
    e[::7] = F[::7, 2:3]  # the same vertex twice
    want = np.where((F != e[:, 0:1]) & (F != e[:, 1:2]), F, -1).max(axis=1)
    assert np.array_equal(vectors.third_vertex(F, e[:, 0], e[:, 1]), want)
