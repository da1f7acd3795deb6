"""Applying a line style to a drawing: :func:`styled_layers` (what the SVG writer draws: constant-
width strokes and filled outlines per layer) and :func:`for_plot` (plain polylines for a pen).

Units: ``px`` are image pixels of the drawing's camera; on a page they scale with the drawing,
while ``mm`` are paper millimetres (in pixel mode, CSS's 96 per inch). Widths that vary along
a stroke (depth, taper, outer silhouettes) are written as filled outline polygons
(:func:`lineart.style.brush.outline`); strokes of constant width stay plain stroked paths. Without a
style nothing here runs and the SVG is exactly the unstyled one.

Plot mode (:func:`for_plot`) turns a styled drawing into plain polylines only: dashes cut,
sketchy strokes as separate paths, varying widths as parallel passes of one pen or as layers
per pen width (``NAME-0.5mm``); ``--plot`` uses :func:`preset` ``("plotter")``.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

import lineart.core.polylines as polylines
import lineart.style.brush as brush
from lineart.core.errors import OptionError
from lineart.core.paths import Paths
from lineart.style.model import CSS_MM_PER_PX, FilledLayerStyle, Length, LineStyle
from lineart.style.presets import load

if TYPE_CHECKING:  # pragma: no cover
    from lineart.drawing import Drawing, Layer


@dataclass
class StyledLayer:
    """One layer drawn with a style, in image pixels: ``strokes`` constant-width paths with
    ``widths`` (n,) px each, ``dash``/``dash_offset`` px for ``stroke-dasharray`` (empty when
    dashes are geometry), ``outline`` the filled outlines of the varying-width strokes ((m,)
    shapely Polygons, see :func:`lineart.style.brush.outline`; None: none), and ``style`` (the
    filled-in :class:`~lineart.style.model.FilledLayerStyle`). For plot mode the
    varying-width strokes stay polylines: ``varying`` with per-vertex widths ``vary_width``."""

    name: str
    style: FilledLayerStyle
    strokes: Paths
    widths: np.ndarray
    dash: tuple[float, ...] = ()
    dash_offset: float = 0.0
    outline: Any = None
    varying: polylines.Lines | None = None
    vary_width: np.ndarray | None = None
    stats: dict[str, Any] = field(default_factory=dict)


def _open_attr(paths: Paths, name: str) -> np.ndarray | None:
    """The per-vertex attribute ``name`` of ``paths`` (:data:`lineart.core.paths.ATTRS`) at the
    vertices of its open form (:meth:`polylines.Lines.from_paths`), or None if it has none."""
    a = paths.attrs.get(name)
    return None if a is None else np.asarray(a)[paths.open_index()[0]]


class _Ends:
    """Which path ends touch another line of the drawing (within ``tol_px``): those are
    junctions, not free ends, and are not tapered. One spatial index over every segment of the
    drawing's line layers."""

    def __init__(self, drawing: Drawing, tol_px: float = 0.5) -> None:
        import shapely

        self.tol = tol_px
        items = [
            (layer.name, layer.paths)
            for layer in drawing.layers
            if layer.kind == "lines" and isinstance(layer.paths, Paths) and len(layer.paths)
        ]
        self.names = [n for n, _ in items]
        segs, owner_layer, owner_path = [], [], []
        for li, (_, paths) in enumerate(items):
            lines = polylines.Lines.from_paths(paths)
            k = np.flatnonzero(lines.segment_starts())
            segs.append(np.stack([lines.xy[k], lines.xy[k + 1]], axis=1))
            owner_layer.append(np.full(len(k), li))
            owner_path.append(lines.path_ids()[k])
        self.segs = np.concatenate(segs) if segs else np.zeros((0, 2, 2))
        self.layer = np.concatenate(owner_layer) if segs else np.zeros(0, dtype=np.int64)
        self.path = np.concatenate(owner_path) if segs else np.zeros(0, dtype=np.int64)
        self.tree = shapely.STRtree(shapely.linestrings(self.segs)) if len(self.segs) else None

    def attached(self, name: str, paths: Paths) -> np.ndarray:
        """(n, 2) bool: the first / last vertex of each path touches another path."""
        import shapely

        n = len(paths)
        out = np.zeros((n, 2), dtype=bool)
        if self.tree is None or n == 0:
            return out
        first = paths.vertices[paths.offsets[:-1]]
        last = paths.vertices[paths.offsets[1:] - 1]
        pts = np.concatenate([first, last])
        qi, si = self.tree.query(shapely.points(pts), predicate="dwithin", distance=self.tol)
        me = self.names.index(name) if name in self.names else -1
        path_of = np.concatenate([np.arange(n), np.arange(n)])
        other = (self.layer[si] != me) | (self.path[si] != path_of[qi])
        hit = np.zeros(2 * n, dtype=bool)
        hit[qi[other]] = True
        out[:, 0], out[:, 1] = hit[:n], hit[n:]
        return out


