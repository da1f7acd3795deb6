"""The per-view stages' shortcuts change nothing: the exact pre-screens of the fold test and of
the bevel probes (lineart.lines.edges, lineart.lines.perceptual), the per-mesh caches of
view-independent arrays (lineart.mesh.cache) and the grid proximity queries
(lineart.core.proximity), against the unscreened tests and shapely's STR-tree."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import shapely
from common import DATA

import lineart
import lineart.lines.edges as edges_mod
import lineart.lines.perceptual as perceptual_mod
from lineart.core.camera import Camera
from lineart.core.proximity import points_near_any, points_near_segments
from lineart.lines.edges import EdgeType, classify
from lineart.lines.perceptual import add_bevels

MESHES = ["nut.ply", "pinion.off", "triceratops.off", "blobby-shuffled.off", "three_peaks.off", "airplane.ply"]


def _cameras(mesh: lineart.mesh.Mesh) -> list[Camera]:
    """Named views, a close perspective eye and an orthographic one, at two sizes."""
    c = (mesh.bounds[0] + mesh.bounds[1]) / 2
    R = mesh.scale
    up = np.array([0.0, 0.0, 1.0])
    out = [
        Camera(c + R * np.array([1.2, -1.5, 0.9]), c, up, 35.0, None, 800, 600),
        Camera(c + R * np.array([0.31, 0.42, 0.2]), c, up, 70.0, None, 1500, 900),
        Camera(c + R * np.array([-2.0, 0.7, 1.1]), c, up, None, 0.6 * R, 640, 480),
        Camera(c + R * np.array([0.0, 0.05, 3.0]), c, np.array([0.0, 1.0, 0.0]), 20.0, None, 300, 300),
    ]
    return out


def _classified(mesh, cam, occluder, crease: float, cull: bool):
    e = classify(mesh, cam, crease, cull=cull)
    return e, add_bevels(mesh, cam, occluder, e, crease)


@pytest.mark.parametrize("name", MESHES)
def test_screens_change_nothing(name, monkeypatch):
    r = lineart.Renderer(str(DATA / name))
    mesh = r.mesh
    runs = [(cam, crease, cull) for cam in _cameras(mesh) for crease, cull in ((60.0, True), (30.0, False))]
    screened = [_classified(mesh, cam, r.occluder, crease, cull) for cam, crease, cull in runs]
    # every edge to the exact tests: no pre-screen of folds (per face or per edge), no width
    # bound of bevel probes
    monkeypatch.setattr(edges_mod, "face_turn", lambda mesh: np.full(mesh.n_faces, np.inf, np.float32))
    monkeypatch.setattr(edges_mod, "_maybe_folds", lambda camera, low, cos, pair: np.ones(len(pair), bool))
    monkeypatch.setattr(edges_mod, "_surely_continuous", lambda *a: np.zeros(len(a[1]), bool))
    monkeypatch.setattr(perceptual_mod, "_maybe_narrow", lambda mesh, camera, edges, st, idx: np.ones(len(idx), bool))
    folds = 0
    for (cam, crease, cull), (e1, b1) in zip(runs, screened):
        e0, b0 = _classified(mesh, cam, r.occluder, crease, cull)
        for a, b in ((e0, e1), (b0, b1)):
            assert np.array_equal(a.edge, b.edge)
            assert np.array_equal(a.types, b.types)
            assert np.array_equal(a.wedge, b.wedge)
        folds += e0.count(EdgeType.FOLD)
    assert folds > 0  # the fold test had something to decide


def test_fold_screen_rules_out_most_grazing_edges(monkeypatch):
    """On a finely tessellated smooth surface most grazing edges are decided without rays: the
    per-face bound leaves few of them as candidates, the per-edge one fewer still."""
    r = lineart.Renderer(str(DATA / "blobby-shuffled.off"))
    cam = r.camera(view="iso", size=(1024, 1024))
    seen: dict[str, list[int]] = {"n": [], "kept": []}
    screen = edges_mod._maybe_folds

    def spy(camera, low, cos, pair):
        out = screen(camera, low, cos, pair)
        seen["n"].append(len(pair))
        seen["kept"].append(int(out.sum()))
        return out

    monkeypatch.setattr(edges_mod, "_maybe_folds", spy)
    screened = classify(r.mesh, cam, 60.0)
    n_face, kept = sum(seen["n"]), sum(seen["kept"])
    seen["n"].clear()
    monkeypatch.setattr(edges_mod, "face_turn", lambda mesh: np.full(mesh.n_faces, np.inf, np.float32))
    unscreened = classify(r.mesh, cam, 60.0)
    n_all = sum(seen["n"])  # every grazing fold candidate
    assert n_all > 500  # 653 measured
    assert n_face < 0.8 * n_all  # 504
    assert kept < 0.5 * n_all  # 296
    assert np.array_equal(screened.edge, unscreened.edge)
    assert np.array_equal(screened.types, unscreened.types)
    assert np.array_equal(screened.wedge, unscreened.wedge)


def test_kept_renderer_matches_fresh_ones():
    """Cached view-independent arrays: views and crease angles on one kept renderer draw what
    fresh renderers draw."""
    path = str(DATA / "pinion.off")
    kept = lineart.Renderer(path)
    for view, crease in (("iso", 60.0), ("front", 30.0), ("top", 60.0), ("iso", 45.0)):
        fresh = lineart.Renderer(path)
        assert (
            kept.render(view=view, crease_deg=crease).svg_string()
            == fresh.render(view=view, crease_deg=crease).svg_string()
        )


def _dwithin(points: np.ndarray, segs: np.ndarray, tol: float) -> set[tuple[int, int]]:
    tree = shapely.STRtree(shapely.linestrings(segs))
    q, t = tree.query(shapely.points(points), predicate="dwithin", distance=tol)
    return set(zip(q.tolist(), t.tolist()))


def test_points_near_segments_is_shapely_dwithin():
    rng = np.random.default_rng(3)
    for trial in range(60):
        n, m = int(rng.integers(1, 300)), int(rng.integers(1, 200))
        scale = 10 ** rng.uniform(-1, 3)
        pts = rng.uniform(0, scale, (n, 2))
        a = rng.uniform(0, scale, (m, 2))
        segs = np.stack([a, a + rng.normal(0, 10 ** rng.uniform(-3, 0) * scale, (m, 2))], axis=1)
        if trial % 4 == 0:
            segs[: m // 3, 1] = segs[: m // 3, 0]  # points as segments
        if trial % 5 == 0:
            pts[: n // 2] = segs[rng.integers(0, m, n // 2), rng.integers(0, 2)]  # on the ends
        tol = 0.0 if trial % 9 == 0 else float(10 ** rng.uniform(-3, 0) * scale)
        ref = _dwithin(pts, segs, tol)
        pi, si = points_near_segments(pts, segs, tol)
        assert set(zip(pi.tolist(), si.tolist())) == ref
        near = np.zeros(n, dtype=bool)
        near[[p for p, _ in ref]] = True
        assert np.array_equal(points_near_any(pts, segs, tol), near)


def test_points_near_segments_on_a_drawing():
    """The fold-drop query of a real drawing: probes of every visible piece against the
    silhouette pieces, 3 px."""
    d = lineart.render(str(DATA / "triceratops.off"), up_axis="y", size=(800, 800))
    p = d.pieces
    vis = p.qi == 0
    sil = p.px[vis & ((p.types & int(EdgeType.SILHOUETTE)) != 0)]
    probes = np.concatenate([p.px[vis, 0], 0.5 * (p.px[vis, 0] + p.px[vis, 1]), p.px[vis, 1]])
    ref = _dwithin(probes, sil, 3.0)
    pi, si = points_near_segments(probes, sil, 3.0)
    assert len(ref) > 100
    assert set(zip(pi.tolist(), si.tolist())) == ref


def test_segment_grid_in_parts_is_one_query():
    """One grid for all points, queried in parts (as drop_redundant_folds does over threads),
    gives shapely's answer per point: on random inputs (points beyond every segment, on their
    ends, non-finite ones) and on a real drawing's fold-drop probes; the grid's extent (the
    points of all parts, not of the part asked) changes nothing."""
    from lineart.core.proximity import segment_grid

    rng = np.random.default_rng(11)
    cases = []
    for trial in range(30):
        n, m = int(rng.integers(2, 400)), int(rng.integers(1, 200))
        scale = 10 ** rng.uniform(-1, 3)
        pts = rng.uniform(-0.5 * scale, 1.5 * scale, (n, 2))
        a = rng.uniform(0, scale, (m, 2))
        segs = np.stack([a, a + rng.normal(0, 10 ** rng.uniform(-3, 0) * scale, (m, 2))], axis=1)
        pts[: n // 4] = segs[rng.integers(0, m, n // 4), rng.integers(0, 2)]
        if trial % 3 == 0:
            pts[-1] = np.nan
        cases.append((pts, segs, float(10 ** rng.uniform(-3, 0) * scale)))
    d = lineart.render(str(DATA / "triceratops.off"), up_axis="y", size=(800, 800))
    p = d.pieces
    vis = p.qi == 0
    probes = np.concatenate([p.px[vis, 0], 0.5 * (p.px[vis, 0] + p.px[vis, 1]), p.px[vis, 1]])
    cases.append((probes, p.px[vis & ((p.types & int(EdgeType.SILHOUETTE)) != 0)], 3.0))
    for pts, segs, tol in cases:
        near = np.zeros(len(pts), dtype=bool)
        ok = np.flatnonzero(np.isfinite(pts).all(axis=1))
        near[ok[[q for q, _ in _dwithin(pts[ok], segs, tol)]]] = True
        grid = segment_grid(segs, tol, pts)
        bounds = np.linspace(0, len(pts), 6).astype(int)
        parts = [points_near_any(pts[a:b], segs, tol, grid) for a, b in itertools.pairwise(bounds)]
        assert np.array_equal(np.concatenate(parts), near)
        assert np.array_equal(points_near_any(pts, segs, tol), near)
    assert near.sum() > 100


def test_points_near_segments_ignores_non_finite():
    segs = np.array([[[0.0, 0.0], [1.0, 0.0]], [[np.nan, 0.0], [1.0, 1.0]]])
    pts = np.array([[0.5, 0.1], [np.inf, 0.0], [0.5, 2.0]])
    pi, si = points_near_segments(pts, segs, 0.2)
    assert pi.tolist() == [0] and si.tolist() == [0]
    assert points_near_any(pts, segs, 0.2).tolist() == [True, False, False]


def test_parallel_map_keeps_order_nests_in_place_and_waits_for_every_part():
    from lineart.core import threads

    def nested(x: int) -> list[int]:  # a call inside a part runs in that thread
        return threads.parallel_map(lambda y: y * x, [1, 2, 3], 2)

    assert threads.parallel_map(nested, [1, 2, 3, 4], 3) == [[x, 2 * x, 3 * x] for x in (1, 2, 3, 4)]
    done = []

    def part(x: int) -> int:
        if x == 0:
            raise ValueError("first part")
        done.append(x)
        return x

    with pytest.raises(ValueError, match="first part"):
        threads.parallel_map(part, [0, 1, 2], 3)
    assert sorted(done) == [1, 2]  # the other parts had finished when the error came through
    with threads.stage_threads(3):
        assert threads.split_rows(10, 3) == [(0, 3), (3, 6), (6, 10)]
        assert threads.split_rows(10, 6) == [(0, 10)]


@pytest.mark.parametrize("name", ["triceratops.off", "blobby-shuffled.off", "pinion.off"])
def test_stages_split_over_threads_draw_the_same(name, monkeypatch):
    """Every per-view stage split over threads (parts far smaller than by default, so that these
    meshes are cut too) draws byte for byte what one thread draws."""
    import lineart.lines.visibility as visibility_mod

    path = str(DATA / name)
    views = [dict(view="iso"), dict(view="front", hidden=True, max_qi=2), dict(view="top", ortho=True)]
    one = [lineart.Renderer(path, threads=1).render(**v).svg_string() for v in views]
    monkeypatch.setattr(edges_mod, "BLOCK", 512)
    monkeypatch.setattr(edges_mod, "THREAD_BLOCKS", 1)
    monkeypatch.setattr(edges_mod, "SPLIT_ROWS", 16)
    monkeypatch.setattr(perceptual_mod, "SPLIT_ROWS", 16)
    monkeypatch.setattr(visibility_mod, "PARALLEL_RAYS", 16)
    monkeypatch.setattr(visibility_mod, "CROSS_PART", 16)
    monkeypatch.setattr(visibility_mod, "CLIP_PART", 16)
    many = lineart.Renderer(path, threads=3)
    assert [many.render(**v).svg_string() for v in views] == one


def test_sorted_split_points_are_a_stable_lexsort():
    """resolve's split points sorted by candidate and parameter, only the splits sorted: the
    order of a stable lexsort of ends and splits, ties (a split on an end, zero-length
    candidates, a split past L1, one before L0 for the fallback) included."""
    from lineart.lines.visibility import _sorted_points

    rng = np.random.default_rng(7)
    grid = np.linspace(0.0, 1.0, 9)
    fallbacks = 0
    for trial in range(300):
        n = int(rng.integers(1, 40))
        m = int(rng.integers(0, 60))
        L0 = rng.choice(grid[:5], n)
        L1 = np.maximum(L0, rng.choice(grid[3:], n))
        sc = rng.integers(0, n, m)
        sl = L0[sc] + rng.choice(grid, m) * (L1[sc] - L0[sc])
        if m and trial % 5 == 0:
            sl[0] = L1[sc[0]] + 0.01
        if m and trial % 9 == 0:
            sl[-1] = L0[sc[-1]] - 0.01
            fallbacks += 1
        a = np.arange(n)
        all_c = np.concatenate([a, a, sc])
        all_l = np.concatenate([L0, L1, sl])
        is_split = np.concatenate([np.zeros(2 * n, bool), np.ones(m, bool)])
        order = np.lexsort((all_l, all_c))
        got = _sorted_points(L0, L1, sc, sl)
        for want, have in zip((all_c[order], all_l[order], is_split[order]), got):
            assert np.array_equal(want, have)
    assert fallbacks > 10


@pytest.mark.parametrize("name", ["pinion.off", "blobby-shuffled.off"])
def test_face_pass_bounds_are_the_plain_ones(name):
    """The per-face bounds of the facing pass (every face, in blocks) are bit for bit the plain
    formula's, and no edge that the per-face screen settles is one _maybe_folds would keep."""
    r = lineart.Renderer(str(DATA / name))
    mesh = r.mesh
    reach = edges_mod.face_reach(mesh)
    pairs = mesh.edge_pairs
    for cam in _cameras(mesh):
        dot, dist, _, code, low = edges_mod._facing_dots(mesh, cam, codes=True)
        assert np.array_equal(low, edges_mod._face_low_cos(cam, dot, dist, reach), equal_nan=True)
        sure_face = (code & edges_mod._UNSURE) == 0
        two = np.flatnonzero(pairs.f1 >= 0)
        settled = two[sure_face[pairs.f0[two]] & sure_face[pairs.f1[two]]]
        assert len(settled) > 0
        pair = np.stack([pairs.f0[settled], pairs.f1[settled]], axis=1)
        kept = edges_mod._maybe_folds(cam, low.take, pairs.cos[settled], pair)
        assert not kept.any()


