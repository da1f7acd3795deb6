"""The studio's kept renderers: one :class:`lineart.recipe.Renderer` (one Embree scene) and one
worker thread per mesh, where a newer render request supersedes an older one.

The options are :mod:`lineart.options`'s: the panel is :func:`lineart.options.schema` (the
groups a single view can show), a request's options are parsed by
:meth:`~lineart.options.Options.from_mapping` over the session's start options, and every
drawing is :func:`lineart.recipe.make` of them, so the page shows what ``lineart render
--camera CAM.json ...`` (:meth:`~lineart.options.Options.command_line`) writes.
"""

from __future__ import annotations

import hashlib
import json
import shlex
import threading
import time
import traceback
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lineart import options as _options
from lineart.core.camera import Camera
from lineart.core.errors import CameraError, LineartError, OptionError
from lineart.drawing import Drawing
from lineart.options import DEFAULTS, Options
from lineart.recipe import Renderer, check, make

#: Largest image the studio renders, pixels per side and in total.
MAX_SIDE = 8192
MAX_PIXELS = 4096 * 4096
#: Longest a request waits for its render before the server answers 503 (seconds).
RENDER_TIMEOUT_S = 600.0
#: Image size of the start camera when the command line gives no ``--size`` (pixels).
START_SIZE = (800, 600)

#: The option groups of the side panel. Not in it: the camera (the viewport's), the input
#: options (the meshes are loaded once, at start-up) and sheets (several views on one page).
PANEL_GROUPS = ("lines", "curves", "tones", "hatch", "style", "page", "plot", "output")
#: Options naming files: a request may only repeat the value the studio was started with
#: (the server opens no path a request names; an uploaded style is stored by the server).
_PATH_FIELDS = ("ramp", "style")


# ------------------------------------------------------------------------------- options
def panel_schema() -> list[dict[str, Any]]:
    """The panel's groups: :func:`lineart.options.schema` ``("studio")`` restricted to
    :data:`PANEL_GROUPS`; each field also says its ``const`` (the value of the bare flag, e.g.
    ``--hatch``) and the style field its ``presets``."""
    from lineart.style.presets import PRESETS

    groups = [g for g in _options.schema("studio") if g["name"] in PANEL_GROUPS]
    for g in groups:
        for f in g["fields"]:
            f["const"] = _options.field(f["name"]).const
            if f["name"] == "style":
                f["presets"] = list(PRESETS)
    return groups


_PANEL_NAMES = frozenset(f["name"] for g in panel_schema() for f in g["fields"])
_ALL_NAMES = frozenset(f.name for f in _options.FIELDS)


def panel_values(options: Options) -> dict[str, Any]:
    """The panel fields of ``options`` that differ from the defaults (JSON types)."""
    return options.changed(groups=PANEL_GROUPS)


def input_options(options: Options) -> Options:
    """Only what loads the meshes of ``options`` (the input options and the world ``up_axis``),
    over the defaults: the base every request's options are parsed over."""
    keep = options.changed(groups=("input",))
    if options.up_axis is not None:
        keep["up_axis"] = options.up_axis
    return DEFAULTS.replace(**keep)


def parse_request(
    values: Any, base: Options, allowed_paths: Mapping[str, set[str]] | None = None, style_dir: Path | None = None
) -> Options:
    """A request's panel values (``{field name: value}``, as the page sends them) parsed over
    ``base`` by :meth:`Options.from_mapping` and checked by :func:`lineart.recipe.check`. A
    ``style`` given as ``{"name": ..., "toml": TEXT}`` (an uploaded file) is stored in
    ``style_dir`` and used by path; other file options must be the ones in ``allowed_paths``.
    Raises :class:`OptionError` whose ``field`` attribute names the option to blame (or None)."""
    if not isinstance(values, Mapping):
        raise OptionError("options must be a JSON object")
    given: dict[str, Any] = {}
    for key, value in values.items():
        name = _options.canonical_name(key)
        if name not in _ALL_NAMES:
            raise _blamed(OptionError(f"unknown option {key!r}"), None)
        if name not in _PANEL_NAMES:
            raise _blamed(
                OptionError(
                    f"option {key!r} is not one of the studio's panel options "
                    "(camera and input options are given when it starts)"
                ),
                None,
            )
        given[name] = value
    if isinstance(given.get("style"), Mapping):
        given["style"] = store_style(given["style"], style_dir)
    allowed = allowed_paths or {}
    for name in _PATH_FIELDS:
        value = given.get(name)
        if (
            value is not None
            and not (name == "style" and _is_preset_or_stored(value, style_dir))
            and value not in allowed.get(name, set())
        ):
            raise _blamed(
                OptionError(
                    f"{_options.field(name).flag} {value!r}: the studio only opens the files it was "
                    "started with" + (" (upload a style file in the panel)" if name == "style" else "")
                ),
                name,
            )
    try:
        opts = Options.from_mapping(given, base=base)
        check(opts)
    except OptionError as exc:
        raise _blamed(exc, getattr(exc, "field", None) or _culprit(given, base)) from None
    return opts


