"""Stage 7: write a :class:`~lineart.drawing.Drawing` as a layered SVG (svgwrite).

* One Inkscape layer per non-empty layer: ``<g inkscape:groupmode="layer"
  inkscape:label="NAME" id="layer-NAME">`` with the stroke style on the group, and one
  ``<path fill="none">`` per polyline.
* Pixel mode (default): ``width``/``height`` of the image and ``viewBox="0 0 W H"`` in the
  image coordinates of ``CAMERA.md``; stroke widths in pixels.
* Page mode (``page="A4"`` ...): sizes and ``viewBox`` in millimetres; the image rectangle (or,
  with ``fit="content"``, the drawing's own bounds) is scaled uniformly and centred into the
  printable area (page minus ``margin_mm``); stroke widths in millimetres.
* The camera (``CAMERA.md`` JSON) and the render settings are embedded in ``<metadata>``.
* Coordinates are rounded to ``precision`` decimals; the output is deterministic.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import OptionError

if TYPE_CHECKING:
    from .drawing import Drawing

INKSCAPE_NS = "http://www.inkscape.org/namespaces/inkscape"
LINEART_NS = "https://github.com/lineart/lineart/ns/1"

#: Page sizes, portrait, millimetres.
PAGE_SIZES_MM: dict[str, tuple[float, float]] = {
    "A3": (297.0, 420.0),
    "A4": (210.0, 297.0),
    "A5": (148.0, 210.0),
    "LETTER": (215.9, 279.4),
    "LEGAL": (215.9, 355.6),
}


@dataclass(frozen=True)
class Page:
    """A page in millimetres: size (portrait unless ``landscape``), margin and fit mode."""

    width_mm: float
    height_mm: float
    margin_mm: float = 10.0
    fit: str = "image"

    @staticmethod
    def parse(spec: str, *, landscape: bool = False, margin_mm: float = 10.0, fit: str = "image") -> "Page":
        """``A4``, ``A3``, ``A5``, ``letter``, ``legal`` or ``WxHmm`` (e.g. ``200x150mm``)."""
        key = spec.strip().upper()
        if key in PAGE_SIZES_MM:
            w, h = PAGE_SIZES_MM[key]
        else:
            m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*[xX]\s*([0-9]*\.?[0-9]+)\s*(MM)?\s*", key)
            if not m:
                raise OptionError(f"unknown page {spec!r}: use A3, A4, A5, letter, legal or WxHmm")
            w, h = float(m.group(1)), float(m.group(2))
        if landscape and h > w:
            w, h = h, w
        if not (w > 0 and h > 0):
            raise OptionError(f"page size must be positive, got {spec!r}")
        if not (0 <= margin_mm < min(w, h) / 2):
            raise OptionError(f"margin {margin_mm} mm leaves no printable area on a {w:g}x{h:g} mm page")
        if fit not in ("image", "content"):
            raise OptionError(f"fit must be 'image' or 'content', got {fit!r}")
        return Page(w, h, float(margin_mm), fit)


def _fmt(values: np.ndarray, precision: int) -> np.ndarray:
    """Numbers -> shortest fixed-point strings with at most ``precision`` decimals (no -0)."""
    r = np.round(np.asarray(values, dtype=np.float64), precision) + 0.0
    r[r == 0] = 0.0
    s = np.char.mod(f"%.{precision}f", r)
    if precision > 0:
        s = np.char.rstrip(np.char.rstrip(s, "0"), ".")
    return s


def path_data(vertices: np.ndarray, offsets: np.ndarray, closed: np.ndarray, precision: int) -> list[str]:
    """SVG ``d`` strings for ragged polylines: ``M x,y x,y ...`` (``Z`` when closed)."""
    if len(vertices) == 0:
        return []
    xs = _fmt(vertices[:, 0], precision)
    ys = _fmt(vertices[:, 1], precision)
    pts = np.char.add(np.char.add(xs, ","), ys).tolist()
    out = []
    for i in range(len(offsets) - 1):
        a, b = int(offsets[i]), int(offsets[i + 1])
        d = "M" + " ".join(pts[a:b])
        if closed[i]:
            d += "Z"
        out.append(d)
    return out


def _transform(drawing: "Drawing", page: Page | None) -> tuple[float, float, float, float, float]:
    """(scale, tx, ty, doc_w, doc_h): document coordinates = scale * pixel + (tx, ty)."""
    if getattr(drawing, "page", None) is not None:  # already in mm on its page (plot, sheet)
        return 1.0, 0.0, 0.0, drawing.page.width_mm, drawing.page.height_mm
    if page is None:
        return 1.0, 0.0, 0.0, float(drawing.width), float(drawing.height)
    if page.fit == "content":
        allv = [layer.paths.vertices for layer in drawing.layers if len(layer.paths.vertices)]
        allv += [layer.regions.bounds for layer in drawing.layers
                 if layer.kind == "regions" and layer.regions is not None and layer.regions.bounds is not None]
        if allv:
            v = np.concatenate(allv)
            x0, y0 = v.min(axis=0)
            x1, y1 = v.max(axis=0)
        else:
            x0 = y0 = 0.0
            x1, y1 = float(drawing.width), float(drawing.height)
    else:
        x0 = y0 = 0.0
        x1, y1 = float(drawing.width), float(drawing.height)
    bw, bh = max(x1 - x0, 1e-9), max(y1 - y0, 1e-9)
    aw = page.width_mm - 2 * page.margin_mm
    ah = page.height_mm - 2 * page.margin_mm
    s = min(aw / bw, ah / bh)
    tx = page.margin_mm + (aw - s * bw) / 2 - s * x0
    ty = page.margin_mm + (ah - s * bh) / 2 - s * y0
    return s, tx, ty, page.width_mm, page.height_mm


def _style(name: str, layer_style: dict[str, Any], widths: dict[str, float] | None, mm: bool) -> dict[str, str]:
    from .drawing import DEFAULT_STYLES

    st = dict(DEFAULT_STYLES.get(name, DEFAULT_STYLES["crease"]))
    st.update(layer_style or {})
    unit_key = "width_mm" if mm else "width_px"
    width = float(st.get(unit_key, 1.0))
    if widths and name in widths:
        width = float(widths[name])
    attrs = {
        "fill": "none",
        "stroke": str(st.get("stroke", "#000000")),
        "stroke-width": f"{width:g}",
        "stroke-linecap": str(st.get("linecap", "round")),
        "stroke-linejoin": str(st.get("linejoin", "round")),
    }
    if "opacity" in st:
        attrs["stroke-opacity"] = f"{float(st['opacity']):g}"
    dash = st.get("dash_mm" if mm else "dash_px")
    if dash:
        attrs["stroke-dasharray"] = ",".join(f"{float(x):g}" for x in dash)
    return attrs


def to_svg(drawing: "Drawing", *, page: Page | str | None = None, landscape: bool = False,
           margin_mm: float = 10.0, fit: str = "image", precision: int | None = None,
           stroke_widths: dict[str, float] | None = None, layers: list[str] | None = None,
           style: Any = None) -> str:
    """Serialize ``drawing`` as SVG text (see module docstring).

    ``stroke_widths``: per-layer width in the document unit (px, or mm in page mode).
    ``layers``: only these layers (default all). ``precision``: decimals (default 3).
    ``style``: a line style (:func:`lineart.styles.load`: preset name, ``.toml`` path, dict or
    Style; default ``drawing.style``); None writes the plain default strokes.
    """
    import svgwrite
    from xml.etree import ElementTree as ET

    if isinstance(page, str):
        page = Page.parse(page, landscape=landscape, margin_mm=margin_mm, fit=fit)
    if getattr(drawing, "page", None) is not None:
        page = drawing.page
    if precision is None:
        precision = 3
    if not (0 <= int(precision) <= 9):
        raise OptionError(f"precision must be 0 to 9 decimals, got {precision}")
    precision = int(precision)
    s, tx, ty, doc_w, doc_h = _transform(drawing, page)
    mm = page is not None
    if style is None:
        style = getattr(drawing, "style", None)
    styled = None
    if style is not None and getattr(drawing, "page", None) is None:  # plot drawings come styled
        from . import styles

        style = styles.load(style)
        styled = styles.styled_layers(drawing, style, mm_per_px=s if mm else None, mm=mm, widths=stroke_widths)
    size = (f"{doc_w:g}mm", f"{doc_h:g}mm") if mm else (f"{doc_w:g}", f"{doc_h:g}")
    dwg = svgwrite.Drawing(size=size, profile="full", debug=False)
    dwg.attribs["viewBox"] = f"0 0 {doc_w:g} {doc_h:g}"
    dwg.attribs["xmlns:inkscape"] = INKSCAPE_NS
    meta = ET.Element("lineart:render", {"xmlns:lineart": LINEART_NS})
    from . import __version__

    info = {
        "version": __version__,
        "camera": drawing.camera.to_dict(),
        "settings": drawing.settings,
        "units": "mm" if mm else "px",
        "page": None if page is None else {
            "width_mm": page.width_mm, "height_mm": page.height_mm,
            "margin_mm": page.margin_mm, "fit": page.fit,
            "transform": [s, tx, ty],
        },
    }
    if styled is not None:
        info["style"] = style.to_dict()
    meta.text = json.dumps(info, sort_keys=True)
    dwg.set_metadata(meta)
    for layer in drawing.layers:
        if layers is not None and layer.name not in layers:
            continue
        if layer.kind == "regions":  # filled tone regions (lineart.tones), below the lines
            from .tones import svg_group

            group = svg_group(dwg, layer, s, tx, ty, mm, precision)
            if group is not None:
                dwg.add(group)
            continue
        if styled is not None and layer.name in styled:
            dwg.add(styles.svg_group(dwg, styled[layer.name], s, tx, ty, mm, precision))
            continue
        if len(layer.paths) == 0 or layer.kind not in ("lines", "hatch"):
            continue
        g = dwg.g(id=f"layer-{layer.name}")
        g.attribs["inkscape:groupmode"] = "layer"
        g.attribs["inkscape:label"] = layer.name
        for k, v in _style(layer.name, layer.style, stroke_widths, mm).items():
            g.attribs[k] = v
        p = layer.paths
        verts = p.vertices * s + np.array([tx, ty]) if mm else p.vertices
        for d in path_data(verts, p.offsets, p.closed, precision):
            g.add(dwg.path(d=d))
        dwg.add(g)
    return dwg.tostring()


def read_metadata(svg_text: str) -> dict[str, Any] | None:
    """The lineart metadata (camera, settings, units, page) embedded in an SVG, or None."""
    m = re.search(r"<lineart:render[^>]*>(.*?)</lineart:render>", svg_text, re.S)
    if not m:
        return None
    import html

    try:
        return json.loads(html.unescape(m.group(1)))
    except json.JSONDecodeError:
        return None
