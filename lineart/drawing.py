"""The end of the pipeline: a document of ordered layers, tied to its camera.

A :class:`Drawing` is what :func:`lineart.render` returns: image size and camera, an ordered
list of :class:`Layer` (each a ragged array of polylines in pixels, plus a style), the render
settings and per-stage timings. It writes itself as SVG (:meth:`Drawing.to_svg`) and shows
itself inline in Jupyter.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .camera import Camera
from .chains import Paths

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


@dataclass
class Layer:
    """One layer: ``name`` (also its Inkscape label), ``kind`` (``lines``, ``regions`` or
    ``hatch``), its polylines in pixels (:class:`~lineart.chains.Paths`; empty for ``regions``)
    and a style dict (see :data:`DEFAULT_STYLES`). ``regions`` layers (and ``hatch`` layers,
    for reference) carry the :class:`lineart.tones.Regions` they show in ``regions``."""

    name: str
    paths: Paths
    kind: str = "lines"
    style: dict[str, Any] = field(default_factory=dict)
    regions: Any = None

    def __len__(self) -> int:
        if self.kind == "regions":
            return 0 if self.regions is None else len(self.regions)
        return len(self.paths)


@dataclass
class Drawing:
    """A finished drawing: ``camera``, ordered ``layers``, ``settings`` (what was asked, for the
    SVG metadata), ``stats`` (counts and per-stage seconds) and ``warnings``. ``page``: set when
    the layers are already laid out in millimetres on that page (:mod:`lineart.plot`,
    :mod:`lineart.sheet`); None (the default) when they are in image pixels."""

    camera: Camera
    layers: list[Layer]
    settings: dict[str, Any] = field(default_factory=dict)
    stats: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    page: Any = None
    #: The pieces the layers were chained from (:class:`lineart.visibility.Strokes`, world and
    #: pixel end points, type, QI), for the 3D preview; None for drawings made otherwise.
    strokes: Any = field(default=None, repr=False, compare=False)
    #: The line style to write with (:class:`lineart.styles.Style`, from ``render(style=...)``);
    #: None: the plain default strokes.
    style: Any = field(default=None, repr=False, compare=False)
    #: (N,) bool per piece of ``strokes``: a visible silhouette or border piece with background
    #: beyond it (:func:`lineart.brush.outer_pieces`, for styles' ``outer_width``); None if unknown.
    outer: Any = field(default=None, repr=False, compare=False)

    @property
    def width(self) -> int:
        return self.camera.width

    @property
    def height(self) -> int:
        return self.camera.height

    @property
    def layer_names(self) -> list[str]:
        return [layer.name for layer in self.layers]

    def layer(self, name: str) -> Layer:
        """The layer called ``name``; ``KeyError`` if the drawing has none."""
        for layer in self.layers:
            if layer.name == name:
                return layer
        raise KeyError(name)

    @property
    def regions(self) -> Any:
        """The tone regions (:class:`lineart.tones.Regions`: shapely geometries per
        (material, tone), pixels), or None when the drawing has no tones."""
        for layer in self.layers:
            if layer.regions is not None:
                return layer.regions
        return None

    def paths(self, name: str) -> Paths:
        """Polylines of one layer as a ragged array (empty if the layer is absent)."""
        try:
            return self.layer(name).paths
        except KeyError:
            return Paths.empty()

    def polylines(self, name: str, close: bool = False) -> list[np.ndarray]:
        """Polylines of one layer as a list of (k, 2) float64 pixel arrays."""
        return self.paths(name).as_list(close=close)

    def svg_string(self, **options: Any) -> str:
        """The SVG document as text; ``options`` as for :func:`lineart.svg.to_svg`."""
        from .svg import to_svg

        return to_svg(self, **options)

    def to_svg(self, path: str | Path, **options: Any) -> None:
        """Write the SVG atomically (a temporary file, then a rename)."""
        from ._io import atomic_write_text

        atomic_write_text(Path(path), self.svg_string(**options))

    def _repr_svg_(self) -> str:
        return self.svg_string()
