"""Cleaning's fast path and its second thread, and the blocked topology passes (issue 16)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from common import DATA, reference_topology, shared_meshes

import lineart.mesh.clean as clean
import lineart.mesh.topology as topology
from lineart.core.threads import Background
from lineart.mesh.clean import clean_mesh
from lineart.mesh.io import read
from lineart.mesh.model import Mesh


def _variants(m: Mesh) -> dict[str, Mesh]:
    """The mesh as read, with some faces flipped, with doubled faces, with a hole, and as a soup
    (every corner its own vertex, as STL files store them)."""

    def remade(faces: np.ndarray, rows: np.ndarray) -> Mesh:
        return Mesh(m.vertices, faces, m.face_material[rows], m.part[rows], m.materials, up_axis=m.up_axis, name=m.name)

    n = m.n_faces
    flipped = np.array(m.faces)
    flipped[::7] = flipped[::7, ::-1]
    doubled = np.concatenate([np.arange(n), np.arange(5)])
    holed = np.arange(n // 10, n)
    return {
        "as read": m,
        "flipped": remade(flipped, np.arange(n)),
        "doubled": remade(m.faces[doubled], doubled),
        "holed": remade(m.faces[holed], holed),
        "soup": Mesh(
            m.vertices[m.faces.reshape(-1)],
            np.arange(3 * n).reshape(-1, 3),
            m.face_material,
            m.part,
            m.materials,
            up_axis=m.up_axis,
            name=m.name,
        ),
    }


def _arrays(m: Mesh) -> dict[str, np.ndarray]:
    t = m._topology
    labels, closed = m._components
    return {
        "vertices": m.vertices,
        "faces": m.faces,
        "face_material": m.face_material,
        "part": m.part,
        "edges": t.edges,
        "offsets": t.offsets,
        "edge_faces": t.faces,
        "forward": t.forward,
        "face_edges": t.face_edges,
        "labels": labels,
        "closed": closed,
        "cross": m.face_cross,
    }


@pytest.mark.parametrize("name", shared_meshes())
def test_the_second_thread_gives_the_serial_arrays(name, monkeypatch):
    """With two threads the topology of the faces as read is built beside welding (unless the
    corners repeat: more vertices than faces), or that of the welded faces beside the face
    pass, and used when no face is degenerate: every array and the report are those of the
    serial clean, on every shared mesh (clean, flipped, doubled, holed, a soup)."""
    monkeypatch.setattr(clean, "PARALLEL_FACES", 1)  # small meshes take the threaded path too
    started = []
    real = clean.Background

    def recording(fn, *args, start):
        started.append(start)
        return real(fn, *args, start=start)

    monkeypatch.setattr(clean, "Background", recording)
    for label, m in _variants(read(DATA / name)).items():
        started.clear()
        serial = clean_mesh(m, threads=1)
        assert started and not any(started), label  # one thread: nothing beside
        started.clear()
        threaded = clean_mesh(m, threads=2)
        dense = len(m.vertices) > m.n_faces
        welded = serial.report.welded_vertices > 0
        # the faces as given (not for a soup), then the welded faces (when something welded)
        assert started == [not dense] + ([True] if welded else []), label
        assert str(threaded.report) == str(serial.report), label
        a, b = _arrays(serial), _arrays(threaded)
        for key in a:
            assert a[key].dtype == b[key].dtype and np.array_equal(a[key], b[key]), (label, key)


def test_a_clean_mesh_builds_its_topology_and_components_once(monkeypatch):
    """An already clean mesh: one topology build, one component search, and they are the ones
    the cleaned mesh carries (nothing welds, drops, stitches or flips)."""
    once = clean_mesh(read(DATA / "nut.ply"))
    calls = {"topology": 0, "components": 0}
    built = []

    def counted_topology(faces, n_vertices, threads=1):
        calls["topology"] += 1
        built.append(topology.topology_and_neighbours(faces, n_vertices, threads)[0])
        return built[-1], topology.topology_and_neighbours(faces, n_vertices)[1]

    def counted_components(*args):
        calls["components"] += 1
        return topology.components(*args)

    monkeypatch.setattr(clean, "topology_and_neighbours", counted_topology)
    monkeypatch.setattr(clean, "components", counted_components)
    monkeypatch.setattr(clean, "PARALLEL_FACES", 1)
    for threads in (1, 2):
        calls.update(topology=0, components=0)
        twice = clean_mesh(once, threads=threads)
        assert str(twice.report) == "nothing to clean"
        assert calls == {"topology": 1, "components": 1}
        assert twice._topology is built[-1]
        assert np.array_equal(twice.faces, once.faces)


def test_background_runs_once_and_raises_in_the_caller():
    calls = []
    lazy = Background(lambda x: calls.append(x) or x * 2, 21, start=False)
    assert calls == []  # not started: runs when asked
    assert lazy.result() == 42 and lazy.result() == 42 and calls == [21]
    lazy.discard()
    threaded = Background(lambda: 1 // 0, start=True)
    with pytest.raises(ZeroDivisionError):
        threaded.result()
    Background(lambda: calls.append(0), start=True).discard()  # waits for the call
    assert calls == [21, 0]


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("n_vertices", [1 << 12, 1 << 26, 1 << 30])
def test_topology_across_many_blocks(n_vertices, threads):
    """Over several blocks of half-edges (key changes and descents across block boundaries):
    ids that fit the packed key whole, ids whose left-out high bits of hi fit a uint8 (2**26)
    and a uint16 (2**30), with equal low bits and lo groups out of order; in one thread and
    with the passes after the sort split over two (half the positions each)."""
    rng = np.random.default_rng(9)
    n_faces = (5 * topology.BLOCK) // 3 + 7
    base = rng.integers(0, 3000, (n_faces, 3))
    if n_vertices > 1 << 12:
        base = base * (n_vertices >> 13) + rng.integers(0, 4, (n_faces, 3)) * (1 << 10)
    base[::97, 2] = base[::97, 0]  # a few faces repeat a vertex
    t = topology.topology_and_neighbours(base, n_vertices, threads)[0]
    for got, want in zip((t.edges, t.offsets, t.faces, t.forward, t.face_edges), reference_topology(base)):
        assert got.dtype == want.dtype and np.array_equal(got, want)


@pytest.mark.parametrize("threads", [1, 2])
def test_neighbours_of_a_closed_mesh_across_many_blocks(threads):
    """A closed mesh of more half-edges than a few blocks: the one-scatter manifold path gives
    the reference arrays, and each face's neighbour shares the edge (in one thread and split
    over two)."""
    s = trimesh.creation.icosphere(5)  # 20,480 faces: 61,440 half-edges
    f = s.faces[np.random.default_rng(4).permutation(len(s.faces))]
    assert 3 * len(f) > topology.BLOCK
    t, nbr = topology.topology_and_neighbours(f, len(s.vertices), threads)
    if threads == 1:
        assert np.array_equal(nbr, topology.topology_and_neighbours(f, len(s.vertices), 2)[1])
    for got, want in zip((t.edges, t.offsets, t.faces, t.forward, t.face_edges), reference_topology(f)):
        assert np.array_equal(got, want)
    assert nbr is not None
    for k in range(3):
        other = nbr[:, k]
        assert (t.face_edges[other] == t.face_edges[:, k][:, None]).any(axis=1).all()
        assert (other != np.arange(len(f))).all()


def test_an_odd_number_of_half_edges_is_not_all_pairs():
    """Two faces closed on each other and one apart: 9 half-edges, the last edge alone, so no
    neighbours (not every edge has two faces), and offsets as the reference gives them."""
    f = np.array([[0, 1, 2], [0, 2, 1], [3, 4, 5]])
    t, nbr = topology.topology_and_neighbours(f, 6)
    assert nbr is None
    assert np.array_equal(t.offsets, reference_topology(f)[1])
    assert np.array_equal(t.offsets, [0, 2, 4, 6, 7, 8, 9])
