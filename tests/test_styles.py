"""Line styles (lineart.style.model, presets, apply) and stroke geometry (lineart.style.brush,
lineart.core.polylines): outline widths, sharp turns, tapers, dashes as geometry, seeded sketchy
strokes, plotter passes and bands, depth and outline weights on real renders, style files, presets and the CLI."""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest
import shapely
import trimesh

import lineart
import lineart.core.polylines as polylines
import lineart.style.apply as apply
import lineart.style.brush as brush
import lineart.style.model as model
import lineart.style.presets as presets
from lineart.cli import main
from lineart.core.camera import Camera
from lineart.core.errors import OptionError
from lineart.core.paths import Paths
from lineart.drawing import Drawing, Layer
from lineart.output.svg import read_metadata

DATA = Path(__file__).parent / "data"
SVG = "{http://www.w3.org/2000/svg}"
INK = "{http://www.inkscape.org/namespaces/inkscape}"


def paths_of(*polylines, closed=None) -> Paths:
    verts = [np.asarray(p, dtype=float) for p in polylines]
    offsets = np.concatenate([[0], np.cumsum([len(v) for v in verts])]).astype(np.int64)
    return Paths(np.concatenate(verts), offsets, np.array(closed or [False] * len(verts)))


def cam(size=(400, 400)) -> Camera:
    return Camera(
        eye=(0, 0, 10), target=(0, 0, 0), up=(0, 1, 0), fov_deg=None, ortho_height=4.0, width=size[0], height=size[1]
    )


def half_width(poly, pts: np.ndarray) -> np.ndarray:
    """Distance from centre-line points to the outline's boundary: half the stroke width there
    (the width of a swept-disk stroke is the diameter of the disk at that point)."""
    return shapely.distance(shapely.points(pts), poly.boundary)


