"""Batch rendering: meshes x views x styles in one run, on local processes or a Dask cluster.

The pieces, in order:

* :func:`load_spec` reads a jobs file (TOML or JSON) into a plain dict; :func:`plan` turns such
  a dict (plus command-line overrides) into a :class:`BatchPlan`: a list of :class:`Job` (one
  mesh file, one :class:`View`, one set of :class:`~lineart.options.Options`, one output SVG path) and the turntable
  previews asked for.
* :func:`run` renders the jobs. Jobs are grouped by mesh, so a worker loads a mesh and builds
  its Embree scene once (one :class:`~lineart.api.Renderer`) for all the views it is given; a
  group is split only when there are fewer groups than workers. Local runs use a
  ``concurrent.futures.ProcessPoolExecutor``; ``dask="local"`` or ``dask="tcp://host:8786"``
  send the same tasks to a Dask ``distributed`` cluster (the ``lineart[dask]`` extra).
* Every job is isolated: an exception fails that job alone (with its one-line reason), a
  crashed worker process fails only the job it was rendering (it is retried alone first), and
  outputs are written atomically, so no partial file is ever left.
* Every SVG carries a job hash in its metadata (``settings.job_hash``): the SHA-256 of the input
  file's bytes, the camera asked for, the settings and the lineart version. ``resume=True``
  skips jobs whose output already holds the same hash. ``lineart render`` embeds the same hash,
  so a batch output and a single render of the same job are byte-identical.
* :class:`BatchReport` lists every job (done, failed with its reason, skipped), with the camera
  used, per-stage timings and line counts, and writes it as a JSON or CSV manifest.

The library never prints: :class:`ProgressBar` (tqdm, optional) is a callback the command line
passes in.
"""

from __future__ import annotations

import csv
import glob as globmod
import io
import json
import math
import os
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from lineart.core.version import __version__
from lineart.core.camera import DEFAULT_FOV_DEG, DEFAULT_SIZE, NAMED_VIEWS, Camera, up_axis_rotation
from lineart.core.errors import LineartError, OptionError, OutputError
import lineart.recipe as recipe
from lineart.options import DEFAULTS, Options
from lineart.options import canonical_name
from lineart.recipe import file_digest

#: Per-mesh stages of ``drawing.stats['seconds']``: paid once per loaded mesh, not per view.
MESH_STAGES = ("load", "clean", "embree_scene", "intersections")
#: Placeholders of an output pattern.
OUTPUT_FIELDS = ("stem", "name", "parent", "view", "style", "index")
#: Placeholders of a turntable preview pattern.
PREVIEW_FIELDS = ("stem", "name", "parent", "style")
#: Default camera elevation of turntable frames above the horizon, degrees.
TURNTABLE_ELEVATION_DEG = 30.0
#: Where a worker writes its outputs: ``write`` (the worker) or ``stream`` (sent back, the caller writes).
RESULT_MODES = ("write", "stream")

JobResultFn = Callable[["JobResult"], None]


# ------------------------------------------------------------------------------------ settings
def _number(value: Any, name: str, *, integer: bool = False, optional: bool = False) -> Any:
    if value is None and optional:
        return None
    try:
        if isinstance(value, bool):
            raise ValueError
        x = float(value)
        if not math.isfinite(x) or (integer and x != int(x)):
            raise ValueError
    except (TypeError, ValueError):
        kind = "a whole number" if integer else "a number"
        raise OptionError(f"{name} must be {kind}, got {value!r}") from None
    return int(x) if integer else x


#: Options whose values are paths, taken relative to the jobs file's folder.
_PATH_OPTIONS = ("style", "ramp")


def _settings(table: Mapping[str, Any], where: str, base: Path, allowed: Iterable[str] = ()) -> dict[str, Any]:
    """The options of one table (:mod:`lineart.options` names or flags), checked; other keys
    must be in ``allowed``. Style files and ramps are made relative to ``base``."""
    allowed = set(allowed)
    raw = {k: v for k, v in table.items() if str(k).strip().replace("-", "_") not in allowed}
    Options.from_mapping(raw, where=where)  # validates names and values
    out: dict[str, Any] = {}
    for key, value in raw.items():
        name = canonical_name(key)
        if name in _PATH_OPTIONS and isinstance(value, str) and (name == "ramp" or value.lower().endswith(".toml")):
            p = Path(value).expanduser()
            value = str(p if p.is_absolute() else base / p)
        out[name] = value
    return out


