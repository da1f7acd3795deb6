"""The per-pixel test of visible pieces (lineart.lines.perceptual): sub-pixel pieces follow their
own neighbours only (never a neighbouring row of the array, never wrapping around it)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import trimesh

import lineart
from lineart.lines.edges import EdgeType, classify
from lineart.lines.perceptual import perceptible
from lineart.lines.visibility import Candidates, Pieces, resolve


@pytest.fixture(scope="module")
def box_scene():
    r = lineart.Renderer(trimesh.creation.box(extents=(2.0, 2.0, 2.0)))
    cam = r.camera(view="iso", size=(200, 200))
    cands = Candidates.build(r.mesh, classify(r.mesh, cam, 60.0), None, 0)
    strokes = resolve(r.mesh, cands, cam, r.occluder)
    return r, cam, strokes


def _speck(r, cam, node: int) -> Pieces:
    """A visible piece 0.2 px long on the front face of the box, between pixel centres (it
    straddles no pixel pair), with free end nodes ``node``, ``node + 1``."""
    px = np.array([[100.6, 100.6], [100.8, 100.7]])
    o, d = cam.pixel_rays(px)
    face, t = r.occluder.intersect(o, d, np.full(2, 1e3))
    assert (face >= 0).all()
    world = o + t[:, None] * d
    return Pieces(
        source=np.full(1, -1, np.int64),
        edge=np.full(1, -1, np.int64),
        types=np.full(1, int(EdgeType.SILHOUETTE), np.uint8),
        layer=np.zeros(1, np.int8),
        lam=np.array([[0.0, 1.0]]),
        world=world[None],
        px=px[None],
        qi=np.zeros(1, np.int16),
        nodes=np.array([[node, node + 1]], np.int64),
    )


def _has_speck(out: Pieces) -> bool:
    mid = 0.5 * (out.px[:, 0] + out.px[:, 1])
    return bool((np.linalg.norm(mid - [100.7, 100.65], axis=1) < 0.2).any())


def test_outline_pieces_pass(box_scene):
    r, cam, strokes = box_scene
    vis = strokes.select(strokes.qi == 0)
    out = perceptible(r.mesh, cam, r.occluder, vis, 60.0)
    # the box's visible edges are all lines of the image: nothing is lost
    assert out.px.shape[0] >= 1
    assert np.isclose(
        np.linalg.norm(out.px[:, 1] - out.px[:, 0], axis=1).sum(),
        np.linalg.norm(vis.px[:, 1] - vis.px[:, 0], axis=1).sum(),
    )


@pytest.mark.parametrize("where", ["after", "first"])
def test_isolated_sub_pixel_piece_takes_no_keep_from_other_pieces(box_scene, where):
    # a speck inside a face shows no line; before the fix it took "keep" from the neighbouring
    # row of the array (the kept last sub-piece of an outline edge) or, as the first row, from
    # the array's last row (np.roll wrapping around)
    r, cam, strokes = box_scene
    vis = strokes.select(strokes.qi == 0)
    speck = _speck(r, cam, int(vis.nodes.max()) + 1)
    items = [vis, speck] if where == "after" else [speck, vis]
    out = perceptible(r.mesh, cam, r.occluder, Pieces.concatenate(items), 60.0)
    assert not _has_speck(out)
    assert len(out) == len(vis)


def test_sub_pixel_piece_follows_the_piece_it_continues(box_scene):
    # the same speck chained (through a shared node) to a kept outline piece is kept with it
    r, cam, strokes = box_scene
    vis = strokes.select(strokes.qi == 0)
    speck = _speck(r, cam, int(vis.nodes.max()) + 1)
    speck.nodes[0, 0] = vis.nodes[0, 1]
    out = perceptible(r.mesh, cam, r.occluder, Pieces.concatenate([speck, vis]), 60.0)
    assert _has_speck(out)


def test_unique_pixels_is_numpys_unique():
    from lineart.lines.perceptual import _unique_pixels

    rng = np.random.default_rng(5)
    for n_pixels, n in ((1, 5), (640 * 480, 0), (640 * 480, 3000), (100, 5000), (1 << 26, 40)):
        flat = rng.integers(0, n_pixels, n)
        want_u, want_i = np.unique(flat, return_inverse=True)
        got_u, got_i = _unique_pixels(flat, n_pixels)
        assert np.array_equal(got_u, want_u) and np.array_equal(got_i, want_i)


def test_redundant_folds_query_each_distinct_probe_once():
    """drop_redundant_folds asks once per distinct probe point (neighbouring pieces share ends):
    the pieces it keeps are those a query of every probe keeps."""
    from common import DATA

    from lineart.core.proximity import points_near_any
    from lineart.lines.perceptual import FOLD_DOUBLE_PX, drop_redundant_folds

    d = lineart.Renderer(str(DATA / "triceratops.off"), up_axis="y").render(view="iso", size=(800, 800))
    p = d.pieces
    outline = int(EdgeType.SILHOUETTE | EdgeType.BORDER)
    vis = p.qi == 0
    # every visible piece off the outline taken for a fold: some lie along the outline, some not
    off = vis & ((p.types & outline) == 0)
    p = dataclasses.replace(p, types=np.where(off, p.types | np.uint8(EdgeType.FOLD), p.types))
    fi = np.flatnonzero(vis & ((p.types & int(EdgeType.FOLD)) != 0))
    probes = np.concatenate([p.px[fi, 0], 0.5 * (p.px[fi, 0] + p.px[fi, 1]), p.px[fi, 1]])
    assert len(np.unique(probes, axis=0)) < len(probes)  # shared ends
    tol = FOLD_DOUBLE_PX
    close = points_near_any(probes, p.px[vis & ((p.types & outline) != 0)], tol).reshape(3, -1).all(axis=0)
    assert 0 < close.sum() < len(fi)
    keep = np.ones(len(p), dtype=bool)
    keep[fi[close]] = False
    out = drop_redundant_folds(p)
    assert np.array_equal(out.px, p.px[keep]) and np.array_equal(out.edge, p.edge[keep])


def test_folds_beyond_a_pixel_inside_the_outline_are_drawn():
    """A coarse icosphere (1280 faces) at the iso view: the grazing faces next to its outline
    show a depth jump 2-3 px inside it, which the per-pixel reference draws. Folds within 3 px
    of the outline were dropped as doubles: recall 0.957 before (precision 1.000)."""
    import oracle

    sphere = trimesh.creation.icosphere(subdivisions=3)
    d = lineart.render(sphere, view="iso", size=(1024, 1024))
    cam = d.camera.to_dict()
    reference = oracle.reference_lines(oracle.load_mesh(sphere), cam, crease_deg=60.0)
    res = oracle.compare(oracle.rasterize_lines(d.svg_string(), 1024, 1024), reference, tol=1.5)
    assert res["precision"] >= 0.99 and res["recall"] >= 0.98, res
