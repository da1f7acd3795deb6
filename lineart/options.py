"""Every option of a drawing, declared once: default, unit, validation, help text, CLI flag.

:class:`Options` is one frozen dataclass; each field carries its metadata (:class:`Field`):
the group it belongs to (camera, input, lines, curves, tones, hatch, style, page, sheet, plot,
output), its ``--flag``, its unit and its parser. Every front end is built from it: the
``argparse`` flags of ``lineart render`` and ``lineart batch`` (:func:`add_arguments`), the
click options of the vpype plugin, batch jobs files (TOML/JSON tables, :meth:`Options.from_mapping`),
the studio's side panel (:func:`schema`), the job hash and the SVG metadata
(:meth:`Options.changed`), and the keyword arguments of :func:`lineart.render`.

The groups are a field's ``group``, not nested objects, so API keywords stay flat
(``lineart.render(mesh, crease_deg=40, hidden=True)``) and names are unique across groups.

The module is one concern and reads best whole: the table of every option (about 70 fields,
one declaration each), and the few functions that turn it into flags, tables and schemas.

Values are parsed once, at the edge (:mod:`lineart.core.units`): strings such as ``"1024x768"``, ``"0.2,0.3,1"``,
``"silhouette=1.5,crease=0.7"`` or ``"yes"`` become typed values; anything invalid raises
:class:`~lineart.core.errors.OptionError` with one line naming the option.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from lineart.core.camera import NAMED_VIEWS, up_axis_rotation
from lineart.core.errors import CameraError, OptionError
from lineart.core.units import (
    Page,
    parse_bool,
    parse_floats,
    parse_number,
    parse_size,
    parse_text,
    parse_widths,
)


# ------------------------------------------------------------------------------- fields
@dataclass(frozen=True)
class Field:
    """What is declared about one option (see the module docstring). ``kind``: ``bool``,
    ``int``, ``float``, ``str``, ``choice``, ``vec3``, ``floats``, ``size``, ``widths``, or
    ``spec``: text everywhere, and from the API also the option's parsed object (e.g. the
    ``{tone: HatchStyle}`` mapping of ``hatch``), which is passed on as it is and checked where
    the spec is read.
    ``commands``: the front ends that offer it (``render``, ``batch``, ``vpype``, ``studio``);
    the API takes every field. ``flag`` of a bool that is on by default is its ``--no-`` form."""

    name: str
    group: str
    kind: str
    default: Any
    help: str
    flag: str
    unit: str = ""
    choices: tuple[str, ...] | None = None
    minimum: float | None = None
    maximum: float | None = None
    metavar: str | None = None
    commands: frozenset[str] = frozenset({"render", "batch", "vpype", "studio"})
    #: ``--hatch`` alone means this value (argparse ``nargs="?"``).
    const: Any = None

    def parse(self, value: Any) -> Any:
        """A user value (text, TOML or Python) -> the typed value, validated. Camera fields raise
        :class:`~lineart.core.errors.CameraError`, the others :class:`OptionError` whose
        ``field`` attribute is this field's name (the studio shows the message beside it)."""
        try:
            return self._parse(value)
        except OptionError as exc:
            if self.group == "camera" and self.kind in ("float", "vec3"):
                raise CameraError(f"camera: {exc}") from None
            exc.field = self.name  # type: ignore[attr-defined]
            raise

    def _parse(self, value: Any) -> Any:
        label = self.flag if self.kind != "bool" else "--" + self.name.replace("_", "-")
        if value is None:
            return None
        if self.const is not None and isinstance(value, bool):  # hatch = true: the default spec
            return self.const if value else None
        if self.kind == "spec" and not isinstance(value, str):  # the API's parsed spec object
            return value
        if self.kind == "bool":
            return parse_bool(value, label)
        if self.kind in ("int", "float"):
            if (
                self.group == "camera"
                and self.kind == "float"
                and isinstance(value, float)
                and not math.isfinite(value)
            ):
                return value  # the camera says what is wrong with it
            x = parse_number(value, label, self.kind == "int")
            if (self.minimum is not None and x < self.minimum) or (self.maximum is not None and x > self.maximum):
                lo = "" if self.minimum is None else f"{self.minimum:g}"
                hi = "" if self.maximum is None else f"{self.maximum:g}"
                span = f"between {lo} and {hi}" if lo and hi else (f"{lo} or more" if lo else f"{hi} or less")
                raise OptionError(f"{label} must be {span}{' ' + self.unit if self.unit else ''}, got {value}")
            return x
        if self.kind == "choice":
            v = parse_text(value, label).strip().lower()
            assert self.choices is not None
            if v not in self.choices:
                raise OptionError(f"unknown {label.lstrip('-')} {value!r}: use one of {', '.join(self.choices)}")
            return v
        if self.kind == "vec3":
            return parse_floats(value, label, 3)
        if self.kind == "floats":
            return parse_floats(value, label)
        if self.kind == "size":
            return parse_size(value, label)
        if self.kind == "widths":
            return parse_widths(value, label) or None
        return parse_text(value, label)

    def to_json(self) -> dict[str, Any]:
        """The field for the studio's panel and the docs (JSON types only)."""
        default = list(self.default) if isinstance(self.default, tuple) else self.default
        return {
            "name": self.name,
            "group": self.group,
            "kind": self.kind,
            "default": default,
            "help": self.help,
            "flag": self.flag,
            "unit": self.unit,
            "choices": None if self.choices is None else list(self.choices),
            "minimum": self.minimum,
            "maximum": self.maximum,
            "commands": sorted(self.commands),
        }


