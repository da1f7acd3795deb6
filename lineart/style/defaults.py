"""Presentation defaults: the stroke of each layer when no style says otherwise."""

from __future__ import annotations

from typing import Any

#: Default stroke style per layer: width in pixels (pixel mode) and millimetres (page mode).
DEFAULT_STYLES: dict[str, dict[str, Any]] = {
    "silhouette": {"stroke": "#000000", "width_px": 1.5, "width_mm": 0.35},
    "border": {"stroke": "#000000", "width_px": 1.2, "width_mm": 0.3},
    "crease": {"stroke": "#000000", "width_px": 1.0, "width_mm": 0.25},
    "material": {"stroke": "#000000", "width_px": 1.0, "width_mm": 0.25},
    "contour": {"stroke": "#000000", "width_px": 1.5, "width_mm": 0.35},
    "intersection": {"stroke": "#000000", "width_px": 1.0, "width_mm": 0.25},
    "terminator": {"stroke": "#000000", "width_px": 0.8, "width_mm": 0.18},
    "suggestive": {"stroke": "#000000", "width_px": 1.0, "width_mm": 0.25},
    "hidden": {"stroke": "#808080", "width_px": 0.8, "width_mm": 0.18, "dash_px": (4.0, 3.0), "dash_mm": (1.0, 0.75)},
}
