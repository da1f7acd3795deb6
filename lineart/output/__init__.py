"""Output formats of a :class:`~lineart.drawing.Drawing`, one module each; importing this
package registers them with :func:`lineart.drawing.register_writer` (``Drawing.save`` picks one
by the file's suffix)."""

from lineart.drawing import Writer, register_writer
from lineart.output.raster import write_png
from lineart.output.svg import to_svg, write_svg
from lineart.output.vpype import write_hpgl

register_writer("svg", Writer(write_svg, to_svg, "layered SVG (Inkscape layers)"))
register_writer("png", Writer(write_png, None, "the SVG rasterized (resvg)"))
register_writer("hpgl", Writer(write_hpgl, None, "HPGL for pen plotters, through vpype (lineart[plotter])"))
