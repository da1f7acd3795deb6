"""SVG rasterization, PNG export and the comparison of a drawing with a pyvista render.

The comparison tests need pyvista and an OpenGL context (headless: Mesa through EGL, see the
README): they skip, with the reason, on a machine without them, and fail when CI=true. The
rasterizer tests need only resvg-py and pillow.
"""

from __future__ import annotations

import json
import os
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import lineart
from lineart.cli import main
from lineart.output.raster import layer_mask

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import require_gl, shared_meshes

DATA = Path(__file__).parent / "data"
TOL = 2.0
MIN_SCORE = 0.95


@pytest.fixture(scope="module")
def gl() -> None:
    require_gl()


_RENDERERS: dict[str, lineart.Renderer] = {}


def renderer(name: str) -> lineart.Renderer:
    if name not in _RENDERERS:
        _RENDERERS[name] = lineart.Renderer(DATA / name)
    return _RENDERERS[name]


# ------------------------------------------------------------------------------ rasterizer


def _svg(body: str, w: int = 40, h: int = 30) -> str:
    return (
        f'<svg xmlns="http://www.w3.org/2000/svg" xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" '
        f'width="{w}" height="{h}" viewBox="0 0 {w} {h}">{body}</svg>'
    )


def test_line_mask_is_pixel_exact_and_picks_layers() -> None:
    body = (
        '<g inkscape:groupmode="layer" inkscape:label="crease" stroke="red" stroke-width="5" '
        'stroke-dasharray="2,2"><path d="M2.5,10.5 20.5,10.5"/></g>'
        '<g inkscape:groupmode="layer" inkscape:label="hidden"><path d="M2,20 30,20"/></g>'
        '<g inkscape:groupmode="layer" inkscape:label="tones"><g inkscape:groupmode="layer" '
        'inkscape:label="shadow"><path d="M0,0 10,0 10,5 0,5Z" fill="black"/></g></g>'
        '<path d="M0,25 40,25" stroke="black"/>'
    )
    mask = layer_mask(_svg(body), 40, 30)
    # one 1 px stroke, no dashes, on row 10 from x = 2.5 to 20.5: pixels 2..20 (ends half covered)
    rows, cols = np.nonzero(mask)
    assert set(rows.tolist()) == {10}
    assert cols.min() == 2 and cols.max() == 20 and len(cols) == 19
    # hidden, tones and loose shapes outside layers are left out; a tone fills when asked
    fill = layer_mask(_svg(body), 40, 30, ["shadow"], fill=True)
    assert fill.sum() == 50 and fill[:5, :10].all()


def test_page_mode_svg_maps_back_to_camera_pixels() -> None:
    from lineart.inspect.compare import line_scores

    d = lineart.render(DATA / "nut.ply", size=(300, 200))
    px = layer_mask(d.svg_string(), 300, 200)
    page = layer_mask(d.svg_string(page="A4", landscape=True), 300, 200)
    assert px.sum() > 500
    s = line_scores(page, px, 1.0)
    assert s["line_precision"] > 0.99 and s["line_recall"] > 0.99


def test_mm_svg_without_a_recorded_layout_is_refused() -> None:
    from lineart.output.raster import RasterError

    svg = (
        '<svg xmlns="http://www.w3.org/2000/svg" width="210mm" height="297mm" viewBox="0 0 210 297">'
        '<path d="M0,0 10,10"/></svg>'
    )
    with pytest.raises(RasterError, match="pixel-mode"):
        layer_mask(svg, 100, 100)


def test_page_mode_and_plot_svgs_compare_like_pixel_ones(gl: None) -> None:
    import lineart.plot.prepare as plot
    from lineart.inspect.compare import compare

    r = renderer("pinion.off")
    d = r.render(view="iso", size=(400, 300))
    for svg in (d.svg_string(page="A4"), plot.prepare(d, "A5", landscape=True).svg_string()):
        rep = compare(r, svg).report()
        assert rep["line_precision"] >= MIN_SCORE and rep["line_recall"] >= MIN_SCORE, rep


def test_render_to_png(tmp_path: Path) -> None:
    from PIL import Image

    out = tmp_path / "nut.png"
    assert main(["render", str(DATA / "nut.ply"), "-o", str(out), "--size", "200x150", "-q"]) == 0
    img = np.asarray(Image.open(out).convert("RGB"))
    assert img.shape == (150, 200, 3)
    assert (img[0, 0] == 255).all()  # white background
    assert (img.min(axis=-1) < 100).mean() > 0.01  # dark lines
    first = out.read_bytes()
    assert main(["render", str(DATA / "nut.ply"), "-o", str(out), "--size", "200x150", "-q"]) == 0
    assert out.read_bytes() == first  # deterministic
    a5 = tmp_path / "a5.png"
    assert main(["render", str(DATA / "nut.ply"), "-o", str(a5), "--page", "A5", "-q"]) == 0
    assert Image.open(a5).size == (559, 794)  # 148 x 210 mm at 96 dpi


