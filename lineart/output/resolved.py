"""The drawing as a document writer draws it: layers resolved to document geometry.

:func:`resolve` applies the same page, transform and line style as the SVG writer
(:func:`lineart.output.svg.document_frame`: ``styled_layers``, the page transform) and returns,
per layer in drawing order, plain numbers in *document units* (mm in page mode, else image
pixels; y down, origin at the top left, like the SVG's ``viewBox``):

* :class:`Strokes`: constant-width polylines with their pen (colour, opacity, width, cap, join,
  miter limit, dashes);
* :class:`Shapes`: filled polygons (outer rings counter-clockwise on screen-up axes, holes
  the other way, so a non-zero fill of all of them is their union and an even-odd fill of one
  shape is the shape) with a colour per shape: the outlines of varying-width strokes and the
  tone regions (one :class:`Shapes` per tone, dark to light).

The PDF and DXF writers draw from this, so their coordinates, layer order, colours and widths
are the SVG's.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from lineart.core.errors import OptionError
from lineart.core.paths import Paths
from lineart.core.ragged import offsets as make_offsets
from lineart.output.svg import Frame, _style, document_frame

if TYPE_CHECKING:  # pragma: no cover
    from lineart.drawing import Drawing


@dataclass(frozen=True)
class Strokes:
    """Polylines stroked with one pen, document units: ``paths`` (vertices ``s * px + (tx,
    ty)``), ``widths`` (n,) per path, ``color`` (``#rrggbb`` or a CSS name), ``opacity``
    0..1 (each path composited on its own, like SVG ``stroke-opacity``), ``cap``
    (butt/round/square), ``join`` (miter/round/bevel), ``miter_limit``, ``dash`` (on/off
    lengths, empty: solid) and ``dash_offset``."""

    paths: Paths
    widths: np.ndarray
    color: str
    opacity: float = 1.0
    cap: str = "round"
    join: str = "round"
    miter_limit: float = 4.0
    dash: tuple[float, ...] = ()
    dash_offset: float = 0.0


@dataclass(frozen=True)
class Shapes:
    """Filled polygons, document units: ring vertices ``xy`` (N, 2) without the repeated
    closing point, ``ring_offsets`` (R+1,) into ``xy``, ``shape_offsets`` (S+1,) into the
    rings, ``exterior`` (R,) bool (outer ring of a polygon: counter-clockwise with y up,
    i.e. negative shoelace area in these y-down coordinates; holes the other way), ``fills``
    (S,) colours and ``opacity`` of the set as a whole (overlaps do not darken)."""

    xy: np.ndarray
    ring_offsets: np.ndarray
    shape_offsets: np.ndarray
    exterior: np.ndarray
    fills: tuple[str, ...]
    opacity: float = 1.0

    def __len__(self) -> int:
        return len(self.shape_offsets) - 1

    @property
    def n_rings(self) -> int:
        return len(self.ring_offsets) - 1

    def rings(self, shape: int) -> list[np.ndarray]:
        """The rings of one shape as (k, 2) arrays (outer rings and holes)."""
        a, b = int(self.shape_offsets[shape]), int(self.shape_offsets[shape + 1])
        return [self.xy[self.ring_offsets[r] : self.ring_offsets[r + 1]] for r in range(a, b)]


@dataclass(frozen=True)
class ResolvedLayer:
    """One drawing layer resolved: ``name``, ``kind`` (``lines``, ``hatch``, ``regions``),
    ``strokes`` (one :class:`Strokes` per width in SVG drawing order), ``outlines`` (filled
    outlines of varying-width strokes, drawn below the strokes; None: none) and ``tones``
    (``regions`` layers: ``(tone name, Shapes)`` dark to light)."""

    name: str
    kind: str
    strokes: tuple[Strokes, ...] = ()
    outlines: Shapes | None = None
    tones: tuple[tuple[str, Shapes], ...] = ()

    @property
    def dashed(self) -> bool:
        return any(st.dash for st in self.strokes)


@dataclass(frozen=True)
class Resolved:
    """A drawing resolved for a document writer: its :class:`~lineart.output.svg.Frame`
    (page, transform, size in document units, precision) and the non-empty layers."""

    frame: Frame
    layers: tuple[ResolvedLayer, ...]

    @property
    def units(self) -> str:
        return "mm" if self.frame.mm else "px"


def resolve(drawing: Drawing, *, layers: list[str] | None = None, **frame_options: Any) -> Resolved:
    """Resolve ``drawing`` as :func:`lineart.output.svg.to_svg` draws it (``frame_options``:
    ``page``, ``landscape``, ``margin_mm``, ``fit``, ``precision``, ``stroke_widths``,
    ``style``, as there); ``layers``: only these (default all). Layers with nothing to draw
    are left out, as in the SVG."""
    fr = document_frame(drawing, **frame_options)
    s, shift = fr.s, np.array([fr.tx, fr.ty])
    out: list[ResolvedLayer] = []
    for layer in drawing.layers:
        if layers is not None and layer.name not in layers:
            continue
        if layer.kind == "regions":
            tones = _regions(layer.regions, s, shift)
            if tones:
                out.append(ResolvedLayer(layer.name, layer.kind, tones=tones))
            continue
        if fr.styled is not None and layer.name in fr.styled:
            out.append(_styled(fr.styled[layer.name], layer.kind, s, shift))
            continue
        if len(layer.paths) == 0 or layer.kind not in ("lines", "hatch"):
            continue
        attrs = _style(layer.name, layer.style, frame_options.get("stroke_widths"), fr.mm)
        p = layer.paths
        verts = p.vertices * s + shift if fr.mm else p.vertices
        dash = tuple(float(x) for x in attrs["stroke-dasharray"].split(",")) if "stroke-dasharray" in attrs else ()
        st = Strokes(
            Paths(np.asarray(verts, dtype=np.float64), p.offsets, p.closed),
            np.full(len(p), float(attrs["stroke-width"])),
            attrs["stroke"],
            opacity=float(attrs.get("stroke-opacity", 1.0)),
            cap=attrs["stroke-linecap"],
            join=attrs["stroke-linejoin"],
            dash=dash,
        )
        out.append(ResolvedLayer(layer.name, layer.kind, strokes=(st,)))
    return Resolved(fr, tuple(out))


def _styled(sl: Any, kind: str, s: float, shift: np.ndarray) -> ResolvedLayer:
    """A styled layer (:class:`lineart.style.apply.StyledLayer`) in document units; strokes
    grouped by width, ascending, as :func:`lineart.output.svg.styled_group` writes them."""
    ls = sl.style
    opacity = float(ls.opacity) if ls.opacity is not None else 1.0
    outlines = None
    if sl.outline is not None and len(sl.outline):
        polys = np.asarray(sl.outline, dtype=object)
        outlines = shapes_from(polys, s, shift, (ls.color,) * len(polys), opacity)
    strokes: list[Strokes] = []
    p = sl.strokes
    if len(p):
        widths = np.asarray(sl.widths, dtype=np.float64) * s
        dash = tuple(float(x) * s for x in sl.dash) if sl.dash else ()
        verts = p.vertices * s + shift
        for w in np.unique(widths):
            sel = np.flatnonzero(widths == w)
            strokes.append(
                Strokes(
                    _take(verts, p.offsets, p.closed, sel),
                    widths[sel],
                    ls.color,
                    opacity,
                    ls.cap,
                    ls.join,
                    float(ls.miter_limit),
                    dash,
                    float(sl.dash_offset) * s,
                )
            )
    return ResolvedLayer(sl.name, kind, strokes=tuple(strokes), outlines=outlines)


def _take(vertices: np.ndarray, offsets: np.ndarray, closed: np.ndarray, sel: np.ndarray) -> Paths:
    """The paths ``sel`` of a ragged array (in their order)."""
    counts = np.diff(offsets)[sel]
    idx = np.repeat(offsets[:-1][sel] - make_offsets(counts)[:-1], counts) + np.arange(int(counts.sum()))
    return Paths(np.asarray(vertices[idx], dtype=np.float64), make_offsets(counts), np.asarray(closed)[sel])


def _regions(regs: Any, s: float, shift: np.ndarray) -> tuple[tuple[str, Shapes], ...]:
    """Per tone present (dark to light): its regions as :class:`Shapes`, one shape per
    (material, tone) region with the region's fill."""
    if regs is None or len(regs) == 0:
        return ()
    out = []
    for k, name in enumerate(regs.ramp.names):
        sel = np.flatnonzero(regs.tone == k)
        if len(sel) == 0:
            continue
        sh = shapes_from(regs.geometry[sel], s, shift, tuple(regs.fill[i] for i in sel.tolist()), 1.0)
        if len(sh):
            out.append((name, sh))
    return tuple(out)


def shapes_from(geoms: np.ndarray, s: float, shift: np.ndarray, fills: tuple[str, ...], opacity: float) -> Shapes:
    """Shapely (Multi)Polygons (pixels) -> :class:`Shapes` in document units
    (``s * px + shift``), one shape per geometry; geometries without area are dropped."""
    import shapely

    geoms = np.asarray(geoms, dtype=object)
    parts, part_of = shapely.get_parts(geoms, return_index=True)
    rings, ring_part = shapely.get_rings(parts, return_index=True)
    n = shapely.get_num_coordinates(rings) - 1  # without the repeated closing point
    good = n >= 3
    rings, ring_part, n = rings[good], ring_part[good], n[good]
    first = np.ones(len(ring_part), dtype=bool)
    first[1:] = ring_part[1:] != ring_part[:-1]
    coords = shapely.get_coordinates(rings)
    keep = np.ones(len(coords), dtype=bool)
    keep[np.cumsum(n + 1) - 1] = False
    xy = coords[keep] * s + shift
    ro = make_offsets(n)
    # orient: outer rings negative shoelace area (counter-clockwise once y points up), holes positive
    x, y = xy[:, 0], xy[:, 1]
    ring_id = np.repeat(np.arange(len(n)), n)
    nxt = np.arange(len(xy)) + 1
    nxt[ro[1:] - 1] = ro[:-1]
    area = np.bincount(ring_id, weights=x * y[nxt] - x[nxt] * y, minlength=len(n)) if len(n) else np.zeros(0)
    flip = np.where(first, area > 0, area < 0)
    if flip.any():
        idx = np.arange(len(xy))
        f = flip[ring_id]
        idx[f] = (ro[:-1] + ro[1:] - 1)[ring_id[f]] - idx[f]
        xy = xy[idx]
    shape_of_ring = part_of[ring_part]
    present = np.unique(shape_of_ring)
    so = make_offsets(np.bincount(np.searchsorted(present, shape_of_ring), minlength=len(present)))
    return Shapes(
        np.asarray(xy, dtype=np.float64), ro, so, first, tuple(fills[i] for i in present.tolist()), float(opacity)
    )


# ------------------------------------------------------------------------------ colours

_CSS_COLORS = dict(
    tok.split(":")
    for tok in (
        "aliceblue:f0f8ff antiquewhite:faebd7 aqua:00ffff aquamarine:7fffd4 azure:f0ffff beige:f5f5dc "
        "bisque:ffe4c4 black:000000 blanchedalmond:ffebcd blue:0000ff blueviolet:8a2be2 brown:a52a2a "
        "burlywood:deb887 cadetblue:5f9ea0 chartreuse:7fff00 chocolate:d2691e coral:ff7f50 "
        "cornflowerblue:6495ed cornsilk:fff8dc crimson:dc143c cyan:00ffff darkblue:00008b darkcyan:008b8b "
        "darkgoldenrod:b8860b darkgray:a9a9a9 darkgreen:006400 darkgrey:a9a9a9 darkkhaki:bdb76b "
        "darkmagenta:8b008b darkolivegreen:556b2f darkorange:ff8c00 darkorchid:9932cc darkred:8b0000 "
        "darksalmon:e9967a darkseagreen:8fbc8f darkslateblue:483d8b darkslategray:2f4f4f "
        "darkslategrey:2f4f4f darkturquoise:00ced1 darkviolet:9400d3 deeppink:ff1493 deepskyblue:00bfff "
        "dimgray:696969 dimgrey:696969 dodgerblue:1e90ff firebrick:b22222 floralwhite:fffaf0 "
        "forestgreen:228b22 fuchsia:ff00ff gainsboro:dcdcdc ghostwhite:f8f8ff gold:ffd700 "
        "goldenrod:daa520 gray:808080 green:008000 greenyellow:adff2f grey:808080 honeydew:f0fff0 "
        "hotpink:ff69b4 indianred:cd5c5c indigo:4b0082 ivory:fffff0 khaki:f0e68c lavender:e6e6fa "
        "lavenderblush:fff0f5 lawngreen:7cfc00 lemonchiffon:fffacd lightblue:add8e6 lightcoral:f08080 "
        "lightcyan:e0ffff lightgoldenrodyellow:fafad2 lightgray:d3d3d3 lightgreen:90ee90 lightgrey:d3d3d3 "
        "lightpink:ffb6c1 lightsalmon:ffa07a lightseagreen:20b2aa lightskyblue:87cefa "
        "lightslategray:778899 lightslategrey:778899 lightsteelblue:b0c4de lightyellow:ffffe0 lime:00ff00 "
        "limegreen:32cd32 linen:faf0e6 magenta:ff00ff maroon:800000 mediumaquamarine:66cdaa "
        "mediumblue:0000cd mediumorchid:ba55d3 mediumpurple:9370db mediumseagreen:3cb371 "
        "mediumslateblue:7b68ee mediumspringgreen:00fa9a mediumturquoise:48d1cc mediumvioletred:c71585 "
        "midnightblue:191970 mintcream:f5fffa mistyrose:ffe4e1 moccasin:ffe4b5 navajowhite:ffdead "
        "navy:000080 oldlace:fdf5e6 olive:808000 olivedrab:6b8e23 orange:ffa500 orangered:ff4500 "
        "orchid:da70d6 palegoldenrod:eee8aa palegreen:98fb98 paleturquoise:afeeee palevioletred:db7093 "
        "papayawhip:ffefd5 peachpuff:ffdab9 peru:cd853f pink:ffc0cb plum:dda0dd powderblue:b0e0e6 "
        "purple:800080 rebeccapurple:663399 red:ff0000 rosybrown:bc8f8f royalblue:4169e1 "
        "saddlebrown:8b4513 salmon:fa8072 sandybrown:f4a460 seagreen:2e8b57 seashell:fff5ee sienna:a0522d "
        "silver:c0c0c0 skyblue:87ceeb slateblue:6a5acd slategray:708090 slategrey:708090 snow:fffafa "
        "springgreen:00ff7f steelblue:4682b4 tan:d2b48c teal:008080 thistle:d8bfd8 tomato:ff6347 "
        "turquoise:40e0d0 violet:ee82ee wheat:f5deb3 white:ffffff whitesmoke:f5f5f5 yellow:ffff00 "
        "yellowgreen:9acd32"
    ).split()
)


def rgb(color: str) -> tuple[int, int, int]:
    """A colour as the SVG writes it (``#rgb``, ``#rrggbb`` or a CSS colour name) -> (r, g, b)
    0..255. Raises :class:`~lineart.OptionError` for anything else."""
    c = str(color).strip().lower()
    c = "#" + _CSS_COLORS[c] if c in _CSS_COLORS else c
    if re.fullmatch(r"#[0-9a-f]{3}", c):
        c = "#" + "".join(ch * 2 for ch in c[1:])
    if not re.fullmatch(r"#[0-9a-f]{6}", c):
        raise OptionError(f"unknown colour {color!r}: use #rrggbb, #rgb or a CSS colour name")
    return int(c[1:3], 16), int(c[3:5], 16), int(c[5:7], 16)


__all__ = ["Strokes", "Shapes", "ResolvedLayer", "Resolved", "resolve", "shapes_from", "rgb"]
