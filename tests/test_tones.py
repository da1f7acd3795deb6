"""Cel-shading tone regions and hatching (lineart.fills.tones, lineart.fills.hatch).

Known answers: a cube has one region per visible face with the tone its normal gets; a sphere
lit from the viewer has three regions whose areas are the projected spherical caps; the hidden
part of a rear object is in no region. Every shared mesh is compared with the per-pixel oracle
(tests/oracle.py, ORACLE.md "Tones"): at least 99.5 % of the object pixels more than 1 px from a
reference tone boundary agree, no background pixel is filled, regions do not overlap and their
union is the visible silhouette.
"""

from __future__ import annotations

import json
import math
import os
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import shapely
import trimesh

import lineart
from lineart import Camera
from lineart.core.errors import OptionError
from lineart.core.pathops import pen_up_length
from lineart.core.units import Page
from lineart.fills.hatch import HatchSpec, HatchStyle, hatch_paths, page_scale
from lineart.fills.options import ToneOptions
from lineart.fills.tones import Ramp, Shading
from lineart.mesh.model import Material, Mesh

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import oracle
from common import shared_meshes

DATA = Path(__file__).parent / "data"
INK = "{http://www.inkscape.org/namespaces/inkscape}"
SVG = "{http://www.w3.org/2000/svg}"


def box_mesh(centres: list[tuple[float, float, float]], names: list[str]) -> Mesh:
    """Unit cubes at ``centres``, one material each (a lineart Mesh, used as is)."""
    verts, faces, mats = [], [], []
    for k, c in enumerate(centres):
        b = trimesh.creation.box()
        faces.append(np.asarray(b.faces) + sum(len(v) for v in verts))
        verts.append(np.asarray(b.vertices) + np.asarray(c))
        mats.append(np.full(len(b.faces), k))
    mat = np.concatenate(mats)
    return Mesh(np.vstack(verts), np.vstack(faces), mat, mat, tuple(Material(n, (0.8, 0.8, 0.8)) for n in names))


def hull_px(cam: Camera, points: np.ndarray) -> shapely.Polygon:
    return shapely.MultiPoint(cam.project(np.asarray(points, dtype=float))[0]).convex_hull


# ------------------------------------------------------------------------------ known answers
def test_cube_one_region_per_visible_face() -> None:
    mesh = box_mesh([(0.0, 0.0, 0.0)], ["cube"])
    renderer = lineart.Renderer(mesh)
    cam = renderer.camera(view="iso", size=(800, 800))
    light = np.array([0.5, -0.1, 0.86])
    drawing = renderer.render(cam, tones=3, light=light)
    regs = drawing.regions
    L = light / np.linalg.norm(light)
    # iso sees +x, -y, +z: n.L = 0.50 (mid), 0.10 (shadow), 0.86 (highlight)
    faces = {(0, 1.0): "mid", (1, -1.0): "shadow", (2, 1.0): "highlight"}
    assert len(regs) == 3
    for (axis, sign), tone in faces.items():
        n = np.zeros(3)
        n[axis] = sign
        assert regs.ramp.names[regs.ramp.tone(np.array([n @ L]))[0]] == tone
        corners = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
        corners = corners[corners[:, axis] == 0.5 * sign]
        expected = hull_px(cam, corners)
        got = regs.get("cube", tone)
        assert got.geom_type == "Polygon" and len(got.interiors) == 0
        assert len(got.exterior.coords) == 5  # the face's two triangles merged into one quad
        assert got.symmetric_difference(expected).area < 1e-6 * expected.area
    outline = hull_px(cam, np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]))
    assert abs(regs.area - outline.area) < 1e-6 * outline.area


ORTHO_FRONT = Camera(
    eye=(0.0, 0.0, 10.0),
    target=(0.0, 0.0, 0.0),
    up=(0.0, 1.0, 0.0),
    fov_deg=None,
    ortho_height=2.2,
    width=880,
    height=880,
)


@pytest.fixture(scope="module")
def sphere_renderer() -> lineart.Renderer:
    return lineart.Renderer(trimesh.creation.icosphere(5))


