"""Stage 1: load any mesh or scene trimesh reads, flatten it, clean it, and build its topology.

The result is a :class:`Mesh`: plain read-only arrays (vertices, faces, per-face material and
part ids) plus the derived topology every later stage needs (unique edges and an edge->faces
table in CSR form, so borders, manifold edges, non-manifold edges and stitched seams all fit).

Cleaning is explicit and reported (:class:`CleanReport`): welding by position within each part,
dropping degenerate and duplicate faces, stitching coincident border edges (seams between CAD
patches or between parts, T-junctions included) and making the winding consistent. Every
tolerance is relative to the model's bounding-box diagonal (:class:`Tolerances`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from lineart.core.ragged import ranges
from lineart.core.errors import MeshError, OptionError

#: Base colour of faces that have no material, linear RGB in [0, 1].
DEFAULT_COLOR = (0.8, 0.8, 0.8)

#: Default limit on the triangle count of an input (``max_faces``; ``--max-faces``): about
#: 2 GB of memory per million faces is the budget, so 50M faces is about a 100 GB machine.
MAX_FACES = 50_000_000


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
        parts = [
            f"{v} {k.replace('_', ' ')}"
            for k, v in self.__dict__.items()
            if k != "notes" and v
        ]
        return ", ".join(parts + self.notes) if parts or self.notes else "nothing to clean"


def face_cross(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3) float64 ``(v1 - v0) x (v2 - v0)`` per face: twice the area along the normal."""
    v0 = vertices[faces[:, 0]]
    e1 = vertices[faces[:, 1]] - v0
    e2 = vertices[faces[:, 2]] - v0
    out = np.empty_like(e1)
    out[:, 0] = e1[:, 1] * e2[:, 2] - e1[:, 2] * e2[:, 1]
    out[:, 1] = e1[:, 2] * e2[:, 0] - e1[:, 0] * e2[:, 2]
    out[:, 2] = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    return out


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

        return 1e-4 * 2.0 * bounding_sphere(self.vertices)[1]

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
    def _topology(self) -> "Topology":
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
    def edge_pairs(self) -> "EdgePairs":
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
        c = (N[g0] * N[g1]).sum(axis=1)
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
            "vertices": int(len(self.used_vertices)),
            "edges": int(len(val)),
            "bounds": self.bounds.tolist(),
            "border_edges": int((val == 1).sum()),
            "non_manifold_edges": int((val >= 3).sum()),
            "watertight": bool(self.n_faces > 0 and (val == 2).all() and self._winding_consistent()),
            "parts": int(len(np.unique(self.part))) if self.n_faces else 0,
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
    """Unique edges and the edge -> faces CSR table of ``faces`` (F, 3) int.

    One sort of the 3F half-edges by their undirected key; runs of equal keys are edges.
    """
    small = n_vertices < (1 << 31)
    faces = np.asarray(faces, dtype=np.int32 if small else np.int64)  # int32 halves the traffic
    n_faces = len(faces)
    start_v = faces.reshape(-1)  # half-edge k of face f is row 3f + k: faces[f, k] -> faces[f, k+1]
    end_v = np.roll(faces, -1, axis=1).reshape(-1)
    lo = np.minimum(start_v, end_v)
    hi = np.maximum(start_v, end_v)
    forward_he = start_v < end_v
    key = lo.astype(np.int64) * np.int64(max(n_vertices, 1)) + hi
    order = np.argsort(key)  # quicksort; faces are put in ascending order within edges below
    skey = key[order]
    start = np.ones(len(skey), dtype=bool)
    start[1:] = skey[1:] != skey[:-1]
    run_id = np.cumsum(start) - 1
    first = np.flatnonzero(start)
    offsets = np.append(first, len(skey)).astype(np.int64)
    # deterministic and documented: ascending half-edge (so face) order within every edge
    count = np.diff(offsets)
    pair = first[count == 2]
    swap = pair[order[pair] > order[pair + 1]]
    order[swap], order[swap + 1] = order[swap + 1], order[swap].copy()
    many = np.flatnonzero(count > 2)
    if len(many):
        idx = np.repeat(first[many], count[many]) + (np.arange(count[many].sum())
                                                      - np.repeat(np.cumsum(count[many]) - count[many], count[many]))
        grp = np.repeat(np.arange(len(many)), count[many])
        order[idx] = order[idx][np.lexsort((order[idx], grp))]
    of = order[first]
    edges = np.stack([lo[of], hi[of]], axis=1).astype(np.int64)
    edge_faces = order // 3
    forward = forward_he[order]
    face_edges = np.empty(3 * n_faces, dtype=np.int64)
    face_edges[order] = run_id
    return Topology(
        edges=_readonly(edges),
        offsets=_readonly(offsets),
        faces=_readonly(edge_faces),
        forward=_readonly(forward),
        face_edges=_readonly(face_edges.reshape(n_faces, 3)),
    )