def test_render_rejects_other_outputs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["render", str(DATA / "nut.ply"), "-o", str(tmp_path / "x.jpg")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("lineart: error:") and ".png" in err and len(err.strip().splitlines()) == 1


# ------------------------------------------------------------------------------ comparison


@pytest.mark.parametrize("name", shared_meshes())
def test_correct_svg_agrees_with_the_render(gl: None, name: str) -> None:
    from lineart.inspect.compare import compare

    r = renderer(name)
    d = r.render(view="iso", size=(1024, 1024))
    rep = compare(r, d.svg_string(), tolerance_px=TOL).report()
    print(f"{name}: precision {rep['line_precision']:.4f} recall {rep['line_recall']:.4f} at {TOL} px")
    assert rep["tolerance_px"] == TOL
    assert rep["line_precision"] >= MIN_SCORE and rep["line_recall"] >= MIN_SCORE, rep
    assert rep["tone_agreement"] is None


def _shift(svg: str, dx: float) -> str:
    return re.sub(
        r'(inkscape:label="(silhouette|border|crease|material|intersection)")',
        rf'\1 transform="translate({dx:g},0)"',
        svg,
    )


@pytest.mark.parametrize("name", ["nut.ply", "pinion.off", "triceratops.off", "yxa.glb"])
def test_wrong_svgs_score_clearly_lower(gl: None, name: str) -> None:
    """The report can fail: lines shifted by 5 px, or hidden lines drawn as visible."""
    from lineart.inspect.compare import compare

    r = renderer(name)
    d = r.render(view="iso", size=(640, 640), hidden=True)
    svg = d.svg_string()
    good = compare(r, svg).report()
    shifted = compare(r, _shift(svg, 5.0)).report()
    assert shifted["line_precision"] < 0.6 and shifted["line_recall"] < 0.6
    exposed = compare(r, svg.replace('inkscape:label="hidden"', 'inkscape:label="crease"')).report()
    assert exposed["line_precision"] <= good["line_precision"] - 0.1
    assert exposed["false_line_pixels"] > 10 * max(good["false_line_pixels"], 1)


def test_render_edges_of_a_cube(gl: None) -> None:
    """A cube from iso: the outline and the three creases; with a crease angle above 90
    degrees only the outline remains."""
    import trimesh

    from lineart.inspect.compare import render_buffers, render_edges

    mesh = lineart.load(trimesh.creation.box(extents=(1, 1, 1)))
    d = lineart.render(mesh, view="iso", size=(256, 256))
    b = render_buffers(mesh, d.camera, shaded=False)
    edges = render_edges(mesh, b, crease_deg=60)
    drawn = layer_mask(d.svg_string(), 256, 256)
    from lineart.inspect.compare import line_scores

    s = line_scores(drawn, edges, 1.5)
    assert s["line_precision"] == 1.0 and s["line_recall"] == 1.0
    outline_only = render_edges(mesh, b, crease_deg=100)
    hp = np.pad(b.hit, 1)
    near_bg = b.hit & ~(hp[:-2, 1:-1] & hp[2:, 1:-1] & hp[1:-1, :-2] & hp[1:-1, 2:])
    assert (outline_only == near_bg).all()
    assert edges.sum() > outline_only.sum() + 3 * 60


def test_depth_jump_without_normal_change(gl: None) -> None:
    """Two parallel squares one behind the other, seen face-on: the front square's outline
    over the back one is a depth edge (same normals, same material)."""
    import trimesh

    from lineart.core.camera import Camera
    from lineart.inspect.compare import render_buffers, render_edges

    back = trimesh.creation.box(extents=(2, 2, 0.01))
    front = trimesh.creation.box(extents=(1, 1, 0.01))
    front.apply_translation([0, 0, 0.5])
    mesh = lineart.load(trimesh.util.concatenate([back, front]))
    cam = Camera([0, 0, 5], [0, 0, 0], [0, 1, 0], None, 3.0, 120, 120)
    b = render_buffers(mesh, cam, shaded=False)
    e = render_edges(mesh, b)
    # the front square spans x in [-0.5, 0.5] -> pixels 40..80; its left side is at x = 40
    assert e[60, 39:41].any() and not e[60, 45:75].any()
    assert e[60, 79:81].any() and e[60, 19:21].any()  # the back square's outline at x = 20


def test_tone_agreement(gl: None) -> None:
    from lineart.inspect.compare import compare

    r = renderer("nut.ply")
    d = r.render(view="iso", size=(400, 400), tones=3)
    svg = d.svg_string()
    rep = compare(r, svg).report()
    assert rep["tone_agreement"] is not None and rep["tone_agreement"] >= 0.995
    assert rep["tone_pixels"] > 10000
    swapped = (
        svg.replace('inkscape:label="shadow"', 'inkscape:label="@"')
        .replace('inkscape:label="highlight"', 'inkscape:label="shadow"')
        .replace('inkscape:label="@"', 'inkscape:label="highlight"')
    )
    assert compare(r, swapped).report()["tone_agreement"] < 0.8


def test_compare_cli_uses_the_svg_metadata(gl: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from PIL import Image

    svg = tmp_path / "pinion.svg"
    assert (
        main(
            [
                "render",
                str(DATA / "pinion.off"),
                "-o",
                str(svg),
                "--view",
                "front",
                "--ortho",
                "--size",
                "300x200",
                "--crease",
                "45",
                "-q",
            ]
        )
        == 0
    )
    capsys.readouterr()
    report = tmp_path / "report.png"
    assert main(["compare", str(DATA / "pinion.off"), "--svg", str(svg), "-o", str(report)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("lineart compare: line precision")
    data = json.loads((tmp_path / "report.json").read_text())
    for key in ("line_precision", "line_recall", "tolerance_px", "tone_agreement"):
        assert key in data
    assert data["tone_agreement"] is None and data["tolerance_px"] == 2.0
    meta = lineart.output.svg.read_metadata(svg.read_text())
    assert data["camera"] == meta["camera"] and data["crease_deg"] == 45.0
    assert data["line_precision"] >= MIN_SCORE and data["line_recall"] >= MIN_SCORE
    assert Image.open(report).size == (300, 200)
    assert Image.open(tmp_path / "report-side.png").size == (608, 200)
    first = [p.read_bytes() for p in (report, tmp_path / "report.json")]
    assert main(["compare", str(DATA / "pinion.off"), "--svg", str(svg), "-o", str(report), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["line_recall"] == data["line_recall"]
    assert [p.read_bytes() for p in (report, tmp_path / "report.json")] == first  # deterministic


def test_compare_cli_camera_options_and_errors(gl: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    svg = tmp_path / "nut.svg"
    cam = tmp_path / "cam.json"
    assert (
        main(["render", str(DATA / "nut.ply"), "-o", str(svg), "--size", "200x200", "--save-camera", str(cam), "-q"])
        == 0
    )
    bare = tmp_path / "bare.svg"
    bare.write_text(re.sub(r"<metadata>.*</metadata>", "", svg.read_text(), flags=re.S))
    capsys.readouterr()
    rep = tmp_path / "r.png"
    assert main(["compare", str(DATA / "nut.ply"), "--svg", str(bare), "-o", str(rep)]) == 2
    assert "no lineart camera" in capsys.readouterr().err and not rep.exists()
    assert main(["compare", str(DATA / "nut.ply"), "--svg", str(bare), "--camera", str(cam), "-o", str(rep)]) == 0
    assert json.loads((tmp_path / "r.json").read_text())["line_recall"] >= MIN_SCORE
    # a different camera than the drawing's: the report fails
    assert (
        main(
            [
                "compare",
                str(DATA / "nut.ply"),
                "--svg",
                str(svg),
                "--view",
                "front",
                "--size",
                "200x200",
                "-o",
                str(rep),
            ]
        )
        == 0
    )
    assert json.loads((tmp_path / "r.json").read_text())["line_precision"] < 0.5
    capsys.readouterr()
    assert main(["compare", str(DATA / "nut.ply"), "--svg", str(tmp_path / "none.svg"), "-o", str(rep)]) == 2
    assert "cannot read SVG" in capsys.readouterr().err
    assert main(["compare", str(DATA / "nut.ply"), "--svg", str(svg), "-o", str(tmp_path / "r.json")]) == 2
    assert ".png" in capsys.readouterr().err


def test_render_compare_flag(gl: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "yxa.svg"
    assert main(["render", str(DATA / "yxa.glb"), "-o", str(out), "--size", "400x300", "--compare", "-q"]) == 0
    err = capsys.readouterr().err
    assert "lineart compare: line precision" in err
    for name in ("yxa.svg", "yxa-compare.png", "yxa-compare-side.png", "yxa-compare.json"):
        assert (tmp_path / name).exists(), name
    data = json.loads((tmp_path / "yxa-compare.json").read_text())
    assert data["camera"]["width"] == 400 and data["line_precision"] >= MIN_SCORE
