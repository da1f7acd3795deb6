"""Page layout of a drawing: page sizes, fixed drawing scales (``1:N``) and the transform from
image pixels to page millimetres (:func:`on_page`), and the hatching and tone options scaled to
a page."""

from __future__ import annotations

import math
import re
from dataclasses import replace
from typing import TYPE_CHECKING, Any, overload

import numpy as np

from lineart.core.errors import OptionError
from lineart.core.paths import Paths

if TYPE_CHECKING:
    from lineart.core.units import Page
    from lineart.drawing import Drawing, Layer


#: Layer kinds whose paths are polylines and are plotted.
PLOT_KINDS = ("lines", "hatch")


@overload
def parse_scale(scale: None) -> None: ...
@overload
def parse_scale(scale: str | float) -> float: ...
def parse_scale(scale: str | float | None) -> float | None:
    """A drawing scale ``1:N`` / ``N:1`` / ``A:B`` or a number -> millimetres per world unit
    (world units are taken as millimetres, so ``1:2`` is 0.5)."""
    if scale is None:
        return None
    if isinstance(scale, (int, float)):
        value = float(scale)
    else:
        m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*(?::\s*([0-9]*\.?[0-9]+))?\s*", str(scale))
        if not m:
            raise OptionError(f"scale must be like 1:10, 2:1 or a number, got {scale!r}")
        value = float(m.group(1)) / (float(m.group(2)) if m.group(2) else 1.0)
    if not (value > 0 and math.isfinite(value)):
        raise OptionError(f"scale must be positive, got {scale!r}")
    return value


def format_scale(mm_per_unit: float) -> str:
    """0.5 -> ``1:2``, 2 -> ``2:1``, 1 -> ``1:1``."""
    if mm_per_unit >= 1:
        return f"{mm_per_unit:g}:1"
    return f"1:{1.0 / mm_per_unit:.4g}"


def page_for(page: Page | str | None, landscape: bool, margin_mm: float, fit: str) -> Page:
    """The :class:`~lineart.core.units.Page` for a page name or ``WxHmm`` (a ``Page`` as it
    is), with the orientation, margin (mm) and fit (``image`` or ``content``)."""
    from lineart.core.units import Page

    if page is None:
        page = "A4"
    if isinstance(page, str):
        return Page.parse(page, landscape=landscape, margin_mm=margin_mm, fit=fit)
    return page


