"""Plot-ready output (lineart.plot.prepare) and multi-view sheets (lineart.plot.sheet): constructed cases with
known answers, and the plot invariants on the shared meshes."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest
import trimesh

import lineart
import lineart.core.pathops as pathops
import lineart.plot.layout as layout
import lineart.plot.order as order
import lineart.plot.prepare as plot
from lineart.core.camera import Camera
from lineart.core.errors import OptionError
from lineart.core.paths import Paths
from lineart.drawing import Drawing, Layer
from lineart.plot.sheet import layout_cells, sheet, standard_scale, text_paths

DATA = Path(__file__).parent / "data"
MESHES = ["nut.ply", "airplane.ply", "regr01/regr01.obj", "three_peaks.off", "diplodocus.off", "yxa.glb"]


def paths_of(*polylines, closed=None) -> Paths:
    arrs = [np.asarray(p, dtype=np.float64) for p in polylines]
    offsets = np.concatenate([[0], np.cumsum([len(a) for a in arrs])]).astype(np.int64)
    cl = np.zeros(len(arrs), bool) if closed is None else np.asarray(closed, bool)
    return Paths(np.concatenate(arrs), offsets, cl)


def segments(p: Paths) -> np.ndarray:
    """(S, 4) canonical (undirected, sorted) segments of a Paths, closing segments included."""
    v, o = pathops.open_form(p)
    k = np.flatnonzero(pathops._segment_mask(o, len(v)))
    a, b = v[k], v[k + 1]
    sw = (a[:, 0] > b[:, 0]) | ((a[:, 0] == b[:, 0]) & (a[:, 1] > b[:, 1]))
    rows = np.concatenate([np.where(sw[:, None], b, a), np.where(sw[:, None], a, b)], axis=1)
    return rows[np.lexsort(rows.T[::-1])]


def svg_segment_keys(svg: str) -> list[tuple[str, str]]:
    """Every drawn segment of an SVG as a pair of its endpoints' coordinate text (the rounded
    values written), undirected; closing segments of ``Z`` paths included."""
    keys = []
    for d in re.findall(r' d="([^"]*)"', svg):
        pts = d[1:].rstrip("Z").split(" ")
        if d.endswith("Z"):
            pts = pts + pts[:1]
        keys.extend((min(a, b), max(a, b)) for a, b in pairwise(pts))
    return keys


def point_segment_distance(q: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, M) distance of N points to M segments."""
    d = b - a
    ll = np.maximum((d * d).sum(1), 1e-300)
    t = np.clip(((q[:, None, :] - a[None]) * d[None]).sum(2) / ll[None], 0, 1)
    e = q[:, None, :] - (a[None] + t[..., None] * d[None])
    return np.sqrt((e * e).sum(2))


def square_camera(size=200) -> Camera:
    return Camera(
        eye=(0, 0, 10), target=(0, 0, 0), up=(0, 1, 0), fov_deg=None, ortho_height=20.0, width=size, height=size
    )


def drawing_of(layers: dict[str, Paths], camera: Camera | None = None, kinds=None) -> Drawing:
    kinds = kinds or {}
    return Drawing(camera or square_camera(), [Layer(n, p, kind=kinds.get(n, "lines")) for n, p in layers.items()])


# ------------------------------------------------------------------ ragged helpers


def test_open_form_round_trip():
    p = paths_of([(0, 0), (1, 0), (1, 1)], [(5, 5), (6, 5)], [(2, 2), (3, 2), (3, 3)], closed=[True, False, True])
    v, o = pathops.open_form(p)
    assert o.tolist() == [0, 4, 6, 10]
    assert v[3].tolist() == [0, 0] and v[9].tolist() == [2, 2]
    back = pathops.from_open_form(v, o, p.closed)
    assert np.array_equal(back.vertices, p.vertices) and np.array_equal(back.offsets, p.offsets)
    assert pathops.path_lengths(p).tolist() == pytest.approx([2 + np.sqrt(2), 1.0, 2 + np.sqrt(2)])


# ------------------------------------------------------------------ dedupe


