"""The mesh data model: a flattened triangle mesh with its topology (:class:`Mesh`), the
tolerances of cleaning (:class:`Tolerances`) and what cleaning changed (:class:`CleanReport`).

A :class:`Mesh` is plain read-only arrays (vertices, faces, per-face material and part ids) plus
the derived topology every later stage needs (unique edges and an edge->faces table in CSR form,
so borders, manifold edges, non-manifold edges and stitched seams all fit). Reading files is
:mod:`lineart.mesh.io`; cleaning is :mod:`lineart.mesh.clean`. Every tolerance is relative to the
model's bounding-box diagonal (:class:`Tolerances`).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from lineart.core.ragged import ranges
from lineart.core.sorting import bits_for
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


def face_cross(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3) float64 ``(v1 - v0) x (v2 - v0)`` per face: twice the area along the normal."""
    return _face_cross_norms(vertices, faces)[0]


def _face_cross_norms(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`face_cross` and its row norms (as :func:`_norms`), computed column by column:
    contiguous 1-D gathers and products, no strided rows, few temporaries."""
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces)
    cols = [np.ascontiguousarray(vertices[:, k]) for k in range(3)]
    corner = [np.ascontiguousarray(faces[:, k]) for k in range(3)]
    x0, y0, z0 = (np.take(c, corner[0]) for c in cols)
    ax, ay, az = (np.take(c, corner[1]) for c in cols)
    bx, by, bz = (np.take(c, corner[2]) for c in cols)
    del corner, cols
    for a, o in ((ax, x0), (ay, y0), (az, z0), (bx, x0), (by, y0), (bz, z0)):
        a -= o
    cx = ay * bz
    cx -= np.multiply(az, by, out=x0)
    cy = az * bx
    cy -= np.multiply(ax, bz, out=y0)
    cz = ax * by
    cz -= np.multiply(ay, bx, out=z0)
    del ax, ay, az, bx, by, bz
    out = np.stack([cx, cy, cz], axis=1)
    norms = np.multiply(cx, cx, out=x0)
    norms += np.multiply(cy, cy, out=y0)
    norms += np.multiply(cz, cz, out=z0)
    return out, np.sqrt(norms, out=norms)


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
    def _face_cross(self) -> np.ndarray:
        return face_cross(self.vertices, self.faces)

    @cached_property
    def face_normals(self) -> np.ndarray:
        """(F, 3) float64 unit face normals (right-hand rule on the winding)."""
        n = self._face_cross
        length = _norms(n)
        return _readonly(n / np.where(length > 0, length, 1.0)[:, None])

    @cached_property
    def facing_columns(self) -> tuple[np.ndarray, ...]:
        """View-independent columns for per-view facing tests, each (F,) float64 contiguous:
        the unit normal's x, y, z and the face's first vertex x, y, z (world units). Kept so a
        new camera costs elementwise passes only, no gathers."""
        n = self.face_normals
        p = self.vertices[self.faces[:, 0]]
        return tuple(_readonly(c) for c in (n[:, 0], n[:, 1], n[:, 2], p[:, 0], p[:, 1], p[:, 2]))

    @cached_property
    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """Framing sphere of ``CAMERA.md`` over the used vertices: ``(centre (3,), radius)``."""
        from lineart.core.camera import bounding_sphere

        return bounding_sphere(self.used_vertices)

    @cached_property
    def face_areas(self) -> np.ndarray:
        """(F,) float64 face areas, world units squared."""
        return _readonly(0.5 * _norms(self._face_cross))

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


@dataclass(frozen=True)
class Topology:
    """Unique edges and the edge->face CSR table of a face array (see :class:`Mesh`)."""

    edges: np.ndarray
    offsets: np.ndarray
    faces: np.ndarray
    forward: np.ndarray
    face_edges: np.ndarray


def build_topology(faces: np.ndarray, n_vertices: int) -> Topology:
    """Unique edges and the edge -> faces CSR table of ``faces`` (F, 3) int
    (:func:`topology_and_neighbours`)."""
    return topology_and_neighbours(faces, n_vertices)[0]


def topology_and_neighbours(faces: np.ndarray, n_vertices: int) -> tuple[Topology, np.ndarray | None]:
    """:func:`build_topology` of ``faces`` (F, 3) int, and when every edge has two faces the
    (F, 3) int32 face across each face edge (as ``face_edges``), else None.

    Half-edge ``h = 3 f + k`` runs from ``faces[f, k]`` to ``faces[f, (k + 1) % 3]``. Each is
    packed into one int64 ``(lo, hi, h, forward)``: its undirected key, its index and its
    direction, so one ``np.sort`` of the values (no argsort, no gather) gives the edges in
    order, their faces ascending within each. Above about 2M faces the vertex ids are too wide
    for all of ``hi`` to fit beside the index: the key then holds its low bits only, and a
    stable sort by the exact key finishes the order, of only the half-edges of the ``lo``
    vertices whose ``hi`` do not all agree with their low bits' order (a few percent).
    """
    faces = np.asarray(faces)
    n_faces = len(faces)
    nv = max(int(n_vertices), 1)
    n_he = 3 * n_faces
    vb, hb = bits_for(nv), bits_for(max(n_he, 1))
    if vb + hb > 62 or 2 * vb > 62:  # ids too wide to pack (over 2**31 vertices): a lexsort
        return _build_topology_wide(faces), None
    hib = min(vb, 62 - hb - vb)  # bits of hi in the packed key: all of them when they fit
    f = np.asarray(faces, dtype=np.int32 if nv < (1 << 31) else np.int64)  # half the traffic
    start_v = f.reshape(-1)
    end_v = np.empty_like(start_v)  # faces[f, (k + 1) % 3]: the next value, or the face's first
    end_v[:-1] = start_v[1:]
    end_v[2::3] = start_v[0::3]
    hi = np.maximum(start_v, end_v)
    packed = np.left_shift(np.minimum(start_v, end_v), hib, dtype=np.int64)
    packed |= hi & np.asarray((1 << hib) - 1, dtype=hi.dtype) if hib < vb else hi
    packed <<= np.int64(hb + 1)
    packed |= np.arange(0, 2 * n_he, 2, dtype=np.int64)
    packed |= start_v < end_v
    del start_v, end_v, f
    packed.sort()
    forward = _low_bit(packed)
    packed >>= np.int64(1)
    he = packed & np.int64((1 << hb) - 1)  # the half-edges in edge order
    packed >>= np.int64(hb)
    key = packed  # (lo, hi or its low bits)
    if hib < vb:  # the exact key (lo, hi): sorted by lo already, by hi only within each lo
        key >>= np.int64(hib)
        key <<= np.int64(vb)
        key |= np.take(hi, he)
        descent = np.flatnonzero(key[1:] < key[:-1])
        if len(descent):  # sort the lo groups that are out of order (few: hi rarely wraps)
            lo_out = np.unique(key[descent] >> np.int64(vb))
            a = np.searchsorted(key, lo_out << np.int64(vb))  # the lo part of key is sorted
            b = np.searchsorted(key, (lo_out + 1) << np.int64(vb))
            pos = ranges(a, b - a)
            order = pos[np.argsort(key[pos], kind="stable")]
            key[pos], he[pos], forward[pos] = key[order], he[order], forward[order]
            del order, pos
    del hi
    change = np.empty(n_he, dtype=bool)
    change[:1] = True
    np.not_equal(key[1:], key[:-1], out=change[1:])
    first = np.flatnonzero(change)
    ek = np.take(key, first)
    del key, packed
    edges = np.empty((len(ek), 2), dtype=np.int64)
    np.right_shift(ek, np.int64(vb), out=edges[:, 0])
    np.bitwise_and(ek, np.int64((1 << vb) - 1), out=edges[:, 1])
    del ek
    edge_faces = he // 3
    neighbours = None
    if 0 < n_he < (1 << 31) and 2 * len(first) == n_he and not change[1::2].any():
        # every edge has two faces (runs of two): edge id = position // 2, and one scatter
        # writes each half-edge's edge id and the face across it
        del change
        value = np.empty((n_he // 2, 2), dtype=np.int64)
        edge_id = np.arange(n_he // 2, dtype=np.int64)
        edge_id <<= np.int64(32)
        np.bitwise_or(edge_id, edge_faces[1::2], out=value[:, 0])
        np.bitwise_or(edge_id, edge_faces[0::2], out=value[:, 1])
        del edge_id
        both = np.empty(n_he, dtype=np.int64)
        both[he] = value.reshape(-1)
        del value
        neighbours = (both & np.int64(0xFFFFFFFF)).astype(np.int32).reshape(n_faces, 3)
        both >>= np.int64(32)
        face_edges = both
    else:
        run_id: np.ndarray = np.cumsum(change, dtype=np.int32 if n_he < (1 << 31) else np.int64)
        np.subtract(run_id, 1, out=run_id)
        del change
        face_edges = np.empty(n_he, dtype=np.int64)
        face_edges[he] = run_id
        del run_id
    topo = Topology(
        edges=_readonly(edges),
        offsets=_readonly(np.append(first, n_he).astype(np.int64)),
        faces=_readonly(edge_faces),
        forward=_readonly(forward),
        face_edges=_readonly(face_edges.reshape(n_faces, 3)),
    )
    return topo, neighbours


def _low_bit(a: np.ndarray) -> np.ndarray:
    """(N,) bool: the lowest bit of each value of the int64 array ``a`` (N,)."""
    if sys.byteorder == "little" and a.flags.c_contiguous:
        return (a.view(np.uint8)[::8] & np.uint8(1)).view(bool)
    return (a & 1).astype(bool)


def _build_topology_wide(faces: np.ndarray) -> Topology:
    """:func:`build_topology` for vertex ids too wide to pack: numpy's lexsort."""
    faces = np.asarray(faces, dtype=np.int64)
    n_faces = len(faces)
    start_v = faces.reshape(-1)
    end_v = faces[:, [1, 2, 0]].reshape(-1)
    lo = np.minimum(start_v, end_v)
    hi = np.maximum(start_v, end_v)
    order = np.lexsort((np.arange(len(lo)), hi, lo))
    lo, hi = lo[order], hi[order]
    start = np.ones(len(lo), dtype=bool)
    start[1:] = (lo[1:] != lo[:-1]) | (hi[1:] != hi[:-1])
    first = np.flatnonzero(start)
    face_edges = np.empty(3 * n_faces, dtype=np.int64)
    face_edges[order] = np.cumsum(start) - 1
    return Topology(
        edges=_readonly(np.stack([lo[first], hi[first]], axis=1)),
        offsets=_readonly(np.append(first, len(start)).astype(np.int64)),
        faces=_readonly(order // 3),
        forward=_readonly((start_v < end_v)[order]),
        face_edges=_readonly(face_edges.reshape(n_faces, 3)),
    )


def components(topo: Topology, n_faces: int, neighbours: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Face components through manifold edges and whether each is closed.

    Returns ``(labels (F,) int64, closed (F,) bool)``: a component is closed when none of its
    faces touches a border or non-manifold edge and every manifold edge is traversed in
    opposite directions by its two faces (consistent winding). ``neighbours``: the second
    result of :func:`topology_and_neighbours`, if known."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    val = np.diff(topo.offsets)
    if len(topo.faces) == 2 * len(val) and bool((val == 2).all()):
        found = _manifold_components(topo, n_faces, neighbours)
        if found is not None:
            return found
    i0 = topo.offsets[np.flatnonzero(val == 2)]
    adj = coo_matrix((np.ones(len(i0), np.int8), (topo.faces[i0], topo.faces[i0 + 1])), shape=(n_faces, n_faces))
    ncomp, labels = connected_components(adj, directed=False)
    open_face = np.zeros(n_faces, dtype=bool)
    bad_edges = np.flatnonzero(val != 2)
    if len(bad_edges):  # faces on a border or non-manifold edge belong to open components
        open_face[topo.faces[ranges(topo.offsets[bad_edges], val[bad_edges])]] = True
    inconsistent = topo.forward[i0] == topo.forward[i0 + 1]
    open_face[topo.faces[i0[inconsistent]]] = True
    comp_open = np.bincount(labels, weights=open_face, minlength=ncomp) > 0
    return _readonly(labels.astype(np.int64)), _readonly(~comp_open[labels])


def _manifold_components(
    topo: Topology, n_faces: int, neighbours: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`components` when every edge has two faces. The face graph is then each face's
    three neighbours, a symmetric CSR matrix with rows of three built without a COO
    conversion; its strongly connected components are the components, found without the
    transpose that an undirected search builds. Labels are numbered by their lowest face, as
    an undirected search numbers them. None when a face has the same neighbour across two of
    its edges (scipy 1.17's strong search does not return on a row with a repeated column)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    ef = topo.faces
    nbr = neighbours
    if nbr is None:
        pair = (ef[0::2] + ef[1::2]).astype(np.int32 if n_faces < (1 << 31) // 3 else np.int64)
        nbr = np.take(pair, topo.face_edges)  # the face across each edge: pair - self
        nbr -= np.arange(n_faces, dtype=nbr.dtype)[:, None]
        del pair
    twice = nbr[:, 0] == nbr[:, 1]
    twice |= nbr[:, 1] == nbr[:, 2]
    twice |= nbr[:, 2] == nbr[:, 0]
    if twice.any():  # two faces share two edges (the same vertices): scipy's strong search
        return None  # loops on a row that names a neighbour twice
    del twice
    indptr = np.arange(0, 3 * n_faces + 1, 3, dtype=nbr.dtype)
    weights = np.broadcast_to(np.float64(1.0), (3 * n_faces,))  # unread by the search: no array
    graph = csr_matrix((weights, nbr.reshape(-1), indptr), shape=(n_faces, n_faces))
    ncomp, labels = connected_components(graph, directed=True, connection="strong")
    del graph
    if ncomp == 1:
        labels = np.zeros(n_faces, dtype=np.int64)
    else:  # number the components by their lowest face
        lowest = np.full(ncomp, n_faces, dtype=np.int64)
        np.minimum.at(lowest, labels, np.arange(n_faces, dtype=np.int64))
        rank = np.empty(ncomp, dtype=np.int64)
        rank[np.argsort(lowest)] = np.arange(ncomp)
        labels = rank[labels]
    inconsistent = np.flatnonzero(topo.forward[0::2] == topo.forward[1::2])
    if len(inconsistent) == 0:
        return _readonly(labels), _readonly(np.ones(n_faces, dtype=bool))
    comp_open = np.zeros(ncomp, dtype=bool)
    comp_open[labels[ef[2 * inconsistent]]] = True
    return _readonly(labels), _readonly(~comp_open[labels])
