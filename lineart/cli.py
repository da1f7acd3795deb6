"""The command line: ``lineart render | info``, a thin layer over :mod:`lineart.api`.

Every user mistake ends in one ``lineart: error: ...`` line on stderr and exit status 2, with
no output file left behind (outputs are written atomically).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from typing import Any

from . import __version__
from .errors import LineartError, OptionError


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

    from .camera import Camera, up_axis_rotation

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


def cmd_render(args: argparse.Namespace) -> int:
    from .api import Renderer
    from .mesh import Tolerances
    from .svg import Page

    if not args.output.lower().endswith(".svg"):
        raise OptionError(f"output must be an .svg file, got {args.output!r}")
    page = Page.parse(args.page, landscape=args.landscape, margin_mm=args.margin, fit=args.fit) if args.page else None
    widths = _widths(args.stroke_width) if args.stroke_width else None
    if args.seam_tol is not None and not args.seam_tol >= 0:
        raise OptionError("--seam-tol must be 0 or more")
    tol = Tolerances(seam=Tolerances().seam if args.seam_tol is None else args.seam_tol)
    progress = _Progress(not args.quiet)
    t = time.perf_counter()
    renderer = Renderer(args.mesh, up_axis=args.up_axis, tolerances=tol, progress=progress)
    cam = _camera_from_args(renderer, args)
    drawing = renderer.render(cam, crease_deg=args.crease, hidden=args.hidden, max_qi=args.max_qi)
    drawing.settings["job_hash"] = _render_job_hash(args, cam)  # the hash `lineart batch` writes too
    progress("writing SVG")
    drawing.to_svg(args.output, page=page, precision=args.precision, stroke_widths=widths)
    if args.save_camera:
        cam.save(args.save_camera)
    progress.done()
    for w in drawing.warnings:
        print(f"lineart: warning: {w}", file=sys.stderr)
    if args.stats:
        stats = dict(drawing.stats)
        stats["seconds"] = dict(stats["seconds"], total=time.perf_counter() - t)
        print(json.dumps(stats, indent=2, sort_keys=True))
    return 0


def _render_job_hash(args: argparse.Namespace, cam: Any) -> str:
    """The batch job hash of a `lineart render` call (see :func:`lineart.batch.job_hash`)."""
    from . import batch

    if args.camera or args.eye:
        view = batch.View.explicit(cam)
    else:
        view = batch.View.named(args.view, ortho=args.ortho, size=_size(args.size) if args.size else None,
                                fov_deg=args.fov)
    style = batch.Style(crease_deg=args.crease, hidden=args.hidden, max_qi=args.max_qi, page=args.page,
                        landscape=args.landscape, margin_mm=args.margin, fit=args.fit,
                        stroke_widths=tuple(_widths(args.stroke_width).items()) if args.stroke_width else (),
                        precision=args.precision)
    job = batch.Job(args.mesh, args.output, view, style, up_axis=args.up_axis, seam_tol=args.seam_tol)
    return batch.job_hash(job)


def cmd_batch(args: argparse.Namespace) -> int:
    import glob
    import os

    from . import batch

    spec = batch.load_spec(args.jobs) if args.jobs else {}
    # command-line paths are relative to the current folder, the file's to the file's folder
    def here(path: str | None, escape: bool = False) -> str | None:
        if not (args.jobs and path):
            return path
        return os.path.join(glob.escape(os.getcwd()) if escape else os.getcwd(), path)

    overrides = {k: getattr(args, k, None) for k in batch.SETTINGS}
    overrides.update(meshes=[here(g, escape=True) for g in args.glob or []] or None, views=args.views,
                     turntable=args.turntable, elevation=args.elevation, fps=args.fps,
                     output=here(args.output), preview=here(args.preview))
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
    from .api import Renderer
    from .edges import classify

    renderer = Renderer(args.mesh, up_axis=args.up_axis)
    info = renderer.mesh.summary()
    cam = _camera_from_args(renderer, args)
    edges = classify(renderer.mesh, cam, args.crease, cull=False)
    from .api import _edge_counts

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


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="lineart", description="Exact vector line art from 3D triangle meshes.")
    p.add_argument("--version", action="version", version=f"lineart {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)

    r = sub.add_parser("render", help="draw a mesh as a layered SVG")
    r.add_argument("mesh", help="mesh file (OBJ, PLY, STL, OFF, GLB/glTF, ... anything trimesh reads)")
    r.add_argument("-o", "--output", required=True, help="output SVG path")
    _add_camera_args(r)
    r.add_argument("--crease", type=float, default=60.0, help="crease angle between face normals, degrees (default 60)")
    r.add_argument("--hidden", action="store_true", help="also draw hidden lines, dashed, in a 'hidden' layer")
    r.add_argument("--max-qi", type=int, help="with --hidden: only lines behind at most N surfaces")
    r.add_argument("--page", help="page mode: A4 A3 A5 letter legal or WxHmm (sizes in mm)")
    r.add_argument("--landscape", action="store_true", help="landscape page")
    r.add_argument("--margin", type=float, default=10.0, help="page margin, mm (default 10)")
    r.add_argument("--fit", choices=("image", "content"), default="image", help="fit the image rectangle or the drawing's bounds")
    r.add_argument("--stroke-width", help="per-layer widths, e.g. silhouette=1.5,crease=0.7 (px, or mm on a page)")
    r.add_argument("--precision", type=int, default=3, help="decimals of coordinates (default 3)")
    r.add_argument("--seam-tol", type=float, help="stitching tolerance, fraction of the bounding-box diagonal (default 5e-4)")
    r.add_argument("--save-camera", metavar="CAM.json", help="write the camera used")
    r.add_argument("--stats", action="store_true", help="print counts and per-stage timings as JSON")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    r.set_defaults(func=cmd_render)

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
    b.set_defaults(func=cmd_batch)

    i = sub.add_parser("info", help="facts about a mesh, and its edge counts for a view")
    i.add_argument("mesh")
    i.add_argument("--json", action="store_true", help="print JSON")
    i.add_argument("--crease", type=float, default=60.0)
    _add_camera_args(i)
    i.set_defaults(func=cmd_info)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``lineart`` command; returns the exit status."""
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