def test_dedupe_across_layers_in_draw_order():
    square = paths_of([(0, 0), (10, 0), (10, 10), (0, 10)], closed=[True])
    # the crease runs back along the square's bottom edge, then away from it
    crease = paths_of([(10, 0), (0, 0), (0, -5)], [(3, 3), (3, 3), (4, 4)])
    (a, b), removed = pathops.dedupe([square, crease], precision=3)
    assert removed == 2  # one duplicate, one zero-length segment
    assert np.array_equal(a.vertices, square.vertices) and a.closed.tolist() == [True]
    assert b.as_list() == [pytest.approx(np.array([(0, 0), (0, -5)])), pytest.approx(np.array([(3, 3), (4, 4)]))]
    # within one layer too, and a closed loop that loses a segment opens right after it
    loop = paths_of([(0, 0), (10, 0), (10, 10), (0, 10)], closed=[True])
    edge = paths_of([(10, 10), (10, 0)])
    (_, l2), _ = pathops.dedupe([edge, loop])
    assert l2.closed.tolist() == [False]
    assert l2[0].tolist() == [[10, 10], [0, 10], [0, 0], [10, 0]]


def test_dedupe_compares_at_the_output_precision():
    a = paths_of([(0, 0), (1, 1)])
    b = paths_of([(1.0001, 0.9999), (0.0002, 0)])
    (_, b3), removed3 = pathops.dedupe([a, b], precision=3)
    assert removed3 == 1 and len(b3) == 0
    (_, b4), removed4 = pathops.dedupe([a, b], precision=4)
    assert removed4 == 0 and len(b4) == 1


@pytest.mark.parametrize("mesh", MESHES)
def test_no_segment_twice_in_plot_output(mesh):
    d = lineart.render(DATA / mesh, crease_deg=30, hidden=True, size=(700, 700))
    svg = plot.prepare(d, "A4").svg_string()
    keys = svg_segment_keys(svg)
    assert len(keys) > 100
    assert len(set(keys)) == len(keys)  # every segment pair checked through the hash of its endpoints
    assert all(a != b for a, b in keys)  # and none of zero length


def test_dedupe_removes_real_duplicates():
    # regr01's house: coincident faces draw some edges in two layers
    d = lineart.render(DATA / "regr01" / "regr01.obj", crease_deg=30, hidden=True, size=(700, 700))
    raw = svg_segment_keys(d.svg_string(page="A4"))
    assert len(raw) - len(set(raw)) > 10
    p = plot.prepare(d, "A4")
    assert p.stats["plot"]["duplicate_segments_removed"] >= len(raw) - len(set(raw))


# ------------------------------------------------------------------ simplify


def test_simplify_stays_within_tolerance_and_keeps_ends():
    rng = np.random.default_rng(1)
    t = np.linspace(0, 3 * np.pi, 400)
    wavy = np.stack([t * 10, 5 * np.sin(t)], 1) + rng.normal(0, 0.02, (400, 2))
    loop = np.stack([20 + 8 * np.cos(t[:-1] * 2 / 3), 30 + 8 * np.sin(t[:-1] * 2 / 3)], 1)
    p = paths_of(wavy, loop, closed=[False, True])
    for tol in (0.01, 0.05, 0.3):
        s = pathops.simplify(p, tol, corner_deg=180)
        assert len(s) == 2 and s.closed.tolist() == [False, True]
        for i in range(2):
            orig, simp = p[i], s[i]
            # kept vertices are original ones, in order; the ends of the open chain stay
            idx = [int(np.flatnonzero((orig == q).all(1))[0]) for q in simp]
            assert idx == sorted(idx)
            if i == 0:
                assert idx[0] == 0 and idx[-1] == len(orig) - 1
            ring = np.vstack([simp, simp[:1]]) if s.closed[i] else simp
            dist = point_segment_distance(orig, ring[:-1], ring[1:]).min(1)
            assert dist.max() <= tol + 1e-12
        assert len(s.vertices) < len(p.vertices)
    assert len(pathops.simplify(p, 0.3).vertices) < len(pathops.simplify(p, 0.01).vertices)


def test_simplify_keeps_sharp_corners():
    zigzag = paths_of([(0, 0), (1, 0.01), (2, 0), (3, 0.01), (4, 0)])  # turns by ~1.1 degrees
    spike = paths_of([(0, 0), (1, 0), (1.001, 0.02), (1.002, 0), (3, 0)])  # turns by ~150 degrees
    assert len(pathops.simplify(zigzag, 0.05)[0]) == 2
    kept = pathops.simplify(spike, 0.05, corner_deg=60)[0]
    assert kept.tolist() == spike[0].tolist()
    assert len(pathops.simplify(spike, 0.05, corner_deg=180)[0]) == 2