def page_transform(drawing: Drawing, page: Page, scale: float | None = None) -> tuple[float, float, float]:
    """``(s, tx, ty)``: page mm = s * pixel + (tx, ty). Without ``scale`` the image rectangle (or
    with ``page.fit == 'content'`` the drawing's bounds) is fitted into the printable area as
    :func:`lineart.output.svg.to_svg` does; with ``scale`` (mm per world unit) an orthographic drawing
    is drawn at that scale, centred in the printable area."""
    from lineart.output.svg import _transform

    if scale is None:
        s, tx, ty, _, _ = _transform(drawing, page)
        return s, tx, ty
    cam = drawing.camera
    if cam.ortho_height is None:
        raise OptionError("a drawing scale needs an orthographic view (--ortho, or an ortho camera)")
    s = float(scale) * cam.ortho_height / cam.height  # mm per pixel
    cx, cy = cam.width / 2.0, cam.height / 2.0
    if page.fit == "content":
        b = _bounds([layer.paths for layer in drawing.layers if isinstance(layer.paths, Paths)])
        if b is not None:
            cx, cy = (b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0
    return s, page.width_mm / 2.0 - s * cx, page.height_mm / 2.0 - s * cy


def hatch_at_scale(options: dict[str, Any], camera: Any, mm_per_px: float) -> dict[str, Any]:
    """Render options (``tones`` / ``hatch``) whose hatch spacing in mm is measured at
    ``mm_per_px`` on ``camera``'s image: their hatch page becomes a virtual page exactly the
    size of the image at that scale, with no margin."""
    from lineart.core.units import Page

    virtual = Page(camera.width * mm_per_px, camera.height * mm_per_px, 0.0, "image")
    out = dict(options)
    for key in ("tones", "hatch"):
        val: Any = out.get(key)
        spec = getattr(val, "hatch", None) if key == "tones" else val
        if spec is not None and getattr(spec, "unit", None) == "mm":
            spec = replace(spec, page=virtual)
            out[key] = replace(val, hatch=spec) if key == "tones" else spec
    return out


def scaled_tone_options(tone_opts: Any, camera: Any, scale: str | float | None) -> Any:
    """``tone_opts`` (:class:`lineart.fills.options.ToneOptions` or None) with hatch spacing in mm
    measured at the fixed drawing ``scale`` of an orthographic ``camera`` (unchanged without)."""
    mm_per_unit = parse_scale(scale)
    if tone_opts is None or mm_per_unit is None or camera.ortho_height is None:
        return tone_opts
    return hatch_at_scale({"tones": tone_opts}, camera, mm_per_unit * camera.ortho_height / camera.height)["tones"]


def _bounds(items: list[Paths]) -> tuple[float, float, float, float] | None:
    v = [p.vertices for p in items if len(p.vertices)]
    if not v:
        return None
    allv = np.concatenate(v)
    lo, hi = allv.min(axis=0), allv.max(axis=0)
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


def on_page(
    drawing: Drawing,
    page: Page | str | None = "A4",
    *,
    landscape: bool = False,
    margin_mm: float = 10.0,
    fit: str = "image",
    scale: str | float | None = None,
) -> Drawing:
    """The drawing laid out on a page: a new :class:`Drawing` whose polyline layers are in page
    millimetres (``drawing.page`` set); layers that are not polylines (fills) are left out with
    a warning. ``scale``: a fixed drawing scale (``1:N``) for orthographic views; an error if
    the drawing does not fit the printable area at that scale. A drawing already on a page is
    returned unchanged."""
    from lineart.drawing import Drawing

    if getattr(drawing, "page", None) is not None:
        return drawing
    pg = page_for(page, landscape, margin_mm, fit)
    mm_per_unit = parse_scale(scale)
    s, tx, ty = page_transform(drawing, pg, mm_per_unit)
    layers = []
    warnings = list(drawing.warnings)
    for layer in drawing.layers:
        if not isinstance(layer.paths, Paths) or layer.kind not in PLOT_KINDS:
            warnings.append(f"layer {layer.name!r} ({layer.kind}) is left out: a plotter draws polylines only")
            continue
        p = layer.paths
        layers.append(
            replace(
                layer,
                paths=Paths(p.vertices * s + np.array([tx, ty]), p.offsets.copy(), p.closed.copy(), p.attrs),
                style=_page_style(layer),
            )
        )
    if mm_per_unit is not None:
        b = _bounds([layer.paths for layer in layers])
        if b is not None:
            e = 1e-6
            if (
                b[0] < pg.margin_mm - e
                or b[1] < pg.margin_mm - e
                or b[2] > pg.width_mm - pg.margin_mm + e
                or b[3] > pg.height_mm - pg.margin_mm + e
            ):
                raise OptionError(
                    f"at {format_scale(mm_per_unit)} the drawing is {b[2] - b[0]:.1f} x {b[3] - b[1]:.1f} mm and "
                    f"does not fit the printable {pg.width_mm - 2 * pg.margin_mm:g} x "
                    f"{pg.height_mm - 2 * pg.margin_mm:g} mm of the page"
                )
    settings = dict(drawing.settings)
    settings["page"] = {
        "width_mm": pg.width_mm,
        "height_mm": pg.height_mm,
        "margin_mm": pg.margin_mm,
        "fit": pg.fit,
        "transform": [s, tx, ty],
    }
    if mm_per_unit is not None:
        settings["scale"] = format_scale(mm_per_unit)
    return Drawing(
        camera=drawing.camera, layers=layers, settings=settings, stats=dict(drawing.stats), warnings=warnings, page=pg
    )


def _page_style(layer: Layer) -> dict[str, Any]:
    """The layer's style with its defaults filled in (so it survives renaming to a pen)."""
    from lineart.style.defaults import DEFAULT_STYLES

    key = layer.name if layer.name in DEFAULT_STYLES else "crease"
    st = dict(DEFAULT_STYLES.get(key, {}))
    st.update(layer.style or {})
    return st


__all__ = [
    "on_page",
    "page_for",
    "page_transform",
    "parse_scale",
    "format_scale",
    "hatch_at_scale",
    "scaled_tone_options",
    "PLOT_KINDS",
]
