"""Pairs of intersecting axis-aligned boxes in the plane, on a uniform grid, linear in the input.

:class:`BoxGrid` enters boxes (the tree side) in the cells of a uniform grid that they cover;
:meth:`BoxGrid.query` returns, for query boxes, every pair whose closed boxes intersect
(``lo <= other hi`` on both axes, both ways, compared exactly): the pairs that a shapely
``STRtree.query`` without a predicate returns for geometries with these envelopes (GEOS's
``Envelope::intersects``), in another order. A pair is reported in one cell only: the cell of
the lower corner of the two boxes' intersection, which both boxes cover. Units are whatever the
coordinates are in (pixels, here).
"""

from __future__ import annotations

import numpy as np

from lineart.core.ragged import ranges
from lineart.core.sorting import bits_for, sort_keys

#: Grid entries allowed per box on average (both sides): past that the cells grow, then
#: :meth:`BoxGrid.build` gives up (boxes far longer than the typical one: a tree does better).
ENTRIES_PER_BOX = 16
#: Times the cells may grow by 4 before :meth:`BoxGrid.build` gives up.
GROW_TRIES = 3


def cell_span(lo: np.ndarray, hi: np.ndarray, origin: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Cell coordinates of the low and high corners of boxes ``lo``..``hi`` (N, 2): (N, 2) int64
    each (``floor((x - origin) / h)``, monotone in ``x``)."""
    return np.floor((lo - origin) / h).astype(np.int64), np.floor((hi - origin) / h).astype(np.int64)


def cell_entries(c0: np.ndarray, c1: np.ndarray, ny: int) -> tuple[np.ndarray, np.ndarray]:
    """Every cell each box with corner cells ``c0``..``c1`` (N, 2) covers: ``(box (K,), key
    (K,))``, ``key = cx * ny + cy``."""
    wx = c1[:, 0] - c0[:, 0] + 1
    wy = c1[:, 1] - c0[:, 1] + 1
    count = wx * wy
    box = np.repeat(np.arange(len(c0)), count)
    k = np.arange(len(box)) - np.repeat(np.cumsum(count) - count, count)
    w = np.take(wy, box)
    cx = np.take(c0[:, 0], box) + k // w
    cy = np.take(c0[:, 1], box) + k % w
    return box, cx * ny + cy


def _entry_count(lo: np.ndarray, hi: np.ndarray, origin: np.ndarray, h: float) -> float:
    c0, c1 = cell_span(lo, hi, origin, h)
    return float(((c1[:, 0] - c0[:, 0] + 1).astype(np.float64) * (c1[:, 1] - c0[:, 1] + 1)).sum())


#: Cells at most per grid box entry for a table of every cell's first entry (else a search).
TABLE_CELLS_PER_ENTRY = 64
#: ... or at most this many cells in all.
TABLE_MIN_CELLS = 65536


class BoxGrid:
    """Boxes ``lo``..``hi`` (S, 2) float64 in the cells of a uniform grid (see the module's
    docstring); built by :meth:`build`. Read-only once built: :meth:`query` may run in several
    threads at once."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray, origin: np.ndarray, h: float, nx: int, ny: int) -> None:
        self.origin, self.h, self.ny = origin, h, ny
        c0, c1 = cell_span(lo, hi, origin, h)
        box, key = cell_entries(c0, c1, ny)
        order, key = sort_keys(key, bits_for(nx * ny))  # stable: np.argsort's order, faster
        box = box[order]
        # per entry (in cell order): the box's coordinates, and whether the cell is the box's
        # first in x (bit 0) and in y (bit 1): a pair is reported in the cell of the lower
        # corner of the intersection, which is the first cell of one box or the other per axis
        self._cols = [np.take(np.ascontiguousarray(x), box) for x in (lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1])]
        self._first = _first_bits(key, np.take(c0[:, 0], box), np.take(c0[:, 1], box), ny)
        self._box = box
        n_cells = nx * ny
        self._table: np.ndarray | None = None
        self._keys: np.ndarray | None = None
        if n_cells <= TABLE_CELLS_PER_ENTRY * len(key) + TABLE_MIN_CELLS:
            self._table = np.zeros(n_cells + 1, dtype=np.int64)
            np.cumsum(np.bincount(key, minlength=n_cells), out=self._table[1:])
        else:
            self._keys = key

    @staticmethod
    def build(
        lo: np.ndarray, hi: np.ndarray, qlo: np.ndarray, qhi: np.ndarray, h: float | None = None
    ) -> BoxGrid | None:
        """The grid of boxes ``lo``..``hi`` (S, 2), for queries among ``qlo``..``qhi`` (Q, 2) (they
        fix the grid's extent and cell size with the boxes): cells about twice the median box
        size (or ``h``), grown while the boxes would need more than :data:`ENTRIES_PER_BOX`
        entries each. None when some coordinate is not finite or the boxes are too long for any
        grid tried: the caller then uses a tree."""
        lo = np.asarray(lo, dtype=np.float64).reshape(-1, 2)
        hi = np.asarray(hi, dtype=np.float64).reshape(-1, 2)
        qlo = np.asarray(qlo, dtype=np.float64).reshape(-1, 2)
        qhi = np.asarray(qhi, dtype=np.float64).reshape(-1, 2)
        if len(lo) == 0 or len(qlo) == 0:
            return None
        if not (np.isfinite(lo).all() and np.isfinite(hi).all() and np.isfinite(qlo).all() and np.isfinite(qhi).all()):
            return None
        # by columns: no reductions over the 2-long rows
        origin = np.array([min(lo[:, k].min(), qlo[:, k].min()) for k in (0, 1)])
        top = np.array([max(hi[:, k].max(), qhi[:, k].max()) for k in (0, 1)])
        span = float((top - origin).max())
        if h is None:
            ext = np.concatenate([np.maximum(b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]) for a, b in ((lo, hi), (qlo, qhi))])
            h = 2.0 * float(np.median(ext))
        h = max(float(h), span * 2.0**-30, 1e-300)  # at most 2**30 cells a side: keys fit in int64
        if not np.isfinite(h):
            return None
        budget = ENTRIES_PER_BOX * (len(lo) + len(qlo)) + 4096
        for _ in range(GROW_TRIES + 1):
            if _entry_count(lo, hi, origin, h) + _entry_count(qlo, qhi, origin, h) <= budget:
                nx = int(np.floor((top[0] - origin[0]) / h)) + 2
                ny = int(np.floor((top[1] - origin[1]) / h)) + 2
                return BoxGrid(lo, hi, origin, h, nx, ny)
            h *= 4.0
        return None

    def query(self, qlo: np.ndarray, qhi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every pair ``(query (M,), box (M,))`` whose closed boxes intersect, each once; ``qlo``,
        ``qhi`` (Q, 2) finite, within the extent given to :meth:`build`."""
        qlo = np.asarray(qlo, dtype=np.float64).reshape(-1, 2)
        qhi = np.asarray(qhi, dtype=np.float64).reshape(-1, 2)
        q0, q1 = cell_span(qlo, qhi, self.origin, self.h)
        qbox, qkey = cell_entries(q0, q1, self.ny)
        if self._table is not None:
            first = np.take(self._table, qkey)
            count = np.take(self._table, qkey + 1) - first
        else:
            assert self._keys is not None
            first = np.searchsorted(self._keys, qkey, side="left")
            count = np.searchsorted(self._keys, qkey, side="right") - first
        pos = ranges(first, count)
        # reported where the cell is the first of the query box or of the other one, per axis
        # (bytes first: the coordinates are then read for those pairs only)
        keep = np.repeat(_first_bits(qkey, np.take(q0[:, 0], qbox), np.take(q0[:, 1], qbox), self.ny), count)
        keep |= np.take(self._first, pos)
        sel = np.flatnonzero(keep == 3)
        pos = np.take(pos, sel)
        qi = np.take(np.repeat(qbox, count), sel)
        lx, hx, ly, hy = (np.take(c, pos) for c in self._cols)
        cols = (qlo[:, 0], qhi[:, 0], qlo[:, 1], qhi[:, 1])
        qlx, qhx, qly, qhy = (np.take(np.ascontiguousarray(x), qi) for x in cols)
        ok = qlx <= hx
        ok &= lx <= qhx
        ok &= qly <= hy
        ok &= ly <= qhy
        idx = np.flatnonzero(ok)
        return np.take(qi, idx), np.take(np.take(self._box, pos), idx)


def _first_bits(key: np.ndarray, c0x: np.ndarray, c0y: np.ndarray, ny: int) -> np.ndarray:
    """(K,) uint8 per entry (cell ``key``, box with first cell ``c0x``, ``c0y``): bit 0 the cell is
    the box's first in x, bit 1 in y."""
    cx, cy = np.divmod(key, ny)
    out = (cx == c0x).view(np.uint8).copy()
    out |= (cy == c0y).view(np.uint8) << np.uint8(1)
    return out


__all__ = ["BoxGrid", "ENTRIES_PER_BOX", "cell_entries", "cell_span"]
