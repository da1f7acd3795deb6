"""A new view on a kept ``Renderer``: the per-view stages, side by side with another checkout.

    python bench/bench_rerender.py [--mesh bumpy_sphere_1m] [--baseline DIR] [--repeat 3]

A worker process (one per code tree and repeat, alternating, so that drift on a shared machine
hits both alike) loads the mesh into a ``Renderer``, draws the ``iso`` view once (the
view-independent arrays are then built), then draws the ``front``, ``right``, ``top`` and
``left`` views, and prints per view the wall and CPU seconds of the whole ``render()`` call and
of each per-view stage (``classify``, ``add_bevels``, ``resolve``, ``perceptible``,
``drop_redundant_folds``, ``drop_redundant_bevels``, ``outer_pieces``, ``build_layers``).
``--baseline DIR`` is another lineart source tree (e.g. ``git worktree add ../lineart-old main``); its
figures are printed beside this tree's, with the ratios, and then each round's pair (the two
trees' mean view, wall, run one after the other). CPU seconds are steadier than wall seconds on
a busy machine; :func:`benchutil.host_probe` before each round shows whether the host's own
speed moved. Nothing is asserted: it only measures.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
VIEWS = ("front", "right", "top", "left")
#: (module, function) wrapped for per-stage times, as the renderer calls them.
STAGES = (
    ("lineart.renderer", "classify"),
    ("lineart.lines.perceptual", "add_bevels"),
    ("lineart.renderer", "resolve"),
    ("lineart.lines.perceptual", "perceptible"),
    ("lineart.lines.perceptual", "drop_redundant_folds"),
    ("lineart.lines.perceptual", "drop_redundant_bevels"),
    ("lineart.style.brush", "outer_pieces"),
    ("lineart.renderer", "build_layers"),
)


def worker(path: str) -> None:
    """In this process: one iso render, then one render per :data:`VIEWS`; prints JSON."""
    import importlib
    import time

    import numpy as np

    np._core.multiarray._set_madvise_hugepage(False)  # as the CLI process does
    from lineart.recipe import Renderer

    acc: dict[str, list[float]] = {}

    def wrap(mod: Any, name: str) -> None:
        f = getattr(mod, name)

        def timed(*a: Any, **k: Any) -> Any:
            w, c = time.perf_counter(), time.process_time()
            out = f(*a, **k)
            got = acc.setdefault(name, [0.0, 0.0])
            got[0] += time.perf_counter() - w
            got[1] += time.process_time() - c
            return out

        setattr(mod, name, timed)

    for mod_name, name in STAGES:
        wrap(importlib.import_module(mod_name), name)
    r = Renderer(path)
    r.render(view="iso")
    views = []
    for view in VIEWS:
        acc.clear()
        w, c = time.perf_counter(), time.process_time()
        r.render(view=view)
        views.append(
            {
                "view": view,
                "wall": time.perf_counter() - w,
                "cpu": time.process_time() - c,
                "stages": {k: {"wall": v[0], "cpu": v[1]} for k, v in acc.items()},
            }
        )
    print(json.dumps({"views": views}))


def run(tree: Path, mesh: str) -> dict[str, Any]:
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run(
        [sys.executable, str(HERE / "bench_rerender.py"), "--worker", mesh],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return json.loads(out[out.find("{") :])


def summary(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Medians over repeats of the per-view means."""

    def mean(run: dict[str, Any], key: str, stage: str | None = None) -> float:
        vals = [(v["stages"].get(stage, {}).get(key, 0.0) if stage else v[key]) for v in run["views"]]
        return sum(vals) / len(vals)

    out: dict[str, Any] = {
        "wall": statistics.median(mean(r, "wall") for r in runs),
        "cpu": statistics.median(mean(r, "cpu") for r in runs),
    }
    for _, name in STAGES:
        out[name] = {k: statistics.median(mean(r, k, name) for r in runs) for k in ("wall", "cpu")}
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--mesh", default="bumpy_sphere_1m", help="a bench mesh name (bench/data) or a path")
    p.add_argument("--baseline", metavar="DIR", help="another lineart source tree, measured alternately")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--json", metavar="OUT", help="write all figures as JSON")
    p.add_argument("--worker", metavar="MESH", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.worker:
        worker(args.worker)
        return 0
    mesh = args.mesh if os.path.exists(args.mesh) else str(HERE / "data" / f"{args.mesh}.ply")
    if not os.path.exists(mesh):
        import make_meshes

        make_meshes.ensure_in_subprocess([make_meshes.spec(args.mesh)])
    trees = {"this": ROOT} | ({"baseline": Path(args.baseline).resolve()} if args.baseline else {})
    sys.path.insert(0, str(HERE))
    from benchutil import allow_bytecode, host_probe

    allow_bytecode(*trees.values())

    runs: dict[str, list[dict[str, Any]]] = {k: [] for k in trees}
    probes = []
    for i in range(args.repeat):
        probes.append(host_probe())
        for name, tree in trees.items():
            print(f"run {i + 1}/{args.repeat}: {name}", file=sys.stderr, flush=True)
            runs[name].append(run(tree, mesh))
    sums = {k: summary(v) for k, v in runs.items()}
    cols = list(trees)
    title = f"new view, mean of {len(VIEWS)} (s)"
    head = f"{title:34s}" + "".join(f"{c + ' wall':>16s}{c + ' cpu':>14s}" for c in cols)
    if "baseline" in sums:
        head += f"{'speed-up':>11s}"
    print(f"mesh: {Path(mesh).name}")
    print(head)
    for label in ("render", *[n for _, n in STAGES]):
        cells = []
        for c in cols:
            s = sums[c] if label == "render" else sums[c][label]
            cells.append(f"{s['wall']:16.3f}{s['cpu']:14.3f}")
        line = f"{label:34s}" + "".join(cells)
        if "baseline" in sums:
            a = sums["this"] if label == "render" else sums["this"][label]
            b = sums["baseline"] if label == "render" else sums["baseline"][label]
            line += f"{(b['cpu'] / a['cpu'] if a['cpu'] else float('nan')):10.2f}x"
        print(line)

    def view_mean(run: dict[str, Any]) -> float:
        return sum(v["wall"] for v in run["views"]) / len(run["views"])

    for c in cols:
        print(f"{c}: mean view wall per round (s): " + " ".join(f"{view_mean(r):.3f}" for r in runs[c]))
    if "baseline" in sums:
        pairs = [view_mean(b) / view_mean(a) for a, b in zip(runs["this"], runs["baseline"])]
        print("pairs, baseline / this (wall, per round): " + " ".join(f"{x:.2f}" for x in pairs))
    print(
        "host probe before each round (ms): "
        + " ".join(f"{x * 1e3:.1f}" for x in probes)
        + f"; max/min {max(probes) / min(probes):.2f}"
    )
    if args.json:
        Path(args.json).write_text(
            json.dumps({"mesh": mesh, "runs": runs, "summary": sums, "host_probe_s": probes}, indent=1)
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