@pytest.mark.parametrize("smooth, tol", [(False, 0.02), (True, 0.002)])
def test_sphere_three_tones_match_spherical_caps(sphere_renderer: lineart.Renderer, smooth: bool, tol: float) -> None:
    # lit from the viewer: tone >= k where n.z >= t_k, a cap that projects to a disc of radius sqrt(1 - t^2)
    drawing = sphere_renderer.render(ORTHO_FRONT, tones=3, light=(0.0, 0.0, 1.0), smooth_tones=smooth)
    regs = drawing.regions
    s2 = ORTHO_FRONT.scale**2
    r2 = [1.0, 1.0 - 0.25**2, 1.0 - 0.75**2, 0.0]
    holes = {"shadow": 1, "mid": 1, "highlight": 0}
    for k, name in enumerate(("shadow", "mid", "highlight")):
        g = regs.tone_geometry(name)
        expected = math.pi * s2 * (r2[k] - r2[k + 1])
        assert g.geom_type == "Polygon", name  # one polygon per tone, merged across faces
        assert len(g.interiors) == holes[name]
        assert abs(g.area / expected - 1.0) < tol, (name, g.area / expected - 1.0)


def test_sphere_oblique_light_areas_match_quadrature(sphere_renderer: lineart.Renderer) -> None:
    # light 50 degrees off the view axis: compare with a fine quadrature over the unit disc
    L = np.array([math.sin(math.radians(50.0)), 0.0, math.cos(math.radians(50.0))])
    regs = sphere_renderer.render(ORTHO_FRONT, tones=3, light=L, smooth_tones=True).regions
    n = 2000
    x = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    X, Y = np.meshgrid(x, x)
    inside = X**2 + Y**2 < 1.0
    Z = np.sqrt(np.clip(1.0 - X**2 - Y**2, 0.0, None))
    i = np.clip(X * L[0] + Z * L[2], 0.0, 1.0)
    tone = (i >= 0.25).astype(int) + (i >= 0.75)
    cell = (2.0 / n) ** 2 * ORTHO_FRONT.scale**2
    for k, name in enumerate(("shadow", "mid", "highlight")):
        expected = float((inside & (tone == k)).sum()) * cell
        assert abs(regs.tone_geometry(name).area / expected - 1.0) < 0.01, name


def test_hidden_part_of_rear_object_is_in_no_region() -> None:
    mesh = box_mesh([(0.0, 0.0, 0.0), (0.5, 3.0, 0.3)], ["front", "rear"])
    cam = Camera(
        eye=(0.0, -10.0, 0.0),
        target=(0.0, 0.0, 0.0),
        up=(0.0, 0.0, 1.0),
        fov_deg=None,
        ortho_height=3.0,
        width=600,
        height=600,
    )
    regs = lineart.render(mesh, cam, tones=3).regions
    front_sq = hull_px(cam, [[-0.5, -0.5, -0.5], [0.5, -0.5, -0.5], [0.5, -0.5, 0.5], [-0.5, -0.5, 0.5]])
    rear_sq = hull_px(cam, [[0.0, 2.5, -0.2], [1.0, 2.5, -0.2], [1.0, 2.5, 0.8], [0.0, 2.5, 0.8]])
    rear = shapely.union_all([g for g, m in zip(regs.geometry, regs.material) if regs.material_names[m] == "rear"])
    front = shapely.union_all([g for g, m in zip(regs.geometry, regs.material) if regs.material_names[m] == "front"])
    assert rear.intersection(front_sq).area < 1e-6 * front_sq.area
    visible = rear_sq.difference(front_sq)
    assert rear.symmetric_difference(visible).area < 1e-6 * visible.area
    assert front.symmetric_difference(front_sq).area < 1e-6 * front_sq.area


def test_two_sided_lighting_of_a_surface_seen_from_behind() -> None:
    plane = trimesh.Trimesh([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], [[0, 1, 2], [0, 2, 3]], process=False)
    cam = Camera(
        eye=(0.0, 0.0, -5.0),
        target=(0.0, 0.0, 0.0),
        up=(0.0, 1.0, 0.0),
        fov_deg=None,
        ortho_height=3.0,
        width=300,
        height=300,
    )
    # normal +z faces away from the eye; turned towards it, a light from the viewer gives i = 1
    regs = lineart.render(plane, cam, tones=3, light_camera=(0.0, 0.0, 1.0)).regions
    assert [regs.ramp.names[t] for t in regs.tone] == ["highlight"]
    assert abs(regs.area - (2.0 * cam.scale) ** 2) < 1e-6 * regs.area


