"""Line styles: per-layer stroke colour, width, opacity, dashes, caps and joins, and the
illustrator's controls — weight by depth and by line type, tapered ends, dashes as geometry,
sketchy strokes, and plotter passes or pen bands for varying widths.

A :class:`Style` is read from TOML (``tomllib``), a dict of the same shape, or a built-in
preset (:data:`PRESETS`: ``technical``, ``ink``, ``sketch``, ``plotter``)::

    name = "mine"
    seed = 1                    # sketchy noise; same seed, same drawing
    dash_geometry = false       # cut dashes into real pieces (default: only in plot mode)
    plot_width = "passes"       # plotters: varying width as parallel "passes" or pen "bands"
    pen_width = "0.3mm"         # the pen of the passes
    pens = ["0.25mm", "0.5mm"]  # the pens of the bands

    [default]                   # every line layer (and hatch layers named in [layers])
    color = "#000000"
    width = "1.2px"             # lengths: "px" (image pixels), "mm", "cm", "in", "pt"; bare numbers are px
    opacity = 1.0
    dash = ["4px", "3px"]       # drawn, skipped, ...; [] solid
    dash_offset = "0px"
    cap = "round"               # butt | round | square
    join = "round"              # miter | round | bevel
    miter_limit = 4.0
    outer_width = "2.4px"       # lines on the outline, with background beyond them
    depth_scale = [1.0, 0.5]    # width factor at depth_near and depth_far
    depth_near = "auto"         # camera depth, world units ("auto": nearest line of the drawing)
    depth_far = "auto"
    taper = "10px"              # tapered ends: over this length from each open end ...
    taper_width = "0px"         # ... down to this width
    taper_ends = "free"         # "free": only ends touching no other line; "all"
    sketch = 0                  # sketchy: strokes per chain (0: off; 2-3 typical)
    sketch_amplitude = "1px"    # sideways wander
    sketch_overshoot = "4px"    # past each end
    sketch_wavelength = "80px"

    [layers.silhouette]         # one table per layer name (or fnmatch pattern: "hatch-*")
    width = "2px"

Units: ``px`` are image pixels of the drawing's camera; on a page they scale with the drawing,
while ``mm`` are paper millimetres (in pixel mode, CSS's 96 per inch). Widths that vary along
a stroke (depth, taper, outer silhouettes) are written as filled outline polygons
(:func:`lineart.brush.outline`); strokes of constant width stay plain stroked paths. Without a
style nothing here runs and the SVG is exactly the unstyled one.

Plot mode (:func:`for_plot`) turns a styled drawing into plain polylines only: dashes cut,
sketchy strokes as separate paths, varying widths as parallel passes of one pen or as layers
per pen width (``NAME-0.5mm``); ``--plot`` uses :func:`preset` ``("plotter")``.
"""

from __future__ import annotations

import fnmatch
import math
import re
import zlib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import lineart.style.brush as brush
from lineart.core.paths import Paths
from lineart.core.errors import OptionError

if TYPE_CHECKING:  # pragma: no cover
    from lineart.drawing import Drawing, Layer

#: Millimetres per unit of the absolute length units.
_MM_PER = {"mm": 1.0, "cm": 10.0, "in": 25.4, "pt": 25.4 / 72.0}
#: Millimetres per pixel in pixel-mode SVG (CSS: 96 px per inch).
CSS_MM_PER_PX = 25.4 / 96.0
CAPS = ("butt", "round", "square")
JOINS = ("miter", "round", "bevel")
PLOT_WIDTHS = ("passes", "bands")


