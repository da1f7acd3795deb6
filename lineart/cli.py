"""The command line: ``lineart render | info``, a thin layer over :mod:`lineart.api`.

Every user mistake ends in one ``lineart: error: ...`` line on stderr and exit status 2, with
no output file left behind (outputs are written atomically).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from collections.abc import Sequence
from typing import Any

from lineart.core.version import __version__
from lineart.core.errors import LineartError, OptionError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2 (argparse's own convention)
        self.exit(2, f"lineart: error: {message}\n")


def _floats(text: str, n: int, name: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(x) for x in text.replace(" ", "").split(","))
    except ValueError:
        raise OptionError(f"{name} must be {n} comma-separated numbers, got {text!r}") from None
    if len(vals) != n:
        raise OptionError(f"{name} must be {n} comma-separated numbers, got {text!r}")
    return vals


def _size(text: str) -> tuple[int, int]:
    parts = text.lower().split("x")
    try:
        w, h = (int(p) for p in parts)
    except ValueError:
        raise OptionError(f"size must be WIDTHxHEIGHT in pixels (e.g. 1024x768), got {text!r}") from None
    if w <= 0 or h <= 0:
        raise OptionError(f"size must be positive, got {text!r}")
    return w, h


def _widths(text: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in text.split(","):
        if not item.strip():
            continue
        if "=" not in item:
            raise OptionError(f"stroke width must be LAYER=WIDTH[,LAYER=WIDTH...], got {item!r}")
        k, v = item.split("=", 1)
        try:
            w = float(v)
        except ValueError:
            raise OptionError(f"stroke width of {k.strip()!r} is not a number: {v!r}") from None
        if not w > 0:
            raise OptionError(f"stroke width of {k.strip()!r} must be positive")
        out[k.strip()] = w
    return out


def _add_camera_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("camera (CAMERA.md)")
    g.add_argument("--camera", metavar="CAM.json", help="camera file (JSON)")
    g.add_argument("--view", default="iso", help="named view: front back left right top bottom iso (default iso)")
    g.add_argument("--ortho", action="store_true", help="orthographic named view")
    g.add_argument("--up-axis", help="world up axis: x y z -x -y -z (default: z for STL/PLY/OFF, y for OBJ/glTF)")
    g.add_argument("--eye", help="camera position x,y,z (world units); with it, --target and --up")
    g.add_argument("--target", help="point looked at x,y,z (default: bounding-box centre)")
    g.add_argument("--up", help="world vector that appears up x,y,z (default: the up axis)")
    g.add_argument("--fov", type=float, help="vertical field of view, degrees (default 30)")
    g.add_argument("--ortho-height", type=float, help="orthographic: world height of the image")
    g.add_argument("--size", help="image size WIDTHxHEIGHT in pixels (default 1024x1024)")


def _camera_from_args(renderer: Any, args: argparse.Namespace):
    import numpy as np

    from lineart.core.camera import Camera, up_axis_rotation

    size = _size(args.size) if args.size else None
    if args.camera:
        cam = Camera.from_file(args.camera)
        if args.size:
            cam = Camera(cam.eye, cam.target, cam.up, cam.fov_deg, cam.ortho_height, *size)
        return cam
    if args.eye:
        mesh = renderer.mesh
        eye = _floats(args.eye, 3, "--eye")
        target = _floats(args.target, 3, "--target") if args.target else tuple((mesh.bounds[0] + mesh.bounds[1]) / 2)
        up_axis = args.up_axis or mesh.up_axis
        up = _floats(args.up, 3, "--up") if args.up else tuple(up_axis_rotation(up_axis) @ np.array([0.0, 0.0, 1.0]))
        w, h = size or (1024, 1024)
        if args.ortho_height is not None:
            return Camera(eye, target, up, None, args.ortho_height, w, h)
        return Camera(eye, target, up, 30.0 if args.fov is None else args.fov, None, w, h)
    for flag in ("target", "up", "ortho_height"):
        if getattr(args, flag) is not None:
            raise OptionError(f"--{flag.replace('_', '-')} needs --eye (or use --camera / --view)")
    return renderer.camera(view=args.view, ortho=args.ortho, size=size, fov_deg=args.fov,
                           up_axis=args.up_axis)


def _add_tone_args(p: argparse.ArgumentParser) -> None:
    # let option values such as "-0.5,0.6,0.8" start with a minus (argparse would take them
    # for options); this parser has no option that looks like a negative number
    p._negative_number_matcher = re.compile(r"^-\.?\d[\d.,eE+-]*$")  # type: ignore[attr-defined]
    g = p.add_argument_group("tones and hatching (any of these turns tones on)")
    g.add_argument("--tones", type=int, help="number of tones: 2 (shadow, highlight) or 3 (shadow, mid, highlight; default)")
    g.add_argument("--light", metavar="X,Y,Z", help="world direction towards the light")
    g.add_argument("--light-camera", metavar="X,Y,Z", help="camera-frame direction towards the light (x right, y up, z to the viewer; default -0.5,0.6,0.8)")
    g.add_argument("--thresholds", help="ramp thresholds of n.L, e.g. 0.25,0.75 (default 0.5 for 2 tones)")
    g.add_argument("--ramp", metavar="FILE.png", help="1D ramp texture (e.g. 32x1): runs of equal texels are the tones")
    g.add_argument("--smooth-tones", action="store_true", help="interpolated vertex normals: round iso-line tone boundaries")
    g.add_argument("--cel-colors", help="cel colour per tone, dark to light: greys or #rrggbb (default 0.4,0.7,1.0)")
    g.add_argument("--ambient", type=float, help="ambient intensity Ai (default 0.8)")
    g.add_argument("--ambient-color", metavar="R,G,B", help="ambient colour Ac (default 0.075,0.075,0.2)")
    g.add_argument("--diffuse", type=float, help="diffuse intensity Di (default 1)")
    g.add_argument("--hatch", nargs="?", const="default", metavar="SPEC",
                   help="hatch-<tone> layers; SPEC e.g. shadow=4@45x,mid=6@45,highlight=none (px, or mm with --page)")
    g.add_argument("--no-tones", action="store_true", help="leave the filled tones layer out (e.g. hatching only)")
    g.add_argument("--no-lines", action="store_true", help="leave the line layers out")


def _tone_options(args: argparse.Namespace, page: Any) -> Any:
    """The :class:`lineart.tones.ToneOptions` the tone flags ask for (None: no tones)."""
    from lineart.fills.hatch import HatchSpec
    from lineart.fills.options import ToneOptions
    from lineart.fills.tones import Shading

    shading = None
    if args.ambient is not None or args.ambient_color or args.diffuse is not None:
        d = Shading()
        shading = Shading(d.ambient if args.ambient is None else args.ambient,
                          _floats(args.ambient_color, 3, "--ambient-color") if args.ambient_color else d.ambient_color,
                          d.diffuse if args.diffuse is None else args.diffuse)
    cel = None
    if args.cel_colors:
        cel = [c if c.startswith("#") else _floats(c, 1, "--cel-colors")[0] for c in args.cel_colors.replace(" ", "").split(",")]
    hatch = None
    if args.hatch is not None:
        hatch = HatchSpec.parse(args.hatch, unit="mm" if page is not None else "px", page=page)
    opts = ToneOptions.build(args.tones, light=_floats(args.light, 3, "--light") if args.light else None,
                             light_camera=_floats(args.light_camera, 3, "--light-camera") if args.light_camera else None,
                             thresholds=_floats(args.thresholds, args.thresholds.count(",") + 1, "--thresholds") if args.thresholds else None,
                             ramp=args.ramp, smooth=args.smooth_tones, shading=shading, cel_colors=cel,
                             fill=not args.no_tones, hatch=hatch)
    if args.no_lines and (opts is None or (not opts.fill and opts.hatch is None)):
        raise OptionError("--no-lines leaves nothing to draw: add tones (--tones, --hatch ...)")
    return opts


def _add_plot_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("pen plotters and sheets (lineart.plot, lineart.sheet)")
    g.add_argument("--plot", action="store_true",
                   help="plot-ready output: page in mm (A4 unless --page), no segment twice, simplified, ordered paths")
    g.add_argument("--simplify", type=float, default=0.05, metavar="MM", help="with --plot: simplification tolerance, mm (default 0.05; 0: off)")
    g.add_argument("--min-length", type=float, default=0.0, metavar="MM", help="with --plot: drop strokes shorter than this, mm")
    g.add_argument("--pen-layers", action="store_true", help="with --plot: numbered pen layers (1-silhouette, 2-crease ...)")
    g.add_argument("--pens", metavar="MAP", help="with --plot: line types to pens, e.g. silhouette=1,border=1,crease=2,hatch-*=3")
    g.add_argument("--no-optimize", action="store_true", help="with --plot: keep the pipeline's path order")
    g.add_argument("--no-dedupe", action="store_true", help="with --plot: keep segments that several layers draw")
    g.add_argument("--sheet", metavar="VIEWS", help="several orthographic views on one page, e.g. front,top,right,iso")
    g.add_argument("--projection", choices=("first", "third"), default="third", help="sheet arrangement (default third angle)")
    g.add_argument("--scale", help="drawing scale of orthographic views, e.g. 1:2 (world units taken as mm)")
    g.add_argument("--device", default="hp7475a", help="plotter for -o OUT.hpgl (vpype's configs; default hp7475a)")


class _Progress:
    """Stage messages on stderr, only when it is a terminal."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self.t0 = time.perf_counter()

    def __call__(self, msg: str) -> None:
        if self.enabled:
            sys.stderr.write(f"\r\033[K[{time.perf_counter() - self.t0:6.1f}s] {msg}")
            sys.stderr.flush()

    def done(self) -> None:
        if self.enabled:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()


