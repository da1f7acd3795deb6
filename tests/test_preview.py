"""The pyvista side: camera agreement with CAMERA.md, face-id renders, the 3D preview.

These tests need pyvista and an OpenGL context (headless: Mesa through EGL, see the README).
They skip, with the reason, on a machine without them, and fail instead when CI=true.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import lineart
from lineart.core.camera import Camera

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import require_gl

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module", autouse=True)
def gl() -> None:
    require_gl()


# --------------------------------------------------------------------------- camera agreement


def _rotation(axis: np.ndarray, angle_deg: float) -> np.ndarray:
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    t = np.radians(angle_deg)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(t) * K + (1 - np.cos(t)) * K @ K


def _cube() -> tuple[lineart.Mesh, np.ndarray]:
    """A unit cube, turned and moved off the origin; returns the mesh and its 8 corners."""
    import trimesh

    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    T = np.eye(4)
    T[:3, :3] = _rotation([0.3, -0.5, 1.0], 27.0)
    T[:3, 3] = [0.35, -0.2, 0.15]
    box.apply_transform(T)
    mesh = lineart.load(box)
    corners = np.unique(np.round(mesh.vertices, 12), axis=0)
    assert len(corners) == 8
    return mesh, corners


CAMERAS = {
    # perspective, landscape, target off the cube's centre
    "perspective-wide": Camera([3.2, -4.1, 2.6], [0.5, 0.1, -0.1], [0, 0, 1], 40.0, None, 400, 300),
    # orthographic, portrait, seen from above with a tilted up vector
    "ortho-tall": Camera([-3.0, -2.0, 4.0], [0.3, -0.2, 0.1], [0.2, 1.0, 0.3], None, 3.2, 300, 420),
    # perspective, square, from below, rolled, wide angle
    "perspective-roll": Camera([2.0, 2.6, -1.8], [0.3, -0.1, 0.2], [0.4, -0.3, 1.0], 65.0, None, 360, 360),
}


def _straddle_midpoints(region: np.ndarray) -> np.ndarray:
    """(K, 2) midpoints between 4-adjacent pixel centres of which exactly one is in ``region``:
    the region's true boundary crosses each such segment, uniformly within 0.5 px of its
    midpoint, so a line fitted through them is unbiased."""
    jj, ii = np.nonzero(region[:, 1:] != region[:, :-1])
    horiz = np.stack([ii + 1.0, jj + 0.5], axis=1)
    jj, ii = np.nonzero(region[1:, :] != region[:-1, :])
    vert = np.stack([ii + 0.5, jj + 1.0], axis=1)
    return np.concatenate([horiz, vert])


def _fit_line(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Total least squares line through (K, 2) points: (point on it, unit direction)."""
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c)
    return c, vt[0]


