"""Plot-ready drawings for pen plotters (AxiDraw, HP7475A, ...).

:func:`prepare` turns a :class:`~lineart.drawing.Drawing` into one laid out on a page in
millimetres (:func:`lineart.plot.layout.on_page`), in which

* every path is one open or closed polyline (no fills: ``regions`` layers are left out);
* no segment is drawn twice, also across layers: layers are taken in draw order and a segment
  already drawn (in either direction, endpoints equal at the output precision) is dropped from
  every later path (:func:`lineart.core.pathops.dedupe`);
* chains are simplified within a tolerance in mm by Douglas-Peucker, keeping the two ends of
  every chain and its sharp corners (:func:`lineart.core.pathops.simplify`); strokes shorter
  than a threshold can be dropped; dashed layers become real dashes
  (:func:`lineart.core.pathops.dash`);
* within each layer the paths are ordered, reversed and (closed loops) rotated to keep pen-up
  travel short (:func:`lineart.plot.order.order_paths`); paths that end where the next begins
  are merged;
* layers can become numbered pens (``1-silhouette``), with a user mapping of line types and
  hatch tones to pens (:func:`assign_pens`); every layer stays a top-level SVG group, so each
  pen is one vpype layer.

Works on every layer whose paths are polylines (:class:`~lineart.core.paths.Paths`): line
layers, ``hidden`` and ``hatch-*`` layers alike. :func:`travel` reports pen-down length, pen-up
length and path count per layer (vpype's definitions: pen-up is the travel between consecutive
paths of a layer).
"""

from __future__ import annotations

import fnmatch
import math
import re
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

import lineart.core.polylines as polylines
from lineart.core.errors import OptionError
from lineart.core.overlap import cut_coincident, end_reach, join_fragments
from lineart.core.pathops import DEFAULT_CORNER_DEG, dash, dedupe, drop_short, merge_touching, pen_up_length, simplify
from lineart.core.paths import Paths
from lineart.plot.layout import on_page, page_for, page_transform, parse_scale
from lineart.plot.order import order_paths
from lineart.style.apply import WIDTH_ATTR, expand_passes, pass_reach

if TYPE_CHECKING:
    from lineart.core.units import Page
    from lineart.drawing import Drawing

#: Default simplification tolerance, mm (well under a 0.25 mm pen).
DEFAULT_SIMPLIFY_MM = 0.05
#: Strokes shorter than this (mm) are joined to a neighbour or dropped (one pen dab each).
DEFAULT_MIN_STROKE_MM = 0.5
#: The pen width assumed for layers whose style names none, mm.
PEN_MM = 0.3


def _round(paths: Paths, precision: int) -> Paths:
    return Paths(np.round(paths.vertices, precision) + 0.0, paths.offsets, paths.closed, paths.attrs)


def _squeeze(paths: Paths) -> Paths:
    """Without vertices equal to the one before them in their path (zero-length segments would
    split the path in :func:`dedupe`); paths keep at least one vertex."""
    v, off = paths.vertices, paths.offsets
    if len(v) < 2:
        return paths
    pid = np.repeat(np.arange(len(paths)), np.diff(off))
    rep = np.zeros(len(v), dtype=bool)
    rep[1:] = (pid[1:] == pid[:-1]) & np.all(v[1:] == v[:-1], axis=1)
    if not rep.any():
        return paths
    counts = np.bincount(pid[~rep], minlength=len(paths))
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return paths.gather(np.flatnonzero(~rep), offsets, paths.closed & (counts >= 3))


# --------------------------------------------------------------------------- pages and pens