_ALL = frozenset({"render", "batch", "vpype", "studio"})
_NO_BATCH = frozenset({"render", "vpype", "studio"})


def opt(default: Any, flag: str, group: str, kind: str, help: str, **more: Any) -> Any:
    """A dataclass field of :class:`Options` with its :class:`Field` as metadata (the name is
    filled in by :data:`FIELDS`)."""
    return dataclasses.field(
        default=default, metadata={"option": dict(flag=flag, group=group, kind=kind, help=help, **more)}
    )


#: The groups in the order the CLI help, the docs and the studio show them, with their labels.
GROUPS: dict[str, str] = {
    "camera": "Camera (docs/camera.md)",
    "input": "Input mesh",
    "lines": "Lines and visibility",
    "curves": "Smooth-surface curves",
    "tones": "Tones (cel shading)",
    "hatch": "Hatching",
    "style": "Line style",
    "page": "Page",
    "sheet": "Sheets of orthographic views",
    "plot": "Pen plotters",
    "output": "Output",
}

_VIEWS = tuple(NAMED_VIEWS)
_UP_AXES = ("x", "y", "z", "-x", "-y", "-z")


@dataclass(frozen=True)
class Options:
    """All options of one drawing (see the module docstring); defaults are lineart's."""

    # camera: a named, auto-framed view unless a camera file or an eye is given
    camera: str | None = opt(
        None,
        "--camera",
        "camera",
        "str",
        "camera file (JSON, docs/camera.md)",
        metavar="CAM.json",
        commands=frozenset({"render", "vpype"}),
    )
    view: str = opt(
        "iso",
        "--view",
        "camera",
        "choice",
        "named view, auto-framed on the bounding sphere",
        choices=_VIEWS,
        commands=_NO_BATCH,
    )  # batch: --views
    ortho: bool = opt(False, "--ortho", "camera", "bool", "orthographic named view")
    eye: tuple[float, float, float] | None = opt(
        None,
        "--eye",
        "camera",
        "vec3",
        "camera position x,y,z, world units (with --target, --up)",
        metavar="X,Y,Z",
        commands=_NO_BATCH,
    )
    target: tuple[float, float, float] | None = opt(
        None,
        "--target",
        "camera",
        "vec3",
        "point looked at x,y,z (default: bounding-box centre; needs --eye)",
        metavar="X,Y,Z",
        commands=_NO_BATCH,
    )
    up: tuple[float, float, float] | None = opt(
        None,
        "--up",
        "camera",
        "vec3",
        "world vector that appears up x,y,z (default: the up axis; needs --eye)",
        metavar="X,Y,Z",
        commands=_NO_BATCH,
    )
    fov_deg: float | None = opt(
        None, "--fov", "camera", "float", "vertical field of view (default 30)", unit="degrees"
    )  # the camera validates it (0 < fov < 180)
    ortho_height: float | None = opt(
        None,
        "--ortho-height",
        "camera",
        "float",
        "orthographic camera with --eye: world height of the image",
        unit="world units",
        commands=_NO_BATCH,
    )  # the camera validates it
    size: tuple[int, int] | None = opt(
        None, "--size", "camera", "size", "image size WIDTHxHEIGHT (default 1024x1024)", unit="px", metavar="WxH"
    )
    up_axis: str | None = opt(
        None,
        "--up-axis",
        "camera",
        "choice",
        "world up axis (default: z for STL/PLY/OFF, y for OBJ/glTF)",
        choices=_UP_AXES,
    )
    # input
    max_faces: int = opt(
        50_000_000,
        "--max-faces",
        "input",
        "int",
        "refuse meshes with more triangles (about 0.5 GB of memory per million)",
        minimum=1,
        metavar="N",
    )
    drop_nan: bool = opt(
        False,
        "--drop-nan",
        "input",
        "bool",
        "drop faces using NaN/infinite vertices (with a warning) instead of refusing the mesh",
    )
    seam_tol: float | None = opt(
        None,
        "--seam-tol",
        "input",
        "float",
        "stitching tolerance, fraction of the bounding-box diagonal (default 5e-4)",
        minimum=0.0,
    )
    threads: int | None = opt(
        None,
        "--threads",
        "input",
        "int",
        "at most N threads for ray casting, the per-view stages and numpy's BLAS (default: the cores, at most 4 "
        "for rays and stages; batch gives each worker its share)",
        minimum=1,
        metavar="N",
        commands=frozenset({"render", "vpype", "studio"}),
    )
    # lines
    crease_deg: float = opt(
        60.0,
        "--crease",
        "lines",
        "float",
        "crease angle between face normals (Blender's Line Art 120 is 60 here)",
        unit="degrees",
        minimum=0.0,
        maximum=180.0,
    )
    hidden: bool = opt(False, "--hidden", "lines", "bool", "also draw hidden lines, dashed, in a 'hidden' layer")
    max_qi: int | None = opt(
        None, "--max-qi", "lines", "int", "with --hidden: only lines behind at most N surfaces", minimum=0, metavar="N"
    )
    hidden_under_visible: bool = opt(
        False,
        "--keep-coincident-hidden",
        "lines",
        "bool",
        "with --hidden: keep hidden lines within about a pixel of a visible line "
        "(default: visible wins, as drafting convention and plotters want)",
    )
    intersections: bool = opt(
        True, "--no-intersections", "lines", "bool", "leave out the lines where surfaces pass through each other"
    )
    perceptual: bool = opt(
        True,
        "--no-perceptual",
        "lines",
        "bool",
        "keep every exactly visible edge, also those the image does not show as a line",
    )
    lines: bool = opt(True, "--no-lines", "lines", "bool", "leave the line layers out (tones or hatching only)")
    # curves
    contours: str = opt(
        "mesh",
        "--contours",
        "curves",
        "choice",
        "mesh silhouettes, or the smooth surface's contour in a 'contour' layer",
        choices=("mesh", "smooth"),
    )
    suggestive: bool = opt(False, "--suggestive", "curves", "bool", "suggestive contours, in a 'suggestive' layer")
    suggestive_threshold: float | None = opt(
        None,
        "--suggestive-threshold",
        "curves",
        "float",
        "suggestive-contour threshold (default 0.01; implies --suggestive)",
        minimum=0.0,
        metavar="T",
    )
    terminator: bool = opt(
        False,
        "--terminator",
        "curves",
        "bool",
        "light terminator: n.L iso-lines at the tone thresholds, in a 'terminator' layer",
    )
    terminator_levels: tuple[float, ...] | None = opt(
        None,
        "--terminator-levels",
        "curves",
        "floats",
        "n.L levels of the terminator lines (default: the tone thresholds; implies --terminator)",
        metavar="L,L",
    )
    smooth_deg: float | None = opt(
        None,
        "--smooth-angle",
        "curves",
        "float",
        "normals are interpolated across edges turning less than this (default 40 or --crease, whichever is smaller)",
        unit="degrees",
        minimum=0.0,
        maximum=180.0,
        metavar="DEG",
    )
    # tones
    tones: int | None = opt(
        None,
        "--tones",
        "tones",
        "int",
        "cel-shaded tone regions: the number of tones (default 3 when other tone options are given)",
        minimum=2,
        maximum=8,
        metavar="N",
    )
    light: tuple[float, float, float] | None = opt(
        None, "--light", "tones", "vec3", "world direction towards the light", metavar="X,Y,Z"
    )
    light_camera: tuple[float, float, float] | None = opt(
        None,
        "--light-camera",
        "tones",
        "vec3",
        "camera-frame direction towards the light: x right, y up, z to the viewer (default -0.5,0.6,0.8)",
        metavar="X,Y,Z",
    )
    thresholds: tuple[float, ...] | None = opt(
        None,
        "--thresholds",
        "tones",
        "floats",
        "ramp thresholds of n.L, e.g. 0.25,0.75 (default 0.5 for 2 tones)",
        metavar="T,T",
    )
    ramp: str | None = opt(
        None,
        "--ramp",
        "tones",
        "str",
        "1D ramp texture (e.g. 32x1 PNG): runs of equal texels are the tones",
        metavar="FILE.png",
    )
    smooth_tones: bool = opt(
        False, "--smooth-tones", "tones", "bool", "interpolated vertex normals: round iso-line tone boundaries"
    )
    cel_colors: str | None = opt(
        None,
        "--cel-colors",
        "tones",
        "str",
        "cel colour per tone, dark to light: greys or #rrggbb (default 0.4,0.7,1.0)",
        metavar="C,C,C",
    )
    ambient: float | None = opt(None, "--ambient", "tones", "float", "ambient intensity (default 0.8)", minimum=0.0)
    ambient_color: tuple[float, float, float] | None = opt(
        None, "--ambient-color", "tones", "vec3", "ambient colour (default 0.075,0.075,0.2)", metavar="R,G,B"
    )
    diffuse: float | None = opt(None, "--diffuse", "tones", "float", "diffuse intensity (default 1)", minimum=0.0)
    fill_tones: bool = opt(True, "--no-tones", "tones", "bool", "leave the filled tones layer out (e.g. hatching only)")
    # hatch
    hatch: str | None = opt(
        None,
        "--hatch",
        "hatch",
        "spec",
        "hatch-<tone> layers; SPEC e.g. shadow=4@45x,mid=6@45,highlight=none "
        "(spacing in px, or mm on a page; angle in degrees; x: cross-hatched)",
        metavar="SPEC",
        const="default",
    )
    # style
    style: str | None = opt(
        None, "--style", "style", "str", "line style: technical, ink, sketch, plotter, or a TOML file", metavar="STYLE"
    )
    seed: int | None = opt(
        None,
        "--seed",
        "style",
        "int",
        "random seed of sketchy strokes (default: the style's seed)",
        minimum=0,
        metavar="N",
    )
    stroke_widths: tuple[tuple[str, float], ...] | None = opt(
        None,
        "--stroke-width",
        "style",
        "widths",
        "per-layer widths, e.g. silhouette=1.5,crease=0.7 (px, or mm on a page)",
        metavar="LAYER=W,...",
    )
    # page
    page: str | None = opt(None, "--page", "page", "str", "page mode: A4 A3 A5 letter legal or WxHmm", metavar="PAGE")
    landscape: bool = opt(False, "--landscape", "page", "bool", "landscape page")
    margin_mm: float = opt(10.0, "--margin", "page", "float", "page margin", unit="mm", minimum=0.0, metavar="MM")
    fit: str = opt(
        "image",
        "--fit",
        "page",
        "choice",
        "fit the image rectangle or the drawing's bounds to the page",
        choices=("image", "content"),
    )
    scale: str | None = opt(
        None,
        "--scale",
        "page",
        "str",
        "drawing scale of orthographic views, e.g. 1:2 (world units taken as mm)",
        metavar="1:N",
    )
    # sheet
    sheet: str | None = opt(
        None,
        "--sheet",
        "sheet",
        "str",
        "several orthographic views on one page, e.g. front,top,right,iso",
        metavar="VIEWS",
    )
    projection: str = opt(
        "third",
        "--projection",
        "sheet",
        "choice",
        "sheet arrangement: first or third angle",
        choices=("first", "third"),
    )
    # plot
    plot: bool = opt(
        False,
        "--plot",
        "plot",
        "bool",
        "plot-ready output: page in mm (A4 unless --page), no segment twice, simplified, ordered paths",
    )
    simplify_mm: float = opt(
        0.05,
        "--simplify",
        "plot",
        "float",
        "with --plot: simplification tolerance (0: off)",
        unit="mm",
        minimum=0.0,
        metavar="MM",
    )
    min_length_mm: float = opt(
        0.0,
        "--min-length",
        "plot",
        "float",
        "with --plot: drop strokes shorter than this",
        unit="mm",
        minimum=0.0,
        metavar="MM",
    )
    min_stroke_mm: float = opt(
        0.5,
        "--min-stroke",
        "plot",
        "float",
        "with --plot: shorter strokes join a stroke whose end they touch; isolated dabs no "
        "longer than the pen go (0: off)",
        unit="mm",
        minimum=0.0,
        metavar="MM",
    )
    coincide_mm: float | None = opt(
        None,
        "--coincide",
        "plot",
        "float",
        "with --plot: a line within this of an earlier one is ink drawn twice and is cut (default: half the pen width)",
        unit="mm",
        minimum=0.0,
        metavar="MM",
    )
    pen_layers: bool = opt(
        False, "--pen-layers", "plot", "bool", "with --plot: numbered pen layers (1-silhouette, 2-crease ...)"
    )
    pens: str | None = opt(
        None,
        "--pens",
        "plot",
        "str",
        "with --plot: line types to pens, e.g. silhouette=1,border=1,crease=2,hatch-*=3",
        metavar="MAP",
    )
    optimize: bool = opt(True, "--no-optimize", "plot", "bool", "with --plot: keep the pipeline's path order")
    dedupe: bool = opt(True, "--no-dedupe", "plot", "bool", "with --plot: keep segments that several layers draw")
    device: str = opt(
        "hp7475a",
        "--device",
        "plot",
        "str",
        "plotter for .hpgl outputs (vpype's configs)",
        commands=frozenset({"render", "batch"}),
    )
    # output
    precision: int = opt(
        3, "--precision", "output", "int", "decimals of coordinates", minimum=0, maximum=9, metavar="N"
    )
    dxf_tone_fills: bool = opt(
        True,
        "--no-dxf-fills",
        "output",
        "bool",
        "with a .dxf output: lines only (no tone regions as solid hatches)",
        commands=frozenset({"render", "batch"}),
    )

    # ---------------------------------------------------------------- construction
    def __post_init__(self) -> None:
        for f in FIELDS:
            object.__setattr__(self, f.name, f.parse(getattr(self, f.name)))
        if self.page is not None:
            self.page_spec()  # validates page, margin and fit together
        if self.eye is None:
            for name in ("target", "up", "ortho_height"):
                if getattr(self, name) is not None:
                    raise OptionError(f"--{name.replace('_', '-')} needs --eye (or use --camera / --view)")
        if self.camera is not None and self.eye is not None:
            raise OptionError("give either --camera or --eye, not both")
        if self.eye is not None and self.ortho and self.ortho_height is None:
            raise OptionError("--ortho with --eye needs --ortho-height (the world height of the image)")
        if self.up_axis is not None:
            up_axis_rotation(self.up_axis)
        if not self.lines and not self.tones_requested():
            raise OptionError("--no-lines leaves nothing to draw: add tones (--tones, --hatch ...)")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, base: Options | None = None, where: str = "") -> Options:
        """Options from a table (keyword names, or flags without ``--``; ``-`` or ``_``), over
        ``base`` (default: lineart's defaults). Unknown keys and bad values raise
        :class:`OptionError` (prefixed with ``where``)."""
        changes: dict[str, Any] = {}
        for key, value in values.items():
            name = canonical_name(key)
            if name not in _BY_NAME:
                known = ", ".join(sorted(_BY_NAME))
                raise OptionError(f"{where + ': ' if where else ''}unknown option {key!r} (known: {known})")
            changes[name] = value
        try:
            return dataclasses.replace(base or cls(), **changes)
        except OptionError as exc:
            if not where:
                raise
            err = OptionError(f"{where}: {exc}")
            err.field = getattr(exc, "field", None)  # type: ignore[attr-defined]
            raise err from None

    def replace(self, **changes: Any) -> Options:
        """A copy with ``changes`` (keyword names), validated."""
        return Options.from_mapping(changes, base=self)

    # ---------------------------------------------------------------- queries
    def changed(self, groups: Iterable[str] | None = None) -> dict[str, Any]:
        """The fields that differ from the defaults (JSON types), in declaration order;
        ``groups``: only fields of these groups."""
        keep = None if groups is None else set(groups)
        out: dict[str, Any] = {}
        for f in FIELDS:
            v = getattr(self, f.name)
            if v != f.default and (keep is None or f.group in keep):
                out[f.name] = [list(x) if isinstance(x, tuple) else x for x in v] if isinstance(v, tuple) else v
        return out

    def tones_requested(self) -> bool:
        """Any tone or hatching option given (tones are drawn)."""
        return any(
            getattr(self, f.name) != f.default
            for f in FIELDS
            if f.group in ("tones", "hatch") and f.name != "fill_tones"
        )

    def page_spec(self) -> Page | None:
        """The page (None: pixel mode) of ``--page``, ``--landscape``, ``--margin``, ``--fit``."""
        if self.page is None:
            return None
        return Page.parse(self.page, landscape=self.landscape, margin_mm=self.margin_mm, fit=self.fit)

    def command_line(self, mesh: str, output: str) -> list[str]:
        """The ``lineart render`` argv that makes this drawing (only non-default options)."""
        argv = ["lineart", "render", mesh, "-o", output]
        for f in FIELDS:
            v = getattr(self, f.name)
            if v == f.default or "render" not in f.commands:
                continue
            if f.kind == "bool":
                argv.append(f.flag)
            elif f.kind in ("vec3", "floats"):
                argv += [f.flag, ",".join(f"{x:g}" for x in v)]
            elif f.kind == "size":
                argv += [f.flag, f"{v[0]}x{v[1]}"]
            elif f.kind == "widths":
                argv += [f.flag, ",".join(f"{k}={w:g}" for k, w in v)]
            else:
                argv += [f.flag, f"{v:g}" if isinstance(v, float) else str(v)]
        return argv


