"""Ragged polylines: the one 2D path container of the pipeline (pixels or millimetres).

A :class:`Paths` is a flat ``(P, 2)`` vertex array plus offsets, as a CSR table: per-path
objects are built only at the output. Path operations that only need the geometry live here.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from lineart.core.ragged import offsets as make_offsets
from lineart.core.ragged import ranges


@dataclass(frozen=True)
class Paths:
    """Ragged polylines: path ``i`` is ``vertices[offsets[i]:offsets[i+1]]``.

    * ``vertices`` (P, 2) float64, pixels (image convention of ``docs/camera.md``);
    * ``offsets`` (n + 1,) int64;
    * ``closed`` (n,) bool: the path returns to its first vertex (not repeated in ``vertices``).
    """

    vertices: np.ndarray
    offsets: np.ndarray
    closed: np.ndarray

    @staticmethod
    def empty() -> Paths:
        return Paths(np.zeros((0, 2)), np.zeros(1, dtype=np.int64), np.zeros(0, dtype=bool))

    def __len__(self) -> int:
        return len(self.offsets) - 1

    def __getitem__(self, i: int) -> np.ndarray:
        return self.vertices[self.offsets[i] : self.offsets[i + 1]]

    def __iter__(self) -> Iterator[np.ndarray]:
        for i in range(len(self)):
            yield self[i]

    def as_list(self, close: bool = False) -> list[np.ndarray]:
        """Per-path (k, 2) arrays; with ``close`` closed paths repeat their first vertex."""
        out = []
        for i in range(len(self)):
            p = self[i]
            if close and self.closed[i]:
                p = np.vstack([p, p[:1]])
            out.append(p)
        return out

    def open_index(self) -> tuple[np.ndarray, np.ndarray]:
        """Vertex indices of the open form (closed paths repeat their first vertex at the end)
        and its offsets: ``(idx (Q,) int64, offsets (n + 1,) int64)``."""
        counts = np.diff(self.offsets)
        new_counts = counts + (self.closed & (counts > 0))
        offsets = make_offsets(new_counts)
        idx = ranges(self.offsets[:-1], new_counts)
        local = np.arange(len(idx)) - np.repeat(offsets[:-1], new_counts)
        wrap = local == np.repeat(counts, new_counts)  # the repeated first vertex of a closed path
        idx[wrap] = np.repeat(self.offsets[:-1], new_counts)[wrap]
        return idx, offsets

    def segment_count(self) -> int:
        """Number of straight segments drawn."""
        return int(len(self.vertices) - len(self) + self.closed.sum())

    def length(self) -> float:
        """Total drawn length in the vertices' unit."""
        if len(self.vertices) < 2:
            return 0.0
        d = np.linalg.norm(np.diff(self.vertices, axis=0), axis=1)
        inside = np.ones(len(d), dtype=bool)
        inside[self.offsets[1:-1] - 1] = False  # no jump from one path to the next
        total = float(d[inside].sum())
        firsts = self.vertices[self.offsets[:-1][self.closed]]
        lasts = self.vertices[self.offsets[1:][self.closed] - 1]
        return total + float(np.linalg.norm(firsts - lasts, axis=1).sum())

    @staticmethod
    def concatenate(items: list[Paths]) -> Paths:
        items = [p for p in items if len(p)]
        if not items:
            return Paths.empty()
        verts = np.concatenate([p.vertices for p in items])
        offs = [np.zeros(1, dtype=np.int64)]
        base = 0
        for p in items:
            offs.append(p.offsets[1:] + base)
            base += len(p.vertices)
        return Paths(verts, np.concatenate(offs), np.concatenate([p.closed for p in items]))
