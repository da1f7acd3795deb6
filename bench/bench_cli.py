"""The headline benchmark: the whole ``lineart render`` process against load + one Embree scene.

    python bench/bench_cli.py [--mesh bumpy_sphere_1m] [--repeat 3] [--json OUT]

Three kinds of process are timed from outside, each ``--repeat`` times (interleaved, best wall
time kept, peak resident memory = the largest over the runs):

* ``lineart``: ``lineart render MESH -o OUT.svg -q`` (default iso view, 1024x1024);
* ``baseline (trimesh.load)``: a Python process importing trimesh and embreex, loading the mesh
  with ``trimesh.load(path)`` (trimesh's default processing: merging vertices, removing NaNs),
  building one Embree scene and tracing one ray (Embree builds its BVH lazily, at the first
  query);
* ``baseline (process=False)``: the same with ``trimesh.load(path, process=False)``.

The ratio lineart / baseline is what a user pays for exact line art over "just getting the mesh
into a ray tracer" (target <= 1.5x, 2.5x at most; peak memory target < 3 GiB). Wall time and peak
RSS come from ``/usr/bin/time -f '%e %M'`` when GNU time is there (the wall time printed is the
finer one measured here around the process), else from ``os.wait4``'s per-child rusage.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

#: Targets of the headline figure.
TARGET_RATIO = 1.5
MAX_RATIO = 2.5
TARGET_RSS_KB = 3 * 1024 * 1024  # 3 GiB

GNU_TIME = "/usr/bin/time"


@dataclass
class Run:
    """One timed process: wall seconds, peak RSS (KiB), exit status, stderr, its own report."""

    wall: float
    maxrss_kb: int
    returncode: int
    stderr: str = ""
    report: dict[str, Any] = field(default_factory=dict)


def _has_gnu_time() -> bool:
    if not os.access(GNU_TIME, os.X_OK):
        return False
    probe = subprocess.run([GNU_TIME, "-f", "%e %M", "-o", os.devnull, "true"], capture_output=True)
    return probe.returncode == 0


def timed(cmd: list[str], use_gnu_time: bool) -> Run:
    """Run ``cmd``; its wall time (measured here) and peak RSS (GNU time or ``os.wait4``)."""
    if use_gnu_time:
        with tempfile.NamedTemporaryFile("r", suffix=".time") as tf:
            t = time.perf_counter()
            done = subprocess.run([GNU_TIME, "-f", "%e %M", "-o", tf.name, *cmd], capture_output=True, text=True)
            wall = time.perf_counter() - t
            fields = Path(tf.name).read_text().split()
            # GNU time writes "Command exited with non-zero status N" first on failure
            maxrss = int(fields[-1]) if fields else 0
        out, err, rc = done.stdout, done.stderr, done.returncode
    else:
        # output to files (no pipe to drain), then reap the child with its own rusage
        with tempfile.TemporaryFile("w+") as fo, tempfile.TemporaryFile("w+") as fe:
            t = time.perf_counter()
            proc = subprocess.Popen(cmd, stdout=fo, stderr=fe, text=True)
            _, status, usage = os.wait4(proc.pid, 0)
            wall = time.perf_counter() - t
            rc = os.waitstatus_to_exitcode(status)
            proc.returncode = rc  # reaped here: Popen must not wait for it again
            fo.seek(0)
            fe.seek(0)
            out, err = fo.read(), fe.read()
        maxrss = int(usage.ru_maxrss)
    report: dict[str, Any] = {}
    for line in reversed(out.strip().splitlines()):
        if line.startswith("{"):
            try:
                report = json.loads(line)
            except json.JSONDecodeError:
                pass
            break
    return Run(wall=wall, maxrss_kb=maxrss, returncode=rc, stderr=err, report=report)


def baseline_worker(path: str, process: bool) -> dict[str, float]:
    """The baseline, in this process: import, load, build one Embree scene, trace one ray.
    Prints (and returns) the in-process times of each step."""
    t0 = time.perf_counter()
    import numpy as np
    import trimesh
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    t1 = time.perf_counter()
    mesh = trimesh.load(path) if process else trimesh.load(path, process=False)
    if isinstance(mesh, trimesh.Scene):  # a multi-part file: one mesh, as a renderer needs
        mesh = mesh.to_mesh()
    assert isinstance(mesh, trimesh.Trimesh), f"{path}: not a triangle mesh"
    v = np.asarray(mesh.vertices)
    f = np.asarray(mesh.faces)
    t2 = time.perf_counter()
    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene=scene, vertices=v.astype(np.float32), indices=f.astype(np.int32))
    centre = (v.min(axis=0) + v.max(axis=0)) / 2.0
    origin = np.array([[centre[0], centre[1], v[:, 2].max() + 1.0]], np.float32)
    hit = scene.run(origin, np.array([[0.0, 0.0, -1.0]], np.float32))
    t3 = time.perf_counter()
    report = {
        "import": t1 - t0,
        "load": t2 - t1,
        "embree_scene": t3 - t2,
        "faces": len(f),
        "vertices": len(v),
        "hit": int(np.asarray(hit)[0]),
    }
    print(json.dumps(report))
    return report


def _lineart_cmd() -> list[str]:
    exe = shutil.which("lineart") or str(Path(sys.executable).with_name("lineart"))
    return [exe] if os.access(exe, os.X_OK) else [sys.executable, "-m", "lineart.cli"]


def _summary(runs: list[Run]) -> dict[str, Any]:
    ok = [r for r in runs if r.returncode == 0]
    if not ok:
        return {"ok": False, "runs": [asdict(r) for r in runs]}
    best = min(ok, key=lambda r: r.wall)
    return {
        "ok": True,
        "best_wall": best.wall,
        "walls": [r.wall for r in ok],
        "peak_rss_kb": max(r.maxrss_kb for r in ok),
        "best_report": best.report,
        "runs": [asdict(r) for r in runs],
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0].replace("``", ""))
    p.add_argument("--mesh", default="bumpy_sphere_1m", help="benchmark mesh name (default bumpy_sphere_1m)")
    p.add_argument("--repeat", type=int, default=3, help="runs of each process, best kept (default 3)")
    p.add_argument("--json", metavar="OUT", help="write all runs as JSON")
    p.add_argument("--baseline-worker", metavar="MESH", help=argparse.SUPPRESS)
    p.add_argument("--no-process", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.baseline_worker:
        baseline_worker(args.baseline_worker, process=not args.no_process)
        return 0

    import make_meshes
    from benchutil import allow_bytecode, lineart_version

    version = lineart_version()
    allow_bytecode()
    spec = make_meshes.spec(args.mesh)
    make_meshes.ensure_in_subprocess([spec])
    path = str(spec.path)
    gnu = _has_gnu_time()
    me = [sys.executable, str(Path(__file__).resolve()), "--baseline-worker", path]
    with tempfile.TemporaryDirectory() as tmp:
        commands = {
            "lineart": _lineart_cmd() + ["render", path, "-o", str(Path(tmp) / "x.svg"), "-q"],
            "baseline (trimesh.load)": me,
            "baseline (process=False)": me + ["--no-process"],
        }
        runs: dict[str, list[Run]] = {k: [] for k in commands}
        for i in range(max(1, args.repeat)):
            for name, cmd in commands.items():
                print(f"[{name}] run {i + 1}/{args.repeat} ...", file=sys.stderr, flush=True)
                r = timed(cmd, gnu)
                if r.returncode != 0:
                    print(f"[{name}] FAILED (exit status {r.returncode}):\n{r.stderr}", file=sys.stderr)
                runs[name].append(r)
    res = {k: _summary(v) for k, v in runs.items()}
    if lineart_version() != version:
        version += " -- CHANGED during the run, results mix versions"

    print(version)
    print(
        f"{spec.name}: whole processes, best of {args.repeat} "
        f"({'GNU time' if gnu else 'os.wait4'} for peak RSS; {os.cpu_count()} CPUs)"
    )
    print(f"{'process':28s} {'best wall (s)':>13s} {'all runs (s)':>22s} {'peak RSS (MiB)':>15s}")
    for name, s in res.items():
        if not s["ok"]:
            print(f"{name:28s} FAILED")
            continue
        walls = " ".join(f"{w:.2f}" for w in s["walls"])
        print(f"{name:28s} {s['best_wall']:13.2f} {walls:>22s} {s['peak_rss_kb'] / 1024:15,.0f}")
    for name in ("baseline (trimesh.load)", "baseline (process=False)"):
        rep = res[name].get("best_report") or {}
        if rep:
            print(
                f"  {name}, inside: import {rep['import']:.2f} s, load {rep['load']:.2f} s, "
                f"embree scene + 1 ray {rep['embree_scene']:.2f} s ({rep['faces']:,} faces, "
                f"{rep['vertices']:,} vertices)"
            )
    la = res["lineart"]
    ratios: dict[str, float] = {}
    if la["ok"]:
        for name in ("baseline (trimesh.load)", "baseline (process=False)"):
            if res[name]["ok"]:
                ratios[name] = la["best_wall"] / res[name]["best_wall"]
                verdict = (
                    "meets the target"
                    if ratios[name] <= TARGET_RATIO
                    else "acceptable"
                    if ratios[name] <= MAX_RATIO
                    else "OVER the 2.5x limit"
                )
                print(
                    f"ratio lineart / {name}: {ratios[name]:.2f}x "
                    f"(target <= {TARGET_RATIO}x, limit {MAX_RATIO}x: {verdict})"
                )
        mem_ok = la["peak_rss_kb"] < TARGET_RSS_KB
        print(
            f"lineart peak RSS: {la['peak_rss_kb'] / 1024**2:.2f} GiB "
            f"(target < {TARGET_RSS_KB / 1024**2:.0f} GiB: {'met' if mem_ok else 'NOT met'})"
        )
    if args.json:
        out = {
            "date": time.strftime("%Y-%m-%d"),
            "lineart": version,
            "cpus": os.cpu_count(),
            "mesh": spec.name,
            "repeat": args.repeat,
            "peak_rss_source": "GNU time" if gnu else "os.wait4",
            "results": res,
            "ratios": ratios,
        }
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(out, indent=2))
    return 0 if all(s["ok"] for s in res.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
