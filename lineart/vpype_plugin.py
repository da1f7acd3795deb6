"""vpype integration (the ``lineart[plotter]`` extra): a ``lineart`` command for vpype's
pipeline, conversion of drawings to vpype documents, and HPGL through vpype's own writer.

Registered through vpype's ``vpype.plugins`` entry-point group, so once lineart is installed
with the extra::

    vpype lineart model.stl --view iso --crease 40 linemerge linesort write out.svg
    vpype lineart part.stl --sheet front,top,right,iso --scale 1:2 show

Every lineart layer (line type, hatch tone, or pen with ``--pens``) becomes one vpype layer,
with its name (``vp_name``), colour and pen width; the page size is set. The geometry is
plot-ready (:func:`lineart.plot.prepare`: no segment twice, simplified, ordered) unless
``--raw`` is given.

Only this module imports vpype; the rest of lineart works without it.
"""

from __future__ import annotations

import argparse
import io
import re
from pathlib import Path
from typing import Any

import numpy as np

from lineart.core.paths import Paths
from lineart.core.errors import OptionError, OutputError

#: CSS pixels (vpype's unit) per millimetre.
PX_PER_MM = 96.0 / 25.4


def _vpype():
    try:
        import vpype
    except ImportError:  # pragma: no cover - depends on the environment
        raise OptionError("vpype is not installed: pip install 'lineart[plotter]'") from None
    return vpype


def layer_ids(drawing: "Any") -> list[int]:
    """The vpype layer id of every layer: its pen number when the layers are numbered pens
    (``1-silhouette``), else its position (1, 2, ...), as ``vpype read`` numbers the groups."""
    pens = drawing.settings.get("plot", {}).get("pen_layers", False)
    out = []
    for i, layer in enumerate(drawing.layers):
        m = re.match(r"(\d+)-", layer.name) if pens else None
        out.append(int(m.group(1)) if m else i + 1)
    return out


def to_document(drawing: "Any", *, page: Any = "A4", **plot_options: Any) -> "Any":
    """A :class:`vpype.Document` (CSS pixels) with one layer per polyline layer of ``drawing``.

    A drawing that is not yet on a page is made plot-ready first (:func:`lineart.plot.prepare`
    with ``page`` and ``plot_options``); a drawing on a page is converted as it is.
    """
    vp = _vpype()
    from lineart.style.defaults import DEFAULT_STYLES
    from lineart.plot.prepare import prepare

    if getattr(drawing, "page", None) is None:
        drawing = prepare(drawing, page, **plot_options)
    doc = vp.Document()
    for lid, layer in zip(layer_ids(drawing), drawing.layers):
        if not isinstance(layer.paths, Paths) or len(layer.paths) == 0:
            continue
        lc = vp.LineCollection()
        p = layer.paths
        z = (p.vertices[:, 0] + 1j * p.vertices[:, 1]) * PX_PER_MM
        for i in range(len(p)):
            a, b = int(p.offsets[i]), int(p.offsets[i + 1])
            line = z[a:b]
            if p.closed[i] and len(line) > 1:
                line = np.append(line, line[0])
            lc.append(line)
        doc.add(lc, lid)
        style = dict(DEFAULT_STYLES.get(layer.name, DEFAULT_STYLES["crease"]))
        style.update(layer.style or {})
        doc.layers[lid].set_property(vp.METADATA_FIELD_NAME, layer.name)
        doc.layers[lid].set_property(vp.METADATA_FIELD_COLOR, vp.Color(str(style.get("stroke", "#000000"))))
        doc.layers[lid].set_property(vp.METADATA_FIELD_PEN_WIDTH, float(style.get("width_mm", 0.25)) * PX_PER_MM)
    pg = drawing.page
    doc.page_size = (pg.width_mm * PX_PER_MM, pg.height_mm * PX_PER_MM)
    return doc


def _paper_name(width_mm: float, height_mm: float) -> str:
    from lineart.core.units import PAGE_SIZES_MM

    dims = sorted((round(width_mm, 1), round(height_mm, 1)))
    for name, (w, h) in PAGE_SIZES_MM.items():
        if sorted((round(w, 1), round(h, 1))) == dims:
            return name.lower()
    raise OptionError(f"HPGL needs a standard paper size (A3, A4, letter ...), not {width_mm:g}x{height_mm:g} mm")


