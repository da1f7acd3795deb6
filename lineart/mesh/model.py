"""The mesh data model: a flattened triangle mesh with its topology (:class:`Mesh`), the
tolerances of cleaning (:class:`Tolerances`) and what cleaning changed (:class:`CleanReport`).

A :class:`Mesh` is plain read-only arrays (vertices, faces, per-face material and part ids) plus
the derived topology every later stage needs (unique edges and an edge->faces table in CSR form,
so borders, manifold edges, non-manifold edges and stitched seams all fit; built by
:mod:`lineart.mesh.topology`). Reading files is :mod:`lineart.mesh.io`; cleaning is
:mod:`lineart.mesh.clean`. Every tolerance is relative to the
model's bounding-box diagonal (:class:`Tolerances`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from lineart.mesh.topology import Topology, build_topology, components
from lineart.options import DEFAULTS

#: Base colour of faces that have no material, linear RGB in [0, 1].
DEFAULT_COLOR = (0.8, 0.8, 0.8)

#: Default limit on the triangle count of an input (``max_faces``; ``--max-faces``): about
#: 0.5 GB of memory per million faces is the budget (bench/README.md), so 50M faces need about 25 GB.
MAX_FACES: int = DEFAULTS.max_faces


@dataclass(frozen=True)
class Tolerances:
    """Every length tolerance of the pipeline, as fractions of the bounding-box diagonal.

    ``weld``: vertices closer than this (within one part) are one vertex.
    ``seam``: border vertices and edges of different pieces closer than this are stitched.
    """

    weld: float = 1e-7
    seam: float = 5e-4


@dataclass(frozen=True)
class Material:
    """A material: its name and base colour (linear RGB, each in [0, 1])."""

    name: str
    color: tuple[float, float, float] = DEFAULT_COLOR


@dataclass
class CleanReport:
    """What cleaning changed, in counts. ``str()`` gives a one-line summary."""

    welded_vertices: int = 0
    degenerate_faces: int = 0
    duplicate_faces: int = 0
    stitched_vertices: int = 0
    t_junctions: int = 0
    flipped_faces: int = 0
    inverted_components: int = 0
    notes: list[str] = field(default_factory=list)

    def __str__(self) -> str:
        parts = [f"{v} {k.replace('_', ' ')}" for k, v in self.__dict__.items() if k != "notes" and v]
        return ", ".join(parts + self.notes) if parts or self.notes else "nothing to clean"


#: Faces per block of :func:`face_pass`: a block's gathers and products stay in the caches.
FACE_BLOCK = 1 << 14


def face_cross(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3) float64 ``(v1 - v0) x (v2 - v0)`` per face: twice the area along the normal."""
    return face_pass(vertices, faces)[0]