def along(poly_xy: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``s`` along a polyline (k, 2)."""
    seg = np.linalg.norm(np.diff(poly_xy, axis=0), axis=1)
    cum = np.concatenate([[0], np.cumsum(seg)])
    i = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    t = (s - cum[i]) / seg[i]
    return poly_xy[i] + t[:, None] * (poly_xy[i + 1] - poly_xy[i])


def disk_union(xy: np.ndarray, r: np.ndarray, step: float = 0.05):
    """Independent reference: union of disks sampled densely along a polyline with linearly
    interpolated radius."""
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    cum = np.concatenate([[0], np.cumsum(seg)])
    s = np.linspace(0, cum[-1], int(cum[-1] / step) + 2)
    pts = along(xy, np.minimum(s, cum[-1] - 1e-12))
    rr = np.interp(s, cum, r)
    return shapely.union_all(shapely.buffer(shapely.points(pts), rr, quad_segs=32))


# ------------------------------------------------------------------------------ outlines


def test_constant_width_outline_is_the_round_buffer():
    zig = [[0, 0], [40, 0], [10, 8], [50, 14], [52, 40], [20, 41]]  # sharp turns, short legs
    lines = polylines.Lines.from_paths(paths_of(zig))
    polys = brush.outline(lines, np.full(len(lines.xy), 6.0), tol=0.002)
    assert len(polys) == 1 and polys[0].is_valid
    ref = shapely.buffer(shapely.linestrings(zig), 3.0, quad_segs=256)
    assert shapely.symmetric_difference(polys[0], ref).area < 1e-3 * ref.area


def test_variable_width_is_exact_at_sampled_points():
    curve = np.stack([np.linspace(0, 300, 16), 40 * np.sin(np.linspace(0, 3, 16))], axis=1)
    width = np.linspace(1.0, 9.0, 16)  # grows steadily along the stroke
    lines = polylines.Lines.from_paths(paths_of(curve))
    (poly,) = brush.outline(lines, width)
    assert poly.is_valid
    rng = np.random.default_rng(3)
    seg = rng.integers(0, 15, 300)
    t = rng.uniform(0.3, 0.7, 300)  # inside segments, away from the joins
    pts = curve[seg] + t[:, None] * (curve[seg + 1] - curve[seg])
    expected = width[seg] + t * (width[seg + 1] - width[seg])
    got = 2 * half_width(poly, pts)
    assert np.abs(got / expected - 1).max() < 0.01


@pytest.mark.parametrize("cap,join", [("round", "round"), ("butt", "miter"), ("square", "bevel"), ("butt", "round")])
def test_sharp_turns_give_valid_simple_polygons(cap, join):
    hairpin = [[0, 0], [60, 0], [0, 3]]  # 177 degree turn, narrower than the stroke
    zigzag = np.stack([np.arange(12) * 4.0, np.where(np.arange(12) % 2, 30.0, 0.0)], axis=1)
    spiral = (
        np.stack([np.cos(np.linspace(0, 9, 60)), np.sin(np.linspace(0, 9, 60))], axis=1)
        * np.linspace(5, 25, 60)[:, None]
    )
    loop = [[100, 100], [140, 100], [140, 104], [100, 104]]  # a thin closed loop: no hole left
    p = paths_of(hairpin, zigzag + [0, 60], spiral + [200, 200], loop, closed=[False, False, False, True])
    lines = polylines.Lines.from_paths(p)
    rng = np.random.default_rng(0)
    width = rng.uniform(3.0, 9.0, len(lines.xy))
    width[lines.offsets[1:][lines.closed] - 1] = width[lines.offsets[:-1][lines.closed]]  # a loop closes on itself
    polys = brush.outline(lines, width, cap=cap, join=join)
    assert len(polys) >= 1
    for poly in polys:
        assert poly.is_valid and poly.geom_type == "Polygon"
        assert shapely.is_simple(poly.exterior) and all(shapely.is_simple(r) for r in poly.interiors)
    if cap == join == "round":  # the swept disks, checked against an independent dense union of disks
        for i in range(len(p)):
            sub = lines.take_paths(np.arange(len(lines)) == i)
            mine = shapely.union_all(brush.outline(sub, width[lines.offsets[i] : lines.offsets[i + 1]]))
            ref = disk_union(sub.xy, width[lines.offsets[i] : lines.offsets[i + 1]] / 2)
            assert shapely.symmetric_difference(mine, ref).area < 0.01 * ref.area


def test_round_outline_agrees_with_union_of_swept_hulls():
    rng = np.random.default_rng(7)
    items = []
    for _ in range(60):
        m = int(rng.integers(2, 25))
        ang = np.cumsum(rng.normal(0, 0.5, m))
        step = rng.uniform(2, 12, m)
        items.append(np.cumsum(np.stack([np.cos(ang) * step, np.sin(ang) * step], 1), 0) + rng.uniform(0, 400, 2))
    lines = polylines.Lines.from_paths(paths_of(*items))
    width = rng.uniform(0.5, 5.0, len(lines.xy))
    polys = brush.outline(lines, width)
    assert shapely.is_valid(polys).all()
    ref = shapely.union_all(brush._pieces(lines, width / 2, "round", "round", 4.0, 0.02))
    mine = shapely.union_all(polys)
    assert shapely.symmetric_difference(mine, ref).area < 1e-3 * ref.area


# ------------------------------------------------------------------------------ tapers


def test_taper_reaches_the_end_width_at_free_ends_only():
    line = [[20, 200], [220, 200]]
    touching = [[220, 120], [220, 280]]  # the first line's right end touches it: a junction
    d = Drawing(cam(), [Layer("crease", paths_of(line)), Layer("silhouette", paths_of(touching))])
    st = model.LineStyle.from_dict({"default": {"width": "4px", "taper": "30px", "taper_width": "0.5px"}})
    sl = apply.styled_layers(d, st)["crease"]
    assert len(sl.outline) == 1 and len(sl.strokes) == 0  # varying width: a filled outline
    poly = sl.outline[0]
    s = np.array([0.0, 7.5, 15.0, 30.0, 100.0, 199.0])
    pts = np.stack([20 + s, np.full(len(s), 200.0)], axis=1)
    expected = np.array([0.5, 0.5 + 3.5 * 0.25, 0.5 + 3.5 * 0.5, 4.0, 4.0, 4.0])
    got = 2 * half_width(poly, pts)
    assert np.allclose(got, expected, rtol=0.01)
    # the silhouette's ends are free on both sides: tapered to the end width there
    sil = apply.styled_layers(d, st)["silhouette"].outline[0]
    assert np.allclose(2 * half_width(sil, np.array([[220.0, 120.0], [220.0, 280.0]])), 0.5, rtol=0.01)
    every = replace(st, default=replace(st.default, taper_ends="all"))
    poly = apply.styled_layers(d, every)["crease"].outline[0]
    assert 2 * half_width(poly, np.array([[220.0, 200.0]]))[0] == pytest.approx(0.5, rel=0.01)


def test_constant_width_strokes_stay_plain_paths():
    d = Drawing(cam(), [Layer("crease", paths_of([[10, 10], [100, 10], [100, 90]]))])
    st = model.LineStyle.from_dict({"default": {"width": "2.5px", "color": "#123456", "opacity": 0.5}})
    svg = d.svg_string(style=st)
    g = next(e for e in ET.fromstring(svg).iter(f"{SVG}g") if e.get("id") == "layer-crease")
    assert g.get("stroke-width") == "2.5" and g.get("stroke") == "#123456" and g.get("stroke-opacity") == "0.5"
    assert [p.get("d") for p in g.iter(f"{SVG}path")] == ["M10,10 100,10 100,90"]
    assert 'fill="#123456"' not in svg


# ------------------------------------------------------------------------------ dashes


def test_dash_pieces_have_the_pattern_lengths():
    corner = np.array([[0, 0], [33.3, 0], [33.3, 51.7], [80, 90]])
    lines = polylines.Lines.from_paths(paths_of(corner))
    total = lines.lengths()[0]
    pieces = polylines.dash(lines, [5.0, 3.0])
    lengths = pieces.lengths()
    assert len(pieces) == int(np.ceil(total / 8.0))
    assert np.allclose(lengths[:-1], 5.0, atol=1e-9)
    assert 0 < lengths[-1] <= 5.0 + 1e-9
    # each dash starts a whole period after the previous one, measured along the path
    starts = pieces.xy[pieces.offsets[:-1]]
    line = shapely.linestrings(corner)
    s = shapely.line_locate_point(line, shapely.points(starts))
    assert np.allclose(s, np.arange(len(s)) * 8.0, atol=1e-9)
    # odd patterns repeat twice (as stroke-dasharray does); the offset shifts the pattern
    odd = polylines.dash(lines, [4.0, 2.0, 1.0])  # 4 on, 2 off, 1 on, 4 off, 2 on, 1 off
    assert np.allclose(odd.lengths()[:3], [4.0, 1.0, 2.0])
    shifted = polylines.dash(lines, [5.0, 3.0], offset=2.0)
    assert shifted.lengths()[0] == pytest.approx(3.0) and shifted.lengths()[1] == pytest.approx(5.0)


def test_dash_geometry_in_svg_and_dasharray_otherwise():
    d = Drawing(cam(), [Layer("hidden", paths_of([[0, 10], [100, 10]]))])
    base = {"default": {"dash": ["4px", "6px"], "width": "1px"}}
    plain = d.svg_string(style=model.LineStyle.from_dict(base))
    assert 'stroke-dasharray="4,6"' in plain and plain.count("<path") == 1
    cut = d.svg_string(style=model.LineStyle.from_dict(dict(base, dash_geometry=True)))
    assert "stroke-dasharray" not in cut and cut.count("<path") == 10
    assert "M0,10 4,10" in cut and "M90,10 94,10" in cut


# ------------------------------------------------------------------------------ sketchy strokes


def test_sketchy_strokes_are_seeded_and_overshoot():
    d = lineart.render(DATA / "nut.ply", view="front", size=(400, 400))
    st = presets.preset("sketch")
    a, b = d.svg_string(style=st), d.svg_string(style=st)
    assert a == b
    c = d.svg_string(style=replace(st, seed=st.seed + 1))
    assert c != a
    # three strokes per silhouette chain, each running past the chain's ends by 20-100% of 7 px
    sl = apply.styled_layers(d, st)["silhouette"]
    sil = d.paths("silhouette")
    assert len(sl.strokes) == 3 * len(sil)
    first = sil[0]
    for j in range(3):
        stroke = sl.strokes[j]
        assert np.linalg.norm(stroke[0] - first[0]) <= 7.0 + 1.4
        assert np.linalg.norm(stroke[0] - first[0]) >= 0.2 * 7.0 - 1.4
        assert stroke.shape[0] > first.shape[0]


# ------------------------------------------------------------------------------ plotters


def test_plotter_passes_fill_the_width():
    line = paths_of([[0, 50], [100, 50]])
    lines = polylines.Lines.from_paths(line)
    out, parallel = brush.passes(lines, np.full(2, 0.9), pen=0.3, dead_band=0.075)
    assert parallel == 3 and len(out) == 3
    ys = sorted(float(out.xy[out.offsets[i], 1]) for i in range(3))
    assert np.allclose(ys, [49.7, 50.0, 50.3])  # outer pass edges at 50 -+ 0.45: the width
    # a tapered stroke: the extra pair starts exactly where the width leaves the dead band
    taper = polylines.Lines.from_paths(line)
    out, parallel = brush.passes(taper, np.array([0.3, 0.9]), pen=0.3, dead_band=0.075)
    assert parallel == 3 and len(out) == 3
    x0 = out.xy[out.offsets[1:-1], 0]  # starts of the two side passes
    assert np.allclose(x0, 100 * (0.45 - 0.3) / 0.6)  # (w - pen) / 2 = 0.075 at w = 0.45


def test_plotter_bands_cut_at_the_midpoint_width():
    lines = polylines.Lines.from_paths(paths_of([[0, 0], [100, 0]]))
    thin, thick = brush.bands(lines, np.array([0.2, 0.8]), [0.3, 0.6])
    assert len(thin) == 1 and len(thick) == 1
    assert thin.xy[-1, 0] == pytest.approx(100 * (0.45 - 0.2) / 0.6)
    assert thick.xy[0, 0] == pytest.approx(thin.xy[-1, 0])


def test_for_plot_reports_passes_and_keeps_polylines():
    d = lineart.render(trimesh.creation.box(), view="iso", size=(400, 400), hidden=True)
    p = apply.for_plot(d, "plotter", mm_per_px=0.5)
    info = p.stats["style"]
    sil = info["layers"]["silhouette"]
    assert sil["max_parallel"] == 3 and sil["extra_passes"] == 2 * sil["paths"]
    assert info["extra_passes"] == sum(v["extra_passes"] for v in info["layers"].values())
    assert all(layer.kind in ("lines", "hatch") for layer in p.layers)
    hidden = p.layer("hidden")
    assert "dash_mm" not in hidden.style and hidden.style["width_mm"] == pytest.approx(0.3)
    assert len(hidden.paths) > len(d.paths("hidden"))  # cut into dashes
    bands = apply.for_plot(d, replace(presets.preset("plotter"), plot_width="bands"), mm_per_px=0.5)
    assert {"silhouette-0.6mm", "crease-0.3mm"} <= set(bands.layer_names)


# ------------------------------------------------------------------------------ weights from the scene


def test_outer_pieces_of_a_cube_and_of_a_box_in_front_of_a_wall():
    d = lineart.render(trimesh.creation.box(), view="iso", size=(400, 400))
    st = d.pieces
    vis = st.qi == 0
    sil = vis & (st.layer == 0)
    assert d.outer[sil].all() and not d.outer[vis & (st.layer == 2)].any()
    wall = trimesh.creation.box(extents=(10, 0.2, 10))
    wall.apply_translation((0, 3, 0))
    small = trimesh.creation.box(extents=(1, 1, 1))
    scene = trimesh.util.concatenate([wall, small])
    camera = Camera((0, -10, 0), (0, 0, 0), (0, 0, 1), None, 12.0, 400, 400)
    d = lineart.render(scene, camera)
    st = d.pieces
    # the small box's outline lies against the wall: inner; the wall's against the background
    mid = st.px.mean(axis=1)
    centre = np.linalg.norm(mid - 200, axis=1) < 40
    vis = st.qi == 0
    assert not d.outer[vis & centre].any()
    assert d.outer[vis & ~centre & (st.layer <= 1)].all()
    # technical: constant weights, so plain paths: the wall's outline 2.6 px, the box's 1.4 px
    svg = d.svg_string(style="technical")
    layer = next(g for g in ET.fromstring(svg).iter(f"{SVG}g") if g.get("id") == "layer-silhouette")
    by_width = {
        g.get("stroke-width"): len(list(g.iter(f"{SVG}path"))) for g in layer.iter(f"{SVG}g") if g.get("stroke-width")
    }
    assert by_width == {"1.4": 1, "2.6": 1} and "fill-rule" not in svg


def test_depth_weighted_width_at_sampled_points():
    beam = trimesh.creation.box(extents=(1, 12, 1))  # a long beam receding from the camera
    camera = Camera((3, -12, 2.5), (0, 0, 0), (0, 0, 1), 40.0, None, 600, 600)
    d = lineart.render(beam, camera)
    st = d.pieces
    z_all = camera.project(st.world.reshape(-1, 3))[1]
    near, far = float(z_all.min()), float(z_all.max())
    style = model.LineStyle.from_dict(
        {"default": {"width": "6px", "depth_scale": [1.0, 0.25], "depth_near": near, "depth_far": far}}
    )
    polys = apply.styled_layers(d, style)["crease"].outline
    poly = shapely.union_all(polys)
    sel = (st.qi == 0) & (st.layer == 2)
    checked = 0
    for a, b in zip(st.world[sel, 0], st.world[sel, 1]):
        lam = np.linspace(0.1, 0.9, 9)
        world = a + lam[:, None] * (b - a)
        px, z = camera.project(world)
        expected = 6.0 * (1.0 + (0.25 - 1.0) * (z - near) / (far - near))
        got = 2 * half_width(poly, px)
        far_from_others = np.ones(len(px), dtype=bool)
        for c, e in zip(st.px[sel, 0], st.px[sel, 1]):  # skip points near the other lines
            if np.allclose(c, camera.project(a[None])[0][0]) and np.allclose(e, camera.project(b[None])[0][0]):
                continue
            dist = shapely.distance(shapely.points(px), shapely.linestrings([c, e]))
            far_from_others &= dist > 8.0
        if far_from_others.any():
            assert np.abs(got[far_from_others] / expected[far_from_others] - 1).max() < 0.01
            checked += int(far_from_others.sum())
    assert checked >= 20


# ------------------------------------------------------------------------------ style files, presets, CLI


def test_presets_and_toml_files(tmp_path):
    for name in presets.PRESETS:
        st = presets.preset(name)
        assert st.name == name and presets.load(name) == st
        assert model.LineStyle.from_dict(st.to_dict()).to_dict() == st.to_dict()
    f = tmp_path / "mine.toml"
    f.write_text('seed = 3\n[default]\nwidth = "0.5mm"\ncolor = "#ff0000"\n[layers."hatch-*"]\nwidth = 0.7\n')
    st = presets.load(f)
    assert st.name == "mine" and st.seed == 3
    assert st.layer_style("crease").width == model.Length(0.5, "mm")
    assert st.layer_style("hatch-shadow", "hatch").width == model.Length(0.7, "px")
    assert st.layer_style("hatch-shadow", "hatch").color == "#ff0000"
    assert model.LineStyle().layer_style("hatch-mid", "hatch") is None  # hatching left as it is
    assert model.Length.parse("1in") == model.Length(25.4, "mm")
    assert model.Length.parse("2pt").px(25.4 / 96) == pytest.approx(8 / 3)


@pytest.mark.parametrize(
    "text,message",
    [
        ("[default]\nwidht = 1\n", "unknown style setting 'widht'"),
        ("width = 1\n", "belongs in a layer table"),
        ("[default]\ncap = 'pointy'\n", "cap must be one of"),
        ("[default]\nwidth = '-1px'\n", "0 or more"),
        ("[default]\ndash = ['0px', '0px']\n", "must not be all zero"),
        ("[default\n", "not valid TOML"),
        ("[layers.crease]\nsketch = 9\n", "from 0 to 5"),
    ],
)
def test_bad_style_files_give_one_clear_error(tmp_path, text, message):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(OptionError, match=re.escape(message)):
        presets.load(f)


def test_default_output_has_no_style_and_api_style_is_used(tmp_path):
    d = lineart.render(DATA / "nut.ply", size=(300, 300))
    assert d.style is None
    text = d.svg_string()
    assert "style" not in read_metadata(text) and text == d.svg_string(style=None)
    s = lineart.render(DATA / "nut.ply", size=(300, 300), style="ink")
    assert s.style.name == "ink" and s.settings["style"] == "ink"
    styled = s.svg_string()
    body = lambda t: t.split("</metadata>", 1)[1]  # noqa: E731 (settings differ: render recorded the style)
    assert body(styled) == body(d.svg_string(style="ink")) != body(text)
    assert read_metadata(styled)["style"]["name"] == "ink"
    assert 'fill-rule="evenodd"' in styled  # ink's varying widths are filled outlines


def test_page_mode_widths_in_millimetres():
    d = lineart.render(DATA / "nut.ply", size=(300, 300))
    svg = d.svg_string(style="plotter", page="A4")
    root = ET.fromstring(svg)
    sil = next(g for g in root.iter(f"{SVG}g") if g.get("id") == "layer-crease")
    assert sil.get("stroke-width") == "0.3"


def test_cli_style_flag(tmp_path):
    out = tmp_path / "nut.svg"
    assert (
        main(["render", str(DATA / "nut.ply"), "-o", str(out), "--style", "technical", "-q", "--size", "300x300"]) == 0
    )
    meta = read_metadata(out.read_text())
    assert meta["style"]["name"] == "technical" and meta["settings"]["style"] == "technical"
    toml = tmp_path / "s.toml"
    toml.write_text('[default]\nwidth = "3px"\n')
    assert main(["render", str(DATA / "nut.ply"), "-o", str(out), "--style", str(toml), "-q", "--size", "300x300"]) == 0
    assert 'stroke-width="3"' in out.read_text()
    bad = tmp_path / "bad.svg"
    assert main(["render", str(DATA / "nut.ply"), "-o", str(bad), "--style", "crayon", "-q"]) == 2
    assert not bad.exists()


def test_widths_come_from_the_layer_vertex_depths():
    # a drawing made by hand: no pieces, only a layer whose vertices carry camera depths
    c = cam()
    xy = np.array([[50.0, 200.0], [150.0, 200.0], [350.0, 260.0]])
    depth = np.array([2.0, 4.0, 6.0])
    layer = Layer("crease", Paths(xy, np.array([0, 3]), np.array([False]), {"depth": depth}))
    d = Drawing(camera=c, layers=[layer])
    style = model.LineStyle.from_dict(
        {"default": {"width": "8px", "depth_scale": [1.0, 0.25], "depth_near": 2.0, "depth_far": 6.0}}
    )
    sl = apply.styled_layers(d, style)["crease"]
    poly = shapely.union_all(sl.outline)
    for (a, za), (b, zb) in zip(zip(xy[:-1], depth[:-1]), zip(xy[1:], depth[1:])):
        t = np.linspace(0.2, 0.8, 7)
        z = za + t * (zb - za)  # orthographic: depth is linear in the image
        expected = 8.0 * (1.0 + (0.25 - 1.0) * (z - 2.0) / 4.0)
        got = 2 * half_width(poly, a + t[:, None] * (b - a))
        assert np.allclose(got, expected, rtol=2e-3)
    # "auto" near and far: the layers' nearest and farthest vertex
    auto = model.LineStyle.from_dict({"default": {"width": "8px", "depth_scale": [1.0, 0.25]}})
    assert shapely.union_all(apply.styled_layers(d, auto)["crease"].outline).equals_exact(poly, 1e-9)
    with pytest.raises(OptionError, match="depths of the drawing's lines"):
        apply.styled_layers(
            Drawing(camera=c, layers=[Layer("crease", Paths(xy, np.array([0, 3]), np.array([False])))]), style
        )


def test_outer_width_follows_the_segment_flags_of_the_layer():
    # a straight line whose first 120 px lie on the outline (the flag changes at a collinear vertex)
    xy = np.array([[20.0, 100.0], [140.0, 100.0], [380.0, 100.0]])
    paths = Paths(xy, np.array([0, 3]), np.array([False]), {"outer": np.array([True, False, False])})
    d = Drawing(camera=cam(), layers=[Layer("silhouette", paths)])
    sl = apply.styled_layers(d, "technical")["silhouette"]
    got = sorted((float(w), sl.strokes[i][:, 0].tolist()) for i, w in enumerate(sl.widths))
    assert got == [(1.4, [140.0, 380.0]), (2.6, [20.0, 140.0])]
    # without flags the whole line is inner
    bare = Drawing(camera=cam(), layers=[Layer("silhouette", Paths(xy, paths.offsets, paths.closed))])
    assert apply.styled_layers(bare, "technical")["silhouette"].widths.tolist() == [1.4]


def test_rendered_layers_carry_the_analytic_depth_of_their_vertices():
    box = trimesh.creation.box(extents=(2, 3, 4))
    camera = Camera((6, -7, 5), (0, 0, 0), (0, 0, 1), 35.0, None, 500, 500)
    d = lineart.render(box, camera, hidden=True)
    corners = np.asarray(box.vertices)
    px, z = camera.project(corners)
    matched = 0
    for layer in d.layers:
        if layer.kind != "lines" or len(layer.paths) == 0:
            continue
        p = layer.paths
        assert set(p.attrs) == {"depth", "outer"}
        dist = np.linalg.norm(p.vertices[:, None] - px[None], axis=2)
        at, corner = np.nonzero(dist < 1e-9)
        assert np.allclose(p.attrs["depth"][at], z[corner], rtol=1e-12, atol=0)  # the corner's camera depth
        matched += len(at)
        if layer.name == "silhouette":
            assert p.attrs["outer"].all()  # a lone box: its whole outline has background beyond
    assert matched >= 7 + 1  # the visible corners, and the hidden one


def test_seed_on_the_command_line_sets_the_sketchy_noise(tmp_path):
    """``--seed N`` (render, batch, the plugin: one option) overrides the style's seed: the same
    seed gives the same bytes, another seed other strokes, and no seed the style file's own."""

    def sketch(*extra: str) -> bytes:
        out = tmp_path / f"s{len(list(tmp_path.iterdir()))}.svg"
        assert (
            main(
                [
                    "render",
                    str(DATA / "pinion.off"),
                    "-o",
                    str(out),
                    "--size",
                    "300x300",
                    "-q",
                    "--style",
                    "sketch",
                    *extra,
                ]
            )
            == 0
        )
        return out.read_bytes()

    assert sketch("--seed", "3") == sketch("--seed", "3")
    assert sketch("--seed", "3") != sketch("--seed", "4")
    own = presets.load("sketch").seed

    def strokes(svg: bytes) -> bytes:  # the drawing without its metadata (which records the options)
        return re.sub(rb"<metadata>.*</metadata>", b"", svg, flags=re.S)

    assert strokes(sketch()) == strokes(sketch("--seed", str(own)))
    assert main(["render", str(DATA / "pinion.off"), "-o", str(tmp_path / "x.svg"), "--seed", "-1", "-q"]) == 2
