"""The pierce pass in blocks: edges cast and refined a block at a time, the blocks shared out over
threads, give exactly the events of one block over every edge (edge, face, lam and point arrays
bit for bit, in the same order), on meshes that really pass through themselves; and the events
of a subset of the edges, given in any order, are those of every edge restricted to the subset."""

from __future__ import annotations

import numpy as np
import pytest
from common import DATA

import lineart
from lineart.lines.intersections import PierceEvents, pierce_events

#: Meshes with self-intersections (their event counts on every edge, as cleaned here).
MESHES = {"regr01/regr01.obj": 1788, "airplane.ply": 14, "diplodocus.off": 51}


def _same(a: PierceEvents, b: PierceEvents) -> None:
    for name in ("edge", "face", "lam", "point"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert x.tobytes() == y.tobytes(), name


@pytest.fixture(scope="module", params=sorted(MESHES))
def scene(request: pytest.FixtureRequest) -> tuple[str, lineart.Renderer]:
    return request.param, lineart.Renderer(str(DATA / request.param))


def test_blocks_give_the_events_of_one_block(scene: tuple[str, lineart.Renderer]) -> None:
    name, r = scene
    mesh, occ = r.mesh, r.occluder
    whole = pierce_events(mesh, occ, block=len(mesh.edges))
    assert len(whole) == MESHES[name]
    assert np.all(np.diff(whole.edge) >= 0)
    for block in (1, 37, 1000):  # 1: every edge its own block, a ray's hits all in one
        _same(pierce_events(mesh, occ, block=block), whole)
    _same(pierce_events(mesh, occ), whole)  # the default blocks


def test_subsets_in_any_order(scene: tuple[str, lineart.Renderer]) -> None:
    _, r = scene
    mesh, occ = r.mesh, r.occluder
    whole = pierce_events(mesh, occ, block=len(mesh.edges))
    rng = np.random.default_rng(7)
    # 500 random edges and every other pierced one, shuffled
    pick = rng.permutation(np.union1d(rng.permutation(len(mesh.edges))[:500], whole.edge[::2]))
    keep = np.isin(whole.edge, pick)
    assert keep.any()
    expected = PierceEvents(whole.edge[keep], whole.face[keep], whole.lam[keep], whole.point[keep])
    for block in (1, 53, len(pick)):
        _same(pierce_events(mesh, occ, pick, block=block), expected)
    # an edge listed twice gives its events twice, side by side, whatever the blocks
    twice = np.concatenate([pick, pick[: len(pick) // 3]])
    one = pierce_events(mesh, occ, twice, block=len(twice))
    assert len(one) == len(expected) + int(np.isin(expected.edge, pick[: len(pick) // 3]).sum())
    for block in (1, 29):
        _same(pierce_events(mesh, occ, twice, block=block), one)


def test_parallel_blocks_in_order_each_once_on_every_lane() -> None:
    import threading
    import time

    from lineart.core.threads import parallel_blocks

    seen: list[tuple[int, int]] = []

    def block(k: int) -> int:
        seen.append((k, threading.get_ident()))
        time.sleep(0.002 * (k % 3))  # uneven costs: the lanes take what is left
        return k * k

    assert parallel_blocks(block, 20, 2) == [k * k for k in range(20)]
    assert sorted(k for k, _ in seen) == list(range(20))  # every block once
    assert len({t for _, t in seen}) == 2  # both lanes took blocks
    assert parallel_blocks(block, 0, 2) == []
    assert parallel_blocks(block, 3, 1) == [0, 1, 4]

    def failing(k: int) -> int:
        if k == 5:
            raise ValueError("block 5")
        return k

    with pytest.raises(ValueError, match="block 5"):
        parallel_blocks(failing, 12, 2)
