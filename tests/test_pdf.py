"""The layered vector PDF (lineart.output.pdf, the lineart[pdf] extra): the page rasterized by
poppler's pdftoppm agrees with the SVG rasterized by resvg (lines and tones), no raster images,
one optional content group per layer, the SVG's widths and colours, deterministic bytes.

pikepdf, resvg-py and pdftoppm (poppler-utils) are needed: the tests skip, with the reason,
without them, and fail when CI=true."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import lineart
from lineart.inspect.compare import line_scores
from lineart.output.raster import decode_png, layer_labels, svg_to_png

DATA = Path(__file__).parent / "data"
#: Ink: a pixel darker than this (mean of R, G, B, 0..255) is drawn on (about 10% covered by
#: black): thin grey lines (hidden, 0.18 mm on A4 at 96 dpi) count in both renderings.
INK = 230


def _missing(reason: str) -> None:
    if os.environ.get("CI") == "true":
        pytest.fail(reason)
    pytest.skip(reason)


def need_pikepdf():
    try:
        import pikepdf
    except ImportError:
        _missing("pikepdf is not installed (pip install 'lineart[pdf]')")
    return pikepdf


def need_pdftoppm() -> str:
    exe = shutil.which("pdftoppm")
    if exe is None:
        _missing("pdftoppm is not installed (apt-get install poppler-utils)")
    try:
        import resvg_py  # noqa: F401
    except ImportError:
        _missing("resvg-py is not installed (pip install 'lineart[dev]')")
    return exe


def pdf_pixels(pdf: bytes, tmp_path: Path, dpi: float = 96.0) -> np.ndarray:
    """(H, W, 3) uint8: the first page rasterized by pdftoppm (anti-aliased) at ``dpi``."""
    exe = need_pdftoppm()
    src = tmp_path / "page.pdf"
    src.write_bytes(pdf)
    subprocess.run(
        [exe, "-r", f"{dpi:g}", "-png", "-singlefile", str(src), str(tmp_path / "page")],
        check=True,
        capture_output=True,
    )
    return decode_png((tmp_path / "page.png").read_bytes())[..., :3]


def svg_pixels(svg: str, dpi: float = 96.0) -> np.ndarray:
    return decode_png(svg_to_png(svg, dpi=dpi))[..., :3]


def tone_classes(rgb: np.ndarray, palette: np.ndarray) -> np.ndarray:
    """(H, W) index of the nearest palette colour (0: white background)."""
    d = ((rgb[..., None, :].astype(np.float64) - palette[None, None].astype(np.float64)) ** 2).sum(-1)
    return d.argmin(-1)


def tone_agreement(drawing: lineart.Drawing, tmp_path: Path, **options) -> tuple[float, int]:
    """Share of the SVG's tone pixels (a tone's fill, off the 1 px anti-aliased seams between
    fills) that the PDF paints the same tone, and their count."""
    from scipy import ndimage

    from lineart.output.pdf import to_pdf_bytes
    from lineart.output.resolved import rgb

    palette = np.array([(255, 255, 255)] + sorted({rgb(f) for f in drawing.regions.fill}))
    ref = tone_classes(svg_pixels(drawing.svg_string(layers=["tones"], **options)), palette)
    got = tone_classes(pdf_pixels(to_pdf_bytes(drawing, layers=["tones"], **options), tmp_path), palette)
    seam = ndimage.maximum_filter(ref, size=3) != ndimage.minimum_filter(ref, size=3)
    tone = (ref > 0) & ~seam
    return float((got[tone] == ref[tone]).mean()), int(tone.sum())


CASES = {
    # hidden lines (dashed, grey), creases: the plain default strokes
    "nut": dict(mesh="nut.ply", size=(500, 400), hidden=True, crease_deg=30),
    # the ink style: depth-weighted, tapered strokes (filled outlines) and plain ones
    "pinion-ink": dict(mesh="pinion.off", size=(500, 500), style="ink"),
    # tones, hatching, hidden lines and the sketch style
    "triceratops": dict(mesh="triceratops.off", size=(600, 400), hidden=True, tones=3, hatch=True, style="sketch"),
}


@pytest.fixture(scope="module")
def drawings() -> dict[str, lineart.Drawing]:
    return {
        k: lineart.render(DATA / v["mesh"], **{a: b for a, b in v.items() if a != "mesh"}) for k, v in CASES.items()
    }


@pytest.mark.parametrize("page", [None, "A4"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_pdf_page_looks_like_the_svg(drawings, case, page, tmp_path):
    need_pikepdf()
    need_pdftoppm()
    from lineart.output.pdf import to_pdf_bytes

    d = drawings[case]
    opts = {} if page is None else {"page": page}
    lines = [n for n in d.layer_names if n != "tones"]
    ref = svg_pixels(d.svg_string(layers=lines, **opts))
    got = pdf_pixels(to_pdf_bytes(d, layers=lines, **opts), tmp_path)
    assert got.shape == ref.shape  # the same page size in pixels at 96 dpi
    s = line_scores(got.mean(-1) < INK, ref.mean(-1) < INK, 1.0)
    print(f"{case} {page or 'px'}: line F1 {s['line_f1']:.4f} (P {s['line_precision']:.4f} R {s['line_recall']:.4f})")
    assert s["line_f1"] >= 0.99
    if d.regions is not None:
        share, n = tone_agreement(d, tmp_path, **opts)
        print(f"{case} {page or 'px'}: tone pixels agreeing {share:.5f} of {n}")
        assert n > 5000 and share >= 0.995


def test_pdf_detects_a_wrong_picture(drawings, tmp_path):
    """The comparison can fail: a PDF of other layers than the SVG scores far below."""
    need_pikepdf()
    need_pdftoppm()
    from lineart.output.pdf import to_pdf_bytes

    d = drawings["nut"]
    ref = svg_pixels(d.svg_string(layers=["silhouette", "crease"]))
    got = pdf_pixels(to_pdf_bytes(d, layers=["hidden"]), tmp_path)
    assert line_scores(got.mean(-1) < INK, ref.mean(-1) < INK, 1.0)["line_f1"] < 0.5


def _objects(pdf):
    return [o for o in pdf.objects if hasattr(o, "get")]


@pytest.mark.parametrize("case", sorted(CASES))
def test_pdf_has_one_optional_content_group_per_layer_and_no_images(drawings, case, tmp_path):
    pikepdf = need_pikepdf()
    d = drawings[case]
    path = tmp_path / "d.pdf"
    d.to_pdf(path)
    svg_layers = [name for name, parent in layer_labels(d.svg_string()) if parent is None]
    with pikepdf.open(path) as pdf:
        ocp = pdf.Root.OCProperties
        names = [str(o.Name) for o in ocp.OCGs]
        assert names == svg_layers  # the SVG's top-level layers, in drawing order
        assert len(set(names)) == len(names)
        assert [str(o.Name) for o in ocp.D.Order] == names and len(ocp.D.ON) == len(names)
        assert all(o.Type == pikepdf.Name.OCG for o in ocp.OCGs)
        page = pdf.pages[0]
        props = page.Resources.Properties
        assert sorted(str(k) for k in props.keys()) == sorted(f"/L{i}" for i in range(len(names)))
        # each layer's content is marked with its group
        ops = pikepdf.parse_content_stream(page)
        bdc = [op for op in ops if str(op.operator) == "BDC"]
        assert [str(o.operands[0]) for o in bdc] == ["/OC"] * len(names)
        assert [str(props[str(o.operands[1])].Name) for o in bdc] == names
        assert sum(str(op.operator) == "EMC" for op in ops) == len(names)
        # vector only: no image XObjects anywhere, no inline images
        for obj in pdf.objects:
            if isinstance(obj, pikepdf.Stream) or isinstance(obj, pikepdf.Dictionary):
                assert obj.get("/Subtype") != pikepdf.Name.Image
        assert "/XObject" not in page.Resources
        assert not any(str(op.operator) in ("BI", "Do") for op in ops)


def test_pdf_page_size_is_the_svg_page(drawings, tmp_path):
    pikepdf = need_pikepdf()
    d = drawings["nut"]
    for opts, size in (
        ({}, (500 * 0.75, 400 * 0.75)),
        ({"page": "A4"}, (210 / 25.4 * 72, 297 / 25.4 * 72)),
        ({"page": "A4", "landscape": True}, (297 / 25.4 * 72, 210 / 25.4 * 72)),
    ):
        d.to_pdf(tmp_path / "p.pdf", **opts)
        with pikepdf.open(tmp_path / "p.pdf") as pdf:
            box = [float(x) for x in pdf.pages[0].MediaBox]
        assert box == pytest.approx([0, 0, *size], abs=1e-3)


def test_pdf_strokes_carry_the_svg_styles(drawings, tmp_path):
    """Per layer: the widths, colours, dashes and caps of the SVG's layer groups (plain strokes)."""
    pikepdf = need_pikepdf()
    from lxml import etree

    d = drawings["nut"]
    d.to_pdf(tmp_path / "n.pdf", page="A4")
    svg = etree.fromstring(d.svg_string(page="A4").encode())
    ink = "{http://www.inkscape.org/namespaces/inkscape}"
    want = {g.get(f"{ink}label"): g for g in svg.iter("{http://www.w3.org/2000/svg}g") if g.get(f"{ink}label")}
    with pikepdf.open(tmp_path / "n.pdf") as pdf:
        page = pdf.pages[0]
        props = page.Resources.Properties
        layer = None
        seen: dict[str, dict] = {}
        for op in pikepdf.parse_content_stream(page):
            name, args = str(op.operator), list(op.operands)
            if name == "BDC":
                layer = str(props[str(args[1])].Name)
                seen[layer] = {"S": 0}
            elif layer and name == "w":
                seen[layer]["w"] = float(args[0])
            elif layer and name == "RG":
                seen[layer]["RG"] = tuple(round(float(a) * 255) for a in args)
            elif layer and name == "d":
                seen[layer]["d"] = [float(a) for a in args[0]]
            elif layer and name == "J":
                seen[layer]["J"] = int(args[0])
            elif layer and name == "S":
                seen[layer]["S"] += 1
    assert list(seen) == [layer.name for layer in d.layers if len(layer)] == ["silhouette", "crease", "hidden"]
    for name, got in seen.items():
        g = want[name]
        assert got["w"] == pytest.approx(float(g.get("stroke-width")), abs=1e-9)
        colour = g.get("stroke").lstrip("#")
        assert got["RG"] == tuple(int(colour[i : i + 2], 16) for i in (0, 2, 4))
        dash = g.get("stroke-dasharray")
        assert got["d"] == ([float(x) for x in dash.split(",")] if dash else [])
        assert got["J"] == {"butt": 0, "round": 1, "square": 2}[g.get("stroke-linecap")]
        assert got["S"] == len(d.paths(name))  # every polyline stroked on its own, like the SVG's paths


