"""The DXF for CAD (lineart.output.dxf, the lineart[dxf] extra): it passes ezdxf's audit, has
the layers, colours, linetypes and units stated, its polylines are the SVG's paths, and it
renders back (ezdxf's drawing add-on, then resvg) to the SVG's picture.

ezdxf and resvg-py are needed: the tests skip, with the reason, without them, and fail when
CI=true."""

from __future__ import annotations

import io
import os
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

import lineart
from lineart.inspect.compare import line_scores
from lineart.output.raster import decode_png, svg_to_png

DATA = Path(__file__).parent / "data"
SVG = "{http://www.w3.org/2000/svg}"
INKSCAPE = "{http://www.inkscape.org/namespaces/inkscape}"
INK = 230  # as in test_pdf: a pixel darker than this is drawn on


def need_ezdxf():
    try:
        import ezdxf
    except ImportError:
        if os.environ.get("CI") == "true":
            pytest.fail("ezdxf is not installed (CI installs the lineart[dxf] extra)")
        pytest.skip("ezdxf is not installed (pip install 'lineart[dxf]')")
    return ezdxf


def need_resvg():
    try:
        import resvg_py  # noqa: F401
    except ImportError:
        if os.environ.get("CI") == "true":
            pytest.fail("resvg-py is not installed")
        pytest.skip("resvg-py is not installed (pip install 'lineart[dev]')")


CASES = {
    "nut": dict(mesh="nut.ply", size=(500, 400), hidden=True, crease_deg=30),
    "pinion-ink": dict(mesh="pinion.off", size=(500, 500), style="ink"),  # all strokes outlines (HATCH)
    "pinion-technical": dict(mesh="pinion.off", size=(500, 500), style="technical"),  # two widths in a layer
    "triceratops": dict(mesh="triceratops.off", size=(600, 400), hidden=True, tones=3, hatch=True, style="sketch"),
}


@pytest.fixture(scope="module")
def drawings() -> dict[str, lineart.Drawing]:
    return {
        k: lineart.render(DATA / v["mesh"], **{a: b for a, b in v.items() if a != "mesh"}) for k, v in CASES.items()
    }


def read(text: str):
    ezdxf = need_ezdxf()
    return ezdxf.read(io.StringIO(text))


def svg_stroke_paths(svg_text: str) -> dict[str, list[tuple[np.ndarray, bool]]]:
    """Per top-level Inkscape layer: its stroked paths (fill none) as (points, closed)."""
    root = etree.fromstring(svg_text.encode())
    out: dict[str, list[tuple[np.ndarray, bool]]] = {}
    for g in root.findall(f"{SVG}g"):
        name = g.get(f"{INKSCAPE}label")
        if name is None:
            continue
        paths = []
        for p in g.iter(f"{SVG}path"):
            fill = next((a.get("fill") for a in [p, *p.iterancestors()] if a.get("fill") is not None), None)
            if fill != "none":
                continue  # filled outlines and tone regions: HATCH in the DXF
            d = p.get("d")
            closed = d.endswith("Z")
            pts = np.array([[float(v) for v in xy.split(",")] for xy in d.strip("MZ").split(" ")])
            paths.append((pts, closed))
        out[name] = paths
    return out


def dxf_polylines(doc) -> dict[str, list[tuple[np.ndarray, bool]]]:
    out: dict[str, list[tuple[np.ndarray, bool]]] = {}
    for e in doc.modelspace().query("LWPOLYLINE"):
        out.setdefault(e.dxf.layer, []).append((np.array(e.get_points("xy"), dtype=np.float64), bool(e.closed)))
    return out