def _check_output(path: str) -> None:
    """Refuse an output path that cannot be written, before the heavy work (the atomic write
    checks again and reports disk errors)."""
    import os
    from pathlib import Path

    from lineart.core.errors import OutputError

    p = Path(path)
    d = p.parent if str(p.parent) else Path(".")
    try:
        if p.is_dir():
            raise OutputError(f"cannot write {p}: it is a directory")
        if not d.exists():
            raise OutputError(f"cannot write {p}: directory {d} does not exist")
        if not d.is_dir():
            raise OutputError(f"cannot write {p}: {d} is not a directory")
        if not os.access(d, os.W_OK | os.X_OK):
            raise OutputError(f"cannot write {p}: directory {d} is not writable")
    except OSError as exc:  # e.g. a name too long, a directory that cannot be searched
        raise OutputError(f"cannot write {p}: {exc.strerror or exc}") from None


def _input_options(args: argparse.Namespace) -> dict[str, Any]:
    """``max_faces`` and ``drop_nan`` for :class:`lineart.api.Renderer`, validated."""
    if args.max_faces < 1:
        raise OptionError(f"--max-faces must be 1 or more, got {args.max_faces}")
    return {"max_faces": args.max_faces, "drop_nan": args.drop_nan}


def _add_input_args(p: argparse.ArgumentParser) -> None:
    from lineart.mesh.model import MAX_FACES

    p.add_argument("--max-faces", type=int, default=MAX_FACES, metavar="N",
                   help=f"refuse meshes with more triangles (default {MAX_FACES:,}; about 2 GB of memory per million)")
    p.add_argument("--drop-nan", action="store_true",
                   help="drop faces using NaN/infinite vertices (with a warning) instead of refusing the mesh")


