"""Planning a batch: jobs files (:func:`load_spec`, TOML or JSON) and :func:`plan`, which turns
a spec (plus command-line overrides) into a :class:`BatchPlan` of :class:`~lineart.batch.jobs.Job`
and turntable :class:`Preview`, expanding globs and output path patterns.
"""

from __future__ import annotations

import glob as globmod
import json
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lineart.batch.jobs import TURNTABLE_ELEVATION_DEG, Job, View, parse_number
from lineart.core.camera import Camera
from lineart.core.errors import LineartError, OptionError
from lineart.drawing import writer_formats
from lineart.options import Options, canonical_name

#: Placeholders of an output pattern.
OUTPUT_FIELDS = ("stem", "name", "parent", "view", "style", "index")
#: Placeholders of a turntable preview pattern.
PREVIEW_FIELDS = ("stem", "name", "parent", "style")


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
        raise OptionError(
            f"unknown placeholder {{{exc.args[0]}}} in {what} {pattern!r} "
            f"(use {', '.join('{' + f + '}' for f in allowed)})"
        ) from None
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


def plan(
    spec: Mapping[str, Any], base_dir: str | os.PathLike[str] = ".", overrides: Mapping[str, Any] | None = None
) -> BatchPlan:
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
    * ``output``: output path pattern, default ``"{stem}-{view}.svg"``, with ``{stem}`` (file name
      without extension), ``{name}``, ``{parent}`` (its folder's name), ``{view}``, ``{style}``,
      ``{index}``; its suffix picks the format, as for ``lineart render -o`` (``.svg``, ``.pdf``,
      ``.dxf``, ``.png``: :func:`lineart.drawing.writer_formats`);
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

    cameras: dict[str, dict[str, Any]] = {}  # name -> its CAMERA.md dict, validated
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
            cameras[str(name)] = Camera.from_dict(dict(value)).to_dict()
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

        def get(key: str, entry: Mapping[str, Any] = entry) -> Any:  # the entry's value, else the spec's
            return entry[key] if key in entry else spec.get(key)

        style_names = [str(s) for s in _list(entry["styles"], f"{where}.styles")] if "styles" in entry else list(styles)
        for s in style_names:
            if s not in styles:
                raise OptionError(f"{where}: unknown style {s!r} (styles: {', '.join(styles)})")
        frames = get("turntable")
        view_names = get("views")
        view_names = (
            ([] if frames is not None else ["iso"]) if view_names is None else _list(view_names, f"{where}.views")
        )
        pattern = str(get("output") or "{stem}-{view}.svg")
        preview_pattern = get("preview")
        for path in _expand(str(entry["path"]), base):
            for sname in style_names:
                settings = {**top, **styles[sname], **own}
                try:
                    options = Options.from_mapping(settings, where=where)
                    ortho, size, fov_deg = options.ortho, options.size, options.fov_deg
                    views = [
                        View.explicit(cameras[v], label=v, size=size)
                        if v in cameras
                        else View.named(v, ortho=ortho, size=size, fov_deg=fov_deg)
                        for v in map(str, view_names)
                    ]
                    turn = (
                        View.turntable(
                            frames,
                            elevation_deg=get("elevation") if get("elevation") is not None else TURNTABLE_ELEVATION_DEG,
                            ortho=ortho,
                            size=size,
                            fov_deg=fov_deg,
                        )
                        if frames is not None
                        else []
                    )
                    fields = {"stem": path.stem, "name": path.name, "parent": path.parent.name, "style": sname}
                    for view in views + turn:
                        out = _format(
                            pattern, {**fields, "view": view.label, "index": len(jobs)}, OUTPUT_FIELDS, "output pattern"
                        )
                        if Path(out).suffix.lstrip(".").lower() not in writer_formats():
                            known = ", ".join("." + f for f in writer_formats())
                            raise OptionError(f"output must be a file ending in {known}, got {out!r}")
                        if frames is not None and preview_pattern and not out.lower().endswith(".svg"):
                            raise OptionError(f"a turntable preview is made of .svg frames, got {out!r}")
                        outp = Path(out).expanduser()
                        jobs.append(
                            Job(str(path), str(outp if outp.is_absolute() else base / outp), view, options, sname)
                        )
                except LineartError as exc:
                    raise OptionError(f"{where} ({path.name}, style {sname!r}): {exc}") from None
                if turn and preview_pattern:
                    out = _format(str(preview_pattern), fields, PREVIEW_FIELDS, "preview pattern")
                    outp = Path(out).expanduser()
                    previews.append(
                        Preview(
                            str(outp if outp.is_absolute() else base / outp),
                            tuple(range(len(jobs) - len(turn), len(jobs))),
                            float(parse_number(spec.get("fps", 12.0), "fps")),
                        )
                    )
    check_unique([j.output for j in jobs] + [p.output for p in previews])
    return BatchPlan(jobs, previews)


def check_unique(outputs: Sequence[str]) -> None:
    seen: dict[str, int] = {}
    for i, out in enumerate(outputs):
        key = os.path.abspath(out)
        if key in seen:
            raise OptionError(
                f"two jobs would write {out}: put {{view}}, {{style}} or {{parent}} in the output pattern"
            )
        seen[key] = i
