"""Per-stage times, counts and peak memory of the lineart pipeline on the benchmark meshes.

    python bench/bench_pipeline.py [--sizes 10k,100k,1m] [--repeat N] [--json OUT]

Every run of every mesh happens in a fresh Python subprocess, so that the peak resident memory
belongs to that mesh alone and nothing (imports, page cache aside) is warm. The
worker drives the API the way :class:`lineart.renderer.Renderer` does:

* ``import``: importing lineart and the libraries it loads lazily (trimesh, embreex, shapely,
  scipy, svgwrite), timed apart so that ``load`` is the file read alone;
* ``Renderer(path)``: ``load`` and ``clean`` (``renderer.timings``);
* ``renderer.occluder``: ``embree_scene`` (scene built and BVH forced by one ray);
* ``renderer.render(view, size)``: every stage it records in ``drawing.stats['seconds']``
  (``classify``, ``visibility`` with its sub-steps ``split``, ``pierce``, ``pieces``, ``rays``,
  ``chain``, and whatever stages the pipeline has grown since, taken as they come); the rest
  of the ``render`` call (camera framing, bookkeeping) is ``render_other``;
* ``write``: ``drawing.svg_string()`` plus writing the file, timed here.

Peak memory is the worker's ``VmHWM`` (see :func:`_maxrss_kb`), with ``ru_maxrss`` kept in the
JSON; the peak after each stage is recorded too (``maxrss_kb``), so the JSON shows which stage
sets it.

With ``--repeat N`` the run with the smallest pipeline total is reported (all runs are kept in
the JSON); the peak memory is the largest over the runs. Nothing is asserted: this only measures.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

#: Sub-steps that :func:`lineart.lines.visibility.resolve` adds inside ``visibility`` (not summed again;
#: ``visibility_other`` is the remainder: clipping, merging). Every other key the render adds to
#: ``drawing.stats['seconds']`` is a top-level stage, in the order the render records it.
VISIBILITY_STEPS: tuple[str, ...] = ("split", "pierce", "pieces", "rays")


def _maxrss_kb() -> int:
    """Peak resident set size of this process so far, KiB.

    ``VmHWM`` from ``/proc/self/status`` where there is one: Linux's ``ru_maxrss`` starts a
    child at its parent's peak (carried over through ``fork``/``exec``), which would credit the
    parent's memory to small meshes. Elsewhere ``ru_maxrss`` (KiB on Linux, bytes on macOS)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    import resource

    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return int(rss // 1024) if sys.platform == "darwin" else int(rss)


def _ru_maxrss_kb() -> int:
    """``resource.getrusage(RUSAGE_SELF).ru_maxrss`` as reported (KiB on Linux)."""
    import resource

    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)


def worker(path: Path, view: str, size: tuple[int, int]) -> dict[str, Any]:
    """Run the pipeline once on ``path`` in this process; return times (s), counts, memory.

    ``stages`` lists the top-level stages in pipeline order; ``seconds`` holds them plus
    ``import``, the ``visibility`` sub-steps and ``total`` (the sum of the stages)."""
    rss: dict[str, int] = {"start": _maxrss_kb()}
    t = time.perf_counter()
    # everything lineart imports, lazily or not, timed here
    import embreex.rtcore_scene  # noqa: F401
    import numpy as np  # noqa: F401
    import scipy.sparse.csgraph  # noqa: F401
    import shapely  # noqa: F401
    import svgwrite  # noqa: F401
    import trimesh  # noqa: F401

    from lineart.recipe import Renderer

    seconds: dict[str, float] = {"import": time.perf_counter() - t}
    rss["import"] = _maxrss_kb()

    renderer = Renderer(path)
    rss["clean"] = _maxrss_kb()
    renderer.occluder
    rss["embree_scene"] = _maxrss_kb()
    # load, clean, embree_scene: the stages before render(); not the renderer's own "import" of
    # the mesh readers (about 0 here: imported above) over the libraries' import timed above
    before = {k: v for k, v in renderer.timings.items() if k != "import"}

    t = time.perf_counter()
    drawing = renderer.render(view=view, size=size)
    render_wall = time.perf_counter() - t
    rss["render"] = _maxrss_kb()
    st = {k: float(v) for k, v in drawing.stats["seconds"].items() if k not in ("total", "import")}
    stages = list(before)
    seconds.update(before)
    render_stages = [k for k in st if k not in before and k not in VISIBILITY_STEPS]
    for k in render_stages:
        seconds[k] = st[k]
    stages += render_stages
    seconds["render_other"] = render_wall - sum(st[k] for k in render_stages)
    stages.append("render_other")
    steps = [k for k in VISIBILITY_STEPS if k in st]
    for k in steps:
        seconds[k] = st[k]
    if "visibility" in st:
        seconds["visibility_other"] = st["visibility"] - sum(st[k] for k in steps)

    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        svg = drawing.svg_string()
        data = svg.encode("utf-8")
        (Path(tmp) / "out.svg").write_bytes(data)
        seconds["write"] = time.perf_counter() - t
    stages.append("write")
    rss["write"] = _maxrss_kb()
    seconds["total"] = sum(seconds[k] for k in stages)

    stats = drawing.stats
    counts: dict[str, Any] = {
        "faces": int(stats["faces"]),
        "vertices": len(renderer.mesh.vertices),
        "candidate_edges": int(stats["candidate_edges"]),
        "edge_counts": {k: int(v) for k, v in stats["edge_counts"].items()},
        "pieces": int(stats["pieces"]),
        "paths": {k: int(v) for k, v in stats["paths"].items()},
        "svg_bytes": len(data),
    }
    known = {"faces", "candidate_edges", "edge_counts", "pieces", "paths", "seconds"}
    counts.update({k: v for k, v in stats.items() if k not in known and isinstance(v, int)})
    return {
        "mesh": path.name,
        "stages": stages,
        "visibility_steps": steps + (["visibility_other"] if "visibility" in st else []),
        "seconds": seconds,
        "counts": counts,
        "cleaning": str(renderer.mesh.report),
        "warnings": list(drawing.warnings),
        "maxrss_kb": rss,
        "peak_rss_kb": _maxrss_kb(),
        "ru_maxrss_kb": _ru_maxrss_kb(),
    }


