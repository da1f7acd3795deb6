"""The one recipe every front end uses: options in, a finished drawing out.

:func:`make` does, for a :class:`Renderer` (a kept mesh and Embree scene), a camera and an
:class:`~lineart.options.Options`: the page (A4 when plotting, sheets or a scale ask for one),
the tones and hatching (spacing in mm on a page), a single view or a sheet of views, then plot
preparation (with the ``plotter`` line style unless another is given) or the layout at a fixed
scale, and the write options (page, precision, stroke widths) that :meth:`Drawing.save` uses.
``lineart render``, ``lineart batch``, the vpype plugin, the studio and :func:`render` all call
it unchanged, so the same options give the same drawing everywhere.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from lineart.core.camera import Camera
from lineart.core.errors import OptionError
from lineart.core.units import Page
from lineart.core.version import __version__
from lineart.drawing import Drawing
from lineart.mesh.model import Tolerances
from lineart.options import DEFAULTS, Options
from lineart.renderer import ProgressFn, Scene, make_camera

if TYPE_CHECKING:
    from lineart.fills.options import ToneOptions


class Renderer(Scene):
    """A cleaned mesh with its Embree scene, ready to draw from any camera with any options.

    ``source``: a path, ``trimesh.Trimesh``, ``trimesh.Scene`` or :class:`~lineart.mesh.model.Mesh`
    (used as is). ``options``: the input options (``up_axis``, ``seam_tol``, ``max_faces``,
    ``drop_nan``), which the keywords override. ``warnings``: what loading dropped, repeated in
    every drawing's ``warnings``.
    """

    def __init__(
        self,
        source: Any,
        options: Options | None = None,
        *,
        progress: ProgressFn | None = None,
        tolerances: Tolerances | None = None,
        **changes: Any,
    ) -> None:
        opts = Options.from_mapping(changes, base=options) if changes else (options or DEFAULTS)
        tol = tolerances or Tolerances(seam=Tolerances().seam if opts.seam_tol is None else opts.seam_tol)
        super().__init__(
            source,
            up_axis=opts.up_axis,
            tolerances=tol,
            progress=progress,
            max_faces=opts.max_faces,
            drop_nan=opts.drop_nan,
            threads=opts.threads,
        )
        self.source_path: str | None = os.fspath(source) if isinstance(source, (str, os.PathLike)) else None
        self._digest: str | None = None

    @property
    def digest(self) -> str | None:
        """SHA-256 (hex) of the input file's bytes (None for in-memory meshes)."""
        if self._digest is None and self.source_path is not None:
            self._digest = file_digest(self.source_path)
        return self._digest

    def render(
        self, camera: Camera | dict | str | None = None, options: Options | None = None, **changes: Any
    ) -> Drawing:
        """:func:`make` with this renderer: ``camera`` (default: the options' camera) and
        ``options`` / keyword ``changes`` (:class:`~lineart.options.Options` fields, e.g.
        ``crease_deg=40, hidden=True, tones=3, page="A4", plot=True``)."""
        opts = Options.from_mapping(changes, base=options) if changes else (options or DEFAULTS)
        return make(self, camera, opts)


def file_digest(path: str | os.PathLike[str]) -> str:
    """SHA-256 (hex) of a file's bytes. Raises ``OSError`` if it cannot be read."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


#: Groups that choose the camera (hashed as the camera request, not as options).
CAMERA_GROUPS = ("camera",)


def camera_request(options: Options, camera: Camera | None = None) -> dict[str, Any]:
    """What the job hash records of the camera: the resolved camera when one was given
    explicitly (a file, an eye, a camera object), else the named-view request."""
    if camera is not None or options.camera is not None or options.eye is not None:
        if camera is None:
            raise OptionError("an explicit camera must be resolved before hashing")
        return {"camera": camera.to_dict()}
    return {
        "view": options.view,
        "ortho": options.ortho,
        "size": None if options.size is None else list(options.size),
        "fov_deg": options.fov_deg,
    }


def job_hash(options: Options, camera_req: dict[str, Any], digest: str | None, name: str) -> str:
    """The hash kept in an SVG's metadata (``settings.job_hash``): SHA-256 of the input file's
    bytes and name, the camera asked for, every non-default option that shapes the drawing
    and the lineart version. Equal hashes mean the same output bytes (``lineart batch --resume``)."""
    payload = {
        "lineart": __version__,
        "input": {"sha256": digest, "name": name},
        "camera": camera_req,
        "options": {
            k: v
            for k, v in options.changed().items()  # threads do not change the drawing
            if k not in ("camera", "view", "ortho", "eye", "target", "up", "fov_deg", "ortho_height", "size", "threads")
        },
        "style_file": _style_text(options.style),
    }
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _style_text(style: str | None) -> str | None:
    """A style file's text (its contents shape the drawing), or None for presets and no style."""
    if style is None or not style.lower().endswith(".toml"):
        return None
    try:
        return Path(style).read_text(encoding="utf-8")
    except OSError as exc:
        raise OptionError(f"line style {style}: {exc.strerror or exc}") from None