def _smooth_flags(lines: polylines.Lines, flag: np.ndarray, min_len: float) -> np.ndarray:
    """Per-segment flags with short runs flipped: a run of segments shorter than ``min_len``
    (along the path) between two runs of the other value on the same path takes their value
    (a probe ray that grazes a nearby surface must not notch an outline)."""
    starts = np.flatnonzero(lines.segment_starts())
    if len(starts) < 3 or min_len <= 0:
        return flag
    f = flag[starts]
    pid = lines.path_ids()[starts]
    seg = lines.segment_lengths()[starts]
    new = np.ones(len(starts), dtype=bool)
    new[1:] = (f[1:] != f[:-1]) | (pid[1:] != pid[:-1])
    run = np.cumsum(new) - 1
    length = np.bincount(run, weights=seg)
    rf = f[new]
    rp = pid[new]
    nr = len(rf)
    prev_ok = np.zeros(nr, dtype=bool)
    next_ok = np.zeros(nr, dtype=bool)
    prev_ok[1:] = (rp[1:] == rp[:-1]) & (rf[:-1] != rf[1:])
    next_ok[:-1] = (rp[:-1] == rp[1:]) & (rf[1:] != rf[:-1])
    flip = prev_ok & next_ok & (length < min_len)
    out = flag.copy()
    out[starts] = np.where(flip[run], ~f, f)
    return out


def _stepped_width(
    lines: polylines.Lines, flag: np.ndarray, width: float, outer_w: float, ramp: float
) -> tuple[polylines.Lines, np.ndarray]:
    """``lines`` with a per-vertex width: ``outer_w`` along the segments with ``flag`` (per
    vertex: the segment leaving it), ``width`` elsewhere. Where the flag changes at an inner
    vertex, the width changes over the first ``ramp`` (at most half) of the segment after it (a
    vertex is inserted there), so one path carries both widths. Returns ``(lines, width)``."""
    valid = lines.segment_starts()
    pid = lines.path_ids()
    change = np.zeros(len(lines.xy), dtype=bool)
    change[1:] = valid[1:] & (pid[1:] == pid[:-1]) & (flag[1:] != flag[:-1])
    seg_len = lines.segment_lengths()
    c = np.flatnonzero(change & (seg_len > 0))
    lines = lines.with_attrs(_o=np.arange(len(lines.xy), dtype=np.float64))
    if len(c):
        lines = polylines.insert(lines, c, np.minimum(ramp, 0.5 * seg_len[c]) / seg_len[c])
    o = lines.attrs["_o"]
    lines = polylines.Lines(lines.xy, lines.offsets, lines.closed, {k: v for k, v in lines.attrs.items() if k != "_o"})
    base = np.floor(o).astype(np.int64)  # the input segment each vertex starts (or ends)
    inserted = o != base
    w_seg = np.where(flag[base], outer_w, width)
    w_prev = np.concatenate([w_seg[:1], w_seg[:-1]])
    pid = lines.path_ids()
    prev_same = np.zeros(len(o), dtype=bool)
    prev_same[1:] = pid[1:] == pid[:-1]
    use_in = prev_same & (~lines.segment_starts() | (~inserted & change[base]))
    return lines, np.where(use_in, w_prev, w_seg)