def components(topo: "Topology", n_faces: int) -> tuple[np.ndarray, np.ndarray]:
    """Face components through manifold edges and whether each is closed.

    Returns ``(labels (F,) int64, closed (F,) bool)``: a component is closed when none of its
    faces touches a border or non-manifold edge and every manifold edge is traversed in
    opposite directions by its two faces (consistent winding)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    val = np.diff(topo.offsets)
    i0 = topo.offsets[np.flatnonzero(val == 2)]
    adj = coo_matrix((np.ones(len(i0), np.int8), (topo.faces[i0], topo.faces[i0 + 1])),
                     shape=(n_faces, n_faces))
    ncomp, labels = connected_components(adj, directed=False)
    open_face = np.zeros(n_faces, dtype=bool)
    bad_edges = np.flatnonzero(val != 2)
    if len(bad_edges):  # faces on a border or non-manifold edge belong to open components
        open_face[topo.faces[ranges(topo.offsets[bad_edges], val[bad_edges])]] = True
    inconsistent = topo.forward[i0] == topo.forward[i0 + 1]
    open_face[topo.faces[i0[inconsistent]]] = True
    comp_open = np.bincount(labels, weights=open_face, minlength=ncomp) > 0
    return _readonly(labels.astype(np.int64)), _readonly(~comp_open[labels])


# ====================================================================== loading

_FORMAT_UP = {"obj": "y", "gltf": "y", "glb": "y"}


def _material_of(geom: Any, fallback_name: str) -> Material:
    visual = getattr(geom, "visual", None)
    mat = getattr(visual, "material", None)
    color = None
    name = None
    if mat is not None:
        name = getattr(mat, "name", None)
        for attr in ("baseColorFactor", "diffuse"):
            c = getattr(mat, attr, None)
            if c is not None:
                color = np.asarray(c, dtype=np.float64).reshape(-1)[:3]
                break
        if color is None:
            try:
                color = np.asarray(mat.main_color, dtype=np.float64).reshape(-1)[:3]
            except Exception:  # noqa: BLE001 - trimesh materials vary; fall back to grey
                color = None
    if color is not None and color.size == 3:
        if color.max() > 1.0:
            color = color / 255.0
        rgb = tuple(round(float(c), 6) for c in np.clip(color, 0.0, 1.0))
    else:
        rgb = DEFAULT_COLOR
    if mat is None:
        return Material("default", DEFAULT_COLOR)
    return Material(str(name) if name else fallback_name, rgb)  # type: ignore[arg-type]


def _flatten_scene(scene: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple[Material, ...]]:
    import trimesh

    verts: list[np.ndarray] = []
    faces: list[np.ndarray] = []
    mats: list[np.ndarray] = []
    parts: list[np.ndarray] = []
    materials: dict[Material, int] = {}
    offset = 0
    part_id = 0
    for node in scene.graph.nodes_geometry:
        transform, geom_name = scene.graph[node]
        geom = scene.geometry.get(geom_name)
        if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
            continue
        v = np.asarray(geom.vertices, dtype=np.float64)
        f = np.asarray(geom.faces, dtype=np.int64)
        T = np.asarray(transform, dtype=np.float64)
        if not np.allclose(T, np.eye(4)):
            v = np.einsum("ij,kj->ik", v, T[:3, :3]) + T[:3, 3]
            if np.linalg.det(T[:3, :3]) < 0:  # a mirroring transform flips the winding
                f = f[:, ::-1]
        mat = _material_of(geom, str(geom_name))
        mid = materials.setdefault(mat, len(materials))
        verts.append(v)
        faces.append(f + offset)
        mats.append(np.full(len(f), mid, dtype=np.int32))
        parts.append(np.full(len(f), part_id, dtype=np.int32))
        offset += len(v)
        part_id += 1
    if not faces:
        return (np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros(0, np.int32),
                np.zeros(0, np.int32), (Material("default"),))
    return (np.concatenate(verts), np.concatenate(faces), np.concatenate(mats),
            np.concatenate(parts), tuple(materials))


_PLY_SIZES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2,
              "uint16": 2, "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4, "float32": 4,
              "double": 8, "float64": 8}


def _content_format(head: bytes, size: int) -> str | None:
    """The format the first bytes of a file look like (``"stl" "ply" "off" "glb" "obj"``), or None."""
    if head[:3] == b"ply":
        return "ply"
    if head[:4] == b"glTF":
        return "glb"
    if head.lstrip()[:3].upper() == b"OFF":
        return "off"
    if len(head) >= 84 and size == 84 + 50 * int.from_bytes(head[80:84], "little"):
        return "stl"
    if head.lstrip()[:5].lower() == b"solid":
        return "stl"
    if b"\0" not in head[:1024] and any(ln.lstrip()[:2] in (b"v ", b"f ") for ln in head[:4096].splitlines()):
        return "obj"
    return None


def _wrong_extension_hint(head: bytes, size: int, ext: str) -> str:
    """`` (the content looks like PLY, not .obj: wrong extension?)`` where it does, else ``""``."""
    kind = _content_format(head, size)
    if kind is None or kind == ext or (kind == "glb" and ext == "gltf"):
        return ""
    return f" (the content looks like {kind.upper()}, not .{ext}: wrong extension?)"


def _truncation_hint(path: Path, head: bytes, ext: str, declared: int | None) -> str:
    """A hint for a text mesh file that failed to read: `` (... truncated?)`` or ``""``.
    ``declared``: the face count its header declares, if any."""
    if ext == "stl" and head.lstrip()[:5].lower() == b"solid":
        with open(path, "rb") as fh:
            fh.seek(max(0, path.stat().st_size - 1024))
            if b"endsolid" not in fh.read():
                return " (an ASCII STL without 'endsolid' at its end: truncated?)"
    if ext in ("off", "ply") and declared and b"\0" not in head[:1024]:
        return f" (its header declares {declared:,} faces: truncated?)"
    return ""


def _declared_faces(path: Path, head: bytes, ext: str, size: int) -> int | None:
    """The face count a binary STL, PLY or OFF header declares (None: not known without parsing).

    ``head``: the file's first bytes (64 KiB). Raises :class:`MeshError` for a binary STL or
    binary PLY shorter than its header says (a truncated file), before any parser allocates.
    """
    if ext == "stl" and len(head) >= 84:
        n = int.from_bytes(head[80:84], "little")
        need = 84 + 50 * n
        if size == need:
            return n
        if b"\0" not in head[:1024]:  # text
            if head.lstrip()[:5].lower() == b"solid":
                return None  # ASCII STL
            raise MeshError(f"{path}: cannot read as a mesh: not an STL file (text that does not start "
                            f"with 'solid', and not a binary STL)")
        if size < need:
            raise MeshError(f"{path}: cannot read as a mesh: not a complete binary STL (its header declares "
                            f"{n:,} triangles, {need:,} bytes, but the file has {size:,}: truncated, or "
                            f"not an STL file)")
        return n
    if ext == "glb" and head[:4] == b"glTF" and len(head) >= 12:
        need = int.from_bytes(head[8:12], "little")
        if size < need:
            raise MeshError(f"{path}: cannot read as a mesh: not a complete GLB (its header declares "
                            f"{need:,} bytes, but the file has {size:,}: truncated?)")
        return None
    if ext == "ply" and head[:3] == b"ply":
        end = head.find(b"end_header")
        if end < 0:
            return None
        lines = head[:end].decode("ascii", "replace").splitlines()
        binary = any(ln.startswith("format binary") for ln in lines)
        counts: dict[str, int] = {}
        min_bytes, current, n_current, row = 0, "", 0, 0
        for ln in lines + ["element end 0"]:
            w = ln.split()
            if len(w) == 3 and w[0] == "element":
                min_bytes += n_current * row
                try:
                    current, n_current, row = w[1], int(w[2]), 0
                except ValueError:
                    return None
                counts[current] = n_current
            elif len(w) >= 3 and w[0] == "property":
                if w[1] == "list" and len(w) >= 5:  # count, then at least 3 indices on a face
                    row += _PLY_SIZES.get(w[2], 1) + (3 * _PLY_SIZES.get(w[3], 1) if current == "face" else 0)
                else:
                    row += _PLY_SIZES.get(w[1], 1)
        data = size - (end + len(b"end_header") + 1)
        if binary and data < min_bytes:
            raise MeshError(f"{path}: cannot read as a mesh: not a complete binary PLY (its header declares "
                            f"{counts.get('vertex', 0):,} vertices and {counts.get('face', 0):,} faces, at least "
                            f"{min_bytes:,} bytes of data, but the file has {max(data, 0):,}: truncated?)")
        return counts.get("face")
    if ext == "off":
        words = head[:4096].decode("ascii", "replace").split("\n", 3)
        body = [ln.split("#")[0].split() for ln in words]
        body = [b for b in body if b]
        if body and body[0][0].upper().endswith("OFF"):
            counts_line = body[0][1:] if len(body[0]) > 1 else (body[1] if len(body) > 1 else [])
            if len(counts_line) >= 2 and counts_line[1].isdigit():
                return int(counts_line[1])
    return None


def check_max_faces(name: str, n: int, max_faces: int | None, declared: bool = False) -> None:
    """Raise :class:`MeshError` when ``n`` triangles (of input ``name``) exceed ``max_faces``."""
    if max_faces is not None and n > max_faces:
        how = " (its header says)" if declared else ""
        raise MeshError(f"{name}: {n:,} triangles{how}, more than the limit of {max_faces:,}: raise it "
                        f"with --max-faces N (max_faces= in the API) if the machine has the memory "
                        f"(about 2 GB per million faces)")


def read(source: Any, *, up_axis: str | None = None, max_faces: int | None = MAX_FACES,
         drop_nan: bool = False) -> Mesh:
    """Read ``source`` (a path, a ``trimesh.Trimesh`` or a ``trimesh.Scene``) into a raw,
    uncleaned :class:`Mesh`: every geometry instance flattened with its transform.

    ``max_faces``: refuse inputs with more triangles (None: no limit); checked on the file
    header where the format declares a count (binary STL, PLY, OFF), before parsing.
    ``drop_nan``: drop the faces that use a vertex with NaN or infinite coordinates (noted in
    ``mesh.report.notes``) instead of refusing the mesh.
    Raises :class:`MeshError` for missing, unreadable, truncated, over-limit or non-mesh input.
    """
    import trimesh

    if max_faces is not None and not (isinstance(max_faces, (int, np.integer)) and max_faces >= 1):
        raise OptionError(f"max faces must be a whole number of 1 or more, got {max_faces!r}")
    file_up = "z"
    name = "mesh"
    hint = ""
    if isinstance(source, trimesh.Trimesh):
        scene = trimesh.Scene(source)
    elif isinstance(source, trimesh.Scene):
        scene = source
    elif isinstance(source, (str, os.PathLike)):
        path = Path(source)
        name = path.name
        ext = path.suffix.lower().lstrip(".")
        try:
            if not path.exists():
                raise MeshError(f"{path}: no such file")
            if path.is_dir():
                raise MeshError(f"{path}: is a directory, not a mesh file")
            if not path.is_file():
                raise MeshError(f"{path}: not a regular file (a device, pipe or socket?)")
            if not os.access(path, os.R_OK):
                raise MeshError(f"{path}: permission denied")
            size = path.stat().st_size
            if size == 0:
                raise MeshError(f"{path}: file is empty")
            with open(path, "rb") as fh:
                head = fh.read(65536)
            hint = _wrong_extension_hint(head, size, ext)
            declared = None if hint else _declared_faces(path, head, ext, size)
        except PermissionError:
            raise MeshError(f"{path}: permission denied") from None
        except OSError as exc:
            raise MeshError(f"{path}: cannot read ({exc.strerror or exc})") from None
        if declared is not None:
            check_max_faces(name, declared, max_faces, declared=True)
        file_up = _FORMAT_UP.get(ext, "z")
        try:
            if ext == "obj":  # the OBJ and its MTL decoded alike (lineart.mesh.encoding)
                from lineart.mesh.encoding import load_obj_scene

                scene = load_obj_scene(path, process=False)
            else:
                scene = trimesh.load_scene(str(path), process=False)
        except PermissionError:
            raise MeshError(f"{path}: permission denied") from None
        except Exception as exc:  # noqa: BLE001 - loaders raise anything on bad files
            msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            if isinstance(exc, (KeyError, FileNotFoundError)):  # a file or key the format refers to
                msg = f"missing {msg}"
            hint = hint or _truncation_hint(path, head, ext, declared)
            raise MeshError(f"{path}: cannot read as a mesh ({msg[:200]}){hint}") from None
    else:
        raise MeshError(f"cannot read a mesh from a {type(source).__name__}")
    check_max_faces(name, _scene_face_count(scene), max_faces)
    vertices, faces, face_material, part, materials = _flatten_scene(scene)
    if len(faces) == 0:
        if not hint and isinstance(source, (str, os.PathLike)):
            hint = _truncation_hint(path, head, ext, declared)
        raise MeshError(f"{name}: contains no triangle faces (point cloud, lines or empty scene?){hint}")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise MeshError(f"{name}: face indices out of range")
    bad = ~np.isfinite(vertices).all(axis=1)
    notes: list[str] = []
    if bad.any():
        bad_face = bad[faces].any(axis=1)
        used_bad = int(bad_face.sum())
        if not drop_nan:
            raise MeshError(
                f"{name}: {int(bad.sum())} vertices have NaN or infinite coordinates "
                f"({used_bad} faces use them; drop_nan / --drop-nan drops those faces)"
            )
        if used_bad == len(faces):
            raise MeshError(f"{name}: every face uses a vertex with NaN or infinite coordinates "
                            f"({int(bad.sum())} such vertices): nothing left to draw")
        keep = ~bad_face
        faces, face_material, part = faces[keep], face_material[keep], part[keep]
        vertices = np.where(bad[:, None], 0.0, vertices)  # unused now; keep every array finite
        notes.append(f"dropped {used_bad} faces using {int(bad.sum())} vertices with NaN or infinite coordinates")
    return Mesh(vertices, faces, face_material, part, materials,
                up_axis=(up_axis or file_up), name=name, report=CleanReport(notes=notes))


def _scene_face_count(scene: Any) -> int:
    """Triangles a scene holds, instances counted (what :func:`_flatten_scene` would make)."""
    import trimesh

    n = 0
    for node in scene.graph.nodes_geometry:
        geom = scene.geometry.get(scene.graph[node][1])
        if isinstance(geom, trimesh.Trimesh):
            n += len(geom.faces)
    return n


def load(source: Any, *, up_axis: str | None = None, clean: bool = True,
         tolerances: Tolerances = Tolerances(), max_faces: int | None = MAX_FACES,
         drop_nan: bool = False) -> Mesh:
    """Read and (by default) clean a mesh. See :func:`read` (``max_faces``, ``drop_nan``) and
    :func:`clean_mesh`."""
    mesh = read(source, up_axis=up_axis, max_faces=max_faces, drop_nan=drop_nan)
    return clean_mesh(mesh, tolerances) if clean else mesh


# ====================================================================== cleaning


def _union_find_pairs(n: int, pairs: np.ndarray) -> np.ndarray:
    """Representative (smallest index) of each of ``n`` items joined by ``pairs`` (P, 2)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if len(pairs) == 0:
        return np.arange(n, dtype=np.int64)
    g = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(g, directed=False)
    rep = np.full(labels.max() + 1, n, dtype=np.int64)
    np.minimum.at(rep, labels, np.arange(n, dtype=np.int64))
    return rep[labels]