def parse_pens(spec: str | dict[str, int] | None) -> dict[str, int]:
    """``silhouette=1,border=1,crease=2,hatch-*=3`` (layer names or fnmatch patterns) -> dict."""
    if spec is None:
        return {}
    items: list[tuple[str, int | str]]
    if isinstance(spec, dict):
        items = list(spec.items())
    else:
        items = []
        for item in str(spec).split(","):
            if not item.strip():
                continue
            if "=" not in item:
                raise OptionError(f"pen mapping must be LAYER=PEN[,LAYER=PEN...], got {item!r}")
            layer, pen_text = item.split("=", 1)
            items.append((layer.strip(), pen_text.strip()))
    out: dict[str, int] = {}
    for k, v in items:
        try:
            pen = int(v)
        except (TypeError, ValueError):
            raise OptionError(f"pen of {k!r} must be a whole number, got {v!r}") from None
        if not 1 <= pen <= 999:
            raise OptionError(f"pen of {k!r} must be between 1 and 999, got {pen}")
        if not k:
            raise OptionError("pen mapping has an empty layer name")
        out[k] = pen
    return out


def assign_pens(names: list[str], pens: dict[str, int] | None = None) -> list[int]:
    """Pen number per layer name: the first matching entry of ``pens`` (exact name, then
    fnmatch pattern, in the mapping's order), else the next pen not used by the mapping."""
    pens = pens or {}
    out: list[int | None] = []
    for name in names:
        pen = pens.get(name)
        if pen is None:
            for pat, p in pens.items():
                if fnmatch.fnmatchcase(name, pat):
                    pen = p
                    break
        out.append(pen)
    taken = {p for p in out if p is not None}
    nxt = 1
    result = []
    for pen in out:
        if pen is None:
            while nxt in taken:
                nxt += 1
            pen = nxt
            taken.add(pen)
        result.append(pen)
    return result


# --------------------------------------------------------------------------- the whole thing


