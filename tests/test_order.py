"""Spatial order (lineart.mesh.order): a large mesh in no spatial order is renumbered into one
before cleaning, with the same triangles (corners, winding, material and part); a mesh already in
order, or small, is left as it is."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lineart.mesh.clean import clean_mesh
from lineart.mesh.io import read
from lineart.mesh.model import Mesh
from lineart.mesh.order import INCOHERENT_STEP, ORDER_MIN_FACES, order_step, spatially_ordered

DATA = Path(__file__).parent / "data"


def _shuffled(mesh: Mesh, seed: int = 7) -> Mesh:
    """``mesh`` with its vertices and faces in a random order (each face's corners rotated by a
    random step, so the winding is the same)."""
    rng = np.random.default_rng(seed)
    by_vertex = rng.permutation(len(mesh.vertices))
    new_index = np.empty_like(by_vertex)
    new_index[by_vertex] = np.arange(len(by_vertex))
    by_face = rng.permutation(mesh.n_faces)
    faces = new_index[mesh.faces][by_face]
    step = rng.integers(0, 3, len(faces))
    faces = np.stack([faces[np.arange(len(faces)), (step + k) % 3] for k in range(3)], axis=1)
    return Mesh(
        mesh.vertices[by_vertex],
        faces,
        mesh.face_material[by_face],
        mesh.part[by_face],
        mesh.materials,
        up_axis=mesh.up_axis,
        name=mesh.name,
        report=mesh.report,
    )


def _triangles(mesh: Mesh) -> np.ndarray:
    """(F, 11) rows: each face's corner coordinates from its lexicographically smallest cyclic
    rotation (the winding kept), then its material and part; rows sorted."""
    corners = mesh.vertices[mesh.faces]  # (F, 3, 3)
    rotations = np.stack([np.roll(corners, -k, axis=1).reshape(len(corners), 9) for k in range(3)])
    flat = rotations.reshape(-1, 9)
    rank = np.empty(len(flat), dtype=np.int64)
    rank[np.lexsort(flat.T[::-1])] = np.arange(len(flat))
    best = rank.reshape(3, -1).argmin(axis=0)
    rows = np.column_stack(
        [rotations[best, np.arange(len(corners))], mesh.face_material.astype(float), mesh.part.astype(float)]
    )
    return rows[np.lexsort(rows.T[::-1])]


@pytest.fixture(scope="module")
def scan() -> Mesh:
    mesh = read(DATA / "yxa.glb")  # a 115,712-face scan, in a spatial order as the file has it
    assert mesh.n_faces >= ORDER_MIN_FACES
    return mesh


def test_a_mesh_in_order_is_left_as_it_is(scan: Mesh) -> None:
    assert order_step(scan) < INCOHERENT_STEP / 10
    assert spatially_ordered(scan) is scan


def test_a_small_mesh_is_left_as_it_is() -> None:
    small = read(DATA / "blobby-shuffled.off")  # shuffled, but 4,050 faces
    assert small.n_faces < ORDER_MIN_FACES and order_step(small) > INCOHERENT_STEP
    assert spatially_ordered(small) is small


def test_a_shuffled_mesh_is_renumbered_with_the_same_triangles(scan: Mesh) -> None:
    shuffled = _shuffled(scan)
    assert order_step(shuffled) > 4 * INCOHERENT_STEP
    ordered = spatially_ordered(shuffled)
    assert ordered is not shuffled
    assert order_step(ordered) <= INCOHERENT_STEP
    assert ordered.n_faces == scan.n_faces and len(ordered.vertices) == len(scan.vertices)
    np.testing.assert_array_equal(_triangles(ordered), _triangles(shuffled))
    np.testing.assert_array_equal(_triangles(ordered), _triangles(scan))
    again = spatially_ordered(_shuffled(scan))  # deterministic
    np.testing.assert_array_equal(again.faces, ordered.faces)
    np.testing.assert_array_equal(again.vertices, ordered.vertices)


def test_cleaning_a_shuffled_mesh_gives_the_cleaning_and_the_lines_of_the_ordered_one(scan: Mesh) -> None:
    """Cleaning renumbers first: the cleaned mesh is in order, with the same report and the same
    lines. (Which of two welded vertices stands for both follows the numbering, so the cleaned
    coordinates may differ within the weld tolerance: the triangles are compared before.)"""
    import lineart

    clean_scan, clean_shuffled = clean_mesh(scan), clean_mesh(_shuffled(scan))
    assert order_step(clean_shuffled) <= INCOHERENT_STEP
    assert clean_shuffled.report == clean_scan.report
    assert clean_shuffled.n_faces == clean_scan.n_faces and len(clean_shuffled.vertices) == len(clean_scan.vertices)
    a = lineart.Renderer(clean_scan).render(view="iso", size=(400, 300))
    b = lineart.Renderer(clean_shuffled).render(view="iso", size=(400, 300))
    counts_a, counts_b = dict(a.stats["edge_counts"]), dict(b.stats["edge_counts"])
    # folds are decided by rays at grazing angles, within a hair of the weld: the welded
    # vertices' coordinates (see above) move a few of them
    fold_a, fold_b = counts_a.pop("fold"), counts_b.pop("fold")
    assert counts_a == counts_b and counts_a["border"] > 0 and counts_a["silhouette"] > 0
    assert abs(fold_a - fold_b) <= 0.01 * fold_a
