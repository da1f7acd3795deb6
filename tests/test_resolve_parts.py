"""resolve in parts: the clipped candidates split, decided and merged in contiguous parts (one per
stage thread) give exactly the pieces of one part, ids of split points and sub-pieces included;
and the visible / hidden walk (``max_qi == 0``) stops at the first counted hit with the answer of
the sheet-counting walk."""

from __future__ import annotations

import numpy as np
import pytest
from common import DATA, varied_cameras

import lineart
import lineart.lines.visibility as visibility_mod
from lineart.core.threads import stage_threads
from lineart.lines.visibility import Candidates, Pieces, resolve

MESHES = ["nut.ply", "pinion.off", "triceratops.off", "blobby-shuffled.off", "three_peaks.off"]


def _inputs(name: str, cam_index: int, hidden: bool):
    from lineart.lines.edges import classify

    r = lineart.Renderer(str(DATA / name))
    cam = varied_cameras(r.mesh)[cam_index]
    edges = classify(r.mesh, cam, 40.0, cull=not hidden)
    events, segments = r.intersections
    cands = Candidates.build(r.mesh, edges, segments, len(events))
    return r.mesh, cands, cam, r.occluder, events


def _same(x: Pieces, y: Pieces) -> bool:
    return all(
        getattr(x, k).dtype == getattr(y, k).dtype and np.array_equal(getattr(x, k), getattr(y, k))
        for k in Pieces.__dataclass_fields__
    )


@pytest.mark.parametrize("name", MESHES)
def test_resolve_in_parts_is_resolve_in_one(name, monkeypatch):
    """Tiny parts over 3 threads give the pieces of one part byte for byte, on every camera,
    with and without hidden lines; the case of a view where some parts cut grazed pieces into
    sub-pieces and others do not (their pieces' ends then go through the same arithmetic) is met."""
    calls: list[bool] = []  # per _qi call: is it the sub-piece call of a part
    qi = visibility_mod._qi

    def counted_qi(*a, **k):
        calls.append("grazed" not in k)
        return qi(*a, **k)

    mixed = 0
    for cam_index in range(4):
        for hidden, depth in ((False, 0), (True, 2)):
            mesh, cands, cam, occ, events = _inputs(name, cam_index, hidden)
            with stage_threads(1):
                one = resolve(mesh, cands, cam, occ, events=events, max_qi=depth)
            monkeypatch.setattr(visibility_mod, "RESOLVE_PART", 16)
            monkeypatch.setattr(visibility_mod, "_qi", counted_qi)
            calls.clear()
            with stage_threads(3):
                many = resolve(mesh, cands, cam, occ, events=events, max_qi=depth)
            monkeypatch.undo()
            parts, subs = calls.count(False), calls.count(True)
            assert parts > 1
            mixed += 0 < subs < parts
            assert _same(one, many), (name, cam_index, hidden)
    if name in ("triceratops.off", "blobby-shuffled.off"):
        assert mixed > 0


@pytest.mark.parametrize("name", MESHES)
def test_first_counted_hit_decides_visible_or_hidden(name):
    """The walk that only tells visible from hidden (``max_qi == 0``, stopping at the first hit
    that counts) says hidden exactly where the sheet-counting walk (``max_qi = 1``) finds a QI of
    1 or more, at the midpoints of every candidate seen from every camera."""
    for cam_index in range(4):
        mesh, cands, cam, occ, _ = _inputs(name, cam_index, True)
        mid = cands.world.mean(axis=1)
        q0 = visibility_mod._qi(mesh, occ, cam, mid, cands.verts, cands.own, 0)
        q1 = visibility_mod._qi(mesh, occ, cam, mid, cands.verts, cands.own, 1)
        assert set(np.unique(q0)) <= {0, 1}
        assert 0 < q0.sum() < len(q0)
        assert np.array_equal(q0 == 1, q1 >= 1)


def test_split_order_is_the_stable_lexsort():
    """The split points' order by one float key, checked, is ``np.lexsort((sl, sc))``: with exact
    ties, with parameters one ulp apart on large candidate ids (the key rounds them together, in
    and out of order), and with parameters outside [0, 2) or not finite (the lexsort then runs)."""
    from lineart.lines.visibility import _split_order

    rng = np.random.default_rng(3)
    kinds = set()
    for trial in range(400):
        m = int(rng.integers(0, 50))
        sc = rng.integers(0, 6, m) + (10**9 if trial % 2 else 0)
        sl = rng.choice(np.linspace(0.0, 1.0, 5), m)
        if trial % 3 == 0 and m > 1:  # neighbours of a value: one key at 1e9
            sl = np.where(rng.random(m) < 0.5, sl, np.nextafter(sl, 2.0))
        if trial % 7 == 0 and m:
            sl[0] = rng.choice([-1.5, 2.5, np.nan, 1.999999])
        got = _split_order(sc, sl)
        want = np.lexsort((sl, sc))
        assert np.array_equal(got, want)
        key = sc + 0.5 * sl
        kinds.add(bool(m > 1 and len(np.unique(key)) < len(np.unique(np.stack([sc, sl]), axis=1))))
    assert kinds == {False, True}  # keys that round distinct splits together were met
