"""The studio's kept renderers: one :class:`lineart.Renderer` (one Embree scene) and one worker
thread per mesh, where a newer render request supersedes an older one.

Two functions here stand in for the options model (``lineart.options``) until it lands:
:func:`_options_schema` (the panel's groups and fields) and :func:`_make_drawing` (options to a
drawing and its SVG texts). Both drive the ``lineart render`` command line's own parser and
helpers, so the studio validates with the CLI's messages and its drawings are byte-identical to
``lineart render --camera CAM.json ...``. Everything else in the studio depends only on them.
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import json
import shlex
import threading
import time
import traceback
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import lineart
from lineart.errors import LineartError, OptionError

#: Largest image the studio renders, pixels per side and in total.
MAX_SIDE = 8192
MAX_PIXELS = 4096 * 4096
#: Longest a request waits for its render before the server answers 503 (seconds).
RENDER_TIMEOUT_S = 600.0

# ------------------------------------------------------------------ options adapter (to replace)
# Panel groups, in order: (name, label, render-parser dests). Options of `lineart render` not
# listed (camera, input, output file, sheets, --compare ...) are not panel options: the camera is
# the viewport's, the mesh is loaded once.
_GROUPS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("lines", "Lines: crease, hidden and QI",
     ("crease", "hidden", "max_qi", "intersections", "no_lines")),
    ("curves", "Contours: smooth, suggestive, terminator",
     ("contours", "suggestive", "suggestive_threshold", "terminator", "smooth_deg")),
    ("tones", "Tones and light",
     ("tones", "light_camera", "light", "thresholds", "smooth_tones", "cel_colors", "ambient", "ambient_color",
      "diffuse", "no_tones")),
    ("hatch", "Hatching", ("hatch",)),
    ("style", "Line style", ("style", "stroke_width")),
    ("page", "Page", ("page", "landscape", "margin", "fit", "scale")),
    ("plot", "Plotter", ("plot", "simplify", "min_length", "pen_layers", "pens", "no_optimize", "no_dedupe")),
    ("output", "Output", ("precision",)),
)
_LIMITS: dict[str, tuple[float | None, float | None]] = {
    "crease": (0.0, 180.0), "max_qi": (0, None), "suggestive_threshold": (0.0, None), "smooth_deg": (0.0, 180.0),
    "tones": (2, 8), "ambient": (0.0, None), "diffuse": (0.0, None), "margin": (0.0, None),
    "simplify": (0.0, None), "min_length": (0.0, None), "precision": (0, 12),
}
_VEC3 = frozenset({"light", "light_camera", "ambient_color"})
_PAGE_SIZES = ("A4", "A3", "A5", "letter", "legal")


_BUILDING = threading.local()


def building_render_parser() -> bool:
    """True while :func:`_render_parser` builds the CLI parser (the studio subcommand, which
    copies the render options, is then left out)."""
    return bool(getattr(_BUILDING, "active", False))


def _render_parser() -> argparse.ArgumentParser:
    """The ``lineart render`` subparser, raising :class:`OptionError` instead of exiting."""
    from lineart import cli

    _BUILDING.active = True
    try:
        root = cli.build_parser()
    finally:
        _BUILDING.active = False
    sub = next(a for a in root._actions if isinstance(a, argparse._SubParsersAction))
    parser = sub.choices["render"]

    def error(message: str) -> None:
        raise OptionError(message)

    parser.error = error  # type: ignore[method-assign]
    return parser


def _panel_actions() -> dict[str, argparse.Action]:
    parser = _render_parser()
    return {a.dest: a for a in parser._actions if a.option_strings}


def _unit(dest: str, action: argparse.Action) -> str:
    text = f"{action.help or ''} {action.metavar or ''}"
    if "degrees" in text or dest == "smooth_deg":
        return "degrees"
    if "MM" in str(action.metavar) or ", mm" in text or dest == "margin":
        return "mm"
    if "px" in text:
        return "px"
    return ""


def _kind(dest: str, action: argparse.Action) -> str:
    if isinstance(action, (argparse._StoreTrueAction, argparse.BooleanOptionalAction)):
        return "bool"
    if dest in _VEC3:
        return "vec3"
    if action.nargs == "?":
        return "flag_str"  # off, on (the const) or a value
    if action.choices:
        return "choice"
    if action.type is int:
        return "int"
    if action.type is float:
        return "float"
    return "str"


def _options_schema() -> list[dict[str, Any]]:
    """The panel's option groups, in the shape of ``lineart.options.schema()``: a list of
    ``{"name", "label", "fields": [{"name", "group", "flag", "kind", "default", "choices",
    "unit", "help", "minimum", "maximum"}]}``, built from the ``lineart render`` parser.
    (Adapter: to be replaced by ``lineart.options.schema()``.)"""
    from lineart.styles import PRESETS

    actions = _panel_actions()
    groups = []
    for gname, label, dests in _GROUPS:
        fields = []
        for dest in dests:
            a = actions[dest]
            flag = max(a.option_strings, key=len)
            if isinstance(a, argparse.BooleanOptionalAction):
                flag = next(s for s in a.option_strings if not s.startswith("--no-"))
            lo, hi = _LIMITS.get(dest, (None, None))
            choices = list(a.choices) if a.choices else None
            if dest == "style":
                choices = list(PRESETS)
            elif dest == "page":
                choices = list(_PAGE_SIZES)
            default = a.default
            if isinstance(a, argparse.BooleanOptionalAction):
                default = bool(a.default)
            elif isinstance(a, argparse._StoreTrueAction):
                default = False
            fields.append({
                "name": dest, "group": gname, "flag": flag, "kind": _kind(dest, a), "default": default,
                "choices": choices, "unit": _unit(dest, a), "help": (a.help or "").replace("%%", "%"),
                "minimum": lo, "maximum": hi,
            })
        groups.append({"name": gname, "label": label, "fields": fields})
    return groups


def _field_index() -> dict[str, dict[str, Any]]:
    return {f["name"]: f for g in options_schema() for f in g["fields"]}


def command_arguments(options: dict[str, Any]) -> list[str]:
    """The ``lineart render`` flags of an options mapping ``{field name: value}`` (values as
    the panel sends them: bools, numbers, strings; vec3 as a list or ``"x,y,z"``). Fields at
    their default give no flag; flags come in the panel's order. Raises :class:`OptionError` for an unknown field or bad value type."""
    if not isinstance(options, dict):
        raise OptionError("options must be a JSON object")
    fields = _field_index()
    for name in options:
        if name not in fields:
            raise OptionError(f"unknown option {name!r}")
    argv: list[str] = []
    for name, f in fields.items():  # the panel's order, whatever the mapping's
        if name not in options:
            continue
        value = options[name]
        if value is None or value == "" or value == f["default"]:
            continue
        flag = f["flag"]
        if f["kind"] == "bool":
            if not isinstance(value, bool):
                raise OptionError(f"{flag} must be true or false, got {value!r}")
            argv.append(flag if value else "--no-" + flag[2:])
            continue
        if f["kind"] == "flag_str":
            if value is True:
                argv.append(flag)
                continue
            if value is False:
                continue
        if isinstance(value, bool):
            raise OptionError(f"{flag} needs a value, got {value!r}")
        if isinstance(value, (list, tuple)):
            value = ",".join(_num(v) for v in value)
        elif isinstance(value, float):
            value = _num(value)
        elif not isinstance(value, (str, int)):
            raise OptionError(f"{flag} got a value of the wrong type: {value!r}")
        text = str(value)
        if "\n" in text or "\x00" in text:
            raise OptionError(f"{flag} must be one line")
        argv.append(f"{flag}={text}" if text.startswith("-") else flag)
        if not text.startswith("-"):
            argv.append(text)
    return argv