# ------------------------------------------------------------------------------------ jobs
@dataclass(frozen=True)
class View:
    """The camera a job asks for; resolved against the (cleaned) mesh by :meth:`resolve`.

    One of three kinds: a named view of ``CAMERA.md`` (``name``), an explicit camera
    (``camera``, a ``CAMERA.md`` dict) or a turntable frame (``frame`` of ``frames``). ``label``
    names it in output patterns (``{view}``). ``size`` is (width, height) in pixels (None: the
    explicit camera's own size, else 1024x1024); ``fov_deg`` the vertical field of view in
    degrees (None: 30); ``elevation_deg`` the turntable camera's height above the horizon.
    """

    label: str
    name: str | None = "iso"
    camera: Mapping[str, Any] | None = None
    frame: int | None = None
    frames: int | None = None
    elevation_deg: float = TURNTABLE_ELEVATION_DEG
    ortho: bool = False
    size: tuple[int, int] | None = None
    fov_deg: float | None = None

    @staticmethod
    def named(name: str, *, ortho: bool = False, size: tuple[int, int] | None = None,
              fov_deg: float | None = None) -> "View":
        """A named view (``front back left right top bottom iso``), auto-framed."""
        key = str(name).strip().lower()
        if key not in NAMED_VIEWS:
            raise OptionError(f"unknown view {name!r}: use one of {', '.join(NAMED_VIEWS)} or a camera name")
        return View(key, name=key, ortho=bool(ortho), size=size, fov_deg=_fov(fov_deg))

    @staticmethod
    def explicit(camera: Camera | Mapping[str, Any], label: str = "camera",
                 size: tuple[int, int] | None = None) -> "View":
        """A fixed camera (``size`` overrides its image size, as ``--camera`` with ``--size``)."""
        cam = camera if isinstance(camera, Camera) else Camera.from_dict(dict(camera))
        if size is not None:
            cam = Camera(cam.eye, cam.target, cam.up, cam.fov_deg, cam.ortho_height, size[0], size[1])
        return View(label, name=None, camera=cam.to_dict())

    @staticmethod
    def turntable(frames: int, *, elevation_deg: float = TURNTABLE_ELEVATION_DEG, ortho: bool = False,
                  size: tuple[int, int] | None = None, fov_deg: float | None = None) -> list["View"]:
        """``frames`` views around the world up axis, labelled ``turn000``, ``turn001``, ...

        Frame ``k`` looks from the front view's direction turned by ``360 k / frames`` degrees
        about the up axis (counter-clockwise seen from above: front, then right, back, left),
        raised by ``elevation_deg``. All frames share one framing, the bounding-sphere framing of
        ``CAMERA.md`` (same target, same distance or ``ortho_height``), so nothing zooms.
        """
        n = _number(frames, "turntable frames", integer=True)
        if n < 1:
            raise OptionError(f"a turntable needs at least 1 frame, got {frames}")
        el = _number(elevation_deg, "turntable elevation")
        if not -90.0 < el < 90.0:
            raise OptionError(f"turntable elevation must be between -90 and 90 degrees (exclusive), got {el:g}")
        digits = max(3, len(str(n - 1)))
        return [View(f"turn{k:0{digits}d}", name=None, frame=k, frames=n, elevation_deg=el,
                     ortho=bool(ortho), size=size, fov_deg=_fov(fov_deg)) for k in range(n)]

    @property
    def kind(self) -> str:
        """``named``, ``camera`` or ``turntable``."""
        if self.camera is not None:
            return "camera"
        return "turntable" if self.frame is not None else "named"

    def request(self) -> dict[str, Any]:
        """What the camera depends on besides the mesh, canonical (for the job hash)."""
        if self.kind == "camera":
            return {"camera": dict(self.camera)}  # type: ignore[arg-type]
        if self.kind == "named":  # as lineart render --view asks for it
            return {"view": self.name, "ortho": self.ortho, "size": None if self.size is None else list(self.size),
                    "fov_deg": self.fov_deg}
        w, h = self.size or DEFAULT_SIZE
        return {"ortho": self.ortho, "fov_deg": None if self.ortho else (self.fov_deg or DEFAULT_FOV_DEG),
                "width": int(w), "height": int(h),
                "turntable": {"frame": self.frame, "frames": self.frames, "elevation_deg": self.elevation_deg}}

    def resolve(self, renderer: Any) -> Camera:
        """The :class:`Camera` of this view for ``renderer``'s mesh (a :class:`~lineart.api.Renderer`)."""
        if self.kind == "camera":
            return Camera.from_dict(dict(self.camera))  # type: ignore[arg-type]
        if self.kind == "named":
            return renderer.camera(view=self.name, ortho=self.ortho, size=self.size, fov_deg=self.fov_deg)
        base = renderer.camera(view="front", ortho=self.ortho, size=self.size, fov_deg=self.fov_deg)
        return turntable_camera(base, renderer.mesh.up_axis, self.frame, self.frames, self.elevation_deg)


def _fov(fov_deg: float | None) -> float | None:
    if fov_deg is None:
        return None
    fov = _number(fov_deg, "fov")
    if not 0.0 < fov < 180.0:
        raise OptionError(f"fov must be between 0 and 180 degrees (exclusive), got {fov:g}")
    return fov


def turntable_camera(front: Camera, up_axis: str, frame: int, frames: int, elevation_deg: float) -> Camera:
    """Frame ``frame`` of ``frames`` of a turntable around ``front``'s target (see
    :meth:`View.turntable`). ``front`` is the auto-framed front view: its target and its eye
    distance (or ``ortho_height``) are kept for every frame; ``up_axis`` is the world's up."""
    up = up_axis_rotation(up_axis) @ np.array([0.0, 0.0, 1.0])
    d0 = front.eye - front.target
    dist = float(np.linalg.norm(d0))
    d0 = d0 / dist
    a = 2.0 * math.pi * frame / frames
    el = math.radians(elevation_deg)
    around = math.cos(a) * d0 + math.sin(a) * np.cross(up, d0)  # Rodrigues' rotation, d0 is normal to up
    direction = math.cos(el) * around + math.sin(el) * up
    return Camera(front.target + dist * direction, front.target, up, front.fov_deg, front.ortho_height,
                  front.width, front.height)


@dataclass(frozen=True)
class Job:
    """One drawing: ``mesh`` (file path), ``view``, ``options`` (:class:`~lineart.options.Options`:
    everything but the camera), ``output`` (SVG path) and ``style`` (the name of the jobs file's
    option set, for ``{style}`` and the manifest)."""

    mesh: str
    output: str
    view: View = field(default_factory=lambda: View.named("iso"))
    options: Options = DEFAULTS
    style: str = "default"

    def __post_init__(self) -> None:
        object.__setattr__(self, "mesh", os.fspath(self.mesh))
        object.__setattr__(self, "output", os.fspath(self.output))

    @property
    def mesh_key(self) -> tuple[str, str | None, float | None]:
        """Jobs with the same key share one loaded mesh and Embree scene."""
        return (os.path.abspath(self.mesh), self.options.up_axis, self.options.seam_tol)

    def drawing_options(self) -> Options:
        """The options of the drawing: a named view goes into them, as ``--view`` would."""
        if self.view.kind != "named":
            return self.options
        return self.options.replace(view=self.view.name, ortho=self.view.ortho, size=self.view.size,
                                    fov_deg=self.view.fov_deg)


