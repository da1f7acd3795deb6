"""Loading, flattening and cleaning meshes; topology."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import trimesh

import lineart
from lineart.core.errors import MeshError
from lineart.mesh.io import load, read
from lineart.mesh.model import Tolerances, build_topology

DATA = Path(__file__).parent / "data"


def soup(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The same surface as an unindexed triangle soup (as STL files are)."""
    v = mesh.vertices[mesh.faces].reshape(-1, 3)
    return trimesh.Trimesh(v, np.arange(len(v)).reshape(-1, 3), process=False)


def test_stl_soup_is_welded(tmp_path):
    p = tmp_path / "cube.stl"
    trimesh.creation.box().export(p)
    raw = read(p)
    assert len(raw.vertices) == 36
    m = load(p)
    assert m.n_faces == 12
    assert len(np.unique(m.faces)) == 8
    assert len(m.edges) == 18
    s = m.summary()
    assert s["watertight"] and s["border_edges"] == 0 and s["non_manifold_edges"] == 0
    assert m.report.welded_vertices == 28


def test_shared_stl_becomes_watertight():
    m = load(DATA / "openscad_example001.stl")
    s = m.summary()
    assert s["watertight"]
    assert s["faces"] == 1264


def test_topology_csr_and_valence():
    m = load(trimesh.creation.box())
    assert m.edge_face_offsets[-1] == 3 * m.n_faces
    assert (m.edge_valence == 2).all()
    # every face edge refers back to the face
    for f in range(m.n_faces):
        for k in range(3):
            e = m.face_edges[f, k]
            assert f in m.edge_faces[m.edge_face_offsets[e] : m.edge_face_offsets[e + 1]]
            assert set(m.edges[e]) == {m.faces[f, k], m.faces[f, (k + 1) % 3]}
    # arrays are read-only
    with pytest.raises(ValueError, match="read-only"):
        m.vertices[0, 0] = 1.0


def test_non_manifold_edges_are_detected():
    # a floor made of two quads meeting along x = 0, and a wall standing on that line
    v = np.array(
        [[-1, -1, 0], [0, -1, 0], [0, 1, 0], [-1, 1, 0], [1, -1, 0], [1, 1, 0], [0, -1, 1], [0, 1, 1]], dtype=float
    )
    f = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2], [1, 2, 7], [1, 7, 6]])
    m = load(trimesh.Trimesh(v, f, process=False))
    val = m.edge_valence
    e = np.flatnonzero((m.edges == [1, 2]).all(axis=1))[0]
    assert val[e] == 3  # floor left, floor right, wall
    assert m.summary()["non_manifold_edges"] == 1


def test_degenerate_and_duplicate_faces_are_dropped():
    box = trimesh.creation.box()
    v = np.vstack([box.vertices, [[5, 5, 5]]])
    f = np.vstack([box.faces, box.faces[:2], box.faces[3:4, ::-1], [[0, 0, 1]], [[0, 1, 1]]])
    m = load(trimesh.Trimesh(v, f, process=False))
    assert m.n_faces == 12
    assert m.report.duplicate_faces == 3
    assert m.report.degenerate_faces == 2


def test_collinear_face_is_degenerate():
    v = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]], dtype=float)
    m = load(trimesh.Trimesh(v, [[0, 1, 2], [0, 1, 3]], process=False))
    assert m.n_faces == 1


def test_inconsistent_winding_is_fixed():
    m = load(DATA / "blobby-shuffled.off")
    assert m.report.flipped_faces > 1000
    s = m.summary()
    assert s["watertight"]
    # closed and outward: positive volume
    v = m.vertices[m.faces] - m.vertices.mean(axis=0)
    assert np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() > 0


def test_inside_out_closed_mesh_is_turned_outward():
    box = trimesh.creation.box()
    m = load(trimesh.Trimesh(box.vertices, box.faces[:, ::-1], process=False))
    assert m.report.inverted_components == 1
    centre = m.vertices.mean(axis=0)
    out = m.vertices[m.faces].mean(axis=1) - centre
    assert (np.einsum("ij,ij->i", m.face_normals, out) > 0).all()