def _fields() -> tuple[Field, ...]:
    out = []
    for f in dataclasses.fields(Options):
        meta = dict(f.metadata["option"])
        out.append(Field(name=f.name, default=f.default, **meta))
    return tuple(out)


#: Every option, in declaration order.
FIELDS: tuple[Field, ...] = _fields()
_BY_NAME: dict[str, Field] = {f.name: f for f in FIELDS}
#: Flag spellings accepted in tables too (``crease = 40`` in a jobs file, as ``--crease 40``).
_ALIASES: dict[str, str] = {
    f.flag.lstrip("-").replace("-", "_"): f.name
    for f in FIELDS
    if not f.flag.startswith("--no-") and f.flag.lstrip("-").replace("-", "_") != f.name
}

#: The defaults, for comparisons.
DEFAULTS = Options()


def canonical_name(key: str) -> str:
    """The field name of a key: a field name, or a flag with or without ``--`` (``crease``,
    ``--smooth-angle``); ``-`` and ``_`` alike. Unknown keys are returned normalized."""
    k = str(key).strip().lstrip("-").replace("-", "_")
    return _ALIASES.get(k, k)


def field(name: str) -> Field:
    """The :class:`Field` called ``name`` (``KeyError`` if none)."""
    return _BY_NAME[name]


