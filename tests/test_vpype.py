"""vpype integration (the lineart[plotter] extra): vpype reads lineart's plot SVG with the right
layers, page and units; the ``vpype lineart`` command; HPGL through vpype's writer; pen-up
travel against ``vpype linesort`` on the same paths.

These need vpype: they skip, with the reason, without it, and fail when CI=true."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import lineart
import lineart.plot.prepare as plot

DATA = Path(__file__).parent / "data"
PX_PER_MM = 96 / 25.4


def need_vpype():
    try:
        import vpype
        import vpype_cli
    except ImportError:
        if os.environ.get("CI") == "true":
            pytest.fail("vpype is not installed (CI installs the lineart[plotter] extra)")
        pytest.skip("vpype is not installed (pip install 'lineart[plotter]')")
    return vpype, vpype_cli


@pytest.fixture(scope="module")
def nut_plot():
    d = lineart.render(DATA / "nut.ply", crease_deg=30, hidden=True, size=(700, 700))
    return d, plot.prepare(d, "A4")


def test_vpype_reads_lineart_svg(tmp_path, nut_plot):
    vp, _ = need_vpype()
    _, p = nut_plot
    path = tmp_path / "nut.svg"
    p.to_svg(path)
    doc = vp.read_multilayer_svg(str(path), quantization=0.1)
    assert sorted(doc.layers) == [1, 2, 3]
    names = [doc.layers[i].property(vp.METADATA_FIELD_NAME) for i in sorted(doc.layers)]
    assert names == p.layer_names == ["silhouette", "crease", "hidden"]
    assert doc.page_size == pytest.approx((210 * PX_PER_MM, 297 * PX_PER_MM))  # A4, in vpype's CSS pixels
    for lid, layer in zip(sorted(doc.layers), p.layers):
        lc = doc.layers[lid]
        assert len(lc) == len(layer.paths)  # every path one polyline
        ours = p.stats["plot"]["layers"][layer.name]
        assert lc.length() / PX_PER_MM == pytest.approx(ours["pen_down_mm"], rel=1e-4)
        assert lc.pen_up_length()[0] / PX_PER_MM == pytest.approx(ours["pen_up_mm"], rel=1e-4, abs=0.01)
        width = lc.property(vp.METADATA_FIELD_PEN_WIDTH)
        assert width / PX_PER_MM == pytest.approx(layer.style.get("width_mm"), rel=1e-6)


def test_vpype_numbers_pen_layers(tmp_path):
    vp, _ = need_vpype()
    d = lineart.render(DATA / "airplane.ply", crease_deg=30, hidden=True, size=(500, 500))
    p = plot.prepare(d, "A3", pens="silhouette=2,border=2,crease=5,hidden=7,intersection=5")
    assert p.layer_names == ["2-silhouette+border", "5-crease+intersection", "7-hidden"]
    path = tmp_path / "air.svg"
    p.to_svg(path)
    doc = vp.read_multilayer_svg(str(path), quantization=0.1)
    assert sorted(doc.layers) == [2, 5, 7]
    assert doc.layers[5].property(vp.METADATA_FIELD_NAME) == "5-crease+intersection"
    assert doc.page_size == pytest.approx((297 * PX_PER_MM, 420 * PX_PER_MM))


def test_to_document_matches_vpype_read(tmp_path, nut_plot):
    vp, _ = need_vpype()
    from lineart.output.vpype import to_document

    _, p = nut_plot
    doc = to_document(p)
    path = tmp_path / "nut.svg"
    p.to_svg(path)
    read = vp.read_multilayer_svg(str(path), quantization=0.1)
    assert sorted(doc.layers) == sorted(read.layers)
    for lid in doc.layers:
        assert doc.layers[lid].property(vp.METADATA_FIELD_NAME) == read.layers[lid].property(vp.METADATA_FIELD_NAME)
        assert len(doc.layers[lid]) == len(read.layers[lid])
        assert doc.layers[lid].length() == pytest.approx(read.layers[lid].length(), rel=1e-5)
    assert doc.page_size == pytest.approx(read.page_size)


def test_vpype_lineart_command():
    vp, vpype_cli = need_vpype()
    doc = vpype_cli.execute(f"lineart {DATA / 'nut.ply'} --view iso --crease 40 --hidden linemerge linesort")
    names = {lid: doc.layers[lid].property(vp.METADATA_FIELD_NAME) for lid in doc.layers}
    assert sorted(names.values()) == ["crease", "hidden", "silhouette"]
    assert doc.page_size == pytest.approx((210 * PX_PER_MM, 297 * PX_PER_MM))
    # options may also come before the mesh; pens number the layers
    doc2 = vpype_cli.execute(f"lineart --pens silhouette=3,crease=4 {DATA / 'nut.ply'} --crease 40")
    assert sorted(doc2.layers) == [3, 4]
    assert doc2.layers[3].property(vp.METADATA_FIELD_NAME) == "3-silhouette"
    # smooth contours and the terminator for organic shapes: far fewer strokes than the mesh outline
    blob = DATA / "blobby-shuffled.off"
    smooth = vpype_cli.execute(f"lineart {blob} --contours smooth --terminator --smooth-angle 35")
    mesh = vpype_cli.execute(f"lineart {blob}")
    names = {
        doc.layers[lid].property(vp.METADATA_FIELD_NAME): len(doc.layers[lid])
        for doc in (smooth, mesh)
        for lid in doc.layers
    }
    assert {"contour", "terminator", "silhouette"} <= set(names)
    assert names["contour"] * 5 < names["silhouette"]


def test_vpype_command_line(tmp_path):
    need_vpype()
    out = tmp_path / "out.svg"
    exe = Path(sys.executable).with_name("vpype")
    r = subprocess.run(
        [
            str(exe),
            "lineart",
            str(DATA / "pinion.off"),
            "--view",
            "iso",
            "--crease",
            "40",
            "linemerge",
            "linesort",
            "write",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert 'inkscape:label="silhouette"' in text and 'inkscape:label="crease"' in text


def test_hpgl_through_vpype(tmp_path, nut_plot):
    need_vpype()
    from lineart.output.vpype import hpgl_string

    _, p = nut_plot
    text, notes = hpgl_string(p, "hp7475a")
    assert text.startswith("IN;DF;") and "SP1;" in text and "SP3;" in text and "PD" in text
    assert any("Metric" in n for n in notes)
    out = tmp_path / "nut.hpgl"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "lineart.cli",
            "render",
            str(DATA / "nut.ply"),
            "-o",
            str(out),
            "--device",
            "hp7475a",
            "-q",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert out.read_text().startswith("IN;DF;")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "lineart.cli",
            "render",
            str(DATA / "nut.ply"),
            "-o",
            str(tmp_path / "x.hpgl"),
            "--page",
            "200x150mm",
            "-q",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "standard paper size" in r.stderr and not (tmp_path / "x.hpgl").exists()


@pytest.mark.parametrize("mesh", ["nut.ply", "regr01/regr01.obj", "diplodocus.off"])
def test_travel_at_least_as_good_as_vpype_linesort(mesh):
    _, vpype_cli = need_vpype()
    from lineart.output.vpype import to_document

    d = lineart.render(DATA / mesh, crease_deg=30, hidden=True, size=(700, 700))
    raw = plot.prepare(d, "A4", optimize=False, merge=False)  # the same paths, unordered
    ours = plot.prepare(d, "A4")
    sorted_doc = vpype_cli.execute("linesort", document=to_document(raw))
    for lid, layer in zip(sorted(sorted_doc.layers), ours.layers):
        theirs = sorted_doc.layers[lid].pen_up_length()[0] / PX_PER_MM
        mine = ours.stats["plot"]["layers"][layer.name]["pen_up_mm"]
        assert mine <= theirs * 1.001 + 1e-6, (layer.name, mine, theirs)