def job_hash(job: Job, digest: str | None = None) -> str:
    """The hash kept in a job's SVG metadata (``settings.job_hash``, :func:`lineart.recipe.job_hash`):
    equal to ``lineart render``'s for the same input, camera and options."""
    return recipe.job_hash(job.drawing_options(), job.view.request(), digest or file_digest(job.mesh),
                           Path(job.mesh).name)


def render_job(renderer: Any, job: Job, digest: str | None = None) -> tuple[Any, str]:
    """Draw one job with a :class:`~lineart.recipe.Renderer` of its mesh (the recipe of every
    front end). Returns the :class:`~lineart.drawing.Drawing` and its SVG text."""
    opts = job.drawing_options()
    cam = None if job.view.kind == "named" else job.view.resolve(renderer)
    drawing = recipe.make(renderer, cam, opts, camera_req=job.view.request())
    t = time.perf_counter()
    svg = drawing.svg_string()
    drawing.stats.setdefault("seconds", {})["svg"] = time.perf_counter() - t
    return drawing, svg


# ------------------------------------------------------------------------------------ planning
@dataclass(frozen=True)
class Preview:
    """An animated SVG of turntable frames: ``output`` path and the job indices of its frames."""

    output: str
    frames: tuple[int, ...]
    fps: float = 12.0


@dataclass
class BatchPlan:
    """The jobs of a batch, in order, and the turntable previews to make after them."""

    jobs: list[Job]
    previews: list[Preview] = field(default_factory=list)


_SPEC_KEYS = ("output", "meshes", "views", "turntable", "elevation", "cameras", "styles", "preview", "fps")
_MESH_KEYS = ("path", "views", "turntable", "elevation", "styles", "output", "preview")