def test_simplify_real_chains_within_tolerance():
    d = lineart.render(DATA / "diplodocus.off", size=(800, 800))
    p = layout.on_page(d, "A4").layer("silhouette").paths
    s = pathops.simplify(p, 0.05)
    assert len(s.vertices) < 0.8 * len(p.vertices)
    for i in range(len(p)):
        orig = p[i]
        ring = np.vstack([s[i], s[i][:1]]) if s.closed[i] else s[i]
        if len(ring) < 2:
            continue
        assert point_segment_distance(orig, ring[:-1], ring[1:]).min(1).max() <= 0.05 + 1e-9


# ------------------------------------------------------------------ dashes, short strokes, merging


def test_dash_cuts_real_dashes():
    p = paths_of([(0, 0), (4, 0), (10, 0)])
    d = pathops.dash(p, 1.0, 0.75)
    assert len(d) == 6 and not d.closed.any()
    lengths = pathops.path_lengths(d)
    assert lengths == pytest.approx([1, 1, 1, 1, 1, 1])
    starts = d.vertices[d.offsets[:-1], 0]
    assert starts == pytest.approx([0, 1.75, 3.5, 5.25, 7, 8.75])
    assert d[2].tolist() == [[3.5, 0], [4, 0], [4.5, 0]]  # the corner vertex inside a dash stays


def test_drop_short_and_merge_touching():
    p = paths_of([(0, 0), (0.2, 0)], [(0, 1), (5, 1)], [(5, 1), (5, 3)], [(9, 9), (9, 9.4)])
    assert len(pathops.drop_short(p, 0.5)) == 2
    m = pathops.merge_touching(p)
    assert len(m) == 3 and m[1].tolist() == [[0, 1], [5, 1], [5, 3]]


# ------------------------------------------------------------------ ordering


def test_order_known_optimum():
    # four unit strokes on a line, shuffled and flipped: the best route from the origin draws
    # them left to right with pen-up 1 between them
    p = paths_of([(5, 0), (4, 0)], [(0, 0), (1, 0)], [(7, 0), (6, 0)], [(2, 0), (3, 0)])
    o = order.order_paths(p, (0.0, 0.0))
    assert o.vertices[:, 0].tolist() == [0, 1, 2, 3, 4, 5, 6, 7]
    assert pathops.pen_up_length(o) == pytest.approx(3.0)


def test_order_rotates_closed_loops():
    square = paths_of([(12, 10), (12, 12), (10, 12), (10, 10)], closed=[True])
    seg = paths_of([(30, 10), (20, 10)])
    p = Paths.concatenate([square, seg])
    o = order.order_paths(p, (0.0, 0.0), from_start=True)
    # not the loop's vertex nearest to the start, (10, 10): starting at (12, 10) leaves the pen
    # nearer the next stroke (15.6 + 8 < 14.1 + 10)
    assert o[0][0].tolist() == [12, 10] and o.closed.tolist() == [True, False]
    assert o[0].tolist() == [[12, 10], [12, 12], [10, 12], [10, 10]]
    assert o[1].tolist() == [[20, 10], [30, 10]]
    assert pathops.pen_up_length(o, (0, 0)) == pytest.approx(np.hypot(12, 10) + 8)


def random_walks(n: int, seed: int = 0, closed_share: float = 0.3) -> Paths:
    rng = np.random.default_rng(seed)
    k = rng.integers(2, 6, n)
    starts = rng.uniform(0, 200, (n, 2))
    verts = [starts[i] + np.cumsum(rng.normal(0, 1.0, (k[i], 2)), axis=0) for i in range(n)]
    return Paths(
        np.concatenate(verts), np.concatenate([[0], np.cumsum(k)]).astype(np.int64), rng.uniform(size=n) < closed_share
    )