def _row_hash(rows: np.ndarray) -> np.ndarray:
    """(N, k) float64 -> (N,) uint64 hash of the exact bit patterns (-0.0 counts as 0.0)."""
    bits = np.ascontiguousarray(rows + 0.0).view(np.uint64)
    h = np.full(len(rows), np.uint64(0x9E3779B97F4A7C15))
    mult = np.uint64(0xBF58476D1CE4E5B9)
    for k in range(bits.shape[1]):
        h = (h ^ bits[:, k]) * mult
        h ^= h >> np.uint64(31)
    return h


def _cluster_points(pts: np.ndarray, group: np.ndarray, tol: float) -> np.ndarray:
    """Representative (lowest index) of each point among those of its ``group`` closer than
    ``tol``. ``pts`` (N, 3) float64, ``group`` (N,) int. Exact duplicates are found by hashing,
    near ones by a sweep along x (only points within ``tol`` in x can be within ``tol``),
    checked with a KD-tree. Returns (N,) int64."""
    from scipy.spatial import cKDTree

    n = len(pts)
    rows = np.concatenate([pts, group[:, None].astype(np.float64)], axis=1)
    h = _row_hash(rows)
    order = np.argsort(h)
    same = (h[order[1:]] == h[order[:-1]]) & (rows[order[1:]] == rows[order[:-1]]).all(axis=1)
    pairs = [np.stack([order[:-1][same], order[1:][same]], axis=1)]
    if tol > 0 and n > 1:
        distinct = np.ones(n, dtype=bool)
        distinct[order[1:][same]] = False
        d_idx = np.flatnonzero(distinct)
        xo = d_idx[np.argsort(pts[d_idx, 0])]
        close = np.diff(pts[xo, 0]) <= tol
        if close.any():
            members = np.unique(np.concatenate([xo[:-1][close], xo[1:][close]]))
            near = cKDTree(pts[members]).query_pairs(tol, output_type="ndarray")
            if len(near):
                a, b = members[near[:, 0]], members[near[:, 1]]
                pairs.append(np.stack([a, b], axis=1)[group[a] == group[b]])
    pairs = np.concatenate(pairs)
    return _union_find_pairs(n, pairs) if len(pairs) else np.arange(n, dtype=np.int64)


