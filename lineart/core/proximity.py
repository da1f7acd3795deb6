"""Image-space proximity on a uniform grid, linear in the input: which points lie within a
distance of which segments (:func:`points_near_segments`).

A shapely ``STRtree`` ``dwithin`` query answers the same question with one GEOS distance call
per candidate pair; this does it in a handful of vectorized passes. Long segments are cut, for
the grid only, into pieces about one cell long, so a diagonal segment is entered in the cells
along it, not in every cell of its bounding box. Units are whatever the coordinates are in
(pixels, here).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lineart.core.boxes import cell_entries, cell_span
from lineart.core.ragged import ranges
from lineart.core.vectors import finite_rows


def _cell_size(segs: np.ndarray, tol: float) -> float:
    """A cell about twice the tolerance and no smaller than a typical segment."""
    d = segs[:, 1] - segs[:, 0]
    ext = np.maximum(np.abs(d[:, 0]), np.abs(d[:, 1]))
    h = max(2.0 * float(tol), float(np.median(ext)) if len(ext) else 0.0)
    if not (np.isfinite(h) and h > 0):
        h = 1.0
    return h


def _pieces(segs: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segments cut into pieces at most ``h`` long (in each coordinate): ``(parent (P,), lo (P,
    2), hi (P, 2))`` the pieces' bounding boxes."""
    a, b = segs[:, 0], segs[:, 1]
    d = b - a
    n = np.maximum(1, np.ceil(np.maximum(np.abs(d[:, 0]), np.abs(d[:, 1])) / h)).astype(np.int64)
    parent = np.repeat(np.arange(len(segs)), n)
    k = np.arange(len(parent)) - np.repeat(np.cumsum(n) - n, n)
    nn = n[parent].astype(np.float64)
    d = d[parent]
    p0 = a[parent] + (k / nn)[:, None] * d
    p1 = a[parent] + ((k + 1) / nn)[:, None] * d
    return parent, np.minimum(p0, p1), np.maximum(p0, p1)


def _cell_table(
    parent: np.ndarray, lo: np.ndarray, hi: np.ndarray, origin: np.ndarray, h: float, ny: int
) -> tuple[np.ndarray, np.ndarray]:
    """The grid cells the boxes ``lo``..``hi`` (P, 2) of pieces of segments ``parent`` (P,)
    touch, one entry per (cell, segment): ``(cell key (K,) ascending, segment (K,))``."""
    box, key = _entries(lo, hi, origin, h, ny)
    seg = parent[box]
    n_seg = int(parent.max()) + 1 if len(parent) else 1
    if len(key) and int(key.max()) < (1 << 62) // n_seg:
        order = np.argsort(key * n_seg + seg)
    else:
        order = np.lexsort((seg, key))
    key, seg = key[order], seg[order]
    first = np.ones(len(key), dtype=bool)
    first[1:] = (key[1:] != key[:-1]) | (seg[1:] != seg[:-1])
    return key[first], seg[first]


def _entries(lo: np.ndarray, hi: np.ndarray, origin: np.ndarray, h: float, ny: int) -> tuple[np.ndarray, np.ndarray]:
    """Every grid cell each box ``lo``..``hi`` (P, 2) touches: ``(box (K,), cell key (K,))``."""
    return cell_entries(*cell_span(lo, hi, origin, h), ny)


_Candidates = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class SegmentGrid:
    """Segments entered in the cells of a uniform grid (:func:`segment_grid`): ``sok`` the finite
    segments (indices into the input), ``sg`` (S, 2, 2) their coordinates, the grid's
    ``origin`` (2,), cell size ``h`` and row count ``ny``, and one entry per (cell, segment):
    ``key`` (K,) ascending, ``cell_seg`` (K,) into ``sg``. Read-only: queries may share it
    across threads."""

    sok: np.ndarray
    sg: np.ndarray
    origin: np.ndarray
    h: float
    ny: int
    key: np.ndarray
    cell_seg: np.ndarray


def segment_grid(segs: np.ndarray, tol: float, points: np.ndarray) -> SegmentGrid | None:
    """The grid of segments ``segs`` (S, 2, 2) for queries within ``tol`` of them by ``points``
    (N, 2), which fix the grid's extent with the segments (any part of them may be asked about
    later, :func:`points_near_any` ``grid=``); None when nothing can be paired."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    segs = np.asarray(segs, dtype=np.float64).reshape(-1, 2, 2)
    pok = finite_rows(points)
    sok = np.flatnonzero(finite_rows(segs.reshape(-1, 4)))
    if not pok.any() or len(sok) == 0 or not tol >= 0:
        return None
    pts, sg = points[pok], segs[sok]
    h = _cell_size(sg, tol)
    parent, lo, hi = _pieces(sg, h)
    pad = float(tol) + 1e-9 * h  # boxes grown by the tolerance (and a hair, for the cut points)
    lo -= pad
    hi += pad
    origin = np.array([min(lo[:, k].min(), pts[:, k].min()) for k in (0, 1)])  # by columns
    top = np.array([max(hi[:, k].max(), pts[:, k].max()) for k in (0, 1)])
    ny = int(np.floor((top[1] - origin[1]) / h)) + 2
    key, cell_seg = _cell_table(parent, lo, hi, origin, h, ny)
    return SegmentGrid(sok, sg, origin, h, ny, key, cell_seg)


def _candidates(
    points: np.ndarray, segs: np.ndarray, tol: float, grid: SegmentGrid | None = None
) -> _Candidates | None:
    """Grid candidates for :func:`points_near_segments`: ``(pok, sok, pts, sg, pi, si)`` the
    finite points and segments (indices into the inputs, and their coordinates) and the pairs
    ``(pi, si)`` (into those) whose point lies in a cell of a piece of the segment grown by
    ``tol``, each pair once; or None when there is nothing to pair. ``grid``: the segments'
    grid, if already built for an extent holding these points (:func:`segment_grid`). Every
    point within ``tol`` of a segment lies in a cell of one of its grown pieces whatever the
    grid's extent, so the pairs found near enough do not depend on it."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    pok = np.flatnonzero(finite_rows(points))
    if grid is None:
        grid = segment_grid(segs, tol, points)
    if grid is None or len(pok) == 0:
        return None
    pts = points[pok]
    c = np.floor((pts - grid.origin) / grid.h).astype(np.int64)
    pkey = c[:, 0] * grid.ny + c[:, 1]
    first = np.searchsorted(grid.key, pkey, side="left")
    count = np.searchsorted(grid.key, pkey, side="right") - first
    # each point lies in one cell, each segment is entered once per cell: no pair twice
    pi = np.repeat(np.arange(len(pts)), count)
    si = grid.cell_seg[ranges(first, count)]
    return pok, grid.sok, pts, grid.sg, pi, si


