"""The pipeline on constructed cases with known answers: classification, visibility, chaining."""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest
import trimesh

import lineart
from lineart import EdgeType
from lineart.core.camera import Camera
from lineart.lines.edges import classify

DATA = Path(__file__).parent / "data"


def box(lo, hi) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    b = trimesh.creation.box(extents=hi - lo)
    b.apply_translation((lo + hi) / 2)
    return b


def ortho(eye, target, up, height, size=(400, 400)) -> Camera:
    return Camera(eye=eye, target=target, up=up, fov_deg=None, ortho_height=height, width=size[0], height=size[1])


def persp(eye, target, up, fov=40.0, size=(400, 400)) -> Camera:
    return Camera(eye=eye, target=target, up=up, fov_deg=fov, ortho_height=None, width=size[0], height=size[1])


def total_paths(d) -> int:
    return sum(len(layer.paths) for layer in d.layers if layer.name != "hidden")


# ------------------------------------------------------------------ cube


def test_cube_iso_edges_exact():
    cube = trimesh.creation.box()
    d = lineart.render(cube, view="iso", size=(512, 512))
    sil = d.paths("silhouette")
    assert len(sil) == 1 and sil.closed[0]
    assert len(sil[0]) == 6
    corners, _ = d.camera.project(trimesh.creation.box().vertices)
    # the outline's six vertices are six of the projected cube corners
    dist = np.linalg.norm(sil[0][:, None, :] - corners[None], axis=2).min(axis=1)
    assert dist.max() < 1e-6
    crease = d.paths("crease")
    assert sum(len(p) - 1 for p in crease) == 3  # three inner edges
    assert total_paths(d) <= 3
    assert d.layer_names[:4] == ["silhouette", "border", "crease", "material"]
    stats = d.stats["edge_counts"]
    assert stats["silhouette"] == 6 and stats["crease"] == 9


def test_cube_iso_hidden_edges():
    # in this symmetric view the hidden corner lies under the visible near corner: visible wins
    # trims the hidden edges there (see tests/test_hidden.py); keep them whole here
    d = lineart.render(trimesh.creation.box(), view="iso", size=(512, 512), hidden=True, hidden_under_visible=True)
    hidden = d.paths("hidden")
    assert sum(len(p) - 1 for p in hidden) == 3
    # the hidden edges meet at the hidden corner (1/2, 1/2, -1/2) seen from (1, -1, 1): (-1/2, 1/2, -1/2)
    c, _ = d.camera.project(np.array([[-0.5, 0.5, -0.5]]))
    ends = np.concatenate(list(hidden))
    assert np.linalg.norm(ends - c, axis=1).min() < 1e-6
    svg = d.svg_string()
    assert 'inkscape:label="hidden"' in svg and "stroke-dasharray" in svg


@pytest.mark.parametrize(
    "camera",
    [
        persp([0, -6, 0], [0, 0, 0], [0, 0, 1]),
        ortho([0, -6, 0], [0, 0, 0], [0, 0, 1], 3.0),
    ],
)
def test_cube_front_shows_its_front_square(camera):
    d = lineart.render(trimesh.creation.box(), camera)
    sil = d.paths("silhouette")
    assert len(sil) == 1 and sil.closed[0] and len(sil[0]) == 4
    assert total_paths(d) == 1
    corners = np.array([[x, -0.5, z] for x in (-0.5, 0.5) for z in (-0.5, 0.5)])
    c, _ = camera.project(corners)
    dist = np.linalg.norm(sil[0][:, None] - c[None], axis=2).min(axis=1)
    assert dist.max() < 1e-6


def test_stl_soup_draws_like_indexed_cube(tmp_path):
    p = tmp_path / "c.stl"
    trimesh.creation.box().export(p)
    a = lineart.render(p, view="iso", size=(300, 300))
    b = lineart.render(trimesh.creation.box(), view="iso", size=(300, 300))
    for name in ("silhouette", "crease"):
        pa, pb = a.paths(name), b.paths(name)
        assert len(pa) == len(pb)
        np.testing.assert_allclose(np.sort(pa.vertices, axis=0), np.sort(pb.vertices, axis=0), atol=1e-9)