def _weld(vertices: np.ndarray, faces: np.ndarray, group: np.ndarray, tol: float) -> tuple[np.ndarray, int]:
    """Weld vertices closer than ``tol`` (world units) that are used by faces of one ``group``.

    Returns the new faces (each cluster's lowest original vertex index) and the number of
    vertices merged away. ``group`` (F,) gives each face's part: a vertex shared by two parts
    is welded separately in each (see :func:`_cluster_points`).
    """
    n_v = np.int64(len(vertices))
    vid = faces.reshape(-1)
    if group.min() == group.max():
        used = np.zeros(len(vertices), dtype=bool)
        used[vid] = True
        uv = np.flatnonzero(used)
        ug = np.zeros(len(uv), dtype=np.int64)
        lookup = np.full(len(vertices), -1, dtype=np.int64)
        lookup[uv] = np.arange(len(uv))
        inverse = lookup[vid]
    else:
        key = np.repeat(group.astype(np.int64), 3) * n_v + vid
        ukey, inverse = np.unique(key, return_inverse=True)
        uv, ug = ukey % n_v, ukey // n_v
    root = _cluster_points(vertices[uv], ug, tol)
    new_vid = uv[root][inverse]
    merged = int((root != np.arange(len(root))).sum())  # each cluster keeps its lowest index
    return new_vid.reshape(-1, 3), merged


