"""Make the gallery pictures of docs/outputs.md: a PDF page as poppler draws it, and a DXF as
ezdxf's drawing add-on draws it back (``pip install 'lineart[pdf,dxf,preview]'``, poppler-utils).

    python docs/make_output_pictures.py

* ``docs/output-pictures/pdf-page.png``: the triceratops on an A4 landscape PDF page, with tones,
  hatching, hidden lines and the ``sketch`` style, rasterized by ``pdftoppm`` at 100 dpi;
* ``docs/output-pictures/dxf-render.png``: a four-view sheet of the nut (hidden lines on the HIDDEN
  linetype, single-stroke labels) as DXF, drawn back by ``ezdxf.addons.drawing`` and resvg.
"""

from __future__ import annotations

import io
import subprocess
import tempfile
from pathlib import Path

import lineart
from lineart.output.raster import svg_to_png

HERE = Path(__file__).parent
DATA = HERE.parent / "tests" / "data"
OUT = HERE / "output-pictures"


def pdf_page() -> None:
    d = lineart.render(
        DATA / "triceratops.off",
        view="iso",
        up_axis="y",
        size=(1000, 700),
        hidden=True,
        tones=3,
        hatch=True,
        style="sketch",
    )
    with tempfile.TemporaryDirectory() as tmp:
        pdf = Path(tmp) / "page.pdf"
        d.to_pdf(pdf, page="A4", landscape=True)
        subprocess.run(["pdftoppm", "-r", "100", "-png", "-singlefile", str(pdf), str(Path(tmp) / "page")], check=True)
        (OUT / "pdf-page.png").write_bytes((Path(tmp) / "page.png").read_bytes())


def dxf_render() -> None:
    import ezdxf
    from ezdxf.addons.drawing import Frontend, RenderContext, config, layout, svg
    from ezdxf.math import BoundingBox2d

    from lineart.output.dxf import to_dxf_text
    from lineart.plot.sheet import sheet

    s = sheet(lineart.Renderer(DATA / "nut.ply"), "front,top,right,iso", hidden=True)
    doc = ezdxf.read(io.StringIO(to_dxf_text(s)))
    backend = svg.SVGBackend()
    cfg = config.Configuration(background_policy=config.BackgroundPolicy.WHITE)
    Frontend(RenderContext(doc), backend, config=cfg).draw_layout(doc.modelspace())
    w, h = s.page.width_mm, s.page.height_mm
    text = backend.get_string(
        layout.Page(w, h, layout.Units.mm, margins=layout.Margins.all(0)),
        settings=layout.Settings(fit_page=False, scale=1.0),
        render_box=BoundingBox2d([(0, 0), (w, h)]),
    )
    (OUT / "dxf-render.png").write_bytes(svg_to_png(text, dpi=100))


if __name__ == "__main__":
    OUT.mkdir(exist_ok=True)
    pdf_page()
    dxf_render()