def _blamed(exc: OptionError, name: str | None) -> OptionError:
    exc.field = name  # type: ignore[attr-defined]
    return exc


def _culprit(given: dict[str, Any], base: Options) -> str | None:
    """For an error no single field raised (a page, a hatch spec, a style file, two options
    together): the first given option whose removal makes the options valid."""
    for name in given:
        rest = {k: v for k, v in given.items() if k != name}
        try:
            check(Options.from_mapping(rest, base=base))
        except LineartError:
            continue
        return name
    return None


def _is_preset_or_stored(value: Any, style_dir: Path | None) -> bool:
    from lineart.style.presets import PRESETS

    if not isinstance(value, str):
        return False
    if value in PRESETS:
        return True
    return style_dir is not None and Path(value).parent == style_dir and Path(value).name.startswith("style-")


def store_style(style: Mapping[str, Any], style_dir: Path | None) -> str:
    """Write an uploaded style (``{"name", "toml"}``) into ``style_dir``, named by its content's
    hash, after parsing it; returns its path. Raises :class:`OptionError`."""
    text = style.get("toml")
    if not isinstance(text, str) or style_dir is None:
        raise _blamed(OptionError("style must be a preset name or an uploaded .toml file"), "style")
    from lineart.core.atomic import atomic_write_text
    from lineart.style.model import LineStyle

    try:
        LineStyle.from_toml(text)  # validated before it is written
    except LineartError as exc:
        raise _blamed(OptionError(f"style {style.get('name') or 'file'}: {exc}"), "style") from None
    path = style_dir / f"style-{hashlib.sha256(text.encode('utf-8')).hexdigest()[:12]}.toml"
    if not path.exists():
        atomic_write_text(path, text)
    return str(path)


def command_line(options: Options, mesh: str, camera_file: str = "camera.json", output: str = "drawing.svg") -> str:
    """The equivalent command, one shell line: :meth:`Options.command_line` plus ``--camera``."""
    return shlex.join([*options.command_line(mesh, output), "--camera", camera_file])


def overlay_options(options: Options) -> Options:
    """The options of the drawing laid over the view: ``options`` without plot preparation and
    fixed scale, whose drawings are in page millimetres (their exports keep them)."""
    return options.replace(plot=False, scale=None) if (options.plot or options.scale) else options


def shown_svg(drawing: Drawing) -> str:
    """The SVG the studio overlays: pixel mode, in the camera's pixels. Without page, plot or
    scale options this is byte for byte what ``lineart render`` writes."""
    return drawing.svg_string(page=None)


# ------------------------------------------------------------------------------- cameras
def camera_from_request(data: Any) -> Camera:
    """A :class:`~lineart.core.camera.Camera` from a request's camera dict (``docs/camera.md``),
    with the studio's image size bounds (:data:`MAX_SIDE`, :data:`MAX_PIXELS`). Raises
    :class:`~lineart.core.errors.CameraError`."""
    cam = Camera.from_dict(data)
    if cam.width > MAX_SIDE or cam.height > MAX_SIDE or cam.width * cam.height > MAX_PIXELS:
        raise CameraError(
            f"image {cam.width}x{cam.height} is too large for the studio "
            f"(at most {MAX_SIDE} pixels a side and {MAX_PIXELS} in all)"
        )
    return cam


# ------------------------------------------------------------------------------- render jobs
class Superseded(Exception):
    """A render request that a newer one for the same mesh replaced."""


@dataclass
class _Job:
    camera: Camera
    options: Options
    final: bool = False
    generation: int = 0
    done: threading.Event = field(default_factory=threading.Event)
    result: Result | None = None  # set when the render succeeded
    error: BaseException | None = None
    superseded: bool = False
    seconds: float = 0.0


@dataclass
class Result:
    """One finished render: the drawing, the request's options and camera, its SVG (the shown
    one, or the written one of a ``final`` render) and the render's seconds."""

    drawing: Drawing
    options: Options
    camera: Camera
    svg: str
    seconds: float
    generation: int


def _key(camera: Camera, options: Options, final: bool) -> str:
    return json.dumps([camera.to_dict(), options.changed(), final], sort_keys=True, default=str)