def _face_keys(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """(F,) int64/uint64 key of each face's vertex set (order-independent)."""
    s = np.sort(faces, axis=1).astype(np.int64)
    if n_vertices < (1 << 21):
        return (s[:, 0] << 42) | (s[:, 1] << 21) | s[:, 2]
    return _row_hash(s.astype(np.float64))


def _drop_bad_faces(vertices: np.ndarray, faces: np.ndarray, area_tol: float,
                    cross: np.ndarray | None = None) -> tuple[np.ndarray, int, int]:
    """Indices of faces to keep: not degenerate (repeated vertex or area <= area_tol) and not a
    duplicate of an earlier face (same vertex set). Returns (keep, n_degenerate, n_duplicate).
    ``cross``: the faces' :func:`face_cross`, if already known."""
    f = faces
    repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
    area2 = _norms(face_cross(vertices, f) if cross is None else cross)
    degenerate = repeated | (area2 <= 2.0 * area_tol)
    keep = np.flatnonzero(~degenerate)
    key = _face_keys(f[keep], len(vertices))
    order = np.argsort(key)
    sk = key[order]
    dup = np.zeros(len(sk), dtype=bool)
    dup[1:] = sk[1:] == sk[:-1]
    if not dup.any():
        return keep, int(degenerate.sum()), 0
    # of each run of equal faces keep the earliest
    run_start = np.flatnonzero(~dup)
    earliest = np.minimum.reduceat(order, run_start)
    unique_keep = keep[np.sort(earliest)]
    return unique_keep, int(degenerate.sum()), int(len(keep) - len(unique_keep))


def _stitch(vertices: np.ndarray, faces: np.ndarray, tol: float,
            topo: "Topology") -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int]:
    """Stitch coincident border edges (within ``tol``, world units) across pieces and parts.

    1. Border vertices closer than ``tol`` that share no edge are merged (lowest index wins).
    2. A border vertex lying within ``tol`` of the interior of a border edge (a T-junction) splits
       the face of that edge: the face becomes a fan around its centroid through every such
       vertex on its sides, so both pieces then share real edges.
    Returns ``(vertices, faces, parent, n_stitched_vertices, n_t_junctions)``: ``vertices`` may
    gain centroids; ``parent`` (F',) gives each output face's input face.
    """
    from scipy.spatial import cKDTree

    parent = np.arange(len(faces), dtype=np.int64)
    border = np.flatnonzero(np.diff(topo.offsets) == 1)
    if len(border) == 0:
        return vertices, faces, parent, 0, 0
    nv = np.int64(len(vertices))
    bverts = np.unique(topo.edges[border])
    tree = cKDTree(vertices[bverts])
    pairs = tree.query_pairs(tol, output_type="ndarray")
    n_stitched = 0
    if len(pairs):
        a, b = bverts[pairs[:, 0]], bverts[pairs[:, 1]]
        # never merge the two ends of an existing edge (that would collapse it)
        pk = np.minimum(a, b) * nv + np.maximum(a, b)
        ok = ~np.isin(pk, topo.edges[:, 0] * nv + topo.edges[:, 1])
        if ok.any():
            root = _union_find_pairs(len(bverts), pairs[ok])
            mapping = np.arange(len(vertices), dtype=np.int64)
            mapping[bverts] = bverts[root]
            n_stitched = int((mapping[bverts] != bverts).sum())
            faces = mapping[faces]
            keep, _, _ = _drop_bad_faces(vertices, faces, 0.0)
            faces, parent = faces[keep], parent[keep]
            topo = build_topology(faces, len(vertices))
            border = np.flatnonzero(np.diff(topo.offsets) == 1)
            if len(border) == 0:
                return vertices, faces, parent, n_stitched, 0
            bverts = np.unique(topo.edges[border])
            tree = cKDTree(vertices[bverts])

    # ---- T-junctions: border vertices on the interior of border edges
    e = topo.edges[border]
    pa, pb = vertices[e[:, 0]], vertices[e[:, 1]]
    mid = 0.5 * (pa + pb)
    half = 0.5 * np.linalg.norm(pb - pa, axis=1)
    cand = tree.query_ball_point(mid, half + tol)
    counts = np.fromiter((len(c) for c in cand), dtype=np.int64, count=len(cand))
    if counts.sum() == 0:
        return vertices, faces, parent, n_stitched, 0
    edge_idx = np.repeat(np.arange(len(border)), counts)
    vert_idx = bverts[np.concatenate([np.asarray(c, dtype=np.int64) for c in cand if len(c)])]
    d = pb[edge_idx] - pa[edge_idx]
    length2 = (d * d).sum(axis=1)
    t = ((vertices[vert_idx] - pa[edge_idx]) * d).sum(axis=1) / np.where(length2 > 0, length2, 1.0)
    closest = pa[edge_idx] + t[:, None] * d
    dist = np.linalg.norm(vertices[vert_idx] - closest, axis=1)
    seg_len = np.sqrt(length2)
    inner = (t * seg_len > tol) & ((1.0 - t) * seg_len > tol) & (dist <= tol)
    f_of = topo.faces[topo.offsets[border]][edge_idx]  # the one face of each border edge
    not_own = ~(faces[f_of] == vert_idx[:, None]).any(axis=1)
    sel = inner & not_own
    if not sel.any():
        return vertices, faces, parent, n_stitched, 0
    edge_idx, vert_idx, t, f_of = edge_idx[sel], vert_idx[sel], t[sel], f_of[sel]
    # side slot k of the face holding this border edge, and the parameter from faces[f, k]
    slot = np.argmax(topo.face_edges[f_of] == border[edge_idx][:, None], axis=1)
    start_v = faces[f_of, slot]
    t_from_start = np.where(start_v == topo.edges[border[edge_idx], 0], t, 1.0 - t)
    split_faces = np.unique(f_of)
    # polygon of each split face: corners (param 0 at their slot) and T-points, in cyclic order
    corner_f = np.repeat(split_faces, 3)
    corner_slot = np.tile(np.arange(3), len(split_faces))
    poly_f = np.concatenate([corner_f, f_of])
    poly_slot = np.concatenate([corner_slot, slot])
    poly_t = np.concatenate([np.zeros(len(corner_f)), t_from_start])
    poly_v = np.concatenate([faces[corner_f, corner_slot], vert_idx])
    order = np.lexsort((poly_t, poly_slot, poly_f))
    poly_f, poly_v = poly_f[order], poly_v[order]
    # a vertex found twice on one side appears once
    dup = np.zeros(len(poly_f), dtype=bool)
    dup[1:] = (poly_f[1:] == poly_f[:-1]) & (poly_v[1:] == poly_v[:-1])
    poly_f, poly_v = poly_f[~dup], poly_v[~dup]
    first = np.ones(len(poly_f), dtype=bool)
    first[1:] = poly_f[1:] != poly_f[:-1]
    start_idx = np.flatnonzero(first)
    nxt = np.arange(1, len(poly_f) + 1)
    nxt[np.append(start_idx[1:], len(poly_f)) - 1] = start_idx  # close each polygon
    centroid_id = len(vertices) + np.searchsorted(split_faces, poly_f)
    centroids = vertices[faces[split_faces]].mean(axis=1)
    new_faces = np.stack([poly_v, poly_v[nxt], centroid_id], axis=1)
    keep_mask = np.ones(len(faces), dtype=bool)
    keep_mask[split_faces] = False
    vertices = np.concatenate([vertices, centroids])
    faces_out = np.concatenate([faces[keep_mask], new_faces])
    parent_out = np.concatenate([parent[keep_mask], parent[poly_f]])
    return vertices, faces_out, parent_out, n_stitched, int(sel.sum())