def load_spec(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a jobs file: TOML (``.toml``) or JSON (``.json``), a table at the top."""
    import tomllib

    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise OptionError(f"cannot read jobs file {p}: {exc.strerror or exc}") from None
    suffix = p.suffix.lower()
    try:
        if suffix == ".toml":
            spec = tomllib.loads(data.decode("utf-8"))
        elif suffix == ".json":
            spec = json.loads(data.decode("utf-8"))
        else:
            raise OptionError(f"jobs file must be .toml or .json, got {p.name!r}")
    except UnicodeDecodeError:
        raise OptionError(f"jobs file {p} is not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise OptionError(f"jobs file {p} is not valid TOML: {exc}") from None
    except json.JSONDecodeError as exc:
        raise OptionError(f"jobs file {p} is not valid JSON: {exc.msg} (line {exc.lineno})") from None
    if not isinstance(spec, dict):
        raise OptionError(f"jobs file {p} must hold a table (object) at the top")
    return spec


def _list(value: Any, where: str) -> list[Any]:
    if isinstance(value, str):
        return [v.strip() for v in value.split(",") if v.strip()]
    if isinstance(value, (list, tuple)):
        return list(value)
    raise OptionError(f"{where} must be a list or a comma-separated string, got {value!r}")


def _format(pattern: str, values: Mapping[str, Any], allowed: Sequence[str], what: str) -> str:
    try:
        return pattern.format_map(dict(values))
    except KeyError as exc:
        raise OptionError(f"unknown placeholder {{{exc.args[0]}}} in {what} {pattern!r} "
                          f"(use {', '.join('{' + f + '}' for f in allowed)})") from None
    except (ValueError, IndexError, AttributeError) as exc:
        raise OptionError(f"malformed {what} {pattern!r}: {exc}") from None


def _expand(path_or_glob: str, base: Path) -> list[Path]:
    p = Path(path_or_glob).expanduser()
    full = p if p.is_absolute() else base / p
    if globmod.has_magic(str(path_or_glob)):
        found = sorted(Path(f) for f in globmod.glob(str(full), recursive=True) if os.path.isfile(f))
        if not found:
            raise OptionError(f"no files match {path_or_glob!r}")
        return found
    return [full]  # a missing file becomes a job that fails with its reason


def plan(spec: Mapping[str, Any], base_dir: str | os.PathLike[str] = ".",
         overrides: Mapping[str, Any] | None = None) -> BatchPlan:
    """Turn a jobs spec into jobs.

    ``spec`` (a jobs file's table, see :func:`load_spec`):

    * ``meshes``: paths or globs (``"parts/*.stl"``), or tables ``{path = ..., views = [...],
      turntable = N, styles = [...], output = ..., <settings>}``;
    * ``views``: named views and names of ``cameras`` (default ``["iso"]``, or none when
      ``turntable`` is set); ``turntable``: number of frames (``elevation``: degrees, default
      30); ``preview``: animated SVG path pattern for each turntable (``{stem}``, ``{style}``),
      ``fps``;
    * ``cameras``: ``{name = <CAMERA.md table or JSON file path>}``;
    * ``styles``: ``{name = {<settings>}}`` (default: one style ``default``); each mesh gets
      every style unless its entry lists ``styles``;
    * ``output``: SVG path pattern, default ``"{stem}-{view}.svg"``, with ``{stem}`` (file name
      without extension), ``{name}``, ``{parent}`` (its folder's name), ``{view}``, ``{style}``,
      ``{index}``;
    * settings (top level, in a style, in a mesh entry; later ones win): ``size`` ("WxH" or
      [w, h], px), ``ortho``, ``fov`` (deg), ``up_axis``, ``seam_tol``, ``crease`` (deg),
      ``hidden``, ``max_qi``, ``intersections``, ``perceptual``, ``page``, ``landscape``,
      ``margin`` (mm), ``fit``, ``stroke_width``, ``precision``.

    Relative paths are taken from ``base_dir`` (the jobs file's folder). ``overrides`` (from the
    command line) replace top-level keys; ``meshes`` in it are added to the file's.
    Raises :class:`OptionError` on a malformed spec, unknown keys, views or styles, and when two
    jobs would write the same file.
    """
    base = Path(base_dir)
    spec = dict(spec)
    extra_meshes: list[Any] = []
    for key, value in (overrides or {}).items():
        if value is None:
            continue
        if key == "meshes":
            extra_meshes = list(value)
        else:
            spec[canonical_name(key)] = value
    top = _settings(spec, "jobs", base, allowed=_SPEC_KEYS)

    cameras: dict[str, View] = {}
    cam_table = spec.get("cameras") or {}
    if not isinstance(cam_table, Mapping):
        raise OptionError("jobs: 'cameras' must be a table of name = camera")
    for name, value in cam_table.items():
        if isinstance(value, str):
            cp = Path(value) if Path(value).is_absolute() else base / value
            value = Camera.from_file(cp).to_dict()
        if not isinstance(value, Mapping):
            raise OptionError(f"camera {name!r} must be a CAMERA.md table or a JSON file path")
        try:
            cameras[str(name)] = View.explicit(value, label=str(name))
        except LineartError as exc:
            raise OptionError(f"camera {name!r}: {exc}") from None

    style_table = spec.get("styles") or {}
    if not isinstance(style_table, Mapping):
        raise OptionError("jobs: 'styles' must be a table of name = settings")
    styles: dict[str, dict[str, Any]] = {}
    for name, table in style_table.items():
        if not isinstance(table, Mapping):
            raise OptionError(f"style {name!r} must be a table of settings")
        styles[str(name)] = _settings(table, f"style {name!r}", base)
    if not styles:
        styles = {"default": {}}

    entries = _list(spec.get("meshes", []), "meshes") + extra_meshes
    if not entries:
        raise OptionError("no meshes: give a jobs file with 'meshes', or --glob")

    jobs: list[Job] = []
    previews: list[Preview] = []
    for n, entry in enumerate(entries):
        where = f"meshes[{n}]"
        if isinstance(entry, (str, os.PathLike)):
            entry = {"path": os.fspath(entry)}
        if not isinstance(entry, Mapping) or "path" not in entry:
            raise OptionError(f"{where} must be a path, a glob or a table with 'path'")
        own = _settings(entry, where, base, allowed=_MESH_KEYS)
        get = lambda k: entry[k] if k in entry else spec.get(k)  # noqa: E731
        style_names = [str(s) for s in _list(entry["styles"], f"{where}.styles")] if "styles" in entry else list(styles)
        for s in style_names:
            if s not in styles:
                raise OptionError(f"{where}: unknown style {s!r} (styles: {', '.join(styles)})")
        frames = get("turntable")
        view_names = get("views")
        view_names = ([] if frames is not None else ["iso"]) if view_names is None else _list(view_names, f"{where}.views")
        pattern = str(get("output") or "{stem}-{view}.svg")
        preview_pattern = get("preview")
        for path in _expand(str(entry["path"]), base):
            for sname in style_names:
                s = {**top, **styles[sname], **own}
                try:
                    options = Options.from_mapping(s, where=where)
                    cam_kw = {"ortho": options.ortho, "size": options.size, "fov_deg": options.fov_deg}
                    views = [View.explicit(cameras[v].camera, label=v, size=cam_kw["size"])  # type: ignore[arg-type]
                             if v in cameras else View.named(v, **cam_kw) for v in map(str, view_names)]
                    turn = View.turntable(frames, elevation_deg=get("elevation") if get("elevation") is not None
                                          else TURNTABLE_ELEVATION_DEG, **cam_kw) if frames is not None else []
                    fields = {"stem": path.stem, "name": path.name, "parent": path.parent.name, "style": sname}
                    for view in views + turn:
                        out = _format(pattern, {**fields, "view": view.label, "index": len(jobs)}, OUTPUT_FIELDS,
                                      "output pattern")
                        if not out.lower().endswith(".svg"):
                            raise OptionError(f"output must be an .svg file, got {out!r}")
                        outp = Path(out).expanduser()
                        jobs.append(Job(str(path), str(outp if outp.is_absolute() else base / outp), view, options,
                                        sname))
                except LineartError as exc:
                    raise OptionError(f"{where} ({path.name}, style {sname!r}): {exc}") from None
                if turn and preview_pattern:
                    out = _format(str(preview_pattern), fields, PREVIEW_FIELDS, "preview pattern")
                    outp = Path(out).expanduser()
                    previews.append(Preview(str(outp if outp.is_absolute() else base / outp),
                                            tuple(range(len(jobs) - len(turn), len(jobs))),
                                            float(_number(spec.get("fps", 12.0), "fps"))))
    _check_unique([j.output for j in jobs] + [p.output for p in previews])
    return BatchPlan(jobs, previews)


def _check_unique(outputs: Sequence[str]) -> None:
    seen: dict[str, int] = {}
    for i, out in enumerate(outputs):
        key = os.path.abspath(out)
        if key in seen:
            raise OptionError(f"two jobs would write {out}: put {{view}}, {{style}} or {{parent}} in the output pattern")
        seen[key] = i


# ------------------------------------------------------------------------------------ results
@dataclass
class JobResult:
    """What became of one job.

    ``status``: ``done``, ``failed`` (``reason``: one line) or ``skipped`` (resume: the output
    already holds this job's hash). ``camera``: the camera used (``CAMERA.md`` dict).
    ``seconds``: per-view stage timings of ``drawing.stats['seconds']`` plus ``svg`` (serialize),
    ``write``, ``total`` (this job's wall time) and ``cpu`` (CPU time of its worker process, all
    threads, during the job). ``mesh_seconds``: the once-per-mesh stages
    (load, clean, Embree scene, intersections) when this job paid for them, else empty.
    ``counts``: polylines per layer. ``svg``: the SVG text, only while streaming.
    """

    index: int
    job: Job
    status: str
    reason: str = ""
    job_hash: str = ""
    camera: dict[str, Any] | None = None
    seconds: dict[str, float] = field(default_factory=dict)
    mesh_seconds: dict[str, float] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    svg: str | None = None

    def row(self) -> dict[str, Any]:
        """The manifest entry (plain JSON types)."""
        st = self.job
        return {
            "index": self.index, "status": self.status, "reason": self.reason,
            "input": self.job.mesh, "output": self.job.output, "view": self.job.view.label,
            "style": st.style, "style_settings": st.options.changed(), "job_hash": self.job_hash,
            "camera": self.camera, "seconds": self.seconds, "mesh_seconds": self.mesh_seconds,
            "lines": self.counts, "lines_total": int(sum(self.counts.values())), "warnings": self.warnings,
        }


@dataclass
class BatchReport:
    """Every job's :class:`JobResult` in job order, the wall time (s) and the previews written
    (``previews``: path -> error message or "")."""

    results: list[JobResult]
    seconds: float = 0.0
    workers: int = 1
    backend: str = "local"
    previews: dict[str, str] = field(default_factory=dict)

    def _with(self, status: str) -> list[JobResult]:
        return [r for r in self.results if r.status == status]

    @property
    def done(self) -> list[JobResult]:
        return self._with("done")

    @property
    def failed(self) -> list[JobResult]:
        return self._with("failed")

    @property
    def skipped(self) -> list[JobResult]:
        return self._with("skipped")

    def summary(self) -> str:
        """One line: counts, wall time and throughput."""
        rate = len(self.done) / self.seconds if self.seconds > 0 else 0.0
        return (f"{len(self.done)} done, {len(self.failed)} failed, {len(self.skipped)} skipped "
                f"in {self.seconds:.1f} s ({rate:.2f} drawings/s, {self.workers} {self.backend} workers)")

    def manifest(self) -> list[dict[str, Any]]:
        """One entry per job (see :meth:`JobResult.row`)."""
        return [r.row() for r in self.results]

    def write_manifest(self, path: str | os.PathLike[str]) -> None:
        """Write the manifest atomically: JSON (``.json``) or CSV (``.csv``, nested fields as JSON)."""
        from lineart.core.atomic import atomic_write_text

        p = Path(path)
        rows = self.manifest()
        if p.suffix.lower() == ".json":
            text = json.dumps({"lineart": __version__, "summary": self.summary(), "jobs": rows}, indent=2) + "\n"
        elif p.suffix.lower() == ".csv":
            cols = ["index", "status", "reason", "input", "output", "view", "style", "job_hash",
                    "lines_total", "lines", "seconds", "mesh_seconds", "camera", "style_settings", "warnings"]
            buf = io.StringIO()
            w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
            w.writeheader()
            for r in rows:
                w.writerow({c: (json.dumps(r[c], sort_keys=True) if isinstance(r[c], (dict, list)) or r[c] is None
                                else r[c]) for c in cols})
            text = buf.getvalue()
        else:
            raise OptionError(f"manifest must be a .json or .csv file, got {p.name!r}")
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create the folder of {p}: {exc.strerror or exc}") from None
        atomic_write_text(p, text)


def _stored_metadata(path: str) -> dict[str, Any] | None:
    """The lineart metadata of a complete SVG at ``path`` (None if absent or incomplete)."""
    from lineart.output.svg import read_metadata

    try:
        with open(path, "rb") as fh:
            head = fh.read(1 << 18)
            fh.seek(max(0, os.fstat(fh.fileno()).st_size - 64))
            tail = fh.read()
    except OSError:
        return None
    if not tail.rstrip().endswith(b"</svg>"):
        return None
    return read_metadata(head.decode("utf-8", errors="replace"))


# ------------------------------------------------------------------------------------ workers
def _reason(exc: BaseException) -> str:
    msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    if isinstance(exc, LineartError):
        return msg or type(exc).__name__
    return f"unexpected {type(exc).__name__}" + (f": {msg[:300]}" if msg else "")


def _write(path: str, text: str) -> None:
    from lineart.core.atomic import atomic_write_text

    try:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the folder of {path}: {exc.strerror or exc}") from None
    atomic_write_text(path, text)


#: A task: (job index, job, input digest) items, all of one mesh.
Task = list[tuple[int, Job, str]]
EmitFn = Callable[[tuple[Any, ...]], None]


def run_task(task: Task, mode: str, emit: EmitFn) -> None:
    """Render the jobs of one task (one mesh) with one :class:`~lineart.api.Renderer`.

    Calls ``emit(("start", index))`` before and ``emit(("result", message))`` after each job,
    where ``message`` is a dict of plain values (see :class:`JobResult`). Never raises for a job:
    a failure becomes that job's result. ``mode``: ``write`` (write the SVG here) or ``stream``
    (put the SVG text into the message).
    """
    from lineart.recipe import Renderer

    renderer = None
    load_error = ""
    for index, job, digest in task:
        emit(("start", index))
        t0, c0 = time.perf_counter(), time.process_time()
        msg: dict[str, Any] = {"index": index, "status": "failed", "reason": ""}
        try:
            fresh = renderer is None
            if load_error:
                raise _Repeated(load_error)
            if renderer is None:
                try:
                    renderer = Renderer(job.mesh, job.options, threads=_THREADS)
                except Exception as exc:
                    load_error = _reason(exc)
                    raise
            drawing, svg = render_job(renderer, job, digest)
            t1 = time.perf_counter()
            if mode == "write":
                _write(job.output, svg)
            else:
                msg["svg"] = svg
            t2 = time.perf_counter()
            stages = dict(drawing.stats.get("seconds", {}))
            msg.update(
                status="done", job_hash=drawing.settings["job_hash"], camera=drawing.camera.to_dict(),
                seconds={**{k: float(v) for k, v in stages.items() if k not in MESH_STAGES},
                         "write": t2 - t1, "total": t2 - t0, "cpu": time.process_time() - c0},
                mesh_seconds={k: float(v) for k, v in renderer.timings.items()} if fresh else {},
                counts={layer.name: len(layer) for layer in drawing.layers},
                warnings=(list(getattr(renderer, "warnings", [])) if fresh else []) + list(drawing.warnings),
            )
        except Exception as exc:  # noqa: BLE001 - one job's failure must not stop the others
            msg["reason"] = str(exc) if isinstance(exc, _Repeated) else _reason(exc)
            msg["seconds"] = {"total": time.perf_counter() - t0}
        emit(("result", msg))


class _Repeated(Exception):
    """The mesh of a task failed to load: every later job of the task fails with that reason."""


_QUEUE: Any = None
#: This worker's share of the cores (None: the libraries' defaults), set by the pool.
_THREADS: int | None = None


def _init_local_worker(queue: Any, threads: int | None = None) -> None:
    global _QUEUE, _THREADS
    _THREADS = threads
    _QUEUE = queue


def _local_entry(task_fn: Callable[[Task, str, EmitFn], None], task: Task, mode: str) -> None:
    task_fn(task, mode, _QUEUE.put)


def _dask_entry(task_fn: Callable[[Task, str, EmitFn], None], task: Task, mode: str) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    task_fn(task, mode, lambda m: out.append(m[1]) if m[0] == "result" else None)
    return out


def make_tasks(items: Sequence[tuple[int, Job, str]], slots: int) -> list[Task]:
    """Group jobs by mesh (in order of first appearance), then split the largest groups in
    halves while there are fewer tasks than ``slots`` (so every worker has work), largest first."""
    groups: dict[tuple[Any, ...], Task] = {}
    for item in items:
        groups.setdefault(item[1].mesh_key, []).append(item)
    tasks = list(groups.values())
    while len(tasks) < slots:
        i = max(range(len(tasks)), key=lambda k: (len(tasks[k]), -k))
        if len(tasks[i]) < 2:
            break
        t = tasks.pop(i)
        tasks[i:i] = [t[: len(t) // 2], t[len(t) // 2:]]

    def cost(t: Task) -> float:
        try:
            size = os.path.getsize(t[0][1].mesh)
        except OSError:
            size = 0
        return float(size) * len(t)

    return sorted(tasks, key=lambda t: (-cost(t), t[0][0]))


def default_workers() -> int:
    """All usable cores."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _pool_round(tasks: list[Task], workers: int, mode: str, handle: Callable[[dict[str, Any]], None],
                task_fn: Callable[..., None]) -> tuple[set[int], str]:
    """Run ``tasks`` on a fresh process pool. Returns (job indices started, crash message or "")."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    ctx = multiprocessing.get_context("forkserver")  # workers fork from a clean, preloaded server
    ctx.set_forkserver_preload(["trimesh", "svgwrite", "lineart.api", "lineart.batch"])
    started: set[int] = set()
    crash = ""
    broken: list[tuple[Task, str]] = []
    # a manager queue: a put returns once the message is stored, and a worker killed in the
    # middle of one holds no lock that would block the others
    with ctx.Manager() as manager:
        queue = manager.Queue()

        def reader() -> None:
            while True:
                m = queue.get()
                if m is None:
                    return
                if m[0] == "start":
                    started.add(m[1])
                else:
                    handle(m[1])

        thread = threading.Thread(target=reader, name="lineart-batch-results", daemon=True)
        thread.start()
        try:
            # each worker gets its share of the cores, so N workers on N cores do not oversubscribe
            share = max(1, default_workers() // max(1, min(workers, len(tasks))))
            with ProcessPoolExecutor(max_workers=min(workers, len(tasks)), mp_context=ctx,
                                     initializer=_init_local_worker, initargs=(queue, share)) as pool:
                futures = {pool.submit(_local_entry, task_fn, t, mode): t for t in tasks}
                for fut in as_completed(futures):
                    exc = fut.exception()
                    if isinstance(exc, BrokenProcessPool):
                        crash = "worker process crashed (killed, out of memory or a fault in native code)"
                    elif exc is not None:
                        broken.append((futures[fut], _reason(exc)))
        finally:
            queue.put(None)
            thread.join()
    for task, why in broken:  # the task function itself raised: fail the jobs it did not report
        for index, _job, _d in task:
            handle({"index": index, "status": "failed", "reason": why})
    return started, crash


def _run_local(items: list[tuple[int, Job, str]], workers: int, mode: str,
               handle: Callable[[dict[str, Any]], None], finished: Callable[[int], bool],
               task_fn: Callable[..., None]) -> None:
    """Local processes, with crash recovery: after a worker dies, the jobs that were being
    rendered are retried one at a time, alone; one that crashes again fails alone."""
    todo = list(items)
    while todo:
        started, crash = _pool_round(make_tasks(todo, workers), workers, mode, handle, task_fn)
        left = [it for it in todo if not finished(it[0])]
        if not crash or not left:
            for index, _job, _d in left:
                handle({"index": index, "status": "failed", "reason": "the worker returned no result"})
            return
        suspects = [it for it in left if it[0] in started]
        if not suspects:  # died before any job started: nothing to isolate, give up on the rest
            for index, _job, _d in left:
                handle({"index": index, "status": "failed", "reason": crash})
            return
        for item in suspects:
            _s, again = _pool_round([[item]], 1, mode, handle, task_fn)
            if again and not finished(item[0]):
                handle({"index": item[0], "status": "failed", "reason": again + " while rendering this job"})
        todo = [it for it in left if not finished(it[0])]


def _run_dask(items: list[tuple[int, Job, str]], address: str, workers: int, mode: str,
              handle: Callable[[dict[str, Any]], None], task_fn: Callable[..., None]) -> int:
    """The same tasks on a Dask cluster (``local``: a ``LocalCluster`` of ``workers`` processes).
    Returns the number of worker threads used."""
    try:
        import distributed
    except ImportError:
        raise OptionError("--dask needs the 'distributed' package: pip install 'lineart[dask]'") from None
    cluster = None
    try:
        if address == "local":
            cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                               dashboard_address=None)
            client = distributed.Client(cluster)
        else:
            client = distributed.Client(address, timeout="20s")
    except (OSError, TimeoutError, ValueError) as exc:
        if cluster is not None:
            cluster.close()
        raise OptionError(f"cannot connect to the Dask scheduler at {address}: {exc}") from None
    try:
        slots = max(1, sum(client.nthreads().values()))
        # workers may run in other folders: give them absolute paths
        items = [(i, replace(job, mesh=os.path.abspath(job.mesh), output=os.path.abspath(job.output)), d)
                 for i, job, d in items]
        tasks = make_tasks(items, 2 * slots)
        futures = {client.submit(_dask_entry, task_fn, t, mode, pure=False): t for t in tasks}
        for fut in distributed.as_completed(list(futures)):
            try:
                messages = fut.result()
            except Exception as exc:  # noqa: BLE001 - a lost task fails its jobs, not the batch
                for index, _job, _d in futures[fut]:
                    handle({"index": index, "status": "failed", "reason": f"Dask task failed: {_reason(exc)}"})
                continue
            for m in messages:
                handle(m)
        return slots
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run(jobs: Sequence[Job], *, workers: int | None = None, dask: str | None = None, resume: bool = False,
        results: str = "write", on_result: JobResultFn | None = None,
        task_fn: Callable[[Task, str, EmitFn], None] = run_task) -> BatchReport:
    """Render ``jobs``; returns a :class:`BatchReport` (never raises for a failing job).

    ``workers``: local processes (default: all cores), or the size of a ``dask="local"``
    cluster. ``dask``: None (local processes), ``"local"`` or a scheduler address
    (``"tcp://host:8786"``); input files must be readable at the same paths on the workers.
    ``resume``: skip jobs whose output already holds their job hash. ``results``: ``write``
    (workers write the SVGs; they need the output folder) or ``stream`` (SVG text is sent back
    and written here). ``on_result`` is called once per job as it ends (from a helper thread).
    ``task_fn`` renders one task (see :func:`run_task`).

    Local workers are started with ``multiprocessing``'s ``forkserver`` method, so a script that
    calls this must guard its entry point with ``if __name__ == "__main__":``.
    """
    t0 = time.perf_counter()
    if results not in RESULT_MODES:
        raise OptionError(f"results must be one of {', '.join(RESULT_MODES)}, got {results!r}")
    nworkers = default_workers() if workers is None else int(workers)
    if nworkers < 1:
        raise OptionError(f"workers must be 1 or more, got {workers}")
    jobs = list(jobs)
    _check_unique([j.output for j in jobs])
    out: dict[int, JobResult] = {}
    lock = threading.Lock()

    def finish(res: JobResult) -> None:
        with lock:
            if res.index in out:
                return
            if res.svg is not None:
                try:
                    _write(res.job.output, res.svg)
                except LineartError as exc:
                    res.status, res.reason = "failed", _reason(exc)
                res.svg = None
            out[res.index] = res
        if on_result is not None:
            on_result(res)

    def handle(msg: dict[str, Any]) -> None:
        index = int(msg["index"])
        finish(JobResult(index, jobs[index], msg["status"], reason=msg.get("reason", ""),
                         job_hash=msg.get("job_hash", hashes.get(index, "")), camera=msg.get("camera"),
                         seconds=msg.get("seconds", {}), mesh_seconds=msg.get("mesh_seconds", {}),
                         counts=msg.get("counts", {}), warnings=msg.get("warnings", []), svg=msg.get("svg")))

    digests: dict[str, str | BaseException] = {}
    hashes: dict[int, str] = {}
    pending: list[tuple[int, Job, str]] = []
    for i, job in enumerate(jobs):
        key = os.path.abspath(job.mesh)
        if key not in digests:
            try:
                digests[key] = file_digest(job.mesh)
            except OSError as exc:
                digests[key] = exc
        digest = digests[key]
        if isinstance(digest, BaseException):
            why = "no such file" if isinstance(digest, FileNotFoundError) else (
                "is a directory, not a mesh file" if isinstance(digest, IsADirectoryError)
                else (getattr(digest, "strerror", None) or str(digest)))
            finish(JobResult(i, job, "failed", reason=f"{job.mesh}: {why}"))
            continue
        hashes[i] = job_hash(job, digest)
        if resume:
            meta = _stored_metadata(job.output)
            if meta and (meta.get("settings") or {}).get("job_hash") == hashes[i]:
                finish(JobResult(i, job, "skipped", reason="output is up to date", job_hash=hashes[i],
                                 camera=meta.get("camera")))
                continue
        pending.append((i, job, digest))

    backend = "local"
    if pending:
        if dask:
            backend = "dask"
            nworkers = _run_dask(pending, dask, nworkers, results, handle, task_fn)
        else:
            nworkers = min(nworkers, len(pending))
            _run_local(pending, nworkers, results, handle, lambda i: i in out, task_fn)
    for index, job, _d in pending:  # a message lost on the way must still be accounted for
        if index not in out:
            finish(JobResult(index, job, "failed", reason="the worker returned no result"))
    return BatchReport([out[i] for i in sorted(out)], time.perf_counter() - t0, nworkers, backend)


# ------------------------------------------------------------------------------------ previews
SVG_NS = "http://www.w3.org/2000/svg"


def turntable_preview(frames: Sequence[str], fps: float = 12.0) -> str:
    """An animated SVG (SMIL, looping) showing SVG documents ``frames`` one after another at
    ``fps`` frames per second. The first frame's size and viewBox are used; viewers without SMIL
    show the first frame. Deterministic."""
    from xml.etree import ElementTree as ET

    from lineart.output.svg import INKSCAPE_NS, LINEART_NS

    if not frames:
        raise OptionError("a preview needs at least one frame")
    if not (fps > 0 and math.isfinite(fps)):
        raise OptionError(f"fps must be positive, got {fps}")
    for prefix, uri in (("", SVG_NS), ("inkscape", INKSCAPE_NS), ("lineart", LINEART_NS),
                        ("xlink", "http://www.w3.org/1999/xlink"), ("ev", "http://www.w3.org/2001/xml-events")):
        ET.register_namespace(prefix, uri)
    n = len(frames)
    dur = f"{n / fps:g}s"
    root = None
    for k, text in enumerate(frames):
        doc = ET.fromstring(text)
        if root is None:
            root = ET.Element(f"{{{SVG_NS}}}svg", {a: doc.get(a) for a in ("width", "height", "viewBox") if doc.get(a)})
        g = ET.SubElement(root, f"{{{SVG_NS}}}g", {"id": f"frame-{k:04d}", "visibility": "visible" if k == 0 else "hidden"})
        for child in doc:
            if child.tag == f"{{{SVG_NS}}}g":
                if child.get("id"):
                    child.set("id", f"frame-{k:04d}-{child.get('id')}")
                g.append(child)
        ET.SubElement(g, f"{{{SVG_NS}}}animate", {
            "attributeName": "visibility", "calcMode": "discrete", "dur": dur, "repeatCount": "indefinite",
            "values": "hidden;visible;hidden", "keyTimes": f"0;{k / n:.6g};{(k + 1) / n:.6g}",
        })
    return ET.tostring(root, encoding="unicode")


def write_previews(plan_: BatchPlan, report: BatchReport) -> dict[str, str]:
    """Write the plan's turntable previews from the frame SVGs on disk. Returns path -> "" when
    written, else why not (a frame failed or cannot be read); also kept in ``report.previews``."""
    status: dict[str, str] = {}
    by_index = {r.index: r for r in report.results}
    for pv in plan_.previews:
        bad = [i for i in pv.frames if i not in by_index or by_index[i].status == "failed"]
        if bad:
            status[pv.output] = f"{len(bad)} of {len(pv.frames)} frames failed"
            continue
        try:
            texts = [Path(by_index[i].job.output).read_text(encoding="utf-8") for i in pv.frames]
            _write(pv.output, turntable_preview(texts, pv.fps))
            status[pv.output] = ""
        except (OSError, LineartError, ValueError) as exc:
            status[pv.output] = _reason(exc) if isinstance(exc, LineartError) else f"cannot read a frame: {exc}"
    report.previews.update(status)
    return status


# ------------------------------------------------------------------------------------ progress
class ProgressBar:
    """For the command line: a tqdm bar on stderr (drawings done of total, rate, ETA, failed and
    skipped counts), used as ``on_result``. Shows nothing if tqdm is not installed, if
    ``enabled`` is false or if stderr is not a terminal."""

    def __init__(self, total: int, *, enabled: bool = True) -> None:
        self.failed = 0
        self.skipped = 0
        self._bar: Any = None
        if not enabled:
            return
        try:
            from tqdm import tqdm
        except ImportError:
            return
        import sys

        self._bar = tqdm(total=total, unit="drawing", file=sys.stderr, disable=None, dynamic_ncols=True,
                         smoothing=0.1)

    def __call__(self, result: JobResult) -> None:
        self.failed += result.status == "failed"
        self.skipped += result.status == "skipped"
        if self._bar is not None:
            self._bar.set_postfix(failed=self.failed, skipped=self.skipped, refresh=False)
            self._bar.update(1)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


__all__ = [
    "View", "Job", "BatchPlan", "Preview", "JobResult", "BatchReport", "ProgressBar",
    "load_spec", "plan", "run", "run_task", "make_tasks", "render_job", "job_hash", "file_digest",
    "turntable_camera", "turntable_preview", "write_previews", "default_workers",
]