def run_one(path: Path, view: str, size: tuple[int, int]) -> dict[str, Any]:
    """One fresh subprocess running :func:`worker`; errors come back as ``{"error": ...}``."""
    cmd = [
        sys.executable,
        str(Path(__file__).resolve()),
        "--worker",
        str(path),
        "--view",
        view,
        "--image-size",
        f"{size[0]}x{size[1]}",
    ]
    t = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if proc.returncode != 0:
        return {
            "mesh": path.name,
            "error": f"exit status {proc.returncode}",
            "stderr": proc.stderr,
            "process_wall": wall,
        }
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    result["process_wall"] = wall
    if proc.stderr.strip():
        result["stderr"] = proc.stderr
    return result


def best_of(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """The successful run with the smallest pipeline total; peak memory = max over runs."""
    ok = [r for r in runs if "error" not in r]
    if not ok:
        return runs[-1]
    best = dict(min(ok, key=lambda r: r["seconds"]["total"]))
    best["peak_rss_kb"] = max(r["peak_rss_kb"] for r in ok)
    best["process_wall"] = min(r["process_wall"] for r in ok)
    best["runs"] = len(ok)
    return best


def _fmt_s(x: float) -> str:
    return f"{x:.3f}" if x < 10 else f"{x:.2f}"


def dominant(result: dict[str, Any]) -> tuple[str, float]:
    """The top-level stage taking the most time, and its share of the pipeline total."""
    s = result["seconds"]
    name = max(result["stages"], key=lambda k: s[k])
    return name, s[name] / s["total"] if s["total"] > 0 else 0.0


def _union(lists: list[list[str]]) -> list[str]:
    """Names of all lists, in order of first appearance."""
    out: list[str] = []
    for names in lists:
        out.extend(n for n in names if n not in out)
    return out


def table(results: list[dict[str, Any]]) -> str:
    """A plain-text table: one column per mesh, stage times then counts ("-": no such stage)."""
    ok = [r for r in results if "error" not in r]
    if not ok:
        return "(no successful runs)"

    def cells(get: Any) -> list[str]:
        out = []
        for r in ok:
            try:
                out.append(get(r))
            except KeyError:
                out.append("-")
        return out

    blank = [""] * len(ok)
    rows: list[tuple[str, list[str]]] = [("mesh", [r["mesh"] for r in ok]), ("", blank), ("seconds", blank)]
    rows.append(("  import (libraries)", cells(lambda r: _fmt_s(r["seconds"]["import"]))))
    for k in _union([r["stages"] for r in ok]):
        rows.append((f"  {k}", cells(lambda r, k=k: _fmt_s(r["seconds"][k]))))
        if k == "visibility":
            rows.extend(
                (f"    {v}", cells(lambda r, v=v: _fmt_s(r["seconds"][v])))
                for v in _union([r["visibility_steps"] for r in ok])
            )
    rows.append(("  pipeline total", cells(lambda r: _fmt_s(r["seconds"]["total"]))))
    rows.append(("  process wall", cells(lambda r: _fmt_s(r["process_wall"]))))
    rows.append(("  dominant stage", [f"{d[0]} {100 * d[1]:.0f}%" for d in map(dominant, ok)]))
    rows += [("", blank), ("counts", blank)]
    rows.append(("  faces", cells(lambda r: f"{r['counts']['faces']:,}")))
    rows.append(("  candidate edges", cells(lambda r: f"{r['counts']['candidate_edges']:,}")))
    for k in _union([[n for n, v in r["counts"]["edge_counts"].items() if v] for r in ok]):
        rows.append((f"    {k}", cells(lambda r, k=k: f"{r['counts']['edge_counts'].get(k, 0):,}")))
    fixed = {"faces", "vertices", "candidate_edges", "edge_counts", "pieces", "paths", "svg_bytes"}
    for k in _union([[n for n in r["counts"] if n not in fixed] for r in ok]):
        rows.append((f"  {k.replace('_', ' ')}", cells(lambda r, k=k: f"{r['counts'][k]:,}")))
    rows.append(("  pieces", cells(lambda r: f"{r['counts']['pieces']:,}")))
    for k in _union([list(r["counts"]["paths"]) for r in ok]):
        rows.append((f"  paths {k}", cells(lambda r, k=k: f"{r['counts']['paths'].get(k, 0):,}")))
    rows.append(("  SVG bytes", cells(lambda r: f"{r['counts']['svg_bytes']:,}")))
    rows.append(("  peak RSS (MiB)", cells(lambda r: f"{r['peak_rss_kb'] / 1024:,.0f}")))
    w0 = max(len(name) for name, _ in rows)
    widths = [max(len(row[1][i]) for row in rows) for i in range(len(ok))]
    lines = [
        name.ljust(w0) + "  " + "  ".join(c.rjust(w) for c, w in zip(cs, widths, strict=True)) for name, cs in rows
    ]
    return "\n".join(line.rstrip() for line in lines)


def _parse_size(text: str) -> tuple[int, int]:
    w, h = (int(v) for v in text.lower().split("x"))
    return w, h


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0].replace("``", ""))
    p.add_argument(
        "--sizes",
        default="10k,100k,1m",
        help="comma-separated size classes (10k, 100k, 300k, 1m) or mesh names (default 10k,100k,1m)",
    )
    p.add_argument("--repeat", type=int, default=1, help="fresh runs per mesh, best reported (default 1)")
    p.add_argument("--json", metavar="OUT", help="write every run and the best of each mesh as JSON")
    p.add_argument("--view", default="iso", help="named view (default iso)")
    p.add_argument("--image-size", default="1024x1024", help="image size WxH (default 1024x1024)")
    p.add_argument("--worker", metavar="MESH", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    size = _parse_size(args.image_size)

    if args.worker:
        print(json.dumps(worker(Path(args.worker), args.view, size)))
        return 0

    import make_meshes  # parent only (the worker times every import itself)
    from benchutil import allow_bytecode, lineart_version

    version = lineart_version()
    allow_bytecode()

    specs = make_meshes.select(args.sizes.split(","))
    make_meshes.ensure_in_subprocess(specs)
    all_runs: dict[str, list[dict[str, Any]]] = {}
    best: list[dict[str, Any]] = []
    for s in specs:
        runs = []
        for i in range(max(1, args.repeat)):
            print(f"[{s.name}] run {i + 1}/{args.repeat} ...", file=sys.stderr, flush=True)
            r = run_one(s.path, args.view, size)
            if "error" in r:
                print(f"[{s.name}] FAILED ({r['error']}):\n{r['stderr']}", file=sys.stderr)
            runs.append(r)
        all_runs[s.name] = runs
        best.append(dict(best_of(runs), kind=s.kind, size_class=s.size))

    if lineart_version() != version:
        version += " -- CHANGED during the run, results mix versions"
    print(
        f"{version}; view {args.view}, {size[0]}x{size[1]} px, best of {args.repeat}; "
        f"{platform.python_implementation()} {platform.python_version()}, {os.cpu_count()} CPUs"
    )
    print(table(best))
    for r in best:
        if "error" in r:
            print(f"\n{r['mesh']}: FAILED ({r['error']})\n{r['stderr']}")
            continue
        name, share = dominant(r)
        s = r["seconds"]
        line = f"{r['mesh']}: dominant stage {name} ({s[name]:.2f} s, {100 * share:.0f}% of {s['total']:.2f} s)"
        if r["visibility_steps"]:
            sub = max(r["visibility_steps"], key=lambda k: s[k])
            line += f"; inside visibility: {sub} ({s[sub]:.3f} s)"
        if s["render_other"] < -1e-3:
            line += "; NOTE render_other < 0: a new timing key is nested in another stage"
        print(line)
        for w in r.get("warnings", []):
            print(f"  warning: {w}")
    if args.json:
        out = {
            "date": time.strftime("%Y-%m-%d"),
            "lineart": version,
            "cpus": os.cpu_count(),
            "view": args.view,
            "image_size": list(size),
            "repeat": args.repeat,
            "best": best,
            "runs": all_runs,
        }
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(out, indent=2))
    return 1 if any("error" in r for r in best) else 0


if __name__ == "__main__":
    sys.exit(main())