def test_default_light_is_the_camera_frame_direction() -> None:
    renderer = lineart.Renderer(DATA / "nut.ply")
    cam = renderer.camera(view="iso", size=(400, 400))
    a = renderer.render(cam, tones=3).regions
    b = renderer.render(cam, tones=3, light=cam.camera_direction((-0.5, 0.6, 0.8))).regions
    assert len(a) == len(b) and all(g.equals(h) for g, h in zip(a.geometry, b.geometry))


def test_fill_colour_is_the_classic_shader_formula() -> None:
    def srgb(x: float) -> float:
        return 12.92 * x if x <= 0.0031308 else 1.055 * x ** (1 / 2.4) - 0.055

    c = srgb(0.8)  # the default grey material, encoded for display
    expected = {}
    for name, cel in (("shadow", 0.4), ("mid", 0.7), ("highlight", 1.0)):
        rgb = [min(1.0, 0.8 * ac * c + c * 1.0 * cel) for ac in (0.075, 0.075, 0.2)]
        expected[name] = "#" + "".join(f"{round(v * 255):02x}" for v in rgb)
    regs = lineart.render(DATA / "nut.ply", size=(300, 300), tones=3).regions
    for fill, tone in zip(regs.fill, regs.tone):
        assert fill == expected[regs.ramp.names[tone]]
    assert Shading(ambient=0.0).fill((1.0, 1.0, 1.0), (0.4, 0.0, 1.0)) == "#6600ff"


# ------------------------------------------------------------------------------ the oracle
@pytest.mark.parametrize("name", shared_meshes())
def test_regions_match_per_pixel_oracle(name: str) -> None:
    path = DATA / name
    drawing = lineart.render(path, view="iso", size=(1024, 1024), tones=3)
    cam = drawing.camera.to_dict()
    svg = drawing.svg_string()
    mesh = oracle.load_mesh(path)
    hits = oracle.cast_pixels(mesh, cam)
    light = oracle.camera_direction(cam, (-0.5, 0.6, 0.8))
    ref = oracle.reference_tones(mesh, cam, light, (0.25, 0.75), hits=hits)
    masks = [oracle.rasterize_fill(svg, 1024, 1024, tone) for tone in ("shadow", "mid", "highlight")]
    res = oracle.compare_tones(ref, masks, margin_px=1.0)
    assert res["agreement"] >= 0.995, (name, res)
    assert res["background_filled"] == 0.0, (name, res)
    regs = drawing.regions
    areas = shapely.area(regs.geometry)
    union = shapely.union_all(regs.geometry).area
    assert abs(areas.sum() - union) <= 1e-6 * union, name  # no overlaps
    object_px = float((ref >= 0).sum())
    assert abs(union / object_px - 1.0) < 0.005, (name, union, object_px)  # the visible silhouette


# ------------------------------------------------------------------------------ SVG
def _layers(svg: str) -> list[ET.Element]:
    root = ET.fromstring(svg)
    return [el for el in root if el.tag == f"{SVG}g" and el.get(f"{INK}groupmode") == "layer"]


def _group_text(svg: str, label: str) -> str:
    start = svg.index(f'id="layer-{label}"')
    start = svg.rindex("<g", 0, start)
    return svg[start : svg.index("</g>", start)]


def test_svg_tones_layer_below_lines_with_sub_layers() -> None:
    renderer = lineart.Renderer(DATA / "nut.ply")
    cam = renderer.camera(view="iso", size=(500, 500))
    plain = renderer.render(cam).svg_string()
    toned = renderer.render(cam, tones=3).svg_string()
    top = _layers(toned)
    assert top[0].get(f"{INK}label") == "tones" and top[0].get("stroke") == "none"
    subs = [g.get(f"{INK}label") for g in top[0]]
    assert subs == ["shadow", "mid", "highlight"]
    for sub in top[0]:
        assert sub.get(f"{INK}groupmode") == "layer"
        for path in sub:
            assert path.get("fill-rule") == "evenodd" and path.get("fill", "").startswith("#")
            assert path.get("stroke") is None
    assert [g.get(f"{INK}label") for g in top[1:]] == [g.get(f"{INK}label") for g in _layers(plain)]
    for g in _layers(plain):  # the line layers are byte for byte the same
        label = g.get(f"{INK}label")
        assert _group_text(plain, label) == _group_text(toned, label)
    assert "tones" not in json.dumps(lineart.output.svg.read_metadata(plain)["settings"])
    assert lineart.output.svg.read_metadata(toned)["settings"]["tones"]["names"] == ["shadow", "mid", "highlight"]
    assert renderer.render(cam, tones=3).svg_string() == toned  # deterministic


