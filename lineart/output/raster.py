"""SVG to pixels with resvg (resvg-py): PNG export and boolean masks of layers.

Optional extra: ``pip install 'lineart[preview]'`` (resvg-py, pillow).

* :func:`svg_to_png` / :func:`write_png`: a drawing as it looks (its own styles) on a white
  background, at the image size (pixel mode) or at ``dpi`` (page mode, mm).
* :func:`layer_mask`: the chosen Inkscape layers drawn in the *camera's* pixel frame
  (``CAMERA.md``) as a boolean image, strokes 1 px wide without dashes, or as filled regions;
  a page-mode SVG is mapped back to pixels with the transform in its metadata. This is what
  :mod:`lineart.compare` scores.
"""

from __future__ import annotations

import io
import math
import re
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any
from xml.etree import ElementTree as ET

import numpy as np

from lineart.core.errors import LineartError, OptionError

if TYPE_CHECKING:  # pragma: no cover
    from lineart.core.units import Page
    from lineart.drawing import Drawing

SVG_NS = "http://www.w3.org/2000/svg"
INKSCAPE_NS = "http://www.inkscape.org/namespaces/inkscape"
#: The visible line layers (hidden lines, tones and hatching are not lines a render shows).
LINE_LAYERS = ("silhouette", "border", "crease", "material", "intersection", "contour", "suggestive", "terminator")
#: A pixel is covered when the anti-aliased alpha exceeds this share.
ALPHA_THRESHOLD = 0.25

_SHAPES = {"path", "line", "polyline", "polygon", "rect", "circle", "ellipse"}
_PAINT_ATTRS = (
    "style",
    "class",
    "opacity",
    "fill",
    "fill-opacity",
    "fill-rule",
    "stroke",
    "stroke-width",
    "stroke-opacity",
    "stroke-dasharray",
    "stroke-dashoffset",
    "stroke-linecap",
    "stroke-linejoin",
    "stroke-miterlimit",
    "display",
    "visibility",
    "filter",
    "mask",
    "marker-start",
    "marker-mid",
    "marker-end",
    "vector-effect",
)


#: The largest raster lineart makes: its RGBA buffer (4 bytes a pixel) may take at most this
#: many bytes, 1 GiB, e.g. 16384 x 16384 pixels or an A4 page at 2400 dpi. resvg holds the
#: buffer and the PNG being encoded at once, and a decoded copy follows for masks, so a raster
#: past it would take several GB (30000 x 30000 took 7 GB) before any output is written.
MAX_RASTER_BYTES = 1 << 30

#: CSS units of an SVG's width and height, in inches (px are 1/96 in; resvg maps the document's
#: physical units to pixels at ``dpi``).
_UNIT_INCHES = {"in": 1.0, "cm": 1.0 / 2.54, "mm": 1.0 / 25.4, "pt": 1.0 / 72.0, "pc": 1.0 / 6.0}


class RasterError(LineartError):
    """The SVG cannot be rasterized (resvg-py missing, or not a valid SVG)."""


def check_raster_size(width: int, height: int, *, dpi: float | None = None) -> None:
    """Raise :class:`~lineart.OptionError` if a ``width`` x ``height`` pixel raster would need
    more than :data:`MAX_RASTER_BYTES` for its RGBA buffer; ``dpi``: the resolution a page was
    to be rasterized at (named in the message)."""
    need = 4 * int(width) * int(height)
    if need <= MAX_RASTER_BYTES:
        return
    at = f" (a page at {dpi:g} dpi)" if dpi is not None else ""
    fix = "a smaller page or dpi" if dpi is not None else "a smaller image size (--size)"
    raise OptionError(
        f"PNG of {int(width)}x{int(height)} pixels{at} needs {need / 1e9:.1f} GB of memory for its pixels "
        f"alone, over the {MAX_RASTER_BYTES / 2**30:g} GiB limit (lineart.output.raster.MAX_RASTER_BYTES): "
        f"use {fix}"
    )


def check_png_request(size: tuple[int, int] | None, page: Page | None = None, dpi: float = 96.0) -> None:
    """:func:`check_raster_size` for a PNG asked for by image ``size`` (pixels) or by ``page``
    (mm, rasterized at ``dpi``), before anything is rendered; nothing to check without either."""
    if page is not None:
        px = dpi / 25.4
        check_raster_size(math.floor(page.width_mm * px + 0.5), math.floor(page.height_mm * px + 0.5), dpi=dpi)
    elif size is not None:
        check_raster_size(*size)