def _num(v: Any) -> str:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise OptionError(f"not a number: {v!r}") from None
    return repr(float(v)) if isinstance(v, float) and not float(v).is_integer() else str(int(v))


def command_line(mesh: str, options: dict[str, Any], camera_file: str = "camera.json",
                 output: str = "drawing.svg") -> str:
    """The equivalent ``lineart render ...`` command (one shell line): the mesh, ``-o output``,
    ``--camera camera_file`` and the options' flags."""
    argv = ["lineart", "render", mesh, "-o", output, "--camera", camera_file, *command_arguments(options)]
    return shlex.join(argv)


@dataclass
class Plan:
    """Validated options of one render: the parsed ``lineart render`` arguments and what the
    CLI derives from them before drawing (page, widths, style, tone options)."""

    args: argparse.Namespace
    page: Any
    widths: dict[str, float] | None
    line_style: Any
    tone_opts: Any
    plot: bool
    key: str


def plan(mesh_path: str, options: dict[str, Any], style_dir: Path | None = None) -> Plan:
    """Validate an options mapping the way ``lineart render`` does (same parser, same helpers,
    same messages). A ``style`` given as ``{"name": ..., "toml": TEXT}`` (an uploaded file) is
    written into ``style_dir`` and used by path. Raises :class:`OptionError`."""
    from lineart import cli
    from lineart.svg import Page

    options = dict(options or {})
    style = options.get("style")
    if isinstance(style, dict):
        options["style"] = _store_style(style, style_dir)
    argv = ["render", mesh_path, "-o", "drawing.svg", "--camera", "camera.json", *command_arguments(options)]
    parser = _render_parser()
    args = parser.parse_args(argv[1:])
    args.command = "render"
    page = Page.parse(args.page, landscape=args.landscape, margin_mm=args.margin, fit=args.fit) if args.page else None
    widths = cli._widths(args.stroke_width) if args.stroke_width else None
    line_style = None
    if args.style:
        from lineart.styles import load as load_style

        line_style = load_style(args.style)
    plot = bool(args.plot)
    if page is None and (plot or args.scale):
        page = Page.parse("A4", landscape=args.landscape, margin_mm=args.margin, fit=args.fit)
    if plot and args.hatch is not None:
        args.no_tones = True
    tone_opts = cli._tone_options(args, page)
    if args.precision < 0 or args.precision > 12:
        raise OptionError(f"--precision must be between 0 and 12, got {args.precision}")
    key = json.dumps(options, sort_keys=True, default=str)
    return Plan(args=args, page=page, widths=widths, line_style=line_style, tone_opts=tone_opts, plot=plot, key=key)