def hpgl_string(drawing: "Any", device: str = "hp7475a", *, paper: str | None = None,
                velocity: int | None = None, center: bool = False) -> tuple[str, list[str]]:
    """HPGL for a drawing on a page, written by vpype's HPGL writer for ``device`` (one of
    vpype's configured plotters, e.g. ``hp7475a``, ``hp7440a``, ``designmate``). ``paper``
    defaults to the drawing's page (``a4``, ``a3``, ``letter`` ...). Returns ``(text, notes)``:
    the notes are vpype's messages for the plotter and paper (e.g. "configure metric mode")."""
    vp = _vpype()
    if getattr(drawing, "page", None) is None:
        raise OptionError("HPGL needs a drawing on a page (lineart.plot.prepare)")
    pg = drawing.page
    paper = paper or _paper_name(pg.width_mm, pg.height_mm)
    plotter = vp.config_manager.get_plotter_config(device)
    if plotter is None:
        raise OptionError(f"vpype knows no plotter {device!r}")
    paper_cfg = plotter.paper_config(paper)
    if paper_cfg is None:
        names = ", ".join(p.name for p in plotter.paper_configs)
        raise OptionError(f"plotter {device!r} has no paper {paper!r} (it has: {names})")
    doc = to_document(drawing)
    out = io.StringIO()
    try:
        vp.write_hpgl(out, doc, page_size=paper, landscape=pg.width_mm > pg.height_mm, center=center,
                      device=device, velocity=velocity, quiet=True)
    except ValueError as exc:
        raise OptionError(f"HPGL: {exc}") from None
    notes = [s for s in (plotter.info, paper_cfg.info) if s]
    return out.getvalue(), notes


def write_hpgl(drawing: "Any", path: str | Path, device: str = "hp7475a", **options: Any) -> list[str]:
    """Write :func:`hpgl_string` atomically; returns vpype's notes for the plotter."""
    from lineart.core.atomic import atomic_write_text

    text, notes = hpgl_string(drawing, device, **options)
    if not text:
        raise OutputError("nothing to plot: the drawing is empty")
    atomic_write_text(Path(path), text)
    return notes


def render_for_plot(mesh: str, args: argparse.Namespace) -> "Any":
    """The plot-ready drawing that ``lineart render ... --plot`` makes of ``mesh`` from parsed
    options (the attribute names of ``lineart render``'s arguments); shared by the vpype
    command."""
    from lineart.renderer import Renderer
    from lineart.cli import _camera_from_args, _curve_kwargs, _tone_options
    from lineart.plot.prepare import prepare, scaled_tone_options
    from lineart.core.units import Page

    page = Page.parse(args.page or "A4", landscape=args.landscape, margin_mm=args.margin, fit=args.fit)
    if getattr(args, "hatch", None) is not None:
        args.no_tones = True  # fills do not plot: hatching alone
    tone_opts = _tone_options(args, page)
    renderer = Renderer(mesh, up_axis=args.up_axis)
    opts = dict(crease_deg=args.crease, hidden=args.hidden, max_qi=args.max_qi, tones=tone_opts,
                lines=not args.no_lines)
    if hasattr(args, "contours"):  # the line types beyond mesh edges
        opts.update(_curve_kwargs(args))
    if args.sheet:
        from lineart.plot.sheet import sheet

        drawing = sheet(renderer, args.sheet, projection=args.projection, scale=args.scale, page=page,
                        up_axis=args.up_axis, **opts)
    else:
        cam = _camera_from_args(renderer, args)
        opts["tones"] = scaled_tone_options(tone_opts, cam, args.scale)
        drawing = renderer.render(cam, **opts)
    return prepare(drawing, page, scale=None if args.sheet else args.scale, simplify_mm=args.simplify,
                   min_length_mm=args.min_length, pen_layers=args.pen_layers, pens=args.pens,
                   optimize=not args.no_optimize, dedupe_segments=not args.no_dedupe,
                   widths_mm=args.widths, precision=args.precision)


