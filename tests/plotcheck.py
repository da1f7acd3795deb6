"""Measures of plot output (a prepared drawing, layers in mm), independent of the preparation code.

* :func:`fragments`: paths shorter than a limit in mm (default 0.5 mm) or than a share of the
  page width;
* :func:`double_ink`: where the pen draws over ink already on the page. Every segment is sampled
  every ``step`` mm (0.05 mm); a sample is double-inked when it lies within the pen's half-width
  of a segment of another path (any layer) or of another part of its own path, the two segments
  running alike (at most ``angle_deg`` apart, as lines) and the sample's foot falling inside that
  segment (lines that cross or meet at a corner are not double ink). Flagged samples form runs
  along their path; runs longer than ``min_run_mm`` (default: the pen's width) count as
  overlapping length. In layers whose style records pen passes (``passes`` > 1), a path's own
  parts are not checked against each other: they are the passes that fill one wide stroke;
* :func:`pen_downs`, :func:`pen_up`: path count and pen-up travel (vpype's measure);
* :func:`plot_precision_recall`: the visible line layers of a plot, mapped back to the image's
  pixels, against the per-pixel oracle (tests/oracle.py).
"""

from __future__ import annotations

from typing import Any

import numpy as np

PEN_MM = 0.3


def _layers(drawing: Any) -> list[Any]:
    return [layer for layer in drawing.layers if layer.kind in ("lines", "hatch") and len(layer.paths)]


def _open(paths: Any) -> tuple[np.ndarray, np.ndarray]:
    """Open-form vertices (closed paths repeat their first vertex) and offsets."""
    parts = paths.as_list(close=True)
    counts = np.array([len(p) for p in parts], dtype=np.int64)
    off = np.concatenate([[0], np.cumsum(counts)])
    v = np.concatenate(parts) if parts else np.zeros((0, 2))
    return v, off


def path_lengths(paths: Any) -> np.ndarray:
    v, off = _open(paths)
    seg = np.linalg.norm(np.diff(v, axis=0), axis=1) if len(v) > 1 else np.zeros(0)
    pid = np.repeat(np.arange(len(off) - 1), np.diff(off))
    valid = pid[:-1] == pid[1:] if len(v) > 1 else np.zeros(0, bool)
    return np.bincount(pid[:-1][valid], weights=seg[valid], minlength=len(off) - 1)


def fragments(drawing: Any, limit_mm: float | None = 0.5, page_share: float | None = None) -> dict[str, Any]:
    """Paths shorter than ``limit_mm`` (or, with ``page_share``, than that share of the page
    width): ``{"paths", "fragments", "share", "limit_mm"}``."""
    limit = float(limit_mm) if page_share is None else float(page_share) * float(drawing.page.width_mm)
    lengths = np.concatenate([path_lengths(layer.paths) for layer in _layers(drawing)] or [np.zeros(0)])
    n = len(lengths)
    short = int((lengths < limit).sum())
    return {"paths": n, "fragments": short, "share": short / n if n else 0.0, "limit_mm": limit}


def pen_downs(drawing: Any) -> int:
    return int(sum(len(layer.paths) for layer in _layers(drawing)))


def pen_up(drawing: Any) -> float:
    """Pen-up travel within layers (between consecutive paths), mm."""
    total = 0.0
    for layer in _layers(drawing):
        parts = layer.paths.as_list(close=True)
        if len(parts) > 1:
            ends = np.array([p[-1] for p in parts[:-1]])
            starts = np.array([p[0] for p in parts[1:]])
            total += float(np.linalg.norm(starts - ends, axis=1).sum())
    return total


