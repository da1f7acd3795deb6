"""Multi-view sheets: several orthographic views of one mesh on one page, in millimetres.

:func:`sheet` draws the named views (``front top right iso`` ...) of a mesh with orthographic
cameras at one common drawing scale and lays them out as a technical drawing:

* **third-angle** projection (``projection="third"``, ASME): the top view above the front view,
  the right view to its right, the left view to its left, the bottom view below;
  **first-angle** (``"first"``, ISO): top below, right view to the left, left view to the
  right, bottom above. The back view goes to the far right, the iso view in a free corner.
* Views in one column share their x axis and views in one row their height axis (every view
  is centred on the bounding-box centre, so the projections line up exactly).
* ``scale``: ``"1:N"`` (world units taken as millimetres); without it the largest standard
  scale (1, 2 or 5 times a power of ten) that fits the printable area is used.
* Every view is labelled below it (``FRONT``, ``TOP`` ...) and the sheet gets a caption with
  the scale and the projection, written with a built-in single-stroke font, so the labels
  plot with a pen like any other line (layer ``labels``).

The result is a :class:`~lineart.drawing.Drawing` whose ``page`` is set (layers in page mm);
:func:`lineart.plot.prepare` makes it plot-ready and :meth:`Drawing.to_svg` writes it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from lineart.core.camera import NAMED_VIEWS, Camera, up_axis_rotation
from lineart.core.errors import OptionError
from lineart.core.paths import Paths

if TYPE_CHECKING:
    from lineart.drawing import Drawing

#: Grid cell (column, row; rows grow downward) of each view relative to the front view.
CELLS: dict[str, dict[str, tuple[int, int]]] = {
    "third": {"front": (0, 0), "top": (0, -1), "bottom": (0, 1), "right": (1, 0), "left": (-1, 0), "back": (2, 0)},
    "first": {"front": (0, 0), "top": (0, 1), "bottom": (0, -1), "right": (-1, 0), "left": (1, 0), "back": (2, 0)},
}
#: Where the iso view goes: the first free cell of these.
ISO_CELLS = ((1, -1), (1, 1), (-1, -1), (-1, 1), (2, -1), (2, 1))
#: Standard drawing scales are these mantissas times a power of ten (ISO 5455).
STANDARD_MANTISSAS = (1.0, 2.0, 5.0)

# ---------------------------------------------------------------- a single-stroke font
# Glyphs on a 4 x 6 grid (x right, y up, baseline at 0); each is a list of strokes.
_O: list[tuple[float, float]] = [(1, 0), (0, 1), (0, 5), (1, 6), (3, 6), (4, 5), (4, 1), (3, 0), (1, 0)]
_P: list[tuple[float, float]] = [(0, 0), (0, 6), (3, 6), (4, 5), (4, 4), (3, 3), (0, 3)]
GLYPHS: dict[str, list[list[tuple[float, float]]]] = {
    "A": [[(0, 0), (0, 4), (2, 6), (4, 4), (4, 0)], [(0, 3), (4, 3)]],
    "B": [[(0, 0), (0, 6), (3, 6), (4, 5), (4, 4), (3, 3), (0, 3)], [(3, 3), (4, 2), (4, 1), (3, 0), (0, 0)]],
    "C": [[(4, 5), (3, 6), (1, 6), (0, 5), (0, 1), (1, 0), (3, 0), (4, 1)]],
    "D": [[(0, 0), (0, 6), (2, 6), (4, 4), (4, 2), (2, 0), (0, 0)]],
    "E": [[(4, 6), (0, 6), (0, 0), (4, 0)], [(0, 3), (3, 3)]],
    "F": [[(4, 6), (0, 6), (0, 0)], [(0, 3), (3, 3)]],
    "G": [[(4, 5), (3, 6), (1, 6), (0, 5), (0, 1), (1, 0), (3, 0), (4, 1), (4, 3), (2, 3)]],
    "H": [[(0, 0), (0, 6)], [(4, 0), (4, 6)], [(0, 3), (4, 3)]],
    "I": [[(1, 6), (3, 6)], [(2, 6), (2, 0)], [(1, 0), (3, 0)]],
    "J": [[(4, 6), (4, 1), (3, 0), (1, 0), (0, 1)]],
    "K": [[(0, 0), (0, 6)], [(4, 6), (0, 2)], [(1, 3), (4, 0)]],
    "L": [[(0, 6), (0, 0), (4, 0)]],
    "M": [[(0, 0), (0, 6), (2, 3), (4, 6), (4, 0)]],
    "N": [[(0, 0), (0, 6), (4, 0), (4, 6)]],
    "O": [_O],
    "P": [_P],
    "Q": [_O, [(2, 2), (4, 0)]],
    "R": [_P, [(2, 3), (4, 0)]],
    "S": [[(4, 5), (3, 6), (1, 6), (0, 5), (0, 4), (1, 3), (3, 3), (4, 2), (4, 1), (3, 0), (1, 0), (0, 1)]],
    "T": [[(0, 6), (4, 6)], [(2, 6), (2, 0)]],
    "U": [[(0, 6), (0, 1), (1, 0), (3, 0), (4, 1), (4, 6)]],
    "V": [[(0, 6), (2, 0), (4, 6)]],
    "W": [[(0, 6), (1, 0), (2, 4), (3, 0), (4, 6)]],
    "X": [[(0, 0), (4, 6)], [(0, 6), (4, 0)]],
    "Y": [[(0, 6), (2, 3), (4, 6)], [(2, 3), (2, 0)]],
    "Z": [[(0, 6), (4, 6), (0, 0), (4, 0)]],
    "0": [_O, [(0, 1), (4, 5)]],
    "1": [[(1, 5), (2, 6), (2, 0)], [(1, 0), (3, 0)]],
    "2": [[(0, 5), (1, 6), (3, 6), (4, 5), (4, 4), (0, 0), (4, 0)]],
    "3": [[(0, 5), (1, 6), (3, 6), (4, 5), (4, 4), (3, 3), (2, 3)], [(3, 3), (4, 2), (4, 1), (3, 0), (1, 0), (0, 1)]],
    "4": [[(3, 0), (3, 6), (0, 2), (4, 2)]],
    "5": [[(4, 6), (0, 6), (0, 3), (3, 3), (4, 2), (4, 1), (3, 0), (1, 0), (0, 1)]],
    "6": [[(4, 5), (3, 6), (1, 6), (0, 5), (0, 1), (1, 0), (3, 0), (4, 1), (4, 2), (3, 3), (0, 3)]],
    "7": [[(0, 6), (4, 6), (1, 0)]],
    "8": [
        [
            (1, 3),
            (0, 4),
            (0, 5),
            (1, 6),
            (3, 6),
            (4, 5),
            (4, 4),
            (3, 3),
            (1, 3),
            (0, 2),
            (0, 1),
            (1, 0),
            (3, 0),
            (4, 1),
            (4, 2),
            (3, 3),
        ]
    ],
    "9": [[(0, 1), (1, 0), (3, 0), (4, 1), (4, 5), (3, 6), (1, 6), (0, 5), (0, 4), (1, 3), (4, 3)]],
    ":": [[(2, 1), (2, 1.6)], [(2, 4), (2, 4.6)]],
    ".": [[(2, 0), (2, 0.6)]],
    "-": [[(1, 3), (3, 3)]],
    "_": [[(0, 0), (4, 0)]],
    "/": [[(0, 0), (4, 6)]],
    "(": [[(3, 6), (2, 5), (2, 1), (3, 0)]],
    ")": [[(1, 6), (2, 5), (2, 1), (1, 0)]],
    "=": [[(0, 2), (4, 2)], [(0, 4), (4, 4)]],
    " ": [],
}
#: Horizontal advance of one character, in grid units (glyph width 4 plus spacing).
ADVANCE = 6.0


def text_paths(text: str, x_mm: float, y_mm: float, height_mm: float, anchor: str = "middle") -> Paths:
    """``text`` as single-stroke polylines in page mm (y down): cap height ``height_mm``,
    baseline at ``y_mm``, starting at (``anchor="start"``), centred on (``"middle"``) or ending
    at (``"end"``) ``x_mm``. Lower case is drawn as upper case; unknown characters as spaces."""
    u = height_mm / 6.0
    chars = text.upper()
    width = (len(chars) * ADVANCE - (ADVANCE - 4.0)) * u if chars else 0.0
    x0 = {"start": x_mm, "middle": x_mm - width / 2.0, "end": x_mm - width}[anchor]
    strokes = []
    for i, ch in enumerate(chars):
        for stroke in GLYPHS.get(ch, []):
            pts = np.asarray(stroke, dtype=np.float64)
            strokes.append(np.stack([x0 + (i * ADVANCE + pts[:, 0]) * u, y_mm - pts[:, 1] * u], axis=1))
    if not strokes:
        return Paths.empty()
    counts = np.array([len(s) for s in strokes])
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return Paths(np.concatenate(strokes), offsets, np.zeros(len(strokes), dtype=bool))


# ---------------------------------------------------------------- layout


def parse_views(views: str | list[str] | tuple[str, ...]) -> list[str]:
    """``"front,top,right,iso"`` (or a list) -> validated, de-duplicated view names."""
    items = views.split(",") if isinstance(views, str) else list(views)
    out: list[str] = []
    for v in items:
        key = str(v).strip().lower()
        if not key:
            continue
        if key not in NAMED_VIEWS:
            raise OptionError(f"unknown view {v!r} in the sheet: use {', '.join(NAMED_VIEWS)}")
        if key not in out:
            out.append(key)
    if not out:
        raise OptionError("the sheet needs at least one view")
    return out


def layout_cells(views: list[str], projection: str = "third") -> dict[str, tuple[int, int]]:
    """Grid cell (column, row) of every view for ``projection`` ``first`` or ``third``."""
    if projection not in CELLS:
        raise OptionError(f"projection must be 'first' or 'third', got {projection!r}")
    cells = {v: CELLS[projection][v] for v in views if v != "iso"}
    if "iso" in views:
        used = set(cells.values())
        cells["iso"] = next(c for c in ISO_CELLS if c not in used)
    return cells


def standard_scale(limit: float) -> float:
    """The largest standard scale (1, 2 or 5 x 10^k mm per world unit) not above ``limit``."""
    if not (limit > 0 and math.isfinite(limit)):
        raise OptionError("the views do not fit on the page")
    k = math.floor(math.log10(limit))
    best = 0.0
    for e in (k - 1, k, k + 1):
        for m in STANDARD_MANTISSAS:
            v = m * 10.0**e
            if v <= limit * (1 + 1e-12):
                best = max(best, v)
    return best


def _view_frame(name: str, up_axis: str) -> tuple[np.ndarray, np.ndarray]:
    rot = up_axis_rotation(up_axis)
    direction, up = (rot @ np.asarray(v, dtype=np.float64) for v in NAMED_VIEWS[name])
    return direction / np.linalg.norm(direction), up


def _extents(points: np.ndarray, centre: np.ndarray, direction: np.ndarray, up: np.ndarray) -> tuple[float, float]:
    """Half width and half height (world units) of ``points`` seen along ``-direction``,
    symmetric about ``centre`` (so that aligned views stay aligned)."""
    f = -direction
    r = np.cross(f, up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = points - centre
    return float(np.abs(d @ r).max()), float(np.abs(d @ u).max())


def sheet(
    source: Any,
    views: str | list[str] | tuple[str, ...] = ("front", "top", "right", "iso"),
    *,
    projection: str = "third",
    scale: str | float | None = None,
    page: Any = "A4",
    landscape: bool = False,
    margin_mm: float = 10.0,
    gap_mm: float = 12.0,
    labels: bool = True,
    label_mm: float = 3.5,
    px_per_mm: float = 10.0,
    up_axis: str | None = None,
    options: Any = None,
    tone_options: Any = None,
    **changes: Any,
) -> Drawing:
    """Lay several orthographic views of one mesh out on a page (see the module docstring).

    ``source``: a path, trimesh object, :class:`~lineart.mesh.Mesh` or a
    :class:`~lineart.api.Renderer` (reused). ``scale``: ``"1:N"``, ``"N:1"`` or mm per world
    unit (default: the largest standard scale that fits). ``gap_mm``: space between views;
    ``label_mm``: text height of the labels (0 or ``labels=False``: none); ``px_per_mm``: the
    views' image resolution (lines are exact at any; it sets the pixel tolerances of the
    pipeline). ``options`` / ``changes``: :class:`lineart.options.Options` of the lines
    (``crease_deg``, ``hidden`` ...); ``tone_options``: the tones and hatching
    (:func:`lineart.recipe.tone_options`, hatch spacing in mm). Returns a :class:`Drawing` in page mm
    with one layer per line type (all views together) plus ``labels``.
    """
    from lineart.core.units import Page
    from lineart.drawing import Drawing, Layer
    from lineart.options import DEFAULTS, Options
    from lineart.plot.layout import format_scale, hatch_at_scale, parse_scale
    from lineart.plot.layout import page_for as _page
    from lineart.renderer import Scene

    names = parse_views(views)
    cells = layout_cells(names, projection)
    pg = _page(page, landscape, margin_mm, "image")
    if not (gap_mm >= 0 and label_mm >= 0 and px_per_mm > 0):
        raise OptionError("gap and label size must be 0 or more mm, and px-per-mm positive")
    for key in ("camera", "view", "ortho", "size", "fov_deg", "eye"):
        if key in changes:
            raise OptionError(f"a sheet sets the cameras itself: {key!r} is not allowed")
    opts = Options.from_mapping(changes, base=options) if changes else (options or DEFAULTS)
    renderer = source if isinstance(source, Scene) else Scene(source, up_axis=up_axis)
    mesh = renderer.mesh
    pts = mesh.vertices[np.unique(mesh.faces)]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = (lo + hi) / 2.0
    radius = float(np.linalg.norm(pts - centre, axis=1).max()) or 1.0
    axis = up_axis or mesh.up_axis
    frames = {v: _view_frame(v, axis) for v in names}
    half = {v: _extents(pts, centre, *frames[v]) for v in names}
    label_h = label_mm * 2.2 if (labels and label_mm > 0) else 0.0  # text plus space above it
    caption_h = label_mm * 2.0 if (labels and label_mm > 0) else 0.0
    cols = sorted({c for c, _ in cells.values()})
    rows = sorted({r for _, r in cells.values()})
    col_w = {c: 2.0 * max(half[v][0] for v, (cc, _) in cells.items() if cc == c) for c in cols}
    row_h = {r: 2.0 * max(half[v][1] for v, (_, rr) in cells.items() if rr == r) for r in rows}
    avail_w = pg.width_mm - 2 * pg.margin_mm - gap_mm * (len(cols) - 1)
    avail_h = pg.height_mm - 2 * pg.margin_mm - gap_mm * (len(rows) - 1) - label_h * len(rows) - caption_h
    if avail_w <= 0 or avail_h <= 0:
        raise OptionError("the page is too small for the gaps and labels of this sheet")
    fit = min(avail_w / max(sum(col_w.values()), 1e-12), avail_h / max(sum(row_h.values()), 1e-12))
    mm_per_unit = parse_scale(scale) if scale is not None else standard_scale(fit)
    if mm_per_unit > fit * (1 + 1e-9):
        need_w = sum(col_w.values()) * mm_per_unit + gap_mm * (len(cols) - 1)
        need_h = sum(row_h.values()) * mm_per_unit + gap_mm * (len(rows) - 1) + label_h * len(rows) + caption_h
        raise OptionError(
            f"at {format_scale(mm_per_unit)} the sheet needs {need_w:.0f} x {need_h:.0f} mm but the page "
            f"has {pg.width_mm - 2 * pg.margin_mm:g} x {pg.height_mm - 2 * pg.margin_mm:g} mm; "
            f"{format_scale(standard_scale(fit))} fits"
        )
    # cell centres in page mm, the whole block centred in the printable area
    widths = [col_w[c] * mm_per_unit for c in cols]
    heights = [row_h[r] * mm_per_unit + label_h for r in rows]
    block_w = sum(widths) + gap_mm * (len(cols) - 1)
    block_h = sum(heights) + gap_mm * (len(rows) - 1) + caption_h
    x = pg.margin_mm + (pg.width_mm - 2 * pg.margin_mm - block_w) / 2.0
    cx: dict[int, float] = {}
    for c, w in zip(cols, widths):
        cx[c] = x + w / 2.0
        x += w + gap_mm
    y = pg.margin_mm + (pg.height_mm - 2 * pg.margin_mm - block_h) / 2.0
    cy: dict[int, float] = {}
    for r, h in zip(rows, heights):
        cy[r] = y + (h - label_h) / 2.0
        y += h + gap_mm
    spx = px_per_mm * mm_per_unit  # pixels per world unit
    pad = 4  # pixels of air around every view
    by_name: dict[str, list[Paths]] = {}
    kinds: dict[str, str] = {}
    styles: dict[str, dict[str, Any]] = {}
    view_info: dict[str, Any] = {}
    warnings: list[str] = []
    first_cam: Camera | None = None
    stats: dict[str, Any] = {"views": {}}
    for v in names:
        direction, up = frames[v]
        hw, hh = half[v]
        w_px = int(math.ceil(2 * hw * spx)) + 2 * pad
        h_px = int(math.ceil(2 * hh * spx)) + 2 * pad
        if max(w_px, h_px) > 1 << 16:
            raise OptionError(f"view {v} would be {w_px} x {h_px} pixels: lower px_per_mm")
        cam = Camera(
            eye=centre + direction * (3.0 * radius),
            target=centre,
            up=up,
            fov_deg=None,
            ortho_height=h_px / spx,
            width=w_px,
            height=h_px,
        )
        first_cam = first_cam or cam
        tones = hatch_at_scale({"tones": tone_options}, cam, 1.0 / px_per_mm)["tones"]
        d = renderer.draw(cam, opts, tone_options=tones)
        warnings.extend(f"{v}: {w}" for w in d.warnings)
        ox = cx[cells[v][0]] - (w_px / 2.0) / px_per_mm
        oy = cy[cells[v][1]] - (h_px / 2.0) / px_per_mm
        for layer in d.layers:
            if layer.kind not in ("lines", "hatch") or not isinstance(layer.paths, Paths):
                if len(layer):
                    warnings.append(f"{v}: layer {layer.name!r} ({layer.kind}) is left out of the sheet")
                continue
            p = layer.paths
            moved = Paths(p.vertices / px_per_mm + np.array([ox, oy]), p.offsets.copy(), p.closed.copy())
            by_name.setdefault(layer.name, []).append(moved)
            kinds.setdefault(layer.name, layer.kind)
            styles.setdefault(layer.name, dict(layer.style))
        view_info[v] = {
            "camera": cam.to_dict(),
            "cell": list(cells[v]),
            "origin_mm": [ox, oy],
            "mm_per_px": 1.0 / px_per_mm,
        }
        stats["views"][v] = d.stats
    layers = [
        Layer(name, Paths.concatenate(items), kind=kinds[name], style=styles[name])
        for name, items in by_name.items()
        if any(len(p) for p in items)
    ]
    if labels and label_mm > 0:
        texts = []
        for v in names:
            c, r = cells[v]
            baseline = cy[r] + row_h[r] * mm_per_unit / 2.0 + label_h * 0.5 + label_mm / 2.0
            texts.append(text_paths(v, cx[c], baseline, label_mm))
        caption = f"SCALE {format_scale(mm_per_unit)}   {projection.upper()} ANGLE PROJECTION"
        texts.append(
            text_paths(caption, pg.width_mm - pg.margin_mm, pg.height_mm - pg.margin_mm, label_mm * 0.8, anchor="end")
        )
        layers.append(
            Layer("labels", Paths.concatenate(texts), style={"stroke": "#000000", "width_px": 1.0, "width_mm": 0.25})
        )
    assert first_cam is not None
    settings = {
        "mesh": mesh.name,
        "sheet": {
            "views": names,
            "projection": projection,
            "scale": format_scale(mm_per_unit),
            "mm_per_unit": mm_per_unit,
            "cameras": view_info,
        },
        "page": {"width_mm": pg.width_mm, "height_mm": pg.height_mm, "margin_mm": pg.margin_mm, "fit": "sheet"},
        **opts.changed(("lines", "curves")),
    }
    return Drawing(
        camera=first_cam,
        layers=layers,
        settings=settings,
        stats=stats,
        warnings=warnings,
        page=Page(pg.width_mm, pg.height_mm, pg.margin_mm, "image"),
    )


__all__ = ["sheet", "text_paths", "layout_cells", "parse_views", "standard_scale", "CELLS", "GLYPHS"]