def _columns(pts: np.ndarray, sg: np.ndarray, pi: np.ndarray, si: np.ndarray) -> list[np.ndarray]:
    """The pairs' coordinates as contiguous columns: point x, y, then a x, y, b x, y."""
    cols = [np.take(np.ascontiguousarray(pts[:, k]), pi) for k in (0, 1)]
    return cols + [np.take(np.ascontiguousarray(sg[:, e, k]), si) for e in (0, 1) for k in (0, 1)]


def points_near_segments(points: np.ndarray, segs: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Pairs ``(point (M,), segment (M,))`` with the point at most ``tol`` from the segment,
    ascending by point then segment. ``points`` (N, 2), ``segs`` (S, 2, 2).

    The distance is computed as GEOS computes point-to-segment distances (the foot parameter,
    then the end distance or the perpendicular one), so the pairs are those of shapely's
    ``STRtree.query(points, predicate="dwithin", distance=tol)`` on two-point linestrings.
    Non-finite coordinates are never near anything."""
    empty = np.zeros(0, dtype=np.int64)
    got = _candidates(points, segs, tol)
    if got is None or len(got[4]) == 0:
        return empty, empty
    pok, sok, pts, sg, pi, si = got
    near = _distance(*_columns(pts, sg, pi, si)) <= tol
    return pok[pi[near]], sok[si[near]]


def points_near_any(points: np.ndarray, segs: np.ndarray, tol: float, grid: SegmentGrid | None = None) -> np.ndarray:
    """(N,) bool: the point is at most ``tol`` from some segment (the points of
    :func:`points_near_segments`); ``grid``: the segments' :func:`segment_grid` (built once for
    queries in parts), else built here. Pairs with an end surely within ``tol`` (squared distance
    below ``tol**2 (1 - 1e-9)``, far from rounding) settle their point without the exact
    distance; only the points left are tested exactly."""
    out = np.zeros(len(np.asarray(points).reshape(-1, 2)), dtype=bool)
    got = _candidates(points, segs, tol, grid)
    if got is None or len(got[4]) == 0:
        return out
    pok, _, pts, sg, pi, si = got
    px, py, ax, ay, bx, by = _columns(pts, sg, pi, si)
    limit = float(tol) * float(tol) * (1.0 - 1e-9)
    dx, dy = px - ax, py - ay
    sure = dx * dx + dy * dy <= limit
    np.subtract(px, bx, out=dx)
    np.subtract(py, by, out=dy)
    sure |= dx * dx + dy * dy <= limit
    hit = np.zeros(len(pts), dtype=bool)
    hit[pi[sure]] = True
    rest = np.flatnonzero(~hit[pi])
    if len(rest):
        cols = [c[rest] for c in (px, py, ax, ay, bx, by)]
        hit[pi[rest[_distance(*cols) <= tol]]] = True
    out[pok] = hit
    return out


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) distances of points ``p`` to segments ``a -> b`` (all (N, 2)), by GEOS's formula
    (``Distance::pointToSegment``), operation for operation."""
    return _distance(p[:, 0], p[:, 1], a[:, 0], a[:, 1], b[:, 0], b[:, 1])


def _distance(
    px: np.ndarray, py: np.ndarray, ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray
) -> np.ndarray:
    """:func:`point_segment_distance` on coordinate columns (N,) each, few temporaries."""
    ux = bx - ax
    uy = by - ay
    len2 = ux * ux
    len2 += uy * uy
    dxa = px - ax  # p - a
    dya = py - ay
    r = dxa * ux
    t = dya * uy
    r += t
    # s = ((ay - py) ux - (ax - px) uy) / len2, with (ay - py) = -dya and (ax - px) = -dxa exactly
    s = np.multiply(dya, ux, out=t)
    s -= dxa * uy
    da = dxa * dxa
    da += np.multiply(dya, dya, out=dya)
    np.sqrt(da, out=da)
    dxb = np.subtract(px, bx, out=dxa)
    dyb = np.subtract(py, by, out=ux)
    db = np.multiply(dxb, dxb, out=dxb)
    db += np.multiply(dyb, dyb, out=dyb)
    np.sqrt(db, out=db)
    with np.errstate(divide="ignore", invalid="ignore"):
        r /= len2
        s /= len2
        np.abs(s, out=s)
        s *= np.sqrt(len2, out=uy)
    same = (ax == bx) & (ay == by)
    np.copyto(s, db, where=r >= 1.0)
    np.copyto(s, da, where=same | (r <= 0.0))
    return s


__all__ = ["points_near_segments", "points_near_any", "point_segment_distance", "segment_grid", "SegmentGrid"]
