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
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from lineart.core.atomic import atomic_write_text
from lineart.core.errors import OptionError
from lineart.core.ragged import offsets as make_offsets
from lineart.core.units import Page

if TYPE_CHECKING:
    from lineart.drawing import Drawing, Layer
    from lineart.fills.tones import Regions
    from lineart.style.apply import StyledLayer

INKSCAPE_NS = "http://www.inkscape.org/namespaces/inkscape"
LINEART_NS = "https://github.com/lineart/lineart/ns/1"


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


def _transform(drawing: Drawing, page: Page | None) -> tuple[float, float, float, float, float]:
    """(scale, tx, ty, doc_w, doc_h): document coordinates = scale * pixel + (tx, ty)."""
    if getattr(drawing, "page", None) is not None:  # already in mm on its page (plot, sheet)
        return 1.0, 0.0, 0.0, drawing.page.width_mm, drawing.page.height_mm
    if page is None:
        return 1.0, 0.0, 0.0, float(drawing.width), float(drawing.height)
    if page.fit == "content":
        allv = [layer.paths.vertices for layer in drawing.layers if len(layer.paths.vertices)]
        allv += [
            layer.regions.bounds
            for layer in drawing.layers
            if layer.kind == "regions" and layer.regions is not None and layer.regions.bounds is not None
        ]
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
    from lineart.style.defaults import DEFAULT_STYLES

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


@dataclass(frozen=True)
class Frame:
    """Where a drawing goes in its document: document coordinates = ``s * pixel + (tx, ty)``
    (mm in page mode, else pixels), the document size ``doc_w`` x ``doc_h``, the page (None in
    pixel mode), ``precision`` (decimals), the loaded ``style`` and its ``styled`` layers
    (:func:`lineart.style.apply.styled_layers`, None: the plain default strokes)."""

    s: float
    tx: float
    ty: float
    doc_w: float
    doc_h: float
    page: Page | None
    precision: int
    style: Any = None
    styled: dict[str, StyledLayer] | None = None

    @property
    def mm(self) -> bool:
        return self.page is not None

    def metadata(self, drawing: Drawing) -> dict[str, Any]:
        """The lineart metadata of the document (camera, settings, units, page transform)."""
        from lineart.core.version import __version__

        page = self.page
        info = {
            "version": __version__,
            "camera": drawing.camera.to_dict(),
            "settings": drawing.settings,
            "units": "mm" if self.mm else "px",
            "page": None
            if page is None
            else {
                "width_mm": page.width_mm,
                "height_mm": page.height_mm,
                "margin_mm": page.margin_mm,
                "fit": page.fit,
                "transform": [self.s, self.tx, self.ty],
            },
        }
        if self.styled is not None:
            info["style"] = self.style.to_dict()
        return info


def document_frame(
    drawing: Drawing,
    *,
    page: Page | str | None = None,
    landscape: bool = False,
    margin_mm: float = 10.0,
    fit: str = "image",
    precision: int | None = None,
    stroke_widths: dict[str, float] | None = None,
    style: Any = None,
) -> Frame:
    """The page, transform and styled layers of ``drawing`` for a document writer (options as
    for :func:`to_svg`); shared by the SVG, PDF and DXF writers so they draw the same thing."""
    pg: Page | None = (
        Page.parse(page, landscape=landscape, margin_mm=margin_mm, fit=fit) if isinstance(page, str) else page
    )
    if getattr(drawing, "page", None) is not None:
        if pg is not None and pg != drawing.page:
            raise OptionError("this drawing is already laid out on its page: write it without page=")
        pg = drawing.page
    if precision is None:
        precision = 3
    if not (0 <= int(precision) <= 9):
        raise OptionError(f"precision must be 0 to 9 decimals, got {precision}")
    precision = int(precision)
    s, tx, ty, doc_w, doc_h = _transform(drawing, pg)
    mm = pg is not None
    if style is None:
        style = getattr(drawing, "style", None)
    styled = None
    if style is not None and getattr(drawing, "page", None) is None:  # plot drawings come styled
        import lineart.style.apply as styles

        style = styles.load(style)
        styled = styles.styled_layers(drawing, style, mm_per_px=s if mm else None, mm=mm, widths=stroke_widths)
    return Frame(s, tx, ty, doc_w, doc_h, pg, precision, style, styled)


