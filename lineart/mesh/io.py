"""Reading meshes: any mesh or scene trimesh reads, flattened into one raw :class:`Mesh`
(every geometry instance with its transform), with format sniffing, header checks (truncated
files, over-limit face counts) and one clear :class:`MeshError` per bad input.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from lineart.core.errors import MeshError, OptionError
from lineart.mesh.model import DEFAULT_COLOR, MAX_FACES, CleanReport, Material, Mesh, Tolerances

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


def _flatten_scene(
    scene: Any, copy: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple[Material, ...]]:
    """Every geometry instance of ``scene`` with its transform, as one set of arrays:
    ``(vertices, faces, face_material, part, materials)``. ``copy=False``: a scene of one
    untransformed geometry hands over its own arrays (for a scene nothing else holds)."""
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
        faces.append(f + offset if offset else f)
        mats.append(np.full(len(f), mid, dtype=np.int32))
        parts.append(np.full(len(f), part_id, dtype=np.int32))
        offset += len(v)
        part_id += 1
    if not faces:
        return (
            np.zeros((0, 3)),
            np.zeros((0, 3), np.int64),
            np.zeros(0, np.int32),
            np.zeros(0, np.int32),
            (Material("default"),),
        )
    if len(faces) == 1 and not copy:
        return verts[0], faces[0], mats[0], parts[0], tuple(materials)
    return (np.concatenate(verts), np.concatenate(faces), np.concatenate(mats), np.concatenate(parts), tuple(materials))


_PLY_SIZES = {
    "char": 1,
    "uchar": 1,
    "int8": 1,
    "uint8": 1,
    "short": 2,
    "ushort": 2,
    "int16": 2,
    "uint16": 2,
    "int": 4,
    "uint": 4,
    "int32": 4,
    "uint32": 4,
    "float": 4,
    "float32": 4,
    "double": 8,
    "float64": 8,
}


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
            raise MeshError(
                f"{path}: cannot read as a mesh: not an STL file (text that does not start "
                f"with 'solid', and not a binary STL)"
            )
        if size < need:
            raise MeshError(
                f"{path}: cannot read as a mesh: not a complete binary STL (its header declares "
                f"{n:,} triangles, {need:,} bytes, but the file has {size:,}: truncated, or "
                f"not an STL file)"
            )
        return n
    if ext == "glb" and head[:4] == b"glTF" and len(head) >= 12:
        need = int.from_bytes(head[8:12], "little")
        if size < need:
            raise MeshError(
                f"{path}: cannot read as a mesh: not a complete GLB (its header declares "
                f"{need:,} bytes, but the file has {size:,}: truncated?)"
            )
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
            raise MeshError(
                f"{path}: cannot read as a mesh: not a complete binary PLY (its header declares "
                f"{counts.get('vertex', 0):,} vertices and {counts.get('face', 0):,} faces, at least "
                f"{min_bytes:,} bytes of data, but the file has {max(data, 0):,}: truncated?)"
            )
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
        raise MeshError(
            f"{name}: {n:,} triangles{how}, more than the limit of {max_faces:,}: raise it "
            f"with --max-faces N (max_faces= in the API) if the machine has the memory "
            f"(about 2 GB per million faces)"
        )


def read(source: Any, *, up_axis: str | None = None, max_faces: int | None = MAX_FACES, drop_nan: bool = False) -> Mesh:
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
    from_file = isinstance(source, (str, os.PathLike))  # a scene read here is ours alone: no copy
    vertices, faces, face_material, part, materials = _flatten_scene(scene, copy=not from_file)
    if len(faces) == 0:
        if not hint and isinstance(source, (str, os.PathLike)):
            hint = _truncation_hint(path, head, ext, declared)
        raise MeshError(f"{name}: contains no triangle faces (point cloud, lines or empty scene?){hint}")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise MeshError(f"{name}: face indices out of range")
    notes: list[str] = []
    # a finite sum proves every coordinate finite (one NaN or infinity makes it NaN or infinite)
    bad = None if np.isfinite(vertices.sum()) else ~np.isfinite(vertices).all(axis=1)
    if bad is not None and bad.any():
        bad_face = bad[faces].any(axis=1)
        used_bad = int(bad_face.sum())
        if not drop_nan:
            raise MeshError(
                f"{name}: {int(bad.sum())} vertices have NaN or infinite coordinates "
                f"({used_bad} faces use them; drop_nan / --drop-nan drops those faces)"
            )
        if used_bad == len(faces):
            raise MeshError(
                f"{name}: every face uses a vertex with NaN or infinite coordinates "
                f"({int(bad.sum())} such vertices): nothing left to draw"
            )
        keep = ~bad_face
        faces, face_material, part = faces[keep], face_material[keep], part[keep]
        vertices = np.where(bad[:, None], 0.0, vertices)  # unused now; keep every array finite
        notes.append(f"dropped {used_bad} faces using {int(bad.sum())} vertices with NaN or infinite coordinates")
    return Mesh(
        vertices,
        faces,
        face_material,
        part,
        materials,
        up_axis=(up_axis or file_up),
        name=name,
        report=CleanReport(notes=notes),
    )


def _scene_face_count(scene: Any) -> int:
    """Triangles a scene holds, instances counted (what :func:`_flatten_scene` would make)."""
    import trimesh

    n = 0
    for node in scene.graph.nodes_geometry:
        geom = scene.geometry.get(scene.graph[node][1])
        if isinstance(geom, trimesh.Trimesh):
            n += len(geom.faces)
    return n


def load(
    source: Any,
    *,
    up_axis: str | None = None,
    clean: bool = True,
    tolerances: Tolerances = Tolerances(),
    max_faces: int | None = MAX_FACES,
    drop_nan: bool = False,
) -> Mesh:
    """Read and (by default) clean a mesh. See :func:`read` (``max_faces``, ``drop_nan``) and
    :func:`clean_mesh`."""
    from lineart.mesh.clean import clean_mesh

    mesh = read(source, up_axis=up_axis, max_faces=max_faces, drop_nan=drop_nan)
    return clean_mesh(mesh, tolerances) if clean else mesh
