"""The end of the pipeline: a document of ordered layers, tied to its camera.

A :class:`Drawing` is what :func:`lineart.render` returns: image size and camera, an ordered
list of :class:`Layer` (each a ragged array of polylines in pixels, plus a style), the render
settings and per-stage timings. It writes itself as SVG (:meth:`Drawing.to_svg`) and shows
itself inline in Jupyter.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lineart.core.camera import Camera
from lineart.core.errors import OptionError
from lineart.core.paths import Paths
from lineart.lines.edges import LINE_LAYERS


@dataclass
class Layer:
    """One layer: ``name`` (also its Inkscape label), ``kind`` (``lines``, ``regions`` or
    ``hatch``), its polylines in pixels (:class:`~lineart.core.paths.Paths`, with the per-vertex
    ``depth`` and ``outer`` attributes of :data:`lineart.core.paths.ATTRS` when drawn from a
    mesh; empty for ``regions``) and a style dict (see :data:`DEFAULT_STYLES`). ``regions`` layers
    (and ``hatch`` layers, for reference) carry the :class:`lineart.tones.Regions` they show in ``regions``."""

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
    #: The pieces the layers were chained from (:class:`lineart.visibility.Pieces`, world and
    #: pixel end points, type, QI), for the 3D preview; None for drawings made otherwise.
    pieces: Any = field(default=None, repr=False, compare=False)
    #: The line style to write with (:class:`lineart.styles.Style`, from ``render(style=...)``);
    #: None: the plain default strokes.
    style: Any = field(default=None, repr=False, compare=False)
    #: (N,) bool per piece of ``pieces``: a visible silhouette or border piece with background
    #: beyond it (:func:`lineart.style.brush.outer_pieces`); the layers carry it per segment as
    #: their paths' ``outer`` attribute, which styles read; None if unknown.
    outer: Any = field(default=None, repr=False, compare=False)
    #: Default options of the writers (``page``, ``precision``, ``stroke_widths``), set by the
    #: recipe (:func:`lineart.recipe.make`) so that :meth:`save` writes what was asked for.
    write_options: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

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
        """Polylines of one layer as a ragged array: empty if the drawing has no such layer but
        lineart makes one of that name (:func:`is_layer_name`); an unknown name (a typo) raises
        :class:`~lineart.core.errors.OptionError` naming the layers."""
        try:
            return self.layer(name).paths
        except KeyError:
            if not is_layer_name(name):
                raise OptionError(
                    f"no layer {name!r}: this drawing has {', '.join(self.layer_names) or 'none'}; "
                    f"lineart's layers are {', '.join(LAYER_NAMES)}, hatch-<tone>, "
                    f"<pen>-<layer> and <layer>-<pen>mm"
                ) from None
            return Paths.empty()

    def polylines(self, name: str, close: bool = False) -> list[np.ndarray]:
        """Polylines of one layer as a list of (k, 2) float64 pixel arrays."""
        return self.paths(name).as_list(close=close)

    def svg_string(self, **options: Any) -> str:
        """The SVG document as text; ``options`` as for :func:`lineart.output.svg.to_svg`."""
        text = _writer("svg").text
        assert text is not None
        return text(self, **{**self.write_options, **options})

    def to_svg(self, path: str | Path, **options: Any) -> None:
        """Write the SVG atomically (a temporary file, then a rename)."""
        self.save(path, format="svg", **options)

    def to_pdf(self, path: str | Path, **options: Any) -> None:
        """Write a layered vector PDF (:mod:`lineart.output.pdf`, the ``lineart[pdf]`` extra)."""
        self.save(path, format="pdf", **options)

    def to_dxf(self, path: str | Path, **options: Any) -> None:
        """Write a DXF for CAD (:mod:`lineart.output.dxf`, the ``lineart[dxf]`` extra)."""
        self.save(path, format="dxf", **options)

    def save(self, path: str | Path, *, format: str | None = None, **options: Any) -> None:
        """Write the drawing to ``path`` in ``format`` (default: the file's suffix: ``svg``,
        ``png``, ... any format of :func:`writer_formats`), atomically."""
        fmt = (format or Path(path).suffix.lstrip(".")).lower()
        _writer(fmt).write(self, Path(path), **{**self.write_options, **options})

    def _repr_svg_(self) -> str:
        return self.svg_string()


#: The layers lineart draws, in drawing order (plus ``hatch-<tone>`` layers, and with pens
#: ``<pen>-<layer>`` or width bands ``<layer>-<pen>mm``).
LAYER_NAMES: tuple[str, ...] = (
    "tones",
    *(name for name, _ in LINE_LAYERS),
    "contour",
    "terminator",
    "suggestive",
    "hidden",
    "labels",
)


def is_layer_name(name: str) -> bool:
    """Whether lineart makes layers called ``name`` (a line type, ``hatch-<tone>``, a numbered
    pen layer ``1-silhouette`` or a width band ``silhouette-0.35mm``)."""
    if name in LAYER_NAMES or name.startswith("hatch-"):
        return True
    head, _, tail = name.partition("-")
    if head.isdigit() and is_layer_name(tail):
        return True
    base, _, band = name.rpartition("-")
    return bool(base) and band.endswith("mm") and is_layer_name(base)


@dataclass(frozen=True)
class Writer:
    """An output format: ``write(drawing, path, **options)`` writes a file atomically;
    ``text(drawing, **options)`` (text formats only) returns the document as a string."""

    write: Callable[..., object]  # what it returns is ignored
    text: Callable[..., str] | None = None
    description: str = ""


#: Output formats by file suffix, registered by :mod:`lineart.output` (the document of layers
#: itself knows no file format, so the writers can depend on it and not the other way round).
_WRITERS: dict[str, Writer] = {}


def register_writer(fmt: str, writer: Writer) -> None:
    """Make ``Drawing.save(path)`` write files ending in ``.fmt`` with ``writer``."""
    _WRITERS[fmt.lower()] = writer


def writer_formats() -> list[str]:
    """The registered output formats (file suffixes), sorted."""
    return sorted(_WRITERS)


def _writer(fmt: str) -> Writer:
    try:
        w = _WRITERS[fmt]
    except KeyError:
        known = ", ".join("." + f for f in writer_formats())
        raise OptionError(f"unknown output format {fmt!r}: use {known}") from None
    if w.text is None and fmt == "svg":  # pragma: no cover - registration is static
        raise OptionError("no SVG writer registered")
    return w