@dataclass(frozen=True)
class Length:
    """A length: ``value`` in ``unit`` ``"px"`` (image pixels) or ``"mm"`` (paper)."""

    value: float
    unit: str = "px"

    @staticmethod
    def parse(value: Any, what: str = "length") -> "Length":
        """``1.5``, ``"1.5px"``, ``"0.3mm"``, ``"0.1in"``, ``"2pt"``, ``"0.05cm"`` (>= 0)."""
        if isinstance(value, Length):
            return value
        if isinstance(value, bool):
            raise OptionError(f"{what} must be a length such as '1.5px' or '0.3mm', got {value!r}")
        if isinstance(value, (int, float)):
            v, unit = float(value), "px"
        else:
            m = re.fullmatch(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(px|mm|cm|in|pt)?\s*", str(value))
            if not m:
                raise OptionError(f"{what} must be a length such as '1.5px' or '0.3mm', got {value!r}")
            v, unit = float(m.group(1)), m.group(2) or "px"
            if unit != "px":
                v, unit = v * _MM_PER[unit], "mm"
        if not (math.isfinite(v) and v >= 0):
            raise OptionError(f"{what} must be 0 or more, got {value!r}")
        return Length(v, unit)

    def px(self, mm_per_px: float) -> float:
        """The length in image pixels, with ``mm_per_px`` paper millimetres per pixel."""
        return self.value if self.unit == "px" else self.value / mm_per_px

    def __str__(self) -> str:
        return f"{self.value:g}{self.unit}"


#: Keys of a layer table and their parsers (None value: inherit).
def _color(v: Any, what: str) -> str:
    s = str(v).strip()
    if not re.fullmatch(r"#(?:[0-9a-fA-F]{3}|[0-9a-fA-F]{6})|[a-zA-Z]+", s):
        raise OptionError(f"{what} must be a colour such as '#1a1a1a' or 'black', got {v!r}")
    return s


def _unit_float(v: Any, what: str, lo: float = 0.0, hi: float = 1.0, lo_open: bool = True) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise OptionError(f"{what} must be a number, got {v!r}") from None
    if isinstance(v, bool) or not (math.isfinite(x) and (x > lo if lo_open else x >= lo) and x <= hi):
        raise OptionError(f"{what} must be in {'(' if lo_open else '['}{lo:g}, {hi:g}], got {v!r}")
    return x


def _choice(options: tuple[str, ...]):
    def parse(v: Any, what: str) -> str:
        s = str(v).strip().lower()
        if s not in options:
            raise OptionError(f"{what} must be one of {', '.join(options)}, got {v!r}")
        return s
    return parse


def _lengths(v: Any, what: str) -> tuple[Length, ...]:
    if isinstance(v, str):
        v = [x for x in re.split(r"[\s,]+", v.strip()) if x]
    if not isinstance(v, (list, tuple)):
        raise OptionError(f"{what} must be a list of lengths such as ['4px', '3px'], got {v!r}")
    out = tuple(Length.parse(x, what) for x in v)
    if out and sum(x.value for x in out) <= 0:
        raise OptionError(f"{what} must not be all zero")
    return out


def _pair(v: Any, what: str) -> tuple[float, float]:
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        v = [1.0, v]
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        raise OptionError(f"{what} must be [near, far] width factors, got {v!r}")
    return (_unit_float(v[0], what, 0.0, 1e3, lo_open=False), _unit_float(v[1], what, 0.0, 1e3, lo_open=False))


def _depth(v: Any, what: str) -> float | str:
    if isinstance(v, str) and v.strip().lower() == "auto":
        return "auto"
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise OptionError(f"{what} must be 'auto' or a camera depth in world units, got {v!r}") from None
    if isinstance(v, bool) or not math.isfinite(x):
        raise OptionError(f"{what} must be 'auto' or a camera depth in world units, got {v!r}")
    return x


def _count(v: Any, what: str) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or int(v) != v or not 0 <= int(v) <= 5:
        raise OptionError(f"{what} must be a whole number from 0 to 5, got {v!r}")
    return int(v)


def _positive(v: Any, what: str) -> float:
    return _unit_float(v, what, 0.0, 1e6)


@dataclass(frozen=True)
class LayerStyle:
    """How one layer is drawn. Every field may be None (unset: inherited from ``[default]``,
    then from the built-in layer defaults); :meth:`Style.layer_style` returns them filled in.
    Lengths are :class:`Length`; ``depth_near``/``depth_far`` are camera depths in world units
    or ``"auto"`` (the drawing's nearest and farthest line); ``depth_scale`` the width factors
    there."""

    color: str | None = None
    width: Length | None = None
    opacity: float | None = None
    dash: tuple[Length, ...] | None = None
    dash_offset: Length | None = None
    cap: str | None = None
    join: str | None = None
    miter_limit: float | None = None
    outer_width: Length | None = None
    depth_scale: tuple[float, float] | None = None
    depth_near: float | str | None = None
    depth_far: float | str | None = None
    taper: Length | None = None
    taper_width: Length | None = None
    taper_ends: str | None = None
    sketch: int | None = None
    sketch_amplitude: Length | None = None
    sketch_overshoot: Length | None = None
    sketch_wavelength: Length | None = None

    @staticmethod
    def from_dict(d: dict[str, Any], where: str = "layer") -> "LayerStyle":
        if not isinstance(d, dict):
            raise OptionError(f"style [{where}] must be a table of settings, got {d!r}")
        kw: dict[str, Any] = {}
        for key, value in d.items():
            parse = _LAYER_KEYS.get(key)
            if parse is None:
                raise OptionError(f"unknown style setting {key!r} in [{where}] (known: {', '.join(_LAYER_KEYS)})")
            kw[key] = parse(value, f"{where}.{key}")
        return LayerStyle(**kw)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if v is None:
                continue
            if isinstance(v, Length):
                v = str(v)
            elif isinstance(v, tuple) and v and isinstance(v[0], Length):
                v = [str(x) for x in v]
            elif isinstance(v, tuple):
                v = list(v)
            out[f.name] = v
        return out

    def over(self, base: "LayerStyle") -> "LayerStyle":
        """This style's set fields over ``base``."""
        return replace(base, **{f.name: getattr(self, f.name) for f in fields(self) if getattr(self, f.name) is not None})


_LAYER_KEYS: dict[str, Any] = {
    "color": _color,
    "width": Length.parse,
    "opacity": _unit_float,
    "dash": _lengths,
    "dash_offset": Length.parse,
    "cap": _choice(CAPS),
    "join": _choice(JOINS),
    "miter_limit": lambda v, w: _unit_float(v, w, 1.0, 1e3, lo_open=False),
    "outer_width": Length.parse,
    "depth_scale": _pair,
    "depth_near": _depth,
    "depth_far": _depth,
    "taper": Length.parse,
    "taper_width": Length.parse,
    "taper_ends": _choice(("free", "all")),
    "sketch": _count,
    "sketch_amplitude": Length.parse,
    "sketch_overshoot": Length.parse,
    "sketch_wavelength": lambda v, w: _nonzero(Length.parse(v, w), w),
}


def _nonzero(x: Length, what: str) -> Length:
    if x.value <= 0:
        raise OptionError(f"{what} must be more than 0")
    return x


#: Fallback for every setting no table sets.
BASE = LayerStyle(color="#000000", width=Length(1.0), opacity=1.0, dash=(), dash_offset=Length(0.0),
                  cap="round", join="round", miter_limit=4.0, outer_width=None, depth_scale=(1.0, 1.0),
                  depth_near="auto", depth_far="auto", taper=Length(0.0), taper_width=Length(0.0), taper_ends="free", sketch=0,
                  sketch_amplitude=Length(1.0), sketch_overshoot=Length(4.0), sketch_wavelength=Length(80.0))


@dataclass(frozen=True)
class Style:
    """A line style: ``default`` (every line layer), ``layers`` (``(name or fnmatch pattern,
    LayerStyle)`` pairs, first match wins), and drawing-wide settings: ``seed`` (sketchy noise),
    ``dash_geometry`` (None: cut dashes only in plot mode), ``plot_width`` (``passes`` or
    ``bands``), ``pen_width`` and ``pass_spacing`` (None: the pen width) for passes, ``pens``
    for bands, ``tolerance`` (largest distance of polygonal arcs from circles)."""

    name: str = "custom"
    default: LayerStyle = LayerStyle()
    layers: tuple[tuple[str, LayerStyle], ...] = ()
    seed: int = 0
    dash_geometry: bool | None = None
    plot_width: str = "passes"
    pen_width: Length = Length(0.3, "mm")
    pass_spacing: Length | None = None
    pens: tuple[Length, ...] = (Length(0.25, "mm"), Length(0.35, "mm"), Length(0.5, "mm"), Length(0.7, "mm"))
    tolerance: Length = Length(0.02)

    # ------------------------------------------------------------------ reading

    @staticmethod
    def from_dict(d: dict[str, Any], name: str | None = None) -> "Style":
        """A style from a dict shaped like the TOML file (see the module docstring)."""
        if not isinstance(d, dict):
            raise OptionError(f"a style must be a table of settings, got {type(d).__name__}")
        kw: dict[str, Any] = {}
        for key, value in d.items():
            if key == "name":
                kw["name"] = str(value)
            elif key == "default":
                kw["default"] = _layer(value, "default")
            elif key == "layers":
                if not isinstance(value, dict):
                    raise OptionError("style [layers] must be a table of layer tables, e.g. [layers.silhouette]")
                kw["layers"] = tuple((str(k), _layer(v, f"layers.{k}")) for k, v in value.items())
            elif key == "seed":
                if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                    raise OptionError(f"style seed must be a whole number >= 0, got {value!r}")
                kw["seed"] = int(value)
            elif key == "dash_geometry":
                if not isinstance(value, bool):
                    raise OptionError(f"dash_geometry must be true or false, got {value!r}")
                kw["dash_geometry"] = value
            elif key == "plot_width":
                kw["plot_width"] = _choice(PLOT_WIDTHS)(value, key)
            elif key in ("pen_width", "tolerance"):
                kw[key] = _nonzero(Length.parse(value, key), key)
            elif key == "pass_spacing":
                kw[key] = _nonzero(Length.parse(value, key), key)
            elif key == "pens":
                pens = _lengths(value, key)
                if not pens or any(p.value <= 0 for p in pens):
                    raise OptionError("pens must be a list of positive pen widths, e.g. ['0.3mm', '0.5mm']")
                kw["pens"] = pens
            elif key in _LAYER_KEYS:
                raise OptionError(f"style setting {key!r} belongs in a layer table: [default] or [layers.NAME]")
            else:
                raise OptionError(f"unknown style setting {key!r} (known: name, seed, dash_geometry, plot_width, "
                                  "pen_width, pass_spacing, pens, tolerance, [default], [layers.NAME])")
        if name is not None and "name" not in kw:
            kw["name"] = name
        return Style(**kw)

    @staticmethod
    def from_toml(text: str, name: str | None = None) -> "Style":
        import tomllib

        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise OptionError(f"style file is not valid TOML: {exc}") from None
        return Style.from_dict(data, name=name)

    def to_dict(self) -> dict[str, Any]:
        """The style as a dict of the TOML file's shape (JSON-serializable)."""
        out: dict[str, Any] = {"name": self.name, "seed": self.seed, "plot_width": self.plot_width,
                               "pen_width": str(self.pen_width), "pens": [str(p) for p in self.pens],
                               "tolerance": str(self.tolerance)}
        if self.dash_geometry is not None:
            out["dash_geometry"] = self.dash_geometry
        if self.pass_spacing is not None:
            out["pass_spacing"] = str(self.pass_spacing)
        out["default"] = self.default.to_dict()
        out["layers"] = {k: v.to_dict() for k, v in self.layers}
        return out

    # ------------------------------------------------------------------ resolving

    def matches(self, name: str) -> LayerStyle | None:
        """The ``[layers]`` entry for a layer name: exact name first, then fnmatch patterns."""
        for pat, st in self.layers:
            if pat == name:
                return st
        for pat, st in self.layers:
            if fnmatch.fnmatchcase(name, pat):
                return st
        return None

    def layer_style(self, name: str, kind: str = "lines", mm: bool = False) -> LayerStyle | None:
        """The filled-in style of a layer (None: the style leaves the layer as it is: hatch
        layers no ``[layers]`` pattern names). ``mm``: page mode (the built-in default widths
        and dashes are then the millimetre ones)."""
        own = self.matches(name)
        if kind == "hatch" and own is None:
            return None
        base = _builtin(name, mm)
        st = self.default.over(base)
        return own.over(st) if own is not None else st


def _layer(value: Any, where: str) -> LayerStyle:
    return LayerStyle.from_dict(value, where)


def _builtin(name: str, mm: bool) -> LayerStyle:
    """The unstyled look of a layer (:data:`lineart.drawing.DEFAULT_STYLES`) as a LayerStyle."""
    from lineart.style.defaults import DEFAULT_STYLES

    d = DEFAULT_STYLES.get(name, DEFAULT_STYLES["crease"])
    unit = "mm" if mm else "px"
    dash = d.get(f"dash_{unit}")
    return replace(BASE, color=str(d.get("stroke", "#000000")), width=Length(float(d.get(f"width_{unit}", 1.0)), unit),
                   dash=tuple(Length(float(x), unit) for x in dash) if dash else ())


# ------------------------------------------------------------------------------ presets

PRESETS: dict[str, str] = {
    "technical": """
name = "technical"
# technical illustration: constant line weights, heavy outline against the background
[default]
color = "#000000"
width = "1px"
outer_width = "2.6px"
cap = "round"
join = "round"
[layers.silhouette]
width = "1.4px"
[layers.border]
width = "1.4px"
[layers.material]
width = "0.8px"
[layers.hidden]
color = "#555555"
width = "0.7px"
dash = ["5px", "3px"]
""",
    "ink": """
name = "ink"
# brush pen: near lines heavy, far lines light, outline heaviest, tapered ends
[default]
color = "#111111"
width = "1.2px"
cap = "round"
join = "round"
depth_scale = [1.3, 0.45]
taper = "14px"
taper_width = "0.2px"
outer_width = "3.2px"
[layers.silhouette]
width = "1.8px"
[layers.border]
width = "1.8px"
[layers.hidden]
color = "#777777"
width = "0.8px"
depth_scale = [1.0, 1.0]
taper = "0px"
dash = ["3px", "3px"]
""",
    "sketch": """
name = "sketch"
seed = 7
# pencil: two or three wandering strokes per line, overshooting the ends
[default]
color = "#262626"
opacity = 0.7
width = "0.8px"
cap = "round"
join = "round"
sketch = 2
sketch_amplitude = "1.4px"
sketch_overshoot = "7px"
sketch_wavelength = "90px"
[layers.silhouette]
width = "1px"
sketch = 3
[layers.hidden]
color = "#8a8a8a"
sketch = 1
dash = ["6px", "4px"]
""",
    "plotter": """
name = "plotter"
# one 0.3 mm pen; outlines against the background drawn as three parallel passes (0.6 mm)
dash_geometry = true
plot_width = "passes"
pen_width = "0.3mm"
pens = ["0.3mm", "0.6mm"]
[default]
color = "#000000"
width = "0.3mm"
outer_width = "0.6mm"
cap = "round"
join = "round"
[layers.hidden]
color = "#808080"
dash = ["1mm", "0.75mm"]
""",
}


def preset(name: str) -> Style:
    """A built-in style: ``technical``, ``ink``, ``sketch`` or ``plotter`` (what ``--plot``
    uses)."""
    key = str(name).strip().lower()
    if key not in PRESETS:
        raise OptionError(f"unknown style preset {name!r}: use {', '.join(PRESETS)} or a .toml file")
    return Style.from_toml(PRESETS[key], name=key)


def load(spec: Any) -> Style:
    """A :class:`Style` from a Style, a preset name, a path to a ``.toml`` file, or a dict."""
    if isinstance(spec, Style):
        return spec
    if isinstance(spec, dict):
        return Style.from_dict(spec)
    if isinstance(spec, (str, Path)):
        text = str(spec)
        if isinstance(spec, str) and text.strip().lower() in PRESETS:
            return preset(text)
        path = Path(text)
        if path.suffix.lower() != ".toml" and not path.exists():
            raise OptionError(f"unknown style {text!r}: use {', '.join(PRESETS)} or a .toml file")
        try:
            data = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise OptionError(f"cannot read style file {text!r}: {exc.strerror or exc}") from None
        except UnicodeDecodeError:
            raise OptionError(f"style file {text!r} is not UTF-8 text") from None
        return Style.from_toml(data, name=path.stem)
    raise OptionError(f"a style must be a preset name, a .toml path, a dict or a Style, got {type(spec).__name__}")


# ------------------------------------------------------------------------------ applying


@dataclass
class StyledLayer:
    """One layer drawn with a style, in image pixels: ``strokes`` constant-width paths with
    ``widths`` (n,) px each, ``dash``/``dash_offset`` px for ``stroke-dasharray`` (empty when
    dashes are geometry), ``outline`` the filled outlines of the varying-width strokes ((m,)
    shapely Polygons, see :func:`lineart.brush.outline`; None: none), and ``style`` (the filled-in :class:`LayerStyle`). For plot mode the
    varying-width strokes stay polylines: ``varying`` with per-vertex widths ``vary_width``."""

    name: str
    style: LayerStyle
    strokes: Paths
    widths: np.ndarray
    dash: tuple[float, ...] = ()
    dash_offset: float = 0.0
    outline: Any = None
    varying: brush.Lines | None = None
    vary_width: np.ndarray | None = None
    stats: dict[str, Any] = field(default_factory=dict)


def _layer_pieces(drawing: "Drawing", name: str) -> np.ndarray | None:
    """(N,) bool: the pieces of ``drawing.strokes`` the layer ``name`` was chained from, or
    None when the layer is not one of the pipeline's line layers."""
    from lineart.lines.edges import LINE_LAYERS

    st = drawing.strokes
    if st is None:
        return None
    names = [n for n, _ in LINE_LAYERS]
    if name == "contour":  # the silhouette layer, drawn as the smooth contour
        name = "silhouette"
    if name in names:
        return (st.qi == 0) & (st.layer == names.index(name))
    if name == "hidden":
        return st.qi >= 1
    return None


def _vertex_depth(xy: np.ndarray, px: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """Depth of each vertex ``xy`` (Q, 2): that of the nearest piece end point ``px`` (M, 2)
    (layer vertices are piece end points, so the match is exact)."""
    from scipy.spatial import cKDTree

    if len(px) == 0:
        return np.full(len(xy), np.nan)
    _, nn = cKDTree(px).query(xy, k=1)
    return depth[nn]


def _outer_segments(lines: brush.Lines, px: np.ndarray, outer: np.ndarray) -> tuple[brush.Lines, np.ndarray]:
    """Insert the end points of pieces ``px`` (M, 2, 2) that lie inside the paths' segments
    (merged collinear pieces), so that each segment is one piece; returns the refined lines and
    (Q,) bool per segment start: the piece there has background beyond it (``outer`` (M,))."""
    import shapely

    starts = np.flatnonzero(lines.segment_starts())
    if len(starts) == 0 or len(px) == 0:
        return lines, np.zeros(len(lines.xy), dtype=bool)
    segs = shapely.linestrings(np.stack([lines.xy[starts], lines.xy[starts + 1]], axis=1))
    pts = np.unique(px.reshape(-1, 2), axis=0)
    tree = shapely.STRtree(segs)
    pi, si = tree.query(shapely.points(pts), predicate="dwithin", distance=1e-6)
    if len(pi):
        a, b = lines.xy[starts[si]], lines.xy[starts[si] + 1]
        d = b - a
        t = ((pts[pi] - a) * d).sum(1) / np.maximum((d * d).sum(1), 1e-300)
        lines = brush.insert(lines, starts[si], t)
    starts = np.flatnonzero(lines.segment_starts())
    mids = 0.5 * (lines.xy[starts] + lines.xy[starts + 1])
    # a segment is now part of one piece: the piece its midpoint lies on
    mi, pj = shapely.STRtree(shapely.linestrings(px)).query(shapely.points(mids), predicate="dwithin", distance=1e-6)
    seg_flag = np.zeros(len(starts), dtype=bool)
    np.logical_or.at(seg_flag, mi, outer[pj])
    flag = np.zeros(len(lines.xy), dtype=bool)
    flag[starts] = seg_flag
    return lines, flag


class _Ends:
    """Which path ends touch another line of the drawing (within ``tol_px``): those are
    junctions, not free ends, and are not tapered. One spatial index over every segment of the
    drawing's line layers."""

    def __init__(self, drawing: "Drawing", tol_px: float = 0.5) -> None:
        import shapely

        self.tol = tol_px
        items = [(layer.name, layer.paths) for layer in drawing.layers
                 if layer.kind == "lines" and isinstance(layer.paths, Paths) and len(layer.paths)]
        self.names = [n for n, _ in items]
        segs, owner_layer, owner_path = [], [], []
        for li, (_, paths) in enumerate(items):
            lines = brush.Lines.from_paths(paths)
            k = np.flatnonzero(lines.segment_starts())
            segs.append(np.stack([lines.xy[k], lines.xy[k + 1]], axis=1))
            owner_layer.append(np.full(len(k), li))
            owner_path.append(lines.path_ids()[k])
        self.segs = np.concatenate(segs) if segs else np.zeros((0, 2, 2))
        self.layer = np.concatenate(owner_layer) if segs else np.zeros(0, dtype=np.int64)
        self.path = np.concatenate(owner_path) if segs else np.zeros(0, dtype=np.int64)
        self.tree = shapely.STRtree(shapely.linestrings(self.segs)) if len(self.segs) else None

    def attached(self, name: str, paths: Paths) -> np.ndarray:
        """(n, 2) bool: the first / last vertex of each path touches another path."""
        import shapely

        n = len(paths)
        out = np.zeros((n, 2), dtype=bool)
        if self.tree is None or n == 0:
            return out
        first = paths.vertices[paths.offsets[:-1]]
        last = paths.vertices[paths.offsets[1:] - 1]
        pts = np.concatenate([first, last])
        qi, si = self.tree.query(shapely.points(pts), predicate="dwithin", distance=self.tol)
        me = self.names.index(name) if name in self.names else -1
        path_of = np.concatenate([np.arange(n), np.arange(n)])
        other = (self.layer[si] != me) | (self.path[si] != path_of[qi])
        hit = np.zeros(2 * n, dtype=bool)
        hit[qi[other]] = True
        out[:, 0], out[:, 1] = hit[:n], hit[n:]
        return out


def _smooth_flags(lines: brush.Lines, flag: np.ndarray, min_len: float) -> np.ndarray:
    """Per-segment flags with short runs flipped: a run of segments shorter than ``min_len``
    (along the path) between two runs of the other value on the same path takes their value
    (a probe ray that grazes a nearby surface must not notch an outline)."""
    starts = np.flatnonzero(lines.segment_starts())
    if len(starts) < 3 or min_len <= 0:
        return flag
    f = flag[starts]
    pid = lines.path_ids()[starts]
    seg = lines.segment_lengths()[starts]
    new = np.ones(len(starts), dtype=bool)
    new[1:] = (f[1:] != f[:-1]) | (pid[1:] != pid[:-1])
    run = np.cumsum(new) - 1
    length = np.bincount(run, weights=seg)
    rf = f[new]
    rp = pid[new]
    nr = len(rf)
    prev_ok = np.zeros(nr, dtype=bool)
    next_ok = np.zeros(nr, dtype=bool)
    prev_ok[1:] = (rp[1:] == rp[:-1]) & (rf[:-1] != rf[1:])
    next_ok[:-1] = (rp[:-1] == rp[1:]) & (rf[1:] != rf[:-1])
    flip = prev_ok & next_ok & (length < min_len)
    out = flag.copy()
    out[starts] = np.where(flip[run], ~f, f)
    return out


def _depth_range(drawing: "Drawing") -> tuple[float, float]:
    st = drawing.strokes
    if st is None or len(st) == 0:
        return 0.0, 1.0
    _, z = drawing.camera.project(st.world.reshape(-1, 3))
    return float(np.min(z)), float(np.max(z))


def _widths_equal(w: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per path: (constant (n,) bool, its width (n,))."""
    n = len(offsets) - 1
    pid = np.repeat(np.arange(n), np.diff(offsets))
    lo = np.full(n, np.inf)
    hi = np.full(n, -np.inf)
    np.minimum.at(lo, pid, w)
    np.maximum.at(hi, pid, w)
    const = (hi - lo) <= 1e-9 * np.maximum(hi, 1.0)
    return const, np.where(np.isfinite(hi), hi, 0.0)


def style_layer(drawing: "Drawing", layer: "Layer", ls: LayerStyle, style: Style, *, mm_per_px: float,
                plot: bool = False, depth_range: tuple[float, float] | None = None,
                width_override: Length | None = None, ends: "_Ends | None" = None) -> StyledLayer:
    """Apply the filled-in layer style ``ls`` to one polyline layer (see :class:`StyledLayer`).
    ``mm_per_px``: paper millimetres per image pixel (for ``mm`` lengths); ``plot``: dashes
    default to geometry and varying widths stay polylines."""
    px = lambda x: x.px(mm_per_px)  # noqa: E731
    width = px(width_override if width_override is not None else ls.width)
    outer_w = px(ls.outer_width) if ls.outer_width is not None else width
    lines = brush.Lines.from_paths(layer.paths)
    attrs: dict[str, np.ndarray] = {}
    sel = _layer_pieces(drawing, layer.name)
    needs_depth = tuple(ls.depth_scale) != (1.0, 1.0)
    needs_outer = ls.outer_width is not None and abs(outer_w - width) > 1e-12
    cam = drawing.camera
    stats: dict[str, Any] = {}
    if needs_depth and sel is not None and sel.any() and len(lines.xy):
        st = drawing.strokes
        pxs = st.px[sel].reshape(-1, 2)
        _, z = cam.project(st.world[sel].reshape(-1, 3))
        zv = _vertex_depth(lines.xy, pxs, z)
        # perspective depth is linear in the image as 1/z: interpolate that, and split segments
        # whose ends differ in depth by more than 5% (the width is linear between vertices;
        # this keeps it within 0.1% of the exact depth-weighted width)
        attrs["z"] = 1.0 / np.maximum(zv, 1e-300) if cam.perspective else zv
        if cam.perspective and len(lines.xy) > 1:
            ratio = np.zeros(len(zv))
            ratio[:-1] = np.abs(np.log(np.maximum(zv[1:], 1e-300) / np.maximum(zv[:-1], 1e-300)))
            lines = brush.subdivide(lines.with_attrs(**attrs), parts=np.ceil(ratio / math.log(1.05)).astype(np.int64))
            attrs = dict(lines.attrs)
    else:
        needs_depth = False
    taper = px(ls.taper)
    if taper > 0 and len(lines.xy):
        s = lines.arclength()
        total = lines.lengths()
        pid = lines.path_ids()
        big = 1e30
        start_free = end_free = ~lines.closed
        if ls.taper_ends == "free":
            if ends is None:
                ends = _Ends(drawing)
            attached = ends.attached(layer.name, layer.paths)
            start_free, end_free = start_free & ~attached[:, 0], end_free & ~attached[:, 1]
        attrs["ds"] = np.where(start_free[pid], s, big)
        attrs["de"] = np.where(end_free[pid], total[pid] - s, big)
    lines = lines.with_attrs(**attrs)
    if taper > 0 and len(lines.xy):
        op = np.flatnonzero(~lines.closed)
        total = lines.lengths()[op]
        pos = np.concatenate([np.minimum(taper, total), np.maximum(total - taper, 0.0)])
        lines = brush.insert_at(lines, np.concatenate([op, op]), pos)
    groups: list[tuple[brush.Lines, float]] = []
    known = drawing.outer is not None and sel is not None and len(drawing.outer) == len(sel)
    if needs_outer and known and len(lines.xy):
        outer = np.asarray(drawing.outer)[sel]
        if outer.any():
            lines, flag = _outer_segments(lines, drawing.strokes.px[sel], outer)
            flag = _smooth_flags(lines, flag, 4.0 * max(outer_w, width))
            valid = lines.segment_starts()
            groups = [(brush.cut(lines, flag), outer_w), (brush.cut(lines, valid & ~flag), width)]
            stats["outer_paths"] = len(groups[0][0])
    if not groups:
        groups = [(lines, width)]
    if ls.sketch:
        seq = np.random.SeedSequence([int(style.seed), zlib.crc32(layer.name.encode("utf-8"))])
        seeds = seq.spawn(len(groups))
        groups = [(brush.sketch(g, strokes=int(ls.sketch), amplitude=px(ls.sketch_amplitude),
                                overshoot=px(ls.sketch_overshoot), wavelength=px(ls.sketch_wavelength),
                                seed=sd, extrapolate=("ds", "de")), w) for (g, w), sd in zip(groups, seeds)]
    near, far = ls.depth_near, ls.depth_far
    if needs_depth and (near == "auto" or far == "auto"):
        dn, df = depth_range if depth_range is not None else _depth_range(drawing)
        near = dn if near == "auto" else near
        far = df if far == "auto" else far
    end_w = px(ls.taper_width)
    pieces = []
    for g, base in groups:
        w = np.full(len(g.xy), base)
        if needs_depth:
            z = g.attrs["z"]
            z = 1.0 / np.maximum(z, 1e-300) if cam.perspective else z
            t = np.clip((z - near) / (far - near), 0.0, 1.0) if far != near else np.zeros(len(z))
            s0, s1 = ls.depth_scale
            w = w * (s0 + (s1 - s0) * t)
        if taper > 0:
            f = np.clip(np.minimum(g.attrs["ds"], g.attrs["de"]) / taper, 0.0, 1.0)
            w = end_w + (w - end_w) * f
        pieces.append(g.with_attrs(w=w))
    lines = brush.Lines.concatenate(pieces) if len(pieces) > 1 else pieces[0]
    w = lines.attrs.get("w", np.zeros(len(lines.xy)))
    const, cw = _widths_equal(w, lines.offsets)
    dash = tuple(px(x) for x in ls.dash)
    dash_off = px(ls.dash_offset)
    geometry_dash = bool(dash) and (style.dash_geometry if style.dash_geometry is not None else plot)
    if dash and (geometry_dash or not const.all()):
        lines = brush.dash(lines, dash, dash_off)
        w = lines.attrs["w"]
        const, cw = _widths_equal(w, lines.offsets)
        dash = ()
    plain = lines.take_paths(const)
    vary = lines.take_paths(~const)
    out = StyledLayer(layer.name, ls, plain.to_paths(), cw[const], dash=dash, dash_offset=dash_off, stats=stats)
    if len(vary):
        if plot:
            out.varying, out.vary_width = vary, vary.attrs["w"]
        else:
            out.outline = brush.outline(vary, vary.attrs["w"], cap=ls.cap, join=ls.join,
                                        miter_limit=float(ls.miter_limit), tol=px(style.tolerance))
    stats.update(paths=len(plain), outline_paths=len(vary))
    return out


def styled_layers(drawing: "Drawing", style: Any, *, mm_per_px: float | None = None, mm: bool = False,
                  plot: bool = False, widths: dict[str, float] | None = None) -> dict[str, StyledLayer]:
    """Every polyline layer the style applies to, styled (see :func:`style_layer`), by name.
    ``mm``: page mode (lengths of ``widths`` and the built-in defaults are then mm);
    ``mm_per_px`` defaults to CSS's 96 px per inch; ``widths``: per-layer width overrides in
    the document unit (``--stroke-width``)."""
    st = load(style)
    if mm_per_px is None:
        mm_per_px = CSS_MM_PER_PX
    if not (mm_per_px > 0 and math.isfinite(mm_per_px)):
        raise OptionError(f"millimetres per pixel must be positive, got {mm_per_px}")
    out: dict[str, StyledLayer] = {}
    depth_range = None
    ends = None
    for layer in drawing.layers:
        if layer.kind not in ("lines", "hatch") or not isinstance(layer.paths, Paths) or len(layer.paths) == 0:
            continue
        ls = st.layer_style(layer.name, layer.kind, mm)
        if ls is None:
            continue
        if tuple(ls.depth_scale) != (1.0, 1.0) and drawing.strokes is None:
            raise OptionError("depth-weighted widths need the drawing's line pieces: draw it with lineart.render()")
        if depth_range is None and tuple(ls.depth_scale) != (1.0, 1.0):
            depth_range = _depth_range(drawing)
        override = None
        if widths and layer.name in widths:
            override = Length(float(widths[layer.name]), "mm" if mm else "px")
        if ends is None and ls.taper.value > 0 and ls.taper_ends == "free":
            ends = _Ends(drawing)
        out[layer.name] = style_layer(drawing, layer, ls, st, mm_per_px=mm_per_px, plot=plot,
                                      depth_range=depth_range, width_override=override, ends=ends)
    return out


# ------------------------------------------------------------------------------ SVG


# ------------------------------------------------------------------------------ plot mode


def for_plot(drawing: "Drawing", style: Any = None, *, mm_per_px: float, widths_mm: dict[str, float] | None = None) -> "Drawing":
    """The drawing with the style applied as plain polylines for a pen plotter, still in image
    pixels (lay it out with :func:`lineart.plot.prepare` afterwards): dashes are cut into real
    pieces (unless the style sets ``dash_geometry = false``), sketchy strokes are separate
    paths, and strokes wider than one pen become parallel ``passes`` of ``pen_width`` in the
    same layer, or (``plot_width = "bands"``) layers ``NAME-<pen>mm`` per pen of ``pens``,
    the nearest pen to the local width. Layer styles carry ``width_mm`` (the pen) and
    ``width_px``. ``style`` defaults to the ``plotter`` preset; ``mm_per_px``: the page scale.
    Counts go to ``stats["style"]``: passes per layer and in all, or paths per band."""
    from lineart.drawing import Drawing

    st = load(style if style is not None else "plotter")
    styled = styled_layers(drawing, st, mm_per_px=mm_per_px, mm=True, plot=True, widths=widths_mm)
    pen = st.pen_width.px(mm_per_px)
    spacing = st.pass_spacing.px(mm_per_px) if st.pass_spacing is not None else pen
    pens = sorted({p.px(mm_per_px) for p in st.pens})
    layers: list[Layer] = []
    info: dict[str, Any] = {"name": st.name, "plot_width": st.plot_width, "layers": {}}
    total_passes = 0
    for layer in drawing.layers:
        sl = styled.get(layer.name)
        if sl is None:
            layers.append(layer)
            continue
        ls = sl.style
        base = {"stroke": ls.color, "linecap": ls.cap, "linejoin": ls.join}
        if ls.opacity is not None and ls.opacity < 1.0:
            base["opacity"] = float(ls.opacity)
        if sl.dash:  # dashes left to the plot stage / the SVG (dash_geometry = false)
            base["dash_mm"] = tuple(x * mm_per_px for x in sl.dash)
            base["dash_px"] = tuple(sl.dash)
        plain = brush.Lines.from_paths(sl.strokes)
        pid = plain.path_ids()
        w_plain = sl.widths[pid] if len(pid) else np.zeros(0)
        allv = brush.Lines.concatenate([plain.with_attrs(w=w_plain)] + ([sl.varying] if sl.varying is not None else []))
        if len(allv) == 0:
            continue
        w = allv.attrs["w"]
        if st.plot_width == "bands":
            counts = {}
            for p, part in zip(pens, brush.bands(allv, w, pens)):
                if len(part):
                    name = f"{layer.name}-{p * mm_per_px:g}mm"
                    layers.append(_pen_layer(name, part, p, base, mm_per_px, layer.kind))
                    counts[name] = len(part)
            info["layers"][layer.name] = {"bands": counts}
        else:
            # a pair of passes is added only where it widens the line by more than half a
            # spacing: a 0.35 mm line stays one pass of a 0.3 mm pen
            res, parallel = brush.passes(allv, w, pen, spacing, dead_band=0.25 * spacing)
            layers.append(_pen_layer(layer.name, res, pen, base, mm_per_px, layer.kind))
            n_pass = len(res) - len(allv)
            total_passes += n_pass
            info["layers"][layer.name] = {"paths": len(allv), "extra_passes": n_pass, "max_parallel": parallel}
    if st.plot_width == "passes":
        info["extra_passes"] = total_passes
    stats = dict(drawing.stats)
    stats["style"] = info
    settings = dict(drawing.settings)
    settings["style"] = st.name
    out = Drawing(camera=drawing.camera, layers=layers, settings=settings, stats=stats,
                  warnings=list(drawing.warnings), page=drawing.page)
    out.strokes = drawing.strokes
    return out


def _pen_layer(name: str, lines: brush.Lines, pen_px: float, style: dict[str, Any], mm_per_px: float,
               kind: str) -> "Layer":
    """A plot layer drawn with one pen ``pen_px`` wide (its style carries both widths)."""
    from lineart.drawing import Layer

    stl = dict(style, width_px=float(pen_px), width_mm=float(pen_px * mm_per_px))
    return Layer(name, lines.to_paths(), kind=kind, style=stl)


__all__ = ["Length", "LayerStyle", "Style", "PRESETS", "preset", "load", "StyledLayer", "style_layer",
           "styled_layers", "for_plot", "CSS_MM_PER_PX"]