def face_pass(
    vertices: np.ndarray, faces: np.ndarray, area_tol: float | None = None, centre: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """One pass over the faces, :data:`FACE_BLOCK` at a time: ``(cross, degenerate, volume)``.

    ``cross`` (F, 3) float64 is :func:`face_cross`. With ``area_tol`` (world units squared),
    ``degenerate`` (F,) bool: the face repeats a vertex or its cross product's norm (twice its
    area) is at most ``2 area_tol``. With ``centre`` (3,), ``volume`` (F,) float64: six times the
    signed volume of the tetrahedron (centre, v0, v1, v2), ``(v0 - centre) . cross``. Each block
    gathers its corners from the vertex columns and computes in the caches (no (F, 3) rows read,
    no full-size temporaries)."""
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces)
    n = len(faces)
    cols = [np.ascontiguousarray(vertices[:, k]) for k in range(3)]
    cross = np.empty((n, 3), dtype=np.float64)
    degenerate = None if area_tol is None else np.empty(n, dtype=bool)
    volume = None if centre is None else np.empty(n, dtype=np.float64)
    limit = 0.0 if area_tol is None else 2.0 * area_tol
    for a in range(0, n, FACE_BLOCK):
        b = min(a + FACE_BLOCK, n)
        corner = np.ascontiguousarray(faces[a:b].T)
        x0, y0, z0 = (np.take(c, corner[0]) for c in cols)
        ax, ay, az = (np.take(c, corner[1]) for c in cols)
        bx, by, bz = (np.take(c, corner[2]) for c in cols)
        for u, o in ((ax, x0), (ay, y0), (az, z0), (bx, x0), (by, y0), (bz, z0)):
            u -= o
        t = np.empty_like(ax)
        cx = ay * bz
        cx -= np.multiply(az, by, out=t)
        cy = az * bx
        cy -= np.multiply(ax, bz, out=t)
        cz = ax * by
        cz -= np.multiply(ay, bx, out=t)
        cross[a:b, 0], cross[a:b, 1], cross[a:b, 2] = cx, cy, cz
        if degenerate is not None:
            norm = np.multiply(cx, cx, out=ax)
            norm += np.multiply(cy, cy, out=t)
            norm += np.multiply(cz, cz, out=t)
            np.sqrt(norm, out=norm)
            d = np.less_equal(norm, limit, out=degenerate[a:b])
            d |= corner[0] == corner[1]
            d |= corner[1] == corner[2]
            d |= corner[2] == corner[0]
        if volume is not None:
            assert centre is not None
            x0 -= centre[0]
            y0 -= centre[1]
            z0 -= centre[2]
            v = np.multiply(x0, cx, out=volume[a:b])
            v += np.multiply(y0, cy, out=t)
            v += np.multiply(z0, cz, out=t)
    return cross, degenerate, volume


