"""Units and sizes, parsed once at the edge: pages in millimetres, image sizes in pixels."""

from __future__ import annotations

import re
from dataclasses import dataclass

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