def to_svg(
    drawing: Drawing,
    *,
    page: Page | str | None = None,
    landscape: bool = False,
    margin_mm: float = 10.0,
    fit: str = "image",
    precision: int | None = None,
    stroke_widths: dict[str, float] | None = None,
    layers: list[str] | None = None,
    style: Any = None,
) -> str:
    """Serialize ``drawing`` as SVG text (see module docstring).

    ``stroke_widths``: per-layer width in the document unit (px, or mm in page mode).
    ``layers``: only these layers (default all). ``precision``: decimals (default 3).
    ``style``: a line style (:func:`lineart.styles.load`: preset name, ``.toml`` path, dict or
    Style; default ``drawing.style``); None writes the plain default strokes.
    """
    from xml.etree import ElementTree as ET

    import svgwrite

    fr = document_frame(
        drawing,
        page=page,
        landscape=landscape,
        margin_mm=margin_mm,
        fit=fit,
        precision=precision,
        stroke_widths=stroke_widths,
        style=style,
    )
    s, tx, ty, doc_w, doc_h, mm, precision, styled = (
        fr.s,
        fr.tx,
        fr.ty,
        fr.doc_w,
        fr.doc_h,
        fr.mm,
        fr.precision,
        fr.styled,
    )
    size = (f"{doc_w:g}mm", f"{doc_h:g}mm") if mm else (f"{doc_w:g}", f"{doc_h:g}")
    dwg = svgwrite.Drawing(size=size, profile="full", debug=False)
    dwg.attribs["viewBox"] = f"0 0 {doc_w:g} {doc_h:g}"
    dwg.attribs["xmlns:inkscape"] = INKSCAPE_NS
    meta = ET.Element("lineart:render", {"xmlns:lineart": LINEART_NS})
    meta.text = json.dumps(fr.metadata(drawing), sort_keys=True)
    dwg.set_metadata(meta)
    for layer in drawing.layers:
        if layers is not None and layer.name not in layers:
            continue
        if layer.kind == "regions":  # filled tone regions (lineart.tones), below the lines
            group = regions_group(dwg, layer, s, tx, ty, mm, precision)
            if group is not None:
                dwg.add(group)
            continue
        if styled is not None and layer.name in styled:
            dwg.add(styled_group(dwg, styled[layer.name], s, tx, ty, mm, precision))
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


def write_svg(drawing: Drawing, path: str | Path, **options: Any) -> None:
    """Write ``drawing`` as an SVG file, atomically; ``options`` as for :func:`to_svg`."""
    atomic_write_text(Path(path), to_svg(drawing, **options))


