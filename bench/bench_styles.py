"""What line styles (lineart.style) add to writing a drawing, on the benchmark meshes.

    python bench/bench_styles.py [--sizes 100k,1m] [--repeat N] [--json OUT]

Each mesh runs in a fresh Python subprocess. The worker renders the auto-framed iso view at
1024x1024 with hidden lines once (not counted; ``render`` reports its ``outer`` step, the rays
that find outline pieces, which every render runs), then times, best of ``--repeat``:

* ``plain``: ``drawing.svg_string()`` (no style, the default output);
* each preset (``technical``, ``ink``, ``sketch``, ``plotter``): ``svg_string(style=...)`` and
  the extra seconds over ``plain``;
* ``for_plot``: :func:`lineart.style.apply.for_plot` with the ``plotter`` preset (passes), and
  the number of extra passes it draws.

Nothing is asserted.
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
PRESETS = ("technical", "ink", "sketch", "plotter")


def _best(fn, repeat: int) -> tuple[float, Any]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def worker(path: Path, repeat: int) -> dict[str, Any]:
    import lineart
    import lineart.style.apply as styles

    renderer = lineart.Renderer(path)
    t = time.perf_counter()
    drawing = renderer.render(view="iso", hidden=True)
    render_s = time.perf_counter() - t
    plain, text = _best(drawing.svg_string, repeat)
    res: dict[str, Any] = {
        "mesh": path.name,
        "faces": renderer.mesh.n_faces,
        "render": render_s,
        "outer": drawing.stats["seconds"].get("outer", 0.0),
        "plain": plain,
        "paths": sum(len(layer.paths) for layer in drawing.layers),
        "bytes": {"plain": len(text)},
    }
    for name in PRESETS:
        s, text = _best(lambda name=name: drawing.svg_string(style=name), repeat)
        res[name] = s
        res["bytes"][name] = len(text)
    s, plotted = _best(lambda: styles.for_plot(drawing, "plotter", mm_per_px=190 / 1024), repeat)
    res["for_plot"] = s
    res["extra_passes"] = plotted.stats["style"]["extra_passes"]
    return res


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", default="100k,1m", help="size classes or mesh names (bench/make_meshes.py)")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--json", help="write all results here")
    p.add_argument("--worker", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.worker:
        print(json.dumps(worker(Path(args.worker), args.repeat)))
        return 0
    sys.path.insert(0, str(HERE))
    import make_meshes

    paths = make_meshes.ensure_in_subprocess(make_meshes.select(args.sizes.split(",")))
    results = []
    head = "".join(f" {n + ' +s':>13s}" for n in PRESETS)
    print(
        f"{'mesh':24s} {'faces':>9s} {'paths':>6s} {'render s':>8s} {'outer s':>7s} {'plain s':>7s}{head} "
        f"{'for_plot s':>10s} {'passes':>6s}"
    )
    for path in paths:
        out = subprocess.run(
            [sys.executable, __file__, "--worker", str(path), "--repeat", str(args.repeat)],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        r = json.loads(out.strip().splitlines()[-1])
        results.append(r)
        extra = "".join(f" {r[n] - r['plain']:13.3f}" for n in PRESETS)
        print(
            f"{r['mesh']:24s} {r['faces']:9,d} {r['paths']:6d} {r['render']:8.2f} {r['outer']:7.3f} "
            f"{r['plain']:7.3f}{extra} {r['for_plot']:10.3f} {r['extra_passes']:6d}",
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