def double_ink(
    drawing: Any,
    step: float = 0.05,
    half_width: float | None = None,
    angle_deg: float = 15.0,
    min_run_mm: float | None = None,
) -> dict[str, Any]:
    """Double-inked length in mm (see the module docstring): ``{"length_mm", "runs",
    "flagged_mm" (all flagged samples, runs of any length), "samples"}``. ``half_width``:
    default half of each layer's ``width_mm`` (the smaller of the two layers' pens)."""
    segs, hw, owner, layer_of, passes = [], [], [], [], []
    pid_base = 0
    for li, layer in enumerate(_layers(drawing)):
        v, off = _open(layer.paths)
        pid = np.repeat(np.arange(len(off) - 1), np.diff(off))
        ok = np.flatnonzero(pid[:-1] == pid[1:])
        a, b = v[ok], v[ok + 1]
        nz = np.linalg.norm(b - a, axis=1) > 0
        ok, a, b = ok[nz], a[nz], b[nz]
        segs.append(np.stack([a, b], axis=1))
        w = float(layer.style.get("width_mm") or PEN_MM)
        hw.append(np.full(len(ok), w / 2.0 if half_width is None else float(half_width)))
        owner.append(pid[ok] + pid_base)
        layer_of.append(np.full(len(ok), li))
        passes.append(np.full(len(ok), int(layer.style.get("passes") or 1) > 1))
        pid_base += len(off) - 1
    if not segs:
        return {"length_mm": 0.0, "runs": 0, "flagged_mm": 0.0, "samples": 0}
    S = np.concatenate(segs)
    HW = np.concatenate(hw)
    OWN = np.concatenate(owner)
    PASS = np.concatenate(passes)
    d = S[:, 1] - S[:, 0]
    L = np.linalg.norm(d, axis=1)
    u = d / L[:, None]
    # samples every `step` along each segment, both ends included
    ns = np.maximum(np.ceil(L / step).astype(np.int64), 1) + 1
    sid = np.repeat(np.arange(len(S)), ns)
    k = np.arange(len(sid)) - np.repeat(np.cumsum(ns) - ns, ns)
    t = np.minimum(k * step, L[sid])
    q = S[sid, 0] + t[:, None] * u[sid]
    # candidate segments near each sample (shapely STRtree, distance query)
    import shapely

    tree = shapely.STRtree(shapely.linestrings(S))
    flagged = np.zeros(len(q), dtype=bool)
    cos_max = np.cos(np.radians(angle_deg))
    chunk = 200000
    for c0 in range(0, len(q), chunk):
        qi, sj = tree.query(shapely.points(q[c0 : c0 + chunk]), predicate="dwithin", distance=float(HW.max()))
        qi = qi + c0
        si = sid[qi]
        keep = (sj != si) & ~((OWN[sj] == OWN[si]) & PASS[si])
        qi, sj, si = qi[keep], sj[keep], si[keep]
        rel = q[qi] - S[sj, 0]
        along = (rel * u[sj]).sum(1)
        across = np.abs(rel[:, 0] * u[sj, 1] - rel[:, 1] * u[sj, 0])
        par = np.abs((u[si] * u[sj]).sum(1)) >= cos_max
        lim = np.minimum(HW[si], HW[sj])
        hit = par & (across < lim) & (along > 1e-9) & (along < L[sj] - 1e-9)
        flagged[qi[hit]] = True
    # runs of flagged samples along each path (samples are in path order)
    own = OWN[sid]
    new = np.ones(len(q), dtype=bool)
    new[1:] = (flagged[1:] != flagged[:-1]) | (own[1:] != own[:-1])
    run = np.cumsum(new) - 1
    ds = np.zeros(len(q))
    ds[1:] = np.where(sid[1:] == sid[:-1], np.diff(t), 0.0)
    run_len = np.bincount(run, weights=np.where(flagged, ds, 0.0))
    run_flag = flagged[new]
    min_run = 2.0 * float(np.min(HW)) if min_run_mm is None else float(min_run_mm)
    big = run_flag & (run_len > min_run)
    return {
        "length_mm": float(run_len[big].sum()),
        "runs": int(big.sum()),
        "flagged_mm": float(run_len[run_flag].sum()),
        "samples": int(len(q)),
    }


def plot_precision_recall(
    plot_drawing: Any, px_drawing: Any, reference: np.ndarray, tol: float = 1.5
) -> dict[str, float]:
    """Precision/recall of the plot's visible line layers (mm, mapped back to the image pixels
    of ``px_drawing``, the same view unplotted) against ``reference`` (oracle.reference_lines)."""
    import oracle

    from lineart.plot.layout import page_for, page_transform

    page = plot_drawing.page
    s, tx, ty = page_transform(px_drawing, page_for(page, False, 10.0, "image"))
    w, h = int(px_drawing.camera.width), int(px_drawing.camera.height)
    parts = [
        (
            f'<svg xmlns="http://www.w3.org/2000/svg" xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" '
            f'width="{w}" height="{h}" viewBox="0 0 {w} {h}">'
        )
    ]
    for layer in _layers(plot_drawing):
        parts.append(f'<g inkscape:groupmode="layer" inkscape:label="{layer.name}">')
        for p in layer.paths.as_list(close=True):
            px = (p - [tx, ty]) / s
            parts.append('<polyline points="' + " ".join(f"{x:.3f},{y:.3f}" for x, y in px) + '"/>')
        parts.append("</g>")
    parts.append("</svg>")
    drawn = oracle.rasterize_lines("".join(parts), w, h)
    return oracle.compare(drawn, reference, tol=tol)