@pytest.mark.parametrize("n", [2, 3, 7, 60, 2000])
def test_order_keeps_every_segment_and_improves(n):
    p = random_walks(n, seed=n)
    greedy = order.order_paths(p, improve=False)
    best = order.order_paths(p)
    for o in (greedy, best):
        assert np.array_equal(segments(o), segments(p))
        assert o.closed.sum() == p.closed.sum() and len(o) == n
    assert pathops.pen_up_length(best) <= pathops.pen_up_length(greedy) + 1e-9
    assert pathops.pen_up_length(greedy) <= pathops.pen_up_length(p) + 1e-9
    if n >= 60:
        assert pathops.pen_up_length(best) < 0.95 * pathops.pen_up_length(greedy)
    home = order.order_paths(p, from_start=True)  # counting the move from the start as well
    assert pathops.pen_up_length(home, (0, 0)) <= pathops.pen_up_length(p, (0, 0)) + 1e-9
    again = order.order_paths(p)
    assert np.array_equal(again.vertices, best.vertices) and np.array_equal(again.offsets, best.offsets)


@pytest.mark.parametrize("mesh", ["nut.ply", "regr01/regr01.obj", "diplodocus.off"])
def test_travel_against_unoptimized_order(mesh):
    d = lineart.render(DATA / mesh, crease_deg=30, hidden=True, hidden_under_visible=True, size=(700, 700))
    p = plot.prepare(d, "A4")
    layers = p.stats["plot"]["layers"]
    for name, st in layers.items():
        assert st["pen_up_mm"] <= st["pen_up_unordered_mm"] + 1e-9, name
        assert st["pen_up_mm"] == pytest.approx(pathops.pen_up_length(p.layer(name).paths))
        assert st["paths"] == len(p.layer(name).paths)
    hidden = layers["hidden"]
    assert hidden["paths"] > 100
    assert hidden["pen_up_mm"] < 0.6 * hidden["pen_up_unordered_mm"]  # dashes along a chain are near already
    total = p.stats["plot"]["total"]
    assert total["pen_up_mm"] < 0.6 * total["pen_up_unordered_mm"]


# ------------------------------------------------------------------ pages, pens, scales


def test_prepare_page_layers_and_pens():
    cube = lineart.render(trimesh.creation.box(extents=(10, 10, 10)), view="iso", hidden=True, size=(400, 400))
    p = plot.prepare(cube, "A5", landscape=True, margin_mm=5)
    assert (p.page.width_mm, p.page.height_mm) == (210, 148)
    assert p.layer_names == ["silhouette", "crease", "hidden"]
    v = np.concatenate([layer.paths.vertices for layer in p.layers])
    assert v.min() >= 5 - 1e-9 and v[:, 0].max() <= 205 + 1e-9 and v[:, 1].max() <= 143 + 1e-9
    svg = p.svg_string()
    assert 'width="210mm"' in svg and 'viewBox="0 0 210 148"' in svg
    assert svg.count('inkscape:groupmode="layer"') == 3 and "dasharray" not in svg  # real dashes
    assert re.search(
        r'inkscape:label="silhouette"[^>]*stroke-width="0.35"|stroke-width="0.35"[^>]*inkscape:label="silhouette"', svg
    )
    # numbered pens, and a mapping that puts two line types on one pen
    q = plot.prepare(cube, "A4", pen_layers=True)
    assert q.layer_names == ["1-silhouette", "2-crease", "3-hidden"]
    r = plot.prepare(cube, "A4", pens="hidden=1,silhouette=2,crease=2", widths_mm={"2": 0.5})
    assert r.layer_names == ["1-hidden", "2-silhouette+crease"]
    assert r.layer("2-silhouette+crease").style["width_mm"] == 0.5
    assert len(r.layer("2-silhouette+crease").paths) <= len(q.layer("1-silhouette").paths) + len(
        q.layer("2-crease").paths
    )
    assert plot.assign_pens(["silhouette", "crease", "hatch-mid", "hatch-shadow"], {"hatch-*": 3}) == [1, 2, 3, 3]
    with pytest.raises(OptionError):
        plot.parse_pens("silhouette=one")


