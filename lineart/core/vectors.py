"""Row-wise 3-vector arithmetic on numpy arrays (the last axis holds x, y, z).

Written out component by component: on (N, 3) arrays this is several times faster than
``np.cross`` / ``np.linalg.norm`` / ``einsum``, and it broadcasts over any leading axes."""

from __future__ import annotations

from functools import cache

import numpy as np


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot products of 3-vectors along the last axis (broadcasting)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of 3-vectors along the last axis (broadcasting)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def norm(a: np.ndarray) -> np.ndarray:
    """Euclidean lengths of 3-vectors along the last axis."""
    return np.sqrt(dot(a, a))


def unit(a: np.ndarray) -> np.ndarray:
    """3-vectors scaled to length 1 (zero vectors stay zero)."""
    n = norm(a)[..., None]
    return a / np.where(n > 0, n, 1.0)


def finite_rows(a: np.ndarray) -> np.ndarray:
    """(N,) bool: every coordinate of the row of ``a`` (N, k) is finite (``np.isfinite(a).all(1)``
    by columns: no per-row reduction)."""
    out = np.isfinite(a[:, 0])
    for k in range(1, a.shape[1]):
        out &= np.isfinite(a[:, k])
    return out


def third_vertex(fv: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) the vertex of each triangle ``fv`` (N, 3) that is neither ``a`` nor ``b`` (N,), the
    largest such if several, -1 if none (``np.where((fv != a) & (fv != b), fv, -1).max(1)`` by
    columns)."""
    out = np.full(len(fv), -1, dtype=fv.dtype)
    for k in range(3):
        c = fv[:, k]
        np.maximum(out, np.where((c != a) & (c != b), c, -1), out=out)
    return out


def row_norm(a: np.ndarray) -> np.ndarray:
    """(N,) ``np.linalg.norm(a, axis=1)`` bit for bit, for float64 ``a`` (N, 2) or (N, 3) by
    columns: ``sqrt(x x + y y)``, ``sqrt((x x + y y) + z z)``, the order numpy's sum over a short
    row takes (checked once per process, :func:`_norms_match`); any other array by numpy."""
    a = np.asarray(a)
    if a.dtype != np.float64 or a.ndim != 2 or a.shape[1] not in (2, 3) or not _norms_match():
        return np.linalg.norm(a, axis=1)
    x = a[:, 0]
    s = x * x
    for k in range(1, a.shape[1]):
        c = a[:, k]
        s += c * c
    return np.sqrt(s, out=s)


@cache
def _norms_match() -> bool:
    """Whether :func:`row_norm`'s column sums give ``np.linalg.norm(axis=1)``'s bits here (random
    rows over a wide range of magnitudes, zeros, infinities and NaN, 2 and 3 columns)."""
    rng = np.random.default_rng(20261)
    rows = rng.normal(size=(1024, 3)) * np.exp2(rng.integers(-80, 80, size=(1024, 3)))
    special = np.array([0.0, -0.0, 1.0, -2.5, 1e-200, 1e200, np.inf, np.nan])
    grid = np.stack(np.meshgrid(special, special, special, indexing="ij"), -1).reshape(-1, 3)
    ok = True
    with np.errstate(all="ignore"):
        for k in (2, 3):
            pts = np.ascontiguousarray(np.concatenate([rows, grid])[:, :k])
            want = np.linalg.norm(pts, axis=1)
            s = pts[:, 0] * pts[:, 0]
            for j in range(1, k):
                s += pts[:, j] * pts[:, j]
            ok &= bool(np.array_equal(np.sqrt(s), want, equal_nan=True))
    return ok


#: Rows per block of :func:`column_bounds`.
BOUNDS_BLOCK = 1 << 14


def column_bounds(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(lo (k,), hi (k,))``: the minimum and maximum of each column of ``points`` (N, k) float
    (zeros when empty; a NaN makes its column's NaN), per column and block by block (an axis-0
    reduction of (N, 3) rows is slow, and a whole strided column reads every row)."""
    k = points.shape[1]
    if len(points) == 0:
        return np.zeros(k), np.zeros(k)
    lows, highs = [], []
    for a in range(0, len(points), BOUNDS_BLOCK):
        blk = points[a : a + BOUNDS_BLOCK]
        lows.append([blk[:, j].min() for j in range(k)])
        highs.append([blk[:, j].max() for j in range(k)])
    return np.min(lows, axis=0).astype(np.float64), np.max(highs, axis=0).astype(np.float64)


def row_dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) ``(a * b).sum(axis=1)`` bit for bit: for float64 (N, 2) rows by columns (one sum,
    ``a0 b0 + a1 b1``, then ``+ 0.0``: numpy's sum over a short row starts from a zero, so it
    never gives -0); any other shape by numpy."""
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype != np.float64 or b.dtype != np.float64 or a.ndim != 2 or a.shape[1] != 2 or a.shape != b.shape:
        return (a * b).sum(axis=1)
    out = a[:, 0] * b[:, 0]
    out += a[:, 1] * b[:, 1]
    out += 0.0
    return out