def cmd_render(args: argparse.Namespace) -> int:
    from lineart.renderer import Renderer
    from lineart.mesh.model import Tolerances
    from lineart.core.units import Page

    out_kind = args.output.lower().rsplit(".", 1)[-1] if "." in args.output else ""
    if out_kind not in ("svg", "png", "hpgl"):
        raise OptionError(f"output must be an .svg file (or .png, rasterized, or .hpgl), got {args.output!r}")
    if args.compare and not args.compare.lower().endswith(".png"):
        raise OptionError(f"--compare report must be a .png path, got {args.compare!r}")
    page = Page.parse(args.page, landscape=args.landscape, margin_mm=args.margin, fit=args.fit) if args.page else None
    widths = _widths(args.stroke_width) if args.stroke_width else None
    line_style = None
    if args.style:
        from lineart.style.styles import load as load_style

        line_style = load_style(args.style)  # validated before the mesh is loaded
    plot = args.plot or out_kind == "hpgl"
    if page is None and (plot or args.sheet or args.scale):  # plotting, sheets and scales are on a page
        page = Page.parse("A4", landscape=args.landscape, margin_mm=args.margin, fit=args.fit)
    if out_kind == "png":  # a raster too big for memory is refused before any work
        from lineart.output.raster import check_png_request

        check_png_request(_size(args.size) if args.size else None, page)
    if (plot or args.sheet) and args.hatch is not None:
        args.no_tones = True  # fills neither plot nor go on sheets: the hatching draws the tones
    tone_opts = _tone_options(args, page)  # validated before the mesh is loaded
    if args.seam_tol is not None and not args.seam_tol >= 0:
        raise OptionError("--seam-tol must be 0 or more")
    tol = Tolerances(seam=Tolerances().seam if args.seam_tol is None else args.seam_tol)
    inputs = _input_options(args)
    for out in (args.output, args.save_camera, args.compare):
        if out:
            _check_output(out)  # before the heavy work: no render wasted on an unwritable path
    progress = _Progress(not args.quiet)
    t = time.perf_counter()
    renderer = Renderer(args.mesh, up_axis=args.up_axis, tolerances=tol, progress=progress, **inputs)
    cam = _camera_from_args(renderer, args)
    if args.sheet:
        from lineart.plot.sheet import sheet

        drawing = sheet(renderer, args.sheet, projection=args.projection, scale=args.scale, page=page,
                        crease_deg=args.crease, hidden=args.hidden, max_qi=args.max_qi, tones=tone_opts,
                        lines=not args.no_lines, **_curve_kwargs(args))
    else:
        from lineart.plot.prepare import scaled_tone_options

        drawing = renderer.render(cam, crease_deg=args.crease, hidden=args.hidden, max_qi=args.max_qi,
                                  tones=scaled_tone_options(tone_opts, cam, args.scale), lines=not args.no_lines,
                                  style=line_style, **_curve_kwargs(args))
    drawing.settings["job_hash"] = _render_job_hash(args, cam)  # the hash `lineart batch` writes too
    if plot:
        from lineart.plot.prepare import prepare

        progress("preparing for the plotter")
        drawing = prepare(drawing, page, scale=None if args.sheet else args.scale, simplify_mm=args.simplify,
                          min_length_mm=args.min_length, pen_layers=args.pen_layers, pens=args.pens,
                          optimize=not args.no_optimize, dedupe_segments=not args.no_dedupe,
                          widths_mm=widths, precision=args.precision,
                          style=line_style if line_style is not None else "plotter")
    elif args.scale and not args.sheet:
        from lineart.plot.prepare import on_page

        drawing = on_page(drawing, page, scale=args.scale)
    progress(f"writing {out_kind.upper()}")
    if out_kind == "hpgl":
        from lineart.vpype_plugin import write_hpgl

        drawing.warnings.extend(write_hpgl(drawing, args.output, device=args.device))
    elif out_kind == "png":
        from lineart.output.raster import write_png

        write_png(drawing, args.output, page=page, precision=args.precision, stroke_widths=widths)
    else:
        drawing.to_svg(args.output, page=page, precision=args.precision, stroke_widths=widths)
    if args.compare is not None:
        from pathlib import Path

        from lineart.inspect.compare import compare

        progress("comparing with a pyvista render")
        report = args.compare or str(Path(args.output).with_name(Path(args.output).stem + "-compare.png"))
        result = compare(renderer, drawing.svg_string(page=page, precision=args.precision, stroke_widths=widths))
        result.save(report)
        progress.done()
        print(_compare_summary(result, report), file=sys.stderr)
    if args.save_camera:
        cam.save(args.save_camera)
    progress.done()
    for w in drawing.warnings:
        print(f"lineart: warning: {w}", file=sys.stderr)
    if args.stats:
        from lineart.plot.prepare import travel

        stats = dict(drawing.stats)
        stats["seconds"] = dict(stats.get("seconds", {}), total=time.perf_counter() - t)
        stats["travel"] = travel(drawing)  # pen-down / pen-up length and paths per layer
        print(json.dumps(stats, indent=2, sort_keys=True))
    return 0