@pytest.mark.parametrize("name", ["nut.ply", "blobby-shuffled.off", "three_peaks.off"])
def test_face_turn_bounds_every_edge_sine(name):
    """face_turn: per face at least the sine _maybe_folds computes for each of its edges (float64,
    its operations), and within a float32 step and 2e-7 of the largest."""
    mesh = lineart.Renderer(str(DATA / name)).mesh
    cos = mesh.edge_pairs.cos
    sin = np.sqrt(np.maximum(0.0, 1.0 - cos * cos)) + 1e-7
    per_face = sin[mesh.face_edges]
    turn = edges_mod.face_turn(mesh).astype(np.float64)
    assert (turn[:, None] >= per_face).all()
    assert (turn - per_face.max(axis=1) <= 2e-7 + 1.2e-7).all()


@pytest.mark.parametrize("name", ["pinion.off", "blobby-shuffled.off", "triceratops.off"])
def test_manifold_edge_pairs_are_the_general_ones(name):
    mesh = lineart.Renderer(str(DATA / name)).mesh
    assert bool((mesh.edge_valence == 2).all())
    fast, general = mesh._manifold_edge_pairs(), mesh._any_edge_pairs()
    for field in ("f0", "f1", "consistent", "cos", "diff_material"):
        a, b = getattr(fast, field), getattr(general, field)
        assert a.dtype == b.dtype and np.array_equal(a, b), field


@pytest.mark.parametrize("name", ["nut.ply", "blobby-shuffled.off", "airplane.ply"])
def test_edge_pass_on_int32_faces_is_the_int64_pass(name):
    """The edge pass gathers the faces' codes through the cached int32 face pairs: the same
    candidates, silhouettes and fold candidates as through the int64 pairs (open edges, whose
    second face is -1, included), on every camera."""
    r = lineart.Renderer(str(DATA / name))
    mesh = r.mesh
    pairs = mesh.edge_pairs
    f0, f1 = edges_mod._face_pairs32(mesh)
    assert f0.dtype == np.int32 and np.array_equal(f0, pairs.f0) and np.array_equal(f1, pairs.f1)
    st = edges_mod._statics(mesh, 60.0)
    for cam in _cameras(mesh):
        code = edges_mod._facing_dots(mesh, cam, codes=True)[3]
        want = edges_mod._edge_pass(pairs.f0, pairs.f1, st, code)
        got = edges_mod._edge_pass(f0, f1, st, code)
        assert len(want[0]) > 0
        for a, b in zip(want, got):
            assert a.dtype == b.dtype and np.array_equal(a, b)
