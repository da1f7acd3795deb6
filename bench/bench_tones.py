"""Tone regions (lineart.fills.tones) next to the line step, on the benchmark meshes.

    python bench/bench_tones.py [--sizes 10k,100k,1m] [--repeat N] [--smooth] [--json OUT]

Each mesh runs in a fresh Python subprocess. The worker builds a :class:`lineart.Renderer`
(load, clean, Embree scene and the view-independent intersection curves, all shared by lines
and tones and not counted here), then renders the auto-framed iso view with ``tones=3`` and
reports, from ``drawing.stats['seconds']``:

* ``lines``: ``classify + visibility + perceptual + chain`` (the line step);
* ``tones``: the whole region step, with its sub-steps ``tones_edges`` (potential boundaries),
  ``tones_arrangement`` (noding and polygonizing), ``tones_rays`` (one ray per cell) and
  ``tones_merge`` (dissolving cells per (material, tone));
* the ratio ``tones / lines`` (the target is at most 2 on a 1M-face mesh) and region counts.

With ``--repeat N`` the run with the smallest ``lines + tones`` is kept. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
LINE_STAGES = ("classify", "bevels", "visibility", "perceptual", "chain")


def worker(path: Path, repeat: int, smooth: bool) -> dict[str, Any]:
    """Render ``path`` ``repeat`` times in this process; the fastest run's timings."""
    import lineart

    t = time.perf_counter()
    renderer = lineart.Renderer(path)
    renderer.occluder
    renderer.intersections
    prep = time.perf_counter() - t
    best: dict[str, Any] | None = None
    for _ in range(repeat):
        drawing = renderer.render(view="iso", tones=3, smooth_tones=smooth)
        s = drawing.stats["seconds"]
        lines = sum(s.get(k, 0.0) for k in LINE_STAGES)
        run = {"lines": lines, "tones": s["tones"], **{k: v for k, v in s.items() if k.startswith("tones_")}}
        if best is None or run["lines"] + run["tones"] < best["lines"] + best["tones"]:
            best = run
    assert best is not None
    return {
        "mesh": path.name,
        "faces": renderer.mesh.n_faces,
        "prepare": prep,
        "smooth": smooth,
        "seconds": best,
        "ratio": best["tones"] / max(best["lines"], 1e-9),
        "regions": drawing.stats["regions"],
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", default="10k,100k,1m", help="size classes or mesh names (bench/make_meshes.py)")
    p.add_argument("--repeat", type=int, default=2)
    p.add_argument("--smooth", action="store_true", help="smooth tones (iso-line boundaries)")
    p.add_argument("--json", help="write all results here")
    p.add_argument("--worker", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.worker:
        print(json.dumps(worker(Path(args.worker), args.repeat, args.smooth)))
        return 0
    sys.path.insert(0, str(HERE))
    import make_meshes

    specs = make_meshes.select(args.sizes.split(","))
    paths = make_meshes.ensure_in_subprocess(specs)
    results = []
    print(
        f"{'mesh':24s} {'faces':>9s} {'lines s':>8s} {'tones s':>8s} {'ratio':>6s}  "
        f"{'edges':>6s} {'arrange':>7s} {'rays':>6s} {'merge':>6s}  cells  regions  noding"
    )
    for path in paths:
        cmd = [sys.executable, __file__, "--worker", str(path), "--repeat", str(args.repeat)]
        if args.smooth:
            cmd.append("--smooth")
        out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
        r = json.loads(out.strip().splitlines()[-1])
        results.append(r)
        s = r["seconds"]
        print(
            f"{r['mesh']:24s} {r['faces']:9,d} {s['lines']:8.2f} {s['tones']:8.2f} {r['ratio']:6.2f}  "
            f"{s.get('tones_edges', 0):6.2f} {s.get('tones_arrangement', 0):7.2f} {s.get('tones_rays', 0):6.2f} "
            f"{s.get('tones_merge', 0):6.2f}  {r['regions']['cells']:5d}  {r['regions']['regions']:7d}  "
            f"{r['regions']['noding']}",
            flush=True,
        )
    if args.json:
        import benchutil

        Path(args.json).write_text(
            json.dumps({"lineart": benchutil.lineart_version(), "results": results}, indent=2) + "\n"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
