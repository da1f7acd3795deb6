"""Units and sizes, parsed once at the edge: pages in millimetres, image sizes in pixels."""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from lineart.core.errors import OptionError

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
    def parse(spec: str, *, landscape: bool = False, margin_mm: float = 10.0, fit: str = "image") -> Page:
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


# ------------------------------------------------------------------ values given by users
def parse_bool(value: Any, name: str) -> bool:
    """``True``/``False``, or text ``true yes on 1`` / ``false no off 0``; ``name`` labels errors."""
    if isinstance(value, bool):
        return value
    if isinstance(value, str) and value.strip().lower() in ("true", "yes", "on", "1", "false", "no", "off", "0"):
        return value.strip().lower() in ("true", "yes", "on", "1")
    raise OptionError(f"{name} must be true or false, got {value!r}")


def parse_number(value: Any, name: str, integer: bool = False) -> float | int:
    """A finite number (a whole one with ``integer``) from a number or text."""
    try:
        if isinstance(value, bool):
            raise ValueError
        x = float(value)
        if not math.isfinite(x) or (integer and x != int(x)):
            raise ValueError
    except (TypeError, ValueError):
        raise OptionError(f"{name} must be {'a whole number' if integer else 'a number'}, got {value}") from None
    return int(x) if integer else x


def parse_floats(value: Any, name: str, n: int | None = None) -> tuple[float, ...]:
    """``"0.2,0.3,1"``, a list or an array -> finite floats (exactly ``n`` of them if given)."""
    items: Iterable[Any]
    if isinstance(value, str):
        items = [v for v in value.replace(" ", "").split(",") if v != ""]
    elif isinstance(value, (list, tuple)) or hasattr(value, "__array__"):
        items = list(value)
    else:
        items = [value]
    what = f"{n} finite comma-separated numbers" if n else "finite comma-separated numbers"
    try:
        out = tuple(float(v) for v in items if not isinstance(v, bool))
    except (TypeError, ValueError):
        raise OptionError(f"{name} must be {what}, got {value!r}") from None
    if (n is not None and len(out) != n) or not out or not all(math.isfinite(v) for v in out):
        raise OptionError(f"{name} must be {what}, got {value!r}")
    return out


def parse_size(value: Any, name: str = "size") -> tuple[int, int]:
    """``"1024x768"`` or ``[1024, 768]`` -> ``(width, height)`` in pixels."""
    parts = value.lower().replace(" ", "").split("x") if isinstance(value, str) else list(value)
    try:
        if len(parts) != 2 or any(isinstance(p, bool) or float(p) != int(float(p)) for p in parts):
            raise ValueError
        w, h = (int(float(p)) for p in parts)
    except (TypeError, ValueError):
        raise OptionError(f"{name} must be WIDTHxHEIGHT in pixels (e.g. 1024x768), got {value!r}") from None
    if w <= 0 or h <= 0:
        raise OptionError(f"{name} must be positive, got {value!r}")
    return w, h


def parse_widths(value: Any, name: str = "stroke-width") -> tuple[tuple[str, float], ...]:
    """``"silhouette=1.5,crease=0.7"`` or a table -> sorted ``((layer, width), ...)``."""
    if isinstance(value, Mapping):
        items = [(str(k), v) for k, v in value.items()]
    elif isinstance(value, str):
        items = []
        for item in value.split(","):
            if not item.strip():
                continue
            if "=" not in item:
                raise OptionError(f"{name} must be LAYER=WIDTH[,LAYER=WIDTH...], got {item!r}")
            k, v = item.split("=", 1)
            items.append((k.strip(), v))
    elif isinstance(value, (list, tuple)):
        items = [(str(k), v) for k, v in value]
    else:
        raise OptionError(f"{name} must be 'LAYER=WIDTH,...' or a table, got {value!r}")
    out: dict[str, float] = {}
    for k, v in items:
        try:
            w = float(v)
        except (TypeError, ValueError):
            raise OptionError(f"{name}: width of {k!r} is not a number: {v!r}") from None
        if not (w > 0 and math.isfinite(w)):
            raise OptionError(f"{name}: width of {k!r} must be positive")
        out[k] = w
    return tuple(sorted(out.items()))


def parse_text(value: Any, name: str) -> str:
    """Text (a number is taken as its text; tables, lists and booleans are refused)."""
    if isinstance(value, (dict, list, tuple)) or isinstance(value, bool):
        raise OptionError(f"{name} must be text, got {value!r}")
    return str(value)