def _store_style(style: dict[str, Any], style_dir: Path | None) -> str:
    text = style.get("toml")
    if not isinstance(text, str) or style_dir is None:
        raise OptionError("style must be a preset name or an uploaded .toml file")
    from lineart.styles import Style

    Style.from_toml(text)  # validate before writing
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]
    path = style_dir / f"style-{digest}.toml"
    if not path.exists():
        from lineart._io import atomic_write_text

        atomic_write_text(path, text)
    return str(path)


def _make_drawing(renderer: lineart.Renderer, camera: lineart.Camera, p: Plan) -> Any:
    """Draw ``camera`` with the options of ``p`` as ``lineart render`` would (before the page
    layout): the :class:`lineart.Drawing`, its settings holding the CLI's job hash.
    (Adapter: to be replaced by ``lineart.make(renderer, camera, options)``.)"""
    from lineart import cli
    from lineart.plot import scaled_tone_options

    args = p.args
    drawing = renderer.render(camera, crease_deg=args.crease, hidden=args.hidden, max_qi=args.max_qi,
                              tones=scaled_tone_options(p.tone_opts, camera, args.scale), lines=not args.no_lines,
                              style=p.line_style, **cli._curve_kwargs(args))
    drawing.settings["job_hash"] = cli._render_job_hash(args, camera)
    return drawing


def shown_svg(drawing: Any, p: Plan) -> str:
    """The SVG the studio overlays: pixel mode, in the camera's pixels. Without page or plot
    options this is byte for byte what ``lineart render`` writes."""
    return drawing.svg_string(precision=p.args.precision, stroke_widths=p.widths)


def final_svg(drawing: Any, p: Plan) -> str:
    """The SVG ``lineart render`` writes for these options: on the page and plot-ready when the
    options ask for it, else the shown SVG."""
    args = p.args
    if p.plot:
        from lineart.plot import prepare

        d = prepare(drawing, p.page, scale=args.scale, simplify_mm=args.simplify, min_length_mm=args.min_length,
                    pen_layers=args.pen_layers, pens=args.pens, optimize=not args.no_optimize,
                    dedupe_segments=not args.no_dedupe, widths_mm=p.widths, precision=args.precision,
                    style=p.line_style if p.line_style is not None else "plotter")
        return d.svg_string(page=p.page, precision=args.precision, stroke_widths=p.widths)
    if args.scale:
        from lineart.plot import on_page

        return on_page(drawing, p.page, scale=args.scale).svg_string(
            page=p.page, precision=args.precision, stroke_widths=p.widths)
    return drawing.svg_string(page=p.page, precision=args.precision, stroke_widths=p.widths)