def _compare_summary(result: Any, report: str) -> str:
    r = result.report()
    tone = "" if r["tone_agreement"] is None else f", tone agreement {r['tone_agreement']:.4f}"
    return (f"lineart compare: line precision {r['line_precision']:.4f}, recall {r['line_recall']:.4f} "
            f"at {r['tolerance_px']:g} px{tone} -> {report}")


def cmd_preview(args: argparse.Namespace) -> int:
    from lineart.renderer import Renderer
    from lineart.inspect.preview import has_display, preview, screenshot

    if args.screenshot and not args.screenshot.lower().endswith(".png"):
        raise OptionError(f"--screenshot must be a .png path, got {args.screenshot!r}")
    if not args.screenshot and not has_display():
        raise OptionError("no display to open a window on: use --screenshot OUT.png")
    from lineart.fills.options import ToneOptions

    light = _floats(args.light_camera, 3, "--light-camera") if args.light_camera else None
    tones = ToneOptions.build(args.tones, light_camera=light, smooth=args.smooth_tones)  # None: grey surface
    renderer = Renderer(args.mesh, up_axis=args.up_axis)
    cam = _camera_from_args(renderer, args)
    drawing = renderer.render(cam, crease_deg=args.crease, hidden=not args.no_hidden)
    for w in drawing.warnings:
        print(f"lineart: warning: {w}", file=sys.stderr)
    if args.screenshot:
        screenshot(renderer, args.screenshot, drawing=drawing, line_width=args.line_width, tones=tones)
    else:
        preview(renderer, drawing=drawing, line_width=args.line_width, tones=tones).show(
            title=f"lineart preview: {renderer.mesh.name}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from lineart.renderer import Renderer
    from lineart.inspect.compare import compare

    if not args.output.lower().endswith(".png"):
        raise OptionError(f"report must be a .png path (report.json and -side.png go beside it), got {args.output!r}")
    renderer = Renderer(args.mesh, up_axis=args.up_axis)
    cam = None
    if args.camera or args.eye or args.view or args.ortho or args.fov is not None or args.size:
        args.view = args.view or "iso"
        cam = _camera_from_args(renderer, args)
    result = compare(renderer, args.svg, cam, crease_deg=args.crease, tolerance_px=args.tolerance)
    result.save(args.output)
    if args.json:
        print(json.dumps(result.report(), indent=2, sort_keys=True))
    else:
        print(_compare_summary(result, args.output))
    return 0


def _render_job_hash(args: argparse.Namespace, cam: Any) -> str:
    """The batch job hash of a `lineart render` call (see :func:`lineart.batch.job_hash`)."""
    import lineart.batch as batch

    if args.camera or args.eye:
        view = batch.View.explicit(cam)
    else:
        view = batch.View.named(args.view, ortho=args.ortho, size=_size(args.size) if args.size else None,
                                fov_deg=args.fov)
    curves = _curve_kwargs(args)
    style = batch.Style(crease_deg=args.crease, hidden=args.hidden, max_qi=args.max_qi, page=args.page,
                        landscape=args.landscape, margin_mm=args.margin, fit=args.fit,
                        stroke_widths=tuple(_widths(args.stroke_width).items()) if args.stroke_width else (),
                        precision=args.precision, contours=curves["contours"], suggestive=curves["suggestive"],
                        terminator=curves["terminator"], smooth_deg=curves["smooth_deg"], tones=args.tones,
                        line_style=args.style, intersections=curves["intersections"], hatch=args.hatch,
                        plot=bool(args.plot), simplify_mm=args.simplify, min_length_mm=args.min_length,
                        pen_layers=args.pen_layers, pens=args.pens)
    job = batch.Job(args.mesh, args.output, view, style, up_axis=args.up_axis, seam_tol=args.seam_tol)
    # every other option shaping the output, when not at its default, goes into the hash too
    defaults = vars(build_parser().parse_args(["render", args.mesh, "-o", args.output]))
    implied = {"no_tones"} if args.plot and args.hatch is not None else set()  # plotted hatching has no fills
    extra = {k: v for k, v in vars(args).items()
             if k not in _BATCH_HASHED and k not in implied and v != defaults.get(k)}
    return batch.job_hash(job, extra=extra)


#: `lineart render` options that the batch job hash covers (or that do not change the drawing).
_BATCH_HASHED = frozenset({
    "command", "func", "mesh", "output", "camera", "eye", "target", "up", "fov", "ortho_height", "view", "ortho",
    "size", "up_axis", "seam_tol", "crease", "hidden", "max_qi", "page", "landscape", "margin", "fit",
    "stroke_width", "precision", "quiet", "stats", "save_camera", "compare",
    "contours", "suggestive", "suggestive_threshold", "terminator", "smooth_deg", "tones", "style", "intersections",
    "hatch", "plot", "simplify", "min_length", "pen_layers", "pens",
})


def cmd_batch(args: argparse.Namespace) -> int:
    import glob
    import os

    import lineart.batch as batch

    spec = batch.load_spec(args.jobs) if args.jobs else {}
    # command-line paths are relative to the current folder, the file's to the file's folder
    def here(path: str | None, escape: bool = False) -> str | None:
        if not (args.jobs and path):
            return path
        return os.path.join(glob.escape(os.getcwd()) if escape else os.getcwd(), path)

    overrides = {k: getattr(args, k, None) for k in batch.SETTINGS}
    overrides.update(meshes=[here(g, escape=True) for g in args.glob or []] or None, views=args.views,
                     turntable=args.turntable, elevation=args.elevation, fps=args.fps,
                     output=here(args.output), preview=here(args.preview),
                     line_style=here(args.line_style) if args.line_style and args.line_style.lower().endswith(".toml")
                     else args.line_style)
    plan = batch.plan(spec, os.path.dirname(args.jobs) if args.jobs else ".", overrides)
    bar = batch.ProgressBar(len(plan.jobs), enabled=not args.quiet)
    try:
        report = batch.run(plan.jobs, workers=args.workers, dask=args.dask, resume=args.resume,
                           results=args.results, on_result=bar)
    finally:
        bar.close()
    batch.write_previews(plan, report)
    if args.manifest:
        report.write_manifest(args.manifest)
    for r in report.results:
        for w in r.warnings:
            print(f"lineart: warning: {r.job.output}: {w}", file=sys.stderr)
    for r in report.failed:
        print(f"lineart: failed: {r.job.output} ({r.job.mesh}, {r.job.view.label}): {r.reason}", file=sys.stderr)
    for path, why in report.previews.items():
        print(f"lineart: preview {path}: {why or 'written'}", file=sys.stderr)
    print(f"lineart batch: {report.summary()}", file=sys.stderr)
    return 1 if report.failed else 0


def cmd_info(args: argparse.Namespace) -> int:
    from lineart.renderer import Renderer
    from lineart.lines.edges import classify

    renderer = Renderer(args.mesh, up_axis=args.up_axis, **_input_options(args))
    for w in renderer.warnings:
        print(f"lineart: warning: {w}", file=sys.stderr)
    info = renderer.mesh.summary()
    cam = _camera_from_args(renderer, args)
    edges = classify(renderer.mesh, cam, args.crease, cull=False)
    from lineart.renderer import _edge_counts

    info["edge_counts"] = _edge_counts(edges)
    info["edge_counts_view"] = args.view if not (args.camera or args.eye) else "camera"
    if args.json:
        print(json.dumps(info, indent=2, sort_keys=True))
        return 0
    lo, hi = info["bounds"]
    print(f"{info['name']}: {info['faces']} faces, {info['vertices']} vertices, {info['edges']} edges, "
          f"{info['parts']} parts")
    print(f"bounds: [{', '.join(f'{v:.6g}' for v in lo)}] .. [{', '.join(f'{v:.6g}' for v in hi)}]  (up: {info['up_axis']})")
    print(f"watertight: {'yes' if info['watertight'] else 'no'}; border edges: {info['border_edges']}; "
          f"non-manifold edges: {info['non_manifold_edges']}")
    print("materials: " + (", ".join(m["name"] for m in info["materials"]) or "none"))
    print(f"cleaning: {info['cleaning']}")
    ec = info["edge_counts"]
    print(f"edges for view {info['edge_counts_view']} (crease {args.crease:g} deg): silhouette {ec['silhouette']}, "
          f"border {ec['border']}, crease {ec['crease']}, material {ec['material']}, non-manifold {ec['non_manifold']}")
    return 0


def _add_curve_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("line types beyond mesh edges")
    g.add_argument("--contours", choices=("mesh", "smooth"), default="mesh",
                   help="mesh silhouettes (default) or the smooth surface's contour, in a 'contour' layer")
    g.add_argument("--suggestive", action="store_true", help="suggestive contours, in a 'suggestive' layer")
    g.add_argument("--suggestive-threshold", type=float, metavar="T",
                   help="suggestive-contour threshold (default 0.01; implies --suggestive)")
    g.add_argument("--terminator", action="store_true",
                   help="light terminator: n.L iso-lines at the tone thresholds (--thresholds, --light...), 'terminator' layer")
    g.add_argument("--smooth-angle", type=float, metavar="DEG", dest="smooth_deg",
                   help="smooth curves interpolate normals across edges turning less than this "
                        "(degrees; default 40 or --crease, whichever is smaller)")
    g.add_argument("--intersections", action=argparse.BooleanOptionalAction, default=True,
                   help="lines where surfaces pass through each other (default on)")


def _curve_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """The :meth:`lineart.Renderer.render` keywords of the line-type flags."""
    suggestive: Any = False
    if args.suggestive_threshold is not None:
        suggestive = args.suggestive_threshold
    elif args.suggestive:
        suggestive = True
    return {"contours": args.contours, "suggestive": suggestive, "terminator": bool(args.terminator),
            "smooth_deg": args.smooth_deg, "intersections": bool(args.intersections)}


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="lineart", description="Exact vector line art from 3D triangle meshes.")
    p.add_argument("--version", action="version", version=f"lineart {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)

    r = sub.add_parser("render", help="draw a mesh as a layered SVG")
    r.add_argument("mesh", help="mesh file (OBJ, PLY, STL, OFF, GLB/glTF, ... anything trimesh reads)")
    r.add_argument("-o", "--output", required=True, help="output path: .svg, or .png (the same drawing rasterized)")
    _add_camera_args(r)
    r.add_argument("--crease", type=float, default=60.0, help="crease angle between face normals, degrees (default 60)")
    _add_tone_args(r)
    r.add_argument("--hidden", action="store_true", help="also draw hidden lines, dashed, in a 'hidden' layer")
    r.add_argument("--max-qi", type=int, help="with --hidden: only lines behind at most N surfaces")
    _add_curve_args(r)
    r.add_argument("--page", help="page mode: A4 A3 A5 letter legal or WxHmm (sizes in mm)")
    r.add_argument("--landscape", action="store_true", help="landscape page")
    r.add_argument("--margin", type=float, default=10.0, help="page margin, mm (default 10)")
    r.add_argument("--fit", choices=("image", "content"), default="image", help="fit the image rectangle or the drawing's bounds")
    r.add_argument("--stroke-width", help="per-layer widths, e.g. silhouette=1.5,crease=0.7 (px, or mm on a page)")
    r.add_argument("--style", metavar="STYLE.toml|PRESET",
                   help="line style: technical, ink, sketch, plotter, or a TOML file (weights, tapers, dashes, sketchy strokes)")
    _add_plot_args(r)
    r.add_argument("--precision", type=int, default=3, help="decimals of coordinates (default 3)")
    r.add_argument("--seam-tol", type=float, help="stitching tolerance, fraction of the bounding-box diagonal (default 5e-4)")
    _add_input_args(r)
    r.add_argument("--save-camera", metavar="CAM.json", help="write the camera used")
    r.add_argument("--stats", action="store_true", help="print counts and per-stage timings as JSON")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    r.add_argument("--compare", nargs="?", const="", metavar="REPORT.png",
                   help="then compare with a pyvista render (default report: OUT-compare.png, with .json and -side.png)")
    r.set_defaults(func=cmd_render)

    v = sub.add_parser("preview", help="pyvista view of the mesh with its classified edges (needs lineart[preview])")
    v.add_argument("mesh", help="mesh file")
    _add_camera_args(v)
    v.add_argument("--crease", type=float, default=60.0, help="crease angle between face normals, degrees (default 60)")
    v.add_argument("--no-hidden", action="store_true", help="leave hidden lines out (default: drawn faint)")
    v.add_argument("--line-width", type=float, default=2.0, help="line width in pixels (default 2)")
    v.add_argument("--screenshot", metavar="OUT.png", help="render off-screen to a PNG instead of opening a window")
    v.add_argument("--tones", type=int, help="colour the surface by its cel tones (2 to 8), unlit, like render's fills")
    v.add_argument("--light-camera", metavar="X,Y,Z",
                   help="camera-frame direction towards the light (default -0.5,0.6,0.8; turns tones on)")
    v.add_argument("--smooth-tones", action="store_true",
                   help="tones from interpolated vertex normals (on its own: 3 tones)")
    v.set_defaults(func=cmd_preview)

    c = sub.add_parser("compare", help="score an SVG against a pyvista render of the mesh (needs lineart[preview])")
    c.add_argument("mesh", help="mesh file the SVG was drawn from")
    c.add_argument("--svg", required=True, help="the drawing (camera and crease default to its metadata)")
    c.add_argument("-o", "--output", required=True, metavar="REPORT.png",
                   help="overlay image; REPORT.json and REPORT-side.png are written beside it")
    _add_camera_args(c)
    c.set_defaults(view=None)
    c.add_argument("--crease", type=float, help="crease angle, degrees (default: the SVG's, else 60)")
    c.add_argument("--tolerance", type=float, default=2.0, help="match distance in pixels (default 2)")
    c.add_argument("--json", action="store_true", help="print the report as JSON")
    c.set_defaults(func=cmd_compare)

    b = sub.add_parser("batch", help="render many meshes x views x styles, in parallel")
    b.add_argument("jobs", nargs="?", help="jobs file (.toml or .json): meshes, views, cameras, styles, output")
    b.add_argument("--glob", action="append", metavar="PATTERN", help="mesh files, e.g. 'parts/*.stl' (repeatable)")
    b.add_argument("--views", help="comma-separated named views or camera names (default iso)")
    b.add_argument("--turntable", type=int, metavar="N", help="N views around the up axis, one framing for all")
    b.add_argument("--elevation", type=float, metavar="DEG", help="turntable camera height above the horizon, degrees (default 30)")
    b.add_argument("--preview", metavar="PATTERN", help="animated SVG of each turntable, e.g. 'out/{stem}-turn.svg'")
    b.add_argument("--fps", type=float, help="preview frames per second (default 12)")
    b.add_argument("-o", "--output", metavar="PATTERN", help="output SVG pattern (default {stem}-{view}.svg): "
                   "{stem} {name} {parent} {view} {style} {index}")
    b.add_argument("--workers", type=int, help="local worker processes, or size of --dask local (default: all cores)")
    b.add_argument("--dask", metavar="ADDRESS", help="run on Dask: 'local' (a LocalCluster) or tcp://host:8786")
    b.add_argument("--results", choices=("write", "stream"), default="write",
                   help="workers write the SVGs (default), or stream them back to be written here")
    b.add_argument("--resume", action="store_true", help="skip outputs already made from the same input, camera and settings")
    b.add_argument("--manifest", metavar="OUT.json|OUT.csv", help="write a manifest of every job")
    b.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    g = b.add_argument_group("settings (override the jobs file's top level)")
    g.add_argument("--size", help="image size WIDTHxHEIGHT in pixels (default 1024x1024)")
    g.add_argument("--ortho", action="store_true", default=None, help="orthographic named views")
    g.add_argument("--fov", type=float, help="vertical field of view, degrees (default 30)")
    g.add_argument("--up-axis", help="world up axis: x y z -x -y -z")
    g.add_argument("--crease", type=float, help="crease angle between face normals, degrees (default 60)")
    g.add_argument("--hidden", action="store_true", default=None, help="also draw hidden lines")
    g.add_argument("--max-qi", type=int, help="with --hidden: only lines behind at most N surfaces")
    g.add_argument("--page", help="page mode: A4 A3 A5 letter legal or WxHmm")
    g.add_argument("--landscape", action="store_true", default=None, help="landscape page")
    g.add_argument("--margin", type=float, help="page margin, mm (default 10)")
    g.add_argument("--fit", choices=("image", "content"), help="fit the image rectangle or the drawing's bounds")
    g.add_argument("--stroke-width", help="per-layer widths, e.g. silhouette=1.5,crease=0.7")
    g.add_argument("--precision", type=int, help="decimals of coordinates (default 3)")
    g.add_argument("--seam-tol", type=float, help="stitching tolerance, fraction of the bounding-box diagonal")
    g.add_argument("--contours", choices=("mesh", "smooth"), help="mesh silhouettes (default) or smooth contours")
    g.add_argument("--suggestive", action="store_true", default=None, help="suggestive contours")
    g.add_argument("--terminator", action="store_true", default=None, help="light terminator lines")
    g.add_argument("--smooth-angle", type=float, metavar="DEG", help="smoothing angle of the smooth curves, degrees")
    g.add_argument("--tones", type=int, help="cel-shaded tone regions: the number of tones (2 to 8)")
    g.add_argument("--line-style", metavar="STYLE.toml|PRESET", help="line style: technical ink sketch plotter or a file")
    g.add_argument("--hatch", nargs="?", const="default", metavar="SPEC", help="hatch the tones (SPEC as for render)")
    g.add_argument("--plot", action="store_true", default=None, help="plot-ready output (A4 unless --page), as render --plot")
    g.add_argument("--simplify", type=float, metavar="MM", help="with --plot: simplification tolerance, mm (default 0.05)")
    g.add_argument("--min-length", type=float, metavar="MM", help="with --plot: drop strokes shorter than this, mm")
    g.add_argument("--pen-layers", action="store_true", default=None, help="with --plot: numbered pen layers")
    g.add_argument("--pens", metavar="MAP", help="with --plot: line types to pens, e.g. silhouette=1,hatch-*=3")
    b.set_defaults(func=cmd_batch)

    i = sub.add_parser("info", help="facts about a mesh, and its edge counts for a view")
    i.add_argument("mesh")
    i.add_argument("--json", action="store_true", help="print JSON")
    i.add_argument("--crease", type=float, default=60.0)
    _add_input_args(i)
    _add_camera_args(i)
    i.set_defaults(func=cmd_info)
    return p


def _tune_process() -> None:
    """Process-wide tuning that only the command-line process may do (a library must not change
    global state): numpy asks the kernel for transparent huge pages on large arrays, and on
    virtual machines the first touch of such pages is slow (measured: 5x slower allocation of the
    pipeline's large temporaries). Off unless the user chose with ``NUMPY_MADVISE_HUGEPAGE``."""
    import os

    import numpy as np

    if "NUMPY_MADVISE_HUGEPAGE" not in os.environ:
        try:
            np._core.multiarray._set_madvise_hugepage(False)
        except AttributeError:  # pragma: no cover - other numpy layouts
            pass


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``lineart`` command; returns the exit status."""
    _tune_process()
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.func(args))
    except LineartError as exc:
        print(f"lineart: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("lineart: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
