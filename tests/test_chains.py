"""Chaining pieces into polylines, and quantitative invisibility."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import trimesh

import lineart
from lineart.core.camera import Camera
from lineart.core.paths import Paths
from lineart.lines.chains import join, merge_collinear


def pieces(points: dict[int, tuple[float, float]], pairs: list[tuple[int, int]]):
    nodes = np.array(pairs, dtype=np.int64)
    px = np.array([[points[a], points[b]] for a, b in pairs], dtype=float)
    return nodes, px


def test_chain_of_shuffled_pieces_is_one_path():
    pts = {i: (float(i), float(i % 2)) for i in range(10)}
    pairs = [(i, i + 1) for i in range(9)]
    rng = np.random.default_rng(0)
    order = rng.permutation(9)
    pairs = [pairs[k] if k % 2 else pairs[k][::-1] for k in order]
    nodes, px = pieces(pts, pairs)
    p = join(nodes, px)
    assert len(p) == 1 and not p.closed[0]
    xs = p[0][:, 0]
    assert list(xs) == list(range(10)) or list(xs) == list(range(9, -1, -1))


def test_closed_loop():
    ang = np.linspace(0, 2 * np.pi, 13)[:-1]
    pts = {i: (np.cos(a), np.sin(a)) for i, a in enumerate(ang)}
    pairs = [(i, (i + 1) % 12) for i in range(12)]
    p = join(*pieces(pts, pairs))
    assert len(p) == 1 and p.closed[0] and len(p[0]) == 12


def test_junction_continues_straight():
    # a straight line through node 0 with a branch leaving at 60 degrees
    pts = {0: (0.0, 0.0), 1: (-1.0, 0.0), 2: (1.0, 0.0), 3: (0.5, 0.866)}
    p = join(*pieces(pts, [(1, 0), (0, 3), (0, 2)]))
    assert len(p) == 2
    long = max(p.as_list(), key=len)
    assert len(long) == 3
    np.testing.assert_allclose(sorted(long[:, 0]), [-1, 0, 1])


def test_crossing_makes_two_straight_paths():
    pts = {0: (0.0, 0.0), 1: (-1.0, 0.0), 2: (1.0, 0.0), 3: (0.0, -1.0), 4: (0.0, 1.0)}
    p = join(*pieces(pts, [(1, 0), (0, 3), (2, 0), (0, 4)]))
    assert len(p) == 2
    for poly in p.as_list():
        assert len(poly) == 3
        assert np.allclose(poly[:, 0], 0) or np.allclose(poly[:, 1], 0)


def test_mend_joins_free_ends_closer_than_tolerance():
    pts = {0: (0.0, 0.0), 1: (1.0, 0.0), 2: (1.0 + 1e-5, 0.0), 3: (2.0, 0.0)}
    nodes, px = pieces(pts, [(0, 1), (2, 3)])
    assert len(join(nodes, px)) == 1
    assert len(join(nodes, px, mend_px=0.0)) == 2


def test_merge_collinear_keeps_corners_and_wraps_closed_paths():
    square = np.array([[0, 0], [1, 0], [2, 0], [2, 2], [0, 2], [0, 1]], dtype=float)
    p = merge_collinear(Paths(square, np.array([0, 6]), np.array([True])))
    assert len(p[0]) == 4
    open_line = np.array([[0, 0], [1, 0], [2, 0], [2, 1]], dtype=float)
    p = merge_collinear(Paths(open_line, np.array([0, 4]), np.array([False])))
    np.testing.assert_allclose(p[0], [[0, 0], [2, 0], [2, 1]])


def test_paths_length_and_segments():
    p = Paths(
        np.array([[0, 0], [3, 0], [3, 4], [10, 10], [10, 11]], float), np.array([0, 3, 5]), np.array([True, False])
    )
    assert p.segment_count() == 4
    assert p.length() == pytest.approx(3 + 4 + 5 + 1)


def test_quantitative_invisibility_counts_sheets():
    """An edge behind three parallel open sheets has QI 3: --max-qi 2 leaves it out."""
    target = trimesh.creation.box(extents=[0.2, 0.2, 0.2])
    target.apply_translation([0, 3.0, 0])
    sheets = []
    for y in (0.0, 1.0, 2.0):
        s = trimesh.Trimesh([[-2, y, -2], [2, y, -2], [2, y, 2], [-2, y, 2]], [[0, 1, 2], [0, 2, 3]], process=False)
        sheets.append(s)
    mesh = trimesh.util.concatenate([target] + sheets)
    cam = Camera(eye=[0, -5, 0], target=[0, 0, 0], up=[0, 0, 1], fov_deg=30.0, ortho_height=None, width=300, height=300)
    d3 = lineart.render(mesh, cam, hidden=True, max_qi=3)
    d2 = lineart.render(mesh, cam, hidden=True, max_qi=2)
    h3 = d3.paths("hidden")
    h2 = d2.paths("hidden")
    assert len(h3) >= 1
    # the small box's outline projects inside the image centre; only QI <= 3 includes it
    centre = np.array([150.0, 150.0])
    near3 = np.linalg.norm(h3.vertices - centre, axis=1).min()
    near2 = np.linalg.norm(h2.vertices - centre, axis=1).min() if len(h2.vertices) else np.inf
    assert near3 < 20 and near2 > 20


@pytest.mark.parametrize("offset, scale", [((1e6, -2e6, 5e5), 1.0), ((0, 0, 0), 1e-6), ((0, 0, 0), 1e6)])
def test_far_from_origin_and_scaled_meshes_draw_the_same(offset, scale):
    base = trimesh.load(str(__import__("pathlib").Path(__file__).parent / "data" / "pinion.off"), process=False)
    ref = lineart.render(base, view="iso", size=(400, 400))
    moved = trimesh.Trimesh(base.vertices * scale + np.array(offset), base.faces, process=False)
    c = ref.camera
    cam = Camera(
        eye=c.eye * scale + offset,
        target=c.target * scale + offset,
        up=c.up,
        fov_deg=c.fov_deg,
        ortho_height=None,
        width=400,
        height=400,
    )
    d = lineart.render(moved, cam)
    for name in ("silhouette", "crease"):
        a, b = ref.paths(name), d.paths(name)
        assert len(a) == len(b)
        if len(a.vertices):
            dist = np.linalg.norm(a.vertices[:, None] - b.vertices[None], axis=2).min(axis=1)
            assert dist.max() < 0.01


def test_merge_collinear_keeps_a_corner_next_to_a_near_duplicate():
    # the corner (1, 0) is followed by a point 1e-9 px away: the corner must stay
    v = np.array([[0, 0], [1, 0], [1 + 1e-9, 0], [1, 1]], dtype=float)
    p = merge_collinear(Paths(v, np.array([0, 4]), np.array([False])))
    np.testing.assert_allclose(p[0], [[0, 0], [1, 0], [1, 1]], atol=1e-8)


def test_drop_spikes_removes_short_hairpins_only():
    from lineart.core.paths import Paths
    from lineart.lines.chains import drop_spikes

    spike = [[0, 0], [10, 0], [10.8, 0.3], [10.2, 0.1], [20, 0]]  # out 0.85 px and back
    hook = [[0, 5], [10, 5], [9.2, 5.1]]  # the last 0.8 px turn back
    long_spike = [[0, 10], [10, 10], [12, 10.2], [10.5, 10], [20, 10]]  # 2 px: a real feature
    corner = [[0, 20], [10, 20], [10, 21], [0, 21]]  # 90-degree turns with a 1 px side
    square = [[0, 30], [10, 30], [10, 40], [10.3, 39.2], [10, 39.5], [0, 40]]  # closed, with a spike
    paths = Paths(
        np.array(spike + hook + long_spike + corner + square, dtype=float),
        np.cumsum([0, 5, 3, 5, 4, 6]),
        np.array([False, False, False, False, True]),
    )
    out = drop_spikes(paths, 1.5)
    got = [p.tolist() for p in out]
    assert got[0] == [[0, 0], [10, 0], [10.2, 0.1], [20, 0]]
    assert got[1] == [[0, 5], [10, 5]]
    assert got[2] == long_spike and got[3] == corner
    assert got[4] == [[0, 30], [10, 30], [10.3, 39.2], [10, 39.5], [0, 40]]
    assert out.closed.tolist() == paths.closed.tolist()
    assert drop_spikes(out, 1.5).vertices.tolist() == out.vertices.tolist()  # nothing left to drop


# ------------------------------------------------------------------------------ vertex attributes


def test_join_carries_end_and_piece_attributes_to_vertices():
    # a shuffled, partly reversed chain 0-1-...-6 and a closed square; value at node k is 10 k
    pts = {i: (float(i), float(i % 2)) for i in range(7)}
    pts.update({20: (0.0, 5.0), 21: (1.0, 5.0), 22: (1.0, 6.0), 23: (0.0, 6.0)})
    pairs = [(3, 2), (0, 1), (4, 5), (2, 1), (21, 22), (6, 5), (3, 4), (20, 21), (23, 20), (22, 23)]
    nodes, px = pieces(pts, pairs)
    ends = nodes.astype(float) * 10.0
    flag = np.array([a + b for a, b in pairs]) % 4 == 1  # per piece
    p = join(nodes, px, end_attrs={"depth": ends}, piece_attrs={"outer": flag})
    assert set(p.attrs) == {"depth", "outer"} and p.attrs["outer"].dtype == bool
    by_node = {v: k for k, v in pts.items()}
    piece_of = {frozenset(ab): f for ab, f in zip(pairs, flag)}
    for i in range(len(p)):
        verts = [by_node[tuple(v)] for v in p[i]]
        assert np.array_equal(p.attrs["depth"][p.offsets[i] : p.offsets[i + 1]], 10.0 * np.array(verts))
        ring = verts + verts[:1] if p.closed[i] else verts
        want = [piece_of[frozenset((a, b))] for a, b in itertools.pairwise(ring)]
        if not p.closed[i]:  # the last vertex repeats its incoming segment's flag
            want.append(want[-1])
        assert p.attrs["outer"][p.offsets[i] : p.offsets[i + 1]].tolist() == want
    with pytest.raises(ValueError, match="read-only"):
        p.attrs["depth"][0] = 1.0
    assert join(nodes[:0], px[:0], end_attrs={"depth": ends[:0]}).attrs["depth"].shape == (0,)


def test_attributes_survive_merge_collinear_concatenate_and_reorder_exactly():
    # a straight run 0..4 (collinear joints at 1, 2, 3) turning at 4 to 5
    pts = {0: (0.0, 0.0), 1: (1.0, 0.0), 2: (2.0, 0.0), 3: (3.0, 0.0), 4: (4.0, 0.0), 5: (4.0, 3.0)}
    pairs = [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5)]
    nodes, px = pieces(pts, pairs)
    depth = np.array([[1.0, 1.5], [1.5, 2.5], [2.5, 2.75], [2.75, 4.0], [4.0, 9.0]])
    outer = np.array([True, True, False, False, False])  # changes at the collinear joint 2
    p = join(nodes, px, end_attrs={"depth": depth}, piece_attrs={"outer": outer})
    m = merge_collinear(p)
    # joints 1 and 3 go; 2 stays because the outline flag changes there
    assert m[0][:, 0].tolist() in ([0, 2, 4, 4], [4, 4, 2, 0])
    got = dict(zip(map(tuple, m.vertices), zip(m.attrs["depth"], m.attrs["outer"])))
    assert got[(0.0, 0.0)][0] == 1.0 and got[(2.0, 0.0)][0] == 2.5 and got[(4.0, 3.0)][0] == 9.0
    start = m.vertices[0].tolist()
    if start == [0.0, 0.0]:
        assert m.attrs["outer"].tolist() == [True, False, False, False]
    both = Paths.concatenate([m, Paths.empty(("depth", "outer")), m])
    assert np.array_equal(both.attrs["depth"], np.concatenate([m.attrs["depth"]] * 2))
    assert np.array_equal(both.attrs["outer"], np.concatenate([m.attrs["outer"]] * 2))
    plain = Paths(m.vertices, m.offsets, m.closed)
    assert Paths.concatenate([m, plain]).attrs == {}  # only the attributes every part has


def test_dropped_near_duplicate_hands_its_segment_flag_to_the_kept_vertex():
    # 0 -> 1 -> 1' (1e-9 px on) -> 2: the zero-length piece 1-1' is not the outline, 1'-2 is
    pts = {0: (0.0, 0.0), 1: (1.0, 0.0), 2: (1.0 + 1e-9, 0.0), 3: (1.0, 2.0)}
    nodes, px = pieces(pts, [(0, 1), (1, 2), (2, 3)])
    p = join(
        nodes,
        px,
        piece_attrs={"outer": np.array([False, False, True])},
        end_attrs={"depth": np.array([[1.0, 2.0], [2.0, 2.0], [2.0, 3.0]])},
    )
    m = merge_collinear(p)
    assert len(m.vertices) == 3
    flags = dict(zip(map(tuple, np.round(m.vertices, 6)), m.attrs["outer"]))
    first = tuple(np.round(m.vertices[0], 6))
    if first == (0.0, 0.0):
        assert m.attrs["outer"].tolist() == [False, True, True]
    else:
        assert m.attrs["outer"].tolist() == [True, False, False]
    assert flags[(1.0, 0.0)] == (first == (0.0, 0.0))