def prepare(
    drawing: Drawing,
    page: Page | str | None = "A4",
    *,
    landscape: bool = False,
    margin_mm: float = 10.0,
    fit: str = "image",
    scale: str | float | None = None,
    simplify_mm: float = DEFAULT_SIMPLIFY_MM,
    corner_deg: float = DEFAULT_CORNER_DEG,
    min_length_mm: float = 0.0,
    dedupe_segments: bool = True,
    optimize: bool = True,
    merge: bool = True,
    dashes: bool = True,
    pen_layers: bool = False,
    pens: str | dict[str, int] | None = None,
    widths_mm: dict[str, float] | None = None,
    start_mm: tuple[float, float] = (0.0, 0.0),
    precision: int = 3,
    style: Any = None,
    min_stroke_mm: float = DEFAULT_MIN_STROKE_MM,
    coincide_mm: float | None = None,
) -> Drawing:
    """A plot-ready copy of ``drawing``, laid out on ``page`` in millimetres (see the module
    docstring for what that means).

    ``simplify_mm``: Douglas-Peucker tolerance (0: off); ``corner_deg``: turns at least this
    sharp are kept; ``min_length_mm``: drop strokes shorter than this; ``dedupe_segments``,
    ``optimize`` (path order), ``merge`` (join touching consecutive paths), ``dashes`` (dashed
    layers become real dashes); ``pen_layers``: name layers ``<pen>-<name>`` (on by itself when
    ``pens`` is given; layers sharing a pen become one layer, in pen order); ``widths_mm``:
    stroke width per line type, layer or pen number (as a string); ``start_mm``: where the pen
    waits before each layer (the plotter's home, top-left); ``precision``: decimals of mm, also
    the grid on which segments count as equal. ``style``: the line style applied for the pen
    (:func:`lineart.style.apply.for_plot`: dashes cut into pieces, wide strokes as passes or pen
    bands), e.g. the ``plotter`` preset that ``lineart render --plot`` uses; ``None`` (default)
    plots the layers with their own styles.
    ``coincide_mm``: with ``dedupe_segments``, parts of a line within this distance of an
    earlier line running alike are cut (:func:`lineart.core.overlap.cut_coincident`; default
    None: half of each layer's pen width, ``width_mm``, else of 0.3 mm); ``min_stroke_mm``:
    strokes shorter than this join a stroke of their layer whose end they touch (within the
    coincidence distance); those left that touch another stroke of any layer (stubs at a
    T-junction) or, touching no line, are no longer than the pen's width are dropped
    (:func:`lineart.core.overlap.join_fragments`; 0: off). Strokes the style draws with
    parallel passes are prepared as their centre lines (with their width per vertex: a cut
    reaches as far as their passes do) and get their passes last, one path a stroke
    (:func:`lineart.style.apply.expand_passes`).
    Statistics go to ``stats["plot"]``.
    """
    from lineart.drawing import Drawing, Layer

    for name, val in (
        ("simplify", simplify_mm),
        ("min-length", min_length_mm),
        ("min-stroke", min_stroke_mm),
        ("coincide", 0.0 if coincide_mm is None else coincide_mm),
    ):
        if not (val >= 0 and math.isfinite(val)):
            raise OptionError(f"{name} must be 0 or more mm, got {val}")
    if not 0 < corner_deg <= 180:
        raise OptionError(f"corner angle must be between 0 and 180 degrees, got {corner_deg}")
    if not 0 <= int(precision) <= 6:
        raise OptionError(f"precision must be 0 to 6 decimals of mm, got {precision}")
    pen_map = parse_pens(pens)
    if style is not None and getattr(drawing, "page", None) is None:
        from lineart.style.apply import for_plot

        mm_per_px = page_transform(drawing, page_for(page, landscape, margin_mm, fit), parse_scale(scale))[0]
        drawing = for_plot(drawing, style, mm_per_px=mm_per_px, widths_mm=widths_mm, centre_lines=True)
    placed = on_page(drawing, page, landscape=landscape, margin_mm=margin_mm, fit=fit, scale=scale)
    layers = [layer for layer in placed.layers if len(layer.paths)]
    # wide strokes are prepared as their centre lines, one path a stroke with its width per
    # vertex, and drawn with their passes at the end (so a stroke and its passes stay one path)
    wide = [WIDTH_ATTR in layer.paths.attrs for layer in layers]
    items = [_bare(layer.paths, w) for layer, w in zip(layers, wide)]
    before = {layer.name: _layer_travel(expand_passes(p, layer.style)) for layer, p in zip(layers, items)}
    items = [_round(p, precision) for p in items]
    removed = 0
    if dedupe_segments:
        items, removed = dedupe(items, precision)
    n_vertices_in = int(sum(len(p.vertices) for p in items))
    items = [
        _round(simplify(p, simplify_mm, corner_deg, {WIDTH_ATTR: 0.1 * _pen(layer)} if w else None), precision)
        for p, layer, w in zip(items, layers, wide)
    ]
    if dedupe_segments:
        items, r2 = dedupe(items, precision)
        removed += r2
    n_short = 0
    if min_length_mm > 0:
        kept = [drop_short(p, min_length_mm) for p in items]
        n_short = sum(len(a) - len(b) for a, b in zip(items, kept))
        items = kept
    if dashes:
        for i, layer in enumerate(layers):
            pattern = layer.style.get("dash_mm")
            if pattern and len(pattern) >= 2:
                if wide[i]:
                    lines = polylines.Lines.from_paths(items[i], dict(items[i].attrs))
                    cut = polylines.dash(lines, (float(pattern[0]), float(pattern[1])))
                    items[i] = _round(cut.to_paths((WIDTH_ATTR,)), precision)
                else:
                    items[i] = _round(dash(items[i], float(pattern[0]), float(pattern[1])), precision)
                layers[i] = replace(layer, style={**layer.style, "dash_mm": None, "dash_px": None})  # drawn as dashes
        if dedupe_segments:
            items, r3 = dedupe(items, precision)
            removed += r3
    tols = [float(coincide_mm) if coincide_mm is not None else 0.5 * _pen(layer) for layer in layers]
    overlap_mm = 0.0
    if dedupe_segments and max(tols, default=0.0) > 0:
        # wide strokes are still their centre lines here: their own parts are checked too
        own = [w or int(layer.style.get("passes") or 1) <= 1 for layer, w in zip(layers, wide)]
        reach = [pass_reach(p, layer.style) for p, layer in zip(items, layers)]
        items, overlap_mm, _ = cut_coincident(items, tols, own=own, min_piece=min(tols), extent=reach)
    n_joined = n_dropped = 0
    rounds = 3 if min_stroke_mm > 0 else 0
    for rnd in range(rounds):
        last = rnd == rounds - 1  # the last round only drops what is left (no join, no new gap)
        reach = [pass_reach(p, layer.style) for p, layer in zip(items, layers)]
        zeros = [np.zeros(len(p.vertices)) if r is None else r for p, r in zip(items, reach)]
        joined = 0
        for i in range(len(items)):
            items[i], nj, nd = join_fragments(
                items[i],
                min_stroke_mm,
                0.0 if last else max(2.0 * tols[i], 10.0**-precision),
                touch=max(tols[i], 10.0**-precision),
                drop_below=min(min_stroke_mm, 2.0 * tols[i]),
                others=Paths.concatenate([_bare(p, False) for j, p in enumerate(items) if j != i]),
                reach=np.concatenate([zeros[j] for j, p in enumerate(items) if j != i and len(p)] or [np.zeros(0)]),
            )
            joined += nj
            n_dropped += nd
        n_joined += joined
        if last or not (joined and dedupe_segments and max(tols, default=0.0) > 0):
            break
        # a join draws the gap between the two ends: where that runs along another line, it is
        # cut again (and the pieces left are joined or dropped in the next round)
        reach = [pass_reach(p, layer.style) for p, layer in zip(items, layers)]
        items, again, _ = cut_coincident(items, tols, own=own, min_piece=min(tols), extent=reach)
        overlap_mm += again
        if again == 0:
            break
    if dedupe_segments and (overlap_mm > 0 or n_joined):  # cut points and joins on the output grid
        items, r4 = dedupe([_squeeze(_round(p, precision)) for p in items], precision)
        removed += r4
    if any(wide):
        # side passes stop short of the ink of a stroke their end lies on (a T-junction)
        reach = [pass_reach(p, layer.style) for p, layer in zip(items, layers)]
        deep = end_reach(
            items, [np.zeros(len(p.vertices)) if r is None else r for p, r in zip(items, reach)], max(tols, default=0.0)
        )
        for i, layer in enumerate(layers):
            if wide[i]:
                items[i] = _squeeze(_round(expand_passes(items[i], layer.style, deep[i]), precision))
    names = [layer.name for layer in layers]
    use_pens = pen_layers or bool(pen_map)
    pen_of = assign_pens(names, pen_map) if use_pens else list(range(1, len(names) + 1))
    # one output layer per pen (layers sharing a pen join, in draw order), in pen order
    groups: dict[int, list[int]] = {}
    for i, pen in enumerate(pen_of):
        groups.setdefault(pen, []).append(i)
    out_layers: list[Layer] = []
    per_layer: dict[str, Any] = {}
    start = np.asarray(start_mm, dtype=np.float64)
    for pen in sorted(groups):
        idx = groups[pen]
        paths = Paths.concatenate([items[i] for i in idx])
        unordered = pen_up_length(paths)
        if optimize:
            paths = order_paths(paths, start)
        if merge:
            paths = merge_touching(paths)
        if len(paths) == 0:
            continue
        first = layers[idx[0]]
        label = "+".join(names[i] for i in idx)
        name = f"{pen}-{label}" if use_pens else label
        style = dict(first.style)
        if widths_mm:
            for key in [names[i] for i in idx] + [name, str(pen)]:
                if key in widths_mm:
                    style["width_mm"] = float(widths_mm[key])
        kind = "hatch" if all(layers[i].kind == "hatch" for i in idx) else "lines"
        out_layers.append(Layer(name, paths, kind=kind, style=style))
        t = _layer_travel(paths)
        t.update(
            pen=pen,
            sources=[names[i] for i in idx],
            pen_up_input_mm=float(sum(before[names[i]]["pen_up_mm"] for i in idx)),
            pen_up_unordered_mm=unordered,
        )
        per_layer[name] = t
    if not use_pens and any(re.search(r"\d", layer.name) for layer in out_layers):
        placed.warnings.append(
            "layer names with digits are renumbered by vpype and AxiDraw; use pen layers (--pen-layers) to number them"
        )
    settings = dict(placed.settings)
    settings["plot"] = {
        "simplify_mm": float(simplify_mm),
        "corner_deg": float(corner_deg),
        "min_length_mm": float(min_length_mm),
        "dedupe": bool(dedupe_segments),
        "optimize": bool(optimize),
        "merge": bool(merge),
        "dashes": bool(dashes),
        "pen_layers": bool(use_pens),
        "pens": {k: int(v) for k, v in pen_map.items()},
        "precision": int(precision),
        "min_stroke_mm": float(min_stroke_mm),
        "coincide_mm": None if coincide_mm is None else float(coincide_mm),
    }
    stats = dict(placed.stats)
    stats["plot"] = {
        "units": "mm",
        "layers": per_layer,
        "total": _totals(per_layer),
        "duplicate_segments_removed": int(removed),
        "coincident_mm_removed": float(overlap_mm),
        "fragments_joined": int(n_joined),
        "fragments_dropped": int(n_dropped),
        "short_paths_dropped": int(n_short),
        "vertices_before_simplify": n_vertices_in,
        "vertices": int(sum(len(layer.paths.vertices) for layer in out_layers)),
    }
    return Drawing(
        camera=placed.camera,
        layers=out_layers,
        settings=settings,
        stats=stats,
        warnings=list(placed.warnings),
        page=placed.page,
    )


