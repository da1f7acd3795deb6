"""The linear-time building blocks of cleaning and the thread limits (issue 16)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import trimesh
from common import DATA, reference_topology

from lineart.core.errors import OptionError
from lineart.core.sorting import argsort_keys, argsort_u64, float_sort_keys, sort_keys
from lineart.mesh.clean import _cluster_all, _cluster_points, _weld_candidates, clean_mesh
from lineart.mesh.io import read


@pytest.mark.parametrize("n,bits", [(1, 1), (50, 3), (70_000, 20), (70_000, 44), (200_000, 50), (100_000, 60)])
def test_argsort_keys_is_numpys_stable_argsort(n, bits):
    rng = np.random.default_rng(n + bits)
    key = rng.integers(0, 1 << bits, n)
    key[::5] = key[0]  # ties: their index order must be kept
    order, sorted_keys = sort_keys(key, bits)
    ref = np.argsort(key, kind="stable")
    assert np.array_equal(order, ref)
    assert np.array_equal(sorted_keys, key[ref])
    assert np.array_equal(argsort_keys(key, bits), ref)


def test_argsort_u64_and_float_keys():
    rng = np.random.default_rng(7)
    h = rng.integers(0, 2**63, 100_000).astype(np.uint64) * np.uint64(2) + np.uint64(1)  # top bit used
    h[::9] = h[4]
    assert np.array_equal(argsort_u64(h), np.argsort(h, kind="stable"))
    x = np.concatenate([rng.normal(size=1000) * 1e3, [-np.inf, np.inf, 0.0, 5e-324, -5e-324, -1.0]])
    order = argsort_u64(float_sort_keys(x))
    assert np.all(np.diff(x[order]) >= 0)


def test_weld_candidates_hold_every_close_pair():
    rng = np.random.default_rng(3)
    tol = 1e-6  # cells of 2.56e-4: about 4000 per axis for 20,000 points
    pts = rng.random((20_000, 3))
    # partners within tol (some across cell faces), and exact duplicates
    partner = pts[:300] + rng.uniform(-tol / 2, tol / 2, (300, 3))
    dup = pts[300:400].copy()
    allpts = np.concatenate([pts, partner, dup])
    cand = _weld_candidates(allpts, tol)
    must = np.concatenate([np.arange(400), 20_000 + np.arange(400)])
    assert np.isin(must, cand).all()
    assert len(cand) < len(allpts) // 4  # the point of the filter: most points are proved alone
    group = np.zeros(len(allpts), dtype=np.int64)
    assert np.array_equal(_cluster_points(allpts, group, tol), _cluster_all(allpts, group, tol))


def test_clean_mesh_fast_path_changes_nothing_on_a_clean_mesh():
    raw = read(DATA / "nut.ply")
    once = clean_mesh(raw)
    twice = clean_mesh(once)
    assert str(twice.report) == "nothing to clean"
    assert np.array_equal(twice.faces, once.faces)
    assert np.array_equal(twice.vertices, once.vertices)
    assert np.array_equal(twice.edges, once.edges)


def test_duplicate_faces_of_a_closed_mesh_are_found():
    raw = read(DATA / "nut.ply")
    once = clean_mesh(raw)
    from lineart.mesh.model import Mesh

    # a separate closed shell plus a doubled face pair: two faces with the same vertices
    f = np.asarray(once.faces)
    extra = np.array([[0, 1, 2], [0, 2, 1]]) + len(once.vertices)
    v = np.concatenate([once.vertices, once.vertices[f[0]] + 10.0])
    faces = np.concatenate([f, extra])
    m = Mesh(v, faces, np.zeros(len(faces), np.int32), np.zeros(len(faces), np.int32), once.materials)
    out = clean_mesh(m)
    assert out.report.duplicate_faces == 1


def test_threads_option_is_checked_and_keeps_the_drawing():
    import lineart
    from lineart.recipe import Renderer

    with pytest.raises(OptionError, match="threads"):
        Renderer(DATA / "nut.ply", threads=0)
    a = lineart.render(DATA / "nut.ply").svg_string()
    b = Renderer(DATA / "nut.ply", threads=1).render().svg_string()
    assert a == b


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="counts threads in /proc/self/task (Linux)")
def test_threads_1_starts_no_embree_worker():
    code = textwrap.dedent(f"""
        import os
        from lineart.recipe import Renderer
        r = Renderer({str(DATA / "nut.ply")!r}, threads=int(os.environ['N']))
        r.occluder
        print(len(os.listdir('/proc/self/task')))
    """)
    counts = {}
    for n in ("1", "2"):
        env = {**os.environ, "N": n, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
        counts[n] = int(out.stdout.strip().splitlines()[-1])
    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip("one usable CPU: Embree starts no worker either way")
    assert counts["1"] < counts["2"]


@pytest.mark.parametrize("n_vertices", [1 << 12, 1 << 30, 1 << 33])
def test_build_topology_one_sort_matches_a_lexsort(n_vertices):
    """Small ids fit the packed key whole; ids near 2**30 leave only the low bits of hi in it:
    ids that agree in those bits and lo groups out of their order must come out exact; ids
    over 2**31 do not pack at all."""
    from lineart.mesh.topology import build_topology, topology_and_neighbours

    rng = np.random.default_rng(5)
    base = rng.integers(0, 40, (3000, 3))
    if n_vertices > 1 << 12:  # the same low 12 bits, different high bits: collisions and wraps
        base = base * (n_vertices >> 10) + rng.integers(0, 4, (3000, 3)) * (1 << 12)
    base[::97, 2] = base[::97, 0]  # a few faces repeat a vertex
    t = build_topology(base, n_vertices)
    edges, offsets, edge_faces, forward, face_edges = reference_topology(base)
    assert np.array_equal(t.edges, edges) and t.edges.dtype == np.int64
    assert np.array_equal(t.offsets, offsets)
    assert np.array_equal(t.faces, edge_faces)
    assert np.array_equal(t.forward, forward)
    assert np.array_equal(t.face_edges, face_edges)
    assert topology_and_neighbours(base, n_vertices)[1] is None  # not every edge has two faces


def test_neighbours_and_components_of_closed_shells():
    """Three closed shells, faces shuffled: each face's neighbour across each edge, and
    components numbered by their lowest face as an undirected search numbers them."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from lineart.mesh.topology import components, topology_and_neighbours

    parts = [trimesh.creation.icosphere(2), trimesh.creation.box(), trimesh.creation.icosphere(1)]
    v = np.concatenate([p.vertices + 3.0 * i for i, p in enumerate(parts)])
    offsets = np.cumsum([0] + [len(p.vertices) for p in parts])
    f = np.concatenate([p.faces + o for p, o in zip(parts, offsets)])
    f = f[np.random.default_rng(2).permutation(len(f))]
    t, nbr = topology_and_neighbours(f, len(v))
    assert nbr is not None and nbr.dtype == np.int32
    for k in range(3):  # the face across edge k shares that edge
        other = nbr[:, k]
        assert (t.face_edges[other] == t.face_edges[:, k][:, None]).any(axis=1).all()
        assert (other != np.arange(len(f))).all()
    labels, closed = components(t, len(f), nbr)
    pairs = t.faces.reshape(-1, 2)
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(f), len(f)))
    assert np.array_equal(labels, connected_components(g, directed=False)[1])
    assert labels.max() == 2 and closed.all()
    assert np.array_equal(components(t, len(f))[0], labels)  # neighbours found again when not given