def test_no_lines_and_no_tones() -> None:
    renderer = lineart.Renderer(DATA / "nut.ply")
    cam = renderer.camera(view="iso", size=(400, 400))
    only_tones = renderer.render(cam, tones=2, lines=False)
    assert [layer.kind for layer in only_tones.layers] == ["regions"]
    assert only_tones.regions.ramp.names == ("shadow", "highlight")
    hatch_only = renderer.render(cam, tones=3, fill_tones=False, hatch=True, lines=False)
    assert [layer.name for layer in hatch_only.layers] == ["hatch-shadow", "hatch-mid"]
    labels = [g.get(f"{INK}label") for g in _layers(hatch_only.svg_string())]
    assert labels == ["hatch-shadow", "hatch-mid"]  # top-level layers, for vpype / AxiDraw
    assert hatch_only.regions is not None
    # no line is decided without line layers, and the tones do not depend on them
    assert hatch_only.stats["pieces"] == 0
    with_lines = renderer.render(cam, tones=3, fill_tones=False, hatch=True)
    for name in ("hatch-shadow", "hatch-mid"):
        assert np.array_equal(hatch_only.paths(name).vertices, with_lines.paths(name).vertices)


# ------------------------------------------------------------------------------ hatching
def _directions(paths: lineart.Paths) -> np.ndarray:
    v = paths.vertices.reshape(-1, 2, 2)
    d = v[:, 1] - v[:, 0]
    return np.degrees(np.arctan2(-d[:, 1], d[:, 0])) % 180.0


def test_hatch_lines_clipped_to_regions_at_spacing_and_angle() -> None:
    drawing = lineart.render(
        DATA / "nut.ply",
        view="iso",
        size=(600, 600),
        tones=3,
        hatch={"shadow": HatchStyle(3.0, 30.0, cross=True), "mid": HatchStyle(5.0, 45.0)},
    )
    regs = drawing.regions
    assert "hatch-highlight" not in drawing.layer_names
    mid = drawing.paths("hatch-mid")
    shadow = drawing.paths("hatch-shadow")
    assert len(mid) > 10 and len(shadow) > 10
    assert np.all(np.diff(mid.offsets) == 2) and not mid.closed.any()
    assert np.allclose(_directions(mid), 45.0, atol=1e-6)
    assert set(np.round(_directions(shadow), 6)) == {30.0, 120.0}
    for paths, tone, spacing in ((mid, "mid", 5.0), (shadow, "shadow", 3.0)):
        region = regs.tone_geometry(tone)
        lines = shapely.linestrings(paths.vertices.reshape(-1, 2, 2))
        assert shapely.covers(region.buffer(1e-6), lines).all()
        # every line lies on the global grid (k + 1/2) * spacing across its direction
        v = paths.vertices.reshape(-1, 2, 2)
        d = v[:, 1] - v[:, 0]
        u = d / np.linalg.norm(d, axis=1, keepdims=True)
        across = (v[:, 0, 0] * -u[:, 1] + v[:, 0, 1] * u[:, 0]) / spacing - 0.5
        assert np.allclose(across, np.round(across), atol=1e-6)
    # one family of lines covers the region: drawn length x spacing = area
    assert abs(mid.length() * 5.0 / regs.tone_geometry("mid").area - 1.0) < 0.03


def test_hatch_order_keeps_pen_travel_short() -> None:
    region = shapely.union_all(
        [shapely.Point(100, 100).buffer(60), shapely.Point(400, 120).buffer(50), shapely.Point(150, 400).buffer(70)]
    )
    paths = hatch_paths(region, 4.0, 45.0, cross=True)
    v = paths.vertices.reshape(-1, 2, 2)
    rng = np.random.default_rng(0)
    shuffled = lineart.Paths(v[rng.permutation(len(v))].reshape(-1, 2), paths.offsets, paths.closed)
    assert pen_up_length(paths) < 0.1 * pen_up_length(shuffled)
    by_line = lineart.Paths(v[np.argsort(v[:, 0, 1], kind="stable")].reshape(-1, 2), paths.offsets, paths.closed)
    assert pen_up_length(paths) < pen_up_length(by_line)


