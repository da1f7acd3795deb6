"""Every mesh format lineart claims to read (OBJ/MTL in any encoding, PLY, STL, OFF, GLB, glTF),
read as the base install reads them: the shared meshes with the triangle counts their manifest
gives, and text files that are not UTF-8."""

from __future__ import annotations

import codecs
import os
import re
import sys
from importlib import metadata

import numpy as np
import pytest
import trimesh

import lineart
from lineart.mesh.encoding import decode_text, load_obj_scene

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import DATA, shared_meshes

LINES = ("silhouette", "border", "crease", "material", "intersection")


def _manifest_triangles() -> dict[str, int]:
    """``file -> triangles`` from the table of tests/data/MANIFEST.md."""
    rows = re.findall(r"^\| `([^`]+)` \| [^|]+ \| ([0-9,]+) \|", (DATA / "MANIFEST.md").read_text("utf-8"), re.M)
    return {name: int(count.replace(",", "")) for name, count in rows}


def test_manifest_lists_every_shared_mesh():
    assert sorted(_manifest_triangles()) == sorted(shared_meshes())
    assert len(shared_meshes()) == 10


@pytest.mark.parametrize("name", shared_meshes())
def test_shared_mesh_reads_all_its_triangles(name):
    mesh = lineart.load(DATA / name, clean=False)
    assert mesh.n_faces == _manifest_triangles()[name]
    assert np.isfinite(mesh.vertices).all()
    assert mesh.faces.min() == 0 and mesh.faces.max() == len(mesh.vertices) - 1


@pytest.mark.parametrize("name", ["nut.ply", "openscad_example001.stl", "pinion.off", "yxa.glb", "regr01/regr01.obj"])
def test_each_format_renders_lines(name):
    drawing = lineart.render(DATA / name, size=(256, 256))
    assert sum(len(drawing.paths(layer)) for layer in LINES if layer in drawing.layer_names) > 0
    assert drawing.svg_string().count("<path") > 0


def test_base_install_requires_charset_normalizer():
    """trimesh decodes OFF and ASCII STL text that is not UTF-8 with charset-normalizer, and
    nothing else in the base install brings it: lineart must (no extra marker)."""
    base = [r for r in metadata.requires("lineart") or [] if "extra ==" not in r]
    assert any(re.match(r"charset[-_]normalizer\b", r, re.I) for r in base), base


# ------------------------------------------------------------------------- OBJ and MTL text

REGR01_COLORS = {  # Kd of regr01.mtl
    "Base": (0.2, 0.2, 0.2),
    "Door": (0.8, 0.6, 0.4),
    "Floor": (0.9, 0.9, 0.7),
    "Rafter": (0.8, 0.5, 0.2),
    "Ridging": (0.4, 0.3, 0.3),
    "Sill": (0.2, 0.2, 0.2),
    "Site": (0.5, 0.7, 0.4),
    "Roof": (0.9, 0.9, 0.6),
    "Terraindæk": (0.4, 0.3, 0.3),
    "Wall-inner": (0.8, 0.7, 0.5),
    "Wall-out": (0.5, 0.0, 0.0),
    "Windows": (0.6, 0.7, 0.8),
}


def _materials(mesh: lineart.Mesh) -> dict[str, tuple[float, ...]]:
    return {m.name: tuple(round(c, 2) for c in m.color) for m in mesh.materials}


def test_latin1_obj_and_mtl_match_their_material_names():
    """regr01's OBJ and MTL are Latin-1 (``usemtl Terraindæk``): both decode alike, so every
    group finds its material and none falls back to the default grey."""
    assert b"usemtl Terraind\xe6k" in (DATA / "regr01" / "regr01.obj").read_bytes()
    mesh = lineart.load(DATA / "regr01" / "regr01.obj", clean=False)
    assert _materials(mesh) == REGR01_COLORS
    terrain = [m.name for m in mesh.materials].index("Terraindæk")
    assert int((mesh.face_material == terrain).sum()) == 68  # the 'Terraindæk' group's triangles


@pytest.mark.parametrize("encoding", ["utf-8", "utf-8-sig", "utf-16", "cp1252", "latin-1"])
def test_obj_and_mtl_in_any_encoding_read_the_same(tmp_path, encoding):
    src = DATA / "regr01"
    for name in ("regr01.obj", "regr01.mtl"):
        text = (src / name).read_bytes().decode("latin-1")
        (tmp_path / name).write_bytes(text.encode(encoding))
    if encoding == "utf-16":
        assert (tmp_path / "regr01.obj").read_bytes()[:2] in (codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)
    reference = lineart.load(src / "regr01.obj", clean=False)
    mesh = lineart.load(tmp_path / "regr01.obj", clean=False)
    assert _materials(mesh) == REGR01_COLORS
    assert np.array_equal(mesh.vertices, reference.vertices)
    assert np.array_equal(mesh.faces, reference.faces)
    assert np.array_equal(mesh.face_material, reference.face_material)