# ------------------------------------------------------------------------------- cameras
def camera_from_request(data: Any) -> lineart.Camera:
    """A :class:`lineart.Camera` from a request's ``CAMERA.md`` dict, with the studio's image
    size bounds (:data:`MAX_SIDE`, :data:`MAX_PIXELS`). Raises :class:`lineart.CameraError`."""
    cam = lineart.Camera.from_dict(data)
    if cam.width > MAX_SIDE or cam.height > MAX_SIDE or cam.width * cam.height > MAX_PIXELS:
        raise lineart.CameraError(f"image {cam.width}x{cam.height} is too large for the studio "
                                  f"(at most {MAX_SIDE} pixels a side and {MAX_PIXELS} in all)")
    return cam


# ------------------------------------------------------------------------------- render jobs
class Superseded(Exception):
    """A render request that a newer one for the same mesh replaced."""


@dataclass
class _Job:
    camera: lineart.Camera
    plan: Plan
    generation: int = 0
    done: threading.Event = field(default_factory=threading.Event)
    result: Any = None
    error: BaseException | None = None
    superseded: bool = False
    seconds: float = 0.0


@dataclass
class Result:
    """One finished render: the drawing, its plan and camera, the shown SVG, render seconds."""

    drawing: Any
    plan: Plan
    camera: lineart.Camera
    svg: str
    seconds: float
    generation: int


