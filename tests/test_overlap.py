"""The Embree scene built in a thread while the first view's edges are classified
(lineart.renderer.Scene._start_occluder): same drawing, errors reach the caller; under a
``threads`` limit the scene is built in the calling thread."""

from __future__ import annotations

import threading
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

import lineart.renderer as renderer
from lineart.recipe import Renderer

DATA = Path(__file__).parent / "data"


class _Recorded(renderer.Occluder):
    """An Occluder that records the thread it was built in."""

    built_in: ClassVar[list[str]] = []

    def __init__(self, *args, **kwargs) -> None:
        _Recorded.built_in.append(threading.current_thread().name)
        super().__init__(*args, **kwargs)


@pytest.mark.parametrize("threads, overlapped", [(None, True), (2, False), (1, False)])
def test_scene_is_built_beside_classification_unless_one_thread(monkeypatch, threads, overlapped):
    monkeypatch.setattr(renderer, "Occluder", _Recorded)
    _Recorded.built_in = []
    r = Renderer(DATA / "nut.ply", threads=threads)
    first = r.render(view="iso")
    svg = first.svg_string()
    second = r.render(view="front")  # a second view reuses the scene: no second build
    seconds = first.stats["seconds"]
    assert ("embree_overlap" in seconds) == overlapped and "embree_overlap" not in second.stats["seconds"]
    if overlapped:  # the shared seconds lie within both stages
        assert 0.0 <= seconds["embree_overlap"] <= min(seconds["embree_scene"], seconds["classify"]) + 1e-9
    assert len(_Recorded.built_in) == 1
    assert (_Recorded.built_in[0] != threading.main_thread().name) == overlapped
    assert svg == Renderer(DATA / "nut.ply", threads=1).render(view="iso").svg_string()
    assert r.timings["embree_scene"] > 0.0


def test_an_error_of_the_build_reaches_the_caller(monkeypatch):
    class Broken(renderer.Occluder):
        def __init__(self, *args, **kwargs) -> None:
            raise MemoryError("no room for the scene")

    monkeypatch.setattr(renderer, "Occluder", Broken)
    r = Renderer(DATA / "nut.ply")
    for _ in range(2):  # a failed build is not kept: the next view tries again, and fails again
        with pytest.raises(MemoryError, match="no room for the scene"):
            r.render(view="iso")


def test_a_started_build_gives_the_scene_a_serial_build_gives():
    r = Renderer(DATA / "nut.ply")
    r._start_occluder()
    occluder = r.occluder  # waits for the build
    assert occluder is r.occluder and r._building is None
    cam = r.camera(view="iso", size=(64, 64))
    px = np.stack(np.meshgrid(np.arange(64) + 0.5, np.arange(64) + 0.5), -1).reshape(-1, 2)
    o, d = cam.pixel_rays(px)
    face, t = occluder.intersect(o, d, np.full(len(o), 1e9))
    ref_face, ref_t = Renderer(DATA / "nut.ply", threads=1).occluder.intersect(o, d, np.full(len(o), 1e9))
    assert (face >= 0).sum() > 500
    assert np.array_equal(face, ref_face) and np.array_equal(t, ref_t)