def _depth_range(drawing: Drawing) -> tuple[float, float]:
    """The camera depths of the drawing's nearest and farthest line ("auto" near and far): over
    the ends of all its pieces when it has them, else over its line layers' vertices."""
    st = drawing.pieces
    if st is not None:
        if len(st) == 0:
            return 0.0, 1.0
        _, z = drawing.camera.project(st.world.reshape(-1, 3))
        return float(np.min(z)), float(np.max(z))
    depths = [
        layer.paths.attrs["depth"]
        for layer in drawing.layers
        if isinstance(layer.paths, Paths) and len(layer.paths.attrs.get("depth", ()))
    ]
    if not depths:
        return 0.0, 1.0
    return float(min(d.min() for d in depths)), float(max(d.max() for d in depths))


def _has_depth(drawing: Drawing) -> bool:
    """Some line layer of ``drawing`` carries per-vertex depths."""
    return any(
        layer.kind == "lines" and isinstance(layer.paths, Paths) and "depth" in layer.paths.attrs
        for layer in drawing.layers
    )


def _widths_equal(w: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per path: (constant (n,) bool, its width (n,))."""
    n = len(offsets) - 1
    pid = np.repeat(np.arange(n), np.diff(offsets))
    lo = np.full(n, np.inf)
    hi = np.full(n, -np.inf)
    np.minimum.at(lo, pid, w)
    np.maximum.at(hi, pid, w)
    const = (hi - lo) <= 1e-9 * np.maximum(hi, 1.0)
    return const, np.where(np.isfinite(hi), hi, 0.0)


def style_layer(
    drawing: Drawing,
    layer: Layer,
    ls: FilledLayerStyle,
    style: LineStyle,
    *,
    mm_per_px: float,
    plot: bool = False,
    depth_range: tuple[float, float] | None = None,
    width_override: Length | None = None,
    ends: _Ends | None = None,
) -> StyledLayer:
    """Apply the filled-in layer style ``ls`` to one polyline layer (see :class:`StyledLayer`).
    ``mm_per_px``: paper millimetres per image pixel (for ``mm`` lengths); ``plot``: dashes
    default to geometry and varying widths stay polylines."""
    px = lambda x: x.px(mm_per_px)  # noqa: E731
    width = px(width_override if width_override is not None else ls.width)
    outer_w = px(ls.outer_width) if ls.outer_width is not None else width
    lines = polylines.Lines.from_paths(layer.paths)
    attrs: dict[str, np.ndarray] = {}
    needs_depth = tuple(ls.depth_scale) != (1.0, 1.0)
    needs_outer = ls.outer_width is not None and abs(outer_w - width) > 1e-12
    cam = drawing.camera
    stats: dict[str, Any] = {}
    zv = _open_attr(layer.paths, "depth") if needs_depth else None
    outer = _open_attr(layer.paths, "outer") if needs_outer else None
    if outer is not None and outer.any():
        # the open-form segment each vertex lies on, kept exact through the insertions below
        # (interpolated between k and k + 1, its floor stays k), for the segment's outer flag
        attrs["_seg"] = np.arange(len(lines.xy), dtype=np.float64)
    else:
        outer = None
    if zv is not None and len(lines.xy):
        # perspective depth is linear in the image as 1/z: interpolate that, and split segments
        # whose ends differ in depth by more than 5% (the width is linear between vertices;
        # this keeps it within 0.1% of the exact depth-weighted width)
        attrs["z"] = 1.0 / np.maximum(zv, 1e-300) if cam.perspective else zv
        if cam.perspective and len(lines.xy) > 1:
            ratio = np.zeros(len(zv))
            ratio[:-1] = np.abs(np.log(np.maximum(zv[1:], 1e-300) / np.maximum(zv[:-1], 1e-300)))
            lines = polylines.subdivide(
                lines.with_attrs(**attrs), parts=np.ceil(ratio / math.log(1.05)).astype(np.int64)
            )
            attrs = dict(lines.attrs)
    else:
        needs_depth = False
    taper = px(ls.taper)
    if taper > 0 and len(lines.xy):
        s = lines.arclength()
        total = lines.lengths()
        pid = lines.path_ids()
        big = 1e30
        start_free = end_free = ~lines.closed
        if ls.taper_ends == "free":
            if ends is None:
                ends = _Ends(drawing)
            attached = ends.attached(layer.name, layer.paths)
            start_free, end_free = start_free & ~attached[:, 0], end_free & ~attached[:, 1]
        attrs["ds"] = np.where(start_free[pid], s, big)
        attrs["de"] = np.where(end_free[pid], total[pid] - s, big)
    lines = lines.with_attrs(**attrs)
    if taper > 0 and len(lines.xy):
        op = np.flatnonzero(~lines.closed)
        total = lines.lengths()[op]
        pos = np.concatenate([np.minimum(taper, total), np.maximum(total - taper, 0.0)])
        lines = polylines.insert_at(lines, np.concatenate([op, op]), pos)
    groups: list[tuple[polylines.Lines, float | np.ndarray]] = []
    if outer is not None and len(lines.xy):
        seg = np.floor(lines.attrs["_seg"]).astype(np.int64)
        lines = polylines.Lines(
            lines.xy, lines.offsets, lines.closed, {k: v for k, v in lines.attrs.items() if k != "_seg"}
        )
        valid = lines.segment_starts()
        flag = valid & outer[seg].astype(bool)
        flag = _smooth_flags(lines, flag, 4.0 * max(outer_w, width))
        if plot and style.plot_width == "passes" and not ls.sketch:
            # one pen path along the whole chain: its passes begin and end where the outline does
            lines, step_w = _stepped_width(lines, flag, width, outer_w, 0.5 * min(width, outer_w))
            groups = [(lines, step_w)]
            stats["outer_paths"] = int(len(np.unique(lines.path_ids()[step_w == outer_w])))
        else:
            groups = [(polylines.cut(lines, flag), outer_w), (polylines.cut(lines, valid & ~flag), width)]
            stats["outer_paths"] = len(groups[0][0])
    if not groups:
        groups = [(lines, width)]
    if ls.sketch:
        seq = np.random.SeedSequence([int(style.seed), zlib.crc32(layer.name.encode("utf-8"))])
        seeds = seq.spawn(len(groups))
        groups = [
            (
                brush.sketch(
                    g,
                    strokes=int(ls.sketch),
                    amplitude=px(ls.sketch_amplitude),
                    overshoot=px(ls.sketch_overshoot),
                    wavelength=px(ls.sketch_wavelength),
                    seed=sd,
                    extrapolate=("ds", "de"),
                ),
                w,
            )
            for (g, w), sd in zip(groups, seeds)
        ]
    near = far = 0.0  # camera depths (world units) of the factors depth_scale, with needs_depth
    if needs_depth:
        dn = df = 0.0
        if isinstance(ls.depth_near, str) or isinstance(ls.depth_far, str):  # "auto"
            dn, df = depth_range if depth_range is not None else _depth_range(drawing)
        near = dn if isinstance(ls.depth_near, str) else ls.depth_near
        far = df if isinstance(ls.depth_far, str) else ls.depth_far
    end_w = px(ls.taper_width)
    pieces = []
    for g, base in groups:
        w = np.broadcast_to(np.asarray(base, dtype=np.float64), (len(g.xy),)).copy()
        if needs_depth:
            z = g.attrs["z"]
            z = 1.0 / np.maximum(z, 1e-300) if cam.perspective else z
            t = np.clip((z - near) / (far - near), 0.0, 1.0) if far != near else np.zeros(len(z))
            s0, s1 = ls.depth_scale
            w = w * (s0 + (s1 - s0) * t)
        if taper > 0:
            f = np.clip(np.minimum(g.attrs["ds"], g.attrs["de"]) / taper, 0.0, 1.0)
            w = end_w + (w - end_w) * f
        pieces.append(g.with_attrs(w=w))
    lines = polylines.Lines.concatenate(pieces) if len(pieces) > 1 else pieces[0]
    w = lines.attrs.get("w", np.zeros(len(lines.xy)))
    const, cw = _widths_equal(w, lines.offsets)
    dash = tuple(px(x) for x in ls.dash)
    dash_off = px(ls.dash_offset)
    geometry_dash = bool(dash) and (style.dash_geometry if style.dash_geometry is not None else plot)
    if dash and (geometry_dash or not const.all()):
        lines = polylines.dash(lines, dash, dash_off)
        w = lines.attrs["w"]
        const, cw = _widths_equal(w, lines.offsets)
        dash = ()
    plain = lines.take_paths(const)
    vary = lines.take_paths(~const)
    out = StyledLayer(layer.name, ls, plain.to_paths(), cw[const], dash=dash, dash_offset=dash_off, stats=stats)
    if len(vary):
        if plot:
            out.varying, out.vary_width = vary, vary.attrs["w"]
        else:
            out.outline = brush.outline(
                vary,
                vary.attrs["w"],
                cap=ls.cap,
                join=ls.join,
                miter_limit=float(ls.miter_limit),
                tol=px(style.tolerance),
            )
    stats.update(paths=len(plain), outline_paths=len(vary))
    return out


def styled_layers(
    drawing: Drawing,
    style: Any,
    *,
    mm_per_px: float | None = None,
    mm: bool = False,
    plot: bool = False,
    widths: dict[str, float] | None = None,
) -> dict[str, StyledLayer]:
    """Every polyline layer the style applies to, styled (see :func:`style_layer`), by name.
    ``mm``: page mode (lengths of ``widths`` and the built-in defaults are then mm);
    ``mm_per_px`` defaults to CSS's 96 px per inch; ``widths``: per-layer width overrides in
    the document unit (``--stroke-width``)."""
    st = load(style)
    if mm_per_px is None:
        mm_per_px = CSS_MM_PER_PX
    if not (mm_per_px > 0 and math.isfinite(mm_per_px)):
        raise OptionError(f"millimetres per pixel must be positive, got {mm_per_px}")
    out: dict[str, StyledLayer] = {}
    depth_range = None
    ends = None
    for layer in drawing.layers:
        if layer.kind not in ("lines", "hatch") or not isinstance(layer.paths, Paths) or len(layer.paths) == 0:
            continue
        ls = st.layer_style(layer.name, layer.kind, mm)
        if ls is None:
            continue
        if tuple(ls.depth_scale) != (1.0, 1.0) and not _has_depth(drawing):
            raise OptionError(
                "depth-weighted widths need the depths of the drawing's lines: draw it with lineart.render()"
            )
        if depth_range is None and tuple(ls.depth_scale) != (1.0, 1.0):
            depth_range = _depth_range(drawing)
        override = None
        if widths and layer.name in widths:
            override = Length(float(widths[layer.name]), "mm" if mm else "px")
        if ends is None and ls.taper.value > 0 and ls.taper_ends == "free":
            ends = _Ends(drawing)
        out[layer.name] = style_layer(
            drawing,
            layer,
            ls,
            st,
            mm_per_px=mm_per_px,
            plot=plot,
            depth_range=depth_range,
            width_override=override,
            ends=ends,
        )
    return out


# ------------------------------------------------------------------------------ SVG


# ------------------------------------------------------------------------------ plot mode


#: Per-vertex attribute of the centre lines :func:`for_plot` returns with ``centre_lines``: the
#: stroke's full width there, mm (:func:`expand_passes` fills it with passes).
WIDTH_ATTR = "width_mm"


def for_plot(
    drawing: Drawing,
    style: Any = None,
    *,
    mm_per_px: float,
    widths_mm: dict[str, float] | None = None,
    centre_lines: bool = False,
) -> Drawing:
    """The drawing with the style applied as plain polylines for a pen plotter, still in image
    pixels (lay it out with :func:`lineart.plot.prepare` afterwards): dashes are cut into real
    pieces (unless the style sets ``dash_geometry = false``), sketchy strokes are separate
    paths, and strokes wider than one pen become parallel ``passes`` of ``pen_width`` in the
    same layer (each stroke one path through its passes, :func:`lineart.style.brush.serpentine`;
    the layer style's ``passes`` is the most passes side by side), or (``plot_width = "bands"``)
    layers ``NAME-<pen>mm`` per pen of ``pens``,
    the nearest pen to the local width. Layer styles carry ``width_mm`` (the pen) and
    ``width_px``. ``style`` defaults to the ``plotter`` preset; ``mm_per_px``: the page scale.
    ``centre_lines``: layers drawn with passes keep their strokes' centre lines, one path a
    stroke, with the stroke's width per vertex (:data:`WIDTH_ATTR`, mm) for
    :func:`expand_passes` to fill in later (the plot preparation cuts and joins the centre lines
    first, so that a stroke and its passes stay one path).
    Counts go to ``stats["style"]``: passes per layer and in all, or paths per band."""
    from lineart.drawing import Drawing

    st = load(style if style is not None else "plotter")
    styled = styled_layers(drawing, st, mm_per_px=mm_per_px, mm=True, plot=True, widths=widths_mm)
    pen = st.pen_width.px(mm_per_px)
    spacing = st.pass_spacing.px(mm_per_px) if st.pass_spacing is not None else pen
    pens = sorted({p.px(mm_per_px) for p in st.pens})
    layers: list[Layer] = []
    info: dict[str, Any] = {"name": st.name, "plot_width": st.plot_width, "layers": {}}
    total_passes = 0
    for layer in drawing.layers:
        sl = styled.get(layer.name)
        if sl is None:
            layers.append(layer)
            continue
        ls = sl.style
        base: dict[str, str | float | tuple[float, ...]] = {"stroke": ls.color, "linecap": ls.cap, "linejoin": ls.join}
        if ls.opacity is not None and ls.opacity < 1.0:
            base["opacity"] = float(ls.opacity)
        if sl.dash:  # dashes left to the plot stage / the SVG (dash_geometry = false)
            base["dash_mm"] = tuple(x * mm_per_px for x in sl.dash)
            base["dash_px"] = tuple(sl.dash)
        plain = polylines.Lines.from_paths(sl.strokes)
        pid = plain.path_ids()
        w_plain = sl.widths[pid] if len(pid) else np.zeros(0)
        allv = polylines.Lines.concatenate(
            [plain.with_attrs(w=w_plain)] + ([sl.varying] if sl.varying is not None else [])
        )
        if len(allv) == 0:
            continue
        w = allv.attrs["w"]
        if st.plot_width == "bands":
            counts = {}
            for p, part in zip(pens, brush.bands(allv, w, pens)):
                if len(part):
                    name = f"{layer.name}-{p * mm_per_px:g}mm"
                    layers.append(_pen_layer(name, part, p, base, mm_per_px, layer.kind))
                    counts[name] = len(part)
            info["layers"][layer.name] = {"bands": counts}
        else:
            # each stroke with its passes is one pen-down path (brush.serpentine)
            res, n_pass, parallel = brush.serpentine(
                allv, w, pen, spacing, dead_band=_DEAD_BAND * spacing, end_inset=_END_INSET * pen
            )
            keep: tuple[str, ...] = ()
            if centre_lines and parallel > 1:
                res, keep = allv.with_attrs(**{WIDTH_ATTR: w * mm_per_px}), (WIDTH_ATTR,)
            layers.append(
                _pen_layer(
                    layer.name,
                    res,
                    pen,
                    dict(base, passes=parallel, pass_spacing_mm=float(spacing * mm_per_px)),
                    mm_per_px,
                    layer.kind,
                    keep,
                )
            )
            total_passes += n_pass
            info["layers"][layer.name] = {"paths": len(allv), "extra_passes": n_pass, "max_parallel": parallel}
    if st.plot_width == "passes":
        info["extra_passes"] = total_passes
    stats = dict(drawing.stats)
    stats["style"] = info
    settings = dict(drawing.settings)
    settings["style"] = st.name
    out = Drawing(
        camera=drawing.camera,
        layers=layers,
        settings=settings,
        stats=stats,
        warnings=list(drawing.warnings),
        page=drawing.page,
    )
    out.pieces = drawing.pieces
    return out


def _pen_layer(
    name: str,
    lines: polylines.Lines,
    pen_px: float,
    style: dict[str, Any],
    mm_per_px: float,
    kind: str,
    attrs: tuple[str, ...] = (),
) -> Layer:
    """A plot layer drawn with one pen ``pen_px`` wide (its style carries both widths)."""
    from lineart.drawing import Layer

    stl = dict(style, width_px=float(pen_px), width_mm=float(pen_px * mm_per_px))
    return Layer(name, lines.to_paths(attrs), kind=kind, style=stl)


#: A pair of passes is added only where it widens the line by more than this share of a
#: spacing: a 0.35 mm line stays one pass of a 0.3 mm pen.
_DEAD_BAND = 0.25
#: Side passes stop this many pen widths short of a stroke's open ends: their round caps end
#: about where the stroke does, and the pen's move across them stays off a line the stroke
#: ends on (a T-junction) instead of drawing along it.
_END_INSET = 0.6


def pass_reach(paths: Paths, style: dict[str, Any]) -> np.ndarray | None:
    """How far (mm, per vertex) the passes :func:`expand_passes` draws around the centre lines
    ``paths`` of a layer with ``style`` reach beyond the centre line on either side (0 where the
    stroke is one pass); None when the layer has no widths (:data:`WIDTH_ATTR`)."""
    w = paths.attrs.get(WIDTH_ATTR)
    if w is None:
        return None
    pen = float(style["width_mm"])
    h = np.maximum((np.asarray(w) - pen) / 2.0, 0.0)
    return np.where(h > _DEAD_BAND * float(style.get("pass_spacing_mm") or pen), h, 0.0)


def expand_passes(paths: Paths, style: dict[str, Any], end_inset_mm: np.ndarray | None = None) -> Paths:
    """The centre lines ``paths`` (mm, with :data:`WIDTH_ATTR`) of a layer with ``style`` (its
    ``width_mm``: the pen; ``pass_spacing_mm``) drawn with their passes, one path a stroke
    (:func:`lineart.style.brush.serpentine`), without attributes; unchanged without widths.
    ``end_inset_mm`` (n, 2): how much further than usual the side passes stop short of each
    path's first and last end (an end inside another stroke's ink)."""
    w = paths.attrs.get(WIDTH_ATTR)
    if w is None or len(paths) == 0:
        return paths
    pen = float(style["width_mm"])
    spacing = float(style.get("pass_spacing_mm") or pen)
    lines = polylines.Lines.from_paths(paths, {"w": w})
    inset = _END_INSET * pen + (0.0 if end_inset_mm is None else np.asarray(end_inset_mm, dtype=np.float64))
    res, _, _ = brush.serpentine(lines, lines.attrs["w"], pen, spacing, dead_band=_DEAD_BAND * spacing, end_inset=inset)
    return res.to_paths()


#: ``load`` is here too: the writers take any style spec (:func:`lineart.style.presets.load`).
__all__ = [
    "StyledLayer",
    "style_layer",
    "styled_layers",
    "for_plot",
    "expand_passes",
    "pass_reach",
    "WIDTH_ATTR",
    "load",
]