class MeshSlot:
    """One mesh of the session: its path, kept Renderer and render worker thread.

    :meth:`render` blocks until its drawing is done; a newer call supersedes an older one
    (a waiting one at once, a running one when it finishes: its result is discarded)."""

    def __init__(self, index: int, path: str, renderer: lineart.Renderer, style_dir: Path | None = None) -> None:
        self.index = index
        self.path = path
        self.renderer = renderer
        self.style_dir = style_dir
        self.generation = 0
        self._cond = threading.Condition()
        self._pending: _Job | None = None
        self._closed = False
        self._cache: OrderedDict[str, Result] = OrderedDict()
        self._thread = threading.Thread(target=self._work, name=f"lineart-studio-mesh-{index}", daemon=True)
        self._thread.start()
        self._geometry: bytes | None = None

    # -- geometry for the browser
    @property
    def centre(self) -> np.ndarray:
        lo, hi = self.renderer.mesh.bounds
        return (np.asarray(lo, dtype=np.float64) + np.asarray(hi, dtype=np.float64)) / 2.0

    def geometry(self) -> bytes:
        """The cleaned mesh as ``b"LAM1" + uint32 V + uint32 F + float32 (V, 3) positions
        relative to :attr:`centre` + uint32 (F, 3) indices``, little-endian."""
        if self._geometry is None:
            mesh = self.renderer.mesh
            v = (np.asarray(mesh.vertices, dtype=np.float64) - self.centre).astype("<f4")
            f = np.asarray(mesh.faces).astype("<u4")
            head = b"LAM1" + np.array([len(v), len(f)], dtype="<u4").tobytes()
            self._geometry = head + v.tobytes() + f.tobytes()
        return self._geometry

    def info(self) -> dict[str, Any]:
        mesh = self.renderer.mesh
        lo, hi = mesh.bounds
        return {"index": self.index, "name": Path(self.path).name, "path": self.path,
                "faces": int(mesh.n_faces), "vertices": int(len(mesh.vertices)), "up_axis": mesh.up_axis,
                "up": [float(x) for x in self.renderer.camera(view="front").up],
                "bounds": [[float(x) for x in lo], [float(x) for x in hi]],
                "centre": [float(x) for x in self.centre], "warnings": list(self.renderer.warnings)}

    def view(self, name: str, size: tuple[int, int], ortho: bool = False, fov_deg: float | None = None) -> lineart.Camera:
        """A named view, framed as ``lineart render --view``."""
        cam = self.renderer.camera(view=name, size=size, ortho=ortho, fov_deg=fov_deg)
        return camera_from_request(cam.to_dict())

    # -- rendering
    def render(self, camera: lineart.Camera, p: Plan, timeout: float = RENDER_TIMEOUT_S) -> Result:
        """Draw ``camera`` with plan ``p`` on this mesh's worker. Raises :class:`Superseded`
        when a newer request replaced this one, the render's own error otherwise."""
        key = self._key(camera, p)
        job = _Job(camera, p)
        with self._cond:
            self.generation += 1
            job.generation = self.generation
            hit = self._cache.get(key)
            if hit is not None:
                self._cache.move_to_end(key)
                if self._pending is not None:
                    self._pending.superseded = True
                    self._pending.done.set()
                    self._pending = None
                return Result(hit.drawing, hit.plan, hit.camera, hit.svg, 0.0, job.generation)
            if self._pending is not None:  # a waiting older request: replaced right away
                self._pending.superseded = True
                self._pending.done.set()
            self._pending = job
            self._cond.notify()
        if not job.done.wait(timeout):
            raise LineartError(f"the render took longer than {timeout:g} s")
        if job.superseded:
            raise Superseded()
        if job.error is not None:
            raise job.error
        return job.result

    def cached(self, camera: lineart.Camera, p: Plan) -> Result | None:
        with self._cond:
            return self._cache.get(self._key(camera, p))

    @staticmethod
    def _key(camera: lineart.Camera, p: Plan) -> str:
        return json.dumps(camera.to_dict(), sort_keys=True) + "|" + p.key

    def _work(self) -> None:
        while True:
            with self._cond:
                while self._pending is None and not self._closed:
                    self._cond.wait()
                if self._closed:
                    return
                job = self._pending
                self._pending = None
            t = time.perf_counter()
            try:
                drawing = _make_drawing(self.renderer, job.camera, job.plan)
                svg = shown_svg(drawing, job.plan)
                job.seconds = time.perf_counter() - t
                job.result = Result(drawing, job.plan, job.camera, svg, job.seconds, job.generation)
            except LineartError as exc:
                job.error = exc
            except Exception as exc:  # a bug in one render must not stop the worker
                traceback.print_exc()
                job.error = RuntimeError(f"render failed: {type(exc).__name__}: {exc}")
            with self._cond:
                if job.result is not None:
                    self._cache[self._key(job.camera, job.plan)] = job.result
                    while len(self._cache) > 4:
                        self._cache.popitem(last=False)
                if job.generation != self.generation:
                    job.superseded = True
            job.done.set()

    def close(self) -> None:
        with self._cond:
            self._closed = True
            if self._pending is not None:
                self._pending.superseded = True
                self._pending.done.set()
                self._pending = None
            self._cond.notify_all()


class Session:
    """The meshes of one studio server, each with its kept Renderer and worker."""

    def __init__(self, meshes: list[Any], *, up_axis: str | None = None, initial: dict[str, Any] | None = None,
                 style_dir: Path | None = None) -> None:
        if not meshes:
            raise OptionError("lineart studio needs at least one mesh")
        self.style_dir = style_dir
        self.slots: list[MeshSlot] = []
        for i, source in enumerate(meshes):
            renderer = source if isinstance(source, lineart.Renderer) else lineart.Renderer(source, up_axis=up_axis)
            _ = renderer.occluder  # build the Embree scene now, not on the first render
            path = str(source) if isinstance(source, (str, Path)) else f"{renderer.mesh.name or f'mesh{i}'}"
            self.slots.append(MeshSlot(i, path, renderer, style_dir))
        self.initial = dict(initial or {})
        init = self.initial
        if "options" in init:
            plan(self.slots[0].path, init["options"], style_dir)  # refuse bad start options now

    def slot(self, index: Any) -> MeshSlot:
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(self.slots):
            raise OptionError(f"mesh must be an index from 0 to {len(self.slots) - 1}, got {index!r}")
        return self.slots[index]

    def close(self) -> None:
        for s in self.slots:
            s.close()


def options_schema() -> list[dict[str, Any]]:
    """The panel's option groups (see :func:`_options_schema`), deep-copied."""
    return copy.deepcopy(_SCHEMA_CACHE.setdefault("schema", _options_schema()))


_SCHEMA_CACHE: dict[str, Any] = {}
