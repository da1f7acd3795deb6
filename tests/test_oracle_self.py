"""Tests of the oracle itself (tests/oracle.py) on constructed scenes with known answers.

They need no part of ``lineart``. Projections are recomputed here from CAMERA.md's formulas
rather than taken from the oracle, so that a wrong oracle camera cannot pass its own test.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from shapely.geometry import LineString, MultiLineString, Point, Polygon
from shapely.ops import unary_union

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import oracle

# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def project(cam: dict, points: np.ndarray) -> np.ndarray:
    """(N, 3) world points -> (N, 2) pixel coordinates, CAMERA.md formulas written out again."""
    eye, target, up = (np.asarray(cam[k], dtype=float) for k in ("eye", "target", "up"))
    f = (target - eye) / np.linalg.norm(target - eye)
    r = np.cross(f, up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = np.asarray(points, dtype=float) - eye
    x, y, z = d @ r, d @ u, d @ f
    w, h = cam["width"], cam["height"]
    if cam.get("ortho_height") is not None:
        s = h / cam["ortho_height"]
        return np.stack([w / 2 + s * x, h / 2 - s * y], axis=1)
    s = (h / 2) / math.tan(math.radians(cam["fov_deg"]) / 2)
    return np.stack([w / 2 + s * x / z, h / 2 - s * y / z], axis=1)


def pixel_centres(mask: np.ndarray) -> np.ndarray:
    """(K, 2) image coordinates (x, y) of the centres of the True pixels of an (H, W) mask."""
    j, i = np.nonzero(mask)
    return np.stack([i + 0.5, j + 0.5], axis=1)


def max_distance(points: np.ndarray, geom) -> float:
    """Largest distance of (K, 2) points from a shapely geometry (0 for no points)."""
    if len(points) == 0:
        return 0.0
    return max(geom.distance(Point(p)) for p in points)


def coverage_gap(reference: np.ndarray, line, step: float = 0.5, skip_ends: float = 0.0) -> float:
    """Largest distance from a point sampled along ``line`` to the nearest reference pixel centre."""
    pts = pixel_centres(reference)
    length = line.length
    ts = np.arange(skip_ends, length - skip_ends + 1e-9, step)
    samples = np.array([line.interpolate(t).coords[0] for t in ts])
    d = np.sqrt(((samples[:, None, :] - pts[None, :, :]) ** 2).sum(-1)).min(axis=1)
    return float(d.max())


def outline_pixels(reference: np.ndarray, hits: oracle.PixelHits) -> np.ndarray:
    """Reference pixels that hit the mesh and have a 4-neighbour that hits nothing."""
    bg = hits.face < 0
    pad = np.pad(bg, 1, constant_values=True)
    near_bg = pad[:-2, 1:-1] | pad[2:, 1:-1] | pad[1:-1, :-2] | pad[1:-1, 2:]
    return reference & ~bg & near_bg


def unit_cube() -> trimesh.Trimesh:
    return trimesh.creation.box(bounds=[[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])


CUBE_PERSPECTIVE = {
    "eye": [3.5, -2.5, 3.5],
    "target": [0.5, 0.5, 0.5],
    "up": [0.0, 0.0, 1.0],
    "fov_deg": 30.0,
    "ortho_height": None,
    "width": 240,
    "height": 200,
}
CUBE_ORTHO = dict(CUBE_PERSPECTIVE, fov_deg=None, ortho_height=2.2)

# a camera looking obliquely down at the unit square [0, 1]^2 of the z = 0 plane
PLANE_CAMERA = {
    "eye": [1.3, -1.2, 1.8],
    "target": [0.5, 0.5, 0.0],
    "up": [0.0, 0.0, 1.0],
    "fov_deg": 45.0,
    "ortho_height": None,
    "width": 200,
    "height": 180,
}


def grid(
    n: int, x0: float = 0.0, y0: float = 0.0, size: float = 1.0, z_jitter: float = 0.0, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """An n x n grid of quads, each split into two triangles (alternating diagonals), with
    randomly flipped winding. Returns ((V, 3) vertices, (F, 3) faces)."""
    rng = np.random.default_rng(seed)
    xs = np.linspace(x0, x0 + size, n + 1)
    ys = np.linspace(y0, y0 + size, n + 1)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    Z = rng.uniform(-z_jitter, z_jitter, X.shape) if z_jitter else np.zeros_like(X)
    verts = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    vid = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    faces = []
    for a in range(n):
        for b in range(n):
            v00, v10, v01, v11 = vid[a, b], vid[a + 1, b], vid[a, b + 1], vid[a + 1, b + 1]
            if (a + b) % 2:
                faces += [[v00, v10, v11], [v00, v11, v01]]
            else:
                faces += [[v00, v10, v01], [v10, v11, v01]]
    faces = np.array(faces)
    flip = rng.random(len(faces)) < 0.5
    faces[flip] = faces[flip][:, ::-1]
    return verts, faces


def square_outline(cam: dict, x0=0.0, y0=0.0, size=1.0) -> Polygon:
    corners = np.array([[x0, y0, 0], [x0 + size, y0, 0], [x0 + size, y0 + size, 0], [x0, y0 + size, 0]])
    return Polygon(project(cam, corners))


# --------------------------------------------------------------------------------------------
# camera and rays
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("cam", [CUBE_PERSPECTIVE, CUBE_ORTHO], ids=["perspective", "ortho"])
def test_rays_pass_through_pixel_centres(cam: dict) -> None:
    origins, dirs = oracle.generate_rays(cam, near=0.01)
    h, w = cam["height"], cam["width"]
    assert origins.shape == dirs.shape == (h, w, 3)
    assert np.allclose(np.linalg.norm(dirs, axis=-1), 1.0)
    f = np.subtract(cam["target"], cam["eye"])
    f /= np.linalg.norm(f)
    # every origin lies on the near plane
    assert np.allclose((origins - np.asarray(cam["eye"])) @ f, 0.01)
    for j, i in [(0, 0), (h - 1, w - 1), (17, 123), (h // 2, w // 2)]:
        p = origins[j, i] + 3.7 * dirs[j, i]
        assert np.allclose(project(cam, p[None])[0], [i + 0.5, j + 0.5], atol=1e-9)
    if cam["ortho_height"] is not None:
        assert np.allclose(dirs, f)


# --------------------------------------------------------------------------------------------
# the unit cube: outline on the projected hexagon, three inner creases
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("cam", [CUBE_PERSPECTIVE, CUBE_ORTHO], ids=["perspective", "ortho"])
def test_cube_outline_on_projected_hexagon(cam: dict) -> None:
    mesh = oracle.load_mesh(unit_cube())
    hits = oracle.cast_pixels(mesh, cam)
    ref = oracle.reference_lines(mesh, cam, crease_deg=60.0, hits=hits)
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    hexagon = Polygon(project(cam, corners)).convex_hull
    assert len(hexagon.exterior.coords) == 7  # a hexagon (closed ring of 6 + 1)
    # visible faces are x = 1, y = 0, z = 1: the near corner (1, 0, 1) has three visible edges
    near = project(cam, np.array([[1.0, 0.0, 1.0]]))[0]
    inner = MultiLineString(
        [(tuple(near), tuple(project(cam, np.array([q], dtype=float))[0])) for q in ([0, 0, 1], [1, 1, 1], [1, 0, 0])]
    )
    outline = outline_pixels(ref, hits)
    assert outline.sum() > 0.8 * hexagon.length
    # outline pixels (the nearer = the cube's pixel) lie on the hexagon, inside it
    assert max_distance(pixel_centres(outline), hexagon.exterior) <= 1.0
    assert all(hexagon.buffer(1e-9).contains(Point(p)) for p in pixel_centres(outline))
    # every reference pixel is on the hexagon or on one of the three inner edges
    assert max_distance(pixel_centres(ref), unary_union([hexagon.exterior, inner])) <= 1.0
    # and the hexagon and the inner edges are fully drawn
    assert coverage_gap(ref, hexagon.exterior) <= 1.5
    for seg in inner.geoms:
        assert coverage_gap(ref, seg, skip_ends=1.0) <= 1.0
    # the background pixels of the hexagon's neighbourhood are never line pixels
    assert not (ref & (hits.face < 0)).any()


def test_cube_creases_vanish_above_90_degrees() -> None:
    mesh = oracle.load_mesh(unit_cube())
    cam = CUBE_PERSPECTIVE
    ref_90 = oracle.reference_lines(mesh, cam, crease_deg=90.0)  # "at least": 90 degree edges drawn
    ref_91 = oracle.reference_lines(mesh, cam, crease_deg=91.0)
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    hexagon = Polygon(project(cam, corners)).convex_hull
    assert max_distance(pixel_centres(ref_91), hexagon.exterior) <= 1.0
    assert ref_90.sum() > ref_91.sum() + 100


def test_cube_inconsistent_winding_and_soup_change_nothing() -> None:
    cube = unit_cube()
    ref = oracle.reference_lines(oracle.load_mesh(cube), CUBE_PERSPECTIVE)
    # triangle soup (no shared vertex indices) with every other face reversed
    tri = cube.vertices[cube.faces]
    tri[::2] = tri[::2, ::-1]
    soup = oracle.OracleMesh.from_arrays(tri.reshape(-1, 3), np.arange(len(tri) * 3).reshape(-1, 3))
    assert np.array_equal(oracle.reference_lines(soup, CUBE_PERSPECTIVE), ref)


# --------------------------------------------------------------------------------------------
# planes: coplanar faces, materials, z-fighting copies
# --------------------------------------------------------------------------------------------


def test_subdivided_plane_has_no_interior_lines() -> None:
    verts, faces = grid(25, z_jitter=0.0)
    mesh = oracle.OracleMesh.from_arrays(verts, faces)
    hits = oracle.cast_pixels(mesh, PLANE_CAMERA)
    ref = oracle.reference_lines(mesh, PLANE_CAMERA, hits=hits)
    square = square_outline(PLANE_CAMERA)
    assert len(np.unique(hits.face[hits.face >= 0])) > 500  # many faces are seen
    assert ref.sum() > 0.8 * square.length
    assert max_distance(pixel_centres(ref), square.exterior) <= 1.0
    assert coverage_gap(ref, square.exterior) <= 1.5


def test_gently_curved_surface_has_no_interior_lines() -> None:
    # a height field z = 0.05 sin(...) on the square: normals vary by a few degrees only
    verts, faces = grid(30)
    verts[:, 2] = 0.05 * np.sin(3 * verts[:, 0]) * np.cos(2 * verts[:, 1])
    mesh = oracle.OracleMesh.from_arrays(verts, faces)
    hits = oracle.cast_pixels(mesh, PLANE_CAMERA)
    ref = oracle.reference_lines(mesh, PLANE_CAMERA, hits=hits)
    outline = outline_pixels(ref, hits)
    assert ref.sum() == outline.sum()


def _two_triangle_scene(materials: tuple[tuple[str, tuple[int, ...]], ...]) -> trimesh.Scene:
    """The unit square of z = 0 as two triangles, each its own geometry with a material given
    as (name, RGBA colour)."""
    scene = trimesh.Scene()
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    for k, (tri, (name, colour)) in enumerate(zip(([0, 1, 2], [0, 2, 3]), materials)):
        mat = trimesh.visual.material.SimpleMaterial(name=name, diffuse=colour)
        geom = trimesh.Trimesh(v, [tri], process=False, visual=trimesh.visual.TextureVisuals(material=mat))
        scene.add_geometry(geom, geom_name=f"g{k}")
    return scene


def test_material_boundary_on_a_plane_draws_a_line(tmp_path: Path) -> None:
    cam = PLANE_CAMERA
    path = tmp_path / "two.glb"
    _two_triangle_scene((("red", (255, 0, 0, 255)), ("blue", (0, 0, 255, 255)))).export(path)
    mesh = oracle.load_mesh(path)  # through a file, like the shared meshes
    assert len(np.unique(mesh.face_material)) == 2
    ref = oracle.reference_lines(mesh, cam)
    square = square_outline(cam)
    diagonal = LineString(project(cam, np.array([[0, 0, 0], [1, 1, 0]], dtype=float)))
    assert max_distance(pixel_centres(ref), unary_union([square.exterior, diagonal])) <= 1.0
    assert coverage_gap(ref, diagonal, skip_ends=1.0) <= 1.0
    # the same two faces with one material: only the outline
    same = oracle.load_mesh(_two_triangle_scene((("grey", (9, 9, 9, 255)), ("grey", (9, 9, 9, 255)))))
    assert len(np.unique(same.face_material)) == 1
    ref_same = oracle.reference_lines(same, cam)
    assert max_distance(pixel_centres(ref_same), square.exterior) <= 1.0
    # same name, other colour: a different material
    named = oracle.load_mesh(_two_triangle_scene((("grey", (9, 9, 9, 255)), ("grey", (9, 9, 10, 255)))))
    assert len(np.unique(named.face_material)) == 2


def test_zfighting_copy_with_other_material_draws_no_line() -> None:
    cam = PLANE_CAMERA
    # A: the unit square as two triangles (material 0); B: a jittered 10 x 10 grid over part of
    # it, within 1e-6 of the plane (material 1): sharing no vertex with A, z-fighting with it
    va = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    fa = np.array([[0, 1, 2], [0, 2, 3]])
    vb, fb = grid(10, x0=0.25, y0=0.2, size=0.5, z_jitter=1e-6, seed=3)
    verts = np.vstack([va, vb])
    faces = np.vstack([fa, fb + len(va)])
    mats = np.r_[np.zeros(len(fa), int), np.ones(len(fb), int)]
    mesh = oracle.OracleMesh.from_arrays(verts, faces, mats)
    hits = oracle.cast_pixels(mesh, cam)
    inside = square_outline(cam, 0.3, 0.25, 0.4)
    j, i = np.nonzero(hits.face >= 0)
    in_b = np.array([inside.contains(Point(x + 0.5, y + 0.5)) for x, y in zip(i, j)])
    seen = mesh.face_material[hits.face[j[in_b], i[in_b]]]
    assert 0.1 < seen.mean() < 0.9  # both materials really fight there
    ref = oracle.reference_lines(mesh, cam, hits=hits)
    assert max_distance(pixel_centres(ref), square_outline(cam).exterior) <= 1.0


@pytest.mark.parametrize("reverse", [False, True], ids=["duplicate", "back-to-back"])
def test_coincident_copy_with_other_material_draws_no_line(reverse: bool) -> None:
    # one triangle and an exact copy of it (same vertex positions; reversed winding for
    # "back-to-back") with another material. Embree reports either copy; to make the test
    # independent of its tie-breaking, the hit faces are then forced to a checkerboard of the
    # two copies (they are coincident, so hit points and two-sided normals stay valid).
    cam = PLANE_CAMERA
    v = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 1.0, 0.0]])
    f = np.array([[0, 1, 2]])
    copy = f[:, ::-1] if reverse else f
    mesh = oracle.OracleMesh.from_arrays(np.vstack([v, v]), np.vstack([f, copy + 3]), np.array([0, 1]))
    hits = oracle.cast_pixels(mesh, cam)
    jj, ii = np.indices(hits.face.shape)
    hits.face = np.where(hits.face >= 0, (ii + jj) % 2, -1)
    ref = oracle.reference_lines(mesh, cam, hits=hits)
    assert ref.sum() == outline_pixels(ref, hits).sum() > 0
    triangle = Polygon(project(cam, v))
    assert max_distance(pixel_centres(ref), triangle.exterior) <= 1.0
    # control: the same checkerboard of two *different* coplanar faces that merely share an
    # edge's vertices would be a material boundary everywhere
    other = oracle.OracleMesh.from_arrays(
        np.vstack([v, v[[0, 1]], [[0.5, -1.0, 0.0]]]), np.array([[0, 1, 2], [3, 5, 4]]), np.array([0, 1])
    )
    hits_other = oracle.cast_pixels(other, cam)
    hits_other.face = np.where(hits.face >= 0, (ii + jj) % 2, -1)
    assert oracle.reference_lines(other, cam, hits=hits_other).sum() > 3 * ref.sum()


def test_back_to_back_faces_triangulated_differently_draw_no_line() -> None:
    # the unit square twice: front as triangles (0, 1, 2), (0, 2, 3); the back reversed and split
    # along the other diagonal, so front and back faces share two vertices, not three. Pixels are
    # given to front and back faces in a checkerboard (each pixel keeps a face that covers it).
    cam = PLANE_CAMERA
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    front = np.array([[0, 1, 2], [0, 2, 3]])
    back = np.array([[1, 0, 3], [1, 3, 2]])
    mesh = oracle.OracleMesh.from_arrays(v, np.vstack([front, back]), np.array([0, 0, 1, 1]))
    hits_front = oracle.cast_pixels(oracle.OracleMesh.from_arrays(v, front), cam)
    hits_back = oracle.cast_pixels(oracle.OracleMesh.from_arrays(v, back), cam)
    jj, ii = np.indices(hits_front.face.shape)
    hits = hits_front
    hits.face = np.where((ii + jj) % 2 == 0, hits_front.face, np.where(hits_back.face >= 0, hits_back.face + 2, -1))
    hits.face[(hits_front.face < 0) | (hits_back.face < 0)] = -1
    assert set(np.unique(hits.face)) == {-1, 0, 1, 2, 3}
    ref = oracle.reference_lines(mesh, cam, hits=hits)
    interior = ref & ~outline_pixels(ref, hits)
    # only the two diagonals (same material, coplanar: no line either) could be seen inside
    assert not interior.any()


def test_occluding_contour_is_drawn_on_the_nearer_object() -> None:
    cam = PLANE_CAMERA
    big_v, big_f = grid(4)
    small_v, small_f = grid(2, x0=0.3, y0=0.3, size=0.3)
    small_v[:, 2] += 0.2  # a small square floating above the big one, same material
    mesh = oracle.OracleMesh.from_arrays(np.vstack([big_v, small_v]), np.vstack([big_f, small_f + len(big_v)]))
    hits = oracle.cast_pixels(mesh, cam)
    ref = oracle.reference_lines(mesh, cam, hits=hits)
    corners = np.array([[0.3, 0.3, 0.2], [0.6, 0.3, 0.2], [0.6, 0.6, 0.2], [0.3, 0.6, 0.2]])
    small = Polygon(project(cam, corners))
    interior = ref & ~outline_pixels(ref, hits)
    pts = pixel_centres(interior)
    assert max_distance(pts, small.exterior) <= 1.0
    assert coverage_gap(interior, small.exterior) <= 1.5
    # every contour pixel is one of the small square's (the occluder's) pixels
    is_small = hits.face >= len(big_f)
    assert is_small[interior].all()


# --------------------------------------------------------------------------------------------
# loading
# --------------------------------------------------------------------------------------------


def test_load_mesh_applies_node_transforms_and_materials() -> None:
    scene = trimesh.Scene()
    box = unit_cube()
    scene.add_geometry(box, geom_name="box", transform=trimesh.transformations.translation_matrix([5, 0, 0]))
    scene.add_geometry(
        box, geom_name="box", node_name="second", transform=trimesh.transformations.translation_matrix([0, 7, 0])
    )
    m = oracle.load_mesh(scene)
    assert len(m.faces) == 2 * len(box.faces)
    lo, hi = m.vertices.min(0), m.vertices.max(0)
    assert np.allclose(lo, [0, 0, 0]) and np.allclose(hi, [6, 8, 1])
    assert len(np.unique(m.face_material)) == 1  # no material: one id


def test_shared_meshes_load() -> None:
    data = Path(__file__).parent / "data"
    if not (data / "yxa.glb").exists():
        pytest.skip("shared meshes not copied into tests/data")
    assert len(np.unique(oracle.load_mesh(data / "yxa.glb").face_material)) == 2
    regr = oracle.load_mesh(data / "regr01" / "regr01.obj")
    assert len(regr.faces) == 2710
    assert len(np.unique(regr.face_material)) == 12  # 11 materials + the group without one


# --------------------------------------------------------------------------------------------
# rasterizing and comparing
# --------------------------------------------------------------------------------------------

SVG = """<?xml version="1.0" encoding="UTF-8"?>
<svg xmlns="http://www.w3.org/2000/svg"
     xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape"
     width="30" height="20" viewBox="0 0 30 20">
  <style>.thick { stroke-width: 4px; stroke-dasharray: 1 1; }</style>
  <rect x="0" y="0" width="30" height="20" fill="white"/>
  <g inkscape:groupmode="layer" inkscape:label="tones" id="tones">
    <rect x="0" y="0" width="30" height="20" fill="#888"/>
  </g>
  <g inkscape:groupmode="layer" inkscape:label="silhouette" id="silhouette" opacity="0.4">
    <path class="thick" d="M 2 10.5 L 20 10.5" stroke="#f00" stroke-width="3"
          stroke-dasharray="2 2" fill="blue" style="stroke-opacity:0.3"/>
  </g>
  <g inkscape:groupmode="layer" inkscape:label="hidden" id="hidden" style="display:none">
    <path d="M 5.5 0 L 5.5 20" stroke="black"/>
  </g>