def styled_group(dwg: Any, sl: StyledLayer, s: float, tx: float, ty: float, mm: bool, precision: int) -> Any:
    """The Inkscape layer group of a styled layer (svgwrite), in document units: coordinates
    ``s * px + (tx, ty)``, widths ``s * px``. Plain strokes as ``<path fill="none">`` (width
    on the layer group when all are equal, else on sub-groups per width); the outlines of the
    varying-width strokes as filled ``<path>`` elements (``fill-rule="evenodd"``) in a group
    that carries the opacity (overlapping outlines do not darken each other)."""
    import shapely

    ls = sl.style
    g = dwg.g(id=f"layer-{sl.name}")
    g.attribs["inkscape:groupmode"] = "layer"
    g.attribs["inkscape:label"] = sl.name
    shift = np.array([tx, ty])
    polys = np.zeros(0, dtype=object) if sl.outline is None else np.asarray(sl.outline, dtype=object)
    if len(polys):
        # outlines of different strokes may overlap: group opacity composites them as one
        og = dwg.g()
        og.attribs.update({"fill": ls.color, "stroke": "none", "fill-rule": "evenodd"})
        if ls.opacity is not None and ls.opacity < 1.0:
            og.attribs["opacity"] = f"{ls.opacity:g}"
        rings, ring_poly = shapely.get_rings(polys, return_index=True)
        coords, ring_of = shapely.get_coordinates(rings, return_index=True)
        n_coords = np.bincount(ring_of, minlength=len(rings))
        keep = np.ones(len(coords), dtype=bool)
        keep[np.cumsum(n_coords) - 1] = False  # each ring's repeated last point
        d_rings = path_data(
            coords[keep] * s + shift, make_offsets(n_coords - 1), np.ones(len(rings), dtype=bool), precision
        )
        starts = np.flatnonzero(np.concatenate([[True], ring_poly[1:] != ring_poly[:-1]]))
        ends = np.concatenate([starts[1:], [len(rings)]])
        for a, b in zip(starts.tolist(), ends.tolist()):
            og.add(dwg.path(d="".join(d_rings[a:b])))
        g.add(og)
    if len(sl.strokes):
        attrs = {"fill": "none", "stroke": ls.color, "stroke-linecap": ls.cap, "stroke-linejoin": ls.join}
        if ls.join == "miter":
            attrs["stroke-miterlimit"] = f"{float(ls.miter_limit):g}"
        if ls.opacity is not None and ls.opacity < 1.0:
            attrs["stroke-opacity"] = f"{ls.opacity:g}"
        if sl.dash:
            attrs["stroke-dasharray"] = ",".join(_fmt(np.array(sl.dash) * s, precision).tolist())
            if sl.dash_offset:
                attrs["stroke-dashoffset"] = str(_fmt(np.array([sl.dash_offset * s]), precision)[0])
        p = sl.strokes
        verts = p.vertices * s + shift
        d = path_data(verts, p.offsets, p.closed, precision)
        wd = _fmt(sl.widths * s, max(precision, 3))
        uniq = sorted(set(wd.tolist()), key=float)
        if len(uniq) == 1 and not len(polys):
            attrs["stroke-width"] = uniq[0]
            for k, v in attrs.items():
                g.attribs[k] = v
            for x in d:
                g.add(dwg.path(d=x))
        else:
            sub = dwg.g()
            for k, v in attrs.items():
                sub.attribs[k] = v
            for u in uniq:
                gw = dwg.g()
                gw.attribs["stroke-width"] = u
                for i in np.flatnonzero(wd == u).tolist():
                    gw.add(dwg.path(d=d[i]))
                sub.add(gw)
            g.add(sub)
    return g


def regions_group(dwg: Any, layer: Layer, scale: float, tx: float, ty: float, mm: bool, precision: int) -> Any:
    """The Inkscape layer of a ``regions`` layer: ``<g id="layer-tones">`` holding one
    sub-layer per tone present (dark to light), each with one filled ``<path>`` per material
    (``fill-rule="evenodd"``, no stroke). Returns None when there is nothing to draw."""
    import shapely

    regs: Regions | None = layer.regions
    if regs is None or len(regs) == 0:
        return None
    g = dwg.g(id=f"layer-{layer.name}")
    g.attribs["inkscape:groupmode"] = "layer"
    g.attribs["inkscape:label"] = layer.name
    g.attribs["stroke"] = "none"
    for k, name in enumerate(regs.ramp.names):
        sel = np.flatnonzero(regs.tone == k)
        if len(sel) == 0:
            continue
        sub = dwg.g(id=f"layer-{layer.name}-{name}")
        sub.attribs["inkscape:groupmode"] = "layer"
        sub.attribs["inkscape:label"] = name
        for i in sel.tolist():
            rings = shapely.get_rings(shapely.get_parts(regs.geometry[i]))
            if len(rings) == 0:
                continue
            counts = shapely.get_num_coordinates(rings) - 1  # drop each ring's repeated end
            coords = shapely.get_coordinates(rings)
            keep = np.ones(len(coords), dtype=bool)
            keep[np.cumsum(counts + 1) - 1] = False
            verts = coords[keep]
            if mm:
                verts = verts * scale + np.array([tx, ty])
            offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
            d = " ".join(path_data(verts, offsets, np.ones(len(counts), dtype=bool), precision))
            p = dwg.path(d=d)
            p.attribs["fill"] = regs.fill[i]
            p.attribs["fill-rule"] = "evenodd"
            sub.add(p)
        g.add(sub)
    return g