def test_fixed_scale_is_exact_in_mm():
    box = trimesh.creation.box(extents=(40, 20, 10))
    d = lineart.render(box, view="front", ortho=True, size=(500, 500))
    p = layout.on_page(d, "A4", scale="1:2")
    sil = p.layer("silhouette").paths.vertices
    w, h = np.ptp(sil, axis=0)
    assert w == pytest.approx(20.0, abs=1e-9) and h == pytest.approx(5.0, abs=1e-9)
    assert sil.mean(0) == pytest.approx([105, 148.5], abs=1e-9)  # centred on the page
    assert p.settings["scale"] == "1:2"
    assert layout.parse_scale("2:1") == 2.0 and layout.format_scale(0.1) == "1:10"
    with pytest.raises(OptionError, match="does not fit"):
        layout.on_page(d, "A4", scale="10:1")
    with pytest.raises(OptionError, match="orthographic"):
        layout.on_page(lineart.render(box, view="front", size=(100, 100)), "A4", scale="1:1")


def test_min_length_drops_short_strokes():
    d = drawing_of({"crease": paths_of([(10, 10), (10.5, 10)], [(20, 20), (120, 20)])})
    p = plot.prepare(d, "A4", min_length_mm=1.0)  # 200 px image fitted to 190 mm: 0.95 mm per px
    assert len(p.layer("crease").paths) == 1
    assert p.stats["plot"]["short_paths_dropped"] == 1


def test_hatch_layers_are_ordered_too():
    rng = np.random.default_rng(3)
    y = rng.permutation(np.arange(10, 190, 2.0))
    lines = [np.array([(10.0, yy), (190.0, yy)]) for yy in y]
    d = drawing_of({"hatch-mid": paths_of(*lines)}, kinds={"hatch-mid": "hatch"})
    p = plot.prepare(d, "A4")
    layer = p.layer("hatch-mid")
    assert layer.kind == "hatch" and len(layer.paths) == len(lines)
    st = p.stats["plot"]["layers"]["hatch-mid"]
    # back and forth across the page: pen-up is the spacing between neighbouring lines
    assert st["pen_up_mm"] == pytest.approx((len(lines) - 1) * 2.0 * 0.95, rel=1e-6)
    assert st["pen_up_unordered_mm"] > 20 * st["pen_up_mm"]


def test_regions_layers_are_left_out_with_a_warning():
    d = lineart.render(DATA / "nut.ply", size=(300, 300), tones=3)
    assert any(layer.kind == "regions" for layer in d.layers)
    p = plot.prepare(d, "A4")
    assert all(layer.kind != "regions" for layer in p.layers)
    assert any("left out" in w for w in p.warnings)


def test_travel_stats_pixels_and_mm():
    d = drawing_of({"crease": paths_of([(0, 0), (10, 0)], [(10, 5), (0, 5)])})
    t = plot.travel(d)
    assert t["units"] == "px"
    assert t["layers"]["crease"] == {"paths": 2, "pen_down_px": 20.0, "pen_up_px": 5.0}
    p = layout.on_page(d, "A4")
    assert plot.travel(p)["layers"]["crease"]["pen_up_mm"] == pytest.approx(5 * 0.95)


# ------------------------------------------------------------------ sheets


def test_sheet_cells_first_and_third_angle():
    third = layout_cells(["front", "top", "right", "iso"], "third")
    first = layout_cells(["front", "top", "right", "iso"], "first")
    assert third["top"] == (0, -1) and third["right"] == (1, 0)  # top above, right to the right
    assert first["top"] == (0, 1) and first["right"] == (-1, 0)  # top below, right to the left
    assert third["iso"] == (1, -1) and first["iso"] == (1, -1)
    assert standard_scale(0.7) == 0.5 and standard_scale(3.0) == 2.0 and standard_scale(0.01) == 0.01