def _two_patches(gap: float, t_junction: bool) -> trimesh.Trimesh:
    """Two coplanar patches meeting along x = 0 (separate vertices), the right one moved by
    ``gap`` in x; with ``t_junction`` the right patch has an extra vertex on the seam."""
    left_v = np.array([[-1, -1, 0], [0, -1, 0], [0, 1, 0], [-1, 1, 0]], dtype=float)
    left_f = [[0, 1, 2], [0, 2, 3]]
    if t_junction:
        right_v = np.array([[0, -1, 0], [1, -1, 0], [1, 1, 0], [0, 1, 0], [0, 0, 0]], dtype=float)
        right_f = [[4, 0, 1], [4, 1, 2], [4, 2, 3]]
    else:
        right_v = np.array([[0, -1, 0], [1, -1, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
        right_f = [[0, 1, 2], [0, 2, 3]]
    right_v = right_v + [gap, 0, 0]
    v = np.vstack([left_v, right_v])
    f = np.vstack([left_f, np.asarray(right_f) + len(left_v)])
    return trimesh.Trimesh(v, f, process=False)


@pytest.mark.parametrize("t_junction", [False, True])
def test_seams_are_stitched(t_junction):
    diag = np.sqrt(2**2 + 2**2)
    tm = _two_patches(gap=2e-4 * diag, t_junction=t_junction)
    m = load(tm)
    # only the outer rectangle remains a border: 6 border edges (or 7 with the split side)
    val = m.edge_valence
    border = m.edges[val == 1]
    mids = m.vertices[border].mean(axis=1)
    assert not np.any(np.abs(mids[:, 0]) < 1e-3), "the seam must not stay a border"
    if t_junction:
        assert m.report.t_junctions == 1
    # and nothing is drawn on the seam (a flat plane from above shows only its outline)
    d = lineart.render(m, view="top", size=(200, 200))
    assert len(d.paths("border")) == 1 and d.paths("border").closed[0]
    assert len(d.paths("crease")) == 0


def test_gap_larger_than_tolerance_stays_open():
    diag = np.sqrt(8.0)
    m = load(_two_patches(gap=2e-3 * diag, t_junction=False))
    assert (m.edge_valence == 1).sum() == 8
    m = load(_two_patches(gap=2e-3 * diag, t_junction=False), tolerances=Tolerances(seam=5e-3))
    assert (m.edge_valence == 1).sum() == 6


def test_tolerances_are_relative_to_model_size():
    # a model 1e-6 across whose vertices are 1e-9 apart: distinct, must not be welded
    box = trimesh.creation.box(extents=[1e-6, 1e-6, 1e-6])
    m = load(box)
    assert len(np.unique(m.faces)) == 8
    tiny = trimesh.creation.icosphere(3, radius=1e-6)
    m = load(tiny)
    assert len(np.unique(m.faces)) == len(tiny.vertices)
    assert m.summary()["watertight"]


def test_scene_with_transforms_and_materials(tmp_path):
    a = trimesh.creation.box()
    a.visual = trimesh.visual.TextureVisuals(
        material=trimesh.visual.material.PBRMaterial(name="red", baseColorFactor=[255, 0, 0, 255])
    )
    b = trimesh.creation.box()
    b.visual = trimesh.visual.TextureVisuals(
        material=trimesh.visual.material.PBRMaterial(name="blue", baseColorFactor=[0, 0, 255, 255])
    )
    scene = trimesh.Scene()
    scene.add_geometry(a, node_name="a", transform=trimesh.transformations.translation_matrix([5, 0, 0]))
    scene.add_geometry(b, node_name="b")
    p = tmp_path / "two.glb"
    scene.export(p)
    m = load(p)
    assert m.up_axis == "y"
    assert m.n_faces == 24
    assert sorted(np.unique(m.part).tolist()) == [0, 1]
    names = {mat.name: mat.color for mat in m.materials}
    assert names["red"] == (1.0, 0.0, 0.0) and names["blue"] == (0.0, 0.0, 1.0)
    # the translated box is at x = 5
    red = next(i for i, mat in enumerate(m.materials) if mat.name == "red")
    xs = m.vertices[m.faces[m.face_material == red]][:, :, 0]
    assert xs.min() == pytest.approx(4.5) and xs.max() == pytest.approx(5.5)


def test_obj_with_materials():
    m = load(DATA / "regr01" / "regr01.obj")
    assert m.up_axis == "y"
    assert len(m.materials) == 12
    assert len(np.unique(m.face_material)) == 12


def test_mirroring_transform_keeps_outward_winding():
    box = trimesh.creation.box()
    scene = trimesh.Scene()
    scene.add_geometry(box, node_name="m", transform=np.diag([-1.0, 1, 1, 1]))
    m = load(scene)
    assert m.report.inverted_components == 0
    out = m.vertices[m.faces].mean(axis=1) - m.vertices.mean(axis=0)
    assert (np.einsum("ij,ij->i", m.face_normals, out) > 0).all()


@pytest.mark.parametrize(
    "content, msg",
    [
        (None, "no such file"),
        (b"", "file is empty"),
        (os.urandom(2048), "cannot read|no triangle faces"),
        (b"solid x\nendsolid x\n", "no triangle faces"),
    ],
)
def test_bad_files(tmp_path, content, msg):
    p = tmp_path / "bad.stl"
    if content is not None:
        p.write_bytes(content)
    with pytest.raises(MeshError, match=msg):
        load(p)


def test_directory_and_point_cloud(tmp_path):
    with pytest.raises(MeshError, match="directory"):
        load(tmp_path)
    pc = tmp_path / "points.ply"
    trimesh.PointCloud(np.random.default_rng(0).normal(size=(50, 3))).export(pc)
    with pytest.raises(MeshError, match="no triangle faces"):
        load(pc)


def test_nan_coordinates_are_refused():
    box = trimesh.creation.box()
    v = box.vertices.copy()
    v[3] = np.nan
    with pytest.raises(MeshError, match="1 vertices have NaN"):
        load(trimesh.Trimesh(v, box.faces, process=False))


def test_all_degenerate_is_an_error():
    v = np.zeros((3, 3))
    with pytest.raises(MeshError):
        load(trimesh.Trimesh(v, [[0, 1, 2]], process=False))


def test_build_topology_matches_bruteforce():
    m = trimesh.creation.icosphere(2)
    t = build_topology(m.faces, len(m.vertices))
    brute = {tuple(sorted(e)) for f in m.faces for e in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0]))}
    assert {tuple(e) for e in t.edges.tolist()} == brute
    assert (np.diff(t.offsets) == 2).all()