def _svg_length(value: str | None, dpi: float) -> float | None:
    """An SVG root width/height in pixels at ``dpi`` (None: missing, a percentage or unreadable)."""
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*([a-z]*)\s*", value or "")
    if not m:
        return None
    number, unit = float(m.group(1)), m.group(2)
    if unit in ("", "px"):
        return number
    if unit in _UNIT_INCHES:
        return number * _UNIT_INCHES[unit] * dpi
    return None


def raster_size(svg_text: str, dpi: float = 96.0) -> tuple[int, int]:
    """``(width, height)`` in pixels of the raster :func:`svg_to_png` makes of ``svg_text``: the
    root's width and height (px, or physical units at ``dpi``), else its viewBox; read from the
    root tag alone. (0, 0) when the SVG gives neither."""
    w, h, _ = _raster_size(svg_text, dpi)
    return w, h


def _raster_size(svg_text: str, dpi: float) -> tuple[int, int, bool]:
    """:func:`raster_size` and whether the size is in physical units (a page: depends on dpi)."""
    m = re.search(r"<svg\b[^>]*>", svg_text[:65536])
    tag = m.group(0) if m else ""

    def attr(name: str) -> str | None:
        a = re.search(rf"\s{name}\s*=\s*[\"']([^\"']*)[\"']", tag)
        return a.group(1) if a else None

    w, h = _svg_length(attr("width"), dpi), _svg_length(attr("height"), dpi)
    physical = (w, h) != (_svg_length(attr("width"), 2 * dpi), _svg_length(attr("height"), 2 * dpi))
    box = [float(v) for v in re.split(r"[\s,]+", (attr("viewBox") or "").strip()) if v]
    if len(box) == 4:
        if w is None and h is None:
            w, h = box[2], box[3]
        elif w is None and h is not None and box[3] > 0:
            w = h * box[2] / box[3]
        elif h is None and w is not None and box[2] > 0:
            h = w * box[3] / box[2]
    return math.floor((w or 0.0) + 0.5), math.floor((h or 0.0) + 0.5), physical  # resvg rounds


def _resvg() -> Any:
    try:
        import resvg_py
    except ImportError:
        raise RasterError("rasterizing SVG needs resvg-py: pip install 'lineart[preview]'") from None
    return resvg_py


def _render(
    svg_text: str,
    *,
    width: int | None = None,
    height: int | None = None,
    dpi: float = 96.0,
    background: str | None = None,
    style_sheet: str | None = None,
) -> bytes:
    if width is not None and height is not None:
        check_raster_size(width, height)
    else:
        w, h, physical = _raster_size(svg_text, dpi)
        check_raster_size(w, h, dpi=dpi if physical else None)
    kwargs: dict[str, Any] = {"svg_string": svg_text, "dpi": float(dpi)}
    if width is not None:
        kwargs["width"] = int(width)
    if height is not None:
        kwargs["height"] = int(height)
    if background is not None:
        kwargs["background"] = background
    if style_sheet is not None:
        kwargs["style_sheet"] = style_sheet
    try:
        return bytes(_resvg().svg_to_bytes(**kwargs))
    except (ValueError, RuntimeError) as exc:
        raise RasterError(f"cannot rasterize the SVG: {exc}") from None


def decode_png(data: bytes) -> np.ndarray:
    """PNG bytes -> (H, W, 4) uint8 RGBA."""
    try:
        from PIL import Image
    except ImportError:
        raise RasterError("reading PNG needs pillow: pip install 'lineart[preview]'") from None

    with Image.open(io.BytesIO(data)) as img:
        return np.asarray(img.convert("RGBA"), dtype=np.uint8)


def png_bytes(image: np.ndarray) -> bytes:
    """(H, W) bool/uint8 or (H, W, 3|4) uint8 image -> PNG bytes (deterministic)."""
    try:
        from PIL import Image
    except ImportError:
        raise RasterError("writing PNG needs pillow: pip install 'lineart[preview]'") from None
    a = np.asarray(image)
    if a.dtype == bool:
        a = np.where(a, 0, 255).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(a.astype(np.uint8))).save(buf, format="PNG", optimize=False)
    return buf.getvalue()


