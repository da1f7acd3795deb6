"""The built-in line styles (:data:`PRESETS`: ``technical``, ``ink``, ``sketch``, ``plotter``) and
:func:`load`, which turns any style spec (a :class:`~lineart.style.model.LineStyle`, a preset name, a
``.toml`` path or a dict) into a :class:`~lineart.style.model.LineStyle`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from lineart.core.errors import OptionError
from lineart.style.model import LineStyle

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


def preset(name: str) -> LineStyle:
    """A built-in style: ``technical``, ``ink``, ``sketch`` or ``plotter`` (what ``--plot``
    uses)."""
    key = str(name).strip().lower()
    if key not in PRESETS:
        raise OptionError(f"unknown style preset {name!r}: use {', '.join(PRESETS)} or a .toml file")
    return LineStyle.from_toml(PRESETS[key], name=key)


def load(spec: Any) -> LineStyle:
    """A :class:`LineStyle` from a LineStyle, a preset name, a path to a ``.toml`` file, or a dict."""
    if isinstance(spec, LineStyle):
        return spec
    if isinstance(spec, dict):
        return LineStyle.from_dict(spec)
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
        return LineStyle.from_toml(data, name=path.stem)
    raise OptionError(f"a style must be a preset name, a .toml path, a dict or a LineStyle, got {type(spec).__name__}")


__all__ = ["PRESETS", "preset", "load"]