def test_hatch_spacing_in_mm_on_a_page() -> None:
    page = Page.parse("A4")
    spec = HatchSpec.parse("shadow=1@0,mid=none", unit="mm", page=page)
    drawing = lineart.render(DATA / "nut.ply", view="iso", size=(500, 500), tones=3, hatch=spec, fill_tones=False)
    scale = page_scale(page, drawing.camera, None)
    ys = np.unique(np.round(drawing.paths("hatch-shadow").vertices[:, 1] * scale, 6))
    gaps = np.diff(ys)
    assert np.allclose(gaps / np.round(gaps), 1.0, atol=1e-6)  # multiples of 1 mm on paper
    svg = drawing.svg_string(page=page)
    root = ET.fromstring(svg)
    layer = next(g for g in root if g.get(f"{INK}label") == "hatch-shadow")
    yv = sorted({round(float(p.get("d").split()[0][1:].split(",")[1]), 3) for p in layer})
    assert np.allclose(np.diff(yv) / np.round(np.diff(yv)), 1.0, atol=2e-3)


# ------------------------------------------------------------------------------ ramp and options
def test_ramp_texture_runs_become_tones(tmp_path: Path) -> None:
    from PIL import Image

    texels = np.zeros((1, 32, 3), dtype=np.uint8)
    texels[0, :8] = (60, 40, 90)
    texels[0, 8:24] = (150, 150, 170)
    texels[0, 24:] = (250, 250, 255)
    Image.fromarray(texels).save(tmp_path / "cel.png")
    ramp = Ramp.from_image(tmp_path / "cel.png")
    assert ramp.thresholds == (8 / 32, 24 / 32)
    assert ramp.names == ("tone-1", "tone-2", "tone-3")
    assert ramp.cel_colors[0] == (60 / 255, 40 / 255, 90 / 255)
    drawing = lineart.render(DATA / "nut.ply", size=(300, 300), ramp=tmp_path / "cel.png")
    labels = [g.get(f"{INK}label") for g in _layers(drawing.svg_string())[0]]
    assert labels == ["tone-1", "tone-2", "tone-3"]
    many = np.repeat(np.arange(9, dtype=np.uint8)[None, :, None] * 20, 3, axis=2)
    Image.fromarray(many).save(tmp_path / "nine.png")
    with pytest.raises(OptionError, match="at most 8"):
        Ramp.from_image(tmp_path / "nine.png")


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"tones": 9}, "2 to 8"),
        ({"tones": 3, "thresholds": (0.6, 0.3)}, "increase strictly"),
        ({"tones": 2, "thresholds": (0.2, 0.5)}, "1 threshold"),
        ({"light": (0, 0, 0)}, "non-zero"),
        ({"light": (1, 0, 0), "light_camera": (0, 0, 1)}, "not both"),
        ({"ramp": Ramp.default(2), "thresholds": (0.5,)}, "ramp texture"),
        ({"tones": 3, "hatch": {"bogus": 2.0}}, "unknown tone"),
        ({"tones": 3, "hatch": {"mid": -1.0}}, "positive"),
    ],
)
def test_bad_tone_options(kwargs: dict, message: str) -> None:
    with pytest.raises(OptionError, match=message):
        ToneOptions.build(**kwargs)


def test_no_tone_options_means_no_tones() -> None:
    assert ToneOptions.build() is None
    assert ToneOptions.build(tones=0) is None
    assert ToneOptions.build(light=(1, 1, 1)).ramp.n_tones == 3  # any tone option turns them on