def _intersect(l1: tuple[np.ndarray, np.ndarray], l2: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    (p, u), (q, v) = l1, l2
    a = np.array([u, -v]).T
    s, _ = np.linalg.solve(a, q - p)
    return p + s * u


def _corners_in_render(ids: np.ndarray, mesh: lineart.Mesh, camera: Camera) -> dict[int, list[np.ndarray]]:
    """Each cube corner located in a face-id render: per visible cube side, its four edges are
    fitted to the region's boundary and intersected. Returns {corner index: [estimates (2,)]}."""
    corners = np.unique(np.round(mesh.vertices, 12), axis=0)
    corner_of_vertex = np.argmin(((mesh.vertices[:, None] - corners[None]) ** 2).sum(-1), axis=1)
    normals = mesh.face_normals
    # the six sides: faces with the same normal
    side_key = np.round(normals, 6)
    _, side = np.unique(side_key, axis=0, return_inverse=True)
    out: dict[int, list[np.ndarray]] = {}
    for s in range(side.max() + 1):
        tri = np.flatnonzero(side == s)
        region = np.isin(ids, tri)
        if region.sum() < 200:
            continue
        cids = np.unique(corner_of_vertex[mesh.faces[tri].ravel()])
        assert len(cids) == 4
        px, _ = camera.project(corners[cids])
        order = np.argsort(np.arctan2(*(px - px.mean(axis=0)).T[::-1]))
        cids, px = cids[order], px[order]
        mids = _straddle_midpoints(region)
        lines = []
        for k in range(4):
            a, b = px[k], px[(k + 1) % 4]
            d = (b - a) / np.linalg.norm(b - a)
            rel = mids - a
            t = rel @ d / np.linalg.norm(b - a)
            dist = np.abs(rel @ np.array([-d[1], d[0]]))
            sel = (t > 0.1) & (t < 0.9) & (dist < 1.5)
            assert sel.sum() >= 20, "an edge of a cube side is not where lineart projects it"
            lines.append(_fit_line(mids[sel]))
        for k in range(4):
            est = _intersect(lines[k - 1], lines[k])
            out.setdefault(int(cids[k]), []).append(est)
    return out


@pytest.mark.parametrize("name", sorted(CAMERAS))
def test_cube_corners_land_on_the_render(name: str) -> None:
    """CAMERA.md's check: the eight projected corners of a cube land on the cube's corners in
    the pyvista render of the same camera within one pixel (perspective, orthographic,
    non-square). The corners hidden from the camera are found with front faces culled."""
    from lineart.inspect.preview import render_face_ids

    mesh, corners = _cube()
    cam = CAMERAS[name]
    projected, depth = cam.project(corners)
    assert (depth > 0).all()
    assert ((projected > 5) & (projected < [cam.width - 5, cam.height - 5])).all(), "cube must be in view"
    found: dict[int, list[np.ndarray]] = {}
    for culling in (None, "front"):
        ids = render_face_ids(mesh, cam, culling=culling)
        assert ids.shape == (cam.height, cam.width)
        for k, est in _corners_in_render(ids, mesh, cam).items():
            found.setdefault(k, []).extend(est)
    assert sorted(found) == list(range(8))
    err = max(float(np.linalg.norm(e - projected[k])) for k, ests in found.items() for e in ests)
    print(f"{name}: largest corner error {err:.4f} px")
    assert err <= 1.0, f"{name}: a corner is {err:.3f} px from its projection"
    # in practice the agreement is far tighter than the pixel CAMERA.md asks for
    assert err <= 0.5, f"{name}: corners agree only to {err:.3f} px"


@pytest.mark.parametrize("name", sorted(CAMERAS))
def test_face_ids_match_rays_through_pixel_centres(name: str) -> None:
    """The face VTK draws at each pixel is the face lineart's own ray through that pixel centre
    (CAMERA.md's pixel convention) hits first, up to pixels straddling a face boundary."""
    from lineart.inspect.preview import render_face_ids
    from lineart.lines.visibility import Occluder

    mesh, _ = _cube()
    cam = CAMERAS[name]
    ids = render_face_ids(mesh, cam)
    jj, ii = np.mgrid[0 : cam.height, 0 : cam.width]
    o, d = cam.pixel_rays(np.stack([ii.ravel() + 0.5, jj.ravel() + 0.5], axis=1))
    face, _ = Occluder(mesh).intersect(o, d, np.full(len(o), 100.0))
    face = face.reshape(ids.shape)
    # two triangles of one side are one flat region: compare sides, not triangles
    _, side = np.unique(np.round(mesh.face_normals, 6), axis=0, return_inverse=True)
    vtk_side = np.where(ids >= 0, side[np.maximum(ids, 0)], -1)
    ray_side = np.where(face >= 0, side[np.maximum(face, 0)], -1)
    differ = vtk_side != ray_side
    # any disagreement must sit on a boundary of the ray-cast image (a pixel centre on an edge)
    edge = np.zeros_like(differ)
    edge[:, 1:] |= ray_side[:, 1:] != ray_side[:, :-1]
    edge[:, :-1] |= ray_side[:, 1:] != ray_side[:, :-1]
    edge[1:] |= ray_side[1:] != ray_side[:-1]
    edge[:-1] |= ray_side[1:] != ray_side[:-1]
    assert (ray_side >= 0).sum() > 5000
    assert not (differ & ~edge).any()
    assert differ.sum() <= 0.02 * edge.sum()


def test_face_ids_on_a_real_mesh_agree_with_embree() -> None:
    """On the nut (1k faces, creases, a through-hole), VTK's face per pixel and Embree's first
    hit through the pixel centre agree almost everywhere."""
    from lineart.inspect.preview import render_face_ids

    r = lineart.Renderer(DATA / "nut.ply")
    cam = r.camera(view="iso", size=(320, 240))
    ids = render_face_ids(r.mesh, cam)
    jj, ii = np.mgrid[0 : cam.height, 0 : cam.width]
    o, d = cam.pixel_rays(np.stack([ii.ravel() + 0.5, jj.ravel() + 0.5], axis=1))
    face, _ = r.occluder.intersect(o, d, np.full(len(o), 1e3 * r.mesh.scale))
    face = face.reshape(ids.shape)
    assert ids.max() < r.mesh.n_faces
    assert ((ids >= 0) == (face >= 0)).mean() > 0.998
    assert (ids == face).mean() > 0.99


def test_face_ids_in_several_passes(monkeypatch: pytest.MonkeyPatch) -> None:
    """Meshes with more faces than 24-bit colour codes render in several passes, same result."""
    import lineart.inspect.preview as P

    r = lineart.Renderer(DATA / "nut.ply")
    cam = r.camera(view="iso", size=(160, 120))
    one = P.render_face_ids(r.mesh, cam)
    monkeypatch.setattr(P, "_IDS_PER_PASS", 100)
    several = P.render_face_ids(r.mesh, cam)
    assert r.mesh.n_faces > 1000 and len(np.unique(one)) > 100
    assert (one == several).all()


def test_depth_buffer_matches_vtk_z_buffer() -> None:
    """The depth buffer computed from the face planes equals VTK's own z-buffer depth."""
    import lineart.inspect.compare as C
    from lineart.inspect.preview import apply_camera, new_plotter, to_polydata

    r = lineart.Renderer(DATA / "nut.ply")
    for cam in (r.camera(view="iso", size=(200, 150)), r.camera(view="front", ortho=True, size=(150, 200))):
        b = C.render_buffers(r.mesh, cam, shaded=False)
        p = new_plotter(cam.width, cam.height)
        try:
            p.add_mesh(to_polydata(r.mesh), color="white")
            apply_camera(p, cam, r.mesh.vertices)
            p.screenshot(return_img=True)
            z = -np.asarray(p.get_image_depth(fill_value=np.nan, reset_camera_clipping_range=False))
        finally:
            p.close()
        both = b.hit & np.isfinite(z)
        assert both.sum() > 0.2 * b.hit.size
        assert (np.isfinite(z) == b.hit).mean() > 0.999
        rel = np.abs(z[both] - b.depth[both]) / b.depth[both]
        assert np.percentile(rel, 99) < 1e-5


def test_apply_camera_sets_vtk_camera_and_fixed_clipping() -> None:
    from lineart.inspect.preview import apply_camera, clipping_range, new_plotter

    mesh, corners = _cube()
    cam = CAMERAS["ortho-tall"]
    p = new_plotter(cam.width, cam.height)
    try:
        p.add_mesh(lineart.inspect.preview.to_polydata(mesh))
        apply_camera(p, cam, mesh.vertices)
        p.screenshot(return_img=True)
        vc = p.renderer.GetActiveCamera()
        assert np.allclose(vc.GetPosition(), cam.eye) and np.allclose(vc.GetFocalPoint(), cam.target)
        assert vc.GetParallelProjection() == 1 and vc.GetParallelScale() == pytest.approx(1.6)
        near, far = clipping_range(cam, mesh.vertices)
        assert vc.GetClippingRange() == pytest.approx((near, far))  # not reset by rendering
        z = (corners - cam.eye) @ cam.forward
        assert near < z.min() and far > z.max()
    finally:
        p.close()


# --------------------------------------------------------------------------------- preview


def test_preview_screenshot_shows_layer_colours(tmp_path: Path) -> None:
    from PIL import Image

    from lineart.inspect.preview import LAYER_COLORS, screenshot

    out = tmp_path / "nut.png"
    screenshot(DATA / "nut.ply", out, size=(240, 200))
    img = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert img.shape == (200, 240, 3)

    def share(name: str) -> float:
        c = np.round(np.array(LAYER_COLORS[name]) * 255).astype(int)
        return float((np.abs(img - c).max(axis=-1) <= 8).mean())

    assert share("silhouette") > 0.003
    assert share("crease") > 0.003
    # the surface is grey, shaded
    grey = (np.ptp(img, axis=-1) <= 3) & (img[..., 0] > 60) & (img[..., 0] < 250)
    assert grey.mean() > 0.2


def test_preview_plotter_uses_the_drawing_camera() -> None:
    from lineart.inspect.preview import preview

    r = lineart.Renderer(DATA / "nut.ply")
    d = r.render(view="front", size=(160, 120), hidden=True)
    p = preview(r, drawing=d, off_screen=True)
    try:
        vc = p.renderer.GetActiveCamera()
        assert np.allclose(vc.GetPosition(), d.camera.eye)
        assert vc.GetViewAngle() == pytest.approx(d.camera.fov_deg)
        assert tuple(p.window_size) == (160, 120)
        names = set(p.actors)
        assert {"lineart-mesh", "lineart-silhouette"} <= names
        img = p.screenshot(return_img=True)
        assert img.shape[:2] == (120, 160)
    finally:
        p.close()


def test_drawing_carries_its_strokes() -> None:
    d = lineart.render(DATA / "nut.ply", size=(128, 128), hidden=True)
    s = d.pieces
    assert s is not None and s.world.shape[1:] == (2, 3)
    assert (s.qi == 0).any() and (s.qi > 0).any()


def test_preview_cli_screenshot(tmp_path: Path) -> None:
    from PIL import Image

    from lineart.cli import main

    out = tmp_path / "shot.png"
    assert (
        main(["preview", str(DATA / "pinion.off"), "--view", "front", "--size", "200x150", "--screenshot", str(out)])
        == 0
    )
    assert Image.open(out).size == (200, 150)


def test_preview_cli_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from lineart.cli import main

    assert main(["preview", str(tmp_path / "missing.ply"), "--screenshot", str(tmp_path / "x.png")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["preview", str(DATA / "nut.ply"), "--screenshot", str(tmp_path / "x.jpg")]) == 2
    assert ".png" in capsys.readouterr().err
    assert not (tmp_path / "x.jpg").exists()


def test_preview_window_needs_a_display(tmp_path: Path) -> None:
    if not sys.platform.startswith("linux"):
        pytest.skip("headless detection is Linux-only")
    code = f"import sys; from lineart.cli import main; sys.exit(main(['preview', {str(DATA / 'nut.ply')!r}]))"
    res = _run(code, {})
    assert res.returncode == 2
    assert res.stderr.strip() == "lineart: error: no display to open a window on: use --screenshot OUT.png"


def _run(code: str, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    full = {k: v for k, v in os.environ.items() if k not in ("VTK_DEFAULT_OPENGL_WINDOW", "DISPLAY", "WAYLAND_DISPLAY")}
    full.update(env)
    return subprocess.run([sys.executable, "-c", code], env=full, capture_output=True, text=True, timeout=120)


_PROBE = (
    "import os, lineart.inspect.preview as P; p = P.new_plotter(16, 16); p.add_mesh(P.pyvista_module().Sphere()); "
    "img = p.screenshot(return_img=True); print(os.environ.get('VTK_DEFAULT_OPENGL_WINDOW'), "
    "p.render_window.GetClassName(), img.shape)"
)


def test_headless_window_choice() -> None:
    """With no display lineart picks VTK's EGL window itself (silently); a user's choice wins,
    and OSMesa (the fallback) works too."""
    if not sys.platform.startswith("linux"):
        pytest.skip("the EGL/OSMesa choice is Linux-only")
    res = _run(_PROBE, {})
    assert res.returncode == 0, res.stderr
    assert res.stdout.split()[:2] == ["vtkEGLRenderWindow", "vtkEGLRenderWindow"]
    assert "WARN" not in res.stderr
    res = _run(_PROBE, {"VTK_DEFAULT_OPENGL_WINDOW": "vtkOSOpenGLRenderWindow"})
    assert res.returncode == 0, res.stderr
    assert res.stdout.split()[:2] == ["vtkOSOpenGLRenderWindow", "vtkOSOpenGLRenderWindow"]


# ----------------------------------------------------------------------------- preview tones


def _tone_images(mesh: str, view: str, smooth: bool) -> tuple[np.ndarray, np.ndarray]:
    """(shown, drawn): per pixel the tone index the preview shows (-1: not a tone colour, i.e.
    background or a line) and the tone of the drawing's region at the pixel centre (-1: none)."""
    import shapely

    from lineart.inspect.preview import preview, tone_table
    from lineart.recipe import tone_options

    r = lineart.Renderer(DATA / mesh)
    options = lineart.Options.from_mapping({"tones": 3, "smooth_tones": smooth})
    opts = tone_options(options)  # what lineart preview --tones 3 [--smooth-tones] shows
    assert opts is not None and opts.smooth == smooth
    d = r.render(view=view, size=(320, 240), options=options, hidden=False)
    p = preview(r, drawing=d, tones=opts, off_screen=True)
    try:
        img = np.asarray(p.screenshot(return_img=True, transparent_background=False))[..., :3].astype(int)
    finally:
        p.close()
    table = tone_table(r.mesh, opts)[0].astype(int)  # one material: (3 tones, RGB)
    assert len(np.unique(table, axis=0)) == 3
    match = (img[..., None, :] == table[None, None]).all(axis=-1)
    shown = np.where(match.any(axis=-1), match.argmax(axis=-1), -1)
    yy, xx = np.mgrid[0:240, 0:320] + 0.5
    drawn = np.full((240, 320), -1)
    for geom, tone in zip(d.regions.geometry, d.regions.tone, strict=True):
        drawn[shapely.contains_xy(geom, xx, yy)] = tone
    return shown, drawn


@pytest.mark.parametrize("smooth", [False, True], ids=["flat", "smooth"])
def test_preview_tones_match_the_drawing_regions(smooth: bool) -> None:
    """Every pixel the preview paints in a tone colour shows the tone of the drawing's region
    there (the preview is unlit: the colours are the regions' fills), all three tones appear,
    and lines cover only a small part of the surface."""
    shown, drawn = _tone_images("triceratops.off", "left", smooth)
    both = (shown >= 0) & (drawn >= 0)
    assert ((shown >= 0) & (drawn < 0)).sum() <= 0.01 * both.sum()  # no tone outside the regions
    assert both.sum() >= 0.75 * (drawn >= 0).sum()
    assert (shown[both] == drawn[both]).mean() >= 0.99
    assert (np.bincount(shown[shown >= 0], minlength=3) > 0.1 * both.sum()).all()


def test_preview_smooth_tones_differ_from_flat_ones() -> None:
    flat, drawn_flat = _tone_images("triceratops.off", "left", False)
    smooth, drawn_smooth = _tone_images("triceratops.off", "left", True)
    both = (flat >= 0) & (smooth >= 0)
    changed = both & (drawn_flat != drawn_smooth)
    assert changed.sum() > 200  # the drawings differ there ...
    assert (smooth[changed] == drawn_smooth[changed]).mean() >= 0.95  # ... and so do the previews
    assert (flat[changed] == drawn_flat[changed]).mean() >= 0.95


def test_preview_without_tones_stays_grey() -> None:
    from lineart.inspect.preview import preview

    p = preview(DATA / "pinion.off", view="front", size=(160, 120), off_screen=True)
    try:
        img = np.asarray(p.screenshot(return_img=True, transparent_background=False))[..., :3].astype(int)
    finally:
        p.close()
    surface = np.ptp(img, axis=-1) <= 3
    assert (surface & (img[..., 0] < 250)).mean() > 0.2  # shaded grey, not tone colours


def test_preview_cli_tones(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from PIL import Image

    from lineart.cli import main
    from lineart.fills.options import ToneOptions
    from lineart.inspect.preview import tone_table

    out = tmp_path / "tones.png"
    assert (
        main(
            [
                "preview",
                str(DATA / "pinion.off"),
                "--view",
                "front",
                "--size",
                "200x150",
                "--tones",
                "2",
                "--screenshot",
                str(out),
            ]
        )
        == 0
    )
    img = np.asarray(Image.open(out).convert("RGB")).astype(int)
    opts = ToneOptions.build(2)
    assert opts is not None
    table = tone_table(lineart.load(DATA / "pinion.off"), opts)[0].astype(int)
    painted = [(img == c).all(axis=-1).sum() for c in table]
    assert sum(painted) > 0.2 * img.shape[0] * img.shape[1]
    assert main(["preview", str(DATA / "pinion.off"), "--tones", "9", "--screenshot", str(tmp_path / "x.png")]) == 2
    assert "--tones must be between 2 and 8, got 9" in capsys.readouterr().err
    assert not (tmp_path / "x.png").exists()