def _orient(faces: np.ndarray, n_vertices: int, vertices: np.ndarray, topo: "Topology",
            cross: np.ndarray) -> tuple[np.ndarray, int, int, "Topology", tuple[np.ndarray, np.ndarray], np.ndarray]:
    """Make the winding consistent across manifold edges, component by component, and turn
    closed components outward (positive volume). Returns ``(faces, n_flipped, n_inverted,
    topology, (component labels, closed flags), cross)`` for the returned faces; ``cross`` is
    the faces' :func:`face_cross` (negated where a face is flipped)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components

    val = np.diff(topo.offsets)
    manifold = np.flatnonzero(val == 2)
    i0 = topo.offsets[manifold]
    fa, fb = topo.faces[i0], topo.faces[i0 + 1]
    same_dir = topo.forward[i0] == topo.forward[i0 + 1]  # inconsistent pair: one must flip
    n_faces = len(faces)
    flip = np.zeros(n_faces, dtype=bool)
    if same_dir.any():
        # weights 1 (keep) / 2 (flip relative to neighbour); a super-root links every component
        w = np.where(same_dir, 2, 1).astype(np.int8)
        g = coo_matrix((w, (fa, fb)), shape=(n_faces, n_faces)).tocsr()
        g = g + g.T
        _, labels = connected_components(g, directed=False)
        _, roots = np.unique(labels, return_index=True)
        root = n_faces
        rows = np.concatenate([g.tocoo().row, np.full(len(roots), root), roots])
        cols = np.concatenate([g.tocoo().col, roots, np.full(len(roots), root)])
        vals = np.concatenate([g.tocoo().data, np.ones(2 * len(roots), dtype=np.int8)])
        big = coo_matrix((vals, (rows, cols)), shape=(n_faces + 1, n_faces + 1)).tocsr()
        _, pred = breadth_first_order(big, root, directed=False, return_predecessors=True)
        pred = pred.astype(np.int64)
        pred[root] = root
        pred[pred < 0] = root
        child = np.arange(n_faces + 1)
        rel = np.zeros(n_faces + 1, dtype=bool)
        real = (child < n_faces) & (pred < n_faces)
        rel[real] = np.asarray(big[child[real], pred[real]]).reshape(-1) == 2
        # list ranking by pointer jumping: parity relative to the root of each tree
        anc = pred.copy()
        par = rel.copy()
        for _ in range(64):
            if np.all(anc == root):
                break
            par = par ^ par[anc]
            anc = anc[anc]
        flip = par[:n_faces]
        faces = np.where(flip[:, None], faces[:, ::-1], faces)
        cross = np.where(flip[:, None], -cross, cross)
    n_flipped = int(flip.sum())
    # closed components seen from outside: make their signed volume positive
    n_inverted = 0
    topo = build_topology(faces, n_vertices) if n_flipped else topo
    labels, closed = components(topo, n_faces)
    ncomp = int(labels.max()) + 1
    comp_open = np.ones(ncomp, dtype=bool)
    comp_open[labels[closed]] = False
    # signed volume about the centre (no cancellation far from the origin): v0 . (v1 x v2)
    # equals v0 . ((v1 - v0) x (v2 - v0))
    # (the cross product does not change with the centring)
    centre = vertices[faces[:, 0]].mean(axis=0)
    vol = np.einsum("ij,ij->i", vertices[faces[:, 0]] - centre, cross)
    comp_vol = np.bincount(labels, weights=vol, minlength=ncomp)
    invert = (~comp_open) & (comp_vol < 0)
    if invert.any():
        fl = invert[labels]
        faces = np.where(fl[:, None], faces[:, ::-1], faces)
        cross = np.where(fl[:, None], -cross, cross)
        n_inverted = int(invert.sum())
        topo = build_topology(faces, n_vertices)
        labels, closed = components(topo, n_faces)
    return faces, n_flipped, n_inverted, topo, (labels, closed), cross


def clean_mesh(mesh: Mesh, tolerances: Tolerances = Tolerances()) -> Mesh:
    """Return a cleaned copy of ``mesh`` and what changed in ``mesh.report`` (see module doc).

    Steps: weld within parts (``tolerances.weld``); drop degenerate and duplicate faces; stitch
    coincident border edges and T-junctions across pieces and parts (``tolerances.seam``); make
    the winding consistent and closed components outward; drop unused vertices. The topology is
    built once (again only where a step changed the faces) and handed to the new mesh.
    Raises :class:`MeshError` when nothing is left.
    """
    report = CleanReport(notes=list(mesh.report.notes))  # what reading changed (dropped NaN faces)
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    mat = np.asarray(mesh.face_material)
    part = np.asarray(mesh.part)
    used = mesh.used_vertices
    with np.errstate(over="ignore", invalid="ignore"):
        diag = float(np.linalg.norm(used.max(axis=0) - used.min(axis=0)))
    if not diag > 0:
        raise MeshError(f"{mesh.name}: all vertices coincide (zero-size mesh)")
    if not (np.isfinite(diag) and diag < 1e150):
        raise MeshError(f"{mesh.name}: coordinates are too large to compute with (bounding box {diag:.3g} across)")
    weld_tol = tolerances.weld * diag
    faces, report.welded_vertices = _weld(vertices, faces, part, weld_tol)
    area_tol = (1e-6 * weld_tol) ** 2 if weld_tol > 0 else 0.0
    cross = face_cross(vertices, faces)
    keep, report.degenerate_faces, report.duplicate_faces = _drop_bad_faces(vertices, faces, area_tol, cross)
    if len(keep) != len(faces):
        faces, mat, part, cross = faces[keep], mat[keep], part[keep], cross[keep]
    if len(faces) == 0:
        raise MeshError(f"{mesh.name}: nothing left after cleaning (all faces are degenerate)")
    topo = build_topology(faces, len(vertices))
    if tolerances.seam > 0:
        n_before = len(vertices)
        vertices, new_faces, parent, report.stitched_vertices, report.t_junctions = _stitch(
            vertices, faces, tolerances.seam * diag, topo)
        if report.stitched_vertices or report.t_junctions or len(vertices) != n_before:
            faces, mat, part = new_faces, mat[parent], part[parent]
            cross = face_cross(vertices, faces)
            keep, deg2, dup2 = _drop_bad_faces(vertices, faces, area_tol, cross)
            report.degenerate_faces += deg2
            report.duplicate_faces += dup2
            faces, mat, part, cross = faces[keep], mat[keep], part[keep], cross[keep]
            topo = build_topology(faces, len(vertices))
    faces, report.flipped_faces, report.inverted_components, topo, comps, cross = _orient(
        faces, len(vertices), vertices, topo, cross)
    # compact vertices (drop the unused ones); the renumbering keeps order, so the topology's
    # sorted edges stay sorted and only need their ids mapped
    used_mask = np.zeros(len(vertices), dtype=bool)
    used_mask[faces.reshape(-1)] = True
    if used_mask.all():
        new_vertices, new_faces = vertices, faces
    else:
        remap = np.cumsum(used_mask) - 1
        new_vertices, new_faces = vertices[used_mask], remap[faces]
        topo = Topology(edges=_readonly(remap[topo.edges]), offsets=topo.offsets, faces=topo.faces,
                        forward=topo.forward, face_edges=topo.face_edges)
    out = Mesh(new_vertices, new_faces, mat, part, mesh.materials,
               up_axis=mesh.up_axis, name=mesh.name, report=report)
    out.__dict__["_topology"] = topo  # pre-fill the cached properties
    out.__dict__["_components"] = comps
    out.__dict__["_face_cross"] = _readonly(cross)
    return out