def schema(command: str = "studio") -> list[dict[str, Any]]:
    """The options ``command`` offers, grouped: ``[{"name", "label", "fields": [...]}, ...]``."""
    groups = []
    for key, label in GROUPS.items():
        fields = [f.to_json() for f in FIELDS if f.group == key and command in f.commands]
        if fields:
            groups.append({"name": key, "label": label, "fields": fields})
    return groups


# ------------------------------------------------------------------------------- argparse
def add_arguments(
    parser: argparse.ArgumentParser, command: str, *, groups: Iterable[str] | None = None, names: Iterable[str] = ()
) -> None:
    """Add the flags of ``command`` to ``parser``, one argument group per option group (only
    ``groups``, if given, plus the fields in ``names``). Values are parsed by
    :func:`from_namespace`, so argparse stores the raw text and every flag defaults to None
    ("not given"), so that given values can override a jobs file."""
    only = None if groups is None else set(groups)
    extra = set(names)
    for key, label in GROUPS.items():
        fields = [
            f
            for f in FIELDS
            if f.group == key and command in f.commands and (only is None or key in only or f.name in extra)
        ]
        if not fields:
            continue
        group = parser.add_argument_group(label)
        for f in fields:
            dest = f"opt_{f.name}"
            notes = [f.unit] if f.unit and f.unit not in f.help else []
            if f.kind == "bool":
                value = not f.default  # the flag sets the non-default value
                group.add_argument(f.flag, dest=dest, action="store_const", const=value, default=None, help=f.help)
                continue
            metavar = f.metavar or f.flag.lstrip("-").replace("-", "_").upper()
            shown = f.default if f.default is not None and not isinstance(f.default, tuple) else None
            if shown is not None and "default" not in f.help:
                notes.append(f"default {shown:g}" if isinstance(shown, float) else f"default {shown}")
            help_text = f.help + (f" ({', '.join(notes)})" if notes else "")
            kwargs: dict[str, Any] = {"dest": dest, "default": None, "help": help_text, "metavar": metavar}
            if f.kind == "choice":  # checked by Options, with the message every front end gives
                kwargs["metavar"] = "{" + ",".join(f.choices or ()) + "}"
            if f.const is not None:
                kwargs.update(nargs="?", const=f.const)
            action = group.add_argument(f.flag, **kwargs)
            action.option_default = f.default  # type: ignore[attr-defined]  # shown by the docs' CLI page


def from_namespace(args: argparse.Namespace, *, base: Options | None = None, where: str = "") -> Options:
    """The options given on a command line built by :func:`add_arguments`, over ``base``."""
    given = {k[4:]: v for k, v in vars(args).items() if k.startswith("opt_") and v is not None}
    return Options.from_mapping(given, base=base, where=where)


__all__ = [
    "Options",
    "Field",
    "FIELDS",
    "GROUPS",
    "DEFAULTS",
    "field",
    "canonical_name",
    "schema",
    "add_arguments",
    "from_namespace",
    "parse_size",
    "parse_widths",
]