</svg>
"""


def test_rasterize_lines_single_horizontal_line() -> None:
    img = oracle.rasterize_lines(SVG, 30, 20)
    expected = np.zeros((20, 30), dtype=bool)
    expected[10, 2:20] = True
    assert img.shape == (20, 30)
    assert np.array_equal(img, expected)


def test_rasterize_lines_selects_layers() -> None:
    img = oracle.rasterize_lines(SVG, 30, 20, layers=("hidden",))
    expected = np.zeros((20, 30), dtype=bool)
    expected[:, 5] = True
    assert np.array_equal(img, expected)
    assert not oracle.rasterize_lines(SVG, 30, 20, layers=()).any()


def test_compare_identical_and_shifted() -> None:
    ref = np.zeros((64, 64), dtype=bool)
    ref[20, 5:60] = True
    ref[5:60, 40] = True
    same = oracle.compare(ref.copy(), ref)
    assert same == {"precision": 1.0, "recall": 1.0, "f1": 1.0}
    shifted = np.roll(ref, 3, axis=0)
    res = oracle.compare(shifted, ref, tol=1.5)
    assert res["precision"] < 1.0 and res["recall"] < 1.0 and res["f1"] < 1.0
    res1 = oracle.compare(np.roll(ref, 1, axis=1), ref, tol=1.5)
    assert res1["precision"] == 1.0 and res1["recall"] == 1.0


def test_compare_empty_images() -> None:
    empty = np.zeros((8, 8), dtype=bool)
    some = empty.copy()
    some[3, 3] = True
    assert oracle.compare(empty, empty) == {"precision": 1.0, "recall": 1.0, "f1": 1.0}
    assert oracle.compare(empty, some) == {"precision": 1.0, "recall": 0.0, "f1": 0.0}
    assert oracle.compare(some, empty) == {"precision": 0.0, "recall": 1.0, "f1": 0.0}


def test_overlay_colours() -> None:
    ref = np.zeros((10, 10), dtype=bool)
    drawn = np.zeros((10, 10), dtype=bool)
    ref[2, 2] = drawn[2, 3] = True  # agreement within tolerance
    ref[8, 8] = True  # miss
    drawn[0, 9] = True  # false line
    img = oracle.overlay(drawn, ref)
    assert tuple(img[2, 2]) == tuple(img[2, 3]) == (0, 0, 0)
    assert tuple(img[8, 8]) == (255, 0, 0)
    assert tuple(img[0, 9]) == (0, 0, 255)
    assert tuple(img[5, 5]) == (255, 255, 255)