def test_cli_tones_and_hatching(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from lineart.cli import main

    out = tmp_path / "nut.svg"
    assert (
        main(
            [
                "render",
                str(DATA / "nut.ply"),
                "-o",
                str(out),
                "--size",
                "300x300",
                "--tones",
                "2",
                "--light-camera",
                "-1,1,1",
                "--hatch",
                "shadow=0.8@45x",
                "--page",
                "A5",
                "-q",
            ]
        )
        == 0
    )
    labels = [g.get(f"{INK}label") for g in _layers(out.read_text())]
    assert labels[:2] == ["tones", "hatch-shadow"] and "silhouette" in labels
    out2 = tmp_path / "hatch.svg"
    assert (
        main(
            [
                "render",
                str(DATA / "nut.ply"),
                "-o",
                str(out2),
                "--size",
                "300x300",
                "--hatch",
                "--no-tones",
                "--no-lines",
                "-q",
            ]
        )
        == 0
    )
    assert [g.get(f"{INK}label") for g in _layers(out2.read_text())] == ["hatch-shadow", "hatch-mid"]
    capsys.readouterr()
    assert main(["render", str(DATA / "nut.ply"), "-o", str(tmp_path / "bad.svg"), "--thresholds", "0.9,0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lineart: error: thresholds must increase")
    assert not (tmp_path / "bad.svg").exists()


def _smooth_reference(mesh: Mesh, cam: dict, light: np.ndarray, thresholds: tuple[float, ...]) -> np.ndarray:
    """Per-pixel smooth tones: n.L interpolated from the vertex normals at the ray's hit point
    (barycentric), negated on faces seen from behind; -1 on background."""
    om = oracle.OracleMesh.from_arrays(np.asarray(mesh.vertices), np.asarray(mesh.faces))
    hits = oracle.cast_pixels(om, cam)
    hit = hits.face >= 0
    f = hits.face[hit]
    p = hits.point[hit]
    tri = np.asarray(mesh.vertices)[np.asarray(mesh.faces)[f]]
    e1, e2, q = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0], p - tri[:, 0]
    g = np.stack(
        [np.stack([(e1 * e1).sum(1), (e1 * e2).sum(1)], 1), np.stack([(e1 * e2).sum(1), (e2 * e2).sum(1)], 1)], 1
    )
    uv = np.linalg.solve(g, np.stack([(q * e1).sum(1), (q * e2).sum(1)], 1)[..., None])[..., 0]
    vals = np.asarray(mesh.vertex_normals)[np.asarray(mesh.faces)[f]] @ light
    i = (1 - uv[:, 0] - uv[:, 1]) * vals[:, 0] + uv[:, 0] * vals[:, 1] + uv[:, 1] * vals[:, 2]
    back = np.einsum("ij,ij->i", om.face_normals[f], hits.directions[hit]) > 0
    i = np.clip(np.where(back, -i, i), 0.0, 1.0)
    ref = np.full(hit.shape, -1, dtype=np.int64)
    ref[hit] = (i[:, None] >= np.asarray(thresholds)).sum(axis=1)
    return ref


@pytest.mark.parametrize("name", ["triceratops.off", "openscad_example001.stl", "three_peaks.off"])
def test_smooth_regions_match_per_pixel_interpolation(name: str) -> None:
    renderer = lineart.Renderer(DATA / name)
    drawing = renderer.render(view="iso", size=(768, 768), tones=3, smooth_tones=True)
    cam = drawing.camera.to_dict()
    light = np.asarray(drawing.settings["tones"]["light_world"])
    ref = _smooth_reference(renderer.mesh, cam, light, (0.25, 0.75))
    svg = drawing.svg_string()
    masks = [oracle.rasterize_fill(svg, 768, 768, tone) for tone in ("shadow", "mid", "highlight")]
    res = oracle.compare_tones(ref, masks, margin_px=1.0)
    assert res["agreement"] >= 0.995 and res["background_filled"] == 0.0, (name, res)


def test_oracle_tone_helpers_on_a_known_drawing() -> None:
    svg = (
        '<svg xmlns="http://www.w3.org/2000/svg" xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" '
        'width="40" height="40" viewBox="0 0 40 40"><g inkscape:groupmode="layer" inkscape:label="tones">'
        '<g inkscape:groupmode="layer" inkscape:label="shadow">'
        '<path d="M0,0 40,0 40,40 0,40Z M10,10 30,10 30,30 10,30Z" '
        'fill="#123456" fill-rule="evenodd"/></g></g></svg>'
    )
    mask = oracle.rasterize_fill(svg, 40, 40, "shadow")
    assert mask.sum() == 40 * 40 - 20 * 20 and not mask[10:30, 10:30].any()
    ref = np.zeros((40, 40), dtype=np.int64)
    ref[10:30, 10:30] = 1
    res = oracle.compare_tones(ref, [mask, np.zeros_like(mask)], margin_px=1.0)
    assert res["agreement"] == pytest.approx(
        1.0 - 16 * 16 / res["object_px"]
    )  # the inner square's 16 x 16 counted px are wrong
    res = oracle.compare_tones(ref, [mask, ~mask], margin_px=1.0)
    assert res["agreement"] == 1.0 and res["overlap_px"] == 0.0