def output_page(options: Options) -> Page | None:
    """The page of the output: ``--page``, or A4 when plotting, sheets or a scale need one."""
    page = options.page_spec()
    if page is None and (options.plot or options.sheet or options.scale):
        page = Page.parse("A4", landscape=options.landscape, margin_mm=options.margin_mm, fit=options.fit)
    return page


def tone_options(options: Options, page: Page | None = None) -> ToneOptions | None:
    """The tones and hatching ``options`` ask for (None: no tones). Hatch spacing is in mm on a
    ``page``, in pixels otherwise; plotted and sheet drawings hatch without fills."""
    from lineart.fills.hatch import HatchSpec
    from lineart.fills.options import ToneOptions
    from lineart.fills.tones import Shading

    shading = None
    if options.ambient is not None or options.ambient_color is not None or options.diffuse is not None:
        d = Shading()
        shading = Shading(
            d.ambient if options.ambient is None else options.ambient,
            d.ambient_color if options.ambient_color is None else options.ambient_color,
            d.diffuse if options.diffuse is None else options.diffuse,
        )
    cel: list[Any] | None = None
    if options.cel_colors:
        cel = []
        for c in options.cel_colors.replace(" ", "").split(","):
            try:
                cel.append(c if c.startswith("#") else float(c))
            except ValueError:
                raise OptionError(f"cel-colors must be greys or #rrggbb, got {c!r}") from None
    hatch = None
    if isinstance(options.hatch, str):
        hatch = HatchSpec.parse(options.hatch, unit="mm" if page is not None else "px", page=page)
    elif options.hatch is not None:  # API: a {tone: HatchStyle} dict or a HatchSpec
        hatch = HatchSpec.coerce(options.hatch)
    fill = options.fill_tones and not ((options.plot or options.sheet) and hatch is not None)
    return ToneOptions.build(
        options.tones,
        light=options.light,
        light_camera=options.light_camera,
        thresholds=options.thresholds,
        ramp=options.ramp,
        smooth=options.smooth_tones,
        shading=shading,
        cel_colors=cel,
        fill=fill,
        hatch=hatch,
    )


def line_style(options: Options) -> Any:
    """The :class:`~lineart.style.styles.Style` of ``--style`` (and ``--seed``), or None."""
    if options.style is None:
        return None
    from lineart.style.presets import load

    style = load(options.style)
    if options.seed is not None:
        from dataclasses import replace

        style = replace(style, seed=int(options.seed))
    return style


def check(options: Options) -> None:
    """Validate what needs more than one field (files, specs) before any mesh is loaded."""
    page = output_page(options)
    tone_options(options, page)
    line_style(options)
    if options.pens is not None:
        from lineart.plot.prepare import parse_pens

        parse_pens(options.pens)
    if options.sheet is not None:
        from lineart.plot.sheet import parse_views

        parse_views(options.sheet)


