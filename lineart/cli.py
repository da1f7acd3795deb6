"""The command line: ``lineart render | preview | compare | batch | info | studio``, a thin layer over
:mod:`lineart.recipe`.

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
from typing import Any, NoReturn

from lineart.core.errors import LineartError, OptionError
from lineart.core.version import __version__
from lineart.options import add_arguments, from_namespace


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2 (argparse's own convention)
        self.exit(2, f"lineart: error: {message}\n")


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


def cmd_render(args: argparse.Namespace) -> int:
    from lineart.drawing import writer_formats
    from lineart.recipe import Renderer, check, format_options, make, output_page

    out_kind = args.output.lower().rsplit(".", 1)[-1] if "." in args.output else ""
    if out_kind not in writer_formats():
        known = ", ".join("." + f for f in writer_formats())
        raise OptionError(f"output must be a file ending in {known}, got {args.output!r}")
    if args.compare and not args.compare.lower().endswith(".png"):
        raise OptionError(f"--compare report must be a .png path, got {args.compare!r}")
    opts = from_namespace(args)
    if out_kind == "hpgl" and not opts.plot:
        opts = opts.replace(plot=True)  # a plotter file is plot-ready
    check(opts)  # validated before the mesh is loaded
    if out_kind == "png":  # a raster too big for memory is refused before any work
        from lineart.output.raster import check_png_request

        check_png_request(opts.size, output_page(opts))
    for out in (args.output, args.save_camera, args.compare):
        if out:
            _check_output(out)  # before the heavy work: no render wasted on an unwritable path
    progress = _Progress(not args.quiet)
    t = time.perf_counter()
    renderer = Renderer(args.mesh, opts, progress=progress)
    drawing = make(renderer, None, opts)
    progress(f"writing {out_kind.upper()}")
    drawing.save(args.output, **format_options(opts, out_kind))
    if args.compare is not None:
        from pathlib import Path

        from lineart.inspect.compare import compare

        progress("comparing with a pyvista render")
        report = args.compare or str(Path(args.output).with_name(Path(args.output).stem + "-compare.png"))
        result = compare(renderer, drawing.svg_string())
        result.save(report)
        progress.done()
        print(_compare_summary(result, report), file=sys.stderr)
    if args.save_camera:
        drawing.camera.save(args.save_camera)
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
    return (
        f"lineart compare: line precision {r['line_precision']:.4f}, recall {r['line_recall']:.4f} "
        f"at {r['tolerance_px']:g} px{tone} -> {report}"
    )


def cmd_preview(args: argparse.Namespace) -> int:
    from lineart.inspect.preview import has_display, preview, screenshot
    from lineart.recipe import Renderer, make, tone_options

    if args.screenshot and not args.screenshot.lower().endswith(".png"):
        raise OptionError(f"--screenshot must be a .png path, got {args.screenshot!r}")
    if not args.screenshot and not has_display():
        raise OptionError("no display to open a window on: use --screenshot OUT.png")
    opts = from_namespace(args).replace(hidden=not args.no_hidden)
    renderer = Renderer(args.mesh, opts)
    drawing = make(renderer, None, opts)
    tones = tone_options(opts)  # None: the grey surface
    for w in drawing.warnings:
        print(f"lineart: warning: {w}", file=sys.stderr)
    if args.screenshot:
        screenshot(renderer, args.screenshot, drawing=drawing, line_width=args.line_width, tones=tones)
    else:
        preview(renderer, drawing=drawing, line_width=args.line_width, tones=tones).show(
            title=f"lineart preview: {renderer.mesh.name}"
        )
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from lineart.inspect.compare import compare
    from lineart.recipe import Renderer

    if not args.output.lower().endswith(".png"):
        raise OptionError(f"report must be a .png path (report.json and -side.png go beside it), got {args.output!r}")
    opts = from_namespace(args)
    renderer = Renderer(args.mesh, opts)
    cam = None
    if any(v is not None for k, v in vars(args).items() if k.startswith("opt_") and k != "opt_crease_deg"):
        cam = renderer.camera(None, opts)
    crease = None if args.opt_crease_deg is None else opts.crease_deg
    result = compare(renderer, args.svg, cam, crease_deg=crease, tolerance_px=args.tolerance)
    result.save(args.output)
    if args.json:
        print(json.dumps(result.report(), indent=2, sort_keys=True))
    else:
        print(_compare_summary(result, args.output))
    return 0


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

    overrides: dict[str, Any] = {k[4:]: v for k, v in vars(args).items() if k.startswith("opt_") and v is not None}
    for key in ("style", "ramp"):  # command-line paths are relative to the current folder
        value = overrides.get(key)
        if value and (key == "ramp" or value.lower().endswith(".toml")):
            overrides[key] = here(value)
    overrides.update(
        meshes=[here(g, escape=True) for g in args.glob or []] or None,
        views=args.views,
        turntable=args.turntable,
        elevation=args.elevation,
        fps=args.fps,
        output=here(args.output),
        preview=here(args.preview),
    )
    plan = batch.plan(spec, os.path.dirname(args.jobs) if args.jobs else ".", overrides)
    bar = batch.ProgressBar(len(plan.jobs), enabled=not args.quiet)
    try:
        report = batch.run(
            plan.jobs, workers=args.workers, dask=args.dask, resume=args.resume, results=args.results, on_result=bar
        )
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
    from lineart.lines.edges import classify
    from lineart.recipe import Renderer
    from lineart.renderer import _edge_counts

    opts = from_namespace(args)
    renderer = Renderer(args.mesh, opts)
    for w in renderer.warnings:
        print(f"lineart: warning: {w}", file=sys.stderr)
    info = renderer.mesh.summary()
    cam = renderer.camera(None, opts)
    edges = classify(renderer.mesh, cam, opts.crease_deg, cull=False)
    info["edge_counts"] = _edge_counts(edges)
    info["edge_counts_view"] = opts.view if not (opts.camera or opts.eye) else "camera"
    if args.json:
        print(json.dumps(info, indent=2, sort_keys=True))
        return 0
    lo, hi = info["bounds"]
    print(
        f"{info['name']}: {info['faces']} faces, {info['vertices']} vertices, {info['edges']} edges, "
        f"{info['parts']} parts"
    )
    lo_text, hi_text = ", ".join(f"{v:.6g}" for v in lo), ", ".join(f"{v:.6g}" for v in hi)
    print(f"bounds: [{lo_text}] .. [{hi_text}]  (up: {info['up_axis']})")
    print(
        f"watertight: {'yes' if info['watertight'] else 'no'}; border edges: {info['border_edges']}; "
        f"non-manifold edges: {info['non_manifold_edges']}"
    )
    print("materials: " + (", ".join(m["name"] for m in info["materials"]) or "none"))
    print(f"cleaning: {info['cleaning']}")
    ec = info["edge_counts"]
    print(
        f"edges for view {info['edge_counts_view']} (crease {opts.crease_deg:g} deg): silhouette {ec['silhouette']}, "
        f"border {ec['border']}, crease {ec['crease']}, material {ec['material']}, non-manifold {ec['non_manifold']}"
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``lineart`` command line; the drawing options come from :mod:`lineart.options`."""
    p = _Parser(prog="lineart", description="Exact vector line art from 3D triangle meshes.")
    p.add_argument("--version", action="version", version=f"lineart {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)

    r = sub.add_parser("render", help="draw a mesh as a layered SVG (or PNG, HPGL, ...)")
    _allow_negative_values(r)
    r.add_argument("mesh", help="mesh file (OBJ, PLY, STL, OFF, GLB/glTF, ... anything trimesh reads)")
    r.add_argument(
        "-o",
        "--output",
        required=True,
        help="output file: .svg, .png (the drawing rasterized), .pdf, .dxf, .hpgl (plot-ready)",
    )
    add_arguments(r, "render")
    g = r.add_argument_group("Run")
    g.add_argument("--save-camera", metavar="CAM.json", help="write the camera used")
    g.add_argument("--stats", action="store_true", help="print counts and per-stage timings as JSON")
    g.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    g.add_argument(
        "--compare",
        nargs="?",
        const="",
        metavar="REPORT.png",
        help="then compare with a pyvista render (default report: OUT-compare.png, with .json and -side.png)",
    )
    r.set_defaults(func=cmd_render)

    v = sub.add_parser("preview", help="pyvista view of the mesh with its classified edges (needs lineart[preview])")
    _allow_negative_values(v)
    v.add_argument("mesh", help="mesh file")
    add_arguments(
        v, "render", groups=("camera", "input"), names=("crease_deg", "tones", "light_camera", "smooth_tones")
    )
    v.add_argument("--no-hidden", action="store_true", help="leave hidden lines out (default: drawn faint)")
    v.add_argument("--line-width", type=float, default=2.0, help="line width in pixels (default 2)")
    v.add_argument("--screenshot", metavar="OUT.png", help="render off-screen to a PNG instead of opening a window")
    v.set_defaults(func=cmd_preview)

    c = sub.add_parser("compare", help="score an SVG against a pyvista render of the mesh (needs lineart[preview])")
    c.add_argument("mesh", help="mesh file the SVG was drawn from")
    c.add_argument("--svg", required=True, help="the drawing (camera and crease default to its metadata)")
    c.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="REPORT.png",
        help="overlay image; REPORT.json and REPORT-side.png are written beside it",
    )
    add_arguments(c, "render", groups=("camera",), names=("crease_deg",))
    c.add_argument("--tolerance", type=float, default=2.0, help="match distance in pixels (default 2)")
    c.add_argument("--json", action="store_true", help="print the report as JSON")
    c.set_defaults(func=cmd_compare)

    b = sub.add_parser("batch", help="render many meshes x views x styles, in parallel")
    _allow_negative_values(b)
    b.add_argument("jobs", nargs="?", help="jobs file (.toml or .json): meshes, views, cameras, styles, output")
    g = b.add_argument_group("Jobs")
    g.add_argument("--glob", action="append", metavar="PATTERN", help="mesh files, e.g. 'parts/*.stl' (repeatable)")
    g.add_argument("--views", help="comma-separated named views or camera names (default iso)")
    g.add_argument("--turntable", type=int, metavar="N", help="N views around the up axis, one framing for all")
    g.add_argument(
        "--elevation", type=float, metavar="DEG", help="turntable camera height above the horizon, degrees (default 30)"
    )
    g.add_argument("--preview", metavar="PATTERN", help="animated SVG of each turntable, e.g. 'out/{stem}-turn.svg'")
    g.add_argument("--fps", type=float, help="preview frames per second (default 12)")
    g.add_argument(
        "-o",
        "--output",
        metavar="PATTERN",
        help="output SVG pattern (default {stem}-{view}.svg): {stem} {name} {parent} {view} {style} {index}",
    )
    g.add_argument("--workers", type=int, help="local worker processes, or size of --dask local (default: all cores)")
    g.add_argument("--dask", metavar="ADDRESS", help="run on Dask: 'local' (a LocalCluster) or tcp://host:8786")
    g.add_argument(
        "--results",
        choices=("write", "stream"),
        default="write",
        help="workers write the SVGs (default), or stream them back to be written here",
    )
    g.add_argument(
        "--resume", action="store_true", help="skip outputs already made from the same input, camera and settings"
    )
    g.add_argument("--manifest", metavar="OUT.json|OUT.csv", help="write a manifest of every job")
    g.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    add_arguments(b, "batch")  # the drawing options override the jobs file's top level
    b.set_defaults(func=cmd_batch)

    i = sub.add_parser("info", help="facts about a mesh, and its edge counts for a view")
    i.add_argument("mesh")
    i.add_argument("--json", action="store_true", help="print JSON")
    add_arguments(i, "render", groups=("camera", "input"), names=("crease_deg",))
    i.set_defaults(func=cmd_info)

    from lineart.studio.cli import add_parser as add_studio  # lineart studio (lineart/studio/cli.py)

    add_studio(sub)
    return p


def _allow_negative_values(p: argparse.ArgumentParser) -> None:
    """Let option values such as ``-0.5,0.6,0.8`` start with a minus (argparse would take them
    for options); these parsers have no option that looks like a negative number."""
    p._negative_number_matcher = re.compile(r"^-\.?\d[\d.,eE+-]*$")


def _tune_process() -> None:
    """Process-wide tuning that only the command-line process may do (a library must not change
    global state): numpy asks the kernel for transparent huge pages on large arrays, and on
    virtual machines the first touch of such pages is slow (measured: 5x slower allocation of the
    pipeline's large temporaries). Off unless the user chose with ``NUMPY_MADVISE_HUGEPAGE``."""
    import os

    import numpy as np

    if "NUMPY_MADVISE_HUGEPAGE" not in os.environ:
        # numpy 2 keeps it in np._core, numpy 1 in np.core; neither is public, so looked up by name
        core = getattr(np, "_core", None) or getattr(np, "core", None)
        set_hugepage = getattr(getattr(core, "multiarray", None), "_set_madvise_hugepage", None)
        if set_hugepage is not None:
            set_hugepage(False)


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