class MeshSlot:
    """One mesh of the session: its path, kept Renderer and render worker thread.

    :meth:`render` blocks until its drawing is done; a newer call supersedes an older one
    (a waiting one at once, a running one when it finishes: its result is discarded)."""

    def __init__(self, index: int, path: str, renderer: Renderer) -> None:
        self.index = index
        self.path = path
        self.renderer = renderer
        self.generation = 0
        self._cond = threading.Condition()
        self._pending: _Job | None = None
        self._closed = False
        self._cache: OrderedDict[str, Result] = OrderedDict()
        self._geometry: bytes | None = None
        self._thread = threading.Thread(target=self._work, name=f"lineart-studio-mesh-{index}", daemon=True)
        self._thread.start()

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
        return {
            "index": self.index,
            "name": Path(self.path).name,
            "path": self.path,
            "faces": int(mesh.n_faces),
            "vertices": int(len(mesh.vertices)),
            "up_axis": mesh.up_axis,
            "up": [float(x) for x in self.renderer.camera(view="front").up],
            "bounds": [[float(x) for x in lo], [float(x) for x in hi]],
            "centre": [float(x) for x in self.centre],
            "warnings": list(self.renderer.warnings),
        }

    def view(self, name: str, size: tuple[int, int], ortho: bool = False, fov_deg: float | None = None) -> Camera:
        """A named view, framed as ``lineart render --view``. Raises :class:`LineartError`."""
        cam = self.renderer.camera(view=name, size=size, ortho=ortho, fov_deg=fov_deg)
        return camera_from_request(cam.to_dict())

    # -- rendering
    def render(
        self, camera: Camera, options: Options, final: bool = False, timeout: float = RENDER_TIMEOUT_S
    ) -> Result:
        """Draw ``camera`` with ``options`` on this mesh's worker: their :func:`overlay_options`
        and :func:`shown_svg`, or (``final``) all of them and the SVG ``lineart render`` writes.
        Raises :class:`Superseded` when a newer request replaced this one, the render's own
        error otherwise."""
        key = _key(camera, options, final)
        job = _Job(camera, options, final)
        with self._cond:
            self.generation += 1
            job.generation = self.generation
            if self._pending is not None:  # a waiting older request: replaced right away
                self._pending.superseded = True
                self._pending.done.set()
                self._pending = None
            hit = self._cache.get(key)
            if hit is not None:
                self._cache.move_to_end(key)
                return Result(hit.drawing, hit.options, hit.camera, hit.svg, 0.0, job.generation)
            self._pending = job
            self._cond.notify()
        if not job.done.wait(timeout):
            raise LineartError(f"the render took longer than {timeout:g} s")
        if job.superseded:
            raise Superseded()
        if job.error is not None:
            raise job.error
        assert job.result is not None, "a finished job has a result, an error or was superseded"
        return job.result

    def cached(self, camera: Camera, options: Options, final: bool = False) -> Result | None:
        with self._cond:
            return self._cache.get(_key(camera, options, final))

    def _work(self) -> None:
        while True:
            with self._cond:
                while self._pending is None and not self._closed:
                    self._cond.wait()
                job = self._pending
                if self._closed or job is None:  # the wait ends on close or with a job pending
                    return
                self._pending = None
            t = time.perf_counter()
            try:
                if job.final:
                    drawing = make(self.renderer, job.camera, job.options)
                    svg = drawing.svg_string()
                else:
                    drawing = make(self.renderer, job.camera, overlay_options(job.options))
                    svg = shown_svg(drawing)
                job.seconds = time.perf_counter() - t
                job.result = Result(drawing, job.options, job.camera, svg, job.seconds, job.generation)
            except LineartError as exc:
                job.error = exc
            except Exception as exc:  # noqa: BLE001 - a bug in one render must not stop the worker
                traceback.print_exc()
                job.error = RuntimeError(f"render failed: {type(exc).__name__}: {exc}")
            with self._cond:
                if job.result is not None:
                    self._cache[_key(job.camera, job.options, job.final)] = job.result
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
    """The meshes of one studio server, each with its kept Renderer and worker.

    ``options``: the start options: the input ones load the meshes (and are the base of every
    request's options), the camera ones give the start camera of the first mesh (at
    :data:`START_SIZE` unless ``size`` is given), the panel ones the panel's start values."""

    def __init__(self, meshes: list[Any], options: Options | None = None, *, style_dir: Path | None = None) -> None:
        if not meshes:
            raise OptionError("lineart studio needs at least one mesh")
        start = options or DEFAULTS
        self.style_dir = style_dir
        self.base = input_options(start)
        self.allowed_paths = {name: {getattr(start, name)} - {None} for name in _PATH_FIELDS}
        self.start_values = panel_values(start)
        parse_request(self.start_values, self.base, self.allowed_paths, style_dir)  # refuse bad start options now
        self.slots: list[MeshSlot] = []
        for i, source in enumerate(meshes):
            renderer = source if isinstance(source, Renderer) else Renderer(source, self.base)
            _ = renderer.occluder  # build the Embree scene now, not on the first render
            path = str(source) if isinstance(source, (str, Path)) else f"{renderer.mesh.name or f'mesh{i}'}"
            self.slots.append(MeshSlot(i, path, renderer))
        cam_opts = start if start.size is not None else start.replace(size=START_SIZE)
        self.start_camera = camera_from_request(self.slots[0].renderer.camera(None, cam_opts).to_dict())

    def parse(self, values: Any) -> Options:
        """A request's panel values as :class:`Options` (see :func:`parse_request`)."""
        return parse_request(values, self.base, self.allowed_paths, self.style_dir)

    def slot(self, index: Any) -> MeshSlot:
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(self.slots):
            raise OptionError(f"mesh must be an index from 0 to {len(self.slots) - 1}, got {index!r}")
        return self.slots[index]

    def close(self) -> None:
        for s in self.slots:
            s.close()
