"""The raster size limit: a PNG whose pixels would not fit in memory is refused, with one clear
message, before anything is rendered or allocated; raster sizes are those resvg makes."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

import lineart
from lineart.cli import main
from lineart.core.units import Page
from lineart.output import raster
from lineart.output.raster import MAX_RASTER_BYTES, check_raster_size, decode_png, raster_size, svg_to_png, write_png

DATA = Path(__file__).parent / "data"


@pytest.fixture
def no_rasterizing(monkeypatch):
    """Any call into resvg fails the test: refusals must come before rasterizing."""

    def forbidden() -> None:
        raise AssertionError("resvg was called")

    monkeypatch.setattr(raster, "_resvg", forbidden)


def test_limit_is_one_gib_of_rgba():
    assert MAX_RASTER_BYTES == 2**30
    check_raster_size(16384, 16384)  # exactly 1 GiB of RGBA: allowed
    with pytest.raises(lineart.OptionError, match=r"PNG of 16384x16385 pixels needs 1\.1 GB"):
        check_raster_size(16384, 16385)


def test_cli_refuses_a_huge_png_before_loading_the_mesh(tmp_path, capsys, no_rasterizing):
    """The size is checked first: even a mesh that does not exist is not looked at."""
    out = tmp_path / "x.png"
    t = time.perf_counter()
    code = main(["render", str(tmp_path / "missing.ply"), "--size", "60000x60000", "-o", str(out)])
    assert time.perf_counter() - t < 1.0
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1
    assert err.startswith("lineart: error: PNG of 60000x60000 pixels needs 14.4 GB of memory")
    assert "1 GiB limit" in err and "--size" in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_cli_refuses_a_page_too_big_at_96_dpi(tmp_path, capsys, no_rasterizing):
    code = main(["render", str(DATA / "nut.ply"), "--page", "5000x5000mm", "-o", str(tmp_path / "x.png")])
    err = capsys.readouterr().err
    assert code == 2
    assert "PNG of 18898x18898 pixels (a page at 96 dpi) needs 1.4 GB" in err and "page or dpi" in err
    assert list(tmp_path.iterdir()) == []


def test_cli_refuses_a_camera_file_size_before_rasterizing(tmp_path, capsys):
    """A size from --camera is known only once the mesh is loaded: refused before resvg runs."""
    cam = lineart.make_camera(lineart.load(DATA / "nut.ply"), view="front", size=(40000, 30000))
    cam.save(tmp_path / "cam.json")
    code = main(
        ["render", str(DATA / "nut.ply"), "--camera", str(tmp_path / "cam.json"), "-o", str(tmp_path / "x.png")]
    )
    assert code == 2
    assert "PNG of 40000x30000 pixels needs 4.8 GB" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cam.json"]


def test_api_refuses_pixel_and_page_svgs(tmp_path, no_rasterizing):
    big = '<svg xmlns="http://www.w3.org/2000/svg" width="30000" height="30000" viewBox="0 0 30000 30000"/>'
    with pytest.raises(lineart.OptionError, match=r"30000x30000 pixels needs 3\.6 GB .* image size"):
        svg_to_png(big)
    page = '<svg xmlns="http://www.w3.org/2000/svg" width="210mm" height="297mm" viewBox="0 0 210 297"/>'
    with pytest.raises(lineart.OptionError, match=r"24803x35079 pixels \(a page at 3000 dpi\) needs 3\.5 GB"):
        svg_to_png(page, dpi=3000)
    with pytest.raises(lineart.OptionError, match="page or dpi"):
        write_png(page, tmp_path / "a4.png", dpi=3000)
    assert list(tmp_path.iterdir()) == []


def test_drawing_on_a_page_at_high_dpi_is_refused(tmp_path, no_rasterizing):
    drawing = lineart.render(DATA / "nut.ply", size=(64, 48))
    with pytest.raises(lineart.OptionError, match=r"\(a page at 2500 dpi\)"):
        write_png(drawing, tmp_path / "x.png", dpi=2500, page=Page.parse("A4"))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("dpi", [50.0, 96.0, 300.0])
def test_raster_size_is_what_resvg_makes(dpi):
    drawing = lineart.render(DATA / "nut.ply", size=(64, 48))
    for svg in (drawing.svg_string(), drawing.svg_string(page=Page.parse("A5", landscape=True))):
        w, h = raster_size(svg, dpi)
        assert decode_png(svg_to_png(svg, dpi=dpi)).shape[:2] == (h, w)
    assert raster_size(drawing.svg_string(), dpi) == (64, 48)


@pytest.mark.parametrize(
    "tag, size",
    [
        ('<svg width="2in" height="1in">', (192, 96)),
        ('<svg width="100pt" height="10pc">', (133, 160)),
        ('<svg viewBox="0 0 300 150">', (300, 150)),
        ('<svg width="600" viewBox="0 0 300 150">', (600, 300)),
        ('<svg width="100%" height="100%" viewBox="0,0,30,20">', (30, 20)),
        ("<svg>", (0, 0)),
    ],
)
def test_raster_size_units(tag, size):
    assert raster_size(tag.replace("<svg", '<svg xmlns="http://www.w3.org/2000/svg"') + "</svg>") == size


def test_png_within_the_limit_is_written(tmp_path):
    out = tmp_path / "nut.png"
    assert main(["render", str(DATA / "nut.ply"), "--size", "64x48", "-o", str(out), "-q"]) == 0
    assert decode_png(out.read_bytes()).shape == (48, 64, 4)