@pytest.mark.parametrize("projection", ["third", "first"])
def test_sheet_views_line_up_at_scale(projection):
    box = trimesh.creation.box(extents=(40, 20, 10))
    d = sheet(box, "front,top,right,iso", projection=projection, scale="1:1", page="A4")
    assert d.page is not None and d.settings["sheet"]["scale"] == "1:1"
    sil = d.layer("silhouette").paths.vertices
    cams = d.settings["sheet"]["cameras"]

    def bbox(view):
        c = cams[view]
        x0, y0 = c["origin_mm"]
        w, h = c["camera"]["width"] * c["mm_per_px"], c["camera"]["height"] * c["mm_per_px"]
        inside = (sil[:, 0] >= x0) & (sil[:, 0] <= x0 + w) & (sil[:, 1] >= y0) & (sil[:, 1] <= y0 + h)
        pts = sil[inside]
        return pts.min(0), pts.max(0)

    (f0, f1), (t0, t1), (r0, r1) = bbox("front"), bbox("top"), bbox("right")
    assert f1 - f0 == pytest.approx([40, 10], abs=1e-6)  # true sizes at 1:1
    assert t1 - t0 == pytest.approx([40, 20], abs=1e-6)
    assert r1 - r0 == pytest.approx([20, 10], abs=1e-6)
    assert (t0[0], t1[0]) == pytest.approx((f0[0], f1[0]), abs=1e-6)  # one column: same x
    assert (r0[1], r1[1]) == pytest.approx((f0[1], f1[1]), abs=1e-6)  # one row: same height
    above = t1[1] < f0[1]
    assert above == (projection == "third")
    right_of = r0[0] > f1[0]
    assert right_of == (projection == "third")
    assert len(d.layer("labels").paths) > 10
    with pytest.raises(OptionError, match="fits"):
        sheet(box, "front,top,right", scale="10:1")


def test_text_paths_geometry():
    t = text_paths("LT", 0.0, 10.0, 6.0, anchor="start")
    assert t.as_list()[0].tolist() == [[0, 4], [0, 10], [4, 10]]  # L: down the stem, along the baseline
    assert len(t) == 3
    mid = text_paths("LT", 50.0, 10.0, 6.0)
    assert np.ptp(mid.vertices[:, 0]) == pytest.approx(10.0) and mid.vertices[:, 0].mean() != 0


# ------------------------------------------------------------------ command line


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "lineart.cli", *args], capture_output=True, text=True)


def test_cli_plot_stats_and_pen_layers(tmp_path):
    out = tmp_path / "nut.svg"
    r = run_cli(
        "render",
        str(DATA / "nut.ply"),
        "-o",
        str(out),
        "--plot",
        "--hidden",
        "--pen-layers",
        "--size",
        "600x600",
        "--stats",
        "-q",
    )
    assert r.returncode == 0, r.stderr
    stats = json.loads(r.stdout)
    assert stats["travel"]["units"] == "mm"
    layers = stats["travel"]["layers"]
    assert set(layers) == {"1-silhouette", "2-crease", "3-hidden"}
    assert all({"paths", "pen_down_mm", "pen_up_mm"} <= set(v) for v in layers.values())
    # ordering never lengthens a layer's travel, and shortens the drawing's (the hidden dashes of the
    # nut already come in chain order, the outline's paths do not; each outline stroke is one
    # path through its passes, so there are few of them to order)
    for name in layers:
        assert stats["plot"]["layers"][name]["pen_up_unordered_mm"] >= layers[name]["pen_up_mm"] - 1e-9
    assert stats["plot"]["layers"]["1-silhouette"]["pen_up_unordered_mm"] > 1.1 * layers["1-silhouette"]["pen_up_mm"]
    svg = out.read_text()
    assert 'width="210mm"' in svg and 'inkscape:label="3-hidden"' in svg
    assert len(set(svg_segment_keys(svg))) == len(svg_segment_keys(svg))


def test_cli_sheet_and_errors(tmp_path):
    out = tmp_path / "sheet.svg"
    r = run_cli(
        "render",
        str(DATA / "openscad_example001.stl"),
        "-o",
        str(out),
        "--sheet",
        "front,top,iso",
        "--projection",
        "first",
        "--scale",
        "1:1",
        "--plot",
        "-q",
    )
    assert r.returncode == 0, r.stderr
    assert 'inkscape:label="labels"' in out.read_text()
    bad = run_cli("render", str(DATA / "nut.ply"), "-o", str(tmp_path / "x.svg"), "--scale", "1:2", "-q")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "orthographic" in bad.stderr
    assert not (tmp_path / "x.svg").exists()
    bad = run_cli("render", str(DATA / "nut.ply"), "-o", str(tmp_path / "y.svg"), "--plot", "--pens", "crease=x", "-q")
    assert bad.returncode == 2 and "pen" in bad.stderr
    bad = run_cli("render", str(DATA / "nut.ply"), "-o", str(tmp_path / "z.svg"), "--sheet", "front,side", "-q")
    assert bad.returncode == 2 and "unknown view" in bad.stderr
