"""The linear-time building blocks of cleaning and the thread limits (issue 16)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from common import DATA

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