def write_image(path: str | Path, image: np.ndarray) -> None:
    """Write an image array (see :func:`png_bytes`) as a PNG, atomically."""
    from lineart.core.atomic import atomic_write_bytes

    atomic_write_bytes(Path(path), png_bytes(image))


def svg_to_png(svg_text: str, *, dpi: float = 96.0, background: str | None = "white") -> bytes:
    """PNG bytes of an SVG as drawn: pixel-mode SVGs at their own size, mm-sized ones at ``dpi``."""
    if not dpi > 0:
        raise OptionError(f"dpi must be positive, got {dpi}")
    return _render(svg_text, dpi=dpi, background=background)


def write_png(
    drawing: Drawing | str, path: str | Path, *, dpi: float = 96.0, background: str | None = "white", **svg_options: Any
) -> None:
    """Rasterize a drawing (or SVG text) to a PNG file, atomically. ``svg_options`` as for
    :func:`lineart.svg.to_svg` (page, stroke widths, ...)."""
    from lineart.core.atomic import atomic_write_bytes

    text = drawing if isinstance(drawing, str) else drawing.svg_string(**svg_options)
    atomic_write_bytes(Path(path), svg_to_png(text, dpi=dpi, background=background))


# ------------------------------------------------------------------------------ layer masks


def _local(tag: Any) -> str:
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def _label(el: ET.Element) -> str | None:
    if _local(el.tag) == "g" and el.get(f"{{{INKSCAPE_NS}}}groupmode") == "layer":
        return el.get(f"{{{INKSCAPE_NS}}}label") or ""
    return None


def layer_labels(svg_text: str) -> list[tuple[str, str | None]]:
    """Every Inkscape layer of the SVG as ``(label, parent layer label or None)``, document order."""
    out: list[tuple[str, str | None]] = []

    def walk(el: ET.Element, parent: str | None) -> None:
        lab = _label(el)
        if lab is not None:
            out.append((lab, parent))
            parent = lab
        for child in el:
            walk(child, parent)

    walk(_parse(svg_text), None)
    return out


def _parse(svg_text: str) -> ET.Element:
    try:
        root = ET.fromstring(svg_text)
    except ET.ParseError as exc:
        raise RasterError(f"not a valid SVG: {exc}") from None
    if _local(root.tag) != "svg":
        raise RasterError("not an SVG document (the root element is not <svg>)")
    return root


def _prune(el: ET.Element, keep: frozenset[str], inside: bool) -> bool:
    """Keep only shapes inside layers labelled in ``keep`` (nested layers not in ``keep`` go)."""
    name = _local(el.tag)
    if name in ("defs", "clipPath"):
        return True
    lab = _label(el)
    if lab is not None:
        if lab in keep:
            inside = True
        elif inside:
            return False
    if name in ("svg", "g", "a", "switch") or lab is not None:
        for child in list(el):
            if not _prune(child, keep, inside):
                el.remove(child)
        return name == "svg" or len(el) > 0
    return inside and name in _SHAPES


def pixel_frame(svg_text: str, metadata: dict[str, Any] | None = None) -> tuple[float, float, float]:
    """``(s, tx, ty)``: document units = ``s * pixel + (tx, ty)``; (1, 0, 0) for a pixel-mode SVG,
    the page transform from lineart's metadata for a page-mode one (a plot's own layout, in
    ``settings.page``, comes first). Raises :class:`RasterError` for a mm-sized SVG whose layout
    is not recorded (a sheet of several views, or no lineart metadata)."""
    if metadata is None:
        from lineart.output.svg import read_metadata

        metadata = read_metadata(svg_text)
    meta = metadata or {}
    for page in (((meta.get("settings") or {}).get("page")), meta.get("page")):
        if isinstance(page, dict) and page.get("transform"):
            s, tx, ty = (float(v) for v in page["transform"])
            if meta.get("units") == "mm" and (s, tx, ty) == (1.0, 0.0, 0.0):
                continue  # the writer's identity: the layers were laid out in mm elsewhere
            return s, tx, ty
    mm = meta.get("units") == "mm" or re.search(r'<svg[^>]*\swidth="[0-9.]+mm"', svg_text) is not None
    if mm:
        raise RasterError(
            "this mm-sized SVG records no mapping from the camera's pixels to its page: "
            "compare a pixel-mode SVG of the same view"
        )
    return 1.0, 0.0, 0.0


