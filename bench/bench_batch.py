"""Batch rendering: throughput with 1 vs N local workers, and what reusing one Embree scene saves.

    python bench/bench_batch.py [--views front,back,left,right,top,iso] [--size 1024x1024]
                                [--workers 1,2] [--dask] [--repeat 3] [--json OUT]

Two measurements, nothing asserted:

* **throughput**: every mesh (the shared test meshes of ``tests/data`` plus the ``bumpy_sphere_80k``
  and ``cad_100k`` benchmark meshes) x every view, run by :func:`lineart.batch.run` with each
  worker count (wall time of the whole call, pool start-up included; runs interleaved, best of
  ``--repeat``, since other load on the machine slows every configuration alike);
  drawings per second and the speed-up over 1 worker. ``--dask`` adds a ``LocalCluster`` run with
  the largest worker count.
* **scene reuse**: for each large mesh, all views drawn with one :class:`lineart.Renderer` (mesh
  loaded and cleaned, Embree scene and self-intersections built once) against one
  :func:`lineart.render` call per view (all of it per view), in this process, one after the
  other. The saving is the difference per drawing; the once-per-mesh stages are listed.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

import benchutil
import make_meshes

TEST_MESHES = (
    "nut.ply",
    "pinion.off",
    "openscad_example001.stl",
    "airplane.ply",
    "triceratops.off",
    "diplodocus.off",
    "yxa.glb",
    "regr01/regr01.obj",
)
BENCH_MESHES = ("bumpy_sphere_80k", "cad_100k")
REUSE_MESHES = ("diplodocus.off", "yxa.glb", "bumpy_sphere_80k", "cad_100k")


def _meshes() -> dict[str, Path]:
    paths = {name: benchutil.ROOT / "tests" / "data" / name for name in TEST_MESHES}
    for p in make_meshes.ensure_in_subprocess([make_meshes.spec(n) for n in BENCH_MESHES]):
        paths[p.stem] = p
    return paths


def throughput(
    meshes: dict[str, Path], views: list[str], size: str, workers: list[int], dask: bool, repeat: int
) -> list[dict[str, Any]]:
    from lineart import batch

    runs: list[tuple[str, int]] = [("local", w) for w in workers] + ([("dask", max(workers))] if dask else [])
    best: dict[tuple[str, int], dict[str, Any]] = {}
    for _ in range(repeat):  # interleaved, best wall time kept: other load on the machine hurts all alike
        for backend, w in runs:
            with tempfile.TemporaryDirectory() as tmp:
                plan = batch.plan(
                    {
                        "meshes": [str(p) for p in meshes.values()],
                        "views": views,
                        "size": size,
                        "output": os.path.join(tmp, "{parent}-{stem}-{view}.svg"),
                    }
                )
                t = time.perf_counter()
                report = batch.run(plan.jobs, workers=w, dask="local" if backend == "dask" else None)
                wall = time.perf_counter() - t
            if report.failed:
                raise SystemExit(f"benchmark job failed: {report.failed[0].reason}")
            row = {
                "backend": backend,
                "workers": w,
                "drawings": len(report.done),
                "wall_s": wall,
                "drawings_per_s": len(report.done) / wall,
                "mesh_loads": sum(1 for r in report.results if r.mesh_seconds),
                "job_seconds_sum": sum(r.seconds.get("total", 0.0) for r in report.results),
                "cpu_s_per_drawing": sum(r.seconds.get("cpu", 0.0) for r in report.results) / len(report.done),
                "loadavg_1min": os.getloadavg()[0],
            }
            if (backend, w) not in best or wall < best[backend, w]["wall_s"]:
                best[backend, w] = row
    rows = [best[k] for k in runs]
    for r in rows:
        print(
            f"  {r['backend']:5s} {r['workers']} worker(s): {r['drawings']} drawings in {r['wall_s']:.2f} s = "
            f"{r['drawings_per_s']:.2f} drawings/s ({r['mesh_loads']} mesh loads, "
            f"{r['cpu_s_per_drawing']:.3f} CPU s per drawing in the workers)",
            flush=True,
        )
    base = next((r for r in rows if r["backend"] == "local" and r["workers"] == 1), None)
    for r in rows:
        r["speedup_vs_1"] = (r["drawings_per_s"] / base["drawings_per_s"]) if base else None
    return rows


def scene_reuse(meshes: dict[str, Path], views: list[str], size: tuple[int, int], repeat: int) -> list[dict[str, Any]]:
    import lineart

    rows = []
    for name in REUSE_MESHES:
        path = meshes[name]
        lineart.render(path, view="iso", size=size)  # warm imports and the page cache
        best_reuse = best_fresh = float("inf")  # the two alternate; best of each kept
        once: dict[str, float] = {}
        for _ in range(repeat):
            t = time.perf_counter()
            renderer = lineart.Renderer(path)
            for v in views:
                renderer.render(view=v, size=size).svg_string()
            best_reuse = min(best_reuse, time.perf_counter() - t)
            once = dict(renderer.timings)
            t = time.perf_counter()
            for v in views:
                lineart.render(path, view=v, size=size).svg_string()
            best_fresh = min(best_fresh, time.perf_counter() - t)
        n = len(views)
        row = {
            "mesh": name,
            "faces": renderer.mesh.n_faces,
            "views": n,
            "one_renderer_s": best_reuse,
            "fresh_per_view_s": best_fresh,
            "per_drawing_reuse_s": best_reuse / n,
            "per_drawing_fresh_s": best_fresh / n,
            "saved_per_drawing_s": (best_fresh - best_reuse) / n,
            "speedup": best_fresh / best_reuse,
            "once_per_mesh_s": once,
        }
        rows.append(row)
        print(
            f"  {name:18s} {row['faces']:>7d} faces, {n} views: one Renderer {best_reuse:.2f} s, "
            f"fresh per view {best_fresh:.2f} s -> {row['saved_per_drawing_s']:.3f} s saved per drawing "
            f"({row['speedup']:.2f}x); once per mesh: " + ", ".join(f"{k} {v:.3f}" for k, v in once.items()),
            flush=True,
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--views", default="front,back,left,right,top,iso")
    p.add_argument("--size", default="1024x1024")
    p.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    p.add_argument("--dask", action="store_true", help="also time a Dask LocalCluster")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--json", help="write the figures as JSON")
    args = p.parse_args(argv)
    views = [v for v in args.views.split(",") if v]
    w, h = (int(x) for x in args.size.lower().split("x"))
    meshes = _meshes()
    print(
        f"{benchutil.lineart_version()}; {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}; {len(meshes)} meshes x {len(views)} "
        f"views at {args.size}",
        flush=True,
    )
    print("throughput (lineart.batch.run):", flush=True)
    tp = throughput(meshes, views, args.size, [int(x) for x in args.workers.split(",")], args.dask, args.repeat)
    print("scene reuse (one Renderer for all views vs lineart.render per view):", flush=True)
    reuse = scene_reuse(meshes, views, (w, h), args.repeat)
    if args.json:
        Path(args.json).write_text(
            json.dumps(
                {
                    "version": benchutil.lineart_version(),
                    "cores": os.cpu_count(),
                    "loadavg_1min_end": os.getloadavg()[0],
                    "views": views,
                    "size": args.size,
                    "meshes": list(meshes),
                    "throughput": tp,
                    "scene_reuse": reuse,
                },
                indent=2,
            )
            + "\n"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
