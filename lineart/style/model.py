"""The line-style model: :class:`LineStyle` (drawing-wide settings and per-layer
:class:`LayerStyle` entries) and :class:`Length` (a length in px or paper units), read and
validated from TOML or a dict. Line styles: per-layer stroke colour, width, opacity, dashes, caps and joins, and the
illustrator's controls — weight by depth and by line type, tapered ends, dashes as geometry,
sketchy strokes, and plotter passes or pen bands for varying widths.

A :class:`LineStyle` is read from TOML (``tomllib``), a dict of the same shape, or a built-in
preset (:data:`lineart.style.presets.PRESETS`: ``technical``, ``ink``, ``sketch``, ``plotter``)::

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
(:func:`lineart.style.brush.outline`); strokes of constant width stay plain stroked paths. Without a
style nothing here runs and the SVG is exactly the unstyled one.
"""

from __future__ import annotations

import fnmatch
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from typing import Any

from lineart.core.errors import OptionError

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
    def parse(value: Any, what: str = "length") -> Length:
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


def _choice(options: tuple[str, ...]) -> Callable[[Any, str], str]:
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


@dataclass(frozen=True)
class LayerStyle:
    """How one layer is drawn. Every field may be None (unset: inherited from ``[default]``,
    then from the built-in layer defaults); :meth:`LineStyle.layer_style` returns them filled in.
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
    def from_dict(d: dict[str, Any], where: str = "layer") -> LayerStyle:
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

    def over(self, base: LayerStyle) -> LayerStyle:
        """This style's set fields over ``base``."""
        return replace(
            base, **{f.name: getattr(self, f.name) for f in fields(self) if getattr(self, f.name) is not None}
        )

    def filled(self) -> FilledLayerStyle:
        """This style as a :class:`FilledLayerStyle`; every field but ``outer_width`` must be set
        (a style laid over :data:`BASE` is)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        unset = [k for k, v in values.items() if v is None and k not in _OPTIONAL_FILLED]
        if unset:
            raise ValueError(f"layer style is not filled in: {', '.join(unset)} unset")
        return FilledLayerStyle(**values)


_OPTIONAL_FILLED = frozenset({"outer_width"})


@dataclass(frozen=True)
class FilledLayerStyle:
    """A :class:`LayerStyle` with every setting filled in (:meth:`LineStyle.layer_style`): the
    same fields, none None but ``outer_width`` (None: outline lines as wide as the others)."""

    color: str
    width: Length
    opacity: float
    dash: tuple[Length, ...]
    dash_offset: Length
    cap: str
    join: str
    miter_limit: float
    outer_width: Length | None
    depth_scale: tuple[float, float]
    depth_near: float | str
    depth_far: float | str
    taper: Length
    taper_width: Length
    taper_ends: str
    sketch: int
    sketch_amplitude: Length
    sketch_overshoot: Length
    sketch_wavelength: Length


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
BASE = LayerStyle(
    color="#000000",
    width=Length(1.0),
    opacity=1.0,
    dash=(),
    dash_offset=Length(0.0),
    cap="round",
    join="round",
    miter_limit=4.0,
    outer_width=None,
    depth_scale=(1.0, 1.0),
    depth_near="auto",
    depth_far="auto",
    taper=Length(0.0),
    taper_width=Length(0.0),
    taper_ends="free",
    sketch=0,
    sketch_amplitude=Length(1.0),
    sketch_overshoot=Length(4.0),
    sketch_wavelength=Length(80.0),
)


@dataclass(frozen=True)
class LineStyle:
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
    def from_dict(d: dict[str, Any], name: str | None = None) -> LineStyle:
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
                raise OptionError(
                    f"unknown style setting {key!r} (known: name, seed, dash_geometry, plot_width, "
                    "pen_width, pass_spacing, pens, tolerance, [default], [layers.NAME])"
                )
        if name is not None and "name" not in kw:
            kw["name"] = name
        return LineStyle(**kw)

    @staticmethod
    def from_toml(text: str, name: str | None = None) -> LineStyle:
        import tomllib

        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise OptionError(f"style file is not valid TOML: {exc}") from None
        return LineStyle.from_dict(data, name=name)

    def to_dict(self) -> dict[str, Any]:
        """The style as a dict of the TOML file's shape (JSON-serializable)."""
        out: dict[str, Any] = {
            "name": self.name,
            "seed": self.seed,
            "plot_width": self.plot_width,
            "pen_width": str(self.pen_width),
            "pens": [str(p) for p in self.pens],
            "tolerance": str(self.tolerance),
        }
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

    def layer_style(self, name: str, kind: str = "lines", mm: bool = False) -> FilledLayerStyle | None:
        """The filled-in style of a layer (None: the style leaves the layer as it is: hatch
        layers no ``[layers]`` pattern names). ``mm``: page mode (the built-in default widths
        and dashes are then the millimetre ones)."""
        own = self.matches(name)
        if kind == "hatch" and own is None:
            return None
        base = _builtin(name, mm)
        st = self.default.over(base)
        return (own.over(st) if own is not None else st).filled()


def _layer(value: Any, where: str) -> LayerStyle:
    return LayerStyle.from_dict(value, where)


def _builtin(name: str, mm: bool) -> LayerStyle:
    """The unstyled look of a layer (:data:`lineart.drawing.DEFAULT_STYLES`) as a LayerStyle."""
    from lineart.style.defaults import DEFAULT_STYLES

    d = DEFAULT_STYLES.get(name, DEFAULT_STYLES["crease"])
    unit = "mm" if mm else "px"
    dash = d.get(f"dash_{unit}")
    return replace(
        BASE,
        color=str(d.get("stroke", "#000000")),
        width=Length(float(d.get(f"width_{unit}", 1.0)), unit),
        dash=tuple(Length(float(x), unit) for x in dash) if dash else (),
    )


__all__ = ["Length", "LayerStyle", "FilledLayerStyle", "LineStyle", "CSS_MM_PER_PX", "CAPS", "JOINS", "PLOT_WIDTHS"]
