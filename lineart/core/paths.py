"""Ragged polylines: the one 2D path container of the pipeline (pixels or millimetres).

A :class:`Paths` is a flat ``(P, 2)`` vertex array plus offsets, as a CSR table: per-path
objects are built only at the output. Path operations that only need the geometry live here.
Optional per-vertex attributes (``attrs``, e.g. the camera depth of each vertex) travel with
the vertices through the operations that keep, reorder or concatenate them.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from lineart.core.ragged import offsets as make_offsets
from lineart.core.ragged import ranges


@dataclass(frozen=True)
class Paths:
    """Ragged polylines: path ``i`` is ``vertices[offsets[i]:offsets[i+1]]``.

    * ``vertices`` (P, 2) float64, pixels (image convention of ``docs/camera.md``);
    * ``offsets`` (n + 1,) int64;
    * ``closed`` (n,) bool: the path returns to its first vertex (not repeated in ``vertices``);
    * ``attrs``: name -> (P,) array per vertex, read-only (see :data:`ATTRS` for the names the
      pipeline uses). Operations that keep or reorder vertices keep their attributes; a
      :class:`Paths` built from new vertices has none.
    """

    vertices: np.ndarray
    offsets: np.ndarray
    closed: np.ndarray
    attrs: Mapping[str, np.ndarray] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        frozen = {}
        for name, value in self.attrs.items():
            a = np.asarray(value).view()
            if a.shape != (len(self.vertices),):
                raise ValueError(f"attribute {name!r} has shape {a.shape}, expected ({len(self.vertices)},)")
            a.flags.writeable = False
            frozen[name] = a
        object.__setattr__(self, "attrs", MappingProxyType(frozen))

    @staticmethod
    def empty(attrs: tuple[str, ...] = ()) -> Paths:
        """No paths (with the attribute names ``attrs``, as float64)."""
        return Paths(
            np.zeros((0, 2)), np.zeros(1, dtype=np.int64), np.zeros(0, dtype=bool), {k: np.zeros(0) for k in attrs}
        )

    def gather(self, idx: np.ndarray, offsets: np.ndarray, closed: np.ndarray | None = None) -> Paths:
        """The paths made of the vertices ``idx`` (Q,) (with their attributes), split at
        ``offsets`` (m + 1,); ``closed`` (m,) defaults to this one's (same number of paths)."""
        return Paths(
            self.vertices[idx],
            offsets,
            self.closed.copy() if closed is None else closed,
            {k: v[idx] for k, v in self.attrs.items()},
        )

    def with_attrs(self, **attrs: np.ndarray) -> Paths:
        """These paths with the given per-vertex attributes added (or replaced)."""
        return Paths(self.vertices, self.offsets, self.closed, {**self.attrs, **attrs})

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
        """The paths of all ``items`` in order, with the attributes every non-empty item has."""
        items = [p for p in items if len(p)]
        if not items:
            return Paths.empty()
        verts = np.concatenate([p.vertices for p in items])
        offs = [np.zeros(1, dtype=np.int64)]
        base = 0
        for p in items:
            offs.append(p.offsets[1:] + base)
            base += len(p.vertices)
        names = [k for k in items[0].attrs if all(k in p.attrs for p in items[1:])]
        return Paths(
            verts,
            np.concatenate(offs),
            np.concatenate([p.closed for p in items]),
            {k: np.concatenate([p.attrs[k] for p in items]) for k in names},
        )


#: Per-vertex attributes of the pipeline's line layers (set by :func:`lineart.lines.chains.join`
#: from the pieces): ``depth`` float64 camera depth of the vertex, world units along the view
#: axis (as :meth:`lineart.core.camera.Camera.project` returns it); ``outer`` bool, the segment
#: leaving the vertex (a closed path's last vertex: the closing segment; an open path's last
#: vertex: repeats its incoming segment's) lies on the outline of the object's image with
#: background beyond it (:func:`lineart.style.brush.outer_pieces`).
ATTRS = ("depth", "outer")
#: Attributes that describe the segment leaving a vertex rather than the vertex: where vertices
#: are dropped (:mod:`lineart.lines.chains`) a kept vertex takes the value of the last dropped
#: vertex after it, and collinear vertices where the value changes are not merged away.
SEGMENT_ATTRS = ("outer",)
