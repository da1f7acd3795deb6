"""The grid of boxes (lineart.core.boxes) gives the pairs of shapely's STR-tree exactly, and the
crossing test of resolve (lineart.lines.visibility) gives the same pieces from either."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import shapely
from common import DATA, varied_cameras

import lineart
import lineart.lines.visibility as visibility_mod
from lineart.core.boxes import BoxGrid
from lineart.lines.edges import OCCLUDING_TYPES, classify
from lineart.lines.visibility import Candidates, resolve


def _tree(segs: np.ndarray, splitters: np.ndarray) -> set[tuple[int, int]]:
    tree = shapely.STRtree(shapely.linestrings(splitters))
    q, s = tree.query(shapely.linestrings(segs))
    return set(zip(q.tolist(), s.tolist()))


def _grid(segs: np.ndarray, splitters: np.ndarray, h: float | None = None, parts: int = 1) -> set[tuple[int, int]]:
    lo, hi = np.minimum(splitters[:, 0], splitters[:, 1]), np.maximum(splitters[:, 0], splitters[:, 1])
    qlo, qhi = np.minimum(segs[:, 0], segs[:, 1]), np.maximum(segs[:, 0], segs[:, 1])
    grid = BoxGrid.build(lo, hi, qlo, qhi, h=h)
    assert grid is not None
    out: list[tuple[int, int]] = []
    for a, b in itertools.pairwise(np.linspace(0, len(segs), parts + 1).astype(int)):
        q, s = grid.query(qlo[a:b], qhi[a:b])
        out += list(zip((q + a).tolist(), s.tolist()))
    assert len(out) == len(set(out))  # each pair once
    return set(out)


def test_random_boxes_touching_and_degenerate(monkeypatch):
    """Segments on a coarse lattice (so boxes touch exactly at shared coordinates), points
    (zero-length segments) and axis-parallel ones, at several cell sizes (cells smaller than a
    box, about one, larger than all; a table of cells or a search): the tree's pairs, no more,
    no fewer."""
    rng = np.random.default_rng(7)
    n = 600
    a = rng.integers(0, 40, size=(n, 2)).astype(np.float64) * 0.5
    b = a + rng.integers(-4, 5, size=(n, 2)) * 0.5
    b[:50] = a[:50]  # points
    b[50:100, 1] = a[50:100, 1]  # horizontal
    segs = np.stack([a, b], axis=1)
    splitters = segs[rng.permutation(n)[:250]] + np.array([0.25, 0.0])
    splitters[:40] = segs[:40]  # the same boxes exactly
    want = _tree(segs, splitters)
    assert len(want) > 500
    for h in (None, 0.01, 0.1, 0.5, 1.0, 3.3, 100.0):
        assert _grid(segs, splitters, h=h) == want, h
    assert _grid(segs, splitters, parts=7) == want
    import lineart.core.boxes as boxes_mod

    monkeypatch.setattr(boxes_mod, "TABLE_CELLS_PER_ENTRY", 0)
    monkeypatch.setattr(boxes_mod, "TABLE_MIN_CELLS", 0)  # the cells' entries searched, not tabled
    for h in (None, 0.1, 3.3):
        assert _grid(segs, splitters, h=h) == want, h


def test_long_boxes_give_up_and_non_finite():
    """Boxes far longer than the typical one grow the cells, then the grid gives up (the tree
    takes over); a coordinate not finite gives it up at once; either way _box_pairs gives the
    tree's pairs."""
    short = np.array([[[0.0, 0.0], [1.0, 1.0]]] * 10)
    longs = np.array([[[0.0, 0.0], [1e7, 1e7]]])
    lo, hi = short.min(axis=1), short.max(axis=1)
    assert BoxGrid.build(lo, hi, lo, hi) is not None
    llo, lhi = longs.min(axis=1), longs.max(axis=1)
    assert BoxGrid.build(np.concatenate([lo, llo]), np.concatenate([hi, lhi]), lo, hi) is None
    assert BoxGrid.build(lo, hi, np.array([[np.nan, 0.0]]), np.array([[1.0, 1.0]])) is None
    segs = np.concatenate([short, longs, short + 3.0])
    for splitters in (np.concatenate([longs, short]), short + 0.5):
        q, s = visibility_mod._box_pairs(segs, splitters)(0, len(segs))
        assert set(zip(q.tolist(), s.tolist())) == _tree(segs, splitters)


MESHES = ["nut.ply", "pinion.off", "triceratops.off", "airplane.ply", "three_peaks.off"]


@pytest.mark.parametrize("name", MESHES)
def test_resolve_on_grid_is_resolve_on_tree(name, monkeypatch):
    """On real meshes and cameras: the grid's pairs of the projected candidates and occluding
    contours are the tree's, and resolve gives the same pieces (every array equal) from either;
    crossings are met (the test decides something)."""
    r = lineart.Renderer(str(DATA / name))
    mesh = r.mesh
    events, segments = r.intersections
    crossed = 0
    for cam in varied_cameras(mesh)[:3]:
        for hidden, depth in ((False, 0), (True, 2)):
            edges = classify(mesh, cam, 40.0, cull=not hidden)
            cands = Candidates.build(mesh, edges, segments, len(events))
            px, z = cam.project(cands.world.reshape(-1, 3))
            front = (z.reshape(-1, 2) > 0).all(axis=1) & np.isfinite(px.reshape(-1, 4)).all(axis=1)
            segs = px.reshape(-1, 2, 2)[front]
            occ = (cands.types[front] & int(OCCLUDING_TYPES)) != 0
            if occ.any():
                assert _grid(segs, segs[occ]) == _tree(segs, segs[occ])
            grid = resolve(mesh, cands, cam, r.occluder, events=events, max_qi=depth)
            monkeypatch.setattr(visibility_mod, "_box_pairs", visibility_mod._tree_pairs)
            tree = resolve(mesh, cands, cam, r.occluder, events=events, max_qi=depth)
            monkeypatch.undo()
            for k in tree.__dataclass_fields__:
                assert np.array_equal(getattr(grid, k), getattr(tree, k)), (name, k)
            crossed += int((np.unique(tree.source, return_counts=True)[1] > 1).sum())
    assert crossed > 0
