"""Output formats of a :class:`~lineart.drawing.Drawing`, one module each; importing this
package registers them with :func:`lineart.drawing.register_writer` (``Drawing.save`` picks one
by the file's suffix)."""

from pathlib import Path
from typing import Any

from lineart.drawing import Drawing, Writer, register_writer
from lineart.output.raster import write_png
from lineart.output.svg import to_svg, write_svg
from lineart.output.vpype import write_hpgl

register_writer("svg", Writer(write_svg, to_svg, "layered SVG (Inkscape layers)"))
register_writer("png", Writer(write_png, None, "the SVG rasterized (resvg)"))
register_writer("hpgl", Writer(write_hpgl, None, "HPGL for pen plotters, through vpype (lineart[plotter])"))


# PDF and DXF: their libraries (extras) are imported only when such a file is written


def _write_pdf(drawing: Drawing, path: str | Path, **options: Any) -> None:
    from lineart.output.pdf import write_pdf

    write_pdf(drawing, path, **options)


def _write_dxf(drawing: Drawing, path: str | Path, **options: Any) -> None:
    from lineart.output.dxf import write_dxf

    write_dxf(drawing, path, **options)


def _dxf_text(drawing: Drawing, **options: Any) -> str:
    from lineart.output.dxf import to_dxf_text

    return to_dxf_text(drawing, **options)


register_writer(
    "pdf", Writer(_write_pdf, None, "layered vector PDF, one optional content group per layer (lineart[pdf])")
)
register_writer("dxf", Writer(_write_dxf, _dxf_text, "DXF R2010, one CAD layer per layer (lineart[dxf])"))