def _in_frame(root: ET.Element, svg_text: str, width: int, height: int, metadata: dict[str, Any] | None) -> float:
    """Set the root's size and viewBox so the document shows the camera's pixel frame;
    returns ``s``, the document units per pixel."""
    s, tx, ty = pixel_frame(svg_text, metadata)
    root.set("width", str(int(width)))
    root.set("height", str(int(height)))
    root.set("viewBox", f"{tx:.9g} {ty:.9g} {s * width:.9g} {s * height:.9g}")
    root.set("preserveAspectRatio", "none")
    return s


def _tostring(root: ET.Element) -> str:
    ET.register_namespace("", SVG_NS)
    ET.register_namespace("inkscape", INKSCAPE_NS)
    return ET.tostring(root, encoding="unicode")


def render_in_frame(
    svg_text: str, width: int, height: int, *, metadata: dict[str, Any] | None = None, background: str | None = "white"
) -> np.ndarray:
    """(height, width, 4) uint8 RGBA: the SVG as drawn (its own styles) in the camera's pixel
    frame (a page-mode SVG is mapped back to pixels, see :func:`pixel_frame`)."""
    root = _parse(svg_text)
    _in_frame(root, svg_text, width, height, metadata)
    rgba = decode_png(_render(_tostring(root), width=width, height=height, background=background))
    if rgba.shape[:2] != (height, width):
        raise RasterError(f"resvg produced {rgba.shape[1]}x{rgba.shape[0]} pixels, expected {width}x{height}")
    return rgba


def layer_mask(
    svg_text: str,
    width: int,
    height: int,
    layers: Iterable[str] = LINE_LAYERS,
    *,
    fill: bool = False,
    metadata: dict[str, Any] | None = None,
) -> np.ndarray:
    """(height, width) bool: the SVG's layers ``layers`` (Inkscape labels; nested sub-layers of a
    chosen layer are included only if chosen too) rasterized in the camera's pixel frame.

    Lines (default): every shape stroked 1 px wide, black, no fill, no dashes, no markers;
    ``fill=True``: shapes filled (their own fill rule), no stroke. A pixel counts when the
    anti-aliased coverage exceeds :data:`ALPHA_THRESHOLD`.
    """
    root = _parse(svg_text)
    s = _in_frame(root, svg_text, width, height, metadata)
    _prune(root, frozenset(layers), inside=False)
    for el in root.iter():
        if _local(el.tag) in ("defs", "clipPath"):
            continue
        rule = el.get("fill-rule")
        for attr in _PAINT_ATTRS:
            el.attrib.pop(attr, None)
        if _local(el.tag) in _SHAPES:
            if fill:
                el.set("fill", "black")
                el.set("stroke", "none")
                if rule:
                    el.set("fill-rule", rule)
            else:
                el.set("fill", "none")
                el.set("stroke", "black")
                el.set("stroke-width", f"{s:.9g}")  # 1 px in document units
    text = _tostring(root)
    paint = (
        "fill: black !important; stroke: none !important;"
        if fill
        else ("fill: none !important; stroke: black !important; stroke-dasharray: none !important;")
    )
    sheet = ", ".join(sorted(_SHAPES)) + " { " + paint + " opacity: 1 !important; } g, svg { opacity: 1 !important; }"
    rgba = decode_png(_render(text, width=width, height=height, style_sheet=sheet))
    if rgba.shape[:2] != (height, width):
        raise RasterError(f"resvg produced {rgba.shape[1]}x{rgba.shape[0]} pixels, expected {width}x{height}")
    return rgba[..., 3] > ALPHA_THRESHOLD * 255.0


__all__ = [
    "MAX_RASTER_BYTES",
    "check_raster_size",
    "check_png_request",
    "raster_size",
    "svg_to_png",
    "write_png",
    "write_image",
    "png_bytes",
    "decode_png",
    "layer_mask",
    "render_in_frame",
    "layer_labels",
    "pixel_frame",
    "RasterError",
    "LINE_LAYERS",
]