def make(
    renderer: Renderer | Scene,
    camera: Camera | dict | str | None = None,
    options: Options | None = None,
    *,
    camera_req: dict[str, Any] | None = None,
) -> Drawing:
    """The drawing ``options`` ask for, from ``camera`` (default: the options' camera) with a
    kept ``renderer`` (see the module docstring). Its ``write_options`` hold the page,
    precision and stroke widths, so ``drawing.save(path)`` writes what ``lineart render`` writes.
    ``camera_req``: what the job hash records of the camera (default :func:`camera_request`;
    batch turntables give their frame, known before the mesh is loaded)."""
    opts = options or DEFAULTS
    page = output_page(opts)
    tones = tone_options(opts, page)
    style = line_style(opts)
    widths = dict(opts.stroke_widths) if opts.stroke_widths else None
    cam = make_camera(renderer.mesh, camera, opts)
    if opts.sheet:
        from lineart.plot.sheet import sheet

        drawing = sheet(
            renderer,
            opts.sheet,
            projection=opts.projection,
            scale=opts.scale,
            page=page,
            options=opts,
            tone_options=tones,
        )
    else:
        from lineart.plot.layout import scaled_tone_options

        drawing = renderer.draw(cam, opts, tone_options=scaled_tone_options(tones, cam, opts.scale), line_style=style)
    source_path = renderer.source_path if isinstance(renderer, Renderer) else None
    name = Path(source_path).name if source_path else renderer.mesh.name
    explicit = camera is not None or opts.camera is not None or opts.eye is not None
    req = camera_req if camera_req is not None else camera_request(opts, cam if explicit else None)
    drawing.settings["job_hash"] = job_hash(opts, req, getattr(renderer, "digest", None), name)
    if opts.plot:
        from lineart.plot.prepare import prepare

        renderer._say("preparing for the plotter")
        drawing = prepare(
            drawing,
            page,
            scale=None if opts.sheet else opts.scale,
            simplify_mm=opts.simplify_mm,
            min_length_mm=opts.min_length_mm,
            pen_layers=opts.pen_layers,
            pens=opts.pens,
            optimize=opts.optimize,
            dedupe_segments=opts.dedupe,
            widths_mm=widths,
            precision=opts.precision,
            style=style if style is not None else "plotter",
            min_stroke_mm=opts.min_stroke_mm,
            coincide_mm=opts.coincide_mm,
        )
    elif opts.scale and not opts.sheet:
        from lineart.plot.layout import on_page

        drawing = on_page(drawing, page, scale=opts.scale)
    drawing.write_options = {
        "page": None if drawing.page is not None else page,
        "precision": opts.precision,
        "stroke_widths": widths,
    }
    return drawing


def document_bytes(drawing: Drawing, options: Options, fmt: str) -> bytes:
    """The bytes ``lineart render -o FILE.<fmt>`` writes for ``drawing`` and ``options`` (the
    writers write files atomically, so this goes through a private temporary folder)."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="lineart-") as tmp:
        path = Path(tmp) / f"drawing.{fmt}"
        drawing.save(path, format=fmt, **format_options(options, fmt))
        return path.read_bytes()


def format_options(options: Options, fmt: str) -> dict[str, Any]:
    """The write options of one output format (a file suffix) besides a drawing's
    ``write_options``: the plotter of ``.hpgl`` (``device``), the tone fills of ``.dxf``."""
    if fmt == "hpgl":
        return {"device": options.device}
    if fmt == "dxf":
        return {"tone_fills": options.dxf_tone_fills}
    return {}


def render(
    source: Any,
    camera: Camera | dict | str | None = None,
    options: Options | None = None,
    *,
    progress: ProgressFn | None = None,
    tolerances: Tolerances | None = None,
    **changes: Any,
) -> Drawing:
    """Render ``source`` (a path, ``trimesh.Trimesh``/``Scene`` or :class:`~lineart.mesh.model.Mesh`)
    to a drawing with ``options`` / keyword ``changes`` (:class:`~lineart.options.Options` fields):
    ``lineart.render("part.stl", view="iso", crease_deg=40, hidden=True)``. ``camera``: a
    :class:`Camera`, a camera dict or JSON path; otherwise the named ``view`` (perspective, fov 30
    degrees, unless ``ortho``) auto-framed at ``size`` = (width, height) pixels, default 1024x1024."""
    t = time.perf_counter()
    opts = Options.from_mapping(changes, base=options) if changes else (options or DEFAULTS)
    check(opts)
    renderer = Renderer(source, opts, progress=progress, tolerances=tolerances)
    drawing = make(renderer, camera, opts)
    drawing.stats.setdefault("seconds", {})["total"] = time.perf_counter() - t
    return drawing


__all__ = [
    "Renderer",
    "make",
    "render",
    "check",
    "job_hash",
    "format_options",
    "camera_request",
    "file_digest",
    "output_page",
    "tone_options",
    "line_style",
]
