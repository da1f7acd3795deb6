"""vpype documents and HPGL (the ``lineart[plotter]`` extra): a drawing as a
:class:`vpype.Document` (CSS pixels, one vpype layer per polyline layer with its name, colour
and pen width, the page size set), and HPGL through vpype's own writer.

Only this module and :mod:`lineart.vpype_plugin` import vpype; the rest of lineart works
without it.
"""

from __future__ import annotations

import io
import re
from pathlib import Path
from typing import Any

import numpy as np

from lineart.core.errors import OptionError, OutputError
from lineart.core.paths import Paths


def _vpype() -> Any:
    try:
        import vpype
    except ImportError:  # pragma: no cover - depends on the environment
        raise OptionError("vpype is not installed: pip install 'lineart[plotter]'") from None
    return vpype


#: CSS pixels (vpype's unit) per millimetre.
PX_PER_MM = 96.0 / 25.4


def layer_ids(drawing: Any) -> list[int]:
    """The vpype layer id of every layer: its pen number when the layers are numbered pens
    (``1-silhouette``), else its position (1, 2, ...), as ``vpype read`` numbers the groups."""
    pens = drawing.settings.get("plot", {}).get("pen_layers", False)
    out = []
    for i, layer in enumerate(drawing.layers):
        m = re.match(r"(\d+)-", layer.name) if pens else None
        out.append(int(m.group(1)) if m else i + 1)
    return out


def to_document(drawing: Any) -> Any:
    """A :class:`vpype.Document` (CSS pixels) with one layer per polyline layer of ``drawing``,
    which must be laid out on its page in mm (``plot=True`` in :func:`lineart.make`, or
    :func:`lineart.plot.prepare.prepare`)."""
    vp = _vpype()
    from lineart.style.defaults import DEFAULT_STYLES

    if getattr(drawing, "page", None) is None:
        raise OptionError("a vpype document needs a drawing on a page: make it with plot=True")
    doc = vp.Document()
    for lid, layer in zip(layer_ids(drawing), drawing.layers):
        if not isinstance(layer.paths, Paths) or len(layer.paths) == 0:
            continue
        lc = vp.LineCollection()
        p = layer.paths
        z = (p.vertices[:, 0] + 1j * p.vertices[:, 1]) * PX_PER_MM
        for i in range(len(p)):
            a, b = int(p.offsets[i]), int(p.offsets[i + 1])
            line = z[a:b]
            if p.closed[i] and len(line) > 1:
                line = np.append(line, line[0])
            lc.append(line)
        doc.add(lc, lid)
        style = dict(DEFAULT_STYLES.get(layer.name, DEFAULT_STYLES["crease"]))
        style.update(layer.style or {})
        doc.layers[lid].set_property(vp.METADATA_FIELD_NAME, layer.name)
        doc.layers[lid].set_property(vp.METADATA_FIELD_COLOR, vp.Color(str(style.get("stroke", "#000000"))))
        doc.layers[lid].set_property(vp.METADATA_FIELD_PEN_WIDTH, float(style.get("width_mm", 0.25)) * PX_PER_MM)
    pg = drawing.page
    doc.page_size = (pg.width_mm * PX_PER_MM, pg.height_mm * PX_PER_MM)
    return doc


def _paper_name(width_mm: float, height_mm: float) -> str:
    from lineart.core.units import PAGE_SIZES_MM

    dims = sorted((round(width_mm, 1), round(height_mm, 1)))
    for name, (w, h) in PAGE_SIZES_MM.items():
        if sorted((round(w, 1), round(h, 1))) == dims:
            return name.lower()
    raise OptionError(f"HPGL needs a standard paper size (A3, A4, letter ...), not {width_mm:g}x{height_mm:g} mm")


def hpgl_string(
    drawing: Any,
    device: str = "hp7475a",
    *,
    paper: str | None = None,
    velocity: int | None = None,
    center: bool = False,
) -> tuple[str, list[str]]:
    """HPGL for a drawing on a page, written by vpype's HPGL writer for ``device`` (one of
    vpype's configured plotters, e.g. ``hp7475a``, ``hp7440a``, ``designmate``). ``paper``
    defaults to the drawing's page (``a4``, ``a3``, ``letter`` ...). Returns ``(text, notes)``:
    the notes are vpype's messages for the plotter and paper (e.g. "configure metric mode")."""
    vp = _vpype()
    if getattr(drawing, "page", None) is None:
        raise OptionError("HPGL needs a drawing on a page (lineart.plot.prepare)")
    pg = drawing.page
    paper = paper or _paper_name(pg.width_mm, pg.height_mm)
    plotter = vp.config_manager.get_plotter_config(device)
    if plotter is None:
        raise OptionError(f"vpype knows no plotter {device!r}")
    paper_cfg = plotter.paper_config(paper)
    if paper_cfg is None:
        names = ", ".join(p.name for p in plotter.paper_configs)
        raise OptionError(f"plotter {device!r} has no paper {paper!r} (it has: {names})")
    doc = to_document(drawing)
    out = io.StringIO()
    try:
        vp.write_hpgl(
            out,
            doc,
            page_size=paper,
            landscape=pg.width_mm > pg.height_mm,
            center=center,
            device=device,
            velocity=velocity,
            quiet=True,
        )
    except ValueError as exc:
        raise OptionError(f"HPGL: {exc}") from None
    notes = [s for s in (plotter.info, paper_cfg.info) if s]
    return out.getvalue(), notes


def write_hpgl(
    drawing: Any,
    path: str | Path,
    device: str = "hp7475a",
    paper: str | None = None,
    velocity: int | None = None,
    center: bool = False,
    **_svg_options: Any,
) -> list[str]:
    """Write :func:`hpgl_string` atomically; returns vpype's notes for the plotter (also added
    to ``drawing.warnings``). SVG write options (page, precision) do not apply and are ignored."""
    from lineart.core.atomic import atomic_write_text

    text, notes = hpgl_string(drawing, device, paper=paper, velocity=velocity, center=center)
    if not text:
        raise OutputError("nothing to plot: the drawing is empty")
    atomic_write_text(Path(path), text)
    drawing.warnings.extend(notes)
    return notes


__all__ = ["to_document", "layer_ids", "hpgl_string", "write_hpgl", "PX_PER_MM"]