def face_volumes(vertices: np.ndarray, faces: np.ndarray, cross: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """(F,) float64 ``(v0 - centre) . cross`` per face, as :func:`face_pass` computes it, for a
    given ``cross`` (F, 3) (e.g. negated where faces were flipped)."""
    vertices = np.asarray(vertices, dtype=np.float64)
    n = len(faces)
    cols = [np.ascontiguousarray(vertices[:, k]) for k in range(3)]
    volume = np.empty(n, dtype=np.float64)
    for a in range(0, n, FACE_BLOCK):
        b = min(a + FACE_BLOCK, n)
        first = np.ascontiguousarray(faces[a:b, 0])
        p = [np.take(c, first) for c in cols]
        for k in range(3):
            p[k] -= centre[k]
        v = np.multiply(p[0], cross[a:b, 0], out=volume[a:b])
        v += np.multiply(p[1], cross[a:b, 1], out=p[1])
        v += np.multiply(p[2], cross[a:b, 2], out=p[2])
    return volume


def _norms(v: np.ndarray) -> np.ndarray:
    """(N,) Euclidean norms of (N, 3) rows (faster than ``np.linalg.norm`` for this shape)."""
    return np.sqrt(v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1] + v[:, 2] * v[:, 2])


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Mesh:
    """A flattened, cleaned triangle mesh with its topology.

    Arrays (all read-only):

    * ``vertices`` (V, 3) float64, world units;
    * ``faces`` (F, 3) int64 indices into ``vertices``, counter-clockwise seen from outside
      where the winding could be made consistent;
    * ``face_material`` (F,) int32 index into ``materials``;
    * ``part`` (F,) int32: which scene node (geometry instance) the face came from.

    ``up_axis`` is the file format's world up (``"z"`` for STL/PLY/OFF, ``"y"`` for OBJ/glTF).
    Derived topology is computed on first use and cached.
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_material: np.ndarray
    part: np.ndarray
    materials: tuple[Material, ...]
    up_axis: str = "z"
    name: str = "mesh"
    report: CleanReport = field(default_factory=CleanReport)

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", _readonly(np.asarray(self.vertices, dtype=np.float64)))
        object.__setattr__(self, "faces", _readonly(np.asarray(self.faces, dtype=np.int64).reshape(-1, 3)))
        object.__setattr__(self, "face_material", _readonly(np.asarray(self.face_material, dtype=np.int32)))
        object.__setattr__(self, "part", _readonly(np.asarray(self.part, dtype=np.int32)))

    # ------------------------------------------------------------ sizes
    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])

    @cached_property
    def used_vertices(self) -> np.ndarray:
        """(U, 3) float64: the vertices some face uses (all of them after cleaning)."""
        used = np.zeros(len(self.vertices), dtype=bool)
        used[self.faces.reshape(-1)] = True
        return self.vertices if used.all() else _readonly(self.vertices[used])

    @cached_property
    def bounds(self) -> np.ndarray:
        """(2, 3) float64: min and max corner of the bounding box of the used vertices."""
        used = self.used_vertices
        if len(used) == 0:
            return _readonly(np.zeros((2, 3)))
        return _readonly(np.stack([used.min(axis=0), used.max(axis=0)]))

    @cached_property
    def scale(self) -> float:
        """Bounding-box diagonal in world units: the unit of every relative tolerance (> 0)."""
        d = float(np.linalg.norm(self.bounds[1] - self.bounds[0]))
        return d if d > 0 else 1.0

    # ------------------------------------------------------------ geometry
    @cached_property
    def near_depth(self) -> float:
        """Near-plane depth of ``CAMERA.md``: 1e-4 of the bounding-sphere diameter, world units."""
        from lineart.core.camera import bounding_sphere

        # the framing sphere's when every vertex is used (the same array, the same sphere)
        sphere = self.bounding_sphere if self.used_vertices is self.vertices else bounding_sphere(self.vertices)
        return 1e-4 * 2.0 * sphere[1]

    @cached_property
    def face_cross(self) -> np.ndarray:
        """(F, 3) float64 read-only cross products ``(v1 - v0) x (v2 - v0)`` of the faces (world
        units squared): twice the area along the unnormalized normal (:func:`face_cross`)."""
        return _readonly(face_cross(self.vertices, self.faces))

    @cached_property
    def face_normals(self) -> np.ndarray:
        """(F, 3) float64 unit face normals (right-hand rule on the winding)."""
        cross = self.face_cross
        out = np.empty(cross.shape, dtype=np.float64)
        for a in range(0, len(cross), FACE_BLOCK):  # in blocks: no full-size temporaries
            c = cross[a : a + FACE_BLOCK]
            length = _norms(c)
            np.divide(c, np.where(length > 0, length, 1.0)[:, None], out=out[a : a + FACE_BLOCK])
        return _readonly(out)

    @cached_property
    def facing_columns(self) -> tuple[np.ndarray, ...]:
        """View-independent columns for per-view facing tests, each (F,) float64 contiguous:
        the unit normal's x, y, z and the face's first vertex x, y, z (world units). Kept so a
        new camera costs elementwise passes only, no gathers. Written in blocks of faces."""
        N, F = self.face_normals, self.faces
        n = len(F)
        cols = [np.empty(n, dtype=np.float64) for _ in range(6)]
        for a in range(0, n, FACE_BLOCK):
            b = min(a + FACE_BLOCK, n)
            p = np.take(self.vertices, F[a:b, 0], axis=0)  # take: faster than fancy row indexing
            for k in range(3):
                cols[k][a:b] = N[a:b, k]
                cols[3 + k][a:b] = p[:, k]
        return tuple(_readonly(c) for c in cols)

    @cached_property
    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """Framing sphere of ``CAMERA.md`` over the used vertices: ``(centre (3,), radius)``."""
        from lineart.core.camera import bounding_sphere

        return bounding_sphere(self.used_vertices)

    @cached_property
    def face_areas(self) -> np.ndarray:
        """(F,) float64 face areas, world units squared."""
        return _readonly(0.5 * _norms(self.face_cross))

    @cached_property
    def vertex_normals(self) -> np.ndarray:
        """(V, 3) float64 area-weighted unit vertex normals."""
        n = self.face_normals * self.face_areas[:, None]
        acc = np.zeros_like(self.vertices)
        for k in range(3):
            np.add.at(acc, self.faces[:, k], n)
        length = np.linalg.norm(acc, axis=1, keepdims=True)
        return _readonly(acc / np.where(length > 0, length, 1.0))

    # ------------------------------------------------------------ topology
    @cached_property
    def _topology(self) -> Topology:
        return build_topology(self.faces, len(self.vertices))

    @property
    def edges(self) -> np.ndarray:
        """(E, 2) int64 unique edges, ``edges[:, 0] < edges[:, 1]``, sorted."""
        return self._topology.edges

    @property
    def edge_face_offsets(self) -> np.ndarray:
        """(E + 1,) int64 CSR offsets: faces of edge e are ``edge_faces[off[e]:off[e+1]]``."""
        return self._topology.offsets

    @property
    def edge_faces(self) -> np.ndarray:
        """(sum,) int64 face ids per edge (CSR values, ascending face id within an edge)."""
        return self._topology.faces

    @property
    def edge_face_forward(self) -> np.ndarray:
        """(sum,) bool, aligned with ``edge_faces``: the face traverses the edge from
        ``edges[e, 0]`` to ``edges[e, 1]``."""
        return self._topology.forward

    @property
    def face_edges(self) -> np.ndarray:
        """(F, 3) int64 edge id of face edges (v0 v1), (v1 v2), (v2 v0)."""
        return self._topology.face_edges

    @cached_property
    def edge_valence(self) -> np.ndarray:
        """(E,) int64 number of faces on each edge (1 border, 2 manifold, 3+ non-manifold)."""
        return _readonly(np.diff(self.edge_face_offsets))

    @cached_property
    def _components(self) -> tuple[np.ndarray, np.ndarray]:
        return components(self._topology, self.n_faces)

    @property
    def face_component(self) -> np.ndarray:
        """(F,) int64 component label: faces joined through manifold edges."""
        return self._components[0]

    @property
    def face_closed(self) -> np.ndarray:
        """(F,) bool: the face's component is closed (no border or non-manifold edge) and
        consistently wound, so its back faces are hidden from any eye outside it."""
        return self._components[1]

    @cached_property
    def component_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-component bounding boxes: ``(lo (C, 3), hi (C, 3))`` world units."""
        from scipy import ndimage

        comp = self.face_component
        n = int(comp.max()) + 1 if len(comp) else 0
        if n <= 1:
            return _readonly(self.bounds[:1].copy()), _readonly(self.bounds[1:].copy())
        v = self.vertices[self.faces]
        vmin, vmax = v.min(axis=1), v.max(axis=1)
        index = np.arange(n)
        lo = np.stack([ndimage.minimum(vmin[:, k], comp, index) for k in range(3)], axis=1)
        hi = np.stack([ndimage.maximum(vmax[:, k], comp, index) for k in range(3)], axis=1)
        return _readonly(np.asarray(lo, dtype=np.float64)), _readonly(np.asarray(hi, dtype=np.float64))

    @cached_property
    def edge_pairs(self) -> EdgePairs:
        """View-independent per-edge data for classification (see :class:`EdgePairs`)."""
        val = self.edge_valence
        if len(self.edge_faces) == 2 * len(val) and bool((val == 2).all()):
            return self._manifold_edge_pairs()
        return self._any_edge_pairs()

    def _any_edge_pairs(self) -> EdgePairs:
        """:attr:`edge_pairs` of any mesh."""
        off = self.edge_face_offsets
        val = self.edge_valence
        n = len(val)
        f0 = self.edge_faces[off[:-1]]
        has2 = val == 2
        f1 = np.where(has2, self.edge_faces[np.minimum(off[:-1] + 1, len(self.edge_faces) - 1)], -1)
        fw = self.edge_face_forward
        consistent = np.zeros(n, dtype=bool)
        i0 = off[:-1][has2]
        consistent[has2] = fw[i0] != fw[i0 + 1]
        N = self.face_normals
        cos = np.ones(n)
        g0, g1 = f0[has2], f1[has2]
        c = np.take(N, g0, axis=0)  # take: several times faster than fancy row indexing
        c *= np.take(N, g1, axis=0)
        c = c[:, 0] + c[:, 1] + c[:, 2]  # the row sums, in order, without a slow axis reduction
        cos[has2] = np.where(consistent[has2], c, -c)
        diff_mat = np.zeros(n, dtype=bool)
        diff_mat[has2] = self.face_material[g0] != self.face_material[g1]
        return EdgePairs(*(_readonly(x) for x in (f0, f1, consistent, cos, diff_mat)))

    def _manifold_edge_pairs(self) -> EdgePairs:
        """:attr:`edge_pairs` when every edge has two faces (the same arrays): the pairs are the
        even and odd CSR entries. One pass in blocks of edges, every array written in place: a
        block's rows stay in the caches."""
        ef, fw = self.edge_faces, self.edge_face_forward
        N, mat = self.face_normals, self.face_material
        n = len(ef) // 2
        f0, f1 = np.empty(n, dtype=ef.dtype), np.empty(n, dtype=ef.dtype)
        consistent, diff_mat = np.empty(n, dtype=bool), np.empty(n, dtype=bool)
        cos = np.empty(n)
        one_material = len(mat) == 0 or int(mat.min()) == int(mat.max())  # no edge between two
        if one_material:
            diff_mat[:] = False
        for a in range(0, n, FACE_BLOCK):
            b = min(a + FACE_BLOCK, n)
            g0, g1 = f0[a:b], f1[a:b]
            g0[:] = ef[2 * a : 2 * b : 2]
            g1[:] = ef[2 * a + 1 : 2 * b : 2]
            ok = np.not_equal(fw[2 * a : 2 * b : 2], fw[2 * a + 1 : 2 * b : 2], out=consistent[a:b])
            c = np.take(N, g0, axis=0)
            c *= np.take(N, g1, axis=0)
            s = np.add(c[:, 0], c[:, 1], out=cos[a:b])  # the row sums in order, as edge_pairs
            s += c[:, 2]
            np.negative(s, out=s, where=~ok)
            if not one_material:
                np.not_equal(np.take(mat, g0), np.take(mat, g1), out=diff_mat[a:b])
        return EdgePairs(*(_readonly(x) for x in (f0, f1, consistent, cos, diff_mat)))

    def summary(self) -> dict[str, Any]:
        """Facts about the mesh for ``lineart info`` (plain Python types)."""
        val = self.edge_valence
        return {
            "name": self.name,
            "faces": self.n_faces,
            "vertices": len(self.used_vertices),
            "edges": len(val),
            "bounds": self.bounds.tolist(),
            "border_edges": int((val == 1).sum()),
            "non_manifold_edges": int((val >= 3).sum()),
            "watertight": bool(self.n_faces > 0 and (val == 2).all() and self._winding_consistent()),
            "parts": len(np.unique(self.part)) if self.n_faces else 0,
            "materials": [{"name": m.name, "color": list(m.color)} for m in self.materials],
            "up_axis": self.up_axis,
            "cleaning": str(self.report),
        }

    def _winding_consistent(self) -> bool:
        off = self.edge_face_offsets
        manifold = np.flatnonzero(self.edge_valence == 2)
        fw = self.edge_face_forward
        return bool(np.all(fw[off[manifold]] != fw[off[manifold] + 1]))


@dataclass(frozen=True)
class EdgePairs:
    """Per-edge face pairs, view-independent (arrays of length E, read-only).

    ``f0`` first face; ``f1`` second face of a manifold edge (-1 for border and non-manifold
    edges); ``consistent`` the two faces traverse the edge in opposite directions; ``cos`` the
    cosine of the angle between the (consistently oriented) normals, 1 where there is no pair;
    ``diff_material`` the two faces have different materials."""

    f0: np.ndarray
    f1: np.ndarray
    consistent: np.ndarray
    cos: np.ndarray
    diff_material: np.ndarray