# ------------------------------------------------------------------ occlusion


def test_box_partly_behind_another_is_split_at_the_right_point():
    front = box([-3, -2, -0.5], [0, -1, 0.5])
    back = box([-1, 0, -1], [1, 2, 1])
    scene = trimesh.util.concatenate([front, back])
    cam = persp([0, -10, 0], [0, 0, 0], [0, 0, 1], fov=40.0)
    d = lineart.render(scene, cam)
    # the back box's left front edge x = -1, y = 0 is hidden where the front box covers it:
    # the front box's top silhouette is its front-face edge at y = -2, z = 0.5 (depth 8); it hides
    # the back edge (depth 10) below z = 0.5 * 10 / 8 = 0.625 (and above -0.625)
    s = cam.scale
    x_img = 200 + s * (-1) / 10
    y_top = 200 - s * 0.625 / 10
    y_bot = 200 + s * 0.625 / 10
    verts = np.concatenate([p for layer in d.layers for p in layer.paths.as_list()])
    on_edge = verts[np.abs(verts[:, 0] - x_img) < 1e-6]
    ys = np.sort(on_edge[:, 1])
    assert np.min(np.abs(ys - y_top)) < 1e-6 and np.min(np.abs(ys - y_bot)) < 1e-6
    # and no drawn point of that edge lies strictly between the split points
    assert not np.any((ys > y_top + 1e-6) & (ys < y_bot - 1e-6))