def _click_command():
    import click
    import vpype as vp
    import vpype_cli

    class MeshCommand(click.Command):
        """Options may come before or after MESH (``vpype lineart model.stl --view iso ...``):
        vpype chains commands, where click stops at the first positional argument, so the
        options up to the next command are moved in front of MESH."""

        def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
            takes_value = {}
            for prm in self.params:
                if isinstance(prm, click.Option):
                    for o in prm.opts:
                        takes_value[o] = "optional" if prm.name == "hatch" else (not prm.is_flag)
            opts: list[str] = []
            mesh: list[str] = []
            i = 0
            while i < len(args):
                a = args[i]
                name = a.split("=", 1)[0]
                if name in takes_value:
                    kind = takes_value[name]
                    if "=" in a or kind is False:
                        opts.append(a)
                    elif kind == "optional":  # --hatch [SPEC]: a spec has '=' in it
                        nxt = args[i + 1] if i + 1 < len(args) else ""
                        if "=" in nxt or nxt == "default":
                            opts.append(f"{a}={nxt}")
                            i += 1
                        else:
                            opts.append(f"{a}=default")
                    else:
                        opts.extend(args[i:i + 2])
                        i += 1
                elif a in ("-h", "--help"):
                    opts.append(a)
                elif not mesh and not a.startswith("-"):
                    mesh.append(a)
                else:
                    break  # the next vpype command
                i += 1
            return super().parse_args(ctx, opts + mesh + args[i:])

    @click.command("lineart", cls=MeshCommand)
    @click.argument("mesh", type=click.Path(dir_okay=False))
    @click.option("--view", default="iso", help="named view: front back left right top bottom iso")
    @click.option("--ortho", is_flag=True, help="orthographic named view")
    @click.option("--camera", "camera", help="camera file (JSON, CAMERA.md)")
    @click.option("--eye", help="camera position x,y,z (world units)")
    @click.option("--target", help="point looked at x,y,z")
    @click.option("--up", help="world vector that appears up x,y,z")
    @click.option("--up-axis", help="world up axis: x y z -x -y -z")
    @click.option("--fov", type=float, help="vertical field of view, degrees")
    @click.option("--ortho-height", type=float, help="orthographic: world height of the image")
    @click.option("--size", help="image size WIDTHxHEIGHT in pixels")
    @click.option("--crease", type=float, default=60.0, help="crease angle, degrees (default 60)")
    @click.option("--hidden", is_flag=True, help="also draw hidden lines (as real dashes)")
    @click.option("--max-qi", type=int, help="with --hidden: only lines behind at most N surfaces")
    @click.option("--contours", type=click.Choice(["mesh", "smooth"]), default="mesh",
                  help="mesh silhouettes (default) or the smooth surface's contour (no zig-zags)")
    @click.option("--suggestive", is_flag=True, help="suggestive contours")
    @click.option("--terminator", is_flag=True, help="light terminator lines")
    @click.option("--smooth-angle", "smooth_deg", type=float, help="smoothing angle of the smooth curves, degrees")
    @click.option("--intersections/--no-intersections", default=True, help="lines where surfaces pass through each other")
    @click.option("--tones", type=int, help="number of tones (2 or 3) for hatching")
    @click.option("--light", help="world direction towards the light x,y,z")
    @click.option("--light-camera", help="camera-frame direction towards the light x,y,z")
    @click.option("--thresholds", help="ramp thresholds, e.g. 0.25,0.75")
    @click.option("--hatch", is_flag=False, flag_value="default", default=None,
                  help="hatch the tones; SPEC e.g. shadow=1@45x,mid=1.5@45,highlight=none (mm)")
    @click.option("--no-lines", is_flag=True, help="leave the line layers out")
    @click.option("--page", default="A4", help="A4 A3 A5 letter legal or WxHmm (default A4)")
    @click.option("--landscape", is_flag=True, help="landscape page")
    @click.option("--margin", type=float, default=10.0, help="page margin, mm (default 10)")
    @click.option("--fit", type=click.Choice(["image", "content"]), default="image")
    @click.option("--sheet", help="several views on one page, e.g. front,top,right,iso")
    @click.option("--projection", type=click.Choice(["first", "third"]), default="third")
    @click.option("--scale", help="drawing scale 1:N for orthographic views (world units = mm)")
    @click.option("--simplify", type=float, default=0.05, help="simplification tolerance, mm (0: off)")
    @click.option("--min-length", type=float, default=0.0, help="drop strokes shorter than this, mm")
    @click.option("--pen-layers", is_flag=True, help="numbered pen layers (1-silhouette ...)")
    @click.option("--pens", help="line types to pens, e.g. silhouette=1,crease=2,hatch-*=3")
    @click.option("--no-optimize", is_flag=True, help="keep the pipeline's path order")
    @click.option("--no-dedupe", is_flag=True, help="keep segments drawn by several layers")
    @click.option("--raw", is_flag=True, help="no plot preparation at all (no dedupe, simplify or order)")
    @vpype_cli.global_processor
    def lineart(document: vp.Document, mesh: str, raw: bool, **kw: Any) -> vp.Document:
        """Draw a 3D mesh as exact line art (lineart), one layer per line type.

        The geometry is plot-ready: on the page in mm, no segment drawn twice, chains
        simplified within --simplify mm, paths ordered for short pen-up travel.
        """
        from lineart.core.errors import LineartError

        ns = argparse.Namespace(
            mesh=mesh, smooth_tones=False, ramp=None, cel_colors=None, ambient=None, ambient_color=None,
            diffuse=None, no_tones=False, widths=None, precision=3, suggestive_threshold=None, **kw)
        if raw:
            ns.simplify = 0.0
            ns.no_optimize = ns.no_dedupe = True
        try:
            drawing = render_for_plot(mesh, ns)
            doc = to_document(drawing)
        except LineartError as exc:
            raise click.BadParameter(str(exc)) from None
        for lid, layer in doc.layers.items():
            document.add(layer, lid, with_metadata=True)
        if document.page_size is None:
            document.page_size = doc.page_size
        return document

    lineart.help_group = "Plugins"
    return lineart


def __getattr__(name: str) -> Any:
    # the click command is built on first access, so importing this module needs no vpype
    if name == "lineart":
        cmd = _click_command()
        globals()["lineart"] = cmd
        return cmd
    raise AttributeError(name)


__all__ = ["to_document", "layer_ids", "hpgl_string", "write_hpgl", "render_for_plot", "PX_PER_MM"]