def test_cluster_all_with_colliding_hash_bits(monkeypatch):
    """Exact duplicates come from one sort of the hashes' high bits: when those bits agree for
    different points the runs are sorted by the points themselves, and nothing else changes."""
    import lineart.mesh.clean as clean

    rng = np.random.default_rng(11)
    base = rng.random((300, 3))
    pts = base[rng.integers(0, 300, 2000)]
    pts[::50] += 2e-7  # near, not equal
    pts[::7, 0] = np.where(pts[::7, 0] > 0.5, -0.0, 0.0)  # -0.0 and 0.0 are one value
    group = rng.integers(0, 2, len(pts))
    tol = 1e-6
    # the lowest index of each point's class, by brute force over the pairs within tol
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    adj = (d <= tol) & (group[:, None] == group[None])
    from scipy.sparse.csgraph import connected_components

    _, lab = connected_components(adj, directed=False)
    want = np.array([np.flatnonzero(lab == lab[i]).min() for i in range(len(pts))])
    assert np.array_equal(_cluster_all(pts, group, tol), want)
    weak = clean._column_hash
    monkeypatch.setattr(clean, "_column_hash", lambda cols: (weak(cols) & np.uint64(3)) << np.uint64(62))
    assert np.array_equal(_cluster_all(pts, group, tol), want)


def _lowest_equal(pts: np.ndarray, group: np.ndarray) -> np.ndarray:
    """The lowest index of the points equal to each one (coordinates and group): numpy's
    unique rows, an independent reference for the exact-duplicate classes."""
    rows = np.column_stack([pts + 0.0, group.astype(np.float64)])  # -0.0 as 0.0
    _, inverse = np.unique(rows, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    lowest = np.full(inverse.max() + 1, len(pts), dtype=np.int64)
    np.minimum.at(lowest, inverse, np.arange(len(pts)))
    return lowest[inverse]


@pytest.mark.parametrize("name", ["diplodocus.off", "yxa.glb"])
def test_soup_duplicates_in_threads_are_numpys_unique_rows(name, monkeypatch):
    """A soup (every corner its own vertex, as STL stores them) of a shared mesh, in three
    groups, some corners shifted by less than the weld tolerance: the classes of exact
    duplicates are those of numpy's unique rows whether the passes over the points run in one
    thread or two, with the usual hash or one so weak that every run holds different points;
    and the dense path (no candidate filter) gives the filtered path's result."""
    import lineart.mesh.clean as clean

    m = read(DATA / name)
    pts = m.vertices[m.faces.reshape(-1)].copy()
    assert len(pts) > 4 * clean.POINT_BLOCK  # several blocks per thread
    group = (np.arange(len(pts)) // 3 % 3).astype(np.int64)
    want = _lowest_equal(pts, group)
    assert (want != np.arange(len(pts))).sum() > len(pts) // 2  # mostly duplicates
    for threads in (1, 2):
        assert np.array_equal(_cluster_all(pts, group, 0.0, threads), want), threads
    near = pts.copy()
    near[::11] += 1e-9 * m.scale  # within the weld tolerance below: joined to their class
    tol = 1e-7 * m.scale
    one = _cluster_all(near, group, tol, 1)
    assert np.array_equal(_cluster_all(near, group, tol, 2), one)
    assert np.array_equal(_cluster_points(near, group, tol, dense=True, threads=2), _cluster_points(near, group, tol))
    assert np.array_equal(one, want)  # the shifted corners weld back to their classes
    weak = clean._column_hash
    monkeypatch.setattr(clean, "_column_hash", lambda cols: (weak(cols) & np.uint64(7)) << np.uint64(61))
    for threads in (1, 2):
        assert np.array_equal(_cluster_all(pts, group, 0.0, threads), want), threads