def test_pdf_is_deterministic_and_dateless(drawings, tmp_path):
    need_pikepdf()
    from lineart.output.pdf import read_metadata, to_pdf_bytes

    d = drawings["triceratops"]
    a, b = to_pdf_bytes(d, page="A4"), to_pdf_bytes(d, page="A4")
    assert a == b
    assert b"CreationDate" not in a and b"ModDate" not in a
    assert to_pdf_bytes(d) != a  # the ID follows the content
    meta = read_metadata(a)
    assert meta["units"] == "mm" and meta["camera"] == d.camera.to_dict()
    assert meta["page"]["width_mm"] == 210 and len(meta["page"]["transform"]) == 3
    d.save(tmp_path / "t.pdf", page="A4")  # by suffix, atomically
    assert (tmp_path / "t.pdf").read_bytes() == a
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_pdf_opacity_uses_graphics_states(tmp_path):
    pikepdf = need_pikepdf()
    d = lineart.render(DATA / "nut.ply", size=(300, 300))
    d.to_pdf(tmp_path / "o.pdf", style={"default": {"opacity": 0.5, "color": "steelblue"}})  # a write-time style
    with pikepdf.open(tmp_path / "o.pdf") as pdf:
        page = pdf.pages[0]
        gs = page.Resources.ExtGState
        assert [float(v.CA) for v in gs.values()] == [0.5]
        ops = pikepdf.parse_content_stream(page)
        rg = {tuple(round(float(a) * 255) for a in op.operands) for op in ops if str(op.operator) == "RG"}
    assert rg == {(70, 130, 180)}  # steelblue


def test_pdf_without_pikepdf_names_the_extra(drawings, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pikepdf", None)
    with pytest.raises(lineart.OptionError, match=re.escape("pip install 'lineart[pdf]'")):
        drawings["nut"].to_pdf(tmp_path / "x.pdf")
    assert not (tmp_path / "x.pdf").exists()


def test_cli_render_writes_pdf(tmp_path):
    pikepdf = need_pikepdf()
    from lineart.cli import main

    out = tmp_path / "nut.pdf"
    assert main(["render", str(DATA / "nut.ply"), "-o", str(out), "--size", "300x200", "--hidden", "-q"]) == 0
    with pikepdf.open(out) as pdf:
        assert [str(o.Name) for o in pdf.Root.OCProperties.OCGs][-1] == "hidden"
        assert [float(x) for x in pdf.pages[0].MediaBox] == [0, 0, 225, 150]