@pytest.mark.parametrize(
    "data, text",
    [
        (b"usemtl Terraind\xc3\xa6k", "usemtl Terraindæk"),  # UTF-8
        (codecs.BOM_UTF8 + b"v 1 2 3", "v 1 2 3"),  # UTF-8, byte-order mark dropped
        ("g \u2603".encode("utf-16"), "g \u2603"),  # UTF-16 with its mark
        (b"# \x93Max2Obj\x94 \x80 Terraind\xe6k", "# \u201cMax2Obj\u201d \u20ac Terraindæk"),  # cp1252
        (b"# \x81\x8d\xe6", "# \x81\x8d\xe6"),  # bytes cp1252 lacks: Latin-1
        (b"\xff\xfe\x00", "\xff\xfe\x00"),  # a broken mark: Latin-1 text
    ],
)
def test_decode_text(data, text):
    assert decode_text(data) == text


def test_textured_obj_keeps_its_texture_bytes(tmp_path):
    """Only .mtl files are re-decoded: a texture named by map_Kd reaches trimesh unchanged
    (a Latin-1 material name and a PNG texture in one OBJ)."""
    from PIL import Image

    Image.new("RGB", (2, 2), (255, 0, 0)).save(tmp_path / "red.png")
    (tmp_path / "t.mtl").write_bytes(b"newmtl R\xf8d\nKd 1 0 0\nmap_Kd red.png\n")
    (tmp_path / "t.obj").write_bytes(
        b"mtllib t.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl R\xf8d\nf 1/1 2/2 3/3\n"
    )
    mesh = lineart.load(tmp_path / "t.obj", clean=False)
    assert [(m.name, m.color) for m in mesh.materials] == [("Rød", (1.0, 0.0, 0.0))]
    assert mesh.n_faces == 1
    geom = next(iter(load_obj_scene(tmp_path / "t.obj").geometry.values()))
    assert np.asarray(geom.visual.material.image).shape[:2] == (2, 2)  # the PNG was decoded


# ------------------------------------------------------------------- STL, OFF, glTF variants


def test_binary_stl_with_a_non_utf8_header(tmp_path):
    """Binary STL headers are 80 free bytes (often a CAD tool's binary colour record), not text."""
    mesh = trimesh.load_mesh(DATA / "openscad_example001.stl")
    data = bytearray(mesh.export(file_type="stl"))
    data[:80] = (b"COLOR=\xff\xfe\x80\x00 MATERIAL=\xe6\xf8\xe5 " + bytes(range(200, 256)))[:80]
    (tmp_path / "binary.stl").write_bytes(bytes(data))
    assert lineart.load(tmp_path / "binary.stl", clean=False).n_faces == 1264


def test_ascii_stl_and_off_with_latin1_text(tmp_path):
    """trimesh decodes OFF and ASCII STL text that is not UTF-8 with charset-normalizer."""
    stl = (DATA / "openscad_example001.stl").read_bytes()
    assert stl.startswith(b"solid ")
    first = stl.index(b"\n")
    (tmp_path / "latin1.stl").write_bytes(b"solid Tr\xe6kasse" + stl[first:])
    assert lineart.load(tmp_path / "latin1.stl", clean=False).n_faces == 1264
    off = (DATA / "pinion.off").read_bytes()
    (tmp_path / "latin1.off").write_bytes(off.replace(b"\n", b"\n# tandhjul, m\xe6rket\n", 1))
    assert lineart.load(tmp_path / "latin1.off", clean=False).n_faces == 1300


def test_gltf_with_external_buffers(tmp_path):
    files = trimesh.load_mesh(DATA / "nut.ply").export(file_type="gltf")
    assert any(name.endswith(".bin") for name in files)  # JSON plus separate buffer files
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    gltf = lineart.load(tmp_path / "model.gltf", clean=False)
    ply = lineart.load(DATA / "nut.ply", clean=False)
    assert gltf.n_faces == 1046 and gltf.up_axis == "y"
    assert np.allclose(np.sort(gltf.vertices, axis=0), np.sort(ply.vertices, axis=0), atol=1e-6)
    assert sum(len(lineart.render(gltf, size=(256, 256)).paths(n)) for n in ("silhouette", "crease")) > 0