@pytest.mark.parametrize("page", [None, "A4"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_dxf_polylines_are_the_svg_paths(drawings, case, page):
    from lineart.output.dxf import to_dxf_text

    d = drawings[case]
    opts = {} if page is None else {"page": page}
    doc = read(to_dxf_text(d, **opts))
    auditor = doc.audit()
    assert not auditor.has_errors and not auditor.has_fixes
    height = 297.0 if page else float(d.height)
    want = svg_stroke_paths(d.svg_string(precision=9, **opts))
    got = dxf_polylines(doc)
    assert sorted(got) == sorted(k for k, v in want.items() if v)
    n = 0
    for name, paths in got.items():
        assert len(paths) == len(want[name]), name
        for (g, gc), (w, wc) in zip(paths, want[name]):
            assert gc == wc and g.shape == w.shape
            flipped = np.column_stack([g[:, 0], height - g[:, 1]])  # CAD's y points up
            assert np.abs(flipped - w).max() <= 1e-6
            n += len(g)
    assert n == sum(len(w) for v in want.values() for w, _ in v)


@pytest.mark.parametrize("case", sorted(CASES))
def test_dxf_layers_colours_linetypes_units(drawings, case):
    from lineart.output.dxf import to_dxf_text
    from lineart.output.resolved import resolve, rgb

    d = drawings[case]
    for page, units, insunits in ((None, "px", 0), ("A4", "mm", 4)):
        opts = {} if page is None else {"page": page}
        doc = read(to_dxf_text(d, **opts))
        assert doc.header["$INSUNITS"] == insunits
        assert dict(doc.header.custom_vars)["LINEART_UNITS"] == units
        res = resolve(d, **opts)
        names = [layer.name for layer in res.layers]
        assert [la.dxf.name for la in doc.layers if la.dxf.name not in ("0", "Defpoints")] == names
        for layer in res.layers:
            la = doc.layers.get(layer.name)
            if layer.strokes:
                assert tuple(la.rgb) == rgb(layer.strokes[0].color)
                mm = layer.strokes[0].widths[0] * (1.0 if page else 25.4 / 96)
                assert abs(la.dxf.lineweight / 100 - mm) <= 0.05 + 0.1 * mm  # the nearest DXF lineweight
            if layer.dashed:
                lt = doc.linetypes.get(la.dxf.linetype)
                dash = next(st.dash for st in layer.strokes if st.dash)
                assert lt.simplified_line_pattern() == pytest.approx(dash * (len(dash) % 2 + 1), abs=1e-9)
                if layer.name == "hidden":
                    assert la.dxf.linetype == "HIDDEN"
            else:
                assert la.dxf.linetype.upper() == "CONTINUOUS"
    if "hidden" in d.layer_names:
        assert doc.layers.get("hidden").dxf.linetype == "HIDDEN"


def test_dxf_hidden_lines_stay_whole(drawings):
    """Hidden lines are the layer's polylines with the HIDDEN linetype, not cut dashes."""
    from lineart.output.dxf import to_dxf_text

    d = drawings["nut"]
    doc = read(to_dxf_text(d))
    hidden = [e for e in doc.modelspace().query("LWPOLYLINE") if e.dxf.layer == "hidden"]
    assert len(hidden) == len(d.paths("hidden"))
    assert sum(len(e) for e in hidden) == len(d.paths("hidden").vertices)
    lt = doc.linetypes.get("HIDDEN")
    assert lt.simplified_line_pattern() == pytest.approx((4.0, 3.0))  # the SVG's 4 px on, 3 px off dashes


def test_dxf_tones_and_outlines_are_solid_hatches(drawings):
    from lineart.output.dxf import to_dxf_text
    from lineart.output.resolved import resolve, rgb

    d = drawings["triceratops"]
    doc = read(to_dxf_text(d))
    hatches = doc.modelspace().query("HATCH")
    tones = [h for h in hatches if h.dxf.layer == "tones"]
    assert len(tones) == len(d.regions)
    assert all(h.dxf.solid_fill == 1 for h in hatches)
    assert sorted(tuple(h.rgb) for h in tones) == sorted(rgb(f) for f in d.regions.fill)
    # outlines of the varying-width (ink) strokes: one hatch per outline polygon
    ink = resolve(drawings["pinion-ink"])
    doc2 = read(to_dxf_text(drawings["pinion-ink"]))
    for layer in ink.layers:
        n = len(layer.outlines) if layer.outlines is not None else 0
        assert len([h for h in doc2.modelspace().query("HATCH") if h.dxf.layer == layer.name]) == n
    assert any(layer.outlines is not None for layer in ink.layers)
    no_fill = read(to_dxf_text(d, tone_fills=False))
    assert not [h for h in no_fill.modelspace().query("HATCH") if h.dxf.layer == "tones"]
    assert "tones" not in no_fill.layers


def render_back(text: str, width: float, height: float, mm: bool) -> np.ndarray:
    """(H, W, 3): the DXF drawn by ezdxf's drawing add-on (SVG backend) over the page
    ``width`` x ``height`` document units, rasterized by resvg at one pixel per image pixel
    (pixel mode) or at 96 dpi (mm)."""
    ezdxf = need_ezdxf()
    from ezdxf.addons.drawing import Frontend, RenderContext, config, layout, svg
    from ezdxf.math import BoundingBox2d

    doc = ezdxf.read(io.StringIO(text))
    backend = svg.SVGBackend()
    cfg = config.Configuration(
        background_policy=config.BackgroundPolicy.WHITE, lineweight_scaling=1.0 if mm else 96 / 25.4
    )
    Frontend(RenderContext(doc), backend, config=cfg).draw_layout(doc.modelspace())
    page = layout.Page(width, height, layout.Units.mm, margins=layout.Margins.all(0))
    text = backend.get_string(
        page, settings=layout.Settings(fit_page=False, scale=1.0), render_box=BoundingBox2d([(0, 0), (width, height)])
    )
    return decode_png(svg_to_png(text, dpi=96.0 if mm else 25.4))[..., :3]


@pytest.mark.parametrize("page", [None, "A4"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_dxf_renders_back_to_the_svg_picture(drawings, case, page):
    need_resvg()
    from lineart.output.dxf import to_dxf_text

    d = drawings[case]
    opts = {} if page is None else {"page": page}
    lines = [n for n in d.layer_names if n != "tones"]
    w, h = (210.0, 297.0) if page else (float(d.width), float(d.height))
    got = render_back(to_dxf_text(d, layers=lines, **opts), w, h, mm=page is not None)
    ref = decode_png(svg_to_png(d.svg_string(layers=lines, **opts)))[..., :3]
    hh, ww = min(got.shape[0], ref.shape[0]), min(got.shape[1], ref.shape[1])
    assert abs(got.shape[0] - ref.shape[0]) <= 1 and abs(got.shape[1] - ref.shape[1]) <= 1
    s = line_scores(got[:hh, :ww].mean(-1) < INK, ref[:hh, :ww].mean(-1) < INK, 1.0)
    print(
        f"{case} {page or 'px'}: DXF rendered back, line F1 {s['line_f1']:.4f} "
        f"(P {s['line_precision']:.4f} R {s['line_recall']:.4f})"
    )
    assert s["line_f1"] >= 0.99
    # and it can fail: the SVG of other layers does not match
    if "hidden" in lines:
        other = decode_png(svg_to_png(d.svg_string(layers=["hidden"], **opts)))[..., :3]
        assert line_scores(got[:hh, :ww].mean(-1) < INK, other[:hh, :ww].mean(-1) < INK, 1.0)["line_f1"] < 0.8


def test_dxf_sheet_labels_are_single_stroke_polylines(tmp_path):
    from lineart.plot.sheet import sheet

    need_ezdxf()
    s = sheet(lineart.Renderer(DATA / "nut.ply"), "front,top,right,iso")
    s.to_dxf(tmp_path / "sheet.dxf")
    ezdxf = need_ezdxf()
    doc = ezdxf.readfile(tmp_path / "sheet.dxf")
    assert doc.header["$INSUNITS"] == 4  # a sheet is in millimetres
    labels = [e for e in doc.modelspace() if e.dxf.layer == "labels"]
    assert labels and {e.dxftype() for e in labels} == {"LWPOLYLINE"}
    assert len(labels) == len(s.paths("labels"))
    assert not doc.modelspace().query("TEXT MTEXT")
    box = np.concatenate([np.array(e.get_points("xy")) for e in doc.modelspace().query("LWPOLYLINE")])
    assert box.min() >= 0 and box[:, 0].max() <= s.page.width_mm and box[:, 1].max() <= s.page.height_mm


def test_dxf_is_deterministic_and_atomic(drawings, tmp_path):
    need_ezdxf()
    from lineart.output.dxf import to_dxf_text

    d = drawings["triceratops"]
    a = to_dxf_text(d, page="A4")
    assert a == to_dxf_text(d, page="A4")
    d.save(tmp_path / "t.dxf", page="A4")
    assert (tmp_path / "t.dxf").read_text() == a
    assert d.svg_string() and lineart.drawing.writer_formats() == ["dxf", "hpgl", "pdf", "png", "svg"]
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_dxf_without_ezdxf_names_the_extra(drawings, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ezdxf", None)
    with pytest.raises(lineart.OptionError, match=re.escape("pip install 'lineart[dxf]'")):
        drawings["nut"].to_dxf(tmp_path / "x.dxf")
    assert not (tmp_path / "x.dxf").exists()


def test_cli_render_writes_dxf(tmp_path):
    ezdxf = need_ezdxf()
    from lineart.cli import main

    out = tmp_path / "nut.dxf"
    assert main(["render", str(DATA / "nut.ply"), "-o", str(out), "--page", "A4", "--hidden", "-q"]) == 0
    doc = ezdxf.readfile(out)
    assert doc.header["$INSUNITS"] == 4 and doc.layers.get("hidden").dxf.linetype == "HIDDEN"


@pytest.mark.parametrize("fmt", ["dxf", "pdf"])
def test_same_bytes_in_every_process(fmt, tmp_path):
    """No hash-seed dependent order (ezdxf's CLASSES section), dates or random IDs."""
    import hashlib
    import subprocess

    need_ezdxf()
    if fmt == "pdf":
        try:
            import pikepdf  # noqa: F401
        except ImportError:
            if os.environ.get("CI") == "true":
                pytest.fail("pikepdf is not installed (CI installs the lineart[pdf] extra)")
            pytest.skip("pikepdf is not installed (pip install 'lineart[pdf]')")
    code = (
        f"import lineart; d = lineart.render({str(DATA / 'triceratops.off')!r}, size=(160, 120), view='front', "
        f"tones=3, hidden=True); d.save({str(tmp_path / 'out')!r} + '.' + {fmt!r}, format={fmt!r}); "
        f"print(open({str(tmp_path / 'out')!r} + '.' + {fmt!r}, 'rb').read().hex())"
    )
    digests = set()
    for seed in ("1", "4", "11"):
        run = subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            check=True,
            env={**os.environ, "PYTHONHASHSEED": seed},
        )
        digests.add(hashlib.sha256(bytes.fromhex(run.stdout.strip())).hexdigest())
    assert len(digests) == 1