def _pen(layer: Any) -> float:
    """The pen width of a layer, mm (its style's ``width_mm``, else :data:`PEN_MM`)."""
    return float(layer.style.get("width_mm") or PEN_MM)


def _bare(paths: Paths, wide: bool) -> Paths:
    """``paths`` with no attributes but the stroke width of wide strokes."""
    keep = {WIDTH_ATTR: paths.attrs[WIDTH_ATTR]} if wide else {}
    return Paths(paths.vertices, paths.offsets, paths.closed, keep)


def _layer_travel(paths: Paths) -> dict[str, Any]:
    return {"paths": len(paths), "pen_down_mm": float(paths.length()), "pen_up_mm": pen_up_length(paths)}


def _totals(per_layer: dict[str, dict[str, Any]]) -> dict[str, Any]:
    keys = ("paths", "pen_down_mm", "pen_up_mm", "pen_up_input_mm", "pen_up_unordered_mm")
    out: dict[str, Any] = {}
    for k in keys:
        vals = [v[k] for v in per_layer.values() if k in v]
        if vals:
            out[k] = sum(vals)
    return out


def travel(drawing: Drawing) -> dict[str, Any]:
    """Pen-down length, pen-up length and path count per polyline layer, in the drawing's unit
    (mm on a page, else px): ``{"units", "layers": {name: {...}}, "total": {...}}``. Pen-up is
    the travel between consecutive paths of a layer, as vpype counts it."""
    unit = "mm" if getattr(drawing, "page", None) is not None else "px"
    per = {}
    for layer in drawing.layers:
        if isinstance(layer.paths, Paths) and len(layer.paths):
            per[layer.name] = {
                "paths": len(layer.paths),
                f"pen_down_{unit}": float(layer.paths.length()),
                f"pen_up_{unit}": pen_up_length(layer.paths),
            }
    total: dict[str, Any] = {}
    for k in ("paths", f"pen_down_{unit}", f"pen_up_{unit}"):
        total[k] = sum(v[k] for v in per.values())
    return {"units": unit, "layers": per, "total": total}


__all__ = ["prepare", "travel", "assign_pens", "parse_pens", "DEFAULT_SIMPLIFY_MM"]