def _on_polygon(points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Distance (px) of each point to the closed polygon through ``corners``."""
    a, b = corners, np.roll(corners, -1, axis=0)
    ab = b - a
    t = np.clip(((points[:, None] - a[None]) * ab[None]).sum(-1) / (ab * ab).sum(-1), 0, 1)
    return np.linalg.norm(a[None] + t[..., None] * ab[None] - points[:, None], axis=-1).min(axis=1)


def _segments(paths) -> list[tuple[np.ndarray, np.ndarray]]:
    out = []
    for i in range(len(paths)):
        p = paths[i] if not paths.closed[i] else np.vstack([paths[i], paths[i][:1]])
        out += list(pairwise(p))
    return out


def test_interpenetrating_boxes_intersection_polygon():
    big = box([-1, -1, -1], [1, 1, 1])
    small = box([-0.25, -0.5, 0.5], [0.25, 0.5, 1.5])  # pokes out of the big box's top face
    mesh = trimesh.util.concatenate([big, small])
    cam = persp([3, -4, 5], [0, 0, 0], [0, 0, 1])
    # hidden kept whole where it meets the visible part (visible wins would trim its ends)
    d = lineart.render(mesh, cam, hidden=True, hidden_under_visible=True)
    # the intersection is the small box's section at z = 1: (+-0.25, +-0.5, 1)
    rect, _ = cam.project(np.array([[-0.25, -0.5, 1.0], [0.25, -0.5, 1.0], [0.25, 0.5, 1.0], [-0.25, 0.5, 1.0]]))
    inter = d.paths("intersection")
    assert len(inter) == 1
    assert _on_polygon(inter.vertices, rect).max() < 1e-6
    # the small box hides the far part of its own base: visible + hidden = the whole perimeter
    visible = sum(np.linalg.norm(b - a) for a, b in _segments(inter))
    hidden = sum(
        np.linalg.norm(b - a)
        for a, b in _segments(d.paths("hidden"))
        if _on_polygon(np.array([a, b, (a + b) / 2]), rect).max() < 1e-6
    )
    perimeter = np.linalg.norm(rect - np.roll(rect, -1, axis=0), axis=1).sum()
    assert 0 < visible < perimeter
    assert visible + hidden == pytest.approx(perimeter, abs=1e-6)
    # the small box's vertical edges are cut where they enter the big box: nothing drawn below z = 1
    inside, _ = cam.project(np.array([[0.25, -0.5, 0.75]]))
    allv = np.concatenate([layer.paths.vertices for layer in d.layers if len(layer.paths) and layer.name != "hidden"])
    assert np.linalg.norm(allv - inside, axis=1).min() > 1.0


def test_intersections_can_be_switched_off():
    big = box([-1, -1, -1], [1, 1, 1])
    small = box([-0.25, -0.5, 0.5], [0.25, 0.5, 1.5])
    d = lineart.render(trimesh.util.concatenate([big, small]), view="iso", intersections=False)
    assert len(d.paths("intersection")) == 0


# ------------------------------------------------------------------ smooth and open surfaces


def test_sphere_outline_is_one_closed_path():
    """The outline is one closed path; the only other lines are folds just inside it (the grazing
    faces next to the outline show a depth jump 1.5-3 px inside it, lines of the per-pixel
    reference: lineart.lines.perceptual.FOLD_DOUBLE_PX), all in the silhouette layer."""
    from lineart.core.proximity import points_near_any

    d = lineart.render(trimesh.creation.icosphere(4), view="iso")
    sil = d.paths("silhouette")
    closed = [p for p, c in zip(sil.as_list(), sil.closed) if c]
    assert len(closed) == 1 and total_paths(d) == len(sil)
    outline = np.stack([closed[0], np.roll(closed[0], -1, axis=0)], axis=1)
    others = np.concatenate([p for p, c in zip(sil.as_list(), sil.closed) if not c] or [np.zeros((0, 2))])
    assert len(others) <= 10 and points_near_any(others, outline, 3.0).all()


def test_torus_from_above_has_outer_and_inner_outline():
    R, r = 2.0, 0.6
    torus = trimesh.creation.torus(major_radius=R, minor_radius=r, major_sections=96, minor_sections=48)
    cam = ortho([0, 0, 10], [0, 0, 0], [0, 1, 0], 6.0)
    d = lineart.render(torus, cam)
    sil = d.paths("silhouette")
    assert len(sil) == 2 and sil.closed.all()
    s = cam.scale
    radii = sorted(np.linalg.norm(p - [200, 200], axis=1).mean() / s for p in sil)
    assert radii[0] == pytest.approx(R - r, rel=2e-3)
    assert radii[1] == pytest.approx(R + r, rel=2e-3)


def test_torus_oblique_inner_silhouette_is_partly_hidden():
    torus = trimesh.creation.torus(major_radius=2.0, minor_radius=0.6, major_sections=96, minor_sections=48)
    d = lineart.render(torus, persp([0, -7, 3], [0, 0, 0], [0, 0, 1], fov=45.0), hidden=True)
    assert len(d.paths("silhouette")) >= 2
    assert len(d.paths("hidden")) >= 1


@pytest.mark.parametrize("eye", [[3, -4, 5], [3, -4, -5]])
def test_open_plane_shows_its_border_from_both_sides(eye):
    plane = trimesh.creation.box(extents=[2, 2, 0.001])
    grid = trimesh.Trimesh(
        *trimesh.remesh.subdivide_to_size(
            np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float), np.array([[0, 1, 2], [0, 2, 3]]), 0.2
        )
    )
    del plane
    d = lineart.render(grid, persp(eye, [0, 0, 0], [0, 0, 1]))
    border = d.paths("border")
    assert len(border) == 1 and border.closed[0] and len(border[0]) == 4
    assert total_paths(d) == 1


def test_two_material_plane_has_one_material_line():
    verts = np.array([[-1, -1, 0], [0, -1, 0], [0, 1, 0], [-1, 1, 0], [1, -1, 0], [1, 1, 0]], float)
    left = trimesh.Trimesh(verts, [[0, 1, 2], [0, 2, 3]], process=False)
    right = trimesh.Trimesh(verts, [[1, 4, 5], [1, 5, 2]], process=False)
    left.visual = trimesh.visual.TextureVisuals(
        material=trimesh.visual.material.SimpleMaterial(name="a", diffuse=[255, 0, 0, 255])
    )
    right.visual = trimesh.visual.TextureVisuals(
        material=trimesh.visual.material.SimpleMaterial(name="b", diffuse=[0, 255, 0, 255])
    )
    scene = trimesh.Scene([left, right])
    d = lineart.render(scene, persp([2, -3, 4], [0, 0, 0], [0, 0, 1]))
    mat = d.paths("material")
    assert len(mat) == 1 and len(mat[0]) == 2
    expect, _ = d.camera.project(np.array([[0, -1, 0.0], [0, 1, 0.0]]))
    assert np.linalg.norm(np.sort(mat[0], axis=0) - np.sort(expect, axis=0)) < 1e-6
    assert len(d.paths("border")) == 1


def _wall_on_slab() -> trimesh.Trimesh:
    # floor z = 0 over [-1, 1]^2 in two halves, wall x = 0 rising from it (non-manifold base edge)
    v = np.array(
        [[-1, -1, 0], [0, -1, 0], [0, 1, 0], [-1, 1, 0], [1, -1, 0], [1, 1, 0], [0, -1, 1], [0, 1, 1]], dtype=float
    )
    f = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2], [1, 2, 7], [1, 7, 6]])
    return trimesh.Trimesh(v, f, process=False)


def test_non_manifold_wall_on_slab():
    mesh = lineart.load(_wall_on_slab())
    base = np.flatnonzero((mesh.edges == [1, 2]).all(axis=1))[0]
    above = persp([3, -4, 3], [0, 0, 0], [0, 0, 1])
    below = persp([3, -4, -3], [0, 0, 0], [0, 0, 1])
    ea = classify(mesh, above, 60.0, cull=False)
    eb = classify(mesh, below, 60.0, cull=False)
    ta = ea.types[np.searchsorted(ea.edge, base)] if base in ea.edge else 0
    tb = eb.types[np.searchsorted(eb.edge, base)] if base in eb.edge else 0
    assert ta & EdgeType.CREASE  # the wall meets the floor at 90 degrees: a line
    assert not (tb & (EdgeType.CREASE | EdgeType.SILHOUETTE))  # the flat underside: no line
    d = lineart.render(mesh, below)
    c, _ = below.project(mesh.vertices[[1, 2]])
    allv = np.concatenate([layer.paths.vertices for layer in d.layers if len(layer.paths)])
    mid = c.mean(axis=0)
    assert np.linalg.norm(allv - mid, axis=1).min() > 5.0


# ------------------------------------------------------------------ cameras, clipping, empties


def test_camera_inside_a_closed_box_sees_the_far_walls():
    room = box([-5, -5, -5], [5, 5, 5])
    cam = persp([0, 0, 0], [1, 0.3, 0.2], [0, 0, 1], fov=90.0)
    d = lineart.render(room, cam)
    n = sum(len(layer.paths) for layer in d.layers)
    assert n >= 1
    v = np.concatenate([layer.paths.vertices for layer in d.layers if len(layer.paths)])
    assert np.isfinite(v).all()
    assert (v >= -1e-6).all() and (v[:, 0] <= 400 + 1e-6).all() and (v[:, 1] <= 400 + 1e-6).all()


def test_geometry_behind_the_camera_is_clipped_not_wrapped():
    # a long bar passing under and behind the camera
    bar = box([-0.2, -20, -1.2], [0.2, 20, -0.8])
    cam = persp([0, 0, 0], [0, 1, -0.2], [0, 0, 1], fov=60.0)
    d = lineart.render(bar, cam)
    v = np.concatenate([layer.paths.vertices for layer in d.layers if len(layer.paths)])
    assert np.isfinite(v).all()
    assert (v >= -1e-6).all() and (v <= 400 + 1e-6).all()
    assert len(v) > 0


def test_mesh_outside_the_view_gives_an_empty_drawing_and_a_warning():
    cam = persp([0, -5, 0], [0, -10, 0], [0, 0, 1])  # looking away
    d = lineart.render(trimesh.creation.box(), cam)
    assert all(len(layer.paths) == 0 for layer in d.layers)
    assert d.warnings and "empty" in d.warnings[0]
    svg = d.svg_string()
    assert "groupmode" not in svg and svg.startswith("<svg")


def test_output_is_deterministic():
    a = lineart.render(DATA / "triceratops.off").svg_string()
    b = lineart.render(DATA / "triceratops.off").svg_string()
    assert a == b


def test_renderer_reuses_its_embree_scene():
    r = lineart.Renderer(DATA / "nut.ply")
    occ = r.occluder
    r.render(view="front")
    r.render(view="top")
    assert r.occluder is occ


# ------------------------------------------------------------------ visibility against an independent ray test


@pytest.mark.parametrize("name", ["nut.ply", "pinion.off", "regr01/regr01.obj", "airplane.ply"])
def test_visible_pieces_are_unoccluded_by_an_independent_ray_test(name):
    """Sample every drawn segment densely and cast rays with trimesh's own (pure numpy)
    intersector, not Embree: no sample may lie behind a surface by more than a tolerance."""
    from trimesh.ray.ray_triangle import RayMeshIntersector

    r = lineart.Renderer(DATA / name)
    d = r.render(view="iso", size=(512, 512), perceptual=False)
    cam = d.camera
    mesh = r.mesh
    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    inter = RayMeshIntersector(tm)
    rng = np.random.default_rng(0)
    pts = []
    for layer in d.layers:
        if layer.name == "intersection":
            continue  # those lie on no mesh edge; the depth below is that of mesh edges
        p = layer.paths
        for i in range(len(p)):
            poly = p[i] if not p.closed[i] else np.vstack([p[i], p[i][:1]])
            for a, b in pairwise(poly):
                t = rng.uniform(0.1, 0.9, size=3)
                pts.append(a + t[:, None] * (b - a))
    px = np.concatenate(pts)
    o, dirs = cam.pixel_rays(px)
    # depth of the drawn line at that pixel: the nearest hit of the line's own surface is not
    # known here, so test the weaker, independent statement: the first hit along the ray is
    # within a small tolerance of some mesh edge point projected there (lines are never drawn
    # over a surface that lies in front of every edge at that pixel)
    locs, ray_idx, _ = inter.intersects_location(o, dirs, multiple_hits=False)
    first = np.full(len(px), np.inf)
    first[ray_idx] = np.linalg.norm(locs - o[ray_idx], axis=1)
    # depth of the mesh edges under each sample: reproject the drawing's 3D pieces
    edges = mesh.vertices[mesh.edges]
    e_px = np.stack([cam.project(edges[:, 0])[0], cam.project(edges[:, 1])[0]], axis=1)
    hits_ok = 0
    for k in range(len(px)):
        q = px[k]
        a, b = e_px[:, 0], e_px[:, 1]
        ab = b - a
        t = np.clip(((q - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-12), 0, 1)
        dist = np.linalg.norm(a + t[:, None] * ab - q, axis=1)
        near = np.flatnonzero(dist < 0.05)
        if len(near) == 0:
            continue  # intersection-line points lie on no mesh edge
        # image parameter -> parameter along the 3D edge (perspective-correct)
        z0 = cam.camera_coords(edges[near, 0])[:, 2]
        z1 = cam.camera_coords(edges[near, 1])[:, 2]
        mu = t[near]
        lam = mu * z0 / ((1 - mu) * z1 + mu * z0) if cam.perspective else mu
        pe = edges[near, 0] + lam[:, None] * (edges[near, 1] - edges[near, 0])
        depth = np.linalg.norm(pe - o[k], axis=1).min()
        tol = 1e-4 * mesh.scale + 2.5 * cam.footprint(depth)  # the grazing allowance of visibility
        assert first[k] >= depth - tol - 1e-9, f"sample {q} is drawn {depth - first[k]:.3g} behind a surface"
        hits_ok += 1
    assert hits_ok > 0.8 * len(px)
